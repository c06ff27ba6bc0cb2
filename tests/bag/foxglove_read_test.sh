#!/usr/bin/env bash
# The project's MCAP writer read by independent code: bag_write_fixture writes the known messages
# (write_fixture.cpp) with each compression, node/check_mcap.js reads them with @mcap/core (indexed
# and stream readers) and decodes every message with Foxglove's ros2msg parser and CDR reader,
# comparing field by field; the RiskMap schema must parse like the voxtrav_msgs package's .msg
# files. Negative controls (the checker must fail): one byte of the first "lidar_front" frame name
# changed in the uncompressed file, once with CRC checks (the chunk CRC catches it) and once
# without (the value check must).
# Usage: foxglove_read_test.sh WRITE_FIXTURE NODE_MODULES MSG_DIR
set -euo pipefail
writer="$1"; node_modules="$2"; msg_dir="$3"
here="$(cd "$(dirname "$0")" && pwd)"
[[ -d "$node_modules/@mcap/core" ]] || { echo "FAIL: no $node_modules/@mcap/core (run scripts/setup-deps)"; exit 1; }
export NODE_PATH="$node_modules"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

for c in none lz4 zstd; do
  "$writer" "$out/fixture_$c.mcap" "$c"
  node "$here/node/check_mcap.js" fixture "$out/fixture_$c.mcap" "$c" --msg-dir "$msg_dir"
done

# The first "lidar_front" -> "lidar_frint" in the uncompressed file.
python3 - "$out/fixture_none.mcap" "$out/corrupt.mcap" <<'PY'
import sys
data = bytearray(open(sys.argv[1], "rb").read())
at = data.find(b"lidar_front")
assert at > 0, "no frame_id in the file"
data[at + 8] = ord("i")
open(sys.argv[2], "wb").write(data)
PY
for mode in crc no-crc; do
  args=(); [[ $mode == no-crc ]] && args=(--no-crc)
  if node "$here/node/check_mcap.js" fixture "$out/corrupt.mcap" none "${args[@]}" >"$out/neg.log" 2>&1; then
    echo "FAIL: the checker accepted a corrupted file ($mode)"; cat "$out/neg.log"; exit 1
  fi
  cat "$out/neg.log"
  want="CRC"; [[ $mode == no-crc ]] && want="frame_id"
  grep -q "$want" "$out/neg.log" || { echo "FAIL: the $mode refusal does not name $want"; exit 1; }
done
echo "foxglove_read_test: ok"

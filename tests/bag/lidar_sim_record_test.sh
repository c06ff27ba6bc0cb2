#!/usr/bin/env bash
# voxtrav-lidar-sim --record: the bag holds what the simulator publishes, independently checked
# (node/check_mcap.js recording: @mcap/core and Foxglove's decoders; topics, types, counts, log
# time = header stamp, cloud layout, per-point times), is byte-identical across two runs with the
# same --start-stamp, reads with lz4 too, is read by voxtrav-bag, is still a valid bag when the
# tool is stopped with SIGINT, and a truncated copy is refused with the reason.
# Usage: lidar_sim_record_test.sh LIDAR_SIM VOXTRAV_BAG NODE_MODULES DOMAIN
set -euo pipefail
sim="$1"; bag="$2"; node_modules="$3"; domain="$4"
here="$(cd "$(dirname "$0")" && pwd)"
[[ -d "$node_modules/@mcap/core" ]] || { echo "FAIL: no $node_modules/@mcap/core (run scripts/setup-deps)"; exit 1; }
export NODE_PATH="$node_modules"
out="$(mktemp -d)"
trap 'kill "${sim_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
stamp=1700000000000000000
record() {  # out.mcap [extra args]
  local file="$1"; shift
  "$sim" --count 4 --start-stamp "$stamp" --real-time-factor 100 --transport shm \
    --domain "$domain" --record "$file" "$@" >"$file.log" 2>&1 || { cat "$file.log"; exit 1; }
}
record "$out/a.mcap"
record "$out/b.mcap"
cmp "$out/a.mcap" "$out/b.mcap" || { echo "FAIL: two runs with --start-stamp recorded different bytes"; exit 1; }
record "$out/lz4.mcap" --record-compression lz4
node "$here/node/check_mcap.js" recording "$out/a.mcap" 4 "$stamp" front,back
node "$here/node/check_mcap.js" recording "$out/lz4.mcap" 4 "$stamp" front,back

"$bag" info --json "$out/a.mcap" >"$out/info.json"
/usr/bin/python3 - "$out/info.json" <<'PY'
import json, sys
info = json.load(open(sys.argv[1]))
topics = {t["name"]: t for t in info["topics"]}
assert sorted(topics) == ["/lidar/back/points", "/lidar/front/points", "/odom", "/tf"], topics
for name, t in topics.items():
    assert t["messages"] == 4, (name, t)
    assert t["serialization_format"] == "cdr" and t["definition_encoding"] == "ros2msg", t
assert topics["/odom"]["type"] == "nav_msgs/msg/Odometry"
assert topics["/odom"]["first_ns"] == 1700000000100000000, topics["/odom"]
print("voxtrav-bag info: ok")
PY

# Stopped by SIGINT mid-run: the bag is closed with its summary.
"$sim" --start-stamp "$stamp" --transport shm --domain "$domain" --record "$out/int.mcap" \
  >"$out/int.log" 2>&1 &
sim_pid=$!
sleep 2.5
kill -INT "$sim_pid"
wait "$sim_pid" || { echo "FAIL: voxtrav-lidar-sim exited $? on SIGINT"; cat "$out/int.log"; exit 1; }
sim_pid=""
"$bag" info "$out/int.mcap"
"$bag" info --json "$out/int.mcap" | /usr/bin/python3 -c '
import json, sys
n = [t["messages"] for t in json.load(sys.stdin)["topics"]]
assert len(n) == 4 and min(n) >= 1, n
'

# A truncated copy is refused with the reason.
head -c 500000 "$out/a.mcap" >"$out/cut.mcap"
if "$bag" info "$out/cut.mcap" 2>"$out/cut.err"; then echo "FAIL: a truncated bag was accepted"; exit 1; fi
cat "$out/cut.err"
grep -q "truncated" "$out/cut.err" || { echo "FAIL: the refusal does not say truncated"; exit 1; }
echo "lidar_sim_record_test: ok"

#!/usr/bin/env bash
# voxtrav-replay on bags recorded by voxtrav-lidar-sim (--start-stamp: the same bytes every run):
#   - two replays, and replays with 1 and 2 map threads, write byte-identical files;
#   - the output, read by @mcap/core and decoded by Foxglove's decoders (node/check_replay.js), has
#     one risk cloud and one risk map per sweep with poses (the first has none before it), equal
#     to each other voxel by voxel, diagnostics on message time, the RiskMap schema of the
#     voxtrav_msgs package; --inputs copies the bag's topics;
#   - the same bag as MCAP uncompressed, lz4, zstd, without summary, as .db3 and as a bag
#     directory (with and without metadata.yaml) gives the same output bytes;
#   - --rate 1 takes the bag's duration of wall time and writes the same bytes as --rate 0;
#   - damaged messages in a valid container are counted, and the replay runs to the end;
#   - a truncated MCAP or .db3, corrupted bytes, topics of the wrong type and a bad model are
#     refused with the reason (exit 1, or 2 for the model), never a crash, and leave no output;
#   - voxtrav-risk-listener --bag (what scripts/demo --bag renders from) decodes every risk map and
#     risk cloud of the output, saves the last one as CSV, and refuses a truncated file.
# Usage: replay_bag_test.sh LIDAR_SIM VOXTRAV_REPLAY TEST_TOOL MODEL NODE_MODULES MSG_DIR CONFIG DOMAIN
#                           RISK_LISTENER
set -euo pipefail
sim="$1"; replay="$2"; tool="$3"; model="$4"; node_modules="$5"; msg_dir="$6"; config="$7"
domain="$8"; listener="$9"
here="$(cd "$(dirname "$0")" && pwd)"
[[ -d "$node_modules/@mcap/core" ]] || { echo "FAIL: no $node_modules/@mcap/core (run scripts/setup-deps)"; exit 1; }
export NODE_PATH="$node_modules"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
stamp=1700000000000000000
sweeps=12
maps=$((sweeps - 1))  # sweep 0 has no pose before it: every point is dropped
"$sim" --count "$sweeps" --start-stamp "$stamp" --real-time-factor 100 --transport shm \
  --domain "$domain" --record "$out/sim.mcap" >"$out/sim.log" 2>&1 || { cat "$out/sim.log"; exit 1; }

run() {  # OUT.mcap BAG [args...]
  local o="$1"; shift
  if ! "$replay" "$@" --config "$config" --model "$model" --out "$o" --json >"$o.json" 2>"$o.err"; then
    echo "FAIL: voxtrav-replay $* failed"; cat "$o.err"; exit 1
  fi
}
same() {  # A B what
  cmp "$1" "$2" >/dev/null || { echo "FAIL: $3: $(cmp "$1" "$2" || true)"; exit 1; }
  echo "same bytes: $3"
}

run "$out/t1.mcap" "$out/sim.mcap" --threads 1
run "$out/t1b.mcap" "$out/sim.mcap" --threads 1
run "$out/t2.mcap" "$out/sim.mcap" --threads 2
cat "$out/t1.mcap.json"
same "$out/t1.mcap" "$out/t1b.mcap" "two replays"
same "$out/t1.mcap" "$out/t2.mcap" "1 and 2 map threads"
/usr/bin/python3 - "$out/t1.mcap.json" "$sweeps" "$maps" <<'PY'
import json, sys
r = json.loads(open(sys.argv[1]).read())
assert r["messages"] == 4 * int(sys.argv[2]) and r["risk_maps"] == int(sys.argv[3]), r
assert r["sweeps"] == int(sys.argv[3]) and r["empty_sweeps"] == 1 and r["forced_sweeps"] == 0, r
assert r["incomplete_sweeps"] == 0 and r["diagnostics"] >= 2, r
PY
node "$here/node/check_replay.js" "$out/t1.mcap" "$maps" "$msg_dir"
# Negative control: the checker must refuse the file with one byte changed.
/usr/bin/python3 - "$out/t1.mcap" "$out/t1_bad.mcap" <<'PY'
import sys
d = bytearray(open(sys.argv[1], "rb").read())
d[len(d) // 3] ^= 0x10
open(sys.argv[2], "wb").write(d)
PY
if node "$here/node/check_replay.js" "$out/t1_bad.mcap" "$maps" "$msg_dir" >"$out/neg.log" 2>&1; then
  echo "FAIL: check_replay.js accepted a changed byte"; exit 1
fi
cat "$out/neg.log"
# The listener on the output: every map decoded, both topics the same voxels, the last one saved.
"$listener" --bag "$out/t1.mcap" --json --save "$out/last.csv" >"$out/listen.log"
"$listener" --bag "$out/t1.mcap" --cloud --json >"$out/listen_cloud.log"
cat "$out/listen.log" "$out/listen_cloud.log"
/usr/bin/python3 - "$out/listen.log" "$out/listen_cloud.log" "$out/last.csv" "$maps" <<'PY'
import json, sys
native, cloud = [json.loads(open(p).read().splitlines()[-1]) for p in sys.argv[1:3]]
maps = int(sys.argv[4])
assert native["maps"] == maps and cloud["maps"] == maps, (native, cloud)
assert abs(native["rate_hz"] - 10.0) < 0.01, native  # one map per 100 ms of message time
assert native["voxels"] == cloud["voxels"] > 1000, (native, cloud)
rows = open(sys.argv[3]).read().splitlines()
assert rows[0].startswith("# voxtrav risk map frame=odom ") and len(rows) == 2 + native["voxels"], rows[:2]
PY
head -c 100000 "$out/t1.mcap" >"$out/t1_trunc.mcap"
if "$listener" --bag "$out/t1_trunc.mcap" >"$out/listen_trunc.log" 2>&1; then
  echo "FAIL: voxtrav-risk-listener accepted a truncated bag"; exit 1
fi
grep -q "truncated" "$out/listen_trunc.log" || { echo "FAIL: no reason given"; cat "$out/listen_trunc.log"; exit 1; }
run "$out/in.mcap" "$out/sim.mcap" --inputs --compression lz4
node "$here/node/check_replay.js" "$out/in.mcap" "$maps" "$msg_dir" --inputs "$sweeps"

# The same messages in every storage voxtrav::bag reads.
for f in mcap-none mcap-lz4 mcap-zstd mcap-nosummary db3; do
  ext=mcap; [[ $f == db3 ]] && ext=db3
  "$tool" convert "$out/sim.mcap" "$out/conv_$f.$ext" "$f"
  run "$out/o_$f.mcap" "$out/conv_$f.$ext" --threads 2
  same "$out/t1.mcap" "$out/o_$f.mcap" "input as $f"
done
mkdir "$out/dir"
cp "$out/conv_db3.db3" "$out/dir/rec_0.db3"
run "$out/o_dir.mcap" "$out/dir"
same "$out/t1.mcap" "$out/o_dir.mcap" "input as a bag directory"
cat >"$out/dir/metadata.yaml" <<'YAML'
rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - rec_0.db3
YAML
run "$out/o_meta.mcap" "$out/dir"
same "$out/t1.mcap" "$out/o_meta.mcap" "input as a bag directory with metadata.yaml"

# Real time: the bag spans $sweeps / 10 - 0.1 s of message time (first cloud to last odometry).
run "$out/r1.mcap" "$out/sim.mcap" --rate 1
cat "$out/r1.mcap.json"
/usr/bin/python3 - "$out/r1.mcap.json" <<'PY'
import json, sys
r = json.loads(open(sys.argv[1]).read())
span, wall = r["message_span_s"], r["wall_s"]
assert span > 1.0 and span - 0.02 <= wall <= span + 3.0, f"--rate 1: {wall} s of wall time for {span} s of message time"
PY
same "$out/t1.mcap" "$out/r1.mcap" "--rate 1 and --rate 0"

refused() {  # WANT_EXIT GREP BAG [args...]: refused with the reason, no output left
  local want="$1" pattern="$2"; shift 2
  local rc=0
  "$replay" "$@" --config "$config" --model "${model_override:-$model}" --out "$out/refused.mcap" \
    >"$out/refused.log" 2>&1 || rc=$?
  cat "$out/refused.log"
  [[ $rc -eq $want ]] || { echo "FAIL: voxtrav-replay $* exited $rc, expected $want"; exit 1; }
  grep -q -- "$pattern" "$out/refused.log" || { echo "FAIL: the refusal does not say '$pattern'"; exit 1; }
  [[ ! -e "$out/refused.mcap" ]] || { echo "FAIL: a refused replay left $out/refused.mcap"; exit 1; }
}
head -c 1500000 "$out/sim.mcap" >"$out/cut.mcap"
refused 1 "truncated" "$out/cut.mcap"
head -c 100000 "$out/conv_db3.db3" >"$out/cut.db3"
refused 1 "cut.db3" "$out/cut.db3"
# A byte of the uncompressed bag changed inside the first chunk's records: the chunk CRC refuses
# it when the chunk is read (during the run: the partial output is removed).
/usr/bin/python3 - "$out/conv_mcap-none.mcap" "$out/flip.mcap" <<'PY'
import sys
data = bytearray(open(sys.argv[1], "rb").read())
at = data.find(b"lidar_front", 4096)
assert at > 0
data[at + 3] ^= 0x20
open(sys.argv[2], "wb").write(data)
PY
refused 1 "CRC" "$out/flip.mcap"
# Topics the configuration reads as another type.
sed 's|^  topic: /odom|  topic: /tf|' "$config" >"$out/wrong_type.yaml"
grep -q "topic: /tf" "$out/wrong_type.yaml"
rc=0
"$replay" "$out/sim.mcap" --config "$out/wrong_type.yaml" --model "$model" >"$out/wt.log" 2>&1 || rc=$?
cat "$out/wt.log"
[[ $rc -eq 1 ]] && grep -q "pose.topic" "$out/wt.log" || { echo "FAIL: wrong pose topic type not refused"; exit 1; }
echo "not a model" >"$out/bad.vxw"
model_override="$out/bad.vxw" refused 2 "bad.vxw" "$out/sim.mcap"

# Valid containers of damaged messages (CRCs match): counted as undecodable or rejected, the
# replay goes on to the end.
for seed in 1 2; do
  "$tool" corrupt "$out/sim.mcap" "$out/damaged_$seed.mcap" "$seed"
  run "$out/od_$seed.mcap" "$out/damaged_$seed.mcap"
  cat "$out/od_$seed.mcap.json"
done
# Bytes flipped anywhere in the zstd bag: refused with a reason or replayed, never a crash.
/usr/bin/python3 - "$out/sim.mcap" "$out" <<'PY'
import random, sys
data = open(sys.argv[1], "rb").read()
rng = random.Random(22)
for i in range(6):
    d = bytearray(data)
    for _ in range(3):
        d[rng.randrange(len(d))] ^= 1 << rng.randrange(8)
    open(f"{sys.argv[2]}/fuzz_{i}.mcap", "wb").write(d)
PY
for i in $(seq 0 5); do
  rc=0
  "$replay" "$out/fuzz_$i.mcap" --config "$config" --model "$model" --out "$out/fz.mcap" \
    >"$out/fz.log" 2>&1 || rc=$?
  [[ $rc -eq 0 || $rc -eq 1 ]] || { echo "FAIL: fuzz_$i: exit $rc"; cat "$out/fz.log"; exit 1; }
  if [[ $rc -eq 1 ]]; then
    grep -q "voxtrav-replay: " "$out/fz.log" || { echo "FAIL: fuzz_$i refused without a reason"; exit 1; }
  fi
  echo "fuzz_$i: exit $rc: $(tail -n 1 "$out/fz.log")"
  rm -f "$out/fz.mcap"
done
echo "replay_bag_test: ok"

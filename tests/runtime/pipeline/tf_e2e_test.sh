#!/usr/bin/env bash
# Sensor extrinsics from /tf_static, end to end in separate processes: the same reproducible input
# (voxtrav-lidar-sim with a fixed --start-stamp, seeded single-threaded noise, --count sweeps at a
# fraction of real time so the daemon takes every one) goes through the daemon twice:
#   yaml       the shipped configuration's T_base_sensor for both LiDARs;
#   tf_static  no extrinsic in the YAML; each comes from /tf_static as a three-link chain
#              (base -> mount: the translation, mount -> housing: the rotation, housing -> lidar:
#              identity), the front chain from a static broadcaster started BEFORE the daemon
#              (received as a late joiner: transient local), the back chain, hung from `base_link`
#              (an alias of `base`), from one started AFTER the daemon (live).
# The simulator's own /tf (which also carries base -> lidar_*) is moved to /sim/tf in both runs, so
# the extrinsics exist only on /tf_static in the second. The last risk maps, as
# voxtrav-risk-listener saves them (CSV: voxels and risks as uint8 / 255), must be equal byte for
# byte; --check-config must name the sources; the second run's /diagnostics must report
# extrinsic_front / extrinsic_back = tf_static, the six static links, and no rejected cloud or
# transform.
# Usage: tf_e2e_test.sh SIM VOXTRAV LISTENER TF_HELPER DIAG_LISTENER MODEL DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; listener="$3"; helper="$4"; diag="$5"; model="$6"; domain="$7"
out="$(mktemp -d)"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$out"; }
trap cleanup EXIT
sweeps=5
maps=$((sweeps - 1))  # the first sweep has no pose before it
limit=25

cat >"$out/yaml.yaml" <<EOF
services: {enabled: false}
EOF
cat >"$out/tf_static.yaml" <<EOF
services: {enabled: false}
sensors:
  - {name: front, topic: /lidar/front/points, frame_id: lidar_front, max_points: 28800}
  - {name: back, topic: /lidar/back/points, frame_id: lidar_back, max_points: 28800}
EOF
front=("base front_mount 0.4 0.0 0.1 0 0 0 1"
       "front_mount front_housing 0 0 0 0.7071067811865476 0.0 0.7071067811865476 0.0"
       "front_housing lidar_front 0 0 0 0 0 0 1")
back=("base_link back_mount -0.4 0.0 0.1 0 0 0 1"
      "back_mount back_housing 0 0 0 0.0 -0.7071067811865476 0.0 0.7071067811865476"
      "back_housing lidar_back 0 0 0 0 0 0 1")

for name in yaml tf_static; do
  "$voxtrav" --config "$out/$name.yaml" --model "$model" --check-config >"$out/$name.check" 2>&1 || {
    cat "$out/$name.check"; echo "FAIL: --check-config refused $name.yaml"; exit 1; }
done

wait_for_line() {  # FILE PATTERN SECONDS
  for _ in $(seq 1 $((${3} * 10))); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  return 1
}

# run NAME: one daemon run on $domain, the last map saved to $out/NAME.csv.
run() {
  local name=$1 run_pids=() rc=0
  "$listener" --domain "$domain" --count "$maps" --duration "$limit" --period 10 \
    --save "$out/$name.csv" >"$out/$name.listener" 2>&1 &
  local lpid=$!
  pids+=("$lpid")
  sleep 1.5  # a reliable reader that joins late misses the first maps
  if [[ $name == tf_static ]]; then
    "$helper" static "$domain" "$limit" "${front[@]}" >"$out/front.static" 2>&1 &
    pids+=($!); run_pids+=($!)
    wait_for_line "$out/front.static" "published 3" 10 || { echo "FAIL: front broadcaster"; return 1; }
  fi
  "$voxtrav" --config "$out/$name.yaml" --model "$model" --domain "$domain" --duration "$limit" \
    >"$out/$name.voxtrav.log" 2>&1 &
  local vpid=$!
  pids+=("$vpid")
  wait_for_line "$out/$name.voxtrav.log" "voxtrav: running" 15 || { echo "FAIL: $name: no daemon"; return 1; }
  if [[ $name == tf_static ]]; then
    "$diag" "$domain" "$limit" >"$out/diag.jsonl" 2>"$out/diag.err" &
    pids+=($!); run_pids+=($!)
    # After the daemon: waits for its /tf_static reader, then publishes.
    TF_HELPER_WAIT_READERS=1 "$helper" static "$domain" "$limit" "${back[@]}" >"$out/back.static" 2>&1 &
    pids+=($!); run_pids+=($!)
    wait_for_line "$out/back.static" "published 3" 20 || { echo "FAIL: back broadcaster"; return 1; }
    sleep 0.5
  fi
  "$sim" --domain "$domain" --start-stamp 1700000000000000000 --count "$sweeps" \
    --real-time-factor 0.3 --threads 1 --seed 3 --wait-for-subscribers 20 --tf-topic /sim/tf \
    >"$out/$name.sim" 2>&1 &
  local spid=$!
  pids+=("$spid")
  wait "$lpid" || rc=1
  sleep 1.2  # one more diagnostics period after the last map
  kill -TERM "$vpid" "$spid" "${run_pids[@]}" 2>/dev/null || true
  wait "$vpid" || { echo "$name: voxtrav exited with $?"; rc=1; }
  for p in "$spid" "${run_pids[@]}"; do wait "$p" 2>/dev/null || true; done
  for f in listener voxtrav.log sim; do echo "--- $name.$f"; tail -n 6 "$out/$name.$f" || true; done
  return $rc
}

status=0
run yaml || status=1
run tf_static || status=1
for f in yaml.check tf_static.check front.static back.static diag.err; do
  echo "--- $f"; cat "$out/$f" 2>/dev/null || true
done
[[ $status -eq 0 ]] || { echo "FAIL: a run did not complete"; exit 1; }

/usr/bin/python3 - "$out" "$maps" <<'PY'
import json, re, sys
out, maps = sys.argv[1], int(sys.argv[2])
failures = []
def check(cond, what):
    if not cond: failures.append(what)
a = open(f"{out}/yaml.csv").read()
b = open(f"{out}/tf_static.csv").read()
voxels = len(a.splitlines()) - 2
check(voxels >= 1000, f"only {voxels} voxels in the last risk map")
check(a == b, "the last risk maps differ between YAML and /tf_static extrinsics")
if a != b:
    la, lb = a.splitlines(), b.splitlines()
    print(f"yaml: {la[0]} ({len(la) - 2} voxels)\ntf_static: {lb[0]} ({len(lb) - 2} voxels)")
    diff = sum(1 for x, y in zip(la[2:], lb[2:]) if x != y)
    print(f"rows differing: {diff}")
for name in ("yaml", "tf_static"):
    log = open(f"{out}/{name}.voxtrav.log").read()
    check(re.search(rf"stopped after {maps} risk maps", log) is not None,
          f"{name}: the daemon did not publish exactly {maps} risk maps")
ya = open(f"{out}/yaml.check").read()
tf = open(f"{out}/tf_static.check").read()
check(len(re.findall(r"T_base_sensor translation=.* from yaml", ya)) == 2, "yaml --check-config: sources")
check(len(re.findall(r"T_base_sensor from tf_static \(the static chain base -> lidar_(front|back)", tf)) == 2,
      "tf_static --check-config: sources")
rows = [json.loads(l) for l in open(f"{out}/diag.jsonl") if l.startswith("{")]
check(rows, "no /diagnostics from the tf_static run")
if rows:
    v = rows[-1]["values"]
    check(v.get("extrinsic_front") == "tf_static" and v.get("extrinsic_back") == "tf_static",
          f"diagnostics extrinsics: {v.get('extrinsic_front')}, {v.get('extrinsic_back')}")
    check(v.get("tf_static_links") == "6", f"tf_static_links {v.get('tf_static_links')}")
    check(v.get("tf_rejected") == "0", f"tf_rejected {v.get('tf_rejected')}")
    bad = [k for k in v if re.match(r"rejected_(front|back)_", k)]
    check(not bad, f"rejected clouds: {bad}")
    check(int(v.get("risk_maps", 0)) == maps, f"risk_maps {v.get('risk_maps')}")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print(f"PASS: {maps} risk maps, the last one ({voxels} voxels) equal byte for byte with YAML and "
      f"/tf_static extrinsics")
PY

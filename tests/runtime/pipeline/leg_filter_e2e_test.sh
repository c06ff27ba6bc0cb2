#!/usr/bin/env bash
# The moving self filter end to end, in separate processes (DDS domain given): leg_helper (a robot
# standing still, swinging the hip of data/test_leg.urdf's leg through its LiDAR's view; the
# clouds hold the ground and points inside the leg at each point's time) -> voxtrav (the URDF,
# extrinsic from its `lidar` link) -> voxtrav-risk-listener (the last risk map as CSV) and
# diag_listener (/diagnostics). Two runs:
#   joints     leg_helper --joints also publishes /joint_states: the daemon's
#              points_dropped_self_filtered_moving must rise and the last risk map must have no
#              voxel in the box the leg swings through (odom x -0.45..0.65, y 0.05..0.35,
#              z 0.25..0.95; the ground is at z 0.05) and all 40 ground voxels under it (10 x 4 cells);
#   no_joints  the same without /joint_states (negative control): the leg is mapped (more
#              occupied window voxels, window_voxels) and the risk map's ground under it changes:
#              incomplete, or its mean risk at least 0.03 above the filtered run's,
#              zero moving drops, and the sweeps counted as filtered without joint states.
# Usage: leg_filter_e2e_test.sh VOXTRAV LISTENER LEG_HELPER DIAG_LISTENER MODEL URDF DOMAIN
set -euo pipefail
voxtrav="$1"; listener="$2"; helper="$3"; diag="$4"; model="$5"; urdf="$6"; domain="$7"
out="$(mktemp -d)"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$out"; }
trap cleanup EXIT
limit=25
seconds=7

cat >"$out/config.yaml" <<YAML
services: {enabled: false}
tf: {enabled: false}
robot: {urdf: "$urdf", joint_states_topic: /joint_states}
sensors:
  - {name: front, topic: /lidar/points, frame_id: lidar, max_points: 8000}
YAML
"$voxtrav" --config "$out/config.yaml" --model "$model" --check-config >"$out/check" 2>&1 || {
  cat "$out/check"; echo "FAIL: --check-config refused the configuration"; exit 1; }

wait_for_line() {  # FILE PATTERN SECONDS
  for _ in $(seq 1 $((${3} * 10))); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  return 1
}

run() {  # NAME [--joints]
  local name=$1 flag=${2:-} rc=0
  "$voxtrav" --config "$out/config.yaml" --model "$model" --domain "$domain" --duration "$limit" \
    >"$out/$name.voxtrav.log" 2>&1 &
  local vpid=$!
  pids+=("$vpid")
  wait_for_line "$out/$name.voxtrav.log" "voxtrav: running" 15 || { echo "FAIL: $name: no daemon"; return 1; }
  "$listener" --domain "$domain" --count 1000 --duration $((seconds + 4)) --period 10 \
    --save "$out/$name.csv" >"$out/$name.listener" 2>&1 &
  local lpid=$!
  pids+=("$lpid")
  "$diag" "$domain" $((seconds + 4)) >"$out/$name.diag.jsonl" 2>"$out/$name.diag.err" &
  local dpid=$!
  pids+=("$dpid")
  sleep 1.5
  "$helper" "$domain" "$seconds" $flag >"$out/$name.helper" 2>&1 || rc=1
  wait "$lpid" || true
  wait "$dpid" || true
  kill -TERM "$vpid" 2>/dev/null || true
  wait "$vpid" || { echo "$name: voxtrav exited with $?"; rc=1; }
  for f in helper listener voxtrav.log; do echo "--- $name.$f"; tail -n 4 "$out/$name.$f" || true; done
  return $rc
}

status=0
run joints --joints || status=1
run no_joints || status=1
[[ $status -eq 0 ]] || { echo "FAIL: a run did not complete"; exit 1; }

/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
failures = []
def check(cond, what):
    if not cond: failures.append(what)
result = {}
for name in ("joints", "no_joints"):
    try:
        lines = open(f"{out}/{name}.csv").read().splitlines()
    except OSError:
        failures.append(f"{name}: no risk map saved"); continue
    rows = [l.split(",") for l in lines[2:]]
    vox = [(float(r[0]), float(r[1]), float(r[2])) for r in rows]
    # The ground under the swing (the network's surface voxels there).
    under = [v for v in vox if -0.35 <= v[0] <= 0.55 and 0.05 <= v[1] <= 0.35 and v[2] < 0.2]
    risk_under = [float(r[3]) for r, v in zip(rows, vox)
                  if -0.35 <= v[0] <= 0.55 and 0.05 <= v[1] <= 0.35 and v[2] < 0.2]
    mean_risk = sum(risk_under) / len(risk_under) if risk_under else None
    leg = [v for v in vox if -0.45 <= v[0] <= 0.65 and 0.05 <= v[1] <= 0.35 and 0.25 <= v[2] <= 0.95]
    diag = [json.loads(l) for l in open(f"{out}/{name}.diag.jsonl") if l.startswith("{")]
    v = diag[-1]["values"] if diag else {}
    result[name] = (len(vox), len(leg), v, len(under), mean_risk)
    print(f"{name}: {len(vox)} voxels, {len(leg)} in the leg's box, {len(under)} on the ground "
          f"under it (mean risk {mean_risk}); window_voxels={v.get('window_voxels')} "
          f"points_dropped_self_filtered_moving={v.get('points_dropped_self_filtered_moving')} "
          f"points_dropped_self_filtered={v.get('points_dropped_self_filtered')} "
          f"self_filter_stale_joint_sweeps={v.get('self_filter_stale_joint_sweeps')} "
          f"points_self_filter_no_joints={v.get('points_self_filter_no_joints')} "
          f"joint_states_received={v.get('joint_states_received')} sweeps={v.get('sweeps')} "
          f"risk_maps={v.get('risk_maps')}")
    check(len(vox) >= 500, f"{name}: only {len(vox)} voxels in the last risk map")
if "joints" in result:
    n, leg, v, under, _ = result["joints"]
    check(leg == 0, f"joints: {leg} voxels where the leg swings")
    check(under == 40, f"joints: {under} of the 40 ground voxels under the leg (the leg's shadow)")
    check(int(v.get("points_dropped_self_filtered_moving", 0)) > 1000,
          f"joints: points_dropped_self_filtered_moving {v.get('points_dropped_self_filtered_moving')}")
    check(int(v.get("joint_states_received", 0)) > 100, "joints: joint states not received")
if "no_joints" in result and "joints" in result:
    n, leg, v, under, mean_risk = result["no_joints"]
    # The mapped leg shows as occupied window voxels above the ground and, in the risk map, as a
    # changed ground under it: incomplete, or riskier (an obstacle 0.25-0.95 m over it). The
    # swinging leg adds only about 20 scattered window voxels; the model shipped on 2026-12-25
    # rates the ground under them 0.08 and 0.11 riskier in the two runs measured (older ones
    # more), so the margin is 0.03.
    check(int(v.get("window_voxels", 0)) > int(result["joints"][2].get("window_voxels", 0)),
          "no_joints: no more occupied window voxels than with the leg filtered")
    filtered_risk = result["joints"][4] or 0.0
    check(under < 40 or (mean_risk is not None and mean_risk > filtered_risk + 0.03),
          f"no_joints: the risk map under the leg is unchanged ({under} of 40 voxels, mean risk "
          f"{mean_risk} against {filtered_risk} filtered; the negative control cannot fail the test)")
    check(v.get("points_dropped_self_filtered_moving") == "0",
          f"no_joints: moving drops {v.get('points_dropped_self_filtered_moving')}")
    check(int(v.get("self_filter_stale_joint_sweeps", 0)) > 0, "no_joints: stale sweeps not counted")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print("PASS: the moving self filter drops the swinging leg; without joint states it is mapped")
PY

#!/usr/bin/env bash
# The voxtrav_msgs ROS 2 package sources (ddsidl/ros2/voxtrav_msgs) decode the exact bytes the
# daemon publishes. Three processes: voxtrav-lidar-sim (terrain 42) -> voxtrav (the shipped model)
# -> ddsidl_risk_capture, which records the serialized payloads of 3 RiskMap + PointCloud2 pairs
# (same frame) as a ROS 2 node on Fast DDS's default participant would receive them, with the
# project's own decode of each; then decode_ros2_msg.js decodes them with Foxglove's independent
# .msg parser and CDR reader and compares field for field (and runs its negative controls).
# Usage: ros2_msg_decode_test.sh LIDAR_SIM VOXTRAV CAPTURE MODEL DOMAIN PKG_DIR RISKMAP_IDL
#                                NODE_MODULES PROJECT_VERSION
set -euo pipefail
sim="$1"; voxtrav="$2"; capture="$3"; model="$4"; domain="$5"; pkg="$6"; idl="$7"
node_modules="$8"; version="$9"
here="$(cd "$(dirname "$0")" && pwd)"
if ! command -v node >/dev/null || [[ ! -d "$node_modules/@foxglove/rosmsg2-serialization" ]]; then
  echo "FAIL: node or the npm test packages are missing ($node_modules): run scripts/setup-deps"
  exit 1
fi
out="$(mktemp -d)"
trap 'kill "${vt_pid:-}" "${sim_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT

"$voxtrav" --model "$model" --domain "$domain" --duration 20 >"$out/voxtrav.log" 2>&1 &
vt_pid=$!
"$sim" --terrain 42 --domain "$domain" --duration 20 >"$out/sim.log" 2>&1 &
sim_pid=$!
rc=0
"$capture" --domain "$domain" --out "$out" --pairs 3 --timeout 15 >"$out/capture.log" 2>&1 || rc=$?
kill -INT "$vt_pid" "$sim_pid" 2>/dev/null || true
wait "$vt_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true
for f in capture.log voxtrav.log sim.log; do echo "--- $f"; tail -n 5 "$out/$f" || true; done
[[ $rc -eq 0 ]] || { echo "FAIL: ddsidl_risk_capture exited with $rc"; exit 1; }
ls -l "$out"/*.cdr
NODE_PATH="$node_modules" node "$here/decode_ros2_msg.js" "$pkg" "$idl" "$out" "$version"

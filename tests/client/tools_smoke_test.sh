#!/bin/sh
# Two-process smoke test of the risk-map tools against a synthetic publisher (risk_map_publisher):
# voxtrav-risk-listener (native and --cloud, --json, --save), voxtrav-echo (--type risk_map and a
# risk PointCloud2 found by discovery) and voxtrav-plan (fixed goal, path seen by voxtrav-echo).
#   tools_smoke_test.sh PUBLISHER LISTENER ECHO PLAN DOMAIN SCRATCH
set -eu
pub=$1 listener=$2 echo_tool=$3 plan=$4 domain=$5 scratch=$6
rm -rf "$scratch" && mkdir -p "$scratch"
fail() { echo "FAIL: $*"; for f in "$scratch"/*.out; do echo "== $f"; cat "$f"; done; exit 1; }

"$pub" "$domain" 60 > "$scratch/publisher.out" 2>&1 &
pub_pid=$!
trap 'kill $pub_pid 2>/dev/null || true' EXIT

# --count ends each listener once maps arrived; --duration only bounds a failing run (discovery on
# a loaded machine can take seconds).
"$listener" --domain "$domain" --count 3 --duration 20 --json --save "$scratch/map.csv" > "$scratch/listener.out" 2>&1 \
  || fail "voxtrav-risk-listener exited $?"
grep -q '^{"bench":"risk_listener","maps":[1-9]' "$scratch/listener.out" || fail "no maps in the JSON line"
grep -q '"voxels":3600}' "$scratch/listener.out" || fail "wrong voxel count"
head -1 "$scratch/map.csv" | grep -Eq '^# voxtrav risk map frame=odom stamp_ns=[0-9]+ resolution_m=0\.1 base_x=0\.050000 base_y=0\.050000 base_z=0\.550000 base_yaw=0\.000000$' \
  || fail "CSV header: $(head -1 "$scratch/map.csv")"
sed -n 2p "$scratch/map.csv" | grep -qx 'x,y,z,risk' || fail "CSV columns"
[ "$(wc -l < "$scratch/map.csv")" -eq 3602 ] || fail "CSV rows"
sed -n 3p "$scratch/map.csv" | grep -qx -- '-2.950,-2.950,0.050,0.0980' || fail "CSV row: $(sed -n 3p "$scratch/map.csv")"

"$listener" --cloud --domain "$domain" --count 3 --duration 20 > "$scratch/listener_cloud.out" 2>&1 \
  || fail "voxtrav-risk-listener --cloud exited $?"
grep -q 'voxels 3600  traversable 0.986' "$scratch/listener_cloud.out" || fail "cloud listener line"

"$echo_tool" /voxtrav/risk_map --type risk_map --domain "$domain" --count 2 > "$scratch/echo_native.out" 2>&1 \
  || fail "voxtrav-echo risk_map exited $?"
grep -q 'risk voxels=3600 channels=1 \[risk\]' "$scratch/echo_native.out" || fail "echo native summary"
"$echo_tool" /voxtrav/risk --domain "$domain" --count 2 > "$scratch/echo_cloud.out" 2>&1 \
  || fail "voxtrav-echo cloud exited $?"
grep -q 'risk voxels=3600 channels=1 \[risk\]' "$scratch/echo_cloud.out" || fail "echo cloud summary"

"$echo_tool" /voxtrav/path --type Path --domain "$domain" --count 1 --duration 8 > "$scratch/echo_path.out" 2>&1 &
echo_pid=$!
"$plan" --domain "$domain" --goal 2.5 0 0 --goal-topic '' --duration 4 > "$scratch/plan.out" 2>&1 \
  || fail "voxtrav-plan exited $?"
grep -Eq '^plan 1 map [0-9]+: length [0-9.]+ m' "$scratch/plan.out" || fail "no plan line"
wait $echo_pid || fail "voxtrav-echo /voxtrav/path exited $?"
grep -Eq 'poses=[1-9][0-9]' "$scratch/echo_path.out" || fail "no path poses"
echo "OK"

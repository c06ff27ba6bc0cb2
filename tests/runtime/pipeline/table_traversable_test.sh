#!/usr/bin/env bash
# The shipped model end to end in three processes on the demo scene: voxtrav-lidar-sim walks the
# robot from (-5, 0) towards the table (centre (5, 0), top at 0.95 m, 1.6 x 1.0 m; demo_scene.hpp)
# at 1 m/s for 8 s -> voxtrav (models/voxtrav.vxw, the shipped configuration: fusion and island
# removal on) -> voxtrav-risk-listener, which saves the last risk map (robot at about x = 3 m, the
# table 1.2-2.8 m ahead). Asserts on that map that
#   - the floor under the table (|x - 5| < 0.7, |y| < 0.4, z < 0.3) is there and traversable
#     (min channel risk < 0.5) for at least 80 % of its voxels: the robot fits under it;
#   - nothing at tabletop height over the table's footprint (0.8 < z < 1.05) is traversable: the
#     top does not appear as walkable floor;
#   - the open floor beside the path is traversable for at least 80 % of its voxels.
# Usage: table_traversable_test.sh LIDAR_SIM VOXTRAV LISTENER MODEL DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; listener="$3"; model="$4"; domain="$5"
out="$(mktemp -d)"
trap 'kill "${vt_pid:-}" "${sim_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT

"$voxtrav" --model "$model" --domain "$domain" --duration 16 >"$out/voxtrav.log" 2>&1 &
vt_pid=$!
"$listener" --domain "$domain" --duration 12 --save "$out/last.csv" --json >"$out/listener.log" 2>&1 &
l_pid=$!
sleep 1
"$sim" --domain "$domain" --duration 8 --speed 1.0 --wait-for-subscribers 5 >"$out/sim.log" 2>&1 &
sim_pid=$!
status=0
wait "$l_pid" || status=$?
kill "$vt_pid" "$sim_pid" 2>/dev/null || true
wait "$vt_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true
for f in listener.log voxtrav.log sim.log; do echo "--- $f"; tail -n 5 "$out/$f" || true; done
[[ $status -eq 0 && -s "$out/last.csv" ]] || { echo "FAIL: no risk map saved (listener exit $status)"; exit 1; }

/usr/bin/python3 - "$out/last.csv" <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
meta = dict(kv.split("=", 1) for kv in lines[0].split()[4:])
names = lines[1].split(",")[3:]
rows = [[float(v) for v in l.split(",")] for l in lines[2:]]
def risk(r): return min(r[3:3 + len(names)])
def region(pred): return [r for r in rows if pred(r[0], r[1], r[2])]
def share(rs): return sum(risk(r) < 0.5 for r in rs) / len(rs) if rs else 0.0
under = region(lambda x, y, z: abs(x - 5.0) < 0.7 and abs(y) < 0.4 and z < 0.3)
top = region(lambda x, y, z: abs(x - 5.0) < 0.8 and abs(y) < 0.5 and 0.8 < z < 1.05)
aside = region(lambda x, y, z: 1.0 < abs(y) < 3.0 and z < 0.3)
print(f"robot at x={float(meta['base_x']):.2f}; {len(rows)} voxels, channels {names}")
print(f"under the table: {len(under)} voxels, {share(under):.3f} traversable; "
      f"tabletop height: {len(top)} voxels, {sum(risk(r) < 0.5 for r in top)} traversable; "
      f"floor aside: {len(aside)} voxels, {share(aside):.3f} traversable")
failures = []
if not 1.5 <= float(meta["base_x"]) <= 4.2: failures.append(f"robot at x={meta['base_x']}, not before the table")
if len(under) < 40: failures.append(f"only {len(under)} floor voxels under the table")
if share(under) < 0.8: failures.append(f"floor under the table {share(under):.3f} traversable (< 0.8)")
if any(risk(r) < 0.5 for r in top): failures.append("tabletop voxels come out traversable")
if share(aside) < 0.8: failures.append(f"open floor {share(aside):.3f} traversable (< 0.8)")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print("PASS")
PY

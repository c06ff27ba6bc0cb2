#!/usr/bin/env bash
# voxtrav-lidar-sim -> voxtrav-echo in two processes over one transport.
# Asserts, from echo's JSON reports, that each cloud topic arrives at ~10 Hz with the simulator's
# layout (organized 900 x 32, RoboSense fields, per-point absolute time spanning ~one sweep, most
# rays returning), that odometry and /tf arrive, and that nothing was dropped by the subscriber.
# Usage: lidar_sim_echo_test.sh LIDAR_SIM ECHO shm|udp DOMAIN
set -euo pipefail
sim="$1"; echo_bin="$2"; transport="$3"; domain="$4"
out="$(mktemp -d)"
trap 'kill "${sim_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT

"$sim" --transport "$transport" --domain "$domain" --duration 12 --json >"$out/sim.jsonl" 2>"$out/sim.err" &
sim_pid=$!

echo_topic() {  # topic file [extra args]
  "$echo_bin" "$1" --transport "$transport" --domain "$domain" --json --period 3 --duration 7 \
    --discovery-timeout 5 >"$out/$2" 2>"$out/$2.err"
}
echo_topic /lidar/front/points front.jsonl &
p1=$!
echo_topic /lidar/back/points back.jsonl &
p2=$!
echo_topic /odom odom.jsonl &
p3=$!
echo_topic /tf tf.jsonl &
p4=$!
status=0
for p in $p1 $p2 $p3 $p4; do wait "$p" || status=1; done
kill "$sim_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true

for f in front back odom tf; do
  echo "--- echo $f ($transport)"; cat "$out/$f.jsonl" "$out/$f.jsonl.err" || true
done
echo "--- lidar-sim"; cat "$out/sim.jsonl" "$out/sim.err" || true
[[ $status -eq 0 ]] || { echo "FAIL: an echo process found nothing"; exit 1; }

/usr/bin/python3 - "$out" <<'PY'
import json, re, sys
out = sys.argv[1]
def reports(name):
    rows = [json.loads(l) for l in open(f"{out}/{name}.jsonl") if l.startswith("{")]
    assert rows, f"{name}: no reports"
    return rows
failures = []
def check(cond, what):
    if not cond: failures.append(what)
for name, frame in (("front", "lidar_front"), ("back", "lidar_back")):
    rows = reports(name)
    last = rows[-1]
    full = [r for r in rows[:-1] if r["received"] > 0] or rows
    rate = full[-1]["rate_hz"]
    check(8.0 <= rate <= 12.0, f"{name}: rate {rate} Hz not ~10")
    check(last["received"] >= 50, f"{name}: only {last['received']} clouds in 7 s")
    check(last["dropped"] == 0, f"{name}: {last['dropped']} dropped")
    check(last["type"] == "PointCloud2", f"{name}: type {last['type']}")
    s = last["summary"]
    check(f"frame={frame} 900x32 point_step=32" in s, f"{name}: layout in '{s}'")
    check("fields=[x,y,z,intensity,ring,timestamp]" in s, f"{name}: fields in '{s}'")
    check("time=absolute_seconds" in s, f"{name}: time form in '{s}'")
    m = re.search(r"points=(\d+) non_finite=(\d+) .* span=([\d.]+)ms", s)
    check(m is not None, f"{name}: no decoded summary in '{s}'")
    if m:
        kept, nonfinite, span = int(m[1]), int(m[2]), float(m[3])
        check(kept + nonfinite == 28800, f"{name}: {kept}+{nonfinite} != 28800")
        check(kept > 0.25 * 28800, f"{name}: only {kept} returns")
        check(40.0 <= span <= 100.0, f"{name}: time span {span} ms is not within one sweep")
    check(0.0 < last["age_ms_p50"] < 200.0, f"{name}: age p50 {last['age_ms_p50']} ms")
odom = reports("odom")[-1]
check(odom["type"] == "Odometry" and odom["received"] >= 50, f"odom: {odom}")
check("frame=odom child=base" in odom["summary"], f"odom summary {odom['summary']}")
tf = reports("tf")[-1]
check(tf["type"] == "TFMessage" and "odom->base base->lidar_front base->lidar_back" in tf["summary"],
      f"tf: {tf}")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print("PASS")
PY

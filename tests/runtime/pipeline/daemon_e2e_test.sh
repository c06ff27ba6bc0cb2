#!/usr/bin/env bash
# voxtrav end to end in three processes: voxtrav-lidar-sim (two LiDARs + odometry at 10 Hz) ->
# voxtrav (a random model from voxtrav-model generate) -> voxtrav-echo on /voxtrav/risk and on
# /diagnostics. Asserts from echo's JSON reports that risk maps arrive at ~10 Hz as PointCloud2 in
# the odom frame with fields x, y, z, risk (16-byte points, a plausible voxel count), young
# (stamp = the sweep's newest pose), with nothing dropped; that diagnostics arrive at ~1 Hz at level
# OK; that the daemon, started with --lock-memory, has its memory locked (VmLck in /proc); and that
# it logged its rates and stopped cleanly.
# Usage: daemon_e2e_test.sh LIDAR_SIM VOXTRAV ECHO VOXTRAV_MODEL DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; echo_bin="$3"; model_tool="$4"; domain="$5"
out="$(mktemp -d)"
trap 'kill "${sim_pid:-}" "${vt_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
"$model_tool" generate "$out/model.vxw" >/dev/null

"$voxtrav" --model "$out/model.vxw" --keep-encoder-sets --domain "$domain" --duration 14 \
  --lock-memory >"$out/voxtrav.log" 2>&1 &
vt_pid=$!
"$sim" --domain "$domain" --duration 14 --json >"$out/sim.jsonl" 2>"$out/sim.err" &
sim_pid=$!
"$echo_bin" /voxtrav/risk --domain "$domain" --json --period 4 --duration 9 --discovery-timeout 8 \
  >"$out/risk.jsonl" 2>"$out/risk.err" &
p1=$!
"$echo_bin" /diagnostics --domain "$domain" --json --period 4 --duration 9 --discovery-timeout 8 \
  >"$out/diag.jsonl" 2>"$out/diag.err" &
p2=$!
sleep 4
locked_kb=$(awk '/^VmLck:/ {print $2}' "/proc/$vt_pid/status" 2>/dev/null || echo 0)
status=0
for p in $p1 $p2; do wait "$p" || status=1; done
vt_rc=0
wait "$vt_pid" || vt_rc=$?
kill "$sim_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true

for f in risk.jsonl risk.err diag.jsonl diag.err voxtrav.log sim.jsonl sim.err; do
  echo "--- $f"; cat "$out/$f" || true
done
[[ $status -eq 0 ]] || { echo "FAIL: an echo process found nothing"; exit 1; }
[[ $vt_rc -eq 0 ]] || { echo "FAIL: voxtrav exited with $vt_rc"; exit 1; }
echo "voxtrav VmLck: ${locked_kb:-0} kB"
[[ "${locked_kb:-0}" -gt 10240 ]] || { echo "FAIL: --lock-memory: only ${locked_kb:-0} kB locked"; exit 1; }

/usr/bin/python3 - "$out" <<'PY'
import json, re, sys
out = sys.argv[1]
failures = []
def check(cond, what):
    if not cond: failures.append(what)
def reports(name):
    rows = [json.loads(l) for l in open(f"{out}/{name}.jsonl") if l.startswith("{")]
    assert rows, f"{name}: no reports"
    return rows
risk = reports("risk")
full = [r for r in risk[:-1] if r["received"] > 0] or risk
rate = full[-1]["rate_hz"]
last = risk[-1]
check(8.0 <= rate <= 12.0, f"risk: rate {rate} Hz not ~10")
check(last["received"] >= 60, f"risk: only {last['received']} risk maps in 9 s")
check(last["dropped"] == 0, f"risk: {last['dropped']} dropped by the subscriber")
check(last["type"] == "PointCloud2", f"risk: type {last['type']}")
s = last["summary"]
# echo decodes the risk layout through voxtrav::client: voxel count, channels, traversable share.
# Points = distinct voxels + duplicates (a yaw-rotated window samples a few map voxels twice).
m = re.match(r"frame=odom (\d+)x1 point_step=16 fields=\[x,y,z,risk\] risk voxels=(\d+) channels=1 "
             r"\[risk\] stamp=[\d.]+ traversable=[\d.]+ merged=(\d+)", s)
check(m is not None, f"risk: layout in '{s}'")
if m:
    check(int(m[1]) == int(m[2]) + int(m[3]) and 1000 <= int(m[1]) <= 256000
          and int(m[3]) <= int(m[1]) // 5, f"risk: voxel count in '{s}'")
check(0.0 < last["age_ms_p50"] < 250.0, f"risk: age p50 {last['age_ms_p50']} ms")
diag = reports("diag")
d = diag[-1]
check(d["type"] == "DiagnosticArray" and d["received"] >= 6, f"diagnostics: {d}")
check("[voxtrav: pipeline level=0 '" in d["summary"], f"diagnostics summary {d['summary']}")
log = open(f"{out}/voxtrav.log").read()
hz = [float(x) for x in re.findall(r"voxtrav: ([\d.]+) Hz risk maps", log)]
check(len(hz) >= 8 and max(hz) >= 9.0, f"voxtrav log rates {hz}")
check(re.search(r"stopped after \d+ risk maps", log) is not None, "voxtrav did not stop cleanly")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print(f"PASS: risk maps at {rate} Hz, age p50 {last['age_ms_p50']} ms")
PY

#!/usr/bin/env bash
# Garbage on the wire against every shipped subscriber, in separate processes on one DDS domain:
# voxtrav-lidar-sim (two LiDARs + odometry at 10 Hz, robot standing) -> voxtrav (the shipped model
# and configuration) -> voxtrav-risk-listener (native RiskMap), voxtrav-risk-listener --cloud
# (risk PointCloud2) and voxtrav-plan (native RiskMap, fixed goal, /goal_pose), while
# garbage_publisher, once the daemon's diagnostics count 30 risk maps (the baseline), publishes
# undecodable payloads under the real type names for 10 s at 50 Hz per topic on every topic those
# processes subscribe to: both clouds and /odom (the daemon's inputs, sensor-data QoS),
# /voxtrav/risk, /voxtrav/risk_map and /goal_pose (reliable); it records /diagnostics meanwhile.
# Then every process is stopped with SIGTERM. Asserts:
#   - the daemon keeps its rate: every diagnostics period inside the garbage has risk_rate_hz
#     >= 7 and at least 0.7 x the baseline periods' median; it is alive when the garbage stops
#     and exits 0 ("stopped after N risk maps");
#   - /diagnostics names the rejections: undecodable_front, undecodable_back, undecodable_poses
#     are 0 before the garbage and > 0 (and <= what was sent) after it, with a WARN naming each;
#   - both listeners keep receiving (every full one-second window >= 5 Hz, mean >= 8 Hz), report
#     undecodable > 0 and exit 0; voxtrav-plan receives at least 0.8 x the maps the native
#     listener does, plans paths, reports undecodable risk maps and goals > 0 and exits 0.
# Usage: garbage_e2e_test.sh GARBAGE LIDAR_SIM VOXTRAV LISTENER PLAN MODEL CORPUS DOMAIN
set -euo pipefail
garbage="$1"; sim="$2"; voxtrav="$3"; listener="$4"; plan="$5"; model="$6"; corpus="$7"; domain="$8"
out="$(mktemp -d)"
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$out"' EXIT
t0=$SECONDS

# --duration only bounds a failing run: the garbage publisher's end stops everything.
"$voxtrav" --model "$model" --domain "$domain" --duration 70 >"$out/voxtrav.log" 2>&1 &
vt_pid=$!; pids+=("$vt_pid")
"$sim" --domain "$domain" --duration 70 --speed 0 >"$out/sim.log" 2>&1 &
sim_pid=$!; pids+=("$sim_pid")
"$listener" --domain "$domain" --duration 70 --period 1 >"$out/listener.log" 2>&1 &
l1=$!; pids+=("$l1")
"$listener" --cloud --domain "$domain" --duration 70 --period 1 >"$out/listener_cloud.log" 2>&1 &
l2=$!; pids+=("$l2")
# The robot stands at (-5, 0): the goal is 2 m ahead of it on open floor, across the band under
# the robot that its LiDARs never see (about -0.2 to 0.5 m along its heading). Only a model that
# fills that band with the floor it hides gives a path there (models before the 2026-12-25 one
# did not: docs/training.md, "The robot's blind spot").
"$plan" --domain "$domain" --goal -3 0 0 --duration 70 >"$out/plan.log" 2>&1 &
pl=$!; pids+=("$pl")
"$garbage" --domain "$domain" --corpus "$corpus" --rate 50 --after-maps 30 --wait-matched 35 \
  --duration 10 --tail 2.5 --diagnostics /diagnostics \
  --topic /lidar/front/points=pointcloud2:sensor --topic /lidar/back/points=pointcloud2:sensor \
  --topic /odom=odometry:sensor --topic /voxtrav/risk=pointcloud2 \
  --topic /voxtrav/risk_map=risk_map --topic /goal_pose=pose_stamped \
  >"$out/garbage.jsonl" 2>"$out/garbage.err" &
g=$!; pids+=("$g")

# SIGTERM, then the exit code in $rc; a process still there 10 s later is killed (rc 137).
stop() {
  kill -TERM "$1" 2>/dev/null || true
  for _ in $(seq 100); do kill -0 "$1" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$1" 2>/dev/null || true
  rc=0; wait "$1" || rc=$?
}
g_rc=0; wait "$g" || g_rc=$?
vt_alive=0; kill -0 "$vt_pid" 2>/dev/null && vt_alive=1
stop "$l1"; l1_rc=$rc
stop "$l2"; l2_rc=$rc
stop "$pl"; pl_rc=$rc
stop "$vt_pid"; vt_rc=$rc
kill "$sim_pid" 2>/dev/null || true
wait "$sim_pid" 2>/dev/null || true

for f in garbage.err listener.log listener_cloud.log voxtrav.log sim.log; do
  echo "--- $f"; cat "$out/$f" || true
done
echo "--- plan.log (first and last lines)"; head -n 3 "$out/plan.log" || true; tail -n 3 "$out/plan.log" || true
echo "--- garbage.jsonl (without diagnostics)"; grep -v '"diagnostics"' "$out/garbage.jsonl" || true
echo "exit codes: garbage_publisher $g_rc, listener $l1_rc, listener --cloud $l2_rc, plan $pl_rc," \
     "voxtrav $vt_rc (alive after the garbage: $vt_alive); wall $((SECONDS - t0)) s"

/usr/bin/python3 - "$out" "$g_rc" "$vt_alive" "$vt_rc" "$l1_rc" "$l2_rc" "$pl_rc" <<'PY'
import json, re, statistics, sys
out = sys.argv[1]
g_rc, vt_alive, vt_rc, l1_rc, l2_rc, pl_rc = map(int, sys.argv[2:8])
failures = []
def check(cond, what):
    if not cond: failures.append(what)

events = [json.loads(l) for l in open(f"{out}/garbage.jsonl") if l.startswith("{")]
check(g_rc == 0, f"garbage_publisher exited {g_rc} (a writer did not match or a write failed)")
sent = {e["topic"]: e["sent"] for e in events if e["event"] == "sent"}
check(len(sent) == 6 and all(n > 100 for n in sent.values()), f"garbage sent: {sent}")
stop = next((e["t"] for e in events if e["event"] == "garbage_stop"), None)
diag = [e for e in events if e["event"] == "diagnostics" and e["name"] == "voxtrav: pipeline"]
check(stop is not None and len(diag) >= 10, f"{len(diag)} diagnostics reports, garbage stop {stop}")

# The daemon's rate: baseline periods (before the garbage, maps already flowing) vs periods that lie
# wholly inside the garbage (a period is ~1 s and ends when its report is sent).
def rate(e): return float(e["values"]["risk_rate_hz"])
before = [e for e in diag if e["phase"] == "before" and int(e["values"]["risk_maps"]) > 15]
during = [e for e in diag if e["phase"] == "during" and e["t"] >= 1.2]
base = statistics.median(rate(e) for e in before) if before else 10.0
rates = [rate(e) for e in during]
print(f"daemon risk_rate_hz: baseline {[rate(e) for e in before]} (median {base}), "
      f"under garbage {rates}")
check(len(rates) >= 8, f"only {len(rates)} diagnostics periods inside the garbage")
check(rates and min(rates) >= 7.0 and min(rates) >= 0.7 * base,
      f"daemon rate under garbage {rates} vs baseline {base}")

# The rejections, named: zero before, positive (and no more than sent) after, WARNs naming each input.
def u(e, k): return int(e["values"].get(k, "-1"))
keys = {"undecodable_front": "/lidar/front/points", "undecodable_back": "/lidar/back/points",
        "undecodable_poses": "/odom"}
for e in diag:
    if e["phase"] == "before":
        check(all(u(e, k) == 0 for k in keys), f"undecodable before the garbage: {e['values']}")
last = diag[-1] if diag else {"values": {}, "phase": "none"}
check(last["phase"] == "after", f"no diagnostics after the garbage stopped (last: {last['phase']})")
for k, topic in keys.items():
    check(0 < u(last, k) <= sent.get(topic, 0), f"{k} = {u(last, k)} (sent {sent.get(topic)})")
warns = " | ".join(e["message"] for e in diag if e["level"] == 1)
for part in ("undecodable samples from sensor 'front' (undecodable_front)",
             "undecodable samples from sensor 'back' (undecodable_back)",
             "undecodable pose samples on /odom (undecodable_poses)"):
    check(part in warns, f"no WARN with '{part}'")
extra = ("rejected_poses", "pose_clock_jumps", "poses_received", "write_failures", "native_risk_map_skipped")
print("daemon, last report: " + ", ".join(f"{k}={u(last, k)}" for k in (*keys, *extra)))
# Nothing undecodable got through as a pose (a decoded stale pose would clear the history).
check(u(last, "rejected_poses") == 0 and u(last, "pose_clock_jumps") == 0,
      f"poses: rejected {u(last, 'rejected_poses')}, clock jumps {u(last, 'pose_clock_jumps')}")
check(vt_alive == 1, "voxtrav was not running when the garbage stopped")
check(vt_rc == 0, f"voxtrav exited {vt_rc}")
log = open(f"{out}/voxtrav.log").read()
check(re.search(r"stopped after \d+ risk maps", log) is not None, "voxtrav did not stop cleanly")

# The listeners: one line per second; full windows are those after the first one with maps.
line = re.compile(r"maps (\d+)  ([\d.]+) Hz .*undecodable (\d+)\)")
listener_maps = {}
for name, rc in (("listener", l1_rc), ("listener_cloud", l2_rc)):
    rows = [line.search(l) for l in open(f"{out}/{name}.log")]
    rows = [(int(m[1]), float(m[2]), int(m[3])) for m in rows if m]
    check(rc == 0, f"{name} exited {rc}")
    check(len(rows) >= 10, f"{name}: {len(rows)} report lines")
    if len(rows) < 10: continue
    first = next((i for i, r in enumerate(rows) if r[0] > 0), len(rows))
    full = [r[1] for r in rows[first + 1:-1]]
    print(f"{name}: {rows[-1][0]} maps, window rates {full}, undecodable {rows[-1][2]}")
    check(len(full) >= 10 and min(full) >= 5.0 and statistics.mean(full) >= 8.0,
          f"{name}: window rates {full}")
    check(rows[-1][2] > 0, f"{name}: undecodable {rows[-1][2]}")
    listener_maps[name] = rows[-1][0]

# voxtrav-plan.
plan = open(f"{out}/plan.log").read()
check(pl_rc == 0, f"voxtrav-plan exited {pl_rc}")
m = re.search(r"voxtrav-plan: (\d+) maps, (\d+) plans, (\d+) paths; undecodable samples: (\d+) risk map, "
              r"(\d+) goal", plan)
check(m is not None, "voxtrav-plan: no summary line")
if m:
    maps, plans, paths, bad_maps, bad_goals = map(int, m.groups())
    print(f"voxtrav-plan: {maps} maps, {plans} plans, {paths} paths, undecodable {bad_maps} risk map, "
          f"{bad_goals} goal")
    check(maps >= 0.8 * listener_maps.get("listener", 0) and maps >= 100, f"voxtrav-plan: {maps} maps")
    check(paths > 0, "voxtrav-plan planned no path")
    check(bad_maps > 0 and bad_goals > 0, f"voxtrav-plan undecodable: {bad_maps} risk map, {bad_goals} goal")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print("PASS")
PY

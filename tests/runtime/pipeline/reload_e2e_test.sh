#!/usr/bin/env bash
# Log level and SIGHUP reload of the daemon, in separate processes.
#   1. --log-level warn and SPDLOG_LEVEL=warn each keep every INFO line out of a short run's log
#      (the main run below, at the configured level info, has them); a bad --log-level is refused.
#   2. voxtrav-lidar-sim -> voxtrav (a random model, fusion on) with diag_listener on /diagnostics:
#      - SIGHUP after the file changed postprocess.fusion.enabled to false, fusion.time_constant_s,
#        islands.traversable_risk and map.memory_budget_mb: the diagnostics report fusion off and
#        one settings hand-over within 1.5 s, the map's brick capacity is unchanged, and the log
#        names map.memory_budget_mb as needing a restart (WARN) and the three applied keys;
#      - SIGHUP with a file that does not validate: refused with the reason, nothing changes, risk
#        maps keep coming;
#      - SIGHUP with fusion back on and log.level warn: fusion on again (the table was planned at
#        start), and no INFO line after the reload's own summary line.
# Usage: reload_e2e_test.sh LIDAR_SIM VOXTRAV VOXTRAV_MODEL DIAG_LISTENER DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; model_tool="$3"; listener="$4"; domain="$5"
out="$(mktemp -d)"
trap 'kill "${sim_pid:-}" "${vt_pid:-}" "${diag_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
"$model_tool" generate "$out/model.vxw" >/dev/null
config="$out/voxtrav.yaml"
write_config() {  # write_config FUSION_ENABLED TIME_CONSTANT TRAVERSABLE BUDGET_MB LOG_LEVEL [EXTRA]
  cat >"$config.new" <<EOF
model: {path: $out/model.vxw, keep_encoder_sets: true}
map: {memory_budget_mb: $4}
postprocess:
  fusion: {enabled: $1, time_constant_s: $2}
  islands: {traversable_risk: $3}
services: {save_directory: $out/maps}
log: {level: $5}
${6:-}
EOF
  mv "$config.new" "$config"  # the daemon never reads a half-written file
}
write_config true 0.5 0.5 40 info

# 1. Log level from the command line and the environment.
"$voxtrav" --config "$config" --domain "$domain" --duration 1.2 --log-level warn >"$out/cli.log" 2>&1
SPDLOG_LEVEL=warn "$voxtrav" --config "$config" --domain "$domain" --duration 1.2 >"$out/env.log" 2>&1
bad_rc=0
"$voxtrav" --config "$config" --domain "$domain" --log-level loud >"$out/bad.log" 2>&1 || bad_rc=$?

# 2. Reload while running.
"$voxtrav" --config "$config" --domain "$domain" --duration 16 >"$out/voxtrav.log" 2>&1 &
vt_pid=$!
"$listener" "$domain" 16 >"$out/diag.jsonl" 2>"$out/diag.err" &
diag_pid=$!
"$sim" --domain "$domain" --duration 16 >/dev/null 2>"$out/sim.err" &
sim_pid=$!
now() { date +%s.%N; }
for _ in $(seq 100); do  # until risk maps are reported (at most 10 s)
  if grep -q '"risk_maps": "[1-9]' "$out/diag.jsonl" 2>/dev/null; then break; fi
  sleep 0.1
done
sleep 1.2
t1=$(now)
write_config false 0.25 0.4 48 info
kill -HUP "$vt_pid"
sleep 2.2
t2=$(now)
write_config false 0.25 0.4 48 info "bogus_section: {}"
kill -HUP "$vt_pid"
sleep 1.7
t3=$(now)
write_config true 0.25 0.4 48 warn
kill -HUP "$vt_pid"
sleep 2.8
kill -INT "$vt_pid"
vt_rc=0
wait "$vt_pid" || vt_rc=$?
kill "$diag_pid" "$sim_pid" 2>/dev/null || true
wait "$diag_pid" "$sim_pid" 2>/dev/null || true

for f in cli.log env.log bad.log voxtrav.log; do echo "--- $f"; cat "$out/$f"; done
[[ $vt_rc -eq 0 ]] || { echo "FAIL: voxtrav exited with $vt_rc"; exit 1; }

/usr/bin/python3 - "$out" "$bad_rc" "$t1" "$t2" "$t3" <<'PY'
import json, re, sys
out, bad_rc = sys.argv[1], int(sys.argv[2])
t1, t2, t3 = (float(x) for x in sys.argv[3:6])
failures = []
def check(cond, what):
    if not cond: failures.append(what)
cli, env, bad, log = (open(f"{out}/{n}.log").read() for n in ("cli", "env", "bad", "voxtrav"))
check("[info]" not in cli and "[warning]" in cli, "--log-level warn: INFO lines or no WARN line")
check("[info]" not in env and "[warning]" in env, "SPDLOG_LEVEL=warn: INFO lines or no WARN line")
check(bad_rc != 0 and "loud" in bad, f"--log-level loud: exit {bad_rc}")
check("[info] voxtrav: running" in log, "the configured level info: no INFO line")

diag = [json.loads(l) for l in open(f"{out}/diag.jsonl") if l.startswith("{")]
def between(a, b):
    return [d["values"] for d in diag if a < d["wall"] < b]
start = between(0, t1)
off = between(t1 + 1.5, t3)
on = between(t3 + 1.5, 1e12)
check(start and start[-1]["fusion"] == "on" and start[-1]["settings_applied"] == "0",
      f"before the first reload: {start[-1] if start else None}")
check(off and all(v["fusion"] == "off" and v["settings_applied"] == "1" for v in off),
      f"after the first reload: {[(v['fusion'], v['settings_applied']) for v in off]}")
check(between(t1, t1 + 1.5) and between(t1, t1 + 1.5)[-1]["fusion"] == "off",
      "fusion still on 1.5 s after the first reload")
check(start and off and off[-1]["map_bricks_capacity"] == start[-1]["map_bricks_capacity"],
      "map_bricks_capacity changed")
check(on and all(v["fusion"] == "on" and v["settings_applied"] == "2" for v in on),
      f"after the last reload: {[(v['fusion'], v['settings_applied']) for v in on]}")
alive = between(t2 + 0.3, t3)
check(alive and all(float(v["risk_rate_hz"]) > 0 for v in alive),
      f"risk rate after the refused reload: {[v['risk_rate_hz'] for v in alive]}")

check(re.search(r"\[warning\] voxtrav: reload: map\.memory_budget_mb \(40 -> 48\) needs a restart; "
                r"left unchanged", log) is not None, "no WARN naming map.memory_budget_mb")
check(re.search(r"reloaded \S+: applied postprocess\.fusion\.enabled \(true -> false\), "
                r"postprocess\.fusion\.time_constant_s \(0\.5 -> 0\.25\), "
                r"postprocess\.islands\.traversable_risk \(0\.5 -> 0\.4\); needs a restart: "
                r"map\.memory_budget_mb \(40 -> 48\)", log) is not None, "first reload summary")
check(re.search(r"\[error\] voxtrav: reload refused, the running configuration is unchanged: "
                r"config '\S+': unknown key \(top level\)\.bogus_section", log) is not None,
      "no refusal of the bad file")
last = log.rfind("reloaded ")
check(last > 0 and "log.level ('info' -> 'warn')" in log[last:].split("\n")[0],
      "last reload summary lacks log.level")
check(last > 0 and "[info]" not in log[log.find("\n", last):], "INFO lines after log.level warn")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print(f"PASS: log level from --log-level / SPDLOG_LEVEL; fusion off and on again by SIGHUP "
      f"({len(off)} + {len(on)} diagnostics), map budget refused by name, bad file refused")
PY

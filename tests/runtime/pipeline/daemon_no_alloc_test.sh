#!/usr/bin/env bash
# Whole-process allocation proof: the real daemon (voxtrav, the shipped model) runs under the
# allocation interposer (tests/support/alloc_interposer.cpp, LD_PRELOAD), fed by voxtrav-lidar-sim
# on a private DDS domain, with voxtrav-echo reading /voxtrav/risk, /voxtrav/risk_map and
# /diagnostics (so every writer has a matched reader and sends). After a warm-up the test arms the
# interposer (SIGUSR1), lets at least MIN_MAPS risk maps through every stage (counted from the
# daemon's log: the first total logged after arming to the last before freezing), freezes it
# (SIGUSR2) and stops the daemon. From the interposer's report (every malloc, calloc, realloc,
# memalign family and operator new on every thread, each classified by its call stack) it asserts:
#   - the project's threads (main, vt-assemble, vt-map, vt-map-w1 (map.threads 2 in the shipped
#     configuration), vt-infer, vt-diag, take-*) all exist and made 0 allocations outside Fast DDS
#     ("voxtrav"-attributed);
#   - no other thread made one either;
# and prints what Fast DDS allocated, per thread (not a failure).
# With CTL (voxtrav-ctl), the armed window also holds a save_map, a reset and another save_map call
# (each must succeed): the stage threads still make none, while vt-service, which serves them
# (encodes and writes the files on purpose), is reported but exempt; without CTL vt-service (idle)
# is held to 0 like every other thread.
# The check is shown to fail first: voxtrav-alloc-probe allocates a known pattern on a thread named
# vt-leak (malloc, calloc, realloc, posix_memalign, aligned_alloc, memalign, five operator new
# forms), nothing on vt-quiet and only inside libfastcdr on take-cdr; its report must hold exactly
# those counts and the same check must fail on it, naming vt-leak alone.
# Usage: daemon_no_alloc_test.sh INTERPOSER PROBE LIDAR_SIM VOXTRAV ECHO MODEL DOMAIN MIN_MAPS [RATE_HZ [CTL]]
#   (RATE_HZ: the simulator's sweep rate, default 20; VOXTRAV_ALLOC_KEEP=DIR keeps the report)
set -euo pipefail
interposer="$1"; probe="$2"; sim="$3"; voxtrav="$4"; echo_bin="$5"; model="$6"; domain="$7"
min_maps="$8"; rate="${9:-20}"; ctl="${10:-}"
out="$(mktemp -d)"
echo_pids=()
trap 'kill "${sim_pid:-}" "${vt_pid:-}" "${echo_pids[@]}" 2>/dev/null || true; rm -rf "$out"' EXIT

cat >"$out/check.py" <<'PY'
# check.py REPORT [--expect-probe ROUNDS | --service-calls]: exit 0 if no thread made a
# voxtrav-attributed allocation (with --service-calls, vt-service is exempt).
import json, re, subprocess, sys
report = json.load(open(sys.argv[1]))
probe_rounds = int(sys.argv[3]) if len(sys.argv) > 3 and sys.argv[2] == "--expect-probe" else None
service_calls = len(sys.argv) > 2 and sys.argv[2] == "--service-calls"
failures = []
threads = report["threads"]

def project(t):
    return t["main"] or re.match(r"^(vt-|take-)", t["name"]) is not None

def frame_text(f):
    sym = f.get("symbol")
    if not sym and not f["module"].endswith(".so") and ".so." not in f["module"]:
        try:
            sym = subprocess.run(["addr2line", "-f", "-C", "-e", f["module"], f["offset"]],
                                 capture_output=True, text=True, timeout=20).stdout.split("\n")[0]
        except Exception:
            sym = None
    return f"{f['module'].rsplit('/', 1)[-1]}+{f['offset']} {(sym or '?')[:110]}"

def fastdds_frames(site, n=2):
    """The innermost Fast DDS frames that have a symbol (dladdr: exported symbols only)."""
    named = [f for f in site["frames"] if "libfast" in f["module"] and f.get("symbol")]
    return " <- ".join(f["symbol"].split("(")[0] for f in named[:n]) or "?"

if not report["armed"] or not report["frozen"]:
    failures.append(f"the interposer was not armed and frozen: {report}")
if report["threads_overflow"]:
    failures.append(f"{report['threads_overflow']} threads beyond the interposer's table")
print(f"armed {report['armed_s']:.1f} s, {len(threads)} threads")
print(f"{'tid':>7} {'thread':16} {'voxtrav':>8} {'fastdds':>8} {'fastdds bytes':>14} {'via other code':>14}")
for t in sorted(threads, key=lambda t: (not project(t), t["name"], t["tid"])):
    v, f = t["voxtrav"], t["fastdds"]
    name = t["name"] + (" (main)" if t["main"] else "")
    print(f"{t['tid']:>7} {name:16} {v['allocations']:>8} {f['allocations']:>8} {f['bytes']:>14} "
          f"{f['via_other_code']:>14}")
    for s in sorted(f["sites"], key=lambda s: -s["count"])[:3]:
        print(f"          fastdds x{s['count']} ({s['bytes']} B) in {fastdds_frames(s)}")
    if v["allocations"] and service_calls and t["name"] == "vt-service":
        print(f"          (vt-service served the service calls: its allocations are on demand)")
    elif v["allocations"]:
        kinds = ", ".join(f"{k} {v[k]}" for k in ("malloc", "calloc", "realloc", "memalign", "new") if v[k])
        failures.append(f"thread {t['name']} (tid {t['tid']}{', main' if t['main'] else ''}): "
                        f"{v['allocations']} allocations outside Fast DDS ({kinds}; {v['bytes']} B)")
        for s in v["sites"][:6]:
            print(f"          VOXTRAV x{s['count']} ({s['bytes']} B):")
            for fr in s["frames"][:7]:
                print(f"              {frame_text(fr)}")

if probe_rounds is None:
    names = {t["name"] for t in threads}
    for want in ("vt-assemble", "vt-map", "vt-map-w1", "vt-infer", "vt-diag", "take-front",
                 "take-back", "take-pose"):
        if want not in names:
            failures.append(f"thread {want} missing from the report (threads: {sorted(names)})")
    if not any(t["main"] for t in threads):
        failures.append("the main thread is missing from the report")
else:
    # The probe's exact pattern: the counting is exact and attributes by stack.
    by = {t["name"]: t for t in threads}
    r = probe_rounds
    expect = {"malloc": r, "calloc": r, "realloc": r, "memalign": 3 * r, "new": 5 * r}
    leak = by.get("vt-leak", {}).get("voxtrav", {})
    got = {k: leak.get(k) for k in expect}
    if got != expect:
        print(f"PROBE WRONG: vt-leak counted {got}, expected {expect}")
        sys.exit(3)
    cdr = by.get("take-cdr")
    if not cdr or cdr["fastdds"]["allocations"] != r or cdr["voxtrav"]["allocations"] != 0:
        print(f"PROBE WRONG: take-cdr {cdr and (cdr['voxtrav'], cdr['fastdds'])}, expected {r} fastdds")
        sys.exit(3)
    quiet = by.get("vt-quiet")
    mains = [t for t in threads if t["main"]]
    if (not quiet or quiet["voxtrav"]["allocations"] or quiet["fastdds"]["allocations"] or
            not mains or mains[0]["voxtrav"]["allocations"] or mains[0]["fastdds"]["allocations"]):
        print("PROBE WRONG: vt-quiet or the main thread allocated (or is missing)")
        sys.exit(3)
    if [f for f in failures if "vt-leak" not in f] or len(failures) != 1:
        print("PROBE WRONG: the check should name vt-leak alone:\n  " + "\n  ".join(failures))
        sys.exit(3)
if failures:
    print("FAIL:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("PASS: no thread allocated outside Fast DDS while armed")
PY

echo "=== negative check: voxtrav-alloc-probe (allocates on vt-leak) ==="
rounds=10
VOXTRAV_ALLOC_REPORT="$out/probe.json" LD_PRELOAD="$interposer" "$probe" "$rounds"
probe_rc=0
/usr/bin/python3 "$out/check.py" "$out/probe.json" --expect-probe "$rounds" || probe_rc=$?
if [[ $probe_rc -ne 1 ]]; then
  echo "FAIL: the check did not fail (exactly, on vt-leak) for the probe's allocations (rc $probe_rc)"
  exit 1
fi
echo "ok: the check fails on the probe's vt-leak thread, with exact counts"

echo "=== voxtrav under the interposer, simulator at $rate Hz, >= $min_maps risk maps armed ==="
# Run time bound: warm-up + the armed maps at half the simulator's rate + margin.
budget=$(( 40 + 2 * min_maps / rate ))
# The shipped configuration, with the saves in this test's directory.
printf 'services: {save_directory: %s}\n' "$out/maps" >"$out/voxtrav.yaml"
VOXTRAV_ALLOC_REPORT="$out/voxtrav.json" LD_PRELOAD="$interposer" \
  "$voxtrav" --config "$out/voxtrav.yaml" --model "$model" --domain "$domain" --duration "$budget" \
  >"$out/voxtrav.log" 2>&1 &
vt_pid=$!
"$sim" --domain "$domain" --rate "$rate" --duration "$(( budget + 5 ))" --json >"$out/sim.jsonl" \
  2>"$out/sim.err" &
sim_pid=$!
for topic in /voxtrav/risk /voxtrav/risk_map /diagnostics; do
  "$echo_bin" "$topic" --domain "$domain" --json --period 5 --duration "$(( budget + 5 ))" \
    --discovery-timeout 20 >"$out/echo${topic//\//_}.jsonl" 2>&1 &
  echo_pids+=($!)
done

# Totals from the daemon's once-a-period log line "voxtrav: <rate> Hz risk maps (<total> total)".
totals() { sed -n 's/.*Hz risk maps (\([0-9]*\) total).*/\1/p' "$out/voxtrav.log"; }
latest() { totals | tail -1; }
wait_for() {  # wait_for <what> <condition...>: polls every 0.2 s until the condition holds
  local what="$1"; shift
  local deadline=$(( $(date +%s) + budget ))
  until "$@"; do
    if ! kill -0 "$vt_pid" 2>/dev/null; then echo "FAIL: voxtrav exited while waiting for $what"; cat "$out/voxtrav.log"; exit 1; fi
    if [[ $(date +%s) -ge $deadline ]]; then echo "FAIL: timed out waiting for $what"; tail -5 "$out/voxtrav.log"; exit 1; fi
    sleep 0.2
  done
}
# Warm-up: discovery, the first periods of every stage and of the diagnostics, Fast DDS's pools.
warm=$(( 4 * rate ))
wait_for "$warm warm-up risk maps" eval '[[ "$(latest)" -ge $warm ]] 2>/dev/null'
sleep 2
lines_at_arm=$(totals | wc -l)
kill -USR1 "$vt_pid"
echo "armed at about $(latest) risk maps"
wait_for "the first log line after arming" eval '[[ $(totals | wc -l) -gt $lines_at_arm ]]'
first=$(totals | sed -n "$(( lines_at_arm + 1 ))p")
if [[ -n "$ctl" ]]; then  # service calls while armed: the stages must stay allocation-free
  for call in save reset save; do
    if ! "$ctl" "$call" --domain "$domain" --timeout 20 >>"$out/ctl.log" 2>&1; then
      echo "FAIL: voxtrav-ctl $call failed while armed"; cat "$out/ctl.log"; exit 1
    fi
  done
  echo "service calls while armed: $(tr '\n' ' ' <"$out/ctl.log" | cut -c1-400)"
fi
wait_for "$min_maps armed risk maps" eval '[[ $(( $(latest) - first )) -ge $min_maps ]]'
last=$(latest)
kill -USR2 "$vt_pid"
armed_maps=$(( last - first ))
echo "frozen: $armed_maps risk maps logged while armed ($first -> $last)"
kill -INT "$vt_pid"
vt_rc=0
wait "$vt_pid" || vt_rc=$?
kill "$sim_pid" "${echo_pids[@]}" 2>/dev/null || true
wait "$sim_pid" "${echo_pids[@]}" 2>/dev/null || true

echo "--- voxtrav.log (tail)"; tail -4 "$out/voxtrav.log"
echo "--- sim.err"; cat "$out/sim.err" || true
for f in "$out"/echo_*.jsonl; do echo "--- ${f##*/} (last report)"; tail -1 "$f" | cut -c1-300; done
[[ $vt_rc -eq 0 ]] || { echo "FAIL: voxtrav exited with $vt_rc"; cat "$out/voxtrav.log"; exit 1; }
[[ -s "$out/voxtrav.json" ]] || { echo "FAIL: no interposer report from voxtrav"; exit 1; }
# VOXTRAV_ALLOC_KEEP=DIR keeps the report and the logs.
if [[ -n "${VOXTRAV_ALLOC_KEEP:-}" ]]; then
  mkdir -p "$VOXTRAV_ALLOC_KEEP"
  cp "$out/voxtrav.json" "$out/voxtrav.log" "$out/sim.jsonl" "$VOXTRAV_ALLOC_KEEP/"
fi
grep -q "stopped after" "$out/voxtrav.log" || { echo "FAIL: voxtrav did not stop cleanly"; exit 1; }
echo "=== report: allocations per thread while armed ($armed_maps risk maps) ==="
/usr/bin/python3 "$out/check.py" "$out/voxtrav.json" ${ctl:+--service-calls}

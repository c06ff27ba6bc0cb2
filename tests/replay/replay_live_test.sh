#!/usr/bin/env bash
# Live against replay on the same input: voxtrav-lidar-sim (fixed --start-stamp, half real time so
# the daemon never falls behind) feeds the daemon over DDS and records what it publishes
# (--record); replay_test_tool capture records every risk cloud, risk map and diagnostics message
# the daemon publishes. Then voxtrav-replay runs the recorded bag, and replay_test_tool compare
# requires every captured risk cloud and risk map to equal, byte for byte, the replay's message of
# the same stamp (at least 24 of the 29 frames of each form captured). The two are comparable
# only when the live daemon saw every message and dropped, skipped and timed out nothing (its last
# diagnostics); a live run that was not (a busy machine) is run once more before failing. Negative
# control: a replay with fusion off must differ.
# Usage: replay_live_test.sh LIDAR_SIM VOXTRAV VOXTRAV_REPLAY TEST_TOOL MODEL CONFIG DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; replay="$3"; tool="$4"; model="$5"; config="$6"; domain="$7"
out="$(mktemp -d)"
trap 'kill "${cap_pid:-}" "${vt_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
stamp=1700000000000000000
sweeps=30

attempt() {  # N: one live run, its replay and the comparison; returns compare's exit status
  local n="$1" d="$out/run$1"
  mkdir -p "$d"
  "$tool" capture "$d/live.mcap" "$domain" 12.5 >"$d/capture.log" 2>&1 &
  cap_pid=$!
  "$voxtrav" --config "$config" --model "$model" --domain "$domain" --duration 12 \
    >"$d/voxtrav.log" 2>&1 &
  vt_pid=$!
  sleep 2
  "$sim" --count "$sweeps" --start-stamp "$stamp" --real-time-factor 0.5 --domain "$domain" \
    --wait-for-subscribers 10 --record "$d/bag.mcap" >"$d/sim.log" 2>&1 || { cat "$d/sim.log"; exit 1; }
  wait "$vt_pid" || { echo "FAIL: voxtrav exited $?"; cat "$d/voxtrav.log"; exit 1; }
  wait "$cap_pid" || { echo "FAIL: capture exited $?"; cat "$d/capture.log"; exit 1; }
  vt_pid=""; cap_pid=""
  cat "$d/capture.log"
  "$replay" "$d/bag.mcap" --config "$config" --model "$model" --out "$d/replay.mcap" \
    >"$d/replay.log" 2>&1 || { echo "FAIL: voxtrav-replay exited $?"; cat "$d/replay.log"; exit 1; }
  cat "$d/replay.log"
  local rc=0
  "$tool" compare "$d/live.mcap" "$d/replay.mcap" $((sweeps - 6)) "$sweeps" || rc=$?
  if [[ $rc -ne 0 ]]; then tail -n 5 "$d/voxtrav.log"; return $rc; fi
  # Negative control: a replay with another setting (no temporal fusion) must not compare equal.
  sed '/^  fusion:/,/^  islands:/ s/^    enabled: true/    enabled: false/' "$config" >"$d/nofusion.yaml"
  grep -A1 "^  fusion:" "$d/nofusion.yaml" | grep -q "enabled: false" ||
    { echo "FAIL: could not switch fusion off"; exit 1; }
  "$replay" "$d/bag.mcap" --config "$d/nofusion.yaml" --model "$model" --out "$d/nofusion.mcap" \
    >"$d/nofusion.log" 2>&1 || { cat "$d/nofusion.log"; exit 1; }
  if "$tool" compare "$d/live.mcap" "$d/nofusion.mcap" 1 "$sweeps"; then
    echo "FAIL: a replay without fusion compared equal to the live run"; exit 1
  fi
  return 0
}

rc=0
attempt 1 || rc=$?
if [[ $rc -eq 3 ]]; then
  echo "the live run was not comparable (above); once more"
  rc=0
  attempt 2 || rc=$?
fi
[[ $rc -eq 0 ]] || { echo "FAIL: live and replay differ (exit $rc)"; exit 1; }
echo "replay_live_test: ok"

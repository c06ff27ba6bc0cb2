#!/usr/bin/env bash
# The service's DDS transport between users (issue 20, item 5). The packaged unit runs voxtrav as
# its own system user with VOXTRAV_ARGS from /etc/default/voxtrav (deploy/systemd/voxtrav.default);
# the robot's other DDS processes run as other users with Fast DDS's default transports (shared
# memory + UDP, as every ROS 2 node). Runs, each daemon as uid 61001 and its peers as uid 61002
# (no passwd entries needed; setpriv, so it needs root: skipped otherwise):
#  1. the daemon with the packaged VOXTRAV_ARGS, fed by voxtrav-lidar-sim and read by voxtrav-echo
#     on /voxtrav/risk, both with default transports: at least 30 risk maps must arrive in 9 s;
#  2. the control: the same with VOXTRAV_ARGS empty (the shipped profile, shared memory + UDP):
#     nothing may arrive. Fast DDS 2.9 creates its shared-memory segments and ports mode 0644
#     whatever the umask and group, so a participant of another user cannot open them for writing,
#     and same-host peers prefer shared memory: the data never arrives (discovery, over UDP, does).
#     If this starts to pass, shared memory works between users: revisit voxtrav.default and
#     docs/deploy-jetson.md ("DDS between users").
# Usage: cross_user_test.sh LIDAR_SIM VOXTRAV ECHO VOXTRAV_MODEL DEFAULT_FILE DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; echo_bin="$3"; model_tool="$4"; default_file="$5"; domain="$6"
if [[ $(id -u) -ne 0 ]]; then
  echo "SKIP: needs root to run processes as other users (setpriv)"
  exit 77
fi
packaged_args=$(env -i bash -c "set -a; source '$default_file'; printf '%s' \"\$VOXTRAV_ARGS\"")
echo "VOXTRAV_ARGS from $default_file: '$packaged_args'"
out="$(mktemp -d)"
chmod 0755 "$out"
trap 'kill "${sim_pid:-}" "${vt_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
"$model_tool" generate "$out/model.vxw" >/dev/null
chmod 0644 "$out/model.vxw"
as_user() {  # uid, command...
  local uid="$1"; shift
  setpriv --reuid="$uid" --regid="$uid" --clear-groups env -i PATH=/usr/bin:/bin HOME=/nonexistent "$@"
}

# run NAME DOMAIN ARGS...: prints the number of risk maps the other user's echo received.
run() {
  local name="$1" dom="$2"; shift 2
  as_user 61001 "$voxtrav" --model "$out/model.vxw" --keep-encoder-sets --domain "$dom" --duration 12 \
    "$@" >"$out/$name.voxtrav.log" 2>&1 &
  vt_pid=$!
  as_user 61002 "$sim" --domain "$dom" --duration 12 >"$out/$name.sim.log" 2>&1 &
  sim_pid=$!
  as_user 61002 "$echo_bin" /voxtrav/risk --type PointCloud2 --domain "$dom" --json --period 3 \
    --duration 9 >"$out/$name.echo.jsonl" 2>"$out/$name.echo.err" || true
  wait "$vt_pid" || true
  wait "$sim_pid" || true
  /usr/bin/python3 -c '
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
print(rows[-1]["received"] if rows else 0)' "$out/$name.echo.jsonl"
}

read -r -a args <<<"$packaged_args"
packaged=$(run packaged "$domain" "${args[@]}")
control=$(run control "$((domain + 1))")
for f in packaged.voxtrav.log packaged.echo.jsonl control.voxtrav.log control.echo.jsonl; do
  echo "--- $f"; tail -n 4 "$out/$f" || true
done
echo "risk maps received by another user: packaged arguments $packaged, shared profile $control"
status=0
if [[ "$packaged" -lt 30 ]]; then  # connectivity, not rate (about 80 at 10 Hz)
  echo "FAIL: with the packaged VOXTRAV_ARGS, a peer of another user received $packaged risk maps in 9 s"
  status=1
fi
if [[ "$control" -ne 0 ]]; then
  echo "FAIL: the control received $control risk maps over the shared profile between users:"
  echo "      shared memory now works between users; revisit voxtrav.default and the docs"
  status=1
fi
exit "$status"

# aarch64 builds under qemu-user, shared by scripts/test-arm-runtime (the Debian 12 cross tree) and
# scripts/test-jetpack (the JetPack package installed in a Debian 11 root): which unit tests run
# under qemu, and the three-process smoke run. Source it after lib.sh; do not run it.
#
# VOXTRAV_QEMU_CTEST_SELECT: ctest's arguments selecting the unit tests that run under qemu (each
# test binary through the tree's CMAKE_CROSSCOMPILING_EMULATOR). Not selected:
#  - the labelling tests of sim_pipeline (label "labels": MuJoCo trials, minutes under qemu);
#  - the multi-process shell tests (labels "two_process", "pipeline" and the daemon refusal script:
#    they start the binaries directly; the smoke run below covers that chain under qemu);
#  - soak, fuzz, python and packaging tests, and the `deploy` checks (a host Python script that
#    runs the built tools directly, not through qemu);
#  - MapWindowTest.FastAndAllocationFree and SelfFilterTest.ContainsIsCheapAndDoesNotAllocate:
#    they assert wall-clock bounds (0.5 ms a window, 100 ns a point), which say nothing under
#    emulation;
#  - the robustness and shared-reader tests: they deliver the native risk map through Fast DDS's
#    shared-memory transport (voxtrav's readers take it without data sharing), which aborts under
#    qemu-user (see below); they run natively and under TSan.
VOXTRAV_QEMU_CTEST_SELECT=(
  -LE "soak|fuzz|python|packaging|labels|two_process|pipeline|deploy"
  -E "runtime_pipeline_daemon_refuses_bad_inputs|MapWindowTest\.FastAndAllocationFree|SelfFilterTest\.ContainsIsCheapAndDoesNotAllocate|runtime_pipeline_robustness_test\.|dds_shared_reader_test\."
)

# The smoke run: voxtrav-lidar-sim -> voxtrav -> x86-64 voxtrav-risk-listener (plus, optionally, x86-64
# voxtrav-echo on /voxtrav/risk and /diagnostics) on a private DDS domain over UDP loopback; the
# simulator and the daemon are given as whole command lines (an emulator in front, or none for
# x86-64). The input is byte-identical from run to run: the simulator's stamps start at a fixed
# epoch (--start-stamp), its noise is seeded and single-threaded, it waits for the daemon's readers
# and publishes VOXTRAV_SMOKE_SWEEPS sweeps of 10 Hz at VOXTRAV_SMOKE_RTF of real time, so that an
# emulated daemon takes every one. The shipped int8 model then gives, on each architecture, a
# deterministic last map, which the x86-64 listener saves as CSV: two runs' files must be equal
# byte for byte (same voxels, same uint8 risks, same stamp and frame index).
#
# How DDS runs under qemu-user (Debian 12's qemu 7.2), found by trying:
#  - shared memory does not work: a shared-memory-only participant aborts in the emulated process
#    (a boost.interprocess alignment assertion in Fast DDS's SHM segment), so every process here
#    uses UDP (the tools' --transport udp: the shipped UDPv4 settings, loopback only);
#  - UDP needs one shim: qemu 7.2 does not implement setsockopt(IP_MULTICAST_IF) (ENOPROTOOPT),
#    and Fast DDS then opens no output socket at all (nothing is ever sent). The aarch64 processes
#    get a tiny LD_PRELOAD library (voxtrav_qemu_mcastif_shim) that makes that one call a no-op.
#    Without it the kernel picks the multicast interface by route, so the runs happen in a private
#    network namespace (unshare --net, then voxtrav_smoke_netns) whose only interface is lo, with
#    224.0.0.0/4 routed to lo: no DDS packet can leave the machine, and the runs cannot collide
#    with other DDS programs on the host.
# Rates and latencies under qemu say nothing about a Jetson and are not checked.

# voxtrav_qemu_mcastif_shim <out.so> <aarch64 C compiler> [compiler args...]: builds the shim (see
# above) with the given compiler; it must target the C library the emulated programs run on.
voxtrav_qemu_mcastif_shim() {
  local so=$1; shift
  mkdir -p "$(dirname "$so")"
  cat >"${so%.so}.c" <<'C'
/* Test-only, for qemu-aarch64 7.2, which lacks setsockopt(IP_MULTICAST_IF): see
   scripts/lib-qemu.sh. Makes that one call a no-op; everything else goes to libc. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <netinet/in.h>
#include <sys/socket.h>
int setsockopt(int fd, int level, int name, const void* value, socklen_t length) {
  static int (*real)(int, int, int, const void*, socklen_t);
  if (!real) real = (int (*)(int, int, int, const void*, socklen_t))dlsym(RTLD_NEXT, "setsockopt");
  if (level == IPPROTO_IP && name == IP_MULTICAST_IF) return 0;
  return real(fd, level, name, value, length);
}
C
  "$@" -O2 -shared -fPIC -o "$so" "${so%.so}.c" -ldl
}

# voxtrav_smoke_netns: inside `unshare --net`, brings lo up and routes multicast to it.
voxtrav_smoke_netns() {
  ip link set lo up
  ip route add 224.0.0.0/4 dev lo
}

# voxtrav_smoke_init <x86-64 build dir> <out dir>: the settings of the runs, from the environment:
#   VOXTRAV_SMOKE_SWEEPS=N   sweeps each run publishes (default 6: 5 risk maps; the first sweep
#                            has no pose before it and is dropped, as on a robot)
#   VOXTRAV_SMOKE_RTF=F      the simulator's real-time factor (default 0.1)
#   VOXTRAV_SMOKE_SECONDS=N  time limit of each run (default 90)
# The listeners come from the x86-64 build dir; each run leaves its files in <out dir>.
voxtrav_smoke_init() {
  smoke_hdir=$1
  smoke_out=$2
  smoke_sweeps="${VOXTRAV_SMOKE_SWEEPS:-6}"
  smoke_maps=$((smoke_sweeps - 1))
  smoke_limit="${VOXTRAV_SMOKE_SECONDS:-90}"
  smoke_sim_args=(--transport udp --start-stamp 1700000000000000000 --count "$smoke_sweeps"
                  --real-time-factor "${VOXTRAV_SMOKE_RTF:-0.1}" --threads 1 --seed 3
                  --wait-for-subscribers 60)
}

# voxtrav_smoke_cleanup: stops a run's simulator and daemon if they still run (for an EXIT trap).
voxtrav_smoke_cleanup() {
  kill ${smoke_sim_pid:-} ${smoke_vt_pid:-} 2>/dev/null || true
}

# voxtrav_smoke_run NAME DOMAIN SIM DAEMON [echo]: one run on DOMAIN. SIM and DAEMON name arrays
# holding the simulator's and the daemon's command lines (emulator, program, the daemon's --config
# / --model); the run adds the domain, --transport udp and the limits. With "echo", voxtrav-echo
# also follows /voxtrav/risk and /diagnostics (reports in <out>/NAME.risk.jsonl, NAME.diag.jsonl).
# Leaves <out>/NAME.{csv,listener,voxtrav.log,sim.out,sim.err} and prints their tails; fails if a
# listener failed or the daemon did not exit 0 on SIGTERM.
voxtrav_smoke_run() {
  local name=$1 dom=$2 echo=${5:-} run_rc=0 pids=() vt_rc=0 f
  local -n sim_cmd=$3 daemon_cmd=$4
  local out=$smoke_out hdir=$smoke_hdir
  "$hdir/client/voxtrav-risk-listener" --domain "$dom" --transport udp --count "$smoke_maps" \
    --duration "$smoke_limit" --period 10 --save "$out/$name.csv" >"$out/$name.listener" 2>&1 &
  pids+=($!)
  if [[ $echo == echo ]]; then
    for f in risk:/voxtrav/risk diag:/diagnostics; do
      "$hdir/tools/voxtrav-echo" "${f#*:}" --domain "$dom" --transport udp --json --period 5 \
        --count 2 --duration "$smoke_limit" --discovery-timeout 60 \
        >"$out/$name.${f%%:*}.jsonl" 2>"$out/$name.${f%%:*}.err" &
      pids+=($!)
    done
  fi
  # The listeners start first: a reliable reader that joins late does not get the maps before it,
  # and the risk-map listener must see all of them. Two seconds cover discovery on loopback; the
  # simulator then waits for the daemon's readers before its first sweep.
  sleep 2
  "${daemon_cmd[@]}" --domain "$dom" --transport udp --duration "$smoke_limit" \
    >"$out/$name.voxtrav.log" 2>&1 &
  smoke_vt_pid=$!
  "${sim_cmd[@]}" "${smoke_sim_args[@]}" --domain "$dom" >"$out/$name.sim.out" 2>"$out/$name.sim.err" &
  smoke_sim_pid=$!
  for p in "${pids[@]}"; do wait "$p" || run_rc=1; done
  kill -TERM "$smoke_vt_pid" 2>/dev/null || true
  wait "$smoke_vt_pid" || vt_rc=$?
  kill "$smoke_sim_pid" 2>/dev/null || true
  wait "$smoke_sim_pid" 2>/dev/null || true
  unset smoke_vt_pid smoke_sim_pid
  [[ $vt_rc -eq 0 ]] || { echo "$name: voxtrav exited with $vt_rc"; run_rc=1; }
  for f in listener voxtrav.log sim.err ${echo:+risk.jsonl risk.err diag.jsonl diag.err}; do
    echo "--- $name.$f"; tail -n 8 "$out/$name.$f" || true
  done
  return $run_rc
}

# voxtrav_smoke_check NAME VARIANT: a run made with "echo" delivered risk maps with the daemon's
# layout (frame odom, x,y,z,risk, 16-byte points, a plausible voxel count) and diagnostics, and
# its daemon took the VARIANT kernels and stopped cleanly after one map per sweep.
voxtrav_smoke_check() {
  /usr/bin/python3 - "$smoke_out" "$1" "$2" "$smoke_maps" <<'PY'
import json, re, sys
out, name, expect, maps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
failures = []
def check(cond, what):
    if not cond: failures.append(what)
def reports(kind):
    return [json.loads(l) for l in open(f"{out}/{name}.{kind}.jsonl") if l.startswith("{")]
risk = reports("risk")
check(risk, "risk: no reports")
if risk:
    last = risk[-1]
    check(last["received"] >= 1, f"risk: only {last['received']} risk clouds")
    check(last["type"] == "PointCloud2", f"risk: type {last['type']}")
    s = last["summary"]
    m = re.match(r"frame=odom (\d+)x1 point_step=16 fields=\[x,y,z,risk\] risk voxels=(\d+) channels=1 .* non_finite=0", s)
    check(m is not None, f"risk: layout in '{s}'")
    if m:
        check(int(m[1]) == int(m[2]) and 1000 <= int(m[1]) <= 256000, f"risk: voxel count in '{s}'")
diag = reports("diag")
check(diag and diag[-1]["type"] == "DiagnosticArray" and diag[-1]["received"] >= 1,
      f"diagnostics: {diag[-1] if diag else 'none'}")
log = open(f"{out}/{name}.voxtrav.log").read()
check(f"voxtrav.kernels: variant={expect} " in log, f"daemon did not take the {expect} kernels")
check(re.search(rf"stopped after {maps} risk maps", log) is not None,
      f"voxtrav did not stop cleanly after exactly {maps} risk maps")
if failures:
    print("smoke:\n  " + "\n  ".join(failures)); sys.exit(1)
PY
}

# voxtrav_smoke_compare A B: the last risk maps of runs A and B are equal byte for byte and hold at
# least 1,000 voxels (fewer would make the comparison meaningless); else prints how they differ.
voxtrav_smoke_compare() {
  local a=$smoke_out/$1.csv b=$smoke_out/$2.csv voxels
  voxels=$(( $( (wc -l <"$b") 2>/dev/null || echo 2) - 2 ))
  if [[ -s $a ]] && cmp -s "$a" "$b" && [[ $voxels -ge 1000 ]]; then
    echo "last risk maps equal: $voxels voxels, $(head -1 "$b")"
    return 0
  fi
  echo "last risk maps differ, or too few voxels ($voxels) for a meaningful comparison"
  /usr/bin/python3 - "$a" "$b" <<'PY' || true
import sys
def load(path):
    try:
        lines = open(path).read().splitlines()
    except OSError:
        return None, {}
    return lines[0], {tuple(l.split(",")[:3]): l.split(",")[3:] for l in lines[2:]}
ha, a = load(sys.argv[1])
hb, b = load(sys.argv[2])
print(f"{sys.argv[1]}: {ha} ({len(a)} voxels)\n{sys.argv[2]}: {hb} ({len(b)} voxels)")
common = a.keys() & b.keys()
diff = [k for k in common if a[k] != b[k]]
print(f"voxels only in the first {len(a.keys() - b.keys())}, only in the second {len(b.keys() - a.keys())}, "
      f"different risks {len(diff)} of {len(common)}")
PY
  return 1
}

#!/usr/bin/env bash
# The daemon's ROS 2 services end to end, in separate processes: voxtrav-lidar-sim (5 s of the two
# LiDARs and odometry) -> voxtrav (a random model, services on, save_directory in a temp dir) with
# diag_listener on /diagnostics; once the simulator has stopped (the map and the last risk map stay
# as they are), voxtrav-ctl calls the services:
#   - a service that does not exist: exit 2 within the discovery timeout, the reason on stderr;
#   - save: exit 0, the reply names a .bt that liboctomap reads with exactly the voxels, occupied
#     voxels and nodes the reply states, and a PLY that Open3D's tensor reader loads with a `risk`
#     attribute per voxel, values in [0, 1], as many voxels as the last risk map (output_voxels);
#   - save with the save directory replaced by a file: exit 1, the reason on stderr;
#   - reset: exit 0, the reply's freed bricks = the map_bricks_used before; every /diagnostics
#     message written after the reply has map_fill_percent 0, the first within one diagnostics
#     period (1 s);
#   - save after the reset: an empty tree, and no PLY (no risk map since the reset);
# and the daemon counts 4 requests, 1 failure, 2 saves, 1 reset, and stops cleanly.
# Usage: services_e2e_test.sh LIDAR_SIM VOXTRAV VOXTRAV_CTL VOXTRAV_MODEL DIAG_LISTENER OCTOMAP_READ DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; ctl="$3"; model_tool="$4"; listener="$5"; octomap_read="$6"; domain="$7"
out="$(mktemp -d)"
trap 'kill "${sim_pid:-}" "${vt_pid:-}" "${diag_pid:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
"$model_tool" generate "$out/model.vxw" >/dev/null
maps="$out/maps/run1"  # created by the first save
cat >"$out/voxtrav.yaml" <<EOF
model: {path: $out/model.vxw, keep_encoder_sets: true}
services: {save_directory: $maps}
EOF
now() { date +%s.%N; }
ctl_call() {  # ctl_call NAME ARGS...: runs voxtrav-ctl, keeps stdout/stderr/rc in $out/NAME.*
  local name="$1"; shift
  local rc=0
  "$ctl" "$@" --domain "$domain" >"$out/$name.out" 2>"$out/$name.err" || rc=$?
  echo "$rc" >"$out/$name.rc"
  echo "--- voxtrav-ctl $* -> $rc: $(cat "$out/$name.out") $(cat "$out/$name.err")"
}

"$voxtrav" --config "$out/voxtrav.yaml" --domain "$domain" --duration 26 >"$out/voxtrav.log" 2>&1 &
vt_pid=$!
"$listener" "$domain" 25 >"$out/diag.jsonl" 2>"$out/diag.err" &
diag_pid=$!
"$sim" --domain "$domain" --duration 5 >/dev/null 2>"$out/sim.err" &
sim_pid=$!
wait "$sim_pid" || true
sleep 1.5  # the last sweep through the pipeline; then the map and risk map stay as they are

ctl_call absent reset --service /voxtrav/absent --discovery-timeout 1
ctl_call save1 save
mv "$maps" "$maps.saved" && touch "$maps"  # the save directory is now a file
ctl_call save_fail save
rm "$maps" && mv "$maps.saved" "$maps"
t_before=$(now)
ctl_call reset reset
t_reply=$(now)
sleep 1.7
ctl_call save2 save
sleep 1.3  # one more diagnostics period, with every count
kill -INT "$vt_pid"
vt_rc=0
wait "$vt_pid" || vt_rc=$?
kill "$diag_pid" 2>/dev/null || true  # it flushes every line; stop it with the daemon
wait "$diag_pid" 2>/dev/null || true

bt1=$(grep -o "$maps/[^ ]*\.bt" "$out/save1.out" || true)
ply1=$(grep -o "$maps/[^ ]*_risk\.ply" "$out/save1.out" || true)
bt2=$(grep -o "$maps/[^ ]*\.bt" "$out/save2.out" || true)
"$octomap_read" "$bt1" >"$out/bt1.json" 2>"$out/bt1.err" || echo '{"ok": false}' >"$out/bt1.json"
"$octomap_read" "$bt2" >"$out/bt2.json" 2>"$out/bt2.err" || echo '{"ok": false}' >"$out/bt2.json"
ls -l "$maps" || true
echo "--- voxtrav.log"; cat "$out/voxtrav.log"
echo "--- liboctomap: $(cat "$out/bt1.json") / $(cat "$out/bt2.json")"
[[ $vt_rc -eq 0 ]] || { echo "FAIL: voxtrav exited with $vt_rc"; exit 1; }

/usr/bin/python3 - "$out" "$ply1" "$t_before" "$t_reply" <<'PY'
import json, re, sys
out, ply, t_before, t_reply = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
failures = []
def check(cond, what):
    if not cond: failures.append(what)
def call(name):
    return (int(open(f"{out}/{name}.rc").read()), open(f"{out}/{name}.out").read(),
            open(f"{out}/{name}.err").read())

rc, o, e = call("absent")
check(rc == 2 and "no service '/voxtrav/absent'" in e, f"absent service: rc {rc}, '{e.strip()}'")
rc, o, e = call("save1")
m = re.search(r"map (\S+\.bt) \((\d+) voxels, (\d+) occupied, (\d+) nodes\); risk map (\S+\.ply) "
              r"\((\d+) voxels\)", o)
check(rc == 0 and m is not None, f"save: rc {rc}, '{o.strip()}' '{e.strip()}'")
rc, o, e = call("save_fail")
check(rc == 1 and "cannot create services.save_directory" in e, f"failing save: rc {rc}, '{e.strip()}'")
rc, o, e = call("reset")
r = re.search(r"map and fused risk cleared \((\d+) map bricks freed\)", o)
check(rc == 0 and r is not None, f"reset: rc {rc}, '{o.strip()}' '{e.strip()}'")
rc, o, e = call("save2")
check(rc == 0 and re.search(r"\(0 voxels, 0 occupied, 0 nodes\); risk map: none published", o)
      is not None, f"save after reset: rc {rc}, '{o.strip()}'")

diag = [json.loads(l) for l in open(f"{out}/diag.jsonl") if l.startswith("{")]
check(len(diag) >= 10, f"only {len(diag)} diagnostics messages")
before = [d for d in diag if d["wall"] < t_before]
after = [d for d in diag if d["wall"] > t_reply + 0.05]
check(before and float(before[-1]["values"]["map_fill_percent"]) > 0.0,
      "map_fill_percent was not > 0 before the reset")
check(after and all(float(d["values"]["map_fill_percent"]) == 0.0 for d in after),
      f"map_fill_percent after the reset: {[d['values']['map_fill_percent'] for d in after]}")
check(after and after[0]["wall"] <= t_reply + 1.0 + 0.3,
      f"first diagnostics after the reset {after[0]['wall'] - t_reply if after else None} s after it")
if m and before:
    last = before[-1]["values"]
    check(int(m[6]) == int(last["output_voxels"]),
          f"PLY voxels {m[6]} != output_voxels {last['output_voxels']}")
    if r:
        check(int(r[1]) == int(last["map_bricks_used"]),
              f"bricks freed {r[1]} != map_bricks_used {last['map_bricks_used']}")
if diag:
    v = diag[-1]["values"]
    want = {"service_requests": "4", "service_failures": "1", "maps_saved": "2", "resets": "1",
            "undecodable_service_requests": "0"}
    for k, w in want.items():
        check(v.get(k) == w, f"diagnostics {k} = {v.get(k)}, want {w}")

if m:
    bt = json.load(open(f"{out}/bt1.json"))
    check(bt.get("ok") and bt["voxels"] == int(m[2]) and bt["occupied"] == int(m[3])
          and bt["nodes"] == int(m[4]) and abs(bt["resolution"] - 0.1) < 1e-9 and bt["voxels"] > 10000,
          f"liboctomap read {bt}, the reply says {m[2]} voxels / {m[3]} occupied / {m[4]} nodes")
bt2 = json.load(open(f"{out}/bt2.json"))
check(bt2.get("ok") and bt2["nodes"] == 0 and bt2["voxels"] == 0, f"after reset liboctomap read {bt2}")

if m:
    import numpy as np
    import open3d as o3d
    pc = o3d.t.io.read_point_cloud(ply)
    pos = pc.point["positions"].numpy()
    check("risk" in pc.point, f"PLY attributes: {list(pc.point)}")
    if "risk" in pc.point:
        risk = pc.point["risk"].numpy().reshape(-1)
        check(len(risk) == int(m[6]) == len(pos), f"PLY: {len(risk)} risks, {len(pos)} points, reply {m[6]}")
        check(np.all(np.isfinite(pos)) and np.all((risk >= 0.0) & (risk <= 1.0)),
              f"PLY risk range [{risk.min()}, {risk.max()}]")
        check(risk.std() > 0.0, "PLY risks all equal")
        # Voxel centres on the 0.1 m grid: (k + 0.5) * 0.1.
        frac = np.abs(pos / 0.1 - 0.5 - np.round(pos / 0.1 - 0.5))
        check(frac.max() < 1e-3, f"PLY positions off the voxel centres by {frac.max()} voxels")
        print(f"PLY: {len(risk)} voxels, risk mean {risk.mean():.3f}")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print("PASS: save (.bt read by liboctomap, PLY by Open3D), failing save, reset to map fill 0, "
      "empty save after it")
PY

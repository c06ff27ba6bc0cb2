#!/usr/bin/env bash
# Frames from the TF tree, end to end in separate processes, each run against the same
# reproducible input as a reference run (voxtrav-lidar-sim with a fixed --start-stamp, seeded
# single-threaded noise, --count sweeps at a fraction of real time):
#   reference    clouds in their sensor frames, poses from /odom, YAML extrinsics;
#   odom_clouds  a registration node (tf_helper register) deskews every cloud into odom with the
#                /odom poses and republishes it with frame_id odom (and the odometry), as a driver
#                that registers its points does: the daemon must take them as they are (no
#                deskew; counted in registered_clouds_<sensor>), with the sensors' origins for the
#                rays;
#   tf_pose      pose.source tf: the pose only on /tf as odom -> base_footprint (tf_helper
#                odom-to-tf turns /odom into it, and relays the clouds) plus base_footprint ->
#                base_link (identity) on /tf_static, base_link being an alias of the configured base.
# The last risk maps (voxtrav-risk-listener CSV) must match the reference's: the same stamp, at
# least 99 % of the voxels in common (Jaccard) and a mean risk difference below 0.01 on them.
# (Equality to the last bit is not guaranteed: the registration node rounds each point to float
# after its own double-precision transform, and the pose chain renormalises its quaternion. On
# x86-64 both runs in fact give the reference's map byte for byte; the output says so.)
# /diagnostics must show the clouds taken as registered, the poses received and nothing rejected.
# Usage: tf_frames_e2e_test.sh SIM VOXTRAV LISTENER TF_HELPER DIAG_LISTENER MODEL DOMAIN
set -euo pipefail
sim="$1"; voxtrav="$2"; listener="$3"; helper="$4"; diag="$5"; model="$6"; domain="$7"
out="$(mktemp -d)"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$out"; }
trap cleanup EXIT
sweeps=5
maps=$((sweeps - 1))
limit=15
front_t="0.4 0.0 0.1 0.7071067811865476 0.0 0.7071067811865476 0.0"
back_t="-0.4 0.0 0.1 0.0 -0.7071067811865476 0.0 0.7071067811865476"

cat >"$out/reference.yaml" <<EOF
services: {enabled: false}
EOF
cat >"$out/odom_clouds.yaml" <<EOF
services: {enabled: false}
pose: {topic: /registered/odom}
sensors:
  - {name: front, topic: /registered/front/points, frame_id: lidar_front,
     translation: [0.4, 0.0, 0.1], rotation_xyzw: [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]}
  - {name: back, topic: /registered/back/points, frame_id: lidar_back,
     translation: [-0.4, 0.0, 0.1], rotation_xyzw: [0.0, -0.7071067811865476, 0.0, 0.7071067811865476]}
EOF
cat >"$out/tf_pose.yaml" <<EOF
services: {enabled: false}
pose: {source: tf}
sensors:
  - {name: front, topic: /relay/front/points, frame_id: lidar_front,
     translation: [0.4, 0.0, 0.1], rotation_xyzw: [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]}
  - {name: back, topic: /relay/back/points, frame_id: lidar_back,
     translation: [-0.4, 0.0, 0.1], rotation_xyzw: [0.0, -0.7071067811865476, 0.0, 0.7071067811865476]}
EOF

wait_for_line() {  # FILE PATTERN SECONDS
  for _ in $(seq 1 $((${3} * 10))); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  return 1
}

run() {
  local name=$1 run_pids=() rc=0
  "$listener" --domain "$domain" --count "$maps" --duration "$limit" --period 10 \
    --save "$out/$name.csv" >"$out/$name.listener" 2>&1 &
  local lpid=$!
  pids+=("$lpid")
  "$diag" "$domain" "$limit" >"$out/$name.diag.jsonl" 2>"$out/$name.diag.err" &
  pids+=($!); run_pids+=($!)
  case $name in
    odom_clouds)
      "$helper" register "$domain" "$limit" /registered/odom \
        /lidar/front/points /registered/front/points "$front_t" \
        /lidar/back/points /registered/back/points "$back_t" >"$out/helper.out" 2>&1 &
      pids+=($!); run_pids+=($!) ;;
    tf_pose)
      "$helper" odom-to-tf "$domain" "$limit" odom base_footprint \
        /lidar/front/points /relay/front/points /lidar/back/points /relay/back/points \
        >"$out/helper.out" 2>&1 &
      pids+=($!); run_pids+=($!)
      "$helper" static "$domain" "$limit" "base_footprint base_link 0 0 0 0 0 0 1" \
        >"$out/static.out" 2>&1 &
      pids+=($!); run_pids+=($!) ;;
  esac
  sleep 1  # the listener, a reliable reader, must not join late
  "$voxtrav" --config "$out/$name.yaml" --model "$model" --domain "$domain" --duration "$limit" \
    >"$out/$name.voxtrav.log" 2>&1 &
  local vpid=$!
  pids+=("$vpid")
  wait_for_line "$out/$name.voxtrav.log" "voxtrav: running" 15 || { echo "FAIL: $name: no daemon"; return 1; }
  "$sim" --domain "$domain" --start-stamp 1700000000000000000 --count "$sweeps" \
    --real-time-factor 0.4 --threads 1 --seed 3 --wait-for-subscribers 20 --tf-topic /sim/tf \
    >"$out/$name.sim" 2>&1 &
  local spid=$!
  pids+=("$spid")
  wait "$lpid" || rc=1
  sleep 1.2  # one more diagnostics period after the last map
  kill -TERM "$vpid" "$spid" "${run_pids[@]}" 2>/dev/null || true
  wait "$vpid" || { echo "$name: voxtrav exited with $?"; rc=1; }
  for p in "$spid" "${run_pids[@]}"; do wait "$p" 2>/dev/null || true; done
  for f in listener voxtrav.log sim; do echo "--- $name.$f"; tail -n 6 "$out/$name.$f" || true; done
  return $rc
}

status=0
for name in reference odom_clouds tf_pose; do run "$name" || status=1; done
for f in helper.out static.out; do echo "--- $f"; tail -n 4 "$out/$f" 2>/dev/null || true; done
[[ $status -eq 0 ]] || { echo "FAIL: a run did not complete"; exit 1; }

/usr/bin/python3 - "$out" "$maps" <<'PY'
import json, re, sys
out, maps = sys.argv[1], int(sys.argv[2])
failures = []
def check(cond, what):
    if not cond: failures.append(what)
def load(name):
    lines = open(f"{out}/{name}.csv").read().splitlines()
    stamp = re.search(r"stamp_ns=(\d+)", lines[0])[1]
    return stamp, {tuple(l.split(",")[:3]): float(l.split(",")[3]) for l in lines[2:]}
def last_diag(name):
    rows = [json.loads(l) for l in open(f"{out}/{name}.diag.jsonl") if l.startswith("{")]
    return rows[-1]["values"] if rows else {}
ref_stamp, ref = load("reference")
check(len(ref) >= 1000, f"reference: only {len(ref)} voxels")
for name in ("odom_clouds", "tf_pose"):
    stamp, m = load(name)
    common = ref.keys() & m.keys()
    jaccard = len(common) / max(1, len(ref.keys() | m.keys()))
    diff = sum(abs(ref[k] - m[k]) for k in common) / max(1, len(common))
    print(f"{name}: {len(m)} voxels, Jaccard {jaccard:.4f} with the reference, mean |risk "
          f"difference| {diff:.5f}, identical: {m == ref}")
    check(stamp == ref_stamp, f"{name}: last map stamp {stamp}, reference {ref_stamp}")
    check(jaccard >= 0.99, f"{name}: Jaccard {jaccard:.4f} < 0.99")
    check(diff < 0.01, f"{name}: mean risk difference {diff:.4f}")
    log = open(f"{out}/{name}.voxtrav.log").read()
    check(re.search(rf"stopped after {maps} risk maps", log) is not None,
          f"{name}: the daemon did not publish exactly {maps} risk maps")
    v = last_diag(name)
    check(v, f"{name}: no /diagnostics")
    bad = [k for k in v if re.match(r"rejected_(front|back)_", k)]
    check(not bad, f"{name}: rejected clouds {bad}")
    check(v.get("tf_rejected") == "0", f"{name}: tf_rejected {v.get('tf_rejected')}")
    if name == "odom_clouds":
        for s in ("front", "back"):
            # Every cloud after the first (which has no pose yet and is empty) was taken as registered.
            check(int(v.get(f"registered_clouds_{s}", 0)) >= maps,
                  f"odom_clouds: registered_clouds_{s} = {v.get(f'registered_clouds_{s}')}")
    else:
        check(int(v.get("poses_received", 0)) >= maps and v.get("rejected_poses") == "0",
              f"tf_pose: poses_received {v.get('poses_received')}, rejected {v.get('rejected_poses')}")
        check(v.get("tf_static_links") == "1" and int(v.get("tf_transforms", 0)) >= maps,
              f"tf_pose: tf_static_links {v.get('tf_static_links')}, tf_transforms {v.get('tf_transforms')}")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures)); sys.exit(1)
print(f"PASS: odom-frame clouds and /tf chain poses give the reference's risk maps ({len(ref)} voxels)")
PY

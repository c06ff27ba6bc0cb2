#!/bin/sh
# `voxtrav-sim label` on an OctoMap and on a saved grid: the kinematic backend labels the
# Freiburg building map (a few hundred support voxels), the file says where it came from
# (attribute source), labelling the same map through `voxelize` + `--grid` gives the same labels
# (same digest), and the mujoco backend is refused with a reason.
# Usage: grid_cli_test.sh <voxtrav-sim> <scratch dir> <map.bt>
set -eu
sim="$1"
dir="$2"
map="$3"
rm -rf "$dir"
mkdir -p "$dir"
cd "$dir"
common="--backend kinematic --max-voxels 300 --headings 6 --trials 2 --threads 2 --quiet"
"$sim" label --octomap "$map" $common --out octo.h5 > octo.json
cat octo.json
grep -q '"source":"octomap:' octo.json || { echo "no octomap source in the label summary"; exit 1; }
"$sim" info octo.h5 > octo_info.json
cat octo_info.json
grep -q '"support_voxels":300,"evaluated":300' octo_info.json || { echo "expected 300 evaluated voxels"; exit 1; }
placed=$(sed 's/.*"poses_placed":\([0-9]*\).*/\1/' octo.json)
[ "$placed" -gt 0 ] || { echo "no pose placed on the building floor"; exit 1; }
"$sim" voxelize --octomap "$map" --out grid.h5 > /dev/null
"$sim" label --grid grid.h5 $common --out grid_labels.h5 > /dev/null
"$sim" info grid_labels.h5 | grep -q '"source":"grid:grid.h5"' || { echo "no grid source"; exit 1; }
d1=$("$sim" info octo.h5 | sed 's/.*"digest":"\([0-9a-f]*\)".*/\1/')
d2=$("$sim" info grid_labels.h5 | sed 's/.*"digest":"\([0-9a-f]*\)".*/\1/')
echo "octomap digest $d1, grid digest $d2"
[ "$d1" = "$d2" ] || { echo "labels from --grid differ from --octomap"; exit 1; }
# The mujoco backend (the default) needs primitives: refused with exit status 2 and a reason.
status=0
"$sim" label --octomap "$map" --out mj.h5 2> mj.err || status=$?
cat mj.err
[ "$status" -eq 2 ] || { echo "mujoco on a grid: exit status $status, expected 2"; exit 1; }
grep -q "need --backend kinematic" mj.err || { echo "no reason given"; exit 1; }
[ ! -e mj.h5 ] || { echo "a file was written"; exit 1; }
echo "grid cli: ok"

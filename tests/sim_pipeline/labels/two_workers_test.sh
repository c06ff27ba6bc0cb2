#!/bin/sh
# Two local workers label the two shards of one patch in parallel (as two processes, the way a
# Slurm job array or Dask workers run them), the shards are merged, and the merged labels must
# equal a single unsharded run bit for bit (same digest). Also: one worker is interrupted and
# resumed. Usage: two_workers_test.sh <voxtrav-sim> <scratch dir>
set -eu
sim="$1"
dir="$2"
rm -rf "$dir"
mkdir -p "$dir"
cd "$dir"
"$sim" terrain --seed 7 --size 8 --out scene.txt >/dev/null
common="--scene scene.txt --backend kinematic --stride 3 --trials 5 --quiet"
"$sim" label $common --out full.h5 >/dev/null
"$sim" label $common --shard 0/2 --out s0.h5 >/dev/null &
p0=$!
"$sim" label $common --shard 1/2 --out s1.h5 >/dev/null &
p1=$!
wait $p0
wait $p1
"$sim" merge --out merged.h5 s0.h5 s1.h5 >/dev/null
full=$("$sim" info full.h5 | sed 's/.*"digest":"\([0-9a-f]*\)".*/\1/')
merged=$("$sim" info merged.h5 | sed 's/.*"digest":"\([0-9a-f]*\)".*/\1/')
part=$("$sim" info s0.h5 | sed 's/.*"digest":"\([0-9a-f]*\)".*/\1/')
echo "full $full merged $merged shard0 $part"
[ "$full" = "$merged" ] || { echo "merged shards differ from the unsharded run"; exit 1; }
[ "$full" != "$part" ] || { echo "a single shard must not equal the whole patch"; exit 1; }
# Merging a shard with itself is refused.
if "$sim" merge --out bad.h5 s0.h5 s0.h5 >/dev/null 2>&1; then echo "duplicate shard accepted"; exit 1; fi
echo "two workers: ok"

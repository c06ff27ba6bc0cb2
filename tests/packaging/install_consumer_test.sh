#!/usr/bin/env bash
# Installs the build tree into a scratch prefix, then configures, builds and runs separate CMake
# projects against it, as integrators would:
#   consumer/         find_package(voxtrav) and voxtrav::runtime;
#   client_consumer/  find_package(voxtrav COMPONENTS client) and voxtrav::client / planner, with
#                     the runtime's and simulator's dependencies made unfindable
#                     (CMAKE_DISABLE_FIND_PACKAGE_*): configuring fails if the client component
#                     looks for any of them, and its link line must name none of their libraries.
set -euo pipefail
build_dir="$1"; source_dir="$2"; scratch="$3"
rm -rf "$scratch"
cmake --install "$build_dir" --prefix "$scratch/prefix" >/dev/null
cmake -S "$source_dir/consumer" -B "$scratch/build" -DCMAKE_PREFIX_PATH="$scratch/prefix" \
  -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$scratch/build" >/dev/null
"$scratch/build/consumer"

no_runtime_deps=()
for p in octomap yaml-cpp urdfdom assimp mujoco HDF5; do
  no_runtime_deps+=("-DCMAKE_DISABLE_FIND_PACKAGE_$p=TRUE")
done
cmake -S "$source_dir/client_consumer" -B "$scratch/client_build" -G Ninja --no-warn-unused-cli \
  -DCMAKE_PREFIX_PATH="$scratch/prefix" -DCMAKE_BUILD_TYPE=Release "${no_runtime_deps[@]}" >/dev/null
cmake --build "$scratch/client_build" >/dev/null
link=$(ninja -C "$scratch/client_build" -t commands client_consumer | tail -n 1)
for lib in octomap mujoco assimp hdf5 yaml-cpp urdfdom voxtrav_runtime voxtrav_kernels \
           voxtrav_weights_format voxtrav_sim_pipeline; do
  if grep -q -- "$lib" <<<"$link"; then
    echo "client_consumer links $lib: $link" >&2
    exit 1
  fi
done
"$scratch/client_build/client_consumer"

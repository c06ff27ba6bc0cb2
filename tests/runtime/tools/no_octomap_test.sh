#!/usr/bin/env bash
# The daemon does not need liboctomap: OctoMap interop lives in voxtrav::octomap_interop
# (interop/), which neither voxtrav::runtime nor the `voxtrav` tool links.
# Fails if LINKS (the comma-separated libraries CMake links DAEMON with, transitively, as
# tests/runtime/tools/CMakeLists.txt computes them) names an OctoMap library or target (octomap,
# octomath, voxtrav::octomap_*);
# if DAEMON names liboctomap / liboctomath in its dynamic section (readelf -d: NEEDED), gets one
# through another library (ldd, when this host can load the binary) or holds octomap:: symbols
# linked in statically (readelf -s). CONTROL, a binary that does link liboctomap, must be flagged by
# the same ELF checks, so the test cannot pass by not seeing the library.
# Usage: no_octomap_test.sh DAEMON CONTROL LINKS
set -euo pipefail
daemon="$1"; control="$2"; links="$3"

if [[ ",$links," != *",voxtrav_runtime,"* ]]; then
  echo "FAIL: the link closure '$links' does not even hold voxtrav_runtime"; exit 1
fi
if grep -q -i -E '(^|,)[^,]*octo(map|math)[^,]*(,|$)' <<<"$links"; then
  echo "FAIL: CMake links the daemon with OctoMap: $links"; exit 1
fi

# Prints the liboctomap evidence found in one binary (nothing if none).
octomap_evidence() {
  readelf -d "$1" | grep -E 'NEEDED.*liboctom' || true
  if ldd "$1" >/dev/null 2>&1; then ldd "$1" | grep -E 'liboctom' || true; fi
  readelf -sW "$1" | grep -E '[0-9]+: .*_ZN7octomap' | head -3 || true
}

needed=$(readelf -d "$daemon" | grep -c NEEDED || true)
if [[ "$needed" -eq 0 ]]; then
  echo "FAIL: readelf -d found no NEEDED entries in $daemon (not a dynamic ELF?)"; exit 1
fi
control_found=$(octomap_evidence "$control")
if [[ -z "$control_found" ]]; then
  echo "FAIL: the check finds no liboctomap in the control $control either"; exit 1
fi
found=$(octomap_evidence "$daemon")
if [[ -n "$found" ]]; then
  echo "FAIL: $daemon needs liboctomap:"; echo "$found"; exit 1
fi
echo "ok: $daemon ($needed NEEDED entries) has no liboctomap; the control has:"
echo "$control_found" | head -3

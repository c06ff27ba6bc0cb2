# Shared by scripts/*: configure and build one build tree. Source it; do not run it.
#   voxtrav_build <build-dir> [cmake args...]   configure (once) and build everything
#   voxtrav_build_targets <build-dir> <target...>
set -euo pipefail

VOXTRAV_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VOXTRAV_JOBS="${VOXTRAV_JOBS:-$(nproc)}"
# Build trees at the same depth under the checkout share ccache entries (paths made relative).
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$VOXTRAV_ROOT}"

voxtrav_configure() {
  local dir="$1"; shift
  local launcher=()
  if command -v ccache >/dev/null 2>&1; then
    launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  fi
  local generator=()
  if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
  if [[ ! -f "$dir/CMakeCache.txt" ]]; then
    cmake -S "$VOXTRAV_ROOT" -B "$dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
      "${launcher[@]}" "$@"
  else
    cmake -S "$VOXTRAV_ROOT" -B "$dir" "$@" >/dev/null
  fi
}

voxtrav_build() {
  local dir="$1"; shift
  voxtrav_configure "$dir" "$@"
  cmake --build "$dir" -j "$VOXTRAV_JOBS"
}

voxtrav_build_targets() {
  local dir="$1"; shift
  cmake --build "$dir" -j "$VOXTRAV_JOBS" --target "$@"
}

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

# The Debian archive's base URI as the system's apt configuration names it (the repository with
# Label "Debian", i.e. neither security nor a third party), so that private apt roots (other
# Debian releases, other architectures) use the same mirror. No mirror host names in the tree.
voxtrav_debian_archive() {
  local uri sudo=""
  [[ $(id -u) -eq 0 ]] || sudo=sudo
  for attempt in 1 2; do
    uri=$(apt-get indextargets --format '$(LABEL) $(REPO_URI)' 2>/dev/null | awk '$1 == "Debian" { print $2; exit }')
    [[ -n "$uri" || $attempt -eq 2 ]] && break
    $sudo apt-get update -q >/dev/null  # no package lists yet (a fresh machine)
  done
  if [[ -z "$uri" ]]; then
    echo "no Debian archive in the system's apt sources (run apt-get update first)" >&2
    return 1
  fi
  echo "${uri%/}"
}

# A private apt configuration for another Debian release (or architectures) than the system's:
# its own sources list on voxtrav_debian_archive's mirror, state and cache under <apt-dir>; the
# system's apt sources, lists and installed packages are not touched.
#   voxtrav_private_apt <apt-dir> <suite> <arch>[,<arch>...] [src]
# (the first architecture is native; "src" adds the suite's source packages, for apt-get source)
# Runs apt-get update and sets the array VOXTRAV_APT_OPTS: `apt-get "${VOXTRAV_APT_OPTS[@]}" ...`,
# `apt-cache "${VOXTRAV_APT_OPTS[@]}" ...` then use the private configuration. Its dpkg status
# file (<apt-dir>/state/status) starts empty: apt-get install --download-only resolves every
# dependency as if nothing were installed.
voxtrav_private_apt() {
  local dir="$1" suite="$2" archs="$3" src="${4:-}" archive
  mkdir -p "$dir/etc/sources.list.d" "$dir/etc/preferences.d" "$dir/etc/apt.conf.d" \
    "$dir/state/lists/partial" "$dir/cache/archives/partial"
  touch "$dir/state/status"
  archive=$(voxtrav_debian_archive)
  echo "deb [arch=$archs signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] $archive $suite main" \
    >"$dir/etc/sources.list"
  if [[ $src == src ]]; then
    echo "deb-src [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] $archive $suite main" \
      >>"$dir/etc/sources.list"
  fi
  VOXTRAV_APT_OPTS=(-o "Dir::Etc=$dir/etc" -o "Dir::State=$dir/state" -o "Dir::Cache=$dir/cache"
                    -o "Dir::State::status=$dir/state/status"
                    -o "APT::Architecture=${archs%%,*}" -o "APT::Architectures=$archs")
  apt-get "${VOXTRAV_APT_OPTS[@]}" update -q >/dev/null
}

# Fetches .debs with the private configuration into <dir> (apt-get download: exactly the named
# packages, no dependencies). As root apt drops privileges to _apt, which must write there.
#   voxtrav_private_apt_download <dir> <package[:arch][=version]...>
voxtrav_private_apt_download() {
  local dir="$1"; shift
  mkdir -p "$dir"
  chmod 777 "$dir"
  (cd "$dir" && apt-get "${VOXTRAV_APT_OPTS[@]}" download -q "$@" 2>&1 | grep -v "unsandboxed" || true)
}

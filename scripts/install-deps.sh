#!/usr/bin/env bash
# Installs what metabeam needs to build, test and (with --bench) benchmark: Debian packages, then
# the npm packages of package.json (Plotly.js for the HTML report, playwright-core for its check).
# Idempotent: packages already present are skipped, apt is not touched when nothing is missing,
# and npm runs only when node_modules is older than package-lock.json.
#
#   scripts/install-deps.sh           build + tests
#   scripts/install-deps.sh --bench   also Google Benchmark's peers (GNU Octave + control package)
#   scripts/install-deps.sh --fuzz    also Clang, libFuzzer and LLVM's OpenMP (scripts/fuzz.sh and
#                                     the tsan preset)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(
  build-essential cmake pkg-config git clang-format python3
  libeigen3-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev libspectra-dev libfftw3-dev libmatio-dev libhdf5-dev
  zlib1g-dev libceres-dev libcpp-httplib-dev
  python3-numpy python3-scipy
  pybind11-dev python3-pybind11 python3-venv python3-setuptools python3-pytest python3-matplotlib
  jupyter-nbconvert python3-ipykernel
)
for arg in "$@"; do
  case "$arg" in
    --bench) packages+=(octave octave-control) ;;
    --fuzz) packages+=(clang-14 libfuzzer-14-dev libomp-14-dev) ;;
    *) echo "install-deps.sh: unknown option '$arg' (expected --bench or --fuzz)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js is asked for by command, not by package: a node from another packaging (e.g. a newer
# upstream build that ships its own npm) is left alone.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
apt_updated=false
apt_update() {
  if [ "$apt_updated" = false ]; then
    "${sudo_cmd[@]}" apt-get update -qq
    apt_updated=true
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all Debian packages present"
else
  echo "install-deps.sh: installing ${missing[*]}"
  apt_update
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# Chromium serves only the browser check of the HTML report, which skips without it; so a failed
# install warns and the script goes on, since nothing else needs the browser.
if [ -x /usr/bin/chromium ]; then
  echo "install-deps.sh: chromium present"
else
  echo "install-deps.sh: installing chromium"
  if ! { apt_update && "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends chromium; }; then
    echo "install-deps.sh: WARNING: could not install Debian's chromium;" \
      "the browser check of the HTML report (ReportBrowserCheck) will be skipped" >&2
  fi
fi

# npm ci reinstalls node_modules from scratch, so it runs only when the lock file changed since the
# last install (npm writes node_modules/.package-lock.json at the end of each install).
if [ -f "$root/node_modules/.package-lock.json" ] &&
  [ "$root/node_modules/.package-lock.json" -nt "$root/package-lock.json" ]; then
  echo "install-deps.sh: npm packages present"
else
  echo "install-deps.sh: installing npm packages from package-lock.json"
  (cd "$root" && npm ci --no-audit --no-fund)
fi

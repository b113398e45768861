#!/usr/bin/env bash
# Sets metabeam up on a fresh Debian 12 machine and runs the main job or the tests.
#
#   scripts/quickstart.sh run    install dependencies, build (release), run the seed project
#   scripts/quickstart.sh test   install dependencies, build (release), run the test suite
#
# Re-running is cheap: installed packages and an up-to-date build are left as they are.
# With CI=true the build treats warnings as errors.
set -euo pipefail
cd "$(dirname "$0")/.."

mode="${1:-}"
case "$mode" in
  run|test) ;;
  *) echo "usage: scripts/quickstart.sh run|test" >&2; exit 2 ;;
esac

scripts/install-deps.sh
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
mkdir -p build
cmake --preset release -DMETABEAM_WERROR="$werror" > build/configure.log 2>&1 || {
  cat build/configure.log >&2; exit 1; }
if [ "$mode" = run ]; then
  cmake --build --preset release -j"$(nproc)" --target metabeam_cli
  ./build/release/metabeam run examples/seed.toml --out build/seed-results
else
  cmake --build --preset release -j"$(nproc)"
  ctest --preset release -j"$(nproc)"
fi

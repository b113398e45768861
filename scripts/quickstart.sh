#!/usr/bin/env bash
# Sets metabeam up on a fresh Debian 12 machine and runs the main job or the tests.
#
#   scripts/quickstart.sh run    install dependencies, build (release), run the seed project into
#                                out/seed/ (report.html and the data behind it)
#   scripts/quickstart.sh test   install dependencies, build (release), run the test suite, then
#                                build the asan preset and run the whole suite again under
#                                AddressSanitizer and UndefinedBehaviorSanitizer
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
  cmake --build --preset release -j"$(nproc)" --target metabeam_cli _metabeam
  scripts/python-setup.sh
  ./build/release/metabeam run examples/seed.toml --out out/seed
  echo "Open $(pwd)/out/seed/report.html in a browser (it works offline)."
else
  cmake --build --preset release -j"$(nproc)"
  scripts/python-setup.sh
  ctest --preset release -j"$(nproc)"
  # The whole suite again under AddressSanitizer and UndefinedBehaviorSanitizer, with the
  # fuzzing corpora replayed (docs/reliability.md, "Sanitizers and fuzzing").
  echo "-- the whole test suite again under the asan preset (AddressSanitizer, UBSan)"
  cmake --preset asan -DMETABEAM_WERROR="$werror" > build/configure-asan.log 2>&1 || {
    cat build/configure-asan.log >&2; exit 1; }
  cmake --build --preset asan -j"$(nproc)"
  ctest --preset asan -j"$(nproc)"
fi

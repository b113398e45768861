#!/usr/bin/env bash
# Sets metabeam up on a fresh Debian 12 machine and runs the main job or the tests.
#
#   scripts/quickstart.sh run    install dependencies, build (release), run the seed project into
#                                out/seed/ (report.html and the data behind it)
#   scripts/quickstart.sh test   install dependencies, build (release), run the test suite, then
#                                the file readers' tests and the fuzzing corpora again under the
#                                asan preset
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
# What the test command runs again under the sanitizers: the io module's tests (the readers of
# files from elsewhere, the output layer, the input reader) and the replayed fuzzing corpora.
asan_tests='^(Uff58Test|FrfMatTest|FrfCsvTest|FrfDataTest|FrfFileTest|MatArraysTest|TextTest|AtomicFileTest|OutputTest|InputTest|TemporaryPathsTest|PlantJsonTest|ProjectTest|ProjectLimitsTest|TransmissibilityCsvTest)\.|^fuzz\.replay\.'
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
mkdir -p build
cmake --preset release -DMETABEAM_WERROR="$werror" > build/configure.log 2>&1 || {
  cat build/configure.log >&2; exit 1; }
if [ "$mode" = run ]; then
  cmake --build --preset release -j"$(nproc)" --target metabeam_cli
  ./build/release/metabeam run examples/seed.toml --out out/seed
  echo "Open $(pwd)/out/seed/report.html in a browser (it works offline)."
else
  cmake --build --preset release -j"$(nproc)"
  ctest --preset release -j"$(nproc)"
  # The file readers and the output layer again under AddressSanitizer and
  # UndefinedBehaviorSanitizer, with the fuzzing corpora replayed (docs/reliability.md,
  # "Sanitizers and fuzzing"); `ctest --preset asan` runs the whole suite there.
  echo "-- the file readers, the output layer and the fuzzing corpora under the asan preset"
  cmake --preset asan -DMETABEAM_WERROR="$werror" > build/configure-asan.log 2>&1 || {
    cat build/configure-asan.log >&2; exit 1; }
  cmake --build --preset asan -j"$(nproc)" --target io_test fuzz_replay_project fuzz_replay_plant_json \
    fuzz_replay_frf_csv fuzz_replay_uff58 fuzz_replay_uff58b fuzz_replay_mat5 fuzz_replay_mat73
  ctest --preset asan -j"$(nproc)" -R "$asan_tests"
fi

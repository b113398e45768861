#!/usr/bin/env bash
# Runs the libFuzzer targets of tests/fuzz (docs/fuzzing.md).
#
#   scripts/fuzz.sh list                 the targets
#   scripts/fuzz.sh TARGET SECONDS [...] fuzz TARGET for SECONDS, starting from its committed
#                                        corpus; further arguments go to libFuzzer
#   scripts/fuzz.sh merge TARGET         minimize the committed corpus together with the inputs
#                                        the runs found (-merge=1, by edges) and replace it
#   scripts/fuzz.sh seeds                write the seed files (tests/fuzz/make_seeds.*) into
#                                        build/fuzz/seeds/<target>/, for a merge into a corpus
#
# The build tree is build/fuzz (METABEAM_FUZZ_BUILD overrides it): Clang 14 with libFuzzer,
# AddressSanitizer and UBSan, configured and built here when needed. New inputs go to
# build/fuzz/scratch/<target>/, never into the committed corpus; findings (crash-*, leak-*,
# timeout-*, oom-*) go to build/fuzz/findings/<target>/.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${METABEAM_FUZZ_BUILD:-$root/build/fuzz}
jobs=${JOBS:-2}

# The one list of targets is tests/fuzz/CMakeLists.txt.
mapfile -t targets < <(sed -n 's/^set(METABEAM_FUZZ_TARGETS \(.*\))$/\1/p' \
                         "$root/tests/fuzz/CMakeLists.txt" | tr ' ' '\n')

usage() {
  sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

# Inputs longer than the seeds need are slow and find nothing new; the HDF5 part of a v7.3 file
# alone is several kB.
max_len_of() {
  case $1 in
    plant_json) echo 32768 ;;
    mat73) echo 65536 ;;
    *) echo 16384 ;;
  esac
}

# The largest single allocation libFuzzer accepts (-malloc_limit_mb; by default the RSS limit,
# 2048 MB). HDF5 1.10 sizes some allocations from header fields of the file before it checks
# them (up to terabytes for a corrupted object header); such a reservation either fails (malloc
# returns null, and HDF5 reports an error) or is never written. For mat73 the limit is ASan's own
# ceiling, 1 TiB, the target lets ASan return null as malloc does (fuzz_mat73.cc), and the RSS
# limit, which counts the memory really used, decides what is out of memory
# (docs/fuzzing.md, "Findings").
malloc_limit_of() {
  case $1 in
    mat73) echo 1048576 ;;
    *) echo 2048 ;;
  esac
}

is_target() {
  local t
  for t in "${targets[@]}"; do [[ $t == "$1" ]] && return 0; done
  return 1
}

ensure_libfuzzer() {
  if compgen -G "/usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a" >/dev/null; then
    return
  fi
  echo "fuzz.sh: installing libfuzzer-14-dev" >&2
  if [[ $(id -u) -eq 0 ]]; then
    apt-get install -y libfuzzer-14-dev
  else
    sudo apt-get install -y libfuzzer-14-dev
  fi
}

configure() {
  ensure_libfuzzer
  if [[ ! -f $build/CMakeCache.txt ]]; then
    local launcher=()
    command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
    # -O1 with line tables: libFuzzer's usual choice, and quick to compile with the sanitizers.
    # Without NDEBUG, so that Eigen's index checks are findings too.
    cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DMETABEAM_FUZZ=ON -DMETABEAM_BUILD_BENCHMARKS=OFF -DMETABEAM_BUILD_EXAMPLES=OFF \
      "${launcher[@]}" >"$build.configure.log" 2>&1 ||
      { cat "$build.configure.log" >&2; exit 1; }
  fi
}

build_target() {
  configure
  cmake --build "$build" -j"$jobs" --target "$@" >"$build.build.log" 2>&1 ||
    { tail -50 "$build.build.log" >&2; exit 1; }
}

# What the last lines of a libFuzzer log say: executions, speed, coverage, memory.
summarize() {
  local log=$1
  local last
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  echo "last status:  ${last:-none}"
  grep -E '^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb):' "$log" || true
}

fuzz() {
  local target=$1 seconds=$2
  shift 2
  is_target "$target" || { echo "fuzz.sh: unknown target '$target' (see: fuzz.sh list)" >&2; exit 2; }
  [[ $seconds =~ ^[1-9][0-9]*$ ]] || usage  # libFuzzer reads 0 as "no limit"
  build_target "fuzz_$target"
  local corpus=$root/tests/fuzz/corpus/$target
  local scratch=$build/scratch/$target findings=$build/findings/$target
  mkdir -p "$scratch" "$findings" "$corpus"
  local log=$build/logs/$target-$(date -u +%Y%m%dT%H%M%SZ).log
  mkdir -p "$build/logs"
  echo "fuzz.sh: $target for ${seconds}s, corpus $corpus, new inputs in $scratch, log $log"
  local status=0
  touch "$log.start"
  # The scratch folder comes first: libFuzzer writes new inputs into its first folder.
  nice -n 10 "$build/tests/fuzz/fuzz_$target" "$scratch" "$corpus" \
    -max_total_time="$seconds" -max_len="$(max_len_of "$target")" -rss_limit_mb=2048 \
    -malloc_limit_mb="$(malloc_limit_of "$target")" -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$findings/" "$@" >"$log" 2>&1 || status=$?
  summarize "$log"
  local found
  found=$(find "$findings" -type f -newer "$log.start" || true)
  rm -f "$log.start"
  if [[ $status -ne 0 ]]; then
    echo "FINDING (libFuzzer exit status $status):"
    grep -E 'ERROR: |runtime error:|SUMMARY: |==[0-9]+== |deadly signal|Test unit written|uncaught|terminate called' "$log" | head -20
  else
    echo "no finding"
  fi
  if [[ -n $found ]]; then echo "$found"; fi
  return $status
}

merge() {
  local target=$1
  is_target "$target" || { echo "fuzz.sh: unknown target '$target'" >&2; exit 2; }
  build_target "fuzz_$target"
  local corpus=$root/tests/fuzz/corpus/$target
  local merged=$build/merged/$target
  rm -rf "$merged"
  mkdir -p "$merged" "$build/scratch/$target" "$build/seeds/$target" "$corpus"
  # Without the hit-count features (-use_counters=0) a merge keeps the inputs that cover new
  # edges: a few hundred files, where counting hits keeps thousands for the same edges.
  nice -n 10 "$build/tests/fuzz/fuzz_$target" -merge=1 -use_counters=0 \
    -max_len="$(max_len_of "$target")" \
    -rss_limit_mb=2048 -malloc_limit_mb="$(malloc_limit_of "$target")" -timeout=10 "$merged" "$corpus" "$build/seeds/$target" \
    "$build/scratch/$target" >"$build/merge-$target.log" 2>&1 ||
    { tail -30 "$build/merge-$target.log" >&2; exit 1; }
  rm -rf "$corpus"
  mv "$merged" "$corpus"
  echo "fuzz.sh: $target corpus: $(find "$corpus" -type f | wc -l) files, $(du -sh "$corpus" | cut -f1)"
}

seeds() {
  build_target fuzz_make_seeds
  mkdir -p "$build/seeds"
  /usr/bin/python3 "$root/tests/fuzz/make_seeds.py" "$root" "$build/seeds"
  "$build/tests/fuzz/fuzz_make_seeds" "$build/seeds"
  echo "fuzz.sh: seeds written to $build/seeds/"
}

case ${1:-} in
  list) printf '%s\n' "${targets[@]}" ;;
  merge) [[ $# -eq 2 ]] || usage; merge "$2" ;;
  seeds) [[ $# -eq 1 ]] || usage; seeds ;;
  "" | -h | --help) usage ;;
  *) [[ $# -ge 2 ]] || usage; fuzz "$@" ;;
esac

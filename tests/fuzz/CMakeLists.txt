# One fuzz target per parser (fuzz_<target>.cc, see docs/fuzzing.md). Every tree builds each
# target without libFuzzer into a replay program, fuzz_replay_<target>, and runs it over the
# committed corpus as the test fuzz.replay.<target> (under the sanitizers in the asan preset).
# With METABEAM_FUZZ=ON (Clang) the targets are also linked with libFuzzer as fuzz_<target>;
# scripts/fuzz.sh builds and runs them.
set(METABEAM_FUZZ_TARGETS project plant_json frf_csv uff58 uff58b mat5 mat73)

add_library(metabeam_fuzz_support STATIC scratch_file.cc)
target_link_libraries(metabeam_fuzz_support PUBLIC metabeam)
# The mat73 target calls the reader's in-process entry (src/io/internal/mat5_check.h).
target_include_directories(metabeam_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/src)
metabeam_warnings(metabeam_fuzz_support)

if(METABEAM_FUZZ)
  # The parsers are in src/io; the rest of the library (Eigen-heavy, little of it run by the
  # parsers) is compiled without optimization, which with the sanitizers takes a fraction of
  # the time. The sanitizers still check it.
  get_target_property(_metabeam_sources metabeam SOURCES)
  list(FILTER _metabeam_sources EXCLUDE REGEX "^src/io/")
  list(TRANSFORM _metabeam_sources PREPEND ${PROJECT_SOURCE_DIR}/)
  set_source_files_properties(${_metabeam_sources} DIRECTORY ${PROJECT_SOURCE_DIR}
                              PROPERTIES COMPILE_OPTIONS -O0)
  unset(_metabeam_sources)
endif()

foreach(target IN LISTS METABEAM_FUZZ_TARGETS)
  add_executable(fuzz_replay_${target} fuzz_${target}.cc replay_main.cc)
  target_link_libraries(fuzz_replay_${target} PRIVATE metabeam_fuzz_support)
  metabeam_warnings(fuzz_replay_${target})
  add_test(NAME fuzz.replay.${target}
           COMMAND fuzz_replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  set_tests_properties(fuzz.replay.${target} PROPERTIES TIMEOUT 300)
  if(METABEAM_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.cc)
    target_link_libraries(fuzz_${target} PRIVATE metabeam_fuzz_support)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    metabeam_warnings(fuzz_${target})
  endif()
endforeach()

# The generator of the seed corpora's generated files (scripts/fuzz.sh --seed); not built by
# default.
add_executable(fuzz_make_seeds EXCLUDE_FROM_ALL make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE metabeam PkgConfig::MATIO)
metabeam_warnings(fuzz_make_seeds)

find_package(benchmark REQUIRED)

# One Google Benchmark program per source file bench/<name>.cc.
foreach(name IN ITEMS closed_loop_bench twin_bench sweep_bench digital_bench identify_bench
                     nyquist_bench rig_bench calibration_bench tuner_bench)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE metabeam benchmark::benchmark fmt::fmt)
  metabeam_warnings(${name})
endforeach()
target_link_libraries(closed_loop_bench PRIVATE OpenMP::OpenMP_CXX)
target_compile_definitions(closed_loop_bench PRIVATE METABEAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_definitions(rig_bench PRIVATE METABEAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_definitions(calibration_bench PRIVATE METABEAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_definitions(tuner_bench PRIVATE METABEAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The tuner's benchmark also drives `metabeam serve` over loopback, with cpp-httplib's client.
target_link_libraries(tuner_bench PRIVATE PkgConfig::HTTPLIB)
target_compile_definitions(tuner_bench PRIVATE METABEAM_CLI_PATH="$<TARGET_FILE:metabeam_cli>")
add_dependencies(tuner_bench metabeam_cli)

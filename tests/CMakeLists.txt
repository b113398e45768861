find_package(GTest REQUIRED)
include(GoogleTest)

# The time a single test may take: the sanitizer trees run several times slower (CMakePresets.json).
set(METABEAM_TEST_TIMEOUT 300 CACHE STRING "Timeout of each test, in seconds")

# One test executable per module, each test file mirroring a public header.
function(metabeam_module_test name)
  add_executable(${name}_test ${ARGN})
  target_link_libraries(${name}_test PRIVATE metabeam GTest::gtest GTest::gtest_main fmt::fmt
                        nlohmann_json::nlohmann_json)
  target_include_directories(${name}_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name}_test PRIVATE
    METABEAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    METABEAM_CLI="$<TARGET_FILE:metabeam_cli>")
  metabeam_warnings(${name}_test)
  # In batches unless METABEAM_UNITY_BUILD is off (the top-level CMakeLists.txt).
  set_target_properties(${name}_test PROPERTIES UNITY_BUILD ${METABEAM_UNITY_BUILD})
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${METABEAM_TEST_TIMEOUT})
endfunction()

metabeam_module_test(lti
  error_test.cc
  lti/balance_test.cc
  lti/eigenvalues_test.cc
  lti/frequency_evaluation_test.cc
  lti/frequency_grid_test.cc
  lti/frequency_response_test.cc
  lti/frf_matrix_test.cc
  lti/modal_state_space_test.cc
  lti/plant_test.cc
  lti/pole_modes_test.cc
  lti/state_space_test.cc)

metabeam_module_test(beam
  beam/beam_spec_test.cc
  beam/electrical_test.cc
  beam/fe_model_test.cc
  beam/mesh_test.cc
  beam/section_test.cc
  beam/twin_test.cc)

metabeam_module_test(control
  control/controller_bank_test.cc
  control/crossing_test.cc
  control/loop_plant_test.cc
  control/nyquist_test.cc
  control/resonant_bank_test.cc
  control/resonant_low_pass_test.cc
  control/stability_test.cc)
# crossing_test.cc tests the library's private bracket refinement (src/internal/crossing.h).
target_include_directories(control_test PRIVATE ${PROJECT_SOURCE_DIR}/src)

metabeam_module_test(analysis
  analysis/attenuation_test.cc
  analysis/bandgap_test.cc
  analysis/closed_loop_engine_test.cc
  analysis/closed_loop_test.cc
  analysis/design_analysis_test.cc
  analysis/design_test.cc
  analysis/sweep_test.cc)

metabeam_module_test(digital
  digital/biquad_test.cc
  digital/discrete_plant_test.cc
  digital/excitation_test.cc
  digital/export_test.cc
  digital/loop_kernel_test.cc
  digital/sampled_loop_test.cc)

metabeam_module_test(sysid
  sysid/auto_order_test.cc
  sysid/base_experiment_test.cc
  sysid/calibration_test.cc
  sysid/experiment_test.cc
  sysid/quasi_static_test.cc
  sysid/vector_fit_test.cc
  sysid/welch_test.cc)

metabeam_module_test(io
  io/atomic_file_test.cc
  io/frf_csv_test.cc
  io/frf_data_test.cc
  io/frf_file_test.cc
  io/frf_mat_test.cc
  io/fuzz_findings_test.cc
  io/input_test.cc
  io/isolated_test.cc
  io/mat_arrays_test.cc
  io/plant_json_test.cc
  io/project_limits_test.cc
  io/project_test.cc
  io/project_text_test.cc
  io/temporary_paths_test.cc
  io/text_test.cc
  io/transmissibility_csv_test.cc
  io/uff58_test.cc)
# text_test.cc tests the readers' private text helpers (src/io/internal/text.h).
target_include_directories(io_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
# frf_mat_test.cc corrupts v7.3 files through HDF5 itself.
target_link_libraries(io_test PRIVATE PkgConfig::HDF5)

metabeam_module_test(study
  study/budget_test.cc
  study/calibrate_test.cc
  study/design_test.cc
  study/identify_test.cc
  study/loop_test.cc
  study/run_test.cc
  study/tuner_test.cc
  study/paper_test.cc)

metabeam_module_test(report report/report_test.cc)

metabeam_module_test(reference reference/reference_test.cc)

metabeam_module_test(cli apps/metabeam_cli_test.cc apps/cli_files_test.cc apps/cli_limits_test.cc
                     apps/cli_measured_test.cc apps/cli_calibrate_test.cc
                     apps/cli_paper_test.cc)
add_dependencies(cli_test metabeam_cli)
target_sources(cli_test PRIVATE apps/cli_determinism_test.cc)

include(report/browser.cmake)

# The fuzz targets' corpora, replayed through the parsers (tests/fuzz).
add_subdirectory(fuzz)

# A Python check run on the source tree as NAME, and its --self-test (the check catching a fault
# it plants in a small tree of its own) as SELF_TEST_NAME.
function(metabeam_script_test name self_test_name script)
  add_test(NAME ${name} COMMAND Python3::Interpreter ${script} ${PROJECT_SOURCE_DIR})
  add_test(NAME ${self_test_name} COMMAND Python3::Interpreter ${script} --self-test)
endfunction()

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  # Every document the sources cite is in the repository.
  metabeam_script_test(docs.citations docs.citations_detects_bad
                       ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_citations.py)
  # The module order of include/ and src/, read from their #include lines; the self-test runs it
  # on a small tree with one back-edge and one private header used by another module.
  metabeam_script_test(architecture.layering architecture.layering_detects_back_edge
                       ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_layering.py)
  # `metabeam serve` over loopback: bounded servers that stop by themselves.
  add_test(NAME cli.serve
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/apps/serve_test.py
                   $<TARGET_FILE:metabeam_cli> ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli.serve PROPERTIES TIMEOUT 300)
endif()

# The installed library used by a downstream project, through find_package and pkg-config.
add_test(NAME install.consumer_project
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-check -DCONFIG=$<CONFIG>
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
                 -DINCLUDEDIR=${CMAKE_INSTALL_INCLUDEDIR} -DBINDIR=${CMAKE_INSTALL_BINDIR}
                 -DPKG_CONFIG=${PKG_CONFIG_EXECUTABLE}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.cmake)
set_tests_properties(install.consumer_project PROPERTIES TIMEOUT 1500 RUN_SERIAL TRUE)

# The Python package (python/tests, pytest) against the build tree's module and command line.
if(METABEAM_PYTHON)
  add_test(NAME python.pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python.pytest PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;METABEAM_CLI=$<TARGET_FILE:metabeam_cli>"
    TIMEOUT 600)
endif()

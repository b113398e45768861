find_package(GTest REQUIRED)
include(GoogleTest)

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
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

metabeam_module_test(lti
  error_test.cc
  lti/balance_test.cc
  lti/frequency_evaluation_test.cc
  lti/frequency_grid_test.cc
  lti/frequency_response_test.cc
  lti/modal_state_space_test.cc
  lti/plant_test.cc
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
  control/resonant_bank_test.cc
  control/resonant_low_pass_test.cc
  control/stability_test.cc)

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
  io/plant_json_test.cc
  io/project_test.cc
  io/transmissibility_csv_test.cc
  io/uff58_test.cc)

metabeam_module_test(report report/report_test.cc)

metabeam_module_test(reference reference/reference_test.cc)

metabeam_module_test(cli apps/metabeam_cli_test.cc)
add_dependencies(cli_test metabeam_cli)

include(report/browser.cmake)

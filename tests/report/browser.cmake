# The browser check of the HTML report: tests/report/check_report.mjs opens the report.html of
# `metabeam run` on the seed project in headless Chromium (see README.md beside this file). The
# report is the one example.seed_project writes (a CTest fixture, so running this test alone runs
# that one first); without the examples the test runs the project itself into a fresh folder.
# Exit code 77 means the check could not run here (no node, no Chromium that launches), which
# CTest shows as skipped rather than passed.

find_program(METABEAM_NODE_EXECUTABLE node DOC "Node.js, for the browser check of the HTML report")

if(METABEAM_NODE_EXECUTABLE AND METABEAM_BUILD_EXAMPLES)
  add_test(NAME ReportBrowserCheck
    COMMAND "${METABEAM_NODE_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tests/report/check_report.mjs"
            "${METABEAM_SEED_REPORT_DIR}")
  set_tests_properties(ReportBrowserCheck PROPERTIES FIXTURES_REQUIRED seed_report)
elseif(METABEAM_NODE_EXECUTABLE)
  set(_report_dir "${CMAKE_CURRENT_BINARY_DIR}/report-browser-check")
  # The folder is emptied first so that a report left by an earlier run cannot pass for this one.
  # Paths go in as positional arguments, so none of them needs quoting inside the script.
  add_test(NAME ReportBrowserCheck
    COMMAND sh -c [[rm -rf "$1" && "$2" run "$3" --out "$1" && exec "$4" "$5" "$1"]] sh
            "${_report_dir}"
            "$<TARGET_FILE:metabeam_cli>"
            "${PROJECT_SOURCE_DIR}/examples/seed.toml"
            "${METABEAM_NODE_EXECUTABLE}"
            "${PROJECT_SOURCE_DIR}/tests/report/check_report.mjs")
  unset(_report_dir)
else()
  add_test(NAME ReportBrowserCheck COMMAND sh -c "echo 'SKIPPED: node not found'; exit 77")
endif()

set_tests_properties(ReportBrowserCheck PROPERTIES
  SKIP_RETURN_CODE 77
  TIMEOUT 300
  LABELS browser)

# The page of `metabeam calibrate --report`: the seed twin calibrated to the example rig's
# measured FRFs, written into a fresh folder and opened the same way.
if(METABEAM_NODE_EXECUTABLE)
  set(_report_dir "${CMAKE_CURRENT_BINARY_DIR}/calibration-browser-check")
  add_test(NAME CalibrationReportBrowserCheck
    COMMAND sh -c [[rm -rf "$1" "$1.toml" && "$2" calibrate "$3" --measured "$4" --out "$1.toml" --report "$1" && exec "$5" "$6" "$1"]] sh
            "${_report_dir}"
            "$<TARGET_FILE:metabeam_cli>"
            "${PROJECT_SOURCE_DIR}/examples/seed.toml"
            "${PROJECT_SOURCE_DIR}/examples/rig/open_loop.uff"
            "${METABEAM_NODE_EXECUTABLE}"
            "${PROJECT_SOURCE_DIR}/tests/report/check_report.mjs")
  unset(_report_dir)
else()
  add_test(NAME CalibrationReportBrowserCheck COMMAND sh -c "echo 'SKIPPED: node not found'; exit 77")
endif()
set_tests_properties(CalibrationReportBrowserCheck PROPERTIES
  SKIP_RETURN_CODE 77
  TIMEOUT 300
  LABELS browser)

# The tuner's page (`metabeam serve`, tests/apps/check_tuner.mjs): a bounded server on the seed
# project, driven in the same headless Chromium.
if(METABEAM_NODE_EXECUTABLE)
  add_test(NAME TunerBrowserCheck
    COMMAND "${METABEAM_NODE_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tests/apps/check_tuner.mjs"
            "$<TARGET_FILE:metabeam_cli>" "${PROJECT_SOURCE_DIR}/examples/seed.toml")
else()
  add_test(NAME TunerBrowserCheck COMMAND sh -c "echo 'SKIPPED: node not found'; exit 77")
endif()
set_tests_properties(TunerBrowserCheck PROPERTIES
  SKIP_RETURN_CODE 77
  TIMEOUT 300
  LABELS browser)

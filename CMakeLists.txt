cmake_minimum_required(VERSION 3.25)
project(metabeam VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Digitally controlled mechatronic metamaterials: models, closed loops, bandgaps")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(METABEAM_BUILD_TESTS "Build the unit tests" ON)
option(METABEAM_BUILD_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(METABEAM_BUILD_EXAMPLES "Run the examples as tests" ON)
option(METABEAM_WERROR "Treat warnings as errors" OFF)
# The library, the CLI and each module's tests compile in batches of files (CMake's unity build):
# the files share most of their template instantiations (Eigen's kernels, gtest), so a batch takes
# a fraction of the time of its files one by one. The dev preset turns it off, so that every file
# is compiled on its own there and a missing #include cannot hide behind an earlier file.
option(METABEAM_UNITY_BUILD "Compile in batches of files (unity build); OFF compiles file by file"
       ON)
option(METABEAM_FUZZ "Build the libFuzzer targets of tests/fuzz (Clang; instruments everything)" OFF)
if(METABEAM_FUZZ)
  # Every translation unit gets coverage instrumentation and the sanitizers, so that the fuzzers
  # see inside the library; only the fuzz targets link libFuzzer itself (tests/fuzz).
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "METABEAM_FUZZ needs Clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(spectra 1.0 REQUIRED PATHS /usr/share/spectra/cmake)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
# The serial HDF5 that matio reads v7.3 files with; metabeam checks those files with it first.
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-serial)
# HTTP for `metabeam serve` (Debian: libcpp-httplib-dev, a compiled cpp-httplib).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(ZLIB REQUIRED)
# Nonlinear least squares and its covariance, for calibrating the beam model (sysid/calibration).
find_package(Ceres 2.0 REQUIRED)

# Warnings are set per target so that consumers of the library do not inherit them.
function(metabeam_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                         -Wno-sign-conversion)
  if(METABEAM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

add_library(metabeam
  src/lti/balance.cc
  src/lti/eigenvalues.cc
  src/lti/frequency_grid.cc
  src/lti/frf_matrix.cc
  src/lti/frequency_response.cc
  src/lti/frequency_evaluation.cc
  src/lti/modal_state_space.cc
  src/lti/plant.cc
  src/lti/pole_modes.cc
  src/lti/state_space.cc
  src/beam/beam_spec.cc
  src/beam/electrical.cc
  src/beam/fe_model.cc
  src/beam/mesh.cc
  src/beam/section.cc
  src/beam/twin.cc
  src/control/controller_bank.cc
  src/control/loop_plant.cc
  src/control/nyquist.cc
  src/digital/biquad.cc
  src/digital/digital_prediction.cc
  src/digital/discrete_plant.cc
  src/digital/excitation.cc
  src/digital/export.cc
  src/digital/loop_kernel.cc
  src/digital/sampled_loop.cc
  src/control/resonant_bank.cc
  src/control/resonant_low_pass.cc
  src/control/stability.cc
  src/analysis/attenuation.cc
  src/analysis/bandgap.cc
  src/analysis/closed_loop.cc
  src/analysis/closed_loop_engine.cc
  src/analysis/engine_kernels.cc
  src/analysis/design.cc
  src/analysis/graded.cc
  src/analysis/design_analysis.cc
  src/analysis/sweep.cc
  src/io/atomic_file.cc
  src/io/frf_csv.cc
  src/io/frf_file.cc
  src/io/frf_mat_read.cc
  src/io/frf_mat_write.cc
  src/io/input.cc
  src/io/isolated.cc
  src/io/internal/mat_handle.cc
  src/io/internal/text.cc
  src/io/mat5_check.cc
  src/io/mat73_check.cc
  src/io/mat_arrays.cc
  src/io/plant_json.cc
  src/io/project.cc
  src/io/project_beam.cc
  src/io/project_experiment.cc
  src/io/project_text.cc
  src/io/temporary_paths.cc
  src/io/transmissibility_csv.cc
  src/io/uff58_describe.cc
  src/io/uff58_matrix.cc
  src/io/uff58_read.cc
  src/io/uff58_write.cc
  src/study/budget.cc
  src/study/calibrate.cc
  src/study/design.cc
  src/study/identify.cc
  src/study/json.cc
  src/study/loop.cc
  src/study/modes.cc
  src/study/paper.cc
  src/study/project_plant.cc
  src/study/run.cc
  src/study/simulate.cc
  src/study/tuner.cc
  src/report/calibration.cc
  src/report/figure_kit.cc
  src/report/figures.cc
  src/report/figures_paper.cc
  src/report/html.cc
  src/report/write.cc
  src/report/write_paper.cc
  src/report/write_tip.cc
  src/sysid/calibration.cc
  src/sysid/calibration_parameters.cc
  src/sysid/calibration_peaks.cc
  src/sysid/experiment.cc
  src/sysid/pole_residue_model.cc
  src/sysid/quasi_static.cc
  src/sysid/vector_fit.cc
  src/sysid/vector_fit_order.cc
  src/sysid/vector_fit_relocation.cc
  src/sysid/welch.cc
)
add_library(metabeam::metabeam ALIAS metabeam)
set_target_properties(metabeam PROPERTIES UNITY_BUILD ${METABEAM_UNITY_BUILD})
# The report inlines Plotly.js (npm's plotly.js-dist-min, installed by scripts/install-deps.sh)
# when it is written; METABEAM_PLOTLY_JS in the environment overrides this path.
set(METABEAM_PLOTLY_JS "${PROJECT_SOURCE_DIR}/node_modules/plotly.js-dist-min/plotly.min.js"
    CACHE FILEPATH "Plotly.js inlined into HTML reports")
if(NOT EXISTS "${METABEAM_PLOTLY_JS}")
  message(WARNING "Plotly.js not found at ${METABEAM_PLOTLY_JS}: `metabeam run` cannot write "
                  "its report until scripts/install-deps.sh has run npm (or METABEAM_PLOTLY_JS "
                  "names the file).")
endif()
set_source_files_properties(src/report/html.cc PROPERTIES
  COMPILE_DEFINITIONS "METABEAM_PLOTLY_JS_DEFAULT=\"${METABEAM_PLOTLY_JS}\"")
include(GNUInstallDirs)
target_include_directories(metabeam PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Public dependencies are those whose headers the public headers include: Eigen everywhere,
# nlohmann/json in report/report.h. Everything else stays out of include/metabeam/.
target_link_libraries(metabeam PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE fmt::fmt tomlplusplus::tomlplusplus OpenMP::OpenMP_CXX
                      Spectra::Spectra PkgConfig::FFTW3 PkgConfig::MATIO PkgConfig::HDF5
                      ZLIB::ZLIB Ceres::ceres)
# metabeam parallelizes across frequencies and sweep points itself; Eigen's own OpenMP GEMM
# threads only slow down the small dense products of the model build (about 4× for the seed
# twin on 2 cores). PUBLIC so that every translation unit sees the same Eigen.
target_compile_definitions(metabeam PUBLIC EIGEN_DONT_PARALLELIZE)
# The one version string: `metabeam --version`, the Python package (setup.py reads it here too).
target_compile_definitions(metabeam PUBLIC METABEAM_VERSION="${PROJECT_VERSION}")
# Under AddressSanitizer Eigen stops trusting glibc's 16-byte-aligned malloc (it tests
# __SANITIZE_ADDRESS__) and allocates with its own offset scheme, while the Ceres library, built
# without the sanitizer, allocates and frees with plain malloc and free. Both instantiate the
# same Eigen templates, the linker keeps one copy of each, and a block allocated one way is then
# freed the other (a "bad-free" inside Ceres' covariance). ASan's malloc is 16-byte aligned on
# x86-64 as glibc's is, so the sanitized build keeps glibc's assumption and both sides agree.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*address")
  target_compile_definitions(metabeam PUBLIC EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
metabeam_warnings(metabeam)

# The Python package's compiled module (python/, docs/python.md): pybind11 from Debian's
# pybind11-dev, Debian's own Python 3.
option(METABEAM_PYTHON "Build the Python module _metabeam (pybind11)" OFF)
if(METABEAM_PYTHON)
  set_target_properties(metabeam PROPERTIES POSITION_INDEPENDENT_CODE ON)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_metabeam python/src/module.cc python/src/convert.cc python/src/bind_plant.cc
                      python/src/bind_project.cc python/src/bind_study.cc)
  target_link_libraries(_metabeam PRIVATE metabeam tomlplusplus::tomlplusplus)
  set_target_properties(_metabeam PROPERTIES LIBRARY_OUTPUT_DIRECTORY
                                             ${CMAKE_BINARY_DIR}/python/metabeam)
  # The pure-Python part beside the module, so that PYTHONPATH=<build>/python imports the
  # package from the build tree (the tests do; pip installs the same files).
  add_custom_target(metabeam_python_files ALL
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/python/metabeam
            ${CMAKE_BINARY_DIR}/python/metabeam
    COMMENT "Copying the Python package's files")
  add_dependencies(_metabeam metabeam_python_files)
endif()

# The tuner's page (apps/metabeam/tuner/index.html) is compiled into the binary, so `metabeam
# serve` needs no files beside it; editing the page reconfigures.
set(METABEAM_TUNER_PAGE "${PROJECT_SOURCE_DIR}/apps/metabeam/tuner/index.html")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${METABEAM_TUNER_PAGE}")
file(READ "${METABEAM_TUNER_PAGE}" METABEAM_TUNER_PAGE_TEXT)
string(FIND "${METABEAM_TUNER_PAGE_TEXT}" ")TUNERPAGE\"" _tuner_delimiter)
if(NOT _tuner_delimiter EQUAL -1)
  message(FATAL_ERROR "${METABEAM_TUNER_PAGE} contains the raw-string delimiter )TUNERPAGE\"")
endif()
file(CONFIGURE OUTPUT "${PROJECT_BINARY_DIR}/generated/tuner_page.cc"
     CONTENT "// Generated by CMake from apps/metabeam/tuner/index.html.\nnamespace metabeam::cli {\nextern const char* const kTunerPage;\nconst char* const kTunerPage = R\"TUNERPAGE(@METABEAM_TUNER_PAGE_TEXT@)TUNERPAGE\";\n}  // namespace metabeam::cli\n"
     @ONLY)
add_executable(metabeam_cli
  "${PROJECT_BINARY_DIR}/generated/tuner_page.cc"
  apps/metabeam/main.cc
  apps/metabeam/commands.cc
  apps/metabeam/cli_options.cc
  apps/metabeam/cli_output.cc
  apps/metabeam/cmd_design.cc
  apps/metabeam/cmd_experiment.cc
  apps/metabeam/cmd_calibrate.cc
  apps/metabeam/cmd_frf.cc
  apps/metabeam/cmd_plant.cc
  apps/metabeam/cmd_run.cc
  apps/metabeam/cmd_serve.cc)
set_target_properties(metabeam_cli PROPERTIES OUTPUT_NAME metabeam
                      UNITY_BUILD ${METABEAM_UNITY_BUILD})
target_link_libraries(metabeam_cli PRIVATE metabeam CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json
                                           PkgConfig::HTTPLIB)
metabeam_warnings(metabeam_cli)

if(METABEAM_BUILD_TESTS)
  enable_testing()
  # Where example.seed_project writes the seed project's report (the README's main job).
  set(METABEAM_SEED_REPORT_DIR "${PROJECT_BINARY_DIR}/examples/seed-report")
  add_subdirectory(tests)
  # The examples run as tests: the seed project end to end, and the committed example plant and
  # rig measurement against the scripts that generate them.
  if(METABEAM_BUILD_EXAMPLES)
    # Into a fresh folder, which the browser check then opens (tests/report/browser.cmake): the
    # folder is emptied first so that a report left by an earlier run cannot pass for this one.
    add_test(NAME example.seed_project
             COMMAND sh -c [[rm -rf "$1" && exec "$2" run "$3" --out "$1"]] sh
                     "${METABEAM_SEED_REPORT_DIR}" "$<TARGET_FILE:metabeam_cli>"
                     "${PROJECT_SOURCE_DIR}/examples/seed.toml")
    set_tests_properties(example.seed_project PROPERTIES PASS_REGULAR_EXPRESSION "verdict +stable"
                         FIXTURES_SETUP seed_report)
    find_package(Python3 COMPONENTS Interpreter)
    if(Python3_Interpreter_FOUND)
      add_test(NAME example.ideal_plant_is_generated
               COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/tests/examples/check_ideal_plant.py
                       ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/examples)
      # The synthetic rig measurement of examples/rig/ against make_rig.py run with this build's
      # metabeam. It needs numpy (python3-numpy, scripts/install-deps.sh) and Python 3.11's
      # tomllib, which the interpreter found may lack (e.g. a pyenv shim in front of Debian's):
      # the first of it and Debian's python3 that has both runs it; with neither, the check
      # reports itself skipped.
      set(METABEAM_NUMPY_PYTHON ${Python3_EXECUTABLE})
      foreach(_candidate ${Python3_EXECUTABLE} /usr/bin/python3)
        execute_process(COMMAND ${_candidate} -c "import numpy, tomllib"
                        RESULT_VARIABLE _python_rc OUTPUT_QUIET ERROR_QUIET)
        if(_python_rc EQUAL 0)
          set(METABEAM_NUMPY_PYTHON ${_candidate})
          break()
        endif()
      endforeach()
      add_test(NAME example.rig_is_generated
               COMMAND ${METABEAM_NUMPY_PYTHON} ${PROJECT_SOURCE_DIR}/tests/examples/check_rig.py
                       $<TARGET_FILE:metabeam_cli>)
      set_tests_properties(example.rig_is_generated PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
      # examples/rig_calibrated.toml against the `metabeam calibrate` command in its header,
      # and `metabeam run` on it.
      add_test(NAME example.rig_calibrated_is_generated
               COMMAND ${METABEAM_NUMPY_PYTHON}
                       ${PROJECT_SOURCE_DIR}/tests/examples/check_rig_calibrated.py
                       $<TARGET_FILE:metabeam_cli>)
      set_tests_properties(example.rig_calibrated_is_generated PROPERTIES SKIP_RETURN_CODE 77
                           TIMEOUT 300)
    endif()
  endif()
endif()
if(METABEAM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# Installation: the library with its headers, a CMake package (find_package(metabeam), target
# metabeam::metabeam), a pkg-config file, and the command-line tool.
include(CMakePackageConfigHelpers)
install(TARGETS metabeam EXPORT metabeamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS metabeam_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
set(METABEAM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/metabeam)
install(EXPORT metabeamTargets NAMESPACE metabeam:: DESTINATION ${METABEAM_CMAKE_DIR})
get_target_property(_metabeam_type metabeam TYPE)
if(_metabeam_type STREQUAL "STATIC_LIBRARY")
  set(METABEAM_IS_STATIC TRUE)
else()
  set(METABEAM_IS_STATIC FALSE)
endif()
configure_package_config_file(cmake/metabeamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/metabeamConfig.cmake INSTALL_DESTINATION ${METABEAM_CMAKE_DIR})
# 0.x releases may change the API with each minor version, so a request for 0.1 accepts 0.1.x
# only (SameMajorVersion would let 0.2 satisfy it).
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/metabeamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/metabeamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/metabeamConfigVersion.cmake
        DESTINATION ${METABEAM_CMAKE_DIR})
# metabeam.pc finds the prefix from its own place (${pcfiledir}), so the installed tree can be
# moved or installed with `cmake --install --prefix`. A static libmetabeam needs its private
# dependencies at link time, and `pkg-config --libs` without --static reads only Requires and
# Libs: they go there for a static build, into the .private fields for a shared one.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(METABEAM_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
  set(METABEAM_PC_LIBDIR "${CMAKE_INSTALL_FULL_LIBDIR}")
  set(METABEAM_PC_INCLUDEDIR "${CMAKE_INSTALL_FULL_INCLUDEDIR}")
else()
  file(RELATIVE_PATH _metabeam_up "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
  string(REGEX REPLACE "/$" "" _metabeam_up "${_metabeam_up}")
  set(METABEAM_PC_PREFIX "\${pcfiledir}/${_metabeam_up}")
  set(METABEAM_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
  set(METABEAM_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
set(_metabeam_pc_public "eigen3 >= 3.4, nlohmann_json >= 3.10")
set(_metabeam_pc_private "fmt, tomlplusplus, fftw3, matio, hdf5-serial, zlib, libglog")
# Ceres Solver ships no pkg-config file; its library is named directly.
if(METABEAM_IS_STATIC)
  set(METABEAM_PC_REQUIRES "${_metabeam_pc_public}, ${_metabeam_pc_private}")
  set(METABEAM_PC_REQUIRES_PRIVATE "")
  set(METABEAM_PC_LIBS "${OpenMP_CXX_FLAGS} -lceres")
  set(METABEAM_PC_LIBS_PRIVATE "")
else()
  set(METABEAM_PC_REQUIRES "${_metabeam_pc_public}")
  set(METABEAM_PC_REQUIRES_PRIVATE "${_metabeam_pc_private}")
  set(METABEAM_PC_LIBS "")
  set(METABEAM_PC_LIBS_PRIVATE "${OpenMP_CXX_FLAGS} -lceres")
endif()
configure_file(cmake/metabeam.pc.in ${CMAKE_CURRENT_BINARY_DIR}/metabeam.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/metabeam.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
unset(_metabeam_type)
unset(_metabeam_up)
unset(_metabeam_pc_public)
unset(_metabeam_pc_private)

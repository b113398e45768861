# Installs a built metabeam into a scratch prefix and uses it as a downstream project would:
# the consumer project in consumer/ is configured with find_package(metabeam), built and run,
# and its main.cc is compiled and linked once more with the flags of `pkg-config metabeam`.
# It also checks what the installation holds: headers only under include/, none of them
# including a privately linked dependency, no test or benchmark programs, and no path of the
# source or build tree in the CMake package or the pkg-config file. The scratch folder is removed afterwards, also when a step fails.
#
# cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DCONFIG=... -DCXX_COMPILER=...
#       -DLIBDIR=... -DINCLUDEDIR=... -DBINDIR=... -DPKG_CONFIG=... -P check_install.cmake

foreach(var BUILD_DIR SOURCE_DIR WORK_DIR CONFIG CXX_COMPILER LIBDIR INCLUDEDIR BINDIR PKG_CONFIG)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "check_install.cmake: -D${var}=... is required")
  endif()
endforeach()

set(prefix "${WORK_DIR}/prefix")
set(consumer_source "${SOURCE_DIR}/tests/install/consumer")

function(fail what)
  file(REMOVE_RECURSE "${WORK_DIR}")
  message(FATAL_ERROR "check_install: ${what}")
endfunction()

# Runs a command; on failure prints its output and fails. The output lands in `out_var`.
function(step name out_var)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE result OUTPUT_VARIABLE out
                  ERROR_VARIABLE out)
  if(NOT result EQUAL 0)
    fail("${name} failed (${result}):\n${out}")
  endif()
  message(STATUS "${name}: ok")
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

step("cmake --install" out ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}"
     --config "${CONFIG}")

# What was installed: headers under include/, the library, its CMake package and pkg-config
# file, and the command-line tool; nothing else.
file(GLOB_RECURSE installed RELATIVE "${prefix}" "${prefix}/*")
set(allowed
  "^${INCLUDEDIR}/metabeam/.+\\.h$"
  "^${LIBDIR}/libmetabeam\\.(a|so.*)$"
  "^${LIBDIR}/cmake/metabeam/metabeam(Config|ConfigVersion|Targets|Targets-[a-z]+)\\.cmake$"
  "^${LIBDIR}/pkgconfig/metabeam\\.pc$"
  "^${BINDIR}/metabeam$")
set(headers 0)
foreach(file IN LISTS installed)
  set(known FALSE)
  foreach(pattern IN LISTS allowed)
    if(file MATCHES "${pattern}")
      set(known TRUE)
    endif()
  endforeach()
  if(NOT known)
    fail("the installation holds ${file}, which is none of the library, its headers, its "
         "package files or the command-line tool")
  endif()
  if(file MATCHES "^${INCLUDEDIR}/")
    math(EXPR headers "${headers} + 1")
  endif()
endforeach()
foreach(required "${BINDIR}/metabeam" "${LIBDIR}/pkgconfig/metabeam.pc"
        "${LIBDIR}/cmake/metabeam/metabeamConfig.cmake"
        "${LIBDIR}/cmake/metabeam/metabeamConfigVersion.cmake"
        "${LIBDIR}/cmake/metabeam/metabeamTargets.cmake"
        "${INCLUDEDIR}/metabeam/error.h" "${INCLUDEDIR}/metabeam/report/report.h")
  if(NOT EXISTS "${prefix}/${required}")
    fail("the installation lacks ${required}")
  endif()
endforeach()
message(STATUS "installed: ${headers} headers, the library, its package files and the tool")

# The headers may include only the public dependencies (Eigen, nlohmann/json): the others are
# linked privately, so a consumer is not given their include paths or their targets.
file(GLOB_RECURSE header_files "${prefix}/${INCLUDEDIR}/metabeam/*.h")
foreach(file IN LISTS header_files)
  file(STRINGS "${file}" lines REGEX "^[ \t]*#[ \t]*include")
  foreach(line IN LISTS lines)
    if(line MATCHES "[<\"](fmt/|toml\\+\\+/|toml\\.h|matio|fftw3|Spectra/|CLI/|omp\\.h|zlib\\.h)")
      fail("${file} includes a private dependency: ${line}")
    endif()
  endforeach()
endforeach()

# The package files must not point into the tree they were built from.
file(GLOB package_files "${prefix}/${LIBDIR}/cmake/metabeam/*.cmake")
foreach(file IN LISTS package_files ITEMS "${prefix}/${LIBDIR}/pkgconfig/metabeam.pc")
  file(READ "${file}" text)
  foreach(tree "${SOURCE_DIR}" "${BUILD_DIR}")
    string(FIND "${text}" "${tree}" at)
    if(NOT at EQUAL -1)
      fail("${file} names ${tree}")
    endif()
  endforeach()
endforeach()

# The CMake package, as a downstream project finds it.
step("configure the consumer" out ${CMAKE_COMMAND} -S "${consumer_source}"
     -B "${WORK_DIR}/consumer-build" -DCMAKE_BUILD_TYPE=${CONFIG}
     -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_PREFIX_PATH=${prefix}
     -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
step("build the consumer" out ${CMAKE_COMMAND} --build "${WORK_DIR}/consumer-build"
     --config "${CONFIG}")
find_program(consumer consumer PATHS "${WORK_DIR}/consumer-build"
             PATH_SUFFIXES "${CONFIG}" NO_DEFAULT_PATH NO_CACHE)
if(NOT consumer)
  fail("the consumer's build left no program")
endif()
step("run the consumer (CMake package)" out "${consumer}")
message("${out}")

# The pkg-config file, as a Makefile would use it.
step("pkg-config --cflags --libs metabeam" flags
     ${CMAKE_COMMAND} -E env "PKG_CONFIG_PATH=${prefix}/${LIBDIR}/pkgconfig"
     ${PKG_CONFIG} --cflags --libs metabeam)
string(STRIP "${flags}" flags)
message(STATUS "pkg-config: ${flags}")
separate_arguments(flag_list UNIX_COMMAND "${flags}")
step("compile and link with pkg-config" out ${CXX_COMPILER} -std=c++20 -O1
     "${consumer_source}/main.cc" ${flag_list} -o "${WORK_DIR}/consumer-pkg-config")
step("run the consumer (pkg-config)" out "${WORK_DIR}/consumer-pkg-config")
message("${out}")

file(REMOVE_RECURSE "${WORK_DIR}")
message(STATUS "check_install: the installed metabeam works from CMake and from pkg-config")

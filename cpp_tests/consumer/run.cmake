# The consumer test (ctest: consumer_package). Run as
#   cmake -DBUILD_DIR=<octobatch build> -DWORK_DIR=<scratch dir> -DVERSION=<x.y.z> -DABI=<n>
#         [-DLIBDIR=lib] [-DGENERATOR=...] [-DC_COMPILER=...] [-DCXX_COMPILER=...] -P run.cmake
# It installs the build into <scratch>/prefix with `cmake --install`, then, as an outside project
# would:
#   1. configures cpp_tests/consumer with find_package(octobatch CONFIG REQUIRED) and
#      -DCMAKE_PREFIX_PATH=<prefix>, builds it and runs its programs: consumer_cxx (shared
#      library + C++ layer + OctoMap; it finds liboctobatch.so through its RPATH) and
#      consumer_static_c (the static library, from C);
#   2. checks that asking for a version the package does not have (0.2, 1.0, 99.0) fails with
#      CMake's version message;
#   3. compiles main.c with `pkg-config --cflags --libs octobatch` (PKG_CONFIG_PATH set to the
#      prefix) and runs it with LD_LIBRARY_PATH; then links it with the package's liboctobatch.a
#      (pkg-config's libdir) as the README says, and runs it without.
cmake_minimum_required(VERSION 3.16)

foreach(var BUILD_DIR WORK_DIR ABI VERSION)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run.cmake needs -D${var}=...")
  endif()
endforeach()
if(NOT DEFINED LIBDIR)
  set(LIBDIR lib)
endif()
set(consumer_dir "${CMAKE_CURRENT_LIST_DIR}")
set(prefix "${WORK_DIR}/prefix")

# run(<what> <command>...): runs a command; fails the test with its output when it fails.
# The output is kept in run_output.
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n  ${ARGN}\n${out}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

# --- install into a temporary prefix -----------------------------------------------------------
run("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f include/octobatch/octobatch.h include/octobatch/octobatch.hpp include/octobatch/octomap.hpp
          ${LIBDIR}/liboctobatch.so ${LIBDIR}/liboctobatch.so.${ABI} ${LIBDIR}/liboctobatch.so.${VERSION}
          ${LIBDIR}/liboctobatch.a
          ${LIBDIR}/cmake/octobatch/octobatch-config.cmake
          ${LIBDIR}/cmake/octobatch/octobatch-config-version.cmake
          ${LIBDIR}/pkgconfig/octobatch.pc)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "cmake --install did not install ${f}")
  endif()
endforeach()
# The chain liboctobatch.so -> .so.<abi> -> .so.<version>, whose SONAME is .so.<abi>.
foreach(link "liboctobatch.so:liboctobatch.so.${ABI}" "liboctobatch.so.${ABI}:liboctobatch.so.${VERSION}")
  string(REPLACE ":" ";" link "${link}")
  list(GET link 0 from)
  list(GET link 1 to)
  file(READ_SYMLINK "${prefix}/${LIBDIR}/${from}" target)
  if(NOT IS_SYMLINK "${prefix}/${LIBDIR}/${from}" OR NOT target STREQUAL to)
    message(FATAL_ERROR "${LIBDIR}/${from} is not a link to ${to}")
  endif()
endforeach()
execute_process(COMMAND readelf -d "${prefix}/${LIBDIR}/liboctobatch.so.${VERSION}" OUTPUT_VARIABLE dyn ERROR_QUIET)
if(NOT dyn MATCHES "Library soname: \\[liboctobatch\\.so\\.${ABI}\\]")
  message(FATAL_ERROR "liboctobatch.so.${VERSION} lacks the SONAME liboctobatch.so.${ABI}:\n${dyn}")
endif()
message(STATUS "installed into ${prefix}")

# --- 1. find_package from an outside project ---------------------------------------------------
set(configure_args -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
if(GENERATOR)
  list(APPEND configure_args -G "${GENERATOR}")
endif()
if(C_COMPILER)
  list(APPEND configure_args -DCMAKE_C_COMPILER=${C_COMPILER})
endif()
if(CXX_COMPILER)
  list(APPEND configure_args -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
endif()
run("configuring the consumer" "${CMAKE_COMMAND}" -S "${consumer_dir}" -B "${WORK_DIR}/build" ${configure_args})
run("building the consumer" "${CMAKE_COMMAND}" --build "${WORK_DIR}/build")
# No LD_LIBRARY_PATH: consumer_cxx must find liboctobatch.so through its RPATH.
run("consumer_cxx" "${WORK_DIR}/build/consumer_cxx")
execute_process(COMMAND readelf -d "${WORK_DIR}/build/consumer_cxx" OUTPUT_VARIABLE dyn ERROR_QUIET)
if(NOT dyn MATCHES "Shared library: \\[liboctobatch\\.so\\.${ABI}\\]")
  message(FATAL_ERROR "consumer_cxx does not depend on liboctobatch.so.${ABI}:\n${dyn}")
endif()
message(STATUS "${run_output}")
run("consumer_static_c" "${WORK_DIR}/build/consumer_static_c")
message(STATUS "${run_output}")
execute_process(COMMAND readelf -d "${WORK_DIR}/build/consumer_static_c" OUTPUT_VARIABLE dyn ERROR_QUIET)
if(dyn MATCHES "liboctobatch")
  message(FATAL_ERROR "consumer_static_c depends on liboctobatch.so:\n${dyn}")
endif()

# --- 2. the version file refuses a version the package does not have --------------------------
foreach(wrong 0.2 1.0 99.0)
  execute_process(
    COMMAND "${CMAKE_COMMAND}" -S "${consumer_dir}" -B "${WORK_DIR}/build-version-${wrong}"
            ${configure_args} -DOCTOBATCH_CONSUMER_VERSION=${wrong}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(rc EQUAL 0)
    message(FATAL_ERROR "find_package(octobatch ${wrong} CONFIG REQUIRED) succeeded")
  endif()
  if(NOT out MATCHES "compatible with requested version \"${wrong}\"" OR NOT out MATCHES "version: ${VERSION}")
    message(FATAL_ERROR "find_package(octobatch ${wrong}) failed without CMake's version message:\n${out}")
  endif()
endforeach()

# --- 3. pkg-config -----------------------------------------------------------------------------
find_program(PKG_CONFIG_EXECUTABLE NAMES pkg-config pkgconf)
if(NOT PKG_CONFIG_EXECUTABLE)
  message(FATAL_ERROR "pkg-config not found (install pkg-config)")
endif()
set(pc_env "${CMAKE_COMMAND}" -E env "PKG_CONFIG_PATH=${prefix}/${LIBDIR}/pkgconfig")
run("pkg-config --cflags --libs octobatch" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --cflags --libs octobatch)
string(STRIP "${run_output}" pc_flags)
message(STATUS "pkg-config --cflags --libs octobatch: ${pc_flags}")
if(NOT pc_flags MATCHES "-loctobatch")
  message(FATAL_ERROR "pkg-config --libs octobatch lacks -loctobatch: ${pc_flags}")
endif()
run("pkg-config --modversion octobatch" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --modversion octobatch)
string(STRIP "${run_output}" pc_version)
if(NOT pc_version STREQUAL VERSION)
  message(FATAL_ERROR "pkg-config --modversion octobatch gives ${pc_version}, expected ${VERSION}")
endif()
run("pkg-config --static --libs octobatch" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --static --libs octobatch)
if(NOT C_COMPILER)
  set(C_COMPILER cc)
endif()
separate_arguments(pc_flags UNIX_COMMAND "${pc_flags}")
run("compiling main.c with the pkg-config flags"
    "${C_COMPILER}" -std=c11 -Wall -Wextra -Werror -pedantic "${consumer_dir}/main.c" ${pc_flags}
    -o "${WORK_DIR}/consumer_pkgconfig")
run("consumer_pkgconfig" "${CMAKE_COMMAND}" -E env "LD_LIBRARY_PATH=${prefix}/${LIBDIR}"
    "${WORK_DIR}/consumer_pkgconfig")
message(STATUS "${run_output}")
# The README's static link with pkg-config: the .a from the package's libdir, named.
run("pkg-config --variable=libdir octobatch" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --variable=libdir octobatch)
string(STRIP "${run_output}" pc_libdir)
run("pkg-config --cflags octobatch" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --cflags octobatch)
string(STRIP "${run_output}" pc_cflags)
separate_arguments(pc_cflags UNIX_COMMAND "${pc_cflags}")
run("compiling main.c against liboctobatch.a"
    "${C_COMPILER}" -std=c11 -Wall -Wextra -Werror -pedantic "${consumer_dir}/main.c" ${pc_cflags}
    "${pc_libdir}/liboctobatch.a" -lpthread -ldl -lm -o "${WORK_DIR}/consumer_pkgconfig_static")
run("consumer_pkgconfig_static" "${WORK_DIR}/consumer_pkgconfig_static")
message(STATUS "${run_output}")
execute_process(COMMAND readelf -d "${WORK_DIR}/consumer_pkgconfig_static" OUTPUT_VARIABLE dyn ERROR_QUIET)
if(dyn MATCHES "liboctobatch")
  message(FATAL_ERROR "consumer_pkgconfig_static depends on liboctobatch.so:\n${dyn}")
endif()
message(STATUS "consumer_package: OK")

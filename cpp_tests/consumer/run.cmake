# The consumer test (ctest: consumer_package), and the test of the installed Debian packages
# (scripts/deb.sh). Run as
#   cmake -DWORK_DIR=<scratch dir> -DVERSION=<x.y.z> -DABI=<n> [-DLIBDIR=lib]
#         (-DBUILD_DIR=<octobatch build> | -DPREFIX=<where octobatch is installed>)
#         [-DGENERATOR=...] [-DC_COMPILER=...] [-DCXX_COMPILER=...] -P run.cmake
# With BUILD_DIR it installs that build into <scratch>/prefix with `cmake --install`; with PREFIX
# it uses what is installed there (/usr for the packages). Then, as an outside project would:
#   1. checks the installed files, the link chain .so -> .so.<abi> -> .so.<version> and the
#      SONAME;
#   2. configures cpp_tests/consumer with find_package(octobatch CONFIG REQUIRED) and
#      -DCMAKE_PREFIX_PATH=<prefix>, builds it and runs its programs: consumer_cxx (shared
#      library + C++ layer + OctoMap; it finds liboctobatch.so through its RPATH, or in a system
#      dir), consumer_cxx_static (octobatch::cxx_static) and consumer_static_c (the static
#      library, from C), and checks which of them depend on liboctobatch.so;
#   3. checks that asking for a version the package does not have (0.2, 1.0, 99.0) fails with
#      CMake's version message;
#   4. compiles main.c with pkg-config (PKG_CONFIG_PATH set to the prefix's): with
#      `--libs octobatch` (run with LD_LIBRARY_PATH), with `--libs octobatch-static` and, fully
#      static, with `-static` and `--static --libs octobatch`; and main.cpp with
#      `--libs octobatch octomap`; and runs each.
cmake_minimum_required(VERSION 3.16)

foreach(var WORK_DIR ABI VERSION)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run.cmake needs -D${var}=...")
  endif()
endforeach()
if((DEFINED BUILD_DIR AND DEFINED PREFIX) OR (NOT DEFINED BUILD_DIR AND NOT DEFINED PREFIX))
  message(FATAL_ERROR "run.cmake needs one of -DBUILD_DIR=... and -DPREFIX=...")
endif()
if(NOT DEFINED LIBDIR)
  set(LIBDIR lib)
endif()
set(consumer_dir "${CMAKE_CURRENT_LIST_DIR}")
if(DEFINED PREFIX)
  set(prefix "${PREFIX}")
else()
  set(prefix "${WORK_DIR}/prefix")
endif()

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

# --- 1. the installed files ---------------------------------------------------------------------
if(DEFINED BUILD_DIR)
  run("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")
endif()
foreach(f include/octobatch/octobatch.h include/octobatch/octobatch.hpp include/octobatch/octomap.hpp
          ${LIBDIR}/liboctobatch.so ${LIBDIR}/liboctobatch.so.${ABI} ${LIBDIR}/liboctobatch.so.${VERSION}
          ${LIBDIR}/liboctobatch.a
          ${LIBDIR}/cmake/octobatch/octobatch-config.cmake
          ${LIBDIR}/cmake/octobatch/octobatch-config-version.cmake
          ${LIBDIR}/pkgconfig/octobatch.pc ${LIBDIR}/pkgconfig/octobatch-static.pc)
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
message(STATUS "installed in ${prefix}")

# --- 2. find_package from an outside project ---------------------------------------------------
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
# linkage(<program> <shared|static|none>): checks that the program depends on liboctobatch.so
# (shared), does not (static), or is fully static (none: no dynamic section).
function(linkage program expected)
  execute_process(COMMAND readelf -d "${program}" OUTPUT_VARIABLE dyn ERROR_VARIABLE dyn)
  if(expected STREQUAL "shared" AND NOT dyn MATCHES "Shared library: \\[liboctobatch\\.so\\.${ABI}\\]")
    message(FATAL_ERROR "${program} does not depend on liboctobatch.so.${ABI}:\n${dyn}")
  elseif(expected STREQUAL "static" AND dyn MATCHES "liboctobatch")
    message(FATAL_ERROR "${program} depends on liboctobatch.so:\n${dyn}")
  elseif(expected STREQUAL "none" AND NOT dyn MATCHES "no dynamic section")
    message(FATAL_ERROR "${program} is not fully static:\n${dyn}")
  endif()
endfunction()

# No LD_LIBRARY_PATH: consumer_cxx must find liboctobatch.so through its RPATH (or in /usr).
foreach(program_linkage consumer_cxx:shared consumer_cxx_static:static consumer_static_c:static)
  string(REPLACE ":" ";" program_linkage "${program_linkage}")
  list(GET program_linkage 0 program)
  list(GET program_linkage 1 expected)
  run("${program}" "${WORK_DIR}/build/${program}")
  message(STATUS "${program}: ${run_output}")
  linkage("${WORK_DIR}/build/${program}" ${expected})
endforeach()

# --- 3. the version file refuses a version the package does not have --------------------------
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

# --- 4. pkg-config -----------------------------------------------------------------------------
find_program(PKG_CONFIG_EXECUTABLE NAMES pkg-config pkgconf)
if(NOT PKG_CONFIG_EXECUTABLE)
  message(FATAL_ERROR "pkg-config not found (install pkg-config)")
endif()
set(pc_env "${CMAKE_COMMAND}" -E env "PKG_CONFIG_PATH=${prefix}/${LIBDIR}/pkgconfig")
if(NOT C_COMPILER)
  set(C_COMPILER cc)
endif()
if(NOT CXX_COMPILER)
  set(CXX_COMPILER c++)
endif()
run("pkg-config --modversion octobatch" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --modversion octobatch)
string(STRIP "${run_output}" pc_version)
if(NOT pc_version STREQUAL VERSION)
  message(FATAL_ERROR "pkg-config --modversion octobatch gives ${pc_version}, expected ${VERSION}")
endif()

# pkg_config_program(<name> <shared|static|none> <main.c|main.cpp> <pkg-config arguments>...):
# compiles the source (C11 or C++11) with `pkg-config --cflags --libs <arguments>` (and -static
# for a fully static program), runs it (with LD_LIBRARY_PATH pointing to the prefix's libdir) and
# checks its linkage.
function(pkg_config_program name expected source)
  list(JOIN ARGN " " arguments)
  run("pkg-config --cflags --libs ${arguments}" ${pc_env} "${PKG_CONFIG_EXECUTABLE}" --cflags --libs ${ARGN})
  string(STRIP "${run_output}" flags)
  message(STATUS "pkg-config --cflags --libs ${arguments}: ${flags}")
  separate_arguments(flags UNIX_COMMAND "${flags}")
  if(source MATCHES "[.]cpp$")
    set(compile "${CXX_COMPILER}" -std=c++11)
  else()
    set(compile "${C_COMPILER}" -std=c11)
  endif()
  if(expected STREQUAL "none")
    list(APPEND compile -static)
  endif()
  run("compiling ${source} for ${name}" ${compile} -Wall -Wextra -Werror -pedantic
      "${consumer_dir}/${source}" ${flags} -o "${WORK_DIR}/${name}")
  run("${name}" "${CMAKE_COMMAND}" -E env "LD_LIBRARY_PATH=${prefix}/${LIBDIR}" "${WORK_DIR}/${name}")
  message(STATUS "${name}: ${run_output}")
  linkage("${WORK_DIR}/${name}" ${expected})
endfunction()

pkg_config_program(consumer_pkgconfig shared main.c octobatch)
pkg_config_program(consumer_pkgconfig_static static main.c octobatch-static)
pkg_config_program(consumer_pkgconfig_full_static none main.c --static octobatch)
pkg_config_program(consumer_pkgconfig_cxx shared main.cpp octobatch octomap)
message(STATUS "consumer_package: OK")

cmake_minimum_required(VERSION 3.16)
project(octobatch VERSION 0.1.0 LANGUAGES C CXX)

# octobatch is a Rust crate; this file builds it with cargo and packages it for C and C++:
#   octobatch::octobatch  the shared library and the C header
#   octobatch::static     the static library
#   octobatch::cxx        the header-only C++ layer (links octobatch::octobatch)
# `cmake --install` installs both libraries, the headers, octobatch-config.cmake, its version
# file and octobatch.pc, and, with -DOCTOBATCH_BUILD_TOOLS=ON, the command-line tool `octobatch`.

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OCTOBATCH_BUILD_TESTS "Build the C++ tests against liboctomap" ON)
option(OCTOBATCH_BUILD_EXAMPLES "Build the example programs" ON)
set(OCTOBATCH_SANITIZE "" CACHE STRING
  "Sanitizer for the C++ tests and examples: address, undefined or thread (any -fsanitize= list)")

include(GNUInstallDirs)

# The crate's version must be the project's, and its ABI version names the shared library:
# liboctobatch.so.<abi> (its SONAME), installed as liboctobatch.so -> .so.<abi> -> .so.<version>.
file(STRINGS "${CMAKE_SOURCE_DIR}/Cargo.toml" OCTOBATCH_CRATE_VERSION REGEX "^version = " LIMIT_COUNT 1)
string(REGEX REPLACE "^version = \"(.*)\"$" "\\1" OCTOBATCH_CRATE_VERSION "${OCTOBATCH_CRATE_VERSION}")
if(NOT OCTOBATCH_CRATE_VERSION STREQUAL PROJECT_VERSION)
  message(FATAL_ERROR "Cargo.toml has version ${OCTOBATCH_CRATE_VERSION}, CMakeLists.txt ${PROJECT_VERSION}")
endif()
file(STRINGS "${CMAKE_SOURCE_DIR}/Cargo.toml" OCTOBATCH_ABI REGEX "^abi = \"[0-9]+\"$")
string(REGEX REPLACE "^abi = \"([0-9]+)\"$" "\\1" OCTOBATCH_ABI "${OCTOBATCH_ABI}")
if(NOT OCTOBATCH_ABI MATCHES "^[0-9]+$")
  message(FATAL_ERROR "Cargo.toml lacks its line abi = \"<number>\" ([package.metadata.octobatch])")
endif()
set(OCTOBATCH_LINK_NAME "${CMAKE_SHARED_LIBRARY_PREFIX}octobatch${CMAKE_SHARED_LIBRARY_SUFFIX}")
set(OCTOBATCH_SONAME "${OCTOBATCH_LINK_NAME}.${OCTOBATCH_ABI}")
set(OCTOBATCH_REAL_NAME "${OCTOBATCH_LINK_NAME}.${PROJECT_VERSION}")

find_program(CARGO_EXECUTABLE cargo HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin" REQUIRED)

option(OCTOBATCH_BUILD_TOOLS "Build (and install) the octobatch command-line tool (the crate in tools/) beside the library" OFF)
set(OCTOBATCH_CARGO_PROFILE "" CACHE STRING
  "cargo profile of the crate (empty: release, or dev where CMAKE_BUILD_TYPE is Debug)")
if(NOT OCTOBATCH_CARGO_PROFILE)
  if(CMAKE_BUILD_TYPE STREQUAL "Debug")
    set(OCTOBATCH_CARGO_PROFILE dev)
  else()
    set(OCTOBATCH_CARGO_PROFILE release)
  endif()
endif()
# cargo's output folder of the profile: target/debug for dev, else the profile's name.
if(OCTOBATCH_CARGO_PROFILE STREQUAL "dev")
  set(OCTOBATCH_CARGO_DIR debug)
else()
  set(OCTOBATCH_CARGO_DIR ${OCTOBATCH_CARGO_PROFILE})
endif()
# The library is the workspace's root package; the tool is its member octobatch-tools, built only
# when asked (the target octobatch_tool below), so that the library's build compiles none of the
# tool's dependencies.

# cargo's --target-dir. Each build tree has its own by default; scripts/test.sh points its builds
# at the repository's target/ so that the crate is compiled once for cargo test and CMake.
set(OCTOBATCH_CARGO_TARGET_DIR "${CMAKE_BINARY_DIR}/cargo" CACHE PATH "cargo --target-dir for the crate")
set(OCTOBATCH_LIB_DIR "${OCTOBATCH_CARGO_TARGET_DIR}/${OCTOBATCH_CARGO_DIR}")
set(OCTOBATCH_SHARED_LIB "${OCTOBATCH_LIB_DIR}/${CMAKE_SHARED_LIBRARY_PREFIX}octobatch${CMAKE_SHARED_LIBRARY_SUFFIX}")
set(OCTOBATCH_STATIC_LIB "${OCTOBATCH_LIB_DIR}/${CMAKE_STATIC_LIBRARY_PREFIX}octobatch${CMAKE_STATIC_LIBRARY_SUFFIX}")
# The command-line tool (tools/src/bin/octobatch/), built after the library.
set(OCTOBATCH_CLI "${OCTOBATCH_LIB_DIR}/octobatch${CMAKE_EXECUTABLE_SUFFIX}")

file(GLOB_RECURSE OCTOBATCH_RUST_SOURCES CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/src/*.rs"
  "${CMAKE_SOURCE_DIR}/tools/src/*.rs")
add_custom_command(
  OUTPUT "${OCTOBATCH_SHARED_LIB}" "${OCTOBATCH_STATIC_LIB}"
  BYPRODUCTS "${OCTOBATCH_LIB_DIR}/${OCTOBATCH_SONAME}"
  COMMAND "${CARGO_EXECUTABLE}" build -p octobatch --lib --profile ${OCTOBATCH_CARGO_PROFILE}
          --target-dir "${OCTOBATCH_CARGO_TARGET_DIR}"
  # Programs linked in this tree record the SONAME, and find it beside the library.
  COMMAND "${CMAKE_COMMAND}" -E create_symlink "${OCTOBATCH_LINK_NAME}" "${OCTOBATCH_LIB_DIR}/${OCTOBATCH_SONAME}"
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  DEPENDS ${OCTOBATCH_RUST_SOURCES} "${CMAKE_SOURCE_DIR}/Cargo.toml" "${CMAKE_SOURCE_DIR}/build.rs"
          "${CMAKE_SOURCE_DIR}/tools/Cargo.toml"
  COMMENT "Building the octobatch crate with cargo (${OCTOBATCH_CARGO_PROFILE})"
  USES_TERMINAL)
add_custom_target(octobatch_cargo ALL DEPENDS "${OCTOBATCH_SHARED_LIB}" "${OCTOBATCH_STATIC_LIB}")
if(OCTOBATCH_BUILD_TOOLS)
  # Run on every build: cargo knows whether the tool is up to date. (Its file is a byproduct, not
  # an OUTPUT: as an OUTPUT, named octobatch like the library target, CMake reports a cycle.)
  add_custom_target(octobatch_tool ALL
    COMMAND "${CARGO_EXECUTABLE}" build -p octobatch-tools --bin octobatch --profile ${OCTOBATCH_CARGO_PROFILE}
            --target-dir "${OCTOBATCH_CARGO_TARGET_DIR}"
    BYPRODUCTS "${OCTOBATCH_CLI}"
    WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
    COMMENT "Building the octobatch command-line tool with cargo (${OCTOBATCH_CARGO_PROFILE})"
    USES_TERMINAL)
  add_dependencies(octobatch_tool octobatch_cargo)
endif()

set(OCTOBATCH_INCLUDE_DIR "${CMAKE_SOURCE_DIR}/include")
find_package(Threads REQUIRED)

add_library(octobatch SHARED IMPORTED GLOBAL)
set_target_properties(octobatch PROPERTIES
  IMPORTED_LOCATION "${OCTOBATCH_SHARED_LIB}"
  IMPORTED_SONAME "${OCTOBATCH_SONAME}"
  INTERFACE_INCLUDE_DIRECTORIES "${OCTOBATCH_INCLUDE_DIR}")
add_dependencies(octobatch octobatch_cargo)
add_library(octobatch::octobatch ALIAS octobatch)

add_library(octobatch_static STATIC IMPORTED GLOBAL)
set_target_properties(octobatch_static PROPERTIES
  IMPORTED_LOCATION "${OCTOBATCH_STATIC_LIB}"
  INTERFACE_INCLUDE_DIRECTORIES "${OCTOBATCH_INCLUDE_DIR}"
  INTERFACE_LINK_LIBRARIES "Threads::Threads;${CMAKE_DL_LIBS};m"
  # A shared library that links it exports none of its symbols (Rust's or ob_*).
  INTERFACE_LINK_OPTIONS "LINKER:--exclude-libs,${CMAKE_STATIC_LIBRARY_PREFIX}octobatch${CMAKE_STATIC_LIBRARY_SUFFIX}")
add_dependencies(octobatch_static octobatch_cargo)
add_library(octobatch::static ALIAS octobatch_static)

add_library(octobatch_cxx INTERFACE)
target_link_libraries(octobatch_cxx INTERFACE octobatch::octobatch)
# C++11, as OctoMap 1.9 (cpp_tests/test_standard.cpp compiles the headers in C++11 to C++20).
target_compile_features(octobatch_cxx INTERFACE cxx_std_11)
add_library(octobatch::cxx ALIAS octobatch_cxx)
# The same C++ layer over the static library.
add_library(octobatch_cxx_static INTERFACE)
target_link_libraries(octobatch_cxx_static INTERFACE octobatch::static)
target_compile_features(octobatch_cxx_static INTERFACE cxx_std_11)
add_library(octobatch::cxx_static ALIAS octobatch_cxx_static)

# --- install ---------------------------------------------------------------------------------
# In three components, the Debian packages of cmake/packaging.cmake: runtime (liboctobatch0),
# development (liboctobatch-dev) and tools (octobatch-tools).
# The shared library as liboctobatch.so.<version>, with the links liboctobatch.so.<abi> (for the
# loader) and liboctobatch.so (for the linker's -loctobatch) to it.
install(FILES "${OCTOBATCH_SHARED_LIB}" DESTINATION "${CMAKE_INSTALL_LIBDIR}" RENAME "${OCTOBATCH_REAL_NAME}"
  COMPONENT runtime)
set(OCTOBATCH_LINKS_DIR "${CMAKE_BINARY_DIR}/install-links")
file(MAKE_DIRECTORY "${OCTOBATCH_LINKS_DIR}")
file(CREATE_LINK "${OCTOBATCH_REAL_NAME}" "${OCTOBATCH_LINKS_DIR}/${OCTOBATCH_SONAME}" SYMBOLIC)
file(CREATE_LINK "${OCTOBATCH_SONAME}" "${OCTOBATCH_LINKS_DIR}/${OCTOBATCH_LINK_NAME}" SYMBOLIC)
install(FILES "${OCTOBATCH_LINKS_DIR}/${OCTOBATCH_SONAME}" DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT runtime)
install(FILES "${OCTOBATCH_LINKS_DIR}/${OCTOBATCH_LINK_NAME}" "${OCTOBATCH_STATIC_LIB}"
  DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT development)
if(OCTOBATCH_BUILD_TOOLS)
  install(PROGRAMS "${OCTOBATCH_CLI}" DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT tools)
endif()
# `cmake --install --strip` (and CPack's packages) strip the shared library and the tool, which
# install(FILES) would not: they are built by cargo, not by a CMake target.
foreach(stripped "runtime:${CMAKE_INSTALL_LIBDIR}/${OCTOBATCH_REAL_NAME}" "tools:${CMAKE_INSTALL_BINDIR}/octobatch")
  string(REPLACE ":" ";" stripped "${stripped}")
  list(GET stripped 0 component)
  list(GET stripped 1 file)
  if(component STREQUAL "runtime" OR OCTOBATCH_BUILD_TOOLS)
    install(CODE "if(CMAKE_INSTALL_DO_STRIP)
  execute_process(COMMAND \"${CMAKE_STRIP}\" --strip-unneeded \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${file}\")
endif()" COMPONENT ${component})
  endif()
endforeach()
install(DIRECTORY include/octobatch DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}" COMPONENT development)

include(CMakePackageConfigHelpers)
set(OCTOBATCH_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/octobatch")
configure_package_config_file(cmake/octobatch-config.cmake.in
  "${CMAKE_BINARY_DIR}/octobatch-config.cmake"
  INSTALL_DESTINATION "${OCTOBATCH_CMAKE_DIR}"
  PATH_VARS CMAKE_INSTALL_LIBDIR CMAKE_INSTALL_INCLUDEDIR)
write_basic_package_version_file("${CMAKE_BINARY_DIR}/octobatch-config-version.cmake"
  COMPATIBILITY SameMinorVersion)
# octobatch.pc finds its prefix from where it lies (${pcfiledir}), so that it stays right after
# `cmake --install --prefix <anywhere>`; absolute install dirs and the system prefix /usr (the
# Debian packages, where pkg-config then drops -I/usr/include) are written as they are.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(OCTOBATCH_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH OCTOBATCH_PC_UP "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
  string(REGEX REPLACE "/$" "" OCTOBATCH_PC_UP "${OCTOBATCH_PC_UP}")
  set(OCTOBATCH_PC_PREFIX "\${pcfiledir}/${OCTOBATCH_PC_UP}")
endif()
foreach(dir LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${CMAKE_INSTALL_${dir}}")
    set(OCTOBATCH_PC_${dir} "${CMAKE_INSTALL_${dir}}")
  else()
    set(OCTOBATCH_PC_${dir} "\${prefix}/${CMAKE_INSTALL_${dir}}")
  endif()
endforeach()
configure_file(cmake/octobatch.pc.in "${CMAKE_BINARY_DIR}/octobatch.pc" @ONLY)
configure_file(cmake/octobatch-static.pc.in "${CMAKE_BINARY_DIR}/octobatch-static.pc" @ONLY)
install(FILES "${CMAKE_BINARY_DIR}/octobatch-config.cmake" "${CMAKE_BINARY_DIR}/octobatch-config-version.cmake"
  DESTINATION "${OCTOBATCH_CMAKE_DIR}" COMPONENT development)
install(FILES "${CMAKE_BINARY_DIR}/octobatch.pc" "${CMAKE_BINARY_DIR}/octobatch-static.pc" DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig"
  COMPONENT development)

include(cmake/packaging.cmake)

# --- tests and examples ----------------------------------------------------------------------
set(OCTOBATCH_WARNINGS -Wall -Wextra -Werror)
if(OCTOBATCH_SANITIZE)
  set(OCTOBATCH_SANITIZE_FLAGS -fsanitize=${OCTOBATCH_SANITIZE} -fno-omit-frame-pointer)
  if(OCTOBATCH_SANITIZE MATCHES "undefined")
    # A finding stops the program with a failing exit code instead of a message only.
    list(APPEND OCTOBATCH_SANITIZE_FLAGS -fno-sanitize-recover=undefined)
  endif()
endif()
set(OCTOMAP_DATA_DIR "/usr/share/doc/liboctomap-dev/examples/data" CACHE PATH "Debian's OctoMap example data")

if(OCTOBATCH_BUILD_TESTS OR OCTOBATCH_BUILD_EXAMPLES)
  find_package(octomap REQUIRED)
endif()

# octobatch_program(name source...): a C++ program linked with octobatch and liboctomap.
function(octobatch_program name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE octobatch::cxx ${OCTOMAP_LIBRARIES})
  target_include_directories(${name} SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_compile_options(${name} PRIVATE ${OCTOBATCH_WARNINGS} ${OCTOBATCH_SANITIZE_FLAGS})
  target_link_options(${name} PRIVATE ${OCTOBATCH_SANITIZE_FLAGS})
  target_compile_definitions(${name} PRIVATE OCTOMAP_DATA_DIR="${OCTOMAP_DATA_DIR}")
endfunction()

if(OCTOBATCH_BUILD_EXAMPLES)
  add_subdirectory(examples)
  add_subdirectory(cpp_tests/bench)
endif()
if(OCTOBATCH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp_tests)
endif()

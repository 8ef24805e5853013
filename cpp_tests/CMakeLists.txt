# C++ tests against Debian's liboctomap, run by ctest. Data-driven tests find Debian's example
# data in OCTOMAP_DATA_DIR or skip their part that needs it (exit code 77, which ctest reports as
# Skipped) with a message naming liboctomap-dev; under CI=true they fail instead (common.hpp).

# octobatch_test(name source...): a test program registered with ctest.
function(octobatch_test name)
  octobatch_program(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
  if(OCTOBATCH_SANITIZE)
    # Sanitized OctoMap runs many times slower: the heavy tests sample their cases (common.hpp).
    set_tests_properties(${name} PROPERTIES ENVIRONMENT OCTOBATCH_TEST_LIGHT=1)
  endif()
endfunction()

octobatch_test(test_ray_keys test_ray_keys.cpp)

# --- bad input, the C header from C, the installed package ----------------------------------
# Every C ABI function given NULL, NaN/inf and out-of-range input (and the C++ layer's Error).
octobatch_test(test_bad_input test_bad_input.cpp)

# The C header from plain C11 (test_c_header) and C99 (test_c99_header), pedantic; C programs,
# so not octobatch_program.
foreach(name_std test_c_header:11 test_c99_header:99)
  string(REPLACE ":" ";" name_std "${name_std}")
  list(GET name_std 0 name)
  list(GET name_std 1 std)
  add_executable(${name} test_c_header.c)
  target_link_libraries(${name} PRIVATE octobatch::octobatch)
  set_target_properties(${name} PROPERTIES C_STANDARD ${std} C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE ${OCTOBATCH_WARNINGS} -pedantic ${OCTOBATCH_SANITIZE_FLAGS})
  target_link_options(${name} PRIVATE ${OCTOBATCH_SANITIZE_FLAGS})
  add_test(NAME ${name} COMMAND ${name})
endforeach()

# The C++ headers in every standard from C++11 (OctoMap 1.9's) to C++20, pedantic, each a program
# that runs; and as C++98, where they must stop at one #error naming the minimum standard.
foreach(std 11 14 17 20)
  octobatch_program(test_cxx${std} test_standard.cpp)
  set_target_properties(test_cxx${std} PROPERTIES CXX_STANDARD ${std} CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  target_compile_options(test_cxx${std} PRIVATE -Wpedantic)
  add_test(NAME test_cxx${std} COMMAND test_cxx${std})
endforeach()
add_test(NAME test_cxx98_error
  COMMAND "${CMAKE_CXX_COMPILER}" -std=c++98 -fsyntax-only "-I${OCTOBATCH_INCLUDE_DIR}"
          "${CMAKE_CURRENT_SOURCE_DIR}/test_cxx98.cpp")
# Only the #error: any other error (a page of template errors) fails the test.
set_tests_properties(test_cxx98_error PROPERTIES
  PASS_REGULAR_EXPRESSION "#error \"octobatch's C\\+\\+ headers need C\\+\\+11 or later"
  FAIL_REGULAR_EXPRESSION "error: [^#]")

# exported_symbols: the shared library exports the header's functions and nothing else.
add_test(NAME exported_symbols
  COMMAND "${CMAKE_COMMAND}" "-DLIBRARY=${OCTOBATCH_SHARED_LIB}" "-DHEADER=${OCTOBATCH_INCLUDE_DIR}/octobatch/octobatch.h"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/exported_symbols.cmake")
# plugin_static: the static library inside a plugin that a program loads with dlopen works, and
# the plugin exports none of octobatch's or Rust's symbols (octobatch::static links with
# --exclude-libs for it).
add_library(octobatch_plugin MODULE plugin/plugin.c)
target_link_libraries(octobatch_plugin PRIVATE octobatch::static)
set_target_properties(octobatch_plugin PROPERTIES C_STANDARD 11 C_VISIBILITY_PRESET hidden)
target_compile_options(octobatch_plugin PRIVATE ${OCTOBATCH_WARNINGS})
add_executable(load_plugin plugin/load_plugin.c)
target_link_libraries(load_plugin PRIVATE ${CMAKE_DL_LIBS})
target_compile_options(load_plugin PRIVATE ${OCTOBATCH_WARNINGS})
add_test(NAME plugin_static
  COMMAND "${CMAKE_COMMAND}" "-DLOADER=$<TARGET_FILE:load_plugin>" "-DPLUGIN=$<TARGET_FILE:octobatch_plugin>"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/plugin/check.cmake")

# doxygen_headers: doxygen on the headers (docs/Doxyfile) without a warning, so every member is
# documented, and the page lists the C and C++ API (doxygen.cmake). Skipped without doxygen,
# a failure under CI=true. Not repeated under a sanitizer.
if(NOT OCTOBATCH_SANITIZE)
  add_test(NAME doxygen_headers
    COMMAND "${CMAKE_COMMAND}" "-DSOURCE_DIR=${CMAKE_SOURCE_DIR}" "-DOUTPUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/doc"
            -P "${CMAKE_CURRENT_SOURCE_DIR}/doxygen.cmake")
  set_tests_properties(doxygen_headers PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
endif()

# consumer_package: installs this build into a scratch prefix, then builds and runs
# cpp_tests/consumer against it with find_package(octobatch) and pkg-config (see run.cmake).
# Not under a sanitizer: the consumer is built without one.
if(NOT OCTOBATCH_SANITIZE)
  add_test(NAME consumer_package
    COMMAND "${CMAKE_COMMAND}"
            "-DBUILD_DIR=${CMAKE_BINARY_DIR}" "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer"
            "-DLIBDIR=${CMAKE_INSTALL_LIBDIR}" "-DVERSION=${PROJECT_VERSION}" "-DABI=${OCTOBATCH_ABI}"
            "-DGENERATOR=${CMAKE_GENERATOR}" "-DC_COMPILER=${CMAKE_C_COMPILER}"
            "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}"
            -P "${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake")
  set_tests_properties(consumer_package PROPERTIES TIMEOUT 600)
endif()
octobatch_test(test_compute_update test_compute_update.cpp)
octobatch_test(test_insert_pointcloud test_insert_pointcloud.cpp)

# Under OCTOBATCH_SANITIZE=address: a deliberate heap overflow that must be reported, proving that
# the sanitizer reaches the test programs.
if(OCTOBATCH_SANITIZE MATCHES "address")
  octobatch_program(asan_canary asan_canary.cpp)
  # Without UBSan, whose object-size check would stop the program first.
  target_compile_options(asan_canary PRIVATE -fno-sanitize=undefined)
  add_test(NAME asan_canary COMMAND asan_canary)
  set_tests_properties(asan_canary PROPERTIES PASS_REGULAR_EXPRESSION "AddressSanitizer: heap-buffer-overflow")
endif()
# Under OCTOBATCH_SANITIZE=undefined: a deliberate signed overflow that must be reported, and stop
# the program (-fno-sanitize-recover), proving that UBSan reaches the test programs.
if(OCTOBATCH_SANITIZE MATCHES "undefined")
  octobatch_program(ubsan_canary ubsan_canary.cpp)
  add_test(NAME ubsan_canary COMMAND ubsan_canary)
  set_tests_properties(ubsan_canary PROPERTIES
    PASS_REGULAR_EXPRESSION "runtime error: signed integer overflow"
    FAIL_REGULAR_EXPRESSION "the overflow was not detected")
endif()
octobatch_test(test_map_exact test_map_exact.cpp)

# test_corridor: the corridor benchmark set, generated on first use into OCTOBATCH_CORRIDOR_GRAPH.
# Another build's copy may be named there (scripts/test.sh hands the sanitizer build the Release
# build's): OctoMap's casting of the 66 scans takes minutes when it is instrumented.
set(OCTOBATCH_CORRIDOR_GRAPH "${CMAKE_BINARY_DIR}/corridor.graph" CACHE FILEPATH
  "the corridor benchmark set of test_corridor and the benchmarks, generated there on first use")
octobatch_test(test_corridor test_corridor.cpp)
target_compile_definitions(test_corridor PRIVATE OCTOBATCH_CORRIDOR_GRAPH="${OCTOBATCH_CORRIDOR_GRAPH}")
set_tests_properties(test_corridor PROPERTIES TIMEOUT 900)
# corridor_cli: the command-line tool's Rust generator writes test_corridor's set byte for byte.
if(OCTOBATCH_BUILD_TOOLS AND NOT OCTOBATCH_SANITIZE)
  add_test(NAME corridor_cli
    COMMAND "${CMAKE_COMMAND}" "-DOCTOBATCH=${OCTOBATCH_CLI}" "-DREFERENCE=${OCTOBATCH_CORRIDOR_GRAPH}"
            "-DDATA=${OCTOMAP_DATA_DIR}" "-DOUT=${CMAKE_CURRENT_BINARY_DIR}/corridor_cli.graph"
            -P "${CMAKE_CURRENT_SOURCE_DIR}/corridor_cli.cmake")
  set_tests_properties(corridor_cli PROPERTIES DEPENDS test_corridor TIMEOUT 600 SKIP_REGULAR_EXPRESSION "SKIPPED:")
endif()
octobatch_test(test_map_queries test_map_queries.cpp)
octobatch_test(test_map_changes test_map_changes.cpp)
octobatch_test(test_map_rays test_map_rays.cpp)
# The whole tree and single nodes: begin_tree, calcNumNodes, memoryFullGrid, operator==, copies,
# deleteNode.
octobatch_test(test_map_tree test_map_tree.cpp)
# Node handles against OcTree's node pointers: navigation, editing, misuse.
octobatch_test(test_map_nodes test_map_nodes.cpp)
octobatch_test(test_map_files test_map_files.cpp)
# applyBatch and the drop-ins into OctoMap's OcTree, ColorOcTree, OcTreeStamped and a derived class.
octobatch_test(test_apply_batch test_apply_batch.cpp)
# ColorMap and StampedMap against ColorOcTree and OcTreeStamped: trees, colours, stamps, files.
octobatch_test(test_color_stamped test_color_stamped.cpp)
# Updater and Map handles used in a fork()ed child: the same results, no hang, a clean free.
octobatch_test(test_fork test_fork.cpp)
set_tests_properties(test_fork PROPERTIES TIMEOUT 300)
# Running out of memory under RLIMIT_AS; not under a sanitizer, whose shadow memory needs far more
# address space than any such limit allows.
if(NOT OCTOBATCH_SANITIZE)
  octobatch_test(test_out_of_memory test_out_of_memory.cpp)
  set_tests_properties(test_out_of_memory PROPERTIES TIMEOUT 600)
endif()

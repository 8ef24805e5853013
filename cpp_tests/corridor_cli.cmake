# corridor_cli: `octobatch corridor` (the Rust generator) writes the corridor benchmark set byte
# for byte as the C++ generator (test_corridor, cpp_tests/bench/corridor.hpp) wrote REFERENCE.
# Usage: cmake -DOCTOBATCH=<octobatch> -DREFERENCE=<corridor.graph> -DDATA=<data dir>
#              -DOUT=<scratch .graph> -P corridor_cli.cmake
# A missing prerequisite skips the test (ctest's SKIP_REGULAR_EXPRESSION "SKIPPED:"), the line also
# appended to $ENV{OCTOBATCH_SKIP_LOG}; under CI=true it fails the test instead.
include("${CMAKE_CURRENT_LIST_DIR}/skip.cmake")
if(NOT EXISTS "${DATA}/geb079.bt" OR NOT EXISTS "${DATA}/scan.dat.bz2")
  octobatch_skip(corridor_cli "${DATA}/geb079.bt or scan.dat.bz2 not found; install the Debian package liboctomap-dev")
  return()
endif()
if(NOT EXISTS "${REFERENCE}")
  octobatch_skip(corridor_cli "${REFERENCE} not found; test_corridor writes it")
  return()
endif()
execute_process(
  COMMAND "${OCTOBATCH}" --quiet corridor -o "${OUT}" --map "${DATA}/geb079.bt" --pattern "${DATA}/scan.dat.bz2"
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "octobatch corridor failed: ${rc}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -E compare_files "${OUT}" "${REFERENCE}" RESULT_VARIABLE same)
if(NOT same EQUAL 0)
  message(FATAL_ERROR "${OUT} (octobatch corridor) differs from ${REFERENCE} (the C++ generator)")
endif()
message("octobatch corridor wrote the C++ generator's corridor set byte for byte")

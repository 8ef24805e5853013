# corridor_cli: `octobatch corridor` (the Rust generator) writes the corridor benchmark set byte
# for byte as the C++ generator (test_corridor, cpp_tests/bench/corridor.hpp) wrote REFERENCE.
# Usage: cmake -DOCTOBATCH=<octobatch> -DREFERENCE=<corridor.graph> -DDATA=<data dir>
#              -DOUT=<scratch .graph> -P corridor_cli.cmake
if(NOT EXISTS "${DATA}/geb079.bt" OR NOT EXISTS "${DATA}/scan.dat.bz2")
  message("skipped: ${DATA}/geb079.bt or scan.dat.bz2 not found (install liboctomap-dev)")
  return()
endif()
if(NOT EXISTS "${REFERENCE}")
  message("skipped: ${REFERENCE} not found (test_corridor writes it)")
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

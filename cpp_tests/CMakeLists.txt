# C++ tests against Debian's liboctomap, run by ctest. Data-driven tests find Debian's example
# data in OCTOMAP_DATA_DIR or skip (exit code 77) with a message naming liboctomap-dev.

# octobatch_test(name source...): a test program registered with ctest.
function(octobatch_test name)
  octobatch_program(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
endfunction()

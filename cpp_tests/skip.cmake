# octobatch_skip(<test> <why>): reports a test script's missing prerequisite. It prints
# "SKIPPED: <test> (<why>)", which ctest's SKIP_REGULAR_EXPRESSION "SKIPPED:" reports as Skipped,
# and appends that line to $ENV{OCTOBATCH_SKIP_LOG}; under CI=true it fails the test instead.
# The caller returns after it.
function(octobatch_skip test why)
  if("$ENV{CI}" MATCHES "^(true|TRUE|1)$")
    message(FATAL_ERROR "${test} cannot run: ${why} (CI=true: a missing prerequisite fails the test)")
  endif()
  if(DEFINED ENV{OCTOBATCH_SKIP_LOG})
    file(APPEND "$ENV{OCTOBATCH_SKIP_LOG}" "SKIPPED: ${test} (${why})\n")
  endif()
  message("SKIPPED: ${test} (${why})")
endfunction()

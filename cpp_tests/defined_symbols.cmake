# defined_symbols(<file> <variable>): the names of the dynamic symbols that the shared object
# <file> defines (`nm -D --defined-only`, versions dropped), as a list in <variable>. Included
# by exported_symbols.cmake and plugin/check.cmake.
function(defined_symbols file variable)
  execute_process(COMMAND nm -D --defined-only "${file}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "nm -D --defined-only ${file} failed (${rc}): ${err}")
  endif()
  # Lines "<address> <type> <name>", the name maybe with a version ("@@...").
  string(REGEX MATCHALL "[^\n]+" lines "${out}")
  set(names)
  foreach(line IN LISTS lines)
    if(line MATCHES "^[0-9a-fA-F]+ [A-Za-z] ([^@ ]+)")
      list(APPEND names "${CMAKE_MATCH_1}")
    endif()
  endforeach()
  set(${variable} "${names}" PARENT_SCOPE)
endfunction()

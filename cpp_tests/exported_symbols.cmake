# exported_symbols (ctest): the shared library exports exactly the functions that the C header
# declares, nothing of Rust's standard library or of the crates it is built from. Run as
#   cmake -DLIBRARY=<liboctobatch.so> -DHEADER=<octobatch.h> -P exported_symbols.cmake
include("${CMAKE_CURRENT_LIST_DIR}/defined_symbols.cmake")
defined_symbols("${LIBRARY}" exported)
# The header's function declarations: "<type> ob_name(" at the start of a line.
file(STRINGS "${HEADER}" declarations REGEX "^[A-Za-z].*[ *]ob_[a-z0-9_]+\\(")
set(declared)
foreach(line IN LISTS declarations)
  string(REGEX MATCH "ob_[a-z0-9_]+\\(" name "${line}")
  string(REGEX REPLACE "\\($" "" name "${name}")
  list(APPEND declared "${name}")
endforeach()
list(LENGTH declared n)
if(n EQUAL 0)
  message(FATAL_ERROR "found no function declarations in ${HEADER}")
endif()
set(extra ${exported})
list(REMOVE_ITEM extra ${declared})
set(missing ${declared})
list(REMOVE_ITEM missing ${exported})
if(extra OR missing)
  list(JOIN extra "\n  " extra)
  list(JOIN missing "\n  " missing)
  message(FATAL_ERROR "${LIBRARY} exports what the header does not declare:\n  ${extra}\n"
                      "and lacks what it declares:\n  ${missing}")
endif()
message(STATUS "exported_symbols: the ${n} functions of the header, nothing else")

# plugin_static (ctest): a shared plugin that links octobatch's static library loads and works,
# and exports only its own function: none of octobatch's ob_* functions, nothing of Rust's. Run as
#   cmake -DLOADER=<load_plugin> -DPLUGIN=<plugin .so> -P check.cmake
execute_process(COMMAND "${LOADER}" "${PLUGIN}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "load_plugin ${PLUGIN} failed (${rc}):\n${out}")
endif()
message(STATUS "${out}")
include("${CMAKE_CURRENT_LIST_DIR}/../defined_symbols.cmake")
defined_symbols("${PLUGIN}" symbols)
set(foreign ${symbols})
list(REMOVE_ITEM foreign plugin_keys)
if(foreign)
  list(LENGTH foreign n)
  list(SUBLIST foreign 0 20 first)
  list(JOIN first "\n  " first)
  message(FATAL_ERROR "${PLUGIN} exports ${n} symbols besides plugin_keys, among them:\n  ${first}")
endif()
message(STATUS "plugin_static: the plugin exports plugin_keys alone")

# The test doxygen_headers. Run as
#   cmake -DSOURCE_DIR=<repository> -DOUTPUT_DIR=<scratch dir> -P doxygen.cmake
# Runs doxygen with docs/Doxyfile (warnings are errors there: an undocumented member fails),
# writing into OUTPUT_DIR, and checks that the HTML pages of the C header, the C++ classes and a
# few members exist. Without doxygen it prints a SKIPPED line (ctest: Skipped) and appends it to
# $OCTOBATCH_SKIP_LOG; under CI=true it fails instead.
cmake_minimum_required(VERSION 3.16)

include("${CMAKE_CURRENT_LIST_DIR}/skip.cmake")
find_program(DOXYGEN doxygen)
if(NOT DOXYGEN)
  octobatch_skip(doxygen_headers "no doxygen: apt-get install doxygen")
  return()
endif()

file(REMOVE_RECURSE "${OUTPUT_DIR}")
file(MAKE_DIRECTORY "${OUTPUT_DIR}")
file(WRITE "${OUTPUT_DIR}/Doxyfile" "@INCLUDE = ${SOURCE_DIR}/docs/Doxyfile\nOUTPUT_DIRECTORY = ${OUTPUT_DIR}\n")
execute_process(COMMAND "${DOXYGEN}" "${OUTPUT_DIR}/Doxyfile" WORKING_DIRECTORY "${SOURCE_DIR}"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out STREQUAL "")
  message(FATAL_ERROR "doxygen on the headers failed (${rc}) or warned:\n${out}")
endif()

set(html "${OUTPUT_DIR}/html")
foreach(page index.html octobatch_8h.html classoctobatch_1_1Updater.html classoctobatch_1_1Map.html
             classoctobatch_1_1Batch.html)
  if(NOT EXISTS "${html}/${page}")
    message(FATAL_ERROR "doxygen wrote no ${page}")
  endif()
endforeach()
file(READ "${html}/octobatch_8h.html" c_page)
file(READ "${html}/classoctobatch_1_1Updater.html" updater_page)
foreach(name ob_updater_compute_update ob_map_insert_point_cloud ob_status OB_OUT_OF_MEMORY)
  if(NOT c_page MATCHES "${name}")
    message(FATAL_ERROR "the page of octobatch.h lacks ${name}")
  endif()
endforeach()
foreach(name computeUpdate insertPointCloud distribution)
  if(NOT updater_page MATCHES "${name}")
    message(FATAL_ERROR "the page of octobatch::Updater lacks ${name}")
  endif()
endforeach()
message(STATUS "doxygen_headers: OK (${html}/index.html)")

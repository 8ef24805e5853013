# A project outside octobatch that uses its installed CMake package, as any application would.
# run.cmake installs the build into a temporary prefix and configures this with
# -DCMAKE_PREFIX_PATH=<prefix>; it is not part of the main build.
cmake_minimum_required(VERSION 3.16)
project(octobatch_consumer LANGUAGES C CXX)

# The version check goes through octobatch-config-version.cmake.
set(OCTOBATCH_CONSUMER_VERSION "0.1" CACHE STRING "The octobatch version to ask find_package for")
find_package(octobatch ${OCTOBATCH_CONSUMER_VERSION} CONFIG REQUIRED)
find_package(octomap REQUIRED)
message(STATUS "Found octobatch ${octobatch_VERSION} in ${octobatch_DIR}")

# C++ against the shared library and the C++ layer, together with Debian's OctoMap.
add_executable(consumer_cxx main.cpp)
target_link_libraries(consumer_cxx PRIVATE octobatch::cxx octobatch::octobatch ${OCTOMAP_LIBRARIES})
target_include_directories(consumer_cxx SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_options(consumer_cxx PRIVATE -Wall -Wextra -Werror)

# Plain C against the static library: no liboctobatch.so needed at run time.
add_executable(consumer_static_c main.c)
target_link_libraries(consumer_static_c PRIVATE octobatch::static)
set_target_properties(consumer_static_c PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(consumer_static_c PRIVATE -Wall -Wextra -Werror -pedantic)

# C++ against the static library and the C++ layer: no liboctobatch.so needed at run time.
add_executable(consumer_cxx_static main.cpp)
target_link_libraries(consumer_cxx_static PRIVATE octobatch::cxx_static ${OCTOMAP_LIBRARIES})
target_include_directories(consumer_cxx_static SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_options(consumer_cxx_static PRIVATE -Wall -Wextra -Werror)

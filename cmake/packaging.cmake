# Debian packages of octobatch, built with CPack (`cpack -G DEB` in a build configured with
# -DCMAKE_INSTALL_PREFIX=/usr, so that GNUInstallDirs gives the multiarch lib dir), as Debian
# splits a library:
#   liboctobatch0      the shared library liboctobatch.so.0 (component runtime)
#   liboctobatch-dev   headers, the liboctobatch.so link, the static library, the CMake package
#                      and octobatch.pc (component development)
#   octobatch-tools    the command-line tool (component tools, with -DOCTOBATCH_BUILD_TOOLS=ON)
# Each carries /usr/share/doc/<package>/copyright (from LICENSE) and changelog.Debian.gz.
# scripts/deb.sh builds, checks (lintian), installs and uses them.

set(OCTOBATCH_MAINTAINER "octobatch developers <maintainers@users.noreply.octobatch.example>")
set(OCTOBATCH_DEB_RUNTIME "liboctobatch${OCTOBATCH_ABI}")
# The Debian revision of the packages: their version is <version>-<revision>.
set(OCTOBATCH_DEB_REVISION 1)
set(OCTOBATCH_DEB_VERSION "${PROJECT_VERSION}-${OCTOBATCH_DEB_REVISION}")

# The Debian copyright file (machine-readable format) and changelog of every package.
file(READ "${CMAKE_SOURCE_DIR}/LICENSE" OCTOBATCH_LICENSE)
string(REGEX REPLACE "\n$" "" OCTOBATCH_LICENSE "${OCTOBATCH_LICENSE}")
string(REGEX REPLACE "\n\n" "\n.\n" OCTOBATCH_LICENSE "${OCTOBATCH_LICENSE}")
string(REGEX REPLACE "\n" "\n " OCTOBATCH_LICENSE " ${OCTOBATCH_LICENSE}")
string(TIMESTAMP OCTOBATCH_DATE "%a, %d %b %Y %H:%M:%S +0000" UTC)
set(OCTOBATCH_DEB_DOC "${CMAKE_BINARY_DIR}/deb-doc")
file(WRITE "${OCTOBATCH_DEB_DOC}/copyright"
  "Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/\n"
  "Upstream-Name: octobatch\n\n"
  "Files: *\n"
  "Copyright: 2026 the octobatch developers\n"
  "License: BSD-3-Clause\n${OCTOBATCH_LICENSE}\n")
file(WRITE "${OCTOBATCH_DEB_DOC}/changelog.Debian"
  "octobatch (${OCTOBATCH_DEB_VERSION}) unstable; urgency=medium\n\n"
  "  * Release ${PROJECT_VERSION}.\n\n"
  " -- ${OCTOBATCH_MAINTAINER}  ${OCTOBATCH_DATE}\n")
find_program(OCTOBATCH_GZIP gzip)
if(OCTOBATCH_GZIP)
  execute_process(COMMAND "${OCTOBATCH_GZIP}" -9nf "${OCTOBATCH_DEB_DOC}/changelog.Debian")
  set(components runtime development tools)
  set(packages "${OCTOBATCH_DEB_RUNTIME}" liboctobatch-dev octobatch-tools)
  foreach(component package IN ZIP_LISTS components packages)
    if(component STREQUAL "tools" AND NOT OCTOBATCH_BUILD_TOOLS)
      continue()
    endif()
    install(FILES "${OCTOBATCH_DEB_DOC}/copyright" "${OCTOBATCH_DEB_DOC}/changelog.Debian.gz"
      DESTINATION "${CMAKE_INSTALL_DATAROOTDIR}/doc/${package}" COMPONENT ${component})
  endforeach()
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME octobatch)
set(CPACK_PACKAGE_VENDOR "the octobatch developers")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_CONTACT "${OCTOBATCH_MAINTAINER}")
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime development)
if(OCTOBATCH_BUILD_TOOLS)
  list(APPEND CPACK_COMPONENTS_ALL tools)
endif()
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE ${OCTOBATCH_DEB_REVISION})
# The shlibs file of liboctobatch0 (the development package has no shared library), whose
# triggers run ldconfig.
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY ">=")
# The shared library and the tool without their symbol tables, as Debian ships them (the install
# rules of CMakeLists.txt strip them where the install strips, as `cmake --install --strip`); the
# static library keeps its symbols, which a link needs.
set(CPACK_STRIP_FILES ON)
# The loader's cache is rebuilt by a trigger, as Debian's policy asks.
file(WRITE "${OCTOBATCH_DEB_DOC}/triggers" "activate-noawait ldconfig\n")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA "${OCTOBATCH_DEB_DOC}/triggers")
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME "${OCTOBATCH_DEB_RUNTIME}")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION libs)
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION "OctoMap-exact occupancy-map updates, fast (shared library)
octobatch computes the key batches that OctoMap's OcTree::insertPointCloud
applies, bit for bit, with parallel ray batching, and applies them to a tree
in one pass; or keeps a map of its own with OctoMap's semantics and files.

This package holds the shared library.")

set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_NAME liboctobatch-dev)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_DEPENDS "${OCTOBATCH_DEB_RUNTIME} (= ${OCTOBATCH_DEB_VERSION}), liboctomap-dev")
set(CPACK_DEBIAN_DEVELOPMENT_DESCRIPTION "OctoMap-exact occupancy-map updates, fast (development files)
octobatch computes the key batches that OctoMap's OcTree::insertPointCloud
applies, bit for bit, with parallel ray batching, and applies them to a tree
in one pass; or keeps a map of its own with OctoMap's semantics and files.

This package holds the C and C++ headers, the static library, the CMake
package (find_package(octobatch)) and the pkg-config file.")

set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME octobatch-tools)
set(CPACK_DEBIAN_TOOLS_PACKAGE_SECTION science)
set(CPACK_DEBIAN_TOOLS_DESCRIPTION "OctoMap-exact occupancy-map updates, fast (command-line tool)
octobatch computes the key batches that OctoMap's OcTree::insertPointCloud
applies, bit for bit, with parallel ray batching.

This package holds the command-line tool octobatch: OctoMap's graph2tree
done fast, the benchmark, map and scan statistics, map comparison and
pictures of maps and ray distributions.")

include(CPack)

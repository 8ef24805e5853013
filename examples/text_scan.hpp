// Reading plain-text point clouds ("x y z" per line, as Debian's scan.dat) into an
// octomap::Pointcloud; files ending in .bz2 are read through bzip2. Shared by the main job and
// the benchmark programs.
#ifndef OCTOBATCH_EXAMPLES_TEXT_SCAN_HPP
#define OCTOBATCH_EXAMPLES_TEXT_SCAN_HPP

#include <octomap/Pointcloud.h>

#include <cstdio>
#include <stdexcept>
#include <string>

namespace text_scan {

/// Reads "x y z" lines; lines that do not start with three numbers are skipped.
inline octomap::Pointcloud read(const std::string& path) {
  octomap::Pointcloud cloud;
  const bool bz2 = path.size() > 4 && path.compare(path.size() - 4, 4, ".bz2") == 0;
  const std::string command = "bzip2 -dc '" + path + "'";
  FILE* f = bz2 ? popen(command.c_str(), "r") : std::fopen(path.c_str(), "r");
  if (!f) throw std::runtime_error("cannot open " + path);
  char line[512];
  while (std::fgets(line, sizeof line, f)) {
    float x, y, z;
    if (std::sscanf(line, "%f %f %f", &x, &y, &z) == 3) cloud.push_back(x, y, z);
  }
  if (bz2) pclose(f); else std::fclose(f);
  return cloud;
}

}  // namespace text_scan

#endif

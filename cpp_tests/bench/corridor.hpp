// The corridor benchmark set: 66 scans simulated in Debian's geb079.bt (the FR-079 corridor map)
// with the angular pattern of the real scan.dat, standing in for the paper's dataset.
//
// Recipe: sensor at x = -4 + 0.45 i (i = 0..65), y = 0, z = 1.0, no rotation; one ray in the
// direction of each scan.dat point (normalised); OcTree::castRay(origin, dir, end,
// ignoreUnknownCells = true, maxRange = 30) in geb079.bt; every hit's end kept, in the sensor
// frame. The scans are stored as an OctoMap ScanGraph with the sensor poses.
#ifndef OCTOBATCH_BENCH_CORRIDOR_HPP
#define OCTOBATCH_BENCH_CORRIDOR_HPP

#include <octomap/OcTree.h>
#include <octomap/Pointcloud.h>
#include <octomap/ScanGraph.h>

#include "../../examples/text_scan.hpp"

#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

namespace corridor {

/// Number of scans and the sensor path.
constexpr int kScans = 66;
inline octomap::point3d sensorOrigin(int i) { return octomap::point3d(-4.0f + 0.45f * i, 0.0f, 1.0f); }

/// Builds the corridor ScanGraph from geb079.bt and scan.dat(.bz2).
inline void generate(const std::string& map_path, const std::string& scan_path, octomap::ScanGraph& graph) {
  octomap::OcTree map(0.1);
  if (!map.readBinary(map_path)) throw std::runtime_error("cannot read " + map_path);
  const octomap::Pointcloud pattern = text_scan::read(scan_path);
  for (int i = 0; i < kScans; ++i) {
    const octomap::point3d origin = sensorOrigin(i);
    auto* scan = new octomap::Pointcloud();
    for (size_t j = 0; j < pattern.size(); ++j) {
      const octomap::point3d dir = pattern[j].normalized();
      octomap::point3d end;
      if (map.castRay(origin, dir, end, true, 30.0)) scan->push_back(end - origin);
    }
    graph.addNode(scan, octomap::pose6d(origin, octomath::Quaternion()));
  }
}

/// Loads `graph_path`, generating and writing it first when it does not exist.
inline std::unique_ptr<octomap::ScanGraph> load(const std::string& graph_path, const std::string& map_path,
                                                const std::string& scan_path) {
  auto graph = std::make_unique<octomap::ScanGraph>();
  if (FILE* f = std::fopen(graph_path.c_str(), "rb")) {
    std::fclose(f);
    if (graph->readBinary(graph_path)) return graph;
    graph = std::make_unique<octomap::ScanGraph>();
  }
  generate(map_path, scan_path, *graph);
  if (!graph->writeBinary(graph_path)) throw std::runtime_error("cannot write " + graph_path);
  return graph;
}

}  // namespace corridor

#endif

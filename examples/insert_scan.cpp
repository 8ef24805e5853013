// The main job: insert Debian's real 3D laser scan (scan.dat, 88,206 points) into an
// octomap::OcTree twice, once with OcTree::insertPointCloud and once with octobatch's drop-in
// insertPointCloud, check that the two trees are identical, write the map as a .bt file, and
// print both times and their ratio.
//
// Usage: insert_scan [scan.dat[.bz2]] [resolution] [output.bt] [threads]
#include <octobatch/octomap.hpp>

#include <octomap/OcTree.h>

#include "text_scan.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

namespace {

/// Seconds taken by `body`.
template <class Body>
double seconds(Body body) {
  const auto start = std::chrono::steady_clock::now();
  body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// True when both trees have the same structure and bit-identical log-odds in every leaf.
bool identical(const octomap::OcTree& a, const octomap::OcTree& b) {
  if (a.size() != b.size() || a.getNumLeafNodes() != b.getNumLeafNodes() || !(a == b)) return false;
  auto ib = b.begin_leafs();
  for (auto ia = a.begin_leafs(); ia != a.end_leafs(); ++ia, ++ib) {
    const float la = ia->getLogOdds(), lb = ib->getLogOdds();
    if (ia.getKey() != ib.getKey() || ia.getDepth() != ib.getDepth() ||
        std::memcmp(&la, &lb, sizeof la) != 0)
      return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string path = argc > 1 ? argv[1] : OCTOMAP_DATA_DIR "/scan.dat.bz2";
  const double resolution = argc > 2 ? std::atof(argv[2]) : 0.1;
  const std::string output = argc > 3 ? argv[3] : "scan.bt";
  const unsigned threads = argc > 4 ? static_cast<unsigned>(std::atoi(argv[4])) : 0;
  try {
    const octomap::Pointcloud cloud = text_scan::read(path);
    const octomap::point3d origin(0, 0, 0);
    std::cout << "scan: " << path << ", " << cloud.size() << " points, resolution " << resolution
              << " m\n";

    octomap::OcTree reference(resolution);
    const double t_octomap = seconds([&] { reference.insertPointCloud(cloud, origin); });

    octomap::OcTree tree(resolution);
    octobatch::Updater updater(resolution, octobatch::Options().threads(threads));
    const double t_octobatch = seconds([&] { updater.insertPointCloud(tree, cloud, origin); });

    octomap::KeySet free_cells, occupied_cells;
    const double t_compute = seconds(
        [&] { reference.computeUpdate(cloud, origin, free_cells, occupied_cells, -1); });
    const double t_batch = seconds([&] { updater.computeUpdate(cloud, origin); });

    const bool same = identical(reference, tree);
    const octobatch::BatchStats stats = updater.lastBatch().stats();
    std::cout << "batch: " << stats.free_keys << " free + " << stats.occupied_keys
              << " occupied keys from " << stats.rays << " rays (" << stats.traversed_cells
              << " cells traversed)\n";
    std::printf("OctoMap   insertPointCloud %8.1f ms   computeUpdate %8.1f ms\n", 1e3 * t_octomap,
                1e3 * t_compute);
    std::printf("octobatch insertPointCloud %8.1f ms   computeUpdate %8.1f ms\n", 1e3 * t_octobatch,
                1e3 * t_batch);
    std::printf("speed-up  insertPointCloud %8.2fx     computeUpdate %8.2fx\n",
                t_octomap / t_octobatch, t_compute / t_batch);
    std::cout << "trees identical: " << (same ? "yes" : "NO") << " (" << tree.size() << " nodes)\n";
    if (!same) return 1;
    if (!tree.writeBinary(output)) throw std::runtime_error("cannot write " + output);
    std::cout << "wrote " << output << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "insert_scan: " << e.what() << "\n";
    return 2;
  }
}

// The consumer's C++ program: octobatch::Updater::insertPointCloud gives the same tree as
// octomap::OcTree::insertPointCloud on a small scan. Exit code 0 on success.
#include <octobatch/octomap.hpp>

#include <octomap/OcTree.h>

#include <cmath>
#include <cstdio>
#include <cstring>

int main() {
  octomap::Pointcloud cloud;
  for (int i = 0; i < 60; ++i) {
    const float a = 0.1f * static_cast<float>(i);
    cloud.push_back(2.0f * std::cos(a), 2.0f * std::sin(a), 0.3f * std::sin(3.0f * a));
  }
  const octomap::point3d origin(0.01f, 0.02f, 0.03f);

  octomap::OcTree expected(0.1), tree(0.1);
  expected.insertPointCloud(cloud, origin);
  try {
    octobatch::Updater updater(0.1, octobatch::Options().threads(2));
    updater.insertPointCloud(tree, cloud, origin);
    const octobatch::BatchStats stats = updater.lastBatch().stats();
    std::printf("octobatch %s: %llu rays, %llu free and %llu occupied keys\n", octobatch::version(),
                static_cast<unsigned long long>(stats.rays),
                static_cast<unsigned long long>(stats.free_keys),
                static_cast<unsigned long long>(stats.occupied_keys));
  } catch (const octobatch::Error& e) {
    std::fprintf(stderr, "octobatch failed: %s\n", e.what());
    return 1;
  }
  if (std::strcmp(octobatch::version(), OCTOBATCH_VERSION_STRING) != 0) {
    std::fprintf(stderr, "library %s, header %s\n", octobatch::version(), OCTOBATCH_VERSION_STRING);
    return 1;
  }

  std::size_t leaves = 0;
  for (auto it = expected.begin_leafs(); it != expected.end_leafs(); ++it, ++leaves) {
    const octomap::OcTreeNode* n = tree.search(it.getKey(), static_cast<unsigned>(it.getDepth()));
    if (n == nullptr || n->getLogOdds() != it->getLogOdds()) {
      std::fprintf(stderr, "the trees differ at a leaf\n");
      return 1;
    }
  }
  if (leaves == 0 || tree.size() != expected.size()) {
    std::fprintf(stderr, "the trees differ: %zu vs %zu nodes\n", tree.size(), expected.size());
    return 1;
  }
  std::printf("consumer_cxx: OK, the same tree as OcTree::insertPointCloud (%zu leaves)\n", leaves);
  return 0;
}

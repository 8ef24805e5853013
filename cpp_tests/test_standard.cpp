// The C++ headers in one C++ standard (the build compiles this file once per standard, C++11 to
// C++20, with -Wall -Wextra -Wpedantic -Werror): a small scan through the Updater's drop-in and
// the Map gives OcTree::insertPointCloud's tree. (test_cxx98.cpp checks C++98's #error.)
#include <octobatch/octomap.hpp>

#include <octomap/OcTree.h>

#include <cstdio>
#include <sstream>
#include <string>

namespace {

std::string btBytes(const octomap::OcTree& tree) {
  std::ostringstream out;
  tree.writeBinaryConst(out);
  return out.str();
}

}  // namespace

int main() {
  octomap::Pointcloud cloud;
  for (int i = 0; i < 400; ++i) {
    const float a = 0.0157f * static_cast<float>(i);
    cloud.push_back(3.0f + 0.5f * a, 2.0f - 0.25f * a, 0.1f * static_cast<float>(i % 7));
  }
  const octomap::point3d origin(0.05f, -0.02f, 0.3f);
  const double resolution = 0.1;

  octomap::OcTree reference(resolution);
  reference.insertPointCloud(cloud, origin);

  octomap::OcTree tree(resolution);
  octobatch::Updater updater(resolution, octobatch::Options().threads(2));
  updater.insertPointCloud(tree, cloud, origin);

  octobatch::Map map(resolution, octobatch::Options().threads(2));
  map.insertPointCloud(cloud, origin);
  std::stringstream map_bytes;
  map.writeBinaryConst(map_bytes);

  const bool same_tree = btBytes(tree) == btBytes(reference);
  const bool same_map = map_bytes.str() == btBytes(reference);
  std::printf("C++ %ld: drop-in %s, Map %s\n", static_cast<long>(__cplusplus), same_tree ? "equal" : "DIFFERENT",
              same_map ? "equal" : "DIFFERENT");
  return same_tree && same_map ? 0 : 1;
}

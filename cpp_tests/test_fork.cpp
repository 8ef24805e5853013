// Handles used across fork(): an Updater and a Map of 0 (all cores), 1 and 2 threads, used in the
// parent first (so that their threads run), then in a fork()ed child, which has none of those
// threads. The child's batch and map must equal the parent's, the child must not hang (it is
// killed by an alarm after 60 s) and must free the handles cleanly; the parent's handles go on
// working after the fork.
#include "child.hpp"
#include "common.hpp"

#include <vector>

namespace {

/// The keys of a batch, free then occupied, as one list.
std::vector<octomap::OcTreeKey> keysOf(const octobatch::Batch& b) {
  std::vector<octomap::OcTreeKey> out(b.free().begin(), b.free().end());
  out.insert(out.end(), b.occupied().begin(), b.occupied().end());
  return out;
}

/// The .ot bytes of a map.
std::string bytesOf(const octobatch::Map& map) { return map.writeToBuffer().str(); }

}  // namespace

int main() {
  if (!test::haveData({"scan.dat.bz2"})) return test::result();
  octomap::Pointcloud cloud;
  if (!test::loadScanDat(cloud)) return 1;
  const octomap::point3d origin(0, 0, 0);
  const double res = 0.2;
  long children = 0;
  for (unsigned threads : {0u, 1u, 2u}) {
    for (octobatch::Method method : {octobatch::Method::Auto, octobatch::Method::KdBalanced,
                                     octobatch::Method::Shared}) {
      const std::string what = test::str("threads ", threads, " method ", int(method));
      const octobatch::Options options = octobatch::Options().threads(threads).method(method);
      // Used before the fork, so that the threads exist and have run.
      auto updater = std::make_unique<octobatch::Updater>(res, options);
      const std::vector<octomap::OcTreeKey> expected = keysOf(updater->computeUpdate(cloud, origin));
      auto map = std::make_unique<octobatch::Map>(res, options);
      map->insertPointCloud(cloud, origin);
      const std::string map_before = bytesOf(*map);
      octobatch::Map reference(res, octobatch::Options().threads(1));
      reference.insertPointCloud(cloud, origin);
      reference.insertPointCloud(cloud, origin);
      const std::string map_expected = bytesOf(reference);

      ++children;
      test::inChild(what, [&] {
        const std::vector<octomap::OcTreeKey> got = keysOf(updater->computeUpdate(cloud, origin));
        map->insertPointCloud(cloud, origin);  // its second scan, as the reference's
        const bool same = got == expected && bytesOf(*map) == map_expected;
        if (!same) std::fprintf(stderr, "%s: the child's batch or map differs\n", what.c_str());
        // Freeing in the child, and new handles there, are clean too.
        updater.reset();
        map.reset();
        octobatch::Updater fresh(res, options);
        return same && keysOf(fresh.computeUpdate(cloud, origin)) == expected;
      });
      // The parent's handles still work after the fork.
      CHECK_MSG(keysOf(updater->computeUpdate(cloud, origin)) == expected, what, ": the parent's batch changed");
      CHECK_MSG(bytesOf(*map) == map_before, what, ": the parent's map changed");
      map->insertPointCloud(cloud, origin);
      CHECK_MSG(bytesOf(*map) == map_expected, what, ": the parent's map after the fork differs");
    }
  }
  std::printf("fork: %ld children, %ld failures\n", children, test::failureCount());
  return test::result();
}

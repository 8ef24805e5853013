// octobatch::Map's ray-by-ray inserts against octomap::OcTree: insertRay (random rays, rays cut
// at maxrange, rays in one cell, ends outside the key range or not finite, with its return
// value) and OctoMap 1.9's insertPointCloudRays (all of scan.dat, more updates than one sorted
// chunk holds; parts of it with duplicated points, into an empty map and into geb079.bt, whose
// pruned nodes must expand), lazy and not, with change detection on: the same tree, log-odds bit
// for bit, and the same changed keys.
#include "map_common.hpp"

#include <octomap/OcTree.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

namespace {

using maptest::point3d;

/// A seeded generator of coordinates in [-r, r).
struct Random {
  std::uint64_t state;
  float operator()(float r) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (float((state >> 40) & 0xFFFFFF) / float(1 << 24) * 2.0f - 1.0f) * r;
  }
  point3d point(float r) {
    const float x = (*this)(r), y = (*this)(r);
    return point3d(x, y, (*this)(r));
  }
};

long g_rays = 0;

/// The same ray into both, with the same result.
void ray(const std::string& what, octomap::OcTree& tree, octobatch::Map& map, const point3d& origin,
         const point3d& end, double maxrange, bool lazy) {
  const bool expected = tree.insertRay(origin, end, maxrange, lazy);
  const bool actual = map.insertRay(origin, end, maxrange, lazy);
  ++g_rays;
  CHECK_MSG(expected == actual, what, ": insertRay ", origin, " -> ", end, " (maxrange ", maxrange, ") returned ",
            actual, ", OctoMap ", expected);
}

/// Compares the trees (after updateInnerOccupancy for lazy updates) and the changed keys.
void compare(const std::string& what, octomap::OcTree& tree, octobatch::Map& map, bool lazy) {
  CHECK_MSG(tree.numChangesDetected() == map.numChangesDetected(), what, ": ", map.numChangesDetected(),
            " changed keys, OctoMap ", tree.numChangesDetected());
  if (lazy) {
    tree.updateInnerOccupancy();
    map.updateInnerOccupancy();
  }
  maptest::compareMap(what, tree, map);
}

void randomRays(bool lazy) {
  const std::string what = test::str("insertRay, random rays", lazy ? " (lazy)" : "");
  octomap::OcTree tree(0.1);
  octobatch::Map map(0.1);
  tree.enableChangeDetection(true);
  map.enableChangeDetection(true);
  Random rnd{42};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int n = test::light() ? 300 : 3000;
  for (int i = 0; i < n; ++i) {
    const point3d origin = rnd.point(5.0f);
    const double maxrange = i % 3 == 0 ? -1.0 : i % 3 == 1 ? 4.0 : 0.0;
    ray(what, tree, map, origin, origin + rnd.point(20.0f), maxrange, lazy);
    if (i % 50 == 0) {
      maptest::QuietStderr quiet;  // OctoMap warns about the rays that leave the key range
      ray(what, tree, map, origin, origin, maxrange, lazy);                                  // no free cell
      ray(what, tree, map, origin, origin + point3d(0.01f, 0.0f, 0.0f), 4.0, lazy);           // one cell
      ray(what, tree, map, origin, point3d(5000.0f, 0.0f, 0.0f), -1.0, lazy);                 // end outside
      ray(what, tree, map, origin, point3d(5000.0f, 0.0f, 0.0f), 10.0, lazy);                 // cut inside
      ray(what, tree, map, point3d(-4000.0f, 0.0f, 0.0f), origin, -1.0, lazy);                // origin outside
      ray(what, tree, map, origin, point3d(nan, 0.0f, 1.0f), -1.0, lazy);                    // not finite
    }
  }
  compare(what, tree, map, lazy);
}

void cloudRays(const std::string& name, const octomap::OcTree* start, const octomap::Pointcloud& cloud,
               const point3d& origin, bool lazy) {
  const std::string what = test::str("insertPointCloudRays, ", name, lazy ? " (lazy)" : "");
  std::unique_ptr<octomap::OcTree> tree(start ? new octomap::OcTree(*start) : new octomap::OcTree(0.1));
  octobatch::Map map = start ? octobatch::Map::fromOcTree(*start) : octobatch::Map(0.1);
  tree->setProbHit(0.8);
  map.setProbHit(0.8);
  tree->enableChangeDetection(true);
  map.enableChangeDetection(true);
  {
    maptest::QuietStderr quiet;  // OctoMap warns about rays that leave the key range
    tree->insertPointCloudRays(cloud, origin, -1.0, lazy);
  }
  map.insertPointCloudRays(cloud, origin, 2.0, lazy);  // maxrange ignored, as by OctoMap 1.9
  compare(what, *tree, map, lazy);
}

}  // namespace

int main() {
  test::Stopwatch w;
  randomRays(false);
  randomRays(true);
  if (test::haveData({"geb079.bt", "scan.dat.bz2"})) {
    octomap::OcTree geb(0.1);
    octomap::Pointcloud scan;
    if (!geb.readBinary(test::dataPath("geb079.bt")) || !test::loadScanDat(scan)) {
      test::fail("loading the example data failed");
      return test::result();
    }
    octomap::Pointcloud cloud = test::subsample(scan, test::light() ? 64 : 16);
    for (size_t i = 0; i < 200 && i < cloud.size(); ++i) cloud.push_back(cloud[i]);  // every point counts
    // All of scan.dat: 7 million updates, sorted and applied in several chunks.
    cloudRays("all of scan.dat", nullptr, test::light() ? test::subsample(scan, 2) : scan, point3d(0, 0, 0), false);
    for (bool lazy : {false, true}) {
      cloudRays("scan.dat", nullptr, cloud, point3d(0, 0, 0), lazy);
      cloudRays("scan.dat into geb079.bt", &geb, test::subsample(cloud, 4), point3d(0.5f, 0.2f, 0.8f), lazy);
    }
  }
  std::printf("test_map_rays: %ld rays, %ld failures, %.1f s\n", g_rays, test::failureCount(), w.seconds());
  return test::result();
}

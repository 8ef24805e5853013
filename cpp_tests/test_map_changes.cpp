// Change detection of octobatch::Map against octomap::OcTree: after the same scans and updates,
// numChangesDetected() and the changed keys with their new-node flags are the same (OctoMap
// records a leaf when it is created, or when its occupancy flips, and forgets it when it flips
// back). Scans into an empty map and into geb079.bt, lazy and not, single updateNode calls that
// flip cells, resetChangeDetection and switching detection off and on, on every variant.
#include "map_common.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace {

using maptest::point3d;

typedef std::vector<std::pair<std::uint64_t, bool>> Changes;

Changes octomapChanges(const octomap::OcTree& t) {
  Changes c;
  for (auto it = t.changedKeysBegin(); it != t.changedKeysEnd(); ++it) c.push_back({test::morton(it->first), it->second});
  std::sort(c.begin(), c.end());
  return c;
}

Changes mapChanges(const octobatch::Map& m) {
  Changes c;
  for (const octobatch::ChangedKey& k : m.changedKeys())
    c.push_back({test::morton(octobatch::toOcTreeKey(k.key)), k.is_new});
  return c;
}

long g_compared = 0, g_keys = 0;

void compare(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  const Changes e = octomapChanges(t), a = mapChanges(m);
  ++g_compared;
  g_keys += long(e.size());
  CHECK_MSG(t.numChangesDetected() == m.numChangesDetected(), what, ": numChangesDetected ", m.numChangesDetected(),
            ", OctoMap ", t.numChangesDetected());
  if (e == a) return;
  size_t i = 0;
  while (i < e.size() && i < a.size() && e[i] == a[i]) ++i;
  test::fail(test::str(what, ": changed keys differ at ", i, " (", a.size(), " keys, OctoMap ", e.size(), ")"));
}

void run(const test::Variant& v, const octomap::OcTree* start, const octomap::Pointcloud& pattern,
         const octomap::OcTree& geb) {
  const std::string what = test::str(start ? "geb079.bt" : "empty", " [", v.name, "]");
  std::unique_ptr<octomap::OcTree> owned(start ? new octomap::OcTree(*start) : new octomap::OcTree(0.1));
  octomap::OcTree& tree = *owned;
  octobatch::Map map = start ? octobatch::Map::fromOcTree(*start, v.options) : octobatch::Map(0.1, v.options);
  tree.enableChangeDetection(true);
  map.enableChangeDetection(true);
  CHECK(map.isChangeDetectionEnabled());
  test::Rng rng(77);
  int step = 0;
  for (int i : {0, 12, 24, 36, 48, 60}) {
    const octomap::Pointcloud cloud = maptest::corridorScan(geb, pattern, i);
    const bool lazy = i == 24;
    {
      maptest::QuietStderr quiet;
      tree.insertPointCloud(cloud, maptest::corridorOrigin(i), -1, lazy);
    }
    map.insertPointCloud(cloud, maptest::corridorOrigin(i), -1, lazy);
    compare(test::str(what, " after scan ", ++step), tree, map);
    // Single updates that flip cells both ways (and back).
    for (int j = 0; j < 300; ++j) {
      const point3d p(float(rng.uniform(-5, 20)), float(rng.uniform(-3, 3)), float(rng.uniform(0, 2.5)));
      const bool occ = rng.chance(0.5);
      const float l = occ ? 2.5f : -2.5f;
      tree.updateNode(p, l);
      map.updateNode(p, l);
    }
    compare(test::str(what, " after updates ", step), tree, map);
    if (i == 36) {
      tree.resetChangeDetection();
      map.resetChangeDetection();
      compare(what + " after reset", tree, map);
    }
    if (i == 48) {
      tree.enableChangeDetection(false);
      map.enableChangeDetection(false);
    }
    if (i == 60) {
      tree.enableChangeDetection(true);
      map.enableChangeDetection(true);
    }
  }
  tree.updateInnerOccupancy();
  map.updateInnerOccupancy();
  maptest::compareMap(what + " at the end", tree, map);
}

}  // namespace

int main() {
  if (!test::haveData({"geb079.bt", "scan.dat.bz2"})) return test::result();
  test::Stopwatch w;
  octomap::OcTree geb(0.1);
  octomap::Pointcloud scan;
  if (!geb.readBinary(test::dataPath("geb079.bt")) || !test::loadScanDat(scan)) {
    test::fail("loading the example data failed");
    return test::result();
  }
  const octomap::Pointcloud pattern = test::subsample(scan, 16);
  for (const test::Variant& v : maptest::variants()) {
    run(v, nullptr, pattern, geb);
    run(v, &geb, pattern, geb);
  }
  std::printf("test_map_changes: %ld comparisons of %ld changed keys in all, %ld failures, %.1f s\n", g_compared,
              g_keys, test::failureCount(), w.seconds());
  return test::result();
}

// octobatch::Map against octomap::OcTree, bit for bit: after the same operations, both have the
// same size(), getNumLeafNodes(), leaves (key, depth, log-odds, size, centre), .ot bytes (every
// node's value and the structure), .bt bytes, metric extent and volume; after writeBinary (which
// converts to maximum likelihood and prunes) the written bytes are equal too.
//
// Scenes: OctoMap's InsertScan unit scenario (a 360 x 360 ray sphere at 0.05 m), scan.dat and
// spherical_scan.graph (consecutive scans into one map), the corridor (synthetic scans cast in
// geb079.bt) at 0.05, 0.1, 0.2 and 0.6 m, scans into geb079.bt itself (pruned regions expand);
// with lazy_eval then updateInnerOccupancy, discretize, maxrange, frame poses, the ScanNode
// overload, single updateNode calls with custom log-odds, custom probabilities and clamping, the
// bounding-box limit, and prune / expand / toMaxLikelihood / clear. Each on 1 thread, all cores
// and 3 threads.
#include "map_common.hpp"

#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace {

using maptest::point3d;
using maptest::pose6d;

/// An OcTree and one Map per variant, driven with the same operations.
class Twin {
 public:
  Twin(const std::string& name, double res, const octomap::OcTree* start = nullptr) : name_(name) {
    tree_.reset(start ? new octomap::OcTree(*start) : new octomap::OcTree(res));
    for (const test::Variant& v : maptest::variants()) {
      std::unique_ptr<octobatch::Map> m;
      test::noThrow(name + " [" + v.name + "] new", [&] {
        m.reset(start ? new octobatch::Map(octobatch::Map::fromOcTree(*start, v.options))
                      : new octobatch::Map(res, v.options));
      });
      if (m) maps_.push_back({v.name, std::move(m)});
    }
  }

  /// Applies `t` to the tree and `m` to every map.
  void both(const std::function<void(octomap::OcTree&)>& t, const std::function<void(octobatch::Map&)>& m) {
    {
      maptest::QuietStderr quiet;
      t(*tree_);
    }
    for (auto& e : maps_) test::noThrow(name_ + " [" + e.first + "]", [&] { m(*e.second); });
  }

  /// Compares every map with the tree; `step` names the moment.
  void compare(const std::string& step) {
    ++comparisons_;
    const maptest::Expected expected(*tree_);
    for (auto& e : maps_) maptest::compareMap(name_ + " [" + e.first + "] " + step, expected, *e.second);
  }

  /// writeBinary on copies of both (it changes the tree): the written bytes must be equal.
  void compareWriteBinary() {
    octomap::OcTree copy(*tree_);
    std::ostringstream s(std::ios_base::out | std::ios_base::binary);
    {
      maptest::QuietStderr quiet;
      copy.writeBinary(s);
    }
    const maptest::Expected expected(copy);
    for (auto& e : maps_) {
      octobatch::Map m = octobatch::Map::readBuffer(e.second->writeToBuffer().data(),
                                                     e.second->writeToBuffer().size());
      m.setOccupancy(e.second->occupancy());
      const std::string mine = m.writeBinaryToBuffer().str();
      CHECK_MSG(mine == s.str(), name_, " [", e.first, "] writeBinary bytes differ at ",
                maptest::firstDifference(mine, s.str()));
      maptest::compareMap(name_ + " [" + e.first + "] after writeBinary", expected, m);
    }
  }

  octomap::OcTree& tree() { return *tree_; }
  long comparisons() const { return comparisons_; }

 private:
  std::string name_;
  std::unique_ptr<octomap::OcTree> tree_;
  std::vector<std::pair<std::string, std::unique_ptr<octobatch::Map>>> maps_;
  long comparisons_ = 0;
};

long g_comparisons = 0;

/// Inserts `clouds` (world frame, from `origins`) one by one, comparing after each when `each`.
void insertAll(Twin& t, const std::vector<octomap::Pointcloud>& clouds, const std::vector<point3d>& origins,
               double maxrange, bool lazy, bool discretize, bool each) {
  for (size_t i = 0; i < clouds.size(); ++i) {
    t.both([&](octomap::OcTree& tr) { tr.insertPointCloud(clouds[i], origins[i], maxrange, lazy, discretize); },
           [&](octobatch::Map& m) { m.insertPointCloud(clouds[i], origins[i], maxrange, lazy, discretize); });
    if (each || i + 1 == clouds.size()) t.compare(test::str("after scan ", i + 1));
  }
  if (lazy) {
    t.both([](octomap::OcTree& tr) { tr.updateInnerOccupancy(); }, [](octobatch::Map& m) { m.updateInnerOccupancy(); });
    t.compare("after updateInnerOccupancy");
  }
}

/// prune, expand, toMaxLikelihood and writeBinary on a finished scene.
void structural(Twin& t, bool expand) {
  t.compareWriteBinary();
  t.both([](octomap::OcTree& tr) { tr.prune(); }, [](octobatch::Map& m) { m.prune(); });
  t.compare("after prune");
  if (expand) {
    t.both([](octomap::OcTree& tr) { tr.expand(); }, [](octobatch::Map& m) { m.expand(); });
    t.compare("after expand");
    t.both([](octomap::OcTree& tr) { tr.prune(); }, [](octobatch::Map& m) { m.prune(); });
    t.compare("after expand, prune");
  }
  t.both([](octomap::OcTree& tr) { tr.toMaxLikelihood(); }, [](octobatch::Map& m) { m.toMaxLikelihood(); });
  t.compare("after toMaxLikelihood");
  t.both([](octomap::OcTree& tr) { tr.prune(); }, [](octobatch::Map& m) { m.prune(); });
  t.compare("after toMaxLikelihood, prune");
}

void finish(Twin& t) { g_comparisons += t.comparisons(); }

void sphere() {
  const point3d origin(0.01f, 0.01f, 0.02f);
  const octomap::Pointcloud cloud = maptest::sphereCloud(origin);
  Twin t("InsertScan sphere 0.05", 0.05);
  insertAll(t, {cloud}, {origin}, -1, false, false, true);
  // A second pass over the same sphere: the free cells clamp and prune.
  insertAll(t, {cloud, cloud}, {origin, origin}, -1, false, false, true);
  structural(t, true);
  finish(t);
}

void scanDat(const octomap::Pointcloud& full) {
  for (double res : {0.05, 0.1, 0.2, 0.6}) {
    // (A quarter of the points in the light mode of sanitizer builds.)
    const size_t step = (res < 0.1 ? 16 : res < 0.2 ? 8 : res < 0.6 ? 2 : 1) * (test::light() ? 4 : 1);
    const octomap::Pointcloud cloud = test::subsample(full, step);
    Twin t(test::str("scan.dat ", res), res);
    // The same scan from a few origins, with a frame pose for the last.
    std::vector<octomap::Pointcloud> clouds = {cloud, test::shifted(cloud, point3d(0.3f, -0.2f, 0.1f))};
    // At 0.05 m the full-range scan makes millions of nodes: cut its rays at 12 m.
    const double maxrange = res < 0.1 ? 12.0 : -1.0;
    insertAll(t, clouds, {point3d(0, 0, 0), point3d(0.3f, -0.2f, 0.1f)}, maxrange, false, false, res >= 0.1);
    const pose6d pose(0.5f, 0.25f, -0.1f, 0.02, -0.03, 0.7);
    t.both([&](octomap::OcTree& tr) { tr.insertPointCloud(cloud, point3d(0, 0, 0), pose, 8.0); },
           [&](octobatch::Map& m) { m.insertPointCloud(cloud, point3d(0, 0, 0), pose, 8.0); });
    t.compare("after framed scan with maxrange 8");

    structural(t, res >= 0.6);
    finish(t);
  }
}

void graph(const octomap::ScanGraph& g) {
  for (bool lazy : {false, true}) {
    Twin t(test::str("spherical_scan.graph 0.1", lazy ? " lazy" : ""), 0.1);
    size_t i = 0;
    for (auto it = g.begin(); it != g.end(); ++it, ++i) {
      const octomap::ScanNode& n = **it;
      t.both([&](octomap::OcTree& tr) { tr.insertPointCloud(*n.scan, point3d(0, 0, 0), n.pose, -1, lazy, i % 2 == 1); },
             [&](octobatch::Map& m) { m.insertPointCloud(*n.scan, point3d(0, 0, 0), n.pose, -1, lazy, i % 2 == 1); });
      if (!lazy) t.compare(test::str("after node ", i + 1, " (frame overload)"));
      // The ScanNode overload: the sensor origin in the frame, as OctoMap computes it.
      t.both([&](octomap::OcTree& tr) { tr.insertPointCloud(n, 6.0, lazy, i % 2 == 0); },
             [&](octobatch::Map& m) { m.insertPointCloud(n, 6.0, lazy, i % 2 == 0); });
      if (!lazy || i + 1 == g.size()) t.compare(test::str("after node ", i + 1));
    }
    if (lazy) {
      t.both([](octomap::OcTree& tr) { tr.updateInnerOccupancy(); }, [](octobatch::Map& m) { m.updateInnerOccupancy(); });
      t.compare("after updateInnerOccupancy");
    }
    structural(t, false);
    finish(t);
  }
}

void corridor(const octomap::OcTree& geb079, const octomap::Pointcloud& pattern) {
  const int ids[] = {0, 22, 44, 65};
  std::vector<octomap::Pointcloud> clouds;
  std::vector<point3d> origins;
  for (int i : ids) {
    clouds.push_back(maptest::corridorScan(geb079, pattern, i));
    origins.push_back(maptest::corridorOrigin(i));
  }
  for (double res : {0.05, 0.1, 0.2, 0.6}) {
    Twin t(test::str("corridor ", res), res);
    insertAll(t, clouds, origins, -1, res == 0.2, false, true);
    structural(t, res >= 0.2);
    finish(t);
  }
  // Into geb079.bt itself: pruned leaves expand, with maxrange and the bounding-box limit.
  Twin t("corridor into geb079.bt", 0, &geb079);
  t.compare("as read");
  insertAll(t, clouds, origins, 12.0, false, false, true);
  t.both(
      [](octomap::OcTree& tr) {
        point3d a(-3.0f, -2.0f, 0.0f), b(6.0f, 2.5f, 2.0f);
        tr.setBBXMin(a);
        tr.setBBXMax(b);
        tr.useBBXLimit(true);
      },
      [](octobatch::Map& m) {
        m.setBBXMin(point3d(-3.0f, -2.0f, 0.0f));
        m.setBBXMax(point3d(6.0f, 2.5f, 2.0f));
        m.useBBXLimit(true);
      });
  insertAll(t, clouds, origins, -1, false, true, true);
  structural(t, false);
  finish(t);
}

/// Single updateNode calls with custom log-odds (positive, negative, zero, large), by key and by
/// point, lazy and not, under custom probabilities and clamping thresholds.
void singleUpdates() {
  test::Rng rng(4242);
  for (int round = 0; round < 3; ++round) {
    Twin t(test::str("updateNode round ", round), 0.1);
    if (round > 0) {
      t.both(
          [&](octomap::OcTree& tr) {
            tr.setProbHit(round == 1 ? 0.9 : 0.55);
            tr.setProbMiss(round == 1 ? 0.2 : 0.45);
            tr.setClampingThresMin(round == 1 ? 0.3 : 0.01);
            tr.setClampingThresMax(round == 1 ? 0.8 : 0.999);
            tr.setOccupancyThres(round == 1 ? 0.6 : 0.45);
          },
          [&](octobatch::Map& m) {
            m.setProbHit(round == 1 ? 0.9 : 0.55);
            m.setProbMiss(round == 1 ? 0.2 : 0.45);
            m.setClampingThresMin(round == 1 ? 0.3 : 0.01);
            m.setClampingThresMax(round == 1 ? 0.8 : 0.999);
            m.setOccupancyThres(round == 1 ? 0.6 : 0.45);
          });
    }
    const float values[] = {0.0f, 0.4f, -0.4f, 1e-7f, -3.0f, 5.0f, 0.85f, -0.41f, 100.0f, -1e30f};
    for (int i = 0; i < 6000; ++i) {
      // Keys in a 10^3 cube across the depth-1 split, so that whole blocks clamp and prune.
      const octomap::OcTreeKey k(octomap::key_type(32763 + rng.below(10)), octomap::key_type(32763 + rng.below(10)),
                                 octomap::key_type(32763 + rng.below(10)));
      const float v = values[rng.below(10)];
      const bool lazy = rng.chance(0.1), by_point = rng.chance(0.2), occupied = rng.chance(0.5), flag = rng.chance(0.3);
      if (by_point) {
        const point3d p = t.tree().keyToCoord(k);
        t.both([&](octomap::OcTree& tr) { flag ? tr.updateNode(p, occupied, lazy) : tr.updateNode(p, v, lazy); },
               [&](octobatch::Map& m) { flag ? m.updateNode(p, occupied, lazy) : m.updateNode(p, v, lazy); });
      } else {
        t.both([&](octomap::OcTree& tr) { flag ? tr.updateNode(k, occupied, lazy) : tr.updateNode(k, v, lazy); },
               [&](octobatch::Map& m) { flag ? m.updateNode(k, occupied, lazy) : m.updateNode(k, v, lazy); });
      }
      if (i % 1500 == 1499) t.compare(test::str("after ", i + 1, " updates"));
    }
    // A scan under these parameters, then the structure operations.
    const point3d origin(0.05f, -0.05f, 0.0f);
    insertAll(t, {maptest::sphereCloud(origin)}, {origin}, 1.5, round == 2, false, true);
    structural(t, true);
    t.both([](octomap::OcTree& tr) { tr.clear(); }, [](octobatch::Map& m) { m.clear(); });
    t.compare("after clear");
    finish(t);
  }
}

/// Map::updateKeys against OctoMap's updateNode loop: OctoMap's own KeySets from computeUpdate
/// (distinct keys, hash order: applied as a batch), and lists with repeats and with keys both free
/// and occupied (applied key by key, in order).
void keyLists() {
  const point3d origin(0.02f, 0.03f, -0.01f);
  const octomap::Pointcloud cloud = test::subsample(maptest::sphereCloud(origin), 3);
  Twin t("updateKeys", 0.1);
  octomap::KeySet free_cells, occupied_cells;
  t.tree().computeUpdate(cloud, origin, free_cells, occupied_cells, -1);
  for (int round = 0; round < 3; ++round) {
    const bool lazy = round == 1;
    t.both(
        [&](octomap::OcTree& tr) {
          for (const auto& k : free_cells) tr.updateNode(k, false, lazy);
          for (const auto& k : occupied_cells) tr.updateNode(k, true, lazy);
        },
        [&](octobatch::Map& m) { m.updateKeys(free_cells, occupied_cells, lazy); });
    t.compare(test::str("after KeySets ", round + 1));
  }
  test::Rng rng(9);
  std::vector<octobatch::Key> f, o;
  for (int i = 0; i < 20000; ++i) {
    const octobatch::Key k{{std::uint16_t(32760 + rng.below(16)), std::uint16_t(32760 + rng.below(16)),
                            std::uint16_t(32760 + rng.below(16))}};
    (rng.chance(0.7) ? f : o).push_back(k);
  }
  t.both(
      [&](octomap::OcTree& tr) {
        for (const auto& k : f) tr.updateNode(octobatch::toOcTreeKey(k), false);
        for (const auto& k : o) tr.updateNode(octobatch::toOcTreeKey(k), true);
      },
      [&](octobatch::Map& m) { m.updateKeys(f.data(), f.size(), o.data(), o.size()); });
  t.compare("after lists with repeats");
  finish(t);
}

}  // namespace

int main() {
  test::Stopwatch w;
  test::QuietCerr quiet;
  auto timed = [&](const char* what, const std::function<void()>& f) {
    test::Stopwatch s;
    f();
    std::printf("  %-28s %6.2f s\n", what, s.seconds());
  };
  timed("sphere", sphere);
  timed("single updates", singleUpdates);
  timed("key lists", keyLists);
  if (test::haveData({"scan.dat.bz2", "spherical_scan.graph", "geb079.bt"}, "scan.dat, spherical_scan.graph and the corridor")) {
    octomap::Pointcloud scan;
    octomap::ScanGraph g;
    octomap::OcTree geb079(0.1);
    if (test::loadScanDat(scan) && test::loadGraph(g) && geb079.readBinary(test::dataPath("geb079.bt"))) {
      timed("scan.dat", [&] { scanDat(scan); });
      timed("spherical_scan.graph", [&] { graph(g); });
      timed("corridor", [&] { corridor(geb079, test::subsample(scan, test::light() ? 32 : 8)); });
    } else {
      test::fail("loading the example data failed");
    }
  }
  std::printf("test_map_exact: %ld map/tree comparisons, %ld failures, %.1f s\n", g_comparisons,
              test::failureCount(), w.seconds());
  return test::result();
}

// The drop-in octobatch::Updater::insertPointCloud(tree, ...) against OcTree::insertPointCloud
// with the same arguments, both overloads (sensor origin; sensor origin + frame pose): after
// every scan of a sequence into one tree, the two trees have the same size(), the same
// getNumLeafNodes(), identical leaves (key, depth, log-odds bit for bit, in iteration order) and
// operator== holds. Sequences: spherical_scan.graph under several poses, scan.dat from shifted
// origins and under rotated poses, synthetic corridor scans into a copy of geb079.bt; each with
// lazy_eval off and on (then updateInnerOccupancy on both), discretize, maxrange and the tree's
// bounding box (the drop-in reads the box from the tree; a box set on the updater itself is
// ignored). Also: a tree whose resolution differs throws octobatch::Error
// (OB_INVALID_ARGUMENT) and is left untouched.
#include "common.hpp"

#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <memory>
#include <string>
#include <vector>

namespace {

using octomap::point3d;
using octomap::pose6d;

// The configurations under test: each method once, on 1 to 3 threads (test_compute_update
// covers every method on every one of those thread counts).
const std::vector<test::Variant> kVariants = {
    {"serial", test::opts(octobatch::Method::Serial, 1)},
    {"default", octobatch::Options()},
    {"shared/2", test::opts(octobatch::Method::Shared, 2)},
    {"kd_midpoint/3", test::opts(octobatch::Method::KdMidpoint, 3)},
    {"kd_balanced/3", test::opts(octobatch::Method::KdBalanced, 3)},
    {"auto/2", test::opts(octobatch::Method::Auto, 2)},
};

struct Box {
  point3d min, max;
};

// One scan of a sequence: a cloud with its sensor origin, in the frame `pose` when `framed`.
struct Step {
  const octomap::Pointcloud* cloud;
  point3d origin;
  bool framed;
  pose6d pose;
};

struct Sequence {
  std::string name;
  double res;
  std::vector<Step> steps;
  const octomap::OcTree* start = nullptr;  // a map to start from (copied), or an empty tree
};

struct Config {
  double maxrange;
  bool lazy;
  bool discretize;
  const Box* bbx;
};

std::string configStr(const Config& c) {
  std::string m = test::str("maxrange ", c.maxrange);
  if (c.lazy) m += " lazy";
  if (c.discretize) m += " discretize";
  if (c.bbx) m += " bbx " + test::pointStr(c.bbx->min) + ".." + test::pointStr(c.bbx->max);
  return m;
}

std::unique_ptr<octomap::OcTree> newTree(const Sequence& s, const Config& c) {
  std::unique_ptr<octomap::OcTree> t(s.start ? new octomap::OcTree(*s.start) : new octomap::OcTree(s.res));
  if (c.bbx) {
    point3d min = c.bbx->min, max = c.bbx->max;
    t->setBBXMin(min);
    t->setBBXMax(max);
    t->useBBXLimit(true);
  }
  return t;
}

struct Totals {
  long sequences = 0, scans = 0, tree_comparisons = 0, points = 0;
  size_t max_leaves = 0;
  double octomap_seconds = 0, octobatch_seconds = 0;
};

// Runs one sequence under one configuration: OctoMap's tree and one tree per variant.
void run(const Sequence& s, const Config& c, Totals& t) {
  const std::string what = s.name + " " + configStr(c);
  std::unique_ptr<octomap::OcTree> expected = newTree(s, c);
  std::vector<std::unique_ptr<octomap::OcTree>> actual;
  std::vector<std::unique_ptr<octobatch::Updater>> updaters;
  for (size_t v = 0; v < kVariants.size(); ++v) {
    actual.push_back(newTree(s, c));
    updaters.emplace_back(new octobatch::Updater(s.res, kVariants[v].options));
    if (v % 2 == 1) {  // the drop-in uses the tree's box, never the updater's own
      updaters.back()->setBBXMin(point3d(-0.1f, -0.1f, -0.1f));
      updaters.back()->setBBXMax(point3d(0.1f, 0.1f, 0.1f));
      updaters.back()->useBBXLimit(true);
    }
  }
  ++t.sequences;
  for (size_t i = 0; i < s.steps.size(); ++i) {
    const Step& st = s.steps[i];
    test::Stopwatch w;
    if (st.framed) expected->insertPointCloud(*st.cloud, st.origin, st.pose, c.maxrange, c.lazy, c.discretize);
    else expected->insertPointCloud(*st.cloud, st.origin, c.maxrange, c.lazy, c.discretize);
    t.octomap_seconds += w.seconds();
    ++t.scans;
    t.points += long(st.cloud->size());
    for (size_t v = 0; v < kVariants.size(); ++v) {
      const std::string vwhat = test::str("[", kVariants[v].name, "] ", what, " after scan ", i + 1);
      test::Stopwatch wb;
      test::noThrow(vwhat, [&] {
        if (st.framed)
          updaters[v]->insertPointCloud(*actual[v], *st.cloud, st.origin, st.pose, c.maxrange, c.lazy, c.discretize);
        else
          updaters[v]->insertPointCloud(*actual[v], *st.cloud, st.origin, c.maxrange, c.lazy, c.discretize);
      });
      t.octobatch_seconds += wb.seconds();
      // (In the light mode of sanitizer builds, the trees are compared after the last scan only.)
      if (test::light() && i + 1 < s.steps.size()) continue;
      test::compareTrees(vwhat, *expected, *actual[v]);
      ++t.tree_comparisons;
    }
  }
  if (c.lazy) {
    expected->updateInnerOccupancy();
    for (size_t v = 0; v < kVariants.size(); ++v) {
      actual[v]->updateInnerOccupancy();
      test::compareTrees(test::str("[", kVariants[v].name, "] ", what, " after updateInnerOccupancy"), *expected,
                         *actual[v]);
      ++t.tree_comparisons;
    }
  }
  t.max_leaves = std::max(t.max_leaves, expected->getNumLeafNodes());
  CHECK_MSG(s.start || c.bbx || expected->size() > 0, what, ": OctoMap's tree is empty");
}

// A tree whose resolution differs from the updater's: Error with OB_INVALID_ARGUMENT, tree unchanged.
void resolutionMismatch(const octomap::Pointcloud& cloud) {
  const double pairs[][2] = {{0.1, 0.2}, {0.2, 0.1}, {0.1, 0.1000001}, {0.05, 0.6}};
  for (const auto& p : pairs) {
    for (int framed = 0; framed < 2; ++framed) {
      for (const test::Variant& v : kVariants) {
        const std::string what = test::str("[", v.name, "] tree res ", p[0], ", updater res ", p[1],
                                           framed ? " (frame overload)" : "");
        octomap::OcTree tree(p[0]);
        tree.updateNode(point3d(0.5f, 0.5f, 0.5f), true);
        const size_t size_before = tree.size();
        octobatch::Updater u(p[1], v.options);
        bool thrown = false;
        try {
          if (framed) u.insertPointCloud(tree, cloud, point3d(0, 0, 0), pose6d(1, 2, 3, 0.1, 0.2, 0.3));
          else u.insertPointCloud(tree, cloud, point3d(0, 0, 0));
        } catch (const octobatch::Error& e) {
          thrown = true;
          CHECK_MSG(e.status() == OB_INVALID_ARGUMENT, what, ": status ", ob_status_str(e.status()));
        } catch (const std::exception& e) {
          thrown = true;
          test::fail(what + ": threw something other than octobatch::Error: " + e.what());
        }
        CHECK_MSG(thrown, what, ": no octobatch::Error");
        CHECK_MSG(tree.size() == size_before, what, ": the tree changed");
      }
    }
  }
}

}  // namespace

int main() {
  if (!test::haveData({"scan.dat.bz2", "spherical_scan.graph", "geb079.bt"})) return test::result();
  test::Stopwatch clock;
  test::QuietCerr quiet;

  octomap::Pointcloud scan_dat;
  if (!test::loadScanDat(scan_dat)) return 1;
  octomap::ScanGraph graph;
  if (!test::loadGraph(graph)) return 1;
  octomap::OcTree corridor(test::dataPath("geb079.bt"));
  if (corridor.size() == 0) {
    std::fprintf(stderr, "reading geb079.bt failed\n");
    return 1;
  }

  std::vector<std::pair<Sequence, std::vector<Config>>> plan;
  test::Rng rng(1979);

  // spherical_scan.graph: its nodes, then the first node's scan under four more poses, all
  // through the frame overload, into one tree.
  const Box graph_box{point3d(1.5f, -2, -2), point3d(5.5f, 1.5f, 1)};
  for (double res : {0.05, 0.1}) {
    Sequence s;
    s.name = test::str("graph res ", res);
    s.res = res;
    for (octomap::ScanNode* node : graph) s.steps.push_back({node->scan, point3d(0, 0, 0), true, node->pose});
    const octomap::ScanNode* first = *graph.begin();
    for (int k = 0; k < 4; ++k) {
      pose6d p(float(1 + rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5)), float(-0.5 + rng.uniform(-0.3, 0.3)),
               rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-3.2, 3.2));
      s.steps.push_back({first->scan, k % 2 ? point3d(0.05f, 0, -0.02f) : point3d(0, 0, 0), true, p});
    }
    std::vector<Config> configs = {{-1, false, false, nullptr}, {-1, true, false, nullptr},
                                   {-1, false, true, nullptr},  {2.5, false, false, nullptr},
                                   {-1, false, false, &graph_box}, {2.5, true, true, &graph_box}};
    plan.push_back({s, configs});
  }

  // scan.dat from shifted origins (the cloud shifted with its origin), sensor-origin overload.
  const point3d offsets[] = {point3d(0, 0, 0), point3d(0.35f, -0.2f, 0.1f), point3d(-0.5f, 0.4f, -0.05f)};
  std::vector<octomap::Pointcloud> shifted_clouds;
  for (const point3d& o : offsets) shifted_clouds.push_back(test::shifted(scan_dat, o));
  const Box scan_box{point3d(-2, -3, -0.5f), point3d(6, 4, 2)};
  {
    Sequence s;
    s.res = 0.2;
    s.name = "scan.dat shifted res 0.2";
    for (size_t i = 0; i < shifted_clouds.size(); ++i) s.steps.push_back({&shifted_clouds[i], offsets[i], false, pose6d()});
    std::vector<Config> configs = {{-1, false, false, nullptr}, {-1, true, false, nullptr},
                                   {-1, false, true, nullptr},  {5.0, false, false, nullptr},
                                   {-1, false, false, &scan_box}, {5.0, true, true, &scan_box}};
    plan.push_back({s, configs});
    s.res = 0.1;
    s.name = "scan.dat shifted res 0.1";
    plan.push_back({s, {{-1, false, false, nullptr}, {5.0, true, false, nullptr}}});
  }

  // scan.dat (every 3rd point) under rotated poses, frame overload.
  const octomap::Pointcloud scan_sub = test::subsample(scan_dat, 3);
  {
    Sequence s;
    s.res = 0.1;
    s.name = "scan.dat/3 rotated res 0.1";
    s.steps.push_back({&scan_sub, point3d(0, 0, 0), true, pose6d(0, 0, 0, 0, 0, 0)});
    s.steps.push_back({&scan_sub, point3d(0, 0, 0), true, pose6d(0.4f, 0.3f, 0, 0.05, -0.03, 0.6)});
    s.steps.push_back({&scan_sub, point3d(0.1f, 0, 0.2f), true, pose6d(-0.7f, 1.1f, 0.2f, -0.1, 0.08, -1.9)});
    plan.push_back({s, {{-1, false, false, nullptr}, {-1, true, true, nullptr}, {5.0, false, false, &scan_box}}});
  }

  // Synthetic corridor scans into a copy of the corridor map itself (res 0.08): updates of an
  // existing, pruned, partly clamped tree.
  const octomap::Pointcloud pattern = test::subsample(scan_dat, 8);
  std::vector<octomap::Pointcloud> corridor_scans;
  const point3d corridor_origins[] = {point3d(2, 0, 1), point3d(7, 0, 1), point3d(18, 0, 1)};
  for (int p = 0; p < 3; ++p) corridor_scans.push_back(test::castScan(corridor, corridor_origins[p], pattern, 0.7 * p));
  const Box corridor_box{point3d(0, -3, -0.5f), point3d(12, 3, 2.5f)};
  {
    Sequence s;
    s.res = corridor.getResolution();
    s.name = "corridor map + synthetic scans";
    s.start = &corridor;
    for (int p = 0; p < 3; ++p) s.steps.push_back({&corridor_scans[size_t(p)], corridor_origins[p], false, pose6d()});
    plan.push_back({s, {{-1, false, false, nullptr}, {8.0, true, false, nullptr}, {-1, false, true, &corridor_box}}});
  }

  Totals t;
  for (std::size_t i = 0; i < plan.size(); ++i)
    if (test::sampled(i))
      for (const Config& c : plan[i].second) run(plan[i].first, c, t);

  resolutionMismatch(test::subsample(scan_dat, 50));

  std::printf("insert_pointcloud: %ld sequences, %ld scans (%ld points) inserted by OctoMap and by each of %zu variants, "
              "%ld tree comparisons (largest tree %zu leaves), %ld failures; OctoMap %.1f s, octobatch %.1f s, "
              "total %.1f s\n",
              t.sequences, t.scans, t.points, kVariants.size(), t.tree_comparisons, t.max_leaves,
              test::failureCount(), t.octomap_seconds, t.octobatch_seconds, clock.seconds());
  return test::result();
}

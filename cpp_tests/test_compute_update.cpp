// octobatch's batches against OcTree::computeUpdate / computeDiscreteUpdate: the same free and
// occupied key sets (same size, every key present), octobatch's keys strictly ascending in Morton
// order, free and occupied disjoint. With and without maxrange, discretize and a bounding box, at
// resolutions 0.05, 0.1, 0.2 and 0.6, on
//   - scan.dat (88,206 points of a real laser scan, sensor at the origin),
//   - the node of spherical_scan.graph, in world frame and through the frame overload
//     (Updater::computeUpdate(scan, sensor_origin, &pose, ...) against OctoMap's own
//     Pointcloud::transform followed by computeUpdate), also under extra rotated poses,
//   - synthetic scans cast in the corridor map geb079.bt from three sensor poses in the directions
//     of scan.dat's points,
//   - wide, sparse scans whose keys span most of the key range,
//   - hand-made edge cases at every resolution around five sensor origins (two near the edge of
//     the key range): exact maxrange distances and one ulp either side, voxel borders, box faces
//     and corners, maxrange 0 and half a voxel, points outside the key range, NaN and infinite
//     points (see edgeScenes for what discretize does with points outside the key range).
// Each batch is compared for the default options and for half of the other variants in kVariants
// (methods and thread counts), the other half at the next configuration: every variant meets every
// scene. (tests/methods.rs compares the methods and thread counts with each other on all data.)
//
// OCTOBATCH_TEST_MAX_FAILURES=n prints up to n failure messages (default 25).
#include "common.hpp"

#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace {

using octomap::point3d;
using octomap::pose6d;

// The configurations under test: every method on 1, 2 and 3 threads.
const std::vector<test::Variant> kVariants = test::allVariants();

const double kResolutions[] = {0.05, 0.1, 0.2, 0.6};
const double kMaxranges[] = {-1.0, 5.0, 2.0};

struct Box {
  point3d min, max;
};

// One scan. A frame scene has its points and sensor origin in the frame `pose`.
struct Scene {
  std::string name;
  octomap::Pointcloud cloud;  // world frame, or the local frame when `framed`
  point3d origin;             // sensor origin, in the same frame as `cloud`
  bool framed = false;
  pose6d pose;
  std::vector<Box> boxes;                   // world-frame bounding boxes to try
  std::map<double, size_t> subsample;       // resolution -> step for the costlier configurations
  std::vector<double> resolutions;          // empty: kResolutions
  std::vector<double> maxranges;            // empty: kMaxranges
  bool clean = true;                        // no point is skipped (NaN, infinite, out of range)
  bool discretize = true;                   // also run the discretize configurations
  bool plain = true;                        // run the configurations without discretize
};

struct Config {
  double res;
  double maxrange;
  bool discretize;
  const Box* bbx;  // nullptr: no bounding box
};

std::string configStr(const Scene& s, const Config& c, size_t points) {
  std::string m = test::str(s.name, " res ", c.res, " maxrange ", c.maxrange);
  if (c.discretize) m += " discretize";
  if (c.bbx) m += " bbx " + test::pointStr(c.bbx->min) + ".." + test::pointStr(c.bbx->max);
  m += test::str(" (", points, " points)");
  return m;
}

struct Totals {
  long comparisons = 0, scenes_configs = 0, empty = 0, points = 0, free_keys = 0, occupied_keys = 0;
  double octomap_seconds = 0, octobatch_seconds = 0;
};

class Runner {
 public:
  octobatch::Updater& updater(size_t variant, double res) {
    std::unique_ptr<octobatch::Updater>& u = updaters_[std::make_pair(variant, res)];
    if (!u) u.reset(new octobatch::Updater(res, kVariants[variant].options));
    return *u;
  }

  // Compares one scene under one configuration, in the default variant and every other one of
  // the rest, alternating from configuration to configuration.
  void run(const Scene& s, const Config& c, const octomap::Pointcloud& cloud, Totals& t) {
    const std::string what = configStr(s, c, cloud.size());
    // OctoMap.
    test::Stopwatch w;
    octomap::OcTree tree(c.res);
    if (c.bbx) {
      point3d min = c.bbx->min, max = c.bbx->max;
      tree.setBBXMin(min);
      tree.setBBXMax(max);
      tree.useBBXLimit(true);
    }
    octomap::KeySet free_cells, occupied_cells;
    const octomap::Pointcloud* world = &cloud;
    octomap::Pointcloud moved;
    point3d world_origin = s.origin;
    if (s.framed) {
      moved = test::transformed(cloud, s.pose);
      world = &moved;
      world_origin = s.pose.transform(s.origin);
    }
    if (c.discretize) tree.computeDiscreteUpdate(*world, world_origin, free_cells, occupied_cells, c.maxrange);
    else tree.computeUpdate(*world, world_origin, free_cells, occupied_cells, c.maxrange);
    t.octomap_seconds += w.seconds();
    ++t.scenes_configs;
    t.points += long(cloud.size());
    t.free_keys += long(free_cells.size());
    t.occupied_keys += long(occupied_cells.size());
    if (free_cells.empty() && occupied_cells.empty()) ++t.empty;  // e.g. box + maxrange: all rays dropped

    const test::SortedKeys sorted_free(free_cells), sorted_occupied(occupied_cells);
    // OctoMap's sets are disjoint, so a batch equal to them is too.
    std::vector<std::uint64_t> both;
    std::set_intersection(sorted_free.codes.begin(), sorted_free.codes.end(), sorted_occupied.codes.begin(),
                          sorted_occupied.codes.end(), std::back_inserter(both));
    CHECK_MSG(both.empty(), what, ": OctoMap has ", both.size(), " keys both free and occupied");
    for (size_t v = 0; v < kVariants.size(); ++v) {
      if (v != 0 && (v + size_t(t.scenes_configs)) % 2 != 0) continue;
      const std::string vwhat = "[" + kVariants[v].name + "] " + what;
      octobatch::Updater& u = updater(v, c.res);
      u.useBBXLimit(c.bbx != nullptr);
      if (c.bbx) {
        u.setBBXMin(c.bbx->min);
        u.setBBXMax(c.bbx->max);
      }
      test::Stopwatch wb;
      bool ok = test::noThrow(vwhat, [&] {
        if (s.framed) u.computeUpdate(cloud, s.origin, &s.pose, batch_, c.maxrange, c.discretize);
        else if (c.discretize) batch_ = u.computeDiscreteUpdate(cloud, s.origin, c.maxrange);
        else if (v % 2 == 0) batch_ = u.computeUpdate(cloud, s.origin, c.maxrange);
        else u.computeUpdate(cloud, s.origin, nullptr, batch_, c.maxrange, false);  // reuses the batch
      });
      t.octobatch_seconds += wb.seconds();
      u.useBBXLimit(false);
      ++t.comparisons;
      if (!ok) continue;
      compare(vwhat, cloud.size(), s.clean, sorted_free, sorted_occupied);
    }
  }

  // Checks batch_ against OctoMap's sets.
  void compare(const std::string& what, size_t points, bool clean, const test::SortedKeys& free_cells,
               const test::SortedKeys& occupied_cells) {
    const long differing = test::compareKeySet(what + " free", batch_.free(), free_cells) +
                           test::compareKeySet(what + " occupied", batch_.occupied(), occupied_cells);
    // Equal to OctoMap's sets in Morton order, the keys are strictly ascending and disjoint; else
    // say whether they are.
    if (differing) {
      test::checkMortonAscending(what + " free", batch_.free());
      test::checkMortonAscending(what + " occupied", batch_.occupied());
      test::checkDisjoint(what, batch_.free(), batch_.occupied());
    }
    octobatch::BatchStats st = batch_.stats();
    CHECK_MSG(st.free_keys == batch_.free().size(), what, ": stats.free_keys ", st.free_keys);
    CHECK_MSG(st.occupied_keys == batch_.occupied().size(), what, ": stats.occupied_keys ", st.occupied_keys);
    CHECK_MSG(st.points == points, what, ": stats.points ", st.points);
    if (clean) CHECK_MSG(st.skipped_points == 0, what, ": stats.skipped_points ", st.skipped_points);
    else CHECK_MSG(st.skipped_points <= points, what, ": stats.skipped_points ", st.skipped_points);
  }

 private:
  std::map<std::pair<size_t, double>, std::unique_ptr<octobatch::Updater>> updaters_;
  octobatch::Batch batch_;
};

// Every configuration of one scene: resolutions x maxranges x {plain, discretize, bbx, bbx +
// discretize}. The full cloud runs in the plain no-maxrange configuration; the others use the
// scene's subsampling step for the resolution.
void runScene(Runner& runner, const Scene& s, Totals& t) {
  const std::vector<double> resolutions =
      s.resolutions.empty() ? std::vector<double>(std::begin(kResolutions), std::end(kResolutions)) : s.resolutions;
  const std::vector<double> maxranges =
      s.maxranges.empty() ? std::vector<double>(std::begin(kMaxranges), std::end(kMaxranges)) : s.maxranges;
  for (double res : resolutions) {
    size_t step = s.subsample.count(res) ? s.subsample.at(res) : 1;
    octomap::Pointcloud sub = step > 1 ? test::subsample(s.cloud, step) : octomap::Pointcloud();
    for (size_t m = 0; m < maxranges.size(); ++m) {
      const double maxrange = maxranges[m];
      for (int mode = 0; mode < 4; ++mode) {
        const bool discretize = mode == 1 || mode == 3;
        if (discretize ? !s.discretize : !s.plain) continue;
        const Box* bbx = mode >= 2 && !s.boxes.empty() ? &s.boxes[(m + size_t(mode)) % s.boxes.size()] : nullptr;
        if (mode >= 2 && !bbx) continue;
        const bool full = step == 1 || (maxrange < 0 && mode == 0);
        runner.run(s, Config{res, maxrange, discretize, bbx}, full ? s.cloud : sub, t);
      }
    }
  }
}

// Hand-made scenes at resolution `res` around the sensor origin `o`: points at exact distances
// (the maxranges, voxel sizes) along axes and diagonals and one ulp either side, points on voxel
// borders, on the faces and corners of the boxes, inside the origin's voxel, far but in range,
// finite points outside the key range, and NaN, infinite and huge points.
//
// OctoMap's computeDiscreteUpdate maps points to keys with the unchecked coordToKey, so there a
// finite point outside the key range wraps around (its key is taken modulo 65536) instead of
// being skipped; for NaN, infinite and huge points (beyond int) that conversion is undefined
// behaviour. So the scenes come in three: all points without discretize ("edges"); with
// discretize, the points in the key range ("edges, discretize"); with discretize, finite points
// outside the key range whose conversion is defined and whose wrapped ray is short enough for
// OctoMap's KeyRay ("out-of-range points, discretize (OctoMap wraps their keys)").
std::vector<Scene> edgeScenes(double res, const point3d& o, const std::string& origin_name, test::Rng& rng) {
  const float r = float(res);
  const float e_hi = float(32768.0 * res), e_lo = float(-32768.0 * res);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  // The lowest and highest float coordinates in the key range.
  octomap::OcTree probe(res);
  octomap::key_type key;
  float in_lo = e_lo, in_hi = e_hi;
  while (!probe.coordToKeyChecked(double(in_lo), key)) in_lo = std::nextafter(in_lo, 0.0f);
  while (!probe.coordToKeyChecked(double(in_hi), key)) in_hi = std::nextafter(in_hi, 0.0f);
  auto clampIn = [&](point3d p) {
    for (int d = 0; d < 3; ++d) p(d) = std::min(std::max(p(d), in_lo), in_hi);
    return p;
  };
  auto snap = [&](float v) { return float(std::floor(double(v) / res + 0.5) * res); };
  point3d os(snap(o.x()), snap(o.y()), snap(o.z()));
  std::vector<Box> boxes = {
      {clampIn(os - point3d(10 * r, 10 * r, 10 * r)), clampIn(os + point3d(10 * r, 10 * r, 10 * r))},  // on borders
      {clampIn(o + point3d(-0.37f, -0.41f, -0.13f)), clampIn(o + point3d(0.53f, 0.29f, 0.61f))},       // off borders
      {clampIn(o + point3d(0.3f, -1.1f, -0.7f)), clampIn(o + point3d(2.9f, 1.3f, 0.9f))},              // without o
  };
  octomap::Pointcloud pts;
  auto nudge = [&](const point3d& p, float toward) {
    point3d q = p;
    for (int d = 0; d < 3; ++d) q(d) = std::nextafter(q(d), toward);
    return q;
  };
  // Exact distances along axes and diagonals, and one ulp either side.
  std::vector<point3d> dirs;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x || y || z) dirs.push_back(point3d(float(x), float(y), float(z)).normalized());
  const double dists[] = {0.5 * res, res, 2 * res, 10 * res, 1.0, 2.0, 5.0};
  for (const point3d& d : dirs)
    for (double dist : dists) {
      point3d p = o + d * float(dist);
      pts.push_back(p);
      pts.push_back(nudge(p, inf));
      pts.push_back(nudge(p, -inf));
    }
  // Voxel borders.
  for (int i = 0; i < 200; ++i) {
    point3d p;
    for (int d = 0; d < 3; ++d) p(d) = rng.chance(0.8) ? snap(os(d) + float(rng.uniform(-30, 30)) * r) : o(d);
    pts.push_back(p);
  }
  // Random directions and distances, some coordinates snapped.
  for (int i = 0; i < 300; ++i) {
    point3d p = o + rng.unitVector() * float(rng.logUniform(1e-4, 15.0));
    for (int d = 0; d < 3; ++d)
      if (rng.chance(0.3)) p(d) = snap(p(d));
    pts.push_back(p);
  }
  // The origin and its voxel.
  pts.push_back(o);
  for (int i = 0; i < 10; ++i) {
    point3d p;
    for (int d = 0; d < 3; ++d) p(d) = float(std::floor(o(d) / res) * res + rng.uniform(0, 1) * res);
    pts.push_back(p);
  }
  // Box faces and corners, and one ulp either side.
  for (const Box& b : boxes) {
    for (int c = 0; c < 8; ++c) {
      point3d p(c & 1 ? b.max.x() : b.min.x(), c & 2 ? b.max.y() : b.min.y(), c & 4 ? b.max.z() : b.min.z());
      pts.push_back(p);
      pts.push_back(nudge(p, inf));
      pts.push_back(nudge(p, -inf));
    }
    for (int i = 0; i < 60; ++i) {
      point3d p;
      for (int d = 0; d < 3; ++d) p(d) = float(rng.uniform(b.min(d), b.max(d)));
      int d = int(rng.below(3));
      p(d) = rng.chance(0.5) ? b.min(d) : b.max(d);
      pts.push_back(p);
      pts.push_back(nudge(p, rng.chance(0.5) ? inf : -inf));
    }
  }
  // Far but in range (up to 2000 cells).
  for (int i = 0; i < 20; ++i) pts.push_back(clampIn(o + rng.unitVector() * float(rng.uniform(100, 2000) * res)));
  // Finite, outside the key range (just beyond each edge, and far beyond).
  const float beyond[] = {in_lo, in_hi, e_hi, std::nextafter(in_hi, inf), std::nextafter(in_lo, -inf), e_hi + 3 * r, e_hi + 40 * r, float(40000 * res),
                          std::nextafter(e_lo, -inf), e_lo - 3 * r, e_lo - 40 * r, float(-40000 * res)};
  for (float b : beyond)
    for (int d = 0; d < 3; ++d) {
      point3d p = o + point3d(0.3f * r, -0.2f * r, 0.1f * r);
      p(d) = b;
      pts.push_back(p);
    }
  octomap::Pointcloud safe;     // in the key range, for computeDiscreteUpdate
  octomap::Pointcloud wrapping;  // finite, outside the key range, defined and short when wrapped
  {
    const octomap::OcTreeKey ko = probe.coordToKey(o);
    for (size_t i = 0; i < pts.size(); ++i) {
      const point3d& p = pts[i];
      bool defined = true;
      for (int d = 0; d < 3; ++d) defined = defined && std::fabs(double(p(d)) / res) < 2e9;
      if (!defined) continue;
      const octomap::OcTreeKey kp = probe.coordToKey(p);
      long cells = 0;
      for (int d = 0; d < 3; ++d) cells += std::labs(long(kp[d]) - long(ko[d]));
      octomap::OcTreeKey checked;
      if (probe.coordToKeyChecked(p, checked)) safe.push_back(p);
      else if (cells < 45000) wrapping.push_back(p);
    }
  }
  // NaN, infinite, huge (not for discretize).
  const float invalid[] = {nan, inf, -inf, 1e20f, -1e25f, 3e38f, 1e10f};
  for (float v : invalid)
    for (int d = 0; d < 3; ++d) {
      point3d p = o + point3d(0.5f, 0.25f, -0.125f);
      p(d) = v;
      pts.push_back(p);
    }
  pts.push_back(point3d(nan, nan, nan));
  pts.push_back(point3d(1e30f, 1e30f, 1e30f));
  pts.push_back(o + point3d(1e19f, 0, 0));

  Scene a;
  a.name = test::str("edges res ", res, " origin ", origin_name);
  a.cloud = pts;
  a.origin = o;
  a.boxes = boxes;
  a.resolutions = {res};
  a.maxranges = {-1.0, 0.0, 0.5 * res, 2.0, 5.0};
  a.clean = false;
  a.discretize = false;
  Scene b = a;
  b.name = test::str("edges, discretize, res ", res, " origin ", origin_name);
  b.cloud = safe;
  b.discretize = true;
  b.plain = false;
  b.clean = true;
  Scene c = b;
  c.name = test::str("out-of-range points, discretize (OctoMap wraps their keys), res ", res, " origin ", origin_name);
  c.cloud = wrapping;
  c.clean = false;
  return {a, b, c};
}

}  // namespace

int main() {
  if (!test::haveData({"scan.dat.bz2", "spherical_scan.graph", "geb079.bt"})) return test::result();
  test::Stopwatch clock;
  test::QuietCerr quiet;
  test::selfTestMorton();

  octomap::Pointcloud scan_dat;
  if (!test::loadScanDat(scan_dat)) return 1;
  octomap::ScanGraph graph;
  if (!test::loadGraph(graph)) return 1;
  std::unique_ptr<octomap::OcTree> corridor(new octomap::OcTree(test::dataPath("geb079.bt")));
  if (corridor->size() == 0) {
    std::fprintf(stderr, "reading geb079.bt failed\n");
    return 1;
  }

  std::vector<Scene> scenes;
  // scan.dat: sensor at the origin; boxes with and without the origin.
  {
    Scene s;
    s.name = "scan.dat";
    s.cloud = scan_dat;
    s.origin = point3d(0, 0, 0);
    s.boxes = {{point3d(-2, -3, -0.5f), point3d(6, 4, 2)}, {point3d(3, -6, -1), point3d(12, 2, 4)}};
    s.subsample = {{0.05, 3}};
    scenes.push_back(s);
  }
  // spherical_scan.graph: each node in world frame and through the frame overload, plus extra
  // rotated poses.
  test::Rng rng(79);
  int node_index = 0;
  for (octomap::ScanNode* node : graph) {
    const std::vector<Box> boxes = {{point3d(1.5f, -1, -1.5f), point3d(4.6f, 1, 1)},
                                    {point3d(4.5f, -0.5f, -2), point3d(6, 2, 0)}};
    Scene world;
    world.name = test::str("graph node ", node_index, " (world)");
    world.cloud = test::transformed(*node->scan, node->pose);
    world.origin = node->pose.trans();
    world.boxes = boxes;
    scenes.push_back(world);

    Scene framed;
    framed.name = test::str("graph node ", node_index, " (frame)");
    framed.cloud = *node->scan;
    framed.origin = point3d(0, 0, 0);
    framed.framed = true;
    framed.pose = node->pose;
    framed.boxes = boxes;
    scenes.push_back(framed);

    // As OcTree::insertPointCloud(const ScanNode&) computes the sensor origin.
    Scene scan_node = framed;
    scan_node.name = test::str("graph node ", node_index, " (ScanNode origin)");
    scan_node.origin = node->pose.inv().transform(node->pose.trans());
    scenes.push_back(scan_node);

    for (int k = 0; k < 3; ++k) {
      Scene rotated = framed;
      rotated.pose = pose6d(float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)), float(rng.uniform(-1, 1)),
                            rng.uniform(-3.2, 3.2), rng.uniform(-1.5, 1.5), rng.uniform(-3.2, 3.2));
      rotated.origin = k == 0 ? point3d(0, 0, 0) : point3d(0.1f, -0.2f, 0.05f);
      rotated.name = test::str("graph node ", node_index, " (frame, pose ", rotated.pose, ")");
      point3d c = rotated.pose.trans();
      rotated.boxes = {{c - point3d(3, 2, 1.5f), c + point3d(1, 2, 0.5f)}};
      scenes.push_back(rotated);
    }
    ++node_index;
  }
  // scan.dat through the frame overload under a rotated pose.
  {
    Scene s;
    s.cloud = test::subsample(scan_dat, 5);
    s.origin = point3d(0, 0, 0);
    s.framed = true;
    s.pose = pose6d(1.5f, -2.25f, 0.75f, 0.1, -0.2, 2.5);
    s.name = test::str("scan.dat/5 (frame, pose ", s.pose, ")");
    s.boxes = {{point3d(-4, -6, -1), point3d(4, 2, 2)}};
    s.subsample = {{0.05, 2}};
    scenes.push_back(s);
  }
  // Synthetic scans in the corridor, cast in the directions of every 8th point of scan.dat.
  {
    const point3d poses[] = {point3d(2, 0, 1), point3d(7, 0, 1), point3d(18, 0, 1)};
    const double yaws[] = {0.0, 0.7, -2.0};
    const octomap::Pointcloud pattern = test::subsample(scan_dat, 8);
    for (int p = 0; p < 3; ++p) {
      Scene s;
      s.name = test::str("corridor pose ", p, " ", poses[p]);
      s.origin = poses[p];
      s.cloud = test::castScan(*corridor, s.origin, pattern, yaws[p]);
      s.boxes = {{s.origin - point3d(4, 3, 1.5f), s.origin + point3d(4, 3, 1.5f)},
                 {s.origin + point3d(1, -2, -1), s.origin + point3d(9, 5, 2)}};
      s.subsample = {{0.05, 2}};
      CHECK_MSG(s.cloud.size() > pattern.size() / 2, s.name, ": only ", s.cloud.size(), " rays hit the map");
      scenes.push_back(s);
    }
  }
  corridor.reset();
  // Wide, sparse scans: long rays to all sides (up to 24000 cells) and a few short ones, so that
  // the keys span most of the key range.
  for (double res : {0.05, 1.0}) {
    Scene s;
    s.name = test::str("wide sparse scan res ", res);
    s.origin = point3d(0.3f, -0.2f, 0.1f);
    s.resolutions = {res};
    for (int i = 0; i < 150; ++i) s.cloud.push_back(s.origin + rng.unitVector() * float(rng.uniform(500, 13800) * res));
    for (int i = 0; i < 100; ++i) s.cloud.push_back(s.origin + rng.unitVector() * float(rng.uniform(0.1, 50) * res));
    s.boxes = {{s.origin - point3d(float(3000 * res), float(2000 * res), float(1000 * res)),
                s.origin + point3d(float(5000 * res), float(6000 * res), float(7000 * res))}};
    s.maxranges = {-1.0, 2000 * res};
    scenes.push_back(s);
  }
  // Hand-made edge cases at every resolution, around five sensor origins.
  for (double res : kResolutions) {
    const float r = float(res), e_hi = float(32768.0 * res), e_lo = float(-32768.0 * res);
    const std::pair<std::string, point3d> origins[] = {
        {"zero", point3d(0, 0, 0)},
        {"on borders", point3d(3 * r, -2 * r, 5 * r)},
        {"inside a voxel", point3d(0.0123f, -0.0456f, 0.789f)},
        {"near +x edge", point3d(e_hi - 7.3f * r, 0.2f * r, -0.1f * r)},
        {"near a corner", point3d(e_lo + 4.6f * r, e_hi - 2.2f * r, e_lo + 0.4f * r)},
    };
    for (const auto& o : origins)
      for (Scene& s : edgeScenes(res, o.second, o.first, rng)) scenes.push_back(std::move(s));
  }

  const double setup_seconds = clock.seconds();
  Runner runner;
  Totals t;
  for (std::size_t i = 0; i < scenes.size(); ++i)
    if (test::sampled(i)) runScene(runner, scenes[i], t);

  // The KeySet-filling overload, once.
  {
    octomap::OcTree tree(0.1);
    octomap::KeySet ef, eo, gf, go;
    tree.computeUpdate(scan_dat, point3d(0, 0, 0), ef, eo, 5.0);
    octobatch::Updater u(0.1);
    gf.insert(octomap::OcTreeKey(1, 2, 3));  // must be cleared
    u.computeUpdate(scan_dat, point3d(0, 0, 0), gf, go, 5.0);
    CHECK_MSG(gf.size() == ef.size() && go.size() == eo.size(), "KeySet overload: sizes ", gf.size(), "/",
              go.size(), ", OctoMap ", ef.size(), "/", eo.size());
    long missing = 0;
    for (const octomap::OcTreeKey& k : ef) missing += gf.count(k) ? 0 : 1;
    for (const octomap::OcTreeKey& k : eo) missing += go.count(k) ? 0 : 1;
    CHECK_MSG(missing == 0, "KeySet overload: ", missing, " keys missing");
  }

  std::printf("compute_update: %zu scenes, %ld scene configurations (%ld empty; %ld points, %ld free + %ld occupied "
              "OctoMap keys), %ld batches of %zu variants compared, %ld failures; setup %.1f s, OctoMap %.1f s, "
              "octobatch %.1f s, total %.1f s\n",
              scenes.size(), t.scenes_configs, t.empty, t.points, t.free_keys, t.occupied_keys, t.comparisons,
              kVariants.size(), test::failureCount(), setup_seconds, t.octomap_seconds, t.octobatch_seconds,
              clock.seconds());
  return test::result();
}

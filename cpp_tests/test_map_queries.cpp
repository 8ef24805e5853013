// octobatch::Map queries against octomap::OcTree on Debian's geb079.bt: search (by point and by
// key, at random depths) and castRay (rays from unknown, free and occupied space, inside and
// outside the map, with and without ignoreUnknownCells and maxRange, rays that leave the map
// and run to the key range's border, zero and unnormalised directions), 100,000 seeded random
// queries each, with the same answer and the same end point bit for bit; leaf iteration with a
// maximum depth and with bounding boxes (point and key forms) in OctoMap's order; and the same
// on a map grown by scans (pruned and expanded regions). Prints the time ratios to OctoMap.
#include "map_common.hpp"

#include <octomap/OcTree.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace {

using maptest::point3d;

struct Box {
  double min[3], max[3];
};

Box around(octomap::OcTree& t, double margin) {
  Box b;
  t.getMetricMin(b.min[0], b.min[1], b.min[2]);
  t.getMetricMax(b.max[0], b.max[1], b.max[2]);
  for (int d = 0; d < 3; ++d) {
    const double m = margin * (b.max[d] - b.min[d]);
    b.min[d] -= m;
    b.max[d] += m;
  }
  return b;
}

point3d inBox(test::Rng& rng, const Box& b) {
  return point3d(float(rng.uniform(b.min[0], b.max[0])), float(rng.uniform(b.min[1], b.max[1])),
                 float(rng.uniform(b.min[2], b.max[2])));
}

/// Centres of the tree's occupied and free leaves.
void leafCentres(const octomap::OcTree& t, std::vector<point3d>& occupied, std::vector<point3d>& free) {
  for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it)
    (t.isNodeOccupied(*it) ? occupied : free).push_back(it.getCoordinate());
}

/// A query origin: anywhere in the box, in occupied or free space, outside, or out of range.
point3d origin(test::Rng& rng, const Box& box, const std::vector<point3d>& occ, const std::vector<point3d>& fr,
               double res) {
  const double r = rng.uniform();
  const float j = float(res * 0.45);
  auto jitter = [&](point3d p) {
    return p + point3d(float(rng.uniform(-j, j)), float(rng.uniform(-j, j)), float(rng.uniform(-j, j)));
  };
  if (r < 0.4) return inBox(rng, box);
  if (r < 0.55 && !occ.empty()) return jitter(occ[rng.below(occ.size())]);
  if (r < 0.85 && !fr.empty()) return jitter(fr[rng.below(fr.size())]);
  if (r < 0.97) {
    Box far = box;
    for (int d = 0; d < 3; ++d) {
      const double w = box.max[d] - box.min[d];
      far.min[d] -= 2 * w;
      far.max[d] += 2 * w;
    }
    return inBox(rng, far);
  }
  if (r < 0.985) return point3d(1e6f, 0.0f, 0.0f);  // outside the key range
  return point3d(std::numeric_limits<float>::quiet_NaN(), 1.0f, 1.0f);
}

point3d direction(test::Rng& rng) {
  const double r = rng.uniform();
  if (r < 0.08) {  // along an axis
    point3d d(0, 0, 0);
    d(int(rng.below(3))) = rng.chance(0.5) ? 1.0f : -1.0f;
    return d;
  }
  if (r < 0.09) return point3d(0, 0, 0);
  point3d d = rng.unitVector();
  if (r < 0.15) d *= float(rng.logUniform(1e-3, 1e3));  // not normalised
  return d;
}

struct Totals {
  long searches = 0, rays = 0, hits = 0, leaf_sets = 0;
  double octomap_search = 0, map_search = 0, octomap_ray = 0, map_ray = 0;
};

void searches(const std::string& what, const octomap::OcTree& tree, const octobatch::Map& map, test::Rng& rng,
              const Box& box, const std::vector<point3d>& occ, const std::vector<point3d>& fr, long n, Totals& t) {
  std::vector<point3d> points;
  std::vector<unsigned> depths;
  for (long i = 0; i < n; ++i) {
    points.push_back(origin(rng, box, occ, fr, tree.getResolution()));
    depths.push_back(rng.chance(0.5) ? 0u : unsigned(rng.below(17)));
  }
  std::vector<const octomap::OcTreeNode*> expected(points.size());
  std::vector<octobatch::Node> actual(points.size());
  {
    maptest::QuietStderr quiet;
    test::Stopwatch w;
    for (size_t i = 0; i < points.size(); ++i) expected[i] = tree.search(points[i], depths[i]);
    t.octomap_search += w.seconds();
  }
  test::Stopwatch w2;
  for (size_t i = 0; i < points.size(); ++i) actual[i] = map.search(points[i], depths[i]);
  t.map_search += w2.seconds();
  long bad = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const octomap::OcTreeNode* e = expected[i];
    const octobatch::Node& a = actual[i];
    bool same = bool(e) == bool(a) && (!e || maptest::sameBits(e->getLogOdds(), a.getLogOdds()));
    // By key too, where the point has one.
    octomap::OcTreeKey k;
    if (same && tree.coordToKeyChecked(points[i], k)) {
      const octomap::OcTreeNode* ek = tree.search(k, depths[i]);
      const octobatch::Node ak = map.search(k, depths[i]);
      same = bool(ek) == bool(ak) && (!ek || maptest::sameBits(ek->getLogOdds(), ak.getLogOdds())) &&
             (!ek || tree.isNodeOccupied(ek) == map.isNodeOccupied(ak)) &&
             (!ek || tree.isNodeAtThreshold(ek) == map.isNodeAtThreshold(ak));
    }
    if (!same && ++bad <= 5)
      test::fail(test::str(what, ": search ", test::pointStr(points[i]), " depth ", depths[i], ": map ",
                           a ? test::str(a.getLogOdds()) : "null", ", OctoMap ",
                           e ? test::str(e->getLogOdds()) : "null"));
  }
  t.searches += long(points.size());
}

void rays(const std::string& what, const octomap::OcTree& tree, const octobatch::Map& map, test::Rng& rng,
          const Box& box, const std::vector<point3d>& occ, const std::vector<point3d>& fr, long n, Totals& t) {
  struct Ray {
    point3d origin, direction;
    bool ignore;
    double range;
  };
  std::vector<Ray> q;
  long unbounded = 0;
  while (long(q.size()) < n) {
    Ray r{origin(rng, box, occ, fr, tree.getResolution()), direction(rng), rng.chance(0.5),
          rng.chance(0.3) ? -1.0 : rng.chance(0.05) ? 0.0 : rng.uniform(0.05, 30.0)};
    // Rays through unknown space without a range run to the key range's border: a few.
    if (r.ignore && r.range <= 0 && ++unbounded > n / 500) r.range = rng.uniform(1.0, 60.0);
    q.push_back(r);
  }
  const point3d sentinel(-123.25f, 456.5f, 7.75f);
  std::vector<point3d> eo(q.size(), sentinel), em(q.size(), sentinel);
  std::vector<char> ho(q.size()), hm(q.size());
  {
    maptest::QuietStderr quiet;
    test::Stopwatch w;
    for (size_t i = 0; i < q.size(); ++i)
      ho[i] = tree.castRay(q[i].origin, q[i].direction, eo[i], q[i].ignore, q[i].range);
    t.octomap_ray += w.seconds();
  }
  test::Stopwatch w2;
  for (size_t i = 0; i < q.size(); ++i) hm[i] = map.castRay(q[i].origin, q[i].direction, em[i], q[i].ignore, q[i].range);
  t.map_ray += w2.seconds();
  long bad = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    t.hits += ho[i];
    const bool same = ho[i] == hm[i] && maptest::sameBits(eo[i].x(), em[i].x()) &&
                      maptest::sameBits(eo[i].y(), em[i].y()) && maptest::sameBits(eo[i].z(), em[i].z());
    if (!same && ++bad <= 5)
      test::fail(test::str(what, ": castRay ", test::pointStr(q[i].origin), " dir ", test::pointStr(q[i].direction),
                           " ignoreUnknown ", q[i].ignore, " maxRange ", q[i].range, ": map ", int(hm[i]), " ",
                           test::pointStr(em[i]), ", OctoMap ", int(ho[i]), " ", test::pointStr(eo[i])));
  }
  t.rays += long(q.size());
}

/// Leaf iteration with a maximum depth and with boxes against OctoMap's iterators.
void leafSets(const std::string& what, const octomap::OcTree& tree, const octobatch::Map& map, test::Rng& rng,
              const Box& box, Totals& t) {
  auto compare = [&](const std::string& w, octomap::OcTree::leaf_iterator it, octomap::OcTree::leaf_iterator end,
                     const octobatch::Leaves& leaves) {
    size_t i = 0;
    for (; it != end; ++it, ++i) {
      if (i >= leaves.size()) break;
      const octobatch::Leaf& l = leaves[i];
      if (!(octobatch::toOcTreeKey(l.key) == it.getKey()) || l.depth != it.getDepth() ||
          !maptest::sameBits(l.log_odds, it->getLogOdds())) {
        test::fail(test::str(what, " ", w, ": leaf ", i, " differs"));
        return;
      }
    }
    size_t rest = 0;
    for (; it != end; ++it) ++rest;
    CHECK_MSG(i + rest == leaves.size(), what, " ", w, ": ", leaves.size(), " leaves, OctoMap ", i + rest);
    ++t.leaf_sets;
  };
  auto compareBbx = [&](const std::string& w, octomap::OcTree::leaf_bbx_iterator it,
                        octomap::OcTree::leaf_bbx_iterator end, const octobatch::Leaves& leaves) {
    size_t i = 0;
    for (; it != end; ++it, ++i) {
      if (i >= leaves.size()) break;
      const octobatch::Leaf& l = leaves[i];
      if (!(octobatch::toOcTreeKey(l.key) == it.getKey()) || l.depth != it.getDepth() ||
          !maptest::sameBits(l.log_odds, it->getLogOdds())) {
        test::fail(test::str(what, " ", w, ": leaf ", i, " differs"));
        return;
      }
    }
    size_t rest = 0;
    for (; it != end; ++it) ++rest;
    CHECK_MSG(i + rest == leaves.size(), what, " ", w, ": ", leaves.size(), " leaves, OctoMap ", i + rest);
    ++t.leaf_sets;
  };
  for (unsigned depth : {0u, 1u, 4u, 9u, 12u, 14u, 15u, 16u})
    compare(test::str("begin_leafs(", depth, ")"), tree.begin_leafs(depth), tree.end_leafs(), map.leaves(depth));
  for (int i = 0; i < 40; ++i) {
    point3d a = inBox(rng, box), b = inBox(rng, box);
    point3d min(std::min(a.x(), b.x()), std::min(a.y(), b.y()), std::min(a.z(), b.z()));
    point3d max(std::max(a.x(), b.x()), std::max(a.y(), b.y()), std::max(a.z(), b.z()));
    const unsigned depth = i % 3 == 0 ? 0u : unsigned(rng.below(17));
    if (i == 0) {
      // A corner outside the key range: no leaves. (OctoMap's iterator then still yields the
      // root once, a bug that the map does not copy.)
      const point3d out(1e7f, 0, 0);
      CHECK_MSG(map.leavesBBX(min, out, depth).empty(), what, ": box with a corner out of range");
      size_t n = 0;
      for (auto it = tree.begin_leafs_bbx(min, out, depth), end = tree.end_leafs_bbx(); it != end; ++it) ++n;
      CHECK_MSG(n == 1, what, ": OctoMap's out-of-range box iterator yields ", n, " nodes");
      continue;
    }
    compareBbx(test::str("begin_leafs_bbx(points ", i, ", ", depth, ")"), tree.begin_leafs_bbx(min, max, depth),
               tree.end_leafs_bbx(), map.leavesBBX(min, max, depth));
    octomap::OcTreeKey kmin, kmax;
    if (tree.coordToKeyChecked(min, kmin) && tree.coordToKeyChecked(max, kmax)) {
      octobatch::Key a2{{kmin[0], kmin[1], kmin[2]}}, b2{{kmax[0], kmax[1], kmax[2]}};
      compareBbx(test::str("begin_leafs_bbx(keys ", i, ", ", depth, ")"), tree.begin_leafs_bbx(kmin, kmax, depth),
                 tree.end_leafs_bbx(), map.leavesBBX(a2, b2, depth));
      // The callback form visits the same leaves.
      size_t n = 0;
      map.forEachLeafBBX(a2, b2, [&](const octobatch::Leaf&) { ++n; }, depth);
      CHECK_MSG(n == map.leavesBBX(a2, b2, depth).size(), what, ": forEachLeafBBX visits ", n);
    }
  }
}

void all(const std::string& what, octomap::OcTree& tree, const octobatch::Map& map, test::Rng& rng, long n,
         Totals& t) {
  maptest::compareMap(what, tree, map);
  const Box box = around(tree, 0.2);
  std::vector<point3d> occ, fr;
  leafCentres(tree, occ, fr);
  searches(what, tree, map, rng, box, occ, fr, n, t);
  rays(what, tree, map, rng, box, occ, fr, n, t);
  leafSets(what, tree, map, rng, box, t);
}

}  // namespace

int main() {
  if (!test::haveData({"geb079.bt", "scan.dat.bz2"})) return test::result();
  test::Stopwatch w;
  test::QuietCerr quiet;
  Totals t;
  test::Rng rng(20240601);
  octomap::OcTree geb(0.1);
  CHECK(geb.readBinary(test::dataPath("geb079.bt")));
  for (const test::Variant& v : maptest::variants()) {
    octobatch::Map map(0.1, v.options);
    map.readBinary(test::dataPath("geb079.bt"));
    all("geb079.bt [" + v.name + "]", geb, map, rng, v.name == "1 thread" ? 100000 : 5000, t);
  }
  // A map grown by scans into geb079.bt: new, expanded and pruned nodes.
  octomap::Pointcloud scan;
  if (!test::loadScanDat(scan)) {
    test::fail("reading scan.dat.bz2 failed");
  } else {
    const octomap::Pointcloud pattern = test::subsample(scan, 16);
    octomap::OcTree grown(geb);
    octobatch::Map map = octobatch::Map::fromOcTree(geb);
    for (int i : {3, 30, 60}) {
      const octomap::Pointcloud cloud = maptest::corridorScan(geb, pattern, i);
      grown.insertPointCloud(cloud, maptest::corridorOrigin(i));
      map.insertPointCloud(cloud, maptest::corridorOrigin(i));
    }
    all("geb079.bt + scans", grown, map, rng, 20000, t);
  }
  std::printf("test_map_queries: %ld searches, %ld rays (%ld hits), %ld leaf sequences, %ld failures, %.1f s\n",
              t.searches, t.rays, t.hits, t.leaf_sets, test::failureCount(), w.seconds());
  std::printf("  time vs OctoMap: search %.2fx faster, castRay %.2fx faster (single runs, not a benchmark)\n",
              t.octomap_search / t.map_search, t.octomap_ray / t.map_ray);
  return test::result();
}

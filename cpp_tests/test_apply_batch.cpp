// octobatch::applyBatch and the Updater's drop-ins into OctoMap's own trees, against Debian's
// liboctomap, for OcTree, ColorOcTree, OcTreeStamped and a user's class derived from OcTree:
//   * The walk under applyBatch and the drop-ins gives per-key updateNode's tree on random key
//     sequences (any order, repeated keys) into random pruned trees with coloured and stamped nodes.
//   * applyBatch(tree, batch, lazy_eval) gives the tree of per-key updateNode (every free key,
//     then every occupied key, in the batch's order) bit for bit: size, every node with its
//     log-odds, colour or time stamp, the .bt and .ot bytes, and the changed keys with change
//     detection on; on empty trees, on geb079.bt with coloured and stamped leaves, with custom
//     probabilities and clamping bounds (pruned regions, clamped leaves), over 20 consecutive
//     corridor scans into one tree, with lazy_eval off and on (then also after
//     updateInnerOccupancy on both).
//   * updater.insertPointCloud(tree, ...) (both overloads) equals tree.insertPointCloud; a
//     ColorOcTree's inner colours, which OctoMap leaves to its KeySet's order, are compared after
//     updateInnerOccupancy on both.
//   * insertPointCloudRays and insertRay equal OctoMap's on scan.dat, spherical_scan.graph, rays
//     that end outside the key range and scans whose points repeat (clamping order).
//   * Bad input: a batch or tree of another resolution throws octobatch::Error and leaves the
//     tree untouched; keys outside a tree's bounding box are applied as updateNode applies them;
//     an exception from a user's updateNodeLogOdds propagates and leaves a valid tree.
// An OcTreeStamped stamps nodes with time(NULL): this program's time() is a clock that each step
// of a test sets, for OctoMap's tree and octobatch's alike.
#include "tree_compare.hpp"

#include "bench/corridor.hpp"

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/OcTreeStamped.h>
#include <octomap/ScanGraph.h>

#include <algorithm>
#include <ctime>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using octomap::point3d;
using octomap::pose6d;

/// A user's tree type: an OcTree whose updateNodeLogOdds counts its calls and can be told to
/// throw at call number `throw_at`.
class CountingTree : public octomap::OcTree {
 public:
  explicit CountingTree(double res) : octomap::OcTree(res) {}
  void updateNodeLogOdds(octomap::OcTreeNode* node, const float& update) const override {
    if (++calls == throw_at) throw std::runtime_error("updateNodeLogOdds refused");
    octomap::OcTree::updateNodeLogOdds(node, update);
  }
  mutable long calls = 0;
  long throw_at = -1;
};

template <class TREE>
const char* treeName();
template <>
const char* treeName<octomap::OcTree>() {
  return "OcTree";
}
template <>
const char* treeName<octomap::ColorOcTree>() {
  return "ColorOcTree";
}
template <>
const char* treeName<octomap::OcTreeStamped>() {
  return "OcTreeStamped";
}
template <>
const char* treeName<CountingTree>() {
  return "CountingTree";
}

/// The clock of OcTreeStamped (time(NULL), called inside liboctomap and from OctoMap's inline
/// node code): this program's own time() shadows the C library's, so that OctoMap's and
/// octobatch's trees are stamped alike. Each step of a test sets it.
std::time_t fake_now = 1000;

/// How a test's starting tree is made (OctoMap's copy constructor slices ColorOcTree and
/// OcTreeStamped nodes, so each tree is built, not copied).
template <class TREE>
using Build = std::function<void(TREE&)>;

/// A pair of trees built alike: OctoMap's (`ref`) and octobatch's (`ours`).
template <class TREE>
struct Pair {
  std::unique_ptr<TREE> ref, ours;
  Pair(double res, const Build<TREE>& build) : ref(new TREE(res)), ours(new TREE(res)) {
    build(*ref);
    build(*ours);
  }
  /// Runs f(ref, ours) at the next tick of the fake clock.
  template <class F>
  void step(F f) {
    ++fake_now;
    f(*ref, *ours);
  }
};

/// OctoMap's way of applying a batch: updateNode per key, free keys then occupied ones.
template <class TREE>
void perKey(TREE& tree, const octobatch::Batch& batch, bool lazy) {
  for (const octomap::OcTreeKey& k : batch.free()) tree.updateNode(k, false, lazy);
  for (const octomap::OcTreeKey& k : batch.occupied()) tree.updateNode(k, true, lazy);
}

/// Compares the pair; with `lazy`, also after updateInnerOccupancy on both copies.
template <class TREE>
void comparePair(const std::string& what, Pair<TREE>& p, bool lazy) {
  test::compareAnyTrees(what, *p.ref, *p.ours);
  if (lazy) {
    p.step([](TREE& r, TREE& o) {
      r.updateInnerOccupancy();
      o.updateInnerOccupancy();
    });
    test::compareAnyTrees(what + " after updateInnerOccupancy", *p.ref, *p.ours);
  }
}

/// Colours and time stamps on every node, seeded, so that pruning and expansion have data to copy.
template <class TREE>
void decorate(TREE&, std::uint64_t) {}
template <>
void decorate(octomap::ColorOcTree& tree, std::uint64_t seed) {
  test::Rng rng(seed);
  for (auto it = tree.begin_tree(); it != tree.end_tree(); ++it)
    it->setColor(std::uint8_t(rng.below(4) * 60), std::uint8_t(rng.below(3) * 100), std::uint8_t(rng.below(256)));
}
template <>
void decorate(octomap::OcTreeStamped& tree, std::uint64_t seed) {
  test::Rng rng(seed);
  for (auto it = tree.begin_tree(); it != tree.end_tree(); ++it) it->setTimestamp(unsigned(1000 + rng.below(3)));
}

/// One scan of a sequence, in world coordinates.
struct Scan {
  octomap::Pointcloud cloud;
  point3d origin;
};

/// applyBatch against per-key updateNode over `scans` into one tree that starts as `start`.
template <class TREE>
void applySequence(const std::string& name, double res, const Build<TREE>& start, const std::vector<Scan>& scans, bool lazy,
                   bool changes, double maxrange = -1.0) {
  const std::string what = test::str(treeName<TREE>(), " ", name, lazy ? " lazy" : "", changes ? " changes" : "");
  Pair<TREE> p(res, [&](TREE& t) {
    start(t);
    t.enableChangeDetection(changes);
  });
  octobatch::Updater updater(p.ref->getResolution(), octobatch::Options().threads(2));
  octobatch::Batch batch;
  for (size_t i = 0; i < scans.size(); ++i) {
    updater.computeUpdate(scans[i].cloud, scans[i].origin, nullptr, batch, maxrange);
    p.step([&](TREE& r, TREE& o) {
      perKey(r, batch, lazy);
      octobatch::applyBatch(o, batch, lazy);
    });
    // (In the light mode of sanitizer builds, the trees are compared at the end only.)
    if (!test::light()) test::compareAnyTrees(test::str(what, " scan ", i), *p.ref, *p.ours, false);
    if (changes) {
      p.ref->resetChangeDetection();
      p.ours->resetChangeDetection();
    }
  }
  comparePair(what + " at the end", p, lazy);
}

/// The drop-in insertPointCloud (both overloads) against OctoMap's, scan after scan.
template <class TREE>
void dropInSequence(const std::string& name, double res, const Build<TREE>& start, const std::vector<Scan>& scans,
                    bool lazy, bool changes = false) {
  const std::string what = test::str(treeName<TREE>(), " drop-in ", name, lazy ? " lazy" : "", changes ? " changes" : "");
  Pair<TREE> p(res, [&](TREE& t) {
    start(t);
    t.enableChangeDetection(changes);
  });
  octobatch::Updater updater(p.ref->getResolution(), octobatch::Options().threads(2));
  for (size_t i = 0; i < scans.size(); ++i) {
    const bool framed = i % 2 == 1;
    // In a frame: the scan and origin moved by the inverse pose, then the pose handed in.
    const pose6d pose(0.5, -0.25, 0.125, 0.0, 0.0, 0.3 * double(i));
    const octomap::Pointcloud local = test::transformed(scans[i].cloud, pose.inv());
    const point3d local_origin = pose.inv().transform(scans[i].origin);
    p.step([&](TREE& r, TREE& o) {
      if (framed) {
        r.insertPointCloud(local, local_origin, pose, 12.0, lazy);
        updater.insertPointCloud(o, local, local_origin, pose, 12.0, lazy);
      } else {
        r.insertPointCloud(scans[i].cloud, scans[i].origin, -1.0, lazy);
        updater.insertPointCloud(o, scans[i].cloud, scans[i].origin, -1.0, lazy);
      }
      // A ColorOcTree's inner colours are whatever OctoMap's last prune or expansion copied,
      // which follows its KeySet's order: compared as a user sees them, recomputed.
      if (std::is_same<TREE, octomap::ColorOcTree>::value) {
        r.updateInnerOccupancy();
        o.updateInnerOccupancy();
      }
    });
    // (In the light mode of sanitizer builds, the trees are compared at the end only.)
    if (!test::light()) test::compareAnyTrees(test::str(what, " scan ", i, framed ? " (framed)" : ""), *p.ref, *p.ours,
                                                  false);
  }
  comparePair(what + " at the end", p, lazy);
}

/// insertPointCloudRays against OctoMap's, scan after scan.
template <class TREE>
void raysSequence(const std::string& name, double res, const Build<TREE>& start, const std::vector<Scan>& scans,
                  bool lazy, bool changes = false) {
  const std::string what =
      test::str(treeName<TREE>(), " insertPointCloudRays ", name, lazy ? " lazy" : "", changes ? " changes" : "");
  Pair<TREE> p(res, [&](TREE& t) {
    start(t);
    t.enableChangeDetection(changes);
  });
  octobatch::Updater updater(p.ref->getResolution(), octobatch::Options().threads(2));
  for (size_t i = 0; i < scans.size(); ++i) {
    p.step([&](TREE& r, TREE& o) {
      test::QuietCerr quiet;  // OctoMap warns about rays out of the key range
      r.insertPointCloudRays(scans[i].cloud, scans[i].origin, 5.0, lazy);
      updater.insertPointCloudRays(o, scans[i].cloud, scans[i].origin, 5.0, lazy);
    });
    // (In the light mode of sanitizer builds, the trees are compared at the end only.)
    if (!test::light()) test::compareAnyTrees(test::str(what, " scan ", i), *p.ref, *p.ours, false);
  }
  comparePair(what + " at the end", p, lazy);
}

/// insertRay against OctoMap's on seeded random rays (some cut at maxrange, some out of range).
template <class TREE>
void randomRays(double res, const Build<TREE>& start, std::uint64_t seed, int n, bool lazy) {
  const std::string what = test::str(treeName<TREE>(), " insertRay", lazy ? " lazy" : "");
  Pair<TREE> p(res, start);
  octobatch::Updater updater(p.ref->getResolution());
  test::Rng rng(seed);
  long returned_false = 0, mismatches = 0;
  p.step([&](TREE& r, TREE& o) {
    test::QuietCerr quiet;
    for (int i = 0; i < n; ++i) {
      const point3d origin(float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), float(rng.uniform(-1, 1)));
      const double length = rng.chance(0.05) ? 5000.0 : rng.uniform(0.0, 6.0);
      const point3d end = origin + rng.unitVector() * float(length);
      const double maxrange = rng.chance(0.3) ? rng.uniform(0.5, 4.0) : -1.0;
      const bool a = r.insertRay(origin, end, maxrange, lazy);
      const bool b = updater.insertRay(o, origin, end, maxrange, lazy);
      if (a != b && ++mismatches <= 3)
        test::fail(test::str(what, ": ray ", i, " returned ", b, ", OctoMap ", a));
      returned_false += !a;
    }
  });
  CHECK_MSG(returned_false > 0, what, ": no ray left the key range");
  comparePair(what, p, lazy);
}

/// The walk itself (octobatch::detail::TreeWalk) against per-key updateNode on seeded random
/// key sequences in a small cube of cells, any order, keys repeated, hits and misses mixed, into
/// trees made of such updates, pruned, with coloured or stamped nodes: many nodes reach equal
/// values and the clamping bounds, so pruning, expansion and the early return meet at every level.
template <class TREE>
void randomWalks(int sequences, bool lazy, bool changes) {
  const std::string what = test::str(treeName<TREE>(), " random walks", lazy ? " lazy" : "", changes ? " changes" : "");
  for (int seq = 0; seq < sequences; ++seq) {
    test::Rng rng(std::uint64_t(seq) * 7919 + lazy * 2 + changes);
    // A cube of 2 to 16 cells a side, aligned to whole nodes of the last levels.
    const unsigned side = 1u << (1 + rng.below(4));
    auto randomKey = [&] {
      return octomap::OcTreeKey(std::uint16_t(32752 + rng.below(side)), std::uint16_t(32752 + rng.below(side)),
                                std::uint16_t(32752 + rng.below(side)));
    };
    // Half the sequences with probabilities that clamp a cell at its first update, so that
    // siblings often become equal and prune in the middle of a sequence.
    const bool saturating = rng.chance(0.5);
    std::vector<std::pair<octomap::OcTreeKey, bool>> history(rng.below(400));
    for (auto& h : history) h = {randomKey(), rng.chance(0.4)};
    Pair<TREE> p(0.1, [&](TREE& t) {
      t.setProbHit(saturating ? 0.9 : 0.7);
      t.setProbMiss(saturating ? 0.1 : 0.4);
      t.setClampingThresMin(0.3);
      t.setClampingThresMax(0.8);
      for (const auto& h : history) t.updateNode(h.first, h.second, true);
      if (t.getRoot()) t.updateInnerOccupancy();  // ColorOcTree's crashes on an empty tree
      t.prune();
      decorate(t, std::uint64_t(seq));
      t.enableChangeDetection(changes);
    });
    std::vector<std::pair<octomap::OcTreeKey, bool>> updates(1 + rng.below(300));
    for (auto& u : updates) u = {randomKey(), rng.chance(0.3)};
    if (rng.chance(0.5))
      std::sort(updates.begin(), updates.end(), [](const std::pair<octomap::OcTreeKey, bool>& a,
                                                   const std::pair<octomap::OcTreeKey, bool>& b) {
        return octobatch::detail::morton(a.first) < octobatch::detail::morton(b.first);
      });
    p.step([&](TREE& r, TREE& o) {
      for (const auto& u : updates) r.updateNode(u.first, u.second, lazy);
      octobatch::detail::TreeWalk<typename TREE::NodeType> walk(o, lazy);
      for (const auto& u : updates) walk.update(u.first, u.second ? o.getProbHitLog() : o.getProbMissLog());
      walk.finish();
    });
    if (test::compareAnyTrees(test::str(what, " ", seq, " (cube ", side, ", ", updates.size(), " updates)"), *p.ref,
                              *p.ours))
      return;
  }
}

/// The starting trees of the tests, for a tree of any type: empty, geb079.bt (coloured or stamped
/// leaves), and empty with custom probabilities and clamping bounds.
template <class TREE>
struct Starts {
  double res, geb_res;
  Build<TREE> empty, geb, custom;
};

template <class TREE>
Starts<TREE> starts(double res, const octomap::OcTree& geb079, std::uint64_t seed) {
  Starts<TREE> s;
  s.res = res;
  s.geb_res = geb079.getResolution();
  s.empty = [](TREE&) {};
  s.geb = [seed](TREE& t) {
    test::QuietCerr quiet;
    // OctoMap's readBinary reads a .bt into a tree of any type.
    if (!t.readBinary(test::dataPath("geb079.bt"))) test::fail("cannot read geb079.bt");
    decorate(t, seed);
  };
  s.custom = [](TREE& t) {
    t.setProbHit(0.9);
    t.setProbMiss(0.3);
    t.setClampingThresMin(0.35);
    t.setClampingThresMax(0.8);
  };
  return s;
}

std::vector<Scan> scanDatScans(const octomap::Pointcloud& scan_dat, int n, size_t step) {
  std::vector<Scan> out;
  for (int i = 0; i < n; ++i) {
    const point3d origin(0.3f * float(i), -0.2f * float(i), 0.05f * float(i));
    out.push_back({test::shifted(test::subsample(scan_dat, step, size_t(i)), origin), origin});
  }
  return out;
}

template <class TREE>
void allApplyScenarios(const Starts<TREE>& s, const std::vector<Scan>& dat, const std::vector<Scan>& geb_scans,
                       const std::vector<Scan>& corridor) {
  for (bool lazy : {false, true}) {
    applySequence("empty, scan.dat", s.res, s.empty, dat, lazy, false);
    applySequence("geb079.bt", s.geb_res, s.geb, geb_scans, lazy, false);
    applySequence("geb079.bt, maxrange 4", s.geb_res, s.geb, geb_scans, lazy, false, 4.0);
    applySequence("custom clamping, scan.dat repeated", s.res, s.custom, dat, lazy, false);
    if (test::sampled(lazy ? 1 : 0)) applySequence("corridor", s.res, s.empty, corridor, lazy, false);
  }
  applySequence("geb079.bt", s.geb_res, s.geb, geb_scans, false, true);
  applySequence("custom clamping, scan.dat repeated", s.res, s.custom, dat, false, true);
  applySequence("corridor", s.res, s.empty, corridor, false, true);
  for (bool lazy : {false, true}) {
    dropInSequence("scan.dat", s.res, s.empty, dat, lazy);
    dropInSequence("geb079.bt", s.geb_res, s.geb, geb_scans, lazy);
  }
  dropInSequence("geb079.bt", s.geb_res, s.geb, geb_scans, false, true);
}

/// A tree of another resolution, and a batch of another resolution, throw and leave the tree.
void badResolution(const octomap::OcTree& start, const Scan& scan) {
  octomap::OcTree tree(start);
  const std::string before = test::treeBytes(tree, false);
  octobatch::Updater other(start.getResolution() * 2);
  auto throwsInvalid = [](const char* what, auto f) {
    try {
      f();
      test::fail(test::str(what, ": no exception"));
    } catch (const octobatch::Error& e) {
      CHECK_MSG(e.status() == OB_INVALID_ARGUMENT, what, ": status ", int(e.status()));
    }
  };
  throwsInvalid("insertPointCloud, other resolution", [&] { other.insertPointCloud(tree, scan.cloud, scan.origin); });
  throwsInvalid("insertPointCloudRays, other resolution",
                [&] { other.insertPointCloudRays(tree, scan.cloud, scan.origin); });
  throwsInvalid("insertRay, other resolution",
                [&] { other.insertRay(tree, scan.origin, scan.origin + point3d(1, 1, 1)); });
  const octobatch::Batch batch = other.computeUpdate(scan.cloud, scan.origin);
  throwsInvalid("applyBatch, other resolution", [&] { octobatch::applyBatch(tree, batch); });
  CHECK_MSG(test::treeBytes(tree, false) == before, "a refused call changed the tree");
  // An empty, never filled batch has no resolution and changes nothing.
  octobatch::applyBatch(tree, octobatch::Batch());
  CHECK_MSG(test::treeBytes(tree, false) == before, "an empty batch changed the tree");
}

/// Keys outside the tree's bounding box: applied as updateNode applies them.
void outsideBox(const octomap::OcTree& start, const Scan& scan) {
  octobatch::Updater updater(start.getResolution());
  const octobatch::Batch batch = updater.computeUpdate(scan.cloud, scan.origin);  // no box
  Pair<octomap::OcTree> p(start.getResolution(), [&](octomap::OcTree& t) {
    octomap::OcTree copy(start);
    t.swapContent(copy);
    point3d min(-1, -1, -1), max(1, 1, 1);
    t.setBBXMin(min);
    t.setBBXMax(max);
    t.useBBXLimit(true);
  });
  perKey(*p.ref, batch, false);
  octobatch::applyBatch(*p.ours, batch, false);
  test::compareAnyTrees("keys outside the bounding box", *p.ref, *p.ours);
}

/// An exception from a user's updateNodeLogOdds propagates and leaves a valid tree.
void throwingOverride(const Scan& scan, double res) {
  octobatch::Updater updater(res);
  for (long at : {1L, 2L, 1000L, 30000L}) {
    CountingTree tree(res);
    tree.throw_at = at;
    bool thrown = false;
    try {
      updater.insertPointCloud(tree, scan.cloud, scan.origin);
    } catch (const std::runtime_error& e) {
      thrown = std::string(e.what()) == "updateNodeLogOdds refused";
    }
    CHECK_MSG(thrown, "the override's exception at call ", at, " did not come through");
    CHECK_MSG(tree.size() == tree.calcNumNodes(), "after the exception at call ", at, ": size() ", tree.size(),
              ", calcNumNodes() ", tree.calcNumNodes());
    tree.throw_at = -1;
    tree.calls = 0;
    updater.insertPointCloud(tree, scan.cloud, scan.origin);  // still usable
    CHECK(tree.calls > 0);
    CHECK(tree.size() == tree.calcNumNodes());
  }
}

/// Clouds for the ray drop-ins: points out of the key range, repeated points.
std::vector<Scan> rayScans(const octomap::Pointcloud& scan_dat, size_t step) {
  std::vector<Scan> out = scanDatScans(scan_dat, 2, step);
  Scan far = out[0];
  for (size_t i = 0; i < far.cloud.size(); i += 50) far.cloud[i] = point3d(1e5f, far.cloud[i].y(), 1.0f);
  far.cloud.push_back(point3d(std::nanf(""), 0, 0));
  out.push_back(far);
  Scan repeated;
  repeated.origin = point3d(0.1f, 0.2f, 0.3f);
  const octomap::Pointcloud few = test::subsample(scan_dat, step * 8);
  for (size_t i = 0; i < few.size(); ++i)
    for (int r = 0; r < 6; ++r) repeated.cloud.push_back(few[i] * 0.5f);
  out.push_back(repeated);
  out.push_back(repeated);
  return out;
}

template <class TREE>
void allRayScenarios(const Starts<TREE>& s, const std::vector<Scan>& rays, const std::vector<Scan>& graph_scans) {
  for (bool lazy : {false, true}) {
    raysSequence("scan.dat, far and repeated points", s.res, s.empty, rays, lazy);
    if (test::sampled(lazy ? 1 : 0))
      raysSequence("custom clamping, far and repeated points", s.res, s.custom, rays, lazy);
    randomRays(s.res, s.empty, 11 + lazy, test::light() ? 300 : 3000, lazy);
  }
  raysSequence("spherical_scan.graph", s.res, s.empty, graph_scans, false);
  raysSequence("custom clamping, far and repeated points", s.res, s.custom, rays, false, true);
}

}  // namespace

extern "C" std::time_t time(std::time_t* out) noexcept {
  if (out) *out = fake_now;
  return fake_now;
}

int main() {
  if (!test::haveData({"scan.dat.bz2", "geb079.bt", "spherical_scan.graph"})) return test::result();
  test::Stopwatch clock;
  octomap::Pointcloud scan_dat;
  if (!test::loadScanDat(scan_dat)) return 1;
  octomap::OcTree geb079(0.1);
  if (!geb079.readBinary(test::dataPath("geb079.bt"))) return 1;
  const double res = 0.1;
  const size_t step = test::light() ? 32 : 8;

  const Starts<octomap::OcTree> plain = starts<octomap::OcTree>(res, geb079, 0);
  const Starts<octomap::ColorOcTree> color = starts<octomap::ColorOcTree>(res, geb079, 3);
  const Starts<octomap::OcTreeStamped> stamped = starts<octomap::OcTreeStamped>(res, geb079, 4);
  const Starts<CountingTree> counting = starts<CountingTree>(res, geb079, 0);

  // Scans: scan.dat from moving origins (the custom trees clamp after a few), scans cast in
  // geb079.bt, and 20 consecutive corridor scans.
  const std::vector<Scan> dat = scanDatScans(scan_dat, 4, step);
  std::vector<Scan> geb_scans;
  for (int i = 0; i < 3; ++i) {
    const point3d origin(-2.0f + 1.5f * float(i), 0.0f, 1.0f);
    geb_scans.push_back({test::castScan(geb079, origin, test::subsample(scan_dat, step), 0.4 * i), origin});
  }
  std::vector<Scan> corridor;
  {
    const int n = test::light() ? 5 : 20;
    for (int i = 0; i < n; ++i) {
      const point3d origin = corridor::sensorOrigin(i);
      corridor.push_back({test::castScan(geb079, origin, test::subsample(scan_dat, step), 0.0, 30.0), origin});
    }
  }

  const int walks = test::light() ? 100 : 1000;
  for (bool lazy : {false, true}) {
    for (bool changes : {false, true}) {
      randomWalks<octomap::OcTree>(walks, lazy, changes);
      randomWalks<octomap::ColorOcTree>(walks, lazy, changes);
      randomWalks<octomap::OcTreeStamped>(walks, lazy, changes);
    }
  }
  std::printf("random walks: %.1f s\n", clock.seconds());
  allApplyScenarios(plain, dat, geb_scans, corridor);
  allApplyScenarios(color, dat, geb_scans, corridor);
  allApplyScenarios(stamped, dat, geb_scans, corridor);
  applySequence("geb079.bt", counting.geb_res, counting.geb, geb_scans, false, false);
  applySequence("custom clamping, scan.dat repeated", res, counting.custom, dat, false, true);
  dropInSequence("scan.dat", res, counting.empty, dat, false);
  std::printf("applyBatch and insertPointCloud: %.1f s\n", clock.seconds());

  // The ray drop-ins.
  octomap::ScanGraph graph;
  if (!test::loadGraph(graph)) return 1;
  std::vector<Scan> graph_scans;
  for (auto it = graph.begin(); it != graph.end() && graph_scans.size() < 2; ++it)
    graph_scans.push_back({test::subsample(test::transformed(*(*it)->scan, (*it)->pose), step), (*it)->pose.trans()});
  const std::vector<Scan> rays = rayScans(scan_dat, step * 4);
  allRayScenarios(plain, rays, graph_scans);
  allRayScenarios(color, rays, graph_scans);
  allRayScenarios(stamped, rays, graph_scans);
  raysSequence("scan.dat, far and repeated points", res, counting.custom, rays, false);

  badResolution(geb079, geb_scans[0]);
  outsideBox(geb079, geb_scans[0]);
  throwingOverride(dat[0], res);

  std::printf("apply_batch: %ld failures, %.1f s\n", test::failureCount(), clock.seconds());
  return test::result();
}

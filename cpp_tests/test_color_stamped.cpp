// octobatch::ColorMap and octobatch::StampedMap against liboctomap's ColorOcTree and
// OcTreeStamped, bit for bit.
//
// Exactness: the same calls on both (insertPointCloud in its three overloads on scan.dat and on
// corridor scans cast in geb079.bt, with maxrange, lazy_eval, discretize and frame poses; single
// updateNode calls; colours from a seeded generator through setNodeColor, averageNodeColor and
// integrateNodeColor; updateInnerOccupancy, since before it OctoMap's inner colours depend on the
// order of its key sets) give equal trees (OctoMap's operator==: structure, log-odds, colours or
// time stamps) and the same .ot bytes, on 1 and 2 threads. Time stamps are OctoMap's own,
// time(NULL) when a node is updated: a scan whose updates straddle a second is not compared (its
// stamps, and so its pruning, may differ), and the map goes on from a copy of OctoMap's tree.
// degradeOutdatedNodes runs on stamps set far from its threshold.
//
// Files and copies: write/read both ways with OctoMap, writeBinary (with its toMaxLikelihood and
// prune), toColorOcTree/fromColorOcTree and
// toOcTreeStamped/fromOcTreeStamped keep nodes, colours, stamps and parameters; copies are equal
// and independent. The injectable clock stamps as OctoMap's time(NULL) would, and
// degradeOutdatedNodes measures from it.
//
// Bad input: a file of another tree type, a .bt, every truncation of a small file, seeded byte
// flips and a file nested below depth 16 give OB_FORMAT; a missing file OB_IO; bad
// resolutions and depths above 16 OB_INVALID_ARGUMENT; nothing changes, nothing crashes.
#include "map_common.hpp"

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/OcTreeStamped.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using maptest::point3d;

/// The status of a failing call, OB_OK when it does not throw.
template <class F>
ob_status statusOf(F&& f) {
  try {
    f();
  } catch (const octobatch::Error& e) {
    return e.status();
  }
  return OB_OK;
}

/// The .ot bytes of OctoMap's write.
template <class T>
std::string ot(const T& t) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  t.write(s);
  return s.str();
}

/// OctoMap's reading of .ot bytes, as a tree of type T (nullptr where it is not one).
template <class T>
std::unique_ptr<T> octomapRead(const std::string& bytes) {
  std::istringstream s(bytes, std::ios_base::in | std::ios_base::binary);
  maptest::QuietStderr quiet;
  std::unique_ptr<octomap::AbstractOcTree> t(octomap::AbstractOcTree::read(s));
  T* typed = dynamic_cast<T*>(t.get());
  if (typed) t.release();
  return std::unique_ptr<T>(typed);
}

/// The scans of one comparison, with their sensor origins.
struct Scans {
  std::string name;
  std::vector<octomap::Pointcloud> clouds;
  std::vector<point3d> origins;
};

/// How the clouds are inserted.
struct Insert {
  double maxrange;
  bool lazy, discretize, framed;
};

const Insert kInserts[] = {{-1, false, false, false}, {6.0, true, false, false}, {-1, false, true, true},
                           {4.0, false, false, true}};

/// Inserts cloud i of `s` into `tree` as `how` says, with OctoMap's overloads.
template <class T>
void insert(T& tree, const Scans& s, std::size_t i, const Insert& how) {
  if (how.framed) {
    // The cloud in a frame at the sensor, turned about z.
    const octomap::pose6d frame(s.origins[i], octomath::Quaternion(0, 0, 0.3 + 0.1 * double(i)));
    octomap::Pointcloud local = s.clouds[i];
    local.transform(frame.inv());
    tree.insertPointCloud(local, s.origins[i], frame, how.maxrange, how.lazy, how.discretize);
  } else {
    tree.insertPointCloud(s.clouds[i], s.origins[i], how.maxrange, how.lazy, how.discretize);
  }
}

/// Inserts cloud i of `s` into OctoMap's tree and the map (OctoMap's warnings, such as rays that
/// reach the key range's border, dropped).
template <class T, class M>
void insertBoth(T& ref, M& map, const Scans& s, std::size_t i, const Insert& how) {
  maptest::QuietStderr quiet;
  insert(ref, s, i, how);
  insert(map, s, i, how);
}

/// One colour call on both trees for every `stride`th point of `cloud`, the call and the colour
/// from `rng`.
void colour(octomap::ColorOcTree& ref, octobatch::ColorMap& map, const octomap::Pointcloud& cloud, test::Rng& rng,
            std::size_t stride) {
  for (std::size_t i = 0; i < cloud.size(); i += stride) {
    octomap::OcTreeKey k;
    if (!ref.coordToKeyChecked(cloud[i], k)) continue;
    const std::uint8_t r = std::uint8_t(rng.below(256)), g = std::uint8_t(rng.below(256)),
                       b = std::uint8_t(rng.below(256));
    switch (rng.below(4)) {
      case 0: {
        const bool a = ref.setNodeColor(k, r, g, b) != nullptr, m = map.setNodeColor(k, r, g, b) != nullptr;
        CHECK(a == m);
        break;
      }
      case 1:
        CHECK((ref.averageNodeColor(k, r, g, b) != nullptr) == (map.averageNodeColor(k, r, g, b) != nullptr));
        break;
      case 2:
        CHECK((ref.integrateNodeColor(k, r, g, b) != nullptr) == (map.integrateNodeColor(k, r, g, b) != nullptr));
        break;
      default: {
        const point3d p = cloud[i];
        CHECK((ref.setNodeColor(p.x(), p.y(), p.z(), r, g, b) != nullptr) ==
              (map.setNodeColor(p.x(), p.y(), p.z(), r, g, b) != nullptr));
      }
    }
  }
}

/// The map as OctoMap's tree (colours or stamps included).
std::unique_ptr<octomap::ColorOcTree> tree(const octobatch::ColorMap& m) { return m.toColorOcTree(); }
std::unique_ptr<octomap::OcTreeStamped> tree(const octobatch::StampedMap& m) { return m.toOcTreeStamped(); }

/// Compares a map with OctoMap's tree: equal trees (colours, stamps) and the same .ot bytes.
template <class T, class M>
void compare(const std::string& what, const T& ref, const M& map) {
  CHECK_MSG(ref.size() == map.size(), what, ": size ", map.size(), ", OctoMap's ", ref.size());
  CHECK_MSG(ref == *tree(map), what, ": the trees differ");
  const std::string a = ot(ref), b = ot(map);
  CHECK_MSG(a == b, what, ": the .ot bytes differ at byte ", maptest::firstDifference(a, b), " of ", a.size());
}

/// The largest memoryUsage of a map over OctoMap's for the same tree, so far.
double g_worst_memory = 0;

/// Checks that the map takes at most OctoMap's memoryUsage for the same tree, on the data sets
/// as they are. (Light mode, as under the sanitizers, thins the scans 16-fold: such sparse trees
/// hold many nodes with one child, where OctoMap's 16-byte node and 64-byte children array take
/// less than the map's block of eight nodes, so there the ratio is only reported.)
template <class T, class M>
void memory(const std::string& what, const T& ref, const M& map) {
  const double ratio = double(map.memoryUsage()) / double(ref.memoryUsage());
  g_worst_memory = std::max(g_worst_memory, ratio);
  if (!test::light())
    CHECK_MSG(ratio <= 1, what, ": memoryUsage ", map.memoryUsage(), ", OctoMap's ", ref.memoryUsage());
}

void colorScans(const Scans& s, double res, unsigned threads) {
  for (std::size_t v = 0; v < sizeof kInserts / sizeof kInserts[0]; ++v) {
    const Insert& how = kInserts[v];
    const std::string what = test::str("ColorMap ", s.name, " ", res, " m, ", threads, " thr, variant ", v);
    octomap::ColorOcTree ref(res);
    octobatch::ColorMap map(res, octobatch::Options().threads(threads));
    test::Rng rng(7 + v);
    for (std::size_t i = 0; i < s.clouds.size(); ++i) {
      insertBoth(ref, map, s, i, how);
      colour(ref, map, s.clouds[i], rng, 7);
      if (how.lazy) {
        ref.updateInnerOccupancy();
        map.updateInnerOccupancy();
      }
    }
    ref.updateInnerOccupancy();
    map.updateInnerOccupancy();
    compare(what, ref, map);
    memory(what, ref, map);
    // Files both ways, conversions, copies.
    const std::string bytes = ot(ref);
    std::istringstream in(bytes, std::ios_base::in | std::ios_base::binary);
    const octobatch::ColorMap read = octobatch::ColorMap::read(in);
    compare(what + ", read from OctoMap's file", ref, read);
    const std::unique_ptr<octomap::ColorOcTree> back = octomapRead<octomap::ColorOcTree>(ot(map));
    CHECK_MSG(back && *back == ref, what, ": OctoMap reads the map's file as another tree");
    const std::unique_ptr<octomap::ColorOcTree> converted = map.toColorOcTree();
    CHECK_MSG(*converted == ref && ot(*converted) == bytes, what, ": toColorOcTree differs");
    octobatch::ColorMap copy(map);
    CHECK(copy == map);
    copy.updateNode(point3d(0.05f, 0.05f, 0.05f), true);
    copy.setNodeColor(copy.coordToKey(point3d(0.05f, 0.05f, 0.05f)), 1, 2, 3);
    CHECK_MSG(copy != map && ot(map) == bytes, what, ": a copy's change reached the original");
    copy = map;
    CHECK(copy == map);
    // writeBinary: toMaxLikelihood and prune, then the .bt, as OctoMap's.
    std::ostringstream a(std::ios_base::out | std::ios_base::binary), b(std::ios_base::out | std::ios_base::binary);
    {
      maptest::QuietStderr quiet;  // writeBinary prints "done."
      ref.writeBinary(a);
      copy.writeBinary(b);
    }
    CHECK_MSG(a.str() == b.str(), what, ": writeBinary's bytes differ");
    compare(what + ", after writeBinary", ref, copy);
  }
}

/// A span of calls that OctoMap stamps with time(NULL), kept within one second where it can be:
/// `begin` waits for the next second when less of this one is left than the last span took
/// (with a margin, as time(NULL) may read a coarse clock some milliseconds late), and `straddled`
/// says whether the span crossed a second all the same. On a slow machine a span then straddles
/// only when it takes about a second itself.
class Second {
 public:
  /// Starts a span.
  void begin() {
    using namespace std::chrono;
    const double into = duration<double>(system_clock::now().time_since_epoch()).count();
    const double left = std::ceil(into) - into;
    if (left < 1.5 * last_ + 0.02) std::this_thread::sleep_for(duration<double>(left + 0.01));
    start_ = std::time(nullptr);
    began_ = steady_clock::now();
  }
  /// Ends the span: whether time(NULL) moved on since `begin`.
  bool straddled() {
    last_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - began_).count();
    return std::time(nullptr) != start_;
  }

 private:
  std::time_t start_ = 0;
  std::chrono::steady_clock::time_point began_;
  double last_ = 0;
};

void stampedScans(const Scans& s, double res, unsigned threads) {
  const octobatch::Options options = octobatch::Options().threads(threads);
  for (std::size_t v = 0; v < sizeof kInserts / sizeof kInserts[0]; ++v) {
    const Insert& how = kInserts[v];
    const std::string what = test::str("StampedMap ", s.name, " ", res, " m, ", threads, " thr, variant ", v);
    // A scan whose updates straddle a second can give other stamps, and so other pruning
    // (OcTreeStamped prunes only equal stamps): the map then starts again from a copy of
    // OctoMap's tree, and a run without a scan compared is tried again (short scans make that
    // rare).
    std::size_t compared = 0;
    Second second;
    for (int attempt = 0; attempt < 5 && compared == 0; ++attempt) {
      octomap::OcTreeStamped ref(res);
      octobatch::StampedMap map(res, options);
      for (std::size_t i = 0; i < s.clouds.size(); ++i) {
        second.begin();
        insertBoth(ref, map, s, i, how);
        if (how.lazy) {
          ref.updateInnerOccupancy();
          map.updateInnerOccupancy();
        }
        if (second.straddled()) {
          map = octobatch::StampedMap::fromOcTreeStamped(ref, options);
          continue;
        }
        compare(test::str(what, ", scan ", i), ref, map);
        CHECK(map.getLastUpdateTime() == ref.getLastUpdateTime());
        memory(what, ref, map);
        ++compared;
      }
      const std::unique_ptr<octomap::OcTreeStamped> converted = map.toOcTreeStamped();
      CHECK_MSG(octobatch::StampedMap::fromOcTreeStamped(*converted) == map, what,
                ": toOcTreeStamped and back differs (stamps included)");
      const octobatch::StampedMap copy(map);
      CHECK_MSG(copy == map, what, ": a copy differs (stamps included)");
    }
    CHECK_MSG(compared > 0, what, ": every scan straddled a second, five times");
  }
}

/// degradeOutdatedNodes on stamps set far from its threshold, from a copy of OctoMap's tree.
void degrade(const Scans& s, double res) {
  octomap::OcTreeStamped ref(res);
  {
    maptest::QuietStderr quiet;
    for (std::size_t i = 0; i < s.clouds.size(); ++i) ref.insertPointCloud(s.clouds[i], s.origins[i]);
  }
  ref.setProbHit(0.8);
  ref.setClampingThresMax(0.95);
  const unsigned now = unsigned(std::time(nullptr));
  std::size_t n = 0;
  for (octomap::OcTreeStamped::leaf_iterator it = ref.begin_leafs(); it != ref.end_leafs(); ++it, ++n)
    it->setTimestamp(n % 3 == 0 ? now - 1000 : now - 10);
  octobatch::StampedMap map = octobatch::StampedMap::fromOcTreeStamped(ref);
  compare("StampedMap::fromOcTreeStamped", ref, map);
  CHECK(map.getProbHitLog() == ref.getProbHitLog());
  CHECK(map.getClampingThresMaxLog() == ref.getClampingThresMaxLog());
  ref.degradeOutdatedNodes(100);
  map.degradeOutdatedNodes(100);
  compare("degradeOutdatedNodes(100)", ref, map);
  // integrateMissNoTime on the root: one miss, its stamp kept.
  ref.integrateMissNoTime(ref.getRoot());
  octobatch::NodeHandle root = map.getRoot();
  map.integrateMissNoTime(root);
  compare("integrateMissNoTime", ref, map);
  CHECK(map.getKind() == OB_MAP_OCTREE_STAMPED && octobatch::Map(0.1).getKind() == OB_MAP_OCTREE);
  // OcTreeStamped's .ot holds no stamps: read back, they are 0 as in OctoMap's reading.
  std::istringstream in(ot(map), std::ios_base::in | std::ios_base::binary);
  const octobatch::StampedMap read = octobatch::StampedMap::read(in);
  const std::unique_ptr<octomap::OcTreeStamped> theirs = octomapRead<octomap::OcTreeStamped>(ot(map));
  CHECK(theirs && *theirs == *read.toOcTreeStamped());
}

void deletes(octomap::ColorOcTree& ref, octobatch::ColorMap& map);

/// A stamped map's clock for the tests: the time in `*user`.
std::uint32_t fixedClock(void* user) { return *static_cast<const std::uint32_t*>(user); }

/// The injectable clock: one insert into an empty tree stamps every node with the clock's time,
/// which is OctoMap's tree with its stamps (all of one second) set to it; degradeOutdatedNodes
/// measures from the clock (one second past the threshold degrades, the threshold itself does
/// not); copies share the clock.
void clock(const octomap::Pointcloud& cloud, double res) {
  Second second;
  for (int attempt = 0; attempt < 5; ++attempt) {
    octomap::OcTreeStamped ref(res);
    octobatch::StampedMap map(res, octobatch::Options().threads(2));
    std::uint32_t t = 1234;
    map.setClock(fixedClock, &t);
    second.begin();
    {
      maptest::QuietStderr quiet;
      ref.insertPointCloud(cloud, point3d(0, 0, 0));
    }
    if (second.straddled()) continue;  // OctoMap's stamps of two seconds: try again
    map.insertPointCloud(cloud, point3d(0, 0, 0));
    for (auto it = ref.begin_tree(), end = ref.end_tree(); it != end; ++it) it->setTimestamp(1234);
    compare("StampedMap with a clock", ref, map);
    CHECK(map.getLastUpdateTime() == 1234);
    // OctoMap degrades where time(NULL) - 1234 > 100, which holds today.
    octomap::OcTreeStamped degraded(ref);
    degraded.degradeOutdatedNodes(100);
    octobatch::StampedMap copy(map);
    t = 1334;
    copy.degradeOutdatedNodes(100);
    CHECK_MSG(copy == map, "degradeOutdatedNodes(100) at 100 s degraded");
    t = 1335;
    copy.degradeOutdatedNodes(100);
    CHECK_MSG(ot(copy) == ot(degraded), "degradeOutdatedNodes(100) at 101 s differs from OctoMap's");
    CHECK(copy.getLastUpdateTime() == 1234);
    // A later insert takes the clock's new time.
    t = 2000;
    copy.updateNode(point3d(0.05f, 0.05f, 0.05f), true);
    CHECK(copy.getLastUpdateTime() == 2000 && copy.search(point3d(0.05f, 0.05f, 0.05f))->getTimestamp() == 2000);
    // Back to the system clock.
    copy.setClock(nullptr);
    copy.updateNode(point3d(0.05f, 0.05f, 0.05f), true);
    CHECK(copy.getLastUpdateTime() + 1 >= unsigned(std::time(nullptr)));
    return;
  }
  test::fail("every insert straddled a second, five times");
}

/// Calls of one kind on another, and the C ABI's checks: OB_INVALID_ARGUMENT or OB_FORMAT, the
/// map unchanged.
void kinds(const octomap::Pointcloud& cloud) {
  octobatch::Map plain(0.1);
  plain.insertPointCloud(cloud, point3d(0, 0, 0));
  const std::string before = ot(plain);
  const ob_key k = octobatch::fromOcTreeKey(plain.coordToKey(cloud[0]));
  bool found = false;
  std::uint32_t w = 0;
  CHECK(ob_map_color_node(plain.handle(), &k, 1, 2, 3, OB_COLOR_SET, &found) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_last_update_time(plain.handle(), &w) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_degrade_outdated_nodes(plain.handle(), 1) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_search_data(plain.handle(), &k, 0, &found, &w) == OB_OK && found && w == 0);
  CHECK(ob_map_search_data(plain.handle(), &k, 17, &found, &w) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_search_data(plain.handle(), nullptr, 0, &found, &w) == OB_NULL_ARGUMENT);
  std::size_t n = 1;
  CHECK(ob_map_get_data(plain.handle(), nullptr, 0, &n) == OB_OK && n == 0);
  CHECK(ob_map_set_data(plain.handle(), nullptr, 0) == OB_OK);
  octobatch::NodeHandle root = plain.getRoot();
  CHECK(ob_map_set_node_data(plain.handle(), root.c_mut(), 5) == OB_INVALID_ARGUMENT);
  CHECK(ot(plain) == before);

  octobatch::ColorMap color(0.1);
  color.insertPointCloud(cloud, point3d(0, 0, 0));
  const std::string cbefore = ot(color);
  CHECK(ob_map_color_node(color.handle(), &k, 1, 2, 3, 7, &found) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_color_node(color.handle(), nullptr, 1, 2, 3, OB_COLOR_SET, &found) == OB_NULL_ARGUMENT);
  CHECK(ob_map_last_update_time(color.handle(), &w) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_get_data(color.handle(), &w, 1, &n) == OB_INVALID_ARGUMENT && n == color.calcNumNodes());
  std::vector<std::uint32_t> words(n - 1, 0);
  CHECK(ob_map_set_data(color.handle(), words.data(), words.size()) == OB_INVALID_ARGUMENT);
  CHECK(ob_map_swap_content(color.handle(), plain.handle()) == OB_INVALID_ARGUMENT);
  CHECK(ot(color) == cbefore && ot(plain) == before);
  ob_map* m = nullptr;
  CHECK(ob_map_new_kind(0.1, nullptr, 3, &m) == OB_INVALID_ARGUMENT && m == nullptr);
  CHECK(ob_map_new_kind(-1, nullptr, OB_MAP_COLOR_OCTREE, &m) == OB_INVALID_ARGUMENT && m == nullptr);
  ob_map_kind kind = 9;
  CHECK(ob_map_get_kind(color.handle(), &kind) == OB_OK && kind == OB_MAP_COLOR_OCTREE);
  // Files of one kind read as another: OB_FORMAT.
  CHECK(statusOf([&] { octobatch::Map::readBuffer(cbefore.data(), cbefore.size()); }) == OB_FORMAT);
  CHECK(ob_map_read_kind_buffer(reinterpret_cast<const std::uint8_t*>(before.data()), before.size(), nullptr,
                                OB_MAP_OCTREE_STAMPED, &m) == OB_FORMAT &&
        m == nullptr);
  CHECK(ob_map_read_kind_buffer(reinterpret_cast<const std::uint8_t*>(cbefore.data()), cbefore.size(), nullptr, 5,
                                &m) == OB_INVALID_ARGUMENT);
  // The colour of a node handle.
  octobatch::NodeHandle croot = color.getRoot();
  color.setNodeColor(croot, 10, 20, 30);
  const octomap::ColorOcTreeNode::Color c = color.getNodeColor(croot);
  CHECK(c.r == 10 && c.g == 20 && c.b == 30);
}

void singleUpdates() {
  octomap::ColorOcTree ref(0.05);
  octobatch::ColorMap map(0.05);
  test::Rng rng(3);
  for (int i = 0; i < 3000; ++i) {
    const point3d p(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-0.2, 0.2)));
    const bool occupied = rng.chance(0.6);
    if (rng.chance(0.3)) {
      const float l = float(rng.uniform(-1, 1));
      ref.updateNode(p, l, i % 5 == 0);
      map.updateNode(p, l, i % 5 == 0);
    } else {
      ref.updateNode(double(p.x()), double(p.y()), double(p.z()), occupied);
      map.updateNode(double(p.x()), double(p.y()), double(p.z()), occupied);
    }
    const octomap::OcTreeKey k = ref.coordToKey(p);
    ref.integrateNodeColor(k, std::uint8_t(i), 9, std::uint8_t(255 - i % 256));
    map.integrateNodeColor(k, std::uint8_t(i), 9, std::uint8_t(255 - i % 256));
  }
  ref.updateInnerOccupancy();
  map.updateInnerOccupancy();
  compare("ColorMap single updates", ref, map);
  ref.prune();
  map.prune();
  compare("ColorMap single updates, pruned", ref, map);
  deletes(ref, map);
}

/// The leaves of a ColorOcTree (key, depth, log-odds, colour), less those below `gone` at
/// `depth`.
std::vector<std::string> leaves(const octomap::ColorOcTree& t, const octomap::OcTreeKey& gone, unsigned depth) {
  std::vector<std::string> out;
  for (octomap::ColorOcTree::leaf_iterator it = t.begin_leafs(); it != t.end_leafs(); ++it) {
    if (it.getDepth() >= depth && t.adjustKeyAtDepth(it.getKey(), depth) == gone) continue;
    const octomap::ColorOcTreeNode::Color c = it->getColor();
    out.push_back(test::str(test::keyStr(it.getKey()), " ", it.getDepth(), " ", it->getLogOdds(), " ", int(c.r), ",",
                            int(c.g), ",", int(c.b)));
  }
  return out;
}

/// How many children `node` of `t` has.
unsigned childCount(const octomap::ColorOcTree& t, const octomap::ColorOcTreeNode* node) {
  unsigned n = 0;
  for (unsigned i = 0; i < 8; ++i) n += t.nodeChildExists(node, i);
  return n;
}

/// deleteNode: of a leaf whose parent keeps other children, as Debian's OctoMap; of an inner node
/// (where Debian's OctoMap aborts), the node goes with everything below it.
void deletes(octomap::ColorOcTree& ref, octobatch::ColorMap& map) {
  bool leaf_done = false, inner_done = false;
  for (octomap::ColorOcTree::leaf_iterator it = ref.begin_leafs(); it != ref.end_leafs(); ++it) {
    if (it.getDepth() != 16) continue;
    const octomap::OcTreeKey k = it.getKey();
    if (!leaf_done && childCount(ref, ref.search(k, 15)) > 1) {
      const bool a = ref.deleteNode(k), b = map.deleteNode(k);
      CHECK(a == b);
      compare("ColorMap deleteNode of a leaf", ref, map);
      leaf_done = true;
      break;
    }
  }
  for (octomap::ColorOcTree::leaf_iterator it = ref.begin_leafs(); it != ref.end_leafs() && !inner_done; ++it) {
    if (it.getDepth() != 16) continue;
    const octomap::OcTreeKey k = ref.adjustKeyAtDepth(it.getKey(), 12);
    if (!ref.nodeHasChildren(ref.search(k, 12)) || childCount(ref, ref.search(k, 11)) < 2) continue;
    const std::vector<std::string> expected = leaves(ref, k, 12);
    const std::size_t before = map.size();
    CHECK(!map.deleteNode(k, 12));
    CHECK(leaves(*map.toColorOcTree(), k, 12) == expected);
    // As OctoMap's deleteNode (and octobatch::Map's): size() drops by one, the node below
    // counted no more.
    CHECK(map.size() == before - 1);
    CHECK(map.search(k, 12) == nullptr || map.search(k, 12) != ref.search(k, 12));
    inner_done = true;
  }
  CHECK(leaf_done && inner_done);
}

/// A small ColorOcTree file, for the hostile-file tests.
std::string smallColorFile() {
  octomap::ColorOcTree t(0.5);
  for (int i = 0; i < 6; ++i) {
    const point3d p(0.3f * float(i), 0.2f, -0.1f * float(i));
    t.updateNode(p, true);
    t.setNodeColor(t.coordToKey(p), std::uint8_t(40 * i), 7, 9);
  }
  t.updateInnerOccupancy();
  return ot(t);
}

void badInput(const octomap::OcTree& geb079) {
  // Other tree types and formats.
  std::ostringstream bt(std::ios_base::out | std::ios_base::binary);
  geb079.writeBinaryConst(bt);
  const std::string color = smallColorFile();
  octomap::OcTreeStamped stamped(0.5);
  stamped.updateNode(point3d(1, 1, 1), true);
  const struct {
    const char* what;
    std::string bytes;
    bool color_ok, stamped_ok;
  } files[] = {{"an OcTree .ot", ot(geb079), false, false},
               {"a .bt", bt.str(), false, false},
               {"a ColorOcTree .ot", color, true, false},
               {"an OcTreeStamped .ot", ot(stamped), false, true},
               {"nothing", "", false, false}};
  for (const auto& f : files) {
    std::istringstream a(f.bytes), b(f.bytes);
    CHECK_MSG(statusOf([&] { octobatch::ColorMap::read(a); }) == (f.color_ok ? OB_OK : OB_FORMAT),
              "ColorMap::read of ", f.what);
    CHECK_MSG(statusOf([&] { octobatch::StampedMap::read(b); }) == (f.stamped_ok ? OB_OK : OB_FORMAT),
              "StampedMap::read of ", f.what);
  }
  // Every truncation.
  for (std::size_t n = 0; n < color.size(); ++n) {
    std::istringstream s(color.substr(0, n));
    CHECK_MSG(statusOf([&] { octobatch::ColorMap::read(s); }) == OB_FORMAT, "a ColorOcTree file cut to ", n,
              " bytes");
  }
  // Seeded byte flips in the data: OB_FORMAT or a consistent map.
  const std::size_t data = color.find("data\n") + 5;
  test::Rng rng(11);
  for (int i = 0; i < 2000; ++i) {
    std::string b = color;
    for (int j = 0; j < 3; ++j) b[data + rng.below(b.size() - data)] ^= char(1u << rng.below(8));
    std::istringstream s(b);
    try {
      const octobatch::ColorMap m = octobatch::ColorMap::read(s);
      CHECK(m.size() == m.calcNumNodes());
    } catch (const octobatch::Error& e) {
      CHECK(e.status() == OB_FORMAT);
    }
  }
  // Nested below depth 16: 17 nodes with one child each, then a leaf.
  {
    std::string deep = "# Octomap OcTree file\nid ColorOcTree\nsize 18\nres 0.1\ndata\n";
    for (int d = 0; d <= 17; ++d) deep += std::string(7, '\0') + char(d < 17 ? 1 : 0);
    std::istringstream s(deep);
    CHECK(statusOf([&] { octobatch::ColorMap::read(s); }) == OB_FORMAT);
  }
  // A bad resolution, a missing file.
  {
    // A size that is not the data's reads as OctoMap reads it: the data's tree.
    std::string wrong = color;
    wrong.replace(wrong.find("size "), 5, "size 1");
    std::istringstream s(wrong);
    const octobatch::ColorMap w = octobatch::ColorMap::read(s);
    CHECK(w.size() == w.calcNumNodes() && ot(w) == color);
    std::string res = color;
    res.replace(res.find("res "), 4, "res -");
    std::istringstream r(res);
    CHECK(statusOf([&] { octobatch::ColorMap::read(r); }) == OB_FORMAT);
    CHECK(statusOf([&] { octobatch::ColorMap::read(std::string("/nonexistent/dir/x.ot")); }) == OB_IO);
    CHECK(statusOf([&] { octobatch::StampedMap::read(std::string("/nonexistent/dir/x.ot")); }) == OB_IO);
  }
  // Bad resolutions and depths.
  for (double r : {0.0, -0.1, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    CHECK_MSG(statusOf([&] { octobatch::ColorMap m(r); }) == OB_INVALID_ARGUMENT, "ColorMap(", r, ")");
    CHECK_MSG(statusOf([&] { octobatch::StampedMap m(r); }) == OB_INVALID_ARGUMENT, "StampedMap(", r, ")");
  }
  std::istringstream s(color);
  octobatch::ColorMap m = octobatch::ColorMap::read(s);
  const octomap::OcTreeKey k = m.coordToKey(point3d(0.3f, 0.2f, -0.1f));
  CHECK(statusOf([&] { m.search(k, 17); }) == OB_INVALID_ARGUMENT);
  CHECK(statusOf([&] { m.deleteNode(k, 17); }) == OB_INVALID_ARGUMENT);
  CHECK(m.search(k, 16) != nullptr && ot(m) == color);
  // No node at a key: nullptr and no change.
  const octomap::OcTreeKey none = m.coordToKey(point3d(-3, -3, -3));
  CHECK(m.setNodeColor(none, 1, 2, 3) == nullptr && m.averageNodeColor(none, 1, 2, 3) == nullptr &&
        m.integrateNodeColor(none, 1, 2, 3) == nullptr && ot(m) == color);
  // An empty map writes and reads as OctoMap's empty tree.
  octobatch::StampedMap empty(0.2);
  CHECK(empty.getLastUpdateTime() == 0 && ot(empty) == ot(octomap::OcTreeStamped(0.2)));
  std::istringstream e(ot(empty));
  CHECK(octobatch::StampedMap::read(e).size() == 0);
}

}  // namespace

int main() {
  test::Stopwatch w;
  test::QuietCerr quiet;
  singleUpdates();
  if (test::haveData({"scan.dat.bz2", "geb079.bt"}, "scan.dat and the corridor")) {
    octomap::Pointcloud scan;
    octomap::OcTree geb079(0.1);
    if (test::loadScanDat(scan) && geb079.readBinary(test::dataPath("geb079.bt"))) {
      const std::size_t step = test::light() ? 16 : 4;
      Scans dat{"scan.dat", {test::subsample(scan, step)}, {point3d(0, 0, 0)}};
      // The same points as four short scans, for the stamps (see stampedScans).
      Scans quarters{"scan.dat in quarters", {}, {}};
      for (std::size_t k = 0; k < 4; ++k) {
        quarters.clouds.push_back(test::subsample(scan, 4 * step, k * step));
        quarters.origins.push_back(point3d(0, 0, 0));
      }
      Scans corridor{"corridor", {}, {}};
      const octomap::Pointcloud pattern = test::subsample(scan, test::light() ? 64 : 16);
      for (int i = 0; i < (test::light() ? 3 : 6); ++i) {
        corridor.clouds.push_back(maptest::corridorScan(geb079, pattern, 3 * i));
        corridor.origins.push_back(maptest::corridorOrigin(3 * i));
      }
      // (Light mode, as under the sanitizers: 2 threads only, not 0.05 m.)
      for (unsigned threads : {1u, 2u}) {
        if (test::light() && threads == 1) continue;
        colorScans(dat, 0.1, threads);
        colorScans(corridor, 0.1, threads);
        stampedScans(quarters, 0.1, threads);
        stampedScans(corridor, 0.2, threads);
      }
      if (!test::light()) colorScans(dat, 0.05, 0);
      degrade(corridor, 0.1);
      clock(quarters.clouds[0], 0.1);
      kinds(dat.clouds[0]);
      badInput(geb079);
    } else {
      test::fail("loading the example data failed");
    }
  }
  std::printf("test_color_stamped: memoryUsage at most %.3f of OctoMap's on the trees compared\n", g_worst_memory);
  std::printf("test_color_stamped: %ld failures, %.1f s\n", test::failureCount(), w.seconds());
  return test::result();
}

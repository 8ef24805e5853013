// octobatch::Map's whole-tree and node calls against octomap::OcTree: every node of
// begin_tree(maxDepth) (key, depth, log-odds, isLeaf, size, centre), calcNumNodes,
// memoryFullGrid, operator== and the copy constructor, swapContent, setResolution,
// computeRayKeys, setNodeValue, updateNode(x, y, z), every coordToKey/coordToKeyChecked/
// adjustKeyAtDepth/keyToCoord overload, getNodeSize, inBBX/getBBXBounds/getBBXCenter, computeRay,
// getRayIntersection, getNormals, getUnknownLeafCenters, and deleteNode (pruned nodes expanded on the way, the parent's
// new log-odds, misses, points out of range) on OctoMap's sphere scan, geb079.bt and random
// updates.
//
// Debian's liboctomap is built with assertions, and its deleteNode aborts (OcTreeDataNode's
// destructor asserts `children == NULL`) whenever it deletes a node that has or had children: an
// inner node, or a parent that lost its last child. So only the deletions that Debian's OctoMap
// survives are compared here (a leaf whose parent keeps other children, or nothing found); the
// others follow OctoMap's code without the assertion and are tested in src/map/edit.rs.
#include "map_common.hpp"

#include <octomap/OcTree.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace {

using maptest::point3d;
using maptest::sameBits;

/// A seeded generator (a 64-bit LCG).
struct Random {
  std::uint64_t state;
  std::uint32_t next() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return std::uint32_t(state >> 33);
  }
  std::uint32_t below(std::uint32_t n) { return next() % n; }
};

/// One node as the iterators show it.
struct NodeRecord {
  std::uint16_t k[3];
  unsigned depth;
  float log_odds;
  bool leaf;
  double size, x, y, z;
};

std::vector<NodeRecord> octomapNodes(const octomap::OcTree& t, unsigned maxDepth) {
  std::vector<NodeRecord> v;
  for (auto it = t.begin_tree(static_cast<unsigned char>(maxDepth)), end = t.end_tree(); it != end; ++it) {
    const octomap::OcTreeKey k = it.getKey();
    v.push_back({{k[0], k[1], k[2]}, it.getDepth(), it->getLogOdds(), it.isLeaf(), it.getSize(), it.getX(),
                 it.getY(), it.getZ()});
  }
  return v;
}

std::vector<NodeRecord> mapNodes(const octobatch::Map& m, unsigned maxDepth) {
  std::vector<NodeRecord> v;
  for (const octobatch::TreeNode& n : m.treeNodes(maxDepth))
    v.push_back({{n.getKey().k[0], n.getKey().k[1], n.getKey().k[2]}, n.getDepth(), n.getLogOdds(), n.isLeaf(),
                 n.getSize(), n.getX(), n.getY(), n.getZ()});
  return v;
}

bool same(const NodeRecord& a, const NodeRecord& b) {
  return a.k[0] == b.k[0] && a.k[1] == b.k[1] && a.k[2] == b.k[2] && a.depth == b.depth &&
         sameBits(a.log_odds, b.log_odds) && a.leaf == b.leaf && sameBits(a.size, b.size) && sameBits(a.x, b.x) &&
         sameBits(a.y, b.y) && sameBits(a.z, b.z);
}

long g_nodes = 0, g_geometry = 0, g_normals = 0;  // nodes; ray cells, normals, unknown centres; normals

/// The full-tree iteration of both at `maxDepth`, node by node.
void compareNodes(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m, unsigned maxDepth) {
  const std::vector<NodeRecord> e = octomapNodes(t, maxDepth), a = mapNodes(m, maxDepth);
  g_nodes += long(a.size());
  CHECK_MSG(e.size() == a.size(), what, ": treeNodes(", maxDepth, ") has ", a.size(), " nodes, OctoMap ", e.size());
  for (size_t i = 0; i < e.size() && i < a.size(); ++i) {
    if (!same(e[i], a[i])) {
      test::fail(test::str(what, ": treeNodes(", maxDepth, ") node ", i, ": key (", a[i].k[0], ",", a[i].k[1], ",",
                           a[i].k[2], ") depth ", a[i].depth, " log-odds ", a[i].log_odds, " leaf ", a[i].leaf,
                           " | OctoMap (", e[i].k[0], ",", e[i].k[1], ",", e[i].k[2], ") depth ", e[i].depth,
                           " log-odds ", e[i].log_odds, " leaf ", e[i].leaf));
      return;
    }
  }
}

/// The counts: size, calcNumNodes, getNumLeafNodes, memoryFullGrid.
void compareCounts(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  CHECK_MSG(t.size() == m.size(), what, ": size() ", m.size(), ", OctoMap ", t.size());
  CHECK_MSG(t.calcNumNodes() == m.calcNumNodes(), what, ": calcNumNodes() ", m.calcNumNodes(), ", OctoMap ",
            t.calcNumNodes());
  CHECK_MSG(t.getNumLeafNodes() == m.getNumLeafNodes(), what, ": getNumLeafNodes() ", m.getNumLeafNodes(),
            ", OctoMap ", t.getNumLeafNodes());
  CHECK_MSG(t.memoryFullGrid() == m.memoryFullGrid(), what, ": memoryFullGrid() ", m.memoryFullGrid(), ", OctoMap ",
            t.memoryFullGrid());
}

/// keyToCoord(key) and keyToCoord(key, depth) as point3d, for keys of the tree's nodes.
void compareKeyToCoord(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  Random r{7};
  const std::vector<NodeRecord> nodes = octomapNodes(t, 0);
  for (size_t i = 0; i < 64 && !nodes.empty(); ++i) {
    const NodeRecord& n = nodes[r.below(std::uint32_t(nodes.size()))];
    const octomap::OcTreeKey key(n.k[0], n.k[1], n.k[2]);
    const point3d e = t.keyToCoord(key), a = m.keyToCoord(key);
    CHECK_MSG(e == a, what, ": keyToCoord", test::keyStr(key), " ", a, ", OctoMap ", e);
    for (unsigned depth = 0; depth <= 16; depth += 1 + r.below(4)) {
      const point3d ed = t.keyToCoord(key, depth), ad = m.keyToCoord(key, depth);
      CHECK_MSG(ed == ad, what, ": keyToCoord", test::keyStr(key), ", ", depth, ") ", ad, ", OctoMap ", ed);
    }
  }
}

/// operator== and the copy constructor: a copy equals its original (in both libraries), one
/// update makes it differ, and the copy is the same tree as OctoMap's copy with that update.
void compareCopies(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  octomap::OcTree tcopy(t);
  octobatch::Map mcopy(m);
  CHECK_MSG(tcopy == t && mcopy == m && m == mcopy, what, ": a copy differs from its original");
  CHECK_MSG(mcopy.getProbHit() == m.getProbHit() && mcopy.getClampingThresMax() == m.getClampingThresMax() &&
                mcopy.isChangeDetectionEnabled() == m.isChangeDetectionEnabled(),
            what, ": the copy's parameters differ");
  const std::vector<NodeRecord> leaves = octomapNodes(t, 0);
  if (!leaves.empty()) {
    const NodeRecord& n = leaves.back();
    const octomap::OcTreeKey key(n.k[0], n.k[1], n.k[2]);
    tcopy.updateNode(key, true);
    mcopy.updateNode(key, true);
    CHECK_MSG((tcopy == t) == (mcopy == m), what, ": after one update, operator== says ", mcopy == m, ", OctoMap ",
              tcopy == t);
    maptest::compareMap(what + ", the updated copy", tcopy, mcopy);
  }
  octobatch::Map assigned(1.0);
  assigned = m;
  CHECK_MSG(assigned == m && assigned.getResolution() == m.getResolution(), what, ": copy-assignment differs");
  octobatch::Map other(m.getResolution() * 2);
  CHECK_MSG((other == m) == (octomap::OcTree(t.getResolution() * 2) == t), what, ": another resolution");
}

/// Whether Debian's OctoMap survives deleteNode(key, depth) on `t`: the walk finds nothing to
/// delete, meets a pruned node (which it expands, leaving the target seven siblings), or ends at
/// a node without children whose parent has other children.
bool survivable(const octomap::OcTree& t, const octomap::OcTreeKey& key, unsigned depth) {
  const octomap::OcTreeNode* node = t.getRoot();
  if (!node) return true;
  if (depth == 0) depth = 16;
  const octomap::OcTreeNode* parent = nullptr;
  for (unsigned d = 0; d < depth; ++d) {
    const unsigned pos = octomap::computeChildIdx(key, int(15 - d));
    if (!t.nodeChildExists(node, pos)) return true;  // nothing found, or a pruned node expanded
    parent = node;
    node = t.getNodeChild(node, pos);
  }
  if (t.nodeHasChildren(node)) return false;
  int siblings = 0;
  for (unsigned i = 0; i < 8; ++i) siblings += t.nodeChildExists(parent, i);
  return siblings > 1;
}

/// deleteNode on both, `n` times (of those that Debian's OctoMap survives), on keys of existing nodes, keys around them and points
/// outside the key range, at various depths: the same return values and the same tree.
void compareDeletes(const std::string& what, const octomap::OcTree& original, const octobatch::Map& mapOriginal,
                    int n, std::uint64_t seed) {
  octomap::OcTree t(original);
  octobatch::Map m(mapOriginal);
  Random r{seed};
  const unsigned depths[] = {0, 16, 16, 15, 14, 12, 9, 5, 2, 1};
  maptest::QuietStderr quiet;  // OctoMap's deleteNode(point) prints for points out of range
  std::vector<NodeRecord> nodes;
  int skipped = 0;
  for (int i = 0; i < n; ++i) {
    if (i % 64 == 0) nodes = octomapNodes(t, 0);  // keys of nodes that (mostly) still exist
    const unsigned depth = depths[r.below(10)];
    bool expected = false, actual = false;
    std::string call;
    const int kind = int(r.below(8));
    if (kind == 0) {
      const point3d p(float(r.below(2000)) * 0.01f - 10.0f, float(r.below(2000)) * 0.01f - 10.0f, 1e5f);
      expected = t.deleteNode(p, depth);
      actual = m.deleteNode(p, depth);
      call = test::str("deleteNode(point ", p, ", ", depth, ")");
    } else {
      octomap::OcTreeKey key(32768, 32768, 32768);
      if (!nodes.empty()) {
        const NodeRecord& nd = nodes[r.below(std::uint32_t(nodes.size()))];
        key = octomap::OcTreeKey(nd.k[0], nd.k[1], nd.k[2]);
      }
      if (kind == 1)
        for (int a = 0; a < 3; ++a) key[a] = std::uint16_t(key[a] + int(r.below(9)) - 4);
      if (!survivable(t, key, depth)) {
        ++skipped;
        --i;
        if (skipped > 50 * n) break;
        continue;
      }
      if (kind == 2) {
        const point3d p = t.keyToCoord(key);
        expected = t.deleteNode(p, depth);
        actual = m.deleteNode(p, depth);
        call = test::str("deleteNode(", p, ", ", depth, ")");
      } else {
        expected = t.deleteNode(key, depth);
        actual = m.deleteNode(key, depth);
        call = test::str("deleteNode(", test::keyStr(key), ", ", depth, ")");
      }
    }
    CHECK_MSG(expected == actual, what, ": delete ", i, " ", call, " returned ", actual, ", OctoMap ", expected);
    if (i % 16 == 15) compareCounts(test::str(what, ", after ", i + 1, " deletes"), t, m);
    if (i == n / 2) compareNodes(test::str(what, ", after ", i + 1, " deletes"), t, m, 0);
  }
  maptest::compareMap(what + ", after the deletes", t, m);
  CHECK_MSG(skipped <= 50 * n, what, ": too few deletions that OctoMap survives");
  std::printf("%s: %d deletions compared (%d that Debian's OctoMap would not survive left out)\n", what.c_str(), n,
              skipped);
}

/// swapContent, setResolution and computeRayKeys as OctoMap's.
void compareContentCalls(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  octomap::OcTree ta(t), tb(t.getResolution() * 2);
  octobatch::Map ma(m), mb(m.getResolution() * 2);
  const octomap::OcTreeKey key(32768, 32768, 32768);
  tb.updateNode(key, false);
  mb.updateNode(key, false);
  ta.swapContent(tb);
  ma.swapContent(mb);
  maptest::compareMap(what + ", swapContent (a)", ta, ma);
  maptest::compareMap(what + ", swapContent (b)", tb, mb);
  ma.swapContent(ma);
  maptest::compareMap(what + ", swapContent with itself", ta, ma);
  tb.setResolution(0.3);
  mb.setResolution(0.3);
  maptest::compareMap(what + ", setResolution", tb, mb);
  compareNodes(what + ", setResolution", tb, mb, 0);
  Random r{5};
  for (int i = 0; i < 200; ++i) {
    const point3d a(float(r.below(4000)) * 0.01f - 20, float(r.below(4000)) * 0.01f - 20, float(r.below(400)) * 0.01f);
    const point3d b(float(r.below(4000)) * 0.01f - 20, float(r.below(4000)) * 0.01f - 20, float(r.below(400)) * 0.01f);
    octomap::KeyRay expected;
    octobatch::KeyRay actual;
    const bool e = t.computeRayKeys(a, b, expected), got = m.computeRayKeys(a, b, actual);
    CHECK_MSG(e == got && std::size_t(expected.size()) == actual.keys().size(), what, ": computeRayKeys ", a, " -> ", b);
    std::size_t j = 0;
    for (auto it = expected.begin(); it != expected.end() && j < actual.keys().size(); ++it, ++j) {
      const octobatch::Key& k = actual.keys()[j];
      if ((*it)[0] != k.k[0] || (*it)[1] != k.k[1] || (*it)[2] != k.k[2]) {
        test::fail(test::str(what, ": computeRayKeys ", a, " -> ", b, " key ", j, " differs"));
        break;
      }
    }
  }
}

/// setNodeValue (values beyond the clamping bounds too, lazy and not, with change detection) and
/// updateNode(x, y, z, ...) on copies of both.
void compareSetNodeValue(const std::string& what, const octomap::OcTree& original, const octobatch::Map& mapOriginal) {
  for (bool lazy : {false, true}) {
    octomap::OcTree t(original);
    octobatch::Map m(mapOriginal);
    t.enableChangeDetection(true);
    m.enableChangeDetection(true);
    t.resetChangeDetection();
    m.resetChangeDetection();
    Random r{lazy ? 17u : 19u};
    const std::vector<NodeRecord> nodes = octomapNodes(t, 0);
    for (int i = 0; i < 300; ++i) {
      octomap::OcTreeKey key(std::uint16_t(32700 + r.below(140)), std::uint16_t(32700 + r.below(140)),
                             std::uint16_t(32750 + r.below(40)));
      if (!nodes.empty() && r.below(2)) {
        const NodeRecord& n = nodes[r.below(std::uint32_t(nodes.size()))];
        key = octomap::OcTreeKey(n.k[0], n.k[1], n.k[2]);
      }
      const float value = float(int(r.below(200)) - 100) * 0.05f;  // -5 .. 5, beyond the bounds
      const int kind = int(r.below(3));
      if (kind == 0) {
        const octomap::OcTreeNode* n = t.setNodeValue(key, value, lazy);
        const float v = m.setNodeValue(key, value, lazy);
        CHECK_MSG(n && sameBits(n->getLogOdds(), v), what, ": setNodeValue", test::keyStr(key), " gave ", v);
      } else if (kind == 1) {
        const point3d p = t.keyToCoord(key);
        CHECK_MSG((t.setNodeValue(p, value, lazy) != nullptr) == m.setNodeValue(p, value, lazy), what,
                  ": setNodeValue(point)");
      } else {
        const point3d p = t.keyToCoord(key);
        const bool occupied = r.below(2);
        CHECK_MSG((t.updateNode(double(p.x()), double(p.y()), double(p.z()), occupied, lazy) != nullptr) ==
                      m.updateNode(double(p.x()), double(p.y()), double(p.z()), occupied, lazy),
                  what, ": updateNode(x, y, z)");
      }
    }
    const std::string at = what + (lazy ? ", setNodeValue (lazy)" : ", setNodeValue");
    CHECK_MSG(t.numChangesDetected() == m.numChangesDetected(), at, ": ", m.numChangesDetected(),
              " changed keys, OctoMap ", t.numChangesDetected());
    if (lazy) {
      t.updateInnerOccupancy();
      m.updateInnerOccupancy();
    }
    maptest::compareMap(at, t, m);
  }
}

/// The key and coordinate conversions of every overload, getNodeSize, and the bounding box's
/// inBBX, getBBXBounds and getBBXCenter.
void compareConversions(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  Random r{23};
  for (int i = 0; i < 2000; ++i) {
    // Coordinates within and beyond the key range (|c| stays far below what overflows an int).
    const double range = r.below(4) == 0 ? 1e5 : 4000 * t.getResolution();
    const double x = (double(r.next()) / 4294967296.0 * 2 - 1) * range, y = -x * 0.7, z = x * 0.3 + 0.01;
    const unsigned depth = r.below(17);
    octomap::key_type ek = 0;
    std::uint16_t ak = 0;
    const bool e1 = t.coordToKeyChecked(x, ek), a1 = m.coordToKeyChecked(x, ak);
    CHECK_MSG(e1 == a1 && (!e1 || ek == ak), what, ": coordToKeyChecked(", x, ")");
    const bool e2 = t.coordToKeyChecked(x, depth, ek), a2 = m.coordToKeyChecked(x, depth, ak);
    CHECK_MSG(e2 == a2 && (!e2 || ek == ak), what, ": coordToKeyChecked(", x, ", ", depth, ")");
    octomap::OcTreeKey ekey, akey;
    const bool e3 = t.coordToKeyChecked(x, y, z, ekey), a3 = m.coordToKeyChecked(x, y, z, akey);
    CHECK_MSG(e3 == a3 && (!e3 || ekey == akey), what, ": coordToKeyChecked(x, y, z)");
    const bool e4 = t.coordToKeyChecked(x, y, z, depth, ekey), a4 = m.coordToKeyChecked(x, y, z, depth, akey);
    CHECK_MSG(e4 == a4 && (!e4 || ekey == akey), what, ": coordToKeyChecked(x, y, z, ", depth, ")");
    const point3d p(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    const bool e5 = t.coordToKeyChecked(p, depth, ekey), a5 = m.coordToKeyChecked(p, depth, akey);
    CHECK_MSG(e5 == a5 && (!e5 || ekey == akey), what, ": coordToKeyChecked(point, ", depth, ")");
    // OctoMap's coordToKey(c, depth) shifts a negative int left (undefined behaviour, which
    // UBSan reports), so the depth forms are compared on coordinates >= 0.
    const double ax = std::fabs(x);
    const point3d ap(std::fabs(p.x()), std::fabs(p.y()), std::fabs(p.z()));
    CHECK_MSG(t.coordToKey(x) == m.coordToKey(x) && t.coordToKey(ax, depth) == m.coordToKey(ax, depth), what,
              ": coordToKey(", x, ", ", depth, ")");
    CHECK_MSG(t.coordToKey(p) == m.coordToKey(p) && t.coordToKey(ap, depth) == m.coordToKey(ap, depth), what,
              ": coordToKey(point, ", depth, ")");
    const octomap::OcTreeKey raw(std::uint16_t(r.next()), std::uint16_t(r.next()), std::uint16_t(r.next()));
    CHECK_MSG(t.adjustKeyAtDepth(raw, depth) == octobatch::Map::adjustKeyAtDepth(raw, depth), what,
              ": adjustKeyAtDepth(", test::keyStr(raw), ", ", depth, ")");
    CHECK_MSG(sameBits(t.keyToCoord(raw[0]), m.keyToCoord(raw[0])) &&
                  sameBits(t.keyToCoord(raw[1], depth), m.keyToCoord(raw[1], depth)),
              what, ": keyToCoord(", raw[0], ", ", depth, ")");
  }
  for (unsigned d = 0; d <= 16; ++d)
    CHECK_MSG(sameBits(t.getNodeSize(d), m.getNodeSize(d)), what, ": getNodeSize(", d, ")");
  octomap::OcTree tb(t.getResolution());
  octobatch::Map mb(t.getResolution());
  point3d lo(-1.05f, -0.2f, 0.3f), hi(2.0f, 0.9f, 1.25f);
  tb.setBBXMin(lo);
  tb.setBBXMax(hi);
  mb.setBBXMin(lo);
  mb.setBBXMax(hi);
  CHECK_MSG(tb.getBBXBounds() == mb.getBBXBounds() && tb.getBBXCenter() == mb.getBBXCenter(), what,
            ": getBBXBounds/getBBXCenter");
  for (int i = 0; i < 500; ++i) {
    const point3d q(float(r.below(400)) * 0.01f - 1.5f, float(r.below(200)) * 0.01f - 0.5f, float(r.below(200)) * 0.01f);
    octomap::OcTreeKey key;
    CHECK_MSG(tb.inBBX(q) == mb.inBBX(q), what, ": inBBX(", q, ")");
    if (tb.coordToKeyChecked(q, key)) CHECK_MSG(tb.inBBX(key) == mb.inBBX(key), what, ": inBBX(key)");
  }
  std::size_t occupied = 0, expected = 0;
  for (const octobatch::TreeNode& n : m.treeNodes()) occupied += m.isNodeOccupied(n) + m.isNodeAtThreshold(n);
  for (auto it = t.begin_tree(), end = t.end_tree(); it != end; ++it)
    expected += t.isNodeOccupied(*it) + t.isNodeAtThreshold(*it);
  CHECK_MSG(occupied == expected, what, ": isNodeOccupied/isNodeAtThreshold over treeNodes");
}

bool samePoint(const point3d& a, const point3d& b) {
  return sameBits(a.x(), b.x()) && sameBits(a.y(), b.y()) && sameBits(a.z(), b.z());
}

/// computeRay, getRayIntersection, getNormals and getUnknownLeafCenters, bit for bit.
void compareGeometry(const std::string& what, const octomap::OcTree& t, const octobatch::Map& m) {
  Random r{29};
  const std::vector<NodeRecord> nodes = octomapNodes(t, 0);
  auto somewhere = [&](float spread) {
    return point3d(float(int(r.below(2000)) - 1000) * spread, float(int(r.below(2000)) - 1000) * spread,
                   float(int(r.below(400)) - 200) * spread);
  };
  maptest::QuietStderr quiet;  // getNormals warns of points out of range
  for (int i = 0; i < 300; ++i) {
    const point3d a = somewhere(0.01f), b = somewhere(0.01f);
    std::vector<point3d> er, ar;
    octomap::OcTree& tt = const_cast<octomap::OcTree&>(t);  // computeRay is not const in OctoMap
    const bool e = tt.computeRay(a, b, er), got = m.computeRay(a, b, ar);
    bool same = e == got && er.size() == ar.size();
    for (size_t j = 0; same && j < er.size(); ++j) same = samePoint(er[j], ar[j]);
    CHECK_MSG(same, what, ": computeRay ", a, " -> ", b);
    g_geometry += long(er.size());

    const point3d center = t.keyToCoord(t.coordToKey(somewhere(0.002f)));
    point3d direction = (center - a);
    if (r.below(4) == 0) direction.x() = 0;  // a face parallel to the ray
    point3d ei(7, 7, 7), ai(7, 7, 7);
    const double delta = r.below(2) ? 0.0 : 1e-3;
    const bool eh = t.getRayIntersection(a, direction, center, ei, delta);
    const bool ah = m.getRayIntersection(a, direction, center, ai, delta);
    CHECK_MSG(eh == ah && samePoint(ei, ai), what, ": getRayIntersection ", a, " along ", direction, " at ", center,
              ": ", ai, ", OctoMap ", ei);

    point3d q = somewhere(0.01f);
    if (!nodes.empty() && r.below(2)) {
      const NodeRecord& n = nodes[r.below(std::uint32_t(nodes.size()))];
      q = t.keyToCoord(octomap::OcTreeKey(n.k[0], n.k[1], n.k[2]));
    }
    if (i % 50 == 0) q = point3d(1e6f, 0, 0);
    for (bool unknown : {true, false}) {
      std::vector<point3d> en, an;
      const bool en_ok = t.getNormals(q, en, unknown), an_ok = m.getNormals(q, an, unknown);
      bool sameN = en_ok == an_ok && en.size() == an.size();
      for (size_t j = 0; sameN && j < en.size(); ++j) sameN = samePoint(en[j], an[j]);
      g_geometry += long(en.size());
      g_normals += long(en.size());
      CHECK_MSG(sameN, what, ": getNormals(", q, ", ", unknown, "): ", an.size(), " normals, OctoMap ", en.size());
    }
  }
  for (unsigned depth : {0u, 16u, 15u, 13u}) {
    // (Above depth 16 OctoMap's coordToKey(point, depth) needs coordinates >= 0, see above.)
    point3d lo = somewhere(0.004f);
    if (depth == 15 || depth == 13) lo = point3d(std::fabs(lo.x()), std::fabs(lo.y()), std::fabs(lo.z()));
    const point3d hi = lo + point3d(1.2f, 0.9f, 0.5f);
    octomap::point3d_list e, a;
    t.getUnknownLeafCenters(e, lo, hi, depth);
    m.getUnknownLeafCenters(a, lo, hi, depth);
    bool same = e.size() == a.size();
    for (auto i = e.begin(), j = a.begin(); same && i != e.end(); ++i, ++j) same = samePoint(*i, *j);
    g_geometry += long(e.size());
    CHECK_MSG(same, what, ": getUnknownLeafCenters(", lo, ", ", hi, ", ", depth, "): ", a.size(), " centres, OctoMap ",
              e.size());
  }
}

/// Every check on one pair of equal trees.
void checkAll(const std::string& what, octomap::OcTree& t, octobatch::Map& m, int deletes) {
  maptest::compareMap(what, t, m);
  for (unsigned maxDepth : {0u, 16u, 15u, 12u, 9u, 3u, 1u}) compareNodes(what, t, m, maxDepth);
  compareCounts(what, t, m);
  compareKeyToCoord(what, t, m);
  compareCopies(what, t, m);
  compareContentCalls(what, t, m);
  compareSetNodeValue(what, t, m);
  compareConversions(what, t, m);
  compareGeometry(what, t, m);
  compareDeletes(what, t, m, deletes, 11);
}

/// A tree of random updates in a small cube, some of them pruned away, with other parameters.
void randomUpdates() {
  octomap::OcTree t(0.05);
  octobatch::Map m(0.05);
  for (double p : {0.8, 0.75}) {
    t.setProbHit(p);
    m.setProbHit(p);
  }
  t.enableChangeDetection(true);
  m.enableChangeDetection(true);
  Random r{3};
  for (int i = 0; i < 20000; ++i) {
    const octomap::OcTreeKey key(std::uint16_t(32760 + r.below(24)), std::uint16_t(32760 + r.below(24)),
                                 std::uint16_t(32764 + r.below(8)));
    const bool occupied = r.below(3) == 0;
    t.updateNode(key, occupied);
    m.updateNode(key, occupied);
  }
  t.prune();
  m.prune();
  checkAll("random updates", t, m, 400);
}

/// Small cases: an empty map, a miss, a pruned region expanded by a deletion, and a depth out of
/// range.
void smallCases() {
  const std::string what = "small cases";
  octomap::OcTree t(0.1);
  octobatch::Map m(0.1);
  CHECK_MSG(t.deleteNode(octomap::OcTreeKey(1, 2, 3)) == m.deleteNode(octobatch::Key{{1, 2, 3}}), what,
            ": deleteNode on an empty map");
  // A block of 4 x 4 x 4 cells, pruned to one node at depth 14, and one cell more.
  for (std::uint16_t x = 0; x < 4; ++x)
    for (std::uint16_t y = 0; y < 4; ++y)
      for (std::uint16_t z = 0; z < 4; ++z) {
        const octomap::OcTreeKey key(std::uint16_t(40000 + x), std::uint16_t(30000 + y), std::uint16_t(32768 + z));
        t.updateNode(key, true);
        m.updateNode(key, true);
      }
  t.updateNode(octomap::OcTreeKey(40010, 30000, 32768), false);
  m.updateNode(octomap::OcTreeKey(40010, 30000, 32768), false);
  t.prune();
  m.prune();
  compareCounts(what + ", pruned", t, m);
  for (const octomap::OcTreeKey& key : {octomap::OcTreeKey(40001, 30002, 32769), octomap::OcTreeKey(40003, 30003, 32771),
                                        octomap::OcTreeKey(50000, 50000, 50000)}) {
    const bool e = t.deleteNode(key), a = m.deleteNode(key);
    CHECK_MSG(e == a, what, ": deleteNode", test::keyStr(key), " returned ", a, ", OctoMap ", e);
    compareCounts(what, t, m);
    compareNodes(what, t, m, 0);
  }
  maptest::compareMap(what, t, m);
  bool threw = false;
  try {
    m.deleteNode(octomap::OcTreeKey(40001, 30002, 32769), 17);
  } catch (const octobatch::Error& err) {
    threw = err.status() == OB_INVALID_ARGUMENT;
  }
  CHECK_MSG(threw, what, ": deleteNode at depth 17 must fail with OB_INVALID_ARGUMENT");
}

}  // namespace

int main() {
  test::Stopwatch w;
  smallCases();
  randomUpdates();
  {
    octomap::OcTree t(0.1);
    octobatch::Map m(0.1);
    const octomap::Pointcloud cloud = maptest::sphereCloud(point3d(0, 0, 0));
    t.insertPointCloud(cloud, point3d(0, 0, 0));
    m.insertPointCloud(cloud, point3d(0, 0, 0));
    checkAll("OctoMap's sphere scan", t, m, test::light() ? 64 : 256);
  }
  if (test::haveData({"geb079.bt"})) {
    octomap::OcTree t(0.1);
    octobatch::Map m(0.1);
    if (!t.readBinary(test::dataPath("geb079.bt"))) {
      test::fail("reading geb079.bt failed");
      return test::result();
    }
    m.readBinary(test::dataPath("geb079.bt"));
    checkAll("geb079.bt", t, m, test::light() ? 32 : 128);
  }
  std::printf("test_map_tree: %ld nodes and %ld points of the geometry calls (%ld normals) compared, %ld failures, %.1f s\n",
              g_nodes, g_geometry, g_normals, test::failureCount(), w.seconds());
  return test::result();
}

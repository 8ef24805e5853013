// octobatch::Map's node handles against octomap::OcTree's node pointers: getRoot, nodeHasChildren,
// nodeChildExists, getNodeChild, isNodeCollapsible, isNodeOccupied, isNodeAtThreshold on every
// node of built trees (the handles' keys and depths against begin_tree's), and seeded random
// sequences of createNodeChild, deleteNodeChild, expandNode, pruneNode, setLogOdds,
// updateNodeLogOdds, integrateHit, integrateMiss, nodeToMaxLikelihood, updateOccupancyChildren,
// updateNode and prune applied to both, the trees compared (size, leaves, .ot and .bt bytes).
// Then misuse: stale, foreign and empty handles, missing or existing children, depth 16, child
// index 8: Error with OB_INVALID_ARGUMENT, and the map unchanged.
//
// Debian's liboctomap asserts in deleteNodeChild of a child that has children (its destructor
// asserts `children == NULL`), so the random sequences delete leaf children only.
#include "map_common.hpp"

#include <octomap/OcTree.h>

#include <cfloat>
#include <string>
#include <utility>
#include <vector>

namespace {

using maptest::point3d;
using maptest::sameBits;
using octobatch::NodeHandle;
using octomap::OcTree;
using octomap::OcTreeNode;

long g_nodes = 0, g_ops = 0, g_misuse = 0;

/// Walks both trees from the root, depth first, children 0 to 7, comparing every node; appends
/// the handles' keys and depths to `seq`.
void walk(const std::string& what, const OcTree& t, const OcTreeNode* n, const octobatch::Map& m, const NodeHandle& h,
          std::vector<std::pair<octobatch::Key, unsigned>>& seq, long& bad) {
  ++g_nodes;
  seq.push_back(std::make_pair(h.getKey(), h.getDepth()));
  const octobatch::TreeNode node = m.node(h);
  const bool children = t.nodeHasChildren(n);
  if (!sameBits(node.getLogOdds(), n->getLogOdds()) || m.nodeHasChildren(h) != children ||
      node.isLeaf() == children || m.isNodeCollapsible(h) != t.isNodeCollapsible(n) ||
      m.isNodeOccupied(h) != t.isNodeOccupied(n) || m.isNodeAtThreshold(h) != t.isNodeAtThreshold(n)) {
    if (++bad <= 3)
      test::fail(test::str(what, ": node ", test::keyStr(h.getKey()), " at depth ", h.getDepth(), " log-odds ",
                           node.getLogOdds(), " children ", m.nodeHasChildren(h), " | OctoMap ", n->getLogOdds(),
                           " children ", children));
    return;
  }
  for (unsigned i = 0; i < 8; ++i) {
    const bool exists = t.nodeChildExists(n, i);
    if (m.nodeChildExists(h, i) != exists) {
      if (++bad <= 3) test::fail(test::str(what, ": nodeChildExists(", i, ") differs at depth ", h.getDepth()));
      return;
    }
    if (exists) walk(what, t, t.getNodeChild(n, i), m, m.getNodeChild(h, i), seq, bad);
  }
}

/// The walk through the handles against OctoMap's pointers, and its order against begin_tree.
void compareWalk(const std::string& what, const OcTree& t, const octobatch::Map& m) {
  CHECK_MSG(bool(m.getRoot()) == (t.getRoot() != nullptr), what, ": getRoot() differs");
  if (!t.getRoot() || !m.getRoot()) return;
  std::vector<std::pair<octobatch::Key, unsigned>> seq;
  long bad = 0;
  walk(what, t, t.getRoot(), m, m.getRoot(), seq, bad);
  size_t i = 0;
  for (auto it = t.begin_tree(), end = t.end_tree(); it != end && bad == 0; ++it, ++i) {
    const octomap::OcTreeKey k = it.getKey();
    if (i >= seq.size() || seq[i].second != it.getDepth() || seq[i].first.k[0] != k[0] ||
        seq[i].first.k[1] != k[1] || seq[i].first.k[2] != k[2]) {
      test::fail(test::str(what, ": handle ", i, " of the walk is not begin_tree's node (depth ", it.getDepth(), ")"));
      return;
    }
  }
  CHECK_MSG(bad != 0 || i == seq.size(), what, ": the walk has ", seq.size(), " nodes, begin_tree ", i);
}

/// A node chosen in both trees by the same random descent towards a random depth.
struct Pick {
  OcTreeNode* node;
  NodeHandle handle;
  unsigned depth;
};

Pick pick(test::Rng& r, OcTree& t, octobatch::Map& m) {
  Pick p{t.getRoot(), m.getRoot(), 0};
  const unsigned target = unsigned(r.below(17));
  while (p.depth < target && t.nodeHasChildren(p.node)) {
    std::vector<unsigned> idx;
    for (unsigned i = 0; i < 8; ++i)
      if (t.nodeChildExists(p.node, i)) idx.push_back(i);
    const unsigned i = idx[r.below(idx.size())];
    p.node = t.getNodeChild(p.node, i);
    p.handle = m.getNodeChild(p.handle, i);
    ++p.depth;
  }
  return p;
}

/// A child index of `n` that exists (`exists`) or not, with no children of its own when
/// `leaf`; 8 when there is none.
unsigned childIndex(test::Rng& r, const OcTree& t, const OcTreeNode* n, bool exists, bool leaf) {
  std::vector<unsigned> idx;
  for (unsigned i = 0; i < 8; ++i) {
    const bool e = t.nodeChildExists(n, i);
    if (e == exists && (!e || !leaf || !t.nodeHasChildren(t.getNodeChild(n, i)))) idx.push_back(i);
  }
  return idx.empty() ? 8 : idx[r.below(idx.size())];
}

/// `steps` random edits on both trees, compared after each and in full every `every` steps.
void randomEdits(const std::string& what, OcTree& t, octobatch::Map& m, std::uint64_t seed, int steps, int every) {
  test::Rng r(seed);
  for (int s = 0; s < steps && test::failureCount() == 0; ++s) {
    if (!t.getRoot()) {
      const octomap::OcTreeKey k(32768, 32768, 32768);
      t.updateNode(k, true);
      m.updateNode(k, true);
    }
    Pick p = pick(r, t, m);
    const std::string at = test::str(what, " step ", s, " (depth ", p.depth, ")");
    const float value = float(r.uniform(-4.0, 4.0));
    const unsigned op = unsigned(r.below(12));
    bool sameNode = op != 10 && op != 11;  // the picked node's value is compared afterwards
    ++g_ops;
    switch (op) {
      case 0: {  // createNodeChild
        const unsigned i = childIndex(r, t, p.node, false, false);
        if (p.depth == 16 || i == 8) break;
        OcTreeNode* c = t.createNodeChild(p.node, i);
        const NodeHandle h = m.createNodeChild(p.handle, i);
        CHECK_MSG(sameBits(m.node(h).getLogOdds(), c->getLogOdds()), at, ": the new child's log-odds");
        CHECK_MSG(m.nodeChildExists(p.handle, i), at, ": the refreshed handle sees its new child");
        if (r.chance(0.5)) {  // (the parent's handle goes stale)
          c->setLogOdds(value);
          NodeHandle hc = h;
          m.setNodeLogOdds(hc, value);
          CHECK_MSG(sameBits(m.node(hc).getLogOdds(), c->getLogOdds()), at, ": the new child's new log-odds");
          sameNode = false;
        }
        break;
      }
      case 1: {  // deleteNodeChild of a leaf child (Debian's OctoMap asserts on others)
        const unsigned i = childIndex(r, t, p.node, true, true);
        if (i == 8) break;
        t.deleteNodeChild(p.node, i);
        m.deleteNodeChild(p.handle, i);
        CHECK_MSG(m.nodeHasChildren(p.handle) == t.nodeHasChildren(p.node), at, ": nodeHasChildren after the delete");
        break;
      }
      case 2:  // expandNode
        if (p.depth == 16 || t.nodeHasChildren(p.node)) break;
        t.expandNode(p.node);
        m.expandNode(p.handle);
        break;
      case 3: {  // pruneNode
        const bool a = t.pruneNode(p.node), b = m.pruneNode(p.handle);
        CHECK_MSG(a == b, at, ": pruneNode gave ", b, ", OctoMap ", a);
        break;
      }
      case 4:
        p.node->setLogOdds(value);
        m.setNodeLogOdds(p.handle, value);
        break;
      case 5:
        t.updateNodeLogOdds(p.node, value / 2);
        m.updateNodeLogOdds(p.handle, value / 2);
        break;
      case 6:
        t.integrateHit(p.node);
        m.integrateHit(p.handle);
        break;
      case 7:
        t.integrateMiss(p.node);
        m.integrateMiss(p.handle);
        break;
      case 8:
        t.nodeToMaxLikelihood(p.node);
        m.nodeToMaxLikelihood(p.handle);
        break;
      case 9:
        if (!t.nodeHasChildren(p.node)) break;
        p.node->updateOccupancyChildren();
        m.updateOccupancyChildren(p.handle);
        break;
      case 10: {  // a key update beside the handles
        const octomap::OcTreeKey k(std::uint16_t(32760 + r.below(16)), std::uint16_t(32760 + r.below(16)),
                                   std::uint16_t(32760 + r.below(16)));
        const bool occupied = r.chance(0.5);
        t.updateNode(k, occupied);
        m.updateNode(k, occupied);
        break;
      }
      default:
        if (r.chance(0.2)) {
          t.prune();
          m.prune();
        }
    }
    if (sameNode)
      CHECK_MSG(sameBits(m.node(p.handle).getLogOdds(), p.node->getLogOdds()), at, ": op ", op, " log-odds ",
                m.node(p.handle).getLogOdds(), ", OctoMap ", p.node->getLogOdds());
    CHECK_MSG(m.size() == t.size(), at, ": op ", op, " size() ", m.size(), ", OctoMap ", t.size());
    if ((s + 1) % every == 0 || s + 1 == steps) {
      compareWalk(at, t, m);
      maptest::compareMap(at, t, m);
    }
  }
}

/// A call that must throw Error with OB_INVALID_ARGUMENT and leave the map as it was.
template <class F>
void expectInvalid(const std::string& what, octobatch::Map& m, F&& f) {
  ++g_misuse;
  const std::string before = m.writeToBuffer().str();
  const std::size_t size = m.size();
  bool threw = false;
  try {
    f();
  } catch (const octobatch::Error& e) {
    threw = e.status() == OB_INVALID_ARGUMENT;
  }
  CHECK_MSG(threw, what, ": expected Error with OB_INVALID_ARGUMENT");
  CHECK_MSG(m.size() == size && m.writeToBuffer().str() == before, what, ": the map changed");
}

void misuse() {
  octobatch::Map m(0.1);
  CHECK_MSG(!m.getRoot(), "getRoot() of an empty map is empty");
  expectInvalid("an empty handle", m, [&] { m.node(NodeHandle()); });
  m.updateNode(octomap::OcTreeKey(32768, 32768, 32768), true);
  NodeHandle root = m.getRoot();
  CHECK(bool(root));
  expectInvalid("child index 8", m, [&] { m.nodeChildExists(root, 8); });
  expectInvalid("createNodeChild(root, 8)", m, [&] { m.createNodeChild(root, 8); });
  unsigned missing = 0;
  while (m.nodeChildExists(root, missing)) ++missing;
  expectInvalid("getNodeChild of a missing child", m, [&] { m.getNodeChild(root, missing); });
  expectInvalid("deleteNodeChild of a missing child", m, [&] { m.deleteNodeChild(root, missing); });
  unsigned present = 0;
  while (!m.nodeChildExists(root, present)) ++present;
  expectInvalid("createNodeChild of an existing child", m, [&] { m.createNodeChild(root, present); });
  expectInvalid("expandNode of a node with children", m, [&] { m.expandNode(root); });
  // The handle changed through stays valid, the others go stale.
  NodeHandle child = m.createNodeChild(root, missing);
  CHECK_MSG(m.nodeChildExists(root, missing), "the refreshed root sees its new child");
  NodeHandle staleRoot = root;
  m.expandNode(child);
  expectInvalid("a stale handle after expandNode", m, [&] { m.nodeHasChildren(staleRoot); });
  expectInvalid("a stale handle's expandNode", m, [&] { m.pruneNode(staleRoot); });
  CHECK_MSG(m.isNodeCollapsible(child), "the expanded child is collapsible");
  NodeHandle beforeUpdate = m.getRoot();
  m.updateNode(octomap::OcTreeKey(1, 2, 3), false);
  expectInvalid("a stale handle after updateNode", m, [&] { m.node(beforeUpdate); });
  NodeHandle beforeInsert = m.getRoot();
  octomap::Pointcloud cloud;
  cloud.push_back(1.0f, 0.5f, 0.2f);
  m.insertPointCloud(cloud, point3d(0, 0, 0));
  expectInvalid("a stale handle after insertPointCloud", m, [&] { m.setNodeLogOdds(beforeInsert, 1.0f); });
  // Another map's handle, a copy's included.
  octobatch::Map copy(m);
  NodeHandle mine = m.getRoot(), theirs = copy.getRoot();
  CHECK_MSG(m.node(mine).getLogOdds() == copy.node(theirs).getLogOdds(), "a copy's root");
  expectInvalid("a copy's handle", m, [&] { m.integrateHit(theirs); });
  expectInvalid("a handle used on a copy", copy, [&] { copy.expandNode(mine); });
  // Depth 16: no children.
  NodeHandle h = m.getRoot();
  while (h.getDepth() < 16) {  // down the path of a cell, past the pruned nodes
    unsigned i = 0;
    while (!m.nodeChildExists(h, i) || (h.getDepth() < 15 && !m.nodeHasChildren(m.getNodeChild(h, i)))) ++i;
    h = m.getNodeChild(h, i);
  }
  expectInvalid("expandNode at depth 16", m, [&] { m.expandNode(h); });
  expectInvalid("createNodeChild at depth 16", m, [&] { m.createNodeChild(h, 0); });
  CHECK_MSG(!m.nodeHasChildren(h) && !m.nodeChildExists(h, 0), "a depth-16 node has no children");
  // A child that lost its last child is a leaf again, as OctoMap's node is.
  NodeHandle r = m.getRoot();
  NodeHandle c = m.getNodeChild(r, missing);
  for (unsigned i = 0; i < 8; ++i) m.deleteNodeChild(c, i);
  CHECK_MSG(!m.nodeHasChildren(c) && m.node(c).isLeaf(), "a node without children left is a leaf");
}

}  // namespace

int main() {
  test::Stopwatch w;
  misuse();
  {
    OcTree t(0.1);
    octobatch::Map m(0.1);
    const octomap::Pointcloud cloud = maptest::sphereCloud(point3d(0, 0, 0));
    t.insertPointCloud(cloud, point3d(0, 0, 0));
    m.insertPointCloud(cloud, point3d(0, 0, 0));
    compareWalk("OctoMap's sphere scan", t, m);
    randomEdits("sphere scan", t, m, 1, test::light() ? 400 : 2000, 100);
  }
  if (test::haveData({"geb079.bt"})) {
    OcTree t(0.1);
    octobatch::Map m(0.1);
    if (!t.readBinary(test::dataPath("geb079.bt"))) {
      test::fail("reading geb079.bt failed");
      return test::result();
    }
    m.readBinary(test::dataPath("geb079.bt"));
    compareWalk("geb079.bt", t, m);
    randomEdits("geb079.bt", t, m, 2, test::light() ? 400 : 2000, 200);
  }
  for (std::uint64_t seed = 3; seed < 3 + (test::light() ? 2 : 8); ++seed) {
    OcTree t(0.1);
    octobatch::Map m(0.1);
    randomEdits(test::str("a tree grown by edits, seed ", seed), t, m, seed, 600, 50);
  }
  std::printf("test_map_nodes: %ld nodes walked, %ld random edits and %ld misuses compared, %ld failures, %.1f s\n",
              g_nodes, g_ops, g_misuse, test::failureCount(), w.seconds());
  return test::result();
}

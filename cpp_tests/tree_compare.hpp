// Comparison of two OctoMap occupancy trees of any type (OcTree, ColorOcTree, OcTreeStamped, a
// class derived from them), as the tests of octobatch::applyBatch and the drop-ins need it: size,
// every node in iteration order (key, depth, log-odds bit for bit, a colour or time stamp), the
// .bt and .ot bytes and, where change detection is on, the changed keys.
#ifndef OCTOBATCH_CPP_TESTS_TREE_COMPARE_HPP
#define OCTOBATCH_CPP_TESTS_TREE_COMPARE_HPP

#include "common.hpp"

#include <octomap/ColorOcTree.h>
#include <octomap/OcTreeStamped.h>

#include <algorithm>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace test {

/// What a node holds beside its log-odds, as text ("" for an OcTreeNode).
inline std::string extras(const octomap::OcTreeNode&) { return ""; }
inline std::string extras(const octomap::ColorOcTreeNode& n) {
  const octomap::ColorOcTreeNode::Color c = n.getColor();
  return str(" colour ", int(c.r), ",", int(c.g), ",", int(c.b));
}
inline std::string extras(const octomap::OcTreeNodeStamped& n) { return str(" stamp ", n.getTimestamp()); }

/// Whether two nodes hold the same extras (colour or time stamp; an OcTreeNode has none).
inline bool sameExtras(const octomap::OcTreeNode&, const octomap::OcTreeNode&) { return true; }
inline bool sameExtras(const octomap::ColorOcTreeNode& a, const octomap::ColorOcTreeNode& b) {
  return a.getColor() == b.getColor();
}
inline bool sameExtras(const octomap::OcTreeNodeStamped& a, const octomap::OcTreeNodeStamped& b) {
  return a.getTimestamp() == b.getTimestamp();
}

/// The bytes of writeBinaryConst (.bt) or write (.ot).
template <class TREE>
std::string treeBytes(const TREE& tree, bool binary) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  if (binary) tree.writeBinaryConst(s);
  else tree.write(s);
  return s.str();
}

/// The changed keys of a tree with change detection, sorted.
template <class TREE>
std::vector<std::tuple<int, int, int, bool>> changedKeys(const TREE& tree) {
  std::vector<std::tuple<int, int, int, bool>> out;
  for (auto it = tree.changedKeysBegin(); it != tree.changedKeysEnd(); ++it)
    out.emplace_back(it->first[0], it->first[1], it->first[2], it->second);
  std::sort(out.begin(), out.end());
  return out;
}

/// Compares `actual` with `expected` (OctoMap's): size(), every node in iteration order (key,
/// depth, log-odds bit for bit and the node's extras, inner nodes included), the .bt and .ot
/// bytes where `bytes` is set, and the changed keys. Returns the number of differences found.
/// (Writing both files is a third of the time of a comparison; a tree's bytes follow from its
/// nodes, so the sequences of scans compare them at their end, not after every scan.)
template <class TREE>
long compareAnyTrees(const std::string& what, const TREE& expected, const TREE& actual, bool bytes = true) {
  long bad = 0;
  auto report = [&](const std::string& m) {
    if (++bad <= 5) fail(str(what, ": ", m));
  };
  if (expected.size() != actual.size()) report(str("size() ", actual.size(), ", OctoMap ", expected.size()));
  if (actual.size() != actual.calcNumNodes())
    report(str("size() ", actual.size(), " but calcNumNodes() ", actual.calcNumNodes()));
  using Node = typename TREE::NodeType;
  const bool same = sameNodes(expected, actual, [](const Node& a, const Node& b) { return sameExtras(a, b); });
  // Where the nodes differ, the first difference in iteration order.
  auto a = expected.begin_tree(), ae = expected.end_tree();
  auto b = actual.begin_tree(), be = actual.end_tree();
  size_t i = 0;
  for (; !same && a != ae && b != be; ++a, ++b, ++i) {
    const float va = a->getLogOdds(), vb = b->getLogOdds();
    if (!(a.getKey() == b.getKey()) || a.getDepth() != b.getDepth() || std::memcmp(&va, &vb, sizeof va) != 0 ||
        extras(*a) != extras(*b)) {
      report(str("node ", i, ": key ", keyStr(b.getKey()), " depth ", b.getDepth(), " log-odds ", vb, extras(*b),
                 "; OctoMap: key ", keyStr(a.getKey()), " depth ", a.getDepth(), " log-odds ", va, extras(*a)));
      break;
    }
  }
  if (!same && bad == 0) report(str("node sequences differ (after ", i, " nodes)"));
  if (bytes && treeBytes(expected, true) != treeBytes(actual, true)) report(".bt bytes differ");
  if (bytes && treeBytes(expected, false) != treeBytes(actual, false)) report(".ot bytes differ");
  if (expected.isChangeDetectionEnabled() != actual.isChangeDetectionEnabled()) report("change detection differs");
  else if (expected.isChangeDetectionEnabled() && changedKeys(expected) != changedKeys(actual))
    report(str("changed keys differ: ", actual.numChangesDetected(), ", OctoMap ", expected.numChangesDetected()));
  if (bad > 5) fail(str(what, ": ", bad, " tree differences in all"));
  return bad;
}

}  // namespace test

#endif  // OCTOBATCH_CPP_TESTS_TREE_COMPARE_HPP

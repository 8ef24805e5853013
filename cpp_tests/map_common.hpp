// Helpers of the octobatch::Map tests: comparing a Map with an octomap::OcTree completely (size,
// leaf count, every leaf in iteration order, the .ot and .bt bytes, the metric extent) and the
// test scenes (OctoMap's InsertScan sphere, scan.dat, spherical_scan.graph, corridor scans).
#ifndef OCTOBATCH_CPP_TESTS_MAP_COMMON_HPP
#define OCTOBATCH_CPP_TESTS_MAP_COMMON_HPP

#include "common.hpp"

#include <octomap/math/Utils.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace maptest {

using octomap::point3d;
using octomap::pose6d;

/// Sends file descriptor 2 to a temporary file while alive, so that what is printed there can be
/// checked (text()) or dropped: OctoMap prints its warnings (rays hitting the key range's border,
/// zero directions, writeBinary's "done.") with fprintf(stderr) and std::cerr.
class QuietStderr {
 public:
  QuietStderr() : file_(std::tmpfile()) {
    std::fflush(stderr);
    std::cerr.flush();
    saved_ = dup(2);
    if (file_) dup2(fileno(file_), 2);
  }
  ~QuietStderr() {
    std::fflush(stderr);
    std::cerr.flush();
    if (saved_ >= 0) {
      dup2(saved_, 2);
      close(saved_);
    }
    if (file_) std::fclose(file_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

  /// What was printed to file descriptor 2 so far.
  std::string text() {
    std::fflush(stderr);
    std::cerr.flush();
    std::string out;
    if (!file_) return out;
    std::rewind(file_);
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, file_)) > 0) out.append(buf, n);
    std::fseek(file_, 0, SEEK_END);
    return out;
  }

 private:
  std::FILE* file_;
  int saved_ = -1;
};

/// The map configurations under test: serial, every core, and more threads than cores.
inline std::vector<test::Variant> variants() {
  return {{"1 thread", test::opts(octobatch::Method::Serial, 1)},
          {"all cores", octobatch::Options()},
          {"3 threads", test::opts(octobatch::Method::Auto, 3)}};
}

/// OctoMap's write(ostream): the .ot bytes.
inline std::string otBytes(const octomap::OcTree& t) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  t.write(s);
  return s.str();
}

/// OctoMap's writeBinaryConst(ostream): the .bt bytes of the tree as it is.
inline std::string btBytes(const octomap::OcTree& t) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  QuietStderr quiet;
  t.writeBinaryConst(s);
  return s.str();
}

/// Where two byte strings first differ (or the shorter length).
inline size_t firstDifference(const std::string& a, const std::string& b) {
  size_t n = std::min(a.size(), b.size()), i = 0;
  while (i < n && a[i] == b[i]) ++i;
  return i;
}

inline bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
inline bool sameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// What OctoMap's tree looks like, computed once per comparison.
struct Expected {
  struct LeafInfo {
    octomap::OcTreeKey key;
    unsigned depth;
    float log_odds;
    double size, x, y, z;
  };
  size_t size = 0, leaves = 0;
  double resolution = 0, min[3] = {0, 0, 0}, max[3] = {0, 0, 0}, volume = 0;
  std::vector<LeafInfo> leaf;
  std::string ot, bt;

  explicit Expected(octomap::OcTree& t)
      : size(t.size()), leaves(t.getNumLeafNodes()), resolution(t.getResolution()), ot(otBytes(t)), bt(btBytes(t)) {
    leaf.reserve(leaves);
    for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it)
      leaf.push_back({it.getKey(), it.getDepth(), it->getLogOdds(), it.getSize(), it.getX(), it.getY(), it.getZ()});
    t.getMetricMin(min[0], min[1], min[2]);
    t.getMetricMax(max[0], max[1], max[2]);
    volume = t.volume();
  }
};

/// Compares a Map with OctoMap's tree: size(), getNumLeafNodes(), every leaf (key, depth,
/// log-odds, size, centre; bit for bit, in iteration order), the .ot bytes (every node's value
/// and the structure), the .bt bytes, and getMetricMin/Max and volume. Returns the differences.
inline long compareMap(const std::string& what, const Expected& expected, const octobatch::Map& actual) {
  long bad = 0;
  auto report = [&](const std::string& m) {
    if (++bad <= 4) test::fail(test::str(what, ": ", m));
  };
  if (expected.size != actual.size()) report(test::str("size() ", actual.size(), ", OctoMap ", expected.size));
  if (expected.leaves != actual.getNumLeafNodes())
    report(test::str("getNumLeafNodes() ", actual.getNumLeafNodes(), ", OctoMap ", expected.leaves));
  if (expected.resolution != actual.getResolution())
    report(test::str("resolution ", actual.getResolution(), ", OctoMap ", expected.resolution));

  const octobatch::Leaves leaves = actual.leaves();
  if (leaves.size() != expected.leaf.size())
    report(test::str(leaves.size(), " leaves iterated, OctoMap ", expected.leaf.size()));
  for (size_t i = 0; i < leaves.size() && i < expected.leaf.size(); ++i) {
    const octobatch::Leaf& l = leaves[i];
    const Expected::LeafInfo& e = expected.leaf[i];
    if (l.key.k[0] != e.key[0] || l.key.k[1] != e.key[1] || l.key.k[2] != e.key[2] || l.depth != e.depth ||
        !sameBits(l.log_odds, e.log_odds) || !sameBits(l.size, e.size) || !sameBits(l.center[0], e.x) ||
        !sameBits(l.center[1], e.y) || !sameBits(l.center[2], e.z)) {
      report(test::str("leaf ", i, ": ", test::keyStr(l.key), " depth ", l.depth, " log-odds ", l.log_odds,
                       " | OctoMap ", test::keyStr(e.key), " depth ", e.depth, " log-odds ", e.log_odds));
      break;
    }
  }

  const std::string mine = actual.writeToBuffer().str();
  if (expected.ot != mine)
    report(test::str(".ot bytes differ at ", firstDifference(expected.ot, mine), " (sizes ", mine.size(),
                     ", OctoMap ", expected.ot.size(), ")"));
  const std::string mbt = actual.writeBinaryConstToBuffer().str();
  if (expected.bt != mbt)
    report(test::str(".bt bytes differ at ", firstDifference(expected.bt, mbt), " (sizes ", mbt.size(),
                     ", OctoMap ", expected.bt.size(), ")"));

  double a[3];
  actual.getMetricMin(a[0], a[1], a[2]);
  for (int d = 0; d < 3; ++d)
    if (!sameBits(expected.min[d], a[d])) report(test::str("getMetricMin[", d, "] ", a[d], ", OctoMap ", expected.min[d]));
  actual.getMetricMax(a[0], a[1], a[2]);
  for (int d = 0; d < 3; ++d)
    if (!sameBits(expected.max[d], a[d])) report(test::str("getMetricMax[", d, "] ", a[d], ", OctoMap ", expected.max[d]));
  if (!sameBits(expected.volume, actual.volume()))
    report(test::str("volume ", actual.volume(), ", OctoMap ", expected.volume));
  if (bad > 4) test::fail(test::str(what, ": ", bad, " differences in all"));
  return bad;
}

/// compareMap against a tree.
inline long compareMap(const std::string& what, octomap::OcTree& expected, const octobatch::Map& actual) {
  return compareMap(what, Expected(expected), actual);
}

/// OctoMap's InsertScan unit-test cloud: 360 x 360 points on a 2 m sphere around the origin.
inline octomap::Pointcloud sphereCloud(const point3d& origin) {
  octomap::Pointcloud cloud;
  point3d surface(2.01f, 0.01f, 0.01f);
  for (int i = 0; i < 360; i++) {
    for (int j = 0; j < 360; j++) {
      cloud.push_back(origin + surface);
      surface.rotate_IP(0, 0, DEG2RAD(1.));
    }
    surface.rotate_IP(0, DEG2RAD(1.), 0);
  }
  return cloud;
}

/// The sensor origin of corridor scan `i`.
inline point3d corridorOrigin(int i) { return point3d(-4.0f + 0.45f * float(i), 0.0f, 1.0f); }

/// A synthetic corridor scan: the corridor benchmark's recipe (sensor at x = -4 + 0.45 i, y = 0,
/// z = 1, rays in the directions of `pattern`, cast in geb079.bt up to 30 m), as world points.
inline octomap::Pointcloud corridorScan(const octomap::OcTree& geb079, const octomap::Pointcloud& pattern, int i) {
  return test::castScan(geb079, corridorOrigin(i), pattern, 0.0, 30.0);
}

}  // namespace maptest

#endif  // OCTOBATCH_CPP_TESTS_MAP_COMMON_HPP

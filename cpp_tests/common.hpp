// Shared helpers of the C++ tests that compare octobatch with Debian's liboctomap 1.9: failure
// counting, a seeded RNG, loading the example data, key-batch and tree comparison.
//
// No test framework: a test counts failures with CHECK / test::fail, prints one summary line and
// returns test::result(): 0 = pass, 1 = fail, test::kSkip (77, ctest's SKIP_RETURN_CODE) when a
// part was left out with test::skip because its data is missing. Under CI=true a skip is a
// failure instead, so that a CI run cannot pass with its data-driven half left out.
#ifndef OCTOBATCH_CPP_TESTS_COMMON_HPP
#define OCTOBATCH_CPP_TESTS_COMMON_HPP

#include <octobatch/octomap.hpp>

#include <octomap/OcTree.h>
#include <octomap/OcTreeKey.h>
#include <octomap/Pointcloud.h>
#include <octomap/ScanGraph.h>

#include <algorithm>
#include <cerrno>  // program_invocation_short_name (glibc)
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>
#include <streambuf>
#include <string>
#include <vector>

#ifndef OCTOMAP_DATA_DIR
#define OCTOMAP_DATA_DIR "/usr/share/doc/liboctomap-dev/examples/data"
#endif

namespace test {

/// ctest's SKIP_RETURN_CODE.
constexpr int kSkip = 77;

/// True in the light mode of sanitizer builds (OCTOBATCH_TEST_LIGHT set): the heavy tests then
/// run every fourth scene, sequence or ray, since OctoMap's side runs many times slower there.
inline bool light() { return std::getenv("OCTOBATCH_TEST_LIGHT") != nullptr; }

/// Whether item `i` of a test's list runs: all of them, or every fourth in the light mode.
inline bool sampled(std::size_t i) { return !light() || i % 4 == 0; }

// --- failures ----------------------------------------------------------------------------------

inline long& failureCount() {
  static long n = 0;
  return n;
}

/// Most failure messages printed (25, or OCTOBATCH_TEST_MAX_FAILURES); the rest are only counted.
inline long maxPrinted() {
  static const long n = [] {
    const char* e = std::getenv("OCTOBATCH_TEST_MAX_FAILURES");
    return e ? std::atol(e) : 25L;
  }();
  return n;
}

/// Records a failure; prints `message` for the first maxPrinted() failures.
inline void fail(const std::string& message) {
  long n = ++failureCount();
  if (n <= maxPrinted()) std::fprintf(stderr, "FAIL: %s\n", message.c_str());
  if (n == maxPrinted()) std::fprintf(stderr, "FAIL: (further failures are counted, not printed)\n");
}

/// Streams its arguments into a string: str("a ", 1, " b").
template <class... A>
std::string str(const A&... a) {
  std::ostringstream s;
  s.precision(9);
  using expand = int[];
  (void)expand{0, ((void)(s << a), 0)...};
  return s.str();
}

// --- skips -------------------------------------------------------------------------------------

/// True under CI=true (or CI=1): nothing may be skipped.
inline bool strict() {
  const char* e = std::getenv("CI");
  return e && (std::strcmp(e, "true") == 0 || std::strcmp(e, "TRUE") == 0 || std::strcmp(e, "1") == 0);
}

inline long& skipCount() {
  static long n = 0;
  return n;
}

/// Leaves out `what` because `why` (data or a tool missing): prints "SKIPPED: <program>: <what>
/// (<why>)", also appended to the file $OCTOBATCH_SKIP_LOG names (where scripts/test.sh counts
/// them), and makes result() kSkip; under CI=true it is a failure instead.
inline void skip(const std::string& what, const std::string& why) {
  if (strict()) {
    fail(str(program_invocation_short_name, ": ", what, " cannot run: ", why,
             " (CI=true: a missing prerequisite fails the test instead of skipping it)"));
    return;
  }
  ++skipCount();
  const std::string line = str("SKIPPED: ", program_invocation_short_name, ": ", what, " (", why, ")");
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
  if (const char* log = std::getenv("OCTOBATCH_SKIP_LOG")) {
    if (FILE* f = std::fopen(log, "a")) {
      std::fprintf(f, "%s\n", line.c_str());
      std::fclose(f);
    } else {
      fail(str("cannot append to OCTOBATCH_SKIP_LOG=", log));
    }
  }
}

/// The exit code: 1 when something failed, else kSkip when something was skipped, else 0.
inline int result() { return failureCount() != 0 ? 1 : skipCount() != 0 ? kSkip : 0; }

#define CHECK(cond)                                                                       \
  do {                                                                                    \
    if (!(cond)) ::test::fail(::test::str(__FILE__, ":", __LINE__, ": CHECK(" #cond ")")); \
  } while (0)

#define CHECK_MSG(cond, ...)                                                                    \
  do {                                                                                          \
    if (!(cond))                                                                                \
      ::test::fail(::test::str(__FILE__, ":", __LINE__, ": CHECK(" #cond ") ", __VA_ARGS__)); \
  } while (0)

/// Runs `f`; an exception is a failure named `what`. Returns whether it ran without throwing.
template <class F>
bool noThrow(const std::string& what, F&& f) {
  try {
    f();
    return true;
  } catch (const std::exception& e) {
    fail(str(what, ": unexpected exception: ", e.what()));
  } catch (...) {
    fail(str(what, ": unexpected exception"));
  }
  return false;
}

// --- OctoMap's warnings ------------------------------------------------------------------------

/// Silences std::cerr (where OctoMap prints warnings such as "out of bounds in computeRayKeys")
/// while alive; test failures go to stderr through stdio and stay visible.
class QuietCerr {
 public:
  QuietCerr() : old_(std::cerr.rdbuf(&null_)) {}
  ~QuietCerr() { std::cerr.rdbuf(old_); }
  QuietCerr(const QuietCerr&) = delete;
  QuietCerr& operator=(const QuietCerr&) = delete;

 private:
  struct NullBuf : std::streambuf {
    int overflow(int c) override { return traits_type::not_eof(c); }
  };
  NullBuf null_;
  std::streambuf* old_;
};

// --- timing ------------------------------------------------------------------------------------

/// Seconds since construction.
class Stopwatch {
 public:
  Stopwatch() : t0_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

// --- the methods under test ----------------------------------------------------------------------

/// One octobatch configuration under test, with a name for messages.
struct Variant {
  std::string name;
  octobatch::Options options;
};

/// Options with a method and thread count.
inline octobatch::Options opts(octobatch::Method m, unsigned threads) {
  return octobatch::Options().method(m).threads(threads);
}

/// Every method on 1, 2 and 3 threads, and the default options (Method::Auto, all cores).
inline std::vector<Variant> allVariants() {
  const std::pair<const char*, octobatch::Method> methods[] = {
      {"serial", octobatch::Method::Serial},         {"shared", octobatch::Method::Shared},
      {"kd_midpoint", octobatch::Method::KdMidpoint}, {"kd_balanced", octobatch::Method::KdBalanced},
      {"auto", octobatch::Method::Auto}};
  std::vector<Variant> out = {{"default", octobatch::Options()}};
  for (const auto& m : methods)
    for (unsigned t = 1; t <= 3; ++t) out.push_back({str(m.first, "/", t), opts(m.second, t)});
  return out;
}

// --- random numbers ----------------------------------------------------------------------------

/// A seeded, platform-independent RNG (mt19937_64 with our own mapping to reals).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  /// Uniform in [0, 1).
  double uniform() { return double(g_() >> 11) * (1.0 / 9007199254740992.0); }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Log-uniform in [a, b), a > 0.
  double logUniform(double a, double b) { return a * std::exp(std::log(b / a) * uniform()); }
  /// Uniform integer in [0, n).
  std::uint64_t below(std::uint64_t n) { return g_() % n; }
  /// True with probability p.
  bool chance(double p) { return uniform() < p; }
  /// Normal(0, 1) (Box-Muller).
  double normal() {
    double u = uniform(1e-300, 1.0), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
  }
  /// A uniformly distributed unit vector.
  octomap::point3d unitVector() {
    for (;;) {
      double x = normal(), y = normal(), z = normal();
      double n = std::sqrt(x * x + y * y + z * z);
      if (n > 1e-6) return octomap::point3d(float(x / n), float(y / n), float(z / n));
    }
  }

 private:
  std::mt19937_64 g_;
};

// --- data --------------------------------------------------------------------------------------

/// The path of a file of Debian's OctoMap example data.
inline std::string dataPath(const std::string& name) { return std::string(OCTOMAP_DATA_DIR) + "/" + name; }

inline bool fileExists(const std::string& path) { return std::ifstream(path.c_str()).good(); }

/// True when all files exist; otherwise skips `what` (see skip) naming the missing file and the
/// package to install, and returns false.
inline bool haveData(const std::vector<std::string>& names, const std::string& what = "the tests on Debian's data") {
  for (const std::string& n : names) {
    if (!fileExists(dataPath(n))) {
      skip(what, str(dataPath(n), " not found; install the Debian package liboctomap-dev"));
      return false;
    }
  }
  return true;
}

/// Loads scan.dat.bz2 (text "x y z" lines; lines that are not 3 numbers are skipped) by piping
/// it through bzip2. Returns false (with a message) when it cannot be read.
inline bool loadScanDat(octomap::Pointcloud& cloud) {
  const std::string cmd = "bzip2 -dc '" + dataPath("scan.dat.bz2") + "'";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) {
    std::fprintf(stderr, "cannot run: %s\n", cmd.c_str());
    return false;
  }
  cloud.clear();
  char line[1024];
  while (std::fgets(line, sizeof line, f)) {
    float x, y, z;
    char extra;
    int n = std::sscanf(line, "%f %f %f %c", &x, &y, &z, &extra);
    if (n == 3) cloud.push_back(x, y, z);
  }
  int rc = pclose(f);
  if (rc != 0 || cloud.size() == 0) {
    std::fprintf(stderr, "reading %s failed (bzip2 exit %d, %zu points)\n", dataPath("scan.dat.bz2").c_str(),
                 rc, cloud.size());
    return false;
  }
  return true;
}

/// Loads spherical_scan.graph.
inline bool loadGraph(octomap::ScanGraph& graph) {
  graph.clear();
  if (!graph.readBinary(dataPath("spherical_scan.graph")) || graph.size() == 0) {
    std::fprintf(stderr, "reading %s failed\n", dataPath("spherical_scan.graph").c_str());
    return false;
  }
  return true;
}

/// Every `step`-th point of `cloud`, starting at `first`.
inline octomap::Pointcloud subsample(const octomap::Pointcloud& cloud, size_t step, size_t first = 0) {
  octomap::Pointcloud out;
  out.reserve(cloud.size() / step + 1);
  for (size_t i = first; i < cloud.size(); i += step) out.push_back(cloud[i]);
  return out;
}

/// `cloud` shifted by `offset`.
inline octomap::Pointcloud shifted(const octomap::Pointcloud& cloud, const octomap::point3d& offset) {
  octomap::Pointcloud out;
  out.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) out.push_back(cloud[i] + offset);
  return out;
}

/// A copy of `cloud` transformed by `pose` with OctoMap's own Pointcloud::transform.
inline octomap::Pointcloud transformed(const octomap::Pointcloud& cloud, const octomap::pose6d& pose) {
  octomap::Pointcloud out(cloud);
  out.transform(pose);
  return out;
}

/// A synthetic scan cast in `map` from `origin`: castRay(origin, dir, end, true, maxrange) in
/// the directions of `pattern`'s points (seen from the origin, rotated by `yaw`), keeping the
/// ends of the rays that hit an occupied cell.
inline octomap::Pointcloud castScan(const octomap::OcTree& map, const octomap::point3d& origin,
                                    const octomap::Pointcloud& pattern, double yaw, double maxrange = 30.0) {
  const octomap::pose6d rot(0, 0, 0, 0, 0, yaw);
  octomap::Pointcloud out;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i].norm() < 1e-3) continue;
    const octomap::point3d dir = rot.rot().rotate(pattern[i].normalized());
    octomap::point3d end;
    if (map.castRay(origin, dir, end, true, maxrange)) out.push_back(end);
  }
  return out;
}

// --- keys --------------------------------------------------------------------------------------

inline std::string keyStr(const octomap::OcTreeKey& k) { return str("(", k[0], ",", k[1], ",", k[2], ")"); }
inline std::string keyStr(const octobatch::Key& k) { return str("(", k.k[0], ",", k.k[1], ",", k.k[2], ")"); }
inline std::string pointStr(const octomap::point3d& p) {
  char b[160];
  std::snprintf(b, sizeof b, "(%.9g, %.9g, %.9g | %a, %a, %a)", p.x(), p.y(), p.z(), p.x(), p.y(), p.z());
  return b;
}

/// The Morton code of a key, bit by bit: bit i of k[0], k[1], k[2] goes to bits 3i, 3i+1, 3i+2.
inline std::uint64_t mortonBitwise(const octomap::OcTreeKey& k) {
  std::uint64_t m = 0;
  for (unsigned i = 0; i < 16; ++i)
    for (unsigned d = 0; d < 3; ++d) m |= std::uint64_t((k[d] >> i) & 1u) << (3 * i + d);
  return m;
}

/// Spreads the 16 bits of `x` to every third bit.
inline std::uint64_t spreadBits3(std::uint64_t x) {
  x &= 0xffff;
  x = (x | (x << 16)) & 0x0000ff0000ffULL;
  x = (x | (x << 8)) & 0x00f00f00f00fULL;
  x = (x | (x << 4)) & 0x0c30c30c30c3ULL;
  x = (x | (x << 2)) & 0x249249249249ULL;
  return x;
}

/// The Morton code of a key (as mortonBitwise, fast).
inline std::uint64_t morton(const octomap::OcTreeKey& k) {
  return spreadBits3(k[0]) | (spreadBits3(k[1]) << 1) | (spreadBits3(k[2]) << 2);
}

/// Checks morton() against mortonBitwise() on seeded random keys and edge keys.
inline void selfTestMorton() {
  std::mt19937_64 g(7);
  for (int i = 0; i < 100000; ++i) {
    std::uint64_t r = g();
    octomap::OcTreeKey k(std::uint16_t(r), std::uint16_t(r >> 16), std::uint16_t(r >> 32));
    if (i < 8) k = octomap::OcTreeKey(i & 1 ? 0xffff : 0, i & 2 ? 0xffff : 0, i & 4 ? 0xffff : 0);
    if (morton(k) != mortonBitwise(k)) {
      fail(str("morton self-test: ", morton(k), " != ", mortonBitwise(k)));
      return;
    }
  }
}

/// Checks that `keys` are strictly ascending in Morton order; returns the number of violations.
inline long checkMortonAscending(const std::string& what, octobatch::Span<octomap::OcTreeKey> keys) {
  long bad = 0;
  for (size_t i = 1; i < keys.size(); ++i) {
    if (!(morton(keys[i - 1]) < morton(keys[i]))) {
      if (++bad <= 3)
        fail(str(what, ": keys not strictly ascending in Morton order at ", i, ": ", keyStr(keys[i - 1]), " then ",
                 keyStr(keys[i])));
    }
  }
  if (bad > 3) fail(str(what, ": ", bad, " Morton-order violations in all"));
  return bad;
}

/// Checks that two key lists share no key; returns the number of shared keys. Morton-sorted
/// lists are merged; others go through a hash set.
inline long checkDisjoint(const std::string& what, octobatch::Span<octomap::OcTreeKey> a,
                          octobatch::Span<octomap::OcTreeKey> b) {
  long shared = 0;
  auto report = [&](const octomap::OcTreeKey& k) {
    if (++shared <= 3) fail(str(what, ": key ", keyStr(k), " is both free and occupied"));
  };
  auto sorted = [](octobatch::Span<octomap::OcTreeKey> s) {
    for (size_t i = 1; i < s.size(); ++i)
      if (!(morton(s[i - 1]) < morton(s[i]))) return false;
    return true;
  };
  if (sorted(a) && sorted(b)) {
    size_t i = 0, j = 0;
    while (i < a.size() && j < b.size()) {
      std::uint64_t ma = morton(a[i]), mb = morton(b[j]);
      if (ma < mb) ++i;
      else if (mb < ma) ++j;
      else report(a[i]), ++i, ++j;
    }
  } else {
    octomap::KeySet sa(a.begin(), a.end());
    for (const octomap::OcTreeKey& k : b)
      if (sa.count(k)) report(k);
  }
  if (shared > 3) fail(str(what, ": ", shared, " keys both free and occupied"));
  return shared;
}

/// OctoMap's KeySet with its keys' Morton codes in ascending order: made once per reference
/// set, it compares with many batches in one linear pass each (compareKeySet), where looking
/// every key up in the hash set would take most of a test's time. Converts implicitly, so that a
/// set compared once can be passed as it is.
struct SortedKeys {
  // NOLINTNEXTLINE(google-explicit-constructor): see above
  SortedKeys(const octomap::KeySet& keys) : set(&keys) {
    codes.reserve(keys.size());
    for (const octomap::OcTreeKey& k : keys) codes.push_back(morton(k));
    std::sort(codes.begin(), codes.end());
  }
  const octomap::KeySet* set;        ///< the set itself, for the messages of a mismatch
  std::vector<std::uint64_t> codes;  ///< its keys' Morton codes, ascending
};

/// Compares octobatch's keys with OctoMap's KeySet: the same keys, each once, in strictly
/// ascending Morton order (the order of every batch). Returns the number of differing keys (1
/// when only the order differs).
inline long compareKeySet(const std::string& what, octobatch::Span<octomap::OcTreeKey> got,
                          const SortedKeys& sorted) {
  // Fast path: octobatch's keys in Morton order are exactly OctoMap's (so strictly ascending,
  // without duplicates).
  if (got.size() == sorted.codes.size()) {
    size_t i = 0;
    while (i < got.size() && morton(got[i]) == sorted.codes[i]) ++i;
    if (i == got.size()) return 0;
  }
  const octomap::KeySet& expected = *sorted.set;
  long missing = 0, extra = 0, dup = 0;
  octomap::KeySet seen;
  for (const octomap::OcTreeKey& k : got) {
    if (!seen.insert(k).second) {
      if (++dup <= 3) fail(str(what, ": key ", keyStr(k), " appears twice"));
    }
    if (!expected.count(k)) {
      if (++extra <= 3) fail(str(what, ": key ", keyStr(k), " not in OctoMap's set"));
    }
  }
  for (const octomap::OcTreeKey& k : expected) {
    if (!seen.count(k)) {
      if (++missing <= 3) fail(str(what, ": OctoMap's key ", keyStr(k), " missing"));
    }
  }
  if (got.size() != expected.size())
    fail(str(what, ": ", got.size(), " keys, OctoMap has ", expected.size()));
  if (missing + extra + dup > 9)
    fail(str(what, ": ", missing, " missing, ", extra, " extra, ", dup, " duplicate keys in all"));
  if (missing + extra + dup == 0) {
    // The same keys, in another order.
    fail(str(what, ": OctoMap's keys, but not in strictly ascending Morton order"));
    return 1;
  }
  return missing + extra + dup;
}

// --- trees -------------------------------------------------------------------------------------

/// Whether two subtrees hold the same nodes: the same children everywhere, every log-odds bit for
/// bit and `same(a, b)` for every pair of nodes. A direct recursive walk, many times faster than
/// OctoMap's iterators; the comparisons below fall back to the iterators only to describe a
/// difference.
template <class TREE, class SAME>
bool sameSubtrees(const TREE& ta, const typename TREE::NodeType* a, const TREE& tb, const typename TREE::NodeType* b,
                  const SAME& same) {
  const float va = a->getLogOdds(), vb = b->getLogOdds();
  if (std::memcmp(&va, &vb, sizeof va) != 0 || !same(*a, *b)) return false;
  for (unsigned i = 0; i < 8; ++i) {
    const bool ca = ta.nodeChildExists(a, i);
    if (ca != tb.nodeChildExists(b, i)) return false;
    if (ca && !sameSubtrees(ta, ta.getNodeChild(a, i), tb, tb.getNodeChild(b, i), same)) return false;
  }
  return true;
}

/// Whether two trees hold the same nodes (sameSubtrees from the roots).
template <class TREE, class SAME>
bool sameNodes(const TREE& ta, const TREE& tb, const SAME& same) {
  const typename TREE::NodeType *a = ta.getRoot(), *b = tb.getRoot();
  if (!a || !b) return a == b;
  return sameSubtrees(ta, a, tb, b, same);
}

/// Whether two trees hold the same nodes, log-odds bit for bit.
inline bool sameNodes(const octomap::OcTree& a, const octomap::OcTree& b) {
  return sameNodes(a, b, [](const octomap::OcTreeNode&, const octomap::OcTreeNode&) { return true; });
}

/// Compares two trees: size, leaf count and every node (inner ones too) with its log-odds bit for
/// bit (sameNodes, which implies OcTree::operator==); where they differ, says where: the first
/// differing leaves and nodes in iteration order, and operator==. Returns the number of differences found.
inline long compareTrees(const std::string& what, const octomap::OcTree& expected, const octomap::OcTree& actual) {
  long bad = 0;
  auto report = [&](const std::string& m) {
    if (++bad <= 5) fail(str(what, ": ", m));
  };
  if (expected.size() != actual.size()) report(str("size() ", actual.size(), ", OctoMap ", expected.size()));
  if (expected.getNumLeafNodes() != actual.getNumLeafNodes())
    report(str("getNumLeafNodes() ", actual.getNumLeafNodes(), ", OctoMap ", expected.getNumLeafNodes()));
  // Equal nodes (bit for bit, which implies operator==): done. Else the passes below say where.
  if (bad == 0 && sameNodes(expected, actual)) return 0;
  auto a = expected.begin_leafs(), ae = expected.end_leafs();
  auto b = actual.begin_leafs(), be = actual.end_leafs();
  size_t i = 0;
  for (; a != ae && b != be; ++a, ++b, ++i) {
    if (!(a.getKey() == b.getKey()) || a.getDepth() != b.getDepth()) {
      report(str("leaf ", i, ": key ", keyStr(b.getKey()), " depth ", b.getDepth(), ", OctoMap ", keyStr(a.getKey()),
                 " depth ", a.getDepth()));
      continue;
    }
    float la = a->getLogOdds(), lb = b->getLogOdds();
    if (std::memcmp(&la, &lb, sizeof la) != 0)
      report(str("leaf ", i, " ", keyStr(a.getKey()), " depth ", a.getDepth(), ": log-odds ", lb, ", OctoMap ", la));
  }
  if (a != ae || b != be) report(str("leaf sequences differ in length (after ", i, " leaves)"));
  // Every node, inner ones included: depth, key and value bit for bit.
  auto ta = expected.begin_tree(), tae = expected.end_tree();
  auto tb = actual.begin_tree(), tbe = actual.end_tree();
  size_t j = 0;
  for (; ta != tae && tb != tbe; ++ta, ++tb, ++j) {
    float va = ta->getValue(), vb = tb->getValue();
    if (!(ta.getKey() == tb.getKey()) || ta.getDepth() != tb.getDepth() || std::memcmp(&va, &vb, sizeof va) != 0) {
      report(str("node ", j, ": key ", keyStr(tb.getKey()), " depth ", tb.getDepth(), " value ", vb, ", OctoMap ",
                 keyStr(ta.getKey()), " depth ", ta.getDepth(), " value ", va));
      break;
    }
  }
  if (bad == 0 && (ta != tae || tb != tbe)) report(str("node sequences differ in length (after ", j, " nodes)"));
  if (!(expected == actual)) report("operator== is false");
  if (bad == 0) report("the nodes differ");
  if (bad > 5) fail(str(what, ": ", bad, " tree differences in all"));
  return bad;
}

}  // namespace test

#endif  // OCTOBATCH_CPP_TESTS_COMMON_HPP

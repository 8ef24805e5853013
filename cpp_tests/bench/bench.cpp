// The benchmark command: OctoMap (liboctomap, serial) and every octobatch method, in one process,
// on the same scans. Prints a Table-I-style table of overall FPS (scans per second of
// insertPointCloud into one OcTree) per method and thread count, the batching FPS
// (computeUpdate alone), a Fig.-3b-style breakdown (distribute / batch / update), every figure
// as a ratio to OctoMap measured in the same run; the drop-in with applyBatch and with updateNode
// per key, into OcTree, ColorOcTree and OcTreeStamped; applyBatch alone against updateNode per key
// in Morton and in KeySet order; the peak memory of the drop-in and of OctoMap at one resolution.
// Raw numbers go to a CSV file. Every time is the median of --repeats runs. Before anything is
// timed, every method's batches and trees are checked once against OctoMap's computeUpdate and
// insert; a difference stops the run with a message naming the method, data set and scan.
//
// Usage: octobatch_bench [--datasets corridor,scan,spherical] [--resolutions 0.05,0.1,0.2,0.6]
//                        [--threads 1,2,4,8,16,32] [--repeats 3] [--scans N]
//                        [--breakdown 0.6] [--csv bench.csv] [--graph corridor.graph]
//                        [--methods serial,shared,kd_midpoint,kd_balanced,auto] [--rss 0.05]
//                        [--no-insert] [--busy N]
//
// --busy N runs N competing processes that spin for the whole run (0: one per core): the
// "busy machine" mode, in which a robot's other work takes the cores. The peak memory (--rss) is
// measured before they start.
#include "bench_util.hpp"
#include "corridor.hpp"

#include <octobatch/octomap.hpp>

#include <octomap/ColorOcTree.h>
#include <octomap/OcTreeStamped.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

using bench::median;
using bench::Scan;
using bench::split;

/// A named list of world-frame scans.
struct Dataset {
  std::string name;
  std::vector<Scan> scans;
};

Dataset fromGraph(const std::string& name, const octomap::ScanGraph& graph, size_t max_scans) {
  Dataset d{name, {}};
  for (auto* node : graph) {
    if (d.scans.size() >= max_scans) break;
    Scan s{*node->scan, node->pose.trans()};
    s.cloud.transform(node->pose);
    d.scans.push_back(std::move(s));
  }
  return d;
}

struct Method {
  std::string name;
  octobatch::Method method;
};

const std::vector<Method> kMethods = {{"serial", octobatch::Method::Serial},
                                      {"shared", octobatch::Method::Shared},
                                      {"kd_midpoint", octobatch::Method::KdMidpoint},
                                      {"kd_balanced", octobatch::Method::KdBalanced},
                                      {"auto", octobatch::Method::Auto}};

/// Phase times of one run over a dataset, in seconds.
struct Phases {
  double total = 0, distribute = 0, batch = 0, update = 0;
};

Phases medianOf(const std::vector<Phases>& runs) {
  std::vector<double> t, d, b, u;
  for (const Phases& p : runs) {
    t.push_back(p.total);
    d.push_back(p.distribute);
    b.push_back(p.batch);
    u.push_back(p.update);
  }
  return Phases{median(t), median(d), median(b), median(u)};
}

/// Results keyed by (dataset, resolution, kind, method, threads).
struct Row {
  std::string dataset, kind, method;
  double resolution;
  unsigned threads;
  Phases phases;
  size_t scans;
  double fps() const { return phases.total > 0 ? scans / phases.total : 0; }
};

/// OctoMap's insertPointCloud over a dataset into `tree`.
template <class TREE>
Phases octomapInsertInto(TREE& tree, const Dataset& d) {
  Phases p;
  for (const Scan& s : d.scans) {
    octomap::KeySet free_cells, occupied_cells;
    auto t = Clock::now();
    tree.computeUpdate(s.cloud, s.origin, free_cells, occupied_cells, -1);
    p.batch += since(t);
    t = Clock::now();
    for (const auto& k : free_cells) tree.updateNode(k, false);
    for (const auto& k : occupied_cells) tree.updateNode(k, true);
    p.update += since(t);
  }
  p.total = p.batch + p.update;
  return p;
}

/// OctoMap's insertPointCloud over a dataset into a new tree of type TREE.
template <class TREE>
Phases octomapInsert(const Dataset& d, double res) {
  TREE tree(res);
  return octomapInsertInto(tree, d);
}

/// octobatch's drop-in over a dataset into `tree`: the batch, then applyBatch (`per_key` false)
/// or updateNode per key in the batch's order (`per_key` true).
template <class TREE>
Phases dropInInto(TREE& tree, const Dataset& d, octobatch::Updater& updater, bool per_key) {
  Phases p;
  octobatch::Batch batch;
  for (const Scan& s : d.scans) {
    const auto start = Clock::now();
    if (per_key) {
      updater.computeUpdate(s.cloud, s.origin, nullptr, batch);
      for (const auto& k : batch.free()) tree.updateNode(k, false);
      for (const auto& k : batch.occupied()) tree.updateNode(k, true);
    } else {
      updater.insertPointCloud(tree, s.cloud, s.origin);
    }
    p.total += since(start);
    const octobatch::BatchStats st = (per_key ? batch : updater.lastBatch()).stats();
    p.distribute += st.distribute_seconds;
    p.batch += st.batch_seconds + st.merge_seconds;
  }
  p.update = p.total - p.distribute - p.batch;
  return p;
}

/// octobatch's drop-in over a dataset into a new tree of type TREE (see dropInInto).
template <class TREE>
Phases dropIn(const Dataset& d, double res, octobatch::Updater& updater, bool per_key) {
  TREE tree(res);
  return dropInInto(tree, d, updater, per_key);
}

// --- checks against OctoMap before timing ----------------------------------------------------

std::string keyStr(const octomap::OcTreeKey& k) {
  return "(" + std::to_string(k[0]) + ", " + std::to_string(k[1]) + ", " + std::to_string(k[2]) + ")";
}

/// Whether a batch's keys are exactly OctoMap's KeySet (the batch has no duplicates: its keys are
/// in strictly ascending Morton order, which the tests check); "" or what differs.
std::string sameKeys(octobatch::Span<octomap::OcTreeKey> got, const octomap::KeySet& expected) {
  if (got.size() != expected.size())
    return std::to_string(got.size()) + " keys, OctoMap's computeUpdate " + std::to_string(expected.size());
  for (const octomap::OcTreeKey& k : got)
    if (!expected.count(k)) return "key " + keyStr(k) + " is not in OctoMap's computeUpdate";
  return "";
}

/// What a node holds beside its log-odds that the comparison checks: a ColorOcTree's colour. (An
/// OcTreeStamped's time stamps are the second each update ran, so two trees built one after the
/// other differ in them; the tests fake the clock to compare them.)
bool sameExtras(const octomap::OcTreeNode&, const octomap::OcTreeNode&) { return true; }
bool sameExtras(const octomap::ColorOcTreeNode& a, const octomap::ColorOcTreeNode& b) {
  return a.getColor() == b.getColor();
}

/// Whether `actual` is `expected` (OctoMap's tree): size() and every node in iteration order,
/// inner ones included (key, depth, log-odds bit for bit, colour); "" or the first difference.
template <class TREE>
std::string sameTree(const TREE& expected, const TREE& actual) {
  if (expected.size() != actual.size())
    return std::to_string(actual.size()) + " nodes, OctoMap's tree " + std::to_string(expected.size());
  auto a = expected.begin_tree(), ae = expected.end_tree();
  auto b = actual.begin_tree(), be = actual.end_tree();
  for (size_t i = 0; a != ae && b != be; ++a, ++b, ++i) {
    const float va = a->getLogOdds(), vb = b->getLogOdds();
    if (!(a.getKey() == b.getKey()) || a.getDepth() != b.getDepth() || std::memcmp(&va, &vb, sizeof va) != 0 ||
        !sameExtras(*a, *b))
      return "node " + std::to_string(i) + " differs: key " + keyStr(b.getKey()) + " depth " +
             std::to_string(b.getDepth()) + " log-odds " + std::to_string(vb) + ", OctoMap's key " +
             keyStr(a.getKey()) + " depth " + std::to_string(a.getDepth()) + " log-odds " + std::to_string(va);
  }
  if (a != ae || b != be) return "the node sequences differ in length";
  return "";
}

/// Throws "<what>: <difference>, not OctoMap's result" when `difference` is not empty.
void require(const std::string& difference, const std::string& what) {
  if (!difference.empty())
    throw std::runtime_error(what + ": " + difference + ": not OctoMap's result; nothing is timed");
}

/// The tree types of the drop-in rows: the kind of their rows and their name.
const std::vector<std::pair<std::string, std::string>> kTreeKinds = {
    {"insert", "OcTree"}, {"insert_color", "ColorOcTree"}, {"insert_stamped", "OcTreeStamped"}};

class Bench {
 public:
  std::vector<Row> rows;
  unsigned repeats = 3;
  bool insert = true;

  const Row* find(const std::string& dataset, double res, const std::string& kind, const std::string& method,
                  unsigned threads) const {
    for (const Row& r : rows)
      if (r.dataset == dataset && r.resolution == res && r.kind == kind && r.method == method && r.threads == threads)
        return &r;
    return nullptr;
  }

  /// Measures OctoMap and every method and thread count on `d` at `res`. The repeats take turns
  /// (one run of each measurement, then the next round), so that a burst of load on the machine
  /// falls on one run of several measurements rather than on every run of one.
  void run(const Dataset& d, double res, const std::vector<Method>& methods, const std::vector<unsigned>& threads) {
    std::vector<Measurement> all;
    // OctoMap, serial.
    all.push_back({"batch", "octomap", 1, [&] {
                     octomap::OcTree tree(res);
                     Phases p;
                     for (const Scan& s : d.scans) {
                       octomap::KeySet free_cells, occupied_cells;
                       const auto t = Clock::now();
                       tree.computeUpdate(s.cloud, s.origin, free_cells, occupied_cells, -1);
                       p.batch += since(t);
                     }
                     p.total = p.batch;
                     return p;
                   }});
    if (insert) {
      all.push_back({"insert", "octomap", 1, [&] { return octomapInsert<octomap::OcTree>(d, res); }});
      all.push_back({"insert_color", "octomap", 1, [&] { return octomapInsert<octomap::ColorOcTree>(d, res); }});
      all.push_back({"insert_stamped", "octomap", 1, [&] { return octomapInsert<octomap::OcTreeStamped>(d, res); }});
    }
    // One updater per method and thread count, kept for all rounds, each checked against OctoMap
    // once before anything is timed.
    std::vector<Configured> updaters;
    for (const Method& m : methods)
      for (unsigned t : threads)
        updaters.push_back({m, t, std::make_unique<octobatch::Updater>(res, octobatch::Options().threads(t).method(m.method))});
    verify(d, res, updaters);
    std::vector<std::unique_ptr<octobatch::Batch>> batches;
    for (const Configured& c : updaters) {
      const Method& m = c.method;
      const unsigned t = c.threads;
      batches.push_back(std::make_unique<octobatch::Batch>());
      octobatch::Updater& updater = *c.updater;
      octobatch::Batch& batch = *batches.back();
      all.push_back({"batch", m.name, t, [&d, &updater, &batch] {
                       Phases p;
                       for (const Scan& s : d.scans) {
                         const auto start = Clock::now();
                         updater.computeUpdate(s.cloud, s.origin, nullptr, batch);
                         p.total += since(start);
                         const octobatch::BatchStats st = batch.stats();
                         p.distribute += st.distribute_seconds;
                       }
                       p.batch = p.total - p.distribute;
                       return p;
                     }});
      if (!insert) continue;
      all.push_back({"insert", m.name, t, [&d, &updater, res] {
                       return dropIn<octomap::OcTree>(d, res, updater, false);
                     }});
      if (m.method != octobatch::Method::Auto) continue;
      // Today's drop-in before applyBatch (updateNode per key), and the other tree types.
      all.push_back({"insert", "auto_per_key", t, [&d, &updater, res] {
                       return dropIn<octomap::OcTree>(d, res, updater, true);
                     }});
      all.push_back({"insert_color", m.name, t, [&d, &updater, res] {
                       return dropIn<octomap::ColorOcTree>(d, res, updater, false);
                     }});
      all.push_back({"insert_stamped", m.name, t, [&d, &updater, res] {
                       return dropIn<octomap::OcTreeStamped>(d, res, updater, false);
                     }});
    }
    std::vector<std::vector<Phases>> runs(all.size());
    for (unsigned r = 0; r < repeats; ++r)
      for (size_t i = 0; i < all.size(); ++i) runs[i].push_back(all[i].body());
    for (size_t i = 0; i < all.size(); ++i)
      rows.push_back(Row{d.name, all[i].kind, all[i].method, res, all[i].threads, medianOf(runs[i]), d.scans.size()});
  }

  /// Times the update of one tree by the same batches, scan after scan: updateNode per key in the
  /// batch's Morton order, updateNode per key in OctoMap's KeySet order, applyBatch, and with
  /// change detection on (its changed keys reset after each scan, as octomap_server does)
  /// updateNode per key in Morton order and applyBatch; returns the five medians in seconds.
  std::vector<double> applyOrder(const Dataset& d, double res) {
    std::vector<std::vector<double>> times(5);
    octobatch::Updater updater(res, octobatch::Options().threads(1));
    octobatch::Batch batch;
    for (unsigned r = 0; r < repeats; ++r) {
      octomap::OcTree a(res), b(res), c(res), e(res), f(res);
      e.enableChangeDetection(true);
      f.enableChangeDetection(true);
      double tm = 0, tk = 0, ta = 0, te = 0, tf = 0;
      for (const Scan& s : d.scans) {
        updater.computeUpdate(s.cloud, s.origin, nullptr, batch);
        octomap::KeySet free_cells, occupied_cells;
        batch.toKeySets(free_cells, occupied_cells);
        auto t = Clock::now();
        for (const auto& k : batch.free()) a.updateNode(k, false);
        for (const auto& k : batch.occupied()) a.updateNode(k, true);
        tm += since(t);
        t = Clock::now();
        for (const auto& k : free_cells) b.updateNode(k, false);
        for (const auto& k : occupied_cells) b.updateNode(k, true);
        tk += since(t);
        t = Clock::now();
        octobatch::applyBatch(c, batch);
        ta += since(t);
        t = Clock::now();
        for (const auto& k : batch.free()) e.updateNode(k, false);
        for (const auto& k : batch.occupied()) e.updateNode(k, true);
        te += since(t);
        t = Clock::now();
        octobatch::applyBatch(f, batch);
        tf += since(t);
        if (e.numChangesDetected() != f.numChangesDetected())
          throw std::runtime_error("applyBatch's changed keys differ from updateNode's");
        e.resetChangeDetection();
        f.resetChangeDetection();
      }
      if (!(a == c) || a.size() != c.size() || !(e == f))
        throw std::runtime_error("applyBatch's tree differs from updateNode's");
      const double all[] = {tm, tk, ta, te, tf};
      for (int i = 0; i < 5; ++i) times[i].push_back(all[i]);
    }
    std::vector<double> out;
    for (const auto& t : times) out.push_back(median(t));
    return out;
  }

 private:
  /// An updater of one method and thread count.
  struct Configured {
    Method method;
    unsigned threads;
    std::unique_ptr<octobatch::Updater> updater;
    std::string name() const { return method.name + " on " + std::to_string(threads) + " thread(s)"; }
  };

  /// Checks every measured result once against OctoMap's, before anything is timed, and throws
  /// on the first difference: each updater's batch of every scan against OctoMap's
  /// computeUpdate (the first updater's key for key, the others against the first's, since every
  /// method and thread count gives the same batch in the same order), and with `insert` each
  /// drop-in's tree against OctoMap's insert into the same tree type.
  void verify(const Dataset& d, double res, const std::vector<Configured>& updaters) const {
    std::ostringstream resolution;
    resolution << res;
    const std::string at = " (" + d.name + ", " + resolution.str() + " m)";
    {
      octomap::OcTree tree(res);
      octobatch::Batch batch;
      std::vector<octomap::OcTreeKey> free_keys, occupied_keys;
      for (size_t i = 0; i < d.scans.size(); ++i) {
        const Scan& s = d.scans[i];
        octomap::KeySet free_cells, occupied_cells;
        tree.computeUpdate(s.cloud, s.origin, free_cells, occupied_cells, -1);
        for (size_t u = 0; u < updaters.size(); ++u) {
          updaters[u].updater->computeUpdate(s.cloud, s.origin, nullptr, batch);
          const std::string what = updaters[u].name() + at + ", scan " + std::to_string(i);
          if (u == 0) {
            require(sameKeys(batch.free(), free_cells), what + ", free keys");
            require(sameKeys(batch.occupied(), occupied_cells), what + ", occupied keys");
            free_keys.assign(batch.free().begin(), batch.free().end());
            occupied_keys.assign(batch.occupied().begin(), batch.occupied().end());
          } else {
            const bool same =
                batch.free().size() == free_keys.size() && batch.occupied().size() == occupied_keys.size() &&
                std::equal(free_keys.begin(), free_keys.end(), batch.free().begin()) &&
                std::equal(occupied_keys.begin(), occupied_keys.end(), batch.occupied().begin());
            require(same ? "" : "the batch differs from " + updaters[0].name() + "'s", what);
          }
        }
      }
    }
    if (!insert) return;
    verifyTrees<octomap::OcTree>(d, res, updaters, "insert into an OcTree" + at, false);
    verifyTrees<octomap::ColorOcTree>(d, res, updaters, "insert into a ColorOcTree" + at, true);
    verifyTrees<octomap::OcTreeStamped>(d, res, updaters, "insert into an OcTreeStamped" + at, true);
  }

  /// The drop-in's trees of type TREE (every method's, or with `auto_only` those of Method::Auto)
  /// and, into an OcTree, Auto's updateNode per key, against OctoMap's insert; throws on a difference.
  template <class TREE>
  void verifyTrees(const Dataset& d, double res, const std::vector<Configured>& updaters, const std::string& what,
                   bool auto_only) const {
    TREE expected(res);
    octomapInsertInto(expected, d);
    for (const Configured& c : updaters) {
      const bool is_auto = c.method.method == octobatch::Method::Auto;
      if (auto_only && !is_auto) continue;
      for (bool per_key : {false, true}) {
        if (per_key && (auto_only || !is_auto)) continue;
        TREE tree(res);
        dropInInto(tree, d, *c.updater, per_key);
        require(sameTree(expected, tree), c.name() + (per_key ? ", updateNode per key, " : ", drop-in ") + what);
      }
    }
  }

  /// One thing to time: what it is, and one run of it over a dataset.
  struct Measurement {
    std::string kind, method;
    unsigned threads;
    std::function<Phases()> body;
  };
};

void printTables(const Bench& bench, const std::string& dataset, const std::vector<double>& resolutions,
                 const std::vector<Method>& methods, const std::vector<unsigned>& requested, unsigned cores,
                 double breakdown) {
  for (const std::string kind : {"insert", "batch"}) {
    if (!bench.find(dataset, resolutions[0], kind, "octomap", 1)) continue;
    for (double res : resolutions) {
      const Row* ref = bench.find(dataset, res, kind, "octomap", 1);
      if (!ref) continue;
      std::printf("\n%s, %.2f m: %s FPS (scans/s), x = ratio to OctoMap %s (serial) = %.2f FPS\n",
                  dataset.c_str(), res, kind == std::string("insert") ? "overall insertPointCloud" : "batching computeUpdate",
                  kind == std::string("insert") ? "insertPointCloud" : "computeUpdate", ref->fps());
      std::printf("%-12s", "threads");
      for (unsigned t : requested) std::printf(" %15u", t);
      std::printf("\n");
      for (const Method& m : methods) {
        std::printf("%-12s", m.name.c_str());
        for (unsigned t : requested) {
          const Row* r = t <= cores ? bench.find(dataset, res, kind, m.name, t) : nullptr;
          if (r)
            std::printf(" %7.2f %6.2fx", r->fps(), r->fps() / ref->fps());
          else
            std::printf(" %15s", t > cores ? "(> cores)" : "-");
        }
        std::printf("\n");
      }
      if (kind == std::string("insert")) {
        std::printf("%-12s", "auto/perkey");
        for (unsigned t : requested) {
          const Row* r = t <= cores ? bench.find(dataset, res, kind, "auto_per_key", t) : nullptr;
          if (r)
            std::printf(" %7.2f %6.2fx", r->fps(), r->fps() / ref->fps());
          else
            std::printf(" %15s", "-");
        }
        std::printf("   (the drop-in with updateNode per key instead of applyBatch)\n");
      }
    }
  }
  // The drop-in (auto, applyBatch) into each tree type, against OctoMap's insertPointCloud into
  // the same type.
  for (double res : resolutions) {
    if (!bench.find(dataset, res, "insert_color", "octomap", 1)) continue;
    std::printf("\n%s, %.2f m: drop-in insertPointCloud (auto) into each tree type, FPS, x = ratio to OctoMap's "
                "insertPointCloud into the same type\n",
                dataset.c_str(), res);
    std::printf("%-14s %9s", "tree", "OctoMap");
    for (unsigned t : requested)
      if (t <= cores) std::printf(" %12u thr", t);
    std::printf("\n");
    for (const auto& tk : kTreeKinds) {
      const Row* ref = bench.find(dataset, res, tk.first, "octomap", 1);
      if (!ref) continue;
      std::printf("%-14s %9.2f", tk.second.c_str(), ref->fps());
      for (unsigned t : requested) {
        const Row* r = t <= cores ? bench.find(dataset, res, tk.first, "auto", t) : nullptr;
        if (r) std::printf(" %8.2f %6.2fx", r->fps(), r->fps() / ref->fps());
      }
      std::printf("\n");
    }
  }
  // Fig.-3b-style breakdown at one resolution, largest measured thread count.
  unsigned tmax = 1;
  for (unsigned t : requested)
    if (t <= cores) tmax = std::max(tmax, t);
  const Row* ref = bench.find(dataset, breakdown, "insert", "octomap", 1);
  if (!ref) return;
  std::printf("\n%s, %.2f m: breakdown per scan [ms] (distribute / batch / update), %u threads\n", dataset.c_str(),
              breakdown, tmax);
  const double n = static_cast<double>(ref->scans);
  std::printf("%-12s %10.2f %10.2f %10.2f   total %8.2f\n", "octomap", 0.0, 1e3 * ref->phases.batch / n,
              1e3 * ref->phases.update / n, 1e3 * ref->phases.total / n);
  for (const Method& m : methods) {
    const Row* r = bench.find(dataset, breakdown, "insert", m.name, tmax);
    if (!r) continue;
    std::printf("%-12s %10.2f %10.2f %10.2f   total %8.2f   (batching %.2fx OctoMap's)\n", m.name.c_str(),
                1e3 * r->phases.distribute / n, 1e3 * r->phases.batch / n, 1e3 * r->phases.update / n,
                1e3 * r->phases.total / n, ref->phases.batch / (r->phases.distribute + r->phases.batch));
  }
}

/// The peak resident memory (kB) of a child process that runs `f` (from its fork, the peak reset
/// there through /proc/self/clear_refs, so that it counts what `f` adds to what is mapped).
long peakRss(const std::function<void()>& f) {
  std::fflush(stdout);
  int pipe_fd[2];
  if (pipe(pipe_fd) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    close(pipe_fd[0]);
    { std::ofstream("/proc/self/clear_refs") << "5"; }
    f();
    long kb = -1;
    std::ifstream status("/proc/self/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("VmHWM:", 0) == 0) kb = std::atol(line.c_str() + 6);
    if (write(pipe_fd[1], &kb, sizeof kb) != sizeof kb) _exit(1);
    _exit(0);
  }
  close(pipe_fd[1]);
  long kb = -1;
  if (pid < 0 || read(pipe_fd[0], &kb, sizeof kb) != sizeof kb) kb = -1;
  close(pipe_fd[0]);
  if (pid > 0) waitpid(pid, nullptr, 0);
  return kb;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> opt = {{"datasets", "corridor,scan,spherical"},
                                            {"resolutions", "0.05,0.1,0.2,0.6"},
                                            {"threads", "1,2,4,8,16,32"},
                                            {"repeats", "3"},
                                            {"scans", "1000000"},
                                            {"breakdown", "0.6"},
                                            {"csv", "bench.csv"},
                                            {"graph", "corridor.graph"},
                                            {"methods", "serial,shared,kd_midpoint,kd_balanced,auto"},
                                            {"data", OCTOMAP_DATA_DIR},
                                            {"rss", "0.05"},
                                            {"busy", "off"}};
  bool insert = true;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--no-insert") {
      insert = false;
    } else if (a.rfind("--", 0) == 0 && i + 1 < argc && opt.count(a.substr(2))) {
      opt[a.substr(2)] = argv[++i];
    } else {
      std::cerr << "usage: octobatch_bench [--datasets corridor,scan,spherical] [--resolutions 0.05,0.1,0.2,0.6]\n"
                   "  [--threads 1,2,4,8,16,32] [--repeats 3] [--scans N] [--breakdown 0.6] [--csv bench.csv]\n"
                   "  [--graph corridor.graph] [--methods serial,shared,kd_midpoint,kd_balanced,auto]\n"
                   "  [--data DIR] [--rss RES (peak memory at RES, 0: off)] [--no-insert]\n"
                   "  [--busy N (competing busy processes, 0: one per core)]\n";
      return 2;
    }
  }
  try {
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    std::vector<double> resolutions;
    for (const auto& r : split(opt["resolutions"])) resolutions.push_back(std::atof(r.c_str()));
    std::vector<unsigned> requested, threads;
    for (const auto& t : split(opt["threads"])) requested.push_back(static_cast<unsigned>(std::atoi(t.c_str())));
    for (unsigned t : requested)
      if (t <= cores) threads.push_back(t);
    std::vector<Method> methods;
    for (const auto& name : split(opt["methods"]))
      for (const Method& m : kMethods)
        if (m.name == name) methods.push_back(m);
    const size_t max_scans = std::strtoul(opt["scans"].c_str(), nullptr, 10);
    const std::string data = opt["data"];

    std::vector<Dataset> datasets;
    for (const auto& name : split(opt["datasets"])) {
      if (name == "corridor") {
        auto graph = corridor::load(opt["graph"], data + "/geb079.bt", data + "/scan.dat.bz2");
        datasets.push_back(fromGraph("corridor", *graph, max_scans));
      } else if (name == "scan") {
        datasets.push_back(Dataset{"scan", {Scan{text_scan::read(data + "/scan.dat.bz2"), octomap::point3d(0, 0, 0)}}});
      } else if (name == "spherical") {
        octomap::ScanGraph graph;
        if (!graph.readBinary(data + "/spherical_scan.graph")) throw std::runtime_error("cannot read spherical_scan.graph");
        datasets.push_back(fromGraph("spherical", graph, max_scans));
      } else {
        throw std::runtime_error("unknown dataset " + name);
      }
    }

    Bench bench;
    bench.repeats = static_cast<unsigned>(std::max(1, std::atoi(opt["repeats"].c_str())));
    bench.insert = insert;
    std::printf("octobatch %s benchmark: %u cores, medians of %u runs; OctoMap = Debian liboctomap (serial)\n",
                octobatch::version(), cores, bench.repeats);
    // Peak memory first, while the process holds nothing but the scans.
    const double rss_res = std::atof(opt["rss"].c_str());
    for (const Dataset& d : datasets) {
      if (rss_res <= 0) break;
      const unsigned t = threads.back();
      const long base = peakRss([] {});
      const long octomap_kb = peakRss([&] { octomapInsert<octomap::OcTree>(d, rss_res); });
      const long dropin_kb = peakRss([&] {
        octobatch::Updater updater(rss_res, octobatch::Options().threads(t));
        dropIn<octomap::OcTree>(d, rss_res, updater, false);
      });
      std::printf("%s, %.2f m: peak RSS of inserting every scan into one OcTree: OctoMap %.1f MB, drop-in "
                  "(auto, %u threads) %.1f MB (%.2fx); the process before either %.1f MB\n",
                  d.name.c_str(), rss_res, octomap_kb / 1024.0, t, dropin_kb / 1024.0,
                  double(dropin_kb) / double(octomap_kb), base / 1024.0);
    }
    const auto competitors = bench::Competitors::fromOption(opt["busy"]);
    for (const Dataset& d : datasets) {
      size_t points = 0;
      for (const Scan& s : d.scans) points += s.cloud.size();
      std::printf("dataset %s: %zu scans, %zu points per scan\n", d.name.c_str(), d.scans.size(),
                  d.scans.empty() ? 0 : points / d.scans.size());
      std::fflush(stdout);
      for (double res : resolutions) bench.run(d, res, methods, threads);
      printTables(bench, d.name, resolutions, methods, requested, cores, std::atof(opt["breakdown"].c_str()));
      std::printf("\n%s: applying the batches to one OcTree, scan after scan (1 thread): updateNode per key in "
                  "Morton order, per key in OctoMap's KeySet order, and applyBatch\n",
                  d.name.c_str());
      for (double res : resolutions) {
        const std::vector<double> t = bench.applyOrder(d, res);
        std::printf("  %.2f m: Morton %8.1f ms, KeySet %8.1f ms, applyBatch %8.1f ms: applyBatch %.2fx Morton, "
                    "%.2fx KeySet; Morton %.2fx KeySet\n",
                    res, 1e3 * t[0], 1e3 * t[1], 1e3 * t[2], t[0] / t[2], t[1] / t[2], t[1] / t[0]);
        std::printf("          with change detection: Morton %8.1f ms, applyBatch %8.1f ms: applyBatch %.2fx Morton\n",
                    1e3 * t[3], 1e3 * t[4], t[3] / t[4]);
      }
      std::fflush(stdout);
    }

    std::ofstream csv(opt["csv"]);
    csv << "dataset,resolution,kind,method,threads,scans,total_s,distribute_s,batch_s,update_s,fps\n";
    for (const Row& r : bench.rows)
      csv << r.dataset << ',' << r.resolution << ',' << r.kind << ',' << r.method << ',' << r.threads << ','
          << r.scans << ',' << r.phases.total << ',' << r.phases.distribute << ',' << r.phases.batch << ','
          << r.phases.update << ',' << r.fps() << '\n';
    std::printf("\nraw numbers: %s\n", opt["csv"].c_str());
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "octobatch_bench: " << e.what() << "\n";
    return 1;
  }
}

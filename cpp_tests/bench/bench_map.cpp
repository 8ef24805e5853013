// The Map benchmark: octobatch::Map against octomap::OcTree on the corridor set, in one process.
//
// For each resolution: OcTree::insertPointCloud over every scan (OctoMap, serial) and
// Map::insertPointCloud over the same scans on each thread count, end to end (medians of runs;
// the Map's batching and applying shown apart); memoryUsage() of both; then search and castRay
// on the finished maps and on geb079.bt (random seeded queries, the same for both), as times and
// ratios to OctoMap. Before each is timed, its result is checked once against OctoMap's (the
// Map's .ot bytes, every query's answer), and a difference stops the run with a message.
//
//   bench_map [--resolutions 0.05,0.1,0.2,0.6] [--threads 1,2] [--repeats 3] [--scans N]
//             [--queries 200000] [--graph corridor.graph] [--data DIR] [--busy N] [--rays 0.1]
//             [--kinds 0.1]
//
// --busy N runs N competing processes that spin for the whole run (0: one per core): the
// "busy machine" mode, in which a robot's other work takes the cores.
#include <octobatch/octomap.hpp>

#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "bench_util.hpp"
#include "corridor.hpp"

namespace {

using bench::graphScans;
using bench::median;
using bench::now;
using bench::otBytes;
using bench::Scan;
using bench::split;

/// Random queries inside a box around a tree (a tenth wider on each side).
struct Queries {
  std::vector<octomap::point3d> points, directions;
  std::vector<double> ranges;
  Queries(const octomap::OcTree& t, size_t n, unsigned seed) {
    double x0, y0, z0, x1, y1, z1;
    t.getMetricMin(x0, y0, z0);
    t.getMetricMax(x1, y1, z1);
    const double mx = 0.1 * (x1 - x0), my = 0.1 * (y1 - y0), mz = 0.1 * (z1 - z0);
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> nd;
    for (size_t i = 0; i < n; ++i) {
      points.emplace_back(float(x0 - mx + u(g) * (x1 - x0 + 2 * mx)), float(y0 - my + u(g) * (y1 - y0 + 2 * my)),
                          float(z0 - mz + u(g) * (z1 - z0 + 2 * mz)));
      directions.emplace_back(float(nd(g)), float(nd(g)), float(nd(g)));
      ranges.push_back(u(g) < 0.5 ? -1.0 : 1.0 + 20.0 * u(g));
    }
  }
};

struct QueryTimes {
  double octomap_search = 0, map_search = 0, octomap_ray = 0, map_ray = 0;
  long mismatches = 0;
};

/// The fastest of `runs` timings of `f`.
template <class F>
double fastest(unsigned runs, F&& f) {
  double best = 1e30;
  for (unsigned r = 0; r < runs; ++r) {
    const double t = now();
    f();
    best = std::min(best, now() - t);
  }
  return best;
}

/// Checks every query once on both before they are timed: the same search results and the same
/// castRay answers and end points; throws on the first difference.
void verifyQueries(const char* what, const octomap::OcTree& tree, const octobatch::Map& map, const Queries& q) {
  for (size_t i = 0; i < q.points.size(); ++i) {
    const octomap::OcTreeNode* n = tree.search(q.points[i]);
    const auto m = map.search(q.points[i]);
    if (bool(n) != bool(m) || (n && n->getLogOdds() != m.getLogOdds()))
      throw std::runtime_error(std::string(what) + ": search query " + std::to_string(i) +
                               " differs from OctoMap's; nothing is timed");
    octomap::point3d eo, em;
    const bool ho = tree.castRay(q.points[i], q.directions[i], eo, false, q.ranges[i]);
    const bool hm = map.castRay(q.points[i], q.directions[i], em, false, q.ranges[i]);
    if (ho != hm || !(eo == em))
      throw std::runtime_error(std::string(what) + ": castRay query " + std::to_string(i) +
                               " differs from OctoMap's; nothing is timed");
  }
}

QueryTimes timeQueries(const octomap::OcTree& tree, const octobatch::Map& map, const Queries& q) {
  QueryTimes r;
  long found_o = 0, found_m = 0;
  const unsigned runs = 3;
  r.octomap_search = fastest(runs, [&] {
    found_o = 0;
    for (const auto& p : q.points) found_o += tree.search(p) != nullptr;
  });
  r.map_search = fastest(runs, [&] {
    found_m = 0;
    for (const auto& p : q.points) found_m += bool(map.search(p));
  });
  r.mismatches += found_o != found_m;
  std::vector<octomap::point3d> eo(q.points.size()), em(q.points.size());
  long hit_o = 0, hit_m = 0;
  r.octomap_ray = fastest(runs, [&] {
    hit_o = 0;
    for (size_t i = 0; i < q.points.size(); ++i)
      hit_o += tree.castRay(q.points[i], q.directions[i], eo[i], false, q.ranges[i]);
  });
  r.map_ray = fastest(runs, [&] {
    hit_m = 0;
    for (size_t i = 0; i < q.points.size(); ++i)
      hit_m += map.castRay(q.points[i], q.directions[i], em[i], false, q.ranges[i]);
  });
  r.mismatches += hit_o != hit_m;
  for (size_t i = 0; i < eo.size(); ++i) r.mismatches += !(eo[i] == em[i]);
  return r;
}

void printQueries(const char* what, const QueryTimes& q, size_t n) {
  std::printf("  %-26s search: OctoMap %7.1f ns, Map %7.1f ns (%.2fx)   castRay: OctoMap %8.1f ns, Map %8.1f ns "
              "(%.2fx)%s\n",
              what, 1e9 * q.octomap_search / n, 1e9 * q.map_search / n, q.octomap_search / q.map_search,
              1e9 * q.octomap_ray / n, 1e9 * q.map_ray / n, q.octomap_ray / q.map_ray,
              q.mismatches ? "  MISMATCH" : "");
}

}  // namespace

/// A new OctoMap tree of `res`.
template <class T>
T* make(double res, std::true_type) {
  return new T(res);
}
/// A new octobatch map of `res` on 1 thread.
template <class T>
T* make(double res, std::false_type) {
  return new T(res, octobatch::Options().threads(1));
}

/// Seconds that inserting every scan into a new `T` of `res` takes, and the tree.
template <class T>
double insertAll(std::unique_ptr<T>& t, const std::vector<Scan>& scans, double res) {
  t.reset(make<T>(res, std::is_base_of<octomap::AbstractOcTree, T>()));
  const double t0 = now();
  for (const Scan& s : scans) t->insertPointCloud(s.cloud, s.origin);
  return now() - t0;
}

/// ColorMap and StampedMap beside Map (1 thread) and beside OctoMap's ColorOcTree and
/// OcTreeStamped, on the same scans, all five in each round; the ratios are per round.
void kinds(const std::vector<Scan>& scans, double res, unsigned rounds) {
  std::vector<double> color_map, stamped_map, color_octomap, stamped_octomap;
  bool color_equal = true;
  for (unsigned r = 0; r < rounds; ++r) {
    std::unique_ptr<octobatch::Map> m;
    std::unique_ptr<octobatch::ColorMap> c;
    std::unique_ptr<octobatch::StampedMap> st;
    std::unique_ptr<octomap::ColorOcTree> ct;
    std::unique_ptr<octomap::OcTreeStamped> stt;
    const double tm = insertAll(m, scans, res), tc = insertAll(c, scans, res), ts = insertAll(st, scans, res);
    const double tct = insertAll(ct, scans, res), tst = insertAll(stt, scans, res);
    color_map.push_back(tc / tm);
    stamped_map.push_back(ts / tm);
    color_octomap.push_back(tct / tc);
    stamped_octomap.push_back(tst / ts);
    // (The stamped trees are not compared: their stamps are the seconds of two different runs,
    // and only equal stamps prune. test_color_stamped compares them scan by scan.)
    color_equal = color_equal && c->writeToBuffer().str() == otBytes(*ct);
  }
  std::printf("\ncorridor %.2f m, 1 thread, medians of %u rounds' ratios: ColorMap time / Map time %.2f "
              "(%.2f-%.2f), StampedMap / Map %.2f (%.2f-%.2f); ColorMap %.2fx ColorOcTree, StampedMap %.2fx "
              "OcTreeStamped%s\n",
              res, rounds, median(color_map), *std::min_element(color_map.begin(), color_map.end()),
              *std::max_element(color_map.begin(), color_map.end()), median(stamped_map),
              *std::min_element(stamped_map.begin(), stamped_map.end()),
              *std::max_element(stamped_map.begin(), stamped_map.end()), median(color_octomap),
              median(stamped_octomap), color_equal ? "" : "  (ColorMap's .ot differed from ColorOcTree's)");
}

int main(int argc, char** argv) {
  std::map<std::string, std::string> opt = {{"resolutions", "0.05,0.1,0.2,0.6"},
                                            {"threads", "1,2"},
                                            {"repeats", "3"},
                                            {"octomap-repeats", ""},
                                            {"scans", "1000000"},
                                            {"queries", "200000"},
                                            {"graph", "corridor.graph"},
                                            {"data", OCTOMAP_DATA_DIR},
                                            {"busy", "off"},
                                            {"rays", "0.1"},
                                            {"kinds", "0.1"}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && i + 1 < argc && opt.count(a.substr(2))) {
      opt[a.substr(2)] = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: bench_map [--resolutions 0.05,0.1,0.2,0.6] [--threads 1,2] [--repeats 3]\n"
                   "  [--octomap-repeats N (default: --repeats)] [--scans N]\n"
                   "  [--queries 200000] [--graph corridor.graph] [--data DIR] [--busy N (0: one per core)]\n"
                   "  [--rays RES (insertPointCloudRays on scan.dat at RES, 0: off)]\n"
                   "  [--kinds RES (ColorMap and StampedMap beside Map on the corridor set at RES, 0: off)]\n");
      return 2;
    }
  }
  try {
    const std::string data = opt["data"];
    auto graph = corridor::load(opt["graph"], data + "/geb079.bt", data + "/scan.dat.bz2");
    const std::vector<Scan> scans = graphScans(*graph, std::strtoul(opt["scans"].c_str(), nullptr, 10));
    size_t points = 0;
    for (const Scan& s : scans) points += s.cloud.size();
    const unsigned repeats = unsigned(std::max(1, std::atoi(opt["repeats"].c_str())));
    const unsigned octomap_repeats =
        opt["octomap-repeats"].empty() ? repeats : unsigned(std::max(1, std::atoi(opt["octomap-repeats"].c_str())));
    const size_t nq = std::strtoul(opt["queries"].c_str(), nullptr, 10);
    std::printf("octobatch %s Map benchmark: %u cores, corridor set %zu scans, %zu points, medians of %u runs\n",
                octobatch::version(), std::thread::hardware_concurrency(), scans.size(), points, repeats);
    const auto competitors = bench::Competitors::fromOption(opt["busy"]);

    for (const std::string& rs : split(opt["resolutions"])) {
      const double res = std::atof(rs.c_str());
      std::vector<double> to;
      std::unique_ptr<octomap::OcTree> tree;
      for (unsigned r = 0; r < octomap_repeats; ++r) {
        tree.reset(new octomap::OcTree(res));
        const double t = now();
        for (const Scan& s : scans) tree->insertPointCloud(s.cloud, s.origin);
        to.push_back(now() - t);
      }
      const double octomap_s = median(to);
      const std::string expected = otBytes(*tree);
      std::printf("\ncorridor %.2f m: OcTree::insertPointCloud %.3f s (%.2f scans/s), %zu nodes, memoryUsage %.1f MB\n",
                  res, octomap_s, scans.size() / octomap_s, tree->size(), tree->memoryUsage() / 1e6);
      std::unique_ptr<octobatch::Map> last;
      std::vector<unsigned> counts;
      for (const std::string& ts : split(opt["threads"])) {
        const unsigned threads = unsigned(std::atoi(ts.c_str()));
        counts.push_back(threads);
        // Checked once against OctoMap's tree before it is timed.
        octobatch::Map check(res, octobatch::Options().threads(threads));
        for (const Scan& s : scans) check.insertPointCloud(s.cloud, s.origin);
        if (check.writeToBuffer().str() != expected)
          throw std::runtime_error("Map::insertPointCloud on " + std::to_string(threads) + " thread(s) at " + rs +
                                   " m: the map's .ot bytes differ from OcTree::insertPointCloud's; nothing is "
                                   "timed");
      }
      // The thread counts take turns within each repeat, so that a change in the machine's load
      // during the run falls on all of them alike.
      struct Times {
        std::vector<double> map, apply, dist, cast, merge;
        bool equal = true;
      };
      std::vector<Times> times(counts.size());
      for (unsigned r = 0; r < repeats; ++r) {
        for (size_t c = 0; c < counts.size(); ++c) {
          last.reset(new octobatch::Map(res, octobatch::Options().threads(counts[c])));
          double apply = 0, dist = 0, cast = 0, merge = 0;
          const double t = now();
          for (const Scan& s : scans) {
            last->insertPointCloud(s.cloud, s.origin);
            apply += last->lastApplySeconds();
            const octobatch::BatchStats b = last->lastBatchStats();
            dist += b.distribute_seconds;
            cast += b.batch_seconds;
            merge += b.merge_seconds;
          }
          Times& tc = times[c];
          tc.map.push_back(now() - t);
          tc.apply.push_back(apply);
          tc.dist.push_back(dist);
          tc.cast.push_back(cast);
          tc.merge.push_back(merge);
          tc.equal = tc.equal && last->writeToBuffer().str() == expected;
        }
      }
      for (size_t c = 0; c < counts.size(); ++c) {
        Times& tc = times[c];
        const double map_s = median(tc.map), apply_s = median(tc.apply);
        std::printf("  Map::insertPointCloud %2u thread%s %.3f s (batch %.3f = prepare %.3f + cast %.3f + merge %.3f;"
                    " apply %.3f): %6.2fx OctoMap%s\n",
                    counts[c], counts[c] == 1 ? " " : "s", map_s, map_s - apply_s, median(tc.dist), median(tc.cast),
                    median(tc.merge), apply_s, octomap_s / map_s, tc.equal ? "" : "  NOT EQUAL");
      }
      if (last)
        std::printf("  memoryUsage: Map %.1f MB, OcTree %.1f MB (%.2fx)\n", last->memoryUsage() / 1e6,
                    tree->memoryUsage() / 1e6, double(last->memoryUsage()) / tree->memoryUsage());
      if (last && nq) {
        const Queries q(*tree, nq, 7);
        verifyQueries("queries on this map", *tree, *last, q);
        printQueries("queries on this map", timeQueries(*tree, *last, q), nq);
      }
    }
    const double rays_res = std::atof(opt["rays"].c_str());
    if (rays_res > 0) {
      // OctoMap 1.9's insertPointCloudRays (ray after ray, key by key) on scan.dat, 1 thread; the
      // two alternate, round by round, and each round gives a ratio (this machine's speed drifts
      // between rounds more than between two calls in one round).
      const octomap::Pointcloud scan = text_scan::read(data + "/scan.dat.bz2");
      const octomap::point3d origin(0, 0, 0);
      std::vector<unsigned> counts;
      for (const std::string& ts : split(opt["threads"])) counts.push_back(unsigned(std::atoi(ts.c_str())));
      std::vector<double> to;
      std::vector<std::vector<double>> tm(counts.size()), ratio(counts.size());
      for (unsigned r = 0; r < std::max(repeats, octomap_repeats); ++r) {
        octomap::OcTree t(rays_res);
        double t0 = now();
        t.insertPointCloudRays(scan, origin);
        to.push_back(now() - t0);
        for (size_t c = 0; c < counts.size(); ++c) {
          octobatch::Map m(rays_res, octobatch::Options().threads(counts[c]));
          t0 = now();
          m.insertPointCloudRays(scan, origin);
          tm[c].push_back(now() - t0);
          ratio[c].push_back(to.back() / tm[c].back());
          if (m.writeToBuffer().str() != otBytes(t))
            throw std::runtime_error("Map::insertPointCloudRays differs from OcTree's; its time is void");
        }
      }
      std::printf("\nscan.dat %.2f m, %zu points: OcTree::insertPointCloudRays %.3f s\n", rays_res, scan.size(),
                  median(to));
      for (size_t c = 0; c < counts.size(); ++c) {
        std::vector<double>& q = ratio[c];
        std::sort(q.begin(), q.end());
        std::printf("  Map::insertPointCloudRays %2u thread%s %.3f s: %.2fx OctoMap (median of %zu rounds' ratios; "
                    "%.2fx to %.2fx)\n",
                    counts[c], counts[c] == 1 ? " " : "s", median(tm[c]), median(q), q.size(), q.front(), q.back());
      }
    }
    const double kinds_res = std::atof(opt["kinds"].c_str());
    if (kinds_res > 0) kinds(scans, kinds_res, std::max(repeats, octomap_repeats));
    if (nq) {
      octomap::OcTree geb(0.1);
      if (!geb.readBinary(data + "/geb079.bt")) throw std::runtime_error("cannot read geb079.bt");
      octobatch::Map map(0.1);
      map.readBinary(data + "/geb079.bt");
      std::printf("\n");
      const Queries q(geb, nq, 11);
      verifyQueries("queries on geb079.bt", geb, map, q);
      printQueries("queries on geb079.bt", timeQueries(geb, map, q), nq);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_map: %s\n", e.what());
    return 1;
  }
  return 0;
}

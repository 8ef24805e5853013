// The Bonxai comparison: octobatch::Map against Bonxai's ProbabilisticMap (the fastest inexact
// map) and octomap::OcTree, in one process, on the same scans. Built only where CMake is given a
// Bonxai checkout (-DOCTOBATCH_BENCH_BONXAI_DIR=...); the project holds none of Bonxai's code.
//
// For each data set (scan.dat, spherical_scan.graph, the corridor set) and resolution:
// OcTree::insertPointCloud over every scan (--octomap-repeats runs; its .ot bytes check the Map's
// first run), then --repeats rounds, each timing Bonxai's insertPointCloud over every scan and
// Map::insertPointCloud on each thread count, in turn. Each round gives the ratio Map time /
// Bonxai time (below 1: the Map is faster); the median and the spread of the rounds' ratios are
// printed, with the median times and the memory after the last scan. Bonxai's insertPointCloud
// needs a positive max range: it gets 1e4 m (no ray of these sets is that long), the Map and
// OctoMap -1 (none).
//
//   bench_bonxai [--datasets scan.dat,spherical,corridor] [--resolutions 0.05,0.1,0.2,0.6]
//                [--threads 1,2] [--repeats 5] [--octomap-repeats 1] [--scans 16]
//                [--graph corridor.graph] [--data DIR]
#include <octobatch/octomap.hpp>

#include <bonxai_map/probabilistic_map.hpp>
#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../../examples/text_scan.hpp"
#include "bench_util.hpp"
#include "corridor.hpp"

namespace {

using bench::graphScans;
using bench::median;
using bench::now;
using bench::otBytes;
using bench::Scan;
using bench::split;

/// Bonxai's max range for rays that have none.
const double kBonxaiMaxRange = 1e4;

/// A scan as Bonxai takes it.
struct BonxaiScan {
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d origin;
};

std::vector<BonxaiScan> forBonxai(const std::vector<Scan>& scans) {
  std::vector<BonxaiScan> out;
  for (const Scan& s : scans) {
    BonxaiScan b;
    for (const octomap::point3d& p : s.cloud) b.points.emplace_back(p.x(), p.y(), p.z());
    b.origin = Eigen::Vector3d(s.origin.x(), s.origin.y(), s.origin.z());
    out.push_back(std::move(b));
  }
  return out;
}

/// "low to high" of the sorted values.
std::string spread(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  char b[64];
  std::snprintf(b, sizeof b, "%.2f to %.2f", v.front(), v.back());
  return b;
}

void run(const std::string& name, const std::vector<Scan>& scans, double res, const std::vector<unsigned>& threads,
         unsigned repeats, unsigned octomap_repeats) {
  const std::vector<BonxaiScan> bscans = forBonxai(scans);
  std::vector<double> to;
  std::unique_ptr<octomap::OcTree> tree;
  for (unsigned r = 0; r < octomap_repeats; ++r) {
    tree.reset(new octomap::OcTree(res));
    const double t = now();
    for (const Scan& s : scans) tree->insertPointCloud(s.cloud, s.origin);
    to.push_back(now() - t);
  }
  const std::string expected = otBytes(*tree);
  std::vector<double> tb;
  std::vector<std::vector<double>> tm(threads.size()), ratio(threads.size());
  size_t bonxai_bytes = 0, map_bytes = 0;
  for (unsigned r = 0; r < repeats; ++r) {
    Bonxai::ProbabilisticMap b(res);
    double t = now();
    for (const BonxaiScan& s : bscans) b.insertPointCloud(s.points, s.origin, kBonxaiMaxRange);
    tb.push_back(now() - t);
    bonxai_bytes = b.grid().memUsage();
    for (size_t c = 0; c < threads.size(); ++c) {
      octobatch::Map m(res, octobatch::Options().threads(threads[c]));
      t = now();
      for (const Scan& s : scans) m.insertPointCloud(s.cloud, s.origin);
      tm[c].push_back(now() - t);
      ratio[c].push_back(tm[c].back() / tb.back());
      map_bytes = m.memoryUsage();
      if (r == 0 && m.writeToBuffer().str() != expected)
        throw std::runtime_error(name + ": the Map's .ot bytes differ from OcTree::insertPointCloud's");
    }
  }
  const double octomap_s = median(to), bonxai_s = median(tb);
  std::printf("\n%s %.2f m, %zu scans: OcTree %.3f s, Bonxai %.3f s (%.2fx OctoMap); memory: OcTree %.1f MB, "
              "Bonxai %.1f MB, Map %.1f MB\n",
              name.c_str(), res, scans.size(), octomap_s, bonxai_s, octomap_s / bonxai_s,
              tree->memoryUsage() / 1e6, bonxai_bytes / 1e6, map_bytes / 1e6);
  for (size_t c = 0; c < threads.size(); ++c)
    std::printf("  Map %2u thread%s %.3f s (%6.2fx OctoMap): Map / Bonxai %.2f (rounds %s)\n", threads[c],
                threads[c] == 1 ? " " : "s", median(tm[c]), octomap_s / median(tm[c]), median(ratio[c]),
                spread(ratio[c]).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> opt = {{"datasets", "scan.dat,spherical,corridor"},
                                            {"resolutions", "0.05,0.1,0.2,0.6"},
                                            {"threads", "1,2"},
                                            {"repeats", "5"},
                                            {"octomap-repeats", "1"},
                                            {"scans", "16"},
                                            {"graph", "corridor.graph"},
                                            {"data", OCTOMAP_DATA_DIR}};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) == 0 && i + 1 < argc && opt.count(a.substr(2))) {
      opt[a.substr(2)] = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: bench_bonxai [--datasets scan.dat,spherical,corridor] [--resolutions 0.05,0.1,0.2,0.6]\n"
                   "  [--threads 1,2] [--repeats 5] [--octomap-repeats 1] [--scans 16] [--graph corridor.graph]\n"
                   "  [--data DIR]\n");
      return 2;
    }
  }
  try {
    const std::string data = opt["data"];
    const unsigned repeats = unsigned(std::max(1, std::atoi(opt["repeats"].c_str())));
    const unsigned octomap_repeats = unsigned(std::max(1, std::atoi(opt["octomap-repeats"].c_str())));
    const size_t max_scans = std::strtoul(opt["scans"].c_str(), nullptr, 10);
    std::vector<unsigned> threads;
    for (const std::string& t : split(opt["threads"])) threads.push_back(unsigned(std::atoi(t.c_str())));
    std::printf("octobatch %s against Bonxai: %u cores, medians of %u rounds (ratios per round), Bonxai's max "
                "range %.0f m\n",
                octobatch::version(), std::thread::hardware_concurrency(), repeats, kBonxaiMaxRange);
    for (const std::string& set : split(opt["datasets"])) {
      std::vector<Scan> scans;
      if (set == "scan.dat") {
        scans.push_back(Scan{text_scan::read(data + "/scan.dat.bz2"), octomap::point3d(0, 0, 0)});
      } else if (set == "spherical") {
        octomap::ScanGraph graph;
        if (!graph.readBinary(data + "/spherical_scan.graph")) throw std::runtime_error("cannot read spherical_scan.graph");
        scans = graphScans(graph, max_scans);
      } else if (set == "corridor") {
        auto graph = corridor::load(opt["graph"], data + "/geb079.bt", data + "/scan.dat.bz2");
        scans = graphScans(*graph, max_scans);
      } else {
        throw std::runtime_error("unknown data set '" + set + "' (scan.dat, spherical, corridor)");
      }
      for (const std::string& rs : split(opt["resolutions"]))
        run(set, scans, std::atof(rs.c_str()), threads, repeats, octomap_repeats);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_bonxai: %s\n", e.what());
    return 1;
  }
  return 0;
}

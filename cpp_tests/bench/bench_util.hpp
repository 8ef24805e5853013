// Small helpers shared by the benchmark programs (octobatch_bench, bench_map, bench_bonxai).
#ifndef OCTOBATCH_BENCH_UTIL_HPP
#define OCTOBATCH_BENCH_UTIL_HPP

#include <octomap/OcTree.h>
#include <octomap/Pointcloud.h>
#include <octomap/ScanGraph.h>

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace bench {

/// The median of `v` (0 for none).
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n == 0 ? 0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

/// The non-empty items of a comma-separated list.
inline std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

/// One scan in the world frame and its sensor origin.
struct Scan {
  octomap::Pointcloud cloud;
  octomap::point3d origin;
};

/// Seconds on the steady clock.
inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// The .ot bytes of an OctoMap tree (its write()).
template <class TREE>
std::string otBytes(const TREE& t) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  t.write(s);
  return s.str();
}

/// The first `max_scans` scans of a graph in the world frame.
inline std::vector<Scan> graphScans(octomap::ScanGraph& graph, size_t max_scans) {
  std::vector<Scan> scans;
  for (octomap::ScanNode* node : graph) {
    if (scans.size() >= max_scans) break;
    Scan s{*node->scan, node->pose.trans()};
    s.cloud.transform(node->pose);
    scans.push_back(std::move(s));
  }
  return scans;
}

/// The benchmark's "busy machine" mode: `n` competing processes, each spinning on the CPU for as
/// long as this object lives, as a robot's other nodes load its cores. They are killed (also when
/// the benchmark dies: PR_SET_PDEATHSIG) and reaped when it is destroyed.
class Competitors {
 public:
  explicit Competitors(unsigned n) {
    for (unsigned i = 0; i < n; ++i) {
      const pid_t pid = fork();
      if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        // A session of its own, as another service of a robot runs: with the scheduler's
        // autogroups, processes of the benchmark's own session would share its CPU share.
        setsid();
        volatile unsigned long spin = 0;
        for (;;) spin = spin + 1;
      }
      if (pid > 0) pids_.push_back(pid);
    }
  }
  ~Competitors() {
    for (pid_t pid : pids_) kill(pid, SIGKILL);
    for (pid_t pid : pids_) waitpid(pid, nullptr, 0);
  }
  Competitors(const Competitors&) = delete;
  Competitors& operator=(const Competitors&) = delete;

  /// How many run.
  size_t size() const { return pids_.size(); }

  /// The competitors that the option `--busy` asks for: none for "off", one per core for 0, else
  /// that many; announced on stdout.
  static std::unique_ptr<Competitors> fromOption(const std::string& busy) {
    if (busy == "off") return nullptr;
    const long n = std::atol(busy.c_str());
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    auto c = std::make_unique<Competitors>(n > 0 ? static_cast<unsigned>(n) : cores);
    std::printf("busy machine: %zu competing processes, each in a session of its own, spin on the %u cores for the whole run\n", c->size(), cores);
    return c;
  }

 private:
  std::vector<pid_t> pids_;
};

}  // namespace bench

#endif

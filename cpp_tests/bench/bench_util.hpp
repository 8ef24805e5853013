// Small helpers shared by the benchmark programs (octobatch_bench, bench_map).
#ifndef OCTOBATCH_BENCH_UTIL_HPP
#define OCTOBATCH_BENCH_UTIL_HPP

#include <octomap/Pointcloud.h>

#include <algorithm>
#include <sstream>
#include <string>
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

}  // namespace bench

#endif

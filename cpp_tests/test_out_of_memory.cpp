// Running out of memory is a status, not an abort: in fork()ed children whose address space is
// limited (RLIMIT_AS, a little above what they use), a scan whose rays cross far more cells than
// fit, and key lists that need far more nodes than fit, must give OB_OUT_OF_MEMORY, for 1 and 2
// threads; the handle must then work on: the updater's next batch is right; the map is unchanged
// where memory ran out before its nodes changed (in the batch), else cleared (empty), and takes
// the next scan as a map of that history does.
#include "child.hpp"
#include "common.hpp"

#include <octobatch/octobatch.h>

#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace {

/// Limits this process's address space to what it maps now plus `extra` bytes.
bool limitMemory(size_t extra) {
  unsigned long pages = 0;
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return false;
  const bool read = std::fscanf(f, "%lu", &pages) == 1;
  std::fclose(f);
  if (!read) return false;
  const rlimit limit{pages * sysconf(_SC_PAGESIZE) + extra, RLIM_INFINITY};
  return setrlimit(RLIMIT_AS, &limit) == 0;
}

/// `n` points on a sphere of `radius` metres around the origin: at 1 mm cells, each ray crosses
/// tens of thousands of cells, nearly all of them its own.
std::vector<float> sphere(size_t n, float radius) {
  std::vector<float> xyz;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (size_t i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z), a = golden * i;
    for (double c : {r * std::cos(a), r * std::sin(a), z}) xyz.push_back(static_cast<float>(radius * c));
  }
  return xyz;
}

const float kOrigin[3] = {0, 0, 0};
const std::vector<float> kSmall = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0.5f, 0.5f, 0.5f};

/// Prints what a call returned, and whether it was OB_OUT_OF_MEMORY with a message.
bool outOfMemory(const std::string& what, ob_status s) {
  std::printf("%s: %s (%s)\n", what.c_str(), ob_status_str(s), ob_last_error_message());
  return s == OB_OUT_OF_MEMORY && std::string(ob_last_error_message()).find("out of memory") == 0;
}

/// The free and occupied key counts of a batch.
std::pair<size_t, size_t> counts(const ob_batch* b) {
  const ob_key* keys = nullptr;
  size_t n_free = 0, n_occupied = 0;
  if (ob_batch_free_cells(b, &keys, &n_free) != OB_OK) return {0, 0};
  if (ob_batch_occupied_cells(b, &keys, &n_occupied) != OB_OK) return {0, 0};
  return {n_free, n_occupied};
}

/// An updater's batch of a scan that does not fit; then of one that does.
bool updaterRunsOut(const ob_options& options) {
  ob_updater* u = nullptr;
  ob_batch *big = nullptr, *small = nullptr;
  if (ob_updater_new(0.001, &options, &u) != OB_OK || ob_batch_new(&big) != OB_OK || ob_batch_new(&small) != OB_OK)
    return false;
  if (ob_updater_compute_update(u, kSmall.data(), 4, kOrigin, nullptr, nullptr, small) != OB_OK) return false;
  const auto expected = counts(small);
  const std::vector<float> cloud = sphere(4000, 30);
  if (!limitMemory(192u << 20)) return false;
  bool ok = outOfMemory("updater", ob_updater_compute_update(u, cloud.data(), cloud.size() / 3, kOrigin, nullptr, nullptr, big));
  ok = ok && counts(big) == std::make_pair(size_t{0}, size_t{0});
  // The updater works on.
  ok = ok && ob_updater_compute_update(u, kSmall.data(), 4, kOrigin, nullptr, nullptr, small) == OB_OK &&
       counts(small) == expected;
  ob_batch_free(big);
  ob_batch_free(small);
  ob_updater_free(u);
  return ok;
}

/// The .bt bytes of a map, or "" on failure.
std::string btOf(ob_map* m) {
  ob_bytes* bytes = nullptr;
  const uint8_t* data = nullptr;
  size_t n = 0;
  if (ob_map_write_binary_const_buffer(m, &bytes) != OB_OK || ob_bytes_view(bytes, &data, &n) != OB_OK) return "";
  std::string out(reinterpret_cast<const char*>(data), n);
  ob_bytes_free(bytes);
  return out;
}

/// A map's insert of a scan that does not fit, or its update of key lists that do not: the map is
/// unchanged or cleared, and then takes a scan as a map of that history does.
bool mapRunsOut(const ob_options& options, bool keys) {
  ob_map *m = nullptr, *once = nullptr, *twice = nullptr;
  for (ob_map** map : {&m, &once, &twice})
    if (ob_map_new(0.001, &options, map) != OB_OK) return false;
  const auto insertSmall = [&](ob_map* map) {
    return ob_map_insert_point_cloud(map, kSmall.data(), 4, kOrigin, nullptr, -1, false, false) == OB_OK;
  };
  if (!insertSmall(m) || !insertSmall(once) || !insertSmall(twice) || !insertSmall(twice)) return false;
  const std::string before = btOf(m), afterClear = btOf(once), afterNothing = btOf(twice);
  std::vector<float> cloud;
  std::vector<ob_key> free;
  if (keys) {
    // Keys spread over the whole key range: each needs nodes of its own at most depths.
    std::mt19937 rng(7);
    free.resize(3u << 20);
    for (ob_key& k : free)
      for (uint16_t& c : k.k) c = static_cast<uint16_t>(rng());
  } else {
    cloud = sphere(4000, 30);
  }
  if (!limitMemory(192u << 20)) return false;
  const ob_status s = keys ? ob_map_update_keys(m, free.data(), free.size(), nullptr, 0, false)
                           : ob_map_insert_point_cloud(m, cloud.data(), cloud.size() / 3, kOrigin, nullptr, -1, false, false);
  bool ok = outOfMemory(keys ? "map update_keys" : "map insert", s);
  size_t size = 1;
  ok = ok && ob_map_size(m, &size) == OB_OK;
  const bool unchanged = btOf(m) == before;
  std::printf("  the map is %s\n", unchanged ? "unchanged" : size == 0 ? "cleared" : "neither unchanged nor cleared");
  ok = ok && (unchanged || size == 0);
  // Key lists this large always get to the nodes.
  ok = ok && !(keys && unchanged);
  ok = ok && insertSmall(m) && btOf(m) == (unchanged ? afterNothing : afterClear);
  for (ob_map* map : {m, once, twice}) ob_map_free(map);
  return ok;
}

}  // namespace

int main() {
  long cases = 0;
  for (uint32_t threads : {1u, 2u}) {
    ob_options options = ob_options_default();
    options.threads = threads;
    const std::string t = test::str(" (", threads, " threads)");
    ++cases;
    test::inChild("updater" + t, [&] { return updaterRunsOut(options); }, 120);
    ++cases;
    test::inChild("map insert" + t, [&] { return mapRunsOut(options, false); }, 120);
    ++cases;
    test::inChild("map update_keys" + t, [&] { return mapRunsOut(options, true); }, 120);
  }
  std::printf("out of memory: %ld cases, %ld failures\n", cases, test::failureCount());
  return test::result();
}

// Bad input through the C ABI and the C++ layer: every function given NULL handles, NULL buffers,
// NaN/inf and out-of-range values returns the documented status with a non-empty
// ob_last_error_message(), never crashes, and leaves its outputs (and an existing batch) untouched
// on failure. Non-strict scans skip NaN/inf/out-of-range points exactly as
// octomap::OcTree::computeUpdate does, which the key sets are compared against.
#include <octobatch/octomap.hpp>

#include <octomap/OcTree.h>

#include <dirent.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

namespace {

int g_failures = 0;
int g_checks = 0;

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();
const double kResolution = 0.1;
const double kPi = 3.14159265358979323846;

#define CHECK(cond)                                                              \
  do {                                                                           \
    ++g_checks;                                                                  \
    if (!(cond)) {                                                               \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++g_failures;                                                              \
    }                                                                            \
  } while (0)

// A failing call whose message is known, so that a later check can tell whether the call under
// test replaced the message with its own.
const char* const kPrimeMark = "98765.4321";
void prime_last_error() {
  ob_updater* u = nullptr;
  ob_status s = ob_updater_new(-98765.4321, nullptr, &u);
  if (s != OB_INVALID_ARGUMENT || u != nullptr ||
      std::strstr(ob_last_error_message(), kPrimeMark) == nullptr) {
    std::fprintf(stderr, "priming the last error failed (status %s, message \"%s\")\n",
                 ob_status_str(s), ob_last_error_message());
    ++g_failures;
  }
}

void report_status(ob_status got, ob_status want, const char* call, int line) {
  ++g_checks;
  if (got != want) {
    std::fprintf(stderr, "%s:%d: %s returned %s, expected %s (message: \"%s\")\n", __FILE__, line,
                 call, ob_status_str(got), ob_status_str(want), ob_last_error_message());
    ++g_failures;
    return;
  }
  if (want == OB_OK) return;
  const char* m = ob_last_error_message();
  ++g_checks;
  if (m == nullptr || m[0] == '\0') {
    std::fprintf(stderr, "%s:%d: %s failed with an empty ob_last_error_message()\n", __FILE__,
                 line, call);
    ++g_failures;
  } else if (std::strstr(m, kPrimeMark) != nullptr) {
    std::fprintf(stderr, "%s:%d: %s failed without setting ob_last_error_message()\n", __FILE__,
                 line, call);
    ++g_failures;
  }
}

// EXPECT_FAIL(call, status): the call returns `status` and sets its own non-empty message.
#define EXPECT_FAIL(call, status)                  \
  do {                                             \
    prime_last_error();                            \
    ob_status got_ = (call);                       \
    report_status(got_, (status), #call, __LINE__); \
  } while (0)
#define EXPECT_OK(call) report_status((call), OB_OK, #call, __LINE__)

// Sentinels that outputs are pre-filled with; a failing call must leave them as they are.
ob_updater* const kUpdaterSentinel = reinterpret_cast<ob_updater*>(std::uintptr_t(0xDEAD0001));
const std::size_t kCountSentinel = 0xDEADBEEF;
const double kDoubleSentinel = -4242.25;
const float kFloatSentinel = -777.5f;
const std::uint16_t kKeySentinel = 0xBEEF;

// Silences OctoMap's warnings on std::cerr ("coordinates ... out of bounds") while it lives.
class QuietOctoMap {
 public:
  QuietOctoMap() : old_(std::cerr.rdbuf(nullptr)) {}
  ~QuietOctoMap() { std::cerr.rdbuf(old_); }

 private:
  std::streambuf* old_;
};

bool stats_equal(const ob_batch_stats& a, const ob_batch_stats& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

typedef std::tuple<unsigned, unsigned, unsigned> KeyTuple;
typedef std::set<KeyTuple> KeyTupleSet;

KeyTupleSet to_set(const ob_key* keys, std::size_t n) {
  KeyTupleSet s;
  for (std::size_t i = 0; i < n; ++i) s.insert(KeyTuple(keys[i].k[0], keys[i].k[1], keys[i].k[2]));
  return s;
}

KeyTupleSet to_set(const octomap::KeySet& keys) {
  KeyTupleSet s;
  for (const octomap::OcTreeKey& k : keys) s.insert(KeyTuple(k[0], k[1], k[2]));
  return s;
}

// A copy of everything a batch holds, to check that a failing call left it alone.
struct BatchSnapshot {
  std::vector<ob_key> free_keys, occupied_keys;
  const ob_key* free_ptr = nullptr;
  const ob_key* occupied_ptr = nullptr;
  ob_batch_stats stats;

  explicit BatchSnapshot(const ob_batch* b) {
    std::memset(&stats, 0, sizeof stats);
    std::size_t nf = 0, no = 0;
    if (ob_batch_free_cells(b, &free_ptr, &nf) != OB_OK ||
        ob_batch_occupied_cells(b, &occupied_ptr, &no) != OB_OK ||
        ob_batch_get_stats(b, &stats) != OB_OK) {
      std::fprintf(stderr, "BatchSnapshot: reading the batch failed: %s\n", ob_last_error_message());
      ++g_failures;
      return;
    }
    free_keys.assign(free_ptr, free_ptr + nf);
    occupied_keys.assign(occupied_ptr, occupied_ptr + no);
  }

  bool operator==(const BatchSnapshot& o) const {
    auto same = [](const std::vector<ob_key>& a, const std::vector<ob_key>& b) {
      return a.size() == b.size() &&
             (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(ob_key)) == 0);
    };
    return same(free_keys, o.free_keys) && same(occupied_keys, o.occupied_keys) &&
           free_ptr == o.free_ptr && occupied_ptr == o.occupied_ptr && stats_equal(stats, o.stats);
  }
};

// A small scan around the origin: points on a sphere of radius ~2 m.
std::vector<float> good_scan() {
  std::vector<float> xyz;
  for (int i = 0; i < 12; ++i) {
    for (int j = 0; j < 8; ++j) {
      const double az = 2.0 * kPi * i / 12.0, el = -0.6 + 1.2 * j / 7.0;
      const double r = 1.5 + 0.05 * ((i * 7 + j * 3) % 11);
      xyz.push_back(static_cast<float>(r * std::cos(el) * std::cos(az)));
      xyz.push_back(static_cast<float>(r * std::cos(el) * std::sin(az)));
      xyz.push_back(static_cast<float>(r * std::sin(el)));
    }
  }
  return xyz;
}

void push(std::vector<float>& xyz, float x, float y, float z) {
  xyz.push_back(x);
  xyz.push_back(y);
  xyz.push_back(z);
}

const float kOrigin[3] = {0.05f, -0.02f, 0.11f};

// --- the status strings ----------------------------------------------------------------------

void test_status_str() {
  const struct { int code; const char* name; } names[] = {
      {OB_OK, "OB_OK"},
      {OB_NULL_ARGUMENT, "OB_NULL_ARGUMENT"},
      {OB_INVALID_ARGUMENT, "OB_INVALID_ARGUMENT"},
      {OB_OUT_OF_RANGE, "OB_OUT_OF_RANGE"},
      {OB_IO, "OB_IO"},
      {OB_FORMAT, "OB_FORMAT"},
      {OB_PANIC, "OB_PANIC"},
      {OB_OUT_OF_MEMORY, "OB_OUT_OF_MEMORY"},
  };
  for (const auto& n : names) {
    const char* s = ob_status_str(n.code);
    CHECK(s != nullptr && std::strcmp(s, n.name) == 0);
  }
  // The codes are fixed by the ABI.
  CHECK(OB_OK == 0 && OB_NULL_ARGUMENT == 1 && OB_INVALID_ARGUMENT == 2 && OB_OUT_OF_RANGE == 3 &&
        OB_IO == 4 && OB_FORMAT == 5 && OB_PANIC == 6 && OB_OUT_OF_MEMORY == 7);
  for (int unknown : {-1, 8, 99, 1000, std::numeric_limits<int>::max(), std::numeric_limits<int>::min()}) {
    const char* s = ob_status_str(unknown);
    CHECK(s != nullptr && std::strcmp(s, "OB_UNKNOWN_STATUS") == 0);
  }
  CHECK(ob_version_string() != nullptr &&
        std::strcmp(ob_version_string(), OCTOBATCH_VERSION_STRING) == 0);
}

// --- the last error is per thread ------------------------------------------------------------

void test_last_error_thread_local() {
  prime_last_error();
  std::string in_thread_before, in_thread_after;
  ob_status in_thread_status = OB_OK;
  std::thread t([&] {
    in_thread_before = ob_last_error_message();
    in_thread_status = ob_batch_new(nullptr);
    in_thread_after = ob_last_error_message();
  });
  t.join();
  CHECK(in_thread_before.empty());  // "" when nothing failed yet on that thread
  CHECK(in_thread_status == OB_NULL_ARGUMENT);
  CHECK(!in_thread_after.empty());
  // The other thread's failure did not touch this thread's message.
  CHECK(std::strstr(ob_last_error_message(), kPrimeMark) != nullptr);
}

// --- ob_updater_new / free / resolution --------------------------------------------------------

void test_updater_new() {
  ob_options o = ob_options_default();
  o.threads = 1;
  ob_updater* u = kUpdaterSentinel;

  EXPECT_FAIL(ob_updater_new(kResolution, &o, nullptr), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_new(kResolution, nullptr, nullptr), OB_NULL_ARGUMENT);

  const double bad_resolutions[] = {0.0,
                                    -0.0,
                                    -0.1,
                                    -1e300,
                                    std::numeric_limits<double>::quiet_NaN(),
                                    -std::numeric_limits<double>::quiet_NaN(),
                                    std::numeric_limits<double>::infinity(),
                                    -std::numeric_limits<double>::infinity()};
  for (double r : bad_resolutions) {
    u = kUpdaterSentinel;
    EXPECT_FAIL(ob_updater_new(r, &o, &u), OB_INVALID_ARGUMENT);
    CHECK(u == kUpdaterSentinel);
    u = kUpdaterSentinel;
    EXPECT_FAIL(ob_updater_new(r, nullptr, &u), OB_INVALID_ARGUMENT);
    CHECK(u == kUpdaterSentinel);
  }

  for (ob_method m : {ob_method(5), ob_method(99), ob_method(0xFFFFFFFFu)}) {
    ob_options bad = o;
    bad.method = m;
    u = kUpdaterSentinel;
    EXPECT_FAIL(ob_updater_new(kResolution, &bad, &u), OB_INVALID_ARGUMENT);
    CHECK(u == kUpdaterSentinel);
  }
  for (std::uint32_t threads : {std::uint32_t(OB_MAX_THREADS + 1), std::uint32_t(100000), std::uint32_t(0xFFFFFFFFu)}) {
    ob_options bad = o;
    bad.threads = threads;
    u = kUpdaterSentinel;
    EXPECT_FAIL(ob_updater_new(kResolution, &bad, &u), OB_INVALID_ARGUMENT);
    CHECK(u == kUpdaterSentinel);
  }

  // NULL options are the defaults.
  u = nullptr;
  EXPECT_OK(ob_updater_new(kResolution, nullptr, &u));
  CHECK(u != nullptr);

  double r = kDoubleSentinel;
  EXPECT_FAIL(ob_updater_resolution(nullptr, &r), OB_NULL_ARGUMENT);
  CHECK(r == kDoubleSentinel);
  EXPECT_FAIL(ob_updater_resolution(u, nullptr), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_resolution(nullptr, nullptr), OB_NULL_ARGUMENT);
  EXPECT_OK(ob_updater_resolution(u, &r));
  CHECK(r == kResolution);
  ob_updater_free(u);

  // *_free(NULL) does nothing.
  ob_updater_free(nullptr);
  ob_batch_free(nullptr);
  ob_key_ray_free(nullptr);
}

// --- views -------------------------------------------------------------------------------------

// Every view call (handle, const T** data, size_t* n): NULL arguments fail with
// OB_NULL_ARGUMENT and write neither output; on success the count goes to `*n`, returned.
template <class H, class T>
std::size_t check_view(ob_status (*fn)(const H*, const T**, size_t*), const H* h) {
  const T* const sentinel = reinterpret_cast<const T*>(std::uintptr_t(0xDEAD0004));
  const T* data = sentinel;
  std::size_t n = kCountSentinel;
  EXPECT_FAIL(fn(nullptr, &data, &n), OB_NULL_ARGUMENT);
  CHECK(data == sentinel && n == kCountSentinel);
  EXPECT_FAIL(fn(h, nullptr, &n), OB_NULL_ARGUMENT);
  CHECK(n == kCountSentinel);  // both outputs or neither
  EXPECT_FAIL(fn(h, &data, nullptr), OB_NULL_ARGUMENT);
  CHECK(data == sentinel);
  EXPECT_FAIL(fn(nullptr, nullptr, nullptr), OB_NULL_ARGUMENT);
  EXPECT_OK(fn(h, &data, &n));
  CHECK((n == 0) == (data == nullptr));
  return n;
}

// --- ob_batch_* --------------------------------------------------------------------------------

void test_batch_accessors() {
  EXPECT_FAIL(ob_batch_new(nullptr), OB_NULL_ARGUMENT);

  ob_batch* b = nullptr;
  EXPECT_OK(ob_batch_new(&b));
  CHECK(b != nullptr);

  // A new batch is empty.
  CHECK(check_view(ob_batch_free_cells, static_cast<const ob_batch*>(b)) == 0);
  CHECK(check_view(ob_batch_occupied_cells, static_cast<const ob_batch*>(b)) == 0);

  ob_batch_stats s;
  std::memset(&s, 0xAB, sizeof s);
  ob_batch_stats sentinel = s;
  EXPECT_FAIL(ob_batch_get_stats(nullptr, &s), OB_NULL_ARGUMENT);
  CHECK(stats_equal(s, sentinel));
  EXPECT_FAIL(ob_batch_get_stats(b, nullptr), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_batch_get_stats(nullptr, nullptr), OB_NULL_ARGUMENT);
  EXPECT_OK(ob_batch_get_stats(b, &s));
  CHECK(s.points == 0 && s.rays == 0 && s.free_keys == 0 && s.occupied_keys == 0);

  CHECK(check_view(ob_batch_thread_stats, static_cast<const ob_batch*>(b)) == 0);
  ob_batch_free(b);
}

// ob_batch_thread_stats on a computed batch, ob_updater_threads and ob_updater_distribution:
// NULL arguments, and views that agree with the batch's statistics.
void test_thread_accessors(ob_updater* u, const ob_batch* b) {
  std::size_t threads = kCountSentinel;
  EXPECT_FAIL(ob_updater_threads(nullptr, &threads), OB_NULL_ARGUMENT);
  CHECK(threads == kCountSentinel);
  EXPECT_FAIL(ob_updater_threads(u, nullptr), OB_NULL_ARGUMENT);
  EXPECT_OK(ob_updater_threads(u, &threads));
  CHECK(threads >= 1 && threads <= OB_MAX_THREADS);

  const std::size_t entries = check_view(ob_batch_thread_stats, b);
  CHECK(entries >= 1 && entries <= threads);
  ob_batch_stats stats;
  EXPECT_OK(ob_batch_get_stats(b, &stats));
  const ob_thread_stats* ts = nullptr;
  std::size_t n = 0;
  EXPECT_OK(ob_batch_thread_stats(b, &ts, &n));
  std::uint64_t rays = 0;
  for (std::size_t i = 0; i < n; ++i) rays += ts[i].rays;
  CHECK(rays == stats.rays);

  const std::size_t shares = check_view(ob_updater_distribution, static_cast<const ob_updater*>(u));
  CHECK(shares == 0 || shares == threads);
}

// The distribution of the last batch, thread by thread (empty when it was not distributed).
std::vector<std::vector<double>> distribution_of(const ob_updater* u) {
  const ob_thread_share* shares = nullptr;
  std::size_t n = 0;
  EXPECT_OK(ob_updater_distribution(u, &shares, &n));
  std::vector<std::vector<double>> d;
  for (std::size_t t = 0; t < n; ++t) {
    const ob_thread_share& s = shares[t];
    d.push_back({s.azimuth_min, s.azimuth_max, s.polar_min, s.polar_max, double(s.rays), double(s.workload)});
  }
  return d;
}

// --- ob_key_ray_* and ob_updater_compute_ray_keys ----------------------------------------------

void test_key_ray(ob_updater* u) {
  EXPECT_FAIL(ob_key_ray_new(nullptr), OB_NULL_ARGUMENT);
  ob_key_ray* ray = nullptr;
  EXPECT_OK(ob_key_ray_new(&ray));
  CHECK(ray != nullptr);

  CHECK(check_view(ob_key_ray_view, static_cast<const ob_key_ray*>(ray)) == 0);
  const ob_key* keys = nullptr;
  std::size_t n = 0;

  // A good ray first, then failing casts into the same ray must leave it as it is.
  const float origin[3] = {0.05f, 0.05f, 0.05f};
  const float end[3] = {2.0f, 1.0f, -0.5f};
  EXPECT_OK(ob_updater_compute_ray_keys(u, origin, end, ray));
  EXPECT_OK(ob_key_ray_view(ray, &keys, &n));
  CHECK(n > 10);
  const std::vector<ob_key> good(keys, keys + n);
  const ob_key* good_ptr = keys;

  EXPECT_FAIL(ob_updater_compute_ray_keys(nullptr, origin, end, ray), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_compute_ray_keys(u, nullptr, end, ray), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_compute_ray_keys(u, origin, nullptr, ray), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_compute_ray_keys(u, origin, end, nullptr), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_compute_ray_keys(nullptr, nullptr, nullptr, nullptr), OB_NULL_ARGUMENT);

  // OctoMap's computeRayKeys returns false for these (coordToKeyChecked fails): OB_OUT_OF_RANGE,
  // which the C++ layer turns into `false` as OctoMap does.
  const float bad_points[][3] = {{1e5f, 0, 0},   {0, -1e5f, 0}, {0, 0, 3276.9f}, {kNaN, 0, 0},
                                 {0, kInf, 0},   {0, 0, -kInf}, {kNaN, kNaN, kNaN}};
  for (const auto& p : bad_points) {
    EXPECT_FAIL(ob_updater_compute_ray_keys(u, origin, p, ray), OB_OUT_OF_RANGE);
    EXPECT_FAIL(ob_updater_compute_ray_keys(u, p, end, ray), OB_OUT_OF_RANGE);
  }
  EXPECT_OK(ob_key_ray_view(ray, &keys, &n));
  CHECK(n == good.size() && keys == good_ptr &&
        std::memcmp(keys, good.data(), n * sizeof(ob_key)) == 0);

  // The same ray as OctoMap's.
  octomap::OcTree tree(kResolution);
  octomap::KeyRay oray;
  CHECK(tree.computeRayKeys(octomap::point3d(origin[0], origin[1], origin[2]),
                            octomap::point3d(end[0], end[1], end[2]), oray));
  CHECK(oray.size() == n);
  std::size_t i = 0;
  for (const octomap::OcTreeKey& k : oray) {
    if (i < n) CHECK(k[0] == keys[i].k[0] && k[1] == keys[i].k[1] && k[2] == keys[i].k[2]);
    ++i;
  }
  ob_key_ray_free(ray);
}

// --- ob_updater_coord_to_key / key_to_coord ----------------------------------------------------

void test_key_math(ob_updater* u) {
  const float p[3] = {1.0f, -2.0f, 3.0f};
  ob_key key = {{kKeySentinel, kKeySentinel, kKeySentinel}};
  EXPECT_FAIL(ob_updater_coord_to_key(nullptr, p, &key), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_coord_to_key(u, nullptr, &key), OB_NULL_ARGUMENT);
  CHECK(key.k[0] == kKeySentinel && key.k[1] == kKeySentinel && key.k[2] == kKeySentinel);
  EXPECT_FAIL(ob_updater_coord_to_key(u, p, nullptr), OB_NULL_ARGUMENT);

  const float bad[][3] = {{kNaN, 0, 0}, {0, kInf, 0},    {0, 0, -kInf},
                          {1e5f, 0, 0}, {0, -3276.9f, 0}, {0, 0, 1e30f}};
  octomap::OcTree tree(kResolution);
  for (const auto& b : bad) {
    EXPECT_FAIL(ob_updater_coord_to_key(u, b, &key), OB_OUT_OF_RANGE);
    CHECK(key.k[0] == kKeySentinel && key.k[1] == kKeySentinel && key.k[2] == kKeySentinel);
    octomap::OcTreeKey ok;
    CHECK(!tree.coordToKeyChecked(octomap::point3d(b[0], b[1], b[2]), ok));
  }
  EXPECT_OK(ob_updater_coord_to_key(u, p, &key));
  const octomap::OcTreeKey expected = tree.coordToKey(octomap::point3d(p[0], p[1], p[2]));
  CHECK(key.k[0] == expected[0] && key.k[1] == expected[1] && key.k[2] == expected[2]);

  float xyz[3] = {kFloatSentinel, kFloatSentinel, kFloatSentinel};
  EXPECT_FAIL(ob_updater_key_to_coord(nullptr, key, xyz), OB_NULL_ARGUMENT);
  CHECK(xyz[0] == kFloatSentinel && xyz[1] == kFloatSentinel && xyz[2] == kFloatSentinel);
  EXPECT_FAIL(ob_updater_key_to_coord(u, key, nullptr), OB_NULL_ARGUMENT);
  EXPECT_OK(ob_updater_key_to_coord(u, key, xyz));
  const octomap::point3d c = tree.keyToCoord(expected);
  CHECK(xyz[0] == c.x() && xyz[1] == c.y() && xyz[2] == c.z());
}

// --- ob_updater_compute_update -----------------------------------------------------------------

// Every failing compute_update below goes into `batch`, which holds a good result: it must stay.
void test_compute_update_failures(ob_updater* u, ob_updater* strict_u) {
  const std::vector<float> scan = good_scan();
  const std::size_t n = scan.size() / 3;
  ob_batch* batch = nullptr;
  EXPECT_OK(ob_batch_new(&batch));
  EXPECT_OK(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, nullptr, batch));
  const BatchSnapshot good(batch);
  CHECK(!good.free_keys.empty() && !good.occupied_keys.empty());
  CHECK(good.stats.points == n && good.stats.skipped_points == 0);
  test_thread_accessors(u, batch);
  const std::vector<std::vector<double>> good_distribution = distribution_of(u);

  auto unchanged = [&](int line) {
    ++g_checks;
    if (!(BatchSnapshot(batch) == good)) {
      std::fprintf(stderr, "%s:%d: a failing compute_update changed the batch\n", __FILE__, line);
      ++g_failures;
    }
    // The updater still describes the last (good) batch's distribution.
    ++g_checks;
    if (distribution_of(u) != good_distribution) {
      std::fprintf(stderr, "%s:%d: a failing compute_update changed ob_updater_distribution\n",
                   __FILE__, line);
      ++g_failures;
    }
  };
#define FAIL_INTO_BATCH(call, status) \
  do {                                \
    EXPECT_FAIL(call, status);        \
    unchanged(__LINE__);              \
  } while (0)

  // NULL handles and buffers.
  FAIL_INTO_BATCH(ob_updater_compute_update(nullptr, scan.data(), n, kOrigin, nullptr, nullptr, batch),
                  OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, nullptr, nullptr),
              OB_NULL_ARGUMENT);
  FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, nullptr, nullptr, nullptr, batch),
                  OB_NULL_ARGUMENT);
  FAIL_INTO_BATCH(ob_updater_compute_update(u, nullptr, n, kOrigin, nullptr, nullptr, batch),
                  OB_NULL_ARGUMENT);
  FAIL_INTO_BATCH(ob_updater_compute_update(u, nullptr, 1, kOrigin, nullptr, nullptr, batch),
                  OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_updater_compute_update(nullptr, nullptr, 0, nullptr, nullptr, nullptr, nullptr),
              OB_NULL_ARGUMENT);

  // Impossible buffers: misaligned, or more points than memory can hold.
  {
    std::vector<char> raw(sizeof(float) * 3 * 4 + 1);
    const float* misaligned = reinterpret_cast<const float*>(raw.data() + 1);
    FAIL_INTO_BATCH(ob_updater_compute_update(u, misaligned, 2, kOrigin, nullptr, nullptr, batch),
                    OB_INVALID_ARGUMENT);
    FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), std::numeric_limits<std::size_t>::max(),
                                              kOrigin, nullptr, nullptr, batch),
                    OB_INVALID_ARGUMENT);
  }

  // Origins: NaN/inf are invalid; outside the key range is out of range.
  const float nan_origins[][3] = {{kNaN, 0, 0}, {0, kNaN, 0}, {0, 0, kNaN}, {kInf, 0, 0},
                                  {0, -kInf, 0}, {kNaN, kInf, -kInf}};
  for (const auto& o : nan_origins) {
    FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, o, nullptr, nullptr, batch),
                    OB_INVALID_ARGUMENT);
    FAIL_INTO_BATCH(ob_updater_compute_update(u, nullptr, 0, o, nullptr, nullptr, batch),
                    OB_INVALID_ARGUMENT);
  }
  const float far_origins[][3] = {{1e5f, 0, 0}, {0, -1e5f, 0}, {0, 0, 3276.9f}, {0, -3276.9f, 0},
                                  {1e30f, 1e30f, 1e30f}};
  for (const auto& o : far_origins) {
    FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, o, nullptr, nullptr, batch),
                    OB_OUT_OF_RANGE);
    FAIL_INTO_BATCH(ob_updater_compute_update(u, nullptr, 0, o, nullptr, nullptr, batch),
                    OB_OUT_OF_RANGE);
  }

  // maxrange NaN.
  ob_update_params p = ob_update_params_default();
  p.maxrange = std::numeric_limits<double>::quiet_NaN();
  FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, &p, batch),
                  OB_INVALID_ARGUMENT);
  p.discretize = true;
  FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, &p, batch),
                  OB_INVALID_ARGUMENT);

  // Bounding-box corners: NaN/inf invalid, outside the key range out of range.
  for (int corner = 0; corner < 2; ++corner) {
    for (int axis = 0; axis < 3; ++axis) {
      const float invalid[] = {kNaN, kInf, -kInf};
      const float far[] = {1e5f, -1e5f, 3276.9f, -3276.9f};
      for (float v : invalid) {
        ob_update_params b = ob_update_params_default();
        b.use_bbx_limit = true;
        for (int i = 0; i < 3; ++i) b.bbx_min[i] = -1.0f, b.bbx_max[i] = 1.0f;
        (corner == 0 ? b.bbx_min : b.bbx_max)[axis] = v;
        FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, &b, batch),
                        OB_INVALID_ARGUMENT);
      }
      for (float v : far) {
        ob_update_params b = ob_update_params_default();
        b.use_bbx_limit = true;
        for (int i = 0; i < 3; ++i) b.bbx_min[i] = -1.0f, b.bbx_max[i] = 1.0f;
        (corner == 0 ? b.bbx_min : b.bbx_max)[axis] = v;
        FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, &b, batch),
                        OB_OUT_OF_RANGE);
      }
    }
  }

  // Frame poses with NaN or inf anywhere.
  for (int field = 0; field < 7; ++field) {
    for (float v : {kNaN, kInf, -kInf}) {
      ob_pose pose = {{0.5f, -0.25f, 0.0f}, {1.0f, 0.0f, 0.0f, 0.0f}};
      if (field < 3) pose.translation[field] = v;
      else pose.rotation[field - 3] = v;
      FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, kOrigin, &pose, nullptr, batch),
                      OB_INVALID_ARGUMENT);
      FAIL_INTO_BATCH(ob_updater_compute_update(u, nullptr, 0, kOrigin, &pose, nullptr, batch),
                      OB_INVALID_ARGUMENT);
    }
  }
  // A frame whose translation moves the (in-range) sensor origin outside the key range.
  {
    const ob_pose pose = {{1e5f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f, 0.0f}};
    FAIL_INTO_BATCH(ob_updater_compute_update(u, scan.data(), n, kOrigin, &pose, nullptr, batch),
                    OB_OUT_OF_RANGE);
  }

  // Strict mode: a NaN/inf point is invalid, an out-of-range point out of range.
  {
    std::vector<float> with_nan = scan;
    push(with_nan, 1.0f, kNaN, 0.0f);
    std::vector<float> with_inf = scan;
    push(with_inf, 1.0f, 0.0f, -kInf);
    std::vector<float> with_far = scan;
    push(with_far, 1e5f, 0.0f, 0.0f);
    std::vector<float> only_nan;
    push(only_nan, kNaN, kNaN, kNaN);
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, with_nan.data(), with_nan.size() / 3, kOrigin,
                                              nullptr, nullptr, batch),
                    OB_INVALID_ARGUMENT);
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, with_inf.data(), with_inf.size() / 3, kOrigin,
                                              nullptr, nullptr, batch),
                    OB_INVALID_ARGUMENT);
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, only_nan.data(), 1, kOrigin, nullptr,
                                              nullptr, batch),
                    OB_INVALID_ARGUMENT);
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, with_far.data(), with_far.size() / 3, kOrigin,
                                              nullptr, nullptr, batch),
                    OB_OUT_OF_RANGE);
    // Also with maxrange (where OctoMap still casts the cut ray) and with discretize.
    ob_update_params mr = ob_update_params_default();
    mr.maxrange = 1.0;
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, with_far.data(), with_far.size() / 3, kOrigin,
                                              nullptr, &mr, batch),
                    OB_OUT_OF_RANGE);
    mr.discretize = true;
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, with_far.data(), with_far.size() / 3, kOrigin,
                                              nullptr, &mr, batch),
                    OB_OUT_OF_RANGE);
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, with_nan.data(), with_nan.size() / 3, kOrigin,
                                              nullptr, &mr, batch),
                    OB_INVALID_ARGUMENT);
    // A frame that moves in-range points outside the key range (the origin stays in range).
    std::vector<float> near_edge = scan;
    push(near_edge, 3000.0f, 0.0f, 0.0f);
    const ob_pose shift = {{500.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f, 0.0f}};
    FAIL_INTO_BATCH(ob_updater_compute_update(strict_u, near_edge.data(), near_edge.size() / 3,
                                              kOrigin, &shift, nullptr, batch),
                    OB_OUT_OF_RANGE);
    // The strict updater accepts a clean scan.
    ob_batch* clean = nullptr;
    EXPECT_OK(ob_batch_new(&clean));
    EXPECT_OK(ob_updater_compute_update(strict_u, scan.data(), n, kOrigin, nullptr, nullptr, clean));
    const BatchSnapshot c(clean);
    CHECK(to_set(c.free_keys.data(), c.free_keys.size()) ==
              to_set(good.free_keys.data(), good.free_keys.size()) &&
          to_set(c.occupied_keys.data(), c.occupied_keys.size()) ==
              to_set(good.occupied_keys.data(), good.occupied_keys.size()));
    ob_batch_free(clean);
  }
#undef FAIL_INTO_BATCH

  // n = 0 with xyz NULL is an empty scan: OK, and it does replace the batch.
  EXPECT_OK(ob_updater_compute_update(u, nullptr, 0, kOrigin, nullptr, nullptr, batch));
  {
    const BatchSnapshot empty(batch);
    CHECK(empty.free_keys.empty() && empty.occupied_keys.empty());
    CHECK(empty.stats.points == 0 && empty.stats.rays == 0 && empty.stats.skipped_points == 0 &&
          empty.stats.free_keys == 0 && empty.stats.occupied_keys == 0);
  }
  // n = 0 with a non-NULL xyz too.
  EXPECT_OK(ob_updater_compute_update(u, scan.data(), 0, kOrigin, nullptr, nullptr, batch));
  CHECK(BatchSnapshot(batch).stats.points == 0);
  ob_batch_free(batch);
}

// Non-strict scans with NaN/inf/out-of-range points: OK, the points are skipped and counted, and
// the keys equal OctoMap's computeUpdate on the same scan (which skips them too).
void test_skipped_points(ob_updater* u, const char* label) {
  std::vector<float> scan = good_scan();
  const std::size_t n_good = scan.size() / 3;
  // Non-finite points, between good ones.
  std::vector<float> mixed;
  std::size_t n_nonfinite = 0, n_far = 0;
  for (std::size_t i = 0; i < n_good; ++i) {
    push(mixed, scan[3 * i], scan[3 * i + 1], scan[3 * i + 2]);
    switch (i % 16) {
      case 1: push(mixed, kNaN, 0.5f, 0.5f); ++n_nonfinite; break;
      case 3: push(mixed, 0.5f, kInf, 0.5f); ++n_nonfinite; break;
      case 5: push(mixed, 0.5f, 0.5f, -kInf); ++n_nonfinite; break;
      case 7: push(mixed, kNaN, kNaN, kNaN); ++n_nonfinite; break;
      case 9: push(mixed, 1e5f, 2.0f, 0.5f); ++n_far; break;       // beyond the key range
      case 11: push(mixed, -2.0f, -4000.0f, 1.0f); ++n_far; break;
      case 13: push(mixed, 0.5f, 0.0f, 1e30f); ++n_far; break;
      case 15: push(mixed, kInf, -kInf, kNaN); ++n_nonfinite; break;
      default: break;
    }
  }
  // Long rays to end points just inside the key range (keys 65534, 65535 and 1).
  push(mixed, 3276.7f, 0.0f, 0.0f);
  push(mixed, 0.0f, 3276.79f, -3276.7f);
  const std::size_t n_edge = 2;
  const std::size_t n = mixed.size() / 3;

  octomap::OcTree tree(kResolution);
  octomap::Pointcloud cloud;
  for (std::size_t i = 0; i < n; ++i) cloud.push_back(mixed[3 * i], mixed[3 * i + 1], mixed[3 * i + 2]);
  const octomap::point3d origin(kOrigin[0], kOrigin[1], kOrigin[2]);

  for (double maxrange : {-1.0, 1.0, 1.8, 100.0}) {
    ob_batch* b = nullptr;
    EXPECT_OK(ob_batch_new(&b));
    ob_update_params p = ob_update_params_default();
    p.maxrange = maxrange;
    EXPECT_OK(ob_updater_compute_update(u, mixed.data(), n, kOrigin, nullptr, &p, b));
    const BatchSnapshot got(b);
    CHECK(got.stats.points == n);
    CHECK(got.stats.nonfinite_points == n_nonfinite);
    CHECK(got.stats.out_of_range_points == n_far);
    CHECK(got.stats.skipped_points == n_nonfinite + n_far);
    CHECK(got.stats.free_keys == got.free_keys.size());
    CHECK(got.stats.occupied_keys == got.occupied_keys.size());
    // The same as the clean scan where nothing was cut off by maxrange.
    if (maxrange < 0) CHECK(got.stats.rays == n_good + n_edge);

    octomap::KeySet free_cells, occupied_cells;
    {
      QuietOctoMap quiet;
      tree.computeUpdate(cloud, origin, free_cells, occupied_cells, maxrange);
    }
    const KeyTupleSet want_free = to_set(free_cells), want_occ = to_set(occupied_cells);
    const KeyTupleSet got_free = to_set(got.free_keys.data(), got.free_keys.size());
    const KeyTupleSet got_occ = to_set(got.occupied_keys.data(), got.occupied_keys.size());
    ++g_checks;
    if (got_free != want_free || got_occ != want_occ || got_free.size() != got.free_keys.size()) {
      std::fprintf(stderr,
                   "%s: maxrange %g: keys differ from OcTree::computeUpdate: free %zu vs %zu, "
                   "occupied %zu vs %zu\n",
                   label, maxrange, got_free.size(), want_free.size(), got_occ.size(),
                   want_occ.size());
      ++g_failures;
    }
    ob_batch_free(b);
  }

  // Only bad points: an empty batch, every point skipped.
  {
    std::vector<float> bad;
    push(bad, kNaN, 0, 0);
    push(bad, 1e5f, 0, 0);
    push(bad, 0, -kInf, 0);
    ob_batch* b = nullptr;
    EXPECT_OK(ob_batch_new(&b));
    EXPECT_OK(ob_updater_compute_update(u, bad.data(), 3, kOrigin, nullptr, nullptr, b));
    const BatchSnapshot got(b);
    CHECK(got.free_keys.empty() && got.occupied_keys.empty());
    CHECK(got.stats.points == 3 && got.stats.skipped_points == 3 && got.stats.nonfinite_points == 2 &&
          got.stats.out_of_range_points == 1 && got.stats.rays == 0);
    ob_batch_free(b);
  }
}

// --- the C++ layer -----------------------------------------------------------------------------

template <class F>
void expect_throw(F f, ob_status want, const char* what, int line) {
  ++g_checks;
  try {
    f();
    std::fprintf(stderr, "%s:%d: %s did not throw (expected %s)\n", __FILE__, line, what,
                 ob_status_str(want));
    ++g_failures;
  } catch (const octobatch::Error& e) {
    if (e.status() != want || std::strstr(e.what(), ob_status_str(want)) == nullptr ||
        std::strlen(e.what()) <= std::strlen(ob_status_str(want)) + 2) {
      std::fprintf(stderr, "%s:%d: %s threw %s (\"%s\"), expected %s with a message\n", __FILE__,
                   line, what, ob_status_str(e.status()), e.what(), ob_status_str(want));
      ++g_failures;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s:%d: %s threw a non-octobatch exception: %s\n", __FILE__, line, what,
                 e.what());
    ++g_failures;
  }
}
#define EXPECT_THROW(stmt, status) expect_throw([&] { stmt; }, (status), #stmt, __LINE__)

void test_cxx_layer() {
  using octobatch::Method;
  using octobatch::Options;
  using octobatch::Updater;
  EXPECT_THROW(Updater u(0.0), OB_INVALID_ARGUMENT);
  EXPECT_THROW(Updater u(-0.1), OB_INVALID_ARGUMENT);
  EXPECT_THROW(Updater u(std::numeric_limits<double>::quiet_NaN()), OB_INVALID_ARGUMENT);
  EXPECT_THROW(Updater u(std::numeric_limits<double>::infinity()), OB_INVALID_ARGUMENT);
  EXPECT_THROW(Updater u(kResolution, Options().method(static_cast<Method>(99))), OB_INVALID_ARGUMENT);
  EXPECT_THROW(Updater u(kResolution, Options().threads(OB_MAX_THREADS + 1)), OB_INVALID_ARGUMENT);

  {
    // A batch of another resolution than the map's: refused, the map unchanged.
    octobatch::Map map(kResolution, Options().threads(1));
    Updater other(2 * kResolution, Options().threads(1));
    const std::vector<float> scan = good_scan();
    octobatch::Batch batch;
    other.computeUpdate(scan.data(), scan.size() / 3, kOrigin, batch);
    EXPECT_THROW(map.applyBatch(batch), OB_INVALID_ARGUMENT);
    ++g_checks;
    if (map.size() != 0) {
      std::fprintf(stderr, "%s:%d: a refused applyBatch changed the map\n", __FILE__, __LINE__);
      ++g_failures;
    }
  }

  Updater u(kResolution, Options().threads(1));
  Updater strict(kResolution, Options().threads(1).strict(true));
  CHECK(strict.getResolution() == kResolution);

  octomap::Pointcloud cloud;
  const std::vector<float> scan = good_scan();
  for (std::size_t i = 0; i < scan.size(); i += 3) cloud.push_back(scan[i], scan[i + 1], scan[i + 2]);
  const octomap::point3d origin(kOrigin[0], kOrigin[1], kOrigin[2]);

  octobatch::Batch batch;
  u.computeUpdate(cloud, origin, nullptr, batch);
  const BatchSnapshot good(batch.handle());
  CHECK(!good.free_keys.empty());

  EXPECT_THROW(u.computeUpdate(cloud, octomap::point3d(kNaN, 0, 0), nullptr, batch), OB_INVALID_ARGUMENT);
  EXPECT_THROW(u.computeUpdate(cloud, octomap::point3d(0, kInf, 0), nullptr, batch), OB_INVALID_ARGUMENT);
  EXPECT_THROW(u.computeUpdate(cloud, octomap::point3d(1e5f, 0, 0), nullptr, batch), OB_OUT_OF_RANGE);
  EXPECT_THROW(u.computeUpdate(cloud, origin, nullptr, batch, std::numeric_limits<double>::quiet_NaN()),
               OB_INVALID_ARGUMENT);
  EXPECT_THROW(u.computeUpdate(cloud, octomap::point3d(1e5f, 0, 0)), OB_OUT_OF_RANGE);
  EXPECT_THROW(u.computeDiscreteUpdate(cloud, octomap::point3d(kNaN, 0, 0)), OB_INVALID_ARGUMENT);
  EXPECT_THROW(u.computeUpdate(scan.data(), scan.size() / 3, nullptr, batch), OB_NULL_ARGUMENT);
  EXPECT_THROW(u.computeUpdate(nullptr, 3, kOrigin, batch), OB_NULL_ARGUMENT);
  {
    const octomap::pose6d nan_pose(kNaN, 0, 0, 0, 0, 0);
    EXPECT_THROW(u.computeUpdate(cloud, origin, &nan_pose, batch), OB_INVALID_ARGUMENT);
    octomap::OcTree tree(kResolution);
    EXPECT_THROW(u.insertPointCloud(tree, cloud, origin, nan_pose), OB_INVALID_ARGUMENT);
    CHECK(tree.size() == 0);
  }
  {
    octomap::KeySet f, o;
    EXPECT_THROW(u.computeUpdate(cloud, octomap::point3d(kNaN, kNaN, kNaN), f, o, -1.0),
                 OB_INVALID_ARGUMENT);
  }
  // Bounding box.
  {
    Updater boxed(kResolution, Options().threads(1));
    boxed.setBBXMin(octomap::point3d(-1, -1, -1));
    boxed.setBBXMax(octomap::point3d(kNaN, 1, 1));
    boxed.useBBXLimit(true);
    EXPECT_THROW(boxed.computeUpdate(cloud, origin, nullptr, batch), OB_INVALID_ARGUMENT);
    boxed.setBBXMax(octomap::point3d(1e5f, 1, 1));
    EXPECT_THROW(boxed.computeUpdate(cloud, origin, nullptr, batch), OB_OUT_OF_RANGE);
    boxed.setBBXMax(octomap::point3d(1, 1, 1));
    boxed.computeUpdate(cloud, origin);  // a valid box works
  }
  // Strict mode.
  {
    octomap::Pointcloud bad = cloud;
    bad.push_back(kNaN, 0, 0);
    EXPECT_THROW(strict.computeUpdate(bad, origin, nullptr, batch), OB_INVALID_ARGUMENT);
    octomap::Pointcloud far = cloud;
    far.push_back(1e5f, 0, 0);
    EXPECT_THROW(strict.computeUpdate(far, origin, nullptr, batch), OB_OUT_OF_RANGE);
    octomap::OcTree tree(kResolution);
    EXPECT_THROW(strict.insertPointCloud(tree, far, origin), OB_OUT_OF_RANGE);
    CHECK(tree.size() == 0);
    // Not strict: skipped, and the same tree as OctoMap's insertPointCloud.
    octomap::OcTree mine(kResolution), theirs(kResolution);
    u.insertPointCloud(mine, bad, origin);
    {
      QuietOctoMap quiet;
      theirs.insertPointCloud(bad, origin);
    }
    CHECK(mine.size() == theirs.size() && mine.size() > 0);
    CHECK(u.lastBatch().stats().nonfinite_points == 1);
  }
  // A tree of another resolution.
  {
    octomap::OcTree other(0.2);
    EXPECT_THROW(u.insertPointCloud(other, cloud, origin), OB_INVALID_ARGUMENT);
    CHECK(other.size() == 0);
  }
  CHECK(BatchSnapshot(batch.handle()) == good);

  // The OctoMap-style queries answer false instead of throwing, as OctoMap does.
  octobatch::KeyRay ray;
  CHECK(u.computeRayKeys(origin, octomap::point3d(1.0f, 1.0f, 1.0f), ray));
  const std::size_t ray_size = ray.size();
  CHECK(!u.computeRayKeys(origin, octomap::point3d(1e5f, 0, 0), ray));
  CHECK(!u.computeRayKeys(origin, octomap::point3d(kNaN, 0, 0), ray));
  CHECK(!u.computeRayKeys(octomap::point3d(0, kInf, 0), origin, ray));
  CHECK(ray.size() == ray_size);
  octobatch::Key key = {{kKeySentinel, kKeySentinel, kKeySentinel}};
  const float nan_xyz[3] = {kNaN, 0, 0};
  const float far_xyz[3] = {0, 0, -1e5f};
  CHECK(!u.coordToKeyChecked(nan_xyz, key));
  CHECK(!u.coordToKeyChecked(far_xyz, key));
  CHECK(key.k[0] == kKeySentinel);
  EXPECT_THROW(u.coordToKeyChecked(nullptr, key), OB_NULL_ARGUMENT);
  EXPECT_THROW(u.keyToCoord(key, nullptr), OB_NULL_ARGUMENT);
}

}  // namespace

// Every entry that takes a count or a byte length, given counts whose byte size overflows or
// exceeds what memory can hold (SIZE_MAX, SIZE_MAX / item size + 1, PTRDIFF_MAX / item size + 1)
// with a real, small buffer: OB_INVALID_ARGUMENT with a message, nothing read past the buffer,
// the handle unchanged.
void test_huge_counts() {
  const std::size_t kMax = std::numeric_limits<std::size_t>::max();
  const std::size_t kPtrdiffMax = std::size_t(std::numeric_limits<std::ptrdiff_t>::max());
  auto huge = [&](std::size_t item) {
    std::vector<std::size_t> out{kMax, kPtrdiffMax / item + 1};
    if (item > 1) out.push_back(kMax / item + 1);  // (for bytes it wraps to 0)
    return out;
  };
  const std::vector<float> scan = good_scan();
  const ob_key keys[2] = {{{32768, 32768, 32768}}, {{32769, 32768, 32768}}};
  const std::uint8_t bytes[16] = {0};
  ob_options o = ob_options_default();
  o.threads = 1;
  ob_updater* u = nullptr;
  ob_batch* batch = nullptr;
  ob_map* m = nullptr;
  EXPECT_OK(ob_updater_new(kResolution, &o, &u));
  EXPECT_OK(ob_batch_new(&batch));
  EXPECT_OK(ob_map_new(kResolution, &o, &m));
  if (!u || !batch || !m) return;
  for (std::size_t n : huge(3 * sizeof(float))) {
    EXPECT_FAIL(ob_updater_compute_update(u, scan.data(), n, kOrigin, nullptr, nullptr, batch), OB_INVALID_ARGUMENT);
    EXPECT_FAIL(ob_map_insert_point_cloud(m, scan.data(), n, kOrigin, nullptr, -1.0, false, false),
                OB_INVALID_ARGUMENT);
    EXPECT_FAIL(ob_map_insert_point_cloud_rays(m, scan.data(), n, kOrigin, -1.0, false), OB_INVALID_ARGUMENT);
  }
  // The ray-by-ray inserts: NULL arguments fail; ends outside the key range or not finite are
  // OctoMap's "not inserted", no error.
  {
    const float far_end[3] = {1e6f, 0.0f, 0.0f}, nan_end[3] = {std::nanf(""), 0.0f, 0.0f};
    bool inserted = true;
    EXPECT_FAIL(ob_map_insert_ray(nullptr, kOrigin, far_end, -1.0, false, &inserted), OB_NULL_ARGUMENT);
    EXPECT_FAIL(ob_map_insert_ray(m, nullptr, far_end, -1.0, false, &inserted), OB_NULL_ARGUMENT);
    EXPECT_FAIL(ob_map_insert_ray(m, kOrigin, nullptr, -1.0, false, &inserted), OB_NULL_ARGUMENT);
    EXPECT_OK(ob_map_insert_ray(m, kOrigin, far_end, -1.0, false, &inserted));
    CHECK(!inserted);
    inserted = true;
    EXPECT_OK(ob_map_insert_ray(m, kOrigin, nan_end, -1.0, false, &inserted));
    CHECK(!inserted);
    EXPECT_OK(ob_map_insert_ray(m, kOrigin, nan_end, -1.0, false, nullptr));
    EXPECT_FAIL(ob_map_insert_point_cloud_rays(nullptr, scan.data(), 1, kOrigin, -1.0, false), OB_NULL_ARGUMENT);
    EXPECT_FAIL(ob_map_insert_point_cloud_rays(m, nullptr, 1, kOrigin, -1.0, false), OB_NULL_ARGUMENT);
    EXPECT_FAIL(ob_map_insert_point_cloud_rays(m, scan.data(), 1, nullptr, -1.0, false), OB_NULL_ARGUMENT);
    EXPECT_OK(ob_map_insert_point_cloud_rays(m, nullptr, 0, kOrigin, -1.0, false));
    EXPECT_OK(ob_map_clear(m));
  }
  for (std::size_t n : huge(sizeof(ob_key))) {
    EXPECT_FAIL(ob_map_update_keys(m, keys, n, keys, 0, false), OB_INVALID_ARGUMENT);
    EXPECT_FAIL(ob_map_update_keys(m, keys, 0, keys, n, false), OB_INVALID_ARGUMENT);
    EXPECT_FAIL(ob_map_update_keys(m, keys, n, keys, n, false), OB_INVALID_ARGUMENT);
  }
  for (std::size_t n : huge(1)) {
    ob_map* read = nullptr;
    EXPECT_FAIL(ob_map_read_buffer(bytes, n, &o, &read), OB_INVALID_ARGUMENT);
    CHECK(read == nullptr);
    EXPECT_FAIL(ob_map_read_binary_buffer(m, bytes, n), OB_INVALID_ARGUMENT);
  }
  std::size_t size = kCountSentinel;
  EXPECT_OK(ob_map_size(m, &size));
  CHECK(size == 0);
  const ob_key* view = nullptr;
  std::size_t n_free = kCountSentinel;
  EXPECT_OK(ob_batch_free_cells(batch, &view, &n_free));
  CHECK(n_free == 0);
  ob_map_free(m);
  ob_batch_free(batch);
  ob_updater_free(u);
}

// The threads of the calling process (entries of /proc/self/task).
std::size_t thread_count() {
  std::size_t n = 0;
  if (DIR* d = opendir("/proc/self/task")) {
    while (const dirent* e = readdir(d))
      if (e->d_name[0] != '.') ++n;
    closedir(d);
  }
  return n;
}

// ob_updater_free and ob_map_free return only after every thread of the handle has exited.
// The map's whole-tree and node calls: NULL arguments, depths above 16, points out of range,
// and views as the other views.
void test_map_tree_calls() {
  ob_map* m = nullptr;
  EXPECT_OK(ob_map_new(0.1, nullptr, &m));
  const ob_key key = {{40000, 30000, 32768}};
  EXPECT_OK(ob_map_update_node_occupied(m, key, true, false, nullptr));

  ob_map* copy = nullptr;
  EXPECT_FAIL(ob_map_clone(nullptr, &copy), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_clone(m, nullptr), OB_NULL_ARGUMENT);
  CHECK(copy == nullptr);
  EXPECT_OK(ob_map_clone(m, &copy));
  bool equal = false;
  EXPECT_FAIL(ob_map_equal(nullptr, m, &equal), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_equal(m, nullptr, &equal), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_equal(m, copy, nullptr), OB_NULL_ARGUMENT);
  CHECK(!equal);
  EXPECT_OK(ob_map_equal(m, copy, &equal));
  CHECK(equal);

  std::size_t count = kCountSentinel;
  EXPECT_FAIL(ob_map_calc_num_nodes(nullptr, &count), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_calc_num_nodes(m, nullptr), OB_NULL_ARGUMENT);
  CHECK(count == kCountSentinel);
  EXPECT_OK(ob_map_calc_num_nodes(m, &count));
  CHECK(count == 17);
  std::uint64_t bytes = kCountSentinel;
  EXPECT_FAIL(ob_map_memory_full_grid(nullptr, &bytes), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_memory_full_grid(m, nullptr), OB_NULL_ARGUMENT);
  CHECK(bytes == kCountSentinel);

  ob_tree_nodes* nodes = nullptr;
  EXPECT_FAIL(ob_map_tree_nodes(nullptr, 0, &nodes), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_tree_nodes(m, 0, nullptr), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_tree_nodes(m, 17, &nodes), OB_INVALID_ARGUMENT);
  CHECK(nodes == nullptr);
  EXPECT_OK(ob_map_tree_nodes(m, 0, &nodes));
  CHECK(check_view(ob_tree_nodes_view, static_cast<const ob_tree_nodes*>(nodes)) == 17);
  ob_tree_nodes_free(nodes);
  ob_tree_nodes_free(nullptr);

  bool r = true;
  const float far[3] = {1e6f, 0, 0}, nan[3] = {kNaN, 0, 0};
  EXPECT_FAIL(ob_map_delete_node(nullptr, key, 0, &r), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_delete_node(copy, key, 17, &r), OB_INVALID_ARGUMENT);
  EXPECT_FAIL(ob_map_delete_node_point(copy, nullptr, 0, &r), OB_NULL_ARGUMENT);
  EXPECT_FAIL(ob_map_delete_node_point(nullptr, far, 0, &r), OB_NULL_ARGUMENT);
  CHECK(r);
  EXPECT_OK(ob_map_delete_node_point(copy, far, 0, &r));
  CHECK(!r);
  r = true;
  EXPECT_OK(ob_map_delete_node_point(copy, nan, 0, &r));
  CHECK(!r);
  EXPECT_OK(ob_map_delete_node(copy, key, 0, nullptr));  // the result may be dropped
  EXPECT_OK(ob_map_equal(m, copy, &equal));
  CHECK(!equal);
  ob_map_free(copy);
  ob_map_free(m);
}

void test_free_joins() {
  const std::vector<float> scan = good_scan();
  for (std::uint32_t threads : {2u, 3u, 8u}) {
    ob_options o = ob_options_default();
    o.threads = threads;
    const std::size_t before = thread_count();
    ob_updater* u = nullptr;
    ob_batch* batch = nullptr;
    EXPECT_OK(ob_updater_new(kResolution, &o, &u));
    EXPECT_OK(ob_batch_new(&batch));
    EXPECT_OK(ob_updater_compute_update(u, scan.data(), scan.size() / 3, kOrigin, nullptr, nullptr, batch));
    ++g_checks;
    if (thread_count() <= before) {
      std::fprintf(stderr, "%s:%d: an updater of %u threads started none\n", __FILE__, __LINE__, threads);
      ++g_failures;
    }
    ob_batch_free(batch);
    ob_updater_free(u);
    ++g_checks;
    if (thread_count() != before) {
      std::fprintf(stderr, "%s:%d: %zu threads before an updater of %u threads, %zu after ob_updater_free\n",
                   __FILE__, __LINE__, before, threads, thread_count());
      ++g_failures;
    }
    ob_map* m = nullptr;
    EXPECT_OK(ob_map_new(kResolution, &o, &m));
    EXPECT_OK(ob_map_insert_point_cloud(m, scan.data(), scan.size() / 3, kOrigin, nullptr, -1.0, false, false));
    ob_map_free(m);
    ++g_checks;
    if (thread_count() != before) {
      std::fprintf(stderr, "%s:%d: %zu threads before a map of %u threads, %zu after ob_map_free\n", __FILE__,
                   __LINE__, before, threads, thread_count());
      ++g_failures;
    }
  }
}

int main() {
  test_status_str();
  test_free_joins();
  test_map_tree_calls();
  test_huge_counts();
  test_last_error_thread_local();
  test_updater_new();
  test_batch_accessors();

  ob_options o = ob_options_default();
  o.threads = 1;
  ob_updater* u = nullptr;
  EXPECT_OK(ob_updater_new(kResolution, &o, &u));
  if (!u) {
    std::fprintf(stderr, "cannot create an updater: %s\n", ob_last_error_message());
    return 1;
  }
  {
    // No batch yet: no distribution.
    CHECK(check_view(ob_updater_distribution, static_cast<const ob_updater*>(u)) == 0);
  }
  test_key_ray(u);
  test_key_math(u);
  ob_updater_free(u);

  // Failing scans and skipped points, for every method this build has, on one thread and on
  // several (the parallel paths validate and skip too, and must leave the batch alone as well).
  const struct { ob_method code; const char* name; } methods[] = {
      {OB_METHOD_SERIAL, "serial"},
      {OB_METHOD_SHARED, "shared"},
      {OB_METHOD_KD_MIDPOINT, "kd_midpoint"},
      {OB_METHOD_KD_BALANCED, "kd_balanced"},
      {OB_METHOD_AUTO, "auto"},
  };
  for (const auto& m : methods) {
    for (std::uint32_t threads : {1u, 4u}) {
      ob_options mo = ob_options_default();
      mo.method = m.code;
      mo.threads = threads;
      ob_updater* mu = nullptr;
      ob_updater* strict_mu = nullptr;
      if (ob_updater_new(kResolution, &mo, &mu) != OB_OK) {
        std::printf("method %s (%u threads) not available: %s\n", m.name, threads,
                    ob_last_error_message());
        continue;
      }
      mo.strict = true;
      EXPECT_OK(ob_updater_new(kResolution, &mo, &strict_mu));
      char label[64];
      std::snprintf(label, sizeof label, "%s/%u threads", m.name, threads);
      const int failures_before = g_failures;
      if (strict_mu) test_compute_update_failures(mu, strict_mu);
      test_skipped_points(mu, label);
      ob_updater_free(strict_mu);
      ob_updater_free(mu);
      std::printf("%s: failing scans and skipped points %s\n", label,
                  g_failures == failures_before ? "OK" : "FAILED");
    }
  }

  test_cxx_layer();

  if (g_failures) {
    std::fprintf(stderr, "test_bad_input: %d of %d checks failed\n", g_failures, g_checks);
    return 1;
  }
  std::printf("test_bad_input: all %d checks passed\n", g_checks);
  return 0;
}

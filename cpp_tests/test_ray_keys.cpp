// octobatch::Updater::computeRayKeys against octomap::OcTree::computeRayKeys: the same success
// flag and, on success, the very same key sequence in order, for over a million seeded random
// rays at seven resolutions and a set of hand-picked hard cases (axis-aligned and diagonal rays,
// ends on voxel borders, both ends in one voxel, negative coordinates, rays through key 32768,
// ends at the edge of the key range and out of it).
//
// OctoMap's KeyRay is a fixed buffer of 100000 keys that overflows silently in release builds, so
// every ray is kept under 50000 cells; except in longRays, which gives OctoMap's computeRayKeys a
// larger buffer to compare rays of over 100,000 cells (octobatch has no cap), and the batches of
// such rays.
#include "common.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace {

using octomap::point3d;

// The configurations under test; add methods and thread counts here.
const std::vector<test::Variant> kVariants = {
    {"serial", test::opts(octobatch::Method::Serial, 1)},
    {"auto", octobatch::Options()},
};

const double kResolutions[] = {0.01, 0.05, 0.08, 0.1, 0.2, 0.6, 1.0};

constexpr long kRandomRays = 1050000;
constexpr long kMaxCells = 50000;

struct PerResolution {
  double res;
  std::unique_ptr<octomap::OcTree> tree;
  std::vector<std::unique_ptr<octobatch::Updater>> updaters;  // one per variant
};

struct Counts {
  long rays = 0, compared = 0, hard = 0, out_of_range = 0, empty = 0, keys = 0, mismatches = 0;
  long printed = 0;
};

// Whether OctoMap's KeyRay can hold the ray: both ends in range and under kMaxCells cells.
bool shortEnough(const octomap::OcTree& tree, const point3d& a, const point3d& b) {
  octomap::OcTreeKey ka, kb;
  if (!tree.coordToKeyChecked(a, ka) || !tree.coordToKeyChecked(b, kb)) return true;  // fails early
  long cells = 0;
  for (int i = 0; i < 3; ++i) cells += std::labs(long(ka[i]) - long(kb[i]));
  return cells + 8 < kMaxCells;
}

// Compares one ray in every variant; returns false on a mismatch.
bool compareRay(PerResolution& r, const point3d& origin, const point3d& end, octomap::KeyRay& expected,
                octobatch::KeyRay& got, Counts& c, const char* kind) {
  ++c.rays;
  bool ok_expected = r.tree->computeRayKeys(origin, end, expected);
  if (!ok_expected) ++c.out_of_range;
  else if (expected.size() == 0) ++c.empty;
  c.keys += long(expected.size());
  bool all_equal = true;
  for (size_t v = 0; v < kVariants.size(); ++v) {
    ++c.compared;
    bool ok_got = false;
    std::string error;
    try {
      ok_got = r.updaters[v]->computeRayKeys(origin, end, got);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::string why;
    if (!error.empty()) {
      why = "threw " + error;
    } else if (ok_got != ok_expected) {
      why = test::str("returned ", ok_got, ", OctoMap returned ", ok_expected);
    } else if (ok_got) {
      octobatch::Span<octobatch::Key> keys = got.keys();
      size_t n = std::min(keys.size(), expected.size());
      size_t i = 0;
      while (i < n && keys[i].k[0] == expected.begin()[i][0] && keys[i].k[1] == expected.begin()[i][1] &&
             keys[i].k[2] == expected.begin()[i][2])
        ++i;
      if (i < n || keys.size() != expected.size()) {
        why = test::str(keys.size(), " keys, OctoMap ", expected.size(), "; first difference at index ", i);
        if (i < keys.size()) why += test::str(": got ", test::keyStr(keys[i]));
        if (i < expected.size()) why += test::str(", OctoMap ", test::keyStr(expected.begin()[i]));
        if (i > 0) why += test::str(" (previous key ", test::keyStr(expected.begin()[i - 1]), ")");
      }
    }
    if (!why.empty()) {
      all_equal = false;
      ++c.mismatches;
      test::fail(test::str("ray_keys [", kVariants[v].name, ", ", kind, "] res ", r.res, " origin ",
                           test::pointStr(origin), " end ", test::pointStr(end), ": ", why));
    }
  }
  return all_equal;
}

float snap(double v, double res) { return float(std::round(v / res) * res); }

// --- rays of over 100,000 cells ----------------------------------------------------------------

// OctoMap's KeyRay keeps its 100000 keys in a private std::vector, which computeRayKeys fills
// without a bound in release builds. To run OctoMap's own computeRayKeys (its template, compiled
// here from liboctomap-dev's headers with NDEBUG) on longer rays, the test enlarges that vector:
// an explicit instantiation may name a private member, and this one hands the test a pointer to
// it. (Debian's liboctomap.so is built with assertions, so its copy of computeRayKeys aborts at
// 100,000 keys; this program's own instantiation is the one it calls.)
#ifdef NDEBUG
template <class Tag, typename Tag::type Member>
struct Expose {
  friend typename Tag::type exposed(Tag) { return Member; }
};
struct KeyRayKeys {
  using type = std::vector<octomap::OcTreeKey> octomap::KeyRay::*;
  friend type exposed(KeyRayKeys);
};
template struct Expose<KeyRayKeys, &octomap::KeyRay::ray>;

long keyDistance(const octomap::OcTree& tree, const point3d& a, const point3d& b) {
  const octomap::OcTreeKey ka = tree.coordToKey(a), kb = tree.coordToKey(b);
  long cells = 0;
  for (int i = 0; i < 3; ++i) cells += std::labs(long(ka[i]) - long(kb[i]));
  return cells;
}
#endif

// Rays of 100,000 to 190,000 cells at 0.001 m and 0.002 m (a 161 m ray), fixed and seeded random
// ones: computeRayKeys gives OctoMap's keys, and every method's computeUpdate of the ray's one
// point gives OctoMap's free cells (the ray's keys) and occupied cell. Returns the rays compared.
long longRays(Counts& c) {
#ifndef NDEBUG
  (void)c;
  test::skip("rays of over 100,000 cells", "built without NDEBUG: OctoMap's header asserts that a KeyRay stays "
                                           "under 100,000 keys");
  return 0;
#else
  octomap::KeyRay expected;
  (expected.*exposed(KeyRayKeys())).resize(400000);
  octobatch::KeyRay got;
  test::Rng rng(100000);
  long compared = 0;
  for (double res : {0.001, 0.002}) {
    PerResolution r;
    r.res = res;
    r.tree.reset(new octomap::OcTree(res));
    for (const test::Variant& v : kVariants) r.updaters.emplace_back(new octobatch::Updater(res, v.options));
    const std::vector<test::Variant> variants = test::allVariants();
    std::vector<std::unique_ptr<octobatch::Updater>> batchers;
    for (const test::Variant& v : variants) batchers.emplace_back(new octobatch::Updater(res, v.options));
    std::vector<std::array<point3d, 2>> rays;
    if (res == 0.001) rays.push_back({point3d(-30.5f, -30.2f, -30.1f), point3d(30.3f, 30.4f, 30.6f)});
    else rays.push_back({point3d(-60.1f, -50.3f, -20.2f), point3d(60.2f, 50.1f, 19.7f)});
    const double reach = 30000 * res;  // within the key range of +-32768 cells
    while (rays.size() < (test::light() ? 2u : 4u)) {
      const point3d a(float(rng.uniform(-reach, reach)), float(rng.uniform(-reach, reach)),
                      float(rng.uniform(-reach, reach)));
      const point3d b(float(rng.uniform(-reach, reach)), float(rng.uniform(-reach, reach)),
                      float(rng.uniform(-reach, reach)));
      if (keyDistance(*r.tree, a, b) > 100000) rays.push_back({a, b});
    }
    for (const auto& ray : rays) {
      const long cells = keyDistance(*r.tree, ray[0], ray[1]);
      if (!compareRay(r, ray[0], ray[1], expected, got, c, "long")) continue;
      ++compared;
      CHECK_MSG(expected.size() > 100000, "res ", res, ": a ray of only ", expected.size(), " keys");
      CHECK_MSG(long(expected.size()) <= cells + 8, "res ", res, ": ", expected.size(), " keys for ", cells, " cells");
      // The batch of the ray's one point: free = the ray's keys less the end's, occupied = the end's.
      const octomap::OcTreeKey end = r.tree->coordToKey(ray[1]);
      octomap::KeySet free_cells(expected.begin(), expected.end()), occupied_cells;
      free_cells.erase(end);
      occupied_cells.insert(end);
      octomap::Pointcloud cloud;
      cloud.push_back(ray[1]);
      const test::SortedKeys sorted_free(free_cells), sorted_occupied(occupied_cells);
      for (size_t v = 0; v < variants.size(); ++v) {
        const octobatch::Batch b = batchers[v]->computeUpdate(cloud, ray[0], -1.0);
        const std::string what = test::str("long ray [", variants[v].name, "] res ", res, " from ",
                                           test::pointStr(ray[0]), " to ", test::pointStr(ray[1]));
        test::compareKeySet(what + " free", b.free(), sorted_free);
        test::compareKeySet(what + " occupied", b.occupied(), sorted_occupied);
      }
    }
  }
  return compared;
#endif
}

// Hand-picked hard cases at resolution `res`.
std::vector<std::array<point3d, 2>> hardCases(double res) {
  std::vector<std::array<point3d, 2>> cases;
  auto add = [&](const point3d& a, const point3d& b) {
    cases.push_back({a, b});
    cases.push_back({b, a});
  };
  const float r = float(res);
  const point3d zero(0, 0, 0);
  const int lengths[] = {1, 2, 3, 7, 10, 100, 1000};

  // Axis-aligned rays, from a voxel corner and from inside a voxel, ends on borders and inside.
  for (int n : lengths) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int sign = -1; sign <= 1; sign += 2) {
        point3d d(0, 0, 0);
        d(axis) = float(sign * n) * r;
        add(zero, d);
        const point3d inside(0.3f * r, 0.7f * r, 0.2f * r);
        point3d e = inside;
        e(axis) += float(sign) * (float(n) + 0.5f) * r;
        add(inside, e);
        point3d e2 = inside;
        e2(axis) = float(sign * n) * r;  // end on a border
        add(inside, e2);
      }
    }
  }
  // Diagonal rays: exact ties between axes.
  for (int n : lengths) {
    const float f = float(n) * r;
    add(zero, point3d(f, f, f));
    add(zero, point3d(-f, -f, -f));
    add(zero, point3d(f, -f, f));
    add(zero, point3d(f, f, 0));
    add(zero, point3d(0, -f, f));
    add(point3d(-f, -f, -f), point3d(f, f, f));
    add(point3d(0.5f * r, 0.5f * r, 0.5f * r), point3d(0.5f * r + f, 0.5f * r + f, 0.5f * r + f));
    add(point3d(-0.25f * r, -0.25f * r, -0.25f * r), point3d(f, f, f));
  }
  // Both ends on voxel borders (integer multiples of the resolution).
  test::Rng rng(0x5eedULL + std::uint64_t(res * 1000));
  for (int i = 0; i < 300; ++i) {
    point3d a, b;
    for (int d = 0; d < 3; ++d) {
      a(d) = float(double(long(rng.below(101)) - 50) * res);
      b(d) = float(double(long(rng.below(101)) - 50) * res);
    }
    add(a, b);
    point3d c = a;
    c(int(rng.below(3))) = b(0);  // one border coordinate shared
    add(a, c);
  }
  // Both ends in one voxel, and origin == end.
  add(point3d(0.1f * r, 0.2f * r, 0.3f * r), point3d(0.9f * r, 0.8f * r, 0.7f * r));
  add(point3d(-0.1f * r, -0.2f * r, -0.3f * r), point3d(-0.9f * r, -0.8f * r, -0.7f * r));
  add(point3d(5.1f * r, -3.2f * r, 7.3f * r), point3d(5.9f * r, -3.8f * r, 7.7f * r));
  add(zero, zero);
  add(point3d(0.5f * r, 0.5f * r, 0.5f * r), point3d(0.5f * r, 0.5f * r, 0.5f * r));
  add(zero, point3d(0.999f * r, 0, 0));
  // Negative coordinates.
  add(point3d(-3.7f, -2.1f, -5.5f) * (10 * r), point3d(-0.2f, -9.9f, -1.1f) * (10 * r));
  add(point3d(-37.3f, -0.01f, -12.9f) * r, point3d(-1.5f, -44.4f, -0.6f) * r);
  // Through key 32768 (coordinate 0), with tiny and signed-zero coordinates.
  const float tiny = 1e-6f;
  add(point3d(-0.5f * r, 0.2f * r, -0.1f * r), point3d(0.5f * r, -0.3f * r, 0.4f * r));
  add(point3d(-tiny, -tiny, -tiny), point3d(tiny, tiny, tiny));
  add(point3d(-tiny, 0, 0), point3d(tiny, 0, 0));
  add(point3d(-0.0f, -0.0f, -0.0f), point3d(3 * r, -2 * r, r));
  add(point3d(-0.0f, 0.0f, -0.0f), point3d(-tiny, -tiny, tiny));
  add(point3d(-2.5f * r, -2.5f * r, -2.5f * r), point3d(2.5f * r, 2.5f * r, 2.5f * r));
  add(point3d(-std::numeric_limits<float>::denorm_min(), 0, 0), point3d(r, r, r));

  // The edge of the key range: coordinates in [-32768 res, 32768 res).
  const double edge = 32768.0 * res;
  const float e_hi = float(edge);
  const float below_hi = std::nextafter(e_hi, 0.0f);
  const float above_hi = std::nextafter(e_hi, std::numeric_limits<float>::infinity());
  const float e_lo = float(-edge);
  const float above_lo = std::nextafter(e_lo, 0.0f);
  const float below_lo = std::nextafter(e_lo, -std::numeric_limits<float>::infinity());
  const float highs[] = {e_hi, below_hi, above_hi, std::nextafter(below_hi, 0.0f), float(edge - 1e-3 * res)};
  const float lows[] = {e_lo, above_lo, below_lo, std::nextafter(above_lo, 0.0f), float(-edge + 1e-3 * res)};
  for (float h : highs) {
    add(point3d(h - 10 * r, 0, 0), point3d(h, 0.5f * r, 0.25f * r));
    add(point3d(h - 10 * r, h - 3 * r, h - 7 * r), point3d(h, h, h));
    add(point3d(0.1f * r, h - 40 * r, 0.2f * r), point3d(-0.2f * r, h, 0.3f * r));
    add(point3d(h, h, h), point3d(h, h, h));
    add(point3d(h, 0, 0), point3d(h, 0, 5 * r));  // along the edge
  }
  for (float l : lows) {
    add(point3d(l + 10 * r, 0, 0), point3d(l, -0.5f * r, 0.25f * r));
    add(point3d(l + 10 * r, l + 3 * r, l + 7 * r), point3d(l, l, l));
    add(point3d(0.1f * r, 0.2f * r, l + 40 * r), point3d(-0.2f * r, 0.3f * r, l));
    add(point3d(l, l, l), point3d(l, l, l));
    add(point3d(l, 0, 0), point3d(l, 0, -5 * r));
  }
  add(point3d(below_hi, 0, 0), point3d(below_hi - 1000 * r, 0.5f, -0.5f));
  add(point3d(above_lo, 0, 0), point3d(above_lo + 1000 * r, -0.5f, 0.5f));
  // Out of range: one end or both.
  add(zero, point3d(float(edge * 1.5), 0, 0));
  add(zero, point3d(0, float(-edge * 1.2), 0));
  add(point3d(0, 0, float(edge * 3)), point3d(r, r, r));
  add(point3d(float(edge * 2), float(edge * 2), 0), point3d(float(edge * 2) + r, float(edge * 2), 0));
  add(point3d(float(-edge - 5 * res), 0, 0), point3d(float(-edge + 5 * res), 0, 0));
  return cases;
}

// A random ray at resolution `res`.
std::array<point3d, 2> randomRay(test::Rng& rng, double res) {
  const double edge = 32768.0 * res;
  point3d origin;
  double region = rng.uniform();
  for (int d = 0; d < 3; ++d) {
    if (region < 0.45) origin(d) = float(rng.uniform(-100 * res, 100 * res));           // near key 32768
    else if (region < 0.8) origin(d) = float(rng.uniform(-0.95 * edge, 0.95 * edge));    // anywhere
    else if (rng.chance(0.5)) origin(d) = float((rng.chance(0.5) ? 1 : -1) * (edge - rng.logUniform(1e-3, 200) * res));
    else origin(d) = float(rng.uniform(-20 * res, 20 * res));                             // near an edge
  }
  point3d dir;
  double shape = rng.uniform();
  if (shape < 0.6) {
    dir = rng.unitVector();
  } else if (shape < 0.75) {  // axis-aligned
    dir = point3d(0, 0, 0);
    dir(int(rng.below(3))) = rng.chance(0.5) ? 1.0f : -1.0f;
  } else if (shape < 0.85) {  // in a coordinate plane
    dir = rng.unitVector();
    dir(int(rng.below(3))) = 0;
    if (dir.norm() < 1e-3) dir = point3d(1, 0, 0);
    dir.normalize();
  } else {  // diagonal
    for (int d = 0; d < 3; ++d) dir(d) = rng.chance(0.5) ? 1.0f : -1.0f;
    if (rng.chance(0.3)) dir(int(rng.below(3))) = 0;
    dir.normalize();
  }
  double length_cells;
  double l = rng.uniform();
  if (l < 0.6) length_cells = rng.logUniform(1e-3, 10);
  else if (l < 0.95) length_cells = rng.logUniform(10, 1000);
  else length_cells = rng.logUniform(1000, 28000);
  point3d end = origin + dir * float(length_cells * res);
  if (rng.chance(0.25))
    for (int d = 0; d < 3; ++d)
      if (rng.chance(0.5)) end(d) = snap(end(d), res);
  if (rng.chance(0.2))
    for (int d = 0; d < 3; ++d)
      if (rng.chance(0.5)) origin(d) = snap(origin(d), res);
  if (rng.chance(0.01)) end(int(rng.below(3))) = float((rng.chance(0.5) ? 1 : -1) * edge * rng.uniform(1.0, 1.1));
  if (rng.chance(0.005)) origin(int(rng.below(3))) = float((rng.chance(0.5) ? 1 : -1) * edge * rng.uniform(1.0, 1.1));
  return {origin, end};
}

}  // namespace

int main() {
  test::Stopwatch clock;
  test::QuietCerr quiet;  // OctoMap warns on every out-of-range ray
  std::vector<PerResolution> per_res;
  for (double res : kResolutions) {
    PerResolution r;
    r.res = res;
    r.tree.reset(new octomap::OcTree(res));
    for (const test::Variant& v : kVariants) r.updaters.emplace_back(new octobatch::Updater(res, v.options));
    per_res.push_back(std::move(r));
  }
  octomap::KeyRay expected;
  octobatch::KeyRay got;
  Counts c;
  double hard_seconds = 0;

  // Hand-picked cases.
  {
    test::Stopwatch t;
    for (PerResolution& r : per_res) {
      for (const auto& ray : hardCases(r.res)) {
        CHECK_MSG(shortEnough(*r.tree, ray[0], ray[1]), "hard case too long for OctoMap's KeyRay");
        if (!shortEnough(*r.tree, ray[0], ray[1])) continue;
        ++c.hard;
        compareRay(r, ray[0], ray[1], expected, got, c, "hard");
      }
    }
    hard_seconds = t.seconds();
  }
  const long hard_out_of_range = c.out_of_range;

  // Seeded random rays.
  test::Rng rng(20240601);
  long random = 0;
  const long random_rays = test::light() ? kRandomRays / 4 : kRandomRays;
  while (random < random_rays) {
    PerResolution& r = per_res[size_t(random % long(per_res.size()))];
    std::array<point3d, 2> ray = randomRay(rng, r.res);
    if (!shortEnough(*r.tree, ray[0], ray[1])) continue;
    ++random;
    compareRay(r, ray[0], ray[1], expected, got, c, "random");
  }

  test::Stopwatch long_clock;
  const long long_rays = longRays(c);
  const double long_seconds = long_clock.seconds();

  // Both outcomes were exercised.
  CHECK_MSG(hard_out_of_range > 0, "no hard case was out of range");
  CHECK_MSG(c.out_of_range > hard_out_of_range, "no random ray was out of range");
  CHECK_MSG(c.empty > 0, "no ray had both ends in one voxel");

  std::printf("ray_keys: %ld rays compared (%ld hard cases, %ld random; %ld out of range, %ld in one voxel; "
              "%ld OctoMap keys) x %zu variants = %ld comparisons, %ld mismatches, %.1f s (hard cases %.2f s)\n",
              c.rays, c.hard, random, c.out_of_range, c.empty, c.keys, kVariants.size(), c.compared, c.mismatches,
              clock.seconds(), hard_seconds);
  std::printf("ray_keys: %ld rays of over 100,000 cells equal to OctoMap's, and their batches in %zu variants, "
              "%.1f s\n",
              long_rays, test::allVariants().size(), long_seconds);
  return test::result();
}

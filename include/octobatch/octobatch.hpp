// octobatch: OctoMap-exact occupancy-map updates, fast. The C++ layer over the C ABI.
//
// Header-only and move-only RAII; every failure of the C ABI becomes an octobatch::Error carrying
// the status and the message. This header does not need OctoMap: the members that take OctoMap
// types are declared here and defined in <octobatch/octomap.hpp>, which includes OctoMap.
#ifndef OCTOBATCH_HPP
#define OCTOBATCH_HPP

#include <octobatch/octobatch.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace octomath {
class Vector3;
class Pose6D;
}  // namespace octomath

namespace octomap {
typedef octomath::Vector3 point3d;
typedef octomath::Pose6D pose6d;
class Pointcloud;
class OcTreeKey;
class OcTree;
}  // namespace octomap

namespace octobatch {

/// A failure reported by the C ABI: its status code and message.
class Error : public std::runtime_error {
 public:
  /// An error with `status` and the detail `message`.
  Error(ob_status status, const std::string& message)
      : std::runtime_error(std::string(ob_status_str(status)) + ": " + message), status_(status) {}

  /// The status code (OB_NULL_ARGUMENT, OB_INVALID_ARGUMENT, ...).
  ob_status status() const noexcept { return status_; }

 private:
  ob_status status_;
};

/// Throws an Error for any status but OB_OK, with this thread's last error message.
inline void check(ob_status status) {
  if (status != OB_OK) throw Error(status, ob_last_error_message());
}

/// The library's version string, "MAJOR.MINOR.PATCH".
inline const char* version() noexcept { return ob_version_string(); }

/// How the rays of a scan are distributed over threads and batched.
enum class Method : ob_method {
  Serial = OB_METHOD_SERIAL,         ///< one thread, the reference
  Shared = OB_METHOD_SHARED,         ///< OctoMap's OpenMP scheme: parallel rays, one locked set
  KdMidpoint = OB_METHOD_KD_MIDPOINT,  ///< the paper's k-d ray distribution, midpoint splits
  KdBalanced = OB_METHOD_KD_BALANCED,  ///< the paper's k-d ray distribution, balanced splits
  Auto = OB_METHOD_AUTO,             ///< the fastest exact method (the default)
};

/// Settings of an Updater, chainable: `Options().threads(8).method(Method::Auto)`.
class Options {
 public:
  /// All cores, Method::Auto, not strict.
  Options() : o_(ob_options_default()) {}

  /// Worker threads; 0 means one per core.
  Options& threads(unsigned n) { o_.threads = n; return *this; }
  /// The batching method.
  Options& method(Method m) { o_.method = static_cast<ob_method>(m); return *this; }
  /// When true, NaN/infinite or out-of-range points throw instead of being skipped.
  Options& strict(bool on) { o_.strict = on; return *this; }

  /// Worker threads (0: one per core).
  unsigned threads() const { return o_.threads; }
  /// The batching method.
  Method method() const { return static_cast<Method>(o_.method); }
  /// Whether invalid points throw.
  bool strict() const { return o_.strict; }
  /// The C struct.
  const ob_options& c() const { return o_; }

 private:
  ob_options o_;
};

/// The key of a leaf cell, layout-compatible with octomap::OcTreeKey.
typedef ob_key Key;

/// Counts and timings of a batch.
typedef ob_batch_stats BatchStats;

/// What one thread did for a batch.
typedef ob_thread_stats ThreadStats;

/// One thread's share of a ray distribution: its box in spherical coordinates (radians), its
/// rays and its estimated workload (cells to traverse).
struct ThreadShare {
  float azimuth_min = 0, azimuth_max = 0, polar_min = 0, polar_max = 0;
  std::size_t rays = 0;
  std::uint64_t workload = 0;
};

/// A read-only view of contiguous elements.
template <class T>
class Span {
 public:
  Span() = default;
  /// A view of `size` elements at `data`.
  Span(const T* data, std::size_t size) : data_(data), size_(size) {}
  const T* begin() const { return data_; }                    ///< first element
  const T* end() const { return data_ + size_; }              ///< one past the last
  const T* data() const { return data_; }                     ///< first element
  std::size_t size() const { return size_; }                  ///< number of elements
  bool empty() const { return size_ == 0; }                   ///< true when size() is 0
  const T& operator[](std::size_t i) const { return data_[i]; }  ///< element i, unchecked

 private:
  const T* data_ = nullptr;
  std::size_t size_ = 0;
};

/// Owns one C handle and frees it with `Free`; move-only.
template <class T, void (*Free)(T*)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(T* h) : h_(h) {}
  Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) { Free(h_); h_ = std::exchange(o.h_, nullptr); }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { Free(h_); }
  T* get() const { return h_; }

 private:
  T* h_ = nullptr;
};

/// The free and occupied keys of one scan, disjoint, each in Morton order.
class Batch {
 public:
  /// An empty batch.
  Batch() {
    ob_batch* b = nullptr;
    check(ob_batch_new(&b));
    h_ = Handle<ob_batch, ob_batch_free>(b);
  }

  /// The free keys (cells crossed by rays, minus the occupied ones).
  Span<Key> freeKeys() const { return view(ob_batch_free_keys); }
  /// The occupied keys (cells of measured end points).
  Span<Key> occupiedKeys() const { return view(ob_batch_occupied_keys); }
  /// The free keys as octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline Span<octomap::OcTreeKey> free() const;
  /// The occupied keys as octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline Span<octomap::OcTreeKey> occupied() const;

  /// Replaces the contents of two OctoMap KeySets (or any sets of OcTreeKey) with the batch.
  template <class KeySet>
  void toKeySets(KeySet& free_cells, KeySet& occupied_cells) const {
    fill(freeKeys(), free_cells);
    fill(occupiedKeys(), occupied_cells);
  }

  /// Counts and timings.
  BatchStats stats() const {
    BatchStats s;
    check(ob_batch_get_stats(h_.get(), &s));
    return s;
  }

  /// What each thread did (one entry for the serial and shared methods).
  std::vector<ThreadStats> threadStats() const {
    std::size_t n = 0;
    check(ob_batch_thread_count(h_.get(), &n));
    std::vector<ThreadStats> out(n);
    for (std::size_t i = 0; i < n; ++i) check(ob_batch_thread_stats(h_.get(), i, &out[i]));
    return out;
  }

  /// The C handle.
  ob_batch* handle() const { return h_.get(); }

 private:
  Span<Key> view(ob_status (*get)(const ob_batch*, const ob_key**, size_t*)) const {
    const ob_key* keys = nullptr;
    size_t n = 0;
    check(get(h_.get(), &keys, &n));
    return Span<Key>(keys, n);
  }
  template <class KeySet>
  static void fill(Span<Key> keys, KeySet& set) {
    set.clear();
    for (const Key& k : keys) set.insert(typename KeySet::value_type(k.k[0], k.k[1], k.k[2]));
  }

  Handle<ob_batch, ob_batch_free> h_;
};

/// The keys of one ray, as OctoMap's KeyRay.
class KeyRay {
 public:
  /// An empty ray.
  KeyRay() {
    ob_key_ray* r = nullptr;
    check(ob_key_ray_new(&r));
    h_ = Handle<ob_key_ray, ob_key_ray_free>(r);
  }
  /// The keys, origin cell first, end cell excluded.
  Span<Key> keys() const {
    const ob_key* keys = nullptr;
    size_t n = 0;
    check(ob_key_ray_keys(h_.get(), &keys, &n));
    return Span<Key>(keys, n);
  }
  const Key* begin() const { return keys().begin(); }  ///< first key
  const Key* end() const { return keys().end(); }      ///< one past the last key
  std::size_t size() const { return keys().size(); }   ///< number of keys
  /// The C handle.
  ob_key_ray* handle() const { return h_.get(); }

 private:
  Handle<ob_key_ray, ob_key_ray_free> h_;
};

/// Computes OctoMap-exact key batches for one resolution, with its own thread pool and buffers.
///
/// It holds a bounding-box limit as octomap::OcTree does (setBBXMin, setBBXMax, useBBXLimit).
/// One Updater is used by one thread at a time; different Updaters may run at once.
class Updater {
 public:
  /// An updater for cells of `resolution` metres; throws Error on a bad resolution or options.
  explicit Updater(double resolution, const Options& options = Options()) : params_(ob_update_params_default()) {
    ob_updater* u = nullptr;
    check(ob_updater_new(resolution, &options.c(), &u));
    h_ = Handle<ob_updater, ob_updater_free>(u);
  }

  /// The cell size in metres.
  double getResolution() const {
    double r = 0;
    check(ob_updater_resolution(h_.get(), &r));
    return r;
  }

  /// Sets the minimum corner of the bounding box (x, y, z).
  void setBBXMin(const float* xyz) { std::copy(xyz, xyz + 3, params_.bbx_min); }
  /// Sets the maximum corner of the bounding box (x, y, z).
  void setBBXMax(const float* xyz) { std::copy(xyz, xyz + 3, params_.bbx_max); }
  /// Sets the minimum corner of the bounding box (needs <octobatch/octomap.hpp>).
  inline void setBBXMin(const octomap::point3d& min);
  /// Sets the maximum corner of the bounding box (needs <octobatch/octomap.hpp>).
  inline void setBBXMax(const octomap::point3d& max);
  /// Turns the bounding-box limit on or off (OctoMap's useBBXLimit).
  void useBBXLimit(bool enable) { params_.use_bbx_limit = enable; }
  /// Whether the bounding-box limit is on (OctoMap's bbxSet).
  bool bbxSet() const { return params_.use_bbx_limit; }

  /// Batches `n` points at `xyz` (x0 y0 z0 x1 ...) seen from `origin` (3 floats) into `out`.
  void computeUpdate(const float* xyz, std::size_t n, const float* origin, Batch& out,
                     double maxrange = -1.0, bool discretize = false) {
    compute(xyz, n, origin, nullptr, params(maxrange, discretize), out);
  }

  /// The batch of OctoMap's computeUpdate(scan, origin, free, occupied, maxrange).
  inline Batch computeUpdate(const octomap::Pointcloud& scan, const octomap::point3d& origin,
                             double maxrange = -1.0);
  /// As OcTree::computeUpdate: fills two KeySets (cleared first).
  template <class KeySet>
  void computeUpdate(const octomap::Pointcloud& scan, const octomap::point3d& origin,
                     KeySet& free_cells, KeySet& occupied_cells, double maxrange) {
    computeUpdate(scan, origin, maxrange).toKeySets(free_cells, occupied_cells);
  }
  /// The batch of OctoMap's computeDiscreteUpdate(scan, origin, free, occupied, maxrange).
  inline Batch computeDiscreteUpdate(const octomap::Pointcloud& scan, const octomap::point3d& origin,
                                     double maxrange = -1.0);
  /// Batches into an existing Batch, reusing its memory; `frame` may be nullptr.
  inline void computeUpdate(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                            const octomap::pose6d* frame, Batch& out, double maxrange = -1.0,
                            bool discretize = false);

  /// Drop-in for tree.insertPointCloud(scan, sensor_origin, maxrange, lazy_eval, discretize):
  /// batches here, then applies the keys with tree.updateNode. The tree's bounding-box limit
  /// is used when tree.bbxSet(). Throws Error when the tree's resolution differs.
  inline void insertPointCloud(octomap::OcTree& tree, const octomap::Pointcloud& scan,
                               const octomap::point3d& sensor_origin, double maxrange = -1.0,
                               bool lazy_eval = false, bool discretize = false);
  /// Drop-in for tree.insertPointCloud(scan, sensor_origin, frame_origin, maxrange, lazy_eval,
  /// discretize): scan and sensor origin are in the frame `frame_origin`.
  inline void insertPointCloud(octomap::OcTree& tree, const octomap::Pointcloud& scan,
                               const octomap::point3d& sensor_origin,
                               const octomap::pose6d& frame_origin, double maxrange = -1.0,
                               bool lazy_eval = false, bool discretize = false);

  /// OctoMap's computeRayKeys: false (and `ray` unchanged) when an end is out of the key range.
  bool computeRayKeys(const float* origin, const float* end, KeyRay& ray) const {
    ob_status s = ob_updater_compute_ray_keys(h_.get(), origin, end, ray.handle());
    if (s == OB_OUT_OF_RANGE) return false;
    check(s);
    return true;
  }
  /// OctoMap's computeRayKeys on point3d (needs <octobatch/octomap.hpp>).
  inline bool computeRayKeys(const octomap::point3d& origin, const octomap::point3d& end,
                             KeyRay& ray) const;

  /// OctoMap's coordToKeyChecked: false when a coordinate is out of range or not finite.
  bool coordToKeyChecked(const float* xyz, Key& key) const {
    ob_status s = ob_updater_coord_to_key(h_.get(), xyz, &key);
    if (s == OB_OUT_OF_RANGE) return false;
    check(s);
    return true;
  }
  /// The centre of the cell `key` (OctoMap's keyToCoord), written to `xyz`.
  void keyToCoord(const Key& key, float* xyz) const { check(ob_updater_key_to_coord(h_.get(), key, xyz)); }

  /// The number of worker threads (Options::threads, with 0 resolved to the cores).
  std::size_t threads() const {
    std::size_t n = 0;
    check(ob_updater_threads(h_.get(), &n));
    return n;
  }

  /// How the last batch's rays were distributed over threads (empty for Method::Serial and
  /// Method::Shared, which do not distribute).
  std::vector<ThreadShare> distribution() const {
    std::vector<ThreadShare> out;
    for (std::size_t t = 0;; ++t) {
      float b[4];
      ThreadShare share;
      const ob_status s = ob_updater_distribution(h_.get(), t, b, &share.rays, &share.workload);
      if (s == OB_OUT_OF_RANGE) break;
      check(s);
      share.azimuth_min = b[0];
      share.azimuth_max = b[1];
      share.polar_min = b[2];
      share.polar_max = b[3];
      out.push_back(share);
    }
    return out;
  }

  /// The batch of the last insertPointCloud call.
  const Batch& lastBatch() const { return batch_; }
  /// The C handle.
  ob_updater* handle() const { return h_.get(); }

 private:
  ob_update_params params(double maxrange, bool discretize) const {
    ob_update_params p = params_;
    p.maxrange = maxrange;
    p.discretize = discretize;
    return p;
  }
  void compute(const float* xyz, std::size_t n, const float* origin, const ob_pose* frame,
               const ob_update_params& p, Batch& out) {
    check(ob_updater_compute_update(h_.get(), xyz, n, origin, frame, &p, out.handle()));
  }
  inline void compute(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                      const octomap::pose6d* frame, const ob_update_params& p, Batch& out);
  inline void insert(octomap::OcTree& tree, const octomap::Pointcloud& scan,
                     const octomap::point3d& sensor_origin, const octomap::pose6d* frame,
                     double maxrange, bool lazy_eval, bool discretize);

  Handle<ob_updater, ob_updater_free> h_;
  ob_update_params params_;
  Batch batch_;
};

}  // namespace octobatch

#endif  // OCTOBATCH_HPP

/// @file
/// octobatch: OctoMap-exact occupancy-map updates, fast. The C++ layer over the C ABI.
///
/// Header-only and move-only RAII; every failure of the C ABI becomes an octobatch::Error carrying
/// the status and the message. This header does not need OctoMap: the members that take OctoMap
/// types are declared here and defined in <octobatch/octomap.hpp>, which includes OctoMap.
#ifndef OCTOBATCH_HPP
#define OCTOBATCH_HPP

// C++11 or later, as OctoMap 1.9 itself: one clear message instead of a page of errors.
#if __cplusplus < 201103L
#error "octobatch's C++ headers need C++11 or later (-std=c++11), as OctoMap 1.9 does"
#else

#include <octobatch/octobatch.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <istream>
#include <iterator>
#include <list>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

/// @cond
// OctoMap's types, declared for the members that take them (<octobatch/octomap.hpp> defines those).
namespace octomath {
class Vector3;
class Pose6D;
}  // namespace octomath

namespace octomap {
typedef octomath::Vector3 point3d;
typedef octomath::Pose6D pose6d;
class Pointcloud;
class ScanNode;
class OcTreeKey;
class OcTree;
template <class NODE>
class OccupancyOcTreeBase;
}  // namespace octomap
/// @endcond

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
typedef ob_thread_share ThreadShare;

/// What one insertPointCloud of a Map did: its batch's statistics, the seconds its apply took
/// and the subtrees the apply was split into (1: serial).
typedef ob_insert_stats InsertStats;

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
  /// Takes ownership of `h` (may be NULL).
  explicit Handle(T* h) : h_(h) {}
  /// Takes `o`'s handle; `o` is left empty.
  Handle(Handle&& o) noexcept : h_(o.h_) { o.h_ = nullptr; }
  /// Frees the handle held, then takes `o`'s; `o` is left empty.
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      Free(h_);
      h_ = o.h_;
      o.h_ = nullptr;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { Free(h_); }
  /// The C handle (NULL when empty), still owned by this object.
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
  Span<Key> freeKeys() const { return view(ob_batch_free_cells); }
  /// The occupied keys (cells of measured end points).
  Span<Key> occupiedKeys() const { return view(ob_batch_occupied_cells); }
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

  /// The resolution of the Updater that filled the batch last (0 while it was never filled).
  double getResolution() const {
    double r = 0;
    check(ob_batch_resolution(h_.get(), &r));
    return r;
  }

  /// Counts and timings.
  BatchStats stats() const {
    BatchStats s;
    check(ob_batch_get_stats(h_.get(), &s));
    return s;
  }

  /// What each thread did (one entry for the serial and shared methods).
  std::vector<ThreadStats> threadStats() const {
    const ThreadStats* data = nullptr;
    std::size_t n = 0;
    check(ob_batch_thread_stats(h_.get(), &data, &n));
    return std::vector<ThreadStats>(data, data + n);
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
    check(ob_key_ray_view(h_.get(), &keys, &n));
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

/// Computes OctoMap-exact key batches for one resolution, with its own threads and buffers: the
/// calling thread works beside threads - 1 workers, which spin for 0.2 ms after each step before
/// they sleep, as OpenMP's threads do.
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

  /// Drop-in for tree.insertPointCloud(scan, sensor_origin, maxrange, lazy_eval, discretize) on
  /// any OctoMap occupancy tree (OcTree, ColorOcTree, OcTreeStamped, a class derived from them):
  /// batches here, then applies the batch with octobatch::applyBatch, which gives the tree of
  /// OctoMap's per-key updateNode bit for bit. The tree's bounding-box limit is used when
  /// tree.bbxSet(). Throws Error when the tree's resolution differs (the tree untouched).
  /// (Needs <octobatch/octomap.hpp>.)
  template <class NODE>
  inline void insertPointCloud(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                               const octomap::point3d& sensor_origin, double maxrange = -1.0,
                               bool lazy_eval = false, bool discretize = false);
  /// Drop-in for tree.insertPointCloud(scan, sensor_origin, frame_origin, maxrange, lazy_eval,
  /// discretize): scan and sensor origin are in the frame `frame_origin`.
  template <class NODE>
  inline void insertPointCloud(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                               const octomap::point3d& sensor_origin,
                               const octomap::pose6d& frame_origin, double maxrange = -1.0,
                               bool lazy_eval = false, bool discretize = false);
  /// Drop-in for OctoMap 1.9's tree.insertPointCloudRays(scan, sensor_origin, maxrange,
  /// lazy_eval): ray after ray, the ray's free cells then its end point's cell, every point
  /// counted (a cell seen twice is updated twice); `maxrange` is ignored, as OctoMap ignores it;
  /// rays with an end outside the key range are skipped. The same tree as OctoMap's, bit for bit.
  template <class NODE>
  inline void insertPointCloudRays(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                                   const octomap::point3d& sensor_origin, double maxrange = -1.0,
                                   bool lazy_eval = false);
  /// Drop-in for tree.insertRay(origin, end, maxrange, lazy_eval): the ray's free cells, then the
  /// end point's cell as occupied; a ray longer than `maxrange` (> 0) is cut there and adds no
  /// occupied cell. False, with the tree untouched, when an end is outside the key range.
  template <class NODE>
  inline bool insertRay(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::point3d& origin,
                        const octomap::point3d& end, double maxrange = -1.0, bool lazy_eval = false);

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

  /// How the last batch's rays were distributed over threads (empty unless the method is
  /// Method::KdMidpoint or Method::KdBalanced, which distribute rays up front).
  std::vector<ThreadShare> distribution() const {
    const ob_thread_share* data = nullptr;
    std::size_t n = 0;
    check(ob_updater_distribution(h_.get(), &data, &n));
    return std::vector<ThreadShare>(data, data + n);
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
  template <class NODE>
  inline void insert(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                     const octomap::point3d& sensor_origin, const octomap::pose6d* frame,
                     double maxrange, bool lazy_eval, bool discretize);
  /// Throws Error (OB_INVALID_ARGUMENT) unless a tree's resolution is the updater's.
  void checkResolution(double tree_resolution) const {
    if (tree_resolution != getResolution())
      throw Error(OB_INVALID_ARGUMENT, "the tree's resolution differs from the updater's");
  }

  Handle<ob_updater, ob_updater_free> h_;
  ob_update_params params_;
  Batch batch_;
  KeyRay ray_;
};

// ============================================================================================
// octobatch::Map: a Rust-owned occupancy octree with octomap::OcTree's semantics and files.
// (This section is maintained with src/map and src/ffi/map.rs.)
// ============================================================================================

/// A node found by Map::search; converts to false when nothing was found (unknown space).
class Node {
 public:
  Node() = default;
  /// A found node.
  explicit Node(const ob_node& n) : n_(n), found_(true) {}
  /// True when a node was found.
  explicit operator bool() const { return found_; }
  /// Its log-odds (OcTreeNode::getLogOdds).
  float getLogOdds() const { return n_.log_odds; }
  /// Its log-odds (OcTreeNode::getValue).
  float getValue() const { return n_.log_odds; }
  /// Its occupancy probability (OcTreeNode::getOccupancy).
  double getOccupancy() const { return 1. - (1. / (1. + std::exp(double(n_.log_odds)))); }
  /// Its depth: the requested depth, or less when a pruned leaf covers the key.
  unsigned getDepth() const { return n_.depth; }

 private:
  ob_node n_{0.0f, 0};
  bool found_ = false;
};

/// The getters of a node seen by an iteration (OctoMap's iterator methods) over the C struct `C`
/// (`ob_leaf` or `ob_tree_node`): key, depth, log-odds, size and centre.
template <class C>
struct IteratedNode : C {
  /// The node's key (for depth 16 the cell's key, above the key of its centre).
  const Key& getKey() const { return this->key; }
  /// Its depth, 0 (root) to 16.
  unsigned getDepth() const { return this->depth; }
  /// Its log-odds.
  float getLogOdds() const { return this->log_odds; }
  /// Its log-odds (OcTreeNode::getValue).
  float getValue() const { return this->log_odds; }
  /// Its occupancy probability.
  double getOccupancy() const { return 1. - (1. / (1. + std::exp(double(this->log_odds)))); }
  /// Its edge length in metres.
  double getSize() const { return this->size; }
  /// Its centre, x.
  double getX() const { return this->center[0]; }
  /// Its centre, y.
  double getY() const { return this->center[1]; }
  /// Its centre, z.
  double getZ() const { return this->center[2]; }
  /// Its centre as a point3d (needs <octobatch/octomap.hpp>).
  inline octomap::point3d getCoordinate() const;
};

/// One leaf of a Map: key (OctoMap's iterator key), depth, size, centre and log-odds.
struct Leaf : IteratedNode<ob_leaf> {};
static_assert(sizeof(Leaf) == sizeof(ob_leaf), "Leaf adds no members to ob_leaf");

/// One node of a Map, inner or leaf, as OctoMap's tree_iterator shows it.
struct TreeNode : IteratedNode<ob_tree_node> {
  /// OctoMap's isLeaf(): no children, or at the iteration's maximum depth.
  bool isLeaf() const { return is_leaf; }
};
static_assert(sizeof(TreeNode) == sizeof(ob_tree_node), "TreeNode adds no members to ob_tree_node");

/// A node of a Map, OctoMap's `NODE*` made safe: a value naming the node (map, key, depth) and
/// the map's state when it was made. It is valid until the map's next change; a change made
/// through a handle (`createNodeChild(handle, i)`, `expandNode(handle)`, ...) refreshes that
/// handle. Using a stale handle, or one of another map, throws Error (OB_INVALID_ARGUMENT) and
/// changes nothing. A default-constructed handle is empty (getRoot() of an empty map).
class NodeHandle {
 public:
  /// An empty handle: converts to false; every call with it throws.
  NodeHandle() : h_() {}
  /// Wraps the C handle.
  explicit NodeHandle(const ob_node_handle& h) : h_(h) {}
  /// False for an empty handle (OctoMap's NULL node).
  explicit operator bool() const { return h_.map != 0; }
  /// The node's key (OctoMap's iterator key: for depth 16 the cell's key, above that of the
  /// node's centre).
  const Key& getKey() const { return h_.key; }
  /// The node's depth, 0 (the root) to 16.
  unsigned getDepth() const { return h_.depth; }
  /// The C handle.
  const ob_node_handle& c() const { return h_; }
  /// The C handle, for calls that refresh it.
  ob_node_handle* c_mut() { return &h_; }

 private:
  ob_node_handle h_;
};

/// A snapshot of `T`s (the C struct `C`) owned by the handle `H`, for range-for.
template <class T, class C, class H, ob_status (*View)(const H*, const C**, size_t*), void (*Free)(H*)>
class Snapshot {
 public:
  /// Nothing.
  Snapshot() = default;
  /// Takes ownership of a snapshot handle.
  explicit Snapshot(H* h) : h_(h) {
    const C* d = nullptr;
    check(View(h, &d, &n_));
    data_ = static_cast<const T*>(d);
  }
  const T* begin() const { return data_; }                       ///< first item
  const T* end() const { return data_ + n_; }                    ///< one past the last
  std::size_t size() const { return n_; }                        ///< number of items
  bool empty() const { return n_ == 0; }                         ///< true when there are none
  const T& operator[](std::size_t i) const { return data_[i]; }  ///< item i, unchecked

 private:
  Handle<H, Free> h_;
  const T* data_ = nullptr;
  std::size_t n_ = 0;
};

/// A snapshot of leaves in OctoMap's order (depth first, children 0..7), for range-for.
typedef Snapshot<Leaf, ob_leaf, ob_leaves, ob_leaves_view, ob_leaves_free> Leaves;

/// A snapshot of every node, inner ones included, in OctoMap's order (begin_tree), for range-for.
typedef Snapshot<TreeNode, ob_tree_node, ob_tree_nodes, ob_tree_nodes_view, ob_tree_nodes_free> TreeNodes;

/// Bytes owned by the library (a .bt or .ot file in memory).
class Bytes {
 public:
  /// Takes ownership of a bytes handle.
  explicit Bytes(ob_bytes* h) : h_(h) { check(ob_bytes_view(h, &data_, &n_)); }
  const std::uint8_t* data() const { return data_; }  ///< the bytes (nullptr when empty)
  std::size_t size() const { return n_; }            ///< how many
  /// A copy as a string.
  std::string str() const { return n_ ? std::string(reinterpret_cast<const char*>(data_), n_) : std::string(); }

 private:
  Handle<ob_bytes, ob_bytes_free> h_;
  const std::uint8_t* data_ = nullptr;
  std::size_t n_ = 0;
};

/// A changed key of change detection: the key and whether the node is new.
typedef ob_changed_key ChangedKey;

/// An occupancy octree with the semantics of octomap::OcTree, bit for bit (same updates, same
/// queries, same .bt and .ot bytes), whose batches are computed and applied in parallel.
///
/// Method names and defaults follow OctoMap. Failures throw octobatch::Error; the file methods
/// that return bool in OctoMap return true, or throw. One Map is used by one thread at a time.
class Map {
 public:
  /// An empty map with cells of `resolution` metres and OctoMap's default parameters.
  explicit Map(double resolution, const Options& options = Options()) {
    ob_map* m = nullptr;
    check(ob_map_new(resolution, &options.c(), &m));
    h_ = Handle<ob_map, ob_map_free>(m);
  }
  /// OctoMap's OcTree(filename): the nodes and resolution of the .bt file `filename`, with
  /// OctoMap's default parameters. Throws where OctoMap would print an error and leave an empty
  /// tree (a missing or invalid file).
  explicit Map(const std::string& filename, const Options& options = Options()) : Map(0.1, options) {
    readBinary(filename);
  }
  /// Takes ownership of a map handle.
  explicit Map(ob_map* handle) : h_(handle) {}
  /// OctoMap's copy constructor: the tree, the parameters, the bounding box and change detection
  /// (the copy makes its own threads).
  Map(const Map& other) : h_(cloneOf(other)) {}
  /// Takes `other`'s map; `other` is left without one.
  Map(Map&& other) = default;
  /// Replaces this map with a copy of `other`.
  Map& operator=(const Map& other) {
    if (this != &other) h_ = Handle<ob_map, ob_map_free>(cloneOf(other));
    return *this;
  }
  /// Replaces this map with `other`'s; `other` is left without one.
  Map& operator=(Map&& other) = default;
  /// OctoMap's operator==: the same resolution, node count and nodes (depth, key, log-odds);
  /// the parameters are not compared.
  bool operator==(const Map& other) const {
    bool equal = false;
    check(ob_map_equal(h(), other.h(), &equal));
    return equal;
  }
  /// The negation of operator==.
  bool operator!=(const Map& other) const { return !(*this == other); }

  /// A map read from a .ot file (AbstractOcTree::read), with OctoMap's default parameters.
  static Map read(const std::string& filename, const Options& options = Options()) {
    ob_map* m = nullptr;
    check(ob_map_read(filename.c_str(), &options.c(), &m));
    return Map(m);
  }
  /// A map read from the rest of a stream holding a .ot.
  static Map read(std::istream& s, const Options& options = Options()) {
    const std::string b = slurp(s);
    return readBuffer(b.data(), b.size(), options);
  }
  /// A map read from a .ot in memory.
  static Map readBuffer(const void* data, std::size_t n, const Options& options = Options()) {
    ob_map* m = nullptr;
    check(ob_map_read_buffer(static_cast<const std::uint8_t*>(data), n, &options.c(), &m));
    return Map(m);
  }
  /// A copy of an octomap::OcTree: nodes, parameters, bounding box (needs <octobatch/octomap.hpp>).
  static inline Map fromOcTree(const octomap::OcTree& tree, const Options& options = Options());
  /// A copy as an octomap::OcTree with the same nodes and parameters (needs <octobatch/octomap.hpp>).
  inline std::unique_ptr<octomap::OcTree> toOcTree() const;

  /// The map's tree type: OB_MAP_OCTREE, or OB_MAP_COLOR_OCTREE for a ColorMap,
  /// OB_MAP_OCTREE_STAMPED for a StampedMap.
  ob_map_kind getKind() const { return get<ob_map_kind>(ob_map_get_kind); }
  /// The cell size in metres.
  double getResolution() const { return get<double>(ob_map_resolution); }
  /// OctoMap's setResolution: the nodes stay at the new cell size (keys kept, coordinates
  /// scaled); throws for a resolution that is not finite and positive.
  void setResolution(double r) { check(ob_map_set_resolution(h(), r)); }
  /// OctoMap's swapContent: the maps swap their nodes; everything else stays with each.
  void swapContent(Map& other) { check(ob_map_swap_content(h(), other.h())); }
  /// Worker threads of batching and applying.
  std::size_t threads() const { return get<std::size_t>(ob_map_threads); }
  /// OctoMap's getTreeDepth (16).
  unsigned getTreeDepth() const { return OB_TREE_DEPTH; }
  /// OctoMap's getTreeType.
  std::string getTreeType() const { return "OcTree"; }

  // --- parameters --------------------------------------------------------------------------
  void setProbHit(double p) { check(ob_map_set_prob_hit(h(), p)); }                  ///< in [0.5, 1)
  void setProbMiss(double p) { check(ob_map_set_prob_miss(h(), p)); }                ///< in (0, 0.5]
  void setOccupancyThres(double p) { check(ob_map_set_occupancy_thres(h(), p)); }    ///< in (0, 1)
  void setClampingThresMin(double p) { check(ob_map_set_clamping_thres_min(h(), p)); }  ///< in (0, 1)
  void setClampingThresMax(double p) { check(ob_map_set_clamping_thres_max(h(), p)); }  ///< in (0, 1)
  double getProbHit() const { return prob(occupancy().prob_hit_log); }                 ///< as OctoMap
  double getProbMiss() const { return prob(occupancy().prob_miss_log); }               ///< as OctoMap
  double getOccupancyThres() const { return prob(occupancy().occupancy_thres_log); }   ///< as OctoMap
  double getClampingThresMin() const { return prob(occupancy().clamping_thres_min_log); }  ///< as OctoMap
  double getClampingThresMax() const { return prob(occupancy().clamping_thres_max_log); }  ///< as OctoMap
  float getProbHitLog() const { return occupancy().prob_hit_log; }                     ///< log-odds
  float getProbMissLog() const { return occupancy().prob_miss_log; }                   ///< log-odds
  float getOccupancyThresLog() const { return occupancy().occupancy_thres_log; }       ///< log-odds
  float getClampingThresMinLog() const { return occupancy().clamping_thres_min_log; }  ///< log-odds
  float getClampingThresMaxLog() const { return occupancy().clamping_thres_max_log; }  ///< log-odds
  /// All five log-odds parameters.
  ob_occupancy occupancy() const { return get<ob_occupancy>(ob_map_get_occupancy); }
  /// Sets the five log-odds parameters directly (as copied from an OcTree).
  void setOccupancy(const ob_occupancy& o) { check(ob_map_set_occupancy(h(), &o)); }
  /// The parameters as probabilities, as last set.
  ob_probabilities probabilities() const { return get<ob_probabilities>(ob_map_get_probabilities); }
  /// OctoMap's isNodeOccupied.
  bool isNodeOccupied(const Node& n) const { return isOccupied(n.getLogOdds()); }
  /// OctoMap's isNodeOccupied for a Leaf or TreeNode.
  template <class C>
  bool isNodeOccupied(const IteratedNode<C>& n) const {
    return isOccupied(n.log_odds);
  }
  /// OctoMap's isNodeAtThreshold.
  bool isNodeAtThreshold(const Node& n) const { return atThreshold(n.getLogOdds()); }
  /// OctoMap's isNodeAtThreshold for a Leaf or TreeNode.
  template <class C>
  bool isNodeAtThreshold(const IteratedNode<C>& n) const {
    return atThreshold(n.log_odds);
  }

  // --- updates -----------------------------------------------------------------------------
  /// OctoMap's updateNode(key, log_odds_update, lazy_eval): the cell's log-odds afterwards.
  float updateNode(const Key& key, float log_odds_update, bool lazy_eval = false) {
    float v = 0;
    check(ob_map_update_node(h(), key, log_odds_update, lazy_eval, &v));
    return v;
  }
  /// OctoMap's updateNode(key, occupied, lazy_eval): the cell's log-odds afterwards.
  float updateNode(const Key& key, bool occupied, bool lazy_eval = false) {
    float v = 0;
    check(ob_map_update_node_occupied(h(), key, occupied, lazy_eval, &v));
    return v;
  }
  /// OctoMap's updateNode(point, log_odds_update, lazy_eval): false (and no change) when the
  /// point is outside the key range.
  bool updateNode(const float* xyz, float log_odds_update, bool lazy_eval = false) {
    return inRange(ob_map_update_node_point(h(), xyz, log_odds_update, lazy_eval, nullptr));
  }
  /// OctoMap's updateNode(point, occupied, lazy_eval): false outside the key range.
  bool updateNode(const float* xyz, bool occupied, bool lazy_eval = false) {
    return inRange(ob_map_update_node_point_occupied(h(), xyz, occupied, lazy_eval, nullptr));
  }
  /// updateNode on a point3d (needs <octobatch/octomap.hpp>).
  inline bool updateNode(const octomap::point3d& p, float log_odds_update, bool lazy_eval = false);
  /// updateNode on a point3d (needs <octobatch/octomap.hpp>).
  inline bool updateNode(const octomap::point3d& p, bool occupied, bool lazy_eval = false);
  /// updateNode on an octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline float updateNode(const octomap::OcTreeKey& key, float log_odds_update, bool lazy_eval = false);
  /// updateNode on an octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline float updateNode(const octomap::OcTreeKey& key, bool occupied, bool lazy_eval = false);
  /// OctoMap's updateNode(x, y, z, log_odds_update, lazy_eval): false outside the key range.
  bool updateNode(double x, double y, double z, float log_odds_update, bool lazy_eval = false) {
    Key key;
    return coordToKeyChecked(x, y, z, key) && (updateNode(key, log_odds_update, lazy_eval), true);
  }
  /// OctoMap's updateNode(x, y, z, occupied, lazy_eval): false outside the key range.
  bool updateNode(double x, double y, double z, bool occupied, bool lazy_eval = false) {
    Key key;
    return coordToKeyChecked(x, y, z, key) && (updateNode(key, occupied, lazy_eval), true);
  }
  /// OctoMap's setNodeValue(key, log_odds_value, lazy_eval): the cell gets the value, clamped to
  /// the clamping bounds; returns its log-odds afterwards.
  float setNodeValue(const Key& key, float log_odds_value, bool lazy_eval = false) {
    float v = 0;
    check(ob_map_set_node_value(h(), key, log_odds_value, lazy_eval, &v));
    return v;
  }
  /// OctoMap's setNodeValue(point, log_odds_value, lazy_eval) on 3 floats: false (and no change)
  /// outside the key range.
  bool setNodeValue(const float* xyz, float log_odds_value, bool lazy_eval = false) {
    return inRange(ob_map_set_node_value_point(h(), xyz, log_odds_value, lazy_eval, nullptr));
  }
  /// OctoMap's setNodeValue(x, y, z, log_odds_value, lazy_eval): false outside the key range.
  bool setNodeValue(double x, double y, double z, float log_odds_value, bool lazy_eval = false) {
    Key key;
    return coordToKeyChecked(x, y, z, key) && (setNodeValue(key, log_odds_value, lazy_eval), true);
  }
  /// setNodeValue on a point3d (needs <octobatch/octomap.hpp>).
  inline bool setNodeValue(const octomap::point3d& p, float log_odds_value, bool lazy_eval = false);
  /// setNodeValue on an octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline float setNodeValue(const octomap::OcTreeKey& key, float log_odds_value, bool lazy_eval = false);

  /// OctoMap's insertPointCloud on `n` points at `xyz` seen from `origin` (3 floats); `frame`
  /// (may be nullptr) is the frame pose of points and origin.
  void insertPointCloud(const float* xyz, std::size_t n, const float* origin, const ob_pose* frame = nullptr,
                        double maxrange = -1.0, bool lazy_eval = false, bool discretize = false) {
    check(ob_map_insert_point_cloud(h(), xyz, n, origin, frame, maxrange, lazy_eval, discretize));
  }
  /// OctoMap's insertPointCloud(scan, sensor_origin, maxrange, lazy_eval, discretize).
  inline void insertPointCloud(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                               double maxrange = -1.0, bool lazy_eval = false, bool discretize = false);
  /// OctoMap's insertPointCloud(scan, sensor_origin, frame_origin, maxrange, lazy_eval, discretize).
  inline void insertPointCloud(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                               const octomap::pose6d& frame_origin, double maxrange = -1.0,
                               bool lazy_eval = false, bool discretize = false);
  /// OctoMap's insertPointCloud(const ScanNode&, maxrange, lazy_eval, discretize): the node's
  /// scan in the frame of its pose, seen from the pose's position.
  inline void insertPointCloud(const octomap::ScanNode& scan, double maxrange = -1.0, bool lazy_eval = false,
                               bool discretize = false);
  /// OctoMap's insertRay(origin, end, maxrange, lazy_eval) on 3 floats each: the ray's cells
  /// free, then end's cell occupied (a ray longer than maxrange > 0 is cut and has no end cell).
  /// False, and no change, when an end lies outside the key range.
  bool insertRay(const float* origin, const float* end, double maxrange = -1.0, bool lazy_eval = false) {
    bool inserted = false;
    check(ob_map_insert_ray(h(), origin, end, maxrange, lazy_eval, &inserted));
    return inserted;
  }
  /// OctoMap's insertRay on point3d (needs <octobatch/octomap.hpp>).
  inline bool insertRay(const octomap::point3d& origin, const octomap::point3d& end, double maxrange = -1.0,
                        bool lazy_eval = false);
  /// OctoMap 1.9's insertPointCloudRays on `n` points at `xyz` seen from `origin`: ray after ray,
  /// the free cells then the end cell, every point counted; `maxrange` is ignored, as there.
  void insertPointCloudRays(const float* xyz, std::size_t n, const float* origin, double maxrange = -1.0,
                            bool lazy_eval = false) {
    check(ob_map_insert_point_cloud_rays(h(), xyz, n, origin, maxrange, lazy_eval));
  }
  /// OctoMap 1.9's insertPointCloudRays(scan, sensor_origin, maxrange, lazy_eval).
  inline void insertPointCloudRays(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                                   double maxrange = -1.0, bool lazy_eval = false);
  /// Applies a batch of an Updater of the same resolution, as insertPointCloud does.
  void applyBatch(const Batch& batch, bool lazy_eval = false) {
    check(ob_map_apply_batch(h(), batch.handle(), lazy_eval));
  }
  /// OctoMap's loop over key lists: updateNode(key, false) for each free key in order, then
  /// updateNode(key, true) for each occupied key (applied as a batch when no key repeats).
  void updateKeys(const Key* free, std::size_t n_free, const Key* occupied, std::size_t n_occupied,
                  bool lazy_eval = false) {
    check(ob_map_update_keys(h(), free, n_free, occupied, n_occupied, lazy_eval));
  }
  /// updateKeys on two sets of octomap::OcTreeKey (e.g. OctoMap's KeySets from computeUpdate).
  template <class KeySet>
  void updateKeys(const KeySet& free_cells, const KeySet& occupied_cells, bool lazy_eval = false) {
    std::vector<Key> f, o;
    f.reserve(free_cells.size());
    o.reserve(occupied_cells.size());
    for (const auto& k : free_cells) f.push_back(Key{{k[0], k[1], k[2]}});
    for (const auto& k : occupied_cells) o.push_back(Key{{k[0], k[1], k[2]}});
    updateKeys(f.data(), f.size(), o.data(), o.size(), lazy_eval);
  }
  /// Statistics of the last insertPointCloud's batch.
  BatchStats lastBatchStats() const { return lastInsertStats().batch; }
  /// Seconds the last batch took to apply.
  double lastApplySeconds() const { return lastInsertStats().apply_seconds; }
  /// What the last insertPointCloud did: its batch's statistics, the apply's seconds and tasks.
  InsertStats lastInsertStats() const {
    InsertStats s;
    check(ob_map_last_insert_stats(h(), &s));
    return s;
  }

  void updateInnerOccupancy() { check(ob_map_update_inner_occupancy(h())); }  ///< OctoMap's
  void prune() { check(ob_map_prune(h())); }                                 ///< OctoMap's
  void expand() { check(ob_map_expand(h())); }                               ///< OctoMap's
  void toMaxLikelihood() { check(ob_map_to_max_likelihood(h())); }           ///< OctoMap's
  void clear() { check(ob_map_clear(h())); }                                 ///< OctoMap's

  // --- queries -----------------------------------------------------------------------------
  /// OctoMap's search(key, depth): the node, or a false Node in unknown space.
  Node search(const Key& key, unsigned depth = 0) const {
    bool found = false;
    ob_node n;
    check(ob_map_search(h(), key, depth, &found, &n));
    return found ? Node(n) : Node();
  }
  /// OctoMap's search(point, depth) on 3 floats.
  Node search(const float* xyz, unsigned depth = 0) const {
    bool found = false;
    ob_node n;
    check(ob_map_search_point(h(), xyz, depth, &found, &n));
    return found ? Node(n) : Node();
  }
  /// search on a point3d (needs <octobatch/octomap.hpp>).
  inline Node search(const octomap::point3d& p, unsigned depth = 0) const;
  /// search on an octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline Node search(const octomap::OcTreeKey& key, unsigned depth = 0) const;
  /// search on coordinates.
  Node search(double x, double y, double z, unsigned depth = 0) const {
    const float p[3] = {float(x), float(y), float(z)};
    return search(p, depth);
  }

  /// OctoMap's castRay on 3-float points: true on a hit; `end` (3 floats) is set where OctoMap
  /// sets it and left alone otherwise.
  bool castRay(const float* origin, const float* direction, float* end, bool ignoreUnknownCells = false,
               double maxRange = -1.0) const {
    ob_ray_hit r;
    check(ob_map_cast_ray(h(), origin, direction, ignoreUnknownCells, maxRange, &r));
    if (r.end_set) std::copy(r.end, r.end + 3, end);
    return r.hit;
  }
  /// OctoMap's castRay(origin, direction, end, ignoreUnknownCells, maxRange) (needs
  /// <octobatch/octomap.hpp>).
  inline bool castRay(const octomap::point3d& origin, const octomap::point3d& direction,
                      octomap::point3d& end, bool ignoreUnknownCells = false, double maxRange = -1.0) const;

  std::size_t size() const { return get<std::size_t>(ob_map_size); }                      ///< nodes
  std::size_t getNumLeafNodes() const { return get<std::size_t>(ob_map_num_leaf_nodes); }  ///< leaves
  /// OctoMap's calcNumNodes(): the nodes counted by walking the tree.
  std::size_t calcNumNodes() const { return get<std::size_t>(ob_map_calc_num_nodes); }
  /// OctoMap's memoryFullGrid(): bytes of a dense float grid over the metric size.
  unsigned long long memoryFullGrid() const { return get<std::uint64_t>(ob_map_memory_full_grid); }
  /// Bytes the map holds (node store and the map).
  std::size_t memoryUsage() const { return get<std::size_t>(ob_map_memory_usage); }
  double volume() const { return get<double>(ob_map_volume); }  ///< OctoMap's volume()
  /// OctoMap's getMetricMin.
  void getMetricMin(double& x, double& y, double& z) const { get3(ob_map_metric_min, x, y, z); }
  /// OctoMap's getMetricMax.
  void getMetricMax(double& x, double& y, double& z) const { get3(ob_map_metric_max, x, y, z); }
  /// OctoMap's getMetricSize.
  void getMetricSize(double& x, double& y, double& z) const { get3(ob_map_metric_size, x, y, z); }

  /// OctoMap's computeRayKeys at the map's resolution: false (and `ray` unchanged) when an end
  /// is outside the key range.
  bool computeRayKeys(const float* origin, const float* end, KeyRay& ray) const {
    return inRange(ob_map_compute_ray_keys(h(), origin, end, ray.handle()));
  }
  /// OctoMap's computeRayKeys on point3d (needs <octobatch/octomap.hpp>).
  inline bool computeRayKeys(const octomap::point3d& origin, const octomap::point3d& end, KeyRay& ray) const;
  /// OctoMap's computeRay: the centres of the ray's cells; false (and `ray` empty) when an end is
  /// outside the key range (needs <octobatch/octomap.hpp>).
  inline bool computeRay(const octomap::point3d& origin, const octomap::point3d& end,
                         std::vector<octomap::point3d>& ray) const;
  /// OctoMap's getRayIntersection: where the ray from `origin` along `direction` enters the cell
  /// centred at `center`, moved by `delta` along the ray (needs <octobatch/octomap.hpp>).
  inline bool getRayIntersection(const octomap::point3d& origin, const octomap::point3d& direction,
                                 const octomap::point3d& center, octomap::point3d& intersection,
                                 double delta = 0.0) const;
  /// OctoMap's getNormals: the surface normals at the cell of `point` from its neighbours'
  /// occupancy (marching cubes, `unknownStatus` for unknown cells); false outside the key range
  /// (needs <octobatch/octomap.hpp>).
  inline bool getNormals(const octomap::point3d& point, std::vector<octomap::point3d>& normals,
                         bool unknownStatus = true) const;
  /// OctoMap's getUnknownLeafCenters: the centres of the unknown cells at `depth` (0: 16) in the
  /// box pmin..pmax, appended to `node_centers` (needs <octobatch/octomap.hpp>).
  inline void getUnknownLeafCenters(std::list<octomap::point3d>& node_centers, octomap::point3d pmin,
                                    octomap::point3d pmax, unsigned depth = 0) const;
  /// OctoMap's coordToKeyChecked on 3 floats: false outside the key range.
  bool coordToKeyChecked(const float* xyz, Key& key) const { return inRange(ob_map_coord_to_key(h(), xyz, &key)); }
  /// OctoMap's coordToKeyChecked on a point3d (needs <octobatch/octomap.hpp>).
  inline bool coordToKeyChecked(const octomap::point3d& p, octomap::OcTreeKey& key) const;
  /// OctoMap's coordToKeyChecked(x, y, z, key), on doubles: false outside the key range.
  bool coordToKeyChecked(double x, double y, double z, Key& key) const {
    Key k;
    if (!coordToKeyChecked(x, k.k[0]) || !coordToKeyChecked(y, k.k[1]) || !coordToKeyChecked(z, k.k[2])) return false;
    key = k;
    return true;
  }
  /// OctoMap's coordToKeyChecked(x, y, z, depth, key): the key adjusted to `depth`.
  bool coordToKeyChecked(double x, double y, double z, unsigned depth, Key& key) const {
    if (!coordToKeyChecked(x, y, z, key)) return false;
    key = adjustKeyAtDepth(key, depth);
    return true;
  }
  /// OctoMap's coordToKeyChecked(coordinate, key) for one axis: false outside the key range.
  bool coordToKeyChecked(double coordinate, std::uint16_t& key) const {
    return inRange(ob_map_coord_to_key_axis(h(), coordinate, true, &key));
  }
  /// OctoMap's coordToKeyChecked(coordinate, depth, key) for one axis.
  bool coordToKeyChecked(double coordinate, unsigned depth, std::uint16_t& key) const {
    if (!coordToKeyChecked(coordinate, key)) return false;
    key = adjustKeyAtDepth(key, depth);
    return true;
  }
  /// OctoMap's coordToKey(coordinate) for one axis, unchecked: out-of-range values wrap as in
  /// OctoMap on x86-64.
  std::uint16_t coordToKey(double coordinate) const {
    std::uint16_t key = 0;
    check(ob_map_coord_to_key_axis(h(), coordinate, false, &key));
    return key;
  }
  /// OctoMap's coordToKey(coordinate, depth) for one axis, unchecked.
  std::uint16_t coordToKey(double coordinate, unsigned depth) const {
    return adjustKeyAtDepth(coordToKey(coordinate), depth);
  }
  /// OctoMap's coordToKey(x, y, z), unchecked.
  Key coordToKey(double x, double y, double z) const {
    Key k = {{coordToKey(x), coordToKey(y), coordToKey(z)}};
    return k;
  }
  /// OctoMap's coordToKey(x, y, z, depth), unchecked.
  Key coordToKey(double x, double y, double z, unsigned depth) const {
    return adjustKeyAtDepth(coordToKey(x, y, z), depth);
  }
  inline octomap::OcTreeKey coordToKey(const octomap::point3d& p) const;  ///< (needs <octobatch/octomap.hpp>)
  /// (needs <octobatch/octomap.hpp>)
  inline octomap::OcTreeKey coordToKey(const octomap::point3d& p, unsigned depth) const;
  /// (needs <octobatch/octomap.hpp>)
  inline bool coordToKeyChecked(const octomap::point3d& p, unsigned depth, octomap::OcTreeKey& key) const;
  /// (needs <octobatch/octomap.hpp>)
  inline bool coordToKeyChecked(double x, double y, double z, octomap::OcTreeKey& key) const;
  /// (needs <octobatch/octomap.hpp>)
  inline bool coordToKeyChecked(double x, double y, double z, unsigned depth, octomap::OcTreeKey& key) const;
  /// (needs <octobatch/octomap.hpp>)
  static inline octomap::OcTreeKey adjustKeyAtDepth(const octomap::OcTreeKey& key, unsigned depth);
  /// OctoMap's adjustKeyAtDepth(key, depth) for one axis: the key of the node's centre at
  /// `depth` (with OctoMap's unsigned arithmetic; depth 0 gives key 0).
  static std::uint16_t adjustKeyAtDepth(std::uint16_t key, unsigned depth) {
    if (depth > OB_TREE_DEPTH) throw Error(OB_INVALID_ARGUMENT, "depth above 16");
    const unsigned diff = OB_TREE_DEPTH - depth, max = OB_TREE_MAX_VAL;
    if (diff == 0) return key;
    return static_cast<std::uint16_t>((((key - max) >> diff) << diff) + (1u << (diff - 1)) + max);
  }
  /// OctoMap's adjustKeyAtDepth(key, depth).
  static Key adjustKeyAtDepth(const Key& key, unsigned depth) {
    Key k = {{adjustKeyAtDepth(key.k[0], depth), adjustKeyAtDepth(key.k[1], depth), adjustKeyAtDepth(key.k[2], depth)}};
    return k;
  }
  /// OctoMap's keyToCoord(key, depth) per axis, as doubles.
  void keyToCoord(const Key& key, unsigned depth, double* xyz) const { check(ob_map_key_to_coord(h(), key, depth, xyz)); }
  /// OctoMap's keyToCoord(key) for one axis: the cell's centre coordinate.
  double keyToCoord(std::uint16_t key) const { return keyToCoord(key, OB_TREE_DEPTH); }
  /// OctoMap's keyToCoord(key, depth) for one axis.
  double keyToCoord(std::uint16_t key, unsigned depth) const {
    const Key k = {{key, key, key}};
    double xyz[3];
    keyToCoord(k, depth, xyz);
    return xyz[0];
  }
  /// OctoMap's getNodeSize(depth): the edge length of a node at `depth` (0 to 16).
  double getNodeSize(unsigned depth) const {
    if (depth > OB_TREE_DEPTH) throw Error(OB_INVALID_ARGUMENT, "depth above 16");
    return getResolution() * double(1u << (OB_TREE_DEPTH - depth));
  }
  /// OctoMap's keyToCoord(key): the cell's centre as a point3d (needs <octobatch/octomap.hpp>).
  inline octomap::point3d keyToCoord(const octomap::OcTreeKey& key) const;
  /// OctoMap's keyToCoord(key, depth) as a point3d (depth 0: the root's centre, 0 0 0).
  inline octomap::point3d keyToCoord(const octomap::OcTreeKey& key, unsigned depth) const;

  // --- bounding box ------------------------------------------------------------------------
  void setBBXMin(const float* xyz) { check(ob_map_set_bbx_min(h(), xyz)); }  ///< OctoMap's setBBXMin
  void setBBXMax(const float* xyz) { check(ob_map_set_bbx_max(h(), xyz)); }  ///< OctoMap's setBBXMax
  inline void setBBXMin(const octomap::point3d& min);  ///< (needs <octobatch/octomap.hpp>)
  inline void setBBXMax(const octomap::point3d& max);  ///< (needs <octobatch/octomap.hpp>)
  void useBBXLimit(bool enable) { check(ob_map_use_bbx_limit(h(), enable)); }  ///< OctoMap's
  /// OctoMap's bbxSet.
  bool bbxSet() const { return getBBX().enabled; }
  /// The box's corners and whether the limit is on.
  ob_bbx getBBX() const {
    ob_bbx b;
    check(ob_map_get_bbx(h(), &b));
    return b;
  }
  /// The box's corners, 3 floats each.
  void getBBX(float* min, float* max) const {
    const ob_bbx b = getBBX();
    std::copy(b.min, b.min + 3, min);
    std::copy(b.max, b.max + 3, max);
  }
  inline octomap::point3d getBBXMin() const;  ///< (needs <octobatch/octomap.hpp>)
  inline octomap::point3d getBBXMax() const;  ///< (needs <octobatch/octomap.hpp>)
  /// OctoMap's inBBX(point).
  bool inBBX(const float* xyz) const {
    bool in = false;
    check(ob_map_in_bbx(h(), xyz, &in));
    return in;
  }
  /// OctoMap's inBBX(key): against the corners' keys.
  bool inBBX(const Key& key) const {
    bool in = false;
    check(ob_map_in_bbx_key(h(), key, &in));
    return in;
  }
  inline bool inBBX(const octomap::point3d& p) const;          ///< (needs <octobatch/octomap.hpp>)
  inline bool inBBX(const octomap::OcTreeKey& key) const;      ///< (needs <octobatch/octomap.hpp>)
  inline octomap::point3d getBBXBounds() const;                ///< OctoMap's: half the box's size
  inline octomap::point3d getBBXCenter() const;                ///< OctoMap's: the box's centre

  // --- change detection --------------------------------------------------------------------
  void enableChangeDetection(bool enable) { check(ob_map_enable_change_detection(h(), enable)); }  ///< OctoMap's
  bool isChangeDetectionEnabled() const { return get<bool>(ob_map_change_detection_enabled); }   ///< OctoMap's
  void resetChangeDetection() { check(ob_map_reset_change_detection(h())); }                     ///< OctoMap's
  std::size_t numChangesDetected() const { return get<std::size_t>(ob_map_num_changes_detected); }  ///< OctoMap's
  /// The changed keys, in Morton order (OctoMap's changedKeysBegin..End as a vector).
  std::vector<ChangedKey> changedKeys() const {
    ob_changed_keys* keys = nullptr;
    check(ob_map_changed_keys(h(), &keys));
    Handle<ob_changed_keys, ob_changed_keys_free> owner(keys);
    const ChangedKey* data = nullptr;
    std::size_t n = 0;
    check(ob_changed_keys_view(keys, &data, &n));
    return std::vector<ChangedKey>(data, data + n);
  }

  // --- nodes -------------------------------------------------------------------------------
  /// A snapshot of every node down to maxDepth (0: 16), inner ones included, in OctoMap's order
  /// (begin_tree(maxDepth)), for range-for.
  TreeNodes treeNodes(unsigned maxDepth = 0) const {
    ob_tree_nodes* n = nullptr;
    check(ob_map_tree_nodes(h(), maxDepth, &n));
    return TreeNodes(n);
  }
  /// OctoMap's deleteNode(key, depth) (depth 0: 16): the node and everything below it go, and
  /// a parent left without children too. OctoMap's return value: true when the map was empty
  /// or the root lost its last child. size() drops by one per deleted node, as in OctoMap.
  bool deleteNode(const Key& key, unsigned depth = 0) {
    bool r = false;
    check(ob_map_delete_node(h(), key, depth, &r));
    return r;
  }
  /// OctoMap's deleteNode(point, depth) on 3 floats: false outside the key range.
  bool deleteNode(const float* xyz, unsigned depth = 0) {
    bool r = false;
    check(ob_map_delete_node_point(h(), xyz, depth, &r));
    return r;
  }
  /// OctoMap's deleteNode(x, y, z, depth).
  bool deleteNode(double x, double y, double z, unsigned depth = 0) {
    const float p[3] = {float(x), float(y), float(z)};
    return deleteNode(p, depth);
  }
  /// deleteNode on a point3d (needs <octobatch/octomap.hpp>).
  inline bool deleteNode(const octomap::point3d& p, unsigned depth = 0);
  /// deleteNode on an octomap::OcTreeKey (needs <octobatch/octomap.hpp>).
  inline bool deleteNode(const octomap::OcTreeKey& key, unsigned depth = 0);

  // --- node handles (OctoMap's calls on NODE*) ---------------------------------------------
  /// OctoMap's getRoot(): the root's handle, empty (false) while the map is empty.
  NodeHandle getRoot() const {
    bool exists = false;
    ob_node_handle r;
    check(ob_map_root(h(), &exists, &r));
    return exists ? NodeHandle(r) : NodeHandle();
  }
  /// The node as treeNodes() shows it (key, depth, log-odds, size, centre; isLeaf() when it has
  /// no children).
  TreeNode node(const NodeHandle& n) const {
    TreeNode t;
    check(ob_map_node(h(), n.c(), &t));
    return t;
  }
  /// OctoMap's nodeHasChildren(node).
  bool nodeHasChildren(const NodeHandle& n) const { return ask(ob_map_node_has_children, n); }
  /// OctoMap's nodeChildExists(node, i); throws for i > 7.
  bool nodeChildExists(const NodeHandle& n, unsigned i) const {
    bool b = false;
    check(ob_map_node_child_exists(h(), n.c(), i, &b));
    return b;
  }
  /// OctoMap's getNodeChild(node, i); throws where the child does not exist (OctoMap asserts).
  NodeHandle getNodeChild(const NodeHandle& n, unsigned i) const {
    ob_node_handle c;
    check(ob_map_node_child(h(), n.c(), i, &c));
    return NodeHandle(c);
  }
  /// OctoMap's isNodeCollapsible(node).
  bool isNodeCollapsible(const NodeHandle& n) const { return ask(ob_map_is_node_collapsible, n); }
  /// OctoMap's isNodeOccupied(node).
  bool isNodeOccupied(const NodeHandle& n) const { return isOccupied(node(n).log_odds); }
  /// OctoMap's isNodeAtThreshold(node).
  bool isNodeAtThreshold(const NodeHandle& n) const { return atThreshold(node(n).log_odds); }
  /// OctoMap's createNodeChild(node, i): a new child of log-odds 0, its handle returned; `n` is
  /// refreshed. Throws where the child exists (OctoMap asserts) or `n` is at depth 16.
  NodeHandle createNodeChild(NodeHandle& n, unsigned i) {
    ob_node_handle c;
    check(ob_map_create_node_child(h(), n.c_mut(), i, &c));
    return NodeHandle(c);
  }
  /// OctoMap's deleteNodeChild(node, i): the child goes with everything below it (size() drops
  /// by one, as in OctoMap); `n` is refreshed. Throws where the child does not exist.
  void deleteNodeChild(NodeHandle& n, unsigned i) { check(ob_map_delete_node_child(h(), n.c_mut(), i)); }
  /// OctoMap's expandNode(node): eight children of the node's log-odds; `n` is refreshed.
  /// Throws where the node has children (OctoMap asserts) or is at depth 16.
  void expandNode(NodeHandle& n) { check(ob_map_expand_node(h(), n.c_mut())); }
  /// OctoMap's pruneNode(node): whether the collapsible node was pruned; `n` is refreshed.
  bool pruneNode(NodeHandle& n) {
    bool b = false;
    check(ob_map_prune_node(h(), n.c_mut(), &b));
    return b;
  }
  /// OcTreeNode's setLogOdds(value), unclamped, the nodes above unchanged; `n` is refreshed.
  void setNodeLogOdds(NodeHandle& n, float value) { check(ob_map_set_node_log_odds(h(), n.c_mut(), value)); }
  /// OctoMap's updateNodeLogOdds(node, update): added and clamped; `n` is refreshed.
  void updateNodeLogOdds(NodeHandle& n, float update) {
    check(ob_map_update_node_log_odds(h(), n.c_mut(), update));
  }
  /// OctoMap's integrateHit(node); `n` is refreshed.
  void integrateHit(NodeHandle& n) { check(ob_map_integrate_node(h(), n.c_mut(), true)); }
  /// OctoMap's integrateMiss(node); `n` is refreshed.
  void integrateMiss(NodeHandle& n) { check(ob_map_integrate_node(h(), n.c_mut(), false)); }
  /// OctoMap's nodeToMaxLikelihood(node); `n` is refreshed.
  void nodeToMaxLikelihood(NodeHandle& n) { check(ob_map_node_to_max_likelihood(h(), n.c_mut())); }
  /// OcTreeNode's updateOccupancyChildren(): the children's largest log-odds (-FLT_MAX without
  /// children); `n` is refreshed.
  void updateOccupancyChildren(NodeHandle& n) { check(ob_map_update_occupancy_children(h(), n.c_mut())); }


  // --- leaves ------------------------------------------------------------------------------
  /// A snapshot of the leaves (begin_leafs(maxDepth)), for range-for.
  Leaves leaves(unsigned maxDepth = 0) const { return snapshot(maxDepth, nullptr, nullptr); }
  /// A snapshot of the leaves in the key box (begin_leafs_bbx(min, max, maxDepth)).
  Leaves leavesBBX(const Key& min, const Key& max, unsigned maxDepth = 0) const {
    return snapshot(maxDepth, &min, &max);
  }
  /// A snapshot of the leaves in the box between two points (begin_leafs_bbx(min, max,
  /// maxDepth)): none when a corner is outside the key range (needs <octobatch/octomap.hpp>).
  inline Leaves leavesBBX(const octomap::point3d& min, const octomap::point3d& max, unsigned maxDepth = 0) const;
  /// Calls f(const Leaf&) for every leaf (of a snapshot); f may return bool (false stops) or
  /// nothing.
  template <class F>
  void forEachLeaf(F&& f, unsigned maxDepth = 0) const {
    visit(leaves(maxDepth), f);
  }
  /// Calls f(const Leaf&) for every leaf in the key box.
  template <class F>
  void forEachLeafBBX(const Key& min, const Key& max, F&& f, unsigned maxDepth = 0) const {
    visit(leavesBBX(min, max, maxDepth), f);
  }

  // --- files -------------------------------------------------------------------------------
  /// OctoMap's writeBinary(filename): converts to maximum likelihood and prunes (changing the
  /// map, as OctoMap does), then writes the .bt. True, or throws.
  bool writeBinary(const std::string& filename) {
    check(ob_map_write_binary(h(), filename.c_str()));
    return true;
  }
  /// OctoMap's writeBinary(ostream).
  bool writeBinary(std::ostream& s) { return put(s, writeBinaryToBuffer()); }
  /// OctoMap's writeBinaryConst(filename).
  bool writeBinaryConst(const std::string& filename) const {
    check(ob_map_write_binary_const(h(), filename.c_str()));
    return true;
  }
  /// OctoMap's writeBinaryConst(ostream).
  bool writeBinaryConst(std::ostream& s) const { return put(s, writeBinaryConstToBuffer()); }
  /// OctoMap's readBinary(filename): replaces nodes and resolution; throws (map unchanged) on
  /// a missing or invalid file.
  bool readBinary(const std::string& filename) {
    check(ob_map_read_binary(h(), filename.c_str()));
    return true;
  }
  /// OctoMap's readBinary(istream), reading the rest of the stream.
  bool readBinary(std::istream& s) {
    const std::string b = slurp(s);
    readBinaryBuffer(b.data(), b.size());
    return true;
  }
  /// OctoMap's write(filename): the .ot.
  bool write(const std::string& filename) const {
    check(ob_map_write(h(), filename.c_str()));
    return true;
  }
  /// OctoMap's write(ostream).
  bool write(std::ostream& s) const { return put(s, writeToBuffer()); }
  /// writeBinary into memory (changes the map as writeBinary).
  Bytes writeBinaryToBuffer() { return bytes(ob_map_write_binary_buffer, h()); }
  /// writeBinaryConst into memory.
  Bytes writeBinaryConstToBuffer() const { return bytes(ob_map_write_binary_const_buffer, h()); }
  /// write (.ot) into memory.
  Bytes writeToBuffer() const { return bytes(ob_map_write_buffer, h()); }
  /// readBinary from memory.
  void readBinaryBuffer(const void* data, std::size_t n) {
    check(ob_map_read_binary_buffer(h(), static_cast<const std::uint8_t*>(data), n));
  }

  /// The C handle.
  ob_map* handle() const { return h_.get(); }

 private:
  ob_map* h() const { return h_.get(); }
  static double prob(float l) { return 1. - (1. / (1. + std::exp(double(l)))); }
  bool isOccupied(float l) const {
    bool b = false;
    check(ob_map_is_node_occupied(h(), l, &b));
    return b;
  }
  bool atThreshold(float l) const {
    bool b = false;
    check(ob_map_is_node_at_threshold(h(), l, &b));
    return b;
  }
  bool ask(ob_status (*f)(const ob_map*, ob_node_handle, bool*), const NodeHandle& n) const {
    bool b = false;
    check(f(h(), n.c(), &b));
    return b;
  }
  static bool inRange(ob_status s) {
    if (s == OB_OUT_OF_RANGE) return false;
    check(s);
    return true;
  }
  template <class T>
  T get(ob_status (*f)(const ob_map*, T*)) const {
    T v;
    check(f(h(), &v));
    return v;
  }
  void get3(ob_status (*f)(const ob_map*, double*), double& x, double& y, double& z) const {
    double v[3];
    check(f(h(), v));
    x = v[0], y = v[1], z = v[2];
  }
  template <class M>
  static Bytes bytes(ob_status (*f)(M*, ob_bytes**), ob_map* m) {
    ob_bytes* b = nullptr;
    check(f(m, &b));
    return Bytes(b);
  }
  static bool put(std::ostream& s, const Bytes& b) {
    s.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
    if (!s.good()) throw Error(OB_IO, "writing to the output stream failed");
    return true;
  }
  static std::string slurp(std::istream& s) {
    return std::string(std::istreambuf_iterator<char>(s), std::istreambuf_iterator<char>());
  }
  Leaves snapshot(unsigned maxDepth, const Key* min, const Key* max) const {
    ob_leaves* l = nullptr;
    check(ob_map_leaves(h(), maxDepth, min, max, &l));
    return Leaves(l);
  }
  template <class F>
  static bool call(F& f, const Leaf& l, std::true_type) { return f(l); }
  template <class F>
  static bool call(F& f, const Leaf& l, std::false_type) { return f(l), true; }
  template <class F>
  static void visit(const Leaves& leaves, F& f) {
    typedef decltype(f(std::declval<const Leaf&>())) R;
    for (const Leaf& l : leaves)
      if (!call(f, l, std::is_same<R, bool>())) return;
  }

  static ob_map* cloneOf(const Map& other) {
    ob_map* m = nullptr;
    check(ob_map_clone(other.h(), &m));
    return m;
  }

  Handle<ob_map, ob_map_free> h_;
};

// ============================================================================================
// end of octobatch::Map
// ============================================================================================

}  // namespace octobatch

#endif  // C++11

#endif  // OCTOBATCH_HPP

/// @file
/// octobatch interop with Debian's OctoMap (liboctomap 1.9): Pointcloud, point3d, pose6d,
/// OcTreeKey, KeySet, and OctoMap's occupancy trees of every type (OcTree, ColorOcTree,
/// OcTreeStamped, a class derived from them), into which applyBatch and the Updater's drop-ins
/// write. Include this instead of <octobatch/octobatch.hpp> when the application uses OctoMap; it
/// defines the members that take OctoMap types.
#ifndef OCTOBATCH_OCTOMAP_HPP
#define OCTOBATCH_OCTOMAP_HPP

// C++11 or later, as OctoMap 1.9 itself: one clear message instead of a page of errors.
#if __cplusplus < 201103L
#error "octobatch's C++ headers need C++11 or later (-std=c++11), as OctoMap 1.9 does"
#else

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/OcTreeKey.h>
#include <octomap/OcTreeStamped.h>
#include <octomap/OccupancyOcTreeBase.h>
#include <octomap/Pointcloud.h>
#include <octomap/ScanGraph.h>
#include <octomap/math/Pose6D.h>

#include <octobatch/octobatch.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <list>
#include <memory>
#include <sstream>
#include <streambuf>
#include <string>
#include <typeinfo>
#include <vector>

namespace octobatch {

static_assert(sizeof(octomap::OcTreeKey) == sizeof(ob_key), "OcTreeKey must be uint16_t[3]");
static_assert(sizeof(octomap::point3d) == 3 * sizeof(float), "point3d must be float[3]");

namespace detail {
/// The three floats of a point3d.
struct Xyz {
  float v[3];
  explicit Xyz(const octomap::point3d& p) : v{p.x(), p.y(), p.z()} {}
};
/// The memory of a Pointcloud as interleaved floats (nullptr when empty).
inline const float* cloudData(const octomap::Pointcloud& scan) {
  return scan.size() == 0 ? nullptr : reinterpret_cast<const float*>(&scan[0]);
}

/// A stream buffer that reads bytes in place (no copy); they must outlive it.
class ReadBuffer : public std::streambuf {
 public:
  ReadBuffer(const char* begin, const char* end) {
    char* b = const_cast<char*>(begin);  // read only: the get area is never written
    setg(b, b, b + (end - begin));
  }
  /// The bytes read so far.
  std::size_t position() const { return static_cast<std::size_t>(gptr() - eback()); }
};
}  // namespace detail

/// OcTreeKey from an octobatch Key.
inline octomap::OcTreeKey toOcTreeKey(const Key& k) { return octomap::OcTreeKey(k.k[0], k.k[1], k.k[2]); }
/// octobatch Key from an OcTreeKey.
inline Key fromOcTreeKey(const octomap::OcTreeKey& k) { return Key{{k[0], k[1], k[2]}}; }

inline Span<octomap::OcTreeKey> Batch::free() const {
  Span<Key> k = freeKeys();
  return Span<octomap::OcTreeKey>(reinterpret_cast<const octomap::OcTreeKey*>(k.data()), k.size());
}

inline Span<octomap::OcTreeKey> Batch::occupied() const {
  Span<Key> k = occupiedKeys();
  return Span<octomap::OcTreeKey>(reinterpret_cast<const octomap::OcTreeKey*>(k.data()), k.size());
}

inline void Updater::setBBXMin(const octomap::point3d& min) { setBBXMin(detail::Xyz(min).v); }
inline void Updater::setBBXMax(const octomap::point3d& max) { setBBXMax(detail::Xyz(max).v); }

inline void Updater::compute(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                             const octomap::pose6d* frame, const ob_update_params& p, Batch& out) {
  ob_pose pose;
  if (frame) {
    const octomap::point3d& t = frame->trans();
    const octomath::Quaternion& q = frame->rot();
    pose = ob_pose{{t.x(), t.y(), t.z()}, {q.u(), q.x(), q.y(), q.z()}};
  }
  compute(detail::cloudData(scan), scan.size(), detail::Xyz(sensor_origin).v,
          frame ? &pose : nullptr, p, out);
}

inline void Updater::computeUpdate(const octomap::Pointcloud& scan,
                                   const octomap::point3d& sensor_origin,
                                   const octomap::pose6d* frame, Batch& out, double maxrange,
                                   bool discretize) {
  compute(scan, sensor_origin, frame, params(maxrange, discretize), out);
}

inline Batch Updater::computeUpdate(const octomap::Pointcloud& scan, const octomap::point3d& origin,
                                    double maxrange) {
  Batch b;
  computeUpdate(scan, origin, nullptr, b, maxrange, false);
  return b;
}

inline Batch Updater::computeDiscreteUpdate(const octomap::Pointcloud& scan,
                                            const octomap::point3d& origin, double maxrange) {
  Batch b;
  computeUpdate(scan, origin, nullptr, b, maxrange, true);
  return b;
}

namespace detail {

/// The Morton code of a key: bit i of k[0], k[1], k[2] at bits 3i, 3i+1, 3i+2, so that the code's
/// three bits of each level are OctoMap's child index there. A Batch's keys ascend in this order.
inline std::uint64_t morton(const octomap::OcTreeKey& k) {
  auto spread = [](std::uint64_t x) {
    x = (x | (x << 16)) & 0x0000ff0000ffULL;
    x = (x | (x << 8)) & 0x00f00f00f00fULL;
    x = (x | (x << 4)) & 0x0c30c30c30c3ULL;
    x = (x | (x << 2)) & 0x249249249249ULL;
    return x;
  };
  return spread(k[0]) | (spread(k[1]) << 1) | (spread(k[2]) << 2);
}

/// Applies a sequence of single-cell updates to an OctoMap tree, each exactly as
/// `tree.updateNode(key, log_odds_update, lazy_eval)` would, in one walk instead of one descent
/// from the root per key.
///
/// It keeps the path of the last key (`path_[0]` the root, `path_[16]` the leaf) and descends
/// only below the depth that the next key shares with it. OctoMap's `updateNode` re-evaluates
/// every ancestor of the key after the update (`pruneNode`, else `updateOccupancyChildren`);
/// the walk does so once, when it leaves a node for the last key below it, which gives the same
/// values, because an inner node's value is read by nothing below it. What `updateNode` does that
/// later keys can see, the walk does per key as `updateNode` does: the early return at the
/// clamping bounds, expansion of a pruned node versus creation of a child, and the pruning that
/// the update makes possible at once (`pruneNode` on the leaf's parent and, while that succeeds,
/// up the path), which matters where pruning is not undone exactly by a later expansion (a
/// ColorOcTree's leaf colours). Every change goes through the tree's own members (`expandNode`,
/// `createNodeChild`, `pruneNode`, `updateNodeLogOdds`, `updateNode`), which keep its size and
/// change flags right and dispatch to a derived class's overrides.
///
/// With change detection on, the keys that record a change (a new leaf, an occupancy flip) are
/// updated through `tree.updateNode(key, update, true)`, so that the tree records them itself; a
/// flip is found by updating the leaf, then restoring it (`copyData`) and updating it again
/// through `updateNode`. Any order of keys gives OctoMap's result; Morton order makes it fast.
///
/// For OctoMap's own tree types (exactly OcTree, ColorOcTree, OcTreeStamped), whose pruneNode
/// collapses only children of equal log-odds, two calls that cannot succeed are left out: the
/// prune of the leaf's parent when its first or last child is missing or of other log-odds than
/// the leaf, and the prune before an inner node's re-evaluation (it prunes only if the prune
/// after its last key did). Other types, whose overrides may prune otherwise, get both calls.
template <class NODE>
class TreeWalk {
 public:
  /// A walk over `tree`; `lazy_eval` as in OctoMap's updateNode.
  TreeWalk(octomap::OccupancyOcTreeBase<NODE>& tree, bool lazy_eval)
      : tree_(tree),
        lazy_(lazy_eval),
        changes_(tree.isChangeDetectionEnabled()),
        min_(tree.getClampingThresMinLog()),
        max_(tree.getClampingThresMaxLog()),
        octomaps_own_(typeid(tree) == typeid(octomap::OcTree) || typeid(tree) == typeid(octomap::ColorOcTree) ||
                      typeid(tree) == typeid(octomap::OcTreeStamped)) {}

  TreeWalk(const TreeWalk&) = delete;
  TreeWalk& operator=(const TreeWalk&) = delete;

  /// As tree.updateNode(key, log_odds_update, lazy_eval), but for the re-evaluation of the
  /// ancestors, which waits until the walk leaves them (or finish()).
  void update(const octomap::OcTreeKey& key, float log_odds_update) {
    leave(key);
    key_ = key;
    if (depth_ < 0) {
      NODE* root = tree_.getRoot();
      if (root == nullptr) {
        // OctoMap's updateNode creates the root; the rest of the key's path comes with it.
        tree_.updateNode(key, log_odds_update, true);
        path_[0] = tree_.getRoot();
        depth_ = 0;
        descend(key);
        settled();
        return;
      }
      path_[0] = root;
      depth_ = 0;
    }
    descend(key);
    NODE* node = path_[depth_];
    if (depth_ == kDepth || !tree_.nodeHasChildren(node)) {
      // A leaf holds the key (a pruned one above the last level): OctoMap's search finds it.
      const float v = node->getLogOdds();
      if ((log_odds_update >= 0 && v >= max_) || (log_odds_update <= 0 && v <= min_)) return;
      for (; depth_ < kDepth; ++depth_) {
        tree_.expandNode(path_[depth_]);
        path_[depth_ + 1] = tree_.getNodeChild(path_[depth_], childIndex(key, depth_));
      }
      NODE* leaf = path_[kDepth];
      if (changes_) {
        const bool occupied = tree_.isNodeOccupied(leaf);
        const NODE before(*leaf);
        tree_.updateNodeLogOdds(leaf, log_odds_update);
        if (tree_.isNodeOccupied(leaf) != occupied) {
          leaf->copyData(before);
          tree_.updateNode(key, log_odds_update, true);
        }
      } else {
        tree_.updateNodeLogOdds(leaf, log_odds_update);
      }
    } else if (changes_) {
      // A new leaf: OctoMap records it as a change.
      tree_.updateNode(key, log_odds_update, true);
      descend(key);
    } else {
      for (; depth_ < kDepth; ++depth_)
        path_[depth_ + 1] = tree_.createNodeChild(path_[depth_], childIndex(key, depth_));
      tree_.updateNodeLogOdds(path_[kDepth], log_odds_update);
    }
    settled();
  }

  /// Re-evaluates the nodes still waiting (as the last updateNode calls would have); the walk
  /// then starts again from the root.
  void finish() {
    for (int d = std::min(depth_, dirty_ - 1); d >= 0; --d) settle(path_[d]);
    depth_ = -1;
    dirty_ = 0;
  }

 private:
  static constexpr int kDepth = 16;

  /// OctoMap's computeChildIdx for the child of the node at `depth` on the way to `key`.
  static unsigned childIndex(const octomap::OcTreeKey& key, int depth) {
    const int level = kDepth - 1 - depth;
    return ((key[0] >> level) & 1u) | (((key[1] >> level) & 1u) << 1) | (((key[2] >> level) & 1u) << 2);
  }

  /// Follows existing children from path_[depth_] towards `key`.
  void descend(const octomap::OcTreeKey& key) {
    while (depth_ < kDepth) {
      const unsigned pos = childIndex(key, depth_);
      if (!tree_.nodeChildExists(path_[depth_], pos)) return;
      path_[depth_ + 1] = tree_.getNodeChild(path_[depth_], pos);
      ++depth_;
    }
  }

  /// Leaves the nodes that `key` does not share with the last key, re-evaluating those waiting.
  void leave(const octomap::OcTreeKey& key) {
    if (depth_ < 0) return;
    const unsigned diff = unsigned(key[0] ^ key_[0]) | unsigned(key[1] ^ key_[1]) | unsigned(key[2] ^ key_[2]);
    // The depth of the deepest node on both paths.
    int shared = kDepth;
    if (diff != 0) {
      int top = 0;
      while ((diff >> (top + 1)) != 0) ++top;
      shared = kDepth - 1 - top;
    }
    for (int d = std::min(depth_, dirty_ - 1); d > shared; --d) settle(path_[d]);
    depth_ = std::min(depth_, shared);
    dirty_ = std::min(dirty_, shared + 1);
  }

  /// After a leaf update: OctoMap's pruning up the path while it succeeds; every inner node above
  /// then waits for its re-evaluation.
  void settled() {
    if (lazy_) return;
    if (!octomaps_own_ || mayCollapse(path_[kDepth - 1], path_[kDepth]->getValue()))
      for (int d = kDepth - 1; d >= 0 && tree_.pruneNode(path_[d]); --d) depth_ = d;
    dirty_ = depth_;
  }

  /// False where OctoMap's own pruneNode cannot collapse `parent` of a leaf of log-odds `value`:
  /// its first or last child is missing or of other log-odds (in Morton order, the last child
  /// is the last to come).
  bool mayCollapse(const NODE* parent, float value) const {
    for (unsigned i : {0u, 7u})
      if (!tree_.nodeChildExists(parent, i) || tree_.getNodeChild(parent, i)->getValue() != value) return false;
    return true;
  }

  /// OctoMap's re-evaluation of an inner node after an update below it.
  void settle(NODE* node) {
    if (octomaps_own_ || !tree_.pruneNode(node)) node->updateOccupancyChildren();
  }

  octomap::OccupancyOcTreeBase<NODE>& tree_;
  const bool lazy_;
  const bool changes_;
  const float min_, max_;
  /// Whether the tree is exactly one of OctoMap's own types (see the class comment).
  const bool octomaps_own_;
  NODE* path_[kDepth + 1] = {};
  /// The depth of path_'s last valid node (-1: none).
  int depth_ = -1;
  /// path_[0 .. dirty_) are inner nodes waiting for their re-evaluation.
  int dirty_ = 0;
  octomap::OcTreeKey key_;
};

/// Throws Error (OB_INVALID_ARGUMENT) unless a batch's keys are cells of the tree's resolution.
inline void checkBatchResolution(const Batch& batch, double tree_resolution) {
  const double r = batch.getResolution();
  if (r != 0 && r != tree_resolution)
    throw Error(OB_INVALID_ARGUMENT, "the batch's resolution differs from the tree's");
}

}  // namespace detail

/// Applies a batch to an OctoMap occupancy tree of any type (OcTree, ColorOcTree, OcTreeStamped,
/// a class derived from them): the tree of `updateNode(key, false, lazy_eval)` for every free
/// key, then `updateNode(key, true, lazy_eval)` for every occupied key, bit for bit (nodes,
/// log-odds, size, the file bytes; a ColorOcTree's colours, an OcTreeStamped's time stamps, and
/// with change detection on, the changed keys), in one walk down the tree in Morton order, each
/// inner node re-evaluated once after its last key instead of once per key below it.
///
/// Keys outside the tree's bounding box are applied as updateNode applies them (it does not
/// check the box; the Updater's drop-ins honour the box while batching). Throws Error
/// (OB_INVALID_ARGUMENT), the tree untouched, when the batch was made at another resolution. An
/// exception thrown by the tree's updateNodeLogOdds propagates and leaves a valid tree (sizes
/// right), as a lazy_eval update would leave it.
template <class NODE>
void applyBatch(octomap::OccupancyOcTreeBase<NODE>& tree, const Batch& batch, bool lazy_eval = false) {
  detail::checkBatchResolution(batch, tree.getResolution());
  const Span<octomap::OcTreeKey> free = batch.free(), occupied = batch.occupied();
  const float miss = tree.getProbMissLog(), hit = tree.getProbHitLog();
  detail::TreeWalk<NODE> walk(tree, lazy_eval);
  // The two lists are disjoint and each in Morton order: merged, they are the walk's order.
  const std::uint64_t none = ~std::uint64_t(0);
  std::size_t i = 0, j = 0;
  std::uint64_t f = free.size() ? detail::morton(free[0]) : none;
  std::uint64_t o = occupied.size() ? detail::morton(occupied[0]) : none;
  while (i < free.size() || j < occupied.size()) {
    if (f <= o && i < free.size()) {
      walk.update(free[i], miss);
      f = ++i < free.size() ? detail::morton(free[i]) : none;
    } else {
      walk.update(occupied[j], hit);
      o = ++j < occupied.size() ? detail::morton(occupied[j]) : none;
    }
  }
  walk.finish();
}

template <class NODE>
inline void Updater::insert(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                            const octomap::point3d& sensor_origin, const octomap::pose6d* frame,
                            double maxrange, bool lazy_eval, bool discretize) {
  checkResolution(tree.getResolution());
  ob_update_params p = params(maxrange, discretize);
  p.use_bbx_limit = tree.bbxSet();
  if (tree.bbxSet()) {
    const detail::Xyz min(tree.getBBXMin()), max(tree.getBBXMax());
    std::copy(min.v, min.v + 3, p.bbx_min);
    std::copy(max.v, max.v + 3, p.bbx_max);
  }
  compute(scan, sensor_origin, frame, p, batch_);
  applyBatch(tree, batch_, lazy_eval);
}

template <class NODE>
inline void Updater::insertPointCloud(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                                      const octomap::point3d& sensor_origin, double maxrange,
                                      bool lazy_eval, bool discretize) {
  insert(tree, scan, sensor_origin, nullptr, maxrange, lazy_eval, discretize);
}

template <class NODE>
inline void Updater::insertPointCloud(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::Pointcloud& scan,
                                      const octomap::point3d& sensor_origin,
                                      const octomap::pose6d& frame_origin, double maxrange,
                                      bool lazy_eval, bool discretize) {
  insert(tree, scan, sensor_origin, &frame_origin, maxrange, lazy_eval, discretize);
}

template <class NODE>
inline void Updater::insertPointCloudRays(octomap::OccupancyOcTreeBase<NODE>& tree,
                                          const octomap::Pointcloud& scan,
                                          const octomap::point3d& sensor_origin, double /* maxrange */,
                                          bool lazy_eval) {
  checkResolution(tree.getResolution());
  const float miss = tree.getProbMissLog(), hit = tree.getProbHitLog();
  detail::TreeWalk<NODE> walk(tree, lazy_eval);
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const octomap::point3d& p = scan[i];
    if (!computeRayKeys(sensor_origin, p, ray_)) continue;
    for (const Key& k : ray_) walk.update(toOcTreeKey(k), miss);
    octomap::OcTreeKey end;
    if (tree.coordToKeyChecked(p, end)) walk.update(end, hit);
  }
  walk.finish();
}

template <class NODE>
inline bool Updater::insertRay(octomap::OccupancyOcTreeBase<NODE>& tree, const octomap::point3d& origin,
                               const octomap::point3d& end, double maxrange, bool lazy_eval) {
  checkResolution(tree.getResolution());
  // OctoMap's own vector arithmetic cuts the ray, so the cut end is OctoMap's to the bit.
  const bool cut = maxrange > 0 && (end - origin).norm() > maxrange;
  const octomap::point3d last = cut ? origin + (end - origin).normalized() * float(maxrange) : end;
  if (!computeRayKeys(origin, last, ray_)) return false;
  const float miss = tree.getProbMissLog(), hit = tree.getProbHitLog();
  detail::TreeWalk<NODE> walk(tree, lazy_eval);
  for (const Key& k : ray_) walk.update(toOcTreeKey(k), miss);
  octomap::OcTreeKey key;
  if (!cut && tree.coordToKeyChecked(end, key)) walk.update(key, hit);
  walk.finish();
  return true;
}

inline bool Updater::computeRayKeys(const octomap::point3d& origin, const octomap::point3d& end,
                                    KeyRay& ray) const {
  return computeRayKeys(detail::Xyz(origin).v, detail::Xyz(end).v, ray);
}


// ============================================================================================
// octobatch::Map with OctoMap types: points, keys, clouds, and OcTree conversions.
// (This section is maintained with src/map and src/ffi/map.rs.)
// ============================================================================================

template <class C>
inline octomap::point3d IteratedNode<C>::getCoordinate() const {
  return octomap::point3d(float(this->center[0]), float(this->center[1]), float(this->center[2]));
}

inline bool Map::updateNode(const octomap::point3d& p, float log_odds_update, bool lazy_eval) {
  return updateNode(detail::Xyz(p).v, log_odds_update, lazy_eval);
}

inline bool Map::updateNode(const octomap::point3d& p, bool occupied, bool lazy_eval) {
  return updateNode(detail::Xyz(p).v, occupied, lazy_eval);
}

inline float Map::updateNode(const octomap::OcTreeKey& key, float log_odds_update, bool lazy_eval) {
  return updateNode(fromOcTreeKey(key), log_odds_update, lazy_eval);
}

inline float Map::updateNode(const octomap::OcTreeKey& key, bool occupied, bool lazy_eval) {
  return updateNode(fromOcTreeKey(key), occupied, lazy_eval);
}

inline bool Map::insertRay(const octomap::point3d& origin, const octomap::point3d& end, double maxrange,
                           bool lazy_eval) {
  return insertRay(detail::Xyz(origin).v, detail::Xyz(end).v, maxrange, lazy_eval);
}

inline void Map::insertPointCloudRays(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                                      double maxrange, bool lazy_eval) {
  insertPointCloudRays(detail::cloudData(scan), scan.size(), detail::Xyz(sensor_origin).v, maxrange, lazy_eval);
}

inline void Map::insertPointCloud(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                                  double maxrange, bool lazy_eval, bool discretize) {
  insertPointCloud(detail::cloudData(scan), scan.size(), detail::Xyz(sensor_origin).v, nullptr, maxrange,
                   lazy_eval, discretize);
}

inline void Map::insertPointCloud(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                                  const octomap::pose6d& frame_origin, double maxrange, bool lazy_eval,
                                  bool discretize) {
  const octomap::point3d& t = frame_origin.trans();
  const octomath::Quaternion& q = frame_origin.rot();
  const ob_pose pose{{t.x(), t.y(), t.z()}, {q.u(), q.x(), q.y(), q.z()}};
  insertPointCloud(detail::cloudData(scan), scan.size(), detail::Xyz(sensor_origin).v, &pose, maxrange, lazy_eval,
                   discretize);
}

inline void Map::insertPointCloud(const octomap::ScanNode& scan, double maxrange, bool lazy_eval, bool discretize) {
  // OctoMap's own arithmetic for the sensor origin in the frame, so that it is OctoMap's to the bit.
  const octomap::pose6d& frame_origin = scan.pose;
  const octomap::point3d sensor_origin = frame_origin.inv().transform(scan.pose.trans());
  insertPointCloud(*scan.scan, sensor_origin, frame_origin, maxrange, lazy_eval, discretize);
}

inline Node Map::search(const octomap::point3d& p, unsigned depth) const { return search(detail::Xyz(p).v, depth); }

inline Node Map::search(const octomap::OcTreeKey& key, unsigned depth) const {
  return search(fromOcTreeKey(key), depth);
}

inline bool Map::castRay(const octomap::point3d& origin, const octomap::point3d& direction, octomap::point3d& end,
                         bool ignoreUnknownCells, double maxRange) const {
  float e[3] = {end.x(), end.y(), end.z()};
  const bool hit = castRay(detail::Xyz(origin).v, detail::Xyz(direction).v, e, ignoreUnknownCells, maxRange);
  end = octomap::point3d(e[0], e[1], e[2]);
  return hit;
}

inline bool Map::coordToKeyChecked(const octomap::point3d& p, octomap::OcTreeKey& key) const {
  Key k;
  if (!coordToKeyChecked(detail::Xyz(p).v, k)) return false;
  key = octomap::OcTreeKey(k.k[0], k.k[1], k.k[2]);
  return true;
}

inline void Map::setBBXMin(const octomap::point3d& min) { setBBXMin(detail::Xyz(min).v); }
inline void Map::setBBXMax(const octomap::point3d& max) { setBBXMax(detail::Xyz(max).v); }

inline octomap::point3d Map::getBBXMin() const {
  float a[3], b[3];
  getBBX(a, b);
  return octomap::point3d(a[0], a[1], a[2]);
}

inline octomap::point3d Map::getBBXMax() const {
  float a[3], b[3];
  getBBX(a, b);
  return octomap::point3d(b[0], b[1], b[2]);
}

inline bool Map::computeRayKeys(const octomap::point3d& origin, const octomap::point3d& end, KeyRay& ray) const {
  return computeRayKeys(detail::Xyz(origin).v, detail::Xyz(end).v, ray);
}
inline octomap::OcTreeKey Map::coordToKey(const octomap::point3d& p) const {
  return toOcTreeKey(coordToKey(double(p.x()), double(p.y()), double(p.z())));
}
inline octomap::OcTreeKey Map::coordToKey(const octomap::point3d& p, unsigned depth) const {
  return toOcTreeKey(coordToKey(double(p.x()), double(p.y()), double(p.z()), depth));
}
inline bool Map::coordToKeyChecked(const octomap::point3d& p, unsigned depth, octomap::OcTreeKey& key) const {
  return coordToKeyChecked(double(p.x()), double(p.y()), double(p.z()), depth, key);
}
inline bool Map::coordToKeyChecked(double x, double y, double z, octomap::OcTreeKey& key) const {
  Key k;
  if (!coordToKeyChecked(x, y, z, k)) return false;
  key = toOcTreeKey(k);
  return true;
}
inline bool Map::coordToKeyChecked(double x, double y, double z, unsigned depth, octomap::OcTreeKey& key) const {
  Key k;
  if (!coordToKeyChecked(x, y, z, depth, k)) return false;
  key = toOcTreeKey(k);
  return true;
}
inline octomap::OcTreeKey Map::adjustKeyAtDepth(const octomap::OcTreeKey& key, unsigned depth) {
  return toOcTreeKey(adjustKeyAtDepth(fromOcTreeKey(key), depth));
}
inline bool Map::computeRay(const octomap::point3d& origin, const octomap::point3d& end,
                            std::vector<octomap::point3d>& ray) const {
  ray.clear();
  KeyRay keys;
  if (!computeRayKeys(origin, end, keys)) return false;
  for (const Key& k : keys.keys()) ray.push_back(keyToCoord(toOcTreeKey(k)));
  return true;
}

namespace detail {
/// One face pair of getRayIntersection: the ray's parameter where it meets the planes through
/// `lo` and `hi` (the cell's faces across `axis`), kept in `best` where the meeting point lies in
/// the face (within 1e-6, as OctoMap checks).
inline void faceHits(const octomap::point3d& origin, const octomap::point3d& direction, int axis,
                     const octomap::point3d& lo, const octomap::point3d& hi, const octomap::point3d bound[3][2],
                     double& best, bool& found) {
  octomap::point3d normal(0, 0, 0);
  normal(axis) = 1;
  const double along = normal.dot(direction);
  if (along == 0.0) return;
  for (const octomap::point3d* plane : {&lo, &hi}) {
    const double d = (*plane - origin).dot(normal) / along;
    const octomap::point3d at = direction * float(d) + origin;
    bool inside = true;
    for (int other = 0; other < 3; ++other) {
      if (other == axis) continue;
      if (at(other) < (bound[other][0](other) - 1e-6) || at(other) > (bound[other][1](other) + 1e-6)) inside = false;
    }
    if (inside) {
      best = std::min(best, d);
      found = true;
    }
  }
}
}  // namespace detail

inline bool Map::getRayIntersection(const octomap::point3d& origin, const octomap::point3d& direction,
                                    const octomap::point3d& center, octomap::point3d& intersection,
                                    double delta) const {
  // The cell's six face centres: bound[axis][0] below the centre, bound[axis][1] above.
  const float half = float(getResolution() / 2.0);
  octomap::point3d bound[3][2];
  for (int axis = 0; axis < 3; ++axis) {
    bound[axis][0] = bound[axis][1] = center;
    bound[axis][0](axis) = center(axis) - half;
    bound[axis][1](axis) = center(axis) + half;
  }
  double best = std::numeric_limits<double>::max();
  bool found = false;
  for (int axis = 0; axis < 3; ++axis)
    detail::faceHits(origin, direction, axis, bound[axis][0], bound[axis][1], bound, best, found);
  if (found) intersection = direction * float(best + delta) + origin;
  return found;
}

inline bool Map::getNormals(const octomap::point3d& point, std::vector<octomap::point3d>& normals,
                            bool unknownStatus) const {
  normals.clear();
  octomap::OcTreeKey start;
  if (!coordToKeyChecked(point, start)) return false;
  // The cube corners around the cell, in OctoMap's order (its x table reads {0, 0 -1, -1}, that
  // is {0, -1, -1, 0}, for the last two rows).
  static const int dx[4][4] = {{1, 1, 0, 0}, {1, 1, 0, 0}, {0, -1, -1, 0}, {0, -1, -1, 0}};
  static const int dy[4][4] = {{1, 0, 0, 1}, {0, -1, -1, 0}, {0, -1, -1, 0}, {1, 0, 0, 1}};
  static const int dz[2][2] = {{0, 1}, {-1, 0}};
  for (int m = 0; m < 2; ++m) {
    for (int l = 0; l < 4; ++l) {
      int cube = 0;
      for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 4; ++i) {
          const octomap::OcTreeKey k(octomap::key_type(start[0] + dx[l][i]), octomap::key_type(start[1] + dy[l][i]),
                                     octomap::key_type(start[2] + dz[m][j]));
          const Node n = search(k);
          if (n ? isNodeOccupied(n) : unknownStatus) cube |= 1 << (4 * j + i);
        }
      }
      if (octomap::edgeTable[cube] == 0) return true;  // OctoMap stops at the first plain cube
      for (int t = 0; octomap::triTable[cube][t] != -1; t += 3) {
        const octomap::point3d p1 = octomap::vertexList[octomap::triTable[cube][t]];
        const octomap::point3d v1 = octomap::vertexList[octomap::triTable[cube][t + 1]] - p1;
        const octomap::point3d v2 = octomap::vertexList[octomap::triTable[cube][t + 2]] - p1;
        normals.push_back(v1.cross(v2).normalize());
      }
    }
  }
  return true;
}

inline void Map::getUnknownLeafCenters(std::list<octomap::point3d>& node_centers, octomap::point3d pmin,
                                       octomap::point3d pmax, unsigned depth) const {
  if (depth == 0) depth = OB_TREE_DEPTH;
  if (depth > OB_TREE_DEPTH) throw Error(OB_INVALID_ARGUMENT, "depth above 16");
  const octomap::point3d lo = keyToCoord(coordToKey(pmin, depth), depth);
  const octomap::point3d hi = keyToCoord(coordToKey(pmax, depth), depth);
  const float step = float(getResolution() * std::pow(2, OB_TREE_DEPTH - depth));
  unsigned steps[3];
  for (int i = 0; i < 3; ++i)  // (a box upside down has no cells; OctoMap's cast is undefined there)
    steps[i] = static_cast<unsigned>(std::max(0.0f, std::floor((hi(i) - lo(i)) / step)));
  // OctoMap's walk: each axis steps before it is visited, so the first cell is lo + step.
  octomap::point3d p = lo;
  for (unsigned x = 0; x < steps[0]; ++x) {
    p.x() += step;
    for (unsigned y = 0; y < steps[1]; ++y) {
      p.y() += step;
      for (unsigned z = 0; z < steps[2]; ++z) {
        p.z() += step;
        if (!search(p, depth)) node_centers.push_back(p);
      }
      p.z() = lo.z();
    }
    p.y() = lo.y();
  }
}

inline bool Map::setNodeValue(const octomap::point3d& p, float log_odds_value, bool lazy_eval) {
  return setNodeValue(detail::Xyz(p).v, log_odds_value, lazy_eval);
}
inline float Map::setNodeValue(const octomap::OcTreeKey& key, float log_odds_value, bool lazy_eval) {
  return setNodeValue(fromOcTreeKey(key), log_odds_value, lazy_eval);
}
inline bool Map::inBBX(const octomap::point3d& p) const { return inBBX(detail::Xyz(p).v); }
inline bool Map::inBBX(const octomap::OcTreeKey& key) const { return inBBX(fromOcTreeKey(key)); }
inline octomap::point3d Map::getBBXBounds() const {
  octomap::point3d bounds = getBBXMax() - getBBXMin();
  bounds /= 2.;
  return bounds;
}
inline octomap::point3d Map::getBBXCenter() const { return getBBXMin() + getBBXBounds(); }
inline bool Map::deleteNode(const octomap::point3d& p, unsigned depth) { return deleteNode(detail::Xyz(p).v, depth); }
inline bool Map::deleteNode(const octomap::OcTreeKey& key, unsigned depth) {
  return deleteNode(fromOcTreeKey(key), depth);
}
inline octomap::point3d Map::keyToCoord(const octomap::OcTreeKey& key, unsigned depth) const {
  double c[3];
  keyToCoord(fromOcTreeKey(key), depth, c);
  return octomap::point3d(float(c[0]), float(c[1]), float(c[2]));
}
inline octomap::point3d Map::keyToCoord(const octomap::OcTreeKey& key) const { return keyToCoord(key, OB_TREE_DEPTH); }
inline Leaves Map::leavesBBX(const octomap::point3d& min, const octomap::point3d& max, unsigned maxDepth) const {
  Key a, b;
  if (!coordToKeyChecked(detail::Xyz(min).v, a) || !coordToKeyChecked(detail::Xyz(max).v, b)) return Leaves();
  return leavesBBX(a, b, maxDepth);
}

/// Copies an octomap::OcTree: its nodes through an in-memory .ot, its log-odds parameters
/// exactly, its bounding box and its change-detection switch (not its changed keys).
namespace detail {

/// Gives `map` the log-odds parameters, the bounding box and the change-detection switch of
/// `tree`.
template <class TREE>
void takeParameters(Map& map, const TREE& tree) {
  ob_occupancy o;
  o.prob_hit_log = tree.getProbHitLog();
  o.prob_miss_log = tree.getProbMissLog();
  o.occupancy_thres_log = tree.getOccupancyThresLog();
  o.clamping_thres_min_log = tree.getClampingThresMinLog();
  o.clamping_thres_max_log = tree.getClampingThresMaxLog();
  map.setOccupancy(o);
  Key k;
  if (map.coordToKeyChecked(Xyz(tree.getBBXMin()).v, k)) map.setBBXMin(tree.getBBXMin());
  if (map.coordToKeyChecked(Xyz(tree.getBBXMax()).v, k)) map.setBBXMax(tree.getBBXMax());
  map.useBBXLimit(tree.bbxSet());
  map.enableChangeDetection(tree.isChangeDetectionEnabled());
}

/// A new OctoMap tree of type TREE with `map`'s nodes, read from its in-memory .ot (log-odds
/// and a ColorOcTree's colours bit for bit), its parameters as last set (setProbHit(p), ...), its
/// bounding box and its change-detection switch.
template <class TREE>
std::unique_ptr<TREE> treeOf(const Map& map) {
  std::unique_ptr<TREE> tree(new TREE(map.getResolution()));
  if (map.size() != 0) {
    // The nodes follow the .ot header's "data" line. readData reads them silently, where
    // AbstractOcTree::read would print "Reading octree type ..." to stderr.
    const Bytes b = map.writeToBuffer();
    const char* begin = reinterpret_cast<const char*>(b.data());
    const char* end = begin + b.size();
    static const char kData[] = "\ndata\n";
    const char* at = std::search(begin, end, kData, kData + 6);
    if (at == end) throw Error(OB_FORMAT, "the map's .ot stream has no data line");
    ReadBuffer buffer(at + 6, end);
    std::istream s(&buffer);
    tree->readData(s);
    // (After deleteNode, size() can count more nodes than there are, as OctoMap's does.)
    if (!s || tree->size() != map.calcNumNodes()) throw Error(OB_FORMAT, "OctoMap could not read the map's .ot stream");
  }
  const ob_probabilities p = map.probabilities();
  tree->setProbHit(p.hit);
  tree->setProbMiss(p.miss);
  tree->setOccupancyThres(p.occupancy);
  tree->setClampingThresMin(p.clamping_min);
  tree->setClampingThresMax(p.clamping_max);
  float a[3], c[3];
  map.getBBX(a, c);
  octomap::point3d min(a[0], a[1], a[2]), max(c[0], c[1], c[2]);
  tree->setBBXMin(min);
  tree->setBBXMax(max);
  tree->useBBXLimit(map.bbxSet());
  tree->enableChangeDetection(map.isChangeDetectionEnabled());
  return tree;
}

}  // namespace detail

inline Map Map::fromOcTree(const octomap::OcTree& tree, const Options& options) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  tree.write(s);
  const std::string b = s.str();
  Map map = readBuffer(b.data(), b.size(), options);
  detail::takeParameters(map, tree);
  return map;
}

/// A copy as an octomap::OcTree: the nodes through an in-memory .ot (log-odds bit for bit), the
/// parameters as last set (setProbHit(p), ...), the bounding box and the change-detection switch.
inline std::unique_ptr<octomap::OcTree> Map::toOcTree() const { return detail::treeOf<octomap::OcTree>(*this); }

// ============================================================================================
// end of octobatch::Map with OctoMap types
// ============================================================================================

// ============================================================================================
// octobatch::ColorMap and octobatch::StampedMap: OctoMap's ColorOcTree and OcTreeStamped on the
// Map's own engine (a colour or a time stamp per node, kept by OctoMap's node rules).
// ============================================================================================

namespace detail {

/// Throws Error (OB_INVALID_ARGUMENT) for a depth above 16.
inline void checkDepth(unsigned depth) {
  if (depth > OB_TREE_DEPTH) throw Error(OB_INVALID_ARGUMENT, "depth " + std::to_string(depth) + " is above 16");
}

/// The .ot bytes of an OctoMap tree (its write()).
template <class TREE>
std::string otOf(const TREE& tree) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  tree.write(s);
  return s.str();
}

/// Every node's data word of `map` in tree_iterator order (ob_map_get_data).
inline std::vector<std::uint32_t> dataOf(const Map& map) {
  std::size_t n = 0;
  check(ob_map_get_data(map.handle(), nullptr, 0, &n));
  std::vector<std::uint32_t> words(n);
  if (n != 0) check(ob_map_get_data(map.handle(), words.data(), n, &n));
  return words;
}

}  // namespace detail

/// What ColorMap and StampedMap share beside Map: made of one kind (OB_MAP_*), read and copied
/// as that kind, and a node snapshot for the calls that return OctoMap's `const NODE*`.
template <class TREE, ob_map_kind KIND>
class KindMap : public Map {
 public:
  /// OctoMap's tree type.
  typedef TREE Tree;
  /// Its node type.
  typedef typename TREE::NodeType NodeType;

  /// OctoMap's search(key, depth): a copy of the node (log-odds and data, no children), nullptr
  /// in unknown space; valid until the next call on the map that returns one. Throws Error
  /// (OB_INVALID_ARGUMENT) for a depth above 16.
  const NodeType* search(const octomap::OcTreeKey& key, unsigned depth = 0) const {
    detail::checkDepth(depth);
    const Key k = fromOcTreeKey(key);
    bool found = false;
    std::uint32_t word = 0;
    check(ob_map_search_data(handle(), &k, depth, &found, &word));
    if (!found) return nullptr;
    snapshot_.setLogOdds(Map::search(key, depth).getLogOdds());
    KindMap::setWord(snapshot_, word);
    return &snapshot_;
  }
  /// OctoMap's search(point, depth): nullptr also outside the key range.
  const NodeType* search(const octomap::point3d& p, unsigned depth = 0) const {
    octomap::OcTreeKey key;
    return coordToKeyChecked(p, key) ? search(key, depth) : nullptr;
  }
  /// OctoMap's search(x, y, z, depth).
  const NodeType* search(double x, double y, double z, unsigned depth = 0) const {
    return search(octomap::point3d(float(x), float(y), float(z)), depth);
  }
  /// OctoMap's isNodeOccupied(node) on a node search() returned.
  bool isNodeOccupied(const NodeType& node) const { return node.getLogOdds() >= getOccupancyThresLog(); }
  using Map::isNodeOccupied;

  /// The data word of a node (ob_map_node_data): a colour as r | g << 8 | b << 16, a stamp.
  std::uint32_t getNodeData(const NodeHandle& n) const {
    std::uint32_t w = 0;
    check(ob_map_node_data(handle(), n.c(), &w));
    return w;
  }

 protected:
  /// An empty map of `resolution`; throws Error (OB_INVALID_ARGUMENT) on a bad resolution.
  KindMap(double resolution, const Options& options) : Map(make(resolution, options)) {}
  /// Takes ownership of a map handle of the kind.
  explicit KindMap(ob_map* handle) : Map(handle) {}

  /// A map of the kind from the .ot bytes `b` (their id must be the kind's: OB_FORMAT).
  static ob_map* readOt(const std::string& b, const Options& options) {
    ob_map* m = nullptr;
    check(ob_map_read_kind_buffer(reinterpret_cast<const std::uint8_t*>(b.data()), b.size(), &options.c(), KIND, &m));
    return m;
  }
  /// readOt() of the rest of a stream.
  static ob_map* readOt(std::istream& s, const Options& options) {
    return readOt(std::string(std::istreambuf_iterator<char>(s), std::istreambuf_iterator<char>()), options);
  }
  /// readOt() of a file; throws Error (OB_IO) where it cannot be opened.
  static ob_map* readOtFile(const std::string& filename, const Options& options) {
    std::ifstream f(filename.c_str(), std::ios_base::in | std::ios_base::binary);
    if (!f) throw Error(OB_IO, "cannot open " + filename);
    return readOt(f, options);
  }

  /// The node that the colour calls changed, or nullptr.
  const NodeType* found(const octomap::OcTreeKey& key, bool there) const { return there ? search(key) : nullptr; }

 private:
  static ob_map* make(double resolution, const Options& options) {
    ob_map* m = nullptr;
    check(ob_map_new_kind(resolution, &options.c(), KIND, &m));
    return m;
  }
  static void setWord(octomap::ColorOcTreeNode& n, std::uint32_t w) {
    n.setColor(std::uint8_t(w), std::uint8_t(w >> 8), std::uint8_t(w >> 16));
  }
  static void setWord(octomap::OcTreeNodeStamped& n, std::uint32_t w) { n.setTimestamp(w); }

  mutable NodeType snapshot_;
};

/// OctoMap's ColorOcTree as an octobatch map: a Map (every call, the same engine, batches and
/// threads) whose nodes hold a colour by ColorOcTree's rules: new nodes are white, an expanded
/// node's children take its colour, a pruned node takes the average of its children's set
/// colours (where its first child's is set), updateInnerOccupancy() averages them into the inner
/// nodes. Its .ot files are ColorOcTree's, byte for byte. A batch is applied as OctoMap's
/// updateNode calls in the batch's (Morton) order, serially: a ColorOcTree's result depends on
/// the order of distinct cells (OctoMap's own insertPointCloud takes its hash-set order).
class ColorMap : public KindMap<octomap::ColorOcTree, OB_MAP_COLOR_OCTREE> {
 public:
  /// An empty map of `resolution` metres; throws Error (OB_INVALID_ARGUMENT) on a bad
  /// resolution or options.
  explicit ColorMap(double resolution, const Options& options = Options()) : KindMap(resolution, options) {}

  /// OctoMap's setNodeColor(key, r, g, b) on the node search(key) finds: a copy of it after the
  /// change (as search()), nullptr (and no change) where none.
  const octomap::ColorOcTreeNode* setNodeColor(const octomap::OcTreeKey& key, std::uint8_t r, std::uint8_t g,
                                               std::uint8_t b) {
    return color(key, r, g, b, OB_COLOR_SET);
  }
  /// OctoMap's setNodeColor(x, y, z, r, g, b): nullptr also outside the key range.
  const octomap::ColorOcTreeNode* setNodeColor(float x, float y, float z, std::uint8_t r, std::uint8_t g,
                                               std::uint8_t b) {
    return color(x, y, z, r, g, b, OB_COLOR_SET);
  }
  /// OctoMap's averageNodeColor(key, r, g, b): the mean of the node's colour (where set) and this.
  const octomap::ColorOcTreeNode* averageNodeColor(const octomap::OcTreeKey& key, std::uint8_t r, std::uint8_t g,
                                                   std::uint8_t b) {
    return color(key, r, g, b, OB_COLOR_AVERAGE);
  }
  /// OctoMap's averageNodeColor(x, y, z, r, g, b).
  const octomap::ColorOcTreeNode* averageNodeColor(float x, float y, float z, std::uint8_t r, std::uint8_t g,
                                                   std::uint8_t b) {
    return color(x, y, z, r, g, b, OB_COLOR_AVERAGE);
  }
  /// OctoMap's integrateNodeColor(key, r, g, b): the colours weighted by the node's occupancy.
  const octomap::ColorOcTreeNode* integrateNodeColor(const octomap::OcTreeKey& key, std::uint8_t r,
                                                     std::uint8_t g, std::uint8_t b) {
    return color(key, r, g, b, OB_COLOR_INTEGRATE);
  }
  /// OctoMap's integrateNodeColor(x, y, z, r, g, b).
  const octomap::ColorOcTreeNode* integrateNodeColor(float x, float y, float z, std::uint8_t r, std::uint8_t g,
                                                     std::uint8_t b) {
    return color(x, y, z, r, g, b, OB_COLOR_INTEGRATE);
  }
  /// ColorOcTreeNode's setColor on a node handle; refreshes `n`.
  void setNodeColor(NodeHandle& n, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    check(ob_map_set_node_data(handle(), n.c_mut(), std::uint32_t(r) | std::uint32_t(g) << 8 | std::uint32_t(b) << 16));
  }
  /// ColorOcTreeNode's getColor of a node handle.
  octomap::ColorOcTreeNode::Color getNodeColor(const NodeHandle& n) const {
    const std::uint32_t w = getNodeData(n);
    return octomap::ColorOcTreeNode::Color(std::uint8_t(w), std::uint8_t(w >> 8), std::uint8_t(w >> 16));
  }

  /// Reads a ColorOcTree's .ot stream (what ColorOcTree::write and write() give); throws Error
  /// (OB_FORMAT) for another tree type's file, a .bt or a corrupt or truncated stream.
  static ColorMap read(std::istream& s, const Options& options = Options()) { return ColorMap(readOt(s, options)); }
  /// read() from a file; throws Error (OB_IO) where it cannot be opened.
  static ColorMap read(const std::string& filename, const Options& options = Options()) {
    return ColorMap(readOtFile(filename, options));
  }
  /// A copy of `tree`: its nodes, colours and parameters, bounding box and change-detection
  /// switch.
  static ColorMap fromColorOcTree(const octomap::ColorOcTree& tree, const Options& options = Options()) {
    ColorMap map(readOt(detail::otOf(tree), options));
    detail::takeParameters(map, tree);
    return map;
  }
  /// A copy as an octomap::ColorOcTree: nodes, colours, parameters, bounding box.
  std::unique_ptr<octomap::ColorOcTree> toColorOcTree() const { return detail::treeOf<octomap::ColorOcTree>(*this); }

 private:
  explicit ColorMap(ob_map* handle) : KindMap(handle) {}
  const octomap::ColorOcTreeNode* color(const octomap::OcTreeKey& key, std::uint8_t r, std::uint8_t g,
                                        std::uint8_t b, ob_color_op op) {
    const Key k = fromOcTreeKey(key);
    bool there = false;
    check(ob_map_color_node(handle(), &k, r, g, b, op, &there));
    return found(key, there);
  }
  const octomap::ColorOcTreeNode* color(float x, float y, float z, std::uint8_t r, std::uint8_t g, std::uint8_t b,
                                        ob_color_op op) {
    octomap::OcTreeKey key;
    return coordToKeyChecked(octomap::point3d(x, y, z), key) ? color(key, r, g, b, op) : nullptr;
  }
};

/// OctoMap's OcTreeStamped as an octobatch map: a Map whose nodes hold the time of their last
/// update by OcTreeStamped's rules (an update and the re-evaluation of an inner node set it;
/// only nodes of equal stamps are pruned). The time comes from setClock() (the system clock,
/// OctoMap's time(NULL), by default), read once per operation: an insert stamps all its nodes
/// alike, where OctoMap's would differ if the second changed during it. Its .ot files are
/// OcTreeStamped's (which hold no stamps), byte for byte.
class StampedMap : public KindMap<octomap::OcTreeStamped, OB_MAP_OCTREE_STAMPED> {
 public:
  /// An empty map of `resolution` metres; throws Error (OB_INVALID_ARGUMENT) on a bad
  /// resolution or options.
  explicit StampedMap(double resolution, const Options& options = Options()) : KindMap(resolution, options) {}

  /// Where the time (seconds) comes from: `clock(user)`, called on the thread that uses the map,
  /// once per operation; nullptr for the system clock. It must outlive the map and its copies,
  /// and must not use the map.
  void setClock(ob_clock clock, void* user = nullptr) { check(ob_map_set_clock(handle(), clock, user)); }

  /// OctoMap's getLastUpdateTime(): the root's time stamp (0 for an empty map, where OctoMap's
  /// would read a null root).
  unsigned int getLastUpdateTime() const {
    std::uint32_t t = 0;
    check(ob_map_last_update_time(handle(), &t));
    return t;
  }
  /// OctoMap's degradeOutdatedNodes(time_thres): every occupied leaf not updated in the last
  /// `time_thres` seconds gets one miss.
  void degradeOutdatedNodes(unsigned int time_thres) { check(ob_map_degrade_outdated_nodes(handle(), time_thres)); }
  /// OcTreeNodeStamped's getTimestamp of a node handle.
  unsigned int getNodeTimestamp(const NodeHandle& n) const { return getNodeData(n); }
  /// OcTreeNodeStamped's setTimestamp on a node handle; refreshes `n`.
  void setNodeTimestamp(NodeHandle& n, unsigned int t) { check(ob_map_set_node_data(handle(), n.c_mut(), t)); }
  /// OctoMap's integrateMissNoTime(node): one miss, clamped, the node's stamp kept (as
  /// degradeOutdatedNodes gives it); refreshes `n`.
  void integrateMissNoTime(NodeHandle& n) {
    const unsigned int stamp = getNodeTimestamp(n);
    updateNodeLogOdds(n, getProbMissLog());
    setNodeTimestamp(n, stamp);
  }

  /// Reads an OcTreeStamped's .ot stream (log-odds only, as OctoMap writes it: the stamps read
  /// as 0); throws Error (OB_FORMAT) for another tree type's file, a .bt or a corrupt stream.
  static StampedMap read(std::istream& s, const Options& options = Options()) {
    return StampedMap(readOt(s, options));
  }
  /// read() from a file; throws Error (OB_IO) where it cannot be opened.
  static StampedMap read(const std::string& filename, const Options& options = Options()) {
    return StampedMap(readOtFile(filename, options));
  }
  /// A copy of `tree`: its nodes, stamps and parameters, bounding box and change-detection
  /// switch.
  static StampedMap fromOcTreeStamped(const octomap::OcTreeStamped& tree, const Options& options = Options()) {
    StampedMap map(readOt(detail::otOf(tree), options));
    detail::takeParameters(map, tree);
    std::vector<std::uint32_t> stamps;
    stamps.reserve(tree.size());
    for (auto it = tree.begin_tree(), end = tree.end_tree(); it != end; ++it) stamps.push_back(it->getTimestamp());
    check(ob_map_set_data(map.handle(), stamps.data(), stamps.size()));
    return map;
  }
  /// A copy as an octomap::OcTreeStamped: nodes, stamps, parameters, bounding box.
  std::unique_ptr<octomap::OcTreeStamped> toOcTreeStamped() const {
    std::unique_ptr<octomap::OcTreeStamped> tree = detail::treeOf<octomap::OcTreeStamped>(*this);
    const std::vector<std::uint32_t> stamps = detail::dataOf(*this);
    std::size_t i = 0;
    for (auto it = tree->begin_tree(), end = tree->end_tree(); it != end && i < stamps.size(); ++it)
      it->setTimestamp(stamps[i++]);
    return tree;
  }

 private:
  explicit StampedMap(ob_map* handle) : KindMap(handle) {}
};

// ============================================================================================
// end of octobatch::ColorMap and octobatch::StampedMap
// ============================================================================================

}  // namespace octobatch

#endif  // C++11

#endif  // OCTOBATCH_OCTOMAP_HPP

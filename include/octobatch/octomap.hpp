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
inline Map Map::fromOcTree(const octomap::OcTree& tree, const Options& options) {
  std::ostringstream s(std::ios_base::out | std::ios_base::binary);
  tree.write(s);
  const std::string b = s.str();
  Map map = readBuffer(b.data(), b.size(), options);
  ob_occupancy o;
  o.prob_hit_log = tree.getProbHitLog();
  o.prob_miss_log = tree.getProbMissLog();
  o.occupancy_thres_log = tree.getOccupancyThresLog();
  o.clamping_thres_min_log = tree.getClampingThresMinLog();
  o.clamping_thres_max_log = tree.getClampingThresMaxLog();
  map.setOccupancy(o);
  Key k;
  if (map.coordToKeyChecked(detail::Xyz(tree.getBBXMin()).v, k)) map.setBBXMin(tree.getBBXMin());
  if (map.coordToKeyChecked(detail::Xyz(tree.getBBXMax()).v, k)) map.setBBXMax(tree.getBBXMax());
  map.useBBXLimit(tree.bbxSet());
  map.enableChangeDetection(tree.isChangeDetectionEnabled());
  return map;
}

/// A copy as an octomap::OcTree: the nodes through an in-memory .ot (log-odds bit for bit), the
/// parameters as last set (setProbHit(p), ...), the bounding box and the change-detection switch.
inline std::unique_ptr<octomap::OcTree> Map::toOcTree() const {
  std::unique_ptr<octomap::OcTree> tree;
  if (size() == 0) {
    tree.reset(new octomap::OcTree(getResolution()));
  } else {
    // The nodes follow the .ot header's "data" line. OcTree::readData reads them silently,
    // where AbstractOcTree::read would print "Reading octree type ..." to stderr.
    const Bytes b = writeToBuffer();
    const char* begin = reinterpret_cast<const char*>(b.data());
    const char* end = begin + b.size();
    static const char kData[] = "\ndata\n";
    const char* at = std::search(begin, end, kData, kData + 6);
    if (at == end) throw Error(OB_FORMAT, "the map's .ot stream has no data line");
    detail::ReadBuffer buffer(at + 6, end);
    std::istream s(&buffer);
    tree.reset(new octomap::OcTree(getResolution()));
    tree->readData(s);
    if (!s || tree->size() != size()) throw Error(OB_FORMAT, "OctoMap could not read the map's .ot stream");
  }
  const ob_probabilities p = probabilities();
  tree->setProbHit(p.hit);
  tree->setProbMiss(p.miss);
  tree->setOccupancyThres(p.occupancy);
  tree->setClampingThresMin(p.clamping_min);
  tree->setClampingThresMax(p.clamping_max);
  float a[3], c[3];
  getBBX(a, c);
  octomap::point3d min(a[0], a[1], a[2]), max(c[0], c[1], c[2]);
  tree->setBBXMin(min);
  tree->setBBXMax(max);
  tree->useBBXLimit(bbxSet());
  tree->enableChangeDetection(isChangeDetectionEnabled());
  return tree;
}

// ============================================================================================
// end of octobatch::Map with OctoMap types
// ============================================================================================

// ============================================================================================
// octobatch::ColorMap and octobatch::StampedMap: OctoMap's ColorOcTree and OcTreeStamped,
// owned by the map and updated by octobatch's batching and one-walk apply.
// ============================================================================================

namespace detail {

/// Checks the node data of a .ot stream, `b[at ..)`, whose nodes carry `node_bytes` of data
/// each, before OctoMap reads them (OctoMap's reader trusts them: a truncated or deep stream
/// reads past its end): every node present, none below depth 16. Adds the nodes to `nodes`;
/// throws Error (OB_FORMAT).
inline void checkOtNodes(const std::string& b, std::size_t& at, std::size_t node_bytes, unsigned depth,
                         std::size_t& nodes) {
  if (b.size() - at < node_bytes + 1)
    throw Error(OB_FORMAT, "the .ot data end inside a node, at byte " + std::to_string(b.size()));
  at += node_bytes;
  const unsigned children = static_cast<unsigned char>(b[at++]);
  ++nodes;
  if (children != 0 && depth == OB_TREE_DEPTH)
    throw Error(OB_FORMAT, "the .ot data give a leaf of depth 16 children, at byte " + std::to_string(at - 1));
  for (unsigned i = 0; i < 8; ++i)
    if ((children >> i) & 1u) checkOtNodes(b, at, node_bytes, depth + 1, nodes);
}

/// Reads a .ot header after its first line as OctoMap does: `id`, `size` and `res` lines,
/// comments and unknown keywords skipped, up to and with the `data` line; false where the
/// stream fails or ends before it.
inline bool readOtHeader(std::istream& s, std::string& id, unsigned& size, double& res) {
  std::string token;
  while (s >> token) {
    if (token == "id") {
      s >> id;
    } else if (token == "size") {
      s >> size;
    } else if (token == "res") {
      s >> res;
    } else {
      s.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
      if (token == "data") return true;
    }
  }
  return false;
}

/// Throws Error (OB_INVALID_ARGUMENT) for a depth above 16.
inline void checkDepth(unsigned depth) {
  if (depth > OB_TREE_DEPTH) throw Error(OB_INVALID_ARGUMENT, "depth " + std::to_string(depth) + " is above 16");
}

/// Copies the nodes below `from` (of `source`) to below `to` (of `target`), data and all.
template <class TREE>
void copyChildren(const TREE& source, const typename TREE::NodeType* from, TREE& target,
                  typename TREE::NodeType* to) {
  for (unsigned i = 0; i < 8; ++i) {
    if (!source.nodeChildExists(from, i)) continue;
    const typename TREE::NodeType* child = source.getNodeChild(from, i);
    typename TREE::NodeType* copy = target.createNodeChild(to, i);
    copy->copyData(*child);
    copyChildren(source, child, target, copy);
  }
}

/// A deep copy of an OctoMap tree: its nodes with all their data (log-odds, colours, time
/// stamps), its log-odds parameters, its bounding box and its change-detection switch (not its
/// changed keys). OctoMap 1.9's own copy constructor cannot be used: it copies every node below
/// the root as a plain OcTreeDataNode, without a ColorOcTreeNode's colour or an
/// OcTreeNodeStamped's stamp, into objects too small for them.
template <class TREE>
std::unique_ptr<TREE> copyTree(const TREE& source) {
  std::unique_ptr<TREE> t(new TREE(source.getResolution()));
  t->setProbHit(source.getProbHit());
  t->setProbMiss(source.getProbMiss());
  t->setOccupancyThres(source.getOccupancyThres());
  t->setClampingThresMin(source.getClampingThresMin());
  t->setClampingThresMax(source.getClampingThresMax());
  // (A box never set stays unset: setting the default corners would give them keys.)
  octomap::point3d min = source.getBBXMin(), max = source.getBBXMax();
  if (!(min == octomap::point3d())) t->setBBXMin(min);
  if (!(max == octomap::point3d())) t->setBBXMax(max);
  t->useBBXLimit(source.bbxSet());
  t->enableChangeDetection(source.isChangeDetectionEnabled());
  if (const typename TREE::NodeType* root = source.getRoot()) {
    // OctoMap makes a root only as it reads or updates: read one of no children.
    std::ostringstream o(std::ios_base::out | std::ios_base::binary);
    root->writeData(o);
    o.put(0);
    std::istringstream i(o.str(), std::ios_base::in | std::ios_base::binary);
    t->readData(i);
    t->getRoot()->copyData(*root);
    copyChildren(source, root, *t, t->getRoot());
  }
  return t;
}

/// What ColorMap and StampedMap share: an OctoMap tree of type TREE (ColorOcTree,
/// OcTreeStamped) that the map owns, updated as OctoMap updates it (insertPointCloud bit for bit,
/// through an Updater's batch and applyBatch), with OctoMap's names.
template <class TREE>
class TreeMap {
 public:
  /// OctoMap's tree type.
  typedef TREE Tree;
  /// Its node type.
  typedef typename TREE::NodeType NodeType;

  /// OctoMap's insertPointCloud(scan, sensor_origin, maxrange, lazy_eval, discretize), bit for
  /// bit, with the map's bounding-box limit.
  void insertPointCloud(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                        double maxrange = -1., bool lazy_eval = false, bool discretize = false) {
    updater_.insertPointCloud(*tree_, scan, sensor_origin, maxrange, lazy_eval, discretize);
  }
  /// OctoMap's insertPointCloud(scan, sensor_origin, frame_origin, maxrange, lazy_eval,
  /// discretize): `scan` in the frame of `frame_origin`.
  void insertPointCloud(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                        const octomap::pose6d& frame_origin, double maxrange = -1., bool lazy_eval = false,
                        bool discretize = false) {
    updater_.insertPointCloud(*tree_, scan, sensor_origin, frame_origin, maxrange, lazy_eval, discretize);
  }
  /// OctoMap's insertPointCloud(const ScanNode&, maxrange, lazy_eval, discretize).
  void insertPointCloud(const octomap::ScanNode& scan, double maxrange = -1., bool lazy_eval = false,
                        bool discretize = false) {
    const octomap::pose6d& frame_origin = scan.pose;
    const octomap::point3d sensor_origin = frame_origin.inv().transform(scan.pose.trans());
    insertPointCloud(*scan.scan, sensor_origin, frame_origin, maxrange, lazy_eval, discretize);
  }
  /// OctoMap 1.9's insertPointCloudRays(scan, sensor_origin, maxrange, lazy_eval): ray after ray
  /// (`maxrange` ignored, as 1.9 ignores it).
  void insertPointCloudRays(const octomap::Pointcloud& scan, const octomap::point3d& sensor_origin,
                            double maxrange = -1., bool lazy_eval = false) {
    updater_.insertPointCloudRays(*tree_, scan, sensor_origin, maxrange, lazy_eval);
  }
  /// OctoMap's insertRay(origin, end, maxrange, lazy_eval).
  bool insertRay(const octomap::point3d& origin, const octomap::point3d& end, double maxrange = -1.,
                 bool lazy_eval = false) {
    return updater_.insertRay(*tree_, origin, end, maxrange, lazy_eval);
  }

  /// OctoMap's updateNode(key, occupied, lazy_eval): the updated node, valid until the next
  /// change of the map.
  const NodeType* updateNode(const octomap::OcTreeKey& key, bool occupied, bool lazy_eval = false) {
    return tree_->updateNode(key, occupied, lazy_eval);
  }
  /// OctoMap's updateNode(key, log_odds_update, lazy_eval).
  const NodeType* updateNode(const octomap::OcTreeKey& key, float log_odds_update, bool lazy_eval = false) {
    return tree_->updateNode(key, log_odds_update, lazy_eval);
  }
  /// OctoMap's updateNode(point, occupied, lazy_eval): nullptr outside the key range.
  const NodeType* updateNode(const octomap::point3d& p, bool occupied, bool lazy_eval = false) {
    return tree_->updateNode(p, occupied, lazy_eval);
  }
  /// OctoMap's updateNode(point, log_odds_update, lazy_eval): nullptr outside the key range.
  const NodeType* updateNode(const octomap::point3d& p, float log_odds_update, bool lazy_eval = false) {
    return tree_->updateNode(p, log_odds_update, lazy_eval);
  }
  /// OctoMap's updateNode(x, y, z, occupied, lazy_eval): nullptr outside the key range.
  const NodeType* updateNode(double x, double y, double z, bool occupied, bool lazy_eval = false) {
    return tree_->updateNode(x, y, z, occupied, lazy_eval);
  }
  /// OctoMap's updateNode(x, y, z, log_odds_update, lazy_eval): nullptr outside the key range.
  const NodeType* updateNode(double x, double y, double z, float log_odds_update, bool lazy_eval = false) {
    return tree_->updateNode(x, y, z, log_odds_update, lazy_eval);
  }
  /// OctoMap's setNodeValue(key, log_odds_value, lazy_eval).
  const NodeType* setNodeValue(const octomap::OcTreeKey& key, float log_odds_value, bool lazy_eval = false) {
    return tree_->setNodeValue(key, log_odds_value, lazy_eval);
  }
  /// OctoMap's setNodeValue(point, log_odds_value, lazy_eval): nullptr outside the key range.
  const NodeType* setNodeValue(const octomap::point3d& p, float log_odds_value, bool lazy_eval = false) {
    return tree_->setNodeValue(p, log_odds_value, lazy_eval);
  }
  /// OctoMap's updateInnerOccupancy() (a ColorMap's inner colours too).
  void updateInnerOccupancy() { tree_->updateInnerOccupancy(); }
  /// OctoMap's prune().
  void prune() { tree_->prune(); }
  /// OctoMap's expand().
  void expand() { tree_->expand(); }
  /// OctoMap's clear(): no nodes.
  void clear() { tree_->clear(); }
  /// OctoMap's deleteNode(key, depth) (`depth` 0 = 16): deletes the node holding `key` at
  /// `depth` with everything below it, expanding pruned nodes on the way down; a parent that
  /// loses its last child goes too, and one that keeps children is re-evaluated. Returns
  /// OctoMap's value: true when the map was empty or the root lost its last child. Where Debian's
  /// OctoMap aborts (its assertion on deleting a node that has or had children), the nodes below
  /// go first, so size() stays the count of nodes. Throws Error (OB_INVALID_ARGUMENT) for a depth
  /// above 16.
  bool deleteNode(const octomap::OcTreeKey& key, unsigned depth = 0) {
    checkDepth(depth);
    NodeType* root = tree_->getRoot();
    return root == nullptr || deleteBelow(root, 0, depth == 0 ? OB_TREE_DEPTH : depth, key);
  }
  /// deleteNode(key, depth) on the cell of a point: false, and nothing deleted, outside the key
  /// range.
  bool deleteNode(const octomap::point3d& p, unsigned depth = 0) {
    checkDepth(depth);
    octomap::OcTreeKey key;
    return tree_->coordToKeyChecked(p, key) && deleteNode(key, depth);
  }

  /// OctoMap's search(key, depth): the node, nullptr where none; valid until the next change of
  /// the map. Throws Error (OB_INVALID_ARGUMENT) for a depth above 16.
  const NodeType* search(const octomap::OcTreeKey& key, unsigned depth = 0) const {
    checkDepth(depth);
    return tree_->search(key, depth);
  }
  /// OctoMap's search(point, depth).
  const NodeType* search(const octomap::point3d& p, unsigned depth = 0) const {
    checkDepth(depth);
    return tree_->search(p, depth);
  }
  /// OctoMap's isNodeOccupied(node).
  bool isNodeOccupied(const NodeType& node) const { return tree_->isNodeOccupied(node); }

  /// The cell size in metres.
  double getResolution() const { return tree_->getResolution(); }
  /// OctoMap's size(): the number of nodes.
  std::size_t size() const { return tree_->size(); }
  /// OctoMap's getNumLeafNodes().
  std::size_t getNumLeafNodes() const { return tree_->getNumLeafNodes(); }
  /// OctoMap's calcNumNodes().
  std::size_t calcNumNodes() const { return tree_->calcNumNodes(); }
  /// OctoMap's memoryUsage() of the tree (the map's own part, one Updater, is not counted).
  std::size_t memoryUsage() const { return tree_->memoryUsage(); }
  /// OctoMap's memoryFullGrid().
  std::size_t memoryFullGrid() const { return tree_->memoryFullGrid(); }
  /// OctoMap's coordToKey(point).
  octomap::OcTreeKey coordToKey(const octomap::point3d& p) const { return tree_->coordToKey(p); }
  /// OctoMap's coordToKeyChecked(point, key): false outside the key range.
  bool coordToKeyChecked(const octomap::point3d& p, octomap::OcTreeKey& key) const {
    return tree_->coordToKeyChecked(p, key);
  }
  /// OctoMap's keyToCoord(key).
  octomap::point3d keyToCoord(const octomap::OcTreeKey& key) const { return tree_->keyToCoord(key); }

  /// OctoMap's setProbHit(p).
  void setProbHit(double p) { tree_->setProbHit(p); }
  /// OctoMap's setProbMiss(p).
  void setProbMiss(double p) { tree_->setProbMiss(p); }
  /// OctoMap's setOccupancyThres(p).
  void setOccupancyThres(double p) { tree_->setOccupancyThres(p); }
  /// OctoMap's setClampingThresMin(p).
  void setClampingThresMin(double p) { tree_->setClampingThresMin(p); }
  /// OctoMap's setClampingThresMax(p).
  void setClampingThresMax(double p) { tree_->setClampingThresMax(p); }
  /// OctoMap's setBBXMin(min).
  void setBBXMin(const octomap::point3d& min) {
    octomap::point3d p(min);  // OctoMap's setter takes a non-const reference
    tree_->setBBXMin(p);
  }
  /// OctoMap's setBBXMax(max).
  void setBBXMax(const octomap::point3d& max) {
    octomap::point3d p(max);
    tree_->setBBXMax(p);
  }
  /// OctoMap's useBBXLimit(enable): insertPointCloud then updates only cells in the box.
  void useBBXLimit(bool enable) { tree_->useBBXLimit(enable); }
  /// OctoMap's bbxSet().
  bool bbxSet() const { return tree_->bbxSet(); }
  /// OctoMap's enableChangeDetection(enable).
  void enableChangeDetection(bool enable) { tree_->enableChangeDetection(enable); }
  /// OctoMap's isChangeDetectionEnabled().
  bool isChangeDetectionEnabled() const { return tree_->isChangeDetectionEnabled(); }
  /// OctoMap's resetChangeDetection().
  void resetChangeDetection() { tree_->resetChangeDetection(); }
  /// OctoMap's numChangesDetected().
  std::size_t numChangesDetected() const { return tree_->numChangesDetected(); }

  /// OctoMap's write(stream): the tree's .ot bytes.
  bool write(std::ostream& s) const { return tree_->write(s); }
  /// OctoMap's write(filename).
  bool write(const std::string& filename) const { return tree_->write(filename); }
  /// OctoMap's writeBinaryConst(stream): the occupancy as a .bt (colours or stamps not kept).
  bool writeBinaryConst(std::ostream& s) const { return tree_->writeBinaryConst(s); }
  /// OctoMap's writeBinary(stream): toMaxLikelihood(), prune(), then the .bt.
  bool writeBinary(std::ostream& s) { return tree_->writeBinary(s); }
  /// OctoMap's toMaxLikelihood(): every node clamped to the bound on its side of the threshold.
  void toMaxLikelihood() { tree_->toMaxLikelihood(); }

  /// OctoMap's tree equality: the same structure, and nodes equal as the node type compares them
  /// (log-odds and colour, log-odds and time stamp).
  bool operator==(const TreeMap& other) const { return *tree_ == *other.tree_; }
  /// Not operator==.
  bool operator!=(const TreeMap& other) const { return !(*this == other); }

  /// OctoMap's tree itself, read only, for everything else OctoMap offers (iterators, queries).
  const TREE& octree() const { return *tree_; }

 protected:
  /// An empty map of `resolution`; throws Error (OB_INVALID_ARGUMENT) on a bad resolution.
  TreeMap(double resolution, const Options& options)
      : options_(options), updater_(resolution, options), tree_(new TREE(resolution)) {}
  /// A copy: the same tree (OctoMap's copy constructor), its own Updater.
  TreeMap(const TreeMap& other)
      : options_(other.options_), updater_(other.getResolution(), other.options_), tree_(copyTree(*other.tree_)) {}
  /// Copies `other`.
  TreeMap& operator=(const TreeMap& other) {
    if (this != &other) {
      TreeMap copy(other);
      std::swap(options_, copy.options_);
      std::swap(updater_, copy.updater_);
      std::swap(tree_, copy.tree_);
    }
    return *this;
  }
  ~TreeMap() = default;

  /// Reads a .ot stream of tree type `id` into a MAP (nodes, resolution); throws Error
  /// (OB_FORMAT) for anything else: another tree type, a .bt, a bad header, data that end early
  /// or nest too deep.
  template <class MAP>
  static MAP readAs(std::istream& s, const char* id, std::size_t node_bytes, const Options& options) {
    const std::string bytes((std::istreambuf_iterator<char>(s)), std::istreambuf_iterator<char>());
    ReadBuffer all(bytes.data(), bytes.data() + bytes.size());
    std::istream in(&all);
    std::string line;
    std::getline(in, line);
    static const char kHeader[] = "# Octomap OcTree file";
    if (line.compare(0, sizeof kHeader - 1, kHeader) != 0)
      throw Error(OB_FORMAT, "not a .ot file (its first line is not \"# Octomap OcTree file\")");
    std::string file_id;
    unsigned size = 0;
    double res = 0;
    if (!readOtHeader(in, file_id, size, res)) throw Error(OB_FORMAT, "the .ot header ends before its data line");
    if (file_id != id) throw Error(OB_FORMAT, "the file holds a " + file_id + ", not a " + id);
    if (!(res > 0) || !std::isfinite(res)) throw Error(OB_FORMAT, "the .ot resolution is not finite and > 0");
    const std::size_t begin = in ? all.position() : bytes.size();
    std::size_t at = begin, nodes = 0;
    if (at < bytes.size()) checkOtNodes(bytes, at, node_bytes, 0, nodes);
    else if (size != 0) throw Error(OB_FORMAT, "the .ot header gives size " + std::to_string(size) + " but no data follow");
    // (The header's size is not checked, as OctoMap does not: after deleteNode, OctoMap's own
    // files can give a size above their nodes'.)
    MAP map(res, options);
    if (nodes != 0) {
      ReadBuffer checked(bytes.data() + begin, bytes.data() + at);
      std::istream data(&checked);
      map.tree_->readData(data);
    }
    return map;
  }

  /// readAs() from a file; throws Error (OB_IO) where it cannot be opened.
  template <class MAP>
  static MAP readFileAs(const std::string& filename, const char* id, std::size_t node_bytes,
                        const Options& options) {
    std::ifstream f(filename.c_str(), std::ios_base::in | std::ios_base::binary);
    if (!f) throw Error(OB_IO, "cannot open " + filename);
    return readAs<MAP>(f, id, node_bytes, options);
  }

  /// A MAP holding a copy of `tree`, parameters and all (see copyTree).
  template <class MAP>
  static MAP copyOf(const TREE& tree, const Options& options) {
    MAP map(tree.getResolution(), options);
    map.tree_ = copyTree(tree);
    return map;
  }

  /// The map's tree, for the derived maps' own calls.
  TREE& tree() { return *tree_; }

 private:
  /// OctoMap's deleteNodeRecurs(node, depth, max_depth, key), each node it deletes emptied first
  /// (emptyNode).
  bool deleteBelow(NodeType* node, unsigned depth, unsigned max_depth, const octomap::OcTreeKey& key) {
    if (depth >= max_depth) return true;
    const unsigned pos = octomap::computeChildIdx(key, int(OB_TREE_DEPTH - 1 - depth));
    if (!tree_->nodeChildExists(node, pos)) {
      if (tree_->nodeHasChildren(node) || node == tree_->getRoot()) return false;
      tree_->expandNode(node);  // a pruned node
    }
    NodeType* child = tree_->getNodeChild(node, pos);
    if (!deleteBelow(child, depth + 1, max_depth, key)) return false;
    emptyNode(child);
    tree_->deleteNodeChild(node, pos);
    if (!tree_->nodeHasChildren(node)) {
      // It goes too (but the root, which stays as a leaf): its children array first.
      if (node != tree_->getRoot()) collapse(node);
      return true;
    }
    node->updateOccupancyChildren();
    return false;
  }

  /// Deletes every node below `node`, which is deleted next, and their children arrays (Debian's
  /// OctoMap aborts where it deletes a node that still has one).
  void emptyNode(NodeType* node) {
    // A node without children has no array (deleteBelow collapses a node that lost its last).
    if (!tree_->nodeHasChildren(node)) return;
    for (unsigned i = 0; i < 8; ++i)
      if (tree_->nodeChildExists(node, i)) emptyNode(tree_->getNodeChild(node, i));
    collapse(node);
  }

  /// Frees the children array of `node`, whose children have none of their own: eight equal
  /// leaves made of what is there, pruned by the tree's own pruneNode (the only call that frees
  /// the array). Its own data change; it is deleted next.
  void collapse(NodeType* node) {
    for (unsigned i = 0; i < 8; ++i)
      if (!tree_->nodeChildExists(node, i)) tree_->createNodeChild(node, i);
    const NodeType* first = tree_->getNodeChild(node, 0);
    for (unsigned i = 1; i < 8; ++i) tree_->getNodeChild(node, i)->copyData(*first);
    tree_->pruneNode(node);  // always collapses: eight equal leaves
  }

  Options options_;
  Updater updater_;
  std::unique_ptr<TREE> tree_;
};

}  // namespace detail

/// OctoMap's ColorOcTree as an octobatch map: the same nodes, colours and .ot bytes as a
/// ColorOcTree given the same calls, its point clouds inserted through octobatch's batching
/// and one-walk apply. Copyable; one map is used by one thread at a time.
class ColorMap : public detail::TreeMap<octomap::ColorOcTree> {
 public:
  /// An empty map of `resolution` metres; throws Error (OB_INVALID_ARGUMENT) on a bad
  /// resolution or options.
  explicit ColorMap(double resolution, const Options& options = Options()) : TreeMap(resolution, options) {}

  /// OctoMap's setNodeColor(key, r, g, b): the node, nullptr (and no change) where none.
  const octomap::ColorOcTreeNode* setNodeColor(const octomap::OcTreeKey& key, std::uint8_t r, std::uint8_t g,
                                               std::uint8_t b) {
    return tree().setNodeColor(key, r, g, b);
  }
  /// OctoMap's setNodeColor(x, y, z, r, g, b).
  const octomap::ColorOcTreeNode* setNodeColor(float x, float y, float z, std::uint8_t r, std::uint8_t g,
                                               std::uint8_t b) {
    return tree().setNodeColor(x, y, z, r, g, b);
  }
  /// OctoMap's averageNodeColor(key, r, g, b): the mean of the node's colour and this one.
  const octomap::ColorOcTreeNode* averageNodeColor(const octomap::OcTreeKey& key, std::uint8_t r, std::uint8_t g,
                                                   std::uint8_t b) {
    return tree().averageNodeColor(key, r, g, b);
  }
  /// OctoMap's averageNodeColor(x, y, z, r, g, b).
  const octomap::ColorOcTreeNode* averageNodeColor(float x, float y, float z, std::uint8_t r, std::uint8_t g,
                                                   std::uint8_t b) {
    return tree().averageNodeColor(x, y, z, r, g, b);
  }
  /// OctoMap's integrateNodeColor(key, r, g, b): the colour weighted by the node's occupancy.
  const octomap::ColorOcTreeNode* integrateNodeColor(const octomap::OcTreeKey& key, std::uint8_t r,
                                                     std::uint8_t g, std::uint8_t b) {
    return tree().integrateNodeColor(key, r, g, b);
  }
  /// OctoMap's integrateNodeColor(x, y, z, r, g, b).
  const octomap::ColorOcTreeNode* integrateNodeColor(float x, float y, float z, std::uint8_t r, std::uint8_t g,
                                                     std::uint8_t b) {
    return tree().integrateNodeColor(x, y, z, r, g, b);
  }

  /// Reads a ColorOcTree's .ot stream (what ColorOcTree::write and write() give); throws Error
  /// (OB_FORMAT) for another tree type's file, a .bt or a corrupt or truncated stream.
  static ColorMap read(std::istream& s, const Options& options = Options()) {
    return readAs<ColorMap>(s, "ColorOcTree", kNodeBytes, options);
  }
  /// read() from a file; throws Error (OB_IO) where it cannot be opened.
  static ColorMap read(const std::string& filename, const Options& options = Options()) {
    return readFileAs<ColorMap>(filename, "ColorOcTree", kNodeBytes, options);
  }
  /// A copy of `tree`: its nodes, colours and parameters.
  static ColorMap fromColorOcTree(const octomap::ColorOcTree& tree, const Options& options = Options()) {
    return copyOf<ColorMap>(tree, options);
  }
  /// A copy as an octomap::ColorOcTree: nodes, colours, parameters, bounding box.
  std::unique_ptr<octomap::ColorOcTree> toColorOcTree() const {
    return detail::copyTree(octree());
  }

 private:
  /// A ColorOcTree node's .ot data: its float log-odds and three colour bytes.
  static const std::size_t kNodeBytes = sizeof(float) + 3;
};

/// OctoMap's OcTreeStamped as an octobatch map: the same nodes, time stamps and .ot bytes as an
/// OcTreeStamped given the same calls, its point clouds inserted through octobatch's batching
/// and one-walk apply. The stamps are OctoMap's own, time(NULL) when a node is updated. Copyable;
/// one map is used by one thread at a time.
class StampedMap : public detail::TreeMap<octomap::OcTreeStamped> {
 public:
  /// An empty map of `resolution` metres; throws Error (OB_INVALID_ARGUMENT) on a bad
  /// resolution or options.
  explicit StampedMap(double resolution, const Options& options = Options()) : TreeMap(resolution, options) {}

  /// OctoMap's getLastUpdateTime(): the root's time stamp, that of the last update (0 for an
  /// empty map, where OctoMap's would read a null root).
  unsigned int getLastUpdateTime() const { return size() == 0 ? 0 : octree().getRoot()->getTimestamp(); }
  /// OctoMap's degradeOutdatedNodes(time_thres): every leaf not updated in the last
  /// `time_thres` seconds gets one miss.
  void degradeOutdatedNodes(unsigned int time_thres) { tree().degradeOutdatedNodes(time_thres); }

  /// Reads an OcTreeStamped's .ot stream (log-odds only, as OctoMap writes it: the stamps read
  /// as 0); throws Error (OB_FORMAT) for another tree type's file, a .bt or a corrupt stream.
  static StampedMap read(std::istream& s, const Options& options = Options()) {
    return readAs<StampedMap>(s, "OcTreeStamped", sizeof(float), options);
  }
  /// read() from a file; throws Error (OB_IO) where it cannot be opened.
  static StampedMap read(const std::string& filename, const Options& options = Options()) {
    return readFileAs<StampedMap>(filename, "OcTreeStamped", sizeof(float), options);
  }
  /// A copy of `tree`: its nodes, stamps and parameters.
  static StampedMap fromOcTreeStamped(const octomap::OcTreeStamped& tree, const Options& options = Options()) {
    return copyOf<StampedMap>(tree, options);
  }
  /// A copy as an octomap::OcTreeStamped: nodes, stamps, parameters, bounding box.
  std::unique_ptr<octomap::OcTreeStamped> toOcTreeStamped() const {
    return detail::copyTree(octree());
  }
};

// ============================================================================================
// end of octobatch::ColorMap and octobatch::StampedMap
// ============================================================================================

}  // namespace octobatch

#endif  // C++11

#endif  // OCTOBATCH_OCTOMAP_HPP

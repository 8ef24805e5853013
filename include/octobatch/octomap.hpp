// octobatch interop with Debian's OctoMap (liboctomap 1.9): Pointcloud, point3d, pose6d,
// OcTreeKey, KeySet and OcTree. Include this instead of <octobatch/octobatch.hpp> when the
// application uses OctoMap; it defines the members that take OctoMap types.
#ifndef OCTOBATCH_OCTOMAP_HPP
#define OCTOBATCH_OCTOMAP_HPP

#include <octomap/OcTree.h>
#include <octomap/OcTreeKey.h>
#include <octomap/Pointcloud.h>
#include <octomap/math/Pose6D.h>

#include <octobatch/octobatch.hpp>

#include <algorithm>
#include <memory>
#include <sstream>
#include <string>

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
}  // namespace detail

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

inline void Updater::insert(octomap::OcTree& tree, const octomap::Pointcloud& scan,
                            const octomap::point3d& sensor_origin, const octomap::pose6d* frame,
                            double maxrange, bool lazy_eval, bool discretize) {
  if (tree.getResolution() != getResolution())
    throw Error(OB_INVALID_ARGUMENT, "the tree's resolution differs from the updater's");
  ob_update_params p = params(maxrange, discretize);
  p.use_bbx_limit = tree.bbxSet();
  if (tree.bbxSet()) {
    const detail::Xyz min(tree.getBBXMin()), max(tree.getBBXMax());
    std::copy(min.v, min.v + 3, p.bbx_min);
    std::copy(max.v, max.v + 3, p.bbx_max);
  }
  compute(scan, sensor_origin, frame, p, batch_);
  for (const octomap::OcTreeKey& k : batch_.free()) tree.updateNode(k, false, lazy_eval);
  for (const octomap::OcTreeKey& k : batch_.occupied()) tree.updateNode(k, true, lazy_eval);
}

inline void Updater::insertPointCloud(octomap::OcTree& tree, const octomap::Pointcloud& scan,
                                      const octomap::point3d& sensor_origin, double maxrange,
                                      bool lazy_eval, bool discretize) {
  insert(tree, scan, sensor_origin, nullptr, maxrange, lazy_eval, discretize);
}

inline void Updater::insertPointCloud(octomap::OcTree& tree, const octomap::Pointcloud& scan,
                                      const octomap::point3d& sensor_origin,
                                      const octomap::pose6d& frame_origin, double maxrange,
                                      bool lazy_eval, bool discretize) {
  insert(tree, scan, sensor_origin, &frame_origin, maxrange, lazy_eval, discretize);
}

inline bool Updater::computeRayKeys(const octomap::point3d& origin, const octomap::point3d& end,
                                    KeyRay& ray) const {
  return computeRayKeys(detail::Xyz(origin).v, detail::Xyz(end).v, ray);
}

/// OcTreeKey from an octobatch Key.
inline octomap::OcTreeKey toOcTreeKey(const Key& k) { return octomap::OcTreeKey(k.k[0], k.k[1], k.k[2]); }

// ============================================================================================
// octobatch::Map with OctoMap types: points, keys, clouds, and OcTree conversions.
// (This section is maintained with src/map and src/ffi/map.rs.)
// ============================================================================================

inline octomap::point3d Leaf::getCoordinate() const {
  return octomap::point3d(float(center[0]), float(center[1]), float(center[2]));
}

inline bool Map::updateNode(const octomap::point3d& p, float log_odds_update, bool lazy_eval) {
  return updateNode(detail::Xyz(p).v, log_odds_update, lazy_eval);
}

inline bool Map::updateNode(const octomap::point3d& p, bool occupied, bool lazy_eval) {
  return updateNode(detail::Xyz(p).v, occupied, lazy_eval);
}

inline float Map::updateNode(const octomap::OcTreeKey& key, float log_odds_update, bool lazy_eval) {
  return updateNode(Key{{key[0], key[1], key[2]}}, log_odds_update, lazy_eval);
}

inline float Map::updateNode(const octomap::OcTreeKey& key, bool occupied, bool lazy_eval) {
  return updateNode(Key{{key[0], key[1], key[2]}}, occupied, lazy_eval);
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

inline Node Map::search(const octomap::point3d& p, unsigned depth) const { return search(detail::Xyz(p).v, depth); }

inline Node Map::search(const octomap::OcTreeKey& key, unsigned depth) const {
  return search(Key{{key[0], key[1], key[2]}}, depth);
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
    const Bytes b = writeToBuffer();
    std::istringstream s(b.str(), std::ios_base::in | std::ios_base::binary);
    octomap::AbstractOcTree* t = octomap::AbstractOcTree::read(s);
    tree.reset(dynamic_cast<octomap::OcTree*>(t));
    if (!tree) {
      delete t;
      throw Error(OB_FORMAT, "OctoMap could not read the map's .ot stream");
    }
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

}  // namespace octobatch

#endif  // OCTOBATCH_OCTOMAP_HPP

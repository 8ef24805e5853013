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

}  // namespace octobatch

#endif  // OCTOBATCH_OCTOMAP_HPP

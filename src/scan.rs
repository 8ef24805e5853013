//! A scan: the points of one sensor sweep, the sensor origin and an optional frame pose.
//!
//! The frame pose is applied with OctoMap's own `f32` quaternion arithmetic
//! (`octomath::Pose6D::transform`), so that transformed points equal the ones
//! `OcTree::insertPointCloud(scan, sensor_origin, frame_origin)` computes, bit for bit.

use crate::error::{Error, Result};
use crate::key::Point3;

/// A rigid transform as `octomath::Pose6D` stores it: a translation and a rotation quaternion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Translation x, y, z.
    pub translation: Point3,
    /// Rotation as a quaternion `[w, x, y, z]` (OctoMap's `u, x, y, z`).
    pub rotation: [f32; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// Quaternion product with the operation order of `octomath::Quaternion::operator*`.
#[inline]
fn quat_mul(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    let [au, ax, ay, az] = a;
    let [bu, bx, by, bz] = b;
    [
        au * bu - ax * bx - ay * by - az * bz,
        ay * bz - by * az + au * bx + bu * ax,
        az * bx - bz * ax + au * by + bu * ay,
        ax * by - bx * ay + au * bz + bu * az,
    ]
}

/// `q * (0, v) * q^-1` with `q^-1` the conjugate, as `octomath::Quaternion::rotate`.
#[inline]
fn rotate(q: [f32; 4], v: Point3) -> Point3 {
    let conjugate = [q[0], -q[1], -q[2], -q[3]];
    let r = quat_mul(quat_mul(q, [0.0, v[0], v[1], v[2]]), conjugate);
    [r[1], r[2], r[3]]
}

/// `octomath::Quaternion::normalized`: divided by its norm (the `f32` squares summed in `f64`);
/// a zero quaternion stays as it is.
fn normalized(q: [f32; 4]) -> [f32; 4] {
    let len = q.iter().map(|&c| f64::from(c * c)).sum::<f64>().sqrt() as f32;
    if len > 0.0 {
        q.map(|c| c / len)
    } else {
        q
    }
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        translation: [0.0; 3],
        rotation: [1.0, 0.0, 0.0, 0.0],
    };

    /// A pose from a translation and roll, pitch, yaw in radians, with the quaternion computed
    /// as OctoMap's `Pose6D(x, y, z, roll, pitch, yaw)` computes it.
    pub fn from_xyz_rpy(x: f32, y: f32, z: f32, roll: f64, pitch: f64, yaw: f64) -> Self {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sy, cy) = yaw.sin_cos();
        let m = [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ];
        let half_root = |v: f64| ((0f64.max(v)).sqrt() / 2.0) as f32;
        let u = half_root(1.0 + m[0][0] + m[1][1] + m[2][2]);
        let qx = half_root(1.0 + m[0][0] - m[1][1] - m[2][2]);
        let qy = half_root(1.0 - m[0][0] + m[1][1] - m[2][2]);
        let qz = half_root(1.0 - m[0][0] - m[1][1] + m[2][2]);
        let signed = |v: f32, s: f64| if s >= 0.0 { v.abs() } else { -v.abs() };
        Pose {
            translation: [x, y, z],
            rotation: [
                u,
                signed(qx, m[2][1] - m[1][2]),
                signed(qy, m[0][2] - m[2][0]),
                signed(qz, m[1][0] - m[0][1]),
            ],
        }
    }

    /// A pose from a nalgebra isometry (its quaternion and translation taken as they are).
    #[cfg(feature = "nalgebra")]
    pub fn from_isometry(iso: &nalgebra::Isometry3<f32>) -> Self {
        let q = iso.rotation.quaternion();
        let t = iso.translation.vector;
        Pose {
            translation: [t.x, t.y, t.z],
            rotation: [q.w, q.i, q.j, q.k],
        }
    }

    /// The pose as a nalgebra isometry (the quaternion is normalised by nalgebra).
    #[cfg(feature = "nalgebra")]
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f32> {
        let [w, x, y, z] = self.rotation;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(
                self.translation[0],
                self.translation[1],
                self.translation[2],
            ),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
        )
    }

    /// Transforms `p` as `octomath::Pose6D::transform`: `q * (0, p) * q^-1`, then the translation.
    #[inline]
    pub fn transform(&self, p: Point3) -> Point3 {
        let r = rotate(self.rotation, p);
        [
            r[0] + self.translation[0],
            r[1] + self.translation[1],
            r[2] + self.translation[2],
        ]
    }

    /// The inverse transform, as `octomath::Pose6D::inv`: the conjugate rotation, normalised,
    /// and the negated translation rotated by it.
    pub fn inverse(&self) -> Pose {
        let q = self.rotation;
        let rotation = normalized([q[0], -q[1], -q[2], -q[3]]);
        let t = self.translation;
        Pose {
            translation: rotate(rotation, [-t[0], -t[1], -t[2]]),
            rotation,
        }
    }

    /// `self` after `other` (first `other`, then `self`), as `octomath::Pose6D::operator*`:
    /// the rotations multiplied and normalised, `other`'s translation rotated and moved.
    pub fn compose(&self, other: &Pose) -> Pose {
        let r = rotate(self.rotation, other.translation);
        Pose {
            translation: [
                r[0] + self.translation[0],
                r[1] + self.translation[1],
                r[2] + self.translation[2],
            ],
            rotation: normalized(quat_mul(self.rotation, other.rotation)),
        }
    }

    /// Checks that every component is finite.
    pub fn validate(&self) -> Result<()> {
        if self
            .translation
            .iter()
            .chain(&self.rotation)
            .all(|v| v.is_finite())
        {
            Ok(())
        } else {
            Err(Error::invalid(format!("frame pose {self:?} is not finite")))
        }
    }
}

/// One scan: points in the sensor's frame (or the world frame without a pose), the sensor origin,
/// and an optional frame pose that maps both into the world frame first.
#[derive(Clone, Copy, Debug)]
pub struct Scan<'a> {
    /// The measured end points.
    pub points: &'a [Point3],
    /// The sensor origin, in the same frame as the points.
    pub origin: Point3,
    /// The pose of the scan's frame; `None` means the points are already in the world frame.
    pub frame: Option<Pose>,
}

impl<'a> Scan<'a> {
    /// A scan of `points` taken at `origin`, both in the world frame.
    pub fn new(points: &'a [Point3], origin: Point3) -> Self {
        Self {
            points,
            origin,
            frame: None,
        }
    }

    /// The same scan with its points and origin given in the frame `frame`.
    pub fn with_frame(mut self, frame: Pose) -> Self {
        self.frame = Some(frame);
        self
    }

    /// The sensor origin in the world frame.
    pub fn world_origin(&self) -> Point3 {
        match &self.frame {
            Some(pose) => pose.transform(self.origin),
            None => self.origin,
        }
    }
}

/// True when all three coordinates are finite.
#[inline]
pub(crate) fn is_finite(p: Point3) -> bool {
    p[0].is_finite() && p[1].is_finite() && p[2].is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_pose_leaves_points_alone() {
        let p = [1.5, -2.25, 3.0];
        assert_eq!(Pose::IDENTITY.transform(p), p);
        assert_eq!(
            Pose::from_xyz_rpy(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            Pose::IDENTITY
        );
    }

    #[test]
    fn yaw_quarter_turn_rotates_x_to_y() {
        let pose = Pose::from_xyz_rpy(1.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let p = pose.transform([1.0, 0.0, 0.0]);
        assert!((p[0] - 1.0).abs() < 1e-6 && (p[1] - 1.0).abs() < 1e-6 && p[2].abs() < 1e-6);
        #[cfg(feature = "nalgebra")]
        {
            let iso = pose.to_isometry();
            let q = iso.transform_point(&nalgebra::Point3::new(1.0, 0.0, 0.0));
            assert!((q.x - p[0]).abs() < 1e-6 && (q.y - p[1]).abs() < 1e-6);
            assert_eq!(Pose::from_isometry(&iso).translation, pose.translation);
        }
    }

    fn close(a: Point3, b: Point3) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-4)
    }

    #[test]
    fn inverse_and_compose_undo_and_chain_transforms() {
        let a = Pose::from_xyz_rpy(1.0, -2.0, 0.5, 0.3, -0.7, 2.1);
        let b = Pose::from_xyz_rpy(-0.25, 4.0, 1.5, -1.2, 0.4, -0.9);
        for p in [[0.0, 0.0, 0.0], [1.5, -2.25, 3.0], [-7.0, 0.125, 10.0]] {
            assert!(close(a.inverse().transform(a.transform(p)), p));
            assert!(close(
                a.compose(&b).transform(p),
                a.transform(b.transform(p))
            ));
            assert!(close(a.compose(&a.inverse()).transform(p), p));
        }
        assert_eq!(Pose::IDENTITY.inverse(), Pose::IDENTITY);
        assert_eq!(Pose::IDENTITY.compose(&a).translation, a.translation);
        // The rotation of a composition is normalised, as OctoMap's.
        let q = a.compose(&b).rotation;
        let norm: f32 = q.iter().map(|c| c * c).sum();
        assert!((norm - 1.0).abs() < 1e-6);
    }
}

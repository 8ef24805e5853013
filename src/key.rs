//! Keys and key math: `OcTreeKey`, coordinate <-> key conversion and Morton order, exactly as OctoMap.
//!
//! OctoMap addresses the cells of its depth-16 tree with three 16-bit keys, offset so that key
//! 32768 holds the coordinates `[0, resolution)`. The conversions here repeat OctoMap's arithmetic
//! operation for operation (f32 coordinates promoted to f64, `floor`, the offset), so that every
//! key equals the one `octomap::OcTree` computes.

use crate::error::{Error, Result};

/// A point as OctoMap stores it (`octomap::point3d`): three `f32`, x, y, z.
pub type Point3 = [f32; 3];

/// Depth of the tree, as OctoMap's `OcTree` (16 levels).
pub const TREE_DEPTH: u32 = 16;

/// Offset of the keys: the key of coordinate 0 (OctoMap's `tree_max_val`).
pub const TREE_MAX_VAL: i32 = 32768;

/// The address of a leaf cell: the layout of `octomap::OcTreeKey` (`uint16_t k[3]`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct OcTreeKey {
    /// The keys along x, y and z.
    pub k: [u16; 3],
}

impl OcTreeKey {
    /// A key from its three components.
    pub const fn new(x: u16, y: u16, z: u16) -> Self {
        Self { k: [x, y, z] }
    }

    /// The Morton code of the key: bit `i` of x, y and z become bits `3i`, `3i + 1` and `3i + 2`.
    ///
    /// Ascending Morton codes are the order in which a depth-first walk of an OctoMap tree meets
    /// the leaves (child index = x bit + 2 * y bit + 4 * z bit).
    #[inline]
    pub fn morton(self) -> u64 {
        let [x, y, z] = self.k.map(|k| k as usize);
        let low = SPREAD8[x & 0xFF] | (SPREAD8[y & 0xFF] << 1) | (SPREAD8[z & 0xFF] << 2);
        let high = SPREAD8[x >> 8] | (SPREAD8[y >> 8] << 1) | (SPREAD8[z >> 8] << 2);
        low | (high << 24)
    }

    /// The key of a Morton code made by [`OcTreeKey::morton`].
    #[inline]
    pub fn from_morton(code: u64) -> Self {
        Self::new(compact(code), compact(code >> 1), compact(code >> 2))
    }
}

/// The depth of the deepest node on the ways from the root to the leaves of Morton codes `a`
/// and `b` (made by [`OcTreeKey::morton`]): the child indices the two ways share, [`TREE_DEPTH`]
/// where the codes are equal.
#[inline]
pub(crate) fn shared_depth(a: u64, b: u64) -> u32 {
    match a ^ b {
        0 => TREE_DEPTH,
        // Codes have 3 TREE_DEPTH = 48 bits, the root's child index in the highest three.
        diff => (diff.leading_zeros() - (64 - 3 * TREE_DEPTH)) / 3,
    }
}

/// [`spread`] of every byte: a key's Morton code from six lookups (a third of the operations
/// of spreading its bits arithmetically).
static SPREAD8: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = spread(i as u16);
        i += 1;
    }
    t
};

/// Spreads the 16 bits of `v` to every third bit of a `u64`.
#[inline]
const fn spread(v: u16) -> u64 {
    let mut x = v as u64;
    x = (x | (x << 16)) & 0x0000_FF00_00FF;
    x = (x | (x << 8)) & 0x00F0_0F00_F00F;
    x = (x | (x << 4)) & 0x0C30_C30C_30C3;
    x = (x | (x << 2)) & 0x2492_4924_9249;
    x
}

/// Inverse of [`spread`]: gathers every third bit of `v` into a `u16`.
#[inline]
fn compact(v: u64) -> u16 {
    let mut x = v & 0x2492_4924_9249;
    x = (x | (x >> 2)) & 0x0C30_C30C_30C3;
    x = (x | (x >> 4)) & 0x00F0_0F00_F00F;
    x = (x | (x >> 8)) & 0x0000_FF00_00FF;
    x = (x | (x >> 16)) & 0x0000_0000_FFFF;
    x as u16
}

/// `x.floor()` without a call into libm (the x86-64 baseline has no rounding instruction), equal
/// to it for every value except that `-0.0` may come out as `0.0`, which no key can tell apart.
#[inline(always)]
fn floor(x: f64) -> f64 {
    // Beyond 2^52 every double is an integer; NaN and infinities fail the test and pass through.
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = x as i64 as f64;
        // A select rather than a branch: the sign of coordinates is not predictable.
        t - f64::from(u8::from(t > x))
    } else {
        x
    }
}

/// Coordinate <-> key conversion for one resolution, with OctoMap's arithmetic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyMath {
    resolution: f64,
    resolution_factor: f64,
}

impl KeyMath {
    /// Key math for cells of `resolution` metres; the resolution must be finite and positive.
    pub fn new(resolution: f64) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::invalid(format!(
                "resolution must be finite and > 0, got {resolution}"
            )));
        }
        Ok(Self {
            resolution,
            resolution_factor: 1.0 / resolution,
        })
    }

    /// The edge length of a leaf cell in metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// `1 / resolution`, the factor of every coordinate-to-key conversion.
    pub(crate) fn resolution_factor(&self) -> f64 {
        self.resolution_factor
    }

    /// `floor(coordinate / resolution)` as OctoMap computes it, before the offset.
    #[inline]
    fn scaled(&self, coordinate: f64) -> f64 {
        floor(self.resolution_factor * coordinate)
    }

    /// The key of one coordinate, or `None` outside `[0, 65536)` (OctoMap's `coordToKeyChecked`).
    #[inline]
    pub fn coord_to_key_checked(&self, coordinate: f64) -> Option<u16> {
        let s = self.scaled(coordinate);
        // NaN fails both comparisons.
        if s >= -(TREE_MAX_VAL as f64) && s < TREE_MAX_VAL as f64 {
            Some((s as i32 + TREE_MAX_VAL) as u16)
        } else {
            None
        }
    }

    /// The key of one coordinate without a range check (OctoMap's `coordToKey`): values outside
    /// the key range wrap around as they do in OctoMap on x86-64.
    #[inline]
    pub fn coord_to_key(&self, coordinate: f64) -> u16 {
        let s = self.scaled(coordinate);
        // C++'s out-of-range float -> int conversion yields INT_MIN on x86-64.
        let i = if s >= i32::MIN as f64 && s <= i32::MAX as f64 {
            s as i32
        } else {
            i32::MIN
        };
        i.wrapping_add(TREE_MAX_VAL) as u16
    }

    /// The key of a point, or `None` when any coordinate is outside the key range or not finite.
    #[inline]
    pub fn point_to_key_checked(&self, p: Point3) -> Option<OcTreeKey> {
        Some(OcTreeKey::new(
            self.coord_to_key_checked(p[0] as f64)?,
            self.coord_to_key_checked(p[1] as f64)?,
            self.coord_to_key_checked(p[2] as f64)?,
        ))
    }

    /// The key of a point without a range check (OctoMap's `coordToKey(point3d)`).
    #[inline]
    pub fn point_to_key(&self, p: Point3) -> OcTreeKey {
        OcTreeKey::new(
            self.coord_to_key(p[0] as f64),
            self.coord_to_key(p[1] as f64),
            self.coord_to_key(p[2] as f64),
        )
    }

    /// The centre coordinate of the cell with key `key` along one axis (OctoMap's `keyToCoord`).
    #[inline]
    pub fn key_to_coord(&self, key: u16) -> f64 {
        ((key as i32 - TREE_MAX_VAL) as f64 + 0.5) * self.resolution
    }

    /// The centre of the cell `key`, rounded to `f32` as OctoMap's `keyToCoord(OcTreeKey)`.
    #[inline]
    pub fn key_to_point(&self, key: OcTreeKey) -> Point3 {
        [
            self.key_to_coord(key.k[0]) as f32,
            self.key_to_coord(key.k[1]) as f32,
            self.key_to_coord(key.k[2]) as f32,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_depth_counts_the_child_indices_two_ways_share() {
        let code = |x, y, z| OcTreeKey::new(x, y, z).morton();
        let a = code(0x8123, 0x0456, 0x7fff);
        assert_eq!(shared_depth(a, a), TREE_DEPTH);
        // The leaf level (bit 0) differs: every inner node is shared.
        assert_eq!(
            shared_depth(a, code(0x8122, 0x0456, 0x7fff)),
            TREE_DEPTH - 1
        );
        // The root's child index (bit 15) differs: only the root is shared.
        assert_eq!(shared_depth(a, code(0x8123, 0x0456, 0xffff)), 0);
        assert_eq!(shared_depth(a, code(0x8123, 0x0476, 0x7fff)), 10);
    }

    #[test]
    fn morton_round_trips_and_orders_like_octree_children() {
        for &(x, y, z) in &[(0, 0, 0), (1, 0, 0), (65535, 1, 32768), (12345, 54321, 999)] {
            let k = OcTreeKey::new(x, y, z);
            assert_eq!(OcTreeKey::from_morton(k.morton()), k);
        }
        assert_eq!(OcTreeKey::new(1, 0, 0).morton(), 1);
        assert_eq!(OcTreeKey::new(0, 1, 0).morton(), 2);
        assert_eq!(OcTreeKey::new(0, 0, 1).morton(), 4);
        assert_eq!(OcTreeKey::new(2, 0, 0).morton(), 8);
        assert_eq!(OcTreeKey::new(65535, 65535, 65535).morton(), (1 << 48) - 1);
        // The table lookups equal the bits spread one by one, for every value on each axis.
        // (Under Miri every 257th.)
        for v in (0..=u16::MAX).step_by(if cfg!(miri) { 257 } else { 1 }) {
            let bits = |v: u16, axis: u32| -> u64 {
                (0..16)
                    .map(|i| u64::from((v >> i) & 1) << (3 * i + axis))
                    .sum()
            };
            let (a, b) = (v, v.rotate_left(5) ^ 0x5a5a);
            let k = OcTreeKey::new(a, b, !a);
            assert_eq!(k.morton(), bits(a, 0) | bits(b, 1) | bits(!a, 2), "{k:?}");
            assert_eq!(OcTreeKey::from_morton(k.morton()), k);
        }
    }

    #[test]
    fn floor_equals_libm_floor() {
        let mut x: u64 = 0x1234_5678_9abc_def0;
        let specials = [
            0.0,
            -0.5,
            0.5,
            -1.0,
            1.0,
            -1e-300,
            2.5e15,
            -4.6e18,
            1e300,
            f64::MAX,
        ];
        for i in 0..200_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = if i < specials.len() {
                specials[i]
            } else {
                f64::from_bits(x)
            };
            if v.is_nan() {
                assert!(floor(v).is_nan());
                continue;
            }
            assert!(floor(v) == v.floor(), "floor({v:e})");
        }
        assert!(floor(f64::NAN).is_nan());
        assert_eq!(floor(f64::NEG_INFINITY), f64::NEG_INFINITY);
    }

    #[test]
    fn coordinates_map_to_keys_as_in_octomap() {
        let km = KeyMath::new(0.1).unwrap();
        assert_eq!(km.coord_to_key_checked(0.0), Some(32768));
        assert_eq!(km.coord_to_key_checked(-0.0001), Some(32767));
        assert_eq!(km.coord_to_key_checked(f64::NAN), None);
        assert_eq!(km.coord_to_key_checked(1e9), None);
        assert_eq!(km.coord_to_key_checked(-3276.8), Some(0));
        assert_eq!(km.coord_to_key_checked(3276.8), None);
        assert_eq!(km.coord_to_key(f64::NAN), 32768);
        assert!((km.key_to_coord(32768) - 0.05).abs() < 1e-12);
        assert!(KeyMath::new(0.0).is_err());
        assert!(KeyMath::new(-1.0).is_err());
        assert!(KeyMath::new(f64::NAN).is_err());
        assert!(KeyMath::new(f64::INFINITY).is_err());
    }
}

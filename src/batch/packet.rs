//! Casting four rays at once: the walk of [`crate::ray::walk_ray`] in the four `f64` lanes of
//! AVX2, for four consecutive points of a scan.
//!
//! Each lane computes its ray's setup and walks its ray with the very operations of the scalar
//! walk (the `f32` direction and length, the `f64` divisions for `tMax` and `tDelta`, the same
//! `f64` additions, comparisons, ties and stop rules), so every lane visits exactly the cells
//! OctoMap's `computeRayKeys` visits. The branch on the axis to step, which the scalar walk
//! mispredicts about every other cell, becomes masks; a cell is its bit in the scan's
//! [`DenseGrid`], so a step is one addition of the axis' stride, the end test one comparison and
//! marking the cell one bit-or, or one byte store where the grid is small enough to keep a byte
//! per cell ([`DenseGrid::byte_marks`]). A packet walks until its longest ray ends; consecutive
//! points of a scan lie side by side, so their rays are about equally long (on the corridor
//! scans the lanes do useful work 90 % of the time). Packets are set up [`BATCH`] at a time,
//! then walked; where the CPU has AVX-512, two at a time in its eight lanes
//! ([`Packets::walk_pair`]), and into a byte grid two such pairs side by side
//! ([`Packets::walk_two_pairs`]).
//!
//! Only plain rays are walked here: finite end points inside the key range, within `maxrange` and
//! inside the grid (with a margin), with a direction whose `f32` length is finite and positive,
//! and no bounding-box limit. The caller casts every other point through
//! [`super::cast::Caster::cast`].

use std::arch::x86_64::*;

use super::bricks::BrickWriter;
use super::cast::Caster;
use super::grid::{ByteMarks, DenseGrid, MARGIN};
use crate::key::{Point3, TREE_MAX_VAL};

/// Points per packet.
pub(super) const LANES: usize = 4;

/// Whether this CPU runs the walk's AVX-512 build (AVX-512F and VL, besides AVX2), where the
/// compiler has one (`octobatch_avx512`, from build.rs). Decided once per process.
fn avx512() -> bool {
    #[cfg(octobatch_avx512)]
    {
        static AVX512: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX512.get_or_init(|| {
            std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512vl")
        })
    }
    #[cfg(not(octobatch_avx512))]
    false
}

/// The per-scan constants of packets.
#[derive(Clone, Copy, Debug)]
pub(super) struct Packets {
    /// `(voxel border - origin)` per axis for a negative and a positive step, as the scalar
    /// walk computes it.
    border: [[f64; 2]; 3],
    resolution: f64,
    resolution_factor: f64,
    origin: Point3,
    /// The grid bit of the origin's cell, the grid's strides, first key and size.
    cell_origin: u64,
    strides: [i64; 3],
    box_min: [i32; 3],
    box_size: [u32; 3],
    /// The origin's key.
    key_origin: [i32; 3],
    maxrange: f64,
    /// Whether to run the walk's AVX-512 build (see [`Packets::cast`]).
    #[cfg_attr(not(octobatch_avx512), allow(dead_code))]
    avx512: bool,
}

/// Packets that [`Packets::cast`] sets up, one after the other, before it walks them: the
/// divisions and square roots of their setups then overlap, where a packet set up after the
/// walk before it (whose end the CPU mispredicts) waited for its own. That took 2-4 % off the
/// cast of the corridor scans (AMD Zen 3), most at 0.2 m, where rays are short.
pub(super) const BATCH: usize = 16;

/// What [`Packets::cast`] did with its points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Cast {
    /// Bit `i` set: point `i` was not plain, and the caller must cast it.
    pub left: u64,
    /// Rays cast (plain points).
    pub rays: u32,
    /// Free cells handed out, with duplicates.
    pub cells: u64,
}

impl Packets {
    /// Packets for the rays of `caster` into `grid`, or `None` when this CPU has no AVX2, when
    /// the scan needs the bounding-box walk or when the grid covers no box.
    pub fn new(caster: &Caster, grid: &DenseGrid) -> Option<Self> {
        let key_box = *grid.key_box()?;
        if caster.limit.is_some() || !super::avx2() {
            return None;
        }
        let resolution = caster.keys.resolution();
        let border = std::array::from_fn(|i| {
            let centre = caster.keys.key_to_coord(caster.key_origin.k[i]);
            [-1.0, 1.0].map(|step: f64| {
                (centre + (step * resolution * 0.5) as f32 as f64) - caster.origin[i] as f64
            })
        });
        Some(Self {
            border,
            resolution,
            resolution_factor: caster.keys.resolution_factor(),
            origin: caster.origin,
            cell_origin: {
                let [x, y, z] = caster.key_origin.k;
                key_box
                    .wrapped_index(x, y, z)
                    .expect("the key box holds the origin")
            },
            strides: key_box.strides(),
            box_min: key_box.min,
            box_size: key_box.size,
            key_origin: caster.key_origin.k.map(i32::from),
            maxrange: caster.maxrange,
            avx512: avx512(),
        })
    }

    /// Casts the plain rays among `points`, whole packets, [`BATCH`] of them at most: their
    /// free cells go to `free`, their end cells to `ends`. The other points are left to the
    /// caller.
    ///
    /// On a CPU with AVX-512 (F and VL) the same code runs as built for it, and the packets
    /// walk in pairs, in the eight lanes of 512-bit vectors whose masks live in mask registers
    /// ([`Packets::walk_pair`]): a step then takes about as many operations for eight lanes as
    /// for four. Against the AVX-512 build walking one packet at a time, that took 22 % off the
    /// cast of the corridor scans at 0.2 m, 23 % at 0.1 m and 7 % at 0.05 m (AMD Zen 5). Into a
    /// byte grid, two pairs then walk side by side, their steps interleaved
    /// ([`Packets::walk_two_pairs`]): a further 17 % off at 0.2 m and 18 % at 0.1 m (corridor,
    /// Zen 5). Into a bit grid that was 0 to 10 % slower (at 0.05 m), as the lanes of both pairs
    /// then update the same words one after the other, so there pairs walk one at a time. Every
    /// build does the very same operations on the lanes.
    pub fn cast(&self, points: &[Point3], free: &mut DenseGrid, ends: &mut impl EndCells) -> Cast {
        assert!(
            points.len() % LANES == 0 && points.len() <= BATCH * LANES,
            "{} points are not whole packets, {BATCH} at most",
            points.len()
        );
        #[cfg(octobatch_avx512)]
        if self.avx512 {
            // SAFETY: `new` made sure that this CPU has AVX2, BMI2, POPCNT, AVX-512F and VL.
            return unsafe { self.cast_avx512(points, free, ends) };
        }
        // SAFETY: `new` made sure that this CPU has AVX2, BMI2 and POPCNT.
        unsafe { self.cast_avx2(points, free, ends) }
    }

    #[cfg(octobatch_avx512)]
    #[target_feature(enable = "avx2,bmi2,popcnt,avx512f,avx512vl")]
    unsafe fn cast_avx512(
        &self,
        points: &[Point3],
        free: &mut DenseGrid,
        ends: &mut impl EndCells,
    ) -> Cast {
        self.cast_lanes::<true>(points, free, ends)
    }

    #[target_feature(enable = "avx2,bmi2,popcnt")]
    unsafe fn cast_avx2(
        &self,
        points: &[Point3],
        free: &mut DenseGrid,
        ends: &mut impl EndCells,
    ) -> Cast {
        self.cast_lanes::<false>(points, free, ends)
    }

    /// The cast, inlined into each build of [`Packets::cast`]: all packets set up, then each
    /// walked.
    #[inline(always)]
    unsafe fn cast_lanes<const WIDE: bool>(
        &self,
        points: &[Point3],
        free: &mut DenseGrid,
        ends: &mut impl EndCells,
    ) -> Cast {
        let mut ready = [const { std::mem::MaybeUninit::<Ready>::uninit() }; BATCH];
        let mut cast = Cast::default();
        let packets = points.len() / LANES;
        let mut account = |i: usize, packet: &Ready| {
            cast.left |= ((!packet.walkable & 0xF) as u64) << (i * LANES);
            cast.rays += packet.walkable.count_ones();
            cast.cells += packet.active.count_ones() as u64;
        };
        let mut i = 0;
        while i < packets {
            let p = &points[i * LANES..];
            match WIDE {
                // Two packets at a time in the AVX-512 build.
                #[cfg(octobatch_avx512)]
                true if i + 1 < packets => {
                    let pair =
                        self.set_up_pair(p[..2 * LANES].try_into().expect("two"), free, ends);
                    for (j, packet) in pair.into_iter().enumerate() {
                        account(i + j, ready[i + j].write(packet));
                    }
                    i += 2;
                }
                _ => {
                    let packet = self.set_up(p[..LANES].try_into().expect("a packet"), free, ends);
                    account(i, ready[i].write(packet));
                    i += 1;
                }
            }
        }
        let ready = &ready[..packets];
        // SAFETY: the loop above set up these packets (`MaybeUninit<Ready>` is laid out as
        // `Ready`).
        let ready = unsafe { &*(ready as *const [_] as *const [Ready]) };
        // (Loops, not closures, which would not be compiled for the CPU features.)
        match free.byte_marks() {
            Some(mut bytes) => cast.cells += self.walk_all::<WIDE, _>(ready, &mut bytes),
            None => {
                free.forget_units();
                cast.cells += self.walk_all::<WIDE, _>(ready, free)
            }
        }
        cast
    }

    /// Walks the `ready` packets into `free`, two at a time in the eight lanes of AVX-512
    /// where `WIDE` (the AVX-512 build), and two such pairs side by side where `free` is a byte
    /// grid ([`Marks::TWO_PAIRS`]), else one at a time; returns the cells marked, with
    /// duplicates.
    #[inline(always)]
    unsafe fn walk_all<const WIDE: bool, M: Marks>(&self, ready: &[Ready], free: &mut M) -> u64 {
        let mut cells = 0;
        let rest = match WIDE {
            #[cfg(octobatch_avx512)]
            true => {
                let mut quads = ready.chunks_exact(4);
                let mut pairs = match M::TWO_PAIRS {
                    true => {
                        for quad in &mut quads {
                            cells += self.walk_two_pairs(quad, free);
                        }
                        quads.remainder()
                    }
                    false => ready,
                }
                .chunks_exact(2);
                for pair in &mut pairs {
                    cells += self.walk_pair(&pair[0], &pair[1], free);
                }
                pairs.remainder()
            }
            _ => ready,
        };
        for packet in rest {
            cells += self.walk(packet, free);
        }
        cells
    }

    /// Sets up the walk of the plain rays among the four points `p`, whose end cells it adds to
    /// `ends`, and marks the origin's cell in `free` where one walks.
    #[inline(always)]
    unsafe fn set_up(
        &self,
        p: &[Point3; LANES],
        free: &mut DenseGrid,
        ends: &mut impl EndCells,
    ) -> Ready {
        let axis = |i: usize| _mm_set_ps(p[3][i], p[2][i], p[1][i], p[0][i]);
        let point = [axis(0), axis(1), axis(2)];

        // The end keys (OctoMap's coordToKeyChecked): floor(coordinate / resolution) within
        // [-32768, 32768); NaN and infinities fail the range test.
        let factor = _mm256_set1_pd(self.resolution_factor);
        let (low, high) = (
            _mm256_set1_pd(-TREE_MAX_VAL as f64),
            _mm256_set1_pd(TREE_MAX_VAL as f64),
        );
        let mut plain = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
        let mut end = _mm256_setzero_si256();
        let mut end_keys = [[0i32; LANES]; 3];
        let mut distance = _mm_setzero_si128();
        for (i, &c) in point.iter().enumerate() {
            let scaled = _mm256_floor_pd(_mm256_mul_pd(_mm256_cvtps_pd(c), factor));
            let inside = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GE_OQ>(scaled, low),
                _mm256_cmp_pd::<_CMP_LT_OQ>(scaled, high),
            );
            plain = _mm256_and_pd(plain, inside);
            // Outside the range the conversion gives garbage, which the mask discards.
            let key = _mm_add_epi32(_mm256_cvttpd_epi32(scaled), _mm_set1_epi32(TREE_MAX_VAL));
            _mm_storeu_si128(end_keys[i].as_mut_ptr().cast(), key);
            let apart = _mm_sub_epi32(key, _mm_set1_epi32(self.key_origin[i]));
            distance = _mm_add_epi32(distance, _mm_abs_epi32(apart));
            let offset = _mm_sub_epi32(key, _mm_set1_epi32(self.box_min[i]));
            // A ray reaches a cell beyond its end cell, so the end cell must lie that far
            // inside the grid.
            let in_grid = _mm_and_si128(
                _mm_cmpgt_epi32(offset, _mm_set1_epi32(MARGIN - 1)),
                _mm_cmplt_epi32(offset, _mm_set1_epi32(self.box_size[i] as i32 - MARGIN)),
            );
            plain = _mm256_and_pd(plain, _mm256_castsi256_pd(_mm256_cvtepi32_epi64(in_grid)));
            let bit = _mm256_mul_epi32(
                _mm256_cvtepi32_epi64(offset),
                _mm256_set1_epi64x(self.strides[i]),
            );
            end = _mm256_add_epi64(end, bit);
        }

        // Direction and length as octomath: f32 differences, an f32 sum of squares, an f64 root.
        let origin = self.origin;
        let mut direction = [0, 1, 2].map(|i| _mm_sub_ps(point[i], _mm_set1_ps(origin[i])));
        let squares = _mm_add_ps(
            _mm_add_ps(
                _mm_mul_ps(direction[0], direction[0]),
                _mm_mul_ps(direction[1], direction[1]),
            ),
            _mm_mul_ps(direction[2], direction[2]),
        );
        let norm = _mm256_sqrt_pd(_mm256_cvtps_pd(squares));
        if self.maxrange >= 0.0 {
            let within = _mm256_cmp_pd::<_CMP_LE_OQ>(norm, _mm256_set1_pd(self.maxrange));
            plain = _mm256_and_pd(plain, within);
        }
        let plain_bits = _mm256_movemask_pd(plain) as u32;
        let length = _mm256_cvtpd_ps(norm);
        let normal = _mm_and_ps(
            _mm_cmp_ps::<_CMP_GT_OQ>(length, _mm_setzero_ps()),
            _mm_cmp_ps::<_CMP_LT_OQ>(length, _mm_set1_ps(f32::INFINITY)),
        );
        let walkable = plain_bits & _mm_movemask_ps(normal) as u32;
        let at_origin = _mm256_cmpeq_epi64(end, _mm256_set1_epi64x(self.cell_origin as i64));
        let active = walkable & !(_mm256_movemask_pd(_mm256_castsi256_pd(at_origin)) as u32);

        // tMax and tDelta per axis; f64::MAX on an axis without a step.
        let mut t = [_mm256_setzero_pd(); 3];
        let mut delta = [_mm256_setzero_pd(); 3];
        let mut step = [_mm256_setzero_si256(); 3];
        let resolution = _mm256_set1_pd(self.resolution);
        let none = _mm256_set1_pd(f64::MAX);
        let sign = _mm256_set1_pd(-0.0);
        for i in 0..3 {
            direction[i] = _mm_div_ps(direction[i], length);
            let d = _mm256_cvtps_pd(direction[i]);
            let positive = _mm256_cmp_pd::<_CMP_GT_OQ>(d, _mm256_setzero_pd());
            let negative = _mm256_cmp_pd::<_CMP_LT_OQ>(d, _mm256_setzero_pd());
            let moves = _mm256_or_pd(positive, negative);
            let border = _mm256_blendv_pd(
                _mm256_set1_pd(self.border[i][0]),
                _mm256_set1_pd(self.border[i][1]),
                positive,
            );
            t[i] = _mm256_blendv_pd(none, _mm256_div_pd(border, d), moves);
            let magnitude = _mm256_andnot_pd(sign, d);
            delta[i] = _mm256_blendv_pd(none, _mm256_div_pd(resolution, magnitude), moves);
            step[i] = _mm256_or_si256(
                _mm256_and_si256(
                    _mm256_castpd_si256(positive),
                    _mm256_set1_epi64x(self.strides[i]),
                ),
                _mm256_and_si256(
                    _mm256_castpd_si256(negative),
                    _mm256_set1_epi64x(-self.strides[i]),
                ),
            );
        }

        // The end cells of the plain rays are occupied.
        let mut end_bits = [0u64; LANES];
        _mm256_storeu_si256(end_bits.as_mut_ptr().cast(), end);
        let mut lanes = walkable;
        while lanes != 0 {
            let lane = lanes.trailing_zeros() as usize;
            ends.add(end_bits[lane], end_keys.map(|keys| keys[lane] as u16));
            lanes &= lanes - 1;
        }
        if active != 0 {
            free.set(self.cell_origin);
        }
        let mut distances = [0u32; LANES];
        _mm_storeu_si128(distances.as_mut_ptr().cast(), distance);
        let steps = (0..LANES)
            .map(|l| distances[l] & 0u32.wrapping_sub(active >> l & 1))
            .fold(0, u32::max);
        Ready {
            t,
            delta,
            step,
            end,
            length: _mm256_cvtps_pd(length),
            walkable,
            active,
            steps,
        }
    }

    /// [`Packets::set_up`] of the two packets of the eight points `p`, side by side in the
    /// lanes of AVX-512: the same operations on eight lanes, about half the instructions.
    #[cfg(octobatch_avx512)]
    #[clippy::msrv = "1.89"]
    #[inline(always)]
    unsafe fn set_up_pair(
        &self,
        p: &[Point3; 2 * LANES],
        free: &mut DenseGrid,
        ends: &mut impl EndCells,
    ) -> [Ready; 2] {
        // (No intrinsics in closures, which are not compiled for the caller's CPU features.)
        let coords: [[f32; 2 * LANES]; 3] = std::array::from_fn(|i| p.map(|p| p[i]));
        let mut point = [_mm256_setzero_ps(); 3];
        for i in 0..3 {
            point[i] = _mm256_loadu_ps(coords[i].as_ptr());
        }
        let i32s = _mm256_set1_epi32;

        // The end keys, as in `set_up`.
        let factor = _mm512_set1_pd(self.resolution_factor);
        let (low, high) = (
            _mm512_set1_pd(-TREE_MAX_VAL as f64),
            _mm512_set1_pd(TREE_MAX_VAL as f64),
        );
        let mut plain: __mmask8 = 0xFF;
        let mut end = _mm512_setzero_si512();
        let mut end_keys = [[0i32; 2 * LANES]; 3];
        let mut distance = _mm256_setzero_si256();
        for (i, &c) in point.iter().enumerate() {
            const FLOOR: i32 = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;
            let scaled = _mm512_roundscale_pd::<FLOOR>(_mm512_mul_pd(_mm512_cvtps_pd(c), factor));
            plain &= _mm512_cmp_pd_mask::<_CMP_GE_OQ>(scaled, low)
                & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(scaled, high);
            let key = _mm256_add_epi32(_mm512_cvttpd_epi32(scaled), i32s(TREE_MAX_VAL));
            _mm256_storeu_si256(end_keys[i].as_mut_ptr().cast(), key);
            let apart = _mm256_sub_epi32(key, i32s(self.key_origin[i]));
            distance = _mm256_add_epi32(distance, _mm256_abs_epi32(apart));
            let offset = _mm256_sub_epi32(key, i32s(self.box_min[i]));
            let in_grid = _mm256_and_si256(
                _mm256_cmpgt_epi32(offset, i32s(MARGIN - 1)),
                _mm256_cmpgt_epi32(i32s(self.box_size[i] as i32 - MARGIN), offset),
            );
            plain &= _mm256_movemask_ps(_mm256_castsi256_ps(in_grid)) as __mmask8;
            let bit = _mm512_mul_epi32(
                _mm512_cvtepi32_epi64(offset),
                _mm512_set1_epi64(self.strides[i]),
            );
            end = _mm512_add_epi64(end, bit);
        }

        // Direction and length, as in `set_up`.
        let origin = self.origin;
        let mut direction = point;
        for i in 0..3 {
            direction[i] = _mm256_sub_ps(point[i], _mm256_set1_ps(origin[i]));
        }
        let squares = _mm256_add_ps(
            _mm256_add_ps(
                _mm256_mul_ps(direction[0], direction[0]),
                _mm256_mul_ps(direction[1], direction[1]),
            ),
            _mm256_mul_ps(direction[2], direction[2]),
        );
        let norm = _mm512_sqrt_pd(_mm512_cvtps_pd(squares));
        if self.maxrange >= 0.0 {
            plain &= _mm512_cmp_pd_mask::<_CMP_LE_OQ>(norm, _mm512_set1_pd(self.maxrange));
        }
        let length = _mm512_cvtpd_ps(norm);
        let normal = _mm256_cmp_ps_mask::<_CMP_GT_OQ>(length, _mm256_setzero_ps())
            & _mm256_cmp_ps_mask::<_CMP_LT_OQ>(length, _mm256_set1_ps(f32::INFINITY));
        let walkable = plain & normal;
        let at_origin = _mm512_cmpeq_epi64_mask(end, _mm512_set1_epi64(self.cell_origin as i64));
        let active = walkable & !at_origin;

        // tMax, tDelta and steps, as in `set_up`.
        let mut t = [_mm512_setzero_pd(); 3];
        let mut delta = [_mm512_setzero_pd(); 3];
        let mut step = [_mm512_setzero_si512(); 3];
        let (zero, none) = (_mm512_setzero_pd(), _mm512_set1_pd(f64::MAX));
        let resolution = _mm512_set1_pd(self.resolution);
        for i in 0..3 {
            direction[i] = _mm256_div_ps(direction[i], length);
            let d = _mm512_cvtps_pd(direction[i]);
            let positive = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d, zero);
            let negative = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d, zero);
            let moves = positive | negative;
            let border = _mm512_mask_blend_pd(
                positive,
                _mm512_set1_pd(self.border[i][0]),
                _mm512_set1_pd(self.border[i][1]),
            );
            t[i] = _mm512_mask_blend_pd(moves, none, _mm512_div_pd(border, d));
            let magnitude = _mm512_abs_pd(d);
            delta[i] = _mm512_mask_blend_pd(moves, none, _mm512_div_pd(resolution, magnitude));
            let stride = self.strides[i];
            step[i] = _mm512_mask_blend_epi64(
                positive,
                _mm512_maskz_mov_epi64(negative, _mm512_set1_epi64(-stride)),
                _mm512_set1_epi64(stride),
            );
        }

        // The end cells of the plain rays are occupied.
        let mut end_bits = [0u64; 2 * LANES];
        _mm512_storeu_si512(end_bits.as_mut_ptr().cast(), end);
        let mut lanes = walkable as u32;
        while lanes != 0 {
            let lane = lanes.trailing_zeros() as usize;
            ends.add(end_bits[lane], end_keys.map(|keys| keys[lane] as u16));
            lanes &= lanes - 1;
        }
        if active != 0 {
            free.set(self.cell_origin);
        }
        let mut distances = [0u32; 2 * LANES];
        _mm256_storeu_si256(distances.as_mut_ptr().cast(), distance);
        let steps = |packet: usize| {
            (packet * LANES..(packet + 1) * LANES)
                .map(|l| distances[l] & 0u32.wrapping_sub(active as u32 >> l & 1))
                .fold(0, u32::max)
        };
        let length = _mm512_cvtps_pd(length);
        // The packets' halves of the lanes: the low and the high four.
        macro_rules! low {
            (pd $v:expr) => {
                _mm512_castpd512_pd256($v)
            };
            (epi $v:expr) => {
                _mm512_castsi512_si256($v)
            };
        }
        macro_rules! high {
            (pd $v:expr) => {
                _mm512_extractf64x4_pd::<1>($v)
            };
            (epi $v:expr) => {
                _mm512_extracti64x4_epi64::<1>($v)
            };
        }
        macro_rules! half {
            ($packet:literal, $lanes:ident) => {
                Ready {
                    t: [$lanes!(pd t[0]), $lanes!(pd t[1]), $lanes!(pd t[2])],
                    delta: [$lanes!(pd delta[0]), $lanes!(pd delta[1]), $lanes!(pd delta[2])],
                    step: [$lanes!(epi step[0]), $lanes!(epi step[1]), $lanes!(epi step[2])],
                    end: $lanes!(epi end),
                    length: $lanes!(pd length),
                    walkable: (walkable as u32 >> ($packet * LANES)) & 0xF,
                    active: (active as u32 >> ($packet * LANES)) & 0xF,
                    steps: steps($packet),
                }
            };
        }
        [half!(0, low), half!(1, high)]
    }

    /// Walks the rays of `packet`, every lane along its axis of the smallest tMax until its ray
    /// ends, marking their cells in `free`; returns the cells it marked, with duplicates.
    #[inline(always)]
    unsafe fn walk(&self, packet: &Ready, free: &mut impl Marks) -> u64 {
        let Ready {
            t: [mut t0, mut t1, mut t2],
            delta: [d0, d1, d2],
            step: [s0, s1, s2],
            end,
            length,
            mut active,
            steps,
            ..
        } = *packet;
        let mut key = _mm256_set1_epi64x(self.cell_origin as i64);
        let mut cells = 0;
        let mut masks = axis_masks(t0, t1, t2);
        // The lanes still walking. A lane that has stopped (or never walked: the origin's cell)
        // keeps its last free cell and sets it again, which is set already, so that every step
        // sets all lanes without a test per lane.
        let lane_bits = _mm256_set_epi64x(8, 4, 2, 1);
        let mut alive = _mm256_cmpeq_epi64(
            _mm256_and_si256(_mm256_set1_epi64x(active as i64), lane_bits),
            lane_bits,
        );
        // The packet takes as many steps as its farthest lane's key distance, then one at a
        // time while a lane that missed its end cell by rounding walks on. The count ends the
        // first loop before the walk's last step has finished, so the CPU finds the loop's end
        // (which it mispredicts) early and goes on to the next packet. Against one loop until
        // `active` is empty, on the corridor scans (AMD Zen 5), the cast took 7 % less time at
        // 0.2 m and 3 % at 0.1 m in the AVX2 build, 9 % at both in the AVX-512 build. The step
        // is a macro, as one loop with both exits made the compiler shuffle the AVX2 build's
        // registers (28 % slower).
        macro_rules! step {
            () => {
                let [m0, m1, not2] = masks;
                t0 = _mm256_add_pd(t0, _mm256_and_pd(m0, d0));
                t1 = _mm256_add_pd(t1, _mm256_and_pd(m1, d1));
                t2 = _mm256_add_pd(t2, _mm256_andnot_pd(not2, d2));
                let moved = _mm256_blendv_pd(
                    _mm256_blendv_pd(_mm256_castsi256_pd(s2), _mm256_castsi256_pd(s1), m1),
                    _mm256_castsi256_pd(s0),
                    m0,
                );
                let next = _mm256_add_epi64(key, _mm256_castpd_si256(moved));
                let at_end = _mm256_castsi256_pd(_mm256_cmpeq_epi64(next, end));
                masks = axis_masks(t0, t1, t2);
                let t_min = _mm256_min_pd(_mm256_min_pd(t0, t1), t2);
                let beyond = _mm256_cmp_pd::<_CMP_GT_OQ>(t_min, length);
                let stop = _mm256_castpd_si256(_mm256_or_pd(at_end, beyond));
                alive = _mm256_andnot_si256(stop, alive);
                active &= _mm256_movemask_pd(_mm256_castsi256_pd(alive)) as u32;
                key = _mm256_blendv_epi8(key, next, alive);
                // The cells' bits, taken out of the lanes one by one and marked with the scalar
                // ports: a fifth less time at 0.05 m than finding the words and bits in the lanes
                // and reading both back from memory (AMD Zen 3), as there are fewer loads.
                free.set(_mm256_extract_epi64::<0>(key) as u64);
                free.set(_mm256_extract_epi64::<1>(key) as u64);
                free.set(_mm256_extract_epi64::<2>(key) as u64);
                free.set(_mm256_extract_epi64::<3>(key) as u64);
                // (`active` holds the lanes that walked this step.)
                cells += active.count_ones() as u64;
            };
        }
        for _ in 0..steps {
            step!();
        }
        while active != 0 {
            step!();
        }
        cells
    }

    /// Walks the rays of packets `a` and `b` as [`Packets::walk`] does, side by side in the
    /// eight `f64` lanes of AVX-512 ([`Pair`]); both take the larger of their counted steps,
    /// then one at a time while a lane walks on.
    ///
    /// (The cfg `octobatch_avx512` is set only where the compiler has AVX-512, from Rust 1.89.)
    #[cfg(octobatch_avx512)]
    #[clippy::msrv = "1.89"]
    #[inline]
    #[target_feature(enable = "avx2,bmi2,popcnt,avx512f,avx512vl")]
    unsafe fn walk_pair(&self, a: &Ready, b: &Ready, free: &mut impl Marks) -> u64 {
        let mut pair = Pair::new(self.cell_origin, a, b);
        pair.finish(free);
        pair.cells
    }

    /// Walks two pairs of packets (`p[0]` with `p[1]`, `p[2]` with `p[3]`) as
    /// [`Packets::walk_pair`] does, their steps interleaved while both have counted steps left,
    /// then each on its own. A step's chain of dependences (the tMax, their comparisons, the
    /// masked additions) is longer than its operations take to issue, so two independent chains
    /// side by side take about the time of one.
    #[cfg(octobatch_avx512)]
    #[clippy::msrv = "1.89"]
    #[inline]
    #[target_feature(enable = "avx2,bmi2,popcnt,avx512f,avx512vl")]
    unsafe fn walk_two_pairs(&self, p: &[Ready], free: &mut impl Marks) -> u64 {
        let mut a = Pair::new(self.cell_origin, &p[0], &p[1]);
        let mut b = Pair::new(self.cell_origin, &p[2], &p[3]);
        let common = a.steps.min(b.steps);
        for _ in 0..common {
            a.step(free);
            b.step(free);
        }
        a.steps -= common;
        b.steps -= common;
        a.finish(free);
        b.finish(free);
        a.cells + b.cells
    }
}

/// Two packets walking side by side in the eight `f64` lanes of AVX-512 (the first in the low
/// four): the axis masks, the stop and the alive lanes are mask registers, and a lane steps by
/// a masked addition.
#[cfg(octobatch_avx512)]
#[clippy::msrv = "1.89"]
struct Pair {
    /// Per axis: the lanes' tMax, tDelta and the bit offset of a step.
    t: [__m512d; 3],
    delta: [__m512d; 3],
    step: [__m512i; 3],
    /// The grid bit of the lanes' end cells and of their current cells.
    end: __m512i,
    key: __m512i,
    /// The lanes' ray lengths.
    length: __m512d,
    /// The lanes still walking.
    alive: __mmask8,
    /// The counted steps left.
    steps: u32,
    /// The cells marked, with duplicates.
    cells: u64,
    /// The current cells' bits, for reading them back one by one.
    bits: Bits,
}

#[cfg(octobatch_avx512)]
#[clippy::msrv = "1.89"]
impl Pair {
    /// Packets `a` and `b` at the cell `origin` (a grid bit), with the larger of their counted
    /// steps.
    #[inline(always)]
    unsafe fn new(origin: u64, a: &Ready, b: &Ready) -> Self {
        let pd = |x: __m256d, y: __m256d| _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(x), y);
        let epi = |x: __m256i, y: __m256i| _mm512_inserti64x4::<1>(_mm512_castsi256_si512(x), y);
        Self {
            t: [0, 1, 2].map(|i| pd(a.t[i], b.t[i])),
            delta: [0, 1, 2].map(|i| pd(a.delta[i], b.delta[i])),
            step: [0, 1, 2].map(|i| epi(a.step[i], b.step[i])),
            end: epi(a.end, b.end),
            key: _mm512_set1_epi64(origin as i64),
            length: pd(a.length, b.length),
            alive: (a.active | b.active << LANES) as u8,
            steps: a.steps.max(b.steps),
            cells: 0,
            bits: Bits([0; 2 * LANES]),
        }
    }

    /// One step of every alive lane, marking the cells in `free`.
    #[inline(always)]
    unsafe fn step(&mut self, free: &mut impl Marks) {
        let [t0, t1, t2] = self.t;
        // The masks of the lanes that step along axis 0, along axis 1 and along axis 2, as
        // [`axis_masks`], each a comparison under the mask of another, so that they stay in
        // mask registers: axis 0 where t0 < t1 and t0 < t2, axis 1 where not t0 < t1 and
        // t1 < t2, axis 2 where neither t0 < t2 nor t1 < t2 (`_CMP_NLT_UQ` is the negation of
        // `_CMP_LT_OQ`, NaN included, so the lanes step as in `walk`).
        let t0_lt_t1 = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(t0, t1);
        let t0_ge_t1 = _mm512_cmp_pd_mask::<_CMP_NLT_UQ>(t0, t1);
        let t0_ge_t2 = _mm512_cmp_pd_mask::<_CMP_NLT_UQ>(t0, t2);
        let m0 = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(t0_lt_t1, t0, t2);
        let m1 = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(t0_ge_t1, t1, t2);
        let m2 = _mm512_mask_cmp_pd_mask::<_CMP_NLT_UQ>(t0_ge_t2, t1, t2);
        let [d0, d1, d2] = self.delta;
        let [s0, s1, s2] = self.step;
        let t = [
            _mm512_mask_add_pd(t0, m0, t0, d0),
            _mm512_mask_add_pd(t1, m1, t1, d1),
            _mm512_mask_add_pd(t2, m2, t2, d2),
        ];
        self.t = t;
        let moved = _mm512_mask_blend_epi64(m0, _mm512_mask_blend_epi64(m1, s2, s1), s0);
        let next = _mm512_add_epi64(self.key, moved);
        let t_min = _mm512_min_pd(_mm512_min_pd(t[0], t[1]), t[2]);
        // The lanes that walk on: not at the end cell, and not beyond the ray's end.
        let alive = _mm512_mask_cmpneq_epi64_mask(self.alive, next, self.end);
        let alive = _mm512_mask_cmp_pd_mask::<_CMP_NGT_UQ>(alive, t_min, self.length);
        self.alive = alive;
        self.key = _mm512_mask_mov_epi64(self.key, alive, next);
        // The cells' bits, stored and read back one by one (fewer operations than taking them
        // out of the lanes).
        _mm512_store_si512(self.bits.0.as_mut_ptr().cast(), self.key);
        for bit in &self.bits.0 {
            free.set(std::ptr::read_volatile(bit));
        }
        self.cells += alive.count_ones() as u64;
    }

    /// The counted steps left, then one at a time while a lane walks on.
    #[inline(always)]
    unsafe fn finish(&mut self, free: &mut impl Marks) {
        for _ in 0..self.steps {
            self.step(free);
        }
        while self.alive != 0 {
            self.step(free);
        }
    }
}

/// The eight lanes' grid bits, aligned for one store.
#[cfg(octobatch_avx512)]
#[repr(align(64))]
struct Bits([u64; 2 * LANES]);

/// Where the packets put the end cells of their rays: a grid of the scan's box, for a compact
/// box (see [`super::grid::KeyBox::compact`]), which took 7 % off inserting the corridor scans
/// at 0.2 m and 3 % at 0.1 m (AMD Zen 3), or a brick set, one key at a time.
pub(super) trait EndCells {
    /// Adds the end cell at grid bit `bit`, of key `key`.
    fn add(&mut self, bit: u64, key: [u16; 3]);
}

impl EndCells for DenseGrid {
    #[inline(always)]
    fn add(&mut self, bit: u64, _: [u16; 3]) {
        self.set(bit);
    }
}

impl EndCells for BrickWriter<'_> {
    #[inline(always)]
    fn add(&mut self, _: u64, [x, y, z]: [u16; 3]) {
        self.insert(x, y, z);
    }
}

/// Where a walk marks the cells at grid bits: the grid's words or, where it has them, its bytes.
trait Marks {
    /// Whether pairs of packets walk two at a time ([`Packets::walk_two_pairs`]).
    const TWO_PAIRS: bool;
    /// Marks the cell at bit `index`.
    fn set(&mut self, index: u64);
}

impl Marks for DenseGrid {
    const TWO_PAIRS: bool = false;
    #[inline(always)]
    fn set(&mut self, index: u64) {
        DenseGrid::set_words(self, index);
    }
}

impl Marks for ByteMarks<'_> {
    const TWO_PAIRS: bool = true;
    #[inline(always)]
    fn set(&mut self, index: u64) {
        ByteMarks::set(self, index)
    }
}

/// A packet set up for its walk (see [`Packets::cast`]).
#[derive(Clone, Copy)]
struct Ready {
    /// Per axis: the lanes' tMax, tDelta and the bit offset of a step.
    t: [__m256d; 3],
    delta: [__m256d; 3],
    step: [__m256i; 3],
    /// The grid bit of the lanes' end cells.
    end: __m256i,
    /// The lanes' ray lengths.
    length: __m256d,
    /// Bit `l` set: lane `l`'s point is plain (its end cell is occupied).
    walkable: u32,
    /// Bit `l` set: lane `l` walks (a plain ray that leaves the origin's cell).
    active: u32,
    /// The longest key distance (L1) of the walking lanes' ends from the origin's cell.
    steps: u32,
}

/// The masks of where each lane steps along axis 0, along axis 1 and not along axis 2 next,
/// from the lanes' tMax: the scalar walk's `argmin`, its three comparisons side by side, so that
/// the masks take two operations after the tMax (the chain from one step's tMax to the next
/// one's is the walk's latency). None of the tMax is NaN.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn axis_masks(t0: __m256d, t1: __m256d, t2: __m256d) -> [__m256d; 3] {
    let t0_lt_t1 = _mm256_cmp_pd::<_CMP_LT_OQ>(t0, t1);
    let t0_lt_t2 = _mm256_cmp_pd::<_CMP_LT_OQ>(t0, t2);
    let t1_lt_t2 = _mm256_cmp_pd::<_CMP_LT_OQ>(t1, t2);
    // Axis 0 where t0 < t1 and t0 < t2; axis 1 where t1 <= t0 and t1 < t2; else axis 2, which
    // (the comparisons being consistent) is where t2 <= t0 and t2 <= t1.
    [
        _mm256_and_pd(t0_lt_t1, t0_lt_t2),
        _mm256_andnot_pd(t0_lt_t1, t1_lt_t2),
        _mm256_or_pd(t0_lt_t2, t1_lt_t2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::bricks::BrickSet;
    use crate::batch::grid::KeyBox;
    use crate::key::KeyMath;
    use crate::ray::{compute_ray_keys, norm, sub};

    /// Cells of the test grids on each side of the origin's cell, about.
    const REACH: i32 = 40;

    /// A caster from `origin` (no bounding box) and a key box of about [`REACH`] cells around
    /// the origin's cell.
    fn setup(resolution: f64, origin: Point3, maxrange: f64) -> (Caster, KeyBox) {
        let keys = KeyMath::new(resolution).unwrap();
        let key_origin = keys.point_to_key_checked(origin).unwrap();
        let min = key_origin.k.map(|k| (k as i32 - REACH).div_euclid(8) * 8);
        let key_box = KeyBox {
            min,
            size: [128, 88, 88],
            compact: true,
        };
        let caster = Caster {
            keys,
            origin,
            key_origin,
            maxrange,
            limit: None,
        };
        (caster, key_box)
    }

    /// Whether the packets walk the ray of `p`: a finite end inside the key range, within
    /// `maxrange`, with its cell [`MARGIN`] cells inside the box, and a direction whose `f32`
    /// length is finite and positive.
    fn plain(caster: &Caster, key_box: &KeyBox, p: Point3) -> bool {
        let Some(end) = caster.keys.point_to_key_checked(p) else {
            return false;
        };
        let length = norm(sub(p, caster.origin));
        let in_grid = (0..3).all(|i| {
            let offset = end.k[i] as i32 - key_box.min[i];
            (MARGIN..key_box.size[i] as i32 - MARGIN).contains(&offset)
        });
        (caster.maxrange < 0.0 || length <= caster.maxrange)
            && in_grid
            && length as f32 > 0.0
            && (length as f32).is_finite()
    }

    /// Casts `points` in batches of 1 to [`BATCH`] packets and checks each batch against the
    /// scalar walk: the points left to the caller are those that are not plain, and the grid
    /// holds the cells of `compute_ray_keys` of the others, counted once per ray, their end
    /// cells occupied. Does so with the AVX2 build of the walk and, where the CPU has AVX-512,
    /// with that one, each into a grid of the compact `key_box`, which marks its bytes and
    /// its end cells in a grid, and into one of a box that is not compact, which marks its bits
    /// and adds its end cells to a brick set. Returns the rays the packets walked into the
    /// first.
    fn check(caster: &Caster, key_box: KeyBox, points: &[Point3]) -> u32 {
        let wide = KeyBox {
            min: key_box.min,
            size: [256, 96, 96],
            compact: false,
        };
        let mut walked = Vec::new();
        for key_box in [key_box, wide] {
            let mut grid = DenseGrid::default();
            grid.reset(Some(key_box));
            assert_eq!(grid.byte_marks().is_some(), key_box != wide, "{key_box:?}");
            let packets = Packets::new(caster, &grid).expect("packets on an AVX2 CPU");
            let builds = [false, true].into_iter().filter(|&b| !b || avx512());
            let rays: Vec<u32> = builds
                .map(|avx512| check_build(caster, key_box, points, Packets { avx512, ..packets }))
                .collect();
            assert!(rays.windows(2).all(|w| w[0] == w[1]), "{rays:?}");
            walked.push(rays[0]);
        }
        walked[0]
    }

    /// [`check`] with `packets`, into a grid of `key_box`.
    fn check_build(caster: &Caster, key_box: KeyBox, points: &[Point3], packets: Packets) -> u32 {
        let (mut grid, mut walked) = (DenseGrid::default(), 0);
        let mut ray = Vec::new();
        let whole = &points[..points.len() / LANES * LANES];
        let mut rest = whole;
        for size in (1..=BATCH).cycle() {
            if rest.is_empty() {
                break;
            }
            let (batch, after) = rest.split_at((size * LANES).min(rest.len()));
            rest = after;
            grid.reset(Some(key_box));
            let mut occupied = BrickSet::new();
            let cast = if key_box.compact {
                let mut end_grid = DenseGrid::default();
                end_grid.reset(Some(key_box));
                let cast = packets.cast(batch, &mut grid, &mut end_grid);
                end_grid.or_into(&mut occupied);
                cast
            } else {
                packets.cast(batch, &mut grid, &mut BrickWriter::new(&mut occupied))
            };
            grid.fold_bytes();
            let (mut free, mut ends, mut cells) = (BrickSet::new(), BrickSet::new(), 0);
            for (i, &p) in batch.iter().enumerate() {
                let is_plain = plain(caster, &key_box, p);
                assert_eq!(cast.left & (1 << i) == 0, is_plain, "point {i}: {p:?}");
                if is_plain {
                    compute_ray_keys(&caster.keys, caster.origin, p, &mut ray).unwrap();
                    ray.iter().for_each(|&k| free.insert(k));
                    ends.insert(caster.keys.point_to_key(p));
                    cells += ray.len() as u64;
                }
            }
            let mut marked = BrickSet::new();
            grid.or_into(&mut marked);
            assert_eq!(marked.sorted_keys(), free.sorted_keys(), "{batch:?}");
            assert_eq!(occupied.sorted_keys(), ends.sorted_keys(), "{batch:?}");
            let rays = batch.len() as u32 - cast.left.count_ones();
            assert_eq!((cast.rays, cast.cells), (rays, cells));
            walked += cast.rays;
        }
        walked
    }

    /// Points around `origin`: random ones up to `scale` away (some on cell borders), rays
    /// along each axis both ways, diagonal rays, zero-length rays, rays within the origin's cell, and rays
    /// ending near and beyond the box's edges or not finite; in an order that puts rays of
    /// different lengths and kinds in one packet.
    fn points(caster: &Caster, key_box: &KeyBox, scale: f32) -> Vec<Point3> {
        let mut rng = crate::testing::Rng(0x2545_F491_4F6C_DD1D);
        let mut next = move || rng.signed();
        let (origin, res) = (caster.origin, caster.keys.resolution() as f32);
        let mut out = Vec::new();
        for i in 0..64 {
            let mut p = [0, 1, 2].map(|a| origin[a] + next() * scale);
            if i % 4 == 0 {
                p = p.map(|c| (c / res).round() * res);
            }
            out.push(p);
        }
        for axis in 0..3 {
            for length in [scale, -scale, 0.5 * res, 3.0 * res] {
                let mut p = origin;
                p[axis] += length;
                out.push(p);
            }
        }
        // Diagonals, whose steps tie between axes where the origin is a cell's centre.
        for signs in [
            [1.0, 1.0, 0.0],
            [0.0, -1.0, 1.0],
            [-1.0, 0.0, -1.0],
            [1.0, -1.0, 1.0],
        ] {
            out.push([0, 1, 2].map(|a| origin[a] + signs[a] * 0.7 * scale));
        }
        out.extend([
            origin,
            origin,
            [origin[0] + 0.2 * res, origin[1], origin[2]],
        ]);
        out.extend([[f32::NAN, 0.0, 0.0], [origin[0], f32::INFINITY, origin[2]]]);
        // End cells at the box's edges, from 3 cells inside to 1 outside, along each axis.
        for axis in 0..3 {
            for inside in -1..=3 {
                for high in [false, true] {
                    let mut p = origin;
                    let edge = match high {
                        false => key_box.min[axis] + inside,
                        true => key_box.min[axis] + key_box.size[axis] as i32 - 1 - inside,
                    };
                    p[axis] = caster.keys.key_to_coord(edge as u16) as f32;
                    out.push(p);
                }
            }
        }
        out.resize(out.len().next_multiple_of(LANES), origin);
        // Interleave the kinds of rays.
        let stride = 7;
        (0..stride)
            .flat_map(|s| {
                out.iter()
                    .skip(s)
                    .step_by(stride)
                    .copied()
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    #[test]
    fn packets_walk_the_cells_of_compute_ray_keys() {
        if !crate::batch::avx2() {
            return;
        }
        let origins = [(0.1, [0.03, -0.21, 1.0]), (0.2, [0.1; 3]), (1.0, [2.5; 3])];
        for (resolution, origin) in origins {
            // Some of the random rays reach beyond maxrange, and the box's edges are beyond it.
            for maxrange in [-1.0, 25.0 * resolution] {
                let (caster, key_box) = setup(resolution, origin, maxrange);
                let scale = 20.0 * resolution as f32;
                let walked = check(&caster, key_box, &points(&caster, &key_box, scale));
                assert!(walked > 40, "res {resolution}: {walked} rays walked");
            }
        }
    }

    #[test]
    fn packets_walk_rays_that_miss_their_end_cell() {
        if !crate::batch::avx2() {
            return;
        }
        // Rays to cell corners, some of which pass their end cell by rounding and take more
        // steps than their key distance: each fills a packet, so that its lanes walk on after
        // the counted steps.
        let mut rng = crate::testing::Rng(0x9E37_79B9_7F4A_7C15);
        let mut ray = Vec::new();
        for (resolution, origin) in [(0.1, [0.03, -0.21, 1.0]), (1.0, [2.5; 3])] {
            let (caster, key_box) = setup(resolution, origin, -1.0);
            let res = resolution as f32;
            let mut points = Vec::new();
            while points.len() < 8 * LANES {
                let p = [0, 1, 2]
                    .map(|a| ((origin[a] + rng.signed() * 20.0 * res) / res).round() * res);
                compute_ray_keys(&caster.keys, origin, p, &mut ray).unwrap();
                // (The workload of a ray within reach is its key distance.)
                if ray.len() as u32 > caster.workload(p) {
                    points.extend([p; LANES]);
                }
            }
            assert_eq!(check(&caster, key_box, &points), 8 * LANES as u32);
        }
    }

    #[test]
    fn packets_need_a_grid_and_no_bounding_box() {
        if !crate::batch::avx2() {
            return;
        }
        let (mut caster, key_box) = setup(0.1, [0.0; 3], -1.0);
        let mut grid = DenseGrid::default();
        assert!(Packets::new(&caster, &grid).is_none(), "no box");
        grid.reset(Some(key_box));
        assert!(Packets::new(&caster, &grid).is_some());
        let key = caster.key_origin;
        caster.limit = Some(crate::batch::cast::BoxLimit {
            min: [-1.0; 3],
            max: [1.0; 3],
            key_min: key,
            key_max: key,
        });
        assert!(Packets::new(&caster, &grid).is_none(), "a bounding box");
    }

    #[test]
    fn packets_at_the_key_range_edge_wrap_as_the_scalar_walk() {
        if !crate::batch::avx2() {
            return;
        }
        // The box reaches below key 0 along x and above 65535 along y.
        let origin = [-32766.5, 32765.5, 0.5];
        let (caster, key_box) = setup(1.0, origin, -1.0);
        assert!(key_box.min[0] < 0 && key_box.min[1] + key_box.size[1] as i32 > 65536);
        let mut points = points(&caster, &key_box, 30.0);
        // Rays past the range's edge have no end key and are left to the caller.
        points.retain(|p| p[0] > -32768.0 && p[1] < 32768.0);
        points.truncate(points.len() / LANES * LANES);
        assert!(check(&caster, key_box, &points) > 20);
    }
}

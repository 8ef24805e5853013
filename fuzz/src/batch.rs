//! `compute_update`: every method and thread count against the serial reference.

use std::cell::RefCell;
use std::collections::HashMap;

use octobatch::{Batch, BoundingBox, Method, Options, Point3, Pose, Scan, UpdateParams, Updater};

use crate::input::{encode_coordinate, Input};

/// The resolutions a scan is batched at (the first byte picks one).
pub const RESOLUTIONS: [f64; 8] = [0.1, 0.05, 0.2, 0.6, 1.0, 0.25, 0.013, 3.3];

/// The most points of one scan.
pub const MAX_POINTS: usize = 96;

/// Coordinates are decoded within this many cells of zero (special values aside).
pub const CELLS: f32 = 32.0;

/// The most cells all rays of a scan may cross (estimated from their key distances); points
/// beyond are dropped, so that one execution stays short whatever the coordinates.
const CELL_BUDGET: f64 = 12_000.0;

/// The thread counts every method runs with.
const THREADS: [usize; 3] = [1, 2, 3];

/// A scan decoded from fuzz bytes.
#[derive(Clone, Debug)]
pub struct Case {
    /// Index into [`RESOLUTIONS`].
    pub resolution: usize,
    /// `Options::strict`.
    pub strict: bool,
    /// The per-scan parameters.
    pub params: UpdateParams,
    /// The sensor origin.
    pub origin: Point3,
    /// The frame pose, if any.
    pub frame: Option<Pose>,
    /// The points.
    pub points: Vec<Point3>,
}

/// Flag bits of the first byte (its low three bits pick the resolution).
const DISCRETIZE: u8 = 1 << 3;
const STRICT: u8 = 1 << 4;
const BBX: u8 = 1 << 5;
const FRAME: u8 = 1 << 6;
const MAXRANGE: u8 = 1 << 7;

fn rotation_component(input: &mut Input) -> f32 {
    match input.u8() {
        255 => f32::NAN,
        254 => f32::INFINITY,
        253 => 0.0,
        b => (b as i8) as f32 / 64.0,
    }
}

impl Case {
    /// Decodes a scan:
    /// * byte 0: resolution (bits 0..3) and flags: discretize, strict, bounding box, frame,
    ///   maxrange;
    /// * with maxrange, one byte: 0 NaN, 1 `0.0`, 2 `-0.0`, 3 `-1.0`, else up to 32 cells;
    /// * the origin, the box corners, the frame (a translation and a quaternion of bytes/64),
    ///   then points to the end (each coordinate as [`Input::coordinate`]; raw `f32`s only with
    ///   a finite maxrange, which keeps every ray short).
    pub fn decode(data: &[u8]) -> Case {
        let mut input = Input::new(data);
        let flags = input.u8();
        let resolution = (flags & 7) as usize;
        let res = RESOLUTIONS[resolution];
        let maxrange = if flags & MAXRANGE != 0 {
            match input.u8() {
                0 => f64::NAN,
                1 => 0.0,
                2 => -0.0,
                3 => -1.0,
                b => b as f64 / 8.0 * res,
            }
        } else {
            -1.0
        };
        let raw = maxrange.is_finite() && maxrange >= 0.0;
        let origin = input.point(res, CELLS, false);
        let bbx = (flags & BBX != 0).then(|| BoundingBox {
            min: input.point(res, CELLS, false),
            max: input.point(res, CELLS, false),
        });
        let frame = (flags & FRAME != 0).then(|| Pose {
            translation: input.point(res, CELLS, false),
            rotation: [
                rotation_component(&mut input),
                rotation_component(&mut input),
                rotation_component(&mut input),
                rotation_component(&mut input),
            ],
        });
        let mut points = Vec::new();
        while !input.is_empty() && points.len() < MAX_POINTS {
            points.push(input.point(res, CELLS, raw));
        }
        let mut case = Case {
            resolution,
            strict: flags & STRICT != 0,
            params: UpdateParams {
                maxrange,
                discretize: flags & DISCRETIZE != 0,
                bbx,
            },
            origin,
            frame,
            points,
        };
        case.bound_cost();
        case
    }

    /// Drops the points past [`CELL_BUDGET`] cells of rays (their key distance from the origin,
    /// after the frame pose and cut at maxrange; the whole key range for a point that
    /// `discretize` wraps into it).
    fn bound_cost(&mut self) {
        let res = RESOLUTIONS[self.resolution];
        let scan = Scan {
            points: &[],
            origin: self.origin,
            frame: self.frame,
        };
        let origin = scan.world_origin();
        let limit = if self.params.maxrange >= 0.0 {
            self.params.maxrange / res + 2.0
        } else {
            f64::INFINITY
        };
        let keys = octobatch::KeyMath::new(res).expect("resolution");
        let mut total = 0.0;
        let mut keep = 0;
        for p in &self.points {
            let q = match &self.frame {
                Some(f) => f.transform(*p),
                None => *p,
            };
            // With discretize, an end point outside the key range wraps around it (OctoMap's
            // unchecked coordToKey): its ray may cross the whole range.
            if self.params.discretize && keys.point_to_key_checked(q).is_none() {
                total += 3.0 * 65536.0;
            }
            // Rays end in the key range (or at maxrange): at most 65536 cells per axis.
            let cells: f64 = (0..3)
                .map(|i| ((q[i] as f64 - origin[i] as f64) / res).abs())
                .map(|d| if d.is_finite() { d.min(65536.0) } else { 0.0 })
                .sum();
            total += cells.min(limit * 3.0) + 1.0;
            if total > CELL_BUDGET {
                break;
            }
            keep += 1;
        }
        self.points.truncate(keep);
    }

    /// The bytes [`Case::decode`] reads as this scan (points within [`CELLS`] of zero, without
    /// frame or box; used to make seeds from real scans).
    pub fn encode(resolution: usize, maxrange_byte: Option<u8>, points: &[Point3]) -> Vec<u8> {
        let res = RESOLUTIONS[resolution];
        let mut out = vec![resolution as u8 | if maxrange_byte.is_some() { MAXRANGE } else { 0 }];
        out.extend(maxrange_byte);
        for _ in 0..3 {
            encode_coordinate(&mut out, 0.0, res, CELLS);
        }
        for p in points.iter().take(MAX_POINTS) {
            for &c in p {
                encode_coordinate(&mut out, c, res, CELLS);
            }
        }
        out
    }

    fn scan(&self) -> Scan<'_> {
        let scan = Scan::new(&self.points, self.origin);
        match self.frame {
            Some(f) => scan.with_frame(f),
            None => scan,
        }
    }
}

type Key = (usize, bool, Method, usize);

thread_local! {
    /// Updaters kept between executions (creating one starts its threads): repeated scans on
    /// one updater are part of what is checked. The reference is made anew every time.
    static UPDATERS: RefCell<HashMap<Key, (Updater, Batch)>> = RefCell::new(HashMap::new());
}

/// Asserts that two batches hold the same keys in the same (Morton) order and the same counts.
fn assert_same(b: &Batch, reference: &Batch, what: &str) {
    assert_eq!(b.free(), reference.free(), "free keys of {what}");
    assert_eq!(
        b.occupied(),
        reference.occupied(),
        "occupied keys of {what}"
    );
    let (s, r) = (b.stats(), reference.stats());
    assert_eq!(s.points, r.points, "points of {what}");
    assert_eq!(s.rays, r.rays, "rays of {what}");
    assert_eq!(
        s.traversed_cells, r.traversed_cells,
        "traversed cells of {what}"
    );
    assert_eq!(
        s.skipped_points, r.skipped_points,
        "skipped points of {what}"
    );
    assert_eq!(
        s.nonfinite_points, r.nonfinite_points,
        "non-finite points of {what}"
    );
    assert_eq!(
        s.out_of_range_points, r.out_of_range_points,
        "out-of-range of {what}"
    );
    assert_eq!(s.clipped_rays, r.clipped_rays, "clipped rays of {what}");
    assert_eq!(
        s.free_keys as usize,
        b.free().len(),
        "free key count of {what}"
    );
    assert_eq!(
        s.occupied_keys as usize,
        b.occupied().len(),
        "occupied count of {what}"
    );
    assert_eq!(
        b.resolution(),
        reference.resolution(),
        "resolution of {what}"
    );
}

/// `compute_update`: a scan decoded from the bytes ([`Case::decode`]) is batched by a new serial
/// updater (the reference) and by a kept updater of one method and thread count (1, 2 or 3),
/// chosen by the input's length so that every variant gets inputs of every kind, into a batch
/// it filled before. It must succeed or fail as the reference does (with the same error kind,
/// leaving its batch as it was) and give the reference's keys, in the same Morton order, and
/// counts. The reference's keys must be strictly ascending and its free and occupied keys
/// disjoint. (One variant an execution, not all of them: five times as many executions.)
pub fn compute_update(data: &[u8]) {
    let case = Case::decode(data);
    let res = RESOLUTIONS[case.resolution];
    let scan = case.scan();
    let options = |method, threads| Options {
        threads,
        method,
        strict: case.strict,
    };
    let mut serial = Updater::new(res, options(Method::Serial, 1)).expect("updater");
    let reference = serial.compute_update(&scan, &case.params);
    if let Ok(r) = &reference {
        let ascending =
            |k: &[octobatch::OcTreeKey]| k.windows(2).all(|w| w[0].morton() < w[1].morton());
        assert!(ascending(r.free()), "free keys not strictly ascending");
        assert!(
            ascending(r.occupied()),
            "occupied keys not strictly ascending"
        );
        let mut all: Vec<u64> = r
            .free()
            .iter()
            .chain(r.occupied())
            .map(|k| k.morton())
            .collect();
        all.sort_unstable();
        assert!(
            all.windows(2).all(|w| w[0] != w[1]),
            "a key is free and occupied"
        );
        assert_eq!(r.stats().points, case.points.len() as u64);
    }
    let variant = data.len() % (Method::ALL.len() * THREADS.len());
    let (method, threads) = (
        Method::ALL[variant / THREADS.len()],
        THREADS[variant % THREADS.len()],
    );
    UPDATERS.with(|cell| {
        let mut updaters = cell.borrow_mut();
        let key = (case.resolution, case.strict, method, threads);
        let (updater, batch) = updaters.entry(key).or_insert_with(|| {
            let u = Updater::new(res, options(method, threads)).expect("updater");
            (u, Batch::new())
        });
        let what = format!("{method:?} with {threads} threads");
        let before = (batch.free().to_vec(), batch.occupied().to_vec());
        let r = updater.compute_update_into(&scan, &case.params, batch);
        updater.rest();
        match (&r, &reference) {
            (Ok(()), Ok(reference)) => assert_same(batch, reference, &what),
            (Err(e), Err(f)) => {
                assert_eq!(e.kind(), f.kind(), "error of {what}: {e} / {f}");
                assert!(
                    batch.free() == before.0 && batch.occupied() == before.1,
                    "a failed update changed the batch of {what}"
                );
            }
            _ => panic!(
                "{what}: {:?}, the reference: {:?}",
                r.as_ref().err(),
                reference.as_ref().err()
            ),
        }
    });
}

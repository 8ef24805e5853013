//! Every method and thread count gives the batch of the serial reference, key for key and in the
//! same Morton order: on real scans, on random scans (a property test), with `maxrange`, a
//! bounding box and `discretize`, and on degenerate inputs.

mod common;

use octobatch::{Batch, BoundingBox, Method, Options, Point3, Scan, UpdateParams, Updater};
use proptest::prelude::*;

const THREADS: [usize; 10] = [1, 2, 3, 4, 5, 6, 7, 8, 16, 0];

fn batch(
    resolution: f64,
    method: Method,
    threads: usize,
    scan: &Scan,
    params: &UpdateParams,
) -> Batch {
    let options = Options {
        threads,
        method,
        strict: false,
    };
    Updater::new(resolution, options)
        .unwrap()
        .compute_update(scan, params)
        .unwrap()
}

/// Checks every method and thread count against the serial batch of `scan`.
fn check_all(resolution: f64, scan: &Scan, params: &UpdateParams, threads: &[usize]) {
    let reference = batch(resolution, Method::Serial, 1, scan, params);
    let f = reference.free();
    assert!(
        f.windows(2).all(|w| w[0].morton() < w[1].morton()),
        "free keys sorted"
    );
    let o = reference.occupied();
    assert!(
        o.windows(2).all(|w| w[0].morton() < w[1].morton()),
        "occupied keys sorted"
    );
    for method in Method::ALL {
        for &t in threads {
            let b = batch(resolution, method, t, scan, params);
            assert_eq!(
                b.free(),
                reference.free(),
                "free keys of {method:?} with {t} threads"
            );
            assert_eq!(
                b.occupied(),
                reference.occupied(),
                "occupied keys of {method:?} with {t} threads"
            );
            assert_eq!(b.stats().rays, reference.stats().rays);
            assert_eq!(b.stats().traversed_cells, reference.stats().traversed_cells);
            assert_eq!(b.stats().skipped_points, reference.stats().skipped_points);
        }
    }
}

/// Debian's scan.dat (every fourth point in unoptimised builds), or None after `common::skip`
/// when it is not installed.
fn real_scan() -> Option<Vec<Point3>> {
    let step = if cfg!(octobatch_unoptimized) { 4 } else { 1 };
    let path = common::debian_data("scan.dat.bz2")?;
    let out = std::process::Command::new("bzip2")
        .arg("-dc")
        .arg(&path)
        .output()
        .expect("runs bzip2 (install the Debian package bzip2)");
    assert!(out.status.success(), "bzip2 -dc {}", path.display());
    let text = String::from_utf8(out.stdout).expect("scan.dat is text");
    Some(
        text.lines()
            .filter_map(|l| {
                let v: Vec<f32> = l
                    .split_whitespace()
                    .filter_map(|t| t.parse().ok())
                    .collect();
                (v.len() == 3).then(|| [v[0], v[1], v[2]])
            })
            .step_by(step)
            .collect(),
    )
}

/// Thread counts of the real-scan checks: fewer in unoptimised builds.
fn scan_threads<'a>(release: &'a [usize], debug: &'a [usize]) -> &'a [usize] {
    if cfg!(octobatch_unoptimized) {
        debug
    } else {
        release
    }
}

#[test]
fn real_scan_batches_equal_serial() {
    let Some(points) = real_scan() else {
        return;
    };
    let scan = Scan::new(&points, [0.0; 3]);
    for resolution in [0.1, 0.6] {
        let threads = scan_threads(&[1, 2, 3, 8], &[1, 3]);
        check_all(resolution, &scan, &UpdateParams::default(), threads);
    }
    let params = UpdateParams {
        maxrange: 4.0,
        discretize: true,
        bbx: Some(BoundingBox {
            min: [-5.0, -6.0, -1.0],
            max: [7.0, 3.0, 2.0],
        }),
    };
    check_all(0.2, &scan, &params, scan_threads(&[1, 2, 7], &[2]));
}

#[test]
fn cross_thread_duplicates_are_the_keys_of_several_threads() {
    use std::collections::{HashMap, HashSet};
    let Some(points) = real_scan() else {
        return;
    };
    let origin = [0.0; 3];
    let configs: &[(f64, usize)] = if cfg!(octobatch_unoptimized) {
        &[(0.1, 3), (0.2, 2)]
    } else {
        &[(0.1, 3), (0.2, 2), (0.05, 5)]
    };
    for &(resolution, threads) in configs {
        let options = Options {
            threads,
            method: Method::KdBalanced,
            strict: false,
        };
        let mut updater = Updater::new(resolution, options).unwrap();
        let batch = updater
            .compute_update(&Scan::new(&points, origin), &UpdateParams::default())
            .unwrap();
        let distribution = updater.distribution().unwrap();
        // How many threads traversed each free key and ended in each occupied key.
        let (mut free, mut occupied) = (HashMap::new(), HashMap::new());
        let mut ray = Vec::new();
        for t in 0..threads {
            let (mut f, mut o) = (HashSet::new(), HashSet::new());
            for &i in distribution.rays_of(t) {
                let end = points[i as usize];
                if octobatch::compute_ray_keys(updater.keys(), origin, end, &mut ray).is_ok() {
                    f.extend(ray.iter().copied());
                    o.insert(updater.keys().point_to_key(end));
                }
            }
            f.into_iter().for_each(|k| *free.entry(k).or_insert(0) += 1);
            o.into_iter()
                .for_each(|k| *occupied.entry(k).or_insert(0) += 1);
        }
        let several = |m: &HashMap<_, u32>| m.values().filter(|&&n| n > 1).count() as u64;
        assert_eq!(
            batch.stats().cross_thread_duplicates,
            several(&free) + several(&occupied),
            "resolution {resolution}, {threads} threads"
        );
        assert!(batch.stats().cross_thread_duplicates > 0);
    }
}

#[test]
fn degenerate_scans_equal_serial() {
    let one = [[1.0f32, 2.0, 0.5]];
    check_all(
        0.1,
        &Scan::new(&one, [0.0; 3]),
        &UpdateParams::default(),
        &THREADS,
    );
    let same_voxel = [[0.01f32, 0.02, 0.03]; 50];
    check_all(
        0.1,
        &Scan::new(&same_voxel, [0.0; 3]),
        &UpdateParams::default(),
        &THREADS,
    );
    let one_direction: Vec<Point3> = (1..200).map(|i| [i as f32 * 0.05, 0.0, 0.0]).collect();
    check_all(
        0.1,
        &Scan::new(&one_direction, [0.0; 3]),
        &UpdateParams::default(),
        &THREADS,
    );
    let few = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, -1.0, 2.0]];
    check_all(
        0.05,
        &Scan::new(&few, [0.0; 3]),
        &UpdateParams::default(),
        &THREADS,
    );
    let mut mixed: Vec<Point3> = (0..300)
        .map(|i| [(i as f32).sin() * 3.0, (i as f32).cos() * 3.0, 0.3])
        .collect();
    mixed[7] = [f32::NAN, 0.0, 0.0];
    mixed[100] = [0.0, f32::INFINITY, 1.0];
    mixed[200] = [1e9, 0.0, 0.0];
    check_all(
        0.1,
        &Scan::new(&mixed, [0.2, 0.1, 0.0]),
        &UpdateParams::default(),
        &THREADS,
    );
    let empty: [Point3; 0] = [];
    check_all(
        0.1,
        &Scan::new(&empty, [0.0; 3]),
        &UpdateParams::default(),
        &THREADS,
    );
}

#[test]
fn repeated_calls_reuse_buffers_and_stay_exact() {
    let points: Vec<Point3> = (0..2000)
        .map(|i| {
            let a = i as f32 * 0.01;
            [a.cos() * 5.0, a.sin() * 5.0, (a * 3.0).sin()]
        })
        .collect();
    for method in Method::ALL {
        let mut updater = Updater::new(
            0.1,
            Options {
                threads: 3,
                method,
                strict: false,
            },
        )
        .unwrap();
        let mut reference = Updater::new(
            0.1,
            Options {
                threads: 1,
                method: Method::Serial,
                strict: false,
            },
        )
        .unwrap();
        let mut batch = Batch::new();
        for shift in 0..4 {
            let origin = [shift as f32 * 0.3, 0.0, 0.0];
            let scan = Scan::new(&points, origin);
            updater
                .compute_update_into(&scan, &UpdateParams::default(), &mut batch)
                .unwrap();
            let want = reference
                .compute_update(&scan, &UpdateParams::default())
                .unwrap();
            assert_eq!(batch.free(), want.free());
            assert_eq!(batch.occupied(), want.occupied());
        }
    }
}

fn point() -> impl Strategy<Value = Point3> {
    prop_oneof![
        8 => prop::array::uniform3(-20.0f32..20.0),
        1 => prop::array::uniform3(-0.3f32..0.3),
        1 => Just([f32::NAN, 1.0, 1.0]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_scans_equal_serial(
        points in prop::collection::vec(point(), 0..400),
        origin in prop::array::uniform3(-2.0f32..2.0),
        resolution in prop_oneof![Just(0.05), Just(0.1), Just(0.2), Just(0.6), Just(1.0)],
        maxrange in prop_oneof![Just(-1.0), 1.0f64..15.0],
        discretize in any::<bool>(),
        bbx in any::<bool>(),
    ) {
        let params = UpdateParams {
            maxrange,
            discretize,
            bbx: bbx.then_some(BoundingBox { min: [-8.0, -5.0, -3.0], max: [6.0, 9.0, 4.0] }),
        };
        check_all(resolution, &Scan::new(&points, origin), &params, &[1, 2, 3, 7]);
    }
}

#[test]
fn discretize_wraps_out_of_range_points_as_octomap() {
    let points = [[4000.0f32, 0.0, 0.0]];
    let params = UpdateParams {
        discretize: true,
        ..UpdateParams::default()
    };
    let b = batch(
        0.1,
        Method::Serial,
        1,
        &Scan::new(&points, [0.0; 3]),
        &params,
    );
    assert_eq!(
        b.occupied(),
        &[octobatch::OcTreeKey::new(7232, 32768, 32768)]
    );
    assert_eq!(b.free().len(), 25_536);
}

/// Rays of more than 100,000 cells, where OctoMap's `KeyRay` buffer ends (README: octobatch has no
/// cap): a 105 m diagonal at 0.001 m (182,000 cells) and a 161 m ray at 0.002 m (130,000 cells).
/// `compute_ray_keys` walks every cell, one axis step at a time from the origin's cell to the end's
/// neighbour, and every method's batch is those cells (free) and the end's cell (occupied). The
/// same rays are compared key for key with OctoMap's computeRayKeys in cpp_tests/test_ray_keys.cpp.
#[test]
fn rays_of_more_than_100000_cells() {
    let rays: [(f64, Point3, Point3); 2] = [
        (0.001, [-30.5, -30.2, -30.1], [30.3, 30.4, 30.6]),
        (0.002, [-60.1, -50.3, -20.2], [60.2, 50.1, 19.7]),
    ];
    for (resolution, origin, end) in rays {
        let keys = octobatch::KeyMath::new(resolution).unwrap();
        let mut ray = Vec::new();
        octobatch::compute_ray_keys(&keys, origin, end, &mut ray).unwrap();
        let (ko, ke) = (keys.point_to_key(origin), keys.point_to_key(end));
        let distance: u32 = (0..3).map(|i| ko.k[i].abs_diff(ke.k[i]) as u32).sum();
        assert!(distance > 100_000, "{resolution}: {distance} cells");
        assert_eq!(
            ray.len(),
            distance as usize,
            "{resolution}: every cell once"
        );
        assert_eq!(ray[0], ko);
        let steps = |a: octobatch::OcTreeKey, b: octobatch::OcTreeKey| -> u32 {
            (0..3).map(|i| a.k[i].abs_diff(b.k[i]) as u32).sum()
        };
        assert!(
            ray.windows(2).all(|w| steps(w[0], w[1]) == 1),
            "{resolution}: one axis step at a time"
        );
        assert_eq!(
            steps(*ray.last().unwrap(), ke),
            1,
            "{resolution}: ends beside the end's cell"
        );

        let scan = Scan::new(std::slice::from_ref(&end), origin);
        let b = batch(
            resolution,
            Method::Serial,
            1,
            &scan,
            &UpdateParams::default(),
        );
        ray.sort_by_key(|k| k.morton());
        assert_eq!(
            b.free(),
            &ray[..],
            "{resolution}: the batch's free cells are the ray's"
        );
        assert_eq!(b.occupied(), &[ke]);
        assert_eq!(b.stats().traversed_cells, distance as u64);
        check_all(resolution, &scan, &UpdateParams::default(), &[1, 2, 3, 8]);
    }
}

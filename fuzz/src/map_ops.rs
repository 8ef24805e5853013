//! `map_ops`: sequences of `Map` operations against a model fed key by key.

use octobatch::map::Occupancy;
use octobatch::{Map, OcTreeKey, Options, Point3};

use crate::input::Input;

/// The resolutions a sequence may run at.
const RESOLUTIONS: [f64; 4] = [0.1, 0.05, 0.2, 1.0];

/// The most operations of one sequence.
pub const MAX_OPS: usize = 24;

/// Keys of one operation lie in a cube of 16 cells from one of these corners: around the centre
/// (where the root's children meet), at either end of the key range, and inside one child.
const KEY_BASES: [u16; 4] = [32760, 0, 65520, 16380];

/// Log-odds updates of `update_node`.
const UPDATES: [f32; 12] = [
    0.85, -0.4, 2.0, -2.0, 0.0, -0.0, 1e-6, -1e-6, 3.5, -3.5, 100.0, -100.0,
];

/// Probabilities for the parameter setters (valid and invalid ones).
const PROBABILITIES: [f64; 12] = [
    0.7,
    0.4,
    0.5,
    0.1192,
    0.971,
    0.97,
    0.12,
    0.9999,
    0.0001,
    0.0,
    1.0,
    f64::NAN,
];

/// Log-odds for `set_occupancy`.
const LOG_ODDS: [f32; 12] = [
    0.847, -0.405, 0.0, -2.0, 3.5, -0.0, 1.0, -1.0, 10.0, -10.0, 1e-3, -3.5,
];

/// The expanded size above which `expand` is skipped (a pruned node near the root expands into
/// billions of nodes).
const MAX_EXPANDED_LEAVES: f64 = 50_000.0;

fn key(input: &mut Input, base: u16) -> OcTreeKey {
    let b = input.u16();
    OcTreeKey::new(
        base + (b & 15),
        base + ((b >> 4) & 15),
        base + ((b >> 8) & 15),
    )
}

fn keys(input: &mut Input, base: u16, n: usize) -> Vec<OcTreeKey> {
    (0..n).map(|_| key(input, base)).collect()
}

/// The keys of a box of up to `side` cells a side (large batches are applied in parallel).
fn box_keys(input: &mut Input, base: u16, side: usize) -> Vec<OcTreeKey> {
    let lo = key(input, base);
    let size = [
        input.below(side) + 1,
        input.below(side) + 1,
        input.below(side) + 1,
    ];
    let mut v = Vec::with_capacity(size[0] * size[1] * size[2]);
    for z in 0..size[2] {
        for y in 0..size[1] {
            for x in 0..size[0] {
                let c = |i: usize, d: usize| lo.k[i].saturating_add(d as u16);
                v.push(OcTreeKey::new(c(0, x), c(1, y), c(2, z)));
            }
        }
    }
    v
}

/// A point within the cube of the key base `base`, in metres.
fn point(input: &mut Input, base: u16, res: f64) -> Point3 {
    let c = |input: &mut Input| {
        let cells = (base as i32 - 32768) as f64 + input.u8() as f64 / 16.0;
        (cells * res) as f32
    };
    [c(input), c(input), c(input)]
}

/// True when the environment variable `OCTOBATCH_FUZZ_TRACE` is set: the operations are
/// printed as they run (to read a failing input).
pub fn trace() -> bool {
    static TRACE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *TRACE.get_or_init(|| std::env::var_os("OCTOBATCH_FUZZ_TRACE").is_some())
}

/// The model: a map changed only through `update_node` key by key (and the whole-tree operations
/// that both maps get).
struct Model {
    map: Map,
}

impl Model {
    fn update_keys(&mut self, free: &[OcTreeKey], occupied: &[OcTreeKey], lazy: bool) {
        for &k in free {
            self.map.update_node_occupied(k, false, lazy);
        }
        for &k in occupied {
            self.map.update_node_occupied(k, true, lazy);
        }
    }
}

/// The number of leaves `expand` would leave.
fn expanded_leaves(map: &Map) -> f64 {
    map.leaves().map(|l| 8f64.powi(16 - l.depth as i32)).sum()
}

/// The first leaf where two maps differ, for the failure message.
fn first_difference(a: &Map, b: &Map) -> String {
    let (la, lb): (Vec<_>, Vec<_>) = (a.leaves().collect(), b.leaves().collect());
    for (i, (x, y)) in la.iter().zip(&lb).enumerate() {
        if x.key != y.key || x.depth != y.depth || x.log_odds.to_bits() != y.log_odds.to_bits() {
            return format!("leaf {i}: map {x:?}, model {y:?}");
        }
    }
    let (fa, fb) = (a.full_bytes(), b.full_bytes());
    let at = fa.iter().zip(&fb).position(|(x, y)| x != y).unwrap_or(0);
    let near = |f: &[u8]| f[at.saturating_sub(8)..(at + 8).min(f.len())].to_vec();
    format!(
        "{} leaves in the map, {} in the model (leaves equal: inner nodes differ); .ot bytes \
         differ first at byte {at} of {}: map {:?}, model {:?}",
        la.len(),
        lb.len(),
        fa.len(),
        near(&fa),
        near(&fb)
    )
}

fn assert_same(a: &Map, b: &Map, what: &str) {
    assert_eq!(
        a.size(),
        b.size(),
        "size after {what}: {}",
        first_difference(a, b)
    );
    assert!(
        a.full_bytes() == b.full_bytes(),
        "the map differs from the key-by-key model after {what}: {}",
        first_difference(a, b)
    );
    assert_eq!(
        a.changed_keys(),
        b.changed_keys(),
        "changed keys after {what}"
    );
    assert_eq!(
        a.num_leaf_nodes(),
        b.num_leaf_nodes(),
        "leaves after {what}"
    );
}

/// The setter `which` (0..5) of both maps; both must succeed or fail alike.
fn set_probability(a: &mut Map, b: &mut Map, which: usize, p: f64) {
    let set = |m: &mut Map| match which {
        0 => m.set_prob_hit(p),
        1 => m.set_prob_miss(p),
        2 => m.set_occupancy_thres(p),
        3 => m.set_clamping_thres_min(p),
        _ => m.set_clamping_thres_max(p),
    };
    let (ra, rb) = (set(a), set(b));
    assert_eq!(ra.is_ok(), rb.is_ok(), "setter {which}({p})");
}

/// `map_ops`: a sequence of up to [`MAX_OPS`] operations on a [`Map`] (1 or 2 threads) and on a
/// model map that gets every update key by key, in OctoMap's order (`update_node`: each free key
/// a miss, then each occupied key a hit). Operations: single updates (hit, miss, any log-odds,
/// lazy or not), key lists (`update_keys`, applied as a batch when the keys are distinct and
/// disjoint), boxes of keys (rarely up to 4913, applied in parallel with 2 threads), small point clouds
/// of up to 24 points (`insert_point_cloud`, with `maxrange`, `discretize` and the bounding-box limit; the model
/// applies the same batch key by key), applying the last batch again, `prune`, `expand`,
/// `to_max_likelihood`, `update_inner_occupancy`, `clear`, the parameter setters, change
/// detection, and writing the map as `.ot` and `.bt` and reading it back (both maps). After
/// every batch and at the end the two maps must be equal: size, leaves, changed keys and the
/// `.ot` bytes (every node's log-odds, bit for bit); after every operation, their sizes.
pub fn map_ops(data: &[u8]) {
    let mut input = Input::new(data);
    let flags = input.u8();
    let res = RESOLUTIONS[(flags >> 2) as usize & 3];
    let options = |threads| Options {
        threads,
        ..Options::default()
    };
    let threads = if flags & 3 == 3 { 2 } else { 1 };
    let mut a = Map::new(res, options(threads)).expect("map");
    let mut model = Model {
        map: Map::new(res, options(1)).expect("map"),
    };
    if flags & 16 != 0 {
        a.enable_change_detection(true);
        model.map.enable_change_detection(true);
    }
    for step in 0..MAX_OPS {
        if input.is_empty() {
            break;
        }
        let op = input.u8();
        let base = KEY_BASES[(op >> 5) as usize & 3];
        let lazy = op & 0x80 != 0;
        let b = &mut model.map;
        let what = match op & 31 {
            0 | 1 => {
                let k = key(&mut input, base);
                let hit = op & 1 == 1;
                let (va, vb) = (
                    a.update_node_occupied(k, hit, lazy),
                    b.update_node_occupied(k, hit, lazy),
                );
                assert_eq!(va.to_bits(), vb.to_bits(), "update_node_occupied result");
                "update_node_occupied"
            }
            2 => {
                let k = key(&mut input, base);
                let u = input.pick(&UPDATES);
                let (va, vb) = (a.update_node(k, u, lazy), b.update_node(k, u, lazy));
                assert_eq!(va.to_bits(), vb.to_bits(), "update_node result");
                "update_node"
            }
            3..=6 => {
                let (nf, no) = (input.below(40), input.below(16));
                let (f, o) = (keys(&mut input, base, nf), keys(&mut input, base, no));
                a.update_keys(&f, &o, lazy);
                model.update_keys(&f, &o, lazy);
                "update_keys"
            }
            7 | 8 => {
                // Rarely one box of up to 17^3 keys (4096 and more are applied in parallel with
                // two threads), else two small ones.
                let (f, o) = if op & 1 == 1 && input.u8() < 32 {
                    (box_keys(&mut input, base, 17), keys(&mut input, base, 8))
                } else {
                    (box_keys(&mut input, base, 6), box_keys(&mut input, base, 6))
                };
                a.update_keys(&f, &o, lazy);
                model.update_keys(&f, &o, lazy);
                "update_keys (box)"
            }
            9..=12 => {
                let base = if op & 1 == 0 { 32760 } else { 8 };
                let origin = point(&mut input, base, res);
                let n = input.below(25);
                let points: Vec<Point3> = (0..n).map(|_| point(&mut input, base, res)).collect();
                let maxrange = match input.u8() {
                    0..=127 => -1.0,
                    m => (m - 127) as f64 / 4.0 * res,
                };
                let discretize = input.bool();
                let before = a.full_bytes();
                match a.insert_point_cloud(&points, origin, maxrange, lazy, discretize) {
                    Ok(()) => {
                        let batch = a.last_batch();
                        model.update_keys(batch.free(), batch.occupied(), lazy);
                    }
                    Err(e) => {
                        assert!(
                            a.full_bytes() == before,
                            "a failed insert changed the map: {e}"
                        )
                    }
                }
                "insert_point_cloud"
            }
            13 => {
                let batch = a.last_batch().clone();
                a.apply_batch(&batch, lazy).expect("apply_batch");
                model.update_keys(batch.free(), batch.occupied(), lazy);
                "apply_batch"
            }
            14 => {
                a.prune();
                b.prune();
                "prune"
            }
            15 => {
                if expanded_leaves(&a) <= MAX_EXPANDED_LEAVES {
                    a.expand();
                    b.expand();
                }
                "expand"
            }
            16 => {
                a.to_max_likelihood();
                b.to_max_likelihood();
                "to_max_likelihood"
            }
            17 => {
                a.update_inner_occupancy();
                b.update_inner_occupancy();
                "update_inner_occupancy"
            }
            18 => {
                a.clear();
                b.clear();
                "clear"
            }
            19 | 20 => {
                let which = input.below(5);
                set_probability(&mut a, b, which, input.pick(&PROBABILITIES));
                "a parameter setter"
            }
            21 => {
                let occ = Occupancy {
                    prob_hit_log: input.pick(&LOG_ODDS),
                    prob_miss_log: input.pick(&LOG_ODDS),
                    occupancy_thres_log: input.pick(&LOG_ODDS),
                    clamping_thres_min_log: input.pick(&LOG_ODDS),
                    clamping_thres_max_log: input.pick(&LOG_ODDS),
                };
                if trace() {
                    eprintln!("map_ops: set_occupancy {occ:?}");
                }
                let (ra, rb) = (a.set_occupancy(occ), b.set_occupancy(occ));
                assert_eq!(ra.is_ok(), rb.is_ok(), "set_occupancy");
                "set_occupancy"
            }
            22 => {
                // The .ot read back is the map (parameters, box and change detection are not in
                // the file: they are carried over; the changed keys are forgotten on both).
                let ot = a.full_bytes();
                let mut back = Map::read(&ot, options(threads)).expect("own .ot");
                assert!(back.full_bytes() == ot, ".ot read back differently");
                back.set_occupancy(a.occupancy()).expect("occupancy");
                let (min, max) = (a.bbx_min(), a.bbx_max());
                if back.set_bbx_min(min).is_ok() && back.set_bbx_max(max).is_ok() {
                    back.use_bbx_limit(a.bbx_set());
                }
                back.enable_change_detection(a.change_detection_enabled());
                a = back;
                b.reset_change_detection();
                "write and read .ot"
            }
            23 => {
                // OctoMap's writeBinary: maximum likelihood, pruned; then read back (both maps).
                let mut bytes = Vec::new();
                a.write_binary(&mut bytes).expect("write .bt");
                let mut model_bytes = Vec::new();
                b.write_binary(&mut model_bytes).expect("write .bt");
                assert!(bytes == model_bytes, ".bt bytes differ from the model's");
                a.read_binary(&bytes).expect("own .bt");
                b.read_binary(&model_bytes).expect("own .bt");
                "write and read .bt"
            }
            24 => {
                let (min, max) = (point(&mut input, 32760, res), point(&mut input, 32760, res));
                let (ra, rb) = (a.set_bbx_min(min), a.set_bbx_max(max));
                assert!(ra.is_ok() && rb.is_ok(), "a box corner in the key range");
                a.use_bbx_limit(input.bool());
                "the bounding box"
            }
            25 => {
                let on = input.bool();
                a.enable_change_detection(on);
                b.enable_change_detection(on);
                "enable_change_detection"
            }
            26 => {
                a.reset_change_detection();
                b.reset_change_detection();
                "reset_change_detection"
            }
            _ => {
                // Queries agree on both maps.
                for _ in 0..4 {
                    let k = key(&mut input, base);
                    let depth = input.below(18) as u32;
                    assert_eq!(a.search(k, depth), b.search(k, depth), "search");
                }
                "search"
            }
        };
        if trace() {
            eprintln!(
                "map_ops: {step}: op {op:#04x} {what}, lazy {lazy}, size {}",
                a.size()
            );
        }
        let what = format!("operation {step} ({what})");
        assert_eq!(a.size(), model.map.size(), "size after {what}");
        // The maps are compared in full after every batch (whole-tree operations are the
        // same code on both maps), and at the end.
        if (3..=13).contains(&(op & 31)) {
            assert_same(&a, &model.map, &what);
        }
    }
    assert_same(&a, &model.map, "the last operation");
}

//! Unit tests of the map against hand-computed OctoMap behaviour and the eager reference.

use super::*;
use crate::batch::FreeBrick;
use crate::key::OcTreeKey;
use crate::testing::Rng;

fn map(threads: usize) -> Map {
    Map::new(
        0.1,
        Options {
            threads,
            ..Options::default()
        },
    )
    .unwrap()
}

/// A map on `threads` threads that always runs on them: its method (`kd_balanced`, exact as
/// every method) is not `auto`, whose busy-machine governor would run it alone where the other
/// tests of this process keep its threads from their cores.
fn parallel_map(threads: usize) -> Map {
    let options = Options {
        threads,
        method: crate::Method::KdBalanced,
        ..Options::default()
    };
    Map::new(0.1, options).unwrap()
}

#[test]
fn single_updates_follow_octomap() {
    let mut m = map(1);
    let k = OcTreeKey::new(32768, 32768, 32768);
    let v = m.update_node_occupied(k, true, false);
    assert_eq!(v, logodds(0.7));
    assert_eq!(m.size(), 17);
    assert_eq!(m.num_leaf_nodes(), 1);
    assert_eq!(m.search(k, 0).unwrap().log_odds, v);
    assert_eq!(m.search(k, 3).unwrap().depth, 3);
    assert!(m.search(OcTreeKey::new(0, 0, 0), 0).is_none());
    // clamp at the upper bound, then the early return keeps it
    for _ in 0..10 {
        m.update_node_occupied(k, true, false);
    }
    assert_eq!(m.search(k, 0).unwrap().log_odds, logodds(0.971));
}

/// Every node of the tree, depth first: depth, iterator key, log-odds bits, leaf flag.
fn dump(m: &Map) -> Vec<(u32, [u16; 3], u32, bool)> {
    let nodes = m.tree_nodes(0);
    nodes
        .map(|n| (n.depth, n.key.k, n.log_odds.to_bits(), n.is_leaf))
        .collect()
}

#[test]
fn tree_nodes_follow_octomaps_tree_iterator() {
    let mut m = map(1);
    let (a, b) = (
        OcTreeKey::new(32768, 32768, 32768),
        OcTreeKey::new(32769, 32768, 32768),
    );
    m.update_node_occupied(a, true, false);
    m.update_node_occupied(b, false, false);
    let nodes: Vec<TreeNode> = m.tree_nodes(0).collect();
    // Root, 15 inner nodes down to the common parent, then its two leaves in child order.
    assert_eq!(nodes.len(), 18);
    assert_eq!(nodes.len(), m.size());
    assert_eq!(m.calc_num_nodes(), m.size());
    assert_eq!((nodes[0].depth, nodes[0].key.k), (0, [32768; 3]));
    assert!(nodes[..16].iter().all(|n| !n.is_leaf));
    assert_eq!((nodes[16].key, nodes[17].key), (a, b));
    assert!(nodes[16].is_leaf && nodes[17].is_leaf);
    assert_eq!(
        nodes[15].log_odds, nodes[16].log_odds,
        "inner nodes hold the larger child"
    );
    // At depth 3, the node there is a leaf of the iteration.
    let top: Vec<TreeNode> = m.tree_nodes(3).collect();
    assert_eq!(top.len(), 4);
    assert!(top[3].is_leaf && top[3].depth == 3);
}

#[test]
fn copies_are_equal_until_one_changes() {
    let mut m = map(1);
    m.set_prob_hit(0.8).unwrap();
    m.update_node_occupied(OcTreeKey::new(40000, 30000, 32768), true, false);
    let mut c = m.clone();
    assert!(c == m);
    // The stored parameters (prob_hit() computes a probability, and Miri's transcendental
    // functions are deliberately imprecise from call to call).
    assert_eq!(c.occupancy(), m.occupancy());
    assert_eq!(c.probabilities(), m.probabilities());
    c.update_node_occupied(OcTreeKey::new(40000, 30000, 32768), true, false);
    assert!(c != m);
    let mut other = Map::new(0.2, Options::default()).unwrap();
    assert!(other != map(1));
    other.clear();
    assert!(map(1) == map(2), "empty maps of one resolution are equal");
}

#[test]
fn delete_node_cascades_as_octomaps_code() {
    let mut m = map(1);
    let k = OcTreeKey::new(40000, 30000, 32768);
    let v = m.update_node_occupied(k, true, false);
    assert_eq!(m.size(), 17);
    // The only cell: every ancestor loses its last child, and the root is left without any.
    assert!(m.delete_node(k, 0));
    assert_eq!(
        (m.size(), m.calc_num_nodes(), m.num_leaf_nodes()),
        (1, 1, 1)
    );
    assert_eq!(
        m.search(k, 0).unwrap().log_odds,
        v,
        "the root keeps its log-odds"
    );
    assert!(
        !m.delete_node(k, 0),
        "nothing below a root without children"
    );
    // Updating again expands the root, as OctoMap's updateNodeRecurs does.
    m.update_node_occupied(k, false, false);
    assert_eq!(m.size(), m.calc_num_nodes());
    assert_eq!(m.calc_num_nodes(), 1 + 16 * 8);

    // A cell whose ancestors up to depth 9 have no other child: they go too, and the node at
    // depth 8, which keeps a child, takes that child's log-odds.
    let mut m = map(1);
    let far = OcTreeKey::new(40100, 30000, 32768);
    m.update_node_occupied(k, true, false);
    let kept = m.update_node_occupied(far, false, false);
    let size = m.size();
    assert!(!m.delete_node(k, 0));
    assert_eq!((m.size(), m.calc_num_nodes()), (size - 8, size - 8));
    assert_eq!(m.search(k, 8).unwrap().log_odds, kept);
    assert!(
        m.search(k, 9).is_none(),
        "nothing below depth 8 on the way to k"
    );

    // An inner node with children: it goes with everything below, but size() drops by one.
    let mut m = map(1);
    let cells = [
        k,
        OcTreeKey::new(40001, 30000, 32768),
        OcTreeKey::new(40003, 30003, 32768),
    ];
    for c in cells {
        m.update_node_occupied(c, true, false);
    }
    assert_eq!(m.size(), m.calc_num_nodes());
    let near = OcTreeKey::new(40004, 30000, 32768); // in the same node at depth 13
    let kept = m.update_node_occupied(near, false, false);
    let size = m.size();
    assert!(!m.delete_node(k, 14), "the parent keeps a child");
    assert_eq!(m.size(), size - 1);
    assert_eq!(
        m.calc_num_nodes(),
        size - 6,
        "two nodes at depth 15 and three cells below it"
    );
    assert!(cells.iter().all(|&c| m.search(c, 0).is_none()));
    assert_eq!(m.search(k, 13).unwrap().log_odds, kept);
    assert_eq!(dump(&m).len(), m.calc_num_nodes());
}

/// A random batch in a cube of `side` cells at `lo`: disjoint free and occupied keys, sorted.
fn random_batch(
    rng: &mut Rng,
    lo: u16,
    side: u16,
    p_free: u64,
    p_occ: u64,
) -> (Vec<OcTreeKey>, Vec<OcTreeKey>) {
    let (mut free, mut occ) = (Vec::new(), Vec::new());
    for x in 0..side {
        for y in 0..side {
            for z in 0..side {
                let k = OcTreeKey::new(lo + x, lo + y, lo + z);
                let r = rng.below(100);
                if r < p_occ {
                    occ.push(k);
                } else if r < p_occ + p_free {
                    free.push(k);
                }
            }
        }
    }
    free.sort_by_key(|k| k.morton());
    occ.sort_by_key(|k| k.morton());
    (free, occ)
}

/// The free keys `free` (ascending in Morton order) brick by brick, as a batch holds them.
fn free_bricks(free: &[OcTreeKey]) -> Vec<FreeBrick> {
    let mut bricks: Vec<FreeBrick> = Vec::new();
    for k in free {
        let (m, cell) = (k.morton(), (k.morton() & 511) as usize);
        if bricks.last().is_none_or(|b| b.0 != m & !511) {
            bricks.push((m & !511, [0; 8]));
        }
        bricks.last_mut().unwrap().1[cell >> 6] |= 1 << (cell & 63);
    }
    bricks
}

/// The reference: OctoMap's insertPointCloud loop, one updateNode per key from the root.
fn reference_apply(m: &mut Map, free: &[OcTreeKey], occ: &[OcTreeKey], lazy: bool) {
    for &k in free {
        m.update_node_occupied(k, false, lazy);
    }
    for &k in occ {
        m.update_node_occupied(k, true, lazy);
    }
}

fn check_same(what: &str, a: &Map, b: &Map) {
    assert_eq!(a.size(), b.size(), "{what}: size");
    let (da, db) = (dump(a), dump(b));
    assert_eq!(da.len(), db.len(), "{what}: node count");
    for (i, (x, y)) in da.iter().zip(&db).enumerate() {
        assert_eq!(x, y, "{what}: node {i}");
    }
    assert_eq!(a.changed_keys(), b.changed_keys(), "{what}: changed keys");
    assert_eq!(a.size(), da.len(), "{what}: size counter vs nodes");
    assert_eq!(a.data_words(), b.data_words(), "{what}: colours or stamps");
    assert!(a == b, "{what}: operator==");
}

/// The reference for a colour map, whose result depends on the order of distinct cells:
/// updateNode per key from the root, in the batch's order (both lists merged in Morton order).
fn reference_apply_merged(m: &mut Map, free: &[OcTreeKey], occ: &[OcTreeKey], lazy: bool) {
    let mut all: Vec<(OcTreeKey, bool)> = free.iter().map(|&k| (k, false)).collect();
    all.extend(occ.iter().map(|&k| (k, true)));
    all.sort_by_key(|(k, _)| k.morton());
    for (k, hit) in all {
        m.update_node_occupied(k, hit, lazy);
    }
}

fn run_sequence(seed: u64, lo: u16, side: u16, steps: usize) {
    run_sequence_of(seed, lo, side, steps, MapKind::OcTree);
}

/// Random batches, prunes, expansions and (for a colour map) colours applied to a reference
/// map key by key and to maps of `kind` as batches, serially and in parallel; they must stay
/// equal.
fn run_sequence_of(seed: u64, lo: u16, side: u16, steps: usize, kind: MapKind) {
    use std::sync::atomic::{AtomicU32, Ordering};
    let mut rng = Rng(seed);
    let time = std::sync::Arc::new(AtomicU32::new(1));
    let make = |threads: usize| {
        let options = Options {
            threads,
            ..Options::default()
        };
        let mut m = Map::with_kind(0.1, options, kind).unwrap();
        let t = time.clone();
        m.set_clock(Some(std::sync::Arc::new(move || t.load(Ordering::Relaxed))));
        m
    };
    let mut maps: Vec<(String, Map)> =
        vec![("reference".into(), make(1)), ("serial".into(), make(1))];
    // Under Miri (scripts/sanitizers.sh) one parallel map, in small tasks.
    let parallel: &[(usize, usize)] = if cfg!(miri) {
        &[(3, 2)]
    } else {
        &[(2, 1), (3, 7), (5, 64), (8, 3)]
    };
    for &(t, min) in parallel {
        let mut m = make(t);
        m.min_task_keys = min;
        maps.push((format!("{t} threads, tasks >= {min}"), m));
    }
    for (_, m) in &mut maps {
        m.enable_change_detection(true);
    }
    let mut parallel_runs = vec![0; maps.len()];
    for step in 0..steps {
        let (pf, po) = match rng.below(3) {
            0 => (60, 30),
            1 => (90, 5),
            _ => (20, 70),
        };
        let (free, occ) = random_batch(&mut rng, lo, side, pf, po);
        let lazy = rng.below(5) == 0;
        let op = rng.below(12);
        // A stamped map's clock stands still for some steps, so that stamps match and prune.
        if rng.below(3) == 0 {
            time.fetch_add(1, Ordering::Relaxed);
        }
        let colours: Vec<(OcTreeKey, [u8; 3], ColorOp)> = (0..rng.below(40))
            .map(|_| {
                let c = |rng: &mut Rng| lo + rng.below(side as u64) as u16;
                let key = OcTreeKey::new(c(&mut rng), c(&mut rng), c(&mut rng));
                let rgb = [0; 3].map(|_| [0, 17, 255][rng.below(3) as usize]);
                let op =
                    [ColorOp::Set, ColorOp::Average, ColorOp::Integrate][rng.below(3) as usize];
                (key, rgb, op)
            })
            .collect();
        for (i, (_, m)) in maps.iter_mut().enumerate() {
            if i == 0 && kind == MapKind::ColorOcTree {
                reference_apply_merged(m, &free, &occ, lazy);
            } else if i == 0 {
                reference_apply(m, &free, &occ, lazy);
            } else {
                let mode = if lazy { Mode::Lazy } else { Mode::Deferred };
                // Every other map takes the free keys brick by brick, as from a batch.
                let bricks = free_bricks(&free);
                let cells = match i % 2 {
                    0 => FreeCells::Bricks(&bricks),
                    _ => FreeCells::Keys(&free),
                };
                m.apply_keys(cells, &occ, mode);
                if m.last_apply().tasks > 1 {
                    parallel_runs[i] += 1;
                }
            }
            match op {
                0 => m.prune(),
                1 => m.update_inner_occupancy(),
                2 => m.expand(),
                3 if step % 7 == 3 => m.reset_change_detection(),
                _ => {}
            }
            if kind == MapKind::ColorOcTree {
                for &(key, rgb, op) in &colours {
                    m.color_node(key, rgb, op).unwrap();
                }
            }
        }
        for (name, m) in &maps[1..] {
            check_same(&format!("seed {seed} step {step} {name}"), &maps[0].1, m);
        }
    }
    // (A colour map applies serially: see `data`.)
    let expect = if kind.prunes_at_once() {
        0
    } else {
        steps / 2 + 1
    };
    assert!(
        parallel_runs[2..].iter().all(|&n| n >= expect),
        "{parallel_runs:?}"
    );
}

#[test]
fn colour_and_stamped_batches_equal_the_key_by_key_reference() {
    if cfg!(miri) {
        // Under Miri (scripts/sanitizers.sh): the stamps' shared data in a small parallel apply.
        return run_sequence_of(1, 32768 - 2, 4, 2, MapKind::OcTreeStamped);
    }
    for kind in [MapKind::ColorOcTree, MapKind::OcTreeStamped] {
        run_sequence_of(4, 32768 - 6, 12, 40, kind);
        run_sequence_of(5, 1020, 8, 60, kind);
    }
}

#[test]
fn batches_equal_the_key_by_key_reference_for_every_thread_count() {
    if cfg!(miri) {
        // Small enough for Miri (scripts/sanitizers.sh): a few batches across the depth-1
        // split, still split into parallel tasks.
        return run_sequence(1, 32768 - 2, 4, 2);
    }
    // Across the depth-1 split (all eight octants), then inside one octant.
    run_sequence(1, 32768 - 6, 12, 40);
    run_sequence(2, 32768 + 40, 9, 40);
    run_sequence(3, 1020, 8, 60);
}

#[test]
// Too slow for Miri (scripts/sanitizers.sh), which runs the parallel apply in the test above.
#[cfg_attr(miri, ignore)]
fn parallel_apply_handles_pruned_tops() {
    // Saturate a cube so that it prunes into big leaves, then update parts of it.
    let mut rng = Rng(99);
    let mut a = map(1);
    let mut b = map(4);
    b.min_task_keys = 1;
    let (_, all) = random_batch(&mut rng, 32768 - 8, 16, 0, 100);
    let none: Vec<OcTreeKey> = Vec::new();
    for _ in 0..6 {
        reference_apply(&mut a, &none, &all, false);
        b.apply_keys(FreeCells::Keys(&none), &all, Mode::Deferred);
    }
    check_same("saturated", &a, &b);
    assert_eq!(
        a.size(),
        1 + 8 * 13,
        "eight pruned 8^3 leaves under their chains"
    );
    for step in 0..30 {
        let (free, occ) = random_batch(&mut rng, 32768 - 8, 16, 10, 10);
        let lazy = step % 4 == 3;
        reference_apply(&mut a, &free, &occ, lazy);
        b.apply_keys(
            FreeCells::Keys(&free),
            &occ,
            if lazy { Mode::Lazy } else { Mode::Deferred },
        );
        check_same(&format!("after step {step}"), &a, &b);
    }
}

#[test]
fn negative_zero_maps_apply_batches_key_by_key() {
    // Eight cells under one parent, all log-odds 0 (probability 0.5); half of them -0.0, as a
    // .ot file can hold them. A batch that prunes the parent and expands it again copies one
    // sibling's bits in OctoMap; the map must do the same.
    let mut m = map(4);
    m.min_task_keys = 1;
    m.set_prob_miss(0.5).unwrap();
    let cells: Vec<OcTreeKey> = (0..8u16)
        .map(|i| OcTreeKey::new(32768 + (i & 1), 32768 + ((i >> 1) & 1), 32768 + (i >> 2)))
        .collect();
    for &k in &cells {
        m.update_node(k, 0.0, false);
    }
    // Unpruned, with mixed signs: rebuild the parent's block by hand.
    m.expand();
    let mut flipped = 0;
    for b in m.arena.blocks.iter_mut() {
        for i in 0..8 {
            if b.child[i] == store::LEAF && b.value[i] == 0.0 && i % 2 == 1 {
                b.value[i] = -0.0;
                flipped += 1;
            }
        }
    }
    assert!(flipped > 0);
    m.negative_zero = true;
    let mut reference = Map::new(0.1, Options::default()).unwrap();
    reference.arena = m.arena.clone();
    reference.size = m.size;
    reference.set_prob_miss(0.5).unwrap();
    let mut free = cells[..3].to_vec();
    free.sort_by_key(|k| k.morton());
    let mode = m.batch_mode(false);
    assert_eq!(mode, Mode::Eager);
    m.apply_keys(FreeCells::Keys(&free), &[], mode);
    reference_apply(&mut reference, &free, &[], false);
    check_same("negative zero", &reference, &m);
}

#[test]
fn lazy_batches_stay_lazy_where_the_map_may_hold_negative_zero() {
    // A -0.0 parameter makes the map apply eager batches key by key; lazy ones must still leave
    // the inner nodes alone, as OctoMap's updateNode(key, ..., lazy_eval = true) does (found by
    // the map_ops fuzz target).
    for threads in [1, 2] {
        let (mut batched, mut reference) = (map(threads), map(1));
        for m in [&mut batched, &mut reference] {
            let mut occ = m.occupancy();
            occ.prob_hit_log = -0.0;
            m.set_occupancy(occ).unwrap();
        }
        let k = OcTreeKey::new(32768, 32768, 32768);
        batched.update_keys(&[k], &[], true);
        reference.update_node_occupied(k, false, true);
        check_same("lazy batch on a -0.0 map", &reference, &batched);
    }
}

#[test]
fn node_handles_walk_the_tree_as_the_iterator() {
    let mut m = map(1);
    assert!(m.root().is_none());
    for k in [[32768, 32768, 32768], [32700, 32900, 32768], [1, 2, 3]] {
        m.update_node_occupied(OcTreeKey::new(k[0], k[1], k[2]), true, false);
    }
    // Depth first, children 0..7, through the handles: the iterator's sequence.
    fn visit(m: &Map, h: NodeHandle, out: &mut Vec<TreeNode>) {
        out.push(m.node(&h).unwrap());
        for i in 0..8 {
            if m.node_child_exists(&h, i).unwrap() {
                visit(m, m.node_child(&h, i).unwrap(), out);
            }
        }
    }
    let mut seen = Vec::new();
    visit(&m, m.root().unwrap(), &mut seen);
    assert_eq!(seen, m.tree_nodes(0).collect::<Vec<_>>());
}

#[test]
fn node_handles_edit_as_octomap_and_go_stale() {
    let mut m = map(1);
    m.update_node_occupied(OcTreeKey::new(32768, 32768, 32768), true, false);
    let mut root = m.root().unwrap();
    let before = m.size();
    let mut c = m.create_node_child(&mut root, 0).unwrap();
    assert_eq!(m.size(), before + 1);
    assert_eq!(m.node(&c).unwrap().log_odds, 0.0);
    assert!(
        m.node(&root).is_ok(),
        "the handle changed through stays fresh"
    );
    // The child exists already; a bad index; depth 16.
    assert!(m.create_node_child(&mut root, 0).is_err());
    assert!(m.node_child_exists(&root, 8).is_err());
    m.expand_node(&mut c).unwrap();
    assert_eq!(m.size(), before + 9);
    let err = m.node(&root).unwrap_err();
    assert!(err.to_string().contains("stale"), "{err}");
    assert!(m.expand_node(&mut c).is_err(), "has children already");
    assert!(m.is_node_collapsible(&c).unwrap());
    assert!(m.prune_node(&mut c).unwrap());
    assert_eq!(m.size(), before + 1);
    assert!(!m.prune_node(&mut c).unwrap());
    // Value calls: unclamped set, clamped update, hit, max likelihood, children's maximum.
    m.set_node_log_odds(&mut c, 100.0).unwrap();
    assert_eq!(m.node(&c).unwrap().log_odds, 100.0);
    m.update_node_log_odds(&mut c, 0.5).unwrap();
    assert_eq!(m.node(&c).unwrap().log_odds, logodds(0.971));
    m.set_node_log_odds(&mut c, 0.0).unwrap();
    m.integrate_hit(&mut c).unwrap();
    assert_eq!(m.node(&c).unwrap().log_odds, logodds(0.7));
    m.node_to_max_likelihood(&mut c).unwrap();
    assert_eq!(m.node(&c).unwrap().log_odds, logodds(0.971));
    let mut root = m.root().unwrap();
    m.update_occupancy_children(&mut root).unwrap();
    assert_eq!(m.node(&root).unwrap().log_odds, logodds(0.971));
    // Deleting the root's children one by one leaves it a leaf.
    for i in 0..8 {
        if m.node_child_exists(&root, i).unwrap() {
            m.delete_node_child(&mut root, i).unwrap();
        }
    }
    assert!(!m.node_has_children(&root).unwrap());
    assert!(m.delete_node_child(&mut root, 0).is_err());
    // Every change of the map, not only those through handles, makes handles stale; a copy's
    // handles are foreign to the original.
    let h = m.root().unwrap();
    m.update_node_occupied(OcTreeKey::new(1, 1, 1), false, false);
    assert!(m.node(&h).is_err());
    let h = m.root().unwrap();
    let copy = m.clone();
    let err = copy.node(&h).unwrap_err();
    assert!(err.to_string().contains("another map"), "{err}");
    assert_eq!(
        copy.root().map(|r| copy.node(&r).unwrap()),
        Some(m.node(&h).unwrap())
    );
}

#[test]
#[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
fn every_change_of_the_map_makes_handles_stale() {
    let k = OcTreeKey::new(32768, 32768, 32768);
    type Change = (&'static str, fn(&mut Map));
    let changes: Vec<Change> = vec![
        ("update_node", |m| {
            m.update_node(OcTreeKey::new(5, 5, 5), 0.1, false);
        }),
        ("set_node_value", |m| {
            m.set_node_value(OcTreeKey::new(5, 5, 5), 0.1, true);
        }),
        ("update_keys", |m| {
            m.update_keys(&[OcTreeKey::new(9, 9, 9)], &[], false)
        }),
        ("insert_point_cloud", |m| {
            m.insert_point_cloud(&[[1.0, 0.0, 0.0]], [0.0; 3], -1.0, false, false)
                .unwrap()
        }),
        ("insert_point_cloud_rays", |m| {
            m.insert_point_cloud_rays(&[[1.0, 0.0, 0.0]], [0.0; 3], false)
        }),
        ("insert_ray", |m| {
            m.insert_ray([0.0; 3], [1.0, 0.0, 0.0], -1.0, false);
        }),
        ("prune", Map::prune),
        ("expand", Map::expand),
        ("to_max_likelihood", Map::to_max_likelihood),
        ("update_inner_occupancy", Map::update_inner_occupancy),
        ("clear", Map::clear),
        ("delete_node", |m| {
            m.delete_node(OcTreeKey::new(5, 5, 5), 0);
        }),
        ("set_resolution", |m| m.set_resolution(0.2).unwrap()),
        ("swap_content", |m| m.swap_content(&mut map(1)).unwrap()),
        ("read_binary", |m| {
            let bytes = m.binary_bytes();
            m.read_binary(&bytes).unwrap()
        }),
    ];
    for (what, change) in changes {
        let mut m = map(1);
        m.update_node_occupied(k, true, false);
        let h = m.root().unwrap();
        change(&mut m);
        assert!(m.node(&h).is_err(), "{what} left the handle fresh");
    }
}

/// OctoMap 1.9's insertPointCloudRays as it runs: ray after ray, key by key from the root.
fn reference_rays(m: &mut Map, points: &[Point3], origin: Point3, lazy: bool) {
    let (miss, hit) = (m.occupancy().prob_miss_log, m.occupancy().prob_hit_log);
    let mut ray = Vec::new();
    for &p in points {
        if crate::ray::compute_ray_keys(m.keys(), origin, p, &mut ray).is_ok() {
            for &k in &ray {
                m.update_node(k, miss, lazy);
            }
            let end = m.keys().point_to_key(p);
            m.update_node(end, hit, lazy);
        }
    }
}

#[test]
#[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
fn point_cloud_rays_equal_ray_after_ray_updates() {
    let mut rng = Rng(11);
    let mut split = 0;
    for round in 0..12 {
        let mut a = map(1);
        a.enable_change_detection(true);
        // Start from a map with pruned, clamped and lazily updated parts.
        let (free, occ) = random_batch(&mut rng, 32760, 12, 60, 30);
        a.update_keys(&free, &occ, round % 3 == 0);
        for _ in 0..6 {
            a.update_keys(&[], &occ[..occ.len() / 2], false);
        }
        a.prune();
        let mut b = a.clone();
        // The same on more threads, in small tasks: the cells' sequences split over subtrees.
        let mut parallel: Vec<Map> = [(2, 1), (3, 7), (5, 64)]
            .iter()
            .map(|&(threads, min)| {
                let mut m = parallel_map(threads);
                m.enable_change_detection(true);
                m.update_keys(&free, &occ, round % 3 == 0);
                for _ in 0..6 {
                    m.update_keys(&[], &occ[..occ.len() / 2], false);
                }
                m.prune();
                m.min_task_keys = min;
                m
            })
            .collect();
        let origin = [0.05 * rng.below(10) as f32, 0.0, -0.1];
        let mut points: Vec<Point3> = (0..40 + rng.below(200))
            .map(|_| [0, 1, 2].map(|_| rng.below(400) as f32 / 100.0 - 2.0))
            .collect();
        points.extend_from_within(..points.len() / 3); // every point counts, repeats too
        points.push([1e9, 0.0, 0.0]); // outside the key range: skipped
        let lazy = round % 4 == 1;
        a.insert_point_cloud_rays(&points, origin, lazy);
        reference_rays(&mut b, &points, origin, lazy);
        check_same(&format!("round {round}"), &b, &a);
        for m in &mut parallel {
            m.insert_point_cloud_rays(&points, origin, lazy);
            check_same(&format!("round {round}, {} threads", m.threads()), &b, m);
            split += usize::from(m.last_apply().tasks > 1);
        }
    }
    assert!(
        split > 12,
        "the updates were split into tasks {split} times"
    );
}

#[test]
fn a_colour_map_prunes_after_each_update_as_octomap() {
    // Eight sibling cells, seven missed twice and the first once, each of its own colour. A
    // batch that misses the first two: after the first, OctoMap's updateNode prunes the eight
    // (the average colour), and the second expands them again, all in that colour.
    let mut m = Map::with_kind(0.1, Options::default(), MapKind::ColorOcTree).unwrap();
    let cells: Vec<OcTreeKey> = (0..8u16)
        .map(|i| OcTreeKey::new(100 + (i & 1), 100 + (i >> 1 & 1), 100 + (i >> 2)))
        .collect();
    for (i, &k) in cells.iter().enumerate() {
        m.update_node_occupied(k, false, false);
        if i > 0 {
            m.update_node_occupied(k, false, false);
        }
        m.color_node(k, [10 * i as u8, 0, 0], ColorOp::Set).unwrap();
    }
    let mut reference = m.clone();
    reference_apply_merged(&mut reference, &cells[..2], &[], false);
    m.apply_keys(FreeCells::Keys(&cells[..2]), &[], Mode::Deferred);
    check_same("prune, then expand", &reference, &m);
    let average = Rgb([((0..8).map(|i| 10 * i).sum::<u32>() / 8) as u8, 0, 0]);
    for &k in &cells {
        assert_eq!(m.node_color(k, 0).unwrap(), Some(average));
    }
}

#[test]
#[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
fn point_cloud_rays_leave_pruned_leaves_at_the_bound_alone_on_every_thread_count() {
    // A 16^3 cube saturated with hits (one pruned leaf at depth 12), then rays from outside
    // that end on its near face: their free cells lie outside it, so inside it every update is
    // a hit at the bound, which OctoMap returns early from, leaving the leaf pruned.
    let cube: Vec<OcTreeKey> = (0..16u16)
        .flat_map(|x| (0..16u16).flat_map(move |y| (0..16u16).map(move |z| (x, y, z))))
        .map(|(x, y, z)| OcTreeKey::new(32768 + x, 32768 + y, 32768 + z))
        .collect();
    let mut points: Vec<Point3> = Vec::new();
    for j in 0..16 {
        for k in 0..16 {
            points.push([0.05, 0.05 + 0.1 * j as f32, 0.05 + 0.1 * k as f32]);
        }
    }
    points.push([2.5, 0.5, 0.5]); // one ray through the cube, which does expand it
    for through in [false, true] {
        let n = if through {
            points.len()
        } else {
            points.len() - 1
        };
        let mut reference = map(1);
        for _ in 0..6 {
            reference.update_keys(&[], &cube, false);
        }
        let pruned = reference.size();
        let mut maps: Vec<Map> = [2, 4]
            .map(|t| {
                let mut m = parallel_map(t);
                m.min_task_keys = 1;
                m.update_keys(&[], &cube, false);
                m.swap_content(&mut reference.clone()).unwrap();
                m
            })
            .into();
        reference_rays(&mut reference, &points[..n], [-2.0, 0.8, 0.8], false);
        if !through {
            assert!(
                reference.size() > pruned,
                "the rays' free cells outside the cube"
            );
            assert!(
                reference.search(cube[0], 0).unwrap().depth == 12,
                "the cube stays pruned"
            );
        }
        for m in &mut maps {
            m.insert_point_cloud_rays(&points[..n], [-2.0, 0.8, 0.8], false);
            check_same(
                &format!("through {through}, {} threads", m.threads()),
                &reference,
                m,
            );
            assert!(m.last_apply().tasks > 1);
        }
    }
}

#[test]
#[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
fn point_clouds_equal_their_batches_applied_key_by_key() {
    // Scans of a small room from origins that move about, with repeated points, until much of
    // it is clamped and pruned; a batch applies brick by brick (on several threads in tasks
    // down to a brick's node), the reference applies the same batch key by key from the root.
    let mut rng = Rng(29);
    let mut reference = map(1);
    let mut maps: Vec<Map> = [(1, 1), (2, 1), (3, 5), (5, 300)]
        .iter()
        .map(|&(threads, min)| {
            // (One thread: the default `auto` method, serial.)
            let mut m = if threads == 1 {
                map(1)
            } else {
                parallel_map(threads)
            };
            m.min_task_keys = min;
            m
        })
        .collect();
    for m in maps.iter_mut().chain([&mut reference]) {
        m.enable_change_detection(true);
    }
    let mut split = 0;
    let mut updater = Updater::new(0.1, Options::default()).unwrap();
    let mut listed = Batch::new();
    for scan in 0..40 {
        let origin = [0, 1, 2].map(|_| rng.below(60) as f32 / 100.0 - 0.3);
        let mut points: Vec<Point3> = (0..300 + rng.below(600))
            .map(|_| {
                let wall = rng.below(3) as usize;
                let mut p = [0, 1, 2].map(|_| rng.below(320) as f32 / 100.0 - 1.6);
                p[wall] = if rng.below(2) == 0 { -1.6 } else { 1.6 };
                p
            })
            .collect();
        points.extend_from_within(..points.len() / 4);
        let lazy = scan % 7 == 3;
        let maxrange = if scan % 5 == 2 { 1.0 } else { -1.0 };
        for m in &mut maps {
            m.insert_point_cloud(&points, origin, maxrange, lazy, scan % 3 == 1)
                .unwrap();
        }
        let batch = maps[0].last_batch().clone();
        // A map's batch lists its free keys when asked; an updater's, as it is made (into a
        // batch that held another scan's).
        let params = UpdateParams {
            maxrange,
            discretize: scan % 3 == 1,
            bbx: None,
        };
        updater
            .compute_update_into(&Scan::new(&points, origin), &params, &mut listed)
            .unwrap();
        assert_eq!(listed.free(), batch.free(), "scan {scan}");
        assert_eq!(listed.free_bricks(), batch.free_bricks(), "scan {scan}");
        assert_eq!(listed.stats().free_keys, batch.free().len() as u64);
        assert_eq!(batch.stats().free_keys, batch.free().len() as u64);
        reference_apply(&mut reference, batch.free(), batch.occupied(), lazy);
        if scan % 10 == 9 {
            for m in maps.iter_mut().chain([&mut reference]) {
                m.prune();
            }
        }
        for m in &maps {
            split += usize::from(m.last_apply().tasks > 1);
            assert_eq!(m.last_batch().free(), batch.free(), "scan {scan}");
            check_same(
                &format!("scan {scan}, {} threads", m.threads()),
                &reference,
                m,
            );
        }
    }
    let pruned = reference
        .tree_nodes(0)
        .filter(|n| n.is_leaf && n.depth < 16)
        .count();
    assert!(pruned > 100, "pruned leaves above the cells: {pruned}");
    assert!(split > 60, "batches applied in parallel tasks: {split}");
}

#[test]
#[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
fn point_cloud_rays_run_alone_while_the_machine_is_busy() {
    let mut rng = Rng(31);
    let points: Vec<Point3> = (0..400)
        .map(|_| [0, 1, 2].map(|_| rng.below(400) as f32 / 100.0 - 2.0))
        .collect();
    let origin = [0.1, 0.0, -0.1];
    let mut one = map(1);
    one.insert_point_cloud_rays(&points, origin, false);
    // Small tasks, so that a team would split the updates.
    let mut m = map(2);
    m.min_task_keys = 1;
    m.insert_point_cloud_rays(&points, origin, false);
    check_same("2 threads", &one, &m);
    // The governor finds the machine busy: the next inserts cast, sort and apply alone.
    m.updater
        .as_mut()
        .expect("made by the insert")
        .assume_busy();
    for round in 0..3 {
        one.insert_point_cloud_rays(&points, origin, false);
        m.insert_point_cloud_rays(&points, origin, false);
        assert_eq!(m.last_apply().tasks, 1, "round {round}");
        check_same(&format!("busy, round {round}"), &one, &m);
    }
}

#[test]
#[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
fn new_leaves_are_changes_where_a_clamping_bound_is_zero() {
    // With clampingThresMin 0.5 (log-odds 0) a miss leaves a new leaf at 0, the bound, but
    // OctoMap looks for the early return only at nodes that existed: every new leaf is updated,
    // and change detection records it as new.
    let mut rng = Rng(5);
    let (free, occ) = random_batch(&mut rng, 32760, 12, 60, 20);
    let make = |mut m: Map| {
        m.set_clamping_thres_min(0.5).unwrap();
        m.enable_change_detection(true);
        m
    };
    let mut reference = make(map(1));
    reference_apply(&mut reference, &free, &occ, false);
    assert_eq!(reference.num_changes_detected(), free.len() + occ.len());
    for threads in [1, 3] {
        let mut m = make(parallel_map(threads));
        m.min_task_keys = 16;
        m.apply_keys(FreeCells::Keys(&free), &occ, Mode::Deferred);
        check_same(&format!("{threads} threads"), &reference, &m);
    }
}

#[test]
fn parallel_applies_hold_the_memory_of_serial_ones() {
    // The room that a parallel apply reserves for the blocks its tasks can create (many times
    // what they create) is given back: blocks and node data hold what a serial apply's do, but
    // for the blocks that the tasks' last claims left (on the free list, at most 16 a task).
    let steps = if cfg!(miri) { 1 } else { 6 };
    for kind in [MapKind::OcTree, MapKind::OcTreeStamped] {
        let mut rng = Rng(0x00A1_10C8);
        let options = |threads| Options {
            threads,
            method: crate::Method::KdBalanced,
            ..Options::default()
        };
        let mut serial = Map::with_kind(0.1, options(1), kind).unwrap();
        let mut parallel = Map::with_kind(0.1, options(3), kind).unwrap();
        parallel.min_task_keys = 64;
        // (A clock of its own, for equal stamps, and for Miri, which has no system clock.)
        for m in [&mut serial, &mut parallel] {
            m.set_clock(Some(std::sync::Arc::new(|| 7)));
        }
        let mut tasks = 0;
        for step in 0..steps {
            let side = if cfg!(miri) { 6 } else { 24 + 8 * step as u16 };
            let (free, occ) = random_batch(&mut rng, 32768 - side / 2, side, 70, 10);
            let bricks = free_bricks(&free);
            for m in [&mut serial, &mut parallel] {
                m.apply_keys(FreeCells::Bricks(&bricks), &occ, Mode::Deferred);
            }
            tasks += parallel.last_apply().tasks;
            check_same(&format!("{kind:?} step {step}"), &serial, &parallel);
        }
        assert!(tasks > steps, "{kind:?}: the applies ran in parallel");
        let (s, p) = (serial.memory_usage(), parallel.memory_usage());
        let data = if kind == MapKind::OcTree { 0 } else { 32 };
        let slack = tasks * 16 * (64 + data) + 4096;
        assert!(p <= s + slack, "{kind:?}: {p} bytes against {s}");
    }
}

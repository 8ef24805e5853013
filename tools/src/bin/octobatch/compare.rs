//! `octobatch compare A B`: the job of OctoMap's `compare_octrees`, without expanding the
//! trees: every region known to either map is compared at the finer of the two maps' leaves.
//!
//! The maps are equal when they have the same resolution, know the same cells and give every
//! cell the same log-odds (however each is pruned). Otherwise the report counts the leaves
//! (and depth-16 cells) whose occupancy differs, the cells known to one map only, the largest
//! log-odds difference and where it is, and compare_octrees' KL divergence (summed per cell of
//! the first map that the second knows).

use std::process::ExitCode;

use serde_json::json;

use crate::args::CompareArgs;
use crate::fail::{Fail, Result};
use crate::maps::read_map;
use crate::output::Output;
use octobatch::map::{probability, Leaf};
use octobatch::Map;

/// compare_octrees' KL divergence of occupancy `p2` from `p1`.
fn kld(p1: f64, p2: f64) -> f64 {
    if p1 < 0.0001 {
        ((1.0 - p1) / (1.0 - p2)).ln() * (1.0 - p1)
    } else if p1 > 0.9999 {
        (p1 / p2).ln() * p1
    } else {
        (p1 / p2).ln() * p1 + ((1.0 - p1) / (1.0 - p2)).ln() * (1.0 - p1)
    }
}

/// Depth-16 cells in a node at `depth`.
fn cells(depth: u32) -> u64 {
    1u64 << (3 * (16 - depth.min(16)))
}

/// The largest log-odds difference found.
#[derive(Clone, Copy, Debug)]
struct Largest {
    diff: f32,
    a: f32,
    b: f32,
    center: [f64; 3],
    size: f64,
}

/// The comparison's tallies.
#[derive(Debug, Default)]
struct Tally {
    /// Pairs of overlapping leaves compared.
    pairs: u64,
    /// Of those, pairs with different log-odds, and their cells.
    value_differs: (u64, u64),
    /// Pairs that differ in occupancy, and their cells.
    occupancy_differs: (u64, u64),
    /// Cells known to both maps (those of the paired leaves).
    paired_cells: u64,
    /// Cells known to each map.
    known: [u64; 2],
    /// KL divergence, summed over cells.
    kld: f64,
    largest: Option<Largest>,
}

impl Tally {
    /// Compares leaf `leaf` of `a` with the node `b` holds over it (`b` a leaf at most as deep).
    fn pair(&mut self, a: &Map, b: &Map, leaf: &Leaf, first_value: f32, second_value: f32) {
        let n = cells(leaf.depth);
        self.pairs += 1;
        self.paired_cells += n;
        if first_value.to_bits() != second_value.to_bits() {
            self.value_differs.0 += 1;
            self.value_differs.1 += n;
        }
        if a.is_occupied(first_value) != b.is_occupied(second_value) {
            self.occupancy_differs.0 += 1;
            self.occupancy_differs.1 += n;
        }
        let (p1, p2) = (
            probability(first_value as f64),
            probability(second_value as f64),
        );
        self.kld += kld(p1, p2) * n as f64;
        let diff = (first_value - second_value).abs();
        if diff > self.largest.map_or(0.0, |l| l.diff) {
            self.largest = Some(Largest {
                diff,
                a: first_value,
                b: second_value,
                center: leaf.center,
                size: leaf.size,
            });
        }
    }
}

/// True when `map`'s node over `leaf`'s key at `depth` is a leaf (no node below it).
fn is_leaf_at(map: &Map, leaf: &Leaf, depth: u32) -> bool {
    depth >= 16
        || map
            .search(leaf.key, depth + 1)
            .is_some_and(|n| n.depth == depth)
}

/// Walks the leaves of `a`, pairing each with `b`'s node over it. With `first`, `a` is the
/// first map: equal-depth leaf pairs are counted here (and skipped in the other direction),
/// and the KL divergence is taken in compare_octrees' direction.
fn walk(a: &Map, b: &Map, first: bool, t: &mut Tally) {
    for leaf in a.leaves() {
        t.known[usize::from(!first)] += cells(leaf.depth);
        match b.search(leaf.key, leaf.depth) {
            None => {}
            Some(n) if n.depth < leaf.depth || (first && is_leaf_at(b, &leaf, n.depth)) => {
                if first {
                    t.pair(a, b, &leaf, leaf.log_odds, n.log_odds);
                } else {
                    t.pair(b, a, &leaf, n.log_odds, leaf.log_odds);
                }
            }
            // b is finer here: its own walk pairs its leaves with this one.
            Some(_) => {}
        }
    }
}

/// Runs `octobatch compare`.
pub fn run(args: &CompareArgs, out: &Output) -> Result<ExitCode> {
    let a = read_map(&args.first)?;
    let b = read_map(&args.second)?;
    let (ra, rb) = (a.resolution(), b.resolution());
    if (ra - rb).abs() > 1e-6 {
        return Err(Fail::new(format!(
            "the maps have different resolutions ({ra} and {rb} m): not comparable"
        )));
    }
    let mut t = Tally::default();
    walk(&a, &b, true, &mut t);
    walk(&b, &a, false, &mut t);
    let only = [t.known[0] - t.paired_cells, t.known[1] - t.paired_cells];
    let equal = ra == rb && t.value_differs.0 == 0 && only == [0, 0];
    let names = (args.first.display(), args.second.display());
    out.result(
        || {
            let mut s = format!(
                "{} and {}: {}\n",
                names.0,
                names.1,
                if equal { "equal" } else { "different" }
            );
            s += &format!(
                "  nodes: {} and {} ({} and {} leaves), resolution {ra} m\n",
                a.size(),
                b.size(),
                a.num_leaf_nodes(),
                b.num_leaf_nodes()
            );
            s += &format!(
                "  cells at full depth (compare_octrees' expanded leaves): {} and {}\n",
                t.known[0], t.known[1]
            );
            s += &format!(
                "  overlapping leaves compared: {}; log-odds differ in {} ({} cells), occupancy in {} ({} cells)\n",
                t.pairs, t.value_differs.0, t.value_differs.1, t.occupancy_differs.0, t.occupancy_differs.1
            );
            s += &format!(
                "  cells known only to the first: {}; only to the second: {}\n",
                only[0], only[1]
            );
            if let Some(l) = t.largest {
                s += &format!(
                    "  largest log-odds difference: {} ({} vs {}) at ({:.3}, {:.3}, {:.3}), cell size {} m\n",
                    l.diff, l.a, l.b, l.center[0], l.center[1], l.center[2], l.size
                );
            }
            s += &format!("  KLD: {}\n", t.kld);
            s
        },
        || {
            json!({
                "first": names.0.to_string(),
                "second": names.1.to_string(),
                "equal": equal,
                "resolution": ra,
                "nodes": [a.size(), b.size()],
                "leaves": [a.num_leaf_nodes(), b.num_leaf_nodes()],
                "cells": t.known,
                "pairs": t.pairs,
                "log_odds_differ": {"leaves": t.value_differs.0, "cells": t.value_differs.1},
                "occupancy_differs": {"leaves": t.occupancy_differs.0, "cells": t.occupancy_differs.1},
                "cells_only_first": only[0],
                "cells_only_second": only[1],
                "largest_difference": t.largest.map(|l| json!({
                    "log_odds": l.diff, "first": l.a, "second": l.b, "center": l.center, "size": l.size,
                })),
                "kld": t.kld,
            })
        },
    );
    Ok(if equal {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kld_is_zero_for_equal_probabilities_and_counts_cells() {
        assert_eq!(kld(0.3, 0.3), 0.0);
        assert!(kld(0.3, 0.6) > 0.0);
        assert_eq!(cells(16), 1);
        assert_eq!(cells(15), 8);
    }
}

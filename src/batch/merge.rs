//! The exact, lock-free merge of the threads' sets into one sorted batch.
//!
//! The occupied sets (small) are united first. Where the rays were cast into grids, the threads'
//! grids are united into the first one and its bricks taken out. The free bricks of all threads
//! (and of the grid) are then sorted by Morton code and cut into chunks at brick boundaries;
//! each chunk unites the masks of equal bricks, removes the occupied cells and writes its keys
//! into its own buffer, and the buffers are copied into place, so that chunks run in parallel and
//! the result is the same Morton-ordered set for every thread count.

use rayon::prelude::*;

use super::bricks::{brick_origin, count, for_each_key, subtract, BrickSet, Mask};
use super::grid::DenseGrid;
use super::part::Part;
use crate::key::OcTreeKey;

/// Scratch space of the merge, kept between scans.
#[derive(Debug, Default)]
pub(super) struct MergeScratch {
    occupied: BrickSet,
    order: Vec<(u64, u32)>,
    /// The bricks of the united grids, with their cells.
    grid: Vec<(u64, Mask)>,
    /// Free bricks of all parts: Morton code of the brick, part (or `parts.len()` for the grid),
    /// position in the part's free set (or in `grid`).
    entries: Vec<(u64, u32, u32)>,
    bounds: Vec<usize>,
    /// Each chunk's keys, in Morton order.
    chunks: Vec<Vec<OcTreeKey>>,
}

/// Below this many free bricks the merge runs on one thread.
const PARALLEL_BRICKS: usize = 4096;

/// Merges `parts` into `free` and `occupied`; returns the keys found by more than one part.
/// `grids` tells that the parts' grids hold free cells; `parallel` allows the merge to use the
/// current rayon pool.
pub(super) fn merge(
    parts: &mut [Part],
    grids: bool,
    parallel: bool,
    m: &mut MergeScratch,
    free: &mut Vec<OcTreeKey>,
    occupied: &mut Vec<OcTreeKey>,
) -> u64 {
    if let [part] = parts {
        if grids {
            part.grid.fold_into(&mut part.free);
        }
        part.occupied.sorted_keys_into(None, &mut m.order, occupied);
        part.free
            .sorted_keys_into(Some(&part.occupied), &mut m.order, free);
        return 0;
    }

    m.occupied.clear();
    let mut duplicates = 0u64;
    let mut found = 0usize;
    for part in parts.iter() {
        for (&brick, mask) in part.occupied.bricks().iter().zip(part.occupied.masks()) {
            m.occupied.or_mask(brick, mask);
            found += count(mask);
        }
    }
    duplicates += (found - m.occupied.len()) as u64;
    m.occupied.sorted_keys_into(None, &mut m.order, occupied);

    m.grid.clear();
    if grids {
        let (first, rest) = parts.split_first_mut().expect("several parts");
        let others: Vec<&DenseGrid> = rest.iter().map(|part| &part.grid).collect();
        duplicates += first.grid.absorb(&others, parallel);
        first.grid.bricks_into(parallel, &mut m.grid);
    }
    let parts = &*parts;
    m.entries.clear();
    m.entries.extend(
        m.grid
            .iter()
            .enumerate()
            .map(|(pos, (b, _))| (brick_origin(*b).morton(), parts.len() as u32, pos as u32)),
    );
    for (p, part) in parts.iter().enumerate() {
        m.entries.extend(
            part.free
                .bricks()
                .iter()
                .enumerate()
                .map(|(pos, &b)| (brick_origin(b).morton(), p as u32, pos as u32)),
        );
    }
    let parallel = parallel && m.entries.len() >= PARALLEL_BRICKS;
    if parallel {
        m.entries.par_sort_unstable_by_key(|e| e.0);
    } else {
        m.entries.sort_unstable_by_key(|e| e.0);
    }

    // Chunk boundaries at brick boundaries.
    let chunks = if parallel {
        16 * rayon::current_num_threads()
    } else {
        1
    };
    m.bounds.clear();
    m.bounds.push(0);
    for c in 1..chunks {
        let mut b = m.entries.len() * c / chunks;
        while b > 0 && b < m.entries.len() && m.entries[b].0 == m.entries[b - 1].0 {
            b += 1;
        }
        if b > *m.bounds.last().unwrap_or(&0) && b < m.entries.len() {
            m.bounds.push(b);
        }
    }
    m.bounds.push(m.entries.len());

    // Each chunk writes its keys into its own buffer in one pass; the buffers are then copied
    // into place.
    let ranges: Vec<(usize, usize)> = m.bounds.windows(2).map(|w| (w[0], w[1])).collect();
    if m.chunks.len() < ranges.len() {
        m.chunks.resize_with(ranges.len(), Vec::new);
    }
    let entries = &m.entries;
    let occ = &m.occupied;
    let grid = &m.grid;
    let run_chunk = |(&(a, b), out): (&(usize, usize), &mut Vec<OcTreeKey>)| {
        out.clear();
        let mut dup = 0u64;
        for_each_brick(parts, grid, &entries[a..b], occ, |brick, mask, d| {
            dup += d;
            for_each_key(brick, mask, |k| out.push(k));
        });
        dup
    };
    let chunks = &mut m.chunks[..ranges.len()];
    duplicates += if parallel {
        ranges
            .par_iter()
            .zip(chunks.par_iter_mut())
            .map(run_chunk)
            .sum::<u64>()
    } else {
        ranges
            .iter()
            .zip(chunks.iter_mut())
            .map(run_chunk)
            .sum::<u64>()
    };

    free.clear();
    free.resize(chunks.iter().map(Vec::len).sum(), OcTreeKey::default());
    let mut slices = Vec::with_capacity(chunks.len());
    let mut rest = free.as_mut_slice();
    for chunk in chunks.iter() {
        let (head, tail) = rest.split_at_mut(chunk.len());
        slices.push(head);
        rest = tail;
    }
    let copy = |(out, chunk): (&mut &mut [OcTreeKey], &Vec<OcTreeKey>)| out.copy_from_slice(chunk);
    if parallel {
        slices.par_iter_mut().zip(chunks.par_iter()).for_each(copy);
    } else {
        slices.iter_mut().zip(chunks.iter()).for_each(copy);
    }
    duplicates
}

/// Hands every distinct brick of the sorted `entries` to `visit`, with the union of its masks
/// over all parts (and the grid) minus the occupied cells, and the number of its keys found by
/// several parts.
fn for_each_brick(
    parts: &[Part],
    grid: &[(u64, Mask)],
    entries: &[(u64, u32, u32)],
    occupied: &BrickSet,
    mut visit: impl FnMut(u64, &Mask, u64),
) {
    let source = |&(_, p, pos): &(u64, u32, u32)| match parts.get(p as usize) {
        Some(part) => (
            part.free.bricks()[pos as usize],
            &part.free.masks()[pos as usize],
        ),
        None => (grid[pos as usize].0, &grid[pos as usize].1),
    };
    let mut i = 0;
    while i < entries.len() {
        let code = entries[i].0;
        let brick = source(&entries[i]).0;
        let mut seen: Mask = [0; 8];
        let mut twice: Mask = [0; 8];
        while i < entries.len() && entries[i].0 == code {
            let mask = source(&entries[i]).1;
            for w in 0..8 {
                twice[w] |= seen[w] & mask[w];
                seen[w] |= mask[w];
            }
            i += 1;
        }
        subtract(&mut seen, &occupied.mask_of(brick));
        visit(brick, &seen, count(&twice) as u64);
    }
}

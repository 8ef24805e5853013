//! The exact, lock-free merge of the threads' sets into one sorted batch.
//!
//! The occupied sets (small) are united first, beside the free cells of the threads' grids
//! (where rays were cast into grids), which are united and taken out row of bricks by row of
//! bricks. The free bricks of all threads and of the grids are then sorted by Morton code and
//! cut into chunks at brick boundaries. A first pass over the chunks counts each chunk's keys
//! (the union of the masks of equal bricks, less the occupied cells), so that the second pass
//! writes every chunk's keys straight into its place in the batch. Chunks run in parallel and the
//! result is the same Morton-ordered set for every thread count.

use std::mem::MaybeUninit;

use rayon::prelude::*;

use super::bricks::{brick_origin, count, for_each_key, subtract, BrickSet, Mask};
use super::grid::DenseGrid;
use super::part::Part;
use crate::key::OcTreeKey;

/// A free brick to merge: the Morton code of its first key, its source (a part, or `parts.len()`
/// plus a range of grid rows) and its position there.
type Entry = (u64, u32, u32);

/// Scratch space of the merge, kept between scans.
#[derive(Debug, Default)]
pub(super) struct MergeScratch {
    occupied: BrickSet,
    /// The occupied cells found by more than one part.
    occupied_twice: BrickSet,
    order: Vec<(u64, u32)>,
    /// The bricks of the united grids, with their cells, per range of rows of bricks.
    rows: Vec<Vec<(u64, Mask)>>,
    /// Free bricks of all parts and grid rows.
    entries: Vec<Entry>,
    /// Entries where chunks start, and the end.
    bounds: Vec<usize>,
    /// Keys and cross-part duplicates per chunk.
    counts: Vec<(usize, u64)>,
}

/// Below this many free bricks, the keys are counted and written on one thread.
const PARALLEL_BRICKS: usize = 256;

/// Below this many free bricks they are sorted on one thread.
const PARALLEL_SORT: usize = 1 << 16;

/// Bricks per chunk, at least, where the merge runs in parallel.
const CHUNK_BRICKS: usize = 32;

/// Merges `parts` into `free` and `occupied`; returns the keys found by more than one part (free
/// cells found free by several parts, and occupied cells found occupied by several parts).
/// `grids` tells that the parts' grids hold free cells; `parallel` allows the merge to use the
/// current rayon pool.
pub(super) fn merge(
    parts: &[Part],
    grids: bool,
    parallel: bool,
    m: &mut MergeScratch,
    free: &mut Vec<OcTreeKey>,
    occupied: &mut Vec<OcTreeKey>,
) -> u64 {
    let MergeScratch {
        occupied: united,
        occupied_twice,
        order,
        rows,
        entries,
        bounds,
        counts,
    } = m;
    let grids: Vec<&DenseGrid> = match grids {
        true => parts.iter().map(|part| &part.grid).collect(),
        false => Vec::new(),
    };
    let mut unite_occupied = || -> u64 {
        if let [part] = parts {
            part.occupied.sorted_keys_into(None, order, occupied);
            return 0;
        }
        united.clear();
        occupied_twice.clear();
        for part in parts {
            for (&brick, mask) in part.occupied.bricks().iter().zip(part.occupied.masks()) {
                let mut again = united.mask_of(brick);
                again.iter_mut().zip(mask).for_each(|(a, m)| *a &= m);
                if again != [0; 8] {
                    occupied_twice.or_mask(brick, &again);
                }
                united.or_mask(brick, mask);
            }
        }
        united.sorted_keys_into(None, order, occupied);
        occupied_twice.len() as u64
    };
    // Ranges of rows of bricks of the grids, several per thread.
    let grid_rows = grids.first().map_or(0, |grid| grid.brick_rows());
    let ranges = match parallel {
        true => (8 * rayon::current_num_threads()).min(grid_rows),
        false => grid_rows.min(1),
    };
    if rows.len() < ranges {
        rows.resize_with(ranges, Vec::new);
    }
    let rows = &mut rows[..ranges];
    let unite_rows = |scratch: &mut Vec<Mask>, (r, out): (usize, &mut Vec<(u64, Mask)>)| {
        out.clear();
        let range = grid_rows * r / ranges..grid_rows * (r + 1) / ranges;
        DenseGrid::union_rows(&grids, range, scratch, out)
    };
    let mut duplicates = if parallel {
        let (occupied, grid) = rayon::join(unite_occupied, || {
            let rows = rows.par_iter_mut().enumerate();
            rows.map_init(Vec::new, unite_rows).sum::<u64>()
        });
        occupied + grid
    } else {
        let mut scratch = Vec::new();
        let rows = rows.iter_mut().enumerate();
        unite_occupied() + rows.map(|r| unite_rows(&mut scratch, r)).sum::<u64>()
    };
    let occupied = if parts.len() == 1 {
        &parts[0].occupied
    } else {
        &*united
    };
    let sources = Sources { parts, rows };

    entries.clear();
    for (p, part) in parts.iter().enumerate() {
        entries.extend(
            part.free
                .bricks()
                .iter()
                .enumerate()
                .map(|(pos, &b)| (brick_origin(b).morton(), p as u32, pos as u32)),
        );
    }
    for (row, bricks) in sources.rows.iter().enumerate() {
        let source = (parts.len() + row) as u32;
        entries.extend(
            bricks
                .iter()
                .enumerate()
                .map(|(pos, (b, _))| (brick_origin(*b).morton(), source, pos as u32)),
        );
    }
    let parallel = parallel && entries.len() >= PARALLEL_BRICKS;
    if parallel && entries.len() >= PARALLEL_SORT {
        entries.par_sort_unstable_by_key(|e| e.0);
    } else {
        entries.sort_unstable_by_key(|e| e.0);
    }

    // Chunk boundaries at brick boundaries.
    let chunks = match parallel {
        true => (16 * rayon::current_num_threads()).min(entries.len() / CHUNK_BRICKS),
        false => 1,
    };
    bounds.clear();
    bounds.push(0);
    for c in 1..chunks {
        let mut b = entries.len() * c / chunks;
        while b > 0 && b < entries.len() && entries[b].0 == entries[b - 1].0 {
            b += 1;
        }
        if b > *bounds.last().unwrap_or(&0) && b < entries.len() {
            bounds.push(b);
        }
    }
    bounds.push(entries.len());
    let ranges: Vec<&[Entry]> = bounds.windows(2).map(|w| &entries[w[0]..w[1]]).collect();

    // First pass: each chunk's keys and cross-part duplicates.
    let count_chunk = |chunk: &&[Entry]| {
        let (mut keys, mut twice) = (0, 0);
        sources.for_each_brick(chunk, occupied, |_, mask, d| {
            keys += count(mask);
            twice += d;
        });
        (keys, twice)
    };
    match parallel {
        true => ranges.par_iter().map(count_chunk).collect_into_vec(counts),
        false => {
            counts.clear();
            counts.extend(ranges.iter().map(count_chunk));
        }
    }
    duplicates += counts.iter().map(|c| c.1).sum::<u64>();

    // Second pass: each chunk writes its keys into its own part of `free`.
    let total: usize = counts.iter().map(|c| c.0).sum();
    free.clear();
    free.reserve(total);
    let mut slices = Vec::with_capacity(counts.len());
    let mut rest = &mut free.spare_capacity_mut()[..total];
    for &(n, _) in counts.iter() {
        let (head, tail) = rest.split_at_mut(n);
        slices.push(head);
        rest = tail;
    }
    let write_chunk = |(chunk, out): (&&[Entry], &mut &mut [MaybeUninit<OcTreeKey>])| {
        let mut slots = out.iter_mut();
        sources.for_each_brick(chunk, occupied, |brick, mask, _| {
            for_each_key(brick, mask, |key| {
                slots.next().expect("a counted key").write(key);
            })
        });
        assert!(slots.next().is_none(), "every counted key written");
    };
    match parallel {
        true => ranges
            .par_iter()
            .zip(slices.par_iter_mut())
            .for_each(write_chunk),
        false => ranges.iter().zip(slices.iter_mut()).for_each(write_chunk),
    }
    // SAFETY: the slices cover the first `total` elements of `free`'s spare capacity, and every
    // element of every slice was written (checked by the assertions above, before this line).
    unsafe { free.set_len(total) };
    duplicates
}

/// Where the merge's entries point: the parts' free sets and the grids' rows of bricks.
struct Sources<'a> {
    parts: &'a [Part],
    rows: &'a [Vec<(u64, Mask)>],
}

impl Sources<'_> {
    /// The packed brick and the cells of an entry.
    fn brick(&self, &(_, source, pos): &Entry) -> (u64, &Mask) {
        let pos = pos as usize;
        match self.parts.get(source as usize) {
            Some(part) => (part.free.bricks()[pos], &part.free.masks()[pos]),
            None => {
                let (brick, mask) = &self.rows[source as usize - self.parts.len()][pos];
                (*brick, mask)
            }
        }
    }

    /// Hands every distinct brick of the sorted `entries` to `visit`, with the union of its
    /// masks minus the occupied cells, and the number of its keys found by several sources.
    fn for_each_brick(
        &self,
        entries: &[Entry],
        occupied: &BrickSet,
        mut visit: impl FnMut(u64, &Mask, u64),
    ) {
        let mut i = 0;
        while i < entries.len() {
            let code = entries[i].0;
            let (brick, first) = self.brick(&entries[i]);
            let mut seen = *first;
            let mut twice: Mask = [0; 8];
            i += 1;
            while i < entries.len() && entries[i].0 == code {
                let mask = self.brick(&entries[i]).1;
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
}

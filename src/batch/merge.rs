//! The exact, lock-free merge of the threads' sets into one sorted batch.
//!
//! The occupied sets (small) are united first, beside the free cells of the threads' grids
//! (where rays were cast into grids), which are united and taken out row of bricks by row of
//! bricks. The free bricks of all threads and of the grids are then sorted by Morton code and
//! cut into chunks at brick boundaries. A first pass over the chunks counts each chunk's keys
//! and bricks (the union of the masks of equal bricks, less the occupied cells), so that the
//! second pass writes every chunk's bricks, and its keys where they are listed, straight into
//! their place in the batch. Chunks run in parallel and the result is the same Morton-ordered set
//! for every thread count.

use std::sync::atomic::{AtomicU64, Ordering};

use super::bricks::{
    brick_origin, count, for_each_morton_key, subtract, to_morton, BrickSet, Mask,
};
use super::grid::DenseGrid;
use super::part::Part;
use super::team::Team;
use super::FreeBrick;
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
    /// The united grids, per range of rows of bricks.
    rows: Vec<GridRows>,
    /// Free bricks of all parts and grid rows.
    entries: Vec<Entry>,
    /// Entries where chunks start, and the end.
    bounds: Vec<usize>,
    /// Keys, bricks with keys and cross-part duplicates per chunk.
    counts: Vec<(usize, usize, u64)>,
}

/// The bricks of one range of rows of the united grids, with their cells, and the scratch space
/// of their union.
#[derive(Debug, Default)]
struct GridRows {
    bricks: Vec<(u64, Mask)>,
    scratch: Vec<Mask>,
}

/// Below this many free bricks, the keys are counted and written on one thread.
const PARALLEL_BRICKS: usize = 256;

/// Below this many free bricks they are sorted on one thread; above, in one run per thread
/// first, which a merging sort then joins.
const PARALLEL_SORT: usize = 1 << 16;

/// Bricks per chunk, at least, where the merge runs in parallel.
const CHUNK_BRICKS: usize = 32;

/// Merges `parts` into `free_bricks`, the free keys brick by brick (also listed in `free`, where
/// given), and `occupied`; returns the keys found by more than one part (free cells found free by
/// several parts, and occupied cells found occupied by several parts) and the free keys. The
/// free cells of the parts' grids count where the grids cover a box. The merge runs on `team`.
pub(super) fn merge(
    parts: &[Part],
    team: &Team,
    m: &mut MergeScratch,
    free: Option<&mut Vec<OcTreeKey>>,
    free_bricks: &mut Vec<FreeBrick>,
    occupied: &mut Vec<OcTreeKey>,
) -> (u64, usize) {
    let MergeScratch {
        occupied: united,
        occupied_twice,
        order,
        rows,
        entries,
        bounds,
        counts,
    } = m;
    let grids: Vec<&DenseGrid> = parts
        .iter()
        .map(|part| &part.grid)
        .filter(|grid| grid.key_box().is_some())
        .collect();
    let grid_rows = grids.first().map_or(0, |grid| grid.brick_rows());
    let rows = row_ranges(rows, grid_rows, team);
    let unite_occupied = || unite_occupied(parts, united, occupied_twice, order, occupied);
    let mut duplicates = unite(unite_occupied, &grids, grid_rows, rows, team);
    let occupied = if parts.len() == 1 {
        &parts[0].occupied
    } else {
        &*united
    };
    let sources = Sources { parts, rows };
    sources.sorted_entries(entries, team);
    let chunks = match team.threads() > 1 && entries.len() >= PARALLEL_BRICKS {
        true => (16 * team.threads()).min(entries.len() / CHUNK_BRICKS),
        false => 1,
    };
    chunk_bounds(entries, chunks, bounds);
    let ranges: Vec<&[Entry]> = bounds.windows(2).map(|w| &entries[w[0]..w[1]]).collect();
    duplicates += sources.count_chunks(&ranges, occupied, team, counts);
    sources.write_chunks(&ranges, occupied, counts, team, free, free_bricks);
    (duplicates, counts.iter().map(|c| c.0).sum())
}

/// Unites the occupied sets of `parts` into `occupied`, sorted (through `united`, where there are
/// several parts); returns the occupied cells found by more than one part, which `twice`
/// collects.
fn unite_occupied(
    parts: &[Part],
    united: &mut BrickSet,
    twice: &mut BrickSet,
    order: &mut Vec<(u64, u32)>,
    occupied: &mut Vec<OcTreeKey>,
) -> u64 {
    if let [part] = parts {
        part.occupied.sorted_keys_into(None, order, occupied);
        return 0;
    }
    united.clear();
    twice.clear();
    for part in parts {
        for (&brick, mask) in part.occupied.bricks().iter().zip(part.occupied.masks()) {
            let mut again = united.mask_of(brick);
            again.iter_mut().zip(mask).for_each(|(a, m)| *a &= m);
            if again != [0; 8] {
                twice.or_mask(brick, &again);
            }
            united.or_mask(brick, mask);
        }
    }
    united.sorted_keys_into(None, order, occupied);
    twice.len() as u64
}

/// The ranges of the grids' `grid_rows` rows of bricks to unite, each with its bricks and
/// scratch space from `rows`: several per thread on a team, one on a single thread, none without
/// rows.
fn row_ranges<'a>(
    rows: &'a mut Vec<GridRows>,
    grid_rows: usize,
    team: &Team,
) -> &'a mut [GridRows] {
    let ranges = match team.threads() > 1 {
        true => (8 * team.threads()).min(grid_rows),
        false => grid_rows.min(1),
    };
    if rows.len() < ranges {
        rows.resize_with(ranges, Default::default);
    }
    &mut rows[..ranges]
}

/// The first step of the merge, on `team`: `unite_occupied` (task 0) beside the union of
/// `grids` (of `grid_rows` rows of bricks), one task per range of rows in `rows` (see
/// [`row_ranges`]), which each collect their bricks. Returns the cells found by more than one
/// part.
fn unite(
    unite_occupied: impl FnOnce() -> u64 + Send,
    grids: &[&DenseGrid],
    grid_rows: usize,
    rows: &mut [GridRows],
    team: &Team,
) -> u64 {
    let ranges = rows.len();
    let mut tasks: Vec<Unite<_>> = std::iter::once(Unite::Occupied(Some(unite_occupied)))
        .chain(rows.iter_mut().map(Unite::Rows))
        .collect();
    let duplicates = AtomicU64::new(0);
    team.for_each_mut(&mut tasks, |t, task| {
        let found = match task {
            Unite::Occupied(unite) => unite.take().map_or(0, |unite| unite()),
            Unite::Rows(rows) => {
                rows.bricks.clear();
                let range = grid_rows * (t - 1) / ranges..grid_rows * t / ranges;
                DenseGrid::union_rows(grids, range, &mut rows.scratch, &mut rows.bricks)
            }
        };
        duplicates.fetch_add(found, Ordering::Relaxed);
    });
    duplicates.into_inner()
}

/// Cuts the sorted `entries` into at most `chunks` chunks at brick boundaries: `bounds` gets the
/// entries where chunks start, and the end.
fn chunk_bounds(entries: &[Entry], chunks: usize, bounds: &mut Vec<usize>) {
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
}

/// A task of the first step of the merge: uniting the occupied sets, or a range of grid rows.
enum Unite<'a, F> {
    Occupied(Option<F>),
    Rows(&'a mut GridRows),
}

/// Sorts `entries` by Morton code, on `team` where they are many.
fn sort(entries: &mut [Entry], team: &Team) {
    if team.threads() > 1 && entries.len() >= PARALLEL_SORT {
        let run = entries.len().div_ceil(team.threads());
        let mut runs: Vec<&mut [Entry]> = entries.chunks_mut(run).collect();
        team.for_each_mut(&mut runs, |_, run| run.sort_unstable_by_key(|e| e.0));
        // The stable sort finds the sorted runs and merges them.
        entries.sort_by_key(|e| e.0);
    } else {
        entries.sort_unstable_by_key(|e| e.0);
    }
}

/// Where the merge's entries point: the parts' free sets and the grids' rows of bricks.
struct Sources<'a> {
    parts: &'a [Part],
    rows: &'a [GridRows],
}

impl Sources<'_> {
    /// Fills `entries` with every free brick of the parts and of the grids' rows, sorted by
    /// Morton code (on `team` where they are many).
    fn sorted_entries(&self, entries: &mut Vec<Entry>, team: &Team) {
        entries.clear();
        let bricks = self
            .parts
            .iter()
            .map(|p| p.free.bricks().len())
            .sum::<usize>()
            + self.rows.iter().map(|r| r.bricks.len()).sum::<usize>();
        crate::memory::reserve_or_unwind(entries, bricks, "the free bricks' order");
        for (p, part) in self.parts.iter().enumerate() {
            entries.extend(
                part.free
                    .bricks()
                    .iter()
                    .enumerate()
                    .map(|(pos, &b)| (brick_origin(b).morton(), p as u32, pos as u32)),
            );
        }
        for (row, rows) in self.rows.iter().enumerate() {
            let source = (self.parts.len() + row) as u32;
            entries.extend(
                rows.bricks
                    .iter()
                    .enumerate()
                    .map(|(pos, (b, _))| (brick_origin(*b).morton(), source, pos as u32)),
            );
        }
        sort(entries, team);
    }

    /// The first pass over the chunks `ranges` of the sorted entries, on `team`: sets `counts`
    /// to each chunk's keys (less the `occupied` cells), bricks with keys and cross-part
    /// duplicates; returns the duplicates of all chunks.
    fn count_chunks(
        &self,
        ranges: &[&[Entry]],
        occupied: &BrickSet,
        team: &Team,
        counts: &mut Vec<(usize, usize, u64)>,
    ) -> u64 {
        counts.clear();
        counts.resize(ranges.len(), (0, 0, 0));
        team.for_each_mut(counts, |c, (keys, bricks, twice)| {
            self.for_each_brick(ranges[c], occupied, |_, _, mask, d| {
                let n = count(mask);
                *keys += n;
                *bricks += (n > 0) as usize;
                *twice += d;
            });
        });
        counts.iter().map(|c| c.2).sum()
    }

    /// The second pass, on `team`: each chunk of `ranges` writes its bricks with keys (less the
    /// `occupied` cells) and, where `free` is given, its keys, as many as `counts` says, into its
    /// own parts of `free_bricks` and `free`, which end up holding all of them in order.
    fn write_chunks(
        &self,
        ranges: &[&[Entry]],
        occupied: &BrickSet,
        counts: &[(usize, usize, u64)],
        team: &Team,
        mut free: Option<&mut Vec<OcTreeKey>>,
        free_bricks: &mut Vec<FreeBrick>,
    ) {
        let bricks = split_spare(
            free_bricks,
            counts.iter().map(|c| c.1),
            "the batch's bricks",
        );
        // Each chunk's bricks, and its keys where they are listed.
        let mut keys = free
            .as_deref_mut()
            .map(|free| split_spare(free, counts.iter().map(|c| c.0), "the batch's free keys"))
            .unwrap_or_default()
            .into_iter();
        let mut outs: Vec<_> = bricks.into_iter().map(|b| (b, keys.next())).collect();
        team.for_each_mut(&mut outs, |c, (bricks, keys)| {
            let mut bricks = bricks.iter_mut();
            let mut keys = keys.as_mut().map(|k| k.iter_mut());
            self.for_each_brick(ranges[c], occupied, |code, brick, mask, _| {
                if *mask == [0; 8] {
                    return;
                }
                let morton = to_morton(mask);
                bricks
                    .next()
                    .expect("a counted brick")
                    .write((code, morton));
                if let Some(keys) = &mut keys {
                    for_each_morton_key(brick, &morton, |key| {
                        keys.next().expect("a counted key").write(key);
                    })
                }
            });
            assert!(bricks.next().is_none(), "every counted brick written");
            assert!(
                keys.is_none_or(|mut k| k.next().is_none()),
                "every counted key written"
            );
        });
        let (total_keys, total_bricks) = counts.iter().fold((0, 0), |(k, b), c| (k + c.0, b + c.1));
        // SAFETY: the slices cover the first `total_bricks` elements of `free_bricks`' spare
        // capacity and the first `total_keys` of `free`'s, where given, and every element of every
        // slice was written (checked by the assertions above, before these lines).
        unsafe {
            free_bricks.set_len(total_bricks);
            if let Some(free) = free {
                free.set_len(total_keys);
            }
        }
    }

    /// The packed brick and the cells of an entry.
    fn brick(&self, &(_, source, pos): &Entry) -> (u64, &Mask) {
        let pos = pos as usize;
        match self.parts.get(source as usize) {
            Some(part) => (part.free.bricks()[pos], &part.free.masks()[pos]),
            None => {
                let (brick, mask) = &self.rows[source as usize - self.parts.len()].bricks[pos];
                (*brick, mask)
            }
        }
    }

    /// Hands every distinct brick of the sorted `entries` to `visit`: the Morton code of its
    /// first cell, the packed brick, the union of its masks minus the occupied cells, and the
    /// number of its keys found by several sources.
    fn for_each_brick(
        &self,
        entries: &[Entry],
        occupied: &BrickSet,
        mut visit: impl FnMut(u64, u64, &Mask, u64),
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
            visit(code, brick, &seen, count(&twice) as u64);
        }
    }
}

/// Empties `v` and cuts the first `sum(lengths)` elements of its spare capacity into slices of
/// `lengths`, in order, for writing them in parallel.
fn split_spare<'v, T>(
    v: &'v mut Vec<T>,
    lengths: impl Iterator<Item = usize> + Clone,
    what: &str,
) -> Vec<&'v mut [std::mem::MaybeUninit<T>]> {
    v.clear();
    let total = lengths.clone().sum();
    crate::memory::reserve_or_unwind(v, total, what);
    let mut rest = &mut v.spare_capacity_mut()[..total];
    let mut slices = Vec::new();
    for n in lengths {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(n);
        slices.push(head);
        rest = tail;
    }
    slices
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    // Too many entries for Miri; the ffi tests' batches run the merge there.
    #[cfg_attr(miri, ignore)]
    fn many_entries_sort_on_a_team_as_on_one_thread() {
        let mut x: u64 = 3;
        let entries: Vec<Entry> = (0..PARALLEL_SORT as u32 * 3 + 17)
            .map(|i| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (x >> 44, i % 7, i)
            })
            .collect();
        let mut serial = entries.clone();
        serial.sort_unstable_by_key(|e| e.0);
        for threads in [1, 2, 3, 8] {
            let mut sorted = entries.clone();
            sort(&mut sorted, &Team::new(threads).unwrap());
            assert!(sorted.iter().map(|e| e.0).eq(serial.iter().map(|e| e.0)));
            sorted.sort_unstable();
            let mut all = entries.clone();
            all.sort_unstable();
            assert_eq!(sorted, all, "{threads} threads: the same entries");
        }
    }
}

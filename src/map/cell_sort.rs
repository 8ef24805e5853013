//! Sorting ray updates `morton << 1 | hit` by cell, stably (each cell's updates keep their
//! order), on one thread or on a team.
//!
//! One thread: an LSD radix sort, three passes of 16 bits over the 48-bit Morton codes. A team:
//! a sample sort. Splitters drawn from the updates cut the Morton range into a few buckets per
//! thread; each part of the input (the parts are in order) counts and then scatters its updates
//! into their buckets, parts in order within each bucket, which keeps every cell's updates in
//! order; then the buckets are radix-sorted on the team. A cell's updates all fall into one
//! bucket.

use crate::batch::Team;

/// Fewest updates worth sorting on a team (the unit tests sort small chunks on it too).
const MIN_PARALLEL: usize = if cfg!(test) { 64 } else { 1 << 16 };
/// Buckets per thread of the sample sort.
const BUCKETS_PER_THREAD: usize = 4;
/// Samples per bucket drawn for the splitters.
const SAMPLES_PER_BUCKET: usize = 32;

/// Sorts `updates` by Morton code, stably, through `scratch` (an LSD radix sort).
pub(crate) fn sort_by_cell(updates: &mut [u64], scratch: &mut Vec<u64>) {
    const BITS: u32 = 16;
    const MASK: u64 = (1 << BITS) - 1;
    let n = updates.len();
    let mut counts = vec![[0u32; 1 << BITS]; 48_usize.div_ceil(BITS as usize)];
    for &u in updates.iter() {
        for (pass, c) in counts.iter_mut().enumerate() {
            c[((u >> (1 + BITS * pass as u32)) & MASK) as usize] += 1;
        }
    }
    scratch.clear();
    scratch.resize(n, 0);
    // The data go back and forth between `updates` and `scratch`; `in_scratch` says where.
    let mut in_scratch = false;
    for (pass, c) in counts.iter_mut().enumerate() {
        if c.iter().any(|&k| k as usize == n) {
            continue; // one digit for all: the pass would change nothing
        }
        let mut start = 0u32;
        for k in c.iter_mut() {
            (*k, start) = (start, start + *k);
        }
        let shift = 1 + BITS * pass as u32;
        let (src, dst): (&[u64], &mut [u64]) = if in_scratch {
            (&scratch[..], &mut *updates)
        } else {
            (&*updates, &mut scratch[..])
        };
        for &u in src {
            let d = &mut c[((u >> shift) & MASK) as usize];
            dst[*d as usize] = u;
            *d += 1;
        }
        in_scratch = !in_scratch;
    }
    if in_scratch {
        updates.copy_from_slice(scratch);
    }
}

/// The updates of `parts` (in order) into `out`, sorted by Morton code, stably, on `team`.
pub(crate) fn sort_parts_by_cell(team: &Team, parts: &[Vec<u64>], out: &mut Vec<u64>) {
    let n: usize = parts.iter().map(Vec::len).sum();
    out.clear();
    crate::memory::reserve_or_unwind(out, n, "the ray updates");
    if n < MIN_PARALLEL || team.threads() == 1 {
        for p in parts {
            out.extend_from_slice(p);
        }
        return sort_by_cell(out, &mut Vec::new());
    }
    // Splitters: every bucket holds the codes up to its splitter (the last: the rest).
    let buckets = team.threads() * BUCKETS_PER_THREAD;
    let samples = buckets * SAMPLES_PER_BUCKET;
    let all = || parts.iter().flatten();
    let mut sample: Vec<u64> = all()
        .step_by((n / samples).max(1))
        .map(|&u| u >> 1)
        .collect();
    sample.sort_unstable();
    let splitters: Vec<u64> = (1..buckets)
        .map(|j| sample[j * sample.len() / buckets])
        .collect();
    // (A count, not a binary search: no branches to mispredict.)
    let bucket = |u: u64| {
        splitters
            .iter()
            .map(|&s| usize::from(s < u >> 1))
            .sum::<usize>()
    };
    // Each part's count per bucket, then where its run of each bucket starts.
    let mut counts: Vec<(&Vec<u64>, Vec<usize>)> =
        parts.iter().map(|p| (p, vec![0; buckets])).collect();
    team.for_each_mut(&mut counts, |_, (p, c)| {
        for &u in p.iter() {
            c[bucket(u)] += 1;
        }
    });
    out.resize(n, 0);
    let mut rest: &mut [u64] = out;
    let mut runs: Vec<Vec<&mut [u64]>> =
        parts.iter().map(|_| Vec::with_capacity(buckets)).collect();
    let mut bucket_lens = vec![0; buckets];
    for (b, len) in bucket_lens.iter_mut().enumerate() {
        for (p, (_, c)) in counts.iter().enumerate() {
            let (run, tail) = std::mem::take(&mut rest).split_at_mut(c[b]);
            runs[p].push(run);
            rest = tail;
            *len += c[b];
        }
    }
    let mut scatter: Vec<(&Vec<u64>, Vec<&mut [u64]>)> = parts.iter().zip(runs).collect();
    team.for_each_mut(&mut scatter, |_, (p, runs)| {
        let mut at = vec![0usize; runs.len()];
        for &u in p.iter() {
            let b = bucket(u);
            runs[b][at[b]] = u;
            at[b] += 1;
        }
    });
    // The buckets, each sorted on its own.
    let mut rest: &mut [u64] = out;
    let mut sorts: Vec<&mut [u64]> = Vec::with_capacity(buckets);
    for &len in &bucket_lens {
        let (b, tail) = std::mem::take(&mut rest).split_at_mut(len);
        sorts.push(b);
        rest = tail;
    }
    team.for_each_mut(&mut sorts, |_, b| sort_by_cell(b, &mut Vec::new()));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Rng;

    /// Updates with many repeated cells, in a few clusters of Morton codes.
    fn updates(rng: &mut Rng, n: usize) -> Vec<u64> {
        (0..n)
            .map(|i| {
                let cluster = rng.below(5) << 40;
                let cell = cluster | rng.below(1 << (4 + 4 * (i % 5)));
                cell << 1 | rng.below(2)
            })
            .collect()
    }

    #[test]
    #[cfg_attr(miri, ignore = "safe code only, and slow under Miri")]
    fn both_sorts_are_the_stable_sort() {
        let mut rng = Rng(5);
        let team = Team::new(3).unwrap();
        for n in [0, 1, 7, 1000, MIN_PARALLEL + 3, 300_000] {
            let all = updates(&mut rng, n);
            let mut expected = all.clone();
            expected.sort_by_key(|u| u >> 1); // stable
            let mut one = all.clone();
            sort_by_cell(&mut one, &mut Vec::new());
            assert_eq!(one, expected, "{n} updates, one thread");
            let cuts = [0, n / 5, n / 5, n / 2, n];
            let parts: Vec<Vec<u64>> = cuts.windows(2).map(|w| all[w[0]..w[1]].to_vec()).collect();
            let mut out = Vec::new();
            sort_parts_by_cell(&team, &parts, &mut out);
            assert_eq!(out, expected, "{n} updates, a team");
        }
    }
}

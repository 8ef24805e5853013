//! Applying a batch in parallel over disjoint subtrees, with the serial result.
//!
//! The keys (in Morton order) are cut into *tasks*: subtrees, each at its own depth, whose keys
//! are contiguous runs of both key lists, split until each holds a fair share of the work. Then:
//!
//! 1. **Top, serial.** For each task the path from the root to the subtree's root is made to exist
//!    as OctoMap's first walk into that subtree would make it: missing nodes are created, pruned
//!    leaves expanded, except where every key of the task would return early at a pruned leaf
//!    (then the task is dropped, as OctoMap leaves the leaf alone).
//! 2. **Subtrees, parallel.** Each task runs the [`Walker`] on its subtree through a
//!    [`TaskStore`]: it updates its subtree's blocks in place, and writes the blocks it creates
//!    into free blocks of the arena or into the arena's reserved room beyond its blocks, claimed
//!    a few at a time ([`Room`]), where they stay.
//! 3. **Merge, serial.** The arena counts the room the tasks claimed; the subtree roots go back
//!    into their parents; change detection records are applied.
//! 4. **Top, serial.** The nodes above the subtrees that a walk went through are finalized, deepest
//!    first, exactly as the deferred walker finalizes its path.
//!
//! Nothing in a subtree depends on another subtree's keys (each update depends only on its own
//! cell), so the tree equals the serial apply's for every thread count.

use super::pages::{grow, trim, trim_vec};
use super::store::{
    no_data, Arena, Block, FreePool, Nodes, Payload, Room, SharedBlocks, Store, TaskStore, EMPTY,
    LEAF, MAX_BLOCKS, ROOM_RUN,
};
use super::update::{apply_keys, child_index, finalize, Bounds, Changes, FreeCells, Mode, Walker};
use crate::batch::Team;
use crate::key::{shared_depth, OcTreeKey, TREE_DEPTH};

/// Subtrees are not cut deeper than this.
const MAX_SPLIT_DEPTH: u32 = 13;
/// Fewest keys worth a task of its own.
pub(crate) const MIN_TASK_KEYS: usize = 2048;
/// Tasks per thread to aim for: the team's members take them one at a time, which balances them.
const TASKS_PER_THREAD: usize = 8;

/// The keys an apply writes.
#[derive(Clone, Copy)]
pub(crate) enum Keys<'k> {
    /// Free keys (each a miss) and occupied keys (each a hit), each ascending in Morton order,
    /// none in both: a batch.
    Batch {
        free: FreeCells<'k>,
        occupied: &'k [OcTreeKey],
    },
    /// Updates `morton << 1 | hit`, stably sorted by Morton code (each cell's in their order):
    /// `insertPointCloudRays`.
    Updates(&'k [u64]),
}

impl Keys<'_> {
    /// The two lists (for updates: the updates, then none).
    fn lists(&self) -> [ListRef<'_>; 2] {
        match *self {
            Keys::Batch { free, occupied } => [ListRef::Free(free), ListRef::Keys(occupied)],
            Keys::Updates(u) => [ListRef::Updates(u), ListRef::Updates(&[])],
        }
    }
}

/// One of an apply's lists, for cutting it by Morton code.
#[derive(Clone, Copy)]
enum ListRef<'k> {
    Free(FreeCells<'k>),
    Keys(&'k [OcTreeKey]),
    Updates(&'k [u64]),
}

/// The keys a brick of free keys counts as, where tasks are cut by their keys: about what a
/// batch's bricks hold (20 to 70 on the corridor scans, more where the cells are smaller).
const BRICK_KEYS: usize = 32;

impl ListRef<'_> {
    fn len(&self) -> usize {
        match self {
            ListRef::Free(f) => f.len(),
            ListRef::Keys(k) => k.len(),
            ListRef::Updates(u) => u.len(),
        }
    }

    /// The keys that `n` entries count as.
    fn keys(&self, n: usize) -> usize {
        match self {
            ListRef::Free(FreeCells::Bricks(_)) => n * BRICK_KEYS,
            _ => n,
        }
    }

    /// The Morton code of entry `i` (of a brick: its first cell's).
    fn morton(&self, i: usize) -> u64 {
        match self {
            ListRef::Free(f) => f.morton(i),
            ListRef::Keys(k) => k[i].morton(),
            ListRef::Updates(u) => u[i] >> 1,
        }
    }

    /// The end of the entries of `range` whose child index at depth `d` is at most `g` (they
    /// come first: the list is in Morton order).
    fn cut(&self, range: std::ops::Range<usize>, d: u32, g: usize) -> usize {
        let (mut lo, mut hi) = (range.start, range.end);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if child_index(self.morton(mid), d) <= g {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// One subtree's share of the keys: a run of each list.
#[derive(Clone, Debug)]
struct Task {
    /// A Morton code of the subtree (any of its keys).
    prefix: u64,
    /// Depth of the subtree's root.
    depth: u32,
    /// Its entries of the first and the second list.
    runs: [std::ops::Range<usize>; 2],
}

impl Task {
    /// The keys of the task in `lists`, about ([`ListRef::keys`]).
    fn keys(&self, lists: &[ListRef<'_>; 2]) -> usize {
        lists[0].keys(self.runs[0].len()) + lists[1].keys(self.runs[1].len())
    }
}

/// Cuts the keys below the node `task` into tasks of at most `target` keys, in Morton order.
fn split(lists: &[ListRef<'_>; 2], task: Task, target: usize, out: &mut Vec<Task>) {
    if task.keys(lists) <= target || task.depth >= MAX_SPLIT_DEPTH {
        out.push(task);
        return;
    }
    let d = task.depth;
    let mut at = [task.runs[0].start, task.runs[1].start];
    for g in 0..8 {
        let ends: [usize; 2] = std::array::from_fn(|l| lists[l].cut(at[l]..task.runs[l].end, d, g));
        if let Some(l) = (0..2).find(|&l| ends[l] > at[l]) {
            let sub = Task {
                prefix: lists[l].morton(at[l]),
                depth: d + 1,
                runs: [at[0]..ends[0], at[1]..ends[1]],
            };
            split(lists, sub, target, out);
        }
        at = ends;
    }
}

/// Writes the keys of `p` in `runs` (of its two lists) with `w`, and finishes the walk.
fn write_keys<S: Store>(
    w: &mut Walker<'_, S>,
    p: &ApplyParams<'_>,
    runs: [std::ops::Range<usize>; 2],
) {
    match p.keys {
        Keys::Batch { free, occupied } => {
            let free = free.slice(runs[0].clone());
            apply_keys(w, free, &occupied[runs[1].clone()], p.miss, p.hit);
        }
        Keys::Updates(u) => {
            for &x in &u[runs[0].clone()] {
                w.update(x >> 1, if x & 1 == 1 { p.hit } else { p.miss });
            }
            w.finish();
        }
    }
}

/// Whether some key of `t` walks into a pruned leaf of log-odds `v` above its subtree, which
/// OctoMap then expands (the first key that does not return early at the bound does; the keys
/// before it change nothing).
fn walks_at(p: &ApplyParams<'_>, t: &Task, v: f32) -> bool {
    let (miss, hit) = (!p.bounds.at_bound(p.miss, v), !p.bounds.at_bound(p.hit, v));
    match p.keys {
        Keys::Batch { .. } => (!t.runs[0].is_empty() && miss) || (!t.runs[1].is_empty() && hit),
        Keys::Updates(u) => u[t.runs[0].clone()]
            .iter()
            .any(|&x| if x & 1 == 1 { hit } else { miss }),
    }
}

/// What a task's top walk found.
struct Top {
    /// `(block, slot)` of the nodes at depths `0..depth` above the subtree.
    path: Vec<(u32, u8)>,
    /// `(block, slot)` of the subtree's root.
    root: (u32, u8),
    /// Whether the subtree's root was just created.
    fresh: bool,
}

/// The arena, node data and counters that the apply changes.
pub(crate) struct Target<'a, P> {
    pub arena: &'a mut Arena,
    pub data: &'a mut Vec<[P; 8]>,
    pub size: &'a mut usize,
    pub changes: Option<&'a mut Changes>,
}

/// What an apply writes: the keys (misses with `miss`, hits with `hit`), the clamping bounds and
/// the mode.
#[derive(Clone, Copy)]
pub(crate) struct ApplyParams<'k> {
    pub keys: Keys<'k>,
    pub miss: f32,
    pub hit: f32,
    pub bounds: Bounds,
    pub mode: Mode,
    /// The time of the updates (for stamped nodes).
    pub now: u32,
}

/// Applies `p` below the root on the members of `team` in tasks of at least `min_task` keys
/// ([`Mode::Eager`] always runs serially, and so do a team of one and node data that prune at
/// once, whose pruning may reach above a subtree). Returns the number of tasks (1: serial).
pub(crate) fn apply<P: Payload>(
    t: Target<'_, P>,
    p: ApplyParams<'_>,
    team: Option<&Team>,
    min_task: usize,
) -> usize {
    let lists = p.keys.lists();
    let total = lists[0].keys(lists[0].len()) + lists[1].keys(lists[1].len());
    let mut tasks = Vec::new();
    let team = team.filter(|team| team.threads() > 1 && p.mode != Mode::Eager && !P::PRUNE_AT_ONCE);
    if let Some(team) = team {
        let target = (total / (team.threads() * TASKS_PER_THREAD)).max(min_task);
        if total > 2 * target {
            let all = Task {
                prefix: 0,
                depth: 0,
                runs: [0..lists[0].len(), 0..lists[1].len()],
            };
            split(&lists, all, target, &mut tasks);
        }
        if tasks.len() > 1 {
            let n = tasks.len();
            run_parallel(t, p, team, tasks);
            return n;
        }
    }
    apply_serial(t, p);
    1
}

/// The serial apply: one walker from the root.
fn apply_serial<P: Payload>(t: Target<'_, P>, p: ApplyParams<'_>) {
    let Target {
        arena,
        data,
        size,
        changes,
    } = t;
    let detect = changes.as_deref();
    let nodes = Nodes::new(arena, data);
    let mut w = Walker::new(nodes, (0, 0), 0, false, p.bounds, p.mode, detect);
    w.now = p.now;
    let lists = p.keys.lists();
    write_keys(&mut w, &p, [0..lists[0].len(), 0..lists[1].len()]);
    let (delta, records) = (w.size_delta, std::mem::take(&mut w.records));
    *size = (*size as i64 + delta) as usize;
    if let Some(c) = changes {
        for (k, created) in records {
            super::update::record_change(c, k, created);
        }
    }
}

/// Walks from the root to each task's subtree, creating and expanding as OctoMap's first walk
/// would. Returns `None` for tasks whose keys all return early at a pruned leaf.
fn prepare<P: Payload>(
    nodes: &mut Nodes<'_, P>,
    size: &mut usize,
    tasks: &[Task],
    p: &ApplyParams<'_>,
) -> Vec<Option<Top>> {
    let mut root_fresh = false;
    if nodes.block(0).child[0] == EMPTY {
        nodes.block_mut(0).value[0] = 0.0;
        nodes.link(0, 0, LEAF);
        nodes.set_data(0, 0, P::NEW);
        *size += 1;
        root_fresh = true;
    }
    let mut tops = Vec::with_capacity(tasks.len());
    for t in tasks {
        let mut node = (0u32, 0u8);
        let mut created = std::mem::take(&mut root_fresh);
        let mut path = Vec::with_capacity(t.depth as usize);
        let mut dropped = false;
        for d in 0..t.depth {
            path.push(node);
            let (b, s) = (node.0, node.1 as usize);
            let c = nodes.block(b).child[s];
            let pos = child_index(t.prefix, d);
            let kids = if c == LEAF {
                let (blk, data) = if created {
                    *size += 1;
                    (Block::with_new_child(pos), [P::NEW; 8])
                } else {
                    let v = nodes.block(b).value[s];
                    let walks = walks_at(p, t, v);
                    if !walks {
                        dropped = true;
                        break;
                    }
                    *size += 8;
                    (Block::filled(v), [nodes.data(b)[s]; 8])
                };
                let k = nodes.alloc(blk, data);
                nodes.link(b, s, k);
                k
            } else {
                if nodes.block(c).child[pos] == EMPTY {
                    nodes.block_mut(c).value[pos] = 0.0;
                    nodes.link(c, pos, LEAF);
                    nodes.set_data(c, pos, P::NEW);
                    *size += 1;
                    created = true;
                } else {
                    created = false;
                }
                c
            };
            node = (kids, pos as u8);
        }
        tops.push((!dropped).then_some(Top {
            path,
            root: node,
            fresh: created,
        }));
    }
    tops
}

/// The most blocks that `task` can create, its container too: one for each node below the
/// subtree's root (depths `depth..16`) on the way of some key, counted as the distinct prefixes
/// of its Morton-ordered keys; for a brick of free keys, the nodes down to the brick's, and its
/// own 1, 8 and 64 nodes. At any time, each block that a task created and did not release holds
/// the children of one of those nodes (it takes the blocks it released again first), so the room
/// holds them all. One pass over the keys, a few operations per key, where each key costs a walk.
fn new_blocks(p: &ApplyParams<'_>, task: &Task) -> usize {
    let mut blocks = 1;
    for (list, run) in p.keys.lists().iter().zip(task.runs.clone()) {
        // The levels of an entry's way that count (`depth..last`), and the nodes below them.
        let (last, below) = match list {
            ListRef::Free(FreeCells::Bricks(_)) => (TREE_DEPTH - 3, 1 + 8 + 64),
            _ => (TREE_DEPTH, 0),
        };
        let mut prev = None;
        for i in run {
            let morton = list.morton(i);
            // The first depth where this entry's way leaves the previous entry's: one more than
            // the child indices they share.
            let new = prev.map_or(task.depth, |q| {
                (shared_depth(morton, q) + 1).min(TREE_DEPTH)
            });
            blocks += last.saturating_sub(new.max(task.depth)) as usize + below;
            prev = Some(morton);
        }
    }
    blocks
}

/// What one task hands back.
struct Outcome<P> {
    store: TaskStore<P>,
    size_delta: i64,
    walked: bool,
    records: Vec<(OcTreeKey, bool)>,
}

/// The parallel apply of `tasks`, which split `p`'s keys into subtrees.
fn run_parallel<P: Payload>(t: Target<'_, P>, p: ApplyParams<'_>, team: &Team, tasks: Vec<Task>) {
    let Target {
        arena,
        data,
        size,
        changes,
    } = t;
    let tops = prepare(&mut Nodes::new(arena, data), size, &tasks, &p);

    // The subtrees, in parallel. Each task starts from a copy of its root's slot, written back
    // at the merge, and touches only the blocks below it.
    let jobs: Vec<(&Task, &Top, (f32, u32, P))> = tasks
        .iter()
        .zip(&tops)
        .filter_map(|(t, top)| {
            let top = top.as_ref()?;
            let blk = &arena.blocks[top.root.0 as usize];
            let s = top.root.1 as usize;
            let d = if no_data::<P>() {
                P::NEW
            } else {
                data[top.root.0 as usize][s]
            };
            Some((t, top, (blk.value[s], blk.child[s], d)))
        })
        .collect();
    // The arena's free blocks go to the tasks that need them, then the room beyond its blocks,
    // with the capacity for every block the tasks can create (and what their claims leave),
    // made first (where memory runs out, the map keeps its free list).
    let mut room_blocks: Vec<_> = jobs.iter().map(|&(task, ..)| (task, 0)).collect();
    team.for_each_mut(&mut room_blocks, |_, (task, n)| {
        *n = new_blocks(&p, task) + ROOM_RUN
    });
    let room_blocks: usize = room_blocks.iter().map(|(_, n)| n).sum();
    let (base, capacity, data_capacity) =
        (arena.blocks.len(), arena.blocks.capacity(), data.capacity());
    assert!(
        base + room_blocks < MAX_BLOCKS,
        "octobatch map: more than 2^31 node blocks"
    );
    grow(&mut arena.blocks, room_blocks, "the map's nodes");
    if !no_data::<P>() && data.capacity() - data.len() < room_blocks {
        let more = room_blocks.max(data.len() / 8);
        crate::memory::reserve_or_unwind(data, more, "the map's node data");
    }
    let pool = FreePool::new(std::mem::take(&mut arena.free));
    let room = Room::new(base, base + room_blocks);
    let shared = SharedBlocks::new(&mut arena.blocks, data, &pool, &room);
    let detect = changes.as_deref();
    // Each task and what it comes to.
    let mut work: Vec<_> = jobs.iter().map(|job| (job, None)).collect();
    team.for_each_mut(&mut work, |_, (&(task, top, root), outcome)| {
        let mut store = TaskStore::new(shared, root);
        let container = store.container;
        let mut w = Walker::new(
            &mut store,
            (container, 0),
            task.depth,
            top.fresh,
            p.bounds,
            p.mode,
            detect,
        );
        w.now = p.now;
        write_keys(&mut w, &p, task.runs.clone());
        let (size_delta, walked) = (w.size_delta, w.walked);
        let records = std::mem::take(&mut w.records);
        *outcome = Some(Outcome {
            store,
            size_delta,
            walked,
            records,
        });
    });
    let outcomes: Vec<Outcome<P>> = work
        .into_iter()
        .map(|(_, outcome)| outcome.expect("every task ran"))
        .collect();
    arena.free = pool.into_rest();

    // Merge: the arena counts the claimed room; what the tasks' last claims left unused is
    // written as empty blocks and goes to the free list, as do the containers and the blocks
    // that the tasks freed.
    let end = room.into_end();
    for o in &outcomes {
        for b in o.store.unused.clone() {
            arena.blocks.spare_capacity_mut()[b as usize - base].write(Block::NONE);
            if !no_data::<P>() {
                data.spare_capacity_mut()[b as usize - base].write([P::NEW; 8]);
            }
            arena.free.push(b);
        }
    }
    // SAFETY: every index of `base..end` was claimed by a task, which wrote each block (and its
    // data) that it took from there, or left it unused and written above; `grow` and the
    // reserve made the room.
    unsafe {
        arena.blocks.set_len(end);
        if !no_data::<P>() {
            data.set_len(end);
        }
    }
    trim(&mut arena.blocks, capacity);
    if !no_data::<P>() {
        // As the blocks, the data keep only what growing them to their length would have
        // reserved (a stamped map's memory stays what it was before the room).
        trim_vec(data, data_capacity);
    }
    for (o, &(_, top, _)) in outcomes.iter().zip(&jobs) {
        let st = &o.store;
        let (b, s) = (top.root.0 as usize, top.root.1 as usize);
        let root = arena.blocks[st.container as usize];
        arena.blocks[b].value[s] = root.value[0];
        arena.blocks[b].child[s] = root.child[0];
        if !no_data::<P>() {
            data[b][s] = data[st.container as usize][0];
        }
        arena.free.push(st.container);
        arena.free.extend_from_slice(&st.freed);
        *size = (*size as i64 + o.size_delta) as usize;
    }
    if let Some(c) = changes {
        for o in &outcomes {
            for &(k, created) in &o.records {
                super::update::record_change(c, k, created);
            }
        }
    }
    if p.mode == Mode::Lazy {
        return;
    }

    // Finalize the nodes above the subtrees, deepest first, as the walker finalizes its path.
    let mut nodes = Nodes::new(arena, data);
    let mut stack: Vec<(u32, u8, bool)> = Vec::with_capacity(16);
    let mut prev: Option<u64> = None;
    let mut removed = 0i64;
    for (o, &(task, top, _)) in outcomes.iter().zip(&jobs) {
        let keep = match prev {
            None => 0,
            Some(p) => stack.len().min(shared_depth(p, task.prefix) as usize + 1),
        };
        while stack.len() > keep {
            let (b, s, dirty) = stack.pop().expect("non-empty");
            if dirty {
                removed += finalize(&mut nodes, b, s as usize, p.now);
            }
        }
        stack.extend(top.path[stack.len()..].iter().map(|&(b, s)| (b, s, false)));
        if o.walked {
            for e in &mut stack {
                e.2 = true;
            }
        }
        prev = Some(task.prefix);
    }
    while let Some((b, s, dirty)) = stack.pop() {
        if dirty {
            removed += finalize(&mut nodes, b, s as usize, p.now);
        }
    }
    *size = (*size as i64 + removed) as usize;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::key::OcTreeKey;

    /// The blocks that applying `keys` (free keys, or bricks) and `occupied` to an empty map
    /// creates, on one walker from the root and without pruning, against [`new_blocks`] for the
    /// task of them all.
    fn created_and_bound(free: FreeCells<'_>, occupied: &[OcTreeKey]) -> (usize, usize) {
        let (mut arena, mut data, mut size) = (Arena::default(), Vec::<[(); 8]>::new(), 0);
        let p = ApplyParams {
            keys: Keys::Batch { free, occupied },
            miss: -0.4,
            hit: 0.85,
            bounds: Bounds {
                min: -2.0,
                max: 3.5,
                occupied: 0.0,
            },
            mode: Mode::Lazy,
            now: 0,
        };
        let task = Task {
            prefix: 0,
            depth: 0,
            runs: [0..free.len(), 0..occupied.len()],
        };
        let target = Target {
            arena: &mut arena,
            data: &mut data,
            size: &mut size,
            changes: None,
        };
        apply_serial(target, p);
        (arena.blocks.len() - 1, new_blocks(&p, &task))
    }

    #[test]
    fn the_room_holds_every_block_a_task_creates() {
        let mut rng = crate::testing::Rng(0x5EED_0FB1_0C00);
        for spread in [2u32, 40, 3000, 65535] {
            let mut keys: Vec<OcTreeKey> = (0..if cfg!(miri) { 200 } else { 3000 })
                .map(|_| {
                    let mut k = || (32768 - spread / 2 + rng.below(spread as u64) as u32) as u16;
                    OcTreeKey::new(k(), k(), k())
                })
                .collect();
            keys.sort_by_key(|k| k.morton());
            keys.dedup();
            // Distinct keys, each a leaf of an empty map: one block per node on their ways,
            // and the container.
            let (created, bound) = created_and_bound(FreeCells::Keys(&[]), &keys);
            assert_eq!(created + 1, bound, "occupied keys, spread {spread}");
            let (created, bound) = created_and_bound(FreeCells::Keys(&keys), &[]);
            assert_eq!(created + 1, bound, "free keys, spread {spread}");
            // Full bricks create all their blocks; others fewer; repeated bricks' ways count
            // once more at most.
            let mut bricks: Vec<crate::batch::FreeBrick> = keys
                .iter()
                .map(|k| {
                    let full = rng.below(2) == 0;
                    (k.morton() & !511, [if full { u64::MAX } else { 1 << 9 }; 8])
                })
                .collect();
            bricks.dedup_by_key(|b| b.0);
            let (created, bound) = created_and_bound(FreeCells::Bricks(&bricks), &keys);
            assert!(
                created < bound,
                "bricks, spread {spread}: {created} of {bound}"
            );
            bricks.iter_mut().for_each(|b| b.1 = [u64::MAX; 8]);
            let (created, bound) = created_and_bound(FreeCells::Bricks(&bricks), &[]);
            assert_eq!(created + 1, bound, "full bricks, spread {spread}");
        }
    }
}

//! A map's kind and its nodes' data beside the log-odds: OctoMap's `ColorOcTree` (a colour per
//! node) and `OcTreeStamped` (a time stamp per node) on the map's own engine.
//!
//! The data live in a vector beside the arena's blocks, one entry of eight per block (none for an
//! `OcTree`), and follow the rules of OctoMap's node type ([`Payload`]) wherever the engine
//! creates, expands, updates, finalizes or prunes a node. A colour map prunes right after each
//! update, as OctoMap's `updateNode` does, because a pruned and re-expanded node's children take
//! the averaged colour: so its batches are applied in Morton order (the order of OctoMap's
//! `updateNode` calls that it reproduces) and serially. A stamped map's time comes from its
//! [`Clock`], read once per operation (an insert, an update): OctoMap reads `time(NULL)` at every
//! node, so the two agree unless the second changes during an operation.

use std::sync::Arc;

use super::store::{Payload, Rgb, Stamp, Store, EMPTY, LEAF};
use super::update::Walker;
use super::Map;
use crate::error::{Error, Result};
use crate::key::{OcTreeKey, TREE_DEPTH};

/// The tree type of a map: the data its nodes hold and the id of its files.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MapKind {
    /// OctoMap's `OcTree`: log-odds only.
    #[default]
    OcTree = 0,
    /// OctoMap's `ColorOcTree`: log-odds and an RGB colour (white when none was set).
    ColorOcTree = 1,
    /// OctoMap's `OcTreeStamped`: log-odds and the time (seconds) of the last update.
    OcTreeStamped = 2,
}

impl MapKind {
    /// OctoMap's `getTreeType()`: the id in the kind's `.ot` and `.bt` files.
    pub fn tree_type(self) -> &'static str {
        match self {
            MapKind::OcTree => "OcTree",
            MapKind::ColorOcTree => "ColorOcTree",
            MapKind::OcTreeStamped => "OcTreeStamped",
        }
    }

    /// Whether the kind prunes right after each update (see the module docs).
    pub(crate) fn prunes_at_once(self) -> bool {
        self == MapKind::ColorOcTree
    }

    /// The bytes a node's data take in the kind's `.ot` after its log-odds (OcTreeStamped's
    /// files hold no stamps, as OctoMap writes them).
    pub(crate) fn ot_data_bytes(self) -> usize {
        match self {
            MapKind::ColorOcTree => 3,
            _ => 0,
        }
    }
}

/// A stamped map's source of time in seconds (OctoMap's `(unsigned int) time(NULL)`).
pub type Clock = Arc<dyn Fn() -> u32 + Send + Sync>;

/// The nodes' data of a map, by kind: one entry per arena block.
#[derive(Clone, Debug)]
pub(crate) enum Data {
    /// An `OcTree`: none.
    Plain,
    /// A `ColorOcTree`'s colours.
    Color(Vec<[Rgb; 8]>),
    /// An `OcTreeStamped`'s time stamps.
    Stamp(Vec<[Stamp; 8]>),
}

impl Data {
    /// The data of an empty map of `kind` (one block: the root's container).
    pub fn new(kind: MapKind) -> Self {
        match kind {
            MapKind::OcTree => Data::Plain,
            MapKind::ColorOcTree => Data::Color(vec![[Rgb::NEW; 8]]),
            MapKind::OcTreeStamped => Data::Stamp(vec![[Stamp::NEW; 8]]),
        }
    }

    /// The bytes they hold.
    pub fn bytes(&self) -> usize {
        match self {
            Data::Plain => 0,
            Data::Color(v) => v.capacity() * std::mem::size_of::<[Rgb; 8]>(),
            Data::Stamp(v) => v.capacity() * std::mem::size_of::<[Stamp; 8]>(),
        }
    }

    /// The map kind they belong to.
    pub fn kind(&self) -> MapKind {
        match self {
            Data::Plain => MapKind::OcTree,
            Data::Color(_) => MapKind::ColorOcTree,
            Data::Stamp(_) => MapKind::OcTreeStamped,
        }
    }
}

/// Runs `$body` with `$d` bound to the data vector of `$data` (a [`Data`] place), whatever its
/// payload type; for an `OcTree`, to an empty vector of `()`.
macro_rules! with_data {
    ($data:expr, |$d:ident| $body:expr) => {
        match &mut $data {
            $crate::map::data::Data::Plain => {
                let $d = &mut Vec::<[(); 8]>::new();
                $body
            }
            $crate::map::data::Data::Color(v) => {
                let $d = v;
                $body
            }
            $crate::map::data::Data::Stamp(v) => {
                let $d = v;
                $body
            }
        }
    };
}
pub(crate) use with_data;

/// What [`Map::walk`] does with its walker, for any store.
pub(crate) trait WalkOp {
    /// The result.
    type Out;
    /// Runs on the walker.
    fn run<S: Store>(self, w: &mut Walker<'_, S>) -> Self::Out;
}

/// `updateNode` of one key (Morton code, log-odds update).
pub(crate) struct Update(pub u64, pub f32);

impl WalkOp for Update {
    type Out = f32;
    fn run<S: Store>(self, w: &mut Walker<'_, S>) -> f32 {
        w.update(self.0, self.1)
    }
}

/// `setNodeValue` of one key (Morton code, clamped log-odds).
pub(crate) struct Set(pub u64, pub f32);

impl WalkOp for Set {
    type Out = f32;
    fn run<S: Store>(self, w: &mut Walker<'_, S>) -> f32 {
        w.set(self.0, self.1)
    }
}

/// A payload as one `u32` word, for the C ABI: a colour as `r | g << 8 | b << 16`, a stamp as
/// it is.
pub(crate) trait Word: Payload {
    /// Whether the node's `.ot` data hold it (a colour: red, green, blue after the log-odds).
    const IN_OT: bool = false;
    /// The word.
    fn word(self) -> u32;
    /// From a word.
    fn from_word(w: u32) -> Self;
}

impl Word for () {
    fn word(self) -> u32 {
        0
    }
    fn from_word(_: u32) -> Self {}
}

impl Word for Rgb {
    const IN_OT: bool = true;
    fn word(self) -> u32 {
        let [r, g, b] = self.0;
        u32::from(r) | u32::from(g) << 8 | u32::from(b) << 16
    }
    fn from_word(w: u32) -> Self {
        Rgb([w as u8, (w >> 8) as u8, (w >> 16) as u8])
    }
}

impl Word for Stamp {
    fn word(self) -> u32 {
        self.0
    }
    fn from_word(w: u32) -> Self {
        Stamp(w)
    }
}

/// How [`Map::color_node`] changes a colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorOp {
    /// OctoMap's `setNodeColor`.
    Set,
    /// OctoMap's `averageNodeColor`: `(old + new) / 2` per channel where a colour is set.
    Average,
    /// OctoMap's `integrateNodeColor`: `old * p + new * (0.99 - p)`, `p` the node's occupancy,
    /// where a colour is set.
    Integrate,
}

/// The data of every node in `data`'s blocks below the node `(b, s)`, in `tree_iterator` order.
fn words_below<P: Word>(map: &Map, data: &[[P; 8]], b: u32, s: usize, out: &mut Vec<u32>) {
    out.push(data[b as usize][s].word());
    let c = map.arena.blocks[b as usize].child[s];
    if c < LEAF {
        for i in 0..8 {
            if map.arena.blocks[c as usize].child[i] != EMPTY {
                words_below(map, data, c, i, out);
            }
        }
    }
}

/// Sets the data of every node below `(b, s)` from `words`, in `tree_iterator` order.
fn set_words_below<P: Word>(
    arena: &super::store::Arena,
    data: &mut [[P; 8]],
    b: u32,
    s: usize,
    words: &mut std::slice::Iter<'_, u32>,
) {
    if let Some(&w) = words.next() {
        data[b as usize][s] = P::from_word(w);
    }
    let c = arena.blocks[b as usize].child[s];
    if c < LEAF {
        for i in 0..8 {
            if arena.blocks[c as usize].child[i] != EMPTY {
                set_words_below(arena, data, c, i, words);
            }
        }
    }
}

/// The data of every node in `tree_iterator` order (empty for an `OcTree`).
fn words_of<P: Word>(map: &Map, data: &[[P; 8]]) -> Vec<u32> {
    let mut out = Vec::new();
    if map.arena.root().1 != EMPTY && !super::store::no_data::<P>() {
        words_below(map, data, 0, 0, &mut out);
    }
    out
}

impl Map {
    /// The map's tree type.
    pub fn kind(&self) -> MapKind {
        self.data.kind()
    }

    /// The time for the updates of one operation: a stamped map's clock, 0 for other kinds.
    pub(crate) fn now(&self) -> u32 {
        if self.kind() != MapKind::OcTreeStamped {
            return 0;
        }
        match &self.clock {
            Some(c) => c(),
            // OctoMap's own clock: C's time(), which reads a coarser clock than SystemTime::now
            // (so the two can disagree for a few milliseconds after each second).
            // SAFETY: time() with a null pointer only returns the time.
            None => (unsafe { libc::time(std::ptr::null_mut()) }) as u32,
        }
    }

    /// Sets where a stamped map's time comes from (`None`: the system clock, OctoMap's
    /// `time(NULL)`), to make its stamps deterministic. It is read once per operation.
    pub fn set_clock(&mut self, clock: Option<Clock>) {
        self.clock = clock;
    }

    /// Fails unless the map is of `kind`.
    pub(crate) fn require_kind(&self, kind: MapKind, what: &str) -> Result<()> {
        if self.kind() == kind {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "{what} needs a {} map, this one is an {}",
                kind.tree_type(),
                self.kind().tree_type()
            )))
        }
    }

    /// Where `search(key, depth)` ends: the node's block and slot, or `None` in unknown space.
    pub(crate) fn locate_key(&self, key: OcTreeKey, depth: u32) -> Option<(u32, usize)> {
        let depth = if depth == 0 || depth > TREE_DEPTH {
            TREE_DEPTH
        } else {
            depth
        };
        let (mut b, mut s) = (0u32, 0usize);
        if self.arena.root().1 == EMPTY {
            return None;
        }
        for d in 0..depth {
            let c = self.arena.blocks[b as usize].child[s];
            if c == LEAF {
                break;
            }
            let pos = super::edit::child_index(key, d);
            if self.arena.blocks[c as usize].child[pos] == EMPTY {
                return None;
            }
            (b, s) = (c, pos);
        }
        Some((b, s))
    }

    /// The data word of the node at `(b, s)`: a colour `r | g << 8 | b << 16`, a stamp, or 0.
    pub(crate) fn word_at(&self, b: u32, s: usize) -> u32 {
        match &self.data {
            Data::Plain => 0,
            Data::Color(d) => d[b as usize][s].word(),
            Data::Stamp(d) => d[b as usize][s].word(),
        }
    }

    /// Sets the data word of the node at `(b, s)` (nothing for an `OcTree`).
    pub(crate) fn set_word_at(&mut self, b: u32, s: usize, w: u32) {
        match &mut self.data {
            Data::Plain => {}
            Data::Color(d) => d[b as usize][s] = Rgb::from_word(w),
            Data::Stamp(d) => d[b as usize][s] = Stamp::from_word(w),
        }
    }

    /// The colour of the node `search(key, depth)` finds (white where none was set); `None` in
    /// unknown space. Fails unless the map is a colour map.
    pub fn node_color(&self, key: OcTreeKey, depth: u32) -> Result<Option<Rgb>> {
        self.require_kind(MapKind::ColorOcTree, "a node's colour")?;
        Ok(self
            .locate_key(key, depth)
            .map(|(b, s)| Rgb::from_word(self.word_at(b, s))))
    }

    /// The time stamp of the node `search(key, depth)` finds; `None` in unknown space. Fails
    /// unless the map is a stamped map.
    pub fn node_stamp(&self, key: OcTreeKey, depth: u32) -> Result<Option<u32>> {
        self.require_kind(MapKind::OcTreeStamped, "a node's time stamp")?;
        Ok(self.locate_key(key, depth).map(|(b, s)| self.word_at(b, s)))
    }

    /// OctoMap's `setNodeColor`, `averageNodeColor` and `integrateNodeColor(key, r, g, b)` on
    /// the node `search(key)` finds (a pruned node above the cell included). Returns whether
    /// there was one; nothing changes where there was none. Fails unless the map is a colour
    /// map.
    pub fn color_node(&mut self, key: OcTreeKey, rgb: [u8; 3], op: ColorOp) -> Result<bool> {
        self.require_kind(MapKind::ColorOcTree, "a node's colour")?;
        let Some((b, s)) = self.locate_key(key, 0) else {
            return Ok(false);
        };
        let p = super::probability(f64::from(self.arena.blocks[b as usize].value[s]));
        self.changed();
        let Data::Color(d) = &mut self.data else {
            unreachable!("checked above")
        };
        let old = d[b as usize][s];
        d[b as usize][s] = match op {
            _ if !old.is_set() => Rgb(rgb),
            ColorOp::Set => Rgb(rgb),
            ColorOp::Average => Rgb(std::array::from_fn(|i| {
                ((u32::from(old.0[i]) + u32::from(rgb[i])) / 2) as u8
            })),
            // C++'s (uint8_t) of the double, as x86-64 builds compute it (through an int).
            ColorOp::Integrate => Rgb(std::array::from_fn(|i| {
                (f64::from(old.0[i]) * p + f64::from(rgb[i]) * (0.99 - p)) as i32 as u8
            })),
        };
        Ok(true)
    }

    /// OctoMap's `getLastUpdateTime()`: the root's time stamp (0 for an empty map). Fails unless
    /// the map is a stamped map.
    pub fn last_update_time(&self) -> Result<u32> {
        self.require_kind(MapKind::OcTreeStamped, "getLastUpdateTime")?;
        Ok(match self.arena.root().1 {
            EMPTY => 0,
            _ => self.word_at(0, 0),
        })
    }

    /// OctoMap's `degradeOutdatedNodes(time_thres)`: every occupied leaf whose stamp is more
    /// than `time_thres` seconds before the clock's time gets one miss (its stamp and the inner
    /// nodes unchanged). Fails unless the map is a stamped map.
    pub fn degrade_outdated_nodes(&mut self, time_thres: u32) -> Result<()> {
        self.require_kind(MapKind::OcTreeStamped, "degradeOutdatedNodes")?;
        let now = self.now();
        let (occupied, miss, bounds) = (
            self.occupancy().occupancy_thres_log,
            self.occupancy().prob_miss_log,
            self.bounds(),
        );
        self.changed();
        let Data::Stamp(d) = &self.data else {
            unreachable!("checked above")
        };
        // The leaves' slots first: the data are read while the log-odds change.
        let mut stack = Vec::new();
        let mut outdated = Vec::new();
        if self.arena.root().1 != EMPTY {
            stack.push((0u32, 0usize));
        }
        while let Some((b, s)) = stack.pop() {
            let c = self.arena.blocks[b as usize].child[s];
            if c < LEAF {
                let kids = &self.arena.blocks[c as usize];
                stack.extend((0..8).filter(|&i| kids.child[i] != EMPTY).map(|i| (c, i)));
            } else if self.arena.blocks[b as usize].value[s] >= occupied
                && now.wrapping_sub(d[b as usize][s].0) > time_thres
            {
                outdated.push((b, s));
            }
        }
        for (b, s) in outdated {
            let v = &mut self.arena.blocks[b as usize].value[s];
            *v = bounds.add(*v, miss);
        }
        Ok(())
    }

    /// Every node's data word in `tree_iterator` order (a colour as `r | g << 8 | b << 16`, a
    /// stamp as it is; see [`Map::node_data_word`]); empty for an `OcTree`.
    pub fn data_words(&self) -> Vec<u32> {
        match &self.data {
            Data::Plain => Vec::new(),
            Data::Color(d) => words_of(self, d),
            Data::Stamp(d) => words_of(self, d),
        }
    }

    /// Sets every node's data from `words`, in `tree_iterator` order. Fails, the map unchanged,
    /// unless there is one word per node (none for an `OcTree`).
    pub fn set_data_words(&mut self, words: &[u32]) -> Result<()> {
        let nodes = match self.kind() {
            MapKind::OcTree => 0,
            _ => self.calc_num_nodes(),
        };
        if words.len() != nodes {
            return Err(Error::invalid(format!(
                "{} data words for {nodes} nodes",
                words.len()
            )));
        }
        self.changed();
        let mut it = words.iter();
        if self.arena.root().1 != EMPTY {
            match &mut self.data {
                Data::Plain => {}
                Data::Color(d) => set_words_below(&self.arena, d, 0, 0, &mut it),
                Data::Stamp(d) => set_words_below(&self.arena, d, 0, 0, &mut it),
            }
        }
        Ok(())
    }
}

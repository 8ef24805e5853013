//! OctoMap's octree files, byte for byte: `.bt` (`writeBinary`/`readBinary`, the maximum
//! likelihood bit format) and `.ot` (`write`/`read`, the full log-odds format).
//!
//! Both start with a text header, as OctoMap writes it:
//!
//! ```text
//! # Octomap OcTree binary file        (.ot: "# Octomap OcTree file")
//! # (feel free to add / change comments, but leave the first line as it is!)
//! #
//! id OcTree
//! size <nodes>
//! res <resolution, as C++ streams print a double: %g>
//! data
//! ```
//!
//! then the nodes depth first, children 0..7. In `.bt` a node is two bytes holding two bits per
//! child (bits `2i`, `2i + 1` of byte `i / 4`): `10` free leaf, `01` occupied leaf, `11` inner
//! node, `00` none; only inner children follow. In `.ot` a node is its `f32` log-odds and one
//! byte with bit `i` set for each existing child; every child follows.
//!
//! Reading checks every byte: a truncated, corrupt or hostile file gives an
//! [`ErrorKind::Format`] error naming what and at which byte offset, nodes are created only for
//! bytes actually present (never from a count in the file), and no node lies below depth 16.
//! The header's node count must match the data. The first line may be OctoMap's older binary
//! header (`int32 3`, `f64` resolution, `u32` size), which OctoMap also reads.

use std::io::Write;
use std::path::Path;

use super::reader::Reader;
use crate::batch::Options;
use crate::error::{Error, ErrorKind, Result};
use crate::key::TREE_DEPTH;
use crate::map::data::{with_data, Data, Word};
use crate::map::store::{Arena, Block, Nodes, Payload, Store, EMPTY, LEAF};
use crate::map::Map;
use crate::map::MapKind;

/// First line of a `.bt` file.
pub const BINARY_FILE_HEADER: &str = "# Octomap OcTree binary file";
/// First line of a `.ot` file.
pub const FILE_HEADER: &str = "# Octomap OcTree file";
const COMMENT: &str =
    "\n# (feel free to add / change comments, but leave the first line as it is!)\n#\n";

/// `x` as C's `printf("%g", x)` prints it (C++ streams' default for a double).
pub fn format_g(x: f64) -> String {
    if !x.is_finite() {
        let s = if x.is_nan() { "nan" } else { "inf" };
        return if x.is_sign_negative() {
            format!("-{s}")
        } else {
            s.into()
        };
    }
    if x == 0.0 {
        return if x.is_sign_negative() {
            "-0".into()
        } else {
            "0".into()
        };
    }
    let e = format!("{x:.5e}");
    let (mantissa, exp) = e.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent");
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if !(-4..6).contains(&exp) {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mantissa), exp.abs())
    } else {
        strip(&format!("{x:.*}", (5 - exp) as usize))
    }
}

fn header(magic: &str, kind: MapKind, size: usize, resolution: f64) -> String {
    format!(
        "{magic}{COMMENT}id {}\nsize {size}\nres {}\ndata\n",
        kind.tree_type(),
        format_g(resolution)
    )
}

fn format_error(message: String) -> Error {
    Error::new(ErrorKind::Format, message)
}

/// C's `isspace` in the C locale.
fn is_space(c: u8) -> bool {
    c == b' ' || (b'\t'..=b'\r').contains(&c)
}

/// The header values OctoMap's `readHeader` collects.
struct Header {
    id: String,
    size: u64,
    resolution: f64,
    /// Byte offset of the node data.
    data: usize,
}

/// Reads whitespace-separated tokens as C++'s `operator>>` does.
struct Tokens<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Tokens<'a> {
    fn token(&mut self) -> Option<(usize, &'a [u8])> {
        while self.pos < self.data.len() && is_space(self.data[self.pos]) {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.data.len() && !is_space(self.data[self.pos]) {
            self.pos += 1;
        }
        (self.pos > start).then(|| (start, &self.data[start..self.pos]))
    }

    fn skip_line(&mut self) {
        match self.data[self.pos..].iter().position(|&c| c == b'\n') {
            Some(n) => self.pos += n + 1,
            None => self.pos = self.data.len(),
        }
    }

    fn value<T: std::str::FromStr>(&mut self, key: &str) -> Result<T> {
        let at = self.pos;
        let (start, t) = self.token().ok_or_else(|| {
            format_error(format!(
                "header: no value for '{key}' after byte offset {at}"
            ))
        })?;
        std::str::from_utf8(t)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| {
                format_error(format!(
                    "header: bad value '{}' for '{key}' at byte offset {start}",
                    String::from_utf8_lossy(&t[..t.len().min(40)])
                ))
            })
    }
}

/// The range of resolutions a file may give, in metres. Beyond it `1 / resolution` or the root's
/// edge (65536 cells) would not be finite, and the resolution as a header writes it (six
/// significant digits, as OctoMap's) could fall outside what the reader accepts: near the ends of
/// the range a tree read could not be read back from its own file.
const FILE_RESOLUTIONS: std::ops::RangeInclusive<f64> = 1e-300..=1e300;

/// Checks that a resolution read from a file is usable (within [`FILE_RESOLUTIONS`]).
fn check_resolution(res: f64, at: usize) -> Result<()> {
    if FILE_RESOLUTIONS.contains(&res) {
        Ok(())
    } else {
        Err(format_error(format!(
            "header: resolution {res} is not a number from 1e-300 to 1e300 (at byte offset {at})"
        )))
    }
}

/// OctoMap's header check and `readHeader`: `Ok(None)` when the first line does not start with
/// `magic`.
fn parse_header(data: &[u8], magic: &str) -> Result<Option<Header>> {
    let first = data.iter().position(|&c| c == b'\n').unwrap_or(data.len());
    if !data[..first].starts_with(magic.as_bytes()) {
        return Ok(None);
    }
    let mut t = Tokens {
        data,
        pos: (first + 1).min(data.len()),
    };
    let (mut id, mut size, mut res) = (String::new(), 0u64, 0.0f64);
    let mut res_at = 0;
    loop {
        let at = t.pos;
        let (start, tok) = t.token().ok_or_else(|| {
            format_error(format!(
                "header: ends at byte offset {at} without a 'data' line"
            ))
        })?;
        match tok {
            b"data" => {
                t.skip_line();
                break;
            }
            b"id" => {
                let (_, v) = t.token().ok_or_else(|| {
                    format_error(format!("header: no id after byte offset {start}"))
                })?;
                id = String::from_utf8_lossy(v).into_owned();
            }
            b"res" => {
                res_at = t.pos;
                res = t.value("res")?;
            }
            b"size" => size = t.value("size")?,
            _ => t.skip_line(),
        }
    }
    if id.is_empty() {
        return Err(format_error("header: no tree id".into()));
    }
    check_resolution(res, res_at)?;
    Ok(Some(Header {
        id,
        size,
        resolution: res,
        data: t.pos,
    }))
}

/// OctoMap's older binary header: `int32 3`, `f64` resolution, `u32` size.
fn parse_legacy_header(data: &[u8]) -> Result<Header> {
    let mut r = Reader::new(data);
    let tree_type = r.i32("legacy tree type")?;
    if tree_type != 3 {
        return Err(format_error(format!(
            "not an OctoMap binary tree: first line does not start with \"{BINARY_FILE_HEADER}\""
        )));
    }
    let at = r.offset();
    let resolution = r.f64("legacy resolution")?;
    check_resolution(resolution, at)?;
    let size = r.u32("legacy size")? as u64;
    Ok(Header {
        id: "OcTree".into(),
        size,
        resolution,
        data: r.offset(),
    })
}

/// Counts a node and fails when the data holds more nodes than the header says.
fn count(nodes: &mut u64, n: u64, limit: u64, r: &Reader) -> Result<()> {
    *nodes += n;
    if *nodes > limit {
        return Err(r.error(&format!("more nodes than the header's size {limit}")));
    }
    Ok(())
}

/// The node data of a `.bt` below the node `(b, s)` at `depth` (OctoMap's `readBinaryNode`).
#[allow(clippy::too_many_arguments)]
fn read_bt_node<S: Store>(
    r: &mut Reader,
    arena: &mut S,
    b: u32,
    s: usize,
    depth: u32,
    min: f32,
    max: f32,
    nodes: &mut u64,
    limit: u64,
) -> Result<()> {
    let at = r.offset();
    let bits = r.array::<2>("node (2 bytes)")?;
    arena.block_mut(b).value[s] = max;
    let mut kids = Block::NONE;
    let mut n = 0;
    for i in 0..8 {
        let byte = bits[i / 4];
        let j = 2 * (i % 4);
        let v = match ((byte >> j) & 1, (byte >> (j + 1)) & 1) {
            (1, 0) => min,
            (0, 1) => max,
            (1, 1) => -200.0,
            _ => continue,
        };
        kids.child[i] = LEAF;
        kids.value[i] = v;
        n += 1;
    }
    if n == 0 {
        return Ok(());
    }
    count(nodes, n, limit, r)?;
    let k = arena.alloc(kids, [S::P::NEW; 8]);
    arena.link(b, s, k);
    for i in 0..8 {
        let blk = arena.block(k);
        if blk.child[i] == EMPTY || (blk.value[i] as f64 + 200.0).abs() >= 1e-3 {
            continue;
        }
        if depth + 1 >= TREE_DEPTH {
            return Err(format_error(format!(
                "node at byte offset {at}: child {i} at depth 16 is marked as having children"
            )));
        }
        read_bt_node(r, arena, k, i, depth + 1, min, max, nodes, limit)?;
        let c = arena.block(k).child[i];
        let v = if c == LEAF {
            -f32::MAX
        } else {
            arena.block(c).max_child()
        };
        arena.block_mut(k).value[i] = v;
    }
    Ok(())
}

/// The node data of a `.ot` below the node `(b, s)` at `depth` (OctoMap's `readNodesRecurs`).
#[allow(clippy::too_many_arguments)]
fn read_ot_node<S: Store>(
    r: &mut Reader,
    arena: &mut S,
    (b, s): (u32, usize),
    depth: u32,
    nodes: &mut u64,
    limit: u64,
    negative_zero: &mut bool,
) -> Result<()>
where
    S::P: Word,
{
    let v = r.f32("node log-odds")?;
    *negative_zero |= v.to_bits() == (-0.0f32).to_bits();
    arena.block_mut(b).value[s] = v;
    if S::P::IN_OT {
        // A ColorOcTree node's colour: red, green, blue.
        let [red, green, blue] = r.array::<3>("node colour (3 bytes)")?;
        let w = u32::from(red) | u32::from(green) << 8 | u32::from(blue) << 16;
        arena.set_data(b, s, S::P::from_word(w));
    }
    let at = r.offset();
    let [mask] = r.array::<1>("node children byte")?;
    if mask == 0 {
        return Ok(());
    }
    if depth >= TREE_DEPTH {
        return Err(format_error(format!(
            "node at depth 16 has children (byte {mask:#04x} at byte offset {at})"
        )));
    }
    count(nodes, mask.count_ones() as u64, limit, r)?;
    let mut kids = Block::NONE;
    for i in 0..8 {
        if mask & (1 << i) != 0 {
            kids.child[i] = LEAF;
        }
    }
    let k = arena.alloc(kids, [S::P::NEW; 8]);
    arena.link(b, s, k);
    for i in 0..8 {
        if mask & (1 << i) != 0 {
            read_ot_node(r, arena, (k, i), depth + 1, nodes, limit, negative_zero)?;
        }
    }
    Ok(())
}

fn write_bt_node(arena: &Arena, c: u32, occupied: f32, out: &mut Vec<u8>) {
    if c == LEAF {
        out.extend_from_slice(&[0, 0]);
        return;
    }
    let blk = &arena.blocks[c as usize];
    let mut bits = [0u8; 2];
    for i in 0..8 {
        let code = match blk.child[i] {
            EMPTY => 0b00,
            LEAF if blk.value[i] >= occupied => 0b10,
            LEAF => 0b01,
            _ => 0b11,
        };
        bits[i / 4] |= code << (2 * (i % 4));
    }
    out.extend_from_slice(&bits);
    for i in 0..8 {
        if blk.has_children(i) {
            write_bt_node(arena, blk.child[i], occupied, out);
        }
    }
}

/// The `.ot` data of the node `(b, s)` of `map` and its subtree (OctoMap's `writeNodesRecurs`).
fn write_ot_node(map: &Map, b: u32, s: usize, out: &mut Vec<u8>) {
    let blocks = &map.arena.blocks;
    out.extend_from_slice(&blocks[b as usize].value[s].to_le_bytes());
    if map.kind() == MapKind::ColorOcTree {
        out.extend_from_slice(&map.word_at(b, s).to_le_bytes()[..3]);
    }
    let c = blocks[b as usize].child[s];
    if c == LEAF {
        out.push(0);
        return;
    }
    let blk = &blocks[c as usize];
    let mask = (0..8).fold(0u8, |m, i| m | (u8::from(blk.child[i] != EMPTY) << i));
    out.push(mask);
    for i in 0..8 {
        if blk.child[i] != EMPTY {
            write_ot_node(map, c, i, out);
        }
    }
}

fn io_error(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::io(format!("cannot {what} {}", path.display()), e)
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| io_error("read", path, e))
}

/// Writes the bytes that `bytes` makes to the file `path` (running out of memory for them is an
/// error, see [`crate::memory`]).
fn write_file(path: &Path, bytes: impl FnOnce() -> Vec<u8>) -> Result<()> {
    let bytes = crate::memory::catch(|| Ok(bytes()))?;
    std::fs::write(path, bytes).map_err(|e| io_error("write", path, e))
}

/// Writes the bytes that `bytes` makes to `w`, as [`write_file`].
fn write_all(w: &mut impl Write, bytes: impl FnOnce() -> Vec<u8>) -> Result<()> {
    let bytes = crate::memory::catch(|| Ok(bytes()))?;
    w.write_all(&bytes)
        .map_err(|e| Error::io("cannot write the tree", e))
}

impl Map {
    /// OctoMap's `writeBinaryConst`: the `.bt` bytes of the map as it is (inner nodes that are
    /// not pruned stay; leaves are written as occupied or free). Unwinds with a payload that the
    /// C ABI reports as `OB_OUT_OF_MEMORY` when memory for them runs out; the writers that
    /// return a `Result` return that error instead.
    pub fn binary_bytes(&self) -> Vec<u8> {
        let mut out = header(
            BINARY_FILE_HEADER,
            self.kind(),
            self.size,
            self.resolution(),
        )
        .into_bytes();
        let root = self.arena.root().1;
        if root != EMPTY {
            crate::memory::reserve_or_unwind(&mut out, 2 * self.size / 3, "the .bt bytes");
            write_bt_node(
                &self.arena,
                root,
                self.occupancy().occupancy_thres_log,
                &mut out,
            );
        }
        out
    }

    /// OctoMap's `writeBinary(ostream)`: converts the map to maximum likelihood and prunes it (as
    /// OctoMap does, this changes the map), then writes the `.bt`.
    pub fn write_binary(&mut self, w: &mut impl Write) -> Result<()> {
        self.to_max_likelihood();
        self.prune();
        write_all(w, || self.binary_bytes())
    }

    /// OctoMap's `writeBinaryConst(ostream)`.
    pub fn write_binary_const(&self, w: &mut impl Write) -> Result<()> {
        write_all(w, || self.binary_bytes())
    }

    /// OctoMap's `writeBinary(filename)` (changes the map as [`Map::write_binary`]).
    pub fn write_binary_file(&mut self, path: impl AsRef<Path>) -> Result<()> {
        self.to_max_likelihood();
        self.prune();
        write_file(path.as_ref(), || self.binary_bytes())
    }

    /// OctoMap's `writeBinaryConst(filename)`.
    pub fn write_binary_const_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_file(path.as_ref(), || self.binary_bytes())
    }

    /// OctoMap's `readBinary`: replaces the map's nodes and resolution by the `.bt` in `data`
    /// (leaves take the map's clamping bounds, inner nodes the largest child, the root the upper
    /// bound, as in OctoMap). On failure the map is unchanged.
    pub fn read_binary(&mut self, data: &[u8]) -> Result<()> {
        crate::memory::catch(|| self.read_binary_unguarded(data))
    }

    /// [`Map::read_binary`], unwinding when memory for the nodes runs out.
    fn read_binary_unguarded(&mut self, data: &[u8]) -> Result<()> {
        let h = match parse_header(data, BINARY_FILE_HEADER)? {
            Some(h) => h,
            None => parse_legacy_header(data)?,
        };
        let occ = self.occupancy();
        let (min, max) = (occ.clamping_thres_min_log, occ.clamping_thres_max_log);
        let mut arena = Arena::default();
        let mut node_data = Data::new(self.kind());
        let mut nodes = 0u64;
        if h.size > 0 {
            let mut r = Reader::new(data);
            r.bytes(h.data, "header")?;
            arena.blocks[0].child[0] = LEAF;
            nodes = 1;
            with_data!(node_data, |d| read_bt_node(
                &mut r,
                &mut Nodes::new(&mut arena, d),
                0,
                0,
                0,
                min,
                max,
                &mut nodes,
                h.size
            ))?;
        }
        if nodes != h.size {
            return Err(format_error(format!(
                "tree size mismatch: the header says {} nodes, the data holds {nodes}",
                h.size
            )));
        }
        self.set_resolution(h.resolution)?;
        self.changed();
        self.arena = arena;
        self.data = node_data;
        self.size = nodes as usize;
        // The leaves hold the clamping bounds, `-0.0` only when set so directly.
        self.negative_zero = occ.has_negative_zero();
        Ok(())
    }

    /// OctoMap's `readBinary(filename)`.
    pub fn read_binary_file(&mut self, path: impl AsRef<Path>) -> Result<()> {
        self.read_binary(&read_file(path.as_ref())?)
    }

    /// OctoMap's `write(ostream)` bytes: the `.ot` with every node's log-odds. Runs out of
    /// memory as [`Map::binary_bytes`] does.
    pub fn full_bytes(&self) -> Vec<u8> {
        let mut out = header(FILE_HEADER, self.kind(), self.size, self.resolution()).into_bytes();
        if self.arena.root().1 != EMPTY {
            let per_node = 5 + self.kind().ot_data_bytes();
            crate::memory::reserve_or_unwind(&mut out, per_node * self.size, "the .ot bytes");
            write_ot_node(self, 0, 0, &mut out);
        }
        out
    }

    /// OctoMap's `write(ostream)`: the `.ot`.
    pub fn write(&self, w: &mut impl Write) -> Result<()> {
        write_all(w, || self.full_bytes())
    }

    /// OctoMap's `write(filename)`.
    pub fn write_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_file(path.as_ref(), || self.full_bytes())
    }

    /// OctoMap's `AbstractOcTree::read`: a new map from the `.ot` in `data`, with OctoMap's
    /// default parameters (as OctoMap's factory creates it) and `options`. The id must be
    /// `OcTree`.
    pub fn read(data: &[u8], options: Options) -> Result<Map> {
        Self::read_kind(data, options, MapKind::OcTree)
    }

    /// [`Map::read`] for a tree of `kind`: the file's id must be its tree type (a
    /// `ColorOcTree`'s `.ot` holds the colours, an `OcTreeStamped`'s no stamps: they read as 0).
    pub fn read_kind(data: &[u8], options: Options, kind: MapKind) -> Result<Map> {
        crate::memory::catch(|| Self::read_unguarded(data, options, kind))
    }

    /// [`Map::read_kind`], unwinding when memory for the nodes runs out.
    fn read_unguarded(data: &[u8], options: Options, kind: MapKind) -> Result<Map> {
        let h = parse_header(data, FILE_HEADER)?.ok_or_else(|| {
            format_error(format!(
                "not an OctoMap tree file: first line does not start with \"{FILE_HEADER}\""
            ))
        })?;
        let legacy = kind == MapKind::OcTree && h.id == "1";
        if h.id != kind.tree_type() && !legacy {
            return Err(format_error(format!(
                "tree type '{}' is not {}",
                h.id.chars().take(40).collect::<String>(),
                kind.tree_type()
            )));
        }
        let mut map = Map::with_kind(h.resolution, options, kind)?;
        map.read_data(data, h.data, h.size)?;
        Ok(map)
    }

    /// OctoMap's `AbstractOcTree::read(filename)`.
    pub fn read_file(path: impl AsRef<Path>, options: Options) -> Result<Map> {
        Self::read(&read_file(path.as_ref())?, options)
    }

    /// Reads the `.ot` node data at byte `start` of `data` into this (new) map, where the header's
    /// `size` is not 0. As OctoMap's `AbstractOcTree::read`, the header's size is not checked
    /// against the nodes (after `deleteNode`, OctoMap's and the map's own files can give a size
    /// above the nodes'); the map's size becomes the nodes read, as OctoMap's `readData` counts
    /// them.
    fn read_data(&mut self, data: &[u8], start: usize, size: u64) -> Result<()> {
        if size == 0 {
            return Ok(());
        }
        let mut r = Reader::new(data);
        r.bytes(start, "header")?;
        let mut arena = Arena::default();
        arena.blocks[0].child[0] = LEAF;
        let mut node_data = Data::new(self.kind());
        let mut nodes = 1u64;
        let mut negative_zero = false;
        with_data!(node_data, |d| read_ot_node(
            &mut r,
            &mut Nodes::new(&mut arena, d),
            (0, 0),
            0,
            &mut nodes,
            u64::MAX,
            &mut negative_zero
        ))?;
        self.changed();
        self.arena = arena;
        self.data = node_data;
        self.size = nodes as usize;
        self.negative_zero = negative_zero;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::key::OcTreeKey;

    #[test]
    fn format_g_matches_printf() {
        for (x, s) in [
            (0.1, "0.1"),
            (0.05, "0.05"),
            (0.08, "0.08"),
            (1.0, "1"),
            (0.6, "0.6"),
            (1e-5, "1e-05"),
            (0.0001, "0.0001"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (0.123456789, "0.123457"),
            (2.5e-300, "2.5e-300"),
            (999999.5, "1e+06"),
        ] {
            assert_eq!(format_g(x), s, "{x}");
        }
    }

    fn sample(threads: usize) -> Map {
        let mut m = Map::new(
            0.1,
            Options {
                threads,
                ..Options::default()
            },
        )
        .unwrap();
        for i in 0..40u16 {
            for j in 0..5u16 {
                let k = OcTreeKey::new(32700 + i, 32760 + j, 32768 + (i * j) % 7);
                m.update_node_occupied(k, (i + j) % 3 == 0, false);
            }
        }
        m
    }

    #[test]
    fn files_round_trip() {
        let m = sample(1);
        let ot = m.full_bytes();
        let back = Map::read(&ot, Options::default()).unwrap();
        assert_eq!(back.full_bytes(), ot);
        assert_eq!(back.size(), m.size());
        let bt = m.binary_bytes();
        let mut b = Map::new(0.5, Options::default()).unwrap();
        b.read_binary(&bt).unwrap();
        assert_eq!(b.resolution(), 0.1);
        assert_eq!(b.binary_bytes(), bt);
        assert!(String::from_utf8_lossy(&bt).starts_with(
            "# Octomap OcTree binary file\n# (feel free to add / change comments, but leave the first line as it is!)\n#\nid OcTree\nsize "
        ));
    }

    #[test]
    fn negative_zero_in_a_tree_file_is_noticed() {
        let m = sample(1);
        let mut ot = m.full_bytes();
        let data = ot.windows(6).position(|w| w == b"\ndata\n").unwrap() + 6;
        ot[data..data + 4].copy_from_slice(&(-0.0f32).to_le_bytes());
        assert!(Map::read(&ot, Options::default()).unwrap().negative_zero);
        assert!(
            !Map::read(&m.full_bytes(), Options::default())
                .unwrap()
                .negative_zero
        );
    }

    #[test]
    fn every_truncation_and_bit_flip_is_an_error_or_a_tree() {
        let m = sample(1);
        for bytes in [m.binary_bytes(), m.full_bytes()] {
            let bt = bytes.starts_with(BINARY_FILE_HEADER.as_bytes());
            let read = |d: &[u8]| -> Result<Map> {
                if bt {
                    let mut x = Map::new(0.1, Options::default())?;
                    x.read_binary(d)?;
                    Ok(x)
                } else {
                    Map::read(d, Options::default())
                }
            };
            for n in 0..bytes.len() {
                let e = read(&bytes[..n])
                    .err()
                    .unwrap_or_else(|| panic!("prefix {n} read"));
                assert_eq!(e.kind(), ErrorKind::Format, "{e}");
            }
            let mut rng = 12345u64;
            for _ in 0..3000 {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                let mut d = bytes.clone();
                let bit = (rng % (8 * d.len() as u64)) as usize;
                d[bit / 8] ^= 1 << (bit % 8);
                if let Err(e) = read(&d) {
                    assert!(matches!(e.kind(), ErrorKind::Format), "{e}");
                }
            }
        }
    }

    #[test]
    fn hostile_headers_are_format_errors() {
        let good = sample(1).binary_bytes();
        let end = good.windows(6).position(|w| w == b"\ndata\n").unwrap() + 6;
        let text = String::from_utf8_lossy(&good[..end]).into_owned();
        for (from, to) in [
            ("res 0.1", "res -1"),
            ("res 0.1", "res nan"),
            ("res 0.1", "res inf"),
            ("res 0.1", "res 1e-320"),
            ("res 0.1", "res 9.99999e-301"),
            ("res 0.1", "res 1e306"),
            ("res 0.1", "res 1.00001e300"),
            ("res 0.1", "res x"),
            ("id OcTree", "id OcTree\nres"),
            ("data\n", "# no data line\n"),
        ] {
            let mut d = text.replace(from, to).into_bytes();
            d.extend_from_slice(&good[text.len()..]);
            let mut x = Map::new(0.1, Options::default()).unwrap();
            let e = x.read_binary(&d).expect_err(to);
            assert_eq!(e.kind(), ErrorKind::Format, "{to}: {e}");
        }
        let size = format!("size {}", sample(1).size());
        let mut d = text
            .replace(&size, "size 18446744073709551615")
            .into_bytes();
        d.extend_from_slice(&good[text.len()..]);
        let mut x = Map::new(0.1, Options::default()).unwrap();
        let e = x.read_binary(&d).unwrap_err();
        assert!(e.message().contains("mismatch"), "{e}");
    }
}

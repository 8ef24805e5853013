//! Decoding fuzz bytes into bounded values: every read succeeds (an exhausted input reads as
//! zeros), so that any byte string is a valid input and the decoders never fail.

use octobatch::Point3;

/// Reads values front to back from fuzz bytes.
#[derive(Debug)]
pub struct Input<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Input<'a> {
    /// A reader at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }

    /// The number of bytes read so far (past the end, counting the zeros read there).
    pub fn position(&self) -> usize {
        self.pos
    }

    /// True when every byte was read.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// The next byte, 0 past the end.
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    /// True when the next byte is odd.
    pub fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }

    /// A little-endian `u16`.
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }

    /// A little-endian `i16`.
    pub fn i16(&mut self) -> i16 {
        self.u16() as i16
    }

    /// A little-endian `u32`.
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }

    /// An `f32` from its four bytes (any bit pattern, NaNs included).
    pub fn f32_bits(&mut self) -> f32 {
        f32::from_bits(self.u32())
    }

    /// An index below `n` (which must be positive).
    pub fn below(&mut self, n: usize) -> usize {
        self.u8() as usize % n
    }

    /// One of `items`.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }

    /// The next `n` bytes (fewer at the end).
    pub fn bytes(&mut self, n: usize) -> &'a [u8] {
        let start = self.pos.min(self.data.len());
        let end = self.pos.saturating_add(n).min(self.data.len());
        self.pos = self.pos.saturating_add(n);
        &self.data[start..end]
    }
}

/// The next `f32` after `x` towards `+inf` (`up`) or `-inf` (finite, non-zero `x`).
fn step(x: f32, up: bool) -> f32 {
    let bits = x.to_bits();
    if (x > 0.0) == up {
        f32::from_bits(bits + 1)
    } else {
        f32::from_bits(bits - 1)
    }
}

/// Coordinates that are special for key math and ray casting at `resolution`: non-finite
/// values, signed zeros, values out of the key range, the key range's edges and cell borders.
pub fn special_coordinate(index: usize, resolution: f64) -> f32 {
    let edge = (32768.0 * resolution) as f32;
    let res = resolution as f32;
    let table = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        0.0,
        -0.0,
        1e9,
        -1e9,
        f32::MAX,
        -f32::MAX,
        f32::MIN_POSITIVE,
        -f32::MIN_POSITIVE,
        1e-30,
        -1e-30,
        f32::from_bits(1),
        edge,
        -edge,
        step(edge, false),
        step(-edge, true),
        step(edge, true),
        step(-edge, false),
        0.5 * res,
        -0.5 * res,
        res,
        -res,
        step(res, false),
        step(-res, true),
        2.0 * res,
        -3.0 * res,
        1e6,
        -1e6,
        f32::from_bits(0x7f80_0001),
        (32767.5 * resolution) as f32,
    ];
    table[index % table.len()]
}

/// How a coordinate is decoded: see [`Input::coordinate`].
impl Input<'_> {
    /// A coordinate near zero in units of `resolution`, decoded from a tag byte:
    /// * tags 0..=159: an `i16` scaled to +-`cells` cells, with sub-cell detail;
    /// * 160..=191: an exact multiple of the resolution (`i8` cells), as `f32`;
    /// * 192..=223: a [`special_coordinate`];
    /// * 224..=255: any `f32` bit pattern when `raw` is true, else as 0..=159.
    pub fn coordinate(&mut self, resolution: f64, cells: f32, raw: bool) -> f32 {
        let tag = self.u8();
        match tag {
            160..=191 => (self.u8() as i8) as f32 * resolution as f32,
            192..=223 => special_coordinate((tag - 192) as usize, resolution),
            224..=255 if raw => self.f32_bits(),
            _ => self.i16() as f32 / 32768.0 * cells * resolution as f32,
        }
    }

    /// Three coordinates (see [`Input::coordinate`]).
    pub fn point(&mut self, resolution: f64, cells: f32, raw: bool) -> Point3 {
        [
            self.coordinate(resolution, cells, raw),
            self.coordinate(resolution, cells, raw),
            self.coordinate(resolution, cells, raw),
        ]
    }
}

/// Encodes `v` (metres) for [`Input::coordinate`] as the closest scaled `i16` (tags 0..=159).
pub fn encode_coordinate(out: &mut Vec<u8>, v: f32, resolution: f64, cells: f32) {
    let scaled = (v as f64 / (cells as f64 * resolution) * 32768.0)
        .round()
        .clamp(-32768.0, 32767.0) as i16;
    out.push(0);
    out.extend_from_slice(&scaled.to_le_bytes());
}

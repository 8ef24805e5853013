//! Plain-text point clouds: one `x y z` point per line, as Debian's `scan.dat`, plain or
//! bzip2-compressed (`scan.dat.bz2`; recognised by its `BZh` magic, whatever the file's name).
//!
//! The reader streams within [`TextLimits`]: it holds the points, never the whole text, and
//! stops with an error past a number of bytes or points, so that a small file (a bzip2 stream of
//! a few kilobytes can decompress to gigabytes) cannot run it for hours or fill memory.

use std::io::{BufRead, BufReader};

use octobatch::Point3;
use octobatch::{Error, ErrorKind, Result};

/// The first three numbers of a line, if it starts with three.
fn parse_line(line: &str) -> Option<Point3> {
    let mut it = line.split_whitespace().map(str::parse::<f32>);
    match (it.next(), it.next(), it.next()) {
        (Some(Ok(x)), Some(Ok(y)), Some(Ok(z))) => Some([x, y, z]),
        _ => None,
    }
}

/// Parses `x y z` lines; lines that do not start with three numbers (comments, headers) are
/// skipped, as OctoMap's `Pointcloud::read` skips them.
pub fn parse_points(text: &str) -> Vec<Point3> {
    text.lines().filter_map(parse_line).collect()
}

/// True when `data` starts like a bzip2 stream (`BZh` and a block size digit).
pub fn is_bzip2(data: &[u8]) -> bool {
    data.len() >= 4 && &data[..3] == b"BZh" && (b'1'..=b'9').contains(&data[3])
}

/// What a text point cloud may hold: more is an error (`ErrorKind::Format`, saying which limit).
/// The defaults are 1 GiB of text (about 30 million lines of `scan.dat`'s kind) and 20 million
/// points (240 MB of them), far more than one scan holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextLimits {
    /// The most bytes of text read (after decompression).
    pub max_bytes: u64,
    /// The most points read.
    pub max_points: u64,
}

impl Default for TextLimits {
    fn default() -> Self {
        Self {
            max_bytes: 1 << 30,
            max_points: 20_000_000,
        }
    }
}

/// How much of a line is held and parsed: a line of three numbers is far shorter; the rest of a
/// longer line is read past.
const LINE_HELD: usize = 4096;

/// The points of `x y z` lines, within limits, fed chunk by chunk.
struct Lines<'a> {
    limits: &'a TextLimits,
    points: Vec<Point3>,
    /// The start of a line that continues in the next chunk (at most LINE_HELD bytes of it).
    pending: Vec<u8>,
    /// Bytes fed so far, and where the pending line starts.
    offset: u64,
    line_start: u64,
}

/// Adds the point of one complete line (without its newline) that starts at byte `start`, if the
/// line starts with three numbers, to `points`, which may hold `max_points`.
fn push_line(points: &mut Vec<Point3>, max_points: u64, line: &[u8], start: u64) -> Result<()> {
    let line = &line[..line.len().min(LINE_HELD)];
    let text = match std::str::from_utf8(line) {
        Ok(text) => text,
        // A line cut at LINE_HELD may end inside a character.
        Err(e) if line.len() == LINE_HELD && e.error_len().is_none() => {
            std::str::from_utf8(&line[..e.valid_up_to()]).unwrap_or_default()
        }
        Err(e) => {
            return Err(Error::new(
                ErrorKind::Format,
                format!(
                    "not a text point cloud: invalid UTF-8 at byte offset {}",
                    start + e.valid_up_to() as u64
                ),
            ))
        }
    };
    if let Some(p) = parse_line(text) {
        if points.len() as u64 >= max_points {
            return Err(Error::new(
                ErrorKind::Format,
                format!(
                    "more than {} points, the limit (raise it to read more)",
                    max_points
                ),
            ));
        }
        if points.len() == points.capacity() {
            crate::reserve(points, points.len().max(1024), "the cloud's points")?;
        }
        points.push(p);
    }
    Ok(())
}

impl Lines<'_> {
    /// The next chunk of text.
    fn feed(&mut self, chunk: &[u8]) -> Result<()> {
        let base = self.offset;
        self.offset += chunk.len() as u64;
        if self.offset > self.limits.max_bytes {
            return Err(Error::new(
                ErrorKind::Format,
                format!(
                    "more than {} bytes of text, the limit (raise it to read more)",
                    self.limits.max_bytes
                ),
            ));
        }
        let mut rest = chunk;
        while let Some(i) = rest.iter().position(|&c| c == b'\n') {
            let start = base + (chunk.len() - rest.len()) as u64;
            let max = self.limits.max_points;
            if self.pending.is_empty() {
                push_line(&mut self.points, max, &rest[..i], start)?;
            } else {
                self.hold(&rest[..i]);
                push_line(&mut self.points, max, &self.pending, self.line_start)?;
                self.pending.clear();
            }
            rest = &rest[i + 1..];
        }
        if !rest.is_empty() {
            if self.pending.is_empty() {
                self.line_start = base + (chunk.len() - rest.len()) as u64;
            }
            self.hold(rest);
        }
        Ok(())
    }

    /// Keeps the start of a line that goes on in the next chunk.
    fn hold(&mut self, part: &[u8]) {
        let room = LINE_HELD.saturating_sub(self.pending.len()).min(part.len());
        self.pending.extend_from_slice(&part[..room]);
    }

    /// The points, after the last line (which may lack its newline).
    fn finish(mut self) -> Result<Vec<Point3>> {
        if !self.pending.is_empty() {
            let max = self.limits.max_points;
            push_line(&mut self.points, max, &self.pending, self.line_start)?;
        }
        Ok(self.points)
    }
}

/// Reads `x y z` lines from `reader` within `limits`, a buffer at a time.
fn read_lines(mut reader: impl BufRead, limits: &TextLimits) -> Result<Vec<Point3>> {
    let mut lines = Lines {
        limits,
        points: Vec::new(),
        pending: Vec::new(),
        offset: 0,
        line_start: 0,
    };
    loop {
        let buf = reader.fill_buf().map_err(|e| {
            Error::new(
                ErrorKind::Format,
                format!("corrupt data at byte offset {}: {e}", lines.offset),
            )
        })?;
        if buf.is_empty() {
            return lines.finish();
        }
        let n = buf.len();
        lines.feed(buf)?;
        reader.consume(n);
    }
}

/// Parses the bytes of a text point cloud file within the default [`TextLimits`],
/// decompressing them first when they are bzip2 (every member of the stream, as `bzip2 -d`).
pub fn points_from_bytes(data: &[u8]) -> Result<Vec<Point3>> {
    points_from_bytes_within(data, &TextLimits::default())
}

/// As [`points_from_bytes`], within `limits`.
pub fn points_from_bytes_within(data: &[u8], limits: &TextLimits) -> Result<Vec<Point3>> {
    if is_bzip2(data) {
        let decoder = bzip2::read::MultiBzDecoder::new(data);
        read_lines(BufReader::with_capacity(1 << 16, decoder), limits)
            .map_err(|e| e.context("bzip2 stream"))
    } else {
        read_lines(data, limits)
    }
}

/// Reads a text point cloud file, plain or bzip2-compressed, within the default [`TextLimits`].
pub fn read_points(path: impl AsRef<std::path::Path>) -> Result<Vec<Point3>> {
    crate::read_file(path.as_ref(), points_from_bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skips_lines_without_three_numbers() {
        let pts = parse_points("# header\n1 2 3\n4 5\n6 7 8 9\nx 1 2\n");
        assert_eq!(pts, vec![[1.0, 2.0, 3.0], [6.0, 7.0, 8.0]]);
    }

    #[test]
    fn rejects_binary_and_corrupt_bzip2() {
        assert_eq!(
            points_from_bytes(&[0xff, 0xfe, 0x00]).unwrap_err().kind(),
            ErrorKind::Format
        );
        let e = points_from_bytes(b"BZh9 definitely not bzip2").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Format);
        assert!(e.message().contains("bzip2"), "{}", e.message());
    }

    #[test]
    fn streams_within_limits() {
        let text = "# a header\n1 2 3\n4 5 6 junk\n7 8 9";
        let all = points_from_bytes(text.as_bytes()).unwrap();
        assert_eq!(all, parse_points(text));
        let points = |max_points| TextLimits {
            max_bytes: 1 << 20,
            max_points,
        };
        assert_eq!(
            points_from_bytes_within(text.as_bytes(), &points(3)).unwrap(),
            all
        );
        let e = points_from_bytes_within(text.as_bytes(), &points(2)).unwrap_err();
        assert!(
            e.message().contains("more than 2 points"),
            "{}",
            e.message()
        );
        let bytes = TextLimits {
            max_bytes: 10,
            max_points: 10,
        };
        let e = points_from_bytes_within(text.as_bytes(), &bytes).unwrap_err();
        assert!(
            e.message().contains("more than 10 bytes"),
            "{}",
            e.message()
        );
        // A line far longer than any point line: its start is parsed, the rest read past.
        let long = format!("1 2 3 {}\n4 5 6\n", "x".repeat(100_000));
        assert_eq!(
            points_from_bytes(long.as_bytes()).unwrap(),
            vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
        );
    }

    /// A bzip2 bomb, made here: a member of 4 MiB of `0 0 0` lines, 256 times over (a stream of
    /// concatenated members, 1 GiB of text in a few hundred kilobytes); the reader stops at the
    /// point limit without holding the text.
    #[test]
    fn a_bzip2_bomb_stops_at_the_limit() {
        use std::io::Write;
        let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
        enc.write_all("0 0 0\n".repeat((4 << 20) / 6).as_bytes())
            .unwrap();
        let member = enc.finish().unwrap();
        let bomb = member.repeat(256);
        assert!(bomb.len() < 1 << 20, "{} bytes", bomb.len());
        let limits = TextLimits {
            max_points: 1_000_000,
            ..TextLimits::default()
        };
        let e = points_from_bytes_within(&bomb, &limits).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Format);
        assert!(
            e.message().contains("more than 1000000 points"),
            "{}",
            e.message()
        );
    }
}

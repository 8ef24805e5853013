//! Plain-text point clouds: one `x y z` point per line, as Debian's `scan.dat`, plain or
//! bzip2-compressed (`scan.dat.bz2`; recognised by its `BZh` magic, whatever the file's name).

use std::io::Read;

use crate::error::{Error, ErrorKind, Result};
use crate::key::Point3;

/// Parses `x y z` lines; lines that do not start with three numbers (comments, headers) are
/// skipped, as OctoMap's `Pointcloud::read` skips them.
pub fn parse_points(text: &str) -> Vec<Point3> {
    text.lines()
        .filter_map(|line| {
            let mut it = line.split_whitespace().map(str::parse::<f32>);
            match (it.next(), it.next(), it.next()) {
                (Some(Ok(x)), Some(Ok(y)), Some(Ok(z))) => Some([x, y, z]),
                _ => None,
            }
        })
        .collect()
}

/// True when `data` starts like a bzip2 stream (`BZh` and a block size digit).
pub fn is_bzip2(data: &[u8]) -> bool {
    data.len() >= 4 && &data[..3] == b"BZh" && (b'1'..=b'9').contains(&data[3])
}

/// Decompresses a bzip2 stream (all of its concatenated members, as `bzip2 -d` does).
pub fn decompress_bzip2(data: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    bzip2::read::MultiBzDecoder::new(data)
        .read_to_end(&mut out)
        .map_err(|e| Error::new(ErrorKind::Format, format!("corrupt bzip2 data: {e}")))?;
    Ok(out)
}

/// Parses the bytes of a text point cloud file, decompressing them first when they are bzip2.
pub fn points_from_bytes(data: &[u8]) -> Result<Vec<Point3>> {
    let decompressed;
    let bytes = if is_bzip2(data) {
        decompressed = decompress_bzip2(data)?;
        &decompressed[..]
    } else {
        data
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::new(
            ErrorKind::Format,
            format!(
                "not a text point cloud: invalid UTF-8 at byte offset {}",
                e.valid_up_to()
            ),
        )
    })?;
    Ok(parse_points(text))
}

/// Reads a text point cloud file, plain or bzip2-compressed.
pub fn read_points(path: impl AsRef<std::path::Path>) -> Result<Vec<Point3>> {
    let path = path.as_ref();
    let data = std::fs::read(path).map_err(|e| {
        Error::new(
            ErrorKind::Io,
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    points_from_bytes(&data)
        .map_err(|e| Error::new(e.kind(), format!("{}: {}", path.display(), e.message())))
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
}

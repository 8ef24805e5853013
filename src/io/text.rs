//! Plain-text point clouds: one `x y z` point per line, as Debian's `scan.dat`.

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

/// Reads a text point cloud file.
pub fn read_points(path: impl AsRef<std::path::Path>) -> Result<Vec<Point3>> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::new(
            ErrorKind::Io,
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    Ok(parse_points(&text))
}

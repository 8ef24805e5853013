//! Any point cloud file: PCD (`.pcd`) or a text point cloud (`x y z` lines, plain or bzip2).

use std::path::Path;

use crate::pcd::parse_pcd;
use crate::text::{points_from_bytes_within, TextLimits};
use octobatch::Point3;
use octobatch::Pose;
use octobatch::Result;

/// The file formats [`read_cloud`] tells apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloudFormat {
    /// PCL's PCD.
    Pcd,
    /// `x y z` lines, plain or bzip2-compressed.
    Text,
}

/// A point cloud read from a file, with the pose of its frame when the file gives one.
#[derive(Clone, Debug, PartialEq)]
pub struct Cloud {
    /// The points, in the cloud's frame.
    pub points: Vec<Point3>,
    /// The pose of the frame in the world (a PCD `VIEWPOINT` other than the identity); the
    /// sensor sits at the frame's origin. `None`: the points are in the world frame and the
    /// sensor at its origin.
    pub frame: Option<Pose>,
    /// The file's format.
    pub format: CloudFormat,
}

/// True when `data` is PCD: a `.pcd` name, or a header that starts like one.
fn looks_like_pcd(path: &Path, data: &[u8]) -> bool {
    let by_name = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pcd"));
    by_name || data.starts_with(b"# .PCD") || data.starts_with(b"VERSION")
}

/// Reads a point cloud file: PCD, or text (`x y z` lines, plain or bzip2-compressed) within the
/// default [`TextLimits`].
pub fn read_cloud(path: impl AsRef<Path>) -> Result<Cloud> {
    read_cloud_within(path, &TextLimits::default())
}

/// As [`read_cloud`], a text cloud within `limits`.
pub fn read_cloud_within(path: impl AsRef<Path>, limits: &TextLimits) -> Result<Cloud> {
    let path = path.as_ref();
    crate::read_file(path, |data| {
        if looks_like_pcd(path, data) {
            let pcd = parse_pcd(data)?;
            let frame = (pcd.viewpoint != Pose::IDENTITY).then_some(pcd.viewpoint);
            Ok(Cloud {
                points: pcd.points,
                frame,
                format: CloudFormat::Pcd,
            })
        } else {
            Ok(Cloud {
                points: points_from_bytes_within(data, limits)?,
                frame: None,
                format: CloudFormat::Text,
            })
        }
    })
}

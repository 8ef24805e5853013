//! PCL's PCD point clouds (`.pcd`, format version 0.7 and the older 0.5/0.6 headers), as
//! `pcl::PCDWriter` writes them with `DATA ascii` or `DATA binary`.
//!
//! A PCD file is a text header, one `KEYWORD values` line each (`#` lines are comments), and
//! then the points:
//!
//! ```text
//! VERSION 0.7
//! FIELDS x y z intensity
//! SIZE 4 4 4 4
//! TYPE F F F F
//! COUNT 1 1 1 1
//! WIDTH 640
//! HEIGHT 480
//! VIEWPOINT 0 0 0 1 0 0 0
//! POINTS 307200
//! DATA binary
//! ```
//!
//! `DATA ascii` points are lines of numbers (`nan` included); `DATA binary` points are packed
//! records of the fields in order, little-endian, right after the `DATA` line. Any fields may be
//! present beside `x y z` (each of count 1, of any numeric type); the others are skipped.
//! `DATA binary_compressed` is rejected with an error. NaN points are kept, as PCL keeps them
//! in unorganized and organized clouds alike: an [`Updater`](octobatch::Updater) skips them.

use std::path::Path;

use octobatch::Point3;
use octobatch::Pose;
use octobatch::{Error, ErrorKind, Result};

/// How the points of a PCD file are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcdData {
    /// Whitespace-separated numbers, one point per line.
    Ascii,
    /// Packed little-endian records.
    Binary,
}

/// The points of a PCD file and what its header says about them.
#[derive(Clone, Debug, PartialEq)]
pub struct PcdCloud {
    /// The `x y z` of every point, in file order (NaN points included).
    pub points: Vec<Point3>,
    /// The `VIEWPOINT`: the pose of the sensor frame the points are given in (identity when
    /// the header has none).
    pub viewpoint: Pose,
    /// `WIDTH`: points per row (all points for an unorganized cloud).
    pub width: u32,
    /// `HEIGHT`: rows (1 for an unorganized cloud).
    pub height: u32,
    /// The names of the `FIELDS`, in order.
    pub fields: Vec<String>,
    /// How the points were stored.
    pub data: PcdData,
}

/// One field of the header: its name, the byte size and type letter of one value, and count.
#[derive(Clone, Debug)]
struct Field {
    name: String,
    size: usize,
    kind: u8,
    count: usize,
}

/// The header's values, before validation.
#[derive(Debug, Default)]
struct Header {
    fields: Vec<String>,
    sizes: Vec<usize>,
    kinds: Vec<u8>,
    counts: Option<Vec<usize>>,
    width: Option<u32>,
    height: Option<u32>,
    viewpoint: Option<Pose>,
    points: Option<u64>,
    data: Option<String>,
}

fn format_error(message: String) -> Error {
    Error::new(ErrorKind::Format, message)
}

fn parse_list<T: std::str::FromStr>(keyword: &str, values: &[&str], line: usize) -> Result<Vec<T>> {
    values
        .iter()
        .map(|v| {
            v.parse::<T>().map_err(|_| {
                format_error(format!("PCD header line {line}: bad {keyword} value '{v}'"))
            })
        })
        .collect()
}

fn parse_one<T: std::str::FromStr>(keyword: &str, values: &[&str], line: usize) -> Result<T> {
    match values {
        [v] => v.parse::<T>().map_err(|_| {
            format_error(format!("PCD header line {line}: bad {keyword} value '{v}'"))
        }),
        _ => Err(format_error(format!(
            "PCD header line {line}: {keyword} takes one value, found {}",
            values.len()
        ))),
    }
}

impl Header {
    /// Reads header lines up to and including `DATA`; returns the header and the byte offset
    /// of the first point.
    fn parse(data: &[u8]) -> Result<(Header, usize)> {
        let mut h = Header::default();
        let mut pos = 0;
        let mut line_no = 0;
        while h.data.is_none() {
            if pos >= data.len() {
                return Err(format_error(
                    "not a PCD file: the header ends without a DATA line".into(),
                ));
            }
            let end = data[pos..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(data.len(), |i| pos + i);
            let raw = &data[pos..end];
            pos = (end + 1).min(data.len());
            line_no += 1;
            let line = std::str::from_utf8(raw)
                .map_err(|_| format_error(format!("not a PCD file: line {line_no} is not text")))?
                .trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut words = line.split_whitespace();
            let keyword = words.next().unwrap_or_default();
            let values: Vec<&str> = words.collect();
            h.set(keyword, &values, line_no)?;
        }
        Ok((h, pos))
    }

    fn set(&mut self, keyword: &str, values: &[&str], line: usize) -> Result<()> {
        match keyword {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => self.fields = values.iter().map(|s| s.to_string()).collect(),
            "SIZE" => self.sizes = parse_list(keyword, values, line)?,
            "TYPE" => {
                self.kinds = values
                    .iter()
                    .map(|v| match v.as_bytes() {
                        [k @ (b'F' | b'I' | b'U')] => Ok(*k),
                        _ => Err(format_error(format!(
                            "PCD header line {line}: bad TYPE value '{v}' (F, I or U)"
                        ))),
                    })
                    .collect::<Result<_>>()?
            }
            "COUNT" => self.counts = Some(parse_list(keyword, values, line)?),
            "WIDTH" => self.width = Some(parse_one(keyword, values, line)?),
            "HEIGHT" => self.height = Some(parse_one(keyword, values, line)?),
            "POINTS" => self.points = Some(parse_one(keyword, values, line)?),
            "VIEWPOINT" => {
                let v: Vec<f32> = parse_list(keyword, values, line)?;
                let [tx, ty, tz, qw, qx, qy, qz] = v[..] else {
                    return Err(format_error(format!(
                        "PCD header line {line}: VIEWPOINT takes 7 values, found {}",
                        v.len()
                    )));
                };
                self.viewpoint = Some(Pose {
                    translation: [tx, ty, tz],
                    rotation: [qw, qx, qy, qz],
                });
            }
            "DATA" => self.data = Some(parse_one::<String>(keyword, values, line)?),
            _ => {
                return Err(format_error(format!(
                    "not a PCD file: unknown header keyword '{keyword}' on line {line}"
                )))
            }
        }
        Ok(())
    }

    /// The fields with their sizes, types and counts, checked.
    fn fields(&self) -> Result<Vec<Field>> {
        let n = self.fields.len();
        if n == 0 {
            return Err(format_error("PCD header has no FIELDS".into()));
        }
        let counts = self.counts.clone().unwrap_or_else(|| vec![1; n]);
        if self.sizes.len() != n || self.kinds.len() != n || counts.len() != n {
            return Err(format_error(format!(
                "PCD header: {n} FIELDS but {} SIZE, {} TYPE and {} COUNT values",
                self.sizes.len(),
                self.kinds.len(),
                counts.len()
            )));
        }
        let mut out = Vec::with_capacity(n);
        let columns = self
            .fields
            .iter()
            .zip(&self.sizes)
            .zip(&self.kinds)
            .zip(&counts);
        for (((name, &size), &kind), &count) in columns {
            let valid = match kind {
                b'F' => matches!(size, 4 | 8),
                _ => matches!(size, 1 | 2 | 4 | 8),
            };
            if !valid {
                return Err(format_error(format!(
                    "PCD field {name}: TYPE {} with SIZE {size} is not a number type",
                    kind as char
                )));
            }
            if count == 0 || count > 1 << 20 {
                return Err(format_error(format!("PCD field {name}: bad COUNT {count}")));
            }
            out.push(Field {
                name: name.clone(),
                size,
                kind,
                count,
            });
        }
        Ok(out)
    }
}

/// Decodes one little-endian value of `field`'s type.
fn decode(field: &Field, b: &[u8]) -> f64 {
    let mut a = [0u8; 8];
    a[..b.len()].copy_from_slice(b);
    let u = u64::from_le_bytes(a);
    match (field.kind, field.size) {
        (b'F', 4) => f32::from_bits(u as u32) as f64,
        (b'F', _) => f64::from_bits(u),
        (b'I', 1) => u as u8 as i8 as f64,
        (b'I', 2) => u as u16 as i16 as f64,
        (b'I', 4) => u as u32 as i32 as f64,
        (b'I', _) => u as i64 as f64,
        _ => u as f64,
    }
}

/// Parses the bytes of a PCD file.
pub fn parse_pcd(data: &[u8]) -> Result<PcdCloud> {
    let (header, start) = Header::parse(data)?;
    let fields = header.fields()?;
    let width = header
        .width
        .ok_or_else(|| format_error("PCD header has no WIDTH".into()))?;
    let height = header.height.unwrap_or(1);
    let count = width as u64 * height as u64;
    if let Some(points) = header.points {
        if points != count {
            return Err(format_error(format!(
                "PCD header: POINTS {points} is not WIDTH x HEIGHT = {width} x {height}"
            )));
        }
    }
    // Column (in values) and byte offset of x, y and z within a point.
    let mut xyz = [None::<(usize, usize, usize)>; 3];
    let (mut column, mut offset) = (0, 0);
    for (i, f) in fields.iter().enumerate() {
        if let Some(axis) = ["x", "y", "z"].iter().position(|&a| a == f.name) {
            if f.count != 1 {
                return Err(format_error(format!(
                    "PCD field {}: COUNT must be 1, found {}",
                    f.name, f.count
                )));
            }
            xyz[axis] = Some((i, column, offset));
        }
        column += f.count;
        offset += f.size * f.count;
    }
    let [Some(x), Some(y), Some(z)] = xyz else {
        return Err(format_error(format!(
            "PCD file has no x y z fields (FIELDS {})",
            header.fields.join(" ")
        )));
    };
    let (values_per_point, point_bytes) = (column, offset);
    let encoding = header.data.as_deref().unwrap_or_default();
    let (points, data_kind) =
        match encoding {
            "ascii" => (
                ascii_points(&data[start..], count, values_per_point, [x, y, z], &fields)?,
                PcdData::Ascii,
            ),
            "binary" => (
                binary_points(data, start, count, point_bytes, [x, y, z], &fields)?,
                PcdData::Binary,
            ),
            "binary_compressed" => return Err(format_error(
                "PCD DATA binary_compressed is not supported: save the cloud as binary or ascii \
                 (e.g. pcl_convert_pcd_ascii_binary in.pcd out.pcd 1)"
                    .into(),
            )),
            other => {
                return Err(format_error(format!(
                    "PCD DATA '{other}' is not ascii, binary or binary_compressed"
                )))
            }
        };
    Ok(PcdCloud {
        points,
        viewpoint: header.viewpoint.unwrap_or(Pose::IDENTITY),
        width,
        height,
        fields: header.fields,
        data: data_kind,
    })
}

type Column = (usize, usize, usize);

fn ascii_points(
    data: &[u8],
    count: u64,
    values: usize,
    xyz: [Column; 3],
    fields: &[Field],
) -> Result<Vec<Point3>> {
    let text = std::str::from_utf8(data).map_err(|e| {
        format_error(format!(
            "PCD ascii data is not text (invalid byte {} bytes into the data)",
            e.valid_up_to()
        ))
    })?;
    let mut points = Vec::new();
    let most = (count.min(usize::MAX as u64) as usize).min(data.len() / 6);
    crate::reserve(&mut points, most, "the PCD's points")?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    for i in 0..count {
        let Some((line, text)) = lines.next() else {
            return Err(format_error(format!(
                "PCD ascii data truncated: {i} of {count} points"
            )));
        };
        let words: Vec<&str> = text.split_whitespace().collect();
        if words.len() != values {
            return Err(format_error(format!(
                "PCD ascii point {i} (data line {}): {} values, expected {values}",
                line + 1,
                words.len()
            )));
        }
        let mut p = [0f32; 3];
        for (axis, &(field, column, _)) in xyz.iter().enumerate() {
            let v: f64 = words[column].parse().map_err(|_| {
                format_error(format!(
                    "PCD ascii point {i}: bad {} value '{}'",
                    fields[field].name, words[column]
                ))
            })?;
            p[axis] = v as f32;
        }
        points.push(p);
    }
    Ok(points)
}

fn binary_points(
    data: &[u8],
    start: usize,
    count: u64,
    point_bytes: usize,
    xyz: [Column; 3],
    fields: &[Field],
) -> Result<Vec<Point3>> {
    let body = &data[start..];
    let needed = count.saturating_mul(point_bytes as u64);
    if (body.len() as u64) < needed {
        return Err(format_error(format!(
            "PCD binary data truncated: {count} points of {point_bytes} bytes need {needed} bytes \
             from byte offset {start}, {} left",
            body.len()
        )));
    }
    Ok(body
        .chunks_exact(point_bytes.max(1))
        .take(count as usize)
        .map(|rec| {
            xyz.map(|(field, _, offset)| {
                let f = &fields[field];
                decode(f, &rec[offset..offset + f.size]) as f32
            })
        })
        .collect())
}

/// Reads a PCD file.
pub fn read_pcd(path: impl AsRef<Path>) -> Result<PcdCloud> {
    crate::read_file(path.as_ref(), parse_pcd)
}

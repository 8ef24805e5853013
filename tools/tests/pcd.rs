//! Point cloud files: PCD as PCL writes it (ASCII and binary, any fields beside x y z, organized
//! clouds, NaN points, viewpoints) and text point clouds, plain and bzip2-compressed. Every
//! fixture is made here, by hand, byte by byte.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::io::Write;

use octobatch::ErrorKind;
use octobatch_tools::{parse_pcd, read_cloud, read_pcd, CloudFormat, PcdData};

/// A PCD header as PCL's `PCDWriter::generateHeader` writes it; `columns` holds the FIELDS,
/// SIZE, TYPE and COUNT lines' values.
fn header(columns: [&str; 4], w: u32, h: u32, vp: &str, data: &str) -> String {
    let [fields, size, kind, count] = columns;
    format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\n\
         TYPE {kind}\nCOUNT {count}\nWIDTH {w}\nHEIGHT {h}\nVIEWPOINT {vp}\nPOINTS {}\nDATA {data}\n",
        w * h
    )
}

/// `name` in this process's scratch directory (the one test that writes files removes it).
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("octobatch-pcd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn ascii_with_colour_as_pcl_writes_point_xyzrgb() {
    let mut text = header(
        ["x y z rgb", "4 4 4 4", "F F F F", "1 1 1 1"],
        3,
        1,
        "0 0 0 1 0 0 0",
        "ascii",
    );
    text += "0.93773 0.33763 0 4.2108e+06\n-1.5 2.25 3e-2 4.2108e+06\n7 8 9 0\n";
    let cloud = parse_pcd(text.as_bytes()).unwrap();
    assert_eq!(cloud.data, PcdData::Ascii);
    assert_eq!(
        cloud.points,
        vec![[0.93773, 0.33763, 0.0], [-1.5, 2.25, 0.03], [7.0, 8.0, 9.0]]
    );
    assert_eq!((cloud.width, cloud.height), (3, 1));
    assert_eq!(cloud.fields, ["x", "y", "z", "rgb"]);
    assert_eq!(cloud.viewpoint, octobatch::Pose::IDENTITY);
}

#[test]
fn ascii_organized_with_nan_comments_and_a_viewpoint() {
    let mut text = String::from("# written by hand\n");
    text += &header(
        ["y x z", "4 4 4", "F F F", "1 1 1"],
        2,
        2,
        "1 2 3 0.6 0 0 0.8",
        "ascii",
    );
    text += "1 2 3\nnan nan nan\n\n4 5 6\n-7 -8 -9\n";
    let cloud = parse_pcd(text.as_bytes()).unwrap();
    assert_eq!(cloud.points.len(), 4);
    assert_eq!(
        cloud.points[0],
        [2.0, 1.0, 3.0],
        "x and y are found by name"
    );
    assert!(cloud.points[1].iter().all(|c| c.is_nan()));
    assert_eq!(cloud.points[3], [-8.0, -7.0, -9.0]);
    assert_eq!(cloud.viewpoint.translation, [1.0, 2.0, 3.0]);
    assert_eq!(cloud.viewpoint.rotation, [0.6, 0.0, 0.0, 0.8]);
}

/// A binary PCD with fields of every width around x y z: u16 ring, f32 x, y, z, a padding
/// field of three bytes, f64 time, i8 flag.
fn binary_fixture(points: &[[f32; 3]]) -> Vec<u8> {
    let mut out = header(
        [
            "ring x y z _ time flag",
            "2 4 4 4 1 8 1",
            "U F F F U F I",
            "1 1 1 1 3 1 1",
        ],
        points.len() as u32,
        1,
        "0 0 0 1 0 0 0",
        "binary",
    )
    .into_bytes();
    for (i, p) in points.iter().enumerate() {
        out.extend_from_slice(&(i as u16).to_le_bytes());
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
        }
        out.extend_from_slice(&[0xAB; 3]);
        out.extend_from_slice(&(i as f64 * 0.1).to_le_bytes());
        out.push(0xFF);
    }
    out
}

#[test]
fn binary_with_mixed_fields_and_padding() {
    let points = [[1.0, -2.0, 3.5], [f32::NAN, 0.0, 0.0], [1e-3, 2e3, -7.25]];
    let cloud = parse_pcd(&binary_fixture(&points)).unwrap();
    assert_eq!(cloud.data, PcdData::Binary);
    assert_eq!(cloud.points.len(), 3);
    assert_eq!(cloud.points[0], points[0]);
    assert!(cloud.points[1][0].is_nan());
    assert_eq!(cloud.points[2], points[2]);
}

#[test]
fn binary_doubles_and_integer_coordinates() {
    let mut out = header(
        ["x y z", "8 8 8", "F F F", "1 1 1"],
        2,
        1,
        "0 0 0 1 0 0 0",
        "binary",
    )
    .into_bytes();
    for v in [0.125f64, -1e6, 3.0, 1.0, 2.0, 4.0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(
        parse_pcd(&out).unwrap().points,
        vec![[0.125, -1e6, 3.0], [1.0, 2.0, 4.0]]
    );
    let mut ints = header(
        ["x y z", "2 2 4", "I I U", "1 1 1"],
        1,
        1,
        "0 0 0 1 0 0 0",
        "binary",
    )
    .into_bytes();
    ints.extend_from_slice(&(-3i16).to_le_bytes());
    ints.extend_from_slice(&7i16.to_le_bytes());
    ints.extend_from_slice(&9u32.to_le_bytes());
    assert_eq!(parse_pcd(&ints).unwrap().points, vec![[-3.0, 7.0, 9.0]]);
}

#[test]
fn older_headers_without_count_viewpoint_or_points() {
    let text =
        "VERSION .5\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n";
    let cloud = parse_pcd(text.as_bytes()).unwrap();
    assert_eq!(cloud.points, vec![[1.0, 2.0, 3.0]]);
}

fn format_error(data: &[u8]) -> String {
    let e = parse_pcd(data).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Format, "{}", e.message());
    e.message().to_string()
}

#[test]
fn corrupt_and_unsupported_files_fail_with_a_format_error() {
    let compressed = header(
        ["x y z", "4 4 4", "F F F", "1 1 1"],
        1,
        1,
        "0 0 0 1 0 0 0",
        "binary_compressed",
    );
    assert!(format_error(compressed.as_bytes()).contains("binary_compressed"));
    let full = binary_fixture(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    for cut in [1, 10, 24] {
        assert!(format_error(&full[..full.len() - cut]).contains("truncated"));
    }
    let ascii = header(
        ["x y z", "4 4 4", "F F F", "1 1 1"],
        3,
        1,
        "0 0 0 1 0 0 0",
        "ascii",
    );
    assert!(format_error(format!("{ascii}1 2 3\n4 5 6\n").as_bytes()).contains("truncated"));
    assert!(format_error(format!("{ascii}1 2 3\n4 5\n7 8 9\n").as_bytes()).contains("values"));
    assert!(format_error(format!("{ascii}1 2 3\n4 x 6\n7 8 9\n").as_bytes()).contains("bad y"));
    let no_z = header(["x y", "4 4", "F F", "1 1"], 1, 1, "0 0 0 1 0 0 0", "ascii");
    assert!(format_error(no_z.as_bytes()).contains("no x y z"));
    let mismatch = header(
        ["x y z", "4 4", "F F F", "1 1 1"],
        1,
        1,
        "0 0 0 1 0 0 0",
        "ascii",
    );
    assert!(format_error(mismatch.as_bytes()).contains("SIZE"));
    let bad_type = header(
        ["x y z", "4 4 3", "F F F", "1 1 1"],
        1,
        1,
        "0 0 0 1 0 0 0",
        "ascii",
    );
    assert!(format_error(bad_type.as_bytes()).contains("not a number type"));
    let points = ascii.replace("POINTS 3", "POINTS 4");
    assert!(format_error(points.as_bytes()).contains("POINTS"));
    assert!(format_error(b"VERSION 0.7\nFIELDS x y z\n").contains("DATA"));
    assert!(format_error(b"hello world\n").contains("not a PCD file"));
    assert!(format_error(&[0xff, 0xfe, b'\n']).contains("not a PCD file"));
    let vp = ascii.replace("VIEWPOINT 0 0 0 1 0 0 0", "VIEWPOINT 0 0 0 1");
    assert!(format_error(vp.as_bytes()).contains("VIEWPOINT"));
}

#[test]
fn files_are_told_apart_by_name_and_content() {
    let pcd = scratch("cloud.pcd");
    std::fs::write(&pcd, binary_fixture(&[[1.0, 2.0, 3.0]])).unwrap();
    let cloud = read_cloud(&pcd).unwrap();
    assert_eq!((cloud.format, cloud.frame), (CloudFormat::Pcd, None));
    assert_eq!(read_pcd(&pcd).unwrap().points, cloud.points);

    let with_vp = scratch("viewpoint.data");
    let mut text = header(
        ["x y z", "4 4 4", "F F F", "1 1 1"],
        1,
        1,
        "1 0 0 1 0 0 0",
        "ascii",
    );
    text += "1 2 3\n";
    std::fs::write(&with_vp, text).unwrap();
    let cloud = read_cloud(&with_vp).unwrap();
    assert_eq!(
        cloud.format,
        CloudFormat::Pcd,
        "a PCD header is recognised without the name"
    );
    assert_eq!(cloud.frame.unwrap().translation, [1.0, 0.0, 0.0]);

    let plain = scratch("scan.txt");
    std::fs::write(&plain, "1 2 3\n4 5 6\n").unwrap();
    let cloud = read_cloud(&plain).unwrap();
    assert_eq!((cloud.format, cloud.points.len()), (CloudFormat::Text, 2));

    let bz2 = scratch("scan.dat.bz2");
    let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
    for i in 0..1000 {
        writeln!(enc, "{} {} {}", i, -i, i as f32 * 0.5).unwrap();
    }
    std::fs::write(&bz2, enc.finish().unwrap()).unwrap();
    let cloud = read_cloud(&bz2).unwrap();
    assert_eq!(cloud.points.len(), 1000);
    assert_eq!(cloud.points[999], [999.0, -999.0, 499.5]);

    let broken = scratch("broken.pcd");
    std::fs::write(&broken, b"VERSION 0.7\n").unwrap();
    let e = read_cloud(&broken).unwrap_err();
    assert!(e.message().contains("broken.pcd"), "{}", e.message());
    let e = read_cloud(scratch("missing.pcd")).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    // Passed: the scratch directory goes.
    std::fs::remove_dir_all(pcd.parent().unwrap()).unwrap();
}

#[test]
fn debian_scan_dat_reads_through_bzip2() {
    let Some(scan_dat) = common::debian_data("scan.dat.bz2") else {
        return;
    };
    let cloud = read_cloud(scan_dat).unwrap();
    assert_eq!(cloud.points.len(), 88206);
    assert_eq!(cloud.points[0], [-0.0434742, -4.82982, 0.499645]);
}

//! Hostile files: tiny inputs that declare enormous counts (nodes, points, edges, tree sizes) to
//! every reader. Each must fail with a format error at once, and the memory it allocates must stay
//! in proportion to the bytes present, never to the counts the file claims. A counting allocator
//! measures the peak of each read.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use octobatch::{ErrorKind, Map, Options};
use octobatch_tools::text::{points_from_bytes_within, TextLimits};
use octobatch_tools::{parse_pcd, ScanGraph};

/// The system allocator, counting the bytes in use and their peak.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is passed on to `System` unchanged; only counters are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc(layout);
        if !p.is_null() {
            let now = IN_USE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        System.dealloc(p, layout);
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Runs `read` on `data`, checks that it fails with a format error, and returns the most bytes
/// it held at once beyond what was in use before.
fn peak_of_failing_read<T: std::fmt::Debug>(
    what: &str,
    data: &[u8],
    read: impl FnOnce(&[u8]) -> octobatch::Result<T>,
) -> usize {
    let before = IN_USE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let result = read(data);
    let peak = PEAK.load(Ordering::Relaxed) - before;
    let error = result.expect_err(what);
    assert_eq!(error.kind(), ErrorKind::Format, "{what}: {error}");
    println!(
        "{what}: {} input bytes, peak {peak} bytes: {error}",
        data.len()
    );
    peak
}

/// The most a read may hold for `bytes` of input: a fixed allowance plus a multiple of the input.
fn allowance(bytes: usize) -> usize {
    (1 << 20) + 64 * bytes
}

fn le(values: &[u32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A case: its name, the file's bytes, and the read that must fail (returning its peak).
type Case = (&'static str, Vec<u8>, fn(&[u8]) -> usize);

#[test]
fn huge_declared_counts_cost_only_the_bytes_present() {
    let mut cases: Vec<Case> = Vec::new();
    // ScanGraph: 2^32 - 1 nodes; a node with 2^32 - 1 points; 2^32 - 1 edges after one node.
    cases.push(("graph nodes", le(&[u32::MAX, 0]), |d| {
        peak_of_failing_read("graph nodes", d, ScanGraph::from_bytes)
    }));
    cases.push(("graph points", le(&[1, u32::MAX, 0, 0, 0]), |d| {
        peak_of_failing_read("graph points", d, ScanGraph::from_bytes)
    }));
    // One node of no points, its pose (3 and 4 components of 8 bytes) and id 7, then the edges.
    let mut one_node = le(&[1, 0, 3]);
    one_node.extend([0u8; 3 * 8]);
    one_node.extend(le(&[4]));
    one_node.extend([0u8; 4 * 8]);
    one_node.extend(le(&[7, u32::MAX, 7]));
    cases.push(("graph edges", one_node, |d| {
        peak_of_failing_read("graph edges", d, ScanGraph::from_bytes)
    }));
    // PCD: 4 * 10^9 points declared, one present, in each encoding.
    for (name, data) in [("pcd ascii", "ascii\n1 2 3\n"), ("pcd binary", "binary\n")] {
        let header = format!(
            "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4000000000\n\
             HEIGHT 1\nPOINTS 4000000000\nDATA {data}"
        );
        cases.push((name, header.into_bytes(), |d| {
            peak_of_failing_read("pcd", d, parse_pcd)
        }));
    }
    // .bt and .ot: 2^62 nodes declared, one byte of node data.
    let bt =
        b"# Octomap OcTree binary file\nid OcTree\nsize 4611686018427387904\nres 0.1\ndata\n\x0f"
            .to_vec();
    cases.push(("bt", bt, |d| {
        peak_of_failing_read("bt", d, |d| {
            Map::new(0.1, Options::default())?.read_binary(d)
        })
    }));
    let ot =
        b"# Octomap OcTree file\nid OcTree\nsize 4611686018427387904\nres 0.1\ndata\n\0\0\x80\x3f\xff\xff"
            .to_vec();
    cases.push(("ot", ot, |d| {
        peak_of_failing_read("ot", d, |d| Map::read(d, Options::default()))
    }));
    // Text: more points than the limit allows.
    let text = "0 0 0\n".repeat(1000).into_bytes();
    cases.push(("text", text, |d| {
        let limits = TextLimits {
            max_points: 10,
            ..TextLimits::default()
        };
        peak_of_failing_read("text", d, |d| points_from_bytes_within(d, &limits))
    }));

    for (what, data, read) in cases {
        let peak = read(&data);
        assert!(
            peak <= allowance(data.len()),
            "{what}: {peak} bytes for {} bytes of input",
            data.len()
        );
    }
}

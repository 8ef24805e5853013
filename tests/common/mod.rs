//! Shared by the integration tests (`mod common;`): Debian's example data and tools, and the
//! corridor set, found or skipped where everyone sees it.
//!
//! A test whose data or tool is missing leaves out the part that needs it with a line
//! `SKIPPED: <test> (<why>)` on stderr, also appended to the file that `OCTOBATCH_SKIP_LOG`
//! names (scripts/test.sh counts them there, since cargo shows no output of a passing test).
//! Under `CI=true` (or `CI=1`) the test fails instead: a CI run cannot pass with its data-driven
//! half left out.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

/// Debian's OctoMap example data (package liboctomap-dev).
pub const DEBIAN_DATA: &str = "/usr/share/doc/liboctomap-dev/examples/data";

/// Where Debian's OctoMap tools live (package octomap-tools).
pub const DEBIAN_TOOLS: &str = "/usr/bin";

/// True under `CI=true` or `CI=1`: nothing may be skipped.
pub fn strict() -> bool {
    std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
}

/// The running test's name (libtest names each test's thread after it).
fn test_name() -> String {
    std::thread::current()
        .name()
        .filter(|n| *n != "main")
        .unwrap_or("a test")
        .to_string()
}

/// Leaves out the running test's part that needs something missing: prints and logs
/// `SKIPPED: <test> (<why>)`, or under CI=true fails the test.
#[track_caller]
pub fn skip(why: &str) {
    let test = test_name();
    assert!(
        !strict(),
        "{test}: {why}; CI=true: a missing prerequisite fails the test instead of skipping it"
    );
    let line = format!("SKIPPED: {test} ({why})");
    eprintln!("{line}");
    if let Some(log) = std::env::var_os("OCTOBATCH_SKIP_LOG") {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log)
            .unwrap_or_else(|e| panic!("OCTOBATCH_SKIP_LOG={}: {e}", Path::new(&log).display()));
        f.write_all(format!("{line}\n").as_bytes())
            .expect("writes the skip log");
    }
}

/// A file of Debian's example data (`geb079.bt`, `scan.dat.bz2`, `spherical_scan.graph`), or
/// None after [`skip`] when it is not installed.
#[track_caller]
pub fn debian_data(name: &str) -> Option<PathBuf> {
    let p = Path::new(DEBIAN_DATA).join(name);
    if p.is_file() {
        Some(p)
    } else {
        skip(&format!(
            "{} not found; install the Debian package liboctomap-dev",
            p.display()
        ));
        None
    }
}

/// One of Debian's OctoMap tools (`graph2tree`, `compare_octrees`), or None after [`skip`] when
/// it is not installed.
#[track_caller]
pub fn debian_tool(name: &str) -> Option<PathBuf> {
    let p = Path::new(DEBIAN_TOOLS).join(name);
    if p.is_file() {
        Some(p)
    } else {
        skip(&format!(
            "{} not found; install the Debian package octomap-tools",
            p.display()
        ));
        None
    }
}

/// The corridor set that OctoMap wrote (ctest's test_corridor generates it), named by
/// `OCTOBATCH_CORRIDOR_GRAPH`: None after [`skip`] when the variable is not set. A set variable
/// that names no readable file fails the test, CI or not.
#[track_caller]
pub fn corridor_graph() -> Option<PathBuf> {
    let Some(path) = std::env::var_os("OCTOBATCH_CORRIDOR_GRAPH") else {
        skip(
            "OCTOBATCH_CORRIDOR_GRAPH is not set; point it at the corridor.graph that ctest's \
             test_corridor writes into the build directory",
        );
        return None;
    };
    let path = PathBuf::from(path);
    match std::fs::File::open(&path).and_then(|f| f.metadata()) {
        Ok(m) if m.is_file() => Some(path),
        Ok(_) => panic!("OCTOBATCH_CORRIDOR_GRAPH={}: not a file", path.display()),
        Err(e) => panic!(
            "OCTOBATCH_CORRIDOR_GRAPH={}: cannot read it: {e}",
            path.display()
        ),
    }
}

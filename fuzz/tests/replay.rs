//! The stable replay of the fuzz corpora: every file of `fuzz/corpus/<target>/` (the seeds that
//! `scripts/fuzz-corpus.sh` makes from Debian's data, and what fuzzing added), of
//! `fuzz/regressions/<target>/` (inputs of bugs found, kept in git) and of
//! `fuzz/artifacts/<target>/` (crashes of local fuzz runs) goes to the target's function in
//! `octobatch_fuzz`, the code the libFuzzer targets run.
//!
//! A target without corpus files fails the test when `CI=true`, and prints a `SKIPPED` line
//! otherwise: the replay never passes silently on nothing.
//!
//! Run: `cargo test --manifest-path fuzz/Cargo.toml --release --no-default-features`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

fn replay(target: &str) {
    let (name, run) = octobatch_fuzz::TARGETS
        .into_iter()
        .find(|(n, _)| *n == target)
        .expect("target");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let corpus = files(&root.join("corpus").join(name));
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    if corpus.is_empty() {
        let message = format!(
            "no corpus files in fuzz/corpus/{name}/ (make them with scripts/fuzz-corpus.sh)"
        );
        assert!(!ci, "{message}");
        // Written to stderr directly: the test harness would hide eprintln! of a passing test.
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: replay of fuzz/corpus/{name}: {message}"
        );
    }
    let mut all = corpus;
    all.extend(files(&root.join("regressions").join(name)));
    all.extend(files(&root.join("artifacts").join(name)));
    let start = Instant::now();
    let mut slowest = (0.0, String::new());
    for path in &all {
        let data = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let one = Instant::now();
        let outcome = std::panic::catch_unwind(|| run(&data));
        if let Err(e) = outcome {
            eprintln!("{name}: failed on {}", path.display());
            std::panic::resume_unwind(e);
        }
        let seconds = one.elapsed().as_secs_f64();
        if seconds > slowest.0 {
            slowest = (seconds, path.display().to_string());
        }
    }
    let _ = writeln!(
        std::io::stderr(),
        "{name}: replayed {} inputs in {:.2} s (slowest {:.1} ms: {})",
        all.len(),
        start.elapsed().as_secs_f64(),
        slowest.0 * 1e3,
        slowest.1
    );
}

#[test]
fn bt() {
    replay("bt");
}

#[test]
fn ot() {
    replay("ot");
}

#[test]
fn graph() {
    replay("graph");
}

#[test]
fn pcd() {
    replay("pcd");
}

#[test]
fn text() {
    replay("text");
}

#[test]
fn compute_update() {
    replay("compute_update");
}

#[test]
fn map_ops() {
    replay("map_ops");
}

#[test]
fn c_abi() {
    replay("c_abi");
}

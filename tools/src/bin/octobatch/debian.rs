//! `graph2tree --compare`: runs Debian's graph2tree on the same input and flags in a scratch
//! directory, times it, and compares the files it writes with ours byte for byte.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use serde_json::json;

use crate::args::Graph2treeArgs;
use crate::fail::{Fail, Result};

/// The three files graph2tree writes for the output name `bt`: `.bt`, `.bt.ot`, `.bt_ml.ot`.
pub fn output_files(bt: &Path) -> [PathBuf; 3] {
    [
        bt.to_path_buf(),
        with_suffix(bt, ".ot"),
        with_suffix(bt, "_ml.ot"),
    ]
}

/// `path` with `suffix` appended to its name, as graph2tree names its files.
pub fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// What Debian's graph2tree did.
#[derive(Debug)]
pub struct Comparison {
    /// Its own "time to insert scans".
    pub insert_seconds: Option<f64>,
    /// Its whole run, reading and writing included.
    pub total_seconds: f64,
    /// For each file (the three maps, and the log with `-log`): its name and whether ours is
    /// identical.
    pub identical: Vec<(String, bool)>,
}

impl Comparison {
    /// True when all three files are identical.
    pub fn all_identical(&self) -> bool {
        self.identical.iter().all(|(_, same)| *same)
    }

    /// The comparison as JSON, with the speed-ups over our times.
    pub fn json(&self, insert: f64, total: f64) -> serde_json::Value {
        json!({
            "graph2tree_insert_seconds": self.insert_seconds,
            "graph2tree_total_seconds": self.total_seconds,
            "speedup_insert": self.insert_seconds.map(|s| s / insert.max(1e-9)),
            "speedup_total": self.total_seconds / total.max(1e-9),
            "identical": self.all_identical(),
            "files": self.identical.iter().map(|(f, same)| json!({"file": f, "identical": same})).collect::<Vec<_>>(),
        })
    }

    /// The comparison as text, with the speed-ups over our times.
    pub fn text(&self, insert: f64, total: f64) -> String {
        let mut s = String::from("Debian graph2tree on the same input and flags:\n");
        if let Some(t) = self.insert_seconds {
            s += &format!(
                "  time to insert scans: {t:.3} s (octobatch {insert:.3} s): {:.2}x faster\n",
                t / insert.max(1e-9)
            );
        }
        s += &format!(
            "  whole run: {:.3} s (octobatch {total:.3} s): {:.2}x faster\n",
            self.total_seconds,
            self.total_seconds / total.max(1e-9)
        );
        for (f, same) in &self.identical {
            s += &format!("  {f}: {}\n", if *same { "identical" } else { "DIFFERENT" });
        }
        s
    }
}

/// graph2tree's command line for these options.
fn arguments(args: &Graph2treeArgs, output: &Path) -> Vec<String> {
    let mut v = vec![
        "-i".into(),
        args.input.display().to_string(),
        "-o".into(),
        output.display().to_string(),
        "-res".into(),
        format!("{}", args.res),
        "-m".into(),
        format!("{}", args.maxrange),
        "-n".into(),
        format!("{}", args.max_scans),
    ];
    let flags = [
        (args.log, "-log"),
        (args.global, "-g"),
        (args.simple, "-simple"),
        (args.discretize, "-discretize"),
        (args.compress_ml, "-compressML"),
    ];
    v.extend(
        flags
            .iter()
            .filter(|(on, _)| *on)
            .map(|(_, f)| f.to_string()),
    );
    for (flag, values) in [("-clamping", &args.clamping), ("-sensor", &args.sensor)] {
        if let Some(values) = values {
            v.push(flag.into());
            v.extend(values.iter().map(|x| format!("{x}")));
        }
    }
    v
}

/// "time to insert scans: 1.234 sec" from graph2tree's output.
fn insert_time(stdout: &str) -> Option<f64> {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("time to insert scans:"))?;
    line.split_whitespace().nth(4)?.parse().ok()
}

/// Runs Debian's graph2tree as `args` ask and compares its files with ours (`ours`, the .bt).
pub fn compare(args: &Graph2treeArgs, ours: &Path) -> Result<Comparison> {
    let scratch = std::env::temp_dir().join(format!("octobatch-compare-{}", std::process::id()));
    std::fs::create_dir_all(&scratch)
        .map_err(|e| Fail::new(format!("cannot create {}: {e}", scratch.display())))?;
    let name = ours.file_name().unwrap_or_else(|| "map.bt".as_ref());
    let theirs = scratch.join(name);
    let start = Instant::now();
    let run = Command::new(&args.graph2tree_bin)
        .args(arguments(args, &theirs))
        .stdin(Stdio::null())
        .output();
    let total_seconds = start.elapsed().as_secs_f64();
    let result = match run {
        Err(e) => Err(Fail::new(format!(
            "cannot run {} for --compare: {e} (install octomap-tools)",
            args.graph2tree_bin.display()
        ))),
        Ok(o) if !o.status.success() => Err(Fail::new(format!(
            "{} failed ({}): {}",
            args.graph2tree_bin.display(),
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ))),
        Ok(o) => {
            let stdout = String::from_utf8_lossy(&o.stdout);
            let mut files: Vec<(PathBuf, PathBuf)> = output_files(ours)
                .into_iter()
                .zip(output_files(&theirs))
                .collect();
            if args.log {
                files.push((with_suffix(ours, ".log"), with_suffix(&theirs, ".log")));
            }
            let identical = files
                .iter()
                .map(|(a, b)| {
                    let same =
                        matches!((std::fs::read(a), std::fs::read(b)), (Ok(x), Ok(y)) if x == y);
                    (a.display().to_string(), same)
                })
                .collect();
            Ok(Comparison {
                insert_seconds: insert_time(&stdout),
                total_seconds,
                identical,
            })
        }
    };
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_insert_time_and_names_the_files() {
        assert_eq!(insert_time("x\ntime to insert scans: 1.5 sec\n"), Some(1.5));
        assert_eq!(insert_time("nothing"), None);
        let f = output_files(Path::new("out/map.bt"));
        assert_eq!(f[1], Path::new("out/map.bt.ot"));
        assert_eq!(f[2], Path::new("out/map.bt_ml.ot"));
    }
}

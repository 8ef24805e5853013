//! `octobatch bench`: runs the C++ benchmark program (which links Debian's liboctomap, so that
//! OctoMap and every method run in one process on the same scans), reads the CSV it writes and
//! draws FPS against threads per method.

use std::path::Path;
use std::process::{Command, ExitCode, Stdio};

use plotters::prelude::*;
use serde_json::json;

use crate::args::BenchArgs;
use crate::fail::{Fail, Result};
use crate::output::Output;
use crate::plot::{check_output, color, draw_error, register_font, FONT};

/// One row of the benchmark's CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Dataset name (corridor, scan, spherical).
    pub dataset: String,
    /// Resolution in metres.
    pub resolution: f64,
    /// "insert" (insertPointCloud) or "batch" (computeUpdate alone).
    pub kind: String,
    /// "octomap" or an octobatch method.
    pub method: String,
    /// Threads.
    pub threads: u32,
    /// Scans per second.
    pub fps: f64,
}

/// Parses the CSV that octobatch_bench writes (columns found by their header names).
pub fn parse_csv(text: &str, name: &str) -> Result<Vec<Row>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| Fail::new(format!("{name}: empty CSV file")))?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |c: &str| {
        columns.iter().position(|&h| h == c).ok_or_else(|| {
            Fail::new(format!(
                "{name}: the CSV header has no column '{c}' ({header})"
            ))
        })
    };
    let idx = [
        col("dataset")?,
        col("resolution")?,
        col("kind")?,
        col("method")?,
        col("threads")?,
        col("fps")?,
    ];
    let mut rows = Vec::new();
    for (n, line) in lines {
        let v: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |what: &str| Fail::new(format!("{name} line {}: bad {what}", n + 1));
        if v.len() != columns.len() {
            return Err(bad(&format!(
                "row ({} fields, expected {})",
                v.len(),
                columns.len()
            )));
        }
        rows.push(Row {
            dataset: v[idx[0]].to_string(),
            resolution: v[idx[1]].parse().map_err(|_| bad("resolution"))?,
            kind: v[idx[2]].to_string(),
            method: v[idx[3]].to_string(),
            threads: v[idx[4]].parse().map_err(|_| bad("threads"))?,
            fps: v[idx[5]].parse().map_err(|_| bad("fps"))?,
        });
    }
    Ok(rows)
}

/// The benchmark program's arguments for these options.
fn bench_arguments(args: &BenchArgs) -> Vec<String> {
    let mut v = vec!["--csv".to_string(), args.csv.display().to_string()];
    let named = [
        ("--datasets", args.datasets.clone()),
        ("--resolutions", args.resolutions.clone()),
        ("--threads", args.threads.clone()),
        ("--methods", args.methods.clone()),
        ("--repeats", args.repeats.map(|r| r.to_string())),
        ("--scans", args.scans.map(|s| s.to_string())),
        (
            "--graph",
            args.graph.as_ref().map(|g| g.display().to_string()),
        ),
    ];
    for (flag, value) in named {
        if let Some(value) = value {
            v.push(flag.to_string());
            v.push(value);
        }
    }
    v.extend(args.extra.iter().cloned());
    v
}

fn run_bench(args: &BenchArgs, out: &Output) -> Result<()> {
    let bin = &args.bench_bin;
    if !bin.is_file() {
        return Err(Fail::new(format!(
            "benchmark program {} not found: build it with `cmake -S . -B build && cmake --build \
             build --target octobatch_bench`, or name it with --bench-bin",
            bin.display()
        )));
    }
    let mut cmd = Command::new(bin);
    cmd.args(bench_arguments(args));
    if !out.chatty() {
        cmd.stdout(Stdio::null());
    }
    let status = cmd
        .status()
        .map_err(|e| Fail::new(format!("cannot run {}: {e}", bin.display())))?;
    if !status.success() {
        return Err(Fail::new(format!("{} failed ({status})", bin.display())));
    }
    Ok(())
}

/// One panel of the plot: a dataset at a resolution.
struct Panel<'a> {
    dataset: &'a str,
    resolution: f64,
    rows: Vec<&'a Row>,
}

fn panels<'a>(rows: &'a [Row], kind: &str) -> Vec<Panel<'a>> {
    let mut out: Vec<Panel> = Vec::new();
    for r in rows.iter().filter(|r| r.kind == kind) {
        match out
            .iter_mut()
            .find(|p| p.dataset == r.dataset && p.resolution == r.resolution)
        {
            Some(p) => p.rows.push(r),
            None => out.push(Panel {
                dataset: &r.dataset,
                resolution: r.resolution,
                rows: vec![r],
            }),
        }
    }
    out
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    kind: &str,
    path: &Path,
) -> Result<()> {
    let err = draw_error(path);
    let mut methods: Vec<&str> = Vec::new();
    for r in &panel.rows {
        if r.method != "octomap" && !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let octomap = panel
        .rows
        .iter()
        .find(|r| r.method == "octomap")
        .map(|r| r.fps);
    let t_max = panel
        .rows
        .iter()
        .map(|r| r.threads)
        .max()
        .unwrap_or(1)
        .max(2) as f64;
    // Threads on a log scale: x is log2(threads), labelled with the powers of two.
    let x_range = -0.35..t_max.log2() + 0.35;
    let fps_max = panel
        .rows
        .iter()
        .map(|r| r.fps)
        .fold(0.0, f64::max)
        .max(1e-9);
    let what = if kind == "insert" {
        "insertPointCloud"
    } else {
        "computeUpdate"
    };
    // Head room above the data for the legend (about 16 pixels an entry of some 330).
    let legend = ((methods.len() + 1) as f64 * 16.0 + 16.0) / 330.0;
    let legend = legend.min(0.6);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{}, {} m: {what}", panel.dataset, panel.resolution),
            (FONT, 17),
        )
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(55)
        .build_cartesian_2d(x_range.clone(), 0.0..fps_max / (0.9 - legend))
        .map_err(&err)?;
    let power_of_two = |v: &f64| {
        if (v - v.round()).abs() < 1e-6 && *v >= 0.0 {
            format!("{}", 1u64 << (v.round() as u32).min(63))
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .x_desc("threads (log scale)")
        .y_desc("FPS (scans per second)")
        .x_labels(4 * (t_max.log2().ceil() as usize + 1))
        .x_label_formatter(&power_of_two)
        .light_line_style(WHITE.mix(0.0))
        .label_style((FONT, 12))
        .draw()
        .map_err(&err)?;
    if let Some(fps) = octomap {
        chart
            .draw_series(DashedLineSeries::new(
                [(x_range.start, fps), (x_range.end, fps)],
                8,
                5,
                BLACK.stroke_width(2),
            ))
            .map_err(&err)?
            .label(format!("OctoMap (serial) {fps:.1}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    }
    for (i, m) in methods.iter().enumerate() {
        let c = color(i, methods.len());
        let mut pts: Vec<(f64, f64)> = panel
            .rows
            .iter()
            .filter(|r| r.method == *m)
            .map(|r| ((r.threads.max(1) as f64).log2(), r.fps))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(&err)?
            .label(m.to_string())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, c.filled())))
            .map_err(&err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 12))
        .draw()
        .map_err(&err)?;
    Ok(())
}

/// Draws FPS against threads, one panel per dataset and resolution.
pub fn plot(rows: &[Row], kind: &str, path: &Path) -> Result<usize> {
    register_font()?;
    let panels = panels(rows, kind);
    if panels.is_empty() {
        return Err(Fail::new(format!(
            "no '{kind}' rows to plot (run the benchmark without --no-insert, or use --kind batch)"
        )));
    }
    let cols = (panels.len() as f64).sqrt().ceil() as usize;
    let grid_rows = panels.len().div_ceil(cols);
    let (w, h) = (640 * cols as u32, 440 * grid_rows as u32);
    let err = draw_error(path);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    for (panel, area) in panels.iter().zip(root.split_evenly((grid_rows, cols))) {
        draw_panel(&area, panel, kind, path)?;
    }
    root.present().map_err(&err)?;
    Ok(panels.len())
}

/// Runs `octobatch bench`.
pub fn run(args: &BenchArgs, out: &Output) -> Result<ExitCode> {
    if let Some(p) = &args.plot {
        check_output(p)?;
    }
    if !args.no_run {
        run_bench(args, out)?;
    }
    let name = args.csv.display().to_string();
    let text = std::fs::read_to_string(&args.csv)
        .map_err(|e| Fail::new(format!("cannot read {name}: {e}")))?;
    let rows = parse_csv(&text, &name)?;
    let panels = match &args.plot {
        Some(p) => Some(plot(&rows, &args.kind, p)?),
        None => None,
    };
    out.result(
        || match (&args.plot, panels) {
            (Some(p), Some(n)) => format!(
                "{} rows from {name}; plotted {n} panels ({}) to {}\n",
                rows.len(),
                args.kind,
                p.display()
            ),
            _ => format!("{} rows in {name}\n", rows.len()),
        },
        || {
            json!({
                "csv": name,
                "plot": args.plot.as_ref().map(|p| p.display().to_string()),
                "rows": rows.iter().map(|r| json!({
                    "dataset": r.dataset, "resolution": r.resolution, "kind": r.kind,
                    "method": r.method, "threads": r.threads, "fps": r.fps,
                })).collect::<Vec<_>>(),
            })
        },
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_benchmark_csv() {
        let csv = "dataset,resolution,kind,method,threads,scans,total_s,distribute_s,batch_s,update_s,fps\n\
                   corridor,0.1,insert,octomap,1,66,2,0,1,1,33\n\
                   corridor,0.1,insert,auto,2,66,1,0,0.5,0.5,66\n";
        let rows = parse_csv(csv, "t.csv").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].method, "auto");
        assert_eq!((rows[1].threads, rows[1].fps), (2, 66.0));
        assert!(parse_csv("a,b\n1,2\n", "t.csv").is_err());
        assert!(parse_csv(&csv.replace(",66\n", ",x\n"), "t.csv").is_err());
    }
}

//! `octobatch distribution`: the paper's Fig. 2, the spherical k-d distribution of one scan's
//! rays over threads: every ray a point at its azimuth and polar angle, coloured by thread, each
//! thread's box outlined, titled with the workload imbalance.

use std::process::ExitCode;

use plotters::prelude::*;
use serde_json::json;

use crate::args::DistributionArgs;
use crate::fail::{Fail, Result};
use crate::output::Output;
use crate::plot::{check_output, color, draw_error, register_font, FONT};
use crate::scans::read_scan;
use octobatch::{Distribution, Method, Options, UpdateParams, Updater};

/// What one thread got.
struct Share {
    rays: usize,
    workload: u64,
}

fn shares(d: &Distribution) -> Vec<Share> {
    (0..d.threads())
        .map(|t| Share {
            rays: d.rays_of(t).len(),
            workload: d.workload_of(t),
        })
        .collect()
}

/// The azimuth and polar ranges (degrees) covering every box, with a small margin.
fn extent(d: &Distribution) -> ([f64; 2], [f64; 2]) {
    let (mut az, mut po) = ([f64::MAX, f64::MIN], [f64::MAX, f64::MIN]);
    for b in &d.boxes {
        az = [
            az[0].min(b.azimuth[0] as f64),
            az[1].max(b.azimuth[1] as f64),
        ];
        po = [po[0].min(b.polar[0] as f64), po[1].max(b.polar[1] as f64)];
    }
    let widen = |r: [f64; 2], lo: f64, hi: f64| {
        let (a, b) = (r[0].to_degrees(), r[1].to_degrees());
        let m = ((b - a) * 0.02).max(0.5);
        [(a - m).max(lo), (b + m).min(hi)]
    };
    (widen(az, -180.0, 180.0), widen(po, 0.0, 180.0))
}

fn draw(args: &DistributionArgs, d: &Distribution, title: &str, shares: &[Share]) -> Result<()> {
    register_font()?;
    let path = &args.output;
    let err = draw_error(path);
    let root = BitMapBackend::new(path, (args.width, args.height)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (main, side) = root.split_horizontally(args.width * 4 / 5);
    let (az, po) = extent(d);
    let mut chart = ChartBuilder::on(&main)
        .caption(title, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(az[0]..az[1], po[1]..po[0])
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("azimuth (degrees)")
        .y_desc("polar angle (degrees)")
        .label_style((FONT, 13))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(&err)?;
    let n = d.threads();
    for t in 0..n {
        let c = color(t, n);
        chart
            .draw_series(d.rays_of(t).iter().map(|&i| {
                let [a, p] = d.coords[i as usize];
                Pixel::new(((a as f64).to_degrees(), (p as f64).to_degrees()), c)
            }))
            .map_err(&err)?;
    }
    for (t, b) in d.boxes.iter().enumerate() {
        let corners = [
            (
                (b.azimuth[0] as f64).to_degrees(),
                (b.polar[0] as f64).to_degrees(),
            ),
            (
                (b.azimuth[1] as f64).to_degrees(),
                (b.polar[1] as f64).to_degrees(),
            ),
        ];
        chart
            .draw_series([Rectangle::new(corners, color(t, n).stroke_width(2))])
            .map_err(&err)?;
        chart
            .draw_series([Rectangle::new(corners, BLACK.stroke_width(1))])
            .map_err(&err)?;
    }
    let total: u64 = shares.iter().map(|s| s.workload).sum::<u64>().max(1);
    let side = side.margin(50, 10, 5, 10);
    let line = 18;
    side.draw(&Text::new("thread: rays, work", (0, 0), (FONT, 14)))
        .map_err(&err)?;
    let rows = ((args.height as i32 - 80) / line).max(1) as usize;
    for (t, s) in shares.iter().enumerate().take(rows) {
        let y = (t as i32 + 1) * line + 4;
        side.draw(&Rectangle::new(
            [(0, y + 2), (12, y + 14)],
            color(t, n).filled(),
        ))
        .map_err(&err)?;
        let label = format!(
            "{t}: {}, {:.1}%",
            s.rays,
            100.0 * s.workload as f64 / total as f64
        );
        side.draw(&Text::new(label, (18, y), (FONT, 13)))
            .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// Runs `octobatch distribution`.
pub fn run(args: &DistributionArgs, out: &Output) -> Result<ExitCode> {
    check_output(&args.output)?;
    if args.res.is_nan() || args.res <= 0.0 {
        return Err(Fail::new(format!(
            "resolution must be positive, got {}",
            args.res
        )));
    }
    let owned = read_scan(&args.scan, args.node, &args.limits.limits())?;
    let method = match args.method.as_str() {
        "kd_midpoint" => Method::KdMidpoint,
        _ => Method::KdBalanced,
    };
    let options = Options {
        threads: args.threads as usize,
        method,
        strict: false,
    };
    let mut updater = Updater::new(args.res, options)?;
    let params = UpdateParams {
        maxrange: args.maxrange,
        ..UpdateParams::default()
    };
    let batch = updater.compute_update(&owned.scan(), &params)?;
    let d = updater
        .distribution()
        .ok_or_else(|| Fail::new("the method did not distribute the rays"))?;
    if d.order.is_empty() {
        return Err(Fail::new(format!(
            "{}: no rays to distribute (no valid points)",
            args.scan.display()
        )));
    }
    let s = shares(d);
    let imbalance = d.imbalance();
    let name = args
        .scan
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!(
        "{name}: {} rays, {} over {} threads, workload imbalance {imbalance:.3} (max/mean)",
        d.order.len(),
        method.name(),
        d.threads()
    );
    draw(args, d, &title, &s)?;
    out.result(
        || {
            format!(
                "{}: {} rays over {} threads ({}), workload imbalance {imbalance:.3} (max/mean); \
                 {} free and {} occupied cells; wrote {}\n",
                args.scan.display(),
                d.order.len(),
                d.threads(),
                method.name(),
                batch.free().len(),
                batch.occupied().len(),
                args.output.display()
            )
        },
        || {
            json!({
                "scan": args.scan.display().to_string(),
                "method": method.name(),
                "threads": d.threads(),
                "rays": d.order.len(),
                "imbalance": imbalance,
                "per_thread": s.iter().map(|s| json!({"rays": s.rays, "workload": s.workload})).collect::<Vec<_>>(),
                "output": args.output.display().to_string(),
            })
        },
    );
    Ok(ExitCode::SUCCESS)
}

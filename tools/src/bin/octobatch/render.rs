//! `octobatch render`: a map seen from above, occupied cells coloured by height (the top of
//! the highest occupied cell in each column) over free space in grey, unknown space white, with
//! a scale bar and a height legend; or, with `--slice Z`, the horizontal cut at height Z.
//! `--max-z` leaves out what lies above a height (the ceiling of a building).

use std::process::ExitCode;

use plotters::prelude::*;
use serde_json::json;

use crate::args::RenderArgs;
use crate::fail::{Fail, Result};
use crate::maps::read_map;
use crate::output::Output;
use crate::plot::{check_output, draw_error, register_font, FONT};
use octobatch::Map;

/// Margins around the map: left, top (title), right (legend), bottom (scale bar).
const MARGIN: (u32, u32, u32, u32) = (12, 44, 120, 56);
/// Free space.
const FREE: RGBColor = RGBColor(205, 205, 205);
/// Occupied cells of a slice.
const SLICE: RGBColor = RGBColor(180, 30, 30);

/// A viridis-like colour for `t` in [0, 1].
fn height_color(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The picture of the map: per pixel, the top of the highest occupied cell, and whether any
/// free cell lies there.
struct Raster {
    width: u32,
    height: u32,
    top: Vec<f64>,
    free: Vec<bool>,
    /// Lowest and highest occupied heights drawn.
    z_range: [f64; 2],
    occupied_leaves: u64,
}

fn rasterize(map: &Map, args: &RenderArgs) -> Result<(Raster, [f64; 2], f64)> {
    let (lo, hi) = (map.metric_min(), map.metric_max());
    let extent = [hi[0] - lo[0], hi[1] - lo[1]];
    let long = extent[0].max(extent[1]);
    if long.is_nan() || long <= 0.0 {
        return Err(Fail::new("the map is empty: nothing to draw"));
    }
    let scale = args.size as f64 / long;
    let width = ((extent[0] * scale).ceil() as u32).max(1);
    let height = ((extent[1] * scale).ceil() as u32).max(1);
    let n = (width * height) as usize;
    let mut r = Raster {
        width,
        height,
        top: vec![f64::NEG_INFINITY; n],
        free: vec![false; n],
        z_range: [f64::INFINITY, f64::NEG_INFINITY],
        occupied_leaves: 0,
    };
    for leaf in map.leaves() {
        let half = leaf.size / 2.0;
        let (z0, z1) = (leaf.center[2] - half, leaf.center[2] + half);
        if args.slice.is_some_and(|z| !(z0 <= z && z < z1)) || args.max_z.is_some_and(|z| z0 > z) {
            continue;
        }
        let px = |v: f64, o: f64, limit: u32| (((v - o) * scale).max(0.0) as u32).min(limit);
        let (x0, x1) = (
            px(leaf.center[0] - half, lo[0], width),
            px(leaf.center[0] + half, lo[0], width),
        );
        let (y0, y1) = (
            px(leaf.center[1] - half, lo[1], height),
            px(leaf.center[1] + half, lo[1], height),
        );
        let occupied = map.is_occupied(leaf.log_odds);
        if occupied {
            r.occupied_leaves += 1;
            r.z_range = [r.z_range[0].min(z1), r.z_range[1].max(z1)];
        }
        for y in y0..y1.max(y0 + 1).min(height) {
            let row = (height - 1 - y) as usize * width as usize;
            for x in x0..x1.max(x0 + 1).min(width) {
                let i = row + x as usize;
                if occupied {
                    r.top[i] = r.top[i].max(z1);
                } else {
                    r.free[i] = true;
                }
            }
        }
    }
    Ok((r, [lo[0], lo[1]], scale))
}

/// A length of 1, 2 or 5 times a power of ten near a fifth of `width` metres.
fn scale_length(width: f64) -> f64 {
    let target = width / 5.0;
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&l| l <= target)
        .unwrap_or(p)
}

fn draw(args: &RenderArgs, map: &Map, r: &Raster, scale: f64) -> Result<()> {
    register_font()?;
    let path = &args.output;
    let err = draw_error(path);
    let (ml, mt, mr, mb) = MARGIN;
    let root =
        BitMapBackend::new(path, (r.width + ml + mr, r.height + mt + mb)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let span = (r.z_range[1] - r.z_range[0]).max(1e-9);
    for y in 0..r.height {
        for x in 0..r.width {
            let i = (y * r.width + x) as usize;
            let c = if r.top[i] > f64::NEG_INFINITY {
                if args.slice.is_some() {
                    SLICE
                } else {
                    height_color((r.top[i] - r.z_range[0]) / span)
                }
            } else if r.free[i] {
                FREE
            } else {
                continue;
            };
            root.draw_pixel(((x + ml) as i32, (y + mt) as i32), &c)
                .map_err(&err)?;
        }
    }
    let name = args
        .map
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = match args.slice {
        Some(z) => format!(
            "{name}: slice at z = {z} m, {} m cells (occupied red, free grey)",
            map.resolution()
        ),
        None => format!(
            "{name}: top-down, {} m cells, occupied coloured by height, free grey",
            map.resolution()
        ),
    };
    root.draw(&Text::new(title, (ml as i32, 12), (FONT, 18)))
        .map_err(&err)?;
    // Scale bar under the map.
    let length = scale_length(r.width as f64 / scale);
    let (x0, y) = (ml as i32, (mt + r.height + 24) as i32);
    let x1 = x0 + (length * scale).round() as i32;
    root.draw(&Rectangle::new([(x0, y), (x1, y + 6)], BLACK.filled()))
        .map_err(&err)?;
    root.draw(&Text::new(
        format!("{length} m"),
        (x1 + 8, y - 4),
        (FONT, 15),
    ))
    .map_err(&err)?;
    // Height legend right of the map.
    if args.slice.is_none() && r.occupied_leaves > 0 {
        let (lx, top) = ((ml + r.width + 20) as i32, mt as i32 + 24);
        let bar_h = (r.height as i32 - 48).clamp(40, 400);
        for j in 0..bar_h {
            let c = height_color(1.0 - j as f64 / (bar_h - 1).max(1) as f64);
            root.draw(&Rectangle::new(
                [(lx, top + j), (lx + 18, top + j + 1)],
                c.filled(),
            ))
            .map_err(&err)?;
        }
        root.draw(&Text::new("z (m)", (lx, top - 20), (FONT, 14)))
            .map_err(&err)?;
        for (v, yy) in [(r.z_range[1], top), (r.z_range[0], top + bar_h - 12)] {
            root.draw(&Text::new(format!("{v:.2}"), (lx + 24, yy), (FONT, 13)))
                .map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// Runs `octobatch render`.
pub fn run(args: &RenderArgs, out: &Output) -> Result<ExitCode> {
    check_output(&args.output)?;
    if args.slice.is_some_and(|z| !z.is_finite()) || args.max_z.is_some_and(|z| !z.is_finite()) {
        return Err(Fail::new("--slice and --max-z need a finite height"));
    }
    let map = read_map(&args.map)?;
    let (r, origin, scale) = rasterize(&map, args)?;
    draw(args, &map, &r, scale)?;
    out.result(
        || {
            format!(
                "{}: drew {} x {} pixels ({:.1} pixels per metre, {} occupied leaves) to {}\n",
                args.map.display(),
                r.width,
                r.height,
                scale,
                r.occupied_leaves,
                args.output.display()
            )
        },
        || {
            json!({
                "map": args.map.display().to_string(),
                "output": args.output.display().to_string(),
                "pixels": [r.width, r.height],
                "pixels_per_metre": scale,
                "origin": origin,
                "slice": args.slice,
                "occupied_leaves": r.occupied_leaves,
                "height_range": if r.occupied_leaves > 0 { Some(r.z_range) } else { None },
            })
        },
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_bars_are_round_lengths() {
        assert_eq!(scale_length(35.0), 5.0);
        assert_eq!(scale_length(12.0), 2.0);
        assert_eq!(scale_length(4.0), 0.5);
        assert_eq!(height_color(0.0), RGBColor(68, 1, 84));
        assert_eq!(height_color(1.0), RGBColor(253, 231, 37));
    }
}

//! Pictures: PNG files drawn with plotters' bitmap backend, text in DejaVu Sans loaded at run
//! time from Debian's fonts-dejavu-core (or the .ttf file named by `OCTOBATCH_FONT`), so that
//! nothing depends on the fonts a machine happens to have.

use std::path::Path;
use std::sync::OnceLock;

use plotters::style::{FontStyle, HSLColor, RGBColor};

use crate::fail::{Fail, Result};

/// The font file of Debian's fonts-dejavu-core.
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// The font family name the pictures use.
pub const FONT: &str = "sans-serif";

/// Registers the font for [`FONT`] once per process.
pub fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let path = std::env::var("OCTOBATCH_FONT").unwrap_or_else(|_| DEFAULT_FONT.into());
            let bytes = std::fs::read(&path).map_err(|e| {
                format!(
                    "cannot read the font {path}: {e} (install fonts-dejavu-core, or set \
                     OCTOBATCH_FONT to a .ttf file)"
                )
            })?;
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FONT, FontStyle::Normal, bytes)
                .map_err(|_| format!("{path} is not a TrueType or OpenType font"))
        })
        .clone()
        .map_err(Fail::new)
}

/// Turns a drawing error into a failure naming the picture.
pub fn draw_error<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> Fail + '_ {
    move |e| Fail::new(format!("cannot draw {}: {e}", path.display()))
}

/// Checks that the picture can be written (plotters reports a bad path only at the end).
pub fn check_output(path: &Path) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    if ext != "png" {
        return Err(Fail::new(format!(
            "{}: pictures are written as PNG; name the file *.png",
            path.display()
        )));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Fail::new(format!(
            "cannot write {}: directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    Ok(())
}

/// A colour for item `i` of `n`, distinct from its neighbours: hues around the circle, every
/// other one darker.
pub fn color(i: usize, n: usize) -> RGBColor {
    let n = n.max(1);
    let hue = (i as f64 * 0.618_033_988_75).fract();
    let light = if i % 2 == 0 { 0.45 } else { 0.6 };
    let c = HSLColor(if n <= 12 { i as f64 / n as f64 } else { hue }, 0.75, light);
    let rgb = plotters::style::Color::to_rgba(&c);
    RGBColor(rgb.0, rgb.1, rgb.2)
}

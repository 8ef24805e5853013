//! Maps from files: `.bt` (maximum likelihood) or `.ot` (log-odds), told apart by their first
//! line (a `.bt` name also covers OctoMap's old headerless binary format).

use std::path::Path;

use octobatch::io::octree::{BINARY_FILE_HEADER, FILE_HEADER};
use octobatch::{Map, Options};

use crate::fail::{Fail, Result};

/// Reads a `.bt` or `.ot` map.
pub fn read_map(path: &Path) -> Result<Map> {
    let data = std::fs::read(path)
        .map_err(|e| Fail::new(format!("cannot read {}: {e}", path.display())))?;
    let named = |e: octobatch::Error| Fail::new(format!("{}: {}", path.display(), e.message()));
    let bt_name = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bt"));
    if data.starts_with(BINARY_FILE_HEADER.as_bytes())
        || (bt_name && !data.starts_with(FILE_HEADER.as_bytes()))
    {
        let mut map = Map::new(0.1, Options::default()).map_err(named)?;
        map.read_binary(&data).map_err(named)?;
        Ok(map)
    } else if data.starts_with(FILE_HEADER.as_bytes()) {
        Map::read(&data, Options::default()).map_err(named)
    } else {
        Err(Fail::new(format!(
            "{}: not an OctoMap file (.bt or .ot)",
            path.display()
        )))
    }
}

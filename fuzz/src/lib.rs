//! The fuzz targets of octobatch, as plain functions of the fuzz input.
//!
//! Each function is the whole logic of one target: the libFuzzer binaries in `fuzz_targets/`
//! call it (`cargo +nightly fuzz run <name>`), and the stable replay test (`tests/replay.rs`)
//! feeds it every file of `fuzz/corpus/<name>/` and `fuzz/regressions/<name>/`, so that the
//! replay runs the very same code. A function panics only when it finds a bug: a reader that
//! panics or fails with an error other than a format error, a file written back differently, a
//! method or a batch apply that differs from its reference, a C call that panics or breaks its
//! contract.
//!
//! Inputs are kept cheap: point counts, coordinates, resolutions, operation counts and reader
//! limits are bounded by the decoders, so that one execution takes well under a millisecond.
//!
//! | target | what it checks |
//! |---|---|
//! | [`bt`] | `Map::read_binary` (`.bt`) |
//! | [`ot`] | `Map::read` (`.ot`) |
//! | [`graph`] | `ScanGraph::from_bytes` (`.graph`) |
//! | [`pcd`] | `parse_pcd` (PCD) |
//! | [`text`] | `points_from_bytes_within` (text clouds, plain and bzip2) |
//! | [`compute_update`] | a method and thread count (by the input's length) against the serial method |
//! | [`map_ops`] | `Map` operation sequences against key-by-key `update_node` |
//! | [`c_abi`] | the exported `ob_*` functions through their C signatures |

mod batch;
mod c_abi;
pub mod input;
mod map_ops;
mod readers;

pub use batch::{compute_update, Case, CELLS, MAX_POINTS, RESOLUTIONS};
pub use c_abi::{c_abi, c_abi_calls, MAX_CALLS, OPS};
pub use map_ops::{map_ops, MAX_OPS};
pub use readers::{bt, graph, ot, pcd, text, TEXT_LIMITS};

/// A target: its name and its function.
pub type Target = (&'static str, fn(&[u8]));

/// Every target, by name (the names of `fuzz_targets/*.rs` and of the corpus directories).
pub const TARGETS: [Target; 8] = [
    ("bt", bt),
    ("ot", ot),
    ("graph", graph),
    ("pcd", pcd),
    ("text", text),
    ("compute_update", compute_update),
    ("map_ops", map_ops),
    ("c_abi", c_abi),
];

//! # octobatch
//!
//! Fast, OctoMap-exact occupancy-map updates for C++ applications built on Debian's OctoMap
//! (liboctomap 1.9).
//!
//! OctoMap's `OcTree::insertPointCloud` first *batches* a scan, casting a ray from the sensor to
//! every point and collecting the free cells it crosses and the occupied end cells into two key
//! sets (`computeUpdate`), and then *applies* the batch with one `updateNode` per key. octobatch
//! computes the very same batch, bit for bit, faster:
//!
//! * [`key`]: `OcTreeKey`, coordinate <-> key conversion and Morton order, with OctoMap's
//!   arithmetic;
//! * [`ray`]: the exact 3D-DDA of `computeRayKeys`;
//! * [`scan`]: a scan with its sensor origin and optional frame pose;
//! * [`batch`]: the [`Updater`] that turns scans into [`Batch`]es of free and occupied keys, with
//!   `maxrange`, `discretize` and the bounding-box limit;
//! * [`ffi`]: the C ABI (`include/octobatch/octobatch.h`), wrapped for C++ by
//!   `include/octobatch/octobatch.hpp` and `include/octobatch/octomap.hpp`.
//!
//! Applying a batch means `updateNode(key, false)` for every free key, then `updateNode(key, true)`
//! for every occupied key; that yields exactly the tree of `insertPointCloud`.
//!
//! ```
//! use octobatch::{Options, Scan, UpdateParams, Updater};
//!
//! let mut updater = Updater::new(0.1, Options::default()).unwrap();
//! let points = [[1.0f32, 0.0, 0.0], [0.0, 2.0, 0.5]];
//! let batch = updater
//!     .compute_update(&Scan::new(&points, [0.0; 3]), &UpdateParams::default())
//!     .unwrap();
//! assert_eq!(batch.occupied().len(), 2);
//! assert!(batch.free().len() > 20);
//! ```

#![warn(missing_docs)]

pub mod batch;
pub mod error;
pub mod ffi;
pub mod io;
pub mod key;
pub mod map;
mod memory;
pub mod ray;
pub mod scan;
#[cfg(test)]
mod testing;

pub use batch::{
    Batch, BatchStats, BoundingBox, Distribution, Method, Options, SphericalBox, ThreadStats,
    UpdateParams, Updater,
};
pub use error::{Error, ErrorKind, Result};
pub use key::{KeyMath, OcTreeKey, Point3};
pub use map::Map;
pub use ray::compute_ray_keys;
pub use scan::{Pose, Scan};

//! The Rust core of `sizer`: mesh IO, closest points and signed distance over
//! a BVH, nearest neighbours and components of point sets, mesh measures,
//! gather-sum, mesh-graph geodesics and the mesh prediction of dataset packs.
//!
//! Everything here is plain Rust over slices so that `cargo test` and the
//! Criterion benches build without Python; `py/` (feature `python`) is the
//! one module that knows about numpy.

pub mod bvh;
pub mod error;
pub mod gather;
pub mod graph;
pub mod io;
pub mod measures;
pub mod mesh;
pub mod points;
pub mod predict;
pub mod shapes;
pub mod triangle;

#[cfg(feature = "python")]
mod py;

pub use error::{Error, Result};

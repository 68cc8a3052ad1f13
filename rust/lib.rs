//! dtail's Rust core.
//!
//! Pure kernels live in plain modules and know nothing of Python: they take slices and
//! return [`error::CoreError`] on bad input. The thin pyo3 wrappers that convert NumPy
//! arrays, release the GIL and map errors to Python exceptions live in one place,
//! [`python`], compiled only with the `python` feature (maturin enables it), so that
//! `cargo test` runs without a Python interpreter.

pub mod buffer;
pub mod error;
pub mod fastmath;
pub mod features;
pub mod gae;
pub mod limits;
pub mod losses;
pub mod mlp;
pub mod normalize;
pub mod rewards;
pub mod rng;
pub mod schedules;

#[cfg(feature = "python")]
mod python;

pub use error::{CoreError, CoreResult};

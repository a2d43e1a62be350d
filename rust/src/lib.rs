//! tripedal: the friction-driven tripedal robot of Hermes, McLaughlin, Luhar and Nguyen,
//! "Locomotion and Control of a Friction-Driven Tripedal Robot".
//!
//! - [`model`]: limb kinematics, regularised Coulomb friction, the 3x3 normal-force solve,
//!   wind drag and the equations of motion (SI units).
//! - [`solver`]: one adaptive driver loop and its methods: Dormand–Prince 5(4) (the paper's
//!   `ode45`), Rodas5P and variable-order BDF for the stiff (small friction `eps`) regime, with
//!   the exact Jacobian from [`dual`] numbers.
//! - [`surface`]: friction coefficients that vary with the contact's world position.
//! - [`simulate`]: single and parallel batch runs with output times, failure statuses and
//!   cancellation.
//!
//! The crate has no Python types; the bindings live in `py.rs` behind the `python` feature.

// Index loops over the small fixed arrays of the model read like its equations.
#![allow(clippy::needless_range_loop)]
// `!(x < bound)` is deliberate throughout: it is also true for NaN, which must fail the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod dual;
pub mod error;
#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;
pub mod model;
pub mod simulate;
pub mod solver;
pub mod surface;

#[cfg(feature = "python")]
mod py;

pub use error::InvalidParameter;
pub use model::{Gait, Robot, Wind};
pub use simulate::{simulate, simulate_batch, Problem, Status, Trajectory};
pub use solver::{Method, SolverOptions, Stats};
pub use surface::{Surface, SurfaceKind};

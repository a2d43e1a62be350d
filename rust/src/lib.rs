//! tripedal: the friction-driven tripedal robot of Hermes, McLaughlin, Luhar and Nguyen,
//! "Locomotion and Control of a Friction-Driven Tripedal Robot".
//!
//! - [`model`]: limb kinematics, regularised Coulomb friction, the 3x3 normal-force solve,
//!   wind drag and the equations of motion (SI units).
//! - [`ode`]: the adaptive Dormand–Prince 5(4) integrator with dense output.
//! - [`rosenbrock`]: the L-stable Rodas5P Rosenbrock integrator for the stiff (small friction
//!   `eps`) regime, with the exact Jacobian from [`dual`] numbers.
//! - [`simulate`]: single and parallel batch runs with output times and failure statuses.
//!
//! The crate has no Python types; the bindings live in `py.rs` behind the `python` feature.

pub mod dual;
pub mod error;
pub mod fixtures;
pub mod model;
pub mod ode;
pub mod rosenbrock;
pub mod simulate;

#[cfg(feature = "python")]
mod py;

pub use error::InvalidParameter;
pub use model::{Gait, Robot, Wind};
pub use ode::{SolverOptions, Stats};
pub use simulate::{simulate, simulate_batch, Problem, Status, Trajectory};

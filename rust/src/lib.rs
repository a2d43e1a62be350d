//! tripedal: the friction-driven tripedal robot of Hermes, McLaughlin, Luhar and Nguyen,
//! "Locomotion and Control of a Friction-Driven Tripedal Robot".
//!
//! The model (SI units), in layers that each use only those above them:
//! - [`params`]: the robot, its gait (limb angles over time) and their validation;
//! - [`wind`]: the wind field and its drag; [`surface`]: friction coefficients that vary
//!   with the contact's world position;
//! - [`limbs`]: one value per limb for robots of 3 to 12 limbs;
//! - [`kinematics`]: contact points and velocities, the normal-force solve (the paper's 3x3
//!   system for three feet, minimum norm with lift-off for more);
//! - [`dynamics`]: regularised Coulomb friction, the equations of motion and their exact
//!   Jacobian.
//!
//! On top of the model:
//! - [`solver`]: one adaptive driver loop and its methods: Dormand–Prince 5(4) (the paper's
//!   `ode45`), Rodas5P and variable-order BDF for the stiff (small friction `eps`) regime, with
//!   the exact Jacobian from [`dual`] numbers.
//! - [`simulate`]: single and parallel batch runs with output times, failure statuses and
//!   cancellation; [`sensitivity`]: the parameters a run can be differentiated by, its
//!   forward sensitivities integrated with the state.
//!
//! The crate has no Python types; the bindings live in `py.rs` behind the `python` feature.

// Index loops over the small fixed arrays of the model read like its equations.
#![allow(clippy::needless_range_loop)]
// `!(x < bound)` is deliberate throughout: it is also true for NaN, which must fail the check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod dual;
pub mod dynamics;
pub mod error;
#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;
pub mod kinematics;
pub mod limbs;
pub mod params;
pub mod sensitivity;
pub mod simulate;
pub mod solver;
pub mod surface;
pub mod wind;

#[cfg(feature = "python")]
mod py;

pub use dynamics::Dynamics;
pub use error::InvalidParameter;
pub use params::{Gait, Harmonic, Robot};
pub use simulate::{simulate, simulate_batch, Problem, Status, Trajectory};
pub use solver::{Method, SolverOptions, Stats};
pub use surface::{Surface, SurfaceKind};
pub use wind::Wind;

//! Python bindings (`tripedal._core`), the only module that knows about Python; the bindings
//! of the model at given states are in [`kinematics`].
//!
//! Inputs arrive as plain dicts built by the typed facade in `python/tripedal`; every error of
//! the crate is mapped here, once, to a Python exception.

use crate::dynamics::Dynamics;
use crate::error::InvalidParameter;
use crate::params::{symmetric_hinge_angle, Gait, Limbs, Robot, MAX_LIMBS, STATE_DIM};
use crate::sensitivity::{Parameter, Sensitivities};
use crate::simulate::{simulate_batch, Event, Problem, Trajectory};
use crate::solver::{Method, SolverOptions};
use crate::surface::{Surface, SurfaceKind};
use crate::wind::Wind;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

// The exception is the Python class `tripedal.exceptions.InvalidParameterError`, so it pickles
// (and comes back from process pools and dask workers) with its `name`, `value`, `allowed`.
pyo3::import_exception!(tripedal.exceptions, InvalidParameterError);

mod kinematics;

fn invalid(e: InvalidParameter) -> PyErr {
    let message = e.to_string();
    InvalidParameterError::new_err((message, e.name, e.value, e.allowed))
}

impl<'a, 'py> FromPyObject<'a, 'py> for Method {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let name: String = obj.extract()?;
        Method::from_name(&name).map_err(invalid)
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Limbs<f64> {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let values: Vec<f64> = obj.extract()?;
        Limbs::from_slice(&values).ok_or_else(|| {
            invalid(InvalidParameter::new(
                "limbs",
                format!("{} values", values.len()),
                format!("one value per limb, 3..={MAX_LIMBS}"),
            ))
        })
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Robot {
    type Error = PyErr;
    /// The number of limbs is that of `mu`; `hinge_angles` [rad], `limb_lengths` [m] and
    /// `support_stiffness` [-] are optional (equally spaced, `limb_length` each, 1 each).
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let item = |key: &str| obj.get_item(key);
        let optional = |key: &str| -> PyResult<Option<Limbs<f64>>> {
            match obj.get_item(key) {
                Ok(v) if !v.is_none() => Ok(Some(v.extract()?)),
                _ => Ok(None),
            }
        };
        let mu: Limbs<f64> = item("mu")?.extract()?;
        let n = mu.len();
        let limb_length: f64 = item("limb_length")?.extract()?;
        Ok(Robot {
            mass: item("mass")?.extract()?,
            inertia: item("inertia")?.extract()?,
            hinge_radius: item("hinge_radius")?.extract()?,
            hinge_angles: optional("hinge_angles")?
                .unwrap_or_else(|| Limbs::from_fn(n, |i| symmetric_hinge_angle(i, n))),
            limb_lengths: optional("limb_lengths")?
                .unwrap_or_else(|| Limbs::filled(n, limb_length)),
            mu,
            support_stiffness: optional("support_stiffness")?
                .unwrap_or_else(|| Limbs::filled(n, 1.0)),
            friction_eps: item("friction_eps")?.extract()?,
            gravity: item("gravity")?.extract()?,
            com_offset: item("com_offset")?.extract()?,
        })
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Parameter {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let name: String = obj.extract()?;
        Parameter::from_name(&name).map_err(invalid)
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Sensitivities {
    type Error = PyErr;
    /// A dict `{"parameters": [names], "error_control": bool}`.
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        Ok(Sensitivities {
            parameters: obj.get_item("parameters")?.extract()?,
            error_control: obj.get_item("error_control")?.extract()?,
        })
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Event {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let kind: String = obj.get_item("kind")?.extract()?;
        match kind.as_str() {
            "reach" => Ok(Event::Reach {
                point: obj.get_item("point")?.extract()?,
                radius: obj.get_item("radius")?.extract()?,
            }),
            "heading" => Ok(Event::Heading {
                heading: obj.get_item("heading")?.extract()?,
            }),
            "time" => Ok(Event::Time {
                time: obj.get_item("time")?.extract()?,
            }),
            _ => Err(invalid(InvalidParameter::new(
                "events.kind",
                format!("{kind:?}"),
                "one of \"reach\", \"heading\", \"time\"",
            ))),
        }
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Surface {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let kind: String = obj.get_item("kind")?.extract()?;
        let item = |key: &str| obj.get_item(key);
        let kind = match kind.as_str() {
            "uniform" => SurfaceKind::Uniform {
                mu: item("mu")?.extract()?,
            },
            "boundary" => SurfaceKind::Boundary {
                point: item("point")?.extract()?,
                normal: item("normal")?.extract()?,
                mu_before: item("mu_before")?.extract()?,
                mu_after: item("mu_after")?.extract()?,
                width: item("width")?.extract()?,
            },
            "disc" => SurfaceKind::Disc {
                centre: item("centre")?.extract()?,
                radius: item("radius")?.extract()?,
                mu_inside: item("mu_inside")?.extract()?,
                mu_outside: item("mu_outside")?.extract()?,
                width: item("width")?.extract()?,
            },
            "polygon" => SurfaceKind::Polygon {
                vertices: item("vertices")?.extract()?,
                mu_inside: item("mu_inside")?.extract()?,
                mu_outside: item("mu_outside")?.extract()?,
                width: item("width")?.extract()?,
            },
            "grid" => {
                let rows: Vec<Vec<f64>> = item("mu")?.extract()?;
                let (ny, nx) = (rows.len(), rows.first().map_or(0, Vec::len));
                if rows.iter().any(|r| r.len() != nx) {
                    return Err(invalid(InvalidParameter::new(
                        "surface.mu",
                        "rows of different lengths",
                        "a grid of shape (ny, nx) [-]",
                    )));
                }
                SurfaceKind::Grid {
                    mu: rows.into_iter().flatten().collect(),
                    nx,
                    ny,
                    extent: item("extent")?.extract()?,
                }
            }
            _ => {
                return Err(invalid(InvalidParameter::new(
                    "surface.kind",
                    format!("{kind:?}"),
                    "one of \"uniform\", \"boundary\", \"disc\", \"polygon\", \"grid\"",
                )))
            }
        };
        Ok(Surface {
            kind,
            material: item("material")?.extract()?,
        })
    }
}

/// Extracts a dict the facade built; a malformed one (missing key, wrong type) is an
/// `InvalidParameterError` naming the dict and what went wrong, never a bare `KeyError`.
fn extract<'py, T>(obj: &Bound<'py, PyAny>, name: &str, allowed: &str) -> PyResult<T>
where
    for<'a> T: FromPyObject<'a, 'py, Error = PyErr>,
{
    let py = obj.py();
    obj.extract::<T>().map_err(|e| {
        // A field's own check (the method name) already raised the right error: pass it on.
        let mut cause = Some(e.clone_ref(py));
        while let Some(c) = cause {
            if c.is_instance_of::<InvalidParameterError>(py) {
                return c;
            }
            cause = c.cause(py);
        }
        let reason = e.value(py).to_string();
        invalid(InvalidParameter::new(
            name,
            format!(
                "a malformed {} ({reason})",
                obj.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ),
            allowed,
        ))
    })
}

const PROBLEM_KEYS: &str =
    "a dict with keys robot, gait, wind, state0, t_end, t_eval, surface, external_force, sensitivities (see tripedal/_core.pyi)";
const OPTIONS_KEYS: &str = "a dict with keys method, rtol, atol, first_step, max_step, min_step, max_steps (see tripedal/_core.pyi)";

fn options_from(d: &Bound<'_, PyAny>) -> PyResult<SolverOptions> {
    let options: SolverOptions = extract(d, "options", OPTIONS_KEYS)?;
    options.validate().map_err(invalid)?;
    Ok(options)
}

fn problem_from(d: &Bound<'_, PyAny>) -> PyResult<Problem> {
    extract(d, "problem", PROBLEM_KEYS)
}

/// The trajectory as the dict `TrajectoryDict` of `_core.pyi`; `parameters` those of its
/// problem's sensitivities.
fn trajectory_to_dict<'py>(
    py: Python<'py>,
    traj: Trajectory,
    parameters: &[Parameter],
) -> PyResult<Bound<'py, PyDict>> {
    let n = traj.t.len();
    let out = PyDict::new(py);
    // The rows move into NumPy without a copy (a copy of a long every-step output could be
    // the allocation that does not fit).
    let rows = |values: Vec<f64>, width: usize| {
        Array2::from_shape_vec((n, width), values).expect("rows of the stated width")
    };
    let limbs = traj.normal_forces.n_limbs();
    let contacts =
        Array3::from_shape_vec((n, limbs, 2), traj.contacts.into_flat().into_flattened())
            .expect("rows of N x 2");
    out.set_item("t", Array1::from_vec(traj.t).into_pyarray(py))?;
    out.set_item(
        "state",
        rows(traj.state.into_flattened(), STATE_DIM).into_pyarray(py),
    )?;
    out.set_item(
        "normal_forces",
        rows(traj.normal_forces.into_flat(), limbs).into_pyarray(py),
    )?;
    out.set_item("contacts", contacts.into_pyarray(py))?;
    out.set_item(
        "limb_angles",
        rows(traj.limb_angles.into_flat(), limbs).into_pyarray(py),
    )?;
    out.set_item(
        "limb_rates",
        rows(traj.limb_rates.into_flat(), limbs).into_pyarray(py),
    )?;
    if parameters.is_empty() {
        out.set_item("sensitivities", py.None())?;
    } else {
        let k = parameters.len();
        let s = Array3::from_shape_vec((n, STATE_DIM, k), traj.sensitivities)
            .expect("rows of 6 x k sensitivities");
        out.set_item("sensitivities", s.into_pyarray(py))?;
    }
    let names: Vec<String> = parameters.iter().map(|p| p.name()).collect();
    out.set_item("sensitivity_names", pyo3::types::PyTuple::new(py, names)?)?;
    out.set_item("nfev", traj.stats.nfev)?;
    out.set_item("njev", traj.stats.njev)?;
    out.set_item("nlu", traj.stats.nlu)?;
    out.set_item("naccept", traj.stats.naccept)?;
    out.set_item("nreject", traj.stats.nreject)?;
    out.set_item("status", traj.status as i32)?;
    out.set_item("message", traj.message)?;
    out.set_item("t_final", traj.t_final)?;
    out.set_item("steady_cycles", traj.steady_cycles)?;
    match traj.event {
        Some(hit) => {
            out.set_item("event_index", hit.index)?;
            out.set_item("t_event", hit.t)?;
            out.set_item("state_event", hit.state.to_vec())?;
        }
        None => {
            out.set_item("event_index", py.None())?;
            out.set_item("t_event", py.None())?;
            out.set_item("state_event", py.None())?;
        }
    }
    Ok(out)
}

/// The dict `obj` (the argument `name`, a dict of `allowed`) extracted and checked by `validate`.
fn checked<'py, T>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    allowed: &str,
    validate: impl Fn(&T) -> Result<(), InvalidParameter>,
) -> PyResult<T>
where
    for<'a> T: FromPyObject<'a, 'py, Error = PyErr>,
{
    let value: T = extract(obj, name, allowed)?;
    validate(&value).map_err(invalid)?;
    Ok(value)
}

fn robot_from(robot: &Bound<'_, PyAny>) -> PyResult<Robot> {
    let allowed = "a dict with the fields of RobotDict (tripedal/_core.pyi)";
    checked(robot, "robot", allowed, Robot::validate)
}

fn gait_from(gait: &Bound<'_, PyAny>) -> PyResult<Gait> {
    let allowed = "a dict with the fields of GaitDict (tripedal/_core.pyi)";
    checked(gait, "gait", allowed, Gait::validate)
}

fn wind_from(wind: &Bound<'_, PyAny>) -> PyResult<Wind> {
    let allowed = "a dict with the fields of WindDict (tripedal/_core.pyi)";
    checked(wind, "wind", allowed, Wind::validate)
}

fn surface_from(surface: &Bound<'_, PyAny>) -> PyResult<Surface> {
    let allowed = "a dict with the fields of SurfaceDict (tripedal/_core.pyi)";
    checked(surface, "surface", allowed, Surface::validate)
}

/// Raises `InvalidParameterError` if the robot dict is out of range.
#[pyfunction]
fn check_robot(robot: &Bound<'_, PyAny>) -> PyResult<()> {
    robot_from(robot).map(|_| ())
}

/// Raises `InvalidParameterError` if the gait dict is out of range.
#[pyfunction]
fn check_gait(gait: &Bound<'_, PyAny>) -> PyResult<()> {
    gait_from(gait).map(|_| ())
}

/// Raises `InvalidParameterError` if the wind dict is out of range.
#[pyfunction]
fn check_wind(wind: &Bound<'_, PyAny>) -> PyResult<()> {
    wind_from(wind).map(|_| ())
}

/// Raises `InvalidParameterError` if the surface dict is out of range.
#[pyfunction]
fn check_surface(surface: &Bound<'_, PyAny>) -> PyResult<()> {
    surface_from(surface).map(|_| ())
}

/// The coefficient [-] of `surface` at each of `points` [m], shape (n, 2): shape (n,), without
/// the per-limb material factor.
#[pyfunction]
fn surface_mu(surface: &Bound<'_, PyAny>, points: Vec<[f64; 2]>) -> PyResult<Vec<f64>> {
    let surface = surface_from(surface)?;
    Ok(points.iter().map(|&p| surface.mu_at(p)).collect())
}

/// Raises `InvalidParameterError` if the solver-options dict is out of range.
#[pyfunction]
fn check_options(options: &Bound<'_, PyAny>) -> PyResult<()> {
    options_from(options).map(|_| ())
}

/// `dz/dt` (shape (6,)) and normal forces [N] (shape (N,)) of `problem` at time `t` [s], state `z`.
#[pyfunction]
fn derivative(
    problem: &Bound<'_, PyAny>,
    t: f64,
    z: [f64; STATE_DIM],
) -> PyResult<([f64; STATE_DIM], Vec<f64>)> {
    let p = problem_from(problem)?;
    p.validate().map_err(invalid)?;
    let d = Dynamics::new(&p.robot, &p.gait, p.wind.as_ref())
        .with_surface(p.surface.as_ref())
        .with_external_force(p.external_force);
    let (_, normal, _) = d.contact_forces(t, &z);
    Ok((d.derivative(t, &z), normal.to_vec()))
}

/// How often the calling thread looks for Ctrl-C while the work runs.
const SIGNAL_POLL: Duration = Duration::from_millis(10);

/// Runs `work` on a scoped thread with the GIL released while this (the Python) thread checks
/// for signals every [`SIGNAL_POLL`]. On Ctrl-C it raises `work`'s cancellation flag, waits for
/// `work` to wind down (the solver loop polls the flag every few hundred steps) and returns the
/// `KeyboardInterrupt` — before any result reaches NumPy.
fn run_interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let mut interrupt: Option<PyErr> = None;
    let out = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel();
            let cancel = &cancel;
            let worker = scope.spawn(move || {
                // The receiver outlives the worker unless the waiting loop panicked.
                let _ = tx.send(work(cancel));
            });
            loop {
                match rx.recv_timeout(SIGNAL_POLL) {
                    Ok(value) => return value,
                    Err(RecvTimeoutError::Timeout) if interrupt.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            cancel.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => match worker.join() {
                        Err(panic) => std::panic::resume_unwind(panic),
                        Ok(()) => unreachable!("the worker sends before it ends"),
                    },
                }
            }
        })
    });
    match interrupt {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

/// Simulates every problem dict in parallel with the GIL released; returns one dict per problem.
/// All problems are validated before any work starts; the error names the problem's index.
#[pyfunction]
fn simulate_many<'py>(
    py: Python<'py>,
    problems: Vec<Bound<'py, PyAny>>,
    options: &Bound<'py, PyAny>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let options = options_from(options)?;
    let parsed = problems
        .iter()
        .map(problem_from)
        .collect::<PyResult<Vec<_>>>()?;
    let batch = run_interruptible(py, |cancel| simulate_batch(&parsed, &options, Some(cancel)))?;
    let trajectories = batch.map_err(|(k, e)| {
        let prefix = if parsed.len() > 1 {
            format!("problem {k}: ")
        } else {
            String::new()
        };
        let message = format!("{prefix}{e}");
        InvalidParameterError::new_err((message, e.name, e.value, e.allowed))
    })?;
    trajectories
        .into_iter()
        .zip(&parsed)
        .map(|(t, p)| trajectory_to_dict(py, t, &p.sensitivities.parameters))
        .collect()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("OUTPUT_ROW_BUDGET", crate::simulate::OUTPUT_ROW_BUDGET)?;
    m.add_function(wrap_pyfunction!(check_robot, m)?)?;
    m.add_function(wrap_pyfunction!(check_gait, m)?)?;
    m.add_function(wrap_pyfunction!(check_wind, m)?)?;
    m.add_function(wrap_pyfunction!(check_surface, m)?)?;
    m.add_function(wrap_pyfunction!(surface_mu, m)?)?;
    m.add_function(wrap_pyfunction!(check_options, m)?)?;
    m.add_function(wrap_pyfunction!(derivative, m)?)?;
    m.add_function(wrap_pyfunction!(kinematics::kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(kinematics::limbs_from_contacts, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_many, m)?)?;
    Ok(())
}

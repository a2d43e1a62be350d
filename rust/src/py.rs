//! Python bindings (`tripedal._core`), the only module that knows about Python.
//!
//! Inputs arrive as plain dicts built by the typed facade in `python/tripedal`; every error of
//! the crate is mapped here, once, to a Python exception.

use crate::error::InvalidParameter;
use crate::model::{Dynamics, Gait, Robot, Wind, STATE_DIM};
use crate::ode::{Method, SolverOptions};
use crate::simulate::{simulate_batch, Problem, Trajectory};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    _core,
    InvalidParameterError,
    PyValueError,
    "An input outside its allowed range."
);

fn invalid(e: InvalidParameter) -> PyErr {
    InvalidParameterError::new_err(e.to_string())
}

fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) => v.extract::<T>().map_err(|e| {
            let e: PyErr = e.into();
            PyValueError::new_err(format!("{key}: {e}"))
        }),
        None => Err(PyKeyError::new_err(format!("missing key {key:?}"))),
    }
}

fn robot_from(d: &Bound<'_, PyDict>) -> PyResult<Robot> {
    Ok(Robot {
        mass: get(d, "mass")?,
        inertia: get(d, "inertia")?,
        hinge_radius: get(d, "hinge_radius")?,
        limb_length: get(d, "limb_length")?,
        mu: get(d, "mu")?,
        friction_eps: get(d, "friction_eps")?,
        gravity: get(d, "gravity")?,
        com_offset: get(d, "com_offset")?,
    })
}

fn gait_from(d: &Bound<'_, PyDict>) -> PyResult<Gait> {
    Ok(Gait {
        amplitudes: get(d, "amplitudes")?,
        frequency: get(d, "frequency")?,
        phases: get(d, "phases")?,
        offsets: get(d, "offsets")?,
    })
}

fn wind_from(d: &Bound<'_, PyDict>) -> PyResult<Wind> {
    Ok(Wind {
        velocity: get(d, "velocity")?,
        density: get(d, "density")?,
        drag_coefficient: get(d, "drag_coefficient")?,
        area: get(d, "area")?,
        gradient: get(d, "gradient")?,
        gust_times: get(d, "gust_times")?,
        gust_velocity: get(d, "gust_velocity")?,
    })
}

fn options_from(d: &Bound<'_, PyDict>) -> PyResult<SolverOptions> {
    let method: String = get(d, "method")?;
    let options = SolverOptions {
        method: Method::from_name(&method).map_err(invalid)?,
        rtol: get(d, "rtol")?,
        atol: get(d, "atol")?,
        first_step: get(d, "first_step")?,
        max_step: get(d, "max_step")?,
        min_step: get(d, "min_step")?,
        max_steps: get(d, "max_steps")?,
    };
    options.validate().map_err(invalid)?;
    Ok(options)
}

fn problem_from(d: &Bound<'_, PyDict>) -> PyResult<Problem> {
    let wind = match d.get_item("wind")? {
        Some(w) if !w.is_none() => Some(wind_from(w.cast::<PyDict>()?)?),
        _ => None,
    };
    let t_eval = match d.get_item("t_eval")? {
        Some(t) if !t.is_none() => Some(t.extract::<PyReadonlyArray1<f64>>()?.as_slice()?.to_vec()),
        _ => None,
    };
    Ok(Problem {
        robot: robot_from(&get(d, "robot")?)?,
        gait: gait_from(&get(d, "gait")?)?,
        wind,
        state0: get(d, "state0")?,
        t_end: get(d, "t_end")?,
        t_eval,
    })
}

fn trajectory_to_dict<'py>(py: Python<'py>, traj: Trajectory) -> PyResult<Bound<'py, PyDict>> {
    let n = traj.t.len();
    let out = PyDict::new(py);
    let state = Array2::from_shape_vec((n, STATE_DIM), traj.state.into_iter().flatten().collect())
        .expect("shape");
    let normal = Array2::from_shape_vec((n, 3), traj.normal_forces.into_iter().flatten().collect())
        .expect("shape");
    let contacts = Array3::from_shape_vec(
        (n, 3, 2),
        traj.contacts.into_iter().flatten().flatten().collect(),
    )
    .expect("shape");
    out.set_item("t", Array1::from_vec(traj.t).into_pyarray(py))?;
    out.set_item("state", state.into_pyarray(py))?;
    out.set_item("normal_forces", normal.into_pyarray(py))?;
    out.set_item("contacts", contacts.into_pyarray(py))?;
    out.set_item("nfev", traj.stats.nfev)?;
    out.set_item("njev", traj.stats.njev)?;
    out.set_item("nlu", traj.stats.nlu)?;
    out.set_item("naccept", traj.stats.naccept)?;
    out.set_item("nreject", traj.stats.nreject)?;
    out.set_item("status", traj.status as i32)?;
    out.set_item("message", traj.message)?;
    out.set_item("t_final", traj.t_final)?;
    Ok(out)
}

/// Raises `InvalidParameterError` if the robot dict is out of range.
#[pyfunction]
fn check_robot(robot: &Bound<'_, PyDict>) -> PyResult<()> {
    robot_from(robot)?.validate().map_err(invalid)
}

/// Raises `InvalidParameterError` if the gait dict is out of range.
#[pyfunction]
fn check_gait(gait: &Bound<'_, PyDict>) -> PyResult<()> {
    gait_from(gait)?.validate().map_err(invalid)
}

/// Raises `InvalidParameterError` if the wind dict is out of range.
#[pyfunction]
fn check_wind(wind: &Bound<'_, PyDict>) -> PyResult<()> {
    wind_from(wind)?.validate().map_err(invalid)
}

/// Raises `InvalidParameterError` if the solver-options dict is out of range.
#[pyfunction]
fn check_options(options: &Bound<'_, PyDict>) -> PyResult<()> {
    options_from(options).map(|_| ())
}

/// `dz/dt` (shape (6,)) and normal forces [N] (shape (3,)) of `problem` at time `t` [s], state `z`.
#[pyfunction]
fn derivative(
    problem: &Bound<'_, PyDict>,
    t: f64,
    z: [f64; STATE_DIM],
) -> PyResult<([f64; STATE_DIM], [f64; 3])> {
    let p = problem_from(problem)?;
    let d = Dynamics {
        robot: &p.robot,
        gait: &p.gait,
        wind: p.wind.as_ref(),
    };
    let (_, normal, _) = d.contact_forces(t, &z);
    Ok((d.derivative(t, &z), normal))
}

/// Simulates every problem dict in parallel with the GIL released; returns one dict per problem.
/// All problems are validated before any work starts; the error names the problem's index.
#[pyfunction]
fn simulate_many<'py>(
    py: Python<'py>,
    problems: Vec<Bound<'py, PyDict>>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let options = options_from(options)?;
    let parsed = problems
        .iter()
        .map(problem_from)
        .collect::<PyResult<Vec<_>>>()?;
    let batch = py.detach(|| simulate_batch(&parsed, &options));
    let trajectories = batch.map_err(|(k, e)| {
        let prefix = if parsed.len() > 1 {
            format!("problem {k}: ")
        } else {
            String::new()
        };
        InvalidParameterError::new_err(format!("{prefix}{e}"))
    })?;
    trajectories
        .into_iter()
        .map(|t| trajectory_to_dict(py, t))
        .collect()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add(
        "InvalidParameterError",
        m.py().get_type::<InvalidParameterError>(),
    )?;
    m.add_function(wrap_pyfunction!(check_robot, m)?)?;
    m.add_function(wrap_pyfunction!(check_gait, m)?)?;
    m.add_function(wrap_pyfunction!(check_wind, m)?)?;
    m.add_function(wrap_pyfunction!(check_options, m)?)?;
    m.add_function(wrap_pyfunction!(derivative, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_many, m)?)?;
    Ok(())
}

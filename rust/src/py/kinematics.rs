//! The bindings of the model at given times and states: [`crate::dynamics::Snapshot`]s of many
//! instants, and the inverse kinematics of measured feet; NumPy arrays in and out.

use super::{gait_from, invalid, robot_from, surface_from, wind_from};
use crate::dynamics::{Dynamics, Snapshot};
use crate::error::InvalidParameter;
use crate::kinematics::{limbs_from_contacts as limbs_of, Contacts};
use crate::params::{Limbs, State, STATE_DIM};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// From this many instants on, [`kinematics`] and [`limbs_from_contacts`] release the GIL.
const DETACH_ROWS: usize = 512;

/// The values of the float64 array `obj` (the argument `name`, in `unit`), row-major, checked
/// to have `shape` (`None`: any length, the first axis only) and every value finite.
fn finite_array(
    obj: &Bound<'_, PyAny>,
    name: &str,
    shape: &[Option<usize>],
    unit: &str,
) -> PyResult<Vec<f64>> {
    let dims: Vec<String> = shape
        .iter()
        .map(|d| d.map_or("n".to_string(), |d| d.to_string()))
        .collect();
    let wanted = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let allowed = format!("a float64 array of shape {wanted} of finite numbers [{unit}]");
    let array: PyReadonlyArrayDyn<'_, f64> = obj.extract().map_err(|_| {
        let kind = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default();
        invalid(InvalidParameter::new(name, format!("a {kind}"), &allowed))
    })?;
    let view = array.as_array();
    let fits = view.ndim() == shape.len()
        && view
            .shape()
            .iter()
            .zip(shape)
            .all(|(&got, want)| want.is_none_or(|w| got == w));
    if !fits {
        let got = format!("{:?}", view.shape());
        return Err(invalid(InvalidParameter::new(
            name,
            format!("shape {got}"),
            allowed,
        )));
    }
    let values: Vec<f64> = view.iter().copied().collect();
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        // The multi-index of the first bad value, e.g. states[3][4].
        let mut index = String::new();
        let mut rest = k;
        let strides: Vec<usize> = (0..shape.len())
            .map(|a| view.shape()[a + 1..].iter().product())
            .collect();
        for stride in strides {
            index.push_str(&format!("[{}]", rest / stride));
            rest %= stride;
        }
        return Err(invalid(InvalidParameter::new(
            format!("{name}{index}"),
            values[k],
            format!("a finite number [{unit}]"),
        )));
    }
    Ok(values)
}

/// Row `k` of a (n, 6) state array.
fn state_row(states: &[f64], k: usize) -> State {
    std::array::from_fn(|j| states[k * STATE_DIM + j])
}

/// Row `k` of a (n, N) limb array.
fn limb_row(values: &[f64], limbs: usize, k: usize) -> Limbs<f64> {
    Limbs::from_fn(limbs, |i| values[k * limbs + i])
}

/// Row `k` of a (n, N, 2) array of planar vectors.
fn vector_row(values: &[f64], limbs: usize, k: usize) -> Limbs<[f64; 2]> {
    Limbs::from_fn(limbs, |i| {
        [values[(k * limbs + i) * 2], values[(k * limbs + i) * 2 + 1]]
    })
}

/// Runs `work` with the GIL released when it covers at least [`DETACH_ROWS`] instants.
fn run_sized<T: Send>(py: Python<'_>, n: usize, work: impl FnOnce() -> T + Send) -> T {
    if n >= DETACH_ROWS {
        py.detach(work)
    } else {
        work()
    }
}

fn snapshots_to_dict<'py>(
    py: Python<'py>,
    t: Vec<f64>,
    rows: &[Snapshot],
    limb_count: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let n = rows.len();
    let out = PyDict::new(py);
    let vectors = |get: fn(&Snapshot) -> Limbs<[f64; 2]>| {
        let flat: Vec<f64> = rows.iter().flat_map(|s| get(s).concat()).collect();
        Array3::from_shape_vec((n, limb_count, 2), flat).expect("rows of N x 2")
    };
    let limbs = |get: fn(&Snapshot) -> Limbs<f64>| {
        let flat: Vec<f64> = rows.iter().flat_map(|s| get(s).to_vec()).collect();
        Array2::from_shape_vec((n, limb_count), flat).expect("rows of N")
    };
    let pairs = |get: fn(&Snapshot) -> [f64; 2]| {
        let flat: Vec<f64> = rows.iter().flat_map(get).collect();
        Array2::from_shape_vec((n, 2), flat).expect("rows of 2")
    };
    out.set_item("t", Array1::from_vec(t).into_pyarray(py))?;
    out.set_item("contacts", vectors(|s| s.contacts).into_pyarray(py))?;
    out.set_item(
        "contact_velocities",
        vectors(|s| s.contact_velocities).into_pyarray(py),
    )?;
    out.set_item("hinges", vectors(|s| s.hinges).into_pyarray(py))?;
    out.set_item("limb_angles", limbs(|s| s.limb_angles).into_pyarray(py))?;
    out.set_item("limb_rates", limbs(|s| s.limb_rates).into_pyarray(py))?;
    out.set_item("normal_forces", limbs(|s| s.normal_forces).into_pyarray(py))?;
    out.set_item("friction", vectors(|s| s.friction).into_pyarray(py))?;
    out.set_item("wind_force", pairs(|s| s.wind_force).into_pyarray(py))?;
    out.set_item("wind_velocity", pairs(|s| s.wind_velocity).into_pyarray(py))?;
    Ok(out)
}

/// The robot at each of the times `t` [s], shape (n,), in `states`, shape (n, 6): the dict of
/// `RobotKinematicsDict` (tripedal/_core.pyi), computed by the integrator's own functions. The
/// limbs follow `gait`, or (`gait` None) the angles `limb_angles` [rad] at the rates
/// `limb_rates` [rad/s], each shape (n, N) for a robot of N limbs. Every input is checked first.
#[pyfunction]
#[pyo3(signature = (robot, gait, wind, surface, t, states, limb_angles=None, limb_rates=None))]
#[allow(clippy::too_many_arguments)]
pub(super) fn kinematics<'py>(
    py: Python<'py>,
    robot: &Bound<'py, PyAny>,
    gait: Option<&Bound<'py, PyAny>>,
    wind: Option<&Bound<'py, PyAny>>,
    surface: Option<&Bound<'py, PyAny>>,
    t: &Bound<'py, PyAny>,
    states: &Bound<'py, PyAny>,
    limb_angles: Option<&Bound<'py, PyAny>>,
    limb_rates: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let robot = robot_from(robot)?;
    let gait = gait.map(gait_from).transpose()?;
    let wind = wind.map(wind_from).transpose()?;
    let surface = surface.map(surface_from).transpose()?;
    let times = finite_array(t, "t", &[None], "s")?;
    let n = times.len();
    let m = robot.n_limbs();
    let states = finite_array(states, "states", &[Some(n), Some(STATE_DIM)], "SI")?;
    let limbs = match (&gait, limb_angles, limb_rates) {
        (Some(_), None, None) => None,
        (None, Some(angles), Some(rates)) => Some((
            finite_array(angles, "limb_angles", &[Some(n), Some(m)], "rad")?,
            finite_array(rates, "limb_rates", &[Some(n), Some(m)], "rad/s")?,
        )),
        (Some(_), angles, _) => {
            let name = if angles.is_some() {
                "limb_angles"
            } else {
                "limb_rates"
            };
            let allowed = "None when a gait gives the limb angles and rates";
            return Err(invalid(InvalidParameter::new(name, "an array", allowed)));
        }
        (None, angles, _) => {
            let name = if angles.is_none() {
                "limb_angles"
            } else {
                "limb_rates"
            };
            let allowed = "an array of shape (n, N) when gait is None";
            return Err(invalid(InvalidParameter::new(name, "None", allowed)));
        }
    };
    let rows = run_sized(py, n, || match (&gait, &limbs) {
        (Some(gait), _) => {
            let d = Dynamics::new(&robot, gait, wind.as_ref()).with_surface(surface.as_ref());
            (0..n)
                .map(|k| d.snapshot(times[k], &state_row(&states, k)))
                .collect::<Vec<_>>()
        }
        (None, Some((angles, rates))) => (0..n)
            .map(|k| {
                let limbs = (limb_row(angles, m, k), limb_row(rates, m, k));
                let z = state_row(&states, k);
                Snapshot::of_limbs(&robot, wind.as_ref(), surface.as_ref(), times[k], &z, limbs)
            })
            .collect(),
        (None, None) => unreachable!("checked above"),
    });
    snapshots_to_dict(py, times, &rows, m)
}

/// The limb angles [rad] and rates [rad/s], each shape (n, N), that put `robot`'s feet at
/// `contacts` [m] moving at `contact_velocities` [m/s] (each shape (n, N, 2), world frame) in
/// `states`, shape (n, 6). Every input is checked first.
#[pyfunction]
pub(super) fn limbs_from_contacts<'py>(
    py: Python<'py>,
    robot: &Bound<'py, PyAny>,
    states: &Bound<'py, PyAny>,
    contacts: &Bound<'py, PyAny>,
    contact_velocities: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let robot = robot_from(robot)?;
    let states = finite_array(states, "states", &[None, Some(STATE_DIM)], "SI")?;
    let n = states.len() / STATE_DIM;
    let m = robot.n_limbs();
    let feet = [Some(n), Some(m), Some(2)];
    let contacts = finite_array(contacts, "contacts", &feet, "m")?;
    let velocities = finite_array(contact_velocities, "contact_velocities", &feet, "m/s")?;
    let (angles, rates): (Vec<_>, Vec<_>) = run_sized(py, n, || {
        (0..n)
            .map(|k| {
                let z = state_row(&states, k);
                let relative =
                    |rows: Limbs<[f64; 2]>, o: [f64; 2]| rows.map(|r| [r[0] - o[0], r[1] - o[1]]);
                let geometry = Contacts {
                    offset: relative(vector_row(&contacts, m, k), [z[0], z[1]]),
                    relative_velocity: relative(vector_row(&velocities, m, k), [z[2], z[3]]),
                };
                limbs_of(&robot, z[4], z[5], &geometry)
            })
            .unzip()
    });
    let to_array = |rows: Vec<Limbs<f64>>| {
        let flat: Vec<f64> = rows.iter().flat_map(|r| r.to_vec()).collect();
        Array2::from_shape_vec((n, m), flat).expect("rows of N")
    };
    Ok((
        to_array(angles).into_pyarray(py).into_any(),
        to_array(rates).into_pyarray(py).into_any(),
    ))
}

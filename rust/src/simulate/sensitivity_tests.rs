//! Forward sensitivities of whole runs: against central differences of runs for every
//! parameter, against the closed form of a body sliding to rest under Coulomb friction, across
//! located lift-offs, and plain runs unchanged.

use super::*;
use crate::sensitivity::Parameter;

fn tight() -> SolverOptions {
    SolverOptions {
        method: Method::Bdf,
        rtol: 1e-10,
        atol: 1e-13,
        ..Default::default()
    }
}

/// The problem with parameter `p` moved by `delta` [its unit].
fn perturbed(problem: &Problem, p: Parameter, delta: f64) -> Problem {
    let mut q = problem.clone();
    let n = q.robot.n_limbs();
    match p {
        Parameter::Mu => (0..n).for_each(|i| q.robot.mu[i] += delta),
        Parameter::MuLimb(i) => q.robot.mu[i] += delta,
        Parameter::FrictionEps => q.robot.friction_eps += delta,
        Parameter::Mass => q.robot.mass += delta,
        Parameter::Inertia => q.robot.inertia += delta,
        Parameter::ComOffsetX => q.robot.com_offset[0] += delta,
        Parameter::ComOffsetY => q.robot.com_offset[1] += delta,
        Parameter::Gain(i) => {
            q.gait.amplitudes[i] *= 1.0 + delta;
            for h in q.gait.harmonics.iter_mut().filter(|h| h.limb == i) {
                h.amplitude *= 1.0 + delta;
            }
        }
        Parameter::Offset(i) => q.gait.offsets[i] += delta,
        Parameter::ForceX => q.external_force[0] += delta,
        Parameter::ForceY => q.external_force[1] += delta,
        Parameter::CdArea => {
            let w = q.wind.as_mut().expect("a wind");
            w.drag_coefficient += delta / w.area;
        }
    }
    q.sensitivities = Default::default();
    q
}

/// The largest difference between the run's sensitivities and central differences of whole
/// runs with steps `h` (one per parameter), relative to the largest sensitivity of each
/// parameter and state component over the rows (at least 1e-9 state units per parameter
/// unit): one figure per parameter.
fn against_differences(problem: &Problem, h: &[f64], options: &SolverOptions) -> Vec<f64> {
    let traj = simulate(problem, options).unwrap();
    assert_eq!(traj.status, Status::Success, "{}", traj.message);
    let params = &problem.sensitivities.parameters;
    let k = params.len();
    let rows = traj.t.len();
    assert_eq!(traj.sensitivities.len(), rows * STATE_DIM * k);
    params
        .iter()
        .enumerate()
        .map(|(j, &p)| {
            let run = |delta: f64| {
                let t = simulate(&perturbed(problem, p, delta), options).unwrap();
                assert_eq!(t.status, Status::Success, "{}", t.message);
                t.state
            };
            let (plus, minus) = (run(h[j]), run(-h[j]));
            let mut worst: f64 = 0.0;
            for i in 0..STATE_DIM {
                let s = |r: usize| traj.sensitivities[(r * STATE_DIM + i) * k + j];
                let fd = |r: usize| (plus[r][i] - minus[r][i]) / (2.0 * h[j]);
                // A component that stays zero (by a symmetry) is measured against 1e-9.
                let scale = (0..rows).fold(1e-9f64, |m, r| m.max(s(r).abs()).max(fd(r).abs()));
                for r in 0..rows {
                    worst = worst.max((s(r) - fd(r)).abs() / scale);
                }
            }
            worst
        })
        .collect()
}

/// An off-centre three-limb robot, a gait of three phases with a harmonic and offsets, wind
/// and an external force: every parameter in play.
fn everything() -> Problem {
    let mut p = crate::fixtures::omnidirectional(10.0, 2);
    p.robot.friction_eps = 1e-3;
    p.robot.mu = [0.4, 0.5, 0.45].into();
    p.robot.com_offset = [0.003, -0.002];
    p.gait.phases = [0.0, 0.5, 1.2].into();
    p.gait.offsets = [0.02, -0.03, 0.01].into();
    p.gait.harmonics = vec![crate::params::Harmonic {
        limb: 1,
        order: 2,
        amplitude: 0.05,
        phase: 0.3,
    }];
    p.wind = Some(Wind::uniform(4.0, 0.7));
    p.external_force = [0.01, -0.02];
    p.t_eval = Some((1..=8).map(|k| 0.25 * k as f64).collect());
    p
}

/// Central-difference steps: about 1e-4 of each parameter's scale.
fn steps(problem: &Problem, params: &[Parameter]) -> Vec<f64> {
    params
        .iter()
        .map(|p| match p {
            Parameter::Mu | Parameter::MuLimb(_) => 1e-4,
            Parameter::FrictionEps => 1e-4 * problem.robot.friction_eps,
            Parameter::Mass => 1e-4 * problem.robot.mass,
            Parameter::Inertia => 1e-4 * problem.robot.inertia,
            Parameter::ComOffsetX | Parameter::ComOffsetY => 1e-6,
            Parameter::Gain(_) => 1e-4,
            Parameter::Offset(_) => 1e-5,
            Parameter::ForceX | Parameter::ForceY => 1e-5,
            Parameter::CdArea => 1e-6,
        })
        .collect()
}

#[test]
fn sensitivities_match_central_differences_of_whole_runs_for_every_parameter() {
    let mut p = everything();
    let params: Vec<Parameter> = crate::fixtures::THREE_LIMB_PARAMETERS
        .iter()
        .map(|n| Parameter::from_name(n).unwrap())
        .collect();
    p.sensitivities.parameters = params.clone();
    let h = steps(&p, &params);
    let errors = against_differences(&p, &h, &tight());
    for (name, e) in crate::fixtures::THREE_LIMB_PARAMETERS.iter().zip(&errors) {
        eprintln!("{name:>14}: {e:.2e}");
    }
    for (name, e) in crate::fixtures::THREE_LIMB_PARAMETERS.iter().zip(&errors) {
        assert!(*e < SENSITIVITY_RTOL, "{name}: {e:e}");
    }
}

/// The largest difference from central differences, relative to the largest sensitivity.
const SENSITIVITY_RTOL: f64 = 1e-4;

#[test]
fn a_body_sliding_to_rest_has_the_sensitivities_of_coulomb_friction() {
    // Limbs still, the body sliding along x at v0 with an external force F along x: every
    // foot slips at v (>> eps), so v = v0 - (mu g - F / M) t, x = v0 t - (mu g - F / M) t^2 / 2
    // until it stops; the centre of mass and the inertia change nothing (sum N_i d_i = 0: no
    // torque).
    let (v0, force) = (0.3, 0.05);
    let robot = Robot::default();
    // Until 80 % of the time to rest.
    let t_end = 0.8 * v0 / (robot.mu[0] * robot.gravity - force / robot.mass);
    let mut p = Problem::new(robot, Gait::new([0.0; 3], 1.0), t_end);
    p.state0 = [0.0, 0.0, v0, 0.0, 0.4, 0.0];
    p.external_force = [force, 0.0];
    p.t_eval = Some((0..=10).map(|k| 0.1 * t_end * k as f64).collect());
    let params = [
        Parameter::Mu,
        Parameter::ForceX,
        Parameter::Mass,
        Parameter::ComOffsetY,
        Parameter::Inertia,
    ];
    p.sensitivities.parameters = params.to_vec();
    let traj = simulate(&p, &tight()).unwrap();
    assert_eq!(traj.status, Status::Success, "{}", traj.message);
    let (g, m) = (p.robot.gravity, p.robot.mass);
    let k = params.len();
    for (r, &t) in traj.t.iter().enumerate() {
        let s = |i: usize, j: usize| traj.sensitivities[(r * STATE_DIM + i) * k + j];
        // d/dmu, d/dF, d/dM of (x, vx): the deceleration's derivatives -g, 1/M, -F/M^2.
        for (j, da) in [(0, -g), (1, 1.0 / m), (2, -force / (m * m))] {
            let (dx, dv) = (da * t * t / 2.0, da * t);
            assert!(
                (s(0, j) - dx).abs() < 1e-7 * (1.0 + dx.abs()),
                "row {r} {j}: {} {dx}",
                s(0, j)
            );
            assert!(
                (s(2, j) - dv).abs() < 1e-7 * (1.0 + dv.abs()),
                "row {r} {j}: {} {dv}",
                s(2, j)
            );
        }
        for j in 0..k {
            for i in [1, 3, 4, 5] {
                assert!(
                    s(i, j).abs() < 1e-9,
                    "row {r}: d z{i} / d {}: {}",
                    params[j].name(),
                    s(i, j)
                );
            }
        }
        for j in [3, 4] {
            assert!(
                s(0, j).abs() < 1e-9 && s(2, j).abs() < 1e-9,
                "row {r}: {}",
                params[j].name()
            );
        }
    }
}

#[test]
fn asking_for_sensitivities_leaves_the_state_bit_for_bit() {
    // The BDF in both (on this non-stiff problem `auto` would run rk45 without sensitivities).
    let mut p = everything();
    let options = SolverOptions {
        method: Method::Bdf,
        ..Default::default()
    };
    let plain = simulate(&p, &options).unwrap();
    assert!(plain.sensitivities.is_empty());
    p.sensitivities.parameters = vec![Parameter::Mu, Parameter::Gain(1), Parameter::CdArea];
    let with = simulate(&p, &options).unwrap();
    assert_eq!(plain.t, with.t);
    assert_eq!(plain.state, with.state);
    assert_eq!(plain.normal_forces, with.normal_forces);
    assert_eq!(plain.stats.naccept, with.stats.naccept);
    assert_eq!(plain.stats.nfev, with.stats.nfev);
    assert_eq!(with.sensitivities.len(), with.t.len() * STATE_DIM * 3);
    assert!(with.stats.nsens > with.stats.naccept && plain.stats.nsens == 0);
}

#[test]
fn error_control_on_the_sensitivities_takes_more_steps_and_stays_accurate() {
    let mut p = everything();
    let params = [Parameter::Mu, Parameter::Offset(0), Parameter::FrictionEps];
    p.sensitivities.parameters = params.to_vec();
    let options = SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..tight()
    };
    let off = simulate(&p, &options).unwrap();
    p.sensitivities.error_control = true;
    let on = simulate(&p, &options).unwrap();
    assert_eq!(on.status, Status::Success, "{}", on.message);
    assert!(
        on.stats.naccept > off.stats.naccept,
        "{:?} {:?}",
        on.stats,
        off.stats
    );
    // Against a tight reference: error control does not make them worse.
    p.sensitivities.error_control = false;
    let reference = simulate(&p, &tight()).unwrap();
    let err = |t: &Trajectory| {
        t.sensitivities
            .iter()
            .zip(&reference.sensitivities)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    };
    eprintln!("errors: off {:e}, on {:e}", err(&off), err(&on));
    assert!(err(&on) <= err(&off), "{} {}", err(&on), err(&off));
}

#[test]
fn sensitivities_carry_across_located_lift_offs() {
    // The four-limb robot whose far foot lifts and lands each cycle (off its symmetry
    // line): the run restarts at every switch, with the sensitivities carried over.
    let mut p = super::n_limb_tests::switching_four_limbs(0.004);
    p.t_eval = Some((1..=8).map(|k| 0.25 * k as f64).collect());
    let params = [
        Parameter::Mu,
        Parameter::MuLimb(2),
        Parameter::ComOffsetY,
        Parameter::Gain(1),
        Parameter::Offset(3),
        Parameter::ForceY,
    ];
    p.sensitivities.parameters = params.to_vec();
    let h = steps(&p, &params);
    let errors = against_differences(&p, &h, &tight());
    let traj = simulate(&p, &tight()).unwrap();
    assert!(
        traj.message.contains("switches located"),
        "{}",
        traj.message
    );
    for (param, e) in params.iter().zip(&errors) {
        eprintln!("{:>14}: {e:.2e}", param.name());
    }
    // Looser than without switches: the differenced runs switch at times that move with the
    // parameter, and each restart begins a new BDF history at order 1.
    for (param, e) in params.iter().zip(&errors) {
        assert!(*e < 10.0 * SENSITIVITY_RTOL, "{}: {e:e}", param.name());
    }
}

#[test]
fn sensitivity_requests_are_checked() {
    let mut p = everything();
    p.sensitivities.parameters = vec![Parameter::Gain(3)];
    let e = simulate(&p, &SolverOptions::default()).unwrap_err();
    assert_eq!(e.name, "sensitivities");
    assert!(e.allowed.contains("0..=2"), "{e}");
    p.sensitivities.parameters = vec![Parameter::Mu, Parameter::Mu];
    assert_eq!(
        simulate(&p, &SolverOptions::default()).unwrap_err().name,
        "sensitivities"
    );
    p.sensitivities.parameters = vec![Parameter::MuLimb(0)];
    p.surface = Some(crate::surface::Surface::new(
        crate::surface::SurfaceKind::Uniform { mu: 0.4 },
    ));
    assert_eq!(
        simulate(&p, &SolverOptions::default()).unwrap_err().name,
        "sensitivities"
    );
    p.surface = None;
    for method in [Method::Rk45, Method::Rodas5P] {
        let options = SolverOptions {
            method,
            ..Default::default()
        };
        assert_eq!(simulate(&p, &options).unwrap_err().name, "method");
    }
    p.external_force = [f64::NAN, 0.0];
    assert_eq!(
        simulate(&p, &SolverOptions::default()).unwrap_err().name,
        "external_force[0]"
    );
}

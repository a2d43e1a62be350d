use super::*;
use crate::fixtures;

fn tight() -> SolverOptions {
    SolverOptions {
        rtol: 1e-8,
        atol: 1e-10,
        ..Default::default()
    }
}

#[test]
fn translation_gait_reference_steps() {
    let mut p = fixtures::translation(3);
    p.t_eval = Some(fixtures::cycle_times(3, 1.0));
    let traj = simulate(&p, &tight()).unwrap();
    assert_eq!(traj.status, Status::Success);
    let x: Vec<f64> = traj.state.iter().map(|z| z[0]).collect();
    assert!((x[1] - x[0] - 0.006234).abs() < 5e-6, "{x:?}");
    assert!((x[3] - x[2] - 0.014053).abs() < 5e-6, "{x:?}");
    assert!(traj
        .state
        .iter()
        .all(|z| z[1].abs() < 1e-9 && z[4].abs() < 1e-9));
}

#[test]
fn rotation_gait_turns_clockwise() {
    let mut p = fixtures::rotation(2);
    p.t_eval = Some(fixtures::cycle_times(2, 1.0));
    let traj = simulate(&p, &tight()).unwrap();
    let turn = (traj.state[2][4] - traj.state[1][4]).to_degrees();
    assert!((turn + 45.20).abs() < 0.01, "{turn}");
}

#[test]
fn batch_matches_serial_runs() {
    let problems: Vec<_> = (0..6)
        .map(|k| fixtures::omnidirectional(5.0 * k as f64, 1))
        .collect();
    let batch = simulate_batch(&problems, &SolverOptions::default(), None).unwrap();
    for (p, b) in problems.iter().zip(&batch) {
        let s = simulate(p, &SolverOptions::default()).unwrap();
        assert_eq!(s.state.last(), b.state.last());
    }
}

#[test]
fn auto_shares_one_step_budget_between_its_methods() {
    // eps 1e-3: not stiff enough to start implicit, stiff enough for Hairer's test to fire.
    let mut p = fixtures::omnidirectional_eps(0.0, 1e-3, 3);
    p.t_eval = Some(fixtures::cycle_times(3, 1.0));
    let full = simulate(&p, &SolverOptions::default()).unwrap();
    assert!(full.message.contains("switched"), "{}", full.message);
    let budget = (full.stats.naccept + full.stats.nreject) / 2;
    let options = SolverOptions {
        max_steps: budget,
        ..Default::default()
    };
    let cut = simulate(&p, &options).unwrap();
    assert_eq!(cut.status, Status::MaxSteps, "{}", cut.message);
    assert!(
        cut.stats.naccept + cut.stats.nreject <= budget,
        "{:?}",
        cut.stats
    );
}

#[test]
fn steady_state_ends_the_run_where_the_cycles_repeat() {
    let options = SolverOptions {
        method: crate::solver::Method::Bdf,
        rtol: 1e-9,
        atol: 1e-12,
        ..Default::default()
    };
    let mut full = fixtures::omnidirectional(10.0, 10);
    full.t_eval = Some(fixtures::cycle_times(10, 1.0));
    let mut short = full.clone();
    short.steady_state = Some(SteadyState {
        distance_tol: 1e-9,
        angle_tol: 1e-8,
        min_cycles: 2,
    });
    let (full, short) = (
        simulate(&full, &options).unwrap(),
        simulate(&short, &options).unwrap(),
    );
    let k = short.steady_cycles.expect("steady within 10 cycles") as usize;
    assert_eq!(short.status, Status::Success);
    assert!((2..10).contains(&k), "{k}");
    assert_eq!(short.t.len(), k + 1);
    assert!(short.stats.nfev < full.stats.nfev);
    // The cycles it skipped repeat its last one: the displacement per cycle in the body
    // frame of the full run stays within the tolerance (plus solver noise) of it.
    let motion = |z: &[State], j: usize| {
        let (s, c) = z[j - 1][4].sin_cos();
        let (dx, dy) = (z[j][0] - z[j - 1][0], z[j][1] - z[j - 1][1]);
        [c * dx + s * dy, -s * dx + c * dy, z[j][4] - z[j - 1][4]]
    };
    let last = motion(&short.state, k);
    for j in k..=10 {
        let m = motion(&full.state, j);
        assert!((m[0] - last[0]).hypot(m[1] - last[1]) < 1e-8, "cycle {j}");
        assert!((m[2] - last[2]).abs() < 1e-8, "cycle {j}");
    }
    let mut bad = fixtures::translation(2);
    bad.steady_state = Some(SteadyState {
        distance_tol: 1e-9,
        angle_tol: 1e-8,
        min_cycles: 1,
    });
    let e = simulate(&bad, &options).unwrap_err();
    assert_eq!(e.name, "steady_state.min_cycles");
}

#[test]
fn auto_starts_implicit_when_the_friction_law_is_stiff() {
    let options = SolverOptions::default();
    let stiff = simulate(&fixtures::translation(1), &options).unwrap();
    assert!(
        stiff.message.contains("bdf throughout"),
        "{}",
        stiff.message
    );
    let soft = simulate(&fixtures::omnidirectional_eps(0.0, 0.2, 1), &options).unwrap();
    assert_eq!(soft.stats.njev, 0, "{}", soft.message);
}

#[test]
fn terminal_events_stop_the_run_where_they_happen() {
    let options = SolverOptions {
        rtol: 1e-9,
        atol: 1e-12,
        ..Default::default()
    };
    // The translation gait moves along +x: it reaches x = 2 cm within 0.5 mm at some time
    // in the second cycle; the heading event never fires (no rotation); time 2.5 s ends it
    // otherwise.
    let mut p = fixtures::translation(5);
    p.t_eval = Some(fixtures::cycle_times(5, 1.0));
    p.events = vec![
        Event::Heading { heading: 0.5 },
        Event::Reach {
            point: [0.02, 0.0],
            radius: 5e-4,
        },
        Event::Time { time: 2.5 },
    ];
    let traj = simulate(&p, &options).unwrap();
    let hit = traj.event.clone().expect("an event");
    assert_eq!(hit.index, 1, "{}", traj.message);
    assert!((hit.state[0] - 0.0195).abs() < 1e-9, "{:?}", hit.state);
    assert!(hit.t > 1.0 && hit.t < 2.0, "{}", hit.t);
    assert_eq!(traj.t.last(), Some(&hit.t));
    assert!(traj.t.iter().all(|&t| t <= hit.t));
    // Located on the dense output: a tight run through that time agrees.
    let mut check = fixtures::translation(2);
    check.t_eval = Some(vec![hit.t]);
    let at = simulate(&check, &options).unwrap();
    assert!((at.state[0][0] - 0.0195).abs() < 1e-8);
    p.events = vec![Event::Time { time: 2.5 }];
    let timed = simulate(&p, &options).unwrap();
    assert!((timed.event.unwrap().t - 2.5).abs() <= EVENT_TIME_TOL * 2.0);
    // Already inside the circle at the start: not an event until it has left it (the body
    // swings back within the cycle).
    p.events = vec![Event::Reach {
        point: [0.0, 0.0],
        radius: 1e-3,
    }];
    let back = simulate(&p, &options).unwrap().event.expect("comes back");
    assert!(back.t > 0.05, "{}", back.t);
    p.events = vec![Event::Reach {
        point: [0.0, 0.0],
        radius: -1.0,
    }];
    assert_eq!(simulate(&p, &options).unwrap_err().name, "events[0].radius");
}

#[test]
fn a_run_may_start_at_any_time_and_continues_where_another_stopped() {
    let options = SolverOptions {
        rtol: 1e-10,
        atol: 1e-13,
        ..Default::default()
    };
    let mut whole = fixtures::translation(3);
    whole.t_eval = Some(vec![0.0, 1.25, 3.0]);
    let whole = simulate(&whole, &options).unwrap();
    let mut first = fixtures::translation(3);
    first.t_end = 1.25;
    first.t_eval = Some(vec![1.25]);
    let first = simulate(&first, &options).unwrap();
    let mut rest = fixtures::translation(3);
    rest.t0 = 1.25;
    rest.state0 = first.state[0];
    rest.t_eval = Some(vec![1.25, 3.0]);
    let rest = simulate(&rest, &options).unwrap();
    assert_eq!(rest.t, vec![1.25, 3.0]);
    let gap = (rest.state[1][0] - whole.state[2][0]).hypot(rest.state[1][1] - whole.state[2][1]);
    assert!(gap < 1e-8, "{gap}");
    let mut bad = fixtures::translation(1);
    bad.t0 = 2.0;
    assert_eq!(simulate(&bad, &options).unwrap_err().name, "t_end");
}

#[test]
fn an_absurd_frequency_ends_within_max_steps() {
    for method in crate::solver::Method::ALL {
        let mut p = fixtures::translation(1);
        p.gait.frequency = 1e300;
        let options = SolverOptions {
            method,
            max_steps: 1000,
            ..Default::default()
        };
        let traj = simulate(&p, &options).unwrap();
        assert!(traj.stats.attempts() <= 1000, "{method:?} {:?}", traj.stats);
    }
}

/// A converged reference: BDF at tight tolerances and a step floor below the friction
/// law's time scale.
fn converged() -> SolverOptions {
    SolverOptions {
        method: Method::Bdf,
        rtol: 1e-11,
        atol: 1e-15,
        min_step: Some(1e-16),
        ..Default::default()
    }
}

#[test]
fn small_friction_eps_gives_the_converged_answer_or_says_why() {
    // At eps 1e-10 the default tolerances once returned status 0 with x = 3.9 m, the body
    // at 3.5 m/s (the converged answer is 3.434 cm); at 1e-9, 0.62 cm (stuck after a cycle).
    for eps in [1e-9, 1e-10, 1e-12] {
        let mut p = fixtures::translation(3);
        p.robot.friction_eps = eps;
        p.t_eval = Some(vec![3.0]);
        let x_ref = simulate(&p, &converged()).unwrap().state[0][0];
        assert!((x_ref - 0.03434).abs() < 1e-5, "{eps}: {x_ref}");
        for method in [Method::Auto, Method::Bdf, Method::Rodas5P] {
            let options = SolverOptions {
                method,
                ..Default::default()
            };
            let traj = simulate(&p, &options).unwrap();
            assert_eq!(
                traj.status,
                Status::Success,
                "{eps} {method:?}: {}",
                traj.message
            );
            let x = traj.state[0][0];
            assert!(
                (x - x_ref).abs() <= 1e-4 * x_ref,
                "{eps} {method:?}: {x} against {x_ref}"
            );
        }
        // An explicit method would need ~1e9 steps: refused before the first.
        let options = SolverOptions {
            method: Method::Rk45,
            ..Default::default()
        };
        let traj = simulate(&p, &options).unwrap();
        assert_eq!(traj.status, Status::MaxSteps);
        assert!(
            traj.message.contains("rk45 is explicit"),
            "{}",
            traj.message
        );
        assert_eq!(traj.stats.attempts(), 0);
    }
}

#[test]
fn a_friction_law_faster_than_the_time_resolution_is_reported_as_such() {
    let mut p = fixtures::translation(1);
    p.robot.friction_eps = 1e-16;
    let traj = simulate(&p, &SolverOptions::default()).unwrap();
    assert_eq!(traj.status, Status::StepTooSmall);
    assert!(
        traj.message.contains("friction_eps = 1e-16"),
        "{}",
        traj.message
    );
    // An explicit min_step is kept: at eps 1e-12 it is too long.
    p.robot.friction_eps = 1e-12;
    let options = SolverOptions {
        min_step: Some(1e-12),
        ..Default::default()
    };
    let traj = simulate(&p, &options).unwrap();
    assert_eq!(traj.status, Status::StepTooSmall, "{}", traj.message);
    assert!(traj.message.contains("below min_step"), "{}", traj.message);
}

/// `dE/dt` of `E = M |v|^2 / 2 + J omega^2 / 2` from the equations of motion [W].
fn power(d: &Dynamics, t: f64, z: &State) -> f64 {
    let f = d.derivative(t, z);
    d.robot.mass * (z[2] * f[2] + z[3] * f[3]) + d.robot.inertia * z[5] * f[5]
}

#[test]
fn friction_and_wind_put_no_more_power_into_the_body_than_the_bound() {
    let mut problems = vec![fixtures::translation(1), fixtures::rotation(1)];
    let mut p = fixtures::omnidirectional(10.0, 1);
    p.robot.com_offset = [0.004, -0.002];
    p.robot.mu = [0.3, 0.85, 0.6].into();
    p.gait.offsets = [0.05, -0.03, 0.0].into();
    p.gait.harmonics = vec![crate::params::Harmonic {
        limb: 1,
        order: 3,
        amplitude: 0.1,
        phase: 0.5,
    }];
    p.wind = Some(Wind {
        velocity: [4.0, -2.0],
        gradient: [-0.3, 0.2],
        gust_times: vec![0.0, 0.5],
        gust_velocity: vec![[1.0, 0.5], [-2.0, 1.0]],
        ..Wind::default()
    });
    problems.push(p.clone());
    p.wind = None;
    p.surface = Some(Surface::new(crate::surface::SurfaceKind::Boundary {
        point: [0.01, 0.0],
        normal: [1.0, 0.0],
        mu_before: 0.33,
        mu_after: 0.88,
        width: 0.005,
    }));
    p.robot.mu = [0.85; 3].into();
    problems.push(p);
    // States well beyond any gait's: every kind of slip, fast spins, headings all round.
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (hi - lo) * (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for problem in &problems {
        let d = Dynamics::new(&problem.robot, &problem.gait, problem.wind.as_ref())
            .with_surface(problem.surface.as_ref());
        let bound = EnergyBound::new(problem, Tolerance::new(&SolverOptions::default(), &d));
        let mut highest: f64 = 0.0;
        for k in 0..40_000 {
            let t = uniform(0.0, 1.0);
            let mut z = [
                uniform(-0.1, 0.1),
                uniform(-0.1, 0.1),
                uniform(-1.0, 1.0) * 10f64.powf(uniform(-9.0, 0.5)),
                uniform(-1.0, 1.0) * 10f64.powf(uniform(-9.0, 0.5)),
                uniform(-7.0, 7.0),
                uniform(-1.0, 1.0) * 10f64.powf(uniform(-7.0, 1.5)),
            ];
            if k % 2 == 0 {
                // Near the most power: the most loaded foot barely slips along its limb's
                // motion while the body moves against it (walking, at its best).
                z[5] = 0.0;
                let (_, normal, g) = d.contact_forces(t, &z);
                let j = (0..3).fold(0, |j, i| if normal[i] > normal[j] { i } else { j });
                let w = g.relative_velocity[j];
                let slip = 1e3 * d.robot.friction_eps / w[0].hypot(w[1]).max(1e-300);
                z[2] = -w[0] * (1.0 - slip);
                z[3] = -w[1] * (1.0 - slip);
            }
            if d.contact_forces(t, &z).1.iter().any(|&n| n < 0.0) {
                continue; // tipped: the run stops there
            }
            let (p, b) = (power(&d, t, &z), bound.power_bound(&z, &z));
            assert!(p <= b * (1.0 + 1e-12), "{t} {z:?}: {p} W > {b} W");
            highest = highest.max(p / b);
        }
        // A bound that could not fail would prove nothing: it is approached within a factor
        // of about 5 (the bound loads one foot with the whole weight at its fastest).
        assert!(highest > 0.15, "{highest}");
    }
}

#[test]
fn an_energy_gain_beyond_what_limbs_and_wind_supply_stops_the_run() {
    let p = fixtures::translation(1);
    let d = Dynamics::new(&p.robot, &p.gait, None);
    let mut bound = EnergyBound::new(&p, Tolerance::new(&SolverOptions::default(), &d));
    // The limbs' bound: M g l max(mu a 2 pi f) = 0.888 9.81 0.075 0.85 (pi/6) 2 pi [W].
    let limbs = 0.888 * 9.81 * 0.075 * 0.85 * (30f64.to_radians() * 2.0 * std::f64::consts::PI);
    assert!((bound.power_bound(&[0.0; 6], &[0.0; 6]) - limbs).abs() < 1e-12);
    // 0.1 m/s within a millisecond from rest needs 4.4 W: more than the 1.5 W of the limbs.
    assert!(bound.step(1e-3, &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]).is_some());
    // The same speed reached over 0.1 s is possible.
    let mut bound = EnergyBound::new(&p, Tolerance::new(&SolverOptions::default(), &d));
    assert!(bound.step(0.1, &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]).is_none());
}

#[test]
fn every_step_output_stops_at_the_row_budget_shared_by_the_call() {
    let p = fixtures::translation(1);
    let used = AtomicUsize::new(OUTPUT_ROW_BUDGET - 10);
    let traj = run(&p, &SolverOptions::default(), None, &used);
    assert_eq!(traj.status, Status::OutputTooLarge, "{}", traj.message);
    assert!(traj.message.contains("give t_eval"), "{}", traj.message);
    assert_eq!(traj.t.len(), 10);
    assert_eq!(used.load(Ordering::Relaxed), OUTPUT_ROW_BUDGET);
    // A run within the budget gives back what it claimed and did not use.
    let used = AtomicUsize::new(0);
    let traj = run(&p, &SolverOptions::default(), None, &used);
    assert_eq!(traj.status, Status::Success);
    assert_eq!(used.load(Ordering::Relaxed), traj.t.len());
    // Output times do not count.
    let mut timed = p.clone();
    timed.t_eval = Some(vec![0.0, 1.0]);
    let used = AtomicUsize::new(OUTPUT_ROW_BUDGET);
    assert_eq!(
        run(&timed, &SolverOptions::default(), None, &used).status,
        Status::Success
    );
}

#[test]
fn the_output_holds_the_gaits_own_limb_angles_and_rates() {
    let mut p = fixtures::rotation(1);
    p.gait.offsets = [0.02, 0.0, -0.04].into();
    p.gait.harmonics = vec![crate::params::Harmonic {
        limb: 2,
        order: 2,
        amplitude: 0.1,
        phase: 1.0,
    }];
    p.t_eval = Some((0..=20).map(|k| k as f64 * 0.05).collect());
    let traj = simulate(&p, &SolverOptions::default()).unwrap();
    assert_eq!(traj.limb_angles.len(), 21);
    for (k, &t) in traj.t.iter().enumerate() {
        let (phi, rate) = p.gait.angles(t);
        assert_eq!((&traj.limb_angles[k], &traj.limb_rates[k]), (&*phi, &*rate));
    }
}

#[test]
fn uniform_surface_reproduces_the_robots_trajectory_bit_for_bit() {
    use crate::surface::SurfaceKind;
    let plain = fixtures::omnidirectional(10.0, 2);
    let mut on = plain.clone();
    on.surface = Some(Surface::new(SurfaceKind::Uniform {
        mu: plain.robot.mu[0],
    }));
    let options = SolverOptions::default();
    let (a, b) = (
        simulate(&plain, &options).unwrap(),
        simulate(&on, &options).unwrap(),
    );
    assert_eq!(a.t, b.t);
    assert_eq!(a.state, b.state);
}

#[test]
fn every_output_row_is_the_models_snapshot_at_its_time_and_state() {
    let mut p = fixtures::omnidirectional(12.0, 1);
    p.robot.com_offset = [0.003, -0.002];
    p.wind = Some(Wind::uniform(2.0, 0.4));
    p.t_eval = Some((0..=10).map(|k| k as f64 * 0.1).collect());
    let traj = simulate(&p, &SolverOptions::default()).unwrap();
    let d = Dynamics::new(&p.robot, &p.gait, p.wind.as_ref());
    for (k, (&t, z)) in traj.t.iter().zip(&traj.state).enumerate() {
        let s = d.snapshot(t, z);
        assert_eq!(traj.contacts[k], *s.contacts);
        assert_eq!(traj.normal_forces[k], *s.normal_forces);
        let (phi, rate) = p.gait.angles(t);
        assert_eq!((&traj.limb_angles[k], &traj.limb_rates[k]), (&*phi, &*rate));
    }
}

#[test]
fn a_terminal_event_ends_the_run_with_status_event() {
    let mut p = fixtures::translation(3);
    p.events = vec![Event::Time { time: 1.5 }];
    let traj = simulate(&p, &SolverOptions::default()).unwrap();
    assert_eq!(traj.status, Status::Event);
    assert!(traj.status.is_success() && Status::Success.is_success());
    assert!(!Status::EnergyGain.is_success());
}

#[test]
fn invalid_problem_is_rejected_with_its_index() {
    let mut problems = vec![fixtures::translation(1), fixtures::translation(1)];
    problems[1].t_end = -1.0;
    let (k, e) = simulate_batch(&problems, &SolverOptions::default(), None).unwrap_err();
    assert_eq!((k, e.name.as_str()), (1, "t_end"));
}

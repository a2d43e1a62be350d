//! One harness for every method on the shared test problems, then what is particular to each.

use super::test_problems::*;
use super::*;

const METHODS: [Method; 4] = [Method::Rk45, Method::Rodas5P, Method::Bdf, Method::Auto];

fn opts(method: Method, rtol: f64, atol: f64) -> SolverOptions {
    SolverOptions {
        method,
        rtol,
        atol,
        ..Default::default()
    }
}

fn run<const N: usize, S: JacobianSystem<N>>(
    system: &S,
    y0: [f64; N],
    t_end: f64,
    options: &SolverOptions,
) -> Outcome<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    drive(system, 0.0, y0, t_end, options, None, |_| Control::Continue)
}

/// Largest error of the continuous extension against `exact` at 9 points inside every step.
fn dense_error<const N: usize, S: JacobianSystem<N>>(
    system: &S,
    y0: [f64; N],
    t_end: f64,
    options: &SolverOptions,
    exact: impl Fn(f64) -> [f64; N],
) -> (Outcome<N>, f64)
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let mut worst: f64 = 0.0;
    let out = drive(system, 0.0, y0, t_end, options, None, |s| {
        for j in 1..10 {
            let t = s.t_old() + (s.t_new() - s.t_old()) * j as f64 / 10.0;
            let (y, e) = (s.interpolate(t), exact(t));
            for i in 0..N {
                worst = worst.max((y[i] - e[i]).abs());
            }
        }
        Control::Continue
    });
    (out, worst)
}

#[test]
fn every_method_solves_the_oscillator_with_accurate_dense_output() {
    for m in METHODS {
        let (out, worst) =
            dense_error(&Oscillator, [1.0, 0.0], 20.0, &opts(m, 1e-10, 1e-12), |t| {
                [t.cos(), -t.sin()]
            });
        assert_eq!(out.termination, Termination::Finished, "{m:?}");
        assert_eq!(out.t, 20.0, "{m:?} lands on t_end exactly");
        assert!((out.y[0] - 20f64.cos()).abs() < 1e-7, "{m:?} {:?}", out.y);
        assert!(worst < 1e-7, "{m:?} dense output error {worst}");
    }
}

#[test]
fn every_method_meets_its_tolerance_on_a_nonlinear_problem() {
    for m in METHODS {
        for &tol in &[1e-4, 1e-7, 1e-10] {
            let out = run(&Rational, [1.0], 3.0, &opts(m, tol, tol));
            let err = (out.y[0] - 0.1).abs();
            assert!(err < 100.0 * tol, "{m:?} tol {tol} err {err}");
        }
    }
}

#[test]
fn every_method_follows_a_stiff_non_autonomous_solution() {
    for m in METHODS {
        let (out, worst) = dense_error(
            &ProtheroRobinson(-1e4),
            [0.0],
            5.0,
            &opts(m, 1e-8, 1e-10),
            |t| [t.sin()],
        );
        assert_eq!(out.termination, Termination::Finished, "{m:?}");
        assert!((out.y[0] - 5f64.sin()).abs() < 1e-7, "{m:?} {}", out.y[0]);
        assert!(worst < 1e-6, "{m:?} dense output error {worst}");
        if matches!(m, Method::Rodas5P | Method::Bdf) {
            // Stability alone holds an explicit method to h < 3.3e-4 s (15 k steps); at this
            // tolerance Auto's stiffness test need not fire, as accuracy nearly asks as much.
            assert!(out.stats.naccept < 2000, "{m:?} {:?}", out.stats);
        }
    }
}

#[test]
fn implicit_methods_match_the_van_der_pol_reference() {
    for m in [Method::Rodas5P, Method::Bdf, Method::Auto] {
        let out = run(&VanDerPol(1e-6), [2.0, -0.66], 2.0, &opts(m, 1e-9, 1e-9));
        assert_eq!(out.termination, Termination::Finished, "{m:?}");
        assert!(
            (out.y[0] - VAN_DER_POL_AT_2[0]).abs() < 1e-5,
            "{m:?} {:?}",
            out.y
        );
        assert!(
            (out.y[1] - VAN_DER_POL_AT_2[1]).abs() < 1e-3,
            "{m:?} {:?}",
            out.y
        );
        // An explicit method would need ~1e6 steps (stability limit ~ 1e-6 s).
        assert!(out.stats.naccept < 20_000, "{m:?} {:?}", out.stats);
    }
}

#[test]
fn implicit_methods_conserve_mass_and_match_robertson() {
    for m in [Method::Rodas5P, Method::Bdf, Method::Auto] {
        let out = run(&Robertson, [1.0, 0.0, 0.0], 40.0, &opts(m, 1e-8, 1e-12));
        assert_eq!(out.termination, Termination::Finished, "{m:?}");
        let y = out.y;
        assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-9, "{m:?} {y:?}");
        assert!((y[0] - ROBERTSON_AT_40[0]).abs() < 1e-6, "{m:?} {y:?}");
        assert!((y[1] - ROBERTSON_AT_40[1]).abs() < 1e-10, "{m:?} {y:?}");
        assert!(out.stats.naccept < 2000, "{m:?} {:?}", out.stats);
    }
}

#[test]
fn every_method_ends_within_max_steps_and_can_be_stopped() {
    for m in METHODS {
        let o = SolverOptions {
            max_steps: 3,
            ..opts(m, 1e-10, 1e-12)
        };
        let out = run(&Oscillator, [1.0, 0.0], 100.0, &o);
        assert!(
            matches!(out.termination, Termination::MaxSteps { steps: 3, .. }),
            "{m:?} {:?}",
            out.termination
        );
        assert!(out.stats.attempts() <= 3, "{m:?} {:?}", out.stats);
        let out = drive(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            100.0,
            &opts(m, 1e-6, 1e-9),
            None,
            |s| {
                if s.t_new() > 1.0 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            },
        );
        assert!(
            matches!(out.termination, Termination::Stopped { t } if t > 1.0 && t < 3.0),
            "{m:?} {:?}",
            out.termination
        );
    }
}

#[test]
fn every_method_reports_a_blow_up() {
    for m in METHODS {
        let out = run(&Blowup, [1.0], 2.0, &opts(m, 1e-8, 1e-8));
        match out.termination {
            Termination::StepTooSmall { t, .. } | Termination::MaxSteps { t, .. } => {
                assert!((t - 1.0).abs() < 1e-3, "{m:?} {t}")
            }
            other => panic!("{m:?}: unexpected {other:?}"),
        }
    }
}

#[test]
fn a_raised_cancellation_flag_interrupts_every_method() {
    for m in METHODS {
        let flag = AtomicBool::new(false);
        let mut steps = 0;
        let out = drive(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            1e6,
            &opts(m, 1e-10, 1e-12),
            Some(&flag),
            |_| {
                steps += 1;
                if steps == 1000 {
                    flag.store(true, Ordering::Relaxed);
                }
                Control::Continue
            },
        );
        assert!(
            matches!(out.termination, Termination::Interrupted { .. }),
            "{m:?} {:?}",
            out.termination
        );
        assert!(
            out.stats.attempts() < 1000 + 2 * CANCEL_POLL_ATTEMPTS,
            "{m:?}"
        );
    }
}

#[test]
fn fixed_steps_show_each_one_step_methods_order() {
    // Steps h, h/2, h/4 on a smooth nonlinear problem: the error ratio is ~2^5.
    for m in [Method::Rk45, Method::Rodas5P] {
        let err = |h: f64| {
            let o = SolverOptions {
                first_step: Some(h),
                max_step: h,
                ..opts(m, 0.5, 1e3)
            };
            (run(&Rational, [1.0], 2.0, &o).y[0] - 0.2).abs()
        };
        let (e1, e2, e3) = (err(0.1), err(0.05), err(0.025));
        let (p1, p2) = ((e1 / e2).log2(), (e2 / e3).log2());
        assert!(p1 > 4.5 && p2 > 4.5, "{m:?} orders {p1:.2} {p2:.2}");
    }
}

#[test]
fn bdf_error_falls_with_tolerance_like_a_high_order_method() {
    // Variable order: over a decade of rtol the work grows far less than a first-order
    // method's (10x), and the error follows the tolerance.
    let work = |tol: f64| {
        let out = run(&Rational, [1.0], 3.0, &opts(Method::Bdf, tol, tol * 1e-2));
        ((out.y[0] - 0.1).abs(), out.stats.naccept as f64)
    };
    let (e6, n6) = work(1e-6);
    let (e9, n9) = work(1e-9);
    assert!(e9 < e6 / 50.0, "{e6:e} {e9:e}");
    let growth = (n9 / n6).powf(1.0 / 3.0);
    assert!(
        growth < 2.5,
        "steps grow {growth:.2}x per decade ({n6} -> {n9})"
    );
}

#[test]
fn bdf_reuses_its_jacobian_and_lu_across_steps() {
    let out = run(
        &VanDerPol(1e-3),
        [2.0, -0.66],
        2.0,
        &opts(Method::Bdf, 1e-6, 1e-8),
    );
    let s = out.stats;
    assert_eq!(out.termination, Termination::Finished);
    assert!(
        s.njev * 5 < s.naccept,
        "Jacobians {} for {} steps",
        s.njev,
        s.naccept
    );
    assert!(
        s.nlu * 2 < s.naccept + s.nreject,
        "LUs {} for {} attempts",
        s.nlu,
        s.attempts()
    );
    // About 1.5-3 right-hand sides per step (Newton iterations), far from Rodas5P's 7.
    let per_step = s.nfev as f64 / s.attempts() as f64;
    assert!(
        per_step < 4.0,
        "{per_step:.2} right-hand sides per attempt ({s:?})"
    );
}

#[test]
fn counters_follow_each_method() {
    let o = |m| opts(m, 1e-6, 1e-8);
    let s = run(&VanDerPol(1e-3), [2.0, -0.66], 1.0, &o(Method::Rodas5P)).stats;
    // 7 stage evaluations per attempt + 1 for the initial step guess.
    assert_eq!(s.nfev, 1 + 7 * s.attempts());
    assert_eq!(s.nlu, s.attempts());
    assert_eq!(s.njev, s.naccept + 1);
    let s = run(&Oscillator, [1.0, 0.0], 5.0, &o(Method::Rk45)).stats;
    // 1 initial + 1 for the initial-step guess + 6 per attempt (FSAL).
    assert_eq!(s.nfev, 2 + 6 * s.attempts());
    assert_eq!((s.njev, s.nlu), (0, 0));
}

#[test]
fn auto_switches_on_stiff_problems_only_and_counts_one_budget() {
    let mut switched = None;
    let out = run(
        &ProtheroRobinson(-1e5),
        [0.0],
        5.0,
        &opts(Method::Auto, 1e-6, 1e-9),
    );
    switched = switched.or(out.switched_at);
    assert!(switched.is_some_and(|t| t < 1.0), "{:?}", out.switched_at);
    assert!(out.stats.njev > 0);
    let out = run(&Rational, [1.0], 3.0, &opts(Method::Auto, 1e-6, 1e-9));
    assert_eq!(out.switched_at, None);
    // The budget covers both methods: a cut run makes exactly max_steps attempts.
    let full = run(
        &ProtheroRobinson(-1e5),
        [0.0],
        5.0,
        &opts(Method::Auto, 1e-6, 1e-9),
    );
    let budget = full.stats.attempts() / 2;
    let o = SolverOptions {
        max_steps: budget,
        ..opts(Method::Auto, 1e-6, 1e-9)
    };
    let cut = run(&ProtheroRobinson(-1e5), [0.0], 5.0, &o);
    assert!(matches!(cut.termination, Termination::MaxSteps { steps, .. } if steps == budget));
    assert_eq!(cut.stats.attempts(), budget);
}

#[test]
fn stiffness_test_fires_at_the_stability_boundary_only() {
    let mut test = StiffnessTest::default();
    let fired: Vec<bool> = (0..20).map(|_| test.update(3.3)).collect();
    assert_eq!(fired.iter().position(|&f| f), Some(14));
    let mut test = StiffnessTest::default();
    for _ in 0..100 {
        // 14 at the boundary, then 6 inside it reset the count.
        for _ in 0..14 {
            assert!(!test.update(3.3));
        }
        for _ in 0..6 {
            assert!(!test.update(1.0));
        }
    }
}

#[test]
fn method_names_round_trip_and_bad_names_are_rejected() {
    for m in Method::ALL {
        assert_eq!(Method::from_name(m.name()), Ok(m));
    }
    let e = Method::from_name("lsoda").unwrap_err();
    assert_eq!(e.name, "method");
    assert!(e.allowed.contains("rodas5p") && e.allowed.contains("bdf"));
}

#[test]
fn bdf_sensitivities_follow_the_exact_sensitivity_of_a_linear_decay() {
    // Non-stiff (p = 2) and stiff (p = 1e4) decay; the sensitivities at 40 points of the
    // continuous extension against the closed form, to a few times the tolerance.
    for (p, t_end) in [(2.0, 3.0), (1.0e4, 0.01)] {
        let system = LinearDecay(p);
        let options = opts(Method::Bdf, 1e-8, 1e-12);
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        let outcome = drive(&system, 0.0, [1.0, 0.0], t_end, &options, None, |step| {
            let mut s = [[0.0; 2]; 1];
            for j in 0..=4 {
                let t = step.t_old() + (step.t_new() - step.t_old()) * j as f64 / 4.0;
                step.interpolate_sensitivities(t, &mut s);
                let exact = system.exact_sensitivity(t);
                for i in 0..2 {
                    worst = worst.max((s[0][i] - exact[i]).abs());
                    scale = scale.max(exact[i].abs());
                }
            }
            Control::Continue
        });
        assert_eq!(outcome.termination, Termination::Finished);
        assert!(outcome.stats.nsens >= outcome.stats.naccept);
        assert!(worst < 1e-5 * scale, "p = {p}: {worst:e} of {scale:e}");
    }
}

#[test]
fn sensitivities_leave_the_state_steps_as_they_were() {
    // The same system without parameters takes bit for bit the same steps.
    struct Plain(LinearDecay);
    impl OdeSystem<2> for Plain {
        fn rhs(&self, t: f64, y: &[f64; 2]) -> [f64; 2] {
            self.0.rhs(t, y)
        }
    }
    impl JacobianSystem<2> for Plain {
        fn jacobian(&self, t: f64, y: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2], [f64; 2]) {
            self.0.jacobian(t, y)
        }
    }
    let options = opts(Method::Bdf, 1e-6, 1e-9);
    fn steps<S: JacobianSystem<2>>(system: &S, options: &SolverOptions) -> (Vec<f64>, Stats) {
        let mut v = Vec::new();
        let outcome = drive(system, 0.0, [1.0, 0.0], 2.0, options, None, |s| {
            v.extend([s.t_new(), s.y_new()[0], s.y_new()[1]]);
            Control::Continue
        });
        (
            v,
            Stats {
                nsens: 0,
                ..outcome.stats
            },
        )
    }
    let with = steps(&LinearDecay(3.0), &options);
    let without = steps(&Plain(LinearDecay(3.0)), &options);
    assert_eq!(with, without);
}

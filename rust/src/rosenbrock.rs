//! Rodas5P: an L-stable, stiffly accurate Rosenbrock method of order 5 with an embedded order-4
//! error estimate and an order-4 continuous extension (Steinebach 2023, "Construction of
//! Rosenbrock–Wanner method Rodas5P and numerical benchmarks within the Julia Differential
//! Equations package"; coefficients as tabulated by OrdinaryDiffEq.jl, in Hairer and Wanner's
//! transformed form, IV.7 (7.25)).
//!
//! Why this method for the tripedal robot. With regularised Coulomb friction the right-hand
//! side has a slope `mu N / eps` at zero slip: at `eps = 1e-4` m/s the eigenvalues of the
//! Jacobian reach about `-1e5 .. -1e6` 1/s while a foot sticks, so an explicit method is held
//! at steps of ~1e-5 s by stability, whatever the tolerance (and 10x smaller for every factor 10
//! in `eps`). The state has only six components, so an implicit method costs little per step:
//! the exact Jacobian (forward-mode dual numbers, [`crate::dual`]) and one 6x6 LU on the stack
//! per step. Among implicit methods a Rosenbrock method needs no Newton iteration (so no
//! convergence failures at the kinks of stick–slip) and only one LU per step; L-stability damps
//! the stiff sticking modes completely instead of letting them ring; stiff accuracy keeps the
//! order when the stiff modes are in quasi-equilibrium (sliding at the slip speed the friction
//! law dictates); and order 5 suits the tight tolerances (rtol 1e-8) used for gait maps. The
//! system is non-autonomous (the gait drives it), so the stages use `df/dt` exactly too.
//!
//! One step of `s = 8` stages, `W = I / (h gamma) - J`:
//! `W k_i = f(t + c_i h, y0 + sum_j a_ij k_j) + d_i h df/dt + sum_j (C_ij / h) k_j`,
//! `y1 = y0 + sum_j b_j k_j`, with the last stage's `k_8` as error estimate (the difference
//! to the embedded solution, the argument of stage 8). Step-size control: Hairer's `rodas`
//! (Gustafsson's predictive controller), in the same mixed RMS norm as [`crate::ode`].

use crate::ode::{
    error_norm, initial_step, next_attempt, Control, DenseStep, OdeSystem, Outcome, SolverOptions,
    Stats, Termination,
};
use nalgebra::{Const, DimMin, SMatrix, SVector};

/// A system that also provides its exact Jacobian.
pub trait JacobianSystem<const N: usize>: OdeSystem<N> {
    /// `(f(t, y), df/dy, df/dt)`; the Jacobian is row-major, `[i][k] = d f_i / d y_k`.
    fn jacobian(&self, t: f64, y: &[f64; N]) -> ([f64; N], [[f64; N]; N], [f64; N]);
}

/// A Rosenbrock tableau of `S` stages in the transformed form; stiffly accurate:
/// `y1 = (argument of stage S) + k_S` and the error estimate is `k_S`.
struct Tableau<const S: usize> {
    gamma: f64,
    /// Stage arguments `y0 + sum_j a[i][j] k_j`.
    a: [[f64; S]; S],
    /// `C_ij`, entering stage `i` as `C_ij / h * k_j`.
    c: [[f64; S]; S],
    /// Time nodes `c_i`.
    nodes: [f64; S],
    /// Coefficients `d_i` of `h df/dt`.
    d: [f64; S],
    /// Dense output: `y(theta) = (1 - theta) y0 + theta (y1 + (1 - theta) (q1 + theta (q2 +
    /// theta q3)))` with `q_r = sum_j h[r][j] k_j`.
    h: [[f64; S]; 3],
    /// Order of the embedded (error-estimating) solution.
    embedded_order: u32,
}

const RODAS5P: Tableau<8> = {
    let a6 = [
        -7.502846399306121,
        2.561846144803919,
        -11.627539656261098,
        -0.18268767659942256,
        0.030198172008377946,
    ];
    Tableau {
        gamma: 0.21193756319429014,
        a: [
            [0.0; 8],
            [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [
                2.849394379747939,
                0.45842242204463923,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                -6.954028509809101,
                2.489845061869568,
                -10.358996098473584,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                2.8029986275628964,
                0.5072464736228206,
                -0.3988312541770524,
                -0.04721187230404641,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [a6[0], a6[1], a6[2], a6[3], a6[4], 0.0, 0.0, 0.0],
            [a6[0], a6[1], a6[2], a6[3], a6[4], 1.0, 0.0, 0.0],
            [a6[0], a6[1], a6[2], a6[3], a6[4], 1.0, 1.0, 0.0],
        ],
        c: [
            [0.0; 8],
            [-14.155112264123755, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -17.97296035885952,
                -2.859693295451294,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                147.12150275711716,
                -1.41221402718213,
                71.68940251302358,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                165.43517024871676,
                -0.4592823456491126,
                42.90938336958603,
                -5.961986721573306,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                24.854864614690072,
                -3.0009227002832186,
                47.4931110020768,
                5.5814197821558125,
                -0.6610691825249471,
                0.0,
                0.0,
                0.0,
            ],
            [
                30.91273214028599,
                -3.1208243349937974,
                77.79954646070892,
                34.28646028294783,
                -19.097331116725623,
                -28.087943162872662,
                0.0,
                0.0,
            ],
            [
                37.80277123390563,
                -3.2571969029072276,
                112.26918849496327,
                66.9347231244047,
                -40.06618937091002,
                -54.66780262877968,
                -9.48861652309627,
                0.0,
            ],
        ],
        nodes: [
            0.0,
            0.6358126895828704,
            0.4095798393397535,
            0.9769306725060716,
            0.4288403609558664,
            1.0,
            1.0,
            1.0,
        ],
        d: [
            0.21193756319429014,
            -0.42387512638858027,
            -0.3384627126235924,
            1.8046452872882734,
            2.325825639765069,
            0.0,
            0.0,
            0.0,
        ],
        h: [
            [
                25.948786856663858,
                -2.5579724845846235,
                10.433815404888879,
                -2.3679251022685204,
                0.524948541321073,
                1.1241088310450404,
                0.4272876194431874,
                -0.17202221070155493,
            ],
            [
                -9.91568850695171,
                -0.9689944594115154,
                3.0438037242978453,
                -24.495224566215796,
                20.176138334709044,
                15.98066361424651,
                -6.789040303419874,
                -6.710236069923372,
            ],
            [
                11.419903575922262,
                2.8879645146136994,
                72.92137995996029,
                80.12511834622643,
                -52.072871366152654,
                -59.78993625266729,
                -0.15582684282751913,
                4.883087185713722,
            ],
        ],
        embedded_order: 4,
    }
};

// Step-size controller (Hairer's rodas defaults): h_new in [h / 5, 6 h].
const SAFETY: f64 = 0.9;
const FAC_LOW: f64 = 0.2;
const FAC_HIGH: f64 = 6.0;

/// An accepted Rosenbrock step with its continuous extension.
pub struct RosenbrockStep<const N: usize> {
    t_old: f64,
    h: f64,
    y_old: [f64; N],
    y_new: [f64; N],
    q: [[f64; N]; 3],
}

impl<const N: usize> DenseStep<N> for RosenbrockStep<N> {
    fn t_old(&self) -> f64 {
        self.t_old
    }
    fn t_new(&self) -> f64 {
        self.t_old + self.h
    }
    fn y_new(&self) -> &[f64; N] {
        &self.y_new
    }
    fn interpolate(&self, t: f64) -> [f64; N] {
        let theta = (t - self.t_old) / self.h;
        let theta1 = 1.0 - theta;
        let q = &self.q;
        let mut y = [0.0; N];
        for i in 0..N {
            y[i] = theta1 * self.y_old[i]
                + theta
                    * (self.y_new[i] + theta1 * (q[0][i] + theta * (q[1][i] + theta * q[2][i])));
        }
        y
    }
}

/// Integrates `system` from `(t0, y0)` to `t_end > t0` with Rodas5P.
///
/// Same contract as [`crate::ode::integrate`]: `observer` sees every accepted step (with dense
/// output) and may stop the run; `options` must already be valid. Counters: `nfev` right-hand
/// sides (7 per step attempt; the one at the step start comes with the Jacobian), `njev`
/// Jacobians (one per accepted step, reused after a rejection), `nlu` LU decompositions (one
/// per attempt).
pub fn integrate<const N: usize, S, F>(
    system: &S,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    options: &SolverOptions,
    observer: F,
) -> Outcome<N>
where
    S: JacobianSystem<N>,
    F: FnMut(&RosenbrockStep<N>) -> Control,
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    integrate_with(&RODAS5P, system, t0, y0, t_end, options, observer)
}

fn integrate_with<const N: usize, const ST: usize, S, F>(
    tab: &Tableau<ST>,
    system: &S,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    options: &SolverOptions,
    mut observer: F,
) -> Outcome<N>
where
    S: JacobianSystem<N>,
    F: FnMut(&RosenbrockStep<N>) -> Control,
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let mut stats = Stats::default();
    let mut t = t0;
    let mut y = y0;
    let (mut f0, mut jac, mut dfdt) = system.jacobian(t, &y);
    stats.njev += 1;
    let mut h = match options.first_step {
        Some(h) => h.min(t_end - t0),
        None => initial_step(
            system,
            t0,
            &y,
            &f0,
            t_end - t0,
            tab.embedded_order,
            options,
            &mut stats,
        ),
    };
    let exponent = 1.0 / (tab.embedded_order as f64 + 1.0);
    let mut h_acc = 0.0;
    let mut err_acc = 1e-2;
    let mut accepted_before = false;
    let mut last_rejected = false;
    let mut attempts: u64 = 0;

    loop {
        let last;
        (h, last) = match next_attempt(t, h, t_end, attempts, options) {
            Ok(attempt) => attempt,
            Err(termination) => {
                return Outcome {
                    termination,
                    stats,
                    t,
                    y,
                }
            }
        };
        attempts += 1;

        // W = I / (h gamma) - J, factorised once for all stages.
        let diag = 1.0 / (h * tab.gamma);
        let w = SMatrix::<f64, N, N>::from_fn(
            |i, k| {
                if i == k {
                    diag - jac[i][k]
                } else {
                    -jac[i][k]
                }
            },
        );
        let lu = w.lu();
        stats.nlu += 1;

        let mut k = [[0.0; N]; ST];
        let mut solved = true;
        let mut arg = y;
        for s in 0..ST {
            let fs = if s == 0 {
                f0
            } else {
                arg = y;
                for j in 0..s {
                    let a = tab.a[s][j];
                    if a != 0.0 {
                        for i in 0..N {
                            arg[i] += a * k[j][i];
                        }
                    }
                }
                stats.nfev += 1;
                system.rhs(t + tab.nodes[s] * h, &arg)
            };
            let mut rhs = SVector::<f64, N>::from_fn(|i, _| fs[i] + tab.d[s] * h * dfdt[i]);
            for j in 0..s {
                let c = tab.c[s][j] / h;
                for i in 0..N {
                    rhs[i] += c * k[j][i];
                }
            }
            if !lu.solve_mut(&mut rhs) {
                solved = false;
                break;
            }
            k[s].copy_from_slice(rhs.as_slice());
        }

        let mut y_new = arg;
        for i in 0..N {
            y_new[i] += k[ST - 1][i];
        }
        let err_norm = if solved {
            error_norm(&k[ST - 1], &y, &y_new, options.rtol, options.atol)
        } else {
            f64::INFINITY
        };

        if err_norm.is_finite() && err_norm <= 1.0 {
            stats.naccept += 1;
            let t_new = if last { t_end } else { t + h };
            let mut q = [[0.0; N]; 3];
            for (r, qr) in q.iter_mut().enumerate() {
                for j in 0..ST {
                    let c = tab.h[r][j];
                    if c != 0.0 {
                        for i in 0..N {
                            qr[i] += c * k[j][i];
                        }
                    }
                }
            }
            let step = RosenbrockStep {
                t_old: t,
                h,
                y_old: y,
                y_new,
                q,
            };
            let control = observer(&step);
            t = t_new;
            y = y_new;
            if control == Control::Stop {
                return Outcome {
                    termination: Termination::Stopped { t },
                    stats,
                    t,
                    y,
                };
            }
            let mut fac = (err_norm.powf(exponent) / SAFETY).clamp(1.0 / FAC_HIGH, 1.0 / FAC_LOW);
            if accepted_before {
                // Gustafsson's predictive controller, as in Hairer's rodas.
                let gus = (h_acc / h) * (err_norm * err_norm / err_acc).powf(exponent) / SAFETY;
                fac = fac.max(gus.clamp(1.0 / FAC_HIGH, 1.0 / FAC_LOW));
            }
            accepted_before = true;
            h_acc = h;
            err_acc = err_norm.max(1e-2);
            let mut h_new = h / fac;
            if last_rejected {
                h_new = h_new.min(h);
            }
            last_rejected = false;
            h = h_new;
            (f0, jac, dfdt) = system.jacobian(t, &y);
            stats.njev += 1;
        } else {
            stats.nreject += 1;
            last_rejected = true;
            h *= if err_norm.is_finite() {
                (SAFETY / err_norm.powf(exponent)).max(FAC_LOW)
            } else {
                FAC_LOW
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(rtol: f64, atol: f64) -> SolverOptions {
        SolverOptions {
            rtol,
            atol,
            ..Default::default()
        }
    }

    fn fixed(h: f64) -> SolverOptions {
        SolverOptions {
            rtol: 0.5,
            atol: 1e3,
            first_step: Some(h),
            max_step: h,
            ..Default::default()
        }
    }

    /// Prothero–Robinson: y' = lambda (y - g(t)) + g'(t), g = sin t; y = sin t from y(0) = 0.
    /// Stiff for large |lambda|, non-autonomous, exact solution known.
    struct ProtheroRobinson(f64);
    impl OdeSystem<1> for ProtheroRobinson {
        fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
            [self.0 * (y[0] - t.sin()) + t.cos()]
        }
    }
    impl JacobianSystem<1> for ProtheroRobinson {
        fn jacobian(&self, t: f64, y: &[f64; 1]) -> ([f64; 1], [[f64; 1]; 1], [f64; 1]) {
            (self.rhs(t, y), [[self.0]], [-self.0 * t.cos() - t.sin()])
        }
    }

    /// y' = -2 t y^2, y(0) = 1: y = 1 / (1 + t^2) (nonlinear, non-autonomous).
    struct Rational;
    impl OdeSystem<1> for Rational {
        fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
            [-2.0 * t * y[0] * y[0]]
        }
    }
    impl JacobianSystem<1> for Rational {
        fn jacobian(&self, t: f64, y: &[f64; 1]) -> ([f64; 1], [[f64; 1]; 1], [f64; 1]) {
            (self.rhs(t, y), [[-4.0 * t * y[0]]], [-2.0 * y[0] * y[0]])
        }
    }

    /// Van der Pol in Hairer's scaling, mu = 1e-6 (very stiff).
    struct VanDerPol(f64);
    impl OdeSystem<2> for VanDerPol {
        fn rhs(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] {
            [y[1], ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.0]
        }
    }
    impl JacobianSystem<2> for VanDerPol {
        fn jacobian(&self, t: f64, y: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2], [f64; 2]) {
            let e = self.0;
            (
                self.rhs(t, y),
                [
                    [0.0, 1.0],
                    [(-2.0 * y[0] * y[1] - 1.0) / e, (1.0 - y[0] * y[0]) / e],
                ],
                [0.0, 0.0],
            )
        }
    }

    /// Robertson's chemical kinetics (stiff, conserves y1 + y2 + y3 = 1).
    struct Robertson;
    impl OdeSystem<3> for Robertson {
        fn rhs(&self, _t: f64, y: &[f64; 3]) -> [f64; 3] {
            let a = -0.04 * y[0] + 1e4 * y[1] * y[2];
            let c = 3e7 * y[1] * y[1];
            [a, -a - c, c]
        }
    }
    impl JacobianSystem<3> for Robertson {
        fn jacobian(&self, t: f64, y: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3], [f64; 3]) {
            let j = [
                [-0.04, 1e4 * y[2], 1e4 * y[1]],
                [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
                [0.0, 6e7 * y[1], 0.0],
            ];
            (self.rhs(t, y), j, [0.0; 3])
        }
    }

    #[test]
    fn order_of_convergence_is_five() {
        // Fixed steps h and h/2 on a smooth nonlinear problem: error ratio ~ 2^5 = 32.
        let run = |h: f64| {
            let out = integrate(&Rational, 0.0, [1.0], 2.0, &fixed(h), |_| Control::Continue);
            assert_eq!(out.termination, Termination::Finished);
            (out.y[0] - 0.2).abs()
        };
        let (e1, e2, e3) = (run(0.1), run(0.05), run(0.025));
        let p1 = (e1 / e2).log2();
        let p2 = (e2 / e3).log2();
        assert!(
            p1 > 4.5 && p2 > 4.5,
            "observed orders {p1:.2}, {p2:.2} ({e1:e} {e2:e} {e3:e})"
        );
    }

    #[test]
    fn stiff_linear_problem_is_exact_to_tolerance_with_large_steps() {
        // lambda = -1e8: an explicit method would need ~1e8 steps for t in [0, 10].
        let out = integrate(
            &ProtheroRobinson(-1e8),
            0.0,
            [0.0],
            10.0,
            &opts(1e-8, 1e-10),
            |_| Control::Continue,
        );
        assert_eq!(out.termination, Termination::Finished);
        assert!((out.y[0] - 10f64.sin()).abs() < 1e-8, "{}", out.y[0]);
        assert!(out.stats.naccept < 400, "{:?}", out.stats);
    }

    #[test]
    fn dense_output_is_accurate_between_steps() {
        let mut worst: f64 = 0.0;
        let out = integrate(
            &ProtheroRobinson(-50.0),
            0.0,
            [0.0],
            5.0,
            &opts(1e-9, 1e-11),
            |s| {
                for j in 1..10 {
                    let t = s.t_old() + (s.t_new() - s.t_old()) * j as f64 / 10.0;
                    worst = worst.max((s.interpolate(t)[0] - t.sin()).abs());
                }
                Control::Continue
            },
        );
        assert_eq!(out.termination, Termination::Finished);
        assert!(worst < 1e-8, "dense output error {worst}");
    }

    #[test]
    fn van_der_pol_matches_hairer_reference() {
        // Hairer & Wanner's reference values at t = 2 for mu = 1e-6 ("vdpol" test set).
        let out = integrate(
            &VanDerPol(1e-6),
            0.0,
            [2.0, -0.66],
            2.0,
            &opts(1e-9, 1e-9),
            |_| Control::Continue,
        );
        assert_eq!(out.termination, Termination::Finished);
        assert!((out.y[0] - 1.706167732170469).abs() < 1e-6, "{:?}", out.y);
        assert!((out.y[1] + 0.8928097010248125).abs() < 1e-4, "{:?}", out.y);
        // An explicit method would need ~1e6 steps (stability limit ~ 1e-6 s).
        assert!(out.stats.naccept < 6000, "{:?}", out.stats);
    }

    #[test]
    fn robertson_conserves_mass_and_matches_reference() {
        // Reference at t = 40 (Hairer & Wanner, Section IV.10).
        let out = integrate(
            &Robertson,
            0.0,
            [1.0, 0.0, 0.0],
            40.0,
            &opts(1e-8, 1e-12),
            |_| Control::Continue,
        );
        assert_eq!(out.termination, Termination::Finished);
        let y = out.y;
        assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-10, "{y:?}");
        assert!((y[0] - 0.7158270687193941).abs() < 1e-6, "{y:?}");
        assert!((y[1] - 9.185534764557763e-6).abs() < 1e-10, "{y:?}");
        assert!(out.stats.naccept < 500, "{:?}", out.stats);
    }

    #[test]
    fn counters_follow_the_method() {
        let out = integrate(
            &VanDerPol(1e-3),
            0.0,
            [2.0, -0.66],
            1.0,
            &opts(1e-6, 1e-8),
            |_| Control::Continue,
        );
        let s = out.stats;
        assert!(s.nreject > 0 || s.naccept > 0);
        // 7 stage evaluations per attempt + 1 for the initial step guess.
        assert_eq!(s.nfev, 1 + 7 * (s.naccept + s.nreject));
        assert_eq!(s.nlu, s.naccept + s.nreject);
        assert_eq!(s.njev, s.naccept + 1);
    }

    #[test]
    fn max_steps_and_step_too_small_are_reported() {
        let o = SolverOptions {
            max_steps: 3,
            ..opts(1e-10, 1e-12)
        };
        let out = integrate(&Rational, 0.0, [1.0], 100.0, &o, |_| Control::Continue);
        assert!(matches!(
            out.termination,
            Termination::MaxSteps { steps: 3, .. }
        ));

        struct Blowup;
        impl OdeSystem<1> for Blowup {
            fn rhs(&self, _t: f64, y: &[f64; 1]) -> [f64; 1] {
                [y[0] * y[0]]
            }
        }
        impl JacobianSystem<1> for Blowup {
            fn jacobian(&self, t: f64, y: &[f64; 1]) -> ([f64; 1], [[f64; 1]; 1], [f64; 1]) {
                (self.rhs(t, y), [[2.0 * y[0]]], [0.0])
            }
        }
        let out = integrate(&Blowup, 0.0, [1.0], 2.0, &opts(1e-8, 1e-8), |_| {
            Control::Continue
        });
        match out.termination {
            Termination::StepTooSmall { t, .. } | Termination::MaxSteps { t, .. } => {
                assert!((t - 1.0).abs() < 1e-3, "{t}")
            }
            other => panic!("unexpected {other:?}"),
        }
    }
}

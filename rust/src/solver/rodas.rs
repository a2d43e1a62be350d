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
//! (Gustafsson's predictive controller), in the same mixed RMS norm as every method ([`super::error_norm`]).

use super::{
    error_norm, initial_step, ControllerKind, DenseStep, JacobianSystem, SolverOptions, Stats,
    StepSizeController, Stepper, Tolerance,
};
use nalgebra::{Const, DimMin, SMatrix, SVector};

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
/// Stages of Rodas5P.
const STAGES: usize = 8;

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

/// The Rodas5P stepper: the current point with `f`, `df/dy` and `df/dt` there, and the
/// candidate. Counters: 7 right-hand sides and one LU per attempt, one Jacobian per accepted
/// step (reused after a rejection).
pub struct Rodas<const N: usize> {
    t: f64,
    y: [f64; N],
    f0: [f64; N],
    jac: [[f64; N]; N],
    dfdt: [f64; N],
    h: f64,
    h_attempt: f64,
    controller: StepSizeController,
    tol: Tolerance<N>,
    candidate: RosenbrockStep<N>,
}

impl<const N: usize> Rodas<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    /// Starts at `(t0, y0)`: one Jacobian, plus one right-hand side for the initial step guess.
    pub fn new<S: JacobianSystem<N>>(
        system: &S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        options: &SolverOptions,
        stats: &mut Stats,
    ) -> Self {
        let (f0, jac, dfdt) = system.jacobian(t0, &y0);
        stats.njev += 1;
        let order = RODAS5P.embedded_order;
        let h = initial_step(system, t0, &y0, &f0, t_end - t0, order, options, stats);
        Self {
            t: t0,
            y: y0,
            f0,
            jac,
            dfdt,
            h,
            h_attempt: h,
            controller: StepSizeController::new(
                SAFETY,
                FAC_LOW,
                FAC_HIGH,
                order,
                ControllerKind::Predictive,
            ),
            tol: Tolerance::new(options, system),
            candidate: RosenbrockStep {
                t_old: t0,
                h: 0.0,
                y_old: y0,
                y_new: y0,
                q: [[0.0; N]; 3],
            },
        }
    }
}

impl<const N: usize> Stepper<N> for Rodas<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64; N] {
        &self.y
    }
    fn proposed_step(&self) -> f64 {
        self.h
    }

    fn attempt<S: JacobianSystem<N>>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        stats: &mut Stats,
    ) -> f64 {
        let tab = &RODAS5P;
        self.h_attempt = h;
        let (t, y) = (self.t, self.y);
        // W = I / (h gamma) - J, factorised once for all stages.
        let diag = 1.0 / (h * tab.gamma);
        let jac = &self.jac;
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

        let mut k = [[0.0; N]; STAGES];
        let mut arg = y;
        for s in 0..STAGES {
            let fs = if s == 0 {
                self.f0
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
            let mut rhs = SVector::<f64, N>::from_fn(|i, _| fs[i] + tab.d[s] * h * self.dfdt[i]);
            for j in 0..s {
                let c = tab.c[s][j] / h;
                for i in 0..N {
                    rhs[i] += c * k[j][i];
                }
            }
            if !lu.solve_mut(&mut rhs) {
                return f64::INFINITY;
            }
            k[s].copy_from_slice(rhs.as_slice());
        }

        let mut y_new = arg;
        for i in 0..N {
            y_new[i] += k[STAGES - 1][i];
        }
        let err = error_norm(&k[STAGES - 1], &y, &y_new, &self.tol);
        if !err.is_finite() || err > 1.0 {
            return if err.is_nan() { f64::INFINITY } else { err };
        }
        let mut q = [[0.0; N]; 3];
        for (r, qr) in q.iter_mut().enumerate() {
            for j in 0..STAGES {
                let c = tab.h[r][j];
                if c != 0.0 {
                    for i in 0..N {
                        qr[i] += c * k[j][i];
                    }
                }
            }
        }
        self.candidate = RosenbrockStep {
            t_old: t,
            h: t_new - t,
            y_old: y,
            y_new,
            q,
        };
        err
    }

    fn candidate(&self) -> &dyn DenseStep<N> {
        &self.candidate
    }

    fn accept<S: JacobianSystem<N>>(&mut self, system: &S, err: f64, stats: &mut Stats) {
        let c = &self.candidate;
        self.t = c.t_old + c.h;
        self.y = c.y_new;
        self.h = self.controller.accept(self.h_attempt, err);
        (self.f0, self.jac, self.dfdt) = system.jacobian(self.t, &self.y);
        stats.njev += 1;
    }

    fn reject(&mut self, err: f64) {
        self.h = self.controller.reject(self.h_attempt, err);
    }
}

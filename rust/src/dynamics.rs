//! The equations of motion: regularised Coulomb friction
//! `F_i = -mu_i N_i v_i / sqrt(|v_i|^2 + eps^2)` at each contact, wind drag, and
//! `M xdd = sum F_i + F_wind`, `J xidd = sum (r_i - x) x F_i`; their exact dual-number Jacobian
//! and the [`crate::solver`] traits the integrators call.

use crate::dual::{Dual, Scalar};
use crate::kinematics::{
    contacts_in, contacts_with, hinge_offsets, limb_frame_of, support_of, Body, Contacts,
    ContactsOf, LimbFrame, Support,
};
use crate::params::{Gait, Limbs, Robot, State, MAX_LIMBS, STATE_DIM};
use crate::sensitivity::{Parameter, Perturb, Plain, Seeded, Sensitivities};
use crate::surface::Surface;
use crate::wind::Wind;
use crate::with_limb_count;
use std::cell::Cell;

/// The 6x6 Jacobian `df/dz` of the equations of motion, row-major: `[i][k] = d f_i / d z_k`.
pub type Jacobian = [[f64; STATE_DIM]; STATE_DIM];

/// Everything the equations of motion need about one run: robot, gait, optional wind and
/// optional surface. The robot and the gait must have the same number of limbs (as
/// [`crate::simulate::Problem::validate`] checks).
#[derive(Clone, Debug)]
pub struct Dynamics<'a> {
    pub robot: &'a Robot,
    pub gait: &'a Gait,
    pub wind: Option<&'a Wind>,
    /// Friction coefficients by position; `None`: contact `i` has `robot.mu[i]`.
    pub surface: Option<&'a Surface>,
    /// A constant force on the body in the world frame [N], shape (2,); `None` (the default)
    /// for none, so that the right-hand side does not test for it at every evaluation.
    pub external_force: Option<[f64; 2]>,
    /// The parameters whose sensitivities the integrator carries (empty: none).
    pub sensitivities: &'a [Parameter],
    /// Whether those sensitivities enter the integrator's error test.
    pub sensitivity_error_control: bool,
    /// The robot's fixed limb geometry.
    body: Body,
    /// The last time the limb frame was evaluated at (NaN: none yet) and that frame, three
    /// values per limb: its direction (x, y) and its rate.
    frame_time: Cell<f64>,
    frame: Cell<[f64; 3 * MAX_LIMBS]>,
}

/// The normal forces at one instant, from [`Dynamics::support_at`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportState {
    /// Normal forces `N_i` [N], shape (N,).
    pub normal: Limbs<f64>,
    /// Which feet are on the ground, shape (N,).
    pub on_ground: Limbs<bool>,
    /// Whether the robot tips (see [`Support::tipped`]).
    pub tipped: bool,
    /// Zero when the feet on the ground are collinear [m^2] (see [`Support::determinant`]).
    pub determinant: f64,
}

impl<const N: usize> From<Support<f64, N>> for SupportState {
    fn from(s: Support<f64, N>) -> Self {
        Self {
            normal: Limbs::from(s.normal),
            on_ground: Limbs::from(s.on_ground),
            tipped: s.tipped,
            determinant: s.determinant,
        }
    }
}

impl<'a> Dynamics<'a> {
    /// Panics unless the robot's per-limb fields and the gait have one count (as
    /// [`crate::simulate::Problem::validate`] checks with a named error).
    pub fn new(robot: &'a Robot, gait: &'a Gait, wind: Option<&'a Wind>) -> Self {
        let n = robot.n_limbs();
        let counts = [
            robot.limb_lengths.len(),
            robot.mu.len(),
            robot.support_stiffness.len(),
            gait.n_limbs(),
            gait.phases.len(),
            gait.offsets.len(),
        ];
        assert!(
            (crate::params::MIN_LIMBS..=MAX_LIMBS).contains(&n) && counts.iter().all(|&c| c == n),
            "a robot of {n} limbs with per-limb counts {counts:?}: validate the problem first"
        );
        Self {
            robot,
            gait,
            wind,
            surface: None,
            external_force: None,
            sensitivities: &[],
            sensitivity_error_control: false,
            body: Body::of(robot),
            frame_time: Cell::new(f64::NAN),
            frame: Cell::new([0.0; 3 * MAX_LIMBS]),
        }
    }

    /// The same dynamics on `surface` (`None`: the robot's own `mu`).
    pub fn with_surface(mut self, surface: Option<&'a Surface>) -> Self {
        self.surface = surface;
        self
    }

    /// The same dynamics with a constant world-frame force [N], shape (2,), on the body.
    pub fn with_external_force(mut self, force: [f64; 2]) -> Self {
        self.external_force = (force != [0.0, 0.0]).then_some(force);
        self
    }

    /// The same dynamics, integrated with the sensitivities of `request` (their limbs within
    /// the robot's; a surface only without `mu` among them, as
    /// [`crate::simulate::Problem::validate`] checks).
    pub fn with_sensitivities(mut self, request: &'a Sensitivities) -> Self {
        self.sensitivities = &request.parameters;
        self.sensitivity_error_control = request.error_control;
        self
    }
}

impl Dynamics<'_> {
    /// The robot's fixed limb geometry.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The limb frame at `t` [s], from the cache when `t` is the last time asked for.
    #[inline(always)]
    fn frame_at<const N: usize>(&self, t: f64) -> LimbFrame<f64, N> {
        let cells = Cell::as_slice_of_cells(&self.frame as &Cell<[f64]>);
        if self.frame_time.get() == t {
            // Loops rather than `array::from_fn`, whose closures stay out of line here.
            let mut frame = LimbFrame {
                direction: [[0.0; 2]; N],
                rate: [0.0; N],
            };
            for i in 0..N {
                frame.direction[i] = [cells[3 * i].get(), cells[3 * i + 1].get()];
                frame.rate[i] = cells[3 * i + 2].get();
            }
            return frame;
        }
        let frame = limb_frame_of::<f64, N>(&self.body, self.gait, t);
        for i in 0..N {
            cells[3 * i].set(frame.direction[i][0]);
            cells[3 * i + 1].set(frame.direction[i][1]);
            cells[3 * i + 2].set(frame.rate[i]);
        }
        self.frame_time.set(t);
        frame
    }

    /// Contact geometry at time `t` [s] in state `z`.
    pub fn contacts(&self, t: f64, z: &State) -> Contacts {
        with_limb_count!(self.body.n_limbs(), N => {
            contacts_in(&self.body, &self.frame_at::<N>(t), z[4], z[5]).into()
        })
    }

    /// Friction forces `F_i` [N], shape (N, 2), and normal forces `N_i` [N], shape (N,), at
    /// time `t` [s] in state `z`, with the contact geometry they were computed from.
    pub fn contact_forces(&self, t: f64, z: &State) -> (Limbs<[f64; 2]>, Limbs<f64>, Contacts) {
        with_limb_count!(self.body.n_limbs(), N => {
            let (friction, support, geometry) = self.forces_in(&self.frame_at::<N>(t), z, &Plain);
            (Limbs::from(friction), Limbs::from(support.normal), geometry.into())
        })
    }

    /// What a run's output row keeps at time `t` [s] in state `z`, handed to `keep` as slices
    /// of one value per limb: normal forces [N], contact points in the world frame [m], limb
    /// angles [rad] and rates [rad/s] (no per-limb value of the full capacity is built, as
    /// this runs at every output row).
    #[inline]
    pub fn output_row<R>(
        &self,
        t: f64,
        z: &State,
        keep: impl FnOnce(&[f64], &[[f64; 2]], &[f64], &[f64]) -> R,
    ) -> R {
        with_limb_count!(self.body.n_limbs(), N => {
            let (_, support, geometry) = self.forces_in(&self.frame_at::<N>(t), z, &Plain);
            let contacts: [[f64; 2]; N] =
                std::array::from_fn(|i| shifted([z[0], z[1]], geometry.offset[i]));
            let (angles, rates) = self.gait.angles_of::<f64, N>(t);
            keep(&support.normal, &contacts, &angles, &rates)
        })
    }

    /// The normal forces at time `t` [s] in state `z`, with the feet on the ground and the
    /// tipping test.
    pub fn support_at(&self, t: f64, z: &State) -> SupportState {
        with_limb_count!(self.body.n_limbs(), N => {
            let geometry = contacts_in(&self.body, &self.frame_at::<N>(t), z[4], z[5]);
            let k = self.body.stiffness.array::<N>();
            support_of(self.body.weight, k, &geometry.offset).into()
        })
    }

    /// [`Dynamics::contact_forces`] from a limb frame, over any [`Scalar`].
    #[inline(always)]
    fn forces_in<S: Scalar, const N: usize, P: Perturb<S>>(
        &self,
        frame: &LimbFrame<S, N>,
        z: &[S; STATE_DIM],
        params: &P,
    ) -> ([[S; 2]; N], Support<S, N>, ContactsOf<S, N>) {
        let geometry = contacts_with(&self.body, frame, z[4], z[5], params);
        let (friction, support) =
            forces_with(self.robot, &self.body, self.surface, &geometry, z, params);
        (friction, support, geometry)
    }

    /// Everything the model computes at time `t` [s] in state `z`, by the functions
    /// [`Dynamics::derivative`] uses.
    pub fn snapshot(&self, t: f64, z: &State) -> Snapshot {
        let (friction, normal, geometry) = self.contact_forces(t, z);
        let (angles, rates) = self.gait.angles(t);
        let forces = (friction, normal);
        Snapshot::assemble(
            &self.body,
            self.wind,
            t,
            z,
            &geometry,
            (angles, rates),
            forces,
        )
    }

    /// Time derivative of the state, `dz/dt`, at time `t` [s].
    #[inline]
    pub fn derivative(&self, t: f64, z: &State) -> State {
        // The paper's count inlined into the caller (as the model was before it took any
        // count), the others through one dispatch.
        match self.body.n_limbs() {
            3 => self.derivative_n::<3>(t, z),
            n => self.derivative_dispatched(n, t, z),
        }
    }

    #[inline(never)]
    fn derivative_dispatched(&self, n: usize, t: f64, z: &State) -> State {
        with_limb_count!(n, N => self.derivative_n::<N>(t, z))
    }

    /// [`Dynamics::derivative`] for `N` limbs.
    #[inline(always)]
    fn derivative_n<const N: usize>(&self, t: f64, z: &State) -> State {
        self.derivative_in(&self.frame_at::<N>(t), t, z, &Plain)
    }

    /// [`Dynamics::derivative`] over any [`Scalar`].
    #[inline(always)]
    pub fn derivative_of<S: Scalar>(&self, t: S, z: &[S; STATE_DIM]) -> [S; STATE_DIM] {
        with_limb_count!(self.body.n_limbs(), N => {
            self.derivative_in(&limb_frame_of::<S, N>(&self.body, self.gait, t), t, z, &Plain)
        })
    }

    #[inline(always)]
    fn derivative_in<S: Scalar, const N: usize, P: Perturb<S>>(
        &self,
        frame: &LimbFrame<S, N>,
        t: S,
        z: &[S; STATE_DIM],
        params: &P,
    ) -> [S; STATE_DIM] {
        let (friction, _, geometry) = self.forces_in(frame, z, params);
        let mut force = [S::cst(0.0); 2];
        let mut torque = S::cst(0.0);
        for i in 0..N {
            let (d, f) = (geometry.offset[i], friction[i]);
            force[0] = force[0] + f[0];
            force[1] = force[1] + f[1];
            torque = torque + (d[0] * f[1] - d[1] * f[0]);
        }
        if let Some(wind) = self.wind {
            let drag = params.drag(wind, t, [z[0], z[1]], [z[2], z[3]]);
            force[0] = force[0] + drag[0];
            force[1] = force[1] + drag[1];
        }
        if let Some(external) = self.external_force {
            force[0] = force[0] + external[0];
            force[1] = force[1] + external[1];
        }
        let force = params.force(force);
        let [ax, ay, alpha] =
            params.accelerations(force, torque, self.robot.mass, self.robot.inertia);
        [z[2], z[3], ax, ay, z[5], alpha]
    }

    /// `dz/dt`, its exact Jacobian `df/dz` (row-major) and `df/dt` (the gait makes the system
    /// non-autonomous) at time `t` [s], from one forward-mode dual-number evaluation.
    pub fn jacobian(&self, t: f64, z: &State) -> (State, Jacobian, State) {
        with_limb_count!(self.body.n_limbs(), N => self.jacobian_n::<N>(t, z))
    }

    /// [`Dynamics::jacobian`] for `N` limbs.
    fn jacobian_n<const N: usize>(&self, t: f64, z: &State) -> (State, Jacobian, State) {
        // Positions enter only through a wind gradient or a varying surface; without either,
        // 5 directions suffice.
        if self.positions_matter() {
            self.jacobian_seeded::<7, N>(
                t,
                z,
                [
                    Some(0),
                    Some(1),
                    Some(2),
                    Some(3),
                    Some(4),
                    Some(5),
                    Some(6),
                ],
            )
        } else {
            self.jacobian_seeded::<5, N>(
                t,
                z,
                [None, None, Some(0), Some(1), Some(2), Some(3), Some(4)],
            )
        }
    }

    /// `df/dp` [state rate units per parameter unit] at time `t` [s] in state `z` for each of
    /// `parameters` into `out` (one row of shape (6,) per parameter): the right-hand side over
    /// dual numbers seeded on the parameters, [`PARAMETER_CHUNK`] at a time.
    pub fn parameter_derivatives(
        &self,
        t: f64,
        z: &State,
        parameters: &[Parameter],
        out: &mut [State],
    ) {
        assert_eq!(parameters.len(), out.len(), "one row per parameter");
        with_limb_count!(self.body.n_limbs(), N => {
            for (chunk, rows) in parameters.chunks(PARAMETER_CHUNK).zip(out.chunks_mut(PARAMETER_CHUNK)) {
                self.seeded_pass::<PARAMETER_CHUNK, N>(t, z, &[], chunk, rows);
            }
        })
    }

    /// The variational equation's terms at time `t` [s] in state `z`: `df/dp` of `parameters`
    /// into `out` (as [`Dynamics::parameter_derivatives`]) and the Jacobian `df/dz` returned,
    /// the Jacobian from the same dual-number evaluation as the first [`PARAMETER_CHUNK`]
    /// parameters.
    pub fn sensitivity_terms_of(
        &self,
        t: f64,
        z: &State,
        parameters: &[Parameter],
        out: &mut [State],
    ) -> Jacobian {
        assert_eq!(parameters.len(), out.len(), "one row per parameter");
        let first = parameters.len().min(PARAMETER_CHUNK);
        let (head, tail) = out.split_at_mut(first);
        with_limb_count!(self.body.n_limbs(), N => {
            // Positions enter only through a wind gradient or a varying surface.
            let jac = if self.positions_matter() {
                self.seeded_pass::<{ STATE_DIM + PARAMETER_CHUNK }, N>(t, z, &[0, 1, 2, 3, 4, 5], &parameters[..first], head)
            } else {
                self.seeded_pass::<{ 4 + PARAMETER_CHUNK }, N>(t, z, &[2, 3, 4, 5], &parameters[..first], head)
            };
            for (chunk, rows) in parameters[first..].chunks(PARAMETER_CHUNK).zip(tail.chunks_mut(PARAMETER_CHUNK)) {
                self.seeded_pass::<PARAMETER_CHUNK, N>(t, z, &[], chunk, rows);
            }
            jac
        })
    }

    /// Whether the right-hand side depends on the position (a wind gradient or a surface
    /// whose friction varies).
    fn positions_matter(&self) -> bool {
        self.wind.is_some_and(|w| w.gradient != [0.0, 0.0])
            || self.surface.is_some_and(Surface::varies)
    }

    /// [`Dynamics::parameter_derivatives`] of at most [`PARAMETER_CHUNK`] parameters.
    /// One dual-number evaluation of the right-hand side seeded on the state components
    /// `states` (directions `0..states.len()`) and on the parameters of `chunk` (the
    /// directions after them): `df/dp` into `rows`, and the Jacobian returned (columns of the
    /// states not seeded zero).
    fn seeded_pass<const D: usize, const N: usize>(
        &self,
        t: f64,
        z: &State,
        states: &[usize],
        chunk: &[Parameter],
        rows: &mut [State],
    ) -> Jacobian {
        let ns = states.len();
        debug_assert!(ns + chunk.len() <= D);
        let robot = self.robot;
        let mut seeded = Seeded::<D>::new(&robot.mu, robot.friction_eps, robot.mass, robot.inertia);
        // The gains and offsets act on the limb angles: phi_i = offset_i + (1 + g_i) (the
        // gait's swing of limb i), and its rate (1 + g_i) phidot_i.
        let (phi, rate) = self.gait.angles_of::<f64, N>(t);
        let offsets = self.gait.offsets.array::<N>();
        let mut phi_d = phi.map(Dual::<D>::cst);
        let mut rate_d = rate.map(Dual::<D>::cst);
        for (j, p) in chunk.iter().enumerate() {
            let k = ns + j;
            match *p {
                Parameter::Mu => (0..N).for_each(|i| seeded.mu[i].d[k] = 1.0),
                Parameter::MuLimb(i) => seeded.mu[i].d[k] = 1.0,
                Parameter::FrictionEps => seeded.eps2.d[k] = 2.0 * robot.friction_eps,
                Parameter::Mass => {
                    seeded.weight.d[k] = 1.0 / robot.mass;
                    seeded.mass.d[k] = 1.0;
                }
                Parameter::Inertia => seeded.inertia.d[k] = 1.0,
                Parameter::ComOffsetX => seeded.com[0].d[k] = 1.0,
                Parameter::ComOffsetY => seeded.com[1].d[k] = 1.0,
                Parameter::Gain(i) => {
                    phi_d[i].d[k] = phi[i] - offsets[i];
                    rate_d[i].d[k] = rate[i];
                }
                Parameter::Offset(i) => phi_d[i].d[k] = 1.0,
                Parameter::ForceX => seeded.force[0].d[k] = 1.0,
                Parameter::ForceY => seeded.force[1].d[k] = 1.0,
                Parameter::CdArea => seeded.cd_area.d[k] = 1.0,
            }
        }
        let frame = LimbFrame::new(&self.body, phi_d, rate_d);
        let mut zd = z.map(Dual::cst);
        for (d, &k) in states.iter().enumerate() {
            zd[k] = Dual::variable(z[k], d);
        }
        let f = self.derivative_in(&frame, Dual::cst(t), &zd, &seeded);
        for (j, row) in rows.iter_mut().enumerate() {
            *row = std::array::from_fn(|i| f[i].d[ns + j]);
        }
        let mut jac = [[0.0; STATE_DIM]; STATE_DIM];
        for (d, &k) in states.iter().enumerate() {
            for i in 0..STATE_DIM {
                jac[i][k] = f[i].d[d];
            }
        }
        jac
    }

    /// `seed[k]`: the dual direction of state `k` (`k = 6`: of `t`), `None` for a constant.
    #[inline(always)]
    fn jacobian_seeded<const D: usize, const N: usize>(
        &self,
        t: f64,
        z: &State,
        seed: [Option<usize>; STATE_DIM + 1],
    ) -> (State, Jacobian, State) {
        let var = |v: f64, k: usize| seed[k].map_or(Dual::cst(v), |d| Dual::<D>::variable(v, d));
        let zd: [Dual<D>; STATE_DIM] = std::array::from_fn(|k| var(z[k], k));
        let td = var(t, STATE_DIM);
        let frame = limb_frame_of::<_, N>(&self.body, self.gait, td);
        let f = self.derivative_in(&frame, td, &zd, &Plain);
        let mut value = [0.0; STATE_DIM];
        let mut jac = [[0.0; STATE_DIM]; STATE_DIM];
        let mut dfdt = [0.0; STATE_DIM];
        for i in 0..STATE_DIM {
            value[i] = f[i].v;
            for k in 0..STATE_DIM {
                if let Some(d) = seed[k] {
                    jac[i][k] = f[i].d[d];
                }
            }
            dfdt[i] = seed[STATE_DIM].map_or(0.0, |d| f[i].d[d]);
        }
        (value, jac, dfdt)
    }
}

/// Friction forces `F_i` [N], shape (N, 2), and the normal forces ([`support_of`]) on feet
/// with `geometry` in state `z`: each foot's coefficient is `surface`'s at its world position,
/// or `robot.mu[i]` without a surface. A lifted foot carries no friction. `robot` and `body`
/// must have `N` limbs (checked in debug builds; [`Dynamics::new`] checks its own once).
#[inline(always)]
pub fn forces_on<S: Scalar, const N: usize>(
    robot: &Robot,
    body: &Body,
    surface: Option<&Surface>,
    geometry: &ContactsOf<S, N>,
    z: &[S; STATE_DIM],
) -> ([[S; 2]; N], Support<S, N>) {
    forces_with(robot, body, surface, geometry, z, &Plain)
}

/// [`forces_on`] with the friction parameters (and the weight) as `params` applies them.
#[inline(always)]
fn forces_with<S: Scalar, const N: usize, P: Perturb<S>>(
    robot: &Robot,
    body: &Body,
    surface: Option<&Surface>,
    geometry: &ContactsOf<S, N>,
    z: &[S; STATE_DIM],
    params: &P,
) -> ([[S; 2]; N], Support<S, N>) {
    let support = support_of(body.weight, body.stiffness.array::<N>(), &geometry.offset);
    let normal = support.normal;
    let mu = robot.mu.array::<N>();
    let eps2 = robot.friction_eps * robot.friction_eps;
    let mut friction = [[S::cst(0.0); 2]; N];
    for i in 0..N {
        let rv = geometry.relative_velocity[i];
        let v = [z[2] + rv[0], z[3] + rv[1]];
        let load = match surface {
            Some(surface) => {
                let d = geometry.offset[i];
                params
                    .surface_load(normal[i] * surface.coefficient_of(i, [z[0] + d[0], z[1] + d[1]]))
            }
            None => params.load(i, normal[i], mu[i]),
        };
        let k = -load / params.slip_norm2(v[0] * v[0] + v[1] * v[1], eps2).sqrt();
        friction[i] = [k * v[0], k * v[1]];
    }
    (friction, support)
}

#[inline(always)]
fn shifted(origin: [f64; 2], d: [f64; 2]) -> [f64; 2] {
    [origin[0] + d[0], origin[1] + d[1]]
}

/// The contact points of `geometry` in the world frame [m], shape (N, 2), in state `z`.
#[inline]
pub fn world_contacts(z: &State, geometry: &Contacts) -> Limbs<[f64; 2]> {
    geometry.offset.map(|d| shifted([z[0], z[1]], d))
}

/// The robot at one instant, world frame (SI units): what the equations of motion see.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    /// Contact points `r_i` [m], shape (N, 2).
    pub contacts: Limbs<[f64; 2]>,
    /// Contact-point velocities `dr_i/dt` (each foot's slip) [m/s], shape (N, 2).
    pub contact_velocities: Limbs<[f64; 2]>,
    /// Hinge positions [m], shape (N, 2).
    pub hinges: Limbs<[f64; 2]>,
    /// Limb angles `phi_i` [rad], shape (N,).
    pub limb_angles: Limbs<f64>,
    /// Limb rates `dphi_i/dt` [rad/s], shape (N,).
    pub limb_rates: Limbs<f64>,
    /// Normal forces `N_i` [N], shape (N,).
    pub normal_forces: Limbs<f64>,
    /// Friction forces `F_i` [N], shape (N, 2).
    pub friction: Limbs<[f64; 2]>,
    /// Drag on the body [N], shape (2,); zero without wind.
    pub wind_force: [f64; 2],
    /// Wind velocity at the centre of mass [m/s], shape (2,); zero without wind.
    pub wind_velocity: [f64; 2],
}

impl Snapshot {
    /// The snapshot of limbs at angles `phi` [rad] with rates `rate` [rad/s] (each shape (N,);
    /// measured or commanded rather than a gait's) at time `t` [s] in state `z`.
    pub fn of_limbs(
        robot: &Robot,
        wind: Option<&Wind>,
        surface: Option<&Surface>,
        t: f64,
        z: &State,
        (phi, rate): (Limbs<f64>, Limbs<f64>),
    ) -> Self {
        let body = Body::of(robot);
        assert!(
            phi.len() == body.n_limbs() && rate.len() == body.n_limbs(),
            "one limb angle and rate per limb"
        );
        let (geometry, forces) = with_limb_count!(body.n_limbs(), N => {
            let frame = LimbFrame::new(&body, *phi.array::<N>(), *rate.array::<N>());
            let geometry = contacts_in(&body, &frame, z[4], z[5]);
            let (friction, support) = forces_on(robot, &body, surface, &geometry, z);
            (Contacts::from(geometry), (Limbs::from(friction), Limbs::from(support.normal)))
        });
        Self::assemble(&body, wind, t, z, &geometry, (phi, rate), forces)
    }

    fn assemble(
        body: &Body,
        wind: Option<&Wind>,
        t: f64,
        z: &State,
        geometry: &Contacts,
        (limb_angles, limb_rates): (Limbs<f64>, Limbs<f64>),
        (friction, normal_forces): (Limbs<[f64; 2]>, Limbs<f64>),
    ) -> Self {
        let (p, v) = ([z[0], z[1]], [z[2], z[3]]);
        let hinges = hinge_offsets(body, z[4]).map(|h| shifted(p, h));
        let (wind_force, wind_velocity) = wind.map_or(([0.0; 2], [0.0; 2]), |w| {
            (w.force_of(t, p, v), w.velocity_at(t, p))
        });
        Self {
            contacts: world_contacts(z, geometry),
            contact_velocities: geometry.relative_velocity.map(|d| shifted(v, d)),
            hinges,
            limb_angles,
            limb_rates,
            normal_forces,
            friction,
            wind_force,
            wind_velocity,
        }
    }
}

/// Parameters differentiated per dual-number evaluation of [`Dynamics::parameter_derivatives`].
pub const PARAMETER_CHUNK: usize = 4;

/// Error scale of the velocity components as a fraction of `friction_eps` [-]. A foot's friction
/// force turns over slip speeds of about `eps`, so a velocity known only to `rtol |v| >> eps`
/// leaves the force of a sticking foot undetermined: at rtol 1e-6 and eps 1e-10 the error
/// control accepted steps whose forces exceeded Coulomb's bound and sped the robot up to
/// 3.5 m/s. 0.03 is measured (0.1 and 0.3 still left errors of 1e-4 over three cycles below
/// eps 1e-7); it binds at the default eps only above 0.03 m/s and costs about 1 % more steps
/// there, while at eps 1e-9 and below it makes the implicit methods faster (their predictor
/// then starts Newton close enough to the friction law's narrow turn).
pub const SLIP_ERROR_FRACTION: f64 = 0.03;

impl crate::solver::OdeSystem<STATE_DIM> for Dynamics<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &State) -> State {
        self.derivative(t, y)
    }

    /// `vx`, `vy` [m/s] to [`SLIP_ERROR_FRACTION`] `eps`, `omega` [rad/s] to that over
    /// [`Robot::reach`] (a contact's slip speed moves by `|omega| |r_i - x|`); positions and
    /// the heading unbounded.
    fn error_scale_bound(&self) -> State {
        let v = SLIP_ERROR_FRACTION * self.robot.friction_eps;
        let inf = f64::INFINITY;
        [inf, inf, v, v, inf, v / self.robot.reach()]
    }
}

impl crate::solver::JacobianSystem<STATE_DIM> for Dynamics<'_> {
    #[inline]
    fn jacobian(&self, t: f64, y: &State) -> (State, Jacobian, State) {
        Dynamics::jacobian(self, t, y)
    }

    fn parameter_count(&self) -> usize {
        self.sensitivities.len()
    }

    fn sensitivity_terms(&self, t: f64, y: &State, dfdp: &mut [State]) -> Jacobian {
        self.sensitivity_terms_of(t, y, self.sensitivities, dfdp)
    }

    fn sensitivity_error_control(&self) -> bool {
        self.sensitivity_error_control
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Harmonic, Limbs};
    use std::f64::consts::PI;

    fn check_against_differences(d: &Dynamics, t: f64, z: &State) {
        let (f, jac, dfdt) = d.jacobian(t, z);
        assert_eq!(f, d.derivative(t, z), "value part equals the f64 path");
        let scale = f.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for k in 0..=STATE_DIM {
            // Central differences with a step relative to the variable's size.
            let base = if k < STATE_DIM { z[k] } else { t };
            let h = 1e-7 * (1.0 + base.abs());
            let eval = |delta: f64| {
                let mut zz = *z;
                let mut tt = t;
                if k < STATE_DIM {
                    zz[k] += delta;
                } else {
                    tt += delta;
                }
                d.derivative(tt, &zz)
            };
            let (fp, fm) = (eval(h), eval(-h));
            for i in 0..STATE_DIM {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let exact = if k < STATE_DIM { jac[i][k] } else { dfdt[i] };
                let tol = 1e-6 * (scale + exact.abs() + fd.abs());
                assert!(
                    (exact - fd).abs() < tol,
                    "d f{i} / d var{k}: dual {exact} vs difference {fd}"
                );
            }
        }
    }

    /// An off-centre robot with a gentle friction law, a gait of three phases and a wind with a
    /// gradient and gusts: every term of the equations in play.
    fn everything() -> (Robot, Gait, Wind) {
        let robot = Robot {
            friction_eps: 1e-2,
            com_offset: [0.004, -0.003],
            ..Robot::default()
        };
        let mut gait = Gait::new([0.2, 0.5, -0.5], 1.0);
        gait.phases = [0.0, 0.4, 1.1].into();
        let mut wind = Wind::uniform(3.0, 0.7);
        wind.gradient = [0.5, -0.2];
        wind.gust_times = vec![0.0, 1.0];
        wind.gust_velocity = vec![[0.0, 0.0], [1.0, -2.0]];
        (robot, gait, wind)
    }

    #[test]
    fn jacobian_matches_central_differences_while_slipping() {
        let (robot, gait, wind) = everything();
        let d = Dynamics::new(&robot, &gait, Some(&wind));
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
    }

    #[test]
    fn jacobian_matches_central_differences_for_five_limbs_and_with_lifted_feet() {
        let (_, _, wind) = everything();
        let mut robot = Robot {
            friction_eps: 1e-2,
            ..Robot::symmetric(5)
        };
        let mut gait = Gait::new([0.2, 0.5, -0.5, 0.3, -0.1], 1.0);
        gait.phases = [0.0, 0.4, 1.1, 2.0, 2.5].into();
        let z = [0.01, -0.02, 0.03, 0.01, 0.3, 0.5];
        let d = Dynamics::new(&robot, &gait, Some(&wind));
        assert!(d.support_at(0.37, &z).on_ground.iter().all(|&on| on));
        check_against_differences(&d, 0.37, &z);
        // Short limbs and the centre of mass towards limb 1: the far feet are off the ground
        // (the differences stay inside one active set); four feet and three feet left.
        robot.limb_lengths = Limbs::filled(5, 0.01);
        robot.support_stiffness = [1.0, 0.7, 1.3, 1.0, 0.9].into();
        let mut seen = [false; 6];
        for k in 0..20 {
            robot.com_offset = [0.03 + 0.001 * k as f64, 0.002];
            let d = Dynamics::new(&robot, &gait, Some(&wind));
            let support = d.support_at(0.37, &z);
            if support.tipped {
                continue;
            }
            seen[support.on_ground.iter().filter(|&&on| on).count()] = true;
            check_against_differences(&d, 0.37, &z);
        }
        assert!(seen[3] && seen[4], "{seen:?}");
    }

    /// The Jacobian at `(t, z)` against second-order one-sided differences taken towards
    /// `side` (+1 or -1) with steps up to `2 h`, which stay on one side of a nearby switch.
    fn check_one_sided(d: &Dynamics, t: f64, z: &State, side: f64, h: f64) -> Jacobian {
        let (f, jac, dfdt) = d.jacobian(t, z);
        let scale = f.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for k in 0..=STATE_DIM {
            let eval = |delta: f64| {
                let (mut zz, mut tt) = (*z, t);
                if k < STATE_DIM {
                    zz[k] += delta;
                } else {
                    tt += delta;
                }
                d.derivative(tt, &zz)
            };
            let (f1, f2) = (eval(side * h), eval(2.0 * side * h));
            for i in 0..STATE_DIM {
                let fd = side * (-3.0 * f[i] + 4.0 * f1[i] - f2[i]) / (2.0 * h);
                let exact = if k < STATE_DIM { jac[i][k] } else { dfdt[i] };
                let tol = 1e-5 * (scale + exact.abs() + fd.abs());
                assert!(
                    (exact - fd).abs() < tol,
                    "side {side}: d f{i} / d var{k}: dual {exact} vs difference {fd}"
                );
            }
        }
        jac
    }

    #[test]
    fn jacobian_either_side_of_a_lift_off_is_that_sides_smooth_branch() {
        // Five short limbs, the centre of mass towards limb 1: as the gait turns the limbs, a
        // far foot lifts off or lands at some time; bisect for it.
        let robot = Robot {
            friction_eps: 1e-2,
            limb_lengths: Limbs::filled(5, 0.02),
            com_offset: [0.04, 0.002],
            ..Robot::symmetric(5)
        };
        let mut gait = Gait::new([0.5, 0.5, -0.5, 0.4, -0.3], 1.0);
        gait.phases = [0.0, 0.4, 1.1, 2.0, 2.5].into();
        let z = [0.01, -0.02, 0.03, 0.01, 0.3, 0.5];
        let d = Dynamics::new(&robot, &gait, None);
        let feet = |t: f64| d.support_at(t, &z).on_ground;
        let (mut lo, mut hi) = (0.0, None);
        for j in 1..=200 {
            let t = j as f64 * 0.005;
            assert!(!d.support_at(t, &z).tipped, "tipped at t = {t}");
            if feet(t) != feet(0.0) {
                hi = Some(t);
                break;
            }
            lo = t;
        }
        let mut hi = hi.expect("a switch of the feet within one cycle");
        while hi - lo > 1e-13 {
            let mid = 0.5 * (lo + hi);
            if feet(mid) == feet(lo) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // Either side, 1e-4 s from the switch, one-sided differences of at most 2e-5 s (and the
        // same size in the state) stay inside that side's active set.
        let (before, after) = (lo - 1e-4, hi + 1e-4);
        assert_eq!(feet(before), feet(lo));
        assert_eq!(feet(after), feet(hi));
        let jac_before = check_one_sided(&d, before, &z, -1.0, 1e-5);
        let jac_after = check_one_sided(&d, after, &z, 1.0, 1e-5);
        // The forces are continuous across the switch (the switching foot carries nothing
        // there) while the Jacobian jumps: the two branches differ.
        let (fl, fh) = (d.derivative(lo, &z), d.derivative(hi, &z));
        for i in 0..STATE_DIM {
            assert!(
                (fl[i] - fh[i]).abs() < 1e-6 * (1.0 + fl[i].abs()),
                "f{i}: {fl:?} {fh:?}"
            );
        }
        let jump = (0..STATE_DIM)
            .flat_map(|i| (0..STATE_DIM).map(move |k| (i, k)))
            .fold(0.0f64, |m, (i, k)| {
                m.max((jac_before[i][k] - jac_after[i][k]).abs())
            });
        assert!(
            jump > 1e-3,
            "the Jacobian does not change across the switch ({jump})"
        );
    }

    #[test]
    fn the_sensitivity_pass_gives_the_jacobian_and_the_parameter_derivatives() {
        let (robot, gait, wind) = everything();
        let params = [
            Parameter::Mu,
            Parameter::Gain(1),
            Parameter::ForceX,
            Parameter::ComOffsetY,
            Parameter::CdArea,
            Parameter::Mass,
        ];
        let z = [0.01, -0.02, 0.03, 0.01, 0.3, 0.5];
        // With a wind gradient (positions seeded too) and without wind.
        for wind in [Some(&wind), None] {
            let d = Dynamics::new(&robot, &gait, wind);
            let mut rows = [[0.0; STATE_DIM]; 6];
            let jac = d.sensitivity_terms_of(0.37, &z, &params, &mut rows);
            let exact = d.jacobian(0.37, &z).1;
            for i in 0..STATE_DIM {
                for k in 0..STATE_DIM {
                    let tol = 1e-12 * (1.0 + exact[i][k].abs());
                    assert!((jac[i][k] - exact[i][k]).abs() <= tol, "{i} {k}");
                }
            }
            let mut alone = [[0.0; STATE_DIM]; 6];
            d.parameter_derivatives(0.37, &z, &params, &mut alone);
            assert_eq!(rows, alone);
        }
    }

    #[test]
    fn harmonics_add_to_the_angles_with_their_exact_rates() {
        let mut gait = Gait::new([0.3, 0.4, -0.2], 1.3);
        gait.harmonics = vec![
            Harmonic {
                limb: 1,
                order: 3,
                amplitude: 0.1,
                phase: 0.7,
            },
            Harmonic {
                limb: 1,
                order: 2,
                amplitude: -0.05,
                phase: 0.0,
            },
        ];
        gait.validate().unwrap();
        let w = 2.0 * PI * 1.3;
        let t = 0.41;
        let (phi, rate) = gait.angles(t);
        let expected =
            0.4 * (w * t).sin() + 0.1 * (3.0 * w * t + 0.7).sin() - 0.05 * (2.0 * w * t).sin();
        assert!((phi[1] - expected).abs() < 1e-15, "{} {expected}", phi[1]);
        assert_eq!(phi[0], 0.3 * (w * t).sin());
        let h = 1e-6;
        let numeric = (gait.angles(t + h).0[1] - gait.angles(t - h).0[1]) / (2.0 * h);
        assert!((rate[1] - numeric).abs() < 1e-7, "{} {numeric}", rate[1]);
        // The model's exact Jacobian (df/dt included) follows the harmonics too.
        let robot = Robot::default();
        let d = Dynamics::new(&robot, &gait, None);
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.003, 0.001, 0.3, 0.05]);
        // The servo's reach counts the harmonics.
        gait.harmonics[0].amplitude = 1.3;
        assert_eq!(gait.validate().unwrap_err().name, "amplitudes_deg[1]");
        gait.harmonics[0].amplitude = 0.1;
        gait.harmonics[0].limb = 3;
        assert_eq!(gait.validate().unwrap_err().name, "harmonics[0].limb");
    }

    #[test]
    fn jacobian_includes_the_slope_of_friction_across_a_boundary() {
        use crate::surface::{Surface, SurfaceKind};
        let robot = Robot {
            friction_eps: 1e-2,
            ..Robot::default()
        };
        let mut gait = Gait::new([0.2, 0.5, -0.5], 1.0);
        gait.phases = [0.0, 0.4, 1.1].into();
        // The boundary runs through the contact triangle, a few widths from the feet.
        let mut surface = Surface::new(SurfaceKind::Boundary {
            point: [0.02, 0.0],
            normal: [0.8, 0.6],
            mu_before: 0.33,
            mu_after: 0.88,
            width: 0.05,
        });
        surface.material = vec![1.0, 0.9, 1.1];
        let d = Dynamics::new(&robot, &gait, None).with_surface(Some(&surface));
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
        let grid = Surface::new(SurfaceKind::Grid {
            mu: vec![0.3, 0.9, 0.5, 0.6, 0.2, 0.8],
            nx: 3,
            ny: 2,
            extent: [-0.2, 0.2, -0.2, 0.2],
        });
        let d = Dynamics::new(&robot, &gait, None).with_surface(Some(&grid));
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
    }

    #[test]
    fn uniform_surface_gives_the_robots_forces_bit_for_bit() {
        use crate::surface::{Surface, SurfaceKind};
        let robot = Robot::default();
        let gait = Gait::new([0.17, 0.52, -0.52], 1.0);
        let surface = Surface::new(SurfaceKind::Uniform { mu: robot.mu[0] });
        let plain = Dynamics::new(&robot, &gait, None);
        let on = Dynamics::new(&robot, &gait, None).with_surface(Some(&surface));
        let z = [0.01, -0.02, 0.03, 0.01, 0.3, 0.5];
        assert_eq!(plain.derivative(0.37, &z), on.derivative(0.37, &z));
        assert_eq!(plain.jacobian(0.37, &z), on.jacobian(0.37, &z));
    }

    #[test]
    fn jacobian_matches_central_differences_near_sticking() {
        // Small slip speeds against eps: the steep part of the friction law.
        let robot = Robot {
            friction_eps: 1e-3,
            ..Robot::default()
        };
        let gait = Gait::new([0.17, 0.52, -0.52], 1.0);
        let d = Dynamics::new(&robot, &gait, None);
        check_against_differences(&d, 0.0, &[0.0, 0.0, 1e-4, -2e-4, 0.1, 1e-3]);
    }

    #[test]
    fn friction_opposes_slip_with_magnitude_mu_n() {
        let robot = Robot::default();
        let gait = Gait::new([0.0; 3], 1.0);
        let d = Dynamics::new(&robot, &gait, None);
        let z = [0.0, 0.0, 0.3, -0.4, 0.0, 0.0];
        let (f, n, _) = d.contact_forces(0.0, &z);
        for i in 0..3 {
            let mag = f[i][0].hypot(f[i][1]);
            assert!((mag - robot.mu[i] * n[i]).abs() < 1e-6 * mag);
            assert!(f[i][0] * z[2] + f[i][1] * z[3] < 0.0);
        }
    }

    #[test]
    fn a_snapshot_holds_the_forces_of_the_equations_of_motion() {
        let (robot, gait, wind) = everything();
        let d = Dynamics::new(&robot, &gait, Some(&wind));
        let (t, z) = (0.37, [0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
        let s = d.snapshot(t, &z);
        let (friction, normal, _) = d.contact_forces(t, &z);
        assert_eq!((s.friction, s.normal_forces), (friction, normal));
        // Newton's second law with the snapshot's forces gives the derivative.
        let f = d.derivative(t, &z);
        let mut force = s.wind_force;
        let mut torque = 0.0;
        for i in 0..3 {
            let r = [s.contacts[i][0] - z[0], s.contacts[i][1] - z[1]];
            force[0] += s.friction[i][0];
            force[1] += s.friction[i][1];
            torque += r[0] * s.friction[i][1] - r[1] * s.friction[i][0];
        }
        assert!((force[0] / robot.mass - f[2]).abs() < 1e-12);
        assert!((force[1] / robot.mass - f[3]).abs() < 1e-12);
        assert!((torque / robot.inertia - f[5]).abs() < 1e-9);
        assert_eq!(s.wind_velocity, wind.velocity_at(t, [z[0], z[1]]));
        // The same limb angles given directly give the same snapshot.
        let given = Snapshot::of_limbs(&robot, Some(&wind), None, t, &z, gait.angles(t));
        assert_eq!(given, s);
    }
}

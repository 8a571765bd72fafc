//! The model linearized at a state at rest (docs/model.md §8): contacts
//! closed and sticking, anchors held, `x = (δq, δq̇)`.
//!
//! `M δq̈ + D δq̇ + K δq = B_q u`, so `ẋ = A x + B u` with
//! `A = [[0, I], [−M⁻¹K, −M⁻¹D]]`, `B = [[0], [M⁻¹B_q]]`; outputs
//! `y = C x + D_y u` are deviations of the channels of `CHANNELS` from their
//! values at the linearization point.
//!
//! `K`, `D` and `B_q` are central finite differences of `Q − b` (the
//! closed-sticking law is smooth); `M` is exact. `C` and `D_y` are written
//! out from the kinematics (tested against finite differences of the
//! nonlinear outputs); the acceleration rows are rows of `A` and `B`.

use super::NX;
use crate::coords::{Axle, NQ, NU, THETA_F, X_F, Y_F};
use crate::model::{ContactLaw, DynamicsError, Kinematics, Model};
use crate::outputs::Channel;
use crate::state::{Input, State};
use nalgebra::{SMatrix, SVector};

/// Number of linear output channels.
pub const NY: usize = 19;

/// Rows of `C` (and `y`) that are channels of `Outputs::CHANNELS`, by index
/// into that table; the one row after them is `heave` (`y_f`). The
/// linearized model has no time, step, sliding flags or energy channels.
pub const OUTPUT_ROWS: [usize; NY - 1] = {
    let names = [
        "speed",
        "accel_x",
        "accel_y",
        "pitch_accel",
        "pitch_rate",
        "wheel_speed_F",
        "wheel_speed_R",
        "wheel_surface_speed_F",
        "wheel_surface_speed_R",
        "psi_F",
        "psi_R",
        "travel_F",
        "travel_R",
        "normal_force_F",
        "normal_force_R",
        "long_force_F",
        "long_force_R",
        "pitch",
    ];
    let mut rows = [0; NY - 1];
    let mut i = 0;
    while i < NY - 1 {
        rows[i] = crate::outputs::channel_index_const(names[i]);
        i += 1;
    }
    rows
};

/// The last row of `C`: frame heave `y_f` [m].
pub const HEAVE: Channel = Channel {
    name: "heave",
    unit: "m",
};

/// Output channels of the linear model, in the row order of `C`: the
/// channels of `OUTPUT_ROWS`, then `HEAVE`.
pub const CHANNELS: [Channel; NY] = {
    let mut out = [HEAVE; NY];
    let mut i = 0;
    while i < NY - 1 {
        out[i] = crate::outputs::Outputs::CHANNELS[OUTPUT_ROWS[i]];
        i += 1;
    }
    out
};

/// Row of a channel in `C` (and `y`), by name.
pub fn channel_index(name: &str) -> Option<usize> {
    CHANNELS.iter().position(|c| c.name == name)
}

/// Why a linearization failed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LinearizeError {
    /// The linearization point is not at rest (`q̇ ≠ 0`, index given).
    NotAtRest(usize),
    /// The linearization point has a non-finite entry (index in `(q, q̇, s)`).
    NonFinite(usize),
    /// The model could not be evaluated there.
    Dynamics(DynamicsError),
    /// A finite-difference derivative came out non-finite.
    NonFiniteDerivative,
    /// No static equilibrium to linearize at.
    NoEquilibrium(crate::EquilibriumError),
}

impl core::fmt::Display for LinearizeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LinearizeError::NotAtRest(i) => {
                write!(f, "linearization point must be at rest (qd[{i}] != 0)")
            }
            LinearizeError::NonFinite(i) => {
                write!(f, "linearization point entry {i} is not finite")
            }
            LinearizeError::Dynamics(e) => write!(f, "cannot evaluate the model: {e}"),
            LinearizeError::NonFiniteDerivative => f.write_str("a derivative is not finite"),
            LinearizeError::NoEquilibrium(e) => write!(f, "no static equilibrium: {e}"),
        }
    }
}

impl core::error::Error for LinearizeError {}

impl From<DynamicsError> for LinearizeError {
    fn from(e: DynamicsError) -> Self {
        LinearizeError::Dynamics(e)
    }
}

/// Per-axle constants of the output map, at the linearization point.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxleMap {
    /// `psi = sign (beta − theta_f − neutral)`.
    sign: f64,
    /// Link length [m].
    length: f64,
    /// `∂x_hub/∂theta_f` [m/rad] and `∂x_hub/∂beta` [m/rad].
    hub_x_pitch: f64,
    hub_x_link: f64,
}

/// The linear output map `y = C x + D_y u`, evaluated sparsely (a few
/// multiply-adds per channel, three dense rows for the accelerations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputMap {
    r0: f64,
    k_c: f64,
    c_c: f64,
    k_x: f64,
    c_x: f64,
    axles: [AxleMap; 2],
    /// Rows of `[A B]` for `(ẍ_f, ÿ_f, θ̈_f)`.
    accel_x: SMatrix<f64, 3, NX>,
    accel_u: SMatrix<f64, 3, NU>,
}

impl OutputMap {
    /// Tire radius the map was built with [m].
    pub fn r0(&self) -> f64 {
        self.r0
    }

    /// Output deviations `C x + D_y u`.
    #[inline]
    pub fn eval(&self, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> [f64; NY] {
        let acc = self.accel_x * x + self.accel_u * u;
        let z: [f64; NX + NU] = core::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] });
        self.eval_with_accelerations(&z, [acc[0], acc[1], acc[2]])
    }

    /// Rows of `[A B]` for `(ẍ_f, ÿ_f, θ̈_f)`.
    pub fn acceleration_rows(&self) -> (&SMatrix<f64, 3, NX>, &SMatrix<f64, 3, NU>) {
        (&self.accel_x, &self.accel_u)
    }

    /// Output deviations for `z = (x, u)` with the accelerations
    /// `(ẍ_f, ÿ_f, θ̈_f)` already known.
    #[inline]
    pub fn eval_with_accelerations(&self, z: &[f64; NX + NU], acc: [f64; 3]) -> [f64; NY] {
        let dq = |i: usize| z[i];
        let dv = |i: usize| z[NQ + i];
        let u = |i: usize| z[NX + i];
        let mut y = [0.0; NY];
        y[0] = dv(X_F);
        y[1] = acc[0];
        y[2] = acc[1];
        y[3] = acc[2];
        y[4] = dv(THETA_F);
        for axle in Axle::ALL {
            let k = axle.index();
            let m = &self.axles[k];
            let (w, t, h, l) = (
                axle.wheel(),
                axle.tire_angle(),
                axle.tire_height(),
                axle.link(),
            );
            y[5 + k] = -dv(w);
            y[7 + k] = -self.r0 * dv(w);
            let psi = m.sign * (dq(l) - dq(THETA_F));
            y[9 + k] = psi;
            y[11 + k] = psi * m.length;
            y[13 + k] = self.k_c * (u(2 + k) - dq(h)) + self.c_c * (u(4 + k) - dv(h));
            let tread = |d: &dyn Fn(usize) -> f64| {
                d(X_F) + m.hub_x_pitch * d(THETA_F) + m.hub_x_link * d(l) + self.r0 * d(t)
            };
            y[15 + k] = -(self.k_x * tread(&dq) + self.c_x * tread(&dv));
        }
        y[17] = dq(THETA_F);
        y[18] = dq(Y_F);
        y
    }
}

/// The linearized model at one state at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization {
    /// The linearization point (absolute; at rest, anchors held).
    pub point: State,
    /// Channel values at the point with `u = 0` (absolute), `CHANNELS` order.
    pub y0: [f64; NY],
    /// Mass matrix `M` [kg, kg·m, kg·m²].
    pub mass: SMatrix<f64, NQ, NQ>,
    /// Damping `D = −∂(Q − b)/∂q̇`.
    pub damping: SMatrix<f64, NQ, NQ>,
    /// Stiffness `K = −∂(Q − b)/∂q`.
    pub stiffness: SMatrix<f64, NQ, NQ>,
    /// Input matrix of the second-order form `B_q = ∂Q/∂u`.
    pub input: SMatrix<f64, NQ, NU>,
    /// First-order system matrix `A` (22×22).
    pub a: SMatrix<f64, NX, NX>,
    /// First-order input matrix `B` (22×6).
    pub b: SMatrix<f64, NX, NU>,
    /// Output matrix `C` (19×22).
    pub c: SMatrix<f64, NY, NX>,
    /// Feedthrough `D_y` (19×6).
    pub d: SMatrix<f64, NY, NU>,
    /// The same output map, evaluated sparsely (what the plant uses).
    pub outputs: OutputMap,
    /// Energy of the nonlinear model at the point [J].
    pub energy0: crate::Energy,
    /// `∂V_gravity/∂q` at the point [N or N·m].
    pub gravity_gradient: [f64; NQ],
}

/// Step for the velocity derivatives [m/s or rad/s]: the velocity terms
/// are quadratic (exact under central differences) and the cubic bearing
/// law and `v|v|` drag contribute `O(h)` or less.
const H_VELOCITY: f64 = 1e-6;

impl Model {
    /// Linearize at the static equilibrium (`Model::static_equilibrium`).
    pub fn linearize_at_equilibrium(&self) -> Result<Linearization, LinearizeError> {
        let eq = self
            .static_equilibrium()
            .map_err(LinearizeError::NoEquilibrium)?;
        self.linearize(&eq.state)
    }

    /// Linearize at `point` (normally the static equilibrium): `q̇` must be 0.
    pub fn linearize(&self, point: &State) -> Result<Linearization, LinearizeError> {
        if let Some(i) = point.first_non_finite() {
            return Err(LinearizeError::NonFinite(i));
        }
        if let Some(i) = point.qd.iter().position(|v| *v != 0.0) {
            return Err(LinearizeError::NotAtRest(i));
        }
        let law = ContactLaw::ClosedSticking;
        let force = |state: &State, input: &Input| -> Result<[f64; NQ], DynamicsError> {
            Ok(self.evaluate(state, input, law)?.net_force)
        };
        let zero = Input::default();
        let eval = self.evaluate(point, &zero, law)?;
        let mass = eval.mass.full();
        let stiffness = self.stiffness(point);

        let mut damping = SMatrix::<f64, NQ, NQ>::zeros();
        for j in 0..NQ {
            let (mut sp, mut sm) = (*point, *point);
            sp.qd[j] += H_VELOCITY;
            sm.qd[j] -= H_VELOCITY;
            let (fp, fm) = (force(&sp, &zero)?, force(&sm, &zero)?);
            for i in 0..NQ {
                damping[(i, j)] = -(fp[i] - fm[i]) / (2.0 * H_VELOCITY);
            }
        }
        // Q is affine in u under the closed-sticking law.
        let mut input = SMatrix::<f64, NQ, NU>::zeros();
        for j in 0..NU {
            let h = if j < 2 { 1.0 } else { 1e-3 };
            let (mut up, mut um) = ([0.0; NU], [0.0; NU]);
            up[j] = h;
            um[j] = -h;
            let fp = force(point, &Input::from_array(up))?;
            let fm = force(point, &Input::from_array(um))?;
            for i in 0..NQ {
                input[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        if stiffness
            .iter()
            .chain(damping.iter())
            .chain(input.iter())
            .any(|v| !v.is_finite())
        {
            return Err(LinearizeError::NonFiniteDerivative);
        }

        let chol = mass.cholesky().ok_or(DynamicsError::SingularMassMatrix)?;
        let minv_k = chol.solve(&stiffness);
        let minv_d = chol.solve(&damping);
        let minv_b = chol.solve(&input);
        let mut a = SMatrix::<f64, NX, NX>::zeros();
        let mut b = SMatrix::<f64, NX, NU>::zeros();
        for i in 0..NQ {
            a[(i, NQ + i)] = 1.0;
        }
        a.fixed_view_mut::<NQ, NQ>(NQ, 0).copy_from(&(-minv_k));
        a.fixed_view_mut::<NQ, NQ>(NQ, NQ).copy_from(&(-minv_d));
        b.fixed_view_mut::<NQ, NU>(NQ, 0).copy_from(&minv_b);

        let p = self.params();
        let kin = Kinematics::new(self, &point.q, &point.qd);
        let axle_map = |axle: Axle| {
            let k = kin.axle(axle);
            AxleMap {
                sign: axle.compression_sign(),
                length: self.axle(axle).length,
                hub_x_pitch: k.p[0],
                hub_x_link: self.axle(axle).length * k.n[0],
            }
        };
        let mut accel_x = SMatrix::<f64, 3, NX>::zeros();
        let mut accel_u = SMatrix::<f64, 3, NU>::zeros();
        for (r, coord) in [X_F, Y_F, THETA_F].into_iter().enumerate() {
            accel_x.set_row(r, &a.row(NQ + coord));
            accel_u.set_row(r, &b.row(NQ + coord));
        }
        let outputs = OutputMap {
            r0: p.r0,
            k_c: p.k_c,
            c_c: p.c_c,
            k_x: p.k_x,
            c_x: p.c_x,
            axles: [axle_map(Axle::Front), axle_map(Axle::Rear)],
            accel_x,
            accel_u,
        };
        // C and D_y column by column from the sparse map.
        let mut c = SMatrix::<f64, NY, NX>::zeros();
        let mut d = SMatrix::<f64, NY, NU>::zeros();
        for j in 0..NX {
            let y = outputs.eval(
                &SVector::from_fn(|i, _| (i == j) as u8 as f64),
                &SVector::zeros(),
            );
            c.set_column(j, &SVector::from(y));
        }
        for j in 0..NU {
            let y = outputs.eval(
                &SVector::zeros(),
                &SVector::from_fn(|i, _| (i == j) as u8 as f64),
            );
            d.set_column(j, &SVector::from(y));
        }

        let unilateral = self.evaluate(point, &zero, ContactLaw::Unilateral)?;
        let energy0 = self.energy(point, &unilateral);
        let mut gravity_gradient = [0.0; NQ];
        for (j, g) in gravity_gradient.iter_mut().enumerate() {
            let h = 1e-6 * (1.0 + libm::fabs(point.q[j]));
            let (mut sp, mut sm) = (*point, *point);
            sp.q[j] += h;
            sm.q[j] -= h;
            let vp = self.energy(&sp, &self.evaluate(&sp, &zero, law)?).gravity;
            let vm = self.energy(&sm, &self.evaluate(&sm, &zero, law)?).gravity;
            *g = (vp - vm) / (2.0 * h);
        }
        let values = crate::Outputs::new(self, point, &unilateral, 0.0, 0).values(point);
        let y0: [f64; NY] = core::array::from_fn(|i| {
            if i < NY - 1 {
                values[OUTPUT_ROWS[i]]
            } else {
                point.q[Y_F]
            }
        });
        Ok(Linearization {
            point: *point,
            y0,
            mass,
            damping,
            stiffness,
            input,
            a,
            b,
            c,
            d,
            outputs,
            energy0,
            gravity_gradient,
        })
    }
}

impl Linearization {
    /// `x = (q − q₀, q̇)` of an absolute state (the anchors are not part of `x`).
    pub fn deviation(&self, state: &State) -> SVector<f64, NX> {
        SVector::from_fn(|i, _| {
            if i < NQ {
                state.q[i] - self.point.q[i]
            } else {
                state.qd[i - NQ]
            }
        })
    }

    /// The absolute state of a deviation `x` (anchors at the point's).
    pub fn absolute(&self, x: &SVector<f64, NX>) -> State {
        State {
            q: core::array::from_fn(|i| self.point.q[i] + x[i]),
            qd: core::array::from_fn(|i| x[NQ + i]),
            s: self.point.s,
        }
    }

    /// The rolling direction in `q`: `x_f` by 1 m, every wheel and tire
    /// angle by `−1/r0` (costs no energy with the anchors held).
    pub fn rolling_direction(r0: f64) -> [f64; NQ] {
        let mut v = [0.0; NQ];
        v[X_F] = 1.0;
        for axle in Axle::ALL {
            v[axle.wheel()] = -1.0 / r0;
            v[axle.tire_angle()] = -1.0 / r0;
        }
        v
    }

    /// Horizontal distance between the front and rear hubs at the point [m].
    pub fn wheelbase(&self, model: &Model) -> f64 {
        let (x, _) = model.tire_x(&self.point);
        x[0] - x[1]
    }
}

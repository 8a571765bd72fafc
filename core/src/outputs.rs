//! The output channels a HIL client expects each step (docs/model.md "Inputs and
//! outputs"), with names and units in one table.

use crate::coords::{Axle, NQ, THETA_F, X_F, Y_F};
use crate::model::{Energy, Evaluation, Model};
use crate::real::Real;
use crate::state::State;

/// Outputs of one step. Per-axle arrays are `[front, rear]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Outputs {
    /// Simulated time [s].
    pub time: Real,
    /// Steps taken since the start.
    pub step: u64,
    /// Forward speed `ẋ_f` [m/s].
    pub speed: Real,
    /// Frame accelerations `(ẍ_f, ÿ_f)` [m/s²].
    pub accel: [Real; 2],
    /// Frame pitch acceleration `θ̈_f` [rad/s²].
    pub pitch_accel: Real,
    /// Frame pitch rate `θ̇_f` [rad/s].
    pub pitch_rate: Real,
    /// Wheel speed `−θ̇_wk` [rad/s], positive forward.
    pub wheel_speed: [Real; 2],
    /// Wheel surface speed `−r0 θ̇_wk` [m/s].
    pub wheel_surface_speed: [Real; 2],
    /// Suspension compression angle `psi_k` [rad], positive in bump.
    pub suspension_angle: [Real; 2],
    /// Suspension travel at the hub `psi_k l_k` [m].
    pub suspension_travel: [Real; 2],
    /// Tire normal force `F_n,k` [N].
    pub normal_force: [Real; 2],
    /// Tire longitudinal force `F_x,k` [N], +x.
    pub longitudinal_force: [Real; 2],
    /// Tire on the friction limit.
    pub sliding: [bool; 2],
    /// Mechanical energy [J].
    pub energy: Energy,
}

/// Name and unit of one output channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel {
    /// Column name.
    pub name: &'static str,
    /// SI unit (`1` for flags and counts).
    pub unit: &'static str,
}

const fn ch(name: &'static str, unit: &'static str) -> Channel {
    Channel { name, unit }
}

/// Index of `name` in `Outputs::CHANNELS`, at compile time (a name that is
/// not there fails the build).
pub(crate) const fn channel_index_const(name: &str) -> usize {
    let mut i = 0;
    while i < N_CHANNELS {
        let a = Outputs::CHANNELS[i].name.as_bytes();
        let b = name.as_bytes();
        if a.len() == b.len() {
            let mut j = 0;
            while j < a.len() && a[j] == b[j] {
                j += 1;
            }
            if j == a.len() {
                return i;
            }
        }
        i += 1;
    }
    panic!("no such output channel")
}

/// Number of output channels.
pub const N_CHANNELS: usize = 26;

impl Outputs {
    /// Every channel, in the order of `Outputs::values`.
    pub const CHANNELS: [Channel; N_CHANNELS] = [
        ch("time", "s"),
        ch("step", "1"),
        ch("speed", "m/s"),
        ch("accel_x", "m/s^2"),
        ch("accel_y", "m/s^2"),
        ch("pitch_accel", "rad/s^2"),
        ch("pitch_rate", "rad/s"),
        ch("wheel_speed_F", "rad/s"),
        ch("wheel_speed_R", "rad/s"),
        ch("wheel_surface_speed_F", "m/s"),
        ch("wheel_surface_speed_R", "m/s"),
        ch("psi_F", "rad"),
        ch("psi_R", "rad"),
        ch("travel_F", "m"),
        ch("travel_R", "m"),
        ch("normal_force_F", "N"),
        ch("normal_force_R", "N"),
        ch("long_force_F", "N"),
        ch("long_force_R", "N"),
        ch("sliding_F", "1"),
        ch("sliding_R", "1"),
        ch("energy_kinetic", "J"),
        ch("energy_gravity", "J"),
        ch("energy_elastic", "J"),
        ch("energy_total", "J"),
        ch("pitch", "rad"),
    ];

    /// Index of the channel `name` in `CHANNELS`.
    pub fn channel_index(name: &str) -> Option<usize> {
        Outputs::CHANNELS.iter().position(|c| c.name == name)
    }

    /// Every channel as a number (flags as 0/1), in `CHANNELS` order.
    pub fn values(&self, state: &State) -> [Real; N_CHANNELS] {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        [
            self.time,
            self.step as Real,
            self.speed,
            self.accel[0],
            self.accel[1],
            self.pitch_accel,
            self.pitch_rate,
            self.wheel_speed[0],
            self.wheel_speed[1],
            self.wheel_surface_speed[0],
            self.wheel_surface_speed[1],
            self.suspension_angle[0],
            self.suspension_angle[1],
            self.suspension_travel[0],
            self.suspension_travel[1],
            self.normal_force[0],
            self.normal_force[1],
            self.longitudinal_force[0],
            self.longitudinal_force[1],
            flag(self.sliding[0]),
            flag(self.sliding[1]),
            self.energy.kinetic,
            self.energy.gravity,
            self.energy.elastic,
            self.energy.total(),
            state.q[THETA_F],
        ]
    }

    /// Outputs of an evaluated state at `time` after `step` steps.
    #[inline]
    pub fn new(model: &Model, state: &State, eval: &Evaluation, time: Real, step: u64) -> Outputs {
        let r0 = model.params().r0;
        let qd: &[Real; NQ] = &state.qd;
        let (f, r) = (Axle::Front, Axle::Rear);
        let psi = [eval.kin.axle(f).psi, eval.kin.axle(r).psi];
        let [cf, cr] = &eval.contacts;
        Outputs {
            time,
            step,
            speed: qd[X_F],
            accel: [eval.qdd[X_F], eval.qdd[Y_F]],
            pitch_accel: eval.qdd[THETA_F],
            pitch_rate: qd[THETA_F],
            wheel_speed: [-qd[f.wheel()], -qd[r.wheel()]],
            wheel_surface_speed: [-r0 * qd[f.wheel()], -r0 * qd[r.wheel()]],
            suspension_angle: psi,
            suspension_travel: [psi[0] * model.axle(f).length, psi[1] * model.axle(r).length],
            normal_force: [cf.normal_force, cr.normal_force],
            longitudinal_force: [cf.longitudinal_force, cr.longitudinal_force],
            sliding: [cf.is_sliding(), cr.is_sliding()],
            energy: model.energy(state, eval),
        }
    }
}

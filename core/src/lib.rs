//! # halfcar-core
//!
//! The pitch-plane model of a formula-student car (`docs/model.md`): eleven
//! generalized coordinates, seven rigid bodies, suspension with bump stops,
//! rigid-ring tires with stick/slide contact, drive torque, bearing friction,
//! drag, wings and road input, and what one does with it: fixed-step
//! simulation, static equilibrium and stability.
//!
//! Design, in the manner of smoltcp and MuJoCo:
//! - `no_std`, no `alloc`: every value lives on the caller's stack or in the
//!   caller's structs. No clock, no I/O: the caller owns time and memory.
//! - A constant [`Model`] is built once from validated [`Params`]; every
//!   evaluation is a pure function of `(state, input)` on it.
//! - [`Simulator::step`] never allocates and never panics; on error it leaves
//!   the state as it was and says why.
//!
//! ```
//! use halfcar_core::{equilibrium, Input, Model, Params, Plant, Simulator, StepConfig};
//! let model = Model::new(Params::default()).unwrap();
//! let eq = model.equilibrium(&equilibrium::initial_position(), &Default::default()).unwrap();
//! let mut sim = Simulator::new(model, StepConfig::default(), eq.state, Input::default()).unwrap();
//! for _ in 0..100 {
//!     sim.step(&Input::rear_torque(300.0)).unwrap();
//! }
//! assert!(sim.outputs().speed > 0.0);
//! ```
#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod bounds;
pub mod coords;
pub mod equilibrium;
pub mod events;
pub mod frf;
pub mod grip;
pub mod integrator;
pub mod linear;
pub mod modal;
pub mod model;
pub mod outputs;
pub mod params;
pub mod plant;
pub mod real;
pub mod record;
pub mod road;
pub mod signals;
pub mod simulator;
pub mod state;

pub use bounds::{OutOfBounds, StabilityHint, StateBounds};
pub use coords::{Axle, NQ, NS, NU, NZ};
pub use equilibrium::{Equilibrium, EquilibriumError, EquilibriumOptions, Stability};
pub use events::Events;
pub use grip::GripSource;
pub use integrator::Integrator;
pub use linear::{LinearPlant, Linearization, LinearizeError};
pub use model::{
    BodyPoints, Contact, ContactLaw, ContactRegime, DynamicsError, Energy, Evaluation,
    ForceElement, MassMatrix, Model,
};
pub use outputs::{Channel, Outputs, N_CHANNELS};
pub use params::{ParamError, Params};
pub use plant::{AnyPlant, PlantError, PlantKind};
pub use road::RoadSource;
pub use simulator::{Plant, Simulator, StepConfig, StepError, MAX_RUN_STEPS};
pub use state::{Input, InputError, InputErrorKind, InputLimits, State};

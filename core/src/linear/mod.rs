//! The linearized model (docs/model.md §8): matrices at the static
//! equilibrium, exact zero-order-hold discretization, and `LinearPlant`,
//! which runs behind the same `Plant` step API as the nonlinear `Simulator`.

pub mod dispatch;
pub mod expm;
pub mod linearize;
pub mod plant;

pub use dispatch::Isa;
pub use expm::{expm, zero_order_hold, ExpmError};
pub use linearize::{channel_index, Linearization, LinearizeError, OutputMap, CHANNELS, NY};
pub use plant::LinearPlant;

/// Number of linear states `x = (δq, δq̇)`.
pub const NX: usize = 2 * crate::coords::NQ;

//! Real actuators: allocation of the controller's `tau` to thrusters and joint motors within
//! their limits (`tau = A(xi) u`, `A = [B(xi), S^T]`), and the thrusters' first-order lag.
pub mod allocator;
pub mod bvls;
pub mod faults;
pub mod lag;
pub mod lexls;

pub use allocator::{Allocator, AllocatorData, Priority};
pub use bvls::{Bvls, BvlsInfo};
pub use faults::{apply_faults, FaultKind, ThrusterFault};
pub use lag::{ActuatorLag, CommandStage};

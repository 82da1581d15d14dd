//! One algorithm per file. Each expects the slices `xi` (nq) and `zeta` (nv) of api.md; the
//! Python layer checks their lengths and finiteness before calling in.
pub mod crba;
pub mod damping_derivative;
pub mod dynamics;
pub mod integrate;
pub mod jacobian;
pub mod kinematics;
pub mod rnea;

pub use crba::{composite_matrix, crba};
pub use damping_derivative::{damping_derivative, implicit_matrix};
pub use dynamics::{
    configuration_rate, factor_mass_matrix, forward_dynamics, forward_dynamics_in, inverse_dynamics,
    inverse_from_cholesky, kinetic_energy, solve_mass_matrix,
};
pub use integrate::{step, step_in, Integrator};
pub use jacobian::{actuation_matrix, frame_bias_acceleration, frame_jacobian, frame_pose, thruster_matrix};
pub use kinematics::{forward_kinematics, forward_velocity};
pub use rnea::{rnea, rnea_in, Terms};

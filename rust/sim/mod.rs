//! The native closed loop: task laws (eqs. 23–28), references, controller (eqs. 9–18) on
//! the estimate, and the perturbed plant (eq. 1), stepped without allocation. It mirrors
//! `uvms_osc.simulate` step for step (docs/design.md, "Task laws").
pub mod laws;
pub mod reference;
pub mod simulator;

pub use laws::{Law, LawState};
pub use reference::Reference;
pub use simulator::{
    check_counts, same_kinematics, ActuationData, ActuationModel, Recording, SimData, SimModel, SimState,
};

//! Task-priority operational space control (seed eqs. 3–18) on an estimated model.
pub mod eigen;
pub mod osc;
pub mod small;
pub mod task;

pub use osc::{
    blend_weight, form_projectors, Controller, ControllerData, Projectors, RankTransition,
    DEFAULT_RANK_THRESHOLD, DEFAULT_TRANSITION_WIDTH,
};
pub use task::{TaskColumns, TaskKind};

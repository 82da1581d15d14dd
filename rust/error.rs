//! One error type for the core. The pyo3 layer maps it to Python exceptions.
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A model description that cannot be built. `path` names the field, e.g. `links[3].inertia`.
    #[error("{path}: {msg}")]
    Model { path: String, msg: String },
    /// A frame, link or other name that the model does not have.
    #[error("unknown {kind} '{name}'")]
    UnknownName { kind: &'static str, name: String },
    /// A numerical failure (for example a mass matrix that is not positive definite).
    #[error("{0}")]
    Numerical(String),
    /// A bad argument: wrong length, non-finite entry.
    #[error("{0}")]
    Input(String),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn model(path: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Model { path: path.into(), msg: msg.into() }
    }
}

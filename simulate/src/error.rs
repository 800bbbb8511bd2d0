//! The simulator's error type, mapped to an exit code in `main`.

use std::fmt;

/// Everything that stops a simulation.
#[derive(Debug)]
pub enum SimError {
    /// A bad configuration key or value (the message names it and its file).
    Config(String),
    /// Reading or writing a trajectory failed.
    Trajectory(pucker_schema::SchemaError),
    /// The dynamics became unstable; the trajectory so far is kept.
    Unstable(String),
    /// A relaxation did not converge within its iteration limit.
    NotConverged(String),
}

impl SimError {
    /// Process exit code: 2 for configuration errors, 3 for files, 4 for unstable or unconverged runs.
    pub fn exit_code(&self) -> i32 {
        match self {
            SimError::Config(_) => 2,
            SimError::Trajectory(_) => 3,
            SimError::Unstable(_) | SimError::NotConverged(_) => 4,
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Config(m) => write!(f, "configuration: {m}"),
            SimError::Trajectory(e) => write!(f, "{e}"),
            SimError::Unstable(m) => write!(f, "unstable dynamics: {m}"),
            SimError::NotConverged(m) => write!(f, "relaxation did not converge: {m}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<pucker_schema::SchemaError> for SimError {
    fn from(e: pucker_schema::SchemaError) -> SimError {
        SimError::Trajectory(e)
    }
}

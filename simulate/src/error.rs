//! The simulator's error type, mapped to an exit code in `main` (README: 2 bad configuration,
//! 3 unreadable or unwritable file, 4 unstable dynamics or an unconverged relaxation).

/// Everything that stops a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A bad configuration key or value (the message names it and its file).
    #[error("configuration: {0}")]
    Config(String),
    /// Model parameters that make no sheet (odd L_N, ε of the wrong sign, …).
    #[error("configuration: {0}")]
    Model(#[from] pucker::ModelError),
    /// Reading or writing a trajectory failed.
    #[error("{0}")]
    Trajectory(#[from] pucker_schema::SchemaError),
    /// The dynamics became unstable; the trajectory so far is kept.
    #[error("unstable dynamics: {0}")]
    Unstable(String),
    /// A relaxation did not converge within its iteration limit.
    #[error("relaxation did not converge: {0}")]
    NotConverged(String),
}

impl SimError {
    /// Process exit code: 2 for configuration errors, 3 for files, 4 for unstable or unconverged runs.
    pub fn exit_code(&self) -> i32 {
        match self {
            SimError::Config(_) | SimError::Model(_) => 2,
            SimError::Trajectory(_) => 3,
            SimError::Unstable(_) | SimError::NotConverged(_) => 4,
        }
    }
}

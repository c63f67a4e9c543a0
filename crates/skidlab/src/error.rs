//! Failures and exit codes: 0 success, 1 runtime failure (divergence, I/O during a run),
//! 2 bad input (scenario, URDF, command-line values).

/// Why a command failed; `exit_code` maps it to the documented code.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// Bad input: the message names the file, field, value and what was expected.
    #[error("{0}")]
    Input(String),
    /// A runtime failure (divergence, I/O).
    #[error("{0}")]
    Runtime(String),
}

impl Failure {
    /// Process exit code: 2 for bad input, 1 for runtime failures.
    pub fn exit_code(&self) -> i32 {
        match self {
            Failure::Input(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
}

impl From<skidlab_scenario::ScenarioError> for Failure {
    fn from(e: skidlab_scenario::ScenarioError) -> Self {
        Failure::Input(e.to_string())
    }
}

impl From<skidlab_urdf::UrdfError> for Failure {
    fn from(e: skidlab_urdf::UrdfError) -> Self {
        match e {
            // A signal, not bad input: exit 1 as every interrupted command.
            skidlab_urdf::UrdfError::Interrupted { .. } => Failure::Runtime(format!("error: {e}")),
            _ => Failure::Input(format!("error: {e}")),
        }
    }
}

impl From<skidlab_physics::BuildError> for Failure {
    fn from(e: skidlab_physics::BuildError) -> Self {
        match e {
            // A vehicle that does not settle: found by simulating, exit 1 as a run's failure.
            skidlab_physics::BuildError::Settle(_) => Failure::Runtime(format!("error: {e}")),
            _ => Failure::Input(format!("error: {e}")),
        }
    }
}

/// A number as people read it in a message (`1e308`, not 309 digits): the one formatting of
/// numbers in messages, [`skidlab_core::num::short`].
pub use skidlab_core::num::short;

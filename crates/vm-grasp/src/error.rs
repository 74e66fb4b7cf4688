//! Errors of vm-grasp.

use std::path::PathBuf;

/// What can go wrong building or running a grasp controller.
#[derive(Debug, thiserror::Error)]
pub enum GraspError {
    /// The solver rejected something (names the item).
    #[error(transparent)]
    Core(#[from] vm_core::Error),
    /// The hand description lacks something.
    #[error("hand: {message}")]
    Hand {
        /// What is missing.
        message: String,
    },
    /// A grasp profile is invalid: names the file and the key.
    #[error("{}: {key}: {message}", file.display())]
    Profile {
        /// The profile file (or `<string>`).
        file: PathBuf,
        /// The dotted key, e.g. `object.radius`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// An object specification is invalid.
    #[error("object: {message}")]
    Object {
        /// What is wrong.
        message: String,
    },
}

/// Result type of vm-grasp.
pub type Result<T, E = GraspError> = std::result::Result<T, E>;

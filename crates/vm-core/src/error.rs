//! Errors of building, compiling and running a virtual-mechanism system.
//!
//! Every error names the item it is about (frame, joint, coordinate, component, file) so that a
//! user can find the mistake without a debugger.

use std::path::PathBuf;

/// Anything that can go wrong in vm-core. Run-time errors are limited to numerical failures
/// (a mass matrix that stops being positive definite, a non-finite state).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Two items of the same kind share a name within one mechanism or system.
    #[error("duplicate {kind} '{name}'")]
    Duplicate {
        /// "frame", "joint", "coordinate", "component".
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A reference to an item that does not exist.
    #[error("{referrer}: unknown {kind} '{name}'{hint}")]
    Unknown {
        /// The item that holds the reference (e.g. "coordinate 'tip_error'").
        referrer: String,
        /// "frame", "joint", "coordinate", "component".
        kind: &'static str,
        /// The name that was not found.
        name: String,
        /// A "; did you mean ..." suggestion, or empty.
        hint: String,
    },
    /// The frame graph of a mechanism is not a tree (a frame with two parents, a cycle, or a frame
    /// that is not connected to the root).
    #[error("mechanism '{mechanism}': {message}")]
    NotATree {
        /// Name of the mechanism.
        mechanism: String,
        /// What is wrong, naming the frame or joint.
        message: String,
    },
    /// Coordinates that depend on themselves.
    #[error("coordinate cycle through '{name}'")]
    CoordinateCycle {
        /// One coordinate on the cycle.
        name: String,
    },
    /// A value that is out of its valid range (negative stiffness, non-unit axis of zero length,
    /// slice index out of range, wrong coordinate length, ...).
    #[error("{item}: {message}")]
    Invalid {
        /// The item, e.g. "component 'tip spring'".
        item: String,
        /// What is wrong with it.
        message: String,
    },
    /// The mass matrix of the virtual mechanism is singular or not positive definite.
    #[error("singular mass matrix: {message}")]
    SingularMassMatrix {
        /// Names the degree of freedom (joint) at which the factorisation failed.
        message: String,
    },
    /// A state value (q, q̇, a force) became NaN or infinite.
    #[error("non-finite {what}")]
    NonFinite {
        /// What was not finite, e.g. "acceleration of joint 'rail'".
        what: String,
    },
    /// A URDF file or string could not be read or converted.
    #[error("URDF {source_name}: {message}")]
    Urdf {
        /// The file path or `<string>`.
        source_name: String,
        /// What went wrong, naming the link or joint where possible.
        message: String,
    },
    /// A `package://` URI that could not be resolved.
    #[error("cannot resolve '{uri}' (searched from {searched:?})")]
    Package {
        /// The URI.
        uri: String,
        /// The directory where the search started.
        searched: PathBuf,
    },
    /// A run-time handle that does not belong to this model, or has the wrong length.
    #[error("handle: {message}")]
    Handle {
        /// What is wrong.
        message: String,
    },
}

impl Error {
    pub(crate) fn invalid(item: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            item: item.into(),
            message: message.into(),
        }
    }

    /// An `Unknown` error with a "did you mean" hint chosen among `candidates`.
    pub(crate) fn unknown<'a>(
        referrer: impl Into<String>,
        kind: &'static str,
        name: &str,
        candidates: impl Iterator<Item = &'a str>,
    ) -> Self {
        let best = candidates
            .map(|c| (edit_distance(c, name), c))
            .filter(|(d, _)| *d <= 3.max(name.len() / 3))
            .min();
        let hint = best.map(|(_, c)| format!("; did you mean '{c}'?")).unwrap_or_default();
        Error::Unknown {
            referrer: referrer.into(),
            kind,
            name: name.to_owned(),
            hint,
        }
    }
}

/// Levenshtein distance, for "did you mean" hints (build time only).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb { prev } else { 1 + prev.min(cur).min(row[j]) };
            prev = cur;
        }
    }
    row[b.len()]
}

/// Result type of vm-core.
pub type Result<T, E = Error> = std::result::Result<T, E>;

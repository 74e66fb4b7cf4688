//! The daemon's one error type for its set-up and subcommands ([`Error`]), each variant with
//! the context that names what failed: the file, key, flag, channel or thread. `Display` gives
//! the messages `hand-daemon` prints (the same words as before there was a type).
//!
//! The bottom of the crate: it uses no other module. Lower-level parts have their own typed
//! errors where those read better and are wrapped here where a subcommand fails on them:
//! the run-time commands' `ros::commands::CommandError` and `runtime::Rejection` (their
//! `Display` is the verdict published on the command-result topic, part of the wire
//! interface), the recording's `schemas::CdrError` and `RecordingError` (with the reader's
//! private framing errors), `config::OutOfRange`, `sim_hand::InvalidParam`. No function of
//! hand-daemon or hand-ros returns `Result<_, String>`.

use std::path::{Path, PathBuf};

use hand_ros::RosError;

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The daemon configuration (`configs/daemon.toml`, the command-line overrides): the file
    /// it came from, if any, and a message that names the key (and its range).
    #[error("{}", in_file(file.as_deref(), message))]
    Config {
        /// The file, `None` for values from the command line or built in.
        file: Option<PathBuf>,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A grasp profile, its hand or its controller (vm-grasp's error names the file and key).
    #[error(transparent)]
    Grasp(#[from] vm_grasp::GraspError),
    /// The hand model (vm-core): a URDF, the simulated hand's obstacle.
    #[error(transparent)]
    Model(#[from] vm_core::Error),
    /// ROS 2: the `[ros2]` section or DDS itself.
    #[error(transparent)]
    Ros(#[from] RosError),
    /// The ROS 2 hand port asked for by a command-line flag (`--hand ros2`) failed to open.
    #[error("{flag}: {source}")]
    Port {
        /// The flag, e.g. `--hand ros2`.
        flag: &'static str,
        /// Why.
        source: RosError,
    },
    /// A recording: writing, reading or replaying it (the message names the file and the
    /// channel or attachment).
    #[error("{0}")]
    Recording(String),
    /// `--record`: the recording file cannot be created.
    #[error("--record {}: cannot create: {source}", path.display())]
    RecordCreate {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `--record`: a part of the recording cannot be written.
    #[error("--record {}: cannot write {what}: {source}", path.display())]
    RecordWrite {
        /// The file.
        path: PathBuf,
        /// Which part ("the header", "a schema", "a channel", an attachment's name, …).
        what: &'static str,
        /// Why.
        source: mcap::McapError,
    },
    /// `replay --verify`: the replay differs (the replay summary follows).
    #[error("replay differs: {0}")]
    ReplayDiffers(String),
    /// Shared memory (iceoryx2): the service named in the message.
    #[error("{0}")]
    Shm(String),
    /// Built without the `shm` feature.
    #[error("built without the shm feature")]
    NoShm,
    /// More state-record taps than a loop holds.
    #[error("at most {max} state-record taps")]
    TooManyTaps {
        /// [`crate::state_record::MAX_TAPS`].
        max: usize,
    },
    /// A thread could not be started.
    #[error("cannot start the {what} thread: {source}")]
    Spawn {
        /// Which ("control", "I/O", "command", "recorder").
        what: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// A thread panicked.
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
}

impl Error {
    /// [`Error::Config`] not from a file.
    pub fn config(message: impl Into<String>) -> Error {
        Error::Config {
            file: None,
            message: message.into(),
        }
    }

    /// A configuration error as found in `file`.
    pub fn in_config_file(self, file: &Path) -> Error {
        match self {
            Error::Config { file: None, message } => Error::Config {
                file: Some(file.to_owned()),
                message,
            },
            other => other,
        }
    }
}

fn in_file(file: Option<&Path>, message: &str) -> String {
    match file {
        Some(f) => format!("{}: {message}", f.display()),
        None => message.to_owned(),
    }
}

/// [`std::result::Result`] with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    /// The messages are the ones the CLI printed before the type (tests/cli.rs and the README
    /// compare some).
    #[test]
    fn messages_keep_their_words() {
        let e = Error::Port {
            flag: "--hand ros2",
            source: RosError::Dds("domain 7: participant: x".into()),
        };
        assert_eq!(e.to_string(), "--hand ros2: dds: domain 7: participant: x");
        assert_eq!(Error::TooManyTaps { max: 4 }.to_string(), "at most 4 state-record taps");
        assert_eq!(Error::Panicked("I/O").to_string(), "the I/O thread panicked");
        assert_eq!(Error::ReplayDiffers("x".into()).to_string(), "replay differs: x");
        assert_eq!(Error::NoShm.to_string(), "built without the shm feature");
        assert_eq!(Error::Ros(RosError::Config("k".into())).to_string(), "ros2 config: k");
        let e = Error::config("loop.rate_hz must be in [10, 20000] Hz, got 1");
        assert_eq!(e.to_string(), "loop.rate_hz must be in [10, 20000] Hz, got 1");
        assert_eq!(
            e.in_config_file(Path::new("c.toml")).to_string(),
            "c.toml: loop.rate_hz must be in [10, 20000] Hz, got 1"
        );
    }
}

//! # vm-grasp: the Shadow hand and the thesis' grasp controllers
//!
//! The seven virtual-mechanism controllers of the thesis, built from [`vm_core`] parts exactly
//! as `docs/spec/grasp-controllers.md` specifies, configured by TOML grasp profiles:
//!
//! | strategy | grasp | object model |
//! |---|---|---|
//! | hand-centric (trajectory planner) | medium wrap (rail), power sphere (joint timeline), lateral pinch | none |
//! | object-centric (behaviour shaping) | medium wrap, power sphere, lateral pinch | cylinder, sphere, box barriers |
//! | feedback | medium wrap with deadzone coupling to the measured hand | none |
//!
//! A [`Controller`] is a compiled system plus a schedule plus the output mapping; time comes
//! from the caller, so runs and replays are deterministic.

#![warn(missing_docs)]

pub mod actuation;
pub mod controller;
pub mod controllers;
mod decode;
pub mod error;
pub mod grip;
pub mod hand;
pub mod kind;
pub mod object;
pub mod profile;
pub mod quantity;
mod rules;
pub mod schedule;
pub mod sim;

pub use actuation::{Actuation, ActuationParams};
pub use controller::{Controller, ControllerKind, Grasp, Strategy};
pub use error::{GraspError, Result};
pub use hand::{Commands, DisabledActuators, ShadowHand, JOINT_NAMES, N_ACTUATORS, N_JOINTS};
pub use object::ObjectSpec;
pub use profile::Profile;
pub use vm_core;

/// Path of the project's Shadow hand URDF, relative to the repository root.
pub const SHADOW_HAND_URDF: &str = "urdf/shadow_hand_right.urdf";

/// A path relative to the repository root, resolved from this crate's location at build time
/// (falls back to the current directory when the source tree has moved).
pub fn project_path(relative: &str) -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let candidate = root.join(relative);
    if candidate.exists() {
        candidate
    } else {
        std::path::PathBuf::from(relative)
    }
}

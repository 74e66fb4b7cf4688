//! # vm-grasp: the Shadow hand and the thesis' grasp controllers
//!
//! Built on [`vm_core`]. The hand model, the seven controllers and their TOML grasp profiles
//! arrive with their own issue; this crate currently re-exports the solver so that downstream
//! crates depend on the final layout.

pub use vm_core;

/// Path of the project's Shadow hand URDF, relative to the repository root.
pub const SHADOW_HAND_URDF: &str = "urdf/shadow_hand_right.urdf";

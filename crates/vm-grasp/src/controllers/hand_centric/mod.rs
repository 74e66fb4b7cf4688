//! The hand-centric controllers (thesis chapter 4, profiles `hand-centric_<grasp>`): scheduled
//! hand motions, no object model.

pub mod lateral_pinch;
pub mod medium_wrap;
pub mod power_sphere;

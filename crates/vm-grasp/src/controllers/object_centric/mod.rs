//! The object-centric controllers (thesis chapter 5, profiles `object-centric_<grasp>`): an
//! object model (cylinder, sphere, box) shapes the motion; no schedule.

pub mod lateral_pinch;
pub mod medium_wrap;
pub mod power_sphere;

//! The quantities a profile's numbers measure: each one's SI unit and the largest magnitude a
//! profile may give it. One table for every controller, so that a stiffness has the same
//! range wherever it appears.

/// What a `[parameters]` number measures: its unit and the largest magnitude accepted.
#[derive(Clone, Copy, Debug)]
pub struct Quantity {
    /// SI unit (empty for a ratio).
    pub unit: &'static str,
    /// Largest magnitude accepted: far above any value the thesis's controllers use (their
    /// defaults and the project's profiles are 1–4 orders of magnitude below), low enough that
    /// a typo of a few orders of magnitude, `1e300` or `inf` is an error, not a silently
    /// unstable or inert controller.
    pub max: f64,
}

/// Translational stiffness (N/m).
pub const LINEAR_STIFFNESS: Quantity = Quantity { unit: "N/m", max: 1e5 };
/// Translational damping (N·s/m).
pub const LINEAR_DAMPING: Quantity = Quantity { unit: "N·s/m", max: 1e4 };
/// Rotational stiffness (N·m/rad).
pub const ANGULAR_STIFFNESS: Quantity = Quantity {
    unit: "N·m/rad", max: 1e3
};
/// Rotational damping (N·m·s/rad).
pub const ANGULAR_DAMPING: Quantity = Quantity {
    unit: "N·m·s/rad",
    max: 1e2,
};
/// A time of the grasp schedule (s).
pub const SCHEDULE_TIME: Quantity = Quantity { unit: "s", max: 3600.0 };
/// A length, offset or margin in the hand (m).
pub const LENGTH: Quantity = Quantity { unit: "m", max: 1.0 };
/// A world coordinate of a placement or a point in a finger frame (m, signed).
pub const COORDINATE: Quantity = Quantity { unit: "m", max: 2.0 };
/// A virtual mass or inertance (kg).
pub const MASS: Quantity = Quantity { unit: "kg", max: 100.0 };
/// A dimensionless ratio or factor.
pub const RATIO: Quantity = Quantity { unit: "", max: 100.0 };
/// An exponential decay rate with distance (1/m).
pub const DECAY: Quantity = Quantity { unit: "1/m", max: 1e5 };
/// A joint angle or angular band (rad, signed): two turns.
pub const ANGLE: Quantity = Quantity {
    unit: "rad",
    max: 2.0 * std::f64::consts::TAU,
};
/// A virtual force (N, signed).
pub const FORCE: Quantity = Quantity { unit: "N", max: 1e3 };
/// A dimensionless scale of a whole mechanism's impedance (`actuation.mechanism_scale`).
pub const SCALE: Quantity = Quantity { unit: "", max: 1e9 };
/// An acceleration (m/s², signed): gravity, ten times the Earth's at most.
pub const ACCELERATION: Quantity = Quantity { unit: "m/s²", max: 100.0 };

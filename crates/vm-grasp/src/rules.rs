//! Range checks of a profile's values, keyed by dotted path (`parameters.grip.ramp_s`).
//!
//! Each controller checks its own parameters with these ([`crate::controllers`], every
//! `Params::validate`); the profile checks its sections. Every `validate` destructures its
//! struct without `..`, so a new field cannot be added without a rule (or an explicit "any
//! finite value"); non-finite numbers are refused before, for the whole document.

use crate::quantity::{Quantity, ANGULAR_DAMPING, ANGULAR_STIFFNESS, LENGTH, LINEAR_DAMPING, LINEAR_STIFFNESS, SCHEDULE_TIME};

/// (dotted key, message).
pub(crate) type Bad = (String, String);

/// The outcome of a check: `Err` names the key.
pub(crate) type Checked = std::result::Result<(), Bad>;

/// N/m: translational stiffness.
pub(crate) const N_M: Quantity = LINEAR_STIFFNESS;
/// N·s/m: translational damping.
pub(crate) const NS_M: Quantity = LINEAR_DAMPING;
/// N·m/rad: rotational stiffness.
pub(crate) const NM_RAD: Quantity = ANGULAR_STIFFNESS;
/// N·m·s/rad: rotational damping.
pub(crate) const NMS_RAD: Quantity = ANGULAR_DAMPING;
/// s: a time of the grasp schedule.
pub(crate) const S: Quantity = SCHEDULE_TIME;
/// m: a length in the hand.
pub(crate) const M: Quantity = LENGTH;

/// `prefix.key` (or `key` with no prefix).
pub(crate) fn join_key(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// The checks of the keys under one dotted prefix.
pub(crate) struct Rules {
    pub(crate) prefix: String,
}

impl Rules {
    /// The checks under `prefix` (`""` for top-level keys).
    pub(crate) fn new(prefix: &str) -> Self {
        Rules { prefix: prefix.into() }
    }
    /// The checks under `prefix.name` (a sub-table).
    pub(crate) fn sub(&self, name: &str) -> Self {
        Rules::new(&format!("{}.{name}", self.prefix))
    }
    /// The dotted key of `name`.
    pub(crate) fn key(&self, name: &str) -> String {
        join_key(&self.prefix, name)
    }
    /// Gains, stiffnesses, dampings, rates, lengths: in [0, the quantity's largest].
    pub(crate) fn ge0(&self, name: &str, v: f64, q: Quantity) -> Checked {
        if (0.0..=q.max).contains(&v) {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in [0, {}] {}, got {v}", q.max, q.unit)))
        }
    }
    /// Masses, widths, ratios: in (0, the quantity's largest].
    pub(crate) fn gt0(&self, name: &str, v: f64, q: Quantity) -> Checked {
        if v > 0.0 && v <= q.max {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in (0, {}] {}, got {v}", q.max, q.unit)))
        }
    }
    /// Angles, world coordinates, signed forces: in [−largest, largest].
    pub(crate) fn signed(&self, name: &str, v: f64, q: Quantity) -> Checked {
        if v.abs() <= q.max {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in [-{}, {}] {}, got {v}", q.max, q.max, q.unit)))
        }
    }
    /// A point (m, each coordinate signed).
    pub(crate) fn point(&self, name: &str, v: &[f64; 3], q: Quantity) -> Checked {
        for (i, x) in v.iter().enumerate() {
            self.signed(&format!("{name}[{i}]"), *x, q)?;
        }
        Ok(())
    }
    /// The end of a ramp of the grasp coordinate that starts at c = 0: 0 < c ≤ 1.
    pub(crate) fn ramp_end(&self, name: &str, v: f64) -> Checked {
        if v > 0.0 && v <= 1.0 {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in (0, 1] (a grasp-coordinate fraction), got {v}")))
        }
    }
    /// The start of a ramp that ends at c = 1: 0 ≤ c < 1.
    pub(crate) fn ramp_start(&self, name: &str, v: f64) -> Checked {
        if (0.0..1.0).contains(&v) {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in [0, 1) (a grasp-coordinate fraction), got {v}")))
        }
    }
    /// `name` must come after `earlier`.
    pub(crate) fn after(&self, name: &str, v: f64, earlier: &str, e: f64, unit: &str) -> Checked {
        if v > e {
            Ok(())
        } else {
            Err((self.key(name), format!("must be greater than {earlier} ({e}{unit}), got {v}{unit}")))
        }
    }
}

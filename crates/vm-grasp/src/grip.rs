//! Grip force ("firmness", thesis ch. 6 and §7.2) of the object-centric controllers.
//!
//! The object-centric controllers stop the virtual hand on the told surface, so a position
//! servo commanded with the virtual posture presses on the real object only with what its
//! tracking error gives. The grip is an explicit internal force by the virtual-object idea of
//! passivity-based grasping (Wimböck, Ott and Hirzinger): once the contacts have settled, the
//! object model the controller shapes the virtual hand around shrinks by a **squeeze depth**,
//! so the virtual hand closes that much further into the real object and every finger's
//! servo pushes with its stiffness times that overlap (up to its force limit). The object's
//! pose and the grasp's geometry stay; only the barriers, the damper gates and the sliding
//! contact points move inward (sphere and cylinder: radius − depth; box: half thickness −
//! depth, both faces). Depth 0 (the thesis' Appendix C) leaves the controller untouched:
//! nothing is computed, the commands are bit for bit the thesis' ones. The profiles' defaults
//! squeeze (medium wrap 4 mm, power sphere and lateral pinch 2 mm: the best measured in the
//! MuJoCo testbed with the thesis' timings, REPORT.md, issue 13).
//!
//! The depth ramps in with a smoothstep from `start_s` over `ramp_s` (s of controller time),
//! so the squeeze adds no step to the commands.

use serde::{Deserialize, Serialize};

use crate::object::ObjectSpec;
use crate::rules::{Checked, Rules, M, S};

/// `[parameters.grip]` of an object-centric profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Grip {
    /// How far the object model shrinks once the grip is on (m); 0 = off (Appendix C).
    pub squeeze_depth: f64,
    /// When the squeeze starts (s since the controller started): after the contacts settle.
    pub start_s: f64,
    /// How long the squeeze takes to ramp in (s; 0 = at once).
    pub ramp_s: f64,
}

impl Default for Grip {
    /// Off; when switched on it starts at 10 s (the thesis requires the object-centric grasps
    /// to converge within 10 s) and ramps in over 2 s, 3 s before the 15 s closing ends.
    fn default() -> Self {
        Grip::squeezing(0.0)
    }
}

/// The deepest squeeze a profile may ask for (m): 2 cm, more than any finger's servo turns into
/// force before its limit (a finger J3 saturates at 0.1 rad, 1 cm at a 10 cm lever).
const MAX_SQUEEZE_DEPTH: f64 = 0.02;

impl Grip {
    /// Checks every field against its range; an error names the dotted key under `r`.
    pub(crate) fn validate(&self, r: &Rules) -> Checked {
        let Grip {
            squeeze_depth,
            start_s,
            ramp_s,
        } = self;
        r.ge0("squeeze_depth", *squeeze_depth, M)?;
        if *squeeze_depth > MAX_SQUEEZE_DEPTH {
            return Err((
                r.key("squeeze_depth"),
                format!("must be ≤ {MAX_SQUEEZE_DEPTH} m (a squeeze, not a different object), got {squeeze_depth}"),
            ));
        }
        r.ge0("start_s", *start_s, S)?;
        r.ge0("ramp_s", *ramp_s, S)
    }
}

/// The largest squeeze as a fraction of the object's size (radius, half thickness): the
/// shrunk model keeps at least half the told size; a deeper squeeze is applied at that limit.
pub const MAX_SQUEEZE_FRACTION: f64 = 0.5;

impl Grip {
    /// A grip of `squeeze_depth` (m) with the default timing: the object-centric profiles'
    /// defaults (per grasp, chosen by measurement in the MuJoCo testbed, REPORT.md issue 13).
    pub const fn squeezing(squeeze_depth: f64) -> Self {
        Grip {
            squeeze_depth,
            start_s: 10.0,
            ramp_s: 2.0,
        }
    }

    /// Whether the grip does anything.
    pub fn is_on(&self) -> bool {
        self.squeeze_depth > 0.0
    }

    /// The squeeze depth at controller time `t` (m).
    pub fn depth_at(&self, t: f64) -> f64 {
        if !self.is_on() || t <= self.start_s {
            return 0.0;
        }
        if self.ramp_s <= 0.0 {
            return self.squeeze_depth;
        }
        let s = ((t - self.start_s) / self.ramp_s).clamp(0.0, 1.0);
        self.squeeze_depth * s * s * (3.0 - 2.0 * s)
    }

    /// The squeeze depth at controller time `t` on `object` (m): [`Grip::depth_at`], at most
    /// [`MAX_SQUEEZE_FRACTION`] of the object's radius or half thickness (a 1.25 mm-thin box
    /// gets a 0.6 mm squeeze per face, not faces that cross).
    pub fn depth_on(&self, object: &ObjectSpec, t: f64) -> f64 {
        self.depth_at(t).min(max_depth(object))
    }
}

/// The deepest squeeze `object` takes (m): [`MAX_SQUEEZE_FRACTION`] of its extent across the
/// grasp ([`ObjectSpec::across`]).
pub fn max_depth(object: &ObjectSpec) -> f64 {
    MAX_SQUEEZE_FRACTION * object.across()
}

/// `object` shrunk by `depth` (m) across the grasp (radius; box half thickness).
pub fn shrunk(object: &ObjectSpec, depth: f64) -> ObjectSpec {
    match *object {
        ObjectSpec::Cylinder { radius, half_length } => ObjectSpec::Cylinder {
            radius: radius - depth,
            half_length,
        },
        ObjectSpec::Sphere { radius } => ObjectSpec::Sphere { radius: radius - depth },
        ObjectSpec::Box { half_extents: [t, w, h] } => ObjectSpec::Box {
            half_extents: [t - depth, w, h],
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_ramps_in_smoothly_and_is_zero_when_off() {
        let g = Grip {
            squeeze_depth: 0.004,
            start_s: 10.0,
            ramp_s: 2.0,
        };
        assert_eq!(g.depth_at(9.0), 0.0);
        assert_eq!(g.depth_at(10.0), 0.0);
        assert!((g.depth_at(11.0) - 0.002).abs() < 1e-15);
        assert_eq!(g.depth_at(12.0), 0.004);
        assert_eq!(g.depth_at(100.0), 0.004);
        assert_eq!(Grip::default().depth_at(100.0), 0.0);
        let at_once = Grip { ramp_s: 0.0, ..g };
        assert_eq!(at_once.depth_at(10.001), 0.004);
    }

    #[test]
    fn the_squeeze_keeps_half_the_object() {
        let g = Grip {
            squeeze_depth: 0.004,
            start_s: 0.0,
            ramp_s: 0.0,
        };
        assert_eq!(g.depth_on(&ObjectSpec::Sphere { radius: 0.03 }, 1.0), 0.004);
        assert_eq!(g.depth_on(&ObjectSpec::Sphere { radius: 0.006 }, 1.0), 0.003);
        let sheet = ObjectSpec::Box {
            half_extents: [0.0025, 0.05, 0.07],
        };
        assert_eq!(g.depth_on(&sheet, 1.0), 0.00125);
        assert_eq!(
            shrunk(&sheet, 0.00125),
            ObjectSpec::Box {
                half_extents: [0.00125, 0.05, 0.07]
            }
        );
    }
}

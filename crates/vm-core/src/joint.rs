//! Joints: how a child frame moves relative to its parent.

use crate::math::{Pose, Vec3};
use crate::spline::CubicSpline;

/// The motion a joint allows. A joint's transform (child relative to parent) is
/// `origin · motion(q)`; the `origin` is part of [`Joint`].
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// No motion (0 DoF).
    Rigid,
    /// Rotation by q (rad) about a unit `axis` expressed in the joint (origin) frame.
    Revolute {
        /// Unit axis in the joint frame.
        axis: Vec3,
    },
    /// Translation by q (m) along a unit `axis` expressed in the joint frame.
    Prismatic {
        /// Unit axis in the joint frame.
        axis: Vec3,
    },
    /// Translation along a cubic spline (no rotation): the child sits at
    /// `spline(q / scaling)` in the joint frame, so q is approximately arc length in metres.
    Rail {
        /// The path, in the joint frame.
        spline: CubicSpline,
        /// `spline.rail_scaling()` unless set explicitly.
        scaling: f64,
    },
}

impl JointKind {
    /// A revolute joint; the axis is normalised at compile time (a zero axis is an error).
    pub fn revolute(axis: Vec3) -> Self {
        JointKind::Revolute { axis }
    }

    /// A prismatic joint; the axis is normalised at compile time (a zero axis is an error).
    pub fn prismatic(axis: Vec3) -> Self {
        JointKind::Prismatic { axis }
    }

    /// A rail along `spline` with VMRobotControl's scaling (≈ arc length per unit of q).
    pub fn rail(spline: CubicSpline) -> Self {
        let scaling = spline.rail_scaling();
        JointKind::Rail { spline, scaling }
    }

    /// Number of degrees of freedom (0 or 1).
    pub fn dof(&self) -> usize {
        match self {
            JointKind::Rigid => 0,
            _ => 1,
        }
    }
}

/// Position, velocity and effort limits of a joint, as read from URDF `<limit>`. Kept as data;
/// a controller can turn them into deadzone springs ([`crate::Mechanism::add_deadzone_springs`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Effort limit (N·m or N).
    pub effort: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
}

/// A joint between two named frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Parent frame name.
    pub parent: String,
    /// Child frame name.
    pub child: String,
    /// Fixed transform from the parent frame to the joint frame.
    pub origin: Pose,
    /// Allowed motion.
    pub kind: JointKind,
    /// Optional limits (kept as data).
    pub limits: Option<JointLimits>,
}

impl Joint {
    /// A joint with identity origin and no limits.
    pub fn new(parent: impl Into<String>, child: impl Into<String>, kind: JointKind) -> Self {
        Joint {
            parent: parent.into(),
            child: child.into(),
            origin: Pose::IDENTITY,
            kind,
            limits: None,
        }
    }

    /// Sets the origin transform.
    pub fn with_origin(mut self, origin: Pose) -> Self {
        self.origin = origin;
        self
    }

    /// Sets the origin to a pure translation.
    pub fn with_translation(mut self, t: Vec3) -> Self {
        self.origin = Pose::from_translation(t);
        self
    }

    /// Sets the limits.
    pub fn with_limits(mut self, limits: JointLimits) -> Self {
        self.limits = Some(limits);
        self
    }
}

//! Coordinates: differentiable task-space quantities, composed into a DAG.
//!
//! Every coordinate provides its value z, velocity ż, Jacobian J with ż = J q̇, and its
//! velocity-product acceleration α = J̇ q̇ (the acceleration when q̈ = 0). Jacobians are stored
//! sparsely by structure: each coordinate has a fixed, sorted list of the degrees of freedom it
//! depends on (its *pattern*, from the tree's supports) and a dense `len × pattern` block.

use crate::math::Vec3;
use crate::shape::Shape;
use crate::Pose;

/// Longest coordinate supported (components work on stack arrays of this size).
pub const MAX_COORDINATE_LEN: usize = 12;

/// Smoothing length of [`Coordinate::Norm`] (m): the norm is `sqrt(‖z‖² + ε²)`, so its
/// Jacobian stays finite at z = 0 (the thesis code divides by zero there, spec bug B9); at
/// 1 mm the value differs from ‖z‖ by 5e-16 m.
pub const NORM_EPSILON: f64 = 1e-9;

/// A coordinate, as declared in a [`crate::Mechanism`] or [`crate::System`]. References to other
/// items are by name (for system-level items, prefixed: see [`crate::System`]).
// Builders are not hot: a convex hull inline is simpler than boxing every shape.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Coordinate {
    /// World position of a frame's origin (3, m).
    FrameOrigin {
        /// Frame name.
        frame: String,
    },
    /// World position of a point fixed in a frame (3, m).
    FramePoint {
        /// Frame name.
        frame: String,
        /// The point in frame coordinates (m).
        point: Vec3,
    },
    /// World angular velocity of a frame (3, rad/s). It has no configuration (z = 0).
    FrameAngularVelocity {
        /// Frame name.
        frame: String,
    },
    /// The position of a 1-DoF joint (1, rad or m).
    JointSubspace {
        /// Joint name.
        joint: String,
    },
    /// A constant, settable at run time through a [`crate::ConstantHandle`].
    Constant {
        /// Initial value.
        value: Vec<f64>,
    },
    /// a − b (same length).
    Difference {
        /// Minuend.
        a: String,
        /// Subtrahend.
        b: String,
    },
    /// a + b (same length).
    Sum {
        /// First term.
        a: String,
        /// Second term.
        b: String,
    },
    /// [a; b].
    Stack {
        /// Upper part.
        a: String,
        /// Lower part.
        b: String,
    },
    /// Selected components of a coordinate (0-based indices).
    Slice {
        /// Source coordinate.
        source: String,
        /// Component indices.
        indices: Vec<usize>,
    },
    /// Euclidean norm (1), ε-smoothed at zero ([`NORM_EPSILON`]).
    Norm {
        /// Source coordinate.
        source: String,
    },
    /// A world vector expressed in a frame's axes: Rᵀ z (3).
    Rotated {
        /// Source coordinate (3, world axes).
        source: String,
        /// The frame whose axes are used.
        frame: String,
    },
    /// Signed distance (1, m) from a point coordinate to a shape at a settable pose:
    /// negative inside. See [`crate::shape`].
    ShapeDistance {
        /// A 3-D point coordinate (world, m).
        point: String,
        /// The shape.
        shape: Shape,
        /// The shape's pose in the world.
        pose: Pose,
    },
}

impl Coordinate {
    /// [`Coordinate::FrameOrigin`].
    pub fn frame_origin(frame: impl Into<String>) -> Self {
        Coordinate::FrameOrigin { frame: frame.into() }
    }
    /// [`Coordinate::FramePoint`].
    pub fn frame_point(frame: impl Into<String>, point: Vec3) -> Self {
        Coordinate::FramePoint {
            frame: frame.into(),
            point,
        }
    }
    /// [`Coordinate::FrameAngularVelocity`].
    pub fn frame_angular_velocity(frame: impl Into<String>) -> Self {
        Coordinate::FrameAngularVelocity { frame: frame.into() }
    }
    /// [`Coordinate::JointSubspace`].
    pub fn joint_subspace(joint: impl Into<String>) -> Self {
        Coordinate::JointSubspace { joint: joint.into() }
    }
    /// A scalar [`Coordinate::Constant`].
    pub fn constant(value: f64) -> Self {
        Coordinate::Constant { value: vec![value] }
    }
    /// A 3-vector [`Coordinate::Constant`].
    pub fn constant_vec3(value: Vec3) -> Self {
        Coordinate::Constant {
            value: value.iter().copied().collect(),
        }
    }
    /// [`Coordinate::Difference`].
    pub fn difference(a: impl Into<String>, b: impl Into<String>) -> Self {
        Coordinate::Difference { a: a.into(), b: b.into() }
    }
    /// [`Coordinate::Sum`].
    pub fn sum(a: impl Into<String>, b: impl Into<String>) -> Self {
        Coordinate::Sum { a: a.into(), b: b.into() }
    }
    /// [`Coordinate::Stack`].
    pub fn stack(a: impl Into<String>, b: impl Into<String>) -> Self {
        Coordinate::Stack { a: a.into(), b: b.into() }
    }
    /// [`Coordinate::Slice`].
    pub fn slice(source: impl Into<String>, indices: &[usize]) -> Self {
        Coordinate::Slice {
            source: source.into(),
            indices: indices.to_vec(),
        }
    }
    /// [`Coordinate::Norm`].
    pub fn norm(source: impl Into<String>) -> Self {
        Coordinate::Norm { source: source.into() }
    }
    /// [`Coordinate::Rotated`].
    pub fn rotated(source: impl Into<String>, frame: impl Into<String>) -> Self {
        Coordinate::Rotated {
            source: source.into(),
            frame: frame.into(),
        }
    }
    /// [`Coordinate::ShapeDistance`].
    pub fn shape_distance(point: impl Into<String>, shape: Shape, pose: Pose) -> Self {
        Coordinate::ShapeDistance {
            point: point.into(),
            shape,
            pose,
        }
    }

    /// The frame or joint this coordinate reads directly (its name as written), if any.
    pub(crate) fn item(&self) -> Option<&str> {
        match self {
            Coordinate::FrameOrigin { frame }
            | Coordinate::FramePoint { frame, .. }
            | Coordinate::FrameAngularVelocity { frame }
            | Coordinate::Rotated { frame, .. } => Some(frame),
            Coordinate::JointSubspace { joint } => Some(joint),
            _ => None,
        }
    }

    /// The names of the coordinates this one is computed from.
    pub(crate) fn inputs(&self) -> Vec<&str> {
        match self {
            Coordinate::Difference { a, b } | Coordinate::Sum { a, b } | Coordinate::Stack { a, b } => vec![a, b],
            Coordinate::Slice { source, .. } | Coordinate::Norm { source } | Coordinate::Rotated { source, .. } => vec![source],
            Coordinate::ShapeDistance { point, .. } => vec![point],
            _ => vec![],
        }
    }
}

/// A compiled coordinate operation; indices refer to the model's tables.
#[derive(Clone, Debug)]
pub(crate) enum CoordOp {
    FrameOrigin {
        frame: usize,
    },
    FramePoint {
        frame: usize,
        point: Vec3,
    },
    FrameAngularVelocity {
        frame: usize,
    },
    JointSubspace {
        dof: usize,
    },
    Constant {
        param: usize,
    },
    Difference {
        a: usize,
        b: usize,
        map_a: usize,
        map_b: usize,
    },
    Sum {
        a: usize,
        b: usize,
        map_a: usize,
        map_b: usize,
    },
    Stack {
        a: usize,
        b: usize,
        map_a: usize,
        map_b: usize,
    },
    Slice {
        source: usize,
        indices: usize,
    },
    Norm {
        source: usize,
    },
    Rotated {
        source: usize,
        frame: usize,
        map_source: usize,
        map_frame: usize,
    },
    ShapeDistance {
        point: usize,
        shape: usize,
    },
}

/// Layout and operation of one compiled coordinate.
#[derive(Clone, Debug)]
pub(crate) struct CoordInfo {
    /// Full name ("x" for system level, ".robot.x", ".virtual_mechanism.x").
    pub name: String,
    pub len: usize,
    pub has_configuration: bool,
    /// Offset into `z`, `zd`, `za`.
    pub z: usize,
    /// Offset into `jac` (row-major `len × ncols`).
    pub jac: usize,
    /// Range into `Model::col_index` (the pattern, sorted global dof indices).
    pub cols: (usize, usize),
    pub op: CoordOp,
    /// Whether the controller step needs this coordinate's Jacobian (an inertance acts on it
    /// or on a coordinate computed from it). Forces never need it: they are pushed back
    /// through the DAG (the reverse pass of [`crate::dynamics::generalized_forces`]).
    pub needs_jacobian: bool,
}

impl CoordOp {
    /// Indices of the coordinates this one reads.
    pub(crate) fn inputs(&self) -> [Option<usize>; 2] {
        match *self {
            CoordOp::Difference { a, b, .. } | CoordOp::Sum { a, b, .. } | CoordOp::Stack { a, b, .. } => [Some(a), Some(b)],
            CoordOp::Slice { source, .. } | CoordOp::Norm { source } | CoordOp::Rotated { source, .. } => [Some(source), None],
            CoordOp::ShapeDistance { point, .. } => [Some(point), None],
            _ => [None, None],
        }
    }
}

impl CoordInfo {
    #[inline]
    pub fn ncols(&self) -> usize {
        self.cols.1 - self.cols.0
    }
}

/// The specialised loop that evaluates a run of active coordinates in the control step: one
/// operation and one length, without Jacobians. Each computes exactly the expressions of the
/// generic evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CoordKernel {
    /// `FrameOrigin`.
    FrameOrigin,
    /// `FramePoint`.
    FramePoint,
    /// `FrameAngularVelocity`.
    FrameAngularVelocity,
    /// `JointSubspace`.
    JointSubspace,
    /// A 1-D `Constant`.
    Constant1,
    /// A 1-D `Difference`.
    Difference1,
    /// A 3-D `Difference`.
    Difference3,
    /// `ShapeDistance`.
    ShapeDistance,
    /// Anything else, or a coordinate whose Jacobian the step needs: the generic evaluation.
    Generic,
}

impl CoordKernel {
    /// The kernel of one active coordinate.
    pub(crate) fn of(c: &CoordInfo) -> CoordKernel {
        if c.needs_jacobian {
            return CoordKernel::Generic;
        }
        match (&c.op, c.len) {
            (CoordOp::FrameOrigin { .. }, _) => CoordKernel::FrameOrigin,
            (CoordOp::FramePoint { .. }, _) => CoordKernel::FramePoint,
            (CoordOp::FrameAngularVelocity { .. }, _) => CoordKernel::FrameAngularVelocity,
            (CoordOp::JointSubspace { .. }, _) => CoordKernel::JointSubspace,
            (CoordOp::Constant { .. }, 1) => CoordKernel::Constant1,
            (CoordOp::Difference { .. }, 1) => CoordKernel::Difference1,
            (CoordOp::Difference { .. }, 3) => CoordKernel::Difference3,
            (CoordOp::ShapeDistance { .. }, _) => CoordKernel::ShapeDistance,
            _ => CoordKernel::Generic,
        }
    }
}

/// Consecutive active coordinates `start..end` (evaluation order) of one [`CoordKernel`].
pub(crate) type CoordRun = crate::kernel_run::KernelRun<CoordKernel>;

//! Typed run-time handles: O(1) access to what a controller changes while it runs.

use crate::component::{ComponentKind, Gain, GainLayout};
use crate::coordinate::CoordOp;
use crate::data::Data;
use crate::error::{Error, Result};
use crate::math::Pose;
use crate::model::Model;
use crate::shape::ShapeSize;

/// Handle to a [`crate::Coordinate::Constant`]'s value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConstantHandle {
    model: u64,
    param: usize,
    len: usize,
}

/// Handle to a component's main gain: the stiffness of a spring, the damping of a damper (the
/// maximum force of a tanh damper).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GainHandle {
    model: u64,
    param: usize,
    layout: GainLayout,
    /// Gaussian springs accept negative stiffness (repulsion).
    signed: bool,
}

/// Handle to the ramp bounds (lower, upper) of a [`crate::Component::RectifiedDamper`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundsHandle {
    model: u64,
    param: usize,
}

/// Handle to a joint's origin (its fixed transform in the parent frame), e.g. to move the frame
/// a virtual object's contact points hang from. Origins set this way have no velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JointOriginHandle {
    model: u64,
    joint: usize,
}

/// Handle to the pose and size of a [`crate::Coordinate::ShapeDistance`]'s shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapeHandle {
    model: u64,
    shape: usize,
}

impl Model {
    /// A handle to the constant coordinate `name`.
    pub fn constant_handle(&self, name: &str) -> Result<ConstantHandle> {
        let id = self.coordinate_id(name)?;
        let c = &self.coords[id];
        match c.op {
            CoordOp::Constant { param } => Ok(ConstantHandle {
                model: self.id,
                param,
                len: c.len,
            }),
            _ => Err(Error::Handle {
                message: format!("coordinate '{}' is not a constant", c.name),
            }),
        }
    }

    /// A handle to the gain of component `name`.
    pub fn gain_handle(&self, name: &str) -> Result<GainHandle> {
        let id = self.component_id(name)?;
        let c = &self.components[id];
        let (layout, signed) = match c.kind {
            ComponentKind::LinearSpring { gain, .. } | ComponentKind::LinearDamper { gain } | ComponentKind::ExponentialDamper { gain } => {
                (gain, false)
            }
            ComponentKind::GaussianSpring => (GainLayout::Scalar, true),
            ComponentKind::TanhSpring
            | ComponentKind::ReluSpring { .. }
            | ComponentKind::TanhDamper
            | ComponentKind::RectifiedDamper { .. } => (GainLayout::Scalar, false),
            _ => {
                return Err(Error::Handle {
                    message: format!("component '{}' has no gain (it is an inertance or compensator)", c.name),
                })
            }
        };
        Ok(GainHandle {
            model: self.id,
            param: c.param,
            layout,
            signed,
        })
    }

    /// A handle to the ramp bounds of rectified damper `name` (they follow an object's size).
    pub fn bounds_handle(&self, name: &str) -> Result<BoundsHandle> {
        let id = self.component_id(name)?;
        let c = &self.components[id];
        match c.kind {
            ComponentKind::RectifiedDamper { .. } => Ok(BoundsHandle {
                model: self.id,
                param: c.param + 1,
            }),
            _ => Err(Error::Handle {
                message: format!("component '{}' is not a rectified damper", c.name),
            }),
        }
    }

    /// A handle to the origin of joint `name`.
    pub fn joint_origin_handle(&self, name: &str) -> Result<JointOriginHandle> {
        let joint = self
            .find(&self.joint_ids, name)
            .ok_or_else(|| Error::unknown("model", "joint", name, self.joints.iter().map(|j| j.name.as_str())))?;
        Ok(JointOriginHandle { model: self.id, joint })
    }

    /// A handle to the shape of shape-distance coordinate `name`.
    pub fn shape_handle(&self, name: &str) -> Result<ShapeHandle> {
        let id = self.coordinate_id(name)?;
        match self.coords[id].op {
            CoordOp::ShapeDistance { shape, .. } => Ok(ShapeHandle { model: self.id, shape }),
            _ => Err(Error::Handle {
                message: format!("coordinate '{}' is not a shape distance", self.coords[id].name),
            }),
        }
    }
}

impl Data {
    fn check_model(&self, model: u64) -> Result<()> {
        if model == self.model_id {
            Ok(())
        } else {
            Err(Error::Handle {
                message: "handle belongs to another model".into(),
            })
        }
    }

    /// The current value of a constant.
    pub fn constant(&self, h: ConstantHandle) -> &[f64] {
        &self.params[h.param..h.param + h.len]
    }

    /// Sets a constant (length must match, values finite). O(1) in the constant's length.
    pub fn set_constant(&mut self, h: ConstantHandle, value: &[f64]) -> Result<()> {
        self.check_model(h.model)?;
        if value.len() != h.len || !value.iter().all(|v| v.is_finite()) {
            return Err(Error::Handle {
                message: format!("constant needs {} finite values, got {value:?}", h.len),
            });
        }
        self.params[h.param..h.param + h.len].copy_from_slice(value);
        Ok(())
    }

    /// Sets a scalar constant.
    pub fn set_constant_scalar(&mut self, h: ConstantHandle, value: f64) -> Result<()> {
        self.set_constant(h, &[value])
    }

    /// The current gain (in its compiled layout).
    pub fn gain(&self, h: GainHandle) -> Gain {
        let p = &self.params[h.param..];
        match h.layout {
            GainLayout::Scalar => Gain::Scalar(p[0]),
            GainLayout::Diagonal => Gain::Diagonal(crate::Vec3::new(p[0], p[1], p[2])),
            GainLayout::Matrix => Gain::Matrix(crate::Mat3::new(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8])),
        }
    }

    /// Sets a gain. A scalar may be given for a diagonal or matrix gain (k·I); the value must
    /// be ≥ 0 (positive semi-definite), except a Gaussian spring's, which may be negative.
    pub fn set_gain(&mut self, h: GainHandle, gain: impl Into<Gain>) -> Result<()> {
        self.check_model(h.model)?;
        let gain = gain.into();
        let converted = gain.to_layout(h.layout).ok_or_else(|| Error::Handle {
            message: format!("gain {gain:?} does not fit a {:?} gain", h.layout),
        })?;
        let valid = match converted {
            Gain::Scalar(k) if h.signed => {
                if k.is_finite() {
                    Ok(())
                } else {
                    Err("must be finite".to_string())
                }
            }
            g => g.check_psd(),
        };
        valid.map_err(|m| Error::Handle {
            message: format!("gain {m}"),
        })?;
        converted.write(&mut self.params[h.param..]);
        Ok(())
    }

    /// Sets a rectified damper's ramp bounds (finite, upper > lower).
    pub fn set_bounds(&mut self, h: BoundsHandle, lower: f64, upper: f64) -> Result<()> {
        self.check_model(h.model)?;
        if !(lower.is_finite() && upper.is_finite()) || upper <= lower {
            return Err(Error::Handle {
                message: format!("bounds must be finite with upper > lower, got ({lower}, {upper})"),
            });
        }
        self.params[h.param] = lower;
        self.params[h.param + 1] = upper;
        Ok(())
    }

    /// Sets a joint's origin (finite).
    pub fn set_joint_origin(&mut self, h: JointOriginHandle, origin: Pose) -> Result<()> {
        self.check_model(h.model)?;
        if !origin.rotation.iter().chain(origin.translation.iter()).all(|v| v.is_finite()) {
            return Err(Error::Handle {
                message: "joint origin must be finite".into(),
            });
        }
        self.joint_origin[h.joint] = origin;
        self.origin_rotates[h.joint] = crate::data::origin_rotates(&origin);
        Ok(())
    }

    /// The current origin of a joint.
    pub fn joint_origin(&self, h: JointOriginHandle) -> Pose {
        self.joint_origin[h.joint]
    }

    /// Sets the world pose of a shape (finite, orthonormal rotation expected).
    pub fn set_shape_pose(&mut self, h: ShapeHandle, pose: Pose) -> Result<()> {
        self.check_model(h.model)?;
        if !pose.rotation.iter().chain(pose.translation.iter()).all(|v| v.is_finite()) {
            return Err(Error::Handle {
                message: "shape pose must be finite".into(),
            });
        }
        self.shapes[h.shape].set_pose(pose);
        Ok(())
    }

    /// Sets the size of a shape (same kind, finite and positive).
    pub fn set_shape_size(&mut self, h: ShapeHandle, size: ShapeSize) -> Result<()> {
        self.check_model(h.model)?;
        self.shapes[h.shape].set_size(size, "shape")
    }

    /// The current pose and size of a shape.
    pub fn shape(&self, h: ShapeHandle) -> (Pose, ShapeSize) {
        let s = &self.shapes[h.shape];
        (s.pose(), s.size)
    }
}

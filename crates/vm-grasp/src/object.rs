//! Object models of the object-centric controllers: what the controller is told about the
//! object (primitive, size, optional pose), and the thesis' placement policies.

use vm_core::{Mat3, Pose, Shape, Vec3};

use crate::error::{GraspError, Result};

/// The object the hand should grasp, as the controller is told.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectSpec {
    /// A cylinder whose axis is the object frame's x axis (world x when no pose is given).
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half length along the axis (m).
        half_length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A box with half extents along the object frame's axes: x = thickness t (between thumb
    /// and index), y = width w, z = height h.
    Box {
        /// Half extents (m).
        half_extents: [f64; 3],
    },
}

impl ObjectSpec {
    /// Checks sizes are finite and positive (names the offending field).
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(GraspError::Object {
                    message: format!("{name} must be finite and > 0 m, got {v}"),
                })
            }
        };
        match *self {
            ObjectSpec::Cylinder { radius, half_length } => {
                check("radius", radius)?;
                check("half_length", half_length)
            }
            ObjectSpec::Sphere { radius } => check("radius", radius),
            ObjectSpec::Box { half_extents } => {
                for (i, v) in half_extents.iter().enumerate() {
                    check(
                        ["half_extents[0] (thickness)", "half_extents[1] (width)", "half_extents[2] (height)"][i],
                        *v,
                    )?;
                }
                Ok(())
            }
        }
    }

    /// The object's extent across the grasp (m): the radius of a cylinder or sphere, a box's
    /// half thickness (`half_extents[0]`, the axis between the pinching faces). The contact
    /// points sit at it, the damper gates scale with it, and a grip squeezes it.
    pub fn across(&self) -> f64 {
        match *self {
            ObjectSpec::Cylinder { radius, .. } | ObjectSpec::Sphere { radius } => radius,
            ObjectSpec::Box { half_extents } => half_extents[0],
        }
    }

    /// The primitive's name.
    pub fn kind(&self) -> &'static str {
        match self {
            ObjectSpec::Cylinder { .. } => "cylinder",
            ObjectSpec::Sphere { .. } => "sphere",
            ObjectSpec::Box { .. } => "box",
        }
    }

    /// The parry shape in the object frame, and the rotation from the object frame to the
    /// shape's own frame (parry cylinders run along y; ours along x).
    pub fn shape(&self) -> (Shape, Mat3) {
        match *self {
            ObjectSpec::Cylinder { radius, half_length } => {
                // Object x axis = parry's y axis: rotate −90° about z (x → y).
                let rot = vm_core::math::axis_angle(&Vec3::z(), std::f64::consts::FRAC_PI_2);
                (Shape::cylinder(radius, half_length), rot)
            }
            ObjectSpec::Sphere { radius } => (Shape::ball(radius), Mat3::identity()),
            ObjectSpec::Box { half_extents } => (Shape::cuboid(Vec3::from(half_extents)), Mat3::identity()),
        }
    }

    /// The shape pose in the world for an object at `pose`.
    pub fn shape_pose(&self, pose: &Pose) -> Pose {
        let (_, rot) = self.shape();
        Pose {
            rotation: pose.rotation * rot,
            translation: pose.translation,
        }
    }

    /// The grasp the thesis' §4.3.4 would pick for this object: cylinder-like → medium wrap,
    /// sphere-like → power sphere, flat → lateral pinch.
    pub fn natural_grasp(&self) -> crate::Grasp {
        match *self {
            ObjectSpec::Sphere { .. } => crate::Grasp::PowerSphere,
            ObjectSpec::Cylinder { radius, half_length } => {
                // A short, wide cylinder is a disc: pinch it like a flat object.
                if half_length < 0.5 * radius {
                    crate::Grasp::LateralPinch
                } else {
                    crate::Grasp::MediumWrap
                }
            }
            ObjectSpec::Box { half_extents } => {
                let mut e = half_extents;
                e.sort_by(f64::total_cmp);
                let (small, mid, large) = (e[0], e[1], e[2]);
                if small < 0.5 * mid {
                    crate::Grasp::LateralPinch
                } else if mid > 0.7 * large {
                    crate::Grasp::PowerSphere
                } else {
                    crate::Grasp::MediumWrap
                }
            }
        }
    }
}

/// The centre of the circle of `radius` tangent to two lines, on the bisector of the angle
/// between the rays from their intersection P toward `p12` and `p22` (the thesis'
/// `circle_center_tangent_to_lines`, in the (y, z) plane). Errors if the lines are parallel.
pub fn circle_center_tangent_to_lines(p11: [f64; 2], p12: [f64; 2], p21: [f64; 2], p22: [f64; 2], radius: f64) -> Result<[f64; 2]> {
    let d1 = [p12[0] - p11[0], p12[1] - p11[1]];
    let d2 = [p22[0] - p21[0], p22[1] - p21[1]];
    // p11 + a d1 = p21 + b d2.
    let det = d1[0] * (-d2[1]) - d1[1] * (-d2[0]);
    if det.abs() < 1e-12 {
        return Err(GraspError::Object {
            message: "finger and thumb lines are parallel: no tangent circle".into(),
        });
    }
    let rhs = [p21[0] - p11[0], p21[1] - p11[1]];
    let a = (rhs[0] * (-d2[1]) - rhs[1] * (-d2[0])) / det;
    let p = [p11[0] + a * d1[0], p11[1] + a * d1[1]];
    let unit = |v: [f64; 2]| {
        let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
        [v[0] / n, v[1] / n]
    };
    let u1 = unit([p12[0] - p[0], p12[1] - p[1]]);
    let u2 = unit([p22[0] - p[0], p22[1] - p[1]]);
    let b = unit([u1[0] + u2[0], u1[1] + u2[1]]);
    let theta = (u1[0] * u2[0] + u1[1] * u2[1]).clamp(-1.0, 1.0).acos();
    let d = radius / (theta / 2.0).sin();
    Ok([p[0] + d * b[0], p[1] + d * b[1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangent_circle_is_tangent_to_both_lines() {
        let c = circle_center_tangent_to_lines([0.0, 1.0], [0.0, 0.5], [1.0, 0.0], [0.5, 0.0], 0.2).unwrap();
        assert!((c[0] - 0.2).abs() < 1e-12 && (c[1] - 0.2).abs() < 1e-12, "{c:?}");
        assert!(circle_center_tangent_to_lines([0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0], 0.1).is_err());
    }

    #[test]
    fn natural_grasps() {
        use crate::Grasp::*;
        assert_eq!(ObjectSpec::Sphere { radius: 0.03 }.natural_grasp(), PowerSphere);
        assert_eq!(
            ObjectSpec::Cylinder {
                radius: 0.03,
                half_length: 0.1
            }
            .natural_grasp(),
            MediumWrap
        );
        assert_eq!(
            ObjectSpec::Box {
                half_extents: [0.0075, 0.06, 0.08]
            }
            .natural_grasp(),
            LateralPinch
        );
        assert_eq!(
            ObjectSpec::Box {
                half_extents: [0.035, 0.035, 0.035]
            }
            .natural_grasp(),
            PowerSphere
        );
        assert_eq!(
            ObjectSpec::Box {
                half_extents: [0.025, 0.025, 0.1]
            }
            .natural_grasp(),
            MediumWrap
        );
    }
}

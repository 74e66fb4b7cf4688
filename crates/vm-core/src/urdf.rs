//! URDF import (urdf-rs): links → frames, joints → joints (limits kept as data), inertials →
//! a point mass at the centre of mass plus a rotational inertia, geometry kept as data.
//!
//! Naming follows VMRobotControl.jl so controllers can refer to the parts: for a link `L` with
//! an inertial, the coordinate `L_mass_coord` (the frame origin, or a frame point at the COM)
//! carries the point mass `L_mass`; if its inertia is non-zero, `L_inertia_coord` (the frame's
//! angular velocity) carries `L_inertia`. A missing `<origin>` inside `<inertial>` is the
//! identity. `<dynamics>`, `<transmission>`, `<gazebo>` and `<mimic>` are not modelled.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::component::Component;
use crate::coordinate::Coordinate;
use crate::error::{Error, Result};
use crate::joint::{Joint, JointKind, JointLimits};
use crate::math::{rpy, Mat3, Pose, Vec3};
use crate::mechanism::Mechanism;

/// Geometry of a visual or collision element.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A box with full side lengths (m).
    Box {
        /// Side lengths (m).
        size: Vec3,
    },
    /// A cylinder along local z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// A capsule along local z.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part (m).
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A mesh file.
    Mesh {
        /// The filename as written in the URDF.
        uri: String,
        /// The file, when it could be resolved (see [`resolve_package_uri`]).
        resolved: Option<PathBuf>,
        /// Scale per axis.
        scale: Vec3,
    },
}

/// One visual or collision element of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryElement {
    /// Pose in the link frame.
    pub origin: Pose,
    /// The geometry.
    pub geometry: Geometry,
}

/// Geometry of one link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkGeometry {
    /// Link (frame) name.
    pub link: String,
    /// Visual elements.
    pub visuals: Vec<GeometryElement>,
    /// Collision elements.
    pub collisions: Vec<GeometryElement>,
}

/// Result of a URDF import.
#[derive(Clone, Debug)]
pub struct UrdfRobot {
    /// The mechanism, with inertial coordinates and components.
    pub mechanism: Mechanism,
    /// Link geometry, in link order.
    pub geometry: Vec<LinkGeometry>,
}

/// Where to find ROS packages for `package://` URIs.
#[derive(Clone, Debug, Default)]
pub struct PackageDirs {
    /// Explicit package name → directory.
    pub packages: HashMap<String, PathBuf>,
}

/// Reads a URDF file. Mesh `package://` URIs are resolved relative to the file.
pub fn read_urdf_file(path: impl AsRef<Path>, packages: &PackageDirs) -> Result<UrdfRobot> {
    let path = path.as_ref();
    let text = crate::text_file::read_text(path, crate::text_file::MAX_URDF_BYTES).map_err(|e| Error::Urdf {
        source_name: path.display().to_string(),
        message: e.to_string(),
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    read_urdf_str(&text, &path.display().to_string(), &base, packages)
}

/// Reads a URDF document; `source_name` names it in errors, `base_dir` anchors relative URIs.
pub fn read_urdf_str(text: &str, source_name: &str, base_dir: &Path, packages: &PackageDirs) -> Result<UrdfRobot> {
    let err = |message: String| Error::Urdf {
        source_name: source_name.to_owned(),
        message,
    };
    let robot = std::panic::catch_unwind(|| urdf_rs::read_from_string(text))
        .map_err(|_| err("the URDF parser panicked on this document".into()))?
        .map_err(|e| err(e.to_string()))?;
    if robot.links.is_empty() {
        return Err(err("no <link>".into()));
    }
    // The root is the link that is nobody's child.
    let children: std::collections::HashSet<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !children.contains(n))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => {
            return Err(err(format!(
                "every link is a child of some joint (cycle through link '{}')",
                robot.links[0].name
            )))
        }
        many => return Err(err(format!("several root links: {many:?}"))),
    };
    let mut mechanism = Mechanism::new(robot.name.clone(), root);
    for link in &robot.links {
        if link.name != root {
            mechanism.add_frame(link.name.clone());
        }
    }
    for j in &robot.joints {
        let jerr = |m: String| err(format!("joint '{}': {m}", j.name));
        let axis = Vec3::from(j.axis.xyz.0);
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Rigid,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::revolute(axis),
            urdf_rs::JointType::Prismatic => JointKind::prismatic(axis),
            ref other => return Err(jerr(format!("joint type {other:?} is not supported"))),
        };
        if kind.dof() == 1 && !(axis.norm() > 1e-12 && axis.iter().all(|v| v.is_finite())) {
            return Err(jerr(format!("axis {:?} must be non-zero", j.axis.xyz.0)));
        }
        let origin = pose(&j.origin);
        if !origin.translation.iter().chain(origin.rotation.iter()).all(|v| v.is_finite()) {
            return Err(jerr("origin must be finite".into()));
        }
        let mut joint = Joint::new(j.parent.link.clone(), j.child.link.clone(), kind).with_origin(origin);
        let limited = matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic);
        let l = &j.limit;
        // urdf-rs fills a missing <limit> with zeros; the URDF spec requires one here.
        if limited && l.lower == 0.0 && l.upper == 0.0 && l.effort == 0.0 && l.velocity == 0.0 {
            return Err(jerr(format!(
                "a {} joint needs a <limit> element",
                format!("{:?}", j.joint_type).to_lowercase()
            )));
        }
        if limited && l.lower.is_finite() && l.upper.is_finite() {
            if l.lower > l.upper {
                return Err(jerr(format!("limit lower {} > upper {}", l.lower, l.upper)));
            }
            joint = joint.with_limits(JointLimits {
                lower: l.lower,
                upper: l.upper,
                effort: l.effort,
                velocity: l.velocity,
            });
        }
        mechanism.add_joint(j.name.clone(), joint);
    }
    let mut geometry = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        let lerr = |m: String| err(format!("link '{}': {m}", link.name));
        let inertial = &link.inertial;
        let mass = inertial.mass.value;
        if !mass.is_finite() || mass < 0.0 {
            return Err(lerr(format!("mass must be finite and ≥ 0, got {mass}")));
        }
        if mass > 0.0 {
            let com = pose(&inertial.origin);
            let mass_coord = format!("{}_mass_coord", link.name);
            let coordinate = if com.translation == Vec3::zeros() {
                Coordinate::frame_origin(link.name.clone())
            } else {
                Coordinate::frame_point(link.name.clone(), com.translation)
            };
            mechanism.add_coordinate(mass_coord.clone(), coordinate);
            mechanism.add_component(format!("{}_mass", link.name), Component::point_mass(mass_coord, mass));
            let i = &inertial.inertia;
            let local = Mat3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
            if !local.iter().all(|v| v.is_finite()) {
                return Err(lerr("inertia must be finite".into()));
            }
            if local.iter().any(|v| *v != 0.0) {
                let in_link = com.rotation * local * com.rotation.transpose();
                let coord = format!("{}_inertia_coord", link.name);
                mechanism.add_coordinate(coord.clone(), Coordinate::frame_angular_velocity(link.name.clone()));
                mechanism.add_component(format!("{}_inertia", link.name), Component::inertia(coord, in_link));
            }
        }
        let convert = |origin: &urdf_rs::Pose, g: &urdf_rs::Geometry| GeometryElement {
            origin: pose(origin),
            geometry: match g {
                urdf_rs::Geometry::Box { size } => Geometry::Box { size: Vec3::from(size.0) },
                urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                    radius: *radius,
                    length: *length,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                    radius: *radius,
                    length: *length,
                },
                urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: *radius },
                urdf_rs::Geometry::Mesh { filename, scale } => Geometry::Mesh {
                    uri: filename.clone(),
                    resolved: resolve_package_uri(filename, base_dir, packages).ok(),
                    scale: scale.as_ref().map(|s| Vec3::from(s.0)).unwrap_or(Vec3::repeat(1.0)),
                },
            },
        };
        geometry.push(LinkGeometry {
            link: link.name.clone(),
            visuals: link.visual.iter().map(|v| convert(&v.origin, &v.geometry)).collect(),
            collisions: link.collision.iter().map(|c| convert(&c.origin, &c.geometry)).collect(),
        });
    }
    Ok(UrdfRobot { mechanism, geometry })
}

fn pose(p: &urdf_rs::Pose) -> Pose {
    Pose {
        rotation: rpy(p.rpy.0[0], p.rpy.0[1], p.rpy.0[2]),
        translation: Vec3::from(p.xyz.0),
    }
}

/// Resolves a URDF filename: `package://<pkg>/<path>` through `packages`, or else by walking
/// up from `base_dir` to a directory named `<pkg>` or holding a `package.xml` whose `<name>` is
/// `<pkg>`; `file://` and plain paths are taken relative to `base_dir`. The file must exist.
/// (urdf-rs' own resolver shells out to ROS and panics without it.)
pub fn resolve_package_uri(uri: &str, base_dir: &Path, packages: &PackageDirs) -> Result<PathBuf> {
    let not_found = || Error::Package {
        uri: uri.to_owned(),
        searched: base_dir.to_path_buf(),
    };
    let candidate = if let Some(rest) = uri.strip_prefix("package://") {
        let (package, relative) = rest.split_once('/').ok_or_else(not_found)?;
        let dir = packages
            .packages
            .get(package)
            .cloned()
            .or_else(|| find_package(package, base_dir))
            .ok_or_else(not_found)?;
        dir.join(relative)
    } else if let Some(path) = uri.strip_prefix("file://") {
        base_dir.join(path)
    } else {
        base_dir.join(uri)
    };
    if candidate.exists() {
        Ok(candidate)
    } else {
        Err(not_found())
    }
}

fn find_package(package: &str, start: &Path) -> Option<PathBuf> {
    let mut dir = Some(start);
    while let Some(d) = dir {
        if d.file_name().is_some_and(|n| n == package) {
            return Some(d.to_path_buf());
        }
        let manifest = d.join("package.xml");
        if let Ok(text) = std::fs::read_to_string(&manifest) {
            if text.contains(&format!("<name>{package}</name>")) {
                return Some(d.to_path_buf());
            }
        }
        dir = d.parent();
    }
    None
}

//! Small fixed-size math helpers on top of nalgebra (all allocation-free).

pub use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A 3-vector in metres (or rad/s, N, ... depending on context).
pub type Vec3 = Vector3<f64>;
/// A 3×3 matrix (rotation, inertia, stiffness).
pub type Mat3 = Matrix3<f64>;

/// Rotation matrix of `angle` (rad) about the unit `axis` (Rodrigues' formula).
#[inline]
pub fn axis_angle(axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Mat3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

/// URDF roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll).
pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Mat3 {
    *Rotation3::from_euler_angles(roll, pitch, yaw).matrix()
}

/// The skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
#[inline]
pub fn skew(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A rigid transform as (rotation matrix, translation): `x_parent = R x_child + t`.
///
/// Frames store rotation matrices rather than quaternions: every kinematic step rotates a few
/// vectors, and a matrix-vector product is cheaper than a quaternion sandwich.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation (orthonormal, det = +1).
    pub rotation: Mat3,
    /// Translation in metres.
    pub translation: Vec3,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        rotation: Mat3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vec3::new(0.0, 0.0, 0.0),
    };

    /// A pure translation.
    pub fn from_translation(t: Vec3) -> Self {
        Pose {
            rotation: Mat3::identity(),
            translation: t,
        }
    }

    /// URDF `<origin xyz rpy>`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy_angles: [f64; 3]) -> Self {
        Pose {
            rotation: rpy(rpy_angles[0], rpy_angles[1], rpy_angles[2]),
            translation: Vec3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// Composition `self · other`.
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    /// Applies the transform to a point.
    #[inline]
    pub fn transform_point(&self, p: &Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }
}

impl From<Isometry3<f64>> for Pose {
    fn from(iso: Isometry3<f64>) -> Self {
        Pose {
            rotation: *iso.rotation.to_rotation_matrix().matrix(),
            translation: iso.translation.vector,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_angle_matches_nalgebra() {
        let axis = Vec3::new(0.3, -0.5, 0.8).normalize();
        let r = axis_angle(&axis, 0.7);
        let expected = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.7);
        assert!((r - expected.matrix()).norm() < 1e-14);
    }

    #[test]
    fn rpy_is_z_y_x() {
        let r = rpy(0.1, 0.2, 0.3);
        let expected = axis_angle(&Vec3::z(), 0.3) * axis_angle(&Vec3::y(), 0.2) * axis_angle(&Vec3::x(), 0.1);
        assert!((r - expected).norm() < 1e-14);
    }
}

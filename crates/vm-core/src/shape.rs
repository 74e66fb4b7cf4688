//! Shape primitives used as object models, and their signed distance functions.
//!
//! Shapes are parry3d-f64 primitives. For the primitives (ball, cylinder, cuboid, capsule) the
//! signed distance, its gradient (the outward normal) and its Hessian are evaluated in closed form:
//! the Hessian is what gives a shape-distance coordinate its exact velocity-product acceleration,
//! and closed forms keep the real-time step cheap. Convex hulls use parry's GJK projection outside
//! and their face planes inside. The closed forms are checked against parry's own point queries in
//! the tests.
//!
//! Conventions: the distance is negative inside; a parry `Cylinder` has its axis along local **y**;
//! a capsule is re-expressed along local y about its segment's midpoint.

use crate::error::{Error, Result};
use crate::math::{Mat3, Pose, Vec3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
pub use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder};

/// A shape of an object model, at a pose given separately.
#[derive(Clone, Debug)]
pub enum Shape {
    /// A sphere of `radius` about the origin.
    Ball(Ball),
    /// A finite cylinder along local y: `Cylinder::new(half_height, radius)`.
    Cylinder(Cylinder),
    /// A box with `half_extents`.
    Cuboid(Cuboid),
    /// A capsule around a segment.
    Capsule(Capsule),
    /// A convex polyhedron (e.g. `ConvexPolyhedron::from_convex_hull(points)`).
    ConvexHull(ConvexPolyhedron),
}

impl Shape {
    /// A ball of `radius` (m).
    pub fn ball(radius: f64) -> Self {
        Shape::Ball(Ball { radius })
    }

    /// A cylinder of `radius` and `half_height` (m) along local y (parry's convention).
    pub fn cylinder(radius: f64, half_height: f64) -> Self {
        Shape::Cylinder(Cylinder { half_height, radius })
    }

    /// A box with the given half extents (m).
    pub fn cuboid(half_extents: Vec3) -> Self {
        Shape::Cuboid(Cuboid {
            half_extents: to_parry(&half_extents),
        })
    }

    /// A capsule along local y with `radius` and `half_height` of its segment (m).
    pub fn capsule_y(radius: f64, half_height: f64) -> Self {
        Shape::Capsule(Capsule::new_y(half_height, radius))
    }

    /// The convex hull of `points`, or an error if they are degenerate (coplanar, too few).
    pub fn convex_hull(points: &[Vec3]) -> Result<Self> {
        let pts: Vec<PVec> = points.iter().map(to_parry).collect();
        let hull = ConvexPolyhedron::from_convex_hull(&pts)
            .ok_or_else(|| Error::invalid("convex hull", "degenerate point set (coplanar or fewer than 4 points)"))?;
        check_hull_volume(&hull, "convex hull")?;
        Ok(Shape::ConvexHull(hull))
    }
}

/// The size parameters of a shape that can be changed at run time ([`crate::ShapeHandle`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeSize {
    /// Ball radius (m).
    Ball {
        /// Radius (m).
        radius: f64,
    },
    /// Cylinder radius and half height (m).
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half height along the axis (m).
        half_height: f64,
    },
    /// Box half extents (m).
    Cuboid {
        /// Half extents (m).
        half_extents: Vec3,
    },
    /// Capsule radius and segment half height (m).
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half length of the segment (m).
        half_height: f64,
    },
    /// Uniform scale of a convex hull (1 = as built).
    ConvexHull {
        /// Scale factor (> 0).
        scale: f64,
    },
}

impl ShapeSize {
    pub(crate) fn validate(&self, item: &str) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        let valid = match *self {
            ShapeSize::Ball { radius } => ok(radius),
            ShapeSize::Cylinder { radius, half_height } | ShapeSize::Capsule { radius, half_height } => ok(radius) && ok(half_height),
            ShapeSize::Cuboid { half_extents } => half_extents.iter().all(|v| ok(*v)),
            ShapeSize::ConvexHull { scale } => ok(scale),
        };
        if valid {
            Ok(())
        } else {
            Err(Error::invalid(
                item,
                format!("shape size must be finite and positive, got {self:?}"),
            ))
        }
    }

    fn same_kind(&self, other: &ShapeSize) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(other)
    }
}

/// A hull must enclose a volume: parry accepts coplanar points as a flat, two-faced polyhedron,
/// which has no inside.
fn check_hull_volume(hull: &ConvexPolyhedron, item: &str) -> Result<()> {
    let points: Vec<Vec3> = hull.points().iter().map(|v| from_parry(*v)).collect();
    let size = points.iter().map(|p| (p - points[0]).norm()).fold(0.0, f64::max);
    let thin = hull.faces().iter().all(|f| {
        let n = from_parry(f.normal);
        let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(n.dot(p)), hi.max(n.dot(p)))
        });
        hi - lo <= 1e-9 * size.max(f64::MIN_POSITIVE)
    });
    if hull.faces().len() < 4 || thin {
        return Err(Error::invalid(item, "degenerate point set (coplanar: the hull has no volume)"));
    }
    Ok(())
}

/// Immutable geometry of a convex hull, kept in the model.
#[derive(Clone, Debug)]
pub(crate) struct HullGeometry {
    pub polyhedron: ConvexPolyhedron,
    /// Face planes (outward unit normal, offset): inside ⇔ n·x ≤ offset for all faces.
    pub planes: Vec<(Vec3, f64)>,
    /// Tolerance for "a point lies on this plane" (relative to the hull size).
    pub tolerance: f64,
}

/// A compiled shape: its size (run-time settable), its pose in the world (settable) and the
/// intrinsic transform that puts a capsule's segment on the local y axis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShapeState {
    pub size: ShapeSize,
    /// The pose in the world (set with [`ShapeState::set_pose`]).
    pose: Pose,
    intrinsic: Pose,
    /// `pose ∘ intrinsic`, the shape frame in the world: composed when the pose is set, not
    /// in every evaluation of the distance.
    world: Pose,
    /// Index into the model's hull list (convex hulls only).
    pub hull: usize,
}

impl ShapeState {
    /// The pose in the world.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Sets the pose in the world.
    pub fn set_pose(&mut self, pose: Pose) {
        self.pose = pose;
        self.world = pose.compose(&self.intrinsic);
    }

    pub fn set_size(&mut self, size: ShapeSize, item: &str) -> Result<()> {
        if !size.same_kind(&self.size) {
            return Err(Error::Handle {
                message: format!("{item}: size {size:?} does not fit shape {:?}", self.size),
            });
        }
        size.validate(item)?;
        self.size = size;
        Ok(())
    }
}

/// Splits a builder shape into its run-time state and (for hulls) immutable geometry.
pub(crate) fn compile_shape(shape: &Shape, pose: Pose, hulls: &mut Vec<HullGeometry>, item: &str) -> Result<ShapeState> {
    let mut state = ShapeState {
        size: ShapeSize::Ball { radius: 1.0 },
        pose,
        intrinsic: Pose::IDENTITY,
        world: Pose::IDENTITY,
        hull: usize::MAX,
    };
    match shape {
        Shape::Ball(b) => state.size = ShapeSize::Ball { radius: b.radius },
        Shape::Cylinder(c) => {
            state.size = ShapeSize::Cylinder {
                radius: c.radius,
                half_height: c.half_height,
            }
        }
        Shape::Cuboid(c) => {
            state.size = ShapeSize::Cuboid {
                half_extents: from_parry(c.half_extents),
            }
        }
        Shape::Capsule(c) => {
            let a = from_parry(c.segment.a);
            let b = from_parry(c.segment.b);
            let axis = b - a;
            let half_height = 0.5 * axis.norm();
            if half_height <= 0.0 || !half_height.is_finite() {
                return Err(Error::invalid(item, "capsule segment has zero length"));
            }
            let y = axis / (2.0 * half_height);
            let rotation = nalgebra::Rotation3::rotation_between(&Vec3::y(), &y)
                .unwrap_or_else(|| nalgebra::Rotation3::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI));
            state.intrinsic = Pose {
                rotation: *rotation.matrix(),
                translation: 0.5 * (a + b),
            };
            state.size = ShapeSize::Capsule {
                radius: c.radius,
                half_height,
            };
        }
        Shape::ConvexHull(p) => {
            check_hull_volume(p, item)?;
            let points: Vec<Vec3> = p.points().iter().map(|v| from_parry(*v)).collect();
            let size = points.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let planes = p
                .faces()
                .iter()
                .map(|f| {
                    let n = from_parry(f.normal);
                    let offset = points.iter().map(|v| n.dot(v)).fold(f64::NEG_INFINITY, f64::max);
                    (n, offset)
                })
                .collect();
            state.hull = hulls.len();
            hulls.push(HullGeometry {
                polyhedron: p.clone(),
                planes,
                tolerance: 1e-9 * size.max(1e-3),
            });
            state.size = ShapeSize::ConvexHull { scale: 1.0 };
        }
    }
    state.size.validate(item)?;
    state.set_pose(pose);
    Ok(state)
}

/// Signed distance in the shape's local frame: (distance, unit outward gradient, Hessian).
/// The Hessian is exact wherever the distance is twice differentiable (everywhere except the
/// measure-zero medial set inside, and the axis of round shapes where it is bounded here).
pub(crate) fn signed_distance_local(state: &ShapeState, hulls: &[HullGeometry], x: &Vec3) -> (f64, Vec3, Mat3) {
    match state.size {
        ShapeSize::Ball { radius } => ball(radius, x),
        ShapeSize::Cylinder { radius, half_height } => cylinder(radius, half_height, x),
        ShapeSize::Cuboid { half_extents } => cuboid(&half_extents, x),
        ShapeSize::Capsule { radius, half_height } => {
            let yc = x.y.clamp(-half_height, half_height);
            let (d, n, h) = ball(radius, &Vec3::new(x.x, x.y - yc, x.z));
            if x.y.abs() < half_height {
                // Along the straight part there is no curvature along the axis.
                let rho = d + radius;
                let h_side = if rho > TINY {
                    (Mat3::identity() - n * n.transpose() - Vec3::y() * Vec3::y().transpose()) / rho
                } else {
                    Mat3::zeros()
                };
                (d, n, h_side)
            } else {
                (d, n, h)
            }
        }
        ShapeSize::ConvexHull { scale } => {
            let hull = &hulls[state.hull];
            let (d, n, h) = convex_hull(hull, &(x / scale));
            (d * scale, n, h / scale)
        }
    }
}

const TINY: f64 = 1e-12;

fn ball(radius: f64, x: &Vec3) -> (f64, Vec3, Mat3) {
    let rho = x.norm();
    if rho < TINY {
        return (-radius, Vec3::y(), Mat3::zeros());
    }
    let n = x / rho;
    (rho - radius, n, (Mat3::identity() - n * n.transpose()) / rho)
}

fn cylinder(radius: f64, half_height: f64, x: &Vec3) -> (f64, Vec3, Mat3) {
    let rho = (x.x * x.x + x.z * x.z).sqrt();
    let (e_rho, azimuthal) = if rho > TINY {
        let e = Vec3::new(x.x / rho, 0.0, x.z / rho);
        let e_phi = Vec3::new(-e.z, 0.0, e.x);
        (e, e_phi * e_phi.transpose())
    } else {
        (Vec3::x(), Mat3::zeros())
    };
    let sign_y = if x.y >= 0.0 { 1.0 } else { -1.0 };
    let e_y = Vec3::new(0.0, sign_y, 0.0);
    let dr = rho - radius;
    let dy = x.y.abs() - half_height;
    let inv_rho = if rho > TINY { 1.0 / rho } else { 0.0 };
    if dr > 0.0 && dy > 0.0 {
        // Closest point on the rim circle.
        let d = (dr * dr + dy * dy).sqrt();
        let n = (dr * e_rho + dy * e_y) / d;
        let in_plane = e_rho * e_rho.transpose() + e_y * e_y.transpose() - n * n.transpose();
        (d, n, in_plane / d + azimuthal * (dr * inv_rho / d))
    } else if dr > 0.0 || (dy <= 0.0 && dr > dy) {
        // Side (outside, or inside nearer the side than a cap).
        (dr, e_rho, azimuthal * inv_rho)
    } else {
        (dy, e_y, Mat3::zeros())
    }
}

fn cuboid(half_extents: &Vec3, x: &Vec3) -> (f64, Vec3, Mat3) {
    let q = x.abs() - half_extents;
    if q.iter().any(|v| *v > 0.0) {
        let mut w = Vec3::zeros();
        let mut projector = Mat3::zeros();
        for i in 0..3 {
            if q[i] > 0.0 {
                w[i] = q[i] * x[i].signum();
                projector[(i, i)] = 1.0;
            }
        }
        let d = w.norm();
        let n = w / d;
        (d, n, (projector - n * n.transpose()) / d)
    } else {
        let i = q.imax();
        let mut n = Vec3::zeros();
        n[i] = if x[i] >= 0.0 { 1.0 } else { -1.0 };
        (q[i], n, Mat3::zeros())
    }
}

fn convex_hull(hull: &HullGeometry, x: &Vec3) -> (f64, Vec3, Mat3) {
    let (mut best, mut best_n) = (f64::NEG_INFINITY, Vec3::z());
    for (n, offset) in &hull.planes {
        let s = n.dot(x) - offset;
        if s > best {
            best = s;
            best_n = *n;
        }
    }
    if best <= 0.0 {
        return (best, best_n, Mat3::zeros());
    }
    let projection = hull.polyhedron.project_local_point(to_parry(x), true);
    let p = from_parry(projection.point);
    let v = x - p;
    let d = v.norm();
    if d < TINY {
        return (0.0, best_n, Mat3::zeros());
    }
    let n = v / d;
    // Which feature is closest decides the curvature: a face (flat), an edge (curved around the
    // edge direction) or a vertex (spherical).
    let mut active = [Vec3::zeros(); 2];
    let mut count = 0;
    for (normal, offset) in &hull.planes {
        if normal.dot(&p) - offset > -hull.tolerance {
            if count < 2 {
                active[count] = *normal;
            }
            count += 1;
        }
    }
    let h = match count {
        0 | 1 => Mat3::zeros(),
        2 => {
            let e = active[0].cross(&active[1]);
            let e = if e.norm() > TINY { e.normalize() } else { Vec3::zeros() };
            (Mat3::identity() - n * n.transpose() - e * e.transpose()) / d
        }
        _ => (Mat3::identity() - n * n.transpose()) / d,
    };
    (d, n, h)
}

/// World-frame signed distance of point `x`: (distance, outward normal in world, Hessian in
/// the shape frame, world→shape rotation).
#[inline]
pub(crate) fn signed_distance_world(state: &ShapeState, hulls: &[HullGeometry], x: &Vec3) -> (f64, Vec3, Mat3, Mat3) {
    let pose = &state.world;
    let local = pose.rotation.transpose() * (x - pose.translation);
    let (d, n, h) = signed_distance_local(state, hulls, &local);
    (d, pose.rotation * n, h, pose.rotation)
}

#[inline]
pub(crate) fn to_parry(v: &Vec3) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

#[inline]
pub(crate) fn from_parry(v: PVec) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn parry_signed_distance(shape: &Shape, x: &Vec3) -> f64 {
        let p = to_parry(x);
        let (proj, inside) = match shape {
            Shape::Ball(s) => (s.project_local_point(p, false).point, s.contains_local_point(p)),
            Shape::Cylinder(s) => (s.project_local_point(p, false).point, s.contains_local_point(p)),
            Shape::Cuboid(s) => (s.project_local_point(p, false).point, s.contains_local_point(p)),
            Shape::Capsule(s) => (s.project_local_point(p, false).point, s.contains_local_point(p)),
            Shape::ConvexHull(s) => (s.project_local_point(p, true).point, s.contains_local_point(p)),
        };
        let d = (from_parry(proj) - x).norm();
        if inside {
            -d
        } else {
            d
        }
    }

    fn shapes() -> Vec<Shape> {
        let cube: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { -0.02 } else { 0.03 },
                    if i & 2 == 0 { -0.01 } else { 0.02 },
                    if i & 4 == 0 { -0.04 } else { 0.01 },
                )
            })
            .chain([Vec3::new(0.0, 0.0, 0.05)])
            .collect();
        vec![
            Shape::ball(0.03),
            Shape::cylinder(0.025, 0.05),
            Shape::cuboid(Vec3::new(0.01, 0.03, 0.05)),
            Shape::capsule_y(0.015, 0.04),
            Shape::convex_hull(&cube).unwrap(),
        ]
    }

    #[test]
    fn closed_forms_agree_with_parry() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut hulls = Vec::new();
        for shape in shapes() {
            let state = compile_shape(&shape, Pose::IDENTITY, &mut hulls, "test").unwrap();
            for _ in 0..2000 {
                let x = Vec3::new(
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                );
                let (d, n, _) = signed_distance_local(&state, &hulls, &x);
                let reference = parry_signed_distance(&shape, &x);
                // Parry's hull projection for interior points is skipped (solid=true); compare
                // hull distances outside only.
                if matches!(shape, Shape::ConvexHull(_)) && reference <= 0.0 {
                    assert!(d <= 1e-12);
                    continue;
                }
                assert!((d - reference).abs() < 1e-9, "{shape:?} at {x:?}: {d} vs {reference}");
                assert!((n.norm() - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut hulls = Vec::new();
        let h = 1e-7;
        for shape in shapes() {
            let state = compile_shape(&shape, Pose::IDENTITY, &mut hulls, "test").unwrap();
            let mut checked = 0;
            while checked < 300 {
                let x = Vec3::new(
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                );
                let (_, n, hess) = signed_distance_local(&state, &hulls, &x);
                let mut fd_grad = Vec3::zeros();
                let mut fd_hess = Mat3::zeros();
                for i in 0..3 {
                    let mut e = Vec3::zeros();
                    e[i] = h;
                    let (dp, np, _) = signed_distance_local(&state, &hulls, &(x + e));
                    let (dm, nm, _) = signed_distance_local(&state, &hulls, &(x - e));
                    fd_grad[i] = (dp - dm) / (2.0 * h);
                    fd_hess.set_column(i, &((np - nm) / (2.0 * h)));
                }
                // Skip points within a few h of a non-smooth set (medial axis, feature borders).
                if (fd_hess - fd_hess.transpose()).norm() > 1e-3 || (fd_grad - n).norm() > 1e-5 {
                    continue;
                }
                assert!((fd_grad - n).norm() < 1e-6, "{shape:?} gradient at {x:?}");
                assert!(
                    (fd_hess - hess).norm() < 1e-4 * (1.0 + hess.norm()),
                    "{shape:?} hessian at {x:?}: {hess} vs {fd_hess}"
                );
                checked += 1;
            }
        }
    }
}

//! Property tests of every coordinate type, at random configurations and velocities:
//!
//! 1. ż = J q̇ (the Jacobian block, on its pattern of global dofs, against the velocity);
//! 2. ż against central finite differences of z along q(t) = q + q̇ t (coordinates with a
//!    configuration);
//! 3. the velocity-product acceleration α = J̇ q̇ against central finite differences of ż along
//!    the same path with q̇ held constant (q̈ = 0).
//!
//! The differences are fourth-order (steps ±H, ±2H with H = 1e-6 s), so the tolerances can be
//! tight (1e-7 + 1e-6 · scale) even where a distance field curves sharply. How many mutants
//! of the kinematics, coordinates and shape distances these tests kill is measured by
//! `scripts/mutants.sh vm-core` (cargo-mutants; it lists the survivors), not claimed here.
//!
//! Every coordinate of each model is checked at every sample; shape distances skip the samples
//! that land within [`SHAPE_MARGIN`] of a non-smooth set of the distance field (counted, and
//! bounded), and their values are compared with independent closed forms. Frame angular
//! velocities are additionally checked against finite differences of the frame rotation.

use std::collections::HashMap;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use vm_core::math::rpy;
use vm_core::{
    read_urdf_file, robot, update_all, virtual_mechanism, Component, Coordinate, CubicSpline, Data, Joint, JointKind, Mat3, Mechanism,
    Model, PackageDirs, Pose, Shape, ShapeSize, System, Vec3, NORM_EPSILON,
};

/// Finite-difference step (time along q(t) = q + q̇ t, s).
const H: f64 = 1e-6;
/// Tolerances of the finite-difference comparisons: |a − b| ≤ FD_ABS + FD_REL · scale.
const FD_ABS: f64 = 1e-7;
const FD_REL: f64 = 1e-6;
/// ż = J q̇ holds to round-off.
const JAC_ABS: f64 = 1e-10;
const JAC_REL: f64 = 1e-10;
/// Samples closer than this (m, in the shape frame) to a non-smooth set of a distance field are
/// skipped.
const SHAPE_MARGIN: f64 = 1e-4;
/// Shape-distance values against the closed forms of this file.
const DISTANCE_TOL: f64 = 1e-9;

// ---------------------------------------------------------------------------------------------
// Reference geometry: independent signed distances and distances to the non-smooth sets.
// ---------------------------------------------------------------------------------------------

/// A convex polyhedron given by its vertices (in general position), with face planes found by
/// brute force: (outward unit normal, offset), inside ⇔ n·x ≤ offset for all planes.
#[derive(Clone, Debug)]
struct HullRef {
    points: Vec<Vec3>,
    planes: Vec<(Vec3, f64)>,
}

impl HullRef {
    fn new(points: Vec<Vec3>) -> Self {
        let n = points.len();
        let mut planes: Vec<(Vec3, f64)> = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let normal = (points[j] - points[i]).cross(&(points[k] - points[i]));
                    if normal.norm() < 1e-12 {
                        continue;
                    }
                    let normal = normal.normalize();
                    let offset = normal.dot(&points[i]);
                    let sides: Vec<f64> = points.iter().map(|p| normal.dot(p) - offset).collect();
                    let plane = if sides.iter().all(|s| *s <= 1e-12) {
                        (normal, offset)
                    } else if sides.iter().all(|s| *s >= -1e-12) {
                        (-normal, -offset)
                    } else {
                        continue;
                    };
                    if !planes.iter().any(|(m, _)| m.dot(&plane.0) > 1.0 - 1e-9) {
                        planes.push(plane);
                    }
                }
            }
        }
        assert!(planes.len() >= 4, "degenerate reference hull");
        HullRef { points, planes }
    }

    fn plane_values(&self, x: &Vec3) -> Vec<f64> {
        self.planes.iter().map(|(n, o)| n.dot(x) - o).collect()
    }

    fn feasible(&self, p: &Vec3) -> bool {
        self.planes.iter().all(|(n, o)| n.dot(p) - o <= 1e-10)
    }

    /// Closest point of the hull to an outside point: the nearest feasible projection onto the
    /// intersection of 1, 2 or 3 face planes (a face, an edge or a vertex).
    fn closest(&self, x: &Vec3) -> Vec3 {
        let mut best: Option<(f64, Vec3)> = None;
        let mut consider = |p: Vec3| {
            if self.feasible(&p) {
                let d = (x - p).norm();
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, p));
                }
            }
        };
        let np = self.planes.len();
        for a in 0..np {
            let (na, oa) = self.planes[a];
            consider(x - na * (na.dot(x) - oa));
            for b in a + 1..np {
                let (nb, ob) = self.planes[b];
                let c = na.dot(&nb);
                let det = 1.0 - c * c;
                if det > 1e-12 {
                    let (r1, r2) = (na.dot(x) - oa, nb.dot(x) - ob);
                    let (alpha, beta) = ((r1 - c * r2) / det, (r2 - c * r1) / det);
                    consider(x - na * alpha - nb * beta);
                }
                for &(nc, oc) in &self.planes[b + 1..] {
                    let m = Mat3::new(na.x, na.y, na.z, nb.x, nb.y, nb.z, nc.x, nc.y, nc.z);
                    if m.determinant().abs() > 1e-9 {
                        consider(m.try_inverse().unwrap() * Vec3::new(oa, ob, oc));
                    }
                }
            }
        }
        best.expect("some face projection is feasible").1
    }

    fn distance(&self, x: &Vec3) -> f64 {
        let s = self.plane_values(x).into_iter().fold(f64::NEG_INFINITY, f64::max);
        if s <= 0.0 {
            s
        } else {
            (x - self.closest(x)).norm()
        }
    }

    /// Distance-like margin to the non-smooth sets: inside, the set where two face planes tie;
    /// outside, the borders between the face, edge and vertex regions; and the surface.
    fn margin(&self, x: &Vec3) -> f64 {
        let mut s = self.plane_values(x);
        s.sort_by(|a, b| b.partial_cmp(a).unwrap());
        if s[0] <= 0.0 {
            return (s[0] - s[1]).min(-s[0]);
        }
        let p = self.closest(x);
        let d = (x - p).norm();
        let active: Vec<usize> = (0..self.planes.len())
            .filter(|&j| (self.planes[j].0.dot(&p) - self.planes[j].1).abs() < 1e-9)
            .collect();
        let slack = (0..self.planes.len())
            .filter(|j| !active.contains(j))
            .map(|j| self.planes[j].1 - self.planes[j].0.dot(&p))
            .fold(f64::INFINITY, f64::min);
        match active.len() {
            0 => unreachable!("the closest point lies on the boundary"),
            1 => d.min(slack),
            2 => {
                let (na, nb) = (self.planes[active[0]].0, self.planes[active[1]].0);
                let c = na.dot(&nb);
                let det = 1.0 - c * c;
                let (r1, r2) = (na.dot(&(x - p)), nb.dot(&(x - p)));
                let (la, lb) = ((r1 - c * r2) / det, (r2 - c * r1) / det);
                d.min(slack).min(la).min(lb)
            }
            _ => {
                let cone = self
                    .points
                    .iter()
                    .filter(|w| (*w - p).norm() > 1e-9)
                    .map(|w| -(x - p).dot(&(w - p)) / (w - p).norm())
                    .fold(f64::INFINITY, f64::min);
                d.min(cone)
            }
        }
    }
}

/// The shapes under test, with independent signed distances.
#[derive(Clone, Debug)]
enum Geom {
    Ball {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        half_height: f64,
    },
    Cuboid {
        half_extents: Vec3,
    },
    Capsule {
        radius: f64,
        half_height: f64,
    },
    /// A capsule around an arbitrary segment (its intrinsic transform is not the identity).
    Segment {
        a: Vec3,
        b: Vec3,
        radius: f64,
    },
    Hull {
        hull: HullRef,
        scale: f64,
    },
}

impl Geom {
    fn all() -> Vec<(&'static str, Geom)> {
        let mut rng = StdRng::seed_from_u64(12345);
        let points: Vec<Vec3> = (0..11)
            .map(|_| {
                let u = random_unit(&mut rng);
                Vec3::new(0.015, -0.01, 0.02) + Vec3::new(0.08 * u.x, 0.06 * u.y, 0.1 * u.z)
            })
            .collect();
        vec![
            ("ball", Geom::Ball { radius: 0.06 }),
            (
                "cylinder",
                Geom::Cylinder {
                    radius: 0.05,
                    half_height: 0.08,
                },
            ),
            (
                "cuboid",
                Geom::Cuboid {
                    half_extents: Vec3::new(0.04, 0.07, 0.1),
                },
            ),
            (
                "capsule",
                Geom::Capsule {
                    radius: 0.04,
                    half_height: 0.07,
                },
            ),
            (
                "tilted_capsule",
                Geom::Segment {
                    a: Vec3::new(-0.03, 0.02, -0.05),
                    b: Vec3::new(0.05, -0.01, 0.04),
                    radius: 0.03,
                },
            ),
            (
                // Exactly antiparallel to local y: the intrinsic rotation's fallback branch.
                "flipped_capsule",
                Geom::Segment {
                    a: Vec3::new(0.01, 0.06, -0.02),
                    b: Vec3::new(0.01, -0.04, -0.02),
                    radius: 0.035,
                },
            ),
            (
                "hull",
                Geom::Hull {
                    hull: HullRef::new(points),
                    scale: 1.0,
                },
            ),
        ]
    }

    fn shape(&self) -> Shape {
        match self {
            Geom::Ball { radius } => Shape::ball(*radius),
            Geom::Cylinder { radius, half_height } => Shape::cylinder(*radius, *half_height),
            Geom::Cuboid { half_extents } => Shape::cuboid(*half_extents),
            Geom::Capsule { radius, half_height } => Shape::capsule_y(*radius, *half_height),
            Geom::Segment { a, b, radius } => Shape::Capsule(vm_core::shape::Capsule::new(
                [a.x, a.y, a.z].into(),
                [b.x, b.y, b.z].into(),
                *radius,
            )),
            Geom::Hull { hull, .. } => Shape::convex_hull(&hull.points).unwrap(),
        }
    }

    /// A bounding radius about the local origin.
    fn extent(&self) -> f64 {
        match self {
            Geom::Ball { radius } => *radius,
            Geom::Cylinder { radius, half_height } => radius.hypot(*half_height),
            Geom::Cuboid { half_extents } => half_extents.norm(),
            Geom::Capsule { radius, half_height } => radius + half_height,
            Geom::Segment { a, b, radius } => a.norm().max(b.norm()) + radius,
            Geom::Hull { hull, scale } => scale * hull.points.iter().map(|p| p.norm()).fold(0.0, f64::max),
        }
    }

    /// Signed distance of a point in the shape frame (negative inside).
    fn distance(&self, x: &Vec3) -> f64 {
        match self {
            Geom::Ball { radius } => x.norm() - radius,
            Geom::Cylinder { radius, half_height } => {
                let dr = x.x.hypot(x.z) - radius;
                let dy = x.y.abs() - half_height;
                dr.max(dy).min(0.0) + dr.max(0.0).hypot(dy.max(0.0))
            }
            Geom::Cuboid { half_extents } => {
                let q = x.abs() - half_extents;
                q.max().min(0.0) + q.map(|v| v.max(0.0)).norm()
            }
            Geom::Capsule { radius, half_height } => {
                let yc = x.y.clamp(-half_height, *half_height);
                Vec3::new(x.x, x.y - yc, x.z).norm() - radius
            }
            Geom::Segment { a, b, radius } => {
                let axis = b - a;
                let t = ((x - a).dot(&axis) / axis.norm_squared()).clamp(0.0, 1.0);
                (x - (a + t * axis)).norm() - radius
            }
            Geom::Hull { hull, scale } => scale * hull.distance(&(x / *scale)),
        }
    }

    /// A lower estimate of the distance of `x` (shape frame) to the non-smooth sets of the
    /// signed distance (its medial set inside, the borders between its smooth pieces outside,
    /// the axis of round shapes); conservative: a few smooth places are also reported close.
    fn margin(&self, x: &Vec3) -> f64 {
        match self {
            Geom::Ball { .. } => x.norm(),
            Geom::Cylinder { radius, half_height } => {
                let rho = x.x.hypot(x.z);
                let (dr, dy) = (rho - radius, x.y.abs() - half_height);
                let mut m = rho.min(x.y.abs()).min(dr.abs()).min(dy.abs());
                if dr <= 0.0 && dy <= 0.0 {
                    m = m.min((dr - dy).abs());
                }
                m
            }
            Geom::Cuboid { half_extents } => {
                let q = x.abs() - half_extents;
                let mut m = q.abs().min().min(x.abs().min());
                if q.max() <= 0.0 {
                    let mut sorted: Vec<f64> = q.iter().copied().collect();
                    sorted.sort_by(|a, b| b.partial_cmp(a).unwrap());
                    m = m.min(sorted[0] - sorted[1]);
                }
                m
            }
            Geom::Capsule { half_height, .. } => {
                let yc = x.y.clamp(-half_height, *half_height);
                (x.y.abs() - half_height).abs().min(Vec3::new(x.x, x.y - yc, x.z).norm())
            }
            Geom::Segment { a, b, .. } => {
                let axis = b - a;
                let length = axis.norm();
                let s = (x - a).dot(&axis) / length;
                let t = (s / length).clamp(0.0, 1.0);
                s.abs().min((s - length).abs()).min((x - (a + t * axis)).norm())
            }
            Geom::Hull { hull, scale } => scale * hull.margin(&(x / *scale)),
        }
    }
}

fn random_unit(rng: &mut StdRng) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

fn random_rotation(rng: &mut StdRng) -> Mat3 {
    let pi = std::f64::consts::PI;
    rpy(
        rng.random_range(-pi..pi),
        rng.random_range(-pi / 2.0..pi / 2.0),
        rng.random_range(-pi..pi),
    )
}

fn pose(r: [f64; 3], t: [f64; 3]) -> Pose {
    Pose {
        rotation: rpy(r[0], r[1], r[2]),
        translation: Vec3::new(t[0], t[1], t[2]),
    }
}

// ---------------------------------------------------------------------------------------------
// Test mechanisms.
// ---------------------------------------------------------------------------------------------

/// What a test knows about a model beyond the model itself (full names throughout).
#[derive(Default)]
struct Spec {
    /// q sampling range by joint name (default [−π, π]).
    ranges: HashMap<String, (f64, f64)>,
    /// Shape-distance coordinates.
    shapes: Vec<ShapeSpec>,
    /// (angular-velocity coordinate, its frame).
    omegas: Vec<(String, String)>,
    /// Coordinates that must exist (the types this model is meant to cover).
    expected: Vec<String>,
}

struct ShapeSpec {
    coord: String,
    point: String,
    geom: Geom,
    /// The pose given at compile time.
    pose: Pose,
}

fn rail_spline() -> CubicSpline {
    CubicSpline::new(&[
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.05, 0.03, 0.01),
        Vec3::new(0.10, -0.02, 0.04),
        Vec3::new(0.14, 0.01, 0.09),
        Vec3::new(0.16, 0.06, 0.12),
    ])
    .unwrap()
}

fn rail_range() -> (f64, f64) {
    // A little beyond both ends, where the rail continues along its end tangents.
    (-0.02, rail_spline().polyline_length() + 0.02)
}

/// A mechanism-level builder that records full names.
struct Builder<'a> {
    mech: Mechanism,
    prefix: &'a str,
    spec: &'a mut Spec,
}

impl Builder<'_> {
    fn joint(&mut self, name: &str, parent: &str, child: &str, kind: JointKind, origin: Pose) {
        match kind {
            JointKind::Prismatic { .. } => {
                self.spec.ranges.insert(format!("{}{name}", self.prefix), (-0.15, 0.15));
            }
            JointKind::Rail { .. } => {
                self.spec.ranges.insert(format!("{}{name}", self.prefix), rail_range());
            }
            _ => {}
        }
        self.mech.add_frame(child);
        self.mech.add_joint(name, Joint::new(parent, child, kind).with_origin(origin));
    }

    fn coord(&mut self, name: &str, c: Coordinate) {
        if let Coordinate::FrameAngularVelocity { frame } = &c {
            self.spec
                .omegas
                .push((format!("{}{name}", self.prefix), format!("{}{frame}", self.prefix)));
        }
        self.spec.expected.push(format!("{}{name}", self.prefix));
        self.mech.add_coordinate(name, c);
    }

    fn shapes(&mut self, tag: &str, point: &str) {
        for (kind, geom) in Geom::all() {
            let name = format!("{tag}_{kind}");
            let p = pose([0.3, -0.2, 0.5], [0.1, 0.2, 0.3]);
            self.mech
                .add_coordinate(name.clone(), Coordinate::shape_distance(point, geom.shape(), p));
            self.spec.expected.push(format!("{}{name}", self.prefix));
            self.spec.shapes.push(ShapeSpec {
                coord: format!("{}{name}", self.prefix),
                point: format!("{}{point}", self.prefix),
                geom,
                pose: p,
            });
        }
    }

    fn mass(&mut self, frame: &str, point: Vec3) {
        let coord = format!("{frame}_com");
        self.coord(&coord, Coordinate::frame_point(frame, point));
        self.mech.add_component(format!("{frame}_mass"), Component::point_mass(coord, 0.1));
    }
}

/// A serial chain: revolute joints on varied axes with non-identity origins, a prismatic joint,
/// a rail inside the chain (rotating parents, and a revolute joint after it), a rigid joint.
fn chain(prefix: &str, masses: bool, spec: &mut Spec) -> Mechanism {
    let mut b = Builder {
        mech: Mechanism::new("chain", "world"),
        prefix,
        spec,
    };
    b.joint(
        "j1",
        "world",
        "l1",
        JointKind::revolute(Vec3::new(0.3, -0.5, 0.8)),
        pose([0.1, -0.2, 0.3], [0.05, -0.02, 0.10]),
    );
    b.joint(
        "j2",
        "l1",
        "l2",
        JointKind::revolute(Vec3::x()),
        pose([0.4, 0.1, -0.2], [0.0, 0.12, 0.03]),
    );
    b.joint(
        "j3",
        "l2",
        "l3",
        JointKind::prismatic(Vec3::new(0.2, 1.0, -0.3)),
        pose([-0.3, 0.2, 0.5], [0.08, 0.0, 0.05]),
    );
    b.joint(
        "j4",
        "l3",
        "l4",
        JointKind::rail(rail_spline()),
        pose([0.2, 0.3, -0.1], [0.02, 0.03, 0.0]),
    );
    b.joint(
        "j5",
        "l4",
        "l5",
        JointKind::revolute(Vec3::new(0.0, 0.6, 0.8)),
        pose([-0.5, 0.25, 0.1], [0.0, 0.05, 0.07]),
    );
    b.joint("j6", "l5", "l6", JointKind::Rigid, pose([0.3, 0.0, 0.7], [0.06, 0.01, -0.02]));
    b.joint(
        "j7",
        "l6",
        "tip",
        JointKind::revolute(Vec3::new(-0.4, 0.2, 1.0)),
        pose([0.1, 0.6, -0.3], [0.03, 0.04, 0.05]),
    );

    b.coord("tip_origin", Coordinate::frame_origin("tip"));
    b.coord("tip_point", Coordinate::frame_point("tip", Vec3::new(0.03, -0.02, 0.05)));
    b.coord("l4_point", Coordinate::frame_point("l4", Vec3::new(0.01, 0.02, -0.03)));
    b.coord("l4_origin", Coordinate::frame_origin("l4"));
    b.coord("l5_point", Coordinate::frame_point("l5", Vec3::new(-0.02, 0.04, 0.01)));
    b.coord("tip_omega", Coordinate::frame_angular_velocity("tip"));
    b.coord("l4_omega", Coordinate::frame_angular_velocity("l4"));
    b.coord("l6_omega", Coordinate::frame_angular_velocity("l6"));
    for j in ["j1", "j2", "j3", "j4", "j5", "j7"] {
        b.coord(&format!("{j}_q"), Coordinate::joint_subspace(j));
    }
    b.coord("target", Coordinate::constant_vec3(Vec3::new(0.1, 0.2, 0.3)));
    b.coord("offset", Coordinate::constant(0.7));
    b.coord("tip_minus_target", Coordinate::difference("tip_point", "target"));
    b.coord("tip_minus_l4", Coordinate::difference("tip_point", "l4_point"));
    b.coord("tip_plus_l5", Coordinate::sum("tip_point", "l5_point"));
    b.coord("rail_plus_offset", Coordinate::sum("j4_q", "offset"));
    b.coord("rail_minus_j7", Coordinate::difference("j4_q", "j7_q"));
    b.coord("stack_tip_l4", Coordinate::stack("tip_point", "l4_point"));
    b.coord("stack_omega_rail", Coordinate::stack("tip_omega", "j4_q"));
    b.coord("slice_stack", Coordinate::slice("stack_tip_l4", &[5, 0, 3]));
    b.coord("slice_omega", Coordinate::slice("tip_omega", &[2, 0]));
    b.coord("tip_distance", Coordinate::norm("tip_minus_target"));
    b.coord("tip_l4_distance", Coordinate::norm("tip_minus_l4"));
    b.coord("slice_norm", Coordinate::norm("slice_stack"));
    b.coord("zero_vec", Coordinate::difference("tip_point", "tip_point"));
    b.coord("zero_norm", Coordinate::norm("zero_vec"));
    b.coord("rel_in_l5", Coordinate::rotated("tip_minus_l4", "l5"));
    b.coord("tip_in_l2", Coordinate::rotated("tip_point", "l2"));
    b.coord("l4_in_tip", Coordinate::rotated("l4_point", "tip"));
    b.shapes("sd_tip", "tip_point");
    b.shapes("sd_l4", "l4_point");
    if masses {
        for (f, p) in [
            ("l1", Vec3::new(0.01, 0.02, 0.03)),
            ("l2", Vec3::new(0.0, 0.05, 0.0)),
            ("l3", Vec3::new(0.02, 0.0, 0.01)),
            ("l4", Vec3::new(0.0, 0.0, 0.02)),
            ("l5", Vec3::new(0.03, 0.0, 0.0)),
            ("tip", Vec3::new(0.0, 0.01, 0.02)),
        ] {
            b.mass(f, p);
        }
    }
    b.mech
}

/// A branched tree: a base joint with three branches (revolute + prismatic; rail + two
/// revolutes; revolute).
fn tree(prefix: &str, spec: &mut Spec) -> Mechanism {
    let mut b = Builder {
        mech: Mechanism::new("tree", "world"),
        prefix,
        spec,
    };
    b.joint(
        "base_j",
        "world",
        "base",
        JointKind::revolute(Vec3::z()),
        pose([0.1, 0.0, 0.0], [0.0, 0.0, 0.1]),
    );
    b.joint(
        "a1_j",
        "base",
        "a1",
        JointKind::revolute(Vec3::new(0.2, 1.0, 0.1)),
        pose([0.0, 0.3, 0.2], [0.1, 0.0, 0.05]),
    );
    b.joint(
        "a2_j",
        "a1",
        "a2",
        JointKind::prismatic(Vec3::new(1.0, 0.3, 0.0)),
        pose([0.2, -0.1, 0.0], [0.05, 0.02, 0.0]),
    );
    b.joint("a_tip_j", "a2", "a_tip", JointKind::Rigid, pose([0.0, 0.0, 0.4], [0.04, 0.0, 0.01]));
    b.joint(
        "b_rail",
        "base",
        "b1",
        JointKind::rail(rail_spline()),
        pose([-0.4, 0.2, 0.9], [-0.05, 0.03, 0.02]),
    );
    b.joint(
        "b2_j",
        "b1",
        "b2",
        JointKind::revolute(Vec3::new(1.0, 1.0, 0.0)),
        pose([0.3, 0.3, -0.3], [0.0, 0.04, 0.02]),
    );
    b.joint(
        "b_tip_j",
        "b2",
        "b_tip",
        JointKind::revolute(Vec3::new(0.0, 1.0, 1.0)),
        pose([0.0, -0.4, 0.2], [0.06, 0.0, 0.0]),
    );
    b.joint(
        "c1_j",
        "base",
        "c1",
        JointKind::revolute(Vec3::x()),
        pose([0.5, 0.0, -0.6], [0.0, -0.08, 0.03]),
    );

    b.coord("a_tip_point", Coordinate::frame_point("a_tip", Vec3::new(0.02, 0.01, -0.03)));
    b.coord("b_tip_point", Coordinate::frame_point("b_tip", Vec3::new(-0.01, 0.03, 0.02)));
    b.coord("b1_origin", Coordinate::frame_origin("b1"));
    b.coord("c1_point", Coordinate::frame_point("c1", Vec3::new(0.0, 0.05, 0.02)));
    b.coord("a2_omega", Coordinate::frame_angular_velocity("a2"));
    b.coord("b_tip_omega", Coordinate::frame_angular_velocity("b_tip"));
    b.coord("b1_omega", Coordinate::frame_angular_velocity("b1"));
    for j in ["base_j", "a1_j", "a2_j", "b_rail", "b2_j", "b_tip_j", "c1_j"] {
        b.coord(&format!("{j}_q"), Coordinate::joint_subspace(j));
    }
    b.coord("a_minus_b", Coordinate::difference("a_tip_point", "b_tip_point"));
    b.coord("a_plus_c", Coordinate::sum("a_tip_point", "c1_point"));
    b.coord("rail_minus_c", Coordinate::difference("b_rail_q", "c1_j_q"));
    b.coord("ab_in_b2", Coordinate::rotated("a_minus_b", "b2"));
    b.coord("a_in_c1", Coordinate::rotated("a_tip_point", "c1"));
    b.coord("b_in_a2", Coordinate::rotated("b_tip_point", "a2"));
    b.coord("stack_a_c", Coordinate::stack("a_tip_point", "c1_point"));
    b.coord("stack_omegas", Coordinate::stack("a2_omega", "b_tip_omega"));
    b.coord("slice_a_c", Coordinate::slice("stack_a_c", &[4, 1]));
    b.coord("slice_omegas", Coordinate::slice("stack_omegas", &[0, 5, 3]));
    b.coord("ab_distance", Coordinate::norm("a_minus_b"));
    b.coord("c_height", Coordinate::constant(0.05));
    b.coord("c_z", Coordinate::slice("c1_point", &[2]));
    b.coord("c_above", Coordinate::difference("c_z", "c_height"));
    b.shapes("sd_a", "a_tip_point");
    b.shapes("sd_b", "b_tip_point");
    for (f, p) in [
        ("base", Vec3::new(0.02, 0.0, 0.0)),
        ("a1", Vec3::new(0.0, 0.02, 0.01)),
        ("a2", Vec3::new(0.01, 0.0, 0.0)),
        ("b1", Vec3::new(0.0, 0.0, 0.01)),
        ("b2", Vec3::new(0.02, 0.01, 0.0)),
        ("b_tip", Vec3::new(0.0, 0.0, 0.0)),
        ("c1", Vec3::new(0.0, 0.03, 0.0)),
    ] {
        b.mass(f, p);
    }
    b.mech
}

fn chain_case() -> (Model, Spec) {
    let mut spec = Spec::default();
    let vm = chain(vm_core::VIRTUAL_PREFIX, true, &mut spec);
    let model = System::virtual_only("chain", vm).compile().unwrap();
    (model, spec)
}

fn tree_case() -> (Model, Spec) {
    let mut spec = Spec::default();
    let vm = tree(vm_core::VIRTUAL_PREFIX, &mut spec);
    let model = System::virtual_only("tree", vm).compile().unwrap();
    (model, spec)
}

/// Robot: the chain (no inertances); virtual mechanism: the tree; system-level coordinates mix
/// both sides.
fn system_case() -> (Model, Spec) {
    let mut spec = Spec::default();
    let robot_mech = chain(vm_core::ROBOT_PREFIX, false, &mut spec);
    let vm = tree(vm_core::VIRTUAL_PREFIX, &mut spec);
    let mut sys = System::new("coupled", robot_mech, vm);
    let mut add = |name: &str, c: Coordinate, spec: &mut Spec| {
        if let Coordinate::FrameAngularVelocity { frame } = &c {
            spec.omegas.push((name.to_owned(), frame.clone()));
        }
        spec.expected.push(name.to_owned());
        sys.add_coordinate(name, c);
    };
    let (r, v) = (robot, virtual_mechanism);
    add("err", Coordinate::difference(r("tip_point"), v("a_tip_point")), &mut spec);
    add("err_b", Coordinate::difference(v("b_tip_point"), r("l4_point")), &mut spec);
    add("err_norm", Coordinate::norm("err"), &mut spec);
    add("err_in_robot_l5", Coordinate::rotated("err", r("l5")), &mut spec);
    add("err_in_vm_b2", Coordinate::rotated("err", v("b2")), &mut spec);
    add("robot_tip_in_vm_b_tip", Coordinate::rotated(r("tip_point"), v("b_tip")), &mut spec);
    add("sum_rv", Coordinate::sum(r("l4_point"), v("b_tip_point")), &mut spec);
    add("stack_rv", Coordinate::stack(r("tip_point"), v("a_tip_point")), &mut spec);
    add("stack_omega_rv", Coordinate::stack(r("tip_omega"), v("b_tip_point")), &mut spec);
    add("slice_rv", Coordinate::slice("stack_rv", &[1, 4, 5]), &mut spec);
    add("rails", Coordinate::difference(r("j4_q"), v("b_rail_q")), &mut spec);
    add("sys_target", Coordinate::constant_vec3(Vec3::new(-0.1, 0.05, 0.2)), &mut spec);
    add("err_minus_target", Coordinate::difference("err", "sys_target"), &mut spec);
    add("vm_omega_minus_robot", Coordinate::stack(v("b_tip_omega"), r("j7_q")), &mut spec);
    add("robot_tip_omega_alias", Coordinate::slice(r("tip_omega"), &[0, 1, 2]), &mut spec);
    add("robot_l6_origin", Coordinate::frame_origin(r("l6")), &mut spec);
    add("vm_a2_omega", Coordinate::frame_angular_velocity(v("a2")), &mut spec);
    for (kind, geom) in Geom::all() {
        let name = format!("sys_sd_{kind}");
        let p = pose([-0.4, 0.7, 0.1], [-0.2, 0.1, 0.25]);
        sys.add_coordinate(name.clone(), Coordinate::shape_distance("err_b", geom.shape(), p));
        spec.expected.push(name.clone());
        spec.shapes.push(ShapeSpec {
            coord: name,
            point: "err_b".into(),
            geom,
            pose: p,
        });
    }
    let model = sys.compile().unwrap();
    (model, spec)
}

// ---------------------------------------------------------------------------------------------
// The checker.
// ---------------------------------------------------------------------------------------------

/// Every coordinate's z, ż, α and J, and every frame's rotation, at one state.
struct Snapshot {
    z: Vec<Vec<f64>>,
    zd: Vec<Vec<f64>>,
    za: Vec<Vec<f64>>,
    jac: Vec<Vec<f64>>,
    rot: Vec<Mat3>,
}

fn evaluate(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> Snapshot {
    data.q_mut().copy_from_slice(q);
    data.qd_mut().copy_from_slice(qd);
    update_all(model, data);
    let ids = 0..model.n_coordinates();
    Snapshot {
        z: ids.clone().map(|i| data.coordinate_value(model, i).to_vec()).collect(),
        zd: ids.clone().map(|i| data.coordinate_velocity(model, i).to_vec()).collect(),
        za: ids.clone().map(|i| data.coordinate_vpa(model, i).to_vec()).collect(),
        jac: ids.map(|i| data.coordinate_jacobian(model, i).to_vec()).collect(),
        rot: (0..model.n_frames()).map(|f| data.frame_pose(f).0).collect(),
    }
}

/// Largest violation ratio |a − b| / (abs + rel · scale) over the components (≤ 1 passes),
/// with scale the larger infinity norm of a and b.
fn violation(a: &[f64], b: &[f64], abs: f64, rel: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().chain(b).fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    if worst.is_nan() || scale.is_nan() {
        return f64::INFINITY;
    }
    worst / (abs + rel * scale)
}

/// Fourth-order central difference from the values at t = ±H and t = ±2H: the curvature of a
/// distance field grows as 1/ρ near a shape's centre or axis, and a second-order difference
/// would need a much larger margin there.
fn fd(p: &Shifted, get: impl Fn(&Snapshot) -> &[f64]) -> Vec<f64> {
    let (p1, m1, p2, m2) = (get(&p.plus), get(&p.minus), get(&p.plus2), get(&p.minus2));
    (0..p1.len())
        .map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * H))
        .collect()
}

/// Snapshots along q(t) = q + q̇ t at t = H, −H, 2H, −2H.
struct Shifted {
    plus: Snapshot,
    minus: Snapshot,
    plus2: Snapshot,
    minus2: Snapshot,
}

fn shifted(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> Shifted {
    let mut at = |t: f64| -> Snapshot {
        let qt: Vec<f64> = q.iter().zip(qd).map(|(a, b)| a + t * b).collect();
        evaluate(model, data, &qt, qd)
    };
    Shifted {
        plus: at(H),
        minus: at(-H),
        plus2: at(2.0 * H),
        minus2: at(-2.0 * H),
    }
}

fn vee(m: &Mat3) -> Vec3 {
    0.5 * Vec3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
}

#[derive(Default, Debug, Clone, Copy)]
struct ShapeStats {
    checked: usize,
    inside: usize,
    outside: usize,
    skipped: usize,
}

#[derive(Default)]
struct Report {
    failures: Vec<String>,
    /// Number of samples at which each coordinate was checked.
    checked: Vec<usize>,
    /// Worst violation ratio per check kind.
    worst: HashMap<&'static str, f64>,
    shapes: HashMap<String, ShapeStats>,
    samples: usize,
}

impl Report {
    fn record(&mut self, kind: &'static str, name: &str, sample: usize, a: &[f64], b: &[f64], (abs, rel): (f64, f64)) {
        let v = violation(a, b, abs, rel);
        let w = self.worst.entry(kind).or_insert(0.0);
        *w = w.max(v);
        if v > 1.0 && self.failures.len() < 20 {
            self.failures.push(format!(
                "sample {sample}: {kind} of '{name}': got {a:?}, expected {b:?} (violation ×{v:.3e})"
            ));
        }
    }

    fn finish(&self, model: &Model, spec: &Spec) {
        let mut worst: Vec<_> = self.worst.iter().collect();
        worst.sort_by(|a, b| a.0.cmp(b.0));
        println!("{}: {} samples, worst violation ratios {worst:?}", model.name(), self.samples);
        let mut shapes: Vec<_> = self.shapes.iter().collect();
        shapes.sort_by(|a, b| a.0.cmp(b.0));
        for (name, s) in &shapes {
            println!("  {name}: {s:?}");
        }
        assert!(
            self.failures.is_empty(),
            "{}: {} failures:\n{}",
            model.name(),
            self.failures.len(),
            self.failures.join("\n")
        );
        for name in &spec.expected {
            model.coordinate_id(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        for id in 0..model.n_coordinates() {
            let name = model.coordinate_info(id).0;
            let minimum = if spec.shapes.iter().any(|s| s.coord == name) {
                self.samples * 9 / 10
            } else {
                self.samples
            };
            assert!(
                self.checked[id] >= minimum,
                "'{name}' checked at only {} of {} samples",
                self.checked[id],
                self.samples
            );
        }
        for (name, s) in shapes {
            assert!(s.checked + s.skipped == self.samples, "{name}: {s:?}");
            assert!(s.skipped * 10 <= self.samples, "{name}: too many skipped samples: {s:?}");
            assert!(
                s.inside * 5 >= s.checked && s.outside * 5 >= s.checked,
                "{name}: poor inside/outside coverage: {s:?}"
            );
        }
    }
}

/// Draws `samples` random states (q within the spec's ranges, |q̇| ≤ 1.5) and shape poses near
/// the shapes' points, and runs the three checks on every coordinate of the model.
fn check_model(model: &Model, spec: &Spec, samples: usize, seed: u64) -> Report {
    check_model_with(model, spec, Data::new(model), samples, seed)
}

/// [`check_model`] starting from a prepared workspace (e.g. with shape sizes changed).
fn check_model_with(model: &Model, spec: &Spec, mut data: Data, samples: usize, seed: u64) -> Report {
    let mut rng = StdRng::seed_from_u64(seed);
    update_all(model, &mut data);
    let n = model.n_robot_dof() + model.n_virtual_dof();
    let pi = std::f64::consts::PI;
    let ranges: Vec<(f64, f64)> = model
        .dof_names()
        .map(|j| spec.ranges.get(j).copied().unwrap_or((-pi, pi)))
        .collect();
    assert_eq!(ranges.len(), n);
    let coord_id = |name: &str| model.coordinate_id(name).unwrap_or_else(|e| panic!("{e}"));
    let shape_ids: Vec<(usize, usize, vm_core::ShapeHandle)> = spec
        .shapes
        .iter()
        .map(|s| (coord_id(&s.coord), coord_id(&s.point), model.shape_handle(&s.coord).unwrap()))
        .collect();
    let omega_ids: Vec<(usize, usize)> = spec
        .omegas
        .iter()
        .map(|(c, f)| (coord_id(c), model.frame_id(f).unwrap_or_else(|e| panic!("{e}"))))
        .collect();
    let mut report = Report {
        checked: vec![0; model.n_coordinates()],
        samples,
        ..Report::default()
    };

    // Patterns: sorted, unique, global dof indices.
    for id in 0..model.n_coordinates() {
        let pattern = model.coordinate_pattern(id);
        assert!(
            pattern.windows(2).all(|w| w[0] < w[1]) && pattern.iter().all(|&d| d < n),
            "pattern of '{}': {pattern:?}",
            model.coordinate_info(id).0
        );
    }
    // The compile-time shape poses are the ones evaluated.
    for (s, &(c, p, _)) in spec.shapes.iter().zip(&shape_ids) {
        let x = Vec3::from_column_slice(data.coordinate_value(model, p));
        let local = s.pose.rotation.transpose() * (x - s.pose.translation);
        let expected = s.geom.distance(&local);
        let got = data.coordinate_value(model, c)[0];
        assert!(
            (got - expected).abs() < DISTANCE_TOL,
            "'{}' at the compile-time pose: {got} vs {expected}",
            s.coord
        );
    }

    for sample in 0..samples {
        let q: Vec<f64> = ranges.iter().map(|&(lo, hi)| rng.random_range(lo..hi)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.random_range(-1.5..1.5)).collect();
        // Place each shape so that its point lands at a random place about it, in or out.
        let base = evaluate(model, &mut data, &q, &qd);
        let mut poses = Vec::with_capacity(spec.shapes.len());
        for (s, &(_, p, handle)) in spec.shapes.iter().zip(&shape_ids) {
            let x = Vec3::from_column_slice(&base.z[p]);
            let local = random_unit(&mut rng) * s.geom.extent() * rng.random_range(0.0..1.6);
            let rotation = random_rotation(&mut rng);
            let pose = Pose {
                rotation,
                translation: x - rotation * local,
            };
            data.set_shape_pose(handle, pose).unwrap();
            poses.push(pose);
        }
        let center = evaluate(model, &mut data, &q, &qd);
        let path = shifted(model, &mut data, &q, &qd);

        let mut skip = vec![false; model.n_coordinates()];
        for ((s, &(c, p, _)), pose) in spec.shapes.iter().zip(&shape_ids).zip(&poses) {
            let x = Vec3::from_column_slice(&center.z[p]);
            let local = pose.rotation.transpose() * (x - pose.translation);
            let expected = s.geom.distance(&local);
            report.record(
                "shape distance value",
                &s.coord,
                sample,
                &center.z[c],
                &[expected],
                (DISTANCE_TOL, 0.0),
            );
            let stats = report.shapes.entry(s.coord.clone()).or_default();
            if s.geom.margin(&local) < SHAPE_MARGIN {
                stats.skipped += 1;
                skip[c] = true;
            } else {
                stats.checked += 1;
                if expected < 0.0 {
                    stats.inside += 1;
                } else {
                    stats.outside += 1;
                }
            }
        }

        for (id, &skipped) in skip.iter().enumerate() {
            if skipped {
                continue;
            }
            let (name, len) = model.coordinate_info(id);
            let pattern = model.coordinate_pattern(id);
            let jac = &center.jac[id];
            assert_eq!(jac.len(), len * pattern.len(), "'{name}' Jacobian size");
            let jqd: Vec<f64> = (0..len)
                .map(|r| pattern.iter().enumerate().map(|(k, &d)| jac[r * pattern.len() + k] * qd[d]).sum())
                .collect();
            report.record("zd = J qd", name, sample, &center.zd[id], &jqd, (JAC_ABS, JAC_REL));
            if model.coordinate_has_configuration(id) {
                report.record(
                    "zd = fd(z)",
                    name,
                    sample,
                    &center.zd[id],
                    &fd(&path, |s| &s.z[id]),
                    (FD_ABS, FD_REL),
                );
            }
            report.record(
                "vpa = fd(zd)",
                name,
                sample,
                &center.za[id],
                &fd(&path, |s| &s.zd[id]),
                (FD_ABS, FD_REL),
            );
            report.checked[id] += 1;
        }
        // Angular velocities against the rotation: [ω]× = Ṙ Rᵀ.
        for (k, &(c, f)) in omega_ids.iter().enumerate() {
            let rdot = (8.0 * (path.plus.rot[f] - path.minus.rot[f]) - (path.plus2.rot[f] - path.minus2.rot[f])) / (12.0 * H);
            let omega = vee(&(rdot * center.rot[f].transpose()));
            report.record(
                "omega = vee(Rdot R^T)",
                &spec.omegas[k].0,
                sample,
                &center.zd[c],
                omega.as_slice(),
                (FD_ABS, FD_REL),
            );
        }
    }
    report
}

// ---------------------------------------------------------------------------------------------
// Tests.
// ---------------------------------------------------------------------------------------------

#[test]
fn chain_coordinates_match_jacobian_and_finite_differences() {
    let (model, spec) = chain_case();
    assert_eq!(model.n_virtual_dof(), 6);
    check_model(&model, &spec, 300, 1).finish(&model, &spec);
}

#[test]
fn rail_curvature_terms_are_exercised() {
    // With only the rail moving, a point after it accelerates through the spline's curvature;
    // with only the first joint moving, the rail's frame accelerates centripetally; both
    // together add the Coriolis term 2 ω × v_rel. All three must be non-trivial here.
    let (model, _) = chain_case();
    let mut data = Data::new(&model);
    let rail = model.dof_id("j4").unwrap();
    let first = model.dof_id("j1").unwrap();
    let point = model.coordinate_id("l4_point").unwrap();
    let mut q: Vec<f64> = (0..6).map(|i| 0.3 + 0.1 * i as f64).collect();
    q[rail] = 0.1; // inside the spline, where it curves
    let vpa = |data: &mut Data, qd: &[f64]| -> Vec3 {
        evaluate(&model, data, &q, qd);
        Vec3::from_column_slice(data.coordinate_vpa(&model, point))
    };
    let mut qd = vec![0.0; 6];
    qd[rail] = 1.0;
    let a_rail = vpa(&mut data, &qd);
    qd[rail] = 0.0;
    qd[first] = 1.0;
    let a_first = vpa(&mut data, &qd);
    qd[rail] = 1.0;
    let a_both = vpa(&mut data, &qd);
    let coriolis = a_both - a_rail - a_first;
    assert!(a_rail.norm() > 0.5, "rail curvature term {a_rail:?}");
    assert!(a_first.norm() > 0.01, "{a_first:?}");
    assert!(coriolis.norm() > 0.1, "Coriolis term {coriolis:?}");
}

#[test]
fn scaled_convex_hull_distance_matches_finite_differences() {
    // The hull's run-time size (a uniform scale) enters the distance, normal and Hessian.
    let (model, mut spec) = chain_case();
    let scale = 1.3;
    let mut data = Data::new(&model);
    let mut hulls = 0;
    for s in spec.shapes.iter_mut() {
        if let Geom::Hull { scale: sc, .. } = &mut s.geom {
            *sc = scale;
            let h = model.shape_handle(&s.coord).unwrap();
            data.set_shape_size(h, ShapeSize::ConvexHull { scale }).unwrap();
            hulls += 1;
        }
    }
    assert_eq!(hulls, 2);
    check_model_with(&model, &spec, data, 300, 4).finish(&model, &spec);
}

#[test]
fn branched_tree_coordinates_match_jacobian_and_finite_differences() {
    let (model, spec) = tree_case();
    assert_eq!(model.n_virtual_dof(), 7);
    check_model(&model, &spec, 300, 2).finish(&model, &spec);
}

#[test]
fn robot_and_virtual_system_coordinates_match_jacobian_and_finite_differences() {
    let (model, spec) = system_case();
    assert_eq!((model.n_robot_dof(), model.n_virtual_dof()), (6, 7));
    // The system-level coordinates depend on both sides' dofs.
    let err = model.coordinate_pattern(model.coordinate_id("err").unwrap());
    assert!(
        err.first().is_some_and(|&d| d < 6) && err.last().is_some_and(|&d| d >= 6),
        "{err:?}"
    );
    check_model(&model, &spec, 300, 3).finish(&model, &spec);
}

#[test]
fn shadow_hand_coordinates_match_jacobian_and_finite_differences() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/shadow_hand_right.urdf");
    let mut hand = read_urdf_file(path, &PackageDirs::default()).unwrap().mechanism;
    let mut spec = Spec::default();
    let coords: Vec<String> = hand.coordinates().map(|(n, _)| n.to_owned()).collect();
    let (mut masses, mut inertias) = (0, 0);
    let components: Vec<(String, Component)> = hand.components().map(|(n, c)| (n.to_owned(), c.clone())).collect();
    for (name, c) in &components {
        match c {
            Component::PointMass { .. } => {
                let link = name.strip_suffix("_mass").expect("URDF point masses are named <link>_mass");
                let coord = format!("{link}_mass_coord");
                assert!(coords.contains(&coord), "{coord}");
                spec.expected.push(virtual_mechanism(&coord));
                masses += 1;
            }
            Component::Inertia { .. } => {
                let link = name.strip_suffix("_inertia").expect("URDF inertias are named <link>_inertia");
                let coord = format!("{link}_inertia_coord");
                assert!(coords.contains(&coord), "{coord}");
                spec.expected.push(virtual_mechanism(&coord));
                spec.omegas.push((virtual_mechanism(&coord), virtual_mechanism(link)));
                inertias += 1;
            }
            _ => {}
        }
    }
    assert!(masses >= 25 && inertias >= 20, "{masses} mass and {inertias} inertia coordinates");
    for tip in ["rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip"] {
        for (name, c) in [
            (
                format!("{tip}_point"),
                Coordinate::frame_point(tip, Vec3::new(0.002, -0.003, 0.008)),
            ),
            (format!("{tip}_origin"), Coordinate::frame_origin(tip)),
            (format!("{tip}_omega"), Coordinate::frame_angular_velocity(tip)),
        ] {
            spec.expected.push(virtual_mechanism(&name));
            if matches!(c, Coordinate::FrameAngularVelocity { .. }) {
                spec.omegas.push((virtual_mechanism(&name), virtual_mechanism(tip)));
            }
            hand.add_coordinate(name, c);
        }
    }
    hand.add_coordinate("ff_th_gap", Coordinate::difference("rh_fftip_point", "rh_thtip_point"));
    hand.add_coordinate("ff_th_distance", Coordinate::norm("ff_th_gap"));
    hand.add_coordinate("ff_in_palm", Coordinate::rotated("ff_th_gap", "rh_palm"));
    let model = System::virtual_only("shadow hand", hand).compile().unwrap();
    assert!(model.n_virtual_dof() >= 20, "{}", model.n_virtual_dof());
    let names: Vec<String> = model.dof_names().map(str::to_owned).collect();
    for name in names {
        if let Some(l) = model.joint_limits(&name) {
            spec.ranges.insert(name, (l.lower, l.upper));
        }
    }
    check_model(&model, &spec, 100, 6).finish(&model, &spec);
}

#[test]
fn norm_is_finite_at_exactly_zero() {
    let (model, _) = chain_case();
    let mut data = Data::new(&model);
    let mut rng = StdRng::seed_from_u64(5);
    let zero_norm = model.coordinate_id("zero_norm").unwrap();
    let tip = model.coordinate_id("tip_point").unwrap();
    let distance = model.coordinate_id("tip_distance").unwrap();
    let target = model.constant_handle("target").unwrap();
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    for _ in 0..50 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        let qd: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
        evaluate(&model, &mut data, &q, &qd);
        // (a) An input that is identically zero: every derivative is zero.
        assert_eq!(data.coordinate_value(&model, zero_norm), &[NORM_EPSILON]);
        assert_eq!(data.coordinate_velocity(&model, zero_norm), &[0.0]);
        assert_eq!(data.coordinate_vpa(&model, zero_norm), &[0.0]);
        assert!(data.coordinate_jacobian(&model, zero_norm).iter().all(|v| *v == 0.0));
        // (b) An input that passes through zero while moving: tip − target with the target
        // set to the tip's current position.
        let x = data.coordinate_value(&model, tip).to_vec();
        data.set_constant(target, &x).unwrap();
        update_all(&model, &mut data);
        let z = data.coordinate_value(&model, distance);
        let zd = data.coordinate_velocity(&model, distance);
        let za = data.coordinate_vpa(&model, distance);
        let jac = data.coordinate_jacobian(&model, distance);
        assert!(finite(z) && finite(zd) && finite(za) && finite(jac), "{z:?} {zd:?} {za:?} {jac:?}");
        assert_eq!(z, &[NORM_EPSILON]);
        assert_eq!(zd, &[0.0]);
        assert!(za[0] > 0.0, "the smoothed norm is convex: {za:?}");
        assert!(jac.iter().all(|v| *v == 0.0), "{jac:?}");
    }
}

#[test]
fn checks_reject_small_errors() {
    // Self-test of the tolerances: a 0.1 % error in q̇ (so ≈ 0.1 % in ż, ≈ 0.2 % in α) is far
    // outside them for the chain's tip, at every sample.
    let (model, _) = chain_case();
    let mut data = Data::new(&model);
    let mut rng = StdRng::seed_from_u64(9);
    let tip = model.coordinate_id("tip_point").unwrap();
    let rail = model.coordinate_id("l4_point").unwrap();
    for _ in 0..50 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        let qd: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
        let wrong: Vec<f64> = qd.iter().map(|v| v * 1.001).collect();
        let center = evaluate(&model, &mut data, &q, &qd);
        let path = shifted(&model, &mut data, &q, &wrong);
        for id in [tip, rail] {
            assert!(violation(&center.zd[id], &fd(&path, |s| &s.z[id]), FD_ABS, FD_REL) > 10.0);
            assert!(violation(&center.za[id], &fd(&path, |s| &s.zd[id]), FD_ABS, FD_REL) > 10.0);
        }
    }
}

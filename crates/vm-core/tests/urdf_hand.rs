//! The project's Shadow hand URDF through the whole pipeline: import, compile, forward
//! kinematics, mass matrix; plus `package://` resolution.
//!
//! Reference values come from `docs/spec/grasp-controllers.md` (§2.1 q order, §2.4 mass
//! matrix facts, §3.2 joint table and exact limits, §3.3 inertials, §3.4 and §6.1 world positions)
//! and from an independent forward-kinematics / mass-matrix implementation written in this file
//! from the spec's joint table (plain `[f64; 3]` arithmetic, nothing from vm-core's kinematics).

use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_4, FRAC_PI_6};
use std::path::{Path, PathBuf};

use vm_core::{
    dense_mass_matrix, forward_dynamics, read_urdf_file, read_urdf_str, resolve_package_uri, update_all, Component, Coordinate, Data,
    Error, Model, PackageDirs, System, Vec3, VIRTUAL_PREFIX,
};

const HAND_URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/shadow_hand_right.urdf");

/// The 24 actuated joints in model q order (spec §2.1).
const Q_ORDER: [&str; 24] = [
    "rh_WRJ2", "rh_WRJ1", "rh_FFJ4", "rh_FFJ3", "rh_FFJ2", "rh_FFJ1", "rh_MFJ4", "rh_MFJ3", "rh_MFJ2", "rh_MFJ1", "rh_RFJ4", "rh_RFJ3",
    "rh_RFJ2", "rh_RFJ1", "rh_LFJ5", "rh_LFJ4", "rh_LFJ3", "rh_LFJ2", "rh_LFJ1", "rh_THJ5", "rh_THJ4", "rh_THJ3", "rh_THJ2", "rh_THJ1",
];

/// The 33 frames in document order (spec §3.2, "Frame list").
const FRAMES: [&str; 33] = [
    "world",
    "rh_forearm",
    "rh_wrist",
    "rh_palm",
    "rh_manipulator",
    "rh_imu",
    "rh_ffknuckle",
    "rh_ffproximal",
    "rh_ffmiddle",
    "rh_ffdistal",
    "rh_fftip",
    "rh_mfknuckle",
    "rh_mfproximal",
    "rh_mfmiddle",
    "rh_mfdistal",
    "rh_mftip",
    "rh_rfknuckle",
    "rh_rfproximal",
    "rh_rfmiddle",
    "rh_rfdistal",
    "rh_rftip",
    "rh_lfmetacarpal",
    "rh_lfknuckle",
    "rh_lfproximal",
    "rh_lfmiddle",
    "rh_lfdistal",
    "rh_lftip",
    "rh_thbase",
    "rh_thproximal",
    "rh_thhub",
    "rh_thmiddle",
    "rh_thdistal",
    "rh_thtip",
];

// ---------------------------------------------------------------------------------------------
// Independent reference model (spec §3.2 joint table, §3.3 inertials).
// ---------------------------------------------------------------------------------------------

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

const I3: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for (r, row) in c.iter_mut().enumerate() {
        for (k, entry) in row.iter_mut().enumerate() {
            *entry = (0..3).map(|i| a[r][i] * b[i][k]).sum();
        }
    }
    c
}

fn mat_vec(a: &M3, v: &V3) -> V3 {
    [0, 1, 2].map(|r| a[r][0] * v[0] + a[r][1] * v[1] + a[r][2] * v[2])
}

fn transpose(a: &M3) -> M3 {
    [0, 1, 2].map(|r| [a[0][r], a[1][r], a[2][r]])
}

fn add(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: &V3, b: &V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn rot_x(t: f64) -> M3 {
    let (s, c) = t.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

fn rot_y(t: f64) -> M3 {
    let (s, c) = t.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_z(t: f64) -> M3 {
    let (s, c) = t.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// URDF rpy: Rz(yaw)·Ry(pitch)·Rx(roll).
fn rpy_ref(r: f64, p: f64, y: f64) -> M3 {
    mat_mul(&rot_z(y), &mat_mul(&rot_y(p), &rot_x(r)))
}

/// Rodrigues' formula for a unit axis.
fn axis_angle_ref(a: &V3, t: f64) -> M3 {
    let (s, c) = t.sin_cos();
    let k = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]];
    let k2 = mat_mul(&k, &k);
    let mut r = I3;
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] += s * k[i][j] + (1.0 - c) * k2[i][j];
        }
    }
    r
}

struct RefJoint {
    name: &'static str,
    parent: &'static str,
    child: &'static str,
    xyz: V3,
    rpy: V3,
    /// None for fixed joints.
    axis: Option<V3>,
}

const X: Option<V3> = Some([1.0, 0.0, 0.0]);
const Y: Option<V3> = Some([0.0, 1.0, 0.0]);
const NEG_Y: Option<V3> = Some([0.0, -1.0, 0.0]);
const FIXED: Option<V3> = None;
const Z0: V3 = [0.0, 0.0, 0.0];

/// Spec §3.2 (24 actuated joints and the fixed joints), document order. The IMU's rpy is the
/// URDF's truncated decimal (−1.5707963, 3.141592), not ±π/2 and π.
#[allow(clippy::approx_constant)]
fn reference_joints() -> Vec<RefJoint> {
    let j = |name, parent, child, xyz, rpy, axis| RefJoint {
        name,
        parent,
        child,
        xyz,
        rpy,
        axis,
    };
    let mut joints = vec![
        j("rh_world_joint", "world", "rh_forearm", Z0, Z0, FIXED),
        j("rh_WRJ2", "rh_forearm", "rh_wrist", [0.0, -0.010, 0.21301], Z0, Y),
        j("rh_WRJ1", "rh_wrist", "rh_palm", [0.0, 0.0, 0.034], Z0, X),
        j("rh_ee_fixed_joint", "rh_palm", "rh_manipulator", [0.0, 0.0, 0.05], Z0, FIXED),
        j(
            "rh_palm_to_imu",
            "rh_palm",
            "rh_imu",
            [0.01785, 0.00765, 0.049125],
            [-1.5707963, 3.141592, 0.0],
            FIXED,
        ),
    ];
    for (f, up, base, axis4) in [
        ("ff", "FF", [0.033, 0.0, 0.095], NEG_Y),
        ("mf", "MF", [0.011, 0.0, 0.099], NEG_Y),
        ("rf", "RF", [-0.011, 0.0, 0.095], Y),
    ] {
        let n = |s: &str| -> &'static str { Box::leak(s.to_owned().into_boxed_str()) };
        joints.push(j(
            n(&format!("rh_{up}J4")),
            "rh_palm",
            n(&format!("rh_{f}knuckle")),
            base,
            Z0,
            axis4,
        ));
        joints.push(j(
            n(&format!("rh_{up}J3")),
            n(&format!("rh_{f}knuckle")),
            n(&format!("rh_{f}proximal")),
            Z0,
            Z0,
            X,
        ));
        joints.push(j(
            n(&format!("rh_{up}J2")),
            n(&format!("rh_{f}proximal")),
            n(&format!("rh_{f}middle")),
            [0.0, 0.0, 0.045],
            Z0,
            X,
        ));
        joints.push(j(
            n(&format!("rh_{up}J1")),
            n(&format!("rh_{f}middle")),
            n(&format!("rh_{f}distal")),
            [0.0, 0.0, 0.025],
            Z0,
            X,
        ));
        joints.push(j(
            n(&format!("rh_{up}tip")),
            n(&format!("rh_{f}distal")),
            n(&format!("rh_{f}tip")),
            [0.0, 0.0, 0.026],
            Z0,
            FIXED,
        ));
    }
    joints.extend([
        j(
            "rh_LFJ5",
            "rh_palm",
            "rh_lfmetacarpal",
            [-0.033, 0.0, 0.02071],
            [0.0, -0.9599, 0.0],
            X,
        ),
        j(
            "rh_LFJ4",
            "rh_lfmetacarpal",
            "rh_lfknuckle",
            [0.05397275, 0.0, 0.03779463],
            [0.0, 0.9599, 0.0],
            Y,
        ),
        j("rh_LFJ3", "rh_lfknuckle", "rh_lfproximal", Z0, Z0, X),
        j("rh_LFJ2", "rh_lfproximal", "rh_lfmiddle", [0.0, 0.0, 0.045], Z0, X),
        j("rh_LFJ1", "rh_lfmiddle", "rh_lfdistal", [0.0, 0.0, 0.025], Z0, X),
        j("rh_LFtip", "rh_lfdistal", "rh_lftip", [0.0, 0.0, 0.026], Z0, FIXED),
        j(
            "rh_THJ5",
            "rh_palm",
            "rh_thbase",
            [0.034, -0.00858, 0.029],
            [-FRAC_PI_4, 0.0, -FRAC_PI_2],
            Some([0.0, 0.0, -1.0]),
        ),
        j("rh_THJ4", "rh_thbase", "rh_thproximal", Z0, Z0, Y),
        j("rh_THJ3", "rh_thproximal", "rh_thhub", [0.0, 0.0, 0.038], Z0, Y),
        j("rh_THJ2", "rh_thhub", "rh_thmiddle", Z0, Z0, X),
        j("rh_THJ1", "rh_thmiddle", "rh_thdistal", [0.0, 0.0, 0.032], Z0, X),
        j("rh_thtip", "rh_thdistal", "rh_thtip", [0.0, 0.0, 0.0275], Z0, FIXED),
    ]);
    joints
}

/// Spec §3.3: (link, mass, COM in the link frame, diagonal inertia about the COM).
fn reference_inertials() -> Vec<(String, f64, V3, V3)> {
    let mut v: Vec<(String, f64, V3, V3)> = vec![
        ("rh_forearm".into(), 3.0, [0.0, 0.0, 0.09], [0.0138, 0.0138, 0.00744]),
        ("rh_wrist".into(), 0.1, [0.0, 0.0, 0.029], [3.5e-5, 6.4e-5, 4.38e-5]),
        ("rh_palm".into(), 0.3, [0.0, 0.0, 0.035], [3.581e-4, 5.287e-4, 1.91e-4]),
    ];
    for f in ["ff", "mf", "rf", "lf"] {
        if f == "lf" {
            v.push((
                "rh_lfmetacarpal".into(),
                0.030,
                [0.03174867647058824, 0.0, 0.02235294117647059],
                [1.45e-5, 1.638e-5, 4.272e-6],
            ));
        }
        v.push((format!("rh_{f}knuckle"), 0.008, Z0, [2.6e-7, 2.6e-7, 3.2e-7]));
        v.push((format!("rh_{f}proximal"), 0.030, [0.0, 0.0, 0.0225], [9.8e-6, 1.0e-5, 1.8e-6]));
        v.push((format!("rh_{f}middle"), 0.017, [0.0, 0.0, 0.0125], [2.6e-6, 2.7e-6, 8.7e-7]));
        v.push((format!("rh_{f}distal"), 0.012, [0.0, 0.0, 0.012], [9.4e-7, 1.1e-6, 5.3e-7]));
        v.push((format!("rh_{f}tip"), 0.001, Z0, Z0));
    }
    v.extend([
        ("rh_thbase".into(), 0.010, Z0, [1.6e-7, 1.6e-7, 1.6e-7]),
        ("rh_thproximal".into(), 0.040, [0.0, 0.0, 0.019], [1.36e-5, 1.36e-5, 3.13e-6]),
        ("rh_thhub".into(), 0.005, Z0, [1e-6, 1e-6, 3e-7]),
        ("rh_thmiddle".into(), 0.020, [0.0, 0.0, 0.016], [5.1e-6, 5.1e-6, 1.21e-6]),
        ("rh_thdistal".into(), 0.016, [0.0, 0.0, 0.01375], [2.1e-6, 2.2e-6, 1.0e-6]),
        ("rh_thtip".into(), 0.001, Z0, Z0),
    ]);
    v
}

/// Result of the reference forward kinematics.
struct RefKinematics {
    /// Link → (world rotation, world origin).
    pose: HashMap<&'static str, (M3, V3)>,
    /// Link → q indices of the joints that move it.
    support: HashMap<&'static str, Vec<usize>>,
    /// Per q index: (world axis, world point on the axis).
    axes: Vec<(V3, V3)>,
}

/// Reference forward kinematics for q in spec q order (joints are listed parent-first).
fn reference_fk(q: &[f64; 24]) -> RefKinematics {
    let mut pose: HashMap<&'static str, (M3, V3)> = HashMap::from([("world", (I3, Z0))]);
    let mut support: HashMap<&'static str, Vec<usize>> = HashMap::from([("world", vec![])]);
    let mut axes = vec![(Z0, Z0); 24];
    let mut k = 0;
    for j in reference_joints() {
        let (rp, pp) = pose[j.parent];
        let r_joint = mat_mul(&rp, &rpy_ref(j.rpy[0], j.rpy[1], j.rpy[2]));
        let o_joint = add(&pp, &mat_vec(&rp, &j.xyz));
        let mut sup = support[j.parent].clone();
        let r_child = match j.axis {
            Some(axis) => {
                assert_eq!(Q_ORDER[k], j.name, "reference table out of q order");
                axes[k] = (mat_vec(&r_joint, &axis), o_joint);
                sup.push(k);
                let r = mat_mul(&r_joint, &axis_angle_ref(&axis, q[k]));
                k += 1;
                r
            }
            None => r_joint,
        };
        pose.insert(j.child, (r_child, o_joint));
        support.insert(j.child, sup);
    }
    assert_eq!(k, 24);
    RefKinematics { pose, support, axes }
}

/// Reference mass matrix M_ij = Σ_b m_b (a_i × (c_b − o_i))·(a_j × (c_b − o_j)) + a_iᵀ R_b I_b R_bᵀ a_j
/// over the bodies b moved by both joints.
fn reference_mass_matrix(q: &[f64; 24]) -> Vec<f64> {
    let fk = reference_fk(q);
    let mut m = vec![0.0; 24 * 24];
    for (link, mass, com, inertia) in reference_inertials() {
        let (r, p) = fk.pose[link.as_str()];
        let c = add(&p, &mat_vec(&r, &com));
        let body = [[inertia[0], 0.0, 0.0], [0.0, inertia[1], 0.0], [0.0, 0.0, inertia[2]]];
        let world = mat_mul(&r, &mat_mul(&body, &transpose(&r)));
        let sup = &fk.support[link.as_str()];
        for &i in sup {
            for &j in sup {
                let (ai, oi) = fk.axes[i];
                let (aj, oj) = fk.axes[j];
                let vi = cross(&ai, &sub(&c, &oi));
                let vj = cross(&aj, &sub(&c, &oj));
                m[i * 24 + j] += mass * dot(&vi, &vj) + dot(&ai, &mat_vec(&world, &aj));
            }
        }
    }
    m
}

// ---------------------------------------------------------------------------------------------
// Helpers around vm-core.
// ---------------------------------------------------------------------------------------------

fn hand_model() -> Model {
    let urdf = read_urdf_file(HAND_URDF, &PackageDirs::default()).expect("the hand URDF imports");
    System::virtual_only("hand", urdf.mechanism).compile().expect("the hand compiles")
}

/// Data at configuration `q` (spec q order), kinematics and coordinates updated.
fn data_at(model: &Model, q: &[f64; 24]) -> Data {
    let mut data = Data::new(model);
    for (name, v) in Q_ORDER.iter().zip(q) {
        let d = model.dof_id(name).unwrap();
        data.q_mut()[d] = *v;
    }
    update_all(model, &mut data);
    data
}

fn position(model: &Model, data: &Data, frame: &str) -> Vec3 {
    data.frame_pose(model.frame_id(frame).unwrap()).1
}

fn preshape_medium_wrap() -> [f64; 24] {
    let mut q = [0.0; 24];
    q[Q_ORDER.iter().position(|n| *n == "rh_THJ4").unwrap()] = 1.2;
    q
}

/// Deterministic pseudo-random configurations inside ±1.2 rad (SplitMix64).
fn pseudo_random_q(seed: u64) -> [f64; 24] {
    let mut s = seed;
    [0.0; 24].map(|_| {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.4
    })
}

/// A value printed in the spec with its tolerance: half a unit in the last printed digit
/// (a printed "0" is exact).
fn printed(s: &str) -> (f64, f64) {
    let value: f64 = s.replace('−', "-").parse().unwrap();
    let tol = match s.split_once('.') {
        Some((_, decimals)) => 0.5 * 10f64.powi(-(decimals.len() as i32)),
        None => 1e-12,
    };
    (value, tol)
}

fn check_printed_table(model: &Model, data: &Data, rows: &[(&str, [&str; 3])]) {
    for (frame, cols) in rows {
        let p = position(model, data, frame);
        for (axis, s) in cols.iter().enumerate() {
            let (expected, tol) = printed(s);
            assert!(
                (p[axis] - expected).abs() <= tol,
                "{frame} axis {axis}: FK {} vs printed {s} (tolerance {tol:e})",
                p[axis]
            );
        }
    }
}

/// All 33 frames against the reference FK, to `tol` metres (and rotations to `tol`).
fn check_against_reference(model: &Model, data: &Data, q: &[f64; 24], tol: f64) {
    let fk = reference_fk(q);
    for frame in FRAMES {
        let (r_ref, p_ref) = fk.pose[frame];
        let (r, p) = data.frame_pose(model.frame_id(frame).unwrap());
        for i in 0..3 {
            assert!(
                (p[i] - p_ref[i]).abs() <= tol,
                "{frame} position[{i}]: FK {} vs reference {} (q = {q:?})",
                p[i],
                p_ref[i]
            );
            for k in 0..3 {
                assert!((r[(i, k)] - r_ref[i][k]).abs() <= tol, "{frame} rotation[{i},{k}] (q = {q:?})");
            }
        }
    }
}

/// Eigenvalues of a symmetric n×n row-major matrix (cyclic Jacobi), ascending.
fn symmetric_eigenvalues(a: &[f64], n: usize) -> Vec<f64> {
    let mut a = a.to_vec();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j].powi(2))
            .sum();
        let diag: f64 = (0..n).map(|i| a[i * n + i].powi(2)).sum();
        if off <= 1e-36 * diag {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut eig: Vec<f64> = (0..n).map(|i| a[i * n + i]).collect();
    eig.sort_by(f64::total_cmp);
    eig
}

/// Two significant digits, as printed in the spec ("3.3e-6").
fn two_digits(x: f64) -> String {
    format!("{x:.1e}")
}

/// The dense mass matrix of the hand at `q`, in spec q order (virtual-local q order is the
/// spec order, checked in `structure_matches_the_spec`).
fn hand_mass_matrix(model: &Model, q: &[f64; 24]) -> (Data, Vec<f64>) {
    let mut data = data_at(model, q);
    forward_dynamics(model, &mut data).expect("forward dynamics of the hand");
    let mut m = vec![0.0; 24 * 24];
    dense_mass_matrix(model, &data, &mut m);
    (data, m)
}

// ---------------------------------------------------------------------------------------------
// 1. Forward kinematics.
// ---------------------------------------------------------------------------------------------

#[test]
fn fk_at_zero_matches_printed_table() {
    let model = hand_model();
    let data = data_at(&model, &[0.0; 24]);
    // Spec §3.4, "World positions at q = 0" (a row "a / b" holds for both frames).
    let rows: &[(&str, [&str; 3])] = &[
        ("rh_wrist", ["0", "−0.010", "0.21301"]),
        ("rh_palm", ["0", "−0.010", "0.24701"]),
        ("rh_ffknuckle", ["0.033", "−0.010", "0.34201"]),
        ("rh_ffproximal", ["0.033", "−0.010", "0.34201"]),
        ("rh_ffmiddle", ["0.033", "−0.010", "0.38701"]),
        ("rh_ffdistal", ["0.033", "−0.010", "0.41201"]),
        ("rh_fftip", ["0.033", "−0.010", "0.43801"]),
        ("rh_mfknuckle", ["0.011", "−0.010", "0.34601"]),
        ("rh_mftip", ["0.011", "−0.010", "0.44201"]),
        ("rh_rfknuckle", ["−0.011", "−0.010", "0.34201"]),
        ("rh_rftip", ["−0.011", "−0.010", "0.43801"]),
        ("rh_lfmetacarpal", ["−0.033", "−0.010", "0.26772"]),
        ("rh_lfknuckle", ["−0.033", "−0.010", "0.33361"]),
        ("rh_lftip", ["−0.033", "−0.010", "0.42961"]),
        ("rh_thbase", ["0.034", "−0.01858", "0.27601"]),
        ("rh_thproximal", ["0.034", "−0.01858", "0.27601"]),
        ("rh_thhub", ["0.06087", "−0.01858", "0.30288"]),
        ("rh_thmiddle", ["0.06087", "−0.01858", "0.30288"]),
        ("rh_thdistal", ["0.08350", "−0.01858", "0.32551"]),
        ("rh_thtip", ["0.10294", "−0.01858", "0.34495"]),
    ];
    check_printed_table(&model, &data, rows);
}

#[test]
fn fk_at_zero_matches_exact_values() {
    let model = hand_model();
    let data = data_at(&model, &[0.0; 24]);
    let tol = 1e-9;
    let near = |frame: &str, expected: [f64; 3]| {
        let p = position(&model, &data, frame);
        for i in 0..3 {
            assert!((p[i] - expected[i]).abs() <= tol, "{frame}[{i}]: {} vs exact {}", p[i], expected[i]);
        }
    };
    // At q = 0 every finger is straight: its tip is the sum of the joint origins (all rotations
    // are the identity except at LFJ5/LFJ4 and THJ5).
    let palm_z = 0.21301 + 0.034;
    near("rh_palm", [0.0, -0.010, palm_z]);
    near("rh_fftip", [0.033, -0.010, palm_z + 0.095 + 0.045 + 0.025 + 0.026]);
    near("rh_mftip", [0.011, -0.010, palm_z + 0.099 + 0.045 + 0.025 + 0.026]);
    near("rh_rftip", [-0.011, -0.010, palm_z + 0.095 + 0.045 + 0.025 + 0.026]);
    near("rh_manipulator", [0.0, -0.010, palm_z + 0.05]);
    // LF: Ry(−0.9599) then Ry(+0.9599) cancel; the knuckle is at LFJ5 + Ry(−0.9599)·(LFJ4 offset).
    let (s, c) = (-0.9599f64).sin_cos();
    let (ox, oz) = (0.05397275, 0.03779463);
    let knuckle = [-0.033 + c * ox + s * oz, -0.010, palm_z + 0.02071 - s * ox + c * oz];
    near("rh_lfmetacarpal", [-0.033, -0.010, palm_z + 0.02071]);
    near("rh_lfknuckle", knuckle);
    near("rh_lftip", [knuckle[0], -0.010, knuckle[2] + 0.096]);
    // Thumb: THJ5's origin rotation Rz(−π/2)·Rx(−π/4) maps the thumb's local +z to
    // (sin π/4, 0, cos π/4) in the palm frame; all thumb offsets lie along local z.
    let base = [0.034, -0.010 - 0.00858, palm_z + 0.029];
    let dir = [FRAC_PI_4.sin(), 0.0, FRAC_PI_4.cos()];
    let along = |d: f64| [base[0] + d * dir[0], base[1], base[2] + d * dir[2]];
    near("rh_thbase", base);
    near("rh_thproximal", base);
    near("rh_thhub", along(0.038));
    near("rh_thmiddle", along(0.038));
    near("rh_thdistal", along(0.038 + 0.032));
    near("rh_thtip", along(0.038 + 0.032 + 0.0275));
    // Every frame, position and rotation, against the reference FK.
    check_against_reference(&model, &data, &[0.0; 24], 1e-9);
}

#[test]
fn fk_at_medium_wrap_preshape() {
    let model = hand_model();
    let q = preshape_medium_wrap();
    let data = data_at(&model, &q);
    assert_eq!(data.q()[model.dof_id("rh_THJ4").unwrap()], 1.2);
    // Spec §6.1, "Computed world positions at this pre-shape".
    let rows: &[(&str, [&str; 3])] = &[
        ("rh_fftip", ["0.0330", "−0.0100", "0.4380"]),
        ("rh_ffmiddle", ["0.0330", "−0.0100", "0.3870"]),
        ("rh_ffknuckle", ["0.0330", "−0.0100", "0.3420"]),
        ("rh_thtip", ["0.0590", "−0.1095", "0.3010"]),
        ("rh_thdistal", ["0.0519", "−0.0838", "0.2939"]),
        ("rh_thmiddle", ["0.0437", "−0.0540", "0.2857"]),
        ("rh_thproximal", ["0.0340", "−0.0186", "0.2760"]),
        ("rh_thbase", ["0.0340", "−0.0186", "0.2760"]),
    ];
    check_printed_table(&model, &data, rows);
    // Exact: the thumb chain is a straight line along R_THJ5 · Ry(1.2) · ez from the base.
    let r0 = rpy_ref(-FRAC_PI_4, 0.0, -FRAC_PI_2);
    let dir = mat_vec(&mat_mul(&r0, &rot_y(1.2)), &[0.0, 0.0, 1.0]);
    let base = [0.034, -0.01858, 0.27601];
    for (frame, d) in [("rh_thhub", 0.038), ("rh_thdistal", 0.070), ("rh_thtip", 0.0975)] {
        let p = position(&model, &data, frame);
        for i in 0..3 {
            let exact = base[i] + d * dir[i];
            assert!((p[i] - exact).abs() <= 1e-9, "{frame}[{i}]: {} vs exact {exact}", p[i]);
        }
    }
    check_against_reference(&model, &data, &q, 1e-9);
}

#[test]
fn fk_matches_reference_at_random_configurations() {
    let model = hand_model();
    for seed in 1..=20 {
        let q = pseudo_random_q(seed);
        let data = data_at(&model, &q);
        check_against_reference(&model, &data, &q, 1e-9);
    }
}

/// The Jacobians of every body's centre of mass (`<link>_mass_coord`, the points the
/// controllers' springs act on) against the reference model's geometric Jacobian
/// (column i = a_i × (c − o_i) for the joints that move the body, 0 elsewhere) and against
/// central differences of the reference FK: the Rust-side counterpart of the Pinocchio
/// comparison in crates/vm-py/tests/test_builder.py.
#[test]
fn com_jacobians_match_the_reference_geometric_jacobian() {
    let model = hand_model();
    let column_of: Vec<usize> = Q_ORDER.iter().map(|n| model.dof_id(n).unwrap()).collect();
    let com = |q: &[f64; 24], link: &str, local: &V3| {
        let (r, p) = reference_fk(q).pose[link];
        add(&p, &mat_vec(&r, local))
    };
    let mut configurations = vec![[0.0; 24], preshape_medium_wrap()];
    configurations.extend((300..306).map(pseudo_random_q));
    let mut checked = 0;
    for q in &configurations {
        let data = data_at(&model, q);
        let fk = reference_fk(q);
        for (link, _, local, _) in reference_inertials() {
            let id = model.coordinate_id(&format!("{link}_mass_coord")).unwrap();
            let pattern = model.coordinate_pattern(id);
            let jac = data.coordinate_jacobian(&model, id);
            let c = com(q, &link, &local);
            for k in 0..24 {
                let reference: V3 = if fk.support[link.as_str()].contains(&k) {
                    let (a, o) = fk.axes[k];
                    cross(&a, &sub(&c, &o))
                } else {
                    Z0
                };
                let h = 1e-6;
                let (mut up, mut down) = (*q, *q);
                up[k] += h;
                down[k] -= h;
                let (cu, cd) = (com(&up, &link, &local), com(&down, &link, &local));
                let got: V3 = match pattern.iter().position(|&col| col == column_of[k]) {
                    Some(p) => [0, 1, 2].map(|row| jac[row * pattern.len() + p]),
                    None => Z0,
                };
                for row in 0..3 {
                    let fd = (cu[row] - cd[row]) / (2.0 * h);
                    assert!(
                        (got[row] - reference[row]).abs() < 1e-12,
                        "{link} COM J[{row}, {}] = {:e}, reference {:e} (q = {q:?})",
                        Q_ORDER[k],
                        got[row],
                        reference[row]
                    );
                    assert!(
                        (reference[row] - fd).abs() < 1e-8,
                        "{link} COM reference J[{row}, {}] = {:e}, central difference {fd:e}",
                        Q_ORDER[k],
                        reference[row]
                    );
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, configurations.len() * reference_inertials().len() * 24);
}

// ---------------------------------------------------------------------------------------------
// 2. Structure: q order, frames, inertial coordinates and components, limits.
// ---------------------------------------------------------------------------------------------

#[test]
fn structure_matches_the_spec() {
    let urdf = read_urdf_file(HAND_URDF, &PackageDirs::default()).unwrap();
    let mechanism = urdf.mechanism.clone();
    assert_eq!(mechanism.root_frame(), "world");
    assert_eq!(mechanism.frames().collect::<Vec<_>>(), FRAMES);
    assert_eq!(mechanism.joints().count(), 32);
    assert_eq!(mechanism.dof(), 24);
    assert_eq!(urdf.geometry.len(), 33);

    let model = System::virtual_only("hand", mechanism).compile().unwrap();
    assert_eq!(model.n_robot_dof(), 0);
    assert_eq!(model.n_virtual_dof(), 24);
    let expected: Vec<String> = Q_ORDER.iter().map(|n| format!("{VIRTUAL_PREFIX}{n}")).collect();
    assert_eq!(model.dof_names().collect::<Vec<_>>(), expected);
    for (k, name) in Q_ORDER.iter().enumerate() {
        assert_eq!(model.dof_id(name).unwrap(), k);
        assert_eq!(model.dof_id(&format!("{VIRTUAL_PREFIX}{name}")).unwrap(), k);
    }
    // 33 frames of the hand; the (empty) robot of `virtual_only` adds its root frame.
    let hand_frames: Vec<&str> = model.frame_names().filter_map(|f| f.strip_prefix(VIRTUAL_PREFIX)).collect();
    assert_eq!(hand_frames, FRAMES);
    assert_eq!(model.n_frames(), 33 + 1);
    for frame in FRAMES {
        assert_eq!(
            model.frame_id(frame).unwrap(),
            model.frame_id(&format!("{VIRTUAL_PREFIX}{frame}")).unwrap()
        );
    }
    // 30 point masses + 25 inertias = 55 coordinates and 55 components.
    assert_eq!(model.n_coordinates(), 55);
    assert_eq!(model.n_components(), 55);
}

#[test]
fn urdf_inertials_become_point_masses_and_inertias() {
    let urdf = read_urdf_file(HAND_URDF, &PackageDirs::default()).unwrap();
    let m = &urdf.mechanism;
    let coords: HashMap<&str, &Coordinate> = m.coordinates().collect();
    let comps: HashMap<&str, &Component> = m.components().collect();
    let inertials = reference_inertials();
    assert_eq!(inertials.len(), 30);
    let mass_coords = coords.keys().filter(|k| k.ends_with("_mass_coord")).count();
    let inertia_coords = coords.keys().filter(|k| k.ends_with("_inertia_coord")).count();
    assert_eq!((mass_coords, inertia_coords), (30, 25));
    assert_eq!(coords.len(), 55);
    assert_eq!(comps.len(), 55);
    for link in ["world", "rh_manipulator", "rh_imu"] {
        assert!(
            !coords.contains_key(format!("{link}_mass_coord").as_str()),
            "{link} has no inertial"
        );
    }
    for (link, mass, com, inertia) in &inertials {
        let coord_name = format!("{link}_mass_coord");
        let coord = coords.get(coord_name.as_str()).unwrap_or_else(|| panic!("missing {coord_name}"));
        match coord {
            Coordinate::FrameOrigin { frame } => {
                assert_eq!(frame, link);
                assert_eq!(*com, Z0, "{link}: a FrameOrigin mass coordinate needs a zero COM");
            }
            Coordinate::FramePoint { frame, point } => {
                assert_eq!(frame, link);
                assert_ne!(*com, Z0, "{link}: a zero COM should give a FrameOrigin");
                assert_eq!(point.as_slice(), com.as_slice(), "{link} COM");
            }
            other => panic!("{coord_name} is {other:?}"),
        }
        match comps[format!("{link}_mass").as_str()] {
            Component::PointMass { coord, mass: m } => {
                assert_eq!(coord, &coord_name);
                assert_eq!(m, mass, "{link} mass");
            }
            other => panic!("{link}_mass is {other:?}"),
        }
        let inertia_name = format!("{link}_inertia");
        if *inertia == Z0 {
            assert!(
                !comps.contains_key(inertia_name.as_str()),
                "{link}: zero inertia must not create a component"
            );
            assert!(!coords.contains_key(format!("{link}_inertia_coord").as_str()));
        } else {
            match comps[inertia_name.as_str()] {
                Component::Inertia { coord, inertia: i } => {
                    assert_eq!(coord, &format!("{link}_inertia_coord"));
                    let expected = vm_core::Mat3::from_diagonal(&Vec3::from(*inertia));
                    assert_eq!(*i, expected, "{link} inertia");
                }
                other => panic!("{inertia_name} is {other:?}"),
            }
            match coords[format!("{link}_inertia_coord").as_str()] {
                Coordinate::FrameAngularVelocity { frame } => assert_eq!(frame, link),
                other => panic!("{link}_inertia_coord is {other:?}"),
            }
        }
    }
    // The tip links have no <origin> in their <inertial>: identity, i.e. the frame origin.
    for tip in ["rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip"] {
        assert!(
            matches!(coords[format!("{tip}_mass_coord").as_str()], Coordinate::FrameOrigin { frame } if frame == tip),
            "{tip}"
        );
    }
    // The compiled model evaluates the tip mass coordinate at the tip frame's origin.
    let model = System::virtual_only("hand", urdf.mechanism.clone()).compile().unwrap();
    let data = data_at(&model, &pseudo_random_q(7));
    let id = model.coordinate_id("rh_fftip_mass_coord").unwrap();
    let p = position(&model, &data, "rh_fftip");
    assert_eq!(data.coordinate_value(&model, id), p.as_slice());
}

#[test]
fn joint_limits_are_kept_as_data() {
    let model = hand_model();
    let l = model.joint_limits("rh_FFJ3").expect("FFJ3 has limits");
    assert_eq!((l.lower, l.upper), (-0.2617993877991494, FRAC_PI_2));
    assert_eq!((l.effort, l.velocity), (2.0, 2.0));
    // Spec §3.2, "Exact limit values".
    let j4 = 0.3490658503988659;
    let j3 = (-0.2617993877991494, FRAC_PI_2);
    let mut exact: Vec<(String, (f64, f64))> = vec![];
    for f in ["FF", "MF", "RF", "LF"] {
        exact.push((format!("rh_{f}J4"), (-j4, j4)));
        exact.push((format!("rh_{f}J3"), j3));
        exact.push((format!("rh_{f}J2"), (0.0, FRAC_PI_2)));
        exact.push((format!("rh_{f}J1"), (0.0, FRAC_PI_2)));
    }
    exact.extend([
        ("rh_LFJ5".into(), (0.0, FRAC_PI_4)),
        ("rh_WRJ2".into(), (-FRAC_PI_6, 0.17453292519943295)),
        ("rh_WRJ1".into(), (-0.6981317007977318, 0.4886921905584123)),
        ("rh_THJ5".into(), (-FRAC_PI_3, FRAC_PI_3)),
        ("rh_THJ4".into(), (0.0, 1.2217304763960306)),
        ("rh_THJ3".into(), (-0.20943951023931953, 0.20943951023931953)),
        ("rh_THJ2".into(), (-0.6981317007977318, 0.6981317007977318)),
    ]);
    for (joint, (lower, upper)) in &exact {
        // The URDF's decimal values are the constants to the last bit, or one ulp off for the
        // π fractions (−0.5235987755982988 is one ulp above −π/6).
        let l = model.joint_limits(joint).unwrap_or_else(|| panic!("{joint} has limits"));
        let ulp = |x: f64| 2.0 * f64::EPSILON * x.abs();
        assert!(
            (l.lower - lower).abs() <= ulp(*lower) && (l.upper - upper).abs() <= ulp(*upper),
            "{joint}: {l:?}"
        );
    }
    // THJ1's lower limit is printed rounded (−0.2618) in the table; the upper is π/2.
    let th1 = model.joint_limits("rh_THJ1").unwrap();
    assert!((th1.lower - -0.2618).abs() <= 5e-5 && th1.upper == FRAC_PI_2);
    assert_eq!((th1.effort, th1.velocity), (1.0, 4.0));
    let th5 = model.joint_limits(".virtual_mechanism.rh_THJ5").unwrap();
    assert_eq!((th5.effort, th5.velocity), (5.0, 4.0));
    // Fixed joints have none; every actuated joint has them.
    for fixed in ["rh_world_joint", "rh_FFtip", "rh_thtip", "rh_palm_to_imu"] {
        assert!(model.joint_limits(fixed).is_none(), "{fixed}");
    }
    assert!(Q_ORDER.iter().all(|j| model.joint_limits(j).is_some()));
    assert!(model.joint_limits("rh_no_such_joint").is_none());
    // The limits are data: a configuration outside them is still evaluated.
    let mut q = [0.0; 24];
    q[3] = 3.0; // FFJ3 well beyond π/2.
    let data = data_at(&model, &q);
    check_against_reference(&model, &data, &q, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// 3. Mass matrix.
// ---------------------------------------------------------------------------------------------

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let model = hand_model();
    let mut configurations = vec![[0.0; 24], preshape_medium_wrap()];
    configurations.extend((100..110).map(pseudo_random_q));
    for q in &configurations {
        let (_, m) = hand_mass_matrix(&model, q);
        for i in 0..24 {
            for j in 0..24 {
                assert_eq!(m[i * 24 + j], m[j * 24 + i], "M[{i},{j}] at q = {q:?}");
            }
        }
        let mut chol = m.clone();
        vm_core::sparse::dense_cholesky(&mut chol, 24).unwrap_or_else(|k| panic!("Cholesky fails at column {k}, q = {q:?}"));
        let eig = symmetric_eigenvalues(&m, 24);
        assert!(eig[0] > 0.0, "smallest eigenvalue {} at q = {q:?}", eig[0]);
    }
}

#[test]
fn mass_matrix_matches_reference() {
    let model = hand_model();
    let mut configurations = vec![[0.0; 24], preshape_medium_wrap()];
    configurations.extend((200..210).map(pseudo_random_q));
    for q in &configurations {
        let (_, m) = hand_mass_matrix(&model, q);
        let reference = reference_mass_matrix(q);
        for i in 0..24 {
            for j in 0..24 {
                let (a, b) = (m[i * 24 + j], reference[i * 24 + j]);
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()) + 1e-15,
                    "M[{}, {}] = {a:e}, reference {b:e} (q = {q:?})",
                    Q_ORDER[i],
                    Q_ORDER[j]
                );
            }
        }
    }
}

#[test]
fn mass_matrix_spec_numbers_at_zero() {
    let model = hand_model();
    let (_, m) = hand_mass_matrix(&model, &[0.0; 24]);
    let diag = |joint: &str| {
        let k = model.dof_id(joint).unwrap();
        m[k * 24 + k]
    };
    // §2.4: diagonal inertias range from 3.3e-6 (J1 of each finger) to 1.2e-2 (WRJ2).
    let all: Vec<f64> = (0..24).map(|k| m[k * 24 + k]).collect();
    let (min, max) = all.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert_eq!(two_digits(min), "3.3e-6", "smallest diagonal {min:e}");
    assert_eq!(two_digits(max), "1.2e-2", "largest diagonal {max:e}");
    for j1 in ["rh_FFJ1", "rh_MFJ1", "rh_RFJ1", "rh_LFJ1"] {
        assert_eq!(two_digits(diag(j1)), "3.3e-6", "{j1}");
        // Exactly: distal mass at 12 mm, tip mass at 26 mm, distal ixx (lever arms are differences
        // of world positions ~0.4 m, so allow rounding).
        let exact = 0.012 * 0.012f64.powi(2) + 0.001 * 0.026f64.powi(2) + 9.4e-7;
        assert!((diag(j1) - exact).abs() <= 1e-12 * exact, "{j1}: {:e} vs {exact:e}", diag(j1));
    }
    assert_eq!(diag("rh_WRJ2"), max);
    // §2.4: "The smallest eigenvalue of M at q = 0 is 8.2e-7".
    let eig = symmetric_eigenvalues(&m, 24);
    assert_eq!(two_digits(eig[0]), "8.2e-7", "smallest eigenvalue {:e}", eig[0]);
    assert!(eig[23] > 0.0);
    // Cross-check the Jacobi solver by Sylvester's law of inertia: M − σI is positive definite
    // exactly for σ < λ_min, so Cholesky must succeed just below λ_min and fail just above.
    // (Inverse iteration converges too slowly here: the four finger-distal modes give
    // λ₂/λ₁ = 1.0018.)
    let shifted_cholesky = |sigma: f64| {
        let mut a = m.clone();
        (0..24).for_each(|k| a[k * 24 + k] -= sigma);
        vm_core::sparse::dense_cholesky(&mut a, 24).is_ok()
    };
    assert!(shifted_cholesky(eig[0] * (1.0 - 1e-6)));
    assert!(!shifted_cholesky(eig[0] * (1.0 + 1e-6)));
}

#[test]
fn kinetic_energy_is_half_qd_m_qd() {
    let model = hand_model();
    let q = pseudo_random_q(42);
    let qd = pseudo_random_q(43);
    let mut data = data_at(&model, &q);
    for (name, v) in Q_ORDER.iter().zip(&qd) {
        let d = model.dof_id(name).unwrap();
        data.qd_mut()[d] = *v;
    }
    forward_dynamics(&model, &mut data).unwrap();
    let mut m = vec![0.0; 24 * 24];
    dense_mass_matrix(&model, &data, &mut m);
    let quad: f64 = (0..24).map(|i| (0..24).map(|j| qd[i] * m[i * 24 + j] * qd[j]).sum::<f64>()).sum();
    let kinetic = data.energy().kinetic;
    assert!((kinetic - 0.5 * quad).abs() <= 1e-12 * kinetic, "{kinetic} vs {}", 0.5 * quad);
}

// ---------------------------------------------------------------------------------------------
// 4. package:// resolution.
// ---------------------------------------------------------------------------------------------

/// A fresh directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("vm-core-urdf-hand-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

#[test]
fn package_uris_resolve() {
    let tmp = TempDir::new("packages");
    // A package whose directory name differs from its name: found through package.xml.
    let pkg = tmp.0.join("src").join("my_pkg_source");
    write(
        &pkg.join("package.xml"),
        "<?xml version=\"1.0\"?>\n<package format=\"2\">\n  <name>my_pkg</name>\n</package>\n",
    );
    write(&pkg.join("meshes").join("a.stl"), "solid a\nendsolid a\n");
    let urdf_dir = pkg.join("urdf").join("nested");
    std::fs::create_dir_all(&urdf_dir).unwrap();
    // A package found by its directory name.
    let named = tmp.0.join("other_pkg");
    write(&named.join("meshes").join("b.stl"), "solid b\nendsolid b\n");
    std::fs::create_dir_all(named.join("urdf")).unwrap();
    let unrelated = tmp.0.join("unrelated");
    std::fs::create_dir_all(&unrelated).unwrap();

    let none = PackageDirs::default();
    // Walking up from the URDF's directory to the package.xml.
    let found = resolve_package_uri("package://my_pkg/meshes/a.stl", &urdf_dir, &none).unwrap();
    assert_eq!(found, pkg.join("meshes").join("a.stl"));
    assert!(found.exists());
    // Walking up to a directory named like the package.
    let found = resolve_package_uri("package://other_pkg/meshes/b.stl", &named.join("urdf"), &none).unwrap();
    assert_eq!(found, named.join("meshes").join("b.stl"));
    // Through the explicit map, from a directory where walking up finds nothing.
    assert!(resolve_package_uri("package://my_pkg/meshes/a.stl", &unrelated, &none).is_err());
    let map = PackageDirs {
        packages: HashMap::from([("my_pkg".to_owned(), pkg.clone())]),
    };
    assert_eq!(
        resolve_package_uri("package://my_pkg/meshes/a.stl", &unrelated, &map).unwrap(),
        pkg.join("meshes").join("a.stl")
    );
    // file:// and plain relative paths are relative to the base directory.
    assert_eq!(
        resolve_package_uri("file://meshes/a.stl", &pkg, &none).unwrap(),
        pkg.join("meshes").join("a.stl")
    );
    assert_eq!(
        resolve_package_uri("meshes/a.stl", &pkg, &none).unwrap(),
        pkg.join("meshes").join("a.stl")
    );

    // Missing: unknown package, missing file in a known package, no path after the package,
    // a map entry pointing nowhere. Each is Error::Package naming the URI, never a panic.
    let ghost_dir = PackageDirs {
        packages: HashMap::from([("ghost".to_owned(), tmp.0.join("does_not_exist"))]),
    };
    for (uri, base, dirs) in [
        ("package://no_such_pkg/meshes/a.stl", &urdf_dir, &none),
        ("package://my_pkg/meshes/missing.stl", &urdf_dir, &none),
        ("package://my_pkg", &urdf_dir, &none),
        ("package://ghost/meshes/a.stl", &urdf_dir, &ghost_dir),
        ("meshes/missing.stl", &pkg, &none),
    ] {
        let err = resolve_package_uri(uri, base, dirs).expect_err(uri);
        match &err {
            Error::Package { uri: u, searched } => {
                assert_eq!(u, uri);
                assert_eq!(searched, base);
            }
            other => panic!("{uri}: expected Error::Package, got {other:?}"),
        }
        assert!(err.to_string().contains(uri), "{err}");
    }

    // Through a URDF: meshes resolve relative to the document; an unresolvable mesh is kept
    // as data (resolved = None), not an error.
    let text = r#"<robot name="r">
        <link name="base"/>
        <link name="arm">
          <visual><geometry><mesh filename="package://my_pkg/meshes/a.stl" scale="1 2 3"/></geometry></visual>
          <collision><geometry><mesh filename="package://missing_pkg/x.stl"/></geometry></collision>
        </link>
        <joint name="j" type="revolute">
          <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
          <limit lower="-1" upper="1" effort="1" velocity="1"/>
        </joint>
      </robot>"#;
    let robot = read_urdf_str(text, "<mesh test>", &urdf_dir, &none).unwrap();
    let arm = robot.geometry.iter().find(|g| g.link == "arm").unwrap();
    match &arm.visuals[0].geometry {
        vm_core::urdf::Geometry::Mesh { uri, resolved, scale } => {
            assert_eq!(uri, "package://my_pkg/meshes/a.stl");
            assert_eq!(resolved.as_deref(), Some(pkg.join("meshes").join("a.stl").as_path()));
            assert_eq!(*scale, Vec3::new(1.0, 2.0, 3.0));
        }
        other => panic!("{other:?}"),
    }
    match &arm.collisions[0].geometry {
        vm_core::urdf::Geometry::Mesh { resolved, scale, .. } => {
            assert_eq!(*resolved, None);
            assert_eq!(*scale, Vec3::repeat(1.0));
        }
        other => panic!("{other:?}"),
    }
}

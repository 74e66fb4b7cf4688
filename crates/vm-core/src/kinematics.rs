//! Forward kinematics of the frame trees and evaluation of the coordinate DAG.
//!
//! Coordinates are evaluated two ways: the control step's kernels (one loop per run of one kind,
//! no Jacobians, [`update_active_coordinates`]) and the generic evaluation (any kind, with
//! Jacobians). Each kind's formula is one inline function (`*_motion`, `sum_or_difference_rows`,
//! `write_constant`) that both call, so the two agree bit for bit.

use crate::coordinate::{CoordInfo, CoordKernel, CoordOp, NORM_EPSILON};
use crate::data::Data;
use crate::math::{axis_angle, Mat3, Vec3};
use crate::model::{JointOp, Model};
use crate::shape::{signed_distance_world, ShapeState};

/// Frame poses, twists and velocity-product accelerations (world frame, at each frame's
/// origin), and each dof's world motion axis, from `data.q` and `data.qd`.
pub fn forward_kinematics(model: &Model, data: &mut Data) {
    assert_eq!(data.model_id, model.id, "workspace of another model");
    tree_kinematics(model, data, &model.walk);
}

/// The kinematics the controller step needs (skips the robot tree when nothing looks at it).
pub(crate) fn active_kinematics(model: &Model, data: &mut Data) {
    tree_kinematics(model, data, &model.active_walk);
}

fn tree_kinematics(model: &Model, data: &mut Data, walk: &[usize]) {
    for &j in walk {
        let joint = &model.joints[j];
        let (p, c) = (joint.parent, joint.child);
        let rp = data.rot[p];
        let op = data.pos[p];
        let wp = data.omega[p];
        let origin = &data.joint_origin[j];
        // Most origins are pure translations: skip the rotation product for them.
        let r_joint = if data.origin_rotates[j] { rp * origin.rotation } else { rp };
        let o_joint = op + rp * origin.translation;
        let zero = Vec3::zeros();
        let (rc, oc, w_rel, v_rel, a_rel) = match (&joint.op, joint.dof) {
            (JointOp::Revolute { axis }, Some(d)) => {
                let aw = r_joint * axis;
                data.dof_ang[d] = aw;
                data.dof_lin[d] = o_joint.cross(&aw);
                (rotate_about(&r_joint, axis, data.q[d]), o_joint, aw * data.qd[d], zero, zero)
            }
            (JointOp::Prismatic { axis }, Some(d)) => {
                let aw = r_joint * axis;
                data.dof_ang[d] = zero;
                data.dof_lin[d] = aw;
                (r_joint, o_joint + aw * data.q[d], zero, aw * data.qd[d], zero)
            }
            (JointOp::Rail { spline, scaling }, Some(d)) => {
                let (position, first, second) = spline.evaluate(data.q[d] / scaling);
                let tangent = r_joint * first / *scaling;
                data.dof_ang[d] = zero;
                data.dof_lin[d] = tangent;
                let qd = data.qd[d];
                let a_rel = r_joint * second * (qd * qd / (scaling * scaling));
                (r_joint, o_joint + r_joint * position, zero, tangent * qd, a_rel)
            }
            _ => (r_joint, o_joint, zero, zero, zero),
        };
        let delta = oc - op;
        let wdp = data.omega_dot[p];
        data.rot[c] = rc;
        data.pos[c] = oc;
        data.omega[c] = wp + w_rel;
        data.vel[c] = data.vel[p] + wp.cross(&delta) + v_rel;
        data.omega_dot[c] = wdp + wp.cross(&w_rel);
        data.acc[c] = data.acc[p] + wdp.cross(&delta) + wp.cross(&wp.cross(&delta)) + 2.0 * wp.cross(&v_rel) + a_rel;
    }
}

/// `r · Rot(axis, angle)`, with a fast path for the coordinate axes most joints use.
#[inline]
fn rotate_about(r: &Mat3, axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let (c0, c1, c2) = (r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned());
    let axis_rotation = |a: Vec3, b: Vec3, sign: f64| (c * a + sign * s * b, -sign * s * a + c * b);
    match (axis.x, axis.y, axis.z) {
        (x, 0.0, 0.0) if x.abs() == 1.0 => {
            let (b1, b2) = axis_rotation(c1, c2, x);
            Mat3::from_columns(&[c0, b1, b2])
        }
        (0.0, y, 0.0) if y.abs() == 1.0 => {
            let (b2, b0) = axis_rotation(c2, c0, y);
            Mat3::from_columns(&[b0, c1, b2])
        }
        (0.0, 0.0, z) if z.abs() == 1.0 => {
            let (b0, b1) = axis_rotation(c0, c1, z);
            Mat3::from_columns(&[b0, b1, c2])
        }
        _ => r * axis_angle(axis, angle),
    }
}

/// Evaluates the coordinates the controller needs (the active ones), with the Jacobians the
/// mass matrix needs.
pub fn update_active_coordinates(model: &Model, data: &mut Data) {
    assert_eq!(data.model_id, model.id, "workspace of another model");
    for run in &model.coord_runs {
        let coords = &model.coords[run.start..run.end];
        let Data {
            q,
            qd,
            rot,
            pos,
            omega,
            vel,
            omega_dot,
            acc,
            z,
            zd,
            za,
            params,
            shapes,
            shape_normal,
            ..
        } = data;
        match run.kernel {
            CoordKernel::FrameOrigin => {
                for c in coords {
                    let CoordOp::FrameOrigin { frame } = c.op else {
                        unreachable!("a frame-origin run")
                    };
                    let (x, v, a) = frame_point_motion(
                        &pos[frame],
                        &vel[frame],
                        &acc[frame],
                        &omega[frame],
                        &omega_dot[frame],
                        &Vec3::zeros(),
                    );
                    write3(z, zd, za, c.z, &x, &v, &a);
                }
            }
            CoordKernel::FramePoint => {
                for c in coords {
                    let CoordOp::FramePoint { frame, point } = c.op else {
                        unreachable!("a frame-point run")
                    };
                    let (x, v, a) = frame_point_motion(
                        &pos[frame],
                        &vel[frame],
                        &acc[frame],
                        &omega[frame],
                        &omega_dot[frame],
                        &(rot[frame] * point),
                    );
                    write3(z, zd, za, c.z, &x, &v, &a);
                }
            }
            CoordKernel::FrameAngularVelocity => {
                for c in coords {
                    let CoordOp::FrameAngularVelocity { frame } = c.op else {
                        unreachable!("an angular-velocity run")
                    };
                    let (x, v, a) = angular_velocity_motion(&omega[frame], &omega_dot[frame]);
                    write3(z, zd, za, c.z, &x, &v, &a);
                }
            }
            CoordKernel::JointSubspace => {
                for c in coords {
                    let CoordOp::JointSubspace { dof } = c.op else {
                        unreachable!("a joint-subspace run")
                    };
                    let (x, v, a) = joint_subspace_motion(q, qd, dof);
                    write1(z, zd, za, c.z, x, v, a);
                }
            }
            CoordKernel::Constant1 => {
                for c in coords {
                    let CoordOp::Constant { param } = c.op else {
                        unreachable!("a constant run")
                    };
                    write_constant(z, zd, za, c.z, &params[param..param + 1]);
                }
            }
            CoordKernel::Difference1 => differences::<1>(model, coords, z, zd, za),
            CoordKernel::Difference3 => differences::<3>(model, coords, z, zd, za),
            CoordKernel::ShapeDistance => {
                for c in coords {
                    let CoordOp::ShapeDistance { point, shape } = c.op else {
                        unreachable!("a shape-distance run")
                    };
                    let (x, v, a, normal) = shape_distance_motion(model, &shapes[shape], z, zd, za, model.coords[point].z);
                    write1(z, zd, za, c.z, x, v, a);
                    shape_normal[shape] = normal;
                }
            }
            CoordKernel::Generic => evaluate_coordinates(model, data, run.start..run.end, false),
        }
    }
}

/// Position, velocity and velocity-product acceleration of the point `delta` (world axes)
/// away from a frame's origin, from the frame's origin motion and its ω, ω̇.
#[inline(always)]
fn frame_point_motion(pos: &Vec3, vel: &Vec3, acc: &Vec3, w: &Vec3, w_dot: &Vec3, delta: &Vec3) -> (Vec3, Vec3, Vec3) {
    let x = pos + delta;
    let v = vel + w.cross(delta);
    let a = acc + w_dot.cross(delta) + w.cross(&w.cross(delta));
    (x, v, a)
}

/// z, ż, α of a frame's angular velocity: no configuration (z = 0), ż = ω, α = ω̇.
#[inline(always)]
fn angular_velocity_motion(w: &Vec3, w_dot: &Vec3) -> (Vec3, Vec3, Vec3) {
    (Vec3::zeros(), *w, *w_dot)
}

/// z, ż, α of a joint subspace: the dof's q, q̇ and no velocity-product term.
#[inline(always)]
fn joint_subspace_motion(q: &[f64], qd: &[f64], dof: usize) -> (f64, f64, f64) {
    (q[dof], qd[dof], 0.0)
}

/// A constant: z = `value`, at rest.
#[inline(always)]
fn write_constant(z: &mut [f64], zd: &mut [f64], za: &mut [f64], o: usize, value: &[f64]) {
    let n = value.len();
    z[o..o + n].copy_from_slice(value);
    zd[o..o + n].fill(0.0);
    za[o..o + n].fill(0.0);
}

/// Rows `o..o + len` = rows `a..` + `sign` · rows `b..` of z, ż and α (a sum, or a difference
/// with `sign` −1).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sum_or_difference_rows(z: &mut [f64], zd: &mut [f64], za: &mut [f64], o: usize, a: usize, b: usize, sign: f64, len: usize) {
    for r in 0..len {
        z[o + r] = z[a + r] + sign * z[b + r];
        zd[o + r] = zd[a + r] + sign * zd[b + r];
        za[o + r] = za[a + r] + sign * za[b + r];
    }
}

/// d, ḋ, d̈ (velocity-product part) of the signed distance from the point at `z[p..p + 3]` to
/// `shape`, and the outward normal (world axes): ḋ = n·ẋ, d̈ = n·α + ẋᵀ H ẋ with the shape's
/// Hessian H in its own axes.
#[inline(always)]
fn shape_distance_motion(model: &Model, shape: &ShapeState, z: &[f64], zd: &[f64], za: &[f64], p: usize) -> (f64, f64, f64, Vec3) {
    let x = Vec3::new(z[p], z[p + 1], z[p + 2]);
    let xd = Vec3::new(zd[p], zd[p + 1], zd[p + 2]);
    let xa = Vec3::new(za[p], za[p + 1], za[p + 2]);
    let (d, normal, hessian, rotation) = signed_distance_world(shape, &model.hulls, &x);
    let xd_local = rotation.transpose() * xd;
    (d, normal.dot(&xd), normal.dot(&xa) + xd_local.dot(&(hessian * xd_local)), normal)
}

#[inline(always)]
fn write1(z: &mut [f64], zd: &mut [f64], za: &mut [f64], o: usize, x: f64, v: f64, a: f64) {
    z[o] = x;
    zd[o] = v;
    za[o] = a;
}

#[inline(always)]
fn write3(z: &mut [f64], zd: &mut [f64], za: &mut [f64], o: usize, x: &Vec3, v: &Vec3, a: &Vec3) {
    z[o..o + 3].copy_from_slice(x.as_slice());
    zd[o..o + 3].copy_from_slice(v.as_slice());
    za[o..o + 3].copy_from_slice(a.as_slice());
}

/// A run of N-D differences a − b (no Jacobians).
#[inline(always)]
fn differences<const N: usize>(model: &Model, coords: &[CoordInfo], z: &mut [f64], zd: &mut [f64], za: &mut [f64]) {
    for c in coords {
        let CoordOp::Difference { a, b, .. } = c.op else {
            unreachable!("a difference run")
        };
        // Exactly the generic path's rows, with N known: the compiler folds `+ (−1)·b` into
        // `− b` (the same value: the negation is exact).
        sum_or_difference_rows(z, zd, za, c.z, model.coords[a].z, model.coords[b].z, -1.0, N);
    }
}

/// Kinematics plus every coordinate (also those no component uses): for inspection.
pub fn update_all(model: &Model, data: &mut Data) {
    assert_eq!(data.model_id, model.id, "workspace of another model");
    forward_kinematics(model, data);
    evaluate_coordinates(model, data, 0..model.coords.len(), true);
}

/// Writes z, ż, α of coordinates `range` (in evaluation order; inputs must be current), and J
/// where `all_jacobians` or the step needs it.
pub(crate) fn evaluate_coordinates(model: &Model, data: &mut Data, range: std::ops::Range<usize>, all_jacobians: bool) {
    let Data {
        q,
        qd,
        rot,
        pos,
        omega,
        vel,
        omega_dot,
        acc,
        dof_ang,
        dof_lin,
        z,
        zd,
        za,
        jac,
        params,
        shapes,
        shape_normal,
        ..
    } = data;
    let col_map = &model.col_map;
    for c in &model.coords[range] {
        let cols = &model.col_index[c.cols.0..c.cols.1];
        let n = cols.len();
        let (o, jo) = (c.z, c.jac);
        let with_jacobian = all_jacobians || c.needs_jacobian;
        match c.op {
            CoordOp::FrameOrigin { frame } | CoordOp::FramePoint { frame, .. } => {
                let delta = match c.op {
                    CoordOp::FramePoint { point, .. } => rot[frame] * point,
                    _ => Vec3::zeros(),
                };
                let (x, v, a) = frame_point_motion(&pos[frame], &vel[frame], &acc[frame], &omega[frame], &omega_dot[frame], &delta);
                write3(z, zd, za, o, &x, &v, &a);
                if with_jacobian {
                    for (k, &d) in cols.iter().enumerate() {
                        set_column3(jac, jo, n, k, &(dof_ang[d].cross(&x) + dof_lin[d]));
                    }
                }
            }
            CoordOp::FrameAngularVelocity { frame } => {
                let (x, v, a) = angular_velocity_motion(&omega[frame], &omega_dot[frame]);
                write3(z, zd, za, o, &x, &v, &a);
                if with_jacobian {
                    for (k, &d) in cols.iter().enumerate() {
                        set_column3(jac, jo, n, k, &dof_ang[d]);
                    }
                }
            }
            CoordOp::JointSubspace { dof } => {
                let (x, v, a) = joint_subspace_motion(q, qd, dof);
                write1(z, zd, za, o, x, v, a);
                if with_jacobian {
                    jac[jo] = 1.0;
                }
            }
            CoordOp::Constant { param } => {
                write_constant(z, zd, za, o, &params[param..param + c.len]);
            }
            CoordOp::Difference { a, b, map_a, map_b } | CoordOp::Sum { a, b, map_a, map_b } => {
                let sign = if matches!(c.op, CoordOp::Sum { .. }) { 1.0 } else { -1.0 };
                let (ca, cb) = (&model.coords[a], &model.coords[b]);
                sum_or_difference_rows(z, zd, za, o, ca.z, cb.z, sign, c.len);
                if with_jacobian {
                    sum_or_difference_jacobian(jac, col_map, c, (ca, map_a), (cb, map_b), sign);
                }
            }
            CoordOp::Stack { a, b, map_a, map_b } => {
                let (ca, cb) = (&model.coords[a], &model.coords[b]);
                if with_jacobian {
                    jac[jo..jo + c.len * n].fill(0.0);
                }
                for (part, map, row0) in [(ca, map_a, 0), (cb, map_b, ca.len)] {
                    let np = part.ncols();
                    for r in 0..part.len {
                        z[o + row0 + r] = z[part.z + r];
                        zd[o + row0 + r] = zd[part.z + r];
                        za[o + row0 + r] = za[part.z + r];
                        if with_jacobian {
                            for k in 0..np {
                                jac[jo + (row0 + r) * n + col_map[map + k]] = jac[part.jac + r * np + k];
                            }
                        }
                    }
                }
            }
            CoordOp::Slice { source, indices } => {
                let s = &model.coords[source];
                for (r, &i) in model.slice_indices[indices..indices + c.len].iter().enumerate() {
                    z[o + r] = z[s.z + i];
                    zd[o + r] = zd[s.z + i];
                    za[o + r] = za[s.z + i];
                    if with_jacobian {
                        jac.copy_within(s.jac + i * n..s.jac + (i + 1) * n, jo + r * n);
                    }
                }
            }
            CoordOp::Norm { source } => {
                let s = &model.coords[source];
                let (norm, velocity, acceleration) = norm_motion(z, zd, za, s.z, s.len);
                write1(z, zd, za, o, norm, velocity, acceleration);
                for k in 0..if with_jacobian { n } else { 0 } {
                    let mut sum = 0.0;
                    for r in 0..s.len {
                        sum += z[s.z + r] * jac[s.jac + r * n + k];
                    }
                    jac[jo + k] = sum / norm;
                }
            }
            CoordOp::Rotated {
                source,
                frame,
                map_source,
                map_frame,
            } => {
                let s = &model.coords[source];
                let rt: Mat3 = rot[frame].transpose();
                let zw = Vec3::new(z[s.z], z[s.z + 1], z[s.z + 2]);
                let zdw = Vec3::new(zd[s.z], zd[s.z + 1], zd[s.z + 2]);
                let zaw = Vec3::new(za[s.z], za[s.z + 1], za[s.z + 2]);
                let (x, v, a) = rotated_motion(&rt, &omega[frame], &omega_dot[frame], &zw, &zdw, &zaw);
                write3(z, zd, za, o, &x, &v, &a);
                if !with_jacobian {
                    continue;
                }
                jac[jo..jo + 3 * n].fill(0.0);
                let ns = s.ncols();
                for k in 0..ns {
                    let col = rt * Vec3::new(jac[s.jac + k], jac[s.jac + ns + k], jac[s.jac + 2 * ns + k]);
                    add_column3(jac, jo, n, col_map[map_source + k], &col);
                }
                let (fa, fb) = model.frames[frame].support;
                for (k, &d) in model.support[fa..fb].iter().enumerate() {
                    add_column3(jac, jo, n, col_map[map_frame + k], &(rt * zw.cross(&dof_ang[d])));
                }
            }
            CoordOp::ShapeDistance { point, shape } => {
                let p = &model.coords[point];
                let (x, v, a, normal) = shape_distance_motion(model, &shapes[shape], z, zd, za, p.z);
                write1(z, zd, za, o, x, v, a);
                shape_normal[shape] = normal;
                for k in 0..if with_jacobian { n } else { 0 } {
                    jac[jo + k] = normal.x * jac[p.jac + k] + normal.y * jac[p.jac + n + k] + normal.z * jac[p.jac + 2 * n + k];
                }
            }
        }
    }
}

/// The norm √(|s|² + ε²) of the `len` rows from `s` and its ż, α (velocity-product part):
/// ż = sᵀṡ / ‖s‖, α = (sᵀα_s + |ṡ|² − ż²) / ‖s‖. The ε keeps it smooth at zero.
#[inline(always)]
fn norm_motion(z: &[f64], zd: &[f64], za: &[f64], s: usize, len: usize) -> (f64, f64, f64) {
    let (mut zz, mut z_zd, mut zd_zd, mut z_za) = (0.0, 0.0, 0.0, 0.0);
    for r in 0..len {
        zz += z[s + r] * z[s + r];
        z_zd += z[s + r] * zd[s + r];
        zd_zd += zd[s + r] * zd[s + r];
        z_za += z[s + r] * za[s + r];
    }
    let norm = (zz + NORM_EPSILON * NORM_EPSILON).sqrt();
    let velocity = z_zd / norm;
    (norm, velocity, (z_za + zd_zd - velocity * velocity) / norm)
}

/// A world vector (z, ż, α: `zw`, `zdw`, `zaw`) in the axes of a frame with rotation R
/// (`rt` = Rᵀ), angular velocity `w` and angular acceleration `w_dot`: the frame's rotation
/// removed from the derivatives.
#[inline(always)]
fn rotated_motion(rt: &Mat3, w: &Vec3, w_dot: &Vec3, zw: &Vec3, zdw: &Vec3, zaw: &Vec3) -> (Vec3, Vec3, Vec3) {
    let x = rt * zw;
    let v = rt * (zdw - w.cross(zw));
    let a = rt * (zaw - 2.0 * w.cross(zdw) + w.cross(&w.cross(zw)) - w_dot.cross(zw));
    (x, v, a)
}

/// J of `c` = J(a) + `sign` · J(b), each input's columns placed by its column map (`map_a`,
/// `map_b` into `col_map`).
#[inline(always)]
fn sum_or_difference_jacobian(
    jac: &mut [f64],
    col_map: &[usize],
    c: &CoordInfo,
    (ca, map_a): (&CoordInfo, usize),
    (cb, map_b): (&CoordInfo, usize),
    sign: f64,
) {
    let (jo, n) = (c.jac, c.ncols());
    jac[jo..jo + c.len * n].fill(0.0);
    let (na, nb) = (ca.ncols(), cb.ncols());
    for r in 0..c.len {
        for k in 0..na {
            jac[jo + r * n + col_map[map_a + k]] += jac[ca.jac + r * na + k];
        }
        for k in 0..nb {
            jac[jo + r * n + col_map[map_b + k]] += sign * jac[cb.jac + r * nb + k];
        }
    }
}

/// Sets column `k` of the 3-row Jacobian block at `jac[jo..]` (rows of `n` columns) to `col`.
#[inline(always)]
fn set_column3(jac: &mut [f64], jo: usize, n: usize, k: usize, col: &Vec3) {
    jac[jo + k] = col.x;
    jac[jo + n + k] = col.y;
    jac[jo + 2 * n + k] = col.z;
}

/// Adds `col` to column `k` of the 3-row Jacobian block at `jac[jo..]` (rows of `n` columns).
#[inline(always)]
fn add_column3(jac: &mut [f64], jo: usize, n: usize, k: usize, col: &Vec3) {
    jac[jo + k] += col.x;
    jac[jo + n + k] += col.y;
    jac[jo + 2 * n + k] += col.z;
}

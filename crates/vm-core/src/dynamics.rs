//! Forces, mass matrix and forward dynamics of the virtual mechanism.

use crate::component::{ActiveComponent, ComponentKind, GainLayout, Kernel};
use crate::coordinate::CoordOp;
use crate::coordinate::MAX_COORDINATE_LEN;
use crate::data::{Data, Energy};
use crate::error::{Error, Result};
use crate::kinematics::{active_kinematics, update_active_coordinates};
use crate::math::{Mat3, Vec3};
use crate::model::Model;
use crate::settings::MassSolver;
use crate::sparse::{dense_cholesky, dense_cholesky_solve};

/// Kinematics, coordinates, forces, mass matrix and the virtual accelerations q̈ᵛ = M⁻¹ f at
/// the current state. Robot components are not evaluated (they are the plant).
pub fn forward_dynamics(model: &Model, data: &mut Data) -> Result<()> {
    forward_dynamics_with(model, data, true)
}

/// [`forward_dynamics`]; with `energy` false the energies are skipped (see
/// [`generalized_forces_with`]).
pub(crate) fn forward_dynamics_with(model: &Model, data: &mut Data, energy: bool) -> Result<()> {
    data.check_belongs_to(model)?;
    active_kinematics(model, data);
    update_active_coordinates(model, data);
    generalized_forces_with(model, data, energy);
    mass_matrix(model, data);
    solve_accelerations(model, data)
}

/// `data.tau = −Σ JᵀF` over the virtual and system components, and the energies.
/// Coordinates must be current.
///
/// Forces are summed per coordinate, then pushed back through the coordinate DAG in reverse
/// evaluation order (a difference passes +F to one input and −F to the other, a norm passes
/// F·ẑ, ...) down to frame-level coordinates, which apply them to the degrees of freedom that
/// move their frame. This is Jᵀ F without forming the Jacobians of composite coordinates.
pub fn generalized_forces(model: &Model, data: &mut Data) {
    generalized_forces_with(model, data, true);
}

/// [`generalized_forces`]; with `energy` false the energies are not computed and
/// `data.energy` keeps its previous value (the forces are the same, bit for bit). The
/// control step uses it for every sub-step but the last, whose start state the energies
/// describe.
pub(crate) fn generalized_forces_with(model: &Model, data: &mut Data, energy: bool) {
    assert_eq!(data.model_id, model.id, "workspace of another model");
    data.tau.fill(0.0);
    data.coord_force[..model.z_active_len].fill(0.0);
    if energy {
        data.energy = component_forces::<true>(model, data);
    } else {
        component_forces::<false>(model, data);
    }
    reverse_pass(model, data);
}

/// The operational-space forces of all active components, accumulated into `coord_force`, run
/// by run (see [`Kernel`]); returns the energies when `ENERGY`.
fn component_forces<const ENERGY: bool>(model: &Model, data: &mut Data) -> Energy {
    let mut energy = Energy::default();
    let Data {
        z,
        zd,
        za,
        params,
        rot,
        coord_force,
        ..
    } = data;
    let (z, zd, za, params, rot) = (&z[..], &zd[..], &za[..], &params[..], &rot[..]);
    for run in &model.component_runs {
        let items = &model.hot_components[run.start..run.end];
        match run.kernel {
            Kernel::ScalarSpring1 => each::<1>(items, z, coord_force, |c, z| {
                let k = params[c.param as usize];
                let f = [k * z[0]];
                if ENERGY {
                    energy.potential += 0.5 * dot(z, &f);
                }
                f
            }),
            Kernel::ScalarSpring3 => each::<3>(items, z, coord_force, |c, z| {
                let k = params[c.param as usize];
                let f = [k * z[0], k * z[1], k * z[2]];
                if ENERGY {
                    energy.potential += 0.5 * dot(z, &f);
                }
                f
            }),
            Kernel::OffsetSpring => each::<1>(items, z, coord_force, |c, z| {
                let e = z[0] - params[c.aux as usize];
                let f = params[c.param as usize] * e;
                if ENERGY {
                    energy.potential += 0.5 * e * f;
                }
                [f]
            }),
            Kernel::OffsetRelu => each::<1>(items, z, coord_force, |c, z| {
                let k = params[c.param as usize];
                let shifted = z[0] - params[c.aux as usize];
                let e = if c.flipped { shifted.min(0.0) } else { shifted.max(0.0) };
                if ENERGY {
                    energy.potential += 0.5 * k * e * e;
                }
                [k * e]
            }),
            Kernel::Relu1 => each::<1>(items, z, coord_force, |c, z| {
                let k = params[c.param as usize];
                let e = if c.flipped { z[0].min(0.0) } else { z[0].max(0.0) };
                if ENERGY {
                    energy.potential += 0.5 * k * (0.0 + e * e);
                }
                [k * e]
            }),
            Kernel::ScalarDamper1 => each::<1>(items, zd, coord_force, |c, zd| {
                let f = [params[c.param as usize] * zd[0]];
                if ENERGY {
                    energy.dissipated_power += dot(zd, &f);
                }
                f
            }),
            Kernel::ScalarDamper3 => each::<3>(items, zd, coord_force, |c, zd| {
                let k = params[c.param as usize];
                let f = [k * zd[0], k * zd[1], k * zd[2]];
                if ENERGY {
                    energy.dissipated_power += dot(zd, &f);
                }
                f
            }),
            Kernel::RectifiedDamper1 => each::<1>(items, z, coord_force, |c, zc| {
                let p = &params[c.param as usize..c.param as usize + 3];
                let (damping, lower, upper) = (p[0], p[1], p[2]);
                let zdc = zd[c.z as usize];
                let mut s = ((zc[0] - lower) / (upper - lower)).clamp(0.0, 1.0);
                if c.flipped {
                    s = 1.0 - s;
                }
                let mut f = damping * s * zdc;
                if c.diodic {
                    f = if c.flipped { f.min(0.0) } else { f.max(0.0) };
                }
                if ENERGY {
                    energy.dissipated_power += dot(&[zdc], &[f]);
                }
                [f]
            }),
            Kernel::ScalarExponentialDamper3 => each::<3>(items, z, coord_force, |c, zc| {
                let (k, decay) = (params[c.param as usize], params[c.param as usize + 1]);
                let zdc = vec3(&zd[c.z as usize..c.z as usize + 3]);
                let fade = (-decay * dot(zc, zc).sqrt()).exp();
                let f = [k * zdc[0] * fade, k * zdc[1] * fade, k * zdc[2] * fade];
                if ENERGY {
                    energy.dissipated_power += dot(zdc.as_slice(), &f);
                }
                f
            }),
            Kernel::WeightlessPointMass => each::<3>(items, za, coord_force, |c, za| {
                let m = params[c.param as usize];
                if ENERGY {
                    let zdc = &zd[c.z as usize..c.z as usize + 3];
                    energy.kinetic += 0.5 * m * dot(zdc, zdc);
                }
                [m * za[0], m * za[1], m * za[2]]
            }),
            Kernel::Inertia => each::<3>(items, zd, coord_force, |c, zdc| {
                let p = &params[c.param as usize..c.param as usize + 9];
                let inertia_world = world_inertia(&rot[c.aux as usize], p);
                let w = Vec3::new(zdc[0], zdc[1], zdc[2]);
                let iw = inertia_world * w;
                let torque = inertia_world * vec3(&za[c.z as usize..c.z as usize + 3]) + w.cross(&iw);
                if ENERGY {
                    energy.kinetic += 0.5 * w.dot(&iw);
                }
                [torque.x, torque.y, torque.z]
            }),
            Kernel::Generic => {
                // (Without ENERGY the energies are computed here but not returned.)
                let mut force = [0.0; MAX_COORDINATE_LEN];
                for hot in items {
                    component_force(model, z, zd, za, params, rot, hot, &mut force, &mut energy);
                    let (start, len) = (hot.z as usize, hot.len as usize);
                    for (acc, f) in coord_force[start..start + len].iter_mut().zip(&force[..len]) {
                        *acc += f;
                    }
                }
            }
        }
    }
    energy
}

/// Runs `kernel` on every component of a run on N-D coordinates, with the kernel's input
/// (`z`, `ż` or `α`) of the component's coordinate, and adds the returned force to the
/// coordinate's accumulated force.
#[inline(always)]
fn each<const N: usize>(
    items: &[ActiveComponent],
    input: &[f64],
    coord_force: &mut [f64],
    mut kernel: impl FnMut(&ActiveComponent, &[f64; N]) -> [f64; N],
) {
    for c in items {
        let start = c.z as usize;
        let x: &[f64; N] = input[start..start + N].try_into().expect("N entries");
        let f = kernel(c, x);
        let acc: &mut [f64; N] = (&mut coord_force[start..start + N]).try_into().expect("N entries");
        for (a, fi) in acc.iter_mut().zip(f) {
            *a += fi;
        }
    }
}

/// The reverse pass of [`generalized_forces`]: the accumulated force of each coordinate,
/// last evaluated first, goes to its inputs (which lie before it in `coord_force`) or to the
/// dofs that move its frame.
fn reverse_pass(model: &Model, data: &mut Data) {
    let Data {
        z,
        coord_force,
        tau,
        dof_ang,
        dof_lin,
        rot,
        shape_normal,
        ..
    } = data;
    for &ci in &model.force_coords {
        let c = &model.coords[ci];
        let len = c.len;
        // Inputs are laid out before their users: split off this coordinate's force.
        let (inputs, own) = coord_force.split_at_mut(c.z);
        let f = &own[..len];
        if f.iter().all(|v| *v == 0.0) {
            continue;
        }
        let cols = &model.col_index[c.cols.0..c.cols.1];
        match c.op {
            CoordOp::FrameOrigin { .. } | CoordOp::FramePoint { .. } => {
                // Per dof: (ω_d × x + v_d)·F = ω_d·(x × F) + v_d·F.
                let x = vec3(&z[c.z..]);
                let f3 = vec3(f);
                let moment = x.cross(&f3);
                for &d in cols {
                    tau[d] -= dof_ang[d].dot(&moment) + dof_lin[d].dot(&f3);
                }
            }
            CoordOp::FrameAngularVelocity { .. } => {
                let f3 = vec3(f);
                for &d in cols {
                    tau[d] -= dof_ang[d].dot(&f3);
                }
            }
            CoordOp::JointSubspace { dof } => tau[dof] -= f[0],
            CoordOp::Constant { .. } => {}
            CoordOp::Difference { a, b, .. } | CoordOp::Sum { a, b, .. } => {
                let sign = if matches!(c.op, CoordOp::Sum { .. }) { 1.0 } else { -1.0 };
                let (za, zb) = (model.coords[a].z, model.coords[b].z);
                for (r, fr) in f.iter().enumerate() {
                    inputs[za + r] += fr;
                    inputs[zb + r] += sign * fr;
                }
            }
            CoordOp::Stack { a, b, .. } => {
                let (ca, cb) = (&model.coords[a], &model.coords[b]);
                for r in 0..ca.len {
                    inputs[ca.z + r] += f[r];
                }
                for r in 0..cb.len {
                    inputs[cb.z + r] += f[ca.len + r];
                }
            }
            CoordOp::Slice { source, indices } => {
                let s = model.coords[source].z;
                for (fr, &i) in f.iter().zip(&model.slice_indices[indices..indices + len]) {
                    inputs[s + i] += fr;
                }
            }
            CoordOp::Norm { source } => {
                let s = &model.coords[source];
                let scale = f[0] / z[c.z];
                for r in 0..s.len {
                    inputs[s.z + r] += scale * z[s.z + r];
                }
            }
            CoordOp::Rotated { source, frame, .. } => {
                // y = Rᵀ z_w: the world vector feels R F, the frame the torque (R F) × z_w.
                let s = model.coords[source].z;
                let f_world = rot[frame] * vec3(f);
                for r in 0..3 {
                    inputs[s + r] += f_world[r];
                }
                let torque = f_world.cross(&vec3(&z[s..]));
                let (fa, fb) = model.frames[frame].support;
                for &d in &model.support[fa..fb] {
                    tau[d] -= dof_ang[d].dot(&torque);
                }
            }
            CoordOp::ShapeDistance { point, shape } => {
                let p = model.coords[point].z;
                let n = shape_normal[shape];
                for r in 0..3 {
                    inputs[p + r] += f[0] * n[r];
                }
            }
        }
    }
}

#[inline]
fn gain_times(layout: GainLayout, p: &[f64], x: &[f64], out: &mut [f64]) {
    match layout {
        GainLayout::Scalar => {
            for (o, v) in out.iter_mut().zip(x) {
                *o = p[0] * v;
            }
        }
        GainLayout::Diagonal => {
            for i in 0..3 {
                out[i] = p[i] * x[i];
            }
        }
        GainLayout::Matrix => {
            for r in 0..3 {
                out[r] = p[3 * r] * x[0] + p[3 * r + 1] * x[1] + p[3 * r + 2] * x[2];
            }
        }
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// log(cosh(x)) without overflow.
#[inline]
fn log_cosh(x: f64) -> f64 {
    let a = x.abs();
    a + (-2.0 * a).exp().ln_1p() - std::f64::consts::LN_2
}

fn vec3(s: &[f64]) -> Vec3 {
    Vec3::new(s[0], s[1], s[2])
}

/// Operational-space force of one component (written to `force[..len]`), adding its stored
/// energy, kinetic energy and dissipated power to `energy`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn component_force(
    model: &Model,
    z: &[f64],
    zd: &[f64],
    za: &[f64],
    params: &[f64],
    rot: &[Mat3],
    info: &ActiveComponent,
    force: &mut [f64; MAX_COORDINATE_LEN],
    energy: &mut Energy,
) {
    let (start, len) = (info.z as usize, info.len as usize);
    let z = &z[start..start + len];
    let zd = &zd[start..start + len];
    let za = &za[start..start + len];
    let p = &params[info.param as usize..];
    let f = &mut force[..len];
    let g = model.gravity;
    match info.kind {
        ComponentKind::LinearSpring { offset: Some(o), .. } => {
            let e = z[0] - params[o];
            f[0] = p[0] * e;
            energy.potential += 0.5 * e * f[0];
        }
        ComponentKind::LinearSpring { gain, offset: None } => {
            gain_times(gain, p, z, f);
            energy.potential += 0.5 * dot(z, f);
        }
        ComponentKind::TanhSpring => {
            let (k, beta) = (p[0], p[1]);
            let e = dot(z, z).sqrt();
            let scale = if e > 1e-300 { k * beta * (e / beta).tanh() / e } else { k };
            for (fi, zi) in f.iter_mut().zip(z) {
                *fi = scale * zi;
            }
            energy.potential += k * beta * beta * log_cosh(e / beta);
        }
        ComponentKind::GaussianSpring => {
            let (k, sigma) = (p[0], p[1]);
            let gauss = (-dot(z, z) / (2.0 * sigma * sigma)).exp();
            for (fi, zi) in f.iter_mut().zip(z) {
                *fi = k * gauss * zi;
            }
            energy.potential += if k >= 0.0 {
                k * sigma * sigma * (1.0 - gauss)
            } else {
                -k * sigma * sigma * gauss
            };
        }
        ComponentKind::ReluSpring { flipped, offset: Some(o) } => {
            let k = p[0];
            let shifted = z[0] - params[o];
            let e = if flipped { shifted.min(0.0) } else { shifted.max(0.0) };
            f[0] = k * e;
            energy.potential += 0.5 * k * e * e;
        }
        ComponentKind::ReluSpring { flipped, offset: None } => {
            let k = p[0];
            let mut e2 = 0.0;
            for (fi, zi) in f.iter_mut().zip(z) {
                let e = if flipped { zi.min(0.0) } else { zi.max(0.0) };
                *fi = k * e;
                e2 += e * e;
            }
            energy.potential += 0.5 * k * e2;
        }
        ComponentKind::GravityCompensator => {
            let m = p[0];
            f.copy_from_slice((m * g).as_slice());
            energy.potential += m * g.dot(&vec3(z));
        }
        ComponentKind::LinearDamper { gain } => {
            gain_times(gain, p, zd, f);
            energy.dissipated_power += dot(zd, f);
        }
        ComponentKind::TanhDamper => {
            let (max_force, beta) = (p[0], p[1]);
            let s = dot(zd, zd).sqrt();
            let scale = if s > 1e-300 {
                max_force * (s / beta).tanh() / s
            } else {
                max_force / beta
            };
            for (fi, v) in f.iter_mut().zip(zd) {
                *fi = scale * v;
            }
            energy.dissipated_power += scale * s * s;
        }
        ComponentKind::RectifiedDamper { flipped, diodic } => {
            let (damping, lower, upper) = (p[0], p[1], p[2]);
            for i in 0..len {
                let mut s = ((z[i] - lower) / (upper - lower)).clamp(0.0, 1.0);
                if flipped {
                    s = 1.0 - s;
                }
                let mut fi = damping * s * zd[i];
                if diodic {
                    fi = if flipped { fi.min(0.0) } else { fi.max(0.0) };
                }
                f[i] = fi;
            }
            energy.dissipated_power += dot(zd, f);
        }
        ComponentKind::ExponentialDamper { gain } => {
            let decay = p[gain.slots()];
            let fade = (-decay * dot(z, z).sqrt()).exp();
            gain_times(gain, p, zd, f);
            for fi in f.iter_mut() {
                *fi *= fade;
            }
            energy.dissipated_power += dot(zd, f);
        }
        ComponentKind::PointMass if info.weightless => {
            let m = p[0];
            for i in 0..3 {
                f[i] = m * za[i];
            }
            energy.kinetic += 0.5 * m * dot(zd, zd);
        }
        ComponentKind::PointMass => {
            let m = p[0];
            for i in 0..3 {
                f[i] = m * (za[i] - g[i]);
            }
            energy.kinetic += 0.5 * m * dot(zd, zd);
            energy.potential -= m * g.dot(&vec3(z));
        }
        ComponentKind::Inertia { frame } => {
            let inertia_world = world_inertia(&rot[frame], p);
            let w = vec3(zd);
            let iw = inertia_world * w;
            let torque = inertia_world * vec3(za) + w.cross(&iw);
            f.copy_from_slice(torque.as_slice());
            energy.kinetic += 0.5 * w.dot(&iw);
        }
        ComponentKind::LinearInerter => {
            let m = p[0];
            for (fi, a) in f.iter_mut().zip(za) {
                *fi = m * a;
            }
            energy.kinetic += 0.5 * m * dot(zd, zd);
        }
    }
}

#[inline]
fn world_inertia(rotation: &Mat3, p: &[f64]) -> Mat3 {
    let body = Mat3::new(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]);
    rotation * body * rotation.transpose()
}

/// Point-mass Jacobians with up to this many columns take the gathered-column path.
const MAX_POINT_COLUMNS: usize = 16;

/// Assembles the virtual mass matrix Σ JᵀmJ (+ Jωᵀ I_w Jω) into the sparse value array.
/// Coordinates must be current.
pub fn mass_matrix(model: &Model, data: &mut Data) {
    assert_eq!(data.model_id, model.id, "workspace of another model");
    data.mass_values.fill(0.0);
    composite_bodies(model, data);
    for &ci in &model.generic_inertances {
        let info = &model.components[ci];
        let c = &model.coords[info.coord];
        let n = c.ncols();
        let jac = &data.jac[c.jac..c.jac + c.len * n];
        let scatter = &model.mass_scatter[info.mass_scatter.0..info.mass_scatter.1];
        let mut idx = 0;
        match info.kind {
            ComponentKind::Inertia { frame } => {
                let inertia = world_inertia(&data.rot[frame], &data.params[info.param..]);
                for a in 0..n {
                    let ja = Vec3::new(jac[a], jac[n + a], jac[2 * n + a]);
                    let ija = inertia * ja;
                    for b in a..n {
                        let v = ija.x * jac[b] + ija.y * jac[n + b] + ija.z * jac[2 * n + b];
                        data.mass_values[scatter[idx]] += v;
                        idx += 1;
                    }
                }
            }
            _ if c.len == 3 && n <= MAX_POINT_COLUMNS => {
                // Point masses: gather the Jacobian's columns once, then dot products.
                let m = data.params[info.param];
                let mut columns = [Vec3::zeros(); MAX_POINT_COLUMNS];
                for (a, column) in columns[..n].iter_mut().enumerate() {
                    *column = Vec3::new(jac[a], jac[n + a], jac[2 * n + a]);
                }
                for a in 0..n {
                    let ma = m * columns[a];
                    for column in &columns[a..n] {
                        data.mass_values[scatter[idx]] += ma.dot(column);
                        idx += 1;
                    }
                }
            }
            _ => {
                let m = data.params[info.param];
                for a in 0..n {
                    for b in a..n {
                        let mut v = 0.0;
                        for r in 0..c.len {
                            v += jac[r * n + a] * jac[r * n + b];
                        }
                        data.mass_values[scatter[idx]] += m * v;
                        idx += 1;
                    }
                }
            }
        }
    }
}

/// The mass matrix of the rigid bodies by composite bodies (as CRBA, in world coordinates):
/// each frame's subtree is lumped into one body about the world origin; a dof with world
/// motion (ω_j, v_j) then moves it with momentum P = m v_j − h × ω_j, L = I ω_j + h × v_j, and
/// M(i, j) = ω_i·L + v_i·P for every dof i that moves the joint's child frame.
fn composite_bodies(model: &Model, data: &mut Data) {
    let plan = &model.composite;
    if plan.dofs.is_empty() {
        return;
    }
    for &j in &plan.walk {
        let c = model.joints[j].child;
        data.composite_mass[c] = 0.0;
        data.composite_moment[c] = Vec3::zeros();
        data.composite_inertia[c] = Mat3::zeros();
    }
    for body in &model.bodies {
        let (r, o) = (data.rot[body.frame], data.pos[body.frame]);
        let m = body.mass;
        let h_frame = r * body.first_moment;
        let about_frame = r * body.inertia * r.transpose();
        // Parallel-axis shift from the frame origin o to the world origin.
        let shift = (m * o.norm_squared() + 2.0 * o.dot(&h_frame)) * Mat3::identity()
            - m * o * o.transpose()
            - o * h_frame.transpose()
            - h_frame * o.transpose();
        data.composite_mass[body.frame] += m;
        data.composite_moment[body.frame] += m * o + h_frame;
        data.composite_inertia[body.frame] += about_frame + shift;
    }
    for &j in plan.walk.iter().rev() {
        let (p, c) = (model.joints[j].parent, model.joints[j].child);
        let (m, h, i) = (data.composite_mass[c], data.composite_moment[c], data.composite_inertia[c]);
        data.composite_mass[p] += m;
        data.composite_moment[p] += h;
        data.composite_inertia[p] += i;
    }
    for &(dof, frame, (start, end)) in &plan.dofs {
        let (w, v) = (data.dof_ang[dof], data.dof_lin[dof]);
        let (m, h) = (data.composite_mass[frame], data.composite_moment[frame]);
        let linear = m * v - h.cross(&w);
        let angular = data.composite_inertia[frame] * w + h.cross(&v);
        let (fa, fb) = model.frames[frame].support;
        for (&i, &position) in model.support[fa..fb].iter().zip(&model.composite.positions[start..end]) {
            data.mass_values[position] += data.dof_ang[i].dot(&angular) + data.dof_lin[i].dot(&linear);
        }
    }
}

/// Writes the virtual mass matrix, densely (row-major nv × nv, virtual-local q order), into
/// `out`. For inspection and for the dense reference solver.
pub fn dense_mass_matrix(model: &Model, data: &Data, out: &mut [f64]) {
    let nv = model.n_virtual_dof;
    out[..nv * nv].fill(0.0);
    let s = &model.mass.symbolic;
    for col in 0..nv {
        for p in s.col_ptr[col]..s.col_ptr[col + 1] {
            let (i, j) = (model.mass.perm[s.row_index[p]], model.mass.perm[col]);
            out[i * nv + j] = data.mass_values[p];
            out[j * nv + i] = data.mass_values[p];
        }
    }
}

/// Solves M q̈ᵛ = τᵛ with the configured solver. Mass matrix and forces must be current.
pub fn solve_accelerations(model: &Model, data: &mut Data) -> Result<()> {
    data.check_belongs_to(model)?;
    let nr = model.n_robot_dof;
    let nv = model.n_virtual_dof;
    match model.settings.solver {
        MassSolver::Sparse => {
            let sym = &model.mass.symbolic;
            sym.factor(&data.mass_values, &mut data.ldl)
                .map_err(|k| singular(model, model.mass.perm[k]))?;
            for k in 0..nv {
                data.rhs[k] = data.tau[nr + model.mass.perm[k]];
            }
            sym.solve(&data.ldl, &mut data.rhs);
            for k in 0..nv {
                data.qdd[model.mass.perm[k]] = data.rhs[k];
            }
        }
        MassSolver::Dense => {
            let mut dense = std::mem::take(&mut data.dense);
            dense_mass_matrix(model, data, &mut dense);
            let result = dense_cholesky(&mut dense, nv);
            if let Err(d) = result {
                data.dense = dense;
                return Err(singular(model, d));
            }
            data.qdd.copy_from_slice(&data.tau[nr..]);
            dense_cholesky_solve(&dense, nv, &mut data.qdd);
            data.dense = dense;
        }
    }
    if let Some(d) = data.qdd.iter().position(|a| !a.is_finite()) {
        return Err(Error::NonFinite {
            what: format!("acceleration of joint '{}'", model.joints[model.dof_joint[nr + d]].name),
        });
    }
    Ok(())
}

fn singular(model: &Model, local_dof: usize) -> Error {
    Error::SingularMassMatrix {
        message: format!(
            "pivot of joint '{}' is not positive",
            model.joints[model.dof_joint[model.n_robot_dof + local_dof]].name
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Component, Coordinate, Gain, Joint, JointKind, Mechanism, System};

    /// Each specialised loop of `component_forces` computes what the generic evaluation
    /// (`component_force`, one component at a time) computes, force and energy, for every
    /// component kind that has a loop of its own (and some that do not): the loops are an
    /// optimisation and must not be a second definition of the physics. (The generic arms of
    /// the kinds with loops are reached only here; a mutation run found them unchecked.)
    #[test]
    fn every_kernel_computes_the_generic_force() {
        let mut m = Mechanism::new("kernels", "world");
        for f in ["l1", "l2"] {
            m.add_frame(f);
        }
        m.add_joint("j1", Joint::new("world", "l1", JointKind::revolute(Vec3::new(1.0, 0.3, 0.0))));
        m.add_joint(
            "j2",
            Joint::new("l1", "l2", JointKind::revolute(Vec3::y())).with_translation(Vec3::new(0.0, 0.1, -0.3)),
        );
        m.add_coordinate("q1", Coordinate::joint_subspace("j1"));
        m.add_coordinate("p1", Coordinate::frame_point("l1", Vec3::new(0.0, 0.02, -0.3)));
        m.add_coordinate("p2", Coordinate::frame_point("l2", Vec3::new(0.05, 0.0, -0.2)));
        m.add_coordinate("w2", Coordinate::frame_angular_velocity("l2"));
        m.add_coordinate("rest", Coordinate::constant(0.2));
        m.add_coordinate("q1 error", Coordinate::difference("q1", "rest")); // folded: an offset spring
        m.add_coordinate("p2 to p1", Coordinate::difference("p2", "p1"));
        let components = [
            ("q1", Component::linear_spring("q1", 3.0)),
            ("p2 to p1", Component::linear_spring("p2 to p1", 2.0)),
            (
                "p2 to p1",
                Component::linear_spring("p2 to p1", Gain::Diagonal(Vec3::new(1.0, 2.0, 3.0))),
            ),
            ("q1 error", Component::linear_spring("q1 error", 4.0)),
            ("q1", Component::relu_spring("q1", 5.0, false)),
            ("q1", Component::relu_spring("q1", 5.0, true)),
            ("q1 error", Component::relu_spring("q1 error", 5.0, false)), // folded: an offset ReLU
            ("q1", Component::linear_damper("q1", 0.3)),
            ("p2 to p1", Component::linear_damper("p2 to p1", 0.2)),
            ("q1", Component::rectified_damper("q1", 0.4, (-0.2, 0.3), false, false)),
            // other bounds and damping than the first: their sum must not hide the ramp
            ("q1", Component::rectified_damper("q1", 0.25, (-0.3, 0.1), true, true)),
            ("p2 to p1", Component::exponential_damper("p2 to p1", 0.4, 3.0)),
            ("p2 to p1", Component::tanh_spring("p2 to p1", 20.0, 0.05)),
            ("p1", Component::point_mass("p1", 0.5)),
            ("p2", Component::point_mass("p2", 0.3)),
            ("p2", Component::gravity_compensator("p2", 0.3)),
            (
                "w2",
                Component::inertia("w2", Mat3::new(0.01, 0.001, 0.0, 0.001, 0.02, 0.0, 0.0, 0.0, 0.015)),
            ),
        ];
        for (i, (_, c)) in components.iter().enumerate() {
            m.add_component(format!("c{i}"), c.clone());
        }
        let model = System::virtual_only("kernels", m).compile().unwrap();
        let specialised = model.component_runs.iter().filter(|r| r.kernel != Kernel::Generic).count();
        assert!(specialised >= 10, "only {specialised} runs have their own loop");
        // q1 above, inside and below the dampers' ramps, moving both ways
        for (q, qd) in [
            ([0.3, -0.4], [1.2, -0.7]),
            ([-0.1, 0.6], [-0.5, 2.0]),
            ([0.05, 0.2], [0.8, 0.4]),
            ([-0.25, -0.3], [-0.9, 1.1]),
        ] {
            let mut data = Data::new(&model);
            data.q_mut().copy_from_slice(&q);
            data.qd_mut().copy_from_slice(&qd);
            forward_dynamics(&model, &mut data).unwrap(); // every coordinate current, z̈'s velocity part too
            data.coord_force.fill(0.0);
            let kernels_energy = component_forces::<true>(&model, &mut data);
            let kernels = data.coord_force[..model.z_active_len].to_vec();
            let mut generic = vec![0.0; model.z_active_len];
            let mut generic_energy = Energy::default();
            for hot in &model.hot_components {
                let mut force = [0.0; MAX_COORDINATE_LEN];
                let d = &data;
                component_force(&model, &d.z, &d.zd, &d.za, &d.params, &d.rot, hot, &mut force, &mut generic_energy);
                for (k, f) in force[..hot.len as usize].iter().enumerate() {
                    generic[hot.z as usize + k] += f;
                }
            }
            for (k, (a, b)) in kernels.iter().zip(&generic).enumerate() {
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "z[{k}]: loops {a} vs generic {b}");
            }
            for (a, b, what) in [
                (kernels_energy.kinetic, generic_energy.kinetic, "kinetic"),
                (kernels_energy.potential, generic_energy.potential, "potential"),
                (kernels_energy.dissipated_power, generic_energy.dissipated_power, "dissipated power"),
            ] {
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{what}: loops {a} vs generic {b}");
            }
        }
    }
}

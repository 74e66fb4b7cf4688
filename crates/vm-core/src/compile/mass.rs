//! The mass pass: the active inertances merged into one rigid body per frame where they ride a
//! single frame (the composite-body pass), the Jacobians the others need marked, and the
//! sparsity of the virtual mass matrix analysed (elimination order, LDLᵀ symbolic
//! factorisation, where each inertance's JᵀmJ block and each composite column go).

use std::collections::{BTreeSet, HashMap};

use super::components::ComponentPlan;
use super::coordinates::CoordinatePlan;
use super::tree::Tree;
use crate::component::{ComponentInfo, ComponentKind, Side};
use crate::coordinate::{CoordInfo, CoordOp};
use crate::error::{Error, Result};
use crate::math::{Mat3, Vec3};
use crate::model::{CompositePlan, MassStructure, RigidBody};
use crate::sparse::SparseLdlSymbolic;

/// The mass matrix's plan (the fields `mass`, `mass_scatter`, `composite`, `bodies` of
/// [`crate::Model`]).
pub(super) struct MassPlan {
    pub structure: MassStructure,
    /// Per inertance entry of JᵀmJ's upper triangle: its position in the sparse value array.
    pub scatter: Vec<usize>,
    pub composite: CompositePlan,
    pub bodies: Vec<RigidBody>,
}

impl MassPlan {
    /// Merges rigid bodies, marks the Jacobians the generic inertances need and builds the
    /// sparse structure; fails if some virtual dof moves no inertance (M would be singular).
    pub fn compile(tree: &Tree, coordinates: &mut CoordinatePlan, components: &mut ComponentPlan) -> Result<Self> {
        let params = &coordinates.layout.params;
        let bodies = rigid_bodies(&coordinates.coords, &mut components.components, &components.active, params);
        mark_jacobians(&mut coordinates.coords, &components.components, &components.active);
        let (structure, scatter, composite) = mass_structure(
            tree,
            &coordinates.coords,
            &mut components.components,
            &components.active,
            &coordinates.layout.col_index,
            &bodies,
        )?;
        Ok(MassPlan {
            structure,
            scatter,
            composite,
            bodies,
        })
    }
}

/// Whether a component contributes to the mass matrix.
pub(super) fn is_inertance(kind: &ComponentKind) -> bool {
    matches!(
        kind,
        ComponentKind::PointMass | ComponentKind::Inertia { .. } | ComponentKind::LinearInerter
    )
}

/// Merges the active inertances that ride a single frame into one rigid body per frame and
/// marks them.
fn rigid_bodies(coords: &[CoordInfo], components: &mut [ComponentInfo], active: &[usize], params: &[f64]) -> Vec<RigidBody> {
    let mut bodies: Vec<RigidBody> = Vec::new();
    let mut by_frame: HashMap<usize, usize> = HashMap::new();
    for &ci in active {
        let info = &components[ci];
        let c = &coords[info.coord];
        let (frame, mass, point, inertia) = match (info.kind, &c.op) {
            (ComponentKind::PointMass | ComponentKind::LinearInerter, CoordOp::FrameOrigin { frame }) => {
                (*frame, params[info.param], Vec3::zeros(), None)
            }
            (ComponentKind::PointMass | ComponentKind::LinearInerter, CoordOp::FramePoint { frame, point }) => {
                (*frame, params[info.param], *point, None)
            }
            (ComponentKind::Inertia { frame }, _) => {
                let p = &params[info.param..info.param + 9];
                (
                    frame,
                    0.0,
                    Vec3::zeros(),
                    Some(Mat3::new(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8])),
                )
            }
            _ => continue,
        };
        let b = *by_frame.entry(frame).or_insert_with(|| {
            bodies.push(RigidBody {
                frame,
                mass: 0.0,
                first_moment: Vec3::zeros(),
                inertia: Mat3::zeros(),
            });
            bodies.len() - 1
        });
        let body = &mut bodies[b];
        body.mass += mass;
        body.first_moment += mass * point;
        body.inertia += mass * (point.norm_squared() * Mat3::identity() - point * point.transpose());
        if let Some(i) = inertia {
            body.inertia += i;
        }
        components[ci].rigid_body = true;
    }
    bodies
}

/// Marks the coordinates whose Jacobian the step computes: those of the inertances outside
/// the rigid bodies (the Σ JᵀmJ path) and, transitively, their inputs.
fn mark_jacobians(coords: &mut [CoordInfo], components: &[ComponentInfo], active: &[usize]) {
    for &i in active {
        if is_inertance(&components[i].kind) && !components[i].rigid_body {
            coords[components[i].coord].needs_jacobian = true;
        }
    }
    // Inputs come before their users: one backward sweep marks everything an inertance's
    // Jacobian is computed from.
    for k in (0..coords.len()).rev() {
        if coords[k].needs_jacobian {
            for input in coords[k].op.inputs().into_iter().flatten() {
                coords[input].needs_jacobian = true;
            }
        }
    }
}

/// Builds the permuted upper-triangular pattern of the virtual mass matrix, the table that
/// scatters each inertance's JᵀmJ block into it and the composite-body plan.
fn mass_structure(
    tree: &Tree,
    coords: &[CoordInfo],
    components: &mut [ComponentInfo],
    active: &[usize],
    col_index: &[usize],
    bodies: &[RigidBody],
) -> Result<(MassStructure, Vec<usize>, CompositePlan)> {
    let nv = tree.n_virtual_dof;
    let perm = elimination_order(tree);
    let mut inv_perm = vec![0; nv];
    for (k, &d) in perm.iter().enumerate() {
        inv_perm[d] = k;
    }
    // The entry (row ≤ col) of the permuted upper triangle holding M(ga, gb), global dofs.
    let local = |global: usize| global - tree.n_robot_dof;
    let entry = |ga: usize, gb: usize| {
        let (pa, pb) = (inv_perm[local(ga)], inv_perm[local(gb)]);
        (pa.min(pb), pa.max(pb))
    };
    let inertances: Vec<usize> = active.iter().copied().filter(|&c| is_inertance(&components[c].kind)).collect();
    let pattern_of = |coord: usize| {
        let c = &coords[coord];
        &col_index[c.cols.0..c.cols.1]
    };
    let mut entries: BTreeSet<(usize, usize)> = (0..nv).map(|k| (k, k)).collect();
    let mut covered = vec![false; nv];
    for &ci in &inertances {
        let pattern = pattern_of(components[ci].coord);
        for (a, &ga) in pattern.iter().enumerate() {
            covered[local(ga)] = true;
            for &gb in &pattern[a..] {
                entries.insert(entry(ga, gb));
            }
        }
    }
    if let Some(d) = covered.iter().position(|c| !c) {
        return Err(Error::SingularMassMatrix {
            message: format!(
                "no inertance moves with joint '{}' (add a point mass, inertia or inerter below it)",
                tree.joints[tree.dof_joint[tree.n_robot_dof + d]].name
            ),
        });
    }
    let CompressedColumns {
        col_ptr,
        row_index,
        position,
    } = compressed_columns(nv, &entries);
    let mut scatter = Vec::new();
    for &ci in &inertances {
        let start = scatter.len();
        let pattern = pattern_of(components[ci].coord);
        for (a, &ga) in pattern.iter().enumerate() {
            for &gb in &pattern[a..] {
                scatter.push(position[&entry(ga, gb)]);
            }
        }
        components[ci].mass_scatter = (start, scatter.len());
    }
    let composite = composite_plan(tree, bodies, |i, dof| position[&entry(i, dof)]);
    let symbolic = SparseLdlSymbolic::new(nv, col_ptr, row_index)?;
    Ok((MassStructure { perm, symbolic }, scatter, composite))
}

/// The elimination order of the virtual dofs (position → virtual-local dof): the deepest in
/// its tree first, which causes no fill-in.
fn elimination_order(tree: &Tree) -> Vec<usize> {
    let depth_of = |local: usize| -> usize {
        let mut depth = 0;
        let mut frame = tree.joints[tree.dof_joint[tree.n_robot_dof + local]].child;
        while let Some(j) = tree.frames[frame].parent_joint {
            depth += 1;
            frame = tree.joints[j].parent;
        }
        depth
    };
    let mut perm: Vec<usize> = (0..tree.n_virtual_dof).collect();
    perm.sort_by_key(|&d| (std::cmp::Reverse(depth_of(d)), std::cmp::Reverse(d)));
    perm
}

/// The upper triangle of the mass matrix in compressed columns.
struct CompressedColumns {
    col_ptr: Vec<usize>,
    /// Row indices sorted by (col, row).
    row_index: Vec<usize>,
    /// (row, col) → position in `row_index` (and in the value array).
    position: HashMap<(usize, usize), usize>,
}

/// Compressed columns of the upper triangle `entries` ((row, col) with row ≤ col).
fn compressed_columns(nv: usize, entries: &BTreeSet<(usize, usize)>) -> CompressedColumns {
    let mut by_column: Vec<(usize, usize)> = entries.iter().map(|&(r, c)| (c, r)).collect();
    by_column.sort_unstable();
    let mut col_ptr = vec![0usize; nv + 1];
    let mut row_index = Vec::with_capacity(by_column.len());
    let mut position = HashMap::new();
    for &(c, r) in &by_column {
        position.insert((r, c), row_index.len());
        row_index.push(r);
        col_ptr[c + 1] += 1;
    }
    for c in 0..nv {
        col_ptr[c + 1] += col_ptr[c];
    }
    CompressedColumns {
        col_ptr,
        row_index,
        position,
    }
}

/// The composite-body plan: which frames carry mass below them, and where each column goes
/// (`position(i, dof)`: the sparse position of M(i, dof), global dofs).
fn composite_plan(tree: &Tree, bodies: &[RigidBody], position: impl Fn(usize, usize) -> usize) -> CompositePlan {
    let mut has_body = vec![false; tree.frames.len()];
    for b in bodies {
        has_body[b.frame] = true;
    }
    let walk: Vec<usize> = tree
        .walk
        .iter()
        .copied()
        .filter(|&j| tree.frames[tree.joints[j].child].side == Side::Virtual)
        .collect();
    for &j in walk.iter().rev() {
        if has_body[tree.joints[j].child] {
            has_body[tree.joints[j].parent] = true;
        }
    }
    let mut composite = CompositePlan {
        walk,
        ..Default::default()
    };
    for local_dof in 0..tree.n_virtual_dof {
        let global = tree.n_robot_dof + local_dof;
        let child = tree.joints[tree.dof_joint[global]].child;
        if !has_body[child] {
            continue;
        }
        let start = composite.positions.len();
        for &i in tree.frame_support(child) {
            composite.positions.push(position(i, global));
        }
        composite.dofs.push((global, child, (start, composite.positions.len())));
    }
    composite
}

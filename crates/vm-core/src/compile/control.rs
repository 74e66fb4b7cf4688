//! The control pass: what the real-time step runs, fixed once: the active coordinates and
//! components in runs of one specialised kernel, the reverse force pass's order, and the part
//! of the kinematics the step needs.

use super::components::ComponentPlan;
use super::coordinates::CoordinatePlan;
use super::mass::is_inertance;
use super::tree::Tree;
use crate::component::{ActiveComponent, ComponentKind, ComponentRun, Kernel, Side};
use crate::coordinate::{CoordKernel, CoordOp, CoordRun};
use crate::kernel_run::kernel_runs;

/// The control step's plan (the fields of the same names in [`crate::Model`]).
pub(super) struct ControlPlan {
    pub coord_runs: Vec<CoordRun>,
    /// Active coordinates occupy `z[..z_active_len]`.
    pub z_active_len: usize,
    pub generic_inertances: Vec<usize>,
    pub hot_components: Vec<ActiveComponent>,
    pub component_runs: Vec<ComponentRun>,
    pub force_coords: Vec<usize>,
    pub active_walk: Vec<usize>,
    pub reads_robot_state: bool,
}

impl ControlPlan {
    /// The plan; after the mass pass, which decides which coordinates need Jacobians.
    pub fn compile(tree: &Tree, coordinates: &CoordinatePlan, components: &ComponentPlan) -> Self {
        let active_coords = &coordinates.coords[..coordinates.n_active];
        let (components, active) = (&components.components, &components.active);
        let z_active_len = active_coords.iter().map(|c| c.len).sum();
        let coord_runs = kernel_runs(active_coords, CoordKernel::of);
        let generic_inertances: Vec<usize> = active
            .iter()
            .copied()
            .filter(|&i| is_inertance(&components[i].kind) && !components[i].rigid_body)
            .collect();
        let mut hot_components: Vec<ActiveComponent> = active
            .iter()
            .map(|&i| {
                let c = &components[i];
                let coord = &coordinates.coords[c.coord];
                ActiveComponent::new(c, coord.z, coord.len)
            })
            .collect();
        hot_components.sort_by_key(component_rank);
        let component_runs = kernel_runs(&hot_components, Kernel::of);
        // The reverse force pass visits the active coordinates that pass a force on, last
        // evaluated first; constants take none.
        let force_coords: Vec<usize> = (0..coordinates.n_active)
            .rev()
            .filter(|&i| !matches!(active_coords[i].op, CoordOp::Constant { .. }))
            .collect();
        let robot_frames_needed = active_coords.iter().any(|c| match c.op {
            CoordOp::FrameOrigin { frame }
            | CoordOp::FramePoint { frame, .. }
            | CoordOp::FrameAngularVelocity { frame }
            | CoordOp::Rotated { frame, .. } => tree.frames[frame].side == Side::Robot,
            _ => false,
        });
        let reads_robot_state = robot_frames_needed
            || active_coords
                .iter()
                .any(|c| matches!(c.op, CoordOp::JointSubspace { dof } if dof < tree.n_robot_dof));
        // The robot tree's kinematics are skipped when no active coordinate looks at it.
        let active_walk: Vec<usize> = tree
            .walk
            .iter()
            .copied()
            .filter(|&j| robot_frames_needed || tree.frames[tree.joints[j].child].side != Side::Robot)
            .collect();
        ControlPlan {
            coord_runs,
            z_active_len,
            generic_inertances,
            hot_components,
            component_runs,
            force_coords,
            active_walk,
            reads_robot_state,
        }
    }
}

/// Groups components of one kind together in the force loop (and the weightless point masses
/// apart from the others).
fn component_rank(c: &ActiveComponent) -> (u8, bool) {
    let kind = match c.kind {
        ComponentKind::LinearSpring { offset: Some(_), .. } => 0,
        ComponentKind::LinearSpring { .. } => 1,
        ComponentKind::TanhSpring => 2,
        ComponentKind::GaussianSpring => 3,
        ComponentKind::ReluSpring { offset: Some(_), .. } => 4,
        ComponentKind::ReluSpring { .. } => 5,
        ComponentKind::GravityCompensator => 6,
        ComponentKind::LinearDamper { .. } => 7,
        ComponentKind::TanhDamper => 8,
        ComponentKind::RectifiedDamper { .. } => 9,
        ComponentKind::ExponentialDamper { .. } => 10,
        ComponentKind::PointMass => 11,
        ComponentKind::Inertia { .. } => 12,
        ComponentKind::LinearInerter => 13,
    };
    (kind, c.weightless)
}

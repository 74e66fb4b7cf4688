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

#[cfg(test)]
mod tests {
    use crate::coordinate::CoordKernel;
    use crate::{Component, Coordinate, JointKind, Mechanism, Pose, Shape, System, Vec3};

    /// Each coordinate kind the controllers use runs in its own specialised loop in the step
    /// (the per-kind loops BENCHMARKS.md times), a coordinate whose Jacobian an inertance
    /// needs in the generic evaluation; a mutation run found nothing checking the choice (a
    /// coordinate falling back to the generic loop computes the same numbers, slower).
    #[test]
    fn each_kind_runs_in_its_own_loop() {
        let mut m = Mechanism::new("kinds", "world");
        m.add_frame("link");
        m.add_joint("hinge", crate::Joint::new("world", "link", JointKind::revolute(Vec3::x())));
        let coordinates = [
            ("origin", Coordinate::frame_origin("link"), CoordKernel::FrameOrigin),
            (
                "point",
                Coordinate::frame_point("link", Vec3::new(0.0, 0.0, -0.2)),
                CoordKernel::FramePoint,
            ),
            (
                "spin",
                Coordinate::frame_angular_velocity("link"),
                CoordKernel::FrameAngularVelocity,
            ),
            ("angle", Coordinate::joint_subspace("hinge"), CoordKernel::JointSubspace),
            ("rest", Coordinate::constant(0.1), CoordKernel::Constant1),
            ("angle error", Coordinate::difference("angle", "rest"), CoordKernel::Difference1),
            ("anchor", Coordinate::constant_vec3(Vec3::new(0.0, 0.1, -0.2)), CoordKernel::Generic),
            ("reach", Coordinate::difference("point", "anchor"), CoordKernel::Difference3),
            (
                "clearance",
                Coordinate::shape_distance("point", Shape::ball(0.05), Pose::from_xyz_rpy([0.0, 0.0, -0.3], [0.0; 3])),
                CoordKernel::ShapeDistance,
            ),
        ];
        for (name, coordinate, _) in &coordinates {
            m.add_coordinate(*name, coordinate.clone());
            m.add_component(format!("{name} damper"), Component::linear_damper(*name, 0.1));
        }
        // an inertance on a coordinate computed from another: both need Jacobians
        m.add_coordinate("tip", Coordinate::frame_point("link", Vec3::new(0.0, 0.05, -0.1)));
        m.add_coordinate("tip reach", Coordinate::difference("tip", "anchor"));
        m.add_component("tip inerter", Component::linear_inerter("tip reach", 0.2));
        let model = System::virtual_only("kinds", m).compile().unwrap();
        let kernel_of = |name: &str| {
            let id = model.coordinate_id(name).unwrap();
            let run = model.coord_runs.iter().find(|r| (r.start..r.end).contains(&id));
            run.unwrap_or_else(|| panic!("{name} is not active")).kernel
        };
        for (name, _, kernel) in &coordinates {
            assert_eq!(kernel_of(name), *kernel, "{name}");
        }
        assert_eq!(kernel_of("tip"), CoordKernel::Generic, "an inertance's input needs its Jacobian");
        assert_eq!(kernel_of("tip reach"), CoordKernel::Generic);
    }
}

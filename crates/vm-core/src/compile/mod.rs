//! Compilation of a [`System`] into an immutable [`Model`], as a short list of passes:
//! 1. [`tree`]: both mechanisms' frames and joints, checked to be trees; degrees of freedom
//!    numbered (robot first) and each frame's supporting dofs.
//! 2. [`coordinates`]: the coordinate DAG resolved by name, ordered (active first, in layers of
//!    one kind) and laid out (buffer offsets, Jacobian patterns, parameters).
//! 3. [`components`]: components resolved to their coordinates, validated and laid out.
//! 4. [`mass`]: inertances merged into rigid bodies, the mass matrix's sparsity analysed.
//! 5. [`control`]: what the control step runs: kernel runs, the packed force loop.
//!
//! Passes report the first problem found, naming the item; the order of the checks is part of
//! the behaviour (a model with two errors reports the same one every time).

mod components;
mod control;
mod coordinates;
mod mass;
mod tree;

use crate::component::Side;
use crate::error::Result;
use crate::model::Model;
use crate::settings::Settings;
use crate::system::{System, ROBOT_PREFIX, VIRTUAL_PREFIX};

use self::components::ComponentPlan;
use self::control::ControlPlan;
use self::coordinates::{CoordinateGraph, CoordinatePlan};
use self::mass::MassPlan;
use self::tree::Tree;

impl System {
    /// Compiles with default [`Settings`].
    pub fn compile(&self) -> Result<Model> {
        self.compile_with(Settings::default())
    }

    /// Compiles the system; the first problem found is returned, naming the item.
    pub fn compile_with(&self, settings: Settings) -> Result<Model> {
        settings.validate()?;
        compile(self, settings)
    }
}

/// The passes, in order.
fn compile(system: &System, settings: Settings) -> Result<Model> {
    let tree = Tree::build(system)?;
    let graph = CoordinateGraph::declare(system)?;
    let declared = components::declare(system, &graph)?;
    let order = graph.evaluation_order(&declared);
    let mut coordinates = CoordinatePlan::compile(&tree, &graph, order)?;
    // Component parameters follow the coordinates' constants in the one parameter array.
    let mut components = ComponentPlan::compile(&declared, &mut coordinates)?;
    // The mass pass marks the rigid bodies' inertances and the coordinates that need
    // Jacobians, which decide the control step's kernels: it comes before the control pass.
    let mass = MassPlan::compile(&tree, &mut coordinates, &mut components)?;
    let control = ControlPlan::compile(&tree, &coordinates, &components);
    Ok(assemble(system, settings, tree, coordinates, components, mass, control))
}

/// The model from the passes' results.
fn assemble(
    system: &System,
    settings: Settings,
    tree: Tree,
    coordinates: CoordinatePlan,
    components: ComponentPlan,
    mass: MassPlan,
    control: ControlPlan,
) -> Model {
    // Handles and workspaces carry the model's id so that they cannot be used with another.
    static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    let CoordinatePlan { coords, layout, .. } = coordinates;
    let components = components.components;
    let coord_ids = coords.iter().enumerate().map(|(i, c)| (c.name.clone(), i)).collect();
    let component_ids = components.iter().enumerate().map(|(i, c)| (c.name.clone(), i)).collect();
    Model {
        id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        name: system.name.clone(),
        gravity: system.gravity,
        settings,
        frames: tree.frames,
        joints: tree.joints,
        walk: tree.walk,
        active_walk: control.active_walk,
        reads_robot_state: control.reads_robot_state,
        n_robot_dof: tree.n_robot_dof,
        n_virtual_dof: tree.n_virtual_dof,
        dof_joint: tree.dof_joint,
        support: tree.support,
        coords,
        coord_runs: control.coord_runs,
        col_index: layout.col_index,
        col_map: layout.col_map,
        slice_indices: layout.slice_indices,
        z_len: layout.z_len,
        z_active_len: control.z_active_len,
        jac_len: layout.jac_len,
        components,
        generic_inertances: control.generic_inertances,
        hot_components: control.hot_components,
        component_runs: control.component_runs,
        force_coords: control.force_coords,
        default_params: layout.params,
        default_shapes: layout.shapes,
        hulls: layout.hulls,
        mass: mass.structure,
        mass_scatter: mass.scatter,
        composite: mass.composite,
        bodies: mass.bodies,
        frame_ids: tree.frame_ids,
        joint_ids: tree.joint_ids,
        coord_ids,
        component_ids,
    }
}

fn prefix(side: Side) -> &'static str {
    match side {
        Side::Robot => ROBOT_PREFIX,
        Side::Virtual => VIRTUAL_PREFIX,
        Side::System => "",
    }
}

/// Resolves a reference made from `side` to a full name.
fn full_name(side: Side, name: &str) -> String {
    match side {
        Side::System => name.to_owned(),
        _ => format!("{}{}", prefix(side), name),
    }
}

/// An item as error messages name it: `coordinate 'x'`.
fn describe(kind: &str, name: &str) -> String {
    format!("{kind} '{name}'")
}

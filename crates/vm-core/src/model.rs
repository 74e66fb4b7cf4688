//! The compiled model: the immutable plan every algorithm runs on, in the spirit of MuJoCo's
//! `mjModel` and Pinocchio's `Model`. Every name is resolved to an index, every Jacobian pattern
//! and buffer offset is fixed and the mass matrix's sparsity is analysed; the per-step state lives
//! in [`crate::Data`]. [`crate::System::compile`] builds it (see `compile/`).

use std::collections::HashMap;

use crate::component::{ComponentInfo, Side};
use crate::coordinate::CoordInfo;
use crate::error::{Error, Result};
use crate::joint::JointLimits;
use crate::math::{Pose, Vec3};
use crate::settings::Settings;
use crate::shape::{HullGeometry, ShapeState};
use crate::sparse::SparseLdlSymbolic;
use crate::spline::CubicSpline;
use crate::system::VIRTUAL_PREFIX;

/// A compiled joint motion (axes normalised).
#[derive(Clone, Debug)]
pub(crate) enum JointOp {
    Rigid,
    Revolute { axis: Vec3 },
    Prismatic { axis: Vec3 },
    Rail { spline: CubicSpline, scaling: f64 },
}

/// One frame of either tree.
#[derive(Clone, Debug)]
pub(crate) struct FrameInfo {
    pub name: String,
    pub side: Side,
    /// The joint whose child this frame is (None for the two roots).
    pub parent_joint: Option<usize>,
    /// Range into `Model::support`: the global dofs that move this frame, ascending.
    pub support: (usize, usize),
}

/// One joint of either tree: `child`'s pose is `parent`'s composed with `origin` and the
/// joint's motion.
#[derive(Clone, Debug)]
pub(crate) struct JointInfo {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    pub origin: Pose,
    pub op: JointOp,
    /// Global dof index (robot dofs first, then virtual).
    pub dof: Option<usize>,
    pub limits: Option<JointLimits>,
}

/// The inertia of the point masses, inerters and rotational inertias attached to one frame,
/// in the frame's axes: mass (kg), first moment Σ m p (kg·m) and inertia about the frame
/// origin (kg·m²).
#[derive(Clone, Debug)]
pub(crate) struct RigidBody {
    pub frame: usize,
    pub mass: f64,
    pub first_moment: Vec3,
    pub inertia: crate::Mat3,
}

/// The composite-body (CRBA-like) mass-matrix plan: for each virtual dof whose subtree carries
/// mass, the joint's child frame and, aligned with that frame's support, the positions of
/// M(i, dof) in the sparse value array.
#[derive(Clone, Debug, Default)]
pub(crate) struct CompositePlan {
    /// (global dof, child frame, range into `positions`).
    pub dofs: Vec<(usize, usize, (usize, usize))>,
    pub positions: Vec<usize>,
    /// Joints of the virtual tree, children after parents (the accumulation runs backwards).
    pub walk: Vec<usize>,
}

/// Sparsity structure of the virtual mass matrix.
#[derive(Clone, Debug)]
pub(crate) struct MassStructure {
    /// Elimination position → virtual-local dof.
    pub perm: Vec<usize>,
    pub symbolic: SparseLdlSymbolic,
}

/// An immutable, compiled virtual-mechanism system: the plan every algorithm runs on. Create
/// the matching workspace with [`crate::Data::new`].
#[derive(Clone, Debug)]
pub struct Model {
    /// Unique per compile: handles and workspaces carry it so that they cannot be mixed up.
    pub(crate) id: u64,
    pub(crate) name: String,
    pub(crate) gravity: Vec3,
    pub(crate) settings: Settings,
    pub(crate) frames: Vec<FrameInfo>,
    pub(crate) joints: Vec<JointInfo>,
    /// Joint indices, every parent frame before its children.
    pub(crate) walk: Vec<usize>,
    /// The part of `walk` the controller step needs: the robot tree is skipped when no active
    /// coordinate looks at a robot frame.
    pub(crate) active_walk: Vec<usize>,
    /// Whether an active coordinate depends on the robot's (measured) state.
    pub(crate) reads_robot_state: bool,
    pub(crate) n_robot_dof: usize,
    pub(crate) n_virtual_dof: usize,
    /// Joint of each global dof.
    pub(crate) dof_joint: Vec<usize>,
    pub(crate) support: Vec<usize>,
    pub(crate) coords: Vec<CoordInfo>,
    /// The active coordinates (`coords[..n]`, those the controller needs, evaluated every
    /// step) split into runs of one specialised kernel (the control step's
    /// evaluation).
    pub(crate) coord_runs: Vec<crate::coordinate::CoordRun>,
    pub(crate) col_index: Vec<usize>,
    pub(crate) col_map: Vec<usize>,
    pub(crate) slice_indices: Vec<usize>,
    pub(crate) z_len: usize,
    /// Active coordinates occupy `z[..z_active_len]`.
    pub(crate) z_active_len: usize,
    pub(crate) jac_len: usize,
    pub(crate) components: Vec<ComponentInfo>,
    /// Active inertances outside the composite-body pass (Σ JᵀmJ path).
    pub(crate) generic_inertances: Vec<usize>,
    /// The active components, packed for the force loop (same order).
    pub(crate) hot_components: Vec<crate::component::ActiveComponent>,
    /// `hot_components` split into runs of one specialised kernel.
    pub(crate) component_runs: Vec<crate::component::ComponentRun>,
    /// Active coordinates that pass forces on to their inputs or dofs (all but constants), in
    /// reverse evaluation order: the order of the reverse force pass.
    pub(crate) force_coords: Vec<usize>,
    pub(crate) default_params: Vec<f64>,
    pub(crate) default_shapes: Vec<ShapeState>,
    pub(crate) hulls: Vec<HullGeometry>,
    pub(crate) mass: MassStructure,
    pub(crate) mass_scatter: Vec<usize>,
    /// Rigid bodies (merged inertances per frame) for the composite-body mass-matrix pass.
    pub(crate) bodies: Vec<RigidBody>,
    /// Per virtual dof with a body below it: where its column of M goes.
    pub(crate) composite: CompositePlan,
    pub(crate) frame_ids: HashMap<String, usize>,
    pub(crate) joint_ids: HashMap<String, usize>,
    pub(crate) coord_ids: HashMap<String, usize>,
    pub(crate) component_ids: HashMap<String, usize>,
}

impl Model {
    /// The system's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Degrees of freedom of the robot (measured).
    pub fn n_robot_dof(&self) -> usize {
        self.n_robot_dof
    }
    /// Whether a step depends on the robot's state (`q_robot`, `q̇_robot` of
    /// [`crate::control_step`]): some active coordinate looks at a robot frame or joint.
    /// When false, the virtual mechanism evolves the same whatever the robot measures, so a
    /// step may be computed before the measurement arrives.
    pub fn reads_robot_state(&self) -> bool {
        self.reads_robot_state
    }
    /// Degrees of freedom of the virtual mechanism (integrated).
    pub fn n_virtual_dof(&self) -> usize {
        self.n_virtual_dof
    }
    /// Number of frames of both mechanisms.
    pub fn n_frames(&self) -> usize {
        self.frames.len()
    }
    /// Number of coordinates.
    pub fn n_coordinates(&self) -> usize {
        self.coords.len()
    }
    /// Number of components (including the robot's, which are not evaluated).
    pub fn n_components(&self) -> usize {
        self.components.len()
    }
    /// Gravity (m/s²).
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }
    /// Replaces the gravity (m/s², finite) that point masses and gravity compensators feel
    /// from the next step on, e.g. when the robot's base turns. Allocation-free (but on error).
    pub fn set_gravity(&mut self, gravity: Vec3) -> Result<()> {
        if !gravity.iter().all(|g| g.is_finite()) {
            return Err(Error::invalid("gravity", format!("must be finite, got {:?}", gravity.as_slice())));
        }
        self.gravity = gravity;
        Ok(())
    }
    /// Integration settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    /// Replaces the integration settings (validated).
    pub fn set_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }
    /// Frame names in index order.
    pub fn frame_names(&self) -> impl Iterator<Item = &str> {
        self.frames.iter().map(|f| f.name.as_str())
    }
    /// Joint names of the degrees of freedom, in global q order (robot, then virtual).
    pub fn dof_names(&self) -> impl Iterator<Item = &str> {
        self.dof_joint.iter().map(|&j| self.joints[j].name.as_str())
    }
    /// Limits of a joint, if it has them.
    pub fn joint_limits(&self, joint: &str) -> Option<JointLimits> {
        self.find(&self.joint_ids, joint).and_then(|j| self.joints[j].limits)
    }
    /// Number of stored entries of the mass matrix's upper triangle and of its factor.
    pub fn mass_matrix_nnz(&self) -> (usize, usize) {
        (self.mass.symbolic.nnz(), self.mass.symbolic.factor_nnz())
    }

    /// Looks up a name: exact full name first, then the same name in the virtual mechanism.
    pub(crate) fn find(&self, ids: &HashMap<String, usize>, name: &str) -> Option<usize> {
        ids.get(name)
            .copied()
            .or_else(|| ids.get(&format!("{VIRTUAL_PREFIX}{name}")).copied())
    }

    /// The "unknown name" error of a lookup, with hints among full names and, for a bare query,
    /// among virtual-mechanism names without their prefix.
    fn lookup_error<'a>(kind: &'static str, name: &str, names: impl Iterator<Item = &'a str>) -> Error {
        let bare = !name.starts_with('.');
        Error::unknown(
            "model",
            kind,
            name,
            names.map(|n| if bare { n.strip_prefix(VIRTUAL_PREFIX).unwrap_or(n) } else { n }),
        )
    }

    /// Index of a frame (see [`Model::coordinate_id`] for name lookup).
    pub fn frame_id(&self, name: &str) -> Result<usize> {
        self.find(&self.frame_ids, name)
            .ok_or_else(|| Self::lookup_error("frame", name, self.frames.iter().map(|f| f.name.as_str())))
    }

    /// Global q index of a joint's degree of freedom.
    pub fn dof_id(&self, joint: &str) -> Result<usize> {
        let j = self
            .find(&self.joint_ids, joint)
            .ok_or_else(|| Self::lookup_error("joint", joint, self.joints.iter().map(|j| j.name.as_str())))?;
        self.joints[j]
            .dof
            .ok_or_else(|| Error::invalid(format!("joint '{joint}'"), "is rigid"))
    }

    /// Index of a coordinate. Names are full names (`"x"` for system level,
    /// `".robot.x"`, `".virtual_mechanism.x"`); a bare name not found at system level is looked
    /// up in the virtual mechanism.
    pub fn coordinate_id(&self, name: &str) -> Result<usize> {
        self.find(&self.coord_ids, name)
            .ok_or_else(|| Self::lookup_error("coordinate", name, self.coords.iter().map(|c| c.name.as_str())))
    }

    /// Index of a component (names as for [`Model::coordinate_id`]).
    pub fn component_id(&self, name: &str) -> Result<usize> {
        self.find(&self.component_ids, name)
            .ok_or_else(|| Self::lookup_error("component", name, self.components.iter().map(|c| c.name.as_str())))
    }

    /// Name and length of coordinate `id`.
    pub fn coordinate_info(&self, id: usize) -> (&str, usize) {
        (&self.coords[id].name, self.coords[id].len)
    }

    /// The sorted global dofs coordinate `id` depends on (its Jacobian's columns).
    pub fn coordinate_pattern(&self, id: usize) -> &[usize] {
        let c = &self.coords[id];
        &self.col_index[c.cols.0..c.cols.1]
    }

    /// Whether coordinate `id` has a configuration (an angular velocity has none).
    pub fn coordinate_has_configuration(&self, id: usize) -> bool {
        self.coords[id].has_configuration
    }

    /// The sorted global dofs that move frame `id` (the columns of its frame Jacobian).
    pub fn frame_support(&self, id: usize) -> &[usize] {
        let (a, b) = self.frames[id].support;
        &self.support[a..b]
    }
}

//! Compilation of a [`System`] into an immutable [`Model`]: every name resolved to an index,
//! every Jacobian pattern and buffer offset fixed, the mass matrix's sparsity analysed.

use std::collections::{BTreeSet, HashMap};

use crate::component::{Component, ComponentInfo, ComponentKind, Gain, Side};
use crate::coordinate::{CoordInfo, CoordOp, Coordinate, MAX_COORDINATE_LEN};
use crate::error::{Error, Result};
use crate::joint::{JointKind, JointLimits};
use crate::math::{Pose, Vec3};
use crate::settings::Settings;
use crate::shape::{compile_shape, HullGeometry, ShapeState};
use crate::sparse::SparseLdlSymbolic;
use crate::spline::CubicSpline;
use crate::system::{System, ROBOT_PREFIX, VIRTUAL_PREFIX};

/// A compiled joint motion (axes normalised).
#[derive(Clone, Debug)]
pub(crate) enum JointOp {
    Rigid,
    Revolute { axis: Vec3 },
    Prismatic { axis: Vec3 },
    Rail { spline: CubicSpline, scaling: f64 },
}

#[derive(Clone, Debug)]
pub(crate) struct FrameInfo {
    pub name: String,
    pub side: Side,
    /// The joint whose child this frame is (None for the two roots).
    pub parent_joint: Option<usize>,
    /// Range into `Model::support`: the global dofs that move this frame, ascending.
    pub support: (usize, usize),
}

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

impl System {
    /// Compiles with default [`Settings`].
    pub fn compile(&self) -> Result<Model> {
        self.compile_with(Settings::default())
    }

    /// Compiles the system; the first problem found is returned, naming the item.
    pub fn compile_with(&self, settings: Settings) -> Result<Model> {
        settings.validate()?;
        Compiler::default().run(self, settings)
    }
}

#[derive(Default)]
struct Compiler {
    frames: Vec<FrameInfo>,
    joints: Vec<JointInfo>,
    walk: Vec<usize>,
    frame_ids: HashMap<String, usize>,
    joint_ids: HashMap<String, usize>,
    dof_joint: Vec<usize>,
    support: Vec<usize>,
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

fn describe(kind: &str, name: &str) -> String {
    format!("{kind} '{name}'")
}

impl Compiler {
    fn run(mut self, system: &System, settings: Settings) -> Result<Model> {
        self.add_tree(Side::Robot, &system.robot)?;
        self.add_tree(Side::Virtual, &system.virtual_mechanism)?;
        // Degrees of freedom: robot joints first, then virtual ones, each in insertion order.
        let mut n_dof = [0usize; 2];
        for (j, joint) in self.joints.iter_mut().enumerate() {
            if !matches!(joint.op, JointOp::Rigid) {
                let side = self.frames[joint.child].side;
                joint.dof = Some(self.dof_joint.len());
                self.dof_joint.push(j);
                n_dof[(side == Side::Virtual) as usize] += 1;
            }
        }
        let (n_robot_dof, n_virtual_dof) = (n_dof[0], n_dof[1]);
        self.compute_supports();

        // Coordinates of all three parts, resolved to full names.
        let mut declared: Vec<(String, Side, &Coordinate)> = Vec::new();
        for (side, list) in [
            (Side::Robot, &system.robot.coordinates),
            (Side::Virtual, &system.virtual_mechanism.coordinates),
            (Side::System, &system.coordinates),
        ] {
            for (name, c) in list {
                declared.push((full_name(side, name), side, c));
            }
        }
        let mut declared_ids: HashMap<String, usize> = HashMap::new();
        for (i, (name, _, _)) in declared.iter().enumerate() {
            if declared_ids.insert(name.clone(), i).is_some() {
                return Err(Error::Duplicate {
                    kind: "coordinate",
                    name: name.clone(),
                });
            }
        }
        // Input edges, resolved.
        let mut inputs: Vec<Vec<usize>> = Vec::with_capacity(declared.len());
        for (name, side, c) in &declared {
            let mut edges = Vec::new();
            for input in c.inputs() {
                let full = full_name(*side, input);
                match declared_ids.get(&full) {
                    Some(&i) => edges.push(i),
                    None => {
                        return Err(Error::unknown(
                            describe("coordinate", name),
                            "coordinate",
                            &full,
                            declared.iter().map(|d| d.0.as_str()),
                        ))
                    }
                }
            }
            inputs.push(edges);
        }
        let order = topological_order(&declared, &inputs)?;

        // Components, resolved.
        let mut comps: Vec<(String, Side, Component, usize)> = Vec::new();
        let mut component_ids = HashMap::new();
        for (side, list) in [
            (Side::Robot, &system.robot.components),
            (Side::Virtual, &system.virtual_mechanism.components),
            (Side::System, &system.components),
        ] {
            for (name, c) in list {
                let full = full_name(side, name);
                let coord_full = full_name(side, c.coord());
                let Some(&coord) = declared_ids.get(&coord_full) else {
                    return Err(Error::unknown(
                        describe("component", &full),
                        "coordinate",
                        &coord_full,
                        declared.iter().map(|d| d.0.as_str()),
                    ));
                };
                if component_ids.insert(full.clone(), comps.len()).is_some() {
                    return Err(Error::Duplicate {
                        kind: "component",
                        name: full,
                    });
                }
                let mut c = c.clone();
                c.set_coord(coord_full);
                comps.push((full, side, c, coord));
            }
        }

        // A spring on `x − constant` (deadzone pairs, joint targets) acts on x directly with the
        // constant as an offset read at run time: the same force and energy, two coordinates
        // fewer to evaluate, and the constant's handle still moves it.
        let mut offsets: Vec<Option<usize>> = vec![None; comps.len()];
        for (k, (_, _, c, coord)) in comps.iter_mut().enumerate() {
            let eligible = matches!(
                c,
                Component::ReluSpring { .. }
                    | Component::LinearSpring {
                        stiffness: Gain::Scalar(_),
                        ..
                    }
            );
            if let (true, Coordinate::Difference { .. }) = (eligible, declared[*coord].2) {
                let (a, b) = (inputs[*coord][0], inputs[*coord][1]);
                if matches!(declared[b].2, Coordinate::Constant { value } if value.len() == 1) && a != b {
                    offsets[k] = Some(b);
                    *coord = a;
                }
            }
        }

        // Active coordinates: everything a virtual or system component depends on.
        let mut active = vec![false; declared.len()];
        let mut stack: Vec<usize> = comps.iter().filter(|c| c.1 != Side::Robot).map(|c| c.3).collect();
        stack.extend(
            comps
                .iter()
                .zip(&offsets)
                .filter(|(c, _)| c.1 != Side::Robot)
                .filter_map(|(_, o)| *o),
        );
        while let Some(i) = stack.pop() {
            if !active[i] {
                active[i] = true;
                stack.extend(inputs[i].iter().copied());
            }
        }
        // Evaluate in layers of equal depth (inputs are always shallower), each layer grouped by
        // kind: the step's dispatch then runs long stretches of the same operation, which the
        // branch predictor follows (mixed kinds cost an indirect mispredict per coordinate).
        let mut depth = vec![0usize; declared.len()];
        for &i in &order {
            depth[i] = inputs[i].iter().map(|&k| depth[k] + 1).max().unwrap_or(0);
        }
        let layered = |keep: &dyn Fn(usize) -> bool| {
            let mut part: Vec<usize> = order.iter().copied().filter(|&i| keep(i)).collect();
            part.sort_by_key(|&i| (depth[i], coordinate_rank(declared[i].2)));
            part
        };
        let mut eval_order = layered(&|i| active[i]);
        let n_active_coords = eval_order.len();
        eval_order.extend(layered(&|i| !active[i]));
        let mut new_index = vec![0usize; declared.len()];
        for (k, &i) in eval_order.iter().enumerate() {
            new_index[i] = k;
        }

        // Lay out coordinates in evaluation order.
        let mut layout = Layout::default();
        let mut coords: Vec<CoordInfo> = Vec::with_capacity(declared.len());
        for &i in &eval_order {
            let (name, side, c) = &declared[i];
            let info = self.compile_coordinate(name, *side, c, &inputs[i], &new_index, &coords, &mut layout)?;
            coords.push(info);
        }

        // Components: validate, lay out parameters.
        let mut components = Vec::with_capacity(comps.len());
        for ((name, side, c, coord), offset) in comps.iter().zip(&offsets) {
            let offset = offset.map(|b| match coords[new_index[b]].op {
                CoordOp::Constant { param } => param,
                _ => unreachable!("offsets are constants"),
            });
            components.push(compile_component(
                name,
                *side,
                c,
                new_index[*coord],
                offset,
                &coords,
                &mut layout.params,
            )?);
        }
        let mut active_components: Vec<usize> = (0..components.len()).filter(|&i| components[i].side != Side::Robot).collect();
        fold_gravity_compensation(&mut components, &mut active_components, &layout.params);
        let bodies = rigid_bodies(&coords, &mut components, &active_components, &layout.params);
        for &i in &active_components {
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
        let z_active_len = coords[..n_active_coords].iter().map(|c| c.len).sum();
        let coord_runs = crate::kernel_run::kernel_runs(&coords[..n_active_coords], crate::coordinate::CoordKernel::of);
        let generic_inertances: Vec<usize> = active_components
            .iter()
            .copied()
            .filter(|&i| is_inertance(&components[i].kind) && !components[i].rigid_body)
            .collect();
        let mut hot_components: Vec<crate::component::ActiveComponent> = active_components
            .iter()
            .map(|&i| {
                let c = &components[i];
                crate::component::ActiveComponent::new(c, coords[c.coord].z, coords[c.coord].len)
            })
            .collect();
        hot_components.sort_by_key(component_rank);
        let component_runs = crate::kernel_run::kernel_runs(&hot_components, crate::component::Kernel::of);
        // The reverse force pass visits the active coordinates that pass a force on, last
        // evaluated first; constants take none.
        let force_coords: Vec<usize> = (0..n_active_coords)
            .rev()
            .filter(|&i| !matches!(coords[i].op, CoordOp::Constant { .. }))
            .collect();

        let (mass, mass_scatter, composite) = self.mass_structure(
            n_robot_dof,
            n_virtual_dof,
            &coords,
            &mut components,
            &active_components,
            &layout.col_index,
            &bodies,
        )?;

        let robot_frames_needed = coords[..n_active_coords].iter().any(|c| match c.op {
            CoordOp::FrameOrigin { frame }
            | CoordOp::FramePoint { frame, .. }
            | CoordOp::FrameAngularVelocity { frame }
            | CoordOp::Rotated { frame, .. } => self.frames[frame].side == Side::Robot,
            _ => false,
        });
        let reads_robot_state = robot_frames_needed
            || coords[..n_active_coords]
                .iter()
                .any(|c| matches!(c.op, CoordOp::JointSubspace { dof } if dof < n_robot_dof));
        let active_walk: Vec<usize> = self
            .walk
            .iter()
            .copied()
            .filter(|&j| robot_frames_needed || self.frames[self.joints[j].child].side != Side::Robot)
            .collect();
        let coord_ids = coords.iter().enumerate().map(|(i, c)| (c.name.clone(), i)).collect();
        let component_ids = components.iter().enumerate().map(|(i, c)| (c.name.clone(), i)).collect();
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Ok(Model {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            name: system.name.clone(),
            gravity: system.gravity,
            settings,
            frames: self.frames,
            joints: self.joints,
            walk: self.walk,
            active_walk,
            reads_robot_state,
            n_robot_dof,
            n_virtual_dof,
            dof_joint: self.dof_joint,
            support: self.support,
            coords,
            coord_runs,
            col_index: layout.col_index,
            col_map: layout.col_map,
            slice_indices: layout.slice_indices,
            z_len: layout.z_len,
            z_active_len,
            jac_len: layout.jac_len,
            components,
            generic_inertances,
            hot_components,
            component_runs,
            force_coords,
            default_params: layout.params,
            default_shapes: layout.shapes,
            hulls: layout.hulls,
            mass,
            mass_scatter,
            composite,
            bodies,
            frame_ids: self.frame_ids,
            joint_ids: self.joint_ids,
            coord_ids,
            component_ids,
        })
    }

    /// Adds one mechanism's frames and joints, checking that they form a tree.
    fn add_tree(&mut self, side: Side, mech: &crate::Mechanism) -> Result<()> {
        let base = self.frames.len();
        for name in &mech.frames {
            let full = full_name(side, name);
            if self.frame_ids.insert(full.clone(), self.frames.len()).is_some() {
                return Err(Error::Duplicate { kind: "frame", name: full });
            }
            self.frames.push(FrameInfo {
                name: full,
                side,
                parent_joint: None,
                support: (0, 0),
            });
        }
        let root = base;
        let first_joint = self.joints.len();
        for (name, joint) in &mech.joints {
            let full = full_name(side, name);
            let item = describe("joint", &full);
            let lookup = |frame: &str, ids: &HashMap<String, usize>| -> Result<usize> {
                let f = full_name(side, frame);
                ids.get(&f).copied().ok_or_else(|| {
                    let candidates: Vec<String> = mech.frames.iter().map(|s| full_name(side, s)).collect();
                    Error::unknown(item.clone(), "frame", &f, candidates.iter().map(String::as_str))
                })
            };
            let parent = lookup(&joint.parent, &self.frame_ids)?;
            let child = lookup(&joint.child, &self.frame_ids)?;
            if self.joint_ids.insert(full.clone(), self.joints.len()).is_some() {
                return Err(Error::Duplicate { kind: "joint", name: full });
            }
            let tree_error = |message: String| Error::NotATree {
                mechanism: mech.name.clone(),
                message,
            };
            if parent == child {
                return Err(tree_error(format!("{item} connects frame '{}' to itself", joint.child)));
            }
            if child == root {
                return Err(tree_error(format!("{item} makes the root frame '{}' a child", joint.child)));
            }
            if let Some(other) = self.frames[child].parent_joint {
                return Err(tree_error(format!(
                    "frame '{}' has two parent joints: '{}' and '{}'",
                    joint.child, self.joints[other].name, full
                )));
            }
            let origin = joint.origin;
            if !origin.rotation.iter().chain(origin.translation.iter()).all(|v| v.is_finite()) {
                return Err(Error::invalid(item, "origin must be finite"));
            }
            let op = match &joint.kind {
                JointKind::Rigid => JointOp::Rigid,
                JointKind::Revolute { axis } => JointOp::Revolute {
                    axis: unit_axis(axis, &item)?,
                },
                JointKind::Prismatic { axis } => JointOp::Prismatic {
                    axis: unit_axis(axis, &item)?,
                },
                JointKind::Rail { spline, scaling } => {
                    if *scaling <= 0.0 || !scaling.is_finite() {
                        return Err(Error::invalid(item, format!("rail scaling must be positive, got {scaling}")));
                    }
                    JointOp::Rail {
                        spline: spline.clone(),
                        scaling: *scaling,
                    }
                }
            };
            if let Some(l) = joint.limits {
                if l.lower > l.upper || l.lower.is_nan() || l.upper.is_nan() {
                    return Err(Error::invalid(item, format!("limit lower {} > upper {}", l.lower, l.upper)));
                }
            }
            self.frames[child].parent_joint = Some(self.joints.len());
            self.joints.push(JointInfo {
                name: full,
                parent,
                child,
                origin,
                op,
                dof: None,
                limits: joint.limits,
            });
        }
        // Every frame must reach the root; walking up from a frame on a cycle never does.
        for f in base..self.frames.len() {
            let mut current = f;
            let mut steps = 0;
            while let Some(j) = self.frames[current].parent_joint {
                current = self.joints[j].parent;
                steps += 1;
                if steps > self.frames.len() {
                    return Err(Error::NotATree {
                        mechanism: mech.name.clone(),
                        message: format!("cycle through frame '{}'", mech.frames[f - base]),
                    });
                }
            }
            if current != root {
                return Err(Error::NotATree {
                    mechanism: mech.name.clone(),
                    message: format!(
                        "frame '{}' is not connected to the root frame '{}'",
                        mech.frames[current - base],
                        mech.frames[0]
                    ),
                });
            }
        }
        // Walk order: level by level from the root (every parent before its children); within
        // a level, joints of one kind together, so the kinematics' dispatch predicts well.
        let mut level = vec![root];
        while !level.is_empty() {
            let mut joints: Vec<usize> = (first_joint..self.joints.len())
                .filter(|&j| level.contains(&self.joints[j].parent))
                .collect();
            joints.sort_by_key(|&j| match self.joints[j].op {
                JointOp::Rigid => 0,
                JointOp::Revolute { .. } => 1,
                JointOp::Prismatic { .. } => 2,
                JointOp::Rail { .. } => 3,
            });
            level = joints.iter().map(|&j| self.joints[j].child).collect();
            self.walk.extend(joints);
        }
        Ok(())
    }

    fn compute_supports(&mut self) {
        for f in 0..self.frames.len() {
            let start = self.support.len();
            let mut current = f;
            while let Some(j) = self.frames[current].parent_joint {
                if let Some(d) = self.joints[j].dof {
                    self.support.push(d);
                }
                current = self.joints[j].parent;
            }
            self.support[start..].sort_unstable();
            self.frames[f].support = (start, self.support.len());
        }
    }

    fn frame_support(&self, frame: usize) -> &[usize] {
        let (a, b) = self.frames[frame].support;
        &self.support[a..b]
    }

    fn resolve_frame(&self, side: Side, name: &str, item: &str) -> Result<usize> {
        let full = full_name(side, name);
        self.frame_ids.get(&full).copied().ok_or_else(|| {
            Error::unknown(
                describe("coordinate", item),
                "frame",
                &full,
                self.frames.iter().map(|f| f.name.as_str()),
            )
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn compile_coordinate(
        &self,
        name: &str,
        side: Side,
        c: &Coordinate,
        inputs: &[usize],
        new_index: &[usize],
        compiled: &[CoordInfo],
        layout: &mut Layout,
    ) -> Result<CoordInfo> {
        let item = describe("coordinate", name);
        let input = |k: usize| -> &CoordInfo { &compiled[new_index[inputs[k]]] };
        let input_index = |k: usize| new_index[inputs[k]];
        let need_config = |ci: &CoordInfo| -> Result<()> {
            if ci.has_configuration {
                Ok(())
            } else {
                Err(Error::invalid(
                    item.clone(),
                    format!("input '{}' has no configuration (an angular velocity)", ci.name),
                ))
            }
        };
        let mut has_configuration = true;
        let (len, pattern, op): (usize, Vec<usize>, CoordOp) = match c {
            Coordinate::FrameOrigin { frame } => {
                let f = self.resolve_frame(side, frame, name)?;
                (3, self.frame_support(f).to_vec(), CoordOp::FrameOrigin { frame: f })
            }
            Coordinate::FramePoint { frame, point } => {
                let f = self.resolve_frame(side, frame, name)?;
                if !point.iter().all(|v| v.is_finite()) {
                    return Err(Error::invalid(item, "point must be finite"));
                }
                (3, self.frame_support(f).to_vec(), CoordOp::FramePoint { frame: f, point: *point })
            }
            Coordinate::FrameAngularVelocity { frame } => {
                let f = self.resolve_frame(side, frame, name)?;
                has_configuration = false;
                (3, self.frame_support(f).to_vec(), CoordOp::FrameAngularVelocity { frame: f })
            }
            Coordinate::JointSubspace { joint } => {
                let full = full_name(side, joint);
                let j = *self
                    .joint_ids
                    .get(&full)
                    .ok_or_else(|| Error::unknown(item.clone(), "joint", &full, self.joints.iter().map(|j| j.name.as_str())))?;
                let dof = self.joints[j]
                    .dof
                    .ok_or_else(|| Error::invalid(item.clone(), format!("joint '{full}' is rigid (no degree of freedom)")))?;
                (1, vec![dof], CoordOp::JointSubspace { dof })
            }
            Coordinate::Constant { value } => {
                if value.is_empty() || value.len() > MAX_COORDINATE_LEN || !value.iter().all(|v| v.is_finite()) {
                    return Err(Error::invalid(
                        item,
                        format!("constant must have 1..={MAX_COORDINATE_LEN} finite values"),
                    ));
                }
                let param = layout.params.len();
                layout.params.extend_from_slice(value);
                (value.len(), vec![], CoordOp::Constant { param })
            }
            Coordinate::Difference { .. } | Coordinate::Sum { .. } | Coordinate::Stack { .. } => {
                let (a, b) = (input(0), input(1));
                let stack = matches!(c, Coordinate::Stack { .. });
                if !stack {
                    need_config(a)?;
                    need_config(b)?;
                    if a.len != b.len {
                        return Err(Error::invalid(
                            item,
                            format!("inputs '{}' ({}) and '{}' ({}) differ in length", a.name, a.len, b.name, b.len),
                        ));
                    }
                } else {
                    has_configuration = a.has_configuration && b.has_configuration;
                }
                let len = if stack { a.len + b.len } else { a.len };
                let pa = layout.col_index[a.cols.0..a.cols.1].to_vec();
                let pb = layout.col_index[b.cols.0..b.cols.1].to_vec();
                let pattern = union(&pa, &pb);
                let map_a = layout.push_map(&pa, &pattern);
                let map_b = layout.push_map(&pb, &pattern);
                let (a, b) = (input_index(0), input_index(1));
                let op = match c {
                    Coordinate::Difference { .. } => CoordOp::Difference { a, b, map_a, map_b },
                    Coordinate::Sum { .. } => CoordOp::Sum { a, b, map_a, map_b },
                    _ => CoordOp::Stack { a, b, map_a, map_b },
                };
                (len, pattern, op)
            }
            Coordinate::Slice { indices, .. } => {
                let s = input(0);
                has_configuration = s.has_configuration;
                if indices.is_empty() || indices.iter().any(|&i| i >= s.len) {
                    return Err(Error::invalid(
                        item,
                        format!("slice indices {indices:?} out of range for '{}' of length {}", s.name, s.len),
                    ));
                }
                let offset = layout.slice_indices.len();
                layout.slice_indices.extend_from_slice(indices);
                let pattern = layout.col_index[s.cols.0..s.cols.1].to_vec();
                (
                    indices.len(),
                    pattern,
                    CoordOp::Slice {
                        source: input_index(0),
                        indices: offset,
                    },
                )
            }
            Coordinate::Norm { .. } => {
                let s = input(0);
                need_config(s)?;
                let pattern = layout.col_index[s.cols.0..s.cols.1].to_vec();
                (1, pattern, CoordOp::Norm { source: input_index(0) })
            }
            Coordinate::Rotated { frame, .. } => {
                let s = input(0);
                need_config(s)?;
                if s.len != 3 {
                    return Err(Error::invalid(
                        item,
                        format!("source '{}' must have length 3, has {}", s.name, s.len),
                    ));
                }
                let f = self.resolve_frame(side, frame, name)?;
                let ps = layout.col_index[s.cols.0..s.cols.1].to_vec();
                let pf = self.frame_support(f).to_vec();
                let pattern = union(&ps, &pf);
                let map_source = layout.push_map(&ps, &pattern);
                let map_frame = layout.push_map(&pf, &pattern);
                (
                    3,
                    pattern,
                    CoordOp::Rotated {
                        source: input_index(0),
                        frame: f,
                        map_source,
                        map_frame,
                    },
                )
            }
            Coordinate::ShapeDistance { shape, pose, .. } => {
                let p = input(0);
                need_config(p)?;
                if p.len != 3 {
                    return Err(Error::invalid(
                        item,
                        format!("point '{}' must have length 3, has {}", p.name, p.len),
                    ));
                }
                let state = compile_shape(shape, *pose, &mut layout.hulls, &item)?;
                let index = layout.shapes.len();
                layout.shapes.push(state);
                let pattern = layout.col_index[p.cols.0..p.cols.1].to_vec();
                (
                    1,
                    pattern,
                    CoordOp::ShapeDistance {
                        point: input_index(0),
                        shape: index,
                    },
                )
            }
        };
        if len > MAX_COORDINATE_LEN {
            return Err(Error::invalid(item, format!("length {len} exceeds {MAX_COORDINATE_LEN}")));
        }
        let cols_start = layout.col_index.len();
        layout.col_index.extend_from_slice(&pattern);
        let info = CoordInfo {
            name: name.to_owned(),
            len,
            has_configuration,
            z: layout.z_len,
            jac: layout.jac_len,
            cols: (cols_start, layout.col_index.len()),
            op,
            needs_jacobian: false,
        };
        layout.z_len += len;
        layout.jac_len += len * pattern.len();
        Ok(info)
    }

    /// Builds the permuted upper-triangular pattern of the virtual mass matrix and the table
    /// that scatters each inertance's JᵀmJ block into it.
    #[allow(clippy::too_many_arguments)]
    fn mass_structure(
        &self,
        n_robot_dof: usize,
        n_virtual_dof: usize,
        coords: &[CoordInfo],
        components: &mut [ComponentInfo],
        active: &[usize],
        col_index: &[usize],
        bodies: &[RigidBody],
    ) -> Result<(MassStructure, Vec<usize>, CompositePlan)> {
        let nv = n_virtual_dof;
        // Depth of each virtual dof in its tree: eliminate the deepest first (no fill-in).
        let depth_of = |local: usize| -> usize {
            let mut depth = 0;
            let mut frame = self.joints[self.dof_joint[n_robot_dof + local]].child;
            while let Some(j) = self.frames[frame].parent_joint {
                depth += 1;
                frame = self.joints[j].parent;
            }
            depth
        };
        let mut perm: Vec<usize> = (0..nv).collect();
        perm.sort_by_key(|&d| (std::cmp::Reverse(depth_of(d)), std::cmp::Reverse(d)));
        let mut inv_perm = vec![0; nv];
        for (k, &d) in perm.iter().enumerate() {
            inv_perm[d] = k;
        }
        let local = |global: usize| global - n_robot_dof;
        let mut entries: BTreeSet<(usize, usize)> = (0..nv).map(|k| (k, k)).collect();
        let mut covered = vec![false; nv];
        let inertances: Vec<usize> = active.iter().copied().filter(|&c| is_inertance(&components[c].kind)).collect();
        for &ci in &inertances {
            let coord = &coords[components[ci].coord];
            let pattern = &col_index[coord.cols.0..coord.cols.1];
            for (a, &ga) in pattern.iter().enumerate() {
                covered[local(ga)] = true;
                for &gb in &pattern[a..] {
                    let (pa, pb) = (inv_perm[local(ga)], inv_perm[local(gb)]);
                    entries.insert((pa.min(pb), pa.max(pb)));
                }
            }
        }
        if let Some(d) = covered.iter().position(|c| !c) {
            return Err(Error::SingularMassMatrix {
                message: format!(
                    "no inertance moves with joint '{}' (add a point mass, inertia or inerter below it)",
                    self.joints[self.dof_joint[n_robot_dof + d]].name
                ),
            });
        }
        // Compressed columns of the upper triangle: (row, col) with row ≤ col, sorted by (col, row).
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
        let mut scatter = Vec::new();
        for &ci in &inertances {
            let coord = &coords[components[ci].coord];
            let pattern = &col_index[coord.cols.0..coord.cols.1];
            let start = scatter.len();
            for (a, &ga) in pattern.iter().enumerate() {
                for &gb in &pattern[a..] {
                    let (pa, pb) = (inv_perm[local(ga)], inv_perm[local(gb)]);
                    scatter.push(position[&(pa.min(pb), pa.max(pb))]);
                }
            }
            components[ci].mass_scatter = (start, scatter.len());
        }
        // Composite-body plan: which frames carry mass below them, and where each column goes.
        let mut has_body = vec![false; self.frames.len()];
        for b in bodies {
            has_body[b.frame] = true;
        }
        let walk: Vec<usize> = self
            .walk
            .iter()
            .copied()
            .filter(|&j| self.frames[self.joints[j].child].side == Side::Virtual)
            .collect();
        for &j in walk.iter().rev() {
            if has_body[self.joints[j].child] {
                has_body[self.joints[j].parent] = true;
            }
        }
        let mut composite = CompositePlan {
            walk,
            ..Default::default()
        };
        for local_dof in 0..nv {
            let global = n_robot_dof + local_dof;
            let child = self.joints[self.dof_joint[global]].child;
            if !has_body[child] {
                continue;
            }
            let start = composite.positions.len();
            for &i in self.frame_support(child) {
                let (pa, pb) = (inv_perm[local(i)], inv_perm[local_dof]);
                composite.positions.push(position[&(pa.min(pb), pa.max(pb))]);
            }
            composite.dofs.push((global, child, (start, composite.positions.len())));
        }
        let symbolic = SparseLdlSymbolic::new(nv, col_ptr, row_index)?;
        Ok((MassStructure { perm, symbolic }, scatter, composite))
    }
}

/// Folds each gravity compensator that exactly cancels a point mass's weight (same coordinate,
/// same mass) into that mass, which then feels no gravity: F = m α instead of
/// m (α − g) + m g, and no potential energy instead of −m gᵀz + m gᵀz. The compensator stays in
/// the model (names, counts) but is no longer evaluated.
fn fold_gravity_compensation(components: &mut [ComponentInfo], active: &mut Vec<usize>, params: &[f64]) {
    let mut folded = vec![false; components.len()];
    for &gc in active.iter() {
        if !matches!(components[gc].kind, ComponentKind::GravityCompensator) {
            continue;
        }
        let (coord, mass) = (components[gc].coord, params[components[gc].param]);
        let partner = active.iter().copied().find(|&pm| {
            matches!(components[pm].kind, ComponentKind::PointMass)
                && !components[pm].weightless
                && components[pm].coord == coord
                && params[components[pm].param] == mass
        });
        if let Some(pm) = partner {
            components[pm].weightless = true;
            folded[gc] = true;
        }
    }
    active.retain(|&c| !folded[c]);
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
                    Some(crate::Mat3::new(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8])),
                )
            }
            _ => continue,
        };
        let b = *by_frame.entry(frame).or_insert_with(|| {
            bodies.push(RigidBody {
                frame,
                mass: 0.0,
                first_moment: Vec3::zeros(),
                inertia: crate::Mat3::zeros(),
            });
            bodies.len() - 1
        });
        let body = &mut bodies[b];
        body.mass += mass;
        body.first_moment += mass * point;
        body.inertia += mass * (point.norm_squared() * crate::Mat3::identity() - point * point.transpose());
        if let Some(i) = inertia {
            body.inertia += i;
        }
        components[ci].rigid_body = true;
    }
    bodies
}

pub(crate) fn is_inertance(kind: &ComponentKind) -> bool {
    matches!(
        kind,
        ComponentKind::PointMass | ComponentKind::Inertia { .. } | ComponentKind::LinearInerter
    )
}

#[derive(Default)]
struct Layout {
    col_index: Vec<usize>,
    col_map: Vec<usize>,
    slice_indices: Vec<usize>,
    z_len: usize,
    jac_len: usize,
    params: Vec<f64>,
    shapes: Vec<ShapeState>,
    hulls: Vec<HullGeometry>,
}

impl Layout {
    /// Stores, for each column of `from`, its position in `to` (a superset); returns the offset.
    fn push_map(&mut self, from: &[usize], to: &[usize]) -> usize {
        let offset = self.col_map.len();
        for d in from {
            self.col_map.push(to.binary_search(d).expect("pattern is a subset of its union"));
        }
        offset
    }
}

fn union(a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut u: Vec<usize> = a.iter().chain(b).copied().collect();
    u.sort_unstable();
    u.dedup();
    u
}

fn unit_axis(axis: &Vec3, item: &str) -> Result<Vec3> {
    let n = axis.norm();
    if !(n.is_finite() && n > 1e-12) {
        return Err(Error::invalid(
            item,
            format!("axis {:?} must be finite and non-zero", axis.as_slice()),
        ));
    }
    Ok(axis / n)
}

/// Groups coordinates of one kind together in the evaluation order.
fn coordinate_rank(c: &Coordinate) -> u8 {
    match c {
        Coordinate::FrameOrigin { .. } => 0,
        Coordinate::FramePoint { .. } => 1,
        Coordinate::FrameAngularVelocity { .. } => 2,
        Coordinate::JointSubspace { .. } => 3,
        Coordinate::Constant { .. } => 4,
        Coordinate::Difference { .. } => 5,
        Coordinate::Sum { .. } => 6,
        Coordinate::Stack { .. } => 7,
        Coordinate::Slice { .. } => 8,
        Coordinate::Norm { .. } => 9,
        Coordinate::Rotated { .. } => 10,
        Coordinate::ShapeDistance { .. } => 11,
    }
}

/// Groups components of one kind together in the force loop (and the weightless point masses
/// apart from the others).
fn component_rank(c: &crate::component::ActiveComponent) -> (u8, bool) {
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

/// Depth-first topological order of the coordinate DAG (inputs before users).
fn topological_order(declared: &[(String, Side, &Coordinate)], inputs: &[Vec<usize>]) -> Result<Vec<usize>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Visiting,
        Done,
    }
    let mut mark = vec![Mark::New; declared.len()];
    let mut order = Vec::with_capacity(declared.len());
    for start in 0..declared.len() {
        if mark[start] != Mark::New {
            continue;
        }
        // Iterative DFS: (node, next input to visit).
        let mut stack = vec![(start, 0usize)];
        mark[start] = Mark::Visiting;
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            if let Some(&child) = inputs[node].get(*next) {
                *next += 1;
                match mark[child] {
                    Mark::New => {
                        mark[child] = Mark::Visiting;
                        stack.push((child, 0));
                    }
                    Mark::Visiting => {
                        return Err(Error::CoordinateCycle {
                            name: declared[child].0.clone(),
                        })
                    }
                    Mark::Done => {}
                }
            } else {
                mark[node] = Mark::Done;
                order.push(node);
                stack.pop();
            }
        }
    }
    Ok(order)
}

fn compile_component(
    name: &str,
    side: Side,
    c: &Component,
    coord: usize,
    offset: Option<usize>,
    coords: &[CoordInfo],
    params: &mut Vec<f64>,
) -> Result<ComponentInfo> {
    let item = describe("component", name);
    let ci = &coords[coord];
    let invalid = |message: String| Error::invalid(item.clone(), message);
    let need_configuration = || -> Result<()> {
        if ci.has_configuration {
            Ok(())
        } else {
            Err(invalid(format!(
                "coordinate '{}' has no configuration; a spring needs one",
                ci.name
            )))
        }
    };
    let need_len3 = |what: &str| -> Result<()> {
        if ci.len == 3 {
            Ok(())
        } else {
            Err(invalid(format!(
                "{what} needs a 3-D coordinate, '{}' has length {}",
                ci.name, ci.len
            )))
        }
    };
    let positive = |what: &str, v: f64| -> Result<()> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(format!("{what} must be finite and > 0, got {v}")))
        }
    };
    let non_negative = |what: &str, v: f64| -> Result<()> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(invalid(format!("{what} must be finite and ≥ 0, got {v}")))
        }
    };
    let gain = |what: &str, g: &Gain| -> Result<()> {
        g.check_psd().map_err(|m| invalid(format!("{what} {m}")))?;
        if !matches!(g, Gain::Scalar(_)) {
            need_len3(&format!("a diagonal or matrix {what}"))?;
        }
        Ok(())
    };
    if side == Side::System && c.is_inertance() {
        return Err(invalid(
            "inertances belong to the virtual mechanism; system-level components must be springs or dampers".into(),
        ));
    }
    let param = params.len();
    let push_gain = |params: &mut Vec<f64>, g: &Gain| {
        let start = params.len();
        params.resize(start + g.slots(), 0.0);
        g.write(&mut params[start..]);
    };
    let kind = match c {
        Component::LinearSpring { stiffness, .. } => {
            need_configuration()?;
            gain("stiffness", stiffness)?;
            push_gain(params, stiffness);
            ComponentKind::LinearSpring {
                gain: stiffness.layout(),
                offset,
            }
        }
        Component::TanhSpring { stiffness, width, .. } => {
            need_configuration()?;
            non_negative("stiffness", *stiffness)?;
            positive("width", *width)?;
            params.extend([*stiffness, *width]);
            ComponentKind::TanhSpring
        }
        Component::GaussianSpring { stiffness, width, .. } => {
            need_configuration()?;
            if !stiffness.is_finite() {
                return Err(invalid(format!("stiffness must be finite, got {stiffness}")));
            }
            positive("width", *width)?;
            params.extend([*stiffness, *width]);
            ComponentKind::GaussianSpring
        }
        Component::ReluSpring { stiffness, flipped, .. } => {
            need_configuration()?;
            non_negative("stiffness", *stiffness)?;
            params.push(*stiffness);
            ComponentKind::ReluSpring { flipped: *flipped, offset }
        }
        Component::GravityCompensator { mass, .. } => {
            need_configuration()?;
            need_len3("a gravity compensator")?;
            non_negative("mass", *mass)?;
            params.push(*mass);
            ComponentKind::GravityCompensator
        }
        Component::LinearDamper { damping, .. } => {
            gain("damping", damping)?;
            push_gain(params, damping);
            ComponentKind::LinearDamper { gain: damping.layout() }
        }
        Component::TanhDamper { max_force, width, .. } => {
            non_negative("max_force", *max_force)?;
            positive("width", *width)?;
            params.extend([*max_force, *width]);
            ComponentKind::TanhDamper
        }
        Component::RectifiedDamper {
            damping,
            lower,
            upper,
            flipped,
            diodic,
            ..
        } => {
            need_configuration()?;
            non_negative("damping", *damping)?;
            if !(lower.is_finite() && upper.is_finite() && upper > lower) {
                return Err(invalid(format!("bounds must be finite with upper > lower, got ({lower}, {upper})")));
            }
            params.extend([*damping, *lower, *upper]);
            ComponentKind::RectifiedDamper {
                flipped: *flipped,
                diodic: *diodic,
            }
        }
        Component::ExponentialDamper { damping, decay, .. } => {
            need_configuration()?;
            gain("damping", damping)?;
            non_negative("decay", *decay)?;
            push_gain(params, damping);
            params.push(*decay);
            ComponentKind::ExponentialDamper { gain: damping.layout() }
        }
        Component::PointMass { mass, .. } => {
            need_configuration()?;
            need_len3("a point mass")?;
            positive("mass", *mass)?;
            params.push(*mass);
            ComponentKind::PointMass
        }
        Component::Inertia { inertia, .. } => {
            let CoordOp::FrameAngularVelocity { frame } = ci.op else {
                return Err(invalid(format!("coordinate '{}' must be a frame angular velocity", ci.name)));
            };
            Gain::Matrix(*inertia).check_psd().map_err(|m| invalid(format!("inertia {m}")))?;
            push_gain(params, &Gain::Matrix(*inertia));
            ComponentKind::Inertia { frame }
        }
        Component::LinearInerter { inertance, .. } => {
            positive("inertance", *inertance)?;
            params.push(*inertance);
            ComponentKind::LinearInerter
        }
    };
    Ok(ComponentInfo {
        name: name.to_owned(),
        side,
        coord,
        param,
        kind,
        mass_scatter: (0, 0),
        rigid_body: false,
        weightless: false,
    })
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

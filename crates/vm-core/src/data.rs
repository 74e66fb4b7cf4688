//! The mutable workspace of a [`Model`]: every buffer the algorithms need, allocated once.

use crate::math::{Mat3, Vec3};
use crate::model::Model;
use crate::shape::ShapeState;
use crate::sparse::SparseLdlNumeric;

/// Energy bookkeeping of the controller (virtual mechanism and system-level components; the
/// robot model's own components are the plant and are not counted).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Kinetic energy of the virtual inertances (J).
    pub kinetic: f64,
    /// Energy stored in springs and gravity potential (J).
    pub potential: f64,
    /// Power dissipated by the dampers, Σ Fᵀż ≥ 0 (W).
    pub dissipated_power: f64,
}

impl Energy {
    /// kinetic + potential (J).
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// Workspace of a compiled [`Model`], in the spirit of MuJoCo's `mjData` / Pinocchio's `Data`:
/// flat, preallocated arrays; the algorithms are functions of (model, data).
///
/// Global q layout: the robot's degrees of freedom first, then the virtual mechanism's.
#[derive(Clone, Debug)]
pub struct Data {
    pub(crate) time: f64,
    pub(crate) q: Vec<f64>,
    pub(crate) qd: Vec<f64>,
    /// Virtual accelerations (length n_virtual_dof).
    pub(crate) qdd: Vec<f64>,
    /// Joint origins (child joint frame in the parent frame): copied from the model, settable
    /// through a [`crate::JointOriginHandle`] (a quasi-static motion source, like
    /// VMRobotControl's `ReferenceJoint`).
    pub(crate) joint_origin: Vec<crate::Pose>,
    /// Per joint: whether its origin's rotation differs from the identity (most origins are
    /// pure translations; the kinematics skips the rotation product for them). Kept in step
    /// with `joint_origin`, so the step does not compare nine entries per joint.
    pub(crate) origin_rotates: Vec<bool>,
    pub(crate) rot: Vec<Mat3>,
    pub(crate) pos: Vec<Vec3>,
    pub(crate) omega: Vec<Vec3>,
    pub(crate) vel: Vec<Vec3>,
    pub(crate) omega_dot: Vec<Vec3>,
    pub(crate) acc: Vec<Vec3>,
    /// World spatial motion of each dof at the world origin: (angular, linear), so that a point
    /// x moves with `dof_ang × x + dof_lin` per unit q̇.
    pub(crate) dof_ang: Vec<Vec3>,
    pub(crate) dof_lin: Vec<Vec3>,
    pub(crate) z: Vec<f64>,
    pub(crate) zd: Vec<f64>,
    pub(crate) za: Vec<f64>,
    pub(crate) jac: Vec<f64>,
    pub(crate) params: Vec<f64>,
    pub(crate) shapes: Vec<ShapeState>,
    /// World outward normal of each shape-distance coordinate's shape at its point (for the
    /// reverse force pass).
    pub(crate) shape_normal: Vec<Vec3>,
    /// Generalized forces on all dofs, −Σ JᵀF (N or N·m).
    pub(crate) tau: Vec<f64>,
    /// Operational-space force accumulated on each coordinate (indexed like `z`).
    pub(crate) coord_force: Vec<f64>,
    /// Composite rigid body of each frame's subtree, about the world origin in world axes:
    /// mass (kg), first moment (kg·m), inertia (kg·m²).
    pub(crate) composite_mass: Vec<f64>,
    pub(crate) composite_moment: Vec<Vec3>,
    pub(crate) composite_inertia: Vec<Mat3>,
    pub(crate) mass_values: Vec<f64>,
    pub(crate) ldl: SparseLdlNumeric,
    pub(crate) dense: Vec<f64>,
    pub(crate) rhs: Vec<f64>,
    pub(crate) model_id: u64,
    pub(crate) energy: Energy,
    pub(crate) scratch_q: Vec<f64>,
    pub(crate) scratch_qd: Vec<f64>,
    pub(crate) stage_q: [Vec<f64>; 4],
    pub(crate) stage_qd: [Vec<f64>; 4],
}

/// Whether a joint origin rotates (its rotation is not exactly the identity).
pub(crate) fn origin_rotates(origin: &crate::Pose) -> bool {
    origin.rotation != Mat3::identity()
}

impl Data {
    /// Fails unless this workspace was created for `model`.
    pub(crate) fn check_belongs_to(&self, model: &Model) -> crate::Result<()> {
        if self.model_id == model.id {
            Ok(())
        } else {
            Err(crate::Error::Handle {
                message: format!("workspace was created for another model than '{}'", model.name),
            })
        }
    }

    /// Allocates the workspace of `model`, at q = 0, q̇ = 0, t = 0.
    pub fn new(model: &Model) -> Self {
        let n = model.n_robot_dof + model.n_virtual_dof;
        let nv = model.n_virtual_dof;
        let nf = model.frames.len();
        let mut data = Data {
            time: 0.0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; nv],
            joint_origin: model.joints.iter().map(|j| j.origin).collect(),
            origin_rotates: model.joints.iter().map(|j| origin_rotates(&j.origin)).collect(),
            rot: vec![Mat3::identity(); nf],
            pos: vec![Vec3::zeros(); nf],
            omega: vec![Vec3::zeros(); nf],
            vel: vec![Vec3::zeros(); nf],
            omega_dot: vec![Vec3::zeros(); nf],
            acc: vec![Vec3::zeros(); nf],
            dof_ang: vec![Vec3::zeros(); n],
            dof_lin: vec![Vec3::zeros(); n],
            z: vec![0.0; model.z_len],
            zd: vec![0.0; model.z_len],
            za: vec![0.0; model.z_len],
            jac: vec![0.0; model.jac_len],
            params: model.default_params.clone(),
            shapes: model.default_shapes.clone(),
            shape_normal: vec![Vec3::zeros(); model.default_shapes.len()],
            tau: vec![0.0; n],
            coord_force: vec![0.0; model.z_len],
            composite_mass: vec![0.0; nf],
            composite_moment: vec![Vec3::zeros(); nf],
            composite_inertia: vec![Mat3::zeros(); nf],
            mass_values: vec![0.0; model.mass.symbolic.nnz()],
            ldl: model.mass.symbolic.numeric(),
            dense: vec![0.0; nv * nv],
            rhs: vec![0.0; nv],
            model_id: model.id,
            energy: Energy::default(),
            scratch_q: vec![0.0; nv],
            scratch_qd: vec![0.0; nv],
            stage_q: std::array::from_fn(|_| vec![0.0; nv]),
            stage_qd: std::array::from_fn(|_| vec![0.0; nv]),
        };
        crate::kinematics::update_all(model, &mut data);
        data
    }

    /// Simulation time of the virtual mechanism (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Sets the simulation time (s).
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    /// Positions of all dofs (robot, then virtual).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Velocities of all dofs.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }

    /// Mutable positions of all dofs (call a kinematics function afterwards).
    pub fn q_mut(&mut self) -> &mut [f64] {
        &mut self.q
    }

    /// Mutable velocities of all dofs.
    pub fn qd_mut(&mut self) -> &mut [f64] {
        &mut self.qd
    }

    /// Accelerations of the virtual dofs from the last dynamics evaluation.
    pub fn qdd_virtual(&self) -> &[f64] {
        &self.qdd
    }

    /// Generalized forces −Σ JᵀF on all dofs from the last evaluation; the robot block is the
    /// torque the coupling asks of the robot.
    pub fn generalized_forces(&self) -> &[f64] {
        &self.tau
    }

    /// Energies from the last dynamics evaluation.
    pub fn energy(&self) -> Energy {
        self.energy
    }

    /// World pose of frame `id`: (rotation, origin in m).
    pub fn frame_pose(&self, id: usize) -> (Mat3, Vec3) {
        (self.rot[id], self.pos[id])
    }

    /// World twist of frame `id` at its origin: (ω rad/s, v m/s).
    pub fn frame_twist(&self, id: usize) -> (Vec3, Vec3) {
        (self.omega[id], self.vel[id])
    }

    /// World motion of dof `d` per unit q̇ from the last forward kinematics: (angular,
    /// linear at the world origin), so that a point x fixed in a frame the dof moves has
    /// velocity `angular × x + linear` per unit q̇ (rad/s and m/s per rad/s or m/s).
    pub fn dof_motion(&self, d: usize) -> (Vec3, Vec3) {
        (self.dof_ang[d], self.dof_lin[d])
    }

    /// Value z of coordinate `id` (valid after the last evaluation that covered it).
    pub fn coordinate_value<'a>(&'a self, model: &Model, id: usize) -> &'a [f64] {
        let c = &model.coords[id];
        &self.z[c.z..c.z + c.len]
    }

    /// Velocity ż of coordinate `id`.
    pub fn coordinate_velocity<'a>(&'a self, model: &Model, id: usize) -> &'a [f64] {
        let c = &model.coords[id];
        &self.zd[c.z..c.z + c.len]
    }

    /// Velocity-product acceleration J̇q̇ of coordinate `id`.
    pub fn coordinate_vpa<'a>(&'a self, model: &Model, id: usize) -> &'a [f64] {
        let c = &model.coords[id];
        &self.za[c.z..c.z + c.len]
    }

    /// Jacobian block of coordinate `id`: row-major `len × pattern`, columns as in
    /// [`Model::coordinate_pattern`].
    pub fn coordinate_jacobian<'a>(&'a self, model: &Model, id: usize) -> &'a [f64] {
        let c = &model.coords[id];
        &self.jac[c.jac..c.jac + c.len * c.ncols()]
    }
}

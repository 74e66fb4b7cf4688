//! Time integration of the virtual mechanism, and the real-time control step.

use crate::data::Data;
use crate::dynamics::forward_dynamics_with;
use crate::error::{Error, Result};
use crate::model::Model;
// The settings moved to their own module; this path keeps working.
pub use crate::settings::{Integrator, MassSolver, Settings};

/// Advances the virtual mechanism by one sub-step of `model.settings().dt` with the configured
/// integrator; the robot state is held. Afterwards `data` holds the new state, while kinematics,
/// coordinates and energies still describe the state at the start of the step.
pub fn step(model: &Model, data: &mut Data) -> Result<()> {
    step_with(model, data, true)
}

/// [`step`]; with `energy` false the energies are not evaluated and `data.energy()` keeps its
/// previous value (the new state is the same, bit for bit).
fn step_with(model: &Model, data: &mut Data, energy: bool) -> Result<()> {
    data.check_belongs_to(model)?;
    let dt = model.settings.dt;
    let nr = model.n_robot_dof;
    let nv = model.n_virtual_dof;
    match model.settings.integrator {
        Integrator::ExplicitEuler => {
            forward_dynamics_with(model, data, energy)?;
            for i in 0..nv {
                data.q[nr + i] += data.qd[nr + i] * dt;
                data.qd[nr + i] += data.qdd[i] * dt;
            }
        }
        Integrator::SemiImplicitEuler => {
            forward_dynamics_with(model, data, energy)?;
            for i in 0..nv {
                data.qd[nr + i] += data.qdd[i] * dt;
                data.q[nr + i] += data.qd[nr + i] * dt;
            }
        }
        Integrator::Rk4 => rk4(model, data, dt, energy)?,
    }
    data.time += dt;
    Ok(())
}

fn rk4(model: &Model, data: &mut Data, dt: f64, energy: bool) -> Result<()> {
    let nr = model.n_robot_dof;
    let nv = model.n_virtual_dof;
    data.scratch_q.copy_from_slice(&data.q[nr..]);
    data.scratch_qd.copy_from_slice(&data.qd[nr..]);
    for (stage, fraction) in [0.0, 0.5, 0.5, 1.0].into_iter().enumerate() {
        if stage > 0 {
            let h = fraction * dt;
            for i in 0..nv {
                data.q[nr + i] = data.scratch_q[i] + h * data.stage_q[stage - 1][i];
                data.qd[nr + i] = data.scratch_qd[i] + h * data.stage_qd[stage - 1][i];
            }
        }
        forward_dynamics_with(model, data, energy)?;
        data.stage_q[stage].copy_from_slice(&data.qd[nr..]);
        data.stage_qd[stage].copy_from_slice(&data.qdd);
    }
    // Leave kinematics at the first stage's state, as the Euler schemes do.
    for i in 0..nv {
        let dq = data.stage_q[0][i] + 2.0 * data.stage_q[1][i] + 2.0 * data.stage_q[2][i] + data.stage_q[3][i];
        let dqd = data.stage_qd[0][i] + 2.0 * data.stage_qd[1][i] + 2.0 * data.stage_qd[2][i] + data.stage_qd[3][i];
        data.q[nr + i] = data.scratch_q[i] + dt / 6.0 * dq;
        data.qd[nr + i] = data.scratch_qd[i] + dt / 6.0 * dqd;
    }
    Ok(())
}

/// Sets the measured robot state (lengths must be `n_robot_dof`, values finite).
pub fn set_robot_state(model: &Model, data: &mut Data, q_robot: &[f64], qd_robot: &[f64]) -> Result<()> {
    data.check_belongs_to(model)?;
    let nr = model.n_robot_dof;
    if q_robot.len() != nr || qd_robot.len() != nr {
        return Err(Error::invalid(
            "robot state",
            format!(
                "expected {nr} positions and velocities, got {} and {}",
                q_robot.len(),
                qd_robot.len()
            ),
        ));
    }
    if let Some(i) = q_robot.iter().chain(qd_robot).position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: format!("measured state of joint '{}'", model.joints[model.dof_joint[i % nr.max(1)]].name),
        });
    }
    data.q[..nr].copy_from_slice(q_robot);
    data.qd[..nr].copy_from_slice(qd_robot);
    Ok(())
}

/// One control tick: takes the measured robot state at time `t` (s), advances the virtual
/// mechanism by `settings.substeps` sub-steps of `settings.dt` from t, and returns the
/// generalized forces the coupling applies to the robot (N·m per robot dof). Allocation-free.
pub fn control_step<'a>(model: &Model, data: &'a mut Data, t: f64, q_robot: &[f64], qd_robot: &[f64]) -> Result<&'a [f64]> {
    control_step_with(model, data, t, q_robot, qd_robot, |_, _| {})
}

/// [`control_step`] with a hook called before every sub-step with the sub-step's start time,
/// where a controller updates its schedules through run-time handles (the thesis' `f_control`).
pub fn control_step_with<'a>(
    model: &Model,
    data: &'a mut Data,
    t: f64,
    q_robot: &[f64],
    qd_robot: &[f64],
    mut before_substep: impl FnMut(&mut Data, f64),
) -> Result<&'a [f64]> {
    set_robot_state(model, data, q_robot, qd_robot)?;
    data.time = t;
    let substeps = model.settings.substeps;
    for j in 0..substeps {
        let t_sub = t + j as f64 * model.settings.dt;
        before_substep(data, t_sub);
        data.time = t_sub;
        // The energies describe the start of the last sub-step: only that one evaluates them.
        step_with(model, data, j + 1 == substeps)?;
    }
    Ok(&data.tau[..model.n_robot_dof])
}

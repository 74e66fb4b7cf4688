//! A compiled model's integration settings: which integrator, the sub-step length and count,
//! and the mass-matrix solver. They are plain values, validated once when set, so the step never
//! checks them.

use crate::error::{Error, Result};

/// How the virtual mechanism's state is advanced over one sub-step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Exactly as the thesis code (`control_step!`): q += q̇·dt with the old velocity, then
    /// q̇ += q̈·dt. First order, not symplectic; kept for faithful reproduction.
    ExplicitEuler,
    /// Semi-implicit (symplectic) Euler: q̇ += q̈·dt, then q += q̇·dt. Same cost, bounded energy
    /// error for conservative systems. The default.
    #[default]
    SemiImplicitEuler,
    /// Classical fourth-order Runge–Kutta (four dynamics evaluations), for offline accuracy.
    Rk4,
}

/// Which factorisation solves M q̈ = f.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MassSolver {
    /// Sparse LDLᵀ exploiting the tree structure (no fill-in). The default.
    #[default]
    Sparse,
    /// Dense Cholesky, the reference.
    Dense,
}

/// Integration settings of a compiled model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The integrator.
    pub integrator: Integrator,
    /// Sub-step length (s). The thesis ran 10 sub-steps per 8 ms tick: 0.8 ms.
    pub dt: f64,
    /// Sub-steps per [`crate::control_step`].
    pub substeps: usize,
    /// Mass-matrix solver.
    pub solver: MassSolver,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            integrator: Integrator::default(),
            dt: 0.008 / 10.0,
            substeps: 10,
            solver: MassSolver::default(),
        }
    }
}

impl Settings {
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::invalid("settings.dt", format!("must be finite and > 0, got {}", self.dt)));
        }
        if self.substeps == 0 {
            return Err(Error::invalid("settings.substeps", "must be ≥ 1"));
        }
        Ok(())
    }
}

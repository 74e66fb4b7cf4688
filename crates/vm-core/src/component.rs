//! Components: lumped springs, dampers and inertances acting on coordinates.
//!
//! Sign convention (VMRobotControl's): a component computes the operational-space force F that
//! *resists* +z (a spring returns K z, a damper C ż); the generalized force it applies is −JᵀF.
//! Storages report stored energy, dissipations report dissipated power Fᵀż ≥ 0, inertances add
//! JᵀmJ to the mass matrix and report kinetic energy.

use crate::math::{Mat3, Vec3};

/// A stiffness or damping coefficient: scalar (any coordinate length), or diagonal / full 3×3
/// (3-D coordinates only; a full matrix must be symmetric positive semi-definite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gain {
    /// k·I.
    Scalar(f64),
    /// diag(k₁, k₂, k₃).
    Diagonal(Vec3),
    /// A symmetric 3×3 matrix.
    Matrix(Mat3),
}

impl From<f64> for Gain {
    fn from(k: f64) -> Self {
        Gain::Scalar(k)
    }
}

impl Gain {
    /// Number of parameter slots the gain occupies.
    pub(crate) fn slots(&self) -> usize {
        self.layout().slots()
    }

    pub(crate) fn layout(&self) -> GainLayout {
        match self {
            Gain::Scalar(_) => GainLayout::Scalar,
            Gain::Diagonal(_) => GainLayout::Diagonal,
            Gain::Matrix(_) => GainLayout::Matrix,
        }
    }

    /// Writes the gain into `slots` (row-major for a matrix).
    pub(crate) fn write(&self, slots: &mut [f64]) {
        match self {
            Gain::Scalar(k) => slots[0] = *k,
            Gain::Diagonal(d) => slots[..3].copy_from_slice(d.as_slice()),
            Gain::Matrix(m) => {
                for r in 0..3 {
                    for c in 0..3 {
                        slots[3 * r + c] = m[(r, c)];
                    }
                }
            }
        }
    }

    /// Converts to the given layout (a scalar widens to diagonal or matrix, a diagonal to a
    /// matrix); `None` if it would narrow.
    pub(crate) fn to_layout(self, layout: GainLayout) -> Option<Gain> {
        match (self, layout) {
            (g @ Gain::Scalar(_), GainLayout::Scalar) => Some(g),
            (Gain::Scalar(k), GainLayout::Diagonal) => Some(Gain::Diagonal(Vec3::repeat(k))),
            (Gain::Scalar(k), GainLayout::Matrix) => Some(Gain::Matrix(Mat3::identity() * k)),
            (g @ Gain::Diagonal(_), GainLayout::Diagonal) => Some(g),
            (Gain::Diagonal(d), GainLayout::Matrix) => Some(Gain::Matrix(Mat3::from_diagonal(&d))),
            (g @ Gain::Matrix(_), GainLayout::Matrix) => Some(g),
            _ => None,
        }
    }

    /// Checks that the gain is finite and positive semi-definite.
    pub(crate) fn check_psd(&self) -> Result<(), String> {
        match self {
            Gain::Scalar(k) if k.is_finite() && *k >= 0.0 => Ok(()),
            Gain::Scalar(k) => Err(format!("must be finite and ≥ 0, got {k}")),
            Gain::Diagonal(d) if d.iter().all(|v| v.is_finite() && *v >= 0.0) => Ok(()),
            Gain::Diagonal(d) => Err(format!("diagonal must be finite and ≥ 0, got {:?}", d.as_slice())),
            Gain::Matrix(m) => {
                if !m.iter().all(|v| v.is_finite()) {
                    return Err("matrix must be finite".into());
                }
                if (m - m.transpose()).norm() > 1e-9 * (1.0 + m.norm()) {
                    return Err("matrix must be symmetric".into());
                }
                let min = m.symmetric_eigenvalues().min();
                if min < -1e-12 * (1.0 + m.norm()) {
                    return Err(format!("matrix must be positive semi-definite (smallest eigenvalue {min})"));
                }
                Ok(())
            }
        }
    }
}

/// How a gain is stored in the parameter array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainLayout {
    /// One slot.
    Scalar,
    /// Three slots.
    Diagonal,
    /// Nine slots, row-major.
    Matrix,
}

impl GainLayout {
    /// Number of parameter slots.
    pub(crate) fn slots(self) -> usize {
        match self {
            GainLayout::Scalar => 1,
            GainLayout::Diagonal => 3,
            GainLayout::Matrix => 9,
        }
    }
}

/// A component, as declared in a [`crate::Mechanism`] or [`crate::System`].
#[derive(Clone, Debug)]
pub enum Component {
    /// F = K z, E = ½ zᵀKz.
    LinearSpring {
        /// Coordinate name.
        coord: String,
        /// Stiffness (N/m or N·m/rad).
        stiffness: Gain,
    },
    /// Force-saturating spring: F = kβ tanh(‖z‖/β) ẑ, E = kβ² log cosh(‖z‖/β).
    TanhSpring {
        /// Coordinate name.
        coord: String,
        /// Small-displacement stiffness k (N/m).
        stiffness: f64,
        /// Saturation width β (m); the force saturates at kβ.
        width: f64,
    },
    /// F = k ‖z‖ exp(−‖z‖²/2σ²) ẑ; negative k repels. E is zero at the rest state (z = 0 when
    /// attracting, ‖z‖ → ∞ when repelling).
    GaussianSpring {
        /// k (N/m), negative for a repulsive bump.
        stiffness: f64,
        /// Coordinate name.
        coord: String,
        /// σ (m): the force magnitude peaks at ‖z‖ = σ.
        width: f64,
    },
    /// Elementwise one-sided spring: F = k·max(z, 0), or k·min(z, 0) when `flipped`.
    ReluSpring {
        /// Coordinate name.
        coord: String,
        /// k ≥ 0 (0 switches it off).
        stiffness: f64,
        /// Acts on negative z instead of positive z.
        flipped: bool,
    },
    /// F = m g (constant): cancels a [`Component::PointMass`]'s weight exactly. E = m gᵀz.
    GravityCompensator {
        /// Coordinate name (3-D, the mass's coordinate).
        coord: String,
        /// Mass (kg).
        mass: f64,
    },
    /// F = C ż.
    LinearDamper {
        /// Coordinate name.
        coord: String,
        /// Damping (N·s/m or N·m·s/rad).
        damping: Gain,
    },
    /// Smooth Coulomb friction: F = F_max tanh(‖ż‖/β) ż/‖ż‖.
    TanhDamper {
        /// Coordinate name.
        coord: String,
        /// F_max (N).
        max_force: f64,
        /// β (m/s).
        width: f64,
    },
    /// Position-gated damper: F = c·s(z)·ż with s = clamp((z − lower)/(upper − lower), 0, 1)
    /// elementwise (1 − s when `flipped`); `diodic` keeps only F > 0 (F < 0 when flipped).
    RectifiedDamper {
        /// Coordinate name.
        coord: String,
        /// c (N·s/m).
        damping: f64,
        /// Ramp start.
        lower: f64,
        /// Ramp end (> lower).
        upper: f64,
        /// Full damping below `lower`, none above `upper`.
        flipped: bool,
        /// One-directional.
        diodic: bool,
    },
    /// Damping that fades with distance: F = C exp(−α‖z‖) ż (the thesis fork's addition).
    ExponentialDamper {
        /// Coordinate name.
        coord: String,
        /// C (N·s/m).
        damping: Gain,
        /// α (1/m) ≥ 0.
        decay: f64,
    },
    /// A point mass on a 3-D coordinate: M += m JᵀJ, F = m(α − g), E = ½m‖ż‖² − m gᵀz.
    PointMass {
        /// Coordinate name.
        coord: String,
        /// Mass (kg) > 0.
        mass: f64,
    },
    /// Rotational inertia on a [`crate::Coordinate::FrameAngularVelocity`]: M += Jωᵀ I_w Jω,
    /// F = I_w ω̇ + ω × (I_w ω), E = ½ ωᵀ I_w ω, with I_w = R I Rᵀ.
    Inertia {
        /// Coordinate name (a frame angular velocity).
        coord: String,
        /// Inertia about the centre of mass in the frame's axes (kg·m²), symmetric PSD.
        inertia: Mat3,
    },
    /// A massless-weight inertance: M += m JᵀJ, F = m α, E = ½m‖ż‖² (no gravity).
    LinearInerter {
        /// Coordinate name.
        coord: String,
        /// Inertance (kg) > 0.
        inertance: f64,
    },
}

impl Component {
    /// [`Component::LinearSpring`].
    pub fn linear_spring(coord: impl Into<String>, stiffness: impl Into<Gain>) -> Self {
        Component::LinearSpring {
            coord: coord.into(),
            stiffness: stiffness.into(),
        }
    }
    /// [`Component::LinearDamper`].
    pub fn linear_damper(coord: impl Into<String>, damping: impl Into<Gain>) -> Self {
        Component::LinearDamper {
            coord: coord.into(),
            damping: damping.into(),
        }
    }
    /// [`Component::TanhSpring`].
    pub fn tanh_spring(coord: impl Into<String>, stiffness: f64, width: f64) -> Self {
        Component::TanhSpring {
            coord: coord.into(),
            stiffness,
            width,
        }
    }
    /// [`Component::GaussianSpring`] from its peak force (N, negative repels) and width σ (m),
    /// as the thesis parameterises it: k = max_force·√e / σ.
    pub fn gaussian_spring(coord: impl Into<String>, max_force: f64, width: f64) -> Self {
        Component::GaussianSpring {
            coord: coord.into(),
            stiffness: max_force * 0.5f64.exp() / width,
            width,
        }
    }
    /// [`Component::ReluSpring`].
    pub fn relu_spring(coord: impl Into<String>, stiffness: f64, flipped: bool) -> Self {
        Component::ReluSpring {
            coord: coord.into(),
            stiffness,
            flipped,
        }
    }
    /// [`Component::GravityCompensator`].
    pub fn gravity_compensator(coord: impl Into<String>, mass: f64) -> Self {
        Component::GravityCompensator { coord: coord.into(), mass }
    }
    /// [`Component::TanhDamper`].
    pub fn tanh_damper(coord: impl Into<String>, max_force: f64, width: f64) -> Self {
        Component::TanhDamper {
            coord: coord.into(),
            max_force,
            width,
        }
    }
    /// [`Component::RectifiedDamper`].
    pub fn rectified_damper(coord: impl Into<String>, damping: f64, bounds: (f64, f64), flipped: bool, diodic: bool) -> Self {
        Component::RectifiedDamper {
            coord: coord.into(),
            damping,
            lower: bounds.0,
            upper: bounds.1,
            flipped,
            diodic,
        }
    }
    /// [`Component::ExponentialDamper`].
    pub fn exponential_damper(coord: impl Into<String>, damping: impl Into<Gain>, decay: f64) -> Self {
        Component::ExponentialDamper {
            coord: coord.into(),
            damping: damping.into(),
            decay,
        }
    }
    /// [`Component::PointMass`].
    pub fn point_mass(coord: impl Into<String>, mass: f64) -> Self {
        Component::PointMass { coord: coord.into(), mass }
    }
    /// [`Component::Inertia`].
    pub fn inertia(coord: impl Into<String>, inertia: Mat3) -> Self {
        Component::Inertia {
            coord: coord.into(),
            inertia,
        }
    }
    /// [`Component::LinearInerter`].
    pub fn linear_inerter(coord: impl Into<String>, inertance: f64) -> Self {
        Component::LinearInerter {
            coord: coord.into(),
            inertance,
        }
    }

    /// The coordinate the component acts on.
    pub fn coord(&self) -> &str {
        match self {
            Component::LinearSpring { coord, .. }
            | Component::TanhSpring { coord, .. }
            | Component::GaussianSpring { coord, .. }
            | Component::ReluSpring { coord, .. }
            | Component::GravityCompensator { coord, .. }
            | Component::LinearDamper { coord, .. }
            | Component::TanhDamper { coord, .. }
            | Component::RectifiedDamper { coord, .. }
            | Component::ExponentialDamper { coord, .. }
            | Component::PointMass { coord, .. }
            | Component::Inertia { coord, .. }
            | Component::LinearInerter { coord, .. } => coord,
        }
    }

    pub(crate) fn set_coord(&mut self, name: String) {
        match self {
            Component::LinearSpring { coord, .. }
            | Component::TanhSpring { coord, .. }
            | Component::GaussianSpring { coord, .. }
            | Component::ReluSpring { coord, .. }
            | Component::GravityCompensator { coord, .. }
            | Component::LinearDamper { coord, .. }
            | Component::TanhDamper { coord, .. }
            | Component::RectifiedDamper { coord, .. }
            | Component::ExponentialDamper { coord, .. }
            | Component::PointMass { coord, .. }
            | Component::Inertia { coord, .. }
            | Component::LinearInerter { coord, .. } => *coord = name,
        }
    }

    /// The component with its impedance scaled by `s`: every stiffness, damping, inertance,
    /// mass and inertia (and a force-saturating spring's or Coulomb damper's force scale)
    /// multiplied by `s`; widths, bounds, decays and flags kept. A mechanism whose every
    /// component is scaled by the same `s > 0` has the same free motion (M q̈ + C q̇ + K q = 0
    /// and its nonlinear kin: every force and every mass scale together, gravity's pull on a
    /// point mass included) while the forces it exerts on anything coupled to it scale by `s`.
    pub fn scaled(&self, s: f64) -> Component {
        let gain = |g: &Gain| match *g {
            Gain::Scalar(k) => Gain::Scalar(k * s),
            Gain::Diagonal(d) => Gain::Diagonal(d * s),
            Gain::Matrix(m) => Gain::Matrix(m * s),
        };
        let mut c = self.clone();
        match &mut c {
            Component::LinearSpring { stiffness, .. } => *stiffness = gain(stiffness),
            Component::TanhSpring { stiffness, .. } => *stiffness *= s,
            Component::GaussianSpring { stiffness, .. } => *stiffness *= s,
            Component::ReluSpring { stiffness, .. } => *stiffness *= s,
            Component::GravityCompensator { mass, .. } => *mass *= s,
            Component::LinearDamper { damping, .. } => *damping = gain(damping),
            Component::TanhDamper { max_force, .. } => *max_force *= s,
            Component::RectifiedDamper { damping, .. } => *damping *= s,
            Component::ExponentialDamper { damping, .. } => *damping = gain(damping),
            Component::PointMass { mass, .. } => *mass *= s,
            Component::Inertia { inertia, .. } => *inertia *= s,
            Component::LinearInerter { inertance, .. } => *inertance *= s,
        }
        c
    }

    /// Whether the component contributes to the mass matrix.
    pub fn is_inertance(&self) -> bool {
        matches!(
            self,
            Component::PointMass { .. } | Component::Inertia { .. } | Component::LinearInerter { .. }
        )
    }
}

/// A compiled component kind; parameters live in `Data::params` from `ComponentInfo::param`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum ComponentKind {
    /// params: gain. With an offset (a constant's parameter slot), acts on z − offset.
    LinearSpring { gain: GainLayout, offset: Option<usize> },
    /// params: k, β.
    TanhSpring,
    /// params: k, σ.
    GaussianSpring,
    /// params: k. With an offset (a constant's parameter slot), acts on z − offset.
    ReluSpring { flipped: bool, offset: Option<usize> },
    /// params: m.
    GravityCompensator,
    /// params: gain.
    LinearDamper { gain: GainLayout },
    /// params: F_max, β.
    TanhDamper,
    /// params: c, lower, upper.
    RectifiedDamper { flipped: bool, diodic: bool },
    /// params: gain, α.
    ExponentialDamper { gain: GainLayout },
    /// params: m.
    PointMass,
    /// params: 9 (body inertia, row-major).
    Inertia { frame: usize },
    /// params: m.
    LinearInerter,
}

/// Which part of a system an item belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The robot model (its state is measured).
    Robot,
    /// The virtual mechanism (its state is integrated).
    Virtual,
    /// System level (couples robot and virtual mechanism).
    System,
}

/// What the force loop needs of an active component, packed (the full [`ComponentInfo`] with
/// its name is for lookups; the loop runs over these in order).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ActiveComponent {
    /// Offset of its coordinate in `z`, `zd`, `za`.
    pub z: u32,
    /// Length of its coordinate.
    pub len: u32,
    pub param: u32,
    /// The offset's parameter slot (springs on `x − constant`) or the frame (inertias); 0
    /// otherwise. Unpacked from `kind` for the specialised kernels.
    pub aux: u32,
    /// `flipped` of a ReLU spring or rectified damper.
    pub flipped: bool,
    /// `diodic` of a rectified damper.
    pub diodic: bool,
    pub weightless: bool,
    pub kind: ComponentKind,
}

impl ActiveComponent {
    /// Packs a compiled component acting on coordinate `coord`.
    pub(crate) fn new(info: &ComponentInfo, z: usize, len: usize) -> Self {
        let (aux, flipped, diodic) = match info.kind {
            ComponentKind::LinearSpring { offset, .. } => (offset.unwrap_or(0), false, false),
            ComponentKind::ReluSpring { flipped, offset } => (offset.unwrap_or(0), flipped, false),
            ComponentKind::RectifiedDamper { flipped, diodic } => (0, flipped, diodic),
            ComponentKind::Inertia { frame } => (frame, false, false),
            _ => (0, false, false),
        };
        ActiveComponent {
            z: z as u32,
            len: len as u32,
            param: info.param as u32,
            aux: aux as u32,
            flipped,
            diodic,
            weightless: info.weightless,
            kind: info.kind,
        }
    }
}

/// The specialised loop that evaluates a run of active components: one kind, one gain layout
/// and one coordinate length, so the loop body has no dispatch and fixed-length arithmetic.
/// Each kernel computes exactly the expressions of the generic path, in the same order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// `LinearSpring` with a scalar gain and no offset, on a 1-D coordinate.
    ScalarSpring1,
    /// `LinearSpring` with a scalar gain and no offset, on a 3-D coordinate.
    ScalarSpring3,
    /// `LinearSpring` on `x − constant` (1-D, scalar gain).
    OffsetSpring,
    /// `ReluSpring` on `x − constant` (1-D).
    OffsetRelu,
    /// `ReluSpring` without offset on a 1-D coordinate.
    Relu1,
    /// `LinearDamper` with a scalar gain on a 1-D coordinate.
    ScalarDamper1,
    /// `LinearDamper` with a scalar gain on a 3-D coordinate.
    ScalarDamper3,
    /// `RectifiedDamper` on a 1-D coordinate.
    RectifiedDamper1,
    /// `ExponentialDamper` with a scalar gain on a 3-D coordinate.
    ScalarExponentialDamper3,
    /// A `PointMass` whose weight is folded away (3-D).
    WeightlessPointMass,
    /// `Inertia` (3-D).
    Inertia,
    /// Anything else: the generic per-component dispatch.
    Generic,
}

impl Kernel {
    /// The kernel of one active component.
    pub(crate) fn of(c: &ActiveComponent) -> Kernel {
        match (c.kind, c.len) {
            (
                ComponentKind::LinearSpring {
                    gain: GainLayout::Scalar,
                    offset: None,
                },
                1,
            ) => Kernel::ScalarSpring1,
            (
                ComponentKind::LinearSpring {
                    gain: GainLayout::Scalar,
                    offset: None,
                },
                3,
            ) => Kernel::ScalarSpring3,
            (
                ComponentKind::LinearSpring {
                    gain: GainLayout::Scalar,
                    offset: Some(_),
                },
                1,
            ) => Kernel::OffsetSpring,
            (ComponentKind::ReluSpring { offset: Some(_), .. }, 1) => Kernel::OffsetRelu,
            (ComponentKind::ReluSpring { offset: None, .. }, 1) => Kernel::Relu1,
            (ComponentKind::LinearDamper { gain: GainLayout::Scalar }, 1) => Kernel::ScalarDamper1,
            (ComponentKind::LinearDamper { gain: GainLayout::Scalar }, 3) => Kernel::ScalarDamper3,
            (ComponentKind::RectifiedDamper { .. }, 1) => Kernel::RectifiedDamper1,
            (ComponentKind::ExponentialDamper { gain: GainLayout::Scalar }, 3) => Kernel::ScalarExponentialDamper3,
            (ComponentKind::PointMass, 3) if c.weightless => Kernel::WeightlessPointMass,
            (ComponentKind::Inertia { .. }, 3) => Kernel::Inertia,
            _ => Kernel::Generic,
        }
    }
}

/// Consecutive active components `start..end` (in `Model::hot_components`) of one [`Kernel`].
pub(crate) type ComponentRun = crate::kernel_run::KernelRun<Kernel>;

#[derive(Clone, Debug)]
pub(crate) struct ComponentInfo {
    pub name: String,
    pub side: Side,
    pub coord: usize,
    pub param: usize,
    pub kind: ComponentKind,
    /// Range into `Model::mass_scatter` (inertances only).
    pub mass_scatter: (usize, usize),
    /// Part of a frame's rigid body (a point mass or inerter on a frame point, or a frame's
    /// rotational inertia): enters the mass matrix through the composite-body pass.
    pub rigid_body: bool,
    /// A point mass whose weight a gravity compensator on the same coordinate cancels exactly:
    /// the pair is evaluated as one weightless mass (the compensator is not evaluated).
    pub weightless: bool,
}

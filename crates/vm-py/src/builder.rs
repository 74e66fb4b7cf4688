//! The low-level builder (vm-core): mechanisms, joints, coordinates, components, systems,
//! compiled models, workspaces, and the algorithms on them.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vm_core::{Gain, JointKind, JointLimits, Mat3, Vec3};

use crate::grasp::energy_dict;
use crate::{core_err, f64s, mat3, pose, vec3, with_f64s, ModelError};

// ---------------------------------------------------------------------------------------------
// Declarations: joints, shapes, coordinates, components.

/// A joint between two named frames (see the static constructors). Origins are URDF-style
/// `xyz` (m) and `rpy` (rad); limits are (lower, upper[, effort, velocity]) in rad or m.
#[pyclass(module = "vmgrasp._core", name = "Joint", frozen)]
#[derive(Clone)]
pub struct PyJoint {
    inner: vm_core::Joint,
}

fn limits_arg(limits: Option<&Bound<'_, PyAny>>) -> PyResult<Option<JointLimits>> {
    let Some(l) = limits else { return Ok(None) };
    let v = f64s(l, "limits", None)?;
    let (lower, upper, effort, velocity) = match v.as_slice() {
        [lo, hi] => (*lo, *hi, f64::INFINITY, f64::INFINITY),
        [lo, hi, e, vel] => (*lo, *hi, *e, *vel),
        _ => {
            return Err(PyValueError::new_err(format!(
                "limits: expected (lower, upper) or (lower, upper, effort, velocity), got {} values",
                v.len()
            )))
        }
    };
    if lower > upper {
        return Err(PyValueError::new_err(format!("limits: lower {lower} > upper {upper}")));
    }
    Ok(Some(JointLimits {
        lower,
        upper,
        effort,
        velocity,
    }))
}

fn make_joint(
    parent: &str,
    child: &str,
    kind: JointKind,
    xyz: Option<&Bound<'_, PyAny>>,
    rpy: Option<&Bound<'_, PyAny>>,
    limits: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyJoint> {
    let mut joint = vm_core::Joint::new(parent, child, kind).with_origin(pose(xyz, rpy)?);
    joint.limits = limits_arg(limits)?;
    Ok(PyJoint { inner: joint })
}

#[pymethods]
impl PyJoint {
    /// A joint without motion (0 DoF).
    #[staticmethod]
    #[pyo3(signature = (parent, child, xyz = None, rpy = None))]
    fn rigid(parent: &str, child: &str, xyz: Option<&Bound<'_, PyAny>>, rpy: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        make_joint(parent, child, JointKind::Rigid, xyz, rpy, None)
    }

    /// Rotation by q (rad) about `axis` (in the joint frame; normalised at compile time).
    #[staticmethod]
    #[pyo3(signature = (parent, child, axis, xyz = None, rpy = None, limits = None))]
    fn revolute(
        parent: &str,
        child: &str,
        axis: &Bound<'_, PyAny>,
        xyz: Option<&Bound<'_, PyAny>>,
        rpy: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        make_joint(parent, child, JointKind::revolute(vec3(axis, "axis")?), xyz, rpy, limits)
    }

    /// Translation by q (m) along `axis` (in the joint frame; normalised at compile time).
    #[staticmethod]
    #[pyo3(signature = (parent, child, axis, xyz = None, rpy = None, limits = None))]
    fn prismatic(
        parent: &str,
        child: &str,
        axis: &Bound<'_, PyAny>,
        xyz: Option<&Bound<'_, PyAny>>,
        rpy: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        make_joint(parent, child, JointKind::prismatic(vec3(axis, "axis")?), xyz, rpy, limits)
    }

    /// Translation along the natural cubic spline through `knots` ((k, 3), m, joint frame),
    /// q ≈ arc length (m, VMRobotControl's scaling).
    #[staticmethod]
    #[pyo3(signature = (parent, child, knots, xyz = None, rpy = None, limits = None))]
    fn rail(
        parent: &str,
        child: &str,
        knots: &Bound<'_, PyAny>,
        xyz: Option<&Bound<'_, PyAny>>,
        rpy: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let points = points_arg(knots, "knots")?;
        let spline = vm_core::CubicSpline::new(&points).map_err(core_err)?;
        make_joint(parent, child, JointKind::rail(spline), xyz, rpy, limits)
    }

    /// Parent frame.
    #[getter]
    fn parent(&self) -> &str {
        &self.inner.parent
    }

    /// Child frame.
    #[getter]
    fn child(&self) -> &str {
        &self.inner.child
    }

    /// "rigid", "revolute", "prismatic" or "rail".
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner.kind {
            JointKind::Rigid => "rigid",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Rail { .. } => "rail",
        }
    }

    /// Degrees of freedom (0 or 1).
    #[getter]
    fn dof(&self) -> usize {
        self.inner.kind.dof()
    }

    fn __repr__(&self) -> String {
        format!("Joint.{}('{}' → '{}')", self.kind(), self.inner.parent, self.inner.child)
    }
}

/// (k, 3) points from an array or nested sequences.
fn points_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec3>> {
    let rows: Vec<Bound<'_, PyAny>> = obj
        .try_iter()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected a (k, 3) array or a sequence of 3-vectors")))?
        .collect::<PyResult<_>>()?;
    rows.iter().enumerate().map(|(i, r)| vec3(r, &format!("{name}[{i}]"))).collect()
}

/// An object-model shape for `Coordinate.shape_distance` (sizes in m).
#[pyclass(module = "vmgrasp._core", name = "Shape", frozen)]
#[derive(Clone)]
pub struct PyShape {
    inner: vm_core::Shape,
}

fn positive(v: f64, name: &str) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("{name}: must be finite and > 0 m, got {v}")))
    }
}

#[pymethods]
impl PyShape {
    /// A ball of `radius` (m).
    #[staticmethod]
    fn ball(radius: f64) -> PyResult<Self> {
        Ok(PyShape {
            inner: vm_core::Shape::ball(positive(radius, "radius")?),
        })
    }

    /// A cylinder of `radius` and `half_height` (m) along its local **y** axis (parry's).
    #[staticmethod]
    fn cylinder(radius: f64, half_height: f64) -> PyResult<Self> {
        Ok(PyShape {
            inner: vm_core::Shape::cylinder(positive(radius, "radius")?, positive(half_height, "half_height")?),
        })
    }

    /// A box with `half_extents` (3, m).
    #[staticmethod]
    fn cuboid(half_extents: &Bound<'_, PyAny>) -> PyResult<Self> {
        let h = vec3(half_extents, "half_extents")?;
        for (i, v) in h.iter().enumerate() {
            positive(*v, &format!("half_extents[{i}]"))?;
        }
        Ok(PyShape {
            inner: vm_core::Shape::cuboid(h),
        })
    }

    /// A capsule along local y: `radius` and segment `half_height` (m).
    #[staticmethod]
    fn capsule_y(radius: f64, half_height: f64) -> PyResult<Self> {
        Ok(PyShape {
            inner: vm_core::Shape::capsule_y(positive(radius, "radius")?, positive(half_height, "half_height")?),
        })
    }

    /// The convex hull of `points` ((k, 3), m); degenerate sets are a ModelError.
    #[staticmethod]
    fn convex_hull(points: &Bound<'_, PyAny>) -> PyResult<Self> {
        let pts = points_arg(points, "points")?;
        Ok(PyShape {
            inner: vm_core::Shape::convex_hull(&pts).map_err(core_err)?,
        })
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// A coordinate declaration (see the static constructors). References are by name; from a
/// System, prefix robot / virtual-mechanism items with `robot(name)` / `virtual_mechanism(name)`.
#[pyclass(module = "vmgrasp._core", name = "Coordinate", frozen)]
#[derive(Clone)]
pub struct PyCoordinate {
    inner: vm_core::Coordinate,
}

fn coord(inner: vm_core::Coordinate) -> PyCoordinate {
    PyCoordinate { inner }
}

#[pymethods]
impl PyCoordinate {
    /// World position of a frame's origin (3, m).
    #[staticmethod]
    fn frame_origin(frame: &str) -> Self {
        coord(vm_core::Coordinate::frame_origin(frame))
    }

    /// World position of `point` (3, m, frame coordinates) fixed in `frame` (3, m).
    #[staticmethod]
    fn frame_point(frame: &str, point: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(coord(vm_core::Coordinate::frame_point(frame, vec3(point, "point")?)))
    }

    /// World angular velocity of a frame (3, rad/s; no configuration).
    #[staticmethod]
    fn frame_angular_velocity(frame: &str) -> Self {
        coord(vm_core::Coordinate::frame_angular_velocity(frame))
    }

    /// The position of a 1-DoF joint (1, rad or m).
    #[staticmethod]
    fn joint_subspace(joint: &str) -> Self {
        coord(vm_core::Coordinate::joint_subspace(joint))
    }

    /// A constant (a number or a vector), settable at run time with `Data.set_constant`.
    #[staticmethod]
    fn constant(value: &Bound<'_, PyAny>) -> PyResult<Self> {
        let values = if let Ok(v) = value.extract::<f64>() {
            vec![v]
        } else {
            f64s(value, "value", None)?
        };
        if values.is_empty() || values.len() > vm_core::MAX_COORDINATE_LEN {
            return Err(PyValueError::new_err(format!(
                "value: expected 1 to {} values, got {}",
                vm_core::MAX_COORDINATE_LEN,
                values.len()
            )));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("value: must be finite"));
        }
        Ok(coord(vm_core::Coordinate::Constant { value: values }))
    }

    /// a − b (same length).
    #[staticmethod]
    fn difference(a: &str, b: &str) -> Self {
        coord(vm_core::Coordinate::difference(a, b))
    }

    /// a + b (same length).
    #[staticmethod]
    fn sum(a: &str, b: &str) -> Self {
        coord(vm_core::Coordinate::sum(a, b))
    }

    /// [a; b].
    #[staticmethod]
    fn stack(a: &str, b: &str) -> Self {
        coord(vm_core::Coordinate::stack(a, b))
    }

    /// Components `indices` (0-based) of `source`.
    #[staticmethod]
    fn slice(source: &str, indices: Vec<usize>) -> Self {
        coord(vm_core::Coordinate::slice(source, &indices))
    }

    /// Euclidean norm of `source` (1), ε-smoothed at zero.
    #[staticmethod]
    fn norm(source: &str) -> Self {
        coord(vm_core::Coordinate::norm(source))
    }

    /// A world 3-vector coordinate expressed in `frame`'s axes (3).
    #[staticmethod]
    fn rotated(source: &str, frame: &str) -> Self {
        coord(vm_core::Coordinate::rotated(source, frame))
    }

    /// Signed distance (1, m, negative inside) from the 3-D point coordinate `point` to `shape`
    /// at pose (`xyz` m, `rpy` rad) in the world; pose and size are settable at run time.
    #[staticmethod]
    #[pyo3(signature = (point, shape, xyz = None, rpy = None))]
    fn shape_distance(point: &str, shape: &PyShape, xyz: Option<&Bound<'_, PyAny>>, rpy: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(coord(vm_core::Coordinate::shape_distance(
            point,
            shape.inner.clone(),
            pose(xyz, rpy)?,
        )))
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// A stiffness or damping: a number, a diagonal (3) or a symmetric 3×3 matrix.
fn gain_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Gain> {
    if let Ok(k) = obj.extract::<f64>() {
        return Ok(Gain::Scalar(k));
    }
    // A 3-vector (diagonal) or a 3×3 matrix.
    let nested = obj
        .try_iter()
        .ok()
        .and_then(|mut it| it.next())
        .and_then(|first| first.ok())
        .map(|first| first.extract::<f64>().is_err())
        .unwrap_or(false);
    if nested || obj.cast::<PyArray2<f64>>().is_ok() {
        Ok(Gain::Matrix(mat3(obj, name)?))
    } else {
        Ok(Gain::Diagonal(vec3(obj, name)?))
    }
}

/// A component declaration (see the static constructors): springs, dampers, inertances.
/// Sign convention: F resists +z; the generalized force is −JᵀF.
#[pyclass(module = "vmgrasp._core", name = "Component", frozen)]
#[derive(Clone)]
pub struct PyComponent {
    inner: vm_core::Component,
}

fn comp(inner: vm_core::Component) -> PyComponent {
    PyComponent { inner }
}

#[pymethods]
impl PyComponent {
    /// F = K z, E = ½ zᵀKz; `stiffness` (N/m or N·m/rad): number, diagonal (3) or 3×3.
    #[staticmethod]
    fn linear_spring(coord: &str, stiffness: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(comp(vm_core::Component::linear_spring(coord, gain_arg(stiffness, "stiffness")?)))
    }

    /// Force-saturating spring: F = kβ tanh(‖z‖/β) ẑ; k (N/m), width β (m).
    #[staticmethod]
    fn tanh_spring(coord: &str, stiffness: f64, width: f64) -> Self {
        comp(vm_core::Component::tanh_spring(coord, stiffness, width))
    }

    /// Gaussian spring from its peak force (N, negative repels) and width σ (m).
    #[staticmethod]
    fn gaussian_spring(coord: &str, max_force: f64, width: f64) -> Self {
        comp(vm_core::Component::gaussian_spring(coord, max_force, width))
    }

    /// One-sided spring F = k·max(z, 0) (k·min(z, 0) when `flipped`); k (N/m).
    #[staticmethod]
    #[pyo3(signature = (coord, stiffness, flipped = false))]
    fn relu_spring(coord: &str, stiffness: f64, flipped: bool) -> Self {
        comp(vm_core::Component::relu_spring(coord, stiffness, flipped))
    }

    /// F = m g: cancels a point mass's weight; `mass` (kg).
    #[staticmethod]
    fn gravity_compensator(coord: &str, mass: f64) -> Self {
        comp(vm_core::Component::gravity_compensator(coord, mass))
    }

    /// F = C ż; `damping` (N·s/m or N·m·s/rad): number, diagonal (3) or 3×3.
    #[staticmethod]
    fn linear_damper(coord: &str, damping: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(comp(vm_core::Component::linear_damper(coord, gain_arg(damping, "damping")?)))
    }

    /// Smooth Coulomb friction: F = F_max tanh(‖ż‖/β) ż/‖ż‖; F_max (N), β (m/s).
    #[staticmethod]
    fn tanh_damper(coord: &str, max_force: f64, width: f64) -> Self {
        comp(vm_core::Component::tanh_damper(coord, max_force, width))
    }

    /// Position-gated damper c·s(z)·ż, s ramping 0 → 1 over (lower, upper); c (N·s/m).
    #[staticmethod]
    #[pyo3(signature = (coord, damping, bounds, flipped = false, diodic = false))]
    fn rectified_damper(coord: &str, damping: f64, bounds: (f64, f64), flipped: bool, diodic: bool) -> Self {
        comp(vm_core::Component::rectified_damper(coord, damping, bounds, flipped, diodic))
    }

    /// F = C exp(−α‖z‖) ż; C (N·s/m) number, diagonal or 3×3; decay α (1/m).
    #[staticmethod]
    fn exponential_damper(coord: &str, damping: &Bound<'_, PyAny>, decay: f64) -> PyResult<Self> {
        Ok(comp(vm_core::Component::exponential_damper(
            coord,
            gain_arg(damping, "damping")?,
            decay,
        )))
    }

    /// A point mass (kg) on a 3-D coordinate (feels gravity).
    #[staticmethod]
    fn point_mass(coord: &str, mass: f64) -> Self {
        comp(vm_core::Component::point_mass(coord, mass))
    }

    /// Rotational inertia (3×3, kg·m², frame axes) on a frame angular-velocity coordinate.
    #[staticmethod]
    fn inertia(coord: &str, inertia: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(comp(vm_core::Component::inertia(coord, mat3(inertia, "inertia")?)))
    }

    /// A weightless inertance (kg): M += m JᵀJ, no gravity.
    #[staticmethod]
    fn linear_inerter(coord: &str, inertance: f64) -> Self {
        comp(vm_core::Component::linear_inerter(coord, inertance))
    }

    /// The coordinate it acts on.
    #[getter]
    fn coord(&self) -> &str {
        self.inner.coord()
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

// ---------------------------------------------------------------------------------------------
// Builders: Mechanism and System.

/// A tree mechanism under construction: frames, joints (insertion order = q order),
/// coordinates and components, all by name. Nothing is checked until `System.compile`.
#[pyclass(module = "vmgrasp._core", name = "Mechanism")]
#[derive(Clone)]
pub struct PyMechanism {
    inner: vm_core::Mechanism,
}

#[pymethods]
impl PyMechanism {
    /// An empty mechanism whose root frame is `root_frame` (at rest at the world origin).
    #[new]
    #[pyo3(signature = (name, root_frame = "world"))]
    fn new(name: &str, root_frame: &str) -> Self {
        PyMechanism {
            inner: vm_core::Mechanism::new(name, root_frame),
        }
    }

    /// Adds a frame; returns the mechanism.
    fn add_frame<'py>(mut slf: PyRefMut<'py, Self>, name: &str) -> PyRefMut<'py, Self> {
        slf.inner.add_frame(name);
        slf
    }

    /// Adds a joint (its child frame must have been added); returns the mechanism.
    fn add_joint<'py>(mut slf: PyRefMut<'py, Self>, name: &str, joint: &PyJoint) -> PyRefMut<'py, Self> {
        slf.inner.add_joint(name, joint.inner.clone());
        slf
    }

    /// Adds a coordinate; returns the mechanism.
    fn add_coordinate<'py>(mut slf: PyRefMut<'py, Self>, name: &str, coordinate: &PyCoordinate) -> PyRefMut<'py, Self> {
        slf.inner.add_coordinate(name, coordinate.inner.clone());
        slf
    }

    /// Adds a component; returns the mechanism.
    fn add_component<'py>(mut slf: PyRefMut<'py, Self>, name: &str, component: &PyComponent) -> PyRefMut<'py, Self> {
        slf.inner.add_component(name, component.inner.clone());
        slf
    }

    /// One-sided springs of `stiffness` outside `bounds` = (lower, upper) on the 1-D
    /// coordinate `coord` (VMRobotControl's names); returns the mechanism.
    fn add_deadzone_springs<'py>(mut slf: PyRefMut<'py, Self>, stiffness: f64, bounds: (f64, f64), coord: &str) -> PyRefMut<'py, Self> {
        slf.inner.add_deadzone_springs(stiffness, bounds, coord);
        slf
    }

    /// A gravity compensator for every point mass present now; returns the mechanism.
    fn add_gravity_compensation(mut slf: PyRefMut<'_, Self>) -> PyRefMut<'_, Self> {
        slf.inner.add_gravity_compensation();
        slf
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// The name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// The root frame.
    #[getter]
    fn root_frame(&self) -> &str {
        self.inner.root_frame()
    }

    /// Frame names (root first).
    #[getter]
    fn frames(&self) -> Vec<String> {
        self.inner.frames().map(str::to_owned).collect()
    }

    /// Joint names in q order.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.inner.joints().map(|(n, _)| n.to_owned()).collect()
    }

    /// The joint called `name`.
    fn joint(&self, name: &str) -> PyResult<PyJoint> {
        self.inner
            .joint(name)
            .map(|j| PyJoint { inner: j.clone() })
            .ok_or_else(|| ModelError::new_err(format!("mechanism '{}': unknown joint '{name}'", self.inner.name())))
    }

    /// Coordinate names.
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.inner.coordinates().map(|(n, _)| n.to_owned()).collect()
    }

    /// Component names.
    #[getter]
    fn components(&self) -> Vec<String> {
        self.inner.components().map(|(n, _)| n.to_owned()).collect()
    }

    /// Degrees of freedom declared so far.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// {joint: (lower, upper)} of every joint with limits (rad or m).
    fn joint_limits(&self) -> Vec<(String, (f64, f64))> {
        self.inner.joint_limits().map(|(n, l)| (n.to_owned(), (l.lower, l.upper))).collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Mechanism('{}', {} frames, {} dof, {} coordinates, {} components)",
            self.inner.name(),
            self.inner.frames().count(),
            self.inner.dof(),
            self.inner.coordinates().count(),
            self.inner.components().count()
        )
    }
}

/// Reads a URDF file into a Mechanism (links → frames, inertials → `<link>_mass_coord` /
/// `<link>_mass` point masses and `<link>_inertia_coord` / `<link>_inertia`, limits kept).
#[pyfunction]
fn read_urdf(path: PathBuf) -> PyResult<PyMechanism> {
    let robot = vm_core::read_urdf_file(&path, &vm_core::PackageDirs::default()).map_err(core_err)?;
    Ok(PyMechanism { inner: robot.mechanism })
}

/// A robot (measured) + a virtual mechanism (integrated) + system-level coordinates and
/// components (springs and dampers) between them. The mechanisms are copied in.
#[pyclass(module = "vmgrasp._core", name = "System")]
#[derive(Clone)]
pub struct PySystem {
    inner: vm_core::System,
}

fn integrator_arg(name: &str) -> PyResult<vm_core::Integrator> {
    Ok(match name {
        "explicit-euler" => vm_core::Integrator::ExplicitEuler,
        "semi-implicit-euler" => vm_core::Integrator::SemiImplicitEuler,
        "rk4" => vm_core::Integrator::Rk4,
        other => {
            return Err(PyValueError::new_err(format!(
                "integrator: expected 'explicit-euler', 'semi-implicit-euler' or 'rk4', got '{other}'"
            )))
        }
    })
}

#[pymethods]
impl PySystem {
    /// A system with gravity (0, 0, −9.81) m/s².
    #[new]
    fn new(name: &str, robot: &PyMechanism, virtual_mechanism: &PyMechanism) -> Self {
        PySystem {
            inner: vm_core::System::new(name, robot.inner.clone(), virtual_mechanism.inner.clone()),
        }
    }

    /// A system of a virtual mechanism alone (empty robot): for simulation.
    #[staticmethod]
    fn virtual_only(name: &str, virtual_mechanism: &PyMechanism) -> Self {
        PySystem {
            inner: vm_core::System::virtual_only(name, virtual_mechanism.inner.clone()),
        }
    }

    /// Sets gravity (3, m/s²); returns the system.
    fn set_gravity<'py>(mut slf: PyRefMut<'py, Self>, gravity: &Bound<'py, PyAny>) -> PyResult<PyRefMut<'py, Self>> {
        let g = vec3(gravity, "gravity")?;
        slf.inner.set_gravity(g);
        Ok(slf)
    }

    /// Adds a system-level coordinate; returns the system.
    fn add_coordinate<'py>(mut slf: PyRefMut<'py, Self>, name: &str, coordinate: &PyCoordinate) -> PyRefMut<'py, Self> {
        slf.inner.add_coordinate(name, coordinate.inner.clone());
        slf
    }

    /// Adds a system-level component (a spring or damper); returns the system.
    fn add_component<'py>(mut slf: PyRefMut<'py, Self>, name: &str, component: &PyComponent) -> PyRefMut<'py, Self> {
        slf.inner.add_component(name, component.inner.clone());
        slf
    }

    /// System-level deadzone springs (see Mechanism.add_deadzone_springs); returns the system.
    fn add_deadzone_springs<'py>(mut slf: PyRefMut<'py, Self>, stiffness: f64, bounds: (f64, f64), coord: &str) -> PyRefMut<'py, Self> {
        slf.inner.add_deadzone_springs(stiffness, bounds, coord);
        slf
    }

    /// A copy of the robot mechanism (edit it and build a new System to change it).
    #[getter]
    fn robot(&self) -> PyMechanism {
        PyMechanism {
            inner: self.inner.robot().clone(),
        }
    }

    /// A copy of the virtual mechanism.
    #[getter]
    fn virtual_mechanism(&self) -> PyMechanism {
        PyMechanism {
            inner: self.inner.virtual_mechanism().clone(),
        }
    }

    /// The name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Compiles into a Model. `integrator`: "semi-implicit-euler" (default), "explicit-euler"
    /// or "rk4"; `dt` sub-step (s); `substeps` per control_step; `solver` "sparse" or "dense".
    /// Raises ModelError naming the first problem.
    #[pyo3(signature = (integrator = "semi-implicit-euler", dt = 0.0008, substeps = 10, solver = "sparse"))]
    fn compile(&self, integrator: &str, dt: f64, substeps: usize, solver: &str) -> PyResult<PyModel> {
        let solver = match solver {
            "sparse" => vm_core::MassSolver::Sparse,
            "dense" => vm_core::MassSolver::Dense,
            other => {
                return Err(PyValueError::new_err(format!(
                    "solver: expected 'sparse' or 'dense', got '{other}'"
                )))
            }
        };
        let settings = vm_core::Settings {
            integrator: integrator_arg(integrator)?,
            dt,
            substeps,
            solver,
        };
        Ok(PyModel {
            inner: self.inner.compile_with(settings).map_err(core_err)?,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Compiled model and workspace.

/// An immutable compiled system. Create its workspace with `Data(model)`.
#[pyclass(module = "vmgrasp._core", name = "Model", frozen)]
pub struct PyModel {
    inner: vm_core::Model,
}

impl PyModel {
    fn frame(&self, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
        if let Ok(i) = frame.extract::<usize>() {
            return if i < self.inner.n_frames() {
                Ok(i)
            } else {
                Err(PyIndexError::new_err(format!(
                    "frame index {i} out of range ({} frames)",
                    self.inner.n_frames()
                )))
            };
        }
        let name: &str = frame.extract().map_err(|_| match frame.extract::<i64>() {
            Ok(i) => PyIndexError::new_err(format!("frame index {i} out of range")),
            Err(_) => PyTypeError::new_err("frame: expected a name (str) or an index (int)"),
        })?;
        self.inner.frame_id(name).map_err(core_err)
    }

    fn coordinate(&self, c: &Bound<'_, PyAny>) -> PyResult<usize> {
        if let Ok(i) = c.extract::<usize>() {
            return if i < self.inner.n_coordinates() {
                Ok(i)
            } else {
                Err(PyIndexError::new_err(format!(
                    "coordinate index {i} out of range ({} coordinates)",
                    self.inner.n_coordinates()
                )))
            };
        }
        let name: &str = c.extract().map_err(|_| match c.extract::<i64>() {
            Ok(i) => PyIndexError::new_err(format!("coordinate index {i} out of range")),
            Err(_) => PyTypeError::new_err("coordinate: expected a name (str) or an index (int)"),
        })?;
        self.inner.coordinate_id(name).map_err(core_err)
    }

    fn n_dof(&self) -> usize {
        self.inner.n_robot_dof() + self.inner.n_virtual_dof()
    }
}

#[pymethods]
impl PyModel {
    /// The system's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }
    /// Robot (measured) degrees of freedom: q[:n_robot_dof].
    #[getter]
    fn n_robot_dof(&self) -> usize {
        self.inner.n_robot_dof()
    }
    /// Virtual (integrated) degrees of freedom: q[n_robot_dof:].
    #[getter]
    fn n_virtual_dof(&self) -> usize {
        self.inner.n_virtual_dof()
    }
    /// All degrees of freedom (len(q)).
    #[getter(n_dof)]
    fn py_n_dof(&self) -> usize {
        self.n_dof()
    }
    /// Frames of both mechanisms.
    #[getter]
    fn n_frames(&self) -> usize {
        self.inner.n_frames()
    }
    /// Coordinates.
    #[getter]
    fn n_coordinates(&self) -> usize {
        self.inner.n_coordinates()
    }
    /// Components (including the robot's, which are not evaluated).
    #[getter]
    fn n_components(&self) -> usize {
        self.inner.n_components()
    }
    /// Gravity (3, m/s²).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.gravity().as_slice())
    }
    /// {"integrator", "dt" (s), "substeps", "solver"}.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.settings();
        let d = PyDict::new(py);
        d.set_item(
            "integrator",
            match s.integrator {
                vm_core::Integrator::ExplicitEuler => "explicit-euler",
                vm_core::Integrator::SemiImplicitEuler => "semi-implicit-euler",
                vm_core::Integrator::Rk4 => "rk4",
            },
        )?;
        d.set_item("dt", s.dt)?;
        d.set_item("substeps", s.substeps)?;
        d.set_item(
            "solver",
            match s.solver {
                vm_core::MassSolver::Sparse => "sparse",
                vm_core::MassSolver::Dense => "dense",
            },
        )?;
        Ok(d)
    }
    /// Full frame names in index order (".robot.x", ".virtual_mechanism.x").
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.inner.frame_names().map(str::to_owned).collect()
    }
    /// Full joint names of the dofs in q order.
    #[getter]
    fn dof_names(&self) -> Vec<String> {
        self.inner.dof_names().map(str::to_owned).collect()
    }
    /// Index of a frame (a bare name not found is looked up in the virtual mechanism).
    fn frame_id(&self, name: &str) -> PyResult<usize> {
        self.inner.frame_id(name).map_err(core_err)
    }
    /// Index in q of a joint's dof.
    fn dof_id(&self, joint: &str) -> PyResult<usize> {
        self.inner.dof_id(joint).map_err(core_err)
    }
    /// Index of a coordinate.
    fn coordinate_id(&self, name: &str) -> PyResult<usize> {
        self.inner.coordinate_id(name).map_err(core_err)
    }
    /// Index of a component.
    fn component_id(&self, name: &str) -> PyResult<usize> {
        self.inner.component_id(name).map_err(core_err)
    }
    /// (full name, length) of a coordinate.
    fn coordinate_info(&self, coordinate: &Bound<'_, PyAny>) -> PyResult<(String, usize)> {
        let id = self.coordinate(coordinate)?;
        let (n, l) = self.inner.coordinate_info(id);
        Ok((n.to_owned(), l))
    }
    /// (lower, upper) limits of a joint (rad or m), or None.
    fn joint_limits(&self, joint: &str) -> Option<(f64, f64)> {
        self.inner.joint_limits(joint).map(|l| (l.lower, l.upper))
    }
    /// The q indices that move a frame (the nonzero columns of its Jacobian).
    fn frame_support(&self, frame: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
        let f = self.frame(frame)?;
        Ok(self.inner.frame_support(f).to_vec())
    }
    fn __repr__(&self) -> String {
        format!(
            "Model('{}', {} robot dof, {} virtual dof, {} coordinates, {} components)",
            self.inner.name(),
            self.inner.n_robot_dof(),
            self.inner.n_virtual_dof(),
            self.inner.n_coordinates(),
            self.inner.n_components()
        )
    }
}

/// The workspace of a Model (state q, q̇, t and every buffer), at q = 0, q̇ = 0, t = 0.
#[pyclass(module = "vmgrasp._core", name = "Data")]
pub struct PyData {
    inner: vm_core::Data,
    model: Py<PyModel>,
}

impl PyData {
    fn check(&self, model: &Bound<'_, PyModel>) -> PyResult<()> {
        if self.model.as_ptr() == model.as_ptr() {
            Ok(())
        } else {
            Err(ModelError::new_err(format!(
                "this Data belongs to model '{}', not '{}'",
                self.model.get().inner.name(),
                model.get().inner.name()
            )))
        }
    }
}

/// (6, n) world-aligned Jacobian of a point fixed in a frame: rows 0–2 linear (m/s per unit
/// q̇), rows 3–5 angular (rad/s per unit q̇) — Pinocchio's LOCAL_WORLD_ALIGNED layout.
fn write_frame_jacobian(model: &vm_core::Model, data: &vm_core::Data, frame: usize, point: &Vec3, out: &mut [f64]) {
    let n = model.n_robot_dof() + model.n_virtual_dof();
    out[..6 * n].fill(0.0);
    let (r, p) = data.frame_pose(frame);
    let x = p + r * point;
    for &d in model.frame_support(frame) {
        let (ang, lin) = data.dof_motion(d);
        let v = ang.cross(&x) + lin;
        for k in 0..3 {
            out[k * n + d] = v[k];
            out[(3 + k) * n + d] = ang[k];
        }
    }
}

/// Two Python objects returned together.
type Pair<'py, A, B> = (Bound<'py, A>, Bound<'py, B>);

fn mat3_rows(m: &Mat3) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

#[pymethods]
impl PyData {
    /// The workspace of `model`.
    #[new]
    fn new(model: Bound<'_, PyModel>) -> Self {
        PyData {
            inner: vm_core::Data::new(&model.get().inner),
            model: model.unbind(),
        }
    }

    /// The model this workspace belongs to.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// Simulation time (s).
    #[getter]
    fn get_time(&self) -> f64 {
        self.inner.time()
    }
    #[setter]
    fn set_time(&mut self, t: f64) -> PyResult<()> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("time is not finite ({t})")));
        }
        self.inner.set_time(t);
        Ok(())
    }

    /// Positions of all dofs (robot, then virtual; rad or m), a copy. Assign an array of
    /// n_dof values to set it (then run a kinematics function).
    #[getter]
    fn get_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.q())
    }
    #[setter]
    fn set_q(&mut self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.inner.q().len();
        let inner = &mut self.inner;
        with_f64s(q, "q", Some(n), true, |v| {
            inner.q_mut().copy_from_slice(v);
            Ok(())
        })
    }

    /// Velocities of all dofs (rad/s or m/s), a copy; assignable like q.
    #[getter]
    fn get_qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.qd())
    }
    #[setter]
    fn set_qd(&mut self, qd: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.inner.qd().len();
        let inner = &mut self.inner;
        with_f64s(qd, "qd", Some(n), true, |v| {
            inner.qd_mut().copy_from_slice(v);
            Ok(())
        })
    }

    /// Accelerations of the virtual dofs from the last dynamics evaluation (rad/s² or m/s²).
    #[getter]
    fn qdd_virtual<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.qdd_virtual())
    }

    /// Generalized forces −ΣJᵀF on all dofs from the last evaluation (N·m or N).
    #[getter]
    fn generalized_forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.generalized_forces())
    }

    /// {"kinetic", "potential", "total" (J), "dissipated_power" (W)} from the last dynamics
    /// evaluation (controller side only).
    #[getter]
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        energy_dict(py, self.inner.energy())
    }

    /// World pose of a frame (name or index): (rotation (3, 3), origin (3,) m), from the last
    /// forward kinematics.
    fn frame_pose<'py>(&self, py: Python<'py>, frame: &Bound<'py, PyAny>) -> PyResult<Pair<'py, PyArray2<f64>, PyArray1<f64>>> {
        let f = self.model.get().frame(frame)?;
        let (r, p) = self.inner.frame_pose(f);
        let rows = mat3_rows(&r).iter().map(|r| r.to_vec()).collect::<Vec<_>>();
        Ok((PyArray2::from_vec2(py, &rows).expect("3×3"), PyArray1::from_slice(py, p.as_slice())))
    }

    /// World position of a frame's origin (3, m).
    fn frame_position<'py>(&self, py: Python<'py>, frame: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = self.model.get().frame(frame)?;
        Ok(PyArray1::from_slice(py, self.inner.frame_pose(f).1.as_slice()))
    }

    /// World twist of a frame at its origin: (ω (3, rad/s), v (3, m/s)).
    fn frame_twist<'py>(&self, py: Python<'py>, frame: &Bound<'py, PyAny>) -> PyResult<Pair<'py, PyArray1<f64>, PyArray1<f64>>> {
        let f = self.model.get().frame(frame)?;
        let (w, v) = self.inner.frame_twist(f);
        Ok((PyArray1::from_slice(py, w.as_slice()), PyArray1::from_slice(py, v.as_slice())))
    }

    /// The (6, n_dof) world-aligned Jacobian of a frame (name or index) at its origin, or at
    /// `point` (3, m, frame coordinates): rows 0–2 linear velocity (m/s per unit q̇), rows 3–5
    /// angular velocity (rad/s per unit q̇), as Pinocchio's LOCAL_WORLD_ALIGNED. From the last
    /// forward kinematics.
    #[pyo3(signature = (frame, point = None))]
    fn frame_jacobian<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
        point: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.model.get().inner;
        let f = self.model.get().frame(frame)?;
        let p = match point {
            Some(p) => vec3(p, "point")?,
            None => Vec3::zeros(),
        };
        let n = self.model.get().n_dof();
        let mut out = vec![0.0; 6 * n];
        write_frame_jacobian(model, &self.inner, f, &p, &mut out);
        Ok(PyArray1::from_vec(py, out).reshape([6, n])?.into_any())
    }

    /// Frame Jacobians of several frames at once: (k, 6, n_dof), as frame_jacobian.
    fn frame_jacobians<'py>(&self, py: Python<'py>, frames: Vec<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let m = self.model.get();
        let ids = frames.iter().map(|f| m.frame(f)).collect::<PyResult<Vec<_>>>()?;
        let n = m.n_dof();
        let mut out = vec![0.0; ids.len() * 6 * n];
        for (k, &f) in ids.iter().enumerate() {
            write_frame_jacobian(&m.inner, &self.inner, f, &Vec3::zeros(), &mut out[k * 6 * n..]);
        }
        PyArray1::from_vec(py, out).reshape([ids.len(), 6, n])
    }

    /// Value z of a coordinate (name or index), from the last evaluation that covered it
    /// (`update_all` evaluates every coordinate).
    fn coordinate_value<'py>(&self, py: Python<'py>, coordinate: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = self.model.get();
        let id = m.coordinate(coordinate)?;
        Ok(PyArray1::from_slice(py, self.inner.coordinate_value(&m.inner, id)))
    }

    /// Velocity ż of a coordinate.
    fn coordinate_velocity<'py>(&self, py: Python<'py>, coordinate: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = self.model.get();
        let id = m.coordinate(coordinate)?;
        Ok(PyArray1::from_slice(py, self.inner.coordinate_velocity(&m.inner, id)))
    }

    /// The dense (len, n_dof) Jacobian of a coordinate (ż = J q̇), valid after `update_all`.
    fn coordinate_jacobian<'py>(&self, py: Python<'py>, coordinate: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.model.get();
        let id = m.coordinate(coordinate)?;
        let (_, len) = m.inner.coordinate_info(id);
        let cols = m.inner.coordinate_pattern(id);
        let block = self.inner.coordinate_jacobian(&m.inner, id);
        let n = m.n_dof();
        let mut out = vec![0.0; len * n];
        for r in 0..len {
            for (k, &c) in cols.iter().enumerate() {
                out[r * n + c] = block[r * cols.len() + k];
            }
        }
        Ok(PyArray1::from_vec(py, out).reshape([len, n])?.into_any())
    }

    /// Sets a constant coordinate (a number or a vector of its length).
    fn set_constant(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let h = self.model.get().inner.constant_handle(name).map_err(core_err)?;
        let values = if let Ok(v) = value.extract::<f64>() {
            vec![v]
        } else {
            f64s(value, "value", None)?
        };
        self.inner.set_constant(h, &values).map_err(core_err)
    }

    /// The current value of a constant coordinate.
    fn constant<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let h = self.model.get().inner.constant_handle(name).map_err(core_err)?;
        Ok(PyArray1::from_slice(py, self.inner.constant(h)))
    }

    /// Sets a component's stiffness or damping (number, diagonal (3) or 3×3).
    fn set_gain(&mut self, component: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let h = self.model.get().inner.gain_handle(component).map_err(core_err)?;
        let g = gain_arg(value, "value")?;
        self.inner.set_gain(h, g).map_err(core_err)
    }
}

// ---------------------------------------------------------------------------------------------
// Algorithms, as vm-core's free functions of (model, data).

/// Frame poses, twists, velocity-product accelerations and dof motion axes from q, q̇.
#[pyfunction]
fn forward_kinematics(model: &Bound<'_, PyModel>, data: &mut PyData) -> PyResult<()> {
    data.check(model)?;
    vm_core::forward_kinematics(&model.get().inner, &mut data.inner);
    Ok(())
}

/// Kinematics plus every coordinate with its Jacobian (for inspection).
#[pyfunction]
fn update_all(model: &Bound<'_, PyModel>, data: &mut PyData) -> PyResult<()> {
    data.check(model)?;
    vm_core::update_all(&model.get().inner, &mut data.inner);
    Ok(())
}

/// Kinematics, coordinates, forces, mass matrix and virtual accelerations at the current state.
#[pyfunction]
fn forward_dynamics(model: &Bound<'_, PyModel>, data: &mut PyData) -> PyResult<()> {
    data.check(model)?;
    vm_core::forward_dynamics(&model.get().inner, &mut data.inner).map_err(core_err)
}

/// Advances the virtual mechanism by `n` sub-steps of the model's dt (robot held).
#[pyfunction]
#[pyo3(signature = (model, data, n = 1))]
fn step(py: Python<'_>, model: &Bound<'_, PyModel>, data: &mut PyData, n: usize) -> PyResult<()> {
    data.check(model)?;
    let m = &model.get().inner;
    let d = &mut data.inner;
    py.detach(|| {
        for _ in 0..n {
            vm_core::step(m, d)?;
        }
        Ok(())
    })
    .map_err(core_err)
}

/// Sets the measured robot state (n_robot_dof values each, finite).
#[pyfunction]
fn set_robot_state(model: &Bound<'_, PyModel>, data: &mut PyData, q_robot: &Bound<'_, PyAny>, qd_robot: &Bound<'_, PyAny>) -> PyResult<()> {
    data.check(model)?;
    let m = &model.get().inner;
    let nr = m.n_robot_dof();
    let q = f64s(q_robot, "q_robot", Some(nr))?;
    let qd = f64s(qd_robot, "qd_robot", Some(nr))?;
    vm_core::set_robot_state(m, &mut data.inner, &q, &qd).map_err(core_err)
}

/// One control tick at time t (s): sets the measured robot state, runs `substeps` sub-steps,
/// and returns the generalized forces on the robot dofs (n_robot_dof, N·m or N).
#[pyfunction]
fn control_step<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    data: &mut PyData,
    t: f64,
    q_robot: &Bound<'py, PyAny>,
    qd_robot: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    data.check(model)?;
    if !t.is_finite() {
        return Err(PyValueError::new_err(format!("t is not finite ({t})")));
    }
    let m = &model.get().inner;
    let nr = m.n_robot_dof();
    let q = f64s(q_robot, "q_robot", Some(nr))?;
    let qd = f64s(qd_robot, "qd_robot", Some(nr))?;
    let tau = vm_core::control_step(m, &mut data.inner, t, &q, &qd).map_err(core_err)?;
    Ok(PyArray1::from_slice(py, tau))
}

/// The virtual mass matrix at the current state, dense (n_virtual_dof, n_virtual_dof).
#[pyfunction]
fn mass_matrix<'py>(py: Python<'py>, model: &Bound<'py, PyModel>, data: &mut PyData) -> PyResult<Bound<'py, PyAny>> {
    data.check(model)?;
    let m = &model.get().inner;
    vm_core::update_all(m, &mut data.inner);
    vm_core::mass_matrix(m, &mut data.inner);
    let nv = m.n_virtual_dof();
    let mut out = vec![0.0; nv * nv];
    vm_core::dense_mass_matrix(m, &data.inner, &mut out);
    Ok(PyArray1::from_vec(py, out).reshape([nv, nv])?.into_any())
}

/// ".robot.<name>": a robot item from system level.
#[pyfunction]
fn robot(name: &str) -> String {
    vm_core::robot(name)
}

/// ".virtual_mechanism.<name>": a virtual-mechanism item from system level.
#[pyfunction]
fn virtual_mechanism(name: &str) -> String {
    vm_core::virtual_mechanism(name)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyJoint>()?;
    m.add_class::<PyShape>()?;
    m.add_class::<PyCoordinate>()?;
    m.add_class::<PyComponent>()?;
    m.add_class::<PyMechanism>()?;
    m.add_class::<PySystem>()?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyData>()?;
    m.add_function(wrap_pyfunction!(read_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(forward_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(update_all, m)?)?;
    m.add_function(wrap_pyfunction!(forward_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(step, m)?)?;
    m.add_function(wrap_pyfunction!(set_robot_state, m)?)?;
    m.add_function(wrap_pyfunction!(control_step, m)?)?;
    m.add_function(wrap_pyfunction!(mass_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(robot, m)?)?;
    m.add_function(wrap_pyfunction!(virtual_mechanism, m)?)?;
    m.add("ROBOT_PREFIX", vm_core::ROBOT_PREFIX)?;
    m.add("VIRTUAL_PREFIX", vm_core::VIRTUAL_PREFIX)?;
    Ok(())
}

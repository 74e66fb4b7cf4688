//! Profiles, controllers and the free-motion simulation (vm-grasp).

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vm_grasp::profile::ObjectPlacement;
use vm_grasp::{Commands, ObjectSpec, JOINT_NAMES, N_ACTUATORS, N_JOINTS};

use crate::{grasp_err, with_f64s, ObjectError};

/// A loaded, validated grasp profile (`configs/<strategy>_<grasp>.toml`).
#[pyclass(module = "vmgrasp._core", name = "Profile", frozen)]
#[derive(Clone)]
pub struct PyProfile {
    pub(crate) inner: vm_grasp::Profile,
}

fn placement(spec: &str) -> PyResult<ObjectPlacement> {
    ObjectPlacement::parse(spec).map_err(grasp_err)
}

fn object_dict<'py>(py: Python<'py>, spec: &ObjectSpec, position: Option<[f64; 3]>, rpy: Option<[f64; 3]>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", spec.kind())?;
    match *spec {
        ObjectSpec::Cylinder { radius, half_length } => {
            d.set_item("radius", radius)?;
            d.set_item("half_length", half_length)?;
        }
        ObjectSpec::Sphere { radius } => d.set_item("radius", radius)?,
        ObjectSpec::Box { half_extents } => d.set_item("half_extents", half_extents.to_vec())?,
    }
    d.set_item("position", position.map(|p| p.to_vec()))?;
    d.set_item("rpy", rpy.map(|p| p.to_vec()))?;
    Ok(d)
}

/// Resolves `profile` (a Profile, or a path) to a profile.
fn profile_arg(profile: &Bound<'_, PyAny>) -> PyResult<vm_grasp::Profile> {
    if let Ok(p) = profile.cast::<PyProfile>() {
        return Ok(p.get().inner.clone());
    }
    let path: PathBuf = profile
        .extract()
        .map_err(|_| PyTypeError::new_err("profile: expected a vmgrasp.Profile or a path (str or os.PathLike)"))?;
    vm_grasp::Profile::load(&path).map_err(grasp_err)
}

/// `--object` for a profile, as `hand-daemon sim` applies it (with its hint).
fn with_object(profile: &vm_grasp::Profile, spec: &str) -> PyResult<vm_grasp::Profile> {
    let placement = placement(spec)?;
    profile.with_object(placement).map_err(|e| match e {
        vm_grasp::GraspError::Object { message } => ObjectError::new_err(format!(
            "object does not fit {}: {message} (pass auto=True to pick the grasp from the object)",
            profile.path.display()
        )),
        other => grasp_err(other),
    })
}

/// The profile after `object` / `auto`, in `hand-daemon sim`'s order.
fn resolve(profile: vm_grasp::Profile, object: Option<&str>, auto: bool) -> PyResult<vm_grasp::Profile> {
    if auto {
        let placement = object.map(placement).transpose()?;
        profile.auto_grasp(placement).map_err(grasp_err)
    } else if let Some(spec) = object {
        with_object(&profile, spec)
    } else {
        Ok(profile)
    }
}

#[pymethods]
impl PyProfile {
    /// Reads and validates a profile file. Raises ProfileError naming the file and the key.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(PyProfile {
            inner: vm_grasp::Profile::load(&path).map_err(grasp_err)?,
        })
    }

    /// Parses and validates profile text; `name` stands for the file in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn parse(text: &str, name: &str) -> PyResult<Self> {
        Ok(PyProfile {
            inner: vm_grasp::Profile::parse(text, name).map_err(grasp_err)?,
        })
    }

    /// Validates a profile file without keeping it: returns None or raises ProfileError.
    #[staticmethod]
    fn validate(path: PathBuf) -> PyResult<()> {
        vm_grasp::Profile::load(&path).map_err(grasp_err)?;
        Ok(())
    }

    /// The file it came from.
    #[getter]
    fn path(&self) -> String {
        self.inner.path.display().to_string()
    }

    /// "hand-centric", "object-centric" or "feedback".
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.kind.strategy.as_str()
    }

    /// "medium-wrap", "power-sphere" or "lateral-pinch".
    #[getter]
    fn grasp(&self) -> &'static str {
        self.inner.kind.grasp.as_str()
    }

    /// E.g. "object-centric medium-wrap".
    #[getter]
    fn controller_kind(&self) -> String {
        self.inner.kind.to_string()
    }

    /// Control tick (s).
    #[getter]
    fn tick_s(&self) -> f64 {
        self.inner.tick_s
    }

    /// Integration sub-steps per tick.
    #[getter]
    fn substeps(&self) -> usize {
        self.inner.substeps()
    }

    /// "explicit-euler", "semi-implicit-euler" or "rk4".
    #[getter]
    fn integrator(&self) -> &'static str {
        integrator_name(self.inner.integrator())
    }

    /// `[actuation] mode`: "position" (the default: joint position targets) or "effort"
    /// (actuator torques, N·m, from `Controller.efforts`).
    #[getter]
    fn actuation(&self) -> &'static str {
        self.inner.actuation().as_str()
    }

    /// The default simulation length (s): schedule end + 5 s, or 15 s object-centric.
    #[getter]
    fn natural_duration(&self) -> f64 {
        self.inner.natural_duration()
    }

    /// The object (`[object]`) as a dict (kind, sizes in m, position m, rpy rad), or None.
    #[getter]
    fn object<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .object
            .as_ref()
            .map(|s| object_dict(py, s, self.inner.object_position, self.inner.object_rpy))
            .transpose()
    }

    /// Actuators held at a fixed command: (actuator name, command (rad)) pairs.
    #[getter]
    fn disabled_actuators(&self) -> Vec<(String, f64)> {
        self.inner.config.disabled.clone()
    }

    /// The profile with its object replaced, `spec` in the `--object` syntax, e.g.
    /// "cylinder:radius=0.03,half_length=0.1,position=0/-0.05/0.33,rpy=0/0/0" (m, rad).
    fn with_object(&self, spec: &str) -> PyResult<Self> {
        Ok(PyProfile {
            inner: with_object(&self.inner, spec)?,
        })
    }

    /// The profile with the grasp picked from the object (`--auto`), optionally replacing the
    /// object first.
    #[pyo3(signature = (object = None))]
    fn auto_grasp(&self, object: Option<&str>) -> PyResult<Self> {
        Ok(PyProfile {
            inner: resolve(self.inner.clone(), object, true)?,
        })
    }

    /// Builds the profile's controller (optionally with `object` in the `--object` syntax).
    #[pyo3(signature = (object = None))]
    fn controller(&self, object: Option<&str>) -> PyResult<PyController> {
        PyController::build(&self.inner, object)
    }

    fn __repr__(&self) -> String {
        format!("Profile('{}', {})", self.inner.path.display(), self.inner.kind)
    }
}

fn integrator_name(i: vm_core::Integrator) -> &'static str {
    match i {
        vm_core::Integrator::ExplicitEuler => "explicit-euler",
        vm_core::Integrator::SemiImplicitEuler => "semi-implicit-euler",
        vm_core::Integrator::Rk4 => "rk4",
    }
}

/// A compiled grasp controller: `step(t, q_measured, qd_measured)` advances the virtual
/// mechanism by one tick and returns the 20 actuator commands.
#[pyclass(module = "vmgrasp._core", name = "Controller")]
pub struct PyController {
    inner: vm_grasp::Controller,
    tick_s: f64,
    commands: Commands,
}

impl PyController {
    fn build(profile: &vm_grasp::Profile, object: Option<&str>) -> PyResult<Self> {
        let profile = resolve(profile.clone(), object, false)?;
        let hand = profile.hand().map_err(grasp_err)?;
        let inner = profile.controller(&hand).map_err(grasp_err)?;
        let mut commands = [0.0; N_ACTUATORS];
        inner.commands(&mut commands);
        Ok(PyController {
            inner,
            tick_s: profile.tick_s,
            commands,
        })
    }
}

/// `values` written into `out` (checked: 20 float64) and returned, or a new array.
fn write_out<'py>(
    py: Python<'py>,
    out: Option<Bound<'py, PyArray1<f64>>>,
    values: &[f64; N_ACTUATORS],
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let Some(out) = out else {
        return Ok(PyArray1::from_slice(py, values));
    };
    if out.len() != N_ACTUATORS {
        return Err(PyValueError::new_err(format!(
            "out: expected {N_ACTUATORS} values, got {}",
            out.len()
        )));
    }
    let mut view = out.try_readwrite().map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
    match view.as_slice_mut() {
        Ok(s) => s.copy_from_slice(values),
        Err(_) => {
            for (o, c) in view.as_array_mut().iter_mut().zip(values) {
                *o = *c;
            }
        }
    }
    drop(view);
    Ok(out)
}

fn joints_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; N_JOINTS]> {
    with_f64s(obj, name, Some(N_JOINTS), true, |v| {
        let mut out = [0.0; N_JOINTS];
        out.copy_from_slice(v);
        Ok(out)
    })
}

#[pymethods]
impl PyController {
    /// Builds `profile`'s controller (a Profile or a path); `object` replaces the profile's
    /// object, in the `--object` syntax.
    #[new]
    #[pyo3(signature = (profile, object = None))]
    fn new(profile: &Bound<'_, PyAny>, object: Option<&str>) -> PyResult<Self> {
        Self::build(&profile_arg(profile)?, object)
    }

    /// One control tick at time `t` (s since the controller started) with the measured joint
    /// positions (rad) and velocities (rad/s; default zeros), 24 values each in
    /// `joint_names` order. Returns the 20 actuator commands (rad, `actuator_names` order) as
    /// a new float64 array, or writes them into `out` (a float64 array of 20) and returns it.
    #[pyo3(signature = (t, q_measured, qd_measured = None, out = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q_measured: &Bound<'py, PyAny>,
        qd_measured: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t is not finite ({t})")));
        }
        let q = joints_arg(q_measured, "q_measured")?;
        let qd = match qd_measured {
            Some(v) => joints_arg(v, "qd_measured")?,
            None => [0.0; N_JOINTS],
        };
        if let Some(out) = &out {
            if out.len() != N_ACTUATORS {
                return Err(PyValueError::new_err(format!(
                    "out: expected {N_ACTUATORS} values, got {}",
                    out.len()
                )));
            }
        }
        self.inner.step(t, &q, &qd).map_err(grasp_err)?;
        self.inner.commands(&mut self.commands);
        match out {
            Some(out) => {
                let mut view = out.try_readwrite().map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
                match view.as_slice_mut() {
                    Ok(s) => s.copy_from_slice(&self.commands),
                    Err(_) => {
                        for (o, c) in view.as_array_mut().iter_mut().zip(&self.commands) {
                            *o = *c;
                        }
                    }
                }
                drop(view);
                Ok(out)
            }
            None => Ok(PyArray1::from_slice(py, &self.commands)),
        }
    }

    /// Argument checks of `step` without the solve: the per-call baseline of the benchmark.
    #[pyo3(signature = (t, q_measured, qd_measured = None))]
    fn _step_args_only(&self, t: f64, q_measured: &Bound<'_, PyAny>, qd_measured: Option<&Bound<'_, PyAny>>) -> PyResult<f64> {
        let q = joints_arg(q_measured, "q_measured")?;
        let qd = match qd_measured {
            Some(v) => joints_arg(v, "qd_measured")?,
            None => [0.0; N_JOINTS],
        };
        Ok(t + q[0] + qd[0])
    }

    /// `step` that also returns the seconds spent in Rust's controller step and command
    /// mapping, for measuring the binding's per-call overhead: (commands, seconds).
    #[pyo3(signature = (t, q_measured, qd_measured = None))]
    fn _step_timed<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q_measured: &Bound<'py, PyAny>,
        qd_measured: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let q = joints_arg(q_measured, "q_measured")?;
        let qd = match qd_measured {
            Some(v) => joints_arg(v, "qd_measured")?,
            None => [0.0; N_JOINTS],
        };
        let start = std::time::Instant::now();
        self.inner.step(t, &q, &qd).map_err(grasp_err)?;
        self.inner.commands(&mut self.commands);
        let seconds = start.elapsed().as_secs_f64();
        Ok((PyArray1::from_slice(py, &self.commands), seconds))
    }

    /// "position" or "effort": what the profile's `[actuation] mode` made this controller
    /// output (`step`'s position commands always; in effort mode the torques are `efforts`).
    #[getter]
    fn actuation(&self) -> &'static str {
        self.inner.actuation().as_str()
    }

    /// The 20 actuator torque commands (N·m, `actuator_names` order) from the last `step`: the
    /// robot-side generalised forces of the robot–virtual coupling (and, with
    /// `gravity_compensation`, the fingers' weight). A J0 (J1 + J2 tendon) gets the mean of its
    /// two joints' forces (the common tendon torque of the coupling); a disabled actuator 0;
    /// every actuator 0 in position mode. Returns a new float64 array, or writes into `out` (a
    /// float64 array of 20) and returns it.
    #[pyo3(signature = (out = None))]
    fn efforts<'py>(&self, py: Python<'py>, out: Option<Bound<'py, PyArray1<f64>>>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut e = [0.0; N_ACTUATORS];
        self.inner.efforts(&mut e);
        write_out(py, out, &e)
    }

    /// Sets the gravity (3 values, m/s², in the hand's world frame) the effort mode's gravity
    /// compensation uses from the next `step` on (e.g. while the hand is being shaken).
    fn set_gravity(&mut self, gravity: &Bound<'_, PyAny>) -> PyResult<()> {
        let g = with_f64s(gravity, "gravity", Some(3), true, |v| Ok([v[0], v[1], v[2]]))?;
        self.inner.set_gravity(vm_grasp::vm_core::Vec3::from(g)).map_err(grasp_err)
    }

    /// The commands of the current virtual posture (rad, 20, `actuator_names` order).
    fn commands<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let mut c = [0.0; N_ACTUATORS];
        self.inner.commands(&mut c);
        PyArray1::from_slice(py, &c)
    }

    /// Virtual-hand joint positions (rad, 24, `joint_names` order).
    #[getter]
    fn virtual_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.virtual_posture())
    }

    /// Virtual-hand joint velocities (rad/s, 24).
    #[getter]
    fn virtual_qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.virtual_speeds())
    }

    /// Every virtual dof of the compiled system (hand, rails, contact points) (rad or m).
    #[getter]
    fn virtual_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let nr = self.inner.model().n_robot_dof();
        PyArray1::from_slice(py, &self.inner.data().q()[nr..])
    }

    /// The pre-shape the virtual hand starts at (rad, 24).
    #[getter]
    fn pre_shape<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.pre_shape())
    }

    /// Total energy of the virtual mechanism and couplings (J), at the start of the last
    /// sub-step.
    #[getter]
    fn energy(&self) -> f64 {
        self.inner.energy().total()
    }

    /// {"kinetic": J, "potential": J, "dissipated_power": W} at the start of the last sub-step.
    #[getter]
    fn energy_terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        energy_dict(py, self.inner.energy())
    }

    /// The 24 joint names (URDF order): the order of q_measured and virtual_q.
    #[getter]
    fn joint_names(&self) -> Vec<&'static str> {
        JOINT_NAMES.to_vec()
    }

    /// The 20 actuator names (Shadow driver order): the order of the commands.
    #[getter]
    fn actuator_names(&self) -> Vec<&'static str> {
        self.inner.hand().actuators().iter().map(|a| a.name).collect()
    }

    /// Actuator command ranges (rad): a (20, 2) list of (lower, upper).
    #[getter]
    fn actuator_limits(&self) -> Vec<(f64, f64)> {
        self.inner.hand().actuators().iter().map(|a| (a.lower, a.upper)).collect()
    }

    /// E.g. "object-centric medium-wrap".
    #[getter]
    fn kind(&self) -> String {
        self.inner.kind().to_string()
    }

    /// Control tick of the profile (s).
    #[getter]
    fn tick_s(&self) -> f64 {
        self.tick_s
    }

    /// Simulation time of the virtual mechanism (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.data().time()
    }

    /// Puts the virtual hand at `posture` (rad, 24), at rest.
    fn reset_to(&mut self, posture: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = joints_arg(posture, "posture")?;
        self.inner.reset_to(&p);
        Ok(())
    }

    /// The object the controller models, as a dict (kind, sizes, position m, rpy rad), or None.
    #[getter]
    fn object<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .object()
            .map(|(spec, pose)| {
                let p = pose.translation;
                let d = object_dict(py, &spec, Some([p.x, p.y, p.z]), None)?;
                let r: Vec<f64> = pose.rotation.iter().copied().collect();
                // Column-major from nalgebra: transpose to rows.
                let rows: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| r[3 * j + i]).collect()).collect();
                d.set_item("rotation", rows)?;
                Ok(d)
            })
            .transpose()
    }

    /// Replaces the modelled object while running, `spec` in the `--object` syntax; without a
    /// position the controller's placement policy places it.
    fn set_object(&mut self, spec: &str) -> PyResult<()> {
        let p = placement(spec)?;
        let pose = match (p.pose(), self.inner.object()) {
            (Some(pose), _) => pose,
            (None, Some(_)) => self.inner.object_placement(&p.spec).map_err(grasp_err)?,
            // No object model: set_object says so.
            (None, None) => vm_core::Pose::IDENTITY,
        };
        self.inner.set_object(p.spec, pose).map_err(grasp_err)
    }

    /// Smallest signed distance of a repulsed hand point to the object (m), or None.
    #[getter]
    fn min_barrier_distance(&self) -> Option<f64> {
        self.inner.min_barrier_distance()
    }

    /// Distance of every attracted hand point to the object surface (m), by name.
    fn clearances(&mut self) -> Vec<(String, f64)> {
        self.inner.clearances()
    }

    /// World position of a virtual-hand frame (m), e.g. "rh_fftip".
    fn frame_position<'py>(&mut self, py: Python<'py>, frame: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.inner.frame_position(frame).map_err(grasp_err)?;
        Ok(PyArray1::from_slice(py, p.as_slice()))
    }

    /// Value of any coordinate of the compiled system, by name.
    fn coordinate<'py>(&mut self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self.inner.coordinate(name).map_err(grasp_err)?;
        Ok(PyArray1::from_vec(py, v))
    }

    fn __repr__(&self) -> String {
        format!("Controller({})", self.inner.kind())
    }
}

pub(crate) fn energy_dict(py: Python<'_>, e: vm_core::Energy) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kinetic", e.kinetic)?;
    d.set_item("potential", e.potential)?;
    d.set_item("total", e.total())?;
    d.set_item("dissipated_power", e.dissipated_power)?;
    Ok(d)
}

/// The free-motion simulation `hand-daemon sim` runs (same Rust function, same order of
/// profile, `object`, `auto`), recording every tick. Returns (time (N,), virtual q (N, 24),
/// commands (N, 20), energy (N,), the summary as the JSON text `hand-daemon sim --json`
/// prints).
#[pyfunction]
#[pyo3(signature = (profile, object = None, duration = None, auto = false))]
#[allow(clippy::type_complexity)]
fn _simulate<'py>(
    py: Python<'py>,
    profile: &Bound<'py, PyAny>,
    object: Option<&str>,
    duration: Option<f64>,
    auto: bool,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyArray1<f64>>,
    String,
)> {
    let profile = resolve(profile_arg(profile)?, object, auto)?;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(PyValueError::new_err(format!("duration: must be finite and > 0 s, got {d}")));
        }
    }
    let (summary, time, q, commands, energy) = py
        .detach(|| -> vm_grasp::Result<_> {
            let hand = profile.hand()?;
            let (mut time, mut q, mut commands, mut energy) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let summary = vm_grasp::sim::run_observed(&profile, &hand, &vm_grasp::sim::SimOptions { duration_s: duration }, |tick| {
                time.push(tick.t);
                q.extend_from_slice(&tick.controller.virtual_posture());
                commands.extend_from_slice(tick.commands);
                energy.push(tick.controller.energy().total());
            })?;
            Ok((summary, time, q, commands, energy))
        })
        .map_err(grasp_err)?;
    let n = time.len();
    let json = serde_json::to_string(&summary).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((
        PyArray1::from_vec(py, time),
        PyArray1::from_vec(py, q).reshape([n, N_JOINTS])?.into_any(),
        PyArray1::from_vec(py, commands).reshape([n, N_ACTUATORS])?.into_any(),
        PyArray1::from_vec(py, energy),
        json,
    ))
}

/// Parses an object in the `--object` syntax into a dict (kind, sizes m, position m, rpy rad).
#[pyfunction]
fn parse_object<'py>(py: Python<'py>, spec: &str) -> PyResult<Bound<'py, PyDict>> {
    let p = placement(spec)?;
    object_dict(py, &p.spec, p.position, p.rpy)
}

/// The 24 hand joint names (URDF order).
#[pyfunction]
fn joint_names() -> Vec<&'static str> {
    JOINT_NAMES.to_vec()
}

/// The 20 actuator names (Shadow driver order).
#[pyfunction]
fn actuator_names() -> Vec<&'static str> {
    vm_grasp::hand::ACTUATOR_JOINTS.iter().map(|(a, _)| *a).collect()
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProfile>()?;
    m.add_class::<PyController>()?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(parse_object, m)?)?;
    m.add_function(wrap_pyfunction!(joint_names, m)?)?;
    m.add_function(wrap_pyfunction!(actuator_names, m)?)?;
    m.add("N_JOINTS", N_JOINTS)?;
    m.add("N_ACTUATORS", N_ACTUATORS)?;
    Ok(())
}

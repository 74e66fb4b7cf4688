//! # vm-py: the Python package `vmgrasp` (its Rust extension `vmgrasp._core`)
//!
//! pyo3 bindings of [`vm_core`] (a builder that mirrors it: mechanisms, joints, coordinates,
//! components, compile, step, forward dynamics, kinematics and frame Jacobians) and of
//! [`vm_grasp`] (profiles, the seven grasp controllers, the free-motion simulation that
//! `hand-daemon sim` runs), and `DdsHand`, the hand's side of hand-daemon's DDS interface (the
//! MuJoCo testbed's daemon in the loop). The Python sources, type stubs and tests live next to this crate in
//! `python/vmgrasp/` and `tests/`; build with maturin (`pip install ./crates/vm-py`).
//!
//! Rules of the boundary: every length, shape and dtype is checked before Rust is called, and
//! every Rust error becomes a Python exception carrying the Rust message (no panics across the
//! FFI). Units are SI (m, rad, kg, s, N, N·m, J).

use numpy::{PyArray1, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

mod builder;
mod dds;
mod grasp;

pyo3::create_exception!(
    vmgrasp,
    VmGraspError,
    PyValueError,
    "Base class of the errors of vmgrasp (a ValueError); the message is the Rust error's."
);
pyo3::create_exception!(
    vmgrasp,
    ProfileError,
    VmGraspError,
    "An invalid grasp profile: the message names the file and the dotted key."
);
pyo3::create_exception!(vmgrasp, ObjectError, VmGraspError, "An invalid object specification or placement.");
pyo3::create_exception!(vmgrasp, HandError, VmGraspError, "The hand description lacks something.");
pyo3::create_exception!(
    vmgrasp,
    ModelError,
    VmGraspError,
    "vm-core rejected something (building, compiling or running a model): names the item."
);

/// A vm-core error as a Python exception.
pub(crate) fn core_err(e: vm_core::Error) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// A vm-grasp error as a Python exception of the matching class.
pub(crate) fn grasp_err(e: vm_grasp::GraspError) -> PyErr {
    use vm_grasp::GraspError::*;
    let message = e.to_string();
    match e {
        Core(_) => ModelError::new_err(message),
        Hand { .. } => HandError::new_err(message),
        Profile { .. } => ProfileError::new_err(message),
        Object { .. } => ObjectError::new_err(message),
    }
}

/// Calls `f` with the values of a 1-D float64 array or a sequence of numbers, checking its
/// length (`len`) first. A numpy array of another dtype is a `TypeError`, another shape or
/// length a `ValueError`; non-finite values are a `ValueError` when `finite`.
pub(crate) fn with_f64s<R>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    len: Option<usize>,
    finite: bool,
    f: impl FnOnce(&[f64]) -> PyResult<R>,
) -> PyResult<R> {
    let check = |values: &[f64]| -> PyResult<()> {
        if let Some(n) = len {
            if values.len() != n {
                return Err(PyValueError::new_err(format!("{name}: expected {n} values, got {}", values.len())));
            }
        }
        if finite {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(PyValueError::new_err(format!("{name}[{i}] is not finite ({})", values[i])));
            }
        }
        Ok(())
    };
    if let Ok(array) = obj.cast::<PyArray1<f64>>() {
        let view = array.try_readonly().map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?;
        return match view.as_slice() {
            Ok(values) => {
                check(values)?;
                f(values)
            }
            Err(_) => {
                let values: Vec<f64> = view.as_array().iter().copied().collect();
                check(&values)?;
                f(&values)
            }
        };
    }
    if let Ok(array) = obj.cast::<PyUntypedArray>() {
        if array.ndim() != 1 {
            return Err(PyValueError::new_err(format!(
                "{name}: expected a 1-D array, got shape {:?}",
                array.shape()
            )));
        }
        return Err(PyTypeError::new_err(format!(
            "{name}: expected dtype float64, got {}",
            array.dtype()
        )));
    }
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(PyTypeError::new_err(format!("{name}: expected a sequence of numbers, got str")));
    }
    let values: Vec<f64> = obj.extract().map_err(|_| {
        let type_name = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
        PyTypeError::new_err(format!(
            "{name}: expected a 1-D float64 array or a sequence of numbers, got {type_name}"
        ))
    })?;
    check(&values)?;
    f(&values)
}

/// The values of a 1-D float64 array or a sequence of numbers (see [`with_f64s`]).
pub(crate) fn f64s(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    with_f64s(obj, name, len, true, |v| Ok(v.to_vec()))
}

/// A 3-vector (m, rad, ...).
pub(crate) fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<vm_core::Vec3> {
    let v = f64s(obj, name, Some(3))?;
    Ok(vm_core::Vec3::new(v[0], v[1], v[2]))
}

/// A 3×3 matrix from a (3, 3) array or nested sequences.
pub(crate) fn mat3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<vm_core::Mat3> {
    let rows: Vec<Vec<f64>> = if let Ok(array) = obj.cast::<numpy::PyArray2<f64>>() {
        let view = array.try_readonly().map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?;
        view.as_array().rows().into_iter().map(|r| r.to_vec()).collect()
    } else if let Ok(array) = obj.cast::<PyUntypedArray>() {
        if array.ndim() != 2 {
            return Err(PyValueError::new_err(format!(
                "{name}: expected a (3, 3) array, got shape {:?}",
                array.shape()
            )));
        }
        return Err(PyTypeError::new_err(format!(
            "{name}: expected dtype float64, got {}",
            array.dtype()
        )));
    } else {
        obj.extract()
            .map_err(|_| PyTypeError::new_err(format!("{name}: expected a (3, 3) float64 array or nested sequences")))?
    };
    if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
        return Err(PyValueError::new_err(format!("{name}: expected a 3×3 matrix")));
    }
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}: values must be finite")));
    }
    Ok(vm_core::Mat3::from_fn(|r, c| rows[r][c]))
}

/// A pose from optional `xyz` (m) and `rpy` (rad, URDF roll-pitch-yaw).
pub(crate) fn pose(xyz: Option<&Bound<'_, PyAny>>, rpy: Option<&Bound<'_, PyAny>>) -> PyResult<vm_core::Pose> {
    let xyz = match xyz {
        Some(v) => vec3(v, "xyz")?,
        None => vm_core::Vec3::zeros(),
    };
    let rpy = match rpy {
        Some(v) => vec3(v, "rpy")?,
        None => vm_core::Vec3::zeros(),
    };
    Ok(vm_core::Pose::from_xyz_rpy([xyz.x, xyz.y, xyz.z], [rpy.x, rpy.y, rpy.z]))
}

/// A call that does nothing: the baseline of the per-call overhead benchmark.
#[pyfunction]
fn noop() {}

/// The extension module `vmgrasp._core`; use it through the package `vmgrasp`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("VmGraspError", py.get_type::<VmGraspError>())?;
    m.add("ProfileError", py.get_type::<ProfileError>())?;
    m.add("ObjectError", py.get_type::<ObjectError>())?;
    m.add("HandError", py.get_type::<HandError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add_function(wrap_pyfunction!(noop, m)?)?;
    grasp::register(m)?;
    builder::register(m)?;
    dds::register(m)?;
    Ok(())
}

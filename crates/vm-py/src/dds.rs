//! `DdsHand`: the hand's side of the daemon's DDS interface, for a simulated hand in Python
//! (the MuJoCo testbed's daemon-in-the-loop mode). A thin wrapper of the hand-ros crate's
//! [`HandSide`] (the type `hand-daemon fake-hand` runs on): joint states out on
//! `/joint_states`, the daemon's commands in, in any command style, decoded by name.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use hand_ros::hand_side::HandSide;
use hand_ros::{CommandStyle, QosConfig, RosConfig, RosError};
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyTimeoutError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vm_grasp::{ShadowHand, JOINT_NAMES, N_ACTUATORS, N_JOINTS};

use crate::{grasp_err, with_f64s};

/// How long one wait holds without the GIL before checking for signals (Ctrl-C).
const WAIT_SLICE: Duration = Duration::from_millis(100);

fn ros_err(e: RosError) -> PyErr {
    match e {
        RosError::Config(m) => PyValueError::new_err(format!("ros2 config: {m}")),
        RosError::Dds(m) => PyRuntimeError::new_err(format!("dds: {m}")),
    }
}

fn joints(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<[f64; N_JOINTS]> {
    match obj {
        None => Ok([0.0; N_JOINTS]),
        Some(v) => with_f64s(v, name, Some(N_JOINTS), true, |s| {
            let mut out = [0.0; N_JOINTS];
            out.copy_from_slice(s);
            Ok(out)
        }),
    }
}

/// The Shadow hand's side of the DDS interface (what `hand-daemon fake-hand` is), for a
/// simulated hand: `publish` the measured joint state, `wait_command` for the command the
/// daemon (`hand-daemon run --hand ros2`) computed from it.
#[pyclass(module = "vmgrasp._core", name = "DdsHand")]
pub struct PyDdsHand {
    inner: Mutex<Option<HandSide>>,
}

impl PyDdsHand {
    /// The hand, locked without blocking (a thread blocked here while holding the GIL could
    /// deadlock with one waiting in `wait_command` without it).
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Option<HandSide>>> {
        self.inner.try_lock().map_err(|e| match e {
            std::sync::TryLockError::WouldBlock => PyRuntimeError::new_err("DdsHand is in use by another thread"),
            std::sync::TryLockError::Poisoned(_) => PyRuntimeError::new_err("DdsHand: poisoned"),
        })
    }

    fn with<R>(&self, f: impl FnOnce(&mut HandSide) -> PyResult<R>) -> PyResult<R> {
        let mut guard = self.lock()?;
        match guard.as_mut() {
            Some(side) => f(side),
            None => Err(PyValueError::new_err("DdsHand is closed")),
        }
    }

    fn commands_array<'py>(py: Python<'py>, side: &HandSide) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, side.commands())
    }
}

#[pymethods]
impl PyDdsHand {
    /// Opens a DDS participant in `domain_id` (default: the config's, else 0) with the topics
    /// and QoS of the `[ros2]` section of `config` (a daemon.toml; default: built-in defaults),
    /// publishing joint states and listening to the command `styles` ("shadow", "forward",
    /// "trajectory"; default all three; or the effort styles "shadow_effort", "forward_effort",
    /// whose commands are torques, N·m). Commands are subscribed reliable (the daemon
    /// publishes them reliable), so none is lost between the daemon and this hand.
    #[new]
    #[pyo3(signature = (domain_id = None, *, config = None, styles = None, node_name = "mujoco_shadow_hand"))]
    fn new(domain_id: Option<u16>, config: Option<PathBuf>, styles: Option<Vec<String>>, node_name: &str) -> PyResult<Self> {
        let mut ros = match &config {
            Some(path) => RosConfig::load(path).map_err(ros_err)?,
            None => RosConfig::default(),
        };
        if let Some(d) = domain_id {
            ros.domain_id = d;
        }
        let styles = match styles {
            None => vec![CommandStyle::Shadow, CommandStyle::Forward, CommandStyle::Trajectory],
            Some(names) => names
                .iter()
                .map(|n| {
                    CommandStyle::parse(n).ok_or_else(|| {
                        PyValueError::new_err(format!(
                            "styles: unknown command style {n:?} (shadow, forward, trajectory, shadow_effort or forward_effort)"
                        ))
                    })
                })
                .collect::<PyResult<_>>()?,
        };
        let hand = ShadowHand::project_default().map_err(grasp_err)?;
        let side = HandSide::open(&ros, &hand, &styles, &QosConfig::RELIABLE, node_name, [0.0; N_ACTUATORS]).map_err(ros_err)?;
        Ok(PyDdsHand {
            inner: Mutex::new(Some(side)),
        })
    }

    /// Publishes one joint state on the joint-state topic: positions `q` (rad), velocities
    /// `qd` (rad/s, default zeros) and efforts (N·m, default zeros), 24 values each in
    /// `joint_names` (URDF) order; sent in the Shadow driver's order with the names.
    #[pyo3(signature = (q, qd = None, effort = None))]
    fn publish(&self, q: &Bound<'_, PyAny>, qd: Option<&Bound<'_, PyAny>>, effort: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let q = joints(Some(q), "q")?;
        let qd = joints(qd, "qd")?;
        let effort = joints(effort, "effort")?;
        self.with(|side| {
            if side.publish_state(&q, &qd, &effort) {
                Ok(())
            } else {
                Err(PyRuntimeError::new_err(format!(
                    "dds: publishing on {} failed",
                    side.joint_states_topic()
                )))
            }
        })
    }

    /// Waits up to `timeout_s` (s) for a complete command (one forward or trajectory message,
    /// or all 20 shadow topics since the last `publish`) and returns the 20 actuator targets
    /// (rad, `actuator_names` order; J0 = J1 + J2). Raises TimeoutError naming the topics that
    /// stayed silent. The GIL is released while waiting; Ctrl-C interrupts.
    #[pyo3(signature = (timeout_s = 5.0))]
    fn wait_command<'py>(&self, py: Python<'py>, timeout_s: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if !(timeout_s.is_finite() && timeout_s >= 0.0) {
            return Err(PyValueError::new_err(format!("timeout_s must be finite and >= 0, got {timeout_s}")));
        }
        let mut guard = self.lock()?;
        let side = guard.as_mut().ok_or_else(|| PyValueError::new_err("DdsHand is closed"))?;
        let deadline = std::time::Instant::now() + Duration::from_secs_f64(timeout_s);
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let slice = left.min(WAIT_SLICE);
            let got = py.detach(|| side.wait_command(slice, slice, || true)).map_err(ros_err)?;
            if got {
                return Ok(Self::commands_array(py, side));
            }
            py.check_signals()?;
            if std::time::Instant::now() >= deadline {
                let missing = side.missing_shadow_topics();
                let silent = if !missing.is_empty() && missing.len() < N_ACTUATORS {
                    format!("{} of the shadow topics stayed silent: {}", missing.len(), missing.join(", "))
                } else {
                    format!("nothing arrived on {}", side.command_topics().join(", "))
                };
                return Err(PyTimeoutError::new_err(format!(
                    "no command within {timeout_s} s after the joint state on {} (DDS domain {}): {silent}; \
                     is `hand-daemon run --hand ros2` running in that domain (with [loop] trigger = \"lock-step\")?",
                    side.joint_states_topic(),
                    side.domain_id()
                )));
            }
        }
    }

    /// Waits up to `timeout_s` (s) until DDS discovery found a subscriber of the joint-state
    /// topic and a publisher on a command topic (the daemon), then `settle_s` (s) more for the
    /// endpoints to match. Returns (subscribers, publishers); raises TimeoutError naming the
    /// topic nobody is on. A state published before this may be lost.
    #[pyo3(signature = (timeout_s = 30.0, settle_s = 0.2))]
    fn wait_for_daemon(&self, py: Python<'_>, timeout_s: f64, settle_s: f64) -> PyResult<(usize, usize)> {
        if !(timeout_s.is_finite() && timeout_s >= 0.0 && settle_s.is_finite() && settle_s >= 0.0) {
            return Err(PyValueError::new_err("timeout_s and settle_s must be finite and >= 0"));
        }
        let deadline = std::time::Instant::now() + Duration::from_secs_f64(timeout_s);
        loop {
            let (readers, writers) = self.with(|side| Ok(side.discovered()))?;
            if readers > 0 && writers > 0 {
                py.detach(|| std::thread::sleep(Duration::from_secs_f64(settle_s)));
                return Ok((readers, writers));
            }
            if std::time::Instant::now() >= deadline {
                let (topic, what) = self.with(|side| {
                    Ok(if readers == 0 {
                        (side.joint_states_topic().to_string(), "subscribes to")
                    } else {
                        (side.command_topics().join(", "), "publishes on")
                    })
                })?;
                let domain = self.with(|side| Ok(side.domain_id()))?;
                return Err(PyTimeoutError::new_err(format!(
                    "within {timeout_s} s nobody {what} {topic} in DDS domain {domain}: is `hand-daemon run --hand ros2` running there?"
                )));
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(20)));
            py.check_signals()?;
        }
    }

    /// `publish(q, qd, effort)` then `wait_command(timeout_s)`: one lock-step exchange.
    #[pyo3(signature = (q, qd = None, effort = None, timeout_s = 5.0))]
    fn exchange<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
        effort: Option<&Bound<'py, PyAny>>,
        timeout_s: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.publish(q, qd, effort)?;
        self.wait_command(py, timeout_s)
    }

    /// Takes what arrived without waiting: the 20 targets (rad) if a complete command came,
    /// else None.
    fn take_command<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.with(|side| Ok(side.take().complete.then(|| Self::commands_array(py, side))))
    }

    /// The latest actuator targets (rad, 20; zeros until a command arrived).
    #[getter]
    fn commands<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with(|side| Ok(Self::commands_array(py, side)))
    }

    /// Messages received per style: {"shadow": n, "forward": n, "trajectory": n} (a shadow
    /// command is 20 messages).
    #[getter]
    fn commands_received<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.with(|side| {
            let c = side.counts();
            let d = PyDict::new(py);
            d.set_item("shadow", c.shadow)?;
            d.set_item("forward", c.forward)?;
            d.set_item("trajectory", c.trajectory)?;
            Ok(d)
        })
    }

    /// Command messages ignored (wrong length, unknown names, non-finite values).
    #[getter]
    fn commands_rejected(&self) -> PyResult<u64> {
        self.with(|side| Ok(side.rejected()))
    }

    /// Joint states published.
    #[getter]
    fn published(&self) -> PyResult<u64> {
        self.with(|side| Ok(side.published()))
    }

    /// The DDS domain.
    #[getter]
    fn domain_id(&self) -> PyResult<u16> {
        self.with(|side| Ok(side.domain_id()))
    }

    /// The joint-state topic published on.
    #[getter]
    fn joint_states_topic(&self) -> PyResult<String> {
        self.with(|side| Ok(side.joint_states_topic().to_string()))
    }

    /// The command topics listened to.
    #[getter]
    fn command_topics(&self) -> PyResult<Vec<String>> {
        self.with(|side| Ok(side.command_topics().to_vec()))
    }

    /// The 24 joint names (the order of `publish`'s arrays).
    #[getter]
    fn joint_names(&self) -> Vec<&'static str> {
        JOINT_NAMES.to_vec()
    }

    /// The 20 actuator names (the order of the commands).
    #[getter]
    fn actuator_names(&self) -> PyResult<Vec<&'static str>> {
        self.with(|side| Ok(side.actuator_names().to_vec()))
    }

    /// Leaves the DDS domain (the participant is dropped); further calls raise ValueError.
    fn close(&self) -> PyResult<()> {
        self.lock()?.take();
        Ok(())
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, _args: &Bound<'_, pyo3::types::PyTuple>) -> PyResult<bool> {
        self.close()?;
        Ok(false)
    }

    fn __repr__(&self) -> String {
        match self.inner.try_lock().ok().as_ref().and_then(|g| g.as_ref()) {
            Some(side) => format!(
                "DdsHand(domain_id={}, joint_states={}, {} command topics, {} states published)",
                side.domain_id(),
                side.joint_states_topic(),
                side.command_topics().len(),
                side.published()
            ),
            None => "DdsHand(closed)".into(),
        }
    }
}

/// Adds `DdsHand` to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDdsHand>()
}

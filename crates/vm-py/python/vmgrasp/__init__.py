"""vmgrasp: virtual-mechanism grasp control for the Shadow hand, from Python.

The Rust solver (vm-core) and the seven grasp controllers (vm-grasp) of this repository,
through a compiled extension (``vmgrasp._core``, pyo3, abi3 for CPython >= 3.10).

Two levels:

* **Grasp controllers** -- :class:`Profile` (the TOML grasp profiles in ``configs/``),
  :class:`Controller` (``step(t, q_measured, qd_measured) -> commands``) and
  :func:`simulate` (the free-motion run of ``hand-daemon sim``, recorded as numpy arrays).
* **The low-level builder**, mirroring vm-core: :class:`Mechanism` (frames, :class:`Joint` s,
  :class:`Coordinate` s, :class:`Component` s), :class:`System`, ``System.compile() ->``
  :class:`Model`, :class:`Data`, and the algorithms :func:`step`, :func:`control_step`,
  :func:`forward_dynamics`, :func:`forward_kinematics`, :func:`update_all`,
  :func:`mass_matrix`; frame poses and Jacobians are on :class:`Data`.

And the readers of hand-daemon's output (pure Python): :func:`read_recording` (an MCAP file of
``hand-daemon run --record`` as numpy arrays, :class:`Recording`) and :class:`StateSubscriber`
(the daemon's per-tick :class:`StateRecord` from iceoryx2 shared memory, :mod:`vmgrasp.state`).
:class:`DdsHand` is the other end of the daemon's ROS 2 (DDS) interface, the hand's side (what
``hand-daemon fake-hand`` is): a simulated hand publishes its joint states and takes the
commands of ``hand-daemon run --hand ros2`` (the MuJoCo testbed's daemon in the loop).

Units are SI throughout: m, rad, kg, s, N, N·m, J. Arrays are float64; the 24 hand joints are
in URDF order (:func:`joint_names`), the 20 actuators in the Shadow driver's order
(:func:`actuator_names`). Errors are exceptions carrying the Rust message: :class:`ProfileError`
(names the file and the key), :class:`ObjectError`, :class:`HandError`, :class:`ModelError`,
:class:`RecordingError` (names the file and the problem), all subclasses of
:class:`VmGraspError` (a ``ValueError``); a wrong array length or shape is a ``ValueError``, a
wrong dtype a ``TypeError``. :class:`ShmError` (shared memory) is a ``RuntimeError``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

import numpy as np

from ._core import (
    N_ACTUATORS,
    N_JOINTS,
    ROBOT_PREFIX,
    VIRTUAL_PREFIX,
    Component,
    Controller,
    Coordinate,
    Data,
    DdsHand,
    HandError,
    Joint,
    Mechanism,
    Model,
    ModelError,
    ObjectError,
    Profile,
    ProfileError,
    Shape,
    System,
    VmGraspError,
    actuator_names,
    control_step,
    forward_dynamics,
    forward_kinematics,
    joint_names,
    mass_matrix,
    parse_object,
    read_urdf,
    robot,
    set_robot_state,
    step,
    update_all,
    virtual_mechanism,
)
from . import _core

__all__ = [
    "N_ACTUATORS",
    "N_JOINTS",
    "ROBOT_PREFIX",
    "VIRTUAL_PREFIX",
    "Commands",
    "DdsHand",
    "Component",
    "Controller",
    "Coordinate",
    "Data",
    "HandError",
    "Joint",
    "JointStates",
    "Mechanism",
    "Model",
    "ModelError",
    "ObjectError",
    "PHASE_NAMES",
    "Profile",
    "ProfileError",
    "Recording",
    "RecordingError",
    "Shape",
    "ShmError",
    "Simulation",
    "StateRecord",
    "StateRecords",
    "StateSubscriber",
    "System",
    "VmGraspError",
    "actuator_names",
    "control_step",
    "forward_dynamics",
    "forward_kinematics",
    "joint_names",
    "mass_matrix",
    "parse_object",
    "read_recording",
    "read_urdf",
    "robot",
    "set_robot_state",
    "simulate",
    "step",
    "update_all",
    "virtual_mechanism",
]

__version__ = "0.1.0"

PathLike = Union[str, "os.PathLike[str]"]


@dataclass
class Simulation:
    """A recorded free-motion run (see :func:`simulate`). Row k is control tick k.

    Attributes:
        time: (N,) controller time of each tick (s): the ``t`` given to ``Controller.step``,
            ``k * tick_s``.
        q: (N, 24) virtual-hand joint positions after each tick (rad, :attr:`joint_names`).
        commands: (N, 20) actuator commands of each tick (rad, :attr:`actuator_names`).
        energy: (N,) total energy of the virtual mechanism and couplings (J), at the start of
            each tick's last sub-step (as ``hand-daemon sim`` reports ``energy_j``).
        summary: the run's summary, the same fields and values ``hand-daemon sim --json``
            prints (``final_q``, ``commands``, ``energy_j``, ``settle_time_s``, ...).
        joint_names: the 24 joint names.
        actuator_names: the 20 actuator names.
    """

    time: np.ndarray
    q: np.ndarray
    commands: np.ndarray
    energy: np.ndarray
    summary: Dict[str, Any]
    joint_names: List[str] = field(default_factory=joint_names)
    actuator_names: List[str] = field(default_factory=actuator_names)

    @property
    def final_q(self) -> np.ndarray:
        """Final virtual-hand joint positions (24, rad)."""
        return self.q[-1]

    @property
    def final_commands(self) -> np.ndarray:
        """Final actuator commands (20, rad)."""
        return self.commands[-1]

    @property
    def tick_s(self) -> float:
        """Control tick (s)."""
        return float(self.summary["tick_s"])


def simulate(
    profile: Union[Profile, PathLike],
    object: Optional[str] = None,
    duration: Optional[float] = None,
    auto: bool = False,
) -> Simulation:
    """Runs a grasp profile in free motion, exactly as ``hand-daemon sim`` does.

    The virtual hand only, no physics: each tick the "measured" hand is where the previous
    tick commanded it (an ideal position-controlled hand), starting at the pre-shape at rest.
    It is the same Rust function as the command line's (``vm_grasp::sim``), so the final values
    equal those of ``hand-daemon sim --json`` for the same arguments.

    Args:
        profile: a :class:`Profile` or the path of a profile TOML file.
        object: replaces the profile's object, in the ``--object`` syntax, e.g.
            ``"cylinder:radius=0.03,half_length=0.1"``, ``"sphere:radius=0.04"``,
            ``"box:half_extents=0.015/0.065/0.05"``, optionally ``",position=x/y/z,rpy=r/p/y"``
            (m, rad).
        duration: simulated time (s), rounded to whole ticks; default the profile's natural
            duration (schedule end + 5 s, or 15 s object-centric).
        auto: pick the grasp from the object's shape (``--auto``).

    Returns:
        A :class:`Simulation` with the per-tick arrays and the summary.

    Raises:
        ProfileError, ObjectError, HandError, ModelError: with the Rust message.
    """
    time, q, commands, energy, summary = _core._simulate(profile, object, duration, auto)
    return Simulation(time=time, q=q, commands=commands, energy=energy, summary=json.loads(summary))


# Reading the daemon's output: its MCAP recordings (pure Python on `mcap` + `mcap_ros2`) and
# its shared-memory state records (PyPI `iceoryx2`; `state` stands alone, without `_core`).
from .recording import Commands, JointStates, Recording, RecordingError, StateRecords, read_recording  # noqa: E402
from .state import PHASE_NAMES, ShmError, StateRecord, StateSubscriber  # noqa: E402

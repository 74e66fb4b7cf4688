"""MuJoCo physics testbed for the grasp controllers (issue 7).

A MuJoCo model of the right Shadow hand built from the project's own
``urdf/shadow_hand_right.urdf`` (:mod:`.model`), the thesis' test objects as primitives
(:mod:`.objects`, data in ``objects.toml``), the thesis' lift-and-shake protocol with its 0-5
score (:mod:`.protocol`), and a stand-in controller (:mod:`.controllers`).

Any controller works that has ``joint_names`` (24), ``actuator_names`` (20) and
``step(t, q_measured[24]) -> commands[20]`` (rad, J0 = J1 + J2); a ``step`` that also takes
``qd_measured`` gets the measured velocities. Nothing here imports ``vmgrasp._core``: the
adapter for the compiled controllers (:func:`.controllers.vmgrasp_controller`) imports it
when called.
"""

from .model import (
    ACTUATOR_JOINTS,
    ACTUATOR_NAMES,
    JOINT_NAMES,
    HandPose,
    Testbed,
    build_testbed,
)
from .objects import TestObject, load_objects
from .controllers import PostureServoController
from .protocol import ProtocolConfig, TrialResult, run_trial

__all__ = [
    "ACTUATOR_JOINTS",
    "ACTUATOR_NAMES",
    "JOINT_NAMES",
    "HandPose",
    "Testbed",
    "build_testbed",
    "TestObject",
    "load_objects",
    "PostureServoController",
    "ProtocolConfig",
    "TrialResult",
    "run_trial",
]

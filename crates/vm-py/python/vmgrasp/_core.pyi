"""Type stubs of the Rust extension ``vmgrasp._core`` (pyo3). Units: SI (m, rad, kg, s, N, N·m, J).

Array arguments accept a 1-D float64 numpy array or a sequence of numbers; another dtype is a
``TypeError``, another length or shape a ``ValueError``. Array results are new float64 arrays.
"""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.NDArray[np.float64], Sequence[float]]
Matrix3Like = Union[npt.NDArray[np.float64], Sequence[Sequence[float]]]
GainLike = Union[float, ArrayLike, Matrix3Like]
FrameRef = Union[str, int]
PathLike = Union[str, os.PathLike[str]]

N_JOINTS: int
"""24 hand joints."""
N_ACTUATORS: int
"""20 actuators (J0 = J1 + J2 for FF, MF, RF, LF)."""
ROBOT_PREFIX: str
""" ".robot." """
VIRTUAL_PREFIX: str
""" ".virtual_mechanism." """

class VmGraspError(ValueError):
    """Base class of vmgrasp's errors; the message is the Rust error's."""

class ProfileError(VmGraspError):
    """An invalid grasp profile: ``<file>: <dotted key>: <what is wrong>``."""

class ObjectError(VmGraspError):
    """An invalid object specification or placement."""

class HandError(VmGraspError):
    """The hand description lacks something."""

class ModelError(VmGraspError):
    """vm-core rejected something (building, compiling or running): names the item."""

def noop() -> None:
    """Does nothing (the per-call overhead baseline)."""

def joint_names() -> List[str]:
    """The 24 hand joint names, URDF order (the order of q_measured / virtual_q)."""

def actuator_names() -> List[str]:
    """The 20 actuator names, Shadow driver order (the order of the commands)."""

def parse_object(spec: str) -> Dict[str, Any]:
    """Parses the ``--object`` syntax, e.g. ``"cylinder:radius=0.03,half_length=0.1"``,
    ``"sphere:radius=0.04"``, ``"box:half_extents=0.015/0.065/0.05"``, optionally followed by
    ``",position=x/y/z"`` (m) and ``",rpy=r/p/y"`` (rad). Returns {kind, sizes (m), position, rpy}.
    Raises ObjectError naming the field."""

class Profile:
    """A loaded, validated grasp profile (``configs/<strategy>_<grasp>.toml``)."""

    @staticmethod
    def load(path: PathLike) -> Profile:
        """Reads and validates a profile. Raises ProfileError ``<file>: <key>: <message>``."""
    @staticmethod
    def parse(text: str, name: str = "<string>") -> Profile:
        """Parses and validates TOML text; ``name`` stands for the file in errors."""
    @staticmethod
    def validate(path: PathLike) -> None:
        """Raises ProfileError if the file is not a valid profile."""
    @property
    def path(self) -> str: ...
    @property
    def strategy(self) -> str:
        """"hand-centric", "object-centric" or "feedback"."""
    @property
    def grasp(self) -> str:
        """"medium-wrap", "power-sphere" or "lateral-pinch"."""
    @property
    def controller_kind(self) -> str:
        """E.g. "object-centric medium-wrap"."""
    @property
    def tick_s(self) -> float:
        """Control tick (s)."""
    @property
    def substeps(self) -> int:
        """Integration sub-steps per tick."""
    @property
    def integrator(self) -> str:
        """"explicit-euler", "semi-implicit-euler" or "rk4"."""
    @property
    def actuation(self) -> str:
        """``[actuation] mode``: "position" (default) or "effort"."""
    @property
    def natural_duration(self) -> float:
        """Default simulation length (s)."""
    @property
    def object(self) -> Optional[Dict[str, Any]]:
        """The [object] section: {kind, radius/half_length/half_extents (m), position (m), rpy (rad)}."""
    @property
    def disabled_actuators(self) -> List[Tuple[str, float]]:
        """(actuator, held command in rad)."""
    def with_object(self, spec: str) -> Profile:
        """The profile with its object replaced (``--object`` syntax)."""
    def auto_grasp(self, object: Optional[str] = None) -> Profile:
        """The profile with the grasp chosen from the object (``--auto``)."""
    def controller(self, object: Optional[str] = None) -> Controller:
        """Builds the controller (``object`` in the ``--object`` syntax replaces the profile's)."""

class Controller:
    """A compiled grasp controller. One ``step`` per control tick."""

    def __init__(self, profile: Union[Profile, PathLike], object: Optional[str] = None) -> None:
        """Builds ``profile``'s controller; ``object`` (``--object`` syntax) replaces its object."""
    def step(
        self,
        t: float,
        q_measured: ArrayLike,
        qd_measured: Optional[ArrayLike] = None,
        out: Optional[npt.NDArray[np.float64]] = None,
    ) -> npt.NDArray[np.float64]:
        """One tick at time ``t`` (s) with the measured joint positions (24, rad) and velocities
        (24, rad/s, default zeros), in ``joint_names`` order. Returns the 20 actuator commands
        (rad, ``actuator_names`` order), new or written into ``out`` (float64, 20)."""
    def _step_args_only(self, t: float, q_measured: ArrayLike, qd_measured: Optional[ArrayLike] = None) -> float:
        """The argument checks of ``step`` without the solve (benchmark baseline)."""
    def _step_timed(
        self, t: float, q_measured: ArrayLike, qd_measured: Optional[ArrayLike] = None
    ) -> Tuple[npt.NDArray[np.float64], float]:
        """``step`` plus the seconds spent in Rust (benchmark of the per-call overhead)."""
    def commands(self) -> npt.NDArray[np.float64]:
        """Commands of the current virtual posture (20, rad)."""
    @property
    def actuation(self) -> str:
        """"position" or "effort" (the profile's ``[actuation] mode``)."""
    def efforts(self, out: Optional[npt.NDArray[np.float64]] = None) -> npt.NDArray[np.float64]:
        """Actuator torque commands (20, N·m, ``actuator_names`` order) from the last ``step``:
        the robot-side forces of the robot–virtual coupling (+ gravity compensation); J0 = mean
        of J1's and J2's; 0 for disabled actuators and for every actuator in position mode.
        New, or written into ``out`` (float64, 20)."""
    def set_gravity(self, gravity: ArrayLike) -> None:
        """Gravity (3, m/s², hand world frame) for the effort mode's gravity compensation."""
    @property
    def virtual_q(self) -> npt.NDArray[np.float64]:
        """Virtual-hand joint positions (24, rad)."""
    @property
    def virtual_qd(self) -> npt.NDArray[np.float64]:
        """Virtual-hand joint velocities (24, rad/s)."""
    @property
    def virtual_state(self) -> npt.NDArray[np.float64]:
        """Every virtual dof of the compiled system (hand, rails, contact points; rad or m)."""
    @property
    def pre_shape(self) -> npt.NDArray[np.float64]:
        """The initial virtual-hand posture (24, rad)."""
    @property
    def energy(self) -> float:
        """Total energy of the virtual mechanism and couplings (J), start of the last sub-step."""
    @property
    def energy_terms(self) -> Dict[str, float]:
        """{kinetic, potential, total (J), dissipated_power (W)}."""
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def actuator_names(self) -> List[str]: ...
    @property
    def actuator_limits(self) -> List[Tuple[float, float]]:
        """(lower, upper) command range of each actuator (rad)."""
    @property
    def kind(self) -> str: ...
    @property
    def tick_s(self) -> float: ...
    @property
    def time(self) -> float:
        """Simulation time of the virtual mechanism (s)."""
    def reset_to(self, posture: ArrayLike) -> None:
        """Puts the virtual hand at ``posture`` (24, rad), at rest."""
    @property
    def object(self) -> Optional[Dict[str, Any]]:
        """The modelled object: {kind, sizes (m), position (m), rotation (3×3)}."""
    def set_object(self, spec: str) -> None:
        """Replaces the modelled object while running (``--object`` syntax; no position = the
        placement policy)."""
    @property
    def min_barrier_distance(self) -> Optional[float]:
        """Smallest signed distance of a repulsed hand point to the object (m)."""
    def clearances(self) -> List[Tuple[str, float]]:
        """Distance of each attracted hand point to the object surface (m)."""
    def frame_position(self, frame: str) -> npt.NDArray[np.float64]:
        """World position of a virtual-hand frame (3, m)."""
    def coordinate(self, name: str) -> npt.NDArray[np.float64]:
        """Value of any coordinate of the compiled system."""

class DdsHand:
    """The Shadow hand's side of hand-daemon's ROS 2 (DDS) interface (what ``hand-daemon
    fake-hand`` is, on the same Rust code), for a simulated hand: ``publish`` the measured
    joint state on ``/joint_states`` (24 joints, sent in the Shadow driver's order, by name),
    ``wait_command`` for the 20 actuator targets the daemon (``hand-daemon run --hand ros2``)
    answers with, in any command style (shadow: 20 ``std_msgs/Float64`` topics; forward:
    ``std_msgs/Float64MultiArray``; trajectory: ``trajectory_msgs/JointTrajectory``), decoded
    by actuator name. With the effort styles (``shadow_effort``: Shadow's 20 effort-controller
    topics in driver units, converted to N·m here; ``forward_effort``: N·m) the commands are 20
    torques (N·m) instead of targets (rad); one kind per hand. Joint states are published and
    commands subscribed reliable. Usable as a context manager (``close`` at the end). Waits
    release the GIL; Ctrl-C interrupts them."""

    def __init__(
        self,
        domain_id: Optional[int] = None,
        *,
        config: Optional[PathLike] = None,
        styles: Optional[Sequence[str]] = None,
        node_name: str = "mujoco_shadow_hand",
    ) -> None:
        """Joins DDS domain ``domain_id`` (0..=232; default the config's, else 0) with the
        topic names, loopback setting and publisher QoS of the ``[ros2]`` section of
        ``config`` (a daemon.toml; default the built-in defaults), listening to the command
        ``styles`` (default the three position styles; ``shadow_effort``, ``forward_effort``
        for torques, not mixed with the position ones). ValueError for a bad config or style,
        RuntimeError if DDS cannot be set up."""
    def publish(self, q: ArrayLike, qd: Optional[ArrayLike] = None, effort: Optional[ArrayLike] = None) -> None:
        """Publishes one joint state: positions ``q`` (24, rad), velocities ``qd`` (24, rad/s,
        default zeros), efforts (24, N·m, default zeros), in ``joint_names`` (URDF) order,
        stamped with the wall clock. RuntimeError if DDS refused it."""
    def wait_command(self, timeout_s: float = 5.0) -> npt.NDArray[np.float64]:
        """Waits up to ``timeout_s`` (s) for a complete command (one forward or trajectory
        message, or all 20 shadow topics since the last ``publish``) and returns the 20
        actuator targets (rad, ``actuator_names`` order, J0 = J1 + J2). TimeoutError naming
        the joint-state topic, the domain and the command topics that stayed silent."""
    def exchange(
        self, q: ArrayLike, qd: Optional[ArrayLike] = None, effort: Optional[ArrayLike] = None, timeout_s: float = 5.0
    ) -> npt.NDArray[np.float64]:
        """``publish`` then ``wait_command``: one lock-step tick (20 targets, rad)."""
    def wait_for_daemon(self, timeout_s: float = 30.0, settle_s: float = 0.2) -> Tuple[int, int]:
        """Waits up to ``timeout_s`` (s) until DDS discovery found a subscriber of the
        joint-state topic and a publisher on a command topic, then ``settle_s`` (s) more;
        returns (subscribers, publishers). TimeoutError naming the topic nobody is on. A joint
        state published before the daemon is matched is lost (volatile durability)."""
    def take_command(self) -> Optional[npt.NDArray[np.float64]]:
        """Non-blocking: the 20 targets (rad) if a complete command arrived, else None."""
    @property
    def commands(self) -> npt.NDArray[np.float64]:
        """The latest actuator targets (20, rad; zeros until a command arrived)."""
    @property
    def commands_received(self) -> Dict[str, int]:
        """Command messages received per style: {shadow, forward, trajectory} (a shadow
        command is 20 messages)."""
    @property
    def commands_rejected(self) -> int:
        """Command messages ignored (wrong length, unknown names, non-finite values)."""
    @property
    def published(self) -> int:
        """Joint states published."""
    @property
    def domain_id(self) -> int: ...
    @property
    def joint_states_topic(self) -> str: ...
    @property
    def command_topics(self) -> List[str]:
        """The command topics listened to."""
    @property
    def joint_names(self) -> List[str]:
        """The 24 joints, the order of ``publish``'s arrays (URDF order)."""
    @property
    def actuator_names(self) -> List[str]:
        """The 20 actuators, the order of the commands."""
    def close(self) -> None:
        """Leaves the domain; later calls raise ValueError."""
    def __enter__(self) -> DdsHand: ...
    def __exit__(self, *args: Any) -> bool: ...

def _simulate(
    profile: Union[Profile, PathLike], object: Optional[str], duration: Optional[float], auto: bool
) -> Tuple[
    npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], str
]:
    """(time, q, commands, energy, summary JSON); use ``vmgrasp.simulate``."""

# ----------------------------------------------------------------------------------------------
# The low-level builder (vm-core).

class Joint:
    """A joint between two named frames. Origin: ``xyz`` (m) and ``rpy`` (rad, URDF);
    ``limits``: (lower, upper) or (lower, upper, effort, velocity), rad or m."""

    @staticmethod
    def rigid(parent: str, child: str, xyz: Optional[ArrayLike] = None, rpy: Optional[ArrayLike] = None) -> Joint: ...
    @staticmethod
    def revolute(
        parent: str,
        child: str,
        axis: ArrayLike,
        xyz: Optional[ArrayLike] = None,
        rpy: Optional[ArrayLike] = None,
        limits: Optional[ArrayLike] = None,
    ) -> Joint:
        """Rotation by q (rad) about ``axis`` (joint frame)."""
    @staticmethod
    def prismatic(
        parent: str,
        child: str,
        axis: ArrayLike,
        xyz: Optional[ArrayLike] = None,
        rpy: Optional[ArrayLike] = None,
        limits: Optional[ArrayLike] = None,
    ) -> Joint:
        """Translation by q (m) along ``axis``."""
    @staticmethod
    def rail(
        parent: str,
        child: str,
        knots: Union[npt.NDArray[np.float64], Sequence[Sequence[float]]],
        xyz: Optional[ArrayLike] = None,
        rpy: Optional[ArrayLike] = None,
        limits: Optional[ArrayLike] = None,
    ) -> Joint:
        """Translation along the natural cubic spline through ``knots`` ((k, 3), m); q ≈ arc length (m)."""
    @property
    def parent(self) -> str: ...
    @property
    def child(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def dof(self) -> int: ...

class Shape:
    """Object-model shapes for ``Coordinate.shape_distance`` (m)."""

    @staticmethod
    def ball(radius: float) -> Shape: ...
    @staticmethod
    def cylinder(radius: float, half_height: float) -> Shape:
        """Axis along local **y** (parry's convention)."""
    @staticmethod
    def cuboid(half_extents: ArrayLike) -> Shape: ...
    @staticmethod
    def capsule_y(radius: float, half_height: float) -> Shape: ...
    @staticmethod
    def convex_hull(points: Union[npt.NDArray[np.float64], Sequence[Sequence[float]]]) -> Shape: ...

class Coordinate:
    """Coordinate declarations (z, ż, J with ż = J q̇). References are names; from a System,
    use ``robot(name)`` / ``virtual_mechanism(name)`` for the mechanisms' items."""

    @staticmethod
    def frame_origin(frame: str) -> Coordinate:
        """World position of a frame origin (3, m)."""
    @staticmethod
    def frame_point(frame: str, point: ArrayLike) -> Coordinate:
        """World position of a point (m, frame coordinates) fixed in a frame (3, m)."""
    @staticmethod
    def frame_angular_velocity(frame: str) -> Coordinate:
        """World angular velocity (3, rad/s)."""
    @staticmethod
    def joint_subspace(joint: str) -> Coordinate:
        """A 1-DoF joint's position (1, rad or m)."""
    @staticmethod
    def constant(value: Union[float, ArrayLike]) -> Coordinate:
        """A constant, settable with ``Data.set_constant``."""
    @staticmethod
    def difference(a: str, b: str) -> Coordinate: ...
    @staticmethod
    def sum(a: str, b: str) -> Coordinate: ...
    @staticmethod
    def stack(a: str, b: str) -> Coordinate: ...
    @staticmethod
    def slice(source: str, indices: Sequence[int]) -> Coordinate: ...
    @staticmethod
    def norm(source: str) -> Coordinate:
        """Euclidean norm (1), ε-smoothed at zero."""
    @staticmethod
    def rotated(source: str, frame: str) -> Coordinate:
        """A world 3-vector in a frame's axes."""
    @staticmethod
    def shape_distance(point: str, shape: Shape, xyz: Optional[ArrayLike] = None, rpy: Optional[ArrayLike] = None) -> Coordinate:
        """Signed distance (1, m; negative inside) from a 3-D point coordinate to ``shape`` at a pose."""

class Component:
    """Component declarations. F resists +z; generalized force −JᵀF."""

    @staticmethod
    def linear_spring(coord: str, stiffness: GainLike) -> Component:
        """F = K z (N/m or N·m/rad): number, diagonal (3) or 3×3."""
    @staticmethod
    def tanh_spring(coord: str, stiffness: float, width: float) -> Component:
        """F = kβ tanh(‖z‖/β) ẑ; k (N/m), β (m)."""
    @staticmethod
    def gaussian_spring(coord: str, max_force: float, width: float) -> Component:
        """Peak force (N; negative repels), width σ (m)."""
    @staticmethod
    def relu_spring(coord: str, stiffness: float, flipped: bool = False) -> Component:
        """F = k max(z, 0) (min when flipped); k (N/m)."""
    @staticmethod
    def gravity_compensator(coord: str, mass: float) -> Component:
        """F = m g; mass (kg)."""
    @staticmethod
    def linear_damper(coord: str, damping: GainLike) -> Component:
        """F = C ż (N·s/m or N·m·s/rad)."""
    @staticmethod
    def tanh_damper(coord: str, max_force: float, width: float) -> Component:
        """Smooth Coulomb friction; F_max (N), β (m/s)."""
    @staticmethod
    def rectified_damper(
        coord: str, damping: float, bounds: Tuple[float, float], flipped: bool = False, diodic: bool = False
    ) -> Component:
        """Position-gated damper; c (N·s/m), ramp bounds (m)."""
    @staticmethod
    def exponential_damper(coord: str, damping: GainLike, decay: float) -> Component:
        """F = C exp(−α‖z‖) ż; C (N·s/m), α (1/m)."""
    @staticmethod
    def point_mass(coord: str, mass: float) -> Component:
        """A point mass (kg) on a 3-D coordinate; feels gravity."""
    @staticmethod
    def inertia(coord: str, inertia: Matrix3Like) -> Component:
        """Rotational inertia (kg·m², frame axes) on a frame angular velocity."""
    @staticmethod
    def linear_inerter(coord: str, inertance: float) -> Component:
        """Weightless inertance (kg)."""
    @property
    def coord(self) -> str: ...

class Mechanism:
    """A tree mechanism under construction (joint insertion order = q order). ``add_*``
    return the mechanism, so calls chain."""

    def __init__(self, name: str, root_frame: str = "world") -> None: ...
    def add_frame(self, name: str) -> Mechanism: ...
    def add_joint(self, name: str, joint: Joint) -> Mechanism: ...
    def add_coordinate(self, name: str, coordinate: Coordinate) -> Mechanism: ...
    def add_component(self, name: str, component: Component) -> Mechanism: ...
    def add_deadzone_springs(self, stiffness: float, bounds: Tuple[float, float], coord: str) -> Mechanism:
        """One-sided springs (N/m or N·m/rad) outside [lower, upper] on a 1-D coordinate."""
    def add_gravity_compensation(self) -> Mechanism:
        """A gravity compensator for every point mass present now."""
    def copy(self) -> Mechanism: ...
    @property
    def name(self) -> str: ...
    @property
    def root_frame(self) -> str: ...
    @property
    def frames(self) -> List[str]: ...
    @property
    def joints(self) -> List[str]: ...
    def joint(self, name: str) -> Joint: ...
    @property
    def coordinates(self) -> List[str]: ...
    @property
    def components(self) -> List[str]: ...
    @property
    def dof(self) -> int: ...
    def joint_limits(self) -> List[Tuple[str, Tuple[float, float]]]: ...

def read_urdf(path: PathLike) -> Mechanism:
    """A URDF file as a Mechanism (inertials become point masses and inertias, limits kept)."""

class System:
    """Robot (measured) + virtual mechanism (integrated) + couplings. Mechanisms are copied in."""

    def __init__(self, name: str, robot: Mechanism, virtual_mechanism: Mechanism) -> None: ...
    @staticmethod
    def virtual_only(name: str, virtual_mechanism: Mechanism) -> System: ...
    def set_gravity(self, gravity: ArrayLike) -> System:
        """Gravity (3, m/s²); default (0, 0, −9.81)."""
    def add_coordinate(self, name: str, coordinate: Coordinate) -> System: ...
    def add_component(self, name: str, component: Component) -> System: ...
    def add_deadzone_springs(self, stiffness: float, bounds: Tuple[float, float], coord: str) -> System: ...
    @property
    def robot(self) -> Mechanism:
        """A copy."""
    @property
    def virtual_mechanism(self) -> Mechanism:
        """A copy."""
    @property
    def name(self) -> str: ...
    def compile(
        self, integrator: str = "semi-implicit-euler", dt: float = 0.0008, substeps: int = 10, solver: str = "sparse"
    ) -> Model:
        """Compiles; raises ModelError naming the first problem. dt: sub-step (s)."""

class Model:
    """An immutable compiled system."""

    @property
    def name(self) -> str: ...
    @property
    def n_robot_dof(self) -> int: ...
    @property
    def n_virtual_dof(self) -> int: ...
    @property
    def n_dof(self) -> int: ...
    @property
    def n_frames(self) -> int: ...
    @property
    def n_coordinates(self) -> int: ...
    @property
    def n_components(self) -> int: ...
    @property
    def gravity(self) -> npt.NDArray[np.float64]: ...
    @property
    def settings(self) -> Dict[str, Any]: ...
    @property
    def frame_names(self) -> List[str]: ...
    @property
    def dof_names(self) -> List[str]: ...
    def frame_id(self, name: str) -> int: ...
    def dof_id(self, joint: str) -> int: ...
    def coordinate_id(self, name: str) -> int: ...
    def component_id(self, name: str) -> int: ...
    def coordinate_info(self, coordinate: FrameRef) -> Tuple[str, int]: ...
    def joint_limits(self, joint: str) -> Optional[Tuple[float, float]]: ...
    def frame_support(self, frame: FrameRef) -> List[int]: ...

class Data:
    """The workspace of a Model: q, q̇ (robot dofs first, then virtual), time, all buffers."""

    def __init__(self, model: Model) -> None: ...
    @property
    def model(self) -> Model: ...
    time: float
    """Simulation time (s)."""
    q: npt.NDArray[np.float64]
    """Positions of all dofs (rad or m); reading gives a copy, assign to set."""
    qd: npt.NDArray[np.float64]
    """Velocities of all dofs (rad/s or m/s); reading gives a copy, assign to set."""
    @property
    def qdd_virtual(self) -> npt.NDArray[np.float64]: ...
    @property
    def generalized_forces(self) -> npt.NDArray[np.float64]:
        """−ΣJᵀF on all dofs (N·m or N)."""
    @property
    def energy(self) -> Dict[str, float]:
        """{kinetic, potential, total (J), dissipated_power (W)}."""
    def frame_pose(self, frame: FrameRef) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(rotation (3, 3), origin (3,) m), from the last forward kinematics."""
    def frame_position(self, frame: FrameRef) -> npt.NDArray[np.float64]: ...
    def frame_twist(self, frame: FrameRef) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(ω rad/s, v m/s) at the frame origin."""
    def frame_jacobian(self, frame: FrameRef, point: Optional[ArrayLike] = None) -> npt.NDArray[np.float64]:
        """(6, n_dof) world-aligned Jacobian: rows 0–2 linear (m/s per unit q̇), 3–5 angular
        (rad/s per unit q̇); Pinocchio's LOCAL_WORLD_ALIGNED."""
    def frame_jacobians(self, frames: Sequence[FrameRef]) -> npt.NDArray[np.float64]:
        """(k, 6, n_dof)."""
    def coordinate_value(self, coordinate: FrameRef) -> npt.NDArray[np.float64]: ...
    def coordinate_velocity(self, coordinate: FrameRef) -> npt.NDArray[np.float64]: ...
    def coordinate_jacobian(self, coordinate: FrameRef) -> npt.NDArray[np.float64]:
        """Dense (len, n_dof), valid after ``update_all``."""
    def set_constant(self, name: str, value: Union[float, ArrayLike]) -> None: ...
    def constant(self, name: str) -> npt.NDArray[np.float64]: ...
    def set_gain(self, component: str, value: GainLike) -> None: ...

def forward_kinematics(model: Model, data: Data) -> None:
    """Frame poses, twists, accelerations and dof motion axes from q, q̇."""

def update_all(model: Model, data: Data) -> None:
    """Kinematics plus every coordinate and Jacobian."""

def forward_dynamics(model: Model, data: Data) -> None:
    """Virtual accelerations q̈ = M⁻¹f at the current state (and energies)."""

def step(model: Model, data: Data, n: int = 1) -> None:
    """``n`` sub-steps of the model's dt (robot held)."""

def set_robot_state(model: Model, data: Data, q_robot: ArrayLike, qd_robot: ArrayLike) -> None: ...

def control_step(model: Model, data: Data, t: float, q_robot: ArrayLike, qd_robot: ArrayLike) -> npt.NDArray[np.float64]:
    """One control tick at t (s); returns the generalized forces on the robot (N·m or N)."""

def mass_matrix(model: Model, data: Data) -> npt.NDArray[np.float64]:
    """The dense virtual mass matrix (n_virtual_dof, n_virtual_dof) at the current q."""

def robot(name: str) -> str:
    """".robot.<name>"."""

def virtual_mechanism(name: str) -> str:
    """".virtual_mechanism.<name>"."""

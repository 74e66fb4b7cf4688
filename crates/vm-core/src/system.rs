//! A virtual-mechanism system: a robot, a virtual mechanism, and what couples them.

use crate::component::Component;
use crate::coordinate::Coordinate;
use crate::math::Vec3;
use crate::mechanism::{add_deadzone_springs, Mechanism};

/// Prefix that addresses an item of the robot from system level: `".robot.<name>"`.
pub const ROBOT_PREFIX: &str = ".robot.";
/// Prefix that addresses an item of the virtual mechanism from system level:
/// `".virtual_mechanism.<name>"`.
pub const VIRTUAL_PREFIX: &str = ".virtual_mechanism.";

/// `".robot.<name>"`.
pub fn robot(name: &str) -> String {
    format!("{ROBOT_PREFIX}{name}")
}

/// `".virtual_mechanism.<name>"`.
pub fn virtual_mechanism(name: &str) -> String {
    format!("{VIRTUAL_PREFIX}{name}")
}

/// A robot mechanism (its state is set from measurements) plus a virtual mechanism (its state
/// is integrated) plus system-level coordinates and components between them.
///
/// System-level references use the prefixes [`ROBOT_PREFIX`] and [`VIRTUAL_PREFIX`]; a bare name
/// is a system-level coordinate. System-level components must be springs or dampers (the coupling
/// is an impedance); inertances belong to the virtual mechanism. Components of the robot model are
/// the plant, not the controller: they are kept but never evaluated by the step functions.
#[derive(Clone, Debug)]
pub struct System {
    pub(crate) name: String,
    pub(crate) robot: Mechanism,
    pub(crate) virtual_mechanism: Mechanism,
    pub(crate) coordinates: Vec<(String, Coordinate)>,
    pub(crate) components: Vec<(String, Component)>,
    pub(crate) gravity: Vec3,
}

impl System {
    /// A system with standard gravity (0, 0, −9.81) m/s².
    pub fn new(name: impl Into<String>, robot: Mechanism, virtual_mechanism: Mechanism) -> Self {
        System {
            name: name.into(),
            robot,
            virtual_mechanism,
            coordinates: Vec::new(),
            components: Vec::new(),
            gravity: Vec3::new(0.0, 0.0, -9.81),
        }
    }

    /// A system of a virtual mechanism alone (the robot is an empty mechanism): for simulation.
    pub fn virtual_only(name: impl Into<String>, virtual_mechanism: Mechanism) -> Self {
        let root = virtual_mechanism.root_frame().to_owned();
        Self::new(name, Mechanism::new("robot", root), virtual_mechanism)
    }

    /// Sets the gravity vector (m/s²) felt by point masses.
    pub fn set_gravity(&mut self, gravity: Vec3) -> &mut Self {
        self.gravity = gravity;
        self
    }

    /// The system's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The robot mechanism.
    pub fn robot(&self) -> &Mechanism {
        &self.robot
    }

    /// The virtual mechanism.
    pub fn virtual_mechanism(&self) -> &Mechanism {
        &self.virtual_mechanism
    }

    /// The robot mechanism, for adding coordinates after the system was created.
    pub fn robot_mut(&mut self) -> &mut Mechanism {
        &mut self.robot
    }

    /// The virtual mechanism, for adding parts after the system was created.
    pub fn virtual_mechanism_mut(&mut self) -> &mut Mechanism {
        &mut self.virtual_mechanism
    }

    /// Adds a system-level coordinate.
    pub fn add_coordinate(&mut self, name: impl Into<String>, coordinate: Coordinate) -> &mut Self {
        self.coordinates.push((name.into(), coordinate));
        self
    }

    /// Adds a system-level component (a spring or damper).
    pub fn add_component(&mut self, name: impl Into<String>, component: Component) -> &mut Self {
        self.components.push((name.into(), component));
        self
    }

    /// Scales the virtual mechanism's impedance by `s` ([`Component::scaled`]): every
    /// component of the virtual mechanism, and every system-level component present now whose
    /// coordinate does not depend on the robot (a spring between two virtual points is part of
    /// the mechanism). System-level components on a coordinate that reads the robot are
    /// couplings: they act on the robot, and scaling them would multiply the torques the robot
    /// gets (e.g. the feedback controller's deadzone springs), so they keep their values. The
    /// robot's components (the plant, never evaluated) are left alone. Couplings added
    /// afterwards are not scaled either: build the virtual mechanism, scale it, then couple it.
    pub fn scale_impedance(&mut self, s: f64) -> &mut Self {
        self.virtual_mechanism.scale_impedance(s);
        let on_robot: Vec<bool> = self.components.iter().map(|(_, c)| self.reads_robot(c.coord(), 0)).collect();
        for ((_, c), on_robot) in self.components.iter_mut().zip(on_robot) {
            if !on_robot {
                *c = c.scaled(s);
            }
        }
        self
    }

    /// Whether the system-level reference `name` (a prefixed robot or virtual item, or a
    /// system-level coordinate) depends on the robot's state. `depth` bounds the walk through
    /// the system-level coordinates (a cycle among them is the compiler's error to report).
    fn reads_robot(&self, name: &str, depth: usize) -> bool {
        if name.starts_with(ROBOT_PREFIX) {
            return true;
        }
        if name.starts_with(VIRTUAL_PREFIX) || depth > self.coordinates.len() {
            return false;
        }
        let Some((_, coordinate)) = self.coordinates.iter().find(|(n, _)| n == name) else {
            return false;
        };
        coordinate.item().is_some_and(|item| item.starts_with(ROBOT_PREFIX))
            || coordinate.inputs().iter().any(|input| self.reads_robot(input, depth + 1))
    }

    /// System-level deadzone springs; see [`Mechanism::add_deadzone_springs`].
    pub fn add_deadzone_springs(&mut self, stiffness: f64, bounds: (f64, f64), coord: &str) -> &mut Self {
        add_deadzone_springs(&mut self.coordinates, &mut self.components, stiffness, bounds, coord);
        self
    }
}

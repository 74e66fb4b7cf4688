//! The string-keyed builder of a rigid-body tree with its coordinates and components.

use crate::component::Component;
use crate::coordinate::Coordinate;
use crate::joint::{Joint, JointLimits};

/// A mechanism under construction: frames joined by joints (a tree), plus coordinates and
/// components that refer to them by name. Nothing is checked until [`crate::System::compile`],
/// which reports the first problem by name.
///
/// Joint insertion order defines the layout of q (each 1-DoF joint takes the next index).
#[derive(Clone, Debug)]
pub struct Mechanism {
    pub(crate) name: String,
    pub(crate) frames: Vec<String>,
    pub(crate) joints: Vec<(String, Joint)>,
    pub(crate) coordinates: Vec<(String, Coordinate)>,
    pub(crate) components: Vec<(String, Component)>,
}

impl Mechanism {
    /// An empty mechanism whose root frame is `root_frame` (at rest at the world origin).
    pub fn new(name: impl Into<String>, root_frame: impl Into<String>) -> Self {
        Mechanism {
            name: name.into(),
            frames: vec![root_frame.into()],
            joints: Vec::new(),
            coordinates: Vec::new(),
            components: Vec::new(),
        }
    }

    /// The mechanism's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The root frame.
    pub fn root_frame(&self) -> &str {
        &self.frames[0]
    }

    /// Frame names in insertion order (the root first).
    pub fn frames(&self) -> impl Iterator<Item = &str> {
        self.frames.iter().map(String::as_str)
    }

    /// Joints in insertion order (which is q order).
    pub fn joints(&self) -> impl Iterator<Item = (&str, &Joint)> {
        self.joints.iter().map(|(n, j)| (n.as_str(), j))
    }

    /// The joint called `name`.
    pub fn joint(&self, name: &str) -> Option<&Joint> {
        self.joints.iter().find(|(n, _)| n == name).map(|(_, j)| j)
    }

    /// Coordinates in insertion order.
    pub fn coordinates(&self) -> impl Iterator<Item = (&str, &Coordinate)> {
        self.coordinates.iter().map(|(n, c)| (n.as_str(), c))
    }

    /// Components in insertion order.
    pub fn components(&self) -> impl Iterator<Item = (&str, &Component)> {
        self.components.iter().map(|(n, c)| (n.as_str(), c))
    }

    /// Number of degrees of freedom declared so far.
    pub fn dof(&self) -> usize {
        self.joints.iter().map(|(_, j)| j.kind.dof()).sum()
    }

    /// Adds a frame.
    pub fn add_frame(&mut self, name: impl Into<String>) -> &mut Self {
        self.frames.push(name.into());
        self
    }

    /// Adds a joint (its child frame must have been added with [`Mechanism::add_frame`]).
    pub fn add_joint(&mut self, name: impl Into<String>, joint: Joint) -> &mut Self {
        self.joints.push((name.into(), joint));
        self
    }

    /// Adds a coordinate.
    pub fn add_coordinate(&mut self, name: impl Into<String>, coordinate: Coordinate) -> &mut Self {
        self.coordinates.push((name.into(), coordinate));
        self
    }

    /// Adds a component.
    pub fn add_component(&mut self, name: impl Into<String>, component: Component) -> &mut Self {
        self.components.push((name.into(), component));
        self
    }

    /// Limits of every joint that has them, in joint order.
    pub fn joint_limits(&self) -> impl Iterator<Item = (&str, JointLimits)> {
        self.joints.iter().filter_map(|(n, j)| j.limits.map(|l| (n.as_str(), l)))
    }

    /// Adds one-sided springs that act only outside `[lower, upper]` on the 1-D coordinate
    /// `coord`, with VMRobotControl's names: constants `lb_<coord>`, `ub_<coord>`, differences
    /// `ext_lower_<coord>` (= coord − lb), `ext_upper_<coord>` (= coord − ub), springs
    /// `<coord>_spring_lower` (flipped ReLU) and `<coord>_spring_upper` (ReLU).
    pub fn add_deadzone_springs(&mut self, stiffness: f64, (lower, upper): (f64, f64), coord: &str) -> &mut Self {
        add_deadzone_springs(&mut self.coordinates, &mut self.components, stiffness, (lower, upper), coord);
        self
    }

    /// Scales the impedance of every component present now by `s` ([`Component::scaled`]):
    /// the mechanism's free motion is unchanged, the forces it exerts on what it is coupled
    /// to scale by `s`.
    pub fn scale_impedance(&mut self, s: f64) -> &mut Self {
        for (_, c) in &mut self.components {
            *c = c.scaled(s);
        }
        self
    }

    /// Adds a [`Component::GravityCompensator`] named `<mass>_gravity_compensation` for every
    /// [`Component::PointMass`] present now, so the mechanism feels no gravity.
    pub fn add_gravity_compensation(&mut self) -> &mut Self {
        let compensators: Vec<(String, Component)> = self
            .components
            .iter()
            .filter_map(|(name, c)| match c {
                Component::PointMass { coord, mass } => Some((
                    format!("{name}_gravity_compensation"),
                    Component::gravity_compensator(coord.clone(), *mass),
                )),
                _ => None,
            })
            .collect();
        self.components.extend(compensators);
        self
    }
}

/// Shared by [`Mechanism`] and [`crate::System`]: the deadzone pair helper.
pub(crate) fn add_deadzone_springs(
    coordinates: &mut Vec<(String, Coordinate)>,
    components: &mut Vec<(String, Component)>,
    stiffness: f64,
    (lower, upper): (f64, f64),
    coord: &str,
) {
    let lb = format!("lb_{coord}");
    let ub = format!("ub_{coord}");
    let ext_lower = format!("ext_lower_{coord}");
    let ext_upper = format!("ext_upper_{coord}");
    coordinates.push((lb.clone(), Coordinate::constant(lower)));
    coordinates.push((ub.clone(), Coordinate::constant(upper)));
    coordinates.push((ext_lower.clone(), Coordinate::difference(coord, lb)));
    coordinates.push((ext_upper.clone(), Coordinate::difference(coord, ub)));
    components.push((format!("{coord}_spring_lower"), Component::relu_spring(ext_lower, stiffness, true)));
    components.push((format!("{coord}_spring_upper"), Component::relu_spring(ext_upper, stiffness, false)));
}

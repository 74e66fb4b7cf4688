//! The component pass: components of all three parts resolved to their coordinates, validated
//! and their parameters laid out; springs on `x − constant` and gravity compensators that
//! cancel a point mass's weight folded away.

use std::collections::HashMap;

use super::coordinates::{CoordinateGraph, CoordinatePlan};
use super::{describe, full_name};
use crate::component::{Component, ComponentInfo, ComponentKind, Gain, Side};
use crate::coordinate::{CoordInfo, CoordOp, Coordinate};
use crate::error::{Error, Result};
use crate::system::System;

/// A component resolved by name, before validation.
pub(super) struct DeclaredComponent {
    pub name: String,
    pub side: Side,
    /// The definition, its coordinate renamed to the full name.
    pub component: Component,
    /// The coordinate it acts on (a declared index).
    pub coord: usize,
    /// The constant subtracted from `coord` at run time, if the spring was folded onto `x` from
    /// `x − constant` (a declared index).
    pub offset: Option<usize>,
}

/// Resolves the components of robot, virtual mechanism and system (in that order) and folds
/// the springs on `x − constant`; rejects unknown coordinates and duplicate names.
pub(super) fn declare(system: &System, graph: &CoordinateGraph) -> Result<Vec<DeclaredComponent>> {
    let mut declared: Vec<DeclaredComponent> = Vec::new();
    let mut ids = HashMap::new();
    for (side, list) in [
        (Side::Robot, &system.robot.components),
        (Side::Virtual, &system.virtual_mechanism.components),
        (Side::System, &system.components),
    ] {
        for (name, c) in list {
            let full = full_name(side, name);
            let coord_full = full_name(side, c.coord());
            let Some(&coord) = graph.ids.get(&coord_full) else {
                return Err(Error::unknown(
                    describe("component", &full),
                    "coordinate",
                    &coord_full,
                    graph.names(),
                ));
            };
            if ids.insert(full.clone(), declared.len()).is_some() {
                return Err(Error::Duplicate {
                    kind: "component",
                    name: full,
                });
            }
            let mut component = c.clone();
            component.set_coord(coord_full);
            declared.push(DeclaredComponent {
                name: full,
                side,
                component,
                coord,
                offset: None,
            });
        }
    }
    fold_constant_offsets(&mut declared, graph);
    Ok(declared)
}

/// A spring on `x − constant` (deadzone pairs, joint targets) acts on x directly with the
/// constant as an offset read at run time: the same force and energy, two coordinates fewer to
/// evaluate, and the constant's handle still moves it.
fn fold_constant_offsets(declared: &mut [DeclaredComponent], graph: &CoordinateGraph) {
    for d in declared {
        let eligible = matches!(
            d.component,
            Component::ReluSpring { .. }
                | Component::LinearSpring {
                    stiffness: Gain::Scalar(_),
                    ..
                }
        );
        if let (true, Coordinate::Difference { .. }) = (eligible, graph.declared[d.coord].2) {
            let (a, b) = (graph.inputs[d.coord][0], graph.inputs[d.coord][1]);
            if matches!(graph.declared[b].2, Coordinate::Constant { value } if value.len() == 1) && a != b {
                d.offset = Some(b);
                d.coord = a;
            }
        }
    }
}

/// The compiled components (all, in declaration order) and the ones a step evaluates.
pub(super) struct ComponentPlan {
    pub components: Vec<ComponentInfo>,
    /// Indices of the virtual and system components, less the folded gravity compensators.
    pub active: Vec<usize>,
}

impl ComponentPlan {
    /// Validates each component against its coordinate and appends its parameters to the
    /// layout (after the coordinates' constants).
    pub fn compile(declared: &[DeclaredComponent], coordinates: &mut CoordinatePlan) -> Result<Self> {
        let CoordinatePlan {
            coords, new_index, layout, ..
        } = coordinates;
        let mut components = Vec::with_capacity(declared.len());
        for d in declared {
            let offset = d.offset.map(|b| match coords[new_index[b]].op {
                CoordOp::Constant { param } => param,
                _ => unreachable!("offsets are constants"),
            });
            components.push(compile_component(
                &d.name,
                d.side,
                &d.component,
                new_index[d.coord],
                offset,
                coords,
                &mut layout.params,
            )?);
        }
        let mut active: Vec<usize> = (0..components.len()).filter(|&i| components[i].side != Side::Robot).collect();
        fold_gravity_compensation(&mut components, &mut active, &layout.params);
        Ok(ComponentPlan { components, active })
    }
}

/// Folds each gravity compensator that exactly cancels a point mass's weight (same coordinate,
/// same mass) into that mass, which then feels no gravity: F = m α instead of
/// m (α − g) + m g, and no potential energy instead of −m gᵀz + m gᵀz. The compensator stays in
/// the model (names, counts) but is no longer evaluated.
fn fold_gravity_compensation(components: &mut [ComponentInfo], active: &mut Vec<usize>, params: &[f64]) {
    let mut folded = vec![false; components.len()];
    for &gc in active.iter() {
        if !matches!(components[gc].kind, ComponentKind::GravityCompensator) {
            continue;
        }
        let (coord, mass) = (components[gc].coord, params[components[gc].param]);
        let partner = active.iter().copied().find(|&pm| {
            matches!(components[pm].kind, ComponentKind::PointMass)
                && !components[pm].weightless
                && components[pm].coord == coord
                && params[components[pm].param] == mass
        });
        if let Some(pm) = partner {
            components[pm].weightless = true;
            folded[gc] = true;
        }
    }
    active.retain(|&c| !folded[c]);
}

/// Validates component `name` against its coordinate `coords[coord]` and appends its
/// parameters to `params`.
fn compile_component(
    name: &str,
    side: Side,
    c: &Component,
    coord: usize,
    offset: Option<usize>,
    coords: &[CoordInfo],
    params: &mut Vec<f64>,
) -> Result<ComponentInfo> {
    let checks = Checks {
        item: describe("component", name),
        coord: &coords[coord],
    };
    if side == Side::System && c.is_inertance() {
        return Err(checks.invalid("inertances belong to the virtual mechanism; system-level components must be springs or dampers".into()));
    }
    let param = params.len();
    let kind = component_kind(c, &checks, offset, params)?;
    Ok(ComponentInfo {
        name: name.to_owned(),
        side,
        coord,
        param,
        kind,
        mass_scatter: (0, 0),
        rigid_body: false,
        weightless: false,
    })
}

/// The checks of one component against its coordinate; the messages name the component.
struct Checks<'a> {
    item: String,
    coord: &'a CoordInfo,
}

impl Checks<'_> {
    fn invalid(&self, message: String) -> Error {
        Error::invalid(self.item.clone(), message)
    }

    /// Springs need a configuration (not an angular velocity).
    fn configuration(&self) -> Result<()> {
        if self.coord.has_configuration {
            Ok(())
        } else {
            Err(self.invalid(format!("coordinate '{}' has no configuration; a spring needs one", self.coord.name)))
        }
    }

    fn len3(&self, what: &str) -> Result<()> {
        if self.coord.len == 3 {
            Ok(())
        } else {
            Err(self.invalid(format!(
                "{what} needs a 3-D coordinate, '{}' has length {}",
                self.coord.name, self.coord.len
            )))
        }
    }

    fn positive(&self, what: &str, v: f64) -> Result<()> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(format!("{what} must be finite and > 0, got {v}")))
        }
    }

    fn non_negative(&self, what: &str, v: f64) -> Result<()> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(format!("{what} must be finite and ≥ 0, got {v}")))
        }
    }

    /// A gain must be positive semi-definite; a diagonal or matrix one needs a 3-D coordinate.
    fn gain(&self, what: &str, g: &Gain) -> Result<()> {
        g.check_psd().map_err(|m| self.invalid(format!("{what} {m}")))?;
        if !matches!(g, Gain::Scalar(_)) {
            self.len3(&format!("a diagonal or matrix {what}"))?;
        }
        Ok(())
    }
}

/// Appends a gain's parameter slots.
fn push_gain(params: &mut Vec<f64>, g: &Gain) {
    let start = params.len();
    params.resize(start + g.slots(), 0.0);
    g.write(&mut params[start..]);
}

/// Validates one component's parameters, appends them to `params` and returns its compiled
/// kind.
fn component_kind(c: &Component, checks: &Checks, offset: Option<usize>, params: &mut Vec<f64>) -> Result<ComponentKind> {
    Ok(match c {
        Component::LinearSpring { stiffness, .. } => {
            checks.configuration()?;
            checks.gain("stiffness", stiffness)?;
            push_gain(params, stiffness);
            ComponentKind::LinearSpring {
                gain: stiffness.layout(),
                offset,
            }
        }
        Component::TanhSpring { stiffness, width, .. } => {
            checks.configuration()?;
            checks.non_negative("stiffness", *stiffness)?;
            checks.positive("width", *width)?;
            params.extend([*stiffness, *width]);
            ComponentKind::TanhSpring
        }
        Component::GaussianSpring { stiffness, width, .. } => {
            checks.configuration()?;
            if !stiffness.is_finite() {
                return Err(checks.invalid(format!("stiffness must be finite, got {stiffness}")));
            }
            checks.positive("width", *width)?;
            params.extend([*stiffness, *width]);
            ComponentKind::GaussianSpring
        }
        Component::ReluSpring { stiffness, flipped, .. } => {
            checks.configuration()?;
            checks.non_negative("stiffness", *stiffness)?;
            params.push(*stiffness);
            ComponentKind::ReluSpring { flipped: *flipped, offset }
        }
        Component::GravityCompensator { mass, .. } => {
            checks.configuration()?;
            checks.len3("a gravity compensator")?;
            checks.non_negative("mass", *mass)?;
            params.push(*mass);
            ComponentKind::GravityCompensator
        }
        Component::LinearDamper { damping, .. } => {
            checks.gain("damping", damping)?;
            push_gain(params, damping);
            ComponentKind::LinearDamper { gain: damping.layout() }
        }
        Component::TanhDamper { max_force, width, .. } => {
            checks.non_negative("max_force", *max_force)?;
            checks.positive("width", *width)?;
            params.extend([*max_force, *width]);
            ComponentKind::TanhDamper
        }
        Component::RectifiedDamper {
            damping,
            lower,
            upper,
            flipped,
            diodic,
            ..
        } => {
            checks.configuration()?;
            checks.non_negative("damping", *damping)?;
            if !(lower.is_finite() && upper.is_finite() && upper > lower) {
                return Err(checks.invalid(format!("bounds must be finite with upper > lower, got ({lower}, {upper})")));
            }
            params.extend([*damping, *lower, *upper]);
            ComponentKind::RectifiedDamper {
                flipped: *flipped,
                diodic: *diodic,
            }
        }
        Component::ExponentialDamper { damping, decay, .. } => {
            checks.configuration()?;
            checks.gain("damping", damping)?;
            checks.non_negative("decay", *decay)?;
            push_gain(params, damping);
            params.push(*decay);
            ComponentKind::ExponentialDamper { gain: damping.layout() }
        }
        Component::PointMass { mass, .. } => {
            checks.configuration()?;
            checks.len3("a point mass")?;
            checks.positive("mass", *mass)?;
            params.push(*mass);
            ComponentKind::PointMass
        }
        Component::Inertia { inertia, .. } => {
            let CoordOp::FrameAngularVelocity { frame } = checks.coord.op else {
                return Err(checks.invalid(format!("coordinate '{}' must be a frame angular velocity", checks.coord.name)));
            };
            Gain::Matrix(*inertia)
                .check_psd()
                .map_err(|m| checks.invalid(format!("inertia {m}")))?;
            push_gain(params, &Gain::Matrix(*inertia));
            ComponentKind::Inertia { frame }
        }
        Component::LinearInerter { inertance, .. } => {
            checks.positive("inertance", *inertance)?;
            params.push(*inertance);
            ComponentKind::LinearInerter
        }
    })
}

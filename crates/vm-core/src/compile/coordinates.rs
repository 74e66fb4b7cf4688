//! The coordinate pass: the coordinate DAG of all three parts resolved by full name and
//! checked for cycles, put in evaluation order (the active coordinates first, in layers of one
//! kind) and laid out: buffer offsets, Jacobian patterns and column maps, parameters, shapes.

use std::collections::HashMap;

use super::components::DeclaredComponent;
use super::tree::Tree;
use super::{describe, full_name};
use crate::component::Side;
use crate::coordinate::{CoordInfo, CoordOp, Coordinate, MAX_COORDINATE_LEN};
use crate::error::{Error, Result};
use crate::shape::{compile_shape, HullGeometry, ShapeState};
use crate::system::System;

/// The declared coordinates of robot, virtual mechanism and system (in that order), by full
/// name, with their input edges resolved.
pub(super) struct CoordinateGraph<'s> {
    /// (full name, declaring part, definition).
    pub declared: Vec<(String, Side, &'s Coordinate)>,
    pub ids: HashMap<String, usize>,
    /// Each coordinate's inputs (indices into `declared`).
    pub inputs: Vec<Vec<usize>>,
    /// A topological order: inputs before their users.
    order: Vec<usize>,
}

impl<'s> CoordinateGraph<'s> {
    /// Resolves names and input edges; rejects duplicates, unknown inputs and cycles.
    pub fn declare(system: &'s System) -> Result<Self> {
        let mut declared: Vec<(String, Side, &Coordinate)> = Vec::new();
        for (side, list) in [
            (Side::Robot, &system.robot.coordinates),
            (Side::Virtual, &system.virtual_mechanism.coordinates),
            (Side::System, &system.coordinates),
        ] {
            for (name, c) in list {
                declared.push((full_name(side, name), side, c));
            }
        }
        let mut ids: HashMap<String, usize> = HashMap::new();
        for (i, (name, _, _)) in declared.iter().enumerate() {
            if ids.insert(name.clone(), i).is_some() {
                return Err(Error::Duplicate {
                    kind: "coordinate",
                    name: name.clone(),
                });
            }
        }
        let mut graph = CoordinateGraph {
            declared,
            ids,
            inputs: Vec::new(),
            order: Vec::new(),
        };
        graph.inputs = graph.resolve_inputs()?;
        graph.order = topological_order(&graph.declared, &graph.inputs)?;
        Ok(graph)
    }

    /// The declared full names, for "did you mean" hints.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.declared.iter().map(|d| d.0.as_str())
    }

    fn resolve_inputs(&self) -> Result<Vec<Vec<usize>>> {
        let mut inputs: Vec<Vec<usize>> = Vec::with_capacity(self.declared.len());
        for (name, side, c) in &self.declared {
            let mut edges = Vec::new();
            for input in c.inputs() {
                let full = full_name(*side, input);
                match self.ids.get(&full) {
                    Some(&i) => edges.push(i),
                    None => return Err(Error::unknown(describe("coordinate", name), "coordinate", &full, self.names())),
                }
            }
            inputs.push(edges);
        }
        Ok(inputs)
    }

    /// The evaluation order: first the active coordinates (everything a virtual or system
    /// component depends on), then the rest.
    pub fn evaluation_order(&self, components: &[DeclaredComponent]) -> EvaluationOrder {
        let n = self.declared.len();
        let mut active = vec![false; n];
        let mut stack: Vec<usize> = components.iter().filter(|c| c.side != Side::Robot).map(|c| c.coord).collect();
        stack.extend(components.iter().filter(|c| c.side != Side::Robot).filter_map(|c| c.offset));
        while let Some(i) = stack.pop() {
            if !active[i] {
                active[i] = true;
                stack.extend(self.inputs[i].iter().copied());
            }
        }
        // Evaluate in layers of equal depth (inputs are always shallower), each layer grouped by
        // kind: the step's dispatch then runs long stretches of the same operation, which the
        // branch predictor follows (mixed kinds cost an indirect mispredict per coordinate).
        let mut depth = vec![0usize; n];
        for &i in &self.order {
            depth[i] = self.inputs[i].iter().map(|&k| depth[k] + 1).max().unwrap_or(0);
        }
        let layered = |keep: &dyn Fn(usize) -> bool| {
            let mut part: Vec<usize> = self.order.iter().copied().filter(|&i| keep(i)).collect();
            part.sort_by_key(|&i| (depth[i], coordinate_rank(self.declared[i].2)));
            part
        };
        let mut order = layered(&|i| active[i]);
        let n_active = order.len();
        order.extend(layered(&|i| !active[i]));
        let mut new_index = vec![0usize; n];
        for (k, &i) in order.iter().enumerate() {
            new_index[i] = k;
        }
        EvaluationOrder {
            order,
            n_active,
            new_index,
        }
    }
}

/// Where each declared coordinate is evaluated.
pub(super) struct EvaluationOrder {
    /// Declared indices in evaluation order.
    order: Vec<usize>,
    /// The active coordinates are `order[..n_active]`.
    n_active: usize,
    /// Declared index → evaluation index.
    new_index: Vec<usize>,
}

/// The compiled coordinates, in evaluation order, and the model's buffer layout.
pub(super) struct CoordinatePlan {
    pub coords: Vec<CoordInfo>,
    /// The active coordinates are `coords[..n_active]`.
    pub n_active: usize,
    /// Declared index → index into `coords`.
    pub new_index: Vec<usize>,
    pub layout: Layout,
}

impl CoordinatePlan {
    /// Validates and lays out every coordinate in evaluation order (inputs are compiled first).
    pub fn compile(tree: &Tree, graph: &CoordinateGraph, order: EvaluationOrder) -> Result<Self> {
        let mut layout = Layout::default();
        let mut coords: Vec<CoordInfo> = Vec::with_capacity(graph.declared.len());
        for &i in &order.order {
            let (name, side, c) = &graph.declared[i];
            let inputs = Inputs {
                declared: &graph.inputs[i],
                new_index: &order.new_index,
                compiled: &coords,
            };
            let info = compile_coordinate(tree, name, *side, c, inputs, &mut layout)?;
            coords.push(info);
        }
        Ok(CoordinatePlan {
            coords,
            n_active: order.n_active,
            new_index: order.new_index,
            layout,
        })
    }
}

/// Where the model's flat arrays stand while coordinates and components are laid out (the
/// fields of the same names in [`crate::Model`]).
#[derive(Default)]
pub(super) struct Layout {
    pub col_index: Vec<usize>,
    pub col_map: Vec<usize>,
    pub slice_indices: Vec<usize>,
    pub z_len: usize,
    pub jac_len: usize,
    pub params: Vec<f64>,
    pub shapes: Vec<ShapeState>,
    pub hulls: Vec<HullGeometry>,
}

impl Layout {
    /// Stores, for each column of `from`, its position in `to` (a superset); returns the offset.
    fn push_map(&mut self, from: &[usize], to: &[usize]) -> usize {
        let offset = self.col_map.len();
        for d in from {
            self.col_map.push(to.binary_search(d).expect("pattern is a subset of its union"));
        }
        offset
    }

    /// The Jacobian pattern (sorted dofs) of a compiled coordinate.
    fn pattern(&self, c: &CoordInfo) -> Vec<usize> {
        self.col_index[c.cols.0..c.cols.1].to_vec()
    }
}

/// The already compiled inputs of the coordinate being compiled.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    /// Declared indices of the inputs.
    declared: &'a [usize],
    new_index: &'a [usize],
    compiled: &'a [CoordInfo],
}

impl<'a> Inputs<'a> {
    /// Input `k`, compiled.
    fn info(&self, k: usize) -> &'a CoordInfo {
        &self.compiled[self.new_index[self.declared[k]]]
    }
    /// The evaluation index of input `k`.
    fn index(&self, k: usize) -> usize {
        self.new_index[self.declared[k]]
    }
}

/// What compiling one coordinate's operation gives: its length, Jacobian pattern (sorted dofs)
/// and operation.
struct Compiled {
    len: usize,
    pattern: Vec<usize>,
    op: CoordOp,
    has_configuration: bool,
}

impl Compiled {
    fn new(len: usize, pattern: Vec<usize>, op: CoordOp) -> Self {
        Compiled {
            len,
            pattern,
            op,
            has_configuration: true,
        }
    }
}

fn compile_coordinate(tree: &Tree, name: &str, side: Side, c: &Coordinate, inputs: Inputs, layout: &mut Layout) -> Result<CoordInfo> {
    let item = describe("coordinate", name);
    let compiled = match c {
        Coordinate::FrameOrigin { frame } => {
            let f = tree.resolve_frame(side, frame, name)?;
            Compiled::new(3, tree.frame_support(f).to_vec(), CoordOp::FrameOrigin { frame: f })
        }
        Coordinate::FramePoint { frame, point } => {
            let f = tree.resolve_frame(side, frame, name)?;
            if !point.iter().all(|v| v.is_finite()) {
                return Err(Error::invalid(item, "point must be finite"));
            }
            Compiled::new(3, tree.frame_support(f).to_vec(), CoordOp::FramePoint { frame: f, point: *point })
        }
        Coordinate::FrameAngularVelocity { frame } => {
            let f = tree.resolve_frame(side, frame, name)?;
            Compiled {
                has_configuration: false,
                ..Compiled::new(3, tree.frame_support(f).to_vec(), CoordOp::FrameAngularVelocity { frame: f })
            }
        }
        Coordinate::JointSubspace { joint } => {
            let full = full_name(side, joint);
            let j = *tree
                .joint_ids
                .get(&full)
                .ok_or_else(|| Error::unknown(item.clone(), "joint", &full, tree.joints.iter().map(|j| j.name.as_str())))?;
            let dof = tree.joints[j]
                .dof
                .ok_or_else(|| Error::invalid(item.clone(), format!("joint '{full}' is rigid (no degree of freedom)")))?;
            Compiled::new(1, vec![dof], CoordOp::JointSubspace { dof })
        }
        Coordinate::Constant { value } => {
            if value.is_empty() || value.len() > MAX_COORDINATE_LEN || !value.iter().all(|v| v.is_finite()) {
                return Err(Error::invalid(
                    item,
                    format!("constant must have 1..={MAX_COORDINATE_LEN} finite values"),
                ));
            }
            let param = layout.params.len();
            layout.params.extend_from_slice(value);
            Compiled::new(value.len(), vec![], CoordOp::Constant { param })
        }
        Coordinate::Difference { .. } | Coordinate::Sum { .. } | Coordinate::Stack { .. } => compile_pair(c, &item, inputs, layout)?,
        Coordinate::Slice { indices, .. } => {
            let s = inputs.info(0);
            if indices.is_empty() || indices.iter().any(|&i| i >= s.len) {
                return Err(Error::invalid(
                    item,
                    format!("slice indices {indices:?} out of range for '{}' of length {}", s.name, s.len),
                ));
            }
            let offset = layout.slice_indices.len();
            layout.slice_indices.extend_from_slice(indices);
            let op = CoordOp::Slice {
                source: inputs.index(0),
                indices: offset,
            };
            Compiled {
                has_configuration: s.has_configuration,
                ..Compiled::new(indices.len(), layout.pattern(s), op)
            }
        }
        Coordinate::Norm { .. } => {
            let s = inputs.info(0);
            need_configuration(&item, s)?;
            Compiled::new(1, layout.pattern(s), CoordOp::Norm { source: inputs.index(0) })
        }
        Coordinate::Rotated { frame, .. } => {
            let s = inputs.info(0);
            need_configuration(&item, s)?;
            need_len3(&item, "source", s)?;
            let f = tree.resolve_frame(side, frame, name)?;
            let ps = layout.pattern(s);
            let pf = tree.frame_support(f).to_vec();
            let pattern = union(&ps, &pf);
            let map_source = layout.push_map(&ps, &pattern);
            let map_frame = layout.push_map(&pf, &pattern);
            let op = CoordOp::Rotated {
                source: inputs.index(0),
                frame: f,
                map_source,
                map_frame,
            };
            Compiled::new(3, pattern, op)
        }
        Coordinate::ShapeDistance { shape, pose, .. } => {
            let p = inputs.info(0);
            need_configuration(&item, p)?;
            need_len3(&item, "point", p)?;
            let state = compile_shape(shape, *pose, &mut layout.hulls, &item)?;
            let index = layout.shapes.len();
            layout.shapes.push(state);
            let op = CoordOp::ShapeDistance {
                point: inputs.index(0),
                shape: index,
            };
            Compiled::new(1, layout.pattern(p), op)
        }
    };
    let Compiled {
        len,
        pattern,
        op,
        has_configuration,
    } = compiled;
    if len > MAX_COORDINATE_LEN {
        return Err(Error::invalid(item, format!("length {len} exceeds {MAX_COORDINATE_LEN}")));
    }
    let cols_start = layout.col_index.len();
    layout.col_index.extend_from_slice(&pattern);
    let info = CoordInfo {
        name: name.to_owned(),
        len,
        has_configuration,
        z: layout.z_len,
        jac: layout.jac_len,
        cols: (cols_start, layout.col_index.len()),
        op,
        needs_jacobian: false,
    };
    layout.z_len += len;
    layout.jac_len += len * pattern.len();
    Ok(info)
}

/// A difference, sum or stack of two coordinates: the union of their patterns, with maps from
/// each input's columns into it.
fn compile_pair(c: &Coordinate, item: &str, inputs: Inputs, layout: &mut Layout) -> Result<Compiled> {
    let (a, b) = (inputs.info(0), inputs.info(1));
    let stack = matches!(c, Coordinate::Stack { .. });
    let mut has_configuration = true;
    if !stack {
        need_configuration(item, a)?;
        need_configuration(item, b)?;
        if a.len != b.len {
            return Err(Error::invalid(
                item,
                format!("inputs '{}' ({}) and '{}' ({}) differ in length", a.name, a.len, b.name, b.len),
            ));
        }
    } else {
        has_configuration = a.has_configuration && b.has_configuration;
    }
    let len = if stack { a.len + b.len } else { a.len };
    let pa = layout.pattern(a);
    let pb = layout.pattern(b);
    let pattern = union(&pa, &pb);
    let map_a = layout.push_map(&pa, &pattern);
    let map_b = layout.push_map(&pb, &pattern);
    let (a, b) = (inputs.index(0), inputs.index(1));
    let op = match c {
        Coordinate::Difference { .. } => CoordOp::Difference { a, b, map_a, map_b },
        Coordinate::Sum { .. } => CoordOp::Sum { a, b, map_a, map_b },
        _ => CoordOp::Stack { a, b, map_a, map_b },
    };
    Ok(Compiled {
        has_configuration,
        ..Compiled::new(len, pattern, op)
    })
}

/// Input `ci` of coordinate `item` must have a configuration (not be an angular velocity).
fn need_configuration(item: &str, ci: &CoordInfo) -> Result<()> {
    if ci.has_configuration {
        Ok(())
    } else {
        Err(Error::invalid(
            item,
            format!("input '{}' has no configuration (an angular velocity)", ci.name),
        ))
    }
}

/// Input `ci` (the `what` of coordinate `item`) must be 3-D.
fn need_len3(item: &str, what: &str, ci: &CoordInfo) -> Result<()> {
    if ci.len == 3 {
        Ok(())
    } else {
        Err(Error::invalid(
            item,
            format!("{what} '{}' must have length 3, has {}", ci.name, ci.len),
        ))
    }
}

fn union(a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut u: Vec<usize> = a.iter().chain(b).copied().collect();
    u.sort_unstable();
    u.dedup();
    u
}

/// Groups coordinates of one kind together in the evaluation order.
fn coordinate_rank(c: &Coordinate) -> u8 {
    match c {
        Coordinate::FrameOrigin { .. } => 0,
        Coordinate::FramePoint { .. } => 1,
        Coordinate::FrameAngularVelocity { .. } => 2,
        Coordinate::JointSubspace { .. } => 3,
        Coordinate::Constant { .. } => 4,
        Coordinate::Difference { .. } => 5,
        Coordinate::Sum { .. } => 6,
        Coordinate::Stack { .. } => 7,
        Coordinate::Slice { .. } => 8,
        Coordinate::Norm { .. } => 9,
        Coordinate::Rotated { .. } => 10,
        Coordinate::ShapeDistance { .. } => 11,
    }
}
/// Depth-first topological order of the coordinate DAG (inputs before users).
fn topological_order(declared: &[(String, Side, &Coordinate)], inputs: &[Vec<usize>]) -> Result<Vec<usize>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Visiting,
        Done,
    }
    let mut mark = vec![Mark::New; declared.len()];
    let mut order = Vec::with_capacity(declared.len());
    for start in 0..declared.len() {
        if mark[start] != Mark::New {
            continue;
        }
        // Iterative DFS: (node, next input to visit).
        let mut stack = vec![(start, 0usize)];
        mark[start] = Mark::Visiting;
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            if let Some(&child) = inputs[node].get(*next) {
                *next += 1;
                match mark[child] {
                    Mark::New => {
                        mark[child] = Mark::Visiting;
                        stack.push((child, 0));
                    }
                    Mark::Visiting => {
                        return Err(Error::CoordinateCycle {
                            name: declared[child].0.clone(),
                        })
                    }
                    Mark::Done => {}
                }
            } else {
                mark[node] = Mark::Done;
                order.push(node);
                stack.pop();
            }
        }
    }
    Ok(order)
}

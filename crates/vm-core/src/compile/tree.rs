//! The tree pass: both mechanisms' frames and joints, checked to form one tree each, the
//! degrees of freedom numbered and each frame's supporting dofs listed.

use std::collections::HashMap;

use super::{describe, full_name};
use crate::component::Side;
use crate::error::{Error, Result};
use crate::joint::{Joint, JointKind};
use crate::math::Vec3;
use crate::mechanism::Mechanism;
use crate::model::{FrameInfo, JointInfo, JointOp};
use crate::system::System;

/// The frames and joints of both mechanisms, robot first (the fields of the same names in
/// [`crate::Model`]).
#[derive(Default)]
pub(super) struct Tree {
    pub frames: Vec<FrameInfo>,
    pub joints: Vec<JointInfo>,
    /// Joint indices, every parent frame before its children.
    pub walk: Vec<usize>,
    pub frame_ids: HashMap<String, usize>,
    pub joint_ids: HashMap<String, usize>,
    /// Joint of each global dof.
    pub dof_joint: Vec<usize>,
    pub support: Vec<usize>,
    pub n_robot_dof: usize,
    pub n_virtual_dof: usize,
}

impl Tree {
    /// Both mechanisms' trees, their dofs and supports.
    pub fn build(system: &System) -> Result<Tree> {
        let mut tree = Tree::default();
        tree.add_mechanism(Side::Robot, &system.robot)?;
        tree.add_mechanism(Side::Virtual, &system.virtual_mechanism)?;
        tree.number_dofs();
        tree.compute_supports();
        Ok(tree)
    }

    /// The sorted global dofs that move `frame`.
    pub fn frame_support(&self, frame: usize) -> &[usize] {
        let (a, b) = self.frames[frame].support;
        &self.support[a..b]
    }

    /// The index of frame `name` referenced from `side` by coordinate `item`.
    pub fn resolve_frame(&self, side: Side, name: &str, item: &str) -> Result<usize> {
        let full = full_name(side, name);
        self.frame_ids.get(&full).copied().ok_or_else(|| {
            Error::unknown(
                describe("coordinate", item),
                "frame",
                &full,
                self.frames.iter().map(|f| f.name.as_str()),
            )
        })
    }

    /// Adds one mechanism's frames and joints, checking that they form a tree.
    fn add_mechanism(&mut self, side: Side, mech: &Mechanism) -> Result<()> {
        let root = self.frames.len();
        let first_joint = self.joints.len();
        self.add_frames(side, mech)?;
        for (name, joint) in &mech.joints {
            self.add_joint(side, mech, root, name, joint)?;
        }
        self.check_connected(mech, root)?;
        self.extend_walk(root, first_joint);
        Ok(())
    }

    fn add_frames(&mut self, side: Side, mech: &Mechanism) -> Result<()> {
        for name in &mech.frames {
            let full = full_name(side, name);
            if self.frame_ids.insert(full.clone(), self.frames.len()).is_some() {
                return Err(Error::Duplicate { kind: "frame", name: full });
            }
            self.frames.push(FrameInfo {
                name: full,
                side,
                parent_joint: None,
                support: (0, 0),
            });
        }
        Ok(())
    }

    /// Adds joint `name` of `mech` (whose root frame is `root`): its frames resolved, the tree
    /// shape so far checked, its origin, motion and limits validated.
    fn add_joint(&mut self, side: Side, mech: &Mechanism, root: usize, name: &str, joint: &Joint) -> Result<()> {
        let full = full_name(side, name);
        let item = describe("joint", &full);
        let lookup = |frame: &str, ids: &HashMap<String, usize>| -> Result<usize> {
            let f = full_name(side, frame);
            ids.get(&f).copied().ok_or_else(|| {
                let candidates: Vec<String> = mech.frames.iter().map(|s| full_name(side, s)).collect();
                Error::unknown(item.clone(), "frame", &f, candidates.iter().map(String::as_str))
            })
        };
        let parent = lookup(&joint.parent, &self.frame_ids)?;
        let child = lookup(&joint.child, &self.frame_ids)?;
        if self.joint_ids.insert(full.clone(), self.joints.len()).is_some() {
            return Err(Error::Duplicate { kind: "joint", name: full });
        }
        let tree_error = |message: String| Error::NotATree {
            mechanism: mech.name.clone(),
            message,
        };
        if parent == child {
            return Err(tree_error(format!("{item} connects frame '{}' to itself", joint.child)));
        }
        if child == root {
            return Err(tree_error(format!("{item} makes the root frame '{}' a child", joint.child)));
        }
        if let Some(other) = self.frames[child].parent_joint {
            return Err(tree_error(format!(
                "frame '{}' has two parent joints: '{}' and '{}'",
                joint.child, self.joints[other].name, full
            )));
        }
        let origin = joint.origin;
        if !origin.rotation.iter().chain(origin.translation.iter()).all(|v| v.is_finite()) {
            return Err(Error::invalid(item, "origin must be finite"));
        }
        let op = joint_op(&joint.kind, &item)?;
        if let Some(l) = joint.limits {
            if l.lower > l.upper || l.lower.is_nan() || l.upper.is_nan() {
                return Err(Error::invalid(item, format!("limit lower {} > upper {}", l.lower, l.upper)));
            }
        }
        self.frames[child].parent_joint = Some(self.joints.len());
        self.joints.push(JointInfo {
            name: full,
            parent,
            child,
            origin,
            op,
            dof: None,
            limits: joint.limits,
        });
        Ok(())
    }

    /// Every frame of `mech` (from `root` on) must reach the root; walking up from a frame on a
    /// cycle never does.
    fn check_connected(&self, mech: &Mechanism, root: usize) -> Result<()> {
        for f in root..self.frames.len() {
            let mut current = f;
            let mut steps = 0;
            while let Some(j) = self.frames[current].parent_joint {
                current = self.joints[j].parent;
                steps += 1;
                if steps > self.frames.len() {
                    return Err(Error::NotATree {
                        mechanism: mech.name.clone(),
                        message: format!("cycle through frame '{}'", mech.frames[f - root]),
                    });
                }
            }
            if current != root {
                return Err(Error::NotATree {
                    mechanism: mech.name.clone(),
                    message: format!(
                        "frame '{}' is not connected to the root frame '{}'",
                        mech.frames[current - root],
                        mech.frames[0]
                    ),
                });
            }
        }
        Ok(())
    }

    /// Appends the joints from `first_joint` on to the walk: level by level from `root` (every
    /// parent before its children); within a level, joints of one kind together, so the
    /// kinematics' dispatch predicts well.
    fn extend_walk(&mut self, root: usize, first_joint: usize) {
        let mut level = vec![root];
        while !level.is_empty() {
            let mut joints: Vec<usize> = (first_joint..self.joints.len())
                .filter(|&j| level.contains(&self.joints[j].parent))
                .collect();
            joints.sort_by_key(|&j| match self.joints[j].op {
                JointOp::Rigid => 0,
                JointOp::Revolute { .. } => 1,
                JointOp::Prismatic { .. } => 2,
                JointOp::Rail { .. } => 3,
            });
            level = joints.iter().map(|&j| self.joints[j].child).collect();
            self.walk.extend(joints);
        }
    }

    /// Degrees of freedom: robot joints first, then virtual ones, each in insertion order.
    fn number_dofs(&mut self) {
        let mut n_dof = [0usize; 2];
        for (j, joint) in self.joints.iter_mut().enumerate() {
            if !matches!(joint.op, JointOp::Rigid) {
                let side = self.frames[joint.child].side;
                joint.dof = Some(self.dof_joint.len());
                self.dof_joint.push(j);
                n_dof[(side == Side::Virtual) as usize] += 1;
            }
        }
        (self.n_robot_dof, self.n_virtual_dof) = (n_dof[0], n_dof[1]);
    }

    fn compute_supports(&mut self) {
        for f in 0..self.frames.len() {
            let start = self.support.len();
            let mut current = f;
            while let Some(j) = self.frames[current].parent_joint {
                if let Some(d) = self.joints[j].dof {
                    self.support.push(d);
                }
                current = self.joints[j].parent;
            }
            self.support[start..].sort_unstable();
            self.frames[f].support = (start, self.support.len());
        }
    }
}

/// A joint's compiled motion: axes normalised, rail scaling checked.
fn joint_op(kind: &JointKind, item: &str) -> Result<JointOp> {
    Ok(match kind {
        JointKind::Rigid => JointOp::Rigid,
        JointKind::Revolute { axis } => JointOp::Revolute {
            axis: unit_axis(axis, item)?,
        },
        JointKind::Prismatic { axis } => JointOp::Prismatic {
            axis: unit_axis(axis, item)?,
        },
        JointKind::Rail { spline, scaling } => {
            if *scaling <= 0.0 || !scaling.is_finite() {
                return Err(Error::invalid(item, format!("rail scaling must be positive, got {scaling}")));
            }
            JointOp::Rail {
                spline: spline.clone(),
                scaling: *scaling,
            }
        }
    })
}

fn unit_axis(axis: &Vec3, item: &str) -> Result<Vec3> {
    let n = axis.norm();
    if !(n.is_finite() && n > 1e-12) {
        return Err(Error::invalid(
            item,
            format!("axis {:?} must be finite and non-zero", axis.as_slice()),
        ));
    }
    Ok(axis / n)
}

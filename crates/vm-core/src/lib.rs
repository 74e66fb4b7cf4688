//! # vm-core: a zero-allocation virtual-mechanism solver
//!
//! Virtual model control builds a controller out of a simulated mechanism — rails, sliding
//! contact points, object models — coupled to a robot by springs and dampers. This crate is the
//! solver: rigid-body trees (possibly from URDF), a DAG of differentiable coordinates, lumped
//! components, and a real-time step that allocates nothing.
//!
//! The design follows the model/data split of MuJoCo and Pinocchio:
//! 1. **Build** a [`Mechanism`] (string-keyed frames, joints, coordinates, components) for the
//!    robot and one for the virtual mechanism, and couple them in a [`System`].
//! 2. **Compile** it once into an immutable [`Model`]: names become indices, Jacobian patterns
//!    and buffer offsets are fixed, the sparse mass-matrix factorisation is analysed.
//! 3. **Run** functions of `(&Model, &mut Data)`: [`forward_dynamics`], [`step`],
//!    [`control_step`]. A [`Data`] holds every buffer; after [`Data::new`] nothing allocates.
//!
//! Semantics mirror VMRobotControl.jl (the framework the thesis used), with its known bugs fixed;
//! see `docs/design/vm-framework.md` (repository root). Units are SI throughout.
//!
//! ```
//! use vm_core::*;
//! // A 1-DoF pendulum: a 1 kg point mass 0.5 m from a revolute joint.
//! let mut vm = Mechanism::new("pendulum", "world");
//! vm.add_frame("link");
//! vm.add_joint("hinge", Joint::new("world", "link", JointKind::revolute(Vec3::x())));
//! vm.add_coordinate("bob", Coordinate::frame_point("link", Vec3::new(0.0, 0.0, -0.5)));
//! vm.add_component("bob mass", Component::point_mass("bob", 1.0));
//! let model = System::virtual_only("demo", vm).compile().unwrap();
//! let mut data = Data::new(&model);
//! data.q_mut()[0] = 0.1;
//! for _ in 0..100 {
//!     step(&model, &mut data).unwrap(); // one 0.8 ms step (the default settings)
//! }
//! // It swings as a pendulum: θ(t) = 0.1 cos(ωt), ω = √(g/l), here at t = 0.08 s (it falls
//! // 6.2 mrad), to within the default semi-implicit Euler's first-order phase error
//! // ≈ 0.1·sin(ωt)·ω·dt/2 = 6e-5 rad.
//! let omega = (9.81f64 / 0.5).sqrt();
//! let exact = 0.1 * (omega * 0.08).cos();
//! assert!((data.q()[0] - exact).abs() < 1e-4, "{} vs {exact}", data.q()[0]);
//! ```
#![warn(missing_docs)]

mod compile;
pub mod component;
pub mod coordinate;
pub mod data;
pub mod dynamics;
pub mod error;
pub mod handle;
pub mod integrator;
pub mod joint;
mod kernel_run;
pub mod kinematics;
pub mod math;
pub mod mechanism;
pub mod model;
pub mod settings;
pub mod shape;
pub mod sparse;
pub mod spline;
pub mod system;
pub mod text_file;
pub mod urdf;

pub use component::{Component, Gain, GainLayout, Side};
pub use coordinate::{Coordinate, MAX_COORDINATE_LEN, NORM_EPSILON};
pub use data::{Data, Energy};
pub use dynamics::{dense_mass_matrix, forward_dynamics, generalized_forces, mass_matrix, solve_accelerations};
pub use error::{Error, Result};
pub use handle::{BoundsHandle, ConstantHandle, GainHandle, JointOriginHandle, ShapeHandle};
pub use integrator::{control_step, control_step_with, set_robot_state, step};
pub use joint::{Joint, JointKind, JointLimits};
pub use kinematics::{forward_kinematics, update_active_coordinates, update_all};
pub use math::{Mat3, Pose, Vec3};
pub use mechanism::Mechanism;
pub use model::Model;
pub use settings::{Integrator, MassSolver, Settings};
pub use shape::{Shape, ShapeSize};
pub use spline::CubicSpline;
pub use system::{robot, virtual_mechanism, System, ROBOT_PREFIX, VIRTUAL_PREFIX};
pub use urdf::{read_urdf_file, read_urdf_str, resolve_package_uri, PackageDirs, UrdfRobot};

//! # hand-daemon library
//!
//! The daemon's logic lives here so the binary stays thin.
//!
//! Layers, bottom to top (a module only uses those of its own or a lower layer; `python3
//! scripts/module_graph.py crates/hand-daemon/src` finds no cycle):
//!
//! 1. the error type and primitives: [`error`] ([`Error`], the one error type of the set-up and
//!    the subcommands), [`rt`] (clock, absolute-deadline sleep, SCHED_FIFO / CPU pinning),
//!    [`stats`] (timing histograms), [`ring`] (the SPSC queue), [`console`] (stderr and stdout
//!    lines that never block or panic the run);
//! 2. what the threads exchange: [`io`] ([`io::Latest`] slots, [`io::HandPort`], the fault
//!    bits), [`state_record`] (the per-tick record and its taps);
//! 3. the hand ports: [`sim_hand`] (the built-in simulated hand), [`ros`] (ROS 2 DDS: the port
//!    and the run-time commands, over the `hand-ros` crate's messages, `[ros2]` configuration,
//!    node and hand side);
//! 4. configuration, safety and commands: [`config`] (`configs/daemon.toml`), [`safety`] (the
//!    supervisor and the start-up move), [`ports`] (a hand port opened for a run), [`runtime`]
//!    (run-time commands handed to the loop);
//! 5. what the loop feeds: [`recording`] (MCAP record and read), [`shm`] (feature `shm`, on by
//!    default: the state records on iceoryx2);
//! 6. the loop: [`control`] (the tick pipeline, the waiting policy, the I/O loop);
//! 7. the end of a run: [`summary`] (the end-of-run summary and exit statuses);
//! 8. the subcommands: [`cmd`] (`run`, `replay`, `sim`, `fake-hand`, `watch`, `info`).

pub mod cmd;
pub mod config;
pub mod console;
pub mod control;
pub mod error;
pub mod io;
pub mod ports;
pub mod recording;
pub mod ring;
pub mod ros;
pub mod rt;
pub mod runtime;
pub mod safety;
#[cfg(feature = "shm")]
pub mod shm;
pub mod sim_hand;
pub mod state_record;
pub mod stats;
pub mod summary;

pub use error::{Error, Result};

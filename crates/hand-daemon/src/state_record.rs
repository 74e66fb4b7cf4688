//! The per-tick state record and the taps that carry it off the control thread.
//!
//! Every tick the control loop fills one [`StateRecord`] — a fixed-layout `#[repr(C)]` struct
//! with everything the tick read and produced — and pushes a copy into each attached [`Tap`]
//! (a bounded lock-free queue). Consumers (the shared-memory publisher, the MCAP recorder) pop
//! records on their own threads. A full tap drops the record and counts it: a slow or absent
//! consumer never blocks or slows the control thread, and pushing never allocates.
//!
//! The record holds the tick's *inputs* too (clock reading, the joint state it used with its
//! version, the input-fault totals), so a recording of the records replays deterministically.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use vm_grasp::{N_ACTUATORS, N_JOINTS};

use crate::ring::Ring;

/// Layout version of [`StateRecord`]: bump it whenever a field changes (readers check it).
pub const STATE_RECORD_VERSION: u32 = 1;

/// The record's type name for readers in other processes and languages (the iceoryx2
/// payload type name, [`crate::shm`]); it names the layout of [`STATE_RECORD_VERSION`].
pub const STATE_RECORD_TYPE_NAME: &str = "hand_daemon::StateRecord";

/// [`StateRecord::phase`] values.
pub mod phase {
    /// No joint state yet: nothing is sent.
    pub const WAITING: u32 = 0;
    /// Moving from the measured posture to the pre-shape.
    pub const START_UP: u32 = 1;
    /// The grasp controller runs.
    pub const RUNNING: u32 = 2;
    /// `release`: moving back to the pre-shape.
    pub const RELEASING: u32 = 3;
    /// At the pre-shape, waiting for `start`.
    pub const IDLE: u32 = 4;
    /// Names by value.
    pub const NAMES: [&str; 5] = ["waiting", "start-up", "running", "releasing", "idle"];
}

/// One control tick, as published in shared memory and recorded in MCAP.
///
/// Fixed layout (`#[repr(C)]`, no padding: every field is 8 bytes or a pair of 4-byte fields),
/// little-endian on the machines this runs on. Joint arrays are in [`vm_grasp::JOINT_NAMES`]
/// order, actuator arrays in [`vm_grasp::hand::ACTUATOR_JOINTS`] order.
/// Serialised (serde, fields in declaration order) it is the CDR payload of
/// `hand_daemon_msgs/msg/StateRecord` in recordings ([`crate::recording::schemas`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateRecord {
    /// [`STATE_RECORD_VERSION`].
    pub version: u32,
    /// [`phase`] of the loop after this tick.
    pub phase: u32,
    /// Record counter: 1, 2, … one per tick (gaps in a consumer's stream = dropped records).
    pub seq: u64,
    /// Tick number n (solver time = n × period).
    pub tick: u64,
    /// Solver time of the tick (s).
    pub time_s: f64,
    /// The daemon's monotonic clock when the tick ran (s, [`crate::io::now_s`]).
    pub clock_s: f64,
    /// Version of the joint state the tick read (1, 2, … as the I/O thread received them;
    /// 0 = none yet).
    pub measured_version: u64,
    /// Reception time of that joint state on the monotonic clock (s; 0 when none).
    pub measured_stamp_s: f64,
    /// Its joint positions (rad).
    pub measured_q: [f64; N_JOINTS],
    /// Its joint velocities (rad/s).
    pub measured_qd: [f64; N_JOINTS],
    /// The virtual hand's joint positions after the tick (rad).
    pub virtual_q: [f64; N_JOINTS],
    /// Actuator commands after the safety filter (rad; N·m for an effort profile) — the last published ones when this
    /// tick published nothing.
    pub commands: [f64; N_ACTUATORS],
    /// [`crate::io::fault`] bits of this tick.
    pub faults: u32,
    /// 1 when this tick published an output (see the command decimation), else 0.
    pub published: u32,
    /// Total energy of the virtual mechanism (J).
    pub energy_j: f64,
    /// Measured period that ended at this tick (s; 0 for the first).
    pub period_s: f64,
    /// Execution time of the previous tick (s).
    pub exec_s: f64,
    /// Dropped joint-state messages so far, by kind ([`crate::io::InputFault::KINDS`]).
    pub input_faults: [u64; 4],
}

impl Default for StateRecord {
    fn default() -> Self {
        StateRecord {
            version: STATE_RECORD_VERSION,
            phase: phase::WAITING,
            seq: 0,
            tick: 0,
            time_s: 0.0,
            clock_s: 0.0,
            measured_version: 0,
            measured_stamp_s: 0.0,
            measured_q: [0.0; N_JOINTS],
            measured_qd: [0.0; N_JOINTS],
            virtual_q: [0.0; N_JOINTS],
            commands: [0.0; N_ACTUATORS],
            faults: 0,
            published: 0,
            energy_j: 0.0,
            period_s: 0.0,
            exec_s: 0.0,
            input_faults: [0; 4],
        }
    }
}

// The layout is part of the interface (iceoryx2 and Python read it): no implicit padding.
const _: () = assert!(
    std::mem::size_of::<StateRecord>() == 8 * (1 + 6 + 3 * N_JOINTS + N_ACTUATORS + 1 + 3 + 4),
    "StateRecord must have no padding"
);

// SAFETY: `#[repr(C)]`, only integers, floats and arrays of them (self-contained, no
// pointers or handles), no padding (asserted above); the type name is fixed so that other
// processes and languages can declare the same layout under the same name.
#[cfg(feature = "shm")]
unsafe impl iceoryx2::prelude::ZeroCopySend for StateRecord {
    unsafe fn type_name() -> &'static str {
        STATE_RECORD_TYPE_NAME
    }
}

/// A bounded queue of [`StateRecord`]s from the control thread to one consumer thread.
///
/// The control thread [`Tap::offer`]s, one consumer [`Tap::pop`]s. When the queue is full the
/// record is dropped and counted ([`Tap::dropped`]). Allocation-free after [`Tap::new`].
pub struct Tap {
    ring: Ring<StateRecord>,
    offered: AtomicU64,
    dropped: AtomicU64,
}

impl Tap {
    /// A tap holding up to `capacity` records.
    pub fn new(capacity: usize) -> Self {
        Tap {
            ring: Ring::new(capacity),
            offered: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        }
    }

    /// Queues a copy of `record` (control thread); drops it when full. Wait-free.
    pub fn offer(&self, record: &StateRecord) {
        self.offered.fetch_add(1, Ordering::Relaxed);
        if self.ring.push(*record).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The oldest queued record (consumer thread).
    pub fn pop(&self) -> Option<StateRecord> {
        self.ring.pop()
    }

    /// Records offered so far.
    pub fn offered(&self) -> u64 {
        self.offered.load(Ordering::Relaxed)
    }

    /// Records dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// How many taps a control loop can feed.
pub const MAX_TAPS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_tap_drops_and_counts() {
        let tap = Tap::new(2);
        let mut r = StateRecord::default();
        for seq in 1..=5 {
            r.seq = seq;
            tap.offer(&r);
        }
        assert_eq!((tap.offered(), tap.dropped()), (5, 3));
        assert_eq!(tap.pop().map(|r| r.seq), Some(1));
        assert_eq!(tap.pop().map(|r| r.seq), Some(2));
        assert_eq!(tap.pop(), None);
    }
}

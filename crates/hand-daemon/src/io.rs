//! What the control thread and the I/O threads exchange, and how.
//!
//! * [`MeasuredState`]: one joint-state message, already mapped **by name** to
//!   [`vm_grasp::JOINT_NAMES`] order, stamped on the daemon's monotonic clock ([`now_s`]).
//! * [`Output`]: what the control thread produces each published tick: the 20 actuator commands
//!   plus the virtual hand and the loop statistics (for `/hand_daemon/virtual_joint_states` and
//!   the statistics topic).
//! * [`Latest`]: a lock-free, wait-free single-producer/single-consumer "latest value" slot (a
//!   triple buffer) used both ways between the threads. Nothing allocates after creation and
//!   neither side can block the other.
//! * [`HandPort`]: a hand backend as the I/O thread sees it (`sim`: [`crate::sim_hand`];
//!   `ros2`: `crate::ros`).

use std::cell::UnsafeCell;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::time::Duration;

use vm_grasp::{Commands, N_JOINTS};

/// Seconds on the daemon's monotonic clock (`CLOCK_MONOTONIC`, counted from the first use in
/// this process). Ports stamp [`MeasuredState::stamp_s`] with it at reception; the control
/// thread's stale-state watchdog compares against it. Allocation-free.
pub fn now_s() -> f64 {
    crate::rt::now_s()
}

/// One measured hand state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredState {
    /// When it was received, on the [`now_s`] clock (s).
    pub stamp_s: f64,
    /// Joint positions (rad), [`vm_grasp::JOINT_NAMES`] order.
    pub position: [f64; N_JOINTS],
    /// Joint velocities (rad/s), [`vm_grasp::JOINT_NAMES`] order (0 where the message has none).
    pub velocity: [f64; N_JOINTS],
}

/// Bits of [`Output::faults`]: what made the supervisor hold (or act) on this tick.
pub mod fault {
    /// No joint state received yet.
    pub const NO_STATE: u32 = 1 << 0;
    /// The latest joint state is older than the configured number of periods.
    pub const STALE: u32 = 1 << 1;
    /// The port reported a bad message since the previous tick (dropped).
    pub const INPUT: u32 = 1 << 2;
    /// The energy bound was exceeded: the grasp is stopped (latched).
    pub const ENERGY: u32 = 1 << 3;
    /// The controller failed or produced a non-finite command (latched).
    pub const CONTROLLER: u32 = 1 << 4;
    /// A command was clamped to its actuator range.
    pub const CLAMPED: u32 = 1 << 5;
    /// A command was slew-rate limited.
    pub const SLEW: u32 = 1 << 6;
    /// Shutting down (SIGINT/SIGTERM or end of the run): holding.
    pub const SHUTDOWN: u32 = 1 << 7;
    /// In the start-up phase (moving from the measured posture to the pre-shape).
    pub const STARTUP: u32 = 1 << 8;
    /// Held by a run-time `hold` command (until `start` or `release`).
    pub const COMMANDED_HOLD: u32 = 1 << 9;
    /// Released by a run-time `release` command: moving back to the pre-shape, or waiting
    /// there for `start`.
    pub const RELEASED: u32 = 1 << 10;
    /// The link to the hand is lost: no new joint state for `[safety] link_lost_periods`
    /// control periods (also [`STALE`]; cleared by the next fresh state).
    pub const LINK_LOST: u32 = 1 << 11;
    /// Any of the bits that mean "the commands are held".
    pub const HOLDING: u32 = NO_STATE | STALE | INPUT | ENERGY | CONTROLLER | SHUTDOWN | COMMANDED_HOLD | LINK_LOST;
}

/// What the control thread publishes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output {
    /// Publication counter (1, 2, …).
    pub seq: u64,
    /// Solver time of the tick (s) = tick × period.
    pub time_s: f64,
    /// Actuator commands (rad; N·m for an effort profile), [`vm_grasp::hand::ACTUATOR_JOINTS`] order, after the safety filter.
    pub commands: Commands,
    /// The virtual hand's joint positions (rad), [`vm_grasp::JOINT_NAMES`] order.
    pub virtual_q: [f64; N_JOINTS],
    /// [`fault`] bits of this tick.
    pub faults: u32,
    /// The measured loop period of this tick (s).
    pub period_s: f64,
    /// The execution time of the previous tick (s).
    pub exec_s: f64,
    /// Total energy of the virtual mechanism (J).
    pub energy_j: f64,
}

/// A bad joint-state message, as the port reports it (the message is dropped).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputFault {
    /// A position or velocity is NaN or infinite.
    NonFinite {
        /// The joint.
        joint: &'static str,
    },
    /// A hand joint is not in the message.
    Missing {
        /// The joint.
        joint: &'static str,
    },
    /// The message names a joint that is not a hand joint.
    Unknown,
    /// The message is not decodable, or its arrays disagree in length.
    Malformed,
}

impl InputFault {
    /// Index of the kind (for counting): 0 non-finite, 1 missing, 2 unknown, 3 malformed.
    pub fn kind_index(&self) -> usize {
        match self {
            InputFault::NonFinite { .. } => 0,
            InputFault::Missing { .. } => 1,
            InputFault::Unknown => 2,
            InputFault::Malformed => 3,
        }
    }

    /// Names of the kinds, by [`InputFault::kind_index`].
    pub const KINDS: [&'static str; 4] = ["non_finite", "missing_joint", "unknown_joint", "malformed"];
}

impl std::fmt::Display for InputFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputFault::NonFinite { joint } => write!(f, "non-finite value for {joint}"),
            InputFault::Missing { joint } => write!(f, "joint {joint} missing"),
            InputFault::Unknown => write!(f, "unknown joint name"),
            InputFault::Malformed => write!(f, "malformed message"),
        }
    }
}

/// A hand backend, driven by one I/O thread.
pub trait HandPort: Send {
    /// Waits up to `timeout` for the next joint-state message. `None` = nothing arrived;
    /// `Some(Err(_))` = a message arrived and was dropped as bad.
    fn poll(&mut self, timeout: Duration) -> Option<Result<MeasuredState, InputFault>>;
    /// Sends the commands (and whatever else the backend publishes) of one output.
    fn send(&mut self, output: &Output);
    /// Sends whatever `send` left for later (the I/O thread's last call, after the final
    /// output). The default: nothing is left.
    fn flush(&mut self) {}
    /// A function the control thread calls (allocation-free, non-blocking) right after it
    /// publishes an output, to cut a blocked [`HandPort::poll`] short so that `send` runs at
    /// once. `None` (the default): the I/O thread sees the output when its poll times out.
    fn output_waker(&self) -> Option<OutputWaker> {
        None
    }
}

/// See [`HandPort::output_waker`].
pub type OutputWaker = std::sync::Arc<dyn Fn() + Send + Sync>;

const DIRTY: u8 = 4;
const INDEX: u8 = 3;

struct Slot<T> {
    version: u64,
    value: MaybeUninit<T>,
}

/// A lock-free, wait-free single-producer/single-consumer "latest value" slot: a triple
/// buffer. [`Latest::publish`] never waits for the reader and [`Latest::read`] never waits for
/// the writer; the reader always sees the most recently completed publication. Nothing
/// allocates after [`Latest::new`].
///
/// One thread may publish and one (other) thread may read at a time; a second concurrent
/// publisher (or reader) is detected and panics instead of racing.
pub struct Latest<T: Copy> {
    slots: [UnsafeCell<Slot<T>>; 3],
    /// The buffer between the two sides, with [`DIRTY`] set when it holds a new value.
    middle: AtomicU8,
    /// The writer's own buffer (touched by the writer only).
    back: AtomicU8,
    /// The reader's own buffer (touched by the reader only).
    front: AtomicU8,
    published: AtomicU64,
    writing: AtomicBool,
    reading: AtomicBool,
}

// SAFETY: a slot is only ever accessed by the side that owns its index (`back` for the writer,
// `front` for the reader); ownership changes hands only through the atomic swap of `middle`
// (AcqRel), which orders the writer's stores before the reader's loads. The `writing` /
// `reading` flags make a second concurrent writer or reader panic rather than alias a slot.
unsafe impl<T: Copy + Send> Sync for Latest<T> {}
unsafe impl<T: Copy + Send> Send for Latest<T> {}

impl<T: Copy> Default for Latest<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy> Latest<T> {
    /// An empty slot.
    pub fn new() -> Self {
        let slot = || {
            UnsafeCell::new(Slot {
                version: 0,
                value: MaybeUninit::uninit(),
            })
        };
        Latest {
            slots: [slot(), slot(), slot()],
            middle: AtomicU8::new(1),
            back: AtomicU8::new(0),
            front: AtomicU8::new(2),
            published: AtomicU64::new(0),
            writing: AtomicBool::new(false),
            reading: AtomicBool::new(false),
        }
    }

    /// Makes `value` the latest. Wait-free.
    pub fn publish(&self, value: T) {
        assert!(!self.writing.swap(true, Ordering::Acquire), "Latest: two concurrent publishers");
        let version = self.published.load(Ordering::Relaxed) + 1;
        self.published.store(version, Ordering::Relaxed);
        let back = self.back.load(Ordering::Relaxed);
        // SAFETY: `back` is owned by the (single) writer.
        unsafe {
            let slot = &mut *self.slots[back as usize].get();
            slot.version = version;
            slot.value = MaybeUninit::new(value);
        }
        let previous = self.middle.swap(back | DIRTY, Ordering::AcqRel);
        self.back.store(previous & INDEX, Ordering::Relaxed);
        self.writing.store(false, Ordering::Release);
    }

    /// The latest value and its version (1 for the first publication, +1 each), or `None`
    /// before the first publication. Wait-free. The same version again means nothing new.
    pub fn read(&self) -> Option<(u64, T)> {
        assert!(!self.reading.swap(true, Ordering::Acquire), "Latest: two concurrent readers");
        if self.middle.load(Ordering::Relaxed) & DIRTY != 0 {
            let front = self.front.load(Ordering::Relaxed);
            let previous = self.middle.swap(front, Ordering::AcqRel);
            self.front.store(previous & INDEX, Ordering::Relaxed);
        }
        let front = self.front.load(Ordering::Relaxed);
        // SAFETY: `front` is owned by the (single) reader; a slot with version > 0 was fully
        // written before the swap that handed it over.
        let result = unsafe {
            let slot = &*self.slots[front as usize].get();
            (slot.version > 0).then(|| (slot.version, slot.value.assume_init()))
        };
        self.reading.store(false, Ordering::Release);
        result
    }

    /// Number of publications so far (any thread).
    pub fn published(&self) -> u64 {
        self.published.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn empty_then_latest() {
        let slot = Latest::<[u64; 4]>::new();
        assert_eq!(slot.read(), None);
        slot.publish([1; 4]);
        assert_eq!(slot.read(), Some((1, [1; 4])));
        assert_eq!(slot.read(), Some((1, [1; 4])), "reading again: the same version");
        slot.publish([2; 4]);
        slot.publish([3; 4]);
        assert_eq!(slot.read(), Some((3, [3; 4])), "only the latest is kept");
        assert_eq!(slot.published(), 3);
    }

    /// A writer publishes 200 000 self-consistent values as fast as it can while a reader
    /// spins: every value read is internally consistent (no torn reads), versions never go
    /// back, and the last value is seen.
    #[test]
    fn no_torn_reads_under_contention() {
        const N: u64 = 200_000;
        let slot = Arc::new(Latest::<[u64; 32]>::new());
        let reader_started = Arc::new(AtomicBool::new(false));
        let writer = {
            let slot = slot.clone();
            let reader_started = reader_started.clone();
            std::thread::spawn(move || {
                slot.publish([1; 32]);
                // Make sure the two sides overlap even on a loaded machine.
                while !reader_started.load(Ordering::Acquire) {
                    std::hint::spin_loop();
                }
                for i in 2..=N {
                    slot.publish([i; 32]);
                }
            })
        };
        let mut last = 0;
        let mut distinct = 0u64;
        loop {
            if let Some((version, value)) = slot.read() {
                assert!(value.iter().all(|&v| v == value[0]), "torn read at version {version}");
                assert_eq!(value[0], version, "the value belongs to its version");
                assert!(version >= last, "went back from {last} to {version}");
                if version > last {
                    distinct += 1;
                }
                reader_started.store(true, Ordering::Release);
                last = version;
                if version == N {
                    break;
                }
            }
        }
        writer.join().unwrap();
        assert!(distinct > 1);
        assert_eq!(slot.read().unwrap().0, N);
    }

    #[test]
    fn a_second_concurrent_writer_panics_instead_of_racing() {
        let slot = Latest::<u32>::new();
        slot.writing.store(true, Ordering::Relaxed); // as if another thread were mid-publish
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| slot.publish(1)));
        assert!(r.is_err());
    }
}

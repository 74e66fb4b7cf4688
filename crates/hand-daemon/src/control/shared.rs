//! What the control thread shares with the I/O and reporting threads: lock-free slots,
//! counters and statistics.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::io::{InputFault, Latest, MeasuredState, Output};
use crate::stats::LoopStats;

/// Running totals of the messages a port dropped, by [`InputFault::kind_index`] (written by
/// the I/O thread, read by the control thread).
#[derive(Default)]
pub struct InputFaultCounters {
    counts: [AtomicU64; 4],
}

impl InputFaultCounters {
    /// Counts one dropped message.
    pub fn count(&self, f: InputFault) {
        self.counts[f.kind_index()].fetch_add(1, Ordering::Relaxed);
    }

    /// The totals.
    pub fn totals(&self) -> [u64; 4] {
        std::array::from_fn(|i| self.counts[i].load(Ordering::Relaxed))
    }
}

/// Everything the control thread shares with the I/O and reporting threads (all lock-free).
#[derive(Default)]
pub struct Shared {
    /// I/O → control: the latest joint state.
    pub measured: Latest<MeasuredState>,
    /// Control → I/O: the latest output.
    pub outputs: Latest<Output>,
    /// I/O → control: dropped messages.
    pub input_faults: InputFaultCounters,
    /// Control → reporting: timing.
    pub stats: LoopStats,
    /// Joint states the port delivered.
    pub states_received: AtomicU64,
    /// Outputs the I/O thread sent (an output replaced before the I/O thread saw it is never
    /// sent: only the latest matters).
    pub outputs_sent: AtomicU64,
    /// Version ([`Output::seq`]) of the last output sent.
    pub last_sent: AtomicU64,
    /// Tells the I/O thread to flush and stop.
    pub io_stop: AtomicBool,
    /// Control → reporting: the link to the hand is lost now ([`Supervisor::link_lost`](crate::safety::Supervisor::link_lost)).
    pub link_lost: AtomicBool,
    /// The thread running [`ControlLoop::run`](super::ControlLoop::run). It parks where it waits for the I/O thread
    /// (a joint state with `trigger = "joint-states"`, the send before a precomputed step),
    /// and the I/O thread unparks it (a futex wake, allocation-free) instead of it polling.
    pub control_thread: std::sync::OnceLock<std::thread::Thread>,
}

impl Shared {
    /// Publishes a new joint state and wakes the control thread (I/O thread).
    pub fn publish_state(&self, state: MeasuredState) {
        self.measured.publish(state);
        self.wake_control_thread();
    }

    /// Notes that the output with version `seq` was sent and wakes the control thread (I/O
    /// thread).
    pub fn note_sent(&self, seq: u64) {
        self.outputs_sent.fetch_add(1, Ordering::Relaxed);
        self.last_sent.store(seq, Ordering::Release);
        self.wake_control_thread();
    }

    fn wake_control_thread(&self) {
        if let Some(thread) = self.control_thread.get() {
            thread.unpark();
        }
    }
}

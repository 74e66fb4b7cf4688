//! The phase machine's states.

use crate::safety::StartUp;
use crate::state_record;

/// Where the loop is.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // Copy, on the stack of one thread
pub enum Phase {
    /// No joint state yet: nothing is sent.
    Waiting,
    /// Moving from the measured posture to the pre-shape, since tick `tick0`.
    StartUp {
        /// The move.
        plan: StartUp,
        /// Tick at which it began.
        tick0: u64,
    },
    /// The controller runs; its time is (tick − `tick0`)·period.
    Running {
        /// First running tick.
        tick0: u64,
    },
    /// `release`: moving from the virtual posture back to the pre-shape, since tick `tick0`.
    Releasing {
        /// The move.
        plan: StartUp,
        /// Tick at which it began.
        tick0: u64,
    },
    /// At the pre-shape, waiting for `start` (after `release`, or with `start_on_command`).
    Idle,
}

impl Phase {
    /// Moves the phase's start `ticks` later (a `hold` that lasted that long).
    pub(super) fn shift(&mut self, ticks: u64) {
        match self {
            Phase::StartUp { tick0, .. } | Phase::Running { tick0 } | Phase::Releasing { tick0, .. } => *tick0 += ticks,
            Phase::Waiting | Phase::Idle => {}
        }
    }

    /// The phase's code in a [`state_record::StateRecord`] ([`state_record::phase`]).
    pub fn code(&self) -> u32 {
        match self {
            Phase::Waiting => state_record::phase::WAITING,
            Phase::StartUp { .. } => state_record::phase::START_UP,
            Phase::Running { .. } => state_record::phase::RUNNING,
            Phase::Releasing { .. } => state_record::phase::RELEASING,
            Phase::Idle => state_record::phase::IDLE,
        }
    }

    /// The phase's name: "waiting", "start-up", "running", "releasing", "idle"
    /// ([`state_record::phase::NAMES`]).
    pub fn name(&self) -> &'static str {
        state_record::phase::NAMES[self.code() as usize]
    }
}

//! A tick's bits, kept apart by where they come from: [`Faults`] (why the supervisor holds or
//! acts: the input, a latched stop, a `hold` command, clamping, slew limiting, shutdown) and
//! [`Status`] (what the phase machine is doing: start-up, released). The word on the wire
//! ([`Output::faults`](crate::io::Output::faults), [`StateRecord::faults`](crate::state_record::StateRecord::faults),
//! the statistics topic) is the two composed ([`word`]); the bit values are
//! [`crate::io::fault`]'s and do not change.

use crate::io::fault;

/// Why the supervisor holds or acts on this tick: [`fault`] bits other than [`Status`]'s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Faults(pub u32);

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults(0);

    /// These faults and `bits`.
    pub fn with(self, bits: u32) -> Faults {
        Faults(self.0 | bits)
    }
}

/// What the phase machine reports on this tick: [`fault::STARTUP`] or [`fault::RELEASED`]
/// (never a reason to hold).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Status(pub u32);

impl Status {
    /// Running, waiting or held: nothing to report.
    pub const NONE: Status = Status(0);
    /// Moving from the measured posture to the pre-shape.
    pub const START_UP: Status = Status(fault::STARTUP);
    /// Released: moving back to the pre-shape, or waiting there for `start`.
    pub const RELEASED: Status = Status(fault::RELEASED);
}

/// The wire word of a tick: its faults and its status, bit for bit `faults | status`.
pub fn word(faults: Faults, status: Status) -> u32 {
    faults.0 | status.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Status bits never hold, and no status bit is a fault bit's.
    #[test]
    fn status_bits_are_apart_from_the_holding_bits() {
        for s in [Status::START_UP, Status::RELEASED] {
            assert_eq!(s.0 & fault::HOLDING, 0);
            assert_eq!(s.0.count_ones(), 1);
        }
        assert_eq!(word(Faults(fault::STALE), Status::START_UP), fault::STALE | fault::STARTUP);
        assert_eq!(
            Faults::NONE.with(fault::SLEW).with(fault::CLAMPED),
            Faults(fault::SLEW | fault::CLAMPED)
        );
    }
}

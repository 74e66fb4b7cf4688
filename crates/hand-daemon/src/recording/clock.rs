//! ROS time for recordings: the daemon's monotonic clock shifted by one offset to the wall
//! clock, taken once when the recording starts.
//!
//! ROS 2 tools and Foxglove read MCAP `log_time`/`publish_time` and message header stamps as
//! ROS time (ns since 1970-01-01 UTC, `CLOCK_REALTIME`). The daemon's loop runs on
//! [`crate::rt::now_ns`] (monotonic, since the process started), which is what the state records
//! keep and what replay feeds back. A recording maps every monotonic reading `m` to ROS time
//! `m + offset_ns` with one offset, so that the ROS times keep the monotonic spacing exactly
//! (no wall-clock steps inside a recording) and `log_time - offset_ns` gives the monotonic
//! reading back bit for bit — replay never reads the wall clock.

/// `CLOCK_REALTIME` in nanoseconds since 1970-01-01 UTC (0 if the clock is before 1970).
pub fn realtime_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid timespec to write to.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    if ts.tv_sec < 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The offset from the daemon's monotonic clock to ROS time (the default, 0, is that of
/// format-1 recordings, whose times were the monotonic clock itself).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RosClock {
    /// ROS time (ns) = monotonic ns ([`crate::rt::now_ns`]) + `offset_ns`.
    pub offset_ns: u64,
}

impl RosClock {
    /// Reads both clocks now. Each try brackets one `CLOCK_REALTIME` reading between two
    /// monotonic ones and pairs it with their midpoint; the tightest of a few tries is kept
    /// (a preemption between the readings would otherwise shift every time in the file).
    pub fn now() -> RosClock {
        let mut best: Option<(u64, u64)> = None;
        for _ in 0..5 {
            let before = crate::rt::now_ns();
            let wall = realtime_ns();
            let after = crate::rt::now_ns();
            let gap = after - before;
            if best.is_none_or(|(g, _)| gap < g) {
                best = Some((gap, wall.saturating_sub(before + gap / 2)));
            }
        }
        RosClock {
            offset_ns: best.expect("five tries").1,
        }
    }

    /// The ROS time (ns) of a monotonic reading (ns).
    pub fn ros_ns(&self, monotonic_ns: u64) -> u64 {
        monotonic_ns.saturating_add(self.offset_ns)
    }

    /// The monotonic reading (ns) of a ROS time (ns) of this recording.
    pub fn monotonic_ns(&self, ros_ns: u64) -> u64 {
        ros_ns.saturating_sub(self.offset_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_time_is_the_wall_clock_and_maps_back_exactly() {
        let clock = RosClock::now();
        let mono = crate::rt::now_ns();
        let wall = realtime_ns();
        // Within a second of the wall clock (the readings are microseconds apart).
        assert!(clock.ros_ns(mono).abs_diff(wall) < 1_000_000_000, "{clock:?}");
        // After 2020-01-01: not the 1970 of a monotonic clock read as ROS time.
        assert!(clock.ros_ns(mono) > 1_577_836_800_000_000_000);
        for m in [0, 1, mono, 123_456_789_012] {
            assert_eq!(clock.monotonic_ns(clock.ros_ns(m)), m);
        }
    }
}

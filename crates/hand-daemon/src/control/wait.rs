//! What starts a tick (`[loop] trigger`, [`Trigger`]), as ros2_control's sleeping policies: a
//! small type with the waiting, the tick numbering after a tick, and what a joint state's age
//! is measured against. Allocation-free; the control thread parks (never spins on the I/O
//! thread) where it waits for a joint state, and the I/O thread's unpark
//! ([`Shared::publish_state`]) wakes it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::Shared;
use crate::config::Trigger;
use crate::io::MeasuredState;
use crate::rt;

/// How the control thread waits for its next tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wait {
    /// `clock`: absolute deadlines `start + n·period` ([`rt::sleep_until_ns_spin`], waking
    /// `spin_ns` early and spinning the rest); a tick ending after the next deadline is a miss,
    /// deadlines more than a period past are skipped (counted).
    Clock {
        /// Spin this long before each deadline (ns).
        spin_ns: u64,
    },
    /// `joint-states`: a tick on each new joint state, half a period after the deadline at
    /// the latest (a silent hand); the deadlines only bound the wait.
    JointStates {
        /// [`Latest::published`](crate::io::Latest::published) of the last state seen.
        seen: u64,
    },
    /// `lock-step`: exactly one tick per new joint state, whenever it comes; no deadline, no
    /// give-up, and a state's age is not checked against the wall clock.
    LockStep {
        /// [`Latest::published`](crate::io::Latest::published) of the last state seen.
        seen: u64,
    },
}

impl Wait {
    /// The policy for `trigger`, starting from the states `shared` has now.
    pub fn new(trigger: Trigger, spin_ns: u64, shared: &Shared) -> Wait {
        let seen = shared.measured.published();
        match trigger {
            Trigger::Clock => Wait::Clock { spin_ns },
            Trigger::JointStates => Wait::JointStates { seen },
            Trigger::LockStep => Wait::LockStep { seen },
        }
    }

    /// Waits for the tick with `deadline` (`period` ns apart). Returns false when `stop` was
    /// set during a lock-step wait: the loop ends without the tick.
    pub fn wait(&mut self, shared: &Shared, deadline: u64, period: u64, stop: &AtomicBool) -> bool {
        match self {
            Wait::Clock { spin_ns } => rt::sleep_until_ns_spin(deadline, *spin_ns),
            Wait::JointStates { seen } => {
                // Park until the I/O thread's unpark (Shared::publish_state), not a spin: a
                // spinning thread starves the DDS threads on small machines. Give up half a
                // period after the deadline (a silent hand).
                let give_up = deadline + period / 2;
                loop {
                    let now = rt::now_ns();
                    if shared.measured.published() != *seen || now >= give_up || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    std::thread::park_timeout(Duration::from_nanos(give_up - now));
                }
                *seen = shared.measured.published();
            }
            Wait::LockStep { seen } => {
                // One tick per new state, whenever it comes; no deadline, no give-up. Parked
                // until the I/O thread's unpark (Shared::publish_state); the timeout only
                // bounds how late a stop is noticed.
                while shared.measured.published() == *seen && !stop.load(Ordering::Relaxed) {
                    std::thread::park_timeout(Duration::from_millis(20));
                }
                if stop.load(Ordering::Relaxed) {
                    return false;
                }
                *seen = shared.measured.published();
            }
        }
        true
    }

    /// Whether a tick has a deadline to be late for (its wake latency is recorded).
    pub fn has_deadline(&self) -> bool {
        !matches!(self, Wait::LockStep { .. })
    }

    /// The tick number after tick `n`, which ended at `end` (ns; deadlines `start + n·period`).
    /// With the clock, a tick ending after the next deadline counts a miss, and deadlines
    /// already past are skipped (counted) rather than run in a burst.
    pub fn next_tick(&self, n: u64, start: u64, end: u64, period: u64, shared: &Shared) -> u64 {
        let next = n + 1;
        match self {
            // The tick count is the state count.
            Wait::LockStep { .. } => next,
            // Ticks follow the states; the deadlines only bound the wait.
            Wait::JointStates { .. } => next.max((end.saturating_sub(start)) / period),
            Wait::Clock { .. } => {
                let stats = &shared.stats;
                if end > start + next * period {
                    stats.misses.fetch_add(1, Ordering::Relaxed);
                    let current = (end - start) / period;
                    if current > next {
                        stats.skipped.fetch_add(current - next, Ordering::Relaxed);
                        return current;
                    }
                }
                next
            }
        }
    }

    /// The time (s, [`rt`] clock) a tick at `now_s` checks the joint state's age against.
    /// Lock-step: the tick is this state's by construction, so its own stamp; its age on the
    /// wall clock (the control thread descheduled on a busy machine) says nothing about the
    /// hand.
    pub fn state_clock(trigger: Trigger, now_s: f64, latest: Option<MeasuredState>) -> f64 {
        match (trigger, latest) {
            (Trigger::LockStep, Some(s)) => s.stamp_s,
            _ => now_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DaemonConfig;
    use crate::control::ControlLoop;
    use std::sync::Arc;

    /// With `trigger = joint-states` a tick follows each new state, not the clock: five states
    /// 2 ms apart give five ticks in ≈ 10 ms although the period is 200 ms.
    #[test]
    fn joint_state_trigger_ticks_on_arrival() {
        let profile = vm_grasp::Profile::load(vm_grasp::project_path("configs/object-centric_medium-wrap.toml")).unwrap();
        let mut config = DaemonConfig::default();
        config.control.rate_hz = Some(5.0);
        let shared = Arc::new(Shared::default());
        let mut control = ControlLoop::from_profile(&profile, &config, shared.clone()).unwrap();
        control.set_trigger(Trigger::JointStates);
        let stop = AtomicBool::new(false);
        let pre_shape = *control.controller().pre_shape();
        let started = std::time::Instant::now();
        let ticks = std::thread::scope(|s| {
            let looper = s.spawn(|| control.run(&stop, Some(5)));
            for _ in 0..5 {
                std::thread::sleep(std::time::Duration::from_millis(2));
                shared.publish_state(MeasuredState {
                    stamp_s: crate::io::now_s(),
                    position: pre_shape,
                    velocity: [0.0; 24],
                });
            }
            looper.join().unwrap()
        });
        assert_eq!(ticks, 5);
        assert!(
            started.elapsed() < std::time::Duration::from_millis(150),
            "ticks waited for the clock: {:?}",
            started.elapsed()
        );
    }

    /// With `trigger = lock-step` every new state is exactly one tick and nothing else is:
    /// states 50 ms apart (slower than real time: over 6 periods of 8 ms, which `joint-states`
    /// would fill with ticks of its own and hold as stale) give one tick each, none stale,
    /// even with stamps a second old, and the solver time is ticks × period.
    #[test]
    fn lock_step_ticks_once_per_state_whenever_it_comes() {
        let profile = vm_grasp::Profile::load(vm_grasp::project_path("configs/object-centric_medium-wrap.toml")).unwrap();
        let config = DaemonConfig::default();
        let shared = Arc::new(Shared::default());
        let mut control = ControlLoop::from_profile(&profile, &config, shared.clone()).unwrap();
        control.set_trigger(Trigger::LockStep);
        let stop = AtomicBool::new(false);
        let pre_shape = *control.controller().pre_shape();
        let ticks = std::thread::scope(|s| {
            let looper = s.spawn(|| control.run(&stop, None));
            for _ in 0..4 {
                std::thread::sleep(std::time::Duration::from_millis(50));
                shared.measured.publish(MeasuredState {
                    // Stamped a second ago: in lock-step the wall-clock age is not checked.
                    stamp_s: crate::io::now_s() - 1.0,
                    position: pre_shape,
                    velocity: [0.0; 24],
                });
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
            stop.store(true, Ordering::Relaxed);
            looper.join().unwrap()
        });
        assert_eq!(ticks, 4);
        assert_eq!(control.supervisor().counts().stale_ticks, 0);
        assert_eq!(shared.stats.time_s(), 3.0 * profile.tick_s);
    }
}

//! The control loop and the I/O loop.
//!
//! * [`ControlLoop::run`] is the control thread: absolute deadlines `start + n·period`
//!   (`clock_nanosleep(TIMER_ABSTIME)`, no drift), and per tick [`ControlLoop::tick`]: read the
//!   latest joint state from a [`Latest`] slot, check it, run the controller (solver time
//!   t = n·period from the tick clock, never a wall-clock dt), pass the result through the
//!   [`Supervisor`], and publish an [`Output`] into the outbound slot every
//!   `command_decimation` ticks. Nothing here allocates, locks or does I/O after construction
//!   (`tests/no_alloc.rs` counts).
//! * [`io_loop`] is an I/O thread: `port.poll` → joint-state slot (dropped messages counted in
//!   [`InputFaultCounters`]); a new output → `port.send`.
//!
//! Phases: waiting for the first joint state (nothing is sent) → start-up (the virtual hand is
//! put at the measured posture and moved to the pre-shape along [`StartUp`], via
//! [`vm_grasp::Controller::reset_to`]; the first command is the measured posture) → running
//! (the controller steps; controller time counts from the end of the start-up). While the
//! supervisor holds on a stale state or a dropped message, the controller keeps stepping on the
//! last good measurement (its schedule stays on the tick clock) and the hand gets the held
//! command; when the input is good again the commands move on from the held one within the slew
//! limit. A latched stop (energy bound, controller fault) stops the stepping.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use vm_grasp::{Commands, Controller, DisabledActuators, N_ACTUATORS};

use crate::config::{DaemonConfig, SafetyConfig};
use crate::io::{fault, HandPort, InputFault, Latest, MeasuredState, Output, OutputWaker};
use crate::rt;
use crate::safety::{StartUp, Supervisor};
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
}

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
}

/// The control loop's state: controller, supervisor and the hand-off slots.
pub struct ControlLoop {
    controller: Controller,
    supervisor: Supervisor,
    phase: Phase,
    period_ns: u64,
    period_s: f64,
    decimation: u64,
    shared: Arc<Shared>,
    last_measured: Option<MeasuredState>,
    last_output: Option<Output>,
    seq: u64,
    last_exec_ns: u64,
    last_period_ns: u64,
    startup_s: Option<f64>,
    spin_ns: u64,
    waker: Option<OutputWaker>,
}

impl ControlLoop {
    /// A loop running `controller` at `period_s` (the controller's own settings give the
    /// sub-steps) with `disabled` actuators held, publishing every `decimation` ticks.
    pub fn new(
        controller: Controller,
        disabled: &[(String, f64)],
        safety: SafetyConfig,
        period_s: f64,
        decimation: u32,
        shared: Arc<Shared>,
    ) -> vm_grasp::Result<Self> {
        let supervisor = Supervisor::new(controller.hand(), disabled, safety, period_s)?;
        Ok(ControlLoop {
            controller,
            supervisor,
            phase: Phase::Waiting,
            period_ns: (period_s * 1e9).round() as u64,
            period_s,
            decimation: decimation.max(1) as u64,
            shared,
            last_measured: None,
            last_output: None,
            seq: 0,
            last_exec_ns: 0,
            last_period_ns: 0,
            startup_s: None,
            spin_ns: 0,
            waker: None,
        })
    }

    /// Builds the loop for a profile (with the daemon's rate and sub-steps already applied).
    pub fn from_profile(profile: &vm_grasp::Profile, config: &DaemonConfig, shared: Arc<Shared>) -> vm_grasp::Result<Self> {
        let hand = profile.hand()?;
        let controller = profile.controller(&hand)?;
        let mut control = Self::new(
            controller,
            &profile.config.disabled,
            config.safety,
            profile.tick_s,
            config.control.command_decimation,
            shared,
        )?;
        control.set_spin_us(config.control.spin_us);
        Ok(control)
    }

    /// Wakes `spin_us` before each deadline and spins the rest ([`rt::sleep_until_ns_spin`]).
    pub fn set_spin_us(&mut self, spin_us: u32) {
        self.spin_ns = spin_us as u64 * 1000;
    }

    /// Called after each published output ([`HandPort::output_waker`]).
    pub fn set_output_waker(&mut self, waker: Option<OutputWaker>) {
        self.waker = waker;
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The supervisor.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The shared slots and statistics.
    pub fn shared(&self) -> &Arc<Shared> {
        &self.shared
    }

    /// The last usable joint state.
    pub fn last_measured(&self) -> Option<&MeasuredState> {
        self.last_measured.as_ref()
    }

    /// The last published output.
    pub fn last_output(&self) -> Option<&Output> {
        self.last_output.as_ref()
    }

    /// Length of the start-up, once planned (s).
    pub fn startup_s(&self) -> Option<f64> {
        self.startup_s
    }

    /// The control period (s).
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// One tick `n` (solver time n·period) at `now_s` on the [`rt`] clock: everything but the
    /// sleeping. Returns the output if one was published. Allocation-free.
    pub fn tick(&mut self, n: u64, now_s: f64) -> Option<Output> {
        let mut hold = self.supervisor.note_input_faults(self.shared.input_faults.totals());
        let latest = self.shared.measured.read().map(|(_, s)| s);
        let fresh = match self.supervisor.check_state(now_s, latest) {
            Ok(s) => {
                self.last_measured = Some(s);
                true
            }
            Err(bits) => {
                hold |= bits;
                false
            }
        };
        if self.phase == Phase::Waiting {
            // Start only from a good, fresh measurement; until then nothing is sent.
            let m = match self.last_measured {
                Some(m) if fresh && hold == 0 => m,
                _ => return None,
            };
            let hand = self.controller.hand();
            let plan = StartUp::plan(hand, &m.position, self.controller.pre_shape(), self.supervisor.params());
            let mut measured_actuators = [0.0; N_ACTUATORS];
            hand.commands(&plan.from, &DisabledActuators::default(), &mut measured_actuators);
            self.supervisor.begin(measured_actuators);
            self.startup_s = Some(plan.duration_s);
            self.phase = Phase::StartUp { plan, tick0: n };
        }
        let mut target: Commands = [0.0; N_ACTUATORS];
        let mut extra = 0;
        match self.phase {
            Phase::StartUp { plan, tick0 } => {
                let ts = (n - tick0) as f64 * self.period_s;
                self.controller.reset_to(&plan.posture(ts));
                extra |= fault::STARTUP;
                if plan.done(ts) {
                    self.phase = Phase::Running { tick0: n + 1 };
                }
            }
            Phase::Running { tick0 } => {
                if !self.supervisor.stopped() {
                    let m = self.last_measured.expect("a state before running");
                    let t = (n - tick0) as f64 * self.period_s;
                    match self.controller.step(t, &m.position, &m.velocity) {
                        Ok(()) => {
                            self.supervisor.check_energy(self.controller.energy().total());
                        }
                        Err(_) => self.supervisor.controller_failed(),
                    }
                }
            }
            Phase::Waiting => unreachable!("started above"),
        }
        self.controller.commands(&mut target);
        let (commands, bits) = self.supervisor.filter(&target, hold)?;
        if !n.is_multiple_of(self.decimation) {
            return None;
        }
        Some(self.publish(n, commands, bits | extra))
    }

    fn publish(&mut self, n: u64, commands: Commands, faults: u32) -> Output {
        self.seq += 1;
        let output = Output {
            seq: self.seq,
            time_s: n as f64 * self.period_s,
            commands,
            virtual_q: self.controller.virtual_posture(),
            faults,
            period_s: self.last_period_ns as f64 * 1e-9,
            exec_s: self.last_exec_ns as f64 * 1e-9,
            energy_j: self.controller.energy().total(),
        };
        self.shared.outputs.publish(output);
        if let Some(wake) = &self.waker {
            wake();
        }
        self.last_output = Some(output);
        output
    }

    /// Publishes the final hold (the last safe command, [`fault::SHUTDOWN`]), if anything was
    /// ever sent.
    pub fn shutdown(&mut self, n: u64) -> Option<Output> {
        let (commands, bits) = self.supervisor.hold_for_shutdown()?;
        Some(self.publish(n, commands, bits))
    }

    /// The control thread's loop: ticks on absolute deadlines until `stop` is set (or
    /// `max_ticks` ticks ran), then [`ControlLoop::shutdown`]. A tick that ends after the next
    /// deadline is a miss; if it ends more than a whole period late, the deadlines already
    /// past are skipped (counted) rather than run in a burst. Returns the ticks run.
    /// Allocation-free.
    pub fn run(&mut self, stop: &AtomicBool, max_ticks: Option<u64>) -> u64 {
        let period = self.period_ns.max(1);
        let start = rt::now_ns() + period;
        let mut n = 0u64;
        let mut executed = 0u64;
        let mut previous_wake: Option<u64> = None;
        while !stop.load(Ordering::Relaxed) && max_ticks.is_none_or(|m| executed < m) {
            let deadline = start + n * period;
            rt::sleep_until_ns_spin(deadline, self.spin_ns);
            let wake = rt::now_ns();
            let stats = &self.shared.stats;
            stats.wake_latency.record(wake.saturating_sub(deadline));
            if let Some(p) = previous_wake {
                let d = wake - p;
                stats.period.record(d);
                stats.period_error.record(d.abs_diff(period));
                self.last_period_ns = d;
            }
            previous_wake = Some(wake);
            self.tick(n, wake as f64 * 1e-9);
            let end = rt::now_ns();
            self.last_exec_ns = end - wake;
            let stats = &self.shared.stats;
            stats.exec.record(end - wake);
            executed += 1;
            stats.ticks.store(executed, Ordering::Relaxed);
            stats.time_s_bits.store((n as f64 * self.period_s).to_bits(), Ordering::Relaxed);
            let mut next = n + 1;
            if end > start + next * period {
                stats.misses.fetch_add(1, Ordering::Relaxed);
                let current = (end - start) / period;
                if current > next {
                    stats.skipped.fetch_add(current - next, Ordering::Relaxed);
                    next = current;
                }
            }
            n = next;
        }
        self.shutdown(n);
        executed
    }
}

/// The I/O thread's loop: poll the port (joint states → [`Shared::measured`], dropped messages
/// counted), send each new output; after [`Shared::io_stop`] one more pass flushes the last
/// output (the shutdown hold).
pub fn io_loop(port: &mut dyn HandPort, shared: &Shared, poll_timeout: Duration) {
    let mut last_sent = 0;
    loop {
        let stopping = shared.io_stop.load(Ordering::Acquire);
        match port.poll(poll_timeout) {
            Some(Ok(state)) => {
                shared.measured.publish(state);
                shared.states_received.fetch_add(1, Ordering::Relaxed);
            }
            Some(Err(f)) => shared.input_faults.count(f),
            None => {}
        }
        if let Some((version, output)) = shared.outputs.read() {
            if version != last_sent {
                port.send(&output);
                last_sent = version;
                shared.outputs_sent.fetch_add(1, Ordering::Relaxed);
                shared.last_sent.store(output.seq, Ordering::Relaxed);
            }
        }
        if stopping {
            break;
        }
    }
}

/// The poll timeout the I/O thread uses for a control period: half a period, within
/// [0.1, 2] ms, so new commands go out promptly.
pub fn poll_timeout(period_s: f64) -> Duration {
    Duration::from_secs_f64((period_s / 2.0).clamp(1e-4, 2e-3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim_hand::{SimHand, SimHandParams, SimPort};
    use vm_grasp::{ShadowHand, N_JOINTS};

    const PERIOD: f64 = 0.008;

    fn profile(name: &str) -> vm_grasp::Profile {
        vm_grasp::Profile::load(vm_grasp::project_path(&format!("configs/{name}.toml"))).unwrap()
    }

    fn safety() -> SafetyConfig {
        SafetyConfig {
            slew_rad_s: 2.0,
            stale_periods: 5,
            energy_bound_j: 0.1,
            startup_s: 0.2,
        }
    }

    fn control_loop(name: &str, safety: SafetyConfig, disabled: &[(String, f64)]) -> ControlLoop {
        let p = profile(name);
        let hand = p.hand().unwrap();
        let controller = p.controller(&hand).unwrap();
        ControlLoop::new(controller, disabled, safety, PERIOD, 1, Arc::new(Shared::default())).unwrap()
    }

    fn state(position: [f64; N_JOINTS], stamp_s: f64) -> MeasuredState {
        MeasuredState {
            stamp_s,
            position,
            velocity: [0.0; N_JOINTS],
        }
    }

    fn measured_start(hand: &ShadowHand) -> [f64; N_JOINTS] {
        let mut q = [0.0; N_JOINTS];
        q[hand.joint_index("FFJ3").unwrap()] = 0.9;
        q[hand.joint_index("MFJ2").unwrap()] = 0.4;
        q[hand.joint_index("THJ5").unwrap()] = -0.5;
        q
    }

    /// Start-up: nothing is sent before a joint state; the first command is the measured
    /// posture; every command after it moves at most slew × period; the virtual hand reaches
    /// the pre-shape at the end of the start-up and the controller runs from there.
    #[test]
    fn start_up_from_the_measured_posture_without_a_snap() {
        let mut ctl = control_loop("object-centric_medium-wrap", safety(), &[]);
        let hand = ctl.controller().hand().clone();
        assert!(ctl.tick(0, 0.0).is_none(), "nothing to send before the first joint state");
        assert_eq!(ctl.supervisor().counts().no_state_ticks, 1);
        let q0 = measured_start(&hand);
        let mut sim = SimPort::new(SimHand::new(&hand, q0, SimHandParams::default()), 1.0 / PERIOD);
        ctl.shared().measured.publish(state(q0, PERIOD));
        let first = ctl.tick(1, PERIOD).expect("a command once a state is there");
        let mut expected = [0.0; N_ACTUATORS];
        hand.commands(&q0, &DisabledActuators::default(), &mut expected);
        assert_eq!(first.commands, expected, "the first command is the measured posture");
        assert_eq!(first.virtual_q, q0, "the virtual hand starts at the measured posture");
        assert!(first.faults & fault::STARTUP != 0);
        let startup = ctl.startup_s().unwrap();
        let mut previous = first.commands;
        let mut saw_pre_shape = false;
        for n in 2..(2 + (startup / PERIOD) as u64 + 200) {
            sim.send(&ctl.last_output().copied().unwrap());
            let mut m = sim.step_now();
            m.stamp_s = n as f64 * PERIOD;
            ctl.shared().measured.publish(m);
            let out = ctl.tick(n, n as f64 * PERIOD).unwrap();
            for (k, (c, p)) in out.commands.iter().zip(&previous).enumerate() {
                assert!((c - p).abs() <= 2.0 * PERIOD + 1e-12, "tick {n}, actuator {k}: a jump");
            }
            previous = out.commands;
            if out.faults & fault::STARTUP != 0 && matches!(ctl.phase(), Phase::Running { .. }) {
                assert_eq!(out.virtual_q, *ctl.controller().pre_shape(), "the start-up ends at the pre-shape");
                saw_pre_shape = true;
            }
            assert_eq!(out.faults & fault::HOLDING, 0, "tick {n}: {:#x}", out.faults);
        }
        assert!(saw_pre_shape);
        assert!(matches!(ctl.phase(), Phase::Running { .. }));
        // The controller has been running: the fingers close on the cylinder.
        let ffj3 = hand.joint_index("FFJ3").unwrap();
        assert!(ctl.controller().virtual_posture()[ffj3] > 0.05);
    }

    /// A stale joint state (older than stale_periods) or a dropped message holds the last
    /// command; a fresh state resumes from it within the slew limit.
    #[test]
    fn stale_states_and_dropped_messages_hold() {
        let mut ctl = control_loop("hand-centric_power-sphere", safety(), &[]);
        let q0 = [0.0; N_JOINTS];
        for n in 0..5 {
            ctl.shared().measured.publish(state(q0, n as f64 * PERIOD));
            ctl.tick(n, n as f64 * PERIOD).unwrap();
        }
        let sent = ctl.last_output().unwrap().commands;
        // No new state for 6 periods: the tick at 4 + 6 sees a state 6 periods old.
        for n in 5..=9 {
            let out = ctl.tick(n, n as f64 * PERIOD).unwrap();
            assert_eq!(out.faults & fault::STALE, 0, "tick {n}: up to 5 periods old is fine");
        }
        let out = ctl.tick(10, 10.0 * PERIOD).unwrap();
        assert!(out.faults & fault::STALE != 0);
        assert_eq!(out.commands, ctl.supervisor().last_command().copied().unwrap());
        let held = out.commands;
        let out = ctl.tick(11, 11.0 * PERIOD).unwrap();
        assert_eq!(out.commands, held, "still held");
        // A dropped message (NaN from the port) holds too, and is counted.
        ctl.shared().measured.publish(state(q0, 12.0 * PERIOD));
        ctl.shared().input_faults.count(InputFault::NonFinite { joint: "rh_FFJ3" });
        let out = ctl.tick(12, 12.0 * PERIOD).unwrap();
        assert!(out.faults & fault::INPUT != 0);
        assert_eq!(out.commands, held);
        assert_eq!(ctl.supervisor().counts().non_finite, 1);
        assert_eq!(ctl.supervisor().counts().stale_ticks, 2);
        // Fresh and clean: runs again.
        let out = ctl.tick(13, 13.0 * PERIOD).unwrap();
        assert_eq!(out.faults & fault::HOLDING, 0);
        let _ = sent;
    }

    /// An energy bound below the grasp's energy stops the controller and holds for good.
    #[test]
    fn the_energy_bound_stops_the_loop() {
        let mut ctl = control_loop(
            "object-centric_medium-wrap",
            SafetyConfig {
                energy_bound_j: 1e-9,
                startup_s: 0.0,
                slew_rad_s: 100.0,
                ..safety()
            },
            &[],
        );
        let pre = *ctl.controller().pre_shape();
        let mut stopped_at = None;
        for n in 0..200u64 {
            ctl.shared().measured.publish(state(pre, n as f64 * PERIOD));
            let out = ctl.tick(n, n as f64 * PERIOD).unwrap();
            if out.faults & fault::ENERGY != 0 && stopped_at.is_none() {
                stopped_at = Some((n, out.commands, ctl.controller().virtual_posture()));
            }
        }
        let (n, held, virtual_q) = stopped_at.expect("the bound trips");
        assert!(n > 0);
        assert_eq!(ctl.last_output().unwrap().commands, held, "held since the stop");
        assert_eq!(ctl.controller().virtual_posture(), virtual_q, "the controller no longer steps");
        assert_eq!(ctl.supervisor().counts().energy_stops, 1);
    }

    /// Disabled actuators (profile `disabled_actuators`) are held at their value.
    #[test]
    fn disabled_actuators_are_held_in_the_loop() {
        let mut ctl = control_loop(
            "object-centric_medium-wrap",
            SafetyConfig {
                startup_s: 0.0,
                slew_rad_s: 100.0,
                ..safety()
            },
            &[("rh_FFJ0".into(), 0.3)],
        );
        let hand = ctl.controller().hand().clone();
        let k = hand.actuator_index("FFJ0").unwrap();
        let pre = *ctl.controller().pre_shape();
        for n in 0..100u64 {
            ctl.shared().measured.publish(state(pre, n as f64 * PERIOD));
            let out = ctl.tick(n, n as f64 * PERIOD).unwrap();
            if n > 0 {
                assert_eq!(out.commands[k], 0.3, "tick {n}");
            }
        }
    }

    #[test]
    fn command_decimation_publishes_every_nth_tick() {
        let p = profile("hand-centric_power-sphere");
        let hand = p.hand().unwrap();
        let controller = p.controller(&hand).unwrap();
        let mut ctl = ControlLoop::new(controller, &[], safety(), PERIOD, 4, Arc::new(Shared::default())).unwrap();
        let wakes = Arc::new(AtomicU64::new(0));
        let counter = wakes.clone();
        ctl.set_output_waker(Some(Arc::new(move || {
            counter.fetch_add(1, Ordering::Relaxed);
        })));
        let mut published = Vec::new();
        for n in 0..12u64 {
            ctl.shared().measured.publish(state([0.0; N_JOINTS], n as f64 * PERIOD));
            if ctl.tick(n, n as f64 * PERIOD).is_some() {
                published.push(n);
            }
        }
        assert_eq!(published, vec![0, 4, 8]);
        assert_eq!(ctl.shared().outputs.published(), 3);
        assert_eq!(wakes.load(Ordering::Relaxed), 3, "the I/O thread is woken once per output");
    }

    /// The real loop with sleeping, against the sim port on an I/O thread: absolute deadlines
    /// (ticks × period of solver time, no drift), every state delivered, shutdown flushed.
    #[test]
    fn the_threaded_loop_runs_on_absolute_deadlines() {
        let p = profile("hand-centric_power-sphere");
        let hand = p.hand().unwrap();
        let controller = p.controller(&hand).unwrap();
        let shared = Arc::new(Shared::default());
        let period = 0.004;
        let mut ctl = ControlLoop::new(controller, &[], safety(), period, 1, shared.clone()).unwrap();
        let mut port = SimPort::new(SimHand::new(&hand, [0.0; N_JOINTS], SimHandParams::default()), 1.0 / period);
        let io = {
            let shared = shared.clone();
            std::thread::spawn(move || {
                io_loop(&mut port, &shared, poll_timeout(period));
                port
            })
        };
        let stop = AtomicBool::new(false);
        let t0 = rt::now_s();
        let ticks = ctl.run(&stop, Some(100));
        let wall = rt::now_s() - t0;
        shared.io_stop.store(true, Ordering::Release);
        let port = io.join().unwrap();
        assert_eq!(ticks, 100);
        let stats = &shared.stats;
        let skipped = stats.skipped.load(Ordering::Relaxed);
        // Solver time = tick index × period.
        assert!((stats.time_s() - (99 + skipped) as f64 * period).abs() < 1e-12);
        // Absolute deadlines: 100 ticks take 100 periods (+ one of lead-in), not more.
        assert!(wall >= 100.0 * period, "{wall}");
        assert!(wall < 100.0 * period + 0.2, "{wall}");
        // The final hold went out.
        let last = ctl.last_output().unwrap();
        assert!(last.faults & fault::SHUTDOWN != 0);
        assert_eq!(shared.last_sent.load(Ordering::Relaxed), last.seq, "flushed");
        assert_eq!(last.seq, shared.outputs.published());
        assert!(shared.states_received.load(Ordering::Relaxed) > 50);
        assert!(port.hand().position().iter().all(|q| q.is_finite()));
    }
}

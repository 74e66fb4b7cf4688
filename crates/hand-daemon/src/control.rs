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
//!
//! Run-time commands ([`crate::runtime`], taken between ticks from a lock-free ring, so the
//! tick stays allocation-free): `hold` holds the last safe command ([`fault::COMMANDED_HOLD`])
//! and freezes the phase (controller and schedule time stop); `start` resumes it, or starts
//! the grasp from the pre-shape when released / idle; `release` moves the virtual hand back to
//! the pre-shape along a [`StartUp`] path from where it is ([`Phase::Releasing`]) and waits
//! there ([`Phase::Idle`]) for `start`; a profile switch swaps the controller in (the old one
//! goes back to the command thread to be dropped) and runs the start-up from the measured
//! posture to the new pre-shape, then the grasp if it was started; an object goes to
//! [`Controller::set_object`]. With `[loop] start_on_command` the loop waits at the
//! pre-shape after the start-up for `start`.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use vm_grasp::{Commands, Controller, DisabledActuators, N_ACTUATORS};

use crate::config::{DaemonConfig, SafetyConfig, Trigger};
use crate::io::{fault, HandPort, InputFault, Latest, MeasuredState, Output, OutputWaker};
use crate::ros::commands::GraspCommand;
use crate::rt;
use crate::runtime::{ControlCommand, Mailboxes};
use crate::safety::{StartUp, Supervisor};
use crate::state_record::{self, StateRecord, Tap, MAX_TAPS};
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
    /// Control → reporting: the link to the hand is lost now ([`Supervisor::link_lost`]).
    pub link_lost: AtomicBool,
    /// The thread running [`ControlLoop::run`]. It parks where it waits for the I/O thread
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
    fn shift(&mut self, ticks: u64) {
        match self {
            Phase::StartUp { tick0, .. } | Phase::Running { tick0 } | Phase::Releasing { tick0, .. } => *tick0 += ticks,
            Phase::Waiting | Phase::Idle => {}
        }
    }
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
    /// What starts a tick.
    trigger: Trigger,
    waker: Option<OutputWaker>,
    mail: Option<Arc<Mailboxes>>,
    /// Run the grasp after the start-up / a release (false: wait at the pre-shape).
    go: bool,
    /// Tick at which a `hold` command began.
    held_since: Option<u64>,
    /// A replaced controller the retired ring had no room for (retried each tick).
    retired: Option<Box<Controller>>,
    /// Where each tick's [`StateRecord`] goes.
    taps: [Option<Arc<Tap>>; MAX_TAPS],
    /// The record of the latest tick.
    record: StateRecord,
    /// Step the controller for the next tick right after a tick ([`ControlLoop::prepare`]).
    precompute: bool,
    /// The tick the controller was already stepped for by [`ControlLoop::prepare`], and
    /// whether that step succeeded.
    prepared: Option<(u64, bool)>,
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
            trigger: Trigger::Clock,
            waker: None,
            mail: None,
            go: true,
            held_since: None,
            retired: None,
            taps: Default::default(),
            record: StateRecord::default(),
            precompute: false,
            prepared: None,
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
        control.set_start_on_command(config.control.start_on_command);
        control.set_trigger(config.control.trigger);
        control.set_precompute(config.control.precompute);
        Ok(control)
    }

    /// Wakes `spin_us` before each deadline and spins the rest ([`rt::sleep_until_ns_spin`]).
    pub fn set_spin_us(&mut self, spin_us: u32) {
        self.spin_ns = spin_us as u64 * 1000;
    }

    /// Tick on each new joint state (within half a period after the deadline at the latest)
    /// instead of on the clock; see [`crate::config::Trigger`].
    pub fn set_trigger_on_joint_states(&mut self, on: bool) {
        self.set_trigger(if on { Trigger::JointStates } else { Trigger::Clock });
    }

    /// What starts a tick ([`Trigger`]: the clock, new joint states, or lock-step).
    pub fn set_trigger(&mut self, trigger: Trigger) {
        self.trigger = trigger;
    }

    /// Steps the controller for the next tick as soon as a tick is done, so that the next tick
    /// only has to check its joint state, filter and publish ([`ControlLoop::prepare`];
    /// [`crate::config::LoopConfig::precompute`]).
    pub fn set_precompute(&mut self, on: bool) {
        self.precompute = on;
    }

    /// Called after each published output ([`HandPort::output_waker`]).
    pub fn set_output_waker(&mut self, waker: Option<OutputWaker>) {
        self.waker = waker;
    }

    /// Takes run-time commands from `mail` between ticks ([`crate::runtime::CommandHandler`]
    /// fills it).
    pub fn set_mailboxes(&mut self, mail: Option<Arc<Mailboxes>>) {
        self.mail = mail;
    }

    /// Feeds each tick's [`StateRecord`] into `tap` (set up before the loop runs). Fails when
    /// [`MAX_TAPS`] taps are attached already.
    pub fn add_tap(&mut self, tap: Arc<Tap>) -> Result<(), String> {
        match self.taps.iter_mut().find(|t| t.is_none()) {
            Some(slot) => {
                *slot = Some(tap);
                Ok(())
            }
            None => Err(format!("at most {MAX_TAPS} state-record taps")),
        }
    }

    /// The record of the latest tick.
    pub fn record(&self) -> &StateRecord {
        &self.record
    }

    /// Waits at the pre-shape after the start-up for a `start` command.
    pub fn set_start_on_command(&mut self, on: bool) {
        self.go = !on;
    }

    /// Whether a `hold` command holds the commands now.
    pub fn held(&self) -> bool {
        self.held_since.is_some()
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
    /// sleeping. Returns the output if one was published, and offers the tick's
    /// [`StateRecord`] to the taps. Allocation-free.
    pub fn tick(&mut self, n: u64, now_s: f64) -> Option<Output> {
        let input_faults = self.shared.input_faults.totals();
        let latest = self.shared.measured.read();
        let output = self.tick_with(n, now_s, input_faults, latest.map(|(_, s)| s));
        self.fill_record(n, now_s, input_faults, latest, output.is_some());
        for tap in self.taps.iter().flatten() {
            tap.offer(&self.record);
        }
        output
    }

    fn fill_record(&mut self, n: u64, now_s: f64, input_faults: [u64; 4], latest: Option<(u64, MeasuredState)>, published: bool) {
        let r = &mut self.record;
        r.seq += 1;
        r.tick = n;
        r.time_s = n as f64 * self.period_s;
        r.clock_s = now_s;
        r.phase = match self.phase {
            Phase::Waiting => state_record::phase::WAITING,
            Phase::StartUp { .. } => state_record::phase::START_UP,
            Phase::Running { .. } => state_record::phase::RUNNING,
            Phase::Releasing { .. } => state_record::phase::RELEASING,
            Phase::Idle => state_record::phase::IDLE,
        };
        if let Some((version, state)) = latest {
            r.measured_version = version;
            r.measured_stamp_s = state.stamp_s;
            r.measured_q = state.position;
            r.measured_qd = state.velocity;
        }
        r.virtual_q = self.controller.virtual_posture();
        if let Some(o) = &self.last_output {
            r.commands = o.commands;
        }
        r.published = published as u32;
        r.energy_j = self.controller.energy().total();
        r.period_s = self.last_period_ns as f64 * 1e-9;
        r.exec_s = self.last_exec_ns as f64 * 1e-9;
        r.input_faults = input_faults;
    }

    /// [`ControlLoop::tick`] with its inputs given: the input-fault totals and the latest
    /// joint state (what replay feeds from a recording).
    pub fn tick_with(&mut self, n: u64, now_s: f64, input_faults: [u64; 4], latest: Option<MeasuredState>) -> Option<Output> {
        let mut hold = self.supervisor.note_input_faults(input_faults);
        // Lock-step: the tick is this state's by construction; its age on the wall clock (the
        // control thread descheduled on a busy machine) says nothing about the hand.
        let check_s = match (self.trigger, latest) {
            (Trigger::LockStep, Some(s)) => s.stamp_s,
            _ => now_s,
        };
        let fresh = match self.supervisor.check_state(check_s, latest) {
            Ok(s) => {
                self.last_measured = Some(s);
                true
            }
            Err(bits) => {
                hold |= bits;
                false
            }
        };
        self.record.faults = hold;
        self.shared.link_lost.store(self.supervisor.link_lost(), Ordering::Relaxed);
        self.take_commands(n);
        if self.phase == Phase::Waiting {
            // Start only from a good, fresh measurement; until then nothing is sent.
            let m = match self.last_measured {
                Some(m) if fresh && hold == 0 => m,
                _ => return None,
            };
            if self.held_since.is_some() {
                self.held_since = Some(n);
            }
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
        // A step prepared for this tick counts only if the loop still runs (a hold, release or
        // switch since then discards it).
        let prepared = self.prepared.take();
        if self.held_since.is_some() {
            hold |= fault::COMMANDED_HOLD;
        }
        match self.phase {
            _ if self.held_since.is_some() => {}
            Phase::StartUp { plan, tick0 } => {
                let ts = n.saturating_sub(tick0) as f64 * self.period_s;
                self.controller.reset_to(&plan.posture(ts));
                extra |= fault::STARTUP;
                if plan.done(ts) {
                    self.phase = if self.go { Phase::Running { tick0: n + 1 } } else { Phase::Idle };
                }
            }
            Phase::Releasing { plan, tick0 } => {
                let ts = n.saturating_sub(tick0) as f64 * self.period_s;
                self.controller.reset_to(&plan.posture(ts));
                extra |= fault::RELEASED;
                if plan.done(ts) {
                    self.phase = if self.go { Phase::Running { tick0: n + 1 } } else { Phase::Idle };
                }
            }
            Phase::Idle => extra |= fault::RELEASED,
            Phase::Running { tick0 } => {
                if !self.supervisor.stopped() {
                    let stepped = match prepared {
                        // Already stepped for this tick between the ticks.
                        Some((_, ok)) => ok,
                        None => {
                            let m = self.last_measured.expect("a state before running");
                            let t = n.saturating_sub(tick0) as f64 * self.period_s;
                            self.controller.step(t, &m.position, &m.velocity).is_ok()
                        }
                    };
                    if stepped {
                        self.supervisor.check_energy(self.controller.energy().total());
                    } else {
                        self.supervisor.controller_failed();
                    }
                }
            }
            Phase::Waiting => unreachable!("started above"),
        }
        self.controller.commands(&mut target);
        let (commands, bits) = self.supervisor.filter(&target, hold)?;
        self.record.faults = bits | extra;
        if let Some(mail) = &self.mail {
            mail.stopped.store(self.supervisor.stopped(), Ordering::Relaxed);
        }
        if !n.is_multiple_of(self.decimation) {
            return None;
        }
        Some(self.publish(n, commands, bits | extra))
    }

    /// Applies the run-time commands queued since the previous tick, in order; gives replaced
    /// controllers back. Allocation-free (a replaced controller is moved, never dropped here).
    fn take_commands(&mut self, n: u64) {
        let Some(mail) = self.mail.clone() else { return };
        if let Some(old) = self.retired.take() {
            self.retired = mail.retired.push(old).err();
        }
        while let Some(command) = mail.commands.pop() {
            match command {
                ControlCommand::Grasp(g) => self.grasp(g, n),
                ControlCommand::SetObject(spec, pose) => {
                    if self.controller.set_object(spec, pose).is_err() {
                        mail.object_failures.fetch_add(1, Ordering::Relaxed);
                    }
                }
                ControlCommand::Switch(mut next, held) => {
                    std::mem::swap(&mut self.controller, &mut *next);
                    self.supervisor.set_held_actuators(held);
                    if self.retired.is_none() {
                        self.retired = mail.retired.push(next).err();
                    } else {
                        // Not reached while the command thread keeps to MAX_SWITCHES_IN_FLIGHT.
                        // Leaked rather than freed here: the control thread never frees.
                        std::mem::forget(next);
                    }
                    if self.held_since.take().is_some() {
                        self.go = true;
                    }
                    if let (Some(m), true) = (self.last_measured, self.phase != Phase::Waiting) {
                        let plan = StartUp::plan(
                            self.controller.hand(),
                            &m.position,
                            self.controller.pre_shape(),
                            self.supervisor.params(),
                        );
                        self.phase = Phase::StartUp { plan, tick0: n };
                    }
                }
            }
            mail.applied.fetch_add(1, Ordering::Relaxed);
        }
        // Dropping `mail` (an Arc clone) only decrements the count: `self.mail` holds it.
    }

    fn grasp(&mut self, g: GraspCommand, n: u64) {
        match g {
            GraspCommand::Hold => {
                if self.held_since.is_none() {
                    self.held_since = Some(n);
                }
            }
            GraspCommand::Start => {
                if let Some(h) = self.held_since.take() {
                    self.phase.shift(n.saturating_sub(h));
                }
                self.go = true;
                if self.phase == Phase::Idle {
                    self.phase = Phase::Running { tick0: n };
                }
            }
            GraspCommand::Release => {
                self.held_since = None;
                self.go = false;
                if matches!(self.phase, Phase::Running { .. } | Phase::Idle) {
                    let plan = StartUp::plan(
                        self.controller.hand(),
                        &self.controller.virtual_posture(),
                        self.controller.pre_shape(),
                        self.supervisor.params(),
                    );
                    self.phase = Phase::Releasing { plan, tick0: n };
                }
            }
        }
    }

    /// With [`ControlLoop::set_precompute`] on: steps the controller now for tick `n` (the next
    /// one), between the ticks, so that tick `n` publishes as soon as its joint state is
    /// checked — the controller's ≈ 0.1 ms leave the state-to-command path. Only while the
    /// grasp runs (not held, not stopped, no run-time command waiting) and only for controllers
    /// that do not read the measured state ([`Controller::reads_measured_state`]): their step
    /// does not depend on the joint state tick `n` will read, so the commands are bit for bit
    /// those of stepping inside tick `n`. A run-time command that arrives after the prepared
    /// step takes effect one tick later. Replay calls it exactly as the loop does.
    /// Allocation-free.
    pub fn prepare(&mut self, n: u64) {
        self.prepared = None;
        let Phase::Running { tick0 } = self.phase else { return };
        let pending = self.mail.as_ref().is_some_and(|m| !m.commands.is_empty());
        if !self.precompute || pending || self.held_since.is_some() || self.supervisor.stopped() || self.controller.reads_measured_state() {
            return;
        }
        let Some(m) = self.last_measured else { return };
        let t = n.saturating_sub(tick0) as f64 * self.period_s;
        let ok = self.controller.step(t, &m.position, &m.velocity).is_ok();
        self.prepared = Some((n, ok));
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

    fn prepare_timed(&mut self, n: u64) {
        if self.precompute {
            // Let the I/O thread send the output first: on a busy machine this (real-time)
            // thread would otherwise keep the CPU for the step it prepares. Bounded wait.
            if let Some(seq) = self.last_output.map(|o| o.seq) {
                let give_up = rt::now_ns() + (self.period_ns / 4).min(1_000_000);
                loop {
                    let now = rt::now_ns();
                    if self.shared.last_sent.load(Ordering::Acquire) >= seq || now >= give_up {
                        break;
                    }
                    std::thread::park_timeout(std::time::Duration::from_nanos(give_up - now));
                }
            }
            let begin = rt::now_ns();
            self.prepare(n);
            self.shared.stats.prepare.record(rt::now_ns() - begin);
        }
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
        let mut seen_state = self.shared.measured.published();
        // The thread that runs the loop is the one the I/O thread wakes (set once per Shared).
        let _ = self.shared.control_thread.set(std::thread::current());
        while !stop.load(Ordering::Relaxed) && max_ticks.is_none_or(|m| executed < m) {
            let deadline = start + n * period;
            if self.trigger == Trigger::LockStep {
                // One tick per new state, whenever it comes; no deadline, no give-up. Parked
                // until the I/O thread's unpark (Shared::publish_state); the timeout only
                // bounds how late a stop is noticed.
                while self.shared.measured.published() == seen_state && !stop.load(Ordering::Relaxed) {
                    std::thread::park_timeout(std::time::Duration::from_millis(20));
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                seen_state = self.shared.measured.published();
            } else if self.trigger == Trigger::JointStates {
                // Park until the I/O thread's unpark (Shared::publish_state), not a spin: a
                // spinning thread starves the DDS threads on small machines. Give up half a
                // period after the deadline (a silent hand).
                let give_up = deadline + period / 2;
                loop {
                    let now = rt::now_ns();
                    if self.shared.measured.published() != seen_state || now >= give_up || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    std::thread::park_timeout(std::time::Duration::from_nanos(give_up - now));
                }
                seen_state = self.shared.measured.published();
            } else {
                rt::sleep_until_ns_spin(deadline, self.spin_ns);
            }
            let wake = rt::now_ns();
            let stats = &self.shared.stats;
            if self.trigger != Trigger::LockStep {
                stats.wake_latency.record(wake.saturating_sub(deadline));
            }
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
            if self.trigger == Trigger::LockStep {
                // The tick count is the state count.
                n = next;
                self.prepare_timed(n);
                continue;
            }
            if self.trigger == Trigger::JointStates {
                // Ticks follow the states; the deadlines only bound the wait.
                n = next.max((end.saturating_sub(start)) / period);
                self.prepare_timed(n);
                continue;
            }
            if end > start + next * period {
                stats.misses.fetch_add(1, Ordering::Relaxed);
                let current = (end - start) / period;
                if current > next {
                    stats.skipped.fetch_add(current - next, Ordering::Relaxed);
                    next = current;
                }
            }
            n = next;
            self.prepare_timed(n);
        }
        self.shutdown(n);
        executed
    }
}

/// The I/O thread's loop: poll the port (joint states → [`Shared::measured`], dropped messages
/// counted), send each new output; after [`Shared::io_stop`] one more pass flushes the last
/// output (the shutdown hold).
pub fn io_loop(port: &mut dyn HandPort, shared: &Shared, poll_timeout: Duration) {
    io_loop_tapped(port, shared, poll_timeout, None)
}

/// [`io_loop`] that also hands each received joint state (with its version, the one the
/// control loop's [`StateRecord::measured_version`] names) and each sent output to `tap` (the
/// recorder; non-blocking, allocation-free: a full tap drops and counts).
pub fn io_loop_tapped(port: &mut dyn HandPort, shared: &Shared, poll_timeout: Duration, tap: Option<&crate::recording::IoTap>) {
    let mut last_sent = 0;
    loop {
        let stopping = shared.io_stop.load(Ordering::Acquire);
        match port.poll(poll_timeout) {
            Some(Ok(state)) => {
                shared.publish_state(state);
                shared.states_received.fetch_add(1, Ordering::Relaxed);
                if let Some(tap) = tap {
                    tap.offer_state(shared.measured.published(), &state);
                }
            }
            Some(Err(f)) => shared.input_faults.count(f),
            None => {}
        }
        if let Some((version, output)) = shared.outputs.read() {
            if version != last_sent {
                port.send(&output);
                if let Some(tap) = tap {
                    tap.offer_output(rt::now_ns(), &output);
                }
                last_sent = version;
                shared.note_sent(output.seq);
            }
        }
        if stopping {
            port.flush();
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
            link_lost_periods: 20,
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

    /// A loop with run-time commands (no DDS): the command handler on the test thread, the sim
    /// hand stepped in lock-step with the ticks.
    struct Rig {
        ctl: ControlLoop,
        sim: SimPort,
        handler: crate::runtime::CommandHandler,
        n: u64,
    }

    impl Rig {
        fn new(name: &str) -> Rig {
            let mut ctl = control_loop(name, safety(), &[]);
            let mail = Arc::new(Mailboxes::default());
            ctl.set_mailboxes(Some(mail.clone()));
            let handler = crate::runtime::CommandHandler::new(profile(name), DaemonConfig::default(), mail).unwrap();
            let hand = ctl.controller().hand().clone();
            let sim = SimPort::new(SimHand::new(&hand, [0.0; N_JOINTS], SimHandParams::default()), 1.0 / PERIOD);
            Rig { ctl, sim, handler, n: 0 }
        }

        fn step(&mut self) -> Output {
            if let Some(o) = self.ctl.last_output() {
                self.sim.send(o);
            }
            let mut m = self.sim.step_now();
            m.stamp_s = self.n as f64 * PERIOD;
            self.ctl.shared().measured.publish(m);
            let out = self.ctl.tick(self.n, self.n as f64 * PERIOD).unwrap();
            self.n += 1;
            out
        }

        /// `ticks` ticks; asserts no command moves more than the slew limit per tick.
        fn run(&mut self, ticks: u64) -> Output {
            let mut previous = self.ctl.last_output().map(|o| o.commands);
            let mut out = None;
            for _ in 0..ticks {
                let o = self.step();
                if let Some(p) = previous {
                    for (k, (c, p)) in o.commands.iter().zip(&p).enumerate() {
                        assert!((c - p).abs() <= 2.0 * PERIOD + 1e-12, "tick {}, actuator {k}: a jump", self.n);
                    }
                }
                previous = Some(o.commands);
                out = Some(o);
            }
            out.unwrap()
        }

        /// Runs the start-up, then `ticks` more.
        fn run_grasp(&mut self, ticks: u64) -> Output {
            while !matches!(self.ctl.phase(), Phase::Running { .. }) {
                assert!(self.n < 2000, "no start-up end");
                self.run(1);
            }
            self.run(ticks)
        }

        fn send(&mut self, command: crate::ros::RuntimeCommand) -> Result<String, String> {
            self.handler.handle(command)
        }
    }

    fn grasp(g: GraspCommand) -> crate::ros::RuntimeCommand {
        crate::ros::RuntimeCommand::Grasp(g)
    }

    fn object(text: &str) -> crate::ros::RuntimeCommand {
        crate::ros::commands::parse_object_spec(text).unwrap()
    }

    /// `hold` freezes the commands and the controller; `start` resumes within the slew limit.
    #[test]
    fn hold_freezes_and_start_resumes() {
        let mut rig = Rig::new("object-centric_medium-wrap");
        rig.run_grasp(60);
        assert!(matches!(rig.ctl.phase(), Phase::Running { .. }));
        rig.send(grasp(GraspCommand::Hold)).unwrap();
        let held = rig.step();
        assert!(held.faults & fault::COMMANDED_HOLD != 0);
        let virtual_q = rig.ctl.controller().virtual_posture();
        for _ in 0..30 {
            let o = rig.step();
            assert_eq!(o.commands, held.commands, "held");
            assert!(o.faults & fault::COMMANDED_HOLD != 0);
        }
        assert_eq!(rig.ctl.controller().virtual_posture(), virtual_q, "the controller is frozen");
        assert!(rig.ctl.held());
        rig.send(grasp(GraspCommand::Start)).unwrap();
        let o = rig.run(30);
        assert_eq!(o.faults & fault::HOLDING, 0);
        assert!(!rig.ctl.held());
        assert_ne!(rig.ctl.controller().virtual_posture(), virtual_q, "it steps again");
    }

    /// `release` moves back to the pre-shape without a jump and stays there; `start` grasps again.
    #[test]
    fn release_returns_smoothly_to_the_pre_shape() {
        let mut rig = Rig::new("object-centric_medium-wrap");
        rig.run_grasp(120);
        let pre = *rig.ctl.controller().pre_shape();
        let ffj3 = rig.ctl.controller().hand().joint_index("FFJ3").unwrap();
        assert!(rig.ctl.controller().virtual_posture()[ffj3] > pre[ffj3] + 0.02, "grasping");
        rig.send(grasp(GraspCommand::Release)).unwrap();
        rig.run(1);
        assert!(matches!(rig.ctl.phase(), Phase::Releasing { .. }));
        let o = rig.run(200);
        assert_eq!(rig.ctl.phase(), Phase::Idle);
        assert!(o.faults & fault::RELEASED != 0);
        assert_eq!(rig.ctl.controller().virtual_posture(), pre, "at the pre-shape");
        let mut expected = [0.0; N_ACTUATORS];
        rig.ctl.controller().commands(&mut expected);
        assert_eq!(o.commands, expected, "the hand is commanded to the pre-shape");
        let o2 = rig.run(20);
        assert_eq!(o2.commands, o.commands, "and stays there");
        rig.send(grasp(GraspCommand::Start)).unwrap();
        rig.run(60);
        assert!(matches!(rig.ctl.phase(), Phase::Running { .. }));
        assert!(rig.ctl.controller().virtual_posture()[ffj3] > pre[ffj3], "grasping again");
    }

    /// A profile switch swaps the controller without a command jump, runs the start-up to the
    /// new pre-shape and then the new grasp; the old controller goes back to the command thread.
    #[test]
    fn switching_profile_swaps_the_controller_smoothly() {
        let mut rig = Rig::new("object-centric_medium-wrap");
        rig.run(80);
        let path = vm_grasp::project_path("configs/hand-centric_power-sphere.toml");
        let c = crate::ros::commands::parse_profile(path.to_str().unwrap()).unwrap();
        rig.send(c).unwrap();
        rig.run(1);
        assert_eq!(rig.ctl.controller().kind().to_string(), "hand-centric power-sphere");
        assert!(matches!(rig.ctl.phase(), Phase::StartUp { .. }));
        rig.run(200);
        assert!(matches!(rig.ctl.phase(), Phase::Running { .. }));
        assert_eq!(rig.handler.mailboxes().retired.len(), 1, "the old controller is back");
        rig.handler.collect();
        assert!(rig.handler.mailboxes().retired.is_empty());
        let summary = crate::daemon::summary(
            &rig.ctl,
            &profile("object-centric_medium-wrap"),
            &DaemonConfig::default(),
            crate::daemon::HandKind::Sim,
            Default::default(),
            "duration",
            1.0,
            rig.handler.counts(),
        );
        assert_eq!(summary.controller, "hand-centric power-sphere");
        assert_eq!(summary.runtime_commands.accepted, 1);
    }

    /// A profile switch brings the new profile's disabled actuators (held from the next tick)
    /// and frees the old profile's.
    #[test]
    fn switching_profile_applies_its_disabled_actuators() {
        let mut rig = Rig::new("object-centric_medium-wrap");
        rig.run_grasp(20);
        let rf0 = rig.ctl.controller().hand().actuator_index("rh_RFJ0").unwrap();
        let ff0 = rig.ctl.controller().hand().actuator_index("rh_FFJ0").unwrap();
        let path = vm_grasp::project_path("configs/object-centric_power-sphere.toml");
        let mut profile = vm_grasp::Profile::load(&path).unwrap();
        profile.config.disabled.push(("rh_RFJ0".into(), 0.25));
        rig.send(crate::ros::RuntimeCommand::SwitchProfile {
            path: path.clone(),
            profile: Box::new(profile),
        })
        .unwrap();
        let out = rig.run_grasp(300);
        assert_eq!(out.commands[rf0], 0.25, "the new profile's RFJ0 is held");
        assert!(out.commands[ff0] > 0.3, "FFJ0 still closes: {}", out.commands[ff0]);

        // Back to a profile without disabled actuators: RFJ0 moves again.
        let c = crate::ros::commands::parse_profile(vm_grasp::project_path("configs/object-centric_medium-wrap.toml").to_str().unwrap())
            .unwrap();
        rig.send(c).unwrap();
        let out = rig.run_grasp(300);
        assert_ne!(out.commands[rf0], 0.25, "RFJ0 is still held after switching back");
    }

    /// An object replaces the controller's (the placement policy when no pose is given); a
    /// wrong primitive, an object for a controller without one, or a bad profile are rejected
    /// with a reason and change nothing.
    #[test]
    fn objects_are_set_and_bad_commands_change_nothing() {
        let mut rig = Rig::new("object-centric_medium-wrap");
        rig.run(40);
        let before = rig.ctl.controller().object().unwrap();
        rig.send(object("cylinder:radius=0.035,half_length=0.09")).unwrap();
        rig.run(1);
        let (spec, pose) = rig.ctl.controller().object().unwrap();
        assert_eq!(
            spec,
            vm_grasp::ObjectSpec::Cylinder {
                radius: 0.035,
                half_length: 0.09
            }
        );
        assert_ne!(pose, before.1, "placed by the policy for the new radius");
        rig.send(object("cylinder:radius=0.03,half_length=0.1,position=0.01/0/0.1"))
            .unwrap();
        rig.run(1);
        assert!((rig.ctl.controller().object().unwrap().1.translation.z - 0.1).abs() < 1e-12);
        let now = rig.ctl.controller().object().unwrap();
        let e = rig.send(object("sphere:radius=0.04")).unwrap_err();
        assert!(e.starts_with("rejected object sphere") && e.contains("cylinder"), "{e}");
        let e = rig.send(object("box:half_extents=0.01/0.05/0.05")).unwrap_err();
        assert!(e.contains("box"), "{e}");
        // A profile path is read by the handler (the command thread), and a missing file rejected.
        let e = rig
            .send(crate::ros::commands::parse_profile("configs/no-such-profile.toml").unwrap())
            .unwrap_err();
        assert!(e.starts_with("rejected profile configs/no-such-profile.toml"), "{e}");
        assert!(rig.handler.mailboxes().commands.is_empty(), "nothing reaches the loop");
        rig.run(5);
        assert_eq!(rig.ctl.controller().object().unwrap(), now, "unchanged");
        assert_eq!(rig.handler.counts().rejected, 3);
        assert_eq!(rig.handler.mailboxes().object_failures.load(Ordering::Relaxed), 0);
        // A controller without an object model.
        let mut rig = Rig::new("hand-centric_power-sphere");
        rig.run(5);
        let e = rig.send(object("sphere:radius=0.04")).unwrap_err();
        assert!(e.contains("no object model"), "{e}");
        assert!(rig.ctl.controller().object().is_none());
    }

    /// With `start_on_command` the loop waits at the pre-shape after the start-up.
    #[test]
    fn start_on_command_waits_at_the_pre_shape() {
        let mut rig = Rig::new("hand-centric_power-sphere");
        rig.ctl.set_start_on_command(true);
        rig.run(150);
        assert_eq!(rig.ctl.phase(), Phase::Idle);
        assert_eq!(rig.ctl.controller().virtual_posture(), *rig.ctl.controller().pre_shape());
        rig.send(grasp(GraspCommand::Start)).unwrap();
        rig.run(2);
        assert!(matches!(rig.ctl.phase(), Phase::Running { .. }));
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

    /// `precompute`: the controller stepped between the ticks gives bit for bit the outputs of
    /// stepping inside them (object-centric: the step does not read the joint state); a
    /// feedback controller is never stepped ahead.
    #[test]
    fn precomputed_steps_publish_the_same_commands() {
        let mut plain = Rig::new("object-centric_power-sphere");
        let mut ahead = Rig::new("object-centric_power-sphere");
        ahead.ctl.set_precompute(true);
        let mut prepared = 0;
        for _ in 0..400 {
            let (a, b) = (plain.step(), ahead.step());
            assert_eq!(a, b, "tick {}", plain.n);
            assert_eq!(plain.ctl.record(), ahead.ctl.record(), "tick {}", plain.n);
            ahead.ctl.prepare(ahead.n);
            prepared += ahead.ctl.prepared.is_some() as u32;
        }
        assert!(matches!(ahead.ctl.phase(), Phase::Running { .. }));
        assert!(prepared > 200, "only {prepared} ticks prepared");

        let mut feedback = Rig::new("feedback_medium-wrap");
        feedback.ctl.set_precompute(true);
        for _ in 0..200 {
            feedback.step();
            feedback.ctl.prepare(feedback.n);
            assert!(feedback.ctl.prepared.is_none(), "a feedback controller stepped ahead");
        }
        assert!(matches!(feedback.ctl.phase(), Phase::Running { .. }));
    }
}

#[cfg(test)]
mod trigger_tests {
    use super::*;
    use crate::config::DaemonConfig;
    use std::sync::atomic::AtomicBool;

    /// With `trigger = joint-states` a tick follows each new state, not the clock: five states
    /// 2 ms apart give five ticks in ≈ 10 ms although the period is 200 ms.
    #[test]
    fn joint_state_trigger_ticks_on_arrival() {
        let profile = vm_grasp::Profile::load(vm_grasp::project_path("configs/object-centric_medium-wrap.toml")).unwrap();
        let mut config = DaemonConfig::default();
        config.control.rate_hz = Some(5.0);
        let shared = Arc::new(Shared::default());
        let mut control = ControlLoop::from_profile(&profile, &config, shared.clone()).unwrap();
        control.set_trigger_on_joint_states(true);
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

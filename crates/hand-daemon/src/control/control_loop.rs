//! [`ControlLoop`]: the controller, the supervisor and the hand-off slots; the tick as a
//! pipeline ([`ControlLoop::tick_with`]: check input → advance phase → filter → publish) and
//! the control thread's loop ([`ControlLoop::run`], waiting by its [`Wait`] policy).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use vm_grasp::{Actuation, Commands, Controller, DisabledActuators, N_ACTUATORS};

use super::bits::{self, Faults, Status};
use super::{Phase, Shared, Wait};
use crate::config::{DaemonConfig, SafetyConfig, Trigger};
use crate::error::Error;
use crate::io::{fault, MeasuredState, Output, OutputWaker};
use crate::ros::commands::GraspCommand;
use crate::rt;
use crate::runtime::{ControlCommand, Mailboxes};
use crate::safety::{StartUp, Supervisor};
use crate::state_record::{StateRecord, Tap, MAX_TAPS};

/// What [`ControlLoop::check_input`] found: this tick's input faults and whether its joint
/// state is fresh and usable.
#[derive(Clone, Copy, Debug)]
struct Input {
    faults: Faults,
    fresh: bool,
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
    /// sub-steps) with `disabled` actuators held, publishing every `decimation` ticks. An
    /// effort-mode controller gets the supervisor in torque terms ([`Supervisor::for_effort`]).
    pub fn new(
        controller: Controller,
        disabled: &[(String, f64)],
        safety: SafetyConfig,
        period_s: f64,
        decimation: u32,
        shared: Arc<Shared>,
    ) -> crate::Result<Self> {
        let mut supervisor = Supervisor::new(controller.hand(), disabled, safety, period_s)?;
        if controller.actuation() == Actuation::Effort {
            supervisor = supervisor.for_effort(controller.hand(), coupling_damping(&controller))?;
        }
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
    pub fn from_profile(profile: &vm_grasp::Profile, config: &DaemonConfig, shared: Arc<Shared>) -> crate::Result<Self> {
        let hand = profile.hand()?;
        let controller = profile.controller(&hand)?;
        let mut control = Self::new(
            controller,
            &profile.config.disabled,
            config.safety.clone(),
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

    /// Called after each published output ([`HandPort::output_waker`](crate::io::HandPort::output_waker)).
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
    pub fn add_tap(&mut self, tap: Arc<Tap>) -> Result<(), Error> {
        match self.taps.iter_mut().find(|t| t.is_none()) {
            Some(slot) => {
                *slot = Some(tap);
                Ok(())
            }
            None => Err(Error::TooManyTaps { max: MAX_TAPS }),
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
        r.phase = self.phase.code();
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
    /// joint state (what replay feeds from a recording). The pipeline: check the input, apply
    /// the run-time commands, advance the phase (start-up, running, release, …), filter the
    /// controller's commands through the supervisor, publish every `command_decimation`-th
    /// tick.
    pub fn tick_with(&mut self, n: u64, now_s: f64, input_faults: [u64; 4], latest: Option<MeasuredState>) -> Option<Output> {
        let input = self.check_input(now_s, input_faults, latest);
        self.take_commands(n);
        let status = self.advance_phase(n, input)?;
        let (commands, faults) = self.filter(input.faults.with(self.commanded_hold()))?;
        let word = bits::word(faults, status);
        self.record.faults = word;
        if let Some(mail) = &self.mail {
            mail.stopped.store(self.supervisor.stopped(), Ordering::Relaxed);
        }
        if !n.is_multiple_of(self.decimation) {
            return None;
        }
        Some(self.publish(n, commands, word))
    }

    /// Check input: new dropped messages, and the latest joint state (none, non-finite, stale,
    /// link lost) against this tick's time ([`Wait::state_clock`]); a usable state becomes the
    /// last measured one. Sets the record's fault bits to the input's (what a tick that
    /// publishes nothing reports) and the shared link-lost flag.
    fn check_input(&mut self, now_s: f64, input_faults: [u64; 4], latest: Option<MeasuredState>) -> Input {
        let mut faults = self.supervisor.note_input_faults(input_faults);
        let fresh = match self.supervisor.check_state(Wait::state_clock(self.trigger, now_s, latest), latest) {
            Ok(s) => {
                self.last_measured = Some(s);
                true
            }
            Err(bits) => {
                faults |= bits;
                false
            }
        };
        self.record.faults = faults;
        self.shared.link_lost.store(self.supervisor.link_lost(), Ordering::Relaxed);
        Input {
            faults: Faults(faults),
            fresh,
        }
    }

    /// [`fault::COMMANDED_HOLD`] while a `hold` command holds, else none.
    fn commanded_hold(&self) -> u32 {
        if self.held_since.is_some() {
            fault::COMMANDED_HOLD
        } else {
            0
        }
    }

    /// Advance phase: waiting → start-up at the first good, fresh state (`None` until then:
    /// nothing is sent); start-up and release move the virtual hand along their path; running
    /// steps the controller (or takes the step [`ControlLoop::prepare`] made) and checks its
    /// energy. A `hold` freezes all of it. Returns the phase's [`Status`].
    fn advance_phase(&mut self, n: u64, input: Input) -> Option<Status> {
        if self.phase == Phase::Waiting {
            let m = match self.last_measured {
                Some(m) if input.fresh && input.faults == Faults::NONE => m,
                _ => return None,
            };
            self.begin_start_up(n, m);
        }
        // A step prepared for this tick counts only if the loop still runs (a hold, release or
        // switch since then discards it).
        let prepared = self.prepared.take();
        if self.held_since.is_some() {
            self.track(input);
            return Some(Status::NONE);
        }
        Some(match self.phase {
            Phase::StartUp { plan, tick0 } => {
                self.follow(plan, tick0, n);
                self.track(input);
                Status::START_UP
            }
            Phase::Releasing { plan, tick0 } => {
                self.follow(plan, tick0, n);
                self.track(input);
                Status::RELEASED
            }
            Phase::Idle => {
                self.track(input);
                Status::RELEASED
            }
            Phase::Running { tick0 } => {
                self.step(n, tick0, prepared);
                Status::NONE
            }
            Phase::Waiting => unreachable!("started above"),
        })
    }

    /// The start-up from the first good state `m` at tick `n`: planned from the measured
    /// posture, the supervisor's slew reference set to its actuator positions.
    fn begin_start_up(&mut self, n: u64, m: MeasuredState) {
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

    /// Start-up or release (begun at `tick0`) at tick `n`: the virtual hand is put on its path;
    /// at its end the grasp runs from the next tick, or waits at the pre-shape.
    fn follow(&mut self, plan: StartUp, tick0: u64, n: u64) {
        let ts = n.saturating_sub(tick0) as f64 * self.period_s;
        self.controller.reset_to(&plan.posture(ts));
        if plan.done(ts) {
            self.phase = if self.go { Phase::Running { tick0: n + 1 } } else { Phase::Idle };
        }
    }

    /// Effort mode on a tick that does not step the grasp (start-up, release, idle, `hold`):
    /// the coupling's torques towards the virtual hand where it is now
    /// ([`Controller::track`]) for this tick's fresh joint state. Without one the supervisor
    /// sends its safe torque anyway. Position mode: nothing (the virtual posture is the
    /// command).
    fn track(&mut self, input: Input) {
        if self.controller.actuation() != Actuation::Effort || !input.fresh {
            return;
        }
        let Some(m) = self.last_measured else { return };
        if self.controller.track(&m.position, &m.velocity).is_err() {
            self.supervisor.controller_failed();
        }
    }

    /// The energy the bound applies to (J): the controller's total over its mechanism scale
    /// (1 in position mode; `[safety] energy_bound_j`).
    fn bounded_energy(&self) -> f64 {
        self.controller.energy().total() / self.controller.mechanism_scale()
    }

    /// The controller's step of tick `n` (controller time (n − `tick0`)·period) unless the
    /// grasp is stopped, or the one `prepared` for it; a failed step or too much energy
    /// latches a stop.
    fn step(&mut self, n: u64, tick0: u64, prepared: Option<(u64, bool)>) {
        if self.supervisor.stopped() {
            return;
        }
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
            self.supervisor.check_energy(self.bounded_energy());
        } else {
            self.supervisor.controller_failed();
        }
    }

    /// Filter: the controller's commands through the supervisor with this tick's hold bits
    /// (held, clamped, slew-limited; disabled actuators held — applied there, once). `None`
    /// before the start-up began.
    fn filter(&mut self, hold: Faults) -> Option<(Commands, Faults)> {
        let mut target: Commands = [0.0; N_ACTUATORS];
        match self.controller.actuation() {
            Actuation::Position => self.controller.commands(&mut target),
            Actuation::Effort => self.controller.efforts(&mut target),
        }
        let (commands, bits) = self.supervisor.filter(&target, hold.0)?;
        Some((commands, Faults(bits)))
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
                ControlCommand::Switch(mut next) => {
                    std::mem::swap(&mut self.controller, &mut *next);
                    self.supervisor.set_disabled(self.controller.disabled());
                    self.supervisor.set_damping(coupling_damping(&self.controller));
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

    /// The control thread's loop: waits for each tick by the [`Wait`] policy of `[loop]
    /// trigger` (absolute deadlines with the clock) until `stop` is set (or `max_ticks` ticks
    /// ran), then [`ControlLoop::shutdown`]. A tick that ends after the next deadline is a miss;
    /// if it ends more than a whole period late, the deadlines already past are skipped
    /// (counted) rather than run in a burst. Returns the ticks run. Allocation-free.
    pub fn run(&mut self, stop: &AtomicBool, max_ticks: Option<u64>) -> u64 {
        let period = self.period_ns.max(1);
        let start = rt::now_ns() + period;
        let mut n = 0u64;
        let mut executed = 0u64;
        let mut previous_wake: Option<u64> = None;
        let mut wait = Wait::new(self.trigger, self.spin_ns, &self.shared);
        // The thread that runs the loop is the one the I/O thread wakes (set once per Shared).
        let _ = self.shared.control_thread.set(std::thread::current());
        while !stop.load(Ordering::Relaxed) && max_ticks.is_none_or(|m| executed < m) {
            let deadline = start + n * period;
            if !wait.wait(&self.shared, deadline, period, stop) {
                break;
            }
            let wake = rt::now_ns();
            let stats = &self.shared.stats;
            if wait.has_deadline() {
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
            n = wait.next_tick(n, start, end, period, &self.shared);
            self.prepare_timed(n);
        }
        self.shutdown(n);
        executed
    }
}

#[cfg(test)]
#[path = "tests.rs"]
pub(crate) mod tests;

/// The coupling damping of each actuator (N·m·s/rad; 0 in position mode): the supervisor's
/// safe torque in effort mode.
fn coupling_damping(controller: &Controller) -> Commands {
    controller.coupling().map(|(_, damping)| damping)
}

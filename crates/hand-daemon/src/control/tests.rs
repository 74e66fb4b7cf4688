//! The control loop's tests (a child of [`super`]: they see its private state), and the
//! [`Rig`] other modules' tests drive a loop with.

use super::*;
use crate::control::{io_loop, poll_timeout};
use crate::io::{HandPort, InputFault};
use crate::sim_hand::{SimHand, SimHandParams, SimPort};
use std::sync::atomic::AtomicU64;
use vm_grasp::{ShadowHand, N_JOINTS};

const PERIOD: f64 = 0.008;

pub(crate) fn profile(name: &str) -> vm_grasp::Profile {
    vm_grasp::Profile::load(vm_grasp::project_path(&format!("configs/{name}.toml"))).unwrap()
}

fn safety() -> SafetyConfig {
    SafetyConfig {
        slew_rad_s: 2.0,
        stale_periods: 5,
        link_lost_periods: 20,
        energy_bound_j: 0.1,
        startup_s: 0.2,
        ..SafetyConfig::default()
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
pub(crate) struct Rig {
    pub(crate) ctl: ControlLoop,
    sim: SimPort,
    pub(crate) handler: crate::runtime::CommandHandler,
    pub(crate) n: u64,
}

impl Rig {
    pub(crate) fn new(name: &str) -> Rig {
        let mut ctl = control_loop(name, safety(), &[]);
        let mail = Arc::new(Mailboxes::default());
        ctl.set_mailboxes(Some(mail.clone()));
        let handler = crate::runtime::CommandHandler::new(profile(name), DaemonConfig::default(), mail).unwrap();
        let hand = ctl.controller().hand().clone();
        let sim = SimPort::new(SimHand::new(&hand, [0.0; N_JOINTS], SimHandParams::default()), 1.0 / PERIOD);
        Rig { ctl, sim, handler, n: 0 }
    }

    pub(crate) fn step(&mut self) -> Output {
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
    pub(crate) fn run(&mut self, ticks: u64) -> Output {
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
    pub(crate) fn run_grasp(&mut self, ticks: u64) -> Output {
        while !matches!(self.ctl.phase(), Phase::Running { .. }) {
            assert!(self.n < 2000, "no start-up end");
            self.run(1);
        }
        self.run(ticks)
    }

    pub(crate) fn send(&mut self, command: crate::ros::RuntimeCommand) -> Result<String, crate::runtime::Rejected> {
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
    let c =
        crate::ros::commands::parse_profile(vm_grasp::project_path("configs/object-centric_medium-wrap.toml").to_str().unwrap()).unwrap();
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
    let e = rig.send(object("sphere:radius=0.04")).unwrap_err().to_string();
    assert!(e.starts_with("rejected object sphere") && e.contains("cylinder"), "{e}");
    let e = rig.send(object("box:half_extents=0.01/0.05/0.05")).unwrap_err().to_string();
    assert!(e.contains("box"), "{e}");
    // A profile path is read by the handler (the command thread), and a missing file rejected.
    let e = rig
        .send(crate::ros::commands::parse_profile("configs/no-such-profile.toml").unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("rejected profile configs/no-such-profile.toml"), "{e}");
    assert!(rig.handler.mailboxes().commands.is_empty(), "nothing reaches the loop");
    rig.run(5);
    assert_eq!(rig.ctl.controller().object().unwrap(), now, "unchanged");
    assert_eq!(rig.handler.counts().rejected, 3);
    assert_eq!(rig.handler.mailboxes().object_failures.load(Ordering::Relaxed), 0);
    // A controller without an object model.
    let mut rig = Rig::new("hand-centric_power-sphere");
    rig.run(5);
    let e = rig.send(object("sphere:radius=0.04")).unwrap_err().to_string();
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

/// The profile `name` in effort mode with the default coupling.
fn effort_profile(name: &str) -> vm_grasp::Profile {
    let mut p = profile(name);
    p.config.actuation = vm_grasp::ActuationParams::effort();
    p
}

/// An effort loop on the torque-driven simulated hand with the profile's object as an obstacle
/// (put in after the start-up), stepped in lock-step; `check` sees every output.
fn run_effort(p: &vm_grasp::Profile, ticks: u64, mut check: impl FnMut(u64, &ControlLoop, &SimPort, &Output)) -> (ControlLoop, SimPort) {
    let hand = p.hand().unwrap();
    let controller = p.controller(&hand).unwrap();
    let (spec, pose) = controller.object().unwrap();
    let mut ctl = ControlLoop::new(controller, &[], safety(), PERIOD, 1, Arc::new(Shared::default())).unwrap();
    let sim = SimHand::new(&hand, [0.0; N_JOINTS], SimHandParams::default())
        .driven_by(Actuation::Effort)
        .with_obstacle(spec, pose)
        .unwrap();
    let mut sim = SimPort::new(sim, 1.0 / PERIOD).obstacle_after_startup();
    for n in 0..ticks {
        if let Some(o) = ctl.last_output() {
            sim.send(o);
        }
        let mut m = sim.step_now();
        m.stamp_s = n as f64 * PERIOD;
        ctl.shared().measured.publish(m);
        let out = ctl.tick(n, n as f64 * PERIOD).unwrap();
        check(n, &ctl, &sim, &out);
    }
    (ctl, sim)
}

/// Effort mode through the whole loop: the start-up's coupling pulls the torque-driven hand to
/// the pre-shape, the grasp closes it on the cylinder, and a finger the object blocks is pushed
/// with the coupling stiffness times the virtual finger's lead (at rest the dampers add
/// nothing). Every torque stays within its limit and the torque rate; nothing trips (the energy
/// bound applies to the mechanism in the thesis' units).
#[test]
fn effort_mode_closes_the_torque_driven_hand_on_the_object() {
    let p = effort_profile("object-centric_medium-wrap");
    let step = crate::config::DEFAULT_EFFORT_RATE_NM_S * PERIOD;
    let mut previous = [0.0; N_ACTUATORS];
    let (ctl, sim) = run_effort(&p, 600, |n, ctl, _, out| {
        assert_eq!(ctl.supervisor().actuation(), Actuation::Effort);
        assert_eq!(out.faults & fault::HOLDING, 0, "tick {n}: {:#x}", out.faults);
        let limits = ctl.supervisor().effort_limits();
        for k in 0..N_ACTUATORS {
            assert!(out.commands[k].abs() <= limits[k], "tick {n}, actuator {k}: {}", out.commands[k]);
            assert!(
                (out.commands[k] - previous[k]).abs() <= step + 1e-12,
                "tick {n}, actuator {k}: a jump"
            );
        }
        previous = out.commands;
    });
    assert!(matches!(ctl.phase(), Phase::Running { .. }));
    let hand = ctl.controller().hand();
    let pre = ctl.controller().pre_shape();
    let j = hand.joint_index("FFJ3").unwrap();
    let k = hand.actuator_index("FFJ3").unwrap();
    let q = sim.hand().position()[j];
    assert!(q > pre[j] + 0.05, "the finger closed: {q} from {}", pre[j]);
    assert!(sim.hand().rejected_moves() > 0, "on the object");
    let lead = ctl.controller().virtual_posture()[j] - q;
    assert!(lead > 0.01, "the virtual finger is inside the object: {lead} rad ahead");
    let stiffness = ctl.controller().coupling()[k].0;
    let torque = ctl.last_output().unwrap().commands[k];
    assert!(
        (torque - stiffness * lead).abs() < 0.1 * torque.abs() + 1e-3,
        "{torque} N·m vs k·lead = {}",
        stiffness * lead
    );
}

/// Effort mode: a stale joint state sends 0 N·m (the hand goes limp), not the last torque; a
/// commanded hold freezes the virtual hand and keeps the grip (its coupling still pulls).
#[test]
fn effort_mode_goes_limp_on_a_stale_state_and_holds_its_grip_on_hold() {
    let p = effort_profile("object-centric_medium-wrap");
    let (mut ctl, _) = run_effort(&p, 500, |_, _, _, _| {});
    let hand = ctl.controller().hand().clone();
    let k = hand.actuator_index("FFJ3").unwrap();
    let gripping = ctl.last_output().unwrap().commands[k];
    assert!(gripping > 0.01, "{gripping}");
    let last = ctl.shared().measured.read().unwrap().1;
    // Hold: the grip stays.
    let mail = Arc::new(Mailboxes::default());
    ctl.set_mailboxes(Some(mail.clone()));
    mail.commands.push(ControlCommand::Grasp(GraspCommand::Hold)).ok().unwrap();
    let virtual_q = ctl.controller().virtual_posture();
    let mut held = None;
    for n in 500..520u64 {
        let mut m = last;
        m.stamp_s = n as f64 * PERIOD;
        ctl.shared().measured.publish(m);
        let out = ctl.tick(n, n as f64 * PERIOD).unwrap();
        assert!(out.faults & fault::COMMANDED_HOLD != 0);
        // The coupling at the frozen virtual hand (evaluated at the tick's end, where the step's
        // torque was at its last sub-step's start): the grip, and the same every tick.
        assert!(
            (out.commands[k] - gripping).abs() < 0.2 * gripping,
            "tick {n}: {} vs {gripping}",
            out.commands[k]
        );
        assert_eq!(*held.get_or_insert(out.commands), out.commands, "tick {n}");
    }
    assert_eq!(ctl.controller().virtual_posture(), virtual_q, "frozen");
    // No new state for 6 periods: limp.
    let out = (520..=525u64).map(|n| ctl.tick(n, n as f64 * PERIOD).unwrap()).last().unwrap();
    assert!(out.faults & fault::STALE != 0);
    assert_eq!(out.commands, [0.0; N_ACTUATORS]);
    // Shutdown: limp too.
    assert_eq!(ctl.shutdown(526).unwrap().commands, [0.0; N_ACTUATORS]);
}

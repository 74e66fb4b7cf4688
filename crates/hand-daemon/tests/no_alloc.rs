//! No allocation on the control thread: a counting global allocator counts, per thread, every
//! alloc / realloc / dealloc while a thread has counting switched on. The real control loop
//! ([`ControlLoop::run`]: absolute-deadline sleeping, the tick body with start-up, controller
//! steps, the safety filter, holds on stale and dropped messages, publishing, and the final
//! shutdown hold) runs ≥ 10 000 ticks on the test thread with counting on, while the sim hand
//! runs on an I/O thread (not counted) behind a port that also injects bad messages and gaps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use hand_daemon::config::{DaemonConfig, SafetyConfig};
use hand_daemon::control::{io_loop, poll_timeout, ControlLoop, Phase, Shared};
use hand_daemon::io::{HandPort, InputFault, MeasuredState, Output};
use hand_daemon::sim_hand::{SimHand, SimHandParams, SimPort};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations (and frees) made by `f` on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> (u64, R) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|on| on.set(true));
    let r = f();
    COUNTING.with(|on| on.set(false));
    (COUNT.with(|c| c.get()), r)
}

#[test]
fn the_counter_sees_allocations() {
    let (n, v) = allocations(|| std::hint::black_box(vec![1u8; 10]));
    assert!(n >= 1, "the counting allocator must see a Vec");
    drop(v);
    let (n, _) = allocations(|| std::hint::black_box(String::from("x")).len());
    assert!(n >= 2, "and a String's alloc and free");
    let (n, _) = allocations(|| std::hint::black_box(3 + 4));
    assert_eq!(n, 0);
}

/// The sim port, plus a bad message every 97th poll and a 40 ms gap in the joint states
/// (stale) after 1.5 s.
struct FaultyPort {
    inner: SimPort,
    polls: u64,
    gap: (f64, f64),
}

impl HandPort for FaultyPort {
    fn poll(&mut self, timeout: Duration) -> Option<Result<MeasuredState, InputFault>> {
        let r = self.inner.poll(timeout)?;
        self.polls += 1;
        let now = hand_daemon::rt::now_s();
        if now > self.gap.0 && now < self.gap.1 {
            return None;
        }
        if self.polls.is_multiple_of(97) {
            return Some(Err(if self.polls.is_multiple_of(2) {
                InputFault::NonFinite { joint: "rh_FFJ3" }
            } else {
                InputFault::Missing { joint: "rh_THJ1" }
            }));
        }
        Some(r)
    }
    fn send(&mut self, output: &Output) {
        self.inner.send(output)
    }
}

/// The object-centric medium wrap (the profile `MEDIUM_WRAP`) at `rate` Hz × 2 sub-steps with a
/// loose slew limit, a `startup_s` start-up and commands every `decimation` ticks, for the
/// allocation tests: its profile, configuration, shared slots and loop.
fn fast_loop(rate: f64, startup_s: f64, decimation: u32) -> (vm_grasp::Profile, DaemonConfig, Arc<Shared>, ControlLoop) {
    fast_loop_in(vm_grasp::Actuation::Position, rate, startup_s, decimation)
}

/// [`fast_loop`] with the profile in `actuation` mode (effort: the default coupling).
fn fast_loop_in(
    actuation: vm_grasp::Actuation,
    rate: f64,
    startup_s: f64,
    decimation: u32,
) -> (vm_grasp::Profile, DaemonConfig, Arc<Shared>, ControlLoop) {
    let mut profile = vm_grasp::Profile::load(vm_grasp::project_path(MEDIUM_WRAP)).unwrap();
    profile.config.actuation.mode = actuation;
    let mut config = DaemonConfig::default();
    config.control.rate_hz = Some(rate);
    config.control.substeps = Some(2);
    config.control.command_decimation = decimation;
    config.safety = SafetyConfig {
        slew_rad_s: 50.0,
        startup_s,
        stale_periods: 20,
        ..SafetyConfig::default()
    };
    hand_daemon::config::apply_timing(&mut profile, &config);
    let shared = Arc::new(Shared::default());
    let control = ControlLoop::from_profile(&profile, &config, shared.clone()).unwrap();
    (profile, config, shared, control)
}

const MEDIUM_WRAP: &str = "configs/object-centric_medium-wrap.toml";

/// Runs `control` for `ticks` ticks on this thread with allocation counting on, while an I/O
/// thread (not counted) serves `port` at `rate` Hz; stops the I/O thread after. Returns the
/// allocations and frees counted and the ticks run.
fn run_counted(control: &mut ControlLoop, shared: &Arc<Shared>, mut port: impl HandPort + 'static, rate: f64, ticks: u64) -> (u64, u64) {
    let io = {
        let shared = shared.clone();
        std::thread::spawn(move || io_loop(&mut port, &shared, poll_timeout(1.0 / rate)))
    };
    let stop = AtomicBool::new(false);
    let counted = allocations(|| control.run(&stop, Some(ticks)));
    shared.io_stop.store(true, Ordering::Release);
    io.join().unwrap();
    counted
}

/// The simulated hand (driven as `control`'s controller commands) with the controller's object
/// as an obstacle, at `rate` Hz, behind a [`FaultyPort`] whose 40 ms gap starts `gap_after_s`
/// from now.
fn faulty_obstacle_port(hand: &vm_grasp::ShadowHand, control: &ControlLoop, rate: f64, gap_after_s: f64) -> FaultyPort {
    let (spec, pose) = control.controller().object().unwrap();
    let sim = SimHand::new(hand, [0.0; 24], SimHandParams::default())
        .driven_by(control.controller().actuation())
        .with_obstacle(spec, pose)
        .unwrap();
    let t0 = hand_daemon::rt::now_s();
    FaultyPort {
        inner: SimPort::new(sim, rate),
        polls: 0,
        gap: (t0 + gap_after_s, t0 + gap_after_s + 0.04),
    }
}

#[test]
fn the_control_loop_does_not_allocate_over_10000_ticks() {
    const TICKS: u64 = 10_000;
    const RATE: f64 = 4000.0;
    let (profile, _, shared, mut control) = fast_loop(RATE, 0.25, 2);
    let hand = profile.hand().unwrap();
    let port = faulty_obstacle_port(&hand, &control, RATE, 1.5);
    let (n, ticks) = run_counted(&mut control, &shared, port, RATE, TICKS);
    assert_eq!(ticks, TICKS);
    assert_eq!(n, 0, "the control loop allocated or freed {n} times in {TICKS} ticks");
    // It went through every path: start-up, running, holds on stale and dropped messages.
    assert!(matches!(control.phase(), Phase::Running { .. }), "{:?}", control.phase());
    let counts = *control.supervisor().counts();
    assert!(counts.non_finite > 0 && counts.missing_joint > 0, "{counts:?}");
    assert!(counts.stale_ticks > 0, "{counts:?}");
    assert!(counts.hold_ticks > 0, "{counts:?}");
    let ffj3 = hand.joint_index("FFJ3").unwrap();
    assert!(control.controller().virtual_posture()[ffj3] > 0.02, "the controller ran");
}

/// Effort mode (torques, the supervisor in torque terms, the coupling tracked in the start-up,
/// the safe torque on stale and dropped states) on the torque-driven simulated hand with the
/// obstacle: no allocation either.
#[test]
fn the_effort_control_loop_does_not_allocate() {
    const TICKS: u64 = 6000;
    const RATE: f64 = 4000.0;
    let (profile, _, shared, mut control) = fast_loop_in(vm_grasp::Actuation::Effort, RATE, 0.25, 2);
    assert_eq!(control.supervisor().actuation(), vm_grasp::Actuation::Effort);
    let hand = profile.hand().unwrap();
    let port = faulty_obstacle_port(&hand, &control, RATE, 0.9);
    let (n, ticks) = run_counted(&mut control, &shared, port, RATE, TICKS);
    assert_eq!(ticks, TICKS);
    assert_eq!(n, 0, "the effort control loop allocated or freed {n} times in {TICKS} ticks");
    assert!(matches!(control.phase(), Phase::Running { .. }), "{:?}", control.phase());
    let counts = *control.supervisor().counts();
    assert!(counts.stale_ticks > 0 && counts.hold_ticks > 0, "{counts:?}");
    assert_eq!(counts.energy_stops + counts.controller_faults, 0, "{counts:?}");
    let ffj3 = hand.joint_index("FFJ3").unwrap();
    assert!(control.controller().virtual_posture()[ffj3] > 0.02, "the controller ran");
}

/// `trigger = "joint-states"` with `precompute`: the control thread parks until the I/O
/// thread unparks it with each new state, steps ahead after the send (parking for that too),
/// and still allocates and frees nothing; every state is answered by a tick.
#[test]
fn the_joint_state_triggered_loop_does_not_allocate() {
    const TICKS: u64 = 3000;
    const RATE: f64 = 1000.0;
    let (profile, _, shared, mut control) = fast_loop(RATE, 0.25, 1);
    control.set_trigger(hand_daemon::config::Trigger::JointStates);
    control.set_precompute(true);
    let hand = profile.hand().unwrap();
    let port = SimPort::new(SimHand::new(&hand, [0.0; 24], SimHandParams::default()), RATE);
    let (n, ticks) = run_counted(&mut control, &shared, port, RATE, TICKS);
    assert_eq!(ticks, TICKS);
    assert_eq!(n, 0, "the joint-state-triggered loop allocated or freed {n} times in {TICKS} ticks");
    assert!(matches!(control.phase(), Phase::Running { .. }), "{:?}", control.phase());
    // Ticks followed the states (a tick without a new state only after half a period of
    // silence, which a loaded machine may cause now and then).
    let counts = *control.supervisor().counts();
    assert!(counts.no_state_ticks + counts.stale_ticks < TICKS / 10, "{counts:?}");
    assert!(shared.states_received.load(Ordering::Relaxed) >= TICKS * 9 / 10);
}

#[test]
fn the_sim_hand_with_an_obstacle_does_not_allocate() {
    let profile = vm_grasp::Profile::load(vm_grasp::project_path(MEDIUM_WRAP)).unwrap();
    let hand = profile.hand().unwrap();
    let controller = profile.controller(&hand).unwrap();
    let (spec, pose) = controller.object().unwrap();
    let mut sim = SimHand::new(&hand, *controller.pre_shape(), SimHandParams::default())
        .with_obstacle(spec, pose)
        .unwrap();
    let mut commands = [0.0; 20];
    for (k, a) in hand.actuators().iter().enumerate() {
        commands[k] = a.upper;
    }
    let (n, _) = allocations(|| {
        for _ in 0..500 {
            sim.step(&commands, 0.008);
        }
    });
    assert_eq!(n, 0);
    assert!(sim.rejected_moves() > 0, "the obstacle path ran");
}

/// The run-time command path on the control thread (hold, start, set-object, a profile switch
/// with the controller swapped in and the old one handed back, release) allocates and frees
/// nothing there: the commands are prepared on another thread while the loop runs.
#[test]
fn run_time_commands_do_not_allocate_on_the_control_thread() {
    use hand_daemon::ros::commands::{parse_grasp, parse_object_spec, parse_profile};
    use hand_daemon::runtime::{CommandHandler, Mailboxes};
    const RATE: f64 = 2000.0;
    const TICKS: u64 = 3000;
    let (profile, config, shared, mut control) = fast_loop(RATE, 0.1, 1);
    let mail = Arc::new(Mailboxes::default());
    control.set_mailboxes(Some(mail.clone()));
    let mut handler = CommandHandler::new(profile.clone(), config.clone(), mail.clone()).unwrap();
    let hand = profile.hand().unwrap();
    let port = SimPort::new(SimHand::new(&hand, [0.0; 24], SimHandParams::default()), RATE);
    let other = vm_grasp::project_path("configs/object-centric_power-sphere.toml");
    let commander = std::thread::spawn(move || {
        let at = |s: f64| std::thread::sleep(Duration::from_secs_f64(s));
        let mut send = |c| handler.handle(c).unwrap();
        at(0.35);
        send(parse_grasp("hold").unwrap());
        at(0.05);
        send(parse_grasp("start").unwrap());
        send(parse_object_spec("cylinder:radius=0.035,half_length=0.09").unwrap());
        at(0.1);
        send(parse_profile(other.to_str().unwrap()).unwrap());
        at(0.3);
        send(parse_grasp("release").unwrap());
        at(0.2);
        handler.collect();
        handler
    });
    let (n, ticks) = run_counted(&mut control, &shared, port, RATE, TICKS);
    let handler = commander.join().unwrap();
    assert_eq!(ticks, TICKS);
    assert_eq!(n, 0, "the control loop allocated or freed {n} times with run-time commands");
    assert_eq!(mail.applied.load(Ordering::Relaxed), 5, "every command was applied");
    assert_eq!(handler.counts().accepted, 5);
    assert_eq!(control.controller().kind().to_string(), "object-centric power-sphere");
    assert!(
        matches!(control.phase(), Phase::Releasing { .. } | Phase::Idle),
        "{:?}",
        control.phase()
    );
    assert_eq!(mail.object_failures.load(Ordering::Relaxed), 0);
}

/// With the shared-memory publisher attached (its tap fed by the control thread, a publisher
/// thread sending every record over iceoryx2, a subscriber reading in this process) the
/// control thread still allocates and frees nothing, and every record is published.
#[cfg(feature = "shm")]
#[test]
fn the_control_loop_with_the_shm_publisher_does_not_allocate() {
    use hand_daemon::shm::{ShmPublisher, StateSubscriber, SubscriberOptions};
    use hand_daemon::state_record::Tap;
    const RATE: f64 = 2000.0;
    const TICKS: u64 = 4000;
    let (profile, _, shared, mut control) = fast_loop(RATE, 0.25, 1);
    let service = format!("hand_daemon_test/{}/no-alloc", std::process::id());
    let tap = Arc::new(Tap::new(hand_daemon::cmd::run::shm_tap_capacity(1.0 / RATE)));
    let publisher = ShmPublisher::start(&service, tap.clone(), hand_daemon::shm::poll_interval(1.0 / RATE)).unwrap();
    control.add_tap(tap.clone()).unwrap();
    let reader_stop = Arc::new(AtomicBool::new(false));
    let reader = {
        let (service, reader_stop) = (service.clone(), reader_stop.clone());
        std::thread::spawn(move || {
            let sub = StateSubscriber::open(&service, SubscriberOptions::default()).unwrap();
            let mut n = 0u64;
            while !reader_stop.load(Ordering::Relaxed) {
                while sub.try_recv().unwrap().is_some() {
                    n += 1;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            n
        })
    };
    let hand = profile.hand().unwrap();
    let port = SimPort::new(SimHand::new(&hand, [0.0; 24], SimHandParams::default()), RATE);
    let (n, ticks) = run_counted(&mut control, &shared, port, RATE, TICKS);
    let stats = publisher.stop();
    reader_stop.store(true, Ordering::Relaxed);
    let received = reader.join().unwrap();
    assert_eq!(ticks, TICKS);
    assert_eq!(n, 0, "the control loop allocated or freed {n} times with the shm publisher");
    assert_eq!(tap.offered(), TICKS);
    assert_eq!((stats.published, tap.dropped(), stats.send_errors), (TICKS, 0, 0));
    assert!(received > 0, "the subscriber received records");
}

/// With the MCAP recorder attached (its state-record tap on the control loop, its I/O tap on
/// the I/O loop, the writer thread writing a real file) the control thread still does not
/// allocate; the recording holds every tick, and it replays bit for bit although the port
/// dropped bad messages and went silent for a while (input-fault totals and stale states are
/// replayed from the records).
#[test]
fn the_control_loop_with_the_recorder_attached_does_not_allocate() {
    use hand_daemon::recording::{Recorder, Recording, RecordingSetup};
    const TICKS: u64 = 4_000;
    const RATE: f64 = 2000.0;
    let path = vm_grasp::project_path(MEDIUM_WRAP);
    let (profile, config, shared, mut control) = fast_loop(RATE, 0.25, 1);
    let hand = profile.hand().unwrap();
    let file = std::env::temp_dir().join(format!("hand-daemon-no-alloc-{}.mcap", std::process::id()));
    let recorder = Recorder::start(RecordingSetup {
        actuation: vm_grasp::Actuation::Position,
        path: file.clone(),
        profile_path: path.display().to_string(),
        profile_text: std::fs::read_to_string(&path).unwrap(),
        config_path: "defaults".into(),
        config_text: toml::to_string(&config).unwrap(),
        joint_states_topic: "/joint_states".into(),
        virtual_joint_states_topic: "/hand_daemon/virtual_joint_states".into(),
        controller: profile.kind.to_string(),
        hand: "sim".into(),
        rate_hz: 1.0 / profile.tick_s,
        substeps: profile.config.settings.substeps,
        command_decimation: config.control.command_decimation,
        actuator_names: hand.actuators().iter().map(|a| a.name.to_string()).collect(),
        publisher_qos: hand_daemon::ros::config::QosConfig::RELIABLE,
    })
    .unwrap();
    control.add_tap(recorder.record_tap()).unwrap();
    let sim = SimHand::new(&hand, [0.0; 24], SimHandParams::default());
    let t0 = hand_daemon::rt::now_s();
    let mut port = FaultyPort {
        inner: SimPort::new(sim, RATE),
        polls: 0,
        gap: (t0 + 1.0, t0 + 1.04),
    };
    let io = {
        let shared = shared.clone();
        let tap = recorder.io_tap();
        std::thread::spawn(move || hand_daemon::control::io_loop_tapped(&mut port, &shared, poll_timeout(1.0 / RATE), Some(&tap)))
    };
    let stop = AtomicBool::new(false);
    let (n, ticks) = allocations(|| control.run(&stop, Some(TICKS)));
    shared.io_stop.store(true, Ordering::Release);
    io.join().unwrap();
    let summary = recorder.finish(0);
    assert_eq!(ticks, TICKS);
    assert_eq!(
        n, 0,
        "the control loop allocated or freed {n} times in {TICKS} ticks with the recorder attached"
    );
    assert_eq!(summary.dropped(), 0, "{summary:?}");
    assert_eq!(summary.state_records, TICKS, "{summary:?}");
    assert!(summary.error.is_none(), "{summary:?}");
    let counts = *control.supervisor().counts();
    assert!(counts.non_finite > 0 && counts.stale_ticks > 0, "{counts:?}");
    let rec = Recording::read(&file).unwrap();
    let request = hand_daemon::cmd::replay::ReplayRequest {
        file: file.clone(),
        profile: None,
        verify: true,
    };
    let replayed = hand_daemon::cmd::replay::replay_recording(&rec, &request).unwrap_or_else(|e| panic!("{e}"));
    assert!(replayed.identical && replayed.ticks == TICKS, "{replayed}");
    let _ = std::fs::remove_file(&file);
}

//! `hand-daemon`: command-line entry point (a thin layer over library code).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use hand_daemon::cmd::Printed;

/// `--version`: the package version and the ROS 2 distribution built for
/// ([`hand_daemon::ros::ROS_DISTRIBUTION`]).
#[cfg(feature = "jazzy")]
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (ROS 2 jazzy)");
#[cfg(all(feature = "humble", not(feature = "jazzy")))]
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (ROS 2 humble)");

/// Virtual-mechanism grasp control for the Shadow Dexterous Hand.
#[derive(Parser, Debug)]
#[command(version = VERSION, about, long_about = None, after_help = EXIT_STATUS)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Load a hand description and print its joints, limits and mass properties.
    Info(InfoArgs),
    /// Run the daemon: the grasp profile's controller in a fixed-rate control loop driving a
    /// hand through the safety supervisor, with a progress line on stderr every second and a
    /// summary at the end (also on SIGINT/SIGTERM/SIGHUP, which hold the commands, flush and
    /// exit 0).
    #[command(after_help = EXIT_STATUS)]
    Run(RunArgs),
    /// Replay a recording (`run --record`) through the same controller code: the recorded
    /// joint states, with their recorded times, tick by tick, with the loop rebuilt from the
    /// recorded profile and daemon configuration. Prints what was replayed and whether the
    /// commands equal the recorded ones bit for bit.
    Replay(ReplayArgs),
    /// Print the live state a running daemon publishes in shared memory (iceoryx2): a line per
    /// update at most 5 times a second (time, phase, energy, loop period and execution time,
    /// faults, a few measured joints), or one JSON object per record.
    Watch(WatchArgs),
    /// Run a grasp profile's controller in free motion (virtual hand only, no physics) and
    /// print a summary.
    ///
    /// The measured hand is an ideal position-controlled hand: each tick it is where the
    /// previous tick commanded it, starting at the controller's pre-shape.
    Sim(SimArgs),
    /// Be the Shadow hand on DDS (for running the daemon end to end on one machine): a
    /// simulated position-controlled hand that follows the command topics (shadow, forward and
    /// trajectory styles), or with --effort a torque-driven one (shadow_effort and
    /// forward_effort styles), and publishes /joint_states at 125 Hz.
    FakeHand(FakeHandArgs),
}

// `hand-daemon info`'s flags (the variant's doc comment is the subcommand's help).
#[derive(Args, Debug)]
struct InfoArgs {
    /// The URDF file to load.
    #[arg(long, default_value = vm_grasp::SHADOW_HAND_URDF)]
    urdf: PathBuf,
}

// `hand-daemon run`'s flags (the variant's doc comment is the subcommand's help).
#[derive(Args, Debug)]
struct RunArgs {
    /// The grasp profile (TOML), e.g. configs/object-centric_medium-wrap.toml.
    #[arg(long, value_name = "FILE")]
    profile: PathBuf,
    /// The hand: sim (the built-in simulated hand, no hardware needed) or ros2 (a hand on
    /// ROS 2 DDS: the Shadow driver, ros2_control, or hand-daemon fake-hand).
    #[arg(long, value_name = "HAND", default_value = "sim", value_parser = hand_kind)]
    hand: hand_daemon::ports::HandKind,
    /// Daemon configuration ([loop], [safety], [sim], [shm], [ros2])
    /// [default: configs/daemon.toml if it exists, else built-in defaults].
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Stop after this many seconds of control ticks, at most 31536000 (a year)
    /// [default: run until SIGINT/SIGTERM/SIGHUP].
    #[arg(long, value_name = "S", value_parser = duration_seconds, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Control ticks per second, 10 to 20000 (overrides [loop] rate_hz) [default: 1 / the
    /// profile's [timing] tick_s, 125 Hz].
    #[arg(long, value_name = "HZ", value_parser = loop_rate_hz, allow_negative_numbers = true)]
    rate_hz: Option<f64>,
    /// Integration sub-steps per tick, 1 to 1000 (overrides [loop] substeps) [default: the
    /// profile's [timing] substeps, 10].
    #[arg(long, value_name = "N", value_parser = loop_substeps, allow_negative_numbers = true)]
    substeps: Option<usize>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    quiet: bool,
    /// Record the run to an MCAP file (ROS 2 profile): measured joint states, published
    /// commands, virtual joint states and every tick's state record, with the profile and
    /// the daemon configuration attached; replay it with `hand-daemon replay`.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Publish the state records on this iceoryx2 service (overrides [shm] service)
    /// [default: hand_daemon/state].
    #[arg(long, value_name = "NAME")]
    shm_service: Option<String>,
    /// Do not publish the state records in shared memory (overrides [shm] enabled).
    #[arg(long)]
    no_shm: bool,
}

// `hand-daemon replay`'s flags (the variant's doc comment is the subcommand's help).
#[derive(Args, Debug)]
struct ReplayArgs {
    /// The recording (MCAP, as written by `hand-daemon run --record`).
    #[arg(value_name = "FILE.mcap")]
    file: PathBuf,
    /// Exit non-zero on the first command (or phase, fault bits, virtual hand) that differs
    /// from the recording bit for bit, naming the tick and the actuator.
    #[arg(long)]
    verify: bool,
    /// Check that the recording was made with this profile (TOML): any differing key is
    /// an error [default: use the recorded profile].
    #[arg(long, value_name = "FILE")]
    profile: Option<PathBuf>,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

// `hand-daemon watch`'s flags (the variant's doc comment is the subcommand's help).
#[derive(Args, Debug)]
struct WatchArgs {
    /// The iceoryx2 service (as given to run --shm-service) [default: [shm] service of
    /// configs/daemon.toml if it exists, else hand_daemon/state].
    #[arg(long, value_name = "NAME")]
    service: Option<String>,
    /// Exit after the first record.
    #[arg(long)]
    once: bool,
    /// One JSON object per record (every record received; fields as in the README).
    #[arg(long)]
    json: bool,
    /// Stop when no record arrived for S seconds (at most a year): exit status 1 if none
    /// arrived at all [default: wait for ever].
    #[arg(long, value_name = "S", value_parser = duration_seconds, allow_negative_numbers = true)]
    timeout: Option<f64>,
}

// `hand-daemon sim`'s flags (the variant's doc comment is the subcommand's help).
#[derive(Args, Debug)]
struct SimArgs {
    /// The grasp profile (TOML), e.g. configs/object-centric_medium-wrap.toml.
    #[arg(long, value_name = "FILE")]
    profile: PathBuf,
    /// Replace the profile's object (and its pose): cylinder:radius=R,half_length=L,
    /// sphere:radius=R or box:half_extents=T/W/H (m), optionally followed by
    /// ,position=X/Y/Z (m) and ,rpy=R/P/Y (rad) to override the placement policy.
    #[arg(long, value_name = "SPEC")]
    object: Option<vm_grasp::profile::ObjectPlacement>,
    /// Simulated time in seconds, at most 3600 [default: the controller's natural length:
    /// hand-centric and feedback, the end of the schedule + 5 s; object-centric, 15 s].
    #[arg(long, value_name = "S", value_parser = sim_seconds, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Pick the grasp from the object's shape and proportions (cylinder-like → medium wrap,
    /// sphere-like → power sphere, flat → lateral pinch), keeping the profile's strategy;
    /// if it differs from the profile's grasp, that controller runs with its default
    /// parameters (hand and timing sections are kept).
    #[arg(long)]
    auto: bool,
}

// `hand-daemon fake-hand`'s flags (the variant's doc comment is the subcommand's help).
#[derive(Args, Debug)]
struct FakeHandArgs {
    /// Daemon config whose [ros2] section gives the domain, topics and QoS
    /// [default: configs/daemon.toml if it exists, else built-in defaults].
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Stop after this many seconds, at most a year [default: run until SIGINT/SIGTERM].
    #[arg(long, value_name = "S", value_parser = duration_seconds, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// DDS domain id (overrides ros2.domain_id; 0..=232).
    #[arg(long, value_name = "N")]
    domain_id: Option<u16>,
    /// Listen to one command style only: shadow, forward, trajectory, shadow_effort or
    /// forward_effort [default: the three position styles; with --effort the two effort
    /// styles].
    #[arg(long, value_name = "STYLE", value_parser = command_style)]
    style: Option<hand_daemon::ros::CommandStyle>,
    /// Be a torque-driven hand: listen to the effort styles (shadow_effort: 20 ×
    /// /sh_rh_<j>_effort_controller/command in driver units; forward_effort:
    /// /<forward_effort_controller>/commands in N·m) and integrate the torques (the
    /// built-in [sim] hand's default inertia and damping) [default: position-driven].
    #[arg(long)]
    effort: bool,
    /// Joint-state rate in Hz, 1 to 20000 [default: 125].
    #[arg(long, value_name = "HZ", value_parser = fake_hand_rate_hz, allow_negative_numbers = true)]
    rate: Option<f64>,
    /// Run at SCHED_FIFO priority N (1–99), DDS threads included, as a real hand driver
    /// would (ros2_control's update loop runs at 50); falls back to the normal policy
    /// when not permitted [default: normal priority].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(1..=99))]
    realtime_priority: Option<u8>,
    /// Pin the fake hand, DDS threads included, to CPU N (e.g. the daemon's [loop] io_cpu,
    /// as a driver placed next to the daemon's I/O); not pinned when not available
    /// [default: not pinned].
    #[arg(long, value_name = "N")]
    cpu: Option<usize>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// The exit statuses (`--help`).
const EXIT_STATUS: &str = "Exit status:
  0  done (run: the duration elapsed or SIGINT/SIGTERM/SIGHUP; the final hold was sent)
  1  error: bad arguments, profile or configuration, or the run could not start
  2  command-line syntax error
  3  run: the run ended normally (final hold, summary), but an output failed: the recording
     is incomplete (write error such as a full disk, or records dropped), stderr lines were
     not written (a closed pipe or terminal), DDS publish calls failed, or the summary could
     not be written to stdout
  4  run: the run ended with the link to the hand lost (no joint state for
     [safety] link_lost_periods; the commands were held), whatever else happened";

/// A command-line value that does not parse; clap prints it after
/// `invalid value '…' for '--flag …': `.
#[derive(Debug, thiserror::Error)]
enum ArgError {
    /// Not one of the words accepted.
    #[error("expected {expected}, got '{got}'")]
    NotOneOf {
        /// The words, e.g. `sim or ros2`.
        expected: &'static str,
        /// The value given.
        got: String,
    },
    /// Not a number.
    #[error("not a number: {0}")]
    NotANumber(#[from] std::num::ParseFloatError),
    /// Not a whole number.
    #[error("not a whole number: {0}")]
    NotAWholeNumber(#[from] std::num::ParseIntError),
    /// A duration out of (0, max].
    #[error("must be a number of seconds in (0, {max}], got {value}")]
    Seconds {
        /// The longest accepted (s).
        max: f64,
        /// The value given (s).
        value: f64,
    },
    /// Out of the range of the `daemon.toml` key the flag overrides.
    #[error(transparent)]
    OutOfRange(#[from] hand_daemon::config::OutOfRange),
    /// `fake-hand --rate-hz` out of [1, 20000] Hz.
    #[error("must be in [1, 20000] Hz, got {0}")]
    FakeHandRate(f64),
}

fn command_style(s: &str) -> Result<hand_daemon::ros::CommandStyle, ArgError> {
    hand_daemon::ros::CommandStyle::parse(s).ok_or_else(|| ArgError::NotOneOf {
        expected: "shadow, forward, trajectory, shadow_effort or forward_effort",
        got: s.to_owned(),
    })
}

fn hand_kind(s: &str) -> Result<hand_daemon::ports::HandKind, ArgError> {
    match s {
        "sim" => Ok(hand_daemon::ports::HandKind::Sim),
        "ros2" => Ok(hand_daemon::ports::HandKind::Ros2),
        _ => Err(ArgError::NotOneOf {
            expected: "sim or ros2",
            got: s.to_owned(),
        }),
    }
}

/// Longest `--duration` / `--timeout` (s): a year.
const MAX_DURATION_S: f64 = 365.0 * 86_400.0;
/// Longest `sim --duration` (s): a bound on how long the simulation computes.
const MAX_SIM_DURATION_S: f64 = 3600.0;

fn number(s: &str) -> Result<f64, ArgError> {
    Ok(s.parse::<f64>()?)
}

fn seconds_up_to(s: &str, max: f64) -> Result<f64, ArgError> {
    match number(s)? {
        v if v > 0.0 && v <= max => Ok(v),
        value => Err(ArgError::Seconds { max, value }),
    }
}

fn duration_seconds(s: &str) -> Result<f64, ArgError> {
    seconds_up_to(s, MAX_DURATION_S)
}

fn sim_seconds(s: &str) -> Result<f64, ArgError> {
    seconds_up_to(s, MAX_SIM_DURATION_S)
}

/// `--rate-hz`: the range of `[loop] rate_hz`.
fn loop_rate_hz(s: &str) -> Result<f64, ArgError> {
    let v = number(s)?;
    hand_daemon::config::range("loop.rate_hz").check(v)?;
    Ok(v)
}

/// `--substeps`: the range of `[loop] substeps`.
fn loop_substeps(s: &str) -> Result<usize, ArgError> {
    let v: i64 = s.parse()?;
    hand_daemon::config::range("loop.substeps").check(v as f64)?;
    Ok(v as usize)
}

fn fake_hand_rate_hz(s: &str) -> Result<f64, ArgError> {
    match number(s)? {
        v if (1.0..=20_000.0).contains(&v) => Ok(v),
        v => Err(ArgError::FakeHandRate(v)),
    }
}

fn main() -> ExitCode {
    let code = match execute(Cli::parse().command) {
        Ok(printed) => finish(printed),
        Err(e) => {
            hand_daemon::console::warn(format_args!("{e}"));
            ExitCode::FAILURE
        }
    };
    hand_daemon::console::flush(std::time::Duration::from_secs(1));
    code
}

/// Runs one subcommand with its flags.
fn execute(command: Command) -> hand_daemon::Result<Printed> {
    use hand_daemon::cmd;
    match command {
        Command::Info(a) => Ok(cmd::info::info(&a.urdf)?.into()),
        Command::Run(a) => cmd::run::cli(&a.request(), a.json),
        Command::Replay(a) => {
            let request = cmd::replay::ReplayRequest {
                file: a.file,
                profile: a.profile,
                verify: a.verify,
            };
            Ok(cmd::replay::cli(&request, a.json)?.into())
        }
        Command::Watch(a) => Ok(cmd::watch::cli(a.service, a.once, a.json, a.timeout)?.into()),
        Command::Sim(a) => {
            let request = cmd::sim::SimRequest {
                profile: a.profile,
                object: a.object,
                duration_s: a.duration,
                json: a.json,
                auto: a.auto,
            };
            Ok(cmd::sim::sim(&request)?.into())
        }
        Command::FakeHand(a) => {
            let request = cmd::fake_hand::FakeHandRequest {
                config: a.config,
                duration_s: a.duration,
                domain_id: a.domain_id,
                style: a.style,
                effort: a.effort,
                rate_hz: a.rate,
                realtime_priority: a.realtime_priority,
                cpu: a.cpu,
                json: a.json,
            };
            Ok(cmd::fake_hand::cli(&request)?.into())
        }
    }
}

impl RunArgs {
    fn request(&self) -> hand_daemon::cmd::run::RunRequest {
        hand_daemon::cmd::run::RunRequest {
            profile: self.profile.clone(),
            hand: self.hand,
            config: self.config.clone(),
            duration_s: self.duration,
            rate_hz: self.rate_hz,
            substeps: self.substeps,
            progress: !self.quiet,
            record: self.record.clone(),
            shm_service: self.shm_service.clone(),
            no_shm: self.no_shm,
        }
    }
}

/// Writes the subcommand's text to stdout (no print!: it panics when the output is gone, a
/// closed pipe or terminal) and gives its exit status.
fn finish(printed: Printed) -> ExitCode {
    if let Err(e) = hand_daemon::console::stdout(&printed.text) {
        hand_daemon::console::warn(format_args!("cannot write the summary to stdout: {e}"));
        return ExitCode::from(hand_daemon::summary::EXIT_OUTPUT_LOST);
    }
    match printed.ending {
        Some((status, why)) => {
            hand_daemon::console::warn(format_args!("{why}"));
            ExitCode::from(status)
        }
        None => ExitCode::SUCCESS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The typed errors keep the words of the strings they replaced (clap prints them).
    #[test]
    fn argument_messages_keep_their_words() {
        let e = |r: Result<f64, ArgError>| r.unwrap_err().to_string();
        assert_eq!(hand_kind("x").unwrap_err().to_string(), "expected sim or ros2, got 'x'");
        assert_eq!(
            command_style("x").unwrap_err().to_string(),
            "expected shadow, forward, trajectory, shadow_effort or forward_effort, got 'x'"
        );
        assert_eq!(e(number("x")), "not a number: invalid float literal");
        assert_eq!(e(sim_seconds("0")), "must be a number of seconds in (0, 3600], got 0");
        assert_eq!(e(loop_rate_hz("1")), "loop.rate_hz must be in [10, 20000] Hz, got 1");
        assert_eq!(e(fake_hand_rate_hz("0.5")), "must be in [1, 20000] Hz, got 0.5");
        assert_eq!(
            loop_substeps("1.5").unwrap_err().to_string(),
            "not a whole number: invalid digit found in string"
        );
        assert_eq!(
            loop_substeps("0").unwrap_err().to_string(),
            "loop.substeps must be in [1, 1000], got 0"
        );
    }
}

//! `hand-daemon`: command-line entry point (a thin layer over library code).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Virtual-mechanism grasp control for the Shadow Dexterous Hand.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Load a hand description and print its joints, limits and mass properties.
    Info {
        /// The URDF file to load.
        #[arg(long, default_value = vm_grasp::SHADOW_HAND_URDF)]
        urdf: PathBuf,
    },
    /// Run a grasp profile's controller in free motion (virtual hand only, no physics) and
    /// print a summary.
    ///
    /// The measured hand is an ideal position-controlled hand: each tick it is where the
    /// previous tick commanded it, starting at the controller's pre-shape.
    Sim {
        /// The grasp profile (TOML), e.g. configs/object-centric_medium-wrap.toml.
        #[arg(long, value_name = "FILE")]
        profile: PathBuf,
        /// Replace the profile's object (and its pose): cylinder:radius=R,half_length=L,
        /// sphere:radius=R or box:half_extents=T/W/H (m), optionally followed by
        /// ,position=X/Y/Z (m) and ,rpy=R/P/Y (rad) to override the placement policy.
        #[arg(long, value_name = "SPEC")]
        object: Option<vm_grasp::profile::ObjectPlacement>,
        /// Simulated time in seconds [default: the controller's natural length: hand-centric
        /// and feedback, the end of the schedule + 5 s; object-centric, 15 s].
        #[arg(long, value_name = "S", value_parser = positive_seconds, allow_negative_numbers = true)]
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
    },
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number of seconds > 0, got {v}")),
        Err(e) => Err(format!("not a number: {e}")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info { urdf } => hand_daemon::info(&urdf).map_err(|e| e.to_string()),
        Command::Sim {
            profile,
            object,
            duration,
            json,
            auto,
        } => hand_daemon::sim(&hand_daemon::SimRequest {
            profile,
            object,
            duration_s: duration,
            json,
            auto,
        })
        .map_err(|e| e.to_string()),
    };
    match result {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("hand-daemon: {e}");
            ExitCode::FAILURE
        }
    }
}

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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Info { urdf } => match hand_daemon::info(&urdf) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("hand-daemon: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

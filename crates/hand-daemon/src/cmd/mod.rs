//! The subcommands, one module each, over the library below them: `run` ([`run`], the loop
//! built by [`crate::control::ControlLoop::from_profile`], the port by
//! [`crate::ports::open`]), `replay` ([`replay`], the same builder from a recording), `sim`,
//! `fake-hand`, `watch`, `info`. `main.rs` only parses the command line, calls one of them and
//! writes its [`Printed`] out with its exit status.

pub mod fake_hand;
pub mod info;
pub mod replay;
pub mod run;
pub mod sim;
pub mod watch;

/// A subcommand's summary as it prints it: pretty JSON with a final newline, or its `Display`.
fn summary_text(summary: &(impl serde::Serialize + std::fmt::Display), json: bool) -> String {
    if json {
        let mut text = serde_json::to_string_pretty(summary).expect("the summary serialises");
        text.push('\n');
        text
    } else {
        summary.to_string()
    }
}

/// What a subcommand prints on stdout, and a run's ending when it asks for an exit status of
/// its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Printed {
    /// The text for stdout (a summary as JSON or a table, a report).
    pub text: String,
    /// The exit status ([`crate::summary::EXIT_LINK_LOST`],
    /// [`crate::summary::EXIT_OUTPUT_LOST`]) and the warning that says why; `None`: success.
    pub ending: Option<(u8, String)>,
}

impl From<String> for Printed {
    fn from(text: String) -> Self {
        Printed { text, ending: None }
    }
}

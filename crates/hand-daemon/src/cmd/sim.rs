//! `hand-daemon sim`: a grasp profile's controller in free motion ([`vm_grasp::sim`]), no
//! daemon loop.

/// What `hand-daemon sim` was asked to do.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimRequest {
    /// The grasp profile (TOML).
    pub profile: std::path::PathBuf,
    /// Replaces the profile's object (and its pose).
    pub object: Option<vm_grasp::profile::ObjectPlacement>,
    /// Simulated time (s); `None` = the controller's natural length.
    pub duration_s: Option<f64>,
    /// Print JSON instead of a table.
    pub json: bool,
    /// Pick the grasp from the object's shape and proportions, keeping the profile's strategy.
    pub auto: bool,
}

/// Runs a free-motion simulation and returns what to print: the JSON summary or a table.
///
/// Order: load and validate the profile; `--object` replaces its object (pose included);
/// `--auto` then picks the grasp from that object (the profile's parameters are kept when the
/// grasp is the profile's, else the chosen controller's defaults are used); the object is
/// checked against the final controller; the controller is built and run.
pub fn sim(request: &SimRequest) -> vm_grasp::Result<String> {
    let mut profile = vm_grasp::Profile::load(&request.profile)?;
    if request.auto {
        profile = profile.auto_grasp(request.object)?;
    } else if let Some(object) = request.object {
        profile = profile.with_object(object).map_err(|e| with_hint(e, &request.profile))?;
    }
    let hand = profile.hand()?;
    let summary = vm_grasp::sim::run(
        &profile,
        &hand,
        &vm_grasp::sim::SimOptions {
            duration_s: request.duration_s,
        },
    )?;
    Ok(super::summary_text(&summary, request.json))
}

fn with_hint(e: vm_grasp::GraspError, profile: &std::path::Path) -> vm_grasp::GraspError {
    match e {
        vm_grasp::GraspError::Object { message } => vm_grasp::GraspError::Object {
            message: format!(
                "--object does not fit {}: {message} (pass --auto to pick the grasp from the object)",
                profile.display()
            ),
        },
        other => other,
    }
}

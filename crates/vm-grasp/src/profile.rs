//! Grasp profiles (TOML). Placeholder: filled in by the profile module's author.

/// A loaded, validated grasp profile.
#[derive(Clone, Debug)]
pub struct Profile;

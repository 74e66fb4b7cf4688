//! What each controller module defines about its controller, in one place per controller: its
//! kind, the checks and decoding of its parameters, its build, its run length, its grip and its
//! object placement. Each module implements [`Definition`] on its `Params`;
//! [`super::ControllerParams::definition`] is the one dispatch over the seven.

use vm_core::Pose;

use super::ControllerParams;
use super::{Built, HandParams};
use crate::error::Result;
use crate::grip::Grip;
use crate::hand::ShadowHand;
use crate::kind::ControllerKind;
use crate::object::ObjectSpec;
use crate::rules::{Bad, Checked, Rules};

/// A scheduled controller's natural run (hand-centric, feedback): the end of its schedule plus
/// this (s), for the hand to settle.
pub(crate) const SETTLE_AFTER_SCHEDULE_S: f64 = 5.0;

/// An object-centric controller's natural run (s): the thesis requires convergence within 10 s.
pub(crate) const OBJECT_CENTRIC_RUN_S: f64 = 15.0;

/// Why a build of an object-centric controller may take the object as given.
pub(crate) const OBJECT_CHECKED: &str = "Controller::new refuses an object-centric controller without an object";

/// One controller, as its parameters define it.
pub(crate) trait Definition {
    /// Which of the seven controllers.
    fn kind(&self) -> ControllerKind;

    /// Checks every parameter against its range; an error names the dotted key under `r`.
    fn validate(&self, r: &Rules) -> Checked;

    /// The user's `section` table decoded on top of these parameters (the defaults), unknown
    /// keys refused; an error names the key that causes it.
    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad>;

    /// The virtual mechanism on `hand`. `object` is given to every object-centric controller
    /// ([`crate::Controller::new`] checks it), `pose` overrides its placement policy.
    fn build(&self, hand: &ShadowHand, hand_params: &HandParams, object: Option<&ObjectSpec>, pose: Option<Pose>) -> Result<Built>;

    /// The natural run length (s): see [`SETTLE_AFTER_SCHEDULE_S`] and [`OBJECT_CENTRIC_RUN_S`].
    fn natural_duration(&self) -> f64;

    /// The grip, for the controllers that squeeze an object model.
    fn grip(&self) -> Option<&Grip> {
        None
    }

    /// Where the placement policy puts `spec`; `None` where the controller has no policy for
    /// it (no object model, or another primitive).
    fn placement(&self, _hand: &ShadowHand, _spec: &ObjectSpec) -> Option<Result<Pose>> {
        None
    }

    /// The object against the parameters, beyond its primitive (which the profile checks): an
    /// error names the `object.` key.
    fn check_object(&self, _spec: &ObjectSpec) -> Checked {
        Ok(())
    }
}

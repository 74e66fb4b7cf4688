//! The registry of the seven controllers: their parameters as one enum and their schedules,
//! the only places a value becomes one of the seven (each answer then comes from the
//! controller's own module, through [`Definition`]).

use vm_core::{Data, Model};

use super::{feedback, hand_centric, object_centric, Definition};
use crate::error::{GraspError, Result};
use crate::grip::Grip;
use crate::kind::{ControllerKind, Grasp, Strategy};

/// The parameters of one of the seven controllers.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerParams {
    /// Hand-centric medium wrap.
    TpMediumWrap(hand_centric::medium_wrap::Params),
    /// Hand-centric power sphere.
    TpPowerSphere(hand_centric::power_sphere::Params),
    /// Hand-centric lateral pinch.
    TpLateralPinch(hand_centric::lateral_pinch::Params),
    /// Object-centric medium wrap.
    OcMediumWrap(object_centric::medium_wrap::Params),
    /// Object-centric power sphere.
    OcPowerSphere(object_centric::power_sphere::Params),
    /// Object-centric lateral pinch.
    OcLateralPinch(object_centric::lateral_pinch::Params),
    /// Medium wrap with position feedback.
    FeedbackMediumWrap(feedback::medium_wrap::Params),
}

impl ControllerParams {
    /// What the controller module defines about these parameters' controller: every question
    /// about one of the seven goes through this one dispatch.
    pub(crate) fn definition(&self) -> &dyn Definition {
        match self {
            ControllerParams::TpMediumWrap(p) => p,
            ControllerParams::TpPowerSphere(p) => p,
            ControllerParams::TpLateralPinch(p) => p,
            ControllerParams::OcMediumWrap(p) => p,
            ControllerParams::OcPowerSphere(p) => p,
            ControllerParams::OcLateralPinch(p) => p,
            ControllerParams::FeedbackMediumWrap(p) => p,
        }
    }

    /// Which controller these parameters belong to.
    pub fn kind(&self) -> ControllerKind {
        self.definition().kind()
    }

    /// The grip of an object-centric controller (`None` for the others).
    pub fn grip(&self) -> Option<&Grip> {
        self.definition().grip()
    }

    /// The thesis' defaults for a controller kind. The one place a kind becomes its
    /// parameters' type: a match over (strategy, grasp), so that the compiler sees every pair
    /// answered (`ControllerParams::definition` is the way back, each module's `kind`).
    pub fn defaults(kind: ControllerKind) -> Result<Self> {
        use Grasp::*;
        use Strategy::*;
        Ok(match (kind.strategy, kind.grasp) {
            (HandCentric, MediumWrap) => ControllerParams::TpMediumWrap(Default::default()),
            (HandCentric, PowerSphere) => ControllerParams::TpPowerSphere(Default::default()),
            (HandCentric, LateralPinch) => ControllerParams::TpLateralPinch(Default::default()),
            (ObjectCentric, MediumWrap) => ControllerParams::OcMediumWrap(Default::default()),
            (ObjectCentric, PowerSphere) => ControllerParams::OcPowerSphere(Default::default()),
            (ObjectCentric, LateralPinch) => ControllerParams::OcLateralPinch(Default::default()),
            (Feedback, MediumWrap) => ControllerParams::FeedbackMediumWrap(Default::default()),
            (Feedback, grasp) => {
                return Err(GraspError::Object {
                    message: format!("no feedback controller for {}", grasp.as_str()),
                })
            }
        })
    }
}

/// The schedule of a controller, resolved to run-time handles.
pub(crate) enum Schedule {
    None,
    TpMediumWrap(hand_centric::medium_wrap::Schedule),
    TpPowerSphere(hand_centric::power_sphere::Schedule),
    TpLateralPinch(hand_centric::lateral_pinch::Schedule),
}

/// A schedule before compilation (parameters only).
pub(crate) enum ScheduleSpec {
    None,
    TpMediumWrap(hand_centric::medium_wrap::ScheduleParams),
    TpPowerSphere(hand_centric::power_sphere::Params),
    TpLateralPinch(hand_centric::lateral_pinch::Params),
}

impl ScheduleSpec {
    /// The schedule with its run-time handles in `model`.
    pub(crate) fn resolve(&self, model: &Model) -> Result<Schedule> {
        Ok(match self {
            ScheduleSpec::None => Schedule::None,
            ScheduleSpec::TpMediumWrap(p) => Schedule::TpMediumWrap(hand_centric::medium_wrap::Schedule::resolve(model, p)?),
            ScheduleSpec::TpPowerSphere(p) => Schedule::TpPowerSphere(hand_centric::power_sphere::Schedule::resolve(model, p)?),
            ScheduleSpec::TpLateralPinch(p) => Schedule::TpLateralPinch(hand_centric::lateral_pinch::Schedule::resolve(model, p)?),
        })
    }
}

impl Schedule {
    /// Sets the schedule's targets at time `t` (s); called at every sub-step. Allocation-free.
    pub(crate) fn apply(&self, data: &mut Data, t: f64) {
        match self {
            Schedule::None => {}
            Schedule::TpMediumWrap(s) => s.apply(data, t),
            Schedule::TpPowerSphere(s) => s.apply(data, t),
            Schedule::TpLateralPinch(s) => s.apply(data, t),
        }
    }
}

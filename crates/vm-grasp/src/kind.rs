//! Which controller: the strategy, the grasp, and the pair of them (the names the profiles,
//! the testbed and the daemon use).

/// Hand-centric (trajectory planning), object-centric (behaviour shaping), or the medium wrap
/// with position feedback.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Strategy {
    /// Thesis chapter 4: scheduled hand motions, no object model.
    HandCentric,
    /// Thesis chapter 5: an object model shapes the motion; no schedule.
    ObjectCentric,
    /// Thesis chapter 6: the hand-centric medium wrap coupled to the measured hand.
    Feedback,
}

/// The grasp type (Feix taxonomy names used by the thesis).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Grasp {
    /// Fingers wrap a cylinder, thumb opposed.
    MediumWrap,
    /// Fingers spread around a sphere.
    PowerSphere,
    /// Thumb presses a flat object against the index side.
    LateralPinch,
}

impl Strategy {
    /// Profile spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Strategy::HandCentric => "hand-centric",
            Strategy::ObjectCentric => "object-centric",
            Strategy::Feedback => "feedback",
        }
    }
}

impl Grasp {
    /// Profile spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Grasp::MediumWrap => "medium-wrap",
            Grasp::PowerSphere => "power-sphere",
            Grasp::LateralPinch => "lateral-pinch",
        }
    }
}

/// Which of the seven controllers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ControllerKind {
    /// The strategy.
    pub strategy: Strategy,
    /// The grasp.
    pub grasp: Grasp,
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.strategy.as_str(), self.grasp.as_str())
    }
}

//! The feedback controller (thesis chapter 6, profile `feedback_medium-wrap`): the hand-centric
//! medium wrap coupled to the measured hand.

pub mod medium_wrap;

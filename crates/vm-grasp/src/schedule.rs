//! Time schedules of the hand-centric controllers: a grasp coordinate c ∈ [0, 1] from time, and
//! clamped piecewise-linear ramps of c.
//!
//! The thesis code updates each value only while c is inside its sub-range and leaves the last
//! written value afterwards; evaluating the same functions clamped to their sub-ranges differs
//! from that by at most one sub-step (spec §5, B16).

/// c = (t − t_start)/(t_end − t_start), unclamped.
#[inline]
pub fn grasp_coordinate(t: f64, t_start: f64, t_end: f64) -> f64 {
    (t - t_start) / (t_end - t_start)
}

/// Linear from `v0` at c = c0 to `v1` at c = c1, constant outside.
#[inline]
pub fn ramp(c: f64, c0: f64, c1: f64, v0: f64, v1: f64) -> f64 {
    let s = ((c - c0) / (c1 - c0)).clamp(0.0, 1.0);
    v0 + s * (v1 - v0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_clamp() {
        assert_eq!(ramp(-1.0, 0.0, 0.5, 0.01, 0.0), 0.01);
        assert_eq!(ramp(0.25, 0.0, 0.5, 0.01, 0.0), 0.005);
        assert_eq!(ramp(2.0, 0.0, 0.5, 0.01, 0.0), 0.0);
        assert_eq!(grasp_coordinate(35.0, 30.0, 40.0), 0.5);
    }
}

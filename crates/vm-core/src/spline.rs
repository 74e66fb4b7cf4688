//! Cubic splines for rail joints.
//!
//! The construction reproduces VMRobotControl.jl's `cubic_spline_interpolate_basic` exactly
//! (spec `grasp-controllers.md` §5.1): a natural cubic spline through the knots K₀…K_{N−1}, stored
//! in Bézier form. The interior "S" points solve the tridiagonal system
//! `S_{i−1} + 4 S_i + S_{i+1} = 6 K_i` with `S₀ = K₀`, `S_{N−1} = K_{N−1}`; segment i is the cubic
//! Bézier `(K_i, (2S_i + S_{i+1})/3, (S_i + 2S_{i+1})/3, K_{i+1})`. The parameter τ runs over
//! `[0, N−1]`; outside it the spline continues along its end tangents (zero curvature).

use crate::error::{Error, Result};
use crate::math::Vec3;

/// A cubic spline in 3-D, parameterised by τ ∈ [0, N−1] (one unit per segment).
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    knots: Vec<Vec3>,
    /// Bézier control points, 4 per segment.
    segments: Vec<[Vec3; 4]>,
}

/// Number of polyline points per segment used to estimate arc length (VMRobotControl uses 12).
pub const ARC_LENGTH_SAMPLES: usize = 12;

impl CubicSpline {
    /// Builds the natural cubic spline through `knots` (at least 2, all finite).
    pub fn new(knots: &[Vec3]) -> Result<Self> {
        let n = knots.len();
        if n < 2 {
            return Err(Error::invalid("spline", format!("needs at least 2 knots, got {n}")));
        }
        if knots.iter().any(|k| !k.iter().all(|v| v.is_finite())) {
            return Err(Error::invalid("spline", "knots must be finite"));
        }
        let mut s = knots.to_vec();
        let m = n.saturating_sub(2);
        if m > 0 {
            // Thomas algorithm on the (m × m) system with diagonal 4 and off-diagonals 1.
            let mut rhs: Vec<Vec3> = (1..=m).map(|i| 6.0 * knots[i]).collect();
            rhs[0] -= knots[0];
            rhs[m - 1] -= knots[n - 1];
            let mut c_prime = vec![0.0; m];
            let mut d_prime = vec![Vec3::zeros(); m];
            c_prime[0] = 1.0 / 4.0;
            d_prime[0] = rhs[0] / 4.0;
            for i in 1..m {
                let denom = 4.0 - c_prime[i - 1];
                c_prime[i] = 1.0 / denom;
                d_prime[i] = (rhs[i] - d_prime[i - 1]) / denom;
            }
            let mut x = vec![Vec3::zeros(); m];
            x[m - 1] = d_prime[m - 1];
            for i in (0..m - 1).rev() {
                x[i] = d_prime[i] - c_prime[i] * x[i + 1];
            }
            s[1..=m].copy_from_slice(&x);
        }
        let segments = (0..n - 1)
            .map(|i| [knots[i], (2.0 * s[i] + s[i + 1]) / 3.0, (s[i] + 2.0 * s[i + 1]) / 3.0, knots[i + 1]])
            .collect();
        Ok(CubicSpline {
            knots: knots.to_vec(),
            segments,
        })
    }

    /// The knots the spline passes through.
    pub fn knots(&self) -> &[Vec3] {
        &self.knots
    }

    /// The Bézier control points of each segment.
    pub fn segments(&self) -> &[[Vec3; 4]] {
        &self.segments
    }

    /// Upper end of the parameter range, N − 1.
    pub fn tau_max(&self) -> f64 {
        self.segments.len() as f64
    }

    /// Position, first and second derivative with respect to τ.
    #[inline]
    pub fn evaluate(&self, tau: f64) -> (Vec3, Vec3, Vec3) {
        let last = self.segments.len() - 1;
        if tau < 0.0 {
            let [p0, p1, _, _] = self.segments[0];
            let d = 3.0 * (p1 - p0);
            return (p0 + d * tau, d, Vec3::zeros());
        }
        if tau > self.tau_max() {
            let [_, _, p2, p3] = self.segments[last];
            let d = 3.0 * (p3 - p2);
            return (p3 + d * (tau - self.tau_max()), d, Vec3::zeros());
        }
        let index = (tau.floor() as usize).min(last);
        let u = tau - index as f64;
        let [p0, p1, p2, p3] = self.segments[index];
        let w = 1.0 - u;
        let position = w * w * w * p0 + 3.0 * w * w * u * p1 + 3.0 * w * u * u * p2 + u * u * u * p3;
        let first = 3.0 * w * w * (p1 - p0) + 6.0 * w * u * (p2 - p1) + 3.0 * u * u * (p3 - p2);
        let second = 6.0 * w * (p2 - 2.0 * p1 + p0) + 6.0 * u * (p3 - 2.0 * p2 + p1);
        (position, first, second)
    }

    /// Arc length estimated as VMRobotControl does: each segment as a polyline through
    /// [`ARC_LENGTH_SAMPLES`] equally spaced parameter values.
    pub fn polyline_length(&self) -> f64 {
        let mut total = 0.0;
        for i in 0..self.segments.len() {
            let mut prev = self.evaluate(i as f64).0;
            for k in 1..ARC_LENGTH_SAMPLES {
                let tau = i as f64 + k as f64 / (ARC_LENGTH_SAMPLES - 1) as f64;
                let p = self.evaluate(tau).0;
                total += (p - prev).norm();
                prev = p;
            }
        }
        total
    }

    /// The rail scaling `L_total / (N − 1)`: a rail joint at q sits at `spline(q / scaling)`, so q
    /// is approximately the travelled distance in metres.
    pub fn rail_scaling(&self) -> f64 {
        self.polyline_length() / self.tau_max()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn medium_wrap_rail() -> CubicSpline {
        CubicSpline::new(&[
            Vec3::new(0.011, -0.010, 0.442),
            Vec3::new(0.011, -0.075, 0.410),
            Vec3::new(0.011, -0.065, 0.320),
            Vec3::new(0.011, -0.0275, 0.280),
            Vec3::new(0.011, -0.010, 0.340),
        ])
        .unwrap()
    }

    #[test]
    fn passes_through_knots() {
        let s = medium_wrap_rail();
        for (i, k) in s.knots().iter().enumerate() {
            assert!((s.evaluate(i as f64).0 - k).norm() < 1e-15);
        }
    }

    #[test]
    fn control_points_match_spec() {
        // grasp-controllers.md §5.1: S₂ = (−0.09277, 0.42732), S₃ = (−0.06893, 0.30871),
        // S₄ = (−0.02152, 0.25782). S_i is recovered from the Bézier points: S_i = 2·P1 − P2.
        let s = medium_wrap_rail();
        let expected = [(-0.09277, 0.42732), (-0.06893, 0.30871), (-0.02152, 0.25782)];
        for (i, (y, z)) in expected.iter().enumerate() {
            let [_, p1, p2, _] = s.segments()[i + 1];
            let si = 2.0 * p1 - p2;
            assert!((si.y - y).abs() < 5e-6 && (si.z - z).abs() < 5e-6, "S{} = {si:?}", i + 2);
        }
    }

    #[test]
    fn rail_scaling_closed_form() {
        let s = medium_wrap_rail();
        assert!((s.rail_scaling() - 0.072683).abs() < 5e-7, "{}", s.rail_scaling());
        assert!((s.polyline_length() - 0.29073).abs() < 5e-6);
    }

    #[test]
    fn cart_positions_match_spec() {
        let s = medium_wrap_rail();
        let scaling = s.rail_scaling();
        for (q, y, z) in [
            (0.05, -0.0612, 0.4263),
            (0.10, -0.0793, 0.3791),
            (0.15, -0.0627, 0.3147),
            (0.20, -0.0358, 0.2801),
            (0.25, -0.0175, 0.2978),
        ] {
            let p = s.evaluate(q / scaling).0;
            assert!((p.y - y).abs() < 6e-5 && (p.z - z).abs() < 6e-5, "q={q}: {p:?}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let s = medium_wrap_rail();
        let h = 1e-6;
        for tau in [-0.5, 0.3, 1.0, 1.7, 2.5, 3.99, 4.5] {
            let (_, d, dd) = s.evaluate(tau);
            let fd = (s.evaluate(tau + h).0 - s.evaluate(tau - h).0) / (2.0 * h);
            let fdd = (s.evaluate(tau + h).1 - s.evaluate(tau - h).1) / (2.0 * h);
            assert!((d - fd).norm() < 1e-7, "tau {tau}");
            assert!((dd - fdd).norm() < 1e-5, "tau {tau}");
        }
    }

    #[test]
    fn natural_end_conditions() {
        let s = medium_wrap_rail();
        assert!(s.evaluate(0.0).2.norm() < 1e-12);
        assert!(s.evaluate(s.tau_max()).2.norm() < 1e-12);
    }

    #[test]
    fn rejects_too_few_knots() {
        assert!(CubicSpline::new(&[Vec3::zeros()]).is_err());
    }
}

//! The numerics of a one-parameter fit, for `drift --identify` (see `identify`): a
//! golden-section search for the minimum of an objective on an interval, the parabola through
//! three points around a minimum (its vertex, and its curvature, which turns a rise of the
//! objective into an interval), and percentiles for a bootstrap. Nothing here knows about the
//! simulator, so every piece is tested on functions whose answer is known.

use anyhow::{Result, bail};

/// The best point a search found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    pub x: f64,
    pub value: f64,
    /// How many times the objective was evaluated.
    pub evaluations: usize,
}

/// 1/φ: each golden-section step keeps this fraction of the interval, and reuses one of the
/// two inner points, so one evaluation per step.
const INV_PHI: f64 = 0.618_033_988_749_894_8;

/// Golden-section search for the minimum of `f` on `[lo, hi]`, until the bracket is narrower
/// than `tolerance`. It needs `f` unimodal there (falling, then rising); on a function that is
/// not, it still returns the best point it saw, a local minimum. An `f` that fails stops the
/// search with its error; a NaN is refused (it compares as neither smaller nor larger).
pub fn golden_section(
    mut f: impl FnMut(f64) -> Result<f64>,
    (lo, hi): (f64, f64),
    tolerance: f64,
) -> Result<Minimum> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi && tolerance > 0.0) {
        bail!(
            "golden section needs a finite interval lo < hi and a tolerance > 0, got [{lo}, {hi}], {tolerance}"
        );
    }
    let mut evaluations = 0;
    let mut eval = |x: f64| -> Result<f64> {
        evaluations += 1;
        let v = f(x)?;
        if v.is_nan() {
            bail!("the objective is not a number at {x}");
        }
        Ok(v)
    };
    let (mut a, mut b) = (lo, hi);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (eval(c)?, eval(d)?);
    while b - a > tolerance {
        if fc <= fd {
            // The minimum is left of d.
            (b, d, fd) = (d, c, fc);
            c = b - INV_PHI * (b - a);
            fc = eval(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + INV_PHI * (b - a);
            fd = eval(d)?;
        }
    }
    let (x, value) = if fc <= fd { (c, fc) } else { (d, fd) };
    Ok(Minimum {
        x,
        value,
        evaluations,
    })
}

/// The parabola y = vertex_value + curvature·(x − vertex_x)² through three equally spaced
/// points, with x measured from the middle one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parabola {
    pub vertex_x: f64,
    pub vertex_value: f64,
    pub curvature: f64,
}

impl Parabola {
    /// Through (−h, y_minus), (0, y_mid), (h, y_plus); `None` unless it opens upwards (no
    /// minimum) or a value is not finite.
    pub fn through(h: f64, y_minus: f64, y_mid: f64, y_plus: f64) -> Option<Self> {
        let curvature = (y_plus + y_minus - 2.0 * y_mid) / (2.0 * h * h);
        let slope = (y_plus - y_minus) / (2.0 * h);
        if !(curvature > 0.0 && curvature.is_finite() && slope.is_finite()) {
            return None;
        }
        let vertex_x = -slope / (2.0 * curvature);
        Some(Self {
            vertex_x,
            vertex_value: y_mid - curvature * vertex_x * vertex_x,
            curvature,
        })
    }

    /// How far either side of the vertex the parabola rises by `rise`.
    pub fn half_width(&self, rise: f64) -> f64 {
        (rise.max(0.0) / self.curvature).sqrt()
    }
}

/// The `q`-quantile (0–1) of sorted values, interpolated linearly between neighbours.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let at = q.clamp(0.0, 1.0) * last as f64;
    let (i, frac) = (at.floor() as usize, at.fract());
    let next = sorted[(i + 1).min(last)];
    Some(sorted[i] + frac * (next - sorted[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_section_finds_the_minimum_of_a_sum_of_squares_with_a_kink() {
        // The shape of `identify`'s objective: squared log ratios of several cells, with a
        // kink where the median changes which sample it is (|x − 0.3| term).
        let f = |x: f64| -> Result<f64> {
            Ok([-0.2, 0.4, 0.7]
                .iter()
                .map(|a| (x - a) * (x - a))
                .sum::<f64>()
                + 0.01 * (x - 0.3).abs())
        };
        let m = golden_section(f, (-5.0, 5.0), 1e-4).unwrap();
        // The smooth part's minimum is the mean, 0.3, which the kink sits on.
        assert!((m.x - 0.3).abs() < 1e-4, "{m:?}");
        // 10 → 1e-4 at 0.618 per step: 24 steps after the first two points.
        assert!((25..=27).contains(&m.evaluations), "{m:?}");
    }

    #[test]
    fn golden_section_reaches_a_minimum_at_the_end_of_the_interval() {
        let m = golden_section(Ok, (1.0, 2.0), 1e-3).unwrap();
        assert!(m.x - 1.0 < 1e-3, "{m:?}");
    }

    #[test]
    fn golden_section_refuses_nan_and_bad_intervals_and_passes_errors_on() {
        let nan = golden_section(|_| Ok(f64::NAN), (0.0, 1.0), 1e-3).unwrap_err();
        assert!(nan.to_string().contains("not a number"), "{nan}");
        assert!(golden_section(Ok, (1.0, 1.0), 1e-3).is_err());
        assert!(golden_section(Ok, (0.0, 1.0), 0.0).is_err());
        let failing = golden_section(|_| bail!("no scenario"), (0.0, 1.0), 1e-3).unwrap_err();
        assert_eq!(failing.to_string(), "no scenario");
    }

    #[test]
    fn the_parabola_through_three_points_of_a_quadratic_is_that_quadratic() {
        // y = 2 + 3·(x − 0.05)², sampled at −0.1, 0, 0.1.
        let y = |x: f64| 2.0 + 3.0 * (x - 0.05) * (x - 0.05);
        let p = Parabola::through(0.1, y(-0.1), y(0.0), y(0.1)).unwrap();
        assert!((p.vertex_x - 0.05).abs() < 1e-12, "{p:?}");
        assert!((p.vertex_value - 2.0).abs() < 1e-12, "{p:?}");
        assert!((p.curvature - 3.0).abs() < 1e-12, "{p:?}");
        // It rises by 0.12 at ±0.2 from the vertex.
        assert!((p.half_width(0.12) - 0.2).abs() < 1e-12);
        // A maximum or a line has no minimum.
        assert!(Parabola::through(0.1, 1.0, 2.0, 1.0).is_none());
        assert!(Parabola::through(0.1, 1.0, 2.0, 3.0).is_none());
    }

    #[test]
    fn quantiles_interpolate_between_sorted_values() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert_eq!(quantile(&v, 1.0), Some(5.0));
        assert_eq!(quantile(&v, 0.125), Some(1.5));
        assert_eq!(quantile(&[], 0.5), None);
    }
}

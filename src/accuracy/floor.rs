//! The floor under a GPS outage: how far the accelerometers' bias wander alone carries a
//! horizontal position in `t` seconds of inertial-only navigation, for an estimator that knew
//! everything else perfectly — the attitude, the velocity and position at the outage's start,
//! and the bias's whole past (what perfect GPS and a perfect attitude would teach it).
//!
//! What that estimator cannot know is the wander's future. The board file describes the
//! wander as the simulator draws it: Gauss–Markov terms spread over the flicker band
//! (`flicker_terms`, one per decade) plus a rate random walk. Knowing the past of their *sum*
//! (that is all a measurement sees) fixes each term only partly — a fast term and a slow one
//! with the same sum predict different futures — so the floor is computed in two steps
//! (Groves, *Principles of GNSS, Inertial, and Multisensor Integrated Navigation Systems*,
//! §14.2: an inertial position error is the bias's double integral):
//! 1. the steady-state covariance of the terms given their sum measured without noise at
//!    every step of a history longer than the longest term (a Kalman filter on the terms,
//!    the measurement the sum; the random walk is taken as known — more knowledge, so the
//!    result stays a floor);
//! 2. that covariance carried through `v̇ = Σ b`, `ṗ = v` over the outage, from v = p = 0.
//!
//! Each horizontal axis has its own accelerometer, independent and alike, so the horizontal
//! error's 95th percentile is σ·√(−2 ln 0.05) (a Rayleigh distribution); along one axis — the
//! track of a car on a straight, which the non-holonomic constraint does not see — 1.96 σ.

use crate::board::PartErrors;
use crate::source::sim::errors::flicker_terms;
use nalgebra::{DMatrix, DVector};

/// Step of the recursion, s: the simulator's own order of magnitude (300 Hz runs move the bias
/// every few ms; the fastest term has τ = 1 s, 50 steps).
const STEP_S: f64 = 0.02;
/// The history before the outage, in units of the longest term's correlation time (its
/// steady state is reached within a few).
const HISTORY_TAUS: f64 = 5.0;

/// The factor from a per-axis σ to the 95th percentile of the horizontal error's norm.
pub const HORIZONTAL_P95_PER_SIGMA: f64 = 2.447_746_830_680_816; // √(−2 ln 0.05)
/// The factor from a σ to the 95th percentile of |error| along one axis.
pub const ALONG_AXIS_P95_PER_SIGMA: f64 = 1.959_963_984_540_054;

/// Per-axis σ of the position error at each of `read_s` (s into the outage), m, from the
/// accelerometer part's bias instability, its flicker band and its rate random walk.
pub fn outage_position_sigma_m(accel: &PartErrors, read_s: &[f64]) -> Vec<f64> {
    position_sigma_m(accel, read_s, false)
}

/// The same, the estimator knowing each term at the start (`each_known`) instead of only
/// the past of their sum: a lower floor still, which no measurement reaches.
fn position_sigma_m(accel: &PartErrors, read_s: &[f64], each_known: bool) -> Vec<f64> {
    let terms: Vec<(f64, f64)> = flicker_terms(accel.bias_instability_si, accel.bias_correlation_s)
        .into_iter()
        .filter(|&(sigma, _)| sigma > 0.0)
        .collect();
    let n = terms.len();
    // The terms' exact discretisation: x ← a·x + w, Var w = σ²(1 − a²).
    let a = DVector::from_iterator(n, terms.iter().map(|&(_, tau)| (-STEP_S / tau).exp()));
    let q = DVector::from_iterator(
        n,
        terms
            .iter()
            .zip(a.iter())
            .map(|(&(sigma, _), &a)| sigma * sigma * (1.0 - a * a)),
    );
    let longest_s = terms.iter().map(|&(_, tau)| tau).fold(0.0, f64::max);

    // 1. The terms given the noise-free history of their sum.
    let mut p = DMatrix::from_diagonal(&DVector::from_iterator(
        n,
        terms.iter().map(|&(sigma, _)| sigma * sigma),
    ));
    let steps = if each_known {
        p.fill(0.0);
        0
    } else {
        (HISTORY_TAUS * longest_s / STEP_S).ceil() as usize
    };
    for _ in 0..steps {
        p = predict_terms(&p, &a, &q);
        // Measuring h·x = Σ x without noise: P ← P − P h hᵀ P / (hᵀ P h).
        let ph = p.column_sum();
        let s = ph.sum();
        if s > 0.0 {
            p -= &ph * ph.transpose() / s;
        }
        p = (&p + p.transpose()) * 0.5;
    }

    // 2. Through the double integral: state [v, p, terms…], v and p known at the start.
    let m = n + 2;
    let mut f = DMatrix::<f64>::identity(m, m);
    for k in 0..n {
        f[(0, 2 + k)] = STEP_S;
        f[(2 + k, 2 + k)] = a[k];
    }
    f[(1, 0)] = STEP_S;
    let mut qa = DMatrix::<f64>::zeros(m, m);
    for k in 0..n {
        qa[(2 + k, 2 + k)] = q[k];
    }
    let mut pa = DMatrix::<f64>::zeros(m, m);
    pa.view_mut((2, 2), (n, n)).copy_from(&p);
    // The rate random walk, known at the start, adds K²·T⁵/20 to the position's variance.
    let k2 = accel.rate_random_walk_si_per_sqrt_s.powi(2);
    let mut out = Vec::with_capacity(read_s.len());
    let mut t_s = 0.0;
    for &read in read_s {
        while t_s + 0.5 * STEP_S < read {
            pa = &f * &pa * f.transpose() + &qa;
            t_s += STEP_S;
        }
        out.push((pa[(1, 1)] + k2 * t_s.powi(5) / 20.0).max(0.0).sqrt());
    }
    out
}

fn predict_terms(p: &DMatrix<f64>, a: &DVector<f64>, q: &DVector<f64>) -> DMatrix<f64> {
    let mut next = p.clone();
    for i in 0..p.nrows() {
        for j in 0..p.ncols() {
            next[(i, j)] *= a[i] * a[j];
        }
        next[(i, i)] += q[i];
    }
    next
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::{BoardDescription, Channel};
    use crate::consts::STANDARD_GRAVITY_M_S2 as G;

    fn adxl210() -> PartErrors {
        let board = BoardDescription::seed();
        board.part_errors(Channel::Ax).clone()
    }

    #[test]
    fn one_term_known_exactly_matches_the_closed_form() {
        // A single Gauss–Markov term: its sum is itself, so its past fixes it exactly, and
        // the error is the double integral of its change since: for t ≪ τ a random walk of
        // intensity 2σ²/τ, whose double integral has variance (2σ²/τ)·t⁵/20.
        let mut part = adxl210();
        part.bias_instability_si = 1e-3 * G;
        part.bias_correlation_s = (1000.0, 1000.0);
        part.rate_random_walk_si_per_sqrt_s = 0.0;
        let t = 10.0;
        let sigma = outage_position_sigma_m(&part, &[t])[0];
        let q = 2.0 * part.bias_instability_si.powi(2) / 1000.0;
        let closed = (q * t.powi(5) / 20.0).sqrt();
        assert!(
            (sigma / closed - 1.0).abs() < 0.02,
            "{sigma} m against {closed} m"
        );
    }

    #[test]
    fn the_rate_random_walk_alone_gives_its_closed_form() {
        let mut part = adxl210();
        part.bias_instability_si = 0.0;
        let t = 30.0;
        let sigma = outage_position_sigma_m(&part, &[t])[0];
        let k = part.rate_random_walk_si_per_sqrt_s;
        assert!((sigma - (k * k * t.powi(5) / 20.0).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn knowing_only_the_sum_leaves_more_than_knowing_each_term() {
        // The floor lies between the exact knowledge of every term and none of the history
        // (the bias unknown at the start: a constant bias of σ alone gives ½σt²).
        let part = adxl210();
        let floor = outage_position_sigma_m(&part, &[30.0])[0];
        let each = position_sigma_m(&part, &[30.0], true)[0];
        let unknown = 0.5 * part.bias_instability_si * 30.0f64.powi(2);
        assert!(
            each < 0.95 * floor && floor < unknown,
            "{each} m, {floor} m, {unknown} m"
        );
        // The seed's ADXL210 (5.83 mg over 1–1000 s): the figure the README quotes.
        assert!((10.0..12.5).contains(&floor), "{floor} m");
    }

    #[test]
    fn the_error_grows_with_time() {
        let s = outage_position_sigma_m(&adxl210(), &[5.0, 10.0, 20.0, 30.0]);
        assert!(s.windows(2).all(|w| w[1] > w[0]), "{s:?}");
    }
}

//! Noise coefficients from an Allan curve: a non-negative weighted least-squares fit of a sum
//! of known curve shapes (IEEE Std 952-1997 Annex C; El-Sheimy, Hou & Niu 2008, who model the
//! bias instability's part of the curve by Gauss–Markov processes, as here).
//!
//! The Allan variance of independent noises adds, so a model is linear in its coefficients:
//! AVAR(τ) = known(τ) + Σ c_j·f_j(τ), c_j ≥ 0 (each a variance). Two models are fitted:
//! - [`fit_datasheet`]: white noise N²/τ (slope −½), rate random walk K²τ/3 (slope +½), and
//!   between them the bias wander as Gauss–Markov terms of free variance, their correlation
//!   times half a decade apart from the first τ fitted to a quarter of the last. The bias
//!   instability is then read as IEEE 952 reads it: B = the fitted curve's lowest deviation
//!   (its flat part) / 0.664. Why not the three-term textbook model N²/τ + (2 ln 2/π)B² +
//!   K²τ/3: its flicker term is flat down to the shortest τ, where a real wander (and the
//!   simulator's, a Gauss–Markov sum from 1 s) falls away; on the seed's board, whose floor
//!   meets the white noise near 0.3 s, that model put the white noise 30 % low for the ENC03
//!   and at zero for the ENV05 (the analytic curve fitted from 0.2 s). The free terms follow
//!   any smooth bend of the floor and leave the −½ part to N: on the analytic curves of the
//!   seed's and the ICM-42688's parts, with wander bands from [0.3, 300] s to [3, 3000] s, N
//!   came out within 4 % and the floor within 2.2 %. K is what still rises at the longest τ
//!   (a wander slower than the recording rises the same way: an hour cannot tell them apart).
//! - [`fit_board`], the simulator's own: N²/τ, σ²·G(τ) — the analytic curve of the board's
//!   Gauss–Markov sum of unit σ over its `bias_correlation_s` band — and K²τ/3, with the
//!   converter's quantisation as a known term. Its coefficients are the board file's figures.
//!
//! Weights: the estimate at τ has a relative variance of about 2/edf (see
//! [`super::deviation::edf_white`]), so the residual at each τ is taken relative to the
//! variance there and weighted by edf: minimise Σ edf_i·((model_i − avar_i)/model_i)². The
//! denominator is first the measured variance, then — one more pass — the fitted model's, so
//! that a point that happens to fall low does not pull the fit towards it (a relative residual
//! against the measurement favours the low side). Relative residuals let one fit span four
//! decades of variance; edf gives the many short-τ clusters the weight they carry.
//!
//! Non-negativity by Lawson & Hanson's active-set algorithm (1974, "Solving Least Squares
//! Problems", ch. 23), exact in a finite number of steps.

use super::deviation::AllanPoint;
use super::model::{filter_white_factor, gauss_markov_avar, quantisation_avar, wander_avar};
use crate::source::sim::errors::flicker_terms;
use nalgebra::{DMatrix, DVector};

/// IEEE 952: the flat part of a flicker floor's deviation is 0.664·B (√(2 ln 2/π)).
pub const FLOOR_PER_B: f64 = 0.664;

/// The datasheet's three figures (SI units), the fitted curve behind them, and the τ fitted.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseFit {
    /// White noise, IEEE density N: SI unit/√Hz (angle or velocity random walk).
    pub white_n: f64,
    /// Bias instability B = the fitted curve's lowest deviation / 0.664, SI unit.
    pub bias_instability_b: f64,
    /// Where that lowest deviation is, s; and whether it is at the longest τ fitted (the curve
    /// still falls there: B is an upper bound).
    pub floor_tau_s: f64,
    pub floor_at_end: bool,
    /// Rate random walk K, SI unit/√s.
    pub random_walk_k: f64,
    /// The fitted wander: Gauss–Markov terms (σ, correlation time s) of non-zero σ.
    pub wander: Vec<(f64, f64)>,
    /// The shortest and longest τ fitted, s, and how many points.
    pub tau_range_s: (f64, f64),
    pub points: usize,
}

impl NoiseFit {
    /// The fitted curve's Allan variance at `tau_s`.
    pub fn avar(&self, tau_s: f64) -> f64 {
        self.white_n.powi(2) / tau_s
            + wander_avar(&self.wander, tau_s)
            + self.random_walk_k.powi(2) * tau_s / 3.0
    }
}

/// The board file's coefficients (SI units): what the simulator needs to reproduce the curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardFit {
    /// IEEE white density N, SI unit/√Hz (the board's `noise_density` is √2·N).
    pub white_n: f64,
    /// Stationary σ of the bias wander over the band, SI unit.
    pub wander_sigma: f64,
    /// Rate random walk, SI unit/√s.
    pub random_walk_k: f64,
}

/// The points with τ ≥ `from_s` (the white noise there is past the anti-alias filter).
fn fitted(curve: &[AllanPoint], from_s: f64) -> Vec<AllanPoint> {
    curve
        .iter()
        .copied()
        .filter(|p| p.tau_s >= from_s * (1.0 - 1e-9) && p.avar.is_finite())
        .collect()
}

/// Correlation times of the datasheet fit's wander terms: half a decade apart from the first τ
/// fitted to a quarter of the last (a slower term would only mimic the rate random walk).
pub fn wander_times_s(first_tau_s: f64, last_tau_s: f64) -> Vec<f64> {
    (0..)
        .map(|k| first_tau_s * 10f64.powf(0.5 * f64::from(k)))
        .take_while(|&t| t <= 0.25 * last_tau_s * (1.0 + 1e-9))
        .take(24)
        .collect()
}

/// Fit the datasheet's figures (white noise, wander, rate random walk; see the module notes)
/// to the points with τ ≥ `from_s`. `cutoff_hz`: the channel's anti-alias filter where the
/// source knows it (a board's), whose loss of white noise at the shortest τ fitted is then
/// part of the white shape — else the curve's bend there would be read as a wander and N
/// come out low (6 % for the seed's 25 Hz ENV05 fitted from 0.32 s). None with fewer than
/// three such points.
pub fn fit_datasheet(
    curve: &[AllanPoint],
    from_s: f64,
    cutoff_hz: Option<f64>,
) -> Option<NoiseFit> {
    let points = fitted(curve, from_s);
    if points.len() < 3 {
        return None;
    }
    let (first, last) = (points[0].tau_s, points[points.len() - 1].tau_s);
    let times = wander_times_s(first, last);
    let mut shapes: Vec<Box<dyn Fn(f64) -> f64>> = vec![Box::new(move |tau: f64| {
        filter_white_factor(cutoff_hz, tau) / tau
    })];
    for &t in &times {
        shapes.push(Box::new(move |tau: f64| gauss_markov_avar(1.0, t, tau)));
    }
    shapes.push(Box::new(|tau: f64| tau / 3.0));
    let c = fit(&points, &shapes, &|_| 0.0);
    let wander: Vec<(f64, f64)> = times
        .iter()
        .zip(&c[1..c.len() - 1])
        .filter(|(_, v)| **v > 0.0)
        .map(|(&t, &v)| (v.sqrt(), t))
        .collect();
    let mut f = NoiseFit {
        white_n: c[0].sqrt(),
        bias_instability_b: f64::NAN,
        floor_tau_s: f64::NAN,
        floor_at_end: false,
        random_walk_k: c[c.len() - 1].sqrt(),
        wander,
        tau_range_s: (first, last),
        points: points.len(),
    };
    // The fitted curve's lowest point, on a grid of 40 τ a decade over the τ fitted.
    let steps = ((last / first).log10() * 40.0).ceil().max(1.0) as usize;
    let (tau_min, avar_min) = (0..=steps)
        .map(|k| {
            let tau = first * (last / first).powf(k as f64 / steps as f64);
            (tau, f.avar(tau))
        })
        .fold((f64::NAN, f64::INFINITY), |best, x| {
            if x.1 < best.1 { x } else { best }
        });
    f.bias_instability_b = avar_min.sqrt() / FLOOR_PER_B;
    f.floor_tau_s = tau_min;
    // An upper bound only where the curve still falls at the end: by more than 10 % in
    // deviation over its last two octaves (a flat floor's minimum lands anywhere on it).
    f.floor_at_end = tau_min >= last * (1.0 - 1e-9) && f.avar(last / 4.0) > 1.21 * f.avar(last);
    Some(f)
}

/// How the board's own chain shapes a channel's curve: the aliasing of its filter at the
/// sample rate (see [`super::model::alias_factor`]), its converter's step and sample interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    pub alias: f64,
    pub cutoff_hz: Option<f64>,
    pub lsb: f64,
    pub tau0_s: f64,
}

/// Fit the board's own model — white noise (folded by the chain's aliasing), the Gauss–Markov
/// sum over `band_s`, rate random walk, plus the chain's quantisation as a known term — to
/// the points with τ ≥ `from_s`. N is the sensor's, before the filter. None with fewer than
/// three such points.
pub fn fit_board(
    curve: &[AllanPoint],
    from_s: f64,
    band_s: (f64, f64),
    chain: Chain,
) -> Option<BoardFit> {
    let Chain {
        alias,
        cutoff_hz,
        lsb,
        tau0_s,
    } = chain;
    let points = fitted(curve, from_s);
    if points.len() < 3 {
        return None;
    }
    let unit = flicker_terms(1.0, band_s);
    let shapes: Vec<Box<dyn Fn(f64) -> f64>> = vec![
        Box::new(move |tau: f64| alias * filter_white_factor(cutoff_hz, tau) / tau),
        Box::new(move |tau: f64| wander_avar(&unit, tau)),
        Box::new(|tau: f64| tau / 3.0),
    ];
    let c = fit(&points, &shapes, &|tau: f64| {
        quantisation_avar(lsb, tau0_s, tau)
    });
    Some(BoardFit {
        white_n: c[0].sqrt(),
        wander_sigma: c[1].sqrt(),
        random_walk_k: c[2].sqrt(),
    })
}

/// Non-negative coefficients of `known + Σ c_j·shape_j` fitting `points` (see the module's
/// notes on the weights): two passes, the second with the first's model as denominator.
fn fit(
    points: &[AllanPoint],
    shapes: &[Box<dyn Fn(f64) -> f64>],
    known: &dyn Fn(f64) -> f64,
) -> Vec<f64> {
    let a = DMatrix::from_fn(points.len(), shapes.len(), |i, j| {
        shapes[j](points[i].tau_s)
    });
    let known: Vec<f64> = points.iter().map(|p| known(p.tau_s)).collect();
    let target = DVector::from_fn(points.len(), |i, _| points[i].avar - known[i]);
    let mut denominators: Vec<f64> = points.iter().map(|p| p.avar).collect();
    let mut c = DVector::zeros(shapes.len());
    for _pass in 0..2 {
        let sqrt_w: Vec<f64> = points
            .iter()
            .zip(&denominators)
            .map(|(p, d)| if *d > 0.0 { p.edf.sqrt() / d } else { 0.0 })
            .collect();
        let aw = DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| sqrt_w[i] * a[(i, j)]);
        let bw = DVector::from_fn(a.nrows(), |i, _| sqrt_w[i] * target[i]);
        c = nnls(&aw, &bw);
        let model = &a * &c;
        for (i, d) in denominators.iter_mut().enumerate() {
            let m = known[i] + model[i];
            if m > 0.0 {
                *d = m;
            }
        }
    }
    c.iter().copied().collect()
}

/// min ‖A·x − b‖ subject to x ≥ 0 (Lawson & Hanson's NNLS). The columns are scaled to unit
/// norm first: the shapes differ by decades in size. A zero column keeps a zero coefficient.
pub fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let n = a.ncols();
    let scale: Vec<f64> = (0..n).map(|j| a.column(j).norm()).collect();
    let usable: Vec<bool> = scale.iter().map(|s| *s > 0.0 && s.is_finite()).collect();
    let a = DMatrix::from_fn(a.nrows(), n, |i, j| {
        if usable[j] { a[(i, j)] / scale[j] } else { 0.0 }
    });
    let mut x = DVector::<f64>::zeros(n);
    let mut passive = vec![false; n];
    // The unconstrained solution on the passive set (zeros elsewhere).
    let solve = |passive: &[bool]| -> DVector<f64> {
        let cols: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
        let sub = DMatrix::from_fn(a.nrows(), cols.len(), |i, k| a[(i, cols[k])]);
        let mut z = DVector::zeros(n);
        if let Ok(s) = sub.svd(true, true).solve(b, 1e-14) {
            for (k, &j) in cols.iter().enumerate() {
                z[j] = s[k];
            }
        }
        z
    };
    for _outer in 0..(3 * n + 10) {
        let gradient = a.transpose() * (b - &a * &x);
        let tolerance = 1e-12 * gradient.amax().max(1e-300);
        let candidate = (0..n)
            .filter(|&j| !passive[j] && usable[j] && gradient[j] > tolerance)
            .max_by(|&i, &j| gradient[i].total_cmp(&gradient[j]));
        let Some(j) = candidate else {
            break;
        };
        passive[j] = true;
        for _inner in 0..(3 * n + 10) {
            let z = solve(&passive);
            if (0..n).filter(|&k| passive[k]).all(|k| z[k] > 0.0) {
                x = z;
                break;
            }
            // Step towards z as far as feasibility allows; drop the coefficients that hit 0.
            let alpha = (0..n)
                .filter(|&k| passive[k] && z[k] <= 0.0)
                .map(|k| x[k] / (x[k] - z[k]))
                .fold(f64::INFINITY, f64::min);
            x += (z - &x) * alpha;
            for k in 0..n {
                if passive[k] && x[k] <= 1e-15 {
                    passive[k] = false;
                    x[k] = 0.0;
                }
            }
        }
    }
    DVector::from_fn(n, |j, _| if usable[j] { x[j] / scale[j] } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::super::deviation::edf_white;
    use super::*;

    /// An exact curve of the given AVAR at octave τ (n samples at τ0 for the weights).
    fn curve(avar: impl Fn(f64) -> f64, tau0: f64, n: usize, octaves: usize) -> Vec<AllanPoint> {
        (0..octaves)
            .map(|k| {
                let m = 1usize << k;
                let tau_s = m as f64 * tau0;
                AllanPoint {
                    tau_s,
                    m,
                    avar: avar(tau_s),
                    edf: edf_white(n, m),
                }
            })
            .collect()
    }

    #[test]
    fn white_noise_and_a_random_walk_are_recovered_exactly() {
        let (n, k) = (0.02, 1e-3);
        let c = curve(|t| n * n / t + k * k * t / 3.0, 0.002, 1_800_000, 18);
        let f = fit_datasheet(&c, 0.2, None).unwrap();
        assert!((f.white_n / n - 1.0).abs() < 1e-6, "{f:?}");
        assert!((f.random_walk_k / k - 1.0).abs() < 1e-6, "{f:?}");
        assert!(f.wander.iter().all(|(q, _)| *q < 1e-6 * n), "{f:?}");
        assert_eq!(f.points, 11); // τ = 0.256 … 262 s
        // The floor of N²/τ + K²τ/3 is at τ = √3·N/K (35 s), its deviation √(2NK/√3).
        let tau_floor = 3f64.sqrt() * n / k;
        assert!(
            (f.floor_tau_s / tau_floor - 1.0).abs() < 0.03,
            "{}",
            f.floor_tau_s
        );
        let floor = (2.0 * n * k / 3f64.sqrt()).sqrt();
        assert!((f.bias_instability_b * FLOOR_PER_B / floor - 1.0).abs() < 1e-3);
        assert!(!f.floor_at_end);
        // White noise alone: no wander, no walk, the floor at the end (B an upper bound).
        let white = curve(|t| n * n / t, 0.002, 1_800_000, 18);
        let f = fit_datasheet(&white, 0.0, None).unwrap();
        assert!((f.white_n / n - 1.0).abs() < 1e-6);
        assert!(f.random_walk_k < 1e-6 * n && f.wander.is_empty(), "{f:?}");
        assert!(f.floor_at_end);
    }

    #[test]
    fn a_wander_off_the_grid_leaves_the_white_noise_alone() {
        // The ENV05 of the seed's board (rad/s), its wander moved to a band the fit's grid
        // does not hold: N and the floor must still come out.
        let (n, sigma) = (0.01f64.to_radians() / 2f64.sqrt(), 0.05f64.to_radians());
        let terms = flicker_terms(sigma, (0.3, 300.0));
        let c = curve(|t| n * n / t + wander_avar(&terms, t), 0.002, 1_800_000, 18);
        let f = fit_datasheet(&c, 0.2, None).unwrap();
        assert!((f.white_n / n - 1.0).abs() < 0.05, "{}", f.white_n / n);
        let floor = c[7..]
            .iter()
            .map(|p| p.adev())
            .fold(f64::INFINITY, f64::min);
        assert!((f.bias_instability_b * FLOOR_PER_B / floor - 1.0).abs() < 0.03);
    }

    #[test]
    fn the_board_model_gives_back_the_board_figures() {
        let (n, sigma, k, lsb, tau0, alias) = (0.001, 0.002, 3e-5, 0.004, 0.01, 1.1275);
        let band = (1.0, 1000.0);
        let terms = flicker_terms(sigma, band);
        let c = curve(
            |t| {
                alias * n * n / t
                    + quantisation_avar(lsb, tau0, t)
                    + wander_avar(&terms, t)
                    + k * k * t / 3.0
            },
            tau0,
            360_000,
            16,
        );
        let chain = Chain {
            alias,
            cutoff_hz: None,
            lsb,
            tau0_s: tau0,
        };
        let f = fit_board(&c, 0.2, band, chain).unwrap();
        assert!((f.white_n / n - 1.0).abs() < 1e-8, "{f:?}");
        assert!((f.wander_sigma / sigma - 1.0).abs() < 1e-8, "{f:?}");
        assert!((f.random_walk_k / k - 1.0).abs() < 1e-8, "{f:?}");
    }

    #[test]
    fn nnls_finds_the_best_non_negative_solution() {
        // Against every subset solved unconstrained (the optimum is one of them).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        for _ in 0..200 {
            let a = DMatrix::from_fn(8, 4, |_, _| rng.random::<f64>() - 0.3);
            let b = DVector::from_fn(8, |_, _| rng.random::<f64>() - 0.5);
            let x = nnls(&a, &b);
            assert!(x.iter().all(|v| *v >= 0.0));
            let cost = |x: &DVector<f64>| (&a * x - &b).norm_squared();
            let mut best = cost(&DVector::zeros(4));
            for mask in 1u32..16 {
                let cols: Vec<usize> = (0..4).filter(|j| mask & (1 << j) != 0).collect();
                let sub = DMatrix::from_fn(8, cols.len(), |i, k| a[(i, cols[k])]);
                let s = sub.svd(true, true).solve(&b, 1e-14).unwrap();
                if s.iter().all(|v| *v >= 0.0) {
                    let mut full = DVector::zeros(4);
                    for (k, &j) in cols.iter().enumerate() {
                        full[j] = s[k];
                    }
                    best = best.min(cost(&full));
                }
            }
            assert!(
                cost(&x) <= best * (1.0 + 1e-9) + 1e-15,
                "{} vs {best}",
                cost(&x)
            );
        }
    }

    #[test]
    fn too_few_points_fit_nothing() {
        let c = curve(|t| 1.0 / t, 0.002, 1000, 8);
        assert!(fit_datasheet(&c[..2], 0.0, None).is_none());
        assert!(fit_datasheet(&c, 1e9, None).is_none());
    }
}

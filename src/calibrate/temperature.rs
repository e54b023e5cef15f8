//! Each sensor's zero offset against temperature, from a chamber run with the board at rest
//! (the seed's §6.5: polynomials fitted to the zeros of a 60 → 10 °C run; it found a cubic
//! for the ENV05 and no model for the ENC03, whose zero also follows dT/dt).
//!
//! Per motion channel: the reading less what a level board reads at rest (+1 g on z), as
//! one-second means, against a polynomial in (T − 25 °C) of degree 0–[`MAX_DEGREE`], with or
//! without a term in the board temperature's rate of change (a centred slope: offline, the
//! fit may look ahead and so finds the physical coefficient, which the navigation then
//! applies to its own causal, smoother estimate, [`crate::board::calibration::TemperatureRate`]).
//! The model is chosen by its held-out error:
//! the run is cut into blocks of [`BLOCK_S`], every fifth block is held out in turn (5-fold
//! cross-validation by blocks, so the bias wander of neighbouring seconds does not leak
//! between fit and test), and the model with the lowest held-out rms wins — a more complex
//! one only if it beats the simpler by [`PARSIMONY`].
//!
//! Refused: a temperature span under [`MIN_SPAN_C`] (a slope from a few degrees is the bias
//! wander's), a run whose temperature never settles (no seconds with the board's temperature
//! steady: the static and the rate term cannot be told apart), a board that moved.

use crate::series::Series;
use anyhow::{Result, bail};
use nalgebra::{DMatrix, DVector};

pub const MAX_DEGREE: usize = 4;
/// Cross-validation blocks, s (chosen: longer than the ±3 °C controller swing of 240 s, so a
/// held-out block still spans temperatures).
pub const BLOCK_S: f64 = 300.0;
const FOLDS: usize = 5;
/// A model must lower the held-out rms by this fraction to be preferred over a simpler one.
pub const PARSIMONY: f64 = 0.02;
pub const MIN_SPAN_C: f64 = 10.0;
/// A second counts as settled below this rate, °C/min; at least [`MIN_SETTLED`] of them.
const SETTLED_C_PER_MIN: f64 = 0.2;
const MIN_SETTLED: f64 = 0.05;

/// One channel's chosen model.
#[derive(Debug, Clone, PartialEq)]
pub struct TemperatureFit {
    pub channel: &'static str,
    pub degree: usize,
    /// Coefficients of (T − 25 °C)ᵏ, SI per °Cᵏ, and their σ.
    pub coefficients_si: Vec<f64>,
    pub coefficients_sigma_si: Vec<f64>,
    /// Per °C/s; 0 when the model has no rate term.
    pub rate_coefficient_si_per_c_s: f64,
    /// Held-out rms of the chosen model, and the rms of the zero's change with no model (its
    /// spread about its mean: what a Null at one temperature leaves elsewhere), SI.
    pub held_out_rms_si: f64,
    pub uncompensated_rms_si: f64,
    /// Every candidate's held-out rms: (degree, with rate term, rms).
    pub candidates: Vec<(usize, bool, f64)>,
}

/// One-second means of the run: (t, T, dT/dt, six channels' zero readings).
struct Seconds {
    /// Seconds left out for a non-finite temperature.
    skipped: usize,
    t_s: Vec<f64>,
    temp_c: Vec<f64>,
    rate_c_s: Vec<f64>,
    zero_si: [Vec<f64>; 6],
}

/// Half-width of the centred slope that gives a second's dT/dt, s (chosen: the controller's
/// swing has a 240 s period, so ±5 s bends it by well under 1 %; eleven 1-s means average
/// the AD780's noise and its 0.08 °C steps).
const SLOPE_HALF_WIDTH_S: usize = 5;

/// dT/dt at each second, from a least-squares line through the seconds around it: the fit
/// is offline and may look ahead, so it sees the rate without the lag the navigation's causal
/// estimate has.
fn centred_rate_c_s(t_s: &[f64], temp_c: &[f64]) -> Vec<f64> {
    let n = t_s.len();
    (0..n)
        .map(|i| {
            let (lo, hi) = (
                i.saturating_sub(SLOPE_HALF_WIDTH_S),
                (i + SLOPE_HALF_WIDTH_S + 1).min(n),
            );
            let k = (hi - lo) as f64;
            let tm = t_s[lo..hi].iter().sum::<f64>() / k;
            let ym = temp_c[lo..hi].iter().sum::<f64>() / k;
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for j in lo..hi {
                sxy += (t_s[j] - tm) * (temp_c[j] - ym);
                sxx += (t_s[j] - tm).powi(2);
            }
            if sxx > 0.0 { sxy / sxx } else { 0.0 }
        })
        .collect()
}

fn seconds(s: &Series) -> Seconds {
    let per = (s.rate_hz.round() as usize).max(1);
    let g = crate::consts::STANDARD_GRAVITY_M_S2;
    let mut out = Seconds {
        skipped: 0,
        t_s: Vec::new(),
        temp_c: Vec::new(),
        rate_c_s: Vec::new(),
        zero_si: Default::default(),
    };
    let mut acc = [0.0; 8];
    let mut n = 0;
    for i in 0..s.len() {
        let a = s.accel_m_s2[i];
        let w = s.gyro_rad_s[i];
        let v = [a.x, a.y, a.z - g, w.x, w.y, w.z, s.temp_c[i], s.t_s[i]];
        for k in 0..8 {
            acc[k] += v[k];
        }
        n += 1;
        if n == per {
            let m = acc.map(|x| x / n as f64);
            acc = [0.0; 8];
            n = 0;
            // A second with a missing (NaN) temperature reading says nothing of the zero's
            // temperature: left out, counted.
            if !m[6].is_finite() {
                out.skipped += 1;
                continue;
            }
            for (zero, &mean) in out.zero_si.iter_mut().zip(&m) {
                zero.push(mean);
            }
            out.temp_c.push(m[6]);
            out.t_s.push(m[7]);
        }
    }
    out.rate_c_s = centred_rate_c_s(&out.t_s, &out.temp_c);
    out
}

/// The design matrix of a model: (T − 25)/10 powers (scaled for conditioning), then dT/dt.
fn design(sec: &Seconds, rows: &[usize], degree: usize, with_rate: bool) -> DMatrix<f64> {
    let cols = degree + 1 + usize::from(with_rate);
    DMatrix::from_fn(rows.len(), cols, |r, c| {
        let i = rows[r];
        if c <= degree {
            ((sec.temp_c[i] - 25.0) / 10.0).powi(c as i32)
        } else {
            sec.rate_c_s[i] * 60.0
        }
    })
}

fn solve(a: &DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    a.clone().svd(true, true).solve(y, 1e-12).ok()
}

/// Fit every motion channel of a chamber run.
pub fn fit(s: &Series) -> Result<Vec<TemperatureFit>> {
    if !s.has_temperature() {
        bail!(
            "{}: no temperature channel: a temperature model needs the board's temperature",
            s.source
        );
    }
    let sec = seconds(s);
    if sec.skipped > 0 {
        eprintln!(
            "lowcost-ins: warning: {}: {} seconds left out of the temperature fit for a \
             non-finite temperature reading",
            s.source, sec.skipped
        );
    }
    if sec.t_s.len() < 600 {
        bail!(
            "{}: {} s of data; a temperature fit needs a chamber run of at least 10 minutes",
            s.source,
            sec.t_s.len()
        );
    }
    let (lo, hi) = sec
        .temp_c
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &t| (lo.min(t), hi.max(t)));
    if hi - lo < MIN_SPAN_C {
        bail!(
            "{}: the board's temperature spans {lo:.1}–{hi:.1} °C, under the {MIN_SPAN_C} °C a \
             temperature fit needs (over a few degrees, the zero's slope is its wander's)",
            s.source
        );
    }
    let settled = sec
        .rate_c_s
        .iter()
        .filter(|r| (*r * 60.0).abs() < SETTLED_C_PER_MIN)
        .count() as f64
        / sec.rate_c_s.len() as f64;
    if settled < MIN_SETTLED {
        bail!(
            "{}: the board's temperature never settles (only {:.0} % of the seconds change \
             slower than {SETTLED_C_PER_MIN} °C/min): hold each temperature long enough for the \
             board to follow, or the zero's dependence on T and on dT/dt cannot be told apart",
            s.source,
            settled * 100.0
        );
    }
    let windows = super::windows::still_windows(s);
    let still: usize = windows.iter().map(|w| w.samples()).sum();
    if (still as f64) < 0.8 * s.len() as f64 {
        bail!(
            "{}: the board is still for only {:.0} % of the run: a chamber run must rest",
            s.source,
            100.0 * still as f64 / s.len() as f64
        );
    }
    let block = |i: usize| ((sec.t_s[i] - sec.t_s[0]) / BLOCK_S) as usize % FOLDS;
    let all: Vec<usize> = (0..sec.t_s.len()).collect();
    let mut fits = Vec::new();
    for (ch, y_all) in sec.zero_si.iter().enumerate() {
        let mut candidates = Vec::new();
        for degree in 0..=MAX_DEGREE {
            for with_rate in [false, true] {
                let mut ss = 0.0;
                let mut count = 0usize;
                for fold in 0..FOLDS {
                    let train: Vec<usize> =
                        all.iter().copied().filter(|&i| block(i) != fold).collect();
                    let test: Vec<usize> =
                        all.iter().copied().filter(|&i| block(i) == fold).collect();
                    if test.is_empty() {
                        continue;
                    }
                    let a = design(&sec, &train, degree, with_rate);
                    let y = DVector::from_iterator(train.len(), train.iter().map(|&i| y_all[i]));
                    let Some(x) = solve(&a, &y) else { continue };
                    let at = design(&sec, &test, degree, with_rate);
                    let yt = DVector::from_iterator(test.len(), test.iter().map(|&i| y_all[i]));
                    ss += (yt - at * x).norm_squared();
                    count += test.len();
                }
                if count > 0 {
                    candidates.push((degree, with_rate, (ss / count as f64).sqrt()));
                }
            }
        }
        // Simplest first: a model replaces the best so far only if clearly better.
        let mut best = candidates[0];
        for &c in &candidates[1..] {
            if c.2 < best.2 * (1.0 - PARSIMONY) {
                best = c;
            }
        }
        let (degree, with_rate, held_out) = best;
        let a = design(&sec, &all, degree, with_rate);
        let y = DVector::from_vec(y_all.clone());
        let Some(x) = solve(&a, &y) else {
            bail!(
                "{}: the temperature fit of {} is singular",
                s.source,
                crate::board::MOTION_CHANNELS[ch].name()
            );
        };
        let r = &y - &a * &x;
        let dof = (all.len() - x.len()).max(1) as f64;
        let s2 = r.norm_squared() / dof;
        let cov = (a.transpose() * &a)
            .try_inverse()
            .unwrap_or_else(|| DMatrix::zeros(x.len(), x.len()));
        // Back from (T − 25)/10 to (T − 25): divide the k-th coefficient by 10ᵏ.
        let coefficients_si: Vec<f64> = (0..=degree).map(|k| x[k] / 10f64.powi(k as i32)).collect();
        let coefficients_sigma_si: Vec<f64> = (0..=degree)
            .map(|k| (cov[(k, k)] * s2).sqrt() / 10f64.powi(k as i32))
            .collect();
        let mean = y_all.iter().sum::<f64>() / y_all.len() as f64;
        let uncompensated =
            (y_all.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y_all.len() as f64).sqrt();
        fits.push(TemperatureFit {
            channel: crate::board::MOTION_CHANNELS[ch].name(),
            degree,
            coefficients_si,
            coefficients_sigma_si,
            rate_coefficient_si_per_c_s: if with_rate { x[degree + 1] * 60.0 } else { 0.0 },
            held_out_rms_si: held_out,
            uncompensated_rms_si: uncompensated,
            candidates,
        });
    }
    Ok(fits)
}

/// How well the fitted models follow a simulated unit's true temperature effect over the run
/// they were fitted on: per channel (uncompensated rms, residual rms), both about their means
/// (a Null removes the constant). `truth` is the same run with the bias wander switched off,
/// whose true sensor biases are then the zero offset and the temperature effect alone.
pub fn recovery(fitted_on: &Series, truth: &Series, fits: &[TemperatureFit]) -> [(f64, f64); 6] {
    let sec = seconds(fitted_on);
    let per = (truth.rate_hz.round() as usize).max(1);
    let mut out = [(0.0, 0.0); 6];
    for (ch, o) in out.iter_mut().enumerate() {
        let Some(f) = fits.get(ch) else { continue };
        let model = crate::board::calibration::TemperatureModel {
            coefficients_si: f.coefficients_si.clone(),
            rate_coefficient_si_per_c_s: f.rate_coefficient_si_per_c_s,
        };
        let true_zero: Vec<f64> = truth
            .true_bias
            .chunks_exact(per)
            .map(|c| {
                c.iter()
                    .map(|b| {
                        if ch < 3 {
                            b.accel_m_s2[ch]
                        } else {
                            b.gyro_rad_s[ch - 3]
                        }
                    })
                    .sum::<f64>()
                    / per as f64
            })
            .collect();
        let n = true_zero.len().min(sec.t_s.len());
        if n == 0 {
            continue;
        }
        let residual: Vec<f64> = (0..n)
            .map(|i| true_zero[i] - model.zero_si(sec.temp_c[i], sec.rate_c_s[i]))
            .collect();
        let spread = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        *o = (spread(&true_zero[..n]), spread(&residual));
    }
    out
}

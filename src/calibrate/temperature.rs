//! Each sensor's zero offset against temperature, from a chamber run with the board at rest
//! (the seed's §6.5: polynomials fitted to the zeros of a 60 → 10 °C run; it found a cubic
//! for the ENV05 and no model for the ENC03, whose zero also follows dT/dt).
//!
//! Per motion channel: the reading less what a level board reads at rest (+1 g on z), as
//! one-second means, against a polynomial in (T − 25 °C) of degree 0–[`MAX_DEGREE`], with or
//! without a term in the board temperature's rate of change (a centred slope: offline, the
//! fit may look ahead and so finds the physical coefficient, which the navigation then
//! applies to its own causal, smoother estimate, [`crate::board::calibration::TemperatureRate`]).
//! The sensor's own temperature may lag the board's (the ENV05's large thermal mass): each
//! model is also tried on the board temperature through a first-order lag, on a grid of
//! lags refined by golden section ([`ThermalLag`], as the navigation applies it).
//! The model is chosen by its held-out error:
//! the run is cut into blocks of [`BLOCK_S`], every fifth block is held out in turn (5-fold
//! cross-validation by blocks, so the bias wander of neighbouring seconds does not leak
//! between fit and test), and the model with the lowest held-out rms wins — a more complex
//! one only if it beats the simpler by [`PARSIMONY`].
//!
//! The run to fit is a cycled one (`chambercal`, `source::sim::thermal`): the accelerometers'
//! in-run wander is as large as their temperature effect, and only cycles average it out.
//!
//! Refused: a temperature span under [`MIN_SPAN_C`] (a slope from a few degrees is the bias
//! wander's), a run whose temperature never settles (no seconds with the board's temperature
//! steady: the static and the rate term cannot be told apart), a board that moved.

use crate::board::calibration::{MAX_LAG_S, ThermalLag};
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
    /// The sensor's thermal lag behind the board's temperature, s (0: none).
    pub lag_s: f64,
    /// Held-out rms of the chosen model, and the rms of the zero's change with no model (its
    /// spread about its mean: what a Null at one temperature leaves elsewhere), SI.
    pub held_out_rms_si: f64,
    pub uncompensated_rms_si: f64,
    /// Every candidate's held-out rms at the chosen lag: (degree, with rate term, rms).
    pub candidates: Vec<Candidate>,
}

impl TemperatureFit {
    /// The fitted thermal lag in words for the report and the table's provenance ("" for none).
    pub fn lag_phrase(&self) -> String {
        if self.lag_s > 0.0 {
            format!(
                ", the sensor {:.0} s behind the board's temperature",
                self.lag_s
            )
        } else {
            String::new()
        }
    }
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

/// The design matrix of a model over `rows`: (T − 25)/10 powers of the sensor's temperature
/// `temp_c` (scaled for conditioning), then the board's dT/dt in °C/min.
fn design(
    sec: &Seconds,
    temp_c: &[f64],
    rows: &[usize],
    degree: usize,
    with_rate: bool,
) -> DMatrix<f64> {
    let cols = degree + 1 + usize::from(with_rate);
    DMatrix::from_fn(rows.len(), cols, |r, c| {
        let i = rows[r];
        if c <= degree {
            ((temp_c[i] - 25.0) / 10.0).powi(c as i32)
        } else {
            sec.rate_c_s[i] * 60.0
        }
    })
}

/// The sensor's temperature at each second through a thermal lag of `lag_s` (the board's
/// reading itself for 0), as the navigation computes it (`ThermalLag`).
fn lagged_c(sec: &Seconds, lag_s: f64) -> Vec<f64> {
    let mut lag = ThermalLag::default();
    sec.t_s
        .iter()
        .zip(&sec.temp_c)
        .map(|(&t, &temp)| lag.update(t, temp, lag_s))
        .collect()
}

/// The columns of the largest model: (T − 25)/10 to the power 0…[`MAX_DEGREE`], then dT/dt
/// (as [`design`]).
const FULL: usize = MAX_DEGREE + 2;

/// Each fold's normal equations of the largest model — XᵀX, Xᵀy, yᵀy and the count — from
/// one pass over the seconds: every smaller model's are sub-blocks of them (its columns'
/// rows and columns), so all candidates at one thermal lag share the pass.
struct FoldSums {
    xtx: [[[f64; FULL]; FULL]; FOLDS],
    xty: [[f64; FULL]; FOLDS],
    yty: [f64; FOLDS],
    count: [usize; FOLDS],
}

impl FoldSums {
    fn new(sec: &Seconds, temp_c: &[f64], y: &[f64], fold_of: &[usize]) -> Self {
        let mut s = Self {
            xtx: [[[0.0; FULL]; FULL]; FOLDS],
            xty: [[0.0; FULL]; FOLDS],
            yty: [0.0; FOLDS],
            count: [0; FOLDS],
        };
        for i in 0..y.len() {
            let f = fold_of[i];
            let x = (temp_c[i] - 25.0) / 10.0;
            let mut row = [1.0; FULL];
            for c in 1..=MAX_DEGREE {
                row[c] = row[c - 1] * x;
            }
            row[FULL - 1] = sec.rate_c_s[i] * 60.0;
            for a in 0..FULL {
                for b in a..FULL {
                    s.xtx[f][a][b] += row[a] * row[b];
                }
                s.xty[f][a] += row[a] * y[i];
            }
            s.yty[f] += y[i] * y[i];
            s.count[f] += 1;
        }
        for f in 0..FOLDS {
            for a in 0..FULL {
                for b in 0..a {
                    s.xtx[f][a][b] = s.xtx[f][b][a];
                }
            }
        }
        s
    }

    /// The 5-fold held-out rms of one model: each fold against the fit to the others (whose
    /// normal equations are the total less the fold's).
    fn held_out_rms(&self, degree: usize, with_rate: bool) -> Option<f64> {
        let cols: Vec<usize> = (0..=degree).chain(with_rate.then_some(FULL - 1)).collect();
        let n = cols.len();
        let block = |f: usize| {
            (
                DMatrix::from_fn(n, n, |a, b| self.xtx[f][cols[a]][cols[b]]),
                DVector::from_fn(n, |a, _| self.xty[f][cols[a]]),
            )
        };
        let folds: Vec<_> = (0..FOLDS).map(block).collect();
        let all_xtx = folds.iter().fold(DMatrix::zeros(n, n), |a, (m, _)| a + m);
        let all_xty = folds.iter().fold(DVector::zeros(n), |a, (_, v)| a + v);
        let (mut ss, mut count) = (0.0, 0usize);
        for (f, (xtx, xty)) in folds.iter().enumerate() {
            if self.count[f] == 0 {
                continue;
            }
            let x = solve(&(&all_xtx - xtx), &(&all_xty - xty))?;
            // The fold's squared residual from its sums: yᵀy − 2xᵀXᵀy + xᵀXᵀXx.
            ss += (self.yty[f] - 2.0 * x.dot(xty) + (xtx * &x).dot(&x)).max(0.0);
            count += self.count[f];
        }
        (count > 0).then(|| (ss / count as f64).sqrt())
    }
}

/// A model's structure and its held-out rms: (degree, with the rate term, rms).
pub type Candidate = (usize, bool, f64);

/// Among the degrees and the rate term at one thermal lag, the model the held-out error
/// chooses (simplest first: a model replaces the best so far only if clearly better), and
/// every candidate's rms.
fn choose_structure(
    sec: &Seconds,
    temp_c: &[f64],
    y: &[f64],
    fold_of: &[usize],
) -> Option<(Candidate, Vec<Candidate>)> {
    let sums = FoldSums::new(sec, temp_c, y, fold_of);
    let mut candidates = Vec::new();
    for degree in 0..=MAX_DEGREE {
        for with_rate in [false, true] {
            if let Some(rms) = sums.held_out_rms(degree, with_rate) {
                candidates.push((degree, with_rate, rms));
            }
        }
    }
    let mut best = *candidates.first()?;
    for &c in &candidates[1..] {
        if c.2 < best.2 * (1.0 - PARSIMONY) {
            best = c;
        }
    }
    Some((best, candidates))
}

/// The least-squares solution of `a·x = y` by SVD (the design matrix itself, or a model's
/// normal equations XᵀX·x = Xᵀy).
fn solve(a: &DMatrix<f64>, y: &DVector<f64>) -> Option<DVector<f64>> {
    a.clone().svd(true, true).solve(y, 1e-12).ok()
}

/// The thermal lags the fit tries besides none, s: 10 s to 15 min in steps of √2 — from a
/// sensor glued to the board to the ENV05's large thermal mass, whose seed run held each
/// temperature ~400 s (§6.5).
const LAG_STEP: f64 = std::f64::consts::SQRT_2;
const LAG_GRID_STEPS: i32 = 14;
fn lag_grid_s() -> impl Iterator<Item = f64> {
    (0..LAG_GRID_STEPS).map(|k| 10.0 * LAG_STEP.powi(k))
}

/// The grid's largest lag, s.
pub fn max_grid_lag_s() -> f64 {
    10.0 * LAG_STEP.powi(LAG_GRID_STEPS - 1)
}

/// The minimum of `f` on [lo, hi] by golden section, to a 1/100 of the interval.
fn golden_min(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let tol = (hi - lo) / 100.0;
    let (mut a, mut b) = (hi - r * (hi - lo), lo + r * (hi - lo));
    let (mut fa, mut fb) = (f(a), f(b));
    while hi - lo > tol {
        if fa < fb {
            hi = b;
            (b, fb) = (a, fa);
            a = hi - r * (hi - lo);
            fa = f(a);
        } else {
            lo = a;
            (a, fa) = (b, fb);
            b = lo + r * (hi - lo);
            fb = f(b);
        }
    }
    (lo + hi) / 2.0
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
    let fold_of: Vec<usize> = sec
        .t_s
        .iter()
        .map(|t| ((t - sec.t_s[0]) / BLOCK_S) as usize % FOLDS)
        .collect();
    let all: Vec<usize> = (0..sec.t_s.len()).collect();
    let grid_temps: Vec<(f64, Vec<f64>)> =
        lag_grid_s().map(|lag| (lag, lagged_c(&sec, lag))).collect();
    let mut fits = Vec::new();
    for (ch, y_all) in sec.zero_si.iter().enumerate() {
        let name = crate::board::MOTION_CHANNELS[ch].name();
        let singular =
            || anyhow::anyhow!("{}: the temperature fit of {name} is singular", s.source);
        // No lag first; a lag must beat it clearly, as a more complex model must.
        let (mut best, mut candidates) =
            choose_structure(&sec, &sec.temp_c, y_all, &fold_of).ok_or_else(singular)?;
        let mut lag_s = 0.0;
        let mut grid_best: Option<(f64, Candidate)> = None;
        for (lag, temps) in &grid_temps {
            let Some((b, _)) = choose_structure(&sec, temps, y_all, &fold_of) else {
                continue;
            };
            if grid_best.is_none_or(|(_, g)| b.2 < g.2) {
                grid_best = Some((*lag, b));
            }
        }
        if let Some((lag, b)) = grid_best
            && b.2 < best.2 * (1.0 - PARSIMONY)
        {
            // Refine between the grid's neighbours (golden section on ln τ), the structure
            // held: the held-out rms is smooth in τ near its minimum.
            let (degree, with_rate, _) = b;
            let at = |ln_lag: f64| {
                let temps = lagged_c(&sec, ln_lag.exp());
                FoldSums::new(&sec, &temps, y_all, &fold_of)
                    .held_out_rms(degree, with_rate)
                    .unwrap_or(f64::INFINITY)
            };
            let lo = (lag / LAG_STEP).ln();
            let hi = (lag * LAG_STEP).min(MAX_LAG_S).ln();
            let ln_lag = golden_min(at, lo, hi);
            let refined = at(ln_lag);
            (lag_s, best) = if refined < b.2 {
                (ln_lag.exp(), (degree, with_rate, refined))
            } else {
                (lag, b)
            };
        }
        let temps = lagged_c(&sec, lag_s);
        if lag_s > 0.0 {
            candidates = choose_structure(&sec, &temps, y_all, &fold_of)
                .map(|(_, c)| c)
                .unwrap_or_default();
        }
        let (degree, with_rate, held_out) = best;
        let a = design(&sec, &temps, &all, degree, with_rate);
        let y = DVector::from_vec(y_all.clone());
        let x = solve(&a, &y).ok_or_else(singular)?;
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
            lag_s,
            held_out_rms_si: held_out,
            uncompensated_rms_si: uncompensated,
            candidates,
        });
    }
    Ok(fits)
}

/// How many times the board's temperature crossed its span during the run: passages
/// between the span's lowest and highest quarters, so the controller's few degrees of swing
/// about one set point count for nothing. The seed's staircase is one passage, `chambercal`
/// sixteen.
pub fn span_passages(s: &Series) -> usize {
    let sec = seconds(s);
    let (lo, hi) = sec
        .temp_c
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &t| (lo.min(t), hi.max(t)));
    let (low, high) = (lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo));
    let mut side: Option<bool> = None;
    let mut passages = 0;
    for &t in &sec.temp_c {
        let now = if t <= low {
            Some(false)
        } else if t >= high {
            Some(true)
        } else {
            None
        };
        if let Some(n) = now {
            if side.is_some_and(|was| was != n) {
                passages += 1;
            }
            side = Some(n);
        }
    }
    passages
}

/// Below this many passages [`span_passages`] a fit is noted as thin: the accelerometers'
/// in-run wander stays in its curve (README, "Calibration": ×2–3 from the seed's one
/// staircase, ×12–38 from `chambercal`'s sixteen).
pub const FEW_PASSAGES: usize = 4;

/// How well the fitted models follow a simulated unit's true temperature effect over a run
/// `measured_on` (the one they were fitted on, or another of the same unit): per channel
/// (uncompensated rms, residual rms), both about their means (a Null removes the constant).
/// `truth` is the same run with the bias wander switched off, whose true sensor biases are
/// then the zero offset and the temperature effect alone.
pub fn recovery(measured_on: &Series, truth: &Series, fits: &[TemperatureFit]) -> [(f64, f64); 6] {
    let sec = seconds(measured_on);
    let per = (truth.rate_hz.round() as usize).max(1);
    let mut out = [(0.0, 0.0); 6];
    for (ch, o) in out.iter_mut().enumerate() {
        let Some(f) = fits.get(ch) else { continue };
        let model = crate::board::calibration::TemperatureModel {
            coefficients_si: f.coefficients_si.clone(),
            rate_coefficient_si_per_c_s: f.rate_coefficient_si_per_c_s,
            lag_s: f.lag_s,
        };
        let sensor_c = lagged_c(&sec, f.lag_s);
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
            .map(|i| true_zero[i] - model.zero_si(sensor_c[i], sec.rate_c_s[i]))
            .collect();
        let spread = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        *o = (spread(&true_zero[..n]), spread(&residual));
    }
    out
}

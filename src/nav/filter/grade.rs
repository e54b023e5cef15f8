//! What IMU made a log: its grade, judged from the rest window at the start.
//!
//! A log or a serial IMU does not say what made it. What its rest window shows — the white
//! noise — the filter measures there; what a second of rest cannot show — how the biases
//! wander over minutes, how far the scale factors are off — it has to assume, and for a log
//! it assumes a consumer MEMS part (`FilterSettings::for_unknown_imu`). For a fibre-optic,
//! ring-laser or navigation-grade IMU those figures are off by orders of magnitude: the 2 %
//! scale factor covers each 90° turn of a car with 0.9° of tilt σ, which the GPS fixes then
//! pull about (a navigation-grade data set: 0.12° of tilt RMS where its own figures give
//! 0.0064°, README "The Earth's rotation").
//!
//! Such gyros give themselves away by their white noise: an angle random walk below
//! 0.02 °/√h ([`NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ`]), twelve times below the quietest consumer
//! MEMS gyro the filter allows for (0.004 °/s/√Hz = 0.24 °/√h; ICM-42688 0.17 °/√h, and
//! the best tactical MEMS, Honeywell's HG4930, about 0.04 °/√h), while fibre-optic gyros
//! reach 0.003–0.012 °/√h (Leador A15, KVH 1750) and ring lasers less. A rest window can be
//! that quiet for three other reasons, each told apart here before the figures are trusted:
//! - **a low-passed log** (a MEMS part's digital low-pass set below the Nyquist frequency, a
//!   logger's smoothing): its successive samples are correlated. White noise has a lag-one
//!   autocorrelation of 0 ± 1/√n; a window passes at |ρ₁| ≤ [`MAX_LAG_ONE_CORRELATION`] on
//!   every gyro axis, which a first-order low-pass reaches at a cut-off of 0.19 of the sample
//!   rate, where it hides at most 27 % of the density — no filter that passes makes a consumer
//!   gyro twelve times quieter (a strongly negative ρ₁ is no white noise either: an
//!   oscillation, a differentiated signal);
//! - **a quantised log**: a still sensor below the log's resolution repeats one or two
//!   values; the spread must be at least [`MIN_STEPS_PER_SIGMA`] of the smallest change seen
//!   between samples;
//! - **too short a window**: at least [`MIN_SAMPLES`] samples, the autocorrelation then known
//!   to ±0.1.
//!
//! Vibration (a car's idling engine) makes a window louder and coloured: the consumer figures
//! stay, as for every doubt — a wrong "consumer" costs accuracy, a wrong "navigation" would
//! make the filter trust a consumer part's turns a thousand times too much.
//! The autocorrelation is read as 1 − ⟨Δx²⟩ / 2σ² (the successive differences' mean square
//! against the spread, as an Allan variance at τ₀ against the variance), which needs no
//! second pass over the window.

use crate::nav::stillness::Differences;
use nalgebra::Vector3;

/// The gyros' white-noise density below which a log's IMU is taken for navigation grade,
/// rad/s/√Hz: 0.02 °/√h (see the module's docs).
pub const NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ: f64 = 0.02 / 60.0 * std::f64::consts::PI / 180.0;
/// Largest |lag-one autocorrelation| of a white window.
pub const MAX_LAG_ONE_CORRELATION: f64 = 0.3;
/// Smallest spread of a resolved channel, in steps of its smallest change.
pub const MIN_STEPS_PER_SIGMA: f64 = 3.0;
/// Fewest samples a window is judged on.
pub const MIN_SAMPLES: u64 = 100;

/// The class of IMU whose figures the filter assumes for what a rest window cannot show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grade {
    /// A consumer MEMS part (`FilterSettings::for_unknown_imu`).
    Consumer,
    /// A fibre-optic, ring-laser or navigation-grade IMU, at the figures of
    /// [`crate::nav::filter::FilterSettings::with_navigation_grade`].
    Navigation,
}

/// Whose figures the filter takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GradeChoice {
    /// The grade the rest window shows ([`judge`]); a log's default.
    FromRestWindow,
    /// The settings' own figures, whatever the window shows (a board description, figures
    /// the user gave, `--imu-grade`).
    AsConfigured,
}

/// What a rest window showed, for the event log and the tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judgement {
    pub grade: Grade,
    /// The noisiest gyro axis's white-noise density, rad/s/√Hz.
    pub gyro_noise_rad_s_rt_hz: f64,
    /// The gyro axes' lag-one autocorrelation farthest from zero.
    pub gyro_lag_one: f64,
    /// Every gyro axis spread over at least [`MIN_STEPS_PER_SIGMA`] of its smallest change.
    pub gyro_resolved: bool,
    /// The accelerometer axes white and resolved too: their measured density may then go
    /// below the consumer floor.
    pub accel_white: bool,
    pub samples: u64,
}

impl Judgement {
    /// The gyros were quiet enough for the navigation grade, but their window failed a check:
    /// worth telling a user (a filtered or quantised log).
    pub fn quiet_but_doubtful(&self) -> bool {
        self.grade == Grade::Consumer
            && self.gyro_noise_rad_s_rt_hz < NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ
    }
}

/// Per axis: the lag-one autocorrelation 1 − ⟨Δx²⟩ / 2σ² of a channel's successive
/// `differences` and whether the spread σ spans [`MIN_STEPS_PER_SIGMA`] of the smallest
/// change; `variance` is the window's per axis. A constant axis (σ 0) is neither white nor
/// resolved.
fn character(differences: &Differences, variance: &Vector3<f64>) -> ([f64; 3], [bool; 3]) {
    let mut lag_one = [1.0; 3];
    let mut resolved = [false; 3];
    let step = differences
        .smallest_step()
        .unwrap_or(Vector3::repeat(f64::INFINITY));
    let mean_sq = differences.mean_sq();
    for k in 0..3 {
        if differences.count() > 0 && variance[k] > 0.0 {
            lag_one[k] = 1.0 - mean_sq[k] / (2.0 * variance[k]);
            resolved[k] = variance[k].sqrt() >= MIN_STEPS_PER_SIGMA * step[k];
        }
    }
    (lag_one, resolved)
}

/// The grade a rest window shows: `samples` samples every `dt_s`, the per-axis variances and
/// successive differences of the gyros and the accelerometers. None where the window is too
/// short to judge.
pub fn judge(
    samples: u64,
    dt_s: f64,
    gyro_variance: &Vector3<f64>,
    gyro_differences: &Differences,
    accel_variance: &Vector3<f64>,
    accel_differences: &Differences,
) -> Option<Judgement> {
    if samples < MIN_SAMPLES || dt_s.is_nan() || dt_s <= 0.0 {
        return None;
    }
    let (gyro_lag, gyro_resolved) = character(gyro_differences, gyro_variance);
    let (accel_lag, accel_resolved) = character(accel_differences, accel_variance);
    // White noise of density d sampled every dt has σ² = d²/dt (IEEE Std 952, Annex C).
    let gyro_noise = gyro_variance.max().max(0.0).sqrt() * dt_s.sqrt();
    let white = |lag: &[f64; 3]| lag.iter().all(|r| r.abs() <= MAX_LAG_ONE_CORRELATION);
    let gyro_lag_one = gyro_lag
        .iter()
        .copied()
        .fold(0.0, |far: f64, r| if r.abs() > far.abs() { r } else { far });
    let gyro_resolved = gyro_resolved.iter().all(|&r| r);
    let navigation =
        gyro_noise < NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ && white(&gyro_lag) && gyro_resolved;
    Some(Judgement {
        grade: if navigation {
            Grade::Navigation
        } else {
            Grade::Consumer
        },
        gyro_noise_rad_s_rt_hz: gyro_noise,
        gyro_lag_one,
        gyro_resolved,
        accel_white: white(&accel_lag) && accel_resolved.iter().all(|&r| r),
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A window of `n` samples at 200 Hz of white noise of density `density` on every axis,
    /// passed through `shape` (a log's filter or quantiser), judged.
    fn judged(n: usize, density: f64, mut shape: impl FnMut(f64, f64) -> f64) -> Option<Judgement> {
        let dt: f64 = 0.005;
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let noise = Normal::new(0.0, density / dt.sqrt()).unwrap();
        let (mut mean, mut m2) = (Vector3::zeros(), Vector3::zeros());
        let (mut gyro_diff, mut accel_diff) = (Differences::default(), Differences::default());
        let mut previous = [0.0; 3];
        for i in 0..n {
            let x = Vector3::from_fn(|k, _| {
                let y = shape(noise.sample(&mut rng), previous[k]);
                previous[k] = y;
                y
            });
            let d = x - mean;
            mean += d / (i + 1) as f64;
            m2 += d.component_mul(&(x - mean));
            gyro_diff.add(&x);
            // The accelerometers at 1 g with noise of the same shape.
            accel_diff.add(&(x + Vector3::new(0.0, 0.0, 9.8)));
        }
        let var = m2 / (n - 1) as f64;
        judge(n as u64, dt, &var, &gyro_diff, &var, &accel_diff)
    }

    const FOG: f64 = 0.003 / 60.0 * std::f64::consts::PI / 180.0;
    const MEMS: f64 = 0.004 * std::f64::consts::PI / 180.0;

    #[test]
    fn a_quiet_white_window_is_a_navigation_grade_imu_and_a_mems_window_is_not() {
        let fog = judged(200, FOG, |x, _| x).unwrap();
        assert_eq!(fog.grade, Grade::Navigation, "{fog:?}");
        assert!(
            (fog.gyro_noise_rad_s_rt_hz / FOG - 1.0).abs() < 0.25,
            "{fog:?}"
        );
        assert!(fog.gyro_lag_one.abs() < 0.3 && fog.accel_white && fog.gyro_resolved);
        let mems = judged(200, MEMS, |x, _| x).unwrap();
        assert_eq!(mems.grade, Grade::Consumer);
        assert!(!mems.quiet_but_doubtful());
        // Just above the threshold is consumer; just below, navigation.
        let above = judged(2000, NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ * 1.2, |x, _| x).unwrap();
        let below = judged(2000, NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ * 0.8, |x, _| x).unwrap();
        assert_eq!(
            (above.grade, below.grade),
            (Grade::Consumer, Grade::Navigation)
        );
    }

    #[test]
    fn a_low_passed_or_quantised_consumer_window_is_not_taken_for_a_quiet_imu() {
        // A consumer gyro smoothed by a logger with a time constant of 0.8 s (a first-order
        // low-pass at 1/1000 of the 200 Hz rate): its spread falls below a tenth of its
        // density's, under the threshold — and its successive samples are correlated.
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI / 1000.0).exp();
        let smoothed = judged(400, MEMS, |x, y| y + alpha * (x - y)).unwrap();
        assert!(smoothed.gyro_noise_rad_s_rt_hz < NAVIGATION_GYRO_NOISE_RAD_S_RT_HZ);
        assert!(smoothed.gyro_lag_one > 0.9, "{smoothed:?}");
        assert_eq!(smoothed.grade, Grade::Consumer);
        assert!(smoothed.quiet_but_doubtful() && !smoothed.accel_white);
        // The same noise quantised to steps of twice its σ: a still log repeating a few values.
        let lsb = 2.0 * FOG / 0.005f64.sqrt();
        let coarse = judged(400, FOG, |x, _| (x / lsb).round() * lsb).unwrap();
        assert!(!coarse.gyro_resolved, "{coarse:?}");
        assert_eq!(coarse.grade, Grade::Consumer);
        // Noise that flips sign from sample to sample (y = −0.8·y₋₁ + x: a ringing or
        // differentiated signal, as a deterministic jitter can be): ρ₁ = −0.8, no white noise.
        let tone = judged(400, FOG, |x, y| -0.8 * y + 0.6 * x).unwrap();
        assert!(tone.gyro_lag_one < -0.7, "{tone:?}");
        assert_eq!(tone.grade, Grade::Consumer);
        // A constant channel (a log of zeros) is neither white nor resolved.
        let flat = judged(400, FOG, |_, _| 0.0).unwrap();
        assert_eq!(flat.grade, Grade::Consumer);
        assert!(!flat.gyro_resolved && flat.gyro_lag_one == 1.0);
        // Too short a window is not judged at all.
        assert!(judged(99, FOG, |x, _| x).is_none());
    }
}

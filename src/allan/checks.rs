//! What a recording must be for its Allan deviation to mean what the table says: long enough
//! for the τ asked (an error), evenly sampled and at rest (warnings — the curve is still
//! computed, but motion, gaps or a temperature run show up in it as noise the sensor does not
//! have).

use super::AllanSettings;
use super::units::plain;
use crate::series::Series;
use anyhow::{Result, bail};
use nalgebra::Vector3;

/// The octave cluster lengths the recording supports for these settings and `--max-tau`,
/// or an error that says how long a recording they need.
pub fn cluster_sizes(
    s: &Series,
    tau0_s: f64,
    max_tau_s: Option<f64>,
    settings: &AllanSettings,
) -> Result<Vec<usize>> {
    let n = s.len();
    let length_s = n as f64 * tau0_s;
    let clusters = settings.min_clusters;
    let longest_s = (n / clusters) as f64 * tau0_s;
    if let Some(max) = max_tau_s
        && max > longest_s
    {
        bail!(
            "{}: --max-tau {max} s needs at least {} s of data ({clusters} clusters of τ); \
             the recording has {length_s:.1} s ({n} samples), enough for τ up to {} s",
            s.source,
            plain(max * clusters as f64),
            plain(longest_s)
        );
    }
    let max_m = max_tau_s.map(|t| (t / tau0_s).floor() as usize);
    let sizes = super::deviation::octave_sizes(n, clusters, max_m);
    // The fit needs three octaves from the first τ it uses, on every channel.
    let fit_from_s = super::MOTION_CHANNELS
        .iter()
        .map(|&ch| settings.fit_start_s(super::cutoff_of(s, ch), tau0_s))
        .fold(0.0, f64::max);
    let first_m = (fit_from_s / tau0_s * (1.0 - 1e-9)).ceil().max(1.0) as usize;
    let first_m = first_m.next_power_of_two();
    let needed_m = first_m * 4;
    if sizes.last().is_none_or(|&m| m < needed_m) {
        let what = match max_tau_s {
            Some(max) => format!("--max-tau {max} s leaves"),
            None => format!("{length_s:.1} s of data ({n} samples) leave"),
        };
        bail!(
            "{}: {what} fewer than three octaves of τ from {} s to fit (τ up to {} s needs at \
             least {} s of data, {clusters} clusters); an hour at rest shows the bias \
             instability and the rate random walk too",
            s.source,
            plain(first_m as f64 * tau0_s),
            plain(needed_m as f64 * tau0_s),
            plain((needed_m * clusters) as f64 * tau0_s)
        );
    }
    Ok(sizes)
}

/// Rotation between consecutive windows that reads as motion, rad/s (5 °/s: far above any
/// MEMS bias change in a second, far below a hand's turn).
const WINDOW_RATE_STEP_RAD_S: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// Tilt between consecutive windows' specific force that reads as motion (2°).
const WINDOW_TILT_STEP_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// Between the halves: the gyro mean may differ by 1 °/s (a low-cost gyro's bias wanders by a
/// few tenths in an hour, its temperature coefficient makes ~0.5 °/s per °C), the specific
/// force's direction by 1° and its norm by 1 %.
const HALVES_RATE_RAD_S: f64 = 1.0 * std::f64::consts::PI / 180.0;
const HALVES_TILT_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;
const HALVES_NORM_FRACTION: f64 = 0.01;

fn mean(v: &[Vector3<f64>]) -> Vector3<f64> {
    v.iter().sum::<Vector3<f64>>() / v.len().max(1) as f64
}

/// Warnings for a recording that does not look static: the halves' mean rate or specific
/// force differ by more than a resting sensor drifts, or consecutive one-second windows differ
/// by a turn or a tilt.
pub fn static_warnings(s: &Series, rate_hz: f64) -> Vec<String> {
    let mut warnings = Vec::new();
    let n = s.len();
    if n < 4 {
        return warnings;
    }
    let half = n / 2;
    let (w1, w2) = (mean(&s.gyro_rad_s[..half]), mean(&s.gyro_rad_s[half..]));
    let (a1, a2) = (mean(&s.accel_m_s2[..half]), mean(&s.accel_m_s2[half..]));
    let rate_change = w2 - w1;
    let (axis, rate_step) = rate_change
        .iter()
        .enumerate()
        .map(|(k, v)| (k, v.abs()))
        .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best });
    if rate_step > HALVES_RATE_RAD_S {
        warnings.push(format!(
            "the gyro mean rate differs by {:.2} °/s between the halves (w{}): the board turned, \
             or its temperature changed",
            rate_step.to_degrees(),
            ["x", "y", "z"][axis]
        ));
    }
    let tilt = a1.angle(&a2);
    let norm_change = (a2.norm() - a1.norm()).abs() / a1.norm().max(1e-9);
    if tilt > HALVES_TILT_RAD || norm_change > HALVES_NORM_FRACTION {
        warnings.push(format!(
            "the mean specific force differs between the halves by {:.2}° in direction and \
             {:.2} % in size: the board was tilted or moved, or its temperature changed",
            tilt.to_degrees(),
            100.0 * norm_change
        ));
    }
    // One-second windows (at least ten samples each).
    let window = (rate_hz.round() as usize).max(10);
    let windows: Vec<(Vector3<f64>, Vector3<f64>)> = s
        .gyro_rad_s
        .chunks_exact(window)
        .zip(s.accel_m_s2.chunks_exact(window))
        .map(|(w, a)| (mean(w), mean(a)))
        .collect();
    let moved: Vec<usize> = (1..windows.len())
        .filter(|&k| {
            let (w0, a0) = windows[k - 1];
            let (w1, a1) = windows[k];
            (w1 - w0).amax() > WINDOW_RATE_STEP_RAD_S || a0.angle(&a1) > WINDOW_TILT_STEP_RAD
        })
        .collect();
    if let Some(&first) = moved.first() {
        let window_s = window as f64 / rate_hz;
        warnings.push(format!(
            "the board moved: {} of {} consecutive {window_s:.1} s windows differ by more than \
             5 °/s or 2° of tilt, the first at t ≈ {:.1} s",
            moved.len(),
            windows.len() - 1,
            s.t_s[first * window]
        ));
    }
    warnings
}

/// Warnings about the sampling: records lost (the gaps are closed up, as if none were lost)
/// and time stamps whose mean interval is not the nominal rate's.
pub fn sampling_warnings(s: &Series, tau0_s: f64) -> Vec<String> {
    let mut warnings = Vec::new();
    if s.missing_records > 0 {
        warnings.push(format!(
            "{} records are missing (the first gap at t = {:.3} s); the samples are taken as \
             evenly spaced, gaps closed up",
            s.missing_records,
            s.first_gap_t_s.unwrap_or(f64::NAN)
        ));
    }
    if s.len() >= 2 {
        let mean_dt = (s.t_s[s.len() - 1] - s.t_s[0]) / (s.len() - 1) as f64;
        if (mean_dt / tau0_s - 1.0).abs() > 0.01 {
            warnings.push(format!(
                "the time stamps' mean interval is {:.6} s, the nominal rate's {tau0_s:.6} s; τ is \
                 reckoned with the nominal one",
                mean_dt
            ));
        }
    }
    warnings
}

//! Still windows of a recording, found from the data alone: what a multi-position
//! calibration averages (one orientation per window) and what tells a chamber run's board at
//! rest.
//!
//! The recording is cut into chunks of [`CHUNK_S`]; a chunk is still when every motion
//! channel's standard deviation stays within [`STILL_FACTOR`] times that channel's noise,
//! taken as the 20th percentile of its chunks' deviations (the quiet end: at least a fifth of
//! a calibration recording is still). Runs of still chunks become windows, less one chunk at
//! each end (a turn starts and stops smoothly: its first and last half-second look still
//! while gravity's direction is already changing), and only windows of at least
//! [`MIN_WINDOW_S`] count.

use crate::series::Series;
use nalgebra::Vector3;

/// Chunk length, s, and at least this many samples (a slow log's chunks are longer).
pub const CHUNK_S: f64 = 0.5;
pub const MIN_CHUNK_SAMPLES: usize = 30;
/// A still chunk's deviation stays within this multiple of the noise (chosen: the deviation
/// of a chunk of ≥ 30 samples scatters by about 13 % about the noise, so a still chunk stays
/// under it; motion starts at many times it — a turn's rate reaches the ENC03's noise within
/// a tenth of a second).
pub const STILL_FACTOR: f64 = 2.5;
/// The shortest window kept, s.
pub const MIN_WINDOW_S: f64 = 2.0;

/// One still window: its sample range and means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillWindow {
    pub start: usize,
    pub end: usize,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub accel_mean_m_s2: Vector3<f64>,
    pub gyro_mean_rad_s: Vector3<f64>,
    /// NaN without a temperature channel.
    pub temp_mean_c: f64,
    /// Per-sample standard deviation of each accelerometer and gyro in the window.
    pub accel_sd_m_s2: Vector3<f64>,
    pub gyro_sd_rad_s: Vector3<f64>,
}

impl StillWindow {
    pub fn samples(&self) -> usize {
        self.end - self.start
    }
}

/// Mean and standard deviation of six channels over `range`.
fn moments(s: &Series, range: std::ops::Range<usize>) -> ([f64; 6], [f64; 6]) {
    let n = range.len().max(1) as f64;
    let mut mean = [0.0; 6];
    let mut m2 = [0.0; 6];
    // Welford, per channel: chunks of a long recording can sit far from zero (1 g).
    for (k, i) in range.enumerate() {
        let a = s.accel_m_s2[i];
        let w = s.gyro_rad_s[i];
        let v = [a.x, a.y, a.z, w.x, w.y, w.z];
        for c in 0..6 {
            let d = v[c] - mean[c];
            mean[c] += d / (k + 1) as f64;
            m2[c] += d * (v[c] - mean[c]);
        }
    }
    (mean, m2.map(|m| (m / n).sqrt()))
}

/// The still windows of a series, in time order.
pub fn still_windows(s: &Series) -> Vec<StillWindow> {
    let chunk = ((CHUNK_S * s.rate_hz).round() as usize).max(MIN_CHUNK_SAMPLES);
    let chunks = s.len() / chunk;
    if chunks < 4 {
        return Vec::new();
    }
    let sds: Vec<[f64; 6]> = (0..chunks)
        .map(|c| moments(s, c * chunk..(c + 1) * chunk).1)
        .collect();
    let noise: [f64; 6] = std::array::from_fn(|c| {
        let mut v: Vec<f64> = sds.iter().map(|sd| sd[c]).collect();
        v.sort_by(f64::total_cmp);
        // Quantised channels of a quiet sensor can read one tick throughout: a floor of a
        // tenth of a percent of the deviations' spread keeps the threshold above zero.
        v[v.len() / 5].max(1e-12)
    });
    let still: Vec<bool> = sds
        .iter()
        .map(|sd| (0..6).all(|c| sd[c] <= STILL_FACTOR * noise[c]))
        .collect();
    let chunk_s = chunk as f64 / s.rate_hz;
    let min_chunks = (MIN_WINDOW_S / chunk_s).ceil() as usize;
    let mut windows = Vec::new();
    let mut c = 0;
    while c < chunks {
        if !still[c] {
            c += 1;
            continue;
        }
        let first = c;
        while c < chunks && still[c] {
            c += 1;
        }
        // Trim a chunk at each end that borders motion (not the recording's own ends).
        let lo = if first > 0 { first + 1 } else { first };
        let hi = if c < chunks { c - 1 } else { c };
        if hi > lo && hi - lo >= min_chunks {
            let range = lo * chunk..hi * chunk;
            let (mean, sd) = moments(s, range.clone());
            let temps: Vec<f64> = s.temp_c[range.clone()].to_vec();
            windows.push(StillWindow {
                start: range.start,
                end: range.end,
                t_start_s: s.t_s[range.start],
                t_end_s: s.t_s[range.end - 1],
                accel_mean_m_s2: Vector3::new(mean[0], mean[1], mean[2]),
                gyro_mean_rad_s: Vector3::new(mean[3], mean[4], mean[5]),
                temp_mean_c: temps.iter().sum::<f64>() / temps.len() as f64,
                accel_sd_m_s2: Vector3::new(sd[0], sd[1], sd[2]),
                gyro_sd_rad_s: Vector3::new(sd[3], sd[4], sd[5]),
            });
        }
    }
    windows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{LayoutArgs, SeriesArgs};

    pub(crate) fn simulated(scenario: &str, rate_hz: f64, seed: u64) -> Series {
        Series::load(&SeriesArgs {
            file: None,
            layout: LayoutArgs {
                preset: None,
                columns: None,
            },
            scenario: Some(scenario.into()),
            rate: rate_hz,
            duration: None,
            seed,
            board: None,
        })
        .unwrap()
    }

    #[test]
    fn the_multi_position_run_has_one_window_per_orientation() {
        let s = simulated("multipos", 150.0, 2);
        let w = still_windows(&s);
        // 18 holds (the first orientation is the level start: its window begins with the
        // Null's 20 s); the others are 8 s, their windows at least 5 s after trimming.
        assert_eq!(
            w.len(),
            18,
            "{:?}",
            w.iter().map(|w| w.t_start_s).collect::<Vec<_>>()
        );
        assert!(w[0].t_end_s - w[0].t_start_s > 20.0);
        for win in &w[1..] {
            let len = win.t_end_s - win.t_start_s;
            assert!((5.0..=8.1).contains(&len), "{len}");
            // Gravity through uncalibrated sensors: zero offsets of up to 0.1 g per axis.
            let g = win.accel_mean_m_s2.norm();
            assert!((g - 9.81).abs() < 1.8, "{g}");
        }
    }
}

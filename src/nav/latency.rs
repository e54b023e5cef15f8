//! The analog chain's delay, taken out of the navigation's timing (seed §4.2.2, Table 2).
//!
//! Every motion channel of the seed's board passes an active 2nd-order Butterworth low-pass
//! before the converter: 50 Hz for the ADXL210s and ENC03s, 25 Hz for the ENV05. Well below
//! its cut-off such a filter delays a signal by its group delay: the phase of
//! `H(s) = 1 / (1 + √2·s/ω_c + (s/ω_c)²)` is −√2·ω/ω_c for ω ≪ ω_c, so the delay is √2/ω_c —
//! 4.50 ms at 50 Hz, 9.00 ms at 25 Hz (at 5 Hz, 1 % more). Two things follow, and this module
//! handles both:
//! - **the channels disagree on time**: the ENV05's rate is 4.5 ms older than what the other
//!   five channels read in the same record. Circling at 70° turns the board's z axis at up to
//!   44 °/s, so its rate is then up to 0.2 °/s off the rates beside it, a different error on
//!   each axis of a coning motion. [`ChannelAligner`] delays each faster channel to the slowest
//!   (whole samples and an allpass for the fraction, below; advancing the slow channel instead
//!   would have to extrapolate it and amplify its noise);
//! - **every record is that old**: the navigation's solution after a record is where the board
//!   was [`ChannelAligner::latency_s`] earlier — 0.40° of tilt behind a board circling at
//!   44 °/s, 18 cm behind a car at 20 m/s. [`move_forward`] moves each mode's output forward
//!   by the latency (attitude by the corrected rate, velocity and position by the
//!   acceleration), and
//!   the navigation uses a GPS fix that much later on the sample clock, where the records show
//!   the motion of the fix's moment.
//!
//! Only records in the board's own ticks pass through it: an SI log (an imported file, a
//! serial IMU) comes without a description of its filters, and its delay is not known.

use super::solution::Solution;
use crate::board::{BoardSpec, CHANNELS};
use nalgebra::{UnitQuaternion, Vector3};

/// The motion channels: three accelerometers, three gyros (the order of `board::CHANNELS`).
const MOTION: usize = 6;

/// Group delay of a 2nd-order Butterworth low-pass at low frequency, s: √2/ω_c.
pub fn butterworth2_group_delay_s(cutoff_hz: f64) -> f64 {
    std::f64::consts::SQRT_2 / (std::f64::consts::TAU * cutoff_hz)
}

/// Delays each motion channel to the slowest one, so every record's six values describe the
/// same moment: [`ChannelAligner::latency_s`] before the record's time.
///
/// Each delay of D samples is a whole number of samples m and a first-order Thiran allpass
/// for the rest, d = D − m in [0.5, 1.5): `y[n] = a·x[n−m] + x[n−m−1] − a·y[n−1]` with
/// a = (1 − d)/(1 + d), whose group delay is d at low frequency (Thiran 1971; Laakso et al.,
/// "Splitting the unit delay", IEEE SP Magazine 1996). An allpass, unlike an interpolation
/// between samples, leaves the noise's spectrum as it was: the filter's white-noise figures
/// and the rest detector's per-sample thresholds stay true for the delayed channels (a linear
/// interpolation 0.35 of the way between two samples, the seed's 4.5 ms at 300 Hz, takes a
/// quarter off the noise's per-sample σ, and nothing off at a rate where the delay is a whole
/// number of samples).
#[derive(Debug, Clone)]
pub struct ChannelAligner {
    /// Delay added to each motion channel, s (0 for the slowest).
    added_s: [f64; MOTION],
    latency_s: f64,
    /// The last records' six channel values, newest at `next − 1`; a ring whose length is a
    /// power of two (an index is masked, not divided), sized for the longest delay at the
    /// sample interval in force.
    history: Vec<[f64; MOTION]>,
    len: usize,
    next: usize,
    /// The last record's time and the sample interval, s (the last positive step).
    last_t_s: Option<f64>,
    interval_s: Option<f64>,
    /// Each channel's delay at that interval: whole samples and the allpass coefficient
    /// (None: nothing added), recomputed only when the interval changes.
    split: [Option<(usize, f64)>; MOTION],
    split_for_interval_s: f64,
    /// Each allpass's last output.
    allpass_out: [f64; MOTION],
}

impl ChannelAligner {
    /// From the board's filters: each motion channel's group delay (0 for a channel without a
    /// filter).
    pub fn new(board: &BoardSpec) -> Self {
        let delay_s: [f64; MOTION] = std::array::from_fn(|k| {
            board
                .channel(CHANNELS[k])
                .filter_cutoff_hz
                .map_or(0.0, butterworth2_group_delay_s)
        });
        let latency_s = delay_s.iter().copied().fold(0.0, f64::max);
        Self {
            added_s: delay_s.map(|d| latency_s - d),
            latency_s,
            history: vec![[0.0; MOTION]; 4],
            len: 0,
            next: 0,
            last_t_s: None,
            interval_s: None,
            split: [None; MOTION],
            split_for_interval_s: f64::NAN,
            allpass_out: [0.0; MOTION],
        }
    }

    /// How old every aligned record is, s: the slowest channel's group delay.
    pub fn latency_s(&self) -> f64 {
        self.latency_s
    }

    /// Whether a record has passed (a board without filters keeps none).
    pub fn has_aligned(&self) -> bool {
        self.len > 0
    }

    /// The record at `t_s` with its six motion channels (the converter's samples, per
    /// channel), aligned in place to the slowest channel.
    pub fn align(&mut self, t_s: f64, values: &mut [f64; MOTION]) {
        if self.latency_s <= 0.0 {
            return;
        }
        if let Some(last) = self.last_t_s
            && t_s > last
        {
            self.interval_s = Some(t_s - last);
        }
        self.last_t_s = Some(t_s);
        let first = self.len == 0;
        self.push(*values);
        let Some(interval_s) = self.interval_s else {
            // The first record: each allpass starts in the steady state of its value.
            if first {
                self.allpass_out = *values;
            }
            return;
        };
        // A steady rate's intervals differ in their last bits (t − t₀ of times n/f): the split
        // is recomputed only when the interval really changes.
        if (interval_s - self.split_for_interval_s).abs() > 1e-6 * interval_s
            || self.split_for_interval_s.is_nan()
        {
            self.resplit(interval_s);
        }
        let mask = self.history.len() - 1;
        let newest = self.next.wrapping_sub(1);
        let oldest_age = self.len - 1;
        for (k, value) in values.iter_mut().enumerate() {
            let Some((whole, a)) = self.split[k] else {
                continue;
            };
            // Before the first record, the first (the ring holds `whole + 2` records).
            let x0 = self.history[newest.wrapping_sub(whole.min(oldest_age)) & mask][k];
            let x1 = self.history[newest.wrapping_sub((whole + 1).min(oldest_age)) & mask][k];
            let y = a * x0 + x1 - a * self.allpass_out[k];
            self.allpass_out[k] = y;
            *value = y;
        }
    }

    /// Each channel's whole samples and allpass coefficient at `interval_s`, and a ring long
    /// enough for the longest.
    fn resplit(&mut self, interval_s: f64) {
        self.split_for_interval_s = interval_s;
        let mut longest = 0;
        for (k, &added_s) in self.added_s.iter().enumerate() {
            self.split[k] = (added_s > 0.0).then(|| {
                let samples = added_s / interval_s;
                let whole = (samples - 0.5).floor().max(0.0) as usize;
                let d = samples - whole as f64;
                longest = longest.max(whole + 2);
                (whole, (1.0 - d) / (1.0 + d))
            });
        }
        self.reserve(longest);
    }

    fn push(&mut self, values: [f64; MOTION]) {
        let mask = self.history.len() - 1;
        self.history[self.next] = values;
        self.next = (self.next + 1) & mask;
        self.len = (self.len + 1).min(mask + 1);
    }

    /// Room for `records` in the ring (grown once, when a faster rate or a longer delay first
    /// needs it; the records kept stay in order).
    fn reserve(&mut self, records: usize) {
        let n = self.history.len();
        if records <= n {
            return;
        }
        let kept: Vec<[f64; MOTION]> = (0..self.len)
            .rev()
            .map(|age| self.history[(self.next + n - 1 - age) % n])
            .collect();
        self.history = vec![[0.0; MOTION]; records.next_power_of_two()];
        self.len = 0;
        self.next = 0;
        for v in kept {
            self.push(v);
        }
    }
}

/// A mode's solution moved forward by `latency_s` from the moment its records describe to the
/// record's time, in place: the attitude turned by the body rate the mode integrated at that
/// record (bias and scale error off), the velocity and position moved by the world
/// acceleration it integrated (gravity off). Both are the mode's own, computed once for its
/// step: nothing is corrected or rotated twice on a path that runs for every mode at every
/// record. The Euler angles are left to the caller, which computes them once, of the attitude
/// moved (they cost as much as the rest of this together). Nothing for a latency of 0 (a
/// source in SI).
pub fn move_forward(
    solution: &mut Solution,
    rate_body_rad_s: &Vector3<f64>,
    accel_world_m_s2: &Vector3<f64>,
    latency_s: f64,
) {
    if latency_s <= 0.0 {
        return;
    }
    // The turn over a few milliseconds is small (0.08 rad at 2000 °/s over 2.25 ms): the
    // rotation's quaternion by its series to the fourth order, no trigonometry (its error is
    // |θ/2|⁴/24 of that turn's, 2e-7 there).
    let half = rate_body_rad_s * (0.5 * latency_s);
    let h2 = half.norm_squared();
    let turn =
        nalgebra::Quaternion::from_parts(1.0 - h2 / 2.0 + h2 * h2 / 24.0, half * (1.0 - h2 / 6.0));
    solution.world_from_body =
        UnitQuaternion::new_normalize(solution.world_from_body.into_inner() * turn);
    solution.position_world_m +=
        (solution.velocity_world_m_s + 0.5 * accel_world_m_s2 * latency_s) * latency_s;
    solution.velocity_world_m_s += accel_world_m_s2 * latency_s;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::Channel;

    #[test]
    fn the_seed_boards_filters_delay_its_channels_by_4_5_and_9_ms() {
        assert!((butterworth2_group_delay_s(50.0) - 4.5016e-3).abs() < 1e-6);
        assert!((butterworth2_group_delay_s(25.0) - 9.0032e-3).abs() < 1e-6);
        let aligner = ChannelAligner::new(&BoardSpec::seed_board());
        assert!((aligner.latency_s() - butterworth2_group_delay_s(25.0)).abs() < 1e-15);
        // The ENV05 (z rate) is the slowest: nothing added to it, 4.5 ms to the others.
        assert_eq!(aligner.added_s[Channel::Wz.index()], 0.0);
        for k in [0, 1, 2, 3, 4] {
            assert!((aligner.added_s[k] - butterworth2_group_delay_s(50.0)).abs() < 1e-15);
        }
    }

    #[test]
    fn the_discrete_butterworth_delays_a_slow_ramp_by_its_group_delay() {
        // The simulator's filter (the bilinear transform at 2 kHz) against the formula: a ramp
        // comes out parallel to itself, shifted by the group delay.
        for cutoff_hz in [25.0, 50.0, 100.0] {
            let fs = 2000.0;
            let mut f = crate::board::filter::Butterworth2::new(cutoff_hz, fs);
            let mut out = 0.0;
            let n = 4000;
            for k in 0..=n {
                out = f.step(k as f64 / fs);
            }
            let lag_s = n as f64 / fs - out;
            let expected = butterworth2_group_delay_s(cutoff_hz);
            assert!(
                (lag_s - expected).abs() < 0.01 * expected,
                "{cutoff_hz} Hz: {lag_s} s against {expected} s"
            );
        }
    }

    #[test]
    fn aligned_channels_read_the_same_moment() {
        // Each channel reads the same ramp through its own delay; after alignment (and the
        // allpass's start, a few samples) all six read it at the latency.
        let board = BoardSpec::seed_board();
        let mut aligner = ChannelAligner::new(&board);
        let delay_s: [f64; MOTION] = std::array::from_fn(|k| {
            butterworth2_group_delay_s(board.channel(CHANNELS[k]).filter_cutoff_hz.unwrap())
        });
        let rate_hz = 300.0;
        let mut values = [0.0; MOTION];
        for n in 0..100 {
            let t = n as f64 / rate_hz;
            values = delay_s.map(|d| 2.0 * (t - d));
            aligner.align(t, &mut values);
        }
        let t = 99.0 / rate_hz;
        for v in values {
            assert!((v - 2.0 * (t - aligner.latency_s())).abs() < 1e-9, "{v}");
        }
    }

    #[test]
    fn the_delay_keeps_the_noise_white_at_any_rate_and_the_first_record_starts_settled() {
        let board = BoardSpec::seed_board();
        // A constant from the first record on stays that constant (no start-up transient).
        let mut aligner = ChannelAligner::new(&board);
        for n in 0..10 {
            let mut v = [1.5; MOTION];
            aligner.align(n as f64 / 300.0, &mut v);
            assert!(v.iter().all(|x| (x - 1.5).abs() < 1e-12), "{v:?}");
        }
        // White noise through the delay keeps its per-sample variance (an allpass), at a rate
        // where the delay is 1.35 samples and at one where it is 9.
        use rand::{Rng, SeedableRng};
        use rand_pcg::Pcg64Mcg;
        for rate_hz in [300.0, 2000.0] {
            let mut aligner = ChannelAligner::new(&board);
            let mut rng = Pcg64Mcg::seed_from_u64(5);
            let (mut var_in, mut var_out, n) = (0.0, 0.0, 200_000);
            for i in 0..n {
                let x: f64 = rng.random_range(-1.0..1.0);
                let mut v = [x; MOTION];
                aligner.align(i as f64 / rate_hz, &mut v);
                var_in += x * x;
                var_out += v[0] * v[0];
            }
            let ratio = var_out / var_in;
            assert!((ratio - 1.0).abs() < 0.02, "{rate_hz} Hz: {ratio}");
        }
        // Time repeated or going back divides by nothing: the last interval holds.
        let mut aligner = ChannelAligner::new(&board);
        for t in [0.0, 0.01, 0.01, 0.005, 0.02] {
            let mut v = [t; MOTION];
            aligner.align(t, &mut v);
            assert!(v.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn a_solution_is_predicted_along_its_rate_and_acceleration() {
        let solution = Solution {
            velocity_world_m_s: Vector3::new(10.0, 0.0, 0.0),
            ..Solution::default()
        };
        // 1 m/s² forward, 1 rad/s of yaw, as a mode integrated them.
        let (rate, accel) = (Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.0, 0.0));
        let mut p = solution;
        move_forward(&mut p, &rate, &accel, 0.01);
        let angles = crate::attitude::EulerAngles::from_quaternion(&p.world_from_body);
        assert!((angles.heading_rad.abs() - 0.01).abs() < 1e-12);
        assert!((p.velocity_world_m_s - Vector3::new(10.01, 0.0, 0.0)).norm() < 1e-12);
        assert!((p.position_world_m - Vector3::new(0.10005, 0.0, 0.0)).norm() < 1e-12);
        let mut unmoved = solution;
        move_forward(&mut unmoved, &rate, &accel, 0.0);
        assert_eq!(unmoved, solution);
    }
}

//! Stance detection for a foot-mounted IMU: is the foot flat on the ground? The SHOE detector
//! (stance hypothesis optimal detector) of Skog, Händel, Nilsson & Rantakokko, "Zero-velocity
//! detection — an algorithm evaluation", IEEE Trans. Biomed. Eng. 57(11), 2010, eq. (13): per
//! sample, the specific force's distance from gravity along the window's mean direction and
//! the angular rate, each against its allowance,
//!
//! `t_k = |f_k − g·f̄/|f̄||² / A² + |ω_k|² / Ω²`,
//!
//! where SHOE takes the mean of `t_k` over a window of W samples and compares it with γ.
//!
//! Two choices differ from the paper, both for a causal filter:
//! - The window's *largest* `t_k`, not its mean, must stay at or below 1. The mean over a
//!   trailing window lags: it still says "stance" for half a window after the foot lifts,
//!   when it is already moving at centimetres per second. With the maximum the stance ends at
//!   the first moving sample; it begins a window late, which costs a few samples of a stance
//!   hundreds of milliseconds long.
//! - The thresholds are written as allowances in physical units, A and Ω, instead of noise σs
//!   and a γ: A = σ_a·√γ, Ω = σ_ω·√γ with the published settings of the OpenShoe project
//!   (Nilsson et al., "Foot-mounted INS for everybody — an open-source embedded
//!   implementation", IEEE/ION PLANS 2012: σ_a = 0.01 m/s², σ_ω = 0.1 °/s, γ = 3·10⁴, W = 3 at
//!   100 Hz), i.e. A = 1.7 m/s² and Ω = 0.30 rad/s (17 °/s) over 30 ms. They are far above any
//!   IMU's noise (the ICM-42688's: 0.007 m/s², 0.03 °/s per sample at 100 Hz bandwidth): what
//!   they allow for is the foot's own motion while it is flat — rolling over, the shoe's sole
//!   giving — and they are the same for every data set (no per-file tuning).

use crate::consts::STANDARD_GRAVITY_M_S2;
use nalgebra::Vector3;
use std::collections::VecDeque;

/// Thresholds of the stance detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceSettings {
    /// Allowance A for the specific force's distance from gravity, m/s².
    pub accel_m_s2: f64,
    /// Allowance Ω for the angular rate, rad/s.
    pub rate_rad_s: f64,
    /// The window every sample of which must be still, s.
    pub window_s: f64,
}

impl Default for StanceSettings {
    fn default() -> Self {
        // See the module doc: OpenShoe's σ·√γ, and its 3 samples at 100 Hz.
        let sqrt_gamma = 3e4f64.sqrt();
        Self {
            accel_m_s2: 0.01 * sqrt_gamma,
            rate_rad_s: 0.1f64.to_radians() * sqrt_gamma,
            window_s: 0.03,
        }
    }
}

/// The detector's state: the last window of samples.
#[derive(Debug, Clone)]
pub struct StanceDetector {
    settings: StanceSettings,
    /// (time, specific force, rate) of the samples within the window.
    window: VecDeque<(f64, Vector3<f64>, Vector3<f64>)>,
    force_sum: Vector3<f64>,
}

impl StanceDetector {
    pub fn new(settings: StanceSettings) -> Self {
        Self {
            settings,
            window: VecDeque::new(),
            force_sum: Vector3::zeros(),
        }
    }

    /// One sample: the specific force and the angular rate (body frame, biases removed).
    /// Returns whether the foot is in stance now.
    pub fn update(
        &mut self,
        t_s: f64,
        force_m_s2: &Vector3<f64>,
        rate_rad_s: &Vector3<f64>,
    ) -> bool {
        self.window.push_back((t_s, *force_m_s2, *rate_rad_s));
        self.force_sum += force_m_s2;
        // Keep the samples of the last window_s (and one more: the window spans intervals).
        while self
            .window
            .get(1)
            .is_some_and(|&(t1, _, _)| t_s - t1 >= self.settings.window_s)
        {
            if let Some((_, f, _)) = self.window.pop_front() {
                self.force_sum -= f;
            }
        }
        let full = self
            .window
            .front()
            .is_some_and(|&(t0, _, _)| t_s - t0 >= self.settings.window_s);
        if !full {
            return false;
        }
        let mean = self.force_sum / self.window.len() as f64;
        let Some(down) = mean.try_normalize(1e-9) else {
            return false;
        };
        let gravity = down * STANDARD_GRAVITY_M_S2;
        let (a2, w2) = (
            self.settings.accel_m_s2.powi(2),
            self.settings.rate_rad_s.powi(2),
        );
        self.window
            .iter()
            .all(|(_, f, w)| (f - gravity).norm_squared() / a2 + w.norm_squared() / w2 <= 1.0)
    }

    pub fn reset(&mut self) {
        self.window.clear();
        self.force_sum = Vector3::zeros();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::sim::kinematics_at;
    use crate::source::sim::scenario::{Motion, Scenario, Segment};

    /// A scenario of `strides` strides at one pace, and the true stance intervals.
    fn strides(stride_m: f64, period_s: f64, stance_fraction: f64) -> Scenario {
        let hold = |label: &str, d: f64| Segment {
            label: label.into(),
            duration_s: d,
            motion: Motion::Hold,
            commands: vec![],
        };
        Scenario::new(
            "steps".into(),
            String::new(),
            vec![
                hold("still", 1.0),
                Segment {
                    label: "strides".into(),
                    duration_s: 10.0 * period_s,
                    motion: Motion::Foot {
                        strides: 10,
                        stride_m,
                        turn_deg: 0.0,
                        stance_fraction,
                        lift_m: 0.15,
                        pitch_deg: 30.0,
                    },
                    commands: vec![],
                },
                hold("still", 1.0),
            ],
        )
    }

    /// Runs the detector over a scenario at 300 Hz; returns (each stride's detected stance
    /// time, s; the largest true speed while the detector said stance, m/s).
    fn detect(s: &Scenario, period_s: f64) -> (Vec<f64>, f64) {
        let mut d = StanceDetector::new(StanceSettings::default());
        let dt = 1.0 / 300.0;
        let mut per_stride = vec![0.0; 10];
        let mut worst_speed: f64 = 0.0;
        let n = (s.duration_s() / dt) as usize;
        for k in 0..n {
            let t = k as f64 * dt;
            let kin = kinematics_at(s, t, 25.0);
            if d.update(t, &kin.specific_force_body_m_s2, &kin.body_rate_rad_s) {
                worst_speed = worst_speed.max(kin.truth.velocity_world_m_s.norm());
                let stride = ((t - 1.0) / period_s).floor();
                if (0.0..10.0).contains(&stride) {
                    per_stride[stride as usize] += dt;
                }
            }
        }
        (per_stride, worst_speed)
    }

    #[test]
    fn every_footfall_is_found_at_walking_and_running_pace() {
        // A walk (1.4 m strides, 1.1 s, the foot flat 40 %: 0.44 s) and a run (2.2 m, 0.75 s,
        // 30 %: 0.225 s).
        for (stride_m, period_s, stance) in [(1.4, 1.1, 0.4), (2.2, 0.75, 0.3)] {
            let s = strides(stride_m, period_s, stance);
            let (per_stride, worst_speed) = detect(&s, period_s);
            let flat_s = stance * period_s;
            for (k, &found) in per_stride.iter().enumerate() {
                // Every stance found, and most of it: a window late at its start, and the
                // swing's first and last milliseconds are as still as the stance.
                assert!(
                    found > 0.7 * flat_s && found < flat_s + 0.1 * period_s,
                    "pace {period_s} s, stride {k}: stance {found:.3} s of {flat_s:.3} s"
                );
            }
            // What the detector calls stance is still to a few mm/s: the zero-velocity
            // update's 1 cm/s.
            assert!(worst_speed < 0.01, "{worst_speed} m/s in 'stance'");
        }
    }

    #[test]
    fn a_swing_is_never_stance_and_a_still_foot_is_at_once() {
        let mut d = StanceDetector::new(StanceSettings::default());
        let g = Vector3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2);
        // Still: stance once the window has filled (30 ms at 300 Hz: 10 samples).
        let first = (0..30).position(|k| d.update(k as f64 / 300.0, &g, &Vector3::zeros()));
        assert_eq!(first, Some(9));
        // A foot turning at 20 °/s is not in stance, even without acceleration.
        assert!(!d.update(0.1, &g, &Vector3::new(20f64.to_radians(), 0.0, 0.0)));
        // Nor one pushed up at 2 m/s² without turning (heel strike's deceleration), for a
        // whole window after it. (A steady horizontal push reads as a tilt, as in SHOE: the
        // window's mean direction is taken for the vertical.)
        d.reset();
        let pushed = g + Vector3::new(0.0, 0.0, 2.0);
        assert!((0..30).all(|k| !d.update(k as f64 / 300.0, &pushed, &Vector3::zeros())));
    }
}

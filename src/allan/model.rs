//! Analytic Allan variances of the noise processes the simulator adds (IEEE Std 952-1997
//! Annex C; El-Sheimy, Hou & Niu 2008, Table 1), and of a board part's whole model: what an
//! `allan` run on the simulated board should find, and what `--write-board` fits the measured
//! curve with.
//!
//! A part's model ([`PartModel`]) is the sum of
//! - white noise: N²/τ, with N the IEEE density, N = D/√2 for the board's `noise_density` D
//!   (see [`ieee_white_density`]), times the aliasing of the anti-alias filter
//!   ([`alias_factor`]: 1.127 at 100 Hz for the 50 Hz channels, 1.0005 at 500 Hz);
//! - the quantisation of the converter: white at the sample rate, LSB²/12 per sample, so
//!   (LSB²/12)·τ0/τ;
//! - the bias wander, Gauss–Markov terms of variance q² and correlation time T each:
//!   (q²T²/τ²)(2τ/T − 3 + 4e^(−τ/T) − e^(−2τ/T));
//! - the rate random walk K: K²τ/3.
//!
//! The channel's 2nd-order Butterworth filter also takes the white noise above its cut-off
//! away: the curve falls below N²/τ at τ near 1/f_c ([`filter_white_factor`]: −17 % in
//! variance at τ = 1/f_c, −3.4 % at 5/f_c). Left out: the temperature's effects on the
//! biases, slow next to a minute, and the quantisation's departure from LSB²/12 when the noise
//! is barely a tick (the ENC03's is 1.2 ticks rms). Compare at τ ≥ 5/f_c (0.1 s for the seed's
//! 50 Hz channels, 0.2 s for the ENV05's 25 Hz).

use crate::board::{BoardDescription, Channel};
use crate::source::sim::errors::{MAX_BIAS_TERMS, flicker_terms};

/// The IEEE white-noise coefficient N (AVAR = N²/τ, the two-sided density: N² = σ²·τ0 for
/// samples of standard deviation σ) of a datasheet's noise density D. A datasheet's density is
/// one-sided — the rms in a bandwidth B is D·√B, and the simulator draws σ = D·√(f_s/2) — so
/// N = D/√2. (Analog Devices' datasheets bear this out: the ADIS16470's 0.008 °/s/√Hz and
/// 0.34 °/√h are 60·D/√2.)
pub fn ieee_white_density(datasheet_density: f64) -> f64 {
    datasheet_density / std::f64::consts::SQRT_2
}

/// The datasheet (one-sided) density of an IEEE white-noise coefficient N: √2·N.
pub fn datasheet_density(ieee_n: f64) -> f64 {
    ieee_n * std::f64::consts::SQRT_2
}

/// How much the density of filtered white noise near 0 Hz grows when it is sampled at
/// `rate_hz`: the filter's response at every multiple of the rate folds onto 0 Hz, so the
/// sampled noise's low-frequency density is the sensor's times Σ_k |H(k·f_s)|² (k = 0, ±1,
/// …), |H(f)|² = 1/(1 + (f/f_c)⁴) for the board's 2nd-order Butterworth. No filter: 1 (the
/// sensor's own bandwidth is then not known; nothing is added).
pub fn alias_factor(cutoff_hz: Option<f64>, rate_hz: f64) -> f64 {
    let Some(fc) = cutoff_hz.filter(|f| *f > 0.0) else {
        return 1.0;
    };
    let mut sum = 1.0;
    for k in 1..100_000 {
        let term = 2.0 / (1.0 + (k as f64 * rate_hz / fc).powi(4));
        sum += term;
        if term < 1e-12 {
            break;
        }
    }
    sum
}

/// What the channel's 2nd-order Butterworth low-pass (cut-off `cutoff_hz`) leaves of white
/// noise's Allan variance at `tau_s`: 4∫|H(v/τ)|² sin⁴(πv)/(πv)² dv, whose expansion in
/// u = τ·f_c is 1 − 3/(4√2·π·u) (the kernel's mean over the band the filter removes). Against
/// the integral evaluated numerically: within 2·10⁻⁴ from u = 2 (0.9156 there), 0.2 % at
/// u = 1. No filter: 1.
pub fn filter_white_factor(cutoff_hz: Option<f64>, tau_s: f64) -> f64 {
    match cutoff_hz.filter(|f| *f > 0.0) {
        Some(fc) => (1.0 - FILTER_WHITE_LOSS / (tau_s * fc)).max(0.0),
        None => 1.0,
    }
}

/// 3/(4√2·π): the filter's loss of white-noise Allan variance per 1/(τ·f_c).
const FILTER_WHITE_LOSS: f64 = 0.168_809_486_7;

/// AVAR of white noise of IEEE density `n` (unit/√Hz).
pub fn white_avar(n: f64, tau_s: f64) -> f64 {
    n * n / tau_s
}

/// AVAR of a flicker floor: (2 ln 2/π)·B² (IEEE 952: the deviation's flat part is 0.664 B).
pub fn flicker_avar(b: f64) -> f64 {
    FLICKER_FACTOR * b * b
}

/// 2 ln 2 / π: AVAR of flicker noise per B².
pub const FLICKER_FACTOR: f64 = 2.0 * std::f64::consts::LN_2 / std::f64::consts::PI;

/// AVAR of a rate random walk `k` (unit/√s): K²τ/3.
pub fn random_walk_avar(k: f64, tau_s: f64) -> f64 {
    k * k * tau_s / 3.0
}

/// AVAR of quantisation with step `lsb`, white at the sample interval `tau0_s`.
pub fn quantisation_avar(lsb: f64, tau0_s: f64, tau_s: f64) -> f64 {
    lsb * lsb / 12.0 * tau0_s / tau_s
}

/// AVAR of a first-order Gauss–Markov process of stationary standard deviation `q` and
/// correlation time `t_s`.
pub fn gauss_markov_avar(q: f64, t_s: f64, tau_s: f64) -> f64 {
    let x = tau_s / t_s;
    // The bracket 2x − 3 + 4e^(−x) − e^(−2x) cancels to (2/3)x³ for small x: below x = 0.1 its
    // Taylor series, whose k-th term is (4 − 2^k)(−x)^k/k! (k ≥ 3), keeps the digits.
    let bracket = if x < 0.1 {
        let mut term_x = x * x; // x^(k−1)
        let mut factorial = 2.0; // (k−1)!
        let mut sum = 0.0;
        for k in 3..=16 {
            term_x *= -x;
            factorial *= k as f64;
            sum += (4.0 - 2f64.powi(k)) * term_x / factorial;
        }
        sum
    } else {
        2.0 * x - 3.0 + 4.0 * (-x).exp() - (-2.0 * x).exp()
    };
    q * q * bracket / (x * x)
}

/// The noise model of one channel of a board, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartModel {
    /// IEEE white-noise density N, SI unit/√Hz, at the sensor.
    pub white_n: f64,
    /// The aliasing of the channel's filter at the sample rate ([`alias_factor`]).
    pub alias: f64,
    /// The channel's anti-alias filter cut-off, Hz ([`filter_white_factor`]).
    pub cutoff_hz: Option<f64>,
    /// The bias wander's Gauss–Markov terms (σ, correlation time s); σ = 0 past the last.
    pub wander: [(f64, f64); MAX_BIAS_TERMS],
    /// Rate random walk, SI unit/√s.
    pub random_walk_k: f64,
    /// Converter step, SI unit (0 for a source without ticks).
    pub lsb: f64,
}

impl PartModel {
    /// The model of the part on `ch` as the simulator runs it, sampled at `rate_hz`.
    pub fn of(board: &BoardDescription, ch: Channel, rate_hz: f64) -> Self {
        let part = board.part_errors(ch);
        Self {
            white_n: ieee_white_density(part.noise_density_si_per_sqrt_hz),
            alias: alias_factor(board.spec.channel(ch).filter_cutoff_hz, rate_hz),
            cutoff_hz: board.spec.channel(ch).filter_cutoff_hz,
            wander: flicker_terms(part.bias_instability_si, part.bias_correlation_s),
            random_walk_k: part.rate_random_walk_si_per_sqrt_s,
            lsb: board.spec.si_per_tick(ch),
        }
    }

    /// AVAR at `tau_s` for samples every `tau0_s`.
    pub fn avar(&self, tau0_s: f64, tau_s: f64) -> f64 {
        self.alias * filter_white_factor(self.cutoff_hz, tau_s) * white_avar(self.white_n, tau_s)
            + quantisation_avar(self.lsb, tau0_s, tau_s)
            + wander_avar(&self.wander, tau_s)
            + random_walk_avar(self.random_walk_k, tau_s)
    }
}

/// AVAR of a sum of independent Gauss–Markov terms.
pub fn wander_avar(terms: &[(f64, f64)], tau_s: f64) -> f64 {
    terms
        .iter()
        .filter(|(q, _)| *q > 0.0)
        .map(|&(q, t)| gauss_markov_avar(q, t, tau_s))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_has_its_limits() {
        let (q, t) = (2.0, 10.0);
        // τ ≪ T: a random walk of rate, AVAR ≈ (2/3) q² τ/T.
        for tau in [1e-6, 1e-3, 0.05, 0.5] {
            let a = gauss_markov_avar(q, t, tau);
            let limit = 2.0 / 3.0 * q * q * tau / t;
            assert!(
                (a / limit - 1.0).abs() < 0.8 * tau / t + 1e-12,
                "{tau}: {a} {limit}"
            );
        }
        // τ ≫ T: white, AVAR → 2 q² T/τ.
        let tau = 1e5;
        assert!((gauss_markov_avar(q, t, tau) / (2.0 * q * q * t / tau) - 1.0).abs() < 2e-4);
        // The series and the closed form meet at x = 0.1.
        let below = gauss_markov_avar(q, t, 0.999_999_99);
        let above = gauss_markov_avar(q, t, 1.000_000_01);
        assert!((below / above - 1.0).abs() < 1e-7, "{below} {above}");
        // The peak of the deviation: 0.617 q at τ ≈ 1.89 T.
        let peak = (1..4000)
            .map(|i| gauss_markov_avar(q, t, i as f64 * 0.01).sqrt())
            .fold(0.0, f64::max);
        assert!((peak / q - 0.6174).abs() < 1e-3, "{}", peak / q);
    }

    #[test]
    fn the_seed_boards_wander_is_flat_at_0_39_sigma() {
        // assets/board.toml: "Allan deviation flat at ≈ 0.39 σ from 1 s to 1000 s".
        let terms = flicker_terms(1.0, (1.0, 1000.0));
        for tau in [3.0, 10.0, 30.0, 100.0, 300.0] {
            let adev = wander_avar(&terms, tau).sqrt();
            assert!((adev - 0.39).abs() < 0.06, "τ {tau}: {adev}");
        }
    }

    #[test]
    fn aliasing_folds_the_filters_response_at_the_sample_rate() {
        // 50 Hz at 100 Hz: 1 + 2(1/17 + 1/257 + 1/1297 + …).
        assert!((alias_factor(Some(50.0), 100.0) - 1.12791).abs() < 1e-5);
        assert!((alias_factor(Some(50.0), 500.0) - 1.0).abs() < 3e-4);
        assert_eq!(alias_factor(None, 100.0), 1.0);
    }

    #[test]
    fn the_filter_takes_what_the_integral_says() {
        // 4∫ sin⁴(πv)/(πv)² / (1 + (v/u)⁴) dv by the midpoint rule, against the expansion.
        let integral = |u: f64| {
            let (dv, end) = (1e-4, 400.0 * u.max(1.0));
            (0..(end / dv) as usize)
                .map(|i| {
                    let v = (i as f64 + 0.5) * dv;
                    let x = std::f64::consts::PI * v;
                    4.0 * x.sin().powi(4) / (x * x) / (1.0 + (v / u).powi(4)) * dv
                })
                .sum::<f64>()
        };
        for u in [2.0, 5.0, 20.0] {
            let h = filter_white_factor(Some(u), 1.0);
            assert!(
                (h - integral(u)).abs() < 3e-4,
                "u {u}: {h} vs {}",
                integral(u)
            );
        }
        assert_eq!(filter_white_factor(None, 0.01), 1.0);
    }

    #[test]
    fn a_datasheet_density_is_root_two_times_ieee_n() {
        let d = 0.03;
        assert!((datasheet_density(ieee_white_density(d)) - d).abs() < 1e-15);
        assert!((ieee_white_density(2.0) - 2f64.sqrt()).abs() < 1e-15);
    }
}

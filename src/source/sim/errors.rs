//! The error model of the simulated board: what makes a reading differ from the truth.
//!
//! The error sources of the seed's §7.3, per sensor, each switchable on its own
//! ([`ErrorSwitches`]): a sensitivity error, a zero offset at switch-on, white noise, the
//! sensor's output range (the ENV05 saturates at ±80 °/s), temperature drift (linear, the
//! ENV05's fitted cubic of §6.5, the ENC03's dT/dt part), nonlinearity, misalignment — all drawn
//! once per board unit from the seed's random seed — and two processes that wander during a run:
//!
//! - **Bias instability** ([`BiasWander`]): the seed's *limited resolution* (§7.3.1). A still
//!   board's zero is only stable to about the sensor's resolution: a rate below it is not told
//!   apart from the zero, so after Null a residual of up to ±half the resolution remains and the
//!   angle error grows about linearly (3°/min for the ENV05's 0.05 °/s). The physical process
//!   behind such a floor is the flicker (1/f) bias noise of MEMS sensors, whose Allan deviation
//!   is flat over decades of averaging time (the "in-run bias stability", IEEE Std 952). It is
//!   approximated, as usual, by a sum of first-order Gauss–Markov processes with correlation
//!   times one decade apart and equal variance (1/f has equal power per decade). Because it
//!   changes on every time scale, the mean over the Null (18 s) differs from the bias during the
//!   following minute by about the same amount whatever the lengths: a near-constant residual
//!   rate, the seed's linear growth (30 s → 60 s roughly doubles). A single Gauss–Markov term
//!   with a correlation time far longer than the test would not do this: it hardly changes
//!   between Null and test, and what it does change grows like a random walk.
//! - **Rate random walk**: a random walk of the bias, the slow end of the Allan deviation.
//!
//! Noise figures are densities of white noise at the sensor output. The simulator adds it at
//! its internal rate, in front of the channel's Butterworth filter (see `analog`), so the noise
//! the converter sees is shaped by the filter as on the real board: its rms is the density over
//! the filter's equivalent noise bandwidth, 1.11 · f_c.

use crate::board::description::{PartKind, TempCubic};
use crate::board::{
    ACCEL_CHANNELS, BoardDescription, CHANNEL_COUNT, CHANNELS, Channel, GYRO_CHANNELS,
};
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// The sensitive axis of a motion channel: its nominal body axis tilted by two small angles,
/// each drawn from ± the die-to-package plus ± the package-to-board misalignment. The
/// temperature channel has no axis (zero vector).
fn sensitive_axis<R: Rng>(
    ch: Channel,
    die_rad: f64,
    board_rad: f64,
    on: bool,
    rng: &mut R,
) -> Vector3<f64> {
    let nominal = match ch {
        Channel::Ax | Channel::Wx => Vector3::x(),
        Channel::Ay | Channel::Wy => Vector3::y(),
        Channel::Az | Channel::Wz => Vector3::z(),
        Channel::Temp => return Vector3::zeros(),
    };
    let mut tilt = |_| {
        die_rad * (2.0 * rng.random::<f64>() - 1.0) + board_rad * (2.0 * rng.random::<f64>() - 1.0)
    };
    let (a, b) = (tilt(0), tilt(1));
    if !on {
        return nominal;
    }
    // The two axes perpendicular to the nominal one, in cyclic order.
    let u = Vector3::new(nominal.z, nominal.x, nominal.y);
    let w = nominal.cross(&u);
    (nominal + u * a.tan() + w * b.tan()).normalize()
}

/// The temperature the zero offsets refer to, °C.
pub const TEMP_REFERENCE_C: f64 = 25.0;

/// Which error sources are active; each can be switched off alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ErrorSwitches {
    pub noise: bool,
    pub zero_offset: bool,
    pub sensitivity: bool,
    pub saturation: bool,
    /// Bias drift with the sensor's temperature and with the rate of its change.
    pub temperature: bool,
    /// Deviation from a straight-line response.
    pub nonlinearity: bool,
    /// Sensitive axes tilted from the board's (die to package, package to board).
    pub misalignment: bool,
    /// The bias wander that limits the resolution (flicker, a sum of Gauss–Markov terms), of
    /// the accelerometers and of the gyros (apart, so the error budget can tell whose wander
    /// makes which drift).
    pub accel_bias_instability: bool,
    pub gyro_bias_instability: bool,
    /// The rate random walk of the bias.
    pub random_walk: bool,
    /// The Earth's rotation at the simulator's site (`sim::gps::SIM_ORIGIN`, 47.4° N): the
    /// gyros read the 15 °/h the Earth turns the board by, and the accelerometers the
    /// Coriolis force of its velocity over the ground. Not an error of the sensors but of a
    /// navigation that ignores it (the seed's levelling does, SEED.md §6.1); here with the
    /// sources of what a reading holds beyond the scenario's motion, so that "every source
    /// off" is still the ideal board on a non-rotating Earth.
    pub earth_rotation: bool,
}

impl ErrorSwitches {
    /// The same with every part's bias instability off.
    pub fn without_bias_instability(self) -> Self {
        Self {
            accel_bias_instability: false,
            gyro_bias_instability: false,
            ..self
        }
    }

    /// The same without anything that wanders during a run (bias instability, rate random
    /// walk): the true biases are then the zero offsets and the temperature effect alone.
    pub fn without_wander(self) -> Self {
        Self {
            random_walk: false,
            ..self.without_bias_instability()
        }
    }

    /// Whether the bias instability of a part of this kind is on (a temperature sensor has
    /// none to switch).
    pub fn bias_instability_of(&self, kind: PartKind) -> bool {
        match kind {
            PartKind::Accelerometer => self.accel_bias_instability,
            PartKind::Gyro => self.gyro_bias_instability,
            PartKind::Temperature => true,
        }
    }

    /// Every source off: the ideal sensors (the converter still quantises).
    pub fn none() -> Self {
        Self {
            noise: false,
            zero_offset: false,
            sensitivity: false,
            saturation: false,
            temperature: false,
            nonlinearity: false,
            misalignment: false,
            accel_bias_instability: false,
            gyro_bias_instability: false,
            random_walk: false,
            earth_rotation: false,
        }
    }
}

impl Default for ErrorSwitches {
    fn default() -> Self {
        Self {
            noise: true,
            zero_offset: true,
            sensitivity: true,
            saturation: true,
            temperature: true,
            nonlinearity: true,
            misalignment: true,
            accel_bias_instability: true,
            gyro_bias_instability: true,
            random_walk: true,
            earth_rotation: true,
        }
    }
}

/// The errors of one channel of one board unit, fixed at switch-on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChannelErrors {
    pub sensitivity_error: f64,
    pub zero_offset_si: f64,
    /// White noise density at the sensor output, SI unit per √Hz.
    pub noise_density_si_per_sqrt_hz: f64,
    /// Output saturates beyond ± this.
    pub saturation_si: Option<f64>,
    /// Bias per °C from 25 °C, and per °C/s of the board's temperature change.
    pub temp_coefficient_si_per_c: f64,
    pub temp_rate_coefficient_si_per_c_s: f64,
    /// Lag of the sensor's own temperature behind the board's, s.
    pub thermal_lag_s: f64,
    /// Largest deviation from linear (fraction of full scale) and the full scale, SI unit.
    pub nonlinearity: f64,
    pub full_scale_si: Option<f64>,
    /// The sensitive axis in the body frame (unit vector; the nominal axis when aligned).
    pub axis_body: Vector3<f64>,
    /// The seed's zero-output polynomial (ENV05) and the channel's SI value of one tick.
    pub temp_cubic: Option<(TempCubic, f64)>,
    /// The bias wander's Gauss–Markov terms: (σ, correlation time s); σ = 0 past the last.
    pub bias_terms: [(f64, f64); MAX_BIAS_TERMS],
    /// Rate random walk, SI unit per √s.
    pub rate_random_walk_si_per_sqrt_s: f64,
    /// How many normal draws one wander step takes: one per Gauss–Markov term the part has,
    /// plus one if it has a random walk — fixed by the part, not by the switches, so switching
    /// one process off leaves the other's realisation unchanged.
    pub wander_draws: (usize, bool),
}

/// At most this many Gauss–Markov terms make up a bias wander (one per decade).
pub const MAX_BIAS_TERMS: usize = 8;

/// Split a bias instability of stationary σ over the band of correlation times
/// `[shortest, longest]`: one Gauss–Markov term per decade, log-evenly spaced, of equal
/// variance (the flicker approximation); a single term when the band is one value.
pub fn flicker_terms(sigma: f64, band_s: (f64, f64)) -> [(f64, f64); MAX_BIAS_TERMS] {
    let mut terms = [(0.0, 1.0); MAX_BIAS_TERMS];
    let n = flicker_term_count(band_s);
    if sigma <= 0.0 {
        return terms;
    }
    let (lo, hi) = band_s;
    let each = sigma / (n as f64).sqrt();
    for (k, term) in terms.iter_mut().take(n).enumerate() {
        let tau = if n == 1 {
            lo
        } else {
            lo * (hi / lo).powf(k as f64 / (n - 1) as f64)
        };
        *term = (each, tau);
    }
    terms
}

/// Gauss–Markov terms for a band of correlation times: one per decade, at least one.
fn flicker_term_count((lo, hi): (f64, f64)) -> usize {
    (((hi / lo).log10().round() as usize) + 1).clamp(1, MAX_BIAS_TERMS)
}

/// The wandering part of one channel's bias: the Gauss–Markov terms of its bias instability
/// and its rate random walk, advanced at a fixed step with the exact discretisation (any
/// step: `x ← a·x + σ·√(1 − a²)·n`, `a = e^(−dt/τ)`; the walk adds `K·√dt·n`), the
/// coefficients computed once.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BiasWander {
    terms: [f64; MAX_BIAS_TERMS],
    /// Per term: (a, σ·√(1 − a²)).
    coefficients: [(f64, f64); MAX_BIAS_TERMS],
    draws: usize,
    walk: f64,
    /// K·√dt, if the part has a walk.
    walk_step: Option<f64>,
}

impl BiasWander {
    /// A wander stepped every `dt_s`, in its stationary state: the board has been on long
    /// before acquisition, so each term is drawn from its stationary distribution; the random
    /// walk starts at zero (its level at the start merges with the zero offset, which Null
    /// removes).
    pub fn stationary<R: Rng>(e: &ChannelErrors, dt_s: f64, rng: &mut R) -> Self {
        let (draws, walk) = e.wander_draws;
        let mut w = Self {
            draws,
            walk_step: walk.then(|| e.rate_random_walk_si_per_sqrt_s * dt_s.sqrt()),
            ..Self::default()
        };
        for k in 0..draws {
            let (sigma, tau) = e.bias_terms[k];
            let a = (-dt_s / tau).exp();
            w.coefficients[k] = (a, sigma * (1.0 - a * a).sqrt());
            w.terms[k] = sigma * standard_normal(rng);
        }
        w
    }

    /// The current wander, SI unit.
    pub fn value(&self) -> f64 {
        self.terms.iter().sum::<f64>() + self.walk
    }

    /// Advance by one step and return the new wander. The number of draws is fixed by the
    /// part, so a process switched off (σ or K zero) still takes its draws.
    pub fn step<R: Rng>(&mut self, rng: &mut R) -> f64 {
        for (x, &(a, b)) in self
            .terms
            .iter_mut()
            .zip(&self.coefficients)
            .take(self.draws)
        {
            *x = a * *x + b * standard_normal(rng);
        }
        if let Some(k) = self.walk_step {
            self.walk += k * standard_normal(rng);
        }
        self.value()
    }
}

fn standard_normal<R: Rng>(rng: &mut R) -> f64 {
    <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
}

/// The errors of a whole board unit.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardErrors {
    pub channels: [ChannelErrors; CHANNEL_COUNT],
}

impl BoardErrors {
    /// The gyros' scale and cross-axis error E of this unit (see `SensorBias`): row i is
    /// (1 + sᵢ)·aᵢᵀ − eᵢᵀ, aᵢ the sensitive axis and sᵢ the sensitivity error of gyro i.
    pub fn gyro_scale_error(&self) -> nalgebra::Matrix3<f64> {
        self.scale_error(GYRO_CHANNELS)
    }

    /// The accelerometers' scale and cross-axis error A, the same way.
    pub fn accel_scale_error(&self) -> nalgebra::Matrix3<f64> {
        self.scale_error(ACCEL_CHANNELS)
    }

    fn scale_error(&self, channels: [Channel; 3]) -> nalgebra::Matrix3<f64> {
        let mut e = nalgebra::Matrix3::zeros();
        for (i, ch) in channels.into_iter().enumerate() {
            let c = &self.channels[ch.index()];
            let mut row = c.axis_body * (1.0 + c.sensitivity_error);
            row[i] -= 1.0;
            e.set_row(i, &row.transpose());
        }
        e
    }

    /// Draw a board unit's errors from its parts' figures.
    pub fn draw<R: Rng>(board: &BoardDescription, switches: ErrorSwitches, rng: &mut R) -> Self {
        let mut channels = [ChannelErrors::default(); CHANNEL_COUNT];
        for ch in CHANNELS {
            let part = board.part_errors(ch);
            let (lo, hi) = part.sensitivity_error_range;
            let sensitivity_error = lo + (hi - lo) * rng.random::<f64>();
            let zero_offset_si = part.zero_offset_max_si * (2.0 * rng.random::<f64>() - 1.0);
            channels[ch.index()] = ChannelErrors {
                sensitivity_error: if switches.sensitivity {
                    sensitivity_error
                } else {
                    0.0
                },
                zero_offset_si: if switches.zero_offset {
                    zero_offset_si
                } else {
                    0.0
                },
                noise_density_si_per_sqrt_hz: if switches.noise {
                    part.noise_density_si_per_sqrt_hz
                } else {
                    0.0
                },
                saturation_si: part.full_scale_si.filter(|_| switches.saturation),
                temp_coefficient_si_per_c: if switches.temperature {
                    part.temp_coefficient_si_per_c
                } else {
                    0.0
                },
                temp_rate_coefficient_si_per_c_s: if switches.temperature {
                    part.temp_rate_coefficient_si_per_c_s
                } else {
                    0.0
                },
                thermal_lag_s: part.thermal_lag_s,
                nonlinearity: if switches.nonlinearity {
                    part.nonlinearity
                } else {
                    0.0
                },
                full_scale_si: part.full_scale_si,
                axis_body: sensitive_axis(
                    ch,
                    part.misalignment_rad,
                    board.board_misalignment_rad,
                    switches.misalignment,
                    rng,
                ),
                temp_cubic: part
                    .temp_cubic
                    .filter(|_| switches.temperature)
                    .map(|c| (c, board.spec.si_per_tick(ch))),
                bias_terms: if switches.bias_instability_of(part.kind) {
                    flicker_terms(part.bias_instability_si, part.bias_correlation_s)
                } else {
                    flicker_terms(0.0, part.bias_correlation_s)
                },
                rate_random_walk_si_per_sqrt_s: if switches.random_walk {
                    part.rate_random_walk_si_per_sqrt_s
                } else {
                    0.0
                },
                wander_draws: (
                    if part.bias_instability_si > 0.0 {
                        flicker_term_count(part.bias_correlation_s)
                    } else {
                        0
                    },
                    part.rate_random_walk_si_per_sqrt_s > 0.0,
                ),
            };
        }
        Self { channels }
    }

    /// What the sensor on `ch` puts out (in SI, before filter and amplifier) for the truth
    /// `true_si`, noise aside: sensitivity error, zero offset, saturation.
    pub fn sensor_output(&self, ch: Channel, true_si: f64) -> f64 {
        let e = &self.channels[ch.index()];
        // Nonlinearity as a compressive cubic about the zero-rate tangent: the small-rate slope
        // stays the (calibrated) sensitivity, and the deviation reaches nonlinearity·FS at full
        // scale. A bow through the end points instead would steepen the slope near zero by
        // π·nl (16 % for the ENC03), which the turntable check behind `sensitivity_error`
        // would have seen — and which coning motion turns into a heading drift of tens of
        // degrees a minute, where the seed's gentle circling drifted as at rest (§7.1.6).
        let bow = match e.full_scale_si {
            Some(fs) if e.nonlinearity > 0.0 => {
                let u = (true_si / fs).clamp(-1.0, 1.0);
                -e.nonlinearity * fs * u * u * u
            }
            _ => 0.0,
        };
        let out = (1.0 + e.sensitivity_error) * true_si + bow + e.zero_offset_si;
        match e.saturation_si {
            Some(limit) => out.clamp(-limit, limit),
            None => out,
        }
    }

    /// The bias a channel's temperature adds: linear in the sensor's temperature from 25 °C
    /// (the seed's §6.5 fits) or, for the ENV05, the seed's fitted cubic, plus the ENC03's
    /// dependence on the board's rate of change.
    pub fn temperature_bias(&self, ch: Channel, sensor_temp_c: f64, board_rate_c_s: f64) -> f64 {
        let e = &self.channels[ch.index()];
        let cubic = e.temp_cubic.map_or(0.0, |(c, si_per_tick)| {
            (c.zero_ticks(sensor_temp_c) - c.zero_ticks(TEMP_REFERENCE_C)) * si_per_tick
        });
        e.temp_coefficient_si_per_c * (sensor_temp_c - TEMP_REFERENCE_C)
            + cubic
            + e.temp_rate_coefficient_si_per_c_s * board_rate_c_s
    }

    /// One draw of the channel's white noise when sampled at `sample_rate_hz` (the noise is
    /// band-limited to that rate's Nyquist frequency). The draw is made even when the noise is
    /// switched off, so the random stream — and with it every other source's realisation —
    /// stays the same: the error budget then compares like with like.
    pub fn noise<R: Rng>(&self, ch: Channel, sample_rate_hz: f64, rng: &mut R) -> f64 {
        let density = self.channels[ch.index()].noise_density_si_per_sqrt_hz;
        let n = standard_normal(rng);
        if density == 0.0 {
            return 0.0;
        }
        density * (0.5 * sample_rate_hz).sqrt() * n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::ACCEL_CHANNELS;
    use crate::consts::STANDARD_GRAVITY_M_S2;
    use rand::SeedableRng;

    #[test]
    fn white_noise_has_the_datasheet_density_at_any_rate() {
        let board = BoardDescription::seed();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let e = BoardErrors::draw(&board, ErrorSwitches::default(), &mut rng);
        // 500 µg/√Hz sampled at 2 kHz: σ = density · √1000 Hz.
        for fs in [2000.0, 8000.0] {
            let n = 200_000;
            let sum2: f64 = (0..n)
                .map(|_| e.noise(Channel::Ax, fs, &mut rng).powi(2))
                .sum();
            let density = (sum2 / n as f64).sqrt() / (0.5 * fs).sqrt();
            let expected = 500e-6 * STANDARD_GRAVITY_M_S2;
            assert!(
                (density / expected - 1.0).abs() < 0.01,
                "{fs} Hz: {density}"
            );
        }
    }

    #[test]
    fn after_an_18_s_null_the_flicker_leaves_about_half_its_sigma_for_the_next_minute() {
        // What the drift report's experiments see of the bias instability: the Null averages
        // 18 s, then the error grows for 60 s with the bias wander less that average — once
        // integrated (attitude, uniform weights) and twice (position, weights T − t). Both
        // come to about 0.55 σ rms as a constant bias (0.57 and 0.53 from the covariance
        // integrals), which is why the same half-resolution σ gives Table 4's heading and a
        // third of Table 5's position (see README, drift).
        let e = ChannelErrors {
            bias_terms: flicker_terms(1.0, (1.0, 1000.0)),
            wander_draws: (4, false),
            ..ChannelErrors::default()
        };
        let dt_s = 0.1;
        let (null_steps, test_steps) = (180, 600);
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        let (mut single2, mut double2) = (0.0, 0.0);
        let runs = 3000;
        for _ in 0..runs {
            let mut w = BiasWander::stationary(&e, dt_s, &mut rng);
            let null_mean =
                (0..null_steps).map(|_| w.step(&mut rng)).sum::<f64>() / null_steps as f64;
            let (mut single, mut double, mut weights) = (0.0, 0.0, 0.0);
            for k in 0..test_steps {
                let residual = w.step(&mut rng) - null_mean;
                let remaining = (test_steps - k) as f64 - 0.5;
                single += residual;
                double += remaining * residual;
                weights += remaining;
            }
            single2 += (single / test_steps as f64).powi(2);
            double2 += (double / weights).powi(2);
        }
        let single_rms = (single2 / runs as f64).sqrt();
        let double_rms = (double2 / runs as f64).sqrt();
        assert!((0.52..0.62).contains(&single_rms), "single {single_rms:.3}");
        assert!((0.48..0.58).contains(&double_rms), "double {double_rms:.3}");
    }

    #[test]
    fn the_enc03_bias_follows_temperature_and_its_rate() {
        let board = BoardDescription::seed();
        let e = BoardErrors::draw(
            &board,
            ErrorSwitches::default(),
            &mut rand_pcg::Pcg64Mcg::seed_from_u64(5),
        );
        let ticks = |si: f64| si / board.spec.si_per_tick(Channel::Wx);
        // Static: ~150 ticks over 60 °C (seed §6.5).
        let span = ticks(
            e.temperature_bias(Channel::Wx, 60.0, 0.0) - e.temperature_bias(Channel::Wx, 0.0, 0.0),
        );
        assert!((span - 148.0).abs() < 5.0, "{span}");
        // Dynamic: cooling at 1 °C/min adds 1 °/s on top.
        let dynamic = e.temperature_bias(Channel::Wx, 25.0, -1.0 / 60.0);
        assert!(
            (dynamic.to_degrees() + 1.0).abs() < 1e-9,
            "{}",
            dynamic.to_degrees()
        );
        // The ADXL210 moves ~5 ticks over 60 °C.
        let adxl = (e.temperature_bias(Channel::Ax, 60.0, 0.0)
            - e.temperature_bias(Channel::Ax, 0.0, 0.0))
            / board.spec.si_per_tick(Channel::Ax);
        assert!((adxl - 5.0).abs() < 0.1, "{adxl}");
    }

    #[test]
    fn nonlinearity_compresses_towards_full_scale_and_keeps_the_small_rate_slope() {
        let board = BoardDescription::seed();
        let only_nl = ErrorSwitches {
            nonlinearity: true,
            ..ErrorSwitches::none()
        };
        let e = BoardErrors::draw(&board, only_nl, &mut rand_pcg::Pcg64Mcg::seed_from_u64(1));
        let fs = 300f64.to_radians();
        // ENC03: 5 % of 300 °/s = 15 °/s short at full scale, an eighth of that at half scale.
        let dev = |x: f64| (e.sensor_output(Channel::Wx, x) - x).to_degrees();
        assert!((dev(fs) + 15.0).abs() < 1e-9, "{}", dev(fs));
        assert!((dev(fs / 2.0) + 15.0 / 8.0).abs() < 1e-9);
        assert!((dev(-fs) - 15.0).abs() < 1e-9, "odd: no rectification");
        // Near zero the slope is the nominal one: 1 °/s reads 1 °/s within 1e-6 °/s.
        assert!(
            dev(1f64.to_radians()).abs() < 1e-6,
            "{}",
            dev(1f64.to_radians())
        );
    }

    #[test]
    fn the_gyros_scale_error_is_what_they_read_beyond_the_rate() {
        // (I + E)·ω is what each gyro puts out for a rate ω, noise, offset and bow aside.
        let board = BoardDescription::seed();
        let e = BoardErrors::draw(
            &board,
            ErrorSwitches::default(),
            &mut rand_pcg::Pcg64Mcg::seed_from_u64(3),
        );
        let m = e.gyro_scale_error();
        let w = Vector3::new(0.3, -0.2, 0.1);
        for (i, ch) in GYRO_CHANNELS.into_iter().enumerate() {
            let c = &e.channels[ch.index()];
            // The simulator's own path: the rate along the sensitive axis (as `SimBoard`
            // projects it), through the sensor's output less its zero offset; its cubic bow
            // at 17 °/s is below 1e-4 rad/s.
            let reads = e.sensor_output(ch, c.axis_body.dot(&w)) - c.zero_offset_si;
            assert!((reads - (w + m * w)[i]).abs() < 1e-4, "{ch:?}");
            // The diagonal is the sensitivity error to within the tilt's second order.
            assert!((m[(i, i)] - c.sensitivity_error).abs() < 1e-3);
        }
        assert!(m != nalgebra::Matrix3::zeros());
    }

    #[test]
    fn misaligned_axes_stay_within_the_datasheet_angles() {
        let board = BoardDescription::seed();
        for seed in 0..50 {
            let e = BoardErrors::draw(
                &board,
                ErrorSwitches::default(),
                &mut rand_pcg::Pcg64Mcg::seed_from_u64(seed),
            );
            for (ch, nominal) in [
                (Channel::Ax, Vector3::x()),
                (Channel::Wy, Vector3::y()),
                (Channel::Wz, Vector3::z()),
            ] {
                let axis = e.channels[ch.index()].axis_body;
                assert!((axis.norm() - 1.0).abs() < 1e-12);
                // Two tilts of up to 1.5° each: at most about 2.1° off.
                let off = axis.angle(&nominal).to_degrees();
                assert!(off < 2.2, "{ch:?}: {off}°");
            }
        }
    }

    #[test]
    fn the_env05_saturates_at_eighty_degrees_per_second() {
        let board = BoardDescription::seed();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let e = BoardErrors::draw(&board, ErrorSwitches::default(), &mut rng);
        let out = e.sensor_output(Channel::Wz, 120f64.to_radians());
        assert!(
            (out.to_degrees() - 80.0).abs() < 1e-9,
            "{}",
            out.to_degrees()
        );
        let unsaturated = ErrorSwitches {
            saturation: false,
            ..ErrorSwitches::default()
        };
        let e = BoardErrors::draw(
            &board,
            unsaturated,
            &mut rand_pcg::Pcg64Mcg::seed_from_u64(3),
        );
        assert!(
            e.sensor_output(Channel::Wz, 120f64.to_radians())
                .to_degrees()
                > 100.0
        );
    }

    #[test]
    fn the_flicker_terms_split_the_variance_one_per_decade() {
        let terms = flicker_terms(2.0, (1.0, 1000.0));
        let used: Vec<_> = terms.iter().filter(|t| t.0 > 0.0).collect();
        assert_eq!(used.len(), 4);
        for (k, &&(sigma, tau)) in used.iter().enumerate() {
            assert!((sigma - 1.0).abs() < 1e-12, "{sigma}");
            assert!((tau / 10f64.powi(k as i32) - 1.0).abs() < 1e-9, "{tau}");
        }
        let total: f64 = terms.iter().map(|t| t.0 * t.0).sum();
        assert!((total - 4.0).abs() < 1e-12);
        // One correlation time: a single Gauss–Markov process.
        let single = flicker_terms(0.3, (50.0, 50.0));
        assert_eq!(single[0], (0.3, 50.0));
        assert!(single[1..].iter().all(|t| t.0 == 0.0));
    }

    /// A long run of one Gauss–Markov term: its stationary σ and its correlation at one
    /// correlation time (e⁻¹) come out as configured, within the statistical spread.
    #[test]
    fn a_gauss_markov_wander_has_its_sigma_and_correlation_time() {
        let (sigma, tau, dt) = (0.05f64, 2.0f64, 0.01f64);
        let e = ChannelErrors {
            bias_terms: flicker_terms(sigma, (tau, tau)),
            wander_draws: (1, false),
            ..ChannelErrors::default()
        };
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(21);
        let mut w = BiasWander::stationary(&e, dt, &mut rng);
        // 2000 correlation times: the estimates' relative spread is about √(2τ/T) ≈ 3 %.
        let n = (2000.0 * tau / dt) as usize;
        let x: Vec<f64> = (0..n).map(|_| w.step(&mut rng)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((var.sqrt() / sigma - 1.0).abs() < 0.1, "σ {}", var.sqrt());
        let lag = (tau / dt) as usize;
        let cov = (0..n - lag)
            .map(|k| (x[k] - mean) * (x[k + lag] - mean))
            .sum::<f64>()
            / (n - lag) as f64;
        let rho = cov / var;
        assert!((rho - (-1f64).exp()).abs() < 0.06, "ρ(τ) {rho}");
    }

    #[test]
    fn the_rate_random_walk_spreads_as_the_square_root_of_time() {
        let k = 1e-3;
        let e = ChannelErrors {
            rate_random_walk_si_per_sqrt_s: k,
            wander_draws: (0, true),
            ..ChannelErrors::default()
        };
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(4);
        let (runs, steps, dt) = (2000, 100, 1.0);
        let sum2: f64 = (0..runs)
            .map(|_| {
                let mut w = BiasWander::stationary(&e, dt, &mut rng);
                assert_eq!(w.value(), 0.0);
                (0..steps).map(|_| w.step(&mut rng)).last().unwrap().powi(2)
            })
            .sum();
        let spread = (sum2 / runs as f64).sqrt();
        let expected = k * (steps as f64 * dt).sqrt();
        assert!(
            (spread / expected - 1.0).abs() < 0.08,
            "{spread} vs {expected}"
        );
    }

    #[test]
    fn the_shipped_gyros_wander_by_half_their_resolution_the_accelerometers_as_table_5_says() {
        let board = BoardDescription::seed();
        // One board unit (seed 1) with some sources switched off.
        let draw = |switches: ErrorSwitches| {
            BoardErrors::draw(&board, switches, &mut rand_pcg::Pcg64Mcg::seed_from_u64(1))
        };
        let e = draw(ErrorSwitches::default());
        let sigma = |ch: Channel| {
            e.channels[ch.index()]
                .bias_terms
                .iter()
                .map(|t| t.0 * t.0)
                .sum::<f64>()
                .sqrt()
        };
        // ENV05: half of its 0.1 °/s; ENC03: half of twice that. The ADXL210's is the figure
        // identified from Table 5 (`drift --identify`), not the half-resolution rule's 2.25 mg.
        assert!((sigma(Channel::Wz).to_degrees() - 0.05).abs() < 1e-9);
        assert!((sigma(Channel::Wx).to_degrees() - 0.1).abs() < 1e-9);
        let g = STANDARD_GRAVITY_M_S2;
        assert!((sigma(Channel::Az) / g - 5.83e-3).abs() < 1e-9);
        assert_eq!(sigma(Channel::Temp), 0.0);
        // Each switch turns its own process off and nothing else.
        let no_bi = draw(ErrorSwitches::default().without_bias_instability());
        assert!(
            no_bi
                .channels
                .iter()
                .all(|c| c.bias_terms.iter().all(|t| t.0 == 0.0))
        );
        assert!(no_bi.channels[Channel::Wz.index()].rate_random_walk_si_per_sqrt_s > 0.0);
        // The accelerometers' and the gyros' switch apart.
        let no_accel_bi = draw(ErrorSwitches {
            accel_bias_instability: false,
            ..ErrorSwitches::default()
        });
        let quiet = |errors: &BoardErrors, ch: Channel| {
            errors.channels[ch.index()]
                .bias_terms
                .iter()
                .all(|t| t.0 == 0.0)
        };
        assert!(ACCEL_CHANNELS.into_iter().all(|ch| quiet(&no_accel_bi, ch)));
        assert!(GYRO_CHANNELS.into_iter().all(|ch| {
            no_accel_bi.channels[ch.index()].bias_terms == e.channels[ch.index()].bias_terms
        }));
        let no_gyro_bi = draw(ErrorSwitches {
            gyro_bias_instability: false,
            ..ErrorSwitches::default()
        });
        assert!(GYRO_CHANNELS.into_iter().all(|ch| quiet(&no_gyro_bi, ch)));
        assert!(!quiet(&no_gyro_bi, Channel::Az));
        let no_rw = draw(ErrorSwitches {
            random_walk: false,
            ..ErrorSwitches::default()
        });
        assert!(
            no_rw
                .channels
                .iter()
                .all(|c| c.rate_random_walk_si_per_sqrt_s == 0.0)
        );
        assert_eq!(
            no_rw.channels[Channel::Wz.index()].bias_terms,
            e.channels[5].bias_terms
        );
    }

    #[test]
    fn the_env05_follows_the_seeds_cubic_about_thirty_ticks_over_sixty_degrees() {
        let board = BoardDescription::seed();
        let e = BoardErrors::draw(
            &board,
            ErrorSwitches::default(),
            &mut rand_pcg::Pcg64Mcg::seed_from_u64(2),
        );
        let ticks =
            |t: f64| e.temperature_bias(Channel::Wz, t, 0.0) / board.spec.si_per_tick(Channel::Wz);
        assert!(ticks(25.0).abs() < 1e-12);
        // The chamber's 10–60 °C: the zero moves by about 30 ticks (seed §6.5: "~30 ticks,
        // 36 mV over 60 °C"), and it is the cubic's zero level near the working point.
        let curve: Vec<f64> = (10..=60).map(|t| ticks(f64::from(t))).collect();
        let (lo, hi) = curve
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert!((25.0..40.0).contains(&(hi - lo)), "span {} ticks", hi - lo);
        let cubic = board.part_errors(Channel::Wz).temp_cubic.unwrap();
        let zero = cubic.zero_ticks(25.0);
        assert!((zero - 2031.0).abs() < 1.0, "{zero}");
        // Switched off with the temperature.
        let off = BoardErrors::draw(
            &board,
            ErrorSwitches {
                temperature: false,
                ..ErrorSwitches::default()
            },
            &mut rand_pcg::Pcg64Mcg::seed_from_u64(2),
        );
        assert_eq!(off.temperature_bias(Channel::Wz, 60.0, 0.01), 0.0);
    }

    #[test]
    fn switched_off_sources_vanish() {
        let board = BoardDescription::seed();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        let off = ErrorSwitches::none();
        let e = BoardErrors::draw(&board, off, &mut rng);
        for ch in CHANNELS {
            assert_eq!(e.sensor_output(ch, 1.25), 1.25);
            assert_eq!(e.noise(ch, 2000.0, &mut rng), 0.0);
            assert_eq!(e.temperature_bias(ch, 60.0, 0.1), 0.0);
            let c = &e.channels[ch.index()];
            let mut w = BiasWander::stationary(c, 0.01, &mut rng);
            assert_eq!(w.step(&mut rng), 0.0);
        }
        assert_eq!(e.channels[Channel::Wy.index()].axis_body, Vector3::y());
    }
}

//! Was the board still while a window of samples was taken — the Null's and the filter's
//! rest window? Both assume it: the Null takes the window's mean rate for the gyros' offsets,
//! the filter its mean force for the plumb line and its spread for the sensors' noise. A log
//! need not start at rest (a recording cut out of a longer one, a device switched on in a
//! moving hand): then the mean rate is the motion's, not the offset's, and on BROAD's five
//! trials begun 20 s into their movement (`score --start-in-motion 20`) the filter's tilt was
//! off by 39° on average and its heading by 72° (VQF, which needs no rest: 2.67° / 4.64°).
//! What a window that moved leaves the filter to do is `Filter::initialize`'s start in
//! motion.
//!
//! The test: the rates' spread about their mean against what white noise explains. White
//! noise of σ gives successive differences of variance 2σ², so σ_white = √(⟨Δω²⟩ / 2)
//! whatever the sensor's noise level; a motion, smooth at the sample rate, spreads the rates
//! far more than it moves successive samples apart. The window moved when its spread exceeds
//! [`SPREAD_OVER_NOISE`] times σ_white and also the rest detector's rate floor
//! [`MOTION_FLOOR_RAD_S`] — below that floor a low-passed log's noise (whose differences
//! understate it) and a vibrating table are still, and the offsets they give are off by less
//! than the turn-on bias a start without them would have to learn.
//!
//! A steady turn spreads no rate: a car in a bend at 15 °/s reads a constant rate that the
//! spread cannot tell from an offset, and a Null there takes the bend for the gyros' zero (a
//! generated car data set cut in a bend ended with its heading 105° off). Its centripetal
//! force does show, in the mean force's length: at 10 m/s, 2.6 m/s² across the car lengthen
//! it by 0.035 g. So for a source whose accelerometers are not nulled (a log, a serial IMU —
//! their factory trim leaves a board at rest within a few mg of 1 g: BROAD's IMU and the two
//! gnss-ins-sim parts read 0.5–4 mg off), a mean force more than [`MAX_FORCE_DEVIATION_G`]
//! from 1 g is motion too. The seed's board reads its accelerometers through zero offsets
//! that only its level Null finds, so the test is not made for it.
//!
//! A turn at the board's own centre — a turntable, a chair spun with the board on it — has
//! neither: a constant rate and no centripetal force. Where the source has a magnetometer
//! the field tells it: a still board's field stands still in the body frame, a turning
//! board's sweeps round it, the same spread-against-differences test with its own floor,
//! [`MIN_FIELD_SPREAD_FRACTION`] of the field — a turn about the vertical of at least 23°
//! over the window at 47° N (a 1 s Null on a turntable at 30 °/s; a slower turn still passes
//! for an offset).

use nalgebra::Vector3;

/// Below this spread of the rate vector (the root of its covariance's trace), rad/s, a window
/// is still whatever its differences say: 0.5 °/s, the rest detector's own floor on |ω|
/// (`filter::rest`).
pub const MOTION_FLOOR_RAD_S: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// A still window's spread is its white noise (ratio 1, a few tenths more for a short
/// window's sampling error or a gently low-passed log); beyond four times, the rates moved.
pub const SPREAD_OVER_NOISE: f64 = 4.0;

/// Fewer samples than this say nothing of their spread (a tenth of a second at 100 Hz).
pub const MIN_SAMPLES: u64 = 10;

/// Beyond this distance of the window's mean force from 1 g, fraction of g, the board
/// accelerated: 0.03 g, the largest sensitivity error of the consumer datasheets (±1–3 %)
/// and six times what the real logs at hand read at rest.
pub const MAX_FORCE_DEVIATION_G: f64 = 0.03;

/// Below this spread of the field vector, fraction of the field's length, a window is still
/// whatever the field's differences say: 5 %, 2.4 µT of the 49 µT field at 47° N. A still
/// board's field spreads by its noise, 0.3–1.5 µT on consumer magnetometers (BROAD's IMU in
/// its trials' first second: 1.1–1.3 µT, 2.5–2.9 % of its 44 µT, at twice the white noise
/// its differences show) — and a
/// magnetometer read slower than the gyros repeats its samples, so its differences
/// understate that noise and the floor decides. A steady turn of Θ over the window sweeps the
/// field's part across the turn's axis, B⊥, and spreads it by B⊥Θ/√12: about the vertical at
/// 47° N (B⊥ 21 µT) the floor is a turn of 23°.
pub const MIN_FIELD_SPREAD_FRACTION: f64 = 0.05;

/// A field shorter than this, µT, is no field to judge by (a magnetometer that reads zeros;
/// the Earth's is 25–65 µT).
pub const MIN_FIELD_UT: f64 = 10.0;

/// What a window's rates, mean force and field say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stillness {
    Still,
    /// The rate vector spread by `spread_rad_s` (the root of its covariance's trace) where
    /// white noise explains `white_rad_s`.
    Moved {
        spread_rad_s: f64,
        white_rad_s: f64,
    },
    /// The mean specific force lies `deviation_m_s2` from 1 g: an acceleration held through
    /// the window (a bend, a launch).
    Accelerated {
        deviation_m_s2: f64,
    },
    /// The magnetic field swept round the body by `spread_ut` (the root of its covariance's
    /// trace) where its noise explains `white_ut`, while the rates held steady: a steady turn.
    Turned {
        spread_ut: f64,
        white_ut: f64,
    },
    /// Too few samples to tell (none at all, where no window ran).
    Unknown {
        samples: u64,
    },
}

impl Stillness {
    pub fn is_still(&self) -> bool {
        matches!(self, Stillness::Still)
    }

    /// The window moved (rates, force or field say so; not where too few samples tell).
    pub fn moved(&self) -> bool {
        matches!(
            self,
            Stillness::Moved { .. } | Stillness::Accelerated { .. } | Stillness::Turned { .. }
        )
    }
}

/// The verdict on a window: its rates' spread and successive differences, the same of its
/// magnetic field where the source has one, and `mean_force_m_s2`, the window's mean specific
/// force, where the accelerometers read without offsets to find (see the module's doc).
pub fn judge(
    rates_rad_s: &Spread,
    rate_steps: &Differences,
    field_ut: Option<(&Spread, &Differences)>,
    mean_force_m_s2: Option<&Vector3<f64>>,
) -> Stillness {
    let samples = rates_rad_s.n;
    if samples < MIN_SAMPLES {
        return Stillness::Unknown { samples };
    }
    // The spread of a vector (the root of its covariance's trace) and what white noise
    // explains of it: σ_white = √(⟨Δx²⟩/2).
    let spread = |x: &Spread| x.variance().sum().max(0.0).sqrt();
    let white = |d: &Differences| (d.mean_sq().sum() / 2.0).max(0.0).sqrt();
    let spread_rad_s = spread(rates_rad_s);
    let white_rad_s = white(rate_steps);
    let g = crate::consts::STANDARD_GRAVITY_M_S2;
    let deviation_m_s2 = mean_force_m_s2.map_or(0.0, |f| (f.norm() - g).abs());
    let turned = field_ut
        .filter(|(f, _)| f.n >= MIN_SAMPLES && f.mean.norm() >= MIN_FIELD_UT)
        .map(|(f, d)| (spread(f), white(d), f.mean.norm()))
        .filter(|&(spread_ut, white_ut, norm_ut)| {
            spread_ut > MIN_FIELD_SPREAD_FRACTION * norm_ut
                && spread_ut > SPREAD_OVER_NOISE * white_ut
        });
    if spread_rad_s > MOTION_FLOOR_RAD_S && spread_rad_s > SPREAD_OVER_NOISE * white_rad_s {
        Stillness::Moved {
            spread_rad_s,
            white_rad_s,
        }
    } else if let Some((spread_ut, white_ut, _)) = turned {
        Stillness::Turned {
            spread_ut,
            white_ut,
        }
    } else if deviation_m_s2 > MAX_FORCE_DEVIATION_G * g {
        Stillness::Accelerated { deviation_m_s2 }
    } else {
        Stillness::Still
    }
}

/// Welford's running mean and variance of a 3-vector, per axis: a window's spread (the
/// filter's rest window keeps one per sensor, the Null's judge one for the rates).
#[derive(Debug, Clone, Copy, Default)]
pub struct Spread {
    pub n: u64,
    pub mean: Vector3<f64>,
    m2: Vector3<f64>,
}

impl Spread {
    pub fn add(&mut self, x: &Vector3<f64>) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d.component_mul(&(x - self.mean));
    }

    /// Per-axis variance (zero below two samples).
    pub fn variance(&self) -> Vector3<f64> {
        if self.n < 2 {
            Vector3::zeros()
        } else {
            self.m2 / (self.n - 1) as f64
        }
    }

    /// Largest per-axis standard deviation, from 20 samples on.
    pub fn sigma(&self) -> Option<f64> {
        (self.n >= 20).then(|| self.variance().map(f64::sqrt).max())
    }
}

/// The successive differences of one three-axis channel over a window: their mean square
/// (what white noise explains) and the smallest nonzero step (the channel's resolution,
/// `filter::grade`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Differences {
    previous: Option<Vector3<f64>>,
    n: u64,
    sum_sq: Vector3<f64>,
    /// Smallest nonzero |Δ| per axis (∞ until one is seen).
    smallest_step: Option<Vector3<f64>>,
}

impl Differences {
    pub fn add(&mut self, x: &Vector3<f64>) {
        if let Some(p) = self.previous {
            let d = x - p;
            self.n += 1;
            self.sum_sq += d.component_mul(&d);
            let step = self
                .smallest_step
                .get_or_insert(Vector3::repeat(f64::INFINITY));
            for k in 0..3 {
                if d[k] != 0.0 {
                    step[k] = step[k].min(d[k].abs());
                }
            }
        }
        self.previous = Some(*x);
    }

    /// How many differences (one fewer than the samples).
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The successive differences' mean square per axis (zero before two samples).
    pub fn mean_sq(&self) -> Vector3<f64> {
        self.sum_sq / self.n.max(1) as f64
    }

    /// The smallest nonzero step per axis (∞ on an axis that never changed; None before two
    /// samples).
    pub fn smallest_step(&self) -> Option<Vector3<f64>> {
        self.smallest_step
    }
}

/// A window's rates, forces and field, for [`judge`]: each one's spread and the rates' and
/// the field's successive differences — the same statistics the filter's rest window keeps,
/// so that the Null and the filter judge a window alike.
#[derive(Debug, Clone, Copy, Default)]
pub struct Window {
    rates_rad_s: Spread,
    rate_steps: Differences,
    fields_ut: Spread,
    field_steps: Differences,
    forces_m_s2: Spread,
}

impl Window {
    /// One sample; `field_ut` where the source has a magnetometer.
    pub fn add(
        &mut self,
        rate_rad_s: &Vector3<f64>,
        force_m_s2: &Vector3<f64>,
        field_ut: Option<&Vector3<f64>>,
    ) {
        self.rates_rad_s.add(rate_rad_s);
        self.rate_steps.add(rate_rad_s);
        self.forces_m_s2.add(force_m_s2);
        if let Some(f) = field_ut {
            self.fields_ut.add(f);
            self.field_steps.add(f);
        }
    }

    /// `force_known`: the accelerometers read without offsets to find (a log, a serial IMU).
    pub fn verdict(&self, force_known: bool) -> Stillness {
        judge(
            &self.rates_rad_s,
            &self.rate_steps,
            Some((&self.fields_ut, &self.field_steps)),
            force_known.then_some(&self.forces_m_s2.mean),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stand-in for white noise: SplitMix64's k-th output (Steele et al.,
    /// 2014; each output mixes its counter fully, so successive k are independent draws),
    /// as a centred uniform draw (σ = amplitude/√3).
    fn noise(k: u64, amplitude: f64) -> f64 {
        let mut z = k.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let x = (z >> 11) as f64 / (1u64 << 53) as f64;
        (2.0 * x - 1.0) * amplitude
    }

    const G: f64 = crate::consts::STANDARD_GRAVITY_M_S2;

    fn window(rates: impl Iterator<Item = Vector3<f64>>) -> Stillness {
        let mut w = Window::default();
        for r in rates {
            w.add(&r, &Vector3::new(0.0, 0.0, G), None);
        }
        w.verdict(true)
    }

    #[test]
    fn white_noise_is_still_at_any_level() {
        // From a quiet MEMS part (0.05 °/s) to a noisy analog gyro sampled fast (3 °/s): the
        // differences tell the noise's own level.
        for amplitude_deg_s in [0.05f64, 0.8, 3.0] {
            let a = amplitude_deg_s.to_radians();
            let v =
                window((0..300).map(|k| {
                    Vector3::new(noise(3 * k, a), noise(3 * k + 1, a), noise(3 * k + 2, a))
                }));
            assert_eq!(v, Stillness::Still, "{amplitude_deg_s} °/s of noise");
        }
    }

    #[test]
    fn a_hand_turning_the_board_has_moved_and_a_steady_offset_has_not() {
        // A second at 300 Hz of a hand's swing: 40 °/s at 1.5 Hz about x, with noise.
        let rate = |k: u64| {
            let t = k as f64 / 300.0;
            Vector3::new(
                40f64.to_radians() * (2.0 * std::f64::consts::PI * 1.5 * t).sin(),
                0.0,
                0.0,
            ) + Vector3::repeat(noise(k, 0.1f64.to_radians()))
        };
        match window((0..300).map(rate)) {
            Stillness::Moved {
                spread_rad_s,
                white_rad_s,
            } => {
                assert!(spread_rad_s.to_degrees() > 10.0, "{spread_rad_s}");
                assert!(white_rad_s < spread_rad_s / 20.0, "{white_rad_s}");
            }
            other => panic!("a swing read as {other:?}"),
        }
        // A gyro's offset of 3 °/s with noise is no motion.
        let offset = Vector3::new(3f64.to_radians(), -1f64.to_radians(), 0.0);
        let v = window((0..300).map(|k| offset + Vector3::repeat(noise(k, 0.1f64.to_radians()))));
        assert_eq!(v, Stillness::Still);
    }

    #[test]
    fn a_slow_drift_below_the_floor_is_still_and_few_samples_say_nothing() {
        // A low-passed log's 0.3 °/s of slow wobble: its differences are tiny, but it stays
        // under the floor.
        let v = window(
            (0..300).map(|k| Vector3::new(0.3f64.to_radians() * (k as f64 / 40.0).sin(), 0.0, 0.0)),
        );
        assert_eq!(v, Stillness::Still);
        let v = window((0..5).map(|k| Vector3::repeat(k as f64)));
        assert_eq!(v, Stillness::Unknown { samples: 5 });
        assert_eq!(
            Window::default().verdict(true),
            Stillness::Unknown { samples: 0 }
        );
    }

    #[test]
    fn a_steady_bend_is_told_by_its_force_where_the_accelerometers_need_no_null() {
        // A car at 10 m/s turning at 15 °/s: a constant rate, and 2.6 m/s² across it.
        let yaw = 15f64.to_radians();
        let force = Vector3::new(10.0 * yaw, 0.0, G);
        let mut w = Window::default();
        for k in 0..200 {
            let noise = Vector3::repeat(noise(k, 0.05f64.to_radians()));
            w.add(&(Vector3::new(0.0, 0.0, yaw) + noise), &force, None);
        }
        match w.verdict(true) {
            Stillness::Accelerated { deviation_m_s2 } => {
                assert!(
                    (deviation_m_s2 / G - 0.035).abs() < 0.002,
                    "{deviation_m_s2}"
                );
            }
            other => panic!("a bend read as {other:?}"),
        }
        // The seed's board reads its force through offsets only its Null finds: no test.
        assert_eq!(w.verdict(false), Stillness::Still);
        // A board at rest whose accelerometers read 2 % high is still.
        let mut w = Window::default();
        for k in 0..200 {
            w.add(
                &Vector3::repeat(noise(k, 0.05f64.to_radians())),
                &Vector3::new(0.0, 0.0, 1.02 * G),
                None,
            );
        }
        assert_eq!(w.verdict(true), Stillness::Still);
    }

    /// The Earth's field at 47° N seen from a board turned by `yaw_rad` about its z axis,
    /// with `noise_ut` of noise on each axis, µT.
    fn field(yaw_rad: f64, k: u64, noise_ut: f64) -> Vector3<f64> {
        let north_down = Vector3::new(0.0, 21.0, -44.0);
        nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw_rad) * north_down
            + Vector3::new(
                noise(4 * k, noise_ut),
                noise(4 * k + 1, noise_ut),
                noise(4 * k + 2, noise_ut),
            )
    }

    #[test]
    fn a_steady_turn_at_the_boards_centre_is_told_by_its_field() {
        // A turntable at 30 °/s for a second: the rate constant, no centripetal force, the
        // field swept by 30°.
        let yaw_rate = 30f64.to_radians();
        let level = Vector3::new(0.0, 0.0, G);
        let mut w = Window::default();
        for k in 0..300 {
            let rate = Vector3::new(0.0, 0.0, yaw_rate) + Vector3::repeat(noise(4 * k + 3, 1e-3));
            w.add(
                &rate,
                &level,
                Some(&field(yaw_rate * k as f64 / 300.0, k, 0.5)),
            );
        }
        match w.verdict(true) {
            Stillness::Turned {
                spread_ut,
                white_ut,
            } => {
                assert!(spread_ut > 2.5, "{spread_ut}");
                assert!(white_ut < 1.0, "{white_ut}");
            }
            other => panic!("a turntable read as {other:?}"),
        }
        // The same board at rest, its magnetometer noisy (1.5 µT) and read at a third of the
        // gyros' rate (each field held for three samples: the differences understate the
        // noise): still.
        let mut w = Window::default();
        for k in 0..300 {
            let rate = Vector3::new(0.0, 0.0, yaw_rate) + Vector3::repeat(noise(4 * k + 3, 1e-3));
            w.add(&rate, &level, Some(&field(0.0, k / 3, 1.5)));
        }
        assert_eq!(w.verdict(true), Stillness::Still);
        // A magnetometer that reads nothing but its noise (a zero field: a part left
        // unconfigured) says nothing — its spread alone is all of its "field".
        let mut w = Window::default();
        for k in 0..300 {
            let smooth = Vector3::new((k as f64 / 20.0).sin(), (k as f64 / 25.0).cos(), 0.0);
            w.add(&Vector3::zeros(), &level, Some(&(0.5 * smooth)));
        }
        assert_eq!(w.verdict(true), Stillness::Still);
    }
}

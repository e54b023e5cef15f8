//! The filter's settings, each with its unit and the reason for its value. Noise figures come
//! from the board description where there is one (the seed's board: its datasheet figures in
//! `assets/board.toml`), else from the rest window at the start of the log (white noise) and
//! stated consumer-MEMS figures (bias wander), since a CSV log does not say what IMU made it.

use super::eskf::ProcessNoise;
use super::grade::GradeChoice;
use super::mag::MagSettings;
use crate::board::{ACCEL_CHANNELS, BoardDescription, CHANNELS, GYRO_CHANNELS, PartKind};
use crate::consts::STANDARD_GRAVITY_M_S2;
use nalgebra::Vector3;

/// Where the white-noise figures come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseSource {
    /// Given (a board description, or the user).
    Given(ProcessNoise),
    /// Measured as the sample spread in the rest window before Initialize; the bias figures
    /// are those of `bias` (given), the white-noise densities never below `floor`.
    MeasuredAtRest {
        bias: ProcessNoise,
        floor: ProcessNoise,
    },
}

/// The span a given bias instability is taken over, s: a datasheet's bias stability is the
/// floor of its Allan deviation, which MEMS parts reach at 10–1000 s; 100 s, as for the
/// consumer figures of [`FilterSettings::for_unknown_imu`].
const GIVEN_BIAS_SPAN_S: f64 = 100.0;

impl NoiseSource {
    /// The same with the in-run bias instabilities a user gives (`--imu-bias`), rad/s and
    /// m/s²: the gyros' slow bias term becomes σ over [`GIVEN_BIAS_SPAN_S`]; the
    /// accelerometers' one term keeps its σ (the unit's zero offset, which a log's Null does
    /// not take) and takes the correlation time that makes its driving noise the given
    /// wander's over that span (2σ²/τ = 2w²/T).
    pub fn with_bias_instability(self, gyro_rad_s: f64, accel_m_s2: f64) -> Self {
        let given = |b: ProcessNoise| ProcessNoise {
            gyro_bias_rad_s: Vector3::repeat(gyro_rad_s),
            gyro_bias_tau_s: GIVEN_BIAS_SPAN_S,
            accel_bias_tau_s: GIVEN_BIAS_SPAN_S * (b.accel_bias_m_s2 / accel_m_s2).powi(2),
            ..b
        };
        match self {
            NoiseSource::Given(n) => NoiseSource::Given(given(n)),
            NoiseSource::MeasuredAtRest { bias, floor } => NoiseSource::MeasuredAtRest {
                bias: given(bias),
                floor: given(floor),
            },
        }
    }

    /// The bias figures in force (the white-noise ones of a measured source are its floors
    /// until the rest window has been measured).
    pub fn bias_figures(&self) -> ProcessNoise {
        match *self {
            NoiseSource::Given(n) => n,
            NoiseSource::MeasuredAtRest { bias, floor } => ProcessNoise {
                gyro_rad_s_rt_hz: floor.gyro_rad_s_rt_hz,
                accel_m_s2_rt_hz: floor.accel_m_s2_rt_hz,
                ..bias
            },
        }
    }
}

/// Gravity as the plumb line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravitySettings {
    /// The plumb line is the specific force low-passed in the world frame with this time
    /// constant, s. A board that is carried, swung or driven accelerates back and forth, but
    /// its velocity stays bounded: a first-order low-pass of the acceleration is exactly the
    /// velocity's deviation from its own low-passed value divided by τ, so what motion leaves
    /// in the plumb line falls as 1/τ, while the gyros' error inside the window — which the
    /// filter's corrections turn out of the past samples only as far as it knows it — grows
    /// with τ. 1.5 s (chosen between the two: a hand's back-and-forth, whose motions last a
    /// second or less, cancels over a couple of them; measured, the seed's board is flat from
    /// 0.5 to 1.5 s — circle70 0.956°/0.938°/0.974° at 0.5/0.7/1.5 s — and the consumer IMU
    /// of BROAD gains to 1.5–2 s — mean inclination 0.67° at 1 s, 0.64° at 1.5 and 2 s,
    /// 0.65° at 3 s; VQF uses 3 s for the same low-pass, Laidig & Seel 2023, §3.1, where
    /// here the Kalman gain adds its own averaging on top).
    pub time_constant_s: f64,
    /// 1 σ per axis of the velocity's deviation from its low-passed value that a board may
    /// have without showing it, m/s: the low-passed acceleration it leaves in the plumb line
    /// is this over τ ([`GravitySettings::motion_sigma_m_s2`]). 0.5 m/s (chosen: a hand moving
    /// a board speeds it up to ~1 m/s and back; a car braking at 2–3 m/s² exceeds it, which is
    /// what the gate below is for).
    pub motion_velocity_sigma_m_s: f64,
    /// Above this | |f̄| − g | of the low-passed specific force, it is rejected as
    /// accelerated, fraction of g: 0.3 g — a second-long mean acceleration of 3 m/s² is a
    /// vehicle or a throw, not a hand, and would tilt the apparent vertical by up to 17°.
    /// Below it the χ² gate judges each update.
    pub reject_fraction: f64,
}

impl GravitySettings {
    /// 1 σ per axis of the low-passed acceleration a moving board hides in the plumb line,
    /// m/s²: the velocity's deviation over the time constant (see the fields).
    pub fn motion_sigma_m_s2(&self) -> f64 {
        self.motion_velocity_sigma_m_s / self.time_constant_s
    }
}

impl Default for GravitySettings {
    fn default() -> Self {
        Self {
            time_constant_s: 1.5,
            motion_velocity_sigma_m_s: 0.5,
            reject_fraction: 0.3,
        }
    }
}

/// Everything the filter needs to be told.
/// How GPS fixes aid the filter (the fix's own σ is read by `nav::gps`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsSettings {
    /// The antenna's position in the body frame, m (the board description's
    /// `gps_antenna_body_m`; zero: the antenna sits on the IMU).
    pub lever_arm_body_m: nalgebra::Vector3<f64>,
    /// A fix (position or velocity) refused by the gate for this long, fix after fix, means
    /// the estimate, not the receiver, is wrong (a long outage, a wrong declared heading): the
    /// state is then re-established from the fix, s. Ten 1 Hz fixes in a row: the chance of
    /// ten good fixes all beyond the 99.9 % gate is 10⁻³⁰, while a multipath jump or a
    /// receiver's glitch lasts a few seconds.
    pub reacquire_s: f64,
    /// Heading from the course over ground once the board moves faster than this, m/s,
    /// while the heading is uncertain (σ above `course_heading_above_sigma_rad`): the course
    /// σ is then about σ_v / speed = 2° (a board carried or mounted along its long axis).
    pub course_heading_min_speed_m_s: f64,
    pub course_heading_above_sigma_rad: f64,
    /// σ of the heading taken from the course: the course's own plus how far a carried or
    /// mounted board's long axis may point off the direction of travel.
    pub course_heading_sigma_rad: f64,
    /// The non-holonomic constraint of a wheeled vehicle (`--nhc on`): off by default,
    /// since a hand-held or foot-mounted board moves sideways.
    pub non_holonomic: bool,
    /// σ of the sideways and vertical body velocity of a car, m/s, per 50 Hz epoch: sideslip
    /// in turns and suspension travel reach 0.1–0.3 m/s (Dissanayake et al. 2001, Shin 2001
    /// use 0.1–0.3); the upper end, since the epochs' errors are correlated.
    pub non_holonomic_sigma_m_s: f64,
}

impl Default for GpsSettings {
    fn default() -> Self {
        Self {
            lever_arm_body_m: nalgebra::Vector3::zeros(),
            reacquire_s: 10.0,
            course_heading_min_speed_m_s: 3.0,
            course_heading_above_sigma_rad: 5f64.to_radians(),
            course_heading_sigma_rad: 3f64.to_radians(),
            non_holonomic: false,
            non_holonomic_sigma_m_s: 0.3,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterSettings {
    pub noise: NoiseSource,
    /// Rate of the covariance propagation and the aiding updates, Hz. The nominal state runs
    /// at every sample; the covariance moves much slower than the attitude, so propagating it
    /// every 20 ms over the summed interval costs a tenth at 500 Hz and changes the gains by
    /// well under a percent (the bench and `eskf`'s tests measure both).
    pub epoch_hz: f64,
    pub gravity: GravitySettings,
    pub mag: MagSettings,
    /// 1 σ of a zero-velocity update, m/s: a board on a table moves by far less than 1 mm/s;
    /// 0.01 m/s leaves room for a hand-held pause the detector took for rest.
    pub zero_velocity_sigma_m_s: f64,
    /// Velocity σ beyond which the velocity counts as lost, m/s: 0.5 m/s — the speed a
    /// tilt error of 3° builds in a second of free inertial navigation, where the
    /// small-angle model of the attitude error has already been left behind.
    pub velocity_lost_sigma_m_s: f64,
    /// Unmodelled rate at rest, rad/s, added to the zero-rate update's noise: the Earth's
    /// rotation (7.3e-5 rad/s = 15 °/h) where the latitude is not known (no fix, no
    /// `--latitude`: `nav::earth`), and kept where it is for what its correction can miss:
    /// until the heading is known only the rotation's up part is taken off, and its north
    /// part (up to the whole 15 °/h at the equator) is left to the bias.
    pub zero_rate_floor_rad_s: f64,
    /// Heading at Initialize from the magnetometer (magnetic north) where the source has one;
    /// else the declaration below, if any.
    pub heading_from_mag: bool,
    /// The seed's declaration — the long axis points north — and its 1 σ, rad (2°: a board
    /// set down by eye along a line). None where nobody declared anything (another IMU's log,
    /// a serial IMU: a car's data set starts facing wherever the car was parked): the heading
    /// is then unknown — shown from the long axis at Initialize with the σ of a uniform
    /// direction, and moved by no update until the GPS course gives it.
    pub declared_heading_sigma_rad: Option<f64>,
    /// GPS aiding (position and velocity from fixes).
    pub gps: GpsSettings,
    /// A zero-velocity update at every footfall of a foot-mounted board (`--stance on`): the
    /// stance detector's thresholds; None (the default) for any other mounting, where a
    /// smooth motion would pass for a flat foot.
    pub stance: Option<super::stance::StanceSettings>,
    /// 1 σ of the gyro (per body axis) and accelerometer bias left at Initialize (after the
    /// Null, if any).
    pub initial_gyro_bias_rad_s: nalgebra::Vector3<f64>,
    /// 1 σ of the gyro bias where no still window gave the offsets (`nav::stillness`: a log
    /// that starts in motion), per body axis: the part's turn-on bias.
    pub unnulled_gyro_bias_rad_s: nalgebra::Vector3<f64>,
    pub initial_accel_bias_m_s2: f64,
    /// 1 σ of each gyro's sensitivity error (the diagonal of the scale and cross-axis states
    /// E, see `eskf`), per body axis, fraction, at Initialize.
    pub gyro_sensitivity_sigma: nalgebra::Vector3<f64>,
    /// 1 σ of each gyro's cross-axis terms (E's off-diagonal: the tilt of its sensitive axis
    /// towards each of the other two), per body axis (E's row), rad, at Initialize.
    pub gyro_cross_axis_sigma_rad: nalgebra::Vector3<f64>,
    /// The same for the accelerometers' scale and cross-axis states A (see `eskf`).
    pub accel_sensitivity_sigma: nalgebra::Vector3<f64>,
    pub accel_cross_axis_sigma_rad: nalgebra::Vector3<f64>,
    /// The gyros' scale error that the linear states E do not model, fraction: the
    /// nonlinearity, whose share of a rate changes with the rate. It is constant over a turn,
    /// not white noise, so it enters the covariance as a random walk in the angle turned with
    /// a 1 rad correlation: variance σ²·|Δθ|·1 rad per interval, which over a turn of 1 rad
    /// gives the (σ·Δθ)² of a constant error. This figure holds at every rate; in a run with
    /// GPS, where the board's parts are known, [`Self::gyro_nonlinearity`] replaces it (why:
    /// `Filter::close_epoch`).
    pub gyro_scale_sigma: f64,
    /// The gyros' nonlinearity as the parts have it, for the term above at the rate turned
    /// (None: the parts are not known, as for a log).
    pub gyro_nonlinearity: Option<GyroNonlinearity>,
    /// The accelerometers' scale error that the linear states A do not model, fraction: the
    /// nonlinearity (for a log without a board file, whose A is off, their whole sensitivity
    /// and cross-axis uncertainty). Like the gyros' term, a random walk in the velocity change
    /// with a 1 m/s correlation: variance ε²·|Δv|·1 m/s per epoch, so a change of 1 m/s leaves
    /// the (ε·Δv)² of a constant error — without it the covariance of a log's filter knew
    /// nothing of what a foot's strides (±4 m/s each) or a car's turns leave in the velocity.
    pub accel_scale_sigma: f64,
    /// Whether a sample's rate is the mean over the interval ending at it (digital IMUs) rather
    /// than the rate at its instant (the seed's analog gyros, sampled by the DAQ).
    pub rate_is_interval_mean: bool,
    /// Full scale of the sensors, rad/s and m/s², for the saturation check (None: unknown).
    pub gyro_full_scale_rad_s: Option<f64>,
    pub accel_full_scale_m_s2: Option<f64>,
    /// The Null before Initialize levels the accelerometers (`NavSettings::level_null`): its
    /// offsets then hold what the accelerometers' errors read at the Null's attitude.
    pub level_null: bool,
    /// Where the Earth's rotation is taken off (`nav::earth`): at `--latitude` or the
    /// simulator's site, else at the first GPS fix's latitude — without one it is left to the
    /// gyro bias, as on a non-rotating Earth — or, for a source that says its Earth does not
    /// turn, not at all.
    pub earth: crate::nav::earth::EarthRotation,
    /// Whether the figures a rest window cannot show (bias wander, scale factor) are the
    /// settings' own or those of the grade the window shows (`grade`: a log's IMU may be a
    /// navigation-grade one).
    pub grade: GradeChoice,
    /// Gyrocompassing at Initialize (`nav::earth::gyrocompass`): the 1 σ of the gyros'
    /// turn-on bias, rad/s, where it is small enough beside the Earth's rotation for its
    /// horizontal part to point north; None where it is not (every MEMS part).
    pub gyrocompass_bias_rad_s: Option<f64>,
}

/// Each body axis's gyro nonlinearity: a compressive cubic whose deviation reaches
/// `fraction_of_full_scale` · FS at full scale (the datasheet's "% FS"; the simulator's shape,
/// `source::sim::errors`), so at a rate ω its share of the rate is fraction · (ω / FS)² — 5 %
/// at the ENC03's 300 °/s rail, 0.0125 % at a car's 15 °/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroNonlinearity {
    pub fraction_of_full_scale: [f64; 3],
    pub full_scale_rad_s: [f64; 3],
}

impl GyroNonlinearity {
    /// The attitude variance, rad² per axis, that a turn `turn_body_rad` (body frame, the
    /// epoch's angle turned per axis) over `dt_s` leaves: per axis the random walk of the
    /// scale-error term with the relative error this axis has at its mean rate, over the
    /// part of its angle that `counted` (0–1, what the noise does not explain) keeps.
    pub fn turn_variance(&self, turn_body_rad: &Vector3<f64>, dt_s: f64, counted: f64) -> f64 {
        (0..3)
            .map(|k| {
                let turned_rad = turn_body_rad[k].abs();
                let u = (turned_rad / dt_s.max(1e-9) / self.full_scale_rad_s[k]).min(1.0);
                (self.fraction_of_full_scale[k] * u * u).powi(2) * turned_rad * counted
            })
            .sum()
    }
}

/// RMS of a sensitivity error drawn evenly from the part's range (about zero, as the filter
/// starts from E = 0): √((lo² + lo·hi + hi²)/3).
fn sensitivity_rms(p: &crate::board::PartErrors) -> f64 {
    let (lo, hi) = p.sensitivity_error_range;
    ((lo * lo + lo * hi + hi * hi) / 3.0).sqrt()
}

/// RMS of one tilt angle of a sensitive axis: the die's and the board's misalignment, each
/// drawn evenly from ± its figure (the simulator's model; a datasheet gives the bound).
fn cross_axis_rms(p: &crate::board::PartErrors, board_rad: f64) -> f64 {
    ((p.misalignment_rad.powi(2) + board_rad.powi(2)) / 3.0).sqrt()
}

/// A flicker bias wander (the simulator's and the Allan fit's `flicker_terms`: one
/// Gauss–Markov term per decade of the band, equal variances) as two terms, the filter's slow
/// and fast gyro bias: the terms below the band's centre and those above, each half with its
/// terms' summed variance and the correlation time that keeps their summed initial slope
/// (2σ²/τ = Σ 2σᵢ²/τᵢ). So the bias's change over a span stays the terms' at short and at
/// long spans: for the seed's 1–1000 s band, two halves of σ/√2 at 1.8 s and 182 s change it
/// over 1 s, 10 s and 100 s by 0.65σ, 1.02σ, 1.19σ (the four terms: 0.61σ, 0.93σ, 1.17σ),
/// where the one 32 s term of before gave 0.25σ, 0.74σ, 1.38σ. The τ of each half was checked
/// against halving and doubling it (`accuracy`, 20 seeds): biases within 2σ 60 and 56 of 60
/// (59 kept), circle70 1.00° and 0.98° (0.98°), the drive's 30 s outage 42.4 and 39.4 m
/// (40.9 m) — no reason to move off the reasoned value.
#[derive(Debug, Clone, Copy)]
struct FlickerSplit {
    /// (σ, τ) of the slow half, rad/s and s.
    slow: (f64, f64),
    /// (σ, τ) of the fast half; σ 0 for a band of one term.
    fast: (f64, f64),
}

fn flicker_split(sigma: f64, band: (f64, f64)) -> FlickerSplit {
    let centre = band_centre_s(band);
    let mut acc = [(0.0, 0.0); 2];
    for (s, tau) in crate::source::sim::errors::flicker_terms(sigma, band) {
        if s > 0.0 {
            let half = &mut acc[usize::from(tau < centre)];
            half.0 += s * s;
            half.1 += s * s / tau;
        }
    }
    let term = |(var, slope): (f64, f64), default_tau: f64| {
        if var > 0.0 {
            (var.sqrt(), var / slope)
        } else {
            (0.0, default_tau)
        }
    };
    FlickerSplit {
        slow: term(acc[0], band.1.max(1.0)),
        fast: term(acc[1], band.0.max(1e-3)),
    }
}

/// Geometric centre (in log time) of a flicker band: where the gyros' band splits into its fast
/// and slow half, and the correlation time of the one Gauss–Markov process that stands for the
/// accelerometers' several (see `assets/board.toml`; a two-term accelerometer bias was tried
/// and not kept, README "consistency").
fn band_centre_s((lo, hi): (f64, f64)) -> f64 {
    (lo * hi).sqrt()
}

impl FilterSettings {
    /// From a board description: per kind, the largest figure of the parts on its three axes
    /// (the filter's noise is isotropic; the worse part bounds it).
    pub fn from_board(board: &BoardDescription) -> Self {
        let worst = |kind: PartKind, f: &dyn Fn(&crate::board::PartErrors) -> f64| {
            CHANNELS
                .iter()
                .map(|&c| board.part_errors(c))
                .filter(|p| p.kind == kind)
                .map(f)
                .fold(0.0, f64::max)
        };
        let band = |kind: PartKind| {
            CHANNELS
                .iter()
                .map(|&c| board.part_errors(c))
                .find(|p| p.kind == kind)
                .map_or(100.0, |p| band_centre_s(p.bias_correlation_s))
        };
        let g = PartKind::Gyro;
        let a = PartKind::Accelerometer;
        // The bias states are per body axis, so each gyro keeps its own part's figure (the
        // white noise drives the world-frame attitude error, where only an isotropic figure
        // stays diagonal: the worst part's).
        let gyro_parts = GYRO_CHANNELS.map(|c| board.part_errors(c));
        let accel_parts = ACCEL_CHANNELS.map(|c| board.part_errors(c));
        let split = gyro_parts.map(|p| flicker_split(p.bias_instability_si, p.bias_correlation_s));
        let noise = ProcessNoise {
            gyro_rad_s_rt_hz: worst(g, &|p| p.noise_density_si_per_sqrt_hz),
            accel_m_s2_rt_hz: worst(a, &|p| p.noise_density_si_per_sqrt_hz),
            gyro_bias_rad_s: split.map(|s| s.slow.0).into(),
            gyro_bias_tau_s: split[0].slow.1,
            gyro_bias_fast_rad_s: split.map(|s| s.fast.0).into(),
            gyro_bias_fast_tau_s: split[0].fast.1,
            accel_bias_m_s2: worst(a, &|p| p.bias_instability_si),
            accel_bias_tau_s: band(a),
        };
        let gps = GpsSettings {
            lever_arm_body_m: board.gps_antenna_body_m,
            ..GpsSettings::default()
        };
        Self {
            noise: NoiseSource::Given(noise),
            gps,
            // The seed defines the long axis as north at initialisation (SEED.md §6.1).
            declared_heading_sigma_rad: Some(2f64.to_radians()),
            // After the seed's Null the biases left are the wander since (≈ its σ); the gyros'
            // fast part starts at its own σ (`Filter::initialize`).
            initial_gyro_bias_rad_s: noise.gyro_bias_rad_s,
            initial_accel_bias_m_s2: noise.accel_bias_m_s2,
            // The sensitivity error after the seed's calibration and the axes' tilts are the
            // states'; the random walk keeps the nonlinearity.
            gyro_sensitivity_sigma: gyro_parts.map(sensitivity_rms).into(),
            gyro_cross_axis_sigma_rad: gyro_parts
                .map(|p| cross_axis_rms(p, board.board_misalignment_rad))
                .into(),
            gyro_scale_sigma: worst(g, &|p| p.nonlinearity),
            gyro_nonlinearity: Some(GyroNonlinearity {
                fraction_of_full_scale: gyro_parts.map(|p| p.nonlinearity),
                full_scale_rad_s: gyro_parts.map(|p| p.full_scale_si.unwrap_or(f64::INFINITY)),
            }),
            // The accelerometers the same way: their sensitivity error and the tilts of their
            // axes are the states A's, the random walk keeps the nonlinearity. (With the old
            // random walk of all three kept beside A — 3.8 % on the seed's board — the foot
            // walk read 0.39 % instead of 0.33 % and the drive's tilt 0.48° instead of 0.44°:
            // the same errors counted twice.)
            accel_sensitivity_sigma: accel_parts.map(sensitivity_rms).into(),
            accel_cross_axis_sigma_rad: accel_parts
                .map(|p| cross_axis_rms(p, board.board_misalignment_rad))
                .into(),
            accel_scale_sigma: worst(a, &|p| p.nonlinearity),
            rate_is_interval_mean: false,
            gyro_full_scale_rad_s: Some(worst(g, &|p| p.full_scale_si.unwrap_or(f64::INFINITY)))
                .filter(|v| v.is_finite()),
            accel_full_scale_m_s2: Some(worst(a, &|p| p.full_scale_si.unwrap_or(f64::INFINITY)))
                .filter(|v| v.is_finite()),
            // The board description says what the parts are.
            grade: GradeChoice::AsConfigured,
            ..Self::for_unknown_imu()
        }
    }

    /// For a log or a serial IMU without a board description.
    ///
    /// The bias figures are those of a consumer MEMS IMU (chosen from the datasheets of the
    /// parts such logs come from — InvenSense ICM-20948, Bosch BMI160/BMI088, ST LSM6DSO:
    /// gyro in-run bias stability 2–10 °/h, accelerometer 0.04–0.1 mg — taken at the
    /// pessimistic end and doubled for the temperature changes of a handled board): gyro
    /// 0.005 °/s, accelerometer 0.2 mg, both over 100 s. The white-noise floors are the best
    /// of those datasheets (gyro 0.004 °/s/√Hz, accelerometer 70 µg/√Hz): a rest window
    /// quieter than that is a filtered or quantised log, not a better sensor.
    pub fn for_unknown_imu() -> Self {
        let g = STANDARD_GRAVITY_M_S2;
        // The accelerometers' zero offset of a log: a few mg that no level Null removed (the
        // Null of a log takes the gyros alone), a constant of the unit — and on it the
        // in-run wander of 0.2 mg over 100 s. One Gauss–Markov term carries both when its σ
        // is the offset's and its τ keeps the wander's initial slope 2σ²/τ: 100 s ·
        // (5 / 0.2)² = 62 500 s. A term of 0.2 mg at 100 s (before session 17) told the
        // filter that a 5 mg offset fades by itself: at rest, where a tilt and an offset are
        // one measurement, their variances shrank together within a minute (a simulated still
        // log: the tilt's σ from 0.19° to 0.04° in 30 s) and each zero-velocity update moved both along
        // the direction nothing observes — a still log with white noise alone drifted by
        // 0.1–0.2° of tilt in two minutes (the test
        // `a_still_log_with_white_noise_alone_keeps_its_tilt`; 0.01–0.03° now).
        let accel_offset_m_s2 = 5e-3 * g;
        let accel_wander_m_s2 = 0.2e-3 * g;
        let accel_wander_tau_s = 100.0;
        let bias = ProcessNoise {
            gyro_rad_s_rt_hz: 0.0,
            accel_m_s2_rt_hz: 0.0,
            gyro_bias_rad_s: nalgebra::Vector3::repeat(0.005f64.to_radians()),
            gyro_bias_tau_s: 100.0,
            gyro_bias_fast_rad_s: nalgebra::Vector3::zeros(),
            gyro_bias_fast_tau_s: 1.0,
            accel_bias_m_s2: accel_offset_m_s2,
            accel_bias_tau_s: accel_wander_tau_s * (accel_offset_m_s2 / accel_wander_m_s2).powi(2),
        };
        let floor = ProcessNoise {
            gyro_rad_s_rt_hz: 0.004f64.to_radians(),
            accel_m_s2_rt_hz: 70e-6 * g,
            ..bias
        };
        Self {
            noise: NoiseSource::MeasuredAtRest { bias, floor },
            epoch_hz: 50.0,
            gravity: GravitySettings::default(),
            mag: MagSettings::default(),
            zero_velocity_sigma_m_s: 0.01,
            velocity_lost_sigma_m_s: 0.5,
            zero_rate_floor_rad_s: 7.3e-5,
            heading_from_mag: true,
            declared_heading_sigma_rad: None,
            gps: GpsSettings::default(),
            stance: None,
            // What a 1 s rest window leaves of the gyro offset (noise and the wander), and the
            // accelerometer zero offset above.
            initial_gyro_bias_rad_s: nalgebra::Vector3::repeat(0.05f64.to_radians()),
            // Without one: the zero-rate offset tolerance of those datasheets after factory
            // trim and soldering, ±0.5–3 °/s (ICM-20948 ±5, BMI160 ±3, BMI088 ±1, LSM6DSO ±1,
            // ICM-42688 ±0.5), as 1 σ: 1 °/s.
            unnulled_gyro_bias_rad_s: nalgebra::Vector3::repeat(1f64.to_radians()),
            initial_accel_bias_m_s2: accel_offset_m_s2,
            // The scale and cross-axis states are off (σ 0: they stay zero and move nothing):
            // nothing says what the IMU of a log is, and its errors are left to the random
            // walk below. With the consumer datasheets' figures (2 % sensitivity, 1 %
            // cross-axis as 1 σ) they learnt nothing a log shows: BROAD's five trials 0.67° /
            // 1.38° → 0.71° / 8.1° (inclination / heading; the magnet of trial 33 fixed to the
            // board let its heading run off under the larger σ), the foot walk read as a log
            // (95th percentile over 20 units) 0.41 % → 0.43 %.
            gyro_sensitivity_sigma: nalgebra::Vector3::zeros(),
            gyro_cross_axis_sigma_rad: nalgebra::Vector3::zeros(),
            accel_sensitivity_sigma: nalgebra::Vector3::zeros(),
            accel_cross_axis_sigma_rad: nalgebra::Vector3::zeros(),
            // Consumer gyros: ±1–3 % sensitivity tolerance after factory trim (the datasheets
            // above); 2 %.
            gyro_scale_sigma: 0.02,
            gyro_nonlinearity: None,
            // Consumer accelerometers: ±1–3 % sensitivity and ±1–2 % cross-axis; 2 %.
            accel_scale_sigma: 0.02,
            // Digital MEMS IMUs (the logs and serial devices this is for) output each sample
            // after a decimation filter: the mean rate over the output interval.
            rate_is_interval_mean: true,
            gyro_full_scale_rad_s: None,
            accel_full_scale_m_s2: None,
            level_null: false,
            earth: crate::nav::earth::EarthRotation::FromFirstFix,
            grade: GradeChoice::FromRestWindow,
            // A consumer gyro's turn-on bias (0.1–1 °/s) is tens to hundreds of times the
            // Earth's rotation.
            gyrocompass_bias_rad_s: None,
        }
    }

    /// The same for a fibre-optic, ring-laser or navigation-grade IMU (what `grade` judges a
    /// log's to be from its rest window, or `--imu-grade navigation`): for what a rest window
    /// cannot show, the figures of that class at its pessimistic end, as the consumer figures
    /// are at theirs — gyro in-run bias 0.1 °/h (KVH 1750 0.05 °/h, Leador A15 0.027 °/h;
    /// navigation grade below 0.01 °/h, El-Sheimy & Youssef 2020, Table 1), accelerometer
    /// 100 µg (that table's bound for navigation grade; KVH 1750 50 µg, A15 15 µg), scale
    /// factor 500 ppm for both (the class's largest datasheet figure, the 300 ppm KF-GINS
    /// configures for its A15, with margin: KVH 1750 50 ppm, ring lasers 5–10 ppm). On the
    /// navigation-grade data set of `tests/gps_ins.rs` these give a tilt RMS of 0.010°
    /// against 0.0095° with the A15's own figures and 0.12° with the consumer ones; 1000 ppm
    /// would give 0.017°. The white noise is still measured; its floors drop to 0.001 °/√h and
    /// 10 µg/√Hz (the accelerometers' only where `accel_floor_too`: their window was white
    /// and resolved as well), so that they keep a zero out and nothing more. Such gyros find
    /// north at rest (gyrocompassing): their turn-on bias taken as 1 °/h (chosen: ten times
    /// the in-run figure above, a tactical fibre-optic gyro's run-to-run offset; a
    /// navigation-grade one's is below 0.01 °/h) — at 30° N a heading σ of 4.4° against the
    /// 13 °/h of horizontal rotation, where without it the heading is unknown until the car
    /// drives off.
    pub fn with_navigation_grade(self, accel_floor_too: bool) -> Self {
        let g = STANDARD_GRAVITY_M_S2;
        let noise = match self.noise {
            NoiseSource::MeasuredAtRest { bias, floor } => NoiseSource::MeasuredAtRest {
                bias,
                floor: ProcessNoise {
                    gyro_rad_s_rt_hz: (0.001f64 / 60.0).to_radians(),
                    accel_m_s2_rt_hz: if accel_floor_too {
                        10e-6 * g
                    } else {
                        floor.accel_m_s2_rt_hz
                    },
                    ..floor
                },
            },
            given => given,
        };
        Self {
            noise: noise.with_bias_instability((0.1f64 / 3600.0).to_radians(), 100e-6 * g),
            gyro_scale_sigma: 5e-4,
            gyro_nonlinearity: None,
            accel_scale_sigma: 5e-4,
            gyrocompass_bias_rad_s: Some((1f64 / 3600.0).to_radians()),
            ..self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_given_bias_instability_drives_both_biases_at_its_own_rate() {
        let given = FilterSettings::for_unknown_imu()
            .noise
            .with_bias_instability(1e-6, 1.5e-4);
        let n = given.bias_figures();
        assert_eq!(n.gyro_bias_rad_s, Vector3::repeat(1e-6));
        assert_eq!(n.gyro_bias_tau_s, GIVEN_BIAS_SPAN_S);
        // The accelerometers keep their σ (the unit's offset) and wander as given: the
        // driving noise 2σ²/τ equals 2w²/T.
        let consumer = FilterSettings::for_unknown_imu().noise.bias_figures();
        assert_eq!(n.accel_bias_m_s2, consumer.accel_bias_m_s2);
        let drive = n.accel_bias_m_s2.powi(2) / n.accel_bias_tau_s;
        assert!((drive - 1.5e-4f64.powi(2) / GIVEN_BIAS_SPAN_S).abs() < 1e-15 * drive.max(1.0));
        // The white noise is still measured at rest, above the floors.
        assert!(matches!(given, NoiseSource::MeasuredAtRest { .. }));
    }

    #[test]
    fn the_nonlinearity_term_is_the_full_figure_at_the_rail_and_a_trace_of_it_at_a_cars_rate() {
        // The seed's board: the ENC03 (5 % of 300 °/s) on x and y, the ENV05 (0.5 % of 80 °/s)
        // on z, each axis turning at `rate` for one 20 ms epoch.
        let nl = GyroNonlinearity {
            fraction_of_full_scale: [0.05, 0.05, 0.005],
            full_scale_rad_s: [300f64.to_radians(), 300f64.to_radians(), 80f64.to_radians()],
        };
        let dt = 0.02;
        let on_axis = |k: usize, rate_deg_s: f64| {
            let mut turn = Vector3::zeros();
            turn[k] = rate_deg_s.to_radians() * dt;
            (nl.turn_variance(&turn, dt, 1.0), turn[k])
        };
        // At the rail: the datasheet's figure, σ²·|Δθ| as the rate-blind term has it.
        let (v, turned) = on_axis(0, 300.0);
        assert!((v - 0.05f64.powi(2) * turned).abs() < 1e-12 * v);
        // Beyond it the sensor saturates: no more than the figure.
        let (v, turned) = on_axis(1, 600.0);
        assert!(v <= 0.05f64.powi(2) * turned * (1.0 + 1e-12));
        // A car's turn at 15 °/s: (5 % · (15/300)²)² — a 400th of the share at the rail.
        let (v, turned) = on_axis(0, 15.0);
        let share = 0.05 * (15.0f64 / 300.0).powi(2);
        assert!((v - share.powi(2) * turned).abs() < 1e-12 * v);
        assert!((share - 1.25e-4).abs() < 1e-12);
        // Each axis by its own part: 15 °/s on the ENV05 is 0.005 · (15/80)² of the rate.
        let (v, turned) = on_axis(2, 15.0);
        assert!((v - (0.005 * (15.0f64 / 80.0).powi(2)).powi(2) * turned).abs() < 1e-12 * v);
        // What the noise explains is not counted.
        let turn = Vector3::new(1.0, 0.5, 0.2) * dt;
        let full = nl.turn_variance(&turn, dt, 1.0);
        assert!((nl.turn_variance(&turn, dt, 0.25) - 0.25 * full).abs() < 1e-15);
        assert_eq!(nl.turn_variance(&Vector3::zeros(), dt, 1.0), 0.0);
    }

    #[test]
    fn a_flicker_band_splits_into_a_fast_and_a_slow_half_that_keep_its_variance_and_slope() {
        // The seed's band, 1–1000 s: four terms of σ/2 at 1, 10, 100 and 1000 s.
        let s = flicker_split(0.2, (1.0, 1000.0));
        let half = 0.2 / 2f64.sqrt();
        assert!((s.fast.0 - half).abs() < 1e-12 && (s.slow.0 - half).abs() < 1e-12);
        // τ = σ²_half / Σ σᵢ²/τᵢ: 0.5 / (0.25 · 1.1) s and 0.5 / (0.25 · 0.011) s.
        assert!((s.fast.1 - 1.0 / 0.55).abs() < 1e-9, "{}", s.fast.1);
        assert!((s.slow.1 - 1.0 / 0.0055).abs() < 1e-6, "{}", s.slow.1);
        // One correlation time: a single term, the slow one; the fast part is off.
        let single = flicker_split(0.3, (50.0, 50.0));
        assert_eq!(single.slow, (0.3, 50.0));
        assert_eq!(single.fast.0, 0.0);
        assert!(single.fast.1 > 0.0);
    }

    #[test]
    fn the_seed_board_has_a_fast_gyro_bias_part_and_a_log_has_none() {
        let seed = FilterSettings::from_board(&BoardDescription::seed())
            .noise
            .bias_figures();
        // ENC03 0.1 °/s, ENV05 0.05 °/s: each split in halves.
        let half = 0.1f64.to_radians() / 2f64.sqrt();
        assert!((seed.gyro_bias_fast_rad_s.x - half).abs() < 1e-12);
        assert!((seed.gyro_bias_rad_s.z - half / 2.0).abs() < 1e-12);
        assert!(seed.gyro_bias_fast_tau_s < 2.0 && seed.gyro_bias_tau_s > 150.0);
        let log = FilterSettings::for_unknown_imu().noise.bias_figures();
        assert_eq!(log.gyro_bias_fast_rad_s, nalgebra::Vector3::zeros());
        assert!(log.gyro_bias_fast_tau_s > 0.0);
    }
}

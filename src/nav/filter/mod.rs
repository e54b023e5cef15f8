//! The error-state Kalman filter as a navigation mode: the quaternion strapdown of
//! `nav::strapdown` carries the nominal state at every sample; the 27-state error filter of
//! [`eskf`] keeps its covariance and corrects it from the aid sources — gravity as the plumb
//! line, the magnetometer as a compass, and zero velocity and zero rate at rest — each update
//! injected into the nominal state and the error reset (Solà 2017, §6–7). What the thesis
//! asked for in its outlook (SEED.md §7.2.4, §8–9: a Kalman filter, a compass, more
//! feedback) in place of its constant-rate levelling.
//!
//! Per sample: the nominal state advances, and the sample is summed into the current epoch.
//! Per epoch (`epoch_hz`, 50 Hz): the covariance is propagated over the epoch's interval with
//! its mean specific force, then each aid source is tried in turn on the epoch's means (the
//! mean is also the low-pass the plumb line wants: the sensor noise of one sample is ten
//! times the tilt the filter resolves).
//!
//! Start (Initialize): roll and pitch from the mean specific force of the rest before it
//! (nothing is assumed level — a tilted board stays tilted, its accelerometer offsets are not
//! touched), heading from the magnetometer or declared (the seed's "long axis is north"),
//! position and velocity zero.

pub mod aid;
pub mod eskf;
pub mod hold;
pub mod mag;
pub mod rest;
pub mod settings;
pub mod stance;

use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::nav::gps::{GpsReader, GpsRefusal};
use crate::nav::solution::{Sigma, Solution};
use crate::nav::strapdown::{self, Translation};
use crate::sample::GpsFix;
use crate::sample::SiSample;
use aid::{AID_KINDS, AidKind, AidRecord, AidStatus, CHI2_GATE_999};
use eskf::{ATT, BA, BG, BGF, Cov, ErrorVector, Interval, N, POS, ProcessNoise, SA, SG, VEL, skew};
use hold::AttitudeHold;
use mag::{MagCheck, MagReference};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use rest::{RestDetector, RestSettings, TurnWindow};
pub use settings::{FilterSettings, GpsSettings, GravitySettings, NoiseSource};
use stance::StanceDetector;

/// A read-only snapshot of the filter for the visualiser and the tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterDiagnostics {
    /// The latest record of each aid source (index: [`AidKind::index`]); a GPS record stays
    /// until the next fix.
    pub aids: [AidRecord; AID_KINDS],
    /// Seconds since the last usable GPS fix (None: no fix was ever used).
    pub gps_fix_age_s: Option<f64>,
    /// The rest detector finds the board still.
    pub at_rest: bool,
    /// The stance detector found the foot flat for the whole last epoch (None: no detector,
    /// the board is not foot-mounted).
    pub at_stance: Option<bool>,
    /// The last magnetometer epoch was rejected as disturbed.
    pub mag_disturbed: bool,
    /// A sensor was saturated or stuck in the last epoch.
    pub sensor_fault: bool,
    /// This record closed an epoch (the aid records are new).
    pub epoch: bool,
}

/// Something the filter reports once, for the event log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterEvent {
    Started {
        heading: HeadingStart,
        tilt_deg: f64,
        gyro_noise_deg_s_rt_hz: f64,
        accel_noise_ug_rt_hz: f64,
        /// Zero velocity at every footfall (`--stance on`).
        stance: bool,
    },
    /// The field at Initialize is no plausible Earth field: no compass this run.
    MagUnusable { norm_ut: f64 },
    /// A sensor read its full scale: updates refused while it does.
    Saturated { gyro: bool },
    /// A channel read exactly the same value for `STUCK_S`: updates refused until it moves.
    Stuck { channel: &'static str },
    /// Input that is not a number reached the filter and was skipped.
    NonFinite,
    /// The position was set from a GPS fix (the first after Initialize), σ horizontal, m.
    GpsPositionSet { sigma_m: f64 },
    /// GPS fixes were refused by the gate for `GpsSettings::reacquire_s`: the position (or
    /// velocity) was re-established from the fix, which lay `offset` away (m or m/s).
    GpsReestablished {
        velocity: bool,
        offset: f64,
        after_s: f64,
    },
    /// The heading was taken from the GPS course over ground, moving it by `correction_deg`.
    HeadingFromCourse { correction_deg: f64 },
    /// The receiver lost its fix (an outage) at `t_s`.
    GpsLost { t_s: f64 },
    /// A fix again after `gap_s` without one.
    GpsRegained { gap_s: f64 },
    /// A fix was refused before any test (first of each kind; all are counted).
    GpsRefused(GpsRefusal),
}

/// Where the heading at Initialize came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingStart {
    /// The magnetometer's field (magnetic north).
    Compass,
    /// The seed's declaration: the long axis is north.
    Declared,
    /// Nobody said: the long axis at Initialize is shown as north, the heading σ is that of a
    /// uniform direction, and no update moves it until the GPS course gives it.
    Unknown,
}

/// 1 σ of a heading nothing says anything about, rad: a direction uniform over the circle
/// has σ = π/√3 (104°).
pub const UNKNOWN_HEADING_SIGMA_RAD: f64 = std::f64::consts::PI / 1.732_050_807_568_877_2;

/// The smallest ranges of MEMS IMUs (±2 g, ±125 °/s: BMI160, ICM-42688, LSM6DSO): a reading
/// beyond them can be a clipped one of any IMU, one within them cannot be the rail of one.
const SMALLEST_ACCEL_RANGE_M_S2: f64 = 1.95 * STANDARD_GRAVITY_M_S2;
const SMALLEST_GYRO_RANGE_RAD_S: f64 = 122.0 * std::f64::consts::PI / 180.0;
/// Equal readings in a row at a channel's peak that mark it clipped: three — a live reading
/// beyond 2 g or 125 °/s changes from sample to sample by far more than its resolution.
const CLIPPED_REPEATS: u32 = 3;

/// A channel that keeps one exact value this long is stuck: sensor noise makes every live
/// channel change within a few samples, even at a 12-bit converter's resolution.
pub const STUCK_S: f64 = 2.0;

const CHANNEL_NAMES: [&str; 6] = ["ax", "ay", "az", "wx", "wy", "wz"];

/// Sums over one epoch.
#[derive(Debug, Clone, Copy, Default)]
struct Epoch {
    samples: u32,
    dt_s: f64,
    specific_force_world: Vector3<f64>,
    gyro_raw_body: Vector3<f64>,
    /// Rotation turned over the epoch (Σ ω·dt, body frame), rad, for the scale-factor noise:
    /// the net turn, in which the gyros' noise averages out (the sum of |ω|·dt would not).
    turn_rad: Vector3<f64>,
    /// The same turn resolved for the scale and cross-axis states, sample by sample
    /// ([`Interval::turn_by_axis_world_rad`]).
    turn_by_axis_world_rad: [Matrix3<f64>; 3],
    /// The velocity change resolved for the accelerometers' scale and cross-axis states
    /// ([`Interval::dv_by_axis_world_m_s`]).
    dv_by_axis_world_m_s: [Matrix3<f64>; 3],
    /// Time in which the attitude integrated the gyros (not held at rest), s.
    attitude_dt_s: f64,
    mag_world: Vector3<f64>,
    mag_samples: u32,
    /// Every sample of the epoch was at rest.
    rest: bool,
    /// A sample of the epoch turned slowly by the mean rate (`rest::TurnWindow`).
    turning: bool,
    /// Every sample of the epoch was in a foot's stance (false without the detector).
    stance: bool,
    fault: bool,
}

impl Epoch {
    /// An epoch about to fill: at rest until a sample says otherwise.
    fn start() -> Self {
        Self {
            rest: true,
            stance: true,
            ..Self::default()
        }
    }
}

/// The plumb line: the specific force low-passed in the world frame (first order, time
/// constant `GravitySettings::time_constant_s`), and the attitude low-passed the same way
/// (the accelerometer bias reaches the mean through each sample's attitude). When the filter
/// corrects the attitude, both are turned with it: the past samples were resolved with the
/// old attitude, so the low-pass then holds what they would read in the corrected frame — the
/// quasi-inertial low-pass of VQF (Laidig & Seel 2023, §3.1), here inside the Kalman filter.
#[derive(Debug, Clone, Copy)]
struct PlumbLine {
    force_world: Vector3<f64>,
    world_from_body: Matrix3<f64>,
    /// Sensor time the low-pass has been filling since its last reset, s.
    filled_s: f64,
}

impl Default for PlumbLine {
    fn default() -> Self {
        Self {
            force_world: Vector3::zeros(),
            world_from_body: Matrix3::identity(),
            filled_s: 0.0,
        }
    }
}

/// Welford running mean and variance of a 3-vector, per axis (the rest window's noise).
#[derive(Debug, Clone, Copy, Default)]
struct Spread {
    n: u64,
    mean: Vector3<f64>,
    m2: Vector3<f64>,
}

impl Spread {
    fn add(&mut self, x: &Vector3<f64>) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d.component_mul(&(x - self.mean));
    }
    /// Largest per-axis standard deviation.
    fn sigma(&self) -> Option<f64> {
        (self.n >= 20).then(|| (self.m2 / (self.n - 1) as f64).map(f64::sqrt).max())
    }
}

/// The error-state Kalman filter mode.
pub struct Filter {
    settings: FilterSettings,
    noise: ProcessNoise,
    initialized: bool,
    world_from_body: UnitQuaternion<f64>,
    translation: Translation,
    gyro_bias: Vector3<f64>,
    /// The bias's fast part (`eskf::BGF`); the rate is corrected by the sum.
    gyro_bias_fast: Vector3<f64>,
    /// The gyros' scale and cross-axis error E (see `eskf`): the rate is (I − E)(reading − b).
    gyro_error: Matrix3<f64>,
    accel_bias: Vector3<f64>,
    /// The accelerometers' scale and cross-axis error A (see `eskf`): the specific force is
    /// (reading − b) − A·(reading − b − f₀), f₀ the origin below.
    accel_error: Matrix3<f64>,
    /// The specific force A is measured from, body frame, m/s²: zero, or after a level Null
    /// (`FilterSettings::level_null`) the Null's own — its offsets took up what the
    /// accelerometers read there, A's share included, so A acts on the change since:
    /// f = r − b − A·(r − b − f₀). Taken as a bias instead, that share would have decayed with
    /// the bias's Gauss–Markov time while the offset it stands for stays, and A's sensitivity
    /// terms were then "learnt" from it (the foot walk's vertical sensitivity 20σ off).
    accel_error_origin_body: Vector3<f64>,
    /// The attitude held at rest (`hold`).
    hold: AttitudeHold,
    p: Cov,
    /// The 1 σ of `p` the solution reports, taken whenever `p` changes (its square roots,
    /// once per epoch and fix rather than on every record).
    sigma: Sigma,
    /// Previous sample's corrected rate, world acceleration and time.
    previous: Option<(Vector3<f64>, Vector3<f64>, f64)>,
    epoch: Epoch,
    plumb: PlumbLine,
    /// The heading is known (a compass, a declaration, or a GPS course since): until then no
    /// update moves it — with a σ of 104° every linearised correction of it would be noise.
    heading_known: bool,
    rest: RestDetector,
    /// A slow turn the rest detector's per-sample test misses.
    turn_window: TurnWindow,
    /// The last sample was at rest (a rest's end is where a vehicle's start hides).
    was_still: bool,
    /// The foot's stance detector, where the board is foot-mounted (`--stance on`).
    stance: Option<StanceDetector>,
    mag_ref: Option<MagReference>,
    /// Rest window before Initialize: spreads for the noise, means for the alignment.
    window_accel: Spread,
    window_gyro: Spread,
    window_mag: Spread,
    /// A Null is running (its samples fill the window even after a first Initialize).
    window_open: bool,
    /// First and last sensor time of the window, s (its mean sample interval).
    window_span_s: Option<(f64, f64)>,
    /// Stuck-channel watch: last value and since when it has not changed.
    last_values: [f64; 6],
    unchanged_since_s: [f64; 6],
    /// Samples in a row that repeated the one before, and the largest |value| so far, per
    /// channel: a clipped channel where the range is not known.
    repeats: [u32; 6],
    peak_abs: [f64; 6],
    stuck_reported: [bool; 6],
    saturation_reported: [bool; 2],
    non_finite_reported: bool,
    non_finite_skipped: u64,
    gps: GpsState,
    diagnostics: FilterDiagnostics,
}

/// The filter's GPS bookkeeping.
#[derive(Debug, Clone, Default)]
struct GpsState {
    reader: GpsReader,
    /// The position has been set from a fix since Initialize.
    position_set: bool,
    /// Since when fixes were refused by the gate, fix after fix: [position, velocity], s.
    rejected_since_s: [Option<f64>; 2],
    /// Time of the last usable fix, s.
    last_fix_t_s: Option<f64>,
    /// When the fix was lost, while it is (a usable fix had come before).
    lost_at_s: Option<f64>,
    refusal_reported: [bool; 4],
    /// The last fix's horizontal velocity and its time, s.
    last_velocity: Option<(f64, nalgebra::Vector2<f64>)>,
    /// The last fixes without a velocity, oldest first, for the course between them.
    recent_positions: [Option<PositionFix>; COURSE_FIXES_KEPT],
}

/// A fix without a velocity, kept for the course over ground between fixes.
#[derive(Debug, Clone, Copy)]
struct PositionFix {
    t_s: f64,
    position_world_m: Vector3<f64>,
    /// Horizontal 1 σ, m.
    sigma_m: f64,
    /// The filter's heading at the fix (only its change since matters), rad.
    heading_rad: f64,
}

impl GpsState {
    /// The GPS says the board moves: a fix of the last `GPS_MOVING_WITHIN_S` has a speed
    /// beyond 3σ of its velocity noise.
    fn says_moving(&self, t_s: f64) -> bool {
        self.last_velocity.is_some_and(|(t, v)| {
            t_s - t <= GPS_MOVING_WITHIN_S && v.norm() > 3.0 * crate::nav::gps::VELOCITY_SIGMA_M_S
        })
    }
}

/// The interval between two position fixes whose course may give the heading, s.
const COURSE_FROM_FIXES_S: (f64, f64) = (0.2, 10.0);
/// Fixes kept for the courses between them, one per `COURSE_FIX_SPACING_S` at most: the last
/// ten seconds' at any fix rate.
const COURSE_FIXES_KEPT: usize = 21;
const COURSE_FIX_SPACING_S: f64 = 0.5;
/// The largest σ of a course between fixes that is taken for the heading, rad.
const COURSE_FROM_FIXES_MAX_SIGMA_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// The most the heading may turn (by the gyros) between the two fixes of a course, rad.
const COURSE_FROM_FIXES_STRAIGHT_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// The gyro bias's two parts (`eskf`): the rate is corrected by their sum, so every
/// measurement of the bias sees both.
const GYRO_BIAS_PARTS: [usize; 2] = [BG, BGF];

/// The gyros' scale and cross-axis states (see `eskf`): the plumb line and the compass leave
/// them alone (a Schmidt consider update, as the zero-velocity update does the heading). Both
/// measure the attitude with errors that last seconds — a hand's acceleration, a magnet
/// passed by — and come with the very rotations that make E observable, so E would learn them
/// as scale errors: tried on BROAD with the consumer figures (2 % sensitivity, 1 % cross-axis)
/// learnt from every update, the mean inclination went from 0.67° to 1.51° (trial 31: E's y
/// sensitivity 3.4 % and a z-from-x term of −2.7 % after two minutes of handling). E learns
/// from the velocity aids — zero velocity, GPS, the non-holonomic constraint — whose errors
/// are white at the epoch's scale. The accelerometers' A the same way: the plumb line's
/// hidden acceleration is exactly the error that would teach it a false scale.
const SCALE_STATES: [usize; 18] = {
    let mut states = [0; 18];
    let mut k = 0;
    while k < 9 {
        states[k] = SG + k;
        states[9 + k] = SA + k;
        k += 1;
    }
    states
};

/// What the plumb line's horizontal part may show beyond the tilt's 3σ in a GPS run, m/s²:
/// three times the low-passed noise of a consumer accelerometer (≈ 0.03 m/s² over 2 s) plus
/// the residual bias wander.
const GPS_RUN_PLUMB_SLACK_M_S2: f64 = 0.1;

/// Horizontal speed of the GPS-aided velocity above which the board moves, m/s: ten times
/// the fixes' velocity σ.
const AIDED_MOVING_M_S: f64 = 1.0;

/// How long a GPS velocity speaks for the board's motion, s: one and a half fixes at 1 Hz.
const GPS_MOVING_WITHIN_S: f64 = 1.5;

/// The variance of the gyro bias the rate is corrected by (slow and fast part together) per
/// body axis, rad²/s².
fn gyro_bias_variance(p: &Cov) -> Vector3<f64> {
    Vector3::from_fn(|k, _| {
        let (s, f) = (BG + k, BGF + k);
        p[(s, s)] + p[(f, f)] + 2.0 * p[(s, f)]
    })
}

/// The 1 σ a solution reports from the covariance `p`.
fn sigma_of(p: &Cov) -> Sigma {
    let sd = |k: usize| p[(k, k)].max(0.0).sqrt();
    let v3 = |k: usize| Vector3::new(sd(k), sd(k + 1), sd(k + 2));
    Sigma {
        attitude_world_rad: v3(ATT),
        velocity_world_m_s: v3(VEL),
        position_world_m: v3(POS),
        position_east_north_m2: p[(POS, POS + 1)],
        gyro_bias_body_rad_s: gyro_bias_variance(p).map(|v| v.max(0.0).sqrt()),
        accel_bias_body_m_s2: v3(BA),
        gyro_scale_error_body: Matrix3::from_fn(|i, j| sd(SG + 3 * i + j)),
    }
}

impl Filter {
    pub fn new(settings: FilterSettings) -> Self {
        Self {
            settings,
            noise: settings.noise.bias_figures(),
            initialized: false,
            world_from_body: UnitQuaternion::identity(),
            translation: Translation::default(),
            gyro_bias: Vector3::zeros(),
            gyro_bias_fast: Vector3::zeros(),
            gyro_error: Matrix3::zeros(),
            accel_bias: Vector3::zeros(),
            accel_error: Matrix3::zeros(),
            accel_error_origin_body: Vector3::zeros(),
            hold: AttitudeHold::default(),
            p: Cov::identity(),
            sigma: sigma_of(&Cov::identity()),
            previous: None,
            epoch: Epoch::start(),
            plumb: PlumbLine::default(),
            heading_known: false,
            rest: RestDetector::new(RestSettings::from_noise(0.0, 0.0)),
            turn_window: TurnWindow::default(),
            was_still: false,
            stance: settings.stance.map(StanceDetector::new),
            mag_ref: None,
            window_accel: Spread::default(),
            window_gyro: Spread::default(),
            window_mag: Spread::default(),
            window_open: false,
            window_span_s: None,
            last_values: [f64::NAN; 6],
            unchanged_since_s: [0.0; 6],
            repeats: [0; 6],
            peak_abs: [0.0; 6],
            stuck_reported: [false; 6],
            saturation_reported: [false; 2],
            non_finite_reported: false,
            non_finite_skipped: 0,
            gps: GpsState::default(),
            diagnostics: FilterDiagnostics {
                aids: AidKind::ALL.map(|k| AidRecord::idle(k, 0.0)),
                gps_fix_age_s: None,
                at_rest: false,
                at_stance: None,
                mag_disturbed: false,
                sensor_fault: false,
                epoch: false,
            },
        }
    }

    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    pub fn noise(&self) -> &ProcessNoise {
        &self.noise
    }

    pub fn covariance(&self) -> &Cov {
        &self.p
    }

    /// The accelerometers' scale and cross-axis error A the filter corrects (see `eskf`).
    pub fn accel_scale_error(&self) -> Matrix3<f64> {
        self.accel_error
    }

    /// A Null started: the rest window starts again (and fills while the Null runs, also
    /// after a first Initialize).
    pub fn rest_window_start(&mut self) {
        self.window_open = true;
        self.window_accel = Spread::default();
        self.window_gyro = Spread::default();
        self.window_mag = Spread::default();
        self.window_span_s = None;
    }

    /// Initialize: align on the rest window (its means after the front end's corrections).
    /// `null_means`: the mean specific force and rate of the Null, if one ran, in the units
    /// the records now have (its own window otherwise).
    pub fn initialize(
        &mut self,
        null_means: Option<(Vector3<f64>, Vector3<f64>)>,
        events: &mut Vec<FilterEvent>,
    ) {
        // The Null's mean, else the filter's own window, else (no rest seen at all) level.
        let plausible = |f: &Vector3<f64>| f.norm() > 0.5 * STANDARD_GRAVITY_M_S2;
        let f_mean = null_means
            .map(|(f, _)| f)
            .filter(plausible)
            .or(Some(self.window_accel.mean).filter(plausible))
            .unwrap_or(Vector3::z() * STANDARD_GRAVITY_M_S2);
        // The window's mean sample interval (0.01 s where it had fewer than two samples).
        let dt = match self.window_span_s {
            Some((t0, t1)) if t1 > t0 && self.window_accel.n > 1 => {
                (t1 - t0) / (self.window_accel.n - 1) as f64
            }
            _ => 0.01,
        };
        // Measured white noise where the settings ask for it.
        if let NoiseSource::MeasuredAtRest { bias, floor } = self.settings.noise {
            let density = |sigma: Option<f64>, floor: f64| match sigma {
                // White noise of density d (a datasheet's figure, the angle or velocity random
                // walk coefficient) sampled every dt has σ² = d²/dt (IEEE Std 952, Annex C) —
                // the same d the process noise d²·dt and the epoch means' d²/T assume.
                Some(s) => (s * dt.sqrt()).max(floor),
                _ => floor,
            };
            self.noise = ProcessNoise {
                gyro_rad_s_rt_hz: density(self.window_gyro.sigma(), floor.gyro_rad_s_rt_hz),
                accel_m_s2_rt_hz: density(self.window_accel.sigma(), floor.accel_m_s2_rt_hz),
                ..bias
            };
        }
        // Per-sample σ for the rest detector: σ = d/√dt.
        let per_sample = |d: f64| d / dt.sqrt();
        self.rest = RestDetector::new(RestSettings::from_noise(
            per_sample(self.noise.gyro_rad_s_rt_hz) * 3f64.sqrt(),
            per_sample(self.noise.accel_m_s2_rt_hz),
        ));
        self.turn_window = TurnWindow::new(self.rest.settings());

        // Roll and pitch: the rotation taking the measured up to the world's up, the smallest
        // one (no heading from gravity).
        let up_body = f_mean.normalize();
        let tilt = UnitQuaternion::rotation_between(&up_body, &Vector3::z()).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
        let mut world_from_body = tilt;
        // Heading: about the world's up, so that the long axis is north, or the field is.
        let heading_of =
            |q: &UnitQuaternion<f64>| crate::attitude::EulerAngles::from_quaternion(q).heading_rad;
        world_from_body =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading_of(&world_from_body))
                * world_from_body;
        let mut from_mag = false;
        self.mag_ref = None;
        if self.window_mag.n > 0 {
            // The field is judged first (norm and dip do not depend on the heading); only an
            // Earth field may set the heading.
            let field_world = world_from_body * self.window_mag.mean;
            if MagReference::learn(&field_world, &self.settings.mag).is_none() {
                events.push(FilterEvent::MagUnusable {
                    norm_ut: field_world.norm(),
                });
            } else {
                if self.settings.heading_from_mag {
                    // Turn the field's horizontal part to north (magnetic; declination unknown).
                    let az = mag::azimuth_rad(&field_world);
                    world_from_body =
                        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), az) * world_from_body;
                    from_mag = true;
                }
                self.mag_ref = MagReference::learn(
                    &(world_from_body * self.window_mag.mean),
                    &self.settings.mag,
                );
            }
        }
        self.world_from_body = world_from_body;
        self.translation = Translation::default();
        self.gyro_bias = Vector3::zeros();
        self.gyro_bias_fast = Vector3::zeros();
        self.gyro_error = Matrix3::zeros();
        self.accel_bias = Vector3::zeros();
        self.accel_error = Matrix3::zeros();
        self.hold.clear();
        self.previous = None;

        // Initial covariance: the tilt is as good as the rest window's mean and the
        // accelerometer bias allow, the heading as the compass or the declaration.
        let s = &self.settings;
        let n_window = self.window_accel.n.max(1) as f64;
        let tilt_sigma = (s.initial_accel_bias_m_s2.powi(2)
            + self.noise.accel_m_s2_rt_hz.powi(2) / (n_window * dt))
            .sqrt()
            / STANDARD_GRAVITY_M_S2;
        let (heading_start, heading_sigma) = match (from_mag, s.declared_heading_sigma_rad) {
            (true, _) => (HeadingStart::Compass, s.mag.heading_sigma_rad),
            (false, Some(sigma)) => (HeadingStart::Declared, sigma),
            (false, None) => (HeadingStart::Unknown, UNKNOWN_HEADING_SIGMA_RAD),
        };
        self.heading_known = heading_start != HeadingStart::Unknown;
        let mut p = Cov::zeros();
        let mut set = |start: usize, sigma: [f64; 3]| {
            for k in 0..3 {
                p[(start + k, start + k)] = sigma[k] * sigma[k];
            }
        };
        set(ATT, [tilt_sigma, tilt_sigma, heading_sigma]);
        set(VEL, [1e-3; 3]);
        set(POS, [1e-3; 3]);
        set(BG, s.initial_gyro_bias_rad_s.into());
        set(BGF, self.noise.gyro_bias_fast_rad_s.into());
        set(BA, [s.initial_accel_bias_m_s2; 3]);
        for i in 0..3 {
            for j in 0..3 {
                let (gyro, accel) = if i == j {
                    (s.gyro_sensitivity_sigma[i], s.accel_sensitivity_sigma[i])
                } else {
                    (
                        s.gyro_cross_axis_sigma_rad[i],
                        s.accel_cross_axis_sigma_rad[i],
                    )
                };
                p[(SG + 3 * i + j, SG + 3 * i + j)] = gyro * gyro;
                p[(SA + 3 * i + j, SA + 3 * i + j)] = accel * accel;
            }
        }
        // A level Null's offsets hold what A read at the Null's attitude: A then acts on the
        // specific force's change since (see the field).
        self.accel_error_origin_body = if self.settings.level_null && null_means.is_some() {
            f_mean
        } else {
            Vector3::zeros()
        };
        self.p = p;
        self.sigma = sigma_of(&self.p);
        self.epoch = Epoch::start();
        // The rest window's mean is as good a plumb line as a full low-pass.
        self.plumb = PlumbLine {
            force_world: world_from_body * f_mean,
            world_from_body: world_from_body.to_rotation_matrix().into_inner(),
            filled_s: self.settings.gravity.time_constant_s,
        };
        self.rest.reset();
        self.turn_window.reset();
        if let Some(d) = &mut self.stance {
            d.reset();
        }
        // The position is the world origin until a fix says where the board is.
        self.gps = GpsState {
            reader: std::mem::take(&mut self.gps.reader),
            ..GpsState::default()
        };
        self.initialized = true;
        self.window_open = false;
        events.push(FilterEvent::Started {
            heading: heading_start,
            tilt_deg: up_body.angle(&Vector3::z()).to_degrees(),
            gyro_noise_deg_s_rt_hz: self.noise.gyro_rad_s_rt_hz.to_degrees(),
            accel_noise_ug_rt_hz: self.noise.accel_m_s2_rt_hz / STANDARD_GRAVITY_M_S2 * 1e6,
            stance: self.stance.is_some(),
        });
    }

    /// The current solution (identity and zeros before Initialize).
    pub fn solution(&self) -> Solution {
        Solution {
            world_from_body: self.world_from_body,
            angles: crate::attitude::EulerAngles::from_quaternion(&self.world_from_body),
            velocity_world_m_s: self.translation.velocity_world_m_s,
            position_world_m: self.translation.position_world_m,
            gyro_bias_body_rad_s: self.gyro_bias_total(),
            accel_bias_body_m_s2: self.accel_bias,
            gyro_scale_error_body: self.gyro_error,
            sigma: self.initialized.then_some(self.sigma),
        }
    }

    /// The variance of the gyro bias the rate is corrected by (slow and fast part together)
    /// per body axis, rad²/s².
    fn gyro_bias_variance(&self) -> Vector3<f64> {
        gyro_bias_variance(&self.p)
    }

    /// The gyro bias the rate is corrected by: the sum of its slow and fast part.
    fn gyro_bias_total(&self) -> Vector3<f64> {
        self.gyro_bias + self.gyro_bias_fast
    }

    /// Records skipped because a value was not a number (the first is also an event; the
    /// total is in the closing summary).
    pub fn non_finite_skipped(&self) -> u64 {
        self.non_finite_skipped
    }

    pub fn diagnostics(&self) -> &FilterDiagnostics {
        &self.diagnostics
    }

    /// One record (compensated and nulled by the front end).
    pub fn process(&mut self, imu: &SiSample, events: &mut Vec<FilterEvent>) {
        self.diagnostics.epoch = false;
        let finite = imu.accel_body_m_s2.iter().all(|v| v.is_finite())
            && imu.gyro_body_rad_s.iter().all(|v| v.is_finite())
            && imu.t_s.is_finite();
        if !finite {
            self.non_finite_skipped += 1;
            if !self.non_finite_reported {
                self.non_finite_reported = true;
                events.push(FilterEvent::NonFinite);
            }
            return;
        }
        let mag = imu.mag_body_ut.filter(|m| m.iter().all(|v| v.is_finite()));
        let fault = self.watch_faults(imu, events);
        if !self.initialized || self.window_open {
            let first = self.window_span_s.map_or(imu.t_s, |(t0, _)| t0);
            self.window_span_s = Some((first, imu.t_s));
            self.window_accel.add(&imu.accel_body_m_s2);
            self.window_gyro.add(&imu.gyro_body_rad_s);
            if let Some(m) = mag {
                self.window_mag.add(&m);
            }
        }
        if !self.initialized {
            self.previous = Some((Vector3::zeros(), Vector3::zeros(), imu.t_s));
            return;
        }

        let rate = (Matrix3::identity() - self.gyro_error)
            * (imu.gyro_body_rad_s - self.gyro_bias_total());
        let unbiased = imu.accel_body_m_s2 - self.accel_bias;
        let force = unbiased - self.accel_error * (unbiased - self.accel_error_origin_body);
        let Some((rate0, accel0, t0)) = self.previous else {
            let accel = strapdown::accel_world_m_s2(&self.world_from_body, &force);
            self.previous = Some((rate, accel, imu.t_s));
            return;
        };
        let dt = (imu.t_s - t0).max(0.0);
        // A sample is either the rate at its instant (an analog gyro sampled by a DAQ: the two
        // samples of an interval both count, trapezoid and coning term) or the rate averaged
        // over the interval that ends at it (a digital MEMS IMU's decimation filter): then the
        // interval turns by that sample's rate alone — half a sample earlier than the
        // trapezoid, 1.8 ms at 285 Hz, which at the 600 °/s of a swung hand is a degree.
        let (rate0, accel0) = if self.settings.rate_is_interval_mean {
            let accel = strapdown::accel_world_m_s2(&self.world_from_body, &force);
            (rate, accel)
        } else {
            (rate0, accel0)
        };
        // At rest the attitude is held (`hold`). Against integrating the gyros there
        // (`accuracy`, 20 seeds): tilt at rest 0.118° → 0.090°, heading drift 0.024° →
        // 0.009°, the drive's 30 s outage 40.9 → 40.0 m, BROAD's mean unchanged (three
        // trials 0.02° better); circle70 0.983° → 1.013°, swing70 0.667° → 0.676° (with the
        // slow-turn window below: 0.950°, 0.653°).
        let still = self.rest.update(imu.t_s, rate.norm(), &force);
        // A vehicle pulls away smoothly: its acceleration grows from zero, below the
        // detector's thresholds for the first tenths of a second, in which the zero-velocity
        // updates held a speed it already had (the drive: 0.02 m/s against a σ of 0.004 m/s
        // 0.2 s into a start, a velocity NEES of 24). When a rest ends in a run with GPS (the
        // runs of a vehicle, as for the plumb line), the velocity's σ is given what a board
        // reaches at the threshold acceleration over the detector's hold time. Not for a
        // board without GPS: a foot lifts at once, and the inflation cost the foot walk
        // 0.33 % → 0.38 % (without `--stance` 0.34 % → 3.9 %).
        if self.was_still && !still && self.gps.position_set {
            let rs = self.rest.settings();
            let v_m_s = rs.max_accel_deviation_m_s2 * rs.min_still_s;
            for k in 0..3 {
                self.p[(VEL + k, VEL + k)] += v_m_s * v_m_s;
            }
            self.sigma = sigma_of(&self.p);
        }
        self.was_still = still;
        // A slow turn below the detector's threshold is no rest for the gyros (`TurnWindow`):
        // neither held nor taken for their bias. Only a still sample needs the test (a moving
        // one is neither held nor in a resting epoch), but every sample fills the window.
        self.turn_window.add(imu.t_s, &rate);
        let turning = still && {
            let bias_sigma_rad_s = self.gyro_bias_variance().sum().max(0.0).sqrt();
            self.turn_window.turning(bias_sigma_rad_s)
        };
        self.epoch.turning |= turning;
        let held_dt_s = if still && !turning {
            let turn = strapdown::rotation_increment(&rate0, &rate, dt);
            self.hold.hold(imu.t_s, dt, turn, self.rest.min_still_s())
        } else {
            self.hold.release(&mut self.world_from_body);
            self.world_from_body =
                strapdown::quaternion_step(&self.world_from_body, &rate0, &rate, dt);
            0.0
        };
        // One rotation matrix per sample for the specific force, the field and the plumb line.
        let c = self.world_from_body.to_rotation_matrix().into_inner();
        let force_world = c * force;
        let accel = force_world + strapdown::gravity_world_m_s2();
        self.translation.step(&accel0, &accel, dt);
        self.previous = Some((rate, accel, imu.t_s));

        let stance = self
            .stance
            .as_mut()
            .is_some_and(|d| d.update(imu.t_s, &force, &rate));
        let e = &mut self.epoch;
        e.samples += 1;
        e.dt_s += dt;
        e.specific_force_world += force_world;
        e.gyro_raw_body += imu.gyro_body_rad_s;
        e.attitude_dt_s += dt - held_dt_s;
        e.turn_rad += rate * dt;
        eskf::add_by_axis(&mut e.turn_by_axis_world_rad, &c, &(rate * dt));
        eskf::add_by_axis(
            &mut e.dv_by_axis_world_m_s,
            &c,
            &((force - self.accel_error_origin_body) * dt),
        );
        if let Some(m) = mag {
            e.mag_world += c * m;
            e.mag_samples += 1;
        }
        e.rest &= still;
        e.stance &= stance;
        e.fault |= fault;
        let pl = &mut self.plumb;
        if fault {
            // The low-pass would hold the faulty sample for a time constant: start it again.
            *pl = PlumbLine::default();
        }
        let alpha = if pl.filled_s == 0.0 {
            1.0
        } else {
            (dt / self.settings.gravity.time_constant_s).min(1.0)
        };
        pl.force_world += (force_world - pl.force_world) * alpha;
        pl.world_from_body += (c - pl.world_from_body) * alpha;
        pl.filled_s += dt;
        if e.dt_s >= 1.0 / self.settings.epoch_hz {
            self.close_epoch(imu.t_s);
        }
    }

    /// Saturation and stuck channels; returns whether this sample is faulty.
    fn watch_faults(&mut self, imu: &SiSample, events: &mut Vec<FilterEvent>) -> bool {
        let s = &self.settings;
        let values = [
            imu.accel_body_m_s2.x,
            imu.accel_body_m_s2.y,
            imu.accel_body_m_s2.z,
            imu.gyro_body_rad_s.x,
            imu.gyro_body_rad_s.y,
            imu.gyro_body_rad_s.z,
        ];
        // Within 2 % of full scale is at it: the analog chain's offsets shift the rail a little.
        let near = |v: f64, fs: Option<f64>| fs.is_some_and(|fs| v.abs() >= 0.98 * fs);
        // Where the range is not known (another IMU's log), a clipped channel shows as its
        // largest value so far, beyond the smallest range any IMU has, read again and again.
        let mut clipped = [false; 6];
        for (k, &v) in values.iter().enumerate() {
            let peak = &mut self.peak_abs[k];
            *peak = peak.max(v.abs());
            self.repeats[k] = if v == self.last_values[k] {
                self.repeats[k].saturating_add(1)
            } else {
                0
            };
            let range_known = if k < 3 {
                s.accel_full_scale_m_s2.is_some()
            } else {
                s.gyro_full_scale_rad_s.is_some()
            };
            let smallest_range = if k < 3 {
                SMALLEST_ACCEL_RANGE_M_S2
            } else {
                SMALLEST_GYRO_RANGE_RAD_S
            };
            clipped[k] = !range_known
                && v.abs() >= smallest_range
                && v.abs() >= *peak
                && self.repeats[k] + 1 >= CLIPPED_REPEATS;
        }
        let sat_accel = values[..3]
            .iter()
            .any(|&v| near(v, s.accel_full_scale_m_s2))
            || clipped[..3].contains(&true);
        let sat_gyro = values[3..]
            .iter()
            .any(|&v| near(v, s.gyro_full_scale_rad_s))
            || clipped[3..].contains(&true);
        for (k, sat) in [sat_accel, sat_gyro].into_iter().enumerate() {
            if sat && !self.saturation_reported[k] {
                self.saturation_reported[k] = true;
                events.push(FilterEvent::Saturated { gyro: k == 1 });
            }
        }
        let mut stuck = false;
        for (k, &v) in values.iter().enumerate() {
            if v != self.last_values[k] {
                self.last_values[k] = v;
                self.unchanged_since_s[k] = imu.t_s;
            } else if imu.t_s - self.unchanged_since_s[k] >= STUCK_S {
                stuck = true;
                if !self.stuck_reported[k] {
                    self.stuck_reported[k] = true;
                    events.push(FilterEvent::Stuck {
                        channel: CHANNEL_NAMES[k],
                    });
                }
            }
        }
        sat_accel || sat_gyro || stuck
    }

    fn close_epoch(&mut self, t_s: f64) {
        let e = std::mem::replace(&mut self.epoch, Epoch::start());
        let n = f64::from(e.samples);
        let iv = Interval {
            world_from_body: self.world_from_body,
            specific_force_world_m_s2: e.specific_force_world / n,
            turn_by_axis_world_rad: e.turn_by_axis_world_rad,
            dv_by_axis_world_m_s: e.dv_by_axis_world_m_s,
            dt_s: e.dt_s,
            attitude_dt_s: e.attitude_dt_s.max(0.0),
        };
        eskf::propagate(&mut self.p, &iv, &self.noise);
        // The fast part is a Gauss–Markov process about zero: its expectation decays with it.
        self.gyro_bias_fast *= (-e.dt_s / self.noise.gyro_bias_fast_tau_s).exp();
        // The scale error the states E do not model (the nonlinearity): a random walk in
        // the angle turned (see the settings). The scale error multiplies the true turn;
        // the measured one also holds the gyros' white noise, whose 3-D turn over the epoch
        // has a per-axis σ of d·√T. Its part up to three times that norm's RMS (3·√3·d·√T,
        // beyond which noise alone goes once in 10⁵ epochs) is taken off: at rest, and on a
        // car's straights, the noise fed this term 100× the gyros' own angle random walk
        // (3e-5 rad²/s on the seed's board), a tilt and heading σ that no error backed.
        // Taken off (`accuracy`, 20 seeds): tilt at rest 0.286° → 0.123°, the drive's tilt
        // 0.55° → 0.46° and its 30 s outage 55 m → 37 m; the heading drift at rest 0.013° →
        // 0.067° (likely: its smaller σ no longer dilutes its correlation with the vertical
        // gyro bias, through which the zero-rate updates move it; not measured) and the
        // gyro biases within 2σ 54 → 49 of 60 (README, "consistency").
        let noise_turn_rad = 3.0 * self.noise.gyro_rad_s_rt_hz * (3.0 * e.dt_s).sqrt();
        let turned_rad = (e.turn_rad.norm() - noise_turn_rad).max(0.0);
        let scale_var = self.settings.gyro_scale_sigma.powi(2) * turned_rad;
        for k in 0..3 {
            self.p[(ATT + k, ATT + k)] += scale_var;
        }
        // The accelerometers' scale and cross-axis errors, the same way in the velocity change
        // (the epoch's mean acceleration, gravity removed, over its interval).
        let dv_m_s =
            ((iv.specific_force_world_m_s2 + strapdown::gravity_world_m_s2()) * e.dt_s).norm();
        let accel_scale_var = self.settings.accel_scale_sigma.powi(2) * dv_m_s * 1.0;
        for k in 0..3 {
            self.p[(VEL + k, VEL + k)] += accel_scale_var;
        }
        if !self.heading_known {
            // Without a heading the direction of the horizontal velocity is unknown too (the
            // linearised heading error covers small turns of it, not a quarter turn): each
            // horizontal axis is then at least as uncertain as the speed, so that the GPS fixes
            // hold the velocity and position until the course gives the heading.
            let speed_m_s = self.translation.velocity_world_m_s.xy().norm();
            for k in 0..2 {
                let v = &mut self.p[(VEL + k, VEL + k)];
                *v = v.max(speed_m_s.powi(2));
            }
        }

        // The GPS records are the fixes' (kept until the next); the others are this epoch's.
        let mut aids = AidKind::ALL.map(|k| {
            if k.per_fix() {
                self.diagnostics.aids[k.index()]
            } else {
                AidRecord::idle(k, t_s)
            }
        });
        if e.fault {
            // A saturated or stuck sensor corrupts every measurement of the epoch, the
            // compass's too (its field was resolved with an attitude a saturated gyro spoilt).
            for a in aids.iter_mut().filter(|a| !a.kind.per_fix()) {
                a.status = AidStatus::RejectedSensorFault;
            }
        } else {
            // The compass first: its field was resolved with the attitude before this epoch's
            // updates, which would otherwise be counted again in its innovation.
            if e.mag_samples > 0
                && let Some(reference) = self.mag_ref
            {
                let field_world = e.mag_world / f64::from(e.mag_samples);
                aids[AidKind::MagHeading.index()] = self.mag_heading(t_s, &reference, &field_world);
            }
            let gps_moving = self.gps.says_moving(t_s);
            let moving = gps_moving || self.moving_by_aided_velocity();
            // A foot in stance is still while its walker moves on: neither the GPS's speed
            // nor the aided one speaks against its zero velocity. No zero-rate update at a
            // stance: a flat foot still rolls (the detector allows 17 °/s), a resting board
            // does not.
            if e.stance || (e.rest && !moving) {
                // A foot-mounted board's rest is a long stance (the rest detector also fires
                // in the last part of each stance of a walk): its updates leave the same
                // states alone.
                aids[AidKind::ZeroVelocity.index()] =
                    self.zero_velocity(t_s, self.stance.is_some());
            } else if e.rest {
                aids[AidKind::ZeroVelocity.index()].status = AidStatus::RejectedMoving;
            }
            if e.rest && e.turning {
                aids[AidKind::ZeroRate.index()].status = AidStatus::RejectedTurning;
            } else if e.rest {
                aids[AidKind::ZeroRate.index()] =
                    self.zero_rate(t_s, &(e.gyro_raw_body / n), e.dt_s);
            }
            // After a fault the low-pass refills before it is a plumb line again.
            // A walking foot's plumb line would average its swings' accelerations into tilt;
            // its stances give the tilt through the zero-velocity updates instead.
            let plumb_at_rest_only = self.gps.position_set || self.stance.is_some();
            if plumb_at_rest_only && (moving || !e.rest) {
                // In a run with GPS the plumb line is used at rest only. Moving, the velocity
                // fixes carry the tilt (a tilt error shows as g·δθ of horizontal acceleration),
                // while the plumb line would take the board's own accelerations for tilt — the
                // seed's carousel problem (§7.1.6), and worse in a car: a smooth acceleration
                // of 1.5 m/s² changes |f| by 0.1 m/s², below what the norm test and the rest
                // detector see (measured in the drive: 1.2° of pitch at every start).
                aids[AidKind::Gravity.index()].status = AidStatus::RejectedMoving;
            } else if self.plumb.filled_s >= self.settings.gravity.time_constant_s {
                aids[AidKind::Gravity.index()] = self.gravity(t_s, e.dt_s);
            }
            if self.settings.gps.non_holonomic && !e.rest {
                aids[AidKind::NonHolonomic.index()] = self.non_holonomic(t_s);
            }
        }
        self.diagnostics.gps_fix_age_s = self.gps.last_fix_t_s.map(|t| t_s - t);
        self.diagnostics.mag_disturbed =
            aids[AidKind::MagHeading.index()].status == AidStatus::RejectedDisturbance;
        self.diagnostics.aids = aids;
        self.diagnostics.at_rest = e.rest;
        self.diagnostics.at_stance = self.stance.as_ref().map(|_| e.stance);
        self.diagnostics.sensor_fault = e.fault;
        self.diagnostics.epoch = true;
        self.sigma = sigma_of(&self.p);
    }

    /// Try one measurement: gate, update, inject. Fills the record's statistics and status.
    fn try_update<const M: usize>(
        &mut self,
        record: &mut AidRecord,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
        y: &SVector<f64, M>,
    ) {
        self.try_update_considering(record, h, r, y, &[]);
    }

    /// [`Self::try_update`] leaving the error states `considered` as they are (see
    /// [`eskf::update_considering`]).
    fn try_update_considering<const M: usize>(
        &mut self,
        record: &mut AidRecord,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
        y: &SVector<f64, M>,
        considered: &[usize],
    ) {
        for k in 0..M {
            record.innovation[k] = y[k];
        }
        let Some((inn, gain)) = eskf::innovation(&self.p, h, r, y) else {
            record.status = AidStatus::RejectedGate;
            return;
        };
        for k in 0..M {
            record.variance[k] = inn.variance[k];
        }
        record.test_ratio = inn.test_ratio;
        if inn.test_ratio > CHI2_GATE_999[M - 1] {
            record.status = AidStatus::RejectedGate;
            return;
        }
        let dx = if self.heading_known || considered.contains(&(ATT + 2)) {
            eskf::update_considering(&mut self.p, &gain, y, considered)
        } else {
            let mut with_heading = [0; N];
            with_heading[..considered.len()].copy_from_slice(considered);
            with_heading[considered.len()] = ATT + 2;
            let all = &with_heading[..=considered.len()];
            eskf::update_considering(&mut self.p, &gain, y, all)
        };
        self.inject(&dx);
        record.status = AidStatus::Accepted;
    }

    /// Move the error estimate into the nominal state and reset the error to zero; the
    /// covariance follows the reset's Jacobian G = I + ½[δθ]× on the attitude block (Solà
    /// 2017, §7.2, for a world-frame error).
    fn inject(&mut self, dx: &ErrorVector) {
        let v = |k: usize| Vector3::new(dx[k], dx[k + 1], dx[k + 2]);
        let dtheta = v(ATT);
        let turn = UnitQuaternion::from_scaled_axis(dtheta);
        self.world_from_body =
            UnitQuaternion::new_normalize((turn * self.world_from_body).into_inner());
        self.translation.velocity_world_m_s += v(VEL);
        self.translation.position_world_m += v(POS);
        self.gyro_bias += v(BG);
        self.gyro_bias_fast += v(BGF);
        let d_gyro_error = Matrix3::from_row_slice(&dx.as_slice()[SG..SG + 9]);
        self.gyro_error += d_gyro_error;
        self.accel_bias += v(BA);
        self.accel_error += Matrix3::from_row_slice(&dx.as_slice()[SA..SA + 9]);
        // The plumb line's past samples were resolved with the old attitude: turn them too.
        self.plumb.force_world = turn * self.plumb.force_world;
        self.plumb.world_from_body =
            turn.to_rotation_matrix().into_inner() * self.plumb.world_from_body;
        // G is the identity but for its attitude block: G P Gᵀ changes the attitude rows and
        // columns only.
        eskf::reset_attitude(&mut self.p, &(Matrix3::identity() + skew(&dtheta) * 0.5));
        // The previous sample's corrected rate carries the old gyro bias; the next interval's
        // two-sample step starts from the corrected one.
        if let Some((rate, accel, t)) = self.previous {
            self.previous = Some((rate - v(BG) - v(BGF) - d_gyro_error * rate, accel, t));
        }
    }

    /// A GPS epoch: position and, where the fix has it, horizontal velocity, each gated and
    /// used, or re-established when the gate has refused the fixes for
    /// `GpsSettings::reacquire_s`. Returns the two aid records.
    ///
    /// The fix lies between the last sample and the next (the sources deliver items in time
    /// order), so the nominal state is moved to the fix's time by its velocity; the covariance
    /// is the one of the last epoch, at most one epoch (20 ms) old.
    ///
    /// `position_world_m` is where the navigation placed the fix in its world (`nav::frame`;
    /// None: the fix has no usable position).
    pub fn gps(
        &mut self,
        fix: &GpsFix,
        position_world_m: Option<Vector3<f64>>,
        events: &mut Vec<FilterEvent>,
    ) -> [AidRecord; 2] {
        let records = self.gps_epoch(fix, position_world_m, events);
        self.sigma = sigma_of(&self.p);
        records
    }

    fn gps_epoch(
        &mut self,
        fix: &GpsFix,
        position_world_m: Option<Vector3<f64>>,
        events: &mut Vec<FilterEvent>,
    ) -> [AidRecord; 2] {
        let mut pos = AidRecord::idle(AidKind::GpsPosition, fix.t_s);
        let mut vel = AidRecord::idle(AidKind::GpsVelocity, fix.t_s);
        if !self.initialized {
            return [pos, vel];
        }
        let speed = self.translation.velocity_world_m_s.norm();
        let m = match self.gps.reader.read(fix, position_world_m, speed) {
            Ok(m) => m,
            Err(refusal) => {
                if refusal == GpsRefusal::NoFix {
                    if self.gps.last_fix_t_s.is_some() && self.gps.lost_at_s.is_none() {
                        events.push(FilterEvent::GpsLost { t_s: fix.t_s });
                        self.gps.lost_at_s = Some(fix.t_s);
                    }
                } else {
                    pos.status = AidStatus::RejectedFix;
                    vel.status = AidStatus::RejectedFix;
                    if !self.gps.refusal_reported[refusal.index()] {
                        self.gps.refusal_reported[refusal.index()] = true;
                        events.push(FilterEvent::GpsRefused(refusal));
                    }
                }
                self.keep_gps_records(pos, vel);
                return [pos, vel];
            }
        };
        if let Some(lost) = self.gps.lost_at_s.take() {
            events.push(FilterEvent::GpsRegained {
                gap_s: m.t_s - lost,
            });
        }
        self.gps.last_fix_t_s = Some(m.t_s);
        let t_now = self.previous.map_or(m.t_s, |p| p.2);
        let ahead_s = m.t_s - t_now;
        let c = self.world_from_body.to_rotation_matrix().into_inner();
        let lever_world = c * self.settings.gps.lever_arm_body_m;
        let v = self.translation.velocity_world_m_s;

        // Position.
        pos.observation = m.position_world_m.into();
        let predicted = self.translation.position_world_m + v * ahead_s + lever_world;
        let var = m.sigma_m.map(|s| s * s);
        let y = m.position_world_m - predicted;
        let reset = if self.gps.position_set {
            let mut h = SMatrix::<f64, 3, N>::zeros();
            h.fixed_view_mut::<3, 3>(0, POS)
                .copy_from(&Matrix3::identity());
            // The antenna at C·l: a rotation δθ moves it by δθ × (C l) = −[C l]× δθ.
            h.fixed_view_mut::<3, 3>(0, ATT)
                .copy_from(&(-skew(&lever_world)));
            // Moving the state to the fix's time: δp(t + Δt) = δp + Δt·δv.
            h.fixed_view_mut::<3, 3>(0, VEL)
                .copy_from(&(Matrix3::identity() * ahead_s));
            self.try_update(&mut pos, &h, &Matrix3::from_diagonal(&var), &y);
            let lasting = self.persistently_rejected(0, &pos);
            if lasting {
                events.push(FilterEvent::GpsReestablished {
                    velocity: false,
                    offset: y.norm(),
                    after_s: self.settings.gps.reacquire_s,
                });
            }
            lasting
        } else {
            // Where the board is in the GPS's world is not known before the first fix.
            pos.innovation = y.into();
            pos.variance = var.into();
            self.gps.position_set = true;
            events.push(FilterEvent::GpsPositionSet {
                sigma_m: m.sigma_m.x.max(m.sigma_m.y),
            });
            true
        };
        if reset {
            let at = self.translation.position_world_m + y;
            self.reset_block(POS, &at, &var, [true; 3]);
            pos.status = AidStatus::Reset;
        }

        if m.velocity_world_m_s.is_none() {
            self.course_from_fixes(
                m.t_s,
                &m.position_world_m,
                m.sigma_m.x.max(m.sigma_m.y),
                events,
            );
        }

        // Horizontal velocity.
        if let Some(vh) = m.velocity_world_m_s {
            self.gps.last_velocity = Some((m.t_s, vh));
            vel.observation = [vh.x, vh.y, f64::NAN];
            let var_v = crate::nav::gps::VELOCITY_SIGMA_M_S.powi(2);
            let heading_sigma = self.p[(ATT + 2, ATT + 2)].max(0.0).sqrt();
            let gs = self.settings.gps;
            let fast = vh.norm() >= gs.course_heading_min_speed_m_s;
            let course_sigma = crate::nav::gps::VELOCITY_SIGMA_M_S / vh.norm().max(1e-3);
            if fast && heading_sigma > gs.course_heading_above_sigma_rad {
                self.heading_from_course(&vh, course_sigma, events);
            }
            // The antenna moves with the board and with the turn of its lever arm, C (ω × l);
            // a rotation δθ turns that term too: −[C (ω × l)]× δθ.
            let rate_body = self.previous.map_or(Vector3::zeros(), |p| p.0);
            let lever_velocity = c * rate_body.cross(&self.settings.gps.lever_arm_body_m);
            let v = self.translation.velocity_world_m_s + lever_velocity;
            let y = nalgebra::Vector2::new(vh.x - v.x, vh.y - v.y);
            let mut h = SMatrix::<f64, 2, N>::zeros();
            h[(0, VEL)] = 1.0;
            h[(1, VEL + 1)] = 1.0;
            let turn = -skew(&lever_velocity);
            h.fixed_view_mut::<2, 3>(0, ATT)
                .copy_from(&turn.fixed_view::<2, 3>(0, 0));
            // And the gyro bias the rate is corrected by: ω = ω̃ − b, so δ(ω × l) = [l]× δb
            // (the scale states' share, [l]× δE ω, is 2 % of an already small term: left out).
            let bias = c * skew(&self.settings.gps.lever_arm_body_m);
            for b in GYRO_BIAS_PARTS {
                h.fixed_view_mut::<2, 3>(0, b)
                    .copy_from(&bias.fixed_view::<2, 3>(0, 0));
            }
            let r = nalgebra::Matrix2::identity() * var_v;
            self.try_update(&mut vel, &h, &r, &y);
            if self.persistently_rejected(1, &vel) {
                // Re-establish the horizontal velocity; the heading with it where the board
                // moves fast enough for the course to say where it points (a heading far off
                // is what keeps a velocity from fitting).
                if fast {
                    self.heading_from_course(&vh, course_sigma, events);
                }
                // East and north only: the vertical velocity stays as it is.
                self.reset_block(
                    VEL,
                    &Vector3::new(vh.x - lever_velocity.x, vh.y - lever_velocity.y, 0.0),
                    &Vector3::new(var_v, var_v, 0.0),
                    [true, true, false],
                );
                vel.status = AidStatus::Reset;
                events.push(FilterEvent::GpsReestablished {
                    velocity: true,
                    offset: y.norm(),
                    after_s: self.settings.gps.reacquire_s,
                });
            }
        }
        self.keep_gps_records(pos, vel);
        [pos, vel]
    }

    /// In a run with GPS, the GPS-aided velocity outranks the rest detector in an outage:
    /// beyond `AIDED_MOVING_M_S` horizontally the board moves (a car in a tunnel at constant
    /// speed feels neither acceleration nor rotation), and neither a zero-velocity update nor
    /// a reset applies. A car that stops in the tunnel brakes first, and the velocity follows
    /// the braking; only what the velocity drifted since the last fix (≈ 0.05 m/s per second
    /// on the seed's board) can keep a stopped car "moving" until the fixes return. The filter's
    /// σ is not used here: it grows faster than the error in an outage (cautious, measured:
    /// σ 2.5 m/s for an error of 1 m/s after 20 s), and a 3σ test ended "moving" mid-tunnel.
    /// Without GPS the rest detector decides alone, as before: an unaided velocity is no
    /// evidence.
    fn moving_by_aided_velocity(&self) -> bool {
        self.gps.position_set && self.translation.velocity_world_m_s.xy().norm() > AIDED_MOVING_M_S
    }

    fn keep_gps_records(&mut self, pos: AidRecord, vel: AidRecord) {
        self.diagnostics.aids[AidKind::GpsPosition.index()] = pos;
        self.diagnostics.aids[AidKind::GpsVelocity.index()] = vel;
        self.diagnostics.gps_fix_age_s = self.gps.last_fix_t_s.map(|t| pos.t_s - t);
    }

    /// Whether the gate has refused this quantity's fixes for `reacquire_s` without a break
    /// (`which`: 0 position, 1 velocity); an accepted fix ends the run.
    fn persistently_rejected(&mut self, which: usize, rec: &AidRecord) -> bool {
        let since = &mut self.gps.rejected_since_s[which];
        if rec.status != AidStatus::RejectedGate {
            *since = None;
            return false;
        }
        let t0 = *since.get_or_insert(rec.t_s);
        if rec.t_s - t0 >= self.settings.gps.reacquire_s {
            *since = None;
            true
        } else {
            false
        }
    }

    /// Set the axes `which` of a 3-state block to `value` with variance `var`, cutting their
    /// correlations: the state is re-established from a measurement, not updated (the
    /// linearisation that would relate it to the others is not valid that far out).
    fn reset_block(
        &mut self,
        start: usize,
        value: &Vector3<f64>,
        var: &Vector3<f64>,
        which: [bool; 3],
    ) {
        for k in 0..3 {
            if !which[k] {
                continue;
            }
            let i = start + k;
            for j in 0..N {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
            self.p[(i, i)] = var[k];
            let target = match start {
                POS => &mut self.translation.position_world_m,
                VEL => &mut self.translation.velocity_world_m_s,
                _ => unreachable!("only position and velocity are re-established"),
            };
            target[k] = value[k];
        }
    }

    /// A receiver (or a file) that gives positions only: the course over ground from an earlier
    /// fix to this one, for a heading nothing else gave (unknown, or σ above
    /// `course_heading_above_sigma_rad`). Taken only where it is good enough to end the search
    /// — √(σ₁² + σ₂²)/|Δp| ≤ `COURSE_FROM_FIXES_MAX_SIGMA_RAD`, which with the 3° the course
    /// adds leaves the heading σ below the 5° that asks for a course, so it is taken once, not
    /// at every fix — over `COURSE_FROM_FIXES_S` while the gyros saw the heading keep within
    /// `COURSE_FROM_FIXES_STRAIGHT_RAD`: a chord's direction is the heading only on a straight
    /// line (a car turning at 15 °/s points 15° away from the chord of the last two seconds).
    /// The longest such chord is taken: RTK's centimetres give a course at walking pace within
    /// a second, 0.5 m fixes at 10 m/s within 4 s, 2 m fixes at 15 m/s within 10 s of a
    /// straight road, worse fixes hardly (their receivers send a velocity, used instead).
    fn course_from_fixes(
        &mut self,
        t_s: f64,
        position_world_m: &Vector3<f64>,
        sigma_m: f64,
        events: &mut Vec<FilterEvent>,
    ) {
        let mut heading_rad =
            crate::attitude::EulerAngles::from_quaternion(&self.world_from_body).heading_rad;
        let heading_sigma = self.p[(ATT + 2, ATT + 2)].max(0.0).sqrt();
        let gs = self.settings.gps;
        let wanted = !self.heading_known || heading_sigma > gs.course_heading_above_sigma_rad;
        let chord = wanted
            .then(|| {
                self.gps.recent_positions.iter().flatten().find_map(|f| {
                    let dt = t_s - f.t_s;
                    let d = (position_world_m - f.position_world_m).xy();
                    let course_sigma =
                        (sigma_m.powi(2) + f.sigma_m.powi(2)).sqrt() / d.norm().max(1e-9);
                    ((COURSE_FROM_FIXES_S.0..=COURSE_FROM_FIXES_S.1).contains(&dt)
                        && d.norm() / dt >= gs.course_heading_min_speed_m_s
                        && course_sigma <= COURSE_FROM_FIXES_MAX_SIGMA_RAD
                        && crate::attitude::wrap_pi(heading_rad - f.heading_rad).abs()
                            <= COURSE_FROM_FIXES_STRAIGHT_RAD)
                        .then_some((*f, dt, d, course_sigma))
                })
            })
            .flatten();
        if let Some((f, dt, d, course_sigma)) = chord {
            let was_known = self.heading_known;
            let v_en = d / dt;
            self.heading_from_course(&v_en, course_sigma, events);
            // The fix is kept with the heading as the course left it.
            heading_rad =
                crate::attitude::EulerAngles::from_quaternion(&self.world_from_body).heading_rad;
            if !was_known {
                // The velocity was integrated along a heading nobody knew, and the fixes only
                // held it loosely: take the chord's instead, which lags the board by half the
                // interval's velocity change.
                let accel_m_s2 = self.previous.map_or(0.0, |(_, a, _)| a.xy().norm());
                let lag_m_s = accel_m_s2 * dt / 2.0;
                let var = (sigma_m.powi(2) + f.sigma_m.powi(2)) / (dt * dt) + lag_m_s.powi(2);
                self.reset_block(
                    VEL,
                    &Vector3::new(v_en.x, v_en.y, self.translation.velocity_world_m_s.z),
                    &Vector3::new(var, var, 0.0),
                    [true, true, false],
                );
            }
        }
        // Oldest first: the longest chord is tried first.
        let recent = &mut self.gps.recent_positions;
        if recent[recent.len() - 1].is_some_and(|f| t_s - f.t_s < COURSE_FIX_SPACING_S) {
            return;
        }
        recent.rotate_left(1);
        recent[recent.len() - 1] = Some(PositionFix {
            t_s,
            position_world_m: *position_world_m,
            sigma_m,
            heading_rad,
        });
    }

    /// Turn the attitude about the world's up so that the long axis (body y) points along the
    /// course over ground `v_en` (east, north): what a board carried or mounted facing the
    /// way it moves shows of its heading. The heading's correlations are cut and its σ set.
    fn heading_from_course(
        &mut self,
        v_en: &nalgebra::Vector2<f64>,
        course_sigma_rad: f64,
        events: &mut Vec<FilterEvent>,
    ) {
        let long_axis = self.world_from_body * Vector3::y();
        if long_axis.xy().norm() < 0.5 {
            // Pointing up or down: the course says nothing of where the long axis points.
            return;
        }
        let heading = long_axis.x.atan2(long_axis.y);
        let course = v_en.x.atan2(v_en.y);
        let correction = crate::attitude::wrap_pi(course - heading);
        // A heading (clockwise from north) grows by a turn about −up.
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -correction);
        self.world_from_body = turn * self.world_from_body;
        // The headings kept with the fixes turn with it (only their changes are compared).
        for f in self.gps.recent_positions.iter_mut().flatten() {
            f.heading_rad = crate::attitude::wrap_pi(f.heading_rad + correction);
        }
        self.plumb.force_world = turn * self.plumb.force_world;
        self.plumb.world_from_body =
            turn.to_rotation_matrix().into_inner() * self.plumb.world_from_body;
        let i = ATT + 2;
        for j in 0..N {
            self.p[(i, j)] = 0.0;
            self.p[(j, i)] = 0.0;
        }
        self.p[(i, i)] =
            course_sigma_rad.powi(2) + self.settings.gps.course_heading_sigma_rad.powi(2);
        self.heading_known = true;
        events.push(FilterEvent::HeadingFromCourse {
            correction_deg: correction.to_degrees(),
        });
    }

    /// A wheeled vehicle neither slides sideways nor lifts off: the body-frame velocity's
    /// x (right) and z (up) are zero. With C_true = (I + [δθ]×) C, v_b = Cᵀv + Cᵀ[v]× δθ, so
    /// H = Cᵀ on the velocity and Cᵀ[v]× on the attitude, rows x and z.
    fn non_holonomic(&mut self, t_s: f64) -> AidRecord {
        let mut rec = AidRecord::idle(AidKind::NonHolonomic, t_s);
        let ct = self
            .world_from_body
            .to_rotation_matrix()
            .into_inner()
            .transpose();
        let v = self.translation.velocity_world_m_s;
        let v_body = ct * v;
        rec.observation = [0.0, 0.0, f64::NAN];
        let att = ct * skew(&v);
        let mut h = SMatrix::<f64, 2, N>::zeros();
        for (row, axis) in [(0, 0), (1, 2)] {
            for k in 0..3 {
                h[(row, VEL + k)] = ct[(axis, k)];
                h[(row, ATT + k)] = att[(axis, k)];
            }
        }
        let r = nalgebra::Matrix2::identity() * self.settings.gps.non_holonomic_sigma_m_s.powi(2);
        let y = nalgebra::Vector2::new(-v_body.x, -v_body.z);
        self.try_update(&mut rec, &h, &r, &y);
        rec
    }

    /// `stance`: the update of a foot-mounted board, which leaves the heading and the gyro
    /// biases alone (below).
    fn zero_velocity(&mut self, t_s: f64, stance: bool) -> AidRecord {
        let mut rec = AidRecord::idle(AidKind::ZeroVelocity, t_s);
        rec.observation = [0.0; 3];
        // After a long unaided stretch (a carried board, no GPS) the velocity has run off by
        // metres per second; its covariance with the attitude and biases is then a product of
        // the linearisation far outside its validity, and an update through it would turn the
        // velocity error into tilt and accelerometer bias. So a velocity that is lost is not
        // updated but re-established: set to zero, its covariance to the update's, and its
        // correlations (and the position's, which rest on it) cut.
        let vel_sigma = (0..3)
            .map(|k| self.p[(VEL + k, VEL + k)])
            .fold(0.0, f64::max)
            .sqrt();
        if vel_sigma > self.settings.velocity_lost_sigma_m_s {
            let y = -self.translation.velocity_world_m_s;
            rec.innovation = y.into();
            let var = self.settings.zero_velocity_sigma_m_s.powi(2);
            self.reset_block(VEL, &Vector3::zeros(), &Vector3::repeat(var), [true; 3]);
            // The position keeps its value and variance; its correlations rested on the
            // velocity and go with it.
            let position = self.translation.position_world_m;
            let position_var = Vector3::from_fn(|k, _| self.p[(POS + k, POS + k)]);
            self.reset_block(POS, &position, &position_var, [true; 3]);
            rec.variance = [var; 3];
            rec.status = AidStatus::Reset;
            return rec;
        }
        let mut h = SMatrix::<f64, 3, N>::zeros();
        h.fixed_view_mut::<3, 3>(0, VEL)
            .copy_from(&Matrix3::identity());
        let r = Matrix3::identity() * self.settings.zero_velocity_sigma_m_s.powi(2);
        let y = -self.translation.velocity_world_m_s;
        // A constant heading error leaves no trace in a stride's velocity (it turns the
        // forward acceleration sideways, whose integral over the stride is zero), but a
        // heading error that grows — the vertical gyro's bias — does, in proportion to the
        // stride: so the zero-velocity updates of a walk learn that bias from the sideways
        // velocity at each footfall. Any unmodelled error of the swing leaves such a
        // velocity too: the gyro triad's misalignment (±1.25 % cross-axis on the ICM-42688)
        // tilts each swing's 500 °/s of pitch rate into heading and back, and the filter
        // took it for a bias (measured on the foot walk: −11° of heading at its end from the
        // gyros' misalignment alone, 3 m of final error). The vertical bias is learnt at rest
        // (the zero-rate update) instead, and a stance leaves it and the heading as they are.
        //
        // A board at rest leaves the heading alone too: a heading error turns the horizontal
        // specific force, which at rest is zero, so a zero velocity says nothing about it. What
        // the correlations would move it by is the linearisation's noise — the lever −[f×]δθ
        // is evaluated at each epoch's measured force, whose horizontal part at rest is the
        // accelerometers' noise and the tilt's own error — an unobservable direction made to
        // look observable (Huang, Mourikis & Roumeliotis 2010, the observability-constrained
        // EKF). Measured on the resting seed board (`accuracy`, 20 seeds): heading drift over
        // a minute 0.194° median with the heading in the update, 0.013° without.
        const AT_STANCE: [usize; 3] = [ATT + 2, BG + 2, BGF + 2];
        const AT_REST: [usize; 1] = [ATT + 2];
        let considered: &[usize] = if stance { &AT_STANCE } else { &AT_REST };
        self.try_update_considering(&mut rec, &h, &r, &y, considered);
        rec
    }

    fn zero_rate(&mut self, t_s: f64, gyro_mean: &Vector3<f64>, dt_s: f64) -> AidRecord {
        let mut rec = AidRecord::idle(AidKind::ZeroRate, t_s);
        rec.observation = (*gyro_mean).into();
        let mut h = SMatrix::<f64, 3, N>::zeros();
        for b in GYRO_BIAS_PARTS {
            h.fixed_view_mut::<3, 3>(0, b)
                .copy_from(&Matrix3::identity());
        }
        // The mean of white noise of density d over T has variance d²/T.
        let sigma2 = self.noise.gyro_rad_s_rt_hz.powi(2) / dt_s.max(1e-6)
            + self.settings.zero_rate_floor_rad_s.powi(2);
        let r = Matrix3::identity() * sigma2;
        let y = gyro_mean - self.gyro_bias_total();
        self.try_update(&mut rec, &h, &r, &y);
        rec
    }

    fn gravity(&mut self, t_s: f64, epoch_s: f64) -> AidRecord {
        let mut rec = AidRecord::idle(AidKind::Gravity, t_s);
        let f_world = self.plumb.force_world;
        rec.observation = f_world.into();
        let g = STANDARD_GRAVITY_M_S2;
        let gs = &self.settings.gravity;
        // | |f̄| − g | bounds the low-passed acceleration from below (the norm does not
        // depend on the attitude estimate's error).
        let deviation = (f_world.norm() - g).abs();
        if deviation > gs.reject_fraction * g {
            rec.status = AidStatus::RejectedAcceleration;
            return rec;
        }
        // In a run with GPS the plumb line serves a board at rest only, and a car that starts
        // off gently (1 m/s²) is "still" to the norm test and the rest detector for half a
        // second: there the low-pass's horizontal part is held to what the tilt's own 3σ and
        // the noise explain, beyond which it is acceleration.
        if self.gps.position_set {
            let tilt_sigma = (self.p[(ATT, ATT)] + self.p[(ATT + 1, ATT + 1)])
                .max(0.0)
                .sqrt();
            if f_world.xy().norm() > 3.0 * tilt_sigma * g + GPS_RUN_PLUMB_SLACK_M_S2 {
                rec.status = AidStatus::RejectedAcceleration;
                return rec;
            }
        }
        let up = Vector3::new(0.0, 0.0, g);
        let mut h = SMatrix::<f64, 3, N>::zeros();
        h.fixed_view_mut::<3, 3>(0, ATT).copy_from(&skew(&up));
        h.fixed_view_mut::<3, 3>(0, BA)
            .copy_from(&self.plumb.world_from_body);
        // The accelerometers' scale and cross-axis error reads in the plumb line as f̂ = f +
        // δA·f̂ (a board tilted 70° puts 0.94 g across the x and y axes): in H so the
        // innovation's variance holds it, considered so the plumb line teaches it nothing.
        let force_body =
            self.plumb.world_from_body.transpose() * f_world - self.accel_error_origin_body;
        for (i, block) in eskf::turn_by_axis(&self.plumb.world_from_body, &force_body)
            .iter()
            .enumerate()
        {
            h.fixed_view_mut::<3, 3>(0, SA + 3 * i).copy_from(block);
        }
        // The low-pass averages white noise over 2τ (a first-order low-pass's noise
        // bandwidth), plus the acceleration a moving board hides. The deviation itself is not
        // added: the mean of a vector that turned in the window (the attitude's own error
        // changing within it) is shorter than the vector, so | |f̄| − g | grows with exactly
        // the attitude errors this update is there to remove — weighting by it would discard
        // the corrections when they matter most (measured on BROAD: 0.68° with the gate
        // alone, 0.78° with the deviation added). Only an acceleration beyond the gate
        // rejects the window.
        let tau = gs.time_constant_s;
        let sigma2 =
            self.noise.accel_m_s2_rt_hz.powi(2) / (2.0 * tau) + gs.motion_sigma_m_s2().powi(2);
        // One low-pass value carries 2τ of data; updating with it every epoch would count the
        // same data 2τ/epoch times. Spreading its information over those epochs (R times
        // 2τ/epoch) keeps the filter's confidence what one independent measurement per 2τ
        // would give, while the correction follows every epoch.
        let dilution = (2.0 * tau / epoch_s.max(1e-6)).max(1.0);
        let r = Matrix3::identity() * (sigma2 * dilution);
        let y = f_world - up;
        self.try_update_considering(&mut rec, &h, &r, &y, &SCALE_STATES);
        rec
    }

    fn mag_heading(
        &mut self,
        t_s: f64,
        reference: &MagReference,
        field_world: &Vector3<f64>,
    ) -> AidRecord {
        let mut rec = AidRecord::idle(AidKind::MagHeading, t_s);
        rec.observation = (*field_world).into();
        match reference.check(field_world, &self.settings.mag) {
            MagCheck::Disturbed => rec.status = AidStatus::RejectedDisturbance,
            MagCheck::Heading { error_rad } => {
                // The azimuth of m̂ = (I − [δθ]×)·m moves by δθ_z − m_z·(m_x δθ_x + m_y δθ_y)/h²
                // (h the horizontal part): a tilt error turns it too, by the dip's tangent.
                // Those tilt terms are left out on purpose — the compass acts on the heading
                // alone. With them every disturbance the norm and dip tests let through gets a
                // lever of tan(dip) ≈ 2 on the horizon (tried on BROAD: inclination 0.68° →
                // 1.39°); without them a 1° tilt error reads as 2° of heading, a tenth of this
                // update's 20° σ.
                let mut h = SMatrix::<f64, 1, N>::zeros();
                h[(0, ATT + 2)] = 1.0;
                let r = SMatrix::<f64, 1, 1>::new(self.settings.mag.heading_sigma_rad.powi(2));
                let y = SVector::<f64, 1>::new(error_rad);
                self.try_update_considering(&mut rec, &h, &r, &y, &SCALE_STATES);
            }
        }
        rec
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::EulerAngles;

    const G: f64 = STANDARD_GRAVITY_M_S2;

    /// A sample of an ideal IMU, but for a tiny deterministic jitter (a live sensor's values
    /// never repeat exactly; a noiseless one would read as stuck).
    fn sample(t_s: f64, world_from_body: &UnitQuaternion<f64>, rate: Vector3<f64>) -> SiSample {
        let jitter = (t_s * 7919.0).sin() * 1e-5;
        SiSample {
            seq: 0,
            t_s,
            accel_body_m_s2: world_from_body.inverse() * Vector3::new(0.0, 0.0, G)
                + Vector3::new(jitter, -jitter, jitter),
            gyro_body_rad_s: rate + Vector3::new(-jitter, jitter, jitter) * 0.1,
            mag_body_ut: Some(world_from_body.inverse() * Vector3::new(0.0, 21.5, -43.0)),
            temp_c: None,
        }
    }

    /// A filter aligned on a still board at `truth` over one second at 100 Hz.
    fn aligned(truth: &UnitQuaternion<f64>, settings: FilterSettings) -> (Filter, f64) {
        let mut f = Filter::new(settings);
        let mut ev = Vec::new();
        let mut t = 0.0;
        for _ in 0..100 {
            f.process(&sample(t, truth, Vector3::zeros()), &mut ev);
            t += 0.01;
        }
        f.initialize(None, &mut ev);
        (f, t)
    }

    #[test]
    fn a_tilted_start_is_kept_as_tilt_and_the_heading_comes_from_the_compass() {
        let truth = EulerAngles::from_degrees(20.0, -35.0, 70.0).to_quaternion();
        let (f, _) = aligned(&truth, FilterSettings::for_unknown_imu());
        let s = f.solution();
        assert!(s.tilt_error_rad(&truth).to_degrees() < 1e-6);
        assert!(s.heading_error_rad(&truth).to_degrees().abs() < 1e-6);
        assert!(s.accel_bias_body_m_s2.norm() == 0.0);
    }

    #[test]
    fn gravity_pulls_a_wrong_tilt_back_and_the_compass_a_wrong_heading() {
        let truth = EulerAngles::from_degrees(10.0, 5.0, 30.0).to_quaternion();
        let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
        // Knock the estimate off by 3° of tilt and 10° of heading.
        f.world_from_body =
            UnitQuaternion::from_euler_angles(3f64.to_radians(), 0.0, 10f64.to_radians())
                * f.world_from_body;
        f.p[(ATT, ATT)] = 0.1;
        f.p[(ATT + 1, ATT + 1)] = 0.1;
        f.p[(ATT + 2, ATT + 2)] = 0.1;
        let mut ev = Vec::new();
        for _ in 0..3000 {
            f.process(&sample(t, &truth, Vector3::zeros()), &mut ev);
            t += 0.01;
        }
        let s = f.solution();
        // At rest a tilt error and a horizontal accelerometer bias look the same; the filter
        // splits the 3° by their priors, so what is left of the tilt is bounded by the bias
        // prior (σ_ba/g = 0.29°), and tilt and bias together explain the plumb line exactly.
        let tilt_deg = s.tilt_error_rad(&truth).to_degrees();
        let prior_deg = (f.settings.initial_accel_bias_m_s2 / G).to_degrees();
        assert!(
            tilt_deg < prior_deg,
            "tilt {tilt_deg}° vs prior {prior_deg}°"
        );
        let f_body = truth.inverse() * Vector3::new(0.0, 0.0, G) - s.accel_bias_body_m_s2;
        let apparent = (s.world_from_body * f_body)
            .angle(&Vector3::z())
            .to_degrees();
        assert!(apparent < 0.01, "plumb line off by {apparent}°");
        // The compass at 20° per epoch, 50 epochs a second: after 30 s its σ is about
        // 20°/√1500 ≈ 0.5°, and the filter knows it.
        let heading_deg = s.heading_error_rad(&truth).to_degrees().abs();
        let sigma_deg = s.sigma.unwrap().attitude_world_rad.z.to_degrees();
        assert!(
            heading_deg < 3.0 * sigma_deg,
            "heading {heading_deg}° with σ {sigma_deg}°"
        );
        assert!(sigma_deg < 0.8, "σ {sigma_deg}°");
    }

    #[test]
    fn input_that_is_not_a_number_never_reaches_the_state() {
        let truth = UnitQuaternion::identity();
        let (mut f, t) = aligned(&truth, FilterSettings::for_unknown_imu());
        let before = f.solution();
        let mut ev = Vec::new();
        let mut bad = sample(t, &truth, Vector3::zeros());
        bad.gyro_body_rad_s.x = f64::NAN;
        f.process(&bad, &mut ev);
        bad.accel_body_m_s2.z = f64::INFINITY;
        bad.gyro_body_rad_s.x = 0.0;
        f.process(&bad, &mut ev);
        assert_eq!(f.solution(), before);
        assert_eq!(ev, [FilterEvent::NonFinite]);
        assert_eq!(f.non_finite_skipped(), 2);
    }

    #[test]
    fn a_stuck_channel_is_reported_and_its_epochs_refuse_aiding() {
        let truth = UnitQuaternion::identity();
        let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
        let mut ev = Vec::new();
        // Every channel noisy except wz, which sticks at one value.
        for k in 0..400 {
            let mut s = sample(t, &truth, Vector3::zeros());
            let jitter = if k % 2 == 0 { 1e-4 } else { -1e-4 };
            s.accel_body_m_s2 += Vector3::repeat(jitter);
            s.gyro_body_rad_s = Vector3::new(jitter, -jitter, 0.001);
            f.process(&s, &mut ev);
            t += 0.01;
        }
        assert!(ev.contains(&FilterEvent::Stuck { channel: "wz" }), "{ev:?}");
        let d = f.diagnostics();
        assert!(d.sensor_fault);
        assert_eq!(
            d.aids[AidKind::Gravity.index()].status,
            AidStatus::RejectedSensorFault
        );
        assert_eq!(
            d.aids[AidKind::ZeroRate.index()].status,
            AidStatus::RejectedSensorFault
        );
    }

    /// An IMU whose range the filter does not know: a swing faster than its gyro's range
    /// reads the rail again and again — reported as saturated and its epochs refused — while a
    /// fast swing within the range (its readings changing) is not.
    #[test]
    fn a_clipped_channel_of_an_unknown_range_is_found_from_its_repeated_peak() {
        let truth = UnitQuaternion::identity();
        let swing = |clip: Option<f64>| {
            let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
            let mut ev = Vec::new();
            let mut faults = 0;
            for k in 0..60 {
                // Up to 600 °/s about z and back, as a swung foot.
                let rate = 600f64.to_radians() * (std::f64::consts::PI * k as f64 / 60.0).sin();
                let read = clip.map_or(rate, |c| rate.min(c));
                // (The helper's jitter stays on the other channels; a rail is exact.)
                let mut s = sample(t, &truth, Vector3::zeros());
                s.gyro_body_rad_s.z = read;
                f.process(&s, &mut ev);
                faults += usize::from(f.diagnostics().epoch && f.diagnostics().sensor_fault);
                t += 0.01;
            }
            (ev, faults)
        };
        let (ev, faults) = swing(Some(500f64.to_radians()));
        assert!(
            ev.contains(&FilterEvent::Saturated { gyro: true }),
            "{ev:?}"
        );
        assert!(faults > 0);
        let (ev, faults) = swing(None);
        assert!(
            !ev.iter()
                .any(|e| matches!(e, FilterEvent::Saturated { .. })),
            "{ev:?}"
        );
        assert_eq!(faults, 0);
    }

    #[test]
    fn a_board_at_rest_learns_its_gyro_bias_and_keeps_its_heading() {
        let truth = EulerAngles::from_degrees(0.0, 0.0, 0.0).to_quaternion();
        let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
        let bias = Vector3::new(0.02, -0.01, 0.03).map(f64::to_radians);
        let mut ev = Vec::new();
        let h0 = f.solution().angles.heading_rad;
        for _ in 0..3000 {
            let mut s = sample(t, &truth, bias);
            s.mag_body_ut = None;
            f.process(&s, &mut ev);
            t += 0.01;
        }
        let sol = f.solution();
        let sigma = sol.sigma.unwrap().gyro_bias_body_rad_s;
        for k in 0..3 {
            assert!(
                (sol.gyro_bias_body_rad_s[k] - bias[k]).abs() < 3.0 * sigma[k].max(1e-5),
                "{k}"
            );
        }
        assert!(f.diagnostics().at_rest);
        let zr = f.diagnostics().aids[AidKind::ZeroRate.index()];
        assert_eq!(zr.status, AidStatus::Accepted, "{zr:?}");
        let drift = (sol.angles.heading_rad - h0).to_degrees().abs();
        assert!(drift < 0.05, "heading drifted {drift}°");
        assert!(sol.position_world_m.norm() < 1e-3);
    }

    /// A filter aligned level and at rest, then run through segments of (the rate its z gyro
    /// reads, the board's true rate about up, seconds), °/s; returns the estimated and the
    /// true heading change, deg.
    fn heading_change_deg(segments: &[(f64, f64, f64)]) -> (f64, f64) {
        let (mut f, mut t) = aligned(
            &UnitQuaternion::identity(),
            FilterSettings::for_unknown_imu(),
        );
        let h0 = f.solution().angles.heading_rad;
        let mut truth = UnitQuaternion::identity();
        let mut ev = Vec::new();
        let dt = 0.01;
        for &(read_deg_s, true_deg_s, seconds) in segments {
            for _ in 0..(seconds / dt).round() as usize {
                let turn = Vector3::z() * true_deg_s.to_radians() * dt;
                truth *= UnitQuaternion::from_scaled_axis(turn);
                let mut s = sample(t, &truth, Vector3::z() * read_deg_s.to_radians());
                s.mag_body_ut = None;
                f.process(&s, &mut ev);
                t += dt;
            }
        }
        let change = |q: &UnitQuaternion<f64>, h: f64| {
            crate::attitude::wrap_pi(EulerAngles::from_quaternion(q).heading_rad - h).to_degrees()
        };
        (change(&f.world_from_body, h0), change(&truth, 0.0))
    }

    #[test]
    fn a_board_at_rest_holds_its_attitude_against_its_gyros_noise() {
        const SEED: u64 = 1;
        // White noise on the z gyro (uniform, ±0.2 °/s per sample at 100 Hz, from the Null
        // on, so that the filter measures it there) of a board that stays still: its random
        // walk is what integrating the gyros at rest leaves in the heading, which no bias
        // estimate removes (the noise has no bias). Held, at most the detector's hold time
        // (0.3 s) of it gets through before rest is declared.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(SEED);
        let mut noise_rad_s = move || rng.random_range(-1.0..1.0) * 0.2f64.to_radians();
        let level = UnitQuaternion::identity();
        let mut f = Filter::new(FilterSettings::for_unknown_imu());
        let mut ev = Vec::new();
        let (dt, mut t) = (0.01, 0.0);
        let mut step = |f: &mut Filter, t: &mut f64, rate_rad_s: f64| {
            let mut s = sample(*t, &level, Vector3::z() * rate_rad_s);
            s.mag_body_ut = None;
            f.process(&s, &mut ev);
            *t += dt;
        };
        for _ in 0..100 {
            step(&mut f, &mut t, noise_rad_s());
        }
        f.initialize(None, &mut Vec::new());
        let h0 = f.solution().angles.heading_rad;
        let mut integrated_rad = 0.0;
        for _ in 0..6000 {
            let r = noise_rad_s();
            integrated_rad += r * dt;
            step(&mut f, &mut t, r);
        }
        let moved_rad = crate::attitude::wrap_pi(f.solution().angles.heading_rad - h0);
        assert!(
            integrated_rad.abs().to_degrees() > 0.03,
            "the noise's walk, {}°, is too small to tell",
            integrated_rad.to_degrees()
        );
        assert!(
            moved_rad.abs() < 0.2 * integrated_rad.abs(),
            "heading moved {}° where the gyros alone turned {}°",
            moved_rad.to_degrees(),
            integrated_rad.to_degrees()
        );
    }

    #[test]
    fn a_slow_turn_below_the_detectors_threshold_is_no_rest() {
        // 0.4 °/s for 20 s, below the per-sample threshold (the floor of 0.5 °/s for an
        // unknown IMU): the mean rate over the window says it turns, so it is neither held
        // nor learnt as gyro bias, and the whole 8° count.
        let (estimated, truth) = heading_change_deg(&[(0.0, 0.0, 2.0), (0.4, 0.4, 20.0)]);
        assert!((truth.abs() - 8.0).abs() < 1e-6, "{truth}");
        assert!(
            (estimated - truth).abs() < 0.05,
            "{estimated}° for {truth}°"
        );
    }

    #[test]
    fn a_turn_that_ends_a_rest_keeps_its_start_below_the_detectors_threshold() {
        // A turn whose first 0.25 s are slow enough to pass for rest (0.4 °/s), then 9 s at
        // 10 °/s: the turns held within the detector's hold time before the rest ended are
        // applied then, so the slow start counts. (Held for good, it would be 0.1° short.)
        let (estimated, truth) =
            heading_change_deg(&[(0.0, 0.0, 2.0), (0.4, 0.4, 0.25), (10.0, 10.0, 9.0)]);
        assert!((truth.abs() - 90.1).abs() < 1e-6, "{truth}");
        assert!(
            (estimated - truth).abs() < 0.02,
            "{estimated}° for {truth}°"
        );
    }

    #[test]
    fn a_magnet_next_to_the_board_is_rejected_and_does_not_drag_the_heading() {
        let truth = UnitQuaternion::identity();
        let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
        let mut ev = Vec::new();
        let h0 = f.solution().angles.heading_rad;
        for _ in 0..500 {
            let mut s = sample(t, &truth, Vector3::zeros());
            // A magnet: 60 µT more along x.
            s.mag_body_ut = s.mag_body_ut.map(|m| m + Vector3::new(60.0, 0.0, 0.0));
            f.process(&s, &mut ev);
            t += 0.01;
        }
        let d = f.diagnostics();
        assert!(d.mag_disturbed);
        assert_eq!(
            d.aids[AidKind::MagHeading.index()].status,
            AidStatus::RejectedDisturbance
        );
        let drift = (f.solution().angles.heading_rad - h0).to_degrees().abs();
        assert!(drift < 0.05, "heading dragged by {drift}°");
    }

    /// A log without a compass or a declaration (a car's data set parked facing east): the
    /// heading stays where Initialize put it, with a σ of 104°, no update moving it, until
    /// position-only fixes 1 s apart give the course; then it is east.
    #[test]
    fn an_unknown_heading_waits_for_the_course_of_position_only_fixes() {
        let truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -90f64.to_radians());
        let imu = |t_s: f64, accel_world: Vector3<f64>| SiSample {
            accel_body_m_s2: truth.inverse() * (accel_world + Vector3::new(0.0, 0.0, G)),
            mag_body_ut: None,
            ..sample(t_s, &truth, Vector3::zeros())
        };
        let mut f = Filter::new(FilterSettings::for_unknown_imu());
        let mut ev = Vec::new();
        let mut t = 0.0;
        for _ in 0..100 {
            f.process(&imu(t, Vector3::zeros()), &mut ev);
            t += 0.01;
        }
        f.initialize(None, &mut ev);
        assert!(
            ev.iter().any(|e| matches!(
                e,
                FilterEvent::Started {
                    heading: HeadingStart::Unknown,
                    ..
                }
            )),
            "{ev:?}"
        );
        let heading_deg = |f: &Filter| f.solution().angles.heading_rad.to_degrees();
        let start_deg = heading_deg(&f);
        let sigma_deg = |f: &Filter| {
            f.solution()
                .sigma
                .unwrap()
                .attitude_world_rad
                .z
                .to_degrees()
        };
        assert!((sigma_deg(&f) - 103.9).abs() < 0.1, "{}", sigma_deg(&f));
        // 2 m/s² east for 5 s, then 10 m/s; an RTK-like fix (5 cm) every second.
        let (t0, mut east_m, mut speed) = (t, 0.0, 0.0);
        for k in 0..1500 {
            let accel = if t - t0 < 5.0 { 2.0 } else { 0.0 };
            if k % 100 == 0 {
                let fix = GpsFix {
                    accuracy_m: 0.05,
                    ..gps_fix(t)
                };
                let recs = f.gps(&fix, Some(Vector3::new(east_m, 0.0, 0.0)), &mut ev);
                // The fixes are taken from the second on: a heading unknown leaves the
                // velocity's direction unknown, and its covariance says so.
                if k > 0 {
                    assert_eq!(recs[0].status, AidStatus::Accepted, "at {t} s");
                }
                if !ev
                    .iter()
                    .any(|e| matches!(e, FilterEvent::HeadingFromCourse { .. }))
                {
                    let moved = (heading_deg(&f) - start_deg).abs();
                    // (The strapdown turns it by the jitter of the samples only.)
                    assert!(
                        moved < 1e-3,
                        "an unknown heading moved by {moved}° at {t} s"
                    );
                }
            }
            f.process(&imu(t, Vector3::new(accel, 0.0, 0.0)), &mut ev);
            east_m += speed * 0.01 + 0.5 * accel * 1e-4;
            speed += accel * 0.01;
            t += 0.01;
        }
        assert!(
            ev.iter()
                .any(|e| matches!(e, FilterEvent::HeadingFromCourse { .. })),
            "{ev:?}"
        );
        assert!((heading_deg(&f) - 90.0).abs() < 1.0, "{}", heading_deg(&f));
        assert!(sigma_deg(&f) < 3.0, "{}", sigma_deg(&f));
        let v = f.solution().velocity_world_m_s;
        assert!((v - Vector3::new(speed, 0.0, 0.0)).norm() < 0.1, "{v:?}");
    }

    fn gps_fix(t_s: f64) -> GpsFix {
        GpsFix {
            t_s,
            position: None,
            accuracy_m: 2.0,
            satellites: 8,
            nmea: Vec::new(),
        }
    }

    /// A still board with 1 Hz fixes at `fix_at(t)`; returns the records of every fix.
    fn still_with_fixes(
        seconds: usize,
        fix_at: &dyn Fn(f64) -> Option<Vector3<f64>>,
        ev: &mut Vec<FilterEvent>,
    ) -> (Filter, Vec<[AidRecord; 2]>) {
        let truth = UnitQuaternion::identity();
        let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
        let mut records = Vec::new();
        for k in 0..seconds * 100 {
            if k % 100 == 0 {
                records.push(f.gps(&gps_fix(t), fix_at(t), ev));
            }
            f.process(&sample(t, &truth, Vector3::zeros()), ev);
            t += 0.01;
        }
        (f, records)
    }

    #[test]
    fn the_first_fix_sets_the_position_and_a_100_m_jump_is_refused_by_the_gate() {
        let home = Vector3::new(120.0, -40.0, 3.0);
        let mut ev = Vec::new();
        let (f, recs) = still_with_fixes(
            30,
            &|t| {
                Some(if (19.5..20.5).contains(&t) {
                    home + Vector3::new(100.0, 0.0, 0.0)
                } else {
                    home
                })
            },
            &mut ev,
        );
        assert_eq!(recs[0][0].status, AidStatus::Reset);
        assert!(
            matches!(ev[0], FilterEvent::GpsPositionSet { .. }),
            "{ev:?}"
        );
        let statuses: Vec<_> = recs
            .iter()
            .map(|r| (r[0].status, r[0].test_ratio))
            .collect();
        assert!(
            recs[1..19]
                .iter()
                .all(|r| r[0].status == AidStatus::Accepted),
            "{statuses:?}"
        );
        // The fix at 20 s (index 19; the first is at 1 s).
        assert_eq!(recs[19][0].status, AidStatus::RejectedGate);
        assert!(recs[19][0].test_ratio > 1000.0);
        assert_eq!(recs[20][0].status, AidStatus::Accepted);
        assert!((f.solution().position_world_m - home).norm() < 0.05);
    }

    #[test]
    fn an_outage_is_reported_the_sigma_grows_and_a_lasting_offset_is_taken_after_ten_seconds() {
        let home = Vector3::new(5.0, 5.0, 0.0);
        let moved = home + Vector3::new(0.0, 50.0, 0.0);
        let mut ev = Vec::new();
        let (f, recs) = still_with_fixes(
            40,
            &|t| match t {
                t if (9.5..14.5).contains(&t) => None,
                t if t >= 19.5 => Some(moved),
                _ => Some(home),
            },
            &mut ev,
        );
        assert!(ev.iter().any(|e| matches!(e, FilterEvent::GpsLost { .. })));
        assert!(ev.iter().any(
            |e| matches!(e, FilterEvent::GpsRegained { gap_s } if (*gap_s - 5.0).abs() < 1e-6)
        ));
        // Refused from 20 s on, fix after fix, then re-established 10 s later.
        assert!(
            recs[19..29]
                .iter()
                .all(|r| r[0].status == AidStatus::RejectedGate)
        );
        assert_eq!(recs[29][0].status, AidStatus::Reset);
        assert!(ev.iter().any(|e| matches!(
            e,
            FilterEvent::GpsReestablished {
                velocity: false,
                ..
            }
        )));
        assert!((f.solution().position_world_m - moved).norm() < 0.5);
    }

    #[test]
    fn a_fix_with_absurd_accuracy_is_refused_and_reported_once() {
        let (mut f, t) = aligned(
            &UnitQuaternion::identity(),
            FilterSettings::for_unknown_imu(),
        );
        let mut ev = Vec::new();
        for k in 0..3 {
            let fix = GpsFix {
                accuracy_m: -1.0,
                ..gps_fix(t + k as f64)
            };
            let placed = Some(Vector3::zeros());
            assert_eq!(
                f.gps(&fix, placed, &mut ev)[0].status,
                AidStatus::RejectedFix
            );
        }
        assert_eq!(ev.len(), 1, "{ev:?}");
        assert!(f.solution().position_world_m.norm() == 0.0);
    }

    /// Tumbling about all three axes at up to 200 °/s for a minute, no rest; returns the
    /// filter and the true attitude at the end.
    fn tumbled(settings: FilterSettings) -> (Filter, UnitQuaternion<f64>) {
        let (mut f, mut t) = aligned(&UnitQuaternion::identity(), settings);
        let mut q = UnitQuaternion::identity();
        let mut ev = Vec::new();
        let dt = 0.005;
        for k in 0..12_000 {
            let s_ = k as f64 * dt;
            let w = Vector3::new(
                (1.3 * s_).sin() * 3.0,
                (0.7 * s_).cos() * 2.5,
                (0.3 * s_).sin() * 3.5,
            );
            q = crate::nav::strapdown::quaternion_step(&q, &w, &w, dt);
            let mut s = sample(t, &q, w);
            s.mag_body_ut = None;
            f.process(&s, &mut ev);
            t += dt;
        }
        (f, q)
    }

    #[test]
    fn the_scale_states_learn_a_gyros_sensitivity_error_from_the_rests_between_turns() {
        // The foot walk's consumer IMU, whose x gyro reads 0.4 % high (its datasheet's
        // ±0.5 %): rolled by 90° and back, resting 3 s after each turn, for a minute. Each
        // turn leaves a tilt error of 0.36°, which each rest's zero-velocity updates see; the
        // turns' rates tell that it was the x gyro's scale and not its bias.
        let (board, _) = crate::board::BoardDescription::builtin("icm42688").expect("built in");
        // The accelerometers here are ideal, and known to be: with their own scale and
        // cross-axis states free, each rest's plumb line could be their misalignment as well
        // as the tilt (0.21° left at the end), which is not what this test is about.
        let settings = FilterSettings {
            accel_sensitivity_sigma: Vector3::zeros(),
            accel_cross_axis_sigma_rad: Vector3::zeros(),
            ..FilterSettings::from_board(&board)
        };
        let prior = settings.gyro_sensitivity_sigma.x;
        let (mut f, mut t) = aligned(&UnitQuaternion::identity(), settings);
        let sensitivity_error = 0.004;
        let dt = 0.005;
        let mut q = UnitQuaternion::identity();
        let mut w_prev = Vector3::zeros();
        let mut ev = Vec::new();
        for _ in 0..8 {
            let quarter = std::f64::consts::FRAC_PI_2;
            for (rate, secs) in [(quarter, 1.0), (0.0, 3.0), (-quarter, 1.0), (0.0, 3.0)] {
                for _ in 0..(secs / dt) as usize {
                    let w = Vector3::new(rate, 0.0, 0.0);
                    q = crate::nav::strapdown::quaternion_step(&q, &w_prev, &w, dt);
                    w_prev = w;
                    t += dt;
                    let mut s = sample(t, &q, w);
                    s.gyro_body_rad_s.x *= 1.0 + sensitivity_error;
                    f.process(&s, &mut ev);
                }
            }
        }
        let estimate = f.gyro_error[(0, 0)];
        let sigma = f.covariance()[(SG, SG)].sqrt();
        assert!(
            sigma < prior / 3.0,
            "σ {sigma} of a prior {prior}: not learnt"
        );
        assert!(
            (estimate - sensitivity_error).abs() < 3.0 * sigma,
            "E_xx {estimate} ± {sigma}, truth {sensitivity_error}"
        );
        // The rate is corrected by it: the attitude ends within a tenth of a turn's error.
        let tilt_deg = f.solution().tilt_error_rad(&q).to_degrees();
        assert!(tilt_deg < 0.036, "tilt error {tilt_deg}°");
    }

    /// Strides of a level board along its y axis (1 s of a sine of acceleration, 1.59 m, then
    /// 0.6 s still), with the z accelerometer reading 0.5 % of the forward specific force, as
    /// a tilted sensitive axis does. Each stride's velocity is back to zero when it stops, so
    /// no zero-velocity update sees the error — yet it lifts the height by 0.5 % of the
    /// distance, every stride the same way. With the accelerometers' scale and cross-axis
    /// states A that drift is in the covariance; with A as white noise it was not (the foot
    /// walk's position NEES 40).
    fn strides_with_a_tilted_z_accelerometer(settings: FilterSettings) -> (f64, f64) {
        let level = UnitQuaternion::identity();
        let (mut f, mut t) = aligned(&level, settings);
        let mut ev = Vec::new();
        let dt = 0.005;
        let (peak_m_s2, stride_s, still_s) = (10.0, 1.0, 0.6);
        for _ in 0..60 {
            for k in 0..((stride_s + still_s) / dt) as usize {
                let ts = k as f64 * dt;
                let forward = if ts < stride_s {
                    peak_m_s2 * (2.0 * std::f64::consts::PI * ts / stride_s).sin()
                } else {
                    0.0
                };
                t += dt;
                let mut s = sample(t, &level, Vector3::zeros());
                s.accel_body_m_s2.y += forward;
                s.accel_body_m_s2.z += 0.005 * forward;
                f.process(&s, &mut ev);
            }
        }
        let sol = f.solution();
        let sigma = sol.sigma.expect("initialised").position_world_m.z;
        (sol.position_world_m.z, sigma)
    }

    #[test]
    fn an_accelerometers_cross_axis_error_that_no_stance_sees_is_in_the_covariance() {
        let (board, _) = crate::board::BoardDescription::builtin("icm42688").expect("built in");
        let (height_m, sigma_m) =
            strides_with_a_tilted_z_accelerometer(FilterSettings::from_board(&board));
        // 95 m walked: the tilt lifts the height by ~0.48 m, which stays (nothing observes
        // it) and which the filter's σ now covers.
        assert!(height_m.abs() > 0.2, "height error {height_m} m");
        assert!(
            height_m.abs() < 3.0 * sigma_m,
            "height error {height_m} m, σ {sigma_m} m"
        );
    }

    #[test]
    fn the_gyro_biass_fast_part_is_forgotten_in_motion_and_its_slow_part_kept() {
        let board = crate::board::BoardDescription::seed();
        let settings = FilterSettings::from_board(&board);
        let tau_s = settings.noise.bias_figures().gyro_bias_fast_tau_s;
        let truth = UnitQuaternion::identity();
        let (mut f, mut t) = aligned(&truth, settings);
        // What an earlier stretch left in the two parts; the board then turns (no rest, no
        // zero-rate update) for three of the fast part's correlation times.
        let (slow, fast) = (Vector3::new(0.01, 0.0, 0.0), Vector3::new(0.0, 0.01, 0.0));
        f.gyro_bias = slow;
        f.gyro_bias_fast = fast;
        let rate = Vector3::new(0.0, 0.0, 0.3);
        let mut q = truth;
        let mut ev = Vec::new();
        let dt = 0.01;
        let steps = (3.0 * tau_s / dt).round() as usize;
        for _ in 0..steps {
            q *= UnitQuaternion::from_scaled_axis(rate * dt);
            t += dt;
            f.process(&sample(t, &q, rate + slow + fast), &mut ev);
        }
        assert!(!f.diagnostics().at_rest);
        // The expectation of a Gauss–Markov process decays with it: e⁻³ of the fast part is
        // left (the plumb line moves both a little).
        assert!(
            f.gyro_bias_fast.norm() < 0.1 * fast.norm(),
            "{:?}",
            f.gyro_bias_fast
        );
        assert!(
            (f.gyro_bias - slow).norm() < 0.1 * slow.norm(),
            "{:?}",
            f.gyro_bias
        );
    }

    #[test]
    fn the_covariance_stays_symmetric_and_positive_definite_while_tumbling() {
        // An IMU without a board description: the scale and cross-axis states and the gyro
        // bias's fast part are off (σ 0), so P is definite on the first 15 and exactly zero
        // on those twelve.
        let (f, q) = tumbled(FilterSettings::for_unknown_imu());
        let p = f.covariance();
        assert!(p.iter().all(|v| v.is_finite()));
        assert_eq!(*p, p.transpose());
        let active = p.fixed_view::<SG, SG>(0, 0).into_owned();
        assert!(active.cholesky().is_some(), "P lost positive definiteness");
        assert!(p.columns(SG, N - SG).iter().all(|&v| v == 0.0));
        assert_eq!(f.gyro_error, Matrix3::zeros());
        assert_eq!(f.gyro_bias_fast, Vector3::zeros());
        let sol = f.solution();
        assert!(
            sol.tilt_error_rad(&q).to_degrees() < 1.0,
            "{}",
            sol.tilt_error_rad(&q).to_degrees()
        );
        // A board described by its file (the consumer IMU of the foot walk: ±2000 °/s) has
        // them on: all 27 stay a covariance.
        let (board, _) = crate::board::BoardDescription::builtin("icm42688").expect("built in");
        let (f, q) = tumbled(FilterSettings::from_board(&board));
        let p = f.covariance();
        assert!(p.iter().all(|v| v.is_finite()));
        assert_eq!(*p, p.transpose());
        assert!(
            p.cholesky().is_some(),
            "P lost positive definiteness with E"
        );
        assert!(f.solution().tilt_error_rad(&q).to_degrees() < 1.0);
    }

    /// The σ the solution reports is taken whenever the covariance changes, not on every
    /// record: through a drive's rests, starts, fixes, an outage and a glitch it must be the
    /// covariance's at every record.
    #[test]
    fn the_reported_sigma_is_the_covariances_at_every_record() {
        use crate::board::BoardDescription;
        use crate::nav::Fed;
        use crate::source::Source;
        use crate::source::sim::gps::GpsSettings;
        use crate::source::sim::scenario::Scenario;
        let board = std::sync::Arc::new(BoardDescription::seed());
        let mut scenario = Scenario::builtin("drive").unwrap();
        scenario.gps = Some(GpsSettings {
            rate_hz: 1.0,
            noise_m: 3.0,
            outages_s: vec![(60.0, 75.0)],
            correlation_s: 0.0,
            glitches: vec![(100.0, Vector3::new(100.0, 0.0, 0.0))],
        });
        let settings = FilterSettings::from_board(&board);
        let (mut nav, mut source) = crate::accuracy::simulated(&board, scenario, 3, settings);
        let (mut events, mut checked) = (Vec::new(), 0u64);
        while let Some(item) = source.next_item().unwrap() {
            if let Fed::State(state) = nav.feed(&item, &mut events) {
                let f = state.filter.unwrap();
                if f.initialized {
                    let p = nav.filter().unwrap().covariance();
                    assert_eq!(f.solution.sigma, Some(sigma_of(p)), "{}", state.imu.t_s);
                    checked += 1;
                }
            }
            events.clear();
        }
        assert!(checked > 50_000, "{checked}");
    }
}

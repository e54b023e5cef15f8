//! The error-state Kalman filter as a navigation mode: the quaternion strapdown of
//! `nav::strapdown` carries the nominal state at every sample; the 36-state error filter of
//! [`eskf`] keeps its covariance and corrects it from the aid sources — gravity as the plumb
//! line, the magnetometer as a compass, zero velocity and zero rate at rest, zero velocity at
//! each footfall, GPS fixes and a car's non-holonomic constraint — each update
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
//!
//! Here: the filter's state, its start, the per-sample step and the epoch (which aids run
//! when). The aid sources' measurements and the gated update are in `aiding`, the GPS fixes
//! in `gps_aid`, the maths of the error states in [`eskf`], the detectors in [`rest`],
//! [`stance`] and [`hold`], the compass's checks in [`mag`].

pub mod aid;
mod aiding;
pub mod eskf;
mod gps_aid;
pub mod grade;
pub mod hold;
pub mod mag;
pub mod north;
pub mod rest;
pub mod settings;
pub mod stance;
mod window;

use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::nav::earth::EarthTerms;
use crate::nav::gps::{GpsReader, GpsRefusal};
use crate::nav::solution::{Sigma, Solution};
use crate::nav::strapdown::{self, Translation};
use crate::sample::GpsFix;
use crate::sample::SiSample;
use aid::{AID_KINDS, AidKind, AidRecord, AidStatus, CHI2_GATE_999};
use eskf::{ATT, BA, BG, BGF, Cov, ErrorVector, Interval, N, POS, ProcessNoise, SA, SG, VEL, skew};
use gps_aid::GpsState;
use hold::AttitudeHold;
use mag::{MagCheck, MagReference};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use north::{NorthStep, RestNorth};
use rest::{RestDetector, RestSettings, TurnWindow};
pub use settings::{FilterSettings, GpsSettings, GravitySettings, NoiseSource};
use stance::StanceDetector;
use window::RestWindow;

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
        /// Where the rest window moved or was too short to tell (`nav::stillness`): the
        /// attitude's and the gyros' offsets' σ it started with instead, degrees and °/s.
        in_motion: Option<MotionStart>,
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
    /// Position-only fixes moved at `fixes_m_s` while the velocity said `velocity_m_s` beyond
    /// its σ (`gps_aid::motion_from_fixes`): the velocity's σ was widened to `sigma_m_s`.
    VelocityWidened {
        fixes_m_s: f64,
        velocity_m_s: f64,
        sigma_m_s: f64,
    },
    /// The heading was taken from the GPS course over ground, moving it by `correction_deg`.
    HeadingFromCourse { correction_deg: f64 },
    /// North solved again from the Earth's rotation over the first `window_s` of rest
    /// (`north`), moving the heading by `correction_deg`; its 1 σ then, °.
    NorthRefined {
        correction_deg: f64,
        window_s: f64,
        sigma_deg: f64,
    },
    /// The receiver lost its fix (an outage) at `t_s`.
    GpsLost { t_s: f64 },
    /// A fix again after `gap_s` without one.
    GpsRegained { gap_s: f64 },
    /// A fix was refused before any test (first of each kind; all are counted).
    GpsRefused(GpsRefusal),
    /// The Earth's rotation is taken off from now on, at this latitude, ° (`nav::earth`):
    /// from the first fix (`from_fix`), else given (`--latitude`, the simulator's site).
    EarthRotation { lat_deg: f64, from_fix: bool },
    /// The rest window's gyros were quiet enough for a navigation-grade IMU: taken for one
    /// (`grade`), or not for the check it failed.
    ImuGrade(grade::Judgement),
}

/// A start without a still rest window (see [`FilterEvent::Started`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionStart {
    pub stillness: crate::nav::stillness::Stillness,
    pub tilt_sigma_deg: f64,
    pub gyro_bias_sigma_deg_s: f64,
}

/// Where the heading at Initialize came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingStart {
    /// The magnetometer's field (magnetic north).
    Compass,
    /// The seed's declaration: the long axis is north.
    Declared,
    /// The Earth's rotation as the still gyros read it (gyrocompassing): true north.
    EarthRotation,
    /// Nobody said: the long axis at Initialize is shown as north, the heading σ is that of a
    /// uniform direction, and no update moves it until the GPS course gives it.
    Unknown,
}

/// 1 σ of a heading nothing says anything about, rad: a direction uniform over the circle
/// has σ = π/√3 (104°).
pub const UNKNOWN_HEADING_SIGMA_RAD: f64 = std::f64::consts::PI / 1.732_050_807_568_877_2;

/// The largest tilt σ a start in motion claims, rad: 20°. A window of one sample of a hand
/// that swings a board reads gravity plus anything up to a g; the plumb line's first seconds
/// find the tilt from there (a wider σ only makes the first linearised updates worse).
const MAX_MOVING_TILT_SIGMA_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// Beyond this turn between a Null's end and Initialize, rad, the Null's mean rate is no
/// longer the still gyros' at the attitude Initialize finds (the gyrocompass is not tried):
/// 1°, fifty times what a consumer gyro's noise turns a resting board by in a few seconds.
const TURNED_SINCE_NULL_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;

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
    /// Σ |ω|² of the raw rates, (rad/s)², for their spread over the epoch (`Epoch::gyro_spread`).
    gyro_raw_sq: f64,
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

    /// The raw rates' variance about their mean over the epoch, per sample and axis (the
    /// trace of their covariance over three), (rad/s)²; never negative despite rounding.
    fn gyro_spread(&self) -> f64 {
        let n = f64::from(self.samples.max(1));
        ((self.gyro_raw_sq / n - (self.gyro_raw_body / n).norm_squared()) / 3.0).max(0.0)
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

/// The error-state Kalman filter mode.
pub struct Filter {
    /// The settings in force: those configured, or at Initialize those of the grade the rest
    /// window showed (`grade`).
    settings: FilterSettings,
    configured: FilterSettings,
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
    /// The Earth's rotation (`nav::earth`): its rate once the latitude is known, and the
    /// attitude at which the Null took the gyros' offsets.
    earth: EarthTerms,
    /// What the gyros read of the Earth's rotation beyond the Null's offsets, body frame,
    /// rad/s, and 2 Ω in the world frame for the Coriolis term: both taken once per epoch
    /// (the attitude turns them; 15 °/h turned by 20 ms of a car's 30 °/s is 1e-8 rad/s).
    earth_rate_body_rad_s: Vector3<f64>,
    twice_earth_rate_world_rad_s: Vector3<f64>,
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
    /// North refined over the first rest, while it lasts, where Initialize found it from the
    /// Earth's rotation (`north`).
    north: Option<RestNorth>,
    mag_ref: Option<MagReference>,
    /// The rest window Initialize aligns on (`window`).
    window: RestWindow,
    /// A Null started and no Initialize has closed its window yet (its samples fill the
    /// window even after a first Initialize; after the Null's end only the turned sums go on).
    window_open: bool,
    /// Initialize came with no window at all (no Null ran before it): the attitude is taken
    /// from the first sample that arrives.
    align_on_next_sample: bool,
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

/// The gyro bias's two parts (`eskf`): the rate is corrected by their sum, so every
/// measurement of the bias sees both.
const GYRO_BIAS_PARTS: [usize; 2] = [BG, BGF];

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
            configured: settings,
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
            earth: {
                let mut e = EarthTerms::default();
                if let crate::nav::earth::EarthRotation::AtLatitude(lat) = settings.earth {
                    e.set_latitude(lat);
                }
                e
            },
            earth_rate_body_rad_s: Vector3::zeros(),
            twice_earth_rate_world_rad_s: Vector3::zeros(),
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
            north: None,
            mag_ref: None,
            window: RestWindow::default(),
            window_open: false,
            align_on_next_sample: false,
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
        self.window = RestWindow::default();
        // A Null's window replaces the first sample an Initialize before it was waiting for.
        self.align_on_next_sample = false;
    }

    /// The Null ended (with offsets or without): its window is judged as it stands.
    pub fn null_ended(&mut self) {
        if self.window_open || !self.initialized {
            self.window.close_statistics();
        }
    }

    /// Initialize: align on the rest window (its means after the front end's corrections).
    /// `null_means`: the mean specific force and rate of the Null, if one ran, in the units
    /// the records now have (its own window otherwise).
    pub fn initialize(
        &mut self,
        null_means: Option<(Vector3<f64>, Vector3<f64>)>,
        events: &mut Vec<FilterEvent>,
    ) {
        if self.window.is_empty() && null_means.is_none() {
            // Nothing to align on yet (a log started without a Null): the first sample is
            // the window.
            self.rest_window_start();
            self.align_on_next_sample = true;
            return;
        }
        // Was the window a rest? If it moved, its mean rate was the motion's (the front end
        // took no offsets from it) and its mean force the gravity of no single attitude: the
        // samples turned into the last one's frame by the gyros are averaged instead, and the
        // start says how little that knows.
        let stillness = self.window.stillness(!self.configured.level_null);
        // Too few samples to tell: where a Null took its offsets from them (the front end
        // takes the operator's word for a short Null, as the seed did), so does the filter;
        // a window of a sample or two and no Null (`--null-s 0`) is no rest.
        let still = stillness.is_still()
            || (matches!(stillness, crate::nav::stillness::Stillness::Unknown { .. })
                && null_means.is_some());
        let n_window = self.window.accel_m_s2.n.max(1) as f64;
        // The Null's mean, else the filter's own window, else (no rest seen at all) level.
        let plausible = |f: &Vector3<f64>| f.norm() > 0.5 * STANDARD_GRAVITY_M_S2;
        // A window that moved keeps its mean's direction while it has one (a hand's second
        // of vigorous motion can leave a third of g: BROAD's trial 16), its σ saying how far
        // it is from g.
        let moving_mean = self.window.turned_force_mean_m_s2();
        // A still Null's means are in the body frame of its end; the board may have turned
        // since (the Cockpit's keys: Null, then Initialize a while later), and the gyros,
        // whose records then had the offsets taken off, carry the means through that turn.
        let current_from_null = self.window.closed_from_current().inverse();
        let turned_since_null = current_from_null.angle() > TURNED_SINCE_NULL_RAD;
        let f_found = if still {
            null_means
                .map(|(f, _)| f)
                .filter(plausible)
                .or(Some(self.window.accel_m_s2.mean).filter(plausible))
                .map(|f| current_from_null * f)
        } else {
            Some(moving_mean).filter(|f| f.norm() > 0.1 * STANDARD_GRAVITY_M_S2)
        };
        let f_mean = f_found.unwrap_or(Vector3::z() * STANDARD_GRAVITY_M_S2);
        let mag_mean = if still {
            current_from_null * self.window.mag_ut.mean
        } else {
            self.window.turned_field_mean_ut()
        };
        // The window's mean sample interval (0.01 s where it had fewer than two samples).
        let dt = self.window.mean_interval_s();
        // What IMU this is, where the settings leave it to the rest window.
        let judgement = grade::judge(
            self.window.gyro_rad_s.n,
            dt,
            &self.window.gyro_rad_s.variance(),
            &self.window.gyro_steps,
            &self.window.accel_m_s2.variance(),
            &self.window.accel_steps,
        )
        .filter(|_| self.configured.grade == grade::GradeChoice::FromRestWindow && still);
        self.settings = match judgement {
            Some(j) if j.grade == grade::Grade::Navigation => {
                self.configured.with_navigation_grade(j.accel_white)
            }
            _ => self.configured,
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
            // A window that moved measured its motion, not the noise: the floors then.
            let measured = |sigma: Option<f64>| sigma.filter(|_| still);
            self.noise = ProcessNoise {
                gyro_rad_s_rt_hz: density(
                    measured(self.window.gyro_rad_s.sigma()),
                    floor.gyro_rad_s_rt_hz,
                ),
                accel_m_s2_rt_hz: density(
                    measured(self.window.accel_m_s2.sigma()),
                    floor.accel_m_s2_rt_hz,
                ),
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
        // North from the Earth's rotation, where the gyros can see it: the window's mean rate
        // (its samples are raw — the Null's offsets came after them), levelled. At the first
        // Initialize only: a later Null's window has the first one's offsets taken off, and
        // what is left is no rotation to point with (after a turn it can even have Ω's length).
        let window_s = self.window.gyro_rad_s.n as f64 * dt;
        let gyrocompass = self
            .settings
            .gyrocompass_bias_rad_s
            .filter(|_| !self.initialized && still && !turned_since_null)
            .filter(|_| self.settings.earth != crate::nav::earth::EarthRotation::Off)
            .and_then(|bias| {
                self.gyrocompass_over(
                    &world_from_body,
                    bias,
                    &self.window.gyro_rad_s.mean,
                    window_s.max(dt),
                )
            });
        if let Some(g) = gyrocompass {
            world_from_body = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), g.azimuth_rad)
                * world_from_body;
        }
        let mut from_mag = false;
        self.mag_ref = None;
        if self.window.mag_ut.n > 0 {
            // The field is judged first (norm and dip do not depend on the heading); only an
            // Earth field may set the heading.
            let field_world = world_from_body * mag_mean;
            if MagReference::learn(&field_world, &self.settings.mag).is_none() {
                events.push(FilterEvent::MagUnusable {
                    norm_ut: field_world.norm(),
                });
            } else {
                if self.settings.heading_from_mag && gyrocompass.is_none() {
                    // Turn the field's horizontal part to north (magnetic; declination unknown).
                    let az = mag::azimuth_rad(&field_world);
                    world_from_body =
                        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), az) * world_from_body;
                    from_mag = true;
                }
                self.mag_ref =
                    MagReference::learn(&(world_from_body * mag_mean), &self.settings.mag);
            }
        }
        self.world_from_body = world_from_body;
        // A Null's offsets took up the Earth's rate at the attitude the board had then (the
        // seed's procedure: the board rests from the Null to Initialize; where it turned in
        // between, the gyros say by how much).
        self.earth.set_null_attitude(null_means.map(|_| {
            (world_from_body * current_from_null)
                .to_rotation_matrix()
                .into_inner()
        }));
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
        let mut tilt_sigma = (s.initial_accel_bias_m_s2.powi(2)
            + self.noise.accel_m_s2_rt_hz.powi(2) / (n_window * dt))
            .sqrt()
            / STANDARD_GRAVITY_M_S2;
        // No mean force to read a tilt from: level, knowing nothing.
        if f_found.is_none() {
            tilt_sigma = MAX_MOVING_TILT_SIGMA_RAD;
        }
        let mut gyro_bias_sigma = s.initial_gyro_bias_rad_s;
        let in_motion = (!still).then(|| {
            // The window's mean force is gravity plus the mean acceleration over it: a
            // velocity change over the window's length, as the plumb line reasons (a hand's
            // 0.5 m/s), at most MAX_MOVING_TILT_SIGMA (a single sample of a hand is anything).
            // The mean's own distance d from 1 g says an acceleration is in it: as much as
            // √(2gd + d²) where it lies across gravity (a bend's: 0.035 g of length for 2.6
            // m/s² and 15° of tilt), the most that d allows.
            let g = STANDARD_GRAVITY_M_S2;
            let d = (f_mean.norm() - g).abs();
            let turned_s = self.window.turned_span_s(dt);
            let motion_m_s2 =
                (s.gravity.motion_velocity_sigma_m_s / turned_s).max((2.0 * g * d + d * d).sqrt());
            tilt_sigma = tilt_sigma
                .hypot((motion_m_s2 / STANDARD_GRAVITY_M_S2).atan())
                .min(MAX_MOVING_TILT_SIGMA_RAD);
            // No rest gave the offsets: the gyros' turn-on bias is all there is.
            gyro_bias_sigma = s.unnulled_gyro_bias_rad_s;
            MotionStart {
                stillness,
                tilt_sigma_deg: tilt_sigma.to_degrees(),
                gyro_bias_sigma_deg_s: gyro_bias_sigma.max().to_degrees(),
            }
        });
        let (heading_start, heading_sigma) = match (from_mag, s.declared_heading_sigma_rad) {
            _ if gyrocompass.is_some() => (
                HeadingStart::EarthRotation,
                gyrocompass.map_or(0.0, |g| g.sigma_rad),
            ),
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
        // A board that moved through its window still moves: at a hand's speed, as the
        // plumb line reasons (a vehicle's is the GPS's to give: its first fixes reset it).
        let vel_sigma = if still {
            1e-3
        } else {
            s.gravity.motion_velocity_sigma_m_s
        };
        set(VEL, [vel_sigma; 3]);
        set(POS, [1e-3; 3]);
        set(BG, gyro_bias_sigma.into());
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
        // The rest window's mean is as good a plumb line as a full low-pass; a window that
        // moved is not, and the low-pass fills anew.
        self.plumb = if still {
            PlumbLine {
                force_world: world_from_body * f_mean,
                world_from_body: world_from_body.to_rotation_matrix().into_inner(),
                filled_s: self.settings.gravity.time_constant_s,
            }
        } else {
            PlumbLine::default()
        };
        self.rest.reset();
        self.turn_window.reset();
        // Where north came from the Earth's rotation, the rest goes on refining it. The
        // records arrive with the Null's offsets (its window's mean) taken off; until the
        // detector has had twice its hold time to call the rest, an unheld record is no end.
        self.north = gyrocompass.map(|_| {
            let offset = null_means.map_or_else(Vector3::zeros, |_| self.window.gyro_rad_s.mean);
            // From the last record before Initialize: the detector starts afresh there.
            let last_s = self.window.last_record_s().unwrap_or(0.0);
            RestNorth::start(
                self.window.gyro_rad_s.mean,
                self.window.gyro_rad_s.n,
                offset,
                dt,
                last_s + 2.0 * self.rest.min_still_s(),
            )
        });
        if let Some(d) = &mut self.stance {
            d.reset();
        }
        // The position is the world origin until a fix says where the board is.
        self.gps.restart();
        self.refresh_earth_rate();
        self.initialized = true;
        self.window_open = false;
        events.push(FilterEvent::Started {
            heading: heading_start,
            tilt_deg: up_body.angle(&Vector3::z()).to_degrees(),
            in_motion,
            gyro_noise_deg_s_rt_hz: self.noise.gyro_rad_s_rt_hz.to_degrees(),
            accel_noise_ug_rt_hz: self.noise.accel_m_s2_rt_hz / STANDARD_GRAVITY_M_S2 * 1e6,
            stance: self.stance.is_some(),
        });
        if let Some(j) =
            judgement.filter(|j| j.grade == grade::Grade::Navigation || j.quiet_but_doubtful())
        {
            events.push(FilterEvent::ImuGrade(j));
        }
        // After the start, what it turns with (a latitude from a later fix says so then).
        if let Some(lat_deg) = self.earth.latitude_deg() {
            events.push(FilterEvent::EarthRotation {
                lat_deg,
                from_fix: self.settings.earth == crate::nav::earth::EarthRotation::FromFirstFix,
            });
        }
    }

    /// The current solution (identity and zeros before Initialize).
    pub fn solution(&self) -> Solution {
        let mut s = self.solution_unangled();
        s.angles = crate::attitude::EulerAngles::from_quaternion(&s.world_from_body);
        s
    }

    /// The filter's state as shown after a record, written into `shown` (in place, as
    /// the navigator keeps it). The record's motion happened `latency_s` before its time: the
    /// solution is moved forward to the record's time (`nav::latency`).
    pub fn show(&self, latency_s: f64, shown: &mut crate::nav::FilterState) {
        shown.solution = self.solution_unangled();
        let s = &mut shown.solution;
        // By the rate and acceleration the record was integrated with (none yet: unmoved).
        if let Some((rate_body_rad_s, accel_world_m_s2, _)) = &self.previous {
            crate::nav::latency::move_forward(s, rate_body_rad_s, accel_world_m_s2, latency_s);
        }
        s.angles = crate::attitude::EulerAngles::from_quaternion(&s.world_from_body);
        shown.diagnostics = self.diagnostics;
        shown.initialized = self.is_initialized();
    }

    /// The solution with its Euler angles left at zero, for the callers above to fill once.
    fn solution_unangled(&self) -> Solution {
        Solution {
            world_from_body: self.world_from_body,
            angles: crate::attitude::EulerAngles::default(),
            velocity_world_m_s: self.translation.velocity_world_m_s,
            position_world_m: self.translation.position_world_m,
            gyro_bias_body_rad_s: self.gyro_bias_total(),
            accel_bias_body_m_s2: self.accel_bias,
            gyro_scale_error_body: self.gyro_error,
            sigma: self.initialized.then_some(self.sigma),
        }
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
            self.window
                .add(imu, mag.as_ref(), self.settings.rate_is_interval_mean);
            if self.align_on_next_sample {
                self.align_on_next_sample = false;
                self.initialize(None, events);
            }
        }
        if !self.initialized {
            self.previous = Some((Vector3::zeros(), Vector3::zeros(), imu.t_s));
            return;
        }

        let rate = (Matrix3::identity() - self.gyro_error)
            * (imu.gyro_body_rad_s - self.gyro_bias_total())
            - self.earth_rate_body_rad_s;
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
            let bias_sigma_rad_s = gyro_bias_variance(&self.p).sum().max(0.0).sqrt();
            self.turn_window.turning(bias_sigma_rad_s)
        };
        self.epoch.turning |= turning;
        let north_step = self
            .north
            .as_mut()
            .map(|n| n.add(imu.t_s, &imu.gyro_body_rad_s, still && !turning));
        match north_step {
            Some(NorthStep::Refine) => self.refine_north(events),
            Some(NorthStep::Ended) => {
                if self.north.as_ref().is_some_and(RestNorth::has_new_samples) {
                    self.refine_north(events);
                }
                self.north = None;
            }
            _ => {}
        }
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
        let accel = force_world
            + strapdown::gravity_world_m_s2()
            + self
                .translation
                .velocity_world_m_s
                .cross(&self.twice_earth_rate_world_rad_s);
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
        e.gyro_raw_sq += imu.gyro_body_rad_s.norm_squared();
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
        // In a run with GPS the term is what the parts' nonlinearity does at the rate turned
        // (0.0125 % of a car's 15 °/s on the ENC03, not its 5 % at the rail): the full figure
        // gave each of the drive's 90° turns ~3° of tilt σ, and each fix's velocity, noisy at
        // 0.1 m/s, then pulled the tilt about (0.8° at one fix in a turn, seed 2). Measured
        // (`accuracy`, 20 seeds): the drive's tilt 0.433° → 0.377°, heading 0.950° → 0.841°,
        // with `--nhc` 0.384° / 0.482° → 0.345° / 0.305°, the 30 s outage 38.4 → 36.4 m.
        // Without GPS the full figure stays at every rate: there it also stands for what the
        // model leaves out and only the plumb line can pull back — the bias that the zero-rate
        // updates learn from the first tenths of a degree per second of a motion that starts
        // below the rest detector's thresholds (circle70: 0.23 °/s, four times its σ, 1 s into
        // the circling), which the plumb line corrects only within a σ that admits the tilt it
        // leaves. At the rate turned, circle70 went 0.980° → 1.607°, swing70 0.656° → 0.900°,
        // the foot walk 0.331 % → 0.490 %; with GPS the velocity fixes see such a tilt.
        let scale_var = match self.settings.gyro_nonlinearity {
            Some(nl) if self.gps.position_set => {
                let counted = turned_rad / e.turn_rad.norm().max(f64::MIN_POSITIVE);
                nl.turn_variance(&e.turn_rad, e.dt_s, counted)
            }
            _ => self.settings.gyro_scale_sigma.powi(2) * turned_rad,
        };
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
                aids[AidKind::MagHeading.index()] =
                    self.mag_heading(t_s, &reference, &field_world, e.dt_s);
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
                // At rest the gyros read the bias and the Earth's rate beyond the Null's.
                let rate_at_rest = e.gyro_raw_body / n - self.earth_rate_body_rad_s;
                aids[AidKind::ZeroRate.index()] =
                    self.zero_rate(t_s, &rate_at_rest, e.dt_s, e.gyro_spread(), n);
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
        self.refresh_earth_rate();
    }

    /// Turn the attitude by `turn_rad` about up (counter-clockwise seen from above: a heading
    /// falls by it) and give the heading `heading_variance`, rad², its correlations cut —
    /// what a new heading from outside the filter (a GPS course, the gyrocompass again) does.
    fn turn_about_up(&mut self, turn_rad: f64, heading_variance: f64) {
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn_rad);
        self.world_from_body = turn * self.world_from_body;
        self.gps.heading_changed(-turn_rad);
        // So does the field the compass learnt at Initialize: it keeps the heading given now.
        if let Some(r) = self.mag_ref.as_mut() {
            r.azimuth_rad = crate::attitude::wrap_pi(r.azimuth_rad - turn_rad);
        }
        let turn_m = turn.to_rotation_matrix().into_inner();
        self.plumb.force_world = turn * self.plumb.force_world;
        self.plumb.world_from_body = turn_m * self.plumb.world_from_body;
        self.earth.turn(&turn_m);
        // The attitude's error is a world-frame angle, so turning the estimate about up turns
        // its error with it: the tilt's variances and its correlations with every other state
        // — with the body-frame accelerometer offsets above all, which at rest are one
        // measurement with the tilt, mixed into east and north by the heading. Left unturned
        // (before session 23), a 120° correction from the GPS course made the filter take the
        // wrong mix of tilt and offset for the one GPS sees, and the tilt's σ fell from 0.29°
        // to 0.005° within 15 s of a straight, where only the turns can part them.
        let mut t = Cov::identity();
        t.fixed_view_mut::<3, 3>(ATT, ATT).copy_from(&turn_m);
        self.p = t * self.p * t.transpose();
        let i = ATT + 2;
        for j in 0..N {
            self.p[(i, j)] = 0.0;
            self.p[(j, i)] = 0.0;
        }
        self.p[(i, i)] = heading_variance;
        self.sigma = sigma_of(&self.p);
        self.heading_known = true;
        // The Earth's rate can now be placed whole (its north part needs the heading).
        self.refresh_earth_rate();
    }

    /// The gyrocompass (`nav::earth::gyrocompass`) of a still window's mean raw rate (body
    /// frame, rad/s) over `window_s`, levelled by `world_from_body`: besides the Earth's
    /// rotation it holds the class's turn-on bias `bias_rad_s` and the gyros' noise averaged
    /// over the window.
    fn gyrocompass_over(
        &self,
        world_from_body: &UnitQuaternion<f64>,
        bias_rad_s: f64,
        mean_raw_body_rad_s: &Vector3<f64>,
        window_s: f64,
    ) -> Option<crate::nav::earth::Gyrocompass> {
        let noise_rad_s = self.noise.gyro_rad_s_rt_hz / window_s.sqrt();
        crate::nav::earth::gyrocompass(
            &(world_from_body * mean_raw_body_rad_s),
            bias_rad_s.hypot(noise_rad_s),
        )
    }

    /// North solved again from the first rest's samples so far (`north`): the heading
    /// replaced by the gyrocompass of the longer window. Where the mean no longer looks like
    /// the Earth's rotation (the board turned after all), the heading stays and the
    /// refinement stops.
    fn refine_north(&mut self, events: &mut Vec<FilterEvent>) {
        let (Some(north), Some(bias_rad_s)) =
            (self.north.as_mut(), self.settings.gyrocompass_bias_rad_s)
        else {
            return;
        };
        let window_s = north.window_s();
        let mean_raw_body = north.mean_raw_body_rad_s();
        match self.gyrocompass_over(
            &self.world_from_body,
            bias_rad_s,
            &mean_raw_body,
            window_s.max(f64::MIN_POSITIVE),
        ) {
            Some(g) => {
                self.turn_about_up(g.azimuth_rad, g.sigma_rad.powi(2));
                events.push(FilterEvent::NorthRefined {
                    // The turn about up lowers the heading by as much.
                    correction_deg: -g.azimuth_rad.to_degrees(),
                    window_s,
                    sigma_deg: g.sigma_rad.to_degrees(),
                });
            }
            None => self.north = None,
        }
    }

    /// The Earth's rotation terms at the current attitude (`earth_rate_body_rad_s`).
    fn refresh_earth_rate(&mut self) {
        let c = self.world_from_body.to_rotation_matrix().into_inner();
        self.earth_rate_body_rad_s = self.earth.rate_change_body(&c, self.heading_known);
        self.twice_earth_rate_world_rad_s = self.earth.twice_rate_world(self.heading_known);
    }

    /// Where on the Earth the board is, once a fix says: the latitude, °, for the Earth's
    /// rotation, where the settings leave it to the first fix. The first one counts (the rate
    /// changes by 1e-5 of itself per km).
    pub fn learn_latitude(&mut self, lat_deg: f64, events: &mut Vec<FilterEvent>) {
        let from_fix = self.settings.earth == crate::nav::earth::EarthRotation::FromFirstFix;
        if from_fix && !self.earth.latitude_known() && lat_deg.is_finite() && lat_deg.abs() <= 90.0
        {
            self.earth.set_latitude(lat_deg);
            if self.initialized {
                self.refresh_earth_rate();
                events.push(FilterEvent::EarthRotation {
                    lat_deg,
                    from_fix: true,
                });
            }
        }
    }

    /// A Null ended after Initialize: its offsets took up the Earth's rate at the attitude
    /// now.
    pub fn null_taken(&mut self) {
        if self.initialized {
            self.earth
                .set_null_attitude(Some(self.world_from_body.to_rotation_matrix().into_inner()));
            self.refresh_earth_rate();
        }
    }
}

#[cfg(test)]
mod tests;

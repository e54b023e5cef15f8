//! The simulated sensor board: a scenario's true motion, measured by the seed's sensors
//! (`errors`), filtered by its Butterworth low-passes at an internal rate well above the DAQ's
//! (`analog`), amplified and converted to 12-bit ticks (`board`) (seed §4–5), delivered as DAQ
//! records with the truth beside every one.
//!
//! Truth is derived from the scenario's pose by differentiation: body rates from the quaternion
//! over ±0.1 ms, acceleration from the position over ±1 ms (central differences; the poses are
//! smooth, so both are exact far below a tick). Sensors see body rates and the specific force
//! `f = Rᵀ (a − g)`, which reads +1 g on z for a level board at rest.

pub mod analog;
pub mod errors;
pub mod gps;
pub mod scenario;
pub mod scenario_file;
pub mod thermal;

use crate::board::{BoardDescription, BoardSpec, CHANNEL_COUNT, CHANNELS, Channel};
use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::sample::{Command, RawSample, Reading, SourceItem, Truth};
use crate::source::{Delivery, Source};
use analog::AnalogChain;
use errors::{BiasWander, BoardErrors, ErrorSwitches};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use scenario::Scenario;
use std::collections::VecDeque;
use thermal::ThermalModel;

/// Default time the board has been on before acquisition: the seed waited at least 20 min for
/// the temperatures to settle (§7.2).
pub const DEFAULT_POWERED_BEFORE_S: f64 = 1800.0;

/// Mixed into the seed for the bias wander's own random stream, so switching the wander on or
/// off leaves every other source's realisation (noise, temperature, GPS) as it was.
const BIAS_WANDER_STREAM: u64 = 0x6269_6173_5f77_616e; // "bias_wan"

/// Half-step for the rate derivative of the attitude, s.
const ATTITUDE_DIFF_STEP_S: f64 = 1e-4;
/// Half-step for the velocity and acceleration derivatives of the position, s.
const POSITION_DIFF_STEP_S: f64 = 1e-3;

/// Everything that defines a simulated run.
#[derive(Debug, Clone)]
pub struct SimConfig {
    pub scenario: Scenario,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub seed: u64,
    /// How long the board had been switched on when acquisition started, s (its warm-up).
    pub powered_before_s: f64,
    pub errors: ErrorSwitches,
    /// Forward the scenario's `Feedback(true)` commands (off: levelling stays off).
    pub feedback: bool,
}

/// The kinematic truth at one instant: what the sensors are exposed to.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics {
    pub truth: Truth,
    pub body_rate_rad_s: Vector3<f64>,
    pub specific_force_body_m_s2: Vector3<f64>,
}

/// Truth and sensor inputs at `t_s` of a scenario.
pub fn kinematics_at(scenario: &Scenario, t_s: f64, temp_c: f64) -> Kinematics {
    let pose = scenario.pose_at(t_s);
    let q = pose.angles.to_quaternion();
    let h = ATTITUDE_DIFF_STEP_S;
    let q_before = scenario.pose_at(t_s - h).angles.to_quaternion();
    let q_after = scenario.pose_at(t_s + h).angles.to_quaternion();
    let body_rate_rad_s = (q_before.inverse() * q_after).scaled_axis() / (2.0 * h);

    let hp = POSITION_DIFF_STEP_S;
    let p_before = scenario.pose_at(t_s - hp).position_world_m;
    let p_after = scenario.pose_at(t_s + hp).position_world_m;
    let p = pose.position_world_m;
    let velocity_world_m_s = (p_after - p_before) / (2.0 * hp);
    let accel_world_m_s2 = (p_after - 2.0 * p + p_before) / (hp * hp);
    let gravity_world_m_s2 = Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_M_S2);
    let specific_force_body_m_s2 = q.inverse() * (accel_world_m_s2 - gravity_world_m_s2);

    Kinematics {
        truth: Truth {
            world_from_body: q,
            position_world_m: p,
            velocity_world_m_s,
            temp_c,
            sensor_bias: None,
        },
        body_rate_rad_s,
        specific_force_body_m_s2,
    }
}

/// A simulated board running a scenario.
pub struct SimBoard {
    board: BoardSpec,
    /// The board description's name, for the run's description.
    board_name: String,
    /// The GPS antenna in the body frame, m (the board description's).
    gps_antenna_body_m: Vector3<f64>,
    errors: BoardErrors,
    /// The unit's gyro and accelerometer scale and cross-axis errors (E and A of the
    /// truth), constants of the unit built once from `errors`.
    gyro_scale_error: nalgebra::Matrix3<f64>,
    accel_scale_error: nalgebra::Matrix3<f64>,
    analog: AnalogChain,
    thermal: ThermalModel,
    /// Each sensor's own temperature (lagging the board's by its thermal mass), °C.
    sensor_temps_c: Option<[f64; CHANNEL_COUNT]>,
    /// Fraction of the board–sensor temperature difference each sensor closes per sample.
    thermal_follow: [f64; CHANNEL_COUNT],
    /// The board's GPS receiver, if the scenario has one.
    gps: Option<gps::GpsReceiver>,
    /// The Earth's rotation in the world frame (ENU at the site), rad/s: zero with
    /// `ErrorSwitches::earth_rotation` off.
    earth_rate_world_rad_s: Vector3<f64>,
    config: SimConfig,
    rng: Pcg64Mcg,
    /// Each channel's bias instability and rate random walk, and their own random stream.
    wander: [BiasWander; CHANNEL_COUNT],
    wander_rng: Pcg64Mcg,
    schedule: VecDeque<(f64, Command)>,
    n_samples: u64,
    next_seq: u64,
}

/// The errors of the board unit a seed makes (what [`SimBoard::new`] draws): the truth a
/// calibration of that unit is checked against.
pub fn unit_errors(description: &BoardDescription, seed: u64) -> BoardErrors {
    BoardErrors::draw(
        description,
        ErrorSwitches::default(),
        &mut Pcg64Mcg::seed_from_u64(seed),
    )
}

impl SimBoard {
    pub fn new(description: BoardDescription, config: SimConfig) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(config.seed);
        let errors = BoardErrors::draw(&description, config.errors, &mut rng);
        let mut wander_rng = Pcg64Mcg::seed_from_u64(config.seed ^ BIAS_WANDER_STREAM);
        let wander = errors
            .channels
            .map(|e| BiasWander::stationary(&e, 1.0 / config.rate_hz, &mut wander_rng));
        let board_name = description.name.clone();
        let gps_antenna_body_m = description.gps_antenna_body_m;
        let board = description.spec;
        let schedule = config
            .scenario
            .schedule()
            .into_iter()
            .filter(|&(t, c)| {
                t <= config.duration_s && (config.feedback || c != Command::Feedback(true))
            })
            .collect();
        let n_samples = (config.duration_s * config.rate_hz).floor() as u64;
        let dt_s = 1.0 / config.rate_hz;
        let thermal_follow = errors.channels.map(|e| {
            if e.thermal_lag_s > 0.0 {
                1.0 - (-dt_s / e.thermal_lag_s).exp()
            } else {
                1.0
            }
        });
        Self {
            thermal_follow,
            analog: AnalogChain::new(&board, config.rate_hz),
            thermal: ThermalModel::new(config.scenario.environment, config.powered_before_s),
            sensor_temps_c: None,
            gps: config.scenario.gps.clone().map(gps::GpsReceiver::new),
            earth_rate_world_rad_s: if config.errors.earth_rotation {
                crate::geodesy::earth_rate_enu_rad_s(gps::SIM_ORIGIN.lat_deg)
            } else {
                Vector3::zeros()
            },
            board,
            board_name,
            gps_antenna_body_m,
            gyro_scale_error: errors.gyro_scale_error(),
            accel_scale_error: errors.accel_scale_error(),
            errors,
            config,
            rng,
            wander,
            wander_rng,
            schedule,
            n_samples,
            next_seq: 0,
        }
    }

    fn sample(&mut self, seq: u64) -> SourceItem {
        let t_s = seq as f64 / self.config.rate_hz;
        let temps = self.thermal.step(t_s, &mut self.rng);
        let k = kinematics_at(&self.config.scenario, t_s, temps.board_c);
        // Each sensor sees the component along its own (possibly misaligned) axis.
        let along =
            |ch: Channel, v: &Vector3<f64>| self.errors.channels[ch.index()].axis_body.dot(v);
        // The Earth turns the board with it, and its velocity over the ground feels the
        // Coriolis force: the gyros read Cᵀ Ω more, the accelerometers Cᵀ (2 Ω × v) (Groves
        // §5.4; the centrifugal part is in gravity). Exactly zero with the switch off.
        let body_from_world = k.truth.world_from_body.inverse();
        let w_ie = &self.earth_rate_world_rad_s;
        let f = k.specific_force_body_m_s2
            + body_from_world * (2.0 * w_ie.cross(&k.truth.velocity_world_m_s));
        let w = k.body_rate_rad_s + body_from_world * w_ie;
        let (f, w) = (&f, &w);
        let inputs_si: [f64; CHANNEL_COUNT] = [
            along(Channel::Ax, f),
            along(Channel::Ay, f),
            along(Channel::Az, f),
            along(Channel::Wx, w),
            along(Channel::Wy, w),
            along(Channel::Wz, w),
            k.truth.temp_c,
        ];
        // Sensor temperatures: each follows the board with its own thermal lag.
        let sensor_temps = self
            .sensor_temps_c
            .get_or_insert([temps.board_c; CHANNEL_COUNT]);
        let mut bias_si = [0.0; CHANNEL_COUNT];
        for ch in CHANNELS {
            let i = ch.index();
            sensor_temps[i] += self.thermal_follow[i] * (temps.board_c - sensor_temps[i]);
            if ch != Channel::Temp {
                // Bias instability and rate random walk, one step per DAQ sample (their
                // shortest correlation time, 1 s, is long next to any sample interval).
                let wander = if seq == 0 {
                    self.wander[i].value()
                } else {
                    self.wander[i].step(&mut self.wander_rng)
                };
                bias_si[i] =
                    self.errors
                        .temperature_bias(ch, sensor_temps[i], temps.board_rate_c_s)
                        + wander;
            }
        }
        if seq == 0 {
            self.analog.settle(&inputs_si, &bias_si, &self.errors);
        }
        let sensed = self
            .analog
            .sample(&inputs_si, &bias_si, &self.errors, &mut self.rng);
        let ticks = CHANNELS.map(|ch| self.board.si_to_ticks(ch, sensed[ch.index()]));
        let bias =
            |ch: Channel| self.errors.channels[ch.index()].zero_offset_si + bias_si[ch.index()];
        let truth = Truth {
            sensor_bias: Some(crate::sample::SensorBias {
                accel_m_s2: Vector3::new(bias(Channel::Ax), bias(Channel::Ay), bias(Channel::Az)),
                gyro_rad_s: Vector3::new(bias(Channel::Wx), bias(Channel::Wy), bias(Channel::Wz)),
                gyro_scale_error: self.gyro_scale_error,
                accel_scale_error: self.accel_scale_error,
            }),
            ..k.truth
        };
        SourceItem::Sample {
            reading: Reading::Ticks(RawSample { seq, t_s, ticks }),
            truth: Some(truth),
        }
    }
}

impl Source for SimBoard {
    fn describe(&self) -> String {
        format!(
            "simulated sensor board '{}', scenario '{}', {} Hz, {:.1} s, seed {}",
            self.board_name,
            self.config.scenario.name,
            self.config.rate_hz,
            self.config.duration_s,
            self.config.seed
        ) + if self.config.errors.earth_rotation {
            ""
        } else {
            ", non-rotating Earth"
        }
    }

    fn delivery(&self) -> Delivery {
        Delivery::Lossless
    }

    fn rate_hz(&self) -> f64 {
        self.config.rate_hz
    }

    fn expected_samples(&self) -> Option<u64> {
        Some(self.n_samples)
    }

    fn has_truth(&self) -> bool {
        true
    }

    /// The site whose rotation the gyros read (none on a non-rotating Earth).
    fn site(&self) -> super::Site {
        if self.config.errors.earth_rotation {
            super::Site::At(gps::SIM_ORIGIN)
        } else {
            super::Site::NonRotating
        }
    }

    fn next_item(&mut self) -> anyhow::Result<Option<SourceItem>> {
        if self.next_seq >= self.n_samples {
            return Ok(None);
        }
        let t_next_s = self.next_seq as f64 / self.config.rate_hz;
        if let Some(&(t_s, command)) = self.schedule.front()
            && t_s <= t_next_s
        {
            self.schedule.pop_front();
            return Ok(Some(SourceItem::Command { t_s, command }));
        }
        if let Some(receiver) = &mut self.gps
            && receiver.next_time_s() <= t_next_s
        {
            // The GPS sees the true motion of its antenna: the board's, moved by the lever
            // arm, and its velocity by the turn of that arm (ω × l).
            let k = kinematics_at(&self.config.scenario, receiver.next_time_s(), 0.0);
            let q = k.truth.world_from_body;
            let lever = &self.gps_antenna_body_m;
            let fix = receiver.epoch(
                &(k.truth.position_world_m + q * lever),
                &(k.truth.velocity_world_m_s + q * k.body_rate_rad_s.cross(lever)),
                &mut self.rng,
            );
            return Ok(Some(SourceItem::Gps(Box::new(fix))));
        }
        let seq = self.next_seq;
        self.next_seq += 1;
        Ok(Some(self.sample(seq)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(name: &str) -> SimConfig {
        SimConfig {
            scenario: Scenario::builtin(name).unwrap(),
            rate_hz: 300.0,
            duration_s: 30.0,
            seed: 42,
            powered_before_s: DEFAULT_POWERED_BEFORE_S,
            errors: ErrorSwitches::default(),
            feedback: true,
        }
    }

    #[test]
    fn a_level_board_at_rest_feels_one_g_up_and_no_rotation() {
        let s = Scenario::builtin("still").unwrap();
        let k = kinematics_at(&s, 10.0, 25.0);
        assert!(
            (k.specific_force_body_m_s2 - Vector3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2)).norm()
                < 1e-9
        );
        assert!(k.body_rate_rad_s.norm() < 1e-12);
    }

    #[test]
    fn same_seed_same_records() {
        let collect = |seed| {
            let mut c = config("demo");
            c.seed = seed;
            let mut b = SimBoard::new(BoardDescription::seed(), c);
            let mut v = Vec::new();
            while let Some(item) = b.next_item().unwrap() {
                if let SourceItem::Sample { reading, .. } = item {
                    v.push(reading);
                }
            }
            v
        };
        let a = collect(1);
        assert_eq!(a.len(), 9000);
        assert_eq!(a, collect(1));
        assert_ne!(a, collect(2));
    }

    #[test]
    fn commands_come_before_the_sample_they_apply_to() {
        let mut b = SimBoard::new(BoardDescription::seed(), config("demo"));
        let mut last_t = -1.0;
        let mut commands = 0;
        while let Some(item) = b.next_item().unwrap() {
            match item {
                SourceItem::Command { t_s, .. } => {
                    assert!(t_s >= last_t);
                    commands += 1;
                }
                SourceItem::Sample { reading, .. } => last_t = reading.t_s(),
                SourceItem::Gps(_) => panic!("the demo has no GPS"),
                SourceItem::Note { .. } => panic!("the simulator has nothing to note"),
            }
        }
        assert_eq!(commands, 4); // NullStart, NullStop, Initialize, Feedback(true)
    }
}

#[cfg(test)]
mod allan_tests {
    use super::*;
    use crate::board::Channel;
    use crate::source::sim::thermal::ThermalEnvironment;

    /// Overlapping Allan deviation of a rate series at cluster time `m` samples.
    fn allan_deviation(x: &[f64], m: usize) -> f64 {
        // θ: the integrated signal; σ²(τ) = Σ (θ[k+2m] − 2θ[k+m] + θ[k])² / (2 τ² (N − 2m)).
        let mut theta = vec![0.0; x.len() + 1];
        for (k, v) in x.iter().enumerate() {
            theta[k + 1] = theta[k] + v;
        }
        let n = theta.len() - 2 * m;
        let sum: f64 = (0..n)
            .map(|k| (theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k]).powi(2))
            .sum();
        (sum / (2.0 * (m * m) as f64 * n as f64)).sqrt()
    }

    #[test]
    fn a_still_boards_allan_deviation_at_short_tau_is_the_configured_white_noise() {
        // Noise only, at a constant temperature: the gyro's Allan deviation must fall as
        // d/√(2τ), d the datasheet's (one-sided) density — for white rate noise of one-sided
        // PSD d², σ²(τ) = d²/(2τ) (IEEE 952) — through the filter, the amplifier and the ticks.
        let mut scenario = Scenario::builtin("still").unwrap();
        scenario.environment = ThermalEnvironment::Constant { temp_c: 25.0 };
        let rate_hz = 300.0;
        let config = SimConfig {
            scenario,
            rate_hz,
            duration_s: 120.0,
            seed: 9,
            powered_before_s: DEFAULT_POWERED_BEFORE_S,
            errors: ErrorSwitches {
                zero_offset: false,
                sensitivity: false,
                saturation: false,
                temperature: false,
                accel_bias_instability: false,
                gyro_bias_instability: false,
                random_walk: false,
                ..ErrorSwitches::default()
            },
            feedback: false,
        };
        let description = BoardDescription::seed();
        let spec = description.spec.clone();
        let mut board = SimBoard::new(description, config);
        let mut wx = Vec::new();
        while let Some(item) = board.next_item().unwrap() {
            if let SourceItem::Sample {
                reading: Reading::Ticks(raw),
                ..
            } = item
            {
                wx.push(spec.ticks_to_si(Channel::Wx, f64::from(raw.ticks[Channel::Wx.index()])));
            }
        }
        let density = 0.03f64.to_radians(); // ENC03, (°/s)/√Hz in assets/board.toml
        for tau_s in [0.1, 0.3, 1.0] {
            let m = (tau_s * rate_hz) as usize;
            let adev = allan_deviation(&wx, m);
            let expected = density / (2.0 * tau_s).sqrt();
            assert!(
                (adev / expected - 1.0).abs() < 0.1,
                "τ {tau_s} s: {adev:e} vs {expected:e}"
            );
        }
    }
}

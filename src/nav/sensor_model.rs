//! Ticks → SI: the first stage of the seed's `f_handle_Buf()` (§5.3.2): temperature
//! compensation per sensor, subtract the null offset, scale to SI, and — for a calibrated
//! board unit — the triads' sensitivity and axis corrections (`board::calibration`). Sources
//! that deliver SI values already (imported logs, serial IMUs) only get their null offsets
//! subtracted.
//!
//! The scale comes from the shared [`BoardSpec`], so the navigation inverts exactly the chain
//! the board (or the simulator) applies. Null offsets are in ticks and replace the nominal zero
//! (the 2.5 V working point, or the calibration's zero offset) once nulling has measured them.
//! A channel's temperature model then corrects from the temperature its zero was found at
//! (seed §6.5: polynomials in T − T_ref).

use crate::board::calibration::{Calibration, TemperatureRate, ThermalLag};
use crate::board::{BoardSpec, CHANNEL_COUNT, Channel};
use crate::sample::{RawSample, Reading, SiSample};
use nalgebra::Vector3;

/// The null offsets in force, in the unit of the source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NullOffsets {
    /// Ticks from the working point (2.5 V), per channel (the temperature channel is absolute
    /// and never nulled: 0).
    Ticks([f64; CHANNEL_COUNT]),
    /// What is subtracted from an SI source's readings.
    Si {
        accel_m_s2: Vector3<f64>,
        gyro_rad_s: Vector3<f64>,
    },
}

/// The motion channels (ax … wz).
const MOTION: usize = 6;

/// The sensor model of the navigation side.
pub struct SensorModel {
    board: BoardSpec,
    /// Ticks at which each channel reads zero (the working point, or the calibration's zero,
    /// until nulled).
    zero_ticks: [f64; CHANNEL_COUNT],
    /// The temperature each motion channel's zero holds at (the Null's, or the
    /// calibration's); None: the zero is the nominal one and a temperature model gives the
    /// whole offset.
    zero_temp_c: [Option<f64>; MOTION],
    /// The board temperature's rate when the Null found the zeros, °C/s: a zero measured
    /// while the board warms holds the rate term of that moment too.
    zero_rate_c_s: f64,
    si_per_tick: [f64; CHANNEL_COUNT],
    /// Offsets subtracted from SI sources (zero until nulled).
    si_accel_offset_m_s2: Vector3<f64>,
    si_gyro_offset_rad_s: Vector3<f64>,
    /// Whether the last record came from an SI source (what a null then averaged).
    si_source: bool,
    temp_ref_c: Option<f64>,
    temp_rate: TemperatureRate,
    /// Each motion sensor's own temperature, where its model gives it a thermal lag.
    sensor_temp: [ThermalLag; MOTION],
    /// The board's anti-aliasing filters' delays, evened out across the channels (`latency`).
    aligner: super::latency::ChannelAligner,
}

impl SensorModel {
    pub fn new(board: BoardSpec) -> Self {
        let si_per_tick = crate::board::CHANNELS.map(|ch| board.si_per_tick(ch));
        let mut zero_ticks = [board.working_point_ticks(); CHANNEL_COUNT];
        let mut zero_temp_c = [None; MOTION];
        let cal = &board.calibration;
        for (offset, triad) in [(0, &cal.accel), (3, &cal.gyro)] {
            if let Some(t) = triad {
                for k in 0..3 {
                    zero_ticks[offset + k] += t.zero_offset_si[k] / si_per_tick[offset + k];
                    // A zero without its temperature is taken as the reference's (25 °C),
                    // so a temperature model never adds its whole offset on top of it.
                    zero_temp_c[offset + k] = Some(
                        t.temp_c
                            .unwrap_or(crate::source::sim::errors::TEMP_REFERENCE_C),
                    );
                }
            }
        }
        Self {
            zero_ticks,
            zero_temp_c,
            zero_rate_c_s: 0.0,
            si_per_tick,
            si_accel_offset_m_s2: Vector3::zeros(),
            si_gyro_offset_rad_s: Vector3::zeros(),
            si_source: false,
            temp_ref_c: None,
            temp_rate: TemperatureRate::default(),
            sensor_temp: [ThermalLag::default(); MOTION],
            aligner: super::latency::ChannelAligner::new(&board),
            board,
        }
    }

    /// How long before its time the last record's motion happened, s: the board's filter
    /// delay for its ticks (`latency`), 0 for an SI source (whose filters are not known: its
    /// records never pass the aligner).
    pub fn latency_s(&self) -> f64 {
        if self.aligner.has_aligned() {
            self.aligner.latency_s()
        } else {
            0.0
        }
    }

    /// Each motion sensor's temperature after the board's reading `temp_c` at `t_s`: the
    /// reading itself, or through the sensor's thermal lag where its model has one.
    fn sensor_temps_c(&mut self, t_s: f64, temp_c: f64) -> [f64; MOTION] {
        let cal = &self.board.calibration;
        if cal.temperature.iter().all(Option::is_none) {
            // No temperature model reads them (every uncalibrated record).
            return [temp_c; MOTION];
        }
        std::array::from_fn(|i| {
            let lag_s = cal.temperature[i].as_ref().map_or(0.0, |m| m.lag_s);
            self.sensor_temp[i].update(t_s, temp_c, lag_s)
        })
    }

    fn calibration(&self) -> &Calibration {
        &self.board.calibration
    }

    /// The channels a null averages for this record: ticks as they came, or the SI values
    /// (NaN for a temperature the source does not have).
    pub fn null_channels(&mut self, reading: &Reading) -> [f64; CHANNEL_COUNT] {
        match reading {
            Reading::Ticks(raw) => {
                self.si_source = false;
                raw.ticks.map(f64::from)
            }
            Reading::Si(s) => {
                self.si_source = true;
                let s = self.si_calibrated(s);
                let (a, w) = (s.accel_body_m_s2, s.gyro_body_rad_s);
                [a.x, a.y, a.z, w.x, w.y, w.z, s.temp_c.unwrap_or(f64::NAN)]
            }
        }
    }

    /// Adopt null offsets from the means of [`Self::null_channels`], averaged while the board
    /// stood still. `level_gravity_m_s2`: the board also stood level (the seed's procedure,
    /// §6.4), so each accelerometer then read its at-rest value (0, except +1 g on az) and its
    /// offset is the difference; `None`: the board lay as it happened to, so only the gyros
    /// are nulled — an accelerometer offset taken from a tilted board would be the tilt, and
    /// the filter finds the tilt from the same means instead. The temperature is absolute and
    /// is not nulled; its mean becomes the reference temperature.
    pub fn adopt_null(&mut self, means: &[f64; CHANNEL_COUNT], level_gravity_m_s2: Option<f64>) {
        if self.si_source {
            if let Some(g) = level_gravity_m_s2 {
                self.si_accel_offset_m_s2 = Vector3::new(means[0], means[1], means[2] - g);
            }
            self.si_gyro_offset_rad_s = Vector3::new(means[3], means[4], means[5]);
            let t = means[Channel::Temp.index()];
            self.temp_ref_c = t.is_finite().then_some(t);
            return;
        }
        let mean_ticks = means;
        let temp_c = self
            .board
            .ticks_to_si(Channel::Temp, mean_ticks[Channel::Temp.index()]);
        // A level board reads gravity through its axes' errors: the reading whose corrected
        // value is +1 g on z.
        let level_raw_si = level_gravity_m_s2.map(|g| {
            let c = self.calibration().accel.map(|a| a.correction);
            c.and_then(|c| c.try_inverse())
                .map_or(Vector3::new(0.0, 0.0, g), |inv| {
                    inv * Vector3::new(0.0, 0.0, g)
                })
        });
        for ch in crate::board::CHANNELS {
            let i = ch.index();
            self.zero_ticks[i] = match (ch, level_raw_si) {
                (Channel::Temp, _) => continue,
                (Channel::Ax | Channel::Ay | Channel::Az, None) => continue,
                (Channel::Ax | Channel::Ay | Channel::Az, Some(raw)) => {
                    mean_ticks[i] - raw[i] / self.si_per_tick[i]
                }
                _ => mean_ticks[i],
            };
            self.zero_temp_c[i] = Some(temp_c);
        }
        // The gyros' zeros (and a level Null's accelerometers') now hold the rate term of the
        // Null's moment; the triads not nulled keep a calibration's zero, found at rest.
        self.zero_rate_c_s = self.temp_rate.rate_c_s();
        self.temp_ref_c = Some(temp_c);
    }

    /// A null's channel means in the corrected SI units the records now have: the mean
    /// specific force and rate of the rest window (without temperature compensation, which is
    /// zero at the reference temperature the same window set).
    pub fn corrected_means(&self, means: &[f64; CHANNEL_COUNT]) -> (Vector3<f64>, Vector3<f64>) {
        if self.si_source {
            (
                Vector3::new(means[0], means[1], means[2]) - self.si_accel_offset_m_s2,
                Vector3::new(means[3], means[4], means[5]) - self.si_gyro_offset_rad_s,
            )
        } else {
            let si = |i: usize| (means[i] - self.zero_ticks[i]) * self.si_per_tick[i];
            self.corrected(
                Vector3::new(si(0), si(1), si(2)),
                Vector3::new(si(3), si(4), si(5)),
            )
        }
    }

    /// The calibration's sensitivity and axis corrections (the zero offsets are in the
    /// zeros already).
    fn corrected(&self, accel: Vector3<f64>, gyro: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let cal = self.calibration();
        (
            cal.accel.map_or(accel, |c| c.correction * accel),
            cal.gyro.map_or(gyro, |c| c.correction * gyro),
        )
    }

    /// The null offsets in force.
    pub fn null_offsets(&self) -> NullOffsets {
        if self.si_source {
            NullOffsets::Si {
                accel_m_s2: self.si_accel_offset_m_s2,
                gyro_rad_s: self.si_gyro_offset_rad_s,
            }
        } else {
            let wp = self.board.working_point_ticks();
            let mut offsets = self.zero_ticks.map(|z| z - wp);
            offsets[Channel::Temp.index()] = 0.0;
            NullOffsets::Ticks(offsets)
        }
    }

    pub fn temp_ref_c(&self) -> Option<f64> {
        self.temp_ref_c
    }

    /// Convert one record.
    pub fn to_si(&mut self, reading: &Reading) -> SiSample {
        match reading {
            Reading::Ticks(raw) => self.ticks_to_si(raw),
            Reading::Si(s) => self.si_corrected(s),
        }
    }

    /// An SI record through the IMU's calibration (`--calibration`), if it has one: the
    /// temperature models (from the temperature the triad's zero was found at, or their whole
    /// offset without a triad — as for ticks), the zero offsets, the triads' corrections. The
    /// Null then takes what is left of the gyros' zeros.
    fn si_calibrated(&mut self, s: &SiSample) -> SiSample {
        let cal = &self.board.calibration;
        if cal.is_empty() {
            return *s;
        }
        let rate_c_s = match s.temp_c {
            Some(t) if cal.uses_temperature_rate() => self.temp_rate.update(s.t_s, t),
            _ => 0.0,
        };
        let sensor_temps = s.temp_c.map(|t| self.sensor_temps_c(s.t_s, t));
        let cal = &self.board.calibration;
        let comp = |i: usize| match (&cal.temperature[i], sensor_temps) {
            (Some(m), Some(temps)) => {
                let t = temps[i];
                let triad = if i < 3 { &cal.accel } else { &cal.gyro };
                let reference = triad.map(|c| {
                    m.zero_si(
                        c.temp_c
                            .unwrap_or(crate::source::sim::errors::TEMP_REFERENCE_C),
                        0.0,
                    )
                });
                m.zero_si(t, rate_c_s) - reference.unwrap_or(0.0)
            }
            _ => 0.0,
        };
        let a = s.accel_body_m_s2 - Vector3::new(comp(0), comp(1), comp(2));
        let w = s.gyro_body_rad_s - Vector3::new(comp(3), comp(4), comp(5));
        SiSample {
            accel_body_m_s2: cal.accel.map_or(a, |c| c.apply(&a)),
            gyro_body_rad_s: cal.gyro.map_or(w, |c| c.apply(&w)),
            ..*s
        }
    }

    fn si_corrected(&mut self, s: &SiSample) -> SiSample {
        let s = &self.si_calibrated(s);
        SiSample {
            seq: s.seq,
            t_s: s.t_s,
            accel_body_m_s2: s.accel_body_m_s2 - self.si_accel_offset_m_s2,
            gyro_body_rad_s: s.gyro_body_rad_s - self.si_gyro_offset_rad_s,
            mag_body_ut: s.mag_body_ut,
            temp_c: s.temp_c,
        }
    }

    fn ticks_to_si(&mut self, raw: &RawSample) -> SiSample {
        let temp_c = self
            .board
            .ticks_to_si(Channel::Temp, f64::from(raw.ticks[Channel::Temp.index()]));
        let rate_c_s = if self.calibration().uses_temperature_rate() {
            self.temp_rate.update(raw.t_s, temp_c)
        } else {
            0.0
        };
        let sensor_temps = self.sensor_temps_c(raw.t_s, temp_c);
        // The converter's samples of the six motion channels, aligned to the slowest filter
        // (`latency`) before anything is subtracted: the zeros a Null adopts change the SI
        // values from one record to the next, and the delay is the analog filters', in front
        // of the converter.
        let mut ticks: [f64; MOTION] = std::array::from_fn(|i| f64::from(raw.ticks[i]));
        self.aligner.align(raw.t_s, &mut ticks);
        let si = |i: usize| {
            // The temperature model's change since the zero was found (or, for a zero never
            // found, its whole offset). The Null's temperature is the board's mean over its
            // window: a board at rest long enough to null is settled, its sensors with it.
            let comp = self.calibration().temperature[i].as_ref().map_or(0.0, |m| {
                m.zero_si(sensor_temps[i], rate_c_s)
                    - self.zero_temp_c[i].map_or(0.0, |t_ref| m.zero_si(t_ref, 0.0))
            });
            (ticks[i] - self.zero_ticks[i]) * self.si_per_tick[i] - comp
        };
        let (accel, gyro) = self.corrected(
            Vector3::new(si(0), si(1), si(2)),
            Vector3::new(si(3), si(4), si(5)),
        );
        SiSample {
            seq: raw.seq,
            t_s: raw.t_s,
            accel_body_m_s2: accel,
            gyro_body_rad_s: gyro,
            mag_body_ut: None,
            temp_c: Some(temp_c),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::consts::STANDARD_GRAVITY_M_S2;

    #[test]
    fn nulled_level_board_reads_one_g_and_no_rate() {
        let board = BoardSpec::seed_board();
        let mut model = SensorModel::new(board.clone());
        // A board whose sensors sit a few ticks off the working point.
        let mean = [
            2051.5,
            2046.0,
            2048.0 + 180.2,
            2100.0,
            1990.0,
            2049.0,
            2048.0,
        ];
        model.adopt_null(&mean, Some(STANDARD_GRAVITY_M_S2));
        let raw = Reading::Ticks(RawSample {
            seq: 0,
            t_s: 0.0,
            ticks: [2052, 2046, 2228, 2100, 1990, 2049, 2048],
        });
        let imu = model.to_si(&raw);
        let tick_ax = board.si_per_tick(Channel::Ax);
        assert!((imu.accel_body_m_s2.x - 0.5 * tick_ax).abs() < 1e-12);
        assert!((imu.accel_body_m_s2.z - (STANDARD_GRAVITY_M_S2 - 0.2 * tick_ax)).abs() < 1e-9);
        assert!(imu.gyro_body_rad_s.norm() < 1e-12);
        assert_eq!(model.temp_ref_c(), Some(25.0));
    }

    #[test]
    fn a_sensor_with_a_thermal_lag_is_compensated_at_its_own_lagging_temperature() {
        use crate::board::calibration::{Calibration, TemperatureModel};
        let mut board = BoardSpec::seed_board();
        let mut cal = Calibration::default();
        // wz: 0.01 rad/s per °C, its sensor 100 s behind the board.
        cal.temperature[5] = Some(TemperatureModel {
            coefficients_si: vec![0.0, 0.01],
            rate_coefficient_si_per_c_s: 0.0,
            lag_s: 100.0,
        });
        board.calibration = cal;
        let wp = board.working_point_ticks() as u16;
        let (t25, t35) = (
            board.si_to_ticks(Channel::Temp, 25.0),
            board.si_to_ticks(Channel::Temp, 35.0),
        );
        let (c25, c35) = (
            board.ticks_to_si(Channel::Temp, f64::from(t25)),
            board.ticks_to_si(Channel::Temp, f64::from(t35)),
        );
        let mut model = SensorModel::new(board.clone());
        let read = |model: &mut SensorModel, t_s: f64, temp: u16| {
            model
                .to_si(&Reading::Ticks(RawSample {
                    seq: 0,
                    t_s,
                    ticks: [wp, wp, wp, wp, wp, wp, temp],
                }))
                .gyro_body_rad_s
                .z
        };
        // Settled at 25 °C, then the board steps to 35 °C: the sensor follows over 100 s.
        read(&mut model, 0.0, t25);
        let mut wz = 0.0;
        for k in 1..=100 {
            wz = read(&mut model, f64::from(k), t35);
        }
        let sensor_c = c35 - (c35 - c25) / std::f64::consts::E;
        let model_zero = 0.01 * (sensor_c - 25.0);
        assert!(
            (wz + model_zero).abs() < 1e-9,
            "{wz} against {}",
            -model_zero
        );
    }

    #[test]
    fn a_calibrated_board_reads_through_its_zeros_correction_and_temperature_model() {
        use crate::board::calibration::{Calibration, TemperatureModel, TriadCalibration};
        use nalgebra::Matrix3;
        let mut board = BoardSpec::seed_board();
        let tick_ax = board.si_per_tick(Channel::Ax);
        let tick_wx = board.si_per_tick(Channel::Wx);
        // Accelerometers: zero 10 ticks up on x, x read 2 % high; gyro x: a zero of 5 ticks
        // at 30 °C and 0.01 rad/s per °C from it.
        let mut accel = TriadCalibration::identity();
        accel.zero_offset_si = Vector3::new(10.0 * tick_ax, 0.0, 0.0);
        accel.correction = Matrix3::from_diagonal(&Vector3::new(1.0 / 1.02, 1.0, 1.0));
        let mut gyro = TriadCalibration::identity();
        gyro.zero_offset_si = Vector3::new(5.0 * tick_wx, 0.0, 0.0);
        gyro.temp_c = Some(30.0);
        let mut cal = Calibration {
            accel: Some(accel),
            gyro: Some(gyro),
            ..Calibration::default()
        };
        cal.temperature[3] = Some(TemperatureModel {
            coefficients_si: vec![0.0, 0.01],
            rate_coefficient_si_per_c_s: 0.0,
            lag_s: 0.0,
        });
        board.calibration = cal;
        let wp = board.working_point_ticks();
        let temp_ticks = |c: f64| board.si_to_ticks(Channel::Temp, c);
        let mut model = SensorModel::new(board.clone());
        let at = |ax_ticks: f64, wx_ticks: f64, temp: u16| {
            Reading::Ticks(RawSample {
                seq: 0,
                t_s: 0.0,
                ticks: [
                    (wp + ax_ticks) as u16,
                    wp as u16,
                    wp as u16,
                    (wp + wx_ticks) as u16,
                    wp as u16,
                    wp as u16,
                    temp,
                ],
            })
        };
        let t30 = temp_ticks(30.0);
        let temp_c = board.ticks_to_si(Channel::Temp, f64::from(t30));
        // 112 ticks on x = the 10-tick zero plus 102 ticks read 2 % high: 100 ticks.
        let imu = model.to_si(&at(112.0, 5.0, t30));
        assert!(
            (imu.accel_body_m_s2.x - 100.0 * tick_ax).abs() < 1e-9,
            "{}",
            imu.accel_body_m_s2.x
        );
        // At the zero's own temperature the gyro reads its zero as nothing; warmer by ΔT it
        // reads the model's 0.01·ΔT less.
        let expected = -0.01 * (temp_c - 30.0);
        assert!(
            (imu.gyro_body_rad_s.x - expected).abs() < 1e-9,
            "{}",
            imu.gyro_body_rad_s.x
        );
        let t40 = temp_ticks(40.0);
        let warm_c = board.ticks_to_si(Channel::Temp, f64::from(t40));
        let imu = model.to_si(&at(112.0, 5.0, t40));
        assert!((imu.gyro_body_rad_s.x + 0.01 * (warm_c - 30.0)).abs() < 1e-9);
        // A level Null through the correction: the nulled board reads +1 g on z and no
        // rate, whatever the correction.
        let g = STANDARD_GRAVITY_M_S2;
        let mean = [
            wp + 40.0,
            wp,
            wp + g / board.si_per_tick(Channel::Az),
            wp + 7.0,
            wp,
            wp,
            f64::from(t40),
        ];
        model.adopt_null(&mean, Some(g));
        let (f, w) = model.corrected_means(&mean);
        assert!((f - Vector3::new(0.0, 0.0, g)).norm() < 1e-9, "{f}");
        assert!(w.norm() < 1e-12, "{w}");
    }

    #[test]
    fn an_si_source_is_nulled_in_si() {
        let mut model = SensorModel::new(BoardSpec::seed_board());
        let at_rest = Reading::Si(SiSample {
            seq: 0,
            t_s: 0.0,
            accel_body_m_s2: Vector3::new(0.1, -0.2, 9.9),
            gyro_body_rad_s: Vector3::new(0.01, 0.0, -0.02),
            mag_body_ut: None,
            temp_c: None,
        });
        let means = model.null_channels(&at_rest);
        model.adopt_null(&means, Some(STANDARD_GRAVITY_M_S2));
        let imu = model.to_si(&at_rest);
        assert!(
            (imu.accel_body_m_s2 - Vector3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2)).norm() < 1e-12
        );
        assert!(imu.gyro_body_rad_s.norm() < 1e-15);
        assert_eq!(imu.temp_c, None);
        assert_eq!(model.temp_ref_c(), None);
        assert!(matches!(model.null_offsets(), NullOffsets::Si { .. }));
    }

    #[test]
    fn a_null_that_is_not_level_leaves_the_accelerometers_alone() {
        // A board tilted by 30° about x, at rest: nulling its accelerometers would take the
        // tilt for offsets; only the gyros are nulled.
        let mut model = SensorModel::new(BoardSpec::seed_board());
        let g = STANDARD_GRAVITY_M_S2;
        let tilted = Vector3::new(0.0, 0.5 * g, 0.866 * g);
        let at_rest = Reading::Si(SiSample {
            seq: 0,
            t_s: 0.0,
            accel_body_m_s2: tilted,
            gyro_body_rad_s: Vector3::new(0.01, 0.0, -0.02),
            mag_body_ut: None,
            temp_c: None,
        });
        let means = model.null_channels(&at_rest);
        model.adopt_null(&means, None);
        let imu = model.to_si(&at_rest);
        assert_eq!(imu.accel_body_m_s2, tilted);
        assert!(imu.gyro_body_rad_s.norm() < 1e-15);
        let (f, w) = model.corrected_means(&means);
        assert_eq!(f, tilted);
        assert!(w.norm() < 1e-15);
    }
}

//! The rest window Initialize aligns on: the records of the Null (or, without one, those
//! before Initialize), with what the filter's start reads from them — each sensor's mean and
//! spread (the plumb line, the field, the noise), the successive differences (the IMU's
//! class, `grade`; whether it was still, `stillness`), and the same forces and field turned
//! by the gyros into one frame, for a window that moved (a log that starts in motion: its
//! plain mean force is the gravity of no single attitude).
//!
//! The statistics stop at the Null's end: the records after it carry the Null's offsets,
//! and a window holding both would read the offsets' step as a motion (and as noise). The
//! turned sums go on to Initialize, which aligns on the last sample's frame.

use crate::nav::stillness::{self, Differences, Spread, Stillness};
use crate::sample::SiSample;
use nalgebra::{UnitQuaternion, Vector3};

/// Longest step between two samples, s, that the window's turn is integrated across (a
/// second: any log's interval is far shorter; a longer one is a gap).
const MAX_STEP_S: f64 = 1.0;

/// Mean sample interval assumed where the window has fewer than two samples, s.
const FALLBACK_INTERVAL_S: f64 = 0.01;

#[derive(Debug, Clone, Copy)]
pub(super) struct RestWindow {
    /// Each sensor's spread and mean over the window, body frame.
    pub accel_m_s2: Spread,
    pub gyro_rad_s: Spread,
    pub mag_ut: Spread,
    /// The successive differences, for the class (`grade`) and the stillness.
    pub accel_steps: Differences,
    pub gyro_steps: Differences,
    mag_steps: Differences,
    /// First and last sensor time of the statistics, s (their mean sample interval).
    pub span_s: Option<(f64, f64)>,
    /// The window's frame turned by the gyros: first-sample body from current body.
    first_from_current: UnitQuaternion<f64>,
    /// The same when the statistics closed (the Null's end), where they did: from then on
    /// they stand as they are until the window starts again.
    first_from_closed: Option<UnitQuaternion<f64>>,
    /// The specific forces and fields summed in the first sample's frame, with their counts.
    force_sum_first_m_s2: Vector3<f64>,
    forces_turned: u64,
    mag_sum_first_ut: Vector3<f64>,
    fields_turned: u64,
    /// The last rate and its time, for the next step's turn.
    previous_rate_rad_s: Option<(Vector3<f64>, f64)>,
}

impl Default for RestWindow {
    fn default() -> Self {
        Self {
            accel_m_s2: Spread::default(),
            gyro_rad_s: Spread::default(),
            mag_ut: Spread::default(),
            accel_steps: Differences::default(),
            gyro_steps: Differences::default(),
            mag_steps: Differences::default(),
            span_s: None,
            first_from_current: UnitQuaternion::identity(),
            first_from_closed: None,
            force_sum_first_m_s2: Vector3::zeros(),
            forces_turned: 0,
            mag_sum_first_ut: Vector3::zeros(),
            fields_turned: 0,
            previous_rate_rad_s: None,
        }
    }
}

impl RestWindow {
    /// No record in the statistics (no Null ran, no record came before Initialize).
    pub fn is_empty(&self) -> bool {
        self.accel_m_s2.n == 0
    }

    /// The Null ended: its statistics are judged as they stand.
    pub fn close_statistics(&mut self) {
        self.first_from_closed = Some(self.first_from_current);
    }

    /// One record (finite; `mag_body_ut` where the source has a usable field). The rates
    /// turn the window's frame as the strapdown would: the trapezoid of an instant's rates,
    /// or an interval's mean rate alone (`rate_is_interval_mean`). A gyro offset of 1 °/s
    /// turns this frame by 1° over a second, which only matters where the window moved by
    /// far more. Across a gap the turn is unknown and left out.
    pub fn add(
        &mut self,
        imu: &SiSample,
        mag_body_ut: Option<&Vector3<f64>>,
        rate_is_interval_mean: bool,
    ) {
        if self.first_from_closed.is_none() {
            let first = self.span_s.map_or(imu.t_s, |(t0, _)| t0);
            self.span_s = Some((first, imu.t_s));
            self.accel_m_s2.add(&imu.accel_body_m_s2);
            self.gyro_rad_s.add(&imu.gyro_body_rad_s);
            self.accel_steps.add(&imu.accel_body_m_s2);
            self.gyro_steps.add(&imu.gyro_body_rad_s);
            if let Some(m) = mag_body_ut {
                self.mag_ut.add(m);
                self.mag_steps.add(m);
            }
        }
        if let Some((w0, t0)) = self.previous_rate_rad_s {
            let dt = imu.t_s - t0;
            if dt > 0.0 && dt < MAX_STEP_S {
                let w1 = imu.gyro_body_rad_s;
                let rate = if rate_is_interval_mean {
                    w1
                } else {
                    0.5 * (w0 + w1)
                };
                self.first_from_current *= UnitQuaternion::from_scaled_axis(rate * dt);
            }
        }
        self.previous_rate_rad_s = Some((imu.gyro_body_rad_s, imu.t_s));
        self.force_sum_first_m_s2 += self.first_from_current * imu.accel_body_m_s2;
        self.forces_turned += 1;
        if let Some(m) = mag_body_ut {
            self.mag_sum_first_ut += self.first_from_current * m;
            self.fields_turned += 1;
        }
    }

    /// Was the window still? `force_known`: the accelerometers read without offsets to
    /// find (a log, a serial IMU), so the mean force's length says something (`stillness`).
    pub fn stillness(&self, force_known: bool) -> Stillness {
        stillness::judge(
            &self.gyro_rad_s,
            &self.gyro_steps,
            Some((&self.mag_ut, &self.mag_steps)),
            force_known.then_some(&self.accel_m_s2.mean),
        )
    }

    /// The statistics' mean sample interval, s.
    pub fn mean_interval_s(&self) -> f64 {
        match self.span_s {
            Some((t0, t1)) if t1 > t0 && self.accel_m_s2.n > 1 => {
                (t1 - t0) / (self.accel_m_s2.n - 1) as f64
            }
            _ => FALLBACK_INTERVAL_S,
        }
    }

    /// The mean specific force with every sample turned into the last one's frame, m/s².
    pub fn turned_force_mean_m_s2(&self) -> Vector3<f64> {
        self.first_from_current.inverse()
            * (self.force_sum_first_m_s2 / self.forces_turned.max(1) as f64)
    }

    /// The mean field with every sample turned into the last one's frame, µT.
    pub fn turned_field_mean_ut(&self) -> Vector3<f64> {
        self.first_from_current.inverse()
            * (self.mag_sum_first_ut / self.fields_turned.max(1) as f64)
    }

    /// The board's turn since the statistics closed (the Null's end), by the gyros: the body
    /// frame then from the current one (the identity where they never closed). The records
    /// after a Null carry its offsets, so this turn is the board's own.
    pub fn closed_from_current(&self) -> UnitQuaternion<f64> {
        self.first_from_closed
            .map_or_else(UnitQuaternion::identity, |c| {
                c.inverse() * self.first_from_current
            })
    }

    /// The time of the last record the window saw (also after its statistics closed), s.
    pub fn last_record_s(&self) -> Option<f64> {
        self.previous_rate_rad_s.map(|(_, t)| t)
    }

    /// How long the turned sums ran, s, at `dt_s` a sample.
    pub fn turned_span_s(&self, dt_s: f64) -> f64 {
        self.forces_turned.max(1) as f64 * dt_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = crate::consts::STANDARD_GRAVITY_M_S2;

    /// A board turning at a constant 30 °/s about x, at 100 Hz: up seen from the body at
    /// sample k, and the record.
    fn turning(k: u64) -> SiSample {
        let rate = 30f64.to_radians();
        let t_s = k as f64 / 100.0;
        let world_from_body = UnitQuaternion::from_scaled_axis(Vector3::x() * (rate * t_s));
        SiSample {
            seq: k,
            t_s,
            accel_body_m_s2: world_from_body.inverse() * Vector3::z() * G,
            gyro_body_rad_s: Vector3::x() * rate,
            mag_body_ut: None,
            temp_c: None,
        }
    }

    #[test]
    fn a_turning_boards_forces_are_averaged_in_its_last_frame() {
        for interval_mean in [false, true] {
            let mut w = RestWindow::default();
            for k in 0..=100 {
                w.add(&turning(k), None, interval_mean);
            }
            // A constant rate: the trapezoid and the interval's mean are the same turn, and
            // every force turned into the last frame is the last one.
            let last = turning(100).accel_body_m_s2;
            assert!((w.turned_force_mean_m_s2() - last).norm() < 1e-9);
            // The plain mean is 15° off it (half the second's 30°) and shorter.
            let plain = w.accel_m_s2.mean;
            assert!(
                (plain.angle(&last).to_degrees() - 15.0).abs() < 0.1,
                "{plain}"
            );
            assert!((w.mean_interval_s() - 0.01).abs() < 1e-12);
        }
    }

    #[test]
    fn a_digital_imus_interval_means_turn_the_window_by_each_sample_alone() {
        // A board at rest, then turning at 30 °/s about x, read by a digital IMU: each sample
        // is the rate averaged over the interval ending at it, so the interval turns by it
        // alone — where the trapezoid puts the step half a sample late (0.15°).
        let rate_at = |k: u64| if k < 50 { 0.0 } else { 30f64.to_radians() };
        let record = |k: u64| {
            let angle: f64 = (1..=k).map(|j| rate_at(j) * 0.01).sum();
            SiSample {
                seq: k,
                t_s: k as f64 / 100.0,
                accel_body_m_s2: UnitQuaternion::from_scaled_axis(Vector3::x() * angle).inverse()
                    * Vector3::z()
                    * G,
                gyro_body_rad_s: Vector3::x() * rate_at(k),
                mag_body_ut: None,
                temp_c: None,
            }
        };
        let last = record(100).accel_body_m_s2;
        for (interval_mean, agrees) in [(true, true), (false, false)] {
            let mut w = RestWindow::default();
            for k in 0..=100 {
                w.add(&record(k), None, interval_mean);
            }
            let off_deg = w.turned_force_mean_m_s2().angle(&last).to_degrees();
            if agrees {
                assert!(off_deg < 1e-6, "{off_deg}°");
            } else {
                assert!(off_deg > 0.05, "{off_deg}°");
            }
        }
    }

    #[test]
    fn after_the_null_the_statistics_stand_and_the_turn_goes_on() {
        let mut w = RestWindow::default();
        for k in 0..50 {
            w.add(&turning(k), None, false);
        }
        w.close_statistics();
        let (n, mean) = (w.gyro_rad_s.n, w.gyro_rad_s.mean);
        for k in 50..=100 {
            w.add(&turning(k), None, false);
        }
        assert_eq!(w.gyro_rad_s.n, n);
        assert_eq!(w.gyro_rad_s.mean, mean);
        assert_eq!(w.span_s, Some((0.0, 0.49)));
        assert!((w.turned_force_mean_m_s2() - turning(100).accel_body_m_s2).norm() < 1e-9);
        assert!((w.turned_span_s(0.01) - 1.01).abs() < 1e-12);
        // The turn since the statistics closed: 51 steps at 30 °/s, the last record's time.
        let since_deg = w.closed_from_current().angle().to_degrees();
        assert!((since_deg - 15.3).abs() < 1e-9, "{since_deg}");
        assert_eq!(w.last_record_s(), Some(1.0));
    }
}

//! A simulated u-blox-like GPS receiver (the seed's board carried one, §4): fixes at 1–4 Hz
//! from the true position plus a metre-level error that wanders slowly (a first-order
//! Gauss–Markov process, as multipath and atmosphere errors do), optional outages during which
//! the receiver reports "no fix", and every epoch written as NMEA GGA and RMC sentences.
//!
//! The simulator's world (the scenario's positions, the truth) is ENU about a fixed geodetic
//! origin, [`SIM_ORIGIN`]; a fix is delivered as what a receiver reports, latitude, longitude
//! and height on the WGS-84 ellipsoid (`geodesy`, exact), and the navigation places it in a
//! world of its own choosing (`nav::frame`).

use crate::geodesy::{Geodetic, geodetic_at};
use crate::nmea::{self, FixFields};
use crate::sample::GpsFix;
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Where the simulator's world origin lies: ETH Zurich's main building (chosen), height above
/// the ellipsoid.
pub const ORIGIN_LAT_DEG: f64 = 47.376_3;
pub const ORIGIN_LON_DEG: f64 = 8.547_7;
pub const ORIGIN_ALT_M: f64 = 470.0;
/// The same, as the origin of the simulator's ENU world (and of its truth).
pub const SIM_ORIGIN: Geodetic = Geodetic {
    lat_deg: ORIGIN_LAT_DEG,
    lon_deg: ORIGIN_LON_DEG,
    alt_m: ORIGIN_ALT_M,
};
/// Correlation time of the position error, s (chosen; typical of a stand-alone receiver's
/// atmosphere and multipath errors). A scenario may set another (`correlation_s`, 0: white).
pub const DEFAULT_CORRELATION_S: f64 = 30.0;
/// Velocity error, 1 σ per horizontal axis, m/s: a receiver's Doppler velocity (u-blox
/// datasheets: 0.1 m/s), white from fix to fix.
pub const VELOCITY_NOISE_M_S: f64 = 0.1;
/// Acquisition starts at this UTC time of day, s (chosen: 12:00).
const START_UTC_S: f64 = 12.0 * 3600.0;

/// The receiver's settings (from a scenario's `[gps]` table).
#[derive(Debug, Clone, PartialEq)]
pub struct GpsSettings {
    pub rate_hz: f64,
    /// Horizontal error, 1 σ per axis, m (vertical is 1.5× that, as usual for GPS).
    pub noise_m: f64,
    /// Time intervals without a fix, s since the start.
    pub outages_s: Vec<(f64, f64)>,
    /// Correlation time of the position error, s (0: white).
    pub correlation_s: f64,
    /// Single-fix jumps: (time, offset), s and m.
    pub glitches: Vec<(f64, Vector3<f64>)>,
}

/// Latitude, longitude and height of a position in the simulator's world.
pub fn world_to_geodetic(p: &Vector3<f64>) -> Geodetic {
    geodetic_at(&SIM_ORIGIN, p)
}

/// The receiver's state.
pub struct GpsReceiver {
    settings: GpsSettings,
    error_m: Vector3<f64>,
    next_epoch: u64,
}

impl GpsReceiver {
    pub fn new(settings: GpsSettings) -> Self {
        Self {
            settings,
            error_m: Vector3::zeros(),
            next_epoch: 0,
        }
    }

    /// Time of the next epoch.
    pub fn next_time_s(&self) -> f64 {
        self.next_epoch as f64 / self.settings.rate_hz
    }

    fn in_outage(&self, t_s: f64) -> bool {
        self.settings
            .outages_s
            .iter()
            .any(|&(a, b)| t_s >= a && t_s < b)
    }

    /// The epoch at `next_time_s()` for the true position and velocity there.
    pub fn epoch<R: Rng>(
        &mut self,
        true_position_m: &Vector3<f64>,
        true_velocity_m_s: &Vector3<f64>,
        rng: &mut R,
    ) -> GpsFix {
        let t_s = self.next_time_s();
        self.next_epoch += 1;
        // Gauss–Markov error with a stationary σ of noise_m (horizontal), 1.5 noise_m (vertical).
        let a = if self.settings.correlation_s > 0.0 {
            (-1.0 / (self.settings.rate_hz * self.settings.correlation_s)).exp()
        } else {
            0.0
        };
        let sigma = Vector3::new(1.0, 1.0, 1.5) * self.settings.noise_m;
        let mut n =
            || -> f64 { <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng) };
        let drive = Vector3::new(n(), n(), n()).component_mul(&sigma) * (1.0 - a * a).sqrt();
        self.error_m = if t_s == 0.0 {
            Vector3::new(n(), n(), n()).component_mul(&sigma)
        } else {
            self.error_m * a + drive
        };
        let valid = !self.in_outage(t_s);
        let half_epoch_s = 0.5 / self.settings.rate_hz;
        let glitch: Vector3<f64> = self
            .settings
            .glitches
            .iter()
            .filter(|(t, _)| (t - t_s).abs() < half_epoch_s)
            .map(|(_, d)| d)
            .sum();
        let measured = world_to_geodetic(&(true_position_m + self.error_m + glitch));
        let velocity =
            true_velocity_m_s.xy() + nalgebra::Vector2::new(n(), n()) * VELOCITY_NOISE_M_S;
        let fields = FixFields {
            utc_s: START_UTC_S + t_s,
            position: valid.then_some((measured.lat_deg, measured.lon_deg, measured.alt_m)),
            satellites: if valid { 8 } else { 0 },
            hdop: if valid {
                (self.settings.noise_m / 2.5).max(0.5)
            } else {
                99.9
            },
            speed_m_s: velocity.norm(),
            course_deg: velocity.x.atan2(velocity.y).to_degrees(),
        };
        let mut nmea = vec![nmea::gga(&fields), nmea::rmc(&fields)];
        // The receiver's own error estimate, as a u-blox sends it when GST is enabled.
        if valid {
            nmea.push(nmea::gst(&fields, &sigma));
        }
        // The position itself, not its NMEA rounding (GGA's 1e-5 minute is 2 cm).
        GpsFix {
            t_s,
            position: valid.then_some(measured),
            accuracy_m: self.settings.noise_m,
            satellites: fields.satellites,
            nmea,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::enu_about;
    use rand::SeedableRng;

    #[test]
    fn errors_have_the_configured_size_and_outages_have_no_fix() {
        let mut rx = GpsReceiver::new(GpsSettings {
            rate_hz: 4.0,
            noise_m: 2.5,
            outages_s: vec![(100.0, 110.0)],
            correlation_s: DEFAULT_CORRELATION_S,
            glitches: vec![(200.0, Vector3::new(100.0, 0.0, 0.0))],
        });
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let (mut sum2, mut n, mut lost) = (0.0, 0, 0);
        for _ in 0..(4 * 3600) {
            let fix = rx.epoch(&Vector3::zeros(), &Vector3::zeros(), &mut rng);
            match fix.position.map(|g| enu_about(&SIM_ORIGIN, &g)) {
                // The glitch: one fix 100 m east of the wandering error.
                Some(p) if fix.t_s == 200.0 => assert!(p.x > 90.0, "{p}"),
                Some(p) => {
                    sum2 += p.x * p.x + p.y * p.y;
                    n += 1;
                }
                None => {
                    assert!((100.0..110.0).contains(&fix.t_s));
                    assert!(fix.nmea[0].contains(",0,00,"));
                    lost += 1;
                }
            }
        }
        assert_eq!(lost, 40);
        let rms_per_axis = (sum2 / (2 * n) as f64).sqrt();
        assert!((rms_per_axis / 2.5 - 1.0).abs() < 0.2, "{rms_per_axis}");
    }

    #[test]
    fn the_origin_and_a_kilometre_north() {
        let o = world_to_geodetic(&Vector3::zeros());
        assert!(
            (o.lat_deg - ORIGIN_LAT_DEG).abs() < 1e-12
                && (o.lon_deg - ORIGIN_LON_DEG).abs() < 1e-12
        );
        assert!((o.alt_m - ORIGIN_ALT_M).abs() < 1e-6);
        let lat = world_to_geodetic(&Vector3::new(0.0, 1000.0, 0.0)).lat_deg;
        // The WGS-84 meridian at 47.4°: 111.18 km per degree.
        assert!(((lat - ORIGIN_LAT_DEG) * 111_180.0 - 1000.0).abs() < 1.0);
    }

    #[test]
    fn white_errors_are_independent_from_fix_to_fix() {
        let mut rx = GpsReceiver::new(GpsSettings {
            rate_hz: 1.0,
            noise_m: 3.0,
            outages_s: vec![],
            correlation_s: 0.0,
            glitches: vec![],
        });
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        let xs: Vec<f64> = (0..4000)
            .map(|_| {
                let fix = rx.epoch(&Vector3::zeros(), &Vector3::zeros(), &mut rng);
                enu_about(&SIM_ORIGIN, &fix.position.unwrap()).x
            })
            .collect();
        let var = xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        let lag1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (xs.len() - 1) as f64;
        assert!((var.sqrt() / 3.0 - 1.0).abs() < 0.05, "{}", var.sqrt());
        // 4000 samples: the lag-1 correlation of independent errors is within ±0.05 (3σ).
        assert!((lag1 / var).abs() < 0.05, "{}", lag1 / var);
    }
}

//! What flows between the threads: records as the source delivered them (DAQ ticks from the
//! seed's board, or SI values from an imported log or a serial IMU), the simulation's truth
//! beside them, operator commands, GPS epochs and the source's own notes.

use crate::board::CHANNEL_COUNT;
use crate::output::EventLevel;
use nalgebra::{UnitQuaternion, Vector3};

/// One DAQ record: the seven channels in ticks, stamped with the sensor clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawSample {
    /// Record number since the start of acquisition (gaps reveal dropped records).
    pub seq: u64,
    /// Sensor time, seconds since the start of acquisition.
    pub t_s: f64,
    /// (ax, ay, az, wx, wy, wz, T) in ticks.
    pub ticks: [u16; CHANNEL_COUNT],
}

/// One record in physical units in the body frame (x right, y forward, z up): what a source
/// without DAQ ticks delivers (an imported log, a serial IMU; the tick channels are absent from
/// their recordings), and what the navigation makes of any record once it is compensated and
/// nulled (`NavState::imu`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiSample {
    pub seq: u64,
    /// Sensor time, s since the start of acquisition.
    pub t_s: f64,
    /// Specific force (what an accelerometer reads: +g on z for a level board at rest), m/s².
    pub accel_body_m_s2: Vector3<f64>,
    pub gyro_body_rad_s: Vector3<f64>,
    /// Magnetic field, µT, if the source has a magnetometer.
    pub mag_body_ut: Option<Vector3<f64>>,
    /// Sensor temperature, °C, if the source has one.
    pub temp_c: Option<f64>,
}

/// What a sample carries: DAQ ticks (the seed's board, simulated or recorded) or SI values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    Ticks(RawSample),
    Si(SiSample),
}

impl Reading {
    pub fn t_s(&self) -> f64 {
        match self {
            Reading::Ticks(r) => r.t_s,
            Reading::Si(s) => s.t_s,
        }
    }

    pub fn seq(&self) -> u64 {
        match self {
            Reading::Ticks(r) => r.seq,
            Reading::Si(s) => s.seq,
        }
    }

    /// The DAQ ticks, for sources that have them.
    pub fn ticks(&self) -> Option<&RawSample> {
        match self {
            Reading::Ticks(r) => Some(r),
            Reading::Si(_) => None,
        }
    }
}

/// The true state of the board at a sample, known only to a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub world_from_body: UnitQuaternion<f64>,
    pub position_world_m: Vector3<f64>,
    pub velocity_world_m_s: Vector3<f64>,
    /// Board temperature, °C.
    pub temp_c: f64,
    /// The sensors' true biases at this sample, where the simulator knows them (not stored
    /// in raw recordings: a replay has `None`).
    pub sensor_bias: Option<SensorBias>,
}

/// The true bias of each sensor (zero offset, temperature drift and wander), in SI along the
/// body axes, before any Null: what a Null would measure, and what is left of it after one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorBias {
    pub accel_m_s2: Vector3<f64>,
    pub gyro_rad_s: Vector3<f64>,
}

/// The Cockpit's buttons (seed §5.3.1), from a key press or a scenario's schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Start averaging the sensor outputs to find their null offsets.
    NullStart,
    /// Stop averaging and adopt the offsets.
    NullStop,
    /// Reset attitude, velocity, position and the feedback state.
    Initialize,
    /// Switch gravity levelling on or off.
    Feedback(bool),
    /// Toggle gravity levelling (the `f` key).
    FeedbackToggle,
    /// Toggle nulling (the `n` key).
    NullToggle,
}

/// One GPS epoch as a receiver reports it: the NMEA sentences it sent and what they say.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsFix {
    /// Sensor time the fix refers to, s.
    pub t_s: f64,
    /// Position in the world frame (ENU about the start point), m; `None` without a fix.
    pub position_world_m: Option<Vector3<f64>>,
    /// Horizontal accuracy the receiver claims (1 σ), m.
    pub accuracy_m: f64,
    pub satellites: u32,
    /// The sentences as received (GGA, RMC), checksums included.
    pub nmea: Vec<String>,
    /// Latitude, longitude and height of a fix that came without NMEA (an imported log's
    /// columns or GPS file); see [`GpsFix::geodetic_position`].
    pub geodetic: Option<crate::geodesy::Geodetic>,
}

impl GpsFix {
    /// Where the fix is on the WGS-84 ellipsoid: the source's own latitude and longitude, else
    /// its GGA sentence's (height above the ellipsoid: GGA's altitude plus its geoid
    /// separation); None without a position.
    pub fn geodetic_position(&self) -> Option<crate::geodesy::Geodetic> {
        self.position_world_m?;
        if let Some(g) = self.geodetic {
            return Some(g);
        }
        self.nmea
            .iter()
            .find_map(|line| match crate::nmea::parse::parse_sentence(line) {
                Ok(crate::nmea::parse::NmeaSentence::Gga(gga)) => gga.geodetic(),
                _ => None,
            })
    }
}

/// Anything an acquisition thread delivers, in sensor-time order.
// The sample is the variant of almost every item: boxing it would allocate per record.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum SourceItem {
    Sample {
        reading: Reading,
        truth: Option<Truth>,
    },
    /// A scheduled command, effective before the next sample.
    Command { t_s: f64, command: Command },
    /// A GPS epoch (boxed: it is rare and larger than a record).
    Gps(Box<GpsFix>),
    /// Something the source wants in the recording's event log: a skipped line (with file
    /// and line), a time jump, a damaged block, a device message.
    Note {
        t_s: f64,
        level: EventLevel,
        text: String,
    },
}

/// Which raw channels a source has (the layout shows only the tabs that have data).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawChannels {
    pub ticks: bool,
    pub temperature: bool,
    pub magnetometer: bool,
}

impl RawChannels {
    /// The seed's board: seven DAQ channels, temperature among them, no magnetometer.
    pub const SEED_BOARD: Self = Self {
        ticks: true,
        temperature: true,
        magnetometer: false,
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::Geodetic;

    #[test]
    fn a_fix_is_placed_on_the_ellipsoid_by_its_own_position_or_its_gga() {
        let gga = crate::nmea::sentence(
            "GPGGA,120000.00,4723.0000,N,00832.0000,E,1,08,0.9,400.0,M,48.0,M,,",
        );
        let mut fix = GpsFix {
            t_s: 1.0,
            position_world_m: Some(Vector3::zeros()),
            accuracy_m: 2.0,
            satellites: 8,
            nmea: vec![gga],
            geodetic: None,
        };
        let g = fix.geodetic_position().unwrap();
        assert!((g.lat_deg - (47.0 + 23.0 / 60.0)).abs() < 1e-9);
        assert!(
            (g.alt_m - 448.0).abs() < 1e-9,
            "GGA altitude plus geoid separation"
        );
        let own = Geodetic {
            lat_deg: 10.0,
            lon_deg: 20.0,
            alt_m: 5.0,
        };
        fix.geodetic = Some(own);
        assert_eq!(fix.geodetic_position(), Some(own));
        // Without a position there is nowhere to put it.
        fix.position_world_m = None;
        assert_eq!(fix.geodetic_position(), None);
    }
}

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
///
/// Its world is the simulator's: ENU about the simulator's fixed geodetic origin
/// ([`crate::source::sim::gps::SIM_ORIGIN`]), in every simulated run and its recordings. The
/// navigation's world is ENU about the origin the navigation chose; wherever truth is compared
/// with an estimate or drawn beside one it is first put there (`nav::frame::TruthInWorld`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub world_from_body: UnitQuaternion<f64>,
    /// ENU about the simulator's origin, m.
    pub position_world_m: Vector3<f64>,
    pub velocity_world_m_s: Vector3<f64>,
    /// Board temperature, °C.
    pub temp_c: f64,
    /// The sensors' true biases at this sample, where the simulator knows them (not stored
    /// in raw recordings: a replay has `None`).
    pub sensor_bias: Option<SensorBias>,
}

impl Truth {
    /// The same state in another ENU frame: position moved, velocity and attitude turned.
    pub fn in_frame(&self, change: &crate::geodesy::EnuChange) -> Truth {
        Truth {
            world_from_body: change.turn * self.world_from_body,
            position_world_m: change.point(&self.position_world_m),
            velocity_world_m_s: change.vector(&self.velocity_world_m_s),
            ..*self
        }
    }
}

/// The true bias of each sensor (zero offset, temperature drift and wander), in SI along the
/// body axes, before any Null: what a Null would measure, and what is left of it after one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorBias {
    pub accel_m_s2: Vector3<f64>,
    pub gyro_rad_s: Vector3<f64>,
    /// The gyros' true scale and cross-axis error E, as the filter's states define it (they
    /// read (I + E)·ω): row i is gyro i's sensitive axis times its sensitivity, less its
    /// nominal axis. The nonlinearity is not in it.
    pub gyro_scale_error: nalgebra::Matrix3<f64>,
    /// The accelerometers' true scale and cross-axis error A, the same way (they read
    /// (I + A)·f).
    pub accel_scale_error: nalgebra::Matrix3<f64>,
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
///
/// A source delivers where the receiver is on the Earth, never a local position: the
/// navigation chooses one local frame for every fix and places them in it
/// (`nav::frame::LocalFrame`), so the simulator, a serial receiver, a log's columns, a
/// separate GPS file and a recording all put a fix at the same spot of the same world.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsFix {
    /// Sensor time the fix refers to, s.
    pub t_s: f64,
    /// Latitude, longitude and height above the WGS-84 ellipsoid of the antenna; `None`
    /// without a fix.
    pub position: Option<crate::geodesy::Geodetic>,
    /// Horizontal accuracy the receiver claims (1 σ), m.
    pub accuracy_m: f64,
    pub satellites: u32,
    /// The sentences as received (GGA, RMC), checksums included.
    pub nmea: Vec<String>,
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

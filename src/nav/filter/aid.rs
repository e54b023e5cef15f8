//! Aid-source records: what each aiding measurement of the filter saw and what the filter
//! made of it (observation, innovation, its variance, the χ² test ratio, accepted or why
//! not). One record per aid source and filter epoch; the visualiser logs them and the tests
//! read them (DESIGN.md: "every aiding measurement produces an innovation record").

/// The filter's aid sources.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AidKind {
    /// The accelerometers' specific force as the plumb line (tilt and accelerometer bias).
    Gravity,
    /// The magnetometer's horizontal field as north (heading).
    MagHeading,
    /// Zero velocity while the rest detector finds the board still.
    ZeroVelocity,
    /// Zero angular rate while still: the gyros then read their bias.
    ZeroRate,
    /// A GPS fix's position (at the antenna, through the lever arm).
    GpsPosition,
    /// A GPS fix's horizontal velocity (speed and course over ground).
    GpsVelocity,
    /// A wheeled vehicle's non-holonomic constraint: no sideways, no vertical velocity in the
    /// body frame (optional, `--nhc on`).
    NonHolonomic,
}

/// Number of aid sources.
pub const AID_KINDS: usize = 7;

impl AidKind {
    pub const ALL: [AidKind; AID_KINDS] = [
        AidKind::Gravity,
        AidKind::MagHeading,
        AidKind::ZeroVelocity,
        AidKind::ZeroRate,
        AidKind::GpsPosition,
        AidKind::GpsVelocity,
        AidKind::NonHolonomic,
    ];

    /// Measured once per GPS fix (not per filter epoch): its record stays until the next fix.
    pub fn per_fix(self) -> bool {
        matches!(self, AidKind::GpsPosition | AidKind::GpsVelocity)
    }

    /// Name in entity paths and the export.
    pub fn name(self) -> &'static str {
        match self {
            AidKind::Gravity => "gravity",
            AidKind::MagHeading => "mag_heading",
            AidKind::ZeroVelocity => "zero_velocity",
            AidKind::ZeroRate => "zero_rate",
            AidKind::GpsPosition => "gps_position",
            AidKind::GpsVelocity => "gps_velocity",
            AidKind::NonHolonomic => "non_holonomic",
        }
    }

    /// Index into per-kind arrays.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// What became of a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AidStatus {
    /// Not measured this epoch (no magnetometer, the board not at rest, …).
    #[default]
    Idle,
    Accepted,
    /// The board accelerates: the specific force is not the plumb line.
    RejectedAcceleration,
    /// The magnetic field differs from the reference in norm or dip.
    RejectedDisturbance,
    /// The state was re-established from the measurement, not updated (a velocity lost in
    /// a long unaided stretch, set to zero at the next rest).
    Reset,
    /// The innovation failed the χ² gate.
    RejectedGate,
    /// A sensor read at its range (saturated) or stopped changing (stuck) in this epoch.
    RejectedSensorFault,
    /// The GPS fix was refused before any test: see [`crate::nav::gps::GpsRefusal`].
    RejectedFix,
    /// The board moves by the GPS (or by the GPS-aided velocity, in an outage) though the
    /// rest detector finds it still, or the specific force is not the plumb line while it
    /// moves: a car at constant speed on a smooth road feels neither acceleration nor
    /// rotation, and its accelerations are carried by the GPS velocity.
    RejectedMoving,
    /// The rest detector finds the board still, but the mean rate over its hold time says it
    /// turns slowly (`rest::TurnWindow`): no zero-rate update.
    RejectedTurning,
}

impl AidStatus {
    pub fn is_rejected(self) -> bool {
        !matches!(
            self,
            AidStatus::Idle | AidStatus::Accepted | AidStatus::Reset
        )
    }

    /// Timeline value: 1 accepted, 0 rejected, NaN idle (a gap in the plot).
    pub fn as_plot_value(self) -> f64 {
        match self {
            AidStatus::Idle => f64::NAN,
            AidStatus::Accepted | AidStatus::Reset => 1.0,
            _ => 0.0,
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            AidStatus::Idle => "idle",
            AidStatus::Accepted => "accepted",
            AidStatus::Reset => "reset",
            AidStatus::RejectedAcceleration => "rejected: accelerating",
            AidStatus::RejectedDisturbance => "rejected: magnetic disturbance",
            AidStatus::RejectedGate => "rejected: innovation gate",
            AidStatus::RejectedSensorFault => "rejected: sensor saturated or stuck",
            AidStatus::RejectedFix => "rejected: implausible fix",
            AidStatus::RejectedMoving => "rejected: the GPS says the board moves",
            AidStatus::RejectedTurning => "rejected: turning slowly (mean rate)",
        }
    }
}

/// One aiding measurement (up to three components; unused ones are NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AidRecord {
    pub kind: AidKind,
    /// Sensor time of the epoch, s.
    pub t_s: f64,
    pub observation: [f64; 3],
    pub innovation: [f64; 3],
    /// Innovation variance (the diagonal of S = HPHᵀ + R).
    pub variance: [f64; 3],
    /// Normalised innovation squared yᵀS⁻¹y.
    pub test_ratio: f64,
    pub status: AidStatus,
}

impl AidRecord {
    pub fn idle(kind: AidKind, t_s: f64) -> Self {
        Self {
            kind,
            t_s,
            observation: [f64::NAN; 3],
            innovation: [f64::NAN; 3],
            variance: [f64::NAN; 3],
            test_ratio: f64::NAN,
            status: AidStatus::Idle,
        }
    }
}

/// χ² quantiles at 99.9 % for 1, 2 and 3 degrees of freedom: the innovation gate. A filter
/// whose covariance tells the truth rejects one good measurement in a thousand; a gross error
/// (a knock, a magnet) lies far beyond.
pub const CHI2_GATE_999: [f64; 3] = [10.83, 13.82, 16.27];

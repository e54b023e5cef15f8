//! What the navigation thread hands to the visualiser: solved records (the reading, the
//! navigation state and, for a simulation, the truth) and events for the log.

use crate::nav::{NavEvent, NavState};
use crate::sample::{GpsFix, Reading, Truth};

/// One record after navigation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavRecord {
    pub reading: Reading,
    pub state: NavState,
    pub truth: Option<Truth>,
}

/// How loud an event is in the log. Recordings store it: the lowercase name in the ASCII form,
/// the discriminant in the binary one (`recording::names`; neither may change).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::FromRepr,
    strum::VariantArray,
)]
#[strum(serialize_all = "lowercase")]
#[repr(u8)]
pub enum EventLevel {
    Info = 0,
    Warn = 1,
    Error = 2,
}

impl EventLevel {
    /// What a terminal line of this level starts with after the program's name.
    pub fn prefix(self) -> &'static str {
        match self {
            EventLevel::Info => "",
            EventLevel::Warn => "warning: ",
            EventLevel::Error => "error: ",
        }
    }
}

/// A message from the navigation thread to the visualiser.
#[derive(Debug, Clone, PartialEq)]
pub enum NavMsg {
    /// Records in sensor-time order (batched to keep channel traffic low).
    Records(Vec<NavRecord>),
    /// Something the navigation did, at a sensor time (structured: the viewer words it).
    Nav { t_s: f64, event: NavEvent },
    /// A note from the source itself (skipped input, a device message): logged as an event
    /// and shown to the user.
    SourceNote {
        t_s: f64,
        level: EventLevel,
        text: String,
    },
    /// Records lost so far because the navigation could not keep up with a live source.
    Dropped { t_s: f64, total: u64 },
    /// A GPS epoch, where the navigation placed it in its world (None: no usable position),
    /// and the world's origin then (the first fix places it).
    Gps {
        fix: Box<GpsFix>,
        position_world_m: Option<nalgebra::Vector3<f64>>,
        origin: Option<crate::geodesy::Geodetic>,
    },
}

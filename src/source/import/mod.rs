//! Import of other people's IMU logs (CSV or whitespace-separated text) without converting
//! them first: a column mapping or a preset says which column holds what, in which unit and
//! axis frame; each log becomes a [`Source`](crate::source::Source) of `Reading::Si` samples in
//! our body frame (x right, y forward, z up; m/s² specific force, rad/s, µT, °C), GPS fixes
//! where it has positions, and notes for every line it could not use.
//!
//! - [`mapping`]: the column mapping and its one-string syntax; [`frame`]: the axis rotation;
//!   [`units`]: unit factors; [`presets`]: x-io, EuRoC, gnss-ins-sim; [`spec`]: preset or
//!   mapping as given on the command line.
//! - [`tokenize`] and [`reader`]: one line of text to one sample (shared with the live serial
//!   source); [`timeline`]: time checks and statistics (shared too).
//! - [`lines`], [`gnss_ins_sim`] and [`file_source`]: the log on disk as a source.

use crate::output::EventLevel;

pub mod file_source;
pub mod frame;
pub mod gnss_ins_sim;
pub mod gps_file;
pub mod lines;
pub mod mapping;
pub mod presets;
pub mod reader;
pub mod skip;
pub mod spec;
pub mod timeline;
pub mod tokenize;
pub mod units;

pub use file_source::{ImportSource, ImportSummary};
pub use mapping::{ColumnMap, ColumnRef, MappingError};
pub use presets::{PRESETS, PresetName, detect_preset, preset};
pub use reader::{ColumnGroup, Geodetic, ImuValues, LineDecoder, LineOutcome};
pub use skip::SkipKind;
pub use spec::{ImportSpec, Layout};
pub use timeline::{
    Checked, Finished, HeldFate, HoldingTimeline, Settled, TimeEvent, TimeSkip, TimeVerdict,
    Timeline, TimelineStats, estimate_period_s,
};

#[cfg(test)]
mod proptests;

//! Acquisition: everything that delivers sensor records implements [`Source`].
//!
//! The pipeline runs a source on its own thread and asks it for items until it returns
//! `Ok(None)` (end of data) or an error. Its [`Delivery`] decides what happens when the
//! navigation falls behind: simulated and file sources are waited for (nothing is lost and a
//! run is reproducible), live sources are never held up (a record that finds the queue full
//! is dropped, counted and reported).

pub mod common;
pub mod import;
pub mod schedule;
pub mod serial;
pub mod sim;

use crate::sample::RawChannels;
use crate::sample::SourceItem;

/// The [`Source`] methods that a wrapper (a schedule, a filter, the recording tee) answers
/// exactly as the source it wraps: `forward_source_info!(inner)` inside its `impl Source`.
/// `describe` and `next_item` stay the wrapper's own.
macro_rules! forward_source_info {
    ($($inner:tt)+) => {
        fn delivery(&self) -> $crate::source::Delivery {
            self.$($inner)+.delivery()
        }
        fn rate_hz(&self) -> f64 {
            self.$($inner)+.rate_hz()
        }
        fn expected_samples(&self) -> Option<u64> {
            self.$($inner)+.expected_samples()
        }
        fn raw_channels(&self) -> $crate::sample::RawChannels {
            self.$($inner)+.raw_channels()
        }
        fn has_truth(&self) -> bool {
            self.$($inner)+.has_truth()
        }
        fn site(&self) -> $crate::source::Site {
            self.$($inner)+.site()
        }
        fn watch_stop(&mut self, stop: &$crate::pipeline::Shutdown) {
            self.$($inner)+.watch_stop(stop)
        }
        fn stopped(&mut self) -> Vec<$crate::sample::SourceItem> {
            self.$($inner)+.stopped()
        }
    };
}
pub(crate) use forward_source_info;

/// How a source's items must be delivered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Block the producer when the consumer is behind: lossless and deterministic.
    Lossless,
    /// Never block the producer (a device keeps talking): drop and count when full.
    Live,
}

/// Where a source's board is on the Earth, as the source knows before any GPS fix.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum Site {
    /// It does not say (a log, a device): the first fix tells, if there is one.
    #[default]
    Unknown,
    /// Here (the simulator's site, whose rotation its gyros read).
    At(crate::geodesy::Geodetic),
    /// On an Earth that does not turn (the simulator with `--earth-rotation off`).
    NonRotating,
}

/// A producer of sensor records and scheduled commands, in sensor-time order.
pub trait Source: Send {
    /// A one-line description for the log and the recording.
    fn describe(&self) -> String;
    fn delivery(&self) -> Delivery;
    /// Nominal sample rate, Hz.
    fn rate_hz(&self) -> f64;
    /// Expected number of samples, if known (for progress and sizing).
    fn expected_samples(&self) -> Option<u64>;
    /// Which raw channels the records carry (the seed's board by default).
    fn raw_channels(&self) -> RawChannels {
        RawChannels::SEED_BOARD
    }
    /// Whether samples come with the truth (a simulation).
    fn has_truth(&self) -> bool {
        false
    }
    /// Where on the Earth the board is, as the source knows before any fix (the simulator:
    /// its site), for the navigation's Earth rotation (`nav::earth`).
    fn site(&self) -> Site {
        Site::Unknown
    }
    /// The next item; `Ok(None)` at the end of the data.
    fn next_item(&mut self) -> anyhow::Result<Option<SourceItem>>;
    /// The run's stop flag, for a source that can wait long for data (a silent device): it
    /// ends such a wait at once when the user stops (Ctrl-C, q), with `Ok(None)`.
    fn watch_stop(&mut self, _stop: &crate::pipeline::Shutdown) {}
    /// The run was stopped before the data ended: the closing notes the source gives at its
    /// end (counts, timing), so that a stopped run reports as much as a finished one.
    fn stopped(&mut self) -> Vec<SourceItem> {
        Vec::new()
    }
}

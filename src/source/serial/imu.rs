//! The serial source's logic, without threads or ports: reader events (lines stamped with
//! their arrival) in, [`SourceItem`]s out. Testable line by line.
//!
//! - A line starting with `$` is NMEA (on either port) and goes to the GPS epoch builder;
//!   any other line of the IMU port goes to the layout's decoder.
//! - Timestamps: from the device's time column when the layout has one (the first sample
//!   decides), through the same [`Timeline`] checks as a file import (re-based to start at 0;
//!   repeats and steps back skipped; jumps noted; a reset or counter wrap confirmed by a few
//!   rising samples and bridged); else from the arrival
//!   time (seconds since the first sample's arrival). NMEA lines carry no device time: with
//!   device time a sentence gets the time of the sample that arrived just before it (at most
//!   one sample period early, and never after a sample that follows it, which mapping its
//!   arrival through the clocks' offset could not promise under USB latency jitter); with
//!   arrival time, its own arrival.
//! - Nothing is dropped silently: skipped lines, discarded bytes, rejected NMEA, time steps
//!   back are counted and noted (the first [`NOTES_PER_KIND`](crate::source::common::NOTES_PER_KIND) of each kind one by one, then a
//!   summary every [`SUMMARY_EVERY_S`] of sensor time and at the end).
//! - Samples come out in strictly increasing sensor time, notes with the latest sample's time.
//!   A GPS fix keeps the time of its epoch's first sentence, the closest to the measurement,
//!   and is delivered when the epoch is complete: so it can be older than the samples just
//!   before it, by the time the epoch's sentences take to arrive (GGA + RMC: ~2 ms at
//!   115 200 baud, ~150 ms at 9600), and the first fix by the quiet time that closes it (see
//!   [`super::gps`]). Putting it at the latest sample's time instead would keep the order
//!   but shift every fix by that much (2.4 m at 20 m/s).

use super::clock::{IntervalStats, OffsetTracker};
use super::decode::{DecodeLine, ImuValues, LineOutcome};
use super::gps::{ColumnFixes, GpsCounts, NmeaFixBuilder};
use super::lines::Discard;
use super::reader::{PortRole, ReaderEvent};
use crate::output::EventLevel;
use crate::sample::{GpsFix, Reading, SourceItem};
use crate::source::common::{NoteBudget, Offer, shorten};
use crate::source::import::{HeldFate, HoldingTimeline, TimeEvent, TimeSkip, estimate_period_s};
use std::collections::VecDeque;

/// Sensor time between two summaries of suppressed notes, s.
pub const SUMMARY_EVERY_S: f64 = 10.0;
/// Inter-arrival deviations beyond this fraction of the period mean bursty delivery.
const BURSTY_FRACTION: f64 = 0.5;
/// Device times of the first lines kept for measuring the rate (its median reads the first
/// 50 intervals; the rest leaves room for lines that are not samples).
const RATE_SAMPLE_TIMES: usize = 101;
/// Device and arrival rates that differ by more than this fraction suggest a wrong unit of
/// the time column.
const RATE_MISMATCH_FRACTION: f64 = 0.2;

/// Where the samples' times come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeSource {
    /// The layout's time column (the device's clock).
    Device,
    /// The host's monotonic clock when each line arrived.
    Arrival,
}

/// Timing of the samples so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimingStats {
    /// `None` before the first sample.
    pub time_source: Option<TimeSource>,
    /// The rate the source reports (given or measured at start), Hz.
    pub nominal_rate_hz: Option<f64>,
    /// Samples per second over the whole run, on the samples' own timeline, Hz.
    pub measured_rate_hz: Option<f64>,
    /// Mean interval between sample arrivals, s.
    pub arrival_interval_mean_s: Option<f64>,
    /// Standard deviation of the interval between arrivals (the jitter), s.
    pub arrival_interval_std_s: Option<f64>,
    /// Largest deviation of an arrival interval from the nominal period, s.
    pub arrival_interval_max_dev_s: Option<f64>,
    /// With device time: how much faster the host clock runs than the device's, ppm.
    pub clock_drift_ppm: Option<f64>,
}

/// Everything the source counted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SerialStats {
    /// Complete lines from the IMU port (NMEA included) and from the GPS port.
    pub imu_port_lines: u64,
    pub gps_port_lines: u64,
    pub samples: u64,
    pub headers: u64,
    /// Lines the decoder refused, plus lines thrown away as overlong, not UTF-8, unfinished
    /// or without the time value.
    pub skipped: u64,
    /// Partial first lines discarded (one per port at most).
    pub partial_first: u64,
    /// Samples refused because their device time was before the last kept sample's
    /// (repeats are counted apart).
    pub time_backwards: u64,
    /// Samples refused because their device time repeated the previous one.
    pub time_repeated: u64,
    /// Device time resets or counter wraps (bridged).
    pub time_resets: u64,
    /// Forward jumps of the device time (lines lost, or the device paused).
    pub time_jumps: u64,
    /// Device times far ahead that the next line did not follow (skipped).
    pub time_out_of_line: u64,
    /// Lines lost because the consumer fell too far behind (filled in by the source).
    pub dropped_lines: u64,
    pub gps: GpsCounts,
    /// Fixes from a line's position columns.
    pub column_fixes: u64,
    pub timing: TimingStats,
}

/// Notes of one kind (the shared [`NoteBudget`]), worded for a live source: the last one given
/// one by one says that the rest are summarised every [`SUMMARY_EVERY_S`].
#[derive(Debug, Clone)]
struct Notes {
    what: &'static str,
    budget: NoteBudget,
}

impl Notes {
    fn new(what: &'static str) -> Self {
        Self {
            what,
            budget: NoteBudget::default(),
        }
    }

    /// The note to give for `text` now, if any.
    fn offer(&mut self, t_s: f64, text: String) -> Option<String> {
        match self.budget.offer(t_s, text) {
            Offer::Show { text, last: false } => Some(text),
            Offer::Show { text, last: true } => Some(format!(
                "{text} (further {} are counted and summarised every {SUMMARY_EVERY_S:.0} s)",
                self.what
            )),
            Offer::Counted { .. } => None,
        }
    }

    /// Queue `text` as a warning at `t_s`, if the budget lets it through.
    fn give(&mut self, t_s: f64, text: String, out: &mut VecDeque<SourceItem>) {
        if let Some(text) = self.offer(t_s, text) {
            out.push_back(note(t_s, EventLevel::Warn, text));
        }
    }

    /// Queue a summary if one is due at `t_s` (or `force`d, at the end).
    fn summary(&mut self, t_s: f64, force: bool, out: &mut VecDeque<SourceItem>) {
        if let Some(s) = self.budget.summary(t_s, SUMMARY_EVERY_S, force) {
            let text = format!(
                "{} more {} in the last {:.1} s ({} not shown in all); the last: {}",
                s.count, self.what, s.over_s, s.total, s.last_text
            );
            out.push_back(note(t_s, EventLevel::Warn, text));
        }
    }
}

/// Names and limits the processor reports with.
#[derive(Debug, Clone)]
pub struct ProcessorSettings {
    pub imu_port: String,
    pub imu_baud: u32,
    pub gps_port: Option<String>,
    /// The baud rate of the port the GPS talks on (the GPS port, or else the IMU port).
    pub gps_baud: u32,
    /// Unusable lines in a row, before any sample, that end the start-up with an error.
    pub max_skipped_at_start: u32,
}

/// A sample with a device time, through the timeline (which may hold it back until the next
/// one shows whether its time is right).
struct LineSample {
    line: u64,
    values: ImuValues,
    arrival_s: f64,
}

/// Reader events → source items.
pub struct LineProcessor {
    settings: ProcessorSettings,
    decoder: Box<dyn DecodeLine>,
    /// The device clock's checks, made at the first sample with a device time.
    device_time: Option<HoldingTimeline<LineSample>>,
    /// The device times of the first lines as sent (kept or not), for measuring the rate.
    first_device_times_s: Vec<f64>,
    time_source: Option<TimeSource>,
    nominal_rate_hz: Option<f64>,
    first_sample_arrival_s: Option<f64>,
    last_sample_arrival_s: Option<f64>,
    last_sample_t_s: Option<f64>,
    seq: u64,
    arrivals: IntervalStats,
    sample_times: IntervalStats,
    offsets: OffsetTracker,
    nmea: NmeaFixBuilder,
    columns: ColumnFixes,
    stats: SerialStats,
    consecutive_unusable: u32,
    skip_notes: Notes,
    time_notes: Notes,
    gps_notes: Notes,
    noted_no_gga: bool,
    noted_gps_port_text: bool,
    finished: bool,
}

impl LineProcessor {
    pub fn new(settings: ProcessorSettings, decoder: Box<dyn DecodeLine>) -> Self {
        Self {
            decoder,
            device_time: None,
            first_device_times_s: Vec::new(),
            time_source: None,
            nominal_rate_hz: None,
            first_sample_arrival_s: None,
            last_sample_arrival_s: None,
            last_sample_t_s: None,
            seq: 0,
            arrivals: IntervalStats::default(),
            sample_times: IntervalStats::default(),
            offsets: OffsetTracker::default(),
            nmea: NmeaFixBuilder::for_baud(settings.gps_baud),
            columns: ColumnFixes::default(),
            stats: SerialStats::default(),
            consecutive_unusable: 0,
            skip_notes: Notes::new("skipped lines"),
            time_notes: Notes::new("time steps"),
            gps_notes: Notes::new("GPS problems"),
            noted_no_gga: false,
            noted_gps_port_text: false,
            finished: false,
            settings,
        }
    }

    pub fn samples(&self) -> u64 {
        self.stats.samples
    }

    /// The time of the latest sample, s: notes go with it.
    pub fn now_t_s(&self) -> f64 {
        self.last_sample_t_s.unwrap_or(0.0)
    }

    pub fn time_source(&self) -> Option<TimeSource> {
        self.time_source
    }

    /// Arrival of the first and the latest sample, s on the arrival clock.
    pub fn sample_arrivals_s(&self) -> Option<(f64, f64)> {
        Some((self.first_sample_arrival_s?, self.last_sample_arrival_s?))
    }

    /// The sample rate measured so far, Hz: with device times, from the median interval of
    /// the first lines' own times — one corrupted time among them (a 50 s jump) must not make
    /// the rate 0.02 Hz, which would make every later line look like a step back; without,
    /// samples per second of arrival.
    pub fn measured_rate_hz(&self) -> Option<f64> {
        estimate_period_s(&self.first_device_times_s)
            .map(|p| 1.0 / p)
            .or_else(|| self.sample_times.rate_hz())
    }

    pub fn stats(&self) -> SerialStats {
        let mut stats = self.stats;
        stats.gps = self.nmea.counts();
        if let Some(d) = &self.device_time {
            let t = d.timeline().stats();
            stats.time_backwards = t.skipped_backwards;
            stats.time_repeated = t.skipped_repeated;
            stats.time_resets = t.clock_restarts;
            stats.time_jumps = t.jumps;
            stats.time_out_of_line = t.skipped_out_of_line;
        }
        stats.timing = TimingStats {
            time_source: self.time_source,
            nominal_rate_hz: self.nominal_rate_hz,
            measured_rate_hz: self.sample_times.rate_hz(),
            arrival_interval_mean_s: self.arrivals.mean_s(),
            arrival_interval_std_s: self.arrivals.std_dev_s(),
            arrival_interval_max_dev_s: self
                .arrivals
                .max_deviation_s(1.0 / self.nominal_rate().unwrap_or(f64::INFINITY)),
            clock_drift_ppm: self.offsets.drift_ppm(),
        };
        stats
    }

    fn nominal_rate(&self) -> Option<f64> {
        self.nominal_rate_hz.or(self.arrivals.rate_hz())
    }

    /// Fix the nominal rate (given by the user, or measured at start) and say so.
    pub fn adopt_rate(&mut self, rate_hz: f64, measured: bool, out: &mut VecDeque<SourceItem>) {
        self.nominal_rate_hz = Some(rate_hz);
        let early_jumps = self
            .device_time
            .as_mut()
            .and_then(|timeline| timeline.adopt_rate_hz(rate_hz));
        let how = if measured {
            match self.time_source {
                Some(TimeSource::Device) => "measured on the device clock at start",
                _ => "measured from arrival times at start",
            }
        } else {
            "given"
        };
        self.note(
            EventLevel::Info,
            format!("sample rate {rate_hz:.2} Hz ({how})"),
            out,
        );
        if self.time_source == Some(TimeSource::Device)
            && let (Some(device_hz), Some(arrival_hz)) =
                (self.sample_times.rate_hz(), self.arrivals.rate_hz())
            && (device_hz / arrival_hz - 1.0).abs() > RATE_MISMATCH_FRACTION
        {
            self.note(
                EventLevel::Warn,
                format!(
                    "the time column says {device_hz:.1} Hz but lines arrive at {arrival_hz:.1} Hz: \
                     is the time column's unit right in the column mapping?"
                ),
                out,
            );
        }
        if let Some(e) = early_jumps {
            let port = self.settings.imu_port.clone();
            self.time_note(format!("{port}: device {e}"), out);
        }
    }

    /// Handle one reader event. `Err` ends the run (after `out` is delivered): the IMU port
    /// went away, or at start nothing from it could be used.
    pub fn handle(
        &mut self,
        event: ReaderEvent,
        out: &mut VecDeque<SourceItem>,
    ) -> Result<(), String> {
        match event {
            ReaderEvent::Line {
                role,
                arrival_s,
                text,
            } => {
                match role {
                    PortRole::Imu => self.stats.imu_port_lines += 1,
                    PortRole::Gps => self.stats.gps_port_lines += 1,
                }
                if text.starts_with('$') {
                    self.nmea_line(&text, arrival_s, out);
                    Ok(())
                } else if role == PortRole::Gps {
                    if !std::mem::replace(&mut self.noted_gps_port_text, true) {
                        let text = format!(
                            "GPS port {}: ignoring lines that are not NMEA (e.g. '{}')",
                            self.gps_port_name(),
                            shorten(&text, QUOTE_CHARS)
                        );
                        self.note(EventLevel::Warn, text, out);
                    }
                    Ok(())
                } else {
                    self.imu_line(&text, arrival_s, out)
                }
            }
            ReaderEvent::Discarded {
                role,
                arrival_s: _,
                what,
            } => {
                let port = match role {
                    PortRole::Imu => self.settings.imu_port.clone(),
                    PortRole::Gps => self.gps_port_name(),
                };
                match (what, role) {
                    (Discard::PartialFirst { .. }, _) => {
                        self.stats.partial_first += 1;
                        let text = format!("{port}: discarded {}", what.describe());
                        self.note(EventLevel::Info, text, out);
                        Ok(())
                    }
                    (_, PortRole::Imu) => {
                        self.unusable(format!("discarded {}", what.describe()), out)
                    }
                    (_, PortRole::Gps) => {
                        self.gps_problem(format!("{port}: discarded {}", what.describe()), out);
                        Ok(())
                    }
                }
            }
            ReaderEvent::Gone {
                role,
                arrival_s,
                lines,
                unfinished_bytes,
                error,
            } => {
                let port = match role {
                    PortRole::Imu => self.settings.imu_port.clone(),
                    PortRole::Gps => self.gps_port_name(),
                };
                if unfinished_bytes > 0 {
                    let text = format!(
                        "{port}: the last line was cut off ({unfinished_bytes} bytes discarded)"
                    );
                    self.note(EventLevel::Warn, text, out);
                }
                let what = format!(
                    "serial port {port} went away after {arrival_s:.1} s ({lines} lines): {error}"
                );
                match role {
                    PortRole::Imu => {
                        self.finish(out);
                        Err(what)
                    }
                    PortRole::Gps => {
                        if let Some(fix) = self.nmea.flush() {
                            self.emit_fix(fix, out);
                        }
                        self.note(
                            EventLevel::Warn,
                            format!("{what}; going on without GPS"),
                            out,
                        );
                        Ok(())
                    }
                }
            }
        }
    }

    /// The end of the data: the epoch in progress and the summaries. Idempotent.
    pub fn finish(&mut self, out: &mut VecDeque<SourceItem>) {
        if std::mem::replace(&mut self.finished, true) {
            return;
        }
        // A sample still held: nothing came after it to confirm its time.
        if let Some((held, fate)) = self.device_time.as_mut().and_then(|t| t.finish().0) {
            self.settle(held, fate, out);
        }
        if let Some(fix) = self.nmea.flush() {
            self.emit_fix(fix, out);
        }
        self.check_gga(out);
        let t_s = self.now_t_s();
        self.summaries(t_s, true, out);
        if let Some(text) = self.timing_summary() {
            self.note(EventLevel::Info, text, out);
        }
    }

    /// The summaries of suppressed notes due at `t_s` (all, if `force`d).
    fn summaries(&mut self, t_s: f64, force: bool, out: &mut VecDeque<SourceItem>) {
        for notes in [
            &mut self.skip_notes,
            &mut self.time_notes,
            &mut self.gps_notes,
        ] {
            notes.summary(t_s, force, out);
        }
    }

    fn gps_port_name(&self) -> String {
        self.settings
            .gps_port
            .clone()
            .unwrap_or_else(|| self.settings.imu_port.clone())
    }

    fn note(&mut self, level: EventLevel, text: String, out: &mut VecDeque<SourceItem>) {
        out.push_back(note(self.now_t_s(), level, text));
    }

    /// Sensor time of an NMEA line that arrived at `arrival_s` (see the module doc).
    fn sensor_time_of_arrival(&self, arrival_s: f64) -> f64 {
        match (self.time_source, self.first_sample_arrival_s) {
            (Some(TimeSource::Arrival), Some(first_s)) => (arrival_s - first_s).max(0.0),
            _ => self.now_t_s(),
        }
    }

    fn nmea_line(&mut self, text: &str, arrival_s: f64, out: &mut VecDeque<SourceItem>) {
        let t_s = self.sensor_time_of_arrival(arrival_s);
        match self.nmea.push(text, t_s) {
            Ok(fixes) => {
                for fix in fixes {
                    self.emit_fix(fix, out);
                }
            }
            Err(e) => self.gps_problem(
                format!(
                    "NMEA sentence rejected: {e}: {}",
                    shorten(text, QUOTE_CHARS)
                ),
                out,
            ),
        }
        self.check_gga(out);
    }

    fn check_gga(&mut self, out: &mut VecDeque<SourceItem>) {
        if self.nmea.counts().epochs_without_gga > 0 && !self.noted_no_gga {
            self.noted_no_gga = true;
            self.note(
                EventLevel::Warn,
                "GPS epochs without a GGA sentence are not used (GGA carries altitude, HDOP and \
                 satellites): enable GGA on the receiver"
                    .to_string(),
                out,
            );
        }
    }

    fn emit_fix(&mut self, fix: GpsFix, out: &mut VecDeque<SourceItem>) {
        out.push_back(SourceItem::Gps(Box::new(fix)));
    }

    fn gps_problem(&mut self, text: String, out: &mut VecDeque<SourceItem>) {
        self.gps_notes.give(self.now_t_s(), text, out);
    }

    fn imu_line(
        &mut self,
        text: &str,
        arrival_s: f64,
        out: &mut VecDeque<SourceItem>,
    ) -> Result<(), String> {
        match self.decoder.decode(text) {
            LineOutcome::Header => {
                self.stats.headers += 1;
                Ok(())
            }
            LineOutcome::Skip { reason, .. } => self.unusable(reason, out),
            LineOutcome::Sample { device_t_s, values } => {
                self.sample(device_t_s, values, arrival_s, out)
            }
        }
    }

    /// A line of the IMU port that could not be used.
    fn unusable(&mut self, reason: String, out: &mut VecDeque<SourceItem>) -> Result<(), String> {
        // The line was a sample slot: the device time's next interval may be a period longer.
        if let Some(timeline) = self.device_time.as_mut() {
            timeline.slot_skipped();
        }
        self.stats.skipped += 1;
        self.consecutive_unusable += 1;
        let line = self.stats.imu_port_lines;
        let port = &self.settings.imu_port;
        if self.stats.samples == 0
            && self.consecutive_unusable >= self.settings.max_skipped_at_start
        {
            return Err(format!(
                "{} lines in a row from {port} could not be used, and none before them could: \
                 check the baud rate ({} now) and the column mapping (the last: {reason})",
                self.consecutive_unusable, self.settings.imu_baud
            ));
        }
        let text = format!("{port} line {line} skipped: {reason}");
        self.skip_notes.give(self.now_t_s(), text, out);
        Ok(())
    }

    fn time_note(&mut self, text: String, out: &mut VecDeque<SourceItem>) {
        self.time_notes.give(self.now_t_s(), text, out);
    }

    fn sample(
        &mut self,
        device_t_s: Option<f64>,
        values: ImuValues,
        arrival_s: f64,
        out: &mut VecDeque<SourceItem>,
    ) -> Result<(), String> {
        let finite = values.accel_body_m_s2.iter().all(|v| v.is_finite())
            && values.gyro_body_rad_s.iter().all(|v| v.is_finite())
            && values
                .mag_body_ut
                .is_none_or(|m| m.iter().all(|v| v.is_finite()))
            && values.temp_c.is_none_or(f64::is_finite)
            && device_t_s.is_none_or(f64::is_finite);
        if !finite {
            return self.unusable("a value is not a finite number".to_string(), out);
        }
        let source = *self.time_source.get_or_insert(if device_t_s.is_some() {
            TimeSource::Device
        } else {
            TimeSource::Arrival
        });
        let line = self.stats.imu_port_lines;
        let t_s = match (source, device_t_s) {
            (TimeSource::Device, None) => {
                return self.unusable("no time value (earlier lines had one)".to_string(), out);
            }
            (TimeSource::Device, Some(device_t_s)) => {
                if self.first_device_times_s.len() < RATE_SAMPLE_TIMES {
                    self.first_device_times_s.push(device_t_s);
                }
                let rate_hz = self.nominal_rate_hz;
                let this = LineSample {
                    line,
                    values,
                    arrival_s,
                };
                let settled = self
                    .device_time
                    .get_or_insert_with(|| HoldingTimeline::new(rate_hz))
                    .check(device_t_s, this);
                // A sample held back by the time before this one comes first.
                for (sample, fate) in settled.into_iter().flatten() {
                    self.settle(sample, fate, out);
                }
                return Ok(());
            }
            (TimeSource::Arrival, _) => {
                let first_s = *self.first_sample_arrival_s.get_or_insert(arrival_s);
                // Increasing: two lines completed in one read can share a clock tick.
                let t_s = arrival_s - first_s;
                match self.last_sample_t_s {
                    Some(last_s) if t_s <= last_s => last_s + 1e-6,
                    _ => t_s,
                }
            }
        };
        self.accept(values, arrival_s, t_s, source, out);
        Ok(())
    }

    /// What the device clock's timeline decided about a sample: kept or skipped.
    fn settle(&mut self, sample: LineSample, fate: HeldFate, out: &mut VecDeque<SourceItem>) {
        match fate {
            HeldFate::Keep { t_s, event } => {
                if let Some(event) = event {
                    self.device_event(sample.line, event, out);
                }
                let LineSample {
                    values, arrival_s, ..
                } = sample;
                self.accept(values, arrival_s, t_s, TimeSource::Device, out);
            }
            HeldFate::Skip(skip) => self.device_skip(sample.line, skip, out),
        }
    }

    /// A device-time event of line `line` as a note (a restart as a warning of its own).
    fn device_event(&mut self, line: u64, e: TimeEvent, out: &mut VecDeque<SourceItem>) {
        // Notes are formatted only when there is one: this runs for every sample.
        let text = format!("{} line {line}: device {e}", self.settings.imu_port);
        match e {
            TimeEvent::Restart { .. } => self.note(EventLevel::Warn, text, out),
            _ => self.time_note(text, out),
        }
    }

    /// A line skipped for its device time, as a note.
    fn device_skip(&mut self, line: u64, skip: TimeSkip, out: &mut VecDeque<SourceItem>) {
        let why = match skip {
            TimeSkip::Backwards { t_s, last_s } => {
                format!("device time went back {:.1} ms", (last_s - t_s) * 1e3)
            }
            other => format!("device {other}"),
        };
        let text = format!("{} line {line} skipped: {why}", self.settings.imu_port);
        self.time_note(text, out);
    }

    /// Queue a sample at sensor time `t_s`, with the GPS fixes it completes.
    fn accept(
        &mut self,
        values: ImuValues,
        arrival_s: f64,
        t_s: f64,
        source: TimeSource,
        out: &mut VecDeque<SourceItem>,
    ) {
        self.first_sample_arrival_s.get_or_insert(arrival_s);
        self.last_sample_arrival_s = Some(arrival_s);
        self.last_sample_t_s = Some(t_s);
        self.arrivals.push(arrival_s);
        self.sample_times.push(t_s);
        if source == TimeSource::Device {
            self.offsets.push(t_s, arrival_s);
        }
        self.consecutive_unusable = 0;
        self.stats.samples += 1;
        let seq = self.seq;
        self.seq += 1;
        out.push_back(SourceItem::Sample {
            reading: Reading::Si(values.sample(seq, t_s)),
            truth: None,
        });
        if let Some(p) = values.position
            && let Some(fix) = self.columns.push(p, t_s)
        {
            self.stats.column_fixes += 1;
            self.emit_fix(fix, out);
        }
        if let Some(fix) = self.nmea.flush_stale(t_s) {
            self.emit_fix(fix, out);
        }
        self.summaries(t_s, false, out);
    }

    /// The timing of the run in one line.
    fn timing_summary(&self) -> Option<String> {
        let s = self.stats().timing;
        let source = s.time_source?;
        let ms = |v: Option<f64>| v.map_or("?".to_string(), |v| format!("{:.3}", v * 1e3));
        let rate = |v: Option<f64>| v.map_or("?".to_string(), |v| format!("{v:.2}"));
        let mut text = format!(
            "timing of {} samples from {}: {} Hz measured (nominal {} Hz); arrivals every {} ms \
             ± {} ms (1σ jitter), largest deviation {} ms",
            self.stats.samples,
            match source {
                TimeSource::Device => "the device clock",
                TimeSource::Arrival => "arrival times (no time column)",
            },
            rate(s.measured_rate_hz),
            rate(s.nominal_rate_hz),
            ms(s.arrival_interval_mean_s),
            ms(s.arrival_interval_std_s),
            ms(s.arrival_interval_max_dev_s),
        );
        if let Some(ppm) = s.clock_drift_ppm {
            text.push_str(&format!("; host clock vs device clock {ppm:+.0} ppm"));
        }
        // The device clock's faults, counted by its timeline (notes gave the first ones).
        let all = self.stats();
        let faults: Vec<String> = [
            (all.time_backwards, "stepped back (skipped)"),
            (all.time_repeated, "repeated (skipped)"),
            (all.time_jumps, "jumped ahead"),
            (all.time_out_of_line, "out of line (skipped)"),
            (all.time_resets, "reset or wrapped (bridged)"),
        ]
        .into_iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n}× {what}"))
        .collect();
        if !faults.is_empty() {
            text.push_str(&format!("; device time {}", faults.join(", ")));
        }
        // What else the run counted, as the import's summary does.
        if all.skipped > 0 {
            text.push_str(&format!("; {} line(s) skipped", all.skipped));
        }
        let fixes = all.gps.fixes + all.column_fixes;
        if fixes > 0 || all.gps.sentences > 0 {
            text.push_str(&format!(
                "; {fixes} GPS fix(es) from {} NMEA sentence(s)",
                all.gps.sentences
            ));
        }
        if source == TimeSource::Arrival
            && let (Some(dev_s), Some(rate_hz)) = (s.arrival_interval_max_dev_s, s.nominal_rate_hz)
            && dev_s > BURSTY_FRACTION / rate_hz
        {
            text.push_str(
                "; lines arrive in bursts (USB latency): a time column in the device's output \
                 would time the samples better",
            );
        }
        Some(text)
    }
}

fn note(t_s: f64, level: EventLevel, text: String) -> SourceItem {
    SourceItem::Note { t_s, level, text }
}

/// Characters of a rejected line quoted in its note.
const QUOTE_CHARS: usize = 60;

#[cfg(test)]
mod tests;

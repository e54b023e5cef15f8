//! A log on disk as a [`Source`]: lines through the [`LineDecoder`], times through the
//! [`HoldingTimeline`] (which holds a sample back until the next confirms its time), out as
//! `Reading::Si` samples in our body frame, GPS fixes where the log has positions, and a
//! `Note` for every line skipped and every time jump, at its place in the
//! stream and with its `file:line`.
//!
//! Opening reads the start of the log once to fail early (a missing file, a column name not in
//! the header, no usable data line) and to estimate the sample rate from the first
//! [`WARMUP_INTERVALS`] intervals; a cheap line count gives the expected number of samples.
//! Then the log is read from the start again, streaming.
//!
//! Notes are limited to [`NOTES_PER_KIND`] per kind (each skip reason, jumps, clock restarts):
//! a log with a broken column would otherwise bury the event log. The rest are counted, and a
//! final note summarises the import ([`ImportSummary`], also available to the CLI).

use super::EventLevel;
use super::gnss_ins_sim::SimDir;
use super::gps_file::FileFix;
use super::lines::{LogLines, count_lines};
use super::reader::{ColumnGroup, Geodetic, ImuValues, LineDecoder, LineOutcome};
use super::skip::{SkipCounts, SkipKind};
use super::spec::{ImportSpec, Layout};
use super::timeline::{
    HeldFate, HoldingTimeline, TimeEvent, TimelineStats, WARMUP_INTERVALS, estimate_period_s,
};
use crate::sample::RawChannels;
use crate::sample::{GpsFix, Reading, SourceItem};
use crate::source::common::{NoteBudget, Offer};
use crate::source::{Delivery, Source};
use anyhow::{Context, Result, anyhow, bail};
use std::collections::VecDeque;
use std::fmt;
use std::path::{Path, PathBuf};

pub use crate::source::common::NOTES_PER_KIND;
/// The rate assumed for a log with a single sample (no interval to measure), Hz.
pub const FALLBACK_RATE_HZ: f64 = 100.0;

/// What an import did, for the final note and the CLI.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSummary {
    /// The file (or directory) as given.
    pub source: String,
    /// Lines read.
    pub lines: u64,
    /// Samples delivered.
    pub samples: u64,
    pub gps_fixes: u64,
    /// Fixes whose position was a placeholder (0°, 0°) or impossible: kept as "no fix".
    pub gps_without_position: u64,
    /// Lines of a separate GPS file (`--gps`) that were neither a fix nor a comment.
    pub gps_lines_skipped: u64,
    pub skipped: SkipCounts,
    /// Forward gaps in time (kept, warned about).
    pub jumps: u64,
    pub clock_restarts: u64,
    /// Notes not given one by one (beyond [`NOTES_PER_KIND`] of their kind).
    pub notes_not_shown: u64,
    /// Optional column groups the log does not have ("mag").
    pub left_out: Vec<ColumnGroup>,
    /// The rate the source announced, Hz.
    pub rate_hz: f64,
    pub timeline: TimelineStats,
}

/// "imported N samples from FILE; skipped K lines (a too few fields, b not a number, c time
/// backwards); J time jumps".
impl fmt::Display for ImportSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "imported {} samples from {}; ",
            self.samples, self.source
        )?;
        match self.skipped.total() {
            0 => f.write_str("skipped no lines")?,
            k => write!(f, "skipped {k} line(s) ({})", self.skipped)?,
        }
        write!(f, "; {} time jump(s)", self.jumps)?;
        if self.clock_restarts > 0 {
            write!(f, "; {} clock restart(s)", self.clock_restarts)?;
        }
        if self.gps_fixes > 0 {
            write!(f, "; {} GPS fixes", self.gps_fixes)?;
            if self.gps_without_position > 0 {
                write!(
                    f,
                    " ({} without a plausible position)",
                    self.gps_without_position
                )?;
            }
        }
        if self.gps_lines_skipped > 0 {
            write!(f, "; {} GPS line(s) left out", self.gps_lines_skipped)?;
        }
        if let Some(r) = self.timeline.mean_rate_hz {
            write!(f, "; mean rate {r:.2} Hz")?;
        }
        if self.notes_not_shown > 0 {
            write!(
                f,
                " ({} more line notes not shown one by one)",
                self.notes_not_shown
            )?;
        }
        Ok(())
    }
}

/// The kinds notes are limited by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NoteKind {
    Skip(SkipKind),
    Jump,
    Restart,
}

impl NoteKind {
    fn index(self) -> usize {
        match self {
            NoteKind::Skip(k) => k.index(),
            NoteKind::Jump => SkipKind::ALL.len(),
            NoteKind::Restart => SkipKind::ALL.len() + 1,
        }
    }

    fn label(self) -> &'static str {
        match self {
            NoteKind::Skip(k) => k.label(),
            NoteKind::Jump => "time jump",
            NoteKind::Restart => "clock restart",
        }
    }
}

/// Where the log's lines come from, so that it can be opened twice (scan, then stream).
enum Origin {
    File(PathBuf),
    Dir(Box<SimDir>),
}

impl Origin {
    fn lines(&self) -> Result<LogLines> {
        match self {
            Origin::File(p) => LogLines::open(p),
            Origin::Dir(d) => d.lines(),
        }
    }
}

/// What the first lines tell.
struct Scan {
    times_s: Vec<f64>,
    /// Lines with text before the first data line.
    header_lines: u64,
    /// Optional column groups the log lacks.
    left_out: Vec<ColumnGroup>,
}

/// A sample through the timeline (which may hold it back until the next one shows whether
/// its time is right).
struct LineSample {
    line: u64,
    device_t_s: f64,
    values: ImuValues,
}

/// An imported log; see the module documentation.
pub struct ImportSource {
    label: String,
    spec: ImportSpec,
    lines: LogLines,
    decoder: LineDecoder,
    timeline: HoldingTimeline<LineSample>,
    rate_hz: f64,
    expected: Option<u64>,
    /// Data lines seen (samples and skips). Without a time column, data line k is at
    /// k / rate: a skipped line was a sample slot too.
    slots: u64,
    seq: u64,
    last_t_s: f64,
    queue: VecDeque<SourceItem>,
    /// GPS fixes of a separate file (gnss-ins-sim's, or `--gps FILE`), device time, in order.
    fixes: VecDeque<FileFix>,
    /// The `--gps` file's name, for the notes on fixes outside the log's time.
    gps_file: Option<String>,
    /// Fixes of the separate file timed before the log's first sample (placed at it).
    fixes_before_start: u64,
    last_position: Option<Geodetic>,
    notes: [NoteBudget; SkipKind::ALL.len() + 2],
    summary: ImportSummary,
    done: bool,
}

impl ImportSource {
    /// Open a log (a file, or a directory for a directory layout) with a spec.
    pub fn open(path: impl AsRef<Path>, spec: &ImportSpec) -> Result<Self> {
        let path = path.as_ref();
        let label = path.display().to_string();
        let mut spec = spec.clone();
        let mut start_notes = Vec::new();
        let (origin, lines_total) = match spec.layout {
            Layout::File => {
                if path.is_dir() {
                    bail!(
                        "{label} is a directory; a mapping reads one file (the gnss-ins-sim preset \
                         reads a directory)"
                    );
                }
                if !path.exists() {
                    bail!("{label}: no such file");
                }
                let n = count_lines(path)?;
                (Origin::File(path.to_path_buf()), n)
            }
            Layout::GnssInsSimDir => {
                let dir = SimDir::open(path, &spec.map)?;
                spec.map = dir.map.clone();
                if dir.gps_lines_skipped > 0 {
                    start_notes.push(format!(
                        "{label}: {} GPS line(s) of gps-0.csv are not numbers and were left out",
                        dir.gps_lines_skipped
                    ));
                }
                let n = dir.lines;
                (Origin::Dir(Box::new(dir)), n)
            }
        };
        let scan = scan(&origin, &spec, &label)?;
        // A given rate is the nominal one (and the timing without a time column).
        let rate_hz = match spec.map.rate_hz {
            Some(r) => r,
            None => match estimate_period_s(&scan.times_s) {
                Some(p) => 1.0 / p,
                None => {
                    start_notes.push(format!(
                        "{label}: the sample rate cannot be measured (fewer than two samples with \
                         increasing times); assuming {FALLBACK_RATE_HZ} Hz"
                    ));
                    FALLBACK_RATE_HZ
                }
            },
        };
        let expected = lines_total.checked_sub(scan.header_lines);
        let decoder = LineDecoder::new(&spec);
        let fixes = match &origin {
            Origin::Dir(d) => d.fixes.iter().cloned().collect(),
            Origin::File(_) => VecDeque::new(),
        };
        let lines = origin.lines()?;
        let mut queue: VecDeque<SourceItem> = start_notes
            .into_iter()
            .map(|text| SourceItem::Note {
                t_s: 0.0,
                level: EventLevel::Warn,
                text,
            })
            .collect();
        if !scan.left_out.is_empty() {
            queue.push_back(SourceItem::Note {
                t_s: 0.0,
                level: EventLevel::Info,
                text: format!(
                    "{label}: no {} columns in this log; imported without",
                    scan.left_out
                        .iter()
                        .map(|g| g.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        Ok(ImportSource {
            summary: ImportSummary {
                source: label.clone(),
                lines: 0,
                samples: 0,
                gps_fixes: 0,
                gps_without_position: 0,
                gps_lines_skipped: 0,
                skipped: SkipCounts::default(),
                jumps: 0,
                clock_restarts: 0,
                notes_not_shown: 0,
                left_out: Vec::new(),
                rate_hz,
                timeline: TimelineStats::default(),
            },
            label,
            spec,
            lines,
            decoder,
            timeline: HoldingTimeline::new(Some(rate_hz)),
            rate_hz,
            expected,
            slots: 0,
            seq: 0,
            last_t_s: 0.0,
            queue,
            fixes,
            gps_file: None,
            fixes_before_start: 0,
            last_position: None,
            notes: std::array::from_fn(|_| NoteBudget::default()),
            done: false,
        })
    }

    /// Merge the fixes of a separate GPS file (`--gps FILE`) into the samples by time. A log
    /// with GPS of its own (position columns, a gnss-ins-sim directory's `gps-0.csv`) refuses
    /// a second stream of fixes.
    pub fn with_gps_file(mut self, path: &Path) -> Result<Self> {
        if self.spec.map.gps.is_some() || !self.fixes.is_empty() {
            bail!(
                "{} has GPS of its own; --gps {} would be a second stream of fixes",
                self.label,
                path.display()
            );
        }
        // The fixes are placed by their time in the log's clock: a log timed by its rate alone
        // has no clock to place them in.
        if self.spec.map.time.is_none() {
            bail!(
                "{} has no time column (its samples are timed by the rate alone), so the fixes \
                 of --gps {} cannot be placed among them",
                self.label,
                path.display()
            );
        }
        let time_scale = self
            .spec
            .map
            .time
            .as_ref()
            .and_then(|t| t.unit)
            .map_or(1.0, super::units::TimeUnit::seconds);
        let file = super::gps_file::read(path, time_scale)?;
        if let Some((line, why)) = &file.first_skipped {
            self.queue.push_back(SourceItem::Note {
                t_s: 0.0,
                level: EventLevel::Warn,
                text: format!(
                    "{}:{line}: {why}; {} such line(s) left out",
                    path.display(),
                    file.lines_skipped
                ),
            });
        }
        self.gps_file = Some(path.display().to_string());
        self.summary.gps_lines_skipped += file.lines_skipped;
        self.fixes = file.fixes.into();
        Ok(self)
    }

    /// The import so far (complete once `next_item` has returned `Ok(None)`).
    pub fn summary(&self) -> ImportSummary {
        let mut s = self.summary.clone();
        s.timeline = self.timeline.timeline().stats();
        s.jumps = s.timeline.jumps;
        s.clock_restarts = s.timeline.clock_restarts;
        s.left_out = self.decoder.left_out().to_vec();
        s
    }

    /// The spec in use (for a directory, with the columns its files provide).
    pub fn spec(&self) -> &ImportSpec {
        &self.spec
    }

    /// A note of `kind` through its budget: the first [`NOTES_PER_KIND`] one by one, then one
    /// saying that the rest are only counted (in the summary at the end).
    fn note(&mut self, kind: NoteKind, line: u64, text: String) {
        let t_s = self.last_t_s;
        let level = EventLevel::Warn;
        let text = match self.notes[kind.index()].offer(t_s, text) {
            Offer::Show { text, .. } => format!("{}:{line}: {text}", self.label),
            Offer::Counted { first } => {
                self.summary.notes_not_shown += 1;
                if !first {
                    return;
                }
                format!(
                    "{}:{line}: more of the same ({}) follow; they are not reported one by one, \
                     see the summary at the end",
                    self.label,
                    kind.label()
                )
            }
        };
        self.queue.push_back(SourceItem::Note { t_s, level, text });
    }

    fn skipped(&mut self, kind: SkipKind, line: u64, reason: &str) {
        self.summary.skipped.add(kind);
        self.note(
            NoteKind::Skip(kind),
            line,
            format!("{reason}, line skipped"),
        );
    }

    /// Read one line and queue what it yields; at the end, the summary.
    fn advance(&mut self) -> Result<()> {
        let Some((line, text)) = self.lines.next_line()? else {
            return self.finish();
        };
        self.summary.lines = line;
        match self.decoder.decode(&text) {
            LineOutcome::Header => {}
            LineOutcome::Skip { kind, reason } => {
                if kind == SkipKind::Mapping {
                    bail!("{}:{line}: {reason}", self.label);
                }
                self.slots += 1;
                self.timeline.slot_skipped();
                // In a directory's joined lines, name the file that is short.
                let reason = match (kind, self.lines.short_part()) {
                    (SkipKind::TooFewFields, Some(part)) => format!("{reason} ({part})"),
                    _ => reason,
                };
                self.skipped(kind, line, &reason);
            }
            LineOutcome::Sample { device_t_s, values } => {
                let slot = self.slots;
                self.slots += 1;
                let device_t_s = device_t_s.unwrap_or(slot as f64 / self.rate_hz);
                let this = LineSample {
                    line,
                    device_t_s,
                    values,
                };
                // A sample held back by the time before this one comes first.
                for (sample, fate) in self.timeline.check(device_t_s, this).into_iter().flatten() {
                    self.settle(sample, fate);
                }
            }
        }
        Ok(())
    }

    /// What the timeline decided about a sample: kept or skipped.
    fn settle(&mut self, sample: LineSample, fate: HeldFate) {
        match fate {
            HeldFate::Keep { t_s, event } => self.keep(sample, t_s, event),
            HeldFate::Skip(why) => self.skipped(why.kind(), sample.line, &why.to_string()),
        }
    }

    /// Queue a sample at sensor time `t_s` (and the GPS it brings), with its time event.
    fn keep(&mut self, sample: LineSample, t_s: f64, event: Option<TimeEvent>) {
        let LineSample {
            line,
            device_t_s,
            values,
        } = sample;
        if let Some(e) = event {
            let kind = match e {
                TimeEvent::Restart { .. } => NoteKind::Restart,
                _ => NoteKind::Jump,
            };
            self.note(kind, line, e.to_string());
        }
        self.gps_from_file(device_t_s, t_s);
        if let Some(p) = values.position
            && self.last_position != Some(p)
        {
            self.last_position = Some(p);
            self.gps(
                t_s,
                FileFix {
                    device_t_s: t_s,
                    position: Some(p),
                    accuracy_m: None,
                    nmea: Vec::new(),
                },
            );
        }
        self.last_t_s = t_s;
        self.queue.push_back(SourceItem::Sample {
            reading: Reading::Si(values.sample(self.seq, t_s)),
            truth: None,
        });
        self.seq += 1;
        self.summary.samples += 1;
    }

    /// Queue the separate GPS file's fixes up to this sample's device time.
    fn gps_from_file(&mut self, device_t_s: f64, t_s: f64) {
        while self
            .fixes
            .front()
            .is_some_and(|f| f.device_t_s <= device_t_s)
        {
            let Some(fix) = self.fixes.pop_front() else {
                break;
            };
            // Between the previous sample and this one (fixes before the first sample at 0).
            let fix_t_s = match self.timeline.timeline().sensor_time(fix.device_t_s) {
                Some(t) if t >= 0.0 => t,
                _ => {
                    self.fixes_before_start += 1;
                    0.0
                }
            }
            .clamp(self.last_t_s, t_s);
            self.gps(fix_t_s, fix);
        }
    }

    fn gps(&mut self, t_s: f64, fix: FileFix) {
        // The one rule of every source (`geodesy::plausible`): a placeholder or impossible
        // position is a fix without a position, and never the origin. The fixes stay latitude,
        // longitude and height: the navigation places them in its world (its origin: the first
        // fix of the run, whichever of the log's columns or the separate file gives it).
        let position = fix.position.filter(crate::geodesy::plausible);
        if position.is_none() {
            self.summary.gps_without_position += 1;
        }
        self.queue.push_back(SourceItem::Gps(Box::new(GpsFix {
            t_s,
            position,
            accuracy_m: fix.accuracy_m.unwrap_or(self.spec.map.gps_accuracy_m),
            satellites: 0,
            nmea: fix.nmea,
        })));
        self.summary.gps_fixes += 1;
    }

    fn finish(&mut self) -> Result<()> {
        self.done = true;
        let (held, event) = self.timeline.finish();
        if let Some((sample, fate)) = held {
            self.settle(sample, fate);
        }
        if let Some(e) = event {
            let line = self.lines.line();
            self.note(NoteKind::Jump, line, e.to_string());
        }
        if self.summary.samples == 0 {
            return Err(anyhow!(
                "{}: no sample could be imported ({} lines; skipped: {})",
                self.label,
                self.summary.lines,
                self.summary.skipped
            ));
        }
        // A separate file's fixes outside the log's time: said, counted, never silently lost.
        if let Some(gps) = self.gps_file.clone() {
            let after = self.fixes.len();
            self.fixes.clear();
            let before = self.fixes_before_start;
            let used = self.summary.gps_fixes;
            if before > 0 || after > 0 {
                self.queue.push_back(SourceItem::Note {
                    t_s: self.last_t_s,
                    level: EventLevel::Warn,
                    text: format!(
                        "{gps}: {before} fix(es) before the log's first sample (placed at it) \
                         and {after} after its last (left out); {used} fell within it{}",
                        if used <= before {
                            " — are the two files in the same clock and time unit?"
                        } else {
                            ""
                        }
                    ),
                });
            }
            self.summary.gps_lines_skipped += after as u64;
        }
        let summary = self.summary();
        let clean = summary.skipped.total() == 0 && summary.jumps == 0;
        self.queue.push_back(SourceItem::Note {
            t_s: self.last_t_s,
            level: if clean {
                EventLevel::Info
            } else {
                EventLevel::Warn
            },
            text: summary.to_string(),
        });
        Ok(())
    }
}

/// Read the start of the log: the first data lines' times, the header length, and the errors
/// that must stop the import before it starts.
fn scan(origin: &Origin, spec: &ImportSpec, label: &str) -> Result<Scan> {
    let mut lines = origin.lines()?;
    let mut decoder = LineDecoder::new(spec);
    let mut times_s = Vec::new();
    let (mut header_lines, mut samples, mut data_lines) = (0, 0u64, 0u64);
    let mut first_skip: Option<(u64, String)> = None;
    let mut skipped = SkipCounts::default();
    while let Some((line, text)) = lines.next_line()? {
        match decoder.decode(&text) {
            LineOutcome::Header => {
                if data_lines == 0 && !text.trim().is_empty() {
                    header_lines += 1;
                }
            }
            LineOutcome::Skip { kind, reason } => {
                if let Some(e) = decoder.mapping_error() {
                    return Err(anyhow!("{e}")).with_context(|| {
                        format!(
                            "{label}:{line}: the mapping does not fit this log ({})",
                            spec.name
                        )
                    });
                }
                data_lines += 1;
                skipped.add(kind);
                first_skip.get_or_insert((line, reason));
            }
            LineOutcome::Sample { device_t_s, .. } => {
                data_lines += 1;
                samples += 1;
                if let Some(t) = device_t_s {
                    times_s.push(t);
                }
                if samples > WARMUP_INTERVALS as u64 {
                    break;
                }
            }
        }
    }
    if samples == 0 {
        if data_lines == 0 {
            bail!(
                "{label}: no data lines ({} lines read: header, comments or empty)",
                lines.line()
            );
        }
        let (line, reason) = first_skip.unwrap_or_default();
        bail!(
            "{label}: every data line was skipped ({data_lines} lines: {skipped}); the first, \
             line {line}: {reason}"
        );
    }
    Ok(Scan {
        times_s,
        header_lines,
        left_out: decoder.left_out().to_vec(),
    })
}

impl Source for ImportSource {
    fn describe(&self) -> String {
        format!(
            "imported log {} ({}: {})",
            self.label, self.spec.name, self.spec.map
        )
    }

    fn delivery(&self) -> Delivery {
        Delivery::Lossless
    }

    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    fn expected_samples(&self) -> Option<u64> {
        self.expected
    }

    fn raw_channels(&self) -> RawChannels {
        RawChannels {
            ticks: false,
            temperature: self.decoder.has_temp(),
            magnetometer: self.decoder.has_mag(),
        }
    }

    fn next_item(&mut self) -> Result<Option<SourceItem>> {
        loop {
            if let Some(item) = self.queue.pop_front() {
                return Ok(Some(item));
            }
            if self.done {
                return Ok(None);
            }
            self.advance()?;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geodesy::normal_radius_m;
    pub(crate) use crate::source::common::testing::{notes, samples};
    use crate::source::import::presets::preset;
    use crate::source::import::units::STANDARD_GRAVITY_M_S2;
    use nalgebra::Vector3;

    /// Every item of a source, to the end.
    pub(crate) fn drain(src: &mut ImportSource) -> Vec<SourceItem> {
        let mut items = Vec::new();
        while let Some(item) = src.next_item().unwrap() {
            items.push(item);
        }
        items
    }

    /// `imu.csv`: a board at rest, 100 Hz from 100 s, time in s, rates in °/s, g.
    fn still_log(dir: &tempfile::TempDir, samples: usize) -> PathBuf {
        let text: String = (0..samples)
            .map(|k| format!("{:.2},0,0,0,0,0,1\n", 100.0 + k as f64 * 0.01))
            .collect();
        write(dir, "imu.csv", &text)
    }

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn custom(mapping: &str) -> ImportSpec {
        ImportSpec::parse(mapping).unwrap()
    }

    fn open_err(path: &Path, spec: &ImportSpec) -> String {
        match ImportSource::open(path, spec) {
            Ok(_) => panic!("opened"),
            Err(e) => format!("{e:#}"),
        }
    }

    const XIO_HEADER: &str = "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),\
        Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g),Magnetometer X (uT),\
        Magnetometer Y (uT),Magnetometer Z (uT)";

    #[test]
    fn xio_preset() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            &dir,
            "x.csv",
            &format!(
                "{XIO_HEADER}\n\
                 10.000,1.0,2.0,3.0,0.0,0.0,1.0,20,5,-40\n\
                 10.010,0,0,90,0.5,0,1\n\
                 10.020,0,0,0,0,-0.5,1.0,21,6,-41\n"
            ),
        );
        let spec = preset("xio").unwrap();
        let mut src = ImportSource::open(&p, &spec).unwrap();
        assert_eq!(src.delivery(), Delivery::Lossless);
        assert!((src.rate_hz() - 100.0).abs() < 1e-6);
        assert_eq!(src.expected_samples(), Some(3));
        assert!(src.describe().contains("xio"));
        let items = drain(&mut src);
        let s = samples(&items);
        assert_eq!(s.len(), 3);
        assert_eq!(s.iter().map(|s| s.seq).collect::<Vec<_>>(), [0, 1, 2]);
        assert!((s[1].t_s - 0.01).abs() < 1e-9 && (s[2].t_s - 0.02).abs() < 1e-9);
        // FLU → ours: (−y, x, z).
        let d = 1f64.to_radians();
        assert!((s[0].gyro_body_rad_s - Vector3::new(-2.0 * d, 1.0 * d, 3.0 * d)).norm() < 1e-12);
        assert!(
            (s[0].accel_body_m_s2 - Vector3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2)).norm() < 1e-12
        );
        assert!((s[1].accel_body_m_s2.y - 0.5 * STANDARD_GRAVITY_M_S2).abs() < 1e-12);
        assert!((s[2].accel_body_m_s2.x - 0.5 * STANDARD_GRAVITY_M_S2).abs() < 1e-12);
        assert_eq!(s[0].mag_body_ut, Some(Vector3::new(-5.0, 20.0, -40.0)));
        // The second line's magnetometer cells are missing: no field on that sample.
        assert_eq!(s[1].mag_body_ut, None);
        assert_eq!(s[0].temp_c, None);
        let n = notes(&items);
        assert_eq!(n.len(), 1, "{n:?}");
        assert_eq!(n[0].0, EventLevel::Info);
        assert!(n[0].1.starts_with("imported 3 samples from "), "{}", n[0].1);
        assert!(
            n[0].1.contains("skipped no lines; 0 time jump(s)"),
            "{}",
            n[0].1
        );
    }

    #[test]
    fn xio_without_magnetometer() {
        let dir = tempfile::tempdir().unwrap();
        let header = XIO_HEADER.split(",Magnetometer").next().unwrap();
        let p = write(
            &dir,
            "x.csv",
            &format!("{header}\n0,0,0,0,0,0,1\n0.01,0,0,0,0,0,1\n"),
        );
        let mut src = ImportSource::open(&p, &preset("xio").unwrap()).unwrap();
        let items = drain(&mut src);
        assert!(samples(&items).iter().all(|s| s.mag_body_ut.is_none()));
        assert_eq!(src.summary().left_out, [ColumnGroup::Mag]);
        let n = notes(&items);
        assert_eq!(n[0].0, EventLevel::Info);
        assert!(
            n[0].1
                .ends_with("x.csv: no mag columns in this log; imported without"),
            "{}",
            n[0].1
        );
    }

    #[test]
    fn euroc_preset_keeps_nanoseconds() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            &dir,
            "data.csv",
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],\
             a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n\
             1403636579758555392,-0.099134701513277898,0.14730578886832138,0.02722713633111154,8.1476917083333333,-0.37592158333333331,-2.4026292499999999\n\
             1403636579763555584,0.1,0.2,0.3,9.8,0.1,0.2\n\
             1403636579768555520,0,0,0,9.8,0,0\n",
        );
        let mut src = ImportSource::open(&p, &preset("euroc").unwrap()).unwrap();
        assert!(
            (src.rate_hz() - 1.0 / 5.000_064e-3).abs() < 1e-6,
            "{}",
            src.rate_hz()
        );
        let s = samples(&drain(&mut src));
        assert_eq!(s[0].t_s, 0.0);
        assert_eq!(s[1].t_s, 5_000_192.0 * 1e-9);
        assert_eq!(s[2].t_s, 10_000_128.0 * 1e-9);
        // ADIS16448 x up, y right, z forward → ours (y, z, x).
        assert_eq!(s[1].gyro_body_rad_s, Vector3::new(0.2, 0.3, 0.1));
        assert_eq!(s[1].accel_body_m_s2, Vector3::new(0.1, 0.2, 9.8));
        assert!(s[0].accel_body_m_s2.z > 8.0);
    }

    #[test]
    fn bad_lines_become_notes_with_their_line_numbers() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            &dir,
            "bad.csv",
            "\u{feff}t,gx,gy,gz,ax,ay,az\r\n\
             0.00,0,0,0,0,0,1\r\n\
             0.01,0,0,0,0,0,1,\r\n\
             \r\n\
             0.02,0,0\r\n\
             0.03,0,0,0,abc,0,1\r\n\
             0.04,0,NaN,0,0,0,1\r\n\
             0.05,0,0,0,0,0,1\r\n\
             0.045,0,0,0,0,0,1\r\n\
             0.05,0,0,0,0,0,1\r\n\
             1.25,0,0,0,0,0,1\r\n\
             1.26,0,0,0,0,0,1",
        );
        let spec = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g,rate=100");
        let mut src = ImportSource::open(&p, &spec).unwrap();
        let items = drain(&mut src);
        let s = samples(&items);
        assert_eq!(s.len(), 5);
        assert_eq!(s.iter().map(|s| s.seq).collect::<Vec<_>>(), [0, 1, 2, 3, 4]);
        let n: Vec<String> = notes(&items).into_iter().map(|(_, t)| t).collect();
        let f = p.display().to_string();
        assert_eq!(
            n[..6],
            [
                format!("{f}:5: 3 fields, the mapping needs 7, line skipped"),
                format!("{f}:6: field 5 ('abc') is not a number (accel x), line skipped"),
                format!("{f}:7: NaN in gyro y (field 3), line skipped"),
                format!("{f}:9: time goes backwards (0.045 s after 0.050 s), line skipped"),
                format!("{f}:10: time repeats (0.050 s), line skipped"),
                format!("{f}:11: time jumps 1.200 s (expected 0.010 s): 119 samples missing?"),
            ]
        );
        assert_eq!(
            n[6],
            format!(
                "imported 5 samples from {f}; skipped 5 line(s) (1 too few fields, 1 not a number, \
                 1 NaN or infinite, 1 time backwards, 1 time repeated); 1 time jump(s); mean rate 3.17 Hz"
            )
        );
        // Notes come at their place: the jump note just before the sample after the gap.
        let jump_at = items
            .iter()
            .position(|i| matches!(i, SourceItem::Note { text, .. } if text.contains("jumps")))
            .unwrap();
        assert!(matches!(
            &items[jump_at + 1],
            SourceItem::Sample { reading: Reading::Si(s), .. } if (s.t_s - 1.25).abs() < 1e-9
        ));
        let summary = src.summary();
        assert_eq!(summary.samples, 5);
        assert_eq!(summary.skipped.total(), 5);
        assert_eq!(summary.skipped.get(SkipKind::TimeBackwards), 1);
        assert_eq!(summary.jumps, 1);
        assert_eq!(summary.lines, 12);
    }

    #[test]
    fn one_corrupted_time_costs_its_line_and_nothing_else() {
        // 100 Hz, line 52 says 7.0 s where 0.5 s belongs.
        let dir = tempfile::tempdir().unwrap();
        let mut text = String::new();
        for i in 0..100 {
            let t = if i == 51 { 7.0 } else { i as f64 * 0.01 };
            text.push_str(&format!("{t},0,0,0,0,0,1\n"));
        }
        let p = write(&dir, "glitch.csv", &text);
        let spec = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g,rate=100");
        let mut src = ImportSource::open(&p, &spec).unwrap();
        let items = drain(&mut src);
        let times: Vec<f64> = samples(&items).iter().map(|s| s.t_s).collect();
        assert_eq!(times.len(), 99);
        // Every interval is the nominal one but the one the skipped line leaves.
        let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(
            steps
                .iter()
                .all(|dt| (dt - 0.01).abs() < 1e-9 || (dt - 0.02).abs() < 1e-9)
        );
        assert!((times[98] - 0.99).abs() < 1e-9);
        let summary = src.summary();
        assert_eq!(summary.skipped.get(SkipKind::TimeOutOfLine), 1);
        assert_eq!(summary.skipped.total(), 1);
        assert_eq!((summary.jumps, summary.clock_restarts), (0, 0));
        let n = notes(&items);
        assert!(
            n.iter()
                .any(|(_, t)| t.contains("glitch.csv:52: time out of line: 6.500 s ahead")),
            "{n:#?}"
        );
    }

    #[test]
    fn notes_of_one_kind_are_limited() {
        let dir = tempfile::tempdir().unwrap();
        let mut text = String::from("0,0,0,0,0,0,1\n");
        for i in 1..=50 {
            text.push_str(&format!("{},0,0,0,x,0,1\n", i as f64 * 0.01));
        }
        text.push_str("0.51,0,0,0,0,0,1\n");
        let p = write(&dir, "many.csv", &text);
        let spec = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g,rate=100");
        let mut src = ImportSource::open(&p, &spec).unwrap();
        let items = drain(&mut src);
        let n = notes(&items);
        // 20 notes, "more of the same", the gap the skipped lines leave, the summary.
        assert_eq!(n.len(), NOTES_PER_KIND as usize + 3, "{n:#?}");
        assert!(
            n[NOTES_PER_KIND as usize]
                .1
                .contains("many.csv:22: more of the same (not a number)")
        );
        assert!(
            n[NOTES_PER_KIND as usize + 1]
                .1
                .contains("many.csv:52: time jumps 0.510 s")
        );
        let last = &n.last().unwrap().1;
        assert!(
            last.contains("skipped 50 line(s) (50 not a number)"),
            "{last}"
        );
        assert!(last.contains("30 more line notes not shown"), "{last}");
        assert_eq!(n.last().unwrap().0, EventLevel::Warn);
    }

    #[test]
    fn a_separate_gps_file_is_merged_in_by_time_with_its_sigmas() {
        let dir = tempfile::tempdir().unwrap();
        let log = still_log(&dir, 300);
        let gps = write(
            &dir,
            "gnss.txt",
            "# t lat lon h s_lat s_lon s_h\n100.5 47.0 8.0 400 0.02 0.03 0.05\n\
             101.5 47.00001 8.0 400 0.02 0.03 0.05\nnot a fix\n102.5 47.00002 8.0 400\n\
             200.0 47.00002 8.0 400\n",
        );
        let (src, items) = import_with_gps_file(&log, &gps);
        let fixes = crate::source::common::testing::fix_refs(&items);
        assert_eq!(fixes.len(), 3);
        // On the IMU's own timeline (its first sample at 0 s), between the samples around it.
        assert!((fixes[1].t_s - 1.5).abs() < 0.011, "{}", fixes[1].t_s);
        assert_eq!(fixes[0].accuracy_m, 0.03);
        assert_eq!(
            fixes[2].accuracy_m,
            custom(STILL_LOG_MAP).map.gps_accuracy_m
        );
        let north = place(&fixes)[1].unwrap().y;
        assert!((north - 1.11).abs() < 0.01, "{north} m north");
        let summary = src.summary().to_string();
        assert!(
            summary.contains("3 GPS fixes") && summary.contains("2 GPS line(s) left out"),
            "{summary}"
        );
        let n = notes(&items);
        assert!(
            n.iter().any(|(_, t)| t.contains("gnss.txt:4: not a fix")),
            "{n:#?}"
        );
        assert!(
            n.iter()
                .any(|(_, t)| t.contains("1 after its last (left out); 3 fell within it")),
            "{n:#?}"
        );
        // A log timed by its rate alone cannot place the fixes.
        let e = ImportSource::open(&log, &custom("gyro=2..4:deg/s,accel=5..7:g,rate=100"))
            .unwrap()
            .with_gps_file(&gps)
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("has no time column"), "{e:#}");
        // A log with GPS columns of its own refuses a second stream.
        let with_gps = write(
            &dir,
            "imu_gps.csv",
            "0,0,0,0,0,0,1,47,8,400\n0.01,0,0,0,0,0,1,47,8,400\n",
        );
        let with_columns = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g,gps=8..10");
        let e = ImportSource::open(&with_gps, &with_columns)
            .unwrap()
            .with_gps_file(&gps)
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("has GPS of its own"), "{e:#}");
    }

    #[test]
    fn errors_that_stop_the_import_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let spec = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g");
        let missing = dir.path().join("missing.csv");
        assert!(open_err(&missing, &spec).contains("missing.csv: no such file"));
        assert!(open_err(dir.path(), &spec).contains("is a directory"));

        let p = write(&dir, "h.csv", "# only comments\n\nt,gx,gy,gz,ax,ay,az\n");
        let e = open_err(&p, &spec);
        assert!(e.contains("h.csv: no data lines"), "{e}");

        let p = write(&dir, "s.csv", "1,2\n3,4\n");
        let e = open_err(&p, &spec);
        assert!(
            e.contains("s.csv: every data line was skipped (2 lines: 2 too few fields)"),
            "{e}"
        );
        assert!(e.contains("line 1: 2 fields, the mapping needs 7"), "{e}");

        let named = custom("time=t:s,gyro=[gx,gy,gz]:deg/s,accel=[ax,ay,accel z]:g");
        let p = write(&dir, "n.csv", "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,1\n");
        let e = open_err(&p, &named);
        assert!(
            e.contains("n.csv:2: the mapping does not fit this log"),
            "{e}"
        );
        assert!(
            e.contains("column 'accel z' (accel z) is not in the header (line 1"),
            "{e}"
        );

        let p = write(&dir, "r.csv", "t,gx,gy,gz,ax,ay\n0,0,0,0,0,0,1\n");
        let e = open_err(&p, &spec);
        assert!(
            e.contains("accel z is column 7, but the header (line 1) has 6 fields"),
            "{e}"
        );
    }

    #[test]
    fn a_gps_files_placeholder_is_no_fix_and_its_first_real_fix_is_the_origin() {
        // A receiver prints 0°, 0° before its first fix; then fixes 30 m east of each other.
        let dir = tempfile::tempdir().unwrap();
        let log = still_log(&dir, 400);
        let start = Geodetic {
            lat_deg: -33.9,
            lon_deg: 151.2,
            alt_m: 20.0,
        };
        let east = crate::geodesy::geodetic_at(&start, &Vector3::new(30.0, 0.0, 0.0));
        let gps = write(
            &dir,
            "gnss.txt",
            &format!(
                "100.5 0.0 0.0 0\n101.5 {} {} {}\n102.5 {} {} {}\n",
                start.lat_deg, start.lon_deg, start.alt_m, east.lat_deg, east.lon_deg, east.alt_m
            ),
        );
        let (src, items) = import_with_gps_file(&log, &gps);
        let fixes = crate::source::common::testing::fix_refs(&items);
        assert_eq!(fixes.len(), 3);
        assert_eq!(fixes[0].position, None);
        let placed = place(&fixes);
        assert_eq!(placed[0], None);
        assert_eq!(placed[1], Some(Vector3::zeros()));
        let p = placed[2].unwrap();
        assert!((p - Vector3::new(30.0, 0.0, 0.0)).norm() < 1e-6, "{p}");
        assert!(
            src.summary()
                .to_string()
                .contains("without a plausible position")
        );
    }

    #[test]
    fn gps_columns_give_fixes_when_the_position_changes() {
        let dir = tempfile::tempdir().unwrap();
        let lat0: f64 = 47.0;
        let mut text = String::from("t,gx,gy,gz,ax,ay,az,lat,lon,alt\n");
        for i in 0..30 {
            // A fix every 10 samples, repeated on the lines between.
            let k = (i / 10) as f64;
            text.push_str(&format!(
                "{},0,0,0,0,0,1,{},{},{}\n",
                i as f64 * 0.01,
                lat0 + k * 1e-5,
                8.0 + k * 2e-5,
                500.0 + k
            ));
        }
        let p = write(&dir, "gps.csv", &text);
        let spec = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g,gps=8..10,gps_acc=2.5");
        let items = drain(&mut ImportSource::open(&p, &spec).unwrap());
        let fixes = crate::source::common::testing::fix_refs(&items);
        assert_eq!(fixes.len(), 3);
        // The columns' own latitude, longitude and height; the navigation's frame puts the
        // first at its origin and the others at their ENU offset on the WGS-84 ellipsoid, as
        // an independent implementation gives it (pymap3d 3.x,
        // `geodetic2enu(47.00002, 8.00004, 502, 47, 8, 500)`).
        assert_eq!(
            fixes[2].position,
            Some(Geodetic {
                lat_deg: lat0 + 2e-5,
                lon_deg: 8.0 + 4e-5,
                alt_m: 502.0
            })
        );
        let placed = place(&fixes);
        assert_eq!(placed[0], Some(Vector3::zeros()));
        let p2 = placed[2].unwrap();
        let expected = Vector3::new(3.042_477_811, 2.223_592_842, 1.999_998_887);
        assert!((p2 - expected).norm() < 1e-6, "{p2}");
        assert!((fixes[1].t_s - 0.1).abs() < 1e-9);
        assert_eq!((fixes[1].accuracy_m, fixes[1].satellites), (2.5, 0));
        assert!(fixes[1].nmea.is_empty());
        // The fix comes just before the sample it was read with.
        let at = items
            .iter()
            .position(|i| matches!(i, SourceItem::Gps(f) if (f.t_s - 0.1).abs() < 1e-9))
            .unwrap();
        assert!(
            matches!(&items[at + 1], SourceItem::Sample { reading: Reading::Si(s), .. } if s.seq == 10)
        );
    }

    #[test]
    fn fixed_rate_logs_count_skipped_lines_as_slots() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            &dir,
            "f.txt",
            "0 0 1 0 0 0\n0 0 1 0 0\n0 0 1 0 0 0\n0 0 1 0 0 0\n",
        );
        let spec = custom("rate=50,accel=1..3:g,gyro=4..6:rad/s");
        let mut src = ImportSource::open(&p, &spec).unwrap();
        assert_eq!(src.rate_hz(), 50.0);
        let s = samples(&drain(&mut src));
        let t: Vec<f64> = s.iter().map(|s| s.t_s).collect();
        assert_eq!(t, [0.0, 0.04, 0.06]);
    }

    #[test]
    fn a_single_sample_log_assumes_a_rate() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "one.csv", "0,0,0,0,0,0,1\n");
        let spec = custom("time=1:s,gyro=2..4:deg/s,accel=5..7:g");
        let mut src = ImportSource::open(&p, &spec).unwrap();
        assert_eq!(src.rate_hz(), FALLBACK_RATE_HZ);
        let n = notes(&drain(&mut src));
        assert!(n[0].1.contains("cannot be measured"), "{n:?}");
    }

    /// The fixes' world positions as the navigation places them (about the first).
    fn place(fixes: &[&GpsFix]) -> Vec<Option<Vector3<f64>>> {
        crate::nav::frame::placed(fixes.iter().copied())
    }

    /// The mapping of [`still_log`].
    const STILL_LOG_MAP: &str = "time=1:s,gyro=2..4:deg/s,accel=5..7:g";

    /// [`still_log`] imported with a separate GPS file, drained.
    fn import_with_gps_file(log: &Path, gps: &Path) -> (ImportSource, Vec<SourceItem>) {
        let mut src = ImportSource::open(log, &custom(STILL_LOG_MAP))
            .unwrap()
            .with_gps_file(gps)
            .unwrap();
        let items = drain(&mut src);
        (src, items)
    }

    #[test]
    fn enu_about_the_first_fix() {
        use crate::geodesy::enu_about;
        let o = Geodetic {
            lat_deg: 0.0,
            lon_deg: 179.9999,
            alt_m: 0.0,
        };
        let p = Geodetic {
            lon_deg: -179.9999,
            ..o
        };
        let e = enu_about(&o, &p);
        assert!(
            (e.x - 2e-4f64.to_radians() * normal_radius_m(0.0)).abs() < 1e-6,
            "{e}"
        );
    }
}

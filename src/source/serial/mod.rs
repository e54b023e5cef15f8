//! A live IMU on a serial port, as a [`Source`] ([`Delivery::Live`]): text lines whose layout
//! a [`DecodeLine`] knows, with an optional NMEA GPS on the same port (its lines start with
//! `$`) or on a second one.
//!
//! ```text
//!  reader thread (IMU port) ─┐  lines stamped on one monotonic clock
//!  reader thread (GPS port) ─┴─▶ queue ─▶ next_item: LineProcessor ─▶ SourceItem
//! ```
//!
//! Opening blocks until the device has shown it is there: the first usable sample must come
//! within `silent_timeout` (default 5 s), and without a given rate the rate is measured over
//! the first second of samples (at most two). Nothing read meanwhile is lost: it is delivered
//! first. A wrong port, a silent port and garbage (a wrong baud rate) fail here, clearly.
//!
//! Samples and notes come in sensor-time order; a GPS fix keeps the time its first sentence
//! arrived, so it can be a little older than the samples delivered just before it (see
//! the `imu` module).
//!
//! When the device goes away mid-run (unplugged: the read fails, or the device file goes),
//! `next_item` first delivers everything already received, then the summaries, then returns
//! the error "serial port … went away after … s (… lines): …". Dropping the source stops its
//! threads within one read timeout. `next_item` blocks at most `silent_timeout` (a silent
//! device gives a Warn note each time), so a caller's stop request is honoured.

pub mod clock;
pub mod decode;
pub mod gps;
mod imu;
pub mod lines;
pub mod port;
mod reader;

#[cfg(test)]
mod pty_tests;

use crate::output::EventLevel;
use crate::pipeline::Shutdown;
use crate::sample::RawChannels;
use crate::sample::{Reading, SourceItem};
use crate::source::{Delivery, Source};
use anyhow::{Result, anyhow, bail};
use clock::ArrivalClock;
use crossbeam_channel::{Receiver, RecvTimeoutError, bounded};
use decode::DecodeLine;
use imu::{LineProcessor, ProcessorSettings};
use lines::{FirstLine, LineReader};
use port::{PortSettings, open_port};
use reader::{PortRole, ReaderEvent, ReaderShared, spawn_reader};
use std::collections::VecDeque;
use std::io::Read;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

pub use imu::{SerialStats, TimeSource, TimingStats};

/// Lines queued between the reader threads and the source: about 80 s at 200 Hz, so a
/// consumer that stalls for a while loses nothing.
const LINE_QUEUE: usize = 16_384;
/// Span of samples over which the rate is measured at start, s.
const RATE_MEASURE_SPAN_S: f64 = 1.0;
/// Longest wait for that span, s from the first sample.
const RATE_MEASURE_MAX_S: f64 = 2.0;
/// Poll interval of the start-up loop.
const START_POLL: Duration = Duration::from_millis(20);
/// Longest wait for a line before the run's stop is looked at again.
const STOP_POLL: Duration = Duration::from_millis(100);

/// How to reach the device.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialConfig {
    /// The IMU's port, e.g. `/dev/ttyUSB0`.
    pub port: String,
    pub baud: u32,
    /// A GPS on a second port (`--gps-port`).
    pub gps_port: Option<String>,
    pub gps_baud: u32,
    /// The sample rate, Hz (`--rate`); `None`: measured at start.
    pub rate_hz: Option<f64>,
    /// How long the device may stay silent at start before that is an error (and, later,
    /// between two "no data" notes).
    pub silent_timeout: Duration,
    pub read_timeout: Duration,
    /// Unusable lines in a row before any good one that end the start-up.
    pub max_skipped_at_start: u32,
}

impl SerialConfig {
    pub fn new(port: impl Into<String>) -> Self {
        Self {
            port: port.into(),
            baud: port::DEFAULT_BAUD,
            gps_port: None,
            gps_baud: port::DEFAULT_GPS_BAUD,
            rate_hz: None,
            silent_timeout: Duration::from_secs(5),
            read_timeout: port::DEFAULT_READ_TIMEOUT,
            max_skipped_at_start: 200,
        }
    }
}

/// One port to read, however it was opened.
struct PortToRead<R> {
    role: PortRole,
    name: String,
    path: Option<PathBuf>,
    reader: R,
}

/// The serial IMU source.
pub struct SerialImuSource {
    config: SerialConfig,
    description: String,
    rate_hz: f64,
    clock: ArrivalClock,
    processor: LineProcessor,
    pending: VecDeque<SourceItem>,
    rx: Option<Receiver<ReaderEvent>>,
    stop: Arc<AtomicBool>,
    dropped: Arc<AtomicU64>,
    dropped_reported: u64,
    threads: Vec<JoinHandle<()>>,
    /// The error that ends the run, once everything before it is delivered.
    failed: Option<String>,
    /// Arrival of the latest event from the IMU port, s.
    last_imu_event_s: f64,
    /// The run's stop (Ctrl-C, q), seen between short waits.
    run_stop: Option<Shutdown>,
}

impl SerialImuSource {
    /// Open the port(s), start reading, and wait until the device is there (see the module
    /// doc). `decoder` knows the IMU's line layout.
    pub fn open(config: SerialConfig, decoder: Box<dyn DecodeLine>) -> Result<Self> {
        check_config(&config)?;
        let settings = |baud| PortSettings {
            baud,
            read_timeout: config.read_timeout,
        };
        let imu = open_port(&config.port, &settings(config.baud))?;
        let mut ports = vec![PortToRead {
            role: PortRole::Imu,
            name: config.port.clone(),
            path: Some(PathBuf::from(&config.port)),
            reader: imu,
        }];
        if let Some(gps_port) = &config.gps_port {
            ports.push(PortToRead {
                role: PortRole::Gps,
                name: gps_port.clone(),
                path: Some(PathBuf::from(gps_port)),
                reader: open_port(gps_port, &settings(config.gps_baud))?,
            });
        }
        Self::start(config, decoder, ports)
    }

    /// Start the readers over already opened ports and wait for the device.
    fn start<R: Read + Send + 'static>(
        config: SerialConfig,
        decoder: Box<dyn DecodeLine>,
        ports: Vec<PortToRead<R>>,
    ) -> Result<Self> {
        let clock = ArrivalClock::start();
        let (tx, rx) = bounded(LINE_QUEUE);
        let shared = ReaderShared {
            clock,
            stop: Arc::new(AtomicBool::new(false)),
            dropped: Arc::new(AtomicU64::new(0)),
            tx,
        };
        let processor = LineProcessor::new(
            ProcessorSettings {
                imu_port: config.port.clone(),
                imu_baud: config.baud,
                gps_port: config.gps_port.clone(),
                gps_baud: if config.gps_port.is_some() {
                    config.gps_baud
                } else {
                    config.baud
                },
                max_skipped_at_start: config.max_skipped_at_start,
            },
            decoder,
        );
        let mut source = Self {
            description: String::new(),
            rate_hz: config.rate_hz.unwrap_or(0.0),
            clock,
            processor,
            pending: VecDeque::new(),
            rx: Some(rx),
            stop: shared.stop.clone(),
            dropped: shared.dropped.clone(),
            dropped_reported: 0,
            threads: Vec::new(),
            failed: None,
            last_imu_event_s: 0.0,
            run_stop: None,
            config,
        };
        // From here on, dropping `source` (an error return) stops the threads already started.
        for p in ports {
            let lines = LineReader::new(p.reader, FirstLine::Discard);
            let handle = spawn_reader(p.role, &p.name, p.path, lines, shared.clone())
                .map_err(|e| anyhow!("cannot start a reader thread for {}: {e}", p.name))?;
            source.threads.push(handle);
        }
        drop(shared);
        source.wait_for_device()?;
        source.description = source.describe_now();
        Ok(source)
    }

    /// Block until the first sample (and, without a given rate, the rate) is known.
    fn wait_for_device(&mut self) -> Result<()> {
        let silent_s = self.config.silent_timeout.as_secs_f64();
        let port = self.config.port.clone();
        let mut first_data_s: Option<f64> = None;
        loop {
            let now_s = self.clock.now_s();
            if let Some((first_s, last_s)) = self.processor.sample_arrivals_s() {
                let samples = self.processor.samples();
                let rate = match self.config.rate_hz {
                    Some(rate_hz) => Some((rate_hz, false)),
                    None if samples >= 2
                        && (last_s - first_s >= RATE_MEASURE_SPAN_S
                            || now_s - first_s >= RATE_MEASURE_MAX_S) =>
                    {
                        self.processor.measured_rate_hz().map(|r| (r, true))
                    }
                    None => None,
                };
                if let Some((rate_hz, measured)) = rate {
                    self.rate_hz = rate_hz;
                    self.processor
                        .adopt_rate(rate_hz, measured, &mut self.pending);
                    return Ok(());
                }
                if now_s - first_s > silent_s {
                    bail!(
                        "only {samples} usable line(s) from {port} in {silent_s:.1} s: the rate \
                         cannot be measured (is the device sending steadily?)"
                    );
                }
            } else if let Some(first_s) = first_data_s {
                if now_s - first_s > silent_s {
                    let s = self.processor.stats();
                    bail!(
                        "data from {port} but no usable IMU line in {silent_s:.1} s ({} skipped, \
                         {} headers): check the baud rate ({}) and the column mapping",
                        s.skipped,
                        s.headers,
                        self.config.baud
                    );
                }
            } else if now_s > silent_s {
                bail!(
                    "no data from {port} in {silent_s:.1} s: wrong baud rate or device not \
                     sending? ({} baud now)",
                    self.config.baud
                );
            }
            let Some(rx) = &self.rx else {
                bail!("serial source for {port} has no reader");
            };
            match rx.recv_timeout(START_POLL) {
                Ok(event) => {
                    if event_role(&event) == PortRole::Imu {
                        first_data_s.get_or_insert(now_s);
                        self.last_imu_event_s = now_s;
                    }
                    if let Err(message) = self.processor.handle(event, &mut self.pending) {
                        bail!(message);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    bail!("the reader of {port} ended without a word")
                }
            }
        }
    }

    fn describe_now(&self) -> String {
        let time = match self.processor.time_source() {
            Some(TimeSource::Device) => "time from the device clock",
            _ => "time from line arrival",
        };
        let gps = match &self.config.gps_port {
            Some(p) => format!(", GPS on {p} at {} baud", self.config.gps_baud),
            None => String::new(),
        };
        format!(
            "serial IMU {} at {} baud, {:.1} Hz, {time}{gps}",
            self.config.port, self.config.baud, self.rate_hz
        )
    }

    /// What the source counted so far, with the timing (rate, arrival jitter, clock drift).
    pub fn stats(&self) -> SerialStats {
        let mut stats = self.processor.stats();
        stats.dropped_lines = self.dropped.load(Ordering::Relaxed);
        stats
    }

    /// A note of the source's own, on the processor's timeline (after everything so far).
    fn note_now(&mut self, level: EventLevel, text: String) {
        let t_s = self.processor.now_t_s();
        self.pending
            .push_back(SourceItem::Note { t_s, level, text });
    }
}

/// Which port an event is from.
fn event_role(event: &ReaderEvent) -> PortRole {
    match event {
        ReaderEvent::Line { role, .. }
        | ReaderEvent::Discarded { role, .. }
        | ReaderEvent::Gone { role, .. } => *role,
    }
}

fn check_config(config: &SerialConfig) -> Result<()> {
    if let Some(rate_hz) = config.rate_hz
        && !(rate_hz.is_finite() && rate_hz > 0.0)
    {
        bail!("the sample rate must be a positive number of Hz, not {rate_hz}");
    }
    if config.baud == 0 || config.gps_baud == 0 {
        bail!("the baud rate must be positive");
    }
    if config.gps_port.as_deref() == Some(config.port.as_str()) {
        bail!(
            "the GPS port is the IMU port ({}): leave --gps-port out, NMEA on the IMU port is read anyway",
            config.port
        );
    }
    Ok(())
}

impl Source for SerialImuSource {
    fn describe(&self) -> String {
        self.description.clone()
    }

    fn delivery(&self) -> Delivery {
        Delivery::Live
    }

    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    fn expected_samples(&self) -> Option<u64> {
        None
    }

    fn watch_stop(&mut self, stop: &Shutdown) {
        self.run_stop = Some(stop.clone());
    }

    fn stopped(&mut self) -> Vec<SourceItem> {
        self.closing_notes()
    }

    /// Decided from the first sample, which opening has already read (and holds).
    fn raw_channels(&self) -> RawChannels {
        let first = self.pending.iter().find_map(|item| match item {
            SourceItem::Sample {
                reading: Reading::Si(s),
                ..
            } => Some(s),
            _ => None,
        });
        RawChannels {
            ticks: false,
            temperature: first.is_some_and(|s| s.temp_c.is_some()),
            magnetometer: first.is_some_and(|s| s.mag_body_ut.is_some()),
        }
    }

    fn next_item(&mut self) -> Result<Option<SourceItem>> {
        loop {
            if let Some(item) = self.pending.pop_front() {
                return Ok(Some(item));
            }
            if let Some(message) = &self.failed {
                return Err(anyhow!(message.clone()));
            }
            let dropped = self.dropped.load(Ordering::Relaxed);
            if dropped != self.dropped_reported {
                let new = dropped - self.dropped_reported;
                self.dropped_reported = dropped;
                self.note_now(
                    EventLevel::Warn,
                    format!(
                        "{new} lines from the serial port dropped ({dropped} in all): the \
                         consumer fell more than {LINE_QUEUE} lines behind"
                    ),
                );
                continue;
            }
            if self.run_stop.as_ref().is_some_and(Shutdown::stop_requested) {
                return Ok(None);
            }
            let Some(rx) = &self.rx else {
                return Err(anyhow!("serial source for {} is closed", self.config.port));
            };
            // Short waits, so that a stop is seen at once even while the device is silent.
            match rx.recv_timeout(STOP_POLL.min(self.config.silent_timeout)) {
                Ok(event) => {
                    if event_role(&event) == PortRole::Imu {
                        self.last_imu_event_s = self.clock.now_s();
                    }
                    if let Err(message) = self.processor.handle(event, &mut self.pending) {
                        self.failed = Some(message);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    self.processor.finish(&mut self.pending);
                    self.failed = Some(format!(
                        "the reader of serial port {} ended without a word",
                        self.config.port
                    ));
                }
            }
            let silent_s = self.clock.now_s() - self.last_imu_event_s;
            if self.failed.is_none() && silent_s >= self.config.silent_timeout.as_secs_f64() {
                // Said once per silent_timeout.
                self.last_imu_event_s = self.clock.now_s();
                self.note_now(
                    EventLevel::Warn,
                    format!(
                        "no data from {} for {silent_s:.1} s (still waiting)",
                        self.config.port
                    ),
                );
            }
        }
    }
}

impl SerialImuSource {
    fn closing_notes(&mut self) -> Vec<SourceItem> {
        self.processor.finish(&mut self.pending);
        self.pending.drain(..).collect()
    }
}

impl Drop for SerialImuSource {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Without a receiver a reader blocked on a full queue gives up at once.
        self.rx = None;
        for handle in self.threads.drain(..) {
            let _ = handle.join();
        }
    }
}

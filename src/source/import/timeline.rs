//! The time checks every SI source shares (the file import and the live serial source): device
//! times in, sensor time (seconds since the first sample) out, with the faults a log or a
//! device clock can have caught and counted.
//!
//! - A time that is not finite, that repeats the previous one or goes back before it: the
//!   sample is skipped (the navigation integrates over the interval, so it cannot take a zero
//!   or negative one).
//! - An interval longer than [`HOLD_FACTOR`] nominal periods: the sample is *held* until the
//!   next one decides. If the next follows it, the interval is real: both are kept, and a gap
//!   over [`JUMP_FACTOR`] periods is warned of (samples were probably lost; the navigation
//!   bridges the gap). If the next does not follow it, the held time was out of line — one
//!   mistyped or corrupted time — and only that sample is skipped; without the hold, the
//!   navigation would integrate across a false gap and the good times after it would look like
//!   steps back. Where the nominal period is known from the start (an import), the first
//!   sample is held the same way: the log's time starts where two first times agree.
//! - A run of [`RESTART_CONFIRM`] samples that all lie well behind the last kept time and rise
//!   among themselves: the clock restarted (an Arduino's `micros()` wraps every 71.6 min; two
//!   logs appended). Sensor time goes on from the last kept sample instead of the rest of the
//!   log being skipped; the run's first samples stay skipped.
//!
//! The nominal period is the given rate's, or the median of the first [`WARMUP_INTERVALS`]
//! intervals (a median ignores the odd jump among them). Statistics — rate, jitter (standard
//! deviation and largest deviation of the intervals from the nominal period, gaps excluded),
//! gaps — come from [`Timeline::stats`].

use super::skip::SkipKind;
use crate::source::common::RunningStats;
use std::fmt;

/// A gap longer than this many nominal periods is reported as a jump.
pub const JUMP_FACTOR: f64 = 5.0;
/// A sample whose interval exceeds this many nominal periods is held until the next one says
/// whether its time is right: small enough that a time a few periods ahead is caught (it
/// would make the good samples after it look like steps back), large enough that jitter
/// rarely delays a sample.
pub const HOLD_FACTOR: f64 = 1.5;
/// Intervals the nominal period is estimated from when no rate is given.
pub const WARMUP_INTERVALS: usize = 50;
/// Consecutive samples behind the last kept time (rising among themselves) that are taken as
/// a clock restart.
pub const RESTART_CONFIRM: u64 = 5;
/// A restart must go back by more than this many nominal periods (a small step back is a
/// glitch, and its samples are skipped until time passes the last kept one again).
const RESTART_MIN_PERIODS: f64 = 10.0;
/// A gap before the last sample of the data, which no later sample can confirm, is taken as
/// real up to this many nominal periods (samples lost) and as a corrupted time beyond.
pub const LAST_GAP_PERIODS: f64 = 1e4;
/// Times closer than this are the same time, s.
const SAME_TIME_S: f64 = 1e-9;

/// Seconds with at least three and at most six decimals: "12.340", "0.0025".
pub fn secs(x: f64) -> String {
    let mut s = format!("{x:.6}");
    if s.contains('.') {
        while s.ends_with('0') && s.len() - s.find('.').map_or(0, |p| p + 1) > 3 {
            s.pop();
        }
    }
    s
}

/// A sample that is kept but worth a warning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeEvent {
    /// A forward gap of `gap_s` where `expected_s` was nominal.
    Jump { gap_s: f64, expected_s: f64 },
    /// Gaps found among the warm-up samples once the nominal period was known.
    EarlyJumps {
        count: u64,
        /// Intervals they were found among (the warm-up, or fewer when a rate came first).
        among: usize,
        largest_gap_s: f64,
        expected_s: f64,
    },
    /// The clock went back by `back_s` and ran on; this sample continues the sensor time, the
    /// `skipped` before it (already reported as going backwards) were dropped.
    Restart { back_s: f64, skipped: u64 },
}

impl fmt::Display for TimeEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            TimeEvent::Jump { gap_s, expected_s } => {
                let missing = ((gap_s / expected_s).round() - 1.0).max(1.0);
                write!(
                    f,
                    "time jumps {} s (expected {} s): {missing:.0} samples missing?",
                    secs(gap_s),
                    secs(expected_s)
                )
            }
            TimeEvent::EarlyJumps {
                count,
                among,
                largest_gap_s,
                expected_s,
            } => write!(
                f,
                "time jumped {count} time(s) among the first {} samples (largest gap {} s, \
                 expected {} s): samples missing?",
                among + 1,
                secs(largest_gap_s),
                secs(expected_s)
            ),
            TimeEvent::Restart { back_s, skipped } => write!(
                f,
                "time went back {} s and runs on from there: taken as a restart of the device clock \
                 (a counter that wrapped, a reset, or a second log); sensor time continues, the \
                 {skipped} line(s) before this one were skipped",
                secs(back_s)
            ),
        }
    }
}

/// Why a time cannot be used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeSkip {
    /// `t_s` (sensor time) before the last kept sample's `last_s`.
    Backwards {
        t_s: f64,
        last_s: f64,
    },
    /// The same time as the last kept sample.
    Repeated {
        t_s: f64,
    },
    NotFinite,
    /// A held time `ahead_s` beyond the last kept sample, which the next sample did not follow
    /// (it followed the sample before), or which was the last of the data.
    OutOfLine {
        ahead_s: f64,
        expected_s: f64,
    },
    /// A first time `apart_s` away from the next one, where one period was expected.
    FirstUnconfirmed {
        apart_s: f64,
        expected_s: f64,
    },
}

impl TimeSkip {
    pub fn kind(&self) -> SkipKind {
        match self {
            TimeSkip::Backwards { .. } => SkipKind::TimeBackwards,
            TimeSkip::Repeated { .. } => SkipKind::TimeRepeated,
            TimeSkip::NotFinite => SkipKind::NotFinite,
            TimeSkip::OutOfLine { .. } | TimeSkip::FirstUnconfirmed { .. } => {
                SkipKind::TimeOutOfLine
            }
        }
    }
}

impl fmt::Display for TimeSkip {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            TimeSkip::Backwards { t_s, last_s } => write!(
                f,
                "time goes backwards ({} s after {} s)",
                secs(t_s),
                secs(last_s)
            ),
            TimeSkip::Repeated { t_s } => write!(f, "time repeats ({} s)", secs(t_s)),
            TimeSkip::NotFinite => f.write_str("time is NaN or infinite"),
            TimeSkip::OutOfLine {
                ahead_s,
                expected_s,
            } => write!(
                f,
                "time out of line: {} s ahead of the sample before (expected {} s), and the next \
                 sample does not follow it",
                secs(ahead_s),
                secs(expected_s)
            ),
            TimeSkip::FirstUnconfirmed {
                apart_s,
                expected_s,
            } => write!(
                f,
                "time out of line: {} s from the next line's (expected {} s); the log's time \
                 starts where two times agree",
                secs(apart_s),
                secs(expected_s)
            ),
        }
    }
}

/// What to do with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeVerdict {
    /// Use it at sensor time `t_s`; `event` is worth a warning.
    Keep {
        t_s: f64,
        event: Option<TimeEvent>,
    },
    Skip(TimeSkip),
    /// Its time jumps ahead: hold the sample back; the next check says what becomes of it
    /// ([`Checked::held`]).
    Hold,
}

/// What became of a sample whose time is settled: of a held one, decided by the sample after
/// it (and, from [`HoldingTimeline::check`], of any sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeldFate {
    /// The interval was real: use the held sample at `t_s` (before the current one), with
    /// `event` (a jump's warning, for a gap).
    Keep {
        t_s: f64,
        event: Option<TimeEvent>,
    },
    Skip(TimeSkip),
}

/// The answer of [`Timeline::check`]: the verdict on this sample and, when one was held back,
/// the fate of that one — which comes first in the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checked {
    pub held: Option<HeldFate>,
    pub verdict: TimeVerdict,
}

impl From<TimeVerdict> for Checked {
    fn from(verdict: TimeVerdict) -> Self {
        Checked {
            held: None,
            verdict,
        }
    }
}

/// What a timeline has seen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimelineStats {
    /// Samples kept.
    pub samples: u64,
    pub skipped_backwards: u64,
    pub skipped_repeated: u64,
    pub skipped_not_finite: u64,
    /// Held times ahead that the next sample did not follow.
    pub skipped_out_of_line: u64,
    /// Forward gaps beyond [`JUMP_FACTOR`] periods.
    pub jumps: u64,
    pub clock_restarts: u64,
    /// Sensor time of the last kept sample (the first is at 0), s.
    pub duration_s: f64,
    /// Kept samples per second of sensor time.
    pub mean_rate_hz: Option<f64>,
    pub nominal_period_s: Option<f64>,
    /// Mean and standard deviation of the intervals, gaps excluded, s.
    pub interval_mean_s: Option<f64>,
    pub interval_std_s: Option<f64>,
    /// Largest |interval − nominal period|, gaps excluded, s.
    pub max_interval_error_s: Option<f64>,
    /// Largest interval, gaps included, s.
    pub largest_interval_s: Option<f64>,
}

impl fmt::Display for TimelineStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} samples over {} s",
            self.samples,
            secs(self.duration_s)
        )?;
        if let Some(r) = self.mean_rate_hz {
            write!(f, ", {r:.2} Hz")?;
        }
        if let (Some(sd), Some(max)) = (self.interval_std_s, self.max_interval_error_s) {
            write!(
                f,
                ", interval jitter {:.1} µs rms (max {:.1} µs)",
                sd * 1e6,
                max * 1e6
            )?;
        }
        if self.jumps > 0 {
            write!(f, ", {} time jump(s)", self.jumps)?;
        }
        if self.clock_restarts > 0 {
            write!(f, ", {} clock restart(s)", self.clock_restarts)?;
        }
        Ok(())
    }
}

/// What [`Timeline::finish`] has to say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finished {
    /// The fate of a sample still held (see [`Timeline::finish`]).
    pub held: Option<HeldFate>,
    /// Gaps found among the warm-up samples, if the data ended during the warm-up.
    pub event: Option<TimeEvent>,
}

/// A sample held back because its time jumps ahead of the last kept one.
#[derive(Debug, Clone, Copy)]
struct Held {
    t_s: f64,
    gap_s: f64,
}

/// A run of samples behind the last kept time, perhaps a clock restart.
#[derive(Debug, Clone, Copy)]
struct Behind {
    first_device_s: f64,
    last_device_s: f64,
    count: u64,
}

/// Interval statistics: running mean and variance, the largest error and interval.
#[derive(Debug, Clone, Copy, Default)]
struct Intervals {
    stats: RunningStats,
    max_error: f64,
    largest: f64,
}

impl Intervals {
    fn add(&mut self, dt: f64, nominal: f64) {
        self.stats.push(dt);
        self.max_error = self.max_error.max((dt - nominal).abs());
    }
}

/// Sensor time from device time, with the checks in the module documentation.
#[derive(Debug, Clone)]
pub struct Timeline {
    nominal_s: Option<f64>,
    first_device_s: Option<f64>,
    /// Added to device − first after clock restarts.
    offset_s: f64,
    last_t_s: f64,
    /// Intervals before the nominal period is known.
    warmup: Vec<f64>,
    behind: Option<Behind>,
    held: Option<Held>,
    /// The first device time, until the next one confirms it (nominal period known).
    first_candidate: Option<f64>,
    /// Sample slots since the last kept sample that came to nothing (lines skipped for their
    /// values or their time): the gap they leave is expected, not held.
    skipped_slots: u64,
    intervals: Intervals,
    stats: TimelineStats,
}

impl Timeline {
    /// `nominal_rate_hz`: the rate the samples should come at, if known; else it is estimated.
    pub fn new(nominal_rate_hz: Option<f64>) -> Self {
        let nominal_s = nominal_rate_hz
            .filter(|r| r.is_finite() && *r > 0.0)
            .map(|r| 1.0 / r);
        Timeline {
            nominal_s,
            first_device_s: None,
            offset_s: 0.0,
            last_t_s: 0.0,
            warmup: Vec::new(),
            behind: None,
            held: None,
            first_candidate: None,
            skipped_slots: 0,
            intervals: Intervals::default(),
            stats: TimelineStats::default(),
        }
    }

    /// The nominal period, given or (after the warm-up) estimated, s.
    pub fn nominal_period_s(&self) -> Option<f64> {
        self.nominal_s
    }

    /// The sensor time a device time corresponds to (for events beside the samples, such as a
    /// GPS file's fixes); `None` before the first sample.
    pub fn sensor_time(&self, device_t_s: f64) -> Option<f64> {
        self.first_device_s
            .map(|first| device_t_s - first + self.offset_s)
    }

    /// Check one sample's device time (s, any origin).
    pub fn check(&mut self, device_t_s: f64) -> Checked {
        if !device_t_s.is_finite() {
            self.stats.skipped_not_finite += 1;
            self.skipped_slots += 1;
            return TimeVerdict::Skip(TimeSkip::NotFinite).into();
        }
        let Some(first) = self.first_device_s else {
            return self.first(device_t_s);
        };
        let t_s = device_t_s - first + self.offset_s;
        if !t_s.is_finite() {
            // Finite, but so far from the first time that the difference overflows.
            self.stats.skipped_not_finite += 1;
            self.skipped_slots += 1;
            return TimeVerdict::Skip(TimeSkip::NotFinite).into();
        }
        let dt = t_s - self.last_t_s;
        // Below a nanosecond a difference is rounding of the log's decimals, not time.
        if dt.abs() < SAME_TIME_S {
            self.stats.skipped_repeated += 1;
            return TimeVerdict::Skip(TimeSkip::Repeated { t_s }).into();
        }
        let Some(held) = self.held.take() else {
            return self.unheld(device_t_s, t_s, dt).into();
        };
        let nominal = self.period_guess();
        let after_held_s = t_s - held.t_s;
        if after_held_s >= SAME_TIME_S && after_held_s <= JUMP_FACTOR * nominal {
            // This sample follows the held one: the gap was real. Both are kept, in order.
            let held = self.jump_kept(held, nominal);
            let this_event = self.interval(after_held_s);
            return Checked {
                held: Some(held),
                verdict: self.keep(t_s, this_event),
            };
        }
        // It does not: the held time was out of line. This sample is judged on its own.
        Checked {
            held: Some(self.out_of_line(held)),
            verdict: self.unheld(device_t_s, t_s, dt),
        }
    }

    /// The first samples. Without a nominal period the first time is the origin at once; with
    /// one, it waits for the next: if that follows it, both are kept; if not, the first is
    /// skipped and the next waits in its place.
    fn first(&mut self, device_t_s: f64) -> Checked {
        let Some(nominal) = self.nominal_s else {
            self.start_at(device_t_s);
            return TimeVerdict::Keep {
                t_s: 0.0,
                event: None,
            }
            .into();
        };
        let Some(candidate) = self.first_candidate.take() else {
            self.first_candidate = Some(device_t_s);
            return TimeVerdict::Hold.into();
        };
        let apart_s = device_t_s - candidate;
        if apart_s.abs() < SAME_TIME_S {
            self.first_candidate = Some(candidate);
            self.stats.skipped_repeated += 1;
            return TimeVerdict::Skip(TimeSkip::Repeated { t_s: 0.0 }).into();
        }
        // Lines skipped between them (unreadable values) widen what counts as agreeing.
        if apart_s > 0.0 && apart_s <= (JUMP_FACTOR + self.skipped_slots as f64) * nominal {
            self.start_at(candidate);
            let event = self.interval(apart_s);
            return Checked {
                held: Some(HeldFate::Keep {
                    t_s: 0.0,
                    event: None,
                }),
                verdict: self.keep(apart_s, event),
            };
        }
        self.stats.skipped_out_of_line += 1;
        self.first_candidate = Some(device_t_s);
        Checked {
            held: Some(HeldFate::Skip(TimeSkip::FirstUnconfirmed {
                apart_s: apart_s.abs(),
                expected_s: nominal,
            })),
            verdict: TimeVerdict::Hold,
        }
    }

    /// The sample at `device_t_s` is the origin of sensor time (0 s).
    fn start_at(&mut self, device_t_s: f64) {
        self.first_device_s = Some(device_t_s);
        self.stats.samples = 1;
    }

    /// A held sample whose interval is real: kept, with a jump's warning for a gap.
    fn jump_kept(&mut self, held: Held, nominal: f64) -> HeldFate {
        self.intervals.largest = self.intervals.largest.max(held.gap_s);
        let event = if held.gap_s > JUMP_FACTOR * nominal {
            self.stats.jumps += 1;
            Some(TimeEvent::Jump {
                gap_s: held.gap_s,
                expected_s: nominal,
            })
        } else {
            self.intervals.add(held.gap_s, nominal);
            None
        };
        self.keep(held.t_s, None);
        HeldFate::Keep {
            t_s: held.t_s,
            event,
        }
    }

    /// A held sample whose time was out of line: skipped.
    fn out_of_line(&mut self, held: Held) -> HeldFate {
        self.stats.skipped_out_of_line += 1;
        self.skipped_slots += 1;
        HeldFate::Skip(TimeSkip::OutOfLine {
            ahead_s: held.gap_s,
            expected_s: self.period_guess(),
        })
    }

    /// The verdict on a sample when none is held.
    fn unheld(&mut self, device_t_s: f64, t_s: f64, dt: f64) -> TimeVerdict {
        if dt < 0.0 {
            return self.behind(device_t_s, t_s);
        }
        self.behind = None;
        if self
            .nominal_s
            .is_some_and(|nominal| dt > (HOLD_FACTOR + self.skipped_slots as f64) * nominal)
        {
            self.held = Some(Held { t_s, gap_s: dt });
            return TimeVerdict::Hold;
        }
        let event = self.interval(dt);
        self.keep(t_s, event)
    }

    /// A line that would have been a sample was skipped before its time was looked at (its
    /// values could not be read): the next interval may be a period longer.
    pub fn slot_skipped(&mut self) {
        self.skipped_slots += 1;
    }

    fn keep(&mut self, t_s: f64, event: Option<TimeEvent>) -> TimeVerdict {
        self.skipped_slots = 0;
        self.last_t_s = t_s;
        self.stats.samples += 1;
        TimeVerdict::Keep { t_s, event }
    }

    /// The period to assume where none is known yet.
    /// (A median of fewer than three warm-up intervals is no estimate: one corrupted time
    /// among them would be taken for the period, and a restart behind it never seen.)
    fn period_guess(&self) -> f64 {
        self.nominal_s
            .or_else(|| {
                (self.warmup.len() >= 3)
                    .then(|| median(&self.warmup))
                    .flatten()
            })
            .unwrap_or(1e-2)
    }

    fn behind(&mut self, device_t_s: f64, t_s: f64) -> TimeVerdict {
        let run = match self.behind {
            Some(b) if device_t_s > b.last_device_s => Behind {
                last_device_s: device_t_s,
                count: b.count + 1,
                ..b
            },
            _ => Behind {
                first_device_s: device_t_s,
                last_device_s: device_t_s,
                count: 1,
            },
        };
        self.behind = Some(run);
        let period = self.period_guess();
        let first = self.first_device_s.unwrap_or(device_t_s);
        let run_start_t = run.first_device_s - first + self.offset_s;
        let back_s = self.last_t_s - run_start_t;
        if run.count >= RESTART_CONFIRM && back_s > RESTART_MIN_PERIODS * period {
            // Map the run's first sample to one period after the last kept one.
            let offset_s = self.offset_s + self.last_t_s + period - run_start_t;
            let restarted_t_s = device_t_s - first + offset_s;
            // (At absurd magnitudes a period vanishes in rounding: then it stays a skip.)
            if restarted_t_s.is_finite() && restarted_t_s - self.last_t_s >= SAME_TIME_S {
                self.offset_s = offset_s;
                self.behind = None;
                self.stats.clock_restarts += 1;
                let event = TimeEvent::Restart {
                    back_s,
                    skipped: run.count - 1,
                };
                return self.keep(restarted_t_s, Some(event));
            }
        }
        self.stats.skipped_backwards += 1;
        self.skipped_slots += 1;
        TimeVerdict::Skip(TimeSkip::Backwards {
            t_s,
            last_s: self.last_t_s,
        })
    }

    /// Account for one forward interval; a jump's event.
    fn interval(&mut self, dt: f64) -> Option<TimeEvent> {
        self.intervals.largest = self.intervals.largest.max(dt);
        let Some(nominal) = self.nominal_s else {
            self.warmup.push(dt);
            if self.warmup.len() >= WARMUP_INTERVALS {
                return self.end_warmup();
            }
            return None;
        };
        if dt > JUMP_FACTOR * nominal {
            self.stats.jumps += 1;
            Some(TimeEvent::Jump {
                gap_s: dt,
                expected_s: nominal,
            })
        } else {
            self.intervals.add(dt, nominal);
            None
        }
    }

    /// Take a rate learnt after the first samples (a live source measures or is told it a
    /// little later) as the nominal one, unless one is known already; the warm-up intervals so
    /// far are sorted against it. Returns the gaps found among them, if any.
    pub fn adopt_rate_hz(&mut self, rate_hz: f64) -> Option<TimeEvent> {
        if self.nominal_s.is_some() || !(rate_hz.is_finite() && rate_hz > 0.0) {
            return None;
        }
        self.sort_warmup(1.0 / rate_hz)
    }

    /// Fix the nominal period from the warm-up intervals and sort them into gaps and jitter.
    fn end_warmup(&mut self) -> Option<TimeEvent> {
        let nominal = median(&self.warmup)?;
        self.sort_warmup(nominal)
    }

    /// Adopt `nominal` (s) and sort the warm-up intervals into gaps and jitter.
    fn sort_warmup(&mut self, nominal: f64) -> Option<TimeEvent> {
        self.nominal_s = Some(nominal);
        let sorted = self.warmup.len();
        let (mut count, mut largest) = (0, 0.0f64);
        for &dt in &self.warmup {
            if dt > JUMP_FACTOR * nominal {
                count += 1;
                largest = largest.max(dt);
            } else {
                self.intervals.add(dt, nominal);
            }
        }
        self.warmup = Vec::new();
        self.stats.jumps += count;
        (count > 0).then_some(TimeEvent::EarlyJumps {
            count,
            among: sorted,
            largest_gap_s: largest,
            expected_s: nominal,
        })
    }

    /// At the end of the data: settle the nominal period if the warm-up never completed, and
    /// report gaps found then. Nothing follows a sample still held: it is kept after a gap
    /// that lost samples can explain, skipped after one that cannot ([`LAST_GAP_PERIODS`]).
    pub fn finish(&mut self) -> Finished {
        // A log of one sample: nothing can confirm its time, and nothing contradicts it.
        if let Some(candidate) = self.first_candidate.take() {
            self.start_at(candidate);
            return Finished {
                held: Some(HeldFate::Keep {
                    t_s: 0.0,
                    event: None,
                }),
                event: None,
            };
        }
        let held = self.held.take().map(|h| {
            let nominal = self.period_guess();
            if h.gap_s <= LAST_GAP_PERIODS * nominal {
                self.jump_kept(h, nominal)
            } else {
                self.out_of_line(h)
            }
        });
        let event = if self.nominal_s.is_none() && !self.warmup.is_empty() {
            self.end_warmup()
        } else {
            None
        };
        Finished { held, event }
    }

    pub fn stats(&self) -> TimelineStats {
        let mut s = self.stats;
        // Warm-up intervals not yet sorted: settle them on a copy.
        let settled;
        let this = if self.nominal_s.is_none() && !self.warmup.is_empty() {
            let mut copy = self.clone();
            copy.end_warmup();
            s.jumps = copy.stats.jumps;
            settled = copy;
            &settled
        } else {
            self
        };
        s.duration_s = this.last_t_s;
        s.nominal_period_s = this.nominal_s;
        if s.samples > 1 && this.last_t_s > 0.0 {
            s.mean_rate_hz = Some((s.samples - 1) as f64 / this.last_t_s);
        }
        let iv = &this.intervals;
        if let Some(mean) = iv.stats.mean() {
            s.interval_mean_s = Some(mean);
            s.interval_std_s = Some(iv.stats.std_dev().unwrap_or(0.0));
            s.max_interval_error_s = Some(iv.max_error);
        }
        if s.samples > 1 {
            s.largest_interval_s = Some(iv.largest);
        }
        s
    }
}

/// A payload with the fate of its time: kept at a sensor time, or skipped.
pub type Settled<T> = (T, HeldFate);

/// A [`Timeline`] that holds the payload of the sample it holds back, so that no source keeps
/// a held sample of its own: each check hands back, in data order (the held one first), the
/// payloads whose time is now settled.
#[derive(Debug, Clone)]
pub struct HoldingTimeline<T> {
    timeline: Timeline,
    held: Option<T>,
}

impl<T> HoldingTimeline<T> {
    /// As [`Timeline::new`].
    pub fn new(nominal_rate_hz: Option<f64>) -> Self {
        HoldingTimeline {
            timeline: Timeline::new(nominal_rate_hz),
            held: None,
        }
    }

    /// The checks and their statistics.
    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// As [`Timeline::slot_skipped`].
    pub fn slot_skipped(&mut self) {
        self.timeline.slot_skipped();
    }

    /// As [`Timeline::adopt_rate_hz`].
    pub fn adopt_rate_hz(&mut self, rate_hz: f64) -> Option<TimeEvent> {
        self.timeline.adopt_rate_hz(rate_hz)
    }

    /// Check one sample's device time (s, any origin), `payload` the sample: the payloads
    /// settled by it — the one held before, then this one unless it is held in turn.
    pub fn check(&mut self, device_t_s: f64, payload: T) -> [Option<Settled<T>>; 2] {
        let checked = self.timeline.check(device_t_s);
        let held = checked
            .held
            .and_then(|fate| Some((self.held.take()?, fate)));
        let this = match checked.verdict {
            TimeVerdict::Keep { t_s, event } => Some((payload, HeldFate::Keep { t_s, event })),
            TimeVerdict::Skip(why) => Some((payload, HeldFate::Skip(why))),
            TimeVerdict::Hold => {
                self.held = Some(payload);
                None
            }
        };
        [held, this]
    }

    /// The end of the data ([`Timeline::finish`]): the payload still held, settled, and the
    /// warm-up's event.
    pub fn finish(&mut self) -> (Option<Settled<T>>, Option<TimeEvent>) {
        let end = self.timeline.finish();
        let held = end.held.and_then(|fate| Some((self.held.take()?, fate)));
        (held, end.event)
    }
}

/// The median of the positive values.
fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The nominal period of a series of times: the median of its first [`WARMUP_INTERVALS`]
/// positive intervals (for a source that reads ahead).
pub fn estimate_period_s(times_s: &[f64]) -> Option<f64> {
    let dts: Vec<f64> = times_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|dt| dt.is_finite() && *dt > 0.0)
        .take(WARMUP_INTERVALS)
        .collect();
    median(&dts)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sample kept at once (no sample was held before it).
    fn kept(c: Checked) -> (f64, Option<TimeEvent>) {
        assert_eq!(c.held, None);
        match c.verdict {
            TimeVerdict::Keep { t_s, event } => (t_s, event),
            TimeVerdict::Skip(s) => panic!("skipped: {s}"),
            TimeVerdict::Hold => panic!("held"),
        }
    }

    /// Feed good times; each comes out at once, but with a nominal period the first waits for
    /// the second (which releases it). Returns the sensor times kept, in order.
    fn feed(tl: &mut Timeline, times: impl IntoIterator<Item = f64>) -> Vec<f64> {
        let mut out = Vec::new();
        for t in times {
            let c = tl.check(t);
            match c.held {
                Some(HeldFate::Keep { t_s, event: None }) => out.push(t_s),
                None => {}
                other => panic!("{other:?}"),
            }
            match c.verdict {
                TimeVerdict::Keep { t_s, event: None } => out.push(t_s),
                TimeVerdict::Hold if out.is_empty() => {}
                other => panic!("{t}: {other:?}"),
            }
        }
        out
    }

    #[test]
    fn sensor_time_starts_at_zero() {
        let mut tl = Timeline::new(Some(100.0));
        // The first time waits for the second to agree with it.
        assert_eq!(tl.check(1000.0).verdict, TimeVerdict::Hold);
        let c = tl.check(1000.01);
        assert_eq!(
            c.held,
            Some(HeldFate::Keep {
                t_s: 0.0,
                event: None
            })
        );
        let TimeVerdict::Keep { t_s: t, event: e } = c.verdict else {
            panic!("{c:?}")
        };
        assert!((t - 0.01).abs() < 1e-9 && e.is_none());
        assert_eq!(tl.sensor_time(1000.5), Some(0.5));
    }

    #[test]
    fn backwards_repeat_and_nan_are_skipped_and_counted() {
        let mut tl = Timeline::new(Some(100.0));
        feed(&mut tl, (0..=5).map(|i| 12.30 + i as f64 * 0.01));
        let v = tl.check(12.34).verdict;
        let TimeVerdict::Skip(s) = v else {
            panic!("{v:?}")
        };
        assert_eq!(s.kind(), SkipKind::TimeBackwards);
        assert_eq!(s.to_string(), "time goes backwards (0.040 s after 0.050 s)");
        let TimeVerdict::Skip(s) = tl.check(12.35).verdict else {
            panic!()
        };
        assert_eq!(s.to_string(), "time repeats (0.050 s)");
        assert_eq!(
            tl.check(f64::NAN).verdict,
            TimeVerdict::Skip(TimeSkip::NotFinite)
        );
        assert_eq!(
            tl.check(f64::INFINITY).verdict,
            TimeVerdict::Skip(TimeSkip::NotFinite)
        );
        kept(tl.check(12.36));
        let st = tl.stats();
        assert_eq!(
            (
                st.samples,
                st.skipped_backwards,
                st.skipped_repeated,
                st.skipped_not_finite
            ),
            (7, 1, 1, 2)
        );
    }

    #[test]
    fn a_time_a_few_periods_ahead_costs_only_its_line() {
        // 10.03 where 10.00 belongs: without the hold 10.01 and 10.02 would look like steps
        // back and be lost too.
        let mut tl = Timeline::new(Some(100.0));
        let mut times: Vec<f64> = (0..1000).map(|i| i as f64 / 100.0).collect();
        times.push(10.03);
        times.extend((1001..1100).map(|i| i as f64 / 100.0));
        let mut kept_n = 0;
        for t in times {
            let c = tl.check(t);
            kept_n += usize::from(matches!(c.held, Some(HeldFate::Keep { .. })));
            kept_n += usize::from(matches!(c.verdict, TimeVerdict::Keep { .. }));
        }
        let st = tl.stats();
        assert_eq!((kept_n, st.skipped_out_of_line), (1099, 1));
        assert_eq!(st.skipped_backwards + st.skipped_repeated + st.jumps, 0);
    }

    #[test]
    fn a_corrupted_first_time_costs_only_its_line() {
        for first in [1e20, 50.0, -50.0] {
            let mut tl = Timeline::new(Some(100.0));
            let c = tl.check(first);
            assert_eq!(c.verdict, TimeVerdict::Hold);
            // The next disagrees: the first is skipped and the next waits in its place.
            let c = tl.check(0.01);
            assert!(
                matches!(
                    c.held,
                    Some(HeldFate::Skip(TimeSkip::FirstUnconfirmed { .. }))
                ),
                "{first}: {c:?}"
            );
            let kept = feed(&mut tl, (2..100).map(|i| i as f64 / 100.0));
            // 0.01 is the origin now: 99 samples, 10 ms apart, from 0.
            assert_eq!(kept.len(), 99, "{first}");
            assert!(kept.windows(2).all(|w| (w[1] - w[0] - 0.01).abs() < 1e-9));
            let st = tl.stats();
            assert_eq!((st.samples, st.skipped_out_of_line), (99, 1), "{first}");
            assert_eq!(st.skipped_backwards + st.clock_restarts + st.jumps, 0);
        }
        // A log of one line: nothing contradicts it.
        let mut one = Timeline::new(Some(100.0));
        assert_eq!(one.check(5.0).verdict, TimeVerdict::Hold);
        assert_eq!(
            one.finish().held,
            Some(HeldFate::Keep {
                t_s: 0.0,
                event: None
            })
        );
    }

    #[test]
    fn a_gap_is_kept_with_a_warning_once_the_next_sample_follows_it() {
        let mut tl = Timeline::new(Some(100.0));
        feed(&mut tl, [0.0, 0.01]);
        // The time jumps: held until the next sample says whether it is right.
        assert_eq!(tl.check(1.21), TimeVerdict::Hold.into());
        let c = tl.check(1.22);
        let Some(HeldFate::Keep { t_s, event }) = c.held else {
            panic!("{c:?}")
        };
        assert!((t_s - 1.21).abs() < 1e-12);
        assert_eq!(
            event.unwrap().to_string(),
            "time jumps 1.200 s (expected 0.010 s): 119 samples missing?"
        );
        let TimeVerdict::Keep { t_s, event: None } = c.verdict else {
            panic!("{c:?}")
        };
        assert!((t_s - 1.22).abs() < 1e-12);
        assert_eq!(tl.stats().jumps, 1);
        assert_eq!(tl.stats().samples, 4);
        // The gap does not count as jitter.
        assert!(tl.stats().max_interval_error_s.unwrap() < 1e-9);
    }

    #[test]
    fn one_time_out_of_line_is_skipped_alone() {
        // A log at 100 Hz with one corrupted time (7.0 where 4.5 belongs): only that sample is
        // lost, and the times after it go on as they were.
        let mut tl = Timeline::new(Some(100.0));
        feed(&mut tl, (0..450).map(|i| i as f64 / 100.0));
        assert_eq!(tl.check(7.0).verdict, TimeVerdict::Hold);
        // 4.51 follows 4.49 with the slot of the lost line between them: kept at once.
        let c = tl.check(4.51);
        let Some(HeldFate::Skip(why)) = c.held else {
            panic!("{c:?}")
        };
        assert_eq!(why.kind(), SkipKind::TimeOutOfLine);
        assert!(
            why.to_string()
                .starts_with("time out of line: 2.510 s ahead"),
            "{why}"
        );
        let TimeVerdict::Keep { t_s, event: None } = c.verdict else {
            panic!("{c:?}")
        };
        assert!((t_s - 4.51).abs() < 1e-9);
        feed(&mut tl, (452..500).map(|i| i as f64 / 100.0));
        let st = tl.stats();
        assert_eq!((st.samples, st.skipped_out_of_line, st.jumps), (499, 1, 0));
        assert_eq!(st.skipped_backwards + st.clock_restarts, 0);
        // An absurd time on the last line: nothing confirms it, so it is skipped at the end.
        let mut absurd = tl.clone();
        assert_eq!(absurd.check(1e20).verdict, TimeVerdict::Hold);
        let end = absurd.finish();
        assert!(matches!(
            end.held,
            Some(HeldFate::Skip(TimeSkip::OutOfLine { .. }))
        ));
        assert!((absurd.stats().duration_s - 4.99).abs() < 1e-9);
        // A gap that lost samples can explain, before the last line: kept.
        assert_eq!(tl.check(6.0).verdict, TimeVerdict::Hold);
        let Some(HeldFate::Keep {
            t_s,
            event: Some(TimeEvent::Jump { .. }),
        }) = tl.finish().held
        else {
            panic!("the last sample after a gap is kept")
        };
        assert!((t_s - 6.0).abs() < 1e-9 && tl.stats().jumps == 1);
    }

    #[test]
    fn the_rate_is_estimated_from_the_first_intervals() {
        let mut tl = Timeline::new(None);
        let mut t = 0.0;
        let mut events = Vec::new();
        for i in 0..200 {
            // 200 Hz with one gap among the warm-up samples.
            t += if i == 10 { 0.5 } else { 0.005 };
            if let (_, Some(e)) = kept(tl.check(t)) {
                events.push(e);
            }
        }
        assert!((tl.nominal_period_s().unwrap() - 0.005).abs() < 1e-12);
        assert_eq!(events.len(), 1);
        assert!(matches!(events[0], TimeEvent::EarlyJumps { count: 1, .. }));
        let st = tl.stats();
        assert_eq!(st.jumps, 1);
        assert_eq!(st.samples, 200);
        assert!(st.interval_std_s.unwrap() < 1e-9);
    }

    #[test]
    fn stats_before_the_warmup_ends() {
        let mut tl = Timeline::new(None);
        for t in [0.0, 0.1, 0.2, 0.3, 2.0] {
            kept(tl.check(t));
        }
        let st = tl.stats();
        assert_eq!(st.jumps, 1);
        assert!((st.nominal_period_s.unwrap() - 0.1).abs() < 1e-9);
        assert!((st.mean_rate_hz.unwrap() - 2.0).abs() < 1e-9);
        assert!(tl.finish().event.is_some());
        assert!(tl.finish().event.is_none());
    }

    #[test]
    fn jitter_statistics() {
        let mut tl = Timeline::new(Some(100.0));
        let times = (0..101).scan(0.0, |t, i| {
            let now = *t;
            *t += if i % 2 == 0 { 0.0098 } else { 0.0102 };
            Some(now)
        });
        assert_eq!(feed(&mut tl, times).len(), 101);
        let st = tl.stats();
        assert!((st.interval_std_s.unwrap() - 0.0002).abs() < 2e-6);
        assert!((st.max_interval_error_s.unwrap() - 0.0002).abs() < 1e-9);
        assert!((st.mean_rate_hz.unwrap() - 100.0).abs() < 1e-6);
        assert!(st.to_string().contains("jitter"));
    }

    #[test]
    fn a_wrapping_clock_restarts_sensor_time() {
        // micros() of an Arduino wraps at 2^32 µs.
        let wrap_us: u64 = 1 << 32;
        let mut tl = Timeline::new(Some(100.0));
        let mut last_t = 0.0;
        let mut skipped = 0;
        let mut restart = None;
        for k in 0..20u64 {
            let t_us = (wrap_us - 50_000 + k * 10_000) % wrap_us;
            let c = tl.check(t_us as f64 * 1e-6);
            if let Some(HeldFate::Keep { t_s, .. }) = c.held {
                assert!(t_s >= last_t);
                last_t = t_s;
            }
            match c.verdict {
                TimeVerdict::Keep { t_s, event } => {
                    assert!(t_s > last_t || t_s == 0.0);
                    last_t = t_s;
                    if let Some(e @ TimeEvent::Restart { .. }) = event {
                        restart = Some(e);
                    }
                }
                TimeVerdict::Skip(_) => skipped += 1,
                // The first time, until the second agrees with it.
                TimeVerdict::Hold => assert_eq!(k, 0),
            }
        }
        assert_eq!(skipped, RESTART_CONFIRM - 1);
        let Some(TimeEvent::Restart { back_s, skipped: s }) = restart else {
            panic!("no restart")
        };
        assert!(back_s > 4000.0 && s == RESTART_CONFIRM - 1);
        assert_eq!(tl.stats().clock_restarts, 1);
        assert_eq!(tl.stats().jumps, 0);
    }

    #[test]
    fn a_small_step_back_is_not_a_restart() {
        let mut tl = Timeline::new(Some(100.0));
        feed(&mut tl, (0..10).map(|i| i as f64 / 100.0));
        // The clock steps back by 0.05 s: the next five samples are behind, then time passes.
        let mut skipped = 0;
        for i in 0..10 {
            if let TimeVerdict::Skip(_) = tl.check((4 + i) as f64 / 100.0).verdict {
                skipped += 1;
            }
        }
        assert_eq!(skipped, 6);
        assert_eq!(tl.stats().clock_restarts, 0);
    }

    #[test]
    fn a_rate_learnt_later_sorts_the_warm_up_and_is_kept() {
        let mut tl = Timeline::new(None);
        for t in [0.0, 0.01, 0.02, 0.5, 0.51] {
            kept(tl.check(t));
        }
        // Told 100 Hz after five samples: the 0.48 s gap among them is a jump.
        let Some(TimeEvent::EarlyJumps { count: 1, .. }) = tl.adopt_rate_hz(100.0) else {
            panic!("the gap is reported")
        };
        assert_eq!(tl.nominal_period_s(), Some(0.01));
        // A second rate does not replace the first, and an impossible one is ignored.
        assert_eq!(tl.adopt_rate_hz(50.0), None);
        assert_eq!(tl.nominal_period_s(), Some(0.01));
        let mut fresh = Timeline::new(None);
        assert_eq!(fresh.adopt_rate_hz(f64::NAN), None);
        assert_eq!(fresh.nominal_period_s(), None);
    }

    #[test]
    fn estimation_and_formatting() {
        let p = estimate_period_s(&[0.0, 0.01, 0.02, 1.0, 1.01]).unwrap();
        assert!((p - 0.01).abs() < 1e-12);
        assert_eq!(estimate_period_s(&[0.0]), None);
        assert_eq!(estimate_period_s(&[1.0, 0.5]), None);
        assert_eq!(secs(12.34), "12.340");
        assert_eq!(secs(0.0025), "0.0025");
        assert_eq!(secs(1.2), "1.200");
    }
}

//! The machinery the two text inputs share — a log on disk ([`super::import`]) and a live
//! serial device ([`super::serial`]) — so that a fix made for one is made for both:
//!
//! - [`RunningStats`]: running mean and variance (Welford), for the intervals between times;
//! - [`shorten`]: a piece of input cut to a length for a message;
//! - [`LOG_LINE_MAX_BYTES`], [`PORT_LINE_MAX_BYTES`]: the two line-length caps, each named for
//!   its reason;
//! - [`NoteBudget`]: notes of one kind given one by one up to [`NOTES_PER_KIND`], the rest
//!   counted (each source words its own notes and summaries around the count).
//!
//! The sample held back until the next one confirms its time is the timeline's own
//! ([`super::import::HoldingTimeline`] holds the payload).

/// Longest line of a log file kept, bytes. A log line is a few hundred; the cap only keeps a
/// binary file taken for a log from being read into memory whole, so it is generous: a long
/// header line of a wide log still survives. A longer line is cut there, the rest read past.
pub const LOG_LINE_MAX_BYTES: usize = 1 << 16;

/// Longest line from a serial port kept, bytes (without its end). An IMU line is well under
/// 200; garbage at a wrong baud rate rarely has line ends, and must be reported within a
/// fraction of a second, not after 64 KiB. A longer line is discarded and reported.
pub const PORT_LINE_MAX_BYTES: usize = 1024;

/// Notes of one kind given one by one; the rest are counted (and summarised by the source).
pub const NOTES_PER_KIND: u64 = 20;

/// Running mean and variance of a series (Welford's algorithm: one pass, no cancellation).
#[derive(Debug, Clone, Copy, Default)]
pub struct RunningStats {
    n: u64,
    mean: f64,
    /// Sum of squared deviations from the running mean.
    m2: f64,
}

impl RunningStats {
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Values pushed.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// `None` before the first value.
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// The sample standard deviation (n − 1); `None` below two values.
    pub fn std_dev(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt())
    }
}

/// `text` cut to `max_chars` characters (not bytes: never inside a UTF-8 sequence), with an
/// ellipsis where it was cut.
pub fn shorten(text: &str, max_chars: usize) -> String {
    match text.char_indices().nth(max_chars) {
        None => text.to_string(),
        Some((cut, _)) => format!("{}…", &text[..cut]),
    }
}

/// What [`NoteBudget::offer`] decided about one note.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Offer {
    /// Give it; `last`: the last one given one by one (say that the rest will be counted).
    Show { text: String, last: bool },
    /// Counted, not given; `first`: the first one so (say so once, if not said on the last).
    Counted { first: bool },
}

/// Notes of one kind: the first [`NOTES_PER_KIND`] one by one, then counted. The count since
/// the last summary (with the last note's text) serves a source that summarises as it goes.
#[derive(Debug, Clone, Default)]
pub struct NoteBudget {
    shown: u64,
    /// Counted since the last [`NoteBudget::summary`].
    suppressed: u64,
    suppressed_total: u64,
    last_summary_t_s: f64,
    last_text: String,
}

/// Notes counted since the last summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Suppressed {
    pub count: u64,
    /// Sensor time since the last summary (or the last note shown), s.
    pub over_s: f64,
    /// Counted in all.
    pub total: u64,
    /// The last of them.
    pub last_text: String,
}

impl NoteBudget {
    /// Offer a note at sensor time `t_s`: given back to be given, or counted (and its text
    /// kept for the next summary).
    pub fn offer(&mut self, t_s: f64, text: String) -> Offer {
        if self.shown < NOTES_PER_KIND {
            self.shown += 1;
            self.last_summary_t_s = t_s;
            return Offer::Show {
                text,
                last: self.shown == NOTES_PER_KIND,
            };
        }
        self.suppressed += 1;
        self.suppressed_total += 1;
        self.last_text = text;
        Offer::Counted {
            first: self.suppressed_total == 1,
        }
    }

    /// Notes counted, not given, in all.
    pub fn suppressed_total(&self) -> u64 {
        self.suppressed_total
    }

    /// The notes counted since the last summary, if a summary is due at `t_s`: `every_s` after
    /// the last, or `force`d (at the end).
    pub fn summary(&mut self, t_s: f64, every_s: f64, force: bool) -> Option<Suppressed> {
        if self.suppressed == 0 || (!force && t_s - self.last_summary_t_s < every_s) {
            return None;
        }
        let s = Suppressed {
            count: self.suppressed,
            over_s: t_s - self.last_summary_t_s,
            total: self.suppressed_total,
            last_text: std::mem::take(&mut self.last_text),
        };
        self.suppressed = 0;
        self.last_summary_t_s = t_s;
        Some(s)
    }
}

/// What the sources' tests read out of a run's items (shared by the import's and the serial
/// source's tests).
#[cfg(test)]
pub(crate) mod testing {
    use crate::output::EventLevel;
    use crate::sample::{GpsFix, Reading, SiSample, SourceItem};

    pub(crate) fn samples(items: &[SourceItem]) -> Vec<SiSample> {
        items
            .iter()
            .filter_map(|i| match i {
                SourceItem::Sample {
                    reading: Reading::Si(s),
                    ..
                } => Some(*s),
                _ => None,
            })
            .collect()
    }

    pub(crate) fn fixes(items: &[SourceItem]) -> Vec<GpsFix> {
        fix_refs(items).into_iter().cloned().collect()
    }

    pub(crate) fn fix_refs(items: &[SourceItem]) -> Vec<&GpsFix> {
        items
            .iter()
            .filter_map(|i| match i {
                SourceItem::Gps(f) => Some(f.as_ref()),
                _ => None,
            })
            .collect()
    }

    pub(crate) fn notes(items: &[SourceItem]) -> Vec<(EventLevel, String)> {
        items
            .iter()
            .filter_map(|i| match i {
                SourceItem::Note { level, text, .. } => Some((*level, text.clone())),
                _ => None,
            })
            .collect()
    }

    /// An item's sensor time.
    pub(crate) fn item_t_s(item: &SourceItem) -> f64 {
        match item {
            SourceItem::Sample { reading, .. } => reading.t_s(),
            SourceItem::Command { t_s, .. } | SourceItem::Note { t_s, .. } => *t_s,
            SourceItem::Gps(f) => f.t_s,
        }
    }

    /// Samples and notes in sensor-time order (a fix may be a little older than the samples
    /// before it: it keeps its epoch's time, see `serial::imu`).
    pub(crate) fn in_order_but_gps(items: &[SourceItem]) -> bool {
        let times: Vec<f64> = items
            .iter()
            .filter(|i| !matches!(i, SourceItem::Gps(_)))
            .map(item_t_s)
            .collect();
        times.windows(2).all(|w| w[0] <= w[1])
    }

    /// The notes' texts alone.
    pub(crate) fn note_texts(items: &[SourceItem]) -> Vec<String> {
        notes(items).into_iter().map(|(_, text)| text).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_match_the_two_pass_formulas() {
        let xs = [1.0, 2.0, 4.0, 7.0];
        let mut s = RunningStats::default();
        assert_eq!((s.mean(), s.std_dev()), (None, None));
        for x in xs {
            s.push(x);
        }
        let mean = xs.iter().sum::<f64>() / 4.0;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 3.0;
        assert_eq!(s.count(), 4);
        assert!((s.mean().unwrap() - mean).abs() < 1e-12);
        assert!((s.std_dev().unwrap() - var.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn shorten_counts_characters() {
        assert_eq!(shorten("abc", 3), "abc");
        assert_eq!(shorten("abcd", 3), "abc…");
        assert_eq!(shorten("ééééé", 2), "éé…");
    }

    #[test]
    fn a_budget_shows_twenty_then_counts() {
        let mut b = NoteBudget::default();
        let offers: Vec<Offer> = (0..23)
            .map(|i| b.offer(i as f64, format!("note {i}")))
            .collect();
        let show = |text: &str, last| Offer::Show {
            text: text.to_string(),
            last,
        };
        assert_eq!(offers[0], show("note 0", false));
        assert_eq!(offers[19], show("note 19", true));
        assert_eq!(offers[20], Offer::Counted { first: true });
        assert_eq!(offers[22], Offer::Counted { first: false });
        assert_eq!(b.suppressed_total(), 3);
        assert_eq!(b.summary(25.0, 10.0, false), None);
        let s = b.summary(30.0, 10.0, false).unwrap();
        assert_eq!((s.count, s.total, s.last_text.as_str()), (3, 3, "note 22"));
        assert_eq!(b.summary(60.0, 10.0, true), None);
    }
}

//! Time for a live device, which has two clocks: the host's monotonic clock, on which every
//! line is stamped as it completes (all reader threads share one origin, so lines of two
//! ports can be ordered), and — when the line layout has a time column — the device's own,
//! which goes through the import's [`crate::source::import::Timeline`] like a log's.
//!
//! - [`ArrivalClock`]: seconds since the source opened, monotonic.
//! - [`IntervalStats`]: the spread of the intervals between arrivals (the jitter a timeline
//!   built on arrival times has).
//! - [`OffsetTracker`]: arrival minus device time, and its drift (the two oscillators' rate
//!   difference, a least-squares slope).

use crate::source::common::RunningStats;
use std::time::Instant;

/// Monotonic seconds since an origin, shared by the reader threads.
#[derive(Debug, Clone, Copy)]
pub struct ArrivalClock {
    origin: Instant,
}

impl ArrivalClock {
    pub fn start() -> Self {
        Self {
            origin: Instant::now(),
        }
    }

    pub fn now_s(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }
}

/// Running statistics of the intervals between successive times.
#[derive(Debug, Clone, Default)]
pub struct IntervalStats {
    first_s: Option<f64>,
    last_s: Option<f64>,
    intervals_s: RunningStats,
    min_s: f64,
    max_s: f64,
}

impl IntervalStats {
    pub fn push(&mut self, t_s: f64) {
        if let Some(last_s) = self.last_s {
            let dt = t_s - last_s;
            self.intervals_s.push(dt);
            if self.intervals_s.count() == 1 {
                (self.min_s, self.max_s) = (dt, dt);
            } else {
                self.min_s = self.min_s.min(dt);
                self.max_s = self.max_s.max(dt);
            }
        } else {
            self.first_s = Some(t_s);
        }
        self.last_s = Some(t_s);
    }

    pub fn intervals(&self) -> u64 {
        self.intervals_s.count()
    }

    /// Samples per second over the whole span.
    pub fn rate_hz(&self) -> Option<f64> {
        let span_s = self.span_s()?;
        (span_s > 0.0).then(|| self.intervals() as f64 / span_s)
    }

    pub fn span_s(&self) -> Option<f64> {
        Some(self.last_s? - self.first_s?)
    }

    pub fn mean_s(&self) -> Option<f64> {
        self.intervals_s.mean()
    }

    pub fn std_dev_s(&self) -> Option<f64> {
        self.intervals_s.std_dev()
    }

    /// The largest deviation of an interval from `period_s`.
    pub fn max_deviation_s(&self, period_s: f64) -> Option<f64> {
        (self.intervals() > 0).then(|| {
            (self.max_s - period_s)
                .abs()
                .max((self.min_s - period_s).abs())
        })
    }
}

/// Arrival time minus sensor time, per sample.
#[derive(Debug, Clone, Default)]
pub struct OffsetTracker {
    /// Reference point, so the regression sums stay small.
    first: Option<(f64, f64)>,
    n: f64,
    sum_t: f64,
    sum_o: f64,
    sum_tt: f64,
    sum_to: f64,
}

impl OffsetTracker {
    pub fn push(&mut self, t_s: f64, arrival_s: f64) {
        let offset_s = arrival_s - t_s;
        let (t0, o0) = *self.first.get_or_insert((t_s, offset_s));
        let (t, o) = (t_s - t0, offset_s - o0);
        self.n += 1.0;
        self.sum_t += t;
        self.sum_o += o;
        self.sum_tt += t * t;
        self.sum_to += t * o;
    }

    /// How fast the host clock runs against the device clock, parts per million (least
    /// squares slope of the offset). Needs a few seconds of data to mean anything.
    pub fn drift_ppm(&self) -> Option<f64> {
        if self.n < 3.0 {
            return None;
        }
        let var = self.n * self.sum_tt - self.sum_t * self.sum_t;
        (var > 0.0).then(|| (self.n * self.sum_to - self.sum_t * self.sum_o) / var * 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_statistics() {
        let mut s = IntervalStats::default();
        for t in [0.0, 0.01, 0.021, 0.029, 0.040] {
            s.push(t);
        }
        assert_eq!(s.intervals(), 4);
        assert!((s.rate_hz().unwrap() - 100.0).abs() < 1e-9);
        assert!((s.mean_s().unwrap() - 0.01).abs() < 1e-12);
        // Intervals 10, 11, 8, 11 ms: deviations 0, 1, -2, 1 → sample std √2 ms.
        assert!((s.std_dev_s().unwrap() - (2.0f64).sqrt() * 1e-3).abs() < 1e-9);
        assert!((s.max_deviation_s(0.01).unwrap() - 0.002).abs() < 1e-12);
    }

    #[test]
    fn offset_drift() {
        let mut o = OffsetTracker::default();
        // Host clock 50 ppm fast, latency 2 ms plus 0–3 ms.
        for k in 0..1000 {
            let t = k as f64 * 0.005;
            let latency = 0.002 + 0.001 * (k % 4) as f64;
            o.push(t, 7.0 + t * (1.0 + 50e-6) + latency);
        }
        // The saw-tooth latency itself correlates with time by 3 ppm over 1000 samples.
        assert!(
            (o.drift_ppm().unwrap() - 50.0).abs() < 5.0,
            "{:?}",
            o.drift_ppm()
        );
    }
}

//! GPS fixes as the navigation reads them: one rule, for every source (the simulator, NMEA on a
//! serial port, a log's GPS columns, a separate GPS file, a recording), for what a fix says
//! and how far it is believed.
//!
//! - Position: the fix's world position (ENU about the navigation's origin, m), placed by the
//!   navigation's frame (`nav::frame::LocalFrame`) from the fix's latitude, longitude and
//!   height.
//! - Its σ, in this order of preference: the receiver's own error estimate (the GST
//!   sentence's latitude, longitude and height σ, NMEA 0183 §8.3.47), else the accuracy the
//!   source claims (HDOP × UERE for NMEA, the scenario's noise, `gps_acc` of an import), else
//!   [`UNKNOWN_SIGMA_M`]. The vertical σ is [`VERTICAL_OVER_HORIZONTAL`] × the horizontal where
//!   the receiver gives none: VDOP is typically 1.5–2 × HDOP for a sky-view receiver.
//! - Velocity: the horizontal velocity from RMC's (else VTG's) speed and course over ground,
//!   σ [`VELOCITY_SIGMA_M_S`] per axis.
//!
//! A fix is refused, and says why ([`GpsRefusal`]), when it has no position, when its claimed
//! accuracy is absurd (below a centimetre or above a kilometre, or not a number), when its time
//! goes backwards, or when it repeats the previous position exactly for [`FROZEN_S`] while the
//! board moves (a receiver that lost its fix and keeps sending the last one).

use crate::nmea::parse::{NmeaSentence, parse_sentence};
use crate::sample::GpsFix;
use nalgebra::{Vector2, Vector3};

/// Horizontal σ of a fix whose source states none, m: HDOP 2 (a typical open-sky stand-alone
/// fix) × a UERE of 2.5 m.
pub const UNKNOWN_SIGMA_M: f64 = 5.0;
/// Vertical over horizontal σ where the receiver does not say (VDOP/HDOP of an open sky).
pub const VERTICAL_OVER_HORIZONTAL: f64 = 1.5;
/// Horizontal velocity σ per axis, m/s: the Doppler velocity accuracy u-blox states for its
/// stand-alone receivers (0.1 m/s, NEO-6/7/M8 datasheets), which also covers RMC's
/// resolution (0.01 knot, 0.1°).
pub const VELOCITY_SIGMA_M_S: f64 = 0.1;
/// Claimed accuracies outside this range (m) are not believed: better than any receiver (an
/// RTK solution claims a few millimetres — the GNSS files of GNSS/INS toolboxes carry 2–10 mm —
/// none claims below one), or a fix that says it does not know where it is.
pub const PLAUSIBLE_SIGMA_M: (f64, f64) = (0.001, 1000.0);
/// A fix that repeats the previous position exactly for this long while the board moves is
/// a receiver holding its last fix, s.
pub const FROZEN_S: f64 = 5.0;
/// Speed above which a repeated position cannot be a board at rest, m/s.
pub const FROZEN_MOVING_M_S: f64 = 0.5;
/// Fastest speed over ground a fix may report, m/s (the CoCom limit of GPS receivers: 515).
pub const MAX_SPEED_M_S: f64 = 515.0;

/// Where a fix's position σ came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SigmaSource {
    /// The receiver's GST sentence.
    Gst,
    /// The source's claimed accuracy (HDOP × UERE, a scenario's noise, an import setting).
    Claimed,
    /// Nothing was stated: [`UNKNOWN_SIGMA_M`].
    Assumed,
}

/// A fix as the filter uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsMeasurement {
    pub t_s: f64,
    pub position_world_m: Vector3<f64>,
    /// 1σ east, north, up, m.
    pub sigma_m: Vector3<f64>,
    pub sigma_source: SigmaSource,
    /// Horizontal velocity (east, north), m/s, where the fix has speed and course.
    pub velocity_world_m_s: Option<Vector2<f64>>,
}

/// Why a fix is not used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GpsRefusal {
    /// The receiver reports no fix (an outage, no satellites, a placeholder position).
    NoFix,
    /// The claimed accuracy is not believable (m; NaN when not a number).
    AbsurdAccuracy { sigma_m: f64 },
    /// The fix's time is before the previous fix's (s).
    TimeBackwards { t_s: f64, previous_t_s: f64 },
    /// The same position for this long while the board moves, s.
    Frozen { for_s: f64 },
}

impl GpsRefusal {
    /// Name for counts and events.
    pub fn describe(&self) -> String {
        match *self {
            GpsRefusal::NoFix => "no fix".to_owned(),
            GpsRefusal::AbsurdAccuracy { sigma_m } => {
                format!("claimed accuracy {sigma_m} m is not believable")
            }
            GpsRefusal::TimeBackwards { t_s, previous_t_s } => {
                format!("fix time {t_s:.3} s before the previous fix's {previous_t_s:.3} s")
            }
            GpsRefusal::Frozen { for_s } => {
                format!("the same position for {for_s:.1} s while moving")
            }
        }
    }

    /// Index into per-kind counts.
    pub fn index(&self) -> usize {
        match self {
            GpsRefusal::NoFix => 0,
            GpsRefusal::AbsurdAccuracy { .. } => 1,
            GpsRefusal::TimeBackwards { .. } => 2,
            GpsRefusal::Frozen { .. } => 3,
        }
    }
}

/// What the GST and RMC/VTG sentences of a fix add to it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct FromSentences {
    /// (east = longitude σ, north = latitude σ, up), m.
    gst_sigma_m: Option<Vector3<f64>>,
    velocity_world_m_s: Option<Vector2<f64>>,
}

/// The GST fields 6–8 (σ of latitude, longitude, height), m.
fn gst_sigma(line: &str) -> Option<Vector3<f64>> {
    let body = line.trim_end_matches(['\r', '\n']).split('*').next()?;
    let f: Vec<&str> = body.split(',').collect();
    let v = |i: usize| f.get(i)?.parse::<f64>().ok().filter(|v| v.is_finite());
    Some(Vector3::new(v(7)?, v(6)?, v(8)?))
}

fn from_sentences(nmea: &[String]) -> FromSentences {
    let mut out = FromSentences::default();
    let mut vtg = None;
    for line in nmea {
        // The sources checked these lines as they came; a recording's are checked again here,
        // and anything malformed simply adds nothing.
        match parse_sentence(line) {
            Ok(NmeaSentence::Rmc(r)) if r.valid => {
                if let (Some(knots), Some(course)) = (r.speed_knots, r.course_deg) {
                    out.velocity_world_m_s = Some(ground_velocity(knots, course));
                }
            }
            Ok(NmeaSentence::Vtg(v)) if v.valid => {
                let knots = v.speed_knots.or(v.speed_kmh.map(|k| k / 1.852));
                if let (Some(knots), Some(course)) = (knots, v.course_true_deg) {
                    vtg = Some(ground_velocity(knots, course));
                }
            }
            Ok(NmeaSentence::Other { address }) if address.ends_with("GST") => {
                out.gst_sigma_m = gst_sigma(line);
            }
            _ => {}
        }
    }
    out.velocity_world_m_s = out.velocity_world_m_s.or(vtg);
    out
}

/// East and north velocity of a speed (knots) and a course (degrees from true north).
fn ground_velocity(knots: f64, course_deg: f64) -> Vector2<f64> {
    let speed = knots * 0.514_444;
    let c = course_deg.to_radians();
    Vector2::new(speed * c.sin(), speed * c.cos())
}

/// The navigation's reader of fixes: it remembers the previous one for the time and frozen
/// checks.
#[derive(Debug, Clone, Default)]
pub struct GpsReader {
    previous_t_s: Option<f64>,
    /// The last position and since when it has not changed, s.
    same: Option<(Vector3<f64>, f64)>,
    /// Fixes refused, per [`GpsRefusal::index`].
    pub refused: [u64; 4],
    pub used: u64,
}

impl GpsReader {
    /// Read a fix, placed in the world at `position_world_m` (None: no usable position);
    /// `speed_m_s` is the navigation's current speed (for the frozen check).
    pub fn read(
        &mut self,
        fix: &GpsFix,
        position_world_m: Option<Vector3<f64>>,
        speed_m_s: f64,
    ) -> Result<GpsMeasurement, GpsRefusal> {
        let r = self.judge(fix, position_world_m, speed_m_s);
        match &r {
            Ok(_) => self.used += 1,
            Err(e) => self.refused[e.index()] += 1,
        }
        r
    }

    fn judge(
        &mut self,
        fix: &GpsFix,
        position_world_m: Option<Vector3<f64>>,
        speed_m_s: f64,
    ) -> Result<GpsMeasurement, GpsRefusal> {
        if !fix.t_s.is_finite() {
            return Err(GpsRefusal::TimeBackwards {
                t_s: fix.t_s,
                previous_t_s: self.previous_t_s.unwrap_or(f64::NAN),
            });
        }
        if let Some(previous_t_s) = self.previous_t_s
            // NaN compares false both ways: a time that is not a number is refused too.
            && fix.t_s.partial_cmp(&previous_t_s).is_none_or(|o| o.is_lt())
        {
            return Err(GpsRefusal::TimeBackwards {
                t_s: fix.t_s,
                previous_t_s,
            });
        }
        self.previous_t_s = Some(fix.t_s);
        let Some(p) = position_world_m.filter(|p| p.iter().all(|v| v.is_finite())) else {
            self.same = None;
            return Err(GpsRefusal::NoFix);
        };
        let since = match self.same {
            Some((q, since)) if q == p => since,
            _ => fix.t_s,
        };
        self.same = Some((p, since));
        if fix.t_s - since >= FROZEN_S && speed_m_s > FROZEN_MOVING_M_S {
            return Err(GpsRefusal::Frozen {
                for_s: fix.t_s - since,
            });
        }
        let extra = from_sentences(&fix.nmea);
        let believable = |s: f64| s >= PLAUSIBLE_SIGMA_M.0 && s <= PLAUSIBLE_SIGMA_M.1;
        let (sigma_m, sigma_source) = match extra.gst_sigma_m {
            Some(s) if s.iter().all(|&v| believable(v)) => (s, SigmaSource::Gst),
            _ if fix.accuracy_m.is_infinite() => (
                Vector3::new(1.0, 1.0, VERTICAL_OVER_HORIZONTAL) * UNKNOWN_SIGMA_M,
                SigmaSource::Assumed,
            ),
            _ if believable(fix.accuracy_m) => (
                Vector3::new(1.0, 1.0, VERTICAL_OVER_HORIZONTAL) * fix.accuracy_m,
                SigmaSource::Claimed,
            ),
            _ => {
                return Err(GpsRefusal::AbsurdAccuracy {
                    sigma_m: fix.accuracy_m,
                });
            }
        };
        let velocity_world_m_s = extra
            .velocity_world_m_s
            .filter(|v| v.iter().all(|x| x.is_finite()) && v.norm() <= MAX_SPEED_M_S);
        Ok(GpsMeasurement {
            t_s: fix.t_s,
            position_world_m: p,
            sigma_m,
            sigma_source,
            velocity_world_m_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmea::{self, FixFields};

    /// A fix and where the navigation placed it.
    fn fix(
        t_s: f64,
        p: Vector3<f64>,
        accuracy_m: f64,
        nmea: Vec<String>,
    ) -> (GpsFix, Option<Vector3<f64>>) {
        let fix = GpsFix {
            t_s,
            position: None,
            accuracy_m,
            satellites: 8,
            nmea,
        };
        (fix, Some(p))
    }

    impl GpsReader {
        fn read_placed(
            &mut self,
            (fix, p): &(GpsFix, Option<Vector3<f64>>),
            speed_m_s: f64,
        ) -> Result<GpsMeasurement, GpsRefusal> {
            self.read(fix, *p, speed_m_s)
        }
    }

    fn sentences(speed_m_s: f64, course_deg: f64) -> Vec<String> {
        let f = FixFields {
            utc_s: 43_200.0,
            position: Some((47.0, 8.0, 400.0)),
            satellites: 8,
            hdop: 1.0,
            speed_m_s,
            course_deg,
        };
        vec![nmea::gga(&f), nmea::rmc(&f)]
    }

    #[test]
    fn speed_and_course_become_east_and_north_velocity() {
        let mut r = GpsReader::default();
        let m = r
            .read_placed(&fix(1.0, Vector3::zeros(), 2.5, sentences(10.0, 90.0)), 0.0)
            .unwrap();
        let v = m.velocity_world_m_s.unwrap();
        // RMC carries knots to 0.01: 19.44 kn → 10.001 m/s.
        assert!((v.x - 10.0).abs() < 0.01 && v.y.abs() < 0.01, "{v}");
        assert_eq!(m.sigma_source, SigmaSource::Claimed);
        assert_eq!(m.sigma_m, Vector3::new(2.5, 2.5, 3.75));
    }

    #[test]
    fn a_gst_sentence_sets_the_sigma() {
        let mut s = sentences(0.0, 0.0);
        s.push(nmea::sentence(
            "GPGST,120000.00,1.8,2.0,1.0,45.0,1.2,0.9,2.4",
        ));
        let m = GpsReader::default()
            .read_placed(&fix(1.0, Vector3::zeros(), 2.5, s), 0.0)
            .unwrap();
        assert_eq!(m.sigma_source, SigmaSource::Gst);
        assert_eq!(m.sigma_m, Vector3::new(0.9, 1.2, 2.4));
    }

    #[test]
    fn absurd_accuracy_backwards_time_and_a_frozen_receiver_are_refused() {
        let mut r = GpsReader::default();
        let p = Vector3::new(1.0, 2.0, 3.0);
        assert!(matches!(
            r.read_placed(&fix(0.0, p, 0.0, vec![]), 0.0),
            Err(GpsRefusal::AbsurdAccuracy { .. })
        ));
        assert!(matches!(
            r.read_placed(&fix(1.0, p, f64::NAN, vec![]), 0.0),
            Err(GpsRefusal::AbsurdAccuracy { .. })
        ));
        assert!(matches!(
            r.read_placed(&fix(0.5, p, 2.0, vec![]), 0.0),
            Err(GpsRefusal::TimeBackwards { .. })
        ));
        // Unknown accuracy is not absurd: the stated default.
        let m = r
            .read_placed(&fix(2.0, p, f64::INFINITY, vec![]), 0.0)
            .unwrap();
        assert_eq!(m.sigma_source, SigmaSource::Assumed);
        // The same position at rest is a board at rest; while moving, frozen after 5 s.
        for t in 3..8 {
            assert!(r.read_placed(&fix(t as f64, p, 2.0, vec![]), 0.0).is_ok());
        }
        assert!(matches!(
            r.read_placed(&fix(8.0, p, 2.0, vec![]), 3.0),
            Err(GpsRefusal::Frozen { .. })
        ));
        assert!(r.read_placed(&fix(9.0, p * 1.01, 2.0, vec![]), 3.0).is_ok());
        let (none, _) = fix(10.0, p, 2.0, vec![]);
        assert_eq!(r.read(&none, None, 3.0), Err(GpsRefusal::NoFix));
        assert_eq!(r.refused, [1, 2, 1, 1]);
    }
}

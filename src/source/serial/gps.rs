//! NMEA sentences → GPS epochs. A receiver sends several sentences per epoch (u-blox: RMC,
//! VTG, GGA, GSA, GSV…, in that order; the project's simulator: GGA, RMC); the ones we use —
//! GGA for position, altitude, satellites and HDOP, RMC and VTG for validity — are gathered
//! into one [`GpsFix`].
//!
//! When is an epoch complete? GGA and RMC carry the UTC time: a sentence with another time,
//! or a second sentence of a type the epoch already has, starts the next epoch and closes the
//! previous one. A receiver sends an epoch's sentences in one burst and then falls quiet, so
//! an epoch is also closed when no sentence at all (of any type) has come for twice the time
//! one sentence takes at the port's baud rate. Either wait delays a fix, so the builder also
//! learns which types the receiver sends (the union of the types of the epochs closed those
//! ways) and closes an epoch the moment it has them all. The partial epoch at start-up holds
//! the tail of the receiver's order, whose last type completes every later epoch, so learning
//! from it is safe. A sentence that comes after its epoch was closed (same UTC time) is late:
//! counted and left out.
//!
//! A fix's position is GGA's latitude, longitude and height above the WGS-84 ellipsoid (its
//! altitude plus the geoid separation); the navigation places it in its world (`nav::frame`).
//! The accuracy is HDOP × 2.5 m (chosen: the usual
//! rule of thumb UERE ≈ 2.5 m for a stand-alone receiver, for want of anything better in
//! GGA; infinite when the receiver sends no HDOP).

use super::decode::Geodetic;
use crate::nmea::parse::{Gga, NmeaError, NmeaSentence, Rmc, Vtg, parse_sentence};
use crate::sample::GpsFix;

/// User equivalent range error of a stand-alone receiver, m: accuracy = HDOP × this (chosen).
pub const UERE_M: f64 = 2.5;
/// The longest sentence on the wire: 82 characters of 10 bits (8N1).
const SENTENCE_BITS: f64 = 82.0 * 10.0;
/// Shortest quiet time that closes an epoch, s (at high baud rates the host's scheduling,
/// not the wire, sets the gaps).
const MIN_QUIET_S: f64 = 0.05;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Types {
    gga: bool,
    rmc: bool,
    vtg: bool,
}

impl Types {
    fn contains(&self, other: &Types) -> bool {
        (self.gga || !other.gga) && (self.rmc || !other.rmc) && (self.vtg || !other.vtg)
    }

    fn union(&self, other: &Types) -> Types {
        Types {
            gga: self.gga || other.gga,
            rmc: self.rmc || other.rmc,
            vtg: self.vtg || other.vtg,
        }
    }

    fn any(&self) -> bool {
        self.gga || self.rmc || self.vtg
    }
}

/// The sentences of one epoch so far.
#[derive(Debug, Clone, Default)]
struct Epoch {
    /// UTC time of day in ms, from GGA or RMC.
    utc_ms: Option<u64>,
    /// Arrival of its first sentence, sensor time.
    first_t_s: f64,
    last_t_s: f64,
    gga: Option<Gga>,
    rmc: Option<Rmc>,
    vtg: Option<Vtg>,
    nmea: Vec<String>,
}

impl Epoch {
    fn types(&self) -> Types {
        Types {
            gga: self.gga.is_some(),
            rmc: self.rmc.is_some(),
            vtg: self.vtg.is_some(),
        }
    }
}

/// Counters of what the builder saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GpsCounts {
    pub sentences: u64,
    /// Sentences of other types (GSV, GSA, TXT…), ignored.
    pub other_sentences: u64,
    pub rejected: u64,
    pub fixes: u64,
    pub fixes_without_position: u64,
    /// Epochs that had no GGA (no altitude, HDOP or satellites): not used.
    pub epochs_without_gga: u64,
    /// Sentences that came after their epoch was closed: not used.
    pub late_sentences: u64,
}

/// Gathers sentences into epochs and epochs into fixes.
#[derive(Debug, Clone)]
pub struct NmeaFixBuilder {
    epoch: Option<Epoch>,
    /// The types a complete epoch has, once learned.
    learned: Option<Types>,
    /// Silence after a sentence that closes the epoch, s.
    quiet_s: f64,
    /// Arrival of the latest sentence of any type, even one rejected.
    last_sentence_t_s: Option<f64>,
    /// UTC time (ms) of the last epoch closed.
    last_closed_utc_ms: Option<u64>,
    counts: GpsCounts,
}

impl Default for NmeaFixBuilder {
    fn default() -> Self {
        Self::for_baud(9_600)
    }
}

impl NmeaFixBuilder {
    /// For a receiver at 9600 baud.
    pub fn new() -> Self {
        Self::default()
    }

    /// For a receiver whose port runs at `baud`: sets how long a silence closes an epoch.
    pub fn for_baud(baud: u32) -> Self {
        Self {
            epoch: None,
            learned: None,
            quiet_s: (2.0 * SENTENCE_BITS / f64::from(baud.max(1))).max(MIN_QUIET_S),
            last_sentence_t_s: None,
            last_closed_utc_ms: None,
            counts: GpsCounts::default(),
        }
    }

    /// Silence after a sentence that closes the epoch, s.
    pub fn quiet_s(&self) -> f64 {
        self.quiet_s
    }

    pub fn counts(&self) -> GpsCounts {
        self.counts
    }

    /// Feed one line (an NMEA sentence) that arrived at sensor time `t_s`. Returns the fixes
    /// it completes (usually none or one; two when it closes one epoch and completes the next
    /// by itself). A sentence that does not parse changes nothing and is returned as the error.
    pub fn push(&mut self, line: &str, t_s: f64) -> Result<Vec<GpsFix>, NmeaError> {
        let line = line.trim_end_matches(['\r', '\n']);
        let sentence = parse_sentence(line);
        self.counts.sentences += 1;
        let mut fixes: Vec<GpsFix> = self.flush_stale(t_s).into_iter().collect();
        self.last_sentence_t_s = Some(t_s);
        let sentence = match sentence {
            Ok(s) => s,
            Err(e) => {
                self.counts.rejected += 1;
                return Err(e);
            }
        };
        let (utc_s, kind) = match &sentence {
            NmeaSentence::Gga(g) => (
                g.utc_s,
                Types {
                    gga: true,
                    ..Types::default()
                },
            ),
            NmeaSentence::Rmc(r) => (
                r.utc_s,
                Types {
                    rmc: true,
                    ..Types::default()
                },
            ),
            NmeaSentence::Vtg(_) => (
                None,
                Types {
                    vtg: true,
                    ..Types::default()
                },
            ),
            NmeaSentence::Other { address } => {
                // A GST (the receiver's error estimate) belongs to the epoch in progress: the
                // navigation reads the fix's σ from it.
                if address.ends_with("GST")
                    && let Some(epoch) = self.epoch.as_mut()
                {
                    epoch.nmea.push(line.to_string());
                    epoch.last_t_s = t_s;
                }
                self.counts.other_sentences += 1;
                return Ok(fixes);
            }
        };
        let utc_ms = utc_s.map(|s| (s * 1000.0).round() as u64);
        if self.epoch.is_none() && utc_ms.is_some() && utc_ms == self.last_closed_utc_ms {
            self.counts.late_sentences += 1;
            return Ok(fixes);
        }
        let starts_new = self.epoch.as_ref().is_some_and(|e| {
            let other_time = matches!((e.utc_ms, utc_ms), (Some(a), Some(b)) if a != b);
            other_time || e.types().contains(&kind)
        });
        if starts_new && let Some(epoch) = self.epoch.take() {
            fixes.extend(self.close_learning(epoch));
        }
        let epoch = self.epoch.get_or_insert_with(|| Epoch {
            first_t_s: t_s,
            ..Epoch::default()
        });
        epoch.utc_ms = epoch.utc_ms.or(utc_ms);
        epoch.last_t_s = t_s;
        epoch.nmea.push(line.to_string());
        match sentence {
            NmeaSentence::Gga(g) => epoch.gga = Some(g),
            NmeaSentence::Rmc(r) => epoch.rmc = Some(r),
            NmeaSentence::Vtg(v) => epoch.vtg = Some(v),
            NmeaSentence::Other { .. } => {}
        }
        let complete = self
            .learned
            .is_some_and(|l| l.any() && epoch.types().contains(&l));
        if complete && let Some(epoch) = self.epoch.take() {
            fixes.extend(self.finish(epoch));
        }
        Ok(fixes)
    }

    /// The epoch in progress, if the receiver has been quiet at `now_t_s` (see the module doc).
    /// Call it with each sample's time.
    pub fn flush_stale(&mut self, now_t_s: f64) -> Option<GpsFix> {
        let quiet = self
            .last_sentence_t_s
            .is_some_and(|last_s| now_t_s - last_s > self.quiet_s);
        if quiet && let Some(epoch) = self.epoch.take() {
            self.close_learning(epoch)
        } else {
            None
        }
    }

    /// Close an epoch that ended by itself (the next one began, or the receiver fell quiet):
    /// everything it had is what this receiver sends.
    fn close_learning(&mut self, epoch: Epoch) -> Option<GpsFix> {
        let types = epoch.types();
        self.learned = Some(self.learned.map_or(types, |l| l.union(&types)));
        self.finish(epoch)
    }

    /// The epoch in progress, whatever it has (at the end of the data).
    pub fn flush(&mut self) -> Option<GpsFix> {
        let epoch = self.epoch.take()?;
        self.finish(epoch)
    }

    fn finish(&mut self, epoch: Epoch) -> Option<GpsFix> {
        self.last_closed_utc_ms = epoch.utc_ms.or(self.last_closed_utc_ms);
        let Some(gga) = &epoch.gga else {
            self.counts.epochs_without_gga += 1;
            return None;
        };
        let valid = gga.quality != 0
            && epoch.rmc.as_ref().is_none_or(|r| r.valid)
            && epoch.vtg.as_ref().is_none_or(|v| v.valid);
        // A fix needs its height too (a GGA without altitude is no 3D fix), and passes the one
        // rule of every source for where a fix can be.
        let position = gga
            .geodetic()
            .filter(|_| valid && gga.alt_m.is_some())
            .filter(crate::geodesy::plausible);
        self.counts.fixes += 1;
        if position.is_none() {
            self.counts.fixes_without_position += 1;
        }
        Some(GpsFix {
            t_s: epoch.first_t_s,
            position,
            accuracy_m: gga.hdop.map_or(f64::INFINITY, |h| h * UERE_M),
            satellites: gga.satellites.unwrap_or(0),
            nmea: epoch.nmea,
        })
    }
}

/// Fixes from a line's own position columns (an IMU board with a GPS that prints the
/// position in every line): a fix each time the position changes. Such lines carry no
/// accuracy or satellites: the accuracy is infinite (unknown), satellites 0. A position of
/// exactly 0°, 0° is a firmware's "no fix" placeholder and gives a fix without a position.
#[derive(Debug, Clone, Default)]
pub struct ColumnFixes {
    last: Option<Geodetic>,
}

impl ColumnFixes {
    pub fn push(&mut self, p: Geodetic, t_s: f64) -> Option<GpsFix> {
        if self.last == Some(p) {
            return None;
        }
        self.last = Some(p);
        let valid = crate::geodesy::plausible(&p);
        Some(GpsFix {
            t_s,
            position: valid.then_some(p),
            accuracy_m: f64::INFINITY,
            satellites: 0,
            nmea: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmea::{self as nmea_writer, FixFields};
    use nalgebra::Vector3;

    const GGA: &str = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
    const RMC: &str = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
    const VTG: &str = "$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48";

    fn fields(utc_s: f64, position: Option<(f64, f64, f64)>) -> FixFields {
        FixFields {
            utc_s,
            position,
            satellites: 7,
            hdop: 1.5,
            speed_m_s: 1.0,
            course_deg: 90.0,
        }
    }

    /// The simulator's inverse, about an origin.
    fn geodetic(origin: (f64, f64, f64), p: Vector3<f64>) -> (f64, f64, f64) {
        let o = Geodetic {
            lat_deg: origin.0,
            lon_deg: origin.1,
            alt_m: origin.2,
        };
        let g = crate::geodesy::geodetic_at(&o, &p);
        (g.lat_deg, g.lon_deg, g.alt_m)
    }

    #[test]
    fn the_writers_epochs_become_fixes_that_land_in_enu_about_the_first() {
        let origin = (47.376_3, 8.547_7, 470.0);
        let path = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(10.0, 0.0, 0.0),
            Vector3::new(10.0, 25.0, -2.0),
            Vector3::new(-300.0, 1200.0, 15.0),
        ];
        let mut b = NmeaFixBuilder::new();
        let mut fixes = Vec::new();
        for (k, p) in path.iter().enumerate() {
            let f = fields(43_200.0 + 0.25 * k as f64, Some(geodetic(origin, *p)));
            let t_s = 0.25 * k as f64 + 0.03;
            for line in [nmea_writer::gga(&f), nmea_writer::rmc(&f)] {
                fixes.extend(b.push(&line, t_s).unwrap());
            }
        }
        fixes.extend(b.flush());
        assert_eq!(fixes.len(), path.len());
        // GGA's altitude is above the geoid: the fix's height is above the ellipsoid again.
        assert!((fixes[0].position.unwrap().alt_m - origin.2).abs() <= 0.05 + 1e-9);
        let world = crate::nav::frame::placed(&fixes);
        for (k, (fix, p)) in fixes.iter().zip(&path).enumerate() {
            assert!((fix.t_s - (0.25 * k as f64 + 0.03)).abs() < 1e-12);
            let got = world[k].unwrap();
            // 5 decimals of minutes ≈ 2 cm, altitude to 0.1 m.
            assert!((got.xy() - p.xy()).norm() < 0.03, "{got} vs {p}");
            assert!((got.z - p.z).abs() <= 0.05 + 1e-9, "{got} vs {p}");
            assert_eq!(fix.satellites, 7);
            assert!((fix.accuracy_m - 1.5 * UERE_M).abs() < 1e-9);
            assert_eq!(fix.nmea.len(), 2);
            assert!(fix.nmea[0].starts_with("$GPGGA") && fix.nmea[1].starts_with("$GPRMC"));
        }
        assert_eq!(b.counts().fixes, 4);
    }

    #[test]
    fn after_learning_an_epoch_completes_without_waiting_for_the_next() {
        let mut b = NmeaFixBuilder::new();
        // Epoch 1: closed only by epoch 2's first sentence.
        assert!(b.push(RMC, 1.0).unwrap().is_empty());
        assert!(b.push(VTG, 1.01).unwrap().is_empty());
        assert!(b.push(GGA, 1.02).unwrap().is_empty());
        let next = |s: &str, hhmmss: &str| {
            let body = &s[1..s.len() - 3];
            let body = body.replacen("123519", hhmmss, 1);
            format!("${body}*{:02X}", crate::nmea::parse::checksum(&body))
        };
        let fixes = b.push(&next(RMC, "123520"), 2.0).unwrap();
        assert_eq!(fixes.len(), 1);
        assert_eq!(fixes[0].t_s, 1.0);
        assert_eq!(fixes[0].nmea.len(), 3);
        let p = fixes[0].position.unwrap();
        assert!((p.lat_deg - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
        assert!(
            (p.alt_m - (545.4 + 46.9)).abs() < 1e-9,
            "above the ellipsoid"
        );
        // Epoch 2 completes at its GGA.
        assert!(b.push(VTG, 2.01).unwrap().is_empty());
        let fixes = b.push(&next(GGA, "123520"), 2.02).unwrap();
        assert_eq!(fixes.len(), 1);
        assert_eq!(fixes[0].t_s, 2.0);
        assert!(b.flush().is_none());
        // Other sentence types in between are ignored.
        let gsv = "$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*74";
        assert!(b.push(gsv, 2.5).unwrap().is_empty());
        assert_eq!(b.counts().other_sentences, 1);
    }

    #[test]
    fn no_fix_epochs_have_no_position_and_a_bad_sentence_changes_nothing() {
        let mut b = NmeaFixBuilder::new();
        let lost = fields(43_200.0, None);
        b.push(&nmea_writer::gga(&lost), 0.0).unwrap();
        b.push(&nmea_writer::rmc(&lost), 0.0).unwrap();
        let fix = b.flush().unwrap();
        assert_eq!(fix.position, None);
        assert_eq!(fix.satellites, 0);
        // GGA says 1 but RMC says V: no fix either.
        let rmc_v = "$GPRMC,123519,V,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W";
        let body = &rmc_v[1..];
        let rmc_v = format!("{rmc_v}*{:02X}", crate::nmea::parse::checksum(body));
        b.push(GGA, 1.0).unwrap();
        b.push(&rmc_v, 1.0).unwrap();
        assert_eq!(b.flush().unwrap().position, None);
        let e = b.push(&GGA.replace("*47", "*46"), 2.0).unwrap_err();
        assert!(matches!(e, NmeaError::ChecksumMismatch { .. }));
        assert!(b.flush().is_none());
        assert_eq!(b.counts().rejected, 1);
    }

    #[test]
    fn a_quiet_receiver_closes_its_epoch_and_late_sentences_are_left_out() {
        let mut b = NmeaFixBuilder::for_baud(9_600);
        assert!((b.quiet_s() - 0.171).abs() < 1e-3);
        b.push(GGA, 5.0).unwrap();
        // A GSV keeps the epoch open: the receiver is still talking.
        b.push(
            "$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*74",
            5.15,
        )
        .unwrap();
        assert!(b.flush_stale(5.3).is_none());
        let fix = b.flush_stale(5.33).unwrap();
        assert_eq!(fix.t_s, 5.0);
        // The RMC of that epoch, late: not an epoch of its own.
        assert!(b.push(RMC, 5.5).unwrap().is_empty());
        assert!(b.flush().is_none());
        assert_eq!(b.counts().late_sentences, 1);
        assert_eq!(b.counts().epochs_without_gga, 0);
        // An epoch with only an RMC is no fix.
        let rmc = RMC.replace("123519", "123520");
        let body = &rmc[1..rmc.len() - 3];
        let rmc = format!("${body}*{:02X}", crate::nmea::parse::checksum(body));
        b.push(&rmc, 6.0).unwrap();
        assert!(b.flush().is_none());
        assert_eq!(b.counts().epochs_without_gga, 1);
        assert_eq!(NmeaFixBuilder::for_baud(115_200).quiet_s(), MIN_QUIET_S);
    }

    #[test]
    fn column_positions_give_a_fix_when_they_change() {
        let mut c = ColumnFixes::default();
        let p = Geodetic {
            lat_deg: 47.0,
            lon_deg: 8.0,
            alt_m: 400.0,
        };
        let zero = Geodetic {
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        };
        let none = c.push(zero, 0.0).unwrap();
        assert_eq!(none.position, None);
        let first = c.push(p, 0.1).unwrap();
        assert_eq!(first.position, Some(p));
        assert!(c.push(p, 0.2).is_none());
        let north = Geodetic {
            lat_deg: 47.001,
            ..p
        };
        let fix = c.push(north, 0.3).unwrap();
        let world = crate::nav::frame::placed(&[none, first, fix.clone()]);
        assert_eq!(world[0], None, "a placeholder is not the origin");
        assert!(world[1].unwrap().norm() < 1e-9);
        let y = world[2].unwrap().y;
        assert!(
            // pymap3d 3.x: geodetic2enu(47.001, 8, 400, 47, 8, 400).
            (y - 111.177_832_567).abs() < 1e-6,
            "{y}"
        );
        assert!(fix.accuracy_m.is_infinite() && fix.nmea.is_empty());
    }

    #[test]
    fn east_across_the_antimeridian_is_the_short_way() {
        let origin = Geodetic {
            lat_deg: 0.0,
            lon_deg: 179.9999,
            alt_m: 0.0,
        };
        let e = crate::geodesy::enu_about(
            &origin,
            &Geodetic {
                lat_deg: 0.0,
                lon_deg: -179.9999,
                alt_m: 0.0,
            },
        );
        assert!(
            (e.x - 0.0002f64.to_radians() * crate::geodesy::normal_radius_m(0.0)).abs() < 1e-3,
            "{e}"
        );
    }
}

//! A GPS log given beside an IMU log (`import LOG --gps FILE`): the fixes of a receiver or of a
//! GNSS solution, merged into the IMU's samples by time, as the gnss-ins-sim directory's
//! `gps-0.csv`. Two forms, told apart by the first data line:
//!
//! - **Columns** (CSV or whitespace): `time, latitude (°), longitude (°), height (m)`, and
//!   optionally the 1 σ of latitude, longitude and height in metres — the layout of the GNSS
//!   position files published with GNSS/INS toolboxes (KF-GINS's `GNSS-RTK.txt`, for one). The
//!   time is in the IMU log's time column's clock and unit (both in GPS seconds of week, say).
//!   A first line that is not numbers is a header; lines starting with `#`, `%` or `//` are
//!   comments.
//! - **NMEA** (lines starting with `$`): an epoch per UTC time — the GGA that gives the
//!   position and the RMC and GST of the same time, and a VTG (which has no time) with the
//!   epoch it arrives in, in whatever order the receiver sends them (a u-blox sends RMC, VTG,
//!   GGA) — so the filter also reads their velocity and σ; its time is that UTC time of day in
//!   seconds (past midnight it keeps counting), which must then be the IMU log's clock too.
//!   The σ is HDOP × 2.5 m, as on the serial port, unless a GST says.
//!
//! A line that is neither is counted and left out (the import's summary says how many); a
//! file without a single fix is an error.

use super::tokenize::{self, Delimiter};
use crate::geodesy::Geodetic;
use crate::nmea::parse::{NmeaSentence, parse_sentence, sentence_utc_s};
use anyhow::{Context, Result, bail};
use std::path::Path;

/// One fix of a separate GPS file (or of gnss-ins-sim's `gps-0.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct FileFix {
    /// In the IMU log's time column's clock and unit, converted to seconds.
    pub device_t_s: f64,
    /// None: the receiver had no position (a GGA of quality 0).
    pub position: Option<Geodetic>,
    /// 1 σ horizontal accuracy per axis, m, where the file gives one.
    pub accuracy_m: Option<f64>,
    /// The epoch's NMEA sentences (an NMEA file), for the filter's velocity and σ.
    pub nmea: Vec<String>,
}

/// A GPS file read into memory (a few fixes a second: small beside the IMU log).
#[derive(Debug, Clone, Default)]
pub struct GpsFile {
    pub fixes: Vec<FileFix>,
    /// Lines that are neither a fix nor a comment nor the header.
    pub lines_skipped: u64,
    /// The first of them: its line number (from 1) and why.
    pub first_skipped: Option<(usize, String)>,
}

impl GpsFile {
    fn skip(&mut self, line_no: usize, why: impl Into<String>) {
        self.lines_skipped += 1;
        if self.first_skipped.is_none() {
            self.first_skipped = Some((line_no, why.into()));
        }
    }
}

/// Seconds in a day: an NMEA file's time of day wraps at midnight.
const DAY_S: f64 = 86_400.0;

/// Read a GPS file. `time_scale` converts its time column to seconds (the IMU log's time unit).
pub fn read(path: &Path, time_scale: f64) -> Result<GpsFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the GPS file {}", path.display()))?;
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !is_comment(l));
    let file = match first {
        Some(l) if l.starts_with('$') => read_nmea(&text),
        _ => read_columns(&text, time_scale),
    };
    if file.fixes.is_empty() {
        let first = file
            .first_skipped
            .as_ref()
            .map(|(line, why)| format!("; line {line}: {why}"))
            .unwrap_or_default();
        bail!(
            "{}: no GPS fix in it (expected columns time, latitude °, longitude °, height m \
             [, σ latitude, σ longitude, σ height m], or NMEA GGA sentences){first}",
            path.display()
        );
    }
    Ok(file)
}

fn is_comment(line: &str) -> bool {
    line.starts_with('#') || line.starts_with('%') || line.starts_with("//")
}

fn read_columns(text: &str, time_scale: f64) -> GpsFile {
    let mut file = GpsFile::default();
    let mut spans = Vec::new();
    let mut header_allowed = true;
    for (k, line) in text.lines().map(str::trim).enumerate() {
        if line.is_empty() || is_comment(line) {
            continue;
        }
        tokenize::split(line, Delimiter::Auto, &mut spans);
        let values: Vec<Option<f64>> = spans
            .iter()
            .map(|r| line[r.clone()].trim().parse::<f64>().ok())
            .collect();
        let number = |i: usize| values.get(i).copied().flatten().filter(|v| v.is_finite());
        let (Some(t), Some(lat), Some(lon), Some(h)) = (number(0), number(1), number(2), number(3))
        else {
            if !header_allowed {
                file.skip(
                    k + 1,
                    "not a fix (time, latitude, longitude, height as numbers)",
                );
            }
            header_allowed = false;
            continue;
        };
        header_allowed = false;
        let accuracy_m = match (number(4), number(5)) {
            (Some(s_lat), Some(s_lon)) => Some(s_lat.max(s_lon)),
            _ => None,
        };
        file.fixes.push(FileFix {
            device_t_s: t * time_scale,
            position: Some(Geodetic {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: h,
            }),
            accuracy_m,
            nmea: Vec::new(),
        });
    }
    // Merged into the samples by time, so they must be in time order.
    file.fixes
        .sort_by(|a, b| a.device_t_s.total_cmp(&b.device_t_s));
    file
}

/// The sentences of one UTC time, while they are gathered.
struct Epoch {
    utc_s: f64,
    fix: Option<(Option<Geodetic>, Option<f64>)>,
    nmea: Vec<String>,
    first_line: usize,
}

fn read_nmea(text: &str) -> GpsFile {
    let mut file = GpsFile::default();
    let mut epochs: Vec<Epoch> = Vec::new();
    // Untimed sentences (VTG) that came before any timed one.
    let mut waiting: Vec<(usize, String)> = Vec::new();
    for (k, line) in text.lines().map(str::trim).enumerate() {
        if line.is_empty() || is_comment(line) {
            continue;
        }
        let sentence = match parse_sentence(line) {
            Ok(s) => s,
            Err(e) => {
                file.skip(k + 1, format!("not an NMEA sentence: {e}"));
                continue;
            }
        };
        let utc_s = match &sentence {
            NmeaSentence::Gga(g) => g.utc_s,
            NmeaSentence::Rmc(r) => r.utc_s,
            NmeaSentence::Vtg(_) => None,
            NmeaSentence::Other { .. } => sentence_utc_s(line),
        };
        match utc_s {
            // A new time opens a new epoch (one receiver sends an epoch's sentences together).
            Some(t) if epochs.last().is_none_or(|e| (e.utc_s - t).abs() > 1e-3) => {
                let mut nmea: Vec<String> = waiting.drain(..).map(|(_, l)| l).collect();
                nmea.push(line.to_string());
                epochs.push(Epoch {
                    utc_s: t,
                    fix: None,
                    nmea,
                    first_line: k + 1,
                });
            }
            Some(_) => {
                if let Some(e) = epochs.last_mut() {
                    e.nmea.push(line.to_string());
                }
            }
            None => match epochs.last_mut() {
                Some(e) => e.nmea.push(line.to_string()),
                None => waiting.push((k + 1, line.to_string())),
            },
        }
        if let NmeaSentence::Gga(gga) = sentence
            && let Some(e) = epochs.last_mut()
        {
            let position = gga.geodetic();
            let accuracy_m = gga.hdop.map(|h| h * crate::source::serial::gps::UERE_M);
            e.fix = Some((position, accuracy_m));
        }
    }
    for (line, _) in waiting {
        file.skip(line, "a sentence without a time and no epoch to join");
    }
    let mut day_offset_s = 0.0;
    let mut last_utc_s: Option<f64> = None;
    for e in epochs {
        let Some((position, accuracy_m)) = e.fix else {
            // RMC and GST without a GGA: no position to place.
            file.skip(e.first_line, "an epoch without a GGA (no position)");
            continue;
        };
        if last_utc_s.is_some_and(|last| e.utc_s + DAY_S / 2.0 < last) {
            day_offset_s += DAY_S;
        }
        last_utc_s = Some(e.utc_s);
        file.fixes.push(FileFix {
            device_t_s: e.utc_s + day_offset_s,
            position,
            accuracy_m,
            nmea: e.nmea,
        });
    }
    file
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str, time_scale: f64) -> Result<GpsFile> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("gps.txt");
        std::fs::write(&path, text).unwrap();
        read(&path, time_scale)
    }

    #[test]
    fn columns_with_a_header_sigmas_and_a_garbage_line() {
        let f = read_text(
            "% GNSS solution\nweek_s lat lon h s_lat s_lon s_h\n\
             456300.0 30.444 114.471 20.9 0.005 0.004 0.008\n\
             garbage here\n\
             456301.0,30.4441,114.4711,21.0\n",
            1.0,
        )
        .unwrap();
        assert_eq!(f.fixes.len(), 2);
        assert_eq!(f.lines_skipped, 1);
        assert_eq!(f.fixes[0].device_t_s, 456300.0);
        assert_eq!(f.fixes[0].accuracy_m, Some(0.005));
        assert_eq!(f.fixes[1].accuracy_m, None);
        let p = f.fixes[1].position.unwrap();
        assert!((p.lat_deg - 30.4441).abs() < 1e-12 && (p.alt_m - 21.0).abs() < 1e-12);
        // A millisecond time column.
        let f = read_text("1000 47.0 8.0 400\n2000 47.0 8.0 400\n", 1e-3).unwrap();
        assert_eq!(f.fixes[1].device_t_s, 2.0);
    }

    #[test]
    fn nmea_epochs_gather_their_sentences_and_keep_counting_past_midnight() {
        let gga = |hms: &str| {
            crate::nmea::sentence(&format!(
                "GPGGA,{hms},4723.0000,N,00832.0000,E,1,08,0.9,400.0,M,48.0,M,,"
            ))
        };
        let rmc = crate::nmea::sentence(
            "GPRMC,235959.00,A,4723.0000,N,00832.0000,E,10.0,90.0,161226,,,A",
        );
        let text = format!(
            "{}\n{rmc}\n{}\n$GPGGA,broken*00\n",
            gga("235959.00"),
            gga("000000.00")
        );
        let f = read_text(&text, 1.0).unwrap();
        assert_eq!(f.fixes.len(), 2);
        assert_eq!(f.lines_skipped, 1);
        assert_eq!(f.fixes[0].nmea.len(), 2, "the RMC joins its GGA's epoch");
        assert_eq!(f.fixes[1].device_t_s, 86_400.0);
        let p = f.fixes[0].position.unwrap();
        assert!((p.lat_deg - (47.0 + 23.0 / 60.0)).abs() < 1e-9);
        assert!((p.alt_m - 448.0).abs() < 1e-9, "height above the ellipsoid");
        assert!((f.fixes[0].accuracy_m.unwrap() - 0.9 * 2.5).abs() < 1e-12);
    }

    #[test]
    fn a_u_blox_epoch_in_its_own_order_keeps_its_velocity() {
        // u-blox: RMC, VTG, GGA for each epoch; the RMC's speed must stay with its own GGA.
        let epoch = |hms: &str, knots: f64| {
            [
                crate::nmea::sentence(&format!(
                    "GPRMC,{hms},A,4723.0000,N,00832.0000,E,{knots:.1},90.0,161226,,,A"
                )),
                crate::nmea::sentence(&format!("GPVTG,90.0,T,,M,{knots:.1},N,,K,A")),
                crate::nmea::sentence(&format!(
                    "GPGGA,{hms},4723.0000,N,00832.0000,E,1,08,0.9,400.0,M,48.0,M,,"
                )),
            ]
            .join("\n")
        };
        let text = format!("{}\n{}\n", epoch("120000.00", 1.0), epoch("120001.00", 5.0));
        let f = read_text(&text, 1.0).unwrap();
        assert_eq!((f.fixes.len(), f.lines_skipped), (2, 0));
        for (fix, knots) in f.fixes.iter().zip(["1.0", "5.0"]) {
            assert_eq!(fix.nmea.len(), 3);
            // Its RMC and VTG carry its own speed.
            assert!(
                fix.nmea[..2]
                    .iter()
                    .all(|l| l.contains(&format!(",{knots},"))),
                "{:?}",
                fix.nmea
            );
        }
        assert_eq!(f.fixes[1].device_t_s, 12.0 * 3600.0 + 1.0);
    }

    #[test]
    fn a_file_without_fixes_is_an_error() {
        let e = read_text("time lat lon\nnothing\n", 1.0).unwrap_err();
        assert!(format!("{e:#}").contains("no GPS fix in it"), "{e:#}");
        // NMEA without checksums: the reason is named, with its line.
        let e = read_text(
            "$GPGGA,120000.00,4723.0000,N,00832.0000,E,1,08,0.9,400.0,M,48.0,M,,\n",
            1.0,
        )
        .unwrap_err();
        assert!(
            format!("{e:#}").contains("line 1: not an NMEA sentence"),
            "{e:#}"
        );
    }
}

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
//! - **NMEA** (lines starting with `$`): an epoch per GGA, with the RMC, VTG and GST
//!   sentences that follow it (so the filter also reads their velocity and σ); its time is the
//!   GGA's UTC time of day in seconds (past midnight it keeps counting), which must then be
//!   the IMU log's clock too. The σ is HDOP × 2.5 m, as on the serial port, unless a GST says.
//!
//! A line that is neither is counted and left out (the import's summary says how many); a
//! file without a single fix is an error.

use super::tokenize::{self, Delimiter};
use crate::geodesy::Geodetic;
use crate::nmea::parse::{NmeaSentence, parse_sentence};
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
        bail!(
            "{}: no GPS fix in it (expected columns time, latitude °, longitude °, height m \
             [, σ latitude, σ longitude, σ height m], or NMEA GGA sentences)",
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
    for line in text.lines().map(str::trim) {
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
                file.lines_skipped += 1;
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

fn read_nmea(text: &str) -> GpsFile {
    let mut file = GpsFile::default();
    let mut day_offset_s = 0.0;
    let mut last_utc_s: Option<f64> = None;
    for line in text.lines().map(str::trim) {
        if line.is_empty() || is_comment(line) {
            continue;
        }
        let Ok(sentence) = parse_sentence(line) else {
            file.lines_skipped += 1;
            continue;
        };
        match sentence {
            NmeaSentence::Gga(gga) => {
                let Some(utc_s) = gga.utc_s else {
                    // A fix without a time cannot be placed among the samples.
                    file.lines_skipped += 1;
                    continue;
                };
                if last_utc_s.is_some_and(|last| utc_s + DAY_S / 2.0 < last) {
                    day_offset_s += DAY_S;
                }
                last_utc_s = Some(utc_s);
                let position = gga.position.filter(|_| gga.quality > 0).map(|p| Geodetic {
                    lat_deg: p.lat_deg,
                    lon_deg: p.lon_deg,
                    // Above the ellipsoid: GGA's altitude is above the geoid.
                    alt_m: gga.alt_m.unwrap_or(0.0) + gga.geoid_separation_m.unwrap_or(0.0),
                });
                file.fixes.push(FileFix {
                    device_t_s: utc_s + day_offset_s,
                    position,
                    accuracy_m: gga.hdop.map(|h| h * crate::source::serial::gps::UERE_M),
                    nmea: vec![line.to_string()],
                });
            }
            // RMC, VTG, GST (and anything else well-formed) belong to the epoch they follow.
            _ => match file.fixes.last_mut() {
                Some(epoch) => epoch.nmea.push(line.to_string()),
                None => file.lines_skipped += 1,
            },
        }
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
    fn a_file_without_fixes_is_an_error() {
        let e = read_text("time lat lon\nnothing\n", 1.0).unwrap_err();
        assert!(format!("{e:#}").contains("no GPS fix in it"), "{e:#}");
    }
}

//! A gnss-ins-sim output directory as one log: `time.csv`, `accel-0.csv`, `gyro-0.csv` and,
//! if present, `mag-0.csv` read line-parallel (columns 1, 2..4, 5..7, 8..10 of the joined
//! line), and the GPS receiver's `gps-0.csv` (latitude, longitude, altitude, velocities).
//!
//! gnss-ins-sim writes GPS at its own rate with the epochs' times in `gps_time.csv`, so the
//! fixes are read into memory (a few per second) and merged into the samples by time. A
//! `gps-0.csv` without `gps_time.csv` is read as further parallel columns if it has as many
//! lines as `time.csv`. Latitude and longitude are in the unit the header names (the
//! simulator writes `(deg)` by default and `(rad)` when asked), degrees otherwise.

use super::gps_file::FileFix;
use super::lines::{LogLines, check_parallel_lengths};
use super::mapping::{ColumnMap, ColumnRef, Group};
use super::reader::{Geodetic, parse_number};
use super::tokenize::{self, Delimiter};
use super::units::{AngleUnit, Unit};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// The IMU files in the order of their columns in the joined line.
const IMU_FILES: [&str; 3] = ["time.csv", "accel-0.csv", "gyro-0.csv"];
const MAG_FILE: &str = "mag-0.csv";
const GPS_FILE: &str = "gps-0.csv";
const GPS_TIME_FILE: &str = "gps_time.csv";

/// A directory opened for reading.
pub struct SimDir {
    pub dir: PathBuf,
    /// The line-parallel files.
    pub files: Vec<PathBuf>,
    /// Lines in each (all have as many).
    pub lines: u64,
    /// The mapping, with GPS columns added when `gps-0.csv` is read in parallel.
    pub map: ColumnMap,
    /// GPS fixes from `gps-0.csv` at `gps_time.csv`'s times (device time, s).
    pub fixes: Vec<FileFix>,
    /// GPS lines that could not be used.
    pub gps_lines_skipped: u64,
}

impl SimDir {
    /// Check a directory (or a file in it) and its files' lengths.
    pub fn open(path: &Path, map: &ColumnMap) -> Result<Self> {
        let dir = if path.is_dir() {
            path.to_path_buf()
        } else {
            match path.parent() {
                // A bare file name's parent is "": the current directory.
                Some(p) if path.is_file() && p.as_os_str().is_empty() => PathBuf::from("."),
                Some(p) if path.is_file() => p.to_path_buf(),
                _ => bail!("{}: no such directory", path.display()),
            }
        };
        let mut files = Vec::new();
        for name in IMU_FILES {
            let p = dir.join(name);
            if !p.is_file() {
                // Given a file, name the file: the user's mistake is the preset, or the file.
                let given = if path.is_dir() {
                    String::new()
                } else {
                    format!(" ({} was given)", path.display())
                };
                bail!(
                    "{}: not a gnss-ins-sim output directory{given}: {name} is missing (the preset \
                     reads the directory of time.csv, accel-0.csv, gyro-0.csv)",
                    dir.display(),
                );
            }
            files.push(p);
        }
        let mut map = map.clone();
        if dir.join(MAG_FILE).is_file() {
            files.push(dir.join(MAG_FILE));
        } else if map.mag.as_ref().is_some_and(|m| m.optional) {
            // Columns 8..10 are the magnetometer's only when its file is there (GPS columns
            // may follow the gyro's instead).
            map.mag = None;
        } else if map.mag.is_some() {
            bail!(
                "{}: the mapping reads a magnetometer, but {MAG_FILE} is missing",
                dir.display()
            );
        }
        let lines = check_parallel_lengths(&files)
            .with_context(|| format!("{}: gnss-ins-sim files", dir.display()))?;
        let mut fixes = Vec::new();
        let mut gps_lines_skipped = 0;
        let gps = dir.join(GPS_FILE);
        let gps_time = dir.join(GPS_TIME_FILE);
        if gps.is_file() && map.gps.is_none() {
            if gps_time.is_file() {
                (fixes, gps_lines_skipped) = read_fixes(&gps_time, &gps)?;
            } else {
                let gps_lines = super::lines::count_lines(&gps)?;
                if gps_lines != lines {
                    bail!(
                        "{}: {GPS_FILE} has {gps_lines} lines but {} has {lines}, and there is no \
                         {GPS_TIME_FILE} to give its fixes' times",
                        dir.display(),
                        IMU_FILES[0]
                    );
                }
                // Three more columns after the IMU files' 7 (or 10 with a magnetometer).
                let first = 1 + 3 * (files.len() - 1) + 1;
                map.gps = Some(Group {
                    columns: (first..first + 3).map(ColumnRef::Index).collect(),
                    unit: None,
                    optional: false,
                });
                files.push(gps);
            }
        }
        Ok(SimDir {
            dir,
            files,
            lines,
            map,
            fixes,
            gps_lines_skipped,
        })
    }

    /// A fresh reader of the joined lines.
    pub fn lines(&self) -> Result<LogLines> {
        LogLines::open_parallel(&self.files)
    }
}

/// Fixes from a time file and a position file, line by line; lines that are not numbers are
/// counted and left out (the IMU data does not depend on them).
fn read_fixes(time_path: &Path, gps_path: &Path) -> Result<(Vec<FileFix>, u64)> {
    let mut lines = LogLines::open_parallel(&[time_path.to_path_buf(), gps_path.to_path_buf()])
        .context("gnss-ins-sim GPS files")?;
    let mut spans = Vec::new();
    let mut degrees_per_unit = AngleUnit::Deg.degrees();
    let (mut fixes, mut skipped, mut header_seen) = (Vec::new(), 0, false);
    while let Some((_, line)) = lines.next_line()? {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        tokenize::split(line, Delimiter::Comma, &mut spans);
        let field = |i: usize| spans.get(i).map_or("", |r| &line[r.clone()]);
        let values: Option<Vec<f64>> = (0..4)
            .map(|i| parse_number(field(i), false).filter(|v| v.is_finite()))
            .collect();
        match values {
            Some(v) => fixes.push(FileFix {
                device_t_s: v[0],
                position: Some(Geodetic {
                    lat_deg: v[1] * degrees_per_unit,
                    lon_deg: v[2] * degrees_per_unit,
                    alt_m: v[3],
                }),
                accuracy_m: None,
                nmea: Vec::new(),
            }),
            None if !header_seen && fixes.is_empty() => {
                // The header: `gps_time (sec),gps_lat (deg),gps_lon (deg),gps_alt (m),…`.
                header_seen = true;
                if let Some(u) = AngleUnit::from_header(field(1)) {
                    degrees_per_unit = u.degrees();
                }
            }
            None => skipped += 1,
        }
    }
    // Merged into the samples by time, so they must be in time order.
    fixes.sort_by(|a, b| a.device_t_s.total_cmp(&b.device_t_s));
    Ok((fixes, skipped))
}

#[cfg(test)]
mod tests {
    use crate::sample::SourceItem;
    use crate::source::Source;
    use crate::source::import::EventLevel;
    use crate::source::import::file_source::ImportSource;
    use crate::source::import::file_source::tests::{drain, notes, samples};
    use crate::source::import::presets::preset;
    use nalgebra::Vector3;
    use std::path::{Path, PathBuf};

    /// Real logs kept in the repository for the tests (`tests/data/README.md` describes
    /// them); `LOWCOST_INS_TEST_DATA` points elsewhere.
    const TEST_DATA_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

    fn real_log(board: &str) -> PathBuf {
        let base = std::env::var("LOWCOST_INS_TEST_DATA").unwrap_or_else(|_| TEST_DATA_DIR.into());
        let dir = Path::new(&base).join("gnss-ins-sim-static").join(board);
        assert!(
            dir.is_dir(),
            "test data missing: {} (set LOWCOST_INS_TEST_DATA to the shared data directory)",
            dir.display()
        );
        dir
    }

    /// The accelerometer file's values, as written (FRD).
    fn raw_accel(dir: &Path) -> Vec<[f64; 3]> {
        std::fs::read_to_string(dir.join("accel-0.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
            .collect()
    }

    fn mean(v: &[Vector3<f64>]) -> Vector3<f64> {
        v.iter().sum::<Vector3<f64>>() / v.len() as f64
    }

    fn tilt_deg(a: &Vector3<f64>) -> f64 {
        (a.z / a.norm()).acos().to_degrees()
    }

    fn check_real_log(board: &str, tilt_expected_deg: f64) {
        let dir = real_log(board);
        let mut src = ImportSource::open(&dir, &preset("gnss-ins-sim").unwrap()).unwrap();
        assert!((src.rate_hz() - 100.0).abs() < 0.01, "{}", src.rate_hz());
        assert_eq!(src.expected_samples(), Some(1000));
        let items = drain(&mut src);
        let s = samples(&items);
        assert_eq!(s.len(), 1000);
        let n = notes(&items);
        assert_eq!(n.len(), 1, "{n:?}");
        assert_eq!(n[0].0, EventLevel::Info, "{}", n[0].1);
        assert!((s[999].t_s - 9.99).abs() < 1e-9);
        assert!(
            s.iter()
                .all(|s| s.mag_body_ut.is_none() && s.temp_c.is_none())
        );

        // FRD → ours, exactly: (y, x, −z).
        let raw = raw_accel(&dir);
        for (k, r) in raw.iter().enumerate().step_by(97) {
            assert_eq!(s[k].accel_body_m_s2, Vector3::new(r[1], r[0], -r[2]));
        }

        // At rest (the first and last 1.5 s): +9.8 m/s² up, the README's tilt.
        let accel: Vec<Vector3<f64>> = s.iter().map(|s| s.accel_body_m_s2).collect();
        for rest in [&accel[..150], &accel[850..]] {
            let a = mean(rest);
            assert!((a.z - 9.81).abs() < 0.05, "{board}: {a}");
            let tilt = tilt_deg(&a);
            assert!(
                (tilt - tilt_expected_deg).abs() < 0.1,
                "{board}: tilt {tilt}°"
            );
        }

        // The turn is about our z: one turn clockwise seen from above (positive about FRD's
        // down axis, so negative about our up axis).
        let dt = 0.01;
        let integral = |f: &dyn Fn(&Vector3<f64>) -> f64| -> f64 {
            s.iter().map(|s| f(&s.gyro_body_rad_s)).sum::<f64>() * dt
        };
        let heading_deg = integral(&|g| g.z).to_degrees();
        let abs_z = integral(&|g| g.z.abs());
        let abs_xy = integral(&|g| g.x.abs() + g.y.abs());
        assert!(
            heading_deg < -300.0 && heading_deg > -400.0,
            "{board}: {heading_deg}°"
        );
        assert!(
            abs_xy < 0.05 * abs_z,
            "{board}: |x|+|y| {abs_xy} vs |z| {abs_z}"
        );
        let summary = src.summary();
        assert_eq!(summary.samples, 1000);
        assert_eq!(summary.skipped.total(), 0);
        assert!(summary.timeline.max_interval_error_s.unwrap() < 1e-6);
    }

    #[test]
    fn bosch_log() {
        check_real_log("bosch", 0.9);
    }

    #[test]
    fn nxp_log() {
        check_real_log("nxp", 0.6);
    }

    #[test]
    fn a_file_in_the_directory_opens_the_directory() {
        let dir = real_log("nxp");
        let src = ImportSource::open(dir.join("time.csv"), &preset("gnss-ins-sim").unwrap());
        assert_eq!(src.unwrap().expected_samples(), Some(1000));
    }

    fn sim_dir(files: &[(&str, &str)]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for (name, text) in files {
            std::fs::write(dir.path().join(name), text).unwrap();
        }
        dir
    }

    const TIME: &str = "time (sec)\n0.0\n0.1\n0.2\n0.3\n";
    const ACCEL: &str =
        "accel_x (m/s^2),accel_y (m/s^2),accel_z (m/s^2)\n0,0,-9.8\n0,0,-9.8\n0,0,-9.8\n0,0,-9.8\n";
    const GYRO: &str = "gyro_x (rad/s),gyro_y (rad/s),gyro_z (rad/s)\n1,2,3\n1,2,3\n1,2,3\n1,2,3\n";

    #[test]
    fn units_come_from_the_headers_and_mag_is_used_when_present() {
        let dir = sim_dir(&[
            ("time.csv", TIME),
            ("accel-0.csv", ACCEL),
            ("gyro-0.csv", GYRO),
            (
                "mag-0.csv",
                "mag_x (uT),mag_y (uT),mag_z (uT)\n10,20,30\n10,20,30\n10,20,30\n10,20,30\n",
            ),
        ]);
        let s = samples(&drain(
            &mut ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()).unwrap(),
        ));
        assert_eq!(s.len(), 4);
        assert_eq!(s[0].gyro_body_rad_s, Vector3::new(2.0, 1.0, -3.0));
        assert_eq!(s[0].accel_body_m_s2, Vector3::new(0.0, 0.0, 9.8));
        assert_eq!(s[0].mag_body_ut, Some(Vector3::new(20.0, 10.0, -30.0)));
    }

    #[test]
    fn files_of_different_lengths_are_an_error_naming_them() {
        let dir = sim_dir(&[
            ("time.csv", TIME),
            ("accel-0.csv", ACCEL),
            (
                "gyro-0.csv",
                "gyro_x (deg/s),gyro_y (deg/s),gyro_z (deg/s)\n1,2,3\n",
            ),
        ]);
        let e = match ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()) {
            Ok(_) => panic!("opened"),
            Err(e) => format!("{e:#}"),
        };
        assert!(e.contains("lengths differ"), "{e}");
        assert!(
            e.contains("time.csv has 5") && e.contains("accel-0.csv has 5"),
            "{e}"
        );
        assert!(e.contains("gyro-0.csv has 2"), "{e}");

        let dir = sim_dir(&[("time.csv", TIME), ("accel-0.csv", ACCEL)]);
        let e = match ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()) {
            Ok(_) => panic!("opened"),
            Err(e) => format!("{e:#}"),
        };
        assert!(e.contains("gyro-0.csv is missing"), "{e}");
    }

    /// The fixes' times and where the navigation places them (about the first).
    fn fixes(items: &[SourceItem]) -> Vec<(f64, Vector3<f64>)> {
        let fixes = crate::source::common::testing::fix_refs(items);
        let world = crate::nav::frame::placed(fixes.iter().copied());
        fixes
            .iter()
            .zip(world)
            .map(|(f, p)| (f.t_s, p.unwrap()))
            .collect()
    }

    #[test]
    fn gps_at_its_own_times() {
        let lat = 0.8f64; // rad
        let dlat = 1e-6f64;
        let dir = sim_dir(&[
            ("time.csv", TIME),
            ("accel-0.csv", ACCEL),
            ("gyro-0.csv", GYRO),
            ("gps_time.csv", "gps_time (sec)\n0.0\n0.2\n"),
            (
                "gps-0.csv",
                &format!(
                    "gps_lat (rad),gps_lon (rad),gps_alt (m),gps_vN (m/s),gps_vE (m/s),gps_vD (m/s)\n\
                     {lat},0.1,100,0,0,0\n{},0.1,101,0,0,0\n",
                    lat + dlat
                ),
            ),
        ]);
        let items =
            drain(&mut ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()).unwrap());
        let f = fixes(&items);
        assert_eq!(f.len(), 2);
        assert_eq!(f[0], (0.0, Vector3::zeros()));
        assert!((f[1].0 - 0.2).abs() < 1e-12);
        // pymap3d 3.x: geodetic2enu(degrees(0.8 + 1e-6), degrees(0.1), 101, degrees(0.8), …, 100).
        assert!((f[1].1 - Vector3::new(0.0, 6.368_419_584, 0.999_996_815)).norm() < 1e-6);
        // In order: the second fix comes right before the sample at 0.2 s.
        let at = items
            .iter()
            .position(|i| matches!(i, SourceItem::Gps(f) if f.t_s > 0.1))
            .unwrap();
        assert!(matches!(
            &items[at + 1],
            SourceItem::Sample { reading: crate::sample::Reading::Si(s), .. } if s.seq == 2
        ));
    }

    #[test]
    fn gps_without_its_time_file_must_be_line_parallel() {
        let gps = "gps_lat (deg),gps_lon (deg),gps_alt (m)\n47,8,400\n47,8,400\n47.00001,8,400\n47.00001,8,400\n";
        let dir = sim_dir(&[
            ("time.csv", TIME),
            ("accel-0.csv", ACCEL),
            ("gyro-0.csv", GYRO),
            ("gps-0.csv", gps),
        ]);
        let items =
            drain(&mut ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()).unwrap());
        let f = fixes(&items);
        assert_eq!(f.len(), 2, "{f:?}");
        assert!((f[1].0 - 0.2).abs() < 1e-12);

        let dir = sim_dir(&[
            ("time.csv", TIME),
            ("accel-0.csv", ACCEL),
            ("gyro-0.csv", GYRO),
            (
                "gps-0.csv",
                "gps_lat (deg),gps_lon (deg),gps_alt (m)\n47,8,400\n",
            ),
        ]);
        let e = match ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()) {
            Ok(_) => panic!("opened"),
            Err(e) => format!("{e:#}"),
        };
        assert!(
            e.contains("gps-0.csv has 2 lines but time.csv has 5") && e.contains("gps_time.csv"),
            "{e}"
        );
    }

    #[test]
    fn the_source_trait_object_works() {
        let dir = sim_dir(&[
            ("time.csv", TIME),
            ("accel-0.csv", ACCEL),
            ("gyro-0.csv", GYRO),
        ]);
        let mut src: Box<dyn Source> =
            Box::new(ImportSource::open(dir.path(), &preset("gnss-ins-sim").unwrap()).unwrap());
        assert!(src.describe().contains("gnss-ins-sim"));
        let mut n = 0;
        while src.next_item().unwrap().is_some() {
            n += 1;
        }
        assert_eq!(n, 5);
    }
}

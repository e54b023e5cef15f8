//! `--export FILE.csv`: the navigation solution as a plain CSV table for numpy, MATLAB or a
//! spreadsheet, one row per record or thinned to a chosen rate.
//!
//! Columns (the header line names them; units are in the names; frames as in the README):
//!
//! | column | meaning |
//! |---|---|
//! | `t_s` | sensor time, s since the start of acquisition |
//! | `qw, qx, qy, qz` | attitude quaternion `world_from_body` (Hamilton, scalar first, `qw ≥ 0`) |
//! | `bank_deg, pitch_deg, heading_deg` | the seed's Euler angles; heading 0–360° from north, clockwise |
//! | `pos_e_m, pos_n_m, pos_u_m` | position in the world frame (ENU about the start, or about the first GPS fix: `nav::frame`), m |
//! | `vel_e_m_s, vel_n_m_s, vel_u_m_s` | velocity in the world frame, m/s |
//! | `gyro_bias_x_deg_s, …_y_, …_z_` | the gyro bias the levelling has estimated and subtracts (after Null), body frame, °/s |
//! | `accel_x_m_s2, …` `gyro_x_deg_s, …` | the corrected sensor readings in the body frame |
//! | `feedback, initialized` | 1/0: levelling on; velocity and position running |
//! | `filter_…` | with the filter running: the same solution from the filter (`filter_qw` … `filter_gyro_bias_z_deg_s`), its accelerometer bias (`filter_accel_bias_x_m_s2`, …), the sensitivity errors of the gyros it has learnt (`filter_gyro_scale_x_pct`, …: the diagonal of its scale states, %; 0 for a log without a board file), 1 σ of tilt, heading and position (`filter_tilt_sigma_deg`, `filter_heading_sigma_deg`, `filter_pos_sigma_e_m`, …), `filter_at_rest` and `filter_initialized` (1/0), and its position on the Earth, `filter_lat_deg, filter_lon_deg, filter_height_m` (WGS-84 latitude, longitude and ellipsoidal height; NaN until a GPS fix has placed the world) |
//!
//! The columns without a prefix are the seed's levelling (the mode of 2000), those with
//! `filter_` the Kalman filter's, side by side on the same records (one file, columns per
//! mode). Before Initialize, velocity and position are 0 (they start there, seed §6.4); the
//! filter's columns are NaN before it starts. Values are written with Rust's shortest
//! round-trip formatting, so nothing is lost to printing.

use crate::geodesy::{Geodetic, geodetic_at};
use crate::nav::solution::Solution;
use crate::nav::{FilterState, NavState};
use crate::output::NavRecord;
use anyhow::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One column: its name (units in it) and how a value is had. Names and values live in one
/// list, so the header and the rows cannot fall out of step.
type Column<T> = (&'static str, fn(&T) -> f64);

/// The attitude quaternion with w ≥ 0: q and −q are the same attitude, the one with w ≥ 0
/// keeps the columns continuous.
fn q_positive(sol: &Solution) -> nalgebra::Quaternion<f64> {
    let q = *sol.world_from_body.quaternion();
    if q.w < 0.0 { -q } else { q }
}

/// A solution's columns, every mode's: quaternion, the seed's Euler angles, position,
/// velocity, gyro bias.
const SOLUTION: [Column<Solution>; 16] = [
    ("qw", |s| q_positive(s).w),
    ("qx", |s| q_positive(s).i),
    ("qy", |s| q_positive(s).j),
    ("qz", |s| q_positive(s).k),
    ("bank_deg", |s| s.angles.bank_rad.to_degrees()),
    ("pitch_deg", |s| s.angles.pitch_rad.to_degrees()),
    ("heading_deg", |s| s.angles.compass_heading_deg()),
    ("pos_e_m", |s| s.position_world_m.x),
    ("pos_n_m", |s| s.position_world_m.y),
    ("pos_u_m", |s| s.position_world_m.z),
    ("vel_e_m_s", |s| s.velocity_world_m_s.x),
    ("vel_n_m_s", |s| s.velocity_world_m_s.y),
    ("vel_u_m_s", |s| s.velocity_world_m_s.z),
    ("gyro_bias_x_deg_s", |s| {
        s.gyro_bias_body_rad_s.x.to_degrees()
    }),
    ("gyro_bias_y_deg_s", |s| {
        s.gyro_bias_body_rad_s.y.to_degrees()
    }),
    ("gyro_bias_z_deg_s", |s| {
        s.gyro_bias_body_rad_s.z.to_degrees()
    }),
];

/// The corrected sensor readings and the levelling's flags (1/0), after its solution.
const READINGS: [Column<NavState>; 8] = [
    ("accel_x_m_s2", |s| s.imu.accel_body_m_s2.x),
    ("accel_y_m_s2", |s| s.imu.accel_body_m_s2.y),
    ("accel_z_m_s2", |s| s.imu.accel_body_m_s2.z),
    ("gyro_x_deg_s", |s| s.imu.gyro_body_rad_s.x.to_degrees()),
    ("gyro_y_deg_s", |s| s.imu.gyro_body_rad_s.y.to_degrees()),
    ("gyro_z_deg_s", |s| s.imu.gyro_body_rad_s.z.to_degrees()),
    ("feedback", |s| f64::from(u8::from(s.levelling.feedback_on))),
    ("initialized", |s| f64::from(u8::from(s.initialized))),
];

/// The filter's own columns after its solution: accelerometer bias, 1σ, flags (1/0).
const FILTER_EXTRA: [Column<FilterState>; 13] = [
    ("filter_accel_bias_x_m_s2", |f| {
        f.solution.accel_bias_body_m_s2.x
    }),
    ("filter_accel_bias_y_m_s2", |f| {
        f.solution.accel_bias_body_m_s2.y
    }),
    ("filter_accel_bias_z_m_s2", |f| {
        f.solution.accel_bias_body_m_s2.z
    }),
    ("filter_gyro_scale_x_pct", |f| {
        100.0 * f.solution.gyro_scale_error_body[(0, 0)]
    }),
    ("filter_gyro_scale_y_pct", |f| {
        100.0 * f.solution.gyro_scale_error_body[(1, 1)]
    }),
    ("filter_gyro_scale_z_pct", |f| {
        100.0 * f.solution.gyro_scale_error_body[(2, 2)]
    }),
    ("filter_tilt_sigma_deg", |f| {
        f.solution
            .sigma
            .map_or(f64::NAN, |g| g.attitude_world_rad.xy().norm().to_degrees())
    }),
    ("filter_heading_sigma_deg", |f| {
        f.solution
            .sigma
            .map_or(f64::NAN, |g| g.attitude_world_rad.z.to_degrees())
    }),
    ("filter_pos_sigma_e_m", |f| {
        f.solution.sigma.map_or(f64::NAN, |g| g.position_world_m.x)
    }),
    ("filter_pos_sigma_n_m", |f| {
        f.solution.sigma.map_or(f64::NAN, |g| g.position_world_m.y)
    }),
    ("filter_pos_sigma_u_m", |f| {
        f.solution.sigma.map_or(f64::NAN, |g| g.position_world_m.z)
    }),
    ("filter_at_rest", |f| {
        f64::from(u8::from(f.diagnostics.at_rest))
    }),
    ("filter_initialized", |_| 1.0),
];

/// The filter's position on the Earth, after its own columns: what a GNSS/INS data set's
/// reference trajectory gives (latitude, longitude, height), to compare with it directly.
const FILTER_GEODETIC: [Column<Geodetic>; 3] = [
    ("filter_lat_deg", |g| g.lat_deg),
    ("filter_lon_deg", |g| g.lon_deg),
    ("filter_height_m", |g| g.alt_m),
];

/// The header line: `t_s`, the levelling's solution and the readings, then — with the filter
/// running — the filter's solution (prefixed `filter_`) and its own columns.
pub fn header(with_filter: bool) -> String {
    let mut names: Vec<String> = std::iter::once("t_s".to_string())
        .chain(SOLUTION.iter().map(|c| c.0.to_string()))
        .chain(READINGS.iter().map(|c| c.0.to_string()))
        .collect();
    if with_filter {
        names.extend(SOLUTION.iter().map(|c| format!("filter_{}", c.0)));
        names.extend(FILTER_EXTRA.iter().map(|c| c.0.to_string()));
        names.extend(FILTER_GEODETIC.iter().map(|c| c.0.to_string()));
    }
    names.join(",")
}

/// Writes the solution rows.
pub struct NavExport {
    path: PathBuf,
    out: BufWriter<File>,
    /// Minimum spacing of rows, s (0: every record).
    period_s: f64,
    next_t_s: f64,
    rows: u64,
    /// Whether the filter's columns are written (decided by the first record).
    filter_columns: Option<bool>,
    /// One row's values, reused (no allocation per record).
    values: Vec<f64>,
}

impl NavExport {
    /// `rate_hz`: rows per second of sensor time; `None` writes every record.
    pub fn create(path: &Path, rate_hz: Option<f64>) -> Result<Self> {
        let file = File::create(path)
            .with_context(|| format!("--export: cannot create {}", path.display()))?;
        let out = BufWriter::with_capacity(1 << 16, file);
        Ok(Self {
            path: path.to_path_buf(),
            out,
            period_s: rate_hz.map_or(0.0, |r| 1.0 / r),
            next_t_s: f64::NEG_INFINITY,
            rows: 0,
            filter_columns: None,
            values: Vec::new(),
        })
    }

    pub fn records(&mut self, records: &[NavRecord]) -> Result<()> {
        for r in records {
            let t_s = r.reading.t_s();
            if t_s + 1e-9 < self.next_t_s {
                continue;
            }
            // Rows on a fixed grid of sensor time, as the logger's display frames.
            self.next_t_s = if self.period_s > 0.0 {
                ((t_s + 1e-9) / self.period_s).floor() * self.period_s + self.period_s
            } else {
                f64::NEG_INFINITY
            };
            self.row(r)
                .with_context(|| format!("writing {}", self.path.display()))?;
        }
        Ok(())
    }

    fn row(&mut self, r: &NavRecord) -> std::io::Result<()> {
        let s = &r.state;
        let with_filter = *self.filter_columns.get_or_insert_with(|| {
            let _ = writeln!(self.out, "{}", header(s.filter.is_some()));
            s.filter.is_some()
        });
        let values = &mut self.values;
        values.clear();
        values.push(r.reading.t_s());
        values.extend(SOLUTION.iter().map(|c| (c.1)(&s.levelling.solution)));
        values.extend(READINGS.iter().map(|c| (c.1)(s)));
        if with_filter {
            // NaN before the filter starts; its flags 0.
            match s.filter.as_ref().filter(|f| f.initialized) {
                Some(f) => {
                    values.extend(SOLUTION.iter().map(|c| (c.1)(&f.solution)));
                    values.extend(FILTER_EXTRA.iter().map(|c| (c.1)(f)));
                    match s.origin {
                        Some(o) => {
                            let g = geodetic_at(&o, &f.solution.position_world_m);
                            values.extend(FILTER_GEODETIC.iter().map(|c| (c.1)(&g)));
                        }
                        None => values.extend([f64::NAN; FILTER_GEODETIC.len()]),
                    }
                }
                None => {
                    let numbers = SOLUTION.len() + FILTER_EXTRA.len() - 2;
                    values.extend(std::iter::repeat_n(f64::NAN, numbers));
                    values.extend([0.0, 0.0]);
                    values.extend([f64::NAN; FILTER_GEODETIC.len()]);
                }
            }
        }
        for (k, v) in values.iter().enumerate() {
            // Shortest round-trip form (a replay's export compares bit for bit); `+ 0.0`
            // turns a −0 (a level board's bank, say) into 0 and changes nothing else.
            let sep = if k == 0 { "" } else { "," };
            write!(self.out, "{sep}{}", v + 0.0)?;
        }
        writeln!(self.out)?;
        self.rows += 1;
        Ok(())
    }

    /// Flush and close; returns the number of rows written.
    pub fn finish(mut self) -> Result<u64> {
        if self.filter_columns.is_none() {
            writeln!(self.out, "{}", header(false))
                .with_context(|| format!("writing {}", self.path.display()))?;
        }
        self.out
            .flush()
            .with_context(|| format!("writing {}", self.path.display()))?;
        Ok(self.rows)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

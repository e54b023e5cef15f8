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
//! | `pos_e_m, pos_n_m, pos_u_m` | position in the world frame (ENU about the start), m |
//! | `vel_e_m_s, vel_n_m_s, vel_u_m_s` | velocity in the world frame, m/s |
//! | `gyro_bias_x_deg_s, …_y_, …_z_` | the gyro bias the levelling has estimated and subtracts (after Null), body frame, °/s |
//! | `accel_x_m_s2, …` `gyro_x_deg_s, …` | the corrected sensor readings in the body frame |
//! | `feedback, initialized` | 1/0: levelling on; velocity and position running |
//! | `filter_…` | with the filter running: the same solution from the filter (`filter_qw` … `filter_gyro_bias_z_deg_s`), its accelerometer bias (`filter_accel_bias_x_m_s2`, …), 1 σ of tilt, heading and position (`filter_tilt_sigma_deg`, `filter_heading_sigma_deg`, `filter_pos_sigma_e_m`, …), `filter_at_rest` and `filter_initialized` (1/0) |
//!
//! The columns without a prefix are the seed's levelling (the mode of 2000), those with
//! `filter_` the Kalman filter's, side by side on the same records (one file, columns per
//! mode). Before Initialize, velocity and position are 0 (they start there, seed §6.4); the
//! filter's columns are NaN before it starts. Values are written with Rust's shortest
//! round-trip formatting, so nothing is lost to printing.

use crate::output::NavRecord;
use anyhow::{Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub const HEADER: &str = "t_s,qw,qx,qy,qz,bank_deg,pitch_deg,heading_deg,\
pos_e_m,pos_n_m,pos_u_m,vel_e_m_s,vel_n_m_s,vel_u_m_s,\
gyro_bias_x_deg_s,gyro_bias_y_deg_s,gyro_bias_z_deg_s,\
accel_x_m_s2,accel_y_m_s2,accel_z_m_s2,gyro_x_deg_s,gyro_y_deg_s,gyro_z_deg_s,\
feedback,initialized";

/// The filter's columns, after [`HEADER`] when the filter runs.
pub const FILTER_HEADER: &str = "filter_qw,filter_qx,filter_qy,filter_qz,\
filter_bank_deg,filter_pitch_deg,filter_heading_deg,\
filter_pos_e_m,filter_pos_n_m,filter_pos_u_m,filter_vel_e_m_s,filter_vel_n_m_s,filter_vel_u_m_s,\
filter_gyro_bias_x_deg_s,filter_gyro_bias_y_deg_s,filter_gyro_bias_z_deg_s,\
filter_accel_bias_x_m_s2,filter_accel_bias_y_m_s2,filter_accel_bias_z_m_s2,\
filter_tilt_sigma_deg,filter_heading_sigma_deg,filter_pos_sigma_e_m,filter_pos_sigma_n_m,filter_pos_sigma_u_m,\
filter_at_rest,filter_initialized";

/// A solution's columns: quaternion (w ≥ 0: q and −q are the same attitude, the one with
/// w ≥ 0 keeps the columns continuous), the seed's Euler angles, position, velocity, gyro bias.
fn solution_values(sol: &crate::nav::solution::Solution) -> [f64; 16] {
    let q = *sol.world_from_body.quaternion();
    let q = if q.w < 0.0 { -q } else { q };
    let (p, v) = (sol.position_world_m, sol.velocity_world_m_s);
    let b = sol.gyro_bias_body_rad_s.map(f64::to_degrees);
    [
        q.w,
        q.i,
        q.j,
        q.k,
        sol.angles.bank_rad.to_degrees(),
        sol.angles.pitch_rad.to_degrees(),
        sol.angles.compass_heading_deg(),
        p.x,
        p.y,
        p.z,
        v.x,
        v.y,
        v.z,
        b.x,
        b.y,
        b.z,
    ]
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
            let _ = if s.filter.is_some() {
                writeln!(self.out, "{HEADER},{FILTER_HEADER}")
            } else {
                writeln!(self.out, "{HEADER}")
            };
            s.filter.is_some()
        });
        let a = s.imu.accel_body_m_s2;
        let w = s.imu.gyro_body_rad_s.map(f64::to_degrees);
        let mut values = [0.0; 23];
        values[0] = r.reading.t_s();
        values[1..17].copy_from_slice(&solution_values(&s.levelling.solution));
        values[17..].copy_from_slice(&[a.x, a.y, a.z, w.x, w.y, w.z]);
        for v in values {
            // Shortest round-trip form (a replay's export compares bit for bit); `+ 0.0`
            // turns a −0 (a level board's bank, say) into 0 and changes nothing else.
            write!(self.out, "{},", v + 0.0)?;
        }
        write!(
            self.out,
            "{},{}",
            u8::from(s.levelling.feedback_on),
            u8::from(s.initialized)
        )?;
        if with_filter {
            self.filter_row(s)?;
        }
        writeln!(self.out)?;
        self.rows += 1;
        Ok(())
    }

    fn filter_row(&mut self, s: &crate::nav::NavState) -> std::io::Result<()> {
        let f = s.filter.as_ref().filter(|f| f.initialized);
        let mut values = [f64::NAN; 24];
        if let Some(f) = f {
            let sol = &f.solution;
            let a = sol.accel_bias_body_m_s2;
            let sg = sol.sigma;
            let tilt = sg.map_or(f64::NAN, |g| g.attitude_world_rad.xy().norm().to_degrees());
            let heading = sg.map_or(f64::NAN, |g| g.attitude_world_rad.z.to_degrees());
            let ps = sg.map_or(nalgebra::Vector3::repeat(f64::NAN), |g| g.position_world_m);
            values[..16].copy_from_slice(&solution_values(sol));
            values[16..].copy_from_slice(&[a.x, a.y, a.z, tilt, heading, ps.x, ps.y, ps.z]);
        }
        for v in values {
            write!(self.out, ",{}", v + 0.0)?;
        }
        let at_rest = f.is_some_and(|f| f.diagnostics.at_rest);
        write!(self.out, ",{},{}", u8::from(at_rest), u8::from(f.is_some()))
    }

    /// Flush and close; returns the number of rows written.
    pub fn finish(mut self) -> Result<u64> {
        if self.filter_columns.is_none() {
            writeln!(self.out, "{HEADER}")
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

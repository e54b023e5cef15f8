//! The BROAD benchmark (D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD — A Benchmark for
//! Robust Inertial Orientation Estimation", Data 6(7), 2021): a trial's IMU readings with the
//! optical truth beside them, and the benchmark's metric.
//!
//! File layout (`../shared/data/README.md`): `Time (s)`, gyroscope X/Y/Z in °/s,
//! accelerometer X/Y/Z in g, magnetometer X/Y/Z in µT, then the truth `truth_qw…qz`
//! (world_from_body, world = the lab's ENU; empty where the cameras lost the board), its
//! position and `movement` (1 = the phase the benchmark scores). The IMU's axes are this
//! project's body frame as they are (a flat board reads +1 g on z).
//!
//! Metric: q_err = q_est ⊗ q_truth⁻¹ over the movement phase; the inclination error is the
//! angle of q_err without its part about the vertical, 2·acos(√(w² + z²)); the heading error
//! is that vertical part, 2·atan2(z, w), after removing one constant offset (the lab's frame
//! is not magnetic north; a 6-axis filter has no north at all) — here the circular mean over
//! the scored samples. RMSE in degrees.

use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::sample::{Reading, SiSample};
use anyhow::{Context, Result, bail};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// One row of a trial.
#[derive(Debug, Clone, Copy)]
pub struct TrialRow {
    pub reading: Reading,
    pub truth: Option<UnitQuaternion<f64>>,
    pub scored: bool,
}

/// A trial as read.
pub struct Trial {
    pub name: String,
    pub rows: Vec<TrialRow>,
}

impl Trial {
    /// The trial from `s` seconds after its movement phase began: a log that starts in
    /// motion. `None` where the movement phase (or the trial) is shorter.
    pub fn started_in_motion(&self, start_s: f64) -> Option<Trial> {
        let first = self.rows.iter().find(|r| r.scored)?.reading.t_s();
        let start = self
            .rows
            .iter()
            .position(|r| r.scored && r.reading.t_s() >= first + start_s)?;
        Some(Trial {
            name: self.name.clone(),
            rows: self.rows[start..].to_vec(),
        })
    }
}

/// Read a trial (`.csv` or `.csv.gz`). A malformed line is an error naming file and line:
/// this is reference data, a damaged file would make a wrong score.
pub fn read_trial(path: &Path) -> Result<Trial> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let reader: Box<dyn Read> = if path.extension().is_some_and(|e| e == "gz") {
        Box::new(flate2::read::MultiGzDecoder::new(file))
    } else {
        Box::new(file)
    };
    let mut rows = Vec::new();
    let name = path
        .file_name()
        .map(|n| {
            n.to_string_lossy()
                .trim_end_matches(".gz")
                .trim_end_matches(".csv")
                .to_string()
        })
        .unwrap_or_default();
    for (k, line) in BufReader::new(reader).lines().enumerate() {
        let line_no = k + 1;
        let line = line.with_context(|| format!("{}:{line_no}: cannot read", path.display()))?;
        if k == 0 {
            if !line.starts_with("Time (s),Gyroscope X") || !line.contains("truth_qw") {
                bail!(
                    "{}:1: not a BROAD trial (expected the header `Time (s),Gyroscope X (deg/s),…,truth_qw,…,movement`)",
                    path.display()
                );
            }
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() < 18 {
            bail!(
                "{}:{line_no}: {} fields, a BROAD row has 18",
                path.display(),
                fields.len()
            );
        }
        let num = |i: usize| -> Result<f64> {
            fields[i]
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| {
                    format!(
                        "{}:{line_no}: field {} is not a number: {:?}",
                        path.display(),
                        i + 1,
                        fields[i]
                    )
                })
        };
        let v3 = |i: usize| -> Result<Vector3<f64>> {
            Ok(Vector3::new(num(i)?, num(i + 1)?, num(i + 2)?))
        };
        let truth = if fields[10].trim().is_empty() {
            None
        } else {
            let q = Quaternion::new(num(10)?, num(11)?, num(12)?, num(13)?);
            (q.norm() > 0.5).then(|| UnitQuaternion::from_quaternion(q))
        };
        rows.push(TrialRow {
            reading: Reading::Si(SiSample {
                seq: (k - 1) as u64,
                t_s: num(0)?,
                accel_body_m_s2: v3(4)? * STANDARD_GRAVITY_M_S2,
                gyro_body_rad_s: v3(1)?.map(f64::to_radians),
                mag_body_ut: Some(v3(7)?),
                temp_c: None,
            }),
            truth,
            scored: fields[17].trim() == "1",
        });
    }
    if rows.is_empty() {
        bail!("{}: no data rows", path.display());
    }
    Ok(Trial { name, rows })
}

/// Inclination and heading RMSE of one run, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    pub inclination_deg: f64,
    pub heading_deg: f64,
    pub samples: usize,
}

/// The benchmark's metric over pairs (estimate, truth) of the scored phase.
pub fn score(pairs: &[(UnitQuaternion<f64>, UnitQuaternion<f64>)]) -> Option<Score> {
    if pairs.is_empty() {
        return None;
    }
    let mut incl2 = 0.0;
    let mut headings = Vec::with_capacity(pairs.len());
    for (est, truth) in pairs {
        let e = (est * truth.inverse()).into_inner();
        let (w, z) = (e.w, e.k);
        let wz = (w * w + z * z).sqrt().min(1.0);
        let incl = 2.0 * wz.acos();
        incl2 += incl * incl;
        headings.push(2.0 * z.atan2(w));
    }
    let n = pairs.len() as f64;
    // One constant heading offset: the circular mean.
    let (s, c) = headings
        .iter()
        .fold((0.0, 0.0), |(s, c), h| (s + h.sin(), c + h.cos()));
    let offset = s.atan2(c);
    let head2: f64 = headings
        .iter()
        .map(|h| crate::attitude::wrap_pi(h - offset).powi(2))
        .sum();
    Some(Score {
        inclination_deg: (incl2 / n).sqrt().to_degrees(),
        heading_deg: (head2 / n).sqrt().to_degrees(),
        samples: pairs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_metric_splits_inclination_from_a_constant_heading_offset() {
        let truth = UnitQuaternion::from_euler_angles(0.2, -0.1, 1.0);
        let heading_off = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2f64.to_radians());
        // A constant heading offset costs nothing; a 2° tilt error is 2° of inclination.
        let pairs = vec![(heading_off * truth, truth); 10];
        let s = score(&pairs).unwrap();
        assert!(s.inclination_deg < 1e-6 && s.heading_deg < 1e-6, "{s:?}");
        let pairs = vec![(tilt * heading_off * truth, truth); 10];
        let s = score(&pairs).unwrap();
        assert!((s.inclination_deg - 2.0).abs() < 1e-6, "{s:?}");
        // A heading that differs by ±1° about the offset is 1° RMS.
        let pairs: Vec<_> = (0..10)
            .map(|k| {
                let h = if k % 2 == 0 { 1f64 } else { -1f64 }.to_radians();
                (
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7 + h) * truth,
                    truth,
                )
            })
            .collect();
        let s = score(&pairs).unwrap();
        assert!((s.heading_deg - 1.0).abs() < 1e-6, "{s:?}");
        assert!(score(&[]).is_none());
    }
}

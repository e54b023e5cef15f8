//! The gyro triad from a rate table: zero offsets, sensitivities and axis misalignment by
//! linear least squares over windows of known rate (IEEE Std 952-1997 §A, the rate-transfer
//! test; Titterton & Weston, "Strapdown Inertial Navigation Technology", 2004, §8.4).
//!
//! The table is a scenario file (`assets/scenarios/turntable.toml`): each `spin` segment is a
//! known rate about the world's vertical, which its pose points along one body axis, and each
//! `hold` a known zero rate. Every channel reads `w_i = b_i + Σ_j K_ij ω_j`; the windows give
//! one equation each per channel, solved for (b_i, K_i·). The correction is K⁻¹. The Earth's
//! rotation (at most 0.004 °/s) is below what the ENC03 resolves and is left out.
//!
//! The steady part of a turn is the segment less its ramps and one second at each end; a
//! turn whose halves disagree by more than [`SETTLE_FRACTION`] of its rate (plus the noise)
//! never settled, and the fit refuses it rather than averaging a changing rate.

use crate::attitude::EulerAngles;
use crate::series::Series;
use crate::source::sim::scenario::{Motion, Scenario};
use anyhow::{Result, bail};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// A steady turn's two halves may differ by this fraction of its rate, plus
/// [`SETTLE_FLOOR_DPS`] (chosen: a table still speeding up changes by far more; a still seed
/// board's ENC03 wanders by about 0.1 °/s within seconds — its bias instability — so the
/// floor sits above that).
pub const SETTLE_FRACTION: f64 = 0.01;
pub const SETTLE_FLOOR_DPS: f64 = 0.3;
/// Time given to the table to settle at each end of a segment's steady part, s.
const MARGIN_S: f64 = 1.0;

/// One window of known rate.
#[derive(Debug, Clone, PartialEq)]
pub struct RateWindow {
    pub label: String,
    pub t_start_s: f64,
    pub t_end_s: f64,
    /// The table's rate in the body frame, rad/s.
    pub rate_body_rad_s: Vector3<f64>,
    pub gyro_mean_rad_s: Vector3<f64>,
    pub samples: usize,
}

/// The fitted triad.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroFit {
    pub zero_offset_rad_s: Vector3<f64>,
    pub correction: Matrix3<f64>,
    pub zero_offset_sigma_rad_s: Vector3<f64>,
    pub correction_sigma: Matrix3<f64>,
    /// Residuals of the windows' means, rad/s rms, after the fit and with the nominal model.
    pub residual_rms_rad_s: f64,
    pub nominal_rms_rad_s: f64,
    pub windows: usize,
}

/// The windows a table scenario defines, measured in `series` (same time origin).
pub fn rate_windows(series: &Series, table: &Scenario) -> Result<Vec<RateWindow>> {
    // The table's times run from the recording's start.
    let start_s = series.t_s.first().copied().unwrap_or(0.0);
    let end_s = series.t_s.last().copied().unwrap_or(0.0) - start_s;
    let mut windows = Vec::new();
    let mut t0 = 0.0;
    for (k, seg) in table.segments.iter().enumerate() {
        let start = t0;
        t0 += seg.duration_s;
        let (rate_dps, ramp_s) = match seg.motion {
            Motion::Spin { rate_dps, ramp_s } => (rate_dps, ramp_s),
            // The first holds carry the Null and Initialize: the board still, a zero rate.
            Motion::Hold => (0.0, 0.0),
            _ => continue,
        };
        let (a, b) = (start + ramp_s + MARGIN_S, t0 - ramp_s - MARGIN_S);
        if b - a < 1.0 {
            continue;
        }
        if b > end_s {
            bail!(
                "{}: the recording ends at {end_s:.1} s, before the table's segment {} '{}' ({a:.1}–{b:.1} s)",
                series.source,
                k + 1,
                seg.label
            );
        }
        let pose = table.pose_at(0.5 * (a + b));
        let up_body = EulerAngles::to_rotation(pose.angles).inverse() * Vector3::z();
        let rate_body_rad_s = up_body * rate_dps.to_radians();
        let i0 = series.t_s.partition_point(|&t| t - start_s < a);
        let i1 = series.t_s.partition_point(|&t| t - start_s < b);
        let n = i1 - i0;
        if n < 10 {
            continue;
        }
        let mean = |r: std::ops::Range<usize>| {
            series.gyro_rad_s[r.clone()].iter().sum::<Vector3<f64>>() / r.len() as f64
        };
        let half = i0 + n / 2;
        let (m1, m2) = (mean(i0..half), mean(half..i1));
        let m = mean(i0..i1);
        let sd = (series.gyro_rad_s[i0..i1]
            .iter()
            .map(|w| (w - m).norm_squared())
            .sum::<f64>()
            / n as f64)
            .sqrt();
        let allowed = SETTLE_FRACTION * rate_dps.to_radians().abs()
            + SETTLE_FLOOR_DPS.to_radians()
            + 10.0 * sd / (n as f64).sqrt();
        if (m1 - m2).amax() > allowed {
            bail!(
                "{}: the table never settles in segment {} '{}' ({a:.1}–{b:.1} s): the rates read \
                 {} °/s in its first half and {} °/s in its second",
                series.source,
                k + 1,
                seg.label,
                degrees(&m1),
                degrees(&m2)
            );
        }
        // A recording that does not follow the table (started at another time, another
        // table) shows in the rates' size: beyond a fifth of the rate and 5 °/s of zero
        // offsets and temperature drift (the ENC03's ±1.5 °/s and 0.45 (°/s)/°C) it cannot be
        // the table's — a coarse check; the fit's residual is the fine one.
        if (m.norm().to_degrees() - rate_dps.abs()).abs() > 0.2 * rate_dps.abs() + 5.0 {
            bail!(
                "{}: segment {} '{}' should turn at {rate_dps} °/s, the gyros read {:.2} °/s: do \
                 the recording and the table start together?",
                series.source,
                k + 1,
                seg.label,
                m.norm().to_degrees()
            );
        }
        windows.push(RateWindow {
            label: seg.label.clone(),
            t_start_s: a,
            t_end_s: b,
            rate_body_rad_s,
            gyro_mean_rad_s: m,
            samples: n,
        });
    }
    Ok(windows)
}

/// A rate vector in °/s, for a message.
fn degrees(w: &Vector3<f64>) -> String {
    format!(
        "({:+.3}, {:+.3}, {:+.3})",
        w.x.to_degrees(),
        w.y.to_degrees(),
        w.z.to_degrees()
    )
}

/// Fit the triad to the windows.
pub fn fit(windows: &[RateWindow]) -> Result<GyroFit> {
    let n = windows.len();
    let a = DMatrix::from_fn(n, 4, |i, j| {
        if j == 0 {
            1.0
        } else {
            windows[i].rate_body_rad_s[j - 1]
        }
    });
    // Every axis must have turned, both ways, for its sensitivity and its zero to separate.
    for axis in 0..3 {
        let turned = |sign: f64| {
            windows
                .iter()
                .any(|w| sign * w.rate_body_rad_s[axis] > 1f64.to_radians())
        };
        if !(turned(1.0) && turned(-1.0)) {
            bail!(
                "the table never turns the board about its {} axis both ways ({n} windows): that \
                 axis's sensitivity cannot be found",
                ["x", "y", "z"][axis]
            );
        }
    }
    let svd = a.clone().svd(true, true);
    let sv = &svd.singular_values;
    if sv.min().partial_cmp(&(1e-9 * sv.max())) != Some(std::cmp::Ordering::Greater) {
        bail!("the table's rates do not determine the gyro fit: add turns about other axes");
    }
    let ata_inv = (a.transpose() * &a)
        .try_inverse()
        .ok_or_else(|| anyhow::anyhow!("the gyro fit is singular"))?;
    let mut k = Matrix3::zeros();
    let mut b = Vector3::zeros();
    let mut b_sigma = Vector3::zeros();
    let mut k_sigma = Matrix3::zeros();
    let (mut ss, mut ss_nominal) = (0.0, 0.0);
    for ch in 0..3 {
        let y = DVector::from_fn(n, |i, _| windows[i].gyro_mean_rad_s[ch]);
        let x = svd
            .solve(&y, 1e-12)
            .map_err(|e| anyhow::anyhow!("the gyro fit: {e}"))?;
        let r = &y - &a * &x;
        let dof = (n.saturating_sub(4)).max(1) as f64;
        let s2 = r.norm_squared() / dof;
        ss += r.norm_squared();
        ss_nominal += windows
            .iter()
            .map(|w| (w.gyro_mean_rad_s[ch] - w.rate_body_rad_s[ch]).powi(2))
            .sum::<f64>();
        b[ch] = x[0];
        b_sigma[ch] = (ata_inv[(0, 0)] * s2).sqrt();
        for j in 0..3 {
            k[(ch, j)] = x[1 + j];
            k_sigma[(ch, j)] = (ata_inv[(1 + j, 1 + j)] * s2).sqrt();
        }
    }
    let Some(correction) = k.try_inverse() else {
        bail!("the gyro fit's sensitivity matrix is singular");
    };
    Ok(GyroFit {
        zero_offset_rad_s: b,
        correction,
        zero_offset_sigma_rad_s: b_sigma,
        // K ≈ I, so K⁻¹'s uncertainty is K's to first order.
        correction_sigma: k_sigma,
        residual_rms_rad_s: (ss / (3 * n) as f64).sqrt(),
        nominal_rms_rad_s: (ss_nominal / (3 * n) as f64).sqrt(),
        windows: n,
    })
}

//! The accelerometer triad from a multi-position static recording, by fitting the gravity
//! magnitude (Tedaldi, Pretto & Menegatti, ICRA 2014; Skog & Händel, "Calibration of a MEMS
//! inertial measurement unit", 2006): at rest in any orientation the corrected specific force
//! has the length of gravity, so
//!
//! ```text
//! ‖L · (m_i − b)‖ = g   for every still window i,
//! ```
//!
//! with m_i the window's mean nominal reading, b the zero offsets and L a lower-triangular
//! matrix (three scale factors on its diagonal, three non-orthogonality terms below it). Nine
//! unknowns, so at least nine windows, in orientations that point gravity along every axis
//! both ways. No orientation truth is needed; what cannot be had from lengths alone is a
//! rotation of the whole triad, which L's triangular form fixes: the corrected x axis is the
//! x sensor's, y lies in the plane of the x and y sensors.
//!
//! Solved by Gauss–Newton with Levenberg–Marquardt damping from b = 0, L = I; the
//! uncertainty is the residual scatter through (JᵀJ)⁻¹ — it includes what the bias wander
//! changes between windows, which is the real limit on a seed board.

use super::windows::StillWindow;
use anyhow::{Result, bail};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Unknowns: b (3), then L's lower triangle row by row (L00, L10, L11, L20, L21, L22).
const UNKNOWNS: usize = 9;
const L_INDEX: [(usize, usize); 6] = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];

/// The fitted triad and its uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct AccelFit {
    pub zero_offset_m_s2: Vector3<f64>,
    pub correction: Matrix3<f64>,
    pub zero_offset_sigma_m_s2: Vector3<f64>,
    pub correction_sigma: Matrix3<f64>,
    /// Length residuals after the fit, m/s² rms, and before it (nominal readings).
    pub residual_rms_m_s2: f64,
    pub nominal_rms_m_s2: f64,
    pub windows: usize,
    /// Mean board temperature of the windows (the zero's temperature), °C; NaN without one.
    pub temp_c: f64,
}

fn unpack(p: &DVector<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let b = Vector3::new(p[0], p[1], p[2]);
    let mut l = Matrix3::zeros();
    for (k, &(i, j)) in L_INDEX.iter().enumerate() {
        l[(i, j)] = p[3 + k];
    }
    (b, l)
}

/// Residuals (‖L(m − b)‖ − g) and their Jacobian.
fn residuals(p: &DVector<f64>, m: &[Vector3<f64>], g: f64) -> (DVector<f64>, DMatrix<f64>) {
    let (b, l) = unpack(p);
    let mut r = DVector::zeros(m.len());
    let mut jac = DMatrix::zeros(m.len(), UNKNOWNS);
    for (i, mi) in m.iter().enumerate() {
        let d = mi - b;
        let f = l * d;
        let norm = f.norm();
        r[i] = norm - g;
        let u = f / norm;
        // ∂‖f‖/∂b = −uᵀ L; ∂‖f‖/∂L_jk = u_j d_k.
        let db = -(l.transpose() * u);
        for k in 0..3 {
            jac[(i, k)] = db[k];
        }
        for (k, &(a, c)) in L_INDEX.iter().enumerate() {
            jac[(i, 3 + k)] = u[a] * d[c];
        }
    }
    (r, jac)
}

/// Fit the triad to the still windows' mean readings; `g` the local gravity, m/s².
pub fn fit(windows: &[StillWindow], g: f64) -> Result<AccelFit> {
    if windows.len() < UNKNOWNS + 1 {
        bail!(
            "{} still windows found; the accelerometer fit has {UNKNOWNS} unknowns and needs at \
             least {} orientations (hold the board still in the six faces and a few tilts, \
             several seconds each: the `multipos` scenario)",
            windows.len(),
            UNKNOWNS + 1
        );
    }
    let m: Vec<Vector3<f64>> = windows.iter().map(|w| w.accel_mean_m_s2).collect();
    // Gravity must have pointed along each axis both ways, or a scale and an offset on that
    // axis are one unknown (a board only ever level cannot tell them apart).
    for axis in 0..3 {
        let (lo, hi) = m.iter().fold((f64::MAX, f64::MIN), |(lo, hi), v| {
            (lo.min(v[axis] / g), hi.max(v[axis] / g))
        });
        if lo > -0.5 || hi < 0.5 {
            bail!(
                "the {} still windows never turn the {} axis towards gravity and away from it \
                 (it read {lo:+.2} g to {hi:+.2} g; a fit needs about ±1 g on every axis): its \
                 zero offset and its sensitivity cannot be told apart",
                windows.len(),
                ["x", "y", "z"][axis]
            );
        }
    }
    let mut p = DVector::zeros(UNKNOWNS);
    for k in [3, 5, 8] {
        p[k] = 1.0;
    }
    let (r0, _) = residuals(&p, &m, g);
    let nominal_rms = (r0.norm_squared() / m.len() as f64).sqrt();
    let mut lambda = 1e-3;
    let mut cost = r0.norm_squared();
    for _ in 0..100 {
        let (r, j) = residuals(&p, &m, g);
        let jtj = j.transpose() * &j;
        let jtr = j.transpose() * &r;
        let damped = &jtj + DMatrix::from_diagonal(&jtj.diagonal()) * lambda;
        let Some(step) = damped.lu().solve(&(-&jtr)) else {
            bail!("the accelerometer fit is singular: the orientations do not determine it");
        };
        let trial = &p + &step;
        let (rt, _) = residuals(&trial, &m, g);
        let trial_cost = rt.norm_squared();
        if trial_cost < cost {
            let done = (cost - trial_cost) < 1e-15 * cost.max(1e-30) || step.norm() < 1e-12;
            p = trial;
            cost = trial_cost;
            lambda = (lambda / 3.0).max(1e-12);
            if done {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e8 {
                break;
            }
        }
    }
    let (r, j) = residuals(&p, &m, g);
    let jtj = j.transpose() * &j;
    // The spread of the singular values says whether the windows determine every unknown.
    let sv = jtj.clone().svd(false, false).singular_values;
    let (max, min) = (sv.max(), sv.min());
    // (NaN counts as singular.)
    if min.partial_cmp(&(1e-10 * max)) != Some(std::cmp::Ordering::Greater) {
        bail!(
            "the {} still windows do not determine the accelerometer fit (condition {:.1e}): add \
             orientations that differ more",
            windows.len(),
            max / min
        );
    }
    let dof = (m.len() - UNKNOWNS).max(1) as f64;
    let sigma2 = r.norm_squared() / dof;
    let Some(cov) = jtj.try_inverse() else {
        bail!("the accelerometer fit's covariance is singular");
    };
    let (b, l) = unpack(&p);
    if !(l[(0, 0)] > 0.0 && l[(1, 1)] > 0.0 && l[(2, 2)] > 0.0) {
        bail!("the accelerometer fit did not converge to a triad (a scale came out ≤ 0)");
    }
    let sd = |k: usize| (cov[(k, k)] * sigma2).sqrt();
    let mut l_sigma = Matrix3::zeros();
    for (k, &(a, c)) in L_INDEX.iter().enumerate() {
        l_sigma[(a, c)] = sd(3 + k);
    }
    Ok(AccelFit {
        zero_offset_m_s2: b,
        correction: l,
        zero_offset_sigma_m_s2: Vector3::new(sd(0), sd(1), sd(2)),
        correction_sigma: l_sigma,
        residual_rms_m_s2: (r.norm_squared() / m.len() as f64).sqrt(),
        nominal_rms_m_s2: nominal_rms,
        windows: m.len(),
        temp_c: windows.iter().map(|w| w.temp_mean_c).sum::<f64>() / windows.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn window(m: Vector3<f64>) -> StillWindow {
        StillWindow {
            start: 0,
            end: 1,
            t_start_s: 0.0,
            t_end_s: 1.0,
            accel_mean_m_s2: m,
            gyro_mean_rad_s: Vector3::zeros(),
            temp_mean_c: f64::NAN,
            accel_sd_m_s2: Vector3::zeros(),
            gyro_sd_rad_s: Vector3::zeros(),
        }
    }

    #[test]
    fn an_exact_triad_is_recovered_from_gravity_lengths() {
        let g = 9.81;
        // A sensor triad: scales 1 %, −2 %, 0.5 % off, axes tilted by fractions of a degree.
        let s = Matrix3::new(1.01, 0.004, -0.006, 0.0, 0.98, 0.008, 0.0, 0.0, 1.005);
        let b = Vector3::new(0.3, -0.2, 0.5);
        let mut w = Vec::new();
        for k in 0..20 {
            let q = UnitQuaternion::from_euler_angles(
                k as f64 * 1.3,
                k as f64 * 0.7 - 3.0,
                k as f64 * 2.1,
            );
            let f = q * Vector3::new(0.0, 0.0, g);
            w.push(window(s * f + b));
        }
        let fit = fit(&w, g).unwrap();
        assert!(
            (fit.zero_offset_m_s2 - b).norm() < 1e-8,
            "{}",
            fit.zero_offset_m_s2
        );
        // L·S is a rotation: lengths are kept.
        let r = fit.correction * s;
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-8);
        assert!(fit.residual_rms_m_s2 < 1e-9);
        assert!(fit.nominal_rms_m_s2 > 0.05);
    }

    #[test]
    fn a_level_board_is_refused() {
        let w: Vec<StillWindow> = (0..12)
            .map(|k| window(Vector3::new(0.01 * k as f64, 0.0, 9.8)))
            .collect();
        let e = fit(&w, 9.81).unwrap_err().to_string();
        assert!(e.contains("never turn the x axis"), "{e}");
        let e = fit(&w[..5], 9.81).unwrap_err().to_string();
        assert!(e.contains("at least 10 orientations"), "{e}");
    }
}

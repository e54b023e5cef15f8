//! The floor under a GPS outage: how far the accelerometers' bias wander alone carries a
//! horizontal position in `t` seconds of inertial-only navigation, for an estimator that knew
//! everything else perfectly — the attitude, the velocity and position at the outage's start,
//! and the bias's whole past (what perfect GPS and a perfect attitude would teach it).
//!
//! What that estimator cannot know is the wander's future. The board file describes the
//! wander as the simulator draws it: Gauss–Markov terms spread over the flicker band
//! (`flicker_terms`, one per decade) plus a rate random walk. Knowing the past of their *sum*
//! (that is all a measurement sees) fixes each term only partly — a fast term and a slow one
//! with the same sum predict different futures — so the floor is computed in two steps
//! (Groves, *Principles of GNSS, Inertial, and Multisensor Integrated Navigation Systems*,
//! §14.2: an inertial position error is the bias's double integral):
//! 1. the steady-state covariance of the terms given their sum measured without noise at
//!    every step of a history longer than the longest term (a Kalman filter on the terms,
//!    the measurement the sum; the random walk is taken as known — more knowledge, so the
//!    result stays a floor);
//! 2. that covariance carried through `v̇ = Σ b`, `ṗ = v` over the outage, from v = p = 0.
//!
//! Each horizontal axis has its own accelerometer, independent and alike, so the horizontal
//! error's 95th percentile is σ·√(−2 ln 0.05) (a Rayleigh distribution); along one axis — the
//! track of a car on a straight, which the non-holonomic constraint does not see — 1.96 σ.
//!
//! The same reasoning gives the floor of the tilt in a GPS-aided run ([`Floor::along`]):
//! a velocity known exactly at every instant fixes the specific-force error δθ × f + C·δf,
//! but on a straight a tilt and a horizontal accelerometer bias make the same error, and only
//! the motion (turns, which turn the bias against the tilt; accelerations, which show the tilt
//! in the vertical) and the two errors' own dynamics (the gyros drive the tilt, the flicker the
//! bias) tell them apart. A Kalman filter over exactly those errors, fed that perfect
//! measurement along the scenario's true motion — and the gyros' bias, also without noise,
//! wherever the board does not turn (the filter's zero-rate updates take it on a car's
//! straights as at rest) — is the best any estimator can do with them.
//!
//! Told only what the filter is told (the GPS fixes' position and velocity with their noise,
//! zero rate on the straights with the gyros' noise, zero velocity at rest), the same
//! estimator also gives the outage
//! a second floor ([`Floor::outage_horizontal_m2`]): what an exact model of these errors
//! leaves with the filter's own aids — the tilt and the accelerometers' bias that the drive
//! before the outage could not tell apart, and their wander in it.

use crate::board::PartErrors;
use crate::nav::filter::eskf::skew;
use crate::source::sim::errors::flicker_terms;
use crate::source::sim::scenario::Scenario;
use crate::source::sim::{DEFAULT_POWERED_BEFORE_S, kinematics_at};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix3};

/// Step of the recursion, s: the simulator's own order of magnitude (300 Hz runs move the bias
/// every few ms; the fastest term has τ = 1 s, 50 steps).
const STEP_S: f64 = 0.02;
/// The history before the outage, in units of the longest term's correlation time (its
/// steady state is reached within a few).
const HISTORY_TAUS: f64 = 5.0;

/// The factor from a per-axis σ to the 95th percentile of the horizontal error's norm.
pub const HORIZONTAL_P95_PER_SIGMA: f64 = 2.447_746_830_680_816; // √(−2 ln 0.05)
/// The factor from a σ to the 95th percentile of |error| along one axis.
pub const ALONG_AXIS_P95_PER_SIGMA: f64 = 1.959_963_984_540_054;

/// Per-axis σ of the position error at each of `read_s` (s into the outage), m, from the
/// accelerometer part's bias instability, its flicker band and its rate random walk.
pub fn outage_position_sigma_m(accel: &PartErrors, read_s: &[f64]) -> Vec<f64> {
    position_sigma_m(accel, read_s, false)
}

/// The same, the estimator knowing each term at the start (`each_known`) instead of only
/// the past of their sum: a lower floor still, which no measurement reaches.
fn position_sigma_m(accel: &PartErrors, read_s: &[f64], each_known: bool) -> Vec<f64> {
    let terms = Wander::of(accel).terms;
    let n = terms.len();
    let steps_of = |&(sigma, tau): &(f64, f64)| gauss_markov_step(sigma, tau, STEP_S);
    let a = DVector::from_iterator(n, terms.iter().map(|t| steps_of(t).0));
    let q = DVector::from_iterator(n, terms.iter().map(|t| steps_of(t).1));
    let longest_s = terms.iter().map(|&(_, tau)| tau).fold(0.0, f64::max);

    // 1. The terms given the noise-free history of their sum.
    let mut p = DMatrix::from_diagonal(&DVector::from_iterator(
        n,
        terms.iter().map(|&(sigma, _)| sigma * sigma),
    ));
    let steps = if each_known {
        p.fill(0.0);
        0
    } else {
        (HISTORY_TAUS * longest_s / STEP_S).ceil() as usize
    };
    // Measuring h·x = Σ x without noise.
    let (sum_h, no_noise) = (DMatrix::from_element(1, n, 1.0), DMatrix::zeros(1, 1));
    for _ in 0..steps {
        p = predict_terms(&p, &a, &q);
        measure(&mut p, &sum_h, &no_noise);
    }

    // 2. Through the double integral: state [v, p, terms…], v and p known at the start.
    let m = n + 2;
    let mut f = DMatrix::<f64>::identity(m, m);
    for k in 0..n {
        f[(0, 2 + k)] = STEP_S;
        f[(2 + k, 2 + k)] = a[k];
    }
    f[(1, 0)] = STEP_S;
    let mut qa = DMatrix::<f64>::zeros(m, m);
    for k in 0..n {
        qa[(2 + k, 2 + k)] = q[k];
    }
    let mut pa = DMatrix::<f64>::zeros(m, m);
    pa.view_mut((2, 2), (n, n)).copy_from(&p);
    // The rate random walk, known at the start, adds K²·T⁵/20 to the position's variance.
    let k2 = accel.rate_random_walk_si_per_sqrt_s.powi(2);
    let mut out = Vec::with_capacity(read_s.len());
    let mut t_s = 0.0;
    for &read in read_s {
        while t_s + 0.5 * STEP_S < read {
            pa = &f * &pa * f.transpose() + &qa;
            t_s += STEP_S;
        }
        out.push((pa[(1, 1)] + k2 * t_s.powi(5) / 20.0).max(0.0).sqrt());
    }
    out
}

/// Step of the tilt floor's recursion, s: the filter's own epoch is 0.02 s; the motion of a
/// car or a hand changes little within 0.05 s, and the fastest term (1 s) is discretised
/// exactly.
const TILT_STEP_S: f64 = 0.05;
/// The "perfect" velocity's noise, m/s (0.1 mm/s at every step: its derivative far below
/// every bias).
const PERFECT_VELOCITY_SIGMA_M_S: f64 = 1e-4;

/// The "perfect" zero-rate measurement's noise, rad/s (6·10⁻⁶ °/s), and the true rate below
/// which the board counts as not turning (a scenario's straights and rests read exactly 0).
const PERFECT_RATE_SIGMA_RAD_S: f64 = 1e-7;
const NOT_TURNING_RAD_S: f64 = 1e-6;
const NOT_MOVING_M_S: f64 = 1e-6;

/// A Gauss–Markov term of σ and τ over one step of `dt_s`, exactly: x ← a·x + w with
/// a = e^(−dt/τ), Var w = σ²(1 − a²). Returns (a, Var w).
fn gauss_markov_step(sigma: f64, tau_s: f64, dt_s: f64) -> (f64, f64) {
    let a = (-dt_s / tau_s).exp();
    (a, sigma * sigma * (1.0 - a * a))
}

/// A Kalman update of the covariance alone (the floor needs no estimate).
fn measure(p: &mut DMatrix<f64>, h: &DMatrix<f64>, r: &DMatrix<f64>) {
    let ph = &*p * h.transpose();
    let s = h * &ph + r;
    if let Some(s_inv) = s.try_inverse() {
        let k = &ph * s_inv;
        *p -= &k * ph.transpose();
        *p = (&*p + p.transpose()) * 0.5;
    }
}

/// One sensor's wander as states: its Gauss–Markov terms (σ, τ) and its rate random walk.
struct Wander {
    terms: Vec<(f64, f64)>,
    walk_si_per_sqrt_s: f64,
}

impl Wander {
    fn of(part: &PartErrors) -> Self {
        Self {
            terms: flicker_terms(part.bias_instability_si, part.bias_correlation_s)
                .into_iter()
                .filter(|&(sigma, _)| sigma > 0.0)
                .collect(),
            walk_si_per_sqrt_s: part.rate_random_walk_si_per_sqrt_s,
        }
    }

    fn states(&self) -> usize {
        self.terms.len() + 1
    }
}

/// What the estimator of [`Floor::along`] is told, besides the tilt at the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltAids {
    /// 1 σ of a velocity measurement per axis, m/s, and the interval between them, s.
    pub velocity_sigma_m_s: f64,
    pub velocity_every_s: f64,
    /// 1 σ per axis of a position measurement with each velocity, m (None: none).
    pub position_sigma_m: Option<f64>,
    /// 1 σ per axis of a zero-velocity measurement at every step where the board neither
    /// moves nor turns, m/s (None: none).
    pub zero_velocity_sigma_m_s: Option<f64>,
    /// 1 σ per axis of the gyros' bias measured wherever the board does not turn, rad/s, at
    /// every step (None: never).
    pub zero_rate_sigma_rad_s: Option<f64>,
}

impl TiltAids {
    /// The floor: the velocity at every step and the gyros' bias wherever the board does not
    /// turn, both without (appreciable) noise.
    pub const PERFECT: Self = Self {
        velocity_sigma_m_s: PERFECT_VELOCITY_SIGMA_M_S,
        velocity_every_s: TILT_STEP_S,
        position_sigma_m: None,
        zero_velocity_sigma_m_s: None,
        zero_rate_sigma_rad_s: Some(PERFECT_RATE_SIGMA_RAD_S),
    };

    /// The filter's own aids in a GPS run: fixes every `every_s` with a velocity of
    /// `sigma_m_s` and a position of `position_sigma_m` per axis; zero-rate updates where the
    /// board does not turn, each the mean of the gyros' white noise `gyro_noise_rad_s_rt_hz`
    /// over a step (the filter's rest detector takes a car's straights for still); and where
    /// it stands still, zero-velocity updates of `zero_velocity_sigma_m_s` per filter epoch
    /// of `epoch_s` (several to a step).
    pub fn gps(
        sigma_m_s: f64,
        position_sigma_m: f64,
        every_s: f64,
        gyro_noise_rad_s_rt_hz: f64,
        (zero_velocity_sigma_m_s, epoch_s): (f64, f64),
    ) -> Self {
        let epochs_per_step = (TILT_STEP_S / epoch_s).max(1.0);
        Self {
            velocity_sigma_m_s: sigma_m_s,
            velocity_every_s: every_s,
            position_sigma_m: Some(position_sigma_m),
            zero_velocity_sigma_m_s: Some(zero_velocity_sigma_m_s / epochs_per_step.sqrt()),
            zero_rate_sigma_rad_s: Some(gyro_noise_rad_s_rt_hz / TILT_STEP_S.sqrt()),
        }
    }
}

/// What the best estimator of [`Floor::along`] reaches on one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    /// The tilt RMS (world east and north, from `from_s` to the scenario's end), rad.
    pub tilt_rms_rad: f64,
    /// The covariance of the horizontal position error (east, north), m², at each read-out
    /// into the outage, if one was given.
    pub outage_horizontal_m2: Vec<Matrix2<f64>>,
}

impl Floor {
    /// The best estimator of the errors of these kinds — the gyros' and the accelerometers'
    /// bias wander (their Gauss–Markov terms and random walk, as the simulator draws them) and
    /// the sensors' white noise — told `aids` along `scenario`'s true motion, the gyros'
    /// scale and alignment, the tilt, velocity and position at the start; the heading starts
    /// with `heading_sigma_rad`. Every error left out (scale, misalignment, temperature) would
    /// only raise what it leaves; with [`TiltAids::PERFECT`] its tilt is a floor for any
    /// estimator. In `outage` = (from, to, read-outs s into it) no fix comes (the zero rate
    /// still does).
    pub fn along(
        scenario: &Scenario,
        gyros: &[PartErrors; 3],
        accels: &[PartErrors; 3],
        aids: TiltAids,
        heading_sigma_rad: f64,
        from_s: f64,
        outage: Option<((f64, f64), &[f64])>,
    ) -> Self {
        // States: the attitude error (world), the velocity and position errors (world),
        // then each gyro's and each accelerometer's wander.
        const ATT: usize = 0;
        const VEL: usize = 3;
        const POS: usize = 6;
        let wander: Vec<Wander> = gyros.iter().chain(accels).map(Wander::of).collect();
        let mut first = Vec::with_capacity(6);
        let mut n = 9;
        for w in &wander {
            first.push(n);
            n += w.states();
        }
        let mut decay = DVector::from_element(n, 1.0);
        let mut q = DMatrix::<f64>::zeros(n, n);
        let mut p = DMatrix::<f64>::zeros(n, n);
        p[(ATT + 2, ATT + 2)] = heading_sigma_rad.powi(2);
        for (w, &k0) in wander.iter().zip(&first) {
            for (i, &(sigma, tau)) in w.terms.iter().enumerate() {
                let (a, q_term) = gauss_markov_step(sigma, tau, TILT_STEP_S);
                decay[k0 + i] = a;
                q[(k0 + i, k0 + i)] = q_term;
                p[(k0 + i, k0 + i)] = sigma * sigma;
            }
            // The walk has run since the board was switched on.
            let walk = k0 + w.terms.len();
            q[(walk, walk)] = w.walk_si_per_sqrt_s.powi(2) * TILT_STEP_S;
            p[(walk, walk)] = w.walk_si_per_sqrt_s.powi(2) * DEFAULT_POWERED_BEFORE_S;
        }
        let white = |parts: &[PartErrors; 3]| {
            Matrix3::from_diagonal(&nalgebra::Vector3::from_fn(|i, _| {
                parts[i].noise_density_si_per_sqrt_hz.powi(2) * TILT_STEP_S
            }))
        };
        let (gyro_noise, accel_noise) = (white(gyros), white(accels));
        let block = |start: usize| {
            let mut h = DMatrix::<f64>::zeros(3, n);
            for k in 0..3 {
                h[(k, start + k)] = 1.0;
            }
            h
        };
        let (h_velocity, h_position) = (block(VEL), block(POS));
        let r_velocity = DMatrix::<f64>::identity(3, 3) * aids.velocity_sigma_m_s.powi(2);
        let r_position = aids
            .position_sigma_m
            .map(|sigma| DMatrix::<f64>::identity(3, 3) * sigma * sigma);
        let mut h_rate = DMatrix::<f64>::zeros(3, n);
        for (axis, (w, &k0)) in wander.iter().zip(&first).take(3).enumerate() {
            for k in k0..k0 + w.states() {
                h_rate[(axis, k)] = 1.0;
            }
        }
        let velocity_every = (aids.velocity_every_s / TILT_STEP_S).round().max(1.0) as u64;
        let r_rate = aids
            .zero_rate_sigma_rad_s
            .map(|sigma| DMatrix::<f64>::identity(3, 3) * sigma * sigma);
        let r_still = aids
            .zero_velocity_sigma_m_s
            .map(|sigma| DMatrix::<f64>::identity(3, 3) * sigma * sigma);
        let mut reads = outage
            .map(|((from, _), read_s)| read_s.iter().map(|r| from + r).collect::<Vec<_>>())
            .unwrap_or_default()
            .into_iter()
            .peekable();
        let mut outage_horizontal_m2 = Vec::new();

        let duration_s = scenario.duration_s();
        let (mut sum, mut count) = (0.0, 0u64);
        let mut f = DMatrix::<f64>::identity(n, n);
        let mut step = 0u64;
        let mut t_s = 0.0;
        while t_s <= duration_s {
            let kin = kinematics_at(scenario, t_s, 25.0);
            let c = kin.truth.world_from_body.to_rotation_matrix().into_inner();
            let force_world = c * kin.specific_force_body_m_s2;
            f.fill(0.0);
            f.set_diagonal(&decay);
            // δθ̇ = −C·δω: every state of gyro axis i drives the attitude along C's column i;
            // δv̇ = δθ × f + C·δf: the accelerometers' states drive the velocity the same
            // way; δṗ = δv.
            let lever = -skew(&force_world) * TILT_STEP_S;
            for i in 0..3 {
                for j in 0..3 {
                    f[(VEL + i, ATT + j)] = lever[(i, j)];
                }
                f[(POS + i, VEL + i)] = TILT_STEP_S;
            }
            for (axis, (w, &k0)) in wander.iter().zip(&first).enumerate() {
                let (row0, sign) = if axis < 3 { (ATT, -1.0) } else { (VEL, 1.0) };
                for k in k0..k0 + w.states() {
                    for row in 0..3 {
                        f[(row0 + row, k)] = sign * c[(row, axis % 3)] * TILT_STEP_S;
                    }
                }
            }
            p = &f * &p * f.transpose() + &q;
            for (start, noise) in [(ATT, &gyro_noise), (VEL, &accel_noise)] {
                let world = c * noise * c.transpose();
                for i in 0..3 {
                    for j in 0..3 {
                        p[(start + i, start + j)] += world[(i, j)];
                    }
                }
            }
            let in_outage = outage.is_some_and(|((from, to), _)| t_s >= from && t_s < to);
            if step.is_multiple_of(velocity_every) && !in_outage {
                measure(&mut p, &h_velocity, &r_velocity);
                if let Some(r_position) = &r_position {
                    measure(&mut p, &h_position, r_position);
                }
            }
            // Where the board does not turn, the gyros read their bias: the filter's zero-rate
            // updates use that on a car's straights too (its rest detector sees no rotation
            // and a constant specific force).
            if let Some(r_rate) = &r_rate
                && kin.body_rate_rad_s.norm() < NOT_TURNING_RAD_S
            {
                measure(&mut p, &h_rate, r_rate);
                // Still as well: the zero-velocity update of the filter's rests.
                if let Some(r_still) = &r_still
                    && kin.truth.velocity_world_m_s.norm() < NOT_MOVING_M_S
                {
                    measure(&mut p, &h_velocity, r_still);
                }
            }
            if t_s >= from_s {
                sum += (p[(ATT, ATT)] + p[(ATT + 1, ATT + 1)]).max(0.0);
                count += 1;
            }
            while reads
                .next_if(|&read| t_s + 0.5 * TILT_STEP_S >= read)
                .is_some()
            {
                outage_horizontal_m2.push(p.fixed_view::<2, 2>(POS, POS).into_owned());
            }
            step += 1;
            t_s = step as f64 * TILT_STEP_S;
        }
        Self {
            tilt_rms_rad: (sum / count.max(1) as f64).sqrt(),
            outage_horizontal_m2,
        }
    }
}

/// The `prob` quantile (0–1) of the norm of a zero-mean 2-D Gaussian error of covariance
/// `cov`: with its eigenvalues λ₁, λ₂ the probability inside radius r is
/// 1 − (1/2π) ∫₀^2π exp(−r² / 2(λ₁cos²ψ + λ₂sin²ψ)) dψ (the disc in the whitened coordinates
/// is an ellipse whose radius in direction ψ is r / √(λ₁cos²ψ + λ₂sin²ψ); for one axis it is
/// Craig's form of erf), solved for `prob` by bisection. The 95th percentile lies between
/// `ALONG_AXIS_P95_PER_SIGMA`·√λ₁ (one axis) and `HORIZONTAL_P95_PER_SIGMA`·√λ₁ (a circle).
pub fn horizontal_quantile_m(cov: &Matrix2<f64>, prob: f64) -> f64 {
    let eig = cov.symmetric_eigenvalues();
    let (l1, l2) = (eig.max().max(0.0), eig.min().max(0.0));
    if l1 <= 0.0 {
        return 0.0;
    }
    let inside = |r: f64| {
        const STEPS: usize = 720;
        let dpsi = std::f64::consts::TAU / STEPS as f64;
        let outside: f64 = (0..STEPS)
            .map(|k| {
                let psi = (k as f64 + 0.5) * dpsi;
                let spread = l1 * psi.cos().powi(2) + l2 * psi.sin().powi(2);
                (-r * r / (2.0 * spread.max(f64::MIN_POSITIVE))).exp()
            })
            .sum();
        1.0 - outside * dpsi / std::f64::consts::TAU
    };
    // Beyond 5 √λ₁ lies less than 10⁻⁵ of the probability.
    let (mut lo, mut hi) = (0.0, 5.0 * l1.sqrt());
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if inside(mid) < prob {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn predict_terms(p: &DMatrix<f64>, a: &DVector<f64>, q: &DVector<f64>) -> DMatrix<f64> {
    let mut next = p.clone();
    for i in 0..p.nrows() {
        for j in 0..p.ncols() {
            next[(i, j)] *= a[i] * a[j];
        }
        next[(i, i)] += q[i];
    }
    next
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 95th percentile of the norm of a zero-mean 2-D Gaussian error of covariance `cov`, m.
    fn horizontal_p95_m(cov: &Matrix2<f64>) -> f64 {
        horizontal_quantile_m(cov, 0.95)
    }
    use crate::board::{BoardDescription, Channel};
    use crate::consts::STANDARD_GRAVITY_M_S2 as G;

    fn adxl210() -> PartErrors {
        let board = BoardDescription::seed();
        *board.part_errors(Channel::Ax)
    }

    #[test]
    fn one_term_known_exactly_matches_the_closed_form() {
        // A single Gauss–Markov term: its sum is itself, so its past fixes it exactly, and
        // the error is the double integral of its change since: for t ≪ τ a random walk of
        // intensity 2σ²/τ, whose double integral has variance (2σ²/τ)·t⁵/20.
        let mut part = adxl210();
        part.bias_instability_si = 1e-3 * G;
        part.bias_correlation_s = (1000.0, 1000.0);
        part.rate_random_walk_si_per_sqrt_s = 0.0;
        let t = 10.0;
        let sigma = outage_position_sigma_m(&part, &[t])[0];
        let q = 2.0 * part.bias_instability_si.powi(2) / 1000.0;
        let closed = (q * t.powi(5) / 20.0).sqrt();
        assert!(
            (sigma / closed - 1.0).abs() < 0.02,
            "{sigma} m against {closed} m"
        );
    }

    #[test]
    fn the_rate_random_walk_alone_gives_its_closed_form() {
        let mut part = adxl210();
        part.bias_instability_si = 0.0;
        let t = 30.0;
        let sigma = outage_position_sigma_m(&part, &[t])[0];
        let k = part.rate_random_walk_si_per_sqrt_s;
        assert!((sigma - (k * k * t.powi(5) / 20.0).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn knowing_only_the_sum_leaves_more_than_knowing_each_term() {
        // The floor lies between the exact knowledge of every term and none of the history
        // (the bias unknown at the start: a constant bias of σ alone gives ½σt²).
        let part = adxl210();
        let floor = outage_position_sigma_m(&part, &[30.0])[0];
        let each = position_sigma_m(&part, &[30.0], true)[0];
        let unknown = 0.5 * part.bias_instability_si * 30.0f64.powi(2);
        assert!(
            each < 0.95 * floor && floor < unknown,
            "{each} m, {floor} m, {unknown} m"
        );
        // The seed's ADXL210 (5.83 mg over 1–1000 s): the figure the README quotes.
        assert!((10.0..12.5).contains(&floor), "{floor} m");
    }

    /// The tilt RMS of [`Floor::along`] without an outage, rad.
    fn tilt_rms_rad(
        scenario: &Scenario,
        parts: (&[PartErrors; 3], &[PartErrors; 3]),
        aids: TiltAids,
        heading_sigma_rad: f64,
    ) -> f64 {
        let (gyros, accels) = parts;
        Floor::along(scenario, gyros, accels, aids, heading_sigma_rad, 29.0, None).tilt_rms_rad
    }

    fn seed_parts() -> ([PartErrors; 3], [PartErrors; 3]) {
        use crate::board::{ACCEL_CHANNELS, GYRO_CHANNELS};
        let board = BoardDescription::seed();
        (
            GYRO_CHANNELS.map(|c| *board.part_errors(c)),
            ACCEL_CHANNELS.map(|c| *board.part_errors(c)),
        )
    }

    #[test]
    fn the_drive_leaves_its_tilt_floor() {
        // The seed's board on the drive: the floor the README quotes (0.24°, computed by a
        // scratch script from the same model before it was written here). Without the
        // accelerometers' wander only a turn about the specific force itself stays hidden
        // (δθ ∥ f: a heading error, which an acceleration tips into the tilt's axes).
        let scenario = Scenario::builtin("drive").unwrap();
        let (gyros, accels) = seed_parts();
        let heading = 2f64.to_radians();
        let floor = tilt_rms_rad(&scenario, (&gyros, &accels), TiltAids::PERFECT, heading);
        assert!(
            (0.2..0.29).contains(&floor.to_degrees()),
            "{}°",
            floor.to_degrees()
        );
        let quiet = accels.map(|mut p| {
            p.bias_instability_si = 0.0;
            p.rate_random_walk_si_per_sqrt_s = 0.0;
            p
        });
        let without = tilt_rms_rad(&scenario, (&gyros, &quiet), TiltAids::PERFECT, heading);
        assert!(without.to_degrees() < 0.05, "{}°", without.to_degrees());
        // The filter's own aids (1 Hz fixes of 0.1 m/s and 3 m, zero rate with the gyros'
        // noise, zero velocity at rest) with an exact error model: above the floor, as every
        // measurement's noise costs.
        let own = TiltAids::gps(
            0.1,
            3.0,
            1.0,
            gyros[0].noise_density_si_per_sqrt_hz,
            (0.01, 0.02),
        );
        let matched = tilt_rms_rad(&scenario, (&gyros, &accels), own, heading);
        assert!(
            matched > floor * 1.1 && matched.to_degrees() < 0.4,
            "{}° against {}°",
            matched.to_degrees(),
            floor.to_degrees()
        );
    }

    #[test]
    fn an_outage_after_the_drive_leaves_more_than_the_bias_wander_alone() {
        // The drive's outage (120–150 s, read 10 s and 29.9 s into it): the estimator whose
        // velocity was exact before it still does not know how the specific-force error splits
        // between a tilt (which stays) and the accelerometers' terms (which wander and decay),
        // so it is left with more than the wander alone with the attitude known; with the
        // filter's own aids more still.
        let scenario = Scenario::builtin("drive").unwrap();
        let (gyros, accels) = seed_parts();
        let heading = 2f64.to_radians();
        let outage = Some(((120.0, 150.0), &[10.0, 29.9][..]));
        let p95 = |aids| {
            Floor::along(&scenario, &gyros, &accels, aids, heading, 29.0, outage)
                .outage_horizontal_m2
                .iter()
                .map(horizontal_p95_m)
                .collect::<Vec<_>>()
        };
        let perfect = p95(TiltAids::PERFECT);
        let own = p95(TiltAids::gps(
            0.1,
            3.0,
            1.0,
            gyros[0].noise_density_si_per_sqrt_hz,
            (0.01, 0.02),
        ));
        let wander = outage_position_sigma_m(&accels[0], &[10.0, 29.9]);
        assert_eq!((perfect.len(), own.len()), (2, 2));
        for k in 0..2 {
            let alone = wander[k] * HORIZONTAL_P95_PER_SIGMA;
            assert!(
                perfect[k] > alone && own[k] > perfect[k],
                "{k}: wander alone {alone:.1} m, velocity exact {:.1} m, own aids {:.1} m",
                perfect[k],
                own[k]
            );
        }
        // The figures the README quotes (30 s: 33.5 m, 46.9 m).
        assert!((31.0..36.0).contains(&perfect[1]), "{perfect:?}");
        assert!((42.0..52.0).contains(&own[1]), "{own:?}");
    }

    #[test]
    fn the_p95_of_a_horizontal_error_lies_between_one_axis_and_a_circle() {
        let circle = horizontal_p95_m(&Matrix2::new(4.0, 0.0, 0.0, 4.0));
        assert!(
            (circle - 2.0 * HORIZONTAL_P95_PER_SIGMA).abs() < 1e-6,
            "{circle}"
        );
        let line = horizontal_p95_m(&Matrix2::new(4.0, 0.0, 0.0, 0.0));
        assert!(
            (line - 2.0 * ALONG_AXIS_P95_PER_SIGMA).abs() < 1e-3,
            "{line}"
        );
        // An ellipse, turned: between the two, and the same whichever way it points.
        let (c, s) = (0.6f64, 0.8f64);
        let rot = Matrix2::new(c, -s, s, c);
        let ellipse = rot * Matrix2::new(4.0, 0.0, 0.0, 1.0) * rot.transpose();
        let p = horizontal_p95_m(&ellipse);
        assert!(line < p && p < circle, "{line} < {p} < {circle}");
        assert!((p - horizontal_p95_m(&Matrix2::new(4.0, 0.0, 0.0, 1.0))).abs() < 1e-6);
        assert_eq!(horizontal_p95_m(&Matrix2::zeros()), 0.0);
        // A circle's median: σ·√(2 ln 2).
        let median = horizontal_quantile_m(&Matrix2::new(4.0, 0.0, 0.0, 4.0), 0.5);
        assert!(
            (median - 2.0 * (2.0 * 2f64.ln()).sqrt()).abs() < 1e-6,
            "{median}"
        );
    }

    #[test]
    fn the_error_grows_with_time() {
        let s = outage_position_sigma_m(&adxl210(), &[5.0, 10.0, 20.0, 30.0]);
        assert!(s.windows(2).all(|w| w[1] > w[0]), "{s:?}");
    }
}

//! The error-state Kalman filter's maths, pure: the 36 error states, their covariance, the
//! linearised error dynamics, and the measurement update in Joseph form.
//!
//! Follows the indirect (error-state) formulation of the strapdown INS literature — J. Solà,
//! "Quaternion kinematics for the error-state Kalman filter" (2017), §5–7, and the
//! navigation-frame φ-angle form of Groves, *Principles of GNSS, Inertial, and Multisensor
//! Integrated Navigation Systems* (2nd ed.), §14.2 — reduced to the seed's world: a flat,
//! non-rotating local-level frame (ENU), constant gravity (seed §6.1). The attitude error is
//! a small rotation in the **world** frame, `world_from_body_true = Exp(δθ) ⊗ world_from_body`,
//! so its third component is exactly the heading error and its first two the tilt — a gravity
//! or magnetometer update then touches the angles it can see and nothing else.
//!
//! Error dynamics (f̂ the bias-corrected specific force, C = world_from_body):
//! ```text
//! δθ' = −C (δb_g + δb_gf) − C δE ω̂ − C n_g     δv' = −[C f̂]× δθ − C δb_a − C δA f̂ − C n_a
//! δp' = δv        δb_g' = −δb_g/τ_g + n_bg     δb_gf' = −δb_gf/τ_gf + n_bgf
//! δb_a' = −δb_a/τ_a + n_ba                     δE' = 0        δA' = 0
//! ```
//! The biases are first-order Gauss–Markov processes: a bias instability σ over a correlation
//! time τ is a driving noise of 2σ²/τ (Groves §14.2.6), which keeps the bias estimate able to
//! follow a wandering bias instead of freezing as a random constant would. The gyros' bias is
//! two of them, a slow part b_g and a fast part b_gf (the long and the short half of a
//! flicker band, `FilterSettings::from_board`): one term cannot be both — with the 32 s centre
//! of the seed board's 1–1000 s band it let the bias move by only 0.025 °/s in a second where
//! the flicker moves it by 0.06 °/s, and the filter's bias σ was too small at rest (46 of 60
//! axes within 2σ, against 54–60 for a true σ).
//!
//! E is the gyros' scale and cross-axis error, a 3 × 3 matrix: the gyros read (I + E)·ω + b,
//! so the rate is (I − E)·(reading − b) to first order (the second order, E², is 0.04 % for a
//! 2 % error). Its diagonal is each gyro's sensitivity error, its off-diagonal terms the tilt
//! of each sensitive axis towards the others (Groves §4.4.2, the "scale factor and
//! cross-coupling" states of §14.2.7). They are constants of the part, a random constant here
//! (no driving noise), and observable only while the board turns: a sustained rotation's error
//! is coherent — 2 % of 50 °/s is 1 °/s for as long as the turn lasts — which the velocity
//! updates (zero velocity, GPS) see and the states then learn, where a noise model can only
//! cover it with a worst case (the plumb line and the compass leave them alone: `nav::filter`).
//!
//! A is the same for the accelerometers: the specific force is (I − A)·(reading − b). Its
//! off-diagonal terms matter where the board accelerates hard along one axis again and again:
//! a foot's swing (±30 m/s² forward, 1.4 m per stride) tilted by the ICM-42688's ±0.57° into
//! the vertical leaves ~1 cm of height per stride, every stride the same way — a drift with
//! the distance walked that no random walk in the covariance stands for (the foot walk's
//! position NEES was 40 with A as a noise; with the accelerometers' misalignment switched off
//! in the simulator it was 0.4). The zero-velocity updates of each stance see it.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Number of error states.
pub const N: usize = 36;
/// Attitude error (world frame: tilt about east, tilt about north, heading about up), rad.
pub const ATT: usize = 0;
/// Velocity error (world ENU), m/s.
pub const VEL: usize = 3;
/// Position error (world ENU), m.
pub const POS: usize = 6;
/// Gyro bias error (body frame), rad/s.
pub const BG: usize = 9;
/// Accelerometer bias error (body frame), m/s².
pub const BA: usize = 12;
/// Gyro scale and cross-axis error E (body frame, dimensionless), row by row: `SG + 3·i + j`
/// is how much of the rate about axis j the gyro on axis i reads.
pub const SG: usize = 15;
/// The gyro bias's fast part (body frame), rad/s: the short end of the flicker that the slow
/// part [`BG`] cannot follow; the rate sees their sum.
pub const BGF: usize = 24;
/// Accelerometer scale and cross-axis error A (body frame, dimensionless), row by row:
/// `SA + 3·i + j` is how much of the specific force along axis j the accelerometer on axis i
/// reads — the accelerometers' counterpart of [`SG`]: the specific force is
/// (I − A)·(reading − bias), measured from the specific force at a level Null where there was
/// one (`Filter`: the Null's offsets already hold what A read there).
pub const SA: usize = 27;

pub type Cov = SMatrix<f64, N, N>;
pub type ErrorVector = SVector<f64, N>;

/// Skew-symmetric matrix: `skew(a) * b == a × b`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Continuous-time noise figures of the error dynamics (spectral densities).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// Gyro white noise (angle random walk), rad/s/√Hz.
    pub gyro_rad_s_rt_hz: f64,
    /// Accelerometer white noise (velocity random walk), m/s²/√Hz.
    pub accel_m_s2_rt_hz: f64,
    /// Gyro bias instability, its slow part (1 σ of the Gauss–Markov bias `BG`) per body axis,
    /// rad/s — each gyro's own part (the seed's board has an ENV05 on z with half the ENC03's
    /// figure) — and its correlation time, s.
    pub gyro_bias_rad_s: Vector3<f64>,
    pub gyro_bias_tau_s: f64,
    /// The fast part of the gyros' bias wander (1 σ per body axis, rad/s) and its correlation
    /// time, s: zero where the source does not say (a log of an unknown IMU).
    pub gyro_bias_fast_rad_s: Vector3<f64>,
    pub gyro_bias_fast_tau_s: f64,
    /// Accelerometer bias instability, m/s², and its correlation time, s.
    pub accel_bias_m_s2: f64,
    pub accel_bias_tau_s: f64,
}

/// What the error dynamics of one propagation interval depend on.
#[derive(Debug, Clone, Copy)]
pub struct Interval {
    pub world_from_body: UnitQuaternion<f64>,
    /// Mean bias-corrected specific force over the interval, in the world frame, m/s².
    pub specific_force_world_m_s2: Vector3<f64>,
    /// What a scale or cross-axis error does over the interval: entry i is Σ C·eᵢ·(ω·dt)ᵀ over
    /// the samples (C = world_from_body at each, ω the corrected body rate), rad — the world
    /// attitude error a unit error of E's row i leaves, per column j. Summed sample by sample:
    /// a foot's swing turns 20° within one 20 ms interval.
    pub turn_by_axis_world_rad: [Matrix3<f64>; 3],
    /// The same for the accelerometers' error A: entry i is Σ C·eᵢ·(f·dt)ᵀ over the samples
    /// (f the corrected body specific force), m/s — the world velocity error a unit error of
    /// A's row i leaves, per column j.
    pub dv_by_axis_world_m_s: [Matrix3<f64>; 3],
    pub dt_s: f64,
    /// The part of `dt_s` in which the attitude integrated the gyros: at rest the filter holds
    /// it instead (`Filter::process`), and the gyros' noise and bias then leave no error in it.
    pub attitude_dt_s: f64,
}

#[cfg(test)]
impl Interval {
    /// An interval at a constant attitude and rate (the tests' intervals).
    pub fn steady(
        world_from_body: UnitQuaternion<f64>,
        specific_force_world_m_s2: Vector3<f64>,
        rate_body_rad_s: Vector3<f64>,
        dt_s: f64,
    ) -> Self {
        let c = world_from_body.to_rotation_matrix().into_inner();
        let force_body = c.transpose() * specific_force_world_m_s2;
        Self {
            world_from_body,
            specific_force_world_m_s2,
            turn_by_axis_world_rad: turn_by_axis(&c, &(rate_body_rad_s * dt_s)),
            dv_by_axis_world_m_s: turn_by_axis(&c, &(force_body * dt_s)),
            dt_s,
            attitude_dt_s: dt_s,
        }
    }
}

/// One sample's share of [`Interval::turn_by_axis_world_rad`] (C·eᵢ·Δθᵀ for each row i), and
/// with the velocity change Δv = f·dt in place of Δθ of [`Interval::dv_by_axis_world_m_s`].
pub fn turn_by_axis(c: &Matrix3<f64>, turn_body_rad: &Vector3<f64>) -> [Matrix3<f64>; 3] {
    [0, 1, 2].map(|i| c.column(i) * turn_body_rad.transpose())
}

/// One sample's [`turn_by_axis`] added to an interval's sums.
pub fn add_by_axis(sums: &mut [Matrix3<f64>; 3], c: &Matrix3<f64>, body: &Vector3<f64>) {
    for (sum, share) in sums.iter_mut().zip(turn_by_axis(c, body)) {
        *sum += share;
    }
}

/// The transition matrix Φ ≈ I + F·dt of one interval (first order: the interval is at most a
/// few tens of milliseconds, where the second-order term is below 10⁻³ of the first for the
/// rates and accelerations a hand or a car makes), dense: the reference the block-sparse
/// [`propagate`] is checked against.
pub fn transition(iv: &Interval, noise: &ProcessNoise) -> Cov {
    let mut phi = Cov::identity();
    for ((r, c), block) in TRANSITION_BLOCKS.iter().zip(transition_blocks(iv, noise)) {
        let mut target = phi.fixed_view_mut::<3, 3>(*r, *c);
        target += block;
    }
    phi
}

/// Φ − I of one interval as its non-zero 3×3 blocks, in the order of [`TRANSITION_BLOCKS`].
pub fn transition_blocks(iv: &Interval, noise: &ProcessNoise) -> [Matrix3<f64>; 14] {
    let c = iv.world_from_body.to_rotation_matrix().into_inner();
    let dt = iv.dt_s;
    let decay = |tau: f64| Matrix3::identity() * ((-dt / tau).exp() - 1.0);
    // δθ' = −C δE ω̂: the attitude error of row i of δE is −Σ C eᵢ (ω dt)ᵀ over the interval.
    let [e0, e1, e2] = iv.turn_by_axis_world_rad;
    // δv' = −C δA f̂ the same way, row by row of δA.
    let [a0, a1, a2] = iv.dv_by_axis_world_m_s;
    let dt_att = iv.attitude_dt_s;
    [
        -c * dt_att,
        -c * dt_att,
        -e0,
        -e1,
        -e2,
        -skew(&iv.specific_force_world_m_s2) * dt,
        -c * dt,
        Matrix3::identity() * dt,
        decay(noise.gyro_bias_tau_s),
        decay(noise.accel_bias_tau_s),
        decay(noise.gyro_bias_fast_tau_s),
        -a0,
        -a1,
        -a2,
    ]
}

/// The discrete process noise of one interval: diagonal in the body-frame noises, which are
/// isotropic, so rotating them to the world frame leaves them diagonal (C·σ²I·Cᵀ = σ²I).
pub fn process_noise(iv: &Interval, noise: &ProcessNoise) -> SVector<f64, N> {
    let dt = iv.dt_s;
    let mut q = SVector::<f64, N>::zeros();
    let gm = |sigma: f64, tau: f64| sigma * sigma * (1.0 - (-2.0 * dt / tau).exp());
    for k in 0..3 {
        q[ATT + k] = noise.gyro_rad_s_rt_hz.powi(2) * iv.attitude_dt_s;
        q[VEL + k] = noise.accel_m_s2_rt_hz.powi(2) * dt;
        q[BG + k] = gm(noise.gyro_bias_rad_s[k], noise.gyro_bias_tau_s);
        q[BA + k] = gm(noise.accel_bias_m_s2, noise.accel_bias_tau_s);
        q[BGF + k] = gm(noise.gyro_bias_fast_rad_s[k], noise.gyro_bias_fast_tau_s);
    }
    q
}

/// The 3×3 blocks (row, column) where Φ − I is non-zero (see [`transition_blocks`]): the
/// attitude's from the gyro bias's two parts and the gyros' scale states, the velocity's from
/// the attitude, the accelerometer bias and the accelerometers' scale states, the position's
/// from the velocity, and the biases' decay.
const TRANSITION_BLOCKS: [(usize, usize); 14] = [
    (ATT, BG),
    (ATT, BGF),
    (ATT, SG),
    (ATT, SG + 3),
    (ATT, SG + 6),
    (VEL, ATT),
    (VEL, BA),
    (POS, VEL),
    (BG, BG),
    (BA, BA),
    (BGF, BGF),
    (VEL, SA),
    (VEL, SA + 3),
    (VEL, SA + 6),
];

/// The states whose rows of Φ − I hold a block of [`TRANSITION_BLOCKS`], in ascending order:
/// the attitude, velocity, position and the biases. The scale states E and A are constants
/// (their rows of Φ are the identity's), so where both of an entry's states are scale
/// states the propagation leaves P as it is.
const MOVING: [usize; 6] = [ATT, VEL, POS, BG, BA, BGF];
/// Number of moving states.
const NM: usize = 3 * MOVING.len();
/// The scale states, which [`MOVING`] leaves out: two runs of nine.
const CONSTANT: [usize; 2] = [SG, SA];
const _: () = assert!(NM + 9 * CONSTANT.len() == N);

/// Where a moving block starts among the moving states.
const fn moving_index(block: usize) -> usize {
    match block {
        ATT => 0,
        VEL => 3,
        POS => 6,
        BG => 9,
        BA => 12,
        BGF => 15,
        _ => panic!("not a moving block"),
    }
}

// Every block of Φ − I lies in a moving row: checked when the program is built.
const _: () = {
    let mut k = 0;
    while k < TRANSITION_BLOCKS.len() {
        moving_index(TRANSITION_BLOCKS[k].0);
        k += 1;
    }
};

/// P ← Φ P Φᵀ + Q with Φ = I + D, D zero but for the fourteen 3×3 blocks of
/// [`TRANSITION_BLOCKS`], all in the rows of the [`MOVING`] states: M = Φ P differs from P
/// only in those 18 rows (P + D P there), and Φ P Φᵀ = M Φᵀ differs from M only in those 18
/// columns. So the moving rows of M are built from D's blocks, the moving × moving corner of
/// M Φᵀ from M's moving rows, and the 18 × 18 corner of the scale states is left alone —
/// 6 800 products in place of the 93 000 of the dense form (checked equal to it in a test),
/// and D is never built whole.
pub fn propagate(p: &mut Cov, iv: &Interval, noise: &ProcessNoise) {
    let blocks = transition_blocks(iv, noise);
    // The moving rows of M = Φ P: P's rows plus D's block (r, c) times P's row block c.
    let mut m = SMatrix::<f64, NM, N>::zeros();
    for (k, &r) in MOVING.iter().enumerate() {
        m.fixed_view_mut::<3, N>(3 * k, 0)
            .copy_from(&p.fixed_view::<3, N>(r, 0));
    }
    for (&(r, c), b) in TRANSITION_BLOCKS.iter().zip(&blocks) {
        m.fixed_view_mut::<3, N>(moving_index(r), 0)
            .gemm(1.0, b, &p.fixed_view::<3, N>(c, 0), 1.0);
    }
    // Their moving columns of M Φᵀ: M's plus M's column block c times D's block (r, c)
    // transposed.
    let mut corner = SMatrix::<f64, NM, NM>::zeros();
    for (k, &r) in MOVING.iter().enumerate() {
        corner
            .fixed_view_mut::<NM, 3>(0, 3 * k)
            .copy_from(&m.fixed_view::<NM, 3>(0, r));
    }
    for (&(r, c), b) in TRANSITION_BLOCKS.iter().zip(&blocks) {
        corner.fixed_view_mut::<NM, 3>(0, moving_index(r)).gemm(
            1.0,
            &m.fixed_view::<NM, 3>(0, c),
            &b.transpose(),
            1.0,
        );
    }
    // Written back symmetric: the scale states' columns of the moving rows are M's (and their
    // rows the mirror), the moving corner its lower triangle, mirrored (block (a, b) below
    // the diagonal and the diagonal blocks' lower triangles).
    for (a, &ra) in MOVING.iter().enumerate() {
        let rows = m.fixed_view::<3, N>(3 * a, 0);
        for &first in &CONSTANT {
            let block = rows.fixed_view::<3, 9>(0, first);
            p.fixed_view_mut::<3, 9>(ra, first).copy_from(&block);
            p.fixed_view_mut::<9, 3>(first, ra).tr_copy_from(&block);
        }
        for (b, &rb) in MOVING[..=a].iter().enumerate() {
            let block = corner.fixed_view::<3, 3>(3 * a, 3 * b);
            if a == b {
                for i in 0..3 {
                    for j in 0..=i {
                        p[(ra + i, ra + j)] = block[(i, j)];
                        p[(ra + j, ra + i)] = block[(i, j)];
                    }
                }
            } else {
                p.fixed_view_mut::<3, 3>(ra, rb).copy_from(&block);
                p.fixed_view_mut::<3, 3>(rb, ra).tr_copy_from(&block);
            }
        }
    }
    for (k, q) in process_noise(iv, noise).iter().enumerate() {
        p[(k, k)] += q;
    }
}

/// H P for a measurement matrix with few non-zero columns — every aid source's H touches a
/// handful of the N states (zero velocity 3, the plumb line 6, the GPS position 9) — summed
/// over those columns only, in the dense product's order: the skipped terms are exact zeros,
/// so the result is the dense one to the last bit, at a fraction of its N·M·N products (the
/// innovation and the update each need it, once per aid source and epoch).
fn h_times_p<const M: usize>(h: &SMatrix<f64, M, N>, p: &Cov) -> SMatrix<f64, M, N> {
    let mut hp = SMatrix::<f64, M, N>::zeros();
    for c in nonzero_columns(h) {
        let h_col = h.column(c);
        for j in 0..N {
            let p_cj = p[(c, j)];
            for m in 0..M {
                hp[(m, j)] += h_col[m] * p_cj;
            }
        }
    }
    hp
}

/// The columns of H with a non-zero entry, in order: the states a measurement touches.
fn nonzero_columns<const M: usize>(h: &SMatrix<f64, M, N>) -> impl Iterator<Item = usize> + '_ {
    (0..N).filter(|&c| h.column(c).iter().any(|&v| v != 0.0))
}

/// A · Hᵀ for an M × N matrix A (H P, here), over H's non-zero columns only (see
/// [`h_times_p`]).
fn times_ht<const M: usize>(a: &SMatrix<f64, M, N>, h: &SMatrix<f64, M, N>) -> SMatrix<f64, M, M> {
    let mut out = SMatrix::<f64, M, M>::zeros();
    for c in nonzero_columns(h) {
        let h_col = h.column(c);
        for j in 0..M {
            for i in 0..M {
                out[(i, j)] += a[(i, c)] * h_col[j];
            }
        }
    }
    out
}

/// The outcome of one measurement update before it is applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation<const M: usize> {
    pub innovation: SVector<f64, M>,
    /// Innovation covariance S = H P Hᵀ + R (its diagonal is logged).
    pub variance: SVector<f64, M>,
    /// Normalised innovation squared yᵀ S⁻¹ y: χ² with M degrees of freedom when the filter's
    /// covariance tells the truth.
    pub test_ratio: f64,
}

/// What the innovation's test computed that its update needs again: H P, S and S⁻¹ for one
/// measurement under one covariance (the update must be applied to that same P).
#[derive(Debug, Clone, Copy)]
pub struct Gain<const M: usize> {
    hp: SMatrix<f64, M, N>,
    s: SMatrix<f64, M, M>,
    s_inv: SMatrix<f64, M, M>,
}

impl<const M: usize> Gain<M> {
    /// The same H and P with R grown by `extra_r` (a measurement whose information is spread
    /// over several epochs): H P kept, S and S⁻¹ anew.
    pub fn with_extra_noise(&self, extra_r: &SMatrix<f64, M, M>) -> Option<Self> {
        let s = self.s + extra_r;
        let s_inv = s.try_inverse()?;
        Some(Self {
            hp: self.hp,
            s,
            s_inv,
        })
    }
}

/// Innovation statistics of `y` under `h` and `r` (no state change), and what its update
/// needs.
pub fn innovation<const M: usize>(
    p: &Cov,
    h: &SMatrix<f64, M, N>,
    r: &SMatrix<f64, M, M>,
    y: &SVector<f64, M>,
) -> Option<(Innovation<M>, Gain<M>)> {
    let hp = h_times_p(h, p);
    let s = times_ht(&hp, h) + r;
    let s_inv = s.try_inverse()?;
    let test_ratio = (y.transpose() * s_inv * y)[(0, 0)];
    test_ratio.is_finite().then_some((
        Innovation {
            innovation: *y,
            variance: s.diagonal(),
            test_ratio,
        },
        Gain { hp, s, s_inv },
    ))
}

/// Kalman update in Joseph form, P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ, which stays symmetric and
/// positive definite under round-off where the short form (I − KH) P does not. Returns the
/// error-state estimate δx = K y to inject. `gain` is [`innovation`]'s for this P.
pub fn update<const M: usize>(p: &mut Cov, gain: &Gain<M>, y: &SVector<f64, M>) -> ErrorVector {
    update_considering(p, gain, y, &[])
}

/// The same update with the error states `considered` left as they are: their rows of the
/// gain are zero (the Schmidt–Kalman "consider" update, Simon 2006, §7.4), so the measurement
/// corrects the others while these keep their value and their variance; their correlations
/// follow. The Joseph form holds for any gain, so P stays exact for this suboptimal one.
pub fn update_considering<const M: usize>(
    p: &mut Cov,
    gain: &Gain<M>,
    y: &SVector<f64, M>,
    considered: &[usize],
) -> ErrorVector {
    let Gain { hp, s, s_inv } = gain;
    // P Hᵀ = (H P)ᵀ, P being symmetric.
    let mut k = hp.transpose() * s_inv;
    for &i in considered {
        k.row_mut(i).fill(0.0);
    }
    // (I − KH) P (I − KH)ᵀ + K R Kᵀ = P − A − Aᵀ + K S Kᵀ with A = K (H P) and S = H P Hᵀ + R,
    // for any gain K. A has rows only where K has (a consider update zeroes half of them —
    // the plumb line and the compass leave the 18 scale states alone) and K S Kᵀ only that
    // block: only the entries in a row or column of K's non-zero rows change, each by M-term
    // sums, in place — a fraction of the dense form's three N × M × N products (checked equal
    // to it in a test), and no N × N temporary.
    let ks = k * s;
    let live = std::array::from_fn::<bool, N, _>(|i| k.row(i).iter().any(|&v| v != 0.0));
    // A's entry (i, j): row i of K times column j of H P.
    let a = |i: usize, j: usize| (0..M).fold(0.0, |sum, m| sum + k[(i, m)] * hp[(m, j)]);
    for j in 0..N {
        for i in j..N {
            let mut v = p[(i, j)];
            if live[i] {
                v -= a(i, j);
            }
            if live[j] {
                v -= a(j, i);
                if live[i] {
                    v += (0..M).fold(0.0, |sum, m| sum + ks[(i, m)] * k[(j, m)]);
                }
            }
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
    }
    k * y
}

/// The reset after an injection, P ← G P Gᵀ with G the identity but for its attitude block
/// `g` (Solà 2017, §7.2): the attitude rows become g times P's (and the columns their
/// mirror), the attitude corner g P Gᵀ, symmetrised against round-off.
pub fn reset_attitude(p: &mut Cov, g: &Matrix3<f64>) {
    let rows = g * p.fixed_view::<3, N>(ATT, 0);
    let corner = rows.fixed_view::<3, 3>(0, ATT) * g.transpose();
    for i in 0..3 {
        for j in 0..N {
            let v = if (ATT..ATT + 3).contains(&j) {
                0.5 * (corner[(i, j - ATT)] + corner[(j - ATT, i)])
            } else {
                rows[(i, j)]
            };
            p[(ATT + i, j)] = v;
            p[(j, ATT + i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise() -> ProcessNoise {
        ProcessNoise {
            gyro_rad_s_rt_hz: 1e-3,
            accel_m_s2_rt_hz: 1e-2,
            gyro_bias_rad_s: Vector3::new(1e-3, 2e-3, 5e-4),
            gyro_bias_tau_s: 100.0,
            gyro_bias_fast_rad_s: Vector3::new(3e-3, 1e-3, 2e-3),
            gyro_bias_fast_tau_s: 2.0,
            accel_bias_m_s2: 1e-2,
            accel_bias_tau_s: 100.0,
        }
    }

    #[test]
    fn the_sparse_products_equal_the_dense_ones() {
        let a = Cov::from_fn(|i, j| ((i * 7 + j * 11) % 13) as f64 * 0.1 - 0.4);
        let p = a * a.transpose();
        let mut h = SMatrix::<f64, 3, N>::zeros();
        h.fixed_view_mut::<3, 3>(0, ATT)
            .copy_from(&skew(&Vector3::new(0.1, -0.3, 9.8)));
        h.fixed_view_mut::<3, 3>(0, BA)
            .copy_from(&Matrix3::new(0.9, 0.1, 0.0, -0.1, 0.9, 0.2, 0.0, 0.3, 1.0));
        let hp = h_times_p(&h, &p);
        assert!((hp - h * p).norm() <= 1e-12 * (h * p).norm());
        assert!((times_ht(&hp, &h) - h * p * h.transpose()).norm() <= 1e-12 * hp.norm());
    }

    #[test]
    fn the_joseph_update_equals_its_dense_form() {
        let a = Cov::from_fn(|i, j| {
            ((i * 5 + j * 3) % 7) as f64 * 0.02 + if i == j { 1.0 } else { 0.0 }
        });
        let p0 = a * a.transpose();
        let mut h = SMatrix::<f64, 3, N>::zeros();
        h.fixed_view_mut::<3, 3>(0, ATT)
            .copy_from(&skew(&Vector3::new(0.0, 0.0, 9.8)));
        h.fixed_view_mut::<3, 3>(0, BA)
            .copy_from(&Matrix3::identity());
        let r = Matrix3::identity() * 0.3;
        let y = Vector3::new(0.1, -0.2, 0.05);
        let (_, gain) = innovation(&p0, &h, &r, &y).unwrap();
        let mut p = p0;
        update(&mut p, &gain, &y);
        let k = p0 * h.transpose() * gain.s_inv;
        let ikh = Cov::identity() - k * h;
        let dense = ikh * p0 * ikh.transpose() + k * r * k.transpose();
        assert!((p - dense).norm() < 1e-12 * dense.norm());
        // And for a consider update's gain (rows zeroed), which the rows-only products skip.
        let considered = [SA, SA + 4, BG + 1, ATT + 2];
        let mut p = p0;
        update_considering(&mut p, &gain, &y, &considered);
        let mut k = k;
        for &i in &considered {
            k.row_mut(i).fill(0.0);
        }
        let ikh = Cov::identity() - k * h;
        let dense = ikh * p0 * ikh.transpose() + k * r * k.transpose();
        assert!((p - dense).norm() < 1e-12 * dense.norm());
    }

    #[test]
    fn a_consider_update_leaves_its_states_and_their_variance_alone() {
        let a = Cov::from_fn(|i, j| {
            ((i * 5 + j * 3) % 7) as f64 * 0.02 + if i == j { 1.0 } else { 0.0 }
        });
        let p0 = a * a.transpose();
        let mut h = SMatrix::<f64, 3, N>::zeros();
        h.fixed_view_mut::<3, 3>(0, VEL)
            .copy_from(&Matrix3::identity());
        let r = Matrix3::identity() * 0.01;
        let y = Vector3::new(0.1, -0.2, 0.05);
        let (_, gain) = innovation(&p0, &h, &r, &y).unwrap();
        let considered = [ATT + 2, BG + 2];
        let mut p = p0;
        let dx = update_considering(&mut p, &gain, &y, &considered);
        for &i in &considered {
            assert_eq!(dx[i], 0.0);
            assert!((p[(i, i)] - p0[(i, i)]).abs() < 1e-12, "variance of {i}");
        }
        // The others are corrected (the velocity nearly to the measurement), and P stays a
        // covariance: symmetric, positive definite, and no tighter than the optimal update's.
        assert!(dx[VEL].abs() > 0.05);
        assert!(p.cholesky().is_some());
        let mut optimal = p0;
        update(&mut optimal, &gain, &y);
        assert!(p.trace() >= optimal.trace());
    }

    #[test]
    fn the_attitude_reset_equals_its_dense_form() {
        let a = Cov::from_fn(|i, j| ((i * 3 + j * 5) % 11) as f64 * 0.03 - 0.1);
        let p0 = a * a.transpose() + Cov::identity();
        let g = Matrix3::identity() + skew(&Vector3::new(0.02, -0.01, 0.03)) * 0.5;
        let mut big_g = Cov::identity();
        big_g.fixed_view_mut::<3, 3>(ATT, ATT).copy_from(&g);
        let dense = big_g * p0 * big_g.transpose();
        let mut p = p0;
        reset_attitude(&mut p, &g);
        assert!((p - dense).norm() < 1e-12 * dense.norm());
        assert_eq!(p, p.transpose());
    }

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(0.3, -1.2, 2.0);
        let b = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }

    #[test]
    fn sparse_propagation_equals_the_dense_product() {
        let iv = Interval::steady(
            UnitQuaternion::from_euler_angles(0.3, -0.5, 1.2),
            Vector3::new(0.5, -1.0, 9.9),
            Vector3::new(0.7, -0.2, 1.5),
            0.02,
        );
        // A random-looking symmetric positive definite P.
        let a = Cov::from_fn(|i, j| {
            ((i * 7 + j * 13) % 11) as f64 * 0.01 + if i == j { 1.0 } else { 0.0 }
        });
        let p0 = a * a.transpose();
        let mut p = p0;
        propagate(&mut p, &iv, &noise());
        let phi = transition(&iv, &noise());
        let dense = phi * p0 * phi.transpose() + Cov::from_diagonal(&process_noise(&iv, &noise()));
        assert!(
            (p - dense).norm() < 1e-12 * dense.norm(),
            "{}",
            (p - dense).norm()
        );
    }

    /// The linearised dynamics against numerical differentiation of the nominal mechanisation:
    /// perturb the true state by δx, integrate truth and estimate over a short interval with
    /// the same measurements, and compare the error that results with Φ δx.
    #[test]
    fn error_dynamics_match_numerical_differentiation() {
        let q = UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0);
        let f_body = Vector3::new(1.0, -2.0, 9.5);
        let w_body = Vector3::new(0.2, 0.5, -0.3);
        let dt = 1e-3;
        let g = Vector3::new(0.0, 0.0, -9.80665);
        // One Euler step of the nominal mechanisation with biases and the gyros' scale and
        // cross-axis error removed.
        let step = |q: UnitQuaternion<f64>,
                    v: Vector3<f64>,
                    p: Vector3<f64>,
                    bg: Vector3<f64>,
                    bgf: Vector3<f64>,
                    ba: Vector3<f64>,
                    e: Matrix3<f64>,
                    acc_err: Matrix3<f64>| {
            let q1 = q * UnitQuaternion::from_scaled_axis(
                (Matrix3::identity() - e) * (w_body - bg - bgf) * dt,
            );
            let a = q * ((Matrix3::identity() - acc_err) * (f_body - ba)) + g;
            (q1, v + a * dt, p + v * dt)
        };
        let iv = Interval::steady(q, q * f_body, w_body, dt);
        let phi = transition(&iv, &noise());
        let eps = 1e-6;
        for k in 0..N {
            let mut dx = ErrorVector::zeros();
            dx[k] = eps;
            let att = Vector3::new(dx[ATT], dx[ATT + 1], dx[ATT + 2]);
            let dv = Vector3::new(dx[VEL], dx[VEL + 1], dx[VEL + 2]);
            let dp = Vector3::new(dx[POS], dx[POS + 1], dx[POS + 2]);
            let dbg = Vector3::new(dx[BG], dx[BG + 1], dx[BG + 2]);
            let dbgf = Vector3::new(dx[BGF], dx[BGF + 1], dx[BGF + 2]);
            let dba = Vector3::new(dx[BA], dx[BA + 1], dx[BA + 2]);
            let de = Matrix3::from_row_slice(&dx.as_slice()[SG..SG + 9]);
            let da = Matrix3::from_row_slice(&dx.as_slice()[SA..SA + 9]);
            let (qe, ve, pe) = step(
                q,
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                Matrix3::zeros(),
                Matrix3::zeros(),
            );
            // The truth: the estimate perturbed by δx; its biases are the estimate's plus δb.
            let qt0 = UnitQuaternion::from_scaled_axis(att) * q;
            let (qt, vt, pt) = step(qt0, dv, dp, dbg, dbgf, dba, de, da);
            let att_err = (qt * qe.inverse()).scaled_axis();
            let mut err = ErrorVector::zeros();
            err.fixed_rows_mut::<3>(ATT).copy_from(&att_err);
            err.fixed_rows_mut::<3>(VEL).copy_from(&(vt - ve));
            err.fixed_rows_mut::<3>(POS).copy_from(&(pt - pe));
            // Bias errors evolve by the Gauss–Markov decay alone.
            let decay_g = (-dt / noise().gyro_bias_tau_s).exp();
            let decay_a = (-dt / noise().accel_bias_tau_s).exp();
            err.fixed_rows_mut::<3>(BG).copy_from(&(dbg * decay_g));
            err.fixed_rows_mut::<3>(BA).copy_from(&(dba * decay_a));
            let decay_gf = (-dt / noise().gyro_bias_fast_tau_s).exp();
            err.fixed_rows_mut::<3>(BGF).copy_from(&(dbgf * decay_gf));
            // The scale and cross-axis errors are constants.
            err.fixed_rows_mut::<9>(SG)
                .copy_from(&dx.fixed_rows::<9>(SG));
            err.fixed_rows_mut::<9>(SA)
                .copy_from(&dx.fixed_rows::<9>(SA));
            let predicted = phi.column(k) * eps;
            assert!(
                (err - predicted).norm() < 1e-3 * eps,
                "state {k}: numerical {err:?} vs Φ {predicted:?}"
            );
        }
    }

    /// A static, linear case: a constant scalar observed directly with white noise. The Kalman
    /// filter's variance after n updates is the closed form 1 / (1/P0 + n/R), and its estimate
    /// the precision-weighted mean.
    #[test]
    fn repeated_direct_updates_match_the_closed_form() {
        let mut p = Cov::identity() * 4.0;
        let mut h = SMatrix::<f64, 1, N>::zeros();
        h[(0, BG)] = 1.0;
        let r = SMatrix::<f64, 1, 1>::new(0.25);
        let mut x = 0.0;
        let zs = [0.9, 1.1, 1.05, 0.95, 1.2, 0.8, 1.0, 1.02];
        for z in zs {
            let y = SVector::<f64, 1>::new(z - x);
            let (_, gain) = innovation(&p, &h, &r, &y).unwrap();
            let dx = update(&mut p, &gain, &y);
            x += dx[BG];
        }
        let n = zs.len() as f64;
        let p_closed = 1.0 / (1.0 / 4.0 + n / 0.25);
        let x_closed = (zs.iter().sum::<f64>() / 0.25) * p_closed;
        assert!((p[(BG, BG)] - p_closed).abs() < 1e-12);
        assert!((x - x_closed).abs() < 1e-12);
        // The other states are untouched and P stays symmetric.
        assert_eq!(p[(ATT, ATT)], 4.0);
        assert_eq!(p, p.transpose());
    }
}

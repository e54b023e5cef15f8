//! The overlapping Allan variance at octave-spaced averaging times τ = m·τ0 (m = 1, 2, 4, …):
//! IEEE Std 952-1997 Annex C, in the overlapping form of NIST SP 1065 (Riley 2008, eq. 11),
//! as allantools' `oadev` computes it for frequency-type data.
//!
//! The samples y_i (a rate, or a specific force) are summed once into the "phase"
//! x_k = Σ_{i<k} (y_i − ȳ) (n + 1 values, x_0 = 0); a cluster mean of m samples is then a
//! difference of two phases, so each τ costs one pass over the data (O(n)) whatever m is:
//!
//! AVAR(mτ0) = Σ_{k=0}^{n−2m} (x_{k+2m} − 2x_{k+m} + x_k)² / (2 m² (n + 1 − 2m)).
//!
//! The mean is taken out first (the variance does not see it): the phase then grows like a
//! random walk, not like n·ȳ, and the second differences keep their digits (9.81 m/s² on z
//! summed over 1.8 M samples would leave ~1e-9 of each difference to rounding).

/// One point of an Allan curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanPoint {
    /// Averaging time, s.
    pub tau_s: f64,
    /// Cluster length, samples.
    pub m: usize,
    /// Allan variance, (SI unit)².
    pub avar: f64,
    /// Equivalent degrees of freedom of the estimate (see [`edf_white`]).
    pub edf: f64,
}

impl AllanPoint {
    /// Allan deviation, SI unit.
    pub fn adev(&self) -> f64 {
        self.avar.sqrt()
    }
}

/// Octave cluster lengths 1, 2, 4, … up to the largest that leaves at least `min_clusters`
/// non-overlapping clusters in `n` samples (m ≤ n / min_clusters) and, if given, at most
/// `max_m` samples.
pub fn octave_sizes(n: usize, min_clusters: usize, max_m: Option<usize>) -> Vec<usize> {
    let limit = (n / min_clusters.max(2)).min(max_m.unwrap_or(usize::MAX));
    std::iter::successors(Some(1usize), |m| m.checked_mul(2))
        .take_while(|&m| m <= limit)
        .collect()
}

/// The phase of `y` with its mean removed: n + 1 values, the first 0.
pub fn phase(y: &[f64]) -> Vec<f64> {
    let mean = y.iter().sum::<f64>() / y.len().max(1) as f64;
    let mut x = Vec::with_capacity(y.len() + 1);
    let mut acc = 0.0;
    x.push(acc);
    for v in y {
        acc += v - mean;
        x.push(acc);
    }
    x
}

/// Overlapping Allan variance of cluster length `m` from a phase of n + 1 values (in units of
/// the samples, not of time: the τ0 of the phase and of the cluster mean cancel). None when
/// the phase holds fewer than 2m + 1 values.
pub fn overlapping_avar(x: &[f64], m: usize) -> Option<f64> {
    if m == 0 || x.len() < 2 * m + 1 {
        return None;
    }
    let count = x.len() - 2 * m;
    let (a, b, c) = (&x[..count], &x[m..m + count], &x[2 * m..2 * m + count]);
    // Four running sums: the additions of one sum depend on each other, four do not, so the
    // loop runs at the speed of the loads.
    let mut acc = [0.0f64; 4];
    let (a4, b4, c4) = (a.chunks_exact(4), b.chunks_exact(4), c.chunks_exact(4));
    let tail: f64 = a4
        .remainder()
        .iter()
        .zip(b4.remainder())
        .zip(c4.remainder())
        .map(|((a, b), c)| (c - 2.0 * b + a).powi(2))
        .sum();
    for ((a, b), c) in a4.zip(b4).zip(c4) {
        for k in 0..4 {
            let d = c[k] - 2.0 * b[k] + a[k];
            acc[k] += d * d;
        }
    }
    let sum = acc.iter().sum::<f64>() + tail;
    Some(sum / (2.0 * (m * m) as f64 * count as f64))
}

/// Equivalent degrees of freedom of an overlapping Allan variance from `n` samples at cluster
/// length `m`, for white noise (Howe, Allan & Barnes 1981; NIST SP 1065 Table 5, white FM):
/// the estimate's relative variance is about 2/edf. White noise is the one every channel has
/// and dominates the short τ that carry most of the information; for the slower noises the
/// true edf at long τ is somewhat lower, so this slightly over-weights the longest τ.
pub fn edf_white(n: usize, m: usize) -> f64 {
    let np = (n + 1) as f64; // phase points
    let m = m as f64;
    let edf =
        (3.0 * (np - 1.0) / (2.0 * m) - 2.0 * (np - 2.0) / np) * 4.0 * m * m / (4.0 * m * m + 5.0);
    edf.max(1.0)
}

/// The Allan curve of one channel's samples `y` at the cluster lengths `sizes`, sampled every
/// `tau0_s` seconds. Sizes too long for the data are left out.
pub fn allan_curve(y: &[f64], tau0_s: f64, sizes: &[usize]) -> Vec<AllanPoint> {
    let x = phase(y);
    sizes
        .iter()
        .filter_map(|&m| {
            overlapping_avar(&x, m).map(|avar| AllanPoint {
                tau_s: m as f64 * tau0_s,
                m,
                avar,
                edf: edf_white(y.len(), m),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// The definition, written out: the variance of the difference of adjacent cluster means
    /// (overlapping), halved — without the phase.
    fn by_cluster_means(y: &[f64], m: usize) -> f64 {
        let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        let count = y.len() + 1 - 2 * m;
        (0..count)
            .map(|k| (mean(&y[k + m..k + 2 * m]) - mean(&y[k..k + m])).powi(2))
            .sum::<f64>()
            / (2.0 * count as f64)
    }

    #[test]
    fn the_phase_form_is_the_difference_of_cluster_means() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let y: Vec<f64> = (0..1003)
            .map(|i| {
                9.81 + 0.01 * i as f64
                    + <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)
            })
            .collect();
        let x = phase(&y);
        for m in [1, 2, 7, 64, 333, 501] {
            let a = overlapping_avar(&x, m).unwrap();
            let b = by_cluster_means(&y, m);
            assert!((a - b).abs() <= 1e-10 * b, "m {m}: {a} vs {b}");
        }
        assert_eq!(overlapping_avar(&x, 502), None);
    }

    #[test]
    fn white_noise_falls_as_one_over_tau() {
        // σ = 2 at τ0 = 0.01 s: AVAR(τ) = σ²τ0/τ.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        let y: Vec<f64> = (0..400_000)
            .map(|_| 2.0 * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng))
            .collect();
        let curve = allan_curve(&y, 0.01, &octave_sizes(y.len(), 8, None));
        assert_eq!(curve.len(), 16); // m = 1 … 32768 ≤ 400000/8
        for p in &curve {
            let expected = 4.0 * 0.01 / p.tau_s;
            // Three standard errors of the estimate (relative variance 2/edf).
            let tolerance = 3.0 * (2.0 / p.edf).sqrt();
            assert!(
                (p.avar / expected - 1.0).abs() < tolerance,
                "τ {} s: {} vs {expected} (±{tolerance})",
                p.tau_s,
                p.avar
            );
        }
    }

    #[test]
    fn octaves_stop_where_too_few_clusters_are_left() {
        assert_eq!(octave_sizes(100, 8, None), vec![1, 2, 4, 8]);
        assert_eq!(octave_sizes(100, 8, Some(3)), vec![1, 2]);
        assert!(octave_sizes(7, 8, None).is_empty());
        // Many samples: edf falls about as 3n/(2m).
        assert!((edf_white(1_000_000, 1000) / 1500.0 - 1.0).abs() < 0.01);
    }
}

//! `drift --identify`: the accelerometers' bias instability identified from the seed's Table 5
//! (§7: static position drift with gravity levelling, 8 m after 30 s and 40 m after 60 s, at
//! 150, 300 and 500 Hz alike).
//!
//! Why this one figure, and why from this table: no datasheet gives the ADXL210's in-run bias
//! stability, and Table 5 *is* a measurement of that part on that board. The error budget shows
//! that the levelled position is almost all the accelerometers' wander integrated twice
//! (levelling cancels their horizontal bias and the gyros' tilt), so Table 5 pins that figure
//! and hardly any other. Table 4 and the dynamic tests are left unfitted, as the validation; the
//! gyros keep their datasheet-derived figures.
//!
//! The fit, one parameter and all six cells jointly:
//! - **parameter**: σ, the accelerometer part's `bias_instability` (the stationary σ of its
//!   flicker wander), searched as ln σ. Its `rate_random_walk` follows σ: the board file derives
//!   it from σ by one rule (the walk meets the flicker floor at a fixed averaging time), so the
//!   fit keeps the ratio the file holds and the rule stays true — still one parameter.
//! - **objective**: J(σ) = Σ over the cells (3 rates × 30/60 s) of ln(median / seed's figure)²:
//!   logs, because the target is a factor (the report's fidelity is "within ×2"), and the 8 m
//!   and 40 m cells then weigh alike.
//! - **common random numbers**: every candidate runs the same seeds, and the simulator takes the
//!   same draws whatever σ is (the wander's draws are fixed by the part, and its realisation
//!   scales with σ), so J is a deterministic function of σ, free of seed-to-seed noise.
//! - **search**: golden section on ln σ over a fixed range (not taken from the board file, so
//!   the fit comes out the same whatever figure the file held before) to a 1 % bracket.
//! - **uncertainty**, two kinds, both from J at the fit and at σ·e^(±0.1):
//!   - *misfit*: the σ range where J rises by J_min/(n − 1), n cells: the 1σ interval of a
//!     one-parameter least-squares fit whose residual variance is estimated from its own misfit
//!     (the six cells disagree with any one σ — the seed's 30 s/60 s growth is steeper than the
//!     model's — and this says how sharply they still agree);
//!   - *seeds*: the 16th–84th percentile of the σ refitted on bootstrap resamples of the
//!     seeds (the same resample at every rate: a seed is one board unit), each refit the
//!     vertex of the parabola through the three points, censored at ±30 % in ln σ (beyond, the
//!     parabola would be extrapolated; such a refit counts at the reach on its side): how much
//!     the answer owes to which simulated units were drawn.

use super::experiment::{DriftSample, Experiment, over_seeds, stats};
use super::fit::{Parabola, golden_section, quantile};
use super::{RATES_HZ, TABLE5_M};
use crate::board::{ACCEL_CHANNELS, BoardDescription, Channel, PartKind};
use crate::nav::Mechanisation;
use anyhow::{Result, anyhow, bail};
use rand::{Rng, SeedableRng};
use std::sync::Arc;

/// Where the search looks, g: 0.1 mg to 100 mg, wider than any MEMS accelerometer's in-run
/// stability on either side.
pub const SEARCH_RANGE_G: (f64, f64) = (1e-4, 1e-1);

/// The search stops when the bracket on ln σ is narrower than this (1 %: well inside the fit's
/// uncertainty, in 16 evaluations over the range above).
pub const TOLERANCE_LN: f64 = 0.01;

/// Either side of the fit, in ln σ, for the parabola of the uncertainty (±10 %: wide enough
/// that the medians' kinks do not dominate the curvature, narrow enough to stay quadratic).
const CURVATURE_STEP_LN: f64 = 0.1;

/// A bootstrap refit further than this from the fit would extrapolate the parabola too far: it
/// is censored, counted at this distance on its side (its minimum lies beyond). The
/// percentiles stay right as long as they fall inside it.
const BOOTSTRAP_REACH_LN: f64 = 3.0 * CURVATURE_STEP_LN;

/// Bootstrap resamples of the seeds, from a fixed generator seed (the report is reproducible).
const BOOTSTRAP_RESAMPLES: usize = 1000;
const BOOTSTRAP_RNG_SEED: u64 = 2000;

/// What to fit: the seeds, rates and the seed's figures of the cells, the mechanisation, and
/// where and how finely to search.
#[derive(Debug, Clone)]
pub struct Plan {
    pub seeds: Vec<u64>,
    pub rates_hz: Vec<f64>,
    /// The seed's figure at each read-out (30 s, 60 s), m, the same at every rate (Table 5).
    pub figures_m: [f64; 2],
    pub mechanisation: Mechanisation,
    /// In the part's unit (g).
    pub range: (f64, f64),
    pub tolerance_ln: f64,
}

impl Plan {
    /// Table 5's six cells over these seeds.
    pub fn table5(seeds: Vec<u64>, mechanisation: Mechanisation) -> Self {
        Self {
            seeds,
            rates_hz: RATES_HZ.to_vec(),
            figures_m: TABLE5_M,
            mechanisation,
            range: SEARCH_RANGE_G,
            tolerance_ln: TOLERANCE_LN,
        }
    }

    /// The cells, in the order of the medians: rate by rate, 30 s then 60 s.
    pub fn cells(&self) -> Vec<(f64, usize, f64)> {
        self.rates_hz
            .iter()
            .flat_map(|&rate| (0..2).map(move |k| (rate, k)))
            .map(|(rate, k)| (rate, k, self.figures_m[k]))
            .collect()
    }
}

/// The outcome of the fit. σ and the walk in SI (m/s², m/s²/√s).
#[derive(Debug, Clone)]
pub struct Identification {
    pub part: String,
    pub sigma_before_si: f64,
    pub objective_before: f64,
    pub sigma_si: f64,
    pub rate_random_walk_si: f64,
    pub objective: f64,
    pub evaluations: usize,
    /// The cells' medians at the fit, m, in the order of [`Plan::cells`].
    pub medians_m: Vec<f64>,
    /// Where J rises by J_min/(n − 1) (misfit interval); none if J is not a parabola there.
    pub misfit_range_si: Option<(f64, f64)>,
    /// 16th–84th percentile of the bootstrap refits, and how many were censored at the reach.
    pub bootstrap_range_si: Option<(f64, f64)>,
    pub bootstrap_censored: usize,
}

/// The part on the three accelerometer channels: the one whose figure is identified.
pub fn accelerometer_part(board: &BoardDescription) -> Result<String> {
    let name = &board.spec.channel(Channel::Ax).part;
    if let Some(ch) = ACCEL_CHANNELS
        .iter()
        .find(|&&c| board.spec.channel(c).part != *name)
    {
        bail!(
            "the accelerometer channels use different parts (ax: {name}, {}: {}); one figure \
             cannot be identified for them",
            ch.name(),
            board.spec.channel(*ch).part
        );
    }
    if board.part_errors(Channel::Ax).kind != PartKind::Accelerometer {
        bail!("part {name} on the ax channel is not an accelerometer");
    }
    Ok(name.clone())
}

/// A copy of the board whose part `part` has bias instability `sigma_si`, its rate random walk
/// scaled with it (the file's walk-to-σ rule kept; a part without a wander keeps its walk).
pub fn with_bias_instability(
    board: &BoardDescription,
    part: &str,
    sigma_si: f64,
) -> Result<BoardDescription> {
    let mut out = board.clone();
    let p = out
        .parts
        .get_mut(part)
        .ok_or_else(|| anyhow!("the board has no part {part}"))?;
    if p.bias_instability_si > 0.0 {
        p.rate_random_walk_si_per_sqrt_s *= sigma_si / p.bias_instability_si;
    }
    p.bias_instability_si = sigma_si;
    Ok(out)
}

/// The levelled still runs behind the cells: per rate, one sample per seed.
fn levelled_runs(board: BoardDescription, plan: &Plan) -> Result<Vec<Vec<DriftSample>>> {
    let board = Arc::new(board);
    plan.rates_hz
        .iter()
        .map(|&rate| {
            let experiment = Experiment::on(board.clone(), "still", rate, true)
                .with_mechanisation(plan.mechanisation);
            over_seeds(&plan.seeds, &experiment)
        })
        .collect()
}

/// The cells' medians over the seeds picked by index (all, or a bootstrap resample), m.
fn cell_medians(runs: &[Vec<DriftSample>], pick: &[usize]) -> Vec<f64> {
    runs.iter()
        .flat_map(|per_seed| {
            (0..2).map(move |k| stats(pick.iter().map(|&i| per_seed[i].position_m[k]).collect()).0)
        })
        .collect()
}

/// The objective: Σ ln(median / figure)² over the cells (infinite where a median is zero).
pub fn log_misfit(medians_m: &[f64], plan: &Plan) -> f64 {
    medians_m
        .iter()
        .zip(plan.cells())
        .map(|(m, (_, _, figure))| (m / figure).ln().powi(2))
        .sum()
}

/// Fit the accelerometers' bias instability of `board` to the plan's cells. `progress` hears
/// every evaluation (σ in SI, J) as it comes.
pub fn identify(
    board: &BoardDescription,
    plan: &Plan,
    mut progress: impl FnMut(f64, f64) -> Result<()>,
) -> Result<Identification> {
    let part = accelerometer_part(board)?;
    if plan.seeds.is_empty() || plan.rates_hz.is_empty() {
        bail!("the fit needs at least one seed and one rate");
    }
    let si = PartKind::Accelerometer.si_per_unit();
    let all: Vec<usize> = (0..plan.seeds.len()).collect();
    // Every evaluation's runs, kept for the uncertainty (ln σ, runs).
    let mut evaluated: Vec<(f64, Vec<Vec<DriftSample>>)> = Vec::new();
    let mut objective_at = |x: f64| -> Result<f64> {
        let runs = levelled_runs(with_bias_instability(board, &part, x.exp())?, plan)?;
        let j = log_misfit(&cell_medians(&runs, &all), plan);
        progress(x.exp(), j)?;
        evaluated.push((x, runs));
        Ok(j)
    };
    let sigma_before_si = board.parts[&part].bias_instability_si;
    let objective_before = if sigma_before_si > 0.0 {
        objective_at(sigma_before_si.ln())?
    } else {
        f64::INFINITY
    };
    let range_ln = ((plan.range.0 * si).ln(), (plan.range.1 * si).ln());
    let best = golden_section(&mut objective_at, range_ln, plan.tolerance_ln)?;
    let h = CURVATURE_STEP_LN;
    objective_at(best.x - h)?;
    objective_at(best.x + h)?;
    let runs_at = |x: f64| {
        evaluated
            .iter()
            .rev()
            .find(|(at, _)| *at == x)
            .map(|(_, runs)| runs)
            .ok_or_else(|| anyhow!("no runs kept at ln σ = {x}"))
    };
    let around = [runs_at(best.x - h)?, runs_at(best.x)?, runs_at(best.x + h)?];
    // J over these seeds at the three points: (J(−h), J(0), J(+h)).
    let objectives = |pick: &[usize]| {
        let j: Vec<f64> = around
            .iter()
            .map(|runs| log_misfit(&cell_medians(runs, pick), plan))
            .collect();
        (j[0], j[1], j[2])
    };

    let cells = plan.cells().len();
    let (j_minus, j_mid, j_plus) = objectives(&all);
    let misfit_range_si = Parabola::through(h, j_minus, j_mid, j_plus)
        .filter(|_| cells > 1)
        .map(|p| {
            let w = p.half_width(best.value / (cells - 1) as f64);
            (
                (best.x + p.vertex_x - w).exp(),
                (best.x + p.vertex_x + w).exp(),
            )
        });

    // The refit of one resample, as an offset in ln σ from the fit: the parabola's vertex, or —
    // beyond the reach, or where the three points bend the wrong way — the reach on the side
    // where J is lower. None only where nothing tells the side.
    let reach = BOOTSTRAP_REACH_LN;
    let refit = |pick: &[usize]| {
        let (jm, j0, jp) = objectives(pick);
        match Parabola::through(h, jm, j0, jp) {
            Some(p) => Some(p.vertex_x.clamp(-reach, reach)),
            None if jp < jm => Some(reach),
            None if jm < jp => Some(-reach),
            None => None,
        }
    };
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(BOOTSTRAP_RNG_SEED);
    let mut refits = Vec::with_capacity(BOOTSTRAP_RESAMPLES);
    for _ in 0..BOOTSTRAP_RESAMPLES {
        let pick: Vec<usize> = (0..all.len())
            .map(|_| rng.random_range(0..all.len()))
            .collect();
        refits.extend(refit(&pick));
    }
    let bootstrap_censored =
        refits.iter().filter(|d| d.abs() >= reach).count() + (BOOTSTRAP_RESAMPLES - refits.len());
    refits.sort_by(f64::total_cmp);
    let bootstrap_range_si = quantile(&refits, 0.16)
        .zip(quantile(&refits, 0.84))
        .map(|(lo, hi)| ((best.x + lo).exp(), (best.x + hi).exp()));

    let sigma_si = best.x.exp();
    let fitted = with_bias_instability(board, &part, sigma_si)?;
    Ok(Identification {
        rate_random_walk_si: fitted.parts[&part].rate_random_walk_si_per_sqrt_s,
        medians_m: cell_medians(around[1], &all),
        part,
        sigma_before_si,
        objective_before,
        sigma_si,
        objective: best.value,
        evaluations: best.evaluations,
        misfit_range_si,
        bootstrap_range_si,
        bootstrap_censored,
    })
}

/// `drift --identify`: the fit on Table 5 over these seeds, printed with each cell's ratio,
/// the uncertainty and the lines for the board file.
pub fn run(board: &BoardDescription, seeds: Vec<u64>, mechanisation: Mechanisation) -> Result<()> {
    let plan = Plan::table5(seeds, mechanisation);
    let mg = 1e3 / PartKind::Accelerometer.si_per_unit();
    outln!(
        "Identifying the accelerometers' bias instability from the seed's Table 5 (levelled \
         position, 150/300/500 Hz × 30/60 s: 8 m, 40 m), {} seeds, the same for every candidate",
        plan.seeds.len()
    )?;
    outln!(
        "J(σ) = Σ over the six cells of ln(median / seed's figure)²; golden section on ln σ over \
         [{}, {}] mg to {:.0} %; rate_random_walk follows σ (the board file's ratio); the gyros \
         keep theirs",
        SEARCH_RANGE_G.0 * 1e3,
        SEARCH_RANGE_G.1 * 1e3,
        TOLERANCE_LN * 100.0
    )?;
    let fit = identify(board, &plan, |sigma_si, j| {
        outln!("  σ {:8.3} mg → J {j:.4}", sigma_si * mg).map_err(Into::into)
    })?;
    let g = |si: f64| si / PartKind::Accelerometer.si_per_unit();
    outln!(
        "\n{}: bias_instability {:.3} mg (J {:.4}) → {:.3} mg (J {:.4}), {} evaluations in the search",
        fit.part,
        fit.sigma_before_si * mg,
        fit.objective_before,
        fit.sigma_si * mg,
        fit.objective,
        fit.evaluations
    )?;
    for ((rate, k, figure), m) in plan.cells().into_iter().zip(&fit.medians_m) {
        outln!(
            "  {rate:3} Hz, {:2} s: {m:6.2} m (seed {figure} m, ×{:.2})",
            super::READ_OUT_S[k],
            m / figure
        )?;
    }
    let range = |r: Option<(f64, f64)>| {
        r.map_or("none (J not a parabola there)".to_string(), |(lo, hi)| {
            format!("{:.2}–{:.2} mg", lo * mg, hi * mg)
        })
    };
    outln!(
        "Uncertainty (1σ): misfit {} (where J rises by J_min/{}); seeds {} (16–84 % of {} \
         bootstrap refits over the seeds, {} of them censored at ±{:.0} % in ln σ)",
        range(fit.misfit_range_si),
        plan.cells().len() - 1,
        range(fit.bootstrap_range_si),
        BOOTSTRAP_RESAMPLES,
        fit.bootstrap_censored,
        BOOTSTRAP_REACH_LN * 100.0
    )?;
    outln!(
        "Board file, [part.{}]: bias_instability = {:.2e}  # g; rate_random_walk = {:.2e}  # g/√s",
        fit.part,
        g(fit.sigma_si),
        g(fit.rate_random_walk_si)
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_accelerometers_figure_changes_and_the_walk_follows_it() {
        let seed = BoardDescription::seed();
        let part = accelerometer_part(&seed).unwrap();
        assert_eq!(part, "ADXL210");
        let before = &seed.parts[&part];
        let doubled =
            with_bias_instability(&seed, &part, 2.0 * before.bias_instability_si).unwrap();
        let after = &doubled.parts[&part];
        assert_eq!(after.bias_instability_si, 2.0 * before.bias_instability_si);
        assert!(
            (after.rate_random_walk_si_per_sqrt_s / before.rate_random_walk_si_per_sqrt_s - 2.0)
                .abs()
                < 1e-12
        );
        for name in ["ENC03", "ENV05", "AD780"] {
            assert_eq!(doubled.parts[name], seed.parts[name], "{name}");
        }
        assert!(with_bias_instability(&seed, "ADXL999", 1.0).is_err());
    }

    #[test]
    fn the_fit_recovers_the_figure_that_made_its_cells() {
        // Cells made by the simulator itself at a known σ (3 seeds, 150 Hz): with common random
        // numbers J is exactly 0 there, so the search must land on it, starting from a board
        // whose figure is far off (2 mg) and knowing nothing of it.
        let seed_board = BoardDescription::seed();
        let part = accelerometer_part(&seed_board).unwrap();
        let g = PartKind::Accelerometer.si_per_unit();
        let start_board = with_bias_instability(&seed_board, &part, 2.0e-3 * g).unwrap();
        let truth_si = 5.0e-3 * g;
        let mut plan = Plan::table5(vec![1, 2, 3], Mechanisation::Quaternion);
        plan.rates_hz = vec![150.0];
        plan.range = (1e-3, 3e-2);
        plan.tolerance_ln = 0.02;
        let truth_board = with_bias_instability(&seed_board, &part, truth_si).unwrap();
        let made = cell_medians(&levelled_runs(truth_board, &plan).unwrap(), &[0, 1, 2]);
        plan.figures_m = [made[0], made[1]];
        let mut heard = 0;
        let fit = identify(&start_board, &plan, |_, _| {
            heard += 1;
            Ok(())
        })
        .unwrap();
        assert!(
            (fit.sigma_si / truth_si).ln().abs() < 0.03,
            "fitted {:.3} mg, made at 5 mg",
            fit.sigma_si / g * 1e3
        );
        assert!(fit.objective < 1e-3, "{fit:?}");
        // The starting board's figure was far off: J there is not small.
        assert!(fit.objective_before > 0.1, "{fit:?}");
        // Before, the search, and the two points of the parabola.
        assert_eq!(heard, fit.evaluations + 3);
        assert_eq!(fit.medians_m.len(), 2);
        let walk_ratio = fit.rate_random_walk_si / fit.sigma_si;
        let file = &seed_board.parts[&part];
        let file_ratio = file.rate_random_walk_si_per_sqrt_s / file.bias_instability_si;
        assert!((walk_ratio / file_ratio - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_objective_is_zero_on_the_figures_and_counts_factors_alike() {
        let plan = Plan::table5(vec![1], Mechanisation::Quaternion);
        assert_eq!(plan.cells().len(), 6);
        let on = [8.0, 40.0, 8.0, 40.0, 8.0, 40.0];
        assert_eq!(log_misfit(&on, &plan), 0.0);
        // Half of one cell and twice another weigh the same: 2·ln²2.
        let off = [4.0, 80.0, 8.0, 40.0, 8.0, 40.0];
        assert!((log_misfit(&off, &plan) - 2.0 * 2f64.ln().powi(2)).abs() < 1e-12);
        assert!(log_misfit(&[0.0, 40.0, 8.0, 40.0, 8.0, 40.0], &plan).is_infinite());
    }
}

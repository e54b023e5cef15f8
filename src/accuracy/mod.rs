//! `accuracy`: what the error-state filter reaches on the simulated seed board, over seeds,
//! beside the seed's levelling on the same runs and the seed's own figures (SEED.md §7.1.5–7.1.7,
//! Tables 4 and 5). Every run is the simulator through the navigator in memory (no Rerun),
//! with the program's fixed settings: `FilterSettings::from_board` on the board description.
//!
//! Read-outs:
//! - `still` (the static test): position, tilt and heading drift 60 s after Initialize; the
//!   gyro bias estimate against the true one 30 s after (the true bias left after the Null:
//!   the simulator's bias now minus its mean over the Null window);
//! - `circle70`, `swing70` (the dynamic test at 70°): tilt RMS from Initialize to the end;
//! - consistency: the normalised estimation error squared of the attitude, e = log(q_true ·
//!   q̂⁻¹) (world frame), NEES = eᵀ P_att⁻¹ e, averaged over the seeds at fixed times; with N
//!   seeds a consistent filter's mean lies inside χ²₃ₙ(2.5 %, 97.5 %)/N (Bar-Shalom, Li,
//!   Kirubarajan, *Estimation with Applications to Tracking and Navigation*, §5.4.2).

pub mod drive;
pub mod floor;
pub mod walk;

use crate::board::{ACCEL_CHANNELS, BoardDescription, GYRO_CHANNELS};
use crate::consts::STANDARD_GRAVITY_M_S2;
use crate::nav::filter::FilterSettings;
use crate::nav::filter::eskf::ATT;
use crate::nav::{Fed, ModeId, NavSettings, Navigator};
use crate::sample::{Command, SourceItem};
use crate::source::Source;
use crate::source::sim::errors::ErrorSwitches;
use crate::source::sim::scenario::Scenario;
use crate::source::sim::{DEFAULT_POWERED_BEFORE_S, SimBoard, SimConfig};
use anyhow::{Result, anyhow};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// Sample rate of every run, Hz: the seed's middle rate.
pub const RATE_HZ: f64 = 300.0;
/// Times after Initialize at which the consistency (NEES) is read, s.
pub const NEES_AT_S: [f64; 4] = [5.0, 15.0, 30.0, 60.0];

/// What one run gives, per mode where both apply.
#[derive(Debug, Clone, Default)]
pub struct RunResult {
    /// [levelling, filter] at 60 s after Initialize.
    pub position_m: [f64; 2],
    pub tilt_deg: [f64; 2],
    /// The tilt the accelerometers' bias wander since the Null makes when read as the vertical
    /// (the true horizontal bias change over g) at 60 s, deg: what an estimator that levels on
    /// the accelerometers alone shows. The filter holds the tilt it started with by its
    /// zero-rate-corrected gyros and does not follow it.
    pub tilt_bias_wander_deg: f64,
    /// Change of the heading error from Initialize to 60 s after, deg.
    pub heading_drift_deg: [f64; 2],
    /// RMS tilt from Initialize to the end, deg.
    pub tilt_rms_deg: [f64; 2],
    /// Per axis at 30 s: |b̂ − b| / σ of the filter's gyro bias.
    pub gyro_bias_sigmas: [f64; 3],
    /// Attitude NEES at `NEES_AT_S`: all three axes, and the tilt alone (east, north).
    pub nees: [f64; 4],
    pub nees_tilt: [f64; 4],
}

/// Initialize's time, and at the first record after it the true position and both modes'
/// heading errors.
type InitState = (f64, Option<(Vector3<f64>, [f64; 2])>);

/// The navigator (levelling and filter, with `filter`'s settings) and the simulated board of
/// one run: the scenario at [`RATE_HZ`] over its whole length, with every sensor error.
pub fn simulated(
    board: &Arc<BoardDescription>,
    scenario: Scenario,
    seed: u64,
    filter: FilterSettings,
) -> (Navigator, SimBoard) {
    let duration_s = scenario.duration_s();
    simulated_at(board, scenario, seed, filter, RATE_HZ, duration_s)
}

/// The same at any rate and length (the soak's day at 500 Hz).
pub fn simulated_at(
    board: &Arc<BoardDescription>,
    scenario: Scenario,
    seed: u64,
    filter: FilterSettings,
    rate_hz: f64,
    duration_s: f64,
) -> (Navigator, SimBoard) {
    let source = SimBoard::new(
        (**board).clone(),
        SimConfig {
            scenario,
            rate_hz,
            duration_s,
            seed,
            powered_before_s: DEFAULT_POWERED_BEFORE_S,
            errors: ErrorSwitches::default(),
            feedback: true,
        },
    );
    // The filter knows where the simulator is, as `run` tells it (the Earth's rotation).
    let filter = FilterSettings {
        earth: filter.earth.or_site(source.site()),
        ..filter
    };
    let settings = NavSettings {
        filter: Some(filter),
        cockpit: ModeId::Filter,
        ..NavSettings::default()
    };
    let nav = Navigator::new(board.spec.clone(), settings);
    (nav, source)
}

/// One scenario over one seed, both modes.
pub fn run(board: &Arc<BoardDescription>, scenario: &str, seed: u64) -> Result<RunResult> {
    let scenario = Scenario::builtin(scenario).ok_or_else(|| anyhow!("no scenario {scenario}"))?;
    let (mut nav, mut source) = simulated(board, scenario, seed, FilterSettings::from_board(board));
    let mut events = Vec::new();
    // NaN until read: a scenario too short for a read-out (or without the true biases) shows
    // as missing, never as a zero that would "meet" a target.
    let mut out = RunResult {
        position_m: [f64::NAN; 2],
        tilt_deg: [f64::NAN; 2],
        tilt_bias_wander_deg: f64::NAN,
        heading_drift_deg: [f64::NAN; 2],
        tilt_rms_deg: [f64::NAN; 2],
        gyro_bias_sigmas: [f64::NAN; 3],
        nees: [f64::NAN; 4],
        nees_tilt: [f64::NAN; 4],
    };
    // The Null window's true gyro bias (sum, count), and the state at Initialize.
    let mut null_bias = (Vector3::zeros(), 0u64, false);
    let mut null_accel_bias = Vector3::zeros();
    let mut init: Option<InitState> = None;
    let mut tilt2 = [0.0; 2];
    let mut tilt_n = 0u64;
    let (mut read_60, mut read_30) = (false, false);
    let mut nees_next = 0;
    while let Some(item) = source.next_item()? {
        match item {
            SourceItem::Gps(_) | SourceItem::Note { .. } => {
                nav.feed(&item, &mut events);
                events.clear();
            }
            SourceItem::Command { t_s, command } => {
                nav.feed(&item, &mut events);
                events.clear();
                match command {
                    Command::NullStart => {
                        null_bias = (Vector3::zeros(), 0, true);
                        null_accel_bias = Vector3::zeros();
                    }
                    Command::NullStop => null_bias.2 = false,
                    Command::Initialize => init = Some((t_s, None)),
                    _ => {}
                }
            }
            SourceItem::Sample { reading, truth } => {
                // A copy of the state: the navigator's filter is read below.
                let Fed::State(&state) = nav.feed(&item, &mut events) else {
                    continue;
                };
                events.clear();
                let Some(truth) = truth else { continue };
                if null_bias.2
                    && let Some(b) = truth.sensor_bias
                {
                    null_bias.0 += b.gyro_rad_s;
                    null_accel_bias += b.accel_m_s2;
                    null_bias.1 += 1;
                }
                let Some((t0, at_init)) = init.as_mut() else {
                    continue;
                };
                let (Some(lev), Some(filt)) = (
                    state.solution(ModeId::Levelling),
                    state.solution(ModeId::Filter),
                ) else {
                    continue;
                };
                let sols = [lev, filt];
                let heading_err =
                    sols.map(|s| s.heading_error_rad(&truth.world_from_body).to_degrees());
                let (origin, heading0) =
                    *at_init.get_or_insert((truth.position_world_m, heading_err));
                let dt = reading.t_s() - *t0;
                let tilt = sols.map(|s| s.tilt_error_rad(&truth.world_from_body).to_degrees());
                for k in 0..2 {
                    tilt2[k] += tilt[k] * tilt[k];
                }
                tilt_n += 1;
                if !read_60 && dt >= 60.0 {
                    read_60 = true;
                    if let Some(b) = truth.sensor_bias {
                        let residual = b.accel_m_s2 - null_accel_bias / null_bias.1.max(1) as f64;
                        // Along the true horizontal: the bias resolved in the world frame.
                        let h = (truth.world_from_body * residual).xy().norm();
                        out.tilt_bias_wander_deg = (h / STANDARD_GRAVITY_M_S2).atan().to_degrees();
                    }
                    for k in 0..2 {
                        out.position_m[k] =
                            (sols[k].position_world_m - (truth.position_world_m - origin)).norm();
                        out.tilt_deg[k] = tilt[k];
                        out.heading_drift_deg[k] =
                            crate::attitude::wrap_pi((heading_err[k] - heading0[k]).to_radians())
                                .to_degrees()
                                .abs();
                    }
                }
                let filter = nav.filter().expect("the filter runs");
                if !read_30 && dt >= 30.0 {
                    read_30 = true;
                    if let (Some(b), Some(sigma)) = (truth.sensor_bias, filt.sigma) {
                        let residual = b.gyro_rad_s - null_bias.0 / null_bias.1.max(1) as f64;
                        let err = filt.gyro_bias_body_rad_s - residual;
                        for k in 0..3 {
                            out.gyro_bias_sigmas[k] = err[k].abs() / sigma.gyro_bias_body_rad_s[k];
                        }
                    }
                }
                if nees_next < NEES_AT_S.len() && dt >= NEES_AT_S[nees_next] {
                    let e = (truth.world_from_body * filt.world_from_body.inverse()).scaled_axis();
                    let p: Matrix3<f64> = filter
                        .covariance()
                        .fixed_view::<3, 3>(ATT, ATT)
                        .into_owned();
                    out.nees[nees_next] = p
                        .try_inverse()
                        .map_or(f64::NAN, |pi| (e.transpose() * pi * e)[(0, 0)]);
                    let (e2, p2) = (e.xy(), p.fixed_view::<2, 2>(0, 0).into_owned());
                    out.nees_tilt[nees_next] = p2
                        .try_inverse()
                        .map_or(f64::NAN, |pi| (e2.transpose() * pi * e2)[(0, 0)]);
                    nees_next += 1;
                }
            }
        }
    }
    out.tilt_rms_deg = tilt2.map(|t2| (t2 / tilt_n.max(1) as f64).sqrt());
    Ok(out)
}

/// The dynamic tests of the attitude report and the seed's figure for each.
const DYNAMIC: [(&str, &str); 2] = [("circle70", "3× static"), ("swing70", "—")];

/// The dynamic tests on each unit after calibrating it as a user would (`calibrate accel` on
/// its `multipos` run, `calibrate gyro` on its `turntable` run): the navigation then reads the
/// fitted tables from the board file. Per seed, the runs in the order of [`DYNAMIC`].
fn dynamic_fitted(base: &crate::app::Board, seeds: &[u64]) -> Result<Vec<[RunResult; 2]>> {
    crate::drift::in_parallel(seeds, |s| {
        let unit = fitted_unit(base, s)?;
        Ok([run(&unit, DYNAMIC[0].0, s)?, run(&unit, DYNAMIC[1].0, s)?])
    })
}

/// Unit `seed` of the board with the tables its own `multipos` and `turntable` runs fit.
fn fitted_unit(base: &crate::app::Board, seed: u64) -> Result<Arc<BoardDescription>> {
    Ok(Arc::new(
        crate::calibrate::check::calibrate_motion(base, seed)?
            .board
            .description,
    ))
}

/// A scenario over every seed, on all cores.
pub fn over_seeds(
    board: &Arc<BoardDescription>,
    scenario: &str,
    seeds: &[u64],
) -> Result<Vec<RunResult>> {
    crate::drift::in_parallel(seeds, |s| run(board, scenario, s))
}

/// χ² quantile by the Wilson–Hilferty approximation (good to 1 % from 10 degrees of freedom).
pub fn chi2_quantile(dof: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * dof);
    dof * (1.0 - a + z * a.sqrt()).powi(3)
}

/// 95 % bounds of the mean NEES of `n` runs of a `dim`-dimensional error.
pub fn nees_bounds(n: usize, dim: usize) -> (f64, f64) {
    let dof = (n * dim) as f64;
    (
        chi2_quantile(dof, -1.959_964) / n as f64,
        chi2_quantile(dof, 1.959_964) / n as f64,
    )
}

/// The 95 % range of a count of successes in `n` independent trials of probability `p`: the
/// binomial's 2.5 % and 97.5 % quantiles (the smallest k whose cumulative probability reaches
/// each), from its exact distribution in logs (no underflow for thousands of trials).
pub fn binomial_range_95(n: usize, p: f64) -> (usize, usize) {
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    let mut ln_choose = 0.0; // ln C(n, k), built up k by k
    let mut cdf = 0.0;
    let mut lo = None;
    for k in 0..=n {
        if k > 0 {
            ln_choose += ((n - k + 1) as f64).ln() - (k as f64).ln();
        }
        cdf += (ln_choose + k as f64 * lp + (n - k) as f64 * lq).exp();
        if lo.is_none() && cdf >= 0.025 {
            lo = Some(k);
        }
        if cdf >= 0.975 - 1e-12 {
            return (lo.unwrap_or(k), k);
        }
    }
    (lo.unwrap_or(n), n)
}

/// The median (the mean of the middle two for an even count; NaN when empty).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::max)
}

fn verdict(ok: bool) -> &'static str {
    // A NaN median (a read-out that never happened) compares false: it misses.
    if ok { "meets" } else { "MISSES" }
}

/// [`verdict`], unless the target lies below what no estimator reaches (see [`floor`]).
fn verdict_above_floor(ok: bool, target: f64, floor: f64) -> &'static str {
    if target < floor {
        "out of reach: below the floor"
    } else {
        verdict(ok)
    }
}

/// The `accuracy` command.
pub fn report(
    seeds: u64,
    board: Option<&std::path::Path>,
    part: crate::cli::AccuracyPart,
) -> Result<()> {
    use crate::cli::AccuracyPart;
    let base = crate::app::board(board)?;
    let board = Arc::new(base.description.clone());
    board.spec.calibration.refuse_for_many_units("accuracy")?;
    let seeds: Vec<u64> = (1..=seeds).collect();
    let n = seeds.len();
    outln!(
        "Filter accuracy on the simulated board ({}), {n} seeds, {RATE_HZ} Hz; median [worst] over the seeds",
        board.name
    )?;
    outln!("beside the seed's levelling on the same runs and the figures the seed measured\n")?;
    if matches!(part, AccuracyPart::All | AccuracyPart::Attitude) {
        attitude_report(&base, &board, &seeds)?;
    }
    if matches!(part, AccuracyPart::All | AccuracyPart::Gps) {
        gps_report(&base, &board, &seeds)?;
    }
    if matches!(part, AccuracyPart::All | AccuracyPart::Walk) {
        walk_report(&seeds)?;
    }
    Ok(())
}

/// Final error of a foot-mounted loop the filter must stay within, % of the distance walked.
const WALK_TARGET_PERCENT: f64 = 0.3;

/// The foot-mounted part (see [`walk`]), on the walk's own board, as the datasheet gives it
/// and calibrated.
fn walk_report(seeds: &[u64]) -> Result<()> {
    let board = walk::board()?;
    let calibrated = Arc::new(walk::calibrated(&board));
    let n = seeds.len();
    outln!(
        "\nfoot-mounted walk ({}) on {}, final horizontal error / distance walked, 95th percentile [worst] over the seeds",
        walk::SCENARIO,
        board.name
    )?;
    let with = walk::over_seeds(&board, seeds, true)?;
    let without = walk::over_seeds(&board, seeds, false)?;
    let with_cal = walk::over_seeds(&calibrated, seeds, true)?;
    let with_fitted = walk::over_seeds_fitted(seeds, true)?;
    let distance_m = median(with.iter().map(|r| r.distance_m).collect());
    let percent = |runs: &[walk::WalkResult], k: usize| -> Vec<f64> {
        runs.iter()
            .map(|r| 100.0 * r.final_error_m[k] / r.distance_m)
            .collect()
    };
    let line = |name: &str, v: Vec<f64>, judged: bool| {
        let p95 = drive::percentile(v.clone(), 95.0);
        let verdict = if judged {
            format!(
                " (≤ {WALK_TARGET_PERCENT} %: {})",
                verdict(p95 <= WALK_TARGET_PERCENT)
            )
        } else {
            String::new()
        };
        outln!(
            "  {name:<52} {p95:>6.3} % [{:>6.3}] ({:.2} m){verdict}",
            max(&v),
            p95 * distance_m / 100.0
        )
    };
    line(
        "filter, zero velocity at every stance",
        percent(&with, 1),
        true,
    )?;
    line(
        &format!(
            "  calibrated: ±{} % sensitivity, ±{}° cross-axis",
            walk::CALIBRATED_SENSITIVITY * 100.0,
            walk::CALIBRATED_MISALIGNMENT_RAD.to_degrees()
        ),
        percent(&with_cal, 1),
        true,
    )?;
    line(
        "  each unit calibrated by `calibrate accel` + `gyro`",
        percent(&with_fitted, 1),
        true,
    )?;
    line(
        "filter without --stance (the rest detector only)",
        percent(&without, 1),
        false,
    )?;
    line("levelling", percent(&with, 0), false)?;
    outln!("  distance walked {distance_m:.1} m")?;
    let (lo, hi) = nees_bounds(n, 3);
    let mean =
        |runs: &[walk::WalkResult]| runs.iter().map(|r| r.nees_position).sum::<f64>() / n as f64;
    outln!(
        "  final position NEES, mean over the seeds (95 % bounds {lo:.2}–{hi:.2}): {}, calibrated {}, fitted {}",
        nees_cell(0.0, mean(&with), (lo, hi)).trim_start_matches("0 s "),
        nees_cell(0.0, mean(&with_cal), (lo, hi)).trim_start_matches("0 s "),
        nees_cell(0.0, mean(&with_fitted), (lo, hi)).trim_start_matches("0 s ")
    )?;
    Ok(())
}

/// The drive on each unit after calibrating it as a user would (as [`dynamic_fitted`]).
fn drive_fitted(base: &crate::app::Board, seeds: &[u64]) -> Result<Vec<drive::DriveResult>> {
    crate::drift::in_parallel(seeds, |s| {
        drive::run(&fitted_unit(base, s)?, s, false, false)
    })
}

/// The GPS/INS part: the car drive (see [`drive`]).
fn gps_report(
    base: &crate::app::Board,
    board: &Arc<BoardDescription>,
    seeds: &[u64],
) -> Result<()> {
    let n = seeds.len();
    outln!(
        "\ncar drive (drive), {} Hz GPS with {} m white noise, from {} s after Initialize   filter              levelling              target",
        drive::GPS_RATE_HZ,
        drive::GPS_NOISE_M,
        drive::SETTLE_S
    )?;
    let runs = drive::over_seeds(board, seeds, false, false)?;
    // A car is what the non-holonomic constraint is for: the same runs with it (`--nhc on`),
    // where the body's zero sideways velocity ties the heading to the GPS velocity's course
    // on the straights too, not only in the turns.
    let with_nhc = drive::over_seeds(board, seeds, false, true)?;
    type Readout = fn(&drive::DriveResult) -> [f64; 2];
    // The tilt's floor on this drive (see `floor`): what the bias wander and the gyros' noise
    // leave to an estimator that knew the velocity exactly, and the gyros' bias wherever the
    // car does not turn — the non-holonomic constraint, a velocity aid, cannot go below it.
    // The same estimators give the outage its floors: what the drive before it leaves unknown
    // of the tilt and the accelerometers' terms, and their wander in it (p95 of the
    // horizontal error at each read-out).
    let (tilt_floor_deg, tilt_matched_deg, outage_exact_m, outage_matched_m) = {
        let scenario =
            Scenario::builtin("drive").ok_or_else(|| anyhow!("no built-in scenario drive"))?;
        let filter = FilterSettings::from_board(board);
        let gyros = GYRO_CHANNELS.map(|c| *board.part_errors(c));
        let accels = ACCEL_CHANNELS.map(|c| *board.part_errors(c));
        let heading = filter.declared_heading_sigma_rad.unwrap_or(0.0);
        let from_s = drive::initialize_s(&scenario) + drive::SETTLE_S;
        let own = floor::TiltAids::gps(
            crate::nav::gps::VELOCITY_SIGMA_M_S,
            drive::GPS_NOISE_M,
            1.0 / drive::GPS_RATE_HZ,
            filter.noise.bias_figures().gyro_rad_s_rt_hz,
            (filter.zero_velocity_sigma_m_s, 1.0 / filter.epoch_hz),
        );
        let along = |aids, outage| {
            floor::Floor::along(&scenario, &gyros, &accels, aids, heading, from_s, outage)
        };
        let outage = Some((drive::OUTAGE_S, &drive::OUTAGE_READ_S[..]));
        let quantiles = |f: floor::Floor| -> Vec<[f64; 2]> {
            f.outage_horizontal_m2
                .iter()
                .map(|cov| [0.95, 0.5].map(|q| floor::horizontal_quantile_m(cov, q)))
                .collect()
        };
        (
            along(floor::TiltAids::PERFECT, None)
                .tilt_rms_rad
                .to_degrees(),
            along(own, None).tilt_rms_rad.to_degrees(),
            quantiles(along(floor::TiltAids::PERFECT, outage)),
            quantiles(along(own, outage)),
        )
    };
    let readouts: [(&str, Readout, &str, f64, Option<f64>); 3] = [
        (
            "horizontal position RMS",
            |r| r.position_rms_m,
            "m",
            1.5,
            None,
        ),
        (
            "tilt RMS",
            |r| r.tilt_rms_deg,
            "°",
            0.3,
            Some(tilt_floor_deg),
        ),
        ("heading RMS", |r| r.heading_rms_deg, "°", 1.0, None),
    ];
    // What the drive misses by is the sensors' scale and alignment (the filter's states E and
    // A learn little of them from a drive): the same drive on each unit calibrated first.
    let fitted = drive_fitted(base, seeds)?;
    for (heading, runs) in [
        (None, &runs),
        (
            Some("with the non-holonomic constraint (--nhc on)"),
            &with_nhc,
        ),
        (
            Some(
                "each unit calibrated first (`calibrate accel` on its multipos run, `calibrate gyro` on its turntable run)",
            ),
            &fitted,
        ),
    ] {
        if let Some(heading) = heading {
            outln!("  {heading}:")?;
        }
        let indent = if heading.is_some() { "  " } else { "" };
        for (name, pick, unit, target, floor) in readouts {
            let v = [0, 1].map(|k| runs.iter().map(|r| pick(r)[k]).collect::<Vec<_>>());
            target_line(&format!("{indent}{name}"), &v, unit, "", target, floor)?;
        }
    }
    outln!(
        "  floor of the tilt RMS on this drive (the bias wander and white noise of the board file, the gyros' scale and alignment known): {tilt_floor_deg:.3}° for any estimator (the velocity exact at every instant, the gyros' bias wherever the car does not turn); {tilt_matched_deg:.3}° for one with the filter's own aids (the GPS position and velocity, zero rate on the straights with the gyros' noise, zero velocity at rest) and an exact model of those errors"
    )?;
    // The scale states of the filter: how well the drive's turns taught them, and whether
    // their σ tells the truth (the same binomial reading as the gyro biases at rest).
    let rms = |pick: fn(&drive::DriveResult) -> [f64; 3]| {
        let v: Vec<f64> = runs.iter().flat_map(pick).collect();
        100.0 * (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    type PickAxes = fn(&drive::DriveResult) -> [f64; 3];
    let scale_lines: [(&str, PickAxes, PickAxes, PickAxes); 2] = [
        (
            "the gyros' sensitivity errors at the end (the scale states' diagonal, without --nhc)",
            |r| r.gyro_scale_sigmas,
            |r| r.gyro_scale_error,
            |r| r.gyro_scale_truth,
        ),
        (
            "the accelerometers' sensitivity errors at the end (A's diagonal, without --nhc)",
            |r| r.accel_scale_sigmas,
            |r| r.accel_scale_error,
            |r| r.accel_scale_truth,
        ),
    ];
    for (what, sigmas, error, truth) in scale_lines {
        let sigmas: Vec<[f64; 3]> = runs.iter().map(sigmas).collect();
        let (within, axes, lo, hi) = within_two_sigma(sigmas.iter());
        outln!(
            "  {what}: error RMS {:.2} % of the units' {:.2} %; within 2σ {within} of {axes} ({lo}–{hi} expected): {}",
            rms(error),
            rms(truth),
            binomial_verdict(
                within,
                (lo, hi),
                ["consistent", "cautious", "OVER-CONFIDENT"]
            )
        )?;
    }
    outln!(
        "\nGPS outage {:.0}–{:.0} s, horizontal error into it, 95th percentile [worst] over the seeds",
        drive::OUTAGE_S.0,
        drive::OUTAGE_S.1
    )?;
    // The floor no estimator goes below on this board (see `floor`): the accelerometers'
    // bias wander alone, its whole past known. The drive's outage lies on a straight (south),
    // so with the non-holonomic constraint, which holds the sideways error, what is left is
    // the error along the track: one axis.
    let accel = ACCEL_CHANNELS
        .map(|c| *board.part_errors(c))
        .into_iter()
        .max_by(|a, b| a.bias_instability_si.total_cmp(&b.bias_instability_si))
        .expect("three accelerometers");
    let floor_sigma = floor::outage_position_sigma_m(&accel, &drive::OUTAGE_READ_S);
    // Inertial only, the target is judged against the higher floor of the two: the velocity
    // known exactly before the outage leaves more than the wander with the attitude known,
    // since no aid of the drive gives the attitude. With the constraint, against the wander
    // along the track.
    let floors: [[f64; 2]; 2] = [
        [0, 1]
            .map(|k| (floor_sigma[k] * floor::HORIZONTAL_P95_PER_SIGMA).max(outage_exact_m[k][0])),
        [0, 1].map(|k| floor_sigma[k] * floor::ALONG_AXIS_P95_PER_SIGMA),
    ];
    let mut medians = [[f64::NAN; 2]; 2];
    for (i, (name, nhc, targets)) in [
        ("inertial only", false, [10.0, 30.0]),
        ("with the non-holonomic constraint", true, [10.0, 15.0]),
    ]
    .into_iter()
    .enumerate()
    {
        let runs = drive::over_seeds(board, seeds, true, nhc)?;
        let at = |k: usize| runs.iter().map(|r| r.outage_error_m[k]).collect::<Vec<_>>();
        let cells: Vec<String> = (0..2)
            .map(|k| {
                let p95 = drive::percentile(at(k), 95.0);
                medians[i][k] = drive::percentile(at(k), 50.0);
                let judged = verdict_above_floor(p95 <= targets[k], targets[k], floors[i][k]);
                format!(
                    "after {:.0} s {p95:.1} m [{:.1}] (≤ {} m: {judged})",
                    drive::OUTAGE_READ_S[k].round(),
                    max(&at(k)),
                    targets[k],
                )
            })
            .collect();
        outln!("  {name:<36} {}", cells.join(", "))?;
    }
    outln!(
        "  floor of any estimator: the accelerometers' bias wander alone ({:.2} mg over {:.0}–{:.0} s, {:.1e} g/√s of random walk; board file), its past known exactly (perfect GPS and attitude before the outage): after {:.0} s {:.1} m, after {:.0} s {:.1} m; along the track alone (what --nhc leaves) {:.1} m, {:.1} m",
        accel.bias_instability_si / STANDARD_GRAVITY_M_S2 * 1e3,
        accel.bias_correlation_s.0,
        accel.bias_correlation_s.1,
        accel.rate_random_walk_si_per_sqrt_s / STANDARD_GRAVITY_M_S2,
        drive::OUTAGE_READ_S[0].round(),
        floor_sigma[0] * floor::HORIZONTAL_P95_PER_SIGMA,
        drive::OUTAGE_READ_S[1].round(),
        floor_sigma[1] * floor::HORIZONTAL_P95_PER_SIGMA,
        floor_sigma[0] * floor::ALONG_AXIS_P95_PER_SIGMA,
        floor_sigma[1] * floor::ALONG_AXIS_P95_PER_SIGMA,
    )?;
    if let ([exact_10, exact_30], [own_10, own_30]) = (&outage_exact_m[..], &outage_matched_m[..]) {
        let [read_10, read_30] = drive::OUTAGE_READ_S.map(f64::round);
        outln!(
            "  floor of an estimator told the velocity exactly before the outage (and the gyros' bias where the car does not turn), the attitude not: after {read_10:.0} s {:.1} m, after {read_30:.0} s {:.1} m",
            exact_10[0],
            exact_30[0]
        )?;
        outln!(
            "  with the filter's own aids (GPS position and velocity, zero rate on the straights, zero velocity at rest) and an exact model of the wander and noise: after {read_10:.0} s {:.1} m, after {read_30:.0} s {:.1} m; its median {:.1} m, {:.1} m (the filter's over the seeds {:.1} m, {:.1} m)",
            own_10[0],
            own_30[0],
            own_10[1],
            own_30[1],
            medians[0][0],
            medians[0][1]
        )?;
    }
    let (lo, hi) = nees_bounds(n, 3);
    outln!(
        "\nposition and velocity NEES in the drive, mean over the seeds (95 % bounds: {lo:.2}–{hi:.2})"
    )?;
    type Pick = fn(&drive::DriveResult) -> &[f64; 5];
    let picks: [(&str, Pick); 2] = [
        ("position", |r| &r.nees_position),
        ("velocity", |r| &r.nees_velocity),
    ];
    for (name, pick) in picks {
        let cells: Vec<String> = (0..drive::NEES_AT_S.len())
            .map(|k| {
                let m = runs.iter().map(|r| pick(r)[k]).sum::<f64>() / n as f64;
                nees_cell(drive::NEES_AT_S[k], m, (lo, hi))
            })
            .collect();
        outln!("  {name:<10} {}", cells.join(", "))?;
    }
    Ok(())
}

/// How many of the runs' per-axis |error|/σ lie within 2σ, of how many axes, and the range a
/// truthful σ gives 95 % of the time: a Gaussian error lies within 2σ 95.45 % of the time,
/// so even a filter whose σ tells the truth has some axes outside — the verdict is whether
/// the count is one a binomial of that probability gives.
fn within_two_sigma<'a>(
    sigmas: impl Iterator<Item = &'a [f64; 3]>,
) -> (usize, usize, usize, usize) {
    let (mut within, mut axes) = (0, 0);
    for s in sigmas {
        within += s.iter().filter(|&&s| s <= 2.0).count();
        axes += 3;
    }
    let (lo, hi) = binomial_range_95(axes, 0.9545);
    (within, axes, lo, hi)
}

/// The word for a count against its binomial range: `[inside, above, below]`.
fn binomial_verdict(
    within: usize,
    (lo, hi): (usize, usize),
    words: [&'static str; 3],
) -> &'static str {
    if (lo..=hi).contains(&within) {
        words[0]
    } else if within > hi {
        words[1]
    } else {
        words[2]
    }
}

/// One read-out line: the filter's median [worst] over the seeds, the levelling's median, the
/// seed's figure, and the verdict on the filter's median against `target`.
/// `floor`: what no estimator goes below (see [`floor`]); a target under it is out of reach.
fn target_line(
    name: &str,
    v: &[Vec<f64>; 2],
    unit: &str,
    seed: &str,
    target: f64,
    floor: Option<f64>,
) -> std::io::Result<()> {
    let met = median(v[1].clone()) <= target;
    let judged = floor.map_or(verdict(met), |f| verdict_above_floor(met, target, f));
    outln!(
        "  {name:<40} {:>7.3} [{:>7.3}] {unit:<3} {:>8.3} {unit:<3} {seed:<9} ≤ {target} {unit}: {judged}",
        median(v[1].clone()),
        max(&v[1]),
        median(v[0].clone()),
    )
}

/// "T s MEAN", marked where the mean NEES leaves its 95 % bounds.
fn nees_cell(t_s: f64, mean: f64, (lo, hi): (f64, f64)) -> String {
    let mark = if (lo..=hi).contains(&mean) {
        ""
    } else if mean > hi {
        " (over-confident)"
    } else {
        " (cautious)"
    };
    format!("{t_s:.0} s {mean:.2}{mark}")
}

/// The part without GPS: at rest, dynamic, attitude consistency.
fn attitude_report(
    base: &crate::app::Board,
    board: &Arc<BoardDescription>,
    seeds: &[u64],
) -> Result<()> {
    let board = board.clone();
    let n = seeds.len();
    let still = over_seeds(&board, "still", seeds)?;
    let col = |f: &dyn Fn(&RunResult) -> f64| still.iter().map(f).collect::<Vec<_>>();
    let pos = [col(&|r| r.position_m[0]), col(&|r| r.position_m[1])];
    let tilt = [col(&|r| r.tilt_deg[0]), col(&|r| r.tilt_deg[1])];
    let head = [
        col(&|r| r.heading_drift_deg[0]),
        col(&|r| r.heading_drift_deg[1]),
    ];
    outln!(
        "at rest, 60 s after Initialize (still)        filter              levelling    seed      target"
    )?;
    // The verdict is on the median, as the seed's tables give medians; the worst seed is shown.
    let line = target_line;
    line("position", &pos, "m", "40 m", 0.05, None)?;
    line("tilt", &tilt, "°", "1.0–1.9°", 0.1, None)?;
    let wander = col(&|r| r.tilt_bias_wander_deg);
    outln!(
        "  {:<40} {:>7.3} [{:>7.3}] °   (the accelerometers' bias change since the Null, over g: the tilt of an estimator that follows the plumb line alone)",
        "  bias wander since the Null / g",
        median(wander.clone()),
        max(&wander)
    )?;
    line("heading drift", &head, "°", "1.1–1.5°", 0.2, None)?;
    let (within, axes, lo, hi) = within_two_sigma(still.iter().map(|r| &r.gyro_bias_sigmas));
    outln!(
        "  gyro bias within 2σ of the truth at 30 s: {within} of {axes} axes ({:.0} %; a Gaussian error is within 2σ 95.4 % of the time, so {lo}–{hi} of {axes}): {}",
        100.0 * within as f64 / axes as f64,
        binomial_verdict(within, (lo, hi), ["meets", "cautious", "MISSES"])
    )?;
    outln!(
        "\ndynamic, tilt RMS from Initialize to the end    filter              levelling    seed      target"
    )?;
    let mut dynamic = Vec::new();
    for (scenario, seed_figure) in DYNAMIC {
        let runs = over_seeds(&board, scenario, seeds)?;
        let v = [
            runs.iter().map(|r| r.tilt_rms_deg[0]).collect::<Vec<_>>(),
            runs.iter().map(|r| r.tilt_rms_deg[1]).collect::<Vec<_>>(),
        ];
        line(scenario, &v, "°", seed_figure, 0.5, None)?;
        dynamic.push((scenario, runs));
    }
    // What the two tests miss by is the sensors' scale and alignment (README, "Accuracy"):
    // the same tests on each unit after it is calibrated as a user would calibrate it.
    outln!(
        "  each unit calibrated first (`calibrate accel` on its multipos run, `calibrate gyro` on its turntable run):"
    )?;
    let fitted = dynamic_fitted(base, seeds)?;
    for (k, (scenario, _)) in DYNAMIC.iter().enumerate() {
        let v = [0, 1].map(|m| {
            fitted
                .iter()
                .map(|r| r[k].tilt_rms_deg[m])
                .collect::<Vec<_>>()
        });
        line(&format!("{scenario}, calibrated"), &v, "°", "—", 0.5, None)?;
    }
    let mut sets = vec![("still", &still)];
    for (name, runs) in &dynamic {
        sets.push((name, runs));
    }
    for (what, dim) in [("attitude (3 axes)", 3usize), ("tilt alone (2 axes)", 2)] {
        let (lo, hi) = nees_bounds(n, dim);
        outln!("\n{what} NEES, mean over the seeds (95 % bounds for {n} seeds: {lo:.2}–{hi:.2})")?;
        for (name, runs) in &sets {
            let means: Vec<String> = (0..NEES_AT_S.len())
                .map(|k| {
                    let pick = |r: &RunResult| if dim == 3 { r.nees[k] } else { r.nees_tilt[k] };
                    let m = runs.iter().map(pick).sum::<f64>() / runs.len() as f64;
                    nees_cell(NEES_AT_S[k], m, (lo, hi))
                })
                .collect();
            outln!("  {name:<10} {}", means.join(", "))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed_board() -> Arc<BoardDescription> {
        Arc::new(BoardDescription::seed())
    }

    #[test]
    fn the_filter_holds_a_resting_board_where_the_levelling_drifts() {
        let r = run(&seed_board(), "still", 3).unwrap();
        let [lev, filt] = r.position_m;
        assert!(filt < 0.05, "filter position {filt} m");
        assert!(lev > 10.0 * filt, "levelling {lev} m vs filter {filt} m");
        // The target is ≤ 0.2°; over 20 units the report's median is 0.067°, the worst 0.206°
        // (0.19° the median while the zero-velocity update still moved the heading).
        assert!(r.heading_drift_deg[1] < 0.2, "{:?}", r.heading_drift_deg);
        // The tilt is held from the start by the zero-rate-corrected gyros, not taken from the
        // plumb line, whose accelerometer bias has wandered since the Null.
        assert!(
            r.tilt_deg[1] < r.tilt_bias_wander_deg,
            "tilt {:?}° vs the bias wander's {}°",
            r.tilt_deg,
            r.tilt_bias_wander_deg
        );
        assert!(r.heading_drift_deg[1] < r.heading_drift_deg[0] / 5.0);
        assert!(r.gyro_bias_sigmas.iter().all(|s| s.is_finite()));
    }

    /// The report's "calibrated" lines: each unit's own fits reach the navigation through its
    /// board file, and they take off most of what circle70 misses by (the sensors' scale and
    /// alignment: 20 seeds, 0.98° → 0.55°).
    #[test]
    fn calibrating_each_unit_first_cuts_its_circling_tilt() {
        let base = crate::app::board(None).unwrap();
        let seeds = [1, 2, 3, 4];
        let fitted = dynamic_fitted(&base, &seeds).unwrap();
        let raw = over_seeds(&seed_board(), DYNAMIC[0].0, &seeds).unwrap();
        // Per unit the calibrated run's tilt RMS is 0.28–0.75 of the uncalibrated (20 seeds).
        let cal: f64 = fitted.iter().map(|f| f[0].tilt_rms_deg[1]).sum();
        let uncal: f64 = raw.iter().map(|r| r.tilt_rms_deg[1]).sum();
        assert!(
            cal < 0.75 * uncal,
            "circle70 over four units: {cal:.3}° calibrated vs {uncal:.3}°"
        );
    }

    #[test]
    fn the_gyro_bias_sigma_at_rest_tells_the_truth() {
        // Four units, twelve axes: a Gaussian error is within 2σ on 10–12 of them in 95 % of
        // such sets. With one 32 s Gauss–Markov term for the whole 1–1000 s flicker the
        // report found 46 of 60 (over-confident); with the band's fast and slow halves 59.
        let board = seed_board();
        let runs: Vec<_> = (1..=4)
            .map(|seed| run(&board, "still", seed).unwrap())
            .collect();
        let (within, axes, lo, _) = within_two_sigma(runs.iter().map(|r| &r.gyro_bias_sigmas));
        assert_eq!((axes, lo), (12, 10));
        assert!(within >= lo, "{within} of {axes} within 2σ");
    }

    #[test]
    fn pitch_through_the_vertical_keeps_the_filter_finite_and_near_the_truth() {
        // ±100° of pitch, through the vertical and over, twice.
        let r = run(&seed_board(), "loop", 1).unwrap();
        assert!(r.tilt_rms_deg[1].is_finite());
        assert!(r.tilt_rms_deg[1] < 3.0, "{:?}", r.tilt_rms_deg);
    }

    #[test]
    fn the_binomial_range_is_the_exact_quantiles() {
        // scipy.stats.binom.ppf(0.025 and 0.975, n, p).
        assert_eq!(binomial_range_95(60, 0.95), (53, 60));
        assert_eq!(binomial_range_95(20, 0.5), (6, 14));
        assert_eq!(binomial_range_95(3000, 0.95), (2826, 2873));
        assert_eq!(binomial_range_95(3, 0.95), (2, 3));
    }

    #[test]
    fn nees_bounds_follow_the_chi_square_quantiles() {
        // χ²₆₀: 2.5 % 40.48, 97.5 % 83.30 (tables), per run of 20.
        let (lo, hi) = nees_bounds(20, 3);
        assert!((lo - 40.48 / 20.0).abs() < 0.02, "{lo}");
        assert!((hi - 83.30 / 20.0).abs() < 0.02, "{hi}");
    }

    /// An hour at 500 Hz (the issue asks for 24 h; the bench and this test run one, the
    /// covariance reaches its steady state within minutes): no NaN, the covariance symmetric,
    /// positive definite and bounded, the state of fixed size by construction.
    #[test]
    fn an_hour_at_500_hz_keeps_the_filter_finite_and_its_covariance_bounded() {
        let board = BoardDescription::seed();
        let mut nav = Navigator::new(
            board.spec.clone(),
            NavSettings {
                filter: Some(FilterSettings::from_board(&board)),
                cockpit: ModeId::Filter,
                ..NavSettings::default()
            },
        );
        let mut source = SimBoard::new(
            board,
            SimConfig {
                scenario: Scenario::builtin("demo").unwrap(),
                rate_hz: 500.0,
                duration_s: 3600.0,
                seed: 7,
                powered_before_s: DEFAULT_POWERED_BEFORE_S,
                errors: ErrorSwitches::default(),
                feedback: true,
            },
        );
        let mut events = Vec::new();
        let (mut worst_tilt_sigma, mut worst_heading_sigma) = (0.0f64, 0.0f64);
        let (mut rest_heading_sigma, mut last_heading_sigma) = (f64::NAN, 0.0f64);
        let mut records = 0u64;
        while let Some(item) = source.next_item().unwrap() {
            match item {
                SourceItem::Command { command, .. } => {
                    nav.command(command);
                }
                SourceItem::Sample { reading, .. } => {
                    let s = nav.process(&reading, &mut events);
                    records += 1;
                    if records.is_multiple_of(50_000)
                        && let Some(sol) = s.solution(ModeId::Filter)
                    {
                        let sg = sol.sigma.unwrap();
                        assert!(sol.world_from_body.coords.iter().all(|v| v.is_finite()));
                        assert!(sol.position_world_m.iter().all(|v| v.is_finite()));
                        let att = sg.attitude_world_rad;
                        worst_tilt_sigma = worst_tilt_sigma.max(att.x.max(att.y));
                        worst_heading_sigma = worst_heading_sigma.max(att.z);
                        last_heading_sigma = att.z;
                        // 500 s in: the demo's motion is long over.
                        if records == 250_000 {
                            rest_heading_sigma = att.z;
                        }
                    }
                }
                _ => {}
            }
            events.clear();
        }
        assert_eq!(records, 1_800_000);
        let p = nav.filter().unwrap().covariance();
        assert!(p.iter().all(|v| v.is_finite()));
        assert_eq!(*p, p.transpose());
        assert!(p.cholesky().is_some());
        // The board rests for most of the hour: the plumb line holds the tilt σ small.
        assert!(
            worst_tilt_sigma.to_degrees() < 10.0,
            "tilt σ {}°",
            worst_tilt_sigma.to_degrees()
        );
        // Without a compass the demo's swings and turns leave the heading σ near 15° (the
        // scale states and the nonlinearity's random walk over them). At rest nothing tells
        // the heading and, the attitude being held there, nothing turns it: its σ stays
        // near where the motion left it through the hour (14.8° → 13.8° here, a steady
        // 6 %, 3 % with the plumb line's earlier 1 s low-pass; the heading's correlation
        // with the horizontal accelerometer bias grows meanwhile, to −0.3 at 2000 s, with
        // the tilt's it stays below 0.02 — likely the small horizontal specific force the
        // estimate leaves at rest, which couples the heading into the zero-velocity
        // updates). When the attitude still integrated the gyros at rest it fell to 8.5°,
        // −40 %, through correlations with the vertical gyro bias that the integration kept
        // building.
        assert!(
            worst_heading_sigma.to_degrees() < 30.0,
            "heading σ {}°",
            worst_heading_sigma.to_degrees()
        );
        assert!(
            (last_heading_sigma / rest_heading_sigma - 1.0).abs() < 0.1,
            "heading σ {}° at the end, {}° 500 s in",
            last_heading_sigma.to_degrees(),
            rest_heading_sigma.to_degrees()
        );
    }
}

//! The foot-mounted read-outs of `accuracy`: the built-in `foot` walk (a 108.8 m rectangle,
//! walked and one side jogged, back to the start) on its consumer IMU (`icm42688`), causally —
//! the position at the end is the filter's at that instant, no smoothing after the fact — over
//! seeds:
//! - the final horizontal position error as a fraction of the distance walked, with the stance
//!   detector's zero-velocity updates (`--stance on`) and without them, and the levelling's;
//! - the same on the board after a calibration ([`calibrated`]): what limits the walk on the
//!   datasheet's board is not the filter but the part's factory tolerances of sensitivity and
//!   cross-axis sensitivity, which no zero-velocity update can see (README, "foot-mounted");
//! - consistency: the final position NEES, mean over the seeds against its 95 % bounds.

use crate::board::{BoardDescription, PartKind};
use crate::nav::filter::FilterSettings;
use crate::nav::filter::eskf::POS;
use crate::nav::filter::stance::StanceSettings;
use crate::nav::{Fed, ModeId};
use crate::sample::{Command, SourceItem};
use crate::source::Source;
use crate::source::sim::scenario::Scenario;
use anyhow::{Result, anyhow};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// The scenario, and the board it names.
pub const SCENARIO: &str = "foot";

/// One walk.
#[derive(Debug, Clone)]
pub struct WalkResult {
    /// Horizontal distance the foot travelled, m.
    pub distance_m: f64,
    /// Final horizontal position error, m: [levelling, filter].
    pub final_error_m: [f64; 2],
    /// The filter's final position NEES (3 degrees of freedom).
    pub nees_position: f64,
}

/// The board of the walk: the one its scenario names.
pub fn board() -> Result<Arc<BoardDescription>> {
    let scenario = scenario()?;
    let name = scenario
        .board
        .ok_or_else(|| anyhow!("scenario {SCENARIO} names no board"))?;
    let (board, _) =
        BoardDescription::builtin(&name).ok_or_else(|| anyhow!("no built-in board {name}"))?;
    Ok(Arc::new(board))
}

/// Sensitivity error left by a calibration, fraction, and the cross-axis misalignment, rad:
/// ±0.1 % and ±0.1° (chosen: a fifth of the ICM-42688's ±0.5 % sensitivity tolerance and a
/// seventh of its ±1.25 % cross-axis sensitivity — what the multi-position and turntable fits
/// of the calibration issue are to reach; its recovery tests state their own tolerances).
pub const CALIBRATED_SENSITIVITY: f64 = 0.001;
pub const CALIBRATED_MISALIGNMENT_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// The board as a calibration would leave it: every motion sensor's sensitivity error and
/// misalignment cut to the calibrated residuals above, all else as the datasheet says.
pub fn calibrated(board: &BoardDescription) -> BoardDescription {
    let mut b = board.clone();
    for p in b
        .parts
        .values_mut()
        .filter(|p| p.kind != PartKind::Temperature)
    {
        let c = CALIBRATED_SENSITIVITY;
        p.sensitivity_error_range = (
            p.sensitivity_error_range.0.clamp(-c, c),
            p.sensitivity_error_range.1.clamp(-c, c),
        );
        p.misalignment_rad = p.misalignment_rad.min(CALIBRATED_MISALIGNMENT_RAD);
    }
    b.name = format!("{}, calibrated", b.name);
    b
}

fn scenario() -> Result<Scenario> {
    Scenario::builtin(SCENARIO).ok_or_else(|| anyhow!("no scenario {SCENARIO}"))
}

/// The walk over one seed, with or without the stance updates.
pub fn run(board: &Arc<BoardDescription>, seed: u64, stance: bool) -> Result<WalkResult> {
    let mut filter = FilterSettings::from_board(board);
    filter.stance = stance.then(StanceSettings::default);
    let (mut nav, mut source) = super::simulated(board, scenario()?, seed, filter);
    let mut events = Vec::new();
    let mut origin: Option<Vector3<f64>> = None;
    let mut last_truth: Option<Vector3<f64>> = None;
    let mut out = WalkResult {
        distance_m: 0.0,
        final_error_m: [f64::NAN; 2],
        nees_position: f64::NAN,
    };
    while let Some(item) = source.next_item()? {
        let fed = nav.feed(&item, &mut events);
        events.clear();
        match (fed, item) {
            (Fed::Command(Command::Initialize), SourceItem::Command { .. }) => {
                origin = last_truth;
            }
            // A copy of the state: the navigator's covariance is read below.
            (Fed::State(&state), SourceItem::Sample { truth, .. }) => {
                let Some(truth) = truth else { continue };
                let p = truth.position_world_m;
                if let Some(prev) = last_truth {
                    out.distance_m += (p - prev).xy().norm();
                }
                last_truth = Some(p);
                let (Some(o), Some(lev), Some(filt)) = (
                    origin,
                    state.solution(ModeId::Levelling),
                    state.solution(ModeId::Filter),
                ) else {
                    continue;
                };
                // Both modes count from where Initialize put them: the world origin.
                let truth_from_start = p - o;
                out.final_error_m = [
                    (lev.position_world_m - truth_from_start).xy().norm(),
                    (filt.position_world_m - truth_from_start).xy().norm(),
                ];
                let cov = nav.filter().expect("the filter runs").covariance();
                let block: Matrix3<f64> = cov.fixed_view::<3, 3>(POS, POS).into_owned();
                let e = filt.position_world_m - truth_from_start;
                out.nees_position = block
                    .try_inverse()
                    .map_or(f64::NAN, |pi| (e.transpose() * pi * e)[(0, 0)]);
            }
            _ => {}
        }
    }
    Ok(out)
}

/// The walk over every seed, on all cores.
pub fn over_seeds(
    board: &Arc<BoardDescription>,
    seeds: &[u64],
    stance: bool,
) -> Result<Vec<WalkResult>> {
    crate::drift::in_parallel(seeds, |s| run(board, s, stance))
}

/// The walk on each unit after calibrating it as a user would (`calibrate accel` on the
/// `multipos` run, `calibrate gyro` on the `turntable`, both of that unit): the navigation
/// then reads the fitted tables from the board file.
pub fn over_seeds_fitted(seeds: &[u64], stance: bool) -> Result<Vec<WalkResult>> {
    let name = scenario()?
        .board
        .ok_or_else(|| anyhow!("scenario {SCENARIO} names no board"))?;
    let (description, text) =
        BoardDescription::builtin(&name).ok_or_else(|| anyhow!("no built-in board {name}"))?;
    let base = crate::app::Board {
        description,
        toml: text.to_string(),
    };
    crate::drift::in_parallel(seeds, |s| {
        let unit = crate::calibrate::check::calibrate_motion(&base, s)?;
        run(&Arc::new(unit.board.description), s, stance)
    })
}

//! `score`: the navigation measured against optical truth — the BROAD trials of
//! `../shared/data/broad/` (or any file in their layout), each mode beside the published
//! figures of the best filters on the same files. The settings are the program's fixed ones
//! for a log without a board description (`FilterSettings::for_unknown_imu`): nothing here is
//! tuned per trial.
//!
//! Each trial runs as `import` runs a log: Null over the first `NULL_S` (still, not assumed
//! level), Initialize, Feedback on; then both modes side by side.

pub mod broad;

use crate::nav::filter::FilterSettings;
use crate::nav::{ModeId, NavSettings, Navigator};
use crate::sample::Command;
use anyhow::Result;
use broad::Score;
use std::path::PathBuf;

/// Rest window at the start of a trial, s: the import's default `--null-s`.
pub const NULL_S: f64 = 1.0;

/// Published results on the five trials of `../shared/data/` (inclination / heading RMSE, °):
/// VQF 9-axis (Laidig & Seel 2023, `vqf` 2.1.2) and Madgwick 9-axis (`ahrs`), measured with
/// those packages on the same files (`../shared/data/README.md`).
pub const PEERS: [(&str, [(f64, f64); 2]); 5] = [
    (
        "11_undisturbed_slow_translation_B",
        [(0.42, 0.52), (1.76, 1.18)],
    ),
    (
        "16_undisturbed_fast_translation_B",
        [(0.54, 0.45), (3.86, 3.29)],
    ),
    ("25_disturbed_tapping_B", [(0.38, 0.69), (1.55, 1.09)]),
    (
        "31_disturbed_stationary_magnet_D",
        [(1.14, 1.96), (2.11, 0.81)],
    ),
    (
        "33_disturbed_attached_magnet_2cm",
        [(0.60, 3.31), (5.93, 2.96)],
    ),
];

/// One trial's scores per mode.
#[derive(Debug, Clone)]
pub struct TrialResult {
    pub name: String,
    pub levelling: Option<Score>,
    pub filter: Option<Score>,
}

/// Navigate one trial with both modes and score them.
pub fn run_trial(trial: &broad::Trial, filter: FilterSettings) -> TrialResult {
    let settings = NavSettings {
        level_null: false,
        filter: Some(filter),
        cockpit: ModeId::Filter,
        feedback_at_start: true,
        ..NavSettings::default()
    };
    let mut nav = Navigator::new(crate::board::BoardSpec::seed_board(), settings);
    let mut events = Vec::new();
    let t0 = trial.rows[0].reading.t_s();
    nav.command(Command::NullStart);
    let mut started = false;
    let mut pairs = [Vec::new(), Vec::new()];
    for row in &trial.rows {
        if !started && row.reading.t_s() - t0 >= NULL_S {
            nav.command(Command::NullStop);
            nav.command(Command::Initialize);
            started = true;
        }
        let state = nav.process(&row.reading, &mut events);
        events.clear();
        if let (true, true, Some(truth)) = (started, row.scored, row.truth) {
            for (k, mode) in ModeId::ALL.into_iter().enumerate() {
                if let Some(sol) = state.solution(mode) {
                    pairs[k].push((sol.world_from_body, truth));
                }
            }
        }
    }
    TrialResult {
        name: trial.name.clone(),
        levelling: broad::score(&pairs[0]),
        filter: broad::score(&pairs[1]),
    }
}

/// Score every file (in parallel, one thread per trial), each from its beginning or
/// `start_in_motion_s` into its movement phase ([`broad::Trial::started_in_motion`]).
pub fn score_files(
    files: &[PathBuf],
    filter: FilterSettings,
    start_in_motion_s: Option<f64>,
) -> Result<Vec<TrialResult>> {
    let read = |f: &PathBuf| -> Result<broad::Trial> {
        let trial = broad::read_trial(f)?;
        match start_in_motion_s {
            None => Ok(trial),
            Some(s) => trial.started_in_motion(s).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: its movement phase is shorter than --start-in-motion {s} s",
                    f.display()
                )
            }),
        }
    };
    std::thread::scope(|scope| {
        let handles: Vec<_> = files
            .iter()
            .map(|f| scope.spawn(move || read(f).map(|t| run_trial(&t, filter))))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a scoring thread panicked")))
            })
            .collect()
    })
}

/// The BROAD trials in a directory (every `*.csv` or `*.csv.gz`), sorted by name.
pub fn trials_in(dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| anyhow::anyhow!("cannot read directory {}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.to_string_lossy();
            n.ends_with(".csv") || n.ends_with(".csv.gz")
        })
        .collect();
    v.sort();
    if v.is_empty() {
        anyhow::bail!("{}: no .csv or .csv.gz trials in it", dir.display());
    }
    Ok(v)
}

fn cell(s: Option<Score>) -> String {
    s.map_or("—".into(), |s| {
        format!("{:.2} / {:.2}", s.inclination_deg, s.heading_deg)
    })
}

/// The `score` command: paths are trial files or directories of them.
pub fn run(paths: &[PathBuf], start_in_motion_s: Option<f64>) -> Result<()> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            files.extend(trials_in(p)?);
        } else {
            files.push(p.clone());
        }
    }
    let results = score_files(&files, FilterSettings::for_unknown_imu(), start_in_motion_s)?;
    match start_in_motion_s {
        None => outln!(
            "inclination / heading RMSE (°) over each trial's movement phase, heading after one constant offset"
        )?,
        Some(s) => outln!(
            "inclination / heading RMSE (°) over each trial's movement phase, each started {s} s into it (no rest at the start; the peers' published figures are for the whole trials), heading after one constant offset"
        )?,
    }
    outln!(
        "{:<36} {:>15} {:>15} {:>15} {:>15}",
        "trial",
        "filter",
        "levelling",
        "VQF 9-axis",
        "Madgwick 9-axis"
    )?;
    let mut sums = [[0.0; 2]; 4];
    let mut counted = [0usize; 4];
    for r in &results {
        let peers = PEERS
            .iter()
            .find(|(n, _)| *n == r.name && start_in_motion_s.is_none())
            .map(|(_, p)| *p);
        let peer = |k: usize| {
            peers.map(|p| Score {
                inclination_deg: p[k].0,
                heading_deg: p[k].1,
                samples: 0,
            })
        };
        let row = [r.filter, r.levelling, peer(0), peer(1)];
        for (k, s) in row.iter().enumerate() {
            if let Some(s) = s {
                sums[k][0] += s.inclination_deg;
                sums[k][1] += s.heading_deg;
                counted[k] += 1;
            }
        }
        outln!(
            "{:<36} {:>15} {:>15} {:>15} {:>15}",
            r.name,
            cell(row[0]),
            cell(row[1]),
            cell(row[2]),
            cell(row[3])
        )?;
    }
    let mean = |k: usize| {
        (counted[k] > 0).then(|| Score {
            inclination_deg: sums[k][0] / counted[k] as f64,
            heading_deg: sums[k][1] / counted[k] as f64,
            samples: 0,
        })
    };
    outln!(
        "{:<36} {:>15} {:>15} {:>15} {:>15}",
        "mean",
        cell(mean(0)),
        cell(mean(1)),
        cell(mean(2)),
        cell(mean(3))
    )?;
    Ok(())
}

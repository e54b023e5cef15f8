//! One drift experiment (a built-in scenario on a board description, sampled at a rate,
//! navigated one way) run for one seed or for many, and the errors read out 30 s and 60 s after
//! Initialize (seed §7.1.5–7.1.7).

use crate::board::BoardDescription;
use crate::nav::{Fed, Mechanisation, NavSettings, Navigator};
use crate::sample::{Command, SourceItem};
use crate::source::Source;
use crate::source::sim::errors::ErrorSwitches;
use crate::source::sim::scenario::Scenario;
use crate::source::sim::{DEFAULT_POWERED_BEFORE_S, SimBoard, SimConfig};
use anyhow::{Result, anyhow};
use std::sync::Arc;

/// Errors of one run at the read-out times.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriftSample {
    pub tilt_deg: [f64; 2],
    pub heading_deg: [f64; 2],
    pub position_m: [f64; 2],
    /// The vertical part of the position error (|Δz|): levelling cancels the horizontal
    /// accelerometer bias, so what is left of Table 5's error is mostly here.
    pub vertical_m: [f64; 2],
}

/// Seconds after Initialize at which errors are read (the seed's 30 s and 60 s).
pub const READ_OUT_S: [f64; 2] = [30.0, 60.0];

/// One drift experiment: a built-in scenario, sampled at a rate, navigated one way, on one
/// board description (the seed's, or a user's file with other error figures).
#[derive(Debug, Clone)]
pub struct Experiment {
    pub board: Arc<BoardDescription>,
    pub scenario: &'static str,
    pub rate_hz: f64,
    /// Gravity levelling as the scenario schedules it (on), or never.
    pub feedback: bool,
    pub errors: ErrorSwitches,
    pub mechanisation: Mechanisation,
}

impl Experiment {
    /// The experiment on the seed's board, with every error source on and the default
    /// (quaternion) mechanisation.
    pub fn new(scenario: &'static str, rate_hz: f64, feedback: bool) -> Self {
        Self::on(
            Arc::new(BoardDescription::seed()),
            scenario,
            rate_hz,
            feedback,
        )
    }

    /// The same on another board description.
    pub fn on(
        board: Arc<BoardDescription>,
        scenario: &'static str,
        rate_hz: f64,
        feedback: bool,
    ) -> Self {
        Self {
            board,
            scenario,
            rate_hz,
            feedback,
            errors: ErrorSwitches::default(),
            mechanisation: Mechanisation::Quaternion,
        }
    }

    pub fn with_errors(self, errors: ErrorSwitches) -> Self {
        Self { errors, ..self }
    }

    pub fn with_mechanisation(self, mechanisation: Mechanisation) -> Self {
        Self {
            mechanisation,
            ..self
        }
    }

    /// Run it with one seed (one simulated board unit): the simulated board through the
    /// navigator, the errors read out 30 s and 60 s after Initialize.
    pub fn run(&self, seed: u64) -> Result<DriftSample> {
        let name = self.scenario;
        let scenario = Scenario::builtin(name).ok_or_else(|| anyhow!("no scenario {name}"))?;
        let duration_s = scenario.duration_s();
        let settings = NavSettings {
            mechanisation: self.mechanisation,
            ..NavSettings::default()
        };
        let mut nav = Navigator::new(self.board.spec.clone(), settings);
        let mut source = SimBoard::new(
            (*self.board).clone(),
            SimConfig {
                scenario,
                rate_hz: self.rate_hz,
                duration_s,
                seed,
                powered_before_s: DEFAULT_POWERED_BEFORE_S,
                errors: self.errors,
                feedback: self.feedback,
            },
        );
        let mut events = Vec::new();
        let mut init = None; // (time, true position at Initialize)
        let mut next = 0;
        let mut out = DriftSample::default();
        while let Some(item) = source.next_item()? {
            let fed = nav.feed(&item, &mut events);
            events.clear();
            match (fed, item) {
                (Fed::Command(Command::Initialize), SourceItem::Command { t_s, .. }) => {
                    init = Some((t_s, None));
                }
                (Fed::State(state), SourceItem::Sample { reading, truth }) => {
                    let (Some(truth), Some((t0, origin))) = (truth, init.as_mut()) else {
                        continue;
                    };
                    let origin = *origin.get_or_insert(truth.position_world_m);
                    if next < READ_OUT_S.len() && reading.t_s() - *t0 >= READ_OUT_S[next] {
                        let sol = &state.levelling.solution;
                        out.tilt_deg[next] =
                            sol.tilt_error_rad(&truth.world_from_body).to_degrees();
                        out.heading_deg[next] = sol
                            .heading_error_rad(&truth.world_from_body)
                            .abs()
                            .to_degrees();
                        let error_m = sol.position_world_m - (truth.position_world_m - origin);
                        out.position_m[next] = error_m.norm();
                        out.vertical_m[next] = error_m.z.abs();
                        next += 1;
                        if next == READ_OUT_S.len() {
                            // Nothing after the last read-out is looked at: the rest of the
                            // scenario (the still one lasts 40 s longer) would be time spent for
                            // nothing, and `drift --identify` runs these experiments many times.
                            break;
                        }
                    }
                }
                // The seed's experiments ran without GPS; other commands need nothing here.
                _ => {}
            }
        }
        if next < READ_OUT_S.len() {
            return Err(anyhow!(
                "the scenario ended before {} s after Initialize",
                READ_OUT_S[next]
            ));
        }
        Ok(out)
    }
}

/// One experiment for every seed, on all cores (each run is independent and deterministic, so
/// the order of the results is the order of the seeds, whatever the threads do).
pub fn over_seeds(seeds: &[u64], experiment: &Experiment) -> Result<Vec<DriftSample>> {
    in_parallel(seeds, |s| experiment.run(s))
}

/// `run` for every seed, the seeds split over all cores; results in the seeds' order.
pub fn in_parallel<T: Send>(
    seeds: &[u64],
    run: impl Fn(u64) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = seeds.len().div_ceil(threads).max(1);
    let run = &run;
    std::thread::scope(|scope| {
        let handles: Vec<_> = seeds
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || part.iter().map(|&s| run(s)).collect::<Result<Vec<_>>>())
            })
            .collect();
        let mut out = Vec::with_capacity(seeds.len());
        for h in handles {
            out.extend(
                h.join()
                    .map_err(|_| anyhow!("a simulated run panicked"))??,
            );
        }
        Ok(out)
    })
}

/// Median and range of a set of values.
pub fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (median, v[0], v[n - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_free_board_does_not_drift() {
        let ideal = ErrorSwitches::none();
        let r = Experiment::new("still", 300.0, false)
            .with_errors(ideal)
            .run(1)
            .unwrap();
        // Only quantisation remains, and it is nulled: nothing moves.
        assert!(
            r.tilt_deg[1] < 1e-6 && r.heading_deg[1] < 1e-6 && r.position_m[1] < 1e-6,
            "{r:?}"
        );
    }

    #[test]
    fn noise_alone_drifts_a_little_and_read_outs_grow() {
        let noisy = ErrorSwitches {
            noise: true,
            ..ErrorSwitches::none()
        };
        let r = Experiment::new("still", 300.0, false)
            .with_errors(noisy)
            .run(1)
            .unwrap();
        assert!(
            r.tilt_deg[1] > 0.0 && r.position_m[1] > r.position_m[0],
            "{r:?}"
        );
    }

    #[test]
    fn an_error_free_board_follows_the_70_degree_circling_with_either_mechanisation() {
        // The circling is the seed's hardest dynamic test (non-commuting rotations); with
        // perfect sensors both mechanisations must stay on the true attitude, so the drift the
        // report shows comes from the sensors, not from the integration.
        for mechanisation in [Mechanisation::Quaternion, Mechanisation::Euler] {
            let r = Experiment::new("circle70", 150.0, false)
                .with_errors(ErrorSwitches::none())
                .with_mechanisation(mechanisation)
                .run(1)
                .unwrap();
            assert!(r.tilt_deg[1] < 0.1, "{mechanisation:?}: {r:?}");
        }
    }

    #[test]
    fn the_experiments_run_on_the_board_they_are_given() {
        // `drift --board FILE`: the same seeds on a board whose ADXL210 wanders ten times as
        // much must drift much further in position with levelling (that wander, integrated
        // twice, is most of it). Only the size changes, so the random draws stay the same.
        let loud = crate::board::description::SEED_BOARD_TOML
            .replace("bias_instability = 5.83e-3", "bias_instability = 5.83e-2");
        assert_ne!(loud, crate::board::description::SEED_BOARD_TOML);
        let loud = Arc::new(BoardDescription::parse(&loud, "loud.toml").unwrap());
        let median_vertical = |experiment: Experiment| {
            let v = (1..=5)
                .map(|seed| experiment.run(seed).unwrap().vertical_m[1])
                .collect();
            stats(v).0
        };
        let on_seed_board = median_vertical(Experiment::new("still", 300.0, true));
        let on_loud_board = median_vertical(Experiment::on(loud, "still", 300.0, true));
        assert!(
            on_loud_board > 3.0 * on_seed_board,
            "{on_loud_board:.1} m on the loud board, {on_seed_board:.1} m on the seed's"
        );
    }

    /// Median over seeds 1–5 of one read-out, every error source on, 150 Hz, no feedback.
    fn median_of_5(scenario: &'static str, read: fn(&DriftSample) -> f64) -> f64 {
        let mut v: Vec<f64> = (1..=5)
            .map(|s| read(&Experiment::new(scenario, 150.0, false).run(s).unwrap()))
            .collect();
        v.sort_by(f64::total_cmp);
        v[2]
    }

    #[test]
    fn circling_at_70_degrees_drifts_more_than_standing_still() {
        // The seed's §7.1.6: large circling excursions grow the attitude error beyond the
        // static one.
        let tilt = |r: &DriftSample| r.tilt_deg[1];
        let (still, circling) = (median_of_5("still", tilt), median_of_5("circle70", tilt));
        assert!(
            circling > 1.5 * still,
            "still {still:.2}°, circle70 {circling:.2}°"
        );
    }

    #[test]
    fn gentle_circling_keeps_the_heading_drift_of_a_board_at_rest() {
        // The seed's §7.1.6: under about 30° "the deviations are of the same order as at rest".
        // Coning turns any error in the gyros' small-rate slope into heading drift, so this
        // guards the sensor model's nonlinearity shape (see `errors::sensor_output`).
        let heading = |r: &DriftSample| r.heading_deg[1];
        let still = median_of_5("still", heading);
        let circling = median_of_5("circle30", heading);
        assert!(
            circling < 3.0 * still.max(0.5),
            "still {still:.2}°, circle30 {circling:.2}°"
        );
    }
}

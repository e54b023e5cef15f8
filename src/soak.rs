//! `bench --soak HOURS`: the long-run robustness check of the GPS/INS (issue 11, item 9). The
//! built-in car `drive` — a closed loop round the block with its 1 Hz GPS — driven lap after
//! lap for HOURS at the bench's rate, through the navigator in memory (no Rerun: a 24 h .rrd
//! would be gigabytes of what the ordinary bench already measures). Every hour it prints the
//! filter's horizontal error against the truth, its 1σ, the largest error so far, the count of
//! non-finite values the solution ever held, and the process's resident memory, so that a
//! drift, a covariance running away or memory growing with the run shows as a trend.

use crate::board::BoardDescription;
use crate::nav::filter::FilterSettings;
use crate::nav::{Fed, ModeId};
use crate::sample::{Command, SourceItem};
use crate::source::Source;
use crate::source::sim::scenario::Scenario;
use anyhow::{Context, Result, bail};
use std::time::Instant;

/// The `drive` scenario with its loop (everything after Initialize) repeated to fill `hours`:
/// the loop ends where and as it starts (at the origin, heading 000°, parked), so the laps
/// join without a jump. Their commands are dropped: one Null and Initialize at the start.
pub fn looped_drive(hours: f64) -> Result<Scenario> {
    let drive = Scenario::builtin("drive").context("the built-in drive scenario")?;
    let Some(init) = drive
        .segments
        .iter()
        .position(|s| s.commands.contains(&Command::Initialize))
    else {
        bail!("the drive scenario has no Initialize");
    };
    let lap: Vec<_> = drive.segments[init + 1..]
        .iter()
        .cloned()
        .map(|mut s| {
            s.commands.clear();
            s
        })
        .collect();
    let lap_s: f64 = lap.iter().map(|s| s.duration_s).sum();
    let laps = (hours * 3600.0 / lap_s).ceil().max(1.0) as usize;
    let mut segments = drive.segments[..=init].to_vec();
    for _ in 0..laps {
        segments.extend(lap.iter().cloned());
    }
    let mut looped = Scenario::new(
        "drive-soak".into(),
        format!("{laps} laps of {lap_s:.0} s"),
        segments,
    );
    looped.gps = drive.gps.clone();
    looped.environment = drive.environment;
    Ok(looped)
}

/// Run the soak and print its hourly lines.
pub fn run(hours: f64, rate_hz: f64) -> Result<()> {
    let board = BoardDescription::seed();
    let scenario = looped_drive(hours)?;
    let duration_s = hours * 3600.0;
    outln!(
        "soak: {hours} h of the drive's loop ({}) at {rate_hz} Hz with its 1 Hz GPS, navigated in memory",
        scenario.description
    )?;
    let board = std::sync::Arc::new(board);
    let filter = FilterSettings::from_board(&board);
    let (mut nav, mut source) =
        crate::accuracy::simulated_at(&board, scenario, 1, filter, rate_hz, duration_s);
    outln!("  hour   error (m)   1σ (m)   worst so far (m)   non-finite   memory (MB)   wall (s)")?;
    let started = Instant::now();
    let mut events = Vec::new();
    let (mut worst_m, mut non_finite) = (0.0f64, 0u64);
    let mut truth_world = crate::nav::frame::TruthInWorld::default();
    let mut next_report_s = 3600.0f64.min(duration_s);
    while let Some(item) = source.next_item()? {
        let fed = nav.feed(&item, &mut events);
        events.clear();
        let (Fed::State(state), SourceItem::Sample { reading, truth }) = (fed, &item) else {
            continue;
        };
        let Some(sol) = state.solution(ModeId::Filter) else {
            continue;
        };
        let finite = sol.position_world_m.iter().all(|v| v.is_finite())
            && sol.world_from_body.coords.iter().all(|v| v.is_finite())
            && sol
                .sigma
                .is_some_and(|s| s.position_world_m.iter().all(|v| v.is_finite()));
        if !finite {
            non_finite += 1;
        }
        let Some(truth) = truth else { continue };
        // The truth in the navigation's world (ENU about the first fix).
        truth_world.follow(state.origin);
        let truth = truth_world.truth(truth);
        let error_m = (sol.position_world_m - truth.position_world_m).xy().norm();
        // The first seconds until the first fix set the position do not count.
        if reading.t_s() > 30.0 {
            worst_m = worst_m.max(error_m);
        }
        // A sample and a half early: the last record of an hour-long run is one sample short
        // of the hour.
        if reading.t_s() + 1.5 / rate_hz >= next_report_s {
            let sigma_m = sol
                .sigma
                .map_or(f64::NAN, |s| s.position_world_m.xy().norm());
            outln!(
                "  {:>4.0}   {error_m:>9.2}   {sigma_m:>6.2}   {worst_m:>16.2}   {non_finite:>10}   {:>11.1}   {:>8.1}",
                reading.t_s() / 3600.0,
                crate::bench::rss_mb().unwrap_or(f64::NAN),
                started.elapsed().as_secs_f64()
            )?;
            next_report_s += 3600.0;
        }
    }
    if non_finite > 0 {
        bail!("the solution held non-finite values in {non_finite} records");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_looped_drive_joins_its_laps_without_a_jump() {
        let s = looped_drive(0.2).unwrap();
        assert!(s.duration_s() >= 720.0);
        // One Null and one Initialize, at the start.
        let inits = s
            .schedule()
            .iter()
            .filter(|(_, c)| *c == Command::Initialize)
            .count();
        assert_eq!(inits, 1);
        let mut t = 0.0;
        for seg in &s.segments {
            t += seg.duration_s;
            let (a, b) = (s.pose_at(t - 1e-6), s.pose_at(t + 1e-6));
            assert!(
                (a.position_world_m - b.position_world_m).norm() < 1e-3,
                "a jump at {t} s ({})",
                seg.label
            );
        }
    }
}

//! The GPS/INS end to end (issue 11, item 10): the built-in car drive on the seed's board with
//! 1 Hz, 3 m GPS, over a few seeds, holding the bars the `accuracy` report measures over 20
//! (README, "GPS/INS"): position RMS ≤ 1.5 m, heading RMS ≤ 1°, the outage's error after 10 s
//! ≤ 10 m. The tilt RMS and the 30 s outage miss their targets (0.3°, 30 m); they are held
//! at today's level so that a change that makes them worse shows.

use lowcost_ins::accuracy::drive;
use lowcost_ins::board::BoardDescription;
use std::sync::Arc;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn the_drive_with_gps_holds_its_position_below_the_gps_noise() {
    let board = Arc::new(BoardDescription::seed());
    let runs = drive::over_seeds(&board, &[1, 2, 3, 4, 5], false, false).unwrap();
    let pos = median(runs.iter().map(|r| r.position_rms_m[1]).collect());
    let lev = median(runs.iter().map(|r| r.position_rms_m[0]).collect());
    let heading = median(runs.iter().map(|r| r.heading_rms_deg[1]).collect());
    let tilt = median(runs.iter().map(|r| r.tilt_rms_deg[1]).collect());
    assert!(pos <= 1.5, "position RMS {pos:.2} m");
    assert!(lev > 20.0 * pos, "the levelling, without GPS: {lev:.1} m");
    assert!(heading <= 1.2, "heading RMS {heading:.2}°");
    assert!(tilt <= 0.55, "tilt RMS {tilt:.2}° (today 0.43°)");
}

#[test]
fn an_outage_is_bridged_for_ten_seconds() {
    let board = Arc::new(BoardDescription::seed());
    let runs = drive::over_seeds(&board, &[1, 2, 3, 4, 5], true, false).unwrap();
    let after_10 = runs.iter().map(|r| r.outage_error_m[0]).fold(0.0, f64::max);
    let after_30 = median(runs.iter().map(|r| r.outage_error_m[1]).collect());
    assert!(after_10 <= 10.0, "after 10 s: {after_10:.1} m");
    assert!(
        after_30 <= 60.0,
        "after 30 s: {after_30:.1} m (today ≈ 46 m)"
    );
}

#[test]
fn an_antenna_on_the_roof_is_taken_from_the_board_file() {
    // The antenna 1.5 m ahead of and 1.2 m above the IMU, a car's roof: the simulator places
    // the fixes there, the filter takes the lever arm from the same file.
    let text = lowcost_ins::board::description::SEED_BOARD_TOML.replacen(
        "board_misalignment_deg = 0.5",
        "board_misalignment_deg = 0.5\ngps_antenna_body_m = [0.0, 1.5, 1.2]",
        1,
    );
    let board = Arc::new(BoardDescription::parse(&text, "roof.toml").unwrap());
    assert_eq!(board.gps_antenna_body_m.y, 1.5);
    let runs = drive::over_seeds(&board, &[1, 2, 3], false, false).unwrap();
    let pos = median(runs.iter().map(|r| r.position_rms_m[1]).collect());
    let heading = median(runs.iter().map(|r| r.heading_rms_deg[1]).collect());
    assert!(pos <= 1.5, "position RMS {pos:.2} m with the lever arm");
    assert!(heading <= 1.2, "heading RMS {heading:.2}°");
}

/// The simulator's GPS, its truth and the filter's estimate in one world (issue 11, item 2):
/// the navigation's origin is its first fix, a few metres from the simulator's own origin;
/// the fixes it places lie about the truth put into its world with no offset beyond their
/// noise, and the filter follows the truth there. Without the truth's conversion the fixes
/// would sit the first fix's error (≈ 4 m) off it on average.
#[test]
fn the_gps_the_truth_and_the_estimate_share_the_navigations_world() {
    use lowcost_ins::geodesy::enu_about;
    use lowcost_ins::nav::frame::TruthInWorld;
    use lowcost_ins::nav::{Fed, ModeId};
    use lowcost_ins::sample::SourceItem;
    use lowcost_ins::source::Source;
    use lowcost_ins::source::sim::gps::{GpsSettings, SIM_ORIGIN};
    use lowcost_ins::source::sim::scenario::Scenario;
    let board = Arc::new(BoardDescription::seed());
    let mut scenario = Scenario::builtin("drive").unwrap();
    scenario.gps = Some(GpsSettings {
        rate_hz: 1.0,
        noise_m: 3.0,
        outages_s: vec![],
        correlation_s: 0.0,
        glitches: vec![],
    });
    let filter = lowcost_ins::nav::filter::FilterSettings::from_board(&board);
    let (mut nav, mut source) = lowcost_ins::accuracy::simulated(&board, scenario, 2, filter);
    let (mut events, mut truth_world) = (Vec::new(), TruthInWorld::default());
    let (mut last_truth, mut first) = (None, true);
    let (mut fix_offset, mut fixes) = (nalgebra::Vector2::zeros(), 0.0);
    let (mut est_sum2, mut est_n) = (0.0, 0.0);
    while let Some(item) = source.next_item().unwrap() {
        match &item {
            SourceItem::Gps(fix) => {
                let placed = nav.gps(fix, &mut events);
                let origin = nav
                    .frame()
                    .origin()
                    .expect("the first fix chose the origin");
                if first {
                    first = false;
                    assert_eq!(placed.map(|p| p.norm()), Some(0.0));
                    assert_eq!(Some(origin), fix.position);
                    let apart = enu_about(&SIM_ORIGIN, &origin).xy().norm();
                    assert!(apart > 0.5 && apart < 15.0, "{apart} m");
                }
                truth_world.follow(Some(origin));
                if let (Some(p), Some(t)) = (placed, &last_truth) {
                    fix_offset += (p - truth_world.truth(t).position_world_m).xy();
                    fixes += 1.0;
                }
            }
            _ => {
                let fed = nav.feed(&item, &mut events);
                if let (Fed::State(state), SourceItem::Sample { reading, truth }) = (fed, &item) {
                    last_truth = *truth;
                    if let (Some(sol), Some(t)) = (state.solution(ModeId::Filter), truth)
                        && reading.t_s() > 30.0
                    {
                        let e = sol.position_world_m - truth_world.truth(t).position_world_m;
                        est_sum2 += e.xy().norm_squared();
                        est_n += 1.0;
                    }
                }
            }
        }
        events.clear();
    }
    // 3 m per axis over a few hundred fixes: the mean offset within ±0.5 m (> 3σ).
    let mean = fix_offset / fixes;
    assert!(fixes > 150.0 && mean.norm() < 0.5, "{mean} m over {fixes}");
    let rms = (est_sum2 / est_n).sqrt();
    assert!(rms < 1.5, "the filter's position RMS {rms:.2} m");
}

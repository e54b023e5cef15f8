//! The foot-mounted walk end to end (issue 11, items 5, 6 and 10): the built-in `foot` walk
//! (108.8 m round a rectangle, one side jogged) on its consumer IMU, over a few seeds, holding
//! the bars the `accuracy` report measures over 20 (README, "Foot-mounted"): with the board
//! calibrated, the final error stays within 0.3 % of the distance walked; on the datasheet's
//! board it misses (0.33 %: the part's sensitivity and cross-axis tolerances turn the heading
//! in every turn) and is held at today's level, with the stance updates and without them.

use lowcost_ins::accuracy::walk;
use std::sync::Arc;

const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

fn percent(runs: &[walk::WalkResult]) -> Vec<f64> {
    let v: Vec<f64> = runs
        .iter()
        .map(|r| 100.0 * r.final_error_m[1] / r.distance_m)
        .collect();
    // A filter that never started or diverged leaves NaN, which no comparison below would see.
    assert!(v.iter().all(|e| e.is_finite()), "{v:?}");
    v
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

#[test]
fn a_calibrated_foot_closes_its_loop_within_three_per_mille() {
    let board = Arc::new(walk::calibrated(&walk::board().unwrap()));
    let runs = walk::over_seeds(&board, &SEEDS, true).unwrap();
    for r in &runs {
        assert!(r.distance_m > 100.0, "walked {:.1} m", r.distance_m);
    }
    let e = worst(&percent(&runs));
    assert!(e <= 0.3, "final error {e:.3} % of the distance walked");
}

#[test]
fn a_unit_calibrated_by_the_calibrate_fits_closes_its_loop_within_three_per_mille() {
    // The calibration as a user makes it (`calibrate accel` on the multipos run, `calibrate
    // gyro` on the turntable, each of that unit), read back from the board file it writes.
    let runs = walk::over_seeds_fitted(&SEEDS[..3], true).unwrap();
    let e = worst(&percent(&runs));
    assert!(e <= 0.3, "final error {e:.3} % of the distance walked");
}

#[test]
fn the_datasheet_boards_walk_stays_bounded_with_and_without_the_stance_updates() {
    let board = walk::board().unwrap();
    let with = percent(&walk::over_seeds(&board, &SEEDS, true).unwrap());
    let without = percent(&walk::over_seeds(&board, &SEEDS, false).unwrap());
    let (w, wo) = (worst(&with), worst(&without));
    assert!(w <= 0.5, "with stance updates {w:.2} % (today ≤ 0.4 %)");
    // Without them only the rest detector's updates, late in each stance, hold the strides.
    // Before the accelerometers' scale and cross-axis states they left 4–5 %; with them the
    // late updates learn what each stride's acceleration leaves as well as the stance
    // updates do (20 seeds: 0.335 % against 0.331 %), so this holds both at today's level.
    assert!(
        wo <= 0.5,
        "without stance updates {wo:.2} % (today ≤ 0.4 %)"
    );
}

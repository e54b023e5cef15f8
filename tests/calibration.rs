//! The calibration end to end (issue 12, items 1, 2 and 5): simulated board units calibrated
//! as a user would (`calibrate accel`, `gyro`, `temperature`), the fits checked against the
//! units' truth, and the refusals a user meets with data that cannot determine a fit.

use lowcost_ins::app::board;
use lowcost_ins::calibrate::check;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lowcost-ins"))
}

/// Run the program; (success, stdout, stderr).
fn run(args: &[&str]) -> (bool, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn simulated_units_are_recovered_within_their_stated_uncertainty() {
    let base = board(None).unwrap();
    // Ten units, as `calibrate check --seeds 10` (README, "Calibration"): the chamber target
    // is on the median over units.
    let seeds: Vec<u64> = (1..=10).collect();
    let checks =
        lowcost_ins::drift::in_parallel(&seeds, |seed| check::check_unit(&base, seed)).unwrap();
    let (mut tilt_before, mut tilt_after) = (Vec::new(), Vec::new());
    let mut ratios: [Vec<f64>; 6] = Default::default();
    let mut in_sample: [Vec<f64>; 6] = Default::default();
    for c in &checks {
        let seed = c.seed;
        tilt_before.push(c.table4_before.0);
        tilt_after.push(c.table4_after.0);
        // Every accelerometer figure within 3 σ (the zero's σ with the bias wander in it).
        assert!(
            c.accel_worst_sigma < 3.0,
            "seed {seed}: accel {:.2} σ",
            c.accel_worst_sigma
        );
        // Gyros: the zero drifts with the board's warm-up during the table run, which the
        // fit's σ does not see; 5 σ.
        assert!(
            c.gyro_worst_sigma < 5.0,
            "seed {seed}: gyro {:.2} σ",
            c.gyro_worst_sigma
        );
        // The chamber models, fitted on the calibration profile (`chambercal`) and measured
        // on the seed's own chamber run, follow the true temperature effect of every sensor
        // of every unit at least 4× better than no model (a unit whose accelerometer has a
        // small temperature effect keeps the same absolute residual of its wander).
        for (k, &ratio) in c.chamber_ratio.iter().enumerate() {
            assert!(
                ratio > 4.0,
                "seed {seed}: chamber ×{ratio:.1} on channel {k}"
            );
            ratios[k].push(ratio);
            in_sample[k].push(c.chamber_in_sample_ratio[k]);
        }
        assert!(c.table4_after.0.is_finite() && c.table4_after.1.is_finite());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
    };
    for k in 0..6 {
        // Issue 12's target, on the median over the units: every sensor's residual at least
        // 10× below its uncompensated temperature effect.
        let m = median(&mut ratios[k]);
        assert!(m >= 10.0, "channel {k}: median ×{m:.1} of {:?}", ratios[k]);
        // What the profile is for: fitted on the seed's two-hour staircase itself, the
        // accelerometers' models keep several times more of their 5.8 mg wander (README,
        // "Calibration").
        if k < 3 {
            let own = median(&mut in_sample[k]);
            assert!(
                m > 2.0 * own,
                "channel {k}: cycles ×{m:.1}, the seed's run itself ×{own:.1}"
            );
        }
    }
    // On these units the calibration lowers Table 4's median static tilt (by little: the
    // gyros' in-run wander dominates it, see README, "Calibration"); a calibration that made
    // the drift worse would fail here.
    let (before, after) = (median(&mut tilt_before), median(&mut tilt_after));
    assert!(
        after < before,
        "Table 4 median tilt over seeds 1–10: {before:.2}° → {after:.2}°"
    );
}

#[test]
fn a_recording_made_with_a_calibrated_board_reads_with_its_later_calibration() {
    let dir = std::env::temp_dir().join(format!("lowcost-cal-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (ok, _, err) = run(&[
        "calibrate",
        "accel",
        "--scenario",
        "multipos",
        "--seed",
        "3",
        "--rate",
        "150",
        "--board-out",
        &p("a.toml"),
    ]);
    assert!(ok, "{err}");
    // A rate-table run recorded with the accelerometer-calibrated board, fitted from the
    // recording, then read again with the file that gained the gyro table.
    let (ok, _, err) = run(&[
        "record",
        &p("tt.lcr"),
        "--scenario",
        "turntable",
        "--seed",
        "3",
        "--board",
        &p("a.toml"),
    ]);
    assert!(ok, "{err}");
    let (ok, out, err) = run(&[
        "calibrate",
        "gyro",
        &p("tt.lcr"),
        "--board",
        &p("a.toml"),
        "--board-out",
        &p("ag.toml"),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("windows of known rate"), "{out}");
    let (ok, _, err) = run(&["calibrate", "gyro", &p("tt.lcr"), "--board", &p("ag.toml")]);
    assert!(ok, "{err}");
    let (ok, _, err) = run(&[
        "replay",
        &p("tt.lcr"),
        "--board",
        &p("ag.toml"),
        "--save",
        &p("r.rrd"),
    ]);
    assert!(ok, "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_three_fits_chain_into_one_board_file_the_navigation_reads() {
    let dir = std::env::temp_dir().join(format!("lowcost-cal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a = dir.join("a.toml");
    let g = dir.join("g.toml");
    let t = dir.join("t.toml");
    let (ok, out, err) = run(&[
        "calibrate",
        "accel",
        "--scenario",
        "multipos",
        "--seed",
        "4",
        "--rate",
        "150",
        "--board-out",
        a.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("18 still windows"), "{out}");
    let (ok, out, err) = run(&[
        "calibrate",
        "gyro",
        "--scenario",
        "turntable",
        "--seed",
        "4",
        "--board",
        a.to_str().unwrap(),
        "--board-out",
        g.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("windows of known rate"), "{out}");
    let (ok, out, err) = run(&[
        "calibrate",
        "temperature",
        "--scenario",
        "chamber",
        "--rate",
        "10",
        "--seed",
        "4",
        "--board",
        g.to_str().unwrap(),
        "--board-out",
        t.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // One staircase is one passage through the span: the report says the fit is thin.
    assert!(out.contains("crossed its span 1 time(s)"), "{out}");
    let text = std::fs::read_to_string(&t).unwrap();
    for table in [
        "[calibration.accel]",
        "[calibration.gyro]",
        "[calibration.temperature.wx]",
    ] {
        assert_eq!(text.matches(table).count(), 1, "{table} in\n{text}");
    }
    let cal = lowcost_ins::board::BoardDescription::load(&t)
        .unwrap()
        .spec
        .calibration;
    assert!(cal.accel.is_some() && cal.gyro.is_some() && cal.uses_temperature_rate());
    assert_eq!(cal.sim_seed, Some(4));
    // The navigation runs with it on its unit, and refuses it on another.
    let rrd = dir.join("run.rrd");
    let (ok, _, err) = run(&[
        "--scenario",
        "still",
        "--duration",
        "30",
        "--seed",
        "4",
        "--board",
        t.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = run(&[
        "--scenario",
        "still",
        "--duration",
        "30",
        "--seed",
        "5",
        "--board",
        t.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("fitted on the simulated unit of seed 4"),
        "{err}"
    );
    // The reports that simulate many units refuse one unit's calibration.
    let (ok, _, err) = run(&["drift", "--seeds", "2", "--board", t.to_str().unwrap()]);
    assert!(!ok && err.contains("simulates many"), "{err}");
    // A board file whose description changed after the calibration is refused.
    let edited = text.replacen("gain = 2.2 ", "gain = 2.3 ", 1);
    assert_ne!(edited, text);
    let e = dir.join("edited.toml");
    std::fs::write(&e, edited).unwrap();
    let (ok, _, err) = run(&[
        "--scenario",
        "still",
        "--seed",
        "4",
        "--board",
        e.to_str().unwrap(),
        "--duration",
        "5",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("the board changed after the calibration"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_calibration_profile_finds_the_env05_lag_and_writes_it_for_the_navigation() {
    let dir = std::env::temp_dir().join(format!("lowcost-cal-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let t = dir.join("t.toml");
    let (ok, out, err) = run(&[
        "calibrate",
        "temperature",
        "--scenario",
        "chambercal",
        "--rate",
        "1",
        "--seed",
        "2",
        "--board-out",
        t.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // Sixteen passages: no thin-fit note.
    assert!(!out.contains("crossed its span"), "{out}");
    // The ENV05 (wz) trails the board by the simulator's 100 s; the fit finds it within
    // a fifth, and leaves the accelerometers, glued to the board, without a lag.
    let cal = lowcost_ins::board::BoardDescription::load(&t)
        .unwrap()
        .spec
        .calibration;
    let lag = |k: usize| cal.temperature[k].as_ref().unwrap().lag_s;
    assert!((lag(5) - 100.0).abs() < 20.0, "wz lag {} s\n{out}", lag(5));
    for k in 0..3 {
        assert_eq!(lag(k), 0.0, "channel {k}\n{out}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recording_made_on_another_board_refuses_the_calibration() {
    let dir = std::env::temp_dir().join(format!("lowcost-cal-wrong-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a = dir.join("a.toml");
    let (ok, _, err) = run(&[
        "calibrate",
        "accel",
        "--scenario",
        "multipos",
        "--seed",
        "2",
        "--rate",
        "150",
        "--board-out",
        a.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // A 3 s still recording of one unit (`--seed`, and `--board` where given), and its replay
    // with the calibration: the replay's stderr, which must be a refusal.
    let refusal = |name: &str, seed: &str, board: &[&str]| {
        let rec = dir.join(name);
        let rec = rec.to_str().unwrap();
        let still = [
            "record",
            rec,
            "--scenario",
            "still",
            "--duration",
            "3",
            "--seed",
            seed,
        ];
        let (ok, _, err) = run(&[&still[..], board].concat());
        assert!(ok, "{err}");
        let save = dir.join("r.rrd");
        let (ok, _, err) = run(&[
            "replay",
            rec,
            "--board",
            a.to_str().unwrap(),
            "--save",
            save.to_str().unwrap(),
        ]);
        assert!(!ok, "{name} replayed with the calibration: {err}");
        err
    };
    // A recording of the consumer IMU, replayed with the seed board's calibration.
    let err = refusal("icm.lcr", "2", &["--board", "icm42688"]);
    assert!(err.contains("another board's calibration"), "{err}");
    // The same seed board's recording of another unit.
    let err = refusal("seed3.lcr", "3", &[]);
    assert!(err.contains("fitted on seed 2"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn data_that_cannot_determine_a_fit_is_refused_with_the_reason() {
    // A board that only ever lay level: no scale from offset.
    let (ok, _, err) = run(&["calibrate", "accel", "--scenario", "still", "--rate", "100"]);
    assert!(!ok, "accepted a level-only recording");
    assert!(
        err.contains("still windows found") || err.contains("never turn"),
        "{err}"
    );
    // A board that never rests long enough: too few windows.
    let (ok, _, err) = run(&[
        "calibrate",
        "accel",
        "--scenario",
        "circle70",
        "--rate",
        "100",
    ]);
    assert!(!ok && err.contains("orientations"), "{err}");
    // A room-temperature run: no temperature span.
    let (ok, _, err) = run(&[
        "calibrate",
        "temperature",
        "--scenario",
        "still",
        "--rate",
        "10",
        "--duration",
        "900",
    ]);
    assert!(!ok && err.contains("spans"), "{err}");
    // A recording that is not the table's.
    let (ok, _, err) = run(&[
        "calibrate",
        "gyro",
        "--scenario",
        "multipos",
        "--rate",
        "100",
    ]);
    assert!(
        !ok && (err.contains("ends at")
            || err.contains("should turn")
            || err.contains("never settles")),
        "{err}"
    );
    // Nothing to read.
    let (ok, _, err) = run(&["calibrate", "accel"]);
    assert!(
        !ok && err.contains("required arguments were not provided: <FILE|--scenario"),
        "{err}"
    );
}

#[test]
fn a_log_with_nan_samples_names_the_line_it_skips() {
    let dir = std::env::temp_dir().join(format!("lowcost-cal-nan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("imu.csv");
    let mut text = String::from("t,gx,gy,gz,ax,ay,az\n");
    for i in 0..200 {
        let az = if i == 57 {
            "nan".to_string()
        } else {
            "9.81".to_string()
        };
        text.push_str(&format!("{:.3},0,0,0,0,0,{az}\n", i as f64 * 0.01));
    }
    std::fs::write(&log, text).unwrap();
    let (ok, _, err) = run(&[
        "calibrate",
        "accel",
        log.to_str().unwrap(),
        "--columns",
        "time=1:s,gyro=2..4:rad/s,accel=5..7:m/s2,skip=1",
    ]);
    // The import skips the line and says so, naming it (a counted skip: the rest of the log
    // is good); the fit then refuses a level board's log as it would any other.
    assert!(!ok, "fitted a level board's log");
    assert!(err.contains("imu.csv:59: NaN in accel z"), "{err}");
    assert!(
        err.contains("skipped 1 line(s) (1 NaN or infinite)"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_imu_in_si_units_is_calibrated_from_its_log_and_navigated_with_the_tables() {
    use lowcost_ins::cli::{LayoutArgs, SeriesArgs};
    use lowcost_ins::series::Series;
    let dir = std::env::temp_dir().join(format!("lowcost-cal-si-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    // The simulated board's multi-position run written as another IMU's CSV log (SI units).
    let s = Series::load(&SeriesArgs {
        file: None,
        layout: LayoutArgs {
            preset: None,
            columns: None,
        },
        scenario: Some("multipos".into()),
        rate: 100.0,
        duration: None,
        seed: 5,
        board: None,
    })
    .unwrap();
    let mut csv = String::from("t,gx,gy,gz,ax,ay,az,temp\n");
    for i in 0..s.len() {
        let (w, a) = (s.gyro_rad_s[i], s.accel_m_s2[i]);
        csv.push_str(&format!(
            "{:.4},{:.7},{:.7},{:.7},{:.6},{:.6},{:.6},{:.3}\n",
            s.t_s[i], w.x, w.y, w.z, a.x, a.y, a.z, s.temp_c[i]
        ));
    }
    std::fs::write(p("imu.csv"), csv).unwrap();
    let columns = "time=1:s,gyro=2..4:rad/s,accel=5..7:m/s2,temp=8,skip=1";
    let (ok, out, err) = run(&[
        "calibrate",
        "accel",
        &p("imu.csv"),
        "--columns",
        columns,
        "--board-out",
        &p("cal.toml"),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("18 still windows"), "{out}");
    let text = std::fs::read_to_string(p("cal.toml")).unwrap();
    assert!(
        text.contains("board_hash = \"none: an IMU in SI units\""),
        "{text}"
    );
    // The import applies it; a board file would not take it.
    let (ok, _, err) = run(&[
        "import",
        &p("imu.csv"),
        "--columns",
        columns,
        "--calibration",
        &p("cal.toml"),
        "--save",
        &p("x.rrd"),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = run(&[
        "--scenario",
        "still",
        "--duration",
        "5",
        "--board",
        &p("cal.toml"),
        "--save",
        &p("y.rrd"),
    ]);
    assert!(!ok, "a board run took an SI calibration");
    assert!(err.contains("cal.toml"), "{err}");
    // And the calibration makes the log's gravity the right length in every orientation.
    let cal = lowcost_ins::board::calibration::load_si_calibration(&dir.join("cal.toml")).unwrap();
    let a = cal.accel.unwrap();
    let w = lowcost_ins::calibrate::windows::still_windows(&s);
    let spread = |f: &dyn Fn(&nalgebra::Vector3<f64>) -> f64| {
        w.iter()
            .map(|w| (f(&w.accel_mean_m_s2) - 9.80665).abs())
            .fold(0.0, f64::max)
    };
    let before = spread(&|m| m.norm());
    let after = spread(&|m| a.apply(m).norm());
    assert!(
        after < before / 10.0,
        "|f| − g: {before:.4} → {after:.4} m/s²"
    );
    std::fs::remove_dir_all(&dir).ok();
}

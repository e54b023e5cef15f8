//! End-to-end tests of the main job as a user runs it: the binary writes a .rrd, and the file is
//! read back through Rerun's own decoder and checked entity by entity.

mod common;

use common::export_rows;
use lowcost_ins::nav::ModeId;
use lowcost_ins::viz::paths;
use re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_lowcost-ins");

/// What one entity holds on the `sensor_time` timeline (static rows have no time).
#[derive(Default, Debug)]
struct EntityData {
    rows: usize,
    /// Rows of each chunk, in the file's order.
    chunk_rows: Vec<usize>,
    times_s: Vec<f64>,
    scalars: Vec<Vec<f64>>,
    texts: Vec<String>,
    /// Components logged on the entity, e.g. "LineStrips2D:colors".
    components: std::collections::BTreeSet<String>,
}

#[derive(Default, Debug)]
struct Recording {
    entities: HashMap<String, EntityData>,
    blueprint_messages: usize,
}

impl Recording {
    fn entity(&self, path: &str) -> &EntityData {
        self.entities.get(path).unwrap_or_else(|| {
            panic!(
                "no entity {path}; have {:?}",
                self.entities.keys().collect::<Vec<_>>()
            )
        })
    }
    fn paths_under(&self, prefix: &str) -> Vec<&String> {
        self.entities
            .keys()
            .filter(|k| k.starts_with(prefix))
            .collect()
    }
}

fn decode(path: &Path) -> Recording {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut rec = Recording::default();
    let scalars_id = rerun::Scalars::descriptor_scalars().component;
    let text_id = rerun::TextLog::descriptor_text().component;
    let label_id = rerun::Points2D::descriptor_labels().component;
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.expect("the .rrd decodes without error");
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.kind() == rerun::StoreKind::Blueprint {
            rec.blueprint_messages += 1;
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).expect("chunk");
        let path = chunk.entity_path().to_string();
        let path = path.trim_start_matches('/').to_string();
        let e = rec.entities.entry(path).or_default();
        e.rows += chunk.num_rows();
        e.chunk_rows.push(chunk.num_rows());
        e.components.extend(
            chunk
                .component_descriptors()
                .map(|d| d.component.to_string()),
        );
        if let Some(t) = chunk.timelines().get(&paths::TIMELINE.into()) {
            e.times_s
                .extend(t.times_raw().iter().map(|&ns| ns as f64 * 1e-9));
        }
        e.scalars
            .extend(chunk.iter_slices::<f64>(scalars_id).map(|s| s.to_vec()));
        for id in [text_id, label_id] {
            e.texts.extend(
                chunk
                    .iter_slices::<String>(id)
                    .flat_map(|v| v.into_iter().map(|s| s.to_string())),
            );
        }
    }
    rec
}

fn run(args: &[&str], dir: &Path) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        // No viewer may be found or spawned by accident (not even one the developer has open):
        // the tests are about files.
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env(
            lowcost_ins::viz::sink::VIEWER_URL_ENV,
            "rerun+http://127.0.0.1:9/proxy",
        )
        .output()
        .expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn default_run() -> &'static (tempfile::TempDir, PathBuf, String) {
    static RUN: std::sync::OnceLock<(tempfile::TempDir, PathBuf, String)> =
        std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        // Exactly the README's main job, with no screen: it must pick ins.rrd by itself.
        let out = run(&[], dir.path());
        assert!(out.status.success(), "main job failed: {}", stderr(&out));
        let path = dir.path().join("ins.rrd");
        (dir, path, stderr(&out))
    })
}

#[test]
fn main_job_without_a_screen_writes_ins_rrd_and_says_how_to_open_it() {
    let (dir, path, err) = default_run();
    assert!(path.is_file());
    assert!(err.contains("rerun ins.rrd"), "{err}");
    // It says why it chose a file.
    assert!(
        err.contains("no viewer listening at") && err.contains("no screen"),
        "{err}"
    );
    // No temporary left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("ins.rrd")]);
}

#[test]
fn every_raw_channel_is_there_at_the_full_rate_in_ticks_and_si() {
    let rec = decode(&default_run().1);
    // 124 s at 300 Hz.
    let n = 124 * 300;
    for entity in [
        paths::RAW_TICKS,
        paths::RAW_ACCEL,
        paths::RAW_GYRO,
        paths::RAW_TEMP,
    ] {
        let e = rec.entity(entity);
        assert_eq!(e.scalars.len(), n, "{entity}");
        assert_eq!(e.times_s.len(), n, "{entity}");
    }
    let ticks = &rec.entity(paths::RAW_TICKS).scalars;
    assert!(ticks.iter().all(|r| {
        r.len() == 7
            && r.iter()
                .all(|&t| (0.0..=4095.0).contains(&t) && t.fract() == 0.0)
    }));
    // At rest before the motion: az near 2.5 V + 0.22 V = 2228 ticks, gyros near 2048.
    let az = ticks[100][2];
    assert!((2200.0..2260.0).contains(&az), "az at rest {az}");
    let accel = &rec.entity(paths::RAW_ACCEL).scalars;
    assert!(
        accel
            .iter()
            .all(|a| a.iter().all(|v| v.abs() < 10.0 * 9.81))
    );
    let gyro = &rec.entity(paths::RAW_GYRO).scalars;
    let max_rate = gyro.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    // The ±70° swings with a 6 s period reach 73 °/s.
    assert!((1.0..2.0).contains(&max_rate), "max rate {max_rate} rad/s");
    let temp = &rec.entity(paths::RAW_TEMP).scalars;
    // A 25 °C room, the board 4 °C warmer from its own power, fluctuating by a fraction of a
    // degree with the duct's air.
    let (lo, hi) = temp
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), t| (l.min(t[0]), h.max(t[0])));
    assert!(
        lo > 26.0 && hi < 32.0 && hi - lo < 1.5,
        "board temperature {lo:.2}..{hi:.2} °C"
    );
    // Sensor time runs at the sample rate.
    let t = &rec.entity(paths::RAW_TICKS).times_s;
    let mut sorted = t.clone();
    sorted.sort_by(f64::total_cmp);
    assert!((sorted[1] - sorted[0] - 1.0 / 300.0).abs() < 1e-6);
}

#[test]
fn cockpit_and_3d_are_logged_at_display_rate_with_a_stored_layout() {
    let rec = decode(&default_run().1);
    let frames = 124 * 30;
    for entity in [
        paths::HORIZON_SKY,
        paths::HORIZON_GROUND,
        paths::HORIZON_SYMBOLS,
        paths::HORIZON_LABELS,
        paths::COMPASS_CARD,
        paths::COMPASS_READOUT,
        paths::FOLLOW,
        paths::BOARD,
        paths::TRUE_BOARD,
        paths::ATTITUDE_BOARD,
        paths::ATTITUDE_TRUE_BOARD,
    ] {
        let rows = rec.entity(entity).rows;
        assert!(
            rows.abs_diff(frames) <= 2,
            "{entity}: {rows} rows, expected {frames}"
        );
    }
    for entity in [
        paths::HORIZON_STATIC,
        paths::COMPASS_STATIC,
        paths::BOARD_BOX,
        paths::TRUE_BOARD_BOX,
        paths::POSITION_SIGMA,
        paths::ATTITUDE_ROSE,
        paths::ATTITUDE_BOARD_BOX,
        paths::ATTITUDE_TRUE_BOARD_BOX,
    ] {
        assert!(rec.entity(entity).rows >= 1, "{entity}");
    }
    // The paths: finished 10 s segments plus a head, both estimated and true.
    let levelling_path = paths::mode_world_path(ModeId::Levelling);
    let filter_path = paths::mode_world_path(ModeId::Filter);
    for prefix in [
        levelling_path.as_str(),
        filter_path.as_str(),
        paths::PATH_TRUE,
    ] {
        let segs = rec.paths_under(&format!("{prefix}/seg")).len();
        assert!((9..=11).contains(&segs), "{prefix}: {segs} segments");
        assert!(rec.entities.contains_key(&format!("{prefix}/head")));
    }
    // The horizon readout follows the attitude: some frame shows a right bank beyond 60°.
    let labels = &rec.entity(paths::HORIZON_LABELS).texts;
    let steep = labels
        .iter()
        .filter_map(|l| l.strip_prefix("BANK "))
        .filter_map(|l| l.split('°').next())
        .filter_map(|v| v.trim().parse::<f64>().ok());
    assert!(steep.fold(0.0, f64::max) > 60.0);
    assert!(
        rec.entity(paths::COMPASS_READOUT)
            .texts
            .iter()
            .any(|t| t.starts_with("HDG 090°"))
    );
    assert!(
        rec.blueprint_messages > 0,
        "no blueprint stored in the recording"
    );
}

/// A file gets one chunk per entity every 10 s of sensor time, sooner where the raw channels
/// reach 4096 rows (`viz::logger::FILE_FLUSH_INTERVAL_S`): few chunks, none too long for the
/// viewer's store.
#[test]
fn a_file_holds_ten_second_chunks_of_at_most_4096_rows() {
    // The main job: 124 s at 300 Hz, chunks of 3000 records and the sample or two the flush
    // waits for (and a short one where a command flushes first, to keep the order).
    let rec = decode(&default_run().1);
    let raw = &rec.entity(paths::RAW_ACCEL).chunk_rows;
    assert!(
        (12..=15).contains(&raw.len()) && raw.iter().all(|&n| n <= 3005),
        "{raw:?}"
    );
    let bank = &rec
        .entity(&paths::mode_path(ModeId::Filter, paths::BANK))
        .chunk_rows;
    assert!((12..=15).contains(&bank.len()), "{bank:?}");
    // At 2000 Hz the rows bound it: 2 s chunks.
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        &["--rate", "2000", "--duration", "12", "--save", "fast.rrd"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let rec = decode(&dir.path().join("fast.rrd"));
    let raw = &rec.entity(paths::RAW_ACCEL).chunk_rows;
    assert!(
        raw.iter().all(|&n| n <= 4096) && (24_000..=24_001).contains(&raw.iter().sum::<usize>()),
        "{raw:?}"
    );
}

#[test]
fn events_record_the_cockpit_buttons() {
    let rec = decode(&default_run().1);
    let texts = &rec.entity(paths::EVENTS).texts;
    for needle in [
        "source: simulated sensor board",
        "Null: averaging started",
        "Null: averaged 5400 records",
        "Initialize",
        "Feedback (gravity levelling) on",
    ] {
        assert!(
            texts.iter().any(|t| t.contains(needle)),
            "no event '{needle}' in {texts:?}"
        );
    }
}

/// Largest error of a mode's angle (`paths::BANK`, …) against the truth after `from_s`, deg.
fn max_error_after(rec: &Recording, mode: ModeId, leaf: &str, from_s: f64) -> f64 {
    let est = rec.entity(&paths::mode_path(mode, leaf));
    let truth = rec.entity(&paths::truth_path(leaf));
    assert_eq!(
        est.times_s, truth.times_s,
        "{leaf}: estimate and truth share the frames"
    );
    est.times_s
        .iter()
        .zip(est.scalars.iter().zip(&truth.scalars))
        .filter(|(t, _)| **t >= from_s)
        .map(|(_, (e, t))| (e[0] - t[0]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn with_feedback_bank_and_pitch_stay_close_to_the_truth_at_rest() {
    let rec = decode(&default_run().1);
    // The last 20 s are rest (after 104 s), 85 s after Initialize; the levelling has had 5 s.
    const BOUND_DEG: f64 = 1.0;
    for entity in [paths::BANK, paths::PITCH] {
        let err = max_error_after(&rec, ModeId::Levelling, entity, 109.0);
        assert!(
            err < BOUND_DEG,
            "{entity}: {err:.3}° from the truth at rest"
        );
    }
}

#[test]
fn without_feedback_the_attitude_drifts_further() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["--feedback", "off", "--save", "off.rrd"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let off = decode(&dir.path().join("off.rrd"));
    let on = decode(&default_run().1);
    let tilt = |r: &Recording| {
        max_error_after(r, ModeId::Levelling, paths::BANK, 109.0).max(max_error_after(
            r,
            ModeId::Levelling,
            paths::PITCH,
            109.0,
        ))
    };
    assert!(
        !off.entity(paths::EVENTS)
            .texts
            .iter()
            .any(|t| t.contains("levelling) on"))
    );
    assert!(
        tilt(&off) > tilt(&on),
        "off {:.3}° vs on {:.3}°",
        tilt(&off),
        tilt(&on)
    );
    // Levelling cannot see the heading and must not turn it: at rest after the swings, the
    // heading error with feedback is the gyros' own, as without.
    let heading = |r: &Recording| max_error_after(r, ModeId::Levelling, paths::HEADING, 109.0);
    assert!(
        heading(&on) < heading(&off) + 1.0,
        "heading error at rest: on {:.2}°, off {:.2}°",
        heading(&on),
        heading(&off)
    );
}

#[test]
fn same_seed_same_content_other_seed_other_noise() {
    let dir = tempfile::tempdir().unwrap();
    for (name, seed) in [("a.rrd", "7"), ("b.rrd", "7"), ("c.rrd", "8")] {
        let out = run(
            &["--duration", "25", "--seed", seed, "--save", name],
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let [a, b, c] = ["a.rrd", "b.rrd", "c.rrd"].map(|n| decode(&dir.path().join(n)));
    let mut names: Vec<_> = a.entities.keys().collect();
    names.sort();
    // Chunks may be written in another order from run to run (Rerun batches per entity on its
    // own thread); the content is compared as rows sorted by time.
    let sorted = |e: &EntityData| {
        let mut rows: Vec<(f64, String)> = (0..e.times_s.len())
            .map(|i| {
                (
                    e.times_s[i],
                    format!("{:?} {:?}", e.scalars.get(i), e.texts.get(i)),
                )
            })
            .collect();
        rows.sort_by(|x, y| x.0.total_cmp(&y.0).then_with(|| x.1.cmp(&y.1)));
        rows
    };
    for name in names {
        let (ea, eb) = (a.entity(name), b.entity(name));
        assert_eq!(ea.rows, eb.rows, "{name}");
        assert_eq!(sorted(ea), sorted(eb), "{name}");
    }
    assert_ne!(
        a.entity(paths::RAW_TICKS).scalars,
        c.entity(paths::RAW_TICKS).scalars
    );
}

#[test]
fn the_euler_mechanisation_reports_its_singularity_and_the_quaternion_does_not() {
    let dir = tempfile::tempdir().unwrap();
    for (name, attitude) in [("euler.rrd", "euler"), ("quat.rrd", "quaternion")] {
        let out = run(
            &[
                "--scenario",
                "loop",
                "--attitude",
                attitude,
                "--rate",
                "150",
                "--save",
                name,
            ],
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    let singular = |n: &str| {
        decode(&dir.path().join(n))
            .entity(paths::EVENTS)
            .texts
            .iter()
            .any(|t| t.contains("singular"))
    };
    assert!(singular("euler.rrd"));
    assert!(!singular("quat.rrd"));
    // Through the vertical and back the quaternion keeps bank and pitch near the truth.
    let quat = decode(&dir.path().join("quat.rrd"));
    let err = max_error_after(&quat, ModeId::Levelling, paths::PITCH, 40.0);
    assert!(err < 2.0, "pitch error after the loop: {err:.2}°");
}

#[test]
fn bad_arguments_fail_in_one_line_without_writing_anything() {
    let dir = tempfile::tempdir().unwrap();
    // Inputs that are not what `import` reads, kept apart from the run's directory.
    let inputs = tempfile::tempdir().unwrap();
    let empty = inputs.path().join("empty.csv");
    std::fs::write(&empty, "").unwrap();
    let raw = inputs.path().join("run.lcr");
    std::fs::write(&raw, b"LCINSREC\x01\x00rest of a recording").unwrap();
    let folder = inputs.path().join("folder");
    std::fs::create_dir(&folder).unwrap();
    let (empty, raw, folder) = (
        empty.to_str().unwrap(),
        raw.to_str().unwrap(),
        folder.to_str().unwrap(),
    );
    let cases: &[(&[&str], &str)] = &[
        (&["import", empty], "is empty: there is nothing to import"),
        (&["import", raw], "is a raw recording of this program"),
        (
            &["import", folder],
            "is a directory, but not a gnss-ins-sim one",
        ),
        (&["replay", folder], "is a directory, not a recording"),
        (
            &[
                "record",
                raw,
                "--serial",
                "/dev/nothere0",
                "--preset",
                "xio",
            ],
            "so it is not written over",
        ),
        (
            &[
                "serial",
                "/dev/nothere0",
                "--preset",
                "xio",
                "--record",
                raw,
            ],
            "so it is not written over",
        ),
        (
            &["import", folder, "--preset", "xio", "--save", "x.rrd"],
            "is a directory; a mapping reads one file",
        ),
        (&["--rate", "0"], "outside the recorder's range"),
        (&["--rate", "-3"], "outside the recorder's range"),
        (&["--rate", "2001"], "outside the recorder's range"),
        (
            &["--scenario", "moon"],
            "unknown scenario 'moon' (built-in: demo, still, loop, circle30, circle70, swing30, swing70, chamber, walk, drive",
        ),
        (
            &["--save", "/nonexistent-dir/x.rrd"],
            "cannot write /nonexistent-dir/x.rrd",
        ),
        (
            &["--connect", "rerun+http://127.0.0.1:9/proxy"],
            "no Rerun viewer answers",
        ),
        (&["--spawn"], "--spawn needs a screen"),
        (
            &["--save", "same.rrd", "--export", "same.rrd"],
            "both name same.rrd",
        ),
        (&["replay"], "required arguments were not provided: <FILE>"),
        (&["--export-rate", "10"], "--export <FILE.csv>"),
        (&["import", "nothere.csv"], "nothere.csv: no such file"),
        (
            &["record", "r.lcr", "--preset", "xio"],
            "required arguments were not provided: --serial <PORT>",
        ),
        (
            &[
                "record",
                "r.lcr",
                "--serial",
                "/dev/nothere0",
                "--scenario",
                "loop",
            ],
            "the argument '--serial <PORT>' cannot be used with '--scenario",
        ),
        (&["--duration", "1e300"], "1e300 s: a duration must be"),
        (
            &["serial", "/dev/nothere0", "--preset", "gnss-ins-sim"],
            "not the lines of a serial device",
        ),
    ];
    for (args, needle) in cases {
        let out = run(args, dir.path());
        let err = stderr(&out);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: not one line: {err}"
        );
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "a bad run left files behind"
    );
}

#[test]
fn ctrl_c_leaves_a_complete_recording() {
    let dir = tempfile::tempdir().unwrap();
    let child = Command::new(BIN)
        .args(["--realtime", "--save", "cut.rrd"])
        .current_dir(dir.path())
        .env_remove("DISPLAY")
        .env(
            lowcost_ins::viz::sink::VIEWER_URL_ENV,
            "rerun+http://127.0.0.1:9/proxy",
        )
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(3));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("stopped early"), "{}", stderr(&out));
    let rec = decode(&dir.path().join("cut.rrd"));
    let n = rec.entity(paths::RAW_TICKS).scalars.len();
    // About 3 s of 300 Hz, certainly not the whole 124 s.
    assert!((300..5000).contains(&n), "{n} records");
    assert!(!dir.path().join("cut.rrd.partial").exists());
}

#[test]
fn keys_drive_the_cockpit_in_a_terminal() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    // `script` (util-linux) gives the program a real pseudo terminal, as a user's shell would.
    let cmd = format!("{BIN} --scenario still --duration 20 --realtime --save keys.rrd");
    let mut child = Command::new("script")
        .args(["-q", "-e", "-c", &cmd, "/dev/null"])
        .current_dir(dir.path())
        .env_remove("DISPLAY")
        .env(
            lowcost_ins::viz::sink::VIEWER_URL_ENV,
            "rerun+http://127.0.0.1:9/proxy",
        )
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("script(1) from util-linux runs");
    let mut keys = child.stdin.take().unwrap();
    for (after_s, key) in [(1.5, b"f"), (0.5, b"i"), (0.5, b"q")] {
        std::thread::sleep(std::time::Duration::from_secs_f64(after_s));
        keys.write_all(key).unwrap();
        keys.flush().unwrap();
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    // The terminal answers each key (in raw mode: lines end in CR LF).
    let terminal = String::from_utf8_lossy(&out.stdout);
    assert!(
        terminal.contains("lowcost-ins: Feedback (gravity levelling) on\r\n")
            && terminal.contains("lowcost-ins: Initialize"),
        "{terminal}"
    );
    let rec = decode(&dir.path().join("keys.rrd"));
    let texts = &rec.entity(paths::EVENTS).texts;
    // The scenario would only switch feedback on and initialize at 19 s: these came from keys.
    assert!(
        texts
            .iter()
            .any(|t| t.contains("Feedback (gravity levelling) on")),
        "{texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.starts_with("Initialize")),
        "{texts:?}"
    );
    let events = rec.entity(paths::EVENTS);
    let key_times: Vec<f64> = events
        .times_s
        .iter()
        .zip(&events.texts)
        .filter(|(_, t)| t.starts_with("Initialize") || t.contains("levelling) on"))
        .map(|(&t, _)| t)
        .collect();
    assert!(key_times.iter().all(|&t| t < 10.0), "{key_times:?}");
    // `q` ended the run long before its 20 s.
    let n = rec.entity(paths::RAW_TICKS).scalars.len();
    assert!(n < 10 * 300, "{n} records");
}

#[test]
fn a_board_file_with_a_mistake_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = lowcost_ins::board::description::SEED_BOARD_TOML;
    let bad = shipped.replacen("gain = 1.2", "gain = -1.2", 1);
    std::fs::write(dir.path().join("my-board.toml"), &bad).unwrap();
    // The refused value's own line.
    let line = bad[..bad.find("gain = -1.2").unwrap()]
        .matches('\n')
        .count()
        + 1;
    let out = run(&["--board", "my-board.toml", "--save", "x.rrd"], dir.path());
    let err = stderr(&out);
    assert!(!out.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!(
            "my-board.toml:{line}: channel 'wz': gain must be positive"
        )),
        "{err}"
    );
    assert!(!dir.path().join("x.rrd").exists());
    // The shipped file itself, passed explicitly, runs.
    std::fs::write(dir.path().join("seed.toml"), shipped).unwrap();
    let out = run(
        &["--board", "seed.toml", "--duration", "2", "--save", "y.rrd"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn a_scenario_file_runs_and_a_broken_one_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let mine = "name = \"mine\"\n\n[[segment]]\nlabel = \"null\"\nduration_s = 3.0\nmotion = \"hold\"\n\
                commands = [\"null_start\"]\n\n[[segment]]\nlabel = \"go\"\nduration_s = 4.0\nmotion = \"move_to\"\n\
                heading_deg = 45.0\ncommands = [\"null_stop\", \"initialize\"]\n";
    std::fs::write(dir.path().join("mine.toml"), mine).unwrap();
    let out = run(
        &["--scenario", "mine.toml", "--save", "mine.rrd"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let rec = decode(&dir.path().join("mine.rrd"));
    assert_eq!(rec.entity(paths::RAW_TICKS).scalars.len(), 7 * 300);
    let heading = rec.entity(&paths::truth_path(paths::HEADING));
    let true_end = heading
        .scalars
        .iter()
        .zip(&heading.times_s)
        .filter(|(_, t)| **t > 6.9)
        .map(|(v, _)| v[0])
        .next()
        .unwrap();
    assert!(
        (true_end - 45.0).abs() < 0.5,
        "true heading at the end {true_end}"
    );

    std::fs::write(
        dir.path().join("bad.toml"),
        mine.replace("duration_s = 4.0", "duration_s = 0"),
    )
    .unwrap();
    let out = run(&["--scenario", "bad.toml", "--save", "bad.rrd"], dir.path());
    let err = stderr(&out);
    assert!(!out.status.success());
    assert!(
        // The refused value's own line (the segment's header is line 9).
        err.contains("bad.toml:11: segment 'go': duration_s must be a positive"),
        "{err}"
    );
    assert!(!dir.path().join("bad.rrd").exists());
}

#[test]
fn the_drive_logs_gps_fixes_as_nmea_with_an_outage() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        &[
            "--scenario",
            "drive",
            "--rate",
            "150",
            "--save",
            "drive.rrd",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let rec = decode(&dir.path().join("drive.rrd"));
    // 224 s at 1 Hz: 224 epochs, each a GGA and an RMC with valid checksums.
    let nmea = &rec.entity(paths::GPS_NMEA).texts;
    assert_eq!(nmea.len(), 224);
    for text in nmea {
        for sentence in text.lines() {
            let (body, cs) = sentence.strip_prefix('$').unwrap().split_once('*').unwrap();
            let sum = body.bytes().fold(0u8, |a, b| a ^ b);
            assert_eq!(u8::from_str_radix(cs, 16).unwrap(), sum, "{sentence}");
        }
    }
    // 20 s of tunnel: those epochs have no fix, and say so.
    let no_fix = nmea.iter().filter(|t| t.contains(",0,00,")).count();
    assert_eq!(no_fix, 20);
    let events = &rec.entity(paths::EVENTS).texts;
    assert!(
        events.iter().any(|t| t == "GPS: fix lost (no satellites)"),
        "{events:?}"
    );
    assert!(events.iter().any(|t| t == "GPS: fix regained"));
    // The fixes are in the 3D view (204 fixes, and a clear for each epoch without one).
    assert_eq!(rec.entity(paths::GPS_FIX).rows, 224);
    assert!(
        !rec.paths_under(&format!("{}/seg", paths::PATH_GPS))
            .is_empty()
    );
}

// ---------------------------------------------------------------------------------------------
// Issue 4: raw recordings, replay, import of other logs, export, live serial input.

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn ok(out: Output, what: &str) -> String {
    let err = stderr(&out);
    assert!(out.status.success(), "{what} failed: {err}");
    err
}

#[test]
fn a_recorded_run_replays_to_the_same_navigation_in_both_forms() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(
        run(
            &[
                "--scenario",
                "swing30",
                "--duration",
                "40",
                "--save",
                "run.rrd",
                "--record",
                "run.lcr",
                "--export",
                "run.csv",
            ],
            d,
        ),
        "the run",
    );
    let err = ok(
        run(
            &[
                "replay",
                "run.lcr",
                "--save",
                "replay.rrd",
                "--export",
                "replay.csv",
            ],
            d,
        ),
        "the replay",
    );
    assert!(err.contains("wrote replay.rrd"), "{err}");
    let (header, rows) = export_rows(&d.join("run.csv"));
    assert_eq!(header[0], "t_s");
    assert!(rows.len() >= 40 * 300, "{} rows", rows.len());
    // The gyros' sensitivity errors the filter learnt (a board file: its scale states are
    // on): a few hundredths of a percent from the rests between swings, never beyond the
    // part's ±2 %.
    let scale: Vec<usize> = ["x", "y", "z"]
        .map(|a| {
            let name = format!("filter_gyro_scale_{a}_pct");
            header.iter().position(|h| *h == name).expect(&name)
        })
        .into();
    let last = rows.last().unwrap();
    assert!(
        scale
            .iter()
            .all(|&k| last[k].is_finite() && last[k].abs() < 2.0),
        "{last:?}"
    );
    assert!(scale.iter().any(|&k| last[k] != 0.0), "nothing learnt");
    // Bit for bit the same solution: the recording kept every tick, command and time.
    assert_eq!(read(&d.join("run.csv")), read(&d.join("replay.csv")));

    // The replay's .rrd has the raw ticks and the truth the simulation recorded.
    let rec = decode(&d.join("replay.rrd"));
    assert_eq!(rec.entity(paths::RAW_TICKS).times_s.len(), rows.len());
    assert!(!rec.paths_under(paths::PATH_TRUE).is_empty());
    let events = rec.entity(paths::EVENTS).texts.join("\n");
    assert!(events.contains("replay of run.lcr"), "{events}");
    assert!(events.contains("Initialize"), "{events}");

    // The ASCII form converts both ways without loss and replays the same.
    ok(
        run(&["convert", "run.lcr", "run.lca"], d),
        "convert to ASCII",
    );
    ok(run(&["convert", "run.lca", "back.lcr"], d), "convert back");
    assert_eq!(read(&d.join("run.lcr")), read(&d.join("back.lcr")));
    ok(
        run(
            &["replay", "run.lca", "--save", "a.rrd", "--export", "a.csv"],
            d,
        ),
        "the ASCII replay",
    );
    assert_eq!(read(&d.join("run.csv")), read(&d.join("a.csv")));
    let ascii = String::from_utf8(read(&d.join("run.lca"))).unwrap();
    assert!(ascii.starts_with("# LCINSREC"), "{}", &ascii[..40]);
    assert!(ascii.contains("# rate_hz = 300"), "{}", &ascii[..400]);
}

#[test]
fn a_damaged_recording_replays_its_intact_blocks_and_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(
        run(
            &[
                "record",
                "still.lcr",
                "--scenario",
                "still",
                "--duration",
                "30",
            ],
            d,
        ),
        "record",
    );
    let good = read(&d.join("still.lcr"));
    // A burst of flipped bytes in the middle of the file.
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 64] {
        *b ^= 0x5a;
    }
    std::fs::write(d.join("bad.lcr"), &bad).unwrap();
    let err = ok(
        run(&["replay", "bad.lcr", "--save", "bad.rrd"], d),
        "replay of a damaged file",
    );
    assert!(err.contains("damaged block at byte"), "{err}");
    let rec = decode(&d.join("bad.rrd"));
    let rows = rec.entity(paths::RAW_TICKS).rows;
    assert!(rows > 8000 && rows < 9000, "{rows} of 9000 records");
    let events = rec.entity(paths::EVENTS).texts.join("\n");
    assert!(events.contains("damaged block at byte"), "{events}");

    // Cut off: everything before the cut is read, and the cut is reported.
    std::fs::write(d.join("cut.lcr"), &good[..good.len() * 6 / 10]).unwrap();
    let err = ok(
        run(&["replay", "cut.lcr", "--save", "cut.rrd"], d),
        "replay of a cut file",
    );
    assert!(err.contains("truncated"), "{err}");

    // Not a recording at all, or from a newer program: one line saying so, nothing written.
    std::fs::write(d.join("zip.lcr"), b"PK\x03\x04 not a recording").unwrap();
    let out = run(&["replay", "zip.lcr", "--save", "zip.rrd"], d);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("zip.lcr") && err.contains("not a lowcost-ins recording"),
        "{err}"
    );
    let mut newer = good.clone();
    newer[8] = 9; // the format version, little-endian u16 after the 8-byte magic
    std::fs::write(d.join("newer.lcr"), &newer).unwrap();
    let out = run(&["replay", "newer.lcr", "--save", "newer.rrd"], d);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("newer"), "{}", stderr(&out));
}

/// A compass heading (0–360°) as a signed change from north (−180–180°).
fn heading_change_deg(heading_deg: f64) -> f64 {
    (heading_deg + 180.0).rem_euclid(360.0) - 180.0
}

fn shared_log(board: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gnss-ins-sim-static")
        .join(board)
}

/// The filter on a gnss-ins-sim log (checked on the import of
/// `the_gnss_ins_sim_logs_import_as_si_channels_without_ticks`): the rest phases found, the gyro
/// offsets estimated, the heading change of the turn reported.
fn the_filter_finds_the_rest_phases_gyro_offsets_and_the_turn(
    board: &str,
    header: &[String],
    rows: &[Vec<f64>],
    rec: &Recording,
) {
    let col = |name: &str| header.iter().position(|c| c == name).unwrap();
    let (t, rest, hdg) = (col("t_s"), col("filter_at_rest"), col("filter_heading_deg"));
    // ~2 s at rest, the turn, ~2 s at rest: the Null takes the first second, the rest
    // detector its 0.3 s hold, then rest until the turn starts; and again after it.
    let at_rest = |from: f64, to: f64| {
        rows.iter()
            .filter(|r| r[t] >= from && r[t] < to)
            .all(|r| r[rest] == 1.0)
    };
    let moving = |from: f64, to: f64| {
        rows.iter()
            .filter(|r| r[t] >= from && r[t] < to)
            .all(|r| r[rest] == 0.0)
    };
    assert!(at_rest(1.35, 1.5), "{board}: rest before the turn");
    assert!(moving(2.5, 7.5), "{board}: the turn is motion");
    assert!(at_rest(8.4, 9.9), "{board}: rest after the turn");
    // The heading change of the turn: the gyro z integral (357.4° Bosch, 359.8° NXP,
    // from the log's own rest-corrected gyro), read from the filter's heading.
    let end = rows.last().unwrap()[hdg];
    let expected = if board == "bosch" { 357.36 } else { 359.80 };
    assert!(
        (end - expected).abs() < 0.3,
        "{board}: heading after the turn {end}° vs {expected}°"
    );
    // Gyro offsets: the Null removed the first second's mean; what the filter adds from
    // the rest after it is small (hundredths of °/s) and finite.
    for axis in ["x", "y", "z"] {
        let b = rows.last().unwrap()[col(&format!("filter_gyro_bias_{axis}_deg_s"))];
        assert!(b.is_finite() && b.abs() < 0.05, "{board} {axis}: {b}");
    }
    let events = rec.entity(paths::EVENTS).texts.join("\n");
    assert!(events.contains("filter: started, tilted"), "{events}");
}

#[test]
fn the_gnss_ins_sim_logs_import_as_si_channels_without_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for board in ["bosch", "nxp"] {
        let log = shared_log(board);
        let rrd = format!("{board}.rrd");
        let csv = format!("{board}.csv");
        let err = ok(
            run(
                &[
                    "import",
                    log.to_str().unwrap(),
                    "--preset",
                    "gnss-ins-sim",
                    "--save",
                    &rrd,
                    "--export",
                    &csv,
                    "--export-rate",
                    "50",
                ],
                d,
            ),
            "import",
        );
        assert!(err.contains("tick channels are absent"), "{err}");
        assert!(err.contains("imported 1000 samples"), "{err}");
        let rec = decode(&d.join(&rrd));
        assert!(rec.paths_under(paths::RAW_TICKS).is_empty());
        // A log has no truth: no true board in either 3D view, the estimated one in both.
        assert!(rec.paths_under(paths::TRUE_BOARD).is_empty());
        assert!(rec.paths_under(paths::ATTITUDE_TRUE_BOARD).is_empty());
        assert!(rec.entity(paths::ATTITUDE_BOARD).rows > 0);
        let accel = rec.entity(paths::RAW_ACCEL);
        assert_eq!(accel.times_s.len(), 1000);
        // FRD → ours: a level board at rest reads +g on z.
        let az = accel.scalars[0][2];
        assert!((az - 9.8).abs() < 0.1, "az {az}");
        // The turn about the vertical passes through every heading (a full turn), and the
        // export's heading shows it at 50 rows per second.
        let (header, rows) = export_rows(&d.join(&csv));
        assert_eq!(rows.len(), 500);
        let h = header.iter().position(|c| c == "heading_deg").unwrap();
        assert!(rows.iter().any(|r| (r[h] - 180.0).abs() < 10.0), "{board}");
        let b = header.iter().position(|c| c == "bank_deg").unwrap();
        assert!(
            rows.iter().all(|r| r[b].abs() < 5.0),
            "{board}: bank stays small"
        );
        the_filter_finds_the_rest_phases_gyro_offsets_and_the_turn(board, &header, &rows, &rec);
    }
}

/// A log of angle and velocity increments (the layout of the GNSS/INS toolboxes' data sets,
/// KF-GINS's among them) navigates exactly like the same log as rates: the Bosch log written
/// both ways, imported, exported and compared row by row.
#[test]
fn a_log_of_increments_navigates_like_the_same_log_of_rates() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rows_of = |name: &str| -> Vec<Vec<f64>> {
        let text = String::from_utf8(read(&shared_log("bosch").join(name))).unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let (time, gyro, accel) = (
        rows_of("time.csv"),
        rows_of("gyro-0.csv"),
        rows_of("accel-0.csv"),
    );
    let mut rates = String::from("t,gx,gy,gz,ax,ay,az\n");
    let mut increments = rates.clone();
    for k in 0..time.len() {
        let t = time[k][0];
        let dt = if k == 0 { 0.01 } else { t - time[k - 1][0] };
        let line = |g: f64, a: f64| {
            let v: Vec<String> = (0..3)
                .map(|i| format!("{:.12e}", gyro[k][i] * g))
                .chain((0..3).map(|i| format!("{:.12e}", accel[k][i] * a)))
                .collect();
            format!("{t:.6},{}\n", v.join(","))
        };
        rates += &line(1.0, 1.0);
        increments += &line(dt, dt);
    }
    std::fs::write(d.join("rates.csv"), rates).unwrap();
    std::fs::write(d.join("increments.csv"), increments).unwrap();
    let export = |log: &str, columns: &str| {
        let csv = format!("{log}.export.csv");
        let args = [
            "import",
            log,
            "--columns",
            columns,
            "--save",
            "x.rrd",
            "--export",
            &csv,
        ];
        let err = ok(run(&args, d), "import");
        assert!(err.contains("imported 1000 samples"), "{log}: {err}");
        export_rows(&d.join(csv))
    };
    let (header, by_rate) = export(
        "rates.csv",
        "time=1:s,gyro=2..4:deg/s,accel=5..7:m/s2,frame=frd,skip=1",
    );
    // rate=100 gives the first sample its interval (without it, it is skipped and counted).
    let (_, by_increment) = export(
        "increments.csv",
        "time=1:s,rate=100,gyro=2..4:deg,accel=5..7:m/s,frame=frd,skip=1",
    );
    assert_eq!(by_rate.len(), by_increment.len());
    for name in [
        "filter_heading_deg",
        "filter_bank_deg",
        "filter_pitch_deg",
        "heading_deg",
        "filter_pos_e_m",
    ] {
        let c = header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{name}"));
        let worst = by_rate
            .iter()
            .zip(&by_increment)
            .map(|(a, b)| (a[c] - b[c]).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-3,
            "{name}: rates and increments differ by {worst}"
        );
    }
    // The turn is in both (it is the same log): 357.4° of heading change.
    let h = header
        .iter()
        .position(|c| c == "filter_heading_deg")
        .unwrap();
    assert!((by_increment.last().unwrap()[h] - 357.36).abs() < 0.3);
}

#[test]
fn a_csv_log_with_bad_lines_imports_the_rest_and_counts_every_skip() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut csv = String::from(
        "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)\n",
    );
    for k in 0..500 {
        let t = k as f64 * 0.01;
        match k {
            100 => csv.push_str("1.00,0.1,0.2\n"),       // too few fields
            200 => csv.push_str("2.00,abc,0,0,0,0,1\n"), // text in a number column
            300 => csv.push_str("3.00,NaN,0,0,0,0,1\n"), // NaN
            400 => csv.push_str("0.50,0,0,0,0,0,1\n"),   // time goes backwards
            // At rest for the Null (1 s), then 10 °/s about z.
            _ if t < 1.5 => csv.push_str(&format!("{t:.2},0,0,0,0,0,1\n")),
            _ => csv.push_str(&format!("{t:.2},0,0,10,0,0,1\n")),
        }
    }
    std::fs::write(d.join("xio.csv"), csv).unwrap();
    let err = ok(
        run(
            &[
                "import", "xio.csv", "--preset", "xio", "--save", "x.rrd", "--export", "x.csv",
            ],
            d,
        ),
        "import",
    );
    assert!(err.contains("imported 496 samples"), "{err}");
    assert!(err.contains("skipped 4 line(s)"), "{err}");
    for line in [":102:", ":202:", ":302:", ":402:"] {
        assert!(err.contains(line), "no note for line {line}: {err}");
    }
    let rec = decode(&d.join("x.rrd"));
    let events = rec.entity(paths::EVENTS).texts.join("\n");
    assert!(events.contains("xio.csv:202:"), "{events}");
    // 10 °/s anticlockwise from 1.5 s to 4.99 s: the heading turns back by 34.9°. (x-io's
    // frame is taken as x forward, y left, z up: z stays z.)
    let (header, rows) = export_rows(&d.join("x.csv"));
    let h = header.iter().position(|c| c == "heading_deg").unwrap();
    let turn = heading_change_deg(rows.last().unwrap()[h]);
    assert!((turn + 34.9).abs() < 0.5, "heading change {turn}");

    // A mapping that names a column the header does not have is an error, not a guess.
    let out = run(
        &[
            "import",
            "xio.csv",
            "--columns",
            "time=Time (s):s,gyro=[gx,gy,gz]:deg/s,accel=5..7:g",
            "--save",
            "y.rrd",
        ],
        d,
    );
    assert!(!out.status.success());
    assert!(stderr(&out).contains("gx"), "{}", stderr(&out));
    assert!(!d.join("y.rrd").exists());
}

#[test]
fn a_serial_imu_through_a_pty_is_navigated_and_recorded_until_it_goes_away() {
    use serialport::{SerialPort, TTYPort};
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (mut master, slave) = TTYPort::pair().expect("a pseudo terminal");
    let port = slave.name().expect("the slave's path");
    // `pair()` leaves both ends inheritable: the child would hold the master open itself and
    // never see the device go away.
    for fd in [
        std::os::fd::AsRawFd::as_raw_fd(&master),
        std::os::fd::AsRawFd::as_raw_fd(&slave),
    ] {
        // SAFETY: fcntl on a file descriptor this test owns; no memory is touched.
        let rc = unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
        assert_eq!(rc, 0, "fcntl FD_CLOEXEC");
    }
    let mut child = Command::new(BIN)
        .args([
            "serial",
            &port,
            "--columns",
            "time=1:ms,gyro=2..4:deg/s,accel=5..7:g,skip=0",
            "--null-s",
            "0.5",
            "--save",
            "serial.rrd",
            "--record",
            "serial.lcr",
        ])
        .current_dir(d)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env(
            lowcost_ins::viz::sink::VIEWER_URL_ENV,
            "rerun+http://127.0.0.1:9/proxy",
        )
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The device: 200 Hz IMU lines with its own millisecond clock, and a GPS on the same port
    // at 5 Hz; then it is unplugged (the master closes).
    std::thread::sleep(std::time::Duration::from_millis(300));
    let start = std::time::Instant::now();
    let lines = 600u64;
    for k in 0..lines {
        let due = std::time::Duration::from_millis(5 * k);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        // At rest for the first second (the Null), then turning at 5 °/s about z.
        let rate_deg_s = if k < 200 { 0 } else { 5 };
        let mut text = format!("{},0,0,{rate_deg_s},0,0,1\n", 5 * k);
        if k % 40 == 0 {
            let fix = lowcost_ins::nmea::FixFields {
                utc_s: 43_200.0 + k as f64 * 0.005,
                position: Some((47.3763 + k as f64 * 1e-7, 8.5477, 470.0)),
                satellites: 8,
                hdop: 0.9,
                speed_m_s: 0.0,
                course_deg: 0.0,
            };
            text.push_str(&lowcost_ins::nmea::gga(&fix));
            text.push_str("\r\n");
        }
        master.write_all(text.as_bytes()).unwrap();
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    drop(master);
    drop(slave);
    // The program must notice on its own; a hang is a failure, not a stuck test run.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("the serial run did not end after its device went away");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(!status.success(), "an unplugged device is an error: {err}");
    assert!(err.contains("went away"), "{err}");

    // The .rrd and the raw recording hold what arrived before the device went.
    let rec = decode(&d.join("serial.rrd"));
    assert!(rec.paths_under(paths::RAW_TICKS).is_empty());
    let accel = rec.entity(paths::RAW_ACCEL).times_s.len() as u64;
    assert!(
        accel + 3 >= lines && accel <= lines,
        "{accel} of {lines} lines"
    );
    assert!(rec.entity(paths::GPS_NMEA).rows >= 10);
    let events = rec.entity(paths::EVENTS).texts.join("\n");
    assert!(events.contains("went away"), "{events}");
    ok(
        run(
            &[
                "replay",
                "serial.lcr",
                "--save",
                "replay.rrd",
                "--export",
                "replay.csv",
            ],
            d,
        ),
        "replay of the serial recording",
    );
    let (header, rows) = export_rows(&d.join("replay.csv"));
    assert_eq!(rows.len() as u64, accel);
    // 5 °/s about z (anticlockwise seen from above) for 2 s by the device's own clock: the
    // heading, clockwise from north, turns back by 10°.
    let h = header.iter().position(|c| c == "heading_deg").unwrap();
    let turn = heading_change_deg(rows.last().unwrap()[h]);
    assert!((turn + 10.0).abs() < 0.5, "heading change {turn}");
}

#[test]
fn an_output_on_an_input_is_refused_and_a_device_is_written_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(
        run(
            &["--duration", "2", "--record", "r.lcr", "--save", "r.rrd"],
            d,
        ),
        "a short run",
    );
    let recording = read(&d.join("r.lcr"));
    for output in ["--save", "--record", "--export"] {
        let out = run(&["replay", "r.lcr", output, "r.lcr"], d);
        let err = stderr(&out);
        assert!(!out.status.success(), "{output}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("which is the recording replayed"), "{err}");
        assert_eq!(
            read(&d.join("r.lcr")),
            recording,
            "{output} left the input intact"
        );
    }
    // A scenario file, for the main job and for `record`.
    let scenario = lowcost_ins::source::sim::scenario_file::builtin_text("still").unwrap();
    std::fs::write(d.join("mine.toml"), scenario).unwrap();
    let out = run(&["--scenario", "mine.toml", "--export", "mine.toml"], d);
    assert!(
        stderr(&out).contains("which is the --scenario file"),
        "{}",
        stderr(&out)
    );
    let out = run(&["record", "mine.toml", "--scenario", "mine.toml"], d);
    assert!(
        stderr(&out).contains("is the --scenario file"),
        "{}",
        stderr(&out)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("mine.toml")).unwrap(),
        scenario
    );
    // A device is written in place: /dev/null must still be the device afterwards.
    use std::os::unix::fs::FileTypeExt;
    let null = std::path::Path::new("/dev/null");
    if std::fs::metadata(null).is_ok_and(|m| m.file_type().is_char_device()) {
        let out = run(
            &[
                "--duration",
                "1",
                "--save",
                "/dev/null",
                "--export",
                "/dev/null",
            ],
            d,
        );
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(
            std::fs::metadata(null)
                .unwrap()
                .file_type()
                .is_char_device(),
            "/dev/null was replaced by a file"
        );
    }
}

#[test]
fn a_report_read_by_a_reader_that_goes_away_ends_quietly() {
    // `lowcost-ins scenarios | head -1`: the reader closes the pipe. The read end is closed
    // before the program starts, so its first line already meets a broken pipe.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(BIN)
        .arg("scenarios")
        .stdout(writer)
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}

/// The BROAD trials of the shared data (CI runs with a copy of `shared/` beside the clone).
fn broad_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/broad");
    assert!(
        dir.is_dir(),
        "{}: the BROAD trials are needed (../shared/data/broad beside the repository)",
        dir.display()
    );
    dir
}

#[test]
fn on_the_broad_trials_the_filter_beats_madgwick_on_every_trial_and_the_levelling_on_average() {
    use lowcost_ins::nav::filter::FilterSettings;
    use lowcost_ins::score;
    let files = score::trials_in(&broad_dir()).unwrap();
    assert_eq!(files.len(), 5);
    let results = score::score_files(&files, FilterSettings::for_unknown_imu(), None).unwrap();
    let mut mean = [0.0f64; 4];
    for r in &results {
        let (_, peers) = score::PEERS.iter().find(|(n, _)| *n == r.name).unwrap();
        let f = r.filter.unwrap();
        let l = r.levelling.unwrap();
        let madgwick_incl = peers[1].0;
        assert!(
            f.inclination_deg < madgwick_incl,
            "{}: filter {:.2}° vs Madgwick {madgwick_incl}°",
            r.name,
            f.inclination_deg
        );
        mean[0] += f.inclination_deg / 5.0;
        mean[1] += f.heading_deg / 5.0;
        mean[2] += l.inclination_deg / 5.0;
        mean[3] += l.heading_deg / 5.0;
    }
    // What the filter reaches today (0.65° / 1.09°), held as a regression bar; VQF's
    // 0.62° inclination is not reached yet (README, "The Kalman filter").
    assert!(mean[0] < 0.68, "mean inclination {:.2}°", mean[0]);
    assert!(
        mean[0] < 0.5 * mean[2],
        "filter {:.2}° vs levelling {:.2}°",
        mean[0],
        mean[2]
    );
    // Heading below VQF 9-axis (1.39°) on average, held near today's 1.09° (the compass as
    // one measurement per distortion; 1.37° before).
    assert!(mean[1] < 1.15, "mean heading {:.2}°", mean[1]);
}

/// The same five trials begun 20 s into their movement (`score --start-in-motion 20`): a
/// log without a rest at its start. Before (session 26) the Null took the hand's motion for
/// the gyros' offsets and the filter never recovered: 38.9° / 72.2° mean (inclination /
/// heading). VQF 9-axis (`vqf` 2.1.2, which needs no rest) on the same cuts: 2.67° / 4.64°.
/// Measured now: 1.83° / 3.03°.
#[test]
fn on_the_broad_trials_begun_in_motion_the_filter_finds_the_attitude_and_beats_vqf() {
    use lowcost_ins::nav::filter::FilterSettings;
    use lowcost_ins::score;
    let files = score::trials_in(&broad_dir()).unwrap();
    let results =
        score::score_files(&files, FilterSettings::for_unknown_imu(), Some(20.0)).unwrap();
    let n = results.len() as f64;
    let mean = |f: fn(&score::broad::Score) -> f64| {
        results.iter().map(|r| f(&r.filter.unwrap())).sum::<f64>() / n
    };
    let (inclination, heading) = (mean(|s| s.inclination_deg), mean(|s| s.heading_deg));
    assert!(
        inclination < 2.3 && heading < 4.0,
        "mean {inclination:.2}° / {heading:.2}°"
    );
}

#[test]
fn the_score_command_prints_every_trial_beside_the_peers() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["score", broad_dir().to_str().unwrap()], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "11_undisturbed",
        "16_undisturbed",
        "25_disturbed",
        "31_disturbed",
        "33_disturbed",
        "mean",
    ] {
        assert!(text.contains(name), "{text}");
    }
    assert!(text.contains("VQF 9-axis"), "{text}");
    // Begun in motion: said in the heading, the peers' whole-trial figures left out; a cut
    // beyond a trial's movement is refused with the file's name.
    let broad = broad_dir();
    let trial = broad.join("11_undisturbed_slow_translation_B.csv.gz");
    let out = run(
        &["score", trial.to_str().unwrap(), "--start-in-motion", "20"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("each started 20 s into it"), "{text}");
    let row = text.lines().find(|l| l.starts_with("11_")).unwrap();
    assert_eq!(row.matches('—').count(), 2, "{row}");
    let out = run(
        &[
            "score",
            trial.to_str().unwrap(),
            "--start-in-motion",
            "1000",
        ],
        dir.path(),
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out)
            .contains("11_undisturbed_slow_translation_B.csv.gz: its movement phase is shorter"),
        "{}",
        stderr(&out)
    );
    // A file that is not a trial is named as such.
    std::fs::write(dir.path().join("x.csv"), "a,b\n1,2\n").unwrap();
    let out = run(&["score", "x.csv"], dir.path());
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("x.csv:1: not a BROAD trial"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn the_main_job_runs_the_filter_beside_the_levelling_and_logs_its_diagnostics() {
    let rec = decode(&default_run().1);
    // Both modes' attitude, one plot's worth each, at the display rate with the truth.
    let frames = rec.entity(&paths::truth_path(paths::BANK)).rows;
    for mode in [ModeId::Levelling, ModeId::Filter] {
        assert_eq!(
            rec.entity(&paths::mode_path(mode, paths::BANK)).rows,
            frames
        );
        assert!(!rec.paths_under(&paths::mode_world_path(mode)).is_empty());
    }
    // The filter's band: bank, +1σ, −1σ per row.
    assert!(
        rec.entity(&paths::mode_path(ModeId::Filter, paths::BANK))
            .scalars
            .iter()
            .any(|r| r.len() == 3 && r[1] > r[0] && r[0] > r[2])
    );
    // At rest after the swings (the last 20 s) the filter holds bank and pitch within 3σ of
    // what it says it knows: the accelerometers' bias wander (5.8 mg, identified from Table 5,
    // ≈ 0.33° of tilt) cannot be told from a tilt at rest, and after the swings the filter's
    // tilt σ is 0.6–0.9° (seed 1: 2.0° at 110 s, 0.15° by 120 s) — and far better the position.
    for leaf in [paths::BANK, paths::PITCH] {
        let f = max_error_after(&rec, ModeId::Filter, leaf, 109.0);
        assert!(f < 2.7, "filter {leaf}: {f:.3}° at rest");
    }
    let end_error = |mode| {
        let e = rec.entity(&paths::mode_path(mode, paths::POSITION_ERROR));
        e.scalars.last().unwrap()[3]
    };
    let (lev, filt) = (end_error(ModeId::Levelling), end_error(ModeId::Filter));
    assert!(
        filt < lev / 3.0,
        "position error at the end: filter {filt:.1} m, levelling {lev:.1} m"
    );
    // The lanes: at rest at the end (lane 2 reads 2.8), zero velocity accepted (lane 7: 7.8),
    // no GPS in the demo (lane 3, the fix, a gap), no stance detector (lane 4, a gap).
    let lanes = rec
        .entity(paths::NAV_FILTER_LANES)
        .scalars
        .last()
        .unwrap()
        .clone();
    assert_eq!(lanes.len(), 12);
    assert!(
        (lanes[2] - 2.8).abs() < 1e-9
            && (lanes[7] - 7.8).abs() < 1e-9
            && lanes[3].is_nan()
            && lanes[4].is_nan(),
        "{lanes:?}"
    );
    // The true biases beside the estimates, and the filter's start in the event log.
    assert!(rec.entity(&paths::truth_path(paths::GYRO_BIAS)).rows > 0);
    // The gyros' sensitivity errors: the filter's (x, y, z and their ±1σ, %) beside the
    // unit's true ones, which the seed's ±2 % bound.
    let scale = rec.entity(&paths::mode_path(ModeId::Filter, paths::GYRO_SCALE));
    let last = scale.scalars.last().unwrap();
    assert_eq!(last.len(), 9);
    assert!(
        last.iter().all(|v| v.is_finite() && v.abs() < 5.0),
        "{last:?}"
    );
    assert!(last[3] - last[4] > 0.0, "a +1σ above the −1σ: {last:?}");
    let truth = rec.entity(&paths::truth_path(paths::GYRO_SCALE));
    assert!(truth.rows > 0);
    assert!(
        truth
            .scalars
            .last()
            .unwrap()
            .iter()
            .all(|v| v.abs() <= 2.0 + 1e-9)
    );
    let events = rec.entity(paths::EVENTS).texts.join("\n");
    assert!(events.contains("filter: started, tilted"), "{events}");
}

#[test]
fn a_drive_with_gps_draws_its_fixes_and_the_filter_on_the_map_and_follows_the_board() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(
        &[
            "--scenario",
            "drive",
            "--rate",
            "100",
            "--duration",
            "60",
            "--save",
            "drive.rrd",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let rec = decode(&dir.path().join("drive.rrd"));
    // One GeoPoints row per fix from the first (about 1 Hz over the minute).
    let fixes = rec.entity(paths::MAP_GPS).rows;
    assert!((55..=62).contains(&fixes), "{fixes} fixes on the map");
    // The trails on the map: the fixes' and the filter's, as segments and a head.
    for prefix in [paths::MAP_PATH_GPS, paths::MAP_PATH_FILTER] {
        assert!(
            rec.entities.keys().any(|k| k.starts_with(prefix)),
            "no {prefix}"
        );
    }
    // The follow view's origin moves with the board, the 1σ ellipse with it.
    assert!(rec.entity(paths::FOLLOW).rows > 1000);
    assert!(rec.entity(paths::POSITION_SIGMA).rows > 1000);
}

/// Every item of a raw recording, and its format version.
fn read_recording(path: &Path) -> (u16, Vec<lowcost_ins::sample::SourceItem>) {
    let mut r = lowcost_ins::recording::RecordingReader::open(path).unwrap();
    let mut items = Vec::new();
    while let Some(item) = r.next_item().unwrap() {
        items.push(item);
    }
    (r.format_version(), items)
}

/// A recording of format version 1 (made by the program before the navigation owned the
/// geodetic frame: its GPS fixes in east, north, up about the simulator's origin) reads as the
/// same run recorded now — the same samples, truth and commands, its fixes at the same
/// latitude, longitude and height — and replays.
#[test]
fn a_version_1_recording_reads_as_the_same_run_recorded_now() {
    use lowcost_ins::sample::SourceItem;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let old_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/recording-v1/drive-v1.lcr");
    // The version-1 file was made by a simulator without the Earth's rotation (which came
    // later, in format version 2's time): the same run now is the one with it off.
    let args = [
        "--scenario",
        "drive",
        "--rate",
        "20",
        "--duration",
        "40",
        "--earth-rotation",
        "off",
    ];
    let mut record = vec!["record"];
    record.extend(args);
    record.extend(["--seed", "3", "now.lcr"]);
    ok(run(&record, d), "the same run recorded now");
    let (v_old, old) = read_recording(&old_path);
    let (v_now, now) = read_recording(&d.join("now.lcr"));
    assert_eq!((v_old, v_now), (1, 2));
    assert_eq!(old.len(), now.len());
    let mut fixes = 0;
    for (a, b) in old.iter().zip(&now) {
        match (a, b) {
            (SourceItem::Gps(a), SourceItem::Gps(b)) => {
                assert_eq!(
                    (a.t_s, a.accuracy_m, a.satellites),
                    (b.t_s, b.accuracy_m, b.satellites)
                );
                match (a.position, b.position) {
                    (Some(p), Some(q)) => {
                        assert!(
                            (p.lat_deg - q.lat_deg).abs() < 1e-11
                                && (p.lon_deg - q.lon_deg).abs() < 1e-11
                                && (p.alt_m - q.alt_m).abs() < 1e-6,
                            "{p:?} vs {q:?}"
                        );
                        fixes += 1;
                    }
                    (None, None) => {}
                    other => panic!("{other:?}"),
                }
            }
            _ => assert_eq!(a, b),
        }
    }
    assert!(fixes >= 40, "{fixes} fixes");
    let old_name = old_path.to_str().unwrap();
    ok(
        run(&["replay", old_name, "--save", "old.rrd"], d),
        "the replay of a version-1 recording",
    );
}

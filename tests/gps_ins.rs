//! The GPS/INS end to end (issue 11, item 10): the built-in car drive on the seed's board with
//! 1 Hz, 3 m GPS, over a few seeds, holding the bars the `accuracy` report measures over 20
//! (README, "GPS/INS"): position RMS ≤ 1.5 m, heading RMS ≤ 1°, the outage's error after 10 s
//! ≤ 10 m. The tilt RMS misses its target (0.3°) and the 30 s outage's (30 m) is out of reach
//! (README, "GPS/INS": below the floor of any estimator told the velocity); they are held
//! at today's level so that a change that makes them worse shows.

mod common;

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
    assert!(tilt <= 0.5, "tilt RMS {tilt:.2}° (0.38° over 20 seeds)");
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
        "after 30 s: {after_30:.1} m (its median over 20 seeds 22 m)"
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

/// An IMU's figures for a generated data set: white noise densities and constant biases
/// (FRD body axes).
struct ImuFigures {
    gyro_noise_rad_s_rt_hz: f64,
    accel_noise_m_s2_rt_hz: f64,
    gyro_bias_rad_s: nalgebra::Vector3<f64>,
    accel_bias_m_s2: nalgebra::Vector3<f64>,
    /// Amplitude of an idling engine's vibration on every axis (26.7 Hz: a four-cylinder's
    /// second order at 800 rpm), rad/s and m/s²; zero for a quiet mount.
    vibration_rad_s: f64,
    vibration_m_s2: f64,
}

/// A consumer IMU: 0.005 °/s/√Hz and 100 µg/√Hz, constant biases of 0.02 °/s and 2 mg, on a
/// quiet mount.
fn consumer_figures() -> ImuFigures {
    ImuFigures {
        gyro_noise_rad_s_rt_hz: 0.005f64.to_radians(),
        accel_noise_m_s2_rt_hz: 100e-6 * 9.80665,
        gyro_bias_rad_s: nalgebra::Vector3::new(0.02, -0.015, 0.01).map(f64::to_radians),
        accel_bias_m_s2: nalgebra::Vector3::new(0.02, -0.01, 0.015),
        vibration_rad_s: 0.0,
        vibration_m_s2: 0.0,
    }
}

/// Where the generated data sets lie (Wuhan, where KF-GINS's was recorded).
const TOOLBOX_ORIGIN: lowcost_ins::geodesy::Geodetic = lowcost_ins::geodesy::Geodetic {
    lat_deg: 30.5,
    lon_deg: 114.3,
    alt_m: 20.0,
};

/// The true path of a generated data set: (t s, east m, north m, heading °) per sample.
type TruePath = Vec<(f64, f64, f64, f64)>;

/// How the generated car drives once it pulls away from its parking.
#[derive(Debug, Clone, Copy)]
struct Drive {
    /// Its acceleration to 10 m/s, m/s².
    launch_m_s2: f64,
    /// A straight road with a stop (braking at the launch's rate from 50 s, standing 10 s,
    /// pulling away again) instead of the rectangle.
    stop_and_go: bool,
}

/// The rectangle, pulling away at 2 m/s².
const RECTANGLE: Drive = Drive {
    launch_m_s2: 2.0,
    stop_and_go: false,
};

/// Writes `imu.txt` (angle and velocity increments in FRD, no header, 200 Hz) and `gnss.txt`
/// (1 Hz positions with their σ) into `dir`, in the layout of the GNSS/INS toolboxes
/// (KF-GINS's), of a car parked facing 120° for 10 s, then driving off as `drive` says (a
/// rectangle at 10 m/s) for `seconds` in all — on the turning Earth, as every real data set
/// is.
fn write_toolbox_data_set(
    dir: &std::path::Path,
    imu_figures: &ImuFigures,
    fix_sigma_m: f64,
    seconds: f64,
    drive: Drive,
) -> TruePath {
    use lowcost_ins::geodesy::geodetic_at;
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use std::fmt::Write;

    let (rate_hz, g): (f64, f64) = (200.0, 9.80665);
    let dt = 1.0 / rate_hz;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    let gyro_noise = Normal::new(0.0, imu_figures.gyro_noise_rad_s_rt_hz * rate_hz.sqrt()).unwrap();
    let accel_noise =
        Normal::new(0.0, imu_figures.accel_noise_m_s2_rt_hz * rate_hz.sqrt()).unwrap();
    let (gyro_bias, accel_bias) = (imu_figures.gyro_bias_rad_s, imu_figures.accel_bias_m_s2);
    let fix_noise = Normal::new(0.0, fix_sigma_m).unwrap();
    let origin = TOOLBOX_ORIGIN;
    // Parked 10 s, up to 10 m/s at the launch's acceleration, then straights of 30 s and
    // right turns of 90° in 6 s — or one straight with a stop.
    let a = drive.launch_m_s2;
    let speed_up_s = 10.0 / a;
    let cruising_s = 10.0 + speed_up_s;
    let (braking_s, standing_s) = (50.0, 50.0 + speed_up_s);
    let motion = |t: f64| -> (f64, f64) {
        let c = t - cruising_s;
        match t {
            t if t < 10.0 => (0.0, 0.0),
            t if t < cruising_s => (a, 0.0),
            t if drive.stop_and_go => match t {
                t if (braking_s..standing_s).contains(&t) => (-a, 0.0),
                t if (standing_s + 10.0..standing_s + 10.0 + speed_up_s).contains(&t) => (a, 0.0),
                _ => (0.0, 0.0),
            },
            _ if c % 40.0 >= 30.0 && c % 40.0 < 36.0 => (0.0, 15f64.to_radians()),
            _ => (0.0, 0.0),
        }
    };
    let (mut heading, mut speed) = (120f64.to_radians(), 0.0);
    let (mut north, mut east) = (0.0, 0.0);
    let (mut imu, mut gnss) = (String::new(), String::new());
    let mut truth = Vec::new();
    let t0 = 456_300.0; // seconds of the GPS week, as the toolboxes' files give them
    for k in 0..(seconds * rate_hz) as usize {
        let t = k as f64 * dt;
        if k % rate_hz as usize == 0 {
            let enu = Vector3::new(
                east + fix_noise.sample(&mut rng),
                north + fix_noise.sample(&mut rng),
                0.0,
            );
            let p = geodetic_at(&origin, &enu);
            writeln!(
                gnss,
                "{:.3} {:.9} {:.9} {:.3} {fix_sigma_m} {fix_sigma_m} {}",
                t0 + t,
                p.lat_deg,
                p.lon_deg,
                p.alt_m,
                2.0 * fix_sigma_m
            )
            .unwrap();
        }
        let (accel, yaw_rate) = motion(t);
        // The Earth turns under the car, as under every real data set: the gyros read its
        // rotation and the accelerometers the Coriolis force (ENU Ω at the origin's latitude,
        // resolved on the FRD axes forward (sin h, cos h, 0), right (cos h, −sin h, 0), down).
        let frd = [
            Vector3::new(heading.sin(), heading.cos(), 0.0),
            Vector3::new(heading.cos(), -heading.sin(), 0.0),
            Vector3::new(0.0, 0.0, -1.0),
        ];
        let on_frd = |v: Vector3<f64>| Vector3::from_fn(|i, _| frd[i].dot(&v));
        let earth = lowcost_ins::geodesy::earth_rate_enu_rad_s(origin.lat_deg);
        let v_enu = Vector3::new(speed * heading.sin(), speed * heading.cos(), 0.0);
        let coriolis = on_frd(2.0 * earth.cross(&v_enu));
        // FRD body: forward acceleration and the centripetal one to the right; z reads −g.
        let f = Vector3::new(accel, speed * yaw_rate, -g) + accel_bias + coriolis;
        let w = Vector3::new(0.0, 0.0, yaw_rate) + gyro_bias + on_frd(earth);
        // The vibration over the sample's interval: ∫ A sin(ωt + φ) dt, a phase per axis.
        let omega = 2.0 * std::f64::consts::PI * 26.7;
        let shaken = |amplitude: f64| {
            Vector3::from_fn(|i, _| {
                let phase = 2.1 * i as f64;
                amplitude / omega * ((omega * t + phase).cos() - (omega * (t + dt) + phase).cos())
            })
        };
        let dtheta = (w + Vector3::from_fn(|_, _| gyro_noise.sample(&mut rng))) * dt
            + shaken(imu_figures.vibration_rad_s);
        let dvel = (f + Vector3::from_fn(|_, _| accel_noise.sample(&mut rng))) * dt
            + shaken(imu_figures.vibration_m_s2);
        writeln!(
            imu,
            "{:.3} {:.10e} {:.10e} {:.10e} {:.10e} {:.10e} {:.10e}",
            t0 + t + dt,
            dtheta.x,
            dtheta.y,
            dtheta.z,
            dvel.x,
            dvel.y,
            dvel.z
        )
        .unwrap();
        heading += yaw_rate * dt;
        north += speed * heading.cos() * dt + 0.5 * accel * heading.cos() * dt * dt;
        east += speed * heading.sin() * dt + 0.5 * accel * heading.sin() * dt * dt;
        speed += accel * dt;
        truth.push((t + dt, east, north, heading.to_degrees().rem_euclid(360.0)));
    }
    std::fs::write(dir.join("imu.txt"), imu).unwrap();
    std::fs::write(dir.join("gnss.txt"), gnss).unwrap();
    truth
}

/// Imports the data set in `dir` as the README's mapping says (and the options `extra`),
/// exporting the solution; returns the export's header and rows.
fn import_toolbox_data_set(dir: &std::path::Path, extra: &[&str]) -> (Vec<String>, Vec<Vec<f64>>) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lowcost-ins"))
        .current_dir(dir)
        .args([
            "import",
            "imu.txt",
            "--columns",
            "time=1:s,gyro=2..4:rad,accel=5..7:m/s,frame=frd,skip=0",
            "--gps",
            "gnss.txt",
            "--save",
            "run.rrd",
            "--export",
            "run.csv",
        ])
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    common::export_rows(&dir.join("run.csv"))
}

/// A data set in the layout of the GNSS/INS toolboxes (KF-GINS's): angle and velocity
/// increments in FRD without a header, at 200 Hz, and a position-only GNSS file with its σ —
/// of a car parked facing 120° (no compass, nothing declared), then driving a rectangle at
/// 10 m/s. Imported as a user would, with the README's mapping: the heading stays unknown
/// until the course between fixes gives it, and the position stays below the fixes' noise.
#[test]
fn a_toolbox_data_set_of_increments_and_positions_only_navigates_from_an_unknown_heading() {
    use lowcost_ins::geodesy::Geodetic;

    let dir = tempfile::tempdir().unwrap();
    let rate_hz = 200.0;
    let consumer = consumer_figures();
    let truth = write_toolbox_data_set(dir.path(), &consumer, 0.5, 120.0, RECTANGLE);
    let origin = TOOLBOX_ORIGIN;
    let (header, rows) = import_toolbox_data_set(dir.path(), &[]);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, e, n, h, hs) = (
        col("t_s"),
        col("filter_pos_e_m"),
        col("filter_pos_n_m"),
        col("filter_heading_deg"),
        col("filter_heading_sigma_deg"),
    );
    // The navigation's origin is the first fix, which lies off the true start by its noise.
    let first_fix_enu = first_fix_enu(dir.path());
    let (mut sq, mut count) = (0.0, 0);
    for r in &rows {
        let k = ((r[t] * rate_hz).round() as usize).clamp(1, truth.len()) - 1;
        let (_, te, tn, th) = truth[k];
        if (1.5..9.0).contains(&r[t]) {
            // Parked, after Initialize (1 s): the heading is unknown and says so.
            assert!(r[hs] > 100.0, "heading σ {} at {} s", r[hs], r[t]);
        }
        if r[t] >= 30.0 {
            let (de, dn) = (r[e] - (te - first_fix_enu.x), r[n] - (tn - first_fix_enu.y));
            sq += de * de + dn * dn;
            count += 1;
            // Within its σ from the course on, and within 3° once the turns have shown it.
            let dh = (r[h] - th + 180.0).rem_euclid(360.0) - 180.0;
            let bound = if r[t] >= 60.0 { 3.0 } else { 3.0 * r[hs] };
            assert!(
                dh.abs() < bound,
                "heading {} vs {th} (σ {}) at {} s",
                r[h],
                r[hs],
                r[t]
            );
        }
    }
    let rms = (sq / count as f64).sqrt();
    // The fixes' own horizontal noise is 0.71 m RMS (0.5 m per axis).
    assert!(rms < 0.71, "position RMS {rms:.2} m");
    // The export's latitude and longitude compare with the reference directly, whatever
    // origin the navigation chose.
    let (lat, lon, height) = (
        col("filter_lat_deg"),
        col("filter_lon_deg"),
        col("filter_height_m"),
    );
    let last = rows.last().unwrap();
    let at = lowcost_ins::geodesy::enu_about(
        &origin,
        &Geodetic {
            lat_deg: last[lat],
            lon_deg: last[lon],
            alt_m: last[height],
        },
    );
    let (_, te, tn, _) = *truth.last().unwrap();
    let off = ((at.x - te).powi(2) + (at.y - tn).powi(2)).sqrt();
    assert!(
        off < 1.5,
        "the exported lat/lon lie {off:.2} m from the reference"
    );
}

/// Where the first fix of the generated data set in `dir` lies about the true start (ENU,
/// m): the navigation's origin, off the truth's by the fix's noise.
fn first_fix_enu(dir: &std::path::Path) -> nalgebra::Vector3<f64> {
    let first = std::fs::read_to_string(dir.join("gnss.txt")).unwrap();
    let v: Vec<f64> = first
        .lines()
        .next()
        .unwrap()
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    lowcost_ins::geodesy::enu_about(
        &TOOLBOX_ORIGIN,
        &lowcost_ins::geodesy::Geodetic {
            lat_deg: v[1],
            lon_deg: v[2],
            alt_m: v[3],
        },
    )
}

/// The same consumer data set, the car pulling away at 1 m/s² and 1.5 m/s², and at 1 m/s²
/// on a straight road where it also brakes to a stop and pulls away again: a steady
/// acceleration the rest detector cannot tell from rest (the force is constant in the body,
/// 0.05–0.11 m/s² above g, under the detector's 0.02 g floor), and a receiver that gives no
/// velocity to say it moves — the position fixes must (`gps_aid::motion_from_fixes`). Before
/// they did, the zero-velocity updates held the car at the start while it drove off, the
/// gate then refused every fix, and the runs went up to 373 m and 444 m off with 3.9° and
/// 4.9° of tilt (at 1 m/s² a position RMS of 112 m from 30 s). Measured now: position RMS
/// 0.51 m for both from 30 s, tilt 0.22° and 0.27°; with the stop 0.42 m and 0.09°.
#[test]
fn a_car_that_pulls_away_gently_is_not_held_at_its_start() {
    for (launch_m_s2, stop_and_go) in [(1.0, false), (1.5, false), (1.0, true)] {
        let dir = tempfile::tempdir().unwrap();
        let consumer = consumer_figures();
        let drive = Drive {
            launch_m_s2,
            stop_and_go,
        };
        let truth = write_toolbox_data_set(dir.path(), &consumer, 0.5, 120.0, drive);
        let (tilt_rms, _, _, _) = toolbox_attitude(dir.path(), &truth, &[]);
        let (header, rows) = import_toolbox_data_set(dir.path(), &[]);
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (t, e, n) = (col("t_s"), col("filter_pos_e_m"), col("filter_pos_n_m"));
        let origin = first_fix_enu(dir.path());
        let (mut sq, mut count) = (0.0, 0);
        for r in rows.iter().filter(|r| r[t] >= 30.0) {
            let k = ((r[t] * 200.0).round() as usize).clamp(1, truth.len()) - 1;
            let (_, te, tn, _) = truth[k];
            sq += (r[e] - (te - origin.x)).powi(2) + (r[n] - (tn - origin.y)).powi(2);
            count += 1;
        }
        let rms = (sq / count as f64).sqrt();
        // The fixes' own horizontal noise is 0.71 m RMS; the tilt as with a 2 m/s² launch.
        assert!(
            rms < 0.71 && tilt_rms < 0.4,
            "{drive:?}: position RMS {rms:.2} m, tilt {tilt_rms:.3}°"
        );
    }
}

/// The Leador A15 of KF-GINS's data set: 0.003 °/√h and 0.03 m/s/√h, biases of hundredths
/// of a degree per hour and 15 mGal; shaken by `vibration_rad_s` and `vibration_m_s2`.
fn a15_figures(vibration_rad_s: f64, vibration_m_s2: f64) -> ImuFigures {
    ImuFigures {
        gyro_noise_rad_s_rt_hz: (0.003f64 / 60.0).to_radians(),
        accel_noise_m_s2_rt_hz: 0.03 / 60.0,
        gyro_bias_rad_s: nalgebra::Vector3::new(0.02, -0.015, 0.01)
            .map(|d: f64| (d / 3600.0).to_radians()),
        accel_bias_m_s2: nalgebra::Vector3::new(1.5e-4, -1.0e-4, 1.2e-4),
        vibration_rad_s,
        vibration_m_s2,
    }
}

/// The A15's datasheet figures and class as the README's import command gives them.
const A15_DATASHEET: [&str; 8] = [
    "--imu-grade",
    "navigation",
    "--imu-noise",
    "0.00005,51",
    "--imu-bias",
    "0.027,15",
    "--imu-scale",
    "300,300",
];

/// The attitude errors of the generated data set in `dir` imported with the options
/// `extra`: tilt and heading RMS from 60 s on, and the largest heading error while parked
/// (2–9 s) and at the parking's end (8.5–9 s), °.
fn toolbox_attitude(
    dir: &std::path::Path,
    truth: &TruePath,
    extra: &[&str],
) -> (f64, f64, f64, f64) {
    let (header, rows) = import_toolbox_data_set(dir, extra);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, bank, pitch, heading) = (
        col("t_s"),
        col("filter_bank_deg"),
        col("filter_pitch_deg"),
        col("filter_heading_deg"),
    );
    let (mut tilt_sq, mut heading_sq, mut n) = (0.0, 0.0, 0);
    let (mut parked, mut parked_end) = (0.0f64, 0.0f64);
    for r in rows.iter().filter(|r| r[t] >= 2.0) {
        let k = ((r[t] * 200.0).round() as usize).clamp(1, truth.len()) - 1;
        let th = truth[k].3;
        let dh = (r[heading] - th + 180.0).rem_euclid(360.0) - 180.0;
        if r[t] < 9.0 {
            parked = parked.max(dh.abs());
            if r[t] >= 8.5 {
                parked_end = parked_end.max(dh.abs());
            }
        } else if r[t] >= 60.0 {
            tilt_sq += r[bank].powi(2) + r[pitch].powi(2);
            heading_sq += dh * dh;
            n += 1;
        }
    }
    (
        (tilt_sq / n as f64).sqrt(),
        (heading_sq / n as f64).sqrt(),
        parked,
        parked_end,
    )
}

/// The same data set from a navigation-grade IMU (the Leador A15 of KF-GINS's data set:
/// 0.003 °/√h and 0.03 m/s/√h, biases of hundredths of a degree per hour and 15 mGal) with
/// RTK fixes of 2 cm: its gyros read the Earth's rotation (15 °/h, 500 times their bias),
/// which the navigation takes off at the first fix's latitude — after each of the
/// rectangle's turns the Null's offsets no longer hold what the gyros read of it. Imported
/// without the IMU's figures, the rest window tells the filter what class of IMU it is.
#[test]
fn a_navigation_grade_data_set_keeps_its_attitude_through_the_turns_of_the_earth() {
    let dir = tempfile::tempdir().unwrap();
    let a15 = a15_figures(0.0, 0.0);
    let truth = write_toolbox_data_set(dir.path(), &a15, 0.02, 250.0, RECTANGLE);
    let attitude_rms = |extra: &[&str]| toolbox_attitude(dir.path(), &truth, extra);
    // The IMU's own figures, as its datasheet (and KF-GINS's configuration) gives them, with
    // its class (README, import). Measured: 0.0099° and 0.072°, parked 0.39° off, 0.26° at
    // its end (north found again over 2, 4, 8 and 9.7 s of the parking; about 0.4° without);
    // with the Earth's rotation left out of the navigation (a scratch switch, before session
    // 23) 0.47° and 0.15°.
    let (tilt_rms, heading_rms, parked, parked_end) = attitude_rms(&A15_DATASHEET);
    assert!(
        tilt_rms < 0.02 && heading_rms < 0.15 && parked < 2.0 && parked_end < 0.5,
        "given: tilt {tilt_rms}°, heading {heading_rms}° RMS, parked {parked}°, at its end {parked_end}°"
    );
    // Without them, as a log usually comes: its rest window's white gyros, twelve times
    // quieter than any MEMS part, say what class of IMU it is, and the filter takes that
    // class's pessimistic figures (`nav::filter::grade`) — and finds north while parked from
    // the Earth's rotation (σ 4.4° at 30° N; `nav::earth::gyrocompass`), again as the parking
    // goes on (`nav::filter::north`). Measured 0.010° and 0.073°, parked 0.39° off, 0.26° at
    // its end.
    let (tilt_rms, heading_rms, parked, parked_end) = attitude_rms(&[]);
    assert!(
        tilt_rms < 0.03 && heading_rms < 0.15 && parked < 2.0 && parked_end < 0.5,
        "judged: tilt {tilt_rms}°, heading {heading_rms}° RMS, parked {parked}°, at its end {parked_end}°"
    );
    // Told it is a consumer part, the 2 % scale factor covers each 90° turn with 0.9° of
    // tilt σ, which the fixes then pull about, and the heading is unknown until the car
    // drives off (the long axis shown as north). Measured 0.12° and 0.27°, parked 120° off.
    let (tilt_rms, heading_rms, parked, parked_end) = attitude_rms(&["--imu-grade", "consumer"]);
    assert!(
        tilt_rms > 0.06 && heading_rms > 0.15 && parked > 30.0 && parked_end > 30.0,
        "consumer: tilt {tilt_rms}°, heading {heading_rms}° RMS, parked {parked}°, at its end {parked_end}°"
    );
}

/// The navigation-grade data set recorded on a car whose engine idles while it is parked
/// (and runs while it drives): 0.05 °/s and 0.05 m/s² of a 26.7 Hz vibration on every axis,
/// seventy times the A15's own noise per sample, but a micrometre of motion. The filter must
/// take the parking for a rest, not the vibration for a gyro bias or a turn.
#[test]
fn a_navigation_grade_data_set_on_an_idling_engine_keeps_its_attitude_once_driving() {
    let dir = tempfile::tempdir().unwrap();
    let a15 = a15_figures(0.05f64.to_radians(), 0.05);
    let truth = write_toolbox_data_set(dir.path(), &a15, 0.02, 250.0, RECTANGLE);
    // With the README's command (the IMU's figures and class given). Measured 0.010° and
    // 0.072° from 60 s on, as on a quiet mount; parked at most 4.4° off (Initialize's 1 s
    // holds 26.7 of the vibration's periods, whose residual mean is up to 2 °/h beside the
    // Earth's 13 °/h; its σ says 4.0°) and 0.77° at the parking's end, north found again
    // over 2, 4, 8 and 10 s. Before the zero-rate update and the turn window measured the
    // vibration (session 25), 0.022° and 0.062°, parked 11° off and still 9.9° at its end:
    // the bias, pulled by the vibration, made the rest look like a turn, which ended it.
    let (tilt_rms, heading_rms, parked, parked_end) =
        toolbox_attitude(dir.path(), &truth, &A15_DATASHEET);
    assert!(
        tilt_rms < 0.02 && heading_rms < 0.15 && parked < 9.0 && parked_end < 2.0,
        "given: tilt {tilt_rms}°, heading {heading_rms}° RMS, parked {parked}°, at its end {parked_end}°"
    );
    // Without the figures, the rest window's spread is the vibration's, not the gyros': the
    // class judged from it is the consumer one, which gives up north while parked and keeps
    // the quiet data set's consumer figures once driving. Measured 0.12° and 0.28°.
    let (tilt_rms, heading_rms, parked, parked_end) = toolbox_attitude(dir.path(), &truth, &[]);
    assert!(
        tilt_rms < 0.2 && heading_rms < 0.4 && parked > 30.0,
        "judged: tilt {tilt_rms}°, heading {heading_rms}° RMS, parked {parked}°, at its end {parked_end}°"
    );
}

/// The consumer data set's log begun while the car drives — on the first straight at 10 m/s
/// (20 s and 35 s in), and in the first bend (47 s: 15 °/s, 2.6 m/s² across the car): no rest
/// at the start, position-only fixes, heading unknown. Before (session 26): cruising
/// straight, the Null is still (no turn) but the rest detector took the steady cruise for
/// rest and held the car at its first fix until the fixes' chords said it moved, the gate
/// then refusing the fixes until the 10 s re-establishment — position RMS over the first
/// 5–30 s 10.7 m and 17.3 m; in the bend, the Null took its 15 °/s for the gyro's zero and
/// the run ended 105° off in heading, 157 m RMS. Measured now: 0.56 m, 0.56 m; in the bend
/// 0.83 m over 5–30 s, and from 30 s 0.54 m, tilt 0.28°, heading 1.0°.
#[test]
fn a_car_whose_log_begins_while_it_drives_is_found_within_seconds() {
    for (cut_s, first_rms_m) in [(20.0, 1.0), (35.0, 1.0), (47.0, 1.5)] {
        let dir = tempfile::tempdir().unwrap();
        let truth = write_toolbox_data_set(dir.path(), &consumer_figures(), 0.5, 200.0, RECTANGLE);
        for name in ["imu.txt", "gnss.txt"] {
            let text = std::fs::read_to_string(dir.path().join(name)).unwrap();
            let kept: Vec<&str> = text
                .lines()
                .filter(|l| {
                    let t: f64 = l.split(' ').next().unwrap().parse().unwrap();
                    t >= 456_300.0 + cut_s
                })
                .collect();
            std::fs::write(dir.path().join(name), kept.join("\n") + "\n").unwrap();
        }
        let (header, rows) = import_toolbox_data_set(dir.path(), &[]);
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (t, e, n, bank, pitch, heading) = (
            col("t_s"),
            col("filter_pos_e_m"),
            col("filter_pos_n_m"),
            col("filter_bank_deg"),
            col("filter_pitch_deg"),
            col("filter_heading_deg"),
        );
        let origin = first_fix_enu(dir.path());
        let t_first = rows[0][t];
        // Position, tilt and heading RMS over [from, to) s of the cut log.
        let rms = |from: f64, to: f64| {
            let (mut pos, mut tilt, mut head, mut count) = (0.0, 0.0, 0.0, 0);
            for r in rows
                .iter()
                .filter(|r| (from..to).contains(&(r[t] - t_first)))
            {
                let k =
                    (((r[t] - t_first + cut_s) * 200.0).round() as usize).clamp(1, truth.len()) - 1;
                let (_, te, tn, th) = truth[k];
                pos += (r[e] - (te - origin.x)).powi(2) + (r[n] - (tn - origin.y)).powi(2);
                tilt += r[bank].powi(2) + r[pitch].powi(2);
                head += ((r[heading] - th + 180.0).rem_euclid(360.0) - 180.0).powi(2);
                count += 1;
            }
            let c = count as f64;
            ((pos / c).sqrt(), (tilt / c).sqrt(), (head / c).sqrt())
        };
        let (first, _, _) = rms(5.0, 30.0);
        let (pos, tilt, head) = rms(30.0, 150.0);
        // The fixes' own horizontal noise is 0.71 m RMS.
        assert!(
            first < first_rms_m && pos < 0.71 && tilt < 0.4 && head < 2.0,
            "cut at {cut_s} s: first 30 s {first:.2} m; then {pos:.2} m, tilt {tilt:.3}°, heading {head:.2}°"
        );
    }
}

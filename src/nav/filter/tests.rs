//! The filter's tests: start, aiding, rest, faults, GPS, the scale states, robustness.

use super::*;
use crate::attitude::EulerAngles;

const G: f64 = STANDARD_GRAVITY_M_S2;

/// A sample of an ideal IMU, but for a tiny deterministic jitter (a live sensor's values
/// never repeat exactly; a noiseless one would read as stuck).
fn sample(t_s: f64, world_from_body: &UnitQuaternion<f64>, rate: Vector3<f64>) -> SiSample {
    let jitter = (t_s * 7919.0).sin() * 1e-5;
    SiSample {
        seq: 0,
        t_s,
        accel_body_m_s2: world_from_body.inverse() * Vector3::new(0.0, 0.0, G)
            + Vector3::new(jitter, -jitter, jitter),
        gyro_body_rad_s: rate + Vector3::new(-jitter, jitter, jitter) * 0.1,
        mag_body_ut: Some(world_from_body.inverse() * Vector3::new(0.0, 21.5, -43.0)),
        temp_c: None,
    }
}

/// A filter aligned on a still board at `truth` over one second at 100 Hz.
fn aligned(truth: &UnitQuaternion<f64>, settings: FilterSettings) -> (Filter, f64) {
    let mut f = Filter::new(settings);
    let mut ev = Vec::new();
    let mut t = 0.0;
    for _ in 0..100 {
        f.process(&sample(t, truth, Vector3::zeros()), &mut ev);
        t += 0.01;
    }
    f.initialize(None, &mut ev);
    (f, t)
}

#[test]
fn a_tilted_start_is_kept_as_tilt_and_the_heading_comes_from_the_compass() {
    let truth = EulerAngles::from_degrees(20.0, -35.0, 70.0).to_quaternion();
    let (f, _) = aligned(&truth, FilterSettings::for_unknown_imu());
    let s = f.solution();
    assert!(s.tilt_error_rad(&truth).to_degrees() < 1e-6);
    assert!(s.heading_error_rad(&truth).to_degrees().abs() < 1e-6);
    assert!(s.accel_bias_body_m_s2.norm() == 0.0);
}

#[test]
fn gravity_pulls_a_wrong_tilt_back_and_the_compass_a_wrong_heading() {
    let truth = EulerAngles::from_degrees(10.0, 5.0, 30.0).to_quaternion();
    let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
    // Knock the estimate off by 3° of tilt and 10° of heading.
    f.world_from_body =
        UnitQuaternion::from_euler_angles(3f64.to_radians(), 0.0, 10f64.to_radians())
            * f.world_from_body;
    f.p[(ATT, ATT)] = 0.1;
    f.p[(ATT + 1, ATT + 1)] = 0.1;
    f.p[(ATT + 2, ATT + 2)] = 0.1;
    let mut ev = Vec::new();
    for _ in 0..3000 {
        f.process(&sample(t, &truth, Vector3::zeros()), &mut ev);
        t += 0.01;
    }
    let s = f.solution();
    // At rest a tilt error and a horizontal accelerometer bias look the same; the filter
    // splits the 3° by their priors, so what is left of the tilt is bounded by the bias
    // prior (σ_ba/g = 0.29°), and tilt and bias together explain the plumb line exactly.
    let tilt_deg = s.tilt_error_rad(&truth).to_degrees();
    let prior_deg = (f.settings.initial_accel_bias_m_s2 / G).to_degrees();
    assert!(
        tilt_deg < prior_deg,
        "tilt {tilt_deg}° vs prior {prior_deg}°"
    );
    let f_body = truth.inverse() * Vector3::new(0.0, 0.0, G) - s.accel_bias_body_m_s2;
    let apparent = (s.world_from_body * f_body)
        .angle(&Vector3::z())
        .to_degrees();
    assert!(apparent < 0.01, "plumb line off by {apparent}°");
    // The compass at one 20° measurement per 2 × 0.5 s of epochs
    // (`MagSettings::distortion_time_s`): after 30 s its σ is about 20°/√30 ≈ 3.7° — not the
    // 0.5° that 50 independent measurements a second would claim — and the 10° error, weighed
    // against the knock's σ of 18°, shrinks to 10° · 3.6²/18² ≈ 0.4°.
    let heading_deg = s.heading_error_rad(&truth).to_degrees().abs();
    let sigma_deg = s.sigma.unwrap().attitude_world_rad.z.to_degrees();
    assert!(
        heading_deg < 1.0,
        "heading {heading_deg}° with σ {sigma_deg}°"
    );
    assert!((2.5..5.0).contains(&sigma_deg), "σ {sigma_deg}°");
}

/// A board turning at 20 °/s with its heading knocked off by 10°: the compass pulls it back,
/// but one distortion lasts 2 × 0.5 s of epochs (`MagSettings::distortion_time_s`), so its
/// σ is what one 20° measurement per second gives against the gyros' 2 % scale term
/// (about 3.7°), not what 50 independent ones a second would (about 1.4°).
#[test]
fn the_compass_pulls_a_wrong_heading_back_in_motion_one_measurement_per_distortion() {
    let start = EulerAngles::from_degrees(10.0, 5.0, 30.0).to_quaternion();
    let (mut f, mut t) = aligned(&start, FilterSettings::for_unknown_imu());
    f.world_from_body =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians()) * f.world_from_body;
    f.p[(ATT + 2, ATT + 2)] = 0.1;
    let rate_rad_s = 20f64.to_radians();
    // Turning about the world's vertical, the body rate is constant.
    let body_rate = start.inverse() * Vector3::new(0.0, 0.0, rate_rad_s);
    let (t0, mut truth) = (t, start);
    let mut ev = Vec::new();
    let mut accepted = 0;
    for _ in 0..3000 {
        truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rate_rad_s * (t - t0)) * start;
        f.process(&sample(t, &truth, body_rate), &mut ev);
        let d = f.diagnostics();
        if d.epoch && d.aids[AidKind::MagHeading.index()].status == AidStatus::Accepted {
            accepted += 1;
        }
        t += 0.01;
    }
    assert!(accepted > 1000, "{accepted} compass epochs accepted");
    let s = f.solution();
    let heading_deg = s.heading_error_rad(&truth).to_degrees().abs();
    let sigma_deg = s.sigma.unwrap().attitude_world_rad.z.to_degrees();
    assert!(
        heading_deg < 2.0,
        "heading {heading_deg}° with σ {sigma_deg}°"
    );
    assert!(
        (2.5..6.0).contains(&sigma_deg),
        "σ {sigma_deg}°: not one measurement per distortion"
    );
}

/// The gate judges one epoch by one measurement's σ, not by the spread one: a field turned by
/// 120° in the horizontal (the norm and dip unchanged) is refused — 4.2σ against the 20° of
/// the measurement and the 20° of the heading at Initialize — though the spread σ, 20° × √50,
/// would let it through.
#[test]
fn a_compass_turned_far_beyond_one_measurements_sigma_is_refused_by_the_gate() {
    let start = UnitQuaternion::identity();
    let (mut f, mut t) = aligned(&start, FilterSettings::for_unknown_imu());
    let rate_rad_s = 20f64.to_radians();
    let body_rate = Vector3::new(0.0, 0.0, rate_rad_s);
    let (t0, mut truth) = (t, start);
    let turned = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 120f64.to_radians());
    let mut ev = Vec::new();
    let mut gated = 0;
    for _ in 0..500 {
        truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rate_rad_s * (t - t0)) * start;
        let mut s = sample(t, &truth, body_rate);
        s.mag_body_ut = s
            .mag_body_ut
            .map(|m| truth.inverse() * (turned * (truth * m)));
        f.process(&s, &mut ev);
        let d = f.diagnostics();
        if d.epoch {
            assert_ne!(
                d.aids[AidKind::MagHeading.index()].status,
                AidStatus::Accepted
            );
            gated +=
                usize::from(d.aids[AidKind::MagHeading.index()].status == AidStatus::RejectedGate);
        }
        t += 0.01;
    }
    assert!(gated > 100, "{gated} epochs gated");
    let heading_deg = f.solution().heading_error_rad(&truth).to_degrees().abs();
    assert!(heading_deg < 1.0, "heading dragged by {heading_deg}°");
}

#[test]
fn input_that_is_not_a_number_never_reaches_the_state() {
    let truth = UnitQuaternion::identity();
    let (mut f, t) = aligned(&truth, FilterSettings::for_unknown_imu());
    let before = f.solution();
    let mut ev = Vec::new();
    let mut bad = sample(t, &truth, Vector3::zeros());
    bad.gyro_body_rad_s.x = f64::NAN;
    f.process(&bad, &mut ev);
    bad.accel_body_m_s2.z = f64::INFINITY;
    bad.gyro_body_rad_s.x = 0.0;
    f.process(&bad, &mut ev);
    assert_eq!(f.solution(), before);
    assert_eq!(ev, [FilterEvent::NonFinite]);
    assert_eq!(f.non_finite_skipped(), 2);
}

#[test]
fn a_stuck_channel_is_reported_and_its_epochs_refuse_aiding() {
    let truth = UnitQuaternion::identity();
    let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
    let mut ev = Vec::new();
    // Every channel noisy except wz, which sticks at one value.
    for k in 0..400 {
        let mut s = sample(t, &truth, Vector3::zeros());
        let jitter = if k % 2 == 0 { 1e-4 } else { -1e-4 };
        s.accel_body_m_s2 += Vector3::repeat(jitter);
        s.gyro_body_rad_s = Vector3::new(jitter, -jitter, 0.001);
        f.process(&s, &mut ev);
        t += 0.01;
    }
    assert!(ev.contains(&FilterEvent::Stuck { channel: "wz" }), "{ev:?}");
    let d = f.diagnostics();
    assert!(d.sensor_fault);
    assert_eq!(
        d.aids[AidKind::Gravity.index()].status,
        AidStatus::RejectedSensorFault
    );
    assert_eq!(
        d.aids[AidKind::ZeroRate.index()].status,
        AidStatus::RejectedSensorFault
    );
}

/// An IMU whose range the filter does not know: a swing faster than its gyro's range
/// reads the rail again and again — reported as saturated and its epochs refused — while a
/// fast swing within the range (its readings changing) is not.
#[test]
fn a_clipped_channel_of_an_unknown_range_is_found_from_its_repeated_peak() {
    let truth = UnitQuaternion::identity();
    let swing = |clip: Option<f64>| {
        let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
        let mut ev = Vec::new();
        let mut faults = 0;
        for k in 0..60 {
            // Up to 600 °/s about z and back, as a swung foot.
            let rate = 600f64.to_radians() * (std::f64::consts::PI * k as f64 / 60.0).sin();
            let read = clip.map_or(rate, |c| rate.min(c));
            // (The helper's jitter stays on the other channels; a rail is exact.)
            let mut s = sample(t, &truth, Vector3::zeros());
            s.gyro_body_rad_s.z = read;
            f.process(&s, &mut ev);
            faults += usize::from(f.diagnostics().epoch && f.diagnostics().sensor_fault);
            t += 0.01;
        }
        (ev, faults)
    };
    let (ev, faults) = swing(Some(500f64.to_radians()));
    assert!(
        ev.contains(&FilterEvent::Saturated { gyro: true }),
        "{ev:?}"
    );
    assert!(faults > 0);
    let (ev, faults) = swing(None);
    assert!(
        !ev.iter()
            .any(|e| matches!(e, FilterEvent::Saturated { .. })),
        "{ev:?}"
    );
    assert_eq!(faults, 0);
}

#[test]
fn a_board_at_rest_learns_its_gyro_bias_and_keeps_its_heading() {
    let truth = EulerAngles::from_degrees(0.0, 0.0, 0.0).to_quaternion();
    let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
    let bias = Vector3::new(0.02, -0.01, 0.03).map(f64::to_radians);
    let mut ev = Vec::new();
    let h0 = f.solution().angles.heading_rad;
    for _ in 0..3000 {
        let mut s = sample(t, &truth, bias);
        s.mag_body_ut = None;
        f.process(&s, &mut ev);
        t += 0.01;
    }
    let sol = f.solution();
    let sigma = sol.sigma.unwrap().gyro_bias_body_rad_s;
    for k in 0..3 {
        assert!(
            (sol.gyro_bias_body_rad_s[k] - bias[k]).abs() < 3.0 * sigma[k].max(1e-5),
            "{k}"
        );
    }
    assert!(f.diagnostics().at_rest);
    let zr = f.diagnostics().aids[AidKind::ZeroRate.index()];
    assert_eq!(zr.status, AidStatus::Accepted, "{zr:?}");
    let drift = (sol.angles.heading_rad - h0).to_degrees().abs();
    assert!(drift < 0.05, "heading drifted {drift}°");
    assert!(sol.position_world_m.norm() < 1e-3);
}

/// A filter aligned level and at rest, then run through segments of (the rate its z gyro
/// reads, the board's true rate about up, seconds), °/s; returns the estimated and the
/// true heading change, deg.
fn heading_change_deg(segments: &[(f64, f64, f64)]) -> (f64, f64) {
    let (mut f, mut t) = aligned(
        &UnitQuaternion::identity(),
        FilterSettings::for_unknown_imu(),
    );
    let h0 = f.solution().angles.heading_rad;
    let mut truth = UnitQuaternion::identity();
    let mut ev = Vec::new();
    let dt = 0.01;
    for &(read_deg_s, true_deg_s, seconds) in segments {
        for _ in 0..(seconds / dt).round() as usize {
            let turn = Vector3::z() * true_deg_s.to_radians() * dt;
            truth *= UnitQuaternion::from_scaled_axis(turn);
            let mut s = sample(t, &truth, Vector3::z() * read_deg_s.to_radians());
            s.mag_body_ut = None;
            f.process(&s, &mut ev);
            t += dt;
        }
    }
    let change = |q: &UnitQuaternion<f64>, h: f64| {
        crate::attitude::wrap_pi(EulerAngles::from_quaternion(q).heading_rad - h).to_degrees()
    };
    (change(&f.world_from_body, h0), change(&truth, 0.0))
}

#[test]
fn a_board_at_rest_holds_its_attitude_against_its_gyros_noise() {
    const SEED: u64 = 1;
    // White noise on the z gyro (uniform, ±0.2 °/s per sample at 100 Hz, from the Null
    // on, so that the filter measures it there) of a board that stays still: its random
    // walk is what integrating the gyros at rest leaves in the heading, which no bias
    // estimate removes (the noise has no bias). Held, at most the detector's hold time
    // (0.3 s) of it gets through before rest is declared.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(SEED);
    let mut noise_rad_s = move || rng.random_range(-1.0..1.0) * 0.2f64.to_radians();
    let level = UnitQuaternion::identity();
    let mut f = Filter::new(FilterSettings::for_unknown_imu());
    let mut ev = Vec::new();
    let (dt, mut t) = (0.01, 0.0);
    let mut step = |f: &mut Filter, t: &mut f64, rate_rad_s: f64| {
        let mut s = sample(*t, &level, Vector3::z() * rate_rad_s);
        s.mag_body_ut = None;
        f.process(&s, &mut ev);
        *t += dt;
    };
    for _ in 0..100 {
        step(&mut f, &mut t, noise_rad_s());
    }
    f.initialize(None, &mut Vec::new());
    let h0 = f.solution().angles.heading_rad;
    let mut integrated_rad = 0.0;
    for _ in 0..6000 {
        let r = noise_rad_s();
        integrated_rad += r * dt;
        step(&mut f, &mut t, r);
    }
    let moved_rad = crate::attitude::wrap_pi(f.solution().angles.heading_rad - h0);
    assert!(
        integrated_rad.abs().to_degrees() > 0.03,
        "the noise's walk, {}°, is too small to tell",
        integrated_rad.to_degrees()
    );
    assert!(
        moved_rad.abs() < 0.2 * integrated_rad.abs(),
        "heading moved {}° where the gyros alone turned {}°",
        moved_rad.to_degrees(),
        integrated_rad.to_degrees()
    );
}

#[test]
fn a_slow_turn_below_the_detectors_threshold_is_no_rest() {
    // 0.4 °/s for 20 s, below the per-sample threshold (the floor of 0.5 °/s for an
    // unknown IMU): the mean rate over the window says it turns, so it is neither held
    // nor learnt as gyro bias, and the whole 8° count.
    let (estimated, truth) = heading_change_deg(&[(0.0, 0.0, 2.0), (0.4, 0.4, 20.0)]);
    assert!((truth.abs() - 8.0).abs() < 1e-6, "{truth}");
    assert!(
        (estimated - truth).abs() < 0.05,
        "{estimated}° for {truth}°"
    );
}

#[test]
fn a_turn_that_ends_a_rest_keeps_its_start_below_the_detectors_threshold() {
    // A turn whose first 0.25 s are slow enough to pass for rest (0.4 °/s), then 9 s at
    // 10 °/s: the turns held within the detector's hold time before the rest ended are
    // applied then, so the slow start counts. (Held for good, it would be 0.1° short.)
    let (estimated, truth) =
        heading_change_deg(&[(0.0, 0.0, 2.0), (0.4, 0.4, 0.25), (10.0, 10.0, 9.0)]);
    assert!((truth.abs() - 90.1).abs() < 1e-6, "{truth}");
    assert!(
        (estimated - truth).abs() < 0.02,
        "{estimated}° for {truth}°"
    );
}

#[test]
fn a_magnet_next_to_the_board_is_rejected_and_does_not_drag_the_heading() {
    let truth = UnitQuaternion::identity();
    let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
    let mut ev = Vec::new();
    let h0 = f.solution().angles.heading_rad;
    for _ in 0..500 {
        let mut s = sample(t, &truth, Vector3::zeros());
        // A magnet: 60 µT more along x.
        s.mag_body_ut = s.mag_body_ut.map(|m| m + Vector3::new(60.0, 0.0, 0.0));
        f.process(&s, &mut ev);
        t += 0.01;
    }
    let d = f.diagnostics();
    assert!(d.mag_disturbed);
    assert_eq!(
        d.aids[AidKind::MagHeading.index()].status,
        AidStatus::RejectedDisturbance
    );
    let drift = (f.solution().angles.heading_rad - h0).to_degrees().abs();
    assert!(drift < 0.05, "heading dragged by {drift}°");
}

/// A log without a compass or a declaration (a car's data set parked facing east): the
/// heading stays where Initialize put it, with a σ of 104°, no update moving it, until
/// position-only fixes 1 s apart give the course; then it is east.
#[test]
fn an_unknown_heading_waits_for_the_course_of_position_only_fixes() {
    let truth = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -90f64.to_radians());
    let imu = |t_s: f64, accel_world: Vector3<f64>| SiSample {
        accel_body_m_s2: truth.inverse() * (accel_world + Vector3::new(0.0, 0.0, G)),
        mag_body_ut: None,
        ..sample(t_s, &truth, Vector3::zeros())
    };
    let mut f = Filter::new(FilterSettings::for_unknown_imu());
    let mut ev = Vec::new();
    let mut t = 0.0;
    for _ in 0..100 {
        f.process(&imu(t, Vector3::zeros()), &mut ev);
        t += 0.01;
    }
    f.initialize(None, &mut ev);
    assert!(
        ev.iter().any(|e| matches!(
            e,
            FilterEvent::Started {
                heading: HeadingStart::Unknown,
                ..
            }
        )),
        "{ev:?}"
    );
    let heading_deg = |f: &Filter| f.solution().angles.heading_rad.to_degrees();
    let start_deg = heading_deg(&f);
    let sigma_deg = |f: &Filter| {
        f.solution()
            .sigma
            .unwrap()
            .attitude_world_rad
            .z
            .to_degrees()
    };
    assert!((sigma_deg(&f) - 103.9).abs() < 0.1, "{}", sigma_deg(&f));
    // 2 m/s² east for 5 s, then 10 m/s; an RTK-like fix (5 cm) every second.
    let (t0, mut east_m, mut speed) = (t, 0.0, 0.0);
    for k in 0..1500 {
        let accel = if t - t0 < 5.0 { 2.0 } else { 0.0 };
        if k % 100 == 0 {
            let fix = GpsFix {
                accuracy_m: 0.05,
                ..gps_fix(t)
            };
            let recs = f.gps(&fix, Some(Vector3::new(east_m, 0.0, 0.0)), &mut ev);
            // The fixes are taken from the second on: a heading unknown leaves the
            // velocity's direction unknown, and its covariance says so.
            if k > 0 {
                assert_eq!(recs[0].status, AidStatus::Accepted, "at {t} s");
            }
            if !ev
                .iter()
                .any(|e| matches!(e, FilterEvent::HeadingFromCourse { .. }))
            {
                let moved = (heading_deg(&f) - start_deg).abs();
                // (The strapdown turns it by the jitter of the samples only.)
                assert!(
                    moved < 1e-3,
                    "an unknown heading moved by {moved}° at {t} s"
                );
            }
        }
        f.process(&imu(t, Vector3::new(accel, 0.0, 0.0)), &mut ev);
        east_m += speed * 0.01 + 0.5 * accel * 1e-4;
        speed += accel * 0.01;
        t += 0.01;
    }
    assert!(
        ev.iter()
            .any(|e| matches!(e, FilterEvent::HeadingFromCourse { .. })),
        "{ev:?}"
    );
    assert!((heading_deg(&f) - 90.0).abs() < 1.0, "{}", heading_deg(&f));
    assert!(sigma_deg(&f) < 3.0, "{}", sigma_deg(&f));
    let v = f.solution().velocity_world_m_s;
    assert!((v - Vector3::new(speed, 0.0, 0.0)).norm() < 0.1, "{v:?}");
}

fn gps_fix(t_s: f64) -> GpsFix {
    GpsFix {
        t_s,
        position: None,
        accuracy_m: 2.0,
        satellites: 8,
        nmea: Vec::new(),
    }
}

/// A still board with 1 Hz fixes at `fix_at(t)`; returns the records of every fix.
fn still_with_fixes(
    seconds: usize,
    fix_at: &dyn Fn(f64) -> Option<Vector3<f64>>,
    ev: &mut Vec<FilterEvent>,
) -> (Filter, Vec<[AidRecord; 2]>) {
    let truth = UnitQuaternion::identity();
    let (mut f, mut t) = aligned(&truth, FilterSettings::for_unknown_imu());
    let mut records = Vec::new();
    for k in 0..seconds * 100 {
        if k % 100 == 0 {
            records.push(f.gps(&gps_fix(t), fix_at(t), ev));
        }
        f.process(&sample(t, &truth, Vector3::zeros()), ev);
        t += 0.01;
    }
    (f, records)
}

#[test]
fn the_first_fix_sets_the_position_and_a_100_m_jump_is_refused_by_the_gate() {
    let home = Vector3::new(120.0, -40.0, 3.0);
    let mut ev = Vec::new();
    let (f, recs) = still_with_fixes(
        30,
        &|t| {
            Some(if (19.5..20.5).contains(&t) {
                home + Vector3::new(100.0, 0.0, 0.0)
            } else {
                home
            })
        },
        &mut ev,
    );
    assert_eq!(recs[0][0].status, AidStatus::Reset);
    assert!(
        matches!(ev[0], FilterEvent::GpsPositionSet { .. }),
        "{ev:?}"
    );
    let statuses: Vec<_> = recs
        .iter()
        .map(|r| (r[0].status, r[0].test_ratio))
        .collect();
    assert!(
        recs[1..19]
            .iter()
            .all(|r| r[0].status == AidStatus::Accepted),
        "{statuses:?}"
    );
    // The fix at 20 s (index 19; the first is at 1 s).
    assert_eq!(recs[19][0].status, AidStatus::RejectedGate);
    assert!(recs[19][0].test_ratio > 1000.0);
    assert_eq!(recs[20][0].status, AidStatus::Accepted);
    assert!((f.solution().position_world_m - home).norm() < 0.05);
    // There and back: the chords on both sides of the jump disagree, so the fixes never say
    // the board moves, and the velocity keeps its σ.
    assert!(
        !ev.iter()
            .any(|e| matches!(e, FilterEvent::VelocityWidened { .. })),
        "{ev:?}"
    );
}

#[test]
fn an_outage_is_reported_the_sigma_grows_and_a_lasting_offset_is_taken_after_ten_seconds() {
    let home = Vector3::new(5.0, 5.0, 0.0);
    let moved = home + Vector3::new(0.0, 50.0, 0.0);
    let mut ev = Vec::new();
    let (f, recs) = still_with_fixes(
        40,
        &|t| match t {
            t if (9.5..14.5).contains(&t) => None,
            t if t >= 19.5 => Some(moved),
            _ => Some(home),
        },
        &mut ev,
    );
    assert!(ev.iter().any(|e| matches!(e, FilterEvent::GpsLost { .. })));
    assert!(
        ev.iter().any(
            |e| matches!(e, FilterEvent::GpsRegained { gap_s } if (*gap_s - 5.0).abs() < 1e-6)
        )
    );
    // Refused from 20 s on, fix after fix, then re-established 10 s later.
    assert!(
        recs[19..29]
            .iter()
            .all(|r| r[0].status == AidStatus::RejectedGate)
    );
    assert_eq!(recs[29][0].status, AidStatus::Reset);
    assert!(ev.iter().any(|e| matches!(
        e,
        FilterEvent::GpsReestablished {
            velocity: false,
            ..
        }
    )));
    assert!((f.solution().position_world_m - moved).norm() < 0.5);
}

#[test]
fn a_fix_with_absurd_accuracy_is_refused_and_reported_once() {
    let (mut f, t) = aligned(
        &UnitQuaternion::identity(),
        FilterSettings::for_unknown_imu(),
    );
    let mut ev = Vec::new();
    for k in 0..3 {
        let fix = GpsFix {
            accuracy_m: -1.0,
            ..gps_fix(t + k as f64)
        };
        let placed = Some(Vector3::zeros());
        assert_eq!(
            f.gps(&fix, placed, &mut ev)[0].status,
            AidStatus::RejectedFix
        );
    }
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert!(f.solution().position_world_m.norm() == 0.0);
}

/// Tumbling about all three axes at up to 200 °/s for a minute, no rest; returns the
/// filter and the true attitude at the end.
fn tumbled(settings: FilterSettings) -> (Filter, UnitQuaternion<f64>) {
    let (mut f, mut t) = aligned(&UnitQuaternion::identity(), settings);
    let mut q = UnitQuaternion::identity();
    let mut ev = Vec::new();
    let dt = 0.005;
    for k in 0..12_000 {
        let s_ = k as f64 * dt;
        let w = Vector3::new(
            (1.3 * s_).sin() * 3.0,
            (0.7 * s_).cos() * 2.5,
            (0.3 * s_).sin() * 3.5,
        );
        q = crate::nav::strapdown::quaternion_step(&q, &w, &w, dt);
        let mut s = sample(t, &q, w);
        s.mag_body_ut = None;
        f.process(&s, &mut ev);
        t += dt;
    }
    (f, q)
}

#[test]
fn the_scale_states_learn_a_gyros_sensitivity_error_from_the_rests_between_turns() {
    // The foot walk's consumer IMU, whose x gyro reads 0.4 % high (its datasheet's
    // ±0.5 %): rolled by 90° and back, resting 3 s after each turn, for a minute. Each
    // turn leaves a tilt error of 0.36°, which each rest's zero-velocity updates see; the
    // turns' rates tell that it was the x gyro's scale and not its bias.
    let (board, _) = crate::board::BoardDescription::builtin("icm42688").expect("built in");
    // The accelerometers here are ideal, and known to be: with their own scale and
    // cross-axis states free, each rest's plumb line could be their misalignment as well
    // as the tilt (0.21° left at the end), which is not what this test is about.
    let settings = FilterSettings {
        accel_sensitivity_sigma: Vector3::zeros(),
        accel_cross_axis_sigma_rad: Vector3::zeros(),
        ..FilterSettings::from_board(&board)
    };
    let prior = settings.gyro_sensitivity_sigma.x;
    let (mut f, mut t) = aligned(&UnitQuaternion::identity(), settings);
    let sensitivity_error = 0.004;
    let dt = 0.005;
    let mut q = UnitQuaternion::identity();
    let mut w_prev = Vector3::zeros();
    let mut ev = Vec::new();
    for _ in 0..8 {
        let quarter = std::f64::consts::FRAC_PI_2;
        for (rate, secs) in [(quarter, 1.0), (0.0, 3.0), (-quarter, 1.0), (0.0, 3.0)] {
            for _ in 0..(secs / dt) as usize {
                let w = Vector3::new(rate, 0.0, 0.0);
                q = crate::nav::strapdown::quaternion_step(&q, &w_prev, &w, dt);
                w_prev = w;
                t += dt;
                let mut s = sample(t, &q, w);
                s.gyro_body_rad_s.x *= 1.0 + sensitivity_error;
                f.process(&s, &mut ev);
            }
        }
    }
    let estimate = f.gyro_error[(0, 0)];
    let sigma = f.covariance()[(SG, SG)].sqrt();
    assert!(
        sigma < prior / 3.0,
        "σ {sigma} of a prior {prior}: not learnt"
    );
    assert!(
        (estimate - sensitivity_error).abs() < 3.0 * sigma,
        "E_xx {estimate} ± {sigma}, truth {sensitivity_error}"
    );
    // The rate is corrected by it: the attitude ends within a tenth of a turn's error.
    let tilt_deg = f.solution().tilt_error_rad(&q).to_degrees();
    assert!(tilt_deg < 0.036, "tilt error {tilt_deg}°");
}

/// Strides of a level board along its y axis (1 s of a sine of acceleration, 1.59 m, then
/// 0.6 s still), with the z accelerometer reading 0.5 % of the forward specific force, as
/// a tilted sensitive axis does. Each stride's velocity is back to zero when it stops, so
/// no zero-velocity update sees the error — yet it lifts the height by 0.5 % of the
/// distance, every stride the same way. With the accelerometers' scale and cross-axis
/// states A that drift is in the covariance; with A as white noise it was not (the foot
/// walk's position NEES 40).
fn strides_with_a_tilted_z_accelerometer(settings: FilterSettings) -> (f64, f64) {
    let level = UnitQuaternion::identity();
    let (mut f, mut t) = aligned(&level, settings);
    let mut ev = Vec::new();
    let dt = 0.005;
    let (peak_m_s2, stride_s, still_s) = (10.0, 1.0, 0.6);
    for _ in 0..60 {
        for k in 0..((stride_s + still_s) / dt) as usize {
            let ts = k as f64 * dt;
            let forward = if ts < stride_s {
                peak_m_s2 * (2.0 * std::f64::consts::PI * ts / stride_s).sin()
            } else {
                0.0
            };
            t += dt;
            let mut s = sample(t, &level, Vector3::zeros());
            s.accel_body_m_s2.y += forward;
            s.accel_body_m_s2.z += 0.005 * forward;
            f.process(&s, &mut ev);
        }
    }
    let sol = f.solution();
    let sigma = sol.sigma.expect("initialised").position_world_m.z;
    (sol.position_world_m.z, sigma)
}

#[test]
fn an_accelerometers_cross_axis_error_that_no_stance_sees_is_in_the_covariance() {
    let (board, _) = crate::board::BoardDescription::builtin("icm42688").expect("built in");
    let (height_m, sigma_m) =
        strides_with_a_tilted_z_accelerometer(FilterSettings::from_board(&board));
    // 95 m walked: the tilt lifts the height by ~0.48 m, which stays (nothing observes
    // it) and which the filter's σ now covers.
    assert!(height_m.abs() > 0.2, "height error {height_m} m");
    assert!(
        height_m.abs() < 3.0 * sigma_m,
        "height error {height_m} m, σ {sigma_m} m"
    );
}

#[test]
fn the_gyro_biass_fast_part_is_forgotten_in_motion_and_its_slow_part_kept() {
    let board = crate::board::BoardDescription::seed();
    let settings = FilterSettings::from_board(&board);
    let tau_s = settings.noise.bias_figures().gyro_bias_fast_tau_s;
    let truth = UnitQuaternion::identity();
    let (mut f, mut t) = aligned(&truth, settings);
    // What an earlier stretch left in the two parts; the board then turns (no rest, no
    // zero-rate update) for three of the fast part's correlation times.
    let (slow, fast) = (Vector3::new(0.01, 0.0, 0.0), Vector3::new(0.0, 0.01, 0.0));
    f.gyro_bias = slow;
    f.gyro_bias_fast = fast;
    let rate = Vector3::new(0.0, 0.0, 0.3);
    let mut q = truth;
    let mut ev = Vec::new();
    let dt = 0.01;
    let steps = (3.0 * tau_s / dt).round() as usize;
    for _ in 0..steps {
        q *= UnitQuaternion::from_scaled_axis(rate * dt);
        t += dt;
        f.process(&sample(t, &q, rate + slow + fast), &mut ev);
    }
    assert!(!f.diagnostics().at_rest);
    // The expectation of a Gauss–Markov process decays with it: e⁻³ of the fast part is
    // left (the plumb line moves both a little).
    assert!(
        f.gyro_bias_fast.norm() < 0.1 * fast.norm(),
        "{:?}",
        f.gyro_bias_fast
    );
    assert!(
        (f.gyro_bias - slow).norm() < 0.1 * slow.norm(),
        "{:?}",
        f.gyro_bias
    );
}

#[test]
fn the_covariance_stays_symmetric_and_positive_definite_while_tumbling() {
    // An IMU without a board description: the scale and cross-axis states and the gyro
    // bias's fast part are off (σ 0), so P is definite on the first 15 and exactly zero
    // on those twelve.
    let (f, q) = tumbled(FilterSettings::for_unknown_imu());
    let p = f.covariance();
    assert!(p.iter().all(|v| v.is_finite()));
    assert_eq!(*p, p.transpose());
    let active = p.fixed_view::<SG, SG>(0, 0).into_owned();
    assert!(active.cholesky().is_some(), "P lost positive definiteness");
    assert!(p.columns(SG, N - SG).iter().all(|&v| v == 0.0));
    assert_eq!(f.gyro_error, Matrix3::zeros());
    assert_eq!(f.gyro_bias_fast, Vector3::zeros());
    let sol = f.solution();
    assert!(
        sol.tilt_error_rad(&q).to_degrees() < 1.0,
        "{}",
        sol.tilt_error_rad(&q).to_degrees()
    );
    // A board described by its file (the consumer IMU of the foot walk: ±2000 °/s) has
    // them on: all 27 stay a covariance.
    let (board, _) = crate::board::BoardDescription::builtin("icm42688").expect("built in");
    let (f, q) = tumbled(FilterSettings::from_board(&board));
    let p = f.covariance();
    assert!(p.iter().all(|v| v.is_finite()));
    assert_eq!(*p, p.transpose());
    assert!(
        p.cholesky().is_some(),
        "P lost positive definiteness with E"
    );
    assert!(f.solution().tilt_error_rad(&q).to_degrees() < 1.0);
}

/// The σ the solution reports is taken whenever the covariance changes, not on every
/// record: through a drive's rests, starts, fixes, an outage and a glitch it must be the
/// covariance's at every record.
#[test]
fn the_reported_sigma_is_the_covariances_at_every_record() {
    use crate::board::BoardDescription;
    use crate::nav::Fed;
    use crate::source::Source;
    use crate::source::sim::gps::GpsSettings;
    use crate::source::sim::scenario::Scenario;
    let board = std::sync::Arc::new(BoardDescription::seed());
    let mut scenario = Scenario::builtin("drive").unwrap();
    scenario.gps = Some(GpsSettings {
        rate_hz: 1.0,
        noise_m: 3.0,
        outages_s: vec![(60.0, 75.0)],
        correlation_s: 0.0,
        glitches: vec![(100.0, Vector3::new(100.0, 0.0, 0.0))],
    });
    let settings = FilterSettings::from_board(&board);
    let (mut nav, mut source) = crate::accuracy::simulated(&board, scenario, 3, settings);
    let (mut events, mut checked) = (Vec::new(), 0u64);
    while let Some(item) = source.next_item().unwrap() {
        // A copy of the state: the navigator's covariance is read beside it.
        if let Fed::State(&state) = nav.feed(&item, &mut events) {
            let f = state.filter.unwrap();
            if f.initialized {
                let p = nav.filter().unwrap().covariance();
                assert_eq!(f.solution.sigma, Some(sigma_of(p)), "{}", state.imu.t_s);
                checked += 1;
            }
        }
        events.clear();
    }
    assert!(checked > 50_000, "{checked}");
}

/// A log of a still IMU whose only error is white noise (BROAD's consumer IMU: 0.06 m/s² and
/// 0.1 °/s per sample at 286 Hz): two minutes at rest leave the tilt where the start's mean
/// put it. At rest a tilt and an accelerometer offset are one measurement; with the offset's
/// σ fading to the wander's by itself (a 0.2 mg term at 100 s beside a 5 mg prior) the
/// filter learnt their split from nothing and walked them apart: 0.10°, 0.14° and 0.21° on
/// these three seeds, against 0.01–0.03° now.
#[test]
fn a_still_log_with_white_noise_alone_keeps_its_tilt() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let truth = EulerAngles::from_degrees(0.8, -0.7, 30.0).to_quaternion();
    let (accel_sigma_m_s2, gyro_sigma_rad_s) = (0.06, 0.1f64.to_radians());
    let dt = 1.0 / 285.714;
    for seed in 1..=3 {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut noisy = |t: f64| {
            let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
            let mut s = sample(t, &truth, Vector3::zeros());
            s.accel_body_m_s2 += Vector3::new(n(), n(), n()) * accel_sigma_m_s2;
            s.gyro_body_rad_s += Vector3::new(n(), n(), n()) * gyro_sigma_rad_s;
            s
        };
        let mut f = Filter::new(FilterSettings::for_unknown_imu());
        let mut ev = Vec::new();
        let mut t = 0.0;
        for _ in 0..286 {
            f.process(&noisy(t), &mut ev);
            t += dt;
        }
        f.initialize(None, &mut ev);
        for _ in 0..286 * 120 {
            f.process(&noisy(t), &mut ev);
            t += dt;
        }
        let tilt_deg = f.solution().tilt_error_rad(&truth).to_degrees();
        assert!(
            tilt_deg < 0.05,
            "seed {seed}: tilt {tilt_deg}° after two minutes"
        );
    }
}

/// An ideal navigation-grade IMU at 47.4° N, nulled facing north and then turned about up by
/// `turn_deg` at 10 °/s and left at rest for 30 s: its gyros read the Earth's rotation, which
/// after the turn is no longer what the Null took up. Returns the filter's gyro bias (the
/// ideal gyros have none) and its tilt error, °, at the end. `nulled` false: no Null took
/// offsets, the gyros read the whole rotation.
fn turned_after_its_null(
    latitude_deg: Option<f64>,
    turn_deg: f64,
    nulled: bool,
) -> (Vector3<f64>, f64) {
    let lat = 47.4;
    let earth_world = crate::geodesy::earth_rate_enu_rad_s(lat);
    let settings = FilterSettings {
        earth: match latitude_deg {
            Some(lat) => crate::nav::earth::EarthRotation::AtLatitude(lat),
            None => crate::nav::earth::EarthRotation::Off,
        },
        heading_from_mag: false,
        declared_heading_sigma_rad: Some(2f64.to_radians()),
        ..FilterSettings::for_unknown_imu()
    };
    let mut f = Filter::new(settings);
    let mut ev = Vec::new();
    let dt = 0.01;
    let mut truth = UnitQuaternion::identity();
    let at_null = if nulled {
        truth.inverse() * earth_world
    } else {
        Vector3::zeros()
    };
    // What the nulled gyros read: the body's turn and the Earth's, less the Null's mean.
    let read = |t: f64, truth: &UnitQuaternion<f64>, rate: Vector3<f64>| {
        let mut s = sample(t, truth, rate + truth.inverse() * earth_world - at_null);
        s.mag_body_ut = None;
        s
    };
    let mut t = 0.0;
    for _ in 0..100 {
        f.process(&read(t, &truth, Vector3::zeros()), &mut ev);
        t += dt;
    }
    f.initialize(nulled.then_some((Vector3::z() * G, at_null)), &mut ev);
    let rate = Vector3::z() * 10f64.to_radians();
    for _ in 0..(turn_deg / 10.0 / dt).round() as usize {
        truth *= UnitQuaternion::from_scaled_axis(rate * dt);
        f.process(&read(t, &truth, rate), &mut ev);
        t += dt;
    }
    for _ in 0..3000 {
        f.process(&read(t, &truth, Vector3::zeros()), &mut ev);
        t += dt;
    }
    let s = f.solution();
    let up_error = (s.world_from_body * truth.inverse() * Vector3::z()).angle(&Vector3::z());
    (s.gyro_bias_body_rad_s, up_error.to_degrees())
}

#[test]
fn a_navigation_grade_gyro_turned_after_its_null_keeps_its_bias_where_the_latitude_is_known() {
    // Facing south, the long axis reads −Ω_north where the Null took +Ω_north: 2 · 10.2 °/h.
    let twice_north = 2.0 * crate::geodesy::earth_rate_enu_rad_s(47.4).y;
    let (bias, tilt_deg) = turned_after_its_null(Some(47.4), 180.0, true);
    assert!(
        bias.norm() < 0.02 * twice_north,
        "bias {bias:?} rad/s of {twice_north:e}, tilt {tilt_deg}°"
    );
    // Without the latitude the zero-rate updates take the Earth's rate for a bias: the
    // figure above is a measurement of the rotation, not of a filter that never moves.
    let (bias_without, tilt_without_deg) = turned_after_its_null(None, 180.0, true);
    assert!(
        (bias_without.y + twice_north).abs() < 0.2 * twice_north
            && bias_without.x.abs() < 0.2 * twice_north,
        "bias {bias_without:?} rad/s, expected (0, {:e}, 0)",
        -twice_north
    );
    // The turn's 18 s integrated the rate that is not there into tilt (0.001°, measured); with
    // the rotation taken off, a thousandth of that.
    assert!(
        tilt_deg < 1e-4 && tilt_without_deg > 5e-4,
        "tilt {tilt_deg}° with the latitude, {tilt_without_deg}° without"
    );
}

#[test]
fn without_a_null_the_whole_rotation_is_taken_off() {
    // A log that never nulls: the gyros read all 15 °/h, and at rest none of it is a bias.
    let (bias, tilt_deg) = turned_after_its_null(Some(47.4), 90.0, false);
    let earth = crate::geodesy::WGS84_EARTH_RATE_RAD_S;
    assert!(
        bias.norm() < 0.02 * earth && tilt_deg < 1e-4,
        "bias {bias:?} rad/s, tilt {tilt_deg}°"
    );
    let (bias_without, _) = turned_after_its_null(None, 90.0, false);
    assert!(
        (bias_without.norm() - earth).abs() < 0.1 * earth,
        "{bias_without:?}"
    );
}

#[test]
fn the_first_fix_gives_the_latitude_where_nobody_did_and_a_non_rotating_source_keeps_none() {
    use crate::nav::earth::EarthRotation;
    let started = |earth: EarthRotation| {
        let settings = FilterSettings {
            earth,
            ..FilterSettings::for_unknown_imu()
        };
        let (f, _) = aligned(&UnitQuaternion::identity(), settings);
        f
    };
    let mut ev = Vec::new();
    let mut f = started(EarthRotation::FromFirstFix);
    assert_eq!(f.earth.latitude_deg(), None);
    f.learn_latitude(30.44, &mut ev);
    f.learn_latitude(31.0, &mut ev);
    assert_eq!(f.earth.latitude_deg(), Some(30.44), "the first one counts");
    assert_eq!(
        ev,
        [FilterEvent::EarthRotation {
            lat_deg: 30.44,
            from_fix: true
        }]
    );
    ev.clear();
    let mut f = started(EarthRotation::Off);
    f.learn_latitude(30.44, &mut ev);
    assert_eq!((f.earth.latitude_deg(), ev.len()), (None, 0));
    let mut f = started(EarthRotation::AtLatitude(47.4));
    f.learn_latitude(30.44, &mut ev);
    assert_eq!((f.earth.latitude_deg(), ev.len()), (Some(47.4), 0));
    // A latitude that cannot be is no latitude.
    let mut f = started(EarthRotation::FromFirstFix);
    f.learn_latitude(f64::NAN, &mut ev);
    f.learn_latitude(91.0, &mut ev);
    assert_eq!((f.earth.latitude_deg(), ev.len()), (None, 0));
}

/// A filter started on two seconds at 100 Hz of a still, level board whose sensors have white
/// noise of the densities given (rad/s/√Hz, m/s²/√Hz) and whose gyros read `rate_body`
/// besides, with the events of its start.
fn started_on_white_noise(
    f: &mut Filter,
    gyro_density: f64,
    accel_density: f64,
    seed: u64,
    rate_body: Vector3<f64>,
) -> Vec<FilterEvent> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let dt: f64 = 0.01;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let gyro = Normal::new(0.0, gyro_density / dt.sqrt()).unwrap();
    let accel = Normal::new(0.0, accel_density / dt.sqrt()).unwrap();
    let mut ev = Vec::new();
    f.rest_window_start();
    for i in 0..200 {
        let mut s = sample(i as f64 * dt, &UnitQuaternion::identity(), Vector3::zeros());
        s.gyro_body_rad_s = rate_body + Vector3::from_fn(|_, _| gyro.sample(&mut rng));
        s.accel_body_m_s2 =
            Vector3::new(0.0, 0.0, G) + Vector3::from_fn(|_, _| accel.sample(&mut rng));
        f.process(&s, &mut ev);
    }
    f.initialize(None, &mut ev);
    ev
}

#[test]
fn a_log_whose_rest_is_white_and_quieter_than_any_mems_part_takes_a_navigation_grade_imus_figures()
{
    use grade::Grade;
    let judged = |ev: &[FilterEvent]| {
        ev.iter().find_map(|e| match e {
            FilterEvent::ImuGrade(j) => Some(j.grade),
            _ => None,
        })
    };
    // A fibre-optic IMU's 0.003 °/√h and 20 µg/√Hz.
    let (fog, fog_accel) = ((0.003f64 / 60.0).to_radians(), 20e-6 * G);
    let consumer = FilterSettings::for_unknown_imu();
    let mut f = Filter::new(consumer);
    let ev = started_on_white_noise(&mut f, fog, fog_accel, 5, Vector3::zeros());
    assert_eq!(judged(&ev), Some(Grade::Navigation));
    assert_eq!(
        (f.settings.gyro_scale_sigma, f.settings.accel_scale_sigma),
        (5e-4, 5e-4)
    );
    // 0.1 °/h of bias wander, and the white noise as measured, far below the consumer floors.
    assert!((f.noise.gyro_bias_rad_s.x - (0.1f64 / 3600.0).to_radians()).abs() < 1e-12);
    assert!(
        (f.noise.gyro_rad_s_rt_hz / fog - 1.0).abs() < 0.25,
        "{:?}",
        f.noise
    );
    assert!(
        (f.noise.accel_m_s2_rt_hz / fog_accel - 1.0).abs() < 0.25,
        "{:?}",
        f.noise
    );

    // Started again on a consumer gyro's rest (a second Null): the consumer figures return.
    let ev = started_on_white_noise(
        &mut f,
        0.01f64.to_radians(),
        150e-6 * G,
        6,
        Vector3::zeros(),
    );
    assert_eq!(judged(&ev), None);
    assert_eq!(f.settings.gyro_scale_sigma, consumer.gyro_scale_sigma);
    assert_eq!(
        f.noise.gyro_bias_rad_s,
        consumer.noise.bias_figures().gyro_bias_rad_s
    );

    // Told what the IMU is (a figure given, `--imu-grade consumer`): the window judges nothing.
    let mut f = Filter::new(FilterSettings {
        grade: grade::GradeChoice::AsConfigured,
        ..consumer
    });
    let ev = started_on_white_noise(&mut f, fog, fog_accel, 5, Vector3::zeros());
    assert_eq!(judged(&ev), None);
    assert_eq!(f.settings.gyro_scale_sigma, consumer.gyro_scale_sigma);
    let floor = (0.004f64).to_radians();
    assert!(
        (f.noise.gyro_rad_s_rt_hz - floor).abs() < 1e-12,
        "{:?}",
        f.noise
    );
}

/// A level board facing 120° at 30.44° N: its heading, °, the rate its still gyros read of
/// the Earth's rotation on its own axes, rad/s, and a fibre-optic gyro's white noise
/// (0.003 °/√h), rad/s/√Hz.
fn fibre_optic_board_facing_120_at_30_n() -> (f64, Vector3<f64>, f64) {
    let heading_deg = 120.0;
    let world_from_body =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -f64::to_radians(heading_deg));
    let rate_body = world_from_body.inverse() * crate::geodesy::earth_rate_enu_rad_s(30.44);
    (heading_deg, rate_body, (0.003f64 / 60.0).to_radians())
}

#[test]
fn a_navigation_grade_imu_finds_north_from_the_earths_rotation_and_a_mems_one_does_not() {
    let (heading_deg, rate_body, fog) = fibre_optic_board_facing_120_at_30_n();
    let start = |settings: FilterSettings, gyro_density: f64, seed: u64| {
        let mut f = Filter::new(settings);
        let ev = started_on_white_noise(&mut f, gyro_density, 20e-6 * G, seed, rate_body);
        let heading = match ev.iter().find(|e| matches!(e, FilterEvent::Started { .. })) {
            Some(FilterEvent::Started { heading, .. }) => *heading,
            _ => unreachable!("a start"),
        };
        let shown = f.solution().angles.heading_rad.to_degrees();
        (heading, shown, f.p[(ATT + 2, ATT + 2)].sqrt().to_degrees())
    };
    // Judged navigation grade: north within its σ (1 °/h of turn-on bias over 13 °/h: 4.4°;
    // the 2 s window's noise adds 0.1 °/h).
    let (how, shown, sigma_deg) = start(FilterSettings::for_unknown_imu(), fog, 5);
    assert_eq!(how, HeadingStart::EarthRotation);
    let err = (shown - heading_deg + 180.0).rem_euclid(360.0) - 180.0;
    assert!(err.abs() < 1.0, "{shown}° shown, {heading_deg}° true");
    assert!((sigma_deg - 4.4).abs() < 0.2, "{sigma_deg}");
    // A consumer gyro of the same board never tries: its heading comes from the
    // magnetometer the samples carry (which the navigation-grade one only keeps).
    let (how, _, _) = start(FilterSettings::for_unknown_imu(), 0.01f64.to_radians(), 5);
    assert_eq!(how, HeadingStart::Compass);
    // Nor does a source whose Earth does not turn.
    let still_earth = FilterSettings {
        earth: crate::nav::earth::EarthRotation::Off,
        ..FilterSettings::for_unknown_imu()
    };
    assert_eq!(start(still_earth, fog, 5).0, HeadingStart::Compass);
    // Nor a second Initialize: a later Null's window holds the first one's offsets taken off
    // (here the raw rate is fed again, which would otherwise pass).
    let mut f = Filter::new(FilterSettings::for_unknown_imu());
    started_on_white_noise(&mut f, fog, 20e-6 * G, 5, rate_body);
    let again = started_on_white_noise(&mut f, fog, 20e-6 * G, 6, rate_body);
    assert!(again.iter().any(|e| matches!(
        e,
        FilterEvent::Started {
            heading: HeadingStart::Compass,
            ..
        }
    )));
}

#[test]
fn a_navigation_grade_imu_left_at_rest_refines_north_as_its_window_grows_and_stops_when_it_turns() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    // Its 2 s window leaves 0.13 °/h of noise per axis beside the 13 °/h of Ω cos φ (0.56° of
    // heading), 64 s more of rest 0.02 °/h (0.1°).
    let (heading_deg, rate_body, fog) = fibre_optic_board_facing_120_at_30_n();
    let dt = 0.01;
    let heading_error = |f: &Filter| {
        let shown = f.solution().angles.heading_rad.to_degrees();
        (shown - heading_deg + 180.0).rem_euclid(360.0) - 180.0
    };
    let (mut before_sq, mut after_sq) = (0.0, 0.0);
    let seeds = 8;
    for seed in 0..seeds {
        let mut f = Filter::new(FilterSettings::for_unknown_imu());
        started_on_white_noise(&mut f, fog, 20e-6 * G, seed, rate_body);
        let before = heading_error(&f);
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(100 + seed);
        let gyro = Normal::new(0.0, fog / f64::sqrt(dt)).unwrap();
        let accel = Normal::new(0.0, 20e-6 * G / f64::sqrt(dt)).unwrap();
        let mut ev = Vec::new();
        let mut still = |f: &mut Filter, from: usize, to: usize, ev: &mut Vec<FilterEvent>| {
            for i in from..to {
                let mut s = sample(i as f64 * dt, &UnitQuaternion::identity(), Vector3::zeros());
                s.gyro_body_rad_s = rate_body + Vector3::from_fn(|_, _| gyro.sample(&mut rng));
                s.accel_body_m_s2 =
                    Vector3::new(0.0, 0.0, G) + Vector3::from_fn(|_, _| accel.sample(&mut rng));
                f.process(&s, ev);
            }
        };
        still(&mut f, 200, 200 + 6400, &mut ev);
        let after = heading_error(&f);
        before_sq += before * before;
        after_sq += after * after;
        // Refined at each doubling of the 2 s window (the first samples after Initialize wait
        // for the rest detector), its σ still the turn-on bias's 4.4°.
        let windows: Vec<f64> = ev
            .iter()
            .filter_map(|e| match e {
                FilterEvent::NorthRefined {
                    window_s,
                    sigma_deg,
                    ..
                } => {
                    assert!((sigma_deg - 4.4).abs() < 0.2, "{sigma_deg}");
                    Some(window_s.round())
                }
                _ => None,
            })
            .collect();
        assert_eq!(windows, vec![4.0, 8.0, 16.0, 32.0, 64.0], "seed {seed}");
        assert!(
            after.abs() < 0.4,
            "seed {seed}: {before}° at Initialize, {after}° after"
        );
        // A turn ends the rest: nothing after it is refined (its window would mix two
        // headings), and the turn is kept. (The samples' field does not turn with the board:
        // the compass is left out from here.)
        let mut ev = Vec::new();
        let turn = |f: &mut Filter, from: usize, to: usize, rate: f64, ev: &mut Vec<_>| {
            for i in from..to {
                let mut s = sample(i as f64 * dt, &UnitQuaternion::identity(), Vector3::zeros());
                s.gyro_body_rad_s = rate_body + Vector3::z() * rate;
                s.mag_body_ut = None;
                f.process(&s, ev);
            }
        };
        turn(&mut f, 6600, 6700, 0.1, &mut ev);
        turn(&mut f, 6700, 6700 + 3200, 0.0, &mut ev);
        assert!(
            ev.iter()
                .filter(|e| matches!(e, FilterEvent::NorthRefined { .. }))
                .count()
                <= 1,
            "{ev:?}"
        );
        let turned = -heading_error(&f) + after;
        assert!((turned - 0.1f64.to_degrees()).abs() < 0.3, "{turned}");
    }
    // Measured: 0.68° at Initialize, 0.13° after (RMS over the eight seeds).
    let rms = |sq: f64| (sq / seeds as f64).sqrt();
    assert!(
        rms(after_sq) < 0.4 * rms(before_sq),
        "{}° at Initialize, {}° after 64 s more",
        rms(before_sq),
        rms(after_sq)
    );
}

/// The Cockpit's way: a Null, a pause of two seconds, then Initialize. The records after the
/// Null have its offsets taken off; north, found at Initialize from the Null's window, is
/// refined over the rest that goes on — its deadline counted from the last record before
/// Initialize (from the Null's end, the first unheld record came past it and north was never
/// refined).
#[test]
fn north_is_refined_after_a_pause_between_the_null_and_initialize() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let (_, rate_body, fog) = fibre_optic_board_facing_120_at_30_n();
    let dt = 0.01;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let gyro = Normal::new(0.0, fog / f64::sqrt(dt)).unwrap();
    let accel = Normal::new(0.0, 20e-6 * G / f64::sqrt(dt)).unwrap();
    let mut record = |i: usize, offset: &Vector3<f64>| {
        let mut s = sample(i as f64 * dt, &UnitQuaternion::identity(), Vector3::zeros());
        s.gyro_body_rad_s = rate_body + Vector3::from_fn(|_, _| gyro.sample(&mut rng)) - offset;
        s.accel_body_m_s2 =
            Vector3::new(0.0, 0.0, G) + Vector3::from_fn(|_, _| accel.sample(&mut rng));
        s
    };
    let mut f = Filter::new(FilterSettings::for_unknown_imu());
    let mut ev = Vec::new();
    f.rest_window_start();
    let (mut force_sum, mut rate_sum) = (Vector3::zeros(), Vector3::zeros());
    for i in 0..200 {
        let s = record(i, &Vector3::zeros());
        force_sum += s.accel_body_m_s2;
        rate_sum += s.gyro_body_rad_s;
        f.process(&s, &mut ev);
    }
    // The Null's offsets: its mean rate (a log's Null leaves the accelerometers alone).
    let offset = rate_sum / 200.0;
    f.null_ended();
    for i in 200..400 {
        f.process(&record(i, &offset), &mut ev);
    }
    f.initialize(Some((force_sum / 200.0, Vector3::zeros())), &mut ev);
    assert!(
        ev.iter().any(|e| matches!(
            e,
            FilterEvent::Started {
                heading: HeadingStart::EarthRotation,
                ..
            }
        )),
        "{ev:?}"
    );
    for i in 400..400 + 3200 {
        f.process(&record(i, &offset), &mut ev);
    }
    let refined = ev
        .iter()
        .filter(|e| matches!(e, FilterEvent::NorthRefined { .. }))
        .count();
    assert!(refined >= 3, "north refined {refined} times: {ev:?}");
}

use super::*;
use crate::nmea::{self as nmea_writer, FixFields};
use crate::source::common::testing::{fixes, in_order_but_gps, item_t_s, notes, samples};
use crate::source::serial::decode::TestCsvDecoder;

fn processor(has_time: bool) -> LineProcessor {
    LineProcessor::new(
        ProcessorSettings {
            imu_port: "/dev/ttyUSB0".into(),
            imu_baud: 115_200,
            gps_port: None,
            gps_baud: 115_200,
            max_skipped_at_start: 200,
        },
        Box::new(TestCsvDecoder { has_time }),
    )
}

fn imu(arrival_s: f64, text: &str) -> ReaderEvent {
    ReaderEvent::Line {
        role: PortRole::Imu,
        arrival_s,
        text: text.to_string(),
    }
}

/// Feed events; return every item.
fn run(p: &mut LineProcessor, events: Vec<ReaderEvent>) -> (Vec<SourceItem>, Option<String>) {
    let mut out = VecDeque::new();
    let mut error = None;
    for e in events {
        if let Err(message) = p.handle(e, &mut out) {
            error = Some(message);
            break;
        }
    }
    (out.into_iter().collect(), error)
}

/// Samples and notes in sensor-time order (fixes may be older, see the module doc).
fn imu_line(t_ms: f64, k: usize) -> String {
    format!("{t_ms},{},0.02,0.03,0.1,0.2,9.8", k as f64 * 0.001)
}

#[test]
fn device_time_samples_start_at_zero_and_headers_and_skips_are_handled() {
    let mut p = processor(true);
    let mut events = vec![imu(0.0, "t_ms,gx,gy,gz,ax,ay,az")];
    for k in 0..5 {
        events.push(imu(0.01 * k as f64, &imu_line(5000.0 + 10.0 * k as f64, k)));
    }
    events.insert(3, imu(0.015, "5015,1,2,x,4,5,6"));
    let (items, error) = run(&mut p, events);
    assert!(error.is_none());
    let s = samples(&items);
    assert_eq!(s.len(), 5);
    for (k, s) in s.iter().enumerate() {
        assert_eq!(s.seq, k as u64);
        assert!((s.t_s - 0.01 * k as f64).abs() < 1e-9, "{}", s.t_s);
        assert!((s.gyro_body_rad_s.x - 0.001 * k as f64).abs() < 1e-12);
        assert_eq!(s.accel_body_m_s2.z, 9.8);
    }
    let n = notes(&items);
    assert_eq!(n.len(), 1);
    assert_eq!(n[0].0, EventLevel::Warn);
    assert!(
        n[0].1
            .contains("/dev/ttyUSB0 line 4 skipped: column 4: 'x'"),
        "{}",
        n[0].1
    );
    let stats = p.stats();
    assert_eq!((stats.headers, stats.skipped, stats.samples), (1, 1, 5));
    assert_eq!(stats.timing.time_source, Some(TimeSource::Device));
}

#[test]
fn nmea_on_the_imu_port_becomes_fixes_on_the_sample_timeline_in_order() {
    let mut p = processor(true);
    let mut events = Vec::new();
    let fix_at = |k: usize| FixFields {
        utc_s: 43_200.0 + 0.2 * k as f64,
        position: Some((47.0 + 1e-5 * k as f64, 8.0, 400.0)),
        satellites: 8,
        hdop: 0.8,
        speed_m_s: 0.0,
        course_deg: 0.0,
    };
    // Host clock 0.5 s behind the device's start, constant latency 3 ms.
    for k in 0..200 {
        let t = 0.005 * k as f64;
        events.push(imu(0.503 + t, &imu_line(1000.0 * t, k)));
        if k % 40 == 10 {
            let f = fix_at(k / 40);
            events.push(imu(0.504 + t, &nmea_writer::gga(&f)));
            events.push(imu(0.505 + t, &nmea_writer::rmc(&f)));
        }
    }
    let (mut items, error) = run(&mut p, events);
    assert!(error.is_none());
    let mut out = VecDeque::new();
    p.finish(&mut out);
    items.extend(out);
    let fixes = fixes(&items);
    assert_eq!(fixes.len(), 5);
    let world = crate::nav::frame::placed(fixes.iter());
    for (k, f) in fixes.iter().enumerate() {
        // The GGA arrived just after sample 40k+10: it gets that sample's time, the first
        // too, although that epoch is only known complete when the receiver falls quiet.
        let expected_s = 0.005 * (40 * k + 10) as f64;
        assert!((f.t_s - expected_s).abs() < 1e-9, "{k}: {}", f.t_s);
        assert_eq!(f.nmea.len(), 2);
        let north = world[k].unwrap().y;
        assert!((north - (1e-5 * k as f64).to_radians() * 6_371_000.0).abs() < 0.03);
    }
    assert!(in_order_but_gps(&items), "samples and notes out of order");
    assert_eq!(p.stats().gps.fixes, 5);
}

#[test]
fn skipped_lines_are_noted_twenty_times_then_summarised() {
    let mut p = processor(true);
    let mut events = vec![imu(0.0, &imu_line(0.0, 0))];
    for k in 0..25 {
        events.push(imu(0.01, &format!("{k},x")));
    }
    let (mut items, error) = run(&mut p, events);
    assert!(error.is_none());
    assert_eq!(notes(&items).len(), 20);
    assert!(notes(&items)[19].1.contains("summarised"));
    let mut out = VecDeque::new();
    p.finish(&mut out);
    items.extend(out);
    let n = notes(&items);
    let summary = n
        .iter()
        .find(|(_, t)| t.contains("5 more skipped lines"))
        .unwrap();
    assert_eq!(summary.0, EventLevel::Warn);
    assert!(n.last().unwrap().1.starts_with("timing of 1 samples"));
    assert_eq!(p.stats().skipped, 25);
}

#[test]
fn garbage_from_the_start_ends_with_a_baud_rate_hint() {
    let mut p = processor(true);
    let events = (0..250).map(|_| imu(0.0, "\u{1}\u{7f}~~")).collect();
    let (_, error) = run(&mut p, events);
    let error = error.unwrap();
    assert!(
        error.starts_with("200 lines in a row from /dev/ttyUSB0"),
        "{error}"
    );
    assert!(error.contains("baud rate (115200 now)") && error.contains("column mapping"));
    // Overlong lines count as unusable too.
    let mut p = processor(true);
    let events = (0..200)
        .map(|_| ReaderEvent::Discarded {
            role: PortRole::Imu,
            arrival_s: 0.0,
            what: Discard::Overlong { bytes: 1024 },
        })
        .collect();
    assert!(run(&mut p, events).1.is_some());
}

#[test]
fn a_device_reset_is_bridged_and_small_steps_back_are_skipped() {
    // The same checks as a file import (`import::Timeline`): a step back is skipped; a reset
    // is taken as one once a few samples rise behind the last kept time, and bridged.
    let mut p = processor(true);
    let mut out = VecDeque::new();
    p.handle(imu(0.0, &imu_line(7000.0, 0)), &mut out).unwrap();
    p.adopt_rate(100.0, false, &mut out);
    let times_ms = [7010.0, 7005.0, 7020.0, 12.0, 22.0, 32.0, 42.0, 52.0, 62.0];
    for (k, t_ms) in times_ms.into_iter().enumerate() {
        p.handle(imu(0.01 * k as f64, &imu_line(t_ms, k)), &mut out)
            .unwrap();
    }
    let items: Vec<_> = out.into_iter().collect();
    let t: Vec<f64> = samples(&items).iter().map(|s| s.t_s).collect();
    // After the reset, sensor time goes on as if the first sample behind came one period
    // after the last kept one (0.03 s): the four skipped ones leave their gap.
    let expected = [0.0, 0.01, 0.02, 0.07, 0.08];
    assert_eq!(t.len(), expected.len(), "{t:?}");
    assert!(
        t.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-9),
        "{t:?}"
    );
    let n = notes(&items);
    assert!(
        n.iter().any(|(_, t)| t.contains("went back 5.0 ms")),
        "{n:?}"
    );
    assert!(
        n.iter()
            .any(|(l, t)| *l == EventLevel::Warn && t.contains("a counter that wrapped, a reset")),
        "{n:?}"
    );
    let s = p.stats();
    // One glitch and the four samples behind before the reset was confirmed.
    assert_eq!((s.time_backwards, s.time_resets), (5, 1));
    // The closing timing line counts them too.
    let mut end = VecDeque::new();
    p.finish(&mut end);
    let end: Vec<_> = end.into_iter().collect();
    let n = notes(&end);
    assert!(
        n.iter().any(|(_, t)| t
            .contains("device time 5× stepped back (skipped), 1× reset or wrapped (bridged)")),
        "{n:?}"
    );
}

#[test]
fn the_imu_port_going_away_delivers_the_summary_then_the_error() {
    let mut p = processor(true);
    let events = vec![
        imu(0.2, &imu_line(0.0, 0)),
        imu(0.21, &imu_line(10.0, 1)),
        ReaderEvent::Gone {
            role: PortRole::Imu,
            arrival_s: 123.44,
            lines: 1234,
            unfinished_bytes: 7,
            error: "Broken pipe (the device hung up)".into(),
        },
    ];
    let (items, error) = run(&mut p, events);
    assert_eq!(samples(&items).len(), 2);
    assert_eq!(
        error.unwrap(),
        "serial port /dev/ttyUSB0 went away after 123.4 s (1234 lines): Broken pipe (the \
         device hung up)"
    );
    let n = notes(&items);
    assert!(n[0].1.contains("cut off (7 bytes"), "{n:?}");
    assert!(n.last().unwrap().1.contains("timing of 2 samples"), "{n:?}");
}

#[test]
fn a_second_gps_port_going_away_is_only_a_warning() {
    let mut p = LineProcessor::new(
        ProcessorSettings {
            imu_port: "/dev/ttyUSB0".into(),
            imu_baud: 115_200,
            gps_port: Some("/dev/ttyUSB1".into()),
            gps_baud: 9_600,
            max_skipped_at_start: 200,
        },
        Box::new(TestCsvDecoder { has_time: false }),
    );
    let gps = |arrival_s, text: &str| ReaderEvent::Line {
        role: PortRole::Gps,
        arrival_s,
        text: text.into(),
    };
    let events = vec![
        imu(1.0, "0.1,0.2,0.3,0,0,9.8"),
        gps(1.001, "\u{b5}b binary"),
        gps(
            1.002,
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47",
        ),
        imu(1.005, "0.1,0.2,0.3,0,0,9.8"),
        ReaderEvent::Gone {
            role: PortRole::Gps,
            arrival_s: 1.01,
            lines: 2,
            unfinished_bytes: 0,
            error: "gone".into(),
        },
        imu(1.01, "0.1,0.2,0.3,0,0,9.8"),
    ];
    let (items, error) = run(&mut p, events);
    assert!(error.is_none());
    assert_eq!(samples(&items).len(), 3);
    let fix = items.iter().find_map(|i| match i {
        SourceItem::Gps(f) => Some(f),
        _ => None,
    });
    assert!(
        (fix.unwrap().t_s - 0.002).abs() < 1e-9,
        "flushed at the port's end"
    );
    let n = notes(&items);
    assert!(n[0].1.contains("not NMEA"), "{n:?}");
    assert!(n[1].1.contains("/dev/ttyUSB1 went away") && n[1].1.contains("without GPS"));
}

#[test]
fn arrival_time_stamps_and_their_jitter() {
    let mut p = processor(false);
    let mut out = VecDeque::new();
    // 100 Hz with ±1 ms of jitter, and two lines completing in the same instant.
    let arrivals: Vec<f64> = (0..101)
        .map(|k| 3.0 + 0.01 * k as f64 + if k % 2 == 0 { 0.001 } else { -0.001 })
        .collect();
    for (k, &a) in arrivals.iter().enumerate() {
        p.handle(imu(a, &format!("{},0,0,0,0,9.8", k)), &mut out)
            .unwrap();
    }
    p.handle(imu(arrivals[100], "0,0,0,0,0,9.8"), &mut out)
        .unwrap();
    p.adopt_rate(100.0, true, &mut out);
    let items: Vec<_> = out.drain(..).collect();
    let t: Vec<f64> = samples(&items).iter().map(|s| s.t_s).collect();
    assert_eq!(t[0], 0.0);
    assert!((t[1] - 0.008).abs() < 1e-9);
    assert!(t.windows(2).all(|w| w[1] > w[0]), "strictly increasing");
    let timing = p.stats().timing;
    assert_eq!(timing.time_source, Some(TimeSource::Arrival));
    assert!((timing.arrival_interval_mean_s.unwrap() - 1.0 / 101.0).abs() < 1e-4);
    assert!(timing.arrival_interval_std_s.unwrap() > 0.001);
    assert!((timing.arrival_interval_max_dev_s.unwrap() - 0.01).abs() < 1e-6);
    assert!(timing.clock_drift_ppm.is_none());
    p.finish(&mut out);
    let n = notes(&out.into_iter().collect::<Vec<_>>());
    let summary = &n.last().unwrap().1;
    assert!(
        summary.contains("arrival times") && summary.contains("jitter"),
        "{summary}"
    );
    assert!(summary.contains("bursts"), "{summary}");
}

#[test]
fn a_partial_first_line_is_an_info_note_and_positions_in_lines_are_fixes() {
    let mut p = processor(true);
    let events = vec![
        ReaderEvent::Discarded {
            role: PortRole::Imu,
            arrival_s: 0.0,
            what: Discard::PartialFirst { bytes: 12 },
        },
        imu(0.1, "0,0,0,0,0,0,9.8,47.0,8.0,400"),
        imu(0.2, "10,0,0,0,0,0,9.8,47.0,8.0,400"),
        imu(0.3, "20,0,0,0,0,0,9.8,47.0001,8.0,400"),
    ];
    let (items, _) = run(&mut p, events);
    let n = notes(&items);
    assert_eq!(n[0].0, EventLevel::Info);
    assert!(n[0].1.contains("the first 12 bytes"), "{n:?}");
    let fixes = fixes(&items);
    assert_eq!(fixes.len(), 2);
    assert!((fixes[1].t_s - 0.02).abs() < 1e-9);
    assert!(crate::nav::frame::placed(fixes.iter())[1].unwrap().y > 11.0);
    assert_eq!(p.stats().partial_first, 1);
}

#[test]
fn a_device_time_unit_mismatch_is_warned_about() {
    let mut p = processor(true);
    let mut out = VecDeque::new();
    // Microseconds read as milliseconds: the device seems to run at 0.1 Hz.
    for k in 0..100 {
        let t = 0.01 * k as f64;
        p.handle(imu(t, &imu_line(t * 1e6, k)), &mut out).unwrap();
    }
    let rate = p.measured_rate_hz().unwrap();
    p.adopt_rate(rate, true, &mut out);
    let n = notes(&out.into_iter().collect::<Vec<_>>());
    assert!(n.iter().any(|(_, t)| t.contains("unit")), "{n:?}");
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn any_line() -> impl Strategy<Value = String> {
        prop_oneof![
            "[ -~\u{80}-\u{10ffff}]{0,60}",
            "\\$(GP|GN|XX)(GGA|RMC|VTG|GSV),[0-9A-Z.,\\-]{0,60}\\*[0-9A-F]{2}",
            "[0-9.\\-]{1,8}(,[0-9.\\-eE]{1,8}){5,9}",
            (0u32..100_000).prop_map(|t_ms| imu_line(f64::from(t_ms), 1)),
            (0.0..86_400.0f64, any::<bool>()).prop_map(|(utc_s, valid)| {
                nmea_writer::gga(&FixFields {
                    utc_s,
                    position: valid.then_some((47.0, 8.0, 400.0)),
                    satellites: 8,
                    hdop: 1.0,
                    speed_m_s: 0.0,
                    course_deg: 0.0,
                })
            }),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(150))]

        /// Whatever comes down the line: no panic, and items in sensor-time order.
        #[test]
        fn any_lines_never_panic_and_stay_in_order(
            has_time in any::<bool>(),
            lines in prop::collection::vec((any::<bool>(), 0.0..0.05f64, any_line()), 0..80),
        ) {
            let mut p = processor(has_time);
            let mut out = VecDeque::new();
            let mut arrival_s = 0.0;
            for (gps, dt_s, text) in lines {
                arrival_s += dt_s;
                let role = if gps { PortRole::Gps } else { PortRole::Imu };
                let event = ReaderEvent::Line { role, arrival_s, text };
                if p.handle(event, &mut out).is_err() {
                    break;
                }
            }
            p.finish(&mut out);
            let items: Vec<SourceItem> = out.into_iter().collect();
            prop_assert!(items.iter().map(item_t_s).all(|t| t.is_finite() && t >= 0.0));
            prop_assert!(in_order_but_gps(&items));
            let fix_times: Vec<f64> = fixes(&items).iter().map(|f| f.t_s).collect();
            prop_assert!(fix_times.windows(2).all(|w| w[0] <= w[1]), "{fix_times:?}");
        }
    }
}

#[test]
fn a_device_time_out_of_line_is_skipped_and_a_real_gap_kept() {
    // The import's hold (`import::Timeline`): a time far ahead waits for the next line.
    let mut p = processor(true);
    let mut out = VecDeque::new();
    p.handle(imu(0.0, &imu_line(1000.0, 0)), &mut out).unwrap();
    p.adopt_rate(100.0, false, &mut out);
    // 1090 ms is out of line (the next follows 1010); then a real gap of 500 ms at 1520.
    let times_ms = [1010.0, 1090.0, 1020.0, 1030.0, 1520.0, 1530.0, 1540.0];
    for (k, t_ms) in times_ms.into_iter().enumerate() {
        p.handle(imu(0.01 * (k + 1) as f64, &imu_line(t_ms, k + 1)), &mut out)
            .unwrap();
    }
    let items: Vec<_> = out.into_iter().collect();
    let t: Vec<f64> = samples(&items).iter().map(|s| s.t_s).collect();
    let expected = [0.0, 0.01, 0.02, 0.03, 0.52, 0.53, 0.54];
    assert_eq!(t.len(), expected.len(), "{t:?}");
    assert!(
        t.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-9),
        "{t:?}"
    );
    let s = p.stats();
    assert_eq!(
        (s.time_out_of_line, s.time_jumps, s.time_backwards),
        (1, 1, 0)
    );
    let n = notes(&items);
    assert!(
        n.iter().any(|(_, t)| t.contains("time out of line")),
        "{n:?}"
    );
}

#[test]
fn one_bad_device_time_while_the_rate_is_measured_does_not_spoil_it() {
    // 100 Hz device times, the second one corrupted (50 s ahead): the rate is measured from
    // the median interval, so it is 100 Hz, not 0.02 Hz — which would have made every later
    // line a step back — and the run goes on after the clock is taken up again.
    let mut p = processor(true);
    let mut out = VecDeque::new();
    for k in 0..100usize {
        let t_ms = if k == 1 {
            51_000.0
        } else {
            1000.0 + 10.0 * k as f64
        };
        p.handle(imu(0.01 * k as f64, &imu_line(t_ms, k)), &mut out)
            .unwrap();
    }
    let rate = p.measured_rate_hz().unwrap();
    assert!((rate - 100.0).abs() < 1e-6, "{rate}");
    p.adopt_rate(rate, true, &mut out);
    for k in 100..200usize {
        p.handle(
            imu(0.01 * k as f64, &imu_line(1000.0 + 10.0 * k as f64, k)),
            &mut out,
        )
        .unwrap();
    }
    let items: Vec<_> = out.into_iter().collect();
    // Lost: the lines behind the bad time until the clock counts as restarted.
    let n = samples(&items).len();
    assert!(n >= 190, "{n} samples kept of 200");
}

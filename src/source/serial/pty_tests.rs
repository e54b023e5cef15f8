//! End to end through a pseudo terminal: the test plays the device on the master side, the
//! source opens the slave by its path (`/dev/pts/N`) exactly as it opens a user's
//! `/dev/ttyUSB0`. Closing the master is the device being unplugged. Runs without root.

use super::decode::TestCsvDecoder;
use super::*;
use crate::nmea::{self as nmea_writer, FixFields};
use crate::source::common::testing::{fixes, in_order_but_gps, note_texts as notes, samples};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::thread;
use std::time::Instant;

/// A pty pair and the slave's path. The slave end is kept open until the source has opened
/// its own, so nothing written meanwhile is lost.
fn pty() -> (TTYPort, TTYPort, String) {
    let (master, slave) = TTYPort::pair().expect("a pseudo terminal");
    let path = slave.name().expect("the slave's path");
    (master, slave, path)
}

/// Write each chunk at its time (s after the start), then wait `close_after_s` and close the
/// master. A failed write (nobody reading any more) ends the play early.
fn play(
    mut master: TTYPort,
    script: Vec<(f64, Vec<u8>)>,
    close_after_s: f64,
) -> thread::JoinHandle<()> {
    thread::spawn(move || {
        let start = Instant::now();
        let mut last_s = 0.0;
        for (at_s, bytes) in script {
            let due = Duration::from_secs_f64(at_s);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                thread::sleep(wait);
            }
            if master.write_all(&bytes).is_err() {
                return;
            }
            last_s = at_s;
        }
        let due = Duration::from_secs_f64(last_s + close_after_s);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            thread::sleep(wait);
        }
        drop(master);
    })
}

fn config(path: &str) -> SerialConfig {
    SerialConfig {
        silent_timeout: Duration::from_secs(3),
        ..SerialConfig::new(path)
    }
}

/// Everything the source delivers until its error.
fn drain(source: &mut SerialImuSource) -> (Vec<SourceItem>, anyhow::Error) {
    let mut items = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        assert!(Instant::now() < deadline, "the source never ended");
        match source.next_item() {
            Ok(Some(item)) => items.push(item),
            Ok(None) => panic!("a live source has no end of data"),
            Err(e) => return (items, e),
        }
    }
}

const IMU_LINES: usize = 500;
const PERIOD_S: f64 = 0.005;
/// A GPS epoch every 40 lines (5 Hz), at these line numbers.
fn has_epoch(k: usize) -> bool {
    k % 40 == 20
}

#[test]
fn device_time_and_gps_on_one_port_then_the_device_goes_away() {
    let (mut master, slave, path) = pty();
    // Already talking when the port opens: the tail of a line waits in the buffer.
    master
        .write_all(b"ial line from before\r\nt_ms,gx,gy,gz,ax,ay,az\r\n")
        .unwrap();
    let mut script = Vec::new();
    let mut epochs = 0;
    for k in 0..IMU_LINES {
        let mut text = format!(
            "{},{},{},0.5,0.1,0.2,9.81\r\n",
            1000 + 5 * k,
            k as f64 * 1e-3,
            -(k as f64) * 1e-3
        );
        if has_epoch(k) {
            // 1 m further north each epoch.
            let f = FixFields {
                utc_s: 43_200.0 + 0.2 * epochs as f64,
                position: Some((
                    47.0 + (epochs as f64 / 6_371_000.0).to_degrees(),
                    8.0,
                    400.0,
                )),
                satellites: 8,
                hdop: 0.8,
                speed_m_s: 1.0,
                course_deg: 0.0,
            };
            text.push_str(&format!(
                "{}\r\n{}\r\n",
                nmea_writer::gga(&f),
                nmea_writer::rmc(&f)
            ));
            epochs += 1;
        }
        script.push((0.05 + PERIOD_S * k as f64, text.into_bytes()));
    }
    // Let the reader take everything, then a line is cut off by the unplugging.
    let end_s = 0.05 + PERIOD_S * IMU_LINES as f64 + 0.3;
    script.push((end_s, b"3505,0.1,0.2".to_vec()));
    let device = play(master, script, 0.1);

    let mut source =
        SerialImuSource::open(config(&path), Box::new(TestCsvDecoder { has_time: true }))
            .expect("the source opens");
    drop(slave);
    assert!(
        (source.rate_hz() - 200.0).abs() < 1e-6,
        "{}",
        source.rate_hz()
    );
    assert_eq!(source.delivery(), Delivery::Live);
    assert!(
        source.describe().contains("time from the device clock"),
        "{}",
        source.describe()
    );
    let (items, error) = drain(&mut source);
    device.join().unwrap();

    let s = samples(&items);
    assert_eq!(
        s.len(),
        IMU_LINES,
        "every sample written before the unplugging"
    );
    for (k, s) in s.iter().enumerate() {
        assert_eq!(s.seq, k as u64);
        assert!((s.t_s - PERIOD_S * k as f64).abs() < 1e-9, "{k}: {}", s.t_s);
        assert!((s.gyro_body_rad_s.x - k as f64 * 1e-3).abs() < 1e-12);
        assert!((s.gyro_body_rad_s.y + k as f64 * 1e-3).abs() < 1e-12);
        assert_eq!(s.accel_body_m_s2.z, 9.81);
    }
    let f = fixes(&items);
    assert_eq!(f.len(), epochs);
    let world = crate::nav::frame::placed(f.iter());
    for (e, fix) in f.iter().enumerate() {
        let p = world[e].unwrap();
        assert!(
            (p.y - e as f64).abs() < 0.03 && p.x.abs() < 0.03,
            "{e}: {p}"
        );
        assert_eq!(fix.nmea.len(), 2);
        assert!((fix.accuracy_m - 2.0).abs() < 1e-9);
    }
    assert!(
        in_order_but_gps(&items),
        "samples and notes in sensor-time order"
    );

    let text = format!("{error:#}");
    let lines = 1 + IMU_LINES + 2 * epochs;
    assert!(
        text.starts_with(&format!("serial port {path} went away after "))
            && text.contains(&format!(" s ({lines} lines): ")),
        "{text}"
    );
    let n = notes(&items);
    assert!(
        n.iter().any(|t| t.contains("discarded the first 20 bytes")),
        "{n:?}"
    );
    assert!(
        n.iter().any(|t| t.contains("sample rate 200.00 Hz")),
        "{n:?}"
    );
    assert!(
        n.iter()
            .any(|t| t.starts_with("timing of 500 samples from the device clock"))
    );
    let stats = source.stats();
    assert_eq!((stats.samples, stats.headers, stats.skipped), (500, 1, 0));
    assert_eq!((stats.partial_first, stats.gps.fixes), (1, epochs as u64));
    // After the error, the same error again.
    assert!(source.next_item().is_err());
}

#[test]
fn without_a_time_column_samples_are_stamped_on_arrival_and_the_jitter_reported() {
    let (master, slave, path) = pty();
    let mut script = vec![(0.0, b"\r\n".to_vec())];
    for k in 0..300 {
        let text = format!("{},0,0,0,0,9.81\n", k as f64 * 1e-3);
        script.push((0.02 + PERIOD_S * k as f64, text.into_bytes()));
    }
    let device = play(master, script, 0.2);
    let mut source =
        SerialImuSource::open(config(&path), Box::new(TestCsvDecoder { has_time: false }))
            .expect("the source opens");
    drop(slave);
    let rate_hz = source.rate_hz();
    assert!((150.0..260.0).contains(&rate_hz), "{rate_hz}");
    let (items, error) = drain(&mut source);
    device.join().unwrap();
    assert!(format!("{error:#}").contains("went away"), "{error:#}");
    let s = samples(&items);
    assert_eq!(s.len(), 300);
    assert_eq!(s[0].t_s, 0.0);
    assert!(s.windows(2).all(|w| w[1].t_s > w[0].t_s));
    let last_s = s[299].t_s;
    assert!((last_s - 299.0 * PERIOD_S).abs() < 0.3, "{last_s}");
    for (k, s) in s.iter().enumerate() {
        assert!((s.gyro_body_rad_s.x - k as f64 * 1e-3).abs() < 1e-12);
    }
    let timing = source.stats().timing;
    assert_eq!(timing.time_source, Some(imu::TimeSource::Arrival));
    assert!(timing.arrival_interval_std_s.is_some_and(|j| j >= 0.0));
    assert!(timing.arrival_interval_max_dev_s.is_some());
    assert!(
        timing
            .measured_rate_hz
            .is_some_and(|r| (150.0..260.0).contains(&r))
    );
    let n = notes(&items);
    let summary = n
        .iter()
        .find(|t| t.starts_with("timing of 300 samples"))
        .unwrap();
    assert!(
        summary.contains("arrival times") && summary.contains("jitter"),
        "{summary}"
    );
    assert!(
        n.iter().any(|t| t.contains("measured from arrival times")),
        "{n:?}"
    );
}

#[test]
fn a_silent_port_is_a_clear_error() {
    let (master, slave, path) = pty();
    let config = SerialConfig {
        silent_timeout: Duration::from_millis(300),
        ..SerialConfig::new(&path)
    };
    let started = Instant::now();
    let e = SerialImuSource::open(config, Box::new(TestCsvDecoder { has_time: true }))
        .err()
        .expect("no data is an error");
    assert!(started.elapsed() < Duration::from_secs(2));
    let text = format!("{e:#}");
    assert_eq!(
        text,
        format!(
            "no data from {path} in 0.3 s: wrong baud rate or device not sending? (115200 baud now)"
        )
    );
    drop((master, slave));
}

#[test]
fn a_port_that_does_not_exist_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ttyUSB0");
    let path = path.to_str().unwrap();
    let e = SerialImuSource::open(
        SerialConfig::new(path),
        Box::new(TestCsvDecoder { has_time: true }),
    )
    .err()
    .expect("an error");
    let text = format!("{e:#}");
    assert!(
        text.starts_with(&format!("serial port {path} does not exist (")) && text.contains("found"),
        "{text}"
    );
}

#[test]
fn garbage_at_a_wrong_baud_rate_is_a_clear_error() {
    let (master, slave, path) = pty();
    let script = (0..300)
        .map(|k| (0.001 * k as f64, b"\x01\x7f~garbage~\r\n".to_vec()))
        .collect();
    let device = play(master, script, 0.5);
    let e = SerialImuSource::open(config(&path), Box::new(TestCsvDecoder { has_time: true }))
        .err()
        .expect("garbage is an error");
    let text = format!("{e:#}");
    assert!(
        text.starts_with(&format!("200 lines in a row from {path} could not be used"))
            && text.contains("check the baud rate (115200 now) and the column mapping"),
        "{text}"
    );
    drop(slave);
    device.join().unwrap();
}

#[test]
fn dropping_the_source_stops_its_reader_at_once() {
    let (master, slave, path) = pty();
    // The device goes on talking for longer than the test waits.
    let script = (0..2000)
        .map(|k| {
            (
                0.005 * k as f64,
                format!("{},0,0,0,0,0,9.8\n", 5 * k).into_bytes(),
            )
        })
        .collect();
    let device = play(master, script, 0.0);
    let source = SerialImuSource::open(
        SerialConfig {
            rate_hz: Some(200.0),
            ..config(&path)
        },
        Box::new(TestCsvDecoder { has_time: true }),
    )
    .expect("the source opens");
    assert_eq!(source.rate_hz(), 200.0);
    let started = Instant::now();
    drop(source);
    assert!(
        started.elapsed() < Duration::from_millis(500),
        "{:?}",
        started.elapsed()
    );
    drop(slave);
    // With nobody reading, the device's writes fail or fill the buffer; do not wait for it.
    drop(device);
}

#[test]
fn a_gps_on_a_second_port_is_merged_in_arrival_order() {
    let (imu_master, imu_slave, imu_path) = pty();
    let (gps_master, gps_slave, gps_path) = pty();
    // Both start at a line end, so no first line is partial.
    let mut imu_script = vec![(0.0, b"\n".to_vec())];
    imu_script.extend((0..240).map(|k| {
        let line = format!("{},0,0,0,0,0,9.8\n", 20 + 5 * k);
        (0.02 + PERIOD_S * k as f64, line.into_bytes())
    }));
    let mut gps_script = vec![(0.0, b"\r\n".to_vec())];
    gps_script.extend((0..5).map(|e| {
        let f = FixFields {
            utc_s: 50_000.0 + 0.2 * e as f64,
            position: Some((-33.9, 151.2, 10.0 + e as f64)),
            satellites: 11,
            hdop: 1.2,
            speed_m_s: 0.0,
            course_deg: 0.0,
        };
        let burst = format!("{}\r\n{}\r\n", nmea_writer::gga(&f), nmea_writer::rmc(&f));
        (0.13 + 0.2 * e as f64, burst.into_bytes())
    }));
    let imu_device = play(imu_master, imu_script, 0.2);
    let gps_device = play(gps_master, gps_script, 0.5);
    let mut source = SerialImuSource::open(
        SerialConfig {
            gps_port: Some(gps_path.clone()),
            ..config(&imu_path)
        },
        Box::new(TestCsvDecoder { has_time: true }),
    )
    .expect("the source opens");
    drop((imu_slave, gps_slave));
    assert!(source.describe().contains(&format!("GPS on {gps_path}")));
    let (items, error) = drain(&mut source);
    imu_device.join().unwrap();
    gps_device.join().unwrap();
    assert!(format!("{error:#}").contains(&format!("serial port {imu_path} went away")));
    assert_eq!(samples(&items).len(), 240);
    let f = fixes(&items);
    assert_eq!(f.len(), 5, "{:?}", notes(&items));
    let world = crate::nav::frame::placed(f.iter());
    for (e, fix) in f.iter().enumerate() {
        assert!((world[e].unwrap().z - e as f64).abs() < 0.051);
        // Between the samples that arrived around it (sent at 0.13 + 0.2 e s).
        let sent_s = 0.13 + 0.2 * e as f64 - 0.02;
        assert!(
            (fix.t_s - sent_s).abs() < 0.1,
            "{e}: {} vs {sent_s}",
            fix.t_s
        );
    }
    assert!(
        in_order_but_gps(&items),
        "samples and notes in sensor-time order"
    );
    assert_eq!(source.stats().gps_port_lines, 10);
    // The closing timing line counts the fixes too.
    let n = notes(&items);
    assert!(
        n.iter()
            .any(|t| t.starts_with("timing of") && t.contains("; 5 GPS fix(es) from 10 NMEA")),
        "{n:?}"
    );
}

#[test]
fn a_stop_ends_the_wait_on_a_silent_device_and_gives_the_closing_report() {
    // Ctrl-C while the device says nothing: the source must not wait for its silence timeout
    // (10 s here) before it ends, and the timing report of a finished run is not lost.
    let (mut master, slave, path) = pty();
    let mut lines = String::new();
    for k in 0..50 {
        lines.push_str(&format!("{},0,0,0,0,0,9.81\r\n", 1000 + 10 * k));
    }
    master.write_all(lines.as_bytes()).unwrap();
    let mut source = SerialImuSource::open(
        SerialConfig {
            silent_timeout: Duration::from_secs(10),
            ..SerialConfig::new(&path)
        },
        Box::new(TestCsvDecoder { has_time: true }),
    )
    .expect("the source opens");
    let stop = crate::pipeline::Shutdown::default();
    source.watch_stop(&stop);
    let stopper = {
        let stop = stop.clone();
        thread::spawn(move || {
            thread::sleep(Duration::from_millis(500));
            stop.request_stop();
        })
    };
    let started = Instant::now();
    let mut items = Vec::new();
    while let Some(item) = source.next_item().expect("no error") {
        items.push(item);
        assert!(started.elapsed() < Duration::from_secs(8), "no end");
    }
    // Ended by the stop, well before the silence timeout.
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );
    stopper.join().unwrap();
    // The first line is dropped as possibly cut (the port opened mid-stream).
    assert_eq!(samples(&items).len(), 49);
    let closing = source.stopped();
    let n = notes(&closing);
    assert!(
        n.iter().any(|t| t.starts_with("timing of 49 samples")),
        "{n:?}"
    );
    drop((master, slave));
}

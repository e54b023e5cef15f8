//! Tests of the whole module through its public API: round trips of both forms, damage,
//! truncation, bad headers and bad lines, the replay source, size and speed.

use super::*;
use crate::output::EventLevel;
use crate::sample::{Command, GpsFix, RawSample, Reading, SiSample, SourceItem, Truth};
use crate::source::{Delivery, Source};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::fmt::Write as _;

mod bad_header;
mod bad_input;
mod damage;
mod files;
mod round_trip;
mod version1;

// Helpers, also for the property tests.

/// The seed board's channels as the integrator will describe them (Table 2 figures, rounded).
pub(super) fn ticks_header(truth: bool) -> RecordingHeader {
    let accel = 9.806_65 * 5.0 / 4096.0 / (0.1 * 2.5);
    let gyro = 5.0 / 4096.0 / (0.000_67 * 8.0 * 180.0 / std::f64::consts::PI);
    let mut channels: Vec<ChannelInfo> = ["ax", "ay", "az"]
        .iter()
        .map(|n| ChannelInfo::ticks(n, "m/s²", accel, 2048.0, (0, 4095)))
        .collect();
    channels.extend(
        ["wx", "wy", "wz"]
            .iter()
            .map(|n| ChannelInfo::ticks(n, "rad/s", gyro, 2048.0, (0, 4095))),
    );
    let temp = 0.122_07;
    channels.push(ChannelInfo::ticks(
        "T",
        "°C",
        temp,
        2048.0 - 25.0 / temp,
        (0, 4095),
    ));
    RecordingHeader {
        rate_hz: 500.0,
        start_utc: "2025-06-01T12:00:00Z".to_owned(),
        source: "simulated board, scenario demo, seed 1".to_owned(),
        board: Some(BoardRef::from_toml("seed", "name = \"seed\"\n")),
        reading: ReadingKind::Ticks,
        channels,
        truth,
        site: crate::source::Site::Unknown,
    }
}

pub(super) fn si_header(mag: bool, temp: bool, truth: bool) -> RecordingHeader {
    RecordingHeader {
        rate_hz: 100.0,
        start_utc: "2025-06-01T12:00:00.5+02:00".to_owned(),
        source: "imported log\twith a tab, a \\ and a line\nbreak".to_owned(),
        board: None,
        reading: ReadingKind::Si { mag, temp },
        channels: si_channels(mag, temp),
        truth,
        site: crate::source::Site::Unknown,
    }
}

pub(super) fn ticks_sample(seq: u64, t_s: f64, ticks: [u16; 7]) -> SourceItem {
    SourceItem::Sample {
        reading: Reading::Ticks(RawSample { seq, t_s, ticks }),
        truth: None,
    }
}

pub(super) fn truth(x: f64) -> Truth {
    Truth {
        sensor_bias: None,
        world_from_body: UnitQuaternion::new_unchecked(Quaternion::new(0.1 + 0.2, -0.0, 1e-300, x)),
        position_world_m: Vector3::new(x, -x, 5e-324),
        velocity_world_m_s: Vector3::new(f64::MAX, f64::MIN, 1.0 / 3.0),
        temp_c: 25.0 + x,
    }
}

/// Every field of an item, floats as their bits (NaN as the canonical one): equal
/// fingerprints mean a bit-exact round trip, which `PartialEq` cannot tell (-0.0 == 0.0).
pub(super) fn fingerprint(item: &SourceItem) -> String {
    let mut s = String::new();
    let mut f = |v: f64| {
        let v = if v.is_nan() { f64::NAN } else { v };
        let _ = write!(s, "{:016x},", v.to_bits());
    };
    let mut floats = Vec::new();
    let v3 = |v: &Vector3<f64>, out: &mut Vec<f64>| out.extend(v.iter().copied());
    let head = match item {
        SourceItem::Sample { reading, truth } => {
            let head = match reading {
                Reading::Ticks(r) => {
                    floats.push(r.t_s);
                    format!("S{} {:?}", r.seq, r.ticks)
                }
                Reading::Si(si) => {
                    floats.push(si.t_s);
                    v3(&si.accel_body_m_s2, &mut floats);
                    v3(&si.gyro_body_rad_s, &mut floats);
                    if let Some(m) = &si.mag_body_ut {
                        v3(m, &mut floats);
                    }
                    floats.extend(si.temp_c);
                    format!(
                        "s{} mag={} temp={}",
                        si.seq,
                        si.mag_body_ut.is_some(),
                        si.temp_c.is_some()
                    )
                }
            };
            if let Some(t) = truth {
                let q = t.world_from_body.quaternion();
                floats.extend([q.w, q.i, q.j, q.k]);
                v3(&t.position_world_m, &mut floats);
                v3(&t.velocity_world_m_s, &mut floats);
                floats.push(t.temp_c);
            }
            format!("{head} truth={}", truth.is_some())
        }
        SourceItem::Command { t_s, command } => {
            floats.push(*t_s);
            format!("C {command:?}")
        }
        SourceItem::Gps(g) => {
            floats.push(g.t_s);
            if let Some(p) = &g.position {
                floats.extend([p.lat_deg, p.lon_deg, p.alt_m]);
            }
            floats.push(g.accuracy_m);
            format!(
                "G pos={} sats={} {:?}",
                g.position.is_some(),
                g.satellites,
                g.nmea
            )
        }
        SourceItem::Note { t_s, level, text } => {
            floats.push(*t_s);
            format!("N {level:?} {text:?}")
        }
    };
    for v in floats {
        f(v);
    }
    format!("{head} | {s}")
}

pub(super) fn fingerprints(items: &[SourceItem]) -> Vec<String> {
    items.iter().map(fingerprint).collect()
}

/// A recording in memory.
pub(super) fn write_bytes(
    header: &RecordingHeader,
    format: RecordingFormat,
    items: &[SourceItem],
) -> Vec<u8> {
    let mut w = RecordingWriter::to_writer("mem", Vec::new(), header, format).unwrap();
    for item in items {
        w.write(item).unwrap();
    }
    w.finish().unwrap()
}

/// Everything a reader delivers, or its error.
pub(super) fn read_bytes(
    name: &str,
    bytes: Vec<u8>,
) -> anyhow::Result<(RecordingHeader, Vec<SourceItem>, ReadDiagnostics)> {
    let mut r = RecordingReader::from_bytes(name, bytes)?;
    let mut items = Vec::new();
    while let Some(item) = r.next_item()? {
        items.push(item);
    }
    Ok((r.header().clone(), items, r.diagnostics().clone()))
}

/// The items that are not the reader's own notes about skipped data (which start with the
/// file's name, `name: `).
pub(super) fn items_without_notes_of(name: &str, items: &[SourceItem]) -> Vec<SourceItem> {
    let prefix = format!("{name}:");
    items
        .iter()
        .filter(|i| {
            !matches!(i, SourceItem::Note { level: EventLevel::Warn, text, .. }
                if text.starts_with(&prefix))
        })
        .cloned()
        .collect()
}

fn data_items(items: &[SourceItem]) -> Vec<SourceItem> {
    items_without_notes_of("rec.lcr", items)
        .into_iter()
        .filter(|i| !matches!(i, SourceItem::Note { text, .. } if text.starts_with("rec.lca:")))
        .collect()
}

/// (offset, payload length, record count) of every block, walking the lengths.
pub(super) fn blocks(bytes: &[u8]) -> Vec<(usize, usize, u32)> {
    let le32 = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let mut at = 14 + le32(10) as usize + 4;
    let mut out = Vec::new();
    while at < bytes.len() {
        assert_eq!(bytes[at..at + 4], [0x89, b'L', b'C', b'B']);
        let len = le32(at + 4) as usize;
        out.push((at, len, le32(at + 8)));
        at += 16 + len;
    }
    out
}

/// Every kind of item with awkward values, for a ticks recording with truth.
fn awkward_ticks_items() -> Vec<SourceItem> {
    let mut items = vec![
        SourceItem::Note {
            t_s: 0.0,
            level: EventLevel::Info,
            text: "source: simulated board".to_owned(),
        },
        SourceItem::Command {
            t_s: 0.0,
            command: Command::NullStart,
        },
        ticks_sample(0, 0.0, [0, u16::MAX, 2048, 4095, 1, 65534, 2047]),
        ticks_sample(1, 1e-300, [u16::MAX; 7]),
        SourceItem::Sample {
            reading: Reading::Ticks(RawSample {
                seq: 2,
                t_s: 0.1 + 0.2,
                ticks: [0; 7],
            }),
            truth: Some(truth(-0.0)),
        },
        // A gap in seq (dropped records), and seq at its limits.
        ticks_sample(10, 0.5, [7; 7]),
        ticks_sample(u64::MAX - 1, 0.5, [8; 7]),
        ticks_sample(u64::MAX, 0.5, [9; 7]),
        ticks_sample(0, 0.75, [10; 7]),
    ];
    // Every other command (NullStart is above).
    for (i, command) in super::names::all_commands()
        .filter(|c| *c != Command::NullStart)
        .enumerate()
    {
        items.push(SourceItem::Command {
            t_s: 1.0 + i as f64,
            command,
        });
    }
    items.push(SourceItem::Gps(Box::new(GpsFix {
        t_s: 2.0,
        position: Some(crate::geodesy::Geodetic {
            lat_deg: -0.0,
            lon_deg: 1e-300,
            alt_m: f64::INFINITY,
        }),
        accuracy_m: f64::NAN,
        satellites: u32::MAX,
        nmea: vec![
            "$GPGGA,120000.00,4723.00000,N,00832.00000,E,1,08,0.9,400.0,M,48.0,M,,*47".to_owned(),
            String::new(),
            "odd \\ sentence\r\n with breaks\u{0} and é".to_owned(),
        ],
    })));
    items.push(SourceItem::Gps(Box::new(GpsFix {
        t_s: 2.5,
        position: None,
        accuracy_m: 99.0,
        satellites: 0,
        nmea: Vec::new(),
    })));
    for (level, text) in [
        (EventLevel::Warn, ""),
        (EventLevel::Error, "  leading and trailing spaces  "),
        (
            EventLevel::Info,
            "multi\nline\\text\twith \u{7f}\u{2028} and 😀",
        ),
    ] {
        items.push(SourceItem::Note {
            t_s: -1.5,
            level,
            text: text.to_owned(),
        });
    }
    items.push(SourceItem::Sample {
        reading: Reading::Ticks(RawSample {
            seq: 1,
            t_s: 3.0,
            ticks: [1, 2, 3, 4, 5, 6, 7],
        }),
        truth: Some(truth(f64::NEG_INFINITY)),
    });
    items
}

fn si_items(mag: bool, temp: bool) -> Vec<SourceItem> {
    (0..40)
        .map(|i| {
            let x = f64::from(i) * 0.1;
            SourceItem::Sample {
                reading: Reading::Si(SiSample {
                    seq: i as u64 * 2,
                    t_s: x,
                    accel_body_m_s2: Vector3::new(0.1 + 0.2, -0.0, 9.806_65),
                    gyro_body_rad_s: Vector3::new(1e-300, f64::NAN, -x),
                    mag_body_ut: mag.then(|| Vector3::new(48.0, -x, f64::INFINITY)),
                    temp_c: temp.then_some(25.0 + x),
                }),
                truth: (i % 3 == 0).then(|| truth(x)),
            }
        })
        .collect()
}

/// A ticks recording of `n` samples at 100 Hz: 50 samples (0.5 s) per block.
fn hundred_hz(n: u64) -> Vec<SourceItem> {
    (0..n)
        .map(|i| ticks_sample(i, i as f64 / 100.0, [(i % 4096) as u16; 7]))
        .collect()
}

fn err_text<T>(r: anyhow::Result<T>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => format!("{e:#}"),
    }
}

/// An ASCII file with the header line that starts with `prefix` replaced.
fn ascii_with(prefix: &str, line: &str) -> Vec<u8> {
    let text = String::from_utf8(write_bytes(
        &ticks_header(false),
        RecordingFormat::Ascii,
        &hundred_hz(3),
    ))
    .unwrap();
    assert!(text.lines().any(|l| l.starts_with(prefix)), "{prefix}");
    let mut out = String::new();
    for l in text.lines() {
        out.push_str(if l.starts_with(prefix) { line } else { l });
        out.push('\n');
    }
    out.into_bytes()
}

/// An ASCII ticks recording (with truth) of these data lines; the header is 50 lines, so the
/// first of them is line 51.
fn ascii_data(lines: &[&str]) -> Vec<u8> {
    let mut text = String::from_utf8(write_bytes(
        &ticks_header(true),
        RecordingFormat::Ascii,
        &[],
    ))
    .unwrap();
    assert_eq!(text.lines().count(), 50);
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    text.into_bytes()
}

fn valid_binary() -> Vec<u8> {
    write_bytes(
        &ticks_header(false),
        RecordingFormat::Binary,
        &hundred_hz(10),
    )
}

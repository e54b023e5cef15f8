//! Property tests across the module: no input makes the decoder, the timeline or the mapping
//! parser panic, and any table of numbers survives a file and the import unchanged (up to its
//! units and frame).

use super::file_source::ImportSource;
use super::file_source::tests::{drain, samples};
use super::frame::parse_frame;
use super::mapping::ColumnMap;
use super::reader::{LineDecoder, LineOutcome};
use super::spec::ImportSpec;
use super::timeline::{HeldFate, TimeVerdict, Timeline};
use nalgebra::Vector3;
use proptest::prelude::*;
use std::fmt::Write as _;

const MAPPINGS: [&str; 5] = [
    "time=1:s,gyro=2..4:deg/s,accel=5..7:g",
    "time=1:ns,gyro=2..4:rad/s,accel=5..7:m/s2,mag?=8..10:uT,temp?=11,gps?=12..14,frame=frd",
    "rate=100,gyro=[gx,gy,gz],accel=[ax,ay,az],frame=flu",
    "time=2:ms,gyro=3..5:deg/s,accel=6..8:g,skip=2,delim=space",
    "time=t:s,gyro=[gx,gy,gz]:deg/s,accel=[ax,ay,az]:g,mag=[mx,my,mz]:gauss,delim=semicolon",
];

/// A field that looks like a number, or almost.
fn numberish() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        (-1e3f64..1e3).prop_map(|v| format!("{v:.4}")),
        Just(String::new()),
        Just("NaN".to_string()),
        Just("-inf".to_string()),
        Just("1e999".to_string()),
        Just("99999999999999999999999".to_string()),
        "[-+.,eE0-9]{1,8}",
        "[a-zA-Z ()/#%\"]{1,10}",
        "\\PC{0,6}",
    ]
}

fn delimiter() -> impl Strategy<Value = &'static str> {
    prop_oneof![
        Just(","),
        Just(";"),
        Just("\t"),
        Just(" "),
        Just("  "),
        Just(", ")
    ]
}

fn line_of_fields() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(numberish(), 0..16),
        delimiter(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(fields, d, trailing, crlf)| {
            let mut line = fields.join(d);
            if trailing {
                line.push_str(d);
            }
            if crlf {
                line.push_str("\r\n");
            }
            line
        })
}

fn any_line() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..120)
            .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
        line_of_fields(),
        "\\PC{0,80}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn the_decoder_never_panics(mapping in 0..MAPPINGS.len(), lines in prop::collection::vec(any_line(), 1..40)) {
        let mut d = LineDecoder::with_map(&ColumnMap::parse(MAPPINGS[mapping]).unwrap());
        let mut tl = Timeline::new(None);
        for line in &lines {
            if let LineOutcome::Sample { device_t_s, values } = d.decode(line) {
                prop_assert!(values.accel_body_m_s2.iter().all(|v| v.is_finite()));
                prop_assert!(values.gyro_body_rad_s.iter().all(|v| v.is_finite()));
                if let Some(m) = values.mag_body_ut {
                    prop_assert!(m.iter().all(|v| v.is_finite()));
                }
                if let Some(t) = device_t_s {
                    let _ = tl.check(t);
                }
            }
        }
        let _ = tl.stats().to_string();
    }

    #[test]
    fn the_timeline_never_panics_and_keeps_time_rising(
        rate in prop::option::of(1e-3f64..1e6),
        times in prop::collection::vec(
            prop_oneof![
                any::<f64>(),
                (-10.0f64..10.0),
                Just(f64::NAN),
                Just(0.0),
            ],
            1..200,
        ),
    ) {
        let mut tl = Timeline::new(rate);
        let mut last: Option<f64> = None;
        for t in times {
            let checked = tl.check(t);
            // A held sample released by this one comes before it.
            let mut kept = Vec::new();
            match checked.held {
                Some(HeldFate::Keep { t_s, event }) => kept.push((t_s, event)),
                Some(HeldFate::Skip(why)) => { let _ = why.to_string(); }
                None => {}
            }
            if let TimeVerdict::Keep { t_s, event } = checked.verdict {
                kept.push((t_s, event));
            }
            for (t_s, event) in kept {
                prop_assert!(t_s.is_finite());
                if let Some(l) = last {
                    prop_assert!(t_s > l, "{t_s} after {l}");
                }
                last = Some(t_s);
                if let Some(e) = event {
                    let _ = e.to_string();
                }
            }
        }
        let _ = tl.finish();
        let _ = tl.stats().to_string();
    }

    #[test]
    fn the_mapping_parser_never_panics(text in "\\PC{0,60}", frame in "[-xyzfblrudnsew=,\\[\\] ]{0,14}") {
        let _ = ColumnMap::parse(&text);
        let _ = ImportSpec::parse(&text);
        let _ = parse_frame(&frame);
        let _ = ColumnMap::parse(&format!("time=1:s,gyro=2..4,accel=5..7:g,{text}"));
    }
}

/// How a generated table is written.
#[derive(Debug, Clone)]
struct Layout {
    delimiter: &'static str,
    header: bool,
    /// Nanosecond integers (from an epoch-like origin) instead of decimal seconds.
    ns_time: bool,
    gyro_deg: bool,
    accel_g: bool,
    frame: String,
}

fn layout() -> impl Strategy<Value = Layout> {
    let letters = prop::sample::select(vec!['f', 'b', 'r', 'l', 'u', 'd']);
    (
        prop_oneof![Just(","), Just(";"), Just("\t"), Just(" ")],
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        [letters.clone(), letters.clone(), letters],
    )
        .prop_filter_map(
            "a proper frame",
            |(delimiter, header, ns_time, gyro_deg, accel_g, l)| {
                let frame: String = l.iter().collect();
                parse_frame(&frame).ok().map(|_| Layout {
                    delimiter,
                    header,
                    ns_time,
                    gyro_deg,
                    accel_g,
                    frame,
                })
            },
        )
}

/// Rows of (interval in µs, six values). The values stay inside any IMU's range (±100 in
/// g, m/s², rad/s or °/s; beyond `reader::MAX_*` a line is skipped as corrupted). The
/// intervals are one period (100 µs–100 ms) with ±20 % jitter: a table that round-trips is a
/// regular log — an interval over `timeline::HOLD_FACTOR` periods that the next line does not
/// confirm is, by design, a corrupted time and skipped (the timeline's own tests cover that).
fn table() -> impl Strategy<Value = Vec<(u32, [f64; 6])>> {
    (100u32..100_000).prop_flat_map(|period_us| {
        prop::collection::vec(
            (
                0.8f64..1.2,
                [
                    -1e2f64..1e2,
                    -1e2f64..1e2,
                    -1e2f64..1e2,
                    -1e2f64..1e2,
                    -1e2f64..1e2,
                    -1e2f64..1e2,
                ],
            ),
            2..80,
        )
        .prop_map(move |rows| {
            rows.into_iter()
                .map(|(jitter, v)| (((f64::from(period_us) * jitter).round() as u32).max(1), v))
                .collect()
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn tables_round_trip_through_a_file(layout in layout(), rows in table()) {
        let mut text = String::new();
        let d = layout.delimiter;
        if layout.header {
            let names = ["t", "gx", "gy", "gz", "ax", "ay", "az"];
            text.push_str(&names.join(d));
            text.push('\n');
        }
        // Semicolon files get a decimal comma, as a European spreadsheet writes them.
        let num = |v: f64| {
            let s = format!("{v}");
            if d == ";" { s.replace('.', ",") } else { s }
        };
        let origin_ns: i64 = 1_403_636_579_758_555_392;
        let (mut t_us, mut times_s) = (0u64, Vec::new());
        for (dt_us, v) in &rows {
            t_us += u64::from(*dt_us);
            times_s.push(t_us as f64 * 1e-6);
            let t = if layout.ns_time {
                (origin_ns + t_us as i64 * 1000).to_string()
            } else {
                num(t_us as f64 * 1e-6)
            };
            let fields: Vec<String> = std::iter::once(t).chain(v.iter().map(|x| num(*x))).collect();
            writeln!(text, "{}", fields.join(d)).unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("table.txt");
        std::fs::write(&path, &text).unwrap();

        let mapping = format!(
            "time=1:{},gyro=2..4:{},accel=5..7:{},frame={}",
            if layout.ns_time { "ns" } else { "s" },
            if layout.gyro_deg { "deg/s" } else { "rad/s" },
            if layout.accel_g { "g" } else { "m/s2" },
            layout.frame,
        );
        let spec = ImportSpec::parse(&mapping).unwrap();
        let rot = spec.map.ours_from_log;
        let mut src = ImportSource::open(&path, &spec).unwrap();
        let s = samples(&drain(&mut src));
        prop_assert_eq!(s.len(), rows.len());
        let gyro_f = if layout.gyro_deg { 1f64.to_radians() } else { 1.0 };
        let accel_f = if layout.accel_g { 9.806_65 } else { 1.0 };
        for (k, ((_, v), got)) in rows.iter().zip(&s).enumerate() {
            prop_assert_eq!(got.seq, k as u64);
            let want_t = times_s[k] - times_s[0];
            prop_assert!((got.t_s - want_t).abs() < 1e-9, "t {} vs {}", got.t_s, want_t);
            let g = rot * (Vector3::new(v[0], v[1], v[2]) * gyro_f);
            let a = rot * (Vector3::new(v[3], v[4], v[5]) * accel_f);
            prop_assert!((got.gyro_body_rad_s - g).norm() <= 1e-12 * (1.0 + g.norm()));
            prop_assert!((got.accel_body_m_s2 - a).norm() <= 1e-12 * (1.0 + a.norm()));
        }
    }
}

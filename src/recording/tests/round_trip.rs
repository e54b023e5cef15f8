//! Both forms and the conversions between them keep every value bit for bit.

use super::*;

#[test]
fn binary_round_trip_is_bit_exact() {
    let header = ticks_header(true);
    let items = awkward_ticks_items();
    let bytes = write_bytes(&header, RecordingFormat::Binary, &items);
    let (h, back, diag) = read_bytes("rec.lcr", bytes).unwrap();
    assert_eq!(h, header);
    assert_eq!(fingerprints(&back), fingerprints(&items));
    assert!(diag.is_clean(), "{diag:?}");
    assert_eq!(diag.samples, 8);
}

#[test]
fn ascii_round_trip_is_bit_exact() {
    let header = ticks_header(true);
    let items = awkward_ticks_items();
    let bytes = write_bytes(&header, RecordingFormat::Ascii, &items);
    let (h, back, diag) = read_bytes("rec.lca", bytes).unwrap();
    assert_eq!(h, header);
    assert_eq!(fingerprints(&back), fingerprints(&items));
    assert!(diag.is_clean(), "{diag:?}");
}

#[test]
fn si_recordings_round_trip_with_every_optional_channel_set() {
    for (mag, temp) in [(false, false), (true, false), (false, true), (true, true)] {
        let header = si_header(mag, temp, true);
        let items = si_items(mag, temp);
        for format in [RecordingFormat::Binary, RecordingFormat::Ascii] {
            let bytes = write_bytes(&header, format, &items);
            let (h, back, _) = read_bytes("rec", bytes).unwrap();
            assert_eq!(h, header, "{format:?}");
            assert_eq!(
                fingerprints(&back),
                fingerprints(&items),
                "{format:?} {mag} {temp}"
            );
        }
    }
}

#[test]
fn binary_to_ascii_to_binary_gives_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("rec.lcr");
    let txt = dir.path().join("rec.lca");
    let again = dir.path().join("again.lcr");
    let header = ticks_header(true);
    let mut items = awkward_ticks_items();
    items.extend(hundred_hz(300).into_iter().map(|i| match i {
        SourceItem::Sample { reading, .. } => SourceItem::Sample {
            reading: match reading {
                Reading::Ticks(mut r) => {
                    r.t_s += 3.0;
                    Reading::Ticks(r)
                }
                other => other,
            },
            truth: Some(truth(0.5)),
        },
        other => other,
    }));
    let mut w = RecordingWriter::create_for_path(&bin, &header).unwrap();
    for item in &items {
        w.write(item).unwrap();
    }
    w.finish().unwrap();

    let s1 = convert(&bin, &txt).unwrap();
    assert_eq!(
        (s1.from, s1.to, s1.items),
        (
            RecordingFormat::Binary,
            RecordingFormat::Ascii,
            items.len() as u64
        )
    );
    let s2 = convert(&txt, &again).unwrap();
    assert_eq!(s2.samples, s1.samples);
    assert!(s2.diagnostics.is_clean());
    assert_eq!(std::fs::read(&bin).unwrap(), std::fs::read(&again).unwrap());

    let (h, back, _) = read_bytes("rec.lca", std::fs::read(&txt).unwrap()).unwrap();
    assert_eq!(h, header);
    assert_eq!(fingerprints(&back), fingerprints(&items));
}

#[test]
fn the_ascii_form_reads_as_documented() {
    let header = ticks_header(true);
    let items = vec![
        ticks_sample(0, 0.0, [2048, 2048, 2867, 2048, 2048, 2048, 2253]),
        SourceItem::Sample {
            reading: Reading::Ticks(RawSample {
                seq: 1,
                t_s: 0.002,
                ticks: [1; 7],
            }),
            truth: Some(Truth {
                sensor_bias: None,
                world_from_body: UnitQuaternion::identity(),
                position_world_m: Vector3::zeros(),
                velocity_world_m_s: Vector3::new(0.5, 0.0, 0.0),
                temp_c: 25.0,
            }),
        },
        SourceItem::Command {
            t_s: 0.002,
            command: Command::Feedback(true),
        },
        SourceItem::Gps(Box::new(GpsFix {
            t_s: 1.0,
            position: None,
            accuracy_m: 2.5,
            satellites: 4,
            nmea: vec!["$GPGGA,,,,,,0,04,,,,,,,*66".to_owned()],
        })),
        SourceItem::Note {
            t_s: 1.0,
            level: EventLevel::Warn,
            text: "GPS fix lost".to_owned(),
        },
    ];
    let text = String::from_utf8(write_bytes(&header, RecordingFormat::Ascii, &items)).unwrap();
    let data: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(
        data,
        [
            "S 0.0 0 2048 2048 2867 2048 2048 2048 2253",
            "S 0.002 1 1 1 1 1 1 1 1",
            "T 0.002 1 1.0 0.0 0.0 0.0 0.0 0.0 0.0 0.5 0.0 0.0 25.0",
            "C 0.002 Feedback on",
            "G 1.0 - - - 2.5 4 1",
            "M $GPGGA,,,,,,0,04,,,,,,,*66",
            "N 1.0 warn GPS fix lost",
        ]
    );
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "# LCINSREC ascii");
    assert_eq!(lines[1], "# format_version = 2");
    assert!(lines.contains(&"# rate_hz = 500.0"));
    assert!(lines.contains(&"# channel.6.adc_range = 0..4095"));
    assert!(lines.contains(&"# S t_s seq ax ay az wx wy wz T"));
}

#[test]
fn a_simulations_site_round_trips_and_a_site_off_the_earth_is_refused() {
    for site in [
        crate::source::Site::At(crate::source::sim::gps::SIM_ORIGIN),
        crate::source::Site::NonRotating,
    ] {
        let header = RecordingHeader {
            site,
            ..ticks_header(true)
        };
        for format in [RecordingFormat::Binary, RecordingFormat::Ascii] {
            let bytes = write_bytes(&header, format, &awkward_ticks_items());
            let (h, _, _) = read_bytes("rec", bytes).unwrap();
            assert_eq!(h, header, "{format:?}");
        }
    }
    let header = RecordingHeader {
        site: crate::source::Site::At(crate::source::sim::gps::SIM_ORIGIN),
        ..ticks_header(true)
    };
    let text = String::from_utf8(write_bytes(&header, RecordingFormat::Ascii, &[])).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("# site = "))
        .unwrap();
    for (bad, why) in [
        ("# site = 95,8.5,400", "no position on the Earth"),
        ("# site = 47.4,8.5", "latitude, longitude and height"),
        ("# site = 47.4,east,400", "'east' is not a number"),
    ] {
        let changed: String = text
            .lines()
            .map(|l| if l.starts_with("# site = ") { bad } else { l })
            .flat_map(|l| [l, "\n"])
            .collect();
        let e = err_text(read_bytes("rec.lca", changed.into_bytes()));
        assert!(
            e.contains(&format!("rec.lca:{}:", line + 1)) && e.contains(why),
            "{bad}: {e}"
        );
    }
}

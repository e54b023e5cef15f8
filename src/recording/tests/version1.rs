//! Version-1 recordings (GPS fixes in east, north, up about the source's own origin) read as
//! fixes in latitude, longitude and height (`recording::v1`).

use super::*;
use crate::geodesy::{Geodetic, enu_about, geodetic_at};
use crate::source::sim::gps::SIM_ORIGIN;

/// A version-1 ASCII recording (ticks, `truth` as given) with these data lines after a sample.
fn v1_ascii(truth: bool, lines: &[&str]) -> Vec<u8> {
    let mut text = String::from_utf8(write_bytes(
        &ticks_header(truth),
        RecordingFormat::Ascii,
        &[ticks_sample(0, 0.0, [2048; 7])],
    ))
    .unwrap()
    .replacen("# format_version = 2", "# format_version = 1", 1);
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    text.into_bytes()
}

fn fixes(items: &[SourceItem]) -> Vec<Option<Geodetic>> {
    items
        .iter()
        .filter_map(|i| match i {
            SourceItem::Gps(f) => Some(f.position),
            _ => None,
        })
        .collect()
}

fn gga() -> String {
    crate::nmea::sentence("GPGGA,120000.00,4723.00000,N,00832.00000,E,1,08,0.9,400.0,M,48.0,M,,")
}

#[test]
fn a_serial_receivers_fixes_are_placed_about_its_first_gga() {
    // Version 1 put the first fix at zero and the others at their offset from it.
    let bytes = v1_ascii(
        false,
        &[
            "G 0.5 0.0 0.0 0.0 2.5 8 1",
            &format!("M {}", gga()),
            "G 1.0 - - - 2.5 0 0",
            "G 1.5 10.0 20.0 1.0 2.5 8 0",
        ],
    );
    let (_, items, diag) = read_bytes("old.lca", bytes).unwrap();
    assert!(diag.is_clean());
    let f = fixes(&items);
    let first = f[0].unwrap();
    // GGA's position, its height above the ellipsoid (altitude + geoid separation).
    assert!(
        (first.lat_deg - (47.0 + 23.0 / 60.0)).abs() < 1e-10,
        "{first:?}"
    );
    assert!((first.lon_deg - (8.0 + 32.0 / 60.0)).abs() < 1e-10);
    assert!((first.alt_m - 448.0).abs() < 1e-6);
    assert_eq!(f[1], None);
    let later = enu_about(&first, &f[2].unwrap());
    assert!(
        (later - Vector3::new(10.0, 20.0, 1.0)).norm() < 1e-6,
        "{later}"
    );
    assert!(!items.iter().any(|i| matches!(i, SourceItem::Note { .. })));
}

#[test]
fn a_simulated_runs_fixes_are_placed_about_the_simulators_origin() {
    // `truth = yes`: the simulator's world, whatever the sentences say.
    let bytes = v1_ascii(
        true,
        &["G 0.5 3.0 -4.0 0.5 2.5 8 1", &format!("M {}", gga())],
    );
    let (_, items, _) = read_bytes("sim.lca", bytes).unwrap();
    let p = fixes(&items)[0].unwrap();
    let expected = geodetic_at(&SIM_ORIGIN, &Vector3::new(3.0, -4.0, 0.5));
    assert!((p.lat_deg - expected.lat_deg).abs() < 1e-12);
    assert!((p.lon_deg - expected.lon_deg).abs() < 1e-12);
    assert!((p.alt_m - expected.alt_m).abs() < 1e-6);
}

#[test]
fn fixes_without_sentences_keep_their_shape_about_a_stand_in_origin_and_say_so() {
    // An imported log's column fixes: no sentence names the origin.
    let bytes = v1_ascii(
        false,
        &["G 0.5 0.0 0.0 0.0 inf 0 0", "G 1.5 30.0 40.0 0.0 inf 0 0"],
    );
    let (_, items, diag) = read_bytes("import.lcr", bytes).unwrap();
    let f = fixes(&items);
    assert!(enu_about(&SIM_ORIGIN, &f[0].unwrap()).norm() < 1e-6);
    let world: Vec<_> = crate::nav::frame::placed(crate::source::common::testing::fix_refs(&items))
        .into_iter()
        .flatten()
        .collect();
    assert!((world[1] - Vector3::new(30.0, 40.0, 0.0)).norm() < 1e-6);
    // One note, before the first fix, and counted.
    let notes: Vec<&str> = items
        .iter()
        .filter_map(|i| match i {
            SourceItem::Note { text, level, .. } => {
                assert_eq!(*level, EventLevel::Warn);
                Some(text.as_str())
            }
            _ => None,
        })
        .collect();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].contains("format version 1"), "{}", notes[0]);
    assert!(
        matches!(items[1], SourceItem::Note { .. }),
        "{:?}",
        items[1]
    );
    assert_eq!(diag.notes_added, 1);
}

#[test]
fn the_binary_form_of_version_1_reads_the_same() {
    let ascii = v1_ascii(true, &["G 0.5 3.0 -4.0 0.5 2.5 8 0"]);
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("old.lca"), dir.path().join("new.lcr"));
    std::fs::write(&a, &ascii).unwrap();
    // Converting writes the current version: the fix is latitude, longitude, height there.
    convert(&a, &b).unwrap();
    let r = RecordingReader::open(&b).unwrap();
    assert_eq!(r.format_version(), FORMAT_VERSION);
    let (_, from_binary, _) = read_bytes("new.lcr", std::fs::read(&b).unwrap()).unwrap();
    let (_, from_ascii, _) = read_bytes("old.lca", ascii).unwrap();
    assert_eq!(fixes(&from_binary), fixes(&from_ascii));
}

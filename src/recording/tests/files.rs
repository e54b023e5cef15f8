//! The replay source, file names and conversion, the size of an hour and the read speed.

use super::*;

#[test]
fn replay_source_delivers_the_items_in_order_then_none() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rec.lcr");
    let items = awkward_ticks_items();
    let mut w =
        RecordingWriter::create(&path, &ticks_header(true), RecordingFormat::Binary).unwrap();
    for item in &items {
        w.write(item).unwrap();
    }
    w.finish().unwrap();
    let mut source = ReplaySource::open(&path).unwrap();
    assert_eq!(source.delivery(), Delivery::Lossless);
    assert_eq!(source.rate_hz(), 500.0);
    assert!(
        source
            .describe()
            .contains("rec.lcr (binary, 500 Hz, ticks): simulated board")
    );
    let expected = source.expected_samples().unwrap();
    assert!(
        (1..=items.len() as u64 * 4).contains(&expected),
        "{expected}"
    );
    let mut back = Vec::new();
    while let Some(item) = source.next_item().unwrap() {
        back.push(item);
    }
    // The file's notes come back marked as recorded ones; everything else as it was.
    let marked: Vec<SourceItem> = items
        .iter()
        .cloned()
        .map(|item| match item {
            SourceItem::Note { t_s, level, text } => SourceItem::Note {
                t_s,
                level,
                text: format!("(recorded) {text}"),
            },
            other => other,
        })
        .collect();
    assert_eq!(fingerprints(&back), fingerprints(&marked));
    assert!(source.next_item().unwrap().is_none());
    assert!(source.reader().diagnostics().is_clean());

    let boxed: Box<dyn Source> = Box::new(source);
    assert!(boxed.expected_samples().is_some());
    // The pipeline runs a writer on the navigation or acquisition thread.
    fn is_send<T: Send>(_: &T) {}
    is_send(
        &RecordingWriter::create_for_path(dir.path().join("w.lca"), &ticks_header(false)).unwrap(),
    );
}

#[test]
fn formats_are_told_by_extension_and_content() {
    for (name, format) in [
        ("a.lcr", RecordingFormat::Binary),
        ("a.LCR", RecordingFormat::Binary),
        ("a.lca", RecordingFormat::Ascii),
        ("dir.x/a.txt", RecordingFormat::Ascii),
    ] {
        assert_eq!(RecordingFormat::from_path(name.as_ref()).unwrap(), format);
    }
    assert!(RecordingFormat::from_path("a".as_ref()).is_err());
    // The reader goes by content: an ASCII file named .lcr is read as ASCII.
    let r = RecordingReader::from_bytes(
        "odd.lcr",
        write_bytes(&ticks_header(false), RecordingFormat::Ascii, &[]),
    )
    .unwrap();
    assert_eq!(r.format(), RecordingFormat::Ascii);
    assert_eq!(r.format_version(), 2);
}

#[test]
fn convert_refuses_to_overwrite_its_input_and_cleans_up_after_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("rec.lcr");
    std::fs::write(&bin, valid_binary()).unwrap();
    let e = err_text(convert_to(&bin, &bin, RecordingFormat::Binary));
    assert!(e.ends_with("input and output are the same file"), "{e}");
    assert_eq!(std::fs::read(&bin).unwrap(), valid_binary());

    let txt = dir.path().join("bad.lca");
    std::fs::write(&txt, ascii_data(&["S 0.0 0 1 2 3 4 5 6 7", "S 0.1 1 x"])).unwrap();
    let out = dir.path().join("out.lcr");
    let e = err_text(convert(&txt, &out));
    assert!(
        e.contains("bad.lca:52: sample has 1 value, the header lists 7"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn an_hour_at_500_hz_is_about_40_mb() {
    // One minute, scaled: 30 000 samples with the DAQ's noise in the low bits.
    let items: Vec<SourceItem> = (0..30_000u64)
        .map(|i| ticks_sample(i, i as f64 / 500.0, [(2048 + i % 7) as u16; 7]))
        .collect();
    let bytes = write_bytes(&ticks_header(false), RecordingFormat::Binary, &items);
    let hour_mb = bytes.len() as f64 * 60.0 / 1e6;
    assert!((40.0..45.0).contains(&hour_mb), "{hour_mb} MB");
}

//! Headers that cannot be read are refused with the file and the byte or line.

use super::*;

#[test]
fn not_a_recording_is_refused_with_its_first_bytes() {
    let e = err_text(read_bytes(
        "rec.lcr",
        b"PK\x03\x04\x14\x00\x00\x00\x08\x00zip".to_vec(),
    ));
    assert_eq!(
        e,
        "rec.lcr: byte 0: not a lowcost-ins recording (it starts with \
         \"PK\\x03\\x04\\x14\\x00\\x00\\x00…\", a recording with \"LCINSREC\" or \"# LCINSREC\")"
    );
    let e = err_text(read_bytes("rec.lcr", Vec::new()));
    assert!(e.contains("byte 0: the file is empty"), "{e}");
    let e = err_text(RecordingReader::open("/nonexistent/rec.lcr"));
    assert!(e.starts_with("/nonexistent/rec.lcr: cannot open"), "{e}");
}

#[test]
fn a_newer_version_asks_for_an_update() {
    let mut bytes = valid_binary();
    bytes[8..10].copy_from_slice(&3u16.to_le_bytes());
    assert_eq!(
        err_text(read_bytes("rec.lcr", bytes.clone())),
        "rec.lcr: byte 8: format version 3 is newer than this program reads (2); update \
         lowcost-ins"
    );
    // Even when the rest of the header is gone.
    assert!(err_text(read_bytes("rec.lcr", bytes[..12].to_vec())).contains("version 3 is newer"));
    bytes[8..10].copy_from_slice(&0u16.to_le_bytes());
    assert!(err_text(read_bytes("rec.lcr", bytes)).contains("version 0 does not exist"));

    let text = String::from_utf8(write_bytes(
        &ticks_header(false),
        RecordingFormat::Ascii,
        &[],
    ))
    .unwrap()
    .replace("format_version = 2", "format_version = 3");
    assert_eq!(
        err_text(read_bytes("rec.lca", text.into_bytes())),
        "rec.lca:2: format version 3 is newer than this program reads (2); update lowcost-ins"
    );
}

#[test]
fn a_truncated_or_damaged_header_is_fatal() {
    let bytes = valid_binary();
    for cut in [3, 8, 9, 13, 14, 40, blocks(&bytes)[0].0 - 1] {
        let e = err_text(read_bytes("rec.lcr", bytes[..cut].to_vec()));
        assert!(e.contains("truncated header"), "cut at {cut}: {e}");
        assert!(e.starts_with(&format!("rec.lcr: byte {cut}: ")), "{e}");
    }
    let mut bad = bytes.clone();
    bad[30] ^= 0x01;
    let e = err_text(read_bytes("rec.lcr", bad));
    assert!(e.contains("header CRC mismatch"), "{e}");
    assert!(e.contains("without it nothing can be read"), "{e}");

    let mut bad = bytes.clone();
    bad[10..14].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = err_text(read_bytes("rec.lcr", bad));
    assert!(
        e.starts_with("rec.lcr: byte 10: header length 4294967295 bytes is over"),
        "{e}"
    );

    let text = String::from_utf8(write_bytes(
        &ticks_header(false),
        RecordingFormat::Ascii,
        &[],
    ))
    .unwrap();
    let cut: String = text.lines().take(6).map(|l| format!("{l}\n")).collect();
    let e = err_text(read_bytes("rec.lca", cut.into_bytes()));
    assert_eq!(
        e,
        "rec.lca:6: truncated header: the file ends before '# end_header'"
    );
}

#[test]
fn impossible_header_values_are_refused_where_they_stand() {
    for (prefix, line, message) in [
        (
            "# rate_hz",
            "# rate_hz = -3.0",
            "rec.lca:4: rate_hz: sample rate -3.0 Hz",
        ),
        (
            "# rate_hz",
            "# rate_hz = inf",
            "rec.lca:4: rate_hz: sample rate inf Hz",
        ),
        (
            "# rate_hz",
            "# rate_hz = fast",
            "rec.lca:4: 'fast' is not a number",
        ),
        (
            "# reading",
            "# reading = volts",
            "rec.lca:3: unknown reading kind 'volts'",
        ),
        (
            "# reading",
            "# reading = si",
            "rec.lca:10: channels: 7 channels listed, a 'si'",
        ),
        (
            "# channels",
            "# channels = 0",
            "rec.lca:10: channels = '0': a count from 1 to 64",
        ),
        (
            "# channels",
            "# channels = 6",
            "rec.lca:41: unknown header key 'channel.6'",
        ),
        (
            "# truth",
            "# truth = maybe",
            "rec.lca:9: truth = 'maybe': yes or no",
        ),
        (
            "# truth",
            "# colour = red",
            "rec.lca:46: the header has no 'truth'",
        ),
        (
            "# source",
            "# source=x",
            "rec.lca:6: header line 'source=x' is not 'key = value'",
        ),
        (
            "# source",
            "# colour = red",
            "rec.lca:46: the header has no 'source'",
        ),
        (
            "# rate_hz",
            "# reading = si",
            "rec.lca:4: header key 'reading' appears twice",
        ),
        (
            "# board_hash",
            "# colour = red",
            "rec.lca:7: 'board' and 'board_hash' go together",
        ),
        (
            "# channel.2.gain",
            "# channel.2.gain = 0.0",
            "rec.lca:23: channel.2.gain: gain 0.0",
        ),
        (
            "# channel.0.adc_range",
            "# channel.0.adc_range = 4095..0",
            "rec.lca:15: channel.0.adc_range: ADC range 4095..0 is empty",
        ),
        (
            "# channel.0.adc_range",
            "# channel.0.adc_range = 0-4095",
            "rec.lca:15: ADC range '0-4095'",
        ),
        (
            "# channel.0.zero_ticks",
            "# channel.0.zero_ticks = NaN",
            "rec.lca:14: channel.0.zero_ticks: zero NaN",
        ),
        (
            "# channel.3 ",
            "# channel.3 = w x",
            "rec.lca:26: channel.3: channel name 'w x'",
        ),
        (
            "# channel.3.unit",
            "#channel.3.unit = x",
            "rec.lca:27: header lines start with '# '",
        ),
        (
            "# start_utc",
            "# start_utc = \\q",
            "rec.lca:5: bad escape '\\q'",
        ),
        (
            "# format_version",
            "# reading = ticks",
            "rec.lca:2: the header must start with 'format_version = N'",
        ),
        (
            "# LCINSREC",
            "# LCINSREC binary",
            "rec.lca:1: the first line of an ASCII recording is",
        ),
    ] {
        let e = err_text(read_bytes("rec.lca", ascii_with(prefix, line)));
        assert!(e.starts_with(message), "{line}: {e}");
    }
    // The colour line is an unknown key when nothing is missing.
    let mut text = String::from_utf8(ascii_with("# truth", "# truth = no")).unwrap();
    text = text.replacen("# truth = no\n", "# truth = no\n# colour = red\n", 1);
    let e = err_text(read_bytes("rec.lca", text.into_bytes()));
    assert!(
        e.starts_with("rec.lca:10: unknown header key 'colour'"),
        "{e}"
    );
}

#[test]
fn the_writer_refuses_a_header_a_reader_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.lcr");
    let mut h = ticks_header(false);
    h.rate_hz = 0.0;
    let e = err_text(RecordingWriter::create(&path, &h, RecordingFormat::Binary));
    assert!(
        e.contains("bad.lcr: header: rate_hz: sample rate 0.0 Hz"),
        "{e}"
    );
    assert!(!path.exists(), "no empty file is left");
    let mut h = ticks_header(false);
    h.channels.pop();
    let e = err_text(RecordingWriter::create(&path, &h, RecordingFormat::Binary));
    assert!(
        e.contains("6 channels listed, a 'ticks' recording has 7"),
        "{e}"
    );
    let mut h = si_header(false, false, false);
    h.channels[0].gain = 2.0;
    let e = err_text(RecordingWriter::create(&path, &h, RecordingFormat::Ascii));
    assert!(e.contains("an SI channel has gain 1"), "{e}");
    let e = err_text(RecordingWriter::create_for_path(
        dir.path().join("x.csv"),
        &ticks_header(false),
    ));
    assert!(
        e.contains("x.csv: a recording is named .lcr (binary) or .lca or .txt (ASCII)"),
        "{e}"
    );
}

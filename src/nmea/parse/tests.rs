use super::*;
use crate::nmea::{self as nmea_writer, FixFields};
use proptest::prelude::*;

/// `$BODY*CS` with the right checksum.
fn with_checksum(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body))
}

fn gga(line: &str) -> Gga {
    match parse_sentence(line) {
        Ok(NmeaSentence::Gga(g)) => g,
        other => panic!("{line}: {other:?}"),
    }
}

fn rmc(line: &str) -> Rmc {
    match parse_sentence(line) {
        Ok(NmeaSentence::Rmc(r)) => r,
        other => panic!("{line}: {other:?}"),
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn the_textbook_gga() {
    let g = gga("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47");
    assert_eq!(g.talker, "GP");
    assert_eq!(g.utc_s, Some(12.0 * 3600.0 + 35.0 * 60.0 + 19.0));
    let p = g.position.unwrap();
    assert!(close(p.lat_deg, 48.0 + 7.038 / 60.0, 1e-12), "{p:?}");
    assert!(close(p.lon_deg, 11.0 + 31.0 / 60.0, 1e-12), "{p:?}");
    assert_eq!(g.quality, 1);
    assert_eq!(g.satellites, Some(8));
    assert_eq!(g.hdop, Some(0.9));
    assert_eq!(g.alt_m, Some(545.4));
    assert_eq!(g.geoid_separation_m, Some(46.9));
}

#[test]
fn the_textbook_rmc() {
    let r = rmc("$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A");
    assert_eq!(r.utc_s, Some(45_319.0));
    assert!(r.valid);
    assert!(close(r.position.unwrap().lat_deg, 48.1173, 1e-12));
    assert_eq!(r.speed_knots, Some(22.4));
    assert_eq!(r.course_deg, Some(84.4));
    assert_eq!(r.date_dmy, Some((23, 3, 94)));
}

#[test]
fn the_textbook_vtg_and_a_u_blox_one() {
    let Ok(NmeaSentence::Vtg(v)) = parse_sentence("$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48")
    else {
        panic!()
    };
    assert_eq!(v.course_true_deg, Some(54.7));
    assert_eq!(v.speed_knots, Some(5.5));
    assert_eq!(v.speed_kmh, Some(10.2));
    assert!(v.valid);
    // u-blox at rest: no course, mode A.
    let Ok(NmeaSentence::Vtg(v)) = parse_sentence("$GNVTG,,T,,M,0.012,N,0.022,K,A*3E") else {
        panic!()
    };
    assert_eq!(v.course_true_deg, None);
    assert_eq!(v.speed_kmh, Some(0.022));
}

#[test]
fn every_accepted_talker_and_line_ends() {
    for talker in ["GP", "GN", "GL", "GA", "BD", "GB"] {
        let line = with_checksum(&format!(
            "{talker}GGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
        ));
        assert_eq!(gga(&line).talker, talker);
        assert_eq!(gga(&format!("{line}\r\n")).talker, talker);
    }
    // Lower-case hex digits are the same checksum.
    gga("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47");
    let e = parse_sentence(&with_checksum(
        "IIGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
    ))
    .unwrap_err();
    assert!(matches!(e, NmeaError::UnknownTalker { .. }), "{e}");
}

#[test]
fn a_wrong_checksum_shows_expected_and_found() {
    let e = parse_sentence("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48")
        .unwrap_err();
    assert_eq!(
        e,
        NmeaError::ChecksumMismatch {
            expected: 0x47,
            found: 0x48
        }
    );
    let text = e.to_string();
    assert!(text.contains("47") && text.contains("48"), "{text}");
}

#[test]
fn a_missing_or_malformed_checksum_is_rejected() {
    let body = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
    assert_eq!(parse_sentence(body), Err(NmeaError::MissingChecksum));
    for cs in ["*4", "*470", "*G7", "*", "*4 "] {
        let e = parse_sentence(&format!("{body}{cs}")).unwrap_err();
        assert!(matches!(e, NmeaError::BadChecksumField { .. }), "{cs}: {e}");
    }
}

/// A GGA with one field replaced (index after the address), checksum fixed up.
fn gga_with(field: usize, value: &str) -> Result<NmeaSentence, NmeaError> {
    let mut fields: Vec<&str> = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
        .split(',')
        .collect();
    fields[field + 1] = value;
    parse_sentence(&with_checksum(&fields.join(",")))
}

#[test]
fn impossible_values_are_rejected_and_named() {
    let cases: &[(usize, &str, &str)] = &[
        (0, "243519", "hour"),
        (0, "126019", "minutes"),
        (0, "123561", "seconds"),
        (0, "1235", "hhmmss"),
        (1, "9107.038", "90°"),
        (1, "4860.000", "minutes"),
        (1, "48-7.038", "not a number"),
        (1, "4807.0e1", "not a number"),
        (1, "", "missing"),
        (2, "X", "hemisphere"),
        (3, "18100.000", "180°"),
        (3, "01175.000", "minutes"),
        (3, "inf", "not a number"),
        (4, "N", "hemisphere"),
        (5, "9", "quality"),
        (5, "", "quality"),
        (6, "-1", "negative"),
        (6, "8.5", "whole number"),
        (7, "-0.9", "negative"),
        (7, "NaN", "not a number"),
        (8, "5e2", "not a number"),
        (8, "-", "not a number"),
        (9, "F", "unit"),
    ];
    for &(field, value, expected) in cases {
        let e = gga_with(field, value).unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(e, NmeaError::Field { .. }) && text.contains(expected),
            "field {field} = '{value}': {text}"
        );
    }
    // The edges that are possible.
    assert!(gga_with(1, "9000.000").is_ok());
    assert!(gga_with(3, "18000.000").is_ok());
    assert!(gga_with(0, "235960").is_ok(), "a leap second");
    assert!(gga_with(8, "-12.5").is_ok(), "below sea level");
    let e = parse_sentence(&with_checksum("GPGGA,123519,4807.038,N")).unwrap_err();
    assert!(matches!(e, NmeaError::TooFewFields { .. }), "{e}");
    let e = parse_sentence(&with_checksum(
        "GPRMC,123519,X,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
    ))
    .unwrap_err();
    assert!(e.to_string().contains("status"), "{e}");
    let e = parse_sentence(&with_checksum(
        "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,361.0,230394,003.1,W",
    ))
    .unwrap_err();
    assert!(e.to_string().contains("360"), "{e}");
    let e = parse_sentence(&with_checksum(
        "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,231394,003.1,W",
    ))
    .unwrap_err();
    assert!(e.to_string().contains("month"), "{e}");
}

#[test]
fn a_sentence_too_long_or_not_ascii_is_rejected() {
    let long = with_checksum(&format!("GPTXT,01,01,02,{}", "x".repeat(110)));
    assert!(matches!(
        parse_sentence(&long),
        Err(NmeaError::TooLong { .. })
    ));
    // Longer than the standard's 82 but within the lenient limit.
    let ok = with_checksum(&format!("GPTXT,01,01,02,{}", "x".repeat(80)));
    assert!(ok.len() > NMEA_STANDARD_MAX_CHARS && ok.len() <= NMEA_ACCEPTED_MAX_CHARS);
    assert!(parse_sentence(&ok).is_ok());
    assert_eq!(parse_sentence("$GPTXT,é*00"), Err(NmeaError::NonAscii));
    assert_eq!(parse_sentence("GPGGA,*00"), Err(NmeaError::NoDollar));
}

#[test]
fn unknown_sentence_types_are_other_but_still_checked() {
    for body in [
        "GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00",
        "GNGSA,A,3,01,02,,,,,,,,,,,2.5,1.3,2.1",
        "GPTXT,01,01,02,ANTSTATUS=OK",
        "PUBX,00,081350.00,4717.113210,N",
    ] {
        let line = with_checksum(body);
        let address = body.split(',').next().unwrap();
        assert_eq!(
            parse_sentence(&line),
            Ok(NmeaSentence::Other {
                address: address.to_string()
            }),
            "{line}"
        );
    }
    let e = parse_sentence("$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*75")
        .unwrap_err();
    assert!(matches!(e, NmeaError::ChecksumMismatch { .. }));
    for address in ["gpgga", "GPGG", "G", ""] {
        let e = parse_sentence(&with_checksum(&format!("{address},1"))).unwrap_err();
        assert!(matches!(e, NmeaError::BadAddress { .. }), "{address}: {e}");
    }
}

#[test]
fn no_fix_sentences_parse_with_empty_fields() {
    // u-blox before it knows anything.
    let g = gga(&with_checksum("GPGGA,,,,,,0,00,99.99,,,,,,"));
    assert_eq!((g.utc_s, g.position, g.quality), (None, None, 0));
    assert_eq!(g.satellites, Some(0));
    let r = rmc(&with_checksum("GPRMC,,V,,,,,,,,,,N"));
    assert!(!r.valid && r.position.is_none());
    // Status A but mode N is not valid either.
    let r = rmc(&with_checksum(
        "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,,,N",
    ));
    assert!(!r.valid);
    // Half a position is malformed.
    let e = gga_with(3, "").unwrap_err();
    assert!(e.to_string().contains("longitude"), "{e}");
}

fn fields(utc_s: f64, position: Option<(f64, f64, f64)>) -> FixFields {
    FixFields {
        utc_s,
        position,
        satellites: 9,
        hdop: 1.2,
        speed_m_s: 3.4,
        course_deg: 271.5,
    }
}

/// The values the writer puts in, compared with what the parser reads back, to the writer's
/// resolution (5 decimals of minutes, 0.1 m, 0.01 s, 0.01 kn, 0.1°).
fn assert_round_trip(f: &FixFields) {
    let g = gga(&nmea_writer::gga(f));
    let r = rmc(&nmea_writer::rmc(f));
    let utc = f.utc_s.rem_euclid(86_400.0);
    for t in [g.utc_s.unwrap(), r.utc_s.unwrap()] {
        let dt = (t - utc).abs();
        assert!(
            dt <= 0.005 + 1e-9 || (86_400.0 - dt) <= 0.005 + 1e-9,
            "{t} vs {utc}"
        );
    }
    match f.position {
        Some((lat, lon, alt)) => {
            let tol_deg = 0.000_005 / 60.0 + 1e-12;
            for p in [g.position.unwrap(), r.position.unwrap()] {
                assert!(close(p.lat_deg, lat, tol_deg), "{p:?} vs {lat}");
                assert!(close(p.lon_deg, lon, tol_deg), "{p:?} vs {lon}");
            }
            // The altitude is above the geoid: with the separation, the height is back.
            let h = g.alt_m.unwrap() + g.geoid_separation_m.unwrap();
            assert!(close(h, alt, 0.05 + 1e-9), "{h} vs {alt}");
            assert_eq!((g.quality, g.satellites), (1, Some(f.satellites)));
            assert!(close(g.hdop.unwrap(), f.hdop, 0.05 + 1e-9));
            assert!(r.valid);
            assert!(close(
                r.speed_knots.unwrap(),
                f.speed_m_s / 0.514_444,
                0.005 + 1e-9
            ));
            let course = f.course_deg.rem_euclid(360.0);
            let dc = (r.course_deg.unwrap() - course).abs();
            assert!(dc <= 0.05 + 1e-9 || dc >= 360.0 - 0.05 - 1e-9, "{dc}");
        }
        None => {
            assert_eq!((g.position, g.quality), (None, 0));
            assert!(!r.valid && r.position.is_none());
        }
    }
}

#[test]
fn the_projects_own_writer_round_trips() {
    assert_round_trip(&fields(45_319.5, Some((47.376_9, -8.541_7, 408.25))));
    assert_round_trip(&fields(0.0, Some((-33.9, 151.2, -5.0))));
    assert_round_trip(&fields(86_399.99, Some((89.999_999, 179.999_999, 8848.0))));
    assert_round_trip(&fields(12.0 * 3600.0, None));
}

/// The writer once rounded the seconds after splitting off the minutes, so 02:13:59.996 came
/// out as `021360.00`, which the parser rightly rejects. It now rounds the time of day first.
#[test]
fn the_writer_never_prints_sixty_seconds() {
    let f = fields(2.0 * 3600.0 + 13.0 * 60.0 + 59.996, None);
    let line = nmea_writer::gga(&f);
    assert!(line.starts_with("$GPGGA,021400.00,"), "{line}");
    assert!(parse_sentence(&line).is_ok(), "{line}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_fixes_from_the_writer_round_trip(
        utc_s in 0.0..86_400.0f64,
        lat in -89.999..89.999f64,
        lon in -179.999..179.999f64,
        alt in -400.0..9000.0f64,
        satellites in 0u32..40,
        hdop in 0.5..50.0f64,
        speed_m_s in 0.0..100.0f64,
        course_deg in -720.0..720.0f64,
        valid in any::<bool>(),
    ) {
        let f = FixFields {
            utc_s,
            position: valid.then_some((lat, lon, alt)),
            satellites,
            hdop,
            speed_m_s,
            course_deg,
        };
        assert_round_trip(&f);
    }

    /// Any one character of a valid sentence changed (other than a hex digit's case) makes it
    /// invalid: the XOR checksum catches every single-byte change. And nothing panics.
    #[test]
    fn a_mutated_sentence_is_always_rejected(
        which in 0usize..4,
        at in any::<prop::sample::Index>(),
        c in any::<char>(),
    ) {
        let line = [
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47",
            "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A",
            "$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48",
            "$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*74",
        ][which];
        prop_assert!(parse_sentence(line).is_ok());
        let i = at.index(line.len());
        let old = line.as_bytes()[i] as char;
        let same_hex = old.is_ascii_hexdigit() && c.is_ascii_hexdigit()
            && old.eq_ignore_ascii_case(&c) && i > line.len() - 3;
        // A trailing CR or LF is a line end, not part of the sentence.
        let line_end = i == line.len() - 1 && (c == '\r' || c == '\n');
        prop_assume!(c != old && !same_hex && !line_end);
        let mut mutated = line[..i].to_string();
        mutated.push(c);
        mutated.push_str(&line[i + 1..]);
        prop_assert!(parse_sentence(&mutated).is_err(), "{mutated}");
    }

    /// The checksum field replaced by any other value is rejected, showing both values.
    #[test]
    fn a_wrong_checksum_value_is_always_rejected(
        which in 0usize..3,
        wrong in any::<u8>(),
    ) {
        let body = [
            "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            "GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
            "GPVTG,054.7,T,034.4,M,005.5,N,010.2,K",
        ][which];
        let right = checksum(body);
        prop_assume!(wrong != right);
        let e = parse_sentence(&format!("${body}*{wrong:02X}")).unwrap_err();
        prop_assert_eq!(e, NmeaError::ChecksumMismatch { expected: right, found: wrong });
    }

}

proptest! {
    // Generating random text is the slow part (in a debug build): fewer cases.
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Random text, random sentences with valid checksums, random field soup: never a panic,
    /// and whatever parses has possible values.
    #[test]
    fn arbitrary_input_never_panics(
        raw in ".{0,140}",
        soup in prop::collection::vec("[0-9A-Z.,\\-]{0,12}", 0..16),
        kind in prop::sample::select(vec!["GPGGA", "GNRMC", "GPVTG", "GPGSV", "PUBX"]),
    ) {
        let _ = parse_sentence(&raw);
        let _ = parse_sentence(&format!("${raw}"));
        let line = with_checksum(&format!("{kind},{}", soup.join(",")));
        if let Ok(s) = parse_sentence(&line) {
            let position = match &s {
                NmeaSentence::Gga(g) => g.position,
                NmeaSentence::Rmc(r) => r.position,
                _ => None,
            };
            if let Some(p) = position {
                prop_assert!(p.lat_deg.abs() <= 90.0 && p.lon_deg.abs() <= 180.0);
            }
        }
    }
}

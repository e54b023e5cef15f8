//! NMEA 0183 sentences as a GPS receiver sends them, parsed: GGA (position fix), RMC
//! (recommended minimum) and VTG (course and speed over ground). Every other sentence type
//! (GSV, GSA, TXT, proprietary `$P…`) is recognised as [`NmeaSentence::Other`] after its
//! checksum is checked, so a receiver's full output can be fed in line by line.
//!
//! The parser is strict about what it reads, because a GPS position that is silently wrong is
//! worse than none: the checksum must be present and right, every field must be well formed
//! (plain decimal numbers only — no exponent, `inf` or `NaN`) and possible (latitude ≤ 90°,
//! longitude ≤ 180°, minutes < 60, hour < 24, satellites ≥ 0). An error names the sentence,
//! the field and the value.
//!
//! Written here rather than taken from the `nmea` crate (AeroRust, v0.8): that crate verifies
//! checksums but accepts latitudes above 90°, minutes of 60 or more (folded into the degrees)
//! and signed minutes, treats unknown sentence types as errors, keeps altitude and HDOP as
//! `f32`, and its errors (nom's) name neither field nor value.

use std::fmt;

/// The NMEA checksum of a sentence body (the text between `$` and `*`): the XOR of its bytes.
/// The same function as the writer's `crate::nmea::checksum`.
pub use super::checksum;

/// The longest sentence the standard allows: 82 characters, counting `$` and the closing
/// CR LF, so 80 without them.
pub const NMEA_STANDARD_MAX_CHARS: usize = 80;
/// The longest sentence accepted (without CR LF). Real receivers exceed the standard (a
/// Trimble GGA of 91, a Skytraq PSTI of 100 characters), so we are lenient up to 120; longer
/// lines are usually two sentences run together by a lost line end.
pub const NMEA_ACCEPTED_MAX_CHARS: usize = 120;

/// The talker IDs whose GGA, RMC and VTG we use: GPS, any combination (GNSS), GLONASS,
/// Galileo and BeiDou (`BD`, and `GB` as NMEA 4.10 names it).
const TALKERS: [&str; 6] = ["GP", "GN", "GL", "GA", "BD", "GB"];

/// One parsed sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum NmeaSentence {
    Gga(Gga),
    Rmc(Rmc),
    Vtg(Vtg),
    /// A well-formed sentence with a valid checksum that we do not interpret (GSV, GSA, TXT,
    /// a proprietary `$PUBX`…). `address` is the field before the first comma (`GPGSV`).
    Other {
        address: String,
    },
}

/// A latitude and longitude, degrees (north and east positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatLon {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

/// GGA: time, position, fix quality, satellites, HDOP, altitude.
#[derive(Debug, Clone, PartialEq)]
pub struct Gga {
    pub talker: String,
    /// UTC time of day of the fix, s (`None` before the receiver knows the time).
    pub utc_s: Option<f64>,
    pub position: Option<LatLon>,
    /// 0 no fix, 1 GPS, 2 DGPS, 3 PPS, 4 RTK fixed, 5 RTK float, 6 estimated, 7 manual,
    /// 8 simulator.
    pub quality: u8,
    pub satellites: Option<u32>,
    pub hdop: Option<f64>,
    /// Altitude above mean sea level, m.
    pub alt_m: Option<f64>,
    /// Geoid height above the WGS84 ellipsoid, m.
    pub geoid_separation_m: Option<f64>,
}

/// RMC: time, status, position, speed and course over ground, date.
#[derive(Debug, Clone, PartialEq)]
pub struct Rmc {
    pub talker: String,
    pub utc_s: Option<f64>,
    /// `A` (valid) in the status field, and not `N` (not valid) in the NMEA 2.3 mode field.
    pub valid: bool,
    pub position: Option<LatLon>,
    pub speed_knots: Option<f64>,
    /// Course over ground, degrees from true north.
    pub course_deg: Option<f64>,
    /// (day, month, two-digit year).
    pub date_dmy: Option<(u8, u8, u8)>,
}

/// VTG: course and speed over ground (no time: it belongs to the epoch it arrives in).
#[derive(Debug, Clone, PartialEq)]
pub struct Vtg {
    pub talker: String,
    pub course_true_deg: Option<f64>,
    pub speed_knots: Option<f64>,
    pub speed_kmh: Option<f64>,
    /// Not `N` (not valid) in the NMEA 2.3 mode field.
    pub valid: bool,
}

/// Why a line is not a usable sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum NmeaError {
    /// The line does not start with `$`.
    NoDollar,
    TooLong {
        chars: usize,
    },
    NonAscii,
    /// No `*hh` at the end.
    MissingChecksum,
    /// Something other than two hex digits after `*`.
    BadChecksumField {
        found: String,
    },
    /// `expected` is the checksum of the body as received, `found` the one the line carries.
    ChecksumMismatch {
        expected: u8,
        found: u8,
    },
    /// The address field (talker + type, `GPGGA`) is malformed.
    BadAddress {
        address: String,
    },
    /// A GGA, RMC or VTG from a talker we do not use.
    UnknownTalker {
        address: String,
    },
    TooFewFields {
        kind: &'static str,
        found: usize,
        needed: usize,
    },
    /// A field that is malformed or impossible.
    Field {
        kind: &'static str,
        field: &'static str,
        value: String,
        reason: &'static str,
    },
}

impl fmt::Display for NmeaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NmeaError::NoDollar => write!(f, "not an NMEA sentence (no leading '$')"),
            NmeaError::TooLong { chars } => write!(
                f,
                "sentence is {chars} characters long (NMEA allows {NMEA_STANDARD_MAX_CHARS}; \
                 up to {NMEA_ACCEPTED_MAX_CHARS} are accepted)"
            ),
            NmeaError::NonAscii => write!(f, "sentence contains non-ASCII characters"),
            NmeaError::MissingChecksum => write!(f, "missing checksum ('*hh' at the end)"),
            NmeaError::BadChecksumField { found } => {
                write!(f, "checksum field '*{found}' is not two hex digits")
            }
            NmeaError::ChecksumMismatch { expected, found } => write!(
                f,
                "checksum mismatch: the sentence's bytes give {expected:02X}, it carries {found:02X}"
            ),
            NmeaError::BadAddress { address } => {
                write!(f, "malformed address field '{address}'")
            }
            NmeaError::UnknownTalker { address } => write!(
                f,
                "talker ID of '{address}' is not one of {}",
                TALKERS.join(", ")
            ),
            NmeaError::TooFewFields {
                kind,
                found,
                needed,
            } => write!(f, "{kind} has {found} fields, needs at least {needed}"),
            NmeaError::Field {
                kind,
                field,
                value,
                reason,
            } => write!(f, "{kind} {field} '{value}': {reason}"),
        }
    }
}

impl std::error::Error for NmeaError {}

/// Parse one sentence, without its line end (a trailing CR or LF is tolerated).
pub fn parse_sentence(line: &str) -> Result<NmeaSentence, NmeaError> {
    let line = line.trim_end_matches(['\r', '\n']);
    if !line.is_ascii() {
        return Err(NmeaError::NonAscii);
    }
    // ASCII from here on: byte offsets are character offsets, slicing cannot split a char.
    let Some(rest) = line.strip_prefix('$') else {
        return Err(NmeaError::NoDollar);
    };
    let chars = line.len();
    if chars > NMEA_ACCEPTED_MAX_CHARS {
        return Err(NmeaError::TooLong { chars });
    }
    let Some((body, cs)) = rest.rsplit_once('*') else {
        return Err(NmeaError::MissingChecksum);
    };
    let found = parse_checksum_field(cs)?;
    let expected = checksum(body);
    if expected != found {
        return Err(NmeaError::ChecksumMismatch { expected, found });
    }
    let mut fields = body.split(',');
    let address = fields.next().unwrap_or_default();
    let fields: Vec<&str> = fields.collect();
    let proprietary = address.starts_with('P');
    let well_formed = address.len() >= 3
        && address
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit())
        && (proprietary || address.len() == 5);
    if !well_formed {
        return Err(NmeaError::BadAddress {
            address: address.to_string(),
        });
    }
    let kind = if proprietary { "" } else { &address[2..] };
    if !matches!(kind, "GGA" | "RMC" | "VTG") {
        return Ok(NmeaSentence::Other {
            address: address.to_string(),
        });
    }
    let talker = &address[..2];
    if !TALKERS.contains(&talker) {
        return Err(NmeaError::UnknownTalker {
            address: address.to_string(),
        });
    }
    let talker = talker.to_string();
    match kind {
        "GGA" => parse_gga(talker, &fields).map(NmeaSentence::Gga),
        "RMC" => parse_rmc(talker, &fields).map(NmeaSentence::Rmc),
        _ => parse_vtg(talker, &fields).map(NmeaSentence::Vtg),
    }
}

fn parse_checksum_field(cs: &str) -> Result<u8, NmeaError> {
    let bad = || NmeaError::BadChecksumField {
        found: cs.to_string(),
    };
    if cs.len() != 2 || !cs.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(bad());
    }
    u8::from_str_radix(cs, 16).map_err(|_| bad())
}

/// `$--GGA,hhmmss.ss,llll.ll,a,yyyyy.yy,a,x,xx,x.x,x.x,M,x.x,M,x.x,xxxx*hh`
fn parse_gga(talker: String, f: &[&str]) -> Result<Gga, NmeaError> {
    const K: &str = "GGA";
    // Up to the altitude; its unit, the geoid and the DGPS fields are optional.
    need(K, f, 9)?;
    let quality_field = f[5];
    let quality = match quality_field.as_bytes() {
        [d @ b'0'..=b'8'] => d - b'0',
        _ => {
            return Err(field_err(
                K,
                "fix quality",
                quality_field,
                "not a digit 0–8",
            ));
        }
    };
    let gga = Gga {
        talker,
        utc_s: utc_time(K, f[0])?,
        position: lat_lon(K, f[1], f[2], f[3], f[4])?,
        quality,
        satellites: satellites(K, f[6])?,
        hdop: unsigned(K, "HDOP", f[7])?,
        alt_m: signed(K, "altitude", f[8])?,
        geoid_separation_m: match f.get(10) {
            Some(v) => signed(K, "geoid separation", v)?,
            None => None,
        },
    };
    for (i, name) in [(9, "altitude unit"), (11, "geoid separation unit")] {
        if let Some(&unit) = f.get(i)
            && !unit.is_empty()
            && unit != "M"
        {
            return Err(field_err(K, name, unit, "not M (metres)"));
        }
    }
    Ok(gga)
}

/// `$--RMC,hhmmss.ss,A,llll.ll,a,yyyyy.yy,a,x.x,x.x,ddmmyy,x.x,a[,m[,s]]*hh`
fn parse_rmc(talker: String, f: &[&str]) -> Result<Rmc, NmeaError> {
    const K: &str = "RMC";
    // Up to the date; magnetic variation, mode (2.3) and navigational status (4.1) optional.
    need(K, f, 9)?;
    let status_ok = match f[1] {
        "A" => true,
        "V" => false,
        other => return Err(field_err(K, "status", other, "not A or V")),
    };
    if let Some(&variation) = f.get(9) {
        unsigned(K, "magnetic variation", variation)?;
    }
    if let Some(&hemisphere) = f.get(10)
        && !matches!(hemisphere, "" | "E" | "W")
    {
        return Err(field_err(
            K,
            "variation direction",
            hemisphere,
            "not E or W",
        ));
    }
    let mode_ok = match f.get(11) {
        Some(mode) => mode_indicator(K, mode)?,
        None => true,
    };
    Ok(Rmc {
        talker,
        utc_s: utc_time(K, f[0])?,
        valid: status_ok && mode_ok,
        position: lat_lon(K, f[2], f[3], f[4], f[5])?,
        speed_knots: unsigned(K, "speed", f[6])?,
        course_deg: course(K, f[7])?,
        date_dmy: date(K, f[8])?,
    })
}

/// `$--VTG,x.x,T,x.x,M,x.x,N,x.x,K[,m]*hh`
fn parse_vtg(talker: String, f: &[&str]) -> Result<Vtg, NmeaError> {
    const K: &str = "VTG";
    need(K, f, 8)?;
    for (i, unit, name) in [
        (1, "T", "true course unit"),
        (3, "M", "magnetic course unit"),
        (5, "N", "knots unit"),
        (7, "K", "km/h unit"),
    ] {
        // A receiver without a value may leave the unit letter out too.
        if !f[i].is_empty() && f[i] != unit {
            return Err(field_err(K, name, f[i], "unexpected unit letter"));
        }
    }
    course(K, f[2])?;
    let valid = match f.get(8) {
        Some(mode) => mode_indicator(K, mode)?,
        None => true,
    };
    Ok(Vtg {
        talker,
        course_true_deg: course(K, f[0])?,
        speed_knots: unsigned(K, "speed (knots)", f[4])?,
        speed_kmh: unsigned(K, "speed (km/h)", f[6])?,
        valid,
    })
}

fn need(kind: &'static str, f: &[&str], needed: usize) -> Result<(), NmeaError> {
    if f.len() < needed {
        Err(NmeaError::TooFewFields {
            kind,
            found: f.len(),
            needed,
        })
    } else {
        Ok(())
    }
}

fn field_err(
    kind: &'static str,
    field: &'static str,
    value: &str,
    reason: &'static str,
) -> NmeaError {
    NmeaError::Field {
        kind,
        field,
        value: value.to_string(),
        reason,
    }
}

/// `ddd` or `ddd.ddd`: digits with at most one decimal point, at least one digit, nothing
/// else (Rust's float parser would also take `1e5`, `inf`, `+1`).
fn is_plain_decimal(s: &str) -> bool {
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    (int.len() + frac.len()) > 0
        && int.bytes().all(|b| b.is_ascii_digit())
        && frac.bytes().all(|b| b.is_ascii_digit())
}

/// An optional non-negative number.
fn unsigned(kind: &'static str, field: &'static str, s: &str) -> Result<Option<f64>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    if s.starts_with('-') && is_plain_decimal(&s[1..]) {
        return Err(field_err(kind, field, s, "is negative"));
    }
    if !is_plain_decimal(s) {
        return Err(field_err(kind, field, s, "not a number"));
    }
    s.parse()
        .map(Some)
        .map_err(|_| field_err(kind, field, s, "not a number"))
}

/// An optional number that may be negative.
fn signed(kind: &'static str, field: &'static str, s: &str) -> Result<Option<f64>, NmeaError> {
    match s.strip_prefix('-') {
        Some(magnitude) if is_plain_decimal(magnitude) => {
            Ok(unsigned(kind, field, magnitude)?.map(|v| -v))
        }
        Some(_) => Err(field_err(kind, field, s, "not a number")),
        None => unsigned(kind, field, s),
    }
}

fn course(kind: &'static str, s: &str) -> Result<Option<f64>, NmeaError> {
    let value = unsigned(kind, "course", s)?;
    if value.is_some_and(|c| c > 360.0) {
        return Err(field_err(kind, "course", s, "more than 360°"));
    }
    Ok(value)
}

fn satellites(kind: &'static str, s: &str) -> Result<Option<u32>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    if s.starts_with('-') {
        return Err(field_err(kind, "satellites", s, "is negative"));
    }
    if !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(field_err(kind, "satellites", s, "not a whole number"));
    }
    s.parse()
        .map(Some)
        .map_err(|_| field_err(kind, "satellites", s, "too large"))
}

/// The NMEA 2.3 mode indicator; `Ok(false)` for `N` (data not valid).
fn mode_indicator(kind: &'static str, s: &str) -> Result<bool, NmeaError> {
    match s {
        "" | "A" | "D" | "E" | "F" | "M" | "P" | "R" | "S" => Ok(true),
        "N" => Ok(false),
        other => Err(field_err(
            kind,
            "mode",
            other,
            "not a mode letter (A D E F M N P R S)",
        )),
    }
}

impl Gga {
    /// The fix on the WGS-84 ellipsoid: its position where the quality says there is a fix,
    /// the height above the ellipsoid (the altitude is above the geoid: plus the separation).
    pub fn geodetic(&self) -> Option<crate::geodesy::Geodetic> {
        let p = self.position.filter(|_| self.quality > 0)?;
        Some(crate::geodesy::Geodetic {
            lat_deg: p.lat_deg,
            lon_deg: p.lon_deg,
            alt_m: self.alt_m.unwrap_or(0.0) + self.geoid_separation_m.unwrap_or(0.0),
        })
    }
}

/// The UTC time of day of a sentence whose first field is one (GGA, RMC, GST, ZDA…), s;
/// None where that field is empty or not a time.
pub fn sentence_utc_s(line: &str) -> Option<f64> {
    let body = line.split('*').next()?;
    let field = body.split(',').nth(1)?;
    utc_time("", field).ok().flatten()
}

/// `hhmmss` or `hhmmss.sss` → seconds of the day.
fn utc_time(kind: &'static str, s: &str) -> Result<Option<f64>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    let bad = |reason| field_err(kind, "UTC time", s, reason);
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    if int.len() != 6 || !is_plain_decimal(s) {
        return Err(bad("not hhmmss[.ss]"));
    }
    let digits = |r: std::ops::Range<usize>| int[r].parse::<u32>().map_err(|_| bad("not hhmmss"));
    let (h, m, sec) = (digits(0..2)?, digits(2..4)?, digits(4..6)?);
    if h >= 24 {
        return Err(bad("hour is 24 or more"));
    }
    if m >= 60 {
        return Err(bad("minutes are 60 or more"));
    }
    // 60 is a leap second, which only 23:59 can have.
    if sec > 60 || (sec == 60 && (h, m) != (23, 59)) {
        return Err(bad("seconds are 60 or more"));
    }
    let frac_s = if frac.is_empty() {
        0.0
    } else {
        format!("0.{frac}")
            .parse::<f64>()
            .map_err(|_| bad("not hhmmss[.ss]"))?
    };
    Ok(Some(f64::from(h * 3600 + m * 60 + sec) + frac_s))
}

/// `ddmmyy` → (day, month, year).
fn date(kind: &'static str, s: &str) -> Result<Option<(u8, u8, u8)>, NmeaError> {
    if s.is_empty() {
        return Ok(None);
    }
    let bad = |reason| field_err(kind, "date", s, reason);
    if s.len() != 6 || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad("not ddmmyy"));
    }
    let two = |r: std::ops::Range<usize>| s[r].parse::<u8>().map_err(|_| bad("not ddmmyy"));
    let (d, m, y) = (two(0..2)?, two(2..4)?, two(4..6)?);
    if !(1..=31).contains(&d) {
        return Err(bad("day is not 1–31"));
    }
    if !(1..=12).contains(&m) {
        return Err(bad("month is not 1–12"));
    }
    Ok(Some((d, m, y)))
}

/// Latitude `ddmm.mmmm`,`N|S` and longitude `dddmm.mmmm`,`E|W`; all four empty means no
/// position.
fn lat_lon(
    kind: &'static str,
    lat: &str,
    ns: &str,
    lon: &str,
    ew: &str,
) -> Result<Option<LatLon>, NmeaError> {
    if [lat, ns, lon, ew].iter().all(|s| s.is_empty()) {
        return Ok(None);
    }
    let lat_deg = angle(kind, "latitude", lat, 2, 90.0)?;
    let lon_deg = angle(kind, "longitude", lon, 3, 180.0)?;
    let lat_deg = match ns {
        "N" => lat_deg,
        "S" => -lat_deg,
        other => return Err(field_err(kind, "latitude hemisphere", other, "not N or S")),
    };
    let lon_deg = match ew {
        "E" => lon_deg,
        "W" => -lon_deg,
        other => return Err(field_err(kind, "longitude hemisphere", other, "not E or W")),
    };
    Ok(Some(LatLon { lat_deg, lon_deg }))
}

/// Degrees and minutes (`ddmm.mmm`, with at most `max_degree_digits` degree digits) → degrees.
fn angle(
    kind: &'static str,
    field: &'static str,
    s: &str,
    max_degree_digits: usize,
    max_deg: f64,
) -> Result<f64, NmeaError> {
    let bad = |reason| field_err(kind, field, s, reason);
    if s.is_empty() {
        return Err(bad("missing"));
    }
    if !is_plain_decimal(s) {
        return Err(bad("not a number"));
    }
    let int_len = s.find('.').unwrap_or(s.len());
    // Two minute digits, then the degrees.
    if int_len < 3 || int_len > 2 + max_degree_digits {
        return Err(bad("not (d)ddmm.mmm"));
    }
    let degrees: f64 = s[..int_len - 2].parse().map_err(|_| bad("not a number"))?;
    let minutes: f64 = s[int_len - 2..].parse().map_err(|_| bad("not a number"))?;
    if minutes >= 60.0 {
        return Err(bad("minutes are 60 or more"));
    }
    let value = degrees + minutes / 60.0;
    if value > max_deg {
        return Err(bad(if max_deg < 100.0 {
            "more than 90°"
        } else {
            "more than 180°"
        }));
    }
    Ok(value)
}

#[cfg(test)]
mod tests;

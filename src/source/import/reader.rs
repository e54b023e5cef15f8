//! The line decoder: one line of text in, one sample in SI units and our body frame out — or
//! the reason the line cannot be used. No I/O and no state beyond what the lines themselves
//! establish (the delimiter, the header, the time origin), so that a file reader and a serial
//! port (an Arduino printing CSV lines over USB) feed it alike.
//!
//! A data line costs no allocation: the field boundaries go into a reused vector and only the
//! mapped fields are parsed. Text is built only for a line that is skipped.
//!
//! Strictness: time, gyro and accelerometer fields must be numbers; a line where one is empty,
//! text, NaN or infinite is skipped with the field named. The optional channels are lenient
//! about *absence* — an empty or NaN magnetometer, temperature or GPS field makes that channel
//! `None` on that line (loggers leave slower sensors' cells empty between their updates) — but
//! text in them still skips the line, since it means the columns are not what the mapping says.

use super::mapping::{ColumnMap, ColumnRef, Group, MappingError};
use super::skip::SkipKind;
use super::spec::ImportSpec;
use super::tokenize::{self, Delimiter};
use super::units::{AngleUnit, MagUnit, TempUnit, TimeUnit, Unit};
use nalgebra::{Rotation3, Vector3};
use std::ops::Range;

pub use crate::geodesy::Geodetic;

/// One sample's values, in SI units and rotated into our body frame (x right, y forward, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuValues {
    /// Specific force, m/s² (+9.81 on z for a level board at rest).
    pub accel_body_m_s2: Vector3<f64>,
    pub gyro_body_rad_s: Vector3<f64>,
    pub mag_body_ut: Option<Vector3<f64>>,
    pub temp_c: Option<f64>,
    pub position: Option<Geodetic>,
}

impl ImuValues {
    /// The sample these values make as record `seq` at sensor time `t_s`.
    pub fn sample(&self, seq: u64, t_s: f64) -> crate::sample::SiSample {
        crate::sample::SiSample {
            seq,
            t_s,
            accel_body_m_s2: self.accel_body_m_s2,
            gyro_body_rad_s: self.gyro_body_rad_s,
            mag_body_ut: self.mag_body_ut,
            temp_c: self.temp_c,
        }
    }
}

/// What one line is.
#[derive(Debug, Clone, PartialEq)]
pub enum LineOutcome {
    /// A data line. `device_t_s`: the time column's value in seconds (None with a fixed rate).
    ///
    /// For a time column of whole numbers (EuRoC's nanoseconds since 1970), the value is
    /// relative to the first data line's time, computed in integers so that no precision is
    /// lost; for a column of decimal numbers it is the value as it stands (relative to the
    /// integer origin, if the first line had an integer). The [`super::timeline::Timeline`]
    /// subtracts the first time either way.
    Sample {
        device_t_s: Option<f64>,
        values: ImuValues,
    },
    /// A header or comment line (or an empty one), ignored.
    Header,
    /// A line that cannot be used, of a `kind` (counted per kind); the `reason` names the
    /// field, e.g. "field 5 ('abc') is not a number", "3 fields, the mapping needs 7", "NaN in
    /// gyro y".
    Skip { kind: SkipKind, reason: String },
}

/// The names of the columns, from the header line (or the comment line just before the data).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The line it was read from (1-based).
    pub line: u64,
    pub names: Vec<String>,
}

/// A mapping with its columns found in one log: 0-based field indices and unit factors.
#[derive(Debug, Clone, Copy)]
struct Resolved {
    /// Field index and seconds per unit.
    time: Option<(usize, f64)>,
    gyro: [usize; 3],
    /// rad/s per unit (rad per unit for angle increments).
    gyro_scale: f64,
    accel: [usize; 3],
    /// m/s² per unit (m/s per unit for velocity increments).
    accel_scale: f64,
    /// The gyro and accelerometer columns hold increments over each sample's interval
    /// (`rad`, `deg`, `m/s`), divided by that interval to rates and specific forces.
    gyro_per_sample: bool,
    accel_per_sample: bool,
    /// Field indices, µT per unit.
    mag: Option<([usize; 3], f64)>,
    temp: Option<(usize, TempUnit)>,
    /// Latitude and longitude fields, altitude field, degrees per unit.
    gps: Option<([usize; 2], Option<usize>, f64)>,
    /// Fields a line needs for every required column.
    needed: usize,
}

const GYRO: [&str; 3] = ["gyro x", "gyro y", "gyro z"];
const ACCEL: [&str; 3] = ["accel x", "accel y", "accel z"];
const MAG: [&str; 3] = ["mag x", "mag y", "mag z"];
const GPS: [&str; 3] = ["gps lat", "gps lon", "gps alt"];

/// A mapping's group of columns, as an optional one the log lacks is reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnGroup {
    Time,
    Gyro,
    Accel,
    Mag,
    Temp,
    Gps,
}

impl ColumnGroup {
    /// Its columns' names in messages ("gyro y").
    fn roles(self) -> &'static [&'static str] {
        match self {
            ColumnGroup::Time => &["time"],
            ColumnGroup::Gyro => &GYRO,
            ColumnGroup::Accel => &ACCEL,
            ColumnGroup::Mag => &MAG,
            ColumnGroup::Temp => &["temp"],
            ColumnGroup::Gps => &GPS,
        }
    }

    /// The mapping's key for it ("mag").
    pub fn as_str(self) -> &'static str {
        match self {
            ColumnGroup::Time => "time",
            ColumnGroup::Gyro => "gyro",
            ColumnGroup::Accel => "accel",
            ColumnGroup::Mag => "mag",
            ColumnGroup::Temp => "temp",
            ColumnGroup::Gps => "gps",
        }
    }
}

impl std::fmt::Display for ColumnGroup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Field text longer than this is cut in messages.
const QUOTE_CHARS: usize = 24;

/// Turns lines of a log into samples; see the module documentation.
#[derive(Debug, Clone)]
pub struct LineDecoder {
    map: ColumnMap,
    delimiter: Delimiter,
    /// `;` separates fields, so `,` is the decimal mark (a European spreadsheet's CSV).
    decimal_comma: bool,
    lines: u64,
    /// A line other than an empty or comment line has been looked at.
    examined: bool,
    header: Option<Header>,
    /// The last comment line before the data, which may be a header (`#timestamp [ns],…`).
    comment_header: Option<(u64, String)>,
    resolved: Option<Resolved>,
    fatal: Option<MappingError>,
    /// The first data line's time when it was a whole number, in the time unit.
    time_origin: Option<i64>,
    /// The first data line with a time has been decoded: `time_origin` is final (`None` then
    /// means a decimal first time, and later whole numbers are read as they stand).
    time_origin_decided: bool,
    /// Optional column groups the log does not have.
    left_out: Vec<ColumnGroup>,
    spans: Vec<Range<usize>>,
    /// Time of the last line whose time was read, s, and the last plausible interval, s:
    /// for the intervals of increments.
    increment_previous_t_s: Option<f64>,
    increment_last_interval_s: Option<f64>,
}

impl LineDecoder {
    pub fn new(spec: &ImportSpec) -> Self {
        Self::with_map(&spec.map)
    }

    pub fn with_map(map: &ColumnMap) -> Self {
        LineDecoder {
            map: map.clone(),
            delimiter: map.delimiter,
            decimal_comma: map.delimiter == Delimiter::Semicolon,
            lines: 0,
            examined: false,
            header: None,
            comment_header: None,
            resolved: None,
            fatal: None,
            time_origin: None,
            time_origin_decided: false,
            left_out: Vec::new(),
            spans: Vec::with_capacity(16),
            increment_previous_t_s: None,
            increment_last_interval_s: None,
        }
    }

    /// The mapping this decoder reads with.
    pub fn map(&self) -> &ColumnMap {
        &self.map
    }

    /// Lines decoded so far (the number of the last line).
    pub fn lines(&self) -> u64 {
        self.lines
    }

    /// The header the columns were named by, once seen.
    pub fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }

    /// Why the mapping cannot be used with this log (a named column that is not in the header,
    /// a column beyond the header's, a unit neither given nor in the header). Once set, every
    /// data line is skipped with this reason: a file reader should stop, a serial source report.
    pub fn mapping_error(&self) -> Option<&MappingError> {
        self.fatal.as_ref()
    }

    /// The optional column groups (mag, temp, gps) this log turned out not to have.
    pub fn left_out(&self) -> &[ColumnGroup] {
        &self.left_out
    }

    /// The delimiter in use (detected from the first line that is not a comment).
    pub fn delimiter(&self) -> Delimiter {
        self.delimiter
    }

    /// The first data line's time, in the time column's unit, when it was a whole number:
    /// `device_t_s` is relative to it.
    pub fn time_origin(&self) -> Option<i64> {
        self.time_origin
    }

    /// Whether the columns have been found (at the first data line).
    pub fn is_resolved(&self) -> bool {
        self.resolved.is_some()
    }

    /// Whether data lines carry a magnetometer (known once resolved).
    pub fn has_mag(&self) -> bool {
        self.resolved.as_ref().is_some_and(|r| r.mag.is_some())
    }

    /// Whether data lines carry a temperature (known once resolved).
    pub fn has_temp(&self) -> bool {
        self.resolved.as_ref().is_some_and(|r| r.temp.is_some())
    }

    /// Whether data lines carry GPS positions (known once resolved).
    pub fn has_gps(&self) -> bool {
        self.resolved.as_ref().is_some_and(|r| r.gps.is_some())
    }

    /// Decode one line (with or without its line ending).
    pub fn decode(&mut self, line: &str) -> LineOutcome {
        self.lines += 1;
        let line = line.strip_prefix('\u{feff}').unwrap_or(line);
        let line = line.trim_end_matches(['\n', '\r']);
        if let Some(n) = self.map.skip_lines
            && self.lines <= n as u64
        {
            if self.lines == n as u64 {
                self.take_header(line);
            }
            return LineOutcome::Header;
        }
        let text = line.trim();
        if text.is_empty() {
            return LineOutcome::Header;
        }
        if let Some(rest) = self.comment_body(text) {
            if self.resolved.is_none() && self.header.is_none() {
                self.comment_header = Some((self.lines, rest.to_string()));
            }
            return LineOutcome::Header;
        }
        if self.delimiter == Delimiter::Auto {
            self.set_delimiter(tokenize::detect(text));
        }
        tokenize::split(text, self.delimiter, &mut self.spans);
        let first = !self.examined;
        self.examined = true;
        if first && self.map.skip_lines.is_none() && !self.all_numeric(text) {
            self.header = Some(Header {
                line: self.lines,
                names: self.field_names(text),
            });
            return LineOutcome::Header;
        }
        if self.resolved.is_none() && self.fatal.is_none() {
            match self.resolve() {
                Ok(r) => self.resolved = Some(r),
                Err(e) => self.fatal = Some(e),
            }
        }
        if let Some(e) = &self.fatal {
            let text = e.to_string();
            return self.skip(SkipKind::Mapping, text);
        }
        match self.decode_fields(text) {
            Ok(outcome) => outcome,
            Err((kind, reason)) => self.skip(kind, reason),
        }
    }

    fn skip(&mut self, kind: SkipKind, reason: String) -> LineOutcome {
        LineOutcome::Skip { kind, reason }
    }

    fn set_delimiter(&mut self, d: Delimiter) {
        self.delimiter = d;
        self.decimal_comma = d == Delimiter::Semicolon;
    }

    /// The text after a comment prefix, if the line is a comment.
    fn comment_body<'a>(&self, text: &'a str) -> Option<&'a str> {
        self.map
            .comment_prefixes
            .iter()
            .find_map(|p| text.strip_prefix(p.as_str()))
    }

    /// The header line of a `skip=N` mapping (line N), comment prefix or not.
    fn take_header(&mut self, line: &str) {
        let text = line.trim();
        let text = self.comment_body(text).unwrap_or(text).trim();
        if self.delimiter == Delimiter::Auto && !text.is_empty() {
            self.set_delimiter(tokenize::detect(text));
        }
        let mut spans = Vec::new();
        tokenize::split(text, self.delimiter, &mut spans);
        self.header = Some(Header {
            line: self.lines,
            names: spans.into_iter().map(|r| text[r].to_string()).collect(),
        });
    }

    fn field_names(&self, text: &str) -> Vec<String> {
        self.spans
            .iter()
            .map(|r| text[r.clone()].to_string())
            .collect()
    }

    fn all_numeric(&self, text: &str) -> bool {
        self.spans.iter().all(|r| {
            let f = &text[r.clone()];
            f.is_empty() || parse_number(f, self.decimal_comma).is_some()
        })
    }

    /// Find the mapping's columns, at the first data line (whose fields are in `spans`).
    fn resolve(&mut self) -> Result<Resolved, MappingError> {
        if self.header.is_none()
            && let Some((line, text)) = self.comment_header.take()
        {
            // A comment line with as many fields as the data is taken as the header; any
            // other comment (a date, a device name) is not.
            let mut spans = Vec::new();
            tokenize::split(text.trim(), self.delimiter, &mut spans);
            let text = text.trim();
            if spans.len() == self.spans.len() {
                self.header = Some(Header {
                    line,
                    names: spans.into_iter().map(|r| text[r].to_string()).collect(),
                });
            }
        }
        let map = self.map.clone();
        // Fields a line needs: every column of the groups that are not optional.
        let mut needed = 0;
        let mut need = |ix: &[usize], optional: bool| {
            if !optional {
                needed = ix.iter().fold(needed, |n, &i| n.max(i + 1));
            }
        };

        let mut time = None;
        if let Some(g) = &map.time
            && let Some(ix) = self.locate_group(g, ColumnGroup::Time)?
        {
            let unit: TimeUnit = self.unit_of(g, &ix, "time", None)?;
            need(&ix, g.optional);
            time = Some((fields::<1>(&ix, "time")?[0], unit.seconds()));
        }
        if time.is_none() && map.rate_hz.is_none() {
            return Err(MappingError(
                "the log has no time column and the mapping gives no rate (rate=HZ)".into(),
            ));
        }
        let Some(gyro) = self.locate_group(&map.gyro, ColumnGroup::Gyro)? else {
            return Err(MappingError("the log has no gyro columns".into()));
        };
        let gyro_unit = self.unit_of(&map.gyro, &gyro, "gyro", None)?;
        need(&gyro, map.gyro.optional);
        let Some(accel) = self.locate_group(&map.accel, ColumnGroup::Accel)? else {
            return Err(MappingError("the log has no accel columns".into()));
        };
        let accel_unit = self.unit_of(&map.accel, &accel, "accel", None)?;
        need(&accel, map.accel.optional);

        let mut mag = None;
        if let Some(g) = &map.mag
            && let Some(ix) = self.locate_group(g, ColumnGroup::Mag)?
        {
            let unit: MagUnit = self.unit_of(g, &ix, "mag", None)?;
            need(&ix, g.optional);
            mag = Some((fields::<3>(&ix, "mag")?, unit.micro_tesla()));
        }
        let mut temp = None;
        if let Some(g) = &map.temp
            && let Some(ix) = self.locate_group(g, ColumnGroup::Temp)?
        {
            let unit = self.unit_of(g, &ix, "temp", Some(TempUnit::Celsius))?;
            need(&ix, g.optional);
            temp = Some((fields::<1>(&ix, "temp")?[0], unit));
        }
        let mut gps = None;
        if let Some(g) = &map.gps
            && let Some(ix) = self.locate_group(g, ColumnGroup::Gps)?
        {
            let lat_lon = fields::<2>(ix.get(..2).unwrap_or(&ix), "gps")?;
            if ix.len() > 3 {
                return Err(MappingError("gps takes 2 or 3 columns".into()));
            }
            // The unit is the latitude's and longitude's; altitude is metres.
            let unit = self.unit_of(g, &lat_lon, "gps", Some(AngleUnit::Deg))?;
            need(&ix, g.optional);
            gps = Some((lat_lon, ix.get(2).copied(), unit.degrees()));
        }
        Ok(Resolved {
            time,
            gyro: fields::<3>(&gyro, "gyro")?,
            gyro_scale: gyro_unit.rad_s(),
            accel: fields::<3>(&accel, "accel")?,
            accel_scale: accel_unit.m_s2(),
            gyro_per_sample: gyro_unit.per_sample(),
            accel_per_sample: accel_unit.per_sample(),
            mag,
            temp,
            gps,
            needed,
        })
    }

    /// The 0-based fields of a group's columns; `None` for an optional group the log lacks.
    fn locate_group<U>(
        &mut self,
        g: &Group<U>,
        group: ColumnGroup,
    ) -> Result<Option<Vec<usize>>, MappingError> {
        let (cols, optional) = (&g.columns, g.optional);
        let width = self.spans.len();
        let mut out = Vec::with_capacity(cols.len());
        for (c, role) in cols.iter().zip(group.roles()) {
            match self.locate(c, role, optional, width) {
                Ok(i) => out.push(i),
                Err(_) if optional => {
                    self.left_out.push(group);
                    return Ok(None);
                }
                Err(e) => return Err(e),
            }
        }
        Ok(Some(out))
    }

    /// The 0-based field of a column reference.
    fn locate(
        &self,
        c: &ColumnRef,
        role: &str,
        optional: bool,
        width: usize,
    ) -> Result<usize, MappingError> {
        match (c, &self.header) {
            (ColumnRef::Index(i), Some(h)) if *i > h.names.len() => Err(MappingError(format!(
                "{role} is column {i}, but the header (line {}) has {} fields",
                h.line,
                h.names.len()
            ))),
            // Without a header, a required column beyond a line shows as that line's skip; an
            // optional one is absent when the first data line does not reach it.
            (ColumnRef::Index(i), None) if optional && *i > width => Err(MappingError(format!(
                "{role} is column {i}, but the first data line has {width} fields"
            ))),
            (ColumnRef::Index(i), _) => i.checked_sub(1).ok_or_else(|| {
                MappingError(format!(
                    "{role} is column 0, but columns are counted from 1"
                ))
            }),
            (ColumnRef::Name(n), None) => Err(MappingError(format!(
                "{role} is the column named '{n}', but the log has no header line before its data \
                 (line {}); give the columns by number instead (e.g. gyro=2..4)",
                self.lines
            ))),
            (ColumnRef::Name(n), Some(h)) => h.names.iter().position(|h| h == n).ok_or_else(|| {
                let listed: Vec<String> =
                    h.names.iter().take(12).map(|n| format!("'{n}'")).collect();
                let more = if h.names.len() > 12 { ", …" } else { "" };
                MappingError(format!(
                    "column '{n}' ({role}) is not in the header (line {}: {}{more})",
                    h.line,
                    listed.join(", ")
                ))
            }),
        }
    }

    /// A group's unit: the mapping's, else the one its header names, else `default`.
    fn unit_of<U: Unit>(
        &self,
        g: &Group<U>,
        fields: &[usize],
        quantity: &str,
        default: Option<U>,
    ) -> Result<U, MappingError> {
        if let Some(u) = g.unit {
            return Ok(u);
        }
        let hints: Vec<(usize, U)> = match &self.header {
            Some(h) => fields
                .iter()
                .filter_map(|&i| {
                    h.names
                        .get(i)
                        .and_then(|n| U::from_header(n))
                        .map(|u| (i, u))
                })
                .collect(),
            None => Vec::new(),
        };
        match hints.split_first() {
            Some((&(_, u), rest)) => {
                if let Some(&(i, other)) = rest.iter().find(|(_, o)| *o != u) {
                    return Err(MappingError(format!(
                        "{quantity}: the header names different units ({} and, for column {}, {}); \
                         give one ({quantity}=…:{})",
                        u.name(),
                        i + 1,
                        other.name(),
                        u.name()
                    )));
                }
                Ok(u)
            }
            None => default.ok_or_else(|| {
                MappingError(format!(
                    "{quantity}: no unit given and the header names none; add one to the mapping \
                     ({quantity}=…:UNIT with UNIT {})",
                    U::expected()
                ))
            }),
        }
    }

    fn decode_fields(&mut self, text: &str) -> Result<LineOutcome, (SkipKind, String)> {
        // Resolution succeeded before this is called.
        let Some(r) = self.resolved else {
            return Err((SkipKind::Mapping, "the mapping is not resolved".into()));
        };
        let n = self.spans.len();
        if n < r.needed {
            return Err((
                SkipKind::TooFewFields,
                format!("{n} fields, the mapping needs {}", r.needed),
            ));
        }

        let mut origin = None;
        let device_t_s = match r.time {
            Some((i, seconds)) => {
                let f = self.spans.get(i).map_or("", |s| &text[s.clone()]);
                let (t, whole) = self.time_value(f, i, seconds)?;
                origin = whole;
                Some(t)
            }
            None => None,
        };
        let (mut gyro_scale, mut accel_scale) = (r.gyro_scale, r.accel_scale);
        if r.gyro_per_sample || r.accel_per_sample {
            let interval_s = self.increment_interval_s(device_t_s)?;
            if r.gyro_per_sample {
                gyro_scale /= interval_s;
            }
            if r.accel_per_sample {
                accel_scale /= interval_s;
            }
        }
        let field = |i: usize| self.spans.get(i).map_or("", |s| &text[s.clone()]);
        let number = |i: usize, role: &str| strict(field(i), i, role, self.decimal_comma);
        let vector = |ix: &[usize; 3], roles: &[&str; 3], scale: f64| {
            Ok::<_, (SkipKind, String)>(Vector3::new(
                number(ix[0], roles[0])? * scale,
                number(ix[1], roles[1])? * scale,
                number(ix[2], roles[2])? * scale,
            ))
        };
        let rot: &Rotation3<f64> = &self.map.ours_from_log;
        let gyro_body_rad_s = rot * vector(&r.gyro, &GYRO, gyro_scale)?;
        let accel_body_m_s2 = rot * vector(&r.accel, &ACCEL, accel_scale)?;
        // A corrupted number can still parse (1e12 g): beyond any IMU's range it is one.
        for (v, limit, quantity, unit) in [
            (&accel_body_m_s2, MAX_ACCEL_M_S2, "acceleration", "m/s²"),
            (&gyro_body_rad_s, MAX_RATE_RAD_S, "rotation rate", "rad/s"),
        ] {
            if v.amax() > limit {
                return Err((
                    SkipKind::BeyondRange,
                    format!(
                        "{quantity} {:.3e} {unit} is beyond any IMU's range (±{limit:.0} {unit})",
                        v.amax()
                    ),
                ));
            }
        }
        let mag_body_ut = match &r.mag {
            Some((ix, scale)) => {
                let x = lenient(field(ix[0]), ix[0], MAG[0], self.decimal_comma)?;
                let y = lenient(field(ix[1]), ix[1], MAG[1], self.decimal_comma)?;
                let z = lenient(field(ix[2]), ix[2], MAG[2], self.decimal_comma)?;
                match (x, y, z) {
                    (Some(x), Some(y), Some(z)) => Some(rot * (Vector3::new(x, y, z) * *scale)),
                    _ => None,
                }
            }
            None => None,
        };
        let temp_c = match &r.temp {
            Some((i, unit)) => {
                lenient(field(*i), *i, "temp", self.decimal_comma)?.map(|t| unit.to_celsius(t))
            }
            None => None,
        };
        let position = match &r.gps {
            Some(([lat_i, lon_i], alt_i, degrees)) => {
                let lat = lenient(field(*lat_i), *lat_i, GPS[0], self.decimal_comma)?;
                let lon = lenient(field(*lon_i), *lon_i, GPS[1], self.decimal_comma)?;
                let alt = match alt_i {
                    Some(i) => lenient(field(*i), *i, GPS[2], self.decimal_comma)?,
                    None => Some(0.0),
                };
                match (lat, lon, alt) {
                    (Some(lat), Some(lon), Some(alt)) => Some(Geodetic {
                        lat_deg: lat * degrees,
                        lon_deg: lon * degrees,
                        alt_m: alt,
                    }),
                    _ => None,
                }
            }
            None => None,
        };
        if !self.time_origin_decided && device_t_s.is_some() {
            self.time_origin_decided = true;
            self.time_origin = origin;
        }
        Ok(LineOutcome::Sample {
            device_t_s,
            values: ImuValues {
                accel_body_m_s2,
                gyro_body_rad_s,
                mag_body_ut,
                temp_c,
                position,
            },
        })
    }

    /// The interval that ends at this sample, s, for columns of increments: since the last
    /// line whose time was read (a line skipped for a bad value still ends its interval, so
    /// only its own increment is lost). Where that is no plausible interval — time repeated or
    /// going back, or more than ten of the last intervals ahead (a gap, or a corrupted time
    /// that the timeline will refuse) — the last good interval stands in, so one bad time
    /// costs one sample's scale, not every sample after it. Without any earlier time (or
    /// without a time column) one period of the mapping's `rate=`; the first sample of a log
    /// with neither has no interval and is skipped (counted as such).
    fn increment_interval_s(&mut self, device_t_s: Option<f64>) -> Result<f64, (SkipKind, String)> {
        let fallback = self
            .increment_last_interval_s
            .or(self.map.rate_hz.map(|hz| 1.0 / hz));
        let no_interval = || {
            (
                SkipKind::NoInterval,
                "the first sample of increments (rad, deg, m/s) has no interval before it; \
                 rate=HZ gives one"
                    .to_string(),
            )
        };
        let Some(t) = device_t_s else {
            return fallback.ok_or_else(no_interval);
        };
        let previous = self.increment_previous_t_s.replace(t);
        let dt = previous.map(|p| t - p);
        match (dt, fallback) {
            (Some(dt), last) if dt > 0.0 && last.is_none_or(|l| dt <= 10.0 * l) => {
                self.increment_last_interval_s = Some(dt);
                Ok(dt)
            }
            (_, Some(last)) => Ok(last),
            (_, None) => Err(no_interval()),
        }
    }

    /// Seconds of a time field, and the field's whole value if it is an integer (the origin
    /// candidate). Integers are subtracted as integers: 1403636579763555584 ns − the first
    /// stamp is exact, where an f64 of the stamp alone would be off by up to 128 ns.
    fn time_value(
        &self,
        f: &str,
        i: usize,
        seconds: f64,
    ) -> Result<(f64, Option<i64>), (SkipKind, String)> {
        if let Some(whole) = parse_integer(f) {
            // A whole number after a decimal first time (0.5, 1, 1.5 …) is a plain value.
            let origin = match self.time_origin {
                Some(o) => o,
                None if self.time_origin_decided => 0,
                None => whole,
            };
            let rel = (i128::from(whole) - i128::from(origin)) as f64 * seconds;
            return Ok((rel, Some(whole)));
        }
        let v = strict(f, i, "time", self.decimal_comma)?;
        let rel = match self.time_origin {
            Some(o) => (v - o as f64) * seconds,
            None => v * seconds,
        };
        if !rel.is_finite() {
            return Err((
                SkipKind::NotFinite,
                format!("time out of range (field {})", i + 1),
            ));
        }
        Ok((rel, None))
    }
}

/// Readings beyond these are no IMU's: ±1000 g (shock accelerometers reach a few hundred g,
/// navigation parts 16 g) and ±200 rad/s (11 500 °/s; MEMS gyros end at 4000 °/s). Chosen
/// wide, so that only corrupted numbers meet them.
pub const MAX_ACCEL_M_S2: f64 = 1000.0 * crate::consts::STANDARD_GRAVITY_M_S2;
pub const MAX_RATE_RAD_S: f64 = 200.0;

/// A group's fields as an array of the size its quantity has (a `ColumnMap` built by hand
/// may have the wrong number; the parser never makes one).
fn fields<const N: usize>(ix: &[usize], quantity: &str) -> Result<[usize; N], MappingError> {
    ix.try_into().map_err(|_| {
        MappingError(format!(
            "{quantity} takes {N} column(s), the mapping has {}",
            ix.len()
        ))
    })
}

/// An integer field that fits an i64 (larger ones are read as decimals).
fn parse_integer(f: &str) -> Option<i64> {
    let digits = f.strip_prefix(['-', '+']).unwrap_or(f);
    if digits.is_empty() || digits.len() > 19 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    f.parse().ok()
}

/// A number, with `,` accepted as the decimal mark where `;` separates fields.
pub fn parse_number(f: &str, decimal_comma: bool) -> Option<f64> {
    if let Ok(v) = f.parse::<f64>() {
        return Some(v);
    }
    if decimal_comma && f.len() <= 64 && f.contains(',') {
        let mut buf = [0u8; 64];
        let bytes = &mut buf[..f.len()];
        bytes.copy_from_slice(f.as_bytes());
        for b in bytes.iter_mut() {
            if *b == b',' {
                *b = b'.';
            }
        }
        return std::str::from_utf8(bytes).ok()?.parse().ok();
    }
    None
}

fn quote(f: &str) -> String {
    crate::source::common::shorten(f, QUOTE_CHARS)
}

/// A required finite number.
fn strict(f: &str, i: usize, role: &str, decimal_comma: bool) -> Result<f64, (SkipKind, String)> {
    if f.is_empty() {
        return Err((
            SkipKind::EmptyField,
            format!("field {} ({role}) is empty", i + 1),
        ));
    }
    match parse_number(f, decimal_comma) {
        Some(v) if v.is_finite() => Ok(v),
        Some(v) if v.is_nan() => Err((
            SkipKind::NotFinite,
            format!("NaN in {role} (field {})", i + 1),
        )),
        Some(_) => Err((
            SkipKind::NotFinite,
            format!("infinite value in {role} (field {})", i + 1),
        )),
        None => Err((
            SkipKind::NotANumber,
            format!("field {} ('{}') is not a number ({role})", i + 1, quote(f)),
        )),
    }
}

/// An optional channel's number: `None` when empty, missing or NaN/infinite; text is an error.
fn lenient(
    f: &str,
    i: usize,
    role: &str,
    decimal_comma: bool,
) -> Result<Option<f64>, (SkipKind, String)> {
    if f.is_empty() {
        return Ok(None);
    }
    match parse_number(f, decimal_comma) {
        Some(v) if v.is_finite() => Ok(Some(v)),
        Some(_) => Ok(None),
        None => Err((
            SkipKind::NotANumber,
            format!("field {} ('{}') is not a number ({role})", i + 1, quote(f)),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::import::units::STANDARD_GRAVITY_M_S2;

    fn decoder(mapping: &str) -> LineDecoder {
        LineDecoder::with_map(&ColumnMap::parse(mapping).unwrap())
    }

    fn sample(outcome: LineOutcome) -> (Option<f64>, ImuValues) {
        match outcome {
            LineOutcome::Sample { device_t_s, values } => (device_t_s, values),
            other => panic!("not a sample: {other:?}"),
        }
    }

    fn skip(outcome: LineOutcome) -> String {
        skip_of_kind(outcome).1
    }

    fn skip_of_kind(outcome: LineOutcome) -> (SkipKind, String) {
        match outcome {
            LineOutcome::Skip { kind, reason } => (kind, reason),
            other => panic!("not a skip: {other:?}"),
        }
    }

    const MAP7: &str = "time=1:s,gyro=2..4:deg/s,accel=5..7:g";

    #[test]
    fn units_and_frame_are_applied() {
        let mut d =
            decoder("time=1:ms,gyro=2..4:deg/s,accel=5..7:g,mag=8..10:gauss,temp=11:K,frame=frd");
        let (t, v) = sample(d.decode("1500,90,0,-180,0,0,-1,0.5,0,0,300.15"));
        assert_eq!(t, Some(0.0), "an integer time is relative to the first");
        let (t, _) = sample(d.decode("1510,0,0,0,0,0,-1,0,0,0,300"));
        assert!((t.unwrap() - 0.010).abs() < 1e-15);
        // FRD → ours: (y, x, −z).
        let deg = std::f64::consts::PI / 180.0;
        assert!((v.gyro_body_rad_s - Vector3::new(0.0, 90.0 * deg, 180.0 * deg)).norm() < 1e-12);
        assert!((v.accel_body_m_s2 - Vector3::new(0.0, 0.0, STANDARD_GRAVITY_M_S2)).norm() < 1e-12);
        assert_eq!(v.mag_body_ut, Some(Vector3::new(0.0, 50.0, 0.0)));
        assert!((v.temp_c.unwrap() - 27.0).abs() < 1e-9);
        assert_eq!(v.position, None);
    }

    /// Angle and velocity increments (KF-GINS's IMU files: time, Δθ in rad, Δv in m/s, FRD)
    /// become rates and specific forces over each sample's interval.
    #[test]
    fn increments_are_divided_by_their_interval() {
        let map = "time=1:s,gyro=2..4:rad,accel=5..7:m/s,frame=frd,skip=0";
        let mut d = decoder(map);
        let (kind, why) = skip_of_kind(d.decode("456300.000,0,0,0,0,0,-0.049033"));
        assert_eq!(
            kind,
            SkipKind::NoInterval,
            "the first has no interval: {why}"
        );
        assert!(why.contains("rate=HZ"), "{why}");
        // 5 ms later: 0.001 rad about the log's x (forward) is 0.2 rad/s about our y; −g·5 ms
        // on the log's z (down) is +g on our z (up).
        let (_, v) = sample(d.decode("456300.005,0.001,0,0,0,0,-0.049033"));
        assert!((v.gyro_body_rad_s - Vector3::new(0.0, 0.2, 0.0)).norm() < 1e-6);
        assert!((v.accel_body_m_s2 - Vector3::new(0.0, 0.0, 9.8066)).norm() < 1e-6);
        // A corrupted time far ahead costs its own line's interval (the last good one stands
        // in), not those after it.
        let (_, v) = sample(d.decode("999999.0,0.001,0,0,0,0,0"));
        assert!((v.gyro_body_rad_s.y - 0.2).abs() < 1e-6);
        let (_, v) = sample(d.decode("456300.010,0.002,0,0,0,0,0"));
        assert!((v.gyro_body_rad_s.y - 0.4).abs() < 1e-6);
        let (_, v) = sample(d.decode("456300.015,0.001,0,0,0,0,0"));
        assert!((v.gyro_body_rad_s.y - 0.2).abs() < 1e-6);
        // With the rate given, the first sample has its period; degrees are increments too.
        let mut d = decoder("rate=100,gyro=1..3:deg,accel=4..6:m/s2,skip=0");
        let (_, v) = sample(d.decode("0.5,0,0,0,0,9.8"));
        assert!((v.gyro_body_rad_s.x - 50f64.to_radians()).abs() < 1e-12);
        assert_eq!(v.accel_body_m_s2.z, 9.8, "m/s2 stays a specific force");
    }

    #[test]
    fn header_names_with_a_bom_and_crlf() {
        let mut d =
            decoder("time=Time (s):s,gyro=[gx,gy,gz]:rad/s,accel=[ax,ay,az]:m/s2,temp?=board temp");
        assert_eq!(
            d.decode("\u{feff}Time (s),ax,ay,az,gx,gy,gz\r\n"),
            LineOutcome::Header
        );
        assert_eq!(d.header().unwrap().names[0], "Time (s)");
        let (t, v) = sample(d.decode("0.25,1,2,3,4,5,6\r\n"));
        assert_eq!(t, Some(0.25), "a decimal time is kept as it is");
        assert_eq!(v.accel_body_m_s2, Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(v.gyro_body_rad_s, Vector3::new(4.0, 5.0, 6.0));
        assert_eq!(v.temp_c, None);
        assert_eq!(d.left_out(), [ColumnGroup::Temp]);
    }

    #[test]
    fn bad_lines_name_the_field() {
        let mut d = decoder(MAP7);
        assert_eq!(
            skip_of_kind(d.decode("1,2,3")),
            (
                SkipKind::TooFewFields,
                "3 fields, the mapping needs 7".to_string()
            )
        );
        assert_eq!(
            skip_of_kind(d.decode("1,2,3,4,abc,6,7")),
            (
                SkipKind::NotANumber,
                "field 5 ('abc') is not a number (accel x)".to_string()
            )
        );
        assert_eq!(
            skip_of_kind(d.decode("1,2,NaN,4,5,6,7")),
            (SkipKind::NotFinite, "NaN in gyro y (field 3)".to_string())
        );
        // 1e12 g; 50 000 °/s (MAP7 reads g and °/s).
        let (kind, beyond) = skip_of_kind(d.decode("1,2,3,4,5,6,1e12"));
        assert!(
            beyond.starts_with("acceleration 9.807e12 m/s² is beyond any IMU's range"),
            "{beyond}"
        );
        assert_eq!(kind, SkipKind::BeyondRange);
        let beyond = skip(d.decode("1,2,3,50000,5,6,7"));
        assert!(
            beyond.starts_with("rotation rate 8.727e2 rad/s is beyond"),
            "{beyond}"
        );
        // A fast but real motion stays: 2000 °/s, 16 g.
        assert!(matches!(
            d.decode("1,2000,3,4,5,6,16"),
            LineOutcome::Sample { .. }
        ));
        assert_eq!(
            skip(d.decode("1,2,3,4,5,6,-inf")),
            "infinite value in accel z (field 7)"
        );
        assert_eq!(
            skip_of_kind(d.decode("1,2,,4,5,6,7")),
            (
                SkipKind::EmptyField,
                "field 3 (gyro y) is empty".to_string()
            )
        );
        assert_eq!(skip(d.decode("nan,2,3,4,5,6,7")), "NaN in time (field 1)");
        let long = format!("1,2,3,4,{},6,7", "x".repeat(100));
        assert!(skip(d.decode(&long)).contains("xxxxxxxx…"));
        sample(d.decode("1,2,3,4,5,6,7"));
    }

    #[test]
    fn empty_comment_and_trailing_delimiter_lines() {
        let mut d = decoder(MAP7);
        assert_eq!(d.decode(""), LineOutcome::Header);
        assert_eq!(d.decode("   \r"), LineOutcome::Header);
        assert_eq!(d.decode("# recorded by me"), LineOutcome::Header);
        assert_eq!(d.decode("% matlab style"), LineOutcome::Header);
        let (_, v) = sample(d.decode("1,2,3,4,5,6,7,"));
        assert_eq!(v.accel_body_m_s2.z, 7.0 * STANDARD_GRAVITY_M_S2);
        assert_eq!(d.lines(), 5);
        // The comments before the data were not a header (their field counts differ).
        assert!(d.header().is_none());
    }

    #[test]
    fn first_line_with_text_is_the_header_unless_skip_says_otherwise() {
        let mut d = decoder(MAP7);
        assert_eq!(d.decode("t,gx,gy,gz,ax,ay,az"), LineOutcome::Header);
        // Only the first line can be a header; later text is an error.
        assert!(skip(d.decode("t,gx,gy,gz,ax,ay,az")).contains("not a number"));

        let mut d = decoder(&format!("{MAP7},skip=0"));
        assert!(skip(d.decode("t,gx,gy,gz,ax,ay,az")).contains("not a number"));

        let mut d = decoder("time=t:s,gyro=[gx,gy,gz]:deg/s,accel=[ax,ay,az]:g,skip=3");
        assert_eq!(d.decode("My Logger v1"), LineOutcome::Header);
        assert_eq!(d.decode("1,2,3"), LineOutcome::Header);
        assert_eq!(d.decode("# t,gx,gy,gz,ax,ay,az"), LineOutcome::Header);
        let (t, _) = sample(d.decode("0.5,1,2,3,4,5,6"));
        assert_eq!(t, Some(0.5));
        assert_eq!(d.header().unwrap().line, 3);
    }

    #[test]
    fn euroc_nanoseconds_keep_their_precision() {
        let mut d = decoder("time=1:ns,gyro=2..4:rad/s,accel=5..7:m/s2");
        assert_eq!(
            d.decode("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"),
            LineOutcome::Header
        );
        let (t0, _) = sample(d.decode("1403636579758555392,0,0,0,9,0,0"));
        let (t1, _) = sample(d.decode("1403636579763555584,0,0,0,9,0,0"));
        assert_eq!(t0, Some(0.0));
        assert_eq!(t1, Some(5_000_192.0 * 1e-9));
        // As f64 seconds the stamps could not even tell these apart (ulp ≈ 238 ns).
        let (t2, _) = sample(d.decode("1403636579763555585,0,0,0,9,0,0"));
        assert!(t2.unwrap() > t1.unwrap());
        assert_eq!(d.time_origin(), Some(1_403_636_579_758_555_392));
        // The commented header was taken as the header (same field count as the data).
        assert_eq!(d.header().unwrap().names[0], "timestamp [ns]");
    }

    #[test]
    fn whole_seconds_after_a_decimal_first_time_are_read_as_they_stand() {
        // 0.0, 0.5, 1, 1.5: the whole numbers are plain seconds, not a new origin.
        let mut d = decoder("time=1:s,gyro=2..4:rad/s,accel=5..7:m/s2");
        let times: Vec<f64> = ["0.0", "0.5", "1", "1.5", "2", "65", "65.01"]
            .iter()
            .map(|t| sample(d.decode(&format!("{t},0,0,0,0,0,9.8"))).0.unwrap())
            .collect();
        assert_eq!(times, [0.0, 0.5, 1.0, 1.5, 2.0, 65.0, 65.01]);
        assert_eq!(d.time_origin(), None);
        // A whole first time stays the origin for decimals after it.
        let mut d = decoder("time=1:s,gyro=2..4:rad/s,accel=5..7:m/s2");
        let (t0, _) = sample(d.decode("100,0,0,0,0,0,9.8"));
        let (t1, _) = sample(d.decode("100.25,0,0,0,0,0,9.8"));
        assert_eq!((t0, t1), (Some(0.0), Some(0.25)));
    }

    #[test]
    fn units_from_the_header() {
        let mut d = decoder("time=1,gyro=2..4,accel=5..7");
        d.decode("time (sec),gyro_x (deg/s),gyro_y (deg/s),gyro_z (deg/s),a_x [m s^-2],a_y [m s^-2],a_z [m s^-2]");
        let (_, v) = sample(d.decode("0,180,0,0,1,2,3"));
        assert!((v.gyro_body_rad_s.x - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(v.accel_body_m_s2, Vector3::new(1.0, 2.0, 3.0));

        let mut d = decoder("time=1,gyro=2..4,accel=5..7");
        d.decode("t,gx,gy,gz,ax,ay,az");
        let (kind, e) = skip_of_kind(d.decode("0,1,2,3,4,5,6"));
        assert!(
            e.contains("time: no unit given") && e.contains("s, ms, us or ns"),
            "{e}"
        );
        assert!(d.mapping_error().is_some());
        assert_eq!(kind, SkipKind::Mapping);

        let mut d = decoder("time=1:s,gyro=2..4,accel=5..7:g");
        d.decode("t,gx (deg/s),gy (rad/s),gz (deg/s),ax,ay,az");
        let e = skip(d.decode("0,1,2,3,4,5,6"));
        assert!(e.contains("different units"), "{e}");
    }

    #[test]
    fn mapping_that_does_not_fit_the_header() {
        let mut d = decoder("time=Time (s):s,gyro=[Gyro X,Gyro Y,Gyro Z]:deg/s,accel=5..7:g");
        d.decode("Time (s),Gyro X,Gyro Y,Gyroscope Z,ax,ay,az");
        let e = skip(d.decode("0,1,2,3,4,5,6"));
        assert!(
            e.starts_with(
                "column 'Gyro Z' (gyro z) is not in the header (line 1: 'Time (s)', 'Gyro X'"
            ),
            "{e}"
        );
        let mut d = decoder("time=1:s,gyro=2..4:deg/s,accel=5..7:g,temp=9");
        d.decode("t,gx,gy,gz,ax,ay,az");
        let e = skip(d.decode("0,1,2,3,4,5,6"));
        assert_eq!(e, "temp is column 9, but the header (line 1) has 7 fields");
        let mut d = decoder("time=t:s,gyro=2..4:deg/s,accel=5..7:g");
        let e = skip(d.decode("0,1,2,3,4,5,6"));
        assert!(e.contains("no header line"), "{e}");
    }

    #[test]
    fn whitespace_fixed_rate_and_decimal_comma() {
        let mut d = decoder("rate=100,accel=1..3:mg,gyro=4..6:mdeg/s");
        let (t, v) = sample(d.decode("   0  0\t1000   1000 0 0  "));
        assert_eq!(t, None);
        assert!((v.accel_body_m_s2.z - STANDARD_GRAVITY_M_S2).abs() < 1e-12);
        assert!((v.gyro_body_rad_s.x - 1f64.to_radians()).abs() < 1e-15);
        assert_eq!(d.delimiter(), Delimiter::Whitespace);

        let mut d = decoder(MAP7);
        let (t, v) = sample(d.decode("0,5;1;2;3;0;0;1"));
        assert_eq!(t, Some(0.5));
        assert_eq!(v.accel_body_m_s2.z, STANDARD_GRAVITY_M_S2);
    }

    #[test]
    fn optional_channels_are_lenient_about_absence_only() {
        let mut d = decoder(&format!("{MAP7},mag=8..10:uT,temp=11,gps=12..14"));
        let (_, v) = sample(d.decode("0,0,0,0,0,0,1,,,,,,,"));
        assert_eq!(d.delimiter(), Delimiter::Comma);
        assert_eq!((v.mag_body_ut, v.temp_c, v.position), (None, None, None));
        let (_, v) = sample(d.decode("0.1,0,0,0,0,0,1,1,2,3,20,47.5,8.5,400"));
        assert_eq!(v.mag_body_ut, Some(Vector3::new(1.0, 2.0, 3.0)));
        assert_eq!(
            v.position,
            Some(Geodetic {
                lat_deg: 47.5,
                lon_deg: 8.5,
                alt_m: 400.0
            })
        );
        let (_, v) = sample(d.decode("0.2,0,0,0,0,0,1,1,nan,3,20,47.5,8.5,400"));
        assert_eq!(v.mag_body_ut, None);
        assert!(skip(d.decode("0.3,0,0,0,0,0,1,1,2,3,hot,47.5,8.5,400")).contains("(temp)"));
        // A required optional-channel column beyond the line is a short line.
        assert_eq!(
            skip(d.decode("0.4,0,0,0,0,0,1")),
            "7 fields, the mapping needs 14"
        );
    }

    #[test]
    fn a_hand_built_map_with_too_few_columns_is_an_error_not_a_panic() {
        let mut map = ColumnMap::parse(MAP7).unwrap();
        map.gyro.columns.pop();
        let mut d = LineDecoder::with_map(&map);
        assert!(
            skip(d.decode("1,2,3,4,5,6,7")).contains("gyro takes 3 column(s), the mapping has 2")
        );
    }

    #[test]
    fn optional_index_columns_without_a_header() {
        let mut d = decoder(&format!("{MAP7},mag?=8..10:uT"));
        let (_, v) = sample(d.decode("0,0,0,0,0,0,1"));
        assert_eq!(v.mag_body_ut, None);
        assert!(!d.has_mag());
        assert_eq!(d.left_out(), [ColumnGroup::Mag]);
        let mut d = decoder(&format!("{MAP7},mag?=8..10:uT"));
        let (_, v) = sample(d.decode("0,0,0,0,0,0,1,4,5,6"));
        assert_eq!(v.mag_body_ut, Some(Vector3::new(4.0, 5.0, 6.0)));
    }
}

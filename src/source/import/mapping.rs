//! The column mapping: which column of a log holds what, in which unit, in which axis frame,
//! and how the file is laid out — written as one command-line string.
//!
//! # Syntax
//!
//! A comma-separated list of `key=value` pairs (blanks around keys and values are ignored):
//!
//! | key | value | meaning |
//! |---|---|---|
//! | `time` | `COL:UNIT` | time column; UNIT `s`, `ms`, `us`, `ns` |
//! | `rate` | `HZ` | fixed sample rate (no time column), or the nominal rate beside one |
//! | `gyro` | `COLS:UNIT` | angular rate x, y, z; `deg/s`, `rad/s`, `mdeg/s` |
//! | `accel` | `COLS:UNIT` | specific force x, y, z; `g` (9.806 65 m/s²), `m/s2`, `mg` |
//! | `mag` | `COLS:UNIT` | magnetic field x, y, z; `uT`, `gauss` (100 µT), `mgauss`, `nT` |
//! | `temp` | `COL:UNIT` | temperature; `C` (default), `K`, `F` |
//! | `gps` | `COLS:UNIT` | latitude, longitude[, altitude m]; `deg` (default) or `rad` |
//! | `gps_acc` | `M` | accuracy (1 σ, m) to report with the GPS positions (default 5) |
//! | `frame` | `NAME` or `[x=-y,y=x,z=z]` | the log's axes in ours (see [`super::frame`]); default `rfu` |
//! | `skip` | `N` | the first N lines are not data, line N names the columns; `skip=0`: no header |
//! | `comment` | `PREFIX`, `[P1,P2]` or `none` | comment lines start so (default `#` and `%`) |
//! | `delim` | `auto`, `comma`, `semicolon`, `tab`, `space` | field separator (default auto) |
//!
//! Columns (`COL`) are counted **from 1**, as `cut -f` and spreadsheets do, or named by their
//! exact header text: `3`, `Gyroscope X (deg/s)`, or in quotes (`"…"` or `'…'`) when the name
//! holds `, : = [ ] "` or is all digits. Three columns (`COLS`) are a range `2..4` or a list
//! `[Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s)]` (names and numbers mixed as
//! needed). `:UNIT` may be left out when the header names the unit at the end of each column's
//! name, in parentheses or brackets (`Gyroscope X (deg/s)`, `a_RS_S_x [m s^-2]`); otherwise a
//! missing unit is an error for time, gyro, accel and mag.
//!
//! A `?` after a key (`mag?=8..10:uT`) makes the columns optional: used when the header has
//! them (or, without a header, when the first data line is long enough), left out otherwise.
//! `time` or `rate`, `gyro` and `accel` are required.
//!
//! Without `skip`, the first line that is neither empty nor a comment is taken as the header
//! if any of its fields is not a number; failing that, the last comment line before the data
//! is, if it has as many fields as the data (EuRoC's `#timestamp [ns],…`). Lines of `;`-separated
//! files may use `,` as the decimal mark.
//!
//! Examples:
//! - `time=1:s,gyro=2..4:deg/s,accel=5..7:g,mag=8..10:uT,temp=11,frame=frd,skip=1`
//! - `time=Time (s):s,gyro=[Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s)],accel=[Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)],frame=flu`
//! - `rate=200,accel=1..3:mg,gyro=4..6:mdeg/s,frame=[x=-y,y=x,z=z],delim=space`

use super::frame::{self, frame_name, parse_frame};
use super::tokenize::Delimiter;
use super::units::{AccelUnit, AngleUnit, GyroUnit, MagUnit, TempUnit, TimeUnit, Unit};
use nalgebra::Rotation3;
use std::fmt;

/// The accuracy reported with a log's GPS positions when the mapping gives none, m (1 σ): a
/// consumer receiver's typical figure; a CSV column of positions carries no accuracy.
pub const DEFAULT_GPS_ACCURACY_M: f64 = 5.0;

/// The comment prefixes used when the mapping names none.
pub const DEFAULT_COMMENT_PREFIXES: [&str; 2] = ["#", "%"];

/// A column of the log: by position (counted from 1) or by its exact header name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnRef {
    /// 1-based column number.
    Index(usize),
    Name(String),
}

impl fmt::Display for ColumnRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ColumnRef::Index(i) => write!(f, "{i}"),
            ColumnRef::Name(n) => {
                let plain = !n.is_empty()
                    && n.trim() == n
                    && !n.chars().all(|c| c.is_ascii_digit())
                    && !n.contains([',', ':', '=', '[', ']', '"', '\'', '.']);
                if plain {
                    write!(f, "{n}")
                } else if n.contains('"') {
                    write!(f, "'{n}'")
                } else {
                    write!(f, "\"{n}\"")
                }
            }
        }
    }
}

/// Columns of one quantity and their unit (`None`: read from the header).
#[derive(Debug, Clone, PartialEq)]
pub struct Group<U> {
    pub columns: Vec<ColumnRef>,
    pub unit: Option<U>,
    /// Left out (instead of an error) when the log does not have these columns.
    pub optional: bool,
}

/// Everything needed to read one log: see the module documentation for its string form.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnMap {
    /// One column.
    pub time: Option<Group<TimeUnit>>,
    /// Fixed sample rate, Hz: the timing when there is no time column, else the nominal rate.
    pub rate_hz: Option<f64>,
    /// x, y, z.
    pub gyro: Group<GyroUnit>,
    /// x, y, z.
    pub accel: Group<AccelUnit>,
    /// x, y, z.
    pub mag: Option<Group<MagUnit>>,
    /// One column.
    pub temp: Option<Group<TempUnit>>,
    /// Latitude, longitude and (optionally) altitude in metres.
    pub gps: Option<Group<AngleUnit>>,
    /// Accuracy (1 σ) reported with the GPS positions, m.
    pub gps_accuracy_m: f64,
    /// The log's body axes expressed in ours (x right, y forward, z up).
    pub ours_from_log: Rotation3<f64>,
    /// Lines before the data (the last of them names the columns); `None`: detect a header.
    pub skip_lines: Option<usize>,
    pub comment_prefixes: Vec<String>,
    pub delimiter: Delimiter,
}

/// A mapping string that cannot be used, or a mapping that does not fit a log's header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MappingError(pub String);

impl fmt::Display for MappingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MappingError {}

fn err<T>(text: impl Into<String>) -> Result<T, MappingError> {
    Err(MappingError(text.into()))
}

const KEYS: &str = "time, rate, gyro, accel, mag, temp, gps, gps_acc, frame, skip, comment, delim";

impl ColumnMap {
    /// Parse a complete mapping string.
    pub fn parse(text: &str) -> Result<Self, MappingError> {
        MapBuilder::default().apply(text)?.build()
    }

    /// This mapping with the keys of `text` replaced (`frame=frd,skip=2` on top of a preset).
    pub fn with_overrides(&self, text: &str) -> Result<Self, MappingError> {
        MapBuilder::from_map(self).apply(text)?.build()
    }

    /// Every column reference with the role it plays ("gyro y"), in a fixed order.
    pub fn roles(&self) -> Vec<(String, &ColumnRef)> {
        const XYZ: &[&str] = &["x", "y", "z"];
        // (quantity, its columns if mapped, the columns' labels)
        type Roles<'a> = (
            &'static str,
            Option<&'a Vec<ColumnRef>>,
            &'static [&'static str],
        );
        let groups: [Roles; 6] = [
            ("time", self.time.as_ref().map(|g| &g.columns), &[""]),
            ("gyro", Some(&self.gyro.columns), XYZ),
            ("accel", Some(&self.accel.columns), XYZ),
            ("mag", self.mag.as_ref().map(|g| &g.columns), XYZ),
            ("temp", self.temp.as_ref().map(|g| &g.columns), &[""]),
            (
                "gps",
                self.gps.as_ref().map(|g| &g.columns),
                &["lat", "lon", "alt"],
            ),
        ];
        let mut out = Vec::new();
        for (name, cols, labels) in groups {
            for (c, l) in cols.into_iter().flatten().zip(labels) {
                let role = if l.is_empty() {
                    name.to_string()
                } else {
                    format!("{name} {l}")
                };
                out.push((role, c));
            }
        }
        out
    }
}

/// A mapping being assembled from key=value pairs (on top of a preset, perhaps).
#[derive(Default)]
struct MapBuilder {
    time: Option<Option<Group<TimeUnit>>>,
    rate_hz: Option<Option<f64>>,
    gyro: Option<Group<GyroUnit>>,
    accel: Option<Group<AccelUnit>>,
    mag: Option<Option<Group<MagUnit>>>,
    temp: Option<Option<Group<TempUnit>>>,
    gps: Option<Option<Group<AngleUnit>>>,
    gps_accuracy_m: Option<f64>,
    ours_from_log: Option<Rotation3<f64>>,
    skip_lines: Option<Option<usize>>,
    comment_prefixes: Option<Vec<String>>,
    delimiter: Option<Delimiter>,
    /// Keys set by this string (a preset's keys may be replaced, a string's own may not).
    seen: Vec<String>,
}

impl MapBuilder {
    fn from_map(m: &ColumnMap) -> Self {
        MapBuilder {
            time: Some(m.time.clone()),
            rate_hz: Some(m.rate_hz),
            gyro: Some(m.gyro.clone()),
            accel: Some(m.accel.clone()),
            mag: Some(m.mag.clone()),
            temp: Some(m.temp.clone()),
            gps: Some(m.gps.clone()),
            gps_accuracy_m: Some(m.gps_accuracy_m),
            ours_from_log: Some(m.ours_from_log),
            skip_lines: Some(m.skip_lines),
            comment_prefixes: Some(m.comment_prefixes.clone()),
            delimiter: Some(m.delimiter),
            seen: Vec::new(),
        }
    }

    fn apply(mut self, text: &str) -> Result<Self, MappingError> {
        for item in split_top(text, ',')? {
            let item = item.trim();
            if item.is_empty() {
                continue;
            }
            let Some((key, value)) = item.split_once('=') else {
                return err(format!(
                    "mapping item '{item}' has no '=': expected key=value with a key among {KEYS}"
                ));
            };
            let key = key.trim();
            let (key, optional) = match key.strip_suffix('?') {
                Some(k) => (k.trim(), true),
                None => (key, false),
            };
            let value = value.trim();
            if self.seen.iter().any(|k| k == key) {
                return err(format!("mapping key '{key}' is given twice"));
            }
            self.seen.push(key.to_string());
            let ctx = |e: String| MappingError(format!("mapping '{item}': {e}"));
            if optional && !matches!(key, "gyro" | "accel" | "mag" | "temp" | "gps" | "time") {
                return Err(ctx(format!(
                    "'{key}' cannot be optional ('?' is for columns)"
                )));
            }
            match key {
                "time" => {
                    self.time = Some(Some(group(value, 1..=1, optional).map_err(ctx)?));
                }
                "rate" => {
                    let hz = positive(value).map_err(ctx)?;
                    self.rate_hz = Some(Some(hz));
                }
                "gyro" => self.gyro = Some(group(value, 3..=3, optional).map_err(ctx)?),
                "accel" => self.accel = Some(group(value, 3..=3, optional).map_err(ctx)?),
                "mag" => self.mag = Some(Some(group(value, 3..=3, optional).map_err(ctx)?)),
                "temp" => self.temp = Some(Some(group(value, 1..=1, optional).map_err(ctx)?)),
                "gps" => self.gps = Some(Some(group(value, 2..=3, optional).map_err(ctx)?)),
                "gps_acc" => self.gps_accuracy_m = Some(positive(value).map_err(ctx)?),
                "frame" => self.ours_from_log = Some(parse_frame(value).map_err(ctx)?),
                "skip" => {
                    let n: usize = value.parse().map_err(|_| {
                        ctx(format!(
                            "'{value}' is not a line count (expected 0, 1, 2, …)"
                        ))
                    })?;
                    self.skip_lines = Some(Some(n));
                }
                "comment" => self.comment_prefixes = Some(comments(value).map_err(ctx)?),
                "delim" => {
                    let d = Delimiter::parse(value).ok_or_else(|| {
                        ctx(format!(
                            "'{value}' is not a delimiter (expected auto, comma, semicolon, tab or space)"
                        ))
                    })?;
                    self.delimiter = Some(d);
                }
                "preset" => {
                    return err(format!(
                        "mapping '{item}': 'preset=' must come first (preset=NAME,key=value,…)"
                    ));
                }
                _ => {
                    return err(format!(
                        "unknown mapping key '{key}' (expected one of {KEYS})"
                    ));
                }
            }
        }
        Ok(self)
    }

    fn build(self) -> Result<ColumnMap, MappingError> {
        let time = self.time.flatten();
        let rate_hz = self.rate_hz.flatten();
        if time.is_none() && rate_hz.is_none() {
            return err(
                "the mapping needs a time column (time=COL:UNIT) or a fixed rate (rate=HZ)",
            );
        }
        if time.as_ref().is_some_and(|t| t.optional) && rate_hz.is_none() {
            return err(
                "an optional time column (time?=) needs a rate (rate=HZ) for logs without it",
            );
        }
        let (Some(gyro), Some(accel)) = (self.gyro, self.accel) else {
            return err(
                "the mapping needs gyro=COLS:UNIT and accel=COLS:UNIT (e.g. gyro=2..4:deg/s,accel=5..7:g)",
            );
        };
        let map = ColumnMap {
            time,
            rate_hz,
            gyro,
            accel,
            mag: self.mag.flatten(),
            temp: self.temp.flatten(),
            gps: self.gps.flatten(),
            gps_accuracy_m: self.gps_accuracy_m.unwrap_or(DEFAULT_GPS_ACCURACY_M),
            ours_from_log: self.ours_from_log.unwrap_or_else(frame::identity),
            skip_lines: self.skip_lines.flatten(),
            comment_prefixes: self
                .comment_prefixes
                .unwrap_or_else(|| DEFAULT_COMMENT_PREFIXES.map(String::from).to_vec()),
            delimiter: self.delimiter.unwrap_or(Delimiter::Auto),
        };
        // A column read as two quantities is a typing mistake (gyro=2..4,accel=4..6).
        let roles = map.roles();
        for (i, (role_a, a)) in roles.iter().enumerate() {
            if let Some((role_b, _)) = roles[..i].iter().find(|(_, b)| *b == *a) {
                return err(format!(
                    "column {a} is mapped twice: as {role_b} and as {role_a}"
                ));
            }
        }
        Ok(map)
    }
}

fn positive(value: &str) -> Result<f64, String> {
    match value.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("'{value}' is not a positive number")),
    }
}

fn comments(value: &str) -> Result<Vec<String>, String> {
    if value.eq_ignore_ascii_case("none") {
        return Ok(Vec::new());
    }
    let inner = value
        .strip_prefix('[')
        .and_then(|v| v.strip_suffix(']'))
        .unwrap_or(value);
    let prefixes: Vec<String> = split_top(inner, ',')
        .map_err(|e| e.0)?
        .into_iter()
        .map(|p| unquote(p.trim()).to_string())
        .filter(|p| !p.is_empty())
        .collect();
    if prefixes.is_empty() {
        return Err("expected a comment prefix such as # or %, a list [#,//], or none".into());
    }
    Ok(prefixes)
}

/// `COLS[:UNIT]` with between `counts` columns.
fn group<U: Unit>(
    value: &str,
    counts: std::ops::RangeInclusive<usize>,
    optional: bool,
) -> Result<Group<U>, String> {
    let (cols_text, unit_text) = match rfind_top(value, ':') {
        Some(i) => (&value[..i], Some(value[i + 1..].trim())),
        None => (value, None),
    };
    let unit = match unit_text {
        Some(u) => Some(U::parse(u).ok_or_else(|| {
            format!(
                "unknown {} unit '{u}' (expected {})",
                U::QUANTITY,
                U::expected()
            )
        })?),
        None => None,
    };
    let columns = columns(cols_text.trim())?;
    if !counts.contains(&columns.len()) {
        let wanted = if counts.start() == counts.end() {
            counts.start().to_string()
        } else {
            format!("{} to {}", counts.start(), counts.end())
        };
        let how = if *counts.end() == 1 {
            "a column number or header name"
        } else {
            "a range like 2..4 or a list like [a,b,c]"
        };
        return Err(format!(
            "{} takes {wanted} column(s), found {} (expected {how})",
            U::QUANTITY,
            columns.len()
        ));
    }
    Ok(Group {
        columns,
        unit,
        optional,
    })
}

/// `3`, `Name`, `"Name"`, `2..4` or `[a,b,c]`.
fn columns(text: &str) -> Result<Vec<ColumnRef>, String> {
    if text.is_empty() {
        return Err("no column given".into());
    }
    if let Some(inner) = text.strip_prefix('[') {
        let Some(inner) = inner.strip_suffix(']') else {
            return Err(format!("'{text}': a list of columns ends with ']'"));
        };
        return split_top(inner, ',')
            .map_err(|e| e.0)?
            .into_iter()
            .map(|c| column(c.trim()))
            .collect();
    }
    if !text.starts_with(['"', '\''])
        && let Some((a, b)) = text.split_once("..")
        && let (Ok(a), Ok(b)) = (a.trim().parse::<usize>(), b.trim().parse::<usize>())
    {
        if a == 0 {
            return Err("columns are counted from 1".into());
        }
        if b < a {
            return Err(format!("range {a}..{b} runs backwards"));
        }
        if b - a > 8 {
            return Err(format!("range {a}..{b} is too long"));
        }
        return Ok((a..=b).map(ColumnRef::Index).collect());
    }
    Ok(vec![column(text)?])
}

fn column(text: &str) -> Result<ColumnRef, String> {
    if text.is_empty() {
        return Err("empty column in the list".into());
    }
    if text.starts_with(['"', '\'']) {
        let q = &text[..1];
        let Some(inner) = text[1..].strip_suffix(q) else {
            return Err(format!("column name {text} lacks its closing quote"));
        };
        return Ok(ColumnRef::Name(inner.to_string()));
    }
    if text.chars().all(|c| c.is_ascii_digit()) {
        return match text.parse::<usize>() {
            Ok(0) => Err("columns are counted from 1 (0 is not a column)".into()),
            Ok(i) => Ok(ColumnRef::Index(i)),
            Err(_) => Err(format!("column number {text} is too large")),
        };
    }
    if let Some(c) = text.chars().find(|c| "[]\"'".contains(*c)) {
        return Err(format!(
            "column name '{text}' contains '{c}': put the name in quotes"
        ));
    }
    Ok(ColumnRef::Name(text.to_string()))
}

fn unquote(text: &str) -> &str {
    for q in ['"', '\''] {
        if let Some(inner) = text.strip_prefix(q).and_then(|t| t.strip_suffix(q)) {
            return inner;
        }
    }
    text
}

/// Split on `sep` outside quotes and brackets.
fn split_top(text: &str, sep: char) -> Result<Vec<&str>, MappingError> {
    let mut out = Vec::new();
    let (mut depth, mut quote, mut start) = (0usize, None::<char>, 0);
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[') => depth += 1,
            (None, ']') => {
                depth = depth
                    .checked_sub(1)
                    .ok_or_else(|| MappingError(format!("mapping '{text}': ']' without '['")))?;
            }
            (None, c) if c == sep && depth == 0 => {
                out.push(&text[start..i]);
                start = i + c.len_utf8();
            }
            _ => {}
        }
    }
    if let Some(q) = quote {
        return err(format!("mapping '{text}': a {q} quote is not closed"));
    }
    if depth > 0 {
        return err(format!("mapping '{text}': '[' without ']'"));
    }
    out.push(&text[start..]);
    Ok(out)
}

/// The last `sep` outside quotes and brackets.
fn rfind_top(text: &str, sep: char) -> Option<usize> {
    let (mut depth, mut quote, mut found) = (0usize, None::<char>, None);
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[') => depth += 1,
            (None, ']') => depth = depth.saturating_sub(1),
            (None, c) if c == sep && depth == 0 => found = Some(i),
            _ => {}
        }
    }
    found
}

impl<U: Unit> Group<U> {
    fn write(&self, f: &mut fmt::Formatter<'_>, key: &str) -> fmt::Result {
        write!(f, "{key}{}=", if self.optional { "?" } else { "" })?;
        let consecutive = self.columns.len() > 1
            && self.columns.windows(2).all(|w| match (&w[0], &w[1]) {
                (ColumnRef::Index(a), ColumnRef::Index(b)) => *b == a + 1,
                _ => false,
            });
        match (self.columns.as_slice(), consecutive) {
            ([ColumnRef::Index(a), .., ColumnRef::Index(b)], true) => write!(f, "{a}..{b}")?,
            ([single], _) => write!(f, "{single}")?,
            (cols, _) => {
                let list: Vec<String> = cols.iter().map(|c| c.to_string()).collect();
                write!(f, "[{}]", list.join(","))?;
            }
        }
        if let Some(u) = self.unit {
            write!(f, ":{}", u.name())?;
        }
        Ok(())
    }
}

/// The mapping in the string form `ColumnMap::parse` reads back.
impl fmt::Display for ColumnMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(t) = &self.time {
            t.write(f, "time")?;
            f.write_str(",")?;
        }
        if let Some(r) = self.rate_hz {
            write!(f, "rate={r},")?;
        }
        self.gyro.write(f, "gyro")?;
        f.write_str(",")?;
        self.accel.write(f, "accel")?;
        if let Some(m) = &self.mag {
            f.write_str(",")?;
            m.write(f, "mag")?;
        }
        if let Some(t) = &self.temp {
            f.write_str(",")?;
            t.write(f, "temp")?;
        }
        if let Some(g) = &self.gps {
            f.write_str(",")?;
            g.write(f, "gps")?;
            if self.gps_accuracy_m != DEFAULT_GPS_ACCURACY_M {
                write!(f, ",gps_acc={}", self.gps_accuracy_m)?;
            }
        }
        if let Some(name) = frame_name(&self.ours_from_log) {
            write!(f, ",frame={name}")?;
        }
        if let Some(n) = self.skip_lines {
            write!(f, ",skip={n}")?;
        }
        if self.comment_prefixes != DEFAULT_COMMENT_PREFIXES {
            if self.comment_prefixes.is_empty() {
                f.write_str(",comment=none")?;
            } else {
                let list: Vec<String> = self
                    .comment_prefixes
                    .iter()
                    .map(|p| format!("\"{p}\""))
                    .collect();
                write!(f, ",comment=[{}]", list.join(","))?;
            }
        }
        if self.delimiter != Delimiter::Auto {
            write!(f, ",delim={}", self.delimiter.name())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn the_example_from_the_docs() {
        let m = ColumnMap::parse(
            "time=1:s,gyro=2..4:deg/s,accel=5..7:g,mag=8..10:uT,temp=11,frame=frd,skip=1",
        )
        .unwrap();
        let time = m.time.as_ref().unwrap();
        assert_eq!(time.columns, [ColumnRef::Index(1)]);
        assert_eq!(time.unit, Some(TimeUnit::S));
        assert_eq!(m.gyro.columns, [2, 3, 4].map(ColumnRef::Index).to_vec());
        assert_eq!(m.gyro.unit, Some(GyroUnit::DegPerS));
        assert_eq!(m.accel.unit, Some(AccelUnit::G));
        assert_eq!(m.mag.as_ref().unwrap().unit, Some(MagUnit::MicroTesla));
        assert_eq!(m.temp.as_ref().unwrap().columns, [ColumnRef::Index(11)]);
        assert_eq!(m.temp.as_ref().unwrap().unit, None);
        assert_eq!(m.skip_lines, Some(1));
        assert_eq!(
            m.ours_from_log * Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(2.0, 1.0, -3.0)
        );
        assert_eq!(m.delimiter, Delimiter::Auto);
        assert_eq!(m.comment_prefixes, ["#", "%"]);
    }

    #[test]
    fn the_module_docs_examples_parse() {
        let docs = include_str!("mapping.rs");
        let examples: Vec<&str> = docs
            .lines()
            .filter_map(|l| l.strip_prefix("//! - `")?.strip_suffix('`'))
            .collect();
        assert_eq!(examples.len(), 3);
        for e in examples {
            ColumnMap::parse(e).unwrap_or_else(|err| panic!("{e}: {err}"));
        }
    }

    #[test]
    fn names_lists_quotes_and_optional_columns() {
        let m = ColumnMap::parse(
            "time = Time (s) : s , gyro=[Gyroscope X (deg/s), Gyroscope Y (deg/s),Gyroscope Z (deg/s)], \
             accel=['a_RS_S_x [m s^-2]',\"a:y\",7]:m/s^2, mag?=8..10:gauss, gps=[lat,lon]:rad, \
             frame=[x=-y,y=x,z=z], comment=[//,;], delim=tab, rate=200",
        )
        .unwrap();
        let time = m.time.as_ref().unwrap();
        assert_eq!(time.columns, [ColumnRef::Name("Time (s)".into())]);
        assert_eq!(time.unit, Some(TimeUnit::S));
        assert_eq!(
            m.gyro.columns[1],
            ColumnRef::Name("Gyroscope Y (deg/s)".into())
        );
        assert_eq!(m.gyro.unit, None);
        assert_eq!(
            m.accel.columns,
            [
                ColumnRef::Name("a_RS_S_x [m s^-2]".into()),
                ColumnRef::Name("a:y".into()),
                ColumnRef::Index(7)
            ]
        );
        assert!(m.mag.as_ref().unwrap().optional);
        assert_eq!(m.mag.as_ref().unwrap().unit, Some(MagUnit::Gauss));
        assert_eq!(m.gps.as_ref().unwrap().columns.len(), 2);
        assert_eq!(m.comment_prefixes, ["//", ";"]);
        assert_eq!(m.delimiter, Delimiter::Tab);
        assert_eq!(m.rate_hz, Some(200.0));
        assert_eq!(frame_name(&m.ours_from_log).as_deref(), Some("flu"));
    }

    #[test]
    fn display_round_trips() {
        for text in [
            "time=1:s,gyro=2..4:deg/s,accel=5..7:g,mag=8..10:uT,temp=11,frame=frd,skip=1",
            "rate=100,gyro=[gx,'g:y',\"3\"]:rad/s,accel=[4,6,5]:mg,gps?=[10,11,12]:rad,gps_acc=2.5,comment=none,delim=space",
            "time=\"#timestamp [ns]\":ns,gyro=2..4,accel=5..7:m/s2,comment=[\"//\"]",
        ] {
            let m = ColumnMap::parse(text).unwrap();
            let again = ColumnMap::parse(&m.to_string()).unwrap();
            assert_eq!(again, m, "{text} → {m}");
        }
    }

    #[test]
    fn overrides_replace_a_presets_keys() {
        let base = ColumnMap::parse("time=1:s,gyro=2..4:deg/s,accel=5..7:g,frame=flu").unwrap();
        let m = base.with_overrides("frame=frd,skip=3").unwrap();
        assert_eq!(frame_name(&m.ours_from_log).as_deref(), Some("frd"));
        assert_eq!(m.skip_lines, Some(3));
        assert_eq!(m.gyro, base.gyro);
        assert!(base.with_overrides("frame=frd,frame=flu").is_err());
    }

    fn error(text: &str) -> String {
        ColumnMap::parse(text).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_key_and_what_was_expected() {
        let e = error("time=1:s,gyr=2..4:deg/s,accel=5..7:g");
        assert!(
            e.contains("unknown mapping key 'gyr'") && e.contains("gyro"),
            "{e}"
        );
        let e = error("time=1:s,gyro=2..4:dps2,accel=5..7:g");
        assert!(
            e.contains("gyro=2..4:dps2") && e.contains("unknown gyro unit 'dps2'"),
            "{e}"
        );
        assert!(e.contains("deg/s, rad/s, mdeg/s, rad or deg"), "{e}");
        let e = error("time=1:fortnights,gyro=2..4,accel=5..7");
        assert!(
            e.contains("unknown time unit") && e.contains("s, ms, us or ns"),
            "{e}"
        );
        let e = error("time=1:s,gyro=2..4:deg/s,accel=5..7:g,frame=fru");
        assert!(e.contains("frame=fru") && e.contains("mirror"), "{e}");
        let e = error("time=1:s,gyro=2..4:deg/s,accel=5..7:g,frame=[x=y,y=y,z=z]");
        assert!(e.contains("used twice"), "{e}");
        let e = error("time=1:s,gyro=2..3:deg/s,accel=5..7:g");
        assert!(e.contains("gyro takes 3 column(s), found 2"), "{e}");
        let e = error("time=1:s,gyro=2..4:deg/s,accel=4..6:g");
        assert!(
            e.contains("column 4 is mapped twice: as gyro z and as accel x"),
            "{e}"
        );
        let e = error("time=0:s,gyro=2..4:deg/s,accel=5..7:g");
        assert!(e.contains("counted from 1"), "{e}");
        let e = error("gyro=2..4:deg/s,accel=5..7:g");
        assert!(e.contains("time column") && e.contains("rate=HZ"), "{e}");
        let e = error("time=1:s,accel=5..7:g");
        assert!(e.contains("gyro=COLS"), "{e}");
        let e = error("time=1:s,gyro=2..4,accel=5..7,skip=x");
        assert!(e.contains("skip=x") && e.contains("line count"), "{e}");
        let e = error("time=1:s,gyro=2..4,accel=5..7,rate=-3");
        assert!(e.contains("positive"), "{e}");
        let e = error("time=1:s,gyro=2..4,gyro=2..4,accel=5..7");
        assert!(e.contains("'gyro' is given twice"), "{e}");
        let e = error("time=1:s,gyro=[a,b,c,accel=5..7");
        assert!(e.contains("'[' without ']'"), "{e}");
        let e = error("time=1:s,gyro=[a,\"b,c],accel=5..7");
        assert!(e.contains("not closed"), "{e}");
        let e = error("time=1:s,gyro=2..4,accel=5..7,delim=pipe");
        assert!(e.contains("not a delimiter"), "{e}");
        let e = error("time=1:s,gyro,accel=5..7");
        assert!(e.contains("no '='"), "{e}");
        let e = error("time=1:s,gyro=2..4,accel=5..7,frame?=frd");
        assert!(e.contains("cannot be optional"), "{e}");
        let e = error("time=1:s,gyro=[a x [1],b,c],accel=5..7");
        assert!(e.contains("quotes"), "{e}");
    }
}

//! The recording header: what MajorScan wrote beside the raw ticks so that a run can be
//! replayed offline — the sample rate, the channels with their gains and zeros, the converter's
//! range — plus where the data came from (source, board description, start time).
//!
//! Both forms carry the same header text, UTF-8 lines `key = value` (values escaped as in
//! `text`, numbers in shortest round-trip form). The binary form frames it with a length and a
//! CRC, the ASCII form prefixes every line with `# `. docs/recording-format.md lists the keys.

use super::FORMAT_VERSION;
use super::text::{escape, unescape};
use crate::board::CHANNEL_COUNT;
use std::collections::BTreeMap;
use std::fmt::Write;

/// More channels than any board or IMU has: a count above this is a damaged header.
pub const MAX_CHANNELS: usize = 64;

/// What a sample record holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadingKind {
    /// The seed board's seven DAQ channels (ax, ay, az, wx, wy, wz, T) in ticks, `u16` each.
    Ticks,
    /// Physical values, `f64` each: ax, ay, az (m/s², specific force), wx, wy, wz (rad/s), then
    /// mx, my, mz (µT) if `mag`, then the temperature (°C) if `temp`. Every sample of the
    /// recording has exactly these channels.
    Si { mag: bool, temp: bool },
}

impl ReadingKind {
    /// Values in one sample.
    pub fn channel_count(self) -> usize {
        match self {
            ReadingKind::Ticks => CHANNEL_COUNT,
            ReadingKind::Si { mag, temp } => 6 + 3 * usize::from(mag) + usize::from(temp),
        }
    }

    /// The header's `reading` value.
    pub fn as_text(self) -> &'static str {
        match self {
            ReadingKind::Ticks => "ticks",
            ReadingKind::Si {
                mag: false,
                temp: false,
            } => "si",
            ReadingKind::Si {
                mag: true,
                temp: false,
            } => "si+mag",
            ReadingKind::Si {
                mag: false,
                temp: true,
            } => "si+temp",
            ReadingKind::Si {
                mag: true,
                temp: true,
            } => "si+mag+temp",
        }
    }

    fn from_text(s: &str) -> Option<Self> {
        let (mag, temp) = match s {
            "ticks" => return Some(ReadingKind::Ticks),
            "si" => (false, false),
            "si+mag" => (true, false),
            "si+temp" => (false, true),
            "si+mag+temp" => (true, true),
            _ => return None,
        };
        Some(ReadingKind::Si { mag, temp })
    }
}

/// One channel as the writer describes it: enough to turn a recorded value into SI.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// Short name, one word (`ax`, `T`, `mx`): it heads the ASCII column.
    pub name: String,
    /// SI unit of the physical quantity (`m/s²`, `rad/s`, `°C`, `µT`).
    pub unit: String,
    /// SI units per tick (the converter's resolution on this channel); 1 for SI channels.
    pub gain: f64,
    /// Ticks at which the physical value is zero, so that SI = (ticks − zero_ticks) · gain on
    /// every channel: 2048 for the seed's motion channels (their zero sits on the 2.5 V working
    /// point), 2048 − 25 / gain for its temperature channel (25 °C on the working point).
    /// `None` for SI channels.
    pub zero_ticks: Option<f64>,
    /// Lowest and highest code the converter delivers (0..4095 for 12 bit); `None` for SI.
    pub adc_range: Option<(u16, u16)>,
}

impl ChannelInfo {
    /// A DAQ channel.
    pub fn ticks(
        name: &str,
        unit: &str,
        gain_si_per_tick: f64,
        zero_ticks: f64,
        adc_range: (u16, u16),
    ) -> Self {
        Self {
            name: name.to_owned(),
            unit: unit.to_owned(),
            gain: gain_si_per_tick,
            zero_ticks: Some(zero_ticks),
            adc_range: Some(adc_range),
        }
    }

    /// A channel recorded in SI units.
    pub fn si(name: &str, unit: &str) -> Self {
        Self {
            name: name.to_owned(),
            unit: unit.to_owned(),
            gain: 1.0,
            zero_ticks: None,
            adc_range: None,
        }
    }
}

/// The channels of an SI recording, in record order, with the project's names and units.
pub fn si_channels(mag: bool, temp: bool) -> Vec<ChannelInfo> {
    let mut channels: Vec<ChannelInfo> = [
        ("ax", "m/s²"),
        ("ay", "m/s²"),
        ("az", "m/s²"),
        ("wx", "rad/s"),
        ("wy", "rad/s"),
        ("wz", "rad/s"),
    ]
    .iter()
    .map(|(n, u)| ChannelInfo::si(n, u))
    .collect();
    if mag {
        channels.extend(["mx", "my", "mz"].map(|n| ChannelInfo::si(n, "µT")));
    }
    if temp {
        channels.push(ChannelInfo::si("T", "°C"));
    }
    channels
}

/// Which board description the ticks belong to: its name (`seed`, a file name) and a hash of
/// its TOML text, so a replay can tell whether it is using the same gains.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BoardRef {
    pub name: String,
    /// E.g. `fnv1a64:0123456789abcdef` (see `from_toml`); any one-line text the writer chooses.
    pub toml_hash: String,
}

impl BoardRef {
    /// A reference with the FNV-1a 64-bit hash of the TOML text, `fnv1a64:` + 16 hex digits
    /// (an identity check, not a security one; simple to recompute in any language).
    pub fn from_toml(name: &str, toml_text: &str) -> Self {
        Self {
            name: name.to_owned(),
            toml_hash: format!("fnv1a64:{:016x}", fnv1a64(toml_text.as_bytes())),
        }
    }
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Everything a replay needs to know before the first record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingHeader {
    /// Nominal sample rate, Hz.
    pub rate_hz: f64,
    /// When acquisition started, UTC, ISO 8601 text as the writer gives it.
    pub start_utc: String,
    /// The source's one-line description.
    pub source: String,
    /// The board description the ticks were taken with; `None` for SI sources.
    pub board: Option<BoardRef>,
    pub reading: ReadingKind,
    /// One entry per value of a sample, in record order (`reading.channel_count()` of them).
    pub channels: Vec<ChannelInfo>,
    /// Whether samples may carry the simulation's truth.
    pub truth: bool,
    /// Where on the Earth the source was, as it said before any fix (a simulation: the site
    /// whose rotation its gyros read, or a non-rotating Earth), for the replay's Earth
    /// rotation (`nav::earth`).
    pub site: crate::source::Site,
}

/// A header value that cannot be: which key, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaderProblem {
    pub key: String,
    pub message: String,
}

impl HeaderProblem {
    fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// A header text that cannot be read: the 0-based index of the line, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct HeaderTextError {
    pub line: usize,
    pub message: String,
}

impl RecordingHeader {
    /// Check the values: a writer refuses a header that a reader would refuse.
    pub fn validate(&self) -> Result<(), HeaderProblem> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return Err(HeaderProblem::new(
                "rate_hz",
                format!(
                    "sample rate {:?} Hz: it must be a positive finite number",
                    self.rate_hz
                ),
            ));
        }
        let expected = self.reading.channel_count();
        if self.channels.len() != expected {
            return Err(HeaderProblem::new(
                "channels",
                format!(
                    "{} channels listed, a '{}' recording has {expected}",
                    self.channels.len(),
                    self.reading.as_text()
                ),
            ));
        }
        for (i, ch) in self.channels.iter().enumerate() {
            let key = format!("channel.{i}");
            if ch.name.is_empty() || ch.name.chars().any(|c| c.is_whitespace() || c.is_control()) {
                return Err(HeaderProblem::new(
                    key,
                    format!("channel name '{}' must be one word", escape(&ch.name)),
                ));
            }
            if !(ch.gain.is_finite() && ch.gain != 0.0) {
                return Err(HeaderProblem::new(
                    format!("{key}.gain"),
                    format!("gain {:?}: it must be finite and not zero", ch.gain),
                ));
            }
            if let Some(z) = ch.zero_ticks
                && !z.is_finite()
            {
                return Err(HeaderProblem::new(
                    format!("{key}.zero_ticks"),
                    format!("zero {z:?} ticks: it must be finite"),
                ));
            }
            if let Some((lo, hi)) = ch.adc_range
                && lo > hi
            {
                return Err(HeaderProblem::new(
                    format!("{key}.adc_range"),
                    format!("ADC range {lo}..{hi} is empty"),
                ));
            }
            if matches!(self.reading, ReadingKind::Si { .. })
                && (ch.gain != 1.0 || ch.zero_ticks.is_some() || ch.adc_range.is_some())
            {
                return Err(HeaderProblem::new(
                    key,
                    "an SI channel has gain 1, no zero and no ADC range",
                ));
            }
        }
        Ok(())
    }

    /// The header as `key = value` lines, each ending in `\n`.
    pub(super) fn to_text(&self) -> String {
        let mut t = String::new();
        // Writing to a String cannot fail.
        let mut line = |key: &str, value: &str| {
            let _ = writeln!(t, "{key} = {value}");
        };
        line("format_version", &FORMAT_VERSION.to_string());
        line("reading", self.reading.as_text());
        line("rate_hz", &format!("{:?}", self.rate_hz));
        line("start_utc", &escape(&self.start_utc));
        line("source", &escape(&self.source));
        if let Some(board) = &self.board {
            line("board", &escape(&board.name));
            line("board_hash", &escape(&board.toml_hash));
        }
        line("truth", if self.truth { "yes" } else { "no" });
        match &self.site {
            crate::source::Site::Unknown => {}
            crate::source::Site::At(g) => line(
                "site",
                &format!("{:?},{:?},{:?}", g.lat_deg, g.lon_deg, g.alt_m),
            ),
            crate::source::Site::NonRotating => line("site", NON_ROTATING),
        }
        line("channels", &self.channels.len().to_string());
        for (i, ch) in self.channels.iter().enumerate() {
            line(&format!("channel.{i}"), &escape(&ch.name));
            line(&format!("channel.{i}.unit"), &escape(&ch.unit));
            line(&format!("channel.{i}.gain"), &format!("{:?}", ch.gain));
            if let Some(z) = ch.zero_ticks {
                line(&format!("channel.{i}.zero_ticks"), &format!("{z:?}"));
            }
            if let Some((lo, hi)) = ch.adc_range {
                line(&format!("channel.{i}.adc_range"), &format!("{lo}..{hi}"));
            }
        }
        t
    }

    /// Read the header and its format version from its lines (without line ends or `# `
    /// prefixes). The first line must be `format_version = N`, so that a newer file is
    /// recognised before anything else is read (a newer version may change the other keys).
    pub(super) fn parse_text(lines: &[&str]) -> Result<(Self, u16), HeaderTextError> {
        let err = |line: usize, message: String| HeaderTextError { line, message };
        let version_line = lines.first().copied().unwrap_or("");
        let version = version_line
            .strip_prefix("format_version = ")
            .ok_or_else(|| {
                err(
                    0,
                    format!(
                        "the header must start with 'format_version = N', not '{}'",
                        super::text::show_text(version_line, 40)
                    ),
                )
            })?;
        let version = check_version(version).map_err(|m| err(0, m))?;

        let mut map: BTreeMap<&str, (usize, &str)> = BTreeMap::new();
        for (i, l) in lines.iter().enumerate().skip(1) {
            let (key, value) = l.split_once(" = ").ok_or_else(|| {
                err(
                    i,
                    format!(
                        "header line '{}' is not 'key = value'",
                        super::text::show_text(l, 40)
                    ),
                )
            })?;
            if map.insert(key, (i, value)).is_some() {
                return Err(err(i, format!("header key '{key}' appears twice")));
            }
        }
        let end = lines.len();
        let mut fields = Fields {
            map,
            end,
            taken: Vec::new(),
        };

        let (l, v) = fields.take("reading")?;
        let reading = ReadingKind::from_text(v).ok_or_else(|| {
            err(
                l,
                format!(
                    "unknown reading kind '{}' (ticks, si, si+mag, si+temp or si+mag+temp)",
                    super::text::show_text(v, 20)
                ),
            )
        })?;
        let (l, v) = fields.take("rate_hz")?;
        let rate_hz = parse_f64(v).map_err(|m| err(l, m))?;
        let (l, v) = fields.take("start_utc")?;
        let start_utc = unescape(v).map_err(|m| err(l, m))?;
        let (l, v) = fields.take("source")?;
        let source = unescape(v).map_err(|m| err(l, m))?;
        let board = match (fields.take_opt("board"), fields.take_opt("board_hash")) {
            (None, None) => None,
            (Some((l, name)), Some((lh, hash))) => Some(BoardRef {
                name: unescape(name).map_err(|m| err(l, m))?,
                toml_hash: unescape(hash).map_err(|m| err(lh, m))?,
            }),
            (Some((l, _)), None) | (None, Some((l, _))) => {
                return Err(err(l, "'board' and 'board_hash' go together".to_owned()));
            }
        };
        let (l, v) = fields.take("truth")?;
        let truth = match v {
            "yes" => true,
            "no" => false,
            _ => return Err(err(l, format!("truth = '{}': yes or no", escape(v)))),
        };
        let site = match fields.take_opt("site") {
            None => crate::source::Site::Unknown,
            Some((l, v)) => parse_site(v).map_err(|m| err(l, m))?,
        };
        let (channels_line, v) = fields.take("channels")?;
        let count: usize = v
            .parse()
            .ok()
            .filter(|n| (1..=MAX_CHANNELS).contains(n))
            .ok_or_else(|| {
                err(
                    channels_line,
                    format!(
                        "channels = '{}': a count from 1 to {MAX_CHANNELS}",
                        escape(v)
                    ),
                )
            })?;
        let mut channels = Vec::with_capacity(count);
        for i in 0..count {
            let (l, name) = fields.take(&format!("channel.{i}"))?;
            let name = unescape(name).map_err(|m| err(l, m))?;
            let (l, unit) = fields.take(&format!("channel.{i}.unit"))?;
            let unit = unescape(unit).map_err(|m| err(l, m))?;
            let (l, gain) = fields.take(&format!("channel.{i}.gain"))?;
            let gain = parse_f64(gain).map_err(|m| err(l, m))?;
            let zero_ticks = match fields.take_opt(&format!("channel.{i}.zero_ticks")) {
                None => None,
                Some((l, z)) => Some(parse_f64(z).map_err(|m| err(l, m))?),
            };
            let adc_range = match fields.take_opt(&format!("channel.{i}.adc_range")) {
                None => None,
                Some((l, r)) => Some(parse_range(r).map_err(|m| err(l, m))?),
            };
            channels.push(ChannelInfo {
                name,
                unit,
                gain,
                zero_ticks,
                adc_range,
            });
        }
        if let Some((key, (l, _))) = fields.map.iter().next() {
            return Err(err(*l, format!("unknown header key '{}'", escape(key))));
        }
        let header = RecordingHeader {
            rate_hz,
            start_utc,
            source,
            board,
            reading,
            channels,
            truth,
            site,
        };
        header.validate().map_err(|p| {
            let line = fields.line_of(&p.key).unwrap_or(channels_line);
            err(line, format!("{}: {}", p.key, p.message))
        })?;
        Ok((header, version))
    }
}

/// The `site` of a source on an Earth that does not turn.
const NON_ROTATING: &str = "non-rotating";

/// `site = LAT,LON,HEIGHT` (degrees, degrees, metres: a plausible position) or
/// `site = non-rotating`.
fn parse_site(v: &str) -> Result<crate::source::Site, String> {
    if v == NON_ROTATING {
        return Ok(crate::source::Site::NonRotating);
    }
    let parts: Vec<&str> = v.split(',').collect();
    let [lat, lon, alt] = parts[..] else {
        return Err(format!(
            "site = '{}': latitude, longitude and height, comma-separated, or {NON_ROTATING}",
            escape(v)
        ));
    };
    let g = crate::geodesy::Geodetic {
        lat_deg: parse_f64(lat)?,
        lon_deg: parse_f64(lon)?,
        alt_m: parse_f64(alt)?,
    };
    if crate::geodesy::plausible(&g) {
        Ok(crate::source::Site::At(g))
    } else {
        Err(format!("site = '{}': no position on the Earth", escape(v)))
    }
}

/// The version a file declares, checked against what this program reads.
pub(super) fn check_version(text: &str) -> Result<u16, String> {
    let v: u16 = text
        .parse()
        .map_err(|_| format!("format version '{}' is not a number", escape(text)))?;
    check_version_number(v)
}

pub(super) fn check_version_number(v: u16) -> Result<u16, String> {
    if v == 0 {
        Err("format version 0 does not exist".to_owned())
    } else if v > FORMAT_VERSION {
        Err(format!(
            "format version {v} is newer than this program reads ({FORMAT_VERSION}); update lowcost-ins"
        ))
    } else {
        Ok(v)
    }
}

/// The header's key/value pairs while they are being taken; what remains is unknown.
struct Fields<'a> {
    map: BTreeMap<&'a str, (usize, &'a str)>,
    /// Line index reported for a missing key (just past the last header line).
    end: usize,
    /// Keys already taken, with their lines, to place a validation problem.
    taken: Vec<(String, usize)>,
}

impl<'a> Fields<'a> {
    fn take(&mut self, key: &str) -> Result<(usize, &'a str), HeaderTextError> {
        self.take_opt(key).ok_or_else(|| HeaderTextError {
            line: self.end,
            message: format!("the header has no '{key}'"),
        })
    }

    fn take_opt(&mut self, key: &str) -> Option<(usize, &'a str)> {
        let found = self.map.remove(key);
        if let Some((line, _)) = found {
            self.taken.push((key.to_owned(), line));
        }
        found
    }

    fn line_of(&self, key: &str) -> Option<usize> {
        self.taken.iter().find(|(k, _)| k == key).map(|(_, l)| *l)
    }
}

fn parse_f64(v: &str) -> Result<f64, String> {
    v.parse()
        .map_err(|_| format!("'{}' is not a number", super::text::show_text(v, 30)))
}

fn parse_range(v: &str) -> Result<(u16, u16), String> {
    v.split_once("..")
        .and_then(|(lo, hi)| Some((lo.parse().ok()?, hi.parse().ok()?)))
        .ok_or_else(|| {
            format!(
                "ADC range '{}' is not LO..HI in ticks (0..65535)",
                super::text::show_text(v, 30)
            )
        })
}

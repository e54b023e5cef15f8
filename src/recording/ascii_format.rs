//! The ASCII form's lines: the `#` header and one line per item, written and parsed.
//!
//! ```text
//! S <t_s> <seq> <v1> … <vN>          a sample, N = the header's channel count
//! T <t_s> <seq> <qw> <qx> <qy> <qz> <px> <py> <pz> <vx> <vy> <vz> <temp_c>
//!                                    its truth, on the line right after the sample
//! C <t_s> <command>                  NullStart|NullStop|Initialize|Feedback on|Feedback off|
//!                                    FeedbackToggle|NullToggle
//! G <t_s> <e> <n> <u> <accuracy_m> <satellites> <k>
//!                                    a GPS fix (`- - -` without a position), then k lines
//! M <sentence>                       its NMEA sentences, escaped
//! N <t_s> info|warn|error <text>     a note, escaped
//! ```
//!
//! Fields are separated by one space; numbers are in shortest round-trip form, so the lines
//! that start with `S ` load straight into numpy after their tag is cut off.

use super::header::{ReadingKind, RecordingHeader};
use super::names::{
    command_from_name, command_name, command_names, level_from_name, level_name, level_names,
    one_of,
};
use super::text::{escape_into, push_f64, show_text, unescape};
use crate::board::CHANNEL_COUNT;
use crate::geodesy::Geodetic;
use crate::sample::{GpsFix, RawSample, Reading, SiSample, SourceItem, Truth};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::fmt::Write;

/// First line of an ASCII recording.
pub(super) const MAGIC_LINE: &str = "# LCINSREC ascii";
/// Last line of the header; `#` lines after it are comments.
pub(super) const END_HEADER_LINE: &str = "# end_header";
/// Values after the tag on a truth line.
const TRUTH_FIELDS: usize = 13;

/// The file's first lines: magic, header, end marker, then comments naming the columns.
pub(super) fn header_lines(header: &RecordingHeader) -> String {
    let mut out = String::new();
    out.push_str(MAGIC_LINE);
    out.push('\n');
    for line in header.to_text().lines() {
        out.push_str("# ");
        out.push_str(line);
        out.push('\n');
    }
    out.push_str(END_HEADER_LINE);
    out.push('\n');
    // Writing to a String cannot fail.
    let _ = write!(out, "# S t_s seq");
    for ch in &header.channels {
        let _ = write!(out, " {}", ch.name);
    }
    out.push('\n');
    if header.truth {
        out.push_str("# T t_s seq qw qx qy qz px_m py_m pz_m vx_m_s vy_m_s vz_m_s temp_c\n");
    }
    out.push_str("# C t_s command | G t_s lat_deg lon_deg height_m accuracy_m satellites n_nmea\n");
    out.push_str("# M nmea_sentence (n_nmea lines after G) | N t_s info|warn|error text\n");
    out
}

fn push_vec3(out: &mut String, v: &Vector3<f64>) {
    for x in v.iter() {
        push_f64(out, *x);
    }
}

/// Append the item's line(s), each ending in `\n`. The item has been checked against the
/// header.
pub(super) fn push_item(out: &mut String, item: &SourceItem) {
    match item {
        SourceItem::Sample { reading, truth } => {
            out.push('S');
            push_f64(out, reading.t_s());
            let _ = write!(out, " {}", reading.seq());
            match reading {
                Reading::Ticks(r) => {
                    for t in r.ticks {
                        let _ = write!(out, " {t}");
                    }
                }
                Reading::Si(s) => {
                    push_vec3(out, &s.accel_body_m_s2);
                    push_vec3(out, &s.gyro_body_rad_s);
                    if let Some(m) = &s.mag_body_ut {
                        push_vec3(out, m);
                    }
                    if let Some(t) = s.temp_c {
                        push_f64(out, t);
                    }
                }
            }
            out.push('\n');
            if let Some(t) = truth {
                out.push('T');
                push_f64(out, reading.t_s());
                let _ = write!(out, " {}", reading.seq());
                let q = t.world_from_body.quaternion();
                for c in [q.w, q.i, q.j, q.k] {
                    push_f64(out, c);
                }
                push_vec3(out, &t.position_world_m);
                push_vec3(out, &t.velocity_world_m_s);
                push_f64(out, t.temp_c);
                out.push('\n');
            }
        }
        SourceItem::Command { t_s, command } => {
            out.push('C');
            push_f64(out, *t_s);
            let _ = writeln!(out, " {}", command_name(*command));
        }
        SourceItem::Gps(fix) => {
            out.push('G');
            push_f64(out, fix.t_s);
            match &fix.position {
                Some(p) => {
                    for v in [p.lat_deg, p.lon_deg, p.alt_m] {
                        push_f64(out, v);
                    }
                }
                None => out.push_str(" - - -"),
            }
            push_f64(out, fix.accuracy_m);
            let _ = writeln!(out, " {} {}", fix.satellites, fix.nmea.len());
            for s in &fix.nmea {
                out.push_str("M ");
                escape_into(out, s);
                out.push('\n');
            }
        }
        SourceItem::Note { t_s, level, text } => {
            out.push('N');
            push_f64(out, *t_s);
            let _ = write!(out, " {} ", level_name(*level));
            escape_into(out, text);
            out.push('\n');
        }
    }
}

/// One data line, parsed.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Line {
    Sample(Reading),
    Truth {
        t_s: f64,
        seq: u64,
        truth: Truth,
    },
    Item(SourceItem),
    /// A GPS fix without its sentences yet, and how many `M` lines follow.
    GpsHead(GpsFix, usize),
    Nmea(String),
}

/// The whitespace-separated fields after a line's tag, numbered from 2 (the tag is field 1)
/// for messages.
struct Fields<'a> {
    it: std::str::SplitAsciiWhitespace<'a>,
    next_number: usize,
}

impl<'a> Fields<'a> {
    fn new(rest: &'a str) -> Self {
        Self {
            it: rest.split_ascii_whitespace(),
            next_number: 2,
        }
    }

    fn next(&mut self) -> Result<(&'a str, usize), String> {
        let n = self.next_number;
        self.next_number += 1;
        self.it
            .next()
            .map(|f| (f, n))
            .ok_or_else(|| format!("field {n} is missing"))
    }

    fn f64(&mut self) -> Result<f64, String> {
        let (f, n) = self.next()?;
        f.parse()
            .map_err(|_| format!("'{}' is not a number (field {n})", show_text(f, 30)))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let (f, n) = self.next()?;
        f.parse()
            .map_err(|_| format!("'{}' is not {what} (field {n})", show_text(f, 30)))
    }

    fn vec3(&mut self) -> Result<Vector3<f64>, String> {
        Ok(Vector3::new(self.f64()?, self.f64()?, self.f64()?))
    }
}

/// Parse a data line (not a comment, not empty).
pub(super) fn parse_line(line: &str, kind: ReadingKind) -> Result<Line, String> {
    let (tag, rest) = line.split_once(' ').unwrap_or((line, ""));
    match tag {
        "S" => parse_sample(rest, kind),
        "T" => {
            let n = rest.split_ascii_whitespace().count();
            if n != TRUTH_FIELDS {
                return Err(format!(
                    "truth line has {n} fields, it needs {TRUTH_FIELDS} (t_s seq qw qx qy qz px \
                     py pz vx vy vz temp_c)"
                ));
            }
            let mut f = Fields::new(rest);
            let t_s = f.f64()?;
            let seq = f.u64("a record number")?;
            let q = Quaternion::new(f.f64()?, f.f64()?, f.f64()?, f.f64()?);
            let truth = Truth {
                world_from_body: UnitQuaternion::new_unchecked(q),
                position_world_m: f.vec3()?,
                velocity_world_m_s: f.vec3()?,
                temp_c: f.f64()?,
                // The simulator's sensor biases are not part of the format.
                sensor_bias: None,
            };
            Ok(Line::Truth { t_s, seq, truth })
        }
        "C" => {
            let (t, name) = rest.split_once(' ').unwrap_or((rest, ""));
            let t_s = Fields::new(t).f64()?;
            let command = command_from_name(name).ok_or_else(|| {
                format!(
                    "unknown command '{}' ({})",
                    show_text(name, 30),
                    one_of(&command_names())
                )
            })?;
            Ok(Line::Item(SourceItem::Command { t_s, command }))
        }
        "G" => {
            let n = rest.split_ascii_whitespace().count();
            if n != 7 {
                return Err(format!(
                    "GPS line has {n} fields, it needs 7 (t_s lat_deg lon_deg height_m \
                     accuracy_m satellites n_nmea)"
                ));
            }
            let mut f = Fields::new(rest);
            let t_s = f.f64()?;
            // Latitude, longitude, height; in a version-1 file east, north, up, which the
            // reader converts (`reader::V1Fixes`).
            let position = if rest.split_ascii_whitespace().nth(1) == Some("-") {
                for _ in 0..3 {
                    let (v, n) = f.next()?;
                    if v != "-" {
                        return Err(format!(
                            "'{}' (field {n}): a position without a fix is '- - -'",
                            show_text(v, 30)
                        ));
                    }
                }
                None
            } else {
                let v = f.vec3()?;
                Some(Geodetic {
                    lat_deg: v.x,
                    lon_deg: v.y,
                    alt_m: v.z,
                })
            };
            let accuracy_m = f.f64()?;
            let satellites = f.u64("a satellite count")?;
            let satellites = u32::try_from(satellites)
                .map_err(|_| format!("{satellites} satellites (field 7) is too many"))?;
            let count = f.u64("a sentence count")?;
            let count = u16::try_from(count)
                .map_err(|_| format!("{count} NMEA sentences (field 8): at most 65535"))?;
            let fix = GpsFix {
                t_s,
                position,
                accuracy_m,
                satellites,
                // The sentences are counted as they come; a garbage count allocates nothing.
                nmea: Vec::with_capacity(usize::from(count).min(8)),
            };
            Ok(Line::GpsHead(fix, usize::from(count)))
        }
        "M" => Ok(Line::Nmea(unescape(rest)?)),
        "N" => {
            let mut parts = rest.splitn(3, ' ');
            let t_s = Fields::new(parts.next().unwrap_or("")).f64()?;
            let name = parts.next().unwrap_or("");
            let level = level_from_name(name).ok_or_else(|| {
                format!(
                    "note level '{}' (field 3): {}",
                    show_text(name, 20),
                    one_of(&level_names())
                )
            })?;
            let text = unescape(parts.next().unwrap_or(""))?;
            Ok(Line::Item(SourceItem::Note { t_s, level, text }))
        }
        _ => Err(format!(
            "'{}' is not a recording line (S, T, C, G, M or N, then a space)",
            show_text(line, 40)
        )),
    }
}

fn parse_sample(rest: &str, kind: ReadingKind) -> Result<Line, String> {
    let expected = kind.channel_count();
    let n = rest.split_ascii_whitespace().count();
    if n != expected + 2 {
        let values = n.saturating_sub(2);
        return Err(format!(
            "sample has {values} value{}, the header lists {expected} channels",
            if values == 1 { "" } else { "s" }
        ));
    }
    let mut f = Fields::new(rest);
    let t_s = f.f64()?;
    let seq = f.u64("a record number")?;
    let reading = match kind {
        ReadingKind::Ticks => {
            let mut ticks = [0u16; CHANNEL_COUNT];
            for t in &mut ticks {
                let (v, n) = f.next()?;
                *t = v.parse().map_err(|_| {
                    format!(
                        "'{}' is not a tick count 0..65535 (field {n})",
                        show_text(v, 30)
                    )
                })?;
            }
            Reading::Ticks(RawSample { seq, t_s, ticks })
        }
        ReadingKind::Si { mag, temp } => Reading::Si(SiSample {
            seq,
            t_s,
            accel_body_m_s2: f.vec3()?,
            gyro_body_rad_s: f.vec3()?,
            mag_body_ut: if mag { Some(f.vec3()?) } else { None },
            temp_c: if temp { Some(f.f64()?) } else { None },
        }),
    };
    Ok(Line::Sample(reading))
}

//! The binary form's bytes: file header framing, block framing and one record of each kind,
//! all little-endian. docs/recording-format.md is the specification; this file is its implementation and
//! must agree with it byte for byte.
//!
//! A sample record stores its `seq` only when it is not the previous sample's + 1 within the
//! same block (a flag in the tag says which): records arrive in order with gaps only where the
//! source dropped some, so a 1 h, 500 Hz ticks recording is 23 bytes a sample, ~41 MB. The
//! rule is block-local so that every block decodes on its own after a damaged one.

use super::header::ReadingKind;
use super::names::{command_code, command_from_code, level_code, level_from_code};
use super::text::canonical;
use crate::board::CHANNEL_COUNT;
use crate::geodesy::Geodetic;
use crate::sample::{GpsFix, RawSample, Reading, SiSample, SourceItem, Truth};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// First bytes of a binary recording.
pub(super) const FILE_MAGIC: &[u8; 8] = b"LCINSREC";
/// magic (8) + version (2) + header text length (4).
pub(super) const FILE_PREAMBLE_BYTES: usize = 14;
/// The header text is a few dozen lines; a longer length field is damage.
pub(super) const MAX_HEADER_BYTES: u32 = 64 * 1024;

/// First bytes of every block. 0x89 (like PNG's) catches a transfer that strips the top bit.
pub(super) const BLOCK_SYNC: [u8; 4] = [0x89, b'L', b'C', b'B'];
/// sync (4) + payload length (4) + record count (4) + CRC (4).
pub(super) const BLOCK_HEADER_BYTES: usize = 16;
/// The reader's limit on a block's payload: a larger length field is damage, and nothing is
/// allocated for it. The writer's blocks are ~64 KiB (one record may exceed that, up to this).
pub(super) const MAX_BLOCK_PAYLOAD_BYTES: u32 = 16 * 1024 * 1024;

// Record tags: the low nibble is the kind, the high bits flags of a sample.
pub(super) const TAG_TICKS: u8 = 0x01;
pub(super) const TAG_SI: u8 = 0x02;
pub(super) const TAG_COMMAND: u8 = 0x03;
pub(super) const TAG_GPS: u8 = 0x04;
pub(super) const TAG_NOTE: u8 = 0x05;
/// Sample flag: no `seq` field, it is the previous sample's + 1.
pub(super) const FLAG_SEQ_NEXT: u8 = 0x10;
/// Sample flag: the simulation's truth follows the values.
pub(super) const FLAG_TRUTH: u8 = 0x20;

/// The CRC-32 (ISO-HDLC, as zlib and crc32fast compute it) of a block: its length and count
/// fields, then its payload.
pub(super) fn block_crc(len_and_count: &[u8], payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(len_and_count);
    h.update(payload);
    h.finalize()
}

/// Frame a block in place: `block` holds `BLOCK_HEADER_BYTES` placeholder bytes, then the
/// payload.
pub(super) fn seal_block(block: &mut [u8], records: u32) {
    let payload_len = (block.len() - BLOCK_HEADER_BYTES) as u32;
    block[0..4].copy_from_slice(&BLOCK_SYNC);
    block[4..8].copy_from_slice(&payload_len.to_le_bytes());
    block[8..12].copy_from_slice(&records.to_le_bytes());
    let crc = block_crc(&block[4..12], &block[BLOCK_HEADER_BYTES..]);
    block[12..16].copy_from_slice(&crc.to_le_bytes());
}

/// The file's first bytes: magic, version, the header text with its length and CRC.
pub(super) fn encode_file_header(version: u16, text: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(FILE_PREAMBLE_BYTES + text.len() + 4);
    out.extend_from_slice(FILE_MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    let crc = crc32fast::hash(&out[FILE_MAGIC.len()..]);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

fn put_f64(out: &mut Vec<u8>, v: f64) {
    out.extend_from_slice(&canonical(v).to_le_bytes());
}

fn put_vec3(out: &mut Vec<u8>, v: &Vector3<f64>) {
    for x in v.iter() {
        put_f64(out, *x);
    }
}

/// Append one record. The item has been checked against the header (`validate::check_item`);
/// `prev_seq` is the last sample's seq in this block (`None` at a block's start).
pub(super) fn encode_item(out: &mut Vec<u8>, item: &SourceItem, prev_seq: &mut Option<u64>) {
    match item {
        SourceItem::Sample { reading, truth } => {
            let seq = reading.seq();
            let implicit = prev_seq.and_then(|p| p.checked_add(1)) == Some(seq);
            *prev_seq = Some(seq);
            let mut tag = match reading {
                Reading::Ticks(_) => TAG_TICKS,
                Reading::Si(_) => TAG_SI,
            };
            if implicit {
                tag |= FLAG_SEQ_NEXT;
            }
            if truth.is_some() {
                tag |= FLAG_TRUTH;
            }
            out.push(tag);
            if !implicit {
                out.extend_from_slice(&seq.to_le_bytes());
            }
            put_f64(out, reading.t_s());
            match reading {
                Reading::Ticks(r) => {
                    for t in r.ticks {
                        out.extend_from_slice(&t.to_le_bytes());
                    }
                }
                Reading::Si(s) => {
                    put_vec3(out, &s.accel_body_m_s2);
                    put_vec3(out, &s.gyro_body_rad_s);
                    if let Some(m) = &s.mag_body_ut {
                        put_vec3(out, m);
                    }
                    if let Some(t) = s.temp_c {
                        put_f64(out, t);
                    }
                }
            }
            if let Some(t) = truth {
                let q = t.world_from_body.quaternion();
                for c in [q.w, q.i, q.j, q.k] {
                    put_f64(out, c);
                }
                put_vec3(out, &t.position_world_m);
                put_vec3(out, &t.velocity_world_m_s);
                put_f64(out, t.temp_c);
            }
        }
        SourceItem::Command { t_s, command } => {
            out.push(TAG_COMMAND);
            put_f64(out, *t_s);
            out.push(command_code(*command));
        }
        SourceItem::Gps(fix) => {
            out.push(TAG_GPS);
            put_f64(out, fix.t_s);
            match &fix.position {
                Some(p) => {
                    out.push(1);
                    for v in [p.lat_deg, p.lon_deg, p.alt_m] {
                        put_f64(out, v);
                    }
                }
                None => out.push(0),
            }
            put_f64(out, fix.accuracy_m);
            out.extend_from_slice(&fix.satellites.to_le_bytes());
            // Counts and lengths were checked to fit (`validate::check_item`).
            out.extend_from_slice(&(fix.nmea.len() as u16).to_le_bytes());
            for s in &fix.nmea {
                out.extend_from_slice(&(s.len() as u16).to_le_bytes());
                out.extend_from_slice(s.as_bytes());
            }
        }
        SourceItem::Note { t_s, level, text } => {
            out.push(TAG_NOTE);
            put_f64(out, *t_s);
            out.push(level_code(*level));
            out.extend_from_slice(&(text.len() as u32).to_le_bytes());
            out.extend_from_slice(text.as_bytes());
        }
    }
}

/// Reads fixed-size little-endian fields from a block's payload.
pub(super) struct Cursor<'a> {
    buf: &'a [u8],
    pub pos: usize,
}

/// Why a record in a block (whose CRC was right) cannot be decoded.
pub(super) type DecodeError = String;

impl<'a> Cursor<'a> {
    pub fn new(buf: &'a [u8], pos: usize) -> Self {
        Self { buf, pos }
    }

    fn bytes(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.pos.saturating_add(n);
        let s = self.buf.get(self.pos..end).ok_or_else(|| {
            format!(
                "record needs {n} more bytes, the block has {}",
                self.buf.len().saturating_sub(self.pos)
            )
        })?;
        self.pos = end;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(N)?);
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.array::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, DecodeError> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.array()?))
    }
    fn vec3(&mut self) -> Result<Vector3<f64>, DecodeError> {
        Ok(Vector3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn text(&mut self, len: usize, what: &str) -> Result<String, DecodeError> {
        let b = self.bytes(len)?;
        std::str::from_utf8(b)
            .map(str::to_owned)
            .map_err(|e| format!("{what} is not UTF-8 ({e})"))
    }
}

/// The common record — a ticks sample without truth — decoded into a small value, so that
/// the reader can build its item in place (an item is 200 bytes; copying it through the
/// general path's `Result` costs as much as decoding). `None` for any other record, or one
/// that does not fit: `decode_item` then decodes it, or says what is wrong.
#[inline]
pub(super) fn decode_plain_ticks(
    buf: &[u8],
    pos: usize,
    kind: ReadingKind,
    prev_seq: &mut Option<u64>,
) -> Option<(RawSample, usize)> {
    const VALUES: usize = 2 * CHANNEL_COUNT;
    let tag = *buf.get(pos)?;
    if kind != ReadingKind::Ticks || tag & !FLAG_SEQ_NEXT != TAG_TICKS {
        return None;
    }
    let (seq, at) = if tag & FLAG_SEQ_NEXT != 0 {
        (prev_seq.and_then(|p| p.checked_add(1))?, pos + 1)
    } else {
        let b = buf.get(pos + 1..pos + 9)?;
        (u64::from_le_bytes(b.try_into().ok()?), pos + 9)
    };
    let b = buf.get(at..at + 8 + VALUES)?;
    let t_s = f64::from_le_bytes(b[..8].try_into().ok()?);
    let mut ticks = [0u16; CHANNEL_COUNT];
    for (t, pair) in ticks.iter_mut().zip(b[8..].chunks_exact(2)) {
        *t = u16::from_le_bytes([pair[0], pair[1]]);
    }
    *prev_seq = Some(seq);
    Some((RawSample { seq, t_s, ticks }, at + 8 + VALUES))
}

/// Decode the record at the cursor. `kind` is the header's reading kind: a sample of the other
/// kind is an error, and SI samples have exactly the header's channels.
pub(super) fn decode_item(
    c: &mut Cursor<'_>,
    kind: ReadingKind,
    prev_seq: &mut Option<u64>,
) -> Result<SourceItem, DecodeError> {
    let tag = c.u8()?;
    match tag & 0x0f {
        TAG_TICKS | TAG_SI if tag & !(0x0f | FLAG_SEQ_NEXT | FLAG_TRUTH) == 0 => {
            decode_sample(c, tag, kind, prev_seq)
        }
        TAG_COMMAND if tag == TAG_COMMAND => {
            let t_s = c.f64()?;
            let code = c.u8()?;
            let command =
                command_from_code(code).ok_or_else(|| format!("unknown command code {code}"))?;
            Ok(SourceItem::Command { t_s, command })
        }
        TAG_GPS if tag == TAG_GPS => {
            let t_s = c.f64()?;
            // Latitude, longitude, height; in a version-1 file east, north, up, which the
            // reader converts (`reader::V1Fixes`).
            let position = match c.u8()? {
                0 => None,
                1 => {
                    let v = c.vec3()?;
                    Some(Geodetic {
                        lat_deg: v.x,
                        lon_deg: v.y,
                        alt_m: v.z,
                    })
                }
                other => return Err(format!("GPS position flag {other} (0 or 1)")),
            };
            let accuracy_m = c.f64()?;
            let satellites = c.u32()?;
            let count = c.u16()?;
            // Each sentence needs at least its length field: cap the allocation by the block.
            let mut nmea = Vec::with_capacity(usize::from(count).min(c.buf.len() / 2));
            for i in 0..count {
                let len = c.u16()?;
                nmea.push(c.text(usize::from(len), &format!("NMEA sentence {i}"))?);
            }
            Ok(SourceItem::Gps(Box::new(GpsFix {
                t_s,
                position,
                accuracy_m,
                satellites,
                nmea,
            })))
        }
        TAG_NOTE if tag == TAG_NOTE => {
            let t_s = c.f64()?;
            let code = c.u8()?;
            let level =
                level_from_code(code).ok_or_else(|| format!("unknown note level {code}"))?;
            let len = c.u32()?;
            let text = c.text(len as usize, "note text")?;
            Ok(SourceItem::Note { t_s, level, text })
        }
        _ => Err(format!("unknown record tag 0x{tag:02x}")),
    }
}

fn decode_sample(
    c: &mut Cursor<'_>,
    tag: u8,
    kind: ReadingKind,
    prev_seq: &mut Option<u64>,
) -> Result<SourceItem, DecodeError> {
    let seq = if tag & FLAG_SEQ_NEXT != 0 {
        prev_seq
            .and_then(|p| p.checked_add(1))
            .ok_or("sample says 'previous seq + 1' but is the block's first sample")?
    } else {
        c.u64()?
    };
    *prev_seq = Some(seq);
    let t_s = c.f64()?;
    let reading = match (tag & 0x0f, kind) {
        (TAG_TICKS, ReadingKind::Ticks) => {
            let b = c.bytes(2 * CHANNEL_COUNT)?;
            let mut ticks = [0u16; CHANNEL_COUNT];
            for (t, pair) in ticks.iter_mut().zip(b.chunks_exact(2)) {
                *t = u16::from_le_bytes([pair[0], pair[1]]);
            }
            Reading::Ticks(RawSample { seq, t_s, ticks })
        }
        (TAG_SI, ReadingKind::Si { mag, temp }) => Reading::Si(SiSample {
            seq,
            t_s,
            accel_body_m_s2: c.vec3()?,
            gyro_body_rad_s: c.vec3()?,
            mag_body_ut: if mag { Some(c.vec3()?) } else { None },
            temp_c: if temp { Some(c.f64()?) } else { None },
        }),
        (TAG_TICKS, _) => return Err("a ticks sample in an SI recording".to_owned()),
        _ => return Err("an SI sample in a ticks recording".to_owned()),
    };
    let truth = if tag & FLAG_TRUTH != 0 {
        let q = Quaternion::new(c.f64()?, c.f64()?, c.f64()?, c.f64()?);
        Some(Truth {
            // Stored as written: re-normalising would change the bits.
            world_from_body: UnitQuaternion::new_unchecked(q),
            position_world_m: c.vec3()?,
            velocity_world_m_s: c.vec3()?,
            temp_c: c.f64()?,
            // The simulator's sensor biases are not part of the format.
            sensor_bias: None,
        })
    } else {
        None
    };
    Ok(SourceItem::Sample { reading, truth })
}

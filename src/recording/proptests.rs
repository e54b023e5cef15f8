//! Property tests: thousands of generated recordings round-trip through both forms bit for
//! bit, and thousands of damaged, truncated or garbage files never panic the reader — they
//! give items (losing only the damaged blocks, each reported) or a clear error.

use super::tests::{
    blocks, fingerprints, items_without_notes_of, read_bytes, si_header, ticks_header, write_bytes,
};
use super::*;
use crate::output::EventLevel;
use crate::sample::{Command, GpsFix, RawSample, Reading, SiSample, SourceItem, Truth};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;
use proptest::test_runner::Config;
use strum::VariantArray;

/// Generated material, drawn from as the items are built. Proptest's own composite
/// strategies keep a shrink tree per value, which for thousands of recordings of dozens of
/// items costs far more than writing and reading them; plain words are cheap.
struct Words<'a> {
    words: &'a [u64],
    next: usize,
}

impl Words<'_> {
    fn word(&mut self) -> u64 {
        // Past the end: a fixed mix, so every recording is still complete.
        let w = self
            .words
            .get(self.next)
            .copied()
            .unwrap_or(0x9e37_79b9_7f4a_7c15);
        self.next += 1;
        w
    }

    fn below(&mut self, n: u64) -> u64 {
        self.word() % n
    }

    fn flag(&mut self) -> bool {
        self.word() & 1 == 1
    }

    /// Any f64 (NaN with any payload, ±inf, subnormals, -0.0), often an awkward one.
    fn value(&mut self) -> f64 {
        match self.below(8) {
            0 => 0.1 + 0.2,
            1 => 1e-300,
            2 => -0.0,
            3 => [
                f64::NAN,
                -f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                5e-324,
                f64::MAX,
            ][self.below(6) as usize],
            4 => (self.word() as i64 as f64) / 1e6,
            _ => f64::from_bits(self.word()),
        }
    }

    fn finite(&mut self) -> f64 {
        let v = self.value();
        if v.is_finite() { v } else { 0.1 + 0.2 }
    }

    fn vec3(&mut self) -> Vector3<f64> {
        Vector3::new(self.value(), self.value(), self.value())
    }

    /// Any text: control characters, line breaks, backslashes, any Unicode.
    fn text(&mut self) -> String {
        let n = self.below(10);
        (0..n)
            .map(|_| match self.below(4) {
                0 => [
                    '\\', '\n', '\r', ' ', 'u', '{', '}', '\t', '\u{0}', '\u{2028}',
                ][self.below(10) as usize],
                1 => char::from(b' ' + self.below(95) as u8),
                _ => char::from_u32(self.below(0x11_0000) as u32).unwrap_or('\u{fffd}'),
            })
            .collect()
    }

    fn truth(&mut self) -> Truth {
        Truth {
            sensor_bias: None,
            world_from_body: UnitQuaternion::new_unchecked(Quaternion::new(
                self.value(),
                self.value(),
                self.value(),
                self.value(),
            )),
            position_world_m: self.vec3(),
            velocity_world_m_s: self.vec3(),
            temp_c: self.value(),
        }
    }
}

fn header_from(w: &mut Words<'_>) -> RecordingHeader {
    let truth = w.flag();
    let mut h = if w.flag() {
        si_header(w.flag(), w.flag(), truth)
    } else {
        ticks_header(truth)
    };
    h.source = w.text();
    h.start_utc = w.text();
    h.rate_hz = if w.flag() {
        500.0
    } else {
        f64::from(w.below(1_000_000) as u32 + 1) / 7.0
    };
    h
}

/// Items that fit the header, with samples in time order.
fn items_from(w: &mut Words<'_>, header: &RecordingHeader, count: usize) -> Vec<SourceItem> {
    let mut t_s = (w.below(2000) as f64 - 1000.0) / 10.0;
    let mut seq = w.word();
    (0..count)
        .map(|_| match w.below(13) {
            0 => SourceItem::Command {
                t_s: w.finite(),
                command: {
                    let all: Vec<Command> = super::names::all_commands().collect();
                    all[w.below(all.len() as u64) as usize]
                },
            },
            1 => SourceItem::Gps(Box::new(GpsFix {
                t_s: w.finite(),
                position: if w.flag() {
                    let v = w.vec3();
                    Some(crate::geodesy::Geodetic {
                        lat_deg: v.x,
                        lon_deg: v.y,
                        alt_m: v.z,
                    })
                } else {
                    None
                },
                accuracy_m: w.value(),
                satellites: w.word() as u32,
                nmea: (0..w.below(3)).map(|_| w.text()).collect(),
            })),
            2 => SourceItem::Note {
                t_s: w.finite(),
                level: EventLevel::VARIANTS[w.below(EventLevel::VARIANTS.len() as u64) as usize],
                text: w.text(),
            },
            _ => {
                t_s += match w.below(5) {
                    0 => 0.0,
                    1 => 5e-324,
                    2 => 0.1 + 0.2,
                    _ => w.below(300) as f64 / 1000.0,
                };
                seq = match w.below(10) {
                    0 => w.word(),
                    1 => seq,
                    _ => seq.wrapping_add(1),
                };
                let reading = match header.reading {
                    ReadingKind::Ticks => Reading::Ticks(RawSample {
                        seq,
                        t_s,
                        ticks: std::array::from_fn(|_| match w.below(4) {
                            0 => u16::MAX,
                            1 => 0,
                            _ => w.word() as u16,
                        }),
                    }),
                    ReadingKind::Si { mag, temp } => Reading::Si(SiSample {
                        seq,
                        t_s,
                        accel_body_m_s2: w.vec3(),
                        gyro_body_rad_s: w.vec3(),
                        mag_body_ut: if mag { Some(w.vec3()) } else { None },
                        temp_c: if temp { Some(w.value()) } else { None },
                    }),
                };
                let truth = (header.truth && w.flag()).then(|| w.truth());
                SourceItem::Sample { reading, truth }
            }
        })
        .collect()
}

fn recording() -> impl Strategy<Value = (RecordingHeader, Vec<SourceItem>)> {
    (0..60usize, proptest::collection::vec(any::<u64>(), 0..800)).prop_map(|(count, words)| {
        let mut w = Words {
            words: &words,
            next: 0,
        };
        let h = header_from(&mut w);
        let items = items_from(&mut w, &h, count);
        (h, items)
    })
}

/// Ways to damage a file.
#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Overwrite(usize, Vec<u8>),
    Insert(usize, Vec<u8>),
    Remove(usize, usize),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let bytes = proptest::collection::vec(any::<u8>(), 1..24);
    prop_oneof![
        4 => (any::<usize>(), 0..8u8).prop_map(|(p, b)| Mutation::Flip(p, b)),
        2 => (any::<usize>(), bytes.clone()).prop_map(|(p, b)| Mutation::Overwrite(p, b)),
        1 => (any::<usize>(), bytes).prop_map(|(p, b)| Mutation::Insert(p, b)),
        1 => (any::<usize>(), 1..64usize).prop_map(|(p, n)| Mutation::Remove(p, n)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    if bytes.is_empty() {
        return;
    }
    let at = |p: usize, len: usize| p % len;
    match m {
        Mutation::Flip(p, bit) => {
            let i = at(*p, bytes.len());
            bytes[i] ^= 1 << bit;
        }
        Mutation::Overwrite(p, b) => {
            let i = at(*p, bytes.len());
            let n = b.len().min(bytes.len() - i);
            bytes[i..i + n].copy_from_slice(&b[..n]);
        }
        Mutation::Insert(p, b) => {
            let i = at(*p, bytes.len() + 1);
            bytes.splice(i..i, b.iter().copied());
        }
        Mutation::Remove(p, n) => {
            let i = at(*p, bytes.len());
            let end = (i + n).min(bytes.len());
            bytes.drain(i..end);
        }
        Mutation::Truncate(p) => {
            let i = at(*p, bytes.len() + 1);
            bytes.truncate(i);
        }
    }
}

/// Whether `part` is `whole` with some items left out (in order).
fn is_subsequence(part: &[String], whole: &[String]) -> bool {
    let mut it = whole.iter();
    part.iter().all(|p| it.any(|w| w == p))
}

const NAME: &str = "MUTATED.lcr";

// 5000 cases in all: under 2 s in release on one core, about 8 s in a debug build.
proptest! {
    #![proptest_config(Config { cases: 1200, ..Config::default() })]

    /// (a) Any items round-trip through the binary form, the ASCII form, and binary →
    /// ASCII → binary (which gives the same bytes).
    #[test]
    fn random_recordings_round_trip_through_both_forms((header, items) in recording()) {
        let expected = fingerprints(&items);
        let bin = write_bytes(&header, RecordingFormat::Binary, &items);
        let (h, back, diag) = read_bytes("rec.lcr", bin.clone()).unwrap();
        prop_assert_eq!(&h, &header);
        prop_assert_eq!(fingerprints(&back), expected.clone());
        prop_assert!(diag.is_clean());

        let txt = write_bytes(&header, RecordingFormat::Ascii, &items);
        let (h, back, diag) = read_bytes("rec.lca", txt).unwrap();
        prop_assert_eq!(&h, &header);
        prop_assert_eq!(fingerprints(&back), expected);
        prop_assert!(diag.is_clean());

        let again = write_bytes(&h, RecordingFormat::Binary, &back);
        prop_assert_eq!(again, bin);
    }
}

proptest! {
    #![proptest_config(Config { cases: 2000, ..Config::default() })]

    /// (b) A damaged binary file never panics the reader. It is read or refused with an
    /// error naming the file; if read, the items are the original ones with some left out,
    /// and every skipped region is reported in a note.
    #[test]
    fn damaged_binary_files_lose_only_what_is_damaged(
        (header, items) in recording(),
        mutations in proptest::collection::vec(mutation(), 1..4),
    ) {
        let mut bytes = write_bytes(&header, RecordingFormat::Binary, &items);
        for m in &mutations {
            apply(&mut bytes, m);
        }
        let len = bytes.len() as u64;
        match read_bytes(NAME, bytes) {
            Ok((_, back, diag)) => {
                let data = items_without_notes_of(NAME, &back);
                prop_assert!(is_subsequence(&fingerprints(&data), &fingerprints(&items)));
                prop_assert_eq!(diag.notes_added as usize, back.len() - data.len());
                prop_assert!(diag.notes_added as usize >= diag.damaged.len());
                prop_assert!(diag.bytes_skipped <= len);
            }
            Err(e) => prop_assert!(format!("{e:#}").starts_with(NAME), "{e:#}"),
        }
    }

}

proptest! {
    #![proptest_config(Config { cases: 800, ..Config::default() })]

    /// (b) A file cut anywhere after its header gives exactly the items of its complete
    /// blocks, and says where it was cut.
    #[test]
    fn truncated_binary_files_give_their_complete_blocks(
        (header, items) in recording(),
        cut in any::<usize>(),
    ) {
        let bytes = write_bytes(&header, RecordingFormat::Binary, &items);
        let b = blocks(&bytes);
        let data_start = b.first().map_or(bytes.len(), |(at, _, _)| *at);
        let cut = data_start + cut % (bytes.len() - data_start + 1);
        let complete: Vec<_> = b.iter().filter(|(at, len, _)| at + 16 + len <= cut).collect();
        let kept: usize = complete.iter().map(|(_, _, n)| *n as usize).sum();
        let boundary = complete.last().map_or(data_start, |(at, len, _)| at + 16 + len);
        let (_, back, diag) = read_bytes(NAME, bytes[..cut].to_vec()).unwrap();
        let data = items_without_notes_of(NAME, &back);
        prop_assert_eq!(fingerprints(&data), fingerprints(&items[..kept]));
        if cut == boundary {
            prop_assert!(diag.is_clean());
        } else {
            prop_assert_eq!(diag.truncated_at_byte, Some(boundary as u64));
            prop_assert_eq!(back.len(), data.len() + 1);
        }
    }

}

proptest! {
    #![proptest_config(Config { cases: 1000, ..Config::default() })]

    /// (c) Damaged ASCII files and garbage text never panic the reader.
    #[test]
    fn damaged_ascii_files_and_garbage_never_panic(
        (header, items) in recording(),
        mutations in proptest::collection::vec(mutation(), 1..4),
        garbage in proptest::collection::vec("\\PC{0,12}|[SCGMNT#] [0-9a-z. -]{0,20}", 0..6),
        keep_header in any::<bool>(),
    ) {
        let mut bytes = write_bytes(&header, RecordingFormat::Ascii, &items);
        for m in &mutations {
            apply(&mut bytes, m);
        }
        let _ = read_bytes("MUTATED.lca", bytes);

        let mut text = if keep_header {
            String::from_utf8(write_bytes(&header, RecordingFormat::Ascii, &[])).unwrap()
        } else {
            String::new()
        };
        for g in &garbage {
            text.push_str(g);
            text.push('\n');
        }
        match read_bytes("GARBAGE.lca", text.into_bytes()) {
            Ok(_) => {}
            Err(e) => prop_assert!(format!("{e:#}").starts_with("GARBAGE.lca"), "{e:#}"),
        }
    }
}

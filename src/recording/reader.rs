//! `RecordingReader`: opens either form (told apart by the first bytes), hands out the items
//! in order, and keeps count of what it had to skip.
//!
//! Every item read obeys the rules the writer enforces (`validate`): it fits the header (no
//! truth in a `truth = no` recording), its time is finite, samples are in time order. A file
//! that breaks them was edited or written elsewhere, and reading it is an error with the
//! position — so that whatever is read can be written again (converted) unchanged.
//!
//! Skipped data is never silent: each damaged region or truncated tail is counted in
//! `diagnostics()` and also delivered in the item stream, where it happened, as a
//! `SourceItem::Note` at level Warn (at the sensor time of the last sample before it), so it
//! lands in the replay's event log.

use super::RecordingFormat;
use super::ascii_read::AsciiReader;
use super::binary_format::FILE_MAGIC;
use super::header::{ReadingKind, RecordingHeader};
use super::text::show_bytes;
use super::validate::{TimeOrder, check_item, describe};
use super::{ascii_format, binary_read::BinaryReader};
use crate::output::EventLevel;
use crate::sample::SourceItem;
use anyhow::{Context, Result, anyhow, bail};
use std::fs::File;
use std::io::{BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

/// Read buffer: several blocks, so that a block's payload is one copy out of it.
const READ_BUFFER_BYTES: usize = 256 * 1024;

/// What the readers read from: a file, or bytes in memory.
pub(super) trait ReadSeek: Read + Seek + Send {}
impl<T: Read + Seek + Send> ReadSeek for T {}

/// Where an item is, for messages: a byte offset (binary) or a line number (ASCII).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Position {
    Byte(u64),
    Line(u64),
}

/// Where the item a form's reader returned comes from.
pub(super) enum Origin {
    /// A record at this place in the file.
    Record(Position),
    /// A Warn note of the reader's about skipped data (already counted in the diagnostics);
    /// `RecordingReader` gives it its time.
    ReaderNote,
}

/// The reader's note about skipped data, as an item.
pub(super) fn reader_note(origin: &mut Origin, text: String) -> Option<SourceItem> {
    *origin = Origin::ReaderNote;
    Some(SourceItem::Note {
        t_s: 0.0,
        level: EventLevel::Warn,
        text,
    })
}

/// A stretch of a binary file that was skipped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DamagedRegion {
    /// Where the damaged block (or record) starts.
    pub at_byte: u64,
    pub bytes: u64,
    pub reason: String,
}

/// What a reader had to skip, and what it read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadDiagnostics {
    /// Items delivered, including the reader's own notes.
    pub items: u64,
    pub samples: u64,
    /// Notes the reader added about skipped data.
    pub notes_added: u64,
    /// Damaged regions skipped (binary form), in file order.
    pub damaged: Vec<DamagedRegion>,
    /// All bytes skipped: damaged regions and the truncated tail.
    pub bytes_skipped: u64,
    /// Where the incomplete tail a stopped writer left starts, if the file has one.
    pub truncated_at_byte: Option<u64>,
}

impl ReadDiagnostics {
    pub(super) fn add_damage(&mut self, region: DamagedRegion) {
        self.bytes_skipped += region.bytes;
        self.damaged.push(region);
    }

    /// Whether everything in the file was read.
    pub fn is_clean(&self) -> bool {
        self.bytes_skipped == 0 && self.damaged.is_empty() && self.truncated_at_byte.is_none()
    }
}

// One reader per file: the size difference costs nothing, boxing would cost an indirection
// on every item.
#[allow(clippy::large_enum_variant)]
enum Inner {
    Binary(BinaryReader),
    Ascii(AsciiReader),
}

/// Reads a recording of either form.
pub struct RecordingReader {
    name: String,
    header: RecordingHeader,
    format: RecordingFormat,
    version: u16,
    inner: Inner,
    diag: ReadDiagnostics,
    order: TimeOrder,
    last_sample_t_s: f64,
    /// After an error, the reader repeats it rather than carry on from an unknown state.
    failed: Option<String>,
    file_len: u64,
    data_start: u64,
    last_was_reader_note: bool,
    /// A version-1 file's fixes, converted as they come.
    v1: super::v1::V1Fixes,
    /// An item to return before reading on (a fix held back behind its note).
    pending: Option<SourceItem>,
}

impl RecordingReader {
    /// Open a recording file; its form is told by its first bytes, not its name.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        if path.is_dir() {
            bail!("{name} is a directory, not a recording");
        }
        let file = File::open(path).with_context(|| format!("{name}: cannot open"))?;
        let len = file
            .metadata()
            .with_context(|| format!("{name}: cannot read its size"))?
            .len();
        Self::from_source(name, Box::new(file), len)
    }

    /// Read a recording held in memory; `name` stands for the file in messages.
    pub fn from_bytes(name: &str, bytes: Vec<u8>) -> Result<Self> {
        let len = bytes.len() as u64;
        Self::from_source(name.to_owned(), Box::new(Cursor::new(bytes)), len)
    }

    fn from_source(name: String, src: Box<dyn ReadSeek>, file_len: u64) -> Result<Self> {
        let mut src = BufReader::with_capacity(READ_BUFFER_BYTES, src);
        let mut head = Vec::with_capacity(16);
        (&mut src)
            .take(16)
            .read_to_end(&mut head)
            .with_context(|| format!("{name}: byte 0: cannot read"))?;
        src.seek(SeekFrom::Start(0))
            .with_context(|| format!("{name}: byte 0: cannot seek"))?;
        let ascii_magic = ascii_format::MAGIC_LINE.as_bytes();
        let ascii_prefix = &ascii_magic[..10]; // "# LCINSREC"
        let (inner, header, format, version, data_start) = if head.starts_with(FILE_MAGIC) {
            let (r, header, version) = BinaryReader::open(&name, src, file_len)?;
            let start = r.data_start();
            (
                Inner::Binary(r),
                header,
                RecordingFormat::Binary,
                version,
                start,
            )
        } else if head.starts_with(ascii_prefix) {
            let (r, header, version) = AsciiReader::open(&name, src, file_len)?;
            (Inner::Ascii(r), header, RecordingFormat::Ascii, version, 0)
        } else if head.is_empty() {
            bail!("{name}: byte 0: the file is empty, not a lowcost-ins recording");
        } else if FILE_MAGIC.starts_with(&head) || ascii_prefix.starts_with(&head) {
            bail!(
                "{name}: byte {}: truncated header: the file ends after {} bytes",
                head.len(),
                head.len()
            );
        } else {
            bail!(
                "{name}: byte 0: not a lowcost-ins recording (it starts with \"{}\", a \
                 recording with \"LCINSREC\" or \"# LCINSREC\")",
                show_bytes(&head, 8)
            );
        };
        let truth = header.truth;
        Ok(Self {
            name,
            header,
            format,
            version,
            inner,
            diag: ReadDiagnostics::default(),
            order: TimeOrder::default(),
            last_sample_t_s: 0.0,
            failed: None,
            file_len,
            data_start,
            last_was_reader_note: false,
            v1: super::v1::V1Fixes::new(truth),
            pending: None,
        })
    }

    pub fn header(&self) -> &RecordingHeader {
        &self.header
    }

    pub fn format(&self) -> RecordingFormat {
        self.format
    }

    /// The format version the file declares.
    pub fn format_version(&self) -> u16 {
        self.version
    }

    /// The file, as named in messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn diagnostics(&self) -> &ReadDiagnostics {
        &self.diag
    }

    /// Samples in the file, estimated from its size as if every record were a sample (with
    /// truth if the header allows it), for progress; `None` for the ASCII form.
    pub fn expected_samples(&self) -> Option<u64> {
        if self.format != RecordingFormat::Binary {
            return None;
        }
        // A sample with an implicit seq: tag + t_s + values (+ truth).
        let values = match self.header.reading {
            ReadingKind::Ticks => 2 * self.header.reading.channel_count() as u64,
            ReadingKind::Si { .. } => 8 * self.header.reading.channel_count() as u64,
        };
        let truth = if self.header.truth { 11 * 8 } else { 0 };
        let per_sample = 1 + 8 + values + truth;
        Some(self.file_len.saturating_sub(self.data_start) / per_sample)
    }

    /// Whether the last item was a note of the reader's own (damage found now), not one read
    /// from the file.
    pub fn made_last_note(&self) -> bool {
        self.last_was_reader_note
    }

    /// The next item; `Ok(None)` at the end. Damage that can be skipped comes as a Warn note;
    /// anything else is an error naming the file and the byte or line, and the reader stays
    /// failed (it repeats the error).
    pub fn next_item(&mut self) -> Result<Option<SourceItem>> {
        if let Some(msg) = &self.failed {
            return Err(anyhow!("{msg}"));
        }
        if let Some(item) = self.pending.take() {
            return Ok(Some(item));
        }
        // The item is built in place and only checked by reference: a sample record is a
        // few dozen bytes and an item over 200, so copies of it would cost more than decoding.
        let mut origin = Origin::ReaderNote;
        self.last_was_reader_note = false;
        let mut next = match &mut self.inner {
            Inner::Binary(r) => r.next(&mut self.diag, &mut origin),
            Inner::Ascii(r) => r.next(&mut self.diag, &mut origin),
        };
        let failure = match (&mut next, origin) {
            (Ok(Some(item)), Origin::Record(at)) => match check_item(&self.header, item)
                .map_err(|m| format!("{} {m}", describe(item)))
                .and_then(|()| self.order.check(item))
            {
                Ok(()) => {
                    if let SourceItem::Sample { reading, .. } = item {
                        self.last_sample_t_s = reading.t_s();
                        self.diag.samples += 1;
                    }
                    self.diag.items += 1;
                    None
                }
                Err(m) => Some(match at {
                    Position::Byte(b) => format!("{}: byte {b}: {m}", self.name),
                    Position::Line(l) => format!("{}:{l}: {m}", self.name),
                }),
            },
            (Ok(Some(item)), Origin::ReaderNote) => {
                if let SourceItem::Note { t_s, .. } = item {
                    *t_s = self.last_sample_t_s;
                }
                self.diag.notes_added += 1;
                self.diag.items += 1;
                self.last_was_reader_note = true;
                None
            }
            (Ok(None), _) => None,
            (Err(e), _) => Some(format!("{e:#}")),
        };
        if let Some(msg) = failure {
            self.failed = Some(msg.clone());
            if next.is_ok() {
                next = Err(anyhow!(msg));
            }
        }
        if self.version == 1
            && let Ok(Some(SourceItem::Gps(fix))) = &mut next
            && let Some(text) = self.v1.upgrade(fix)
        {
            // The note first, at the last sample's time (before the fix's), then the fix.
            let note = SourceItem::Note {
                t_s: self.last_sample_t_s,
                level: EventLevel::Warn,
                text,
            };
            self.pending = std::mem::replace(&mut next, Ok(Some(note))).ok().flatten();
            self.diag.notes_added += 1;
            self.diag.items += 1;
        }
        next
    }
}

impl std::fmt::Debug for RecordingReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingReader")
            .field("name", &self.name)
            .field("format", &self.format)
            .field("header", &self.header)
            .field("diagnostics", &self.diag)
            .finish_non_exhaustive()
    }
}

/// The items, until the end or the first error (after which it ends).
impl Iterator for RecordingReader {
    type Item = Result<SourceItem>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed.is_some() {
            return None;
        }
        self.next_item().transpose()
    }
}

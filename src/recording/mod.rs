//! Raw recordings: any source's items on disk, to replay navigation offline.
//!
//! This follows the seed's MajorScan program, which stored the raw 12-bit ticks together with
//! the sampling parameters so that a run could be navigated again later with other settings.
//! Ours stores every `SourceItem` — samples in ticks or SI (with the simulation's truth, if
//! any), commands, GPS fixes with their NMEA sentences, notes — behind a header that says
//! what the values are: sample rate, start time, source, board description, and per channel
//! the unit, the gain (SI per tick), the zero in ticks and the converter's range.
//!
//! Two forms, which convert into each other without loss (`f64` bit for bit):
//! - **binary** (`.lcr`): compact little-endian records in CRC-checked blocks; a damaged
//!   block is skipped and reported, the blocks around it are read;
//! - **ASCII** (`.lca`, or `.txt`): the same header as `#` lines, one line per item, readable
//!   and easy to load in numpy.
//!
//! docs/recording-format.md specifies both, byte for byte. Bad input never panics and is never lost
//! silently: what cannot be read is an error naming the file and the byte or line, and what
//! can be skipped is skipped, counted in the reader's diagnostics and reported as a Warn note
//! in the item stream.

mod ascii_format;
mod ascii_read;
mod binary_format;
mod binary_read;
mod convert;
mod header;
mod names;
mod reader;
mod source;
mod tee;
mod text;
mod v1;
mod validate;
mod writer;

#[cfg(test)]
mod proptests;
#[cfg(test)]
mod tests;

pub use convert::{ConvertSummary, convert, convert_to};
pub use header::{
    BoardRef, ChannelInfo, HeaderProblem, MAX_CHANNELS, ReadingKind, RecordingHeader, fnv1a64,
    si_channels,
};
pub use reader::{DamagedRegion, ReadDiagnostics, RecordingReader};
pub use source::ReplaySource;
pub use tee::{RecordingTee, header_for, utc_now_iso8601};
pub use writer::{BLOCK_MAX_RECORDS, BLOCK_MAX_SPAN_S, BLOCK_TARGET_BYTES, RecordingWriter};

/// A live device's raw recording is the only copy of what it recorded: it is never written
/// over an existing file. (A simulated run can be made again from its seed, and replaces its
/// file as any output does.)
pub fn check_live_target(path: &std::path::Path) -> anyhow::Result<()> {
    if path.is_file() {
        anyhow::bail!(
            "{} exists: a recording of a live device may be the only copy of its data, so it is \
             not written over; remove the file or choose another name",
            path.display()
        );
    }
    Ok(())
}

/// Whether a file starts as a raw recording of this program does (binary or ASCII form): for
/// telling a user who hands one to `import` that `replay` reads it.
pub fn looks_like_recording(path: &std::path::Path) -> bool {
    use std::io::Read as _;
    let mut head = [0u8; 16];
    let Ok(n) = std::fs::File::open(path).and_then(|mut f| f.read(&mut head)) else {
        return false;
    };
    let head = &head[..n];
    head.starts_with(binary_format::FILE_MAGIC)
        || head.starts_with(ascii_format::MAGIC_LINE.as_bytes())
}

use anyhow::{Result, bail};
use std::path::Path;

/// The format version this program writes, and the newest it reads.
/// Version 2: a GPS fix's position is latitude, longitude and height (version 1: east, north,
/// up about the source's own origin; read and converted, see `v1`).
pub const FORMAT_VERSION: u16 = 2;

/// Extension of the binary form.
pub const BINARY_EXTENSION: &str = "lcr";
/// Extension of the ASCII form (`.txt` is read as ASCII too).
pub const ASCII_EXTENSION: &str = "lca";

/// Which form a recording is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordingFormat {
    Binary,
    Ascii,
}

impl RecordingFormat {
    /// The form a file name asks for: `.lcr` binary, `.lca` or `.txt` ASCII (any case).
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some(BINARY_EXTENSION) => Ok(RecordingFormat::Binary),
            Some(ASCII_EXTENSION | "txt") => Ok(RecordingFormat::Ascii),
            _ => bail!(
                "{}: a recording is named .{BINARY_EXTENSION} (binary) or .{ASCII_EXTENSION} \
                 or .txt (ASCII)",
                path.display()
            ),
        }
    }

    /// The usual extension.
    pub fn extension(self) -> &'static str {
        match self {
            RecordingFormat::Binary => BINARY_EXTENSION,
            RecordingFormat::Ascii => ASCII_EXTENSION,
        }
    }

    /// `binary` or `ASCII`, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            RecordingFormat::Binary => "binary",
            RecordingFormat::Ascii => "ASCII",
        }
    }
}

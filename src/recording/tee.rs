//! `--record FILE`: a source whose items are also written to a raw recording on their way to
//! the navigation, so a session can be replayed later exactly as it ran (the seed recorded
//! with MajorScan and navigated afterwards; here both happen at once).
//!
//! The writer runs on the acquisition thread, behind the source; a live source reads its
//! device on threads of its own, so the disk never holds the device up. Every block is
//! complete on disk within half a second of sensor time, and the recording is finished when
//! the source ends, fails or is dropped (Ctrl-C, a device that went away): what was received
//! stays readable.

use super::header::{BoardRef, ChannelInfo, ReadingKind, RecordingHeader, si_channels};
use super::writer::RecordingWriter;
use crate::board::{BoardDescription, CHANNELS, Channel};
use crate::sample::SourceItem;
use crate::source::{Source, forward_source_info};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The header of a recording of `source`, made with `board` (whose TOML text is `board_toml`).
pub fn header_for(
    source: &dyn Source,
    board: &BoardDescription,
    board_toml: &str,
) -> RecordingHeader {
    let raw = source.raw_channels();
    let (reading, channels) = if raw.ticks {
        let spec = &board.spec;
        let max = spec.adc.max_ticks();
        let wp = spec.working_point_ticks();
        let channels = CHANNELS
            .iter()
            .map(|&ch| {
                let gain = spec.si_per_tick(ch);
                // The ticks at which the physical value is zero (the chain is linear).
                let zero = wp - spec.ticks_to_si(ch, wp) / gain;
                ChannelInfo::ticks(ch.name(), unit_of(ch), gain, zero, (0, max))
            })
            .collect();
        (ReadingKind::Ticks, channels)
    } else {
        let (mag, temp) = (raw.magnetometer, raw.temperature);
        (ReadingKind::Si { mag, temp }, si_channels(mag, temp))
    };
    RecordingHeader {
        rate_hz: source.rate_hz(),
        start_utc: utc_now_iso8601(),
        source: source.describe(),
        // The board's description, without its calibration tables: the ticks depend on the
        // board, not on what was fitted for it (for a board file without them, the hash of
        // the whole text, as before).
        board: raw.ticks.then(|| BoardRef {
            name: board.name.clone(),
            toml_hash: crate::board::calibration::description_hash(board_toml),
        }),
        reading,
        channels,
        truth: source.has_truth(),
        site: source.site(),
    }
}

fn unit_of(ch: Channel) -> &'static str {
    match ch {
        Channel::Ax | Channel::Ay | Channel::Az => "m/s²",
        Channel::Wx | Channel::Wy | Channel::Wz => "rad/s",
        Channel::Temp => "°C",
    }
}

/// Now, as `YYYY-MM-DDThh:mm:ssZ` (the civil-from-days algorithm of H. Hinnant's date library,
/// to avoid a calendar dependency for one timestamp).
pub fn utc_now_iso8601() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// A source that also records everything it delivers.
pub struct RecordingTee {
    inner: Box<dyn Source>,
    writer: Option<RecordingWriter>,
    path: PathBuf,
}

impl RecordingTee {
    /// Start recording `inner` to `path` (binary `.lcr`, or ASCII `.lca`/`.txt`).
    pub fn create(
        inner: Box<dyn Source>,
        path: &Path,
        board: &BoardDescription,
        board_toml: &str,
    ) -> Result<Self> {
        let header = header_for(inner.as_ref(), board, board_toml);
        let writer = RecordingWriter::create_for_path(path, &header)
            .context("starting the raw recording (--record)")?;
        Ok(Self {
            inner,
            writer: Some(writer),
            path: path.to_path_buf(),
        })
    }

    fn finish(&mut self) -> Result<()> {
        match self.writer.take() {
            Some(w) => w
                .finish()
                .map(|_| ())
                .with_context(|| format!("finishing the raw recording {}", self.path.display())),
            None => Ok(()),
        }
    }
}

impl Source for RecordingTee {
    fn describe(&self) -> String {
        self.inner.describe()
    }
    forward_source_info!(inner);

    fn next_item(&mut self) -> Result<Option<SourceItem>> {
        match self.inner.next_item() {
            Ok(Some(item)) => {
                if let Some(w) = &mut self.writer {
                    w.write(&item).with_context(|| {
                        format!("writing the raw recording {}", self.path.display())
                    })?;
                }
                Ok(Some(item))
            }
            Ok(None) => {
                self.finish()?;
                Ok(None)
            }
            Err(e) => {
                // The source failed (a device went away): keep what was recorded.
                if let Err(f) = self.finish() {
                    return Err(e.context(format!("{f:#}")));
                }
                Err(e)
            }
        }
    }
}

impl Drop for RecordingTee {
    fn drop(&mut self) {
        // Stopped early (Ctrl-C, q, an error downstream): finish the blocks in hand.
        let _ = self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timestamp_is_iso_8601_utc() {
        let t = utc_now_iso8601();
        assert_eq!(t.len(), 20, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z') && t.as_bytes()[10] == b'T');
    }
}

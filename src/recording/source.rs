//! `ReplaySource`: a recording played back as a source, so that navigation runs offline on
//! exactly what was recorded — the use MajorScan's files had in the seed.

use super::header::{ReadingKind, RecordingHeader};
use super::reader::RecordingReader;
use super::text::escape;
use crate::sample::RawChannels;
use crate::sample::SourceItem;
use crate::source::{Delivery, Source};
use anyhow::Result;
use std::path::Path;

/// Replays a recording file, item by item, as fast as the consumer takes them.
pub struct ReplaySource {
    reader: RecordingReader,
    description: String,
}

impl ReplaySource {
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Ok(Self::new(RecordingReader::open(path)?))
    }

    pub fn new(reader: RecordingReader) -> Self {
        // Escaped: the description is one line in the event log.
        let description = format!(
            "replay of {} ({}, {} Hz, {}): {}",
            reader.name(),
            reader.format().describe(),
            reader.header().rate_hz,
            reader.header().reading.as_text(),
            escape(&reader.header().source)
        );
        Self {
            reader,
            description,
        }
    }

    pub fn header(&self) -> &RecordingHeader {
        self.reader.header()
    }

    /// The reader, for its diagnostics.
    pub fn reader(&self) -> &RecordingReader {
        &self.reader
    }
}

impl Source for ReplaySource {
    fn describe(&self) -> String {
        self.description.clone()
    }

    /// A file can wait: nothing is dropped and a replay is reproducible.
    fn delivery(&self) -> Delivery {
        Delivery::Lossless
    }

    fn rate_hz(&self) -> f64 {
        self.reader.header().rate_hz
    }

    fn expected_samples(&self) -> Option<u64> {
        self.reader.expected_samples()
    }

    fn raw_channels(&self) -> RawChannels {
        match self.reader.header().reading {
            ReadingKind::Ticks => RawChannels::SEED_BOARD,
            ReadingKind::Si { mag, temp } => RawChannels {
                ticks: false,
                temperature: temp,
                magnetometer: mag,
            },
        }
    }

    fn has_truth(&self) -> bool {
        self.reader.header().truth
    }

    /// The site the recorded source named (a simulation's): the replay turns with the same
    /// Earth as the run it repeats.
    fn site(&self) -> crate::source::Site {
        self.reader.header().site
    }

    fn next_item(&mut self) -> Result<Option<SourceItem>> {
        // A note in the file was made when it was recorded (a skipped line of the original
        // log, a device message): say so, so it is not taken for news about this replay. The
        // reader's own notes (damage it found now) are not in the file and come unmarked.
        Ok(self.reader.next_item()?.map(|item| match item {
            SourceItem::Note { t_s, level, text } if !self.reader.made_last_note() => {
                SourceItem::Note {
                    t_s,
                    level,
                    text: format!("(recorded) {text}"),
                }
            }
            other => other,
        }))
    }
}

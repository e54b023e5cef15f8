//! Bytes from a port → text lines, robustly. A line ends at `\n`, `\r\n` or a lone `\r` (some
//! firmware ends lines with `\r` only); what cannot be a good line is discarded and said so,
//! never passed on half:
//! - the first fragment, when the device was already talking as the port opened (it is the
//!   tail of a line whose start we missed; at most one line is lost this way). A device that
//!   was silent for a read timeout after the port opened (an Arduino that the opening reset,
//!   a GPS between two bursts) starts at a line start: then nothing is discarded, so a header
//!   line is not lost;
//! - a line longer than [`MAX_LINE_BYTES`] (garbage at a wrong baud rate rarely has line
//!   ends): reported each time another `MAX_LINE_BYTES` have come without one;
//! - a line that is not UTF-8;
//! - the unterminated rest when the stream ends (the device was cut off mid-line).
//!
//! Empty lines are ignored (counted only). [`LineReader`] works over any [`std::io::Read`];
//! a read timeout comes back as [`LineEvent::TimedOut`] so the caller can look at its clock
//! and stop flag.

use std::io::{self, ErrorKind, Read};

/// The longest line kept, bytes (without its end): the port rule (see
/// [`PORT_LINE_MAX_BYTES`](crate::source::common::PORT_LINE_MAX_BYTES) for its reason).
pub use crate::source::common::PORT_LINE_MAX_BYTES as MAX_LINE_BYTES;
/// Bytes asked for per read.
const READ_CHUNK_BYTES: usize = 4096;

/// Whether the first fragment before a line end is trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirstLine {
    /// A port opened while the device talks: the first fragment is a line's tail.
    Discard,
    /// A stream that starts at a line start (a file, a test).
    Keep,
}

/// Why bytes were thrown away.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Discard {
    /// The fragment before the first line end.
    PartialFirst {
        bytes: usize,
    },
    /// `MAX_LINE_BYTES` (more) without a line end.
    Overlong {
        bytes: usize,
    },
    InvalidUtf8 {
        bytes: usize,
    },
    /// A line without its end when the stream ended.
    Unterminated {
        bytes: usize,
    },
}

impl Discard {
    pub fn describe(&self) -> String {
        match *self {
            Discard::PartialFirst { bytes } => {
                format!("the first {bytes} bytes (the device was already sending: a partial line)")
            }
            Discard::Overlong { bytes } => {
                format!("{bytes} bytes without a line end (longer than {MAX_LINE_BYTES})")
            }
            Discard::InvalidUtf8 { bytes } => format!("a line of {bytes} bytes that is not UTF-8"),
            Discard::Unterminated { bytes } => {
                format!("{bytes} bytes of an unfinished line at the end of the data")
            }
        }
    }
}

/// What one call of [`LineReader::next_event`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LineEvent {
    /// A complete line, without its end.
    Line(String),
    Discarded(Discard),
    /// The read timed out with no complete line.
    TimedOut,
    /// The stream ended (read returned 0 bytes).
    End,
}

/// What a reader threw away, and how much it read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LineCounts {
    pub bytes: u64,
    pub lines: u64,
    pub empty_lines: u64,
    pub partial_first: u64,
    pub overlong: u64,
    pub invalid_utf8: u64,
    pub unterminated: u64,
}

/// Splits a byte stream into lines.
pub struct LineReader<R> {
    inner: R,
    chunk: Vec<u8>,
    /// Unprocessed bytes of `chunk`: `chunk[pos..filled]`.
    pos: usize,
    filled: usize,
    line: Vec<u8>,
    /// Still before the first line end, and its fragment is to be discarded.
    discard_first: bool,
    /// In an overlong line: bytes are dropped until its end.
    skipping: bool,
    /// The previous byte was `\r` (so a `\n` now is the same line end).
    after_cr: bool,
    ended: bool,
    counts: LineCounts,
}

impl<R: Read> LineReader<R> {
    pub fn new(inner: R, first: FirstLine) -> Self {
        Self {
            inner,
            chunk: vec![0; READ_CHUNK_BYTES],
            pos: 0,
            filled: 0,
            line: Vec::with_capacity(256),
            discard_first: first == FirstLine::Discard,
            skipping: false,
            after_cr: false,
            ended: false,
            counts: LineCounts::default(),
        }
    }

    pub fn counts(&self) -> LineCounts {
        self.counts
    }

    /// Bytes of a line not finished yet (lost if the port fails now).
    pub fn pending_bytes(&self) -> usize {
        if self.skipping { 0 } else { self.line.len() }
    }

    /// The next line or discard; `Err` for a read error other than a timeout (the device
    /// went away). After `End`, every call returns `End`.
    pub fn next_event(&mut self) -> io::Result<LineEvent> {
        loop {
            if let Some(event) = self.scan() {
                return Ok(event);
            }
            if self.ended {
                return Ok(LineEvent::End);
            }
            match self.inner.read(&mut self.chunk) {
                Ok(0) => {
                    self.ended = true;
                    let bytes = self.line.len();
                    self.line.clear();
                    if bytes > 0 && !self.skipping {
                        self.counts.unterminated += 1;
                        return Ok(LineEvent::Discarded(Discard::Unterminated { bytes }));
                    }
                    return Ok(LineEvent::End);
                }
                Ok(n) => {
                    self.counts.bytes += n as u64;
                    self.pos = 0;
                    self.filled = n;
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => {
                    if self.counts.bytes == 0 {
                        // Silent since the port opened: what comes next starts a line.
                        self.discard_first = false;
                    }
                    return Ok(LineEvent::TimedOut);
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Consume buffered bytes up to the next event.
    fn scan(&mut self) -> Option<LineEvent> {
        while self.pos < self.filled {
            let b = self.chunk[self.pos];
            self.pos += 1;
            let was_cr = std::mem::replace(&mut self.after_cr, b == b'\r');
            match b {
                b'\n' if was_cr => {}
                b'\n' | b'\r' => {
                    if let Some(event) = self.end_line() {
                        return Some(event);
                    }
                }
                _ if self.skipping => {
                    self.line.push(b);
                    if self.line.len() >= MAX_LINE_BYTES {
                        let bytes = self.line.len();
                        self.line.clear();
                        self.counts.overlong += 1;
                        return Some(LineEvent::Discarded(Discard::Overlong { bytes }));
                    }
                }
                _ => {
                    self.line.push(b);
                    if self.line.len() > MAX_LINE_BYTES {
                        let bytes = self.line.len();
                        self.line.clear();
                        self.skipping = true;
                        self.discard_first = false;
                        self.counts.overlong += 1;
                        return Some(LineEvent::Discarded(Discard::Overlong { bytes }));
                    }
                }
            }
        }
        None
    }

    /// At a line end: the event for the line just finished, if any.
    fn end_line(&mut self) -> Option<LineEvent> {
        let bytes = std::mem::take(&mut self.line);
        if std::mem::take(&mut self.skipping) {
            // The rest of an overlong line, already reported.
            return None;
        }
        if std::mem::take(&mut self.discard_first) {
            let n = bytes.len();
            if n == 0 {
                // The port opened right at a line end: nothing was cut.
                return None;
            }
            self.counts.partial_first += 1;
            return Some(LineEvent::Discarded(Discard::PartialFirst { bytes: n }));
        }
        if bytes.is_empty() {
            self.counts.empty_lines += 1;
            return None;
        }
        match String::from_utf8(bytes) {
            Ok(text) => {
                self.counts.lines += 1;
                Some(LineEvent::Line(text))
            }
            Err(e) => {
                self.counts.invalid_utf8 += 1;
                Some(LineEvent::Discarded(Discard::InvalidUtf8 {
                    bytes: e.as_bytes().len(),
                }))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn events(bytes: &[u8], first: FirstLine) -> Vec<LineEvent> {
        let mut reader = LineReader::new(bytes, first);
        let mut out = Vec::new();
        loop {
            match reader.next_event().unwrap() {
                LineEvent::End => return out,
                e => out.push(e),
            }
        }
    }

    fn line(s: &str) -> LineEvent {
        LineEvent::Line(s.to_string())
    }

    #[test]
    fn crlf_lf_and_cr_all_end_lines_and_empty_lines_vanish() {
        let got = events(b"a,1\r\nb,2\nc,3\rd,4\n\n\r\ne,5\n", FirstLine::Keep);
        assert_eq!(
            got,
            vec![
                line("a,1"),
                line("b,2"),
                line("c,3"),
                line("d,4"),
                line("e,5")
            ]
        );
    }

    #[test]
    fn the_partial_first_line_is_discarded_and_counted() {
        let mut reader = LineReader::new(&b"7,0.02\r\n1000,1,2\r\n"[..], FirstLine::Discard);
        assert_eq!(
            reader.next_event().unwrap(),
            LineEvent::Discarded(Discard::PartialFirst { bytes: 6 })
        );
        assert_eq!(reader.next_event().unwrap(), line("1000,1,2"));
        assert_eq!(reader.next_event().unwrap(), LineEvent::End);
        assert_eq!(reader.counts().partial_first, 1);
        // A port that opens right at a line end loses nothing.
        let got = events(b"\r\n1000,1,2\r\n", FirstLine::Discard);
        assert_eq!(got, vec![line("1000,1,2")]);
    }

    #[test]
    fn a_device_silent_at_first_starts_at_a_line_start() {
        let mut reader = LineReader::new(
            Trickle {
                parts: vec![
                    Err(io::Error::new(ErrorKind::TimedOut, "timed out")),
                    Ok(b"t_ms,gx\r\n1,2\r\n".to_vec()),
                ],
            },
            FirstLine::Discard,
        );
        assert_eq!(reader.next_event().unwrap(), LineEvent::TimedOut);
        assert_eq!(reader.next_event().unwrap(), line("t_ms,gx"));
        assert_eq!(reader.next_event().unwrap(), line("1,2"));
        assert_eq!(reader.counts().partial_first, 0);
    }

    #[test]
    fn an_overlong_line_is_discarded_once_per_kilobyte_and_the_next_one_kept() {
        let mut bytes = vec![b'x'; MAX_LINE_BYTES + 10];
        bytes.extend_from_slice(b"\nok\n");
        let got = events(&bytes, FirstLine::Keep);
        assert_eq!(
            got,
            vec![
                LineEvent::Discarded(Discard::Overlong {
                    bytes: MAX_LINE_BYTES + 1
                }),
                line("ok")
            ]
        );
        // Garbage with no line end at all keeps being reported.
        let got = events(&vec![0x55; 5 * MAX_LINE_BYTES], FirstLine::Discard);
        assert_eq!(got.len(), 4, "{got:?}");
        assert!(
            got.iter()
                .all(|e| matches!(e, LineEvent::Discarded(Discard::Overlong { .. })))
        );
        // Exactly the limit is still a line.
        let mut bytes = vec![b'y'; MAX_LINE_BYTES];
        bytes.push(b'\n');
        assert_eq!(events(&bytes, FirstLine::Keep).len(), 1);
        assert!(matches!(
            events(&bytes, FirstLine::Keep)[0],
            LineEvent::Line(_)
        ));
    }

    #[test]
    fn invalid_utf8_is_skipped_and_counted() {
        let mut reader = LineReader::new(&b"a\n\xff\xfe,1\nb\n"[..], FirstLine::Keep);
        assert_eq!(reader.next_event().unwrap(), line("a"));
        assert_eq!(
            reader.next_event().unwrap(),
            LineEvent::Discarded(Discard::InvalidUtf8 { bytes: 4 })
        );
        assert_eq!(reader.next_event().unwrap(), line("b"));
        assert_eq!(reader.next_event().unwrap(), LineEvent::End);
        let c = reader.counts();
        assert_eq!((c.lines, c.invalid_utf8, c.bytes), (2, 1, 9));
    }

    #[test]
    fn an_unfinished_last_line_is_discarded() {
        let got = events(b"a\nhalf a li", FirstLine::Keep);
        assert_eq!(
            got,
            vec![
                line("a"),
                LineEvent::Discarded(Discard::Unterminated { bytes: 9 })
            ]
        );
    }

    /// A reader that hands out its bytes a few at a time, with timeouts in between, then fails.
    struct Trickle {
        parts: Vec<io::Result<Vec<u8>>>,
    }

    impl Read for Trickle {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            if self.parts.is_empty() {
                return Err(io::Error::other("device gone"));
            }
            let part = self.parts.remove(0)?;
            buf[..part.len()].copy_from_slice(&part);
            Ok(part.len())
        }
    }

    #[test]
    fn lines_split_across_reads_timeouts_and_errors() {
        let timeout = || Err(io::Error::new(ErrorKind::TimedOut, "timed out"));
        let mut reader = LineReader::new(
            Trickle {
                parts: vec![
                    Ok(b"12,3".to_vec()),
                    timeout(),
                    Ok(b"4\r".to_vec()),
                    Ok(b"\n5".to_vec()),
                    Err(io::Error::new(ErrorKind::Interrupted, "signal")),
                    Ok(b"6\n".to_vec()),
                ],
            },
            FirstLine::Keep,
        );
        assert_eq!(reader.next_event().unwrap(), LineEvent::TimedOut);
        assert_eq!(reader.next_event().unwrap(), line("12,34"));
        assert_eq!(reader.next_event().unwrap(), line("56"));
        let e = reader.next_event().unwrap_err();
        assert_eq!(e.to_string(), "device gone");
    }
}

//! Lines of a log on disk: one file, or several line-parallel files joined side by side (line
//! n of each, separated by commas, is line n of the log), with their line numbers.
//!
//! Bytes that are not UTF-8 are replaced (U+FFFD) rather than refused: the decoder then names
//! the field they spoil, and a spoilt column the mapping does not use costs nothing.

use anyhow::{Context, Result, bail};
use std::borrow::Cow;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

const BUFFER_BYTES: usize = 1 << 16;

/// A log's bytes: the file as it is, or decompressed where its name ends in `.gz` (public
/// data sets ship gzipped CSV, the BROAD benchmark among them).
pub fn open_log(path: &Path) -> Result<Box<dyn Read + Send>> {
    let file = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    Ok(if path.extension().is_some_and(|e| e == "gz") {
        Box::new(flate2::read::MultiGzDecoder::new(file))
    } else {
        Box::new(file)
    })
}
/// Longest line kept, bytes: the file rule (see
/// [`LOG_LINE_MAX_BYTES`](crate::source::common::LOG_LINE_MAX_BYTES) for its reason).
pub use crate::source::common::LOG_LINE_MAX_BYTES as MAX_LINE_BYTES;

/// One file's lines.
struct FileLines {
    path: PathBuf,
    reader: BufReader<Box<dyn Read + Send>>,
    buf: Vec<u8>,
}

impl FileLines {
    fn open(path: &Path) -> Result<Self> {
        let file = open_log(path)?;
        Ok(FileLines {
            path: path.to_path_buf(),
            reader: BufReader::with_capacity(BUFFER_BYTES, file),
            buf: Vec::with_capacity(256),
        })
    }

    /// The next line without its line ending; `None` at the end. A line longer than
    /// [`MAX_LINE_BYTES`] is cut there (the rest is read past): a binary file taken for a log
    /// must not be read into memory whole.
    fn next(&mut self) -> io::Result<Option<&[u8]>> {
        self.buf.clear();
        let mut any = false;
        loop {
            let available = match self.reader.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if available.is_empty() {
                break;
            }
            any = true;
            let (chunk, done) = match available.iter().position(|&b| b == b'\n') {
                Some(i) => (&available[..=i], true),
                None => (available, false),
            };
            let room = MAX_LINE_BYTES.saturating_sub(self.buf.len());
            self.buf.extend_from_slice(&chunk[..chunk.len().min(room)]);
            let used = chunk.len();
            self.reader.consume(used);
            if done {
                break;
            }
        }
        if !any {
            return Ok(None);
        }
        let mut end = self.buf.len();
        while end > 0 && (self.buf[end - 1] == b'\n' || self.buf[end - 1] == b'\r') {
            end -= 1;
        }
        Ok(Some(&self.buf[..end]))
    }
}

/// The lines of a log, from one file or several in parallel.
pub struct LogLines {
    files: Vec<FileLines>,
    /// The joined line of several files.
    joined: String,
    line: u64,
    /// Fields of each parallel file on its first line, and on the last line read: a joined
    /// line with too few fields is reported against the file that has them missing.
    first_fields: Vec<usize>,
    last_fields: Vec<usize>,
}

impl LogLines {
    /// Lines of one file.
    pub fn open(path: &Path) -> Result<Self> {
        Self::open_parallel(&[path.to_path_buf()])
    }

    /// Lines of several files side by side. Their lengths are checked as they are read (see
    /// [`check_parallel_lengths`] to check them up front).
    pub fn open_parallel(paths: &[PathBuf]) -> Result<Self> {
        Ok(LogLines {
            files: paths
                .iter()
                .map(|p| FileLines::open(p))
                .collect::<Result<_>>()?,
            joined: String::new(),
            line: 0,
            first_fields: Vec::new(),
            last_fields: Vec::new(),
        })
    }

    /// For lines joined from several files: the first file whose last line has another
    /// number of fields than its first line, as "FILE:LINE: 2 fields where its first line has
    /// 3" — what to say instead of the joined line's count. `None` for one file.
    pub fn short_part(&self) -> Option<String> {
        if self.files.len() < 2 {
            return None;
        }
        self.files
            .iter()
            .zip(self.first_fields.iter().zip(&self.last_fields))
            .find(|(_, (first, last))| first != last)
            .map(|(f, (first, last))| {
                format!(
                    "{}:{}: {last} field(s) where its first line has {first}",
                    f.path.display(),
                    self.line
                )
            })
    }

    /// The number of the last line returned (1-based).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The next line and its number; `None` at the end.
    pub fn next_line(&mut self) -> Result<Option<(u64, Cow<'_, str>)>> {
        let number = self.line + 1;
        if self.files.len() == 1 {
            let single = &mut self.files[0];
            let path = single.path.clone();
            let bytes = single
                .next()
                .with_context(|| format!("{}:{number}: read error", path.display()))?;
            return Ok(bytes.map(|b| {
                self.line = number;
                (number, String::from_utf8_lossy(b))
            }));
        }
        self.joined.clear();
        self.last_fields.clear();
        let mut ended = Vec::new();
        for (k, f) in self.files.iter_mut().enumerate() {
            let path = f.path.clone();
            match f
                .next()
                .with_context(|| format!("{}:{number}: read error", path.display()))?
            {
                Some(bytes) => {
                    if k > 0 {
                        self.joined.push(',');
                    }
                    self.joined.push_str(&String::from_utf8_lossy(bytes));
                    self.last_fields
                        .push(bytes.iter().filter(|&&b| b == b',').count() + 1);
                }
                None => ended.push(k),
            }
        }
        if self.first_fields.is_empty() {
            self.first_fields = self.last_fields.clone();
        }
        if ended.len() == self.files.len() {
            return Ok(None);
        }
        if !ended.is_empty() {
            let paths: Vec<PathBuf> = self.files.iter().map(|f| f.path.clone()).collect();
            check_parallel_lengths(&paths)?;
            bail!(
                "{}: ended at line {number}, before the files read beside it",
                paths[ended[0]].display()
            );
        }
        self.line = number;
        // All parts blank: an empty line, not a line of empty fields.
        if self
            .joined
            .bytes()
            .all(|b| b == b',' || b.is_ascii_whitespace())
        {
            return Ok(Some((number, Cow::Borrowed(""))));
        }
        Ok(Some((number, Cow::Borrowed(self.joined.as_str()))))
    }
}

/// Lines of a file that hold anything but blanks (what a sample count is estimated from).
pub fn count_lines(path: &Path) -> Result<u64> {
    let mut file = open_log(path)?;
    let mut buf = vec![0u8; BUFFER_BYTES];
    let (mut count, mut content) = (0u64, false);
    loop {
        let n = match file.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e).with_context(|| format!("{}: read error", path.display())),
        };
        for &b in &buf[..n] {
            if b == b'\n' {
                count += u64::from(content);
                content = false;
            } else if !b.is_ascii_whitespace() {
                content = true;
            }
        }
    }
    Ok(count + u64::from(content))
}

/// Files read line by line beside each other must have as many lines each: an error naming
/// every file and its count if they do not.
pub fn check_parallel_lengths(paths: &[PathBuf]) -> Result<u64> {
    let counts = paths
        .iter()
        .map(|p| count_lines(p))
        .collect::<Result<Vec<u64>>>()?;
    if counts.windows(2).any(|w| w[0] != w[1]) {
        let list: Vec<String> = paths
            .iter()
            .zip(&counts)
            .map(|(p, c)| format!("{} has {c}", p.display()))
            .collect();
        bail!(
            "the files must be line-parallel (line n of each is sample n), but their lengths differ: \
             {} lines",
            list.join(", ")
        );
    }
    Ok(counts.first().copied().unwrap_or(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_line_of_a_parallel_file_is_named_with_that_file() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("time.csv");
        let b = dir.path().join("gyro-0.csv");
        std::fs::write(&a, "t\n0\n1\n").unwrap();
        std::fs::write(&b, "x,y,z\n1,2,3\n1,2\n").unwrap();
        let mut lines = LogLines::open_parallel(&[a, b.clone()]).unwrap();
        lines.next_line().unwrap();
        lines.next_line().unwrap();
        assert_eq!(lines.short_part(), None);
        lines.next_line().unwrap();
        assert_eq!(
            lines.short_part().unwrap(),
            format!("{}:3: 2 field(s) where its first line has 3", b.display())
        );
        // One file: the decoder's own count says it all.
        assert_eq!(LogLines::open(&b).unwrap().short_part(), None);
    }

    fn collect(lines: &mut LogLines) -> Vec<(u64, String)> {
        let mut out = Vec::new();
        while let Some((n, l)) = lines.next_line().unwrap() {
            out.push((n, l.into_owned()));
        }
        out
    }

    #[test]
    fn single_file_crlf_and_invalid_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        std::fs::write(&p, b"a,b\r\n1,\xff\r\n\n2,3").unwrap();
        let got = collect(&mut LogLines::open(&p).unwrap());
        assert_eq!(
            got,
            [
                (1, "a,b".to_string()),
                (2, "1,\u{fffd}".to_string()),
                (3, String::new()),
                (4, "2,3".to_string())
            ]
        );
        assert_eq!(count_lines(&p).unwrap(), 3);
    }

    #[test]
    fn parallel_files_are_joined_and_their_lengths_checked() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.csv");
        let b = dir.path().join("b.csv");
        std::fs::write(&a, "t\n1\n2\n").unwrap();
        std::fs::write(&b, "x,y\n10,11\n20,21\n").unwrap();
        let mut lines = LogLines::open_parallel(&[a.clone(), b.clone()]).unwrap();
        assert_eq!(
            collect(&mut lines),
            [
                (1, "t,x,y".to_string()),
                (2, "1,10,11".to_string()),
                (3, "2,20,21".to_string())
            ]
        );
        std::fs::write(&b, "x,y\n10,11\n").unwrap();
        let e = check_parallel_lengths(&[a.clone(), b.clone()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.csv has 3") && e.contains("b.csv has 2"),
            "{e}"
        );
        let mut lines = LogLines::open_parallel(&[a, b]).unwrap();
        let e = loop {
            match lines.next_line() {
                Ok(Some(_)) => {}
                Ok(None) => panic!("no error"),
                Err(e) => break e.to_string(),
            }
        };
        assert!(e.contains("lengths differ"), "{e}");
    }

    #[test]
    fn an_endless_line_is_cut() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bin");
        let mut bytes = vec![b'x'; 3 * MAX_LINE_BYTES];
        bytes.extend_from_slice(b"\n1,2\n");
        std::fs::write(&p, bytes).unwrap();
        let got = collect(&mut LogLines::open(&p).unwrap());
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].1.len(), MAX_LINE_BYTES);
        assert_eq!(got[1], (2, "1,2".to_string()));
    }

    #[test]
    fn missing_file() {
        let e = LogLines::open(Path::new("/nonexistent/x.csv"))
            .err()
            .unwrap();
        assert!(format!("{e:#}").contains("/nonexistent/x.csv: cannot open"));
    }
}

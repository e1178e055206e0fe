//! The replay high-water marks on disk ([`MarkStore`] for a file).
//!
//! One small text file, replaced atomically (write a temporary file, fsync, rename, fsync
//! the folder), so a power cut leaves either the old or the new marks, never a torn file:
//!
//! ```text
//! adap-rpf replay marks 1
//! tracks 1734259200000000 1734259200000000
//! map -
//! resume 1734259100000000 1734259100000000
//! ```
//!
//! Each line names a kind, then its mark's sequence number and timestamp (µs), or `-`.
//! A file that exists but cannot be read is an error: the firmware refuses to start rather
//! than silently forget the marks.

use crate::wire::receiver::ACCEPTED_KINDS;
use crate::wire::{MarkStore, SeqMark, SeqMarks};
use std::io::Write;
use std::path::{Path, PathBuf};

const HEADER: &str = "adap-rpf replay marks 1";
const NAMES: [&str; ACCEPTED_KINDS] = ["tracks", "map", "resume"];

/// Why the marks file was refused at start-up (the firmware then does not start).
#[derive(Debug)]
pub enum MarksError {
    /// It exists but cannot be read.
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A line is not in the format.
    Malformed {
        /// The file.
        path: PathBuf,
        /// The first bad line (1-based).
        line: usize,
    },
}

impl std::fmt::Display for MarksError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MarksError::Read { path, source } => {
                write!(f, "cannot read replay marks {}: {source}", path.display())
            }
            MarksError::Malformed { path, line } => write!(
                f,
                "replay marks {}: line {line} is malformed (expected the format of \
                 docs/firmware.md; move the file away only if you know no recorded traffic \
                 can be replayed)",
                path.display()
            ),
        }
    }
}

impl std::error::Error for MarksError {}

/// The marks file.
#[derive(Debug, Clone)]
pub struct FileMarkStore {
    path: PathBuf,
    tmp: PathBuf,
    /// Writes that failed.
    pub failures: u32,
}

impl FileMarkStore {
    /// The store at `path` (nothing is read or written yet).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        let path = path.into();
        let mut tmp = path.clone().into_os_string();
        tmp.push(".tmp");
        Self {
            path,
            tmp: tmp.into(),
            failures: 0,
        }
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads the marks: `Ok(None)` when the file does not exist (first start), an error
    /// naming the file when it exists but is unreadable or malformed.
    pub fn load(&self) -> Result<Option<SeqMarks>, MarksError> {
        let text = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(MarksError::Read {
                    path: self.path.clone(),
                    source,
                })
            }
        };
        parse(&text)
            .map(Some)
            .map_err(|line| MarksError::Malformed {
                path: self.path.clone(),
                line,
            })
    }

    fn write(&self, marks: &SeqMarks) -> std::io::Result<()> {
        let mut f = std::fs::File::create(&self.tmp)?;
        f.write_all(render(marks).as_bytes())?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&self.tmp, &self.path)?;
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::File::open(dir)?.sync_all()?;
        }
        Ok(())
    }
}

impl MarkStore for FileMarkStore {
    fn save(&mut self, marks: &SeqMarks) -> bool {
        match self.write(marks) {
            Ok(()) => true,
            Err(e) => {
                self.failures = self.failures.saturating_add(1);
                log::error!(
                    "wire: cannot store replay marks in {}: {e}",
                    self.path.display()
                );
                false
            }
        }
    }
}

/// The file text of `marks` (a start-up / shutdown path: allocation is fine here).
pub fn render(marks: &SeqMarks) -> String {
    let mut s = format!("{HEADER}\n");
    for (name, m) in NAMES.iter().zip(marks.0.iter()) {
        match m {
            Some(m) => s.push_str(&format!("{name} {} {}\n", m.seq, m.timestamp_us)),
            None => s.push_str(&format!("{name} -\n")),
        }
    }
    s
}

/// Parses the file text; `Err(line)` names the first bad line (1-based).
pub fn parse(text: &str) -> Result<SeqMarks, usize> {
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(1);
    }
    let mut marks = SeqMarks::default();
    let mut seen = [false; ACCEPTED_KINDS];
    for (i, line) in lines.enumerate() {
        let n = i + 2;
        let mut w = line.split_ascii_whitespace();
        let k = w
            .next()
            .and_then(|name| NAMES.iter().position(|x| *x == name))
            .ok_or(n)?;
        if seen[k] {
            return Err(n);
        }
        seen[k] = true;
        marks.0[k] = match (w.next(), w.next(), w.next()) {
            (Some("-"), None, None) => None,
            (Some(seq), Some(ts), None) => Some(SeqMark {
                seq: seq.parse().map_err(|_| n)?,
                timestamp_us: ts.parse().map_err(|_| n)?,
            }),
            _ => return Err(n),
        };
    }
    if seen.iter().any(|s| !s) {
        return Err(text.lines().count() + 1);
    }
    Ok(marks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_atomic_file_and_errors() {
        let dir = std::env::temp_dir().join(format!("adap-rpf-marks-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut st = FileMarkStore::new(dir.join("marks"));
        let _ = std::fs::remove_file(st.path());
        assert_eq!(st.load().unwrap(), None, "first start");
        let m = SeqMarks([
            Some(SeqMark {
                seq: 42,
                timestamp_us: 1_700_000_000_000_000,
            }),
            None,
            Some(SeqMark {
                seq: u64::MAX,
                timestamp_us: -5,
            }),
        ]);
        assert!(st.save(&m));
        assert_eq!(st.load().unwrap(), Some(m));
        assert!(!dir.join("marks.tmp").exists());
        for bad in [
            "",
            "adap-rpf replay marks 2\n",
            "adap-rpf replay marks 1\ntracks 1\nmap -\nresume -\n",
            "adap-rpf replay marks 1\ntracks x 1\nmap -\nresume -\n",
            "adap-rpf replay marks 1\ntracks -\ntracks -\nresume -\n",
            "adap-rpf replay marks 1\ntracks -\nmap -\n",
            "adap-rpf replay marks 1\ntracks -\nmap -\nresume -\nodd 1 2\n",
        ] {
            std::fs::write(st.path(), bad).unwrap();
            let e = st.load().unwrap_err();
            assert!(matches!(e, MarksError::Malformed { .. }), "{bad:?}: {e}");
            let e = e.to_string();
            assert!(e.contains("marks") && e.contains("line"), "{bad:?}: {e}");
        }
        let mut gone = FileMarkStore::new("/nonexistent-dir/marks");
        assert!(!gone.save(&m));
        assert_eq!(gone.failures, 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! A `log` backend that never allocates: each record is formatted into a fixed
//! `heapless::String` (truncated if longer) and written to stderr with one `write`.
//! Under systemd (`JOURNAL_STREAM` set) lines carry `<N>` syslog priority prefixes.

use core::fmt::Write as _;
use std::io::Write as _;

/// Longest log line, bytes (longer lines are truncated).
pub const LINE: usize = 480;

/// The logger.
pub struct StderrLogger {
    journal: std::sync::atomic::AtomicBool,
}

static LOGGER: StderrLogger = StderrLogger {
    journal: std::sync::atomic::AtomicBool::new(false),
};

/// Installs the logger at `level` (once; later calls only change the level).
pub fn init(level: log::LevelFilter) {
    LOGGER.journal.store(
        std::env::var_os("JOURNAL_STREAM").is_some(),
        std::sync::atomic::Ordering::Relaxed,
    );
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(level);
}

/// Writes into a fixed string, dropping what does not fit.
struct Truncating<'a>(&'a mut heapless::String<LINE>);

impl core::fmt::Write for Truncating<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for c in s.chars() {
            if self.0.push(c).is_err() {
                break;
            }
        }
        Ok(())
    }
}

fn monotonic_secs() -> f64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
        .map(|t| t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
        .unwrap_or(0.0)
}

/// Formats one record as a line (exposed for tests).
pub fn format_line(record: &log::Record<'_>, journal: bool, out: &mut heapless::String<LINE>) {
    out.clear();
    let mut w = Truncating(out);
    if journal {
        let p = match record.level() {
            log::Level::Error => 3,
            log::Level::Warn => 4,
            log::Level::Info => 6,
            _ => 7,
        };
        let _ = write!(w, "<{p}>");
    } else {
        let _ = write!(w, "{:12.6} ", monotonic_secs());
    }
    let _ = write!(w, "{:5} {}", record.level(), record.args());
    if out.len() == LINE {
        out.pop();
    }
    let _ = out.push('\n');
}

impl log::Log for StderrLogger {
    fn enabled(&self, m: &log::Metadata<'_>) -> bool {
        m.level() <= log::max_level()
    }

    fn log(&self, record: &log::Record<'_>) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let mut s = heapless::String::<LINE>::new();
        format_line(
            record,
            self.journal.load(std::sync::atomic::Ordering::Relaxed),
            &mut s,
        );
        let _ = std::io::stderr().lock().write_all(s.as_bytes());
    }

    fn flush(&self) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_formatted_and_truncated() {
        let mut s = heapless::String::new();
        let long = [b'x'; 1000];
        let long = core::str::from_utf8(&long).unwrap();
        format_line(
            &log::Record::builder()
                .args(format_args!("hello {long}"))
                .level(log::Level::Warn)
                .build(),
            true,
            &mut s,
        );
        assert!(s.starts_with("<4>WARN  hello xxx"));
        assert_eq!(s.len(), LINE);
        assert!(s.ends_with('\n'));
    }
}

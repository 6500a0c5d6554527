//! The power log: the append-only CSV file the meter logger writes
//! ([`CsvLog`]), and reading it back ([`PowerLog::parse`]) with the layer
//! start times ([`read_layer_times`]) for the integral of Eq 29
//! ([`crate::power::integrate`](mod@crate::power::integrate)).
//!
//! The file has the header `time_s,power_w,event` and one row per sample,
//! `1765900000.123,187.5,` (unix time in s, W, empty event; for the CSV
//! protocol the meter's own time stamp). Event rows have an empty power:
//! `t,,gap` (the meter went silent or the port failed; once per outage),
//! `t,,reconnected` (the meter answers again) and `t,,stop` (logging ended).
//! The file is opened for append, never truncated; the header is written
//! only to a new or empty file; every row is flushed as it is written and the
//! file is synced on events, so nothing written is lost when the meter, the
//! port or the logger dies.

use crate::error::{Error, Location, Result};
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Longest power log [`PowerLog::load`] reads: 1 GiB (about a month of
/// samples at 10 Hz). Not `pub`: cbindgen would put a public integer constant in
/// the C header.
pub(crate) const MAX_LOG_BYTES: u64 = 1 << 30;

/// The append-only CSV power log.
#[derive(Debug)]
pub struct CsvLog {
    file: File,
    path: PathBuf,
}

/// The log's header line (without the newline).
pub const LOG_HEADER: &str = "time_s,power_w,event";

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl CsvLog {
    /// Open `path` for appending (created if missing, never truncated). A new
    /// or empty file gets the header; a file whose last row lacks its newline
    /// (a crash mid-write) gets one first.
    pub fn open(path: &Path) -> Result<CsvLog> {
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .read(true)
            .open(path)
            .map_err(io_err(path))?;
        let len = file.metadata().map_err(io_err(path))?.len();
        let mut log = CsvLog {
            file: file.try_clone().map_err(io_err(path))?,
            path: path.to_path_buf(),
        };
        if len == 0 {
            log.write_row(&format!("{LOG_HEADER}\n"))?;
        } else {
            let mut last = [0u8; 1];
            file.seek(SeekFrom::Start(len - 1)).map_err(io_err(path))?;
            file.read_exact(&mut last).map_err(io_err(path))?;
            if last[0] != b'\n' {
                log.write_row("\n")?;
            }
        }
        Ok(log)
    }

    fn write_row(&mut self, row: &str) -> Result<()> {
        self.file
            .write_all(row.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(io_err(&self.path))
    }

    /// Append a sample row `t,w,` and flush.
    pub fn sample(&mut self, time: &str, power_w: f64) -> Result<()> {
        self.write_row(&format!("{time},{power_w},\n"))
    }

    /// Append an event row `t,,event`, flush and sync the data to disk.
    pub fn event(&mut self, time: &str, event: &str) -> Result<()> {
        self.write_row(&format!("{time},,{event}\n"))?;
        self.file.sync_data().map_err(io_err(&self.path))
    }
}

/// A power log: samples in time order, and which intervals the log marks as
/// gaps.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PowerLog {
    /// `(t_s, p_w)` in non-decreasing time.
    pub samples: Vec<(f64, f64)>,
    /// 1-based line of each sample in the file (empty for in-memory logs).
    pub lines: Vec<usize>,
    /// Indices `i` such that a `gap` or `stop` event lies between sample `i`
    /// and sample `i + 1` (sorted, unique).
    pub marked: Vec<usize>,
    /// Lines of the meter's log format (`time_s,power_w,event` header) with
    /// fewer than three fields: rows torn by a crash mid-write (the logger
    /// ends them with a newline when it reopens the file). They are skipped
    /// and the interval across them is a marked gap.
    pub torn: Vec<usize>,
}

/// One row of a small CSV text: its 1-based line, its comma-separated fields
/// (trimmed), and whether it is the first row (where a header may be).
struct Row<'a> {
    line: usize,
    fields: Vec<&'a str>,
    first: bool,
}

/// The rows of `text`, blank lines and lines starting with `#` skipped: the
/// row loop [`PowerLog::parse`] and [`read_layer_times`] share.
fn rows(text: &str) -> impl Iterator<Item = Row<'_>> {
    text.lines()
        .enumerate()
        .filter_map(|(idx, raw)| {
            let s = raw.trim();
            (!s.is_empty() && !s.starts_with('#'))
                .then(|| (idx + 1, s.split(',').map(str::trim).collect::<Vec<_>>()))
        })
        .enumerate()
        .map(|(k, (line, fields))| Row {
            line,
            fields,
            first: k == 0,
        })
}

/// The events a meter log may hold in its third column.
const EVENTS: [&str; 3] = ["gap", "reconnected", "stop"];

fn parse_number(field: &str, what: &str, source: &str, line: usize) -> Result<f64> {
    let v: f64 = field.parse().map_err(|_| {
        Error::parse(
            source,
            Location::Line(line),
            format!("{what} `{field}` is not a number"),
        )
    })?;
    if !v.is_finite() {
        return Err(Error::parse(
            source,
            Location::Line(line),
            format!("{what} `{field}` is not finite"),
        ));
    }
    Ok(v)
}

impl PowerLog {
    /// A log of samples without marked gaps (for in-memory data).
    pub fn from_samples(samples: Vec<(f64, f64)>) -> Self {
        PowerLog {
            samples,
            lines: Vec::new(),
            marked: Vec::new(),
            torn: Vec::new(),
        }
    }

    /// Read a power log. Accepted: the meter's `time_s,power_w,event` CSV
    /// (rows `t,w,` for samples, `t,,gap` / `t,,reconnected` / `t,,stop` for
    /// events), or plain `t,w` rows; an optional header line (its first field
    /// is not a number); blank lines and lines starting with `#` are skipped.
    /// A `gap` or `stop` event marks the interval between the samples around
    /// it. Event rows need a finite time but are not ordered with the samples;
    /// sample times must not decrease.
    ///
    /// Errors: `Error::Parse` naming `source` and the 1-based line.
    pub fn parse(text: &str, source: &str) -> Result<PowerLog> {
        let mut log = PowerLog::default();
        let mut pending_mark = false;
        let mut meter_format = false;
        for Row {
            line,
            fields,
            first,
        } in rows(text)
        {
            if first && fields[0].parse::<f64>().is_err() {
                // A header: names only.
                if fields.len() < 2 || fields.len() > 3 {
                    return Err(Error::parse(
                        source,
                        Location::Line(line),
                        format!(
                            "header has {} column(s); expected `time_s,power_w[,event]`",
                            fields.len()
                        ),
                    ));
                }
                meter_format = fields.len() == 3;
                continue;
            }
            if meter_format && fields.len() < 3 {
                // The meter writes every row with three fields: a shorter one
                // was torn by a crash mid-write. Skip it; no interval spans it.
                log.torn.push(line);
                pending_mark = true;
                continue;
            }
            if fields.len() < 2 || fields.len() > 3 {
                return Err(Error::parse(
                    source,
                    Location::Line(line),
                    format!(
                        "{} field(s); expected `time_s,power_w` or `time_s,power_w,event`",
                        fields.len()
                    ),
                ));
            }
            let t = parse_number(fields[0], "time", source, line)?;
            let event = fields.get(2).copied().unwrap_or("");
            if !event.is_empty() {
                if !EVENTS.contains(&event) {
                    return Err(Error::parse(
                        source,
                        Location::Line(line),
                        format!("unknown event `{event}` (expected one of {EVENTS:?})"),
                    ));
                }
                if !fields[1].is_empty() {
                    return Err(Error::parse(
                        source,
                        Location::Line(line),
                        format!("event row `{event}` has a power value; it must be empty"),
                    ));
                }
                if event != "reconnected" {
                    pending_mark = true;
                }
                continue;
            }
            if fields[1].is_empty() {
                return Err(Error::parse(
                    source,
                    Location::Line(line),
                    "a sample row without a power value (and no event)",
                ));
            }
            let p = parse_number(fields[1], "power", source, line)?;
            if let Some(&(prev, _)) = log.samples.last() {
                if t < prev {
                    return Err(Error::parse(
                        source,
                        Location::Line(line),
                        format!(
                            "time {t} s is earlier than the previous sample's {prev} s (time stamps must not decrease)"
                        ),
                    ));
                }
            }
            if pending_mark && !log.samples.is_empty() {
                log.marked.push(log.samples.len() - 1);
            }
            pending_mark = false;
            log.samples.push((t, p));
            log.lines.push(line);
        }
        Ok(log)
    }

    /// [`PowerLog::parse`] of a file: a regular file (symlinks followed) of
    /// at most 1 GiB of UTF-8 (about a month of samples at 10 Hz).
    ///
    /// # Errors
    /// [`Error::Io`] for a missing or unreadable path, a directory, a device
    /// (`/dev/zero`), a FIFO or a longer file; [`Error::Parse`] for invalid
    /// UTF-8 and as [`PowerLog::parse`].
    pub fn load(path: &std::path::Path) -> Result<PowerLog> {
        let text = crate::file::read_text(path, MAX_LOG_BYTES, "power log")?;
        PowerLog::parse(&text, &path.display().to_string())
    }
}

/// Read layer start times: one time (s) per line, or CSV rows `layer,time_s`,
/// with an optional header; blank and `#` lines skipped. Times must be finite
/// and non-decreasing. Returns `(index, start_s)` pairs.
///
/// Errors: `Error::Parse` naming the line.
pub fn read_layer_times(text: &str, source: &str) -> Result<Vec<(u64, f64)>> {
    let mut out: Vec<(u64, f64)> = Vec::new();
    for Row {
        line,
        fields,
        first,
    } in rows(text)
    {
        if first && fields.iter().all(|f| f.parse::<f64>().is_err()) {
            // A header: names only.
            continue;
        }
        let (index, t) = match fields.len() {
            1 => (
                out.len() as u64,
                parse_number(fields[0], "layer start time", source, line)?,
            ),
            2 => {
                let idx: u64 = fields[0].parse().map_err(|_| {
                    Error::parse(
                        source,
                        Location::Line(line),
                        format!("layer index `{}` is not a whole number", fields[0]),
                    )
                })?;
                (
                    idx,
                    parse_number(fields[1], "layer start time", source, line)?,
                )
            }
            n => {
                return Err(Error::parse(
                    source,
                    Location::Line(line),
                    format!("{n} fields; expected `time_s` or `layer,time_s`"),
                ))
            }
        };
        if let Some(&(_, prev)) = out.last() {
            if t < prev {
                return Err(Error::parse(
                    source,
                    Location::Line(line),
                    format!("layer start {t} s is earlier than the previous one ({prev} s)"),
                ));
            }
        }
        out.push((index, t));
    }
    if out.is_empty() {
        return Err(Error::parse(
            source,
            Location::Whole,
            "no layer start times",
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_appends_and_keeps_header_once() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.csv");
        {
            let mut l = CsvLog::open(&p).unwrap();
            l.sample("1.000", 2.5).unwrap();
        }
        std::fs::OpenOptions::new()
            .append(true)
            .open(&p)
            .unwrap()
            .write_all(b"2.000,3")
            .unwrap();
        {
            let mut l = CsvLog::open(&p).unwrap();
            l.event("3.000", "stop").unwrap();
        }
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "time_s,power_w,event\n1.000,2.5,\n2.000,3\n3.000,,stop\n"
        );
    }

    #[test]
    fn layer_file_forms() {
        assert_eq!(
            read_layer_times("0\n1.5\n3\n", "l").unwrap(),
            vec![(0, 0.0), (1, 1.5), (2, 3.0)]
        );
        assert_eq!(
            read_layer_times("layer,time_s\n4,0\n5,2\n", "l").unwrap(),
            vec![(4, 0.0), (5, 2.0)]
        );
        assert!(read_layer_times("1\n0\n", "l").is_err());
    }
}

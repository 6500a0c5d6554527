//! The one way results leave the command line: [`emit`] prints a result as
//! pretty JSON (`--json`, the same for every subcommand) or as its human text,
//! and every write to stdout goes through [`print`], which ends the process
//! quietly with status 0 when the reader has gone (`morphwatt inspect X |
//! head -1`): a closed pipe means "enough", not an error, and `println!`
//! would panic on it. Warnings and the final error go to stderr through
//! [`warn`] and [`error`], which never panic either.

use serde::Serialize;
use std::io::{self, Write};

/// Append one formatted line to a `String` (writing to a `String` cannot
/// fail).
macro_rules! ln {
    ($text:expr, $($fmt:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($text, $($fmt)*);
    }};
}
pub(crate) use ln;

/// Print `value` as pretty JSON when `json`, else the text `human` makes.
pub fn emit<T: Serialize + ?Sized>(
    json: bool,
    value: &T,
    human: impl FnOnce() -> String,
) -> morphwatt::Result<()> {
    if json {
        let mut text = serde_json::to_string_pretty(value)
            .map_err(|e| morphwatt::Error::Internal(format!("JSON output: {e}")))?;
        text.push('\n');
        print(&text);
    } else {
        print(&human());
    }
    Ok(())
}

/// Write `text` to stdout and flush it. A closed stdout (broken pipe) ends
/// the process with status 0; another write error ends it with status 1 and
/// a message.
pub fn print(text: &str) {
    let mut out = io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        drop(out);
        if e.kind() == io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        error(&format!("cannot write to stdout: {e}"));
        std::process::exit(1);
    }
}

/// `morphwatt: warning: MESSAGE` on stderr (ignored if stderr is closed).
pub fn warn(message: &str) {
    let _ = writeln!(io::stderr(), "morphwatt: warning: {message}");
}

/// `morphwatt: error: MESSAGE` on stderr (ignored if stderr is closed).
pub fn error(message: &str) {
    let _ = writeln!(io::stderr(), "morphwatt: error: {message}");
}

/// `morphwatt TOPIC: MESSAGE` on stderr: progress notes of long-running
/// commands (the meter), kept off stdout.
pub fn note(topic: &str, message: &str) {
    let _ = writeln!(io::stderr(), "morphwatt {topic}: {message}");
}

//! What the commands print goes through [`outln!`] / [`out!`]: `println!` panics when
//! stdout cannot be written (a full disk, `> /dev/full`), after a write command may
//! already have written its event. These return an [`OutputError`] instead, which
//! `main.rs` reports with exit code 2, saying whether the command's own write happened.

use std::io;

/// Stdout could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}the output could not be written to stdout: {io}", done.as_ref().map(|d| format!("{d}; only ")).unwrap_or_default())]
pub struct OutputError {
    #[source]
    pub io: io::Error,
    /// What the command had done before (e.g. the event it wrote), when it wrote anything.
    pub done: Option<String>,
}

impl From<io::Error> for OutputError {
    fn from(io: io::Error) -> OutputError {
        OutputError { io, done: None }
    }
}

impl OutputError {
    /// The same error, saying that `done` happened before the output failed.
    pub fn after(self, done: String) -> OutputError {
        OutputError {
            done: Some(done),
            ..self
        }
    }
}

/// `println!` that returns an [`OutputError`] instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
            .map_err($crate::cli::output::OutputError::from)
    }};
}

/// `print!` that returns an [`OutputError`] instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut stdout = std::io::stdout().lock();
        write!(stdout, $($arg)*)
            .and_then(|()| stdout.flush())
            .map_err($crate::cli::output::OutputError::from)
    }};
}

//! Writing to stdout as Unix tools do: when the reader has gone (`ckcmctl … | head`),
//! ckcmctl ends by SIGPIPE, silently, instead of panicking in `println!`. Every line
//! ckcmctl prints goes through [`out!`] and [`outln!`] (or [`write_bytes`]).

use std::io::{self, Write};

/// Prints to stdout like `print!`; a closed stdout ends the process ([`gone`]).
macro_rules! out {
    ($($arg:tt)*) => { $crate::stdout::write_fmt(format_args!($($arg)*)) };
}

/// Prints a line to stdout like `println!`; a closed stdout ends the process ([`gone`]).
macro_rules! outln {
    () => { $crate::stdout::write_fmt(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::stdout::write_fmt(format_args!("{}\n", format_args!($($arg)*))) };
}

pub(crate) use {out, outln};

/// Writes formatted text to stdout.
pub fn write_fmt(args: std::fmt::Arguments) {
    let mut stdout = io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        failed(e);
    }
}

/// Writes bytes to stdout (the exports, as they arrive).
pub fn write_bytes(data: &[u8]) {
    let mut stdout = io::stdout().lock();
    if let Err(e) = stdout.write_all(data).and_then(|()| stdout.flush()) {
        failed(e);
    }
}

/// Stdout as an [`io::Write`] for code that writes through one (the completions, the
/// sweep's CSV): each write goes through [`write_bytes`].
pub struct Stdout;

impl Write for Stdout {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        write_bytes(data);
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// A write to stdout failed: a reader that has gone ends the process by SIGPIPE (what
/// `head` expects of the tool before it); any other error is said on stderr, exit 1.
pub fn failed(e: io::Error) -> ! {
    if e.kind() == io::ErrorKind::BrokenPipe {
        gone()
    }
    eprintln!("error: cannot write to stdout: {e}");
    std::process::exit(1)
}

/// Ends the process as SIGPIPE's default action does (the Rust runtime ignores SIGPIPE,
/// so the write failed with EPIPE instead); exit status 141, as a shell shows a death
/// by SIGPIPE, should the signal not end it.
pub fn gone() -> ! {
    let _ = signal_hook::low_level::emulate_default_handler(signal_hook::consts::SIGPIPE);
    std::process::exit(128 + signal_hook::consts::SIGPIPE)
}

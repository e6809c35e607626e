//! A child process's stdout as a channel of lines, read on a thread of its own, so a test
//! can wait for a line with a timeout (`recv_timeout`) instead of blocking on the pipe.

use std::io::{BufRead as _, BufReader};
use std::process::ChildStdout;
use std::sync::mpsc::{Receiver, channel};

/// Every line `stdout` prints, in order; the channel closes when the child's stdout does.
pub fn lines_of(stdout: ChildStdout) -> Receiver<String> {
    let (tx, lines) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    lines
}

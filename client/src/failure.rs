//! What a command's failure is, and so the exit code: the one error type every handler
//! returns.

/// What went wrong, and so the exit code.
#[derive(Debug)]
pub enum Failure {
    /// The daemon answered with an error status (exit 1).
    Server(tonic::Status),
    /// The daemon could not be reached, or a local file failed (exit 1).
    Other(String),
    /// The command line is wrong (exit 2).
    Usage(String),
    /// The run a command followed ended in a fault (exit 3; `follow::is_fault` says
    /// which end reasons are faults).
    RunFaulted(String),
}

impl From<tonic::Status> for Failure {
    fn from(status: tonic::Status) -> Self {
        Failure::Server(status)
    }
}

impl Failure {
    /// 1 for what the daemon or the system refused, 2 for a wrong command line, 3 for a
    /// followed run that ended in a fault.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Server(_) | Failure::Other(_) => 1,
            Failure::Usage(_) => 2,
            Failure::RunFaulted(_) => 3,
        }
    }
}

//! How a command ended, and the process exit code for it.

/// The outcome of a command that did not fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Everything went well: exit 0.
    Ok,
    /// The input log was truncated or corrupt part-way; everything readable
    /// was processed and written: exit 3.
    Truncated,
    /// Of several inputs, some failed (each named on stderr); the others
    /// were written: exit 1.
    Failed,
}

/// Exit code for an error (one line on stderr).
pub const ERROR: u8 = 1;
/// Exit code for a truncated or corrupt log with partial output written.
pub const TRUNCATED: u8 = 3;

impl Status {
    /// The process exit code.
    pub fn code(self) -> u8 {
        match self {
            Status::Ok => 0,
            Status::Truncated => TRUNCATED,
            Status::Failed => ERROR,
        }
    }
}

//! The error type of `rmp-reduce`, and the reasons a sample is skipped.

use std::fmt;
use std::path::Path;

use rmp_core::RmpError;
use thiserror::Error;

/// Everything that stops a reduction. Each message names the file, topic,
/// message or option at fault, so it can be shown as is.
#[derive(Debug, Error)]
pub enum ReduceError {
    /// A file could not be opened, read, created or written.
    #[error("{message}")]
    Io {
        /// What went wrong, naming the file (`cannot open log.mcap: No such file ...`).
        message: String,
        /// The operating system's error; its kind tells missing, denied, ...
        /// (not a `source()`: `message` already says it, once).
        error: std::io::Error,
    },
    /// The input is not a readable log (not MCAP, corrupt structure, a
    /// message that must decode and does not).
    #[error("{0}")]
    MalformedLog(String),
    /// The log is readable but lacks what the reduction needs (joint states,
    /// a base pose, a robot description, joints of the model).
    #[error("{0}")]
    MissingData(String),
    /// The robot model could not be built (`context` says from where).
    #[error("{context}: {error}")]
    Model {
        /// Where the model came from (`robot from --urdf x.urdf`).
        context: String,
        /// The core's error (not a `source()`: the message includes it, once).
        error: RmpError,
    },
    /// The options contradict each other or the model.
    #[error("{0}")]
    InvalidOptions(String),
    /// An output encoder failed (not an I/O error).
    #[error("{0}")]
    Output(String),
}

impl From<mcap::McapError> for ReduceError {
    /// An MCAP writer error (reading reports damage instead).
    fn from(e: mcap::McapError) -> Self {
        Self::Output(format!("MCAP output: {e}"))
    }
}

/// Result alias of `rmp-reduce`.
pub type Result<T> = std::result::Result<T, ReduceError>;

impl ReduceError {
    /// An I/O error while doing `what` (which names the file).
    pub fn io(what: impl fmt::Display, source: std::io::Error) -> Self {
        Self::Io {
            message: format!("{what}: {source}"),
            error: source,
        }
    }

    /// An I/O error of `kind` whose `message` says it all (names the file and the problem).
    pub fn io_kind(kind: std::io::ErrorKind, message: String) -> Self {
        Self::Io {
            error: kind.into(),
            message,
        }
    }

    /// An I/O error while doing `verb` on `path` (`cannot open <path>`).
    pub fn io_at(verb: &str, path: &Path, source: std::io::Error) -> Self {
        Self::io(format!("cannot {verb} {}", path.display()), source)
    }

    /// The same error with `prefix: ` put before its message (the kind is kept).
    pub fn context(self, prefix: impl fmt::Display) -> Self {
        match self {
            Self::Io { message, error } => Self::Io {
                message: format!("{prefix}: {message}"),
                error,
            },
            Self::MalformedLog(m) => Self::MalformedLog(format!("{prefix}: {m}")),
            Self::MissingData(m) => Self::MissingData(format!("{prefix}: {m}")),
            Self::Model { context, error } => Self::Model {
                context: format!("{prefix}: {context}"),
                error,
            },
            Self::InvalidOptions(m) => Self::InvalidOptions(format!("{prefix}: {m}")),
            Self::Output(m) => Self::Output(format!("{prefix}: {m}")),
        }
    }
}

/// Adds context to a [`Result`] without changing the error's kind.
pub trait ResultExt<T> {
    /// Prefixes the error's message with `prefix()`.
    fn with_prefix<D: fmt::Display>(self, prefix: impl FnOnce() -> D) -> Result<T>;
}

impl<T> ResultExt<T> for Result<T> {
    fn with_prefix<D: fmt::Display>(self, prefix: impl FnOnce() -> D) -> Result<T> {
        self.map_err(|e| e.context(prefix()))
    }
}

/// Why a joint-state sample was not reduced (it is skipped and counted).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SkipReason {
    /// The message's CDR bytes do not decode as a `JointState`.
    CorruptJointState,
    /// A `JointState` names a joint twice.
    DuplicateJointNames,
    /// A `JointState` lacks some of the model's joints.
    MissingJoints,
    /// `name` and `position` (or `velocity`) have different lengths.
    MismatchedArrays,
    /// NaN or inf in a position or velocity.
    NonFiniteJointState,
    /// The stamp is not later than the previous sample's.
    NonIncreasingTimestamp,
    /// The log has no base pose at all.
    NoBasePose,
    /// The sample precedes the first base pose.
    BeforeFirstPose,
    /// The sample follows the last base pose.
    AfterLastPose,
    /// The sample falls in a gap of the base-pose stream.
    PoseGap,
    /// The pose stream lags so far (in file order) that the sample could not wait.
    PoseLag,
    /// The core rejected the state (the first such error is a warning).
    ReductionFailed,
}

impl SkipReason {
    /// A stable snake_case key (metadata, Python).
    pub fn key(self) -> &'static str {
        match self {
            Self::CorruptJointState => "corrupt_joint_state",
            Self::DuplicateJointNames => "duplicate_joint_names",
            Self::MissingJoints => "missing_joints",
            Self::MismatchedArrays => "mismatched_arrays",
            Self::NonFiniteJointState => "non_finite_joint_state",
            Self::NonIncreasingTimestamp => "non_increasing_timestamp",
            Self::NoBasePose => "no_base_pose",
            Self::BeforeFirstPose => "before_first_pose",
            Self::AfterLastPose => "after_last_pose",
            Self::PoseGap => "pose_gap",
            Self::PoseLag => "pose_lag",
            Self::ReductionFailed => "reduction_failed",
        }
    }

    /// What it means, for people.
    pub fn describe(self) -> &'static str {
        match self {
            Self::CorruptJointState => "corrupt JointState (bad CDR)",
            Self::DuplicateJointNames => "duplicate joint names in a JointState",
            Self::MissingJoints => "URDF joints missing from a JointState",
            Self::MismatchedArrays => "JointState arrays of mismatched lengths",
            Self::NonFiniteJointState => "NaN/inf in a joint state",
            Self::NonIncreasingTimestamp => "non-increasing timestamp",
            Self::NoBasePose => "no base pose in the log",
            Self::BeforeFirstPose => "before the first base pose",
            Self::AfterLastPose => "after the last base pose",
            Self::PoseGap => "in a gap of the base-pose stream",
            Self::PoseLag => "no base pose within the pending-sample limit (pose stream lags in file order)",
            Self::ReductionFailed => "reduction failed",
        }
    }
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

//! The error type of every fallible function in `rmp-core`.

use thiserror::Error;

/// Everything that can go wrong in `rmp-core`. Each message names the problem
/// (the link, joint, frame or argument at fault), so it can be shown as is.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RmpError {
    /// The URDF text could not be parsed as XML / URDF.
    #[error("malformed URDF: {0}")]
    UrdfParse(String),
    /// The MJCF (MuJoCo XML) text could not be parsed, or uses an element or
    /// attribute value that MuJoCo itself rejects (the message names it).
    #[error("malformed MJCF: {0}")]
    MjcfParse(String),
    /// The OpenSim model text (`.osim`) could not be parsed, or holds a value
    /// that OpenSim rejects (the message names the element and its line).
    #[error("malformed OpenSim model: {0}")]
    OsimParse(String),
    /// The URDF parsed but does not describe a usable robot tree.
    #[error("invalid robot model: {0}")]
    InvalidModel(String),
    /// A link's mass or inertia is not physical.
    #[error("non-physical inertia: {0}")]
    NonPhysicalInertia(String),
    /// An argument has the wrong length or shape.
    #[error("wrong size: {0}")]
    Shape(String),
    /// An argument holds NaN / inf, a non-rigid transform, or another bad value.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A link or frame name that the model does not have.
    #[error("unknown frame '{0}'")]
    UnknownFrame(String),
    /// A joint name that the model does not have.
    #[error("unknown joint '{0}'")]
    UnknownJoint(String),
    /// A physical quantity is undefined at this state (e.g. no CoP in flight).
    #[error("undefined: {0}")]
    Undefined(String),
    /// An I/O failure (reading a robot file); `kind` tells missing, denied, ...
    #[error("{message}")]
    Io {
        /// The operating system's error kind (`NotFound`, `PermissionDenied`, ...;
        /// `InvalidInput` for a file that is not a regular file or too large,
        /// `InvalidData` for text that is not UTF-8).
        kind: std::io::ErrorKind,
        /// What went wrong, naming the file.
        message: String,
    },
}

impl RmpError {
    /// The error of a robot file's contents, its message naming the file
    /// `path` (`malformed URDF: robot.urdf: ...`, as MJCF messages name theirs).
    /// Other errors (I/O errors name the file already) are returned as they are.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        let named = |message: String| format!("{}: {message}", path.display());
        match self {
            Self::UrdfParse(m) => Self::UrdfParse(named(m)),
            Self::InvalidModel(m) => Self::InvalidModel(named(m)),
            Self::NonPhysicalInertia(m) => Self::NonPhysicalInertia(named(m)),
            other => other,
        }
    }
}

/// Result alias of `rmp-core`.
pub type Result<T> = std::result::Result<T, RmpError>;

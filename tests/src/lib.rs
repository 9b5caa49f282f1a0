//! Cross-crate integration tests live in `tests/tests/`.
//!
//! This library also compiles and runs every Rust code block of the README and
//! of the user guide (`docs/book/src/`) as a doctest: each markdown file is the
//! documentation of a type that exists only under `cfg(doctest)`. A block runs
//! with the working directory of the doctest (`tests/`); blocks that read the
//! repository's files move to its root first in a hidden line.

/// README.md
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct Readme;

/// The guide's introduction.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/introduction.md")]
pub struct IntroductionChapter;

/// The guide's chapter on installing.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/install.md")]
pub struct InstallChapter;

/// The guide's chapter on the RMP and its conventions.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/rmp.md")]
pub struct RmpChapter;

/// The guide's chapter on loading robots.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/robots.md")]
pub struct RobotsChapter;

/// The guide's chapter on reducing logs.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/logs.md")]
pub struct LogsChapter;

/// The guide's command-line reference (the CLI crate's README).
#[cfg(doctest)]
#[doc = include_str!("../../crates/rmp-cli/README.md")]
pub struct CliChapter;

/// The guide's chapter on the Python API.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/python.md")]
pub struct PythonChapter;

/// The guide's chapter on embedding in Rust.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/rust.md")]
pub struct RustChapter;

/// The guide's chapter on balance control and push recovery.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/balance.md")]
pub struct BalanceChapter;

/// The guide's chapter on benchmarks.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/benchmarks.md")]
pub struct BenchmarksChapter;

/// The guide's chapter on robustness.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/robustness.md")]
pub struct RobustnessChapter;

/// The guide's chapter on known limits.
#[cfg(doctest)]
#[doc = include_str!("../../docs/book/src/limits.md")]
pub struct LimitsChapter;

//! The command line, declared in one place (clap derive).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// The exit codes' text: one literal, so that [`EXIT_CODES`] and
/// `reduce --help`'s longer text (`concat!`) share it.
macro_rules! exit_codes {
    () => {
        "\
Exit codes:
  0  success
  1  error: missing or unreadable file, not a ROS 2 log, no joint states,
     missing joints, unusable URDF, nothing could be reduced (one line on stderr;
     with several inputs: some failed, each named)
  2  usage error (bad or missing arguments)
  3  the log is truncated or corrupt part-way: everything readable before the
     damage was reduced and written, and a warning says \"truncated\" and how
     many messages were recovered"
    };
}

/// Exit codes, shown by `--help` (and documented in the README).
pub const EXIT_CODES: &str = exit_codes!();

/// Reaction Mass Pendulum (RMP) reduction of humanoid robots: URDF models and
/// ROS 2 MCAP logs.
#[derive(Debug, Parser)]
#[command(name = "rmp-cli", version, about, long_about = None, after_help = EXIT_CODES)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Summarize a robot model and its RMP at the zero pose.
    #[command(after_help = EXIT_CODES)]
    Inspect(InspectArgs),
    /// Reduce ROS 2 logs (MCAP, .db3, bag directories) or OpenSim motions (.mot, .sto) to RMP trajectories (MCAP for Foxglove, CSV or Parquet).
    #[command(after_help = REDUCE_HELP)]
    Reduce(Box<ReduceArgs>),
    /// Draw a reduced trajectory (an rmp MCAP, CSV or Parquet output) as PNG
    /// or SVG: ground tracks, leg, ellipsoid and momentum over time.
    #[command(after_help = EXIT_CODES)]
    Plot(PlotArgs),
    /// Write a synthetic rosbag2-style MCAP log of the shipped humanoid doing a
    /// sumo-style motion (the demo log).
    #[command(after_help = EXIT_CODES)]
    Simulate(SimulateArgs),
}

/// `rmp-cli inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// URDF file; the shipped humanoid when omitted.
    pub urdf: Option<PathBuf>,
    /// Robot file, URDF, MJCF (MuJoCo XML) or OpenSim (.osim), told apart by its root element.
    #[arg(long, value_name = "PATH", conflicts_with = "urdf")]
    pub model: Option<PathBuf>,
    /// Fix the base in the world (default: floating for URDF; for MJCF,
    /// floating when the top-level body has a free joint).
    #[arg(long)]
    pub fixed_base: bool,
    /// Refuse what is otherwise a warning (a non-physical link inertia, an
    /// inverted joint range, a mimic joint without a movable leader).
    #[arg(long)]
    pub strict: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Output formats of `reduce`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// MCAP (zstd): `/rmp/state` rmp.State (protobuf, or JSON with --state-encoding json), `/rmp/scene` foxglove.SceneUpdate, metadata.
    Mcap,
    /// CSV: one row per sample, header first.
    Csv,
    /// Parquet (zstd): the CSV's columns, float64 (int64 times, boolean flags).
    Parquet,
}

/// Message encodings of `/rmp/state` in the MCAP output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StateEncoding {
    /// Protobuf `rmp.State`, its schema in the file (a third of the JSON's bytes, faster to write).
    Protobuf,
    /// JSON with a JSON schema, for tools that read JSON messages only.
    Json,
}

impl From<StateEncoding> for rmp_reduce::output::mcap::StateEncoding {
    fn from(e: StateEncoding) -> Self {
        match e {
            StateEncoding::Protobuf => Self::Protobuf,
            StateEncoding::Json => Self::Json,
        }
    }
}

impl From<Format> for rmp_reduce::OutputFormat {
    fn from(f: Format) -> Self {
        match f {
            Format::Mcap => Self::Mcap,
            Format::Csv => Self::Csv,
            Format::Parquet => Self::Parquet,
        }
    }
}

const REDUCE_HELP: &str = concat!(
    "\
Input: ROS 2 logs (cdr): an .mcap file, a .db3 file (rosbag2 sqlite3) or a
rosbag2 bag directory (metadata.yaml beside its storage files, split files read
in order). Several inputs are reduced in parallel (--jobs) into -o OUT_DIR, one
OUT_DIR/<stem>.<ext> each (a bag directory's stem is its name); a failing input
does not stop the others, and a table sums each up. Joint states:
sensor_msgs/msg/JointState, matched by name; every JointState topic is merged
by time (a joint missing from a message keeps its latest value) unless
--joints-topic names the ones to merge. Base pose: /tf (tf2_msgs/msg/TFMessage, chain from the world
frame to the base frame, /tf_static included), or --base-topic with a
geometry_msgs/msg/PoseStamped or nav_msgs/msg/Odometry; interpolated at each
joint-state time by C2 quintic Hermite splines (position, and quaternion
components renormalized). Samples more than 2 pose periods outside the pose
stream, or inside a gap of more than 4 periods, are skipped and reported.
Robot: --model (URDF or MJCF; --urdf is an alias), else the log's
/robot_description (std_msgs/msg/String).

OpenSim motions: a LOG ending in .mot or .sto is an OpenSim table (IK, RRA,
CMC or forward-simulation coordinates; header up to 'endheader', a 'time'
column, columns named by coordinate) reduced with --model subject.osim.
Coordinates the table lacks keep the model's default value. Angles are in
degrees if the header says inDegrees=yes or has no inDegrees line, radians if
inDegrees=no; --angles deg|rad overrides both (a warning flags a file that says
radians but holds angles beyond 2 pi). --speeds FILE.sto gives measured
velocities (the same rows). --grf FILE.mot adds the force plates (OpenSim
external loads: [P]ground_force_vx/vy/vz, [P]ground_force_px/py/pz,
[P]ground_torque_x/y/z, any number of plates by prefix P) as the fields
measured_force and measured_cop (NaN without --grf), and the summary prints the
RMS and max distance between the kinematic and the measured CoP. Outputs are in
a Z-up world: OpenSim's Y-up ground turned +90 deg about x (world x = OpenSim x,
forward; y = -OpenSim z, left; z = OpenSim y, up); the ground plane is
z = --ground-height, normal to gravity.

Times: sample times are the header stamps (the log time when a stamp is zero).
--start/--end filter on log time, inclusive: an integer is nanoseconds
(1700000000123456789 or 1700000000123456789ns); a number with a decimal point
or an 's' suffix is seconds (1700000000.5, 12s); 'ms' and 'us' suffixes work too.

Derivatives: joint velocity from JointState.velocity when present, else 3-point
central differences on the (non-uniform) sample times; joint accelerations,
the base body twist and its rate by central differences (one-sided at the ends
and next to gaps of more than 5 sample periods). A sample with NaN or inf is
skipped and counted.

Output: OUT defaults to LOG with the extension .rmp.mcap, .rmp.csv or
.rmp.parquet (--format, else OUT's extension); it is written to a temporary
file in the same directory and renamed at the end, so a failed run leaves
nothing behind. Parquet has the CSV's columns: int64 times, float64 numbers
(NaN where the CSV has nan), the flight flag as boolean; zstd, row groups of
65536 rows, the run's provenance as rmp.* entries of the file's key-value
metadata and of the Arrow schema's, each column's description and unit in its
Arrow field metadata. The semi-axes (semi_axis_x, _y, _z in every output and
in the summary) are along the ellipsoid's own axes, not sorted by size.

",
    exit_codes!()
);

/// `rmp-cli reduce`.
#[derive(Debug, Args)]
pub struct ReduceArgs {
    /// The ROS 2 logs: .mcap files, .db3 files or rosbag2 bag directories;
    /// or OpenSim motion tables (.mot, .sto) with --model subject.osim.
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,
    /// Robot file, URDF or MJCF (told apart by the root element); default: the
    /// log's /robot_description. `--urdf` is the same option. For an OpenSim
    /// motion table, its OpenSim model (.osim).
    #[arg(long, visible_alias = "urdf", value_name = "PATH")]
    pub model: Option<PathBuf>,
    /// Scenes per second of log time in the MCAP output (`/rmp/scene`, for
    /// Foxglove's 3D panel); 0 writes no scene. `/rmp/state` has every sample.
    #[arg(long, value_name = "HZ", default_value_t = 60.0, allow_negative_numbers = true)]
    pub scene_rate: f64,
    /// Message encoding of `/rmp/state` in the MCAP output: the same fields
    /// and names either way (plot `/rmp/state.cop.x` in Foxglove).
    #[arg(long, value_enum, value_name = "ENCODING", default_value_t = StateEncoding::Protobuf)]
    pub state_encoding: StateEncoding,
    /// Output file, or a directory (an existing one, a path ending in `/`, or
    /// any path with several inputs) for OUT_DIR/STEM.EXT per input
    /// (default: beside each LOG, with extension .rmp.mcap, .rmp.csv or .rmp.parquet).
    #[arg(short, long, value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// Inputs reduced at once (default: every core).
    #[arg(short, long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: Option<u16>,
    /// Output format (default: from the OUT extension, else mcap).
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Joint-state topic; repeat it to merge several (default: every
    /// sensor_msgs/msg/JointState topic of the log, merged by time, a joint
    /// missing from one message taking its latest value).
    #[arg(long = "joints-topic", value_name = "TOPIC")]
    pub joints_topics: Vec<String>,
    /// Base-pose topic: PoseStamped, Odometry or TFMessage (default: /tf).
    #[arg(long)]
    pub base_topic: Option<String>,
    /// Base frame in /tf (default: the URDF root link).
    #[arg(long)]
    pub base_frame: Option<String>,
    /// World frame in /tf (default: the root of the tf tree above the base frame,
    /// normally `world` or `odom`).
    #[arg(long)]
    pub world_frame: Option<String>,
    /// The robot's base is fixed at the world origin: no base pose needed.
    #[arg(long)]
    pub fixed_base: bool,
    /// Refuse a robot model with what is otherwise a load warning (a
    /// non-physical link inertia, an inverted joint range, ...).
    #[arg(long)]
    pub strict: bool,
    /// Ground height along +z in the world frame, for the CoP (m).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub ground_height: f64,
    /// First log time to reduce (inclusive); see the time formats below.
    #[arg(long, value_parser = parse_time)]
    pub start: Option<u64>,
    /// Last log time to reduce (inclusive).
    #[arg(long, value_parser = parse_time)]
    pub end: Option<u64>,
    /// Force plates of an OpenSim motion: an external-loads .mot
    /// (ground_force_v*, ground_force_p*, ground_torque_*, per plate prefix).
    #[arg(long, value_name = "FILE.mot")]
    pub grf: Option<PathBuf>,
    /// Coordinate speeds of an OpenSim motion (.sto, the same rows): measured
    /// velocities instead of finite differences.
    #[arg(long, value_name = "FILE.sto")]
    pub speeds: Option<PathBuf>,
    /// The unit of an OpenSim motion's angles (and speeds), overriding the
    /// files' inDegrees: deg or rad.
    #[arg(long, value_name = "deg|rad", value_parser = parse_angles)]
    pub angles: Option<rmp_reduce::input::motion::AngleUnit>,
    /// No progress bar and no summary line (warnings and errors still print).
    #[arg(short, long)]
    pub quiet: bool,
}

fn parse_angles(s: &str) -> Result<rmp_reduce::input::motion::AngleUnit, String> {
    s.parse()
}

/// `rmp-cli plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The reduced trajectory: an rmp MCAP, CSV or Parquet output of `reduce`.
    pub reduced: PathBuf,
    /// The picture: `.png` or `.svg`.
    #[arg(short, long, default_value = "rmp.png")]
    pub output: PathBuf,
    /// No summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `rmp-cli simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Output MCAP file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Duration (s).
    #[arg(long, default_value_t = 4.0)]
    pub duration: f64,
    /// Joint-state rate (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub joint_rate: f64,
    /// /tf rate (Hz), deliberately different from the joint-state rate.
    #[arg(long, default_value_t = 60.0)]
    pub tf_rate: f64,
    /// Time of the first sample (ns since the epoch).
    #[arg(long, default_value_t = 1_700_000_000_000_000_000)]
    pub start_time: u64,
}

/// Parses a time for `--start/--end`: integer nanoseconds (optional `ns`), or
/// seconds with a decimal point or an `s` suffix, or `ms`/`us` suffixes.
pub fn parse_time(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let (number, scale): (&str, f64) = if let Some(n) = t.strip_suffix("ns") {
        (n, 1.0)
    } else if let Some(n) = t.strip_suffix("us") {
        (n, 1e3)
    } else if let Some(n) = t.strip_suffix("ms") {
        (n, 1e6)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1e9)
    } else if t.contains(['.', 'e', 'E']) {
        (t, 1e9)
    } else {
        (t, 1.0)
    };
    let number = number.trim();
    if scale == 1.0 && !number.contains(['.', 'e', 'E']) {
        return number
            .parse::<u64>()
            .map_err(|e| format!("'{text}' is not a time in nanoseconds: {e}"));
    }
    let value: f64 = number.parse().map_err(|e| format!("'{text}' is not a number: {e}"))?;
    let ns = value * scale;
    if !ns.is_finite() || ns < 0.0 || ns > u64::MAX as f64 {
        return Err(format!("'{text}' is not a time between 0 and {} ns", u64::MAX));
    }
    Ok(ns.round() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times() {
        assert_eq!(parse_time("1700000000123456789"), Ok(1_700_000_000_123_456_789));
        assert_eq!(parse_time("15ns"), Ok(15));
        assert_eq!(parse_time("1.5"), Ok(1_500_000_000));
        assert_eq!(parse_time("12s"), Ok(12_000_000_000));
        assert_eq!(parse_time("250ms"), Ok(250_000_000));
        assert_eq!(parse_time("3us"), Ok(3_000));
        assert!(parse_time("-1").is_err());
        assert!(parse_time("abc").is_err());
        assert!(parse_time("1e400").is_err());
    }

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}

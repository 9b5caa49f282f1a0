//! The reduction: a ROS 2 log (MCAP, `.db3` or a bag directory) to an RMP
//! trajectory.
//!
//! The pipeline streams; memory is bounded whatever the log's size:
//!
//! 1. [`crate::input::log`] delivers the joint-state and base-pose messages one
//!    at a time (in log-time order when the storage is indexed).
//! 2. Each `JointState` is decoded, matched to the model's joints by name and
//!    checked (NaN/inf, array lengths, increasing time); bad samples are
//!    skipped and counted. Joint states of several topics are merged
//!    ([`crate::input::joints::JointMerger`]).
//! 3. It waits in a small queue until the base-pose stream ([`crate::input::tf`],
//!    [`crate::interp`]) can give its pose (the interpolation needs two poses
//!    after it), at most [`PENDING_LIMIT`] samples.
//! 4. A 3-sample window gives velocities (unless measured) and accelerations
//!    by finite differences ([`crate::diff::Differentiator`]).
//! 5. [`crate::record::BlockReducer`] reduces the states in blocks of
//!    [`crate::record::BLOCK`] (one batch call of `rmp-core` each; the last,
//!    partial block at the end of the log), and a [`crate::output::Sink`]
//!    writes each record.

use std::collections::{BTreeMap, BTreeSet, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rmp_core::algorithm::Ground;
use rmp_core::{BaseKind, LoadOptions, Model, Se3};
use sha2::{Digest, Sha256};

use crate::diff::Differentiator;
use crate::error::{ReduceError, Result, ResultExt, SkipReason};
use crate::input::joints::{JointMerger, JointSample, Update};
use crate::input::log::LogInput;
use crate::input::mcap::{Flow, MsgRef, ReadFilter};
use crate::input::motion::{is_motion_path, AngleUnit};
use crate::input::ros_msgs::{self, is_type_name, normalize_type_name, type_names};
use crate::input::tf::{self, BaseSource};
use crate::interp::{PoseTrack, Query};
use crate::output::{Collected, RunInfo, Sink};
use crate::record::{BlockReducer, RmpRecord};

/// Joint samples waiting for their base pose, at most.
pub const PENDING_LIMIT: usize = 20_000;
/// Base poses are read this long (ns) before `--start` and after `--end`.
pub const POSE_MARGIN: u64 = 2_000_000_000;
/// The robot-description topic.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";

/// What to reduce, and how.
#[derive(Debug, Clone)]
pub struct ReduceOptions {
    /// The log: an MCAP file, a `.db3` file or a rosbag2 bag directory.
    pub log: PathBuf,
    /// Robot file, URDF or MJCF told apart by the root element (else the
    /// log's `/robot_description`).
    pub model: Option<PathBuf>,
    /// Joint-state topics, merged; empty: every `sensor_msgs/msg/JointState`
    /// topic of the log.
    pub joints_topics: Vec<String>,
    /// Base-pose topic (`None`: `/tf`).
    pub base_topic: Option<String>,
    /// Base frame (`None`: the URDF root link).
    pub base_frame: Option<String>,
    /// World frame (`None`: the tf root).
    pub world_frame: Option<String>,
    /// Fixed base: no pose needed.
    pub fixed_base: bool,
    /// Refuse a robot model with load warnings (see `rmp_core::LoadOptions`).
    pub strict: bool,
    /// Ground height (m).
    pub ground_height: f64,
    /// First log time (ns, inclusive).
    pub start: Option<u64>,
    /// Last log time (ns, inclusive).
    pub end: Option<u64>,
    /// The program named in the output's metadata (`rmp-cli 0.1.0`).
    pub tool: String,
    /// Force plates of a motion table: an OpenSim external-loads `.mot`
    /// ([`crate::input::grf`]).
    pub grf: Option<PathBuf>,
    /// Coordinate speeds of a motion table (an OpenSim `.sto`, the same
    /// rows): measured velocities instead of finite differences.
    pub speeds: Option<PathBuf>,
    /// The unit of a motion table's angles, overriding its `inDegrees`.
    pub angles: Option<AngleUnit>,
}

impl ReduceOptions {
    /// Defaults for `log`.
    pub fn new(log: impl Into<PathBuf>) -> Self {
        Self {
            log: log.into(),
            model: None,
            joints_topics: Vec::new(),
            base_topic: None,
            base_frame: None,
            world_frame: None,
            fixed_base: false,
            strict: false,
            ground_height: 0.0,
            start: None,
            end: None,
            tool: format!("rmp-reduce {}", env!("CARGO_PKG_VERSION")),
            grf: None,
            speeds: None,
            angles: None,
        }
    }
}

/// What a reduction did.
#[derive(Debug, Clone)]
pub struct ReduceSummary {
    /// Samples skipped, by reason.
    pub skipped: BTreeMap<SkipReason, u64>,
    /// Provenance and counts (also written as metadata).
    pub info: RunInfo,
    /// Messages read from the log.
    pub messages: u64,
    /// Damage that ended the read early, if any.
    pub damage: Option<String>,
    /// Wall time.
    pub elapsed: Duration,
}

/// Reads a robot description (URDF text) from the log's `/robot_description`.
///
/// # Errors
/// The log cannot be read ([`ReduceError::Io`], [`ReduceError::MalformedLog`]),
/// or has no usable description ([`ReduceError::MissingData`]).
pub fn robot_description_from_log(log: &Path) -> Result<String> {
    robot_description_from(&LogInput::open(log)?)
}

fn robot_description_from(log: &LogInput) -> Result<String> {
    let mut text: Option<String> = None;
    let mut problem: Option<String> = None;
    let filter = ReadFilter {
        topics: Some([ROBOT_DESCRIPTION_TOPIC.to_string()].into_iter().collect()),
        ..Default::default()
    };
    let report = log.read_messages(&filter, &mut |_, _| {}, |m| {
        let ty = normalize_type_name(m.schema_name);
        if ty != type_names::STRING || m.message_encoding != "cdr" {
            problem = Some(format!(
                "{ROBOT_DESCRIPTION_TOPIC} has type '{}' ({}), expected {} (cdr)",
                m.schema_name,
                m.message_encoding,
                type_names::STRING
            ));
            return Ok(Flow::Stop);
        }
        match ros_msgs::decode::<ros_msgs::RosString>(m.data) {
            Ok(s) => {
                text = Some(s.data);
                Ok(Flow::Stop)
            }
            Err(e) => {
                problem = Some(format!("{ROBOT_DESCRIPTION_TOPIC} message #{}: {e}", m.index));
                Ok(Flow::Continue)
            }
        }
    })?;
    if let Some(t) = text {
        return Ok(t);
    }
    let mut msg = format!("no robot model: pass --model (or --urdf; URDF or MJCF), or record {ROBOT_DESCRIPTION_TOPIC} (std_msgs/msg/String) in the log");
    if let Some(p) = problem {
        msg = format!("{msg} ({p})");
    }
    if let Some(d) = report.damage {
        msg = format!("{msg}; the log is damaged ({d})");
    }
    Err(ReduceError::MissingData(msg))
}

/// SHA-256 of `text`, hex.
pub fn sha256_hex(text: &str) -> String {
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The streaming state of one reduction.
struct Pipeline<'m, 'w, S> {
    /// The joint-state topics (`None`: every topic of type JointState).
    joint_topics: Option<BTreeSet<String>>,
    /// How many joint-state topics the log has, when known.
    expected_topics: Option<usize>,
    merger: JointMerger,
    /// Topic indices (of the merger) whose type has been checked.
    checked_topics: Vec<bool>,
    /// The stamp being merged: (stamp, log time).
    open_stamp: Option<(i64, u64)>,
    /// The topics that gave the open stamp.
    open_topics: Vec<usize>,
    base: Option<BaseSource>,
    /// The topics `base` reads.
    base_topics: Vec<String>,
    fixed_track: PoseTrack,
    pending: VecDeque<JointSample>,
    /// Samples used, their storage kept for the next ones.
    spare: Vec<JointSample>,
    diff: Differentiator,
    reducer: BlockReducer<'m>,
    sink: S,
    frame: String,
    window: (u64, u64),
    last_t: Option<i64>,
    skipped: BTreeMap<SkipReason, u64>,
    written: u64,
    flight: u64,
    joint_messages: u64,
    first_decode_error: Option<String>,
    first_reduce_error: Option<String>,
    warn: &'w mut dyn FnMut(String),
}

impl<S: Sink> Pipeline<'_, '_, S> {
    fn skip(&mut self, reason: SkipReason) {
        *self.skipped.entry(reason).or_insert(0) += 1;
    }

    fn track(&self) -> &PoseTrack {
        match &self.base {
            Some(b) => &b.track,
            None => &self.fixed_track,
        }
    }

    fn on_message(&mut self, m: MsgRef<'_>) -> Result<Flow> {
        let is_joint_state = match &self.joint_topics {
            Some(topics) => topics.contains(m.topic),
            None => is_type_name(m.schema_name, type_names::JOINT_STATE),
        };
        if is_joint_state {
            self.on_joint_state(&m)?;
        } else if let Some(base) = self
            .base
            .as_mut()
            .filter(|_| self.base_topics.iter().any(|t| t == m.topic))
        {
            base.on_message(&m)
                .with_prefix(|| format!("message #{} at log time {}", m.index, m.log_time))?;
            for w in base.warnings.drain(..) {
                (self.warn)(w);
            }
        }
        self.drain(false)?;
        Ok(Flow::Continue)
    }

    fn on_joint_state(&mut self, m: &MsgRef<'_>) -> Result<()> {
        let topic = self.merger.topic_index(m.topic);
        if topic >= self.checked_topics.len() {
            self.checked_topics.resize(topic + 1, false);
        }
        if !self.checked_topics[topic] {
            let ty = normalize_type_name(m.schema_name);
            if ty != type_names::JOINT_STATE {
                return Err(ReduceError::MalformedLog(format!(
                    "{} has type '{}', expected {}",
                    m.topic,
                    m.schema_name,
                    type_names::JOINT_STATE
                )));
            }
            if m.message_encoding != "cdr" {
                return Err(ReduceError::MalformedLog(format!(
                    "{} has message encoding '{}', expected 'cdr'",
                    m.topic, m.message_encoding
                )));
            }
            self.checked_topics[topic] = true;
        }
        if m.log_time < self.window.0 || m.log_time > self.window.1 {
            return Ok(());
        }
        self.joint_messages += 1;
        let js = match ros_msgs::JointStateView::parse(m.data) {
            Ok(js) => js,
            Err(e) => {
                if self.first_decode_error.is_none() {
                    self.first_decode_error = Some(format!(
                        "{} message #{} at log time {}: {e}",
                        m.topic, m.index, m.log_time
                    ));
                }
                self.skip(SkipReason::CorruptJointState);
                return Ok(());
            }
        };
        let t = tf::stamp_or_log_time(js.stamp, m.log_time);
        // one sample per stamp: a later stamp closes the open one; a topic
        // cannot give the same stamp twice, nor go back in time
        let late = match self.open_stamp {
            Some((open, _)) => t < open || (t == open && self.open_topics.contains(&topic)),
            None => self.last_t.is_some_and(|last| t <= last),
        };
        if late {
            self.skip(SkipReason::NonIncreasingTimestamp);
            return Ok(());
        }
        if self.open_stamp.is_some_and(|(open, _)| t > open) {
            self.close_stamp();
        }
        if let Update::Skip(reason) = self.merger.update(topic, &js, &mut *self.warn) {
            self.skip(reason);
            return Ok(());
        }
        if self.expected_topics.is_some_and(|n| self.merger.topics_seen() >= n) {
            let uncovered = self.merger.uncovered();
            if !uncovered.is_empty() {
                return Err(self
                    .merger
                    .missing_error(&uncovered)
                    .context(format!("message #{} at log time {}", m.index, m.log_time)));
            }
        }
        self.open_stamp.get_or_insert((t, m.log_time));
        self.open_topics.push(topic);
        Ok(())
    }

    /// The merged joint vector at the open stamp becomes a sample.
    fn close_stamp(&mut self) {
        let Some((t, log_time)) = self.open_stamp.take() else {
            return;
        };
        self.open_topics.clear();
        let mut sample = self.spare.pop().unwrap_or_default();
        if self.merger.sample_into(log_time, t, &mut sample) {
            self.last_t = Some(t);
            self.pending.push_back(sample);
        } else {
            self.spare.push(sample);
            self.skip(SkipReason::MissingJoints);
        }
    }

    /// Resolves pending samples whose pose is known (all of them at the end).
    fn drain(&mut self, at_end: bool) -> Result<()> {
        while let Some(front) = self.pending.front() {
            let t = front.t;
            let answer = self.track().query(t);
            if answer == Query::Wait && !at_end && self.pending.len() <= PENDING_LIMIT {
                break;
            }
            let Some(sample) = self.pending.pop_front() else {
                break;
            };
            match answer {
                Query::Pose(base) => self.diff.push(&sample, base),
                Query::Skip(reason) => self.skip(reason.skip_reason()),
                Query::Wait => self.skip(SkipReason::PoseLag),
            }
            self.spare.push(sample);
            if let Some(b) = self.base.as_mut() {
                b.track.discard_before(t);
            }
            self.reduce_ready(false)?;
        }
        if at_end {
            self.diff.flush();
            self.reduce_ready(true)?;
        }
        Ok(())
    }

    /// Hands the differentiated samples to the block reducer, and the
    /// records of each block to the sink; `flush`: the partial block too
    /// (at the end of the log, or before the output's frame changes).
    fn reduce_ready(&mut self, flush: bool) -> Result<()> {
        let Self {
            diff,
            reducer,
            sink,
            frame,
            written,
            flight,
            first_reduce_error,
            skipped,
            ..
        } = self;
        let mut out = |stamp: u64, result: std::result::Result<RmpRecord, rmp_core::RmpError>| -> Result<()> {
            match result {
                Ok(rec) => {
                    sink.write(&rec, frame)?;
                    *written += 1;
                    *flight += u64::from(rec.flight);
                }
                Err(e) => {
                    if first_reduce_error.is_none() {
                        *first_reduce_error = Some(format!("sample at {stamp} ns: {e}"));
                    }
                    *skipped.entry(SkipReason::ReductionFailed).or_insert(0) += 1;
                }
            }
            Ok(())
        };
        for ks in diff.ready() {
            reducer.push(ks, &mut out)?;
        }
        diff.clear_ready();
        if flush {
            reducer.flush(&mut out)?;
        }
        Ok(())
    }
}

/// Reduces the log of `opts` into the sink that `make_sink` opens (called
/// once the robot and the log are known to be usable), and returns what the
/// sink gives back with the run's summary. A motion table (`.mot` / `.sto`)
/// is reduced by [`crate::motion::reduce_motion`].
///
/// `progress(done, total)` reports bytes; `warn` gets each warning once.
///
/// # Errors
/// Fatal problems (unreadable or non-MCAP log, no robot, missing joints, no
/// sample reduced); the sink is then dropped unfinished (no output left).
pub fn reduce_log<S: Sink>(
    opts: &ReduceOptions,
    make_sink: impl FnOnce() -> Result<S>,
    progress: &mut dyn FnMut(u64, u64),
    warn: &mut dyn FnMut(String),
) -> Result<(S::Output, ReduceSummary)> {
    if is_motion_path(&opts.log) {
        return crate::motion::reduce_motion(opts, make_sink, progress, warn);
    }
    let motion_only = [
        (opts.grf.is_some(), "--grf"),
        (opts.speeds.is_some(), "--speeds"),
        (opts.angles.is_some(), "--angles"),
    ];
    if let Some((_, name)) = motion_only.iter().find(|(given, _)| *given) {
        return Err(ReduceError::InvalidOptions(format!(
            "{name} applies to OpenSim motion tables (.mot / .sto), not to the robot log {}",
            opts.log.display()
        )));
    }
    let started = Instant::now();
    // the log first: a clear error for a missing file or one that is not a log
    let log = LogInput::open(&opts.log)?;
    let known_topics = log.topics()?;

    // the robot
    let urdf_text = match &opts.model {
        Some(p) => rmp_core::model::read_robot_file(p).map_err(|error| match error {
            rmp_core::RmpError::Io { kind, message } => ReduceError::io_kind(kind, message),
            error => ReduceError::Model {
                context: format!("--model {}", p.display()),
                error,
            },
        })?,
        None => robot_description_from(&log)?,
    };
    let format = rmp_core::model::robot_format(&urdf_text);
    let urdf_source = match (&opts.model, format) {
        (Some(p), Some(rmp_core::model::RobotFormat::Mjcf)) => format!("--model {}", p.display()),
        (Some(p), _) => format!("--urdf {}", p.display()),
        (None, _) => ROBOT_DESCRIPTION_TOPIC.to_string(),
    };
    let kind = if opts.fixed_base {
        BaseKind::Fixed
    } else {
        BaseKind::Floating
    };
    let model = match format {
        // MJCF: its includes beside the file; the base as the file says unless --fixed-base
        Some(rmp_core::model::RobotFormat::Mjcf) => {
            let dir = opts.model.as_deref().and_then(Path::parent).unwrap_or(Path::new("."));
            Model::from_mjcf_str(&urdf_text, dir).map(|m| if opts.fixed_base { m.with_base_kind(kind) } else { m })
        }
        // An OpenSim model's motions are OpenSim tables, not robot logs:
        // refused here rather than misread as a URDF.
        Some(rmp_core::model::RobotFormat::Osim) => Err(rmp_core::RmpError::InvalidModel(
            "an OpenSim model (.osim) reduces OpenSim motion tables (.mot / .sto: \
             rmp-cli reduce trial.mot --model subject.osim), not robot logs"
                .into(),
        )),
        _ => Model::from_urdf_str_with(
            &urdf_text,
            &LoadOptions {
                base_kind: kind,
                strict: opts.strict,
            },
        ),
    }
    .map_err(|error| ReduceError::Model {
        context: format!("robot from {urdf_source}"),
        error,
    })?;
    for w in model.warnings() {
        warn(format!("robot from {urdf_source}: {w}"));
    }
    let root = model.link_names().next().unwrap_or("base_link").to_string();
    // frames that locate the base: --base-frame, else the root link and the links welded to it
    let candidates: Vec<(String, Se3)> = match &opts.base_frame {
        Some(f) => {
            let offset = match model.frame_id(f) {
                Ok(id) => {
                    let frame = &model.frames()[id];
                    if frame.body != 0 {
                        return Err(ReduceError::InvalidOptions(format!(
                            "--base-frame {f} is not rigidly attached to the URDF root link {root}"
                        )));
                    }
                    frame.body_from_frame
                }
                Err(_) => Se3::identity(),
            };
            vec![(f.clone(), offset)]
        }
        None => {
            let mut c = vec![(root.clone(), Se3::identity())];
            c.extend(
                model
                    .frames()
                    .iter()
                    .filter(|fr| fr.body == 0 && fr.name != root)
                    .map(|fr| (fr.name.clone(), fr.body_from_frame)),
            );
            c
        }
    };
    let base_frame = candidates[0].0.clone();

    // topics
    let base = (!opts.fixed_base).then(|| {
        BaseSource::with_candidates(
            opts.base_topic.as_deref().unwrap_or(tf::TF_TOPIC),
            candidates,
            opts.world_frame.as_deref(),
        )
    });
    // the joint-state topics: as asked, else every JointState topic (when the
    // log says which; else each message's type decides)
    let joint_topics: Option<BTreeSet<String>> = if opts.joints_topics.is_empty() {
        known_topics.as_ref().map(|known| {
            known
                .iter()
                .filter(|t| normalize_type_name(&t.type_name) == type_names::JOINT_STATE)
                .map(|t| t.name.clone())
                .collect()
        })
    } else {
        Some(opts.joints_topics.iter().cloned().collect())
    };
    if let Some(known) = &known_topics {
        let present: HashSet<&str> = known.iter().map(|t| t.name.as_str()).collect();
        let list = || {
            let mut all: Vec<&str> = present.iter().copied().collect();
            all.sort_unstable();
            all.join(", ")
        };
        if let Some(absent) = opts.joints_topics.iter().find(|t| !present.contains(t.as_str())) {
            return Err(ReduceError::MissingData(format!(
                "no joint states: the log has no topic {absent} (its topics: {})",
                list()
            )));
        }
        if joint_topics.as_ref().is_some_and(BTreeSet::is_empty) {
            return Err(ReduceError::MissingData(format!(
                "no joint states: the log has no {} topic (its topics: {})",
                type_names::JOINT_STATE,
                list()
            )));
        }
        if let Some(b) = &base {
            if !present.contains(b.topic()) {
                return Err(ReduceError::MissingData(format!(
                    "no base pose: the log has no topic {} (use --base-topic for a PoseStamped/Odometry topic, or --fixed-base)",
                    b.topic()
                )));
            }
        }
    }
    let topics: Option<BTreeSet<String>> = joint_topics.as_ref().map(|j| {
        let mut t = j.clone();
        if let Some(b) = &base {
            t.extend(b.topics());
        }
        t
    });
    let mut fixed_track = PoseTrack::new();
    fixed_track.set_constant(Se3::identity());

    let mut info = RunInfo {
        tool: opts.tool.clone(),
        input: opts
            .log
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        urdf_source,
        urdf_sha256: sha256_hex(&urdf_text),
        robot: model.name().to_string(),
        joints_topics: joint_topics.iter().flatten().cloned().collect(),
        base_source: base
            .as_ref()
            .map_or_else(|| "fixed".to_string(), |b| b.topic().to_string()),
        topics: topics.iter().flatten().cloned().collect(),
        base_frame: base_frame.clone(),
        ..Default::default()
    };

    let sink = make_sink()?;
    let start = opts.start.unwrap_or(0);
    let end = opts.end.unwrap_or(u64::MAX);
    if start > end {
        return Err(ReduceError::InvalidOptions("--start is after --end".into()));
    }
    let expected_topics = joint_topics.as_ref().map(BTreeSet::len);
    let filter = ReadFilter {
        topics,
        start: opts.start.map(|s| s.saturating_sub(POSE_MARGIN)),
        end: opts.end.map(|e| e.saturating_add(POSE_MARGIN)),
    };
    let mut pipeline = Pipeline {
        joint_topics,
        expected_topics,
        merger: JointMerger::new(&model),
        base_topics: base.as_ref().map(BaseSource::topics).unwrap_or_default(),
        checked_topics: Vec::new(),
        open_stamp: None,
        open_topics: Vec::new(),
        base,
        fixed_track,
        pending: VecDeque::new(),
        spare: Vec::new(),
        diff: Differentiator::for_model(&model),
        reducer: BlockReducer::new(&model, Ground::flat(opts.ground_height)),
        sink,
        frame: opts.world_frame.clone().unwrap_or_else(|| "world".into()),
        window: (start, end),
        last_t: None,
        skipped: BTreeMap::new(),
        written: 0,
        flight: 0,
        joint_messages: 0,
        first_decode_error: None,
        first_reduce_error: None,
        warn,
    };
    if let Some(b) = pipeline.base.as_mut().filter(|_| opts.start.is_some()) {
        // /tf_static is latched at the start of a recording: read it whole
        // even when --start skips the messages before it
        let statics = ReadFilter {
            topics: Some(b.topics().into_iter().filter(|t| t == tf::TF_STATIC_TOPIC).collect()),
            ..Default::default()
        };
        if statics.topics.as_ref().is_some_and(|t| !t.is_empty()) {
            log.read_messages(&statics, &mut |_, _| {}, |m| {
                b.on_message(&m)?;
                Ok(Flow::Continue)
            })
            .with_prefix(|| opts.log.display())?;
        }
    }
    let report = log
        .read_messages(&filter, progress, |m| {
            let flow = pipeline.on_message(m)?;
            if let Some(w) = pipeline.base.as_ref().and_then(BaseSource::world_frame) {
                if pipeline.frame != w {
                    let w = w.to_string();
                    // the samples reduced so far are written in the frame they were reduced in
                    pipeline.reduce_ready(true)?;
                    pipeline.frame = w;
                }
            }
            Ok(flow)
        })
        .with_prefix(|| opts.log.display())?;
    pipeline.close_stamp();
    if let Some(b) = pipeline.base.as_mut() {
        b.track.finish();
    }
    pipeline.drain(true)?;

    // what happened
    if info.joints_topics.is_empty() {
        info.joints_topics = pipeline.merger.topic_names();
    }
    if pipeline.joint_messages == 0 {
        let mut msg = format!(
            "no joint states: no messages on {} in the log",
            if info.joints_topics.is_empty() {
                format!("any {} topic", type_names::JOINT_STATE)
            } else {
                info.joints_topics.join(", ")
            }
        );
        if opts.start.is_some() || opts.end.is_some() {
            msg.push_str(" within --start/--end");
        }
        if let Some(d) = &report.damage {
            msg.push_str(&format!(
                " (the log is damaged after {} messages: {d})",
                report.messages
            ));
        }
        return Err(ReduceError::MissingData(msg));
    }
    if let Some(b) = &pipeline.base {
        if b.stats.corrupt > 0 {
            (pipeline.warn)(format!(
                "{} corrupt base-pose message(s) skipped; first: {}",
                b.stats.corrupt,
                b.stats.first_error.as_deref().unwrap_or("?")
            ));
        }
        if b.stats.invalid > 0 {
            (pipeline.warn)(format!(
                "{} base pose(s) with NaN/inf or a zero quaternion skipped",
                b.stats.invalid
            ));
        }
        if b.track.non_monotonic > 0 {
            (pipeline.warn)(format!(
                "{} base pose(s) not later than the previous one skipped",
                b.track.non_monotonic
            ));
        }
        info.world_frame = b.world_frame().unwrap_or(&pipeline.frame).to_string();
        info.base_frame = b.base_frame().to_string();
    } else {
        info.world_frame = pipeline.frame.clone();
    }
    if let Some(e) = &pipeline.first_decode_error {
        (pipeline.warn)(format!("corrupt joint state(s) skipped; first: {e}"));
    }
    if let Some(e) = &pipeline.first_reduce_error {
        (pipeline.warn)(format!("reduction failed for some samples; first: {e}"));
    }
    info.samples = pipeline.written;
    info.flight_samples = pipeline.flight;
    info.skipped = pipeline
        .skipped
        .iter()
        .map(|(k, v)| (k.describe().to_string(), *v))
        .collect();
    info.damage = report.damage.clone();
    if pipeline.written == 0 {
        let uncovered = pipeline.merger.uncovered();
        if !uncovered.is_empty() {
            return Err(pipeline.merger.missing_error(&uncovered));
        }
        if let Some(reason) = pipeline.base.as_ref().and_then(BaseSource::no_pose_reason) {
            return Err(ReduceError::MissingData(format!("no base pose: {reason}")));
        }
        let reasons = describe_skips(&pipeline.skipped);
        let mut msg = format!(
            "no sample could be reduced ({} joint states read; skipped: {reasons})",
            pipeline.joint_messages
        );
        if let Some(d) = &report.damage {
            msg.push_str(&format!("; the log is damaged: {d}"));
        }
        return Err(ReduceError::MissingData(msg));
    }
    let Pipeline { sink, skipped, .. } = pipeline;
    let output = sink.finish(&info)?;
    let summary = ReduceSummary {
        skipped,
        info,
        messages: report.messages,
        damage: report.damage,
        elapsed: started.elapsed(),
    };
    Ok((output, summary))
}

/// Reduces a log into memory: the states (time order) and the summary.
/// Warnings go to `warn`. This is the entry point of the Python bindings.
///
/// # Errors
/// As [`reduce_log`].
pub fn reduce_to_records(opts: &ReduceOptions, warn: &mut dyn FnMut(String)) -> Result<(Collected, ReduceSummary)> {
    reduce_log(opts, || Ok(Collected::default()), &mut |_, _| {}, warn)
}

/// "3 NaN/inf in a joint state, 1 before the first base pose" (or "none").
pub fn describe_skips(skipped: &BTreeMap<SkipReason, u64>) -> String {
    if skipped.is_empty() {
        return "none".into();
    }
    skipped
        .iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduce_to_records_on_the_demo() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../rmp-cli/data/demo.mcap");
        let mut warnings = Vec::new();
        let (c, summary) = reduce_to_records(&ReduceOptions::new(&demo), &mut |w| warnings.push(w)).unwrap();
        assert_eq!(c.records.len(), 400);
        assert_eq!(summary.info.samples, 400);
        assert_eq!(c.frame, "world");
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!(c.records.windows(2).all(|w| w[0].stamp < w[1].stamp));
    }

    /// A failing sink: every write after the first `ok` fails.
    struct FailAfter {
        ok: usize,
    }

    impl Sink for FailAfter {
        type Output = ();

        fn write(&mut self, _: &crate::RmpRecord, _: &str) -> Result<()> {
            if self.ok == 0 {
                return Err(ReduceError::Output("disk full (test)".into()));
            }
            self.ok -= 1;
            Ok(())
        }

        fn finish(self, _: &RunInfo) -> Result<()> {
            Ok(())
        }
    }

    /// The writer thread changes nothing: the MCAP and CSV files are byte for
    /// byte those of the same sink on one thread; a write error on the writer
    /// thread is the run's error.
    #[test]
    fn threaded_sink_writes_the_same_bytes() {
        use crate::output::mcap::McapOptions;
        use crate::{FileSink, OutputFormat, ThreadedSink};
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../rmp-cli/data/demo.mcap");
        let dir = tempfile::tempdir().unwrap();
        let opts = ReduceOptions::new(&demo);
        for format in [OutputFormat::Mcap, OutputFormat::Csv] {
            let (serial, threaded) = (dir.path().join("serial"), dir.path().join("threaded"));
            let mcap = McapOptions::default();
            reduce_log(
                &opts,
                || FileSink::create(&serial, format, &mcap),
                &mut |_, _| {},
                &mut |_| {},
            )
            .unwrap();
            let make = || ThreadedSink::spawn(FileSink::create(&threaded, format, &mcap)?);
            reduce_log(&opts, make, &mut |_, _| {}, &mut |_| {}).unwrap();
            let (a, b) = (std::fs::read(&serial).unwrap(), std::fs::read(&threaded).unwrap());
            assert!(a.len() > 1000 && a == b, "{format:?}: {} vs {} bytes", a.len(), b.len());
        }
        let err = reduce_log(
            &opts,
            || ThreadedSink::spawn(FailAfter { ok: 50 }),
            &mut |_, _| {},
            &mut |_| {},
        )
        .expect_err("the writer's error");
        assert!(err.to_string().contains("disk full"), "{err}");
    }

    #[test]
    fn sha256_of_abc() {
        assert_eq!(
            sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}

//! `rmp-cli reduce`: a ROS 2 MCAP log to an RMP trajectory.
//!
//! The pipeline streams; memory is bounded whatever the log's size:
//!
//! 1. [`crate::mcap_in`] delivers the joint-state and base-pose messages one
//!    at a time (indexed in log-time order when the file has a summary).
//! 2. Each `JointState` is decoded, matched to the model's joints by name and
//!    checked (NaN/inf, array lengths, increasing time); bad samples are
//!    skipped and counted.
//! 3. It waits in a small queue until the base-pose stream ([`crate::tf`],
//!    [`crate::interp`]) can give its pose (the interpolation needs two poses
//!    after it), at most [`PENDING_LIMIT`] samples.
//! 4. A 3-sample window gives velocities (unless measured) and accelerations
//!    by finite differences ([`Differentiator`]).
//! 5. [`crate::rmp_state::Reducer`] reduces the state, and a
//!    [`crate::output::Sink`] writes it.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet, VecDeque};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rmp_core::spatial::{log_se3, Twist};
use rmp_core::{BaseKind, Model, Se3};
use sha2::{Digest, Sha256};

use crate::cli::{Format, ReduceArgs};
use crate::csv_out::CsvSink;
use crate::diff::fornberg_weights;
use crate::exit::Status;
use crate::figures::{Figures, FiguresSink};
use crate::interp::{PoseTrack, Query};
use crate::mcap_in::{self, Flow, MsgRef, ReadFilter};
use crate::mcap_out::McapSink;
use crate::output::{RunInfo, Sink};
use crate::rmp_state::{KinematicSample, ReduceSkip, Reducer};
use crate::ros_msgs::{self, normalize_type_name, type_names};
use crate::tf::{self, BaseSource};

/// Joint samples waiting for their base pose, at most.
pub const PENDING_LIMIT: usize = 20_000;
/// Base poses are read this long (ns) before `--start` and after `--end`.
pub const POSE_MARGIN: u64 = 2_000_000_000;
/// A joint-state interval longer than this many median periods breaks the
/// finite-difference window (one-sided differences on both sides).
pub const JOINT_GAP_PERIODS: f64 = 5.0;
/// The robot-description topic.
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";

/// What to reduce, and how.
#[derive(Debug, Clone)]
pub struct ReduceOptions {
    /// The log.
    pub log: PathBuf,
    /// URDF file (else `/robot_description`).
    pub urdf: Option<PathBuf>,
    /// Joint-state topic.
    pub joints_topic: String,
    /// Base-pose topic (`None`: `/tf`).
    pub base_topic: Option<String>,
    /// Base frame (`None`: the URDF root link).
    pub base_frame: Option<String>,
    /// World frame (`None`: the tf root).
    pub world_frame: Option<String>,
    /// Fixed base: no pose needed.
    pub fixed_base: bool,
    /// Ground height (m).
    pub ground_height: f64,
    /// First log time (ns, inclusive).
    pub start: Option<u64>,
    /// Last log time (ns, inclusive).
    pub end: Option<u64>,
}

impl ReduceOptions {
    /// Defaults for `log`.
    pub fn new(log: impl Into<PathBuf>) -> Self {
        Self {
            log: log.into(),
            urdf: None,
            joints_topic: "/joint_states".into(),
            base_topic: None,
            base_frame: None,
            world_frame: None,
            fixed_base: false,
            ground_height: 0.0,
            start: None,
            end: None,
        }
    }
}

/// What a reduction did.
#[derive(Debug, Clone)]
pub struct ReduceSummary {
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
/// The log cannot be read, or has no usable description.
pub fn robot_description_from_log(log: &Path) -> Result<String> {
    let mut text: Option<String> = None;
    let mut problem: Option<String> = None;
    let filter = ReadFilter {
        topics: Some([ROBOT_DESCRIPTION_TOPIC.to_string()].into_iter().collect()),
        ..Default::default()
    };
    let report = mcap_in::read_messages(log, &filter, &mut |_, _| {}, |m| {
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
                problem = Some(format!(
                    "{ROBOT_DESCRIPTION_TOPIC} message #{}: {e:#}",
                    m.index
                ));
                Ok(Flow::Continue)
            }
        }
    })?;
    if let Some(t) = text {
        return Ok(t);
    }
    let mut msg = format!("no robot model: pass --urdf, or record {ROBOT_DESCRIPTION_TOPIC} (std_msgs/msg/String) in the log");
    if let Some(p) = problem {
        msg = format!("{msg} ({p})");
    }
    if let Some(d) = report.damage {
        msg = format!("{msg}; the log is damaged ({d})");
    }
    bail!(msg)
}

/// SHA-256 of `text`, hex.
pub fn sha256_hex(text: &str) -> String {
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

// ---------------------------------------------------------------- joints

/// A decoded joint-state sample in model order.
#[derive(Debug, Clone)]
struct JointSample {
    log_time: u64,
    t: i64,
    q: Vec<f64>,
    qd: Option<Vec<f64>>,
}

/// Maps `JointState` names to `q` indices, caching the last name list.
#[derive(Debug)]
struct JointMapper {
    index: HashMap<String, usize>,
    q_names: Vec<String>,
    /// URDF joints that are not in `q` (mimic), so not "unknown".
    known_other: HashSet<String>,
    last_names: Vec<String>,
    last_map: Vec<Option<usize>>,
    last_complete: bool,
    seen_any: bool,
    warned_extra: bool,
}

enum MapOutcome {
    Sample(Vec<f64>, Option<Vec<f64>>),
    Skip(&'static str),
}

impl JointMapper {
    fn new(model: &Model) -> Self {
        let q_names: Vec<String> = model.joint_names().map(str::to_string).collect();
        let index = q_names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        let known_other = model
            .bodies()
            .iter()
            .map(|b| b.joint_name.clone())
            .filter(|n| !n.is_empty())
            .collect();
        Self {
            index,
            q_names,
            known_other,
            last_names: Vec::new(),
            last_map: Vec::new(),
            last_complete: false,
            seen_any: false,
            warned_extra: false,
        }
    }

    /// `Err` is fatal (the first message lacks URDF joints).
    fn map(
        &mut self,
        js: &ros_msgs::JointState,
        topic: &str,
        warn: &mut dyn FnMut(String),
    ) -> Result<MapOutcome> {
        if js.name != self.last_names {
            let mut map = Vec::with_capacity(js.name.len());
            let mut seen = vec![false; self.q_names.len()];
            let mut duplicate = false;
            let mut extra = Vec::new();
            for n in &js.name {
                match self.index.get(n.as_str()) {
                    Some(&i) => {
                        duplicate |= seen[i];
                        seen[i] = true;
                        map.push(Some(i));
                    }
                    None => {
                        if !self.known_other.contains(n.as_str()) {
                            extra.push(n.clone());
                        }
                        map.push(None);
                    }
                }
            }
            let missing: Vec<&str> = self
                .q_names
                .iter()
                .zip(&seen)
                .filter(|(_, s)| !**s)
                .map(|(n, _)| n.as_str())
                .collect();
            if !missing.is_empty() && !self.seen_any {
                bail!(
                    "{topic}: {} URDF joint(s) missing from the joint states: {}",
                    missing.len(),
                    missing.join(", ")
                );
            }
            if !extra.is_empty() && !self.warned_extra {
                self.warned_extra = true;
                warn(format!(
                    "{topic}: ignoring {} joint(s) the URDF does not have: {}",
                    extra.len(),
                    extra.join(", ")
                ));
            }
            self.last_names = js.name.clone();
            self.last_map = map;
            self.last_complete = missing.is_empty() && !duplicate;
            if duplicate {
                self.seen_any = true;
                return Ok(MapOutcome::Skip("duplicate joint names in a JointState"));
            }
        }
        self.seen_any = true;
        if !self.last_complete {
            return Ok(MapOutcome::Skip("URDF joints missing from a JointState"));
        }
        if js.position.len() != js.name.len() {
            return Ok(MapOutcome::Skip("JointState arrays of mismatched lengths"));
        }
        let n = self.q_names.len();
        let mut q = vec![0.0; n];
        let has_velocity = js.velocity.len() == js.name.len();
        let mut qd = if has_velocity {
            Some(vec![0.0; n])
        } else {
            None
        };
        for (k, slot) in self.last_map.iter().enumerate() {
            if let Some(i) = *slot {
                q[i] = js.position[k];
                if let Some(v) = qd.as_mut() {
                    v[i] = js.velocity[k];
                }
            }
        }
        if q.iter().any(|x| !x.is_finite())
            || qd
                .as_ref()
                .is_some_and(|v| v.iter().any(|x| !x.is_finite()))
        {
            return Ok(MapOutcome::Skip("NaN/inf in a joint state"));
        }
        Ok(MapOutcome::Sample(q, qd))
    }
}

// ---------------------------------------------------------------- derivatives

/// A joint sample with its base pose.
#[derive(Debug, Clone)]
struct PosedSample {
    js: JointSample,
    base: Se3,
}

/// Running median of the joint-state intervals (ns).
#[derive(Debug, Default)]
struct Median {
    intervals: VecDeque<i64>,
    value: Option<f64>,
}

impl Median {
    fn push(&mut self, dt: i64) {
        if self.intervals.len() == 31 {
            self.intervals.pop_front();
        }
        self.intervals.push_back(dt);
        let mut v: Vec<i64> = self.intervals.iter().copied().collect();
        v.sort_unstable();
        self.value = Some(v[v.len() / 2] as f64);
    }
}

/// Velocities and accelerations by finite differences over a sliding window
/// of three samples (one-sided at the ends of a run of samples, and next to
/// gaps of more than [`JOINT_GAP_PERIODS`] periods).
#[derive(Debug, Default)]
struct Differentiator {
    window: VecDeque<PosedSample>,
    prev: Option<PosedSample>,
    first_done: bool,
    period: Median,
    out: Vec<KinematicSample>,
}

impl Differentiator {
    fn push(&mut self, s: PosedSample) {
        if let Some(last) = self.window.back() {
            let dt = s.js.t - last.js.t;
            if self
                .period
                .value
                .is_some_and(|p| dt as f64 > JOINT_GAP_PERIODS * p)
            {
                self.flush();
            } else {
                self.period.push(dt);
            }
        }
        self.window.push_back(s);
        if self.window.len() == 3 {
            let nodes: [&PosedSample; 3] = [&self.window[0], &self.window[1], &self.window[2]];
            if !self.first_done {
                self.out.push(differentiate(&nodes, 0));
                self.first_done = true;
            }
            self.out.push(differentiate(&nodes, 1));
            self.prev = self.window.pop_front();
        }
    }

    fn flush(&mut self) {
        match self.window.len() {
            1 if !self.first_done => self.out.push(differentiate(&[&self.window[0]], 0)),
            2 if !self.first_done => {
                let nodes = [&self.window[0], &self.window[1]];
                self.out.push(differentiate(&nodes, 0));
                self.out.push(differentiate(&nodes, 1));
            }
            2 => {
                let last = match &self.prev {
                    Some(p) => differentiate(&[p, &self.window[0], &self.window[1]], 2),
                    None => differentiate(&[&self.window[0], &self.window[1]], 1),
                };
                self.out.push(last);
            }
            _ => {}
        }
        self.window.clear();
        self.prev = None;
        self.first_done = false;
    }
}

/// The state at `nodes[at]`: derivatives of the polynomial through the nodes.
fn differentiate(nodes: &[&PosedSample], at: usize) -> KinematicSample {
    let here = nodes[at];
    let m = nodes.len();
    let mut ts = [0.0; 5];
    for (k, n) in nodes.iter().enumerate() {
        ts[k] = (n.js.t - here.js.t) as f64 * 1e-9;
    }
    let w = fornberg_weights(0.0, &ts[..m]);
    let nq = here.js.q.len();
    let qd = match &here.js.qd {
        Some(v) => v.clone(),
        None => (0..nq)
            .map(|i| (0..m).map(|k| w[1][k] * nodes[k].js.q[i]).sum())
            .collect(),
    };
    let all_measured = m >= 2 && nodes.iter().all(|n| n.js.qd.is_some());
    let qdd: Vec<f64> = if all_measured {
        (0..nq)
            .map(|i| {
                (0..m)
                    .map(|k| w[1][k] * nodes[k].js.qd.as_ref().map_or(0.0, |v| v[i]))
                    .sum()
            })
            .collect()
    } else {
        (0..nq)
            .map(|i| (0..m).map(|k| w[2][k] * nodes[k].js.q[i]).sum())
            .collect()
    };
    // base: chart at this sample's pose, xi_k = log(T_here^-1 T_k)
    let inv = here.base.inverse();
    let mut v0 = Twist::zeros();
    let mut a0 = Twist::zeros();
    for (k, n) in nodes.iter().enumerate() {
        if k == at {
            continue;
        }
        let xi = log_se3(&inv.compose(&n.base));
        v0 += xi * w[1][k];
        a0 += xi * w[2][k];
    }
    KinematicSample {
        log_time: here.js.log_time,
        stamp: u64::try_from(here.js.t).unwrap_or(0),
        q: here.js.q.clone(),
        qd,
        qdd,
        base: here.base,
        v0,
        a0,
    }
}

// ---------------------------------------------------------------- pipeline

struct Pipeline<'m, 'w> {
    joints_topic: String,
    mapper: JointMapper,
    base: Option<BaseSource>,
    fixed_track: PoseTrack,
    pending: VecDeque<JointSample>,
    diff: Differentiator,
    reducer: Reducer<'m>,
    sink: Box<dyn Sink>,
    frame: String,
    window: (u64, u64),
    last_t: Option<i64>,
    skipped: BTreeMap<String, u64>,
    written: u64,
    joint_messages: u64,
    first_decode_error: Option<String>,
    first_reduce_error: Option<String>,
    checked_joint_channel: bool,
    warn: &'w mut dyn FnMut(String),
}

impl Pipeline<'_, '_> {
    fn skip(&mut self, reason: &str) {
        *self.skipped.entry(reason.to_string()).or_insert(0) += 1;
    }

    fn track(&self) -> &PoseTrack {
        match &self.base {
            Some(b) => &b.track,
            None => &self.fixed_track,
        }
    }

    fn on_message(&mut self, m: MsgRef<'_>) -> Result<Flow> {
        if m.topic == self.joints_topic {
            self.on_joint_state(&m)?;
        } else if let Some(base) = self.base.as_mut() {
            base.on_message(&m)
                .with_context(|| format!("message #{} at log time {}", m.index, m.log_time))?;
            for w in base.warnings.drain(..) {
                (self.warn)(w);
            }
        }
        self.drain(false)?;
        Ok(Flow::Continue)
    }

    fn on_joint_state(&mut self, m: &MsgRef<'_>) -> Result<()> {
        if !self.checked_joint_channel {
            let ty = normalize_type_name(m.schema_name);
            if ty != type_names::JOINT_STATE {
                bail!(
                    "{} has type '{}', expected {}",
                    self.joints_topic,
                    m.schema_name,
                    type_names::JOINT_STATE
                );
            }
            if m.message_encoding != "cdr" {
                bail!(
                    "{} has message encoding '{}', expected 'cdr'",
                    self.joints_topic,
                    m.message_encoding
                );
            }
            self.checked_joint_channel = true;
        }
        if m.log_time < self.window.0 || m.log_time > self.window.1 {
            return Ok(());
        }
        self.joint_messages += 1;
        let js = match ros_msgs::decode::<ros_msgs::JointState>(m.data) {
            Ok(js) => js,
            Err(e) => {
                if self.first_decode_error.is_none() {
                    self.first_decode_error = Some(format!(
                        "{} message #{} at log time {}: {e:#}",
                        m.topic, m.index, m.log_time
                    ));
                }
                self.skip("corrupt JointState (bad CDR)");
                return Ok(());
            }
        };
        let topic = self.joints_topic.clone();
        let outcome = self
            .mapper
            .map(&js, &topic, &mut *self.warn)
            .with_context(|| format!("message #{} at log time {}", m.index, m.log_time))?;
        let (q, qd) = match outcome {
            MapOutcome::Sample(q, qd) => (q, qd),
            MapOutcome::Skip(reason) => {
                self.skip(reason);
                return Ok(());
            }
        };
        let t = tf::stamp_or_log_time(js.header.stamp, m.log_time);
        if self.last_t.is_some_and(|last| t <= last) {
            self.skip("non-increasing timestamp");
            return Ok(());
        }
        self.last_t = Some(t);
        self.pending.push_back(JointSample {
            log_time: m.log_time,
            t,
            q,
            qd,
        });
        Ok(())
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
                Query::Pose(base) => self.diff.push(PosedSample { js: sample, base }),
                Query::Skip(reason) => self.skip(reason.describe()),
                Query::Wait => self.skip(
                    "no base pose within the pending-sample limit (pose stream lags in file order)",
                ),
            }
            if let Some(b) = self.base.as_mut() {
                b.track.discard_before(t);
            }
            self.reduce_ready()?;
        }
        if at_end {
            self.diff.flush();
            self.reduce_ready()?;
        }
        Ok(())
    }

    fn reduce_ready(&mut self) -> Result<()> {
        let ready = std::mem::take(&mut self.diff.out);
        for ks in &ready {
            match self.reducer.reduce(ks) {
                Ok(Ok(rec)) => {
                    self.sink.write(&rec, &self.frame)?;
                    self.written += 1;
                }
                Ok(Err(ReduceSkip::NoCop)) => {
                    self.skip("no CoP (vertical ground reaction <= 1% of the weight)")
                }
                Err(e) => {
                    if self.first_reduce_error.is_none() {
                        self.first_reduce_error = Some(format!("sample at {} ns: {e:#}", ks.stamp));
                    }
                    self.skip("reduction failed");
                }
            }
        }
        Ok(())
    }
}

/// Reduces the log of `opts` into the sink that `make_sink` opens (called
/// once the robot and the log are known to be usable).
///
/// `progress(done, total)` reports bytes; `warn` gets each warning once.
///
/// # Errors
/// Fatal problems (unreadable or non-MCAP log, no robot, missing joints, no
/// sample reduced); the sink is then dropped unfinished (no output left).
pub fn reduce_log(
    opts: &ReduceOptions,
    make_sink: &mut dyn FnMut() -> Result<Box<dyn Sink>>,
    progress: &mut dyn FnMut(u64, u64),
    warn: &mut dyn FnMut(String),
) -> Result<ReduceSummary> {
    let started = Instant::now();
    // the log first: a clear error for a missing or non-MCAP file
    let (mut file, size) = mcap_in::open_mcap(&opts.log)?;
    let summary = mcap_in::read_summary(&mut file, size);
    drop(file);

    // the robot
    let (urdf_text, urdf_source) = match &opts.urdf {
        Some(p) => {
            let text = rmp_core::model::read_urdf_file(p)?;
            (text, format!("--urdf {}", p.display()))
        }
        None => (
            robot_description_from_log(&opts.log)?,
            ROBOT_DESCRIPTION_TOPIC.to_string(),
        ),
    };
    let kind = if opts.fixed_base {
        BaseKind::Fixed
    } else {
        BaseKind::Floating
    };
    let model = Model::from_urdf_str(&urdf_text, kind)
        .with_context(|| format!("robot from {urdf_source}"))?;
    let root = model.link_names().next().unwrap_or("base_link").to_string();
    // frames that locate the base: --base-frame, else the root link and the links welded to it
    let candidates: Vec<(String, Se3)> = match &opts.base_frame {
        Some(f) => {
            let offset = match model.frame_id(f) {
                Ok(id) => {
                    let frame = &model.frames()[id];
                    if frame.body != 0 {
                        bail!(
                            "--base-frame {f} is not rigidly attached to the URDF root link {root}"
                        );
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
    let mut topics: BTreeSet<String> = [opts.joints_topic.clone()].into_iter().collect();
    if let Some(b) = &base {
        topics.extend(b.topics());
    }
    if let Some(s) = &summary {
        let present: HashSet<&str> = s.channels.values().map(|c| c.topic.as_str()).collect();
        if !present.contains(opts.joints_topic.as_str()) {
            let mut all: Vec<&str> = present.iter().copied().collect();
            all.sort_unstable();
            bail!(
                "no joint states: the log has no topic {} (its topics: {})",
                opts.joints_topic,
                all.join(", ")
            );
        }
        if let Some(b) = &base {
            if !present.contains(b.topic()) {
                bail!(
                    "no base pose: the log has no topic {} (use --base-topic for a PoseStamped/Odometry topic, or --fixed-base)",
                    b.topic()
                );
            }
        }
    }
    let mut fixed_track = PoseTrack::new();
    fixed_track.set_constant(Se3::identity());

    let mut info = RunInfo {
        tool: format!("rmp-cli {}", env!("CARGO_PKG_VERSION")),
        input: opts
            .log
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        urdf_source,
        urdf_sha256: sha256_hex(&urdf_text),
        robot: model.name().to_string(),
        joints_topic: opts.joints_topic.clone(),
        base_source: base
            .as_ref()
            .map_or_else(|| "fixed".to_string(), |b| b.topic().to_string()),
        topics: topics.iter().cloned().collect(),
        base_frame: base_frame.clone(),
        ..Default::default()
    };

    let sink = make_sink()?;
    let start = opts.start.unwrap_or(0);
    let end = opts.end.unwrap_or(u64::MAX);
    if start > end {
        bail!("--start is after --end");
    }
    let filter = ReadFilter {
        topics: Some(topics),
        start: opts.start.map(|s| s.saturating_sub(POSE_MARGIN)),
        end: opts.end.map(|e| e.saturating_add(POSE_MARGIN)),
    };
    let mut pipeline = Pipeline {
        joints_topic: opts.joints_topic.clone(),
        mapper: JointMapper::new(&model),
        base,
        fixed_track,
        pending: VecDeque::new(),
        diff: Differentiator::default(),
        reducer: Reducer::new(&model, opts.ground_height),
        sink,
        frame: opts.world_frame.clone().unwrap_or_else(|| "world".into()),
        window: (start, end),
        last_t: None,
        skipped: BTreeMap::new(),
        written: 0,
        joint_messages: 0,
        first_decode_error: None,
        first_reduce_error: None,
        checked_joint_channel: false,
        warn,
    };
    let report = mcap_in::read_messages(&opts.log, &filter, progress, |m| {
        let flow = pipeline.on_message(m)?;
        if let Some(b) = &pipeline.base {
            if let Some(w) = b.world_frame() {
                if pipeline.frame != w {
                    pipeline.frame = w.to_string();
                }
            }
        }
        Ok(flow)
    })
    .with_context(|| format!("{}", opts.log.display()))?;
    if let Some(b) = pipeline.base.as_mut() {
        b.track.finish();
    }
    pipeline.drain(true)?;

    // what happened
    if pipeline.joint_messages == 0 {
        let mut msg = format!(
            "no joint states: no messages on {} in the log",
            opts.joints_topic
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
        bail!(msg);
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
    info.skipped = pipeline.skipped.clone();
    info.damage = report.damage.clone();
    if pipeline.written == 0 {
        if let Some(reason) = pipeline.base.as_ref().and_then(BaseSource::no_pose_reason) {
            bail!("no base pose: {reason}");
        }
        let reasons = describe_skips(&pipeline.skipped);
        let mut msg = format!(
            "no sample could be reduced ({} joint states read; skipped: {reasons})",
            pipeline.joint_messages
        );
        if let Some(d) = &report.damage {
            msg.push_str(&format!("; the log is damaged: {d}"));
        }
        bail!(msg);
    }
    let Pipeline { sink, .. } = pipeline;
    sink.finish(&info)?;
    Ok(ReduceSummary {
        info,
        messages: report.messages,
        damage: report.damage,
        elapsed: started.elapsed(),
    })
}

/// Reduces a log into memory: the states (time order) and the summary.
/// Warnings go to `warn`. This is the entry point of the Python bindings.
///
/// # Errors
/// As [`reduce_log`].
pub fn reduce_to_records(
    opts: &ReduceOptions,
    warn: &mut dyn FnMut(String),
) -> Result<(crate::output::Collected, ReduceSummary)> {
    let sink = crate::output::VecSink::default();
    let target = sink.target.clone();
    let mut sink = Some(sink);
    let mut make_sink = move || -> Result<Box<dyn Sink>> {
        Ok(Box::new(
            sink.take().ok_or_else(|| anyhow!("sink already taken"))?,
        ))
    };
    let summary = reduce_log(opts, &mut make_sink, &mut |_, _| {}, warn)?;
    let collected = std::mem::take(&mut *target.lock().map_err(|_| anyhow!("collector poisoned"))?);
    Ok((collected, summary))
}

/// "3 NaN/inf in a joint state, 1 before the first base pose" (or "none").
pub fn describe_skips(skipped: &BTreeMap<String, u64>) -> String {
    if skipped.is_empty() {
        return "none".into();
    }
    skipped
        .iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The default output path: `LOG` with `.rmp.mcap` / `.rmp.csv`.
pub fn default_output(log: &Path, format: Format) -> PathBuf {
    let stem = log
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let ext = match format {
        Format::Mcap => "rmp.mcap",
        Format::Csv => "rmp.csv",
    };
    log.with_file_name(format!("{stem}.{ext}"))
}

/// Runs `reduce` from the command line.
pub fn run(args: &ReduceArgs) -> Result<Status> {
    let format = args.format.unwrap_or_else(|| match &args.output {
        Some(p) if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) => Format::Csv,
        _ => Format::Mcap,
    });
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.log, format));
    if let (Ok(a), Ok(b)) = (
        std::fs::canonicalize(&args.log),
        std::fs::canonicalize(&output),
    ) {
        if a == b {
            bail!(
                "the output {} would overwrite the input log",
                output.display()
            );
        }
    }
    let opts = ReduceOptions {
        log: args.log.clone(),
        urdf: args.urdf.clone(),
        joints_topic: args.joints_topic.clone(),
        base_topic: args.base_topic.clone(),
        base_frame: args.base_frame.clone(),
        world_frame: args.world_frame.clone(),
        fixed_base: args.fixed_base,
        ground_height: args.ground_height,
        start: args.start,
        end: args.end,
    };
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} reducing [{bar:40}] {bytes}/{total_bytes} ({eta})",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    };
    let out = output.clone();
    let figures = Arc::new(Mutex::new(Figures::default()));
    let shared = Arc::clone(&figures);
    let mut make_sink = move || -> Result<Box<dyn Sink>> {
        let inner: Box<dyn Sink> = match format {
            Format::Mcap => Box::new(McapSink::create(&out)?),
            Format::Csv => Box::new(CsvSink::create(&out)?),
        };
        Ok(Box::new(FiguresSink {
            inner,
            figures: Arc::clone(&shared),
        }))
    };
    let bar_p = bar.clone();
    let mut progress = move |done: u64, total: u64| {
        bar_p.set_length(total);
        bar_p.set_position(done);
    };
    let bar_w = bar.clone();
    let mut warn = move |w: String| bar_w.suspend(|| eprintln!("warning: {w}"));
    let result = reduce_log(&opts, &mut make_sink, &mut progress, &mut warn);
    bar.finish_and_clear();
    let summary = result?;
    if !args.quiet {
        eprintln!(
            "rmp-cli: wrote {} samples to {} in {:.2} s (skipped: {})",
            summary.info.samples,
            output.display(),
            summary.elapsed.as_secs_f64(),
            describe_skips(&summary.info.skipped)
        );
        if let Ok(f) = figures.lock() {
            print!("{f}");
        }
    }
    if let Some(d) = &summary.damage {
        eprintln!(
            "warning: {} is truncated or corrupt part-way ({d}); recovered {} messages on the topics used before the damage, wrote {} samples",
            args.log.display(),
            summary.messages,
            summary.info.samples
        );
        return Ok(Status::Truncated);
    }
    Ok(Status::Ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn posed(t_s: f64, q: Vec<f64>, x: f64) -> PosedSample {
        PosedSample {
            js: JointSample {
                log_time: 0,
                t: (t_s * 1e9) as i64,
                q,
                qd: None,
            },
            base: Se3::from_translation(nalgebra::Vector3::new(x, 0.0, 0.0)),
        }
    }

    /// Quadratic joint and base tracks: the window's derivatives are exact,
    /// at the ends too, and every sample comes out once, in order.
    #[test]
    fn differentiator_is_exact_on_quadratics_and_emits_each_sample_once() {
        let f = |t: f64| 0.5 + 2.0 * t - 3.0 * t * t;
        let mut d = Differentiator::default();
        let times = [0.0, 0.01, 0.021, 0.03, 0.042, 0.05];
        for &t in &times {
            d.push(posed(t, vec![f(t)], 0.2 * t * t));
        }
        d.flush();
        assert_eq!(d.out.len(), times.len());
        for (ks, &t) in d.out.iter().zip(&times) {
            assert_eq!(ks.stamp, (t * 1e9) as u64);
            assert!(
                (ks.qd[0] - (2.0 - 6.0 * t)).abs() < 1e-6,
                "qd at {t}: {}",
                ks.qd[0]
            );
            assert!((ks.qdd[0] + 6.0).abs() < 1e-4, "qdd at {t}: {}", ks.qdd[0]);
            assert!((ks.v0[3] - 0.4 * t).abs() < 1e-7, "v0 at {t}");
            assert!((ks.a0[3] - 0.4).abs() < 1e-4, "a0 at {t}");
        }
    }

    #[test]
    fn differentiator_breaks_at_gaps_and_handles_short_runs() {
        let mut d = Differentiator::default();
        for t in [0.0, 0.01, 0.02, 0.03, 1.0, 1.01] {
            d.push(posed(t, vec![t], 0.0));
        }
        d.flush();
        assert_eq!(d.out.len(), 6);
        // after the gap, a two-sample run: linear, no acceleration
        assert!((d.out[4].qd[0] - 1.0).abs() < 1e-9);
        assert_eq!(d.out[4].qdd[0], 0.0);
        let mut d = Differentiator::default();
        d.push(posed(0.0, vec![1.0], 0.0));
        d.flush();
        assert_eq!(d.out.len(), 1);
        assert_eq!(d.out[0].qd[0], 0.0);
    }

    #[test]
    fn reduce_to_records_on_the_demo() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/demo.mcap");
        let mut warnings = Vec::new();
        let (c, summary) =
            reduce_to_records(&ReduceOptions::new(&demo), &mut |w| warnings.push(w)).unwrap();
        assert_eq!(c.records.len(), 400);
        assert_eq!(summary.info.samples, 400);
        assert_eq!(c.frame, "world");
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!(c.records.windows(2).all(|w| w[0].stamp < w[1].stamp));
    }

    #[test]
    fn default_output_names() {
        assert_eq!(
            default_output(Path::new("/a/b/log.mcap"), Format::Mcap),
            PathBuf::from("/a/b/log.rmp.mcap")
        );
        assert_eq!(
            default_output(Path::new("log.mcap"), Format::Csv),
            PathBuf::from("log.rmp.csv")
        );
        assert_eq!(
            sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}

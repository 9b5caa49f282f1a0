//! Joint states to the model's joint vector, merged over topics.
//!
//! Robots often publish their joints on several topics (legs and arms apart)
//! or several publishers, each message with part of the names. [`JointMerger`]
//! holds every model joint's latest position (and velocity): a message updates
//! the joints it names, and a sample is the held vector at a message's stamp,
//! a joint missing from that message taking its latest value. Messages of
//! different topics with the same stamp make one sample. Name lists are matched
//! once per topic and list ([`JointStateView::names_raw`] compared as bytes).

use std::collections::{HashMap, HashSet};

use rmp_core::Model;

use crate::error::{ReduceError, SkipReason};
use crate::input::ros_msgs::JointStateView;

/// A decoded joint-state sample in model order.
#[derive(Debug, Clone, Default)]
pub struct JointSample {
    /// Log time of the (first) message at this stamp (ns).
    pub log_time: u64,
    /// Sample time (ns): the header stamp, or the log time if unstamped.
    pub t: i64,
    /// Positions, in `Model::joint_names` order.
    pub q: Vec<f64>,
    /// Measured velocities, if every joint's latest message had them.
    pub qd: Option<Vec<f64>>,
}

impl JointSample {
    /// Becomes a copy of `other`, in the storage it has (no allocation once
    /// it has held a sample as long, with velocities if `other` has them).
    pub fn copy_from(&mut self, other: &JointSample) {
        self.log_time = other.log_time;
        self.t = other.t;
        self.q.clear();
        self.q.extend_from_slice(&other.q);
        set_velocities(&mut self.qd, other.qd.as_deref());
    }
}

/// `slot = velocities`, reusing the vector `slot` holds.
fn set_velocities(slot: &mut Option<Vec<f64>>, velocities: Option<&[f64]>) {
    match (slot.as_mut(), velocities) {
        (Some(held), Some(v)) => {
            held.clear();
            held.extend_from_slice(v);
        }
        (None, Some(v)) => *slot = Some(v.to_vec()),
        (_, None) => *slot = None,
    }
}

/// One topic's name list, matched to `q` indices.
#[derive(Debug, Default)]
struct TopicMap {
    topic: String,
    /// The CDR bytes of the last name list.
    names_raw: Vec<u8>,
    map: Vec<Option<usize>>,
    duplicate: bool,
    /// Whether a name list of this topic has been read.
    seen: bool,
}

/// Every model joint's latest value, from every joint-state topic.
#[derive(Debug)]
pub struct JointMerger {
    index: HashMap<String, usize>,
    q_names: Vec<String>,
    /// URDF joints that are not in `q` (mimic), so not "unknown".
    known_other: HashSet<String>,
    topics: Vec<TopicMap>,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// Which joints have a value, and whether it came with a velocity.
    held: Vec<bool>,
    held_velocity: Vec<bool>,
    /// Which joints some name list has held.
    covered: Vec<bool>,
    /// Which topic last gave each joint (for the overlap warning).
    source: Vec<Option<usize>>,
    warned_extra: HashSet<usize>,
    warned_overlap: bool,
}

/// What one message did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Update {
    /// The joints it names were updated.
    Updated,
    /// The message cannot be used (nothing was updated).
    Skip(SkipReason),
}

impl JointMerger {
    /// A merger for the movable joints of `model`.
    pub fn new(model: &Model) -> Self {
        let q_names: Vec<String> = model.joint_names().map(str::to_string).collect();
        let index = q_names.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect();
        let known_other = model
            .bodies()
            .iter()
            .map(|b| b.joint_name.clone())
            .filter(|n| !n.is_empty())
            .collect();
        let n = q_names.len();
        Self {
            index,
            q_names,
            known_other,
            topics: Vec::new(),
            q: vec![0.0; n],
            qd: vec![0.0; n],
            held: vec![false; n],
            held_velocity: vec![false; n],
            covered: vec![false; n],
            source: vec![None; n],
            warned_extra: HashSet::new(),
            warned_overlap: false,
        }
    }

    /// The index of `topic` among the merged topics (added on first use).
    pub fn topic_index(&mut self, topic: &str) -> usize {
        if let Some(i) = self.topics.iter().position(|t| t.topic == topic) {
            return i;
        }
        self.topics.push(TopicMap {
            topic: topic.to_string(),
            ..Default::default()
        });
        self.topics.len() - 1
    }

    /// The merged topics, in the order first seen.
    pub fn topic_names(&self) -> Vec<String> {
        self.topics.iter().map(|t| t.topic.clone()).collect()
    }

    /// Topics whose name list has been read.
    pub fn topics_seen(&self) -> usize {
        self.topics.iter().filter(|t| t.seen).count()
    }

    /// Whether every model joint has a value.
    pub fn is_complete(&self) -> bool {
        self.held.iter().all(|h| *h)
    }

    /// The model joints that no name list read so far holds.
    pub fn uncovered(&self) -> Vec<&str> {
        self.q_names
            .iter()
            .zip(&self.covered)
            .filter(|(_, c)| !**c)
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// The error for the joints `missing` (from [`Self::uncovered`]), naming
    /// the topics read.
    pub fn missing_error(&self, missing: &[&str]) -> ReduceError {
        let topics: Vec<&str> = self.topics.iter().map(|t| t.topic.as_str()).collect();
        ReduceError::MissingData(format!(
            "{}: {} URDF joint(s) missing from the joint states: {}",
            topics.join(", "),
            missing.len(),
            missing.join(", ")
        ))
    }

    /// Updates the joints that message `js` of topic number `topic` names.
    /// A message with a bad name list, mismatched arrays or NaN/inf updates
    /// nothing.
    pub fn update(&mut self, topic: usize, js: &JointStateView<'_>, warn: &mut dyn FnMut(String)) -> Update {
        if js.names_raw != self.topics[topic].names_raw.as_slice() {
            if let Err(reason) = self.read_names(topic, js, warn) {
                return Update::Skip(reason);
            }
        }
        let t = &self.topics[topic];
        if t.duplicate {
            return Update::Skip(SkipReason::DuplicateJointNames);
        }
        let [positions, velocities, _] = js.lens();
        if positions != js.name_count() {
            return Update::Skip(SkipReason::MismatchedArrays);
        }
        let has_velocity = velocities == js.name_count();
        let finite = (0..positions).all(|k| {
            t.map[k].is_none() || (js.position(k).is_finite() && (!has_velocity || js.velocity(k).is_finite()))
        });
        if !finite {
            return Update::Skip(SkipReason::NonFiniteJointState);
        }
        let mut overlap = None;
        for (k, slot) in t.map.iter().enumerate() {
            let Some(i) = *slot else { continue };
            self.q[i] = js.position(k);
            self.held[i] = true;
            self.held_velocity[i] = has_velocity;
            if has_velocity {
                self.qd[i] = js.velocity(k);
            }
            if let Some(other) = self.source[i].filter(|&o| o != topic) {
                overlap.get_or_insert((i, other));
            }
            self.source[i] = Some(topic);
        }
        if let Some((i, other)) = overlap.filter(|_| !self.warned_overlap) {
            self.warned_overlap = true;
            warn(format!(
                "joint {} is published on both {} and {}: the latest message wins (choose with --joints-topic)",
                self.q_names[i], self.topics[other].topic, self.topics[topic].topic
            ));
        }
        Update::Updated
    }

    fn read_names(
        &mut self,
        topic: usize,
        js: &JointStateView<'_>,
        warn: &mut dyn FnMut(String),
    ) -> std::result::Result<(), SkipReason> {
        let mut map = Vec::with_capacity(js.name_count());
        let mut seen = vec![false; self.q_names.len()];
        let mut duplicate = false;
        let mut extra = Vec::new();
        for n in js.names() {
            let n = n.map_err(|_| SkipReason::CorruptJointState)?;
            match self.index.get(n) {
                Some(&i) => {
                    duplicate |= seen[i];
                    seen[i] = true;
                    self.covered[i] = true;
                    map.push(Some(i));
                }
                None => {
                    if !self.known_other.contains(n) {
                        extra.push(n.to_string());
                    }
                    map.push(None);
                }
            }
        }
        let name = self.topics[topic].topic.clone();
        if !extra.is_empty() && self.warned_extra.insert(topic) {
            warn(format!(
                "{name}: ignoring {} joint(s) the URDF does not have: {}",
                extra.len(),
                extra.join(", ")
            ));
        }
        let t = &mut self.topics[topic];
        t.names_raw.clear();
        t.names_raw.extend_from_slice(js.names_raw);
        t.map = map;
        t.duplicate = duplicate;
        t.seen = true;
        Ok(())
    }

    /// The held joint vector as a sample at `t`, written into `out` (its
    /// storage reused); `false`, and `out` untouched, until every joint has
    /// a value.
    pub fn sample_into(&self, log_time: u64, t: i64, out: &mut JointSample) -> bool {
        if !self.is_complete() {
            return false;
        }
        out.log_time = log_time;
        out.t = t;
        out.q.clear();
        out.q.extend_from_slice(&self.q);
        let measured = self.held_velocity.iter().all(|v| *v);
        set_velocities(&mut out.qd, measured.then_some(self.qd.as_slice()));
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::ros_msgs::{encode, JointState};

    fn message(names: &[&str], position: &[f64], velocity: &[f64]) -> Vec<u8> {
        encode(&JointState {
            name: names.iter().map(|n| n.to_string()).collect(),
            position: position.to_vec(),
            velocity: velocity.to_vec(),
            ..Default::default()
        })
        .unwrap()
    }

    /// Legs and arms on their own topics: no sample until both have given
    /// their joints, then each joint keeps its latest value; velocities only
    /// while every joint's latest message had them.
    #[test]
    fn joints_keep_their_latest_value_across_topics() {
        let model = Model::humanoid();
        let names: Vec<&str> = model.joint_names().collect();
        let (legs, arms) = names.split_at(12);
        let mut merger = JointMerger::new(&model);
        let (a, b) = (merger.topic_index("/legs"), merger.topic_index("/arms"));
        assert_eq!((a, b, merger.topic_index("/legs")), (0, 1, 0));
        let warnings = std::cell::RefCell::new(Vec::new());
        let mut warn = |w: String| warnings.borrow_mut().push(w);
        let legs_at = |x: f64| message(legs, &vec![x; legs.len()], &vec![-x; legs.len()]);
        let first = legs_at(0.1);
        let js = JointStateView::parse(&first).unwrap();
        assert_eq!(merger.update(a, &js, &mut warn), Update::Updated);
        let sample = |merger: &JointMerger, log_time, t| {
            let mut s = JointSample::default();
            merger.sample_into(log_time, t, &mut s).then_some(s)
        };
        assert!(sample(&merger, 1, 1).is_none(), "the arms are not known yet");
        assert_eq!(merger.uncovered(), arms.to_vec());
        let arms_msg = message(arms, &vec![0.5; arms.len()], &[]);
        let js = JointStateView::parse(&arms_msg).unwrap();
        assert_eq!(merger.update(b, &js, &mut warn), Update::Updated);
        let s = sample(&merger, 7, 2).unwrap();
        assert_eq!((s.log_time, s.t), (7, 2));
        assert!(s.q[..12].iter().all(|&x| x == 0.1) && s.q[12..].iter().all(|&x| x == 0.5));
        assert!(s.qd.is_none(), "the arms have no measured velocity");
        // new legs, arms held
        let second = legs_at(0.2);
        let js = JointStateView::parse(&second).unwrap();
        assert_eq!(merger.update(a, &js, &mut warn), Update::Updated);
        let s = sample(&merger, 8, 3).unwrap();
        assert!(s.q[..12].iter().all(|&x| x == 0.2) && s.q[12..].iter().all(|&x| x == 0.5));
        // a NaN message changes nothing; a mismatched one neither
        let bad = message(legs, &[f64::NAN; 12], &[]);
        let js = JointStateView::parse(&bad).unwrap();
        assert_eq!(
            merger.update(a, &js, &mut warn),
            Update::Skip(SkipReason::NonFiniteJointState)
        );
        let short = message(legs, &[9.0; 11], &[]);
        let js = JointStateView::parse(&short).unwrap();
        assert_eq!(
            merger.update(a, &js, &mut warn),
            Update::Skip(SkipReason::MismatchedArrays)
        );
        assert!(sample(&merger, 9, 4).unwrap().q[..12].iter().all(|&x| x == 0.2));
        // every joint with a velocity: measured velocities
        let arms_v = message(arms, &vec![0.6; arms.len()], &vec![1.5; arms.len()]);
        let js = JointStateView::parse(&arms_v).unwrap();
        assert_eq!(merger.update(b, &js, &mut warn), Update::Updated);
        let qd = sample(&merger, 10, 5).unwrap().qd.unwrap();
        assert!(qd[..12].iter().all(|&v| v == -0.2) && qd[12..].iter().all(|&v| v == 1.5));
        assert!(warnings.borrow().is_empty(), "{warnings:?}");
        // a joint on both topics is said once
        let overlap = message(&[legs[0]], &[0.3], &[]);
        let js = JointStateView::parse(&overlap).unwrap();
        merger.update(b, &js, &mut warn);
        merger.update(b, &js, &mut warn);
        let warnings = warnings.into_inner();
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains(legs[0]) && warnings[0].contains("/legs") && warnings[0].contains("/arms"));
    }
}

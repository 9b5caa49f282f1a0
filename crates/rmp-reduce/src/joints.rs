//! Joint states to the model's joint vector: names matched once per name list.

use std::collections::{HashMap, HashSet};

use rmp_core::Model;

use crate::error::{ReduceError, Result, SkipReason};
use crate::ros_msgs;

/// A decoded joint-state sample in model order.
#[derive(Debug, Clone)]
pub struct JointSample {
    /// Log time of the message (ns).
    pub log_time: u64,
    /// Sample time (ns): the header stamp, or the log time if unstamped.
    pub t: i64,
    /// Positions, in `Model::joint_names` order.
    pub q: Vec<f64>,
    /// Measured velocities, if the message has them.
    pub qd: Option<Vec<f64>>,
}

/// Maps `JointState` names to `q` indices, caching the last name list.
#[derive(Debug)]
pub struct JointMapper {
    index: HashMap<String, usize>,
    q_names: Vec<String>,
    /// URDF joints that are not in `q` (mimic), so not "unknown".
    known_other: HashSet<String>,
    /// The CDR bytes of the last name list (see `JointStateView::names_raw`).
    last_names_raw: Vec<u8>,
    last_map: Vec<Option<usize>>,
    last_complete: bool,
    seen_any: bool,
    warned_extra: bool,
}

/// What one `JointState` gives.
pub enum MapOutcome {
    /// Positions and (if measured) velocities in model order.
    Sample(Vec<f64>, Option<Vec<f64>>),
    /// The message cannot be used.
    Skip(SkipReason),
}

impl JointMapper {
    /// A mapper for the movable joints of `model`.
    pub fn new(model: &Model) -> Self {
        let q_names: Vec<String> = model.joint_names().map(str::to_string).collect();
        let index = q_names.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect();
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
            last_names_raw: Vec::new(),
            last_map: Vec::new(),
            last_complete: false,
            seen_any: false,
            warned_extra: false,
        }
    }

    /// Maps one message. `Err` is fatal (the first message lacks URDF joints).
    /// The name list is read only when its bytes differ from the last one's.
    ///
    /// # Errors
    /// [`ReduceError::MissingData`] naming the missing joints.
    pub fn map(
        &mut self,
        js: &ros_msgs::JointStateView<'_>,
        topic: &str,
        warn: &mut dyn FnMut(String),
    ) -> Result<MapOutcome> {
        if js.names_raw != self.last_names_raw.as_slice() {
            let mut map = Vec::with_capacity(js.name_count());
            let mut seen = vec![false; self.q_names.len()];
            let mut duplicate = false;
            let mut extra = Vec::new();
            for n in js.names() {
                let Ok(n) = n else {
                    return Ok(MapOutcome::Skip(SkipReason::CorruptJointState));
                };
                match self.index.get(n) {
                    Some(&i) => {
                        duplicate |= seen[i];
                        seen[i] = true;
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
            let missing: Vec<&str> = self
                .q_names
                .iter()
                .zip(&seen)
                .filter(|(_, s)| !**s)
                .map(|(n, _)| n.as_str())
                .collect();
            if !missing.is_empty() && !self.seen_any {
                return Err(ReduceError::MissingData(format!(
                    "{topic}: {} URDF joint(s) missing from the joint states: {}",
                    missing.len(),
                    missing.join(", ")
                )));
            }
            if !extra.is_empty() && !self.warned_extra {
                self.warned_extra = true;
                warn(format!(
                    "{topic}: ignoring {} joint(s) the URDF does not have: {}",
                    extra.len(),
                    extra.join(", ")
                ));
            }
            self.last_names_raw.clear();
            self.last_names_raw.extend_from_slice(js.names_raw);
            self.last_map = map;
            self.last_complete = missing.is_empty() && !duplicate;
            if duplicate {
                self.seen_any = true;
                return Ok(MapOutcome::Skip(SkipReason::DuplicateJointNames));
            }
        }
        self.seen_any = true;
        if !self.last_complete {
            return Ok(MapOutcome::Skip(SkipReason::MissingJoints));
        }
        let [positions, velocities, _] = js.lens();
        if positions != js.name_count() {
            return Ok(MapOutcome::Skip(SkipReason::MismatchedArrays));
        }
        let n = self.q_names.len();
        let mut q = vec![0.0; n];
        let has_velocity = velocities == js.name_count();
        let mut qd = if has_velocity { Some(vec![0.0; n]) } else { None };
        for (k, slot) in self.last_map.iter().enumerate() {
            if let Some(i) = *slot {
                q[i] = js.position(k);
                if let Some(v) = qd.as_mut() {
                    v[i] = js.velocity(k);
                }
            }
        }
        if q.iter().any(|x| !x.is_finite()) || qd.as_ref().is_some_and(|v| v.iter().any(|x| !x.is_finite())) {
            return Ok(MapOutcome::Skip(SkipReason::NonFiniteJointState));
        }
        Ok(MapOutcome::Sample(q, qd))
    }
}

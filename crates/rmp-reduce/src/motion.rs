//! The reduction of a motion table: an OpenSim trial (`.mot` / `.sto`: IK,
//! RRA, CMC or forward-simulation coordinates) and its model to an RMP
//! trajectory, into the same sinks and fields as a robot log.
//!
//! 1. The model (`.osim`, or a URDF / MJCF with its base fixed) and the
//!    tables are read and checked first: nothing is written on an error.
//! 2. Each row's coordinates go into `q` by name
//!    ([`crate::input::motion::joint_samples`]); velocities and
//!    accelerations come from the reducer's finite differences
//!    ([`crate::diff::Differentiator`]), or the velocities from a speeds
//!    table; the states are reduced in blocks
//!    ([`crate::record::BlockReducer`]), as a log's are.
//! 3. **Frame.** Outputs are in a Z-up world: the model's ground turned by
//!    the smallest rotation that takes its gravity to `-z`
//!    ([`world_from_ground`]). For OpenSim's Y-up ground (gravity
//!    `(0, -g, 0)`) that is `+90°` about `x`: world `x` = OpenSim `x`
//!    (forward), world `y` = OpenSim `-z` (left), world `z` = OpenSim `y`
//!    (up). A model without a stated gravity (URDF, MJCF) is not turned.
//!    The ground plane is `z = ground_height`, normal to gravity, and the
//!    gravity is the model's (`9.80665` for OpenSim).
//! 4. Force plates ([`crate::input::grf`]), if given, are summed, turned
//!    into the world and linearly interpolated at each sample's time: the
//!    record's `measured_force` and `measured_cop` (on the same plane as the
//!    kinematic `cop`).

use std::path::Path;
use std::time::Instant;

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rmp_core::algorithm::Ground;
use rmp_core::model::RobotFormat;
use rmp_core::{BaseKind, LoadOptions, Model, Se3};

use crate::diff::Differentiator;
use crate::error::{ReduceError, Result, SkipReason};
use crate::input::grf::ForcePlates;
use crate::input::motion::{joint_samples, ModelCoordinates, MotionInputs, MotionTable};
use crate::output::{RunInfo, Sink};
use crate::pipeline::{sha256_hex, ReduceOptions, ReduceSummary};
use crate::record::{BlockReducer, KinematicSample, RmpRecord};

/// The world frame's name in the outputs of a motion.
pub const WORLD_FRAME: &str = "world";

/// The smallest rotation taking `gravity` to `-z` (identity for `None`,
/// and for gravity already along `-z`); `world_from_ground`.
pub fn world_from_ground(gravity: Option<Vector3<f64>>) -> Matrix3<f64> {
    let Some(g) = gravity.filter(|g| g.norm() > 0.0 && g.iter().all(|x| x.is_finite())) else {
        return Matrix3::identity();
    };
    let down = -Vector3::z();
    match UnitQuaternion::rotation_between(&g, &down) {
        Some(r) => *r.to_rotation_matrix().matrix(),
        // gravity along +z: half a turn about x
        None => Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
    }
}

/// Reads the robot file of `opts.model` for a motion: the model (an OpenSim
/// model as it is, a URDF or MJCF with its base fixed) and its text.
fn motion_model(opts: &ReduceOptions, warn: &mut dyn FnMut(String)) -> Result<(Model, String, String)> {
    let path = opts.model.as_deref().ok_or_else(|| {
        ReduceError::InvalidOptions(format!(
            "{}: a motion table needs its model: pass --model (an OpenSim .osim file)",
            opts.log.display()
        ))
    })?;
    let text = rmp_core::model::read_robot_file(path).map_err(|error| match error {
        rmp_core::RmpError::Io { kind, message } => ReduceError::io_kind(kind, message),
        error => ReduceError::Model {
            context: format!("--model {}", path.display()),
            error,
        },
    })?;
    let format = rmp_core::model::robot_format(&text);
    let model = match format {
        Some(RobotFormat::Osim) => Model::from_osim_str(&text),
        Some(RobotFormat::Mjcf) => {
            let dir = path.parent().unwrap_or(Path::new("."));
            Model::from_mjcf_str(&text, dir).map(|m| m.with_base_kind(BaseKind::Fixed))
        }
        _ => Model::from_urdf_str_with(
            &text,
            &LoadOptions {
                base_kind: BaseKind::Fixed,
                strict: opts.strict,
            },
        ),
    }
    .map_err(|error| ReduceError::Model {
        context: format!("--model {}", path.display()),
        error,
    })?;
    let source = format!("--model {}", path.display());
    for w in model.warnings() {
        warn(format!("{source}: {w}"));
    }
    Ok((model, text, source))
}

fn no_log_options(opts: &ReduceOptions) -> Result<()> {
    let given = [
        (!opts.joints_topics.is_empty(), "--joints-topic"),
        (opts.base_topic.is_some(), "--base-topic"),
        (opts.base_frame.is_some(), "--base-frame"),
        (opts.world_frame.is_some(), "--world-frame"),
    ];
    if let Some((_, name)) = given.iter().find(|(g, _)| *g) {
        return Err(ReduceError::InvalidOptions(format!(
            "{name} applies to robot logs, not to a motion table ({})",
            opts.log.display()
        )));
    }
    Ok(())
}

/// Reduces the motion table `opts.log` with the model `opts.model` (and the
/// force plates `opts.grf`, the speeds `opts.speeds`) into the sink that
/// `make_sink` opens once every input has been read and checked.
///
/// # Errors
/// Unreadable or malformed tables (naming file and line), no model, a model
/// that does not build, a column that is no coordinate, no sample reduced;
/// the sink is then dropped unfinished (no output left).
pub fn reduce_motion<S: Sink>(
    opts: &ReduceOptions,
    make_sink: impl FnOnce() -> Result<S>,
    progress: &mut dyn FnMut(u64, u64),
    warn: &mut dyn FnMut(String),
) -> Result<(S::Output, ReduceSummary)> {
    let started = Instant::now();
    no_log_options(opts)?;
    let motion = MotionTable::read(&opts.log)?;
    let speeds = opts.speeds.as_deref().map(MotionTable::read).transpose()?;
    let plates = match opts.grf.as_deref() {
        Some(p) => Some(ForcePlates::from_table(&MotionTable::read(p)?)?),
        None => None,
    };
    let (model, text, source) = motion_model(opts, warn)?;
    let osim = (rmp_core::model::robot_format(&text) == Some(RobotFormat::Osim)).then_some(text.as_str());
    let coords = ModelCoordinates::of(&model, osim);
    let inputs = MotionInputs {
        motion: &motion,
        speeds: speeds.as_ref(),
        angles: opts.angles,
    };
    let samples = joint_samples(inputs, &coords, warn)?;

    let rotation = world_from_ground(model.gravity());
    let gravity = model
        .gravity()
        .map_or(rmp_core::algorithm::cop::STANDARD_GRAVITY, |g| g.norm());
    let ground = Ground {
        gravity: Vector3::new(0.0, 0.0, -gravity),
        normal: Vector3::z(),
        height: opts.ground_height,
    };
    let base = Se3::new(rotation, Vector3::zeros());
    let (start, end) = (opts.start.unwrap_or(0), opts.end.unwrap_or(u64::MAX));
    if start > end {
        return Err(ReduceError::InvalidOptions("--start is after --end".into()));
    }
    let in_window = |s: &&crate::input::joints::JointSample| (start..=end).contains(&s.log_time);
    let total = samples.iter().filter(in_window).count();
    if total == 0 {
        return Err(ReduceError::MissingData(format!(
            "{}: no row within --start/--end",
            opts.log.display()
        )));
    }
    if let Some(p) = &plates {
        let (t0, t1) = p.span();
        let outside = samples
            .iter()
            .filter(in_window)
            .filter(|s| !(t0..=t1).contains(&(s.t as f64 * 1e-9)))
            .count();
        if outside > 0 {
            warn(format!(
                "{}: {outside} of {total} samples are outside the force plates' time span {t0} .. {t1} s: no measured CoP there",
                p.shown
            ));
        }
    }

    let mut sources = Vec::new();
    if let Some(p) = &opts.grf {
        sources.push(format!("--grf {}", p.display()));
    }
    if let Some(p) = &opts.speeds {
        sources.push(format!("--speeds {}", p.display()));
    }
    let mut info = RunInfo {
        tool: opts.tool.clone(),
        input: opts
            .log
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        urdf_source: source,
        urdf_sha256: sha256_hex(&text),
        robot: model.name().to_string(),
        joints_topics: Vec::new(),
        base_source: if rotation == Matrix3::identity() {
            "fixed: the model's ground".into()
        } else {
            "fixed: the model's ground turned to z up (world x = ground x, y = -ground z, z = ground y for a Y-up ground)"
                .into()
        },
        topics: sources,
        world_frame: WORLD_FRAME.into(),
        base_frame: model.link_names().next().unwrap_or("ground").to_string(),
        ..Default::default()
    };

    let mut sink = make_sink()?;
    let mut reducer = BlockReducer::new(&model, ground);
    let mut diff = Differentiator::default();
    let (mut written, mut flight, mut failed) = (0u64, 0u64, 0u64);
    let mut first_error: Option<String> = None;
    let mut reduce = |ready: &[KinematicSample], sink: &mut S, at_end: bool| -> Result<()> {
        let mut out = |stamp: u64, result: std::result::Result<RmpRecord, rmp_core::RmpError>| -> Result<()> {
            match result {
                Ok(mut rec) => {
                    if let Some(w) = plates.as_ref().and_then(|p| p.at(stamp as f64 * 1e-9)) {
                        let w = w.rotated(&rotation);
                        rec.measured_force = w.force;
                        if let Some(cop) = w.center_of_pressure(&Vector3::z(), opts.ground_height) {
                            rec.measured_cop = cop;
                        }
                    }
                    sink.write(&rec, WORLD_FRAME)?;
                    written += 1;
                    flight += u64::from(rec.flight);
                }
                Err(e) => {
                    failed += 1;
                    first_error.get_or_insert_with(|| format!("sample at {stamp} ns: {e}"));
                }
            }
            Ok(())
        };
        for ks in ready {
            reducer.push(ks, &mut out)?;
        }
        if at_end {
            reducer.flush(&mut out)?;
        }
        Ok(())
    };
    for (k, js) in samples.into_iter().filter(|s| in_window(&s)).enumerate() {
        diff.push(&js, base);
        reduce(diff.ready(), &mut sink, false)?;
        diff.clear_ready();
        progress(k as u64 + 1, total as u64);
    }
    diff.flush();
    reduce(diff.ready(), &mut sink, true)?;
    if let Some(e) = &first_error {
        warn(format!("reduction failed for some samples; first: {e}"));
    }
    if written == 0 {
        return Err(ReduceError::MissingData(format!(
            "{}: no sample could be reduced ({})",
            opts.log.display(),
            first_error.unwrap_or_default()
        )));
    }
    let mut skipped = std::collections::BTreeMap::new();
    if failed > 0 {
        skipped.insert(SkipReason::ReductionFailed, failed);
    }
    info.samples = written;
    info.flight_samples = flight;
    info.skipped = skipped.iter().map(|(k, v)| (k.describe().to_string(), *v)).collect();
    let output = sink.finish(&info)?;
    Ok((
        output,
        ReduceSummary {
            skipped,
            info,
            messages: total as u64,
            damage: None,
            elapsed: started.elapsed(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// OpenSim's Y-up ground: gravity to -z, x kept, the subject's right
    /// (+z) to -y; a right-handed rotation.
    #[test]
    fn y_up_ground_turns_to_z_up() {
        let r = world_from_ground(Some(Vector3::new(0.0, -9.80665, 0.0)));
        assert!((r * Vector3::new(0.0, -9.80665, 0.0) - Vector3::new(0.0, 0.0, -9.80665)).norm() < 1e-12);
        assert!((r * Vector3::x() - Vector3::x()).norm() < 1e-15);
        assert!((r * Vector3::z() + Vector3::y()).norm() < 1e-15);
        assert!((r.determinant() - 1.0).abs() < 1e-15);
        assert_eq!(world_from_ground(None), Matrix3::identity());
        let flipped = world_from_ground(Some(Vector3::new(0.0, 0.0, 9.81)));
        assert!((flipped * Vector3::z() + Vector3::z()).norm() < 1e-15);
    }
}

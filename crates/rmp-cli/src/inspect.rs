//! `rmp-cli inspect [URDF | --model PATH] [--fixed-base] [--strict] [--json]`:
//! a model summary and its RMP at the zero pose (`--model` takes URDF, MJCF
//! or OpenSim); a robot without mass gets the summary and says it has no mass. The model's load warnings (e.g. a non-physical link inertia) go to
//! stderr, once each; `--strict` makes them errors.

use std::fmt::Write as _;

use anyhow::{Context, Result};
use rmp_core::algorithm::{center_of_mass, crb_inertia, equimomental_ellipsoid, Ellipsoid};
use rmp_core::nalgebra::{Matrix3, Vector3};
use rmp_core::{BaseKind, InertiaFrame, LoadOptions, Model, Se3, Workspace};
use serde_json::json;

use crate::cli::InspectArgs;
use crate::exit::Status;

/// Loads the model named on the command line (or the shipped humanoid);
/// `strict` refuses what would be a load warning.
pub fn load_model(path: Option<&std::path::Path>, fixed_base: bool, strict: bool) -> Result<Model> {
    let base_kind = if fixed_base {
        BaseKind::Fixed
    } else {
        BaseKind::Floating
    };
    let options = LoadOptions { base_kind, strict };
    match path {
        None => Ok(if fixed_base {
            Model::from_urdf_str_with(rmp_core::model::HUMANOID_URDF, &options).context("shipped humanoid")?
        } else {
            Model::humanoid()
        }),
        Some(p) => {
            let xml = rmp_core::model::read_urdf_file(p)?;
            Ok(Model::from_urdf_str_with(&xml, &options).map_err(|e| e.in_file(p))?)
        }
    }
}

/// Runs `inspect`.
pub fn run(args: &InspectArgs) -> Result<Status> {
    let model = match &args.model {
        // its errors name the file
        Some(p) => Model::from_file(p, args.fixed_base.then_some(BaseKind::Fixed), args.strict)?,
        None => load_model(args.urdf.as_deref(), args.fixed_base, args.strict)?,
    };
    let source = args
        .model
        .as_ref()
        .or(args.urdf.as_ref())
        .map_or_else(|| "humanoid".to_string(), |p| p.display().to_string());
    for w in model.warnings() {
        eprintln!("warning: {source}: {w}");
    }
    // The RMP needs mass: a kinematic stub (no <inertial>) gets its kinematic facts only.
    let zero_pose = if model.total_mass() > 0.0 {
        Some(zero_pose(&model)?)
    } else {
        None
    };
    let base_kind = if model.is_floating() { "floating" } else { "fixed" };

    if args.json {
        let joints: Vec<_> = model
            .joints()
            .iter()
            .map(|j| json!({"name": j.name, "lower": finite_or_null(j.lower), "upper": finite_or_null(j.upper)}))
            .collect();
        let out = json!({
            "name": model.name(),
            "base": base_kind,
            "links": model.link_names().collect::<Vec<_>>(),
            "frames": model.frame_names().collect::<Vec<_>>(),
            "joints": joints,
            "total_mass": model.total_mass(),
            "warnings": model.warnings().iter().map(|w| json!({"link": w.link, "message": w.message})).collect::<Vec<_>>(),
            "massless": zero_pose.is_none(),
            "zero_pose": zero_pose.as_ref().map(|z| {
                let (com, inertia, ellipsoid) = (&z.com, &z.inertia, &z.ellipsoid);
                let r = ellipsoid.rotation;
                json!({
                    "com": [com.x, com.y, com.z],
                    "centroidal_inertia": [[inertia[(0,0)], inertia[(0,1)], inertia[(0,2)]],
                                           [inertia[(1,0)], inertia[(1,1)], inertia[(1,2)]],
                                           [inertia[(2,0)], inertia[(2,1)], inertia[(2,2)]]],
                    "ellipsoid": {
                        "semi_axes": [ellipsoid.semi_axes.x, ellipsoid.semi_axes.y, ellipsoid.semi_axes.z],
                        "axes": [[r[(0,0)], r[(1,0)], r[(2,0)]], [r[(0,1)], r[(1,1)], r[(2,1)]], [r[(0,2)], r[(1,2)], r[(2,2)]]],
                    }
                })
            }),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(Status::Ok);
    }

    let mut s = String::new();
    let source = args
        .model
        .as_ref()
        .or(args.urdf.as_ref())
        .map_or_else(|| "shipped humanoid".to_string(), |p| p.display().to_string());
    writeln!(s, "model: {} ({source}), {base_kind} base", model.name())?;
    writeln!(
        s,
        "  links:      {} bodies, {} frames",
        model.link_names().len(),
        model.frame_names().len()
    )?;
    if model.nq() == model.nqdot() {
        writeln!(s, "  joints:     {} in q", model.nq())?;
    } else {
        writeln!(
            s,
            "  joints:     {} in q, {} in qdot ({} ball joints: a quaternion w, x, y, z in q, an angular velocity in qdot)",
            model.nq(),
            model.nqdot(),
            model.ball_joints().len()
        )?;
    }
    writeln!(s, "  total mass: {:.4} kg", model.total_mass())?;
    writeln!(s, "  q order:")?;
    for (i, j) in model.joints().iter().enumerate() {
        writeln!(
            s,
            "    {i:3} {:<28} [{}, {}]",
            j.name,
            fmt_limit(j.lower),
            fmt_limit(j.upper)
        )?;
    }
    match &zero_pose {
        Some(z) => write_zero_pose(&mut s, z)?,
        None => writeln!(
            s,
            "no mass: no link has an <inertial>, so the model has no CoM, centroidal inertia or RMP"
        )?,
    }
    print!("{s}");
    Ok(Status::Ok)
}

/// The RMP at the neutral pose (`q` = 0, ball joints at the identity), base frame at the world origin.
struct ZeroPose {
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    ellipsoid: Ellipsoid,
}

fn zero_pose(model: &Model) -> Result<ZeroPose> {
    let mut ws = Workspace::new(model);
    let (q, base) = (model.neutral(), Se3::identity());
    let centroidal = crb_inertia(model, &mut ws, &q, &base, InertiaFrame::Centroidal)
        .context("centroidal inertia at the zero pose")?;
    let com = center_of_mass(model, &mut ws, &q, &base).context("CoM at the zero pose")?;
    let ellipsoid = equimomental_ellipsoid(model, &mut ws, &q, &base).context("ellipsoid at the zero pose")?;
    Ok(ZeroPose {
        com,
        inertia: centroidal.rotational_at_com(),
        ellipsoid,
    })
}

fn write_zero_pose(s: &mut String, z: &ZeroPose) -> Result<()> {
    let (com, inertia, ellipsoid) = (&z.com, &z.inertia, &z.ellipsoid);
    writeln!(s, "RMP at the zero pose (q = 0, base frame at the world origin):")?;
    writeln!(
        s,
        "  CoM (m):                       [{:9.5}, {:9.5}, {:9.5}]",
        com.x, com.y, com.z
    )?;
    writeln!(s, "  centroidal inertia (kg m^2, world axes):")?;
    for r in 0..3 {
        writeln!(
            s,
            "    [{:11.6}, {:11.6}, {:11.6}]",
            inertia[(r, 0)],
            inertia[(r, 1)],
            inertia[(r, 2)]
        )?;
    }
    let a = ellipsoid.semi_axes;
    writeln!(
        s,
        "  ellipsoid semi-axes (m):       [{:9.5}, {:9.5}, {:9.5}]",
        a.x, a.y, a.z
    )?;
    writeln!(s, "  principal axes (world):")?;
    for k in 0..3 {
        let c = ellipsoid.rotation.column(k);
        writeln!(s, "    a{}: [{:8.5}, {:8.5}, {:8.5}]", k + 1, c.x, c.y, c.z)?;
    }
    Ok(())
}

fn finite_or_null(x: f64) -> serde_json::Value {
    if x.is_finite() {
        json!(x)
    } else {
        serde_json::Value::Null
    }
}

fn fmt_limit(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4}")
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

//! Sole polygons from a robot file's collision geometry.
//!
//! rmp-core's [`Model`] keeps no collision geometry, so the sole of a foot
//! frame is read from the URDF itself: the `<collision>` boxes and spheres of
//! every link welded to the foot frame's body (the foot link and the links
//! fixed to it), placed in the foot frame. The sole is the lowest face along
//! the foot frame's `z` (the frame's `z` is up when standing): a box's face
//! whose four corners are lowest, a sphere's lowest point; every point within
//! [`SOLE_TOLERANCE`] of the lowest counts, and the sole is their convex hull
//! in the frame's `xy` plane (a box's rectangle; four spheres' quadrilateral,
//! as the G1's feet have). Meshes, cylinders and capsules are not read.
//!
//! MJCF soles are not read yet (give the polygon in the configuration).

use nalgebra::{Vector2, Vector3};
use rmp_core::{Model, Se3};

use crate::config::{ConfigError, MAX_SOLE_VERTICES};
use crate::planner::convex_hull;

/// Height (m) within which collision points count as the lowest face.
pub const SOLE_TOLERANCE: f64 = 1e-4;

/// The sole polygon of the frame `frame` (a URDF link name of `model`) from
/// the collision geometry of the URDF text `urdf` (see the module docs):
/// counter-clockwise vertices in the foot frame's `xy` plane (m).
///
/// # Errors
/// [`ConfigError::MissingFrame`] for a frame the model lacks;
/// [`ConfigError::Parse`] for XML that does not parse or a malformed
/// `<origin>`, `<box>` or `<sphere>` (naming the link);
/// [`ConfigError::NoSoleGeometry`] when the foot has no collision box or
/// sphere, or its lowest points do not span a face (a box standing on an
/// edge).
pub fn sole_from_urdf(urdf: &str, model: &Model, frame: &str) -> Result<Vec<[f64; 2]>, ConfigError> {
    let foot = model
        .frame_id(frame)
        .map_err(|_| ConfigError::MissingFrame(frame.to_string()))?;
    let foot = &model.frames()[foot];
    let foot_from_body = foot.body_from_frame.inverse();
    let doc = roxmltree::Document::parse(urdf).map_err(|e| ConfigError::Parse(format!("the URDF: {e}")))?;
    let mut points: Vec<Vector3<f64>> = Vec::new();
    for link in doc.descendants().filter(|n| n.has_tag_name("link")) {
        let name = link.attribute("name").unwrap_or_default();
        let Some(welded) = model.frames().iter().find(|f| f.name == name && f.body == foot.body) else {
            continue;
        };
        let foot_from_link = foot_from_body.compose(&welded.body_from_frame);
        for collision in link.children().filter(|n| n.has_tag_name("collision")) {
            let origin = match collision.children().find(|n| n.has_tag_name("origin")) {
                Some(o) => Se3::from_xyz_rpy(
                    numbers::<3>(o.attribute("xyz"), [0.0; 3], name, "origin xyz")?,
                    numbers::<3>(o.attribute("rpy"), [0.0; 3], name, "origin rpy")?,
                ),
                None => Se3::identity(),
            };
            let foot_from_geometry = foot_from_link.compose(&origin);
            let Some(geometry) = collision.children().find(|n| n.has_tag_name("geometry")) else {
                continue;
            };
            for shape in geometry.children().filter(|n| n.is_element()) {
                match shape.tag_name().name() {
                    "box" => {
                        let size = numbers::<3>(shape.attribute("size"), [f64::NAN; 3], name, "box size")?;
                        for corner in 0..8 {
                            let sign = |bit: usize| if corner & (1 << bit) == 0 { -0.5 } else { 0.5 };
                            let local = Vector3::new(sign(0) * size[0], sign(1) * size[1], sign(2) * size[2]);
                            points.push(foot_from_geometry.transform_point(&local));
                        }
                    }
                    "sphere" => {
                        let radius = numbers::<1>(shape.attribute("radius"), [f64::NAN], name, "sphere radius")?[0];
                        let centre = foot_from_geometry.translation;
                        points.push(centre - Vector3::new(0.0, 0.0, radius));
                    }
                    _ => {}
                }
            }
        }
    }
    let no_sole = |why: &str| Err(ConfigError::NoSoleGeometry(frame.to_string(), why.to_string()));
    if points.is_empty() {
        return no_sole("no collision box or sphere on the foot's links");
    }
    let lowest = points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let mut face: Vec<Vector2<f64>> = points
        .iter()
        .filter(|p| p.z <= lowest + SOLE_TOLERANCE)
        .map(|p| p.xy())
        .collect();
    let mut hull = vec![Vector2::zeros(); face.len() + 1];
    let count = convex_hull(&mut face, &mut hull);
    if count < 3 {
        return no_sole("its lowest collision points do not span a face");
    }
    if count > MAX_SOLE_VERTICES {
        return no_sole("its lowest face has more than MAX_SOLE_VERTICES vertices");
    }
    Ok(hull[..count].iter().map(|v| [v.x, v.y]).collect())
}

/// `N` numbers of an attribute (`default` when absent), finite and, for a
/// size, positive.
fn numbers<const N: usize>(
    text: Option<&str>,
    default: [f64; N],
    link: &str,
    what: &str,
) -> Result<[f64; N], ConfigError> {
    let bad = || {
        ConfigError::Parse(format!(
            "link `{link}`: {what} must be {N} finite numbers, got {text:?}"
        ))
    };
    let Some(text) = text else {
        return if default.iter().all(|d| d.is_finite()) {
            Ok(default)
        } else {
            Err(bad())
        };
    };
    let values: Vec<f64> = text
        .split_whitespace()
        .map(|w| w.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    let values: [f64; N] = values.try_into().map_err(|_| bad())?;
    let sized = what.ends_with("size") || what.ends_with("radius");
    if values.iter().any(|v| !v.is_finite() || (sized && *v <= 0.0)) {
        return Err(bad());
    }
    Ok(values)
}

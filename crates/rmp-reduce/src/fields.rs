//! The fields of an [`RmpRecord`] as they are written out: one table from
//! which the `/rmp/state` JSON message and its JSON schema, the CSV header and
//! rows, and the Python arrays of `rmp.reduce_mcap` all derive.
//!
//! Every field is a fixed number of `f64` components. The JSON message nests
//! a field under its `group` (e.g. `ellipsoid.semi_axes`) and writes its
//! components as an object (`{"x": .., "y": ..}`) or, for `array` fields, as a
//! JSON array; the CSV has one column per component (`{csv}_{component}`, or
//! `{csv}` for a scalar); Python gets an `(N, k)` array under `name` (`(N,)`
//! for a scalar, `(N, 3, 3)` for a [`Shape::Symmetric3`]).
//! The sample time and log time are integers and are written separately.

use std::io::Write;

use serde_json::{json, Map, Value};

use crate::record::{RmpRecord, COORDINATE_NAMES};

/// How a field's components are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// One number.
    Scalar,
    /// Named components of an object (`x y z`, `x y z w`).
    Object(&'static [&'static str]),
    /// A symmetric 3x3 matrix as its six upper entries `xx xy xz yy yz zz`.
    Symmetric3,
    /// A JSON array whose entries have these names (for the CSV columns).
    Array(&'static [&'static str]),
    /// A yes/no value, stored as `1.0` / `0.0`: JSON `true` / `false`, CSV
    /// `1` / `0`, a Python bool array.
    Flag,
}

impl Shape {
    /// The component names (empty for a scalar).
    pub fn components(self) -> &'static [&'static str] {
        match self {
            Shape::Scalar | Shape::Flag => &[],
            Shape::Object(c) | Shape::Array(c) => c,
            Shape::Symmetric3 => &SYMMETRIC3,
        }
    }

    /// The number of values.
    pub fn count(self) -> usize {
        self.components().len().max(1)
    }
}

const XY: [&str; 2] = ["x", "y"];
const XYZ: [&str; 3] = ["x", "y", "z"];
const XYZW: [&str; 4] = ["x", "y", "z", "w"];
const SYMMETRIC3: [&str; 6] = ["xx", "xy", "xz", "yy", "yz", "zz"];

/// The unit of a field's values, as written beside them (Parquet column
/// metadata `unit`; `1` is dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Every component in this unit.
    All(&'static str),
    /// One unit per component, in order (the RMP coordinates).
    Each(&'static [&'static str]),
    /// A yes/no flag: no unit.
    None,
}

impl Unit {
    /// The unit of component `k` (`None` for a flag).
    pub fn of(self, k: usize) -> Option<&'static str> {
        match self {
            Unit::All(u) => Some(u),
            Unit::Each(units) => units.get(k).copied(),
            Unit::None => None,
        }
    }
}

/// The units of the 11 RMP coordinates, in [`COORDINATE_NAMES`] order.
const COORDINATE_UNITS: [&str; 11] = ["m", "m", "m", "rad", "rad", "rad", "m", "rad", "rad", "m", "m"];

/// The most components a field has.
pub const MAX_COMPONENTS: usize = 11;

/// One output field of an [`RmpRecord`].
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// The JSON object it is nested in (`None`: the top level).
    pub group: Option<&'static str>,
    /// Its JSON key and Python name.
    pub name: &'static str,
    /// The CSV column prefix.
    pub csv: &'static str,
    /// How its values are laid out.
    pub shape: Shape,
    /// What it is, with its unit.
    pub description: &'static str,
    /// The unit of its values.
    pub unit: Unit,
    /// Writes its values into `out[..shape.count()]`.
    pub values: fn(&RmpRecord, &mut [f64; MAX_COMPONENTS]),
}

fn put(out: &mut [f64; MAX_COMPONENTS], v: &[f64]) {
    out[..v.len()].copy_from_slice(v);
}

/// Every field, in output order.
pub const FIELDS: &[Field] = &[
    Field {
        group: None,
        name: "mass",
        csv: "mass",
        shape: Shape::Scalar,
        description: "Total mass M (kg)",
        unit: Unit::All("kg"),
        values: |r, o| o[0] = r.mass,
    },
    Field {
        group: None,
        name: "com",
        csv: "com",
        shape: Shape::Object(&XYZ),
        description: "Center of mass (m)",
        unit: Unit::All("m"),
        values: |r, o| put(o, r.com.as_slice()),
    },
    Field {
        group: None,
        name: "cop",
        csv: "cop",
        shape: Shape::Object(&XYZ),
        description: "Center of pressure on the ground plane (m)",
        unit: Unit::All("m"),
        values: |r, o| put(o, r.cop.as_slice()),
    },
    Field {
        group: None,
        name: "measured_cop",
        csv: "measured_cop",
        shape: Shape::Object(&XYZ),
        description: "Center of pressure measured by the force plates (--grf), on the ground plane of cop; NaN (null) without force plates, outside their time span or when they carry under 20 N (m)",
        unit: Unit::All("m"),
        values: |r, o| put(o, r.measured_cop.as_slice()),
    },
    Field {
        group: None,
        name: "measured_force",
        csv: "measured_force",
        shape: Shape::Object(&XYZ),
        description: "Total ground reaction force measured by the force plates (--grf), world axes; NaN (null) without force plates or outside their time span (N)",
        unit: Unit::All("N"),
        values: |r, o| put(o, r.measured_force.as_slice()),
    },
    Field {
        group: None,
        name: "inertia",
        csv: "inertia",
        shape: Shape::Symmetric3,
        description: "Centroidal CRB rotational inertia, world axes (kg m^2)",
        unit: Unit::All("kg m^2"),
        values: |r, o| {
            let i = &r.inertia;
            put(o, &[i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]]);
        },
    },
    Field {
        group: Some("ellipsoid"),
        name: "semi_axes",
        csv: "semi_axis",
        shape: Shape::Object(&XYZ),
        description: "Semi-axes of the equimomental ellipsoid along its own x, y, z axes (the columns of the orientation's rotation), continuous in time, not sorted by size (m)",
        unit: Unit::All("m"),
        values: |r, o| put(o, r.semi_axes.as_slice()),
    },
    Field {
        group: Some("ellipsoid"),
        name: "orientation",
        csv: "orientation",
        shape: Shape::Object(&XYZW),
        description: "Principal axes in the world (the rotation whose columns they are), as a quaternion whose sign is continuous from sample to sample (1)",
        unit: Unit::All("1"),
        values: |r, o| {
            let q = r.orientation.as_ref();
            put(o, &[q.i, q.j, q.k, q.w]);
        },
    },
    Field {
        group: None,
        name: "moment_gap",
        csv: "moment_gap",
        shape: Shape::Scalar,
        description: "Smallest relative gap between principal moments; near 0 the axes in that plane are free to turn (1)",
        unit: Unit::All("1"),
        values: |r, o| o[0] = r.moment_gap,
    },
    Field {
        group: None,
        name: "leg_length",
        csv: "leg_length",
        shape: Shape::Scalar,
        description: "Leg length r_l, CoP to CoM (m)",
        unit: Unit::All("m"),
        values: |r, o| o[0] = r.leg_length,
    },
    Field {
        group: None,
        name: "theta",
        csv: "theta",
        shape: Shape::Scalar,
        description: "Leg elevation above the ground (rad)",
        unit: Unit::All("rad"),
        values: |r, o| o[0] = r.theta,
    },
    Field {
        group: None,
        name: "phi",
        csv: "phi",
        shape: Shape::Scalar,
        description: "Leg azimuth about world z from world x, held near upright (rad)",
        unit: Unit::All("rad"),
        values: |r, o| o[0] = r.phi,
    },
    Field {
        group: None,
        name: "tilt",
        csv: "tilt",
        shape: Shape::Object(&XY),
        description: "The unit leg vector's components along the ground's x and y axes, smooth through upright (1)",
        unit: Unit::All("1"),
        values: |r, o| put(o, r.tilt.as_slice()),
    },
    Field {
        group: None,
        name: "coordinates",
        csv: "coord",
        shape: Shape::Array(&COORDINATE_NAMES),
        description: "The 11 RMP generalized coordinates of Table 1",
        unit: Unit::Each(&COORDINATE_UNITS),
        values: |r, o| put(o, &r.coordinates),
    },
    Field {
        group: None,
        name: "angular_momentum",
        csv: "angular_momentum",
        shape: Shape::Object(&XYZ),
        description: "Centroidal angular momentum k_G, world axes (N m s)",
        unit: Unit::All("N m s"),
        values: |r, o| put(o, r.angular_momentum.as_slice()),
    },
    Field {
        group: None,
        name: "angular_velocity",
        csv: "angular_velocity",
        shape: Shape::Object(&XYZ),
        description: "Angular velocity consistent with the momentum, I_G^-1 k_G, world axes (rad/s)",
        unit: Unit::All("rad/s"),
        values: |r, o| put(o, r.angular_velocity.as_slice()),
    },
    Field {
        group: None,
        name: "flight",
        csv: "flight",
        shape: Shape::Flag,
        description: "The ground does not push: no CoP; cop, leg_length, theta, phi, tilt and the coordinates r_l to y_cop are NaN (null in the JSON message)",
        unit: Unit::None,
        values: |r, o| o[0] = if r.flight { 1.0 } else { 0.0 },
    },
];

/// The CSV header columns: the times, then one column per component.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = ["timestamp_sec", "timestamp_nsec", "log_time"]
        .map(String::from)
        .to_vec();
    for f in FIELDS {
        match f.shape {
            Shape::Scalar | Shape::Flag => h.push(f.csv.to_string()),
            shape => h.extend(shape.components().iter().map(|c| format!("{}_{c}", f.csv))),
        }
    }
    h
}

/// Writes `v` as JSON does: the shortest text that reads back as the same
/// `f64`, `null` for NaN and infinities.
fn write_json_number(out: &mut Vec<u8>, v: f64, numbers: &mut ryu::Buffer) {
    if v.is_finite() {
        out.extend_from_slice(numbers.format_finite(v).as_bytes());
    } else {
        out.extend_from_slice(b"null");
    }
}

/// Appends one CSV row for `r` (without the newline): numbers in Rust's
/// shortest round-trip form, `nan` for NaN (the CoP and leg of a flight
/// sample), flags as `0` / `1`. No heap allocation once `line` has grown.
pub fn write_csv_row(r: &RmpRecord, line: &mut Vec<u8>) {
    let mut values = [0.0; MAX_COMPONENTS];
    // writing to a Vec cannot fail
    let _ = write!(
        line,
        "{},{},{}",
        r.stamp / 1_000_000_000,
        r.stamp % 1_000_000_000,
        r.log_time
    );
    for f in FIELDS {
        (f.values)(r, &mut values);
        for v in &values[..f.shape.count()] {
            if v.is_nan() {
                line.extend_from_slice(b",nan");
            } else if f.shape == Shape::Flag {
                let _ = write!(line, ",{}", u8::from(*v != 0.0));
            } else {
                let _ = write!(line, ",{v}");
            }
        }
    }
}

/// `before name after`, straight into `out` (the names need no escaping).
fn key(out: &mut Vec<u8>, before: &[u8], name: &str, after: &[u8]) {
    out.extend_from_slice(before);
    out.extend_from_slice(name.as_bytes());
    out.extend_from_slice(after);
}

/// Appends the `/rmp/state` JSON message of `r` to `out`. The bytes equal
/// those of `serde_json` for the same structure; no heap allocation once
/// `out` has grown.
pub fn write_state_json(r: &RmpRecord, out: &mut Vec<u8>) {
    let mut numbers = ryu::Buffer::new();
    let mut values = [0.0; MAX_COMPONENTS];
    let _ = write!(
        out,
        "{{\"timestamp\":{{\"sec\":{},\"nsec\":{}}}",
        r.stamp / 1_000_000_000,
        r.stamp % 1_000_000_000
    );
    let mut open_group: Option<&str> = None;
    for f in FIELDS {
        if f.group != open_group {
            if open_group.is_some() {
                out.push(b'}');
            }
            if let Some(g) = f.group {
                key(out, b",\"", g, b"\":{");
            }
        }
        let first_in_group = f.group.is_some() && f.group != open_group;
        open_group = f.group;
        if !first_in_group {
            out.push(b',');
        }
        key(out, b"\"", f.name, b"\":");
        (f.values)(r, &mut values);
        let values = &values[..f.shape.count()];
        match f.shape {
            Shape::Scalar => write_json_number(out, values[0], &mut numbers),
            Shape::Flag => out.extend_from_slice(if values[0] != 0.0 { b"true" } else { b"false" }),
            Shape::Array(_) => {
                out.push(b'[');
                for (k, v) in values.iter().enumerate() {
                    if k > 0 {
                        out.push(b',');
                    }
                    write_json_number(out, *v, &mut numbers);
                }
                out.push(b']');
            }
            shape => {
                out.push(b'{');
                for (k, (c, v)) in shape.components().iter().zip(values).enumerate() {
                    if k > 0 {
                        out.push(b',');
                    }
                    key(out, b"\"", c, b"\":");
                    write_json_number(out, *v, &mut numbers);
                }
                out.push(b'}');
            }
        }
    }
    if open_group.is_some() {
        out.push(b'}');
    }
    out.push(b'}');
}

fn number_schema(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn field_schema(f: &Field) -> Value {
    let unit = f
        .description
        .rsplit_once('(')
        .map_or("", |(_, u)| u.trim_end_matches(')'));
    match f.shape {
        Shape::Scalar => number_schema(f.description),
        Shape::Flag => json!({"type": "boolean", "description": f.description}),
        Shape::Array(names) => json!({
            "type": "array", "items": {"type": "number"}, "minItems": names.len(), "maxItems": names.len(),
            "description": format!("{}: {}", f.description, names.join(", "))
        }),
        shape => {
            let properties: Map<String, Value> = shape
                .components()
                .iter()
                .map(|c| (c.to_string(), number_schema(unit)))
                .collect();
            json!({"type": "object", "description": f.description, "properties": properties,
                   "required": shape.components()})
        }
    }
}

/// The JSON schema of `/rmp/state`, from [`FIELDS`].
pub fn state_schema() -> Value {
    let mut properties = Map::new();
    properties.insert(
        "timestamp".into(),
        json!({"type": "object", "title": "time", "description": "Sample time (joint-state header stamp)",
               "properties": {"sec": {"type": "integer", "minimum": 0},
                              "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
               "required": ["sec", "nsec"]}),
    );
    let mut required = vec!["timestamp".to_string()];
    for f in FIELDS {
        match f.group {
            None => {
                properties.insert(f.name.into(), field_schema(f));
                required.push(f.name.into());
            }
            Some(g) => {
                let group = properties.entry(g.to_string()).or_insert_with(|| {
                    required.push(g.into());
                    json!({"type": "object", "properties": {}, "required": []})
                });
                group["properties"][f.name] = field_schema(f);
                if let Some(r) = group["required"].as_array_mut() {
                    r.push(f.name.into());
                }
            }
        }
    }
    if let Some(e) = properties.get_mut("ellipsoid") {
        e["description"] = "Equimomental (reaction mass) ellipsoid at the CoM".into();
    }
    json!({
        "title": "rmp.State",
        "description": "Reaction Mass Pendulum state of a humanoid at one instant (Lee & Goswami). World frame, SI units, radians.",
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::test_record;

    /// Every field has a unit per component, the one its description ends
    /// with when it has one unit; only the flag has none.
    #[test]
    fn units_agree_with_the_descriptions() {
        for f in FIELDS {
            match f.unit {
                Unit::All(u) => assert!(f.description.ends_with(&format!("({u})")), "{}: {u}", f.name),
                Unit::Each(units) => assert_eq!(units.len(), f.shape.count(), "{}", f.name),
                Unit::None => assert_eq!(f.shape, Shape::Flag, "{}", f.name),
            }
            for k in 0..f.shape.count() {
                assert_eq!(f.unit.of(k).is_none(), f.shape == Shape::Flag, "{} {k}", f.name);
            }
        }
        let coordinates = FIELDS.iter().find(|f| f.name == "coordinates").unwrap();
        let unit_of = |name: &str| {
            coordinates
                .unit
                .of(COORDINATE_NAMES.iter().position(|n| *n == name).unwrap())
        };
        assert_eq!(unit_of("r1"), Some("m"));
        assert_eq!(unit_of("gamma"), Some("rad"));
        assert_eq!(unit_of("r_l"), Some("m"));
        assert_eq!(unit_of("phi"), Some("rad"));
        assert_eq!(unit_of("y_cop"), Some("m"));
    }

    /// The JSON writer gives the structure users plot (the names of the
    /// earlier serde structs), and every value reads back bit for bit.
    #[test]
    fn state_json_reads_back_exactly() {
        let r = test_record();
        let mut out = Vec::new();
        write_state_json(&r, &mut out);
        let v: Value = serde_json::from_slice(&out).expect("valid JSON");
        assert_eq!(v["timestamp"], json!({"sec": 12, "nsec": 345}));
        assert_eq!(v["mass"].as_f64(), Some(49.25));
        assert_eq!(v["com"]["z"].as_f64(), Some(0.68));
        assert_eq!(v["cop"]["y"].as_f64(), Some(1e-7));
        assert_eq!(v["inertia"]["yz"].as_f64(), Some(-0.3));
        assert_eq!(v["ellipsoid"]["semi_axes"]["z"].as_f64(), Some(0.125));
        assert_eq!(v["ellipsoid"]["orientation"]["w"].as_f64(), Some(1.0));
        assert!(v["phi"].is_null(), "NaN is null");
        let coords: Vec<f64> = v["coordinates"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(coords, r.coordinates.to_vec());
        assert_eq!(v["angular_momentum"]["z"].as_f64(), Some(1e300));
        assert_eq!(v["tilt"], json!({"x": 0.07, "y": -0.02}));
        assert_eq!(v["moment_gap"].as_f64(), Some(0.25));
        assert_eq!(v["angular_velocity"]["y"].as_f64(), Some(-0.25));
        assert_eq!(v["flight"], json!(true));
        // numbers as serde_json writes them (shortest round trip, exponent form when shorter)
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains(r#""cop":{"x":0.01,"y":1e-7,"z":0.0}"#), "{text}");
    }

    /// The schema names every field of the message, and nothing else.
    #[test]
    fn schema_matches_the_message() {
        let mut out = Vec::new();
        write_state_json(&test_record(), &mut out);
        let msg: Value = serde_json::from_slice(&out).unwrap();
        let schema = state_schema();
        let keys = |v: &Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
        assert_eq!(keys(&msg), keys(&schema["properties"]));
        assert_eq!(
            keys(&msg["ellipsoid"]),
            keys(&schema["properties"]["ellipsoid"]["properties"])
        );
        assert_eq!(schema["required"].as_array().unwrap().len(), keys(&msg).len());
    }

    #[test]
    fn csv_row_has_a_value_per_column() {
        let mut line = Vec::new();
        write_csv_row(&test_record(), &mut line);
        let line = String::from_utf8(line).unwrap();
        let cells: Vec<&str> = line.split(',').collect();
        let header = csv_header();
        assert_eq!(cells.len(), header.len());
        let at = |name: &str| cells[header.iter().position(|h| h == name).unwrap()];
        assert_eq!(at("timestamp_nsec"), "345");
        assert_eq!(at("semi_axis_y"), "0.25");
        assert_eq!(at("coord_r1").parse::<f64>().unwrap(), -1.0 / 3.0);
        assert_eq!(at("phi"), "nan");
        assert_eq!((at("tilt_x"), at("tilt_y")), ("0.07", "-0.02"));
        assert_eq!(at("angular_velocity_x"), "0.5");
        assert_eq!(at("flight"), "1");
    }
}

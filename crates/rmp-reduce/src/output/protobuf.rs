//! `/rmp/state` in protobuf: the message `rmp.State`, its schema (a
//! `FileDescriptorSet`, as MCAP and Foxglove expect) and its encoding, both
//! derived from [`FIELDS`].
//!
//! The message has the JSON message's structure and names, so the same plot
//! paths work (`/rmp/state.cop.x`, `/rmp/state.ellipsoid.semi_axes.z`):
//!
//! - field 1, `timestamp`: `google.protobuf.Timestamp` (the sample time);
//! - fields 2, 3, ...: the [`FIELDS`] in order, a run of fields of one
//!   `group` taking one number as a message of its own (`ellipsoid`, type
//!   `rmp.Ellipsoid`, its fields numbered from 1);
//! - a scalar is a `double`, a flag a `bool`, an `array` field a packed
//!   `repeated double`, an object field a message of `double`s named by its
//!   components: `rmp.Vector2` (`x y`), `rmp.Vector3` (`x y z`),
//!   `rmp.Quaternion` (`x y z w`), `rmp.SymmetricMatrix3` (`xx xy xz yy yz
//!   zz`), the components numbered from 1.
//!
//! Every value is written, zeros too, and NaN stays NaN (JSON's `null`). A
//! message takes 472 bytes (the JSON one about 1.3 kB) and no number
//! formatting.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use crate::fields::{Field, Shape, FIELDS, MAX_COMPONENTS};
use crate::record::RmpRecord;

/// The message's full name (the MCAP schema name).
pub const STATE_MESSAGE: &str = "rmp.State";

/// One entry of `rmp.State` after its timestamp: a field, or a run of
/// fields of one group, nested in a message of their own.
enum Entry {
    Field(&'static Field),
    Group(&'static str, &'static [Field]),
}

/// The entries of `rmp.State` in order; the `k`-th has field number `k + 2`.
fn entries() -> impl Iterator<Item = Entry> {
    let mut at = 0;
    std::iter::from_fn(move || {
        let f = FIELDS.get(at)?;
        let Some(group) = f.group else {
            at += 1;
            return Some(Entry::Field(f));
        };
        let len = FIELDS[at..].iter().take_while(|g| g.group == Some(group)).count();
        let run = &FIELDS[at..at + len];
        at += len;
        Some(Entry::Group(group, run))
    })
}

/// The message type of an object field's components (`None`: not an object).
fn component_message(shape: Shape) -> Option<&'static str> {
    match shape {
        Shape::Object(c) => Some(match c {
            ["x", "y"] => "Vector2",
            ["x", "y", "z"] => "Vector3",
            ["x", "y", "z", "w"] => "Quaternion",
            // every object shape of FIELDS is one of the above (tested)
            _ => "Components",
        }),
        Shape::Symmetric3 => Some("SymmetricMatrix3"),
        Shape::Scalar | Shape::Flag | Shape::Array(_) => None,
    }
}

/// A group's message type: its name with a capital initial (`Ellipsoid`).
fn group_message(group: &str) -> String {
    let mut c = group.chars();
    c.next()
        .map(|first| first.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

const VARINT: u8 = 0;
const I64: u8 = 1;
const LEN: u8 = 2;

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

fn put_key(out: &mut Vec<u8>, number: u32, wire_type: u8) {
    put_varint(out, u64::from(number << 3 | u32::from(wire_type)));
}

/// The length of an object or array field's payload.
fn payload_len(shape: Shape) -> usize {
    match shape {
        // packed doubles
        Shape::Array(c) => 8 * c.len(),
        // a one-byte key and 8 bytes per component
        _ => 9 * shape.count(),
    }
}

/// The bytes of field `number` holding a value of `shape`.
fn field_len(number: u32, shape: Shape) -> usize {
    let key = varint_len(u64::from(number << 3));
    key + match shape {
        Shape::Scalar => 8,
        Shape::Flag => 1,
        shape => {
            let payload = payload_len(shape);
            varint_len(payload as u64) + payload
        }
    }
}

/// Appends field `number` holding `values[..shape.count()]`.
fn put_field(out: &mut Vec<u8>, number: u32, shape: Shape, values: &[f64; MAX_COMPONENTS]) {
    let values = &values[..shape.count()];
    match shape {
        Shape::Scalar => {
            put_key(out, number, I64);
            out.extend_from_slice(&values[0].to_le_bytes());
        }
        Shape::Flag => {
            put_key(out, number, VARINT);
            out.push(u8::from(values[0] != 0.0));
        }
        Shape::Array(_) => {
            put_key(out, number, LEN);
            put_varint(out, payload_len(shape) as u64);
            for v in values {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        Shape::Object(_) | Shape::Symmetric3 => {
            put_key(out, number, LEN);
            put_varint(out, payload_len(shape) as u64);
            for (component, v) in (1..).zip(values) {
                put_key(out, component, I64);
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
}

/// Appends the `rmp.State` message of `r` to `out`. No heap allocation once
/// `out` has grown.
pub fn write_state_protobuf(r: &RmpRecord, out: &mut Vec<u8>) {
    let (sec, nsec) = (r.stamp / 1_000_000_000, r.stamp % 1_000_000_000);
    put_key(out, 1, LEN);
    put_varint(out, (2 + varint_len(sec) + varint_len(nsec)) as u64);
    put_key(out, 1, VARINT);
    put_varint(out, sec);
    put_key(out, 2, VARINT);
    put_varint(out, nsec);
    let mut values = [0.0; MAX_COMPONENTS];
    for (number, entry) in (2..).zip(entries()) {
        match entry {
            Entry::Field(f) => {
                (f.values)(r, &mut values);
                put_field(out, number, f.shape, &values);
            }
            Entry::Group(_, fields) => {
                let len: usize = (1..).zip(fields).map(|(k, f)| field_len(k, f.shape)).sum();
                put_key(out, number, LEN);
                put_varint(out, len as u64);
                for (k, f) in (1..).zip(fields) {
                    (f.values)(r, &mut values);
                    put_field(out, k, f.shape, &values);
                }
            }
        }
    }
}

fn field(name: &str, number: u32, ty: Type) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number as i32),
        label: Some(Label::Optional as i32),
        r#type: Some(ty as i32),
        ..Default::default()
    }
}

fn message_field(name: &str, number: u32, type_name: &str) -> FieldDescriptorProto {
    FieldDescriptorProto {
        type_name: Some(format!(".{type_name}")),
        ..field(name, number, Type::Message)
    }
}

/// The descriptor of field `number` of `f`, adding the message type of its
/// components to `types` the first time it is used.
fn field_descriptor(f: &Field, number: u32, types: &mut Vec<DescriptorProto>) -> FieldDescriptorProto {
    match f.shape {
        Shape::Scalar => field(f.name, number, Type::Double),
        Shape::Flag => field(f.name, number, Type::Bool),
        Shape::Array(_) => FieldDescriptorProto {
            label: Some(Label::Repeated as i32),
            ..field(f.name, number, Type::Double)
        },
        shape => {
            let name = component_message(shape).unwrap_or_default();
            if !types.iter().any(|t| t.name.as_deref() == Some(name)) {
                types.push(DescriptorProto {
                    name: Some(name.into()),
                    field: (1..)
                        .zip(shape.components())
                        .map(|(k, c)| field(c, k, Type::Double))
                        .collect(),
                    ..Default::default()
                });
            }
            message_field(f.name, number, &format!("rmp.{name}"))
        }
    }
}

/// The schema of `/rmp/state`: a serialized `FileDescriptorSet` holding
/// `rmp/state.proto` (package `rmp`, proto3) and the
/// `google/protobuf/timestamp.proto` it imports.
pub fn state_descriptor_set() -> Vec<u8> {
    let timestamp = FileDescriptorProto {
        name: Some("google/protobuf/timestamp.proto".into()),
        package: Some("google.protobuf".into()),
        message_type: vec![DescriptorProto {
            name: Some("Timestamp".into()),
            field: vec![field("seconds", 1, Type::Int64), field("nanos", 2, Type::Int32)],
            ..Default::default()
        }],
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    let mut types = Vec::new();
    let mut state = vec![message_field("timestamp", 1, "google.protobuf.Timestamp")];
    let mut groups = Vec::new();
    for (number, entry) in (2..).zip(entries()) {
        match entry {
            Entry::Field(f) => state.push(field_descriptor(f, number, &mut types)),
            Entry::Group(name, fields) => {
                let message = group_message(name);
                let field = (1..)
                    .zip(fields)
                    .map(|(k, f)| field_descriptor(f, k, &mut types))
                    .collect();
                state.push(message_field(name, number, &format!("rmp.{message}")));
                groups.push(DescriptorProto {
                    name: Some(message),
                    field,
                    ..Default::default()
                });
            }
        }
    }
    types.extend(groups);
    types.push(DescriptorProto {
        name: Some("State".into()),
        field: state,
        ..Default::default()
    });
    let rmp = FileDescriptorProto {
        name: Some("rmp/state.proto".into()),
        package: Some("rmp".into()),
        dependency: vec!["google/protobuf/timestamp.proto".into()],
        message_type: types,
        syntax: Some("proto3".into()),
        ..Default::default()
    };
    FileDescriptorSet {
        file: vec![timestamp, rmp],
    }
    .encode_to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost_reflect::{DescriptorPool, DynamicMessage, Value};

    /// The writers' test record, with a finite measured force, a turned
    /// ellipsoid and a time of many varint bytes.
    fn record() -> RmpRecord {
        let mut r = crate::record::test_record();
        r.stamp = 1_700_000_000_123_456_789;
        r.measured_force = nalgebra::Vector3::new(1.0, 2.0, 480.0);
        r.orientation = nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        r
    }

    fn number(v: &Value) -> f64 {
        match v {
            Value::F64(x) => *x,
            Value::Bool(b) => f64::from(u8::from(*b)),
            other => panic!("not a number: {other:?}"),
        }
    }

    /// The message decodes (prost-reflect, from the schema) to every
    /// component of every field, bit for bit, under the JSON message's names.
    #[test]
    fn state_decodes_through_its_schema_to_every_value() {
        let pool = DescriptorPool::decode(state_descriptor_set().as_slice()).expect("a valid descriptor set");
        let desc = pool.get_message_by_name(STATE_MESSAGE).expect("rmp.State");
        let r = record();
        let mut bytes = Vec::new();
        write_state_protobuf(&r, &mut bytes);
        let msg = DynamicMessage::decode(desc, bytes.as_slice()).expect("decodes");
        let ts = msg.get_field_by_name("timestamp").unwrap();
        let ts = ts.as_message().unwrap();
        assert_eq!(ts.get_field_by_name("seconds").unwrap().as_i64(), Some(1_700_000_000));
        assert_eq!(ts.get_field_by_name("nanos").unwrap().as_i32(), Some(123_456_789));
        let mut values = [0.0; MAX_COMPONENTS];
        let mut checked = 0;
        for f in FIELDS {
            (f.values)(&r, &mut values);
            let parent = match f.group {
                Some(g) => msg.get_field_by_name(g).unwrap().as_message().unwrap().clone(),
                None => msg.clone(),
            };
            let v = parent.get_field_by_name(f.name).unwrap_or_else(|| panic!("{}", f.name));
            let got: Vec<f64> = match f.shape {
                Shape::Scalar | Shape::Flag => vec![number(&v)],
                Shape::Array(_) => v.as_list().unwrap().iter().map(number).collect(),
                shape => {
                    let m = v.as_message().unwrap();
                    shape
                        .components()
                        .iter()
                        .map(|c| number(&m.get_field_by_name(c).unwrap()))
                        .collect()
                }
            };
            let want = &values[..f.shape.count()];
            assert_eq!(got.len(), want.len(), "{}", f.name);
            for (g, w) in got.iter().zip(want) {
                assert!(
                    g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan()),
                    "{}: {g} vs {w}",
                    f.name
                );
                checked += 1;
            }
        }
        assert_eq!(checked, FIELDS.iter().map(|f| f.shape.count()).sum::<usize>());
        // nothing but the fields of the schema
        assert_eq!(msg.unknown_fields().count(), 0);
    }

    /// Every object shape has a message type of its own, and the schema
    /// declares each component message once.
    #[test]
    fn component_messages_are_named_and_declared_once() {
        for f in FIELDS {
            assert_ne!(component_message(f.shape), Some("Components"), "{}", f.name);
        }
        let pool = DescriptorPool::decode(state_descriptor_set().as_slice()).unwrap();
        for name in ["Vector2", "Vector3", "Quaternion", "SymmetricMatrix3", "Ellipsoid"] {
            assert!(pool.get_message_by_name(&format!("rmp.{name}")).is_some(), "{name}");
        }
        let file = pool.get_file_by_name("rmp/state.proto").unwrap();
        assert_eq!(file.messages().count(), 6);
    }

    /// Large times need several varint bytes; the lengths written in front
    /// of the nested messages still match their contents.
    #[test]
    fn varints_have_the_length_they_are_announced_with() {
        for v in [0, 1, 127, 128, 16_383, 16_384, u64::from(u32::MAX), u64::MAX] {
            let mut out = Vec::new();
            put_varint(&mut out, v);
            assert_eq!(out.len(), varint_len(v), "{v}");
        }
        let mut r = record();
        for stamp in [0, 999_999_999, u64::MAX] {
            r.stamp = stamp;
            let mut bytes = Vec::new();
            write_state_protobuf(&r, &mut bytes);
            let pool = DescriptorPool::decode(state_descriptor_set().as_slice()).unwrap();
            let msg = DynamicMessage::decode(pool.get_message_by_name(STATE_MESSAGE).unwrap(), bytes.as_slice())
                .expect("decodes");
            let ts = msg.get_field_by_name("timestamp").unwrap();
            let secs = ts.as_message().unwrap().get_field_by_name("seconds").unwrap();
            assert_eq!(secs.as_i64(), Some((stamp / 1_000_000_000) as i64));
        }
    }
}

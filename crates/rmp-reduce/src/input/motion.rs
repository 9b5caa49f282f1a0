//! OpenSim motion tables (`.mot`, `.sto`): the coordinates of a trial (IK,
//! RRA, CMC or forward-simulation output), its speeds, or the force plates'
//! ground reactions ([`crate::input::grf`]).
//!
//! The format, as OpenSim writes it: header lines up to a line `endheader`
//! (`key=value` lines among them: `inDegrees=yes|no`, `nRows=N`,
//! `nColumns=N`, checked when present; the rest is read past), then a line of
//! column names, the first `time`, then one row of numbers per sample,
//! separated by tabs or spaces. Times increase strictly, at any step.
//!
//! Angles: `inDegrees=yes` means degrees, `inDegrees=no` radians, and no
//! `inDegrees` line degrees (the SIMM header OpenSim's analyses write).
//! An explicit [`AngleUnit`] overrides the header.
//!
//! Every problem (no `endheader`, a ragged row, a column named twice, NaN or
//! infinity, a time that does not increase, counts that disagree with the
//! header, an unknown coordinate) is a [`ReduceError::MalformedLog`] naming
//! the file and the line.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use rmp_core::Model;

use crate::error::{ReduceError, Result};
use crate::input::joints::JointSample;

/// Largest motion file read (bytes).
pub const MAX_MOTION_BYTES: u64 = 1 << 30;

/// The unit of a table's rotational coordinates (and of their speeds).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleUnit {
    /// Degrees (per second, for speeds).
    Degrees,
    /// Radians (per second, for speeds).
    Radians,
}

impl AngleUnit {
    /// The factor to radians.
    pub fn to_radians(self) -> f64 {
        match self {
            Self::Degrees => std::f64::consts::PI / 180.0,
            Self::Radians => 1.0,
        }
    }
}

impl std::str::FromStr for AngleUnit {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "deg" | "degrees" => Ok(Self::Degrees),
            "rad" | "radians" => Ok(Self::Radians),
            other => Err(format!("angles must be 'deg' or 'rad', got '{other}'")),
        }
    }
}

/// One OpenSim table: the columns after `time`, and its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionTable {
    /// The file, as messages name it.
    pub shown: String,
    /// The column names after `time`.
    pub columns: Vec<String>,
    /// Each row's time (s), strictly increasing.
    pub times: Vec<f64>,
    /// The values, row after row, `columns.len()` per row.
    pub values: Vec<f64>,
    /// Each row's line number (1-based).
    pub lines: Vec<usize>,
    /// The header's `inDegrees` (`None`: no such line).
    pub in_degrees: Option<bool>,
    /// The line number of the column names.
    pub names_line: usize,
}

fn malformed(shown: &str, line: usize, msg: impl std::fmt::Display) -> ReduceError {
    ReduceError::MalformedLog(format!("{shown}:{line}: {msg}"))
}

/// `key=value` of a header line, the key lowercased.
fn header_pair(line: &str) -> Option<(String, &str)> {
    let (k, v) = line.split_once('=')?;
    Some((k.trim().to_ascii_lowercase(), v.trim()))
}

impl MotionTable {
    /// Reads a `.mot` / `.sto` file.
    ///
    /// # Errors
    /// [`ReduceError::Io`] when it cannot be read (or is larger than
    /// [`MAX_MOTION_BYTES`]); else as [`MotionTable::parse`].
    pub fn read(path: &Path) -> Result<Self> {
        let meta = std::fs::metadata(path).map_err(|e| ReduceError::io_at("open", path, e))?;
        if meta.is_dir() {
            return Err(ReduceError::io_kind(
                std::io::ErrorKind::InvalidInput,
                format!("{} is a directory, not an OpenSim table (.mot / .sto)", path.display()),
            ));
        }
        if meta.len() > MAX_MOTION_BYTES {
            return Err(ReduceError::io_kind(
                std::io::ErrorKind::InvalidData,
                format!(
                    "{} has {} bytes, more than an OpenSim table may ({MAX_MOTION_BYTES})",
                    path.display(),
                    meta.len()
                ),
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| ReduceError::io_at("read", path, e))?;
        let shown = path.display().to_string();
        let text = String::from_utf8(bytes).map_err(|e| {
            let line = 1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            malformed(&shown, line, "not UTF-8 text")
        })?;
        Self::parse(&text, &shown)
    }

    /// Parses the text of an OpenSim table; `shown` names it in messages.
    ///
    /// # Errors
    /// [`ReduceError::MalformedLog`] naming `shown` and the line.
    pub fn parse(text: &str, shown: &str) -> Result<Self> {
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        let mut in_degrees = None;
        let mut n_rows: Option<(usize, usize)> = None;
        let mut n_columns: Option<(usize, usize)> = None;
        let mut ended = false;
        for (no, line) in lines.by_ref() {
            let trimmed = line.trim();
            if trimmed.eq_ignore_ascii_case("endheader") {
                ended = true;
                break;
            }
            let Some((key, value)) = header_pair(trimmed) else {
                continue;
            };
            let count = || {
                value
                    .parse::<usize>()
                    .map(|n| (n, no))
                    .map_err(|_| malformed(shown, no, format!("{key}={value} is not a count")))
            };
            match key.as_str() {
                "indegrees" => {
                    in_degrees = Some(match value.to_ascii_lowercase().as_str() {
                        "yes" => true,
                        "no" => false,
                        _ => return Err(malformed(shown, no, format!("inDegrees={value}: expected yes or no"))),
                    })
                }
                "nrows" => n_rows = Some(count()?),
                "ncolumns" => n_columns = Some(count()?),
                _ => {}
            }
        }
        if !ended {
            let last = text.lines().count().max(1);
            return Err(malformed(
                shown,
                last,
                "no 'endheader' line: not an OpenSim table (.mot / .sto)",
            ));
        }
        let (names_line, names) = lines
            .by_ref()
            .find(|(_, l)| !l.trim().is_empty())
            .ok_or_else(|| malformed(shown, text.lines().count(), "no column names after 'endheader'"))?;
        let names: Vec<&str> = names.split_whitespace().collect();
        if !names[0].eq_ignore_ascii_case("time") {
            return Err(malformed(
                shown,
                names_line,
                format!("the first column is '{}', expected 'time'", names[0]),
            ));
        }
        let mut seen = HashSet::new();
        for name in &names {
            if !seen.insert(*name) {
                return Err(malformed(shown, names_line, format!("column '{name}' is named twice")));
            }
        }
        if let Some((n, no)) = n_columns {
            if n != names.len() {
                return Err(malformed(
                    shown,
                    no,
                    format!(
                        "nColumns={n}, but the table has {} columns (line {names_line})",
                        names.len()
                    ),
                ));
            }
        }
        let width = names.len();
        let mut table = Self {
            shown: shown.to_string(),
            columns: names[1..].iter().map(|s| s.to_string()).collect(),
            times: Vec::new(),
            values: Vec::new(),
            lines: Vec::new(),
            in_degrees,
            names_line,
        };
        for (no, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let mut count = 0;
            for (k, cell) in line.split_whitespace().enumerate() {
                count += 1;
                if k >= width {
                    continue;
                }
                let v: f64 = cell
                    .parse()
                    .map_err(|_| malformed(shown, no, format!("column '{}': '{cell}' is not a number", names[k])))?;
                if !v.is_finite() {
                    return Err(malformed(shown, no, format!("column '{}' is {cell}", names[k])));
                }
                if k == 0 {
                    if let Some(&prev) = table.times.last() {
                        if v <= prev {
                            return Err(malformed(
                                shown,
                                no,
                                format!("time {v} s does not increase (the row before is at {prev} s)"),
                            ));
                        }
                    }
                    table.times.push(v);
                } else {
                    table.values.push(v);
                }
            }
            if count != width {
                return Err(malformed(
                    shown,
                    no,
                    format!("{count} values in a row of a table of {width} columns"),
                ));
            }
            table.lines.push(no);
        }
        if table.times.is_empty() {
            return Err(malformed(shown, names_line, "no rows after the column names"));
        }
        if let Some((n, no)) = n_rows {
            if n != table.times.len() {
                return Err(malformed(
                    shown,
                    no,
                    format!("nRows={n}, but the table has {} rows", table.times.len()),
                ));
            }
        }
        Ok(table)
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether it has no row (never, once parsed).
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Row `i`'s values (after `time`).
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.columns.len();
        &self.values[i * w..(i + 1) * w]
    }

    /// The index of the column `name` (after `time`).
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The unit its angles are in: `explicit` if given, else as the header
    /// says (no `inDegrees` line: degrees).
    pub fn angle_unit(&self, explicit: Option<AngleUnit>) -> AngleUnit {
        explicit.unwrap_or(match self.in_degrees {
            Some(false) => AngleUnit::Radians,
            _ => AngleUnit::Degrees,
        })
    }
}

/// What a motion's columns are matched against: the model's coordinates of
/// `q` (in `joint_names` order), which of them are angles, their default
/// values, and the names of the coordinates it does not move (an OpenSim
/// model's locked and coupled coordinates).
#[derive(Debug, Clone)]
pub struct ModelCoordinates {
    /// `Model::joint_names`.
    pub names: Vec<String>,
    /// Whether each is an angle (it turns some revolute joint).
    pub rotational: Vec<bool>,
    /// Each one's value when the motion lacks it (rad or m).
    pub defaults: Vec<f64>,
    /// Coordinates of the model file that are not in `q`: their columns are
    /// read past.
    pub fixed: HashSet<String>,
}

impl ModelCoordinates {
    /// The coordinates of `model`; `osim` is its OpenSim text, if it is one
    /// (the `<Coordinate>`s' `default_value`, and the coordinates not in `q`).
    pub fn of(model: &Model, osim: Option<&str>) -> Self {
        let names: Vec<String> = model.joint_names().map(str::to_string).collect();
        let mut rotational = vec![false; names.len()];
        for body in model.bodies() {
            use rmp_core::model::JointCoordinate as C;
            let leader = match body.coordinate {
                C::Active(j) | C::Mimic { leader: j, .. } | C::Coupled { leader: j, .. } => j,
                // A ball joint's entries are its quaternion's, not angles.
                C::Root | C::Ball { .. } => continue,
            };
            if !body.prismatic {
                if let Some(r) = rotational.get_mut(leader) {
                    *r = true;
                }
            }
        }
        let mut defaults = model.neutral();
        let mut fixed = HashSet::new();
        if let Some(doc) = osim.and_then(|t| roxmltree::Document::parse(t).ok()) {
            let index: HashMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
            for c in doc.descendants().filter(|n| n.has_tag_name("Coordinate")) {
                let Some(name) = c.attribute("name") else { continue };
                match index.get(name) {
                    Some(&j) => {
                        let default = c
                            .children()
                            .find(|n| n.has_tag_name("default_value"))
                            .and_then(|n| n.text())
                            .and_then(|t| t.trim().parse::<f64>().ok())
                            .filter(|v| v.is_finite());
                        if let Some(v) = default {
                            defaults[j] = v;
                        }
                    }
                    None => {
                        fixed.insert(name.to_string());
                    }
                }
            }
        }
        Self {
            names,
            rotational,
            defaults,
            fixed,
        }
    }
}

/// A motion (and optionally its speeds) as joint samples, every angle in
/// radians.
#[derive(Debug, Clone, Copy)]
pub struct MotionInputs<'a> {
    /// The coordinates.
    pub motion: &'a MotionTable,
    /// Their speeds (the same rows), if measured.
    pub speeds: Option<&'a MotionTable>,
    /// Overrides both files' `inDegrees`.
    pub angles: Option<AngleUnit>,
}

/// Each table column's coordinate index (`None`: read past).
fn match_columns(
    table: &MotionTable,
    coords: &ModelCoordinates,
    warn: &mut dyn FnMut(String),
) -> Result<Vec<Option<usize>>> {
    let index: HashMap<&str, usize> = coords.names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let mut read_past = Vec::new();
    let mut map = Vec::with_capacity(table.columns.len());
    for c in &table.columns {
        match index.get(c.as_str()) {
            Some(&j) => map.push(Some(j)),
            None if coords.fixed.contains(c) => {
                read_past.push(c.as_str());
                map.push(None);
            }
            None => {
                return Err(malformed(
                    &table.shown,
                    table.names_line,
                    format!(
                        "column '{c}' is no coordinate of the model (its coordinates: {})",
                        coords.names.join(", ")
                    ),
                ))
            }
        }
    }
    if !read_past.is_empty() {
        warn(format!(
            "{}: columns of coordinates the model does not move (locked or coupled) read past: {}",
            table.shown,
            read_past.join(", ")
        ));
    }
    Ok(map)
}

/// Seconds to the nanoseconds of a sample time.
fn nanoseconds(table: &MotionTable, row: usize) -> Result<i64> {
    let t = table.times[row];
    if !(0.0..=9.0e9).contains(&t) {
        return Err(malformed(
            &table.shown,
            table.lines[row],
            format!("time {t} s is outside 0 .. 9e9 s"),
        ));
    }
    Ok((t * 1e9).round() as i64)
}

/// The joint samples of a motion: each row's coordinates by name into
/// `Model::joint_names` order (angles to radians), the coordinates it lacks
/// at their default value (one warning names them), with the speeds' row
/// as measured velocities.
///
/// Warns when a file read as radians has an angle beyond `2 pi` (degrees
/// written under `inDegrees=no`, as some OpenSim analyses do).
///
/// # Errors
/// A column that is no coordinate of the model; speeds whose times or
/// coordinates differ from the motion's; a time outside `0 .. 9e9 s`.
pub fn joint_samples(
    inputs: MotionInputs<'_>,
    coords: &ModelCoordinates,
    warn: &mut dyn FnMut(String),
) -> Result<Vec<JointSample>> {
    let motion = inputs.motion;
    let map = match_columns(motion, coords, warn)?;
    let n = coords.names.len();
    let mut present = vec![false; n];
    for j in map.iter().flatten() {
        present[*j] = true;
    }
    let absent: Vec<&str> = (0..n)
        .filter(|&j| !present[j])
        .map(|j| coords.names[j].as_str())
        .collect();
    if !absent.is_empty() {
        warn(format!(
            "{}: no column for {}: held at the model's default value",
            motion.shown,
            absent.join(", ")
        ));
    }
    let unit = motion.angle_unit(inputs.angles);
    check_radians(motion, &map, coords, inputs.angles, warn);
    let scale: Vec<f64> = (0..n)
        .map(|j| if coords.rotational[j] { unit.to_radians() } else { 1.0 })
        .collect();
    let speeds = match inputs.speeds {
        Some(s) => Some(speed_columns(motion, s, &map, coords, inputs.angles, warn)?),
        None => None,
    };
    let mut out = Vec::with_capacity(motion.len());
    for row in 0..motion.len() {
        let t = nanoseconds(motion, row)?;
        let mut q = coords.defaults.clone();
        for (k, v) in motion.row(row).iter().enumerate() {
            if let Some(j) = map[k] {
                q[j] = v * scale[j];
            }
        }
        let qd = speeds.as_ref().map(|(table, map, scale)| {
            let mut qd = vec![0.0; n];
            for (k, v) in table.row(row).iter().enumerate() {
                if let Some(j) = map[k] {
                    qd[j] = v * scale[j];
                }
            }
            qd
        });
        out.push(JointSample {
            log_time: u64::try_from(t).unwrap_or(0),
            t,
            q,
            qd,
        });
    }
    Ok(out)
}

/// The speeds' table with its column map and scales, checked against the motion.
type SpeedColumns<'a> = (&'a MotionTable, Vec<Option<usize>>, Vec<f64>);

fn speed_columns<'a>(
    motion: &MotionTable,
    speeds: &'a MotionTable,
    motion_map: &[Option<usize>],
    coords: &ModelCoordinates,
    angles: Option<AngleUnit>,
    warn: &mut dyn FnMut(String),
) -> Result<SpeedColumns<'a>> {
    if speeds.len() != motion.len() {
        return Err(malformed(
            &speeds.shown,
            speeds.names_line,
            format!(
                "{} rows of speeds for {} rows of coordinates in {}",
                speeds.len(),
                motion.len(),
                motion.shown
            ),
        ));
    }
    for row in 0..motion.len() {
        if (speeds.times[row] - motion.times[row]).abs() > 1e-6 {
            return Err(malformed(
                &speeds.shown,
                speeds.lines[row],
                format!(
                    "time {} s, but row {} of {} is at {} s",
                    speeds.times[row],
                    row + 1,
                    motion.shown,
                    motion.times[row]
                ),
            ));
        }
    }
    let map = match_columns(speeds, coords, &mut |_| {})?;
    let have: HashSet<usize> = map.iter().flatten().copied().collect();
    if let Some(j) = motion_map.iter().flatten().find(|j| !have.contains(j)) {
        return Err(malformed(
            &speeds.shown,
            speeds.names_line,
            format!("no speed of '{}', a coordinate of {}", coords.names[*j], motion.shown),
        ));
    }
    let unit = speeds.angle_unit(angles);
    if angles.is_none() && unit == AngleUnit::Radians {
        // speeds legitimately pass 2 pi rad/s; compare them with the motion's own rates
        let ratio = rate_ratio(motion, speeds, motion_map, &map, coords, motion.angle_unit(None));
        if ratio.is_some_and(|r| r > 20.0) {
            warn(format!(
                "{} says inDegrees=no, but its angular speeds are {:.0} times the motion's rates in radians: degrees per second? (pass angles explicitly: --angles deg)",
                speeds.shown,
                ratio.unwrap_or(0.0)
            ));
        }
    }
    let scale = (0..coords.names.len())
        .map(|j| if coords.rotational[j] { unit.to_radians() } else { 1.0 })
        .collect();
    Ok((speeds, map, scale))
}

/// The median ratio of the speeds' angular values to the motion's central
/// differences (in radians), where the differences are not tiny.
fn rate_ratio(
    motion: &MotionTable,
    speeds: &MotionTable,
    motion_map: &[Option<usize>],
    speed_map: &[Option<usize>],
    coords: &ModelCoordinates,
    motion_unit: AngleUnit,
) -> Option<f64> {
    let mut ratios = Vec::new();
    for (km, j) in motion_map.iter().enumerate() {
        let Some(j) = *j else { continue };
        let Some(ks) = speed_map.iter().position(|s| *s == Some(j)) else {
            continue;
        };
        if !coords.rotational[j] {
            continue;
        }
        for row in 1..motion.len().saturating_sub(1) {
            let dt = motion.times[row + 1] - motion.times[row - 1];
            let rate = (motion.row(row + 1)[km] - motion.row(row - 1)[km]) / dt * motion_unit.to_radians();
            if rate.abs() > 0.05 {
                ratios.push(speeds.row(row)[ks] / rate);
            }
        }
    }
    if ratios.is_empty() {
        return None;
    }
    ratios.sort_by(f64::total_cmp);
    Some(ratios[ratios.len() / 2])
}

/// Warns when a table read as radians (by its header) holds an angle beyond `2 pi`.
fn check_radians(
    table: &MotionTable,
    map: &[Option<usize>],
    coords: &ModelCoordinates,
    angles: Option<AngleUnit>,
    warn: &mut dyn FnMut(String),
) {
    if angles.is_some() || table.angle_unit(None) != AngleUnit::Radians {
        return;
    }
    let mut largest: Option<(f64, &str)> = None;
    for row in 0..table.len() {
        for (k, v) in table.row(row).iter().enumerate() {
            if map[k].is_some_and(|j| coords.rotational[j]) && largest.is_none_or(|(m, _)| v.abs() > m) {
                largest = Some((v.abs(), table.columns[k].as_str()));
            }
        }
    }
    if let Some((m, name)) = largest.filter(|(m, _)| *m > std::f64::consts::TAU) {
        warn(format!(
            "{} says inDegrees=no, but '{name}' reaches {m:.3}, more than 2 pi: degrees? (pass angles explicitly: --angles deg)",
            table.shown
        ));
    }
}

/// Whether `path` names an OpenSim table (`.mot` or `.sto`).
pub fn is_motion_path(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mot") || e.eq_ignore_ascii_case("sto"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "Coordinates\nversion=1\nnRows=3\nnColumns=3\ninDegrees=yes\nendheader\n\
time\ta\tb\n0.0\t1\t2\n0.01\t3 4\n   0.025   5   6\n";

    fn parse_err(text: &str) -> String {
        MotionTable::parse(text, "m.mot").expect_err("malformed").to_string()
    }

    #[test]
    fn reads_tabs_spaces_and_irregular_steps() {
        let t = MotionTable::parse(GOOD, "m.mot").unwrap();
        assert_eq!(t.columns, ["a", "b"]);
        assert_eq!(t.times, [0.0, 0.01, 0.025]);
        assert_eq!(t.row(1), [3.0, 4.0]);
        assert_eq!(t.lines, [8, 9, 10]);
        assert_eq!(t.in_degrees, Some(true));
        assert_eq!(t.angle_unit(None), AngleUnit::Degrees);
        assert_eq!(t.angle_unit(Some(AngleUnit::Radians)), AngleUnit::Radians);
        let simm = "name x\ndatacolumns 2\nendheader\ntime x\n0 1\n";
        let t = MotionTable::parse(simm, "s.mot").unwrap();
        assert_eq!((t.in_degrees, t.angle_unit(None)), (None, AngleUnit::Degrees));
        let rad = GOOD.replace("inDegrees=yes", "inDegrees=no");
        assert_eq!(
            MotionTable::parse(&rad, "r.sto").unwrap().angle_unit(None),
            AngleUnit::Radians
        );
    }

    #[test]
    fn malformed_tables_name_the_file_and_line() {
        assert!(parse_err("time a\n0 1\n").starts_with("m.mot:2: no 'endheader'"));
        let e = parse_err(&GOOD.replace("0.01\t3 4", "0.01\t3"));
        assert!(e.starts_with("m.mot:9: 2 values in a row of a table of 3"), "{e}");
        let e = parse_err(&GOOD.replace("time\ta\tb", "time\ta\ta"));
        assert!(e.starts_with("m.mot:7: column 'a' is named twice"), "{e}");
        let e = parse_err(&GOOD.replace("\t3 4", "\tNaN 4"));
        assert!(e.starts_with("m.mot:9: column 'a' is NaN"), "{e}");
        let e = parse_err(&GOOD.replace("0.025", "0.005"));
        assert!(e.starts_with("m.mot:10: time 0.005 s does not increase"), "{e}");
        let e = parse_err(&GOOD.replace("nRows=3", "nRows=4"));
        assert!(e.starts_with("m.mot:3: nRows=4, but the table has 3 rows"), "{e}");
        let e = parse_err(&GOOD.replace("nColumns=3", "nColumns=2"));
        assert!(e.starts_with("m.mot:4: nColumns=2"), "{e}");
        let e = parse_err(&GOOD.replace("time\t", "t\t"));
        assert!(e.starts_with("m.mot:7: the first column is 't'"), "{e}");
        let e = parse_err(&GOOD.replace("\t3 4", "\t3 x"));
        assert!(e.starts_with("m.mot:9: column 'b': 'x' is not a number"), "{e}");
        let e = parse_err("endheader\ntime a\n");
        assert!(e.starts_with("m.mot:2: no rows"), "{e}");
        let e = parse_err(&GOOD.replace("inDegrees=yes", "inDegrees=maybe"));
        assert!(e.starts_with("m.mot:5: inDegrees=maybe"), "{e}");
    }

    fn coords() -> ModelCoordinates {
        ModelCoordinates {
            names: vec!["tilt".into(), "tx".into(), "knee".into()],
            rotational: vec![true, false, true],
            defaults: vec![0.0, 0.0, -0.5],
            fixed: ["mtp".to_string()].into_iter().collect(),
        }
    }

    #[test]
    fn columns_by_name_angles_to_radians_defaults_kept() {
        let text = "endheader\ntime tx tilt mtp\n0.5 1.5 90 7\n0.6 1.6 180 7\n";
        let t = MotionTable::parse(text, "m.mot").unwrap();
        let mut warnings = Vec::new();
        let inputs = MotionInputs {
            motion: &t,
            speeds: None,
            angles: None,
        };
        let s = joint_samples(inputs, &coords(), &mut |w| warnings.push(w)).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].t, 500_000_000);
        assert!((s[1].q[0] - std::f64::consts::PI).abs() < 1e-15);
        assert_eq!((s[1].q[1], s[1].q[2]), (1.6, -0.5));
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(
            warnings.iter().any(|w| w.contains("no column for knee")),
            "{warnings:?}"
        );
        assert!(warnings.iter().any(|w| w.contains("read past: mtp")), "{warnings:?}");
        // radians claimed, degrees held: a warning; an explicit unit silences it
        let rad = MotionTable::parse(&format!("inDegrees=no\n{text}"), "r.sto").unwrap();
        let mut warnings = Vec::new();
        let inputs = MotionInputs { motion: &rad, ..inputs };
        let s = joint_samples(inputs, &coords(), &mut |w| warnings.push(w)).unwrap();
        assert_eq!(s[1].q[0], 180.0);
        assert!(
            warnings
                .iter()
                .any(|w| w.contains("'tilt' reaches 180.000, more than 2 pi")),
            "{warnings:?}"
        );
        let mut warnings = Vec::new();
        let inputs = MotionInputs {
            angles: Some(AngleUnit::Degrees),
            ..inputs
        };
        joint_samples(inputs, &coords(), &mut |w| warnings.push(w)).unwrap();
        assert!(!warnings.iter().any(|w| w.contains("2 pi")), "{warnings:?}");
        // an unknown coordinate is an error naming the file and line
        let bad = MotionTable::parse("x\nendheader\ntime hip\n0 1\n", "b.mot").unwrap();
        let inputs = MotionInputs { motion: &bad, ..inputs };
        let e = joint_samples(inputs, &coords(), &mut |_| {}).unwrap_err().to_string();
        assert!(e.starts_with("b.mot:3: column 'hip' is no coordinate"), "{e}");
    }

    #[test]
    fn speeds_are_measured_velocities() {
        let q = MotionTable::parse(
            "endheader\ntime tilt tx knee\n0 0 0 0\n0.1 10 0.1 0\n0.2 20 0.2 0\n",
            "q.mot",
        )
        .unwrap();
        let u = MotionTable::parse(
            "endheader\ntime tilt tx knee\n0 100 1 0\n0.1 100 1 0\n0.2 100 1 0\n",
            "u.sto",
        )
        .unwrap();
        let inputs = MotionInputs {
            motion: &q,
            speeds: Some(&u),
            angles: None,
        };
        let s = joint_samples(inputs, &coords(), &mut |_| {}).unwrap();
        let qd = s[1].qd.as_ref().unwrap();
        assert!((qd[0] - 100f64.to_radians()).abs() < 1e-12 && qd[1] == 1.0);
        // rows that do not line up, or a coordinate without its speed
        let late =
            MotionTable::parse("endheader\ntime tilt tx knee\n0 1 1 0\n0.1 1 1 0\n0.3 1 1 0\n", "u.sto").unwrap();
        let inputs = MotionInputs {
            speeds: Some(&late),
            ..inputs
        };
        let e = joint_samples(inputs, &coords(), &mut |_| {}).unwrap_err().to_string();
        assert!(e.starts_with("u.sto:5: time 0.3 s"), "{e}");
        let short = MotionTable::parse("endheader\ntime tilt knee\n0 1 0\n0.1 1 0\n0.2 1 0\n", "u.sto").unwrap();
        let inputs = MotionInputs {
            speeds: Some(&short),
            ..inputs
        };
        let e = joint_samples(inputs, &coords(), &mut |_| {}).unwrap_err().to_string();
        assert!(e.contains("no speed of 'tx'"), "{e}");
        // degrees per second under inDegrees=no: a warning
        let rad = MotionTable::parse(
            "inDegrees=no\nendheader\ntime tilt tx knee\n0 100 1 0\n0.1 100 1 0\n0.2 100 1 0\n",
            "u.sto",
        )
        .unwrap();
        let mut warnings = Vec::new();
        let inputs = MotionInputs {
            speeds: Some(&rad),
            ..inputs
        };
        joint_samples(inputs, &coords(), &mut |w| warnings.push(w)).unwrap();
        assert!(
            warnings.iter().any(|w| w.contains("degrees per second")),
            "{warnings:?}"
        );
    }
}

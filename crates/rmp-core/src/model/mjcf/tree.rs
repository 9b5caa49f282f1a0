//! The MJCF document as an owned element tree, `<include>`s spliced in.
//!
//! Every file (the main text and each included one) passes the shared XML
//! hardening ([`crate::model::xml::prescan`]: size, depth, no `<!ENTITY>`)
//! before `roxmltree` parses it; the texts of all files together are capped
//! at [`MAX_URDF_BYTES`], includes nest at most [`MAX_INCLUDE_DEPTH`] deep
//! and number at most [`MAX_INCLUDES`],
//! a file that includes itself (directly or not) is an error, and the spliced
//! tree is at most [`MAX_XML_DEPTH`] deep.

use std::path::{Path, PathBuf};

use crate::model::{MAX_URDF_BYTES, MAX_XML_DEPTH};
use crate::{Result, RmpError};

/// How deep `<include>`s may nest (MJCF robot files use one or two levels).
pub const MAX_INCLUDE_DEPTH: usize = 16;

/// How many `<include>`s a model may resolve in all (a file included twice
/// counts twice), so that a fan-out of includes cannot multiply the work.
pub const MAX_INCLUDES: usize = 1024;

/// One XML element: its tag, attributes in document order, children.
#[derive(Debug)]
pub(super) struct Element {
    pub tag: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Element>,
    /// Index of its file in [`Document::files`].
    pub file: usize,
    /// 1-based line of its start tag.
    pub line: u32,
}

impl Element {
    /// The attribute's value, if the element has it.
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// The `<mujoco>` root with every include resolved.
#[derive(Debug)]
pub(super) struct Document {
    pub root: Element,
    /// Display names of the files, the main text first.
    pub files: Vec<String>,
}

impl Document {
    /// "where: message" for an element.
    pub fn locate(&self, el: &Element) -> String {
        format!("{} line {}", self.files[el.file], el.line)
    }
}

fn parse_err(msg: String) -> RmpError {
    RmpError::MjcfParse(msg)
}

struct Loader {
    files: Vec<String>,
    /// Canonical paths of the files being included, outermost first (cycle guard).
    open: Vec<PathBuf>,
    total_bytes: usize,
}

/// Parses the main MJCF text (`name` is how messages call it) and every file
/// it includes, relative to the including file's directory (`base_dir` for
/// the main text).
pub(super) fn load(xml: &str, name: &str, base_dir: &Path) -> Result<Document> {
    let mut loader = Loader {
        files: vec![name.to_string()],
        open: Vec::new(),
        total_bytes: xml.len(),
    };
    let mut roots = loader.parse_file(xml, 0, base_dir, 0)?;
    let root = roots
        .pop()
        .ok_or_else(|| parse_err(format!("{name}: no root element")))?;
    Ok(Document {
        root,
        files: loader.files,
    })
}

impl Loader {
    /// Parses one file's text; returns `[root]` for the main file, the root's
    /// children for an included one (they replace the `<include>`).
    fn parse_file(&mut self, xml: &str, file: usize, dir: &Path, depth: usize) -> Result<Vec<Element>> {
        let shown = self.files[file].clone();
        super::super::xml::prescan(xml, "MJCF", |m| parse_err(format!("{shown}: {m}")))?;
        let doc = roxmltree::Document::parse(xml).map_err(|e| parse_err(format!("{shown}: {e}")))?;
        let root = doc.root_element();
        if root.tag_name().name() != "mujoco" {
            return Err(parse_err(format!(
                "{shown}: the root element is <{}>, not <mujoco>",
                root.tag_name().name()
            )));
        }
        if file == 0 {
            Ok(vec![self.convert(&doc, root, file, dir, depth)?])
        } else {
            let mut out = Vec::new();
            for child in root.children().filter(|n| n.is_element()) {
                out.extend(self.element_or_include(&doc, child, file, dir, depth)?);
            }
            Ok(out)
        }
    }

    fn line(doc: &roxmltree::Document, node: roxmltree::Node) -> u32 {
        doc.text_pos_at(node.range().start).row
    }

    fn element_or_include(
        &mut self,
        doc: &roxmltree::Document,
        node: roxmltree::Node,
        file: usize,
        dir: &Path,
        depth: usize,
    ) -> Result<Vec<Element>> {
        if node.tag_name().name() != "include" {
            return Ok(vec![self.convert(doc, node, file, dir, depth)?]);
        }
        let at = format!("{} line {}", self.files[file], Self::line(doc, node));
        let name = node
            .attribute("file")
            .ok_or_else(|| parse_err(format!("{at}: <include> needs a 'file' attribute")))?;
        if self.open.len() >= MAX_INCLUDE_DEPTH {
            return Err(parse_err(format!(
                "{at}: <include>s nested more than {MAX_INCLUDE_DEPTH} deep"
            )));
        }
        if self.files.len() > MAX_INCLUDES {
            return Err(parse_err(format!("{at}: more than {MAX_INCLUDES} <include>s")));
        }
        let path = dir.join(name);
        let canonical = path.canonicalize().map_err(|e| RmpError::Io {
            kind: e.kind(),
            message: format!("{at}: cannot include '{}': {e}", path.display()),
        })?;
        if self.open.contains(&canonical) {
            return Err(parse_err(format!(
                "{at}: '{}' includes itself (an include cycle)",
                path.display()
            )));
        }
        let text = super::super::xml::read_bounded(&path, "MJCF").map_err(|e| match e {
            RmpError::Io { kind, message } => RmpError::Io {
                kind,
                message: format!("{at}: {message}"),
            },
            other => other,
        })?;
        self.total_bytes += text.len();
        if self.total_bytes > MAX_URDF_BYTES {
            return Err(parse_err(format!(
                "{at}: the MJCF files together are over the limit of {} MiB",
                MAX_URDF_BYTES >> 20
            )));
        }
        self.files.push(path.display().to_string());
        let index = self.files.len() - 1;
        let sub_dir = canonical.parent().map_or_else(|| dir.to_path_buf(), Path::to_path_buf);
        self.open.push(canonical);
        let out = self.parse_file(&text, index, &sub_dir, depth);
        self.open.pop();
        out
    }

    fn convert(
        &mut self,
        doc: &roxmltree::Document,
        node: roxmltree::Node,
        file: usize,
        dir: &Path,
        depth: usize,
    ) -> Result<Element> {
        let line = Self::line(doc, node);
        if depth >= MAX_XML_DEPTH {
            return Err(parse_err(format!(
                "{} line {line}: XML elements (includes spliced in) nested more than {MAX_XML_DEPTH} deep",
                self.files[file]
            )));
        }
        let attrs = node
            .attributes()
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect();
        let mut children = Vec::new();
        for child in node.children().filter(|n| n.is_element()) {
            children.extend(self.element_or_include(doc, child, file, dir, depth + 1)?);
        }
        Ok(Element {
            tag: node.tag_name().name().to_string(),
            attrs,
            children,
            file,
            line,
        })
    }
}

//! XML hardening shared by the URDF and MJCF loaders: a bounded file reader
//! and a pre-parse scan for size, nesting depth and DTD entities.

use super::{MAX_URDF_BYTES, MAX_XML_DEPTH};
use crate::{Result, RmpError};

/// Reads a robot file (`what` is "URDF" or "MJCF", for the messages): a regular
/// file of at most [`MAX_URDF_BYTES`], read through a bounded reader (so
/// `/dev/zero` or a FIFO fails fast, not never).
///
/// # Errors
/// [`RmpError::Io`] naming the file and the problem.
pub(crate) fn read_bounded(path: &std::path::Path, what: &str) -> Result<String> {
    use std::io::{ErrorKind, Read};
    let io = |kind: ErrorKind, problem: String| RmpError::Io {
        kind,
        message: format!("cannot read {what} '{}': {problem}", path.display()),
    };
    let os = |e: std::io::Error| io(e.kind(), e.to_string());
    let too_large = || {
        io(
            ErrorKind::InvalidInput,
            format!("larger than {} MiB", MAX_URDF_BYTES >> 20),
        )
    };
    let meta = std::fs::metadata(path).map_err(os)?;
    if meta.is_dir() {
        return Err(io(ErrorKind::IsADirectory, "it is a directory, not a file".into()));
    }
    if !meta.is_file() {
        return Err(io(ErrorKind::InvalidInput, "not a regular file".into()));
    }
    if meta.len() > MAX_URDF_BYTES as u64 {
        return Err(too_large());
    }
    let file = std::fs::File::open(path).map_err(os)?;
    let mut xml = String::new();
    file.take(MAX_URDF_BYTES as u64 + 1)
        .read_to_string(&mut xml)
        .map_err(|e| match e.kind() {
            ErrorKind::InvalidData => io(ErrorKind::InvalidData, "it is not UTF-8 text".into()),
            _ => os(e),
        })?;
    if xml.len() > MAX_URDF_BYTES {
        return Err(too_large());
    }
    Ok(xml)
}

/// Rejects, before any parsing, the inputs that the XML parsers beneath
/// `urdf-rs` and `roxmltree` would turn into unbounded work: text over [`MAX_URDF_BYTES`],
/// element nesting deeper than [`MAX_XML_DEPTH`] (their tree walks and drops
/// recurse, so 100k nested tags overflow the stack), and DTD entity
/// declarations (`<!ENTITY`, the "billion laughs" bomb and external entities).
///
/// One linear pass over the bytes. It over-approximates nothing that matters:
/// comments, CDATA sections, processing instructions, declarations and quoted
/// attribute values are skipped the way an XML tokenizer skips them, and
/// anything it miscounts in a malformed document is then rejected by the parser.
pub(crate) fn prescan(xml: &str, what: &str, error: impl Fn(String) -> RmpError) -> Result<()> {
    let parse_err = |msg: String| Err(error(msg));
    if xml.len() > MAX_URDF_BYTES {
        return parse_err(format!(
            "the {what} text is {} bytes, over the limit of {} MiB",
            xml.len(),
            MAX_URDF_BYTES >> 20
        ));
    }
    let b = xml.as_bytes();
    let find = |from: usize, pat: &[u8]| -> usize {
        b.get(from..)
            .and_then(|rest| rest.windows(pat.len()).position(|w| w == pat))
            .map_or(b.len(), |k| from + k + pat.len())
    };
    let line_of = |at: usize| 1 + b[..at].iter().filter(|&&c| c == b'\n').count();
    let mut depth = 0usize;
    let mut i = 0usize;
    while let Some(k) = b[i..].iter().position(|&c| c == b'<') {
        let s = i + k;
        let rest = &b[s..];
        if rest.starts_with(b"<!--") {
            i = find(s + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(s + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = find(s + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            // <!DOCTYPE ...>, with an optional [internal subset] that may hold '>'.
            let (mut j, mut brackets, mut quote) = (s + 2, 0usize, None);
            while j < b.len() {
                let c = b[j];
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None if c == b'"' || c == b'\'' => quote = Some(c),
                    None if c == b'[' => brackets += 1,
                    None if c == b']' => brackets = brackets.saturating_sub(1),
                    None if c == b'>' && brackets == 0 => break,
                    None => {}
                }
                j += 1;
            }
            let decl = &b[s..j.min(b.len())];
            if decl.windows(8).any(|w| w.eq_ignore_ascii_case(b"<!ENTITY")) {
                return parse_err(format!(
                    "line {}: DTD entity declarations (<!ENTITY ...>) are not supported: entity expansion is disabled",
                    line_of(s)
                ));
            }
            i = (j + 1).min(b.len());
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(s + 2, b">");
        } else {
            // A start tag: up to the first '>' outside a quoted attribute value.
            let (mut j, mut quote) = (s + 1, None);
            while j < b.len() {
                let c = b[j];
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None if c == b'"' || c == b'\'' => quote = Some(c),
                    None if c == b'>' => break,
                    None => {}
                }
                j += 1;
            }
            if j < b.len() && b[j - 1] != b'/' {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return parse_err(format!(
                        "line {}: XML elements nested more than {MAX_XML_DEPTH} deep",
                        line_of(s)
                    ));
                }
            }
            i = (j + 1).min(b.len());
        }
        if i >= b.len() {
            break;
        }
    }
    Ok(())
}

/// The name of the root element: the first start tag after the XML
/// declaration, comments, processing instructions and a DOCTYPE.
pub(crate) fn root_tag(xml: &str) -> Option<&str> {
    let mut rest = xml.trim_start_matches('\u{feff}');
    loop {
        rest = rest.trim_start();
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->")? + 3..];
        } else if let Some(r) = rest.strip_prefix("<?") {
            rest = &r[r.find("?>")? + 2..];
        } else if let Some(r) = rest.strip_prefix("<!") {
            rest = &r[r.find('>')? + 1..];
        } else {
            let r = rest.strip_prefix('<')?;
            let end = r
                .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
                .unwrap_or(r.len());
            return Some(&r[..end]).filter(|n| !n.is_empty());
        }
    }
}

//! The repository's text says what things do, not which tracker entry asked
//! for them: no tracked text file may contain the word for a tracker entry
//! followed by its number (with or without `#`, plural, or a hyphen).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository's root: this crate lives in `<root>/tests`.
fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// The files git tracks, or, without git, every file below `root` outside
/// build output, git's own data and virtual environments.
fn tracked_files(root: &Path) -> Vec<PathBuf> {
    let listed = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(["ls-files", "-z"])
        .output();
    if let Ok(out) = listed
        && out.status.success()
    {
        return out
            .stdout
            .split(|&b| b == 0)
            .filter(|name| !name.is_empty())
            .map(|name| root.join(String::from_utf8_lossy(name).as_ref()))
            .collect();
    }
    let mut files = Vec::new();
    let mut pending = vec![root.to_path_buf()];
    while let Some(dir) = pending.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = entry.file_name();
            if matches!(name.to_str(), Some("target" | ".git" | ".venv")) {
                continue;
            }
            match entry.file_type() {
                Ok(kind) if kind.is_dir() => pending.push(path),
                Ok(kind) if kind.is_file() => files.push(path),
                _ => {}
            }
        }
    }
    files
}

/// Whether `line` holds the tracker word (built at run time so that this file
/// does not match itself) followed by a number: optionally a plural `s`, one
/// space or hyphen, optionally `#`, then a digit. Case-insensitive.
fn names_an_issue_number(line: &str) -> bool {
    let word = ["iss", "ue"].concat();
    let lower = line.to_ascii_lowercase();
    let bytes = lower.as_bytes();
    lower.match_indices(&word).any(|(start, _)| {
        let mut i = start + word.len();
        if bytes.get(i) == Some(&b's') {
            i += 1;
        }
        if matches!(bytes.get(i), Some(b' ' | b'-')) {
            i += 1;
        }
        if bytes.get(i) == Some(&b'#') {
            i += 1;
        }
        bytes.get(i).is_some_and(u8::is_ascii_digit)
    })
}

#[test]
fn the_pattern_finds_issue_numbers_and_only_those() {
    let word = ["Iss", "ue"].concat();
    for hit in ["7", " 12", " #3", "s 10-15", "-2", "#4"] {
        assert!(names_an_issue_number(&format!("see {word}{hit}.")), "{word}{hit}");
    }
    for miss in [" tracking", "s", " a", "d 5 times", ""] {
        assert!(!names_an_issue_number(&format!("see {word}{miss}.")), "{word}{miss}");
    }
}

#[test]
fn no_tracked_text_file_names_an_issue_number() {
    let root = repo_root();
    let files = tracked_files(&root);
    assert!(
        files.len() > 50,
        "only {} files found below {}",
        files.len(),
        root.display()
    );
    let mut hits = Vec::new();
    for path in files {
        // Deleted but still indexed, or not text: nothing to read.
        let Ok(bytes) = std::fs::read(&path) else { continue };
        if bytes.contains(&0) {
            continue;
        }
        let Ok(text) = String::from_utf8(bytes) else { continue };
        for (number, line) in text.lines().enumerate() {
            if names_an_issue_number(line) {
                let shown = path.strip_prefix(&root).unwrap_or(&path).display().to_string();
                hits.push(format!("{shown}:{}: {}", number + 1, line.trim()));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "say what the thing does instead of naming a tracker entry:\n{}",
        hits.join("\n")
    );
}

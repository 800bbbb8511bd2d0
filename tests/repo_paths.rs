//! Every repository path that the documentation and the comments cite must exist.
//!
//! Scanned: `*.md` files, and the comment lines of `*.rs` and `*.proto` (`//`) and of `*.toml` and
//! `*.sh` (`#`), everywhere in the repository except `target`, `out` and hidden folders. A comment line
//! is a line whose first non-blank characters are the comment marker, or the part of a line after
//! ` // ` (Rust, proto) or ` # ` (TOML, shell).
//!
//! A token is cited as a path, and must exist, when it
//! 1. is a whole backticked span, or a word of plain text (a run of letters, digits and `_ . / -`, with
//!    trailing dots dropped) that ends in a file extension of [`EXTENSIONS`];
//! 2. consists only of letters, digits and `_ . / -`: no glob (`*`, `?`, `[`, `{`), no placeholder
//!    (`<name>`, `…`, `NAME`-style words are fine but `<`/`>` are not), no space, no `:` (so no URL);
//! 3. contains a `/`, does not start with one, and its first component is one of [`ROOTS`] (the
//!    repository's top-level folders, and `shared`, a folder outside it that must not be cited) or a
//!    folder of the crate the citing file belongs to (e.g. `proto`, `bench`).
//!
//! It exists when it names a file or folder relative to the repository root, to the citing file's
//! crate (the nearest folder above it with a `Cargo.toml`) or to the citing file's folder. Paths that a
//! run creates (`out/…`, `summary/…`, `NAME.partial`) start with no root and are not checked.
//! Separately, a backticked absolute path ending in one of [`EXTENSIONS`] is refused: the repository
//! must not cite files outside itself.

use std::fs;
use std::path::{Path, PathBuf};

/// Top-level folders of the repository whose paths are checked; `shared` is the project's shared
/// folder outside the repository, listed so that citing it fails.
const ROOTS: [&str; 12] =
    [".ci", "analyze", "data-schema", "docs", "examples", "scripts", "shared", "simulate", "src", "studies", "tests", "validation"];

/// File extensions that make a plain-text word a path.
const EXTENSIONS: [&str; 20] = [
    "md", "rs", "toml", "sh", "py", "proto", "json", "csv", "mcap", "gsd", "h5", "lammpstrj", "in", "svg",
    "parquet", "txt", "lock", "yml", "yaml", "rst",
];

/// Folders never scanned.
const SKIPPED: [&str; 2] = ["target", "out"];

/// The comment marker of the scanned source files, by extension (`None`: the whole file is text).
fn comment_marker(path: &Path) -> Option<Option<&'static str>> {
    match path.extension()?.to_str()? {
        "md" => Some(None),
        "rs" | "proto" => Some(Some("//")),
        "toml" | "sh" => Some(Some("#")),
        _ => None,
    }
}

fn files_to_scan(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = fs::read_dir(dir).expect("readable folder").map(|e| e.expect("entry").path()).collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if !name.starts_with('.') && !SKIPPED.contains(&name) {
                files_to_scan(&path, out);
            }
        } else if comment_marker(&path).is_some() {
            out.push(path);
        }
    }
}

/// The text of a line that is scanned: all of it in Markdown, the comment part in source files.
fn scanned_text(line: &str, marker: Option<&str>) -> Option<String> {
    let Some(marker) = marker else { return Some(line.to_string()) };
    let trimmed = line.trim_start();
    if let Some(rest) = trimmed.strip_prefix(marker) {
        return Some(rest.to_string());
    }
    line.split_once(&format!(" {marker} ")).map(|(_, rest)| rest.to_string())
}

fn is_path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '/' | '-')
}

fn has_extension(token: &str) -> bool {
    token.rsplit_once('/').map_or(token, |(_, last)| last).rsplit_once('.').is_some_and(|(stem, ext)| !stem.is_empty() && EXTENSIONS.contains(&ext))
}

/// The tokens of one line of text that rule 1 considers: backticked spans, and plain words with an
/// extension (`(token, backticked)`).
fn tokens(text: &str) -> Vec<(String, bool)> {
    let mut found = Vec::new();
    if !text.trim_start().starts_with("```") {
        let parts: Vec<&str> = text.split('`').collect();
        // Odd-numbered parts are inside backticks when the backticks pair up on the line.
        if parts.len() % 2 == 1 {
            found.extend(parts.iter().skip(1).step_by(2).map(|s| (s.to_string(), true)));
        }
    }
    for word in text.split(|c: char| !is_path_char(c)) {
        let word = word.trim_end_matches('.');
        if has_extension(word) {
            found.push((word.to_string(), false));
        }
    }
    found
}

/// Whether a token is a cited repository path (rules 2 and 3), given the citing file's crate folders.
fn is_repository_path(token: &str, crate_dirs: &[String]) -> bool {
    if token.is_empty() || !token.chars().all(is_path_char) || token.starts_with('/') || !token.contains('/') {
        return false;
    }
    let first = token.split('/').next().unwrap_or("");
    ROOTS.contains(&first) || crate_dirs.iter().any(|d| d == first)
}

/// Whether a backticked token is an absolute path to a file.
fn is_outside_file(token: &str) -> bool {
    token.starts_with('/') && token.chars().all(is_path_char) && has_extension(token)
}

/// The nearest folder at or above `dir` (inside `root`) with a `Cargo.toml`.
fn crate_of(dir: &Path, root: &Path) -> PathBuf {
    let mut d = dir;
    while d != root && !d.join("Cargo.toml").is_file() {
        d = d.parent().unwrap_or(root);
    }
    d.to_path_buf()
}

fn sub_folders(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .map(|it| {
            it.filter_map(|e| e.ok())
                .filter(|e| e.path().is_dir())
                .filter_map(|e| e.file_name().to_str().map(str::to_string))
                .filter(|n| !n.starts_with('.') && !SKIPPED.contains(&n.as_str()))
                .collect()
        })
        .unwrap_or_default()
}

/// Every cited path that does not exist, as `file:line: message`.
fn missing_paths(root: &Path) -> Vec<String> {
    let mut files = Vec::new();
    files_to_scan(root, &mut files);
    let mut problems = Vec::new();
    for file in &files {
        let Some(marker) = comment_marker(file) else { continue };
        let Ok(text) = fs::read_to_string(file) else { continue };
        let dir = file.parent().unwrap_or(root);
        let krate = crate_of(dir, root);
        let crate_dirs = if krate == root { Vec::new() } else { sub_folders(&krate) };
        let shown = file.strip_prefix(root).unwrap_or(file).display().to_string();
        for (n, line) in text.lines().enumerate() {
            let Some(scanned) = scanned_text(line, marker) else { continue };
            for (token, backticked) in tokens(&scanned) {
                if backticked && is_outside_file(&token) {
                    problems.push(format!("{shown}:{}: `{token}` is a file outside the repository", n + 1));
                } else if is_repository_path(&token, &crate_dirs) {
                    let relative = token.trim_end_matches('/');
                    if ![root, krate.as_path(), dir].iter().any(|base| base.join(relative).exists()) {
                        problems.push(format!("{shown}:{}: `{token}` does not exist", n + 1));
                    }
                }
            }
        }
    }
    problems.sort();
    problems.dedup();
    problems
}

#[test]
fn every_cited_repository_path_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let problems = missing_paths(root);
    assert!(problems.is_empty(), "{} cited paths do not exist:\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn the_rule_checks_paths_and_leaves_the_rest() {
    let crate_dirs = vec!["proto".to_string()];
    let cited = |text: &str| -> Vec<String> {
        let mut found: Vec<String> = tokens(text).into_iter().filter(|(t, _)| is_repository_path(t, &crate_dirs)).map(|(t, _)| t).collect();
        found.sort();
        found.dedup();
        found
    };
    assert_eq!(cited("see `docs/model.md` §4 and studies/quick.toml."), ["docs/model.md", "studies/quick.toml"]);
    assert_eq!(cited("`proto/a/b.proto` and `src/`"), ["proto/a/b.proto", "src/"]);
    // A path followed by a section sign is still cited, through its plain-text word.
    assert_eq!(cited("`docs/model.md §4`"), ["docs/model.md"]);
    // Run-time outputs, globs, placeholders, URLs and fractions are not repository paths.
    for text in ["`out/quick/figures`", "`out/*.mcap`", "`studies/<name>.toml`", "`NAME.partial`",
        "https://docs.rs/mcap/latest/mcap.md", "`L_N/2`", "`q/q_th`", "`analyze/src/*.rs`"] {
        assert!(cited(text).is_empty(), "{text}: {:?}", cited(text));
    }
    assert!(is_outside_file("/work/spec/summary-format.md"));
    assert!(!is_outside_file("/run_info"));
    assert_eq!(scanned_text("let x = 1; // see `src/lib.rs`", Some("//")).as_deref(), Some("see `src/lib.rs`"));
    assert_eq!(scanned_text("let p = \"src/nothing.rs\";", Some("//")), None);
}

//! House rules as a test (after rust-analyzer's `xtask/src/tidy.rs`): what
//! the code review would otherwise have to catch by eye, over every source
//! file of `crates/*/src` and `xtask/src`.
//!
//! * No literal topology count: the model's counts (`N_MUSCLES`,
//!   `N_NEURONS`, `DOF`, `N_STATE`, `N_BODIES`) are named where they are
//!   defined and used by name, so that a count changed cannot leave a
//!   stale copy behind.
//! * No `Result<_, String>` in a public trait: a trait's errors are typed.
//! * The facade (`crates/gastric-mill`) only re-exports.
//! * No test hides in a target built without its harness (`test = false`,
//!   `doctest = false`).
//! * No source file over 1 000 lines, except those listed in [`LONG`]
//!   (none today), which may not grow.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use std::path::{Path, PathBuf};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// Files allowed over 1 000 lines, with the most lines each may have (none
/// since the core redesign split the last five, issue 27). Lower a ceiling
/// when a file shrinks; remove the entry when it is split.
const LONG: [(&str, usize); 0] = [];

/// Every `.rs` file under the `src` folders of the crates and of xtask,
/// relative to the root.
fn sources() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let root = Path::new(ROOT);
    let mut dirs = vec![root.join("xtask/src")];
    for c in std::fs::read_dir(root.join("crates")).unwrap() {
        let src = c.unwrap().path().join("src");
        if src.is_dir() {
            dirs.push(src);
        }
    }
    let mut out = Vec::new();
    for d in dirs {
        walk(&d, &mut out);
    }
    out.sort();
    out.into_iter()
        .map(|p| p.strip_prefix(root).unwrap().to_path_buf())
        .collect()
}

fn text(rel: &Path) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(rel)).unwrap()
}

/// The code of a line: without its comment.
fn code(line: &str) -> &str {
    line.split("//").next().unwrap_or("")
}

#[test]
fn the_sources_are_found() {
    let files = sources();
    assert!(files.len() > 50, "{} files", files.len());
    assert!(files.iter().any(|f| f.ends_with("model/equations.rs")));
}

#[test]
fn no_literal_topology_counts() {
    // Arrays and fixed views sized by a literal count of the model: per
    // muscle or neuron (7), per coordinate (10), the state (45).
    let traps = ["; 7]", "::<7>", "; 10]", "::<10>", "; 45]", "::<45>"];
    let mut found = Vec::new();
    for f in sources() {
        for (i, line) in text(&f).lines().enumerate() {
            for t in traps {
                if code(line).contains(t) {
                    found.push(format!(
                        "{}:{}: `{t}` in `{}`",
                        f.display(),
                        i + 1,
                        line.trim()
                    ));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "use the named counts (N_MUSCLES, N_NEURONS, DOF, N_STATE):\n{}",
        found.join("\n")
    );
}

#[test]
fn no_string_errors_in_public_traits() {
    let mut found = Vec::new();
    for f in sources() {
        let t = text(&f);
        let mut depth_in: Option<(usize, i32)> = None;
        for (i, line) in t.lines().enumerate() {
            let c = code(line);
            if depth_in.is_none() && c.trim_start().starts_with("pub trait ") {
                depth_in = Some((i, 0));
            }
            if let Some((start, depth)) = depth_in.as_mut() {
                let compact: String = c.chars().filter(|ch| !ch.is_whitespace()).collect();
                if compact.contains(",String>") && compact.contains("Result<") {
                    found.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
                }
                *depth += c.matches('{').count() as i32 - c.matches('}').count() as i32;
                if *depth <= 0 && i > *start && c.contains('}') {
                    depth_in = None;
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "a public trait's errors are a type of their own:\n{}",
        found.join("\n")
    );
}

#[test]
fn no_source_file_over_1000_lines_but_the_listed_ones_which_do_not_grow() {
    let mut found = Vec::new();
    let files = sources();
    for f in &files {
        let n = text(f).lines().count();
        let name = f.to_string_lossy().replace('\\', "/");
        match LONG.iter().find(|(p, _)| *p == name) {
            Some((_, most)) if n > *most => found.push(format!(
                "{name}: {n} lines, more than its {most}: split it, do not grow it"
            )),
            Some(_) => {}
            None if n > 1000 => found.push(format!("{name}: {n} lines (at most 1 000)")),
            None => {}
        }
    }
    for (p, _) in LONG {
        assert!(
            files
                .iter()
                .any(|f| f.to_string_lossy().replace('\\', "/") == p),
            "{p} is listed in LONG but no longer exists: remove it from the list"
        );
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// The facade holds no code: `crates/gastric-mill/src` is one `lib.rs` of
/// `pub use` items (and comments), so that a new feature lands in the crate
/// whose job it is, not in the facade.
#[test]
fn the_facade_only_re_exports() {
    let dir = Path::new(ROOT).join("crates/gastric-mill/src");
    let files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, ["lib.rs"], "the facade's src holds only lib.rs");
    let lib = text(Path::new("crates/gastric-mill/src/lib.rs"));
    let mut in_use = false;
    let mut found = Vec::new();
    for (i, line) in lib.lines().enumerate() {
        let c = code(line).trim();
        if c.is_empty() || c.starts_with("//!") {
            continue;
        }
        if !in_use && !c.starts_with("pub use ") {
            found.push(format!("lib.rs:{}: {}", i + 1, line.trim()));
            continue;
        }
        // A `pub use` may span lines (a braced list); it ends at its `;`.
        in_use = !c.ends_with(';');
    }
    assert!(
        found.is_empty(),
        "the facade only re-exports; put code in its crate:\n{}",
        found.join("\n")
    );
}

/// A target built without its test harness (`test = false`, which saves CI
/// a compile of the crate) has no tests in its sources, and one without
/// doctests (`doctest = false`) no code block in its docs that rustdoc
/// would run: a test added there later would otherwise silently never run.
#[test]
fn no_tests_hide_in_targets_built_without_them() {
    let root = Path::new(ROOT);
    let mut found = Vec::new();
    let mut manifests = vec![root.join("xtask")];
    for c in std::fs::read_dir(root.join("crates")).unwrap() {
        manifests.push(c.unwrap().path());
    }
    for dir in manifests {
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let no_tests = manifest.lines().any(|l| l.trim() == "test = false");
        let no_doctests = manifest.lines().any(|l| l.trim() == "doctest = false");
        let rel = dir.strip_prefix(root).unwrap().join("src");
        for f in sources().into_iter().filter(|f| f.starts_with(&rel)) {
            let mut in_fence = false;
            for (i, line) in text(&f).lines().enumerate() {
                let l = line.trim();
                if no_tests && (l.starts_with("#[test]") || l.starts_with("#[cfg(test)]")) {
                    found.push(format!(
                        "{}:{}: a test, but `test = false`",
                        f.display(),
                        i + 1
                    ));
                }
                let doc = l.strip_prefix("///").or_else(|| l.strip_prefix("//!"));
                let Some(fence) = doc.and_then(|d| d.trim().strip_prefix("```")) else {
                    continue;
                };
                // An opening fence is a doctest unless its language is not Rust.
                if !in_fence && no_doctests && !["text", "ignore", "toml", "sh"].contains(&fence) {
                    found.push(format!(
                        "{}:{}: a doctest, but `doctest = false`",
                        f.display(),
                        i + 1
                    ));
                }
                in_fence = !in_fence;
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// One error enum per library crate: a crate whose functions can fail
/// defines one `thiserror` enum, and its public functions return that enum
/// (an upstream crate's error reaches the caller as a variant carrying it,
/// never as the return type). The facade, the bindings and the
/// workspace-hack are not library crates of their own.
#[test]
fn one_error_enum_per_library_crate() {
    let root = Path::new(ROOT);
    let mut found = Vec::new();
    for c in std::fs::read_dir(root.join("crates")).unwrap() {
        let dir = c.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        if ["gastric-mill", "gastric-mill-py", "workspace-hack"].contains(&name.as_str()) {
            continue;
        }
        let rel = dir.strip_prefix(root).unwrap().join("src");
        let files: Vec<_> = sources()
            .into_iter()
            .filter(|f| f.starts_with(&rel))
            .collect();
        let mut enums = Vec::new();
        // (file:line, error type) of each public fn returning a Result.
        let mut returns = Vec::new();
        for f in &files {
            let t = text(f);
            let lines: Vec<&str> = t.lines().collect();
            let mut public_sig = None;
            for (i, line) in lines.iter().enumerate() {
                let c = code(line).trim();
                if c.starts_with("#[derive(") && c.contains("thiserror::Error") {
                    if let Some(e) = lines[i + 1..]
                        .iter()
                        .find_map(|l| l.trim().strip_prefix("pub enum "))
                    {
                        enums.push(e.split(['<', ' ', '{']).next().unwrap().to_owned());
                    }
                }
                if c.contains("fn ") {
                    public_sig = Some(c.starts_with("pub fn ") || c.starts_with("pub const fn "));
                }
                // A closure parameter's `-> Result` is not the fn's return.
                let param = c.contains("impl Fn") || c.contains("dyn Fn");
                if public_sig == Some(true) && !param {
                    if let Some(e) = c.split("-> Result<").nth(1).and_then(error_of_result) {
                        returns.push((format!("{}:{}", f.display(), i + 1), e));
                    }
                }
                if c.ends_with('{') || c.ends_with(';') {
                    public_sig = None;
                }
            }
        }
        if returns.is_empty() && enums.is_empty() {
            continue;
        }
        if enums.len() != 1 {
            found.push(format!("{name}: {} error enums ({enums:?})", enums.len()));
            continue;
        }
        for (at, e) in returns {
            let own = &enums[0];
            let e = e.strip_prefix("crate::").unwrap_or(&e);
            // A generic pass-through (`P::Error`, the caller's own problem's).
            let generic = e.len() > 7 && e.ends_with("::Error") && e[..1] == e[..1].to_uppercase();
            if e != own && !e.starts_with(&format!("{own}<")) && !generic {
                found.push(format!("{at}: returns `{e}`, not the crate's `{own}`"));
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// The error type `E` of the text after `-> Result<` (`T, E> {`): after the
/// last comma outside `<>`; `None` for a one-argument alias (`Result<T>`).
fn error_of_result(after: &str) -> Option<String> {
    let mut depth = 1;
    let mut comma = None;
    for (i, ch) in after.char_indices() {
        match ch {
            '<' | '(' | '[' => depth += 1,
            '>' | ')' | ']' => {
                depth -= 1;
                if depth == 0 {
                    return comma.map(|c: usize| after[c + 1..i].trim().to_owned());
                }
            }
            ',' if depth == 1 => comma = Some(i),
            _ => {}
        }
    }
    None
}

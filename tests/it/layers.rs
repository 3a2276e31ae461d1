//! The shape of `src/` that docs/architecture.md promises: the layer order
//! holds (every `crate::…` path in a module names a module of a lower
//! layer), no function outside tests is longer than a screenful or two, and
//! no file holds more than one job's worth of code.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// The layers as the architecture page lists them, highest first.
fn documented_layers() -> Vec<String> {
    let page = fs::read_to_string("docs/architecture.md").expect("docs/architecture.md");
    let block = page
        .split("```layers\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a ```layers block in docs/architecture.md");
    block
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(String::from)
        .collect()
}

/// The modules `src/lib.rs` declares.
fn declared_modules() -> BTreeSet<String> {
    fs::read_to_string("src/lib.rs")
        .expect("src/lib.rs")
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';').to_string())
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("readable src/") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a file of `src/` belongs to (`None` for lib.rs and main.rs).
fn module_of(path: &Path) -> Option<String> {
    let relative = path.strip_prefix("src").ok()?;
    let first = relative.components().next()?.as_os_str().to_str()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    (!matches!(name, "lib" | "main")).then(|| name.to_string())
}

/// The modules named by `crate::NAME` in the code of `text`, with line
/// numbers; comments are not code.
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for (at, _) in code.match_indices("crate::") {
            let preceded_by_ident = code[..at]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_');
            if preceded_by_ident {
                continue;
            }
            let name: String = code[at + "crate::".len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                found.push((number + 1, name));
            }
        }
    }
    found
}

#[test]
fn the_documented_layers_are_the_declared_modules() {
    let layers = documented_layers();
    let listed: BTreeSet<String> = layers.iter().cloned().collect();
    assert_eq!(listed.len(), layers.len(), "a layer is listed twice");
    assert_eq!(
        listed,
        declared_modules(),
        "docs/architecture.md's layers and src/lib.rs's modules differ"
    );
}

#[test]
fn no_module_imports_from_its_own_level_or_above() {
    let layers = documented_layers();
    let rank = |name: &str| layers.iter().rev().position(|l| l == name);
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    files.sort();
    let mut violations = Vec::new();
    for file in &files {
        let Some(module) = module_of(file) else {
            continue;
        };
        let own = rank(&module).unwrap_or_else(|| panic!("{module} is not a documented layer"));
        let text = fs::read_to_string(file).expect("a readable source file");
        for (line, used) in crate_paths(&text) {
            if used == module {
                continue;
            }
            match rank(&used) {
                Some(level) if level < own => {}
                _ => violations.push(format!(
                    "{}:{line}: `{module}` uses `crate::{used}`, which is not below it",
                    file.display()
                )),
            }
        }
    }
    assert!(
        violations.is_empty(),
        "imports against the layer order of docs/architecture.md:\n{}",
        violations.join("\n")
    );
}

#[test]
fn the_path_scanner_finds_imports_and_skips_comments() {
    let text = "use crate::sim::Env;\n/// [`crate::cli`] in a doc comment\nlet x = crate::stats::mean(&v); // crate::report\nlet y = my_crate::report::f();\n";
    let found: Vec<(usize, String)> = crate_paths(text);
    assert_eq!(found, [(1, "sim".to_string()), (3, "stats".to_string())]);
}

/// The longest function outside tests, in lines (docs/architecture.md).
const MAX_FUNCTION_LINES: usize = 120;
/// The most lines of non-test code in one file of `src/`.
const MAX_FILE_LINES: usize = 900;

/// The lines of `text` before its test module (`#[cfg(test)]` followed by
/// `mod`); a file named `tests.rs` is all tests.
fn non_test_lines<'a>(path: &Path, text: &'a str) -> Vec<&'a str> {
    if path.file_name().is_some_and(|n| n == "tests.rs") {
        return Vec::new();
    }
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .windows(2)
        .position(|w| w[0].starts_with("#[cfg(test)]") && w[1].starts_with("mod "))
        .unwrap_or(lines.len());
    lines[..end].to_vec()
}

/// Every `fn` of `lines` with its length: from its signature to the
/// closing brace at its own indentation (rustfmt's layout).
fn function_lengths(lines: &[&str]) -> Vec<(usize, String, usize)> {
    let mut found = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let code = line.trim_start();
        let indent = &line[..line.len() - code.len()];
        let after_qualifiers = ["pub(crate) ", "pub(super) ", "pub ", "const ", "unsafe "]
            .iter()
            .fold(code, |rest, q| rest.strip_prefix(q).unwrap_or(rest));
        let Some(signature) = after_qualifiers.strip_prefix("fn ") else {
            continue;
        };
        let name: String = signature
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if code.ends_with(';') || code.ends_with('}') {
            continue;
        }
        let closing = format!("{indent}}}");
        if let Some(end) = lines[start..].iter().position(|l| *l == closing) {
            found.push((start + 1, name, end + 1));
        }
    }
    found
}

#[test]
fn no_function_or_file_outgrows_its_bound() {
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    files.sort();
    let mut problems = Vec::new();
    for file in &files {
        let text = fs::read_to_string(file).expect("a readable source file");
        let lines = non_test_lines(file, &text);
        if lines.len() > MAX_FILE_LINES {
            problems.push(format!(
                "{}: {} lines of non-test code (at most {MAX_FILE_LINES})",
                file.display(),
                lines.len()
            ));
        }
        for (line, name, length) in function_lengths(&lines) {
            if length > MAX_FUNCTION_LINES {
                problems.push(format!(
                    "{}:{line}: fn {name} is {length} lines (at most {MAX_FUNCTION_LINES})",
                    file.display()
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_function_scanner_measures_to_the_closing_brace_at_its_indentation() {
    let text = "pub fn a() {\n    if x {\n    }\n}\nfn b() -> u8 { 1 }\nimpl T {\n    pub(crate) fn c(\n        x: u8,\n    ) {\n    }\n    fn d();\n}\n";
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        function_lengths(&lines),
        [(1, "a".to_string(), 4), (7, "c".to_string(), 4)]
    );
}

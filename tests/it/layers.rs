//! The layer order of docs/architecture.md holds in the code: every
//! `crate::…` path in a module names a module of a lower layer.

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

//! Every command in a `sh` block of README.md and docs/*.md runs as
//! written: it parses, the repository files it names exist, and the quick
//! ones (`validate`, `simulate`) run and succeed. The README's main command
//! runs twice in a row, in a scratch copy of the repository's inputs.

use std::path::Path;
use std::process::Command;

use crate::common::repo;

/// A documented command: where it is written and its words after the
/// program (`bunkerlab` or `cargo run --release --`).
struct Documented {
    place: String,
    words: Vec<String>,
}

/// Values for the shell variables the documented scripts use.
const VARIABLES: [(&str, &str); 2] = [("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_CPUS_PER_TASK", "2")];

/// Splits a shell line into words: double quotes group, `$NAME` expands
/// from [`VARIABLES`] (an unknown one fails the test).
fn words(line: &str, place: &str) -> Vec<String> {
    let mut expanded = line.to_string();
    while let Some(start) = expanded.find('$') {
        let name: String = expanded[start + 1..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        let value = VARIABLES
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{place}: ${name} is not a known variable"))
            .1;
        expanded.replace_range(start..start + 1 + name.len(), value);
    }
    let mut words = Vec::new();
    let mut word = String::new();
    let mut quoted = false;
    for c in expanded.chars() {
        match c {
            '"' => quoted = !quoted,
            c if c.is_whitespace() && !quoted => {
                if !word.is_empty() {
                    words.push(std::mem::take(&mut word));
                }
            }
            c => word.push(c),
        }
    }
    if !word.is_empty() {
        words.push(word);
    }
    words
}

/// The commands of every `sh` block, continuation lines joined, comments
/// dropped and `&&` chains split.
fn documented() -> Vec<Documented> {
    let mut files = vec![repo("README.md")];
    let mut docs: Vec<_> = std::fs::read_dir(repo("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    let mut commands = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        let name = file.strip_prefix(repo("")).unwrap().display().to_string();
        let mut in_block = false;
        let mut pending = String::new();
        for (number, line) in text.lines().enumerate() {
            if line.starts_with("```") {
                in_block = line == "```sh";
                continue;
            }
            if !in_block || line.trim_start().starts_with('#') {
                continue;
            }
            pending.push_str(line.trim_end_matches('\\'));
            pending.push(' ');
            if line.ends_with('\\') {
                continue;
            }
            let place = format!("{name}:{}", number + 1);
            for part in std::mem::take(&mut pending).split("&&") {
                let words = words(part, &place);
                if !words.is_empty() {
                    commands.push(Documented {
                        place: place.clone(),
                        words,
                    });
                }
            }
        }
    }
    commands
}

/// The words after the program, or `None` for the test suite's own command.
fn bunkerlab_words(command: &Documented) -> Option<Vec<String>> {
    let w: Vec<&str> = command.words.iter().map(String::as_str).collect();
    match w.as_slice() {
        ["bunkerlab", rest @ ..] => Some(rest.iter().map(|s| s.to_string()).collect()),
        ["cargo", "run", "--release", "--", rest @ ..] => {
            Some(rest.iter().map(|s| s.to_string()).collect())
        }
        ["cargo", "test", "--release"] => None,
        _ => panic!(
            "{}: `{}` is neither bunkerlab nor cargo run/test",
            command.place,
            command.words.join(" ")
        ),
    }
}

#[test]
fn every_documented_command_parses_names_files_that_exist_and_the_quick_ones_run() {
    let commands = documented();
    assert!(
        commands.len() >= 12,
        "only {} commands found",
        commands.len()
    );
    let mut ran = 0;
    for command in &commands {
        let Some(args) = bunkerlab_words(command) else {
            continue;
        };
        let line = args.join(" ");
        if let Err(error) = bunkerlab::cli::parse_only(&args) {
            panic!("{}: `{line}` does not parse:\n{error}", command.place);
        }
        for arg in &args {
            let is_input = [".toml", ".json", ".safetensors"]
                .iter()
                .any(|ext| arg.ends_with(ext))
                && (arg.starts_with("scenarios/") || arg.starts_with("models/"));
            let written = args
                .iter()
                .zip(args.iter().skip(1))
                .any(|(flag, value)| flag == "--out" && value == arg);
            if is_input && !written {
                assert!(
                    repo(arg).is_file(),
                    "{}: `{line}` names {arg}, which does not exist",
                    command.place
                );
            }
        }
        if matches!(args[0].as_str(), "validate" | "simulate") {
            let out = Command::new(env!("CARGO_BIN_EXE_bunkerlab"))
                .args(&args)
                .current_dir(repo(""))
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}: `{line}` failed:\n{}",
                command.place,
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(
                !out.stdout.is_empty(),
                "{}: `{line}` printed nothing",
                command.place
            );
            ran += 1;
        }
    }
    assert!(ran >= 3, "only {ran} quick commands ran");
}

/// The README's first command, run twice in a scratch folder that sees the
/// repository's scenarios and models: the second run resumes the store of
/// the first and says so.
#[test]
fn the_readme_main_command_succeeds_twice_in_a_row() {
    let main = documented()
        .into_iter()
        .find(|c| c.place.starts_with("README.md"))
        .expect("the README has a command");
    let args = bunkerlab_words(&main).expect("the first command is the main job");
    assert_eq!(args[0], "sweep", "the README's first command is the sweep");
    let scratch = tempfile::tempdir().unwrap();
    for folder in ["scenarios", "models"] {
        std::os::unix::fs::symlink(repo(folder), scratch.path().join(folder)).unwrap();
    }
    let run = |dir: &Path| {
        Command::new(env!("CARGO_BIN_EXE_bunkerlab"))
            .args(&args)
            .current_dir(dir)
            .output()
            .unwrap()
    };
    let first = run(scratch.path());
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let report = scratch.path().join("reports/paper/report.md");
    let written = std::fs::read(&report).unwrap();
    let second = run(scratch.path());
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert!(second.status.success(), "{stderr}");
    assert!(stderr.contains("resuming it"), "{stderr}");
    assert_eq!(
        std::fs::read(&report).unwrap(),
        written,
        "a resumed finished sweep writes the same report"
    );
}

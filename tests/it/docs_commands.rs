//! Every command in a `sh` block of README.md and docs/*.md runs as
//! written: it parses, the repository files it names exist, and the quick
//! ones (`validate`, `simulate`) run and succeed; every `bunkerlab` command
//! of the Slurm scripts (`scripts/slurm/`) parses. The README's main
//! command runs twice in a row, in a scratch copy of the repository's
//! inputs.

use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::Command;

use crate::common::repo;

/// A documented command: where it is written and its words after any
/// leading `NAME=value` assignments.
struct Documented {
    place: String,
    words: Vec<String>,
}

/// Shell variables and the values a check gives them.
type Variables = Vec<(String, String)>;

/// The value a variable set by `NAME=$(command)` in a document stands
/// for: the scripts print a job id.
const COMMAND_OUTPUT: &str = "1234";

/// Splits a shell line into words: double quotes group, and `$NAME`,
/// `${NAME}` and `$@` expand from `variables` (an unknown one fails the
/// test).
fn words(line: &str, place: &str, variables: &Variables) -> Vec<String> {
    let mut expanded = String::new();
    let mut rest = line;
    while let Some(start) = rest.find('$') {
        expanded.push_str(&rest[..start]);
        let after = &rest[start + 1..];
        let (name, len) = if after.starts_with('@') {
            ("@", 1)
        } else if let Some(braced) = after.strip_prefix('{') {
            let end = braced
                .find('}')
                .unwrap_or_else(|| panic!("{place}: unclosed ${{"));
            (&braced[..end], end + 2)
        } else {
            let end = after
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(after.len());
            (&after[..end], end)
        };
        let value = variables
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("{place}: ${name} is not a known variable"));
        expanded.push_str(&value.1);
        rest = &after[len..];
    }
    expanded.push_str(rest);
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

/// `NAME`, when `word` assigns a variable (`NAME=value`).
fn assigned(word: &str) -> Option<&str> {
    let (name, _) = word.split_once('=')?;
    let valid = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    valid.then_some(name)
}

/// The commands of one shell line: `for NAME in A …; do BODY; done` is
/// BODY with NAME = A, `NAME=$(BODY)` is BODY and sets NAME for the lines
/// after it, `&&` chains split, and leading assignments are dropped.
fn line_commands(line: &str, place: &str, variables: &mut Variables) -> Vec<Documented> {
    let mut line = line.trim().to_string();
    let mut bound = variables.clone();
    if let Some(rest) = line.strip_prefix("for ") {
        let (name, rest) = rest.split_once(" in ").expect("for NAME in …");
        let (list, body) = rest.split_once("; do ").expect("for …; do BODY; done");
        let first = list.split_whitespace().next().expect("a list to loop over");
        bound.push((name.to_string(), first.to_string()));
        line = body
            .strip_suffix("; done")
            .expect("for …; do BODY; done")
            .to_string();
    } else if let Some((name, body)) = line.split_once("=$(") {
        if assigned(&format!("{name}=")).is_some() && body.ends_with(')') {
            variables.push((name.to_string(), COMMAND_OUTPUT.to_string()));
            line = body.trim_end_matches(')').to_string();
        }
    }
    line.split("&&")
        .map(|part| words(part, place, &bound))
        .map(|w| {
            w.into_iter()
                .skip_while(|w| assigned(w).is_some())
                .collect::<Vec<_>>()
        })
        .filter(|w| !w.is_empty())
        .map(|words| Documented {
            place: place.to_string(),
            words,
        })
        .collect()
}

/// The commands of every `sh` block, continuation lines joined and
/// comments dropped.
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
        let mut variables = Variables::new();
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
            commands.extend(line_commands(
                &std::mem::take(&mut pending),
                &place,
                &mut variables,
            ));
        }
    }
    commands
}

/// What a documented command runs.
enum Program {
    /// `bunkerlab` or `cargo run --release --`, with the words after it.
    Bunkerlab(Vec<String>),
    /// A script of the repository (`scripts/…`), with its arguments.
    Script(String, Vec<String>),
    /// `cargo test --release`, the test suite's own command.
    TestSuite,
}

fn program(command: &Documented) -> Program {
    let w: Vec<&str> = command.words.iter().map(String::as_str).collect();
    let owned = |rest: &[&str]| rest.iter().map(|s| s.to_string()).collect();
    match w.as_slice() {
        ["bunkerlab", rest @ ..] => Program::Bunkerlab(owned(rest)),
        ["cargo", "run", "--release", "--", rest @ ..] => Program::Bunkerlab(owned(rest)),
        ["cargo", "test", "--release"] => Program::TestSuite,
        [script, rest @ ..] if script.starts_with("scripts/") => {
            Program::Script(script.to_string(), owned(rest))
        }
        _ => panic!(
            "{}: `{}` is neither bunkerlab, a script of scripts/ nor cargo run/test",
            command.place,
            command.words.join(" ")
        ),
    }
}

/// The words after the program of a bunkerlab command, or `None`.
fn bunkerlab_words(command: &Documented) -> Option<Vec<String>> {
    match program(command) {
        Program::Bunkerlab(args) => Some(args),
        Program::Script(..) | Program::TestSuite => None,
    }
}

/// Every scenario, roster or model file among `args` (but an `--out`)
/// exists in the repository.
fn named_inputs_exist(args: &[String], place: &str) {
    let line = args.join(" ");
    for arg in args {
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
                "{place}: `{line}` names {arg}, which does not exist"
            );
        }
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
    let mut scripts = 0;
    for command in &commands {
        let args = match program(command) {
            Program::Bunkerlab(args) => args,
            Program::Script(script, args) => {
                let mode = std::fs::metadata(repo(&script))
                    .unwrap_or_else(|e| panic!("{}: {script}: {e}", command.place))
                    .permissions()
                    .mode();
                assert!(
                    mode & 0o111 != 0,
                    "{}: {script} is not executable",
                    command.place
                );
                named_inputs_exist(&args, &command.place);
                scripts += 1;
                continue;
            }
            Program::TestSuite => continue,
        };
        let line = args.join(" ");
        if let Err(error) = bunkerlab::cli::parse_only(&args) {
            panic!("{}: `{line}` does not parse:\n{error}", command.place);
        }
        named_inputs_exist(&args, &command.place);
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
    assert!(scripts >= 3, "only {scripts} script commands found");
}

/// Example values of the variables the Slurm scripts give their
/// `bunkerlab` commands.
const SCRIPT_VARIABLES: [(&str, &str); 15] = [
    ("bunkerlab", "bunkerlab"),
    ("scenario", "scenarios/paper.toml"),
    ("out", "reports/paper-full"),
    ("shards", "8"),
    ("task", "3"),
    ("jobs", "2"),
    ("models", "models"),
    ("work", "models-tasks"),
    ("layout", "7b1p"),
    ("agent", "ppo-cl"),
    ("missing", "3,4"),
    ("seeds", "15"),
    ("dir", "models/7b1p/ppo-cl"),
    ("data", "data"),
    ("model", "models/cm-7b1p.json"),
];

/// Every `"$bunkerlab" …` of every script in scripts/slurm/ (up to a
/// pipe or the end of a command substitution) parses with the scripts'
/// variables set to example values and `"$@"` (extra flags) empty; each
/// script that runs bunkerlab is found doing so.
#[test]
fn every_bunkerlab_command_of_the_slurm_scripts_parses() {
    let mut variables: Variables = SCRIPT_VARIABLES
        .iter()
        .map(|(n, v)| (n.to_string(), v.to_string()))
        .collect();
    variables.push(("@".to_string(), String::new()));
    let mut scripts: Vec<_> = std::fs::read_dir(repo("scripts/slurm"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    scripts.sort();
    let mut counts = Vec::new();
    for script in &scripts {
        let name = script.strip_prefix(repo("")).unwrap().display().to_string();
        let text = std::fs::read_to_string(script).unwrap();
        let mut found = 0;
        let mut pending = String::new();
        let mut first = 0;
        for (number, line) in text.lines().enumerate() {
            if pending.is_empty() {
                first = number + 1;
            }
            pending.push_str(line.trim_end_matches('\\'));
            pending.push(' ');
            if line.ends_with('\\') {
                continue;
            }
            let line = std::mem::take(&mut pending);
            let place = format!("{name}:{first}");
            for (at, call) in line.match_indices("\"$bunkerlab\" ") {
                let after = &line[at + call.len()..];
                let end = after.find(['|', ')']).unwrap_or(after.len());
                let args = words(&after[..end], &place, &variables);
                if let Err(error) = bunkerlab::cli::parse_only(&args) {
                    panic!("{place}: `{}` does not parse:\n{error}", args.join(" "));
                }
                named_inputs_exist(&args, &place);
                found += 1;
            }
        }
        counts.push((name, found));
    }
    let expected = [
        ("scripts/slurm/collision-task.sbatch", 2),
        ("scripts/slurm/collision.sh", 1),
        ("scripts/slurm/sweep-merge.sbatch", 2),
        ("scripts/slurm/sweep-shard.sbatch", 1),
        ("scripts/slurm/sweep.sh", 0),
        ("scripts/slurm/train-gather.sbatch", 2),
        ("scripts/slurm/train-task.sbatch", 1),
        ("scripts/slurm/train.sh", 1),
    ];
    let counts: Vec<(&str, usize)> = counts.iter().map(|(n, c)| (n.as_str(), *c)).collect();
    assert_eq!(counts, expected, "the bunkerlab commands of each script");
}

/// The README's first command, run twice in a scratch folder that sees the
/// repository's scenarios and models: the second run resumes the store of
/// the first and says so. It is the whole default study (minutes on two
/// cores), so `cargo test` leaves it out and `.ci/run` runs it after the
/// suite (README, "Two commands").
#[test]
#[ignore = "the whole default study: .ci/run runs it with --ignored"]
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

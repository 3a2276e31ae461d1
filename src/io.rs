//! File writing that never leaves a half-written file under the final name,
//! and file reading that never takes more memory than a limit.

use std::fs::{self, File};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{anyhow, Context};

/// Writes `bytes` to a temporary file beside `path`, syncs it and renames it
/// over `path`: readers see the old file or the whole new one, never a part.
/// Creates the parent folder if needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| anyhow!("{}: path has no file name", path.display()))?
        .to_string_lossy();
    let directory = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    fs::create_dir_all(&directory).with_context(|| format!("creating {}", directory.display()))?;
    // The process id and a per-process count keep concurrent savers
    // (parallel runs, or threads of one) off each other's file.
    static SAVES: AtomicU64 = AtomicU64::new(0);
    let temporary = directory.join(format!(
        ".{file_name}.tmp-{}-{}",
        std::process::id(),
        SAVES.fetch_add(1, Ordering::Relaxed)
    ));
    let written = (|| -> std::io::Result<()> {
        let mut file = File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        fs::rename(&temporary, path)
    })();
    if let Err(error) = written {
        // Best effort: the original error is the one worth reporting.
        let _ = fs::remove_file(&temporary);
        return Err(error).with_context(|| format!("writing {}", path.display()));
    }
    Ok(())
}

/// Fails now if `path` cannot be written later (its folder cannot be made,
/// or a file cannot be created in it), so that a long run does not find
/// out only at its end. Leaves `path` itself alone.
pub fn check_writable(path: &Path) -> anyhow::Result<()> {
    let directory = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    anyhow::ensure!(
        !path.is_dir(),
        "{}: is a folder, not a file",
        path.display()
    );
    fs::create_dir_all(&directory)
        .with_context(|| format!("{}: cannot create its folder", path.display()))?;
    let probe = directory.join(format!(".write-probe-{}", std::process::id()));
    File::create(&probe)
        .with_context(|| format!("{}: its folder is not writable", path.display()))?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

/// The path a file or folder has once `.`, `..` and links are resolved,
/// also for one that does not exist yet (its nearest existing ancestor is
/// resolved and the rest appended), so two spellings of one place compare
/// equal: `st`, `./st/`, `st/../st` and a link to `st`.
pub fn resolved(path: &Path) -> std::path::PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut missing = Vec::new();
    let mut existing = absolute.as_path();
    loop {
        if let Ok(real) = existing.canonicalize() {
            return missing.iter().rev().fold(real, |p, part| p.join(part));
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                missing.push(name.to_os_string());
                existing = parent;
            }
            _ => return absolute,
        }
    }
}

/// Whether `a` and `b` are one place: one path once resolved
/// ([`resolved`]), or one existing file under two names (a hard link, a
/// second mount), which no spelling shows.
pub fn same_place(a: &Path, b: &Path) -> bool {
    if resolved(a) == resolved(b) {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(a), Ok(b)) = (fs::metadata(a), fs::metadata(b)) {
            return a.dev() == b.dev() && a.ino() == b.ino();
        }
    }
    false
}

/// Refuses a file where `flag` names a folder (`what` it holds): reading
/// or writing inside it would fail later with an error about a path below.
pub fn refuse_file_as_folder(flag: &str, path: &Path, what: &str) -> anyhow::Result<()> {
    anyhow::ensure!(
        !path.is_file(),
        "{flag} {} is a file: it names a folder ({what})",
        path.display()
    );
    Ok(())
}

/// Refuses an output that is one of the inputs, however either is spelled,
/// with or without `--force`: a command never writes over what it reads.
/// Each is a flag (or argument name) and its path.
pub fn refuse_output_among_inputs(
    output: (&str, &Path),
    inputs: &[(&str, &Path)],
) -> anyhow::Result<()> {
    for (flag, input) in inputs {
        anyhow::ensure!(
            !same_place(output.1, input),
            "{} {} is the same place as {flag} {}: a command never writes over its inputs; choose another {}",
            output.0,
            output.1.display(),
            input.display(),
            output.0
        );
    }
    Ok(())
}

/// The bytes of `path`, refused when the file holds more than `max`: a
/// model file of gigabytes is a wrong file, not a model.
pub fn read_bounded(path: &Path, max: u64) -> anyhow::Result<Vec<u8>> {
    use std::io::Read;
    let file = File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(
        bytes.len() as u64 <= max,
        "{}: larger than {} MiB, the most a model file may be",
        path.display(),
        max >> 20
    );
    Ok(bytes)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_bounded_text(path: &Path, max: u64) -> anyhow::Result<String> {
    String::from_utf8(read_bounded(path, max)?)
        .with_context(|| format!("{}: not UTF-8 text", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_of_one_place_resolves_alike_and_is_refused_as_output() {
        let dir = tempfile::tempdir().unwrap();
        let study = dir.path().join("st");
        fs::create_dir(&study).unwrap();
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&study, &link).unwrap();
        let spellings = [
            study.clone(),
            study.join("."),
            study.join("../st"),
            link.clone(),
        ];
        for spelling in &spellings {
            assert_eq!(
                resolved(spelling),
                resolved(&study),
                "{}",
                spelling.display()
            );
        }
        // A place that does not exist yet resolves through its parent.
        assert_eq!(
            resolved(&link.join("new/roster.toml")),
            resolved(&study).join("new/roster.toml")
        );
        let error = refuse_output_among_inputs(("--out", &link), &[("--fill", &study)])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("--out")
                && error.contains("--fill")
                && error.contains("never writes over"),
            "{error}"
        );
        assert!(refuse_output_among_inputs(
            ("--out", &dir.path().join("other")),
            &[("--fill", &study)]
        )
        .is_ok());
        let (file, hard_link) = (study.join("a.csv"), dir.path().join("b.csv"));
        fs::write(&file, "x").unwrap();
        fs::hard_link(&file, &hard_link).unwrap();
        assert!(same_place(&file, &hard_link) && !same_place(&file, &study));
        assert!(refuse_output_among_inputs(("--out", &hard_link), &[("--fill", &file)]).is_err());
    }
}

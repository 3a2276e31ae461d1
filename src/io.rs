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

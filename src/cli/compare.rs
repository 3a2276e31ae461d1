//! `bunkerlab compare`: the report of two or more studies side by side.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::io;
use crate::report::{write_comparison, Matching, Study};
use crate::sweep::{store_path, Store};

#[derive(clap::Args)]
pub struct Args {
    /// Sweep output folders (each holding results.sqlite): the first is the
    /// baseline. Different scenarios are allowed; a store swept with
    /// several variants gives one column per variant.
    #[arg(required = true, num_args = 1..)]
    studies: Vec<PathBuf>,
    /// Folder of the comparison report (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// How layouts are matched: `per-press` (7b1p with 14b2p: how far one
    /// press goes) or `containers` (12b1p with 12b2p: what a second press
    /// buys the same plant)
    #[arg(long = "match", value_enum, default_value = "per-press")]
    matching: Matching,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    refuse_a_study_twice(&args.studies)?;
    let inputs: Vec<(&str, &Path)> = args
        .studies
        .iter()
        .map(|s| ("study", s.as_path()))
        .collect();
    io::refuse_output_among_inputs(("--out", &args.out), &inputs)?;
    io::refuse_file_as_folder("--out", &args.out, "the comparison's report")?;
    let labels = labels(&args.studies);
    let studies = args
        .studies
        .iter()
        .zip(labels)
        .map(|(dir, label)| {
            let store = Store::open(&store_path(dir))?;
            Ok(Study {
                label,
                results: store.contents()?,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    // Every refusal comes before the first file, which makes the folder:
    // a refused comparison leaves nothing.
    let summary = write_comparison(&studies, &args.out, args.matching)
        .with_context(|| format!("{}: no comparison written", args.out.display()))?;
    println!(
        "Compared {} against {}:",
        summary.columns[1..].join(", "),
        summary.columns[0]
    );
    for (column, count) in summary.columns[1..].iter().zip(&summary.compared) {
        println!("  {column}: {count} (size, agent) pairs");
    }
    println!(
        "  {} paired (same layout and facility seeds), {} unpaired",
        summary.paired, summary.unpaired
    );
    println!("Wrote {} files:", summary.files.len());
    for file in &summary.files {
        println!("  {}", file.display());
    }
    Ok(())
}

/// One store named twice (`st`, `./st/`, `st/../st`, a link to it, a
/// hard link to its file) would be compared with itself, every difference
/// 0: refused by its store's place, whatever the spelling.
fn refuse_a_study_twice(dirs: &[PathBuf]) -> anyhow::Result<()> {
    let stores: Vec<PathBuf> = dirs.iter().map(|d| store_path(d)).collect();
    for (i, dir) in dirs.iter().enumerate() {
        if let Some(earlier) = stores[..i]
            .iter()
            .position(|s| io::same_place(s, &stores[i]))
        {
            let first = &dirs[earlier];
            anyhow::bail!(
                "{} and {} are the same study: compare needs two different stores",
                first.display(),
                dir.display()
            );
        }
    }
    Ok(())
}

/// Each study by its folder's name, or by the path as given when two
/// folders share a name.
fn labels(dirs: &[PathBuf]) -> Vec<String> {
    let name = |dir: &Path| {
        dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    };
    let names: Vec<String> = dirs.iter().map(|d| name(d)).collect();
    let distinct = names
        .iter()
        .enumerate()
        .all(|(i, n)| !names[..i].contains(n));
    if distinct {
        names
    } else {
        dirs.iter().map(|d| d.display().to_string()).collect()
    }
}

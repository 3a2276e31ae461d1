//! Report output: the sweep's statistics ([`analysis`]) and
//! [`write_report`], which writes every report file of a sweep; charts and
//! the paginated PDF are drawn by [`crate::render`].
//!
//! Each output format has its own module: `markdown` (`report.md`), `csv`
//! (`cells.csv`, `summary.csv`, `costs.csv`), `json` (`summary.json`),
//! `charts` (the SVGs), `html` (`report.html`) and `pdf_report`
//! (`report.pdf`). The Markdown, HTML and PDF render the same `content`.
//! [`write_comparison`] writes `bunkerlab compare`'s report from several
//! stores with the same exporters; both list their files as [`Export`]s for
//! one writer, [`write_exports`]. How a decision is worded is in `wording`.

pub mod analysis;
mod beside;
mod charts;
mod comparison;
mod content;
mod costs;
mod csv;
mod format;
mod headroom;
mod html;
mod json;
mod markdown;
mod order;
mod override_effect;
mod pdf_report;
mod press_time;
mod sizing;
mod tables;
mod theta_by_hour;
mod theta_range;
mod verdict;
mod wording;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::agent_kind::SweepAgent;
use crate::decision::SizingVerdict;
use crate::io::write_atomic;
use crate::sweep::plan::Completeness;
use crate::sweep::{Answer, GroupKey, GroupStatus};
use analysis::Analysis;
use charts::Chart;
use content::Element;

pub use crate::sweep::SweepResults;
pub use beside::{Beside, BesideRow, BesideStudy, Ratio, RatioBound, SizeAnswer};
pub use comparison::{write_comparison, ComparisonSummary, Matching, Study};
pub use costs::CostRow;
pub use headroom::{Headroom, HeadroomPoint};
pub use press_time::PressTime;
pub use sizing::AgentSizing;
pub use theta_by_hour::theta_hour_files;
pub use wording::VerdictWording;

/// What a command prints once the report is written.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// How much of its grid the store held.
    pub completeness: Completeness,
    /// Per variant (main first), agent and answer.
    pub sizing: Vec<SizingAnswer>,
    /// Every file written, in writing order.
    pub files: Vec<PathBuf>,
}

/// The sizing recommendation of one agent in one variant, for one answer.
#[derive(Debug, Clone, PartialEq)]
pub struct SizingAnswer {
    pub variant: String,
    pub agent: SweepAgent,
    pub answer: Answer,
    pub verdict: SizingVerdict,
}

impl fmt::Display for ReportSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "Store {}", self.completeness.text())?;
        writeln!(
            f,
            "Sizing recommendation (containers; binding target; next N):"
        )?;
        for answer in &self.sizing {
            writeln!(
                f,
                "  {} / {} / {}: {}; {}; {}",
                answer.variant,
                answer.agent,
                answer.answer.label(),
                answer.verdict.largest_text(),
                answer.verdict.margin_text(),
                answer.verdict.stop_text()
            )?;
        }
        writeln!(f, "Wrote {} files:", self.files.len())?;
        for file in &self.files {
            writeln!(f, "  {}", file.display())?;
        }
        Ok(())
    }
}

/// What a report does with a store that holds part of its grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IncompleteStore {
    /// Writes nothing and says what is missing: the default, since a
    /// report from part of a grid reads like a whole one.
    #[default]
    Refuse,
    /// Writes the report with an "incomplete" warning on its first page and
    /// every unfinished sizing marked as such (`report --incomplete`).
    Mark,
}

/// How a report is written; the default refuses an incomplete store,
/// draws the sample traces over the whole shift and shows no other study.
#[derive(Clone, Copy, Default)]
pub struct ReportOptions<'a> {
    pub incomplete: IncompleteStore,
    /// The decision steps the sample traces show, first and last (as the
    /// chart's x axis numbers them, from 1); `None` for the whole shift.
    pub trace_steps: Option<(usize, usize)>,
    /// A study whose sizing answers the summary shows beside this one's.
    pub beside: Option<&'a BesideStudy>,
    /// The groups' statuses, when the sweep that just ran knows them
    /// (else the report works them out from the store, replaying races).
    pub statuses: Option<&'a BTreeMap<GroupKey, GroupStatus>>,
}

/// The decision steps FROM-TO the traces show, within a shift of `steps`:
/// `sweep` checks them before it runs anything, the report again.
pub fn check_trace_steps((first, last): (usize, usize), steps: usize) -> anyhow::Result<()> {
    anyhow::ensure!(
        1 <= first && first <= last && last <= steps,
        "trace steps {first}-{last}: must lie within 1-{steps} (the scenario's episode.steps), first ≤ last"
    );
    Ok(())
}

/// Writes every report file into `dir` (created if needed): `report.md`,
/// `report.html`, `cells.csv`, `summary.csv`, `summary.json`, `costs.csv`
/// (with `[costs]`), the SVG charts and `report.pdf`. The same input gives
/// byte-identical files. An incomplete store is refused or marked, by
/// `incomplete`.
///
/// Charts of the main (first) variant are named `utilisation.svg`, `sizing.svg`,
/// `trace-<agent>.svg`, …; those of another variant carry its name, as in
/// `idle-mu-x1.2.svg`.
pub fn write_report(
    results: &SweepResults,
    dir: &Path,
    options: &ReportOptions,
) -> anyhow::Result<ReportSummary> {
    let scenario = &results.scenario;
    let steps = scenario.file.episode.steps;
    if let Some(trace_steps) = options.trace_steps {
        check_trace_steps(trace_steps, steps)?;
    }
    let trace_steps = options.trace_steps.unwrap_or((1, steps));
    let analysis = Analysis::of(results, options.statuses);
    anyhow::ensure!(
        analysis.completeness.is_complete() || options.incomplete == IncompleteStore::Mark,
        "the store holds part of its grid ({}); a report from it would answer from that part. \
Finish the sweep (rerun the same `bunkerlab sweep` command: it resumes), or merge the missing shards \
(a merged store whose range grows is finished by resuming it with `bunkerlab sweep SCENARIO --out DIR`); \
or add --incomplete to write a report marked incomplete",
        analysis.completeness.text()
    );
    let variant_charts = analysis
        .variants
        .iter()
        .enumerate()
        .map(|(index, variant)| {
            let suffix = if index == 0 {
                String::new()
            } else {
                format!("-{}", charts::file_safe(&variant.name))
            };
            charts::variant_charts(variant, &suffix, scenario, &results.traces, trace_steps)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let beside = options
        .beside
        .map(|other| beside::compare(scenario, &analysis, other))
        .transpose()?;
    let document = content::document(scenario, &analysis, &variant_charts, beside.as_ref());

    let data = [
        Export::new("cells.csv", |_| Ok(csv::cells(&analysis).into_bytes())),
        Export::new("summary.csv", |_| Ok(csv::summary(&analysis).into_bytes())),
        Export::new("summary.json", |_| {
            Ok(json::summary(scenario, &analysis, beside.as_ref())?.into_bytes())
        }),
    ];
    let costs = scenario
        .file
        .costs
        .as_ref()
        .map(|_| Export::new("costs.csv", |_| Ok(csv::costs(&analysis).into_bytes())));
    let searched = analysis.variants.iter().any(|v| !v.headroom.is_empty());
    let headroom = searched.then(|| {
        Export::new(
            "headroom.csv",
            |_| Ok(csv::headroom(&analysis).into_bytes()),
        )
    });
    let studies = analysis.theta_by_hour();
    let theta_by_hour = (!studies.is_empty()).then(|| {
        Export::new("theta-by-hour.csv", |_| {
            Ok(theta_by_hour::differences_csv(studies.iter().copied()).into_bytes())
        })
    });
    let charts = variant_charts
        .iter()
        .flat_map(charts::VariantCharts::all)
        .map(Export::chart);
    let files = write_exports(
        dir,
        &document,
        exports(
            "report",
            data.into_iter()
                .chain(costs)
                .chain(headroom)
                .chain(theta_by_hour)
                .chain(charts),
        ),
    )?;

    let sizing = analysis
        .variants
        .iter()
        .flat_map(|variant| {
            variant.sizing.iter().map(|s| SizingAnswer {
                variant: variant.name.clone(),
                agent: s.agent,
                answer: s.answer,
                verdict: s.verdict.clone(),
            })
        })
        .collect();
    Ok(ReportSummary {
        completeness: analysis.completeness,
        sizing,
        files,
    })
}

/// How a report file's bytes are rendered from the report's document (the
/// elements its Markdown, HTML and PDF show).
type Render<'a> = Box<dyn Fn(&[Element]) -> anyhow::Result<Vec<u8>> + 'a>;

/// One file of a report: its name and how it is rendered.
pub(crate) struct Export<'a> {
    name: String,
    render: Render<'a>,
}

impl<'a> Export<'a> {
    pub(crate) fn new(
        name: impl Into<String>,
        render: impl Fn(&[Element]) -> anyhow::Result<Vec<u8>> + 'a,
    ) -> Export<'a> {
        Export {
            name: name.into(),
            render: Box::new(render),
        }
    }

    /// A chart's SVG under its file name.
    pub(crate) fn chart(chart: &'a Chart) -> Export<'a> {
        Export::new(chart.file_name.as_str(), |_| {
            Ok(chart.svg.as_bytes().to_vec())
        })
    }
}

/// A report's files in writing order: `<stem>.md` and `<stem>.html`, the
/// files `between` (data and charts), then `<stem>.pdf`, the slowest to
/// render.
pub(crate) fn exports<'a>(
    stem: &str,
    between: impl IntoIterator<Item = Export<'a>>,
) -> Vec<Export<'a>> {
    let mut files = vec![
        Export::new(format!("{stem}.md"), |d| {
            Ok(markdown::render(d).into_bytes())
        }),
        Export::new(format!("{stem}.html"), |d| Ok(html::render(d).into_bytes())),
    ];
    files.extend(between);
    files.push(Export::new(format!("{stem}.pdf"), pdf_report::render));
    files
}

/// Renders each export from `document` and writes it into `dir` (each file
/// atomically, in list order); the paths written, in that order.
pub(crate) fn write_exports(
    dir: &Path,
    document: &[Element],
    exports: Vec<Export>,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for export in exports {
        let path = dir.join(&export.name);
        write_atomic(&path, &(export.render)(document)?)?;
        files.push(path);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_report_writes_its_document_first_its_files_between_and_the_pdf_last() {
        let dir = tempfile::tempdir().unwrap();
        let document = [Element::Heading(1, "Title".into())];
        let between = [Export::new("data.csv", |_| Ok(b"a,b\n".to_vec()))];
        let files = write_exports(dir.path(), &document, exports("study", between)).unwrap();
        let names: Vec<String> = files
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["study.md", "study.html", "data.csv", "study.pdf"]);
        let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
        assert_eq!(read("study.md"), markdown::render(&document).into_bytes());
        assert_eq!(read("data.csv"), b"a,b\n");
        assert!(read("study.pdf").starts_with(b"%PDF"));
    }
}

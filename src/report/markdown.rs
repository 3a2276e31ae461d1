//! `report.md`: the report as GitHub-flavoured Markdown, charts linked as
//! images beside it.

use crate::render::markdown::{self, Rule};
use crate::report::content::Element;

/// Renders the report elements as one Markdown document.
pub(crate) fn render(elements: &[Element]) -> String {
    let blocks: Vec<String> = elements
        .iter()
        .map(|element| match element {
            Element::Heading(level, text) => {
                format!("{} {text}", "#".repeat(usize::from(*level)))
            }
            Element::Paragraph(text) | Element::Note(text) => text.clone(),
            Element::Bullets(items) => items
                .iter()
                .map(|item| format!("- {item}"))
                .collect::<Vec<_>>()
                .join("\n"),
            Element::Table(table) => markdown::table(&table.header, &table.rows, Rule::Plain),
            Element::Chart(chart) => format!("![{}]({})", chart.title, chart.file_name),
        })
        .collect();
    let mut text = blocks.join("\n\n");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tables::Table;

    #[test]
    fn table_cells_escape_pipes_and_join_lines() {
        let table = Table {
            header: vec!["a".into(), "b".into()],
            rows: vec![vec!["x|y".into(), "1\n[0, 2]".into()]],
        };
        assert_eq!(
            render(&[Element::Heading(2, "T".into()), Element::Table(table)]),
            "## T\n\n| a | b |\n| --- | --- |\n| x\\|y | 1 [0, 2] |\n"
        );
    }
}

//! `report.pdf`: the report elements laid out by [`crate::render::pdf`].

use crate::render::pdf::{render_pdf, Block};
use crate::report::content::Element;

/// Converts the elements to PDF blocks. Every part after the first (the
/// sizing answer, which belongs on the first page) starts on a new page,
/// and a section's note follows its tables (or, without one, its charts).
pub(crate) fn blocks(elements: &[Element]) -> Vec<Block> {
    let mut blocks = Vec::new();
    let mut pending_note: Option<Block> = None;
    let mut after_table = false;
    let mut parts = 0;
    for element in elements {
        let is_table = matches!(element, Element::Table(_));
        if matches!(element, Element::Heading(..)) || (after_table && !is_table) {
            blocks.extend(pending_note.take());
        }
        after_table = is_table;
        match element {
            Element::Heading(1, text) => blocks.push(Block::Title(text.clone())),
            Element::Heading(level, text) => {
                if *level == 2 {
                    parts += 1;
                    if parts > 1 {
                        blocks.push(Block::PageBreak);
                    }
                }
                blocks.push(Block::Heading(text.clone()));
            }
            Element::Paragraph(text) => blocks.push(Block::Paragraph(text.clone())),
            Element::Note(text) => pending_note = Some(Block::Paragraph(text.clone())),
            Element::Bullets(items) => blocks.push(Block::Paragraph(
                items
                    .iter()
                    .map(|item| format!("• {item}"))
                    .collect::<Vec<_>>()
                    .join("\n"),
            )),
            Element::Table(table) => blocks.push(Block::Table {
                header: table.header.clone(),
                rows: table.rows.clone(),
            }),
            Element::Chart(chart) => blocks.push(Block::Svg(chart.svg.clone())),
        }
    }
    blocks.extend(pending_note);
    blocks
}

/// The PDF file's bytes.
pub(crate) fn render(elements: &[Element]) -> anyhow::Result<Vec<u8>> {
    render_pdf(&blocks(elements))
}

//! A grid of verdicts: one row per item, one column per category, each
//! cell coloured and labelled by its mark, with a detail line under the
//! label and as the cell's tooltip (an SVG `<title>`, shown on hover where
//! the SVG is inline, as in the HTML report). Written as plain SVG: the
//! same input gives the same bytes. One weight only, as in every chart: a
//! chart that mixes faces converts to a PDF whose bytes vary from run to run.

use std::fmt::Write;

use super::{AVG_CHAR_EM, FONT, TEXT_COLOR, TITLE_PX};
use crate::render::xml_escape;

/// What a cell says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    Good,
    Unsure,
    Bad,
    /// Not studied.
    Absent,
}

impl Mark {
    /// Fill colours from Paul Tol's "light" scheme, told apart with the
    /// common colour-vision deficiencies; each cell also says its mark in
    /// words.
    fn fill(self) -> &'static str {
        match self {
            Mark::Good => "#44BB99",
            Mark::Unsure => "#EEDD88",
            Mark::Bad => "#EE8866",
            Mark::Absent => "#EEEEEE",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct GridCell {
    pub mark: Mark,
    /// The mark in words, e.g. `pass`.
    pub label: String,
    /// Small print under the label, e.g. the binding target.
    pub detail: String,
    /// Drawn with a heavy border (the recommendation).
    pub outlined: bool,
    /// `data-*` attributes of the cell, for programs and tests.
    pub data: Vec<(&'static str, String)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct GridRow {
    pub name: String,
    pub cells: Vec<GridCell>,
}

const CELL_WIDTH: usize = 96;
const CELL_HEIGHT: usize = 44;
const TITLE_HEIGHT: usize = 40;
const HEADER_HEIGHT: usize = 46;
const LEGEND_HEIGHT: usize = 34;
const PAD: usize = 12;
const LABEL_PX: f64 = 13.0;
const DETAIL_PX: f64 = 10.0;
const LEGEND_PX: f64 = 11.0;
const OUTLINE_WORDS: &str = "recommended";

/// The width a legend entry takes: its swatch, its words and a gap.
fn legend_advance(words: &str) -> usize {
    28 + (words.chars().count() as f64 * LEGEND_PX * AVG_CHAR_EM) as usize
}

/// `text` cut to what fits `width` pixels at `px`, with an ellipsis.
fn fitted(text: &str, width: usize, px: f64) -> String {
    let fits = (width as f64 / (px * AVG_CHAR_EM)).floor() as usize;
    if text.chars().count() <= fits {
        return text.to_string();
    }
    let kept: String = text.chars().take(fits.saturating_sub(1)).collect();
    format!("{kept}…")
}

/// An SVG text element.
fn text(x: usize, y: usize, px: f64, anchor: &str, body: &str) -> String {
    format!(
        "<text x=\"{x}\" y=\"{y}\" font-family=\"{FONT}\" font-size=\"{px}\" text-anchor=\"{anchor}\" fill=\"rgb({},{},{})\">{}</text>\n",
        TEXT_COLOR.0,
        TEXT_COLOR.1,
        TEXT_COLOR.2,
        xml_escape(body)
    )
}

/// A dark rectangle outline at (`x`, `y`).
fn outline(x: usize, y: usize, width: usize, height: usize, stroke: usize) -> String {
    format!(
        "<rect x=\"{x}\" y=\"{y}\" width=\"{width}\" height=\"{height}\" fill=\"none\" stroke=\"rgb({},{},{})\" stroke-width=\"{stroke}\"/>\n",
        TEXT_COLOR.0, TEXT_COLOR.1, TEXT_COLOR.2
    )
}

/// One cell of `row` at (`x`, `y`): its fill, mark, small print and tooltip.
fn cell_svg(row: &str, cell: &GridCell, x: usize, y: usize) -> String {
    let data: String = cell
        .data
        .iter()
        .map(|(key, value)| format!(" data-{key}=\"{}\"", xml_escape(value)))
        .collect();
    let detail = if cell.detail.is_empty() {
        String::new()
    } else {
        format!(" ({})", xml_escape(&cell.detail))
    };
    let mut svg = format!(
        "<g class=\"cell\"{data}><title>{}: {}{detail}</title>\n<rect x=\"{x}\" y=\"{y}\" width=\"{CELL_WIDTH}\" height=\"{CELL_HEIGHT}\" fill=\"{}\" stroke=\"#FFFFFF\" stroke-width=\"2\"/>\n",
        xml_escape(row),
        xml_escape(&cell.label),
        cell.mark.fill()
    );
    let middle = x + CELL_WIDTH / 2;
    svg.push_str(&text(middle, y + 19, LABEL_PX, "middle", &cell.label));
    svg.push_str(&text(
        middle,
        y + 34,
        DETAIL_PX,
        "middle",
        &fitted(&cell.detail, CELL_WIDTH - 6, DETAIL_PX),
    ));
    svg.push_str("</g>\n");
    svg
}

/// The legend's swatches from `x` along `y`, the outline's last.
fn legend_svg(legend: &[(Mark, &str)], mut x: usize, y: usize) -> String {
    let mut svg = String::new();
    for (mark, words) in legend {
        let _ = writeln!(
            svg,
            "<rect x=\"{x}\" y=\"{y}\" width=\"14\" height=\"14\" fill=\"{}\"/>",
            mark.fill()
        );
        svg.push_str(&text(x + 20, y + 12, LEGEND_PX, "start", words));
        x += legend_advance(words);
    }
    svg.push_str(&outline(x + 1, y + 1, 12, 12, 3));
    svg.push_str(&text(x + 20, y + 12, LEGEND_PX, "start", OUTLINE_WORDS));
    svg
}

/// The grid as an SVG document: `columns` name the columns under
/// `column_axis`; `legend` the four marks in words.
pub fn status_grid(
    title: &str,
    column_axis: &str,
    columns: &[String],
    rows: &[GridRow],
    legend: [(Mark, &str); 4],
) -> String {
    let names = rows
        .iter()
        .map(|r| r.name.chars().count())
        .max()
        .unwrap_or(0);
    let left = PAD + ((names as f64 * LABEL_PX * AVG_CHAR_EM).ceil() as usize).max(60) + PAD;
    let legend_width: usize = legend
        .iter()
        .map(|(_, words)| legend_advance(words))
        .sum::<usize>()
        + legend_advance(OUTLINE_WORDS);
    let width = (left + (columns.len() * CELL_WIDTH).max(legend_width) + PAD)
        .max((title.chars().count() as f64 * TITLE_PX * AVG_CHAR_EM) as usize + 2 * PAD);
    let top = TITLE_HEIGHT + HEADER_HEIGHT;
    let height = top + rows.len() * CELL_HEIGHT + LEGEND_HEIGHT + PAD;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\">\n<rect width=\"{width}\" height=\"{height}\" fill=\"#FFFFFF\"/>\n"
    );
    svg.push_str(&text(
        width / 2,
        26,
        TITLE_PX,
        "middle",
        &fitted(title, width - 2 * PAD, TITLE_PX),
    ));
    let grid_middle = left + columns.len() * CELL_WIDTH / 2;
    svg.push_str(&text(
        grid_middle,
        TITLE_HEIGHT + 16,
        LABEL_PX,
        "middle",
        column_axis,
    ));
    for (c, column) in columns.iter().enumerate() {
        let x = left + c * CELL_WIDTH + CELL_WIDTH / 2;
        svg.push_str(&text(x, top - 8, LABEL_PX, "middle", column));
    }
    let mut outlines = String::new();
    for (r, row) in rows.iter().enumerate() {
        let y = top + r * CELL_HEIGHT;
        svg.push_str(&text(
            left - PAD,
            y + CELL_HEIGHT / 2 + 5,
            LABEL_PX,
            "end",
            &row.name,
        ));
        for (c, cell) in row.cells.iter().enumerate() {
            let x = left + c * CELL_WIDTH;
            svg.push_str(&cell_svg(&row.name, cell, x, y));
            if cell.outlined {
                outlines.push_str(&outline(x + 2, y + 2, CELL_WIDTH - 4, CELL_HEIGHT - 4, 4));
            }
        }
    }
    svg.push_str(&outlines);
    let legend_y = top + rows.len() * CELL_HEIGHT + 14;
    svg.push_str(&legend_svg(&legend, left, legend_y));
    svg.push_str("</svg>\n");
    svg
}

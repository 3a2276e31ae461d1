//! Table layout: font size, column widths and wrapped cells that fit the
//! text width.

use super::measure::Measure;
use super::{Weight, BODY_HEIGHT, TEXT_WIDTH};

/// Table font size when the table fits the text width.
pub(super) const TABLE_FONT_SIZE: f64 = 9.0;
/// Wider tables shrink down to this size, then wrap their cells.
pub(super) const MIN_TABLE_FONT_SIZE: f64 = 6.0;
// Table metrics scale with the font so that shrinking keeps proportions.
pub(super) const TABLE_LINE_FACTOR: f64 = 4.0 / 3.0;
pub(super) const TABLE_PAD_X_FACTOR: f64 = 0.5;
pub(super) const TABLE_PAD_Y_FACTOR: f64 = 1.0 / 3.0;
/// A header may use at most this share of the body height.
const TABLE_HEADER_MAX_SHARE: f64 = 1.0 / 3.0;

/// A table sized to the text width: font, column widths, wrapped cells.
#[derive(Debug)]
pub(super) struct TableLayout {
    pub(super) font_size: f64,
    pub(super) column_widths: Vec<f64>,
    pub(super) right_aligned: Vec<bool>,
    pub(super) header: Option<TableRow>,
    pub(super) rows: Vec<TableRow>,
}

#[derive(Debug)]
pub(super) struct TableRow {
    /// Wrapped lines per cell.
    pub(super) cells: Vec<Vec<String>>,
    pub(super) height: f64,
}

impl TableLayout {
    pub(super) fn new(measure: &Measure, header: &[String], rows: &[Vec<String>]) -> TableLayout {
        let column_count = rows
            .iter()
            .map(Vec::len)
            .chain([header.len()])
            .max()
            .unwrap_or(0);
        let column_text_width = |column: usize, size: f64| {
            let header_width = text_block_width(measure, cell(header, column), size, Weight::Bold);
            rows.iter()
                .map(|row| text_block_width(measure, cell(row, column), size, Weight::Regular))
                .fold(header_width, f64::max)
        };

        let natural: Vec<f64> = (0..column_count)
            .map(|column| {
                column_text_width(column, TABLE_FONT_SIZE)
                    + 2.0 * TABLE_PAD_X_FACTOR * TABLE_FONT_SIZE
            })
            .collect();
        let natural_total: f64 = natural.iter().sum();
        // Every metric scales with the font, so one factor fits the width.
        let font_size = if natural_total <= TEXT_WIDTH {
            TABLE_FONT_SIZE
        } else {
            (TABLE_FONT_SIZE * TEXT_WIDTH / natural_total).max(MIN_TABLE_FONT_SIZE)
        };
        let scale = font_size / TABLE_FONT_SIZE;
        let column_widths = fit_columns(natural.iter().map(|w| w * scale).collect(), TEXT_WIDTH);

        let right_aligned = (0..column_count)
            .map(|column| {
                let mut cells = rows.iter().map(|row| cell(row, column).trim());
                let mut non_empty = cells.by_ref().filter(|c| !c.is_empty()).peekable();
                non_empty.peek().is_some() && non_empty.all(looks_numeric)
            })
            .collect();

        let line_height = font_size * TABLE_LINE_FACTOR;
        let padding = 2.0 * font_size * TABLE_PAD_Y_FACTOR;
        let wrap_row = |row: &[String], weight: Weight, max_lines: usize| {
            let cells: Vec<Vec<String>> = column_widths
                .iter()
                .enumerate()
                .map(|(column, width)| {
                    let inner = width - 2.0 * TABLE_PAD_X_FACTOR * font_size;
                    let lines = measure.wrap(cell(row, column), inner, font_size, weight);
                    truncate_lines(lines, max_lines)
                })
                .collect();
            let line_count = cells.iter().map(Vec::len).max().unwrap_or(1);
            TableRow {
                cells,
                height: line_count as f64 * line_height + padding,
            }
        };

        let lines_fitting =
            |height: f64| (((height - padding) / line_height).floor() as usize).max(1);
        let header = (!header.is_empty()).then(|| {
            let max_lines = lines_fitting(BODY_HEIGHT * TABLE_HEADER_MAX_SHARE);
            wrap_row(header, Weight::Bold, max_lines)
        });
        let header_height = header.as_ref().map_or(0.0, |h| h.height);
        let row_max_lines = lines_fitting(BODY_HEIGHT - header_height);
        let rows = rows
            .iter()
            .map(|row| wrap_row(row, Weight::Regular, row_max_lines))
            .collect();
        TableLayout {
            font_size,
            column_widths,
            right_aligned,
            header,
            rows,
        }
    }

    pub(super) fn width(&self) -> f64 {
        self.column_widths.iter().sum()
    }

    pub(super) fn header_height(&self) -> f64 {
        self.header.as_ref().map_or(0.0, |h| h.height)
    }
}

fn cell(row: &[String], column: usize) -> &str {
    row.get(column).map_or("", String::as_str)
}

fn text_block_width(measure: &Measure, text: &str, size: f64, weight: Weight) -> f64 {
    text.lines()
        .map(|line| measure.width(line.trim(), size, weight))
        .fold(0.0, f64::max)
}

/// Shrinks the widest columns until the total fits `available`: columns
/// narrower than an equal share keep their width (max-min fair share).
pub(super) fn fit_columns(mut widths: Vec<f64>, available: f64) -> Vec<f64> {
    if widths.iter().sum::<f64>() <= available {
        return widths;
    }
    let mut remaining = available;
    let mut open: Vec<usize> = (0..widths.len()).collect();
    loop {
        let share = remaining / open.len() as f64;
        let (narrow, wide): (Vec<usize>, Vec<usize>) =
            open.iter().partition(|&&column| widths[column] <= share);
        if narrow.is_empty() {
            for column in wide {
                widths[column] = share;
            }
            return widths;
        }
        remaining -= narrow.iter().map(|&column| widths[column]).sum::<f64>();
        open = wide;
    }
}

fn truncate_lines(mut lines: Vec<String>, max_lines: usize) -> Vec<String> {
    if lines.len() > max_lines {
        lines.truncate(max_lines);
        if let Some(last) = lines.last_mut() {
            last.push('…');
        }
    }
    lines
}

/// Numbers, percentages and intervals such as "12.3 ± 0.4" read best right-aligned.
fn looks_numeric(cell: &str) -> bool {
    cell.chars().any(|c| c.is_ascii_digit())
        && cell
            .chars()
            .all(|c| c.is_ascii_digit() || " .,+-−±%eE()×/".contains(c))
}

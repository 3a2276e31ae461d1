//! Page flow: wrapped and sized blocks placed top to bottom on pages, as
//! SVG elements and chart placements per page.

use super::assemble::ConvertedSvg;
use super::measure::Measure;
use super::table::{
    TableLayout, TableRow, TABLE_LINE_FACTOR, TABLE_PAD_X_FACTOR, TABLE_PAD_Y_FACTOR,
};
use super::{
    Block, TextStyle, Weight, BODY, BODY_BOTTOM, BODY_HEIGHT, BODY_TOP, FOOTER, FOOTER_BASELINE,
    HEADING, MARGIN, PAGE_WIDTH, TEXT_WIDTH, TITLE,
};
use crate::render::xml_escape;

const TITLE_RULE_GAP: f64 = 4.0;
const TITLE_SPACE_AFTER: f64 = 14.0;
const HEADING_SPACE_BEFORE: f64 = 14.0;
const HEADING_SPACE_AFTER: f64 = 4.0;
const PARAGRAPH_SPACE_BEFORE: f64 = 6.0;
const TABLE_SPACE_BEFORE: f64 = 10.0;
const CHART_SPACE_BEFORE: f64 = 10.0;

const TEXT_COLOR: &str = "#1a1a1a";
const FOOTER_COLOR: &str = "#777777";
const RULE_COLOR: &str = "#333333";
const TABLE_HEADER_FILL: &str = "#e3e8ef";
const TABLE_STRIPE_FILL: &str = "#f4f6f9";

/// A block with its text wrapped and its size known, ready to be placed.
pub(super) enum PreparedBlock {
    Title(Vec<String>),
    Heading(Vec<String>),
    Paragraph(Vec<String>),
    Table(TableLayout),
    Chart(ChartSize),
    PageBreak,
}

/// A chart scaled to the text width, or to the body height if taller.
#[derive(Debug, Clone, Copy)]
pub(super) struct ChartSize {
    index: usize,
    width: f64,
    height: f64,
}

impl ChartSize {
    fn new(index: usize, svg_width: f64, svg_height: f64) -> ChartSize {
        let height = svg_height * TEXT_WIDTH / svg_width;
        if height > BODY_HEIGHT {
            let width = svg_width * BODY_HEIGHT / svg_height;
            ChartSize {
                index,
                width,
                height: BODY_HEIGHT,
            }
        } else {
            ChartSize {
                index,
                width: TEXT_WIDTH,
                height,
            }
        }
    }
}

impl PreparedBlock {
    /// Wraps text and sizes tables; `charts` holds the converted SVG
    /// blocks in order.
    pub(super) fn prepare(
        measure: &Measure,
        blocks: &[Block],
        charts: &[ConvertedSvg],
    ) -> Vec<PreparedBlock> {
        let mut chart_index = 0..charts.len();
        blocks
            .iter()
            .filter_map(|block| {
                let wrap = |text: &str, style: &TextStyle| {
                    measure.wrap(text, TEXT_WIDTH, style.size, style.weight)
                };
                Some(match block {
                    Block::Title(text) => PreparedBlock::Title(wrap(text, &TITLE)),
                    Block::Heading(text) => PreparedBlock::Heading(wrap(text, &HEADING)),
                    Block::Paragraph(text) => PreparedBlock::Paragraph(wrap(text, &BODY)),
                    Block::Table { header, rows } => {
                        PreparedBlock::Table(TableLayout::new(measure, header, rows))
                    }
                    Block::Svg(_) => {
                        let index = chart_index.next()?;
                        let chart = &charts[index];
                        PreparedBlock::Chart(ChartSize::new(index, chart.width, chart.height))
                    }
                    Block::PageBreak => PreparedBlock::PageBreak,
                })
            })
            .collect()
    }

    /// Room the block needs, including its space before, at the point where
    /// it starts: a title or heading whole, the first two lines of a
    /// paragraph, a table's header and first row, a chart whole.
    fn leading_height(&self) -> f64 {
        match self {
            PreparedBlock::Title(lines) => {
                HEADING_SPACE_BEFORE + lines.len() as f64 * TITLE.line_height
            }
            PreparedBlock::Heading(lines) => {
                HEADING_SPACE_BEFORE + lines.len() as f64 * HEADING.line_height
            }
            PreparedBlock::Paragraph(lines) => {
                PARAGRAPH_SPACE_BEFORE + lines.len().min(2) as f64 * BODY.line_height
            }
            PreparedBlock::Table(table) => {
                let first_row = table.rows.first().map_or(0.0, |row| row.height);
                TABLE_SPACE_BEFORE + table.header_height() + first_row
            }
            PreparedBlock::Chart(chart) => CHART_SPACE_BEFORE + chart.height,
            PreparedBlock::PageBreak => 0.0,
        }
    }
}

#[derive(Debug, Default)]
pub(super) struct PageDraft {
    /// SVG elements in the regular face: fills, rules, text.
    pub(super) regular_layer: String,
    /// SVG text elements in the bold face, drawn over the regular layer.
    pub(super) bold_layer: String,
    pub(super) charts: Vec<ChartPlacement>,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct ChartPlacement {
    pub(super) chart: usize,
    /// Top-left corner and size in points, measured from the page's top-left.
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) width: f64,
    pub(super) height: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// Page-flow state: finished pages plus the cursor on the current one.
pub(super) struct Flow<'f> {
    family: &'f str,
    pages: Vec<PageDraft>,
    y: f64,
    page_has_content: bool,
}

impl<'f> Flow<'f> {
    pub(super) fn new(family: &'f str) -> Self {
        Flow {
            family,
            pages: vec![PageDraft::default()],
            y: BODY_TOP,
            page_has_content: false,
        }
    }

    pub(super) fn layout(&mut self, blocks: &[PreparedBlock]) {
        for (index, block) in blocks.iter().enumerate() {
            match block {
                PreparedBlock::Title(lines) => self.title(lines),
                PreparedBlock::Heading(lines) => {
                    let next = blocks.get(index + 1);
                    self.heading(lines, next.map_or(0.0, PreparedBlock::leading_height));
                }
                PreparedBlock::Paragraph(lines) => self.paragraph(lines),
                PreparedBlock::Table(table) => self.table(table),
                PreparedBlock::Chart(chart) => self.chart(chart),
                PreparedBlock::PageBreak => {
                    if self.page_has_content {
                        self.new_page();
                    }
                }
            }
        }
    }

    pub(super) fn finish_with_page_numbers(mut self) -> Vec<PageDraft> {
        // A trailing page break leaves an empty page that nobody wants.
        if !self.page_has_content && self.pages.len() > 1 {
            self.pages.pop();
        }
        let total = self.pages.len();
        for number in 1..=total {
            let text = element_text(
                &format!("{number} / {total}"),
                PAGE_WIDTH / 2.0,
                FOOTER_BASELINE,
                FOOTER.size,
                Weight::Regular,
                Anchor::Middle,
                FOOTER_COLOR,
                self.family,
            );
            self.pages[number - 1].regular_layer.push_str(&text);
        }
        self.pages
    }

    fn page(&mut self) -> &mut PageDraft {
        self.pages
            .last_mut()
            .expect("a flow always has a current page")
    }

    fn new_page(&mut self) {
        self.pages.push(PageDraft::default());
        self.y = BODY_TOP;
        self.page_has_content = false;
    }

    fn fits(&self, height: f64) -> bool {
        const TOLERANCE: f64 = 1e-6;
        self.y + height <= BODY_BOTTOM + TOLERANCE
    }

    /// Starts a block that needs `height` on this page: adds `space_before`
    /// unless at the top of a page, or moves to a new page if it won't fit.
    /// A block taller than a whole page starts at the top of one.
    fn start_block(&mut self, space_before: f64, height: f64) {
        if !self.page_has_content {
            return;
        }
        if self.fits(space_before + height) {
            self.y += space_before;
        } else {
            self.new_page();
        }
    }

    fn text_line(&mut self, text: &str, x: f64, baseline: f64, style: &TextStyle, anchor: Anchor) {
        if text.is_empty() {
            return;
        }
        let element = element_text(
            text,
            x,
            baseline,
            style.size,
            style.weight,
            anchor,
            TEXT_COLOR,
            self.family,
        );
        let page = self.page();
        match style.weight {
            Weight::Regular => page.regular_layer.push_str(&element),
            Weight::Bold => page.bold_layer.push_str(&element),
        }
    }

    fn rule(&mut self, x: f64, y: f64, width: f64, thickness: f64) {
        let element = format!(
            r#"<path d="M{x:.2} {y:.2}H{end:.2}" stroke="{RULE_COLOR}" stroke-width="{thickness:.2}"/>"#,
            end = x + width,
        );
        self.page().regular_layer.push_str(&element);
    }

    fn fill(&mut self, x: f64, y: f64, width: f64, height: f64, color: &str) {
        let element = format!(
            r#"<rect x="{x:.2}" y="{y:.2}" width="{width:.2}" height="{height:.2}" fill="{color}"/>"#
        );
        self.page().regular_layer.push_str(&element);
    }

    /// Lines kept together, e.g. a title or heading.
    fn line_group(&mut self, lines: &[String], style: &TextStyle) {
        for line in lines {
            self.text_line(
                line,
                MARGIN,
                self.y + style.baseline_offset(),
                style,
                Anchor::Start,
            );
            self.y += style.line_height;
        }
        self.page_has_content = true;
    }

    fn title(&mut self, lines: &[String]) {
        let height = lines.len() as f64 * TITLE.line_height + TITLE_RULE_GAP;
        self.start_block(HEADING_SPACE_BEFORE, height);
        self.line_group(lines, &TITLE);
        self.y += TITLE_RULE_GAP;
        self.rule(MARGIN, self.y, TEXT_WIDTH, 0.8);
        self.y += TITLE_SPACE_AFTER;
    }

    /// `keep_with_next` is the room the following block needs to start on
    /// the same page, so that a heading never ends a page.
    fn heading(&mut self, lines: &[String], keep_with_next: f64) {
        let height = lines.len() as f64 * HEADING.line_height + HEADING_SPACE_AFTER;
        // Beyond a full page, moving on would not help.
        let keep_with_next = keep_with_next.min(BODY_HEIGHT - height);
        self.start_block(HEADING_SPACE_BEFORE, height + keep_with_next);
        self.line_group(lines, &HEADING);
        self.y += HEADING_SPACE_AFTER;
    }

    fn paragraph(&mut self, lines: &[String]) {
        self.start_block(PARAGRAPH_SPACE_BEFORE, BODY.line_height);
        for line in lines {
            if !self.fits(BODY.line_height) {
                self.new_page();
            }
            self.text_line(
                line,
                MARGIN,
                self.y + BODY.baseline_offset(),
                &BODY,
                Anchor::Start,
            );
            self.y += BODY.line_height;
            self.page_has_content = true;
        }
    }

    fn table(&mut self, table: &TableLayout) {
        if table.column_widths.is_empty() {
            return;
        }
        // The header never ends a page alone.
        let first_row = table.rows.first().map_or(0.0, |row| row.height);
        self.start_block(TABLE_SPACE_BEFORE, table.header_height() + first_row);
        self.table_header(table);
        for (index, row) in table.rows.iter().enumerate() {
            if !self.fits(row.height) {
                self.rule(MARGIN, self.y, table.width(), 0.8);
                self.new_page();
                self.table_header(table);
            }
            if !index.is_multiple_of(2) {
                self.fill(MARGIN, self.y, table.width(), row.height, TABLE_STRIPE_FILL);
            }
            self.table_row(table, row, Weight::Regular);
        }
        self.rule(MARGIN, self.y, table.width(), 0.8);
    }

    fn table_header(&mut self, table: &TableLayout) {
        self.rule(MARGIN, self.y, table.width(), 0.8);
        if let Some(header) = &table.header {
            self.fill(
                MARGIN,
                self.y,
                table.width(),
                header.height,
                TABLE_HEADER_FILL,
            );
            self.table_row(table, header, Weight::Bold);
            self.rule(MARGIN, self.y, table.width(), 0.5);
        }
        self.page_has_content = true;
    }

    fn table_row(&mut self, table: &TableLayout, row: &TableRow, weight: Weight) {
        let size = table.font_size;
        let style = TextStyle {
            size,
            line_height: size * TABLE_LINE_FACTOR,
            weight,
        };
        let pad_x = size * TABLE_PAD_X_FACTOR;
        let top = self.y + size * TABLE_PAD_Y_FACTOR;
        let mut left = MARGIN;
        for ((lines, width), right_aligned) in row
            .cells
            .iter()
            .zip(&table.column_widths)
            .zip(&table.right_aligned)
        {
            let (x, anchor) = if *right_aligned {
                (left + width - pad_x, Anchor::End)
            } else {
                (left + pad_x, Anchor::Start)
            };
            for (index, line) in lines.iter().enumerate() {
                let baseline = top + index as f64 * style.line_height + style.baseline_offset();
                self.text_line(line, x, baseline, &style, anchor);
            }
            left += width;
        }
        self.y += row.height;
        self.page_has_content = true;
    }

    fn chart(&mut self, chart: &ChartSize) {
        self.start_block(CHART_SPACE_BEFORE, chart.height);
        let placement = ChartPlacement {
            chart: chart.index,
            x: MARGIN + (TEXT_WIDTH - chart.width) / 2.0,
            y: self.y,
            width: chart.width,
            height: chart.height,
        };
        self.page().charts.push(placement);
        self.y += chart.height;
        self.page_has_content = true;
    }
}

#[allow(clippy::too_many_arguments)]
fn element_text(
    text: &str,
    x: f64,
    baseline: f64,
    size: f64,
    weight: Weight,
    anchor: Anchor,
    color: &str,
    family: &str,
) -> String {
    let weight = match weight {
        Weight::Regular => "",
        Weight::Bold => r#" font-weight="bold""#,
    };
    let anchor = match anchor {
        Anchor::Start => "",
        Anchor::Middle => r#" text-anchor="middle""#,
        Anchor::End => r#" text-anchor="end""#,
    };
    format!(
        r#"<text x="{x:.2}" y="{baseline:.2}" font-family="{family}" font-size="{size:.2}"{weight}{anchor} fill="{color}">{}</text>"#,
        xml_escape(text),
        family = xml_escape(family),
    )
}

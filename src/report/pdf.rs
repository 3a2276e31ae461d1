//! Paginated A4 report PDF built from a flat list of [`Block`]s.
//!
//! Each page is laid out as an SVG document (text, table fills and rules),
//! converted by svg2pdf into a Form XObject with embedded, subset fonts, and
//! placed on a pdf-writer page. Chart SVGs are converted separately and
//! placed as XObjects of their own, scaled to the text width.
//!
//! Output is deterministic: no dates, no document ID, and every svg2pdf
//! conversion uses at most one font face. (svg2pdf writes the fonts of one
//! conversion in hash-map order, so two faces in one conversion would make
//! the bytes vary between runs; bold text therefore goes into a separate
//! overlay layer per page.)
//!
//! Fonts: DejaVu Sans and DejaVu Sans Bold are loaded from the usual
//! Linux locations (`DEJAVU_DIRS`). Without them the system fonts are
//! scanned and a common sans-serif family is used instead; output is then
//! still valid but byte-identical reruns are no longer guaranteed if usvg
//! picks fallback faces. With no font at all, rendering fails with
//! [`PdfError::NoFont`].

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use pdf_writer::{Content, Name, Pdf, Rect, Ref, TextStr};
use svg2pdf::usvg::{self, fontdb};

/// Text measured this close to a limit still fits: column widths are
/// computed from the same measurements, and float rounding must not wrap
/// the widest cell of a column.
const WIDTH_TOLERANCE: f64 = 1e-6;

/// One unit of report content; blocks flow top to bottom across pages.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// Large bold document title with a rule below it.
    Title(String),
    /// Section heading; kept on the same page as the start of what follows.
    Heading(String),
    /// Body text, wrapped to the text width; `\n` forces a line break.
    Paragraph(String),
    /// Table split across pages as needed, repeating the header on each.
    /// Cells wrap; a table wider than the page is drawn in a smaller font.
    Table {
        /// Column titles (may be empty for a header-less table).
        header: Vec<String>,
        /// Body rows; short rows are padded with empty cells.
        rows: Vec<Vec<String>>,
    },
    /// A complete SVG document (e.g. from [`crate::report::plot`]), scaled to
    /// the text width and moved to the next page if it does not fit.
    /// Byte-identical output needs the SVG to use one font face and no
    /// transparency, as the plot charts do: svg2pdf orders several fonts or
    /// graphics states of one document by hash.
    Svg(String),
    /// Ends the current page; has no effect on an empty page.
    PageBreak,
}

/// Why a report could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum PdfError {
    /// Neither DejaVu Sans nor any other system font was found.
    #[error("no usable font found; install DejaVu Sans (Debian/Ubuntu: fonts-dejavu-core)")]
    NoFont,
    /// A font file was found but could not be parsed.
    #[error("the font file for {family} could not be parsed")]
    UnreadableFont {
        /// Family name of the face.
        family: String,
    },
    /// A [`Block::Svg`] is not a valid SVG document.
    #[error("block {index} is not a valid SVG document: {source}")]
    InvalidSvg {
        /// Position of the block in the input slice.
        index: usize,
        /// Parser error from usvg.
        source: usvg::Error,
    },
    /// svg2pdf rejected a page or chart.
    #[error("converting {what} to PDF failed: {reason}")]
    Conversion {
        /// Which page or block failed.
        what: String,
        /// svg2pdf's message.
        reason: String,
    },
}

/// Lays out `blocks` on A4 pages and returns the PDF file's bytes.
///
/// Identical input gives byte-identical output. Fails if a [`Block::Svg`]
/// does not parse or no font is available.
pub fn render_pdf(blocks: &[Block]) -> anyhow::Result<Vec<u8>> {
    let fonts = fonts()?;
    let measure = Measure::new(fonts)?;
    let options = usvg_options(fonts);

    let mut charts = Vec::new();
    for (index, block) in blocks.iter().enumerate() {
        if let Block::Svg(svg) = block {
            let tree = usvg::Tree::from_str(svg, &options)
                .map_err(|source| PdfError::InvalidSvg { index, source })?;
            charts.push(ConvertedSvg::new(&tree, &format!("block {index}"))?);
        }
    }
    let prepared = PreparedBlock::prepare(&measure, blocks, &charts);
    let mut flow = Flow::new(&fonts.family);
    flow.layout(&prepared);
    let pages = flow.finish_with_page_numbers();

    let title = blocks.iter().find_map(|block| match block {
        Block::Title(title) => Some(title.as_str()),
        _ => None,
    });
    Ok(assemble(&pages, &charts, &options, title)?)
}

/// Number of pages in a PDF written by [`render_pdf`]: counts `/Type /Page`
/// dictionaries (not `/Type /Pages`). Only reliable for PDFs whose page
/// objects are stored uncompressed, as ours are.
pub fn page_count(pdf: &[u8]) -> usize {
    const PAGE_TYPE: &[u8] = b"/Type /Page";
    pdf.windows(PAGE_TYPE.len() + 1)
        .filter(|w| w.starts_with(PAGE_TYPE) && w[PAGE_TYPE.len()] != b's')
        .count()
}

// A4 in PostScript points; page SVGs use the same units.
const PAGE_WIDTH: f64 = 595.276;
const PAGE_HEIGHT: f64 = 841.89;
/// 20 mm on every side.
const MARGIN: f64 = 56.69;
const BODY_TOP: f64 = MARGIN;
const BODY_BOTTOM: f64 = PAGE_HEIGHT - MARGIN;
const BODY_HEIGHT: f64 = BODY_BOTTOM - BODY_TOP;
const TEXT_WIDTH: f64 = PAGE_WIDTH - 2.0 * MARGIN;
const FOOTER_BASELINE: f64 = PAGE_HEIGHT - 28.0;

const TITLE: TextStyle = TextStyle {
    size: 20.0,
    line_height: 25.0,
    weight: Weight::Bold,
};
const HEADING: TextStyle = TextStyle {
    size: 13.5,
    line_height: 18.0,
    weight: Weight::Bold,
};
const BODY: TextStyle = TextStyle {
    size: 10.5,
    line_height: 14.5,
    weight: Weight::Regular,
};
const FOOTER: TextStyle = TextStyle {
    size: 8.0,
    line_height: 10.0,
    weight: Weight::Regular,
};

const TITLE_RULE_GAP: f64 = 4.0;
const TITLE_SPACE_AFTER: f64 = 14.0;
const HEADING_SPACE_BEFORE: f64 = 14.0;
const HEADING_SPACE_AFTER: f64 = 4.0;
const PARAGRAPH_SPACE_BEFORE: f64 = 6.0;
const TABLE_SPACE_BEFORE: f64 = 10.0;
const CHART_SPACE_BEFORE: f64 = 10.0;

/// Table font size when the table fits the text width.
const TABLE_FONT_SIZE: f64 = 9.0;
/// Wider tables shrink down to this size, then wrap their cells.
const MIN_TABLE_FONT_SIZE: f64 = 6.0;
// Table metrics scale with the font so that shrinking keeps proportions.
const TABLE_LINE_FACTOR: f64 = 4.0 / 3.0;
const TABLE_PAD_X_FACTOR: f64 = 0.5;
const TABLE_PAD_Y_FACTOR: f64 = 1.0 / 3.0;
/// A header may use at most this share of the body height.
const TABLE_HEADER_MAX_SHARE: f64 = 1.0 / 3.0;

const TEXT_COLOR: &str = "#1a1a1a";
const FOOTER_COLOR: &str = "#777777";
const RULE_COLOR: &str = "#333333";
const TABLE_HEADER_FILL: &str = "#e3e8ef";
const TABLE_STRIPE_FILL: &str = "#f4f6f9";

/// Where DejaVu Sans lives on Debian/Ubuntu, Fedora, Arch and Alpine.
const DEJAVU_DIRS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu",
    "/usr/share/fonts/dejavu-sans-fonts",
    "/usr/share/fonts/TTF",
    "/usr/share/fonts/dejavu",
];
const PREFERRED_FAMILY: &str = "DejaVu Sans";
/// Tried in order among the system fonts when DejaVu Sans is not in
/// [`DEJAVU_DIRS`]; it may still be installed elsewhere.
const FALLBACK_FAMILIES: [&str; 5] = [
    PREFERRED_FAMILY,
    "Liberation Sans",
    "Noto Sans",
    "FreeSans",
    "Arial",
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Weight {
    Regular,
    Bold,
}

#[derive(Debug, Clone, Copy)]
struct TextStyle {
    size: f64,
    line_height: f64,
    weight: Weight,
}

impl TextStyle {
    /// Baseline offset from the top of a line box, centring cap height.
    fn baseline_offset(&self) -> f64 {
        baseline_offset(self.line_height, self.size)
    }
}

fn baseline_offset(line_height: f64, size: f64) -> f64 {
    const CAP_HEIGHT_EM: f64 = 0.73;
    (line_height + CAP_HEIGHT_EM * size) / 2.0
}

#[derive(Debug, Clone)]
struct FaceBytes {
    data: Vec<u8>,
    index: u32,
}

struct FontSet {
    db: Arc<fontdb::Database>,
    family: String,
    regular: FaceBytes,
    bold: FaceBytes,
}

fn fonts() -> Result<&'static FontSet, PdfError> {
    static FONTS: OnceLock<Option<FontSet>> = OnceLock::new();
    FONTS
        .get_or_init(FontSet::load)
        .as_ref()
        .ok_or(PdfError::NoFont)
}

impl FontSet {
    fn load() -> Option<FontSet> {
        let mut db = fontdb::Database::new();
        // Only the two faces the layout uses: with nothing else loaded, usvg
        // cannot substitute a second face, which would break determinism.
        if let Some(dir) = DEJAVU_DIRS
            .iter()
            .map(Path::new)
            .find(|dir| dir.join("DejaVuSans.ttf").is_file())
        {
            for file in ["DejaVuSans.ttf", "DejaVuSans-Bold.ttf"] {
                // A missing or broken bold face only costs the bold weight.
                let _ = db.load_font_file(dir.join(file));
            }
        }
        let family = if query_face(&db, PREFERRED_FAMILY, Weight::Regular).is_some() {
            PREFERRED_FAMILY.to_string()
        } else {
            db.load_system_fonts();
            fallback_family(&db)?
        };
        // Chart SVGs ask for "DejaVu Sans, sans-serif"; the generic name must
        // resolve to the face we measure with.
        db.set_sans_serif_family(family.clone());
        let regular = face_bytes(&db, &family, Weight::Regular)?;
        let bold = face_bytes(&db, &family, Weight::Bold).unwrap_or_else(|| regular.clone());
        Some(FontSet {
            db: Arc::new(db),
            family,
            regular,
            bold,
        })
    }
}

fn query_face(db: &fontdb::Database, family: &str, weight: Weight) -> Option<fontdb::ID> {
    db.query(&fontdb::Query {
        families: &[fontdb::Family::Name(family)],
        weight: match weight {
            Weight::Regular => fontdb::Weight::NORMAL,
            Weight::Bold => fontdb::Weight::BOLD,
        },
        stretch: fontdb::Stretch::Normal,
        style: fontdb::Style::Normal,
    })
}

fn fallback_family(db: &fontdb::Database) -> Option<String> {
    let known = FALLBACK_FAMILIES
        .iter()
        .find(|family| query_face(db, family, Weight::Regular).is_some());
    match known {
        Some(family) => Some(family.to_string()),
        // Sorting makes the choice independent of directory listing order.
        None => db
            .faces()
            .filter_map(|face| face.families.first().map(|(name, _)| name.clone()))
            .min(),
    }
}

fn face_bytes(db: &fontdb::Database, family: &str, weight: Weight) -> Option<FaceBytes> {
    let id = query_face(db, family, weight)?;
    db.with_face_data(id, |data, index| FaceBytes {
        data: data.to_vec(),
        index,
    })
}

fn usvg_options(fonts: &FontSet) -> usvg::Options<'static> {
    usvg::Options {
        fontdb: Arc::clone(&fonts.db),
        font_family: fonts.family.clone(),
        ..usvg::Options::default()
    }
}

/// Advance-width text measurement with the faces that svg2pdf embeds.
/// Kerning is ignored, which errs on the wide side for DejaVu Sans.
struct Measure<'f> {
    regular: ttf_parser::Face<'f>,
    bold: ttf_parser::Face<'f>,
}

impl<'f> Measure<'f> {
    fn new(fonts: &'f FontSet) -> Result<Self, PdfError> {
        let parse = |face: &'f FaceBytes| {
            ttf_parser::Face::parse(&face.data, face.index).map_err(|_| PdfError::UnreadableFont {
                family: fonts.family.clone(),
            })
        };
        Ok(Measure {
            regular: parse(&fonts.regular)?,
            bold: parse(&fonts.bold)?,
        })
    }

    fn width(&self, text: &str, size: f64, weight: Weight) -> f64 {
        let face = match weight {
            Weight::Regular => &self.regular,
            Weight::Bold => &self.bold,
        };
        let notdef = ttf_parser::GlyphId(0);
        let units: u64 = text
            .chars()
            .map(|c| {
                let glyph = face.glyph_index(c).unwrap_or(notdef);
                u64::from(face.glyph_hor_advance(glyph).unwrap_or(0))
            })
            .sum();
        units as f64 * size / f64::from(face.units_per_em())
    }

    /// Greedy word wrap; words wider than `max_width` are broken between
    /// characters. Every input line yields at least one (possibly empty) line.
    fn wrap(&self, text: &str, max_width: f64, size: f64, weight: Weight) -> Vec<String> {
        let mut lines = Vec::new();
        for paragraph in text.lines() {
            let mut line = String::new();
            for word in paragraph.split_whitespace() {
                let candidate = if line.is_empty() {
                    word.to_string()
                } else {
                    format!("{line} {word}")
                };
                if self.width(&candidate, size, weight) <= max_width + WIDTH_TOLERANCE {
                    line = candidate;
                    continue;
                }
                if !line.is_empty() {
                    lines.push(std::mem::take(&mut line));
                }
                line = self.break_long_word(word, max_width, size, weight, &mut lines);
            }
            lines.push(line);
        }
        if lines.is_empty() {
            lines.push(String::new());
        }
        lines
    }

    /// Pushes full-width pieces of `word` onto `lines`, returns the rest.
    fn break_long_word(
        &self,
        word: &str,
        max_width: f64,
        size: f64,
        weight: Weight,
        lines: &mut Vec<String>,
    ) -> String {
        let mut piece = String::new();
        for c in word.chars() {
            piece.push(c);
            if self.width(&piece, size, weight) > max_width + WIDTH_TOLERANCE
                && piece.chars().count() > 1
            {
                piece.pop();
                lines.push(std::mem::take(&mut piece));
                piece.push(c);
            }
        }
        piece
    }
}

/// A block with its text wrapped and its size known, ready to be placed.
enum PreparedBlock {
    Title(Vec<String>),
    Heading(Vec<String>),
    Paragraph(Vec<String>),
    Table(TableLayout),
    Chart(ChartSize),
    PageBreak,
}

/// A chart scaled to the text width, or to the body height if taller.
#[derive(Debug, Clone, Copy)]
struct ChartSize {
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
    fn prepare(measure: &Measure, blocks: &[Block], charts: &[ConvertedSvg]) -> Vec<PreparedBlock> {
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

/// A table sized to the text width: font, column widths, wrapped cells.
#[derive(Debug)]
struct TableLayout {
    font_size: f64,
    column_widths: Vec<f64>,
    right_aligned: Vec<bool>,
    header: Option<TableRow>,
    rows: Vec<TableRow>,
}

#[derive(Debug)]
struct TableRow {
    /// Wrapped lines per cell.
    cells: Vec<Vec<String>>,
    height: f64,
}

impl TableLayout {
    fn new(measure: &Measure, header: &[String], rows: &[Vec<String>]) -> TableLayout {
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

    fn width(&self) -> f64 {
        self.column_widths.iter().sum()
    }

    fn header_height(&self) -> f64 {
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
fn fit_columns(mut widths: Vec<f64>, available: f64) -> Vec<f64> {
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

#[derive(Debug, Default)]
struct PageDraft {
    /// SVG elements in the regular face: fills, rules, text.
    regular_layer: String,
    /// SVG text elements in the bold face, drawn over the regular layer.
    bold_layer: String,
    charts: Vec<ChartPlacement>,
}

#[derive(Debug, Clone, Copy)]
struct ChartPlacement {
    chart: usize,
    /// Top-left corner and size in points, measured from the page's top-left.
    x: f64,
    y: f64,
    width: f64,
    height: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// Page-flow state: finished pages plus the cursor on the current one.
struct Flow<'f> {
    family: &'f str,
    pages: Vec<PageDraft>,
    y: f64,
    page_has_content: bool,
}

impl<'f> Flow<'f> {
    fn new(family: &'f str) -> Self {
        Flow {
            family,
            pages: vec![PageDraft::default()],
            y: BODY_TOP,
            page_has_content: false,
        }
    }

    fn layout(&mut self, blocks: &[PreparedBlock]) {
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

    fn finish_with_page_numbers(mut self) -> Vec<PageDraft> {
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

/// Escapes markup characters and drops control characters, which XML forbids.
fn xml_escape(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\'' => escaped.push_str("&apos;"),
            c if c.is_control() => {}
            c => escaped.push(c),
        }
    }
    escaped
}

/// An SVG converted to a self-contained PDF chunk whose root is a Form
/// XObject of 1×1 pt, to be scaled to its placement.
struct ConvertedSvg {
    chunk: pdf_writer::Chunk,
    root: Ref,
    width: f64,
    height: f64,
}

impl ConvertedSvg {
    fn new(tree: &usvg::Tree, what: &str) -> Result<Self, PdfError> {
        let (chunk, root) = svg2pdf::to_chunk(tree, svg2pdf::ConversionOptions::default())
            .map_err(|e| PdfError::Conversion {
                what: what.to_string(),
                reason: e.to_string(),
            })?;
        let size = tree.size();
        Ok(ConvertedSvg {
            chunk,
            root,
            width: f64::from(size.width()),
            height: f64::from(size.height()),
        })
    }

    fn from_page_layer(
        elements: &str,
        options: &usvg::Options,
        what: &str,
    ) -> Result<Self, PdfError> {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{PAGE_WIDTH}" height="{PAGE_HEIGHT}" viewBox="0 0 {PAGE_WIDTH} {PAGE_HEIGHT}">{elements}</svg>"#
        );
        let tree = usvg::Tree::from_str(&svg, options).map_err(|e| PdfError::Conversion {
            what: what.to_string(),
            reason: e.to_string(),
        })?;
        ConvertedSvg::new(&tree, what)
    }
}

/// Writes `chunk` into `pdf` with fresh object numbers; returns its root.
fn embed(pdf: &mut Pdf, next_ref: &mut Ref, converted: &ConvertedSvg) -> Ref {
    let mut renumbered = HashMap::new();
    let chunk = converted
        .chunk
        .renumber(|old| *renumbered.entry(old).or_insert_with(|| next_ref.bump()));
    pdf.extend(&chunk);
    renumbered[&converted.root]
}

fn assemble(
    pages: &[PageDraft],
    charts: &[ConvertedSvg],
    options: &usvg::Options,
    title: Option<&str>,
) -> Result<Vec<u8>, PdfError> {
    let mut next_ref = Ref::new(1);
    let catalog = next_ref.bump();
    let page_tree = next_ref.bump();
    let info = next_ref.bump();
    let page_refs: Vec<Ref> = pages.iter().map(|_| next_ref.bump()).collect();

    let mut pdf = Pdf::new();
    pdf.catalog(catalog).pages(page_tree);
    pdf.pages(page_tree)
        .kids(page_refs.iter().copied())
        .count(page_refs.len() as i32);
    let mut document_info = pdf.document_info(info);
    if let Some(title) = title {
        document_info.title(TextStr(title));
    }
    document_info.producer(TextStr("bunkerlab"));
    drop(document_info);

    for (number, (page, &page_ref)) in pages.iter().zip(&page_refs).enumerate() {
        let what = format!("page {}", number + 1);
        let mut xobjects: Vec<(String, Ref)> = Vec::new();
        let mut content = Content::new();
        let full_page = [PAGE_WIDTH as f32, 0.0, 0.0, PAGE_HEIGHT as f32, 0.0, 0.0];

        let regular = ConvertedSvg::from_page_layer(&page.regular_layer, options, &what)?;
        xobjects.push(("Regular".into(), embed(&mut pdf, &mut next_ref, &regular)));
        place(&mut content, full_page, "Regular");
        if !page.bold_layer.is_empty() {
            let bold = ConvertedSvg::from_page_layer(&page.bold_layer, options, &what)?;
            xobjects.push(("Bold".into(), embed(&mut pdf, &mut next_ref, &bold)));
            place(&mut content, full_page, "Bold");
        }
        for placement in &page.charts {
            let name = format!("Chart{}", placement.chart);
            xobjects.push((
                name.clone(),
                embed(&mut pdf, &mut next_ref, &charts[placement.chart]),
            ));
            let pdf_bottom = PAGE_HEIGHT - placement.y - placement.height;
            let transform = [
                placement.width as f32,
                0.0,
                0.0,
                placement.height as f32,
                placement.x as f32,
                pdf_bottom as f32,
            ];
            place(&mut content, transform, &name);
        }

        let content_ref = next_ref.bump();
        pdf.stream(content_ref, &content.finish());
        let mut page_writer = pdf.page(page_ref);
        page_writer
            .media_box(Rect::new(0.0, 0.0, PAGE_WIDTH as f32, PAGE_HEIGHT as f32))
            .parent(page_tree)
            .contents(content_ref);
        let mut resources = page_writer.resources();
        let mut dictionary = resources.x_objects();
        for (name, reference) in &xobjects {
            dictionary.pair(Name(name.as_bytes()), *reference);
        }
    }
    Ok(pdf.finish())
}

fn place(content: &mut Content, transform: [f32; 6], xobject: &str) {
    content
        .save_state()
        .transform(transform)
        .x_object(Name(xobject.as_bytes()))
        .restore_state();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot;

    fn table(rows: usize, columns: usize) -> Block {
        Block::Table {
            header: (0..columns).map(|c| format!("col {c}")).collect(),
            rows: (0..rows)
                .map(|r| {
                    (0..columns)
                        .map(|c| format!("{}", r * columns + c))
                        .collect()
                })
                .collect(),
        }
    }

    fn chart() -> Block {
        let series = vec![plot::LineSeries {
            name: "agent".into(),
            points: vec![(0.0, 1.0), (1.0, 2.0)],
            err: None,
        }];
        Block::Svg(plot::lines("CV% against θ", "θ [-]", "CV [%]", &series, &[]).unwrap())
    }

    fn measure() -> Measure<'static> {
        Measure::new(fonts().expect("a font is installed")).unwrap()
    }

    #[test]
    fn output_is_a_pdf_with_embedded_fonts() {
        let pdf = render_pdf(&[
            Block::Title("Report".into()),
            Block::Paragraph("θ ± 5 % ≤ 1".into()),
        ])
        .unwrap();
        assert!(pdf.starts_with(b"%PDF-"));
        assert!(pdf.ends_with(b"%%EOF\n") || pdf.ends_with(b"%%EOF"));
        let text = String::from_utf8_lossy(&pdf);
        assert!(
            text.contains("/Subtype /Type0"),
            "fonts are embedded as real text"
        );
        if fonts().unwrap().family == PREFERRED_FAMILY {
            assert!(text
                .lines()
                .any(|line| line.trim_end().ends_with("+DejaVuSans")));
            assert!(text.contains("+DejaVuSans-Bold"));
        }
    }

    #[test]
    fn title_and_small_table_fit_on_one_page() {
        let pdf = render_pdf(&[Block::Title("Sweep".into()), table(5, 4)]).unwrap();
        assert_eq!(page_count(&pdf), 1);
    }

    #[test]
    fn page_break_and_chart_make_a_second_page() {
        let blocks = [
            Block::Title("Sweep".into()),
            table(5, 4),
            Block::PageBreak,
            chart(),
        ];
        assert_eq!(page_count(&render_pdf(&blocks).unwrap()), 2);
    }

    #[test]
    fn repeated_and_leading_page_breaks_add_no_blank_pages() {
        let blocks = [
            Block::PageBreak,
            Block::Paragraph("a".into()),
            Block::PageBreak,
            Block::PageBreak,
            Block::Paragraph("b".into()),
            Block::PageBreak,
        ];
        assert_eq!(page_count(&render_pdf(&blocks).unwrap()), 2);
    }

    #[test]
    fn empty_document_has_one_page() {
        assert_eq!(page_count(&render_pdf(&[]).unwrap()), 1);
    }

    #[test]
    fn long_table_spills_over_pages_with_repeated_header() {
        // One-line rows at 9 pt: 9·4/3 line + 2·3 padding = 18 pt; the header
        // is the same. The body is 841.89 − 2·56.69 = 728.51 pt, so a page
        // holds ⌊(728.51 − 18) / 18⌋ = 39 rows and 200 rows need ⌈200/39⌉ = 6.
        let layout = TableLayout::new(
            &measure(),
            &["a".into(), "b".into()],
            &[vec!["1".into(), "2".into()]],
        );
        assert_eq!(layout.rows[0].height, 18.0);
        assert_eq!(
            ((BODY_HEIGHT - layout.header_height()) / 18.0).floor(),
            39.0
        );
        let pdf = render_pdf(&[table(200, 5)]).unwrap();
        assert_eq!(page_count(&pdf), 6);
    }

    #[test]
    fn chart_that_does_not_fit_moves_to_next_page() {
        // 30 rows + header = 558 pt; the 800×480 chart scaled to the text
        // width is 289 pt tall, more than the 170 pt left.
        assert_eq!(
            page_count(&render_pdf(&[table(30, 3), chart()]).unwrap()),
            2
        );
        assert_eq!(
            page_count(&render_pdf(&[table(10, 3), chart()]).unwrap()),
            1
        );
    }

    #[test]
    fn heading_moves_to_the_page_of_the_chart_it_introduces() {
        let blocks = [table(30, 3), Block::Heading("Results".into()), chart()];
        let fonts = fonts().unwrap();
        let options = usvg_options(fonts);
        let Block::Svg(svg) = &blocks[2] else {
            unreachable!()
        };
        let tree = usvg::Tree::from_str(svg, &options).unwrap();
        let charts = [ConvertedSvg::new(&tree, "chart").unwrap()];
        let mut flow = Flow::new(&fonts.family);
        flow.layout(&PreparedBlock::prepare(&measure(), &blocks, &charts));
        let pages = flow.finish_with_page_numbers();
        assert_eq!(pages.len(), 2);
        assert!(!pages[0].bold_layer.contains("Results"));
        assert!(pages[1].bold_layer.contains("Results"));
        assert_eq!(pages[1].charts.len(), 1);
    }

    #[test]
    fn tall_svg_is_scaled_to_fit_one_page() {
        let tall = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="1000"><rect width="100" height="1000" fill="red"/></svg>"#;
        let pdf = render_pdf(&[Block::Svg(tall.into())]).unwrap();
        assert_eq!(page_count(&pdf), 1);
    }

    #[test]
    fn wide_table_shrinks_font_to_fit_width() {
        let header: Vec<String> = (0..12)
            .map(|c| format!("a fairly long column title {c}"))
            .collect();
        let rows = vec![header.clone(); 3];
        let layout = TableLayout::new(&measure(), &header, &rows);
        assert!(layout.font_size < TABLE_FONT_SIZE);
        assert!(layout.font_size >= MIN_TABLE_FONT_SIZE);
        assert!(
            layout.width() <= TEXT_WIDTH + 1e-9,
            "width {}",
            layout.width()
        );
        assert!(
            layout.rows[0].cells[0].len() > 1,
            "cells wrap once the font is at its minimum"
        );
    }

    #[test]
    fn narrow_table_keeps_natural_widths_and_right_aligns_numbers() {
        let layout = TableLayout::new(
            &measure(),
            &["layout".into(), "CV %".into()],
            &[
                vec!["7b1p".into(), "12.5 ± 0.3".into()],
                vec!["8b1p".into(), "".into()],
            ],
        );
        assert_eq!(layout.font_size, TABLE_FONT_SIZE);
        assert!(layout.width() < TEXT_WIDTH / 2.0);
        assert_eq!(layout.right_aligned, [false, true]);
    }

    #[test]
    fn fit_columns_keeps_narrow_columns() {
        assert_eq!(
            fit_columns(vec![10.0, 100.0, 100.0], 110.0),
            [10.0, 50.0, 50.0]
        );
        assert_eq!(fit_columns(vec![10.0, 20.0], 100.0), [10.0, 20.0]);
    }

    #[test]
    fn wrap_breaks_words_and_long_tokens() {
        let m = measure();
        let lines = m.wrap(
            "alpha beta gamma",
            m.width("alpha beta", 10.0, Weight::Regular),
            10.0,
            Weight::Regular,
        );
        assert_eq!(lines, ["alpha beta", "gamma"]);
        let pieces = m.wrap(
            "abcdefghij",
            m.width("abc", 10.0, Weight::Regular),
            10.0,
            Weight::Regular,
        );
        assert_eq!(pieces, ["abc", "def", "ghi", "j"]);
        assert_eq!(m.wrap("", 50.0, 10.0, Weight::Regular), [""]);
    }

    #[test]
    fn overly_tall_row_is_truncated_to_fit_a_page() {
        let long_cell = "word ".repeat(5000);
        let pdf = render_pdf(&[Block::Table {
            header: vec!["h".into()],
            rows: vec![vec![long_cell]],
        }])
        .unwrap();
        assert_eq!(page_count(&pdf), 1);
    }

    #[test]
    fn pdf_is_deterministic() {
        let blocks = [
            Block::Title("Sweep θ".into()),
            Block::Heading("Results".into()),
            Block::Paragraph("CV ≤ 5 % ± 1".into()),
            table(60, 4),
            chart(),
        ];
        let first = render_pdf(&blocks).unwrap();
        for _ in 0..3 {
            assert!(
                render_pdf(&blocks).unwrap() == first,
                "PDF bytes differ between runs"
            );
        }
    }

    #[test]
    fn invalid_svg_is_an_error() {
        let error =
            render_pdf(&[Block::Paragraph("x".into()), Block::Svg("<not svg".into())]).unwrap_err();
        assert!(error.to_string().contains("block 1"), "{error}");
    }

    #[test]
    fn degenerate_blocks_do_not_panic() {
        let blocks = [
            Block::Table {
                header: vec![],
                rows: vec![],
            },
            Block::Table {
                header: vec![],
                rows: vec![vec!["only body".into()], vec![]],
            },
            Block::Table {
                header: (0..80).map(|c| c.to_string()).collect(),
                rows: vec![],
            },
            Block::Paragraph(String::new()),
            Block::Paragraph("control\u{0}chars & <markup>".into()),
            Block::Heading("x".repeat(2000)),
        ];
        assert!(page_count(&render_pdf(&blocks).unwrap()) >= 1);
    }

    #[test]
    fn page_count_ignores_page_tree() {
        assert_eq!(
            page_count(b"<< /Type /Pages >> << /Type /Page >> << /Type /Page/X >>"),
            2
        );
    }
}

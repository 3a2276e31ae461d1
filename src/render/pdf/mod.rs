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

mod assemble;
mod flow;
mod fonts;
mod measure;
mod table;
#[cfg(test)]
mod tests;

use svg2pdf::usvg;

use assemble::{assemble, ConvertedSvg};
use flow::{Flow, PreparedBlock};
use fonts::{fonts, usvg_options};
use measure::Measure;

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
    /// A complete SVG document (e.g. from [`super::chart`]), scaled to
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

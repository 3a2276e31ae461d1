//! Text width and word wrap, measured with the faces the PDF embeds.

use super::fonts::{FaceBytes, FontSet};
use super::{PdfError, Weight};

/// Text measured this close to a limit still fits: column widths are
/// computed from the same measurements, and float rounding must not wrap
/// the widest cell of a column.
const WIDTH_TOLERANCE: f64 = 1e-6;

/// Advance-width text measurement with the faces that svg2pdf embeds.
/// Kerning is ignored, which errs on the wide side for DejaVu Sans.
pub(super) struct Measure<'f> {
    regular: ttf_parser::Face<'f>,
    bold: ttf_parser::Face<'f>,
}

impl<'f> Measure<'f> {
    pub(super) fn new(fonts: &'f FontSet) -> Result<Self, PdfError> {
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

    pub(super) fn width(&self, text: &str, size: f64, weight: Weight) -> f64 {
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
    pub(super) fn wrap(
        &self,
        text: &str,
        max_width: f64,
        size: f64,
        weight: Weight,
    ) -> Vec<String> {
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

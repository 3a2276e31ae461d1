//! The labels of reference lines, in a strip right of the plot area: plain
//! text level with its line, so that no label covers a point or a tick; wrapped
//! to the strip, which is as wide as its widest line, so that none is cut;
//! moved apart where two lines are close.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::draw::{estimated_width_px, text_style, wrap};
use super::{PlotArea, REFERENCE_COLOR};

/// Pixels between the plot's right edge and a label.
const GAP_PX: i32 = 6;
/// Pixels kept free right of the widest label.
const END_PX: u32 = 4;
/// Pixels between two labels moved apart.
const SPACING_PX: i32 = 2;
const LINE_EM: f64 = 1.2;

/// How one chart sets the labels of its reference lines.
#[derive(Debug, Clone, Copy)]
pub(super) struct MarginLabels {
    /// Font size in SVG pixels.
    pub(super) px: f64,
    /// The widest a line of a label may be.
    pub(super) max_width_px: f64,
}

impl MarginLabels {
    fn lines(self, label: &str) -> Vec<String> {
        wrap(label, self.px, self.max_width_px)
    }

    fn line_height(self) -> i32 {
        (self.px * LINE_EM).round() as i32
    }

    /// The width of the strip right of the plot: its widest label line and
    /// the gaps either side, at least `min_px` (the margin without labels).
    pub(super) fn strip_width<'a>(
        self,
        labels: impl IntoIterator<Item = &'a str>,
        min_px: u32,
    ) -> u32 {
        let widest = labels
            .into_iter()
            .flat_map(|label| self.lines(label))
            .map(|line| estimated_width_px(line.chars().count(), self.px))
            .fold(0.0, f64::max);
        if widest == 0.0 {
            return min_px;
        }
        (widest.ceil() as u32 + GAP_PX as u32 + END_PX).max(min_px)
    }

    /// Draws each finite reference's label on `root` (whose origin is the
    /// SVG's) right of `plot`, centred on its line where the neighbours
    /// leave room, with a short leader where it had to move off the line.
    pub(super) fn draw(
        self,
        root: &DrawingArea<SVGBackend<'_>, Shift>,
        plot: &PlotArea<'_>,
        references: &[(String, f64)],
    ) -> anyhow::Result<()> {
        let (x_pixels, y_pixels) = plot.get_pixel_range();
        let x_any = plot.get_x_range().start;
        let line_height = self.line_height();
        let mut blocks: Vec<(i32, Vec<String>)> = references
            .iter()
            .filter(|(label, y)| y.is_finite() && !label.trim().is_empty())
            .map(|(label, y)| (plot.map_coordinate(&(x_any, *y)).1, self.lines(label)))
            .collect();
        blocks.sort_by_key(|(y, _)| *y);
        let heights: Vec<i32> = blocks
            .iter()
            .map(|(_, lines)| lines.len() as i32 * line_height)
            .collect();
        let tops = spread(
            &blocks.iter().map(|(y, _)| *y).collect::<Vec<_>>(),
            &heights,
            (
                y_pixels.start - line_height / 2,
                y_pixels.end + line_height / 2,
            ),
        );
        let x = x_pixels.end + GAP_PX;
        let style = text_style(self.px)
            .color(&REFERENCE_COLOR)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (((line_y, lines), top), height) in blocks.iter().zip(&tops).zip(&heights) {
            if *line_y < *top || *line_y > top + height {
                let reached = (*line_y).clamp(*top, top + height);
                root.draw(&PathElement::new(
                    vec![(x_pixels.end, *line_y), (x - 2, reached)],
                    REFERENCE_COLOR.stroke_width(1),
                ))?;
            }
            for (k, line) in lines.iter().enumerate() {
                let y = top + k as i32 * line_height + line_height / 2;
                root.draw(&Text::new(line.clone(), (x, y), style.clone()))?;
            }
        }
        Ok(())
    }
}

/// Tops of blocks `heights` tall, sorted by their wished centres
/// `centres`, moved as little as keeps them apart and within `bounds`
/// (as far as they fit).
pub(super) fn spread(centres: &[i32], heights: &[i32], (upper, lower): (i32, i32)) -> Vec<i32> {
    let mut tops: Vec<i32> = centres
        .iter()
        .zip(heights)
        .map(|(c, h)| c - h / 2)
        .collect();
    for i in 0..tops.len() {
        let floor = match i {
            0 => upper,
            _ => tops[i - 1] + heights[i - 1] + SPACING_PX,
        };
        tops[i] = tops[i].max(floor);
    }
    for i in (0..tops.len()).rev() {
        let ceiling = match tops.get(i + 1) {
            None => lower - heights[i],
            Some(next) => next - heights[i] - SPACING_PX,
        };
        tops[i] = tops[i].min(ceiling).max(upper);
    }
    tops
}

//! Drawing primitives shared by the chart kinds: text, markers, error bars,
//! series lines, reference lines, the mesh and the title.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axis::Axis;
use super::{
    LineSeries, PlotArea, AVG_CHAR_EM, AXIS_COLOR, FONT, GRID_COLOR, LINE_WIDTH, MARKER_RADIUS,
    PALETTE, PLOTTERS_FONT_SCALE, REFERENCE_LINE_COLORS, TEXT_COLOR, TICK_PX, TITLE_PX,
};

pub(super) fn text_style(svg_px: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, svg_px * PLOTTERS_FONT_SCALE).into_font()).color(&TEXT_COLOR)
}

pub(super) fn estimated_width_px(chars: usize, svg_px: f64) -> f64 {
    chars as f64 * svg_px * AVG_CHAR_EM
}

/// Largest font size (down to `min_px`) at which `chars` characters fit `width_px`.
pub(super) fn fit_font_px(chars: usize, width_px: f64, preferred_px: f64, min_px: f64) -> f64 {
    let needed = estimated_width_px(chars, preferred_px);
    if needed <= width_px || needed == 0.0 {
        preferred_px
    } else {
        (preferred_px * width_px / needed).max(min_px)
    }
}

pub(super) fn series_color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// The stroke of a series' line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Dash {
    Solid,
    Dashed,
    Dotted,
}

impl Dash {
    /// Dash and gap lengths in pixels; `None` for a solid line.
    fn pattern(self) -> Option<(i32, i32)> {
        match self {
            Dash::Solid => None,
            Dash::Dashed => Some((9, 5)),
            Dash::Dotted => Some((2, 4)),
        }
    }
}

/// Every run through the palette takes the next dash pattern, so that
/// colour and dash together tell up to 27 series apart.
pub(super) fn series_dash(index: usize) -> Dash {
    [Dash::Solid, Dash::Dashed, Dash::Dotted][(index / PALETTE.len()) % 3]
}

/// A series' line through `points` in its colour and dash pattern.
pub(super) fn draw_series_path<CT>(
    area: &DrawingArea<SVGBackend<'_>, CT>,
    points: Vec<CT::From>,
    index: usize,
) -> anyhow::Result<()>
where
    CT: CoordTranslate,
    CT::From: Clone + 'static,
{
    let style = series_color(index).stroke_width(LINE_WIDTH);
    match series_dash(index).pattern() {
        None => area.draw(&PathElement::new(points, style))?,
        Some((dash, gap)) => {
            for piece in DashedLineSeries::new(points, dash, gap, style) {
                area.draw(&piece)?;
            }
        }
    }
    Ok(())
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
}

/// Marker shapes cycle independently of colours so that series stay
/// distinguishable in greyscale print.
pub(super) fn series_marker(index: usize) -> Marker {
    [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
    ][index % 4]
}

pub(super) fn draw_marker<CT>(
    area: &DrawingArea<SVGBackend<'_>, CT>,
    at: CT::From,
    marker: Marker,
    color: RGBColor,
) -> anyhow::Result<()>
where
    CT: CoordTranslate,
{
    let r = MARKER_RADIUS;
    let style = color.filled();
    match marker {
        Marker::Circle => area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), r, style)))?,
        Marker::Square => {
            area.draw(&(EmptyElement::at(at) + Rectangle::new([(-r, -r), (r, r)], style)))?
        }
        Marker::Triangle => {
            area.draw(&(EmptyElement::at(at) + TriangleMarker::new((0, 0), r + 1, style)))?
        }
        Marker::Diamond => area.draw(
            &(EmptyElement::at(at)
                + Polygon::new(
                    vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
                    style,
                )),
        )?,
    }
    Ok(())
}

/// Whisker from `lo` to `hi` at `x` with caps `cap_px` wide on each side.
pub(super) fn draw_error_bar(
    plot: &PlotArea<'_>,
    x: f64,
    lo: f64,
    hi: f64,
    cap_px: i32,
    color: RGBColor,
) -> anyhow::Result<()> {
    let style = color.stroke_width(1);
    plot.draw(&PathElement::new(vec![(x, lo), (x, hi)], style))?;
    for end in [lo, hi] {
        plot.draw(
            &(EmptyElement::at((x, end))
                + PathElement::new(vec![(-cap_px, 0), (cap_px, 0)], style)),
        )?;
    }
    Ok(())
}

pub(super) fn draw_line_series(
    plot: &PlotArea<'_>,
    line: &LineSeries,
    style_index: usize,
    cap_px: i32,
) -> anyhow::Result<()> {
    let color = series_color(style_index);
    let drawable = |(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
    for run in line.points.split(|p| !drawable(p)).filter(|r| r.len() > 1) {
        draw_series_path(plot, run.to_vec(), style_index)?;
    }
    for (index, (x, _)) in line.drawn_points() {
        if let Some((lo, hi)) = line.error_bounds(index) {
            draw_error_bar(plot, x, lo, hi, cap_px, color)?;
        }
    }
    if line.is_marked() {
        for (_, point) in line.drawn_points() {
            draw_marker(plot, point, series_marker(style_index), color)?;
        }
    }
    Ok(())
}

fn reference_color(index: usize) -> RGBColor {
    REFERENCE_LINE_COLORS[index % REFERENCE_LINE_COLORS.len()]
}

/// A dashed horizontal line at `y`; its label is drawn by
/// [`draw_reference_label`] once the series are drawn.
pub(super) fn draw_reference_line(
    plot: &PlotArea<'_>,
    x_axis: &Axis,
    y: f64,
    index: usize,
) -> anyhow::Result<()> {
    if !y.is_finite() {
        return Ok(());
    }
    let color = reference_color(index);
    let dashes = DashedLineSeries::new(
        vec![(x_axis.lo, y), (x_axis.hi, y)],
        8,
        5,
        color.stroke_width(1),
    );
    for dash in dashes {
        plot.draw(&dash)?;
    }
    Ok(())
}

/// A reference line's label just above it, on a white ground drawn over
/// the series so that no line runs through the text.
pub(super) fn draw_reference_label(
    plot: &PlotArea<'_>,
    x_axis: &Axis,
    label: &str,
    y: f64,
    index: usize,
) -> anyhow::Result<()> {
    const LABEL_PX: f64 = 12.0;
    if !y.is_finite() {
        return Ok(());
    }
    let color = reference_color(index);
    let width = estimated_width_px(label.chars().count(), LABEL_PX) as i32;
    // Alternating ends keeps labels of nearby lines apart.
    let (x, h_pos, dx, left, right) = if index.is_multiple_of(2) {
        (x_axis.hi, HPos::Right, -6, -8 - width, -4)
    } else {
        (x_axis.lo, HPos::Left, 6, 4, 8 + width)
    };
    plot.draw(
        &(EmptyElement::at((x, y))
            + Rectangle::new(
                [(left, -4 - LABEL_PX as i32 - 2), (right, -3)],
                WHITE.filled(),
            )
            + Text::new(
                label.to_string(),
                (dx, -4),
                text_style(LABEL_PX)
                    .color(&color)
                    .pos(Pos::new(h_pos, VPos::Bottom)),
            )),
    )?;
    Ok(())
}

pub(super) fn draw_mesh(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<Axis, Axis>>,
    x_axis: &Axis,
    y_axis: &Axis,
    x_label: &str,
    y_label: &str,
    tick_px: f64,
    desc_px: f64,
) -> anyhow::Result<()> {
    let x_format = |v: &f64| x_axis.format(*v);
    let y_format = |v: &f64| y_axis.format(*v);
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(GRID_COLOR)
        .axis_style(AXIS_COLOR)
        .label_style(text_style(tick_px))
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format);
    if !x_label.is_empty() || !y_label.is_empty() {
        mesh.axis_desc_style(text_style(desc_px))
            .x_desc(x_label)
            .y_desc(y_label);
    }
    mesh.draw()?;
    Ok(())
}

pub(super) fn draw_no_data(plot: &PlotArea<'_>) -> anyhow::Result<()> {
    let (width, height) = plot.dim_in_pixel();
    let (x_range, y_range) = (plot.get_x_range(), plot.get_y_range());
    let center = (
        (x_range.start + x_range.end) / 2.0,
        (y_range.start + y_range.end) / 2.0,
    );
    if width > 0 && height > 0 {
        plot.draw(&Text::new(
            "No data",
            center,
            text_style(TICK_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    Ok(())
}

pub(super) fn title_height() -> u32 {
    (TITLE_PX * 2.0) as u32
}

/// Draws the title centred at the top and returns the area below it.
pub(super) fn draw_title<'a>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
    title: &str,
) -> anyhow::Result<DrawingArea<SVGBackend<'a>, Shift>> {
    let (width, _) = root.dim_in_pixel();
    let px = fit_font_px(title.chars().count(), width as f64 - 24.0, TITLE_PX, 9.0);
    root.draw(&Text::new(
        title.to_string(),
        (width as i32 / 2, (title_height() / 2) as i32),
        text_style(px).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(root.split_vertically(title_height()).1)
}

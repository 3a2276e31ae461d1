//! Drawing primitives shared by the chart kinds: text, markers, error bars,
//! series lines, reference lines, the mesh and the title.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axis::Axis;
use super::{
    LineSeries, PlotArea, AVG_CHAR_EM, AXIS_COLOR, CONTEXT_COLOR, FONT, GRID_COLOR, LINE_WIDTH,
    MARKER_RADIUS, PALETTE, PLOTTERS_FONT_SCALE, REFERENCE_COLOR, TEXT_COLOR, TICK_PX, TITLE_PX,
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

/// `text` in lines no wider than `width_px` at `svg_px`, broken at spaces
/// (not at no-break spaces), never right after a lone sign such as `≤`, which
/// stays with what it qualifies; a word too long for a line is cut with an
/// ellipsis, so that no line is wider than asked.
pub(super) fn wrap(text: &str, svg_px: f64, width_px: f64) -> Vec<String> {
    let fits = |line: &str| estimated_width_px(line.chars().count(), svg_px) <= width_px;
    let mut words: Vec<String> = Vec::new();
    let mut sign: Option<&str> = None;
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let lone_sign = word.chars().count() == 1 && !word.chars().all(char::is_alphanumeric);
        match sign.take() {
            Some(s) => words.push(format!("{s} {word}")),
            None if lone_sign => sign = Some(word),
            None => words.push(word.to_string()),
        }
    }
    words.extend(sign.map(str::to_string));
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in words {
        let joined = if line.is_empty() {
            word.clone()
        } else {
            format!("{line} {word}")
        };
        if fits(&joined) || line.is_empty() {
            line = joined;
        } else {
            lines.push(std::mem::replace(&mut line, word));
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    for line in &mut lines {
        if !fits(line) {
            let keep = (width_px / (svg_px * AVG_CHAR_EM)).floor() as usize;
            let cut: String = line.chars().take(keep.saturating_sub(1)).collect();
            *line = format!("{cut}…");
        }
    }
    lines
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

/// A marker in `color`; a hollow one (white inside) stands for a point
/// beyond the axis, drawn on its edge.
pub(super) fn draw_marker<CT>(
    area: &DrawingArea<SVGBackend<'_>, CT>,
    at: CT::From,
    marker: Marker,
    color: RGBColor,
    hollow: bool,
) -> anyhow::Result<()>
where
    CT: CoordTranslate,
    CT::From: Clone,
{
    draw_marker_shape(area, at.clone(), marker, color, MARKER_RADIUS)?;
    if hollow {
        draw_marker_shape(area, at, marker, WHITE, MARKER_RADIUS - 2)?;
    }
    Ok(())
}

fn draw_marker_shape<CT>(
    area: &DrawingArea<SVGBackend<'_>, CT>,
    at: CT::From,
    marker: Marker,
    color: RGBColor,
    r: i32,
) -> anyhow::Result<()>
where
    CT: CoordTranslate,
{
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

/// Whisker from `lo` to `hi` at `x` with caps `cap_px` wide on each side,
/// cut at the ends of `y_axis`; a cut end has no cap, as the interval goes on.
pub(super) fn draw_error_bar(
    plot: &PlotArea<'_>,
    x: f64,
    (lo, hi): (f64, f64),
    y_axis: &Axis,
    cap_px: i32,
    color: RGBColor,
) -> anyhow::Result<()> {
    if hi < y_axis.lo || lo > y_axis.hi {
        return Ok(());
    }
    let style = color.stroke_width(1);
    let (shown_lo, shown_hi) = (lo.max(y_axis.lo), hi.min(y_axis.hi));
    plot.draw(&PathElement::new(vec![(x, shown_lo), (x, shown_hi)], style))?;
    for (end, shown) in [(lo, shown_lo), (hi, shown_hi)] {
        if end == shown {
            plot.draw(
                &(EmptyElement::at((x, end))
                    + PathElement::new(vec![(-cap_px, 0), (cap_px, 0)], style)),
            )?;
        }
    }
    Ok(())
}

/// A series' line, error bars and markers; points beyond `y_axis` get a
/// hollow marker on its edge and the line leaves the plot at its true slope.
pub(super) fn draw_line_series(
    plot: &PlotArea<'_>,
    line: &LineSeries,
    style_index: usize,
    y_axis: &Axis,
    cap_px: i32,
) -> anyhow::Result<()> {
    let color = series_color(style_index);
    let drawable = |(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
    for run in line.points.split(|p| !drawable(p)).filter(|r| r.len() > 1) {
        for piece in clip_to_band(run, y_axis.lo, y_axis.hi) {
            draw_series_path(plot, piece, style_index)?;
        }
    }
    for (index, (x, _)) in line.drawn_points() {
        if let Some(bounds) = line.error_bounds(index) {
            draw_error_bar(plot, x, bounds, y_axis, cap_px, color)?;
        }
    }
    if line.is_marked() {
        for (_, (x, y)) in line.drawn_points() {
            let shown = y.clamp(y_axis.lo, y_axis.hi);
            let marker = series_marker(style_index);
            draw_marker(plot, (x, shown), marker, color, shown != y)?;
        }
    }
    Ok(())
}

/// Thin grey lines beneath the series, for what the chart shows only as
/// background (e.g. the containers a trace does not pick out).
pub(super) fn draw_context_line(
    plot: &PlotArea<'_>,
    points: &[(f64, f64)],
    y_axis: &Axis,
) -> anyhow::Result<()> {
    let drawable = |(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
    for run in points.split(|p| !drawable(p)).filter(|r| r.len() > 1) {
        for piece in clip_to_band(run, y_axis.lo, y_axis.hi) {
            plot.draw(&PathElement::new(piece, CONTEXT_COLOR.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// The pieces of the polyline through `points` that lie within `lo..=hi`
/// in y, cut where it crosses a bound: plotters would move a point beyond
/// the plot onto its edge, bending the line towards it.
pub(super) fn clip_to_band(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = Vec::new();
    let mut piece: Vec<(f64, f64)> = Vec::new();
    for pair in points.windows(2) {
        match clip_segment(pair[0], pair[1], lo, hi) {
            Some((from, to)) => {
                if piece.last() != Some(&from) {
                    if piece.len() > 1 {
                        pieces.push(std::mem::take(&mut piece));
                    }
                    piece = vec![from];
                }
                piece.push(to);
            }
            None => {
                if piece.len() > 1 {
                    pieces.push(std::mem::take(&mut piece));
                }
                piece.clear();
            }
        }
    }
    if piece.len() > 1 {
        pieces.push(piece);
    }
    pieces
}

/// The part of the segment `p`–`q` within `lo..=hi` in y; its ends are `p`
/// and `q` themselves where they lie inside, so that pieces join exactly.
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    lo: f64,
    hi: f64,
) -> Option<((f64, f64), (f64, f64))> {
    let dy = q.1 - p.1;
    let (enter, exit) = if dy == 0.0 {
        if p.1 < lo || p.1 > hi {
            return None;
        }
        (0.0, 1.0)
    } else {
        let (a, b) = ((lo - p.1) / dy, (hi - p.1) / dy);
        (a.min(b).max(0.0), a.max(b).min(1.0))
    };
    if enter > exit {
        return None;
    }
    let at = |t: f64| {
        if t <= 0.0 {
            p
        } else if t >= 1.0 {
            q
        } else {
            (p.0 + t * (q.0 - p.0), p.1 + t * dy)
        }
    };
    Some((at(enter), at(exit)))
}

/// A dashed horizontal line at `y` across the plot; its label goes in the
/// margin ([`super::margin`]).
pub(super) fn draw_reference_line(
    plot: &PlotArea<'_>,
    x_axis: &Axis,
    y: f64,
) -> anyhow::Result<()> {
    if !y.is_finite() {
        return Ok(());
    }
    let dashes = DashedLineSeries::new(
        vec![(x_axis.lo, y), (x_axis.hi, y)],
        8,
        5,
        REFERENCE_COLOR.stroke_width(1),
    );
    for dash in dashes {
        plot.draw(&dash)?;
    }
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

/// A chart's title in lines of one size, whatever its length.
fn title_lines(title: &str, width: u32) -> Vec<String> {
    wrap(title, TITLE_PX, width as f64 - 24.0)
}

fn title_line_height() -> u32 {
    (TITLE_PX * 1.25).round() as u32
}

/// The height of the strip the title of a chart `width` wide takes.
pub(super) fn title_height(title: &str, width: u32) -> u32 {
    let lines = title_lines(title, width).len().max(1) as u32;
    lines * title_line_height() + TITLE_PX as u32
}

/// Draws the title centred at the top and returns the area below it.
pub(super) fn draw_title<'a>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
    title: &str,
) -> anyhow::Result<DrawingArea<SVGBackend<'a>, Shift>> {
    let (width, _) = root.dim_in_pixel();
    let line_height = title_line_height();
    let top = TITLE_PX as u32 / 2;
    for (k, line) in title_lines(title, width).into_iter().enumerate() {
        root.draw(&Text::new(
            line,
            (
                width as i32 / 2,
                (top + k as u32 * line_height + line_height / 2) as i32,
            ),
            text_style(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    Ok(root.split_vertically(title_height(title, width)).1)
}

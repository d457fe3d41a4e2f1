//! Rendering a map on a plotters backend: title, cells, axes, resonance lines, and the side
//! panel (colour bar or category legend, the grey cells, the line legend).

use super::axis::MapAxis;
use super::{Cell, MapData};
use crate::export::figure::{self, DrawResult, FONT_FAMILY};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Picture size in pixels (PNG and SVG).
pub(super) const SIZE: (u32, u32) = (1100, 760);

/// Height of the title block.
const HEAD_H: u32 = 78;
/// Width of the side panel.
const SIDE_W: u32 = 270;
/// Plot margins and the x label area (the side panel lines up with them).
const TOP: u32 = 30;
const BOTTOM: u32 = 10;
const X_AREA: u32 = 60;

type MapChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<MapAxis, MapAxis>>;

/// The map's axes with their ticks fitted to a plot area of `(w, h)` pixels (nvh, issue 25).
pub(super) fn fitted_axes(m: &MapData, (w, h): (u32, u32), right: u32) -> (MapAxis, MapAxis) {
    let xp = w as i32 - 10 - right as i32 - 80;
    let yp = h as i32 - (TOP + BOTTOM + X_AREA) as i32;
    (m.x.coord().fitted(xp, true), m.y.coord().fitted(yp, false))
}

/// The plot area of a map of [`SIZE`] (below the header, left of the side panel).
#[cfg(test)]
pub(super) fn plot_size() -> (u32, u32) {
    (SIZE.0 - SIDE_W, SIZE.1 - HEAD_H)
}

/// Draws the whole map on `root`.
pub(super) fn render<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, m: &MapData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(HEAD_H);
    draw_header(&head, m, w)?;
    let (plot, side) = body.split_horizontally(w - SIDE_W);
    let margin_right = if m.lines.iter().any(|l| !l.on_x) {
        60
    } else {
        20
    };
    // nvh (issue 25): ticks fitted to the plot's pixels (no two labels overlap).
    let (xa, ya) = fitted_axes(m, plot.dim_in_pixel(), margin_right);
    let build = |top: u32, right: u32| {
        ChartBuilder::on(&plot)
            .margin_top(top)
            .margin_bottom(BOTTOM)
            .margin_left(10)
            .margin_right(right)
            .x_label_area_size(X_AREA)
            .y_label_area_size(80)
            .build_cartesian_2d(xa.clone(), ya.clone())
    };
    let (top, right) = if m.modes_legend.is_some() {
        // With modes: labels moved apart, and the margins they then need (the top margin does
        // not move x, so the rows found here hold for the chart built with it).
        let right = label_right_margin(&plot, m)?;
        let shifts = label_shifts(&build(TOP, right)?, &plot, m)?;
        let up = m
            .lines
            .iter()
            .zip(&shifts)
            .filter(|(l, _)| l.on_x)
            .map(|(_, s)| -s.1)
            .max()
            .unwrap_or(0);
        (TOP + up.max(0) as u32, right)
    } else {
        (TOP, margin_right)
    };
    let mut chart = build(top, right)?;
    let places = match m.modes_legend {
        Some(_) => Some(label_shifts(&chart, &plot, m)?),
        None => None,
    };
    draw_cells(&mut chart, m)?;
    draw_axes(&mut chart, m)?;
    draw_resonance_lines(&mut chart, &plot, m, places.as_deref())?;
    draw_side_panel(&side, m)?;
    root.present()?;
    Ok(())
}

fn draw_header<DB: DrawingBackend>(head: &DrawingArea<DB, Shift>, m: &MapData, w: u32) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let center = Pos::new(HPos::Center, VPos::Top);
    head.draw(&Text::new(
        m.title.clone(),
        (w as i32 / 2, 12),
        (FONT_FAMILY, 24).into_font().color(&BLACK).pos(center),
    ))?;
    head.draw(&Text::new(
        m.subtitle.clone(),
        (w as i32 / 2, 46),
        (FONT_FAMILY, 16)
            .into_font()
            .color(&BLACK.mix(0.75))
            .pos(center),
    ))?;
    Ok(())
}

/// The colour of a cell.
pub(super) fn cell_color(m: &MapData, c: &Cell) -> RGBColor {
    match c {
        Cell::NoData => figure::NO_DATA,
        Cell::Diverged => figure::DIVERGED,
        Cell::Num(v) => figure::viridis((v - m.color.0) / (m.color.1 - m.color.0)),
        Cell::Cat(i) => m.categories[*i].color,
    }
}

/// The cells, merging horizontal runs of one colour into one rectangle.
fn draw_cells<DB: DrawingBackend>(chart: &mut MapChart<'_, DB>, m: &MapData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let nx = m.nx();
    let mut rects = Vec::new();
    for j in 0..m.y.values.len() {
        let row = &m.cells[j * nx..(j + 1) * nx];
        let mut i0 = 0;
        while i0 < nx {
            let col = cell_color(m, &row[i0]);
            let mut i1 = i0 + 1;
            while i1 < nx && cell_color(m, &row[i1]) == col {
                i1 += 1;
            }
            rects.push(Rectangle::new(
                [
                    (m.x.edges[i0], m.y.edges[j]),
                    (m.x.edges[i1], m.y.edges[j + 1]),
                ],
                col.filled(),
            ));
            i0 = i1;
        }
    }
    chart.draw_series(rects)?;
    Ok(())
}

/// Ticks, axis labels with units, and a frame.
fn draw_axes<DB: DrawingBackend>(chart: &mut MapChart<'_, DB>, m: &MapData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(m.x_label.clone())
        .y_desc(m.y_label.clone())
        .x_labels(10)
        .y_labels(10)
        .label_style((FONT_FAMILY, 15))
        .axis_desc_style((FONT_FAMILY, 18))
        .draw()?;
    let (xr, yr) = (m.x.range(), m.y.range());
    chart.draw_series(std::iter::once(Rectangle::new(
        [(xr.start, yr.start), (xr.end, yr.end)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

/// Height of a row of line labels.
const LABEL_ROW_H: i32 = 19;

/// A label's offset from its place at the line's end: (dx, dy) in pixels.
type LabelShift = (i32, i32);

/// The right margin that fits the labels of horizontal lines (at least the usual 60 px; 20 px
/// without them).
fn label_right_margin<DB: DrawingBackend>(
    plot: &DrawingArea<DB, Shift>,
    m: &MapData,
) -> Result<u32, DrawErr<DB>>
where
    DB::ErrorType: 'static,
{
    let mut right = 20;
    for l in m.lines.iter().filter(|l| !l.on_x) {
        let (w, _) = plot.estimate_text_size(&l.label, &label_font())?;
        right = right.max(60).max(w + 16);
    }
    Ok(right)
}

/// Where the line labels go when they are moved apart (maps with modes), as shifts from their
/// usual place: labels above vertical lines take rows upwards
/// ([`super::resonance::label_rows`]); labels right of horizontal lines are pushed down until
/// they clear the one above.
fn label_shifts<DB: DrawingBackend>(
    chart: &MapChart<'_, DB>,
    plot: &DrawingArea<DB, Shift>,
    m: &MapData,
) -> Result<Vec<LabelShift>, DrawErr<DB>>
where
    DB::ErrorType: 'static,
{
    let font = label_font();
    let mut spans = Vec::new();
    let mut vertical = Vec::new();
    for (i, l) in m.lines.iter().enumerate().filter(|(_, l)| l.on_x) {
        let (w, _) = plot.estimate_text_size(&l.label, &font)?;
        let (px, _) = chart.backend_coord(&label_anchor(l));
        let left = px - w as i32 / 2;
        spans.push((left, left + w as i32));
        vertical.push(i);
    }
    let mut shifts = vec![(0, 0); m.lines.len()];
    for (i, r) in vertical
        .into_iter()
        .zip(super::resonance::label_rows(&spans, 8))
    {
        shifts[i] = (0, -LABEL_ROW_H * r as i32);
    }
    let mut horizontal: Vec<(usize, i32)> = m
        .lines
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.on_x)
        .map(|(i, l)| (i, chart.backend_coord(&label_anchor(l)).1))
        .collect();
    horizontal.sort_by_key(|h| h.1);
    let mut last = i32::MIN;
    for (i, y) in horizontal {
        let at = y.max(last.saturating_add(LABEL_ROW_H));
        shifts[i] = (0, at - y);
        last = at;
    }
    Ok(shifts)
}

type DrawErr<DB> = plotters::drawing::DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>;

/// The font of the line labels.
fn label_font() -> TextStyle<'static> {
    (FONT_FAMILY, 16).into_font().color(&BLACK)
}

/// Where a line's label is anchored: its top (vertical lines) or right end (horizontal ones).
fn label_anchor(l: &super::resonance::ResLine) -> (f64, f64) {
    let points = l.segments.iter().flatten().copied();
    if l.on_x {
        points.max_by(|a, b| a.1.total_cmp(&b.1)).expect("segment")
    } else {
        points.max_by(|a, b| a.0.total_cmp(&b.0)).expect("segment")
    }
}

/// Resonance lines: a black dash under a white dash reads on every colour; the label at the
/// line's top (vertical lines) or right end (horizontal lines), shifted by `places` where given.
fn draw_resonance_lines<DB: DrawingBackend>(
    chart: &mut MapChart<'_, DB>,
    plot: &DrawingArea<DB, Shift>,
    m: &MapData,
    places: Option<&[LabelShift]>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (i, l) in m.lines.iter().enumerate() {
        for seg in &l.segments {
            for (color, width) in [(BLACK, 4), (WHITE, 2)] {
                chart.draw_series(DashedLineSeries::new(
                    seg.clone(),
                    9,
                    6,
                    color.stroke_width(width),
                ))?;
            }
        }
        let (px, py) = chart.backend_coord(&label_anchor(l));
        let (pt, pos) = if l.on_x {
            ((px, py - 4), Pos::new(HPos::Center, VPos::Bottom))
        } else {
            ((px + 6, py), Pos::new(HPos::Left, VPos::Center))
        };
        let (dx, dy) = places.map_or((0, 0), |p| p[i]);
        // backend_coord is in root pixels; `plot` is at the root's left edge below the header.
        let (ox, oy) = plot.get_base_pixel();
        plot.draw(&Text::new(
            l.label.clone(),
            (pt.0 - ox + dx, pt.1 - oy + dy),
            label_font().pos(pos),
        ))?;
    }
    Ok(())
}

/// Colour bar or category legend, then the grey cells and the line legend at the bottom.
fn draw_side_panel<DB: DrawingBackend>(side: &DrawingArea<DB, Shift>, m: &MapData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut greys: Vec<(RGBColor, &str)> = Vec::new();
    if m.cells.contains(&Cell::NoData) {
        greys.push((figure::NO_DATA, "no data"));
    }
    if m.cells.contains(&Cell::Diverged) {
        greys.push((figure::DIVERGED, "diverged (not converged)"));
    }
    let (_, side_h) = side.dim_in_pixel();
    let legend_h = match (m.lines.is_empty(), m.modes_legend.is_some()) {
        (true, _) => 0,
        (false, false) => 50,
        (false, true) => 70,
    };
    let lower_h = 28 * greys.len() as u32 + legend_h + 10;
    let (upper, lower) = side.split_vertically(side_h.saturating_sub(lower_h.max(BOTTOM + X_AREA)));
    if m.categories.is_empty() {
        draw_color_bar(&upper, m)?;
    } else {
        draw_category_legend(&upper, m)?;
    }
    let mut yy = 5;
    for (col, label) in &greys {
        swatch(&lower, 20, yy, *col, label)?;
        yy += 28;
    }
    if !m.lines.is_empty() {
        draw_line_legend(&lower, yy, m.modes_legend.as_deref())?;
    }
    Ok(())
}

fn draw_color_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, m: &MapData) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (vlo, vhi) = m.color;
    let mut bar = ChartBuilder::on(area)
        .margin_top(TOP)
        .margin_bottom(10)
        .margin_left(30)
        .margin_right(SIDE_W.saturating_sub(30 + 36 + 100))
        .set_label_area_size(LabelAreaPosition::Right, 100)
        .build_cartesian_2d(
            RangedCoordf64::from(0.0..1.0),
            // nvh (issue 25): round, distinct 3-digit labels that do not overlap.
            MapAxis::linear(vlo, vhi).fitted(area.dim_in_pixel().1 as i32 - 80, false),
        )?;
    let n = 256;
    bar.draw_series((0..n).map(|i| {
        let (a, b) = (
            vlo + (vhi - vlo) * i as f64 / n as f64,
            vlo + (vhi - vlo) * (i + 1) as f64 / n as f64,
        );
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            figure::viridis((i as f64 + 0.5) / n as f64).filled(),
        )
    }))?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .set_all_tick_mark_size(8)
        .y_labels(10)
        .y_desc(m.metric_label.clone())
        .label_style((FONT_FAMILY, 15))
        .axis_desc_style((FONT_FAMILY, 17))
        .draw()?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, vlo), (1.0, vhi)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

fn draw_category_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    m: &MapData,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    area.draw(&Text::new(
        m.metric_label.clone(),
        (20, TOP as i32),
        (FONT_FAMILY, 16, FontStyle::Bold).into_font().color(&BLACK),
    ))?;
    for (i, c) in m.categories.iter().enumerate() {
        swatch(area, 20, TOP as i32 + 30 + 28 * i as i32, c.color, &c.label)?;
    }
    Ok(())
}

/// "resonance lines: f_mesh = f_n, f_n/2, f_n/3" with a sample of the dash (and the modes' line).
fn draw_line_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    yy: i32,
    modes: Option<&str>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (a, b) in [(20, 25), (29, 34), (38, 43)] {
        for (color, width) in [(BLACK, 4), (WHITE, 2)] {
            area.draw(&PathElement::new(
                [(a, yy + 9), (b, yy + 9)],
                color.stroke_width(width),
            ))?;
        }
    }
    let font = (FONT_FAMILY, 15).into_font().color(&BLACK);
    area.draw(&Text::new("resonance lines:", (52, yy), font.clone()))?;
    area.draw(&Text::new(
        "f_mesh = f_n, f_n/2, f_n/3",
        (52, yy + 20),
        font.clone(),
    ))?;
    if let Some(text) = modes {
        area.draw(&Text::new(text.to_string(), (52, yy + 40), font))?;
    }
    Ok(())
}

fn swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: i32,
    y: i32,
    color: RGBColor,
    label: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    area.draw(&Rectangle::new([(x, y), (x + 18, y + 18)], color.filled()))?;
    area.draw(&Rectangle::new(
        [(x, y), (x + 18, y + 18)],
        BLACK.stroke_width(1),
    ))?;
    area.draw(&Text::new(
        label.to_string(),
        (x + 26, y + 1),
        (FONT_FAMILY, 15).into_font().color(&BLACK),
    ))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    //! nvh (issue 25): the tick labels of the shipped maps.
    use super::super::axis::Axis;
    use super::*;

    /// Every `[[output.map]]` of the shipped sweeps: the fitted ticks' label boxes do not
    /// overlap, and each label has at most 3 significant digits.
    #[test]
    fn shipped_map_tick_labels_never_overlap() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
        let mut checked = 0;
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for f in files {
            let Ok(sf) = crate::sweep::spec::SweepFile::load(&f, &[]) else {
                continue;
            };
            let Ok(specs) = crate::export::outputs::OutputSpecs::parse(sf.output.as_ref()) else {
                continue;
            };
            for spec in &specs.maps {
                for (name, horizontal) in [(&spec.x, true), (&spec.y, false)] {
                    let Some(a) = sf
                        .axes
                        .iter()
                        .find(|a| a.columns.iter().any(|c| c.name == name.as_str()))
                    else {
                        continue;
                    };
                    let mut v: Vec<f64> = a
                        .values
                        .iter()
                        .filter_map(|x| match x {
                            crate::sweep::spec::AxisValue::Num(n) => Some(*n),
                            _ => None,
                        })
                        .collect();
                    v.sort_by(f64::total_cmp);
                    v.dedup();
                    if v.len() < 2 {
                        continue;
                    }
                    let (w, h) = plot_size();
                    let px = if horizontal {
                        w as i32 - 10 - 60 - 80
                    } else {
                        h as i32 - (TOP + BOTTOM + X_AREA) as i32 - 60
                    };
                    let ax = Axis::new(name, v).coord().fitted(px, horizontal);
                    let ticks = ax.value_ticks.clone().expect("fitted ticks");
                    assert!(ticks.len() >= 2, "{}: {name}: {ticks:?}", f.display());
                    let boxes = ax.label_boxes(&ticks, px, horizontal);
                    for b in &boxes {
                        let m = b.text.split('e').next().unwrap();
                        let d: String = m.chars().filter(|c| c.is_ascii_digit()).collect();
                        let d = d.trim_start_matches('0');
                        let d = if m.contains('.') {
                            d
                        } else {
                            d.trim_end_matches('0')
                        };
                        assert!(d.len() <= 3, "{}: {name}: label {}", f.display(), b.text);
                    }
                    for p in boxes.windows(2) {
                        assert!(
                            p[0].hi < p[1].lo,
                            "{}: {name}: `{}` and `{}` overlap ({:?})",
                            f.display(),
                            p[0].text,
                            p[1].text,
                            boxes
                        );
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked >= 10, "only {checked} map axes checked");
    }
}

//! Drawing a [`ViewData`]: the curve or bifurcation figure (axes, lines, resonance marks and
//! their labels, the legend panel) on `export/figure.rs`.

use super::*;

impl Figure for ViewData {
    fn size(&self) -> (u32, u32) {
        (1200, 650)
    }

    fn what(&self) -> &str {
        if self.scatter {
            "bifurcation diagram"
        } else {
            "curve"
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        let (plot, legend) = root.split_horizontally(w.saturating_sub(290));
        let ty = |y: f64| {
            if self.log_y {
                y.max(f64::MIN_POSITIVE).log10()
            } else {
                y
            }
        };
        let all = self.lines.iter().flat_map(|l| l.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in all {
            if x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0) {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(ty(y));
                y1 = y1.max(ty(y));
            }
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let px = 0.02 * (x1 - x0).max(1e-12);
        let py = 0.05 * (y1 - y0).max(1e-9 * y1.abs().max(1e-9));
        let build = |top: Option<u32>| {
            let mut b = ChartBuilder::on(&plot);
            b.margin(15).x_label_area_size(45).y_label_area_size(75);
            match top {
                None => b.caption(&self.title, (FONT_FAMILY, 18)),
                // The title drawn apart, and room for the resonance lines' labels below it.
                Some(t) => b.margin_top(15 + TITLE_H + t),
            };
            b.build_cartesian_2d(x0 - px..x1 + px, y0 - py..y1 + py)
        };
        // The labels' rows depend on x only, which the room above the plot does not move.
        let labels = mark_labels(&build(Some(0))?, &plot, &self.marks)?;
        let top = labels
            .iter()
            .map(|l| (l.row + 1) as u32 * (l.h + 4) as u32 + 4)
            .max();
        let mut chart = build(top)?;
        if top.is_some() {
            let (pw, _) = plot.dim_in_pixel();
            plot.draw(&Text::new(
                self.title.clone(),
                (pw as i32 / 2, 15),
                (FONT_FAMILY, 18).into_font().color(&BLACK).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Top,
                    ),
                ),
            ))?;
        }
        let log_y = self.log_y;
        let yfmt = move |v: &f64| {
            if log_y {
                format!("{:.3}", 10f64.powf(*v))
            } else {
                format!("{v:.3}")
            }
        };
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .y_label_formatter(&yfmt)
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 16))
            .draw()?;
        draw_marks(&mut chart, &self.marks, y0 - py, y1 + py)?;
        let mut order: Vec<&Line> = self.lines.iter().collect();
        if self.scatter {
            order.sort_by_key(|l| l.direction == "down"); // up first, down rings on top
        }
        for l in &order {
            let col = if l.iso { BLACK } else { categorical(l.colour) };
            let pts: Vec<(f64, f64)> = l
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite() && (!self.log_y || p.1 > 0.0))
                .map(|&(x, y)| (x, ty(y)))
                .collect();
            if self.scatter {
                chart.draw_series(
                    pts.iter()
                        .map(|&p| Circle::new(p, 2, col.mix(0.8).filled())),
                )?;
                continue;
            }
            let down = l.direction == "down";
            let style = col.stroke_width(2);
            if down || l.iso {
                chart.draw_series(DashedLineSeries::new(
                    pts.clone(),
                    if l.iso { 3 } else { 8 },
                    if l.iso { 4 } else { 5 },
                    style,
                ))?;
            } else {
                chart.draw_series(LineSeries::new(pts.clone(), style))?;
            }
            if !l.iso {
                chart.draw_series(pts.iter().map(|&p| {
                    if down {
                        Circle::new(p, 3, col.stroke_width(1))
                    } else {
                        Circle::new(p, 3, col.filled())
                    }
                }))?;
            }
        }
        // Legend panel.
        let font = (FONT_FAMILY, 14).into_font();
        for (i, l) in order.iter().enumerate() {
            let y = 60 + 24 * i as i32;
            let col = if l.iso { BLACK } else { categorical(l.colour) };
            if self.scatter && l.direction == "down" {
                legend.draw(&Circle::new((20, y), 4, col.stroke_width(1)))?;
            } else if self.scatter {
                legend.draw(&Circle::new((20, y), 2, col.filled()))?;
            } else if l.direction == "down" || l.iso {
                for k in 0..3 {
                    legend.draw(&PathElement::new(
                        [(5 + 10 * k, y), (11 + 10 * k, y)],
                        col.stroke_width(2),
                    ))?;
                }
            } else {
                legend.draw(&PathElement::new([(5, y), (35, y)], col.stroke_width(2)))?;
            }
            legend.draw(&Text::new(l.label.clone(), (42, y - 8), font.clone()))?;
        }
        if !self.marks.is_empty() {
            let y = 60 + 24 * order.len() as i32;
            for k in 0..3 {
                legend.draw(&PathElement::new(
                    [(5 + 10 * k, y), (11 + 10 * k, y)],
                    MARK_COLOUR.stroke_width(2),
                ))?;
            }
            legend.draw(&Text::new(
                "resonance: f_mesh = f_n, f_n/2, f_n/3",
                (42, y - 8),
                font.clone(),
            ))?;
            if let Some(m) = &self.modes_legend {
                legend.draw(&Text::new(m.clone(), (42, y + 10), font.clone()))?;
            }
        }
        draw_mark_labels(&chart, &plot, &self.marks, &labels)?;
        root.present()?;
        Ok(())
    }
}

/// Height of a curve's title when it is drawn apart from the chart (with resonance labels).
const TITLE_H: u32 = 26;

/// Colour of the resonance lines of a curve.
const MARK_COLOUR: RGBColor = RGBColor(90, 90, 90);

type CurveChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The resonance lines of a curve: grey dashes over the whole y range `y0..y1` (shorter ones
/// for the modes other than f_n's).
fn draw_marks<DB: DrawingBackend>(
    chart: &mut CurveChart<'_, DB>,
    marks: &[CurveMark],
    y0: f64,
    y1: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for m in marks {
        chart.draw_series(DashedLineSeries::new(
            [(m.x, y0), (m.x, y1)],
            if m.mode { 4 } else { 8 },
            if m.mode { 4 } else { 5 },
            MARK_COLOUR.stroke_width(2),
        ))?;
    }
    Ok(())
}

/// Where a resonance line's label goes: its left edge in `plot` pixels, its height, its row.
struct MarkLabel {
    left: i32,
    h: i32,
    row: usize,
}

/// The font of the resonance lines' labels.
fn mark_font() -> TextStyle<'static> {
    (FONT_FAMILY, 13).into_font().color(&BLACK)
}

/// The labels of the resonance lines, centred on their line; a label that would overlap
/// another takes the next row up ([`resonance::label_rows`]).
fn mark_labels<DB: DrawingBackend>(
    chart: &CurveChart<'_, DB>,
    plot: &DrawingArea<DB, Shift>,
    marks: &[CurveMark],
) -> Result<Vec<MarkLabel>, plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>>
where
    DB::ErrorType: 'static,
{
    let (ox, _) = plot.get_base_pixel();
    let mut spans = Vec::with_capacity(marks.len());
    let mut hs = Vec::with_capacity(marks.len());
    for m in marks {
        let (w, h) = plot.estimate_text_size(&m.label, &mark_font())?;
        let (px, _) = chart.backend_coord(&(m.x, 0.0));
        let left = px - ox - w as i32 / 2;
        spans.push((left, left + w as i32));
        hs.push(h as i32);
    }
    let rows = resonance::label_rows(&spans, 6);
    Ok(spans
        .iter()
        .zip(hs)
        .zip(rows)
        .map(|((s, h), row)| MarkLabel { left: s.0, h, row })
        .collect())
}

/// Draws the labels above the plot, row 0 nearest it.
fn draw_mark_labels<DB: DrawingBackend>(
    chart: &CurveChart<'_, DB>,
    plot: &DrawingArea<DB, Shift>,
    marks: &[CurveMark],
    labels: &[MarkLabel],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (_, oy) = plot.get_base_pixel();
    let top = chart.plotting_area().get_pixel_range().1.start - oy;
    for (m, l) in marks.iter().zip(labels) {
        let y = top - 3 - (l.h + 4) * (l.row as i32 + 1);
        plot.draw(&Text::new(m.label.clone(), (l.left, y), mark_font()))?;
    }
    Ok(())
}

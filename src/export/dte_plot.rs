//! Plot of x_d over time with the contact state as colour (the seed paper's Figs. 6–12).

use super::figure::{self, contact_color, DrawResult, Figure, FONT_FAMILY};
use crate::error::Result;
use crate::model::layout::contact;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One point of the plotted series.
#[derive(Debug, Clone, Copy)]
pub struct DtePoint {
    /// Time \[ms\].
    pub t_ms: f64,
    /// x_d \[µm\].
    pub dte_um: f64,
    /// Contact state code.
    pub contact: u32,
}

/// Draws the series to `path` (PNG or SVG by extension), atomically.
pub fn draw(path: &Path, title: &str, pts: &[DtePoint], backlash_um: f64) -> Result<()> {
    let format = figure::plot_format("plot", path)?;
    let plot = DtePlot {
        title,
        pts,
        backlash_um,
    };
    figure::save(path, format, &plot)
}

struct DtePlot<'a> {
    title: &'a str,
    pts: &'a [DtePoint],
    backlash_um: f64,
}

impl Figure for DtePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 600)
    }

    fn what(&self) -> &str {
        "DTE plot"
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        render(root, self.title, self.pts, self.backlash_um)
    }
}

type DteChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A pixel rectangle (x0, y0, x1, y1), half-open.
pub type Rect = (i32, i32, i32, i32);

/// Height of the legend strip below the chart \[px\].
const LEGEND_H: u32 = 40;
const MARGIN: u32 = 15;
const Y_LABEL_AREA: u32 = 70;
const X_LABEL_AREA: u32 = 45;

/// The figure's layout for a `size` picture: (the chart's area — caption, axes and plotting
/// area —, the legend strip). The legend lives below the chart, so it never covers the trace.
pub fn layout(size: (u32, u32)) -> (Rect, Rect) {
    let (w, h) = (size.0 as i32, size.1 as i32);
    let split = h - LEGEND_H as i32;
    ((0, 0, w, split), (0, split, w, h))
}

/// Pixel columns of the plotting area of a `width`-wide picture.
pub fn plot_columns(width: u32) -> usize {
    width.saturating_sub(2 * MARGIN + Y_LABEL_AREA).max(1) as usize
}

/// The min/max envelope of `pts` over `columns` equal time columns: in each column its smallest
/// and largest x_d points, in time order (one when they coincide), so a polyline through them
/// spans exactly the data's range in every pixel column and nothing aliases into false beating.
/// At most 2·`columns` points; `pts` unchanged when it has no more points than columns.
pub fn envelope(pts: &[DtePoint], columns: usize) -> Vec<DtePoint> {
    if columns == 0 || pts.len() <= columns {
        return pts.to_vec();
    }
    let t0 = pts[0].t_ms;
    let span = (pts[pts.len() - 1].t_ms - t0).max(f64::MIN_POSITIVE);
    let col = |t: f64| (((t - t0) / span * columns as f64) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(2 * columns);
    let mut i = 0;
    while i < pts.len() {
        let c = col(pts[i].t_ms);
        let (mut lo, mut hi, mut j) = (i, i, i);
        while j < pts.len() && col(pts[j].t_ms) == c {
            if pts[j].dte_um < pts[lo].dte_um {
                lo = j;
            }
            if pts[j].dte_um > pts[hi].dte_um {
                hi = j;
            }
            j += 1;
        }
        let (a, b) = (lo.min(hi), lo.max(hi));
        out.push(pts[a]);
        if b != a {
            out.push(pts[b]);
        }
        i = j;
    }
    out
}

fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    pts: &[DtePoint],
    backlash_um: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, h) = root.dim_in_pixel();
    let (chart_rect, _) = layout((w, h));
    let (upper, lower) = root.split_vertically(chart_rect.3 as u32);
    let pts = envelope(pts, plot_columns(w));
    let t_min = pts.first().map_or(0.0, |p| p.t_ms);
    let t_max = pts.last().map_or(1.0, |p| p.t_ms).max(t_min + 1e-9);
    let (lo, hi, show_back) = y_range(&pts, backlash_um);
    let mut chart = ChartBuilder::on(&upper)
        .caption(title, (FONT_FAMILY, 22))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(t_min..t_max, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("time t [ms]")
        .y_desc("dynamic transmission error x_d [µm]")
        .label_style((FONT_FAMILY, 15))
        .axis_desc_style((FONT_FAMILY, 17))
        .draw()?;
    let mut legend = draw_flank_lines(&mut chart, t_min, t_max, backlash_um, show_back)?;
    for (state, name) in [
        (contact::DRIVE, "contact (i)"),
        (contact::SEPARATED, "separation (ii)"),
        (contact::BACK, "back-side impact (iii)"),
    ] {
        if draw_contact_runs(&mut chart, &pts, state)? {
            legend.push((name.to_string(), Some(contact_color(state).stroke_width(3))));
        }
    }
    draw_legend(&lower, &legend)?;
    root.present()?;
    Ok(())
}

/// A legend entry: its text and line style (None: text only).
type Entry = (String, Option<ShapeStyle>);

/// The entries in one row across the strip below the chart.
fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, entries: &[Entry]) -> DrawResult
where
    DB::ErrorType: 'static,
{
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let font =
        TextStyle::from((FONT_FAMILY, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let y = (LEGEND_H / 2) as i32;
    let mut x = (MARGIN + Y_LABEL_AREA) as i32;
    for (text, style) in entries {
        if let Some(st) = style {
            area.draw(&PathElement::new([(x, y), (x + 20, y)], *st))?;
            x += 26;
        }
        area.draw(&Text::new(text.clone(), (x, y), font.clone()))?;
        let (tw, _) = area.estimate_text_size(text, &font)?;
        x += tw as i32 + 24;
    }
    Ok(())
}

/// The y range: the data and x_d = 0, padded 5 %; the back-flank line −δ only when the response
/// comes near it (a 20 µm backlash would otherwise squash a 1 µm response into a line).
/// Returns (lo, hi, whether −δ is shown).
fn y_range(pts: &[DtePoint], backlash_um: f64) -> (f64, f64, bool) {
    let (dlo, dhi) = pts.iter().fold((0.0f64, 0.0f64), |(lo, hi), p| {
        (lo.min(p.dte_um), hi.max(p.dte_um))
    });
    let show_back = -backlash_um >= dlo - (dhi - dlo);
    let (lo, hi) = (
        if show_back {
            dlo.min(-backlash_um)
        } else {
            dlo
        },
        dhi,
    );
    let pad = 0.05 * (hi - lo).max(1e-3);
    (lo - pad, hi + pad, show_back)
}

/// x_d = 0 and x_d = −δ as grey lines; returns their legend entries (−δ only in the legend when
/// it is off the plot).
fn draw_flank_lines<DB: DrawingBackend>(
    chart: &mut DteChart<'_, DB>,
    t_min: f64,
    t_max: f64,
    backlash_um: f64,
    show_back: bool,
) -> std::result::Result<Vec<Entry>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let grey = BLACK.mix(0.5).stroke_width(1);
    let mut entries: Vec<Entry> =
        vec![("x_d = 0: drive-flank contact above".to_string(), Some(grey))];
    let mut lines = vec![0.0];
    if show_back {
        lines.push(-backlash_um);
        entries.push(("x_d = −δ: back-flank contact below".to_string(), Some(grey)));
    } else {
        entries.push((
            format!(
                "back flank at x_d = −δ = {:.3} µm (off the plot)",
                -backlash_um
            ),
            None,
        ));
    }
    for y in lines {
        chart.draw_series(LineSeries::new([(t_min, y), (t_max, y)], grey))?;
    }
    Ok(entries)
}

/// The response where it is in contact state `state`, in its colour; whether it drew any.
fn draw_contact_runs<DB: DrawingBackend>(
    chart: &mut DteChart<'_, DB>,
    pts: &[DtePoint],
    state: u32,
) -> std::result::Result<bool, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let col = contact_color(state);
    let runs = contact_runs(pts, state);
    for run in &runs {
        chart.draw_series(LineSeries::new(run.iter().copied(), col.stroke_width(2)))?;
    }
    Ok(!runs.is_empty())
}

/// Consecutive runs of `state` as polylines (each run starts at the previous point).
fn contact_runs(pts: &[DtePoint], state: u32) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in pts.windows(2) {
        if w[1].contact == state {
            if !open {
                runs.push(vec![(w[0].t_ms, w[0].dte_um)]);
                open = true;
            }
            runs.last_mut().expect("run").push((w[1].t_ms, w[1].dte_um));
        } else {
            open = false;
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_keeps_each_columns_min_and_max() {
        let n = 30_000;
        let pts: Vec<DtePoint> = (0..n)
            .map(|i| {
                let t = i as f64 * 1e-3;
                DtePoint {
                    t_ms: t,
                    // A fast carrier beating against the sampling: aliases when subsampled.
                    dte_um: (t * 2.0 * std::f64::consts::PI * 487.3).sin() + 0.1 * t,
                    contact: if i % 7000 < 3000 {
                        contact::DRIVE
                    } else {
                        contact::SEPARATED
                    },
                }
            })
            .collect();
        let w = 1200;
        let cols = plot_columns(w);
        let env = envelope(&pts, cols);
        assert!(
            env.len() <= 2 * cols,
            "{} points for {cols} columns",
            env.len()
        );
        let (t0, span) = (pts[0].t_ms, pts[n - 1].t_ms - pts[0].t_ms);
        let col = |t: f64| (((t - t0) / span * cols as f64) as usize).min(cols - 1);
        let mut data = vec![(f64::INFINITY, f64::NEG_INFINITY); cols];
        let mut drawn = data.clone();
        for (set, v) in [(&pts, &mut data), (&env, &mut drawn)] {
            for p in set.iter() {
                let c = &mut v[col(p.t_ms)];
                *c = (c.0.min(p.dte_um), c.1.max(p.dte_um));
            }
        }
        assert_eq!(data, drawn);
        assert!(env.windows(2).all(|w| w[0].t_ms < w[1].t_ms), "time order");
        // Few points: unchanged.
        assert_eq!(envelope(&pts[..100], cols).len(), 100);
    }

    #[test]
    fn the_legend_is_outside_the_chart() {
        for size in [(1200, 600), (800, 400)] {
            let (chart, legend) = layout(size);
            let overlap_x = chart.0.max(legend.0) < chart.2.min(legend.2);
            let overlap_y = chart.1.max(legend.1) < chart.3.min(legend.3);
            assert!(!(overlap_x && overlap_y), "{chart:?} {legend:?}");
            assert!(legend.3 <= size.1 as i32 && legend.1 >= chart.3);
            assert!(legend.3 - legend.1 >= 30, "room for a line of text");
        }
    }
}

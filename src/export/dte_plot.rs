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
    let t_max = pts.last().map_or(1.0, |p| p.t_ms).max(1e-9);
    let (lo, hi, show_back) = y_range(pts, backlash_um);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT_FAMILY, 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_max, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("time t [ms]")
        .y_desc("dynamic transmission error x_d [µm]")
        .label_style((FONT_FAMILY, 15))
        .axis_desc_style((FONT_FAMILY, 17))
        .draw()?;
    draw_flank_lines(&mut chart, t_max, backlash_um, show_back)?;
    for (state, name) in [
        (contact::DRIVE, "contact (i)"),
        (contact::SEPARATED, "separation (ii)"),
        (contact::BACK, "back-side impact (iii)"),
    ] {
        draw_contact_runs(&mut chart, pts, state, name)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 15))
        .draw()?;
    root.present()?;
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

/// x_d = 0 and x_d = −δ as grey lines with legend entries (−δ only in the legend when it is off
/// the plot).
fn draw_flank_lines<DB: DrawingBackend>(
    chart: &mut DteChart<'_, DB>,
    t_max: f64,
    backlash_um: f64,
    show_back: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let back_label = if show_back {
        "x_d = −δ: back-flank contact below".to_string()
    } else {
        format!(
            "back flank at x_d = −δ = {:.3} µm (off the plot)",
            -backlash_um
        )
    };
    let lines: Vec<(f64, &str)> = if show_back {
        vec![
            (0.0, "x_d = 0: drive-flank contact above"),
            (-backlash_um, back_label.as_str()),
        ]
    } else {
        vec![(0.0, "x_d = 0: drive-flank contact above")]
    };
    if !show_back {
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
            .label(back_label.as_str())
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], WHITE));
    }
    for (y, label) in lines {
        chart
            .draw_series(LineSeries::new(
                [(0.0, y), (t_max, y)],
                BLACK.mix(0.5).stroke_width(1),
            ))?
            .label(label)
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.5)));
    }
    Ok(())
}

/// The response where it is in contact state `state`, in its colour, one legend entry.
fn draw_contact_runs<DB: DrawingBackend>(
    chart: &mut DteChart<'_, DB>,
    pts: &[DtePoint],
    state: u32,
    name: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let col = contact_color(state);
    for (k, run) in contact_runs(pts, state).into_iter().enumerate() {
        let series = chart.draw_series(LineSeries::new(run, col.stroke_width(2)))?;
        if k == 0 {
            series
                .label(name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3)));
        }
    }
    Ok(())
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

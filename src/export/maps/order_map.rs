//! The order map of a sweep with a speed axis (issue 25, `[[output.order_map]]`): the DTE
//! amplitude `dte_amp_order<k>_um` over pinion speed × mesh order as a heatmap (linear or log
//! colour scale), one row per order, with a ring where order k's ray k · z₁ · n / 60 crosses a
//! natural frequency (the potential resonances of the Campbell diagram). Written as PNG, SVG
//! and CSV (the Campbell diagram's rows).

use super::campbell::{colour_bar, fmt_order, NvhData};
use crate::error::Result;
use crate::export::figure::{save, viridis, DrawResult, Figure, PlotFormat, FONT_FAMILY, NO_DATA};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Decades of a log colour scale below its largest value.
const LOG_DECADES: f64 = 4.0;

/// The order map of `d` (log colour scale when `log`: `LOG_DECADES` decades below the
/// largest amplitude, smaller ones at the bottom colour).
pub struct OrderMap<'a> {
    /// The data.
    pub data: &'a NvhData,
    /// Log10 colour scale.
    pub log: bool,
}

/// A crossing of order `order`'s ray with a natural frequency, at `rpm`.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// Mesh order.
    pub order: f64,
    /// Pinion speed of the crossing \[min⁻¹\].
    pub rpm: f64,
    /// The natural frequency's label.
    pub label: String,
}

/// The crossings inside the swept speed range.
pub fn crossings(d: &NvhData) -> Vec<Crossing> {
    let (lo, hi) = (d.speeds[0], *d.speeds.last().expect("two speeds"));
    let mut out = vec![];
    for m in &d.modes {
        for &k in &d.orders {
            let n = d.crossing_rpm(k, m.frequency_hz);
            if n >= lo && n <= hi {
                out.push(Crossing {
                    order: k,
                    rpm: n,
                    label: m.label.clone(),
                });
            }
        }
    }
    out
}

/// Cell edges between the speeds (midpoints; the ends mirrored).
fn edges(v: &[f64]) -> Vec<f64> {
    let mut e = Vec::with_capacity(v.len() + 1);
    e.push(v[0] - 0.5 * (v[1] - v[0]));
    for w in v.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    let n = v.len();
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

impl Figure for OrderMap<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 700)
    }

    fn what(&self) -> &str {
        "order map"
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let d = self.data;
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        let (plot, bar) = root.split_horizontally(w - 130);
        let e = edges(&d.speeds);
        let no = d.orders.len();
        let tv = |a: f64| if self.log { a.log10() } else { a };
        let vals: Vec<f64> = d
            .points
            .iter()
            .map(|p| p.amp_um)
            .filter(|a| a.is_finite() && (!self.log || *a > 0.0))
            .map(tv)
            .collect();
        let lo = vals.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        // Log: at most LOG_DECADES below the largest amplitude (exact zeros and round-off
        // at the bottom of the scale).
        let lo = if self.log {
            lo.max(hi - LOG_DECADES)
        } else {
            lo
        };
        let (lo, hi) = if lo < hi {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 0.5, lo + 0.5)
        } else {
            (0.0, 1.0)
        };
        let orders = d.orders.clone();
        let mut chart = ChartBuilder::on(&plot)
            .caption(
                format!(
                    "Order map: DTE amplitude over speed and mesh order ({}{})",
                    d.subtitle(),
                    if self.log { ", log colour" } else { "" }
                ),
                (FONT_FAMILY, 18),
            )
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(e[0]..e[e.len() - 1], -0.5..no as f64 - 0.5)?;
        let xt = super::axis::round_ticks(e[0], e[e.len() - 1], 8);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("pinion speed n₁ [min⁻¹]")
            .y_desc("mesh order k")
            .x_labels(xt.len().max(2))
            .y_labels(no.min(17) + 1)
            .x_label_formatter(&|v| super::axis::fmt_tick3(*v))
            .y_label_formatter(&|v| {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < orders.len() {
                    fmt_order(orders[i as usize])
                } else {
                    String::new()
                }
            })
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 16))
            .draw()?;
        let ns = d.speeds.len();
        chart.draw_series(d.points.iter().enumerate().map(|(i, p)| {
            let (si, oi) = (i / no, i % no);
            debug_assert!(si < ns);
            let colour = if p.amp_um.is_finite() && self.log {
                viridis((tv(p.amp_um.max(f64::MIN_POSITIVE)).max(lo) - lo) / (hi - lo))
            } else if p.amp_um.is_finite() {
                viridis((p.amp_um - lo) / (hi - lo))
            } else {
                NO_DATA
            };
            Rectangle::new(
                [(e[si], oi as f64 - 0.5), (e[si + 1], oi as f64 + 0.5)],
                colour.filled(),
            )
        }))?;
        // Crossings of the rays with the natural frequencies.
        for c in crossings(d) {
            let row = d.orders.iter().position(|&k| k == c.order).unwrap_or(0) as f64;
            chart.draw_series(std::iter::once(Circle::new(
                (c.rpm, row),
                7,
                WHITE.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(Circle::new(
                (c.rpm, row),
                9,
                BLACK.stroke_width(1),
            )))?;
        }
        let (pw, ph) = plot.dim_in_pixel();
        let _ = pw;
        plot.draw(&Text::new(
            "○  order ray k·z₁·n/60 meets a natural frequency".to_string(),
            (100, ph as i32 - 18),
            (FONT_FAMILY, 13).into_font().color(&BLACK),
        ))?;
        let label = if self.log {
            "DTE amplitude\n[µm], log"
        } else {
            "DTE amplitude\n[µm]"
        };
        colour_bar(&bar, lo, hi, label, self.log)?;
        root.present()?;
        Ok(())
    }
}

/// Writes the order map of `d` to `out` (`.png`, `.svg` or `.csv`).
pub fn write_order_map(d: &NvhData, log: bool, out: &Path) -> Result<()> {
    match super::output_kind(out)? {
        "csv" => crate::io::write_atomic(out, &d.csv()?),
        _ => save(
            out,
            PlotFormat::of(out).expect("png or svg"),
            &OrderMap { data: d, log },
        ),
    }
}

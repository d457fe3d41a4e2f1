//! Plot of the DTE amplitude spectrum against mesh order (`simulate --out`'s spectrum.png): one
//! stem per FFT bin, the integer orders on the grid.

use super::figure::{self, DrawResult, Figure, CONTACT_DRIVE, FONT_FAMILY};
use crate::case::Spectrum;
use crate::error::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Highest mesh order drawn (or the spectrum's last, if lower).
pub const PLOT_MAX_ORDER: f64 = 10.5;

/// Draws `sp` to `path` (PNG or SVG by extension), atomically; `log_y` draws the amplitude on a
/// logarithmic axis (bins below 1e-6 of the largest drawn are clipped there).
pub fn draw(path: &Path, title: &str, sp: &Spectrum, log_y: bool) -> Result<()> {
    let format = figure::plot_format("plot", path)?;
    figure::save(path, format, &SpectrumPlot { title, sp, log_y })
}

struct SpectrumPlot<'a> {
    title: &'a str,
    sp: &'a Spectrum,
    log_y: bool,
}

impl Figure for SpectrumPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 600)
    }

    fn what(&self) -> &str {
        "spectrum plot"
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let x_max = self
            .sp
            .order
            .last()
            .copied()
            .unwrap_or(1.0)
            .clamp(1e-9, PLOT_MAX_ORDER);
        let bins: Vec<(f64, f64)> = self
            .sp
            .order
            .iter()
            .zip(&self.sp.amplitude_um)
            .filter(|(o, _)| **o <= x_max)
            .map(|(&o, &a)| (o, a))
            .collect();
        // DC is the static deflection: it would flatten the dynamic orders, so it sets the range
        // only when nothing else is there.
        let a_max = bins
            .iter()
            .filter(|(o, _)| *o > 0.0)
            .map(|b| b.1)
            .fold(0.0f64, f64::max);
        let a_max = if a_max > 0.0 {
            a_max
        } else {
            bins.first().map_or(1.0, |b| b.1).max(1e-9)
        };
        let mut chart = ChartBuilder::on(&root);
        chart
            .caption(self.title, (FONT_FAMILY, 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80);
        let stem = CONTACT_DRIVE.stroke_width(2);
        let x_desc = "mesh order f / f_mesh";
        if self.log_y {
            let floor = a_max * 1e-6;
            let mut c = chart.build_cartesian_2d(0.0..x_max, (floor..a_max * 2.0).log_scale())?;
            c.configure_mesh()
                .x_desc(x_desc)
                .y_desc("DTE amplitude [µm] (log)")
                .label_style((FONT_FAMILY, 15))
                .axis_desc_style((FONT_FAMILY, 17))
                .draw()?;
            c.draw_series(
                bins.iter()
                    .filter(|b| b.1 > floor)
                    .map(|&(o, a)| PathElement::new([(o, floor), (o, a.min(a_max * 2.0))], stem)),
            )?;
        } else {
            let mut c = chart.build_cartesian_2d(0.0..x_max, 0.0..a_max * 1.08)?;
            c.configure_mesh()
                .x_desc(x_desc)
                .y_desc("DTE amplitude [µm]")
                .label_style((FONT_FAMILY, 15))
                .axis_desc_style((FONT_FAMILY, 17))
                .draw()?;
            c.draw_series(
                bins.iter()
                    .map(|&(o, a)| PathElement::new([(o, 0.0), (o, a.min(a_max * 1.08))], stem)),
            )?;
        }
        root.present()?;
        Ok(())
    }
}

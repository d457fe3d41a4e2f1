//! Figures of `gearsweep stats` and `gearsweep sensitivity`: a histogram of a metric, a metric's
//! quantile bands or exceedance probability over a grid axis, and Sobol index bar charts (or
//! index curves over a grid axis). They take plain numbers; the estimators live in
//! `crate::analysis`.

use super::figure::{self, categorical, DrawResult, Figure, CONTACT_DRIVE, FONT_FAMILY};
use crate::error::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A histogram of `values` with `bins` equal bins.
pub struct Histogram<'a> {
    /// Title.
    pub title: &'a str,
    /// The x-axis label (metric with unit).
    pub x_label: &'a str,
    /// The finite values.
    pub values: &'a [f64],
    /// A threshold drawn as a vertical line (`--exceed`).
    pub threshold: Option<f64>,
}

/// One x position of a [`Bands`] figure.
#[derive(Debug, Clone, Copy)]
pub struct BandPoint {
    /// The axis value.
    pub x: f64,
    /// The centre line (median, or P(M > X)).
    pub mid: f64,
    /// The inner band (p05–p95, or the Wilson interval).
    pub inner: [f64; 2],
    /// The outer band (p01–p99; ignored for exceedance).
    pub outer: [f64; 2],
}

/// A metric's quantile bands (p01–p99, p05–p95, median) or its exceedance probability with its
/// Wilson interval, over a grid axis.
pub struct Bands<'a> {
    /// Title.
    pub title: &'a str,
    /// The axis label.
    pub x_label: &'a str,
    /// The y-axis label.
    pub y_label: &'a str,
    /// The points, sorted by x.
    pub points: &'a [BandPoint],
    /// True: exceedance probability (y in [0, 1], one band).
    pub exceedance: bool,
}

/// Sobol indices of several inputs: bars (first order and total with their intervals), or,
/// with several x positions, curves over a grid axis.
pub struct IndexChart<'a> {
    /// Title.
    pub title: &'a str,
    /// The input names.
    pub keys: &'a [String],
    /// The grid axis label and values (one position: a bar chart).
    pub x_label: &'a str,
    /// x values (empty or one: a bar chart).
    pub xs: &'a [f64],
    /// `first[x][key]` = (index, [lo, hi]).
    pub first: &'a [Vec<(f64, [f64; 2])>],
    /// `total[x][key]`.
    pub total: &'a [Vec<(f64, [f64; 2])>],
}

fn fmt_draw<F: Figure>(path: &Path, fig: &F) -> Result<()> {
    let format = figure::plot_format("plot", path)?;
    figure::save(path, format, fig)
}

/// Draws a figure to `path` (PNG or SVG by extension), atomically.
pub fn draw_histogram(path: &Path, h: &Histogram) -> Result<()> {
    fmt_draw(path, h)
}

/// Draws a figure to `path` (PNG or SVG by extension), atomically.
pub fn draw_bands(path: &Path, b: &Bands) -> Result<()> {
    fmt_draw(path, b)
}

/// Draws a figure to `path` (PNG or SVG by extension), atomically.
pub fn draw_indices(path: &Path, c: &IndexChart) -> Result<()> {
    fmt_draw(path, c)
}

fn span(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi > lo {
        let pad = 0.04 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let d = lo.abs().max(1.0) * 0.05;
        (lo - d, hi + d)
    }
}

impl Figure for Histogram<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }
    fn what(&self) -> &str {
        "histogram"
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let lo = self.values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = self
            .values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = span(lo, hi);
        let bins = ((self.values.len() as f64).sqrt().ceil() as usize).clamp(5, 60);
        let w = (hi - lo) / bins as f64;
        let mut counts = vec![0usize; bins];
        for &v in self.values {
            counts[(((v - lo) / w) as usize).min(bins - 1)] += 1;
        }
        let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.08;
        let mut c = ChartBuilder::on(&root)
            .caption(self.title, (FONT_FAMILY, 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(lo..hi, 0.0..top)?;
        c.configure_mesh()
            .x_desc(self.x_label)
            .y_desc("points")
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 17))
            .draw()?;
        c.draw_series(counts.iter().enumerate().map(|(i, &n)| {
            let x0 = lo + i as f64 * w;
            Rectangle::new(
                [(x0, 0.0), (x0 + w, n as f64)],
                CONTACT_DRIVE.mix(0.7).filled(),
            )
        }))?;
        if let Some(t) = self.threshold.filter(|t| *t > lo && *t < hi) {
            c.draw_series(std::iter::once(PathElement::new(
                [(t, 0.0), (t, top)],
                RED.stroke_width(2),
            )))?
            .label(format!("threshold {t}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((FONT_FAMILY, 15))
                .draw()?;
        }
        root.present()?;
        Ok(())
    }
}

impl Figure for Bands<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }
    fn what(&self) -> &str {
        "statistics plot"
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let pts = self.points;
        let (x0, x1) = span(
            pts.first().map_or(0.0, |p| p.x),
            pts.last().map_or(1.0, |p| p.x),
        );
        let (y0, y1) = if self.exceedance {
            (0.0, 1.0)
        } else {
            let lo = pts.iter().map(|p| p.outer[0]).fold(f64::INFINITY, f64::min);
            let hi = pts
                .iter()
                .map(|p| p.outer[1])
                .fold(f64::NEG_INFINITY, f64::max);
            span(lo, hi)
        };
        let mut c = ChartBuilder::on(&root)
            .caption(self.title, (FONT_FAMILY, 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        c.configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 17))
            .draw()?;
        let band = |sel: fn(&BandPoint) -> [f64; 2]| -> Vec<(f64, f64)> {
            let mut v: Vec<(f64, f64)> = pts.iter().map(|p| (p.x, sel(p)[0])).collect();
            v.extend(pts.iter().rev().map(|p| (p.x, sel(p)[1])));
            v.retain(|(_, y)| y.is_finite());
            v
        };
        if !self.exceedance {
            c.draw_series(std::iter::once(Polygon::new(
                band(|p| p.outer),
                CONTACT_DRIVE.mix(0.15).filled(),
            )))?
            .label("p01 – p99")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 20, y + 5)],
                    CONTACT_DRIVE.mix(0.15).filled(),
                )
            });
        }
        c.draw_series(std::iter::once(Polygon::new(
            band(|p| p.inner),
            CONTACT_DRIVE.mix(0.35).filled(),
        )))?
        .label(if self.exceedance {
            "95 % Wilson interval"
        } else {
            "p05 – p95"
        })
        .legend(|(x, y)| {
            Rectangle::new(
                [(x, y - 5), (x + 20, y + 5)],
                CONTACT_DRIVE.mix(0.35).filled(),
            )
        });
        c.draw_series(LineSeries::new(
            pts.iter()
                .filter(|p| p.mid.is_finite())
                .map(|p| (p.x, p.mid)),
            CONTACT_DRIVE.stroke_width(2),
        ))?
        .label(if self.exceedance {
            "P(M > X)"
        } else {
            "median"
        })
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], CONTACT_DRIVE.stroke_width(2)));
        c.draw_series(
            pts.iter()
                .filter(|p| p.mid.is_finite())
                .map(|p| Circle::new((p.x, p.mid), 3, CONTACT_DRIVE.filled())),
        )?;
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT_FAMILY, 15))
            .draw()?;
        root.present()?;
        Ok(())
    }
}

impl Figure for IndexChart<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 600)
    }
    fn what(&self) -> &str {
        "sensitivity chart"
    }
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let all = self.first.iter().chain(self.total).flatten();
        let hi = all
            .clone()
            .flat_map(|(v, ci)| [*v, ci[1]])
            .filter(|v| v.is_finite())
            .fold(1.0f64, f64::max);
        let lo = all
            .flat_map(|(v, ci)| [*v, ci[0]])
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::min);
        macro_rules! legend {
            ($c:expr) => {
                $c.configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font((FONT_FAMILY, 15))
                    .draw()?
            };
        }
        if self.xs.len() <= 1 {
            // Bars: per key, first order (solid) and total (light), with interval whiskers;
            // the key names written under the bars (inside the plot, below zero).
            let k = self.keys.len();
            let y0 = lo.min(0.0) - 0.12;
            let mut c = ChartBuilder::on(&root)
                .caption(self.title, (FONT_FAMILY, 22))
                .margin(15)
                .x_label_area_size(20)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..k as f64, y0..(hi * 1.05))?;
            c.configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc("Sobol index")
                .label_style((FONT_FAMILY, 15))
                .axis_desc_style((FONT_FAMILY, 17))
                .draw()?;
            c.draw_series(std::iter::once(PathElement::new(
                [(0.0, 0.0), (k as f64, 0.0)],
                BLACK.stroke_width(1),
            )))?;
            let (first, total) = (&self.first[0], &self.total[0]);
            for (vals, colour, off, name) in [
                (
                    first,
                    CONTACT_DRIVE,
                    0.15,
                    "first order S_i (95 % bootstrap interval)",
                ),
                (total, figure::CONTACT_SEPARATED, 0.52, "total S_Ti"),
            ] {
                c.draw_series(
                    vals.iter()
                        .enumerate()
                        .filter(|(_, (v, _))| v.is_finite())
                        .map(|(i, (v, _))| {
                            let x0 = i as f64 + off;
                            Rectangle::new([(x0, 0.0), (x0 + 0.33, *v)], colour.filled())
                        }),
                )?
                .label(name)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], colour.filled())
                });
                for (i, (_, ci)) in vals.iter().enumerate() {
                    if ci.iter().all(|c| c.is_finite()) {
                        let xm = i as f64 + off + 0.165;
                        c.draw_series(std::iter::once(PathElement::new(
                            [(xm, ci[0]), (xm, ci[1])],
                            BLACK.stroke_width(2),
                        )))?;
                        c.draw_series(ci.iter().map(|y| {
                            PathElement::new(
                                [(xm - 0.05, *y), (xm + 0.05, *y)],
                                BLACK.stroke_width(2),
                            )
                        }))?;
                    }
                }
            }
            c.draw_series(self.keys.iter().enumerate().map(|(i, key)| {
                Text::new(
                    key.clone(),
                    (i as f64 + 0.2, y0 + 0.04),
                    (FONT_FAMILY, 16).into_font(),
                )
            }))?;
            legend!(c);
        } else {
            let (x0, x1) = span(self.xs[0], self.xs[self.xs.len() - 1]);
            let mut c = ChartBuilder::on(&root)
                .caption(self.title, (FONT_FAMILY, 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, (lo - 0.02)..(hi * 1.05))?;
            c.configure_mesh()
                .x_desc(self.x_label)
                .y_desc("Sobol index (solid: total S_Ti, dashed: first order S_i)")
                .label_style((FONT_FAMILY, 15))
                .axis_desc_style((FONT_FAMILY, 17))
                .draw()?;
            for (ki, key) in self.keys.iter().enumerate() {
                let col = categorical(ki);
                let band: Vec<(f64, f64)> = self
                    .xs
                    .iter()
                    .zip(self.total)
                    .map(|(&x, t)| (x, t[ki].1[0]))
                    .chain(
                        self.xs
                            .iter()
                            .zip(self.total)
                            .rev()
                            .map(|(&x, t)| (x, t[ki].1[1])),
                    )
                    .filter(|(_, y)| y.is_finite())
                    .collect();
                c.draw_series(std::iter::once(Polygon::new(band, col.mix(0.15).filled())))?;
                c.draw_series(LineSeries::new(
                    self.xs.iter().zip(self.total).map(|(&x, t)| (x, t[ki].0)),
                    col.stroke_width(2),
                ))?
                .label(key.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(2)));
                c.draw_series(DashedLineSeries::new(
                    self.xs.iter().zip(self.first).map(|(&x, f)| (x, f[ki].0)),
                    6,
                    4,
                    col.stroke_width(1),
                ))?;
            }
            legend!(c);
        }
        root.present()?;
        Ok(())
    }
}

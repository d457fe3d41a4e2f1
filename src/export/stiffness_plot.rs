//! The seed paper's Fig. 4/5: individual tooth-pair stiffness and the total mesh stiffness
//! along the path of contact A→E, with A, B, D, E marked. PNG or SVG by file extension.

use super::figure::{self, DrawResult, Figure, FONT_FAMILY};
pub use super::figure::{plot_format, PlotFormat};
use crate::error::Result;
use crate::geometry::PairGeometry;
use crate::stiffness::{LoadedTe, MeshStiffnessTable};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Curves of the figure, in mm and N/µm along s ∈ \[0, AE\] from A.
struct Curves {
    pair: Vec<(f64, f64)>,
    preceding: Vec<(f64, f64)>,
    following: Vec<(f64, f64)>,
    total: Vec<(f64, f64)>,
}

fn curves(geom: &PairGeometry, table: &MeshStiffnessTable) -> Curves {
    let pb = geom.base_pitch_m * 1e3;
    let ae = geom.line_of_action.length() * 1e3;
    let n = table.len();
    let mut c = Curves {
        pair: vec![],
        preceding: vec![],
        following: vec![],
        total: vec![],
    };
    // One tooth pair over its whole engagement: slot j at phase φ sits at s = (φ + j)·p_b.
    for j in 0..crate::stiffness::MAX_PAIRS {
        for i in 0..n {
            let s = (table.phase[i] + j as f64) * pb;
            if s < ae && table.pair_n_per_m[i][j] > 0.0 {
                c.pair.push((s, table.pair_n_per_m[i][j] * 1e-6));
            }
        }
    }
    if let Some(p) = c.pair.last().copied() {
        c.pair.push((ae, p.1)); // extend to E (the last sample lies within one step of it)
    }
    // The pair ahead (still in contact on AB) and the pair behind (entering at D).
    for &(s, k) in &c.pair {
        if s >= pb {
            c.preceding.push((s - pb, k));
        }
        if s + pb <= ae {
            c.following.push((s + pb, k));
        }
    }
    // Total: periodic with p_b.
    let totals: Vec<f64> = table.total().collect();
    let mut cycle = 0.0;
    while cycle * pb < ae {
        for (i, k) in totals.iter().enumerate() {
            let s = (table.phase[i] + cycle) * pb;
            if s <= ae {
                c.total.push((s, k * 1e-6));
            }
        }
        cycle += 1.0;
    }
    c
}

/// Draws the figure to `path` (PNG or SVG by extension), atomically.
pub fn draw_stiffness_plot(
    path: &Path,
    geom: &PairGeometry,
    table: &MeshStiffnessTable,
) -> Result<()> {
    draw_stiffness_plot_with_lte(path, geom, table, None)
}

/// [`draw_stiffness_plot`] with, when `lte` is given (the loaded TE at `load` N/mm), a second
/// panel below: the loaded TE along the path of contact, with the pair's unloaded gap (relief)
/// at each contact position. Without `lte` the figure is exactly [`draw_stiffness_plot`]'s.
pub fn draw_stiffness_plot_with_lte(
    path: &Path,
    geom: &PairGeometry,
    table: &MeshStiffnessTable,
    lte: Option<(&LoadedTe, f64)>,
) -> Result<()> {
    let format = plot_format("--plot", path)?;
    figure::save(path, format, &StiffnessPlot { geom, table, lte })
}

struct StiffnessPlot<'a> {
    geom: &'a PairGeometry,
    table: &'a MeshStiffnessTable,
    lte: Option<(&'a LoadedTe, f64)>,
}

impl Figure for StiffnessPlot<'_> {
    fn size(&self) -> (u32, u32) {
        if self.lte.is_some() {
            (1100, 1000)
        } else {
            (1100, 650)
        }
    }

    fn what(&self) -> &str {
        "stiffness plot"
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        match self.lte {
            None => render(root, self.geom, self.table),
            Some((lte, load)) => {
                let (top, bottom) = root.split_vertically(650);
                render_panel(&top, self.geom, self.table)?;
                render_lte(bottom, self.geom, lte, load)
            }
        }
    }
}

/// The loaded TE along s ∈ \[0, AE\] (periodic with p_b) and one pair's gap over its
/// engagement.
fn render_lte<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    geom: &PairGeometry,
    lte: &LoadedTe,
    load: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let pb = geom.base_pitch_m * 1e3;
    let ae = geom.line_of_action.length() * 1e3;
    let mut x_curve = vec![];
    let mut cycle = 0.0;
    while cycle * pb < ae {
        for (i, x) in lte.lte_um.iter().enumerate() {
            let s = (lte.phase[i] + cycle) * pb;
            if s <= ae {
                x_curve.push((s, *x));
            }
        }
        cycle += 1.0;
    }
    let mut gap = vec![];
    for j in 0..crate::stiffness::MAX_PAIRS {
        for (i, g) in lte.gap_um.iter().enumerate() {
            let s = (lte.phase[i] + j as f64) * pb;
            if s <= ae {
                gap.push((s, g[j]));
            }
        }
    }
    let hi = x_curve
        .iter()
        .chain(&gap)
        .map(|p| p.1)
        .fold(0.0f64, f64::max)
        .max(1e-3)
        * 1.15;
    let sm = lte.summary();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Loaded TE at {load} N/mm: mean {:.3} µm, pp {:.3} µm, effective contact ratio {:.3}",
                sm.mean,
                sm.pp,
                lte.effective_contact_ratio()
            ),
            (FONT_FAMILY, 20),
        )
        .margin(18)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.02 * ae..ae * 1.02, 0.0..hi)?;
    chart
        .configure_mesh()
        .x_desc("position of contact along the line of action, from A [mm]")
        .y_desc("[µm]")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT_FAMILY, 16))
        .axis_desc_style((FONT_FAMILY, 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let green = RGBColor(20, 130, 60);
    chart
        .draw_series(LineSeries::new(x_curve, green.stroke_width(3)))?
        .label("loaded TE x (approach along the line of action)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], green.stroke_width(3)));
    let purple = RGBColor(120, 60, 160);
    chart
        .draw_series(LineSeries::new(gap, purple.stroke_width(2)))?
        .label("unloaded gap of one pair (tip/root relief)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], purple.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperMiddle)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 15))
        .draw()?;
    root.present()?;
    Ok(())
}

type StiffnessChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    geom: &PairGeometry,
    table: &MeshStiffnessTable,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    render_panel(&root, geom, table)?;
    root.present()?;
    Ok(())
}

/// The stiffness panel, not yet presented (the SVG backend writes its file on `present`).
fn render_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    geom: &PairGeometry,
    table: &MeshStiffnessTable,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let ae = geom.line_of_action.length() * 1e3;
    let ymax = (table.max() * 1e-6 * 1.18 / 50.0).ceil() * 50.0;
    let mut chart = ChartBuilder::on(root)
        .caption(title(geom), (FONT_FAMILY, 22))
        .margin(18)
        .x_label_area_size(55)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.02 * ae..ae * 1.02, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("position of contact along the line of action, from A [mm]")
        .y_desc("stiffness [N/µm]")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT_FAMILY, 16))
        .axis_desc_style((FONT_FAMILY, 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    draw_double_contact_zones(&mut chart, geom, ymax)?;
    draw_curves(&mut chart, &curves(geom, table), table.mean() * 1e-6, ae)?;
    draw_points_of_contact(&mut chart, geom, ymax)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 16))
        .draw()?;
    Ok(())
}

fn title(geom: &PairGeometry) -> String {
    let s = &geom.spec;
    format!(
        "Mesh stiffness over one engagement: z = {}/{}, m = {} mm, x = {}/{}, b = {} mm, ε_α = {:.3}",
        s.teeth[0], s.teeth[1], s.module_mm, s.profile_shift[0], s.profile_shift[1], s.face_width_mm, geom.contact_ratio
    )
}

/// The double-contact zones A–B and D–E, shaded.
fn draw_double_contact_zones<DB: DrawingBackend>(
    chart: &mut StiffnessChart<'_, DB>,
    geom: &PairGeometry,
    ymax: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let l = geom.line_of_action;
    let shade = RGBColor(225, 235, 250).filled();
    let ab = (l.b - l.a) * 1e3;
    let ad = (l.d - l.a) * 1e3;
    let ae = l.length() * 1e3;
    chart.draw_series([
        Rectangle::new([(0.0, 0.0), (ab, ymax)], shade),
        Rectangle::new([(ad, 0.0), (ae, ymax)], shade),
    ])?;
    Ok(())
}

/// One pair, the pairs before and after it, the total and its mean k_m, with legend entries.
fn draw_curves<DB: DrawingBackend>(
    chart: &mut StiffnessChart<'_, DB>,
    c: &Curves,
    km: f64,
    ae: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let blue = RGBColor(31, 90, 180);
    let grey = RGBColor(130, 130, 130);
    chart
        .draw_series(LineSeries::new(
            c.pair.iter().copied(),
            blue.stroke_width(5),
        ))?
        .label("one tooth pair, A → E (k_I)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], blue.stroke_width(5)));
    chart
        .draw_series(LineSeries::new(
            c.preceding.iter().copied(),
            grey.stroke_width(2),
        ))?
        .label("preceding / following pair (k_II)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], grey.stroke_width(2)));
    chart.draw_series(LineSeries::new(
        c.following.iter().copied(),
        grey.stroke_width(2),
    ))?;
    chart
        .draw_series(LineSeries::new(
            c.total.iter().copied(),
            RGBColor(200, 30, 30).stroke_width(2),
        ))?
        .label("total k_t (all pairs in contact)")
        .legend(|(x, y)| {
            PathElement::new([(x, y), (x + 24, y)], RGBColor(200, 30, 30).stroke_width(2))
        });
    chart
        .draw_series(DashedLineSeries::new(
            [(0.0, km), (ae, km)],
            8,
            6,
            BLACK.stroke_width(1),
        ))?
        .label(format!("mean k_m = {km:.1} N/µm"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 24, y)], BLACK.stroke_width(1)));
    Ok(())
}

/// The A, B, C, D, E markers (C, the pitch point, in grey).
fn draw_points_of_contact<DB: DrawingBackend>(
    chart: &mut StiffnessChart<'_, DB>,
    geom: &PairGeometry,
    ymax: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let l = geom.line_of_action;
    let ae = l.length() * 1e3;
    for (name, pos) in [("A", l.a), ("B", l.b), ("C", l.c), ("D", l.d), ("E", l.e)] {
        let x = (pos - l.a) * 1e3;
        let col = if name == "C" {
            RGBColor(120, 120, 120)
        } else {
            BLACK
        };
        chart.draw_series(DashedLineSeries::new(
            [(x, 0.0), (x, ymax * 0.93)],
            4,
            4,
            col.stroke_width(1),
        ))?;
        chart.draw_series([Text::new(
            name.to_string(),
            (x - 0.008 * ae, ymax * 0.985),
            (FONT_FAMILY, 20).into_font().color(&col),
        )])?;
    }
    Ok(())
}

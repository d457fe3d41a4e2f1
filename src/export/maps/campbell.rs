//! The Campbell (interference) diagram of a sweep with a speed axis (issue 25): frequency over
//! pinion speed, the mesh orders k as rays f = k · z₁ · n / 60, the natural frequencies (the
//! `[system]` modes recorded in run.json, labelled with their mesh strain-energy share, or f_n
//! for an SDOF run) as horizontal lines, and a marker at every (speed, order) sized and
//! coloured by the amplitude `dte_amp_order<k>_um` of that point. Written as PNG, SVG and CSV
//! (`pinion_speed_rpm, order, frequency_hz, dte_amp_um`: one row per point and order).
//!
//! [`NvhData`] is what the Campbell diagram and the order map (`order_map.rs`) share: the
//! selected rows (only the speed may vary; other swept columns must be fixed by filters, as
//! `curve` asks), z₁, the order columns and the natural frequencies. `[[output.campbell]]` and
//! `[[output.order_map]]` are parsed by [`parse_nvh`] (a hook in `sweep/spec.rs`) and drawn by
//! [`draw_nvh`] (a hook in `sweep/output.rs`).

use super::resonance::Resonance;
use super::table::{list_values, ResultsTable};
use crate::error::{Error, Result};
use crate::export::figure::{save, viridis, DrawResult, Figure, PlotFormat, FONT_FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The speed columns of results.csv: they vary together along a speed axis.
const SPEED_COLUMNS: [&str; 4] = [
    "speed_ratio",
    "pinion_speed_rpm",
    "pinion_speed_rad_s",
    "mesh_frequency_hz",
];

/// The order of a `dte_amp_order<k>_um` column (`order1p5` = 1.5).
pub fn order_of_column(name: &str) -> Option<f64> {
    let k = name.strip_prefix("dte_amp_order")?.strip_suffix("_um")?;
    let (int, half) = match k.strip_suffix("p5") {
        Some(i) => (i, 0.5),
        None => (k, 0.0),
    };
    let i: u32 = int.parse().ok()?;
    Some(i as f64 + half)
}

/// A natural-frequency line.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeFrequency {
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// Its label: `f₂ 4419 Hz (89 % mesh)`, or `f_n 4419 Hz` for an SDOF run.
    pub label: String,
}

/// One (speed, order) point.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderPoint {
    /// Pinion speed \[min⁻¹\].
    pub rpm: f64,
    /// Mesh order k.
    pub order: f64,
    /// k · z₁ · n / 60 \[Hz\].
    pub frequency_hz: f64,
    /// The point's `dte_amp_order<k>_um` (NaN when empty).
    pub amp_um: f64,
}

/// What the Campbell diagram and the order map are drawn from.
#[derive(Debug, Clone)]
pub struct NvhData {
    /// Pinion teeth z₁ (from mesh_frequency_hz · 60 / pinion_speed_rpm).
    pub pinion_teeth: u32,
    /// The orders of the results' `dte_amp_order*_um` columns, ascending.
    pub orders: Vec<f64>,
    /// Every selected point at every order, by speed then order.
    pub points: Vec<OrderPoint>,
    /// The distinct speeds \[min⁻¹\], ascending.
    pub speeds: Vec<f64>,
    /// The natural frequencies, ascending.
    pub modes: Vec<ModeFrequency>,
    /// f_n \[Hz\] (the mesh-dominant mode of a `[system]`), for the Ω axis.
    pub natural_frequency_hz: f64,
    /// The filters, as `col = value` (subtitle).
    pub filters: Vec<String>,
    /// Notes (filter values taken).
    pub notes: Vec<String>,
}

impl NvhData {
    /// The points of `t` (results.csv) that `filters` keep, with the natural frequencies of `res`
    /// (the run's modes; none: f_n from the results). `field` names the view in errors.
    pub fn build(
        t: &ResultsTable,
        filters: &[(String, String)],
        res: &Resonance,
        field: &str,
    ) -> Result<Self> {
        let col = |name: &str| {
            t.index(name).filter(|&c| t.is_numeric(c)).ok_or_else(|| {
                Error::input(
                    field,
                    t.source().display(),
                    format!("the results need a numeric `{name}` column"),
                )
            })
        };
        let rpm = col("pinion_speed_rpm")?;
        let fm = col("mesh_frequency_hz")?;
        let fnat = col("natural_frequency_hz")?;
        let (rows, notes) = super::views::select(t, rpm, rpm, filters)?;
        let mut order_cols: Vec<(f64, usize)> = (0..t.columns().len())
            .filter_map(|c| order_of_column(t.name(c)).map(|k| (k, c)))
            .collect();
        order_cols.sort_by(|a, b| a.0.total_cmp(&b.0));
        if order_cols.is_empty() {
            return Err(Error::input(
                field,
                t.source().display(),
                "the results have no dte_amp_order<k>_um column (`[output] spectrum_orders` is empty, or the run predates them)",
            ));
        }
        // Only the speed may vary.
        let fixed: Vec<usize> = filters.iter().filter_map(|(c, _)| t.index(c)).collect();
        let varying: Vec<String> = (0..t.columns().len())
            .filter(|c| !fixed.contains(c))
            .filter(|&c| crate::sweep::columns::is_swept_input(t.name(c)))
            .filter(|&c| !SPEED_COLUMNS.contains(&t.name(c)))
            .filter_map(|c| {
                let v = t.distinct(c, rows.iter().copied());
                (v.len() > 1).then(|| format!("`{}` ({})", t.name(c), list_values(&v)))
            })
            .collect();
        if !varying.is_empty() {
            return Err(Error::input(
                format!("{field}.where"),
                filters
                    .iter()
                    .map(|(c, v)| format!("{c}={v}"))
                    .collect::<Vec<_>>()
                    .join(" "),
                format!(
                    "column(s) {} vary besides the speed: fix them with a filter (--where COL=VALUE)",
                    varying.join(", ")
                ),
            ));
        }
        let fns = t.distinct(fnat, rows.iter().copied());
        if fns.len() > 1 {
            return Err(Error::input(
                format!("{field}.where"),
                "natural_frequency_hz",
                format!(
                    "varies over the rows ({}): fix it with a filter",
                    list_values(&fns)
                ),
            ));
        }
        let mut speeds: Vec<f64> = rows
            .iter()
            .filter_map(|&r| t.num(rpm, r))
            .filter(|v| v.is_finite())
            .collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        if speeds.len() < 2 {
            return Err(Error::input(
                field,
                t.source().display(),
                "needs a sweep with a speed axis (at least two pinion speeds among the rows)",
            ));
        }
        let r0 = rows[0];
        let z1 =
            (t.num(fm, r0).unwrap_or(f64::NAN) * 60.0 / t.num(rpm, r0).unwrap_or(f64::NAN)).round();
        if !(z1.is_finite() && z1 >= 1.0) {
            return Err(Error::input(
                field,
                t.source().display(),
                "cannot find z₁ from mesh_frequency_hz and pinion_speed_rpm",
            ));
        }
        let f_n = t.num(fnat, r0).unwrap_or(f64::NAN);
        let mut points = Vec::new();
        let mut by_speed: Vec<(f64, usize)> = rows
            .iter()
            .filter_map(|&r| t.num(rpm, r).map(|n| (n, r)))
            .collect();
        by_speed.sort_by(|a, b| a.0.total_cmp(&b.0));
        by_speed.dedup_by(|a, b| a.0 == b.0);
        for &(n, r) in &by_speed {
            for &(k, c) in &order_cols {
                points.push(OrderPoint {
                    rpm: n,
                    order: k,
                    frequency_hz: k * z1 * n / 60.0,
                    amp_um: t.num(c, r).unwrap_or(f64::NAN),
                });
            }
        }
        let modes = if res.modes.is_empty() {
            vec![ModeFrequency {
                frequency_hz: f_n,
                label: format!("f_n {} Hz", fmt_hz(f_n)),
            }]
        } else {
            res.modes
                .iter()
                .map(|m| ModeFrequency {
                    frequency_hz: f_n * m.ratio,
                    label: m.label.clone(),
                })
                .collect()
        };
        Ok(NvhData {
            pinion_teeth: z1 as u32,
            orders: order_cols.iter().map(|o| o.0).collect(),
            points,
            speeds,
            modes,
            natural_frequency_hz: f_n,
            filters: filters.iter().map(|(c, v)| format!("{c} = {v}")).collect(),
            notes,
        })
    }

    /// Largest finite amplitude (1 when none).
    pub fn max_amp(&self) -> f64 {
        let m = self
            .points
            .iter()
            .map(|p| p.amp_um)
            .filter(|a| a.is_finite())
            .fold(0.0, f64::max);
        if m > 0.0 {
            m
        } else {
            1.0
        }
    }

    /// The CSV rows: `pinion_speed_rpm, order, frequency_hz, dte_amp_um`.
    pub fn csv(&self) -> Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(vec![]);
        let e = |e: csv::Error| Error::Other(format!("campbell CSV: {e}"));
        w.write_record(["pinion_speed_rpm", "order", "frequency_hz", "dte_amp_um"])
            .map_err(e)?;
        for p in &self.points {
            w.write_record([
                format!("{}", p.rpm),
                format!("{}", p.order),
                format!("{}", p.frequency_hz),
                if p.amp_um.is_finite() {
                    format!("{}", p.amp_um)
                } else {
                    String::new()
                },
            ])
            .map_err(e)?;
        }
        w.into_inner()
            .map_err(|e| Error::Other(format!("campbell CSV: {e}")))
    }

    /// Speed where order k's ray meets frequency f \[min⁻¹\].
    pub fn crossing_rpm(&self, order: f64, f: f64) -> f64 {
        60.0 * f / (order * self.pinion_teeth as f64)
    }

    /// The subtitle: z₁ and the filters.
    pub fn subtitle(&self) -> String {
        let mut s = vec![format!("z₁ = {}", self.pinion_teeth)];
        s.extend(self.filters.iter().cloned());
        s.join(",  ")
    }
}

/// Hz with at most 4 significant digits for labels (`4419`, `23130`).
fn fmt_hz(f: f64) -> String {
    if f >= 1000.0 {
        format!("{f:.0}")
    } else {
        super::axis::fmt_tick(f)
    }
}

/// An order as text: `1`, `0.5`.
pub fn fmt_order(k: f64) -> String {
    super::axis::fmt_tick(k)
}

/// The Campbell diagram.
pub struct Campbell<'a>(pub &'a NvhData);

/// Figure size.
const SIZE: (u32, u32) = (1200, 760);

impl Figure for Campbell<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn what(&self) -> &str {
        "Campbell diagram"
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let d = self.0;
        root.fill(&WHITE)?;
        let (w, _) = root.dim_in_pixel();
        let (plot, bar) = root.split_horizontally(w - 130);
        let n1 = *d.speeds.last().unwrap_or(&1.0);
        let n0 = 0.0;
        let kmax = d.orders.iter().cloned().fold(0.0, f64::max);
        let fmax_ray = kmax * d.pinion_teeth as f64 * n1 / 60.0;
        let fmax_mode = d
            .modes
            .iter()
            .map(|m| m.frequency_hz)
            .filter(|f| *f <= 1.5 * fmax_ray)
            .fold(0.0, f64::max);
        let f1 = 1.08 * fmax_ray.max(fmax_mode);
        let x1 = 1.04 * n1;
        let mut chart = ChartBuilder::on(&plot)
            .caption(
                format!("Campbell diagram: DTE order amplitudes ({})", d.subtitle()),
                (FONT_FAMILY, 18),
            )
            .margin(15)
            .margin_right(40)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(n0..x1, 0.0..f1)?;
        let xt = super::axis::round_ticks(n0, x1, 8);
        let yt = super::axis::round_ticks(0.0, f1, 8);
        chart
            .configure_mesh()
            .x_desc("pinion speed n₁ [min⁻¹]")
            .y_desc("frequency [Hz]")
            .x_labels(xt.len().max(2))
            .y_labels(yt.len().max(2))
            .x_label_formatter(&|v| super::axis::fmt_tick3(*v))
            .y_label_formatter(&|v| super::axis::fmt_tick3(*v))
            .light_line_style(WHITE.mix(0.0))
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 16))
            .draw()?;
        // Natural frequencies: dashed horizontal lines, labels at the left above them.
        let grey = RGBColor(90, 90, 90);
        for m in d.modes.iter().filter(|m| m.frequency_hz < f1) {
            let f = m.frequency_hz;
            let steps = 60;
            chart.draw_series((0..steps).step_by(2).map(|i| {
                let a = n0 + (x1 - n0) * i as f64 / steps as f64;
                let b = n0 + (x1 - n0) * (i + 1) as f64 / steps as f64;
                PathElement::new(vec![(a, f), (b, f)], grey.stroke_width(2))
            }))?;
            chart.draw_series(std::iter::once(Text::new(
                m.label.clone(),
                (n0 + 0.01 * (x1 - n0), f + 0.035 * f1),
                (FONT_FAMILY, 14).into_font().color(&grey),
            )))?;
        }
        // Order rays and their labels (at the end of the ray or where it leaves the frame).
        for &k in &d.orders {
            let z = d.pinion_teeth as f64;
            let n_end = x1.min(60.0 * f1 / (k * z));
            let f_end = k * z * n_end / 60.0;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (n_end, f_end)],
                RGBColor(170, 170, 170).stroke_width(1),
            )))?;
            let at = if n_end < x1 {
                (n_end * 0.97, f_end * 0.97)
            } else {
                (n_end * 0.985, f_end * 0.985 + 0.01 * f1)
            };
            chart.draw_series(std::iter::once(Text::new(
                format!("{}×", fmt_order(k)),
                at,
                (FONT_FAMILY, 13).into_font().color(&BLACK),
            )))?;
        }
        // Markers: size and colour by amplitude (largest drawn last).
        let amax = d.max_amp();
        let mut pts: Vec<&OrderPoint> = d
            .points
            .iter()
            .filter(|p| p.amp_um.is_finite() && p.frequency_hz <= f1)
            .collect();
        pts.sort_by(|a, b| a.amp_um.total_cmp(&b.amp_um));
        chart.draw_series(pts.iter().map(|p| {
            let t = (p.amp_um / amax).clamp(0.0, 1.0);
            let r = 2.0 + 9.0 * t.sqrt();
            Circle::new((p.rpm, p.frequency_hz), r as i32, viridis(t).filled())
        }))?;
        colour_bar(&bar, 0.0, amax, "DTE amplitude\n[µm]", false)?;
        root.present()?;
        Ok(())
    }
}

/// A vertical colour bar from `lo` to `hi` (log10 values when `log`) with 3-digit labels.
pub(super) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    label: &str,
    log: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (_, h) = area.dim_in_pixel();
    let (top, bottom) = (70i32, h as i32 - 70);
    let (x0, x1) = (10i32, 34i32);
    let n = (bottom - top).max(1);
    for i in 0..n {
        let t = 1.0 - i as f64 / n as f64;
        area.draw(&Rectangle::new(
            [(x0, top + i), (x1, top + i + 1)],
            viridis(t).filled(),
        ))?;
    }
    area.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))?;
    let ticks = super::axis::round_ticks(lo, hi, 6);
    for v in ticks {
        let t = (v - lo) / (hi - lo);
        if !(0.0..=1.0).contains(&t) {
            continue;
        }
        let y = bottom - (t * n as f64).round() as i32;
        let text = if log {
            super::axis::fmt_tick3(10f64.powf(v))
        } else {
            super::axis::fmt_tick3(v)
        };
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 4, y)], BLACK))?;
        area.draw(&Text::new(
            text,
            (x1 + 7, y - 7),
            (FONT_FAMILY, 13).into_font().color(&BLACK),
        ))?;
    }
    for (i, line) in label.split('\n').enumerate() {
        area.draw(&Text::new(
            line.to_string(),
            (x0 - 6, top - 42 + 16 * i as i32),
            (FONT_FAMILY, 13).into_font().color(&BLACK),
        ))?;
    }
    Ok(())
}

/// `[[output.campbell]]`: a Campbell diagram of the run (`where` fixes the other axes; `name`
/// the file stem, default `campbell`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CampbellSpec {
    /// Row filters (`COL=VALUE`).
    pub filters: Vec<(String, String)>,
    /// File stem.
    pub name: Option<String>,
}

/// `[[output.order_map]]`: amplitude over speed × order (`log_color` for a log colour scale).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrderMapSpec {
    /// Row filters (`COL=VALUE`).
    pub filters: Vec<(String, String)>,
    /// File stem (default `order_map`).
    pub name: Option<String>,
    /// Log colour scale.
    pub log_color: bool,
}

/// The NVH views a sweep file asks for.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NvhSpecs {
    /// `[[output.campbell]]`.
    pub campbell: Vec<CampbellSpec>,
    /// `[[output.order_map]]`.
    pub order_maps: Vec<OrderMapSpec>,
}

impl NvhSpecs {
    /// True when none is asked for.
    pub fn is_empty(&self) -> bool {
        self.campbell.is_empty() && self.order_maps.is_empty()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ViewToml {
    #[serde(rename = "where", default)]
    filters: toml::Table,
    name: Option<String>,
    log_color: Option<bool>,
}

/// Takes `campbell` and `order_map` out of the `[output]` table (so the map parser does not
/// see them) and parses them. Errors name `output.campbell[i]`.
pub fn parse_nvh(output: Option<&mut toml::Value>) -> Result<NvhSpecs> {
    let mut specs = NvhSpecs::default();
    let Some(t) = output.and_then(|o| o.as_table_mut()) else {
        return Ok(specs);
    };
    for key in ["campbell", "order_map"] {
        let Some(v) = t.remove(key) else { continue };
        let toml::Value::Array(items) = v else {
            return Err(Error::input(
                format!("output.{key}"),
                v,
                format!("write each as an [[output.{key}]] table"),
            ));
        };
        for (i, item) in items.into_iter().enumerate() {
            let field = format!("output.{key}[{i}]");
            let f = ViewToml::deserialize(item.clone()).map_err(|e| {
                Error::input(
                    &field,
                    &item,
                    format!(
                        "{} (keys: where, name{})",
                        e.message().trim(),
                        if key == "order_map" {
                            ", log_color"
                        } else {
                            ""
                        }
                    ),
                )
            })?;
            let mut filters = vec![];
            for (c, v) in f.filters {
                let text = match v {
                    toml::Value::String(s) => s,
                    toml::Value::Integer(i) => format!("{}", i as f64),
                    toml::Value::Float(x) => format!("{x}"),
                    other => {
                        return Err(Error::input(
                            format!("{field}.where.{c}"),
                            other,
                            "must be a number or string",
                        ))
                    }
                };
                filters.push((c, text));
            }
            if key == "campbell" {
                if f.log_color.is_some() {
                    return Err(Error::input(
                        format!("{field}.log_color"),
                        "log_color",
                        "applies to [[output.order_map]] only",
                    ));
                }
                specs.campbell.push(CampbellSpec {
                    filters,
                    name: f.name,
                });
            } else {
                specs.order_maps.push(OrderMapSpec {
                    filters,
                    name: f.name,
                    log_color: f.log_color.unwrap_or(false),
                });
            }
        }
    }
    Ok(specs)
}

/// Checks the views against a (planned) results table: buildable, with the plan's resonance.
pub fn check_nvh_on(t: &ResultsTable, specs: &NvhSpecs, res: &Resonance) -> Result<()> {
    for (i, s) in specs.campbell.iter().enumerate() {
        NvhData::build(t, &s.filters, res, &format!("output.campbell[{i}]"))?;
    }
    for (i, s) in specs.order_maps.iter().enumerate() {
        NvhData::build(t, &s.filters, res, &format!("output.order_map[{i}]"))?;
    }
    Ok(())
}

/// Writes the Campbell diagram of `d` to `out` (`.png`, `.svg` or `.csv`).
pub fn write_campbell(d: &NvhData, out: &Path) -> Result<()> {
    match super::output_kind(out)? {
        "csv" => crate::io::write_atomic(out, &d.csv()?),
        _ => save(out, PlotFormat::of(out).expect("png or svg"), &Campbell(d)),
    }
}

/// Draws every view of `specs` from `results_csv` into `out_dir` as `<name>.png`, `.svg`,
/// `.csv`; returns the paths.
pub fn draw_nvh(
    results_csv: &Path,
    specs: &NvhSpecs,
    out_dir: &Path,
    res: &Resonance,
) -> Result<Vec<PathBuf>> {
    if specs.is_empty() {
        return Ok(vec![]);
    }
    let t = ResultsTable::read(results_csv)?;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut paths = vec![];
    for (i, s) in specs.campbell.iter().enumerate() {
        let d = NvhData::build(&t, &s.filters, res, &format!("output.campbell[{i}]"))?;
        let stem = s.name.clone().unwrap_or_else(|| "campbell".into());
        for ext in ["png", "svg", "csv"] {
            let p = out_dir.join(format!("{stem}.{ext}"));
            write_campbell(&d, &p)?;
            paths.push(p);
        }
    }
    for (i, s) in specs.order_maps.iter().enumerate() {
        let d = NvhData::build(&t, &s.filters, res, &format!("output.order_map[{i}]"))?;
        let stem = s.name.clone().unwrap_or_else(|| "order_map".into());
        for ext in ["png", "svg", "csv"] {
            let p = out_dir.join(format!("{stem}.{ext}"));
            super::order_map::write_order_map(&d, s.log_color, &p)?;
            paths.push(p);
        }
    }
    Ok(paths)
}

/// A column's short label (for titles).
pub fn order_label(k: f64) -> String {
    format!("order {}", fmt_order(k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_columns_parse() {
        assert_eq!(order_of_column("dte_amp_order1p5_um"), Some(1.5));
        assert_eq!(order_of_column("dte_amp_order0p5_um"), Some(0.5));
        assert_eq!(order_of_column("dte_amp_order12_um"), Some(12.0));
        assert_eq!(order_of_column("dte_amp_um"), None);
        for h in 1..=64u8 {
            let name = crate::model::spectrum::order_column_name(h);
            assert_eq!(order_of_column(&name), Some(h as f64 / 2.0));
        }
    }
}

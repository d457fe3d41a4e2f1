//! Maps as data for the HTML report ([`crate::export::html_report`]): the same cells, colours,
//! colour range, categories and resonance lines as the PNG and SVG maps (built by the same
//! `MapData` code), plus the results row behind each cell, so the page can redraw a map,
//! switch its metric and show the row under the cursor.
//!
//! The JSON form ([`map_views`]):
//! - `grids`: one per distinct (x, y, filters, reduce, hysteresis) of the maps: both axes
//!   (`values`, cell `edges`, `scale` = `linear` | `log` | `categorical`, `label`), `rows` (the
//!   results row of each cell, row-major `j * nx + i`, −1 without one; base64 of little-endian
//!   i32), `rows_down` (the down-branch row of a hysteresis map), and the resonance `lines`.
//! - `layers`: one per (grid, metric): `colors` (base64 of 3 bytes per cell, the PNG's
//!   colours), `range` (the colour bar's ends; numeric metrics), `categories` (key, legend
//!   text, colour), `title`, `subtitle`, `label`.
//! - `maps`: one per `[[output.map]]`: its file stem, its grid, its own layer and the layers the
//!   metric selector offers (the map's metric first).

use super::{Cell, MapData, MapSpec, Resonance, ResultsTable};
use crate::error::Result;
use plotters::style::RGBColor;
use serde_json::{json, Value};

/// `#rrggbb`.
pub fn hex_color(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The viridis colour map as the maps draw it, in `n` ≥ 2 evenly spaced samples (`#rrggbb`):
/// the report's colour bars.
pub fn viridis_samples(n: usize) -> Vec<String> {
    (0..n)
        .map(|i| hex_color(crate::export::figure::viridis(i as f64 / (n - 1) as f64)))
        .collect()
}

fn axis_json(a: &super::axis::Axis, label: &str) -> Value {
    let scale = match a.scale {
        super::axis::Scale::Linear => "linear",
        super::axis::Scale::Log => "log",
        super::axis::Scale::Categorical => "categorical",
    };
    json!({
        "name": a.name,
        "label": label,
        "values": a.values,
        "edges": a.edges,
        "scale": scale,
    })
}

fn rows_b64(rows: &[i32]) -> String {
    let bytes: Vec<u8> = rows.iter().flat_map(|r| r.to_le_bytes()).collect();
    crate::export::html_report::base64(&bytes)
}

/// The grid key: maps with the same key share cells and rows.
fn grid_key(spec: &MapSpec) -> String {
    format!(
        "{}|{}|{:?}|{:?}|{}",
        spec.x,
        spec.y,
        spec.filters,
        spec.reduce,
        spec.metric.starts_with(super::HYSTERESIS_PREFIX)
    )
}

/// The layer of one built map.
fn layer_json(grid: usize, metric: &str, m: &MapData) -> Value {
    let colors: Vec<u8> = m
        .cells
        .iter()
        .flat_map(|c| {
            let rgb = super::render::cell_color(m, c);
            [rgb.0, rgb.1, rgb.2]
        })
        .collect();
    let numeric = m.categories.is_empty();
    let cats: Vec<Value> = m
        .categories
        .iter()
        .map(|c| json!({"key": c.key, "label": c.label, "color": hex_color(c.color)}))
        .collect();
    let diverged = m.cells.iter().any(|c| matches!(c, Cell::Diverged));
    let no_data = m.cells.iter().any(|c| matches!(c, Cell::NoData));
    json!({
        "grid": grid,
        "metric": metric,
        "label": m.metric_label,
        "title": m.title,
        "subtitle": m.subtitle,
        "colors": crate::export::html_report::base64(&colors),
        "numeric": numeric,
        "range": if numeric { json!([m.color.0, m.color.1]) } else { Value::Null },
        "categories": cats,
        "has_diverged": diverged,
        "has_no_data": no_data,
    })
}

/// The maps `specs` of `table` as the report's JSON (see the module docs). `extra` names the
/// further metrics the selector offers on every map (those that cannot be drawn on a map's
/// grid, e.g. a text column on a reduced map, are left out of its selector). An error in one of
/// `specs` is returned (the sweep drew the same maps, so it does not happen for a finished run).
pub fn map_views(
    table: &ResultsTable,
    specs: &[MapSpec],
    resonance: &Resonance,
    extra: &[String],
) -> Result<Value> {
    let mut grid_keys: Vec<String> = vec![];
    let mut grids: Vec<Value> = vec![];
    let mut layer_keys: Vec<(usize, String)> = vec![];
    let mut layers: Vec<Value> = vec![];
    let mut maps: Vec<Value> = vec![];
    for spec in specs {
        let key = grid_key(spec);
        let (own, grid_index) = {
            let (m, g) = MapData::build_with_grid(table, spec, resonance)?;
            let gi = match grid_keys.iter().position(|k| *k == key) {
                Some(gi) => gi,
                None => {
                    let nx = g.nx();
                    let mut up = Vec::with_capacity(nx * g.ny());
                    let mut down = Vec::with_capacity(if g.nslots > 1 { nx * g.ny() } else { 0 });
                    for j in 0..g.ny() {
                        for i in 0..nx {
                            let at = |s: usize| g.slot_row(i, j, s).map_or(-1, |r| r as i32);
                            up.push(at(0));
                            if g.nslots > 1 {
                                down.push(at(1));
                            }
                        }
                    }
                    let lines: Vec<Value> = m
                        .lines
                        .iter()
                        .map(|l| json!({"on_x": l.on_x, "segments": l.segments, "label": l.label}))
                        .collect();
                    grids.push(json!({
                        "x": axis_json(&m.x, &m.x_label),
                        "y": axis_json(&m.y, &m.y_label),
                        "nx": nx,
                        "ny": g.ny(),
                        "rows": rows_b64(&up),
                        "rows_down": if down.is_empty() { Value::Null } else { json!(rows_b64(&down)) },
                        "lines": lines,
                    }));
                    grid_keys.push(key.clone());
                    grids.len() - 1
                }
            };
            (m, gi)
        };
        let mut options = vec![];
        let mut layer_of = |metric: &str, m: Option<&MapData>| -> Option<usize> {
            let range = match m {
                Some(_) => format!("{:?}", spec.color_range),
                None => "free".to_string(),
            };
            let k = (grid_index, format!("{metric}|{range}"));
            if let Some(i) = layer_keys.iter().position(|x| *x == k) {
                return Some(i);
            }
            let built;
            let m = match m {
                Some(m) => m,
                None => {
                    let mut s = spec.clone();
                    s.metric = metric.to_string();
                    s.color_range = Default::default();
                    built = MapData::build(table, &s, resonance).ok()?;
                    &built
                }
            };
            layers.push(layer_json(grid_index, metric, m));
            layer_keys.push(k);
            Some(layers.len() - 1)
        };
        let own_layer = layer_of(&spec.metric, Some(&own)).expect("built");
        options.push(own_layer);
        for e in extra {
            if *e == spec.metric {
                continue;
            }
            if let Some(l) = layer_of(e, None) {
                if !options.contains(&l) {
                    options.push(l);
                }
            }
        }
        maps.push(json!({
            "stem": spec.file_stem(),
            "grid": grid_index,
            "layer": own_layer,
            "options": options,
        }));
    }
    Ok(json!({"grids": grids, "layers": layers, "maps": maps}))
}

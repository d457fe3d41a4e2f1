//! Categories of a categorical map: the CSV key of each value, its legend text and its colour.

use crate::export::figure::{self, CONTACT_BACK, CONTACT_DRIVE, CONTACT_SEPARATED};
use plotters::style::RGBColor;

/// A legend entry of a categorical map.
#[derive(Debug, Clone)]
pub(super) struct Category {
    /// The value as written to the CSV.
    pub key: String,
    /// The legend text.
    pub label: String,
    pub color: RGBColor,
}

/// The two categories of a categorical hysteresis map.
pub(super) fn hysteresis_categories() -> Vec<Category> {
    vec![
        Category {
            key: "same".into(),
            label: "same on both branches".into(),
            color: RGBColor(166, 206, 227),
        },
        Category {
            key: "differs".into(),
            label: "differs (hysteresis)".into(),
            color: RGBColor(227, 26, 28),
        },
    ]
}

/// The categories of `metric`: those known beforehand (their legend is complete even when absent),
/// then the other keys found in the cells, sorted.
pub(super) fn categories<'a>(metric: &str, keys: impl Iterator<Item = &'a str>) -> Vec<Category> {
    let mut cats = base_categories(metric);
    let mut extra: Vec<String> = Vec::new();
    for k in keys {
        if !cats.iter().any(|c| c.key == k) && !extra.iter().any(|e| e == k) {
            extra.push(k.to_string());
        }
    }
    sort_keys(metric, &mut extra);
    for key in extra {
        let i = cats.len();
        cats.push(category(metric, &key, i));
    }
    cats
}

fn category(metric: &str, key: &str, index: usize) -> Category {
    Category {
        key: key.to_string(),
        label: category_label(metric, key),
        color: category_color(metric, key, index),
    }
}

/// Categories known before reading the cells.
fn base_categories(metric: &str) -> Vec<Category> {
    match metric {
        "regime" => ["no_impact", "single_sided", "double_sided"]
            .iter()
            .enumerate()
            .map(|(i, k)| category(metric, k, i))
            .collect(),
        _ => Vec::new(),
    }
}

/// The CSV key of a categorical value (periods as integers).
pub(super) fn category_key(metric: &str, s: &str) -> String {
    if metric == "period" {
        if let Ok(v) = s.parse::<f64>() {
            return format!("{}", v.round() as i64);
        }
    }
    s.to_string()
}

fn sort_keys(metric: &str, keys: &mut [String]) {
    if metric == "period" {
        keys.sort_by_key(|k| k.parse::<i64>().unwrap_or(i64::MAX));
    } else {
        keys.sort();
    }
}

fn category_label(metric: &str, key: &str) -> String {
    match (metric, key) {
        ("regime", "no_impact") => "no impact (always in contact)".into(),
        ("regime", "single_sided") => "single-sided impacts".into(),
        ("regime", "double_sided") => "double-sided impacts".into(),
        ("period", "0") => "none/chaotic".into(),
        ("period", k) => format!("period {k}"),
        (_, k) => k.to_string(),
    }
}

fn category_color(metric: &str, key: &str, index: usize) -> RGBColor {
    match (metric, key) {
        // The contact-state colours of the DTE plot: contact, separation, back-side impact.
        ("regime", "no_impact") => CONTACT_DRIVE,
        ("regime", "single_sided") => CONTACT_SEPARATED,
        ("regime", "double_sided") => CONTACT_BACK,
        ("period", "0") => RGBColor(25, 25, 25),
        ("period", k) => figure::categorical(k.parse::<usize>().unwrap_or(1).max(1) - 1),
        _ => figure::categorical(index),
    }
}

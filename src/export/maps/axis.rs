//! Map axes: the swept values of a column, the cell edges between them, and how the axis is
//! drawn (linear, log, or one equal cell per value), as a plotters coordinate.
//!
//! - Evenly spaced values (and axes of one or two values) are linear, with round ticks.
//! - Positive values over at least a decade that are not evenly spaced are log: geometric cell
//!   edges; ticks at the swept values when there are at most [`MAX_VALUE_TICKS`], else 1-2-5 per
//!   decade. (`backlash_um = [0.1, 0.2, 0.5, 1, 2, 5, 20]`: each value gets a fair share.)
//! - Values spanning decades that are not all positive (a zero or a sign change, such as
//!   `[0, 0.1, 1, 10]`), where the widest gap is at least ten times the narrowest, are drawn as
//!   categories: one equal cell per value, ticks at the swept values.

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::Ranged;
use std::ops::Range;

/// At most this many swept values are labelled one by one.
pub(super) const MAX_VALUE_TICKS: usize = 12;

/// How an axis is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Scale {
    Linear,
    Log,
    /// One equal cell per value.
    Categorical,
}

/// One axis: sorted distinct values, the cell edges between them, and the scale.
#[derive(Debug, Clone)]
pub(super) struct Axis {
    pub name: String,
    pub values: Vec<f64>,
    /// `values.len() + 1` edges; cell i spans `edges[i]..edges[i + 1]`.
    pub edges: Vec<f64>,
    pub scale: Scale,
}

impl Axis {
    pub fn new(name: &str, values: Vec<f64>) -> Self {
        let scale = scale_of(&values);
        let edges = edges(&values, scale);
        Axis {
            name: name.to_string(),
            values,
            edges,
            scale,
        }
    }

    pub fn range(&self) -> Range<f64> {
        self.edges[0]..self.edges[self.edges.len() - 1]
    }

    /// The plotters coordinate of this axis.
    pub fn coord(&self) -> MapAxis {
        let value_ticks = match self.scale {
            Scale::Linear => None,
            Scale::Log if self.values.len() > MAX_VALUE_TICKS => None,
            Scale::Log => Some(self.values.clone()),
            Scale::Categorical => {
                let step = self.values.len().div_ceil(MAX_VALUE_TICKS);
                Some(self.values.iter().step_by(step).copied().collect())
            }
        };
        MapAxis {
            lo: self.edges[0],
            hi: self.edges[self.edges.len() - 1],
            kind: match self.scale {
                Scale::Linear => AxisKind::Linear,
                Scale::Log => AxisKind::Log,
                Scale::Categorical => AxisKind::Categorical(self.values.clone()),
            },
            value_ticks,
        }
    }
}

/// The scale for sorted distinct `v` (see the module docs).
fn scale_of(v: &[f64]) -> Scale {
    let n = v.len();
    if n < 3 {
        return Scale::Linear;
    }
    let gaps: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
    let (gmin, gmax) = min_max(&gaps);
    if gmax <= gmin * 1.05 {
        return Scale::Linear; // evenly spaced (a linear range)
    }
    if v[0] > 0.0 && v[n - 1] / v[0] >= 10.0 {
        return Scale::Log;
    }
    if v[0] <= 0.0 && gmax >= 10.0 * gmin {
        return Scale::Categorical;
    }
    Scale::Linear
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// Cell edges: midpoints between neighbours (geometric on a log axis), the outer cells as wide
/// as their neighbours; a single value gets ±5 % (±0.5 at zero).
fn edges(values: &[f64], scale: Scale) -> Vec<f64> {
    let n = values.len();
    let mut edges = Vec::with_capacity(n + 1);
    if n == 1 {
        let v = values[0];
        let d = if v != 0.0 { 0.05 * v.abs() } else { 0.5 };
        edges.extend([v - d, v + d]);
    } else if scale == Scale::Log {
        edges.push(values[0] * (values[0] / values[1]).sqrt());
        edges.extend(values.windows(2).map(|w| (w[0] * w[1]).sqrt()));
        edges.push(values[n - 1] * (values[n - 1] / values[n - 2]).sqrt());
    } else {
        edges.push(values[0] - 0.5 * (values[1] - values[0]));
        edges.extend(values.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        edges.push(values[n - 1] + 0.5 * (values[n - 1] - values[n - 2]));
    }
    edges
}

/// How [`MapAxis`] maps a value to the drawing.
#[derive(Debug, Clone)]
pub(super) enum AxisKind {
    Linear,
    Log,
    /// Piecewise linear through value i ↦ position i + ½ of n equal cells (the arithmetic cell
    /// edges then land on whole positions).
    Categorical(Vec<f64>),
}

/// A plotters coordinate: linear, log (1-2-5 ticks per decade) or categorical, optionally
/// with ticks at the swept values.
#[derive(Debug, Clone)]
pub(super) struct MapAxis {
    pub lo: f64,
    pub hi: f64,
    pub kind: AxisKind,
    /// Ticks at these values instead of round numbers.
    pub value_ticks: Option<Vec<f64>>,
}

impl MapAxis {
    /// A linear axis over `lo..hi` with round ticks (the colour bar).
    pub fn linear(lo: f64, hi: f64) -> Self {
        MapAxis {
            lo,
            hi,
            kind: AxisKind::Linear,
            value_ticks: None,
        }
    }

    /// The position of `v` as a fraction of the axis (0 at `lo`, 1 at `hi`).
    fn fraction(&self, v: f64) -> f64 {
        match &self.kind {
            AxisKind::Linear => (v - self.lo) / (self.hi - self.lo),
            AxisKind::Log => (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln()),
            AxisKind::Categorical(values) => categorical_position(values, v) / values.len() as f64,
        }
    }
}

/// Position of `v` on n equal cells, piecewise linear through value i ↦ i + ½, extended
/// linearly beyond the first and last values.
fn categorical_position(values: &[f64], v: f64) -> f64 {
    let n = values.len();
    if n < 2 {
        return 0.5;
    }
    let i = values.partition_point(|&x| x < v).clamp(1, n - 1);
    let (a, b) = (values[i - 1], values[i]);
    (i - 1) as f64 + 0.5 + (v - a) / (b - a)
}

impl Ranged for MapAxis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*v);
        let t = if t.is_finite() {
            t.clamp(-10.0, 10.0)
        } else {
            0.0
        };
        limit.0 + (f64::from(limit.1 - limit.0) * t).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if let Some(ticks) = &self.value_ticks {
            return ticks.clone();
        }
        if matches!(self.kind, AxisKind::Log) {
            let ticks = log_ticks(self.lo, self.hi, hint.max_num_points());
            if ticks.len() >= 2 {
                return ticks;
            }
        }
        RangedCoordf64::from(self.lo..self.hi).key_points(hint)
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for MapAxis {
    fn format(v: &f64) -> String {
        fmt_label(*v) // nvh (issue 25): ≤ 3 significant digits
    }
}

/// 1-9, 1-2-5 or 1 per decade: the densest set with at most `max` ticks in `lo..hi`.
pub(super) fn log_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let sets: [&[f64]; 3] = [
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        &[1.0, 2.0, 5.0],
        &[1.0],
    ];
    let mut best = Vec::new();
    for set in sets {
        let ticks: Vec<f64> = (d0..=d1)
            .flat_map(|d| set.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect();
        if ticks.len() <= max.max(2) {
            return ticks;
        }
        best = ticks;
    }
    best
}

/// Tick text: up to 6 significant digits, trailing zeros trimmed, scientific for extremes.
pub(super) fn fmt_tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{e}");
    }
    let prec = (5 - a.log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{v:.prec$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

// --- nvh (issue 25): figures at a glance ---

/// Tick text with at most 3 significant digits (`0.162`, `1500`, `2.5e-6`).
pub(crate) fn fmt_tick3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        return format!("{m}e{e}");
    }
    let d = a.log10().floor() as i32;
    let scale = 10f64.powi(d - 2);
    let r = (v / scale).round() * scale;
    let prec = (2 - d).max(0) as usize;
    let s = format!("{r:.prec$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Round tick values (multiples of 1, 2 or 5 × 10^e) inside [lo, hi], at most `max` of them
/// (at least two where the range allows).
pub(crate) fn round_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    if hi <= lo || !lo.is_finite() || !hi.is_finite() {
        return vec![];
    }
    let raw = (hi - lo) / max.max(1) as f64;
    let e = 10f64.powf(raw.log10().floor());
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| (hi - lo) / (m * e) <= max as f64)
        .unwrap_or(10.0);
    let step = m * e;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    // i·m·10^p formed so that it rounds once (0.6, not 0.6000000000000001).
    let at = |i: i64| {
        let n = i as f64 * m;
        if e < 1.0 {
            n / (1.0 / e).round()
        } else {
            n * e
        }
    };
    (first..=last).map(at).collect()
}
/// True when `v` is written with at most 3 significant digits (`0.5`, `20`, `1.25`).
fn is_round(v: f64) -> bool {
    v != 0.0 && (fmt_tick3(v).parse::<f64>().unwrap_or(f64::NAN) - v).abs() <= 1e-9 * v.abs()
}

/// A tick label's text box along its axis \[pixels from the axis start\].
#[derive(Debug, Clone, PartialEq)]
pub struct TickBox {
    /// The tick's value.
    pub value: f64,
    /// Its label.
    pub text: String,
    /// The box's extent along the axis: `lo..hi` pixels.
    pub lo: i32,
    /// See `lo`.
    pub hi: i32,
}

/// Font size of the map's tick labels \[px\] (render.rs).
pub(super) const TICK_FONT_PX: f64 = 15.0;
/// Least gap between two tick labels \[px\].
const TICK_GAP: i32 = 6;

/// The measured (bundled font) width and height of `text` at [`TICK_FONT_PX`].
fn text_size(text: &str) -> (i32, i32) {
    crate::export::figure::register_fonts();
    let font = plotters::style::FontDesc::new(
        plotters::style::FontFamily::Name(crate::export::figure::FONT_FAMILY),
        TICK_FONT_PX,
        plotters::style::FontStyle::Normal,
    );
    match font.box_size(text) {
        Ok((w, h)) => (w as i32, h as i32),
        // No font: a generous estimate.
        Err(_) => (
            (0.62 * TICK_FONT_PX * text.chars().count() as f64) as i32,
            18,
        ),
    }
}

impl MapAxis {
    /// The ticks this axis labels before fitting: the value ticks, else round ones.
    fn candidate_ticks(&self) -> Vec<f64> {
        if let Some(t) = &self.value_ticks {
            return t.clone();
        }
        if matches!(self.kind, AxisKind::Log) {
            let t = log_ticks(self.lo, self.hi, 10);
            if t.len() >= 2 {
                return t;
            }
        }
        round_ticks(self.lo, self.hi, 10)
    }

    /// The label boxes of `ticks` on an axis `pixels` long (`horizontal`: the x axis, boxes
    /// as wide as the text; else as tall), centred on the ticks.
    pub(crate) fn label_boxes(&self, ticks: &[f64], pixels: i32, horizontal: bool) -> Vec<TickBox> {
        ticks
            .iter()
            .map(|&v| {
                let text = fmt_label(v);
                let (w, h) = text_size(&text);
                let along = if horizontal { w } else { h };
                let at = (self.fraction(v) * pixels as f64).round() as i32;
                TickBox {
                    value: v,
                    lo: at - along / 2,
                    hi: at - along / 2 + along,
                    text,
                }
            })
            .collect()
    }

    /// This axis with its ticks fitted to `pixels`: on a log axis of swept values that are not
    /// round, round 1-2-5 ticks instead; then labels thinned (every second, third, …) until no
    /// two text boxes come closer than [`TICK_GAP`].
    pub(crate) fn fitted(mut self, pixels: i32, horizontal: bool) -> Self {
        if matches!(self.kind, AxisKind::Log)
            && self
                .value_ticks
                .as_ref()
                .is_some_and(|t| !t.iter().all(|&v| is_round(v)))
        {
            let t = log_ticks(self.lo, self.hi, 10);
            if t.len() >= 2 {
                self.value_ticks = Some(t);
            }
        }
        let mut all: Vec<f64> = self
            .candidate_ticks()
            .into_iter()
            .filter(|&v| (0.0..=1.0).contains(&self.fraction(v)))
            .collect();
        // Labels that are their ticks' values: those exact at 3 significant digits, where at
        // least two are (3.08, 3.09, 3.1 rather than 3.075, 3.08, 3.085, …).
        let exact: Vec<f64> = all
            .iter()
            .copied()
            .filter(|&v| v == 0.0 || is_round(v))
            .collect();
        if exact.len() >= 2 {
            all = exact;
        }
        for step in 1..=all.len().max(1) {
            let t: Vec<f64> = all.iter().step_by(step).copied().collect();
            let b = self.label_boxes(&t, pixels, horizontal);
            if b.windows(2).all(|w| w[1].lo - w[0].hi >= TICK_GAP) {
                self.value_ticks = Some(t);
                return self;
            }
        }
        self
    }
}

/// A map tick's label: at most 3 significant digits.
pub(crate) fn fmt_label(v: f64) -> String {
    fmt_tick3(v)
}
// --- end nvh ---

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_digit_ticks_and_round_values() {
        assert_eq!(fmt_tick3(0.161877), "0.162");
        assert_eq!(fmt_tick3(0.424183), "0.424");
        assert_eq!(fmt_tick3(3.0961), "3.1");
        assert_eq!(fmt_tick3(1500.0), "1500");
        assert_eq!(fmt_tick3(12345.0), "12300");
        assert_eq!(fmt_tick3(2.5e-6), "2.5e-6");
        assert_eq!(
            round_ticks(0.0, 10.0, 5),
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
        );
        assert_eq!(round_ticks(0.3, 1.5, 8), vec![0.4, 0.6, 0.8, 1.0, 1.2, 1.4]);
    }

    #[test]
    fn log_axis_detection_and_edges() {
        let v: Vec<f64> = (0..5).map(|i| 10f64.powf(i as f64 * 0.5)).collect();
        let a = Axis::new("x", v);
        assert_eq!(a.scale, Scale::Log);
        assert!((a.edges[1] - 10f64.powf(0.25)).abs() < 1e-12);
        let b = Axis::new("x", vec![1.0, 2.0, 4.0, 5.0]);
        assert_eq!(b.scale, Scale::Linear);
        assert_eq!(b.edges, vec![0.5, 1.5, 3.0, 4.5, 5.5]);
        assert_eq!(
            log_ticks(50.0, 3000.0, 10),
            vec![50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0]
        );
    }

    #[test]
    fn lists_spanning_decades_are_log_or_categorical_with_value_ticks() {
        let paper = vec![0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 20.0];
        let a = Axis::new("backlash_um", paper.clone());
        assert_eq!(a.scale, Scale::Log);
        assert_eq!(a.coord().value_ticks, Some(paper));
        // An even range stays linear, whatever it spans.
        let lin: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(Axis::new("x", lin).scale, Scale::Linear);
        // With a zero: one equal cell per value.
        let c = Axis::new("x", vec![0.0, 0.1, 1.0, 10.0]);
        assert_eq!(c.scale, Scale::Categorical);
        let m = c.coord();
        for (i, v) in c.values.iter().enumerate() {
            assert!((m.fraction(*v) - (i as f64 + 0.5) / 4.0).abs() < 1e-12);
        }
        for (i, e) in c.edges.iter().enumerate() {
            assert!((m.fraction(*e) - i as f64 / 4.0).abs() < 1e-12, "edge {i}");
        }
    }

    #[test]
    fn ticks_read_well() {
        assert_eq!(fmt_tick(0.25), "0.25");
        assert_eq!(fmt_tick(1500.0), "1500");
        assert_eq!(fmt_tick(2e-6), "2e-6");
    }
}

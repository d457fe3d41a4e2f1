//! Pictures and tables for people: time-series plots, stiffness plots, resonance maps, and the
//! self-contained HTML report of a sweep run ([`html_report`]).
//! [`figure`] holds what they share (format, font, atomic save, palettes).

pub mod dte_plot;
pub mod figure;
pub mod html_report;
pub mod maps;
pub mod outputs;
pub mod spectrum_plot;
pub mod stats_plot;
pub mod stiffness_plot;

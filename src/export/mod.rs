//! Pictures and tables for people: time-series plots, stiffness plots, resonance maps.
//! [`figure`] holds what they share (format, font, atomic save, palettes).

pub mod dte_plot;
pub mod figure;
pub mod maps;
pub mod spectrum_plot;
pub mod stats_plot;
pub mod stiffness_plot;

//! What every plot shares: the output format chosen from the file extension (PNG or SVG), the
//! bundled font, the atomic save (drawn beside the target, then renamed), and the palettes
//! (viridis, the categorical colours, the contact-state colours).
//!
//! A plot implements [`Figure`] (its size and how it draws on any plotters backend) and is
//! written with [`save`]; nothing else in a plot module knows about backends or files.

use crate::error::{Error, Result};
use crate::model::layout::contact;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// What a drawing function returns (plotters' errors are boxed).
pub type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// Output format chosen from the path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlotFormat {
    /// `.png`
    Png,
    /// `.svg`
    Svg,
}

impl PlotFormat {
    /// The format of `path`'s extension (case-insensitive), or `None` if it is neither png nor svg.
    pub fn of(path: &Path) -> Option<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Some(PlotFormat::Png),
            Some("svg") => Some(PlotFormat::Svg),
            _ => None,
        }
    }
}

/// The format for `path`, or an input error naming `field` if the extension is neither png nor svg.
pub fn plot_format(field: &str, path: &Path) -> Result<PlotFormat> {
    PlotFormat::of(path).ok_or_else(|| {
        Error::input(
            field,
            path.display(),
            "the plot file must end in .png or .svg",
        )
    })
}

/// A picture that can be drawn on any plotters backend.
pub trait Figure {
    /// Size in pixels (PNG) or user units (SVG).
    fn size(&self) -> (u32, u32);
    /// What the figure is, for error messages ("resonance map", "DTE plot").
    fn what(&self) -> &str;
    /// Draws the whole picture on `root` (filling the background and presenting it).
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draws `fig` to `path` in `format`, atomically: the picture is written beside `path` and
/// renamed over it, so a failed drawing leaves no file and an old file stays until the new one is
/// complete.
pub fn save(path: &Path, format: PlotFormat, fig: &impl Figure) -> Result<()> {
    register_fonts();
    crate::io::write_atomic_with(path, |tmp| {
        let size = fig.size();
        let res = match format {
            PlotFormat::Png => fig.draw(BitMapBackend::new(tmp, size).into_drawing_area()),
            PlotFormat::Svg => fig.draw(SVGBackend::new(tmp, size).into_drawing_area()),
        };
        res.map_err(|e| {
            Error::Other(format!(
                "{}: drawing the {} failed: {e}",
                path.display(),
                fig.what()
            ))
        })
    })
}

/// The bundled DejaVu Sans (bitmap text needs a real font file; bundling it keeps headless
/// machines without fontconfig working).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family every plot names.
pub const FONT_FAMILY: &str = "sans-serif";

/// Makes [`FONT_FAMILY`] (normal and bold) available to plotters' bitmap backend. Idempotent;
/// [`save`] calls it.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT);
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Bold, FONT);
    });
}

// ---------------------------------------------------------------------------------------------
// Palettes.

/// Drive-flank contact (contact state (i), regime `no_impact`).
pub const CONTACT_DRIVE: RGBColor = RGBColor(31, 119, 180);
/// Separation (contact state (ii), regime `single_sided`).
pub const CONTACT_SEPARATED: RGBColor = RGBColor(255, 127, 14);
/// Back-side impact (contact state (iii), regime `double_sided`).
pub const CONTACT_BACK: RGBColor = RGBColor(214, 39, 40);

/// The colour of a contact-state code ([`crate::model::layout::contact`]).
pub fn contact_color(state: u32) -> RGBColor {
    match state {
        contact::DRIVE => CONTACT_DRIVE,
        contact::SEPARATED => CONTACT_SEPARATED,
        _ => CONTACT_BACK,
    }
}

/// Categorical colours: tab20 without its greys (grey is reserved for missing cells).
pub const CATEGORICAL: [RGBColor; 18] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(174, 199, 232),
    RGBColor(255, 187, 120),
    RGBColor(152, 223, 138),
    RGBColor(255, 152, 150),
    RGBColor(197, 176, 213),
    RGBColor(196, 156, 148),
    RGBColor(247, 182, 210),
    RGBColor(219, 219, 141),
    RGBColor(158, 218, 229),
];

/// The `i`-th categorical colour (cycling).
pub fn categorical(i: usize) -> RGBColor {
    CATEGORICAL[i % CATEGORICAL.len()]
}

/// Grid points without a row.
pub const NO_DATA: RGBColor = RGBColor(205, 205, 205);
/// Points whose integration diverged.
pub const DIVERGED: RGBColor = RGBColor(128, 128, 128);

/// Viridis at `t` ∈ \[0, 1\] (clamped), in 256 levels: adjacent equal cells merge into one
/// rectangle (smaller SVGs).
pub fn viridis(t: f64) -> RGBColor {
    let level = (t.clamp(0.0, 1.0) * 255.0).round() / 255.0;
    ViridisRGB::get_color(level)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension() {
        assert_eq!(PlotFormat::of(Path::new("a.PNG")), Some(PlotFormat::Png));
        assert_eq!(PlotFormat::of(Path::new("a.svg")), Some(PlotFormat::Svg));
        assert_eq!(PlotFormat::of(Path::new("a.jpg")), None);
        let e = plot_format("--plot", Path::new("a"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--plot") && e.contains(".png or .svg"), "{e}");
    }

    #[test]
    fn viridis_ends_and_contact_colours() {
        assert_eq!(viridis(-1.0), viridis(0.0));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(contact_color(contact::DRIVE), CONTACT_DRIVE);
        assert_eq!(contact_color(contact::BACK), CONTACT_BACK);
        assert_eq!(categorical(18), CATEGORICAL[0]);
    }
}

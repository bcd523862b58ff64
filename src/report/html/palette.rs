//! The report's colours. Series use the colour-blind-safe Okabe-Ito set; the plot frame and
//! the page's header and footer bars have colours of their own that nothing else is drawn in,
//! so a screenshot can be searched for them (tests/report_html.rs finds every plot by its
//! frame and checks its series were drawn inside it).

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// `#rrggbb`, as SVG and CSS take it.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// The 1-pixel frame around every plot area (drawn crisp, after the series, so it stays whole).
pub const FRAME: Rgb = Rgb(91, 107, 133);
/// The bars across the top and the bottom of the page.
pub const PAGE_BAR: Rgb = Rgb(23, 60, 110);
/// The measured curve.
pub const MEASURED: Rgb = Rgb(34, 34, 34);
/// The fitted simulation, and the highlighted channel in sweep plots.
pub const FITTED: Rgb = Rgb(0, 114, 178);
/// Residual stems.
pub const RESIDUAL: Rgb = Rgb(213, 94, 0);
/// The channels of a sweep plot other than the highlighted one.
pub const OTHER_CHANNEL: Rgb = Rgb(175, 175, 175);
/// The fitted floor in the per-bounce stack.
pub const FLOOR: Rgb = Rgb(204, 204, 204);
/// Gridlines inside the plot area.
pub const GRID: Rgb = Rgb(236, 236, 236);
/// Tick marks and the zero line.
pub const AXIS: Rgb = Rgb(120, 120, 120);
/// Bounce layers in the per-bounce stack, in layer order (cycled past the fifth).
pub const LAYERS: [Rgb; 5] = [
    Rgb(0, 158, 115),
    Rgb(86, 180, 233),
    Rgb(230, 159, 0),
    Rgb(204, 121, 167),
    Rgb(240, 228, 66),
];

/// The colour of layer `index`.
pub fn layer(index: usize) -> Rgb {
    LAYERS[index % LAYERS.len()]
}

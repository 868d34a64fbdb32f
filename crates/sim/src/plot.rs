//! Plotting helpers shared by the simulator's figures and the navigation experiment: every
//! figure is drawn twice, to SVG and PNG, with a font bundled in the crate (DejaVu Sans,
//! assets/DejaVuSans.ttf, licence beside it) so a machine without fonts renders text.
//!
//! - [`Figure`]: anything that can draw itself on a plotters drawing area;
//! - [`render`]: draws a figure to `STEM.svg` and `STEM.png`;
//! - [`LineChart`]: a line chart with labelled axes and a legend, the common case.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::SimError;

/// The font family name the figures use.
pub const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Default figure size in pixels.
pub const WIDTH: u32 = 1000;
pub const HEIGHT: u32 = 700;

/// Register the bundled font for ab_glyph (once per process).
pub fn register_font() {
    REGISTER.call_once(|| {
        // A font that fails to parse leaves text unrendered; nothing else can be done here,
        // and the bundled file is tested to parse (see tests).
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, FONT_BYTES);
    });
}

/// A fixed, distinguishable palette (Okabe-Ito plus extras); index wraps.
pub fn color(index: usize) -> RGBColor {
    const PALETTE: [(u8, u8, u8); 12] = [
        (0, 114, 178),
        (230, 159, 0),
        (0, 158, 115),
        (204, 121, 167),
        (86, 180, 233),
        (213, 94, 0),
        (240, 228, 66),
        (0, 0, 0),
        (128, 128, 128),
        (153, 51, 0),
        (102, 0, 204),
        (0, 102, 51),
    ];
    let (r, g, b) = PALETTE[index % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Something drawable on any plotters backend.
pub trait Figure {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String>;

    /// Pixel size.
    fn size(&self) -> (u32, u32) {
        (WIDTH, HEIGHT)
    }
}

/// Draw `figure` to `stem.svg` and `stem.png`; returns both paths.
pub fn render(figure: &impl Figure, stem: &Path) -> Result<Vec<PathBuf>, SimError> {
    register_font();
    let size = figure.size();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    let fail = |path: &Path, reason: String| SimError::Plot {
        path: path.display().to_string(),
        reason,
    };
    {
        let area = SVGBackend::new(&svg, size).into_drawing_area();
        area.fill(&WHITE).map_err(|e| fail(&svg, e.to_string()))?;
        figure.draw(&area).map_err(|e| fail(&svg, e))?;
        area.present().map_err(|e| fail(&svg, e.to_string()))?;
    }
    {
        let area = BitMapBackend::new(&png, size).into_drawing_area();
        area.fill(&WHITE).map_err(|e| fail(&png, e.to_string()))?;
        figure.draw(&area).map_err(|e| fail(&png, e))?;
        area.present().map_err(|e| fail(&png, e.to_string()))?;
    }
    Ok(vec![svg, png])
}

/// One line of a [`LineChart`].
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Palette index (see [`color`]).
    pub color: usize,
    /// Draw a dot at every point too.
    pub markers: bool,
}

/// A line chart with a title, labelled axes and a legend.
#[derive(Clone, Debug)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Put the legend in the upper left instead of the upper right.
    pub legend_left: bool,
}

impl LineChart {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> LineChart {
        LineChart {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            legend_left: false,
        }
    }

    /// Add a line (builder style).
    pub fn line(mut self, label: &str, points: Vec<(f64, f64)>, markers: bool) -> LineChart {
        let color = self.series.len();
        self.series.push(Series {
            label: label.to_string(),
            points,
            color,
            markers,
        });
        self
    }

    /// Draw to `stem.svg` and `stem.png`.
    pub fn render(&self, stem: &Path) -> Result<Vec<PathBuf>, SimError> {
        render(self, stem)
    }
}

/// Bounds of a set of points, padded so lines do not sit on the frame.
pub fn bounds<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |lo: f64, hi: f64| {
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - span * 0.05, hi + span * 0.05)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    (x0, x1, y0, y1)
}

impl Figure for LineChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (x0, x1, y0, y1) = bounds(self.series.iter().flat_map(|s| s.points.iter()));
        // Block heights and robot ids are whole numbers: label them "5", not "5.0".
        let whole_x = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .all(|(x, _)| x.fract() == 0.0);
        let x_format = |v: &f64| {
            if whole_x && v.fract() == 0.0 {
                format!("{v:.0}")
            } else {
                format!("{v}")
            }
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, 26))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&x_format)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .draw()
            .map_err(|e| e.to_string())?;
        for series in &self.series {
            let c = color(series.color);
            chart
                .draw_series(LineSeries::new(
                    series.points.iter().copied(),
                    c.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(series.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
            if series.markers {
                chart
                    .draw_series(series.points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(|e| e.to_string())?;
            }
        }
        if self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(if self.legend_left {
                    SeriesLabelPosition::UpperLeft
                } else {
                    SeriesLabelPosition::UpperRight
                })
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT, 16))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // A line chart renders to an SVG with its labels and to a PNG; the PNG's text needs the
    // bundled font (plotters' bitmap backend fails without one), so this also proves the font
    // is registered and parses.
    #[test]
    fn line_chart_renders_both_formats() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("chart");
        let files = LineChart::new("Title", "x axis", "y axis")
            .line("first", vec![(0.0, 1.0), (1.0, 2.0)], true)
            .line("second", vec![(0.0, 2.0), (1.0, 0.5)], false)
            .render(&stem)
            .unwrap();
        assert_eq!(files.len(), 2);
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        assert!(svg.contains("x axis") && svg.contains("first"));
        let png = std::fs::read(&files[1]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}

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

/// Pixels of a [`LineChart`] outside its plotting area: caption and margins above and below,
/// axis labels and margins beside (see `LineChart::draw`).
const CHART_FRAME_PX: (f64, f64) = (80.0 + 32.0, 42.0 + 50.0 + 32.0);
/// The legend's size in pixels: rows of 16-pixel text, and a short line before each label.
const LEGEND_ROW_PX: f64 = 21.0;
const LEGEND_CHAR_PX: f64 = 9.0;

impl LineChart {
    /// The top of the y range, raised when needed so that the legend, drawn in an upper corner,
    /// covers no point of any line. `size` is the figure's size in pixels.
    fn y_top_clear_of_legend(&self, size: (u32, u32), x: (f64, f64), y: (f64, f64)) -> f64 {
        let labels: Vec<&str> = self
            .series
            .iter()
            .map(|s| s.label.as_str())
            .filter(|l| !l.is_empty())
            .collect();
        let plot_w = (f64::from(size.0) - CHART_FRAME_PX.0).max(1.0);
        let plot_h = (f64::from(size.1) - CHART_FRAME_PX.1).max(1.0);
        let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
        let legend_w = 50.0 + LEGEND_CHAR_PX * longest as f64;
        let legend_h = 16.0 + LEGEND_ROW_PX * labels.len() as f64;
        // Past 60% of the height the lines would be squashed; let the legend cover them then.
        let f = (legend_h / plot_h).min(0.6);
        if labels.is_empty() || f <= 0.0 {
            return y.1;
        }
        let span_x = x.1 - x.0;
        let share = (legend_w / plot_w).min(1.0) * span_x;
        let under = |px: f64| {
            if self.legend_left {
                px <= x.0 + share
            } else {
                px >= x.1 - share
            }
        };
        let highest = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(px, py)| px.is_finite() && py.is_finite() && under(*px))
            .map(|&(_, py)| py)
            .fold(f64::NEG_INFINITY, f64::max);
        let legend_bottom = y.1 - f * (y.1 - y.0);
        if highest < legend_bottom {
            return y.1;
        }
        // The top t such that t - f (t - y0) sits a little above the highest point.
        let clear = highest + 0.02 * (y.1 - y.0);
        (clear - f * y.0) / (1.0 - f)
    }
}

impl Figure for LineChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (x0, x1, y0, y1) = bounds(self.series.iter().flat_map(|s| s.points.iter()));
        let y1 = self.y_top_clear_of_legend(area.dim_in_pixel(), (x0, x1), (y0, y1));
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

    // A legend in the upper right over flat lines that reach the right edge gets headroom: the
    // y range grows until the highest point under the legend sits below it. A line that stays
    // low, or a chart without labels, keeps its range.
    #[test]
    fn legend_gets_headroom_only_when_it_would_cover_a_line() {
        let flat = |label: &str, y: f64| (label.to_string(), vec![(0.0, y), (50.0, y)]);
        let chart = |lines: Vec<(String, Vec<(f64, f64)>)>| {
            lines
                .into_iter()
                .fold(LineChart::new("t", "x", "y"), |c, (l, p)| {
                    c.line(&l, p, false)
                })
        };
        let size = (WIDTH, HEIGHT);
        let high = chart(
            (0..10)
                .map(|i| flat(&format!("P{i} rover"), 60.0 + 4.0 * f64::from(i)))
                .collect(),
        );
        let (x0, x1, y0, y1) = bounds(high.series.iter().flat_map(|s| s.points.iter()));
        let top = high.y_top_clear_of_legend(size, (x0, x1), (y0, y1));
        assert!(top > y1, "{top} should exceed {y1}");
        let plot_h = f64::from(HEIGHT) - CHART_FRAME_PX.1;
        let legend_h = 16.0 + LEGEND_ROW_PX * 10.0;
        let legend_bottom = top - legend_h / plot_h * (top - y0);
        assert!(
            legend_bottom > 96.0,
            "legend bottom {legend_bottom} covers the line at 96"
        );

        let low = chart(vec![
            flat("a", 0.0),
            ("b".to_string(), vec![(0.0, 10.0), (5.0, 0.0), (50.0, 0.0)]),
        ]);
        let (x0, x1, y0, y1) = bounds(low.series.iter().flat_map(|s| s.points.iter()));
        assert_eq!(low.y_top_clear_of_legend(size, (x0, x1), (y0, y1)), y1);
        let unlabelled = chart(vec![flat("", 1.0)]);
        assert_eq!(
            unlabelled.y_top_clear_of_legend(size, (0.0, 50.0), (0.0, 1.0)),
            1.0
        );
    }
}

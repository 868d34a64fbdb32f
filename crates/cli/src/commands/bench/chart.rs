//! A log-log chart: each measured series as dots joined by a line, and its fitted power law as
//! a dashed line of the same colour across the measured range, with the fit in the legend.
//! Drawn to SVG and PNG by the simulator's `plot::render` (its bundled font and palette).

use std::path::{Path, PathBuf};

use navchain_sim::plot::{self, FONT, Figure};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::fit::{PowerFit, power_fit};
use crate::CliError;

/// About this many labels on a log axis of less than `WIDE_DECADES` decades, and on a wider one.
/// plotters labels every multiple within a decade when asked for many, and they overlap on a
/// wide axis; asked for few, a narrow axis gets one label.
const AXIS_LABELS_NARROW: usize = 14;
const AXIS_LABELS_WIDE: usize = 6;
const WIDE_DECADES: f64 = 1.7;

fn labels(lo: f64, hi: f64) -> usize {
    if (hi / lo).log10() > WIDE_DECADES {
        AXIS_LABELS_WIDE
    } else {
        AXIS_LABELS_NARROW
    }
}

/// Points of a fitted line (evenly spaced in log x).
const FIT_LINE_POINTS: usize = 50;

/// One measured series.
#[derive(Clone, Debug)]
pub struct Measured {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

impl Measured {
    pub fn new(label: &str, points: Vec<(f64, f64)>) -> Measured {
        Measured {
            label: label.to_string(),
            points,
        }
    }

    /// The points a log axis can show.
    fn positive(&self) -> impl Iterator<Item = &(f64, f64)> {
        self.points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
    }

    pub fn fit(&self) -> Option<PowerFit> {
        power_fit(&self.points)
    }
}

/// A log-log chart of measured series and their fits.
#[derive(Clone, Debug)]
pub struct LogLogChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Measured>,
}

/// `y = c x^b` in a legend: the constant with 3 significant digits.
pub fn law(fit: &PowerFit) -> String {
    format!("y = {} x^{:.2}", significant(fit.constant), fit.exponent)
}

/// A number with 3 significant digits, in scientific notation outside [0.01, 1e6).
pub fn significant(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude == 0.0 || !magnitude.is_finite() {
        return format!("{value}");
    }
    if !(0.01..1e6).contains(&magnitude) {
        return format!("{value:.2e}");
    }
    let digits = (2 - magnitude.log10().floor() as i32).max(0) as usize;
    format!("{value:.digits$}")
}

/// An axis label: [`significant`] without trailing zeros ("10", "0.01", "2.5e7", "1e-3").
pub fn axis_label(value: f64) -> String {
    let text = significant(value);
    let trim = |t: &str| {
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t.to_string()
        }
    };
    match text.split_once('e') {
        Some((mantissa, exponent)) => format!("{}e{exponent}", trim(mantissa)),
        None => trim(&text),
    }
}

impl LogLogChart {
    pub fn new(title: &str, x_label: &str, y_label: &str, series: Vec<Measured>) -> LogLogChart {
        LogLogChart {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series,
        }
    }

    /// Draws to `stem.svg` and `stem.png`.
    pub fn render(&self, stem: &Path) -> Result<Vec<PathBuf>, CliError> {
        plot::render(self, stem).map_err(CliError::run)
    }

    /// The axes' ranges: the points' bounds widened by a quarter of a decade on each side.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in self.series.iter().flat_map(|s| s.positive()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        // The fitted lines end at the series' first and last x, maybe off the points' y range.
        for series in &self.series {
            let Some(fit) = series.fit() else {
                continue;
            };
            for &(x, _) in series.positive() {
                let y = fit.at(x);
                if y.is_finite() && y > 0.0 {
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if x0 > x1 {
            return ((1.0, 10.0), (1.0, 10.0));
        }
        let widen = |lo: f64, hi: f64, below: f64, above: f64| {
            (lo / 10f64.powf(below), hi * 10f64.powf(above))
        };
        // The legend sits in the upper left: room above the highest point for it.
        let rows = self.series.len() as f64;
        (
            widen(x0, x1, 0.15, 0.15),
            widen(y0, y1, 0.3, 0.35 + 0.3 * rows),
        )
    }
}

impl Figure for LogLogChart {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, 26))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| e.to_string())?;
        let tick = |v: &f64| axis_label(*v);
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_labels(labels(x0, x1))
            .y_labels(labels(y0, y1))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18))
            .draw()
            .map_err(|e| e.to_string())?;
        for (index, series) in self.series.iter().enumerate() {
            let c = plot::color(index);
            let points: Vec<(f64, f64)> = series.positive().copied().collect();
            chart
                .draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(1)))
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 5, c.filled())))
                .map_err(|e| e.to_string())?
                .label(series.label.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
            let Some(fit) = series.fit() else {
                continue;
            };
            let (lo, hi) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p.0), hi.max(p.0))
                });
            let line: Vec<(f64, f64)> = (0..FIT_LINE_POINTS)
                .map(|i| {
                    let t = i as f64 / (FIT_LINE_POINTS - 1) as f64;
                    let x = lo * (hi / lo).powf(t);
                    (x, fit.at(x))
                })
                .collect();
            chart
                .draw_series(DashedLineSeries::new(line, 10, 6, c.stroke_width(3)))
                .map_err(|e| e.to_string())?
                .label(format!("fit: {}", law(&fit)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 16))
            .draw()
            .map_err(|e| e.to_string())?;
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // Three significant digits, and scientific notation for the very large and very small.
    #[test]
    fn numbers_read_with_three_digits() {
        assert_eq!(significant(1234.6), "1235");
        assert_eq!(significant(12.345), "12.3");
        assert_eq!(significant(0.012345), "0.0123");
        assert_eq!(significant(2.5e7), "2.50e7");
        assert_eq!(significant(0.0), "0");
        assert_eq!(axis_label(10.0), "10");
        assert_eq!(axis_label(0.0100), "0.01");
        assert_eq!(axis_label(2.5e7), "2.5e7");
        assert_eq!(axis_label(0.001), "1e-3");
    }

    // A chart renders both files, with its labels and the fitted law in the SVG; a series with
    // a zero (off a log axis) still draws its other points.
    #[test]
    fn renders_svg_and_png_with_the_fit() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("chart");
        let chart = LogLogChart::new(
            "t",
            "robots",
            "seconds",
            vec![
                Measured::new("wall", vec![(10.0, 1.0), (100.0, 10.0), (1000.0, 100.0)]),
                Measured::new("ledger", vec![(10.0, 0.0), (100.0, 2.0), (1000.0, 40.0)]),
            ],
        );
        let files = chart.render(&stem).unwrap();
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        assert!(
            svg.contains("robots") && svg.contains("fit: y = 0.100 x^1.00"),
            "{svg}"
        );
        let png = std::fs::read(&files[1]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}

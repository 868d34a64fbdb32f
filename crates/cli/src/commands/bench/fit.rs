//! Growth rates: a least-squares line through `(ln x, ln y)`, so `y = constant * x^exponent`.
//! Pure arithmetic, tested beside it.

/// A power law fitted to measured points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerFit {
    /// b of `y = c x^b`: how many times y grows when x grows 10-fold is `10^b`.
    pub exponent: f64,
    /// c of `y = c x^b`.
    pub constant: f64,
    /// Coefficient of determination of the line in log-log space (1 when every point is on
    /// it; 1 also when every y is the same, a flat line that explains every point).
    pub r2: f64,
    /// Points the fit used (positive x and y only).
    pub points: usize,
}

impl PowerFit {
    /// The fitted y at `x`.
    pub fn at(&self, x: f64) -> f64 {
        self.constant * x.powf(self.exponent)
    }
}

/// Least squares on `(ln x, ln y)` over the points with x > 0 and y > 0 (a log axis has no
/// room for the others). `None` with fewer than two such points or when every x is the same.
pub fn power_fit(points: &[(f64, f64)]) -> Option<PowerFit> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let mean_x = logs.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_y = logs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = logs.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
    if sxx <= f64::EPSILON {
        return None;
    }
    let exponent = sxy / sxx;
    let intercept = mean_y - exponent * mean_x;
    let ss_tot: f64 = logs.iter().map(|p| (p.1 - mean_y).powi(2)).sum();
    let ss_res: f64 = logs
        .iter()
        .map(|p| (p.1 - (intercept + exponent * p.0)).powi(2))
        .sum();
    let r2 = if ss_tot <= f64::EPSILON {
        1.0
    } else {
        1.0 - ss_res / ss_tot
    };
    Some(PowerFit {
        exponent,
        constant: intercept.exp(),
        r2,
        points: logs.len(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // Points on y = 3 x^2 give back exponent 2 and constant 3, exactly enough to read, and an
    // r2 of 1; extrapolation agrees with the law.
    #[test]
    fn recovers_an_exact_power_law() {
        let points: Vec<(f64, f64)> = [10.0, 100.0, 1000.0, 10_000.0]
            .iter()
            .map(|&x| (x, 3.0 * x * x))
            .collect();
        let fit = power_fit(&points).unwrap();
        assert!((fit.exponent - 2.0).abs() < 1e-9, "{fit:?}");
        assert!((fit.constant - 3.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.r2 - 1.0).abs() < 1e-12);
        assert!((fit.at(100_000.0) - 3e10).abs() / 3e10 < 1e-9);
    }

    // Noise lowers r2 below 1 but keeps the slope near the truth; a point at zero (no room on
    // a log axis) is left out, not turned into -inf.
    #[test]
    fn noisy_points_and_zeros() {
        let points = vec![(1.0, 1.1), (2.0, 1.9), (4.0, 4.2), (8.0, 7.7), (16.0, 0.0)];
        let fit = power_fit(&points).unwrap();
        assert_eq!(fit.points, 4);
        assert!((fit.exponent - 1.0).abs() < 0.1, "{fit:?}");
        assert!(fit.r2 < 1.0 && fit.r2 > 0.95, "{fit:?}");
    }

    // One usable point, or every x the same, has no slope.
    #[test]
    fn too_few_points_have_no_fit() {
        assert!(power_fit(&[(10.0, 1.0)]).is_none());
        assert!(power_fit(&[(10.0, 1.0), (10.0, 2.0)]).is_none());
        assert!(power_fit(&[(0.0, 1.0), (10.0, 2.0)]).is_none());
        let flat = power_fit(&[(1.0, 5.0), (10.0, 5.0)]).unwrap();
        assert!(flat.exponent.abs() < 1e-12);
    }
}

//! Small numerical helpers: Gauss–Legendre quadrature and Chebyshev interpolation.

use std::f64::consts::PI;
use std::sync::OnceLock;

/// Gauss–Legendre nodes and weights on [−1, 1] for `n` points (Newton on P_n, Golub-free).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        // Initial guess (Tricomi) then Newton.
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let (p, pm1) = if n == 1 { (z, 1.0) } else { (p1, p0) };
            dp = n as f64 * (z * p - pm1) / (z * z - 1.0);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// The 16-point rule, computed once.
pub fn gl16() -> &'static (Vec<f64>, Vec<f64>) {
    static R: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    R.get_or_init(|| gauss_legendre(16))
}

/// Composite Gauss–Legendre integral of `f` over [a, b] with `panels` panels of 16 points.
pub fn integrate(a: f64, b: f64, panels: usize, mut f: impl FnMut(f64) -> f64) -> f64 {
    let (x, w) = gl16();
    let width = (b - a) / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let lo = a + p as f64 * width;
        let mid = lo + 0.5 * width;
        let half = 0.5 * width;
        for (xi, wi) in x.iter().zip(w) {
            sum += wi * f(mid + half * xi);
        }
    }
    sum * 0.5 * width
}

/// Chebyshev interpolant of a smooth function on [a, b] (first-kind nodes, Clenshaw evaluation).
#[derive(Debug, Clone, PartialEq)]
pub struct Cheb {
    a: f64,
    b: f64,
    c: Vec<f64>,
}

impl Cheb {
    /// Interpolate `f` at `n` Chebyshev nodes of [a, b].
    pub fn new(a: f64, b: f64, n: usize, mut f: impl FnMut(f64) -> f64) -> Self {
        let fx: Vec<f64> = (0..n)
            .map(|k| {
                let t = (PI * (k as f64 + 0.5) / n as f64).cos();
                f(0.5 * (a + b) + 0.5 * (b - a) * t)
            })
            .collect();
        let c = (0..n)
            .map(|j| {
                let s: f64 = (0..n)
                    .map(|k| fx[k] * (PI * j as f64 * (k as f64 + 0.5) / n as f64).cos())
                    .sum();
                s * 2.0 / n as f64
            })
            .collect();
        Self { a, b, c }
    }

    /// The k-th of the `n` interpolation nodes on [a, b] (the order `from_values` expects).
    pub fn node(a: f64, b: f64, n: usize, k: usize) -> f64 {
        let t = (PI * (k as f64 + 0.5) / n as f64).cos();
        0.5 * (a + b) + 0.5 * (b - a) * t
    }

    /// Interpolant from the values at the nodes `Cheb::node(a, b, n, k)`, k = 0..n.
    pub fn from_values(a: f64, b: f64, fx: &[f64]) -> Self {
        let n = fx.len();
        let c = (0..n)
            .map(|j| {
                let s: f64 = (0..n)
                    .map(|k| fx[k] * (PI * j as f64 * (k as f64 + 0.5) / n as f64).cos())
                    .sum();
                s * 2.0 / n as f64
            })
            .collect();
        Self { a, b, c }
    }

    /// Value at x (extrapolates smoothly slightly outside [a, b]).
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let t = (2.0 * x - self.a - self.b) / (self.b - self.a);
        let (mut b1, mut b2) = (0.0, 0.0);
        for &ck in self.c.iter().skip(1).rev() {
            let b0 = 2.0 * t * b1 - b2 + ck;
            b2 = b1;
            b1 = b0;
        }
        t * b1 - b2 + 0.5 * self.c[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_integrates_polynomials_exactly() {
        let v = integrate(0.0, 2.0, 1, |x| x.powi(31));
        assert!((v - 2f64.powi(32) / 32.0).abs() / v < 1e-13);
        let v = integrate(0.0, 1.0, 3, |x| x.exp());
        assert!((v - (1f64.exp() - 1.0)).abs() < 1e-14);
        let (_, w) = gl16();
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
    }

    #[test]
    fn chebyshev_interpolates_smooth_functions() {
        let c = Cheb::new(0.3, 1.9, 24, |x| (1.0 + x * x).recip());
        for i in 0..=100 {
            let x = 0.3 + 1.6 * i as f64 / 100.0;
            assert!((c.eval(x) - 1.0 / (1.0 + x * x)).abs() < 1e-12);
        }
    }
}

//! The benchmark functions of the paper's Table 2 (section 3.2.4), each in
//! its textbook form and in a shifted form.
//!
//! The shifted forms exist because the DOA family pulls solutions towards
//! the origin (docs/paper-reading.md, after Kudela, "A critical problem in
//! benchmarking and analysis of evolutionary computation methods", Nature
//! Machine Intelligence 4, 2022): an optimizer with that bias "solves"
//! unshifted Rastrigin exactly and tells us nothing. A shifted function is
//! f_s(x) = f(x - o) on the same domain, with the offset o chosen so that the
//! optimum stays inside the domain and no better point enters it (see
//! [`Function::offset`]).
//!
//! Forms (n = dimension):
//! - Schwefel 2.26: f(x) = 418.9829 n - sum x_i sin(sqrt|x_i|) on
//!   [-500, 500]^n, minimum at x_i = 420.968746; the rounded constant leaves
//!   a floor of about 1.27e-5 per dimension, which is the paper's reported
//!   1D/3D value, so we report f - f* with f* that floor.
//! - Schaffer N.4: f(x, y) = 0.5 + (cos^2(sin|x^2 - y^2|) - 0.5) /
//!   (1 + 0.001 (x^2 + y^2))^2 on [-100, 100]^2, f* = 0.292579 at
//!   (0, +-1.25313) and (+-1.25313, 0). (The paper's 3.8e-5 is below f*.)
//! - Rastrigin: f(x) = 10 n + sum (x_i^2 - 10 cos(2 pi x_i)) on
//!   [-5.12, 5.12]^n, f* = 0 at the origin.

use super::Problem;
use std::f64::consts::PI;

/// A benchmark family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// Schwefel 2.26.
    Schwefel,
    /// Schaffer N.4 (2D only).
    Schaffer,
    /// Rastrigin.
    Rastrigin,
}

/// Schwefel's optimum coordinate.
pub(crate) const SCHWEFEL_X: f64 = 420.968_746_2;
/// Schaffer N.4's minimum value (at (0, 1.25313)).
pub(crate) const SCHAFFER4_MIN: f64 = 0.292_578_632_035_980;

impl Family {
    /// Name as used in tables and file names.
    pub fn name(self) -> &'static str {
        match self {
            Family::Schwefel => "schwefel2.26",
            Family::Schaffer => "schaffer4",
            Family::Rastrigin => "rastrigin",
        }
    }

    /// Half-width of the symmetric domain [-a, a]^n.
    pub(crate) fn half_width(self) -> f64 {
        match self {
            Family::Schwefel => 500.0,
            Family::Schaffer => 100.0,
            Family::Rastrigin => 5.12,
        }
    }

    /// The unshifted function.
    pub(crate) fn eval(self, x: &[f64]) -> f64 {
        self.eval_shifted(x, &vec![0.0; x.len()])
    }

    /// f(x - o), without allocating.
    pub(crate) fn eval_shifted(self, x: &[f64], o: &[f64]) -> f64 {
        let z = x.iter().zip(o).map(|(x, o)| x - o);
        match self {
            Family::Schwefel => {
                418.9829 * x.len() as f64 - z.map(|v| v * v.abs().sqrt().sin()).sum::<f64>()
            }
            Family::Schaffer => schaffer4(x[0] - o[0], x[1] - o[1]),
            Family::Rastrigin => z.map(|v| v * v - 10.0 * (2.0 * PI * v).cos() + 10.0).sum(),
        }
    }

    /// One unshifted minimiser.
    pub(crate) fn argmin(self, n: usize) -> Vec<f64> {
        match self {
            Family::Schwefel => vec![SCHWEFEL_X; n],
            Family::Schaffer => vec![0.0, 1.253_131_828_792_882],
            Family::Rastrigin => vec![0.0; n],
        }
    }

    /// The minimum value f* in n dimensions.
    pub fn minimum(self, n: usize) -> f64 {
        match self {
            Family::Schwefel => self.eval(&self.argmin(n)),
            Family::Schaffer => SCHAFFER4_MIN,
            Family::Rastrigin => 0.0,
        }
    }
}

fn schaffer4(x: f64, y: f64) -> f64 {
    let num = (((x * x - y * y).abs()).sin()).cos().powi(2) - 0.5;
    let den = (1.0 + 0.001 * (x * x + y * y)).powi(2);
    0.5 + num / den
}

/// Point i (0-based) of the golden-ratio sequence frac(i * 0.618...), in [0, 1):
/// a deterministic, evenly spread, non-constant pattern for the offsets.
fn golden(i: usize) -> f64 {
    (i as f64 * 0.618_033_988_749_895).fract()
}

/// One benchmark instance: family, dimension, shifted or not.
#[derive(Debug, Clone)]
pub struct Function {
    /// The family.
    pub family: Family,
    /// Dimension n.
    pub dim: usize,
    /// Whether the optimum is moved by [`Function::offset`].
    pub shifted: bool,
    offset: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Function {
    /// The instance; `shifted` moves the optimum by the documented offset.
    pub fn new(family: Family, dim: usize, shifted: bool) -> Function {
        let a = family.half_width();
        let offset = if shifted {
            Function::offset(family, dim)
        } else {
            vec![0.0; dim]
        };
        Function {
            family,
            dim,
            shifted,
            offset,
            lower: vec![-a; dim],
            upper: vec![a; dim],
        }
    }

    /// The shift o of the shifted form, per dimension i = 0..n (g_i =
    /// frac(0.618034 i), s_i = +1 for even i, -1 for odd i):
    /// - Rastrigin: o_i = s_i (1 + 2 g_i), |o_i| in [1, 3] inside
    ///   [-5.12, 5.12]; Rastrigin has no better point than 0 anywhere;
    /// - Schaffer N.4: o_i = 10 s_i (1 + 2 g_i), |o_i| in [10, 30]; far from
    ///   the centre the function only tends to 0.5 > f*;
    /// - Schwefel 2.26: o_i = -(50 + 100 g_i), in [-150, -50], moving the
    ///   optimum to 420.97 + o_i in [271, 371]. Its argument x - o then spans
    ///   at most [-450, 650]: the next deeper minima (near -555 and +713)
    ///   stay outside, so f* is unchanged.
    pub fn offset(family: Family, dim: usize) -> Vec<f64> {
        (0..dim)
            .map(|i| {
                let g = golden(i);
                let s = if i % 2 == 0 { 1.0 } else { -1.0 };
                match family {
                    Family::Rastrigin => s * (1.0 + 2.0 * g),
                    Family::Schaffer => 10.0 * s * (1.0 + 2.0 * g),
                    Family::Schwefel => -(50.0 + 100.0 * g),
                }
            })
            .collect()
    }

    /// f* of this instance.
    pub fn minimum(&self) -> f64 {
        self.family.minimum(self.dim)
    }

    /// A minimiser of this instance.
    #[cfg(test)]
    pub(crate) fn argmin(&self) -> Vec<f64> {
        self.family
            .argmin(self.dim)
            .iter()
            .zip(&self.offset)
            .map(|(x, o)| x + o)
            .collect()
    }

    /// Table label, e.g. `rastrigin 30D shifted`.
    pub fn label(&self) -> String {
        format!(
            "{} {}D{}",
            self.family.name(),
            self.dim,
            if self.shifted { " shifted" } else { "" }
        )
    }

    /// File-name stem, e.g. `rastrigin_30d_shifted`.
    pub fn stem(&self) -> String {
        format!(
            "{}_{}d{}",
            self.family.name(),
            self.dim,
            if self.shifted { "_shifted" } else { "" }
        )
    }
}

impl Problem for Function {
    fn dim(&self) -> usize {
        self.dim
    }
    fn lower(&self) -> &[f64] {
        &self.lower
    }
    fn upper(&self) -> &[f64] {
        &self.upper
    }
    fn cost(&self, x: &[f64]) -> f64 {
        self.family.eval_shifted(x, &self.offset)
    }
}

/// The paper's Table 2 functions: Schwefel 2.26 1D and 3D, Schaffer N.4
/// 2D, Rastrigin 6D, 30D, 50D, each unshifted then shifted.
pub(crate) fn table2() -> Vec<Function> {
    [
        (Family::Schwefel, 1),
        (Family::Schaffer, 2),
        (Family::Schwefel, 3),
        (Family::Rastrigin, 6),
        (Family::Rastrigin, 30),
        (Family::Rastrigin, 50),
    ]
    .into_iter()
    .flat_map(|(f, n)| [Function::new(f, n, false), Function::new(f, n, true)])
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_are_where_the_literature_puts_them() {
        for f in table2() {
            let x = f.argmin();
            let fx = f.cost(&x);
            assert!(
                (fx - f.minimum()).abs() < 1e-9,
                "{}: f(x*) = {fx}, f* = {}",
                f.label(),
                f.minimum()
            );
            assert!(
                x.iter().all(|v| v.abs() <= f.family.half_width()),
                "{}",
                f.label()
            );
        }
        // The rounded Schwefel constant leaves 1.2728e-5 per dimension
        // (the paper's Table 2 1D value is exactly this floor).
        let s1 = Family::Schwefel.minimum(1);
        assert!((s1 - 1.2728e-5).abs() < 1e-8, "{s1}");
        assert!((Family::Schwefel.minimum(3) - 3.0 * s1).abs() < 1e-10);
        assert!((schaffer4(0.0, 1.25313) - 0.292579).abs() < 1e-6);
    }

    #[test]
    fn no_better_point_than_the_stated_minimum_on_a_fine_scan() {
        // 1D Schwefel shifted by the largest and smallest offsets, and 2D
        // Schaffer on a grid: a scan never beats f* (so the shift let no
        // deeper basin into the domain).
        for o in [-50.0, -150.0] {
            let mut x = -500.0;
            while x <= 500.0 {
                assert!(
                    Family::Schwefel.eval_shifted(&[x], &[o]) >= Family::Schwefel.minimum(1) - 1e-9
                );
                x += 0.01;
            }
        }
        let f = Function::new(Family::Schaffer, 2, true);
        let mut best = f64::INFINITY;
        for i in 0..=400 {
            for j in 0..=400 {
                let p = [-100.0 + 0.5 * i as f64, -100.0 + 0.5 * j as f64];
                best = best.min(f.cost(&p));
            }
        }
        assert!(best >= SCHAFFER4_MIN - 1e-12);
    }

    #[test]
    fn shifted_forms_move_the_optimum_off_the_origin() {
        for f in table2().into_iter().filter(|f| f.shifted) {
            let origin = vec![0.0; f.dim];
            // Schaffer N.4 is 0.5 - f* = 0.21 at most away from its centre.
            assert!(f.cost(&origin) - f.minimum() > 0.1, "{}", f.label());
        }
        let r = Function::offset(Family::Rastrigin, 4);
        assert_eq!(r[0], 1.0);
        assert!((r[1] + (1.0 + 2.0 * 0.618_033_988_749_895)).abs() < 1e-12);
    }
}

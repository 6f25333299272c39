//! Local refinement of a best point: the Nelder–Mead simplex method with
//! the dimension-adapted coefficients of Gao & Han ("Implementing the
//! Nelder-Mead simplex algorithm with adaptive parameters", Comput. Optim.
//! Appl. 51, 2012), inside the problem's box (every trial point is
//! clamped into it). Derivative-free and deterministic: the same start
//! and budget give the same result.

use super::{clamp, Problem, Workspace};

/// The result of a polish.
#[derive(Debug, Clone)]
pub struct Polished {
    /// Best point found (the start when nothing beat it).
    pub x: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Cost evaluations spent.
    pub evals: u64,
}

/// Refine `x0` (cost `f0`) with at most `budget` evaluations. The initial
/// simplex steps each variable by `step` times its box width.
pub fn nelder_mead(problem: &dyn Problem, x0: &[f64], f0: f64, budget: u64, step: f64) -> Polished {
    let n = x0.len();
    let (lo, hi) = (problem.lower(), problem.upper());
    let mut work = Workspace::default();
    let mut evals = 0u64;
    let mut cost = |x: &mut Vec<f64>, evals: &mut u64| -> f64 {
        clamp(x, lo, hi);
        *evals += 1;
        let f = problem.cost_below_in(x, f64::INFINITY, &mut work);
        if f.is_nan() {
            f64::INFINITY
        } else {
            f
        }
    };
    if n == 0 || budget < (n as u64 + 2) {
        return Polished {
            x: x0.to_vec(),
            cost: f0,
            evals,
        };
    }
    let nf = n as f64;
    let (alpha, beta, gamma, delta) = (1.0, 1.0 + 2.0 / nf, 0.75 - 0.5 / nf, 1.0 - 1.0 / nf);
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((x0.to_vec(), f0));
    for i in 0..n {
        let mut x = x0.to_vec();
        let w = (hi[i] - lo[i]) * step;
        // Step away from the nearer bound, so the vertex differs from x0.
        x[i] += if x[i] + w <= hi[i] { w } else { -w };
        let f = cost(&mut x, &mut evals);
        simplex.push((x, f));
    }
    let mut centroid = vec![0.0; n];
    while evals + 2 <= budget {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        centroid.iter_mut().for_each(|c| *c = 0.0);
        for (x, _) in &simplex[..n] {
            for (c, v) in centroid.iter_mut().zip(x) {
                *c += v / nf;
            }
        }
        let worst = simplex[n].clone();
        let along = |t: f64| -> Vec<f64> {
            centroid
                .iter()
                .zip(&worst.0)
                .map(|(c, w)| c + t * (c - w))
                .collect()
        };
        let mut xr = along(alpha);
        let fr = cost(&mut xr, &mut evals);
        if fr < simplex[0].1 {
            let mut xe = along(alpha * beta);
            let fe = cost(&mut xe, &mut evals);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
            continue;
        }
        let (mut xc, fc_bound) = if fr < worst.1 {
            (along(alpha * gamma), fr)
        } else {
            (along(-gamma), worst.1)
        };
        let fc = cost(&mut xc, &mut evals);
        if fc < fc_bound {
            simplex[n] = (xc, fc);
            continue;
        }
        // Shrink towards the best vertex.
        if evals + n as u64 > budget {
            break;
        }
        let best = simplex[0].0.clone();
        for (x, f) in simplex.iter_mut().skip(1) {
            for (v, b) in x.iter_mut().zip(&best) {
                *v = b + delta * (*v - b);
            }
            *f = cost(x, &mut evals);
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, c) = simplex.swap_remove(0);
    if c < f0 {
        Polished { x, cost: c, evals }
    } else {
        Polished {
            x: x0.to_vec(),
            cost: f0,
            evals,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::Sphere;

    #[test]
    fn polishes_a_sphere_towards_its_minimum() {
        let p = Sphere::new(6, 1.5, 10.0);
        let x0 = vec![4.0; 6];
        let f0 = p.cost(&x0);
        let r = nelder_mead(&p, &x0, f0, 3000, 0.05);
        assert!(r.evals <= 3000);
        assert!(r.cost < f0 * 1e-4, "{} from {f0}", r.cost);
        // Deterministic.
        let again = nelder_mead(&p, &x0, f0, 3000, 0.05);
        assert_eq!(r.x, again.x);
    }

    #[test]
    fn never_returns_worse_than_the_start() {
        let p = Sphere::new(3, 0.0, 10.0);
        let x0 = vec![0.0; 3];
        let r = nelder_mead(&p, &x0, 0.0, 100, 0.05);
        assert_eq!(r.cost, 0.0);
        assert_eq!(r.x, x0);
    }
}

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
///
/// The evaluations of the initial simplex, and of a shrink, do not depend
/// on each other and run on the cores there are; the result is that of
/// evaluating them one after another, bit for bit.
pub fn nelder_mead(problem: &dyn Problem, x0: &[f64], f0: f64, budget: u64, step: f64) -> Polished {
    let n = x0.len();
    let (lo, hi) = (problem.lower(), problem.upper());
    let mut work = Workspace::default();
    let mut evals = 0u64;
    if n == 0 || budget < (n as u64 + 2) {
        return Polished {
            x: x0.to_vec(),
            cost: f0,
            evals,
        };
    }
    let nf = n as f64;
    let (alpha, beta, gamma, delta) = (1.0, 1.0 + 2.0 / nf, 0.75 - 0.5 / nf, 1.0 - 1.0 / nf);
    let mut simplex: Vec<Vertex> = Vec::with_capacity(n + 1);
    simplex.push(Vertex::new(x0.to_vec(), f0, nf));
    let around: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut x = x0.to_vec();
            let w = (hi[i] - lo[i]) * step;
            // Step away from the nearer bound, so the vertex differs from x0.
            x[i] += if x[i] + w <= hi[i] { w } else { -w };
            x
        })
        .collect();
    simplex.extend(vertices(problem, around, nf, &mut evals));
    let avx2 = crate::util::cpu::avx2();
    let mut centroid = vec![0.0; n];
    while evals + 2 <= budget {
        simplex.sort_by(|a, b| a.f.total_cmp(&b.f));
        centroid.iter_mut().for_each(|c| *c = 0.0);
        for v in &simplex[..n] {
            add_assign(&mut centroid, &v.share, avx2);
        }
        let (worst, worst_f) = (&simplex[n].x, simplex[n].f);
        let along = |t: f64| -> Vec<f64> {
            centroid
                .iter()
                .zip(worst)
                .map(|(c, w)| c + t * (c - w))
                .collect()
        };
        let mut xr = along(alpha);
        let fr = evaluate(problem, &mut xr, &mut work);
        evals += 1;
        if fr < simplex[0].f {
            let mut xe = along(alpha * beta);
            let fe = evaluate(problem, &mut xe, &mut work);
            evals += 1;
            simplex[n] = if fe < fr {
                Vertex::new(xe, fe, nf)
            } else {
                Vertex::new(xr, fr, nf)
            };
            continue;
        }
        if fr < simplex[n - 1].f {
            simplex[n] = Vertex::new(xr, fr, nf);
            continue;
        }
        let (mut xc, fc_bound) = if fr < worst_f {
            (along(alpha * gamma), fr)
        } else {
            (along(-gamma), worst_f)
        };
        let fc = evaluate(problem, &mut xc, &mut work);
        evals += 1;
        if fc < fc_bound {
            simplex[n] = Vertex::new(xc, fc, nf);
            continue;
        }
        // Shrink towards the best vertex.
        if evals + n as u64 > budget {
            break;
        }
        let best = &simplex[0].x;
        let shrunk: Vec<Vec<f64>> = simplex[1..]
            .iter()
            .map(|v| {
                v.x.iter()
                    .zip(best)
                    .map(|(x, b)| b + delta * (x - b))
                    .collect()
            })
            .collect();
        let shrunk = vertices(problem, shrunk, nf, &mut evals);
        simplex.truncate(1);
        simplex.extend(shrunk);
    }
    simplex.sort_by(|a, b| a.f.total_cmp(&b.f));
    let Vertex { x, f: c, .. } = simplex.swap_remove(0);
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

/// The cost of `x` once clamped into the box (kept clamped); NaN counts
/// as infinitely bad.
fn evaluate(problem: &dyn Problem, x: &mut [f64], work: &mut Workspace) -> f64 {
    clamp(x, problem.lower(), problem.upper());
    let f = problem.cost_below_in(x, f64::INFINITY, work);
    if f.is_nan() {
        f64::INFINITY
    } else {
        f
    }
}

/// `points` evaluated as vertices, in their order, spread over the cores.
fn vertices(problem: &dyn Problem, points: Vec<Vec<f64>>, nf: f64, evals: &mut u64) -> Vec<Vertex> {
    use rayon::prelude::*;
    *evals += points.len() as u64;
    points
        .into_par_iter()
        .map_init(Workspace::default, |work, mut x| {
            let f = evaluate(problem, &mut x, work);
            Vertex::new(x, f, nf)
        })
        .collect()
}

/// A vertex of the simplex: its point, its cost, and the point divided
/// by the dimension, its terms of the centroid (kept, so that the
/// centroid of each iteration is sums alone, in the order of the sorted
/// vertices).
struct Vertex {
    x: Vec<f64>,
    f: f64,
    share: Vec<f64>,
}

impl Vertex {
    fn new(x: Vec<f64>, f: f64, nf: f64) -> Self {
        let share = x.iter().map(|v| v / nf).collect();
        Vertex { x, f, share }
    }
}

/// `acc[i] += add[i]` for every i, in the AVX2 build when `avx2` (the
/// same sums lane by lane, so the same result to the bit).
fn add_assign(acc: &mut [f64], add: &[f64], avx2: bool) {
    #[cfg(target_arch = "x86_64")]
    if avx2 {
        // SAFETY: `avx2` comes from `cpu::avx2`, true only when the CPU
        // reported AVX2, the one feature the call needs.
        return unsafe { add_assign_avx2(acc, add) };
    }
    let _ = avx2;
    add_assign_in(acc, add);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn add_assign_avx2(acc: &mut [f64], add: &[f64]) {
    add_assign_in(acc, add);
}

#[inline(always)]
fn add_assign_in(acc: &mut [f64], add: &[f64]) {
    for (a, b) in acc.iter_mut().zip(add) {
        *a += b;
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

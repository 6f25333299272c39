//! Particle swarm optimisation, the paper's PSO baseline (Table 1: inertia
//! weight 0.9 -> 0.4 linearly, c1 = c2 = 2): the global-best swarm of
//! Kennedy & Eberhart, "Particle swarm optimization" (Proc. IEEE ICNN 1995)
//! with the linearly decreasing inertia weight of Shi & Eberhart, "A
//! modified particle swarm optimizer" (IEEE ICEC 1998) and the velocity
//! clamp of Eberhart & Shi, "Comparing inertia weights and constriction
//! factors in particle swarm optimization" (CEC 2000).
//!
//! Equations numbered here (P1-P4), per particle i and dimension j:
//! - (P1) w = w_start - (w_start - w_end) * t/T, with t/T the share of the
//!   evaluation budget spent (so the schedule ends with the budget);
//! - (P2) v_ij = w v_ij + c1 r1 (pbest_ij - x_ij) + c2 r2 (gbest_j - x_ij),
//!   r1, r2 uniform in [0, 1] drawn per dimension;
//! - (P3) velocity clamp v_ij in [-v_max_j, v_max_j], v_max_j = k (U_j - L_j)
//!   with k = 0.2 (Eberhart & Shi's "v_max about 10-20 % of the range");
//! - (P4) x_ij += v_ij, then bounds handling by absorption: a coordinate
//!   that leaves [L_j, U_j] is set on the bound and its velocity to zero,
//!   so particles do not keep pushing through a wall.
//!
//! The global best is updated as soon as a particle improves it
//! (asynchronous update, as most reference codes do). Positions,
//! velocities and personal bests are flat N x d buffers: no allocation in
//! the loop.

use super::{argmin, Evaluator, Optimizer, Rng};
use rand::Rng as _;

/// PSO settings; `Default` is the paper's Table 1 with N = 50.
#[derive(Debug, Clone, Copy)]
pub struct PsoOptions {
    /// Swarm size N.
    pub population: usize,
    /// Inertia weight at the start (P1).
    pub(crate) w_start: f64,
    /// Inertia weight at the end of the budget (P1).
    pub(crate) w_end: f64,
    /// Cognitive coefficient c1 (P2).
    pub(crate) c1: f64,
    /// Social coefficient c2 (P2).
    pub(crate) c2: f64,
    /// v_max as a share of each variable's range (P3).
    pub(crate) v_max: f64,
}

impl Default for PsoOptions {
    fn default() -> Self {
        PsoOptions {
            population: 50,
            w_start: 0.9,
            w_end: 0.4,
            c1: 2.0,
            c2: 2.0,
            v_max: 0.2,
        }
    }
}

/// The particle swarm.
pub struct Pso {
    opts: PsoOptions,
    dim: usize,
    x: Vec<f64>,
    v: Vec<f64>,
    pbest: Vec<f64>,
    pbest_f: Vec<f64>,
    gbest: Vec<f64>,
    gbest_f: f64,
    lower: Vec<f64>,
    upper: Vec<f64>,
    vmax: Vec<f64>,
}

impl Pso {
    /// A swarm with the given settings (at least one particle).
    pub fn new(opts: PsoOptions) -> Pso {
        Pso {
            opts: PsoOptions {
                population: opts.population.max(1),
                ..opts
            },
            dim: 0,
            x: Vec::new(),
            v: Vec::new(),
            pbest: Vec::new(),
            pbest_f: Vec::new(),
            gbest: Vec::new(),
            gbest_f: f64::INFINITY,
            lower: Vec::new(),
            upper: Vec::new(),
            vmax: Vec::new(),
        }
    }

    /// (P1): the inertia weight at run progress p in [0, 1].
    pub(crate) fn inertia(&self, p: f64) -> f64 {
        self.opts.w_start - (self.opts.w_start - self.opts.w_end) * p.clamp(0.0, 1.0)
    }
}

impl Optimizer for Pso {
    fn name(&self) -> &'static str {
        "pso"
    }

    fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng) {
        self.lower = ev.problem().lower().to_vec();
        self.upper = ev.problem().upper().to_vec();
        let d = self.lower.len();
        self.dim = d;
        self.vmax = self
            .lower
            .iter()
            .zip(&self.upper)
            .map(|(l, u)| self.opts.v_max * (u - l))
            .collect();
        let n = self.opts.population;
        self.x = vec![0.0; n * d];
        self.v = vec![0.0; n * d];
        self.pbest_f = Vec::with_capacity(n);
        for i in 0..n {
            let row = i * d..(i + 1) * d;
            for j in 0..d {
                self.x[i * d + j] =
                    self.lower[j] + (self.upper[j] - self.lower[j]) * rng.random::<f64>();
                // Initial velocities uniform in [-v_max, v_max].
                self.v[i * d + j] = self.vmax[j] * (2.0 * rng.random::<f64>() - 1.0);
            }
            let Some(f) = ev.eval(&mut self.x[row]) else {
                break;
            };
            self.pbest_f.push(f);
        }
        let n = self.pbest_f.len();
        self.x.truncate(n * d);
        self.v.truncate(n * d);
        self.pbest = self.x.clone();
        if n > 0 {
            let g = argmin(&self.pbest_f);
            self.gbest = self.pbest[g * d..(g + 1) * d].to_vec();
            self.gbest_f = self.pbest_f[g];
        }
    }

    fn iterate(&mut self, _t: usize, ev: &mut Evaluator, rng: &mut Rng) {
        let n = self.pbest_f.len();
        if n == 0 {
            return;
        }
        let d = self.dim;
        let w = self.inertia(ev.progress());
        for i in 0..n {
            self.fly(i, w, rng);
            // A particle's cost matters only when it beats its own best.
            let row = &mut self.x[i * d..(i + 1) * d];
            let Some(f) = ev.eval_below(row, self.pbest_f[i]) else {
                return;
            };
            self.remember(i, f);
        }
    }
}

impl Pso {
    /// (P2)-(P4) for particle i: new velocity, then position with
    /// absorbing walls.
    fn fly(&mut self, i: usize, w: f64, rng: &mut Rng) {
        let (c1, c2) = (self.opts.c1, self.opts.c2);
        for j in 0..self.dim {
            let k = i * self.dim + j;
            let (r1, r2) = (rng.random::<f64>(), rng.random::<f64>());
            // (P2) and (P3).
            let v = w * self.v[k]
                + c1 * r1 * (self.pbest[k] - self.x[k])
                + c2 * r2 * (self.gbest[j] - self.x[k]);
            let v = v.clamp(-self.vmax[j], self.vmax[j]);
            // (P4) with absorbing walls.
            let x = self.x[k] + v;
            if x < self.lower[j] {
                self.x[k] = self.lower[j];
                self.v[k] = 0.0;
            } else if x > self.upper[j] {
                self.x[k] = self.upper[j];
                self.v[k] = 0.0;
            } else {
                self.x[k] = x;
                self.v[k] = v;
            }
        }
    }

    /// Particle i's personal and the global best after its cost f.
    fn remember(&mut self, i: usize, f: f64) {
        if f >= self.pbest_f[i] {
            return;
        }
        let row = i * self.dim..(i + 1) * self.dim;
        self.pbest_f[i] = f;
        self.pbest[row.clone()].copy_from_slice(&self.x[row.clone()]);
        if f < self.gbest_f {
            self.gbest_f = f;
            self.gbest.copy_from_slice(&self.x[row]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::check_on_spheres;

    #[test]
    fn early_stops_change_nothing() {
        for population in [3, 30] {
            crate::optim::testing::check_early_stops_change_nothing(|| {
                Box::new(Pso::new(PsoOptions {
                    population,
                    ..Default::default()
                }))
            });
        }
    }

    #[test]
    fn converges_on_spheres_within_budget_and_bounds() {
        check_on_spheres(
            || {
                Box::new(Pso::new(PsoOptions {
                    population: 30,
                    ..Default::default()
                }))
            },
            1e-6,
            1e-1,
        );
    }

    #[test]
    fn inertia_falls_linearly_from_0_9_to_0_4() {
        let p = Pso::new(PsoOptions::default());
        assert!((p.inertia(0.0) - 0.9).abs() < 1e-12);
        assert!((p.inertia(0.5) - 0.65).abs() < 1e-12);
        assert!((p.inertia(1.0) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn particles_on_a_wall_stop_there() {
        // Optimum outside the box: the swarm must sit on the bound, never past it.
        let p = crate::optim::testing::Sphere::new(3, 150.0, 100.0);
        let mut ev = Evaluator::new(&p, 2000);
        let mut rng = crate::optim::rng(4);
        let mut pso = Pso::new(PsoOptions::default());
        pso.init(&mut ev, &mut rng);
        for t in 0..30 {
            pso.iterate(t, &mut ev, &mut rng);
            assert!(pso.x.iter().all(|v| (-100.0..=100.0).contains(v)));
        }
        assert!(ev.best_x().iter().all(|v| (v - 100.0).abs() < 1.0));
    }
}

//! Profiles and optimizers, and what each profile asks of the planner
//! when the mission file leaves a setting at 0 or absent.
//!
//! The resolution is total: every (file, profile) pair gives one
//! algorithm, one budget and one restart count, with the file's explicit
//! value always winning over the profile's default.

use super::PlannerConfig;
use serde::{Deserialize, Serialize};

/// What the planner optimises, and how long.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Built for flying: an objective along the whole curve's arc length,
    /// decision variables in the start–goal frame, a converged budget, a
    /// local polish and a final lift to full clearance (`dhole plan`'s
    /// default).
    Flight,
    /// The paper's method exactly: fitness at u-uniform samples, absolute
    /// control points, N x T evaluations (`dhole compare`'s default).
    Paper,
}

impl Profile {
    /// Lower-case name as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Flight => "flight",
            Profile::Paper => "paper",
        }
    }
}

/// The flight profile's default optimizer.
pub(crate) const FLIGHT_ALGORITHM: Algorithm = Algorithm::Pso;
/// Evaluations the flight profile's optimizer gets when `planner.budget`
/// is 0 (see docs/planner.md for the measurement that chose it).
pub const FLIGHT_BUDGET: u64 = 20_000;
/// Independent optimizer runs of the flight profile (see
/// [`PlannerConfig::restarts`]).
pub(crate) const FLIGHT_RESTARTS: usize = 2;
/// Evaluations of the flight profile's local polish after the optimizer.
pub(crate) const FLIGHT_POLISH: u64 = 4_000;

/// Optimizer choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Improved Dhole Optimization Algorithm (the paper's method).
    Idoa,
    /// The original Dhole Optimization Algorithm.
    Doa,
    /// Real-coded genetic algorithm (baseline).
    Ga,
    /// ACO_R, ant colony optimisation for continuous domains (baseline).
    Aco,
    /// Particle swarm optimisation (baseline).
    Pso,
}

impl Algorithm {
    /// Lower-case name as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Idoa => "idoa",
            Algorithm::Doa => "doa",
            Algorithm::Ga => "ga",
            Algorithm::Aco => "aco",
            Algorithm::Pso => "pso",
        }
    }
}

impl PlannerConfig {
    /// The optimizer under `profile`: `algorithm` when set, else the
    /// profile's default (paper: IDOA, the paper's method; flight: the
    /// algorithm that planned best in the flight-profile experiment,
    /// docs/planner.md).
    pub fn algorithm_for(&self, profile: Profile) -> Algorithm {
        self.algorithm.unwrap_or(match profile {
            Profile::Paper => Algorithm::Idoa,
            Profile::Flight => FLIGHT_ALGORITHM,
        })
    }

    /// The evaluation budget of the optimizer under `profile`: `budget`
    /// when set, else the profile's default (paper: N x T).
    pub fn budget_for(&self, profile: Profile) -> u64 {
        match profile {
            Profile::Paper => self.budget(),
            Profile::Flight if self.budget > 0 => self.budget,
            Profile::Flight => FLIGHT_BUDGET,
        }
    }

    /// Independent optimizer runs under the flight profile.
    pub fn restarts(&self) -> usize {
        if self.restarts > 0 {
            self.restarts
        } else {
            FLIGHT_RESTARTS
        }
    }

    /// The evaluation budget every algorithm gets under the paper profile.
    pub fn budget(&self) -> u64 {
        if self.budget > 0 {
            self.budget
        } else {
            (self.population * self.iterations) as u64
        }
    }
}

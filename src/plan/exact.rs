//! `exact`: every discrete choice (kinds for open slots within the inventory, and the
//! assignment of slots to vertices), each with the continuous solve; the reference that
//! measures the relaxation's gap.

use super::choices::open_slots;
use super::enumeration::{all_choices, candidate, least_errors};
use super::instance::Instance;
use super::{Candidate, PlanError, Planner};

/// Settings of the exact planner.
#[derive(Debug, Clone)]
pub struct Exact {
    /// Most discrete choices enumerated; beyond it the best found is returned, marked as cut.
    /// Default 50,000.
    pub max_choices: usize,
    /// Largest swarm enumerated; larger problems are reported `too large`. Default 12.
    pub max_robots: usize,
    /// Runners-up handed on to be made in whole steps. Default 3.
    pub runners_up: usize,
}

impl Default for Exact {
    fn default() -> Self {
        Exact {
            max_choices: 50_000,
            max_robots: 12,
            runners_up: 3,
        }
    }
}

impl Planner for Exact {
    fn name(&self) -> &'static str {
        "exact"
    }

    /// Every runner-up: shortening can reorder them.
    fn shortened(&self, _n: usize) -> usize {
        1 + self.runners_up
    }

    fn whole_step_variants(&self) -> Option<usize> {
        Some(usize::MAX)
    }

    /// With obstacles and no discrete choice (and within its size), the default maneuver
    /// planner's plan.
    fn same_plan_as(&self, problem: &crate::problem::Problem) -> Option<&'static str> {
        super::plans_as_maneuver(self, problem)
            .filter(|&n| n <= self.max_robots)
            .map(|_| "maneuver")
    }

    fn plans_around_obstacles(&self) -> bool {
        true
    }

    fn refuses(&self, inst: &Instance) -> Option<PlanError> {
        (inst.n() > self.max_robots).then(|| {
            PlanError::TooLarge(format!(
                "too large for exact (n = {}, limit {})",
                inst.n(),
                self.max_robots
            ))
        })
    }

    fn plan(&self, inst: &Instance) -> Result<Candidate, PlanError> {
        if let Some(e) = self.refuses(inst) {
            return Err(e);
        }
        if open_slots(inst).len() > inst.kinds.iter().map(|k| k.count).sum::<usize>() {
            return Err(PlanError::Infeasible(
                "more robots need a pivot separation than the inventory holds".into(),
            ));
        }
        let (choices, whole) = all_choices(inst, self.max_choices);
        let least = least_errors(inst, &choices, f64::INFINITY);
        candidate(inst, (&choices, whole), least, self.runners_up)
    }
}

//! `exact`: every discrete choice (kinds for open slots within the inventory, and the
//! assignment of slots to vertices), each with the continuous solve; the reference that
//! measures the relaxation's gap.

use super::choices::open_slots;
use super::enumeration::{all_choices, candidate, least_errors};
use super::instance::Instance;
use super::settings::{at_most, within, SettingsError, MAX_RUNNERS_UP};
use super::{Candidate, PlanError, Planner};

/// Settings of the exact planner, each with its default; [`Exact::validate`] checks them.
#[derive(Debug, Clone)]
pub struct Exact {
    /// Most discrete choices enumerated, from 1 to [`MAX_CHOICES`]; beyond it the best found
    /// is returned, marked as cut. Default 50,000.
    pub max_choices: usize,
    /// Largest swarm enumerated, from 1 to [`MAX_ROBOTS`]; larger problems are reported
    /// `too large`. Default 12.
    pub max_robots: usize,
    /// Runners-up handed on to be made in whole steps, at most
    /// [`MAX_RUNNERS_UP`]. Default 3.
    pub runners_up: usize,
}

/// Most choices an enumeration may list (each is held while the bound orders them).
pub const MAX_CHOICES: usize = 1_000_000;

/// Largest swarm exact may enumerate: the assignments alone grow as n!.
pub const MAX_ROBOTS: usize = 12;

impl Default for Exact {
    fn default() -> Self {
        Exact {
            max_choices: 50_000,
            max_robots: MAX_ROBOTS,
            runners_up: 3,
        }
    }
}

impl Exact {
    /// Whether every setting is within its documented range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        within("max_choices", self.max_choices, 1, MAX_CHOICES)?;
        within("max_robots", self.max_robots, 1, MAX_ROBOTS)?;
        at_most("runners_up", self.runners_up, MAX_RUNNERS_UP)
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
        if let Err(e) = self.validate() {
            return Some(PlanError::Failed(e.to_string()));
        }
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

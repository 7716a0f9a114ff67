//! The passes that make a plan, as values: a plan names those that made it, summary.csv and
//! runs.csv list them, and compare.md counts the plans each helped make.

/// The passes, in the order they run. Where a plan came from: the core; a planner's search
/// (its first choice, then what improved it); the pipeline's options (the planner's choice, a
/// runner-up, a variant made for whole steps; a re-plan with room for split tumbles). What
/// changed it after: the least-turn split of legs, the shortenings. A pass is named only where
/// it changed the plan: ties keep the earlier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Pass {
    /// The whole-step core: on an instance that leaves nothing to choose, and on given starts
    /// to the (A, B) of the planner's choice.
    Core,
    /// The one discrete choice there is, solved.
    Single,
    /// Every discrete choice's least error, then the best by time ([`super::enumeration`]).
    Enumeration,
    /// The rounding of the sector relaxations' weights (`relaxed`).
    Rounding,
    /// The dive that branches on the discrete choices (`relaxed`).
    Dive,
    /// The choices in the order of their bound programs (`relaxed`).
    BestFirst,
    /// Pairwise swaps and kind exchanges (`relaxed`).
    Swaps,
    /// Chains of free regions around the obstacles (`maneuver`).
    FreeRegions,
    /// The planner's own choice, its continuous legs made whole.
    Choice,
    /// A runner-up choice of the planner, made whole.
    RunnerUp,
    /// A variant made for whole steps (whole tumble legs, aimed legs).
    Variant,
    /// The plan again with room for split tumbles, after the first left the workspace.
    Repair,
    /// Legs split so the swarm turns least (rather than mirrored).
    LeastTurnSplit,
    /// A shorter schedule with the same (A, B), fitted alone.
    Shortening,
    /// The same with the robots' distances and the walls in the fit.
    ShorteningWithRoom,
    /// The same with fits that go on past 30 iterations.
    PatientShortening,
}

impl Pass {
    /// Every pass, in order.
    pub const ALL: [Pass; 16] = [
        Pass::Core,
        Pass::Single,
        Pass::Enumeration,
        Pass::Rounding,
        Pass::Dive,
        Pass::BestFirst,
        Pass::Swaps,
        Pass::FreeRegions,
        Pass::Choice,
        Pass::RunnerUp,
        Pass::Variant,
        Pass::Repair,
        Pass::LeastTurnSplit,
        Pass::Shortening,
        Pass::ShorteningWithRoom,
        Pass::PatientShortening,
    ];

    /// The pass's name in CSV files and compare.md.
    pub fn as_str(self) -> &'static str {
        match self {
            Pass::Core => "core",
            Pass::Single => "single",
            Pass::Enumeration => "enumeration",
            Pass::Rounding => "rounding",
            Pass::Dive => "dive",
            Pass::BestFirst => "best-first",
            Pass::Swaps => "swaps",
            Pass::FreeRegions => "free-regions",
            Pass::Choice => "choice",
            Pass::RunnerUp => "runner-up",
            Pass::Variant => "variant",
            Pass::Repair => "repair",
            Pass::LeastTurnSplit => "least-turn-split",
            Pass::Shortening => "shortening",
            Pass::ShorteningWithRoom => "shortening-with-room",
            Pass::PatientShortening => "patient-shortening",
        }
    }
}

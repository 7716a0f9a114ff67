//! magswarm: motion planning for swarms of magnetically actuated millirobots that all feel one
//! uniform field.
//!
//! Data flows one way: a problem file ([`input`]) becomes a [`Problem`]; a motion
//! [`Schedule`] of [`Primitive`]s is simulated exactly ([`sim`]); results are exported
//! ([`export`]). Robot `i` is always at `p_i(0) + s_i A + t_i B` ([`sim::UnitState`]).

pub mod batch;
pub mod closed_form;
pub mod compare;
pub mod controllability;
pub mod export;
pub mod field;
pub mod figure;
pub mod generate;
pub mod geometry;
pub mod input;
pub mod motion;
pub mod pipeline;
pub mod plan;
pub mod problem;
pub mod report;
pub mod robot;
pub mod sim;
pub mod solver;
pub mod status;
pub mod verify;

pub use geometry::Point;
pub use input::{load_problem, load_schedule, InputError};
pub use motion::{PivotEnd, Primitive, Schedule, Step, TumbleSense};
pub use problem::Problem;
pub use robot::{Design, Footprint, Robot};
pub use sim::{SimError, Simulator, SwarmState, Trajectory, UnitState};

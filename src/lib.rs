//! magswarm: motion planning for swarms of magnetically actuated millirobots that all feel one
//! uniform field.
//!
//! Data flows one way: a problem file is read and validated ([`input`]) into a [`Problem`]
//! ([`problem`]); a planner ([`plan`], all behind one trait) makes the discrete and continuous
//! choices and the whole-step [`Schedule`] of [`Primitive`]s; the [`pipeline`] verifies the
//! plan by exact simulation ([`verify`] over [`sim`]), makes the coil field ([`field`]) and
//! reports a [`status::Status`]; results are exported ([`export`], [`figure`]). [`batch`] runs
//! many problems and writes `summary.csv`; [`compare`] runs planners against each other on the
//! library and on [`generate`]d instances. Robot `i` is always at `p_i(0) + s_i A + t_i B`
//! ([`sim::UnitState`]).
//!
//! The ground floor (`geometry`, `robot`, `motion`, `sim`, `field`, `solver`, `status`) depends
//! on nothing above it; nothing reaches back up the flow.

pub mod batch;
pub mod calibrate;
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
pub mod robustness;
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

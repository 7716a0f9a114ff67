//! The one integration-test binary (as ripgrep's `tests/tests.rs`): each module tests one part
//! of magswarm, most by driving the real executable in temporary folders.

mod cli;
mod compare;
mod export;
mod field;
mod figure;
mod fuzz;
mod hardening;
mod input;
mod maneuvers;
mod model;
mod planning;
mod planted;
mod robustness;
mod util;

//! What is wrong with a planner's settings: each planner's settings (as Clarabel's) have
//! documented defaults and ranges, and a planner checks them before it plans.

use thiserror::Error;

/// A setting outside its documented range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("setting `{setting}` is {value}: {expected}")]
pub struct SettingsError {
    pub setting: &'static str,
    pub value: String,
    pub expected: String,
}

/// Most runners-up a planner hands on: each is made in whole steps and verified.
pub const MAX_RUNNERS_UP: usize = 16;

/// `Ok` when `holds`, else the error that `setting` is `value` where `expected` was wanted.
fn check(
    holds: bool,
    setting: &'static str,
    value: impl ToString,
    expected: impl FnOnce() -> String,
) -> Result<(), SettingsError> {
    if holds {
        return Ok(());
    }
    Err(SettingsError {
        setting,
        value: value.to_string(),
        expected: expected(),
    })
}

/// `value` of `setting` is at most `most`.
pub(crate) fn at_most(
    setting: &'static str,
    value: usize,
    most: usize,
) -> Result<(), SettingsError> {
    check(value <= most, setting, value, || format!("at most {most}"))
}

/// `value` of `setting` lies in `least..=most`.
pub(crate) fn within(
    setting: &'static str,
    value: usize,
    least: usize,
    most: usize,
) -> Result<(), SettingsError> {
    check((least..=most).contains(&value), setting, value, || {
        format!("from {least} to {most}")
    })
}

/// `value` of `setting` is finite and in `(0, most]`.
pub(crate) fn positive_up_to(
    setting: &'static str,
    value: f64,
    most: f64,
) -> Result<(), SettingsError> {
    check(value > 0.0 && value <= most, setting, value, || {
        format!("above 0 and at most {most}")
    })
}

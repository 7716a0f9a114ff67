//! How a problem ended with one planner: the words of `summary.csv`'s `status` column and of a
//! problem file's `[expect]` table.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// How planning (and writing the plan) ended.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default,
)]
pub enum Status {
    /// Verified, every robot within 1e-6 mm of its target.
    #[default]
    #[serde(rename = "solved")]
    Solved,
    /// Verified, with the least pattern error found (reported).
    #[serde(rename = "approximate")]
    Approximate,
    /// No plan: the reason says why.
    #[serde(rename = "infeasible")]
    Infeasible,
    /// A plan was made but its simulation broke a limit.
    #[serde(rename = "failed verification")]
    FailedVerification,
    /// The planner (or the step synthesis) gave up, or panicked.
    #[serde(rename = "failed")]
    Failed,
    /// The problem (or its plan) is larger than the planner or the pipeline takes.
    #[serde(rename = "too large")]
    TooLarge,
    /// The planner does not handle this kind of problem (the reason says why); not run.
    #[serde(rename = "not applicable")]
    NotApplicable,
    /// The problem file was refused.
    #[serde(rename = "invalid")]
    Invalid,
    /// A verified plan whose files could not be written.
    #[serde(rename = "export failed")]
    ExportFailed,
}

impl Status {
    /// Every status, in the order above.
    pub const ALL: [Status; 9] = [
        Status::Solved,
        Status::Approximate,
        Status::Infeasible,
        Status::FailedVerification,
        Status::Failed,
        Status::TooLarge,
        Status::NotApplicable,
        Status::Invalid,
        Status::ExportFailed,
    ];

    /// The word files use.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Approximate => "approximate",
            Status::Infeasible => "infeasible",
            Status::FailedVerification => "failed verification",
            Status::Failed => "failed",
            Status::TooLarge => "too large",
            Status::NotApplicable => "not applicable",
            Status::Invalid => "invalid",
            Status::ExportFailed => "export failed",
        }
    }

    /// A verified plan: solved or approximate.
    pub fn verified(self) -> bool {
        matches!(self, Status::Solved | Status::Approximate)
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Status {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Status::ALL
            .into_iter()
            .find(|v| v.as_str() == s)
            .ok_or_else(|| {
                let words: Vec<String> = Status::ALL.iter().map(|v| format!("'{v}'")).collect();
                format!("unknown status '{s}' (known: {})", words.join(", "))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_round_trip() {
        for s in Status::ALL {
            assert_eq!(s.as_str().parse::<Status>(), Ok(s));
            let word = toml::Value::try_from(s).unwrap();
            assert_eq!(word.as_str(), Some(s.as_str()));
        }
        assert!("solve".parse::<Status>().is_err());
    }
}

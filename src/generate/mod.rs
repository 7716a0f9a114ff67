//! Seeded random problem instances, named `KIND-nN-sSEED` (e.g. `designed-n6-s42`):
//!
//! - [`pattern`]: [`InstanceKind::Designed`] (the paper's setting: robots from an inventory,
//!   starts designed in a band, a final place) and [`InstanceKind::Given`] (given separations
//!   and starts), for `n` = [`MIN_ROBOTS`]..=[`MAX_ROBOTS`] robots;
//! - [`reverse`]: [`InstanceKind::Reverse`], the paper's reverse maneuver through a channel,
//!   always two robots.
//!
//! The random numbers come from ChaCha8 ([`rand_chacha::ChaCha8Rng`]) keyed with (`seed`,
//! kind, `n`), drawn through [`rand::Rng`]; ChaCha8's stream is portable, so with the pinned
//! crate versions (rand 0.8, rand_chacha 0.3) an instance depends on these three values only.
//! Coordinates are rounded to 0.001 mm, so the files [`write_files`] writes have short numbers
//! ([`crate::input::to_toml`]).

pub mod pattern;
pub mod reverse;

use crate::export::{self, ExportError};
use crate::problem::Problem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// Fewest robots an instance may have.
pub const MIN_ROBOTS: usize = 2;
/// Most robots an instance may have (the speed benches plan designed-start patterns of a
/// thousand).
pub const MAX_ROBOTS: usize = 1000;

/// The kinds of generated instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InstanceKind {
    /// Robots from an inventory, starts designed in a band, a final place (the paper's setting).
    Designed,
    /// Given separations (3, 5, 7, 9 mm in turn) and given starts.
    Given,
    /// Two secondary robots above a wall with one channel, to end below it (the paper's
    /// reverse maneuver, Fig. 10). Always two robots.
    Reverse,
}

impl InstanceKind {
    /// Every kind.
    pub const ALL: [InstanceKind; 3] = [
        InstanceKind::Designed,
        InstanceKind::Given,
        InstanceKind::Reverse,
    ];
    /// The two pattern kinds, which take any number of robots.
    pub const PATTERNS: [InstanceKind; 2] = [InstanceKind::Designed, InstanceKind::Given];

    /// `"designed"`, `"given"` or `"reverse"`.
    pub fn as_str(self) -> &'static str {
        match self {
            InstanceKind::Designed => "designed",
            InstanceKind::Given => "given",
            InstanceKind::Reverse => "reverse",
        }
    }

    /// Robots of this kind's instance for a requested `n` (the reverse kind always has two).
    pub fn robots(self, n: usize) -> usize {
        match self {
            InstanceKind::Reverse => 2,
            _ => n,
        }
    }

    /// The kind's word in the random stream's key.
    fn tag(self) -> u64 {
        match self {
            InstanceKind::Designed => 1,
            InstanceKind::Given => 2,
            InstanceKind::Reverse => 3,
        }
    }
}

impl fmt::Display for InstanceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for InstanceKind {
    type Err = GenerateError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        InstanceKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| GenerateError::UnknownKind(s.to_string()))
    }
}

/// Why no instance was generated.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GenerateError {
    #[error("{0} robots: generated instances have {MIN_ROBOTS} to {MAX_ROBOTS} robots")]
    RobotCount(usize),
    #[error("unknown instance kind '{0}' (known: designed, given, reverse)")]
    UnknownKind(String),
    /// The written file does not read back (a generator bug).
    #[error("{name}: the generated file does not read back: {why}")]
    Unreadable { name: String, why: String },
}

/// Why [`write_files`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{0}")]
    Generate(#[from] GenerateError),
    #[error("{0}")]
    Export(#[from] ExportError),
}

/// The instance name `KIND-nN-sSEED`.
pub fn instance_name(kind: InstanceKind, n: usize, seed: u64) -> String {
    format!("{kind}-n{}-s{seed}", kind.robots(n))
}

/// `(kind, n, seed)` of a name `KIND-nN-sSEED` as [`instance_name`] gives.
pub fn parse_name(name: &str) -> Option<(InstanceKind, usize, u64)> {
    let mut parts = name.split('-');
    let kind: InstanceKind = parts.next()?.parse().ok()?;
    let n = parts.next()?.strip_prefix('n')?.parse().ok()?;
    let seed = parts.next()?.strip_prefix('s')?.parse().ok()?;
    parts.next().is_none().then_some((kind, n, seed))
}

/// Sizes outside [`MIN_ROBOTS`]..=[`MAX_ROBOTS`] are refused (the first one found).
pub fn check_sizes(sizes: &[usize]) -> Result<(), GenerateError> {
    match sizes
        .iter()
        .find(|n| !(MIN_ROBOTS..=MAX_ROBOTS).contains(*n))
    {
        Some(&n) => Err(GenerateError::RobotCount(n)),
        None => Ok(()),
    }
}

/// The instance of `kind` with `n` robots (ignored for [`InstanceKind::Reverse`]) for `seed`;
/// the same arguments always give the same problem.
pub fn generate(kind: InstanceKind, n: usize, seed: u64) -> Result<Problem, GenerateError> {
    if kind != InstanceKind::Reverse {
        check_sizes(&[n])?;
    }
    let mut rng = stream(kind, kind.robots(n), seed);
    let name = instance_name(kind, n, seed);
    Ok(match kind {
        InstanceKind::Designed => pattern::designed(&mut rng, n, name, seed),
        InstanceKind::Given => pattern::given(&mut rng, n, name, seed),
        InstanceKind::Reverse => reverse::reverse(&mut rng, name, seed),
    })
}

/// The instance as its file says it (problem-file text) and as that text reads back, which is
/// what `magswarm generate` writes and `magswarm compare` runs.
pub fn generate_file(
    kind: InstanceKind,
    n: usize,
    seed: u64,
) -> Result<(String, Problem), GenerateError> {
    let problem = generate(kind, n, seed)?;
    let text = crate::input::to_toml(&problem);
    let file = format!("{}.toml", problem.name);
    let read = crate::input::parse_problem(Path::new(&file), &text).map_err(|e| {
        GenerateError::Unreadable {
            name: problem.name.clone(),
            why: e.to_string(),
        }
    })?;
    Ok((text, read))
}

/// Every (kind, n, seed) asked for: each kind, each of `sizes` (once, for two robots, for the
/// reverse kind) and seeds `seed..seed + count`, in that order.
pub fn requests(
    kinds: &[InstanceKind],
    sizes: &[usize],
    seed: u64,
    count: u64,
) -> Vec<(InstanceKind, usize, u64)> {
    let mut out = Vec::new();
    for &kind in kinds {
        let sizes = if kind == InstanceKind::Reverse {
            &[2][..]
        } else {
            sizes
        };
        for &n in sizes {
            for s in seed..seed.saturating_add(count) {
                out.push((kind, n, s));
            }
        }
    }
    out
}

/// Write the files `out/KIND-nN-sSEED.toml` of every request (see [`requests`]), each
/// atomically; the number written.
pub fn write_files(
    kinds: &[InstanceKind],
    sizes: &[usize],
    seed: u64,
    count: u64,
    out: &Path,
) -> Result<usize, WriteError> {
    check_sizes(sizes)?;
    let mut written = 0;
    for (kind, n, s) in requests(kinds, sizes, seed, count) {
        let (text, problem) = generate_file(kind, n, s)?;
        export::write_text(&out.join(format!("{}.toml", problem.name)), &text)?;
        written += 1;
    }
    Ok(written)
}

/// The random stream of one instance, keyed with all three values (no two keys collide).
fn stream(kind: InstanceKind, n: usize, seed: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&kind.tag().to_le_bytes());
    key[16..24].copy_from_slice(&(n as u64).to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// Uniform in [lo, hi) (`lo` when they are equal).
fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.gen::<f64>()
}

/// `v` rounded to 0.001.
fn milli(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// `v` rounded to 0.5.
fn half(v: f64) -> f64 {
    (v * 2.0).round() / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse() {
        assert_eq!(
            parse_name("designed-n6-s42"),
            Some((InstanceKind::Designed, 6, 42))
        );
        assert_eq!(instance_name(InstanceKind::Reverse, 9, 7), "reverse-n2-s7");
        assert_eq!(parse_name("hexagon"), None);
        assert_eq!(parse_name("given-n6-s42-x"), None);
    }

    #[test]
    fn kinds_parse_and_print() {
        for kind in InstanceKind::ALL {
            assert_eq!(kind.to_string().parse::<InstanceKind>(), Ok(kind));
        }
        assert_eq!(
            "other".parse::<InstanceKind>(),
            Err(GenerateError::UnknownKind("other".into()))
        );
    }

    #[test]
    fn streams_differ_by_every_key_part() {
        let first = |k, n, s| stream(k, n, s).gen::<u64>();
        let base = first(InstanceKind::Designed, 6, 1);
        assert_eq!(base, first(InstanceKind::Designed, 6, 1));
        assert_ne!(base, first(InstanceKind::Given, 6, 1));
        assert_ne!(base, first(InstanceKind::Designed, 7, 1));
        assert_ne!(base, first(InstanceKind::Designed, 6, 2));
    }

    #[test]
    fn requests_take_reverse_once() {
        let r = requests(&InstanceKind::ALL, &[3, 20], 5, 2);
        assert_eq!(r.len(), 2 * 2 * 2 + 2);
        assert_eq!(r[0], (InstanceKind::Designed, 3, 5));
        assert_eq!(r[8], (InstanceKind::Reverse, 2, 5));
    }
}

//! The problems of a comparison: files of the library and generated instances.

use crate::generate::{self, InstanceKind};
use crate::problem::Problem;
use std::path::Path;
use std::sync::Arc;

/// One problem of the comparison.
#[derive(Debug, Clone)]
pub struct Case {
    /// The problem's name (or the file stem when the file was refused).
    pub name: String,
    /// `library` for files, the kind for generated instances (and for files named like them).
    pub set: String,
    /// The generator's seed, for generated instances.
    pub seed: Option<u64>,
    /// Robots (slots) of the problem; 0 when it was refused.
    pub robots: usize,
    /// The problem, or why it was refused.
    pub problem: Result<Arc<Problem>, String>,
}

impl Case {
    fn of(problem: Result<Problem, String>, fallback: String) -> Case {
        let name = problem.as_ref().map_or(fallback, |p| p.name.clone());
        let (set, seed) = match generate::parse_name(&name) {
            Some((kind, _, seed)) => (kind.as_str().to_string(), Some(seed)),
            None => ("library".to_string(), None),
        };
        Case {
            robots: problem.as_ref().map_or(0, |p| p.slots.len()),
            name,
            set,
            seed,
            problem: problem.map(Arc::new),
        }
    }

    /// The problem file at `path` (refused files become cases whose runs are `invalid`).
    pub fn from_file(path: &Path) -> Case {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Case::of(
            crate::input::load_problem(path).map_err(|e| e.to_string()),
            stem,
        )
    }

    /// A generated instance, as `magswarm generate` writes it and the reader reads it back.
    pub fn generated(kind: InstanceKind, n: usize, seed: u64) -> Case {
        let problem = generate::generate_file(kind, n, seed)
            .map(|(_, p)| p)
            .map_err(|e| e.to_string());
        let mut case = Case::of(problem, generate::instance_name(kind, n, seed));
        case.set = kind.as_str().to_string();
        case.seed = Some(seed);
        case
    }

    /// A case of a problem already in memory (named by the problem, set `library`).
    pub fn from_problem(problem: Problem) -> Case {
        let fallback = problem.name.clone();
        Case::of(Ok(problem), fallback)
    }
}

/// Generated cases of every request of [`generate::requests`], in its order.
pub fn generated_cases(
    kinds: &[InstanceKind],
    sizes: &[usize],
    seed: u64,
    count: u64,
) -> Vec<Case> {
    generate::requests(kinds, sizes, seed, count)
        .into_iter()
        .map(|(kind, n, s)| Case::generated(kind, n, s))
        .collect()
}

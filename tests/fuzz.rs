//! Mutation fuzzing of the problem and schedule readers, and of the batch behind them.
//!
//! Seeded mutants of every file in `problems/` (numbers swapped for extremes, lines dropped,
//! doubled, swapped or cut, strings replaced by hostile names, keys inserted) are read
//! in-process. Asserted: no panic; every refusal names the file; every accepted schedule
//! simulates to finite positions; accepted problems of up to three robots solve with every
//! planner into an output folder, with no panic, no non-finite number in any CSV, and nothing
//! written outside the folder.
//!
//! The default run (part of `cargo test`) reads 10,000 mutants and solves the first
//! [`DEFAULT_SOLVES`] accepted small ones. Longer runs:
//! `MAGSWARM_FUZZ=100000 MAGSWARM_FUZZ_SOLVES=5000 cargo test --release -- --ignored fuzz`.

use crate::util::{root, Dir};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Mutants read by the default run.
const DEFAULT_MUTANTS: usize = 10_000;
/// Accepted small problems solved (every planner) by the default run.
const DEFAULT_SOLVES: usize = 150;

const NUMBERS: [&str; 30] = [
    "0",
    "-0.0",
    "1e-300",
    "5e-324",
    "1e308",
    "1.797e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e9",
    "-1",
    "1000001",
    "4294967296",
    "18446744073709551615",
    "0.001",
    "0.01",
    "179.99",
    "90",
    "180",
    "3.0",
    "2",
    "1",
    "-45.5",
    "0.5",
    "12",
    "59.9",
    "-60",
    "10000",
    "1e-9",
];

const STRINGS: [&str; 10] = [
    "",
    "..",
    "../x",
    "/abs/path",
    "a/b",
    "summary.csv",
    "x\\ty",
    "SMALL",
    "small",
    "é",
];

const LINES: [&str; 12] = [
    "min_distance_mm = 100",
    "turn_in_place = false",
    "count = 5",
    "[[obstacle]]\nvertices_mm = [[0, 0], [10, 0], [0, 10]]",
    "[[obstacle]]\nvertices_mm = [[-60, -60], [60, -60], [60, 60]]",
    "assignment = \"free\"",
    "name = \"..\"",
    "planner = \"nope\"",
    "[final_place]\ncentre_mm = [0, 0]",
    "[start_region]\nmin_mm = [-50, -50]\nmax_mm = [50, -40]",
    "sweep_max_deg = 179.9",
    "step_rate_hz = 1000",
];

/// The seeds: every problem and schedule file of the library, with its file name.
fn seeds() -> Vec<(String, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "toml") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(&root().join("problems"), &mut files);
    files
        .into_iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// Byte ranges of number-like tokens outside strings and comments.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let (mut i, mut in_string, mut in_comment) = (0, false, false);
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            in_comment = false;
        } else if !in_comment && c == b'"' {
            in_string = !in_string;
        } else if !in_string && c == b'#' {
            in_comment = true;
        } else if !in_string && !in_comment && (c.is_ascii_digit() || c == b'-') {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b"+-._".contains(&b[i])) {
                i += 1;
            }
            if text[start..i].bytes().any(|c| c.is_ascii_digit()) {
                out.push((start, i));
            }
            continue;
        }
        i += 1;
    }
    out
}

/// Byte ranges of the insides of basic strings.
fn strings(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open = None;
    let mut comment = false;
    for (i, c) in text.char_indices() {
        match c {
            '\n' => comment = false,
            '#' if open.is_none() => comment = true,
            '"' if !comment => match open.take() {
                Some(s) => out.push((s, i)),
                None => open = Some(i + 1),
            },
            _ => {}
        }
    }
    out
}

fn pick<'a, T>(rng: &mut StdRng, items: &'a [T]) -> &'a T {
    &items[rng.gen_range(0..items.len())]
}

/// One mutation of `text`.
fn mutate(rng: &mut StdRng, text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let line = |rng: &mut StdRng| rng.gen_range(0..lines.len().max(1));
    match rng.gen_range(0..9) {
        0..=2 => {
            let spots = numbers(text);
            if spots.is_empty() {
                return text.to_string();
            }
            let (a, b) = *pick(rng, &spots);
            format!("{}{}{}", &text[..a], pick(rng, &NUMBERS), &text[b..])
        }
        3 => {
            let spots = strings(text);
            if spots.is_empty() {
                return text.to_string();
            }
            let (a, b) = *pick(rng, &spots);
            let s = if rng.gen_bool(0.1) {
                "n".repeat(70)
            } else {
                pick(rng, &STRINGS).to_string()
            };
            format!("{}{}{}", &text[..a], s, &text[b..])
        }
        4 => {
            let k = line(rng);
            let mut l = lines.clone();
            if k < l.len() {
                l.remove(k);
            }
            l.join("\n")
        }
        5 => {
            let k = line(rng);
            let mut l = lines.clone();
            if k < l.len() {
                l.insert(k, lines[k]);
            }
            l.join("\n")
        }
        6 => {
            let (a, b) = (line(rng), line(rng));
            let mut l = lines.clone();
            if a < l.len() && b < l.len() {
                l.swap(a, b);
            }
            l.join("\n")
        }
        7 => {
            let k = line(rng);
            let mut l = lines.clone();
            l.insert(k.min(l.len()), *pick(rng, &LINES));
            l.join("\n")
        }
        _ => {
            let mut cut = rng.gen_range(0..=text.len());
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
    }
}

/// Every number in the CSV files below `dir` is finite (columns that hold names or words are
/// left out).
fn csvs_are_finite(dir: &Path) -> Result<usize, String> {
    const WORDS: [&str; 10] = [
        "expected",
        "pass",
        "problem",
        "planner",
        "status",
        "reason",
        "robot",
        "primitive",
        "pivot",
        "step",
    ];
    let mut files = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| e.to_string())?.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "csv") {
                continue;
            }
            files += 1;
            let mut r = csv::Reader::from_path(&p).map_err(|e| e.to_string())?;
            let header = r.headers().map_err(|e| e.to_string())?.clone();
            for rec in r.records() {
                let rec = rec.map_err(|e| format!("{}: {e}", p.display()))?;
                for (h, v) in header.iter().zip(rec.iter()) {
                    if WORDS.contains(&h) || v.is_empty() {
                        continue;
                    }
                    match v.parse::<f64>() {
                        Ok(x) if x.is_finite() => {}
                        Ok(_) => return Err(format!("{}: {h} = {v}", p.display())),
                        Err(_) if v == "true" || v == "false" => {}
                        Err(_) => {
                            return Err(format!("{}: {h} = {v} is not a number", p.display()))
                        }
                    }
                }
            }
        }
    }
    Ok(files)
}

fn env_count(key: &str, default: usize) -> usize {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// What one fuzz run saw.
#[derive(Debug, Default)]
struct Tally {
    mutants: usize,
    refused: usize,
    accepted_problems: usize,
    accepted_schedules: usize,
    solved_batches: usize,
}

fn run(mutants: usize, solves: usize, seed: u64) -> Tally {
    let seeds = seeds();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut tally = Tally::default();
    let mut to_solve = Vec::with_capacity(solves);
    for k in 0..mutants {
        let (name, text) = pick(&mut rng, &seeds);
        let mut m = text.clone();
        for _ in 0..rng.gen_range(1..=3) {
            m = mutate(&mut rng, &m);
        }
        let is_schedule = name.ends_with(".schedule.toml");
        let file = format!("m{k}-{name}");
        let path = Path::new(&file);
        tally.mutants += 1;
        let read = std::panic::catch_unwind(|| {
            if is_schedule {
                magswarm::input::parse_schedule(path, &m).map(|s| {
                    // Accepted schedules simulate to finite places.
                    let end = magswarm::Simulator::new(&s.robots)
                        .run(&s.start, &s.schedule)
                        .expect("an accepted schedule simulates");
                    assert!(
                        end.positions
                            .iter()
                            .all(|p| p.x.is_finite() && p.y.is_finite())
                            && end.heading_deg.is_finite(),
                        "{file}: non-finite final state\n{m}"
                    );
                    0
                })
            } else {
                magswarm::input::parse_problem(path, &m).map(|p| p.slots.len())
            }
        });
        let robots = match read {
            Err(_) => panic!("reading mutant {k} panicked:\n{m}"),
            Ok(Err(e)) => {
                tally.refused += 1;
                assert!(e.to_string().contains(&file), "{e} does not name {file}");
                continue;
            }
            Ok(Ok(robots)) => robots,
        };
        if is_schedule {
            tally.accepted_schedules += 1;
            continue;
        }
        tally.accepted_problems += 1;
        if robots > 3 || tally.solved_batches >= solves {
            continue;
        }
        tally.solved_batches += 1;
        to_solve.push((k, file, m));
    }
    // Solved in parallel: each mutant in its own folder, one thread per batch.
    to_solve
        .par_iter()
        .for_each(|(k, file, m)| solve_one(*k, file, m));
    tally
}

/// Solve mutant `k` (read from `file`, text `m`) with every planner in a folder of its own;
/// asserted: no panic, no export error, finite CSVs, nothing written outside `out/`.
fn solve_one(k: usize, file: &str, m: &str) {
    let dir = Dir::new();
    let input = dir.write(file, m);
    let settings = magswarm::batch::Settings {
        planners: magswarm::plan::PLANNERS
            .iter()
            .map(|p| p.to_string())
            .collect(),
        out: Some(dir.path().join("out")),
        jobs: 1,
        ..Default::default()
    };
    let batch = magswarm::batch::solve(&[input], &settings, &|| {})
        .unwrap_or_else(|e| panic!("batch of mutant {k}: {e}\n{m}"));
    for o in &batch.outcomes {
        assert!(
            !o.row.reason.contains("panicked"),
            "mutant {k} [{}]: {}\n{m}",
            o.row.planner,
            o.row.reason
        );
        assert!(
            o.export_error.is_none(),
            "mutant {k}: {:?}\n{m}",
            o.export_error
        );
    }
    csvs_are_finite(&dir.path().join("out")).unwrap_or_else(|e| panic!("mutant {k}: {e}\n{m}"));
    for f in dir.files() {
        assert!(
            f.starts_with("out") || f == Path::new(file),
            "mutant {k} wrote {} outside out/\n{m}",
            f.display()
        );
    }
}

#[test]
fn fuzz_mutated_inputs() {
    let tally = run(DEFAULT_MUTANTS, DEFAULT_SOLVES, 9);
    assert_eq!(tally.mutants, DEFAULT_MUTANTS);
    // The mutants exercise both sides of every reader.
    assert!(tally.refused > 1_000, "{tally:?}");
    assert!(tally.accepted_problems > 500, "{tally:?}");
    // One schedule seed among the library's problem files: a few percent of the mutants.
    assert!(tally.accepted_schedules > 25, "{tally:?}");
    assert_eq!(tally.solved_batches, DEFAULT_SOLVES, "{tally:?}");
}

#[test]
#[ignore = "long: MAGSWARM_FUZZ mutants, MAGSWARM_FUZZ_SOLVES solved (see the module docs)"]
fn fuzz_long() {
    let tally = run(
        env_count("MAGSWARM_FUZZ", 100_000),
        env_count("MAGSWARM_FUZZ_SOLVES", 5_000),
        env_count("MAGSWARM_FUZZ_SEED", 1) as u64,
    );
    eprintln!("{tally:?}");
}

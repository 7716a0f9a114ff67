//! A thin layer over Clarabel: build a conic program row by row, solve, map the status.
//!
//! Form: minimise 1/2 x'Px + q'x subject to rows of `A x + s = b`, `s` in the cones, kept in
//! the order zero (equalities), nonnegative (`a'x <= b`), then second-order blocks.

use std::collections::HashMap;
use std::sync::Mutex;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// A linear expression: (variable index, coefficient) pairs.
pub type Linear = Vec<(usize, f64)>;

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Solved, to full or reduced accuracy.
    Solved,
    /// Clarabel certified the constraints infeasible.
    Infeasible,
    /// Clarabel certified the objective unbounded.
    Unbounded,
    /// Iteration or time limit, numerical trouble, or no progress.
    Failed,
}

/// Outcome of one conic solve.
#[derive(Debug, Clone)]
pub struct Solution {
    pub status: SolveStatus,
    pub x: Vec<f64>,
    pub objective: f64,
    /// Clarabel's own status, for reports.
    pub detail: String,
}

/// How Clarabel is run.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    /// Interior-point iterations before giving up. Default 200.
    pub max_iter: u32,
    /// Wall-time limit of one solve (s); none (the default): no limit. A solve that reaches it
    /// ends `Failed` with detail `MaxTime`.
    pub time_limit_s: Option<f64>,
    /// Clarabel's KKT solver: `"auto"` (the default: QDLDL for small systems, faer's
    /// supernodal LDL for large ones), `"qdldl"` or `"faer"`.
    pub direct_solve_method: &'static str,
    /// Before Clarabel, substitute the variables that equalities fix and keep, of the rows
    /// `a'x <= b` with the same `a`, only the tightest ([`Program::solve_memo`]). The same
    /// optimum from a smaller program, but Clarabel's path changes, and with it which of
    /// equally good solutions it returns. Default false.
    pub presolve: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            max_iter: 200,
            time_limit_s: None,
            direct_solve_method: "auto",
            presolve: false,
        }
    }
}

/// Most bytes of keys and solutions a [`Memo`] holds; once full, it keeps what it has and
/// remembers nothing more.
pub const MEMO_MAX_BYTES: usize = 64 << 20;

/// Solutions of programs solved before, by their exact data ([`Program::solve_memo`]). A
/// planning run holds one: its searches meet the same program again (the same choice and
/// legs in another phase, or in the whole-step variants).
#[derive(Default)]
pub struct Memo {
    inner: Mutex<MemoInner>,
}

#[derive(Default)]
struct MemoInner {
    solutions: HashMap<Vec<u64>, Solution>,
    bytes: usize,
}

impl std::fmt::Debug for Memo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Memo({} solutions)", self.len())
    }
}

impl Memo {
    fn get(&self, key: &[u64]) -> Option<Solution> {
        let inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        inner.solutions.get(key).cloned()
    }

    fn insert(&self, key: Vec<u64>, sol: &Solution) {
        let bytes = 8 * (key.len() + sol.x.len()) + sol.detail.len() + 128;
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        if inner.bytes + bytes <= MEMO_MAX_BYTES && !inner.solutions.contains_key(&key) {
            inner.bytes += bytes;
            inner.solutions.insert(key, sol.clone());
        }
    }

    /// Forget every solution (and the bytes they took).
    pub fn clear(&self) {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        *inner = MemoInner::default();
    }

    /// How many solutions it holds.
    pub fn len(&self) -> usize {
        let inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        inner.solutions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Relative tolerance (`tol (1 + |value|)`) within which two equalities fixing a variable
/// agree, and within which a row left without variables holds.
const FIXED_TOLERANCE: f64 = 1e-9;

/// A conic program under construction.
#[derive(Debug, Clone, Default)]
pub struct Program {
    vars: usize,
    q: Vec<f64>,
    p: Vec<(usize, usize, f64)>,
    zero: Vec<(Linear, f64)>,
    nonneg: Vec<(Linear, f64)>,
    /// Each block: rows (expression, constant) meaning `t = e0 + c0 >= ||(e_k + c_k)||`.
    soc: Vec<Vec<(Linear, f64)>>,
}

impl Program {
    pub fn new() -> Self {
        Program::default()
    }

    /// Add `count` variables; returns the index of the first.
    pub fn add_vars(&mut self, count: usize) -> usize {
        let first = self.vars;
        self.vars += count;
        self.q.resize(self.vars, 0.0);
        first
    }

    pub fn vars(&self) -> usize {
        self.vars
    }

    /// Add `c * x[i]` to the linear objective.
    pub fn cost(&mut self, i: usize, c: f64) {
        self.q[i] += c;
    }

    /// Add `w * x[i]^2 / 2 * 2 = w x_i^2` to the objective.
    pub fn square_cost(&mut self, i: usize, w: f64) {
        self.p.push((i, i, 2.0 * w));
    }

    /// `expr == rhs`.
    pub fn eq(&mut self, expr: Linear, rhs: f64) {
        self.zero.push((expr, rhs));
    }

    /// `expr <= rhs`.
    pub fn le(&mut self, expr: Linear, rhs: f64) {
        self.nonneg.push((expr, rhs));
    }

    /// `expr >= rhs`.
    pub fn ge(&mut self, expr: Linear, rhs: f64) {
        self.le(expr.into_iter().map(|(i, c)| (i, -c)).collect(), -rhs);
    }

    /// `lo <= x[i] <= hi`.
    pub fn bound(&mut self, i: usize, lo: f64, hi: f64) {
        self.le(vec![(i, 1.0)], hi);
        self.ge(vec![(i, 1.0)], lo);
    }

    /// `lo <= expr <= hi`.
    pub fn bound_expr(&mut self, expr: Linear, lo: f64, hi: f64) {
        self.le(expr.clone(), hi);
        self.ge(expr, lo);
    }

    /// `||(parts)|| <= t`, each part and `t` an affine expression (linear, constant).
    pub fn norm_le(&mut self, t: (Linear, f64), parts: Vec<(Linear, f64)>) {
        let mut block = vec![t];
        block.extend(parts);
        self.soc.push(block);
    }

    /// Solve with `settings`, or take the solution `memo` holds for the same program and
    /// settings. Clarabel is deterministic, so the answer is the one a new solve would give;
    /// a solve stopped by its time limit is not remembered. With `settings.presolve`, the
    /// fixed variables are substituted first ([`Program::solve_substituted`]).
    pub fn solve_memo(&self, settings: &SolverSettings, memo: &Memo) -> Solution {
        if settings.presolve {
            return self.solve_substituted(settings, memo);
        }
        self.recall_or_solve(settings, memo)
    }

    /// The solution `memo` holds for this program and `settings`, else a new one (remembered).
    fn recall_or_solve(&self, settings: &SolverSettings, memo: &Memo) -> Solution {
        let key = self.key(settings);
        if let Some(sol) = memo.get(&key) {
            return sol;
        }
        let sol = self.solve_with(settings);
        if sol.detail != "MaxTime" {
            memo.insert(key, &sol);
        }
        sol
    }

    /// Every number of the program and of the settings a solve depends on (not the time
    /// limit), as bits: equal keys, equal programs.
    fn key(&self, settings: &SolverSettings) -> Vec<u64> {
        let method = settings.direct_solve_method;
        let mut key = vec![
            self.vars as u64,
            u64::from(settings.max_iter),
            u64::from(settings.presolve),
            method.len() as u64,
        ];
        key.extend(method.bytes().map(u64::from));
        key.push(self.q.len() as u64);
        key.extend(self.q.iter().map(|v| v.to_bits()));
        key.push(self.p.len() as u64);
        for &(i, j, v) in &self.p {
            key.extend([i as u64, j as u64, v.to_bits()]);
        }
        let rows = |tag: u64, rows: &[(Linear, f64)], key: &mut Vec<u64>| {
            key.extend([tag, rows.len() as u64]);
            for (expr, rhs) in rows {
                key.extend([expr.len() as u64, rhs.to_bits()]);
                for &(j, c) in expr {
                    key.extend([j as u64, c.to_bits()]);
                }
            }
        };
        rows(1, &self.zero, &mut key);
        rows(2, &self.nonneg, &mut key);
        for block in &self.soc {
            rows(3, block, &mut key);
        }
        key
    }

    /// Solve with Clarabel and the default settings.
    pub fn solve(&self) -> Solution {
        self.solve_with(&SolverSettings::default())
    }

    /// [`Program::solve_memo`] of the program with the variables that an equality fixes on
    /// its own (`a x_j = b`, no other row saying otherwise, no quadratic term) substituted
    /// ([`Program::fixed`]): the program Clarabel sees is smaller, and the solution has them
    /// at their values. The same optimum; the floating-point path differs, so the callers
    /// are those whose answers are rounded (bounds), and the planners' own solves only where
    /// `settings.presolve` asks for it.
    pub fn solve_substituted(&self, settings: &SolverSettings, memo: &Memo) -> Solution {
        let fixed = self.fixed();
        if fixed.iter().all(Option::is_none) {
            return self.recall_or_solve(settings, memo);
        }
        let Some((reduced, free)) = self.substituted(&fixed) else {
            return Solution {
                status: SolveStatus::Infeasible,
                x: vec![0.0; self.vars],
                objective: f64::NAN,
                detail: "fixed variables violate a constraint".into(),
            };
        };
        let sol = if reduced.vars == 0 {
            Solution {
                status: SolveStatus::Solved,
                x: Vec::new(),
                objective: 0.0,
                detail: "every variable fixed".into(),
            }
        } else {
            reduced.recall_or_solve(settings, memo)
        };
        let mut x: Vec<f64> = fixed.iter().map(|v| v.unwrap_or(0.0)).collect();
        for (k, &j) in free.iter().enumerate() {
            x[j] = sol.x.get(k).copied().unwrap_or(0.0);
        }
        let constant: f64 = (fixed.iter().zip(&self.q))
            .filter_map(|(v, q)| v.map(|v| v * q))
            .sum();
        Solution {
            objective: sol.objective + constant,
            x,
            ..sol
        }
    }

    /// Each variable's value where an equality on it alone fixes it: `None` where none does,
    /// where two disagree, or where it has a quadratic term.
    fn fixed(&self) -> Vec<Option<f64>> {
        let mut value: Vec<Option<f64>> = vec![None; self.vars];
        let mut clash = vec![false; self.vars];
        for (expr, rhs) in &self.zero {
            if let [(j, a)] = expr[..] {
                if a != 0.0 && (rhs / a).is_finite() {
                    let v = rhs / a;
                    match value[j] {
                        Some(w) if (w - v).abs() > FIXED_TOLERANCE * (1.0 + v.abs()) => {
                            clash[j] = true
                        }
                        _ => value[j] = Some(v),
                    }
                }
            }
        }
        for &(i, j, _) in &self.p {
            clash[i] = true;
            clash[j] = true;
        }
        (value.into_iter().zip(clash))
            .map(|(v, c)| v.filter(|_| !c))
            .collect()
    }

    /// The program over the variables `fixed` leaves free (and their old indices), the fixed
    /// ones moved into the constants; rows left without variables are dropped once they hold
    /// (within [`FIXED_TOLERANCE`]), and `None` when one does not.
    fn substituted(&self, fixed: &[Option<f64>]) -> Option<(Program, Vec<usize>)> {
        let free: Vec<usize> = (0..self.vars).filter(|&j| fixed[j].is_none()).collect();
        let mut index = vec![usize::MAX; self.vars];
        for (k, &j) in free.iter().enumerate() {
            index[j] = k;
        }
        // An expression over the free variables and the constant the fixed ones add.
        let split = |expr: &Linear| -> (Linear, f64) {
            let mut constant = 0.0;
            let mut rest = Vec::with_capacity(expr.len());
            for &(j, c) in expr {
                match fixed[j] {
                    Some(v) => constant += c * v,
                    None => rest.push((index[j], c)),
                }
            }
            (rest, constant)
        };
        let tol = |x: f64| FIXED_TOLERANCE * (1.0 + x.abs());
        let mut out = Program {
            vars: free.len(),
            q: free.iter().map(|&j| self.q[j]).collect(),
            p: (self.p.iter())
                .map(|&(i, j, v)| (index[i], index[j], v))
                .collect(),
            ..Program::default()
        };
        for (expr, rhs) in &self.zero {
            let (rest, constant) = split(expr);
            let rhs = rhs - constant;
            if rest.is_empty() {
                if rhs.abs() > tol(constant) {
                    return None;
                }
            } else {
                out.zero.push((rest, rhs));
            }
        }
        for (expr, rhs) in &self.nonneg {
            let (rest, constant) = split(expr);
            let rhs = rhs - constant;
            if rest.is_empty() {
                if rhs < -tol(constant) {
                    return None;
                }
            } else {
                out.nonneg.push((rest, rhs));
            }
        }
        for block in &self.soc {
            let rows: Vec<(Linear, f64)> = block
                .iter()
                .map(|(expr, c)| {
                    let (rest, constant) = split(expr);
                    (rest, c + constant)
                })
                .collect();
            if rows.iter().all(|(rest, _)| rest.is_empty()) {
                let t = rows.first().map_or(0.0, |r| r.1);
                let norm = rows.iter().skip(1).map(|r| r.1 * r.1).sum::<f64>().sqrt();
                if t < norm - tol(norm) {
                    return None;
                }
            } else {
                out.soc.push(rows);
            }
        }
        Some((out, free))
    }

    /// Solve with Clarabel (quiet) and `settings`.
    pub fn solve_with(&self, settings: &SolverSettings) -> Solution {
        let n = self.vars;
        let (mut rows, mut cols, mut vals, mut b) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut push = |expr: &Linear, rhs: f64, sign: f64, b: &mut Vec<f64>| {
            let r = b.len();
            for &(j, c) in expr {
                rows.push(r);
                cols.push(j);
                vals.push(sign * c);
            }
            b.push(rhs);
        };
        for (e, rhs) in &self.zero {
            push(e, *rhs, 1.0, &mut b);
        }
        let nonneg: Vec<(&Linear, f64)> = if settings.presolve {
            tightest_rows(&self.nonneg)
        } else {
            self.nonneg.iter().map(|(e, rhs)| (e, *rhs)).collect()
        };
        for &(e, rhs) in &nonneg {
            push(e, rhs, 1.0, &mut b);
        }
        // Second-order cone: s = b - A x must lie in the cone, so s_k = e_k + c_k gives
        // A = -e, b = c.
        for block in &self.soc {
            for (e, c) in block {
                push(e, *c, -1.0, &mut b);
            }
        }
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if !self.zero.is_empty() {
            cones.push(SupportedConeT::ZeroConeT(self.zero.len()));
        }
        if !nonneg.is_empty() {
            cones.push(SupportedConeT::NonnegativeConeT(nonneg.len()));
        }
        for block in &self.soc {
            cones.push(SupportedConeT::SecondOrderConeT(block.len()));
        }
        let a = CscMatrix::new_from_triplets(b.len(), n, rows, cols, vals);
        let (pi, pj, pv) = self
            .p
            .iter()
            .map(|&(i, j, v)| if i <= j { (i, j, v) } else { (j, i, v) })
            .fold(
                (Vec::new(), Vec::new(), Vec::new()),
                |mut acc, (i, j, v)| {
                    acc.0.push(i);
                    acc.1.push(j);
                    acc.2.push(v);
                    acc
                },
            );
        let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(settings.max_iter)
            .time_limit(settings.time_limit_s.unwrap_or(f64::INFINITY))
            .direct_solve_method(settings.direct_solve_method.to_string())
            .build();
        let failed = |detail: String| Solution {
            status: SolveStatus::Failed,
            x: vec![0.0; n],
            objective: f64::NAN,
            detail,
        };
        let Ok(settings) = settings else {
            return failed("invalid solver settings".into());
        };
        let mut solver = match DefaultSolver::new(&p, &self.q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => return failed(format!("solver setup: {e:?}")),
        };
        solver.solve();
        let sol = &solver.solution;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => SolveStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                SolveStatus::Infeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                SolveStatus::Unbounded
            }
            _ => SolveStatus::Failed,
        };
        Solution {
            status,
            x: sol.x.clone(),
            objective: sol.obj_val,
            detail: format!("{:?}", sol.status),
        }
    }
}

/// The rows `expr <= rhs` without those another row of the same expression implies: of the
/// rows whose expressions have the same terms (the same variables with the same coefficients,
/// in any order), the one with the least right-hand side, in the order of first appearance.
/// A swarm's workspace rows repeat this way once given starts are substituted: robots of one
/// kind differ only in their constants.
fn tightest_rows(rows: &[(Linear, f64)]) -> Vec<(&Linear, f64)> {
    let mut out: Vec<(&Linear, f64)> = Vec::with_capacity(rows.len());
    let mut seen: HashMap<Vec<(usize, u64)>, usize> = HashMap::with_capacity(rows.len());
    for (expr, rhs) in rows {
        let mut terms: Vec<(usize, u64)> = expr.iter().map(|&(j, c)| (j, c.to_bits())).collect();
        terms.sort_unstable();
        match seen.entry(terms) {
            std::collections::hash_map::Entry::Occupied(at) => {
                let kept = &mut out[*at.get()].1;
                *kept = kept.min(*rhs);
            }
            std::collections::hash_map::Entry::Vacant(slot) => {
                slot.insert(out.len());
                out.push((expr, *rhs));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_socp() {
        // minimise t subject to ||(x - 3, y - 4)|| <= t, x + y = 1.
        let mut prog = Program::new();
        let x = prog.add_vars(3);
        prog.cost(x + 2, 1.0);
        prog.eq(vec![(x, 1.0), (x + 1, 1.0)], 1.0);
        prog.norm_le(
            (vec![(x + 2, 1.0)], 0.0),
            vec![(vec![(x, 1.0)], -3.0), (vec![(x + 1, 1.0)], -4.0)],
        );
        let sol = prog.solve();
        assert_eq!(sol.status, SolveStatus::Solved);
        // Distance from (3, 4) to the line x + y = 1 is 6 / sqrt(2).
        assert!((sol.objective - 6.0 / 2f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn a_presolved_program_keeps_the_tightest_of_equal_rows_and_the_optimum() {
        // Of the rows x + 2 y <= 4, 2 y + x <= 3 (the same terms in another order) and
        // x + 2 y <= 5 only the second binds, and 2 x + 4 y <= 7 is not the same expression.
        let rows: Vec<(Linear, f64)> = vec![
            (vec![(0, 1.0), (1, 2.0)], 4.0),
            (vec![(1, 2.0), (0, 1.0)], 3.0),
            (vec![(0, 2.0), (1, 4.0)], 7.0),
            (vec![(0, 1.0), (1, 2.0)], 5.0),
        ];
        let kept = tightest_rows(&rows);
        assert_eq!(kept.len(), 2);
        assert_eq!(kept[0].0, &rows[0].0);
        assert!((kept[0].1 - 3.0).abs() < 1e-12);
        assert!((kept[1].1 - 7.0).abs() < 1e-12);
        // maximise x + y (x, y >= 0) under those rows and y = 0.25 fixed: x = 2.5.
        let mut prog = Program::new();
        let v = prog.add_vars(2);
        prog.cost(v, -1.0);
        prog.cost(v + 1, -1.0);
        for (expr, rhs) in rows {
            prog.le(expr, rhs);
        }
        prog.ge(vec![(v, 1.0)], 0.0);
        prog.eq(vec![(v + 1, 1.0)], 0.25);
        let memo = Memo::default();
        let presolve = SolverSettings {
            presolve: true,
            ..SolverSettings::default()
        };
        for settings in [SolverSettings::default(), presolve] {
            let sol = prog.solve_memo(&settings, &memo);
            assert_eq!(sol.status, SolveStatus::Solved);
            assert!((sol.x[0] - 2.5).abs() < 1e-6, "{:?}", sol.x);
            assert!((sol.x[1] - 0.25).abs() < 1e-9, "{:?}", sol.x);
            assert!((sol.objective + 2.75).abs() < 1e-6, "{}", sol.objective);
        }
        // Each way is remembered apart.
        assert_eq!(memo.len(), 2);
    }

    #[test]
    fn substituting_fixed_variables_keeps_the_optimum_and_its_infeasibility() {
        // minimise t + 2 y + w^2 subject to ||(x - 3, y - 4)|| <= t, x + y = 1, 2 y = 1,
        // x <= 5, w + y >= 1: y = 0.5 fixed (twice), x = 0.5, t = |(2.5, 3.5)|, w = 0.5.
        let build = || {
            let mut prog = Program::new();
            let v = prog.add_vars(4);
            let (x, y, t, w) = (v, v + 1, v + 2, v + 3);
            prog.cost(t, 1.0);
            prog.cost(y, 2.0);
            prog.square_cost(w, 1.0);
            prog.eq(vec![(x, 1.0), (y, 1.0)], 1.0);
            prog.eq(vec![(y, 2.0)], 1.0);
            prog.eq(vec![(y, 1.0)], 0.5);
            prog.le(vec![(x, 1.0)], 5.0);
            prog.ge(vec![(w, 1.0), (y, 1.0)], 1.0);
            prog.norm_le(
                (vec![(t, 1.0)], 0.0),
                vec![(vec![(x, 1.0)], -3.0), (vec![(y, 1.0)], -4.0)],
            );
            prog
        };
        let prog = build();
        assert_eq!(prog.fixed(), vec![None, Some(0.5), None, None]);
        let (full, reduced) = (
            prog.solve(),
            prog.solve_substituted(&SolverSettings::default(), &Memo::default()),
        );
        assert_eq!(reduced.status, SolveStatus::Solved);
        assert_eq!(reduced.x.len(), 4);
        for (a, b) in full.x.iter().zip(&reduced.x) {
            assert!((a - b).abs() < 1e-6, "{:?} vs {:?}", full.x, reduced.x);
        }
        let best = 18.5f64.sqrt() + 1.0 + 0.25;
        assert!(
            (reduced.objective - best).abs() < 1e-6,
            "{}",
            reduced.objective
        );
        assert!((full.objective - reduced.objective).abs() < 1e-6);
        // A row the fixed value breaks alone: y = 0.5 > 0.4.
        let mut prog = build();
        prog.le(vec![(1, 1.0)], 0.4);
        let sol = prog.solve_substituted(&SolverSettings::default(), &Memo::default());
        assert_eq!(sol.status, SolveStatus::Infeasible);
        // Disagreeing equalities fix nothing, and Clarabel decides.
        let mut prog = build();
        prog.eq(vec![(1, 1.0)], 0.7);
        assert_eq!(prog.fixed()[1], None);
        let sol = prog.solve_substituted(&SolverSettings::default(), &Memo::default());
        assert_eq!(sol.status, SolveStatus::Infeasible);
    }

    #[test]
    fn the_memo_answers_a_program_met_before_as_a_new_solve_would() {
        let program = |rhs: f64| {
            let mut prog = Program::new();
            let x = prog.add_vars(3);
            prog.cost(x + 2, 1.0);
            prog.eq(vec![(x, 1.0), (x + 1, 1.0)], rhs);
            prog.norm_le(
                (vec![(x + 2, 1.0)], 0.0),
                vec![(vec![(x, 1.0)], -3.0), (vec![(x + 1, 1.0)], -4.0)],
            );
            prog
        };
        let (memo, settings) = (Memo::default(), SolverSettings::default());
        let fresh = program(1.0).solve_with(&settings);
        let first = program(1.0).solve_memo(&settings, &memo);
        let again = program(1.0).solve_memo(&settings, &memo);
        assert_eq!(memo.len(), 1);
        for sol in [&first, &again] {
            assert_eq!(sol.status, fresh.status);
            assert!((sol.objective - fresh.objective).abs() <= 1e-12);
            assert!(sol
                .x
                .iter()
                .zip(&fresh.x)
                .all(|(a, b)| (a - b).abs() <= 1e-12));
        }
        // Another right-hand side is another program; other settings another solve.
        let other = program(2.0).solve_memo(&settings, &memo);
        assert!((other.objective - 5.0 / 2f64.sqrt()).abs() < 1e-6);
        let fewer = SolverSettings {
            max_iter: 100,
            ..Default::default()
        };
        program(1.0).solve_memo(&fewer, &memo);
        assert_eq!(memo.len(), 3);
        // Cleared, it holds nothing, and remembers again.
        memo.clear();
        assert!(memo.is_empty());
        program(1.0).solve_memo(&settings, &memo);
        assert_eq!(memo.len(), 1);
    }

    #[test]
    fn reports_infeasibility() {
        let mut prog = Program::new();
        let x = prog.add_vars(1);
        prog.cost(x, 1.0);
        prog.le(vec![(x, 1.0)], -1.0);
        prog.ge(vec![(x, 1.0)], 1.0);
        assert_eq!(prog.solve().status, SolveStatus::Infeasible);
    }

    #[test]
    fn solves_a_large_program_with_faer() {
        // 500 variables: minimise sum (x_i - i)^2 subject to sum x = 0.
        let mut prog = Program::new();
        let n = 500;
        let x = prog.add_vars(n);
        for i in 0..n {
            prog.square_cost(x + i, 1.0);
            prog.cost(x + i, -2.0 * i as f64 / n as f64);
        }
        prog.eq((0..n).map(|i| (x + i, 1.0)).collect(), 0.0);
        let mean = (n - 1) as f64 / 2.0 / n as f64;
        // Clarabel refuses "faer" unless its faer-sparse feature is built in, so a solved
        // program here was factored by faer.
        for method in ["faer", "qdldl", "auto"] {
            let settings = SolverSettings {
                direct_solve_method: method,
                ..Default::default()
            };
            let sol = prog.solve_with(&settings);
            assert_eq!(sol.status, SolveStatus::Solved, "{method}: {}", sol.detail);
            assert!((sol.x[x + 10] - (10.0 / n as f64 - mean)).abs() < 1e-6);
        }
        let unknown = SolverSettings {
            direct_solve_method: "no such method",
            ..Default::default()
        };
        assert_eq!(prog.solve_with(&unknown).status, SolveStatus::Failed);
    }
}

//! The discrete part: which robot kind fills each open slot, which vertex each slot takes.

use super::instance::Instance;
use super::regions::LegRegion;
use crate::robot::Robot;

/// The discrete choices: the robot in each slot and the vertex each slot takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    pub robots: Vec<Robot>,
    pub vertex_of: Vec<usize>,
    /// A free region per leg holding both of its end stations (obstacle problems); `None`
    /// when the workspace is clear.
    pub leg_regions: Option<Vec<LegRegion>>,
}

/// Whether the slots are interchangeable: no given robot, no given start. Then only which kind
/// stands at which vertex matters, and slot k takes vertex k.
pub fn interchangeable(inst: &Instance) -> bool {
    inst.slots
        .iter()
        .all(|s| s.robot.is_none() && s.start.is_none())
}

/// Indices of the slots whose robot is chosen from the inventory.
pub fn open_slots(inst: &Instance) -> Vec<usize> {
    (0..inst.n())
        .filter(|&i| inst.slots[i].robot.is_none())
        .collect()
}

/// Whether the assignment of slots to vertices is a choice.
pub fn assignment_is_free(inst: &Instance) -> bool {
    inst.assignment_free && !interchangeable(inst)
}

/// The robot of kind `kind` placed in slot `slot`, named as the slot.
pub fn robot_of_kind(inst: &Instance, slot: usize, kind: usize) -> Robot {
    let mut r = inst.kinds[kind].prototype.clone();
    r.name = inst.slots[slot].name.clone();
    r
}

/// A choice from kinds per open slot (in `open_slots` order) and a vertex per slot.
pub fn choice(inst: &Instance, kinds: &[usize], vertex_of: Vec<usize>) -> Choice {
    let open = open_slots(inst);
    let mut robots: Vec<Option<Robot>> = inst.slots.iter().map(|s| s.robot.clone()).collect();
    for (&slot, &kind) in open.iter().zip(kinds) {
        robots[slot] = Some(robot_of_kind(inst, slot, kind));
    }
    Choice {
        robots: robots
            .into_iter()
            .map(|r| r.expect("every slot filled"))
            .collect(),
        vertex_of,
        leg_regions: None,
    }
}

/// Every distinct sequence of `len` kinds within the inventory counts, in lexicographic order,
/// stopping after `limit`.
pub fn kind_sequences(counts: &[usize], len: usize, limit: usize) -> Vec<Vec<usize>> {
    fn go(
        counts: &mut [usize],
        len: usize,
        cur: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
        limit: usize,
    ) {
        if out.len() >= limit {
            return;
        }
        if cur.len() == len {
            out.push(cur.clone());
            return;
        }
        for k in 0..counts.len() {
            if counts[k] > 0 {
                counts[k] -= 1;
                cur.push(k);
                go(counts, len, cur, out, limit);
                cur.pop();
                counts[k] += 1;
            }
        }
    }
    let mut out = Vec::new();
    go(&mut counts.to_vec(), len, &mut Vec::new(), &mut out, limit);
    out
}

/// Every permutation of 0..n (Heap's algorithm), stopping after `limit`.
pub fn permutations(n: usize, limit: usize) -> Vec<Vec<usize>> {
    let mut p: Vec<usize> = (0..n).collect();
    let mut out = vec![p.clone()];
    let mut c = vec![0usize; n];
    let mut i = 0;
    while i < n && out.len() < limit {
        if c[i] < i {
            if i % 2 == 0 {
                p.swap(0, i);
            } else {
                p.swap(c[i], i);
            }
            out.push(p.clone());
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
    out
}

/// Maximum-weight assignment of rows to distinct columns (rows <= columns), by the Hungarian
/// method on weights scaled to integers.
pub fn assign_max(weights: &[Vec<f64>]) -> Vec<usize> {
    let rows = weights.len();
    if rows == 0 {
        return Vec::new();
    }
    let cols = weights[0].len();
    let scaled: Vec<i64> = weights
        .iter()
        .flatten()
        .map(|w| (w * 1e6).round() as i64)
        .collect();
    let m = pathfinding::matrix::Matrix::from_vec(rows, cols, scaled).expect("rectangular weights");
    pathfinding::kuhn_munkres::kuhn_munkres(&m).1
}

/// Maximum-weight choice of a kind for each row, kind k taken by at most `counts[k]` rows
/// (`weights[row][kind]`; rows <= the counts' total): the assignment of [`assign_max`] over
/// one column per robot of the inventory, found by successive shortest augmenting paths over
/// the kinds instead, in O(rows^2 kinds^2), so that a thousand rows of a few kinds do not pay
/// for a thousand columns. Weights are scaled to integers as there.
pub fn assign_kinds(weights: &[Vec<f64>], counts: &[usize]) -> Vec<usize> {
    let kinds = counts.len();
    let w: Vec<Vec<i64>> = (weights.iter())
        .map(|row| row.iter().map(|v| (v * 1e6).round() as i64).collect())
        .collect();
    let mut kind_of: Vec<usize> = Vec::with_capacity(w.len());
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); kinds];
    for (r, row) in w.iter().enumerate() {
        // move_loss[a][b]: the least weight lost moving a row of kind a to kind b, and that row.
        let mut move_loss = vec![vec![None::<(i64, usize)>; kinds]; kinds];
        for (a, rows) in members.iter().enumerate() {
            for &q in rows {
                for b in (0..kinds).filter(|&b| b != a) {
                    let loss = w[q][a] - w[q][b];
                    if move_loss[a][b].is_none_or(|(l, _)| loss < l) {
                        move_loss[a][b] = Some((loss, q));
                    }
                }
            }
        }
        // Bellman-Ford over the kinds from row r: cost[k] = least cost (negated weight) of r
        // entering k, with the moves behind it. The assignment so far is optimal, so no cycle
        // of moves gains.
        let mut cost: Vec<Option<i64>> = (0..kinds).map(|k| Some(-row[k])).collect();
        let mut from: Vec<Option<usize>> = vec![None; kinds];
        for _ in 0..kinds {
            let mut changed = false;
            for a in 0..kinds {
                let Some(ca) = cost[a] else { continue };
                for b in (0..kinds).filter(|&b| b != a) {
                    if let Some((loss, _)) = move_loss[a][b] {
                        if cost[b].is_none_or(|cb| ca + loss < cb) {
                            cost[b] = Some(ca + loss);
                            from[b] = Some(a);
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let Some(end) = (0..kinds)
            .filter(|&k| members[k].len() < counts[k])
            .filter_map(|k| cost[k].map(|c| (c, k)))
            .min()
            .map(|(_, k)| k)
        else {
            // More rows than robots: the rest keep the first kind, as no column is left.
            kind_of.push(0);
            continue;
        };
        // Walk the moves back from the kind with room: each moved row leaves its kind for the
        // next one along the path.
        let mut b = end;
        let mut guard = 0;
        while let Some(a) = from[b] {
            let (_, q) = move_loss[a][b].expect("a move on the path");
            members[a].retain(|&x| x != q);
            members[b].push(q);
            kind_of[q] = b;
            b = a;
            guard += 1;
            if guard > kinds {
                break;
            }
        }
        members[b].push(r);
        kind_of.push(b);
    }
    kind_of
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_of_sequences_and_permutations() {
        // Six robots, two each of three kinds: 6! / (2! 2! 2!) = 90.
        assert_eq!(kind_sequences(&[2, 2, 2], 6, usize::MAX).len(), 90);
        // 4^4 sequences, less the 48 with a kind three times and the 4 with one kind four times.
        assert_eq!(kind_sequences(&[2, 2, 2, 2], 4, usize::MAX).len(), 204);
        let perms = permutations(5, usize::MAX);
        assert_eq!(perms.len(), 120);
        let mut sorted = perms.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 120);
    }

    #[test]
    fn kinds_by_shortest_paths_weigh_as_much_as_the_hungarian_over_robot_columns() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..300 {
            let kinds = rng.gen_range(1..=4);
            let counts: Vec<usize> = (0..kinds).map(|_| rng.gen_range(0..=4)).collect();
            let total: usize = counts.iter().sum();
            if total == 0 {
                continue;
            }
            let rows = rng.gen_range(1..=total);
            // Coarse weights make ties, where the two may pick different but equal matchings.
            let w: Vec<Vec<f64>> = (0..rows)
                .map(|_| {
                    (0..kinds)
                        .map(|_| rng.gen_range(0..4) as f64 * 0.25)
                        .collect()
                })
                .collect();
            let kind_of = assign_kinds(&w, &counts);
            let columns: Vec<usize> = (counts.iter().enumerate())
                .flat_map(|(k, &c)| std::iter::repeat_n(k, c))
                .collect();
            let expanded: Vec<Vec<f64>> = (w.iter())
                .map(|row| columns.iter().map(|&k| row[k]).collect())
                .collect();
            let hungarian = assign_max(&expanded);
            let weight = |of: &dyn Fn(usize) -> usize| (0..rows).map(|r| w[r][of(r)]).sum::<f64>();
            let ours = weight(&|r| kind_of[r]);
            let theirs = weight(&|r| columns[hungarian[r]]);
            assert!(
                (ours - theirs).abs() < 1e-9,
                "case {case}: {ours} against {theirs}"
            );
            for (k, &c) in counts.iter().enumerate() {
                assert!(
                    kind_of.iter().filter(|&&x| x == k).count() <= c,
                    "case {case}"
                );
            }
        }
    }

    #[test]
    fn hungarian_picks_the_heaviest_matching() {
        let w = vec![vec![1.0, 5.0, 0.0], vec![4.0, 4.0, 0.5]];
        assert_eq!(assign_max(&w), vec![1, 0]);
    }
}

//! The discrete part: which robot kind fills each open slot, which vertex each slot takes.

use super::continuous::Choice;
use super::instance::Instance;
use crate::robot::Robot;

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

/// Expand kind counts into one column per robot of the inventory: the column's kind.
pub fn kind_columns(inst: &Instance) -> Vec<usize> {
    inst.kinds
        .iter()
        .enumerate()
        .flat_map(|(k, item)| std::iter::repeat_n(k, item.count))
        .collect()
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
    fn hungarian_picks_the_heaviest_matching() {
        let w = vec![vec![1.0, 5.0, 0.0], vec![4.0, 4.0, 0.5]];
        assert_eq!(assign_max(&w), vec![1, 0]);
    }
}

//! The swarm's input matrix and its rank (the paper's controllability analysis).

use crate::robot::Robot;
use nalgebra::DMatrix;

/// The input matrix B (2n x (2m + 2)) for robots with up to m pivot modes.
///
/// Robot i contributes rows `[0, nu_i; nu_i, 0]` per pivot mode and `[-tau_i, 0; 0, tau_i]` for
/// tumbling, the paper's layout, with nu_i = s_i / L and tau_i = t_i / L normalised by the
/// largest tumble length L (for the secondary design, L = 10 mm and tau_i = 1 as in the paper).
/// A robot lacking a mode has zeros in that mode's columns. The drift matrix is zero, so the
/// controllability matrix [B, AB, ...] has the rank of B.
pub fn input_matrix(robots: &[Robot]) -> DMatrix<f64> {
    let modes = robots
        .iter()
        .map(|r| r.pivot_separations.len())
        .max()
        .unwrap_or(1);
    let scale = robots
        .iter()
        .map(|r| r.tumble_length)
        .fold(0.0_f64, f64::max);
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let mut b = DMatrix::zeros(2 * robots.len(), 2 * modes + 2);
    for (i, robot) in robots.iter().enumerate() {
        for (m, s) in robot.pivot_separations.iter().enumerate() {
            let nu = s / scale;
            b[(2 * i, 2 * m + 1)] = nu;
            b[(2 * i + 1, 2 * m)] = nu;
        }
        let tau = robot.tumble_length / scale;
        b[(2 * i, 2 * modes)] = -tau;
        b[(2 * i + 1, 2 * modes + 1)] = tau;
    }
    b
}

/// Numerical rank: the number of singular values above
/// `max(rows, cols) * f64::EPSILON * sigma_max` (the LAPACK / NumPy default tolerance).
pub fn rank(matrix: &DMatrix<f64>) -> usize {
    if matrix.is_empty() {
        return 0;
    }
    let sv = matrix.singular_values();
    let sigma_max = sv.iter().cloned().fold(0.0_f64, f64::max);
    let tol = matrix.nrows().max(matrix.ncols()) as f64 * f64::EPSILON * sigma_max;
    sv.iter().filter(|&&s| s > tol).count()
}

/// The rank of the swarm's controllability matrix.
pub fn swarm_rank(robots: &[Robot]) -> usize {
    rank(&input_matrix(robots))
}

//! The matrix's reciprocity and closure reports across the ranks: each rank checks its own
//! rows (reciprocity against the transposed entries the other ranks send it, one all-to-all
//! of 16 bytes per entry), and the ranks' findings are combined in rank order by the single
//! process's rule (the first largest), so the report is the single process's.

use super::operator::MpiSplit;
use crate::matrix::diagnostics::{
    closure_of_rows, reciprocity_violation_of_rows, Closure, ReciprocityViolation,
};
use crate::matrix::FormFactorMatrix;
use crate::solve::RowSplit;

/// The largest violation of `A_i F_ij = A_j F_ji` over the whole matrix, on every rank (a
/// collective).
pub fn reciprocity(
    split: &MpiSplit,
    matrix: &FormFactorMatrix,
    area: &[f64],
) -> Option<ReciprocityViolation> {
    let shards = split.shards();
    let own = split.owned();
    let owner = |row: usize| shards.partition_point(|s| s.end <= row);
    // Entry (a, b) goes to the owner of row b, which checks its entry (b, a) against it.
    let mut outgoing = vec![Vec::new(); shards.len()];
    for a in own.clone() {
        for e in matrix.row_entries(a) {
            outgoing[owner(e.j as usize)].extend([
                (u64::from(e.j) << 32) | a as u64,
                (u64::from(e.value.to_bits()) << 32) | u64::from(e.stderr.to_bits()),
            ]);
        }
    }
    let incoming = split.all_to_all(&outgoing);
    // Per own row b, the entries (a, F_ab) of its column: in rank order, each rank's rows in
    // order, so sorted by a.
    let mut column: Vec<Vec<(u32, f32, f32)>> = vec![Vec::new(); own.len()];
    for words in &incoming {
        for w in words.chunks_exact(2) {
            let (b, a) = ((w[0] >> 32) as usize, (w[0] & u64::from(u32::MAX)) as u32);
            let (value, stderr) = (
                f32::from_bits((w[1] >> 32) as u32),
                f32::from_bits((w[1] & u64::from(u32::MAX)) as u32),
            );
            column[b - own.start].push((a, value, stderr));
        }
    }
    let transposed = |i: usize, j: usize| {
        let col = &column[i - own.start];
        col.binary_search_by_key(&(j as u32), |e| e.0)
            .map_or((0.0, 0.0), |k| {
                let (_, v, s) = col[k];
                (f64::from(v), if s.is_finite() { f64::from(s) } else { 0.0 })
            })
    };
    let mine = reciprocity_violation_of_rows(matrix, own.clone(), area, transposed);
    let word = mine.map_or([0.0; 5], |v| {
        [1.0, v.sigmas, v.i as f64, v.j as f64, v.relative]
    });
    let mut all = vec![0.0; 5 * shards.len()];
    split.all_gather(&word, &mut all);
    all.chunks_exact(5)
        .filter(|w| w[0] == 1.0)
        .map(|w| ReciprocityViolation {
            sigmas: w[1],
            i: w[2] as usize,
            j: w[3] as usize,
            relative: w[4],
        })
        .fold(None, |worst: Option<ReciprocityViolation>, v| {
            match worst.is_none_or(|w| v.sigmas > w.sigmas) {
                true => Some(v),
                false => worst,
            }
        })
}

/// The row sums' range and the row farthest from 1 over the whole matrix, on every rank (a
/// collective).
pub fn closure(split: &MpiSplit, matrix: &FormFactorMatrix) -> Option<Closure> {
    let word = closure_of_rows(matrix, split.owned()).map_or([0.0; 5], |c| {
        [
            1.0,
            c.min_sum,
            c.max_sum,
            c.worst_row as f64,
            c.worst_sigmas,
        ]
    });
    let mut all = vec![0.0; 5 * split.shards().len()];
    split.all_gather(&word, &mut all);
    all.chunks_exact(5)
        .filter(|w| w[0] == 1.0)
        .fold(None, |acc: Option<Closure>, w| {
            let mut c = acc.unwrap_or(Closure {
                min_sum: w[1],
                max_sum: w[2],
                worst_row: w[3] as usize,
                worst_sigmas: w[4],
            });
            c.min_sum = c.min_sum.min(w[1]);
            c.max_sum = c.max_sum.max(w[2]);
            if w[4] > c.worst_sigmas {
                (c.worst_row, c.worst_sigmas) = (w[3] as usize, w[4]);
            }
            Some(c)
        })
}

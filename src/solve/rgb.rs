//! Solving the three colour channels, reusing a solution where the system is the same.
//!
//! The system is linear in `e`: if channel `c` has the same `ρ` as an earlier channel `p` and
//! `e_c = s · e_p`, then `b_c = s · b_p`. A grey scene under white (or uniformly tinted) light
//! therefore needs one solve, not three.

use super::{IterationRecord, Operator, SolveError, SolveInfo, SolveParams, Solver, System};
use serde::Serialize;

/// How one channel's radiosity was obtained.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ChannelSolve {
    /// Solved; the solve's report.
    Solved(SolveInfo),
    /// `b = factor · b[channel]`, an earlier channel that was solved.
    ScaledFrom { channel: usize, factor: f64 },
}

/// Radiosity of the three channels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RgbSolution {
    /// `[r, g, b]` radiosity of every patch.
    pub b: Vec<[f64; 3]>,
    pub channels: [ChannelSolve; 3],
    /// Number of channels actually solved (1 to 3).
    pub solves: usize,
}

/// Relative tolerance of the scalar-multiple test on emission vectors.
const MULTIPLE_TOL: f64 = 1e-13;

/// Solves the R, G and B systems `(I − R_c K) b_c = e_c` in order with `solver`, reusing an earlier channel's
/// solution where `ρ` is identical and `e` is a scalar multiple (identical or zero included).
///
/// `progress` receives the channel index with each record. The multiple test allows a
/// relative mismatch of 1e-13 (so `0.8 · e` computed in floating point still matches).
///
/// # Errors
/// The first channel solve's error.
///
/// # Panics
/// If `area`, `rho` or `e` is not of length `k.n()`.
#[track_caller]
pub fn solve_rgb<K: Operator + ?Sized>(
    k: &K,
    area: &[f64],
    rho: &[[f64; 3]],
    e: &[[f64; 3]],
    solver: &dyn Solver<K>,
    params: &SolveParams,
    progress: &mut dyn FnMut(usize, &IterationRecord),
) -> Result<RgbSolution, SolveError> {
    let n = k.n();
    assert!(
        area.len() == n && rho.len() == n && e.len() == n,
        "dimension mismatch: K is {n}×{n}, area {}, rho {}, e {}",
        area.len(),
        rho.len(),
        e.len()
    );
    let rho_c: [Vec<f64>; 3] = std::array::from_fn(|c| rho.iter().map(|v| v[c]).collect());
    let e_c: [Vec<f64>; 3] = std::array::from_fn(|c| e.iter().map(|v| v[c]).collect());
    let mut b_c: [Vec<f64>; 3] = Default::default();
    let mut channels: Vec<ChannelSolve> = Vec::with_capacity(3);
    let mut solves = 0;
    for c in 0..3 {
        let reuse = (0..c)
            .filter(|&p| matches!(channels[p], ChannelSolve::Solved(_)) && rho_c[p] == rho_c[c])
            .find_map(|p| scale_factor(&e_c[p], &e_c[c]).map(|s| (p, s)));
        if let Some((p, factor)) = reuse {
            b_c[c] = b_c[p].iter().map(|v| factor * v).collect();
            channels.push(ChannelSolve::ScaledFrom { channel: p, factor });
        } else {
            let sys = System::new(k, area, &rho_c[c], &e_c[c]);
            let info = solver.solve(&sys, params, &mut |r| progress(c, r))?;
            b_c[c] = info.b.clone();
            channels.push(ChannelSolve::Solved(info));
            solves += 1;
        }
    }
    let b = (0..n).map(|i| [b_c[0][i], b_c[1][i], b_c[2][i]]).collect();
    let channels: [ChannelSolve; 3] = match channels.try_into() {
        Ok(ch) => ch,
        Err(_) => unreachable!("exactly three channels are pushed"),
    };
    Ok(RgbSolution {
        b,
        channels,
        solves,
    })
}

/// `Some(s)` if `other = s · base` (to relative [`MULTIPLE_TOL`]), `Some(0)` if both are zero.
fn scale_factor(base: &[f64], other: &[f64]) -> Option<f64> {
    let (k, peak) =
        base.iter()
            .enumerate()
            .map(|(i, v)| (i, v.abs()))
            .fold(
                (0, 0.0),
                |best, cur| if cur.1 > best.1 { cur } else { best },
            );
    let other_peak = other.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak == 0.0 {
        return (other_peak == 0.0).then_some(0.0);
    }
    let s = other[k] / base[k];
    let slack = MULTIPLE_TOL * other_peak.max(peak * s.abs());
    base.iter()
        .zip(other)
        .all(|(x, y)| (y - s * x).abs() <= slack)
        .then_some(s)
}

//! Replicated sampling with a calibrated error bar, and refinement toward a target error.
//!
//! An estimator supplies sums of its per-sample values over index ranges of one replicate's
//! Owen-scrambled stream; [`replicated`] runs [`REPLICATES`] independently scrambled
//! replicates, takes the mean of their means and reports `t · sd/√R` with
//! `t = t₁₅(0.99865)/3 ≈ 1.195`: the Student-t correction for 16 replicates, so that
//! `±3` error bars are the 99.73 % interval a normal error bar promises (the plain `sd/√R`
//! would miss 3 bars 0.9 % of the time, not 0.27 %). With a [`TargetError`] it starts at
//! `--min-samples`, doubles every replicate's sample count (extending the same streams, so
//! earlier samples are kept) until the error bar meets the target or `--max-samples` is
//! reached, and counts which pairs met it.

use std::fmt;
use std::str::FromStr;

use super::counters::CounterCells;
use super::estimators::area::mean_and_stderr;
use super::Estimate;
use crate::sampling::MAX_STREAM_SAMPLES;

/// Independent replicates per pair ([`crate::matrix::REPLICATES`], as samples count them).
pub(crate) const REPLICATES: u32 = crate::matrix::REPLICATES as u32;

/// Most samples a pair can get: every replicate's stream is at most [`MAX_STREAM_SAMPLES`]
/// long (`--max-samples` above it is refused, not silently capped).
pub const MOST_SAMPLES: u32 = REPLICATES * MAX_STREAM_SAMPLES;

/// `t₁₅(1 − 0.00135) / 3`: scales `sd/√16` to a Student-t calibrated error bar.
pub use crate::matrix::T_FACTOR;

/// `--target-error`: absolute on `F`, or relative to the estimate (`E%`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TargetError {
    Absolute(f64),
    /// A fraction (the `%` value divided by 100).
    Relative(f64),
}

impl TargetError {
    /// The error bar a pair with estimate `value` must reach.
    pub fn threshold(&self, value: f64) -> f64 {
        match *self {
            TargetError::Absolute(e) => e,
            TargetError::Relative(r) => r * value.abs(),
        }
    }
}

impl FromStr for TargetError {
    type Err = String;
    fn from_str(s: &str) -> Result<TargetError, String> {
        let (num, relative) = match s.strip_suffix('%') {
            Some(n) => (n, true),
            None => (s, false),
        };
        let v: f64 = num
            .trim()
            .parse()
            .map_err(|_| format!("expected a number or a percentage, got '{s}'"))?;
        if !(v.is_finite() && v > 0.0) {
            return Err(format!(
                "the target error must be positive and finite, got '{s}'"
            ));
        }
        Ok(if relative {
            TargetError::Relative(v / 100.0)
        } else {
            TargetError::Absolute(v)
        })
    }
}

impl fmt::Display for TargetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TargetError::Absolute(e) => write!(f, "{e}"),
            TargetError::Relative(r) => write!(f, "{}%", r * 100.0),
        }
    }
}

/// How many samples a pair gets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleBudget {
    /// Samples per pair without a target.
    pub samples: u32,
    pub target: Option<TargetError>,
    /// With a target: samples to start from and the most to spend.
    pub min_samples: u32,
    pub max_samples: u32,
}

impl SampleBudget {
    /// A fixed budget of `samples` per pair.
    pub fn fixed(samples: u32) -> Self {
        SampleBudget {
            samples,
            target: None,
            min_samples: samples,
            max_samples: samples,
        }
    }

    fn per_replicate(n: u32) -> u32 {
        n.max(1).div_ceil(REPLICATES).min(MAX_STREAM_SAMPLES)
    }

    /// Samples per pair actually used without a target (whole replicates).
    pub fn samples_per_pair(&self) -> u32 {
        REPLICATES * Self::per_replicate(self.samples)
    }
}

/// Runs the replicates of one pair. `sum(r, k0, k1)` returns the sum of the per-sample values
/// of replicate `r` over sample indices `k0..k1`, and the rays it cast. `floor` is an error
/// the samples cannot reduce (a control variate's quadrature and geometry error): it is
/// combined with the replicates' error bar before the target is checked. `nothing_seen` says
/// whether every sample so far was blocked: a relative target cannot be met on a value not
/// yet seen (it is 0 relative to 0), so such a pair stops at `--min-samples` and counts as not
/// met, instead of being refined to `--max-samples` for nothing. Every replicate sum being 0
/// counts as nothing seen too.
pub(crate) fn replicated(
    budget: &SampleBudget,
    cells: &CounterCells,
    floor: f64,
    nothing_seen: &dyn Fn() -> bool,
    sum: &mut dyn FnMut(u32, u32, u32) -> (f64, u64),
) -> Estimate {
    let (mut per, most) = match budget.target {
        None => (SampleBudget::per_replicate(budget.samples), 0),
        Some(_) => (
            SampleBudget::per_replicate(budget.min_samples),
            SampleBudget::per_replicate(budget.max_samples),
        ),
    };
    let mut sums = [0.0f64; REPLICATES as usize];
    let mut rays = 0;
    let mut done = 0;
    loop {
        for (r, s) in sums.iter_mut().enumerate() {
            let (v, n) = sum(r as u32, done, per);
            *s += v;
            rays += n;
        }
        done = per;
        let means = sums.map(|s| s / per as f64);
        let (value, se) = mean_and_stderr(&means);
        let stderr = libm::hypot(se * T_FACTOR, floor);
        let Some(target) = budget.target else {
            cells.stderr(stderr);
            return Estimate {
                value,
                stderr,
                rays,
                replicates: Estimate::deviations(&means, value),
            };
        };
        let met = stderr <= target.threshold(value);
        let unseen = matches!(target, TargetError::Relative(_))
            && (nothing_seen() || sums.iter().all(|&s| s == 0.0));
        if met || unseen || per >= most {
            cells.target(met);
            cells.stderr(stderr);
            return Estimate {
                value,
                stderr,
                rays,
                replicates: Estimate::deviations(&means, value),
            };
        }
        per = (per * 2).min(most);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse_and_reject_nonsense() {
        assert_eq!("1e-3".parse(), Ok(TargetError::Absolute(1e-3)));
        assert_eq!("0.5%".parse(), Ok(TargetError::Relative(0.005)));
        for bad in ["-1", "0", "nan", "inf", "x%", ""] {
            assert!(bad.parse::<TargetError>().is_err(), "{bad}");
        }
    }

    #[test]
    fn refinement_doubles_until_the_target_is_met() {
        let cells = CounterCells::default();
        let budget = SampleBudget {
            samples: 0,
            target: Some(TargetError::Absolute(1e-3)),
            min_samples: 16,
            max_samples: 1 << 14,
        };
        // Values alternating ±1 around 0.5 per index, offset per replicate: the spread of the
        // replicate means falls like 1/n.
        let mut calls = 0;
        let e = replicated(&budget, &cells, 0.0, &|| false, &mut |r, k0, k1| {
            calls += 1;
            let s: f64 = (k0..k1)
                .map(|k| 0.5 + if (k + r) % 2 == 0 { 0.5 } else { -0.5 })
                .sum();
            (s, (k1 - k0) as u64)
        });
        assert!(e.stderr <= 1e-3 && calls > 16, "{e:?}, {calls} calls");
        assert_eq!(cells.get().target_met, 1);
    }
}

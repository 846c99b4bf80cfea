//! The sparse form factor matrix: compressed sparse rows with an error bar on every entry.
//!
//! Row `i` holds the estimated `F_ij` (fraction of the power leaving patch `i` that arrives at
//! patch `j`) with `u32` column indices, `f32` values and `f32` standard errors. An entry may
//! be 0 with a positive error bar: a pair none of whose rays got through, whose bar bounds what
//! its samples may have missed. Row sums and their standard errors are accumulated in `f64`.
//!
//! **Correlated errors.** The entries of a row share sample points (a patch's points serve its
//! whole row), so their errors are correlated and the row sum's error is not the root sum of
//! squares of the entries' bars. Each sampled entry comes with its [`Deviations`]: how far
//! each of the [`REPLICATES`] independently scrambled replicates' means lies from the value.
//! Replicate `r` of the row sum is then the sum of the entries' replicate `r`, and the row
//! sum's error bar is the spread of those replicate sums ([`replicate_stderr`]), which holds
//! whatever the correlation. The part of an entry's bar its replicates do not show (an
//! unresolved pair's bound, a control variate's quadrature error, an exact value's rounding)
//! is added as independent. The matrix keeps every entry's deviations only when asked
//! ([`FormFactorMatrix::from_replicated_rows`] with `keep`), for functions of the whole
//! matrix such as the radiosity's error bar; it always keeps the row sums' replicates.

/// One estimated entry of a row: column, value and its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entry {
    pub j: u32,
    pub value: f32,
    /// Standard error of `value`; NaN where the estimator gives none (a hemicube with one
    /// sample point), 0 where the value is exact.
    pub stderr: f32,
}

/// Independent replicates behind every sampled entry.
pub const REPLICATES: usize = 16;

/// Replicate means minus the value of one entry (they sum to 0 up to rounding).
pub type Deviations = [f32; REPLICATES];

/// `t₁₅(1 − 0.00135) / 3`: turns the spread of [`REPLICATES`] replicates into an error bar
/// whose ±3 interval is the 99.73 % one (the Student-t correction for 16 replicates).
pub const T_FACTOR: f64 = 3.586_386 / 3.0;

/// Standard error of the mean of [`REPLICATES`] replicates given their deviations from the
/// mean, Student-t calibrated ([`T_FACTOR`]).
pub fn replicate_stderr(devs: impl IntoIterator<Item = f64>) -> f64 {
    let r = REPLICATES as f64;
    let ss: f64 = devs.into_iter().map(|d| d * d).sum();
    T_FACTOR * (ss / (r * (r - 1.0))).sqrt()
}

/// The variance of an entry's bar that its replicates do not show, and its deviations (if it
/// has any), as f64.
fn split(e: &Entry, devs: Option<&Deviations>) -> (f64, [f64; REPLICATES]) {
    let bar = if e.stderr.is_finite() {
        e.stderr as f64
    } else {
        0.0
    };
    match devs {
        None => (bar * bar, [0.0; REPLICATES]),
        Some(d) => {
            let d = d.map(f64::from);
            let shown = replicate_stderr(d);
            ((bar * bar - shown * shown).max(0.0), d)
        }
    }
}

/// Compressed sparse rows of `F`, square, `n × n`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FormFactorMatrix {
    n: usize,
    row_start: Vec<usize>,
    cols: Vec<u32>,
    values: Vec<f32>,
    stderrs: Vec<f32>,
    row_sums: Vec<f64>,
    row_sum_stderrs: Vec<f64>,
    /// Per row: replicate sums minus the row sum, and the variance shown by no replicate.
    row_devs: Vec<[f64; REPLICATES]>,
    row_unshown: Vec<f64>,
    /// Per entry, when kept: its deviations (zeros for an entry without replicates) and the
    /// variance of its bar they do not show.
    entry_devs: Vec<Deviations>,
    entry_unshown: Vec<f32>,
}

impl FormFactorMatrix {
    /// Builds the matrix from one vector of entries per row, each sorted by column, their
    /// errors taken as independent (no replicates).
    ///
    /// # Panics
    /// If a row is not strictly sorted by column or names a column `>= rows.len()`.
    #[track_caller]
    pub fn from_rows(rows: Vec<Vec<Entry>>) -> FormFactorMatrix {
        let rows = rows
            .into_iter()
            .map(|r| r.into_iter().map(|e| (e, None)).collect())
            .collect();
        Self::from_replicated_rows(rows, false)
    }

    /// Builds the matrix from entries with their replicates' deviations (`None`: an entry
    /// whose error is independent of the rest, such as an exact value or an unresolved pair).
    /// With `keep` every entry's deviations are stored (64 bytes more per entry) for
    /// [`FormFactorMatrix::deviations`]; the row sums' replicates are always stored.
    ///
    /// # Panics
    /// If a row is not strictly sorted by column or names a column `>= rows.len()`.
    #[track_caller]
    pub fn from_replicated_rows(
        rows: Vec<Vec<(Entry, Option<Deviations>)>>,
        keep: bool,
    ) -> FormFactorMatrix {
        let n = rows.len();
        let nnz: usize = rows.iter().map(Vec::len).sum();
        let mut m = FormFactorMatrix {
            n,
            row_start: Vec::with_capacity(n + 1),
            cols: Vec::with_capacity(nnz),
            values: Vec::with_capacity(nnz),
            stderrs: Vec::with_capacity(nnz),
            row_sums: Vec::with_capacity(n),
            row_sum_stderrs: Vec::with_capacity(n),
            row_devs: Vec::with_capacity(n),
            row_unshown: Vec::with_capacity(n),
            entry_devs: Vec::with_capacity(if keep { nnz } else { 0 }),
            entry_unshown: Vec::with_capacity(if keep { nnz } else { 0 }),
        };
        m.row_start.push(0);
        for row in rows {
            assert!(
                row.windows(2).all(|w| w[0].0.j < w[1].0.j),
                "row entries must be sorted by column"
            );
            let mut sum = 0.0f64;
            let mut unshown = 0.0f64;
            let mut devs = [0.0f64; REPLICATES];
            for (e, d) in &row {
                assert!((e.j as usize) < n, "column {} out of range {n}", e.j);
                m.cols.push(e.j);
                m.values.push(e.value);
                m.stderrs.push(e.stderr);
                sum += e.value as f64;
                let (u, ed) = split(e, d.as_ref());
                unshown += u;
                for (a, b) in devs.iter_mut().zip(ed) {
                    *a += b;
                }
                if keep {
                    m.entry_devs.push(d.unwrap_or([0.0; REPLICATES]));
                    m.entry_unshown.push(u as f32);
                }
            }
            m.row_sums.push(sum);
            m.row_sum_stderrs
                .push(libm::hypot(replicate_stderr(devs), unshown.sqrt()));
            m.row_devs.push(devs);
            m.row_unshown.push(unshown);
            m.row_start.push(m.cols.len());
        }
        m
    }

    /// Multiplies row `i` by `factors[i]`: its entries, their error bars and replicate
    /// deviations, and the row sum with its bar. A factor of exactly 1 leaves the row's bits.
    ///
    /// # Panics
    /// If `factors` does not have one factor per row.
    #[track_caller]
    pub fn scale_rows(&mut self, factors: &[f64]) {
        assert_eq!(factors.len(), self.n, "one factor per row");
        let keep = !self.entry_devs.is_empty();
        for (i, &f) in factors.iter().enumerate() {
            if f == 1.0 {
                continue;
            }
            for k in self.row_start[i]..self.row_start[i + 1] {
                self.values[k] = (f64::from(self.values[k]) * f) as f32;
                self.stderrs[k] = (f64::from(self.stderrs[k]) * f) as f32;
                if keep {
                    self.entry_devs[k]
                        .iter_mut()
                        .for_each(|d| *d = (f64::from(*d) * f) as f32);
                    self.entry_unshown[k] = (f64::from(self.entry_unshown[k]) * f * f) as f32;
                }
            }
            self.row_sums[i] *= f;
            self.row_sum_stderrs[i] *= f;
            self.row_devs[i].iter_mut().for_each(|d| *d *= f);
            self.row_unshown[i] *= f * f;
        }
    }

    /// Whether every entry's deviations are stored ([`FormFactorMatrix::deviations`]).
    pub fn has_deviations(&self) -> bool {
        self.entry_devs.len() == self.cols.len() && !self.cols.is_empty()
    }

    /// Row `i`'s entries' replicate deviations and the variance of their bars that the
    /// replicates do not show (`None` unless the matrix was built keeping them).
    pub fn deviations(&self, i: usize) -> Option<(&[Deviations], &[f32])> {
        if !self.has_deviations() {
            return None;
        }
        let (a, b) = (self.row_start[i], self.row_start[i + 1]);
        Some((&self.entry_devs[a..b], &self.entry_unshown[a..b]))
    }

    /// Row `i`'s sum's replicate deviations and the variance no replicate shows.
    pub fn row_sum_deviations(&self, i: usize) -> (&[f64; REPLICATES], f64) {
        (&self.row_devs[i], self.row_unshown[i])
    }

    /// Builds the matrix from rows read from a file, checking what [`Self::from_rows`]
    /// asserts and what no form factor matrix has: columns strictly sorted and in range, no
    /// diagonal entry (a planar patch does not see itself), values and error bars finite and
    /// non-negative. The message names the row and column at fault.
    pub fn try_from_rows(rows: Vec<Vec<Entry>>) -> Result<FormFactorMatrix, String> {
        let n = rows.len();
        for (i, row) in rows.iter().enumerate() {
            for (k, e) in row.iter().enumerate() {
                if e.j as usize >= n {
                    return Err(format!(
                        "row {i}: column {} out of range ({n} patches)",
                        e.j
                    ));
                }
                if k > 0 && row[k - 1].j >= e.j {
                    return Err(format!(
                        "row {i}: column {} after column {} (duplicate or unsorted)",
                        e.j,
                        row[k - 1].j
                    ));
                }
                if e.j as usize == i {
                    return Err(format!("row {i}: diagonal entry F_ii = {}", e.value));
                }
                if !(e.value.is_finite() && e.value >= 0.0) {
                    return Err(format!(
                        "entry ({i}, {}): value {} is not a form factor",
                        e.j, e.value
                    ));
                }
                if !(e.stderr.is_nan() || e.stderr >= 0.0) || e.stderr.is_infinite() {
                    return Err(format!(
                        "entry ({i}, {}): error bar {} is negative or infinite",
                        e.j, e.stderr
                    ));
                }
            }
        }
        Ok(FormFactorMatrix::from_rows(rows))
    }

    /// Number of patches (rows and columns).
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored nonzero entries.
    pub fn nnz(&self) -> usize {
        self.cols.len()
    }

    /// Columns, values and standard errors of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f32], &[f32]) {
        let (a, b) = (self.row_start[i], self.row_start[i + 1]);
        (&self.cols[a..b], &self.values[a..b], &self.stderrs[a..b])
    }

    /// Iterates over the entries of row `i`.
    pub fn row_entries(&self, i: usize) -> impl Iterator<Item = Entry> + '_ {
        let (c, v, s) = self.row(i);
        c.iter()
            .zip(v)
            .zip(s)
            .map(|((&j, &value), &stderr)| Entry { j, value, stderr })
    }

    /// `F_ij` (0 where not stored).
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.entry(i, j).map_or(0.0, |e| e.value)
    }

    /// The stored entry `(i, j)`, if any.
    pub fn entry(&self, i: usize, j: usize) -> Option<Entry> {
        let (c, v, s) = self.row(i);
        c.binary_search(&(j as u32)).ok().map(|k| Entry {
            j: j as u32,
            value: v[k],
            stderr: s[k],
        })
    }

    /// `Σ_j F_ij`, accumulated in f64.
    pub fn row_sum(&self, i: usize) -> f64 {
        self.row_sums[i]
    }

    /// Standard error of the row sum: the spread of the row's replicate sums (which holds
    /// for entries that share sample points), with the variance no replicate shows added.
    pub fn row_sum_stderr(&self, i: usize) -> f64 {
        self.row_sum_stderrs[i]
    }

    /// `y = F x` in f64.
    ///
    /// # Panics
    /// If `x` or `y` is not of length `n`.
    #[track_caller]
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.n && y.len() == self.n, "dimension mismatch");
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = self.row_dot(i, x);
        }
    }

    /// `Σ_j F_ij x_j` for one row, in f64.
    #[inline]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (c, v, _) = self.row(i);
        c.iter()
            .zip(v)
            .map(|(&j, &f)| f as f64 * x[j as usize])
            .sum()
    }

    /// Bytes held by the matrix's arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.row_start.capacity() * size_of::<usize>()
            + self.cols.capacity() * size_of::<u32>()
            + (self.values.capacity() + self.stderrs.capacity()) * size_of::<f32>()
            + (self.row_sums.capacity() + self.row_sum_stderrs.capacity()) * size_of::<f64>()
            + self.row_devs.capacity() * size_of::<[f64; REPLICATES]>()
            + self.row_unshown.capacity() * size_of::<f64>()
            + self.entry_devs.capacity() * size_of::<Deviations>()
            + self.entry_unshown.capacity() * size_of::<f32>()
    }

    /// Largest standard error over all entries (NaN entries ignored).
    pub fn max_stderr(&self) -> f32 {
        self.stderrs
            .iter()
            .copied()
            .filter(|s| s.is_finite())
            .fold(0.0, f32::max)
    }

    /// Mean standard error over the stored entries (NaN entries ignored).
    pub fn mean_stderr(&self) -> f64 {
        let (sum, count) = self
            .stderrs
            .iter()
            .filter(|s| s.is_finite())
            .fold((0.0f64, 0usize), |(s, c), &e| (s + e as f64, c + 1));
        if count == 0 {
            0.0
        } else {
            sum / count as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(j: u32, value: f32, stderr: f32) -> Entry {
        Entry { j, value, stderr }
    }

    #[test]
    fn rows_sums_and_products() {
        let m = FormFactorMatrix::from_rows(vec![
            vec![e(1, 0.25, 0.01), e(2, 0.5, 0.02)],
            vec![],
            vec![e(0, 1.0, 0.0)],
        ]);
        assert_eq!(m.nnz(), 3);
        assert_eq!(m.get(0, 2), 0.5);
        assert_eq!(m.get(1, 0), 0.0);
        assert!((m.row_sum(0) - 0.75).abs() < 1e-12);
        assert!((m.row_sum_stderr(0) - (0.0005f64).sqrt()).abs() < 1e-6);
        let mut y = [0.0; 3];
        m.mul_vec(&[1.0, 2.0, 4.0], &mut y);
        assert_eq!(y, [2.5, 0.0, 1.0]);
    }
}

//! A minimal f64 compressed-sparse-row matrix for the solvers' derived matrices.

/// Rows of `(column, value)` pairs, each row sorted by column.
#[derive(Clone, Debug, Default)]
pub(crate) struct Csr {
    start: Vec<usize>,
    cols: Vec<u32>,
    vals: Vec<f64>,
}

impl Csr {
    /// An empty matrix (no rows) with room for `nnz` entries.
    pub(crate) fn with_capacity(nnz: usize) -> Csr {
        Csr {
            start: vec![0],
            cols: Vec::with_capacity(nnz),
            vals: Vec::with_capacity(nnz),
        }
    }

    /// Appends an entry to the row being built; columns must increase within a row.
    pub(crate) fn push(&mut self, j: u32, v: f64) {
        self.cols.push(j);
        self.vals.push(v);
    }

    /// Closes the row being built.
    pub(crate) fn end_row(&mut self) {
        self.start.push(self.cols.len());
    }

    /// Number of rows.
    pub(crate) fn rows(&self) -> usize {
        self.start.len() - 1
    }

    /// Columns and values of row `i`.
    #[inline]
    pub(crate) fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.start[i], self.start[i + 1]);
        (&self.cols[a..b], &self.vals[a..b])
    }

    /// Entry `(i, j)`, 0 if not stored.
    pub(crate) fn entry(&self, i: usize, j: usize) -> f64 {
        let (c, v) = self.row(i);
        c.binary_search(&(j as u32)).map_or(0.0, |k| v[k])
    }

    /// The transpose, with `n_cols` rows; its rows come out sorted.
    pub(crate) fn transpose(&self, n_cols: usize) -> Csr {
        let mut count = vec![0usize; n_cols + 1];
        for &j in &self.cols {
            count[j as usize + 1] += 1;
        }
        for k in 0..n_cols {
            count[k + 1] += count[k];
        }
        let start = count.clone();
        let mut cols = vec![0u32; self.cols.len()];
        let mut vals = vec![0.0; self.vals.len()];
        for i in 0..self.rows() {
            let (c, v) = self.row(i);
            for (&j, &a) in c.iter().zip(v) {
                let slot = &mut count[j as usize];
                cols[*slot] = i as u32;
                vals[*slot] = a;
                *slot += 1;
            }
        }
        Csr { start, cols, vals }
    }

    /// `(M + Mᵀ) / 2` of a square matrix, merging each row with the transpose's.
    pub(crate) fn symmetric_part(&self) -> Csr {
        let t = self.transpose(self.rows());
        let mut out = Csr::with_capacity(2 * self.cols.len());
        for i in 0..self.rows() {
            merge_half_sum(self.row(i), t.row(i), &mut out);
            out.end_row();
        }
        out
    }
}

/// Pushes `(a + b) / 2` of two sorted sparse rows onto `out`.
pub(crate) fn merge_half_sum(
    (ac, av): (&[u32], &[f64]),
    (bc, bv): (&[u32], &[f64]),
    out: &mut Csr,
) {
    let (mut p, mut q) = (0, 0);
    while p < ac.len() || q < bc.len() {
        let ja = ac.get(p).copied().unwrap_or(u32::MAX);
        let jb = bc.get(q).copied().unwrap_or(u32::MAX);
        if ja == jb {
            out.push(ja, 0.5 * (av[p] + bv[q]));
            p += 1;
            q += 1;
        } else if ja < jb {
            out.push(ja, 0.5 * av[p]);
            p += 1;
        } else {
            out.push(jb, 0.5 * bv[q]);
            q += 1;
        }
    }
}

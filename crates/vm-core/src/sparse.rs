//! Sparse LDLᵀ factorisation of the virtual mechanism's mass matrix, and a dense Cholesky
//! reference.
//!
//! The mass matrix of a tree-structured mechanism couples a degree of freedom only with its
//! ancestors and descendants (and independent 2-DoF contact chains couple with nothing else).
//! Eliminating every degree of freedom before its ancestors produces no fill-in, so the factor
//! has exactly the pattern of M. The symbolic analysis (elimination tree, column counts) is done
//! once at compile time; the numeric factorisation and the solves run in preallocated buffers.
//!
//! The numeric kernel is the up-looking LDLᵀ of QDLDL (Stellato, Banjac, Goulart et al., 2020),
//! on the upper triangle of the permuted matrix in compressed-column form; its structural steps
//! (the elimination-tree reach of each row, where each entry of L goes) are recorded once at
//! compile time, so the numeric factorisation only does arithmetic.

use crate::error::{Error, Result};

const NONE: usize = usize::MAX;

/// Symbolic structure: the permuted upper-triangular pattern of M and its elimination tree.
#[derive(Clone, Debug)]
pub struct SparseLdlSymbolic {
    /// Matrix dimension.
    pub n: usize,
    /// Column pointers of the upper triangle (len n + 1).
    pub col_ptr: Vec<usize>,
    /// Row indices (sorted within each column, the diagonal last).
    pub row_index: Vec<usize>,
    /// Column pointers of the strictly lower factor L.
    l_ptr: Vec<usize>,
    /// Row indices of L (fixed by the pattern).
    l_index: Vec<usize>,
    /// For each row k (`row_ptr`), the columns c < k with L(k, c) ≠ 0 in the order the
    /// up-looking factorisation eliminates them, with the position of L(k, c) in `l_value`.
    /// Recorded once here, so the numeric factorisation walks no elimination tree.
    row_ops: Vec<(usize, usize)>,
    row_ptr: Vec<usize>,
}

/// Numeric factor and scratch space (lives in the workspace).
#[derive(Clone, Debug)]
pub struct SparseLdlNumeric {
    l_value: Vec<f64>,
    d: Vec<f64>,
    d_inv: Vec<f64>,
    y_value: Vec<f64>,
}

impl SparseLdlSymbolic {
    /// Analyses an upper-triangular pattern given as (col_ptr, row_index), rows sorted per
    /// column with the diagonal present in every column.
    pub fn new(n: usize, col_ptr: Vec<usize>, row_index: Vec<usize>) -> Result<Self> {
        let mut etree = vec![NONE; n];
        let mut l_count = vec![0usize; n];
        let mut work = vec![NONE; n];
        for j in 0..n {
            let column = &row_index[col_ptr[j]..col_ptr[j + 1]];
            if column.last() != Some(&j) {
                return Err(Error::SingularMassMatrix {
                    message: format!("no diagonal entry in column {j}"),
                });
            }
            work[j] = j;
            for &row in column {
                let mut i = row;
                while work[i] != j {
                    if etree[i] == NONE {
                        etree[i] = j;
                    }
                    l_count[i] += 1;
                    work[i] = j;
                    i = etree[i];
                }
            }
        }
        let mut l_ptr = vec![0usize; n + 1];
        for i in 0..n {
            l_ptr[i + 1] = l_ptr[i] + l_count[i];
        }
        // The numeric kernel's structural steps, once: the reach of each row in the
        // elimination tree and where each entry of L lands.
        let mut l_index = vec![0usize; l_ptr[n]];
        let mut next_in_column: Vec<usize> = l_ptr[..n].to_vec();
        let mut used = vec![false; n];
        let mut reach = Vec::with_capacity(n);
        let mut path = Vec::with_capacity(n);
        let mut row_ops = Vec::new();
        let mut row_ptr = vec![0usize; n + 1];
        for k in 0..n {
            reach.clear();
            for &row in &row_index[col_ptr[k]..col_ptr[k + 1]] {
                if row == k || used[row] {
                    continue;
                }
                used[row] = true;
                path.clear();
                path.push(row);
                let mut next = etree[row];
                while next != NONE && next < k && !used[next] {
                    used[next] = true;
                    path.push(next);
                    next = etree[next];
                }
                reach.extend(path.iter().rev());
            }
            for &c in reach.iter().rev() {
                let q = next_in_column[c];
                l_index[q] = k;
                next_in_column[c] += 1;
                row_ops.push((c, q));
                used[c] = false;
            }
            row_ptr[k + 1] = row_ops.len();
        }
        Ok(SparseLdlSymbolic {
            n,
            col_ptr,
            row_index,
            l_ptr,
            l_index,
            row_ops,
            row_ptr,
        })
    }

    /// Number of stored entries of the upper triangle of M.
    pub fn nnz(&self) -> usize {
        self.row_index.len()
    }

    /// Number of stored entries of the strictly lower factor (equal to nnz − n when there is
    /// no fill-in).
    pub fn factor_nnz(&self) -> usize {
        self.l_ptr[self.n]
    }

    /// Allocates the numeric buffers for this structure.
    pub fn numeric(&self) -> SparseLdlNumeric {
        let n = self.n;
        let nl = self.factor_nnz();
        SparseLdlNumeric {
            l_value: vec![0.0; nl],
            d: vec![0.0; n],
            d_inv: vec![0.0; n],
            y_value: vec![0.0; n],
        }
    }

    /// Numeric factorisation of the matrix whose upper-triangle values are `values` (in the
    /// order of `row_index`). Fails with the column index if a pivot is not positive.
    pub fn factor(&self, values: &[f64], num: &mut SparseLdlNumeric) -> std::result::Result<(), usize> {
        // `y_value` is all zeros between rows (each used entry is reset below).
        for k in 0..self.n {
            let mut d = 0.0;
            let column = self.col_ptr[k]..self.col_ptr[k + 1];
            for (&row, &value) in self.row_index[column.clone()].iter().zip(&values[column]) {
                if row == k {
                    d = value;
                } else {
                    num.y_value[row] = value;
                }
            }
            for &(c, q) in &self.row_ops[self.row_ptr[k]..self.row_ptr[k + 1]] {
                let y_c = num.y_value[c];
                for j in self.l_ptr[c]..q {
                    num.y_value[self.l_index[j]] -= num.l_value[j] * y_c;
                }
                let l = y_c * num.d_inv[c];
                num.l_value[q] = l;
                d -= y_c * l;
                num.y_value[c] = 0.0;
            }
            if d <= 0.0 || !d.is_finite() {
                for v in num.y_value.iter_mut() {
                    *v = 0.0;
                }
                return Err(k);
            }
            num.d[k] = d;
            num.d_inv[k] = 1.0 / d;
        }
        Ok(())
    }

    /// Solves (L D Lᵀ) x = b in place.
    pub fn solve(&self, num: &SparseLdlNumeric, x: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let xi = x[i];
            for j in self.l_ptr[i]..self.l_ptr[i + 1] {
                x[self.l_index[j]] -= num.l_value[j] * xi;
            }
        }
        for (xi, d_inv) in x.iter_mut().zip(&num.d_inv) {
            *xi *= d_inv;
        }
        for i in (0..n).rev() {
            let mut xi = x[i];
            for j in self.l_ptr[i]..self.l_ptr[i + 1] {
                xi -= num.l_value[j] * x[self.l_index[j]];
            }
            x[i] = xi;
        }
    }
}

impl SparseLdlNumeric {
    /// The diagonal D of the factorisation.
    pub fn d(&self) -> &[f64] {
        &self.d
    }

    /// Entries of the strictly lower factor as (row, col, value).
    pub fn l_entries<'a>(&'a self, sym: &'a SparseLdlSymbolic) -> impl Iterator<Item = (usize, usize, f64)> + 'a {
        (0..sym.n).flat_map(move |c| (sym.l_ptr[c]..sym.l_ptr[c + 1]).map(move |j| (sym.l_index[j], c, self.l_value[j])))
    }
}

/// In-place dense Cholesky factorisation A = L Lᵀ of a row-major n×n matrix (lower triangle
/// used and overwritten). Fails with the column index of the first non-positive pivot.
pub fn dense_cholesky(a: &mut [f64], n: usize) -> std::result::Result<(), usize> {
    for j in 0..n {
        let mut diag = a[j * n + j];
        for k in 0..j {
            diag -= a[j * n + k] * a[j * n + k];
        }
        if diag <= 0.0 || !diag.is_finite() {
            return Err(j);
        }
        let l_jj = diag.sqrt();
        a[j * n + j] = l_jj;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / l_jj;
        }
    }
    Ok(())
}

/// Solves L Lᵀ x = b in place with the factor from [`dense_cholesky`].
pub fn dense_cholesky_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i * n + k] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
}

//! The Newton system's sparsity: lower-triangular CSC over free degrees of freedom, fixed
//! for a mesh, with a precomputed scatter table per element and a faer Cholesky whose
//! symbolic analysis is done once and reused by every factorisation.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use super::elements::packed;

/// Lower triangle (row ≥ column) of a symmetric matrix over the free DOFs.
#[derive(Clone)]
pub struct Pattern {
    pub dofs: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Per element: value index of each (row DOF, column DOF) of its 12×12 block that lies
    /// in the lower triangle and on free DOFs, as (where the entry lies in the element's
    /// packed Hessian, value index).
    pub scatter: Vec<Vec<(u8, u32)>>,
    /// Value index of each free DOF's diagonal entry.
    pub diagonal: Vec<usize>,
    symbolic: Option<Arc<SymbolicCholesky<usize>>>,
}

impl Pattern {
    /// `dof_of[v]` is vertex v's first DOF (3 consecutive) or `None` when fixed.
    pub fn new(elements: &[[usize; 4]], dof_of: &[Option<usize>], dofs: usize) -> Self {
        let vertex_dofs = dofs / 3;
        let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); vertex_dofs];
        for t in elements {
            for &a in t {
                for &b in t {
                    if let (Some(da), Some(db)) = (dof_of[a], dof_of[b]) {
                        if db >= da {
                            neighbours[da / 3].push(db / 3);
                        }
                    }
                }
            }
        }
        for (a, n) in neighbours.iter_mut().enumerate() {
            n.push(a);
            n.sort_unstable();
            n.dedup();
        }
        let mut col_ptr = vec![0usize];
        let mut row_idx = Vec::new();
        for (a, n) in neighbours.iter().enumerate() {
            for ca in 0..3 {
                let col = 3 * a + ca;
                for &b in n {
                    for cb in 0..3 {
                        let row = 3 * b + cb;
                        if row >= col {
                            row_idx.push(row);
                        }
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        let find = |row: usize, col: usize| -> usize {
            let (start, end) = (col_ptr[col], col_ptr[col + 1]);
            start + row_idx[start..end].binary_search(&row).expect("entry in pattern")
        };
        let diagonal = (0..dofs).map(|d| find(d, d)).collect();
        let scatter = elements
            .iter()
            .map(|t| {
                let mut s = Vec::new();
                for (k, &a) in t.iter().enumerate() {
                    for (l, &b) in t.iter().enumerate() {
                        let (Some(da), Some(db)) = (dof_of[a], dof_of[b]) else { continue };
                        for i in 0..3 {
                            for j in 0..3 {
                                let (row, col) = (da + i, db + j);
                                if row >= col {
                                    s.push((packed(3 * k + i, 3 * l + j) as u8, find(row, col) as u32));
                                }
                            }
                        }
                    }
                }
                s
            })
            .collect();
        Self { dofs, col_ptr, row_idx, scatter, diagonal, symbolic: None }
    }

    pub fn nonzeros(&self) -> usize {
        self.row_idx.len()
    }

    /// A x for the symmetric matrix whose lower triangle is `values`.
    pub fn symmetric_times(&self, values: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.dofs];
        for col in 0..self.dofs {
            for at in self.col_ptr[col]..self.col_ptr[col + 1] {
                let row = self.row_idx[at];
                y[row] += values[at] * x[col];
                if row != col {
                    y[col] += values[at] * x[row];
                }
            }
        }
        y
    }

    /// Solves A x = b (A symmetric positive definite, its lower triangle `values`) by
    /// conjugate gradients preconditioned with `factor`, the Cholesky factor of a nearby
    /// matrix: Ok((x, iterations)) once the residual r satisfies rᵀF⁻¹r ≤ tolerance²
    /// bᵀF⁻¹b, Err(iterations) when `max_iterations` do not get there or A is not
    /// positive definite along a search direction.
    pub fn preconditioned_cg(&self, values: &[f64], b: &[f64], factor: &Factor, tolerance: f64, max_iterations: usize) -> Result<(Vec<f64>, usize), usize> {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>();
        let mut x = vec![0.0; self.dofs];
        let mut r = b.to_vec();
        let mut z = r.clone();
        factor.solve_in_place(&mut z);
        let mut rz = dot(&r, &z);
        let target = tolerance * tolerance * rz;
        if !(rz.is_finite() && rz > 0.0) {
            return if rz == 0.0 { Ok((x, 0)) } else { Err(0) };
        }
        let mut p = z.clone();
        for iteration in 1..=max_iterations {
            let ap = self.symmetric_times(values, &p);
            let pap = dot(&p, &ap);
            if !(pap.is_finite() && pap > 0.0) {
                return Err(iteration);
            }
            let alpha = rz / pap;
            x.iter_mut().zip(&p).for_each(|(x, p)| *x += alpha * p);
            r.iter_mut().zip(&ap).for_each(|(r, ap)| *r -= alpha * ap);
            z.copy_from_slice(&r);
            factor.solve_in_place(&mut z);
            let next = dot(&r, &z);
            if next <= target {
                return Ok((x, iteration));
            }
            let beta = next / rz;
            rz = next;
            p.iter_mut().zip(&z).for_each(|(p, z)| *p = z + beta * *p);
        }
        Err(max_iterations)
    }

    fn symbolic_ref(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.dofs, self.dofs, &self.col_ptr, None, &self.row_idx)
    }

    /// Cholesky factorisation of the matrix with these `values`; the symbolic analysis
    /// (fill-reducing ordering, elimination tree) is computed on first use and reused.
    pub fn factorize(&mut self, values: &[f64]) -> Result<Factor, String> {
        if self.symbolic.is_none() {
            // Supernodal at every size. faer's automatic choice (a flop-per-nonzero ratio)
            // takes the simplicial factorisation for the 810-tet bench beam, where it
            // measured 1.2 ms against the supernodal one's 0.4-0.7 ms (a step 7.5-9.9 ->
            // 4.2-5.5 ms); at 240 tets they tie and from 1,920 tets up it picks supernodal.
            let params = CholeskySymbolicParams { supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL, ..Default::default() };
            let symbolic = factorize_symbolic_cholesky(self.symbolic_ref(), Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|e| format!("symbolic Cholesky: {e:?}"))?;
            self.symbolic = Some(Arc::new(symbolic));
        }
        let symbolic = self.symbolic.clone().expect("set above");
        let matrix = SparseColMatRef::new(self.symbolic_ref(), values);
        let mut l = vec![0.0; symbolic.len_val()];
        let mut buffer = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
        symbolic
            .factorize_numeric_llt(&mut l, matrix, Side::Lower, Default::default(), Par::Seq, MemStack::new(&mut buffer), Default::default())
            .map_err(|e| format!("{e:?}"))?;
        Ok(Factor { symbolic, l })
    }
}

/// A numeric Cholesky factor.
pub struct Factor {
    symbolic: Arc<SymbolicCholesky<usize>>,
    l: Vec<f64>,
}

impl Factor {
    /// Solves A x = b in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = b.len();
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        let mut buffer = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        LltRef::new(&self.symbolic, &self.l).solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut buffer));
    }
}

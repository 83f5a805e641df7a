//! Eigenvalues of a general complex (or real) dense matrix with caller-owned scratch:
//! balancing (powers of 2, Parlett & Reinsch), Householder reduction to upper Hessenberg
//! form, then the shifted QR iteration with Wilkinson shifts, Givens rotations and
//! deflation (eigenvalues only). No allocation after [`EigWorkspace::new`].

use super::C64;

/// Scratch memory of the eigenvalue solver for matrices up to `capacity` x `capacity`.
#[derive(Debug, Clone)]
pub struct EigWorkspace {
    n: usize,
    /// Column-major working matrix.
    a: Vec<C64>,
    /// Householder vector.
    v: Vec<C64>,
    /// Givens rotations of one QR sweep (c-like, s-like per step).
    rot: Vec<(C64, C64)>,
    /// Eigenvalues of the last solve.
    values: Vec<C64>,
}

/// The QR iteration did not converge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoConvergence;

impl EigWorkspace {
    /// Workspace for n x n matrices.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            a: vec![C64::new(0.0, 0.0); n * n],
            v: vec![C64::new(0.0, 0.0); n],
            rot: vec![(C64::new(0.0, 0.0), C64::new(0.0, 0.0)); n],
            values: vec![C64::new(0.0, 0.0); n],
        }
    }

    /// Matrix size.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The working matrix (column-major, element (i, j) at `i + n j`): fill it, then call
    /// [`Self::solve`].
    pub fn matrix_mut(&mut self) -> &mut [C64] {
        &mut self.a
    }

    /// Eigenvalues of the last successful [`Self::solve`] (unordered).
    pub fn values(&self) -> &[C64] {
        &self.values
    }

    /// Computes the eigenvalues of the matrix in [`Self::matrix_mut`] (destroying it).
    pub fn solve(&mut self) -> Result<&[C64], NoConvergence> {
        let n = self.n;
        if n == 0 {
            return Ok(&self.values);
        }
        if self
            .a
            .iter()
            .any(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(NoConvergence);
        }
        balance(&mut self.a, n);
        hessenberg(&mut self.a, &mut self.v, n);
        hessenberg_qr(&mut self.a, &mut self.rot, &mut self.values, n)?;
        Ok(&self.values)
    }
}

#[inline]
fn n1(z: C64) -> f64 {
    z.re.abs() + z.im.abs()
}

fn balance(a: &mut [C64], n: usize) {
    for _sweep in 0..40 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += n1(a[j + n * i]);
                    r += n1(a[i + n * j]);
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let e = (0.5 * (r / c).log2()).round();
            if e == 0.0 {
                continue;
            }
            let f = e.exp2();
            if c * f + r / f < 0.95 * (c + r) {
                done = false;
                for j in 0..n {
                    a[j + n * i] *= f; // column i
                    a[i + n * j] /= f; // row i
                }
            }
        }
        if done {
            break;
        }
    }
}

fn hessenberg(a: &mut [C64], v: &mut [C64], n: usize) {
    if n < 3 {
        return;
    }
    for k in 0..n - 2 {
        // x = a[k+1.., k]
        let mut norm2 = 0.0;
        for i in k + 1..n {
            norm2 += a[i + n * k].norm_sqr();
        }
        let norm = norm2.sqrt();
        if norm == 0.0 {
            continue;
        }
        let x0 = a[k + 1 + n * k];
        let phase = if x0.norm() > 0.0 {
            x0 / x0.norm()
        } else {
            C64::new(1.0, 0.0)
        };
        let alpha = -phase * norm;
        // v = x - alpha e1, normalised.
        let mut vn2 = 0.0;
        for i in k + 1..n {
            v[i] = a[i + n * k];
            if i == k + 1 {
                v[i] -= alpha;
            }
            vn2 += v[i].norm_sqr();
        }
        let vn = vn2.sqrt();
        if vn == 0.0 {
            continue;
        }
        for i in k + 1..n {
            v[i] /= vn;
        }
        // Left: A[k+1.., j] -= 2 v (v^H A[k+1.., j]) for j >= k.
        for j in k..n {
            let mut s = C64::new(0.0, 0.0);
            for i in k + 1..n {
                s += v[i].conj() * a[i + n * j];
            }
            s *= 2.0;
            for i in k + 1..n {
                a[i + n * j] -= v[i] * s;
            }
        }
        // Right: A[i, k+1..] -= 2 (A[i, k+1..] v) v^H for all i.
        for i in 0..n {
            let mut s = C64::new(0.0, 0.0);
            for j in k + 1..n {
                s += a[i + n * j] * v[j];
            }
            s *= 2.0;
            for j in k + 1..n {
                a[i + n * j] -= s * v[j].conj();
            }
        }
        a[k + 1 + n * k] = alpha;
        for i in k + 2..n {
            a[i + n * k] = C64::new(0.0, 0.0);
        }
    }
}

fn hessenberg_qr(
    a: &mut [C64],
    rot: &mut [(C64, C64)],
    out: &mut [C64],
    n: usize,
) -> Result<(), NoConvergence> {
    let eps = f64::EPSILON;
    let mut norm = 0.0_f64;
    for z in a.iter() {
        norm = norm.max(n1(*z));
    }
    let mut hi = n - 1;
    let mut its = 0usize;
    let mut total = 0usize;
    let idx = |i: usize, j: usize| i + n * j;
    loop {
        if hi == 0 {
            out[0] = a[idx(0, 0)];
            return Ok(());
        }
        // Find the active window [lo, hi].
        let mut lo = hi;
        while lo > 0 {
            let s = n1(a[idx(lo - 1, lo - 1)]) + n1(a[idx(lo, lo)]);
            let s = if s == 0.0 { norm } else { s };
            if n1(a[idx(lo, lo - 1)]) <= eps * s {
                a[idx(lo, lo - 1)] = C64::new(0.0, 0.0);
                break;
            }
            lo -= 1;
        }
        if lo == hi {
            out[hi] = a[idx(hi, hi)];
            hi -= 1;
            its = 0;
            continue;
        }
        its += 1;
        total += 1;
        if total > 60 * n.max(4) {
            return Err(NoConvergence);
        }
        // Shift: eigenvalue of the trailing 2x2 block nearer to a[hi, hi] (Wilkinson),
        // exceptional shifts after 10 and 20 iterations without deflation.
        let mu = if its % 11 == 10 {
            a[idx(hi, hi)] + C64::new(0.75 * n1(a[idx(hi, hi - 1)]), 0.0)
        } else {
            let p = a[idx(hi - 1, hi - 1)];
            let q = a[idx(hi - 1, hi)];
            let r = a[idx(hi, hi - 1)];
            let s = a[idx(hi, hi)];
            let half = (p - s) * 0.5;
            let disc = (half * half + q * r).sqrt();
            let l1 = s + half + disc;
            let l2 = s + half - disc;
            if (l1 - s).norm() < (l2 - s).norm() {
                l1
            } else {
                l2
            }
        };
        for i in lo..=hi {
            a[idx(i, i)] -= mu;
        }
        // QR by Givens on the window: G_k [x; y] = [r; 0].
        for k in lo..hi {
            let x = a[idx(k, k)];
            let y = a[idx(k + 1, k)];
            let r = (x.norm_sqr() + y.norm_sqr()).sqrt();
            let (cx, cy) = if r == 0.0 {
                (C64::new(1.0, 0.0), C64::new(0.0, 0.0))
            } else {
                (x / r, y / r)
            };
            rot[k] = (cx, cy);
            // Rows k, k+1: [conj(cx) conj(cy); -cy cx].
            for j in k..=hi {
                let u = a[idx(k, j)];
                let w = a[idx(k + 1, j)];
                a[idx(k, j)] = cx.conj() * u + cy.conj() * w;
                a[idx(k + 1, j)] = -cy * u + cx * w;
            }
        }
        // RQ: multiply by G_k^H on the right, columns k, k+1.
        for k in lo..hi {
            let (cx, cy) = rot[k];
            let top = (k + 1).min(hi);
            for i in lo..=top {
                let u = a[idx(i, k)];
                let w = a[idx(i, k + 1)];
                a[idx(i, k)] = u * cx + w * cy;
                a[idx(i, k + 1)] = -u * cy.conj() + w * cx.conj();
            }
        }
        for i in lo..=hi {
            a[idx(i, i)] += mu;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// Eigenvalues of a matrix with known spectrum: A = S D S^-1 with a random-ish,
    /// well-conditioned S. Tolerance 1e-9 relative to the spectral radius (condition of
    /// S ~ 10, 12-20 sized matrices: round-off ~ 1e-13 times that).
    #[test]
    fn recovers_known_spectrum() {
        for n in [1usize, 2, 3, 7, 12, 30] {
            let d: Vec<C64> = (0..n)
                .map(|i| C64::new(-0.1 * i as f64, 1.0 + 3.0 * i as f64))
                .collect();
            let s = DMatrix::from_fn(n, n, |i, j| {
                let t = ((i * 7 + j * 13) % 17) as f64 / 17.0 - 0.5;
                C64::new(if i == j { 2.0 } else { 0.0 } + t * 0.6, 0.3 * t)
            });
            let sinv = s.clone().try_inverse().unwrap();
            let a = &s * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.clone())) * sinv;
            let mut ws = EigWorkspace::new(n);
            ws.matrix_mut().copy_from_slice(a.as_slice());
            let vals = ws.solve().unwrap().to_vec();
            let scale = d.iter().map(|z| z.norm()).fold(0.0, f64::max);
            for want in &d {
                let best = vals
                    .iter()
                    .map(|z| (z - want).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(best < 1e-9 * scale, "n={n}: {want} missing ({best:e})");
            }
        }
    }

    /// Real companion matrix of a polynomial with known roots (conjugate pairs of damped
    /// oscillators and real roots, as in the flutter matrices), tolerance 1e-8 relative
    /// to the largest root (companion matrices are ill-conditioned; the balancing step
    /// keeps the error near 1e-11 here).
    #[test]
    fn companion_matrix_roots() {
        let roots = [
            C64::new(-0.1, 2.0),
            C64::new(-0.1, -2.0),
            C64::new(0.05, 5.0),
            C64::new(0.05, -5.0),
            C64::new(-3.0, 0.0),
            C64::new(-0.5, 0.0),
            C64::new(-1.0, 9.0),
            C64::new(-1.0, -9.0),
        ];
        // Coefficients of prod (x - r) (real up to round-off).
        let mut c = vec![C64::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![C64::new(0.0, 0.0); c.len() + 1];
            for (i, ci) in c.iter().enumerate() {
                next[i] += *ci;
                next[i + 1] -= *ci * r;
            }
            c = next;
        }
        let n = roots.len();
        let mut ws = EigWorkspace::new(n);
        let a = ws.matrix_mut();
        for i in 0..n {
            // First row: -c1 .. -cn; subdiagonal ones.
            a[n * i] = C64::new(-c[i + 1].re, 0.0);
            if i + 1 < n {
                a[(i + 1) + n * i] = C64::new(1.0, 0.0);
            }
        }
        let vals = ws.solve().unwrap().to_vec();
        for want in &roots {
            let best = vals
                .iter()
                .map(|z| (z - want).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(best < 1e-8 * 9.1, "{want} missing ({best:e})");
        }
    }

    #[test]
    fn nan_is_rejected() {
        let mut ws = EigWorkspace::new(3);
        ws.matrix_mut()[4] = C64::new(f64::NAN, 0.0);
        assert_eq!(ws.solve().unwrap_err(), NoConvergence);
    }
}

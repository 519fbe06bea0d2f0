//! The flight software's control allocation: motor commands from a thrust and body
//! torques, the least-norm inverse of the mixer (PX4's pseudo-inverse allocation), with the
//! elimination of its 4 x 4 system kept with the vehicle (it changes only with the mixer's
//! efficiencies).

use crate::{Motors64, Vehicle, MAX_ROTORS};

impl Vehicle {
    /// Motor commands (in [0, 1]) producing `thrust` (N) and body torques `tau` (N m) as
    /// closely as the limits allow: the least-norm inverse of the mixer in `u^2`,
    /// `M^T (M M^T)^-1` (for the symmetric built-in layouts, the transpose scaled by the
    /// squared row norms), clipped to [0, 1] as PX4's pseudo-inverse allocation does. The
    /// mixer's columns are scaled by the motors' efficiencies (1 unless set).
    pub fn allocate(&self, thrust: f64, tau: &[f64; 3]) -> Motors64 {
        let s = [
            thrust / self.cl,
            tau[0] / self.cl,
            tau[1] / self.cl,
            tau[2] / self.cd,
        ];
        let mut u = [0.0; MAX_ROTORS];
        let Some(y) = self.elim.map(|e| e.solve(s)) else {
            return u;
        };
        for ((ui, m), e) in u
            .iter_mut()
            .zip(self.mix.iter())
            .zip(self.eff.iter())
            .take(self.n)
        {
            // (u^2 = x of M diag(e) x = s, least norm: x_i = e_i m_i . y.)
            let sq = e * (m[0] * y[0] + m[1] * y[1] + m[2] * y[2] + m[3] * y[3]);
            *ui = if sq.is_finite() {
                sq.clamp(0.0, 1.0).sqrt()
            } else {
                0.0
            };
        }
        u
    }

    /// The Gauss-Jordan elimination (partial pivoting) of `M diag(eff)^2 M^T`, recorded so
    /// that a right-hand side goes through the same operations alone; None when singular.
    pub(crate) fn elimination(&self) -> Option<Elimination> {
        // M diag(eff) (M diag(eff))^T.
        let mut a = [[0.0f64; 4]; 4];
        for (r, row) in a.iter_mut().enumerate() {
            for c in 0..4 {
                row[c] = self.mix[..self.n]
                    .iter()
                    .zip(self.eff.iter())
                    .map(|(m, e)| e * e * m[r] * m[c])
                    .sum();
            }
        }
        let mut el = Elimination {
            pivot_row: [0; 4],
            pivot: [0.0; 4],
            factor: [[0.0; 4]; 4],
        };
        for k in 0..4 {
            let p = (k..4).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
            a.swap(k, p);
            let d = a[k][k];
            if d.abs() <= 1e-300 || d.is_nan() {
                return None;
            }
            for x in a[k].iter_mut() {
                *x /= d;
            }
            let pk = a[k];
            for (i, row) in a.iter_mut().enumerate() {
                if i != k {
                    let f = row[k];
                    el.factor[k][i] = f;
                    for (x, q) in row.iter_mut().zip(pk.iter()) {
                        *x -= f * q;
                    }
                }
            }
            el.pivot_row[k] = p;
            el.pivot[k] = d;
        }
        Some(el)
    }
}

/// A Gauss-Jordan elimination of a 4 x 4 matrix `A`, as its operations: at step `k`, swap
/// rows `k` and `pivot_row[k]`, divide row `k` by `pivot[k]`, subtract `factor[k][i]` times
/// row `k` from each other row `i`. Applied to `s` alone it gives `A^-1 s` with the very
/// operations (and so the very bits) of eliminating `[A | s]` together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Elimination {
    pivot_row: [usize; 4],
    pivot: [f64; 4],
    factor: [[f64; 4]; 4],
}

impl Elimination {
    /// `A^-1 s`.
    fn solve(&self, mut s: [f64; 4]) -> [f64; 4] {
        for k in 0..4 {
            s.swap(k, self.pivot_row[k]);
            s[k] /= self.pivot[k];
            let sk = s[k];
            for (i, si) in s.iter_mut().enumerate() {
                if i != k {
                    *si -= self.factor[k][i] * sk;
                }
            }
        }
        s
    }
}

//! The turbulence filters of the simulator's wind (`imuguard.sim.wind`: gusts and Dryden), a
//! block of ticks at a time: one axis's discrete linear filter of one or two states, driven
//! by unit normals drawn in Python, `x' = A x + B n`, output `y = C x'` (m/s once Python
//! scales it by sigma).
//!
//! The operations are fixed (numpy's products, which the per-tick Python form used, depend
//! on the OpenBLAS kernel the CPU selects and on the number of rows): each row of `A x` as
//! `fma(x0, a_i0, x1 a_i1)`, the noise's term added after, and `C x'` as `x0 c0 + x1 c1`
//! without a fused step. For one vehicle that is what numpy's `x @ A.T` and `x @ C` give on
//! OpenBLAS's FMA kernels (measured to the bit), so the RotorPy engine's flights did not
//! change.

/// Largest filter order (states per axis): the Dryden lateral and vertical filters.
pub const MAX_STATES: usize = 2;

/// One axis's filter: `states` (1 or 2) of the `MAX_STATES` slots used, `a` row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter {
    pub states: usize,
    pub a: [[f64; MAX_STATES]; MAX_STATES],
    pub b: [f64; MAX_STATES],
    pub c: [f64; MAX_STATES],
}

impl Filter {
    /// One tick of one vehicle's state `x` with the unit normal `n`: the new state, and the
    /// output.
    #[inline]
    pub fn step(&self, x: &mut [f64; MAX_STATES], n: f64) -> f64 {
        let (a, b, c) = (&self.a, &self.b, &self.c);
        if self.states == 1 {
            x[0] = x[0] * a[0][0] + n * b[0];
            return x[0] * c[0];
        }
        let m0 = x[0].mul_add(a[0][0], x[1] * a[0][1]);
        let m1 = x[0].mul_add(a[1][0], x[1] * a[1][1]);
        x[0] = m0 + n * b[0];
        x[1] = m1 + n * b[1];
        x[0] * c[0] + x[1] * c[1]
    }

    /// `k` ticks of `n` vehicles: `x` their states (n x `states`, row-major, updated in
    /// place), `noise` the unit normals (k x n, tick-major), `y` the outputs (k x n).
    /// (Lengths are the caller's to check; extra entries are left alone. A filter of no
    /// states or more than [`MAX_STATES`] runs nothing.)
    pub fn run_block(&self, x: &mut [f64], noise: &[f64], y: &mut [f64]) {
        let s = self.states;
        if !(1..=MAX_STATES).contains(&s) {
            return;
        }
        let n = x.len() / s;
        if n == 0 {
            return;
        }
        for (nt, yt) in noise.chunks_exact(n).zip(y.chunks_exact_mut(n)) {
            for ((xv, &nv), yv) in x.chunks_exact_mut(s).zip(nt).zip(yt.iter_mut()) {
                let mut st = [0.0; MAX_STATES];
                st[..s].copy_from_slice(xv);
                *yv = self.step(&mut st, nv);
                xv.copy_from_slice(&st[..s]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_is_its_ticks_one_at_a_time() {
        let f = Filter {
            states: 2,
            a: [[0.99, 0.0], [0.01, 0.99]],
            b: [1.0, 0.0],
            c: [1.7, -0.7],
        };
        let (n, k) = (3, 50);
        let noise: Vec<f64> = (0..n * k)
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let mut xb = vec![0.1, -0.2, 0.3, 0.0, 0.5, 0.25];
        let mut yb = vec![0.0; n * k];
        f.run_block(&mut xb, &noise, &mut yb);
        let mut xs = [[0.1, -0.2], [0.3, 0.0], [0.5, 0.25]];
        for t in 0..k {
            for v in 0..n {
                let y = f.step(&mut xs[v], noise[t * n + v]);
                assert_eq!(y.to_bits(), yb[t * n + v].to_bits(), "tick {t} vehicle {v}");
            }
        }
        assert_eq!(xb, xs.concat());
    }

    #[test]
    fn a_filter_of_no_or_too_many_states_runs_nothing() {
        for states in [0, MAX_STATES + 1] {
            let f = Filter {
                states,
                a: [[1.0; MAX_STATES]; MAX_STATES],
                b: [1.0; MAX_STATES],
                c: [1.0; MAX_STATES],
            };
            let (mut x, mut y) = (vec![0.5; 6], vec![0.0; 4]);
            f.run_block(&mut x, &[1.0; 4], &mut y);
            assert_eq!((x, y), (vec![0.5; 6], vec![0.0; 4]));
        }
    }

    #[test]
    fn the_first_order_filter_is_an_exponential_average() {
        let f = Filter {
            states: 1,
            a: [[0.5, 0.0], [0.0, 0.0]],
            b: [2.0, 0.0],
            c: [3.0, 0.0],
        };
        let mut x = [1.0, 0.0];
        assert_eq!(f.step(&mut x, 0.25), 3.0 * (0.5 + 0.5));
        assert_eq!(x, [1.0, 0.0]);
        assert_eq!(f.step(&mut x, -1.0), 3.0 * (0.5 - 2.0));
    }
}

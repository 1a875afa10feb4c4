//! A discrete state-space model `x⁺ = A x + B u`, `y = C x + D u` with inline storage for up to
//! `N` states (the runtime order may be lower): the plant of the simulator and the nominal model
//! of the 2-DOF error ([`crate::twodof`]).

use crate::RtError;

/// Single-input single-output discrete state space of order `n ≤ N`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace<const N: usize> {
    n: usize,
    a: [[f64; N]; N],
    b: [f64; N],
    c: [f64; N],
    d: f64,
    x: [f64; N],
    next: [f64; N],
}

impl<const N: usize> StateSpace<N> {
    /// A model from `a` (row-major, `n × n`), `b`, `c` (length `n`) and `d`; zero state.
    pub fn new(a: &[f64], b: &[f64], c: &[f64], d: f64) -> Result<Self, RtError> {
        let n = b.len();
        if n > N {
            return Err(RtError::CapacityExceeded {
                needed: n,
                capacity: N,
            });
        }
        if a.len() != n * n || c.len() != n {
            return Err(RtError::InvalidParameter(
                "state-space dimensions disagree (A must be n×n, B and C of length n)",
            ));
        }
        if a.iter().chain(b).chain(c).any(|v| !v.is_finite()) || !d.is_finite() {
            return Err(RtError::InvalidParameter(
                "state-space matrices must be finite",
            ));
        }
        let mut s = Self {
            n,
            a: [[0.0; N]; N],
            b: [0.0; N],
            c: [0.0; N],
            d,
            x: [0.0; N],
            next: [0.0; N],
        };
        for i in 0..n {
            s.a[i][..n].copy_from_slice(&a[i * n..(i + 1) * n]);
        }
        s.b[..n].copy_from_slice(b);
        s.c[..n].copy_from_slice(c);
        Ok(s)
    }

    /// The order `n`.
    pub const fn order(&self) -> usize {
        self.n
    }

    /// `C x` (the output before the feedthrough of this sample's input).
    #[inline]
    pub fn output(&self) -> f64 {
        let mut y = 0.0;
        if self.n == N {
            for j in 0..N {
                y += self.c[j] * self.x[j];
            }
            return y;
        }
        for (c, x) in self.c[..self.n].iter().zip(&self.x[..self.n]) {
            y += c * x;
        }
        y
    }

    /// The feedthrough `D`.
    pub const fn feedthrough(&self) -> f64 {
        self.d
    }

    /// `x ← A x + B u`: each `(A x)_i` summed over `j` in order, then `B_i u` added (the order
    /// of the former nalgebra loop, which the simulator reproduces to the last bits). When the
    /// order fills the capacity (`n = N`) the loops have constant bounds and unroll: size the
    /// block to the plant for speed.
    #[inline]
    pub fn advance(&mut self, u: f64) {
        self.compute_next(u);
        self.commit_next();
    }

    /// [`StateSpace::advance`] when the new state is finite (the same arithmetic): `false`, and
    /// the state unchanged, when a state would overflow or `u` is not finite.
    #[inline]
    pub fn try_advance(&mut self, u: f64) -> bool {
        self.compute_next(u);
        if !self.next[..self.n].iter().all(|v| v.is_finite()) {
            return false;
        }
        self.commit_next();
        true
    }

    /// The next state `A x + B u` into `next` (the state itself unchanged).
    #[inline(always)]
    fn compute_next(&mut self, u: f64) {
        if self.n == N {
            for i in 0..N {
                let mut acc = 0.0;
                for j in 0..N {
                    acc += self.a[i][j] * self.x[j];
                }
                self.next[i] = acc + self.b[i] * u;
            }
            return;
        }
        let n = self.n;
        for i in 0..n {
            let row = &self.a[i][..n];
            let mut acc = 0.0;
            for (a, x) in row.iter().zip(&self.x[..n]) {
                acc += a * x;
            }
            self.next[i] = acc + self.b[i] * u;
        }
    }

    #[inline(always)]
    fn commit_next(&mut self) {
        if self.n == N {
            self.x = self.next;
        } else {
            let n = self.n;
            self.x[..n].copy_from_slice(&self.next[..n]);
        }
    }

    /// One sample: returns `y = C x + D u`, then advances.
    #[inline]
    pub fn step(&mut self, u: f64) -> f64 {
        let y = self.output() + self.d * u;
        self.advance(u);
        y
    }

    /// Sets states below [`crate::STATE_FLUSH`] to zero (see [`crate::FLUSH_EVERY`]).
    pub fn flush_tiny(&mut self) {
        crate::flush_tiny(&mut self.x[..self.n]);
    }

    /// The state.
    pub fn state(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// The whole state array (the checked steps' undo).
    #[inline(always)]
    pub(crate) const fn saved_state(&self) -> [f64; N] {
        self.x
    }

    /// Puts back the state [`StateSpace::saved_state`] returned.
    #[inline(always)]
    pub(crate) fn restore_state(&mut self, x: [f64; N]) {
        self.x = x;
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.x = [0.0; N];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_double_integrator() {
        // x1⁺ = x1 + x2 + u/2, x2⁺ = x2 + u, y = x1: a unit step gives k²/2
        let mut s =
            StateSpace::<4>::new(&[1.0, 1.0, 0.0, 1.0], &[0.5, 1.0], &[1.0, 0.0], 0.0).unwrap();
        for k in 0..10 {
            let y = s.step(1.0);
            assert!((y - (k * k) as f64 / 2.0).abs() < 1e-12);
        }
        assert!(
            StateSpace::<1>::new(&[1.0, 1.0, 0.0, 1.0], &[0.5, 1.0], &[1.0, 0.0], 0.0).is_err()
        );
        assert!(StateSpace::<4>::new(&[1.0], &[0.5, 1.0], &[1.0, 0.0], 0.0).is_err());
    }

    #[test]
    fn try_advance_is_advance_until_the_state_would_overflow() {
        // both loops (n < N and n = N): bit for bit the same states, then a refusal that
        // leaves the state as it was
        fn check<const N: usize>() {
            let a = [1.5, 0.25, 0.0, 2.0];
            let mut s = StateSpace::<N>::new(&a, &[0.5, 1.0], &[1.0, -1.0], 0.0).unwrap();
            let mut t = s.clone();
            let mut k = 0;
            loop {
                let u = (k % 5) as f64 - 2.0;
                if !t.try_advance(u) {
                    break;
                }
                s.advance(u);
                assert_eq!(s.state(), t.state());
                k += 1;
            }
            assert!(k > 500, "{k}");
            let before = t.state().to_vec();
            assert!(before.iter().all(|v| v.is_finite()));
            assert!(!t.try_advance(0.0));
            assert!(!t.try_advance(f64::NAN));
            assert_eq!(t.state(), &before[..]);
        }
        check::<2>();
        check::<4>();
    }
}

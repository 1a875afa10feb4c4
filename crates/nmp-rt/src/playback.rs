//! Feedforward playback: from a precomputed table, or by frames from the desired frame states
//! through the lifted inverse (the multirate feedforward of (2.30)-(2.31)) on the fly.

use crate::RtError;

/// Plays a table `u[k - k0]`: zero before `k0`, the held `final_value` after the table.
#[derive(Debug, Clone, PartialEq)]
pub struct TablePlayback<'a> {
    table: &'a [f64],
    k0: i64,
    final_value: f64,
    k: i64,
}

impl<'a> TablePlayback<'a> {
    /// Playback of `table`, whose first entry is sample `k0`, starting at sample `start`.
    pub const fn new(table: &'a [f64], k0: i64, final_value: f64, start: i64) -> Self {
        Self {
            table,
            k0,
            final_value,
            k: start,
        }
    }

    /// The value at sample `k` (no state change).
    #[inline]
    pub fn at(&self, k: i64) -> f64 {
        if k < self.k0 {
            return 0.0;
        }
        let i = (k - self.k0) as usize;
        if i < self.table.len() {
            self.table[i]
        } else {
            self.final_value
        }
    }

    /// The value of the current sample; moves to the next.
    #[inline]
    pub fn step(&mut self) -> f64 {
        let v = self.at(self.k);
        self.k += 1;
        v
    }

    /// The next sample to be played.
    pub const fn position(&self) -> i64 {
        self.k
    }

    /// Moves the playback to sample `k` (the checked steps' undo).
    #[inline(always)]
    pub(crate) fn set_position(&mut self, k: i64) {
        self.k = k;
    }
}

/// Multirate feedforward by frames: at the start of frame `j` the `F`-sample input
/// `u_j = G_next x_{j+1} + G_prev x_j` is computed from the desired frame states (`n` per
/// frame, `x_0, x_1, …`) through the lifted inverse, `G_next = B_l⁻¹`, `G_prev = -B_l⁻¹ A^F`
/// (row-major `f × n`); the samples are played one per step. After the last frame the input is
/// `final_value`. `F` is the capacity: frames of `f ≤ F` samples ([`FramePlayback::with_frame`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FramePlayback<'a, const F: usize> {
    states: &'a [f64],
    g_next: &'a [f64],
    g_prev: &'a [f64],
    n: usize,
    frame_len: usize,
    frames: usize,
    final_value: f64,
    buf: [f64; F],
    frame: usize,
    idx: usize,
}

impl<'a, const F: usize> FramePlayback<'a, F> {
    /// The playback of `states` (`(frames + 1) × n`) with the gains `g_next`, `g_prev`
    /// (`F × n` each).
    pub fn new(
        states: &'a [f64],
        n: usize,
        g_next: &'a [f64],
        g_prev: &'a [f64],
        final_value: f64,
    ) -> Result<Self, RtError> {
        Self::with_frame(states, n, F, g_next, g_prev, final_value)
    }

    /// The playback of frames of `frame ≤ F` samples: `g_next`, `g_prev` are `frame × n`.
    pub fn with_frame(
        states: &'a [f64],
        n: usize,
        frame: usize,
        g_next: &'a [f64],
        g_prev: &'a [f64],
        final_value: f64,
    ) -> Result<Self, RtError> {
        if frame == 0 || frame > F {
            return Err(RtError::CapacityExceeded {
                needed: frame,
                capacity: F,
            });
        }
        if n == 0 || !states.len().is_multiple_of(n) || states.len() < 2 * n {
            return Err(RtError::InvalidParameter(
                "frame states must hold at least two frames of n values",
            ));
        }
        if g_next.len() != frame * n || g_prev.len() != frame * n {
            return Err(RtError::InvalidParameter(
                "lifted gains must be frame × n, row-major",
            ));
        }
        Ok(Self {
            states,
            g_next,
            g_prev,
            n,
            frame_len: frame,
            frames: states.len() / n - 1,
            final_value,
            buf: [0.0; F],
            frame: 0,
            idx: frame,
        })
    }

    fn load(&mut self) {
        let n = self.n;
        let x0 = &self.states[self.frame * n..(self.frame + 1) * n];
        let x1 = &self.states[(self.frame + 1) * n..(self.frame + 2) * n];
        for (i, slot) in self.buf[..self.frame_len].iter_mut().enumerate() {
            let gn = &self.g_next[i * n..(i + 1) * n];
            let gp = &self.g_prev[i * n..(i + 1) * n];
            let mut acc = 0.0;
            for j in 0..n {
                acc += gn[j] * x1[j] + gp[j] * x0[j];
            }
            *slot = acc;
        }
    }

    /// The input of the current sample; moves to the next.
    #[inline]
    pub fn step(&mut self) -> f64 {
        if self.idx == self.frame_len {
            if self.frame >= self.frames {
                return self.final_value;
            }
            self.load();
            self.frame += 1;
            self.idx = 0;
        }
        let v = self.buf[self.idx];
        self.idx += 1;
        v
    }

    /// [`FramePlayback::step`] when the input is finite (the same arithmetic): `None`, and the
    /// playback does not move on, when a frame's input would not be finite (the product of
    /// the gains and the states overflowed) or the final value is not.
    #[inline]
    pub fn try_step(&mut self) -> Option<f64> {
        if self.idx == self.frame_len {
            if self.frame >= self.frames {
                return self.final_value.is_finite().then_some(self.final_value);
            }
            self.load();
            // on a refusal `idx` stays at the end of the frame: the buffer is reloaded first
            // at the next call, so what `load` wrote is never played
            if !self.buf[..self.frame_len].iter().all(|v| v.is_finite()) {
                return None;
            }
            self.frame += 1;
            self.idx = 0;
        }
        let v = self.buf[self.idx];
        self.idx += 1;
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_reproduce_the_input_that_made_the_states() {
        // x⁺ = A x + B u with A = [[1, 1], [0, 1]], B = [0.5, 1]: two-sample frames
        // x_{k+2} = A² x_k + [A B, B] [u_k, u_{k+1}]; the lifted B_l = [[1.5, 0.5], [1, 1]]
        let a2 = [[1.0, 2.0], [0.0, 1.0]];
        let bl_inv = [[1.0, -0.5], [-1.0, 1.5]]; // inverse of [[1.5, 0.5], [1, 1]]
        let mut g_next = [0.0; 4];
        let mut g_prev = [0.0; 4];
        for i in 0..2 {
            for j in 0..2 {
                g_next[i * 2 + j] = bl_inv[i][j];
                g_prev[i * 2 + j] = -(bl_inv[i][0] * a2[0][j] + bl_inv[i][1] * a2[1][j]);
            }
        }
        let u = [0.3, -1.2, 2.0, 0.7, -0.4, 0.1];
        let mut x = [0.0f64, 0.0];
        let mut states = [0.0; 8];
        for k in 0..6 {
            if k % 2 == 0 {
                states[k] = x[0];
                states[k + 1] = x[1];
            }
            x = [x[0] + x[1] + 0.5 * u[k], x[1] + u[k]];
        }
        states[6] = x[0];
        states[7] = x[1];
        let mut p = FramePlayback::<2>::new(&states, 2, &g_next, &g_prev, 9.0).unwrap();
        for uk in u {
            assert!((p.step() - uk).abs() < 1e-12);
        }
        assert_eq!(p.step(), 9.0);
        let mut q = FramePlayback::<2>::new(&states, 2, &g_next, &g_prev, 9.0).unwrap();
        let mut p = FramePlayback::<2>::new(&states, 2, &g_next, &g_prev, 9.0).unwrap();
        for _ in 0..8 {
            assert_eq!(q.try_step().map(f64::to_bits), Some(p.step().to_bits()));
        }
        let mut t = TablePlayback::new(&u, 3, -1.0, 2);
        assert_eq!(t.step(), 0.0);
        assert_eq!(t.step(), 0.3);
        assert_eq!(t.at(100), -1.0);
    }

    #[test]
    fn try_step_refuses_a_frame_that_overflows_and_does_not_move_on() {
        // frames of one sample, n = 1: u_j = x_{j+1} + x_j; the third frame overflows (the
        // second is MAX + 2, which rounds to MAX)
        let states = [1.0, 2.0, f64::MAX, f64::MAX, 0.0];
        let g = [1.0];
        let mut p = FramePlayback::<4>::with_frame(&states, 1, 1, &g, &g, 9.0).unwrap();
        assert_eq!(p.try_step(), Some(3.0));
        assert_eq!(p.try_step(), Some(f64::MAX));
        let before = (p.frame, p.idx);
        for _ in 0..3 {
            assert_eq!(p.try_step(), None);
            assert_eq!((p.frame, p.idx), before);
        }
    }
}

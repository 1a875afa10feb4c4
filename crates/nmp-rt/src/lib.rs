//! # nmp-rt — allocation-free runtime blocks for controllers
//!
//! `#![no_std]` blocks that run on a controller and inside the `nmp` simulator alike, so that
//! what is simulated is what runs: the second-order section (biquad, transposed direct form
//! II) with PID, notch and lead constructors ([`pid`]), feedforward playback from a table or by
//! frames through the lifted inverse ([`playback`]), a discrete state-space model ([`ss`]), the
//! 2-DOF controller step ([`twodof`]), delay lines with fractional (Lagrange) read-out ([`delay`]), the damped wave model and
//! the wave cancellation filter of Chapter 8 ([`wave`]) and the modified Smith predictor of
//! Chapter 7 ([`smith`]). Every block keeps its state inline (const-generic capacities): a step
//! allocates nothing.

#![no_std]
#![forbid(unsafe_code)]

pub mod delay;
pub mod pid;
pub mod playback;
pub mod smith;
pub mod ss;
pub mod twodof;
pub mod wave;

pub use delay::{DelayLine, FractionalDelay};
pub use playback::{FramePlayback, TablePlayback};
pub use smith::SmithPredictor;
pub use ss::StateSpace;
pub use twodof::{Nominal, TwoDof};
pub use wave::{Chamber, WaveCancellation, WaveChamber};

/// Why a block could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RtError {
    /// A parameter out of range (the message says which).
    InvalidParameter(&'static str),
    /// A delay needs a longer line than the block's capacity.
    CapacityExceeded {
        /// Samples the delay needs.
        needed: usize,
        /// Samples the line holds.
        capacity: usize,
    },
}

impl core::fmt::Display for RtError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RtError::InvalidParameter(m) => f.write_str(m),
            RtError::CapacityExceeded { needed, capacity } => write!(
                f,
                "a delay needs {needed} samples of line but the block holds {capacity}"
            ),
        }
    }
}

/// States below this magnitude are set to zero by the blocks' `flush_tiny`
/// ([`StateSpace::flush_tiny`], [`Biquad::flush_tiny`], [`TwoDof::flush_tiny`]).
pub const STATE_FLUSH: f64 = 1e-200;

/// How often (in samples) a loop should call the blocks' `flush_tiny` so that no state decays
/// from [`STATE_FLUSH`] into the subnormal range in between: at most 6.75 decades a sample
/// (a pole 15 times faster than the sampling rate decays by 6.5 decades a sample).
pub const FLUSH_EVERY: usize = 16;

/// Sets the states below [`STATE_FLUSH`] to zero. A state that has decayed that far (150
/// orders of magnitude below any physical quantity) would otherwise go on into the subnormal
/// range, where arithmetic is 10-100 times slower on most FPUs (the simulation of 100 000
/// samples after a move on `stage-case8` ran 5.7 times slower once the controller's states had
/// decayed there). Kept out of the per-sample steps, which stay branch-free: call the blocks'
/// `flush_tiny` every [`FLUSH_EVERY`] samples.
#[inline]
pub fn flush_tiny(states: &mut [f64]) {
    for v in states {
        if v.abs() < STATE_FLUSH {
            *v = 0.0;
        }
    }
}

/// A second-order IIR section `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)` in transposed
/// direct form II: two states, five multiplies, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    s: [f64; 2],
}

impl Biquad {
    /// A section from `[b0, b1, b2, a1, a2]`.
    pub const fn from_array(c: [f64; 5]) -> Self {
        Biquad::new(c[0], c[1], c[2], c[3], c[4])
    }

    /// A section from normalized coefficients (`a0 = 1`).
    pub const fn new(b0: f64, b1: f64, b2: f64, a1: f64, a2: f64) -> Self {
        Biquad {
            b: [b0, b1, b2],
            a: [a1, a2],
            s: [0.0, 0.0],
        }
    }

    /// The coefficients `[b0, b1, b2, a1, a2]`.
    pub const fn coefficients(&self) -> [f64; 5] {
        [self.b[0], self.b[1], self.b[2], self.a[0], self.a[1]]
    }

    /// One sample in, one sample out.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s[0];
        self.s[0] = self.b[1] * x - self.a[0] * y + self.s[1];
        self.s[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// [`Biquad::step`] without the state change: the output and the states it would leave
    /// (the same operations).
    #[inline(always)]
    pub(crate) fn peek(&self, x: f64) -> (f64, [f64; 2]) {
        let y = self.b[0] * x + self.s[0];
        let s0 = self.b[1] * x - self.a[0] * y + self.s[1];
        let s1 = self.b[2] * x - self.a[1] * y;
        (y, [s0, s1])
    }

    /// Sets states below [`STATE_FLUSH`] to zero (see [`FLUSH_EVERY`]).
    pub fn flush_tiny(&mut self) {
        flush_tiny(&mut self.s);
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.s = [0.0, 0.0];
    }

    /// The two states (for the checked steps' undo).
    #[inline(always)]
    pub(crate) const fn state(&self) -> [f64; 2] {
        self.s
    }

    /// Puts back the states [`Biquad::state`] returned.
    #[inline(always)]
    pub(crate) fn set_state(&mut self, s: [f64; 2]) {
        self.s = s;
    }

    /// Whether both states are finite (no short circuit: one branch for many checks).
    #[inline(always)]
    pub(crate) fn finite_state(&self) -> bool {
        self.s[0].is_finite() & self.s[1].is_finite()
    }

    /// Whether the five coefficients are finite.
    pub fn is_finite(&self) -> bool {
        self.coefficients().iter().all(|v| v.is_finite())
    }

    /// Sets the state to rest under the constant input `x` with the output `y` (`y = H(1) x`;
    /// `x` for a section of unit DC gain), so that a run that starts on a nonzero value has no
    /// start-up transient.
    pub fn set_rest(&mut self, x: f64, y: f64) {
        self.s = [y - self.b[0] * x, self.b[2] * x - self.a[1] * y];
    }
}

/// The states of a cascade (for the checked steps' undo).
#[inline(always)]
pub(crate) fn cascade_state<const S: usize>(sections: &[Biquad; S]) -> [[f64; 2]; S] {
    core::array::from_fn(|i| sections[i].state())
}

/// Puts back the states [`cascade_state`] returned.
#[inline(always)]
pub(crate) fn set_cascade_state<const S: usize>(sections: &mut [Biquad; S], s: [[f64; 2]; S]) {
    for (b, s) in sections.iter_mut().zip(s) {
        b.set_state(s);
    }
}

/// Whether every state of a cascade is finite.
#[inline(always)]
pub(crate) fn cascade_finite(sections: &[Biquad]) -> bool {
    sections.iter().fold(true, |ok, b| ok & b.finite_state())
}

/// Steps a cascade of sections: the output of each feeds the next.
#[inline]
pub fn cascade_step(sections: &mut [Biquad], x: f64) -> f64 {
    sections.iter_mut().fold(x, |v, s| s.step(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn biquad_impulse_response_of_a_one_pole_filter() {
        // y[k] = x[k] + 0.5 y[k-1]
        let mut f = Biquad::new(1.0, 0.0, 0.0, -0.5, 0.0);
        let mut expect = 1.0;
        for k in 0..10 {
            let y = f.step(if k == 0 { 1.0 } else { 0.0 });
            assert!((y - expect).abs() < 1e-15);
            expect *= 0.5;
        }
    }
}

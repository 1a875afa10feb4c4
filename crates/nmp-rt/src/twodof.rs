//! The 2-DOF loop of Figs. 2.1 and 2.4 as one controller step: the feedforward played from a
//! table, the feedback acting on the error against the nominal output `e = y_nominal - y`
//! (the correct 2-DOF error; Fig. 2.23's `r - y` is the same block with the reference as the
//! "nominal" table), through a cascade of sections (PID, filters).

use crate::playback::TablePlayback;
use crate::ss::StateSpace;
use crate::{Biquad, cascade_step};

/// Where the nominal output comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Nominal<'a, const N: usize> {
    /// A precomputed table (the design's nominal output).
    Table(TablePlayback<'a>),
    /// The nominal model driven by the feedforward on the fly.
    Model(StateSpace<N>),
}

/// One controller: feedforward playback, nominal output, feedback sections.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoDof<'a, const S: usize, const N: usize> {
    ff: TablePlayback<'a>,
    nominal: Nominal<'a, N>,
    fb: [Biquad; S],
    last_ff: f64,
    last_fb: f64,
    last_nominal: f64,
}

impl<'a, const S: usize, const N: usize> TwoDof<'a, S, N> {
    /// Sets the feedback's (and a nominal model's) states below [`crate::STATE_FLUSH`] to
    /// zero (see [`crate::FLUSH_EVERY`]).
    pub fn flush_tiny(&mut self) {
        for b in &mut self.fb {
            b.flush_tiny();
        }
        if let Nominal::Model(m) = &mut self.nominal {
            m.flush_tiny();
        }
    }

    /// The controller from its parts.
    pub const fn new(ff: TablePlayback<'a>, nominal: Nominal<'a, N>, fb: [Biquad; S]) -> Self {
        Self {
            ff,
            nominal,
            fb,
            last_ff: 0.0,
            last_fb: 0.0,
            last_nominal: 0.0,
        }
    }

    /// One control step: the measured output in, the plant input out.
    #[inline]
    pub fn step(&mut self, y: f64) -> f64 {
        let uff = self.ff.step();
        let yn = match &mut self.nominal {
            Nominal::Table(t) => t.step(),
            Nominal::Model(m) => m.step(uff),
        };
        let ufb = cascade_step(&mut self.fb, yn - y);
        self.last_ff = uff;
        self.last_fb = ufb;
        self.last_nominal = yn;
        uff + ufb
    }

    /// The feedforward and feedback parts of the last step.
    pub const fn last_parts(&self) -> (f64, f64) {
        (self.last_ff, self.last_fb)
    }

    /// The nominal output of the last step (the error it fed back was `y_nominal - y`).
    pub const fn last_nominal(&self) -> f64 {
        self.last_nominal
    }

    /// The number of feedback sections `S` (identity sections included).
    pub const fn sections(&self) -> usize {
        S
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_nominal_plant_the_feedback_stays_silent() {
        // plant = nominal model = y⁺ = 0.5 y + u; table feedforward
        let u = [1.0, 0.5, -0.25, 2.0, 0.0];
        let plant = || StateSpace::<2>::new(&[0.5], &[1.0], &[1.0], 0.0).unwrap();
        let pid = crate::pid::pid(3.0, 10.0, 0.1, 1e-3, 1e-2).unwrap();
        let mut c = TwoDof::<1, 2>::new(
            TablePlayback::new(&u, 0, 0.0, 0),
            Nominal::Model(plant()),
            [pid],
        );
        let mut p = plant();
        for _ in 0..10 {
            let y = p.output();
            let v = c.step(y);
            assert_eq!(c.last_parts().1, 0.0);
            p.advance(v);
        }
    }
}

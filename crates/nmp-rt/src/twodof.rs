//! The 2-DOF loop of Figs. 2.1 and 2.4 as one controller step: the feedforward played from a
//! table, the feedback acting on the error against the nominal output `e = y_nominal - y`
//! (the correct 2-DOF error; Fig. 2.23's `r - y` is the same block with the reference as the
//! "nominal" table), through a cascade of sections (PID, filters).

use crate::playback::TablePlayback;
use crate::ss::StateSpace;
use crate::{Biquad, cascade_state, cascade_step, set_cascade_state};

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

    /// [`TwoDof::step`] when its result is finite (the same operations in the same order):
    /// `None`, and the controller as it was (playback positions, nominal model and feedback
    /// states, last parts), when the plant input or the error `y_nominal - y` would not be
    /// finite (a NaN or infinite `y`, an error or a feedback state that overflowed). The
    /// feedback states themselves are not checked (that made the C ABI's step a sixth
    /// slower): one that overflows shows in the plant input of the next step, refused then.
    #[inline]
    pub fn try_step(&mut self, y: f64) -> Option<f64> {
        let t = match &mut self.nominal {
            Nominal::Table(t) => t,
            Nominal::Model(_) => return self.try_step_model(y),
        };
        // `step` with a table, computed first and committed when finite
        let (kf, kn) = (self.ff.position(), t.position());
        let uff = self.ff.at(kf);
        let yn = t.at(kn);
        let e = yn - y;
        let mut states = [[0.0; 2]; S];
        let mut ufb = e;
        for (b, s) in self.fb.iter().zip(&mut states) {
            let (out, next) = b.peek(ufb);
            ufb = out;
            *s = next;
        }
        let u = uff + ufb;
        if !(u.is_finite() & e.is_finite()) {
            return None;
        }
        set_cascade_state(&mut self.fb, states);
        self.ff.set_position(kf + 1);
        t.set_position(kn + 1);
        self.last_ff = uff;
        self.last_fb = ufb;
        self.last_nominal = yn;
        Some(u)
    }

    /// [`TwoDof::try_step`] with a nominal model: the step, undone when refused.
    #[cold]
    fn try_step_model(&mut self, y: f64) -> Option<f64> {
        let Nominal::Model(m) = &self.nominal else {
            unreachable!("called with a nominal model")
        };
        let x = m.saved_state();
        let fb = cascade_state(&self.fb);
        let last = (self.last_ff, self.last_fb, self.last_nominal);
        let u = self.step(y);
        if u.is_finite() & (self.last_nominal - y).is_finite() {
            return Some(u);
        }
        if let Nominal::Model(m) = &mut self.nominal {
            m.restore_state(x);
        }
        self.ff.set_position(self.ff.position() - 1);
        set_cascade_state(&mut self.fb, fb);
        (self.last_ff, self.last_fb, self.last_nominal) = last;
        None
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

    #[test]
    fn try_step_with_a_nominal_model_undoes_a_refused_step() {
        let u = [1.0, 0.5, -0.25, 2.0, 0.0];
        let plant = || StateSpace::<2>::new(&[0.5], &[1.0], &[1.0], 0.0).unwrap();
        let pid = crate::pid::pid(3.0, 10.0, 0.1, 1e-3, 1e-2).unwrap();
        let mut a = TwoDof::<1, 2>::new(
            TablePlayback::new(&u, 0, 0.0, 0),
            Nominal::Model(plant()),
            [pid],
        );
        let mut b = a.clone();
        for k in 0..8 {
            let y = 0.1 * k as f64;
            assert_eq!(b.try_step(f64::NAN), None);
            assert_eq!(b.try_step(f64::MAX), None);
            assert_eq!(b.last_parts(), a.last_parts());
            assert_eq!(b.try_step(y).map(f64::to_bits), Some(a.step(y).to_bits()));
        }
    }

    #[test]
    fn try_step_is_step_until_the_feedback_would_overflow() {
        let u = [1.0, 0.5, -0.25, 2.0, 0.0];
        let yn = [0.0, 0.1, 0.2, 0.3, 0.4];
        // an unstable section: the feedback doubles every sample
        let fb = [
            Biquad::new(1.0, 0.0, 0.0, -2.0, 0.0),
            crate::pid::lead(5.0, 4.0, 1e-2).unwrap(),
        ];
        let new = || {
            TwoDof::<2, 1>::new(
                TablePlayback::new(&u, 0, 0.0, -2),
                Nominal::Table(TablePlayback::new(&yn, 0, 0.4, -2)),
                fb,
            )
        };
        let (mut a, mut b) = (new(), new());
        let mut k = 0;
        loop {
            let y = 0.01 * k as f64;
            let before = b.clone();
            match b.try_step(y) {
                Some(v) => assert_eq!(v.to_bits(), a.step(y).to_bits()),
                None => {
                    assert_eq!(b, before);
                    break;
                }
            }
            assert_eq!(a, b);
            k += 1;
        }
        assert!(k > 500, "{k}");
        let before = b.clone();
        assert_eq!(b.try_step(f64::NAN), None);
        assert_eq!(b, before);
        // an error y_nominal - y that overflows is refused too
        let big = [f64::MAX];
        let mut c = TwoDof::<2, 1>::new(
            TablePlayback::new(&u, 0, 0.0, 0),
            Nominal::Table(TablePlayback::new(&big, 0, f64::MAX, 0)),
            [Biquad::new(0.0, 0.0, 0.0, 0.0, 0.0); 2],
        );
        assert_eq!(c.try_step(0.0), Some(1.0));
        let before = c.clone();
        assert_eq!(c.try_step(-f64::MAX), None);
        assert_eq!(c, before);
        assert_eq!(c.try_step(0.0), Some(0.5));
    }
}

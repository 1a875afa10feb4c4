//! The factors of one structure and their parameters, in the frequency normalized by `ω₀`.

use num_complex::Complex64;

/// The factors of one structure, in the frequency normalized by `ω₀`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Shape {
    pub(super) real_poles: usize,
    pub(super) pole_pairs: usize,
    pub(super) real_zeros: usize,
    pub(super) zero_pairs: usize,
    pub(super) integrators: usize,
    pub(super) free_delay: bool,
}

impl Shape {
    /// `G(jω)` at the normalized `s̃ = jω/ω₀` for the parameters `θ`: `[K, real poles a
    /// (p = -e^a), pole pairs (b, c) (ω = e^b, ζ = e^c), real zeros z, zero pairs (b, ζ),
    /// delay d (τ ω₀ = d²)]`.
    pub(super) fn eval(&self, th: &[f64], s: Complex64) -> Complex64 {
        self.factors(th).eval(s.im)
    }

    /// The factors of `θ`, each parameter's transform taken once (the fit evaluates them on
    /// every line).
    pub(super) fn factors(&self, th: &[f64]) -> Factors {
        let mut i = 1;
        let mut f = Factors {
            gain: th[0],
            real_poles: Vec::with_capacity(self.real_poles),
            pairs: Vec::with_capacity(self.pole_pairs + self.zero_pairs),
            real_zeros: Vec::with_capacity(self.real_zeros),
            zero_pairs: self.zero_pairs,
            integrators: self.integrators as i32,
            delay: 0.0,
        };
        for _ in 0..self.real_poles {
            f.real_poles.push(th[i].exp());
            i += 1;
        }
        for _ in 0..self.pole_pairs {
            let (w, z) = (th[i].exp(), th[i + 1].exp());
            f.pairs.push((w * w, 2.0 * z * w));
            i += 2;
        }
        for _ in 0..self.real_zeros {
            f.real_zeros.push(th[i]);
            i += 1;
        }
        for _ in 0..self.zero_pairs {
            let (w, z) = (th[i].exp(), th[i + 1]);
            f.pairs.push((w * w, 2.0 * z * w));
            i += 2;
        }
        if self.free_delay {
            f.delay = th[i] * th[i];
        }
        f
    }
}

/// A structure's factors for given parameters: `K Π(s - z) Π(s² + b s + a)_zeros / (s^q Π(s +
/// p) Π(s² + b s + a)_poles) e^{-s d}` in the normalized frequency.
pub(super) struct Factors {
    gain: f64,
    real_poles: Vec<f64>,
    /// `(a, b)` of the pole pairs, then of the zero pairs.
    pairs: Vec<(f64, f64)>,
    real_zeros: Vec<f64>,
    zero_pairs: usize,
    integrators: i32,
    delay: f64,
}

impl Factors {
    /// The response at `s = jx`: numerator and denominator multiplied out apart, one division.
    pub(super) fn eval(&self, x: f64) -> Complex64 {
        let s = Complex64::new(0.0, x);
        let mut num = Complex64::new(self.gain, 0.0);
        let mut den = Complex64::new(1.0, 0.0);
        for p in &self.real_poles {
            den *= Complex64::new(*p, x);
        }
        let poles = self.pairs.len() - self.zero_pairs;
        for (k, (a, b)) in self.pairs.iter().enumerate() {
            let f = Complex64::new(a - x * x, b * x);
            if k < poles {
                den *= f;
            } else {
                num *= f;
            }
        }
        for z in &self.real_zeros {
            num *= Complex64::new(-z, x);
        }
        if self.integrators > 0 {
            den *= s.powi(self.integrators);
        }
        let g = num / den;
        if self.delay != 0.0 {
            let (sin, cos) = (x * self.delay).sin_cos();
            g * Complex64::new(cos, -sin)
        } else {
            g
        }
    }
}

//! The zeros and gain of a ZOH-sampled model (2.7), found on its exact response.
//!
//! What they are measured on: the sampled state-space model `G(z) = c (zI - Φ)⁻¹ Γ + d` with
//! `(Φ, Γ)` the exponential of the augmented matrix (2.6), both computed and evaluated in
//! double-double ([`crate::linalg::dd`]). In double precision that response is not the model's:
//! on an all-pole plant of order 10 (relative degree 10) sampled at `|p|T` up to 1, `G` near
//! the Nyquist frequency is a cancellation of 1e-8 of its terms and the double-precision
//! realization misses the exact response by 4e-8, so zeros that reproduce it to 1e-12 are still
//! that far off. In double-double the same cancellation leaves about 24 digits.
//!
//! How they are found: by Aberth-Ehrlich's simultaneous iteration on the numerator `N(z) = G(z)
//! Π(z - e^{pT})`, whose Newton ratio is `N'/N = G'/G + Σ 1/(z - e^{pT})` (`G'` from a second
//! solve, `G' = -c (zI - Φ)⁻² Γ`), first on the double-precision model until it stops moving,
//! then a few steps on the double-double one. A simultaneous iteration, because the zeros of
//! fast sampling cluster at `z = 1`: the three real zeros -122, -167 and -195 rad/s of an order-8
//! plant sampled at 81 µs become one real zero 0.982671 and a complex pair 0.988764 ±
//! 0.002714j, which one-at-a-time Newton steps started on the real axis (and kept there) cannot
//! reach; there the real starts are moved off the axis first, and the iteration finds the pair.
//! The starts are given by the caller ([`super::c2d::c2d_zoh_zpk`]: the interpolated
//! numerator's roots, the images `e^{ζT}` of the continuous zeros, and the Euler-Frobenius
//! limits of the discretization zeros), and the set whose zeros reproduce the exact response
//! best is kept ([`response_miss`]), checked first on the double-precision model (where the
//! zeros reproduce it to its rounding they are right) and on the double-double one only where
//! they do not.

use super::{Continuous, Discrete, Ss, Zpk};
use crate::linalg::dd::{Cdd, CddLu, Dd, DdMat};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// The ZOH-sampled model `(Φ, Γ, c, d)` in double-double.
#[derive(Debug, Clone)]
pub(crate) struct ExactZoh {
    n: usize,
    phi: DdMat,
    gamma: Vec<Dd>,
    c: Vec<f64>,
    d: f64,
    /// The ends of `Φ`'s diagonal blocks (`Φᵢⱼ = 0` for `i < e ≤ j`), the last `n`.
    ends: Vec<usize>,
}

impl ExactZoh {
    /// Samples `ss` at `ts`: `e^{[A T, b T; 0, 0]}` in double-double (2.6).
    pub(crate) fn new(ss: &Ss<Continuous>, ts: f64) -> Self {
        let n = ss.order();
        let mut m = DdMat::zeros(n + 1, n + 1);
        for i in 0..n {
            for j in 0..n {
                m.set(i, j, Dd::new(ss.a()[(i, j)]).mul_f64(ts));
            }
            m.set(i, n, Dd::new(ss.b()[i]).mul_f64(ts));
        }
        let e = m.expm();
        let mut phi = DdMat::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                phi.set(i, j, e.at(i, j));
            }
        }
        let ends = (1..=n)
            .filter(|&e| e == n || (0..e).all(|i| (e..n).all(|j| phi.at(i, j).to_f64() == 0.0)))
            .collect();
        ExactZoh {
            n,
            ends,
            phi,
            gamma: (0..n).map(|i| e.at(i, n)).collect(),
            c: ss.c().iter().copied().collect(),
            d: ss.d(),
        }
    }

    /// The leading coefficient of the numerator over the monic denominator: `d`, or `c Γ`
    /// where `d = 0`.
    pub(crate) fn lead(&self) -> f64 {
        if self.d != 0.0 {
            return self.d;
        }
        self.gamma
            .iter()
            .zip(&self.c)
            .fold(Dd::ZERO, |acc, (g, c)| acc.add(g.mul_f64(*c)))
            .to_f64()
    }

    /// `(G(z), G'(z))`, computed in double-double and rounded; `None` where `zI - Φ` is
    /// singular.
    pub(crate) fn eval(&self, z: Complex64) -> Option<(Complex64, Complex64)> {
        let n = self.n;
        let zz = Cdd::from_c64(z);
        let mut m = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let v = Cdd::from_dd(self.phi.at(i, j).neg());
                m.push(if i == j { v.add(zz) } else { v });
            }
        }
        let lu = CddLu::blocked(n, m, &self.ends)?;
        let rhs: Vec<Cdd> = self.gamma.iter().map(|g| Cdd::from_dd(*g)).collect();
        let x = lu.solve(&rhs);
        let x2 = lu.solve(&x);
        let mut g = Cdd::from_dd(Dd::new(self.d));
        let mut dg = Cdd::ZERO;
        for i in 0..n {
            g = g.add(x[i].mul_dd(Dd::new(self.c[i])));
            dg = dg.sub(x2[i].mul_dd(Dd::new(self.c[i])));
        }
        Some((g.to_c64(), dg.to_c64()))
    }
}

/// How far `zpk`'s response is from the sampled model's `eval` (the double-double
/// [`ExactZoh::eval`], or [`eval_f64`]) on [`MISS_POINTS`] frequencies from
/// 1e-6 of the Nyquist frequency up to it: the largest relative difference, and the largest
/// ratio of that difference to what the model's own rounding allows there (`1e-12` plus
/// 16 ulps of each root over its distance to `z`, `Σ ε|r|/|z - r|`, the most a double
/// `e^{pT}` within `|p|T` of 1 can hold), at most 1 where the zeros are right.
pub(crate) fn response_miss(
    zpk: &Zpk<Discrete>,
    ts: f64,
    eval: impl Fn(Complex64) -> Option<(Complex64, Complex64)>,
) -> (f64, f64) {
    let nyq = std::f64::consts::PI / ts;
    let mut worst = (0.0f64, 0.0f64);
    for &w in &super::logspace(nyq * 1e-6, nyq * 0.999, MISS_POINTS) {
        let z = Complex64::from_polar(1.0, w * ts);
        let miss = match eval(z) {
            Some((want, _)) => {
                let m = (zpk.eval(z) - want).norm() / want.norm();
                if m.is_finite() { m } else { f64::INFINITY }
            }
            None => f64::INFINITY,
        };
        let floor: f64 = zpk
            .zeros()
            .iter()
            .chain(zpk.poles())
            .map(|r| r.norm() / (z - r).norm())
            .sum::<f64>()
            * f64::EPSILON;
        worst.0 = worst.0.max(miss);
        worst.1 = worst.1.max(miss / (1e-12 + 16.0 * floor));
    }
    worst
}

/// The frequencies [`response_miss`] compares on.
const MISS_POINTS: usize = 24;

/// `(G(z), G'(z))` of a double-precision sampled model (the first, cheap phase of the
/// iteration); `None` where `zI - Φ` is singular.
pub(crate) fn eval_f64(ss: &Ss<Discrete>, z: Complex64) -> Option<(Complex64, Complex64)> {
    let n = ss.order();
    let gamma =
        DVector::<Complex64>::from_iterator(n, ss.b().iter().map(|v| Complex64::new(*v, 0.0)));
    let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
        let v = Complex64::new(-ss.a()[(i, j)], 0.0);
        if i == j { v + z } else { v }
    });
    let lu = m.lu();
    let x = lu.solve(&gamma)?;
    let x2 = lu.solve(&x)?;
    let mut g = Complex64::new(ss.d(), 0.0);
    let mut dg = Complex64::new(0.0, 0.0);
    for i in 0..n {
        g += x[i] * ss.c()[i];
        dg -= x2[i] * ss.c()[i];
    }
    Some((g, dg))
}

/// The most sweeps of the double-precision phase.
const COARSE_SWEEPS: usize = 200;
/// The relative step below which the double-precision phase stops: there the double model's
/// rounding moves the zeros as much as the iteration does, and the double-double phase, which
/// converges cubically, needs one or two sweeps.
const COARSE_STEP: f64 = 1e-10;
/// The most sweeps of the double-double phase. It usually ends after two; where the
/// double-precision model misled the first phase (two iterates met at -0.0138 between the
/// discretization zeros -0.00104 and -0.0266 of an all-pole plant of order 10 at `|p|T` =
/// 0.014), it takes about ten.
const FINE_SWEEPS: usize = 60;
/// The relative step below which the double-double phase stops: a sweep whose steps were all
/// below it started within that of the zeros, and its (at least quadratic) steps left them
/// within its square over the zeros' spacing, below rounding for spacings down to 1e-3 (one
/// sweep saved on most plants: 0.4 ms of the 12th-order stage's 1.8 ms).
const FINE_STEP: f64 = 1e-9;

/// The zeros of `N(z) = G(z) Π(z - λ)` (`λ` the sampled poles) from `starts`, by
/// Aberth-Ehrlich sweeps: `zᵢ ← zᵢ - 1/(N'/N(zᵢ) - Σ_{j≠i} 1/(zᵢ - zⱼ))`, on `coarse` until
/// no zero moves by more than a few ulps, then on `fine`. Real starts are first moved off the
/// axis (up and down in turn, by a tenth of the distance to their nearest neighbour), so that
/// two of them can become a complex pair; the result is made conjugate-symmetric.
pub(crate) fn aberth(
    starts: &[Complex64],
    poles: &[Complex64],
    coarse: impl Fn(Complex64) -> Option<(Complex64, Complex64)>,
    fine: impl Fn(Complex64) -> Option<(Complex64, Complex64)>,
) -> Vec<Complex64> {
    let mut z = off_axis(starts);
    sweeps(&mut z, poles, &coarse, COARSE_SWEEPS, COARSE_STEP);
    sweeps(&mut z, poles, &fine, FINE_SWEEPS, FINE_STEP);
    crate::poly::symmetrize(z)
}

fn off_axis(starts: &[Complex64]) -> Vec<Complex64> {
    let mut z = starts.to_vec();
    let mut reals: Vec<usize> = (0..z.len()).filter(|&i| z[i].im == 0.0).collect();
    reals.sort_by(|&a, &b| z[a].re.total_cmp(&z[b].re));
    for (k, &i) in reals.iter().enumerate() {
        let nearest = z
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, w)| (w - z[i]).norm())
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let scale = if nearest.is_finite() {
            nearest
        } else {
            (z[i] - 1.0).norm().max(f64::EPSILON)
        };
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        z[i].im = sign * 0.1 * scale;
    }
    z
}

fn sweeps(
    z: &mut [Complex64],
    poles: &[Complex64],
    eval: &impl Fn(Complex64) -> Option<(Complex64, Complex64)>,
    most: usize,
    settled: f64,
) {
    for _ in 0..most {
        let mut moved = false;
        for i in 0..z.len() {
            let Some((g, dg)) = eval(z[i]) else {
                continue;
            };
            if g.norm() == 0.0 {
                continue;
            }
            let mut ratio = dg / g;
            for p in poles {
                ratio += (z[i] - p).inv();
            }
            let mut repel = Complex64::new(0.0, 0.0);
            for (j, w) in z.iter().enumerate() {
                if j != i {
                    repel += (z[i] - w).inv();
                }
            }
            let step = (ratio - repel).inv();
            if !step.is_finite() {
                continue;
            }
            z[i] -= step;
            if step.norm() > settled * z[i].norm() {
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
}

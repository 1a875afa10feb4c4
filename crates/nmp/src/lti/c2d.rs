//! Discretization: exact zero-order hold (2.5)-(2.6), Tustin, the classification of discrete
//! zeros into intrinsic and discretization zeros, and the Euler-Frobenius limit (Table 1.1).

use super::ss::numerator_by_interpolation;
use super::{Continuous, Discrete, Domain, LtiError, Ss, Tf, Zpk};
use crate::poly::Poly;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::Serialize;

/// `(Φ, Γ) = (e^{Aτ}, ∫₀^τ e^{Aσ} dσ b)` from one matrix exponential of the augmented matrix
/// `[[A, b], [0, 0]] τ` (2.6).
pub fn zoh_matrices(a: &DMatrix<f64>, b: &DVector<f64>, tau: f64) -> (DMatrix<f64>, DVector<f64>) {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * tau));
    m.view_mut((0, n), (n, 1)).copy_from(&(b * tau));
    let e = m.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, 1)).column(0).into_owned(),
    )
}

/// The ZOH step of a plant behind a fractional input delay `0 < θ < T`: over `[kT, (k+1)T)`
/// the plant sees the previous input for `θ` and the current one for `T - θ`, so
/// `x_{k+1} = Φ x_k + Γ₀ u_k + Γ₁ u_{k-1}` with `Φ = e^{AT}`, `Γ₀ = Γ(T - θ)` and
/// `Γ₁ = e^{A(T-θ)} Γ(θ)` (the modified z-transform in state space); returns `(Φ, Γ₀, Γ₁)`.
pub fn zoh_split(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    ts: f64,
    theta: f64,
) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let (phi, _) = zoh_matrices(a, b, ts);
    let (p_rest, g_rest) = zoh_matrices(a, b, ts - theta);
    let (_, g_theta) = zoh_matrices(a, b, theta);
    let g1 = &p_rest * g_theta;
    (phi, g_rest, g1)
}

impl Ss<Continuous> {
    /// Exact ZOH discretization (2.5)-(2.6): `A_s = e^{A T}`, `b_s = ∫₀^T e^{Aτ} dτ b`,
    /// `c_s = c`, `d_s = d`.
    pub fn c2d_zoh(&self, ts: f64) -> Result<Ss<Discrete>, LtiError> {
        let domain = Discrete::new(ts)?;
        let (phi, gamma) = zoh_matrices(self.a(), self.b(), ts);
        Ss::new(phi, gamma, self.c().clone(), self.d(), domain)
    }
}

/// The largest `σ T` of a root with `σ > 0` a sampled model holds: `e^{σT}` (Table 1.1)
/// overflows double precision beyond 709.8.
pub const MAX_EXPONENT: f64 = 700.0;

/// The least `|s| T` of the fastest root a sampled model resolves: every image `e^{sT}` then
/// lies within `|s| T` of 1, where a double holds `1 - z` to `ε / (|s| T)`, nine digits at
/// 1e-7, and the roots of a loop's characteristic polynomial, clustered there, are found to
/// fewer (stage-case8 loops sampled at 1e-12 s and 4e-17 s failed in the PID's eigenvalues;
/// at 1e-11 s, `|s| T` = 1e-7, the PID design refuses with its reason).
pub const MIN_EXPONENT: f64 = 1e-7;

/// Refuses a period `ts` at which `e^{σT}` of a root of `roots` with `σ > 0` would leave double
/// precision ([`LtiError::SamplingPeriodTooLong`]): the sampled model is then not a number, and
/// what iterates on it (the zeros' polishing, a design) would not end; and one at which every
/// root's image lies within [`MIN_EXPONENT`] of 1 (the fastest root's `|s| T` below it,
/// [`LtiError::SamplingPeriodTooShort`]), where the sampled model keeps too few digits of the
/// dynamics.
pub fn check_period(roots: &[Complex64], what: &'static str, ts: f64) -> Result<(), LtiError> {
    check_exponents(roots, what, ts)?;
    if let Some(fastest) = roots
        .iter()
        .map(|r| r.norm())
        .max_by(|a, b| a.total_cmp(b))
        .filter(|&m| m > 0.0)
        && fastest * ts < MIN_EXPONENT
    {
        return Err(LtiError::SamplingPeriodTooShort {
            ts,
            what,
            omega: fastest,
            limit: MIN_EXPONENT / fastest,
        });
    }
    Ok(())
}

/// The largest real part `σ > 0` among `roots` (`None` without an unstable root): the root
/// whose `e^{σT}` bounds the sampling period at `MAX_EXPONENT / σ`.
pub fn fastest_unstable(roots: &[Complex64]) -> Option<f64> {
    roots
        .iter()
        .map(|r| r.re)
        .filter(|&re| re > 0.0)
        .max_by(|a, b| a.total_cmp(b))
}

fn check_exponents(roots: &[Complex64], what: &'static str, ts: f64) -> Result<(), LtiError> {
    if let Some(sigma) = fastest_unstable(roots)
        && sigma * ts > MAX_EXPONENT
    {
        return Err(LtiError::SamplingPeriodTooLong {
            ts,
            what,
            sigma,
            limit: MAX_EXPONENT / sigma,
        });
    }
    Ok(())
}

/// ZOH discretization of a transfer function (2.7): the poles map exactly to `e^{p T}`; the
/// numerator is recovered from the discretized balanced realization by interpolation on the
/// unit circle.
///
/// When the sampling is much faster than the dynamics the discrete poles cluster near `z = 1`
/// and any polynomial (`Tf`) form loses digits there (the denominator's value at `z ≈ 1` is a
/// cancellation); [`c2d_zoh_zpk`] keeps the exact poles and evaluates accurately everywhere.
pub fn c2d_zoh(tf: &Tf<Continuous>, ts: f64) -> Result<Tf<Discrete>, LtiError> {
    let (num, zpoles, domain) = zoh_numerator(tf, &tf.poles()?, ts)?;
    Tf::with_domain(num, Poly::from_roots(&zpoles)?, domain)
}

/// ZOH discretization in zero-pole-gain form: poles exactly `e^{p T}` of the given continuous
/// poles, zeros the roots of the interpolated numerator, gain its leading coefficient.
///
/// Starting from a ZPK model matters for repeated poles: recomputed from polynomial
/// coefficients, a `k`-fold root is only determined to about `ε^{1/k}`.
///
/// The zeros start as roots of the interpolated numerator and are then found on the sampled
/// state-space `G(z)` itself, in double-double, by a simultaneous iteration
/// (`lti::sampled_zeros`), and the gain is `c Γ` (or `d`), also in double-double: with fast
/// sampling the intrinsic zeros cluster within `|ζ|T` of `z = 1`, where roots of a `z`
/// polynomial lose digits, but `G(z)` does not; and where the relative degree is high, `G(z)`
/// in double precision is itself a cancellation. Checked against the exact response in
/// high-precision arithmetic (`python/tests/test_c2d_reference.py`): on 1 000 random plants of
/// orders 2-10 (clustered zeros, zeros near poles, relative degree up to 10 at `|p|T` of 0.003)
/// the response is right to 7.6e-11 relative at worst, median 6.3e-14.
pub fn c2d_zoh_zpk(zpk: &Zpk<Continuous>, ts: f64) -> Result<Zpk<Discrete>, LtiError> {
    // the fastest of the zeros and the poles counts for the short period
    let roots: Vec<Complex64> = zpk.zeros().iter().chain(zpk.poles()).copied().collect();
    check_period(&roots, "root", ts)?;
    let tf = zpk.to_tf()?;
    let (num, zpoles, domain) = zoh_numerator(&tf, zpk.poles(), ts)?;
    // the zeros are found on the sampled cascade realization where the model has one: the
    // companion form's G(z) loses the intrinsic zeros of a 12th-order stage (both unstable
    // ones, e^{60T} and e^{150T}, went to 1.0618), the block-modal one cancels where the
    // relative degree is high (`super::cascade`)
    let realization =
        match super::cascade::Cascade::new(zpk, super::cascade::SectionOrder::SlowestFirst) {
            Ok(c) => c.ss,
            Err(_) => Ss::from_tf(&tf)?,
        };
    let coarse = realization.c2d_zoh(ts)?;
    let exact = super::sampled_zeros::ExactZoh::new(&realization, ts);
    let gain = exact.lead();
    // three sets of starts: the interpolated numerator's roots; the same with the intrinsic
    // zeros started at e^{zT} (the numerator's roots clustered near z = 1 are placed only to
    // the root of its rounding); and those images with the discretization zeros started at
    // their limits as T → 0, the roots of the Euler-Frobenius polynomial (Table 1.1): at
    // relative degree 11 the numerator's largest root came out at -9.8e8 for -1977. The set
    // whose zeros reproduce the exact response best is kept.
    let roots = num.roots()?;
    let mut sampling = roots.clone();
    let mut mapped = Vec::with_capacity(roots.len());
    for z in zpk.zeros() {
        let e = (z * ts).exp();
        if let Some((i, _)) = sampling
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - e).norm().total_cmp(&(b.1 - e).norm()))
        {
            sampling.swap_remove(i);
            mapped.push(e);
        }
    }
    let mut limits = mapped.clone();
    let r = zpk.poles().len() - zpk.zeros().len();
    if r >= 2
        && let Ok(ef) = euler_frobenius(r).and_then(|p| Ok(p.roots()?))
        && ef.len() == sampling.len()
    {
        limits.extend(ef);
    } else {
        limits.extend(sampling.iter().copied());
    }
    mapped.extend(sampling);
    let mut best: Option<(f64, Zpk<Discrete>)> = None;
    for starts in [roots, mapped, limits] {
        let zeros = super::sampled_zeros::aberth(
            &starts,
            &zpoles,
            |z| super::sampled_zeros::eval_f64(&coarse, z),
            |z| exact.eval(z),
        );
        let candidate = Zpk::with_domain(zeros, zpoles.clone(), gain, domain)?;
        // the double-precision model first: zeros that reproduce it to its rounding are right
        // (most plants; 24 double-double evaluations saved), the exact one where they do not
        let (_, close) = super::sampled_zeros::response_miss(&candidate, ts, |z| {
            super::sampled_zeros::eval_f64(&coarse, z)
        });
        if close <= 1.0 {
            return Ok(candidate);
        }
        let (miss, excess) = super::sampled_zeros::response_miss(&candidate, ts, |z| exact.eval(z));
        if best.as_ref().is_none_or(|b| miss < b.0) {
            best = Some((miss, candidate));
        }
        // the numerator's own roots reproduce G(z) to its rounding on most plants: the other
        // sets only where they do not
        if excess <= 1.0 {
            break;
        }
    }
    match best {
        Some((_, zpk)) => Ok(zpk),
        None => Zpk::with_domain(Vec::new(), zpoles, gain, domain),
    }
}

/// The discrete numerator (monic denominator, interpolated on the sampled companion
/// realization), the exact discrete poles and the domain.
fn zoh_numerator(
    tf: &Tf<Continuous>,
    poles: &[Complex64],
    ts: f64,
) -> Result<(Poly, Vec<Complex64>, Discrete), LtiError> {
    let domain = Discrete::new(ts)?;
    check_period(poles, "pole", ts)?;
    let zpoles: Vec<Complex64> = poles.iter().map(|p| (p * ts).exp()).collect();
    let den = Poly::from_roots(&zpoles)?;
    let ss = Ss::from_tf(tf)?.c2d_zoh(ts)?;
    let degree = if tf.is_strictly_proper() {
        tf.order() - 1
    } else {
        tf.order()
    };
    let num = numerator_by_interpolation(|z| ss.eval(z), &den, degree, 1.0);
    Ok((num, zpoles, domain))
}

/// The Tustin map's constant `k` of `s = k (z-1)/(z+1)`: `2/T`, or `ω/tan(ωT/2)` prewarped at
/// `ω` [rad/s].
fn tustin_constant(ts: f64, prewarp: Option<f64>) -> Result<f64, LtiError> {
    match prewarp {
        None => Ok(2.0 / ts),
        Some(w) => {
            if !(w > 0.0 && w * ts < std::f64::consts::PI) {
                return Err(LtiError::InvalidArgument(format!(
                    "Tustin prewarp frequency must lie in (0, π/T) = (0, {:.6e}) rad/s, got {w}",
                    std::f64::consts::PI / ts
                )));
            }
            Ok(w / (w * ts / 2.0).tan())
        }
    }
}

/// Tustin discretization of a ZPK model root by root: each root `a` maps to
/// `(k + a)/(k - a)`, the gain to `K Π(k - zᵢ)/Π(k - pᵢ)`, and the surplus poles put zeros at
/// `z = -1`. The same map as [`tustin`], without its polynomials: a controller whose corners
/// lie far below the sampling rate (`ωT` of 1e-6) has its poles within 1e-5 of `z = 1`, where
/// the expanded polynomial's coefficients no longer determine them (roots clustered at
/// `z = 1` move by the cube root of the rounding), while each mapped root keeps its relative
/// accuracy.
pub fn tustin_zpk(
    zpk: &Zpk<Continuous>,
    ts: f64,
    prewarp: Option<f64>,
) -> Result<Zpk<Discrete>, LtiError> {
    let domain = Discrete::new(ts)?;
    let k = tustin_constant(ts, prewarp)?;
    // (a `Zpk` has no more zeros than poles)
    let mut gain = Complex64::new(zpk.gain(), 0.0);
    let mut map = |roots: &[Complex64], num: bool| -> Result<Vec<Complex64>, LtiError> {
        roots
            .iter()
            .map(|a| {
                let d = Complex64::new(k, 0.0) - a;
                if d.norm() <= f64::EPSILON * k {
                    return Err(LtiError::InvalidArgument(format!(
                        "a root at s = {a} lies on the Tustin map's pole s = 2/T (prewarped {k:.6e})"
                    )));
                }
                gain = if num { gain * d } else { gain / d };
                Ok((Complex64::new(k, 0.0) + a) / d)
            })
            .collect()
    };
    let mut zeros = map(zpk.zeros(), true)?;
    let poles = map(zpk.poles(), false)?;
    zeros.extend(std::iter::repeat_n(
        Complex64::new(-1.0, 0.0),
        poles.len() - zpk.zeros().len(),
    ));
    Zpk::with_domain(
        crate::poly::symmetrize(zeros),
        crate::poly::symmetrize(poles),
        gain.re,
        domain,
    )
}

/// Tustin (bilinear) discretization `s = (2/T)(z-1)/(z+1)`, optionally prewarped so that the
/// response at `prewarp` [rad/s] is matched exactly. Meant for controllers.
pub fn tustin(
    tf: &Tf<Continuous>,
    ts: f64,
    prewarp: Option<f64>,
) -> Result<Tf<Discrete>, LtiError> {
    let domain = Discrete::new(ts)?;
    let k = tustin_constant(ts, prewarp)?;
    let n = tf.order();
    let zm1 = Poly::from_descending(&[1.0, -1.0]);
    let zp1 = Poly::from_descending(&[1.0, 1.0]);
    let map = |p: &Poly| -> Poly {
        let mut acc = Poly::zero();
        for i in 0..=p.degree() {
            let term = (&zm1.powi(i) * &zp1.powi(n - i)).scale(p.coeff(i) * k.powi(i as i32));
            acc = &acc + &term;
        }
        acc
    };
    Tf::with_domain(map(tf.num()), map(tf.den()), domain)
}

/// Origin of a discrete zero.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ZeroKind {
    /// The image `e^{ζT}` of a continuous zero `ζ`.
    Intrinsic {
        /// The continuous zero `[re, im]`.
        continuous: [f64; 2],
    },
    /// Created by the zero-order hold (relative degree above one); tends to a root of the
    /// Euler-Frobenius polynomial as `T → 0`.
    Discretization,
}

/// A discrete zero with its origin and stability.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DiscreteZero {
    /// The zero `[re, im]`.
    pub z: [f64; 2],
    /// Intrinsic or discretization zero.
    #[serde(flatten)]
    pub kind: ZeroKind,
    /// Outside the unit circle.
    pub unstable: bool,
}

/// Classifies the zeros of a ZOH-discretized model: each continuous zero `ζ` claims the discrete
/// zero nearest to `e^{ζT}` (closest pairs first); the remaining `n - m - 1` are discretization
/// zeros.
pub fn classify_discrete_zeros(
    continuous_zeros: &[Complex64],
    discrete_zeros: &[Complex64],
    ts: f64,
) -> Vec<DiscreteZero> {
    let images: Vec<Complex64> = continuous_zeros.iter().map(|z| (z * ts).exp()).collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, img) in images.iter().enumerate() {
        for (j, zd) in discrete_zeros.iter().enumerate() {
            pairs.push(((zd - img).norm() / img.norm().max(1e-12), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut claimed_c = vec![false; images.len()];
    let mut owner: Vec<Option<usize>> = vec![None; discrete_zeros.len()];
    for (_, i, j) in pairs {
        if !claimed_c[i] && owner[j].is_none() {
            claimed_c[i] = true;
            owner[j] = Some(i);
        }
    }
    discrete_zeros
        .iter()
        .zip(owner)
        .map(|(z, o)| DiscreteZero {
            z: [z.re, z.im],
            kind: match o {
                Some(i) => ZeroKind::Intrinsic {
                    continuous: [continuous_zeros[i].re, continuous_zeros[i].im],
                },
                None => ZeroKind::Discretization,
            },
            unstable: !Discrete::new(ts).map(|d| d.is_stable(*z)).unwrap_or(true),
        })
        .collect()
}

/// The Euler-Frobenius polynomial of relative degree `r` (degree `r - 1`, coefficients the
/// Eulerian numbers), whose roots are the limits of the discretization zeros as `T → 0`
/// (Table 1.1): `r = 2` → `-1`; `r = 3` → `-2 ± √3`; `r = 4` → `-1, -5 ± 2√6`.
pub fn euler_frobenius(r: usize) -> Result<Poly, LtiError> {
    if r == 0 {
        return Err(LtiError::InvalidArgument(
            "the Euler-Frobenius polynomial needs a relative degree of at least 1".into(),
        ));
    }
    // Eulerian numbers by the positive recurrence A(n,m) = (n-m) A(n-1,m-1) + (m+1) A(n-1,m).
    let mut row = vec![1.0];
    for n in 2..=r {
        let mut next = vec![0.0; n];
        for m in 0..n {
            let left = if m >= 1 {
                (n - m) as f64 * row[m - 1]
            } else {
                0.0
            };
            let right = if m < row.len() {
                (m + 1) as f64 * row[m]
            } else {
                0.0
            };
            next[m] = left + right;
        }
        row = next;
    }
    Ok(Poly::new(row))
}

/// ZOH discretization of `e^{-s delay} G(s)` in zero-pole-gain form: with `delay = d T + θ`
/// ([`super::delay_states::split_delay`]) the sampled model is `z^{-m} N(z)/A(z)`, `A` the poles
/// `e^{pT}` and `m = d + [θ > 0]` poles at the origin; `N` is recovered by interpolation on the
/// unit circle from the exact state-space model of the modified z-transform
/// ([`super::ZohSimulator::with_delay`]). A fractional delay adds a zero (degree of `N` one
/// higher than without it), which lies outside the unit circle for `θ` near `T` on a plant of
/// relative degree 1. For `θ = 0` the zeros are those of [`c2d_zoh_zpk`]. A delay of more
/// than [`MAX_DELAY_STATES`](super::MAX_DELAY_STATES) samples is refused
/// ([`LtiError::DelayTooLong`]).
pub fn c2d_zoh_zpk_delayed(
    zpk: &Zpk<Continuous>,
    ts: f64,
    delay: f64,
) -> Result<Zpk<Discrete>, LtiError> {
    let plain = c2d_zoh_zpk(zpk, ts)?;
    if delay == 0.0 {
        return Ok(plain);
    }
    super::delay_states::check_delay_states(
        delay,
        ts,
        super::delay_states::MAX_DELAY_STATES,
        "the sampled delayed model holds (one pole at the origin a sample)",
    )?;
    let (d, theta) = super::delay_states::split_delay(delay, ts);
    let m = d + usize::from(theta > 0.0);
    let mut poles = plain.poles().to_vec();
    poles.extend(std::iter::repeat_n(Complex64::new(0.0, 0.0), m));
    if theta == 0.0 {
        return Zpk::with_domain(plain.zeros().to_vec(), poles, plain.gain(), plain.domain());
    }
    let tf = zpk.to_tf()?;
    let ss = Ss::from_tf(&tf)?;
    let sim = super::ZohSimulator::with_delay(&ss, ts, 1, delay)?;
    let (phi, gamma, c, dd) = sim.matrices();
    let sa = Ss::new(
        phi.clone(),
        gamma.clone(),
        c.clone(),
        dd,
        Discrete::new(ts)?,
    )?;
    let den = Poly::from_roots(plain.poles())?;
    let degree = if tf.is_strictly_proper() {
        tf.order()
    } else {
        tf.order() + 1
    };
    let num = numerator_by_interpolation(|z| z.powi(m as i32) * sa.eval(z), &den, degree, 1.0);
    let largest = num.coeffs().iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let num = Poly::new(
        num.coeffs()
            .iter()
            .map(|&c| if c.abs() <= 1e-13 * largest { 0.0 } else { c })
            .collect(),
    );
    let zeros = num.roots()?;
    let lead = num.coeff(num.degree());
    Zpk::with_domain(crate::poly::symmetrize(zeros), poles, lead, plain.domain())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_of_integrator_chain_has_closed_form() {
        // 1/s^k: Φ = e^{J T} with J the shift; Γ_i = T^{k-i}/(k-i)! (1-based i).
        for k in 1..=6usize {
            let mut den = vec![0.0; k + 1];
            den[0] = 1.0;
            let tf = Tf::from_descending(&[1.0], &den).unwrap();
            let ss = Ss::controllable_canonical(&tf).unwrap();
            let t = 0.37;
            let d = ss.c2d_zoh(t).unwrap();
            let fact = |m: usize| (1..=m).map(|v| v as f64).product::<f64>();
            for i in 0..k {
                for j in 0..k {
                    let expect = if j >= i {
                        t.powi((j - i) as i32) / fact(j - i)
                    } else {
                        0.0
                    };
                    assert!((d.a()[(i, j)] - expect).abs() < 1e-14, "k={k} Φ[{i},{j}]");
                }
                let expect = t.powi((k - i) as i32) / fact(k - i);
                assert!((d.b()[i] - expect).abs() < 1e-14, "k={k} Γ[{i}]");
            }
            // its discrete numerator is T^k/k! times the Euler-Frobenius polynomial
            let dz = c2d_zoh(&tf, t).unwrap();
            let ef = euler_frobenius(k)
                .unwrap()
                .scale(t.powi(k as i32) / fact(k));
            for m in 0..k {
                assert!(
                    (dz.num().coeff(m) - ef.coeff(m)).abs()
                        < 1e-10 * ef.coeff(m).abs().max(1e-300) + 1e-15,
                    "k={k} m={m}"
                );
            }
        }
    }

    #[test]
    fn euler_frobenius_matches_table_1_1() {
        let r2 = euler_frobenius(2).unwrap().roots().unwrap();
        assert!((r2[0].re + 1.0).abs() < 1e-15);
        let r3 = euler_frobenius(3).unwrap().roots().unwrap();
        let a = -2.0 - 3f64.sqrt();
        assert!((r3[0].re - a).abs() < 1e-14 && (r3[1].re - 1.0 / a).abs() < 1e-14);
        let r4 = euler_frobenius(4).unwrap().roots().unwrap();
        let b = -5.0 - 2.0 * 6f64.sqrt();
        assert!((r4[0].re - b).abs() < 1e-13);
        assert!((r4[1].re + 1.0).abs() < 1e-13);
        assert!((r4[2].re - 1.0 / b).abs() < 1e-13);
        assert!(euler_frobenius(0).is_err());
    }

    #[test]
    fn discretization_zeros_approach_euler_frobenius() {
        // relative degree r plant 1/(s+1)^r: the zeros approach the limit as T → 0
        for r in 2..=5usize {
            let den = Poly::from_descending(&[1.0, 1.0]).powi(r);
            let tf = Tf::new(Poly::constant(1.0), den).unwrap();
            let limit = euler_frobenius(r).unwrap().roots().unwrap();
            let mut last = f64::INFINITY;
            for &t in &[1e-1, 1e-2, 1e-3] {
                let zs = c2d_zoh(&tf, t).unwrap().zeros().unwrap();
                let err = zs
                    .iter()
                    .zip(limit.iter())
                    .map(|(a, b)| (a - b).norm() / b.norm())
                    .fold(0.0, f64::max);
                assert!(err < last, "r={r} T={t}: {err} !< {last}");
                last = err;
            }
            assert!(last < 1e-2, "r={r}: {last}");
        }
    }

    #[test]
    fn tustin_of_integrator() {
        let tf = Tf::from_descending(&[1.0], &[1.0, 0.0]).unwrap();
        let d = tustin(&tf, 0.1, None).unwrap().normalized();
        // T/2 (z+1)/(z-1)
        assert!((d.num().coeff(1) - 0.05).abs() < 1e-15 && (d.num().coeff(0) - 0.05).abs() < 1e-15);
        assert_eq!(d.den().coeffs_descending(), vec![1.0, -1.0]);
        // prewarped: exact at the warp frequency
        let lp = Tf::from_descending(&[10.0], &[1.0, 10.0]).unwrap();
        let w = 20.0;
        let dw = tustin(&lp, 0.05, Some(w)).unwrap();
        assert!((dw.freq_response(w) - lp.freq_response(w)).norm() < 1e-12);
        assert!(tustin(&lp, 0.05, Some(1e3)).is_err());
    }

    /// The root-by-root Tustin map against the substitution it stands for: at every frequency,
    /// the discrete response equals the continuous model's at `s = k (z-1)/(z+1)`, evaluated
    /// directly; on a PID-like controller with corners at ωT of 1e-3 (where the polynomial
    /// map also holds) and of 4e-7 (poles within 1e-6 of z = 1).
    #[test]
    fn tustin_zpk_is_the_substitution() {
        let ts = 400e-6;
        for wc in [2.5, 1e-3] {
            let zpk = Zpk::new(
                vec![
                    Complex64::new(-0.2 * wc, 0.0),
                    Complex64::new(-wc / 3.0, 0.0),
                ],
                vec![
                    Complex64::new(0.0, 0.0),
                    Complex64::new(-3.0 * wc, 0.0),
                    Complex64::new(-5.6 * wc, 5.7 * wc),
                    Complex64::new(-5.6 * wc, -5.7 * wc),
                ],
                7.0,
            )
            .unwrap();
            let d = tustin_zpk(&zpk, ts, Some(wc)).unwrap();
            let k = wc / (wc * ts / 2.0).tan();
            // a root stored in double near z = 1 keeps its distance to 1 to ε/(1 - |z|)
            // (2.2e-16/4e-7 = 5.6e-10 for the slowest corner), whatever the map
            let floor = d
                .poles()
                .iter()
                .chain(d.zeros())
                .map(|r| f64::EPSILON / (Complex64::new(1.0, 0.0) - r).norm())
                .sum::<f64>();
            for w in crate::lti::logspace(wc * 1e-2, 0.99 * std::f64::consts::PI / ts, 200) {
                let z = Complex64::from_polar(1.0, w * ts);
                let s = k * (z - 1.0) / (z + 1.0);
                let want = zpk.eval(s);
                let got = d.freq_response(w);
                let rel = (got - want).norm() / want.norm();
                assert!(
                    rel < 1e-12 + 4.0 * floor,
                    "wc {wc}, ω {w}: relative error {rel:e} (floor {floor:e})"
                );
            }
            // exact at the prewarp frequency
            let at = d.freq_response(wc) - zpk.freq_response(wc);
            assert!(at.norm() < (1e-12 + 4.0 * floor) * zpk.freq_response(wc).norm());
            if wc > 1.0 {
                // the polynomial map agrees, to its own rounding: 2.2e-7 of the response here,
                // with four poles within 2e-2 of z = 1
                let p = tustin(&zpk.to_tf().unwrap(), ts, Some(wc)).unwrap();
                let r = d.freq_response(10.0);
                let e = (p.freq_response(10.0) - r).norm() / r.norm();
                assert!(e < 1e-6, "{e:e}");
            }
        }
        // a pole on the map's own pole s = k is refused
        let on_k = Zpk::new(vec![], vec![Complex64::new(2.0 / ts, 0.0)], 1.0).unwrap();
        assert!(tustin_zpk(&on_k, ts, None).is_err());
    }

    /// The 12th-order stage at 400 µs: its discrete zeros were wrong (both unstable ones on
    /// e^{150T}, the slow complex pair at |z| = 0.915), and with them the sampled response at
    /// low frequency (154 times too large at 0.01 Hz). Below a hundredth of the Nyquist
    /// frequency the ZOH response is the continuous one delayed by half a sample, to (ωT)²:
    /// an independent check of the zeros and the gain.
    #[test]
    fn order12_keeps_its_intrinsic_zeros_and_its_low_frequency_response() {
        let plant = crate::plants::from_spec("order12").unwrap();
        let ts = 400e-6;
        let d = c2d_zoh_zpk(plant.zpk(), ts).unwrap();
        low_frequency_response_is_the_continuous_one(&plant, &d, ts);
        for z in plant.zpk().zeros() {
            let e = (z * ts).exp();
            let near = d
                .zeros()
                .iter()
                .map(|q| (q - e).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                near < 1e-3 * (e - 1.0).norm(),
                "no discrete zero near e^({z} T)"
            );
        }
    }

    /// Below a hundredth of the Nyquist frequency, the ZOH response is the continuous one
    /// delayed by half a sample, to (ωT)².
    fn low_frequency_response_is_the_continuous_one(
        plant: &crate::plants::Plant,
        d: &Zpk<Discrete>,
        ts: f64,
    ) {
        for hz in [0.01, 0.1, 1.0] {
            let w = std::f64::consts::TAU * hz;
            let want = plant.zpk().freq_response(w) * Complex64::from_polar(1.0, -w * ts / 2.0);
            let rel = (d.freq_response(w) - want).norm() / want.norm();
            assert!(
                rel < 10.0 * (w * ts).powi(2),
                "{hz} Hz: relative miss {rel:e}"
            );
        }
    }

    /// An all-pole plant of relative degree 11 (two integrators, modes at 1, 8.1, 24 and
    /// 134 Hz, a real pole at 17 rad/s): the numerator's largest root came out at -9.8e8, not
    /// near the Euler-Frobenius limit -1977, and the response 5e5 times too small.
    #[test]
    fn relative_degree_11_keeps_its_largest_discretization_zero() {
        let mut poles = vec![Complex64::new(0.0, 0.0); 2];
        for (hz, z) in [(8.11, 0.273), (24.2, 0.105), (134.0, 0.159), (1.0, 0.297)] {
            let w = std::f64::consts::TAU * hz;
            poles.push(Complex64::new(-z * w, w * (1.0f64 - z * z).sqrt()));
            poles.push(Complex64::new(-z * w, -w * (1.0f64 - z * z).sqrt()));
        }
        poles.push(Complex64::new(-17.3, 0.0));
        let zpk = Zpk::new(vec![], poles, 1.0).unwrap();
        let plant = crate::plants::Plant::from_zpk(
            "all-pole",
            "all-pole",
            crate::plants::Units::default(),
            zpk,
        )
        .unwrap();
        let ts = 400e-6;
        let d = c2d_zoh_zpk(plant.zpk(), ts).unwrap();
        low_frequency_response_is_the_continuous_one(&plant, &d, ts);
        let largest = d.zeros().iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert!(largest > 1000.0 && largest < 3000.0, "{largest}");
    }
}

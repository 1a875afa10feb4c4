//! The cascade (series) realization of a ZPK model: one section per real factor of the
//! denominator (a real pole, or a complex pair), the zeros' real factors given to the sections
//! nearest them so that every section stays strictly proper, each section in the controllable
//! canonical form of its own denominator, the sections in series from the slowest to the
//! fastest and the result balanced by a diagonal similarity of powers of two.
//!
//! It is the window's realization of mintime and optmrff (the constrained feedforward), whose
//! check of the window's departure from PPTC's state reads the output.
//!
//! Why beside the block-modal form ([`super::block_modal`]): there the output is a sum over
//! the blocks, `y = Σ_B c_B z_B`, and where the relative degree is high the partial fractions
//! cancel above the slowest pole: for an all-pole plant of order 9 (two integrators, modes at
//! 1.05, 4.75 and 831 Hz, a real pole at 5.3 rad/s) `Σ_B |N_B/d_B| / |P|` at `jω` is 18 at
//! 10 rad/s, 1.8e4 at 46, 2.5e6 at 100, 2.7e8 at 215 and 2.6e12 at 1000 rad/s. A 50 ms move
//! excites 100-500 rad/s, so the block-modal model's rounding reaches its output amplified
//! 1e7-1e9 times: on a PPTC table for that plant, stepped from rest, the block-modal ZOH
//! misses a double-double reference by 3.2e-8 of the move, this cascade by 9.6e-11. Here the
//! output is the last section's, `y = N_m(ρ) w_m`, with nothing to cancel but a zero's own
//! notch.
//!
//! Each section's state is `[w_j, w_j', …]` with `w_j` the section's input over its
//! denominator; from the CCF state `[x1, x1', …]` (`u = A(ρ) x1 / b0`),
//! `w_j = Π_{k<j} N_k(ρ) Π_{k>j} d_k(ρ) x1 / b0` ([`Cascade::state_maps`]), the factors
//! applied one real factor at a time as for the block-modal form.
//!
//! Choices, measured on that plant's PPTC design: slowest section first (at the input), since
//! fastest first conditions the lifts better (1.0e5 against 1.5e6 at 9 samples) but its model
//! misses the reference by 2.6e-9 of the move on its own design's table, which it meets to
//! 4e-13; real poles in sections of their own (no companion form of two far-apart real
//! poles); no biproper sections, since `(s² + a₁' s + a₀')/(s² + a₁ s + a₀)` with the zeros
//! far below the poles is `1 + ((a₁' - a₁) s + a₀' - a₀)/d`, whose two terms cancel by
//! `a₀/a₀'` at low frequency (where no section has room for a zero, the section nearest it is
//! merged with its nearest neighbour, in the limit the companion form).

use super::block_modal::{Factor, real_factors};
use super::{Continuous, LtiError, Ss, Zpk};
use crate::poly::Poly;
use nalgebra::{DMatrix, DVector, RowDVector};

/// The order in which the sections are connected, from the input to the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionOrder {
    /// The slowest section first (at the input).
    SlowestFirst,
    /// The fastest section first (at the input).
    FastestFirst,
}

/// A section of the cascade: `N(s)/d(s)` with `d` a product of real factors (monic) and `N`
/// monic of degree below that of `d`; state `[w, w', …, w^{(k-1)}]`, `w = u/d(ρ)`, output
/// `N(ρ) w`.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// The real factors of its denominator.
    pub den: Vec<Factor>,
    /// The real factors of its numerator (the zeros it carries).
    pub num: Vec<Factor>,
}

impl Section {
    /// Its order (the degree of its denominator).
    pub fn order(&self) -> usize {
        self.den.iter().map(|f| f.order).sum()
    }

    fn num_degree(&self) -> usize {
        self.num.iter().map(|f| f.order).sum()
    }

    /// The representative modulus: that of its slowest pole.
    fn modulus(&self) -> f64 {
        self.den
            .iter()
            .map(|f| f.pole.norm())
            .fold(f64::INFINITY, f64::min)
    }
}

fn product(factors: &[Factor]) -> Poly {
    factors
        .iter()
        .fold(Poly::constant(1.0), |acc, f| &acc * &f.poly())
}

/// The sections of `zpk` in series order: one per real factor of the denominator, each zero's
/// factor (slowest first) given to the section that stays strictly proper with it whose
/// slowest pole is nearest it in log-modulus (where none has room, the section nearest the
/// zero merged with its nearest neighbour).
pub fn sections(zpk: &Zpk<Continuous>, order: SectionOrder) -> Result<Vec<Section>, LtiError> {
    let mut secs: Vec<Section> = real_factors(zpk.poles())
        .into_iter()
        .map(|f| Section {
            den: vec![f],
            num: vec![],
        })
        .collect();
    if order == SectionOrder::FastestFirst {
        secs.reverse();
    }
    let log = |m: f64| m.max(f64::MIN_POSITIVE).ln();
    let distance = |s: &Section, z: &Factor| (log(s.modulus()) - log(z.pole.norm())).abs();
    for z in real_factors(zpk.zeros()) {
        loop {
            // strictly proper sections: no feedthrough, whose sum with the section's
            // strictly proper part cancels where a zero lies far below its poles
            let fits = |s: &Section| s.num_degree() + z.order < s.order();
            let best = (0..secs.len())
                .filter(|&k| fits(&secs[k]))
                .min_by(|&a, &b| distance(&secs[a], &z).total_cmp(&distance(&secs[b], &z)));
            if let Some(k) = best {
                secs[k].num.push(z);
                break;
            }
            // no section has room: the section nearest the zero merged with its neighbour
            // nearest to it (every section full means more than one of them, since the
            // model is strictly proper)
            if secs.len() < 2 {
                return Err(LtiError::NotStrictlyProper {
                    what: "the cascade realization",
                });
            }
            let k = (0..secs.len())
                .min_by(|&a, &b| distance(&secs[a], &z).total_cmp(&distance(&secs[b], &z)))
                .expect("sections");
            let other = match (k.checked_sub(1), (k + 1 < secs.len()).then_some(k + 1)) {
                (Some(a), Some(b)) => {
                    let da = (log(secs[a].modulus()) - log(secs[k].modulus())).abs();
                    let db = (log(secs[b].modulus()) - log(secs[k].modulus())).abs();
                    if da <= db { a } else { b }
                }
                (Some(a), None) => a,
                (None, Some(b)) => b,
                (None, None) => unreachable!("at least two sections"),
            };
            let (lo, hi) = (k.min(other), k.max(other));
            let next = secs.remove(hi);
            secs[lo].den.extend(next.den);
            secs[lo].num.extend(next.num);
        }
    }
    Ok(secs)
}

/// The cascade realization and the sections it is made of.
#[derive(Debug, Clone)]
pub struct Cascade {
    /// The sections, from the input to the output, in the order of the state.
    pub sections: Vec<Section>,
    /// The balancing `z = D z̃`: the state of section `j` is `[w_j, w_j', …]`, divided
    /// component-wise by `D`.
    pub balancing: Vec<f64>,
    /// The balanced realization.
    pub ss: Ss<Continuous>,
}

impl Cascade {
    /// The realization of a strictly proper ZPK model.
    pub fn new(zpk: &Zpk<Continuous>, order: SectionOrder) -> Result<Self, LtiError> {
        if zpk.zeros().len() >= zpk.poles().len() {
            return Err(LtiError::NotStrictlyProper {
                what: "the cascade realization",
            });
        }
        let sections = sections(zpk, order)?;
        let n: usize = sections.iter().map(Section::order).sum();
        let mut a = DMatrix::zeros(n, n);
        let mut b: DVector<f64> = DVector::zeros(n);
        // the output row of the sections so far, and their feedthrough
        // the output row of the section before (the first one's input is u)
        let mut c: RowDVector<f64> = RowDVector::zeros(n);
        let mut at = 0;
        for s in &sections {
            let k = s.order();
            let den = product(&s.den);
            let num = product(&s.num);
            for i in 0..k - 1 {
                a[(at + i, at + i + 1)] = 1.0;
            }
            for j in 0..k {
                a[(at + k - 1, at + j)] = -den.coeff(j);
            }
            if at == 0 {
                b[k - 1] = 1.0;
            } else {
                for j in 0..at {
                    a[(at + k - 1, j)] = c[j];
                }
            }
            // its output N(ρ) w, N of degree below k
            c = RowDVector::zeros(n);
            for j in 0..k {
                c[at + j] = num.coeff(j);
            }
            at += k;
        }
        let raw = Ss::new(a, b, c * zpk.gain(), 0.0, Continuous)?;
        let mut ab = raw.a().clone();
        let dd = crate::linalg::balance(&mut ab);
        let ss = raw.balanced()?;
        Ok(Self {
            sections,
            balancing: dd.iter().copied().collect(),
            ss,
        })
    }

    /// For each section, the real factors that map the CCF state's derivative vector
    /// `[x1, x1', …]` to that section's `[w_j, w_j', …]` (times `b0`): the numerators of the
    /// sections before it and the denominators of those after it,
    /// `w_j = Π_{k<j} N_k(ρ) Π_{k>j} d_k(ρ) x1 / b0`.
    pub fn state_maps(&self) -> Vec<Vec<Factor>> {
        (0..self.sections.len())
            .map(|j| {
                let mut ops = Vec::new();
                for (k, s) in self.sections.iter().enumerate() {
                    if k < j {
                        ops.extend(s.num.iter().copied());
                    } else if k > j {
                        ops.extend(s.den.iter().copied());
                    }
                }
                ops
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    fn pair(hz: f64, zeta: f64) -> [Complex64; 2] {
        let w = 2.0 * std::f64::consts::PI * hz;
        let (re, im) = (-zeta * w, w * (1.0 - zeta * zeta).sqrt());
        [Complex64::new(re, im), Complex64::new(re, -im)]
    }

    /// The cascade's transfer function is the plant's, for both orders, with zeros and
    /// integrators.
    #[test]
    fn the_cascade_realizes_the_plant() {
        let mut poles = vec![Complex64::new(0.0, 0.0); 2];
        poles.extend(pair(4.75, 0.23));
        poles.extend(pair(1.05, 0.26));
        poles.extend(pair(831.0, 0.17));
        poles.push(Complex64::new(-5.33, 0.0));
        let zeros = vec![
            Complex64::new(60.0, 0.0),
            pair(20.0, 0.05)[0],
            pair(20.0, 0.05)[1],
        ];
        let zpk = Zpk::new(zeros.clone(), poles.clone(), 3.5).unwrap();
        let num = Poly::from_roots(&zeros).unwrap().scale(3.5);
        let den = Poly::from_roots(&poles).unwrap();
        for order in [SectionOrder::SlowestFirst, SectionOrder::FastestFirst] {
            let c = Cascade::new(&zpk, order).unwrap();
            assert_eq!(c.ss.order(), 9);
            for w in [0.3, 2.0, 30.0, 500.0, 6000.0] {
                let s = Complex64::new(0.0, w);
                let want = num.eval_complex(s) / den.eval_complex(s);
                let a = c.ss.a().map(Complex64::from);
                let m = DMatrix::<Complex64>::identity(9, 9) * s - a;
                let x = m
                    .lu()
                    .solve(&c.ss.b().map(Complex64::from))
                    .expect("regular");
                let got = (c.ss.c().map(Complex64::from) * x)[0] + c.ss.d();
                assert!(
                    (got - want).norm() <= 1e-9 * want.norm(),
                    "{order:?} at {w}: {got} against {want}"
                );
            }
        }
    }

    /// The state maps take a CCF state to the cascade state with the same output and output
    /// derivatives (`c A^k z = c_ccf A_ccf^k x`, `k < n`: the same state of the same system),
    /// with zeros that fill sections and force a merge.
    #[test]
    fn the_state_maps_take_the_ccf_state_to_the_cascade_one() {
        let mut poles = vec![Complex64::new(0.0, 0.0); 2];
        poles.extend(pair(3.0, 0.2));
        poles.extend(pair(11.0, 0.1));
        poles.push(Complex64::new(-9.0, 0.0));
        poles.push(Complex64::new(-40.0, 0.0));
        let zeros = vec![
            Complex64::new(25.0, 0.0),
            pair(5.0, 0.3)[0],
            pair(5.0, 0.3)[1],
            Complex64::new(-70.0, 0.0),
        ];
        let zpk = Zpk::new(zeros, poles, 2.0).unwrap();
        let tf = zpk.to_tf().unwrap();
        let ccf = Ss::controllable_canonical(&tf).unwrap();
        let n = ccf.order();
        let b0 = ccf.b()[n - 1];
        let x: Vec<f64> = (0..n).map(|i| (0.7 * i as f64 + 0.3).sin()).collect();
        for order in [SectionOrder::SlowestFirst, SectionOrder::FastestFirst] {
            let c = Cascade::new(&zpk, order).unwrap();
            let mut z = Vec::new();
            for (ops, s) in c.state_maps().iter().zip(&c.sections) {
                let mut d = x.clone();
                for f in ops {
                    d = f.apply(&d);
                }
                z.extend(d.iter().take(s.order()).map(|v| v / b0));
            }
            let z = DVector::from_iterator(n, z.iter().zip(&c.balancing).map(|(v, d)| v / d));
            let xv = DVector::from_column_slice(&x);
            let (mut pz, mut px) = (z.clone(), xv.clone());
            for k in 0..n {
                let got = (c.ss.c() * &pz)[0];
                let want = (ccf.c() * &px)[0];
                assert!(
                    (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                    "{order:?}, derivative {k}: {got} against {want}"
                );
                pz = c.ss.a() * pz;
                px = ccf.a() * px;
            }
        }
    }
}

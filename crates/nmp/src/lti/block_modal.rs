//! The block-modal realization of a ZPK model: the poles grouped into blocks of close poles
//! (complete linkage within [`CLUSTER_DISTANCE`] of their modulus), the transfer function split
//! into partial fractions over the blocks' denominators, each block in the controllable
//! canonical form of its own denominator, and the block-diagonal result balanced by a diagonal
//! similarity of powers of two.
//!
//! Why not the plain modal form (one block per pole or pair, (6.12)-(6.15)): with poles close
//! together the residues grow like the inverse of their distance and the modes' outputs cancel,
//! and a repeated pair has no modal form at all. Why not the companion form of the whole
//! transfer function ([`super::Ss::from_tf`]): its coefficients span the products of all the
//! poles, and with slow modes at high order its exponential loses the plant (at order 8 with
//! modes of 0.5-13 Hz at 2 ms, a PPTC table exact on the companion form misses the frames of the
//! true plant by 4e-8 of the move). Blocks of close poles keep both errors small: the residue
//! of a block is found from the congruence `N_B R_B ≡ num (mod d_B)` (`R_B` the other blocks'
//! denominators), which is well conditioned when the blocks are apart, and a companion form
//! of a few close poles has coefficients of one scale. One failure is left to the partition:
//! zeros far below the poles make the blocks' outputs cancel (the plant is small where each
//! block is large), so neighbouring blocks are merged until the cancellation factor is at most
//! [`MAX_CANCELLATION`]; in the limit one block, the companion form.

use super::{Continuous, LtiError, Ss, Zpk};
use crate::poly::Poly;
use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;

/// The share of a pole's modulus within which two poles (or conjugate pairs) are put into one
/// block of the block-modal realization (complete linkage: every two of a block are that
/// close).
pub const CLUSTER_DISTANCE: f64 = 0.3;

/// The largest output cancellation a partition is left with (the ratio of the blocks' summed
/// magnitudes to the plant's below its slowest pole, see the module documentation): neighbouring
/// blocks are merged until it is at most this (rounding amplified at most 1e4 times).
pub const MAX_CANCELLATION: f64 = 1e4;

/// A real factor `s + a1` (order 1) or `s² + a1 s + a0` (order 2) of the denominator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Factor {
    /// 1 or 2.
    pub order: usize,
    /// The `s` coefficient (order 2) or the constant (order 1).
    pub a1: f64,
    /// The constant (order 2).
    pub a0: f64,
    /// A representative pole (the one with `Im ≥ 0`).
    pub pole: Complex64,
}

impl Factor {
    /// The factor applied as a differential operator to a vector of derivatives
    /// `[v, v', v'', …]` (shortened by its order).
    pub fn apply(&self, d: &[f64]) -> Vec<f64> {
        if self.order == 2 {
            (0..d.len() - 2)
                .map(|k| d[k + 2] + self.a1 * d[k + 1] + self.a0 * d[k])
                .collect()
        } else {
            (0..d.len() - 1)
                .map(|k| d[k + 1] + self.a1 * d[k])
                .collect()
        }
    }

    /// The factor as a polynomial.
    pub fn poly(&self) -> Poly {
        if self.order == 2 {
            Poly::new(vec![self.a0, self.a1, 1.0])
        } else {
            Poly::new(vec![self.a1, 1.0])
        }
    }
}

/// The real factors of the roots `v` (one per real root, `s - p`, or conjugate pair,
/// `s² - 2 Re p s + |p|²`, represented by its member with `Im p > 0`; a root with `Im p < 0`
/// is taken to be the conjugate of one in `v`), sorted by modulus: the units of the block-modal
/// partition and the sections of the cascade (`lti::cascade`).
pub(crate) fn real_factors(v: &[Complex64]) -> Vec<Factor> {
    let mut out: Vec<Factor> = v
        .iter()
        .filter(|p| p.im >= 0.0)
        .map(|p| {
            if p.im > 0.0 {
                Factor {
                    order: 2,
                    a1: -2.0 * p.re,
                    a0: p.norm_sqr(),
                    pole: *p,
                }
            } else {
                Factor {
                    order: 1,
                    a1: -p.re,
                    a0: 0.0,
                    pole: *p,
                }
            }
        })
        .collect();
    out.sort_by(|a, b| a.pole.norm().total_cmp(&b.pole.norm()));
    out
}

/// A block of the realization: close poles together, `N_B(s)/d_B(s)` in the controllable
/// canonical form of `d_B` (state `[w, w', …, w^{(k-1)}]`, `w = u/d_B(ρ)`).
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// The real factors of its denominator.
    pub factors: Vec<Factor>,
    /// Its denominator `d_B` (monic).
    pub den: Poly,
    /// Its numerator `N_B` (degree below that of `d_B`).
    pub num: Poly,
}

impl Block {
    /// Its order.
    pub fn order(&self) -> usize {
        self.den.degree()
    }
}

/// The blocks of `P = num/den`: the poles grouped by [`CLUSTER_DISTANCE`], each block's
/// numerator from the partial fractions over coprime factors, `N_B R_B ≡ num (mod d_B)` with
/// `R_B` the product of the other blocks' denominators.
pub fn blocks(num: &Poly, poles: &[Complex64]) -> Result<Vec<Block>, LtiError> {
    let units = real_factors(poles);
    let close = |a: &Factor, b: &Factor| {
        (a.pole - b.pole).norm() <= CLUSTER_DISTANCE * a.pole.norm().max(b.pole.norm())
    };
    let mut groups: Vec<Vec<Factor>> = Vec::new();
    for u in units {
        match groups.iter_mut().find(|g| g.iter().all(|v| close(v, &u))) {
            Some(g) => g.push(u),
            None => groups.push(vec![u]),
        }
    }
    // merge neighbouring blocks while their outputs cancel (see `cancellation`)
    let mut blocks = partial_fractions(num, groups)?;
    let mut kappa = cancellation(num, poles, &blocks);
    while kappa > MAX_CANCELLATION && blocks.len() > 1 {
        let mut best: Option<(f64, Vec<Block>)> = None;
        for i in 0..blocks.len() - 1 {
            let mut groups: Vec<Vec<Factor>> = blocks.iter().map(|b| b.factors.clone()).collect();
            let next = groups.remove(i + 1);
            groups[i].extend(next);
            let merged = partial_fractions(num, groups)?;
            let k = cancellation(num, poles, &merged);
            if best.as_ref().is_none_or(|(b, _)| k < *b) {
                best = Some((k, merged));
            }
        }
        let (k, merged) = best.expect("at least two blocks");
        kappa = k;
        blocks = merged;
    }
    Ok(blocks)
}

/// The largest ratio, over a logarithmic frequency grid from a tenth of the slowest pole or
/// zero up to the slowest pole (the band where a move's energy lies), of the sum of the blocks'
/// magnitudes `Σ_B |N_B/d_B|` to the plant's `|num/den|`: the factor by which the output
/// `y = Σ_B c_B z_B` amplifies the rounding of the blocks' states. Zeros below the poles make it
/// large (a 6th-order plant with poles at 300-1600 rad/s and two pairs of zeros near 15 rad/s:
/// 1e7, and its frames on the block-modal model missed by 1e-9 of the move); one block is the
/// companion form, whose output map has no cancellation of this kind. Above the slowest pole
/// the notches of lightly damped zeros would count as cancellation too, though each is narrow.
fn cancellation(num: &Poly, poles: &[Complex64], blocks: &[Block]) -> f64 {
    let den = Poly::from_roots(poles).unwrap_or_else(|_| Poly::constant(1.0));
    let slowest = |v: &mut dyn Iterator<Item = f64>| {
        v.filter(|m| *m > 0.0 && m.is_finite())
            .fold(f64::INFINITY, f64::min)
    };
    let p_min = slowest(&mut poles.iter().map(|p| p.norm()));
    let z_min = slowest(
        &mut num
            .roots()
            .unwrap_or_default()
            .into_iter()
            .map(|z| z.norm()),
    );
    if !p_min.is_finite() {
        return 1.0;
    }
    let lo = p_min.min(z_min) / 10.0;
    (0..=100)
        .map(|i| {
            let w = lo * (p_min / lo).powf(i as f64 / 100.0);
            let s = Complex64::new(0.0, w);
            let total = (num.eval_complex(s) / den.eval_complex(s)).norm();
            let parts: f64 = blocks
                .iter()
                .map(|b| (b.num.eval_complex(s) / b.den.eval_complex(s)).norm())
                .sum();
            if total > 0.0 && total.is_finite() {
                parts / total
            } else {
                1.0
            }
        })
        .filter(|k| k.is_finite())
        .fold(1.0, f64::max)
}

/// The blocks of the given groups of factors: each numerator from the congruence
/// `N_B R_B ≡ num (mod d_B)`.
fn partial_fractions(num: &Poly, groups: Vec<Vec<Factor>>) -> Result<Vec<Block>, LtiError> {
    let dens: Vec<Poly> = groups
        .iter()
        .map(|g| {
            g.iter()
                .fold(Poly::constant(1.0), |acc, f| &acc * &f.poly())
        })
        .collect();
    let mut out = Vec::with_capacity(groups.len());
    for (bi, g) in groups.into_iter().enumerate() {
        let d = &dens[bi];
        let k = d.degree();
        let rest = dens
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != bi)
            .fold(Poly::constant(1.0), |acc, (_, q)| &acc * q);
        // columns: s^i R mod d (i < k), by shifting in the companion basis
        let (_, mut col) = rest.div_rem(d)?;
        let mut m = DMatrix::zeros(k, k);
        for i in 0..k {
            for r in 0..k {
                m[(r, i)] = col.coeff(r);
            }
            let (_, next) = (&col * &Poly::x()).div_rem(d)?;
            col = next;
        }
        let (_, target) = num.div_rem(d)?;
        let rhs = DVector::from_iterator(k, (0..k).map(|r| target.coeff(r)));
        let coeffs = m.full_piv_lu().solve(&rhs).ok_or(LtiError::Singular {
            what: "the partial fractions of the block-modal form",
        })?;
        out.push(Block {
            factors: g,
            den: d.clone(),
            num: Poly::new(coeffs.iter().copied().collect()),
        });
    }
    Ok(out)
}

/// The block-modal realization and the blocks it is made of.
#[derive(Debug, Clone)]
pub struct BlockModal {
    /// The blocks, in the order of the state.
    pub blocks: Vec<Block>,
    /// The balancing `z = D z̃`: the state of block `B` is `[w, w', …, w^{(k-1)}]`,
    /// `w = u/d_B(ρ)`, divided component-wise by `D`.
    pub balancing: Vec<f64>,
    /// The balanced realization.
    pub ss: Ss<Continuous>,
}

impl BlockModal {
    /// The realization of a proper ZPK model.
    pub fn new(zpk: &Zpk<Continuous>) -> Result<Self, LtiError> {
        let num = Poly::from_roots(zpk.zeros())?.scale(zpk.gain());
        let den = Poly::from_roots(zpk.poles())?;
        // a biproper model: its feedthrough and the strictly proper rest
        let d = if num.degree() == den.degree() && !zpk.poles().is_empty() {
            zpk.gain()
        } else {
            0.0
        };
        let num = if d != 0.0 { &num - &den.scale(d) } else { num };
        let blocks = blocks(&num, zpk.poles())?;
        let n: usize = blocks.iter().map(Block::order).sum();
        let mut a = DMatrix::zeros(n, n);
        let mut b: DVector<f64> = DVector::zeros(n);
        let mut c: RowDVector<f64> = RowDVector::zeros(n);
        let mut at = 0;
        for blk in &blocks {
            let k = blk.order();
            for i in 0..k - 1 {
                a[(at + i, at + i + 1)] = 1.0;
            }
            for j in 0..k {
                a[(at + k - 1, at + j)] = -blk.den.coeff(j);
                c[at + j] = blk.num.coeff(j);
            }
            b[at + k - 1] = 1.0;
            at += k;
        }
        let raw = Ss::new(a, b, c, d, Continuous)?;
        if n == 0 {
            return Ok(Self {
                blocks,
                balancing: vec![],
                ss: raw,
            });
        }
        let mut ab = raw.a().clone();
        let dd = crate::linalg::balance(&mut ab);
        let ss = raw.balanced()?;
        Ok(Self {
            blocks,
            balancing: dd.iter().copied().collect(),
            ss,
        })
    }
}

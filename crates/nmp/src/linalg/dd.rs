//! Double-double arithmetic (`hi + lo`, about 32 significant digits) for the few computations
//! whose answer double precision cannot hold: real and complex numbers, a dense real matrix with
//! its exponential, and a complex linear solve.
//!
//! Where it is used: the exact reference of a ZOH-sampled model (`lti::c2d`'s zeros and gain,
//! checked on its frequency response), where the response of a plant of high relative degree
//! near the Nyquist frequency is a cancellation of 1e-8 or less of its terms, and the frames of
//! `ff::refine`. The algorithms are the classic ones (Dekker's product by the fused
//! multiply-add, Knuth's two-sum, Joldeș-Muller-Popescu's double-word division); the error of
//! each operation is a few units of 2⁻¹⁰⁶ relative. Written here rather than taken from a
//! crate (`twofloat`) because the operations needed are these few, on our own matrix types,
//! and the division must stay exact where the divisor is a double.

use num_complex::Complex64;

/// A double-double number `hi + lo` (`|lo| ≤ ulp(hi)/2`): about 32 significant digits.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    pub(crate) const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };

    #[inline]
    pub(crate) fn new(v: f64) -> Self {
        Dd { hi: v, lo: 0.0 }
    }

    #[inline]
    pub(crate) fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    #[inline]
    fn two_sum(a: f64, b: f64) -> (f64, f64) {
        let s = a + b;
        let bb = s - a;
        (s, (a - (s - bb)) + (b - bb))
    }

    #[inline]
    fn quick(hi: f64, lo: f64) -> Self {
        let s = hi + lo;
        Dd {
            hi: s,
            lo: lo - (s - hi),
        }
    }

    #[inline]
    pub(crate) fn add(self, o: Dd) -> Dd {
        let (s, e) = Self::two_sum(self.hi, o.hi);
        let (t, f) = Self::two_sum(self.lo, o.lo);
        let q = Self::quick(s, e + t);
        Self::quick(q.hi, q.lo + f)
    }

    #[inline]
    pub(crate) fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    #[inline]
    pub(crate) fn sub(self, o: Dd) -> Dd {
        self.add(o.neg())
    }

    #[inline]
    pub(crate) fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        Self::quick(p, e + (self.hi * o.lo + self.lo * o.hi))
    }

    /// `self · v` for a double `v`.
    #[inline]
    pub(crate) fn mul_f64(self, v: f64) -> Dd {
        let p = self.hi * v;
        let e = self.hi.mul_add(v, -p);
        Self::quick(p, e + self.lo * v)
    }

    /// `self / v` for a double `v ≠ 0`.
    #[inline]
    pub(crate) fn div_f64(self, v: f64) -> Dd {
        let q = self.hi / v;
        let r = self.sub(Dd::new(v).mul_f64(q));
        Self::quick(q, r.hi / v)
    }

    /// `self / o` (`o ≠ 0`): the quotient of the leading words, corrected once by the
    /// remainder computed in double-double.
    #[inline]
    pub(crate) fn div(self, o: Dd) -> Dd {
        let q = self.hi / o.hi;
        let r = self.sub(o.mul_f64(q));
        Self::quick(q, r.hi / o.hi)
    }

    /// `1/k` in double-double.
    #[inline]
    pub(crate) fn recip(k: f64) -> Dd {
        let hi = 1.0 / k;
        // the residual 1 - k hi, exact by the fused multiply-add
        let r = (-k).mul_add(hi, 1.0);
        Dd { hi, lo: r / k }
    }
}

/// A complex double-double number.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Cdd {
    pub(crate) re: Dd,
    pub(crate) im: Dd,
}

impl Cdd {
    pub(crate) const ZERO: Cdd = Cdd {
        re: Dd::ZERO,
        im: Dd::ZERO,
    };

    #[inline]
    pub(crate) fn from_c64(z: Complex64) -> Self {
        Cdd {
            re: Dd::new(z.re),
            im: Dd::new(z.im),
        }
    }

    #[inline]
    pub(crate) fn from_dd(re: Dd) -> Self {
        Cdd { re, im: Dd::ZERO }
    }

    #[inline]
    pub(crate) fn to_c64(self) -> Complex64 {
        Complex64::new(self.re.to_f64(), self.im.to_f64())
    }

    /// `|re| + |im|` of the leading words (a size for pivoting).
    #[inline]
    pub(crate) fn size(self) -> f64 {
        self.re.hi.abs() + self.im.hi.abs()
    }

    #[inline]
    pub(crate) fn add(self, o: Cdd) -> Cdd {
        Cdd {
            re: self.re.add(o.re),
            im: self.im.add(o.im),
        }
    }

    #[inline]
    pub(crate) fn sub(self, o: Cdd) -> Cdd {
        Cdd {
            re: self.re.sub(o.re),
            im: self.im.sub(o.im),
        }
    }

    #[inline]
    pub(crate) fn mul(self, o: Cdd) -> Cdd {
        Cdd {
            re: self.re.mul(o.re).sub(self.im.mul(o.im)),
            im: self.re.mul(o.im).add(self.im.mul(o.re)),
        }
    }

    /// `self · v` for a real double-double `v`.
    #[inline]
    pub(crate) fn mul_dd(self, v: Dd) -> Cdd {
        Cdd {
            re: self.re.mul(v),
            im: self.im.mul(v),
        }
    }

    /// `self / o` (`o ≠ 0`), by the conjugate: `self · conj(o) / |o|²`.
    #[inline]
    pub(crate) fn div(self, o: Cdd) -> Cdd {
        let den = o.re.mul(o.re).add(o.im.mul(o.im));
        let num = Cdd {
            re: self.re.mul(o.re).add(self.im.mul(o.im)),
            im: self.im.mul(o.re).sub(self.re.mul(o.im)),
        };
        Cdd {
            re: num.re.div(den),
            im: num.im.div(den),
        }
    }
}

/// A dense double-double matrix, row-major.
#[derive(Debug, Clone)]
pub(crate) struct DdMat {
    /// Rows.
    pub(crate) n: usize,
    /// Columns.
    pub(crate) m: usize,
    /// The entries, row-major.
    pub(crate) v: Vec<Dd>,
}

impl DdMat {
    pub(crate) fn zeros(n: usize, m: usize) -> Self {
        DdMat {
            n,
            m,
            v: vec![Dd::ZERO; n * m],
        }
    }

    pub(crate) fn identity(n: usize) -> Self {
        let mut out = Self::zeros(n, n);
        for i in 0..n {
            out.v[i * n + i] = Dd::new(1.0);
        }
        out
    }

    #[inline]
    pub(crate) fn at(&self, i: usize, j: usize) -> Dd {
        self.v[i * self.m + j]
    }

    #[inline]
    pub(crate) fn set(&mut self, i: usize, j: usize, x: Dd) {
        self.v[i * self.m + j] = x;
    }

    pub(crate) fn mul(&self, o: &DdMat) -> DdMat {
        let mut out = DdMat::zeros(self.n, o.m);
        for i in 0..self.n {
            for k in 0..self.m {
                let a = self.at(i, k);
                if a.hi == 0.0 {
                    continue;
                }
                for j in 0..o.m {
                    let v = out.at(i, j).add(a.mul(o.at(k, j)));
                    out.set(i, j, v);
                }
            }
        }
        out
    }

    /// `self · x`.
    pub(crate) fn mul_vec(&self, x: &[Dd]) -> Vec<Dd> {
        (0..self.n)
            .map(|i| {
                self.v[i * self.m..(i + 1) * self.m]
                    .iter()
                    .zip(x)
                    .fold(Dd::ZERO, |acc, (a, v)| acc.add(a.mul(*v)))
            })
            .collect()
    }

    /// `self^k` by repeated squaring.
    pub(crate) fn pow(&self, mut k: usize) -> DdMat {
        let mut out = DdMat::identity(self.n);
        let mut base = self.clone();
        while k > 0 {
            if k & 1 == 1 {
                out = out.mul(&base);
            }
            k >>= 1;
            if k > 0 {
                base = base.mul(&base);
            }
        }
        out
    }

    /// `e^M` of a square matrix: scaling until `‖M‖∞ ≤ 1/2`, a Taylor series of 30 terms
    /// (its truncation below 1e-40), squaring back.
    pub(crate) fn expm(&self) -> DdMat {
        let n = self.n;
        let norm = (0..n)
            .map(|i| (0..n).map(|j| self.at(i, j).to_f64().abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let mut s = 0;
        while norm / 2f64.powi(s) > 0.5 && s < 1000 {
            s += 1;
        }
        let scale = 2f64.powi(-s);
        let a = DdMat {
            n,
            m: n,
            v: self.v.iter().map(|x| x.mul_f64(scale)).collect(),
        };
        let mut sum = DdMat::identity(n);
        let mut term = DdMat::identity(n);
        for k in 1..=30 {
            term = term.mul(&a);
            let inv = Dd::recip(k as f64);
            for v in term.v.iter_mut() {
                *v = v.mul(inv);
            }
            for (sv, tv) in sum.v.iter_mut().zip(&term.v) {
                *sv = sv.add(*tv);
            }
        }
        for _ in 0..s {
            sum = sum.mul(&sum);
        }
        sum
    }
}

/// The LU factors (partial pivoting within diagonal blocks) of a square complex double-double
/// matrix, row-major.
#[derive(Debug, Clone)]
pub(crate) struct CddLu {
    n: usize,
    lu: Vec<Cdd>,
    perm: Vec<usize>,
}

impl CddLu {
    /// Factors the `n × n` block lower-triangular matrix `m` (row-major; `ends` the ascending
    /// ends of its diagonal blocks, the last `n`), pivoting within each diagonal block only:
    /// the factors keep the zeros above the blocks, so that a graded right-hand side (a
    /// cascade's input, `T^k` small in its `k`-th section) is solved to the relative accuracy
    /// of each entry, where pivots taken from a later block would mix a large row into small
    /// ones.
    pub(crate) fn blocked(n: usize, mut m: Vec<Cdd>, ends: &[usize]) -> Option<Self> {
        let mut perm: Vec<usize> = (0..n).collect();
        let mut block = 0;
        for k in 0..n {
            while block < ends.len() && ends[block] <= k {
                block += 1;
            }
            let end = ends.get(block).copied().unwrap_or(n).min(n);
            let (p, size) = (k..end)
                .map(|i| (i, m[i * n + k].size()))
                .max_by(|a, b| a.1.total_cmp(&b.1))?;
            if size == 0.0 || !size.is_finite() {
                return None;
            }
            if p != k {
                for j in 0..n {
                    m.swap(k * n + j, p * n + j);
                }
                perm.swap(k, p);
            }
            let inv = Cdd::from_dd(Dd::new(1.0)).div(m[k * n + k]);
            for i in k + 1..n {
                let l = m[i * n + k].mul(inv);
                m[i * n + k] = l;
                if l.size() == 0.0 {
                    continue;
                }
                for j in k + 1..n {
                    m[i * n + j] = m[i * n + j].sub(l.mul(m[k * n + j]));
                }
            }
        }
        Some(CddLu { n, lu: m, perm })
    }

    /// `x` with `M x = b`.
    pub(crate) fn solve(&self, b: &[Cdd]) -> Vec<Cdd> {
        let n = self.n;
        let mut x: Vec<Cdd> = self.perm.iter().map(|&p| b[p]).collect();
        for i in 0..n {
            let row = &self.lu[i * n..i * n + i];
            x[i] = row
                .iter()
                .zip(&x[..i])
                .fold(x[i], |s, (l, xj)| s.sub(l.mul(*xj)));
        }
        for i in (0..n).rev() {
            let row = &self.lu[i * n + i + 1..(i + 1) * n];
            let s = row
                .iter()
                .zip(&x[i + 1..])
                .fold(x[i], |s, (u, xj)| s.sub(u.mul(*xj)));
            x[i] = s.div(self.lu[i * n + i]);
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn division_and_the_solve_keep_about_thirty_digits() {
        // 1/3 · 3 = 1 to the last word
        let third = Dd::new(1.0).div(Dd::new(3.0));
        let back = third.mul(Dd::new(3.0)).sub(Dd::new(1.0));
        assert!(back.to_f64().abs() < 1e-31, "{back:?}");
        // (1 + 1e-20) as a double-double survives what a double loses
        let tiny = Dd::new(1.0).add(Dd::new(1e-20));
        assert_eq!(tiny.sub(Dd::new(1.0)).to_f64(), 1e-20);
        // a complex solve: [[2, i], [1, 1]] x = [1, 0] → x = [1, -1]/(2 - i)
        let m = vec![
            Cdd::from_c64(Complex64::new(2.0, 0.0)),
            Cdd::from_c64(Complex64::new(0.0, 1.0)),
            Cdd::from_c64(Complex64::new(1.0, 0.0)),
            Cdd::from_c64(Complex64::new(1.0, 0.0)),
        ];
        let lu = CddLu::blocked(2, m, &[2]).expect("regular");
        let x = lu.solve(&[Cdd::from_c64(Complex64::new(1.0, 0.0)), Cdd::ZERO]);
        let want = Complex64::new(1.0, 0.0) / Complex64::new(2.0, -1.0);
        assert!((x[0].to_c64() - want).norm() < 1e-16);
        assert!((x[1].to_c64() + want).norm() < 1e-16);
        // the residual in double-double is at the level of its rounding
        let r0 = Cdd::from_c64(Complex64::new(2.0, 0.0))
            .mul(x[0])
            .add(Cdd::from_c64(Complex64::new(0.0, 1.0)).mul(x[1]))
            .sub(Cdd::from_c64(Complex64::new(1.0, 0.0)));
        assert!(r0.size() < 1e-30, "{r0:?}");
        // a singular matrix has no factors
        assert!(CddLu::blocked(1, vec![Cdd::ZERO], &[1]).is_none());
    }

    #[test]
    fn the_exponential_of_a_rotation_is_the_rotation() {
        let mut m = DdMat::zeros(2, 2);
        m.set(0, 1, Dd::new(-3.0));
        m.set(1, 0, Dd::new(3.0));
        let e = m.expm();
        assert!((e.at(0, 0).to_f64() - 3f64.cos()).abs() < 1e-15);
        assert!((e.at(1, 0).to_f64() - 3f64.sin()).abs() < 1e-15);
        // cos² + sin² - 1 to double-double's rounding
        let one = e.at(0, 0).mul(e.at(0, 0)).add(e.at(1, 0).mul(e.at(1, 0)));
        assert!(one.sub(Dd::new(1.0)).to_f64().abs() < 1e-29);
    }
}

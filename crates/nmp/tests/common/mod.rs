//! Shared by the integration tests: an independent realization of a ZPK plant, and a
//! high-precision (double-double) reference of its ZOH at the frames.

use nalgebra::{DMatrix, DVector, RowDVector};
use nmp::Zpk;
use nmp::ff::{Feedforward, Problem};
use nmp::lti::{Continuous, Ss, ZohSimulator};
use num_complex::Complex64;

/// A real factor of degree 1 or 2 from a root (and its conjugate), ascending coefficients.
fn factor(r: Complex64) -> Vec<f64> {
    if r.im != 0.0 {
        vec![r.norm_sqr(), -2.0 * r.re, 1.0]
    } else {
        vec![-r.re, 1.0]
    }
}

fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// The cascade realization of a ZPK plant: poles paired into sections of order two (one of order
/// one if the order is odd), zeros distributed so that every section is proper. `None` if the
/// zeros do not fit.
pub fn cascade(zpk: &Zpk<Continuous>) -> Option<Ss<Continuous>> {
    let upper =
        |v: &[Complex64]| -> Vec<Complex64> { v.iter().copied().filter(|r| r.im >= 0.0).collect() };
    let mut pole_units = upper(zpk.poles());
    pole_units.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    // sections: complex pairs alone, real poles two by two
    let mut dens: Vec<Vec<f64>> = Vec::new();
    let mut pending_real: Option<Complex64> = None;
    for p in pole_units {
        if p.im != 0.0 {
            dens.push(factor(p));
        } else if let Some(q) = pending_real.take() {
            dens.push(mul(&factor(q), &factor(p)));
        } else {
            pending_real = Some(p);
        }
    }
    if let Some(q) = pending_real {
        dens.push(factor(q));
    }
    let mut nums: Vec<Vec<f64>> = vec![vec![1.0]; dens.len()];
    for z in upper(zpk.zeros()) {
        let f = factor(z);
        let slot = (0..dens.len()).find(|&k| nums[k].len() - 1 + f.len() - 1 < dens[k].len())?;
        nums[slot] = mul(&nums[slot], &f);
    }
    // series connection x' = A x + b u, y = c x + d u, section by section
    let mut a = DMatrix::<f64>::zeros(0, 0);
    let mut b = DVector::<f64>::zeros(0);
    let mut c = RowDVector::<f64>::zeros(0);
    let mut d = 1.0;
    for (num, den) in nums.iter().zip(&dens) {
        let k = den.len() - 1;
        // n/d = D + (n - D d)/d, the strictly proper part in controllable canonical form
        let dk = if num.len() == den.len() { num[k] } else { 0.0 };
        let rest: Vec<f64> = (0..k)
            .map(|i| num.get(i).copied().unwrap_or(0.0) - dk * den[i])
            .collect();
        let mut ak = DMatrix::zeros(k, k);
        for i in 0..k - 1 {
            ak[(i, i + 1)] = 1.0;
        }
        for j in 0..k {
            ak[(k - 1, j)] = -den[j];
        }
        let mut bk = DVector::zeros(k);
        bk[k - 1] = 1.0;
        let ck = RowDVector::from_vec(rest);
        // [x; xk]' = [A 0; bk c  Ak] [x; xk] + [b; bk d] u, y = [dk c, ck] [x; xk] + dk d u
        let m = a.nrows();
        let mut a2 = DMatrix::zeros(m + k, m + k);
        a2.view_mut((0, 0), (m, m)).copy_from(&a);
        a2.view_mut((m, m), (k, k)).copy_from(&ak);
        a2.view_mut((m, 0), (k, m)).copy_from(&(&bk * &c));
        let mut b2 = DVector::zeros(m + k);
        b2.rows_mut(0, m).copy_from(&b);
        b2.rows_mut(m, k).copy_from(&(&bk * d));
        let mut c2 = RowDVector::zeros(m + k);
        c2.columns_mut(0, m).copy_from(&(&c * dk));
        c2.columns_mut(m, k).copy_from(&ck);
        (a, b, c, d) = (a2, b2, c2, dk * d);
    }
    Ss::new(a, b, c * zpk.gain(), d * zpk.gain(), Continuous).ok()
}

/// The output of the feedforward alone on a realization.
pub fn response(p: &Problem, ff: &Feedforward, ss: &Ss<Continuous>) -> Vec<f64> {
    let sim = ZohSimulator::new(ss, p.ts(), 1).unwrap();
    sim.simulate(ff.u(), None).unwrap().samples
}

/// How far two independent realizations (the cascade, the block-modal one) disagree on the
/// response to the feedforward, relative to the move or the output's swing: where that is more
/// than a tenth of PPTC's promise of 1e-9, double precision cannot tell whether the frames are
/// met.
#[allow(dead_code)] // not every test binary probes it
pub fn spread(p: &Problem, ff: &Feedforward) -> f64 {
    let a = response(p, ff, &cascade(p.plant().zpk()).unwrap());
    let b = response(p, ff, &p.plant().realization().unwrap());
    a.iter()
        .zip(&b)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max)
        / a.iter().fold(p.move_height(), |m, v| m.max(v.abs()))
}

/// A double-double number `hi + lo` (|lo| ≤ ulp(hi)/2): about 32 significant digits, for a
/// reference that is independent of the library's double-precision models.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    pub fn new(v: f64) -> Self {
        Dd { hi: v, lo: 0.0 }
    }

    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    fn two_sum(a: f64, b: f64) -> (f64, f64) {
        let s = a + b;
        let bb = s - a;
        (s, (a - (s - bb)) + (b - bb))
    }

    fn quick(hi: f64, lo: f64) -> Self {
        let s = hi + lo;
        Dd {
            hi: s,
            lo: lo - (s - hi),
        }
    }

    pub fn add(self, o: Dd) -> Dd {
        let (s, e) = Self::two_sum(self.hi, o.hi);
        let (t, f) = Self::two_sum(self.lo, o.lo);
        let q = Self::quick(s, e + t);
        Self::quick(q.hi, q.lo + f)
    }

    pub fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        Self::quick(p, e + (self.hi * o.lo + self.lo * o.hi))
    }
}

type DdMat = Vec<Vec<Dd>>;

fn dd_matmul(a: &DdMat, b: &DdMat) -> DdMat {
    let (n, m, p) = (a.len(), b.len(), b[0].len());
    let mut out = vec![vec![Dd::default(); p]; n];
    for i in 0..n {
        for k in 0..m {
            let aik = a[i][k];
            if aik.hi == 0.0 {
                continue;
            }
            for j in 0..p {
                out[i][j] = out[i][j].add(aik.mul(b[k][j]));
            }
        }
    }
    out
}

fn dd_matvec(a: &DdMat, x: &[Dd]) -> Vec<Dd> {
    a.iter()
        .map(|row| {
            row.iter()
                .zip(x)
                .fold(Dd::default(), |acc, (r, v)| acc.add(r.mul(*v)))
        })
        .collect()
}

/// `e^M` in double-double: scaling until `‖M‖∞ ≤ 1/2`, a Taylor series of 30 terms
/// (truncation below 1e-40), squaring back.
fn dd_expm(m: &DMatrix<f64>) -> DdMat {
    let n = m.nrows();
    let norm = (0..n)
        .map(|i| m.row(i).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut s = 0;
    while norm / 2f64.powi(s) > 0.5 {
        s += 1;
    }
    let scale = Dd::new(2f64.powi(-s));
    let a: DdMat = (0..n)
        .map(|i| (0..n).map(|j| Dd::new(m[(i, j)]).mul(scale)).collect())
        .collect();
    let identity: DdMat = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| Dd::new(if i == j { 1.0 } else { 0.0 }))
                .collect()
        })
        .collect();
    let mut sum = identity.clone();
    let mut term = identity;
    for k in 1..=30 {
        term = dd_matmul(&term, &a);
        // 1/k is inexact for k not a power of two: its double-double value
        let inv = dd_recip(k as f64);
        for row in term.iter_mut() {
            for v in row.iter_mut() {
                *v = v.mul(inv);
            }
        }
        for (srow, trow) in sum.iter_mut().zip(&term) {
            for (sv, tv) in srow.iter_mut().zip(trow) {
                *sv = sv.add(*tv);
            }
        }
    }
    for _ in 0..s {
        sum = dd_matmul(&sum, &sum);
    }
    sum
}

/// `1/k` in double-double.
fn dd_recip(k: f64) -> Dd {
    let hi = 1.0 / k;
    // residual 1 - k hi, exact by fma
    let r = (-k).mul_add(hi, 1.0);
    Dd { hi, lo: r / k }
}

/// The high-precision reference of PPTC's frames: the ZOH of `ss` (exponential, lift and
/// stepping all in double-double) under the table `u` (whole frames of `frame` samples) from
/// rest, and the output at every frame boundary, the one after the table's last sample
/// included (`u.len() / frame + 1` values). Independent of the library's realizations and of
/// its double-precision arithmetic: what is left of the model's rounding is that of `ss`'s
/// coefficients, a relative perturbation of its poles of 1e-16.
pub fn reference_frame_outputs(ss: &Ss<Continuous>, ts: f64, u: &[f64], frame: usize) -> Vec<f64> {
    let n = ss.order();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(ss.a() * ts));
    m.view_mut((0, n), (n, 1)).copy_from(&(ss.b() * ts));
    let e = dd_expm(&m);
    let phi: DdMat = (0..n).map(|i| e[i][..n].to_vec()).collect();
    let gamma: Vec<Dd> = (0..n).map(|i| e[i][n]).collect();
    // B_N = [Φ^{N-1}Γ … ΦΓ Γ] column by column and Φ^N by repeated squaring
    let mut cols = vec![gamma];
    for _ in 1..frame {
        let next = dd_matvec(&phi, cols.last().unwrap());
        cols.push(next);
    }
    cols.reverse();
    let mut a_n: DdMat = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| Dd::new(if i == j { 1.0 } else { 0.0 }))
                .collect()
        })
        .collect();
    let mut base = phi;
    let mut k = frame;
    while k > 0 {
        if k & 1 == 1 {
            a_n = dd_matmul(&a_n, &base);
        }
        k >>= 1;
        if k > 0 {
            base = dd_matmul(&base, &base);
        }
    }
    let c: Vec<Dd> = ss.c().iter().map(|v| Dd::new(*v)).collect();
    let out = |z: &[Dd]| {
        c.iter()
            .zip(z)
            .fold(Dd::default(), |acc, (c, z)| acc.add(c.mul(*z)))
            .to_f64()
    };
    let mut z = vec![Dd::default(); n];
    let mut y = vec![out(&z)];
    for chunk in u.chunks_exact(frame) {
        let mut next = dd_matvec(&a_n, &z);
        for (col, uj) in cols.iter().zip(chunk) {
            let uj = Dd::new(*uj);
            for (v, g) in next.iter_mut().zip(col) {
                *v = v.add(g.mul(uj));
            }
        }
        z = next;
        y.push(out(&z));
    }
    y
}

/// PPTC's frame error on the high-precision reference of `ss`
/// ([`reference_frame_outputs`]) at every frame boundary of the table and the one after it
/// (from `from` on), relative to the move or to the output's own swing where that is larger
/// (the library's measure: the swing over every sample, from the double-precision response
/// on `ss`, which needs no more precision than that). `None` where the table is not whole
/// frames.
pub fn reference_frame_error(
    p: &Problem,
    ff: &Feedforward,
    ss: &Ss<Continuous>,
    from: f64,
) -> Option<f64> {
    let frame = ff.frame_samples();
    if !ff.u().len().is_multiple_of(frame) {
        return None;
    }
    let y = reference_frame_outputs(ss, p.ts(), ff.u(), frame);
    let worst = y
        .iter()
        .enumerate()
        .map(|(i, yk)| (ff.time(i * frame), yk))
        .filter(|(t, _)| *t >= from - 1e-12)
        .map(|(t, yk)| (p.reference().eval(t, 0) - yk).abs())
        .fold(0.0, f64::max);
    let swing = response(p, ff, ss)
        .iter()
        .chain(&y)
        .fold(p.move_height(), |m, v| m.max(v.abs()));
    Some(worst / swing)
}

//! Shared by the integration tests: an independent realization of a ZPK plant.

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
    let sim = ZohSimulator::new(ss, p.ts, 1).unwrap();
    sim.simulate(ff.u(), None).unwrap().samples
}

/// How far two independent realizations (the cascade, the block-modal one) disagree on the
/// response to the feedforward, relative to the move or the output's swing: where that is more
/// than a tenth of PPTC's promise of 1e-9, double precision cannot tell whether the frames are
/// met.
pub fn spread(p: &Problem, ff: &Feedforward) -> f64 {
    let a = response(p, ff, &cascade(p.plant.zpk()).unwrap());
    let b = response(p, ff, &p.plant.realization().unwrap());
    a.iter()
        .zip(&b)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max)
        / a.iter().fold(p.move_height(), |m, v| m.max(v.abs()))
}

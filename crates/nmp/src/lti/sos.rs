//! Second-order sections: a discrete model as a cascade of biquads for [`nmp_rt::Biquad`].

use super::{Discrete, LtiError, Zpk};
use crate::poly::Poly;
use num_complex::Complex64;

/// Coefficients `[b0, b1, b2, a1, a2]` of `(b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)`.
pub type Section = [f64; 5];

/// Groups roots into real factors of degree ≤ 2 (conjugate pairs together, reals in pairs).
fn factors(roots: &[Complex64]) -> Vec<Poly> {
    let mut pairs = Vec::new();
    let mut reals: Vec<f64> = Vec::new();
    for r in roots {
        if r.im > 0.0 {
            pairs.push(Poly::new(vec![r.norm_sqr(), -2.0 * r.re, 1.0]));
        } else if r.im == 0.0 {
            reals.push(r.re);
        }
    }
    for ch in reals.chunks(2) {
        let mut p = Poly::constant(1.0);
        for &x in ch {
            p = &p * &Poly::new(vec![-x, 1.0]);
        }
        pairs.push(p);
    }
    pairs
}

/// The cascade of sections equal to `zpk` (proper). The gain goes into the first section.
pub fn to_sections(zpk: &Zpk<Discrete>) -> Result<Vec<Section>, LtiError> {
    let dens = factors(zpk.poles());
    let mut nums = factors(zpk.zeros());
    if dens.is_empty() {
        return Ok(vec![[zpk.gain(), 0.0, 0.0, 0.0, 0.0]]);
    }
    if nums.len() > dens.len() {
        return Err(LtiError::InvalidArgument(
            "more zero factors than pole factors".into(),
        ));
    }
    // merge surplus first-order numerator factors so that each section is proper
    nums.sort_by_key(|p| std::cmp::Reverse(p.degree()));
    let mut out = Vec::with_capacity(dens.len());
    let mut dens = dens;
    dens.sort_by_key(|p| std::cmp::Reverse(p.degree()));
    for (i, d) in dens.iter().enumerate() {
        let n = nums.get(i).cloned().unwrap_or_else(|| Poly::constant(1.0));
        if n.degree() > d.degree() {
            return Err(LtiError::InvalidArgument(
                "cannot pair zeros and poles into proper sections".into(),
            ));
        }
        let dd = d.degree();
        let mut s = [0.0; 5];
        for (j, slot) in s.iter_mut().take(dd + 1).enumerate() {
            *slot = n.coeff(dd - j);
        }
        s[3] = if dd >= 1 { d.coeff(dd - 1) } else { 0.0 };
        s[4] = if dd >= 2 { d.coeff(dd - 2) } else { 0.0 };
        out.push(s);
    }
    for v in out[0].iter_mut().take(3) {
        *v *= zpk.gain();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sections_reproduce_the_response() {
        let zpk = Zpk::with_domain(
            vec![
                Complex64::new(0.5, 0.0),
                Complex64::new(-0.3, 0.4),
                Complex64::new(-0.3, -0.4),
            ],
            vec![
                Complex64::new(1.0, 0.0),
                Complex64::new(0.9, 0.0),
                Complex64::new(0.7, 0.2),
                Complex64::new(0.7, -0.2),
            ],
            2.5,
            Discrete::new(1e-3).unwrap(),
        )
        .unwrap();
        let secs = to_sections(&zpk).unwrap();
        assert_eq!(secs.len(), 2);
        for w in [10.0, 300.0, 2000.0] {
            let z = Complex64::from_polar(1.0, w * 1e-3);
            let zi = 1.0 / z;
            let mut h = Complex64::new(1.0, 0.0);
            for s in &secs {
                h *= (s[0] + s[1] * zi + s[2] * zi * zi) / (1.0 + s[3] * zi + s[4] * zi * zi);
            }
            let want = zpk.eval(z);
            assert!((h - want).norm() < 1e-12 * want.norm(), "{w}");
        }
    }
}

//! Property tests of the LTI core over random models.

use nmp::Poly;
use nmp::lti::{Ss, Tf, Zpk, c2d_zoh, c2d_zoh_zpk};
use num_complex::Complex64;
use proptest::prelude::*;

#[path = "common/prop.rs"]
mod propcfg;

/// Random roots: real ones and conjugate pairs, magnitudes spread over three decades, signs both.
fn roots(max_real: usize, max_pairs: usize) -> impl Strategy<Value = Vec<Complex64>> {
    (
        prop::collection::vec((0.5f64..3.0, any::<bool>()), 0..=max_real),
        prop::collection::vec((0.5f64..3.0, 0.05f64..0.99, any::<bool>()), 0..=max_pairs),
    )
        .prop_map(|(reals, pairs)| {
            let mut v = Vec::new();
            for (m, neg) in reals {
                let r = 10f64.powf(m);
                v.push(Complex64::new(if neg { -r } else { r }, 0.0));
            }
            for (m, zeta, neg) in pairs {
                let w = 10f64.powf(m);
                let re = zeta * w * if neg { -1.0 } else { 1.0 };
                let im = w * (1.0 - zeta * zeta).sqrt();
                v.push(Complex64::new(re, im));
                v.push(Complex64::new(re, -im));
            }
            v
        })
}

fn stable(v: Vec<Complex64>) -> Vec<Complex64> {
    v.into_iter()
        .map(|z| Complex64::new(-z.re.abs(), z.im))
        .collect()
}

fn matched(found: &[Complex64], want: &[Complex64], tol: f64) -> bool {
    let mut used = vec![false; found.len()];
    want.iter().all(|w| {
        let best = (0..found.len())
            .filter(|&j| !used[j])
            .min_by(|&a, &b| (found[a] - w).norm().total_cmp(&(found[b] - w).norm()));
        match best {
            Some(j) if (found[j] - w).norm() <= tol * w.norm() => {
                used[j] = true;
                true
            }
            _ => false,
        }
    })
}

proptest! {
    #![proptest_config(propcfg::prop_config(96))]

    #[test]
    fn roots_are_recovered(r in roots(4, 3).prop_filter("nonempty", |v| !v.is_empty())) {
        let p = Poly::from_roots(&r).unwrap().scale(3.7);
        let found = p.roots().unwrap();
        prop_assert_eq!(found.len(), r.len());
        prop_assert!(matched(&found, &r, 1e-7), "{:?} vs {:?}", found, r);
    }

    #[test]
    fn zpk_tf_ss_round_trip(z in roots(2, 1), p in roots(3, 2).prop_map(stable), k in 0.1f64..1e3) {
        prop_assume!(p.len() > z.len());
        let m = Zpk::new(z, p, k).unwrap();
        let tf = m.to_tf().unwrap();
        let ss = Ss::from_tf(&tf).unwrap();
        let back = ss.to_tf().unwrap();
        for w in [0.3, 7.0, 110.0, 2500.0] {
            let s = Complex64::new(0.0, w);
            let a = m.eval(s);
            prop_assert!((tf.eval(s) - a).norm() <= 1e-9 * a.norm(), "tf at {}", w);
            prop_assert!((ss.eval(s) - a).norm() <= 1e-9 * a.norm(), "ss at {}", w);
            prop_assert!((back.eval(s) - a).norm() <= 1e-7 * a.norm(), "ss->tf at {}", w);
        }
    }

    #[test]
    fn zoh_tf_agrees_with_zoh_state_space(z in roots(2, 1), p in roots(3, 2).prop_map(stable), ts in 1e-4f64..1e-2) {
        prop_assume!(p.len() > z.len());
        let zpk = Zpk::new(z, p, 1.0).unwrap();
        let tf = zpk.to_tf().unwrap();
        let dtf = c2d_zoh(&tf, ts).unwrap();
        let dss = Ss::from_tf(&tf).unwrap().c2d_zoh(ts).unwrap();
        let dz = c2d_zoh_zpk(&zpk, ts).unwrap();
        // The polynomial form is only as good as its evaluation allows: Horner's error bound is
        // ε·Σ|c_k| against |p(z)|, which explodes when fast sampling clusters the poles at z = 1
        // (and its roots recomputed from it carry ε^{1/k} errors when repeated). It is checked
        // against that bound; the ZPK and state-space forms against 1e-7 everywhere.
        let amp = |p: &Poly, z: Complex64| p.coeffs().iter().map(|c| c.abs()).sum::<f64>() / p.eval_complex(z).norm();
        let poles = zpk.poles();
        let separated = poles.iter().enumerate().all(|(i, a)| {
            poles.iter().skip(i + 1).all(|b| (a - b).norm() > 0.05 * a.norm())
        });
        for frac in [0.01, 0.2, 0.7] {
            let w = frac * std::f64::consts::PI / ts;
            let a = dss.freq_response(w);
            prop_assert!((dz.freq_response(w) - a).norm() <= 1e-7 * a.norm(), "zpk at {} rad/s", w);
            if separated {
                let z = Complex64::from_polar(1.0, w * ts);
                let bound = 1e-7 + 1e-13 * (amp(dtf.num(), z) + amp(dtf.den(), z));
                prop_assert!((dtf.freq_response(w) - a).norm() <= bound * a.norm(), "tf at {} rad/s", w);
            }
        }
        // the ZPK form keeps the static gain exactly, however fast the sampling
        let gc = tf.dc_gain().unwrap();
        let gd = dz.eval(Complex64::new(1.0, 0.0)).re;
        prop_assert!((gc - gd).abs() <= 1e-8 * gc.abs(), "{} vs {}", gc, gd);
        let gs = dss.eval(Complex64::new(1.0, 0.0)).re;
        prop_assert!((gc - gs).abs() <= 1e-8 * gc.abs(), "{} vs {}", gc, gs);
    }
}

#[test]
fn tf_of_a_pure_integrator_chain_round_trips() {
    let tf = Tf::from_descending(&[2.0], &[1.0, 0.0, 0.0, 0.0]).unwrap();
    let back = Ss::from_tf(&tf).unwrap().to_tf().unwrap().normalized();
    assert_eq!(back.den().degree(), 3);
    assert!((back.num().coeff(0) - 2.0).abs() < 1e-12);
    assert_eq!(back.num().degree(), 0);
}

/// Found by `zpk_tf_ss_round_trip` with 1000 and 20000 random cases (issue 24): zeros three
/// decades below the poles, and three decades above them. The state space's transfer function
/// lost the numerator's low (high) coefficients to 1e-7 when it read them on the poles' circle
/// only.
#[test]
fn ss_to_tf_keeps_zeros_decades_away_from_the_poles() {
    let c = Complex64::new;
    let cases = [
        (
            vec![
                c(3.1622776601683795, 0.0),
                c(0.158113883008419, 3.1583223394707516),
                c(0.158113883008419, -3.1583223394707516),
            ],
            vec![
                c(-656.2998061540419, 0.0),
                c(-349.4336341649766, 717.5627887366892),
                c(-349.4336341649766, -717.5627887366892),
                c(-44.042877822155226, 879.7557954660258),
                c(-44.042877822155226, -879.7557954660258),
            ],
        ),
        (
            vec![
                c(103.6184223160147, 0.0),
                c(538.9575523981393, 0.0),
                c(42.483563206710734, 848.6085104173159),
                c(42.483563206710734, -848.6085104173159),
            ],
            vec![
                c(-3.1622776601683795, 0.0),
                c(-3.1622776601683795, 0.0),
                c(-3.1622776601683795, 0.0),
                c(-0.158113883008419, 3.1583223394707516),
                c(-0.158113883008419, -3.1583223394707516),
            ],
        ),
    ];
    for (z, p) in cases {
        let m = Zpk::new(z, p, 0.1).unwrap();
        let back = Ss::from_tf(&m.to_tf().unwrap()).unwrap().to_tf().unwrap();
        for w in [0.3, 7.0, 110.0, 2500.0] {
            let s = Complex64::new(0.0, w);
            let a = m.eval(s);
            let e = (back.eval(s) - a).norm() / a.norm();
            assert!(e <= 1e-7, "ss->tf at {w} rad/s: {e:e}");
        }
    }
}

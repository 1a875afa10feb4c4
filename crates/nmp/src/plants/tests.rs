use super::*;
use crate::lti::{ZeroKind, c2d_zoh, classify_discrete_zeros};
use crate::poly::Poly;
use num_complex::Complex64;

/// Printed discretizations (2.42)-(2.57) at Tu = 400 µs: gain and zeros.
fn printed_discrete(case: usize) -> (f64, Vec<Poly>) {
    let d = |v: &[f64]| Poly::from_descending(v);
    match case {
        1 => (
            1.066e-12,
            vec![
                d(&[1.0, 15.29]),
                d(&[1.0, 1.470]),
                d(&[1.0, 0.2188]),
                d(&[1.0, 0.01472]),
            ],
        ),
        2 => (
            1.058e-10,
            vec![
                d(&[1.0, 6.060]),
                d(&[1.0, -0.9449]),
                d(&[1.0, 0.5230]),
                d(&[1.0, 0.03172]),
            ],
        ),
        3 => (
            9.150e-9,
            vec![
                d(&[1.0, 1.899]),
                d(&[1.0, 0.07898]),
                d(&[1.0, -1.992, 0.9938]),
            ],
        ),
        4 => (
            7.047e-11,
            vec![
                d(&[1.0, 3.156]),
                d(&[1.0, -0.8112]),
                d(&[1.0, -0.1285]),
                d(&[1.0, 0.1629]),
            ],
        ),
        5 => (
            -3.049e-9,
            vec![
                d(&[1.0, 1.892]),
                d(&[1.0, -1.081]),
                d(&[1.0, -0.9306]),
                d(&[1.0, 0.07880]),
            ],
        ),
        6 => (
            -7.227e-11,
            vec![
                d(&[1.0, 5.902]),
                d(&[1.0, -1.058]),
                d(&[1.0, 0.5101]),
                d(&[1.0, 0.03114]),
            ],
        ),
        7 => (
            9.034e-9,
            vec![
                d(&[1.0, 1.889]),
                d(&[1.0, 0.07867]),
                d(&[1.0, -2.010, 1.011]),
            ],
        ),
        8 => (
            2.213e-9,
            vec![
                d(&[1.0, 1.807]),
                d(&[1.0, -1.107]),
                d(&[1.0, -1.058]),
                d(&[1.0, 0.07617]),
            ],
        ),
        _ => unreachable!(),
    }
}

#[test]
fn zoh_of_the_eight_cases_matches_2_42_to_2_57() {
    let ts = 400e-6;
    for case in 1..=8 {
        let p = stage_case(case).unwrap();
        let d = c2d_zoh(p.tf(), ts).unwrap();
        let (gain, factors) = printed_discrete(case);
        let g = d.gain();
        assert!(
            (g - gain).abs() <= 0.05 * gain.abs(),
            "case {case}: gain {g:e} vs {gain:e}"
        );
        let zs = d.zeros().unwrap();
        assert_eq!(zs.len(), 4, "case {case}");
        let printed: Vec<Complex64> = factors.iter().flat_map(|f| f.roots().unwrap()).collect();
        for z in &printed {
            let nearest = zs
                .iter()
                .map(|w| (w - z).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest <= 0.02 * z.norm(),
                "case {case}: printed zero {z} not within 2 % ({nearest:e})"
            );
        }
        // the common denominator (2.43) within 0.1 % (coefficients of the monic polynomial)
        let a = &(&Poly::from_descending(&[1.0, -0.01832])
            * &Poly::from_descending(&[1.0, -1.967, 0.9677]))
            * &Poly::from_descending(&[1.0, -1.988, 0.9902]);
        let den = d.den().monic();
        for k in 0..=5 {
            let (x, y) = (den.coeff(k), a.coeff(k));
            assert!(
                (x - y).abs() <= 1e-3 * y.abs(),
                "case {case}: den coeff {k}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn intrinsic_and_discretization_zeros_are_told_apart() {
    let ts = 400e-6;
    let p = stage_case(8).unwrap();
    let d = c2d_zoh(p.tf(), ts).unwrap();
    let cls = classify_discrete_zeros(p.zpk().zeros(), &d.zeros().unwrap(), ts);
    let intrinsic: Vec<_> = cls
        .iter()
        .filter(|z| matches!(z.kind, ZeroKind::Intrinsic { .. }))
        .collect();
    assert_eq!(intrinsic.len(), 2);
    assert!(intrinsic.iter().all(|z| z.unstable && z.z[0] > 1.0));
    let disc: Vec<_> = cls
        .iter()
        .filter(|z| z.kind == ZeroKind::Discretization)
        .collect();
    assert_eq!(disc.len(), 2);
    // -1.807 is an unstable discretization zero, -0.07617 a stable one
    assert!(
        disc.iter()
            .any(|z| z.unstable && (z.z[0] + 1.807).abs() < 0.02)
    );
    assert!(
        disc.iter()
            .any(|z| !z.unstable && (z.z[0] + 0.07617).abs() < 0.002)
    );
}

#[test]
fn physical_model_reproduces_case_8() {
    let p = stage_physical(&StageParameters::default()).unwrap();
    let zs = p.zpk().zeros();
    for (z, want) in zs.iter().zip([140.0, 250.0]) {
        assert!((z.re - want).abs() <= 0.02 * want, "{z} vs {want}");
    }
    assert!((p.zpk().gain() - 470.0).abs() <= 0.01 * 470.0);
    // poles: the current loop exactly, the mechanics within 5 % of A(s)'s factors
    let a = stage_denominator().roots().unwrap();
    for pole in p.zpk().poles() {
        let nearest = a
            .iter()
            .map(|q| (q - pole).norm() / q.norm())
            .fold(f64::INFINITY, f64::min);
        assert!(nearest < 0.05, "pole {pole}: {nearest}");
    }
}

#[test]
fn gantry_has_the_unstable_zero_near_141() {
    let g = from_spec("gantry:lm=0.3").unwrap();
    let unstable = g.zpk().unstable_zeros();
    assert_eq!(unstable.len(), 1);
    assert!((unstable[0].re - 141.0).abs() < 1.0, "{}", unstable[0]);
    assert_eq!(g.order(), 5);
    assert!(g.tf().dc_gain().is_none());
    // below 0.1228 m the zeros are stable
    assert!(
        from_spec("gantry:lm=0.0")
            .unwrap()
            .zpk()
            .unstable_zeros()
            .is_empty()
    );
}

#[test]
fn ch6_is_6_30() {
    let p = from_spec("ch6").unwrap();
    let den = p.tf().den().monic();
    for (k, want) in [(3, 12.99), (2, 3.667e4), (1, 7.699e4)] {
        assert!((den.coeff(k) - want).abs() <= 1e-3 * want, "{k}");
    }
    assert_eq!(den.coeff(0), 0.0);
    let num = p.tf().num().scale(1.0 / den.leading());
    for (k, want) in [(2, 3.532), (1, 28.76), (0, 8.894e4)] {
        assert!((num.coeff(k) - want).abs() <= 1e-3 * want, "{k}");
    }
}

#[test]
fn spec_errors_are_typed() {
    assert!(matches!(
        from_spec("stage-case9"),
        Err(PlantError::UnknownPlant { .. })
    ));
    assert!(matches!(
        from_spec("nonsense"),
        Err(PlantError::UnknownPlant { .. })
    ));
    assert!(matches!(
        from_spec(""),
        Err(PlantError::UnknownPlant { .. })
    ));
    assert!(matches!(
        from_spec("gantry:foo=1"),
        Err(PlantError::UnknownParameter { .. })
    ));
    assert!(matches!(
        from_spec("gantry:lm=abc"),
        Err(PlantError::BadParameter { .. })
    ));
    assert!(matches!(
        from_spec("gantry:lm=nan"),
        Err(PlantError::BadParameter { .. })
    ));
    assert!(matches!(
        from_spec("gantry:lm"),
        Err(PlantError::BadParameter { .. })
    ));
    assert!(matches!(
        from_spec("ch6:lm=1"),
        Err(PlantError::UnknownParameter { .. })
    ));
    assert!(matches!(
        from_spec("missing-file.toml"),
        Err(PlantError::File { .. })
    ));
    assert!(matches!(
        from_spec("stage-physical:current_pole=-1"),
        Err(PlantError::BadParameter { .. })
    ));
}

#[test]
fn plant_files() {
    let ok = from_toml_str("num = [470.0, -183300.0, 16450000.0]\nden = [1.0, 2.0, 3.0, 4.0]\n[units]\ninput = \"A\"\noutput = \"m\"\n", "a.toml").unwrap();
    assert_eq!(ok.units().input, "A");
    assert_eq!(ok.order(), 3);
    let z = from_toml_str("zeros = [250.0, 140.0]\npoles = [-1e4, [-41.5, 19.44], [-41.5, -19.44], [-12.5, 104.1], [-12.5, -104.1]]\ngain = 470.0\nname = \"zpk\"\n", "b.toml").unwrap();
    assert_eq!(z.name(), "zpk");
    assert_eq!(z.zpk().unstable_zeros().len(), 2);
    let bad = [
        ("num = [1.0]\nden = [1.0, nan]\n", "not finite"),
        ("num = [1.0, 2.0, 3.0]\nden = [1.0, 1.0]\n", "improper"),
        ("num = []\nden = [1.0, 1.0]\n", "empty"),
        ("num = [0.0]\nden = [1.0, 1.0]\n", "empty or all zero"),
        ("num = [1.0, 1.0]\nden = [1.0, 3.0, 2.0]\n", "irreducible"),
        ("num = [1.0\n", "malformed TOML"),
        ("nmu = [1.0]\nden = [1.0, 1.0]\n", "malformed TOML"),
        (
            "zeros = [[1.0, 2.0]]\npoles = [-1.0, -2.0]\ngain = 1.0\n",
            "conjugat",
        ),
        ("poles = [-1.0]\ngain = 0.0\n", "gain is zero"),
        ("poles = [-1.0]\ngain = inf\n", "not finite"),
        ("den = [1.0, 1.0]\n", "num missing"),
        ("name = \"x\"\n", "no model"),
        ("num = [1.0]\nden = [1.0, 1.0]\ngain = 2.0\n", "not both"),
        ("num = [1.0]\nden = [2.0]\n", "at least one pole"),
    ];
    for (text, needle) in bad {
        let e = from_toml_str(text, "bad.toml").unwrap_err().to_string();
        assert!(e.contains(needle), "{text:?}: {e}");
    }
}

#[test]
fn example_plant_files_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let case8 = from_spec(dir.join("stage-case8.toml").to_str().unwrap()).unwrap();
    let builtin = stage_case(8).unwrap();
    for (a, b) in case8
        .tf()
        .den()
        .coeffs()
        .iter()
        .zip(builtin.tf().den().coeffs())
    {
        assert!((a - b).abs() <= 1e-9 * b.abs());
    }
    let gantry_file = from_spec(dir.join("gantry-tf.toml").to_str().unwrap()).unwrap();
    let g = gantry(0.3).unwrap();
    for (a, b) in gantry_file.zpk().zeros().iter().zip(g.zpk().zeros()) {
        assert!((a - b).norm() <= 1e-6 * b.norm(), "{a} vs {b}");
    }
}

/// A plant file's `[uncertainty]` is read, read between its points linearly in `log f`, and
/// refused with the reason where it is not a bound.
#[test]
fn a_plant_files_uncertainty_is_read_and_checked() {
    let base = "poles = [0.0, -10.0]\ngain = 1.0\n";
    let p = from_toml_str(
        &format!("{base}[uncertainty]\nhz = [10.0, 100.0]\nrelative = [0.1, 0.3]\n"),
        "u.toml",
    )
    .unwrap();
    let w = p.uncertainty().unwrap();
    assert_eq!(w.at(1.0), 0.1);
    assert!((w.at(10f64.powf(1.5)) - 0.2).abs() < 1e-12);
    assert_eq!(w.at(1e4), 0.3);
    assert!(
        from_toml_str(base, "u.toml")
            .unwrap()
            .uncertainty()
            .is_none()
    );
    for (table, needle) in [
        ("hz = [10.0, 5.0]\nrelative = [0.1, 0.1]\n", "increase"),
        ("hz = [10.0]\nrelative = [0.1, 0.1]\n", "one length"),
        ("hz = [10.0]\nrelative = [-0.1]\n", "bound >= 0"),
        ("hz = [0.0]\nrelative = [0.1]\n", "positive frequency"),
    ] {
        let e = from_toml_str(&format!("{base}[uncertainty]\n{table}"), "u.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[uncertainty]") && e.contains(needle), "{e}");
    }
}

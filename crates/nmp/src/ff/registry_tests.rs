//! The method registry: every method has one entry, its settings and its delay policy.

use super::*;

/// A plant file's `delay = 1e6` (seconds) ran 55 s and ended in a failed allocation: the
/// delay in samples and the window together are checked against the sample budget first,
/// the refusal naming the samples and the budget, for every method.
#[test]
fn a_delay_beyond_the_sample_budget_is_refused_before_the_design() {
    let r = crate::traj::default_step();
    for delay in [1e6, 1e300] {
        let plant = crate::plants::from_spec("stage-case8")
            .unwrap()
            .with_delay(delay)
            .unwrap();
        let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
        for method in Method::ALL {
            let e = design(method, &p).unwrap_err();
            assert!(
                matches!(
                    e,
                    FfError::DelayBeyondBudget {
                        budget: DEFAULT_SAMPLE_BUDGET,
                        ..
                    }
                ),
                "{method:?}: {e}"
            );
        }
        let text = p.check_delay().unwrap_err().to_string();
        assert!(
            text.contains("input delay") && text.contains("50000000 samples"),
            "{text}"
        );
    }
    // 300 whole samples: within the default budget, beyond a budget of the window alone
    let plant = crate::plants::from_spec("stage-case8")
        .unwrap()
        .with_delay(300.0 * 400e-6)
        .unwrap();
    let p = Problem::new(&plant, &r, 400e-6, None).unwrap();
    assert!(p.check_delay().is_ok());
    let p = p
        .clone()
        .with_sample_budget(p.table_samples().ceil() as usize + 10);
    let e = p.check_delay().unwrap_err();
    assert!(
        matches!(e, FfError::DelayBeyondBudget { samples, .. } if (samples - 300.0).abs() < 1e-6),
        "{e}"
    );
    // a plant without a delay is not concerned
    let free = crate::plants::from_spec("stage-case8").unwrap();
    let q = Problem::new(&free, &r, 400e-6, None)
        .unwrap()
        .with_sample_budget(1);
    assert!(q.check_delay().is_ok());
}

#[test]
fn a_design_that_breaks_the_table_invariants_is_an_internal_error() {
    let d = || Diagnostics::single_rate(0.0, 0);
    let ok = Feedforward::new(
        Method::Npzi,
        1e-3,
        -2,
        vec![1.0, 2.0],
        2.0,
        vec![0.0, 1.0],
        d(),
    );
    assert_eq!(ok.unwrap().time(1), -1e-3);
    for (u, y, fin) in [
        (vec![], vec![], 0.0),
        (vec![1.0], vec![0.0, 0.0], 0.0),
        (vec![1.0, f64::NAN], vec![0.0, 0.0], 0.0),
        (vec![1.0], vec![0.0], f64::INFINITY),
    ] {
        let e = Feedforward::new(Method::Npzi, 1e-3, 0, u, fin, y, d()).unwrap_err();
        assert!(
            matches!(e, FfError::Internal(ref m) if m.starts_with("npzi: ")),
            "{e}"
        );
    }
    let e = Feedforward::new(
        Method::Pptc,
        1e-3,
        0,
        vec![1.0],
        0.0,
        vec![0.0],
        Diagnostics::frames(0, 0.0, 0),
    );
    assert!(e.is_err());
}

#[test]
fn the_registry_names_every_method_once_and_parses_back() {
    assert_eq!(Method::ALL.len(), METHODS.len());
    for (i, info) in METHODS.iter().enumerate() {
        assert_eq!(Method::parse(info.name).unwrap(), info.method);
        assert_eq!(info.method.info().name, info.name);
        assert!(
            METHODS[i + 1..]
                .iter()
                .all(|o| o.method != info.method && o.name != info.name),
            "{} twice",
            info.name
        );
        // the flags agree with what the designs do
        assert_eq!(info.method.finite_preactuation(), info.finite_preactuation);
    }
    assert!(
        Method::parse("nope")
            .unwrap_err()
            .to_string()
            .contains("pptc-modal")
    );
}

#[test]
fn the_frames_refusal_advises_by_where_the_modes_lie() {
    let refusal = |slowest, fastest| {
        FfError::IllConditionedFrames {
            order: 5,
            frame_samples: 5,
            condition: f64::INFINITY,
            frame_error: None,
            tried: "CCF 5 samples".into(),
            slowest_mode_of_nyquist: slowest,
            fastest_mode_of_nyquist: fastest,
        }
        .to_string()
    };
    // every mode above the Nyquist frequency: the period is too long
    let e = refusal(15.0, 3e3);
    assert!(e.contains("use a shorter sampling period"), "{e}");
    assert!(!e.contains("longer sampling period"), "{e}");
    // some above it, none far below: shorter too
    let e = refusal(0.1, 3.0);
    assert!(e.contains("use a shorter sampling period"), "{e}");
    assert!(!e.contains("longer sampling period"), "{e}");
    // every mode below it, the slowest far below: longer
    let e = refusal(2e-4, 0.3);
    assert!(e.contains("use a longer sampling period"), "{e}");
    assert!(!e.contains("shorter"), "{e}");
    // far below and above: neither period alone
    let e = refusal(2e-4, 3.0);
    assert!(!e.contains("use a longer sampling period"), "{e}");
    assert!(!e.contains("use a shorter sampling period"), "{e}");
    assert!(e.contains("longer frames"), "{e}");
    // only integrators: no mode to place
    let e = refusal(f64::INFINITY, 0.0);
    assert!(e.contains("every pole at the origin"), "{e}");
}

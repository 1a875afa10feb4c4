//! The requests' keys, defaults and records.

use super::*;

/// A request read from nothing is its default: the flattened groups keep their own
/// defaults (the sampling period, the reference, the phase margin, the limits).
#[test]
fn an_empty_request_is_the_default() {
    let r: RobustRequest = serde_json::from_str("{}").unwrap();
    assert_eq!(r.setup.ts, DEFAULT_TS);
    assert!(r.setup.plant.is_none());
    assert_eq!(r.samples, 500);
    assert_eq!(r.distribution, "uniform");
    assert_eq!(r.feedback_settings.phase_margin, DEFAULT_PHASE_MARGIN_DEG);
    assert_eq!(r.limits, Limits::default());
    let s: SimulateRequest = serde_json::from_str("{}").unwrap();
    assert!(s.feedback);
    assert_eq!(s.design.window.max_samples, DEFAULT_SAMPLE_BUDGET as f64);
    assert!(
        matches!(s.design.setup.traj, TrajSource::Spec(ref t) if t == crate::traj::DEFAULT_STEP_SPEC)
    );
}

/// The keys are flat: a limit and a plant sit beside the study's own keys.
#[test]
fn keys_are_flat() {
    let r: SimulateRequest = serde_json::from_str(
        r#"{"plant": "stage-case6", "method": "mintime", "umax": 120, "ts": 0.001, "wrong_error": true}"#,
    )
    .unwrap();
    assert!(matches!(r.design.setup.plant, Some(PlantSource::Spec(ref p)) if p == "stage-case6"));
    assert_eq!(r.design.method, "mintime");
    assert_eq!(r.design.limits.umax, Some(120.0));
    assert_eq!(r.design.setup.ts, 0.001);
    assert!(r.wrong_error);
    let v = serde_json::to_value(SimulateRequest::default()).unwrap();
    for key in [
        "plant",
        "traj",
        "ts",
        "method",
        "umax",
        "objective",
        "until",
        "controller",
    ] {
        assert!(v.get(key).is_some(), "no key {key}");
    }
}

/// A count below one is refused in the study's words.
#[test]
fn a_negative_sample_count_is_refused_in_words() {
    let e = serde_json::from_str::<RobustRequest>(r#"{"samples": -1}"#).unwrap_err();
    assert!(e.to_string().contains("needs at least one sample"), "{e}");
}

/// The studies with a default plant take it; the others say one is needed.
#[test]
fn the_default_plant_is_the_studys() {
    let setup = Setup::default();
    assert_eq!(
        setup.resolve(Some(DEFAULT_PLANT)).unwrap().plant.name(),
        "stage-case8"
    );
    let e = setup.resolve(None).unwrap_err().to_string();
    assert!(e.contains("no plant given"), "{e}");
}

/// The simulate record carries the feedback's summary, the comparison's its sections.
#[test]
fn simulate_and_compare_records_keep_their_keys() {
    let sim = SimulateRequest {
        design: DesignRequest {
            setup: Setup::on("stage-case8"),
            method: "zpetc".into(),
            ..Default::default()
        },
        ..Default::default()
    }
    .run()
    .unwrap();
    let v = serde_json::to_value(&sim.report).unwrap();
    for key in [
        "method",
        "max_error_samples",
        "feedback",
        "plant",
        "traj",
        "notes",
    ] {
        assert!(v.get(key).is_some(), "simulate: no key {key}");
    }
    assert!(v["feedback"].get("margins_met").is_some());
    assert!(v["feedback"].get("sections").is_none());
    let fb = FeedbackRecord::with_sections(sim.feedback.as_ref().unwrap());
    let f = serde_json::to_value(&fb).unwrap();
    assert!(f.get("sections").is_some() && f.get("margins_met").is_none());
}

//! A control step allocates nothing: a counting global allocator watches the blocks step.

use nmp_rt::{
    Biquad, Chamber, Nominal, SmithPredictor, StateSpace, TablePlayback, TwoDof, WaveCancellation,
    WaveChamber, pid,
};
mod counting;

use counting::ALLOCATIONS;
use std::sync::atomic::Ordering;

#[test]
fn control_steps_allocate_nothing() {
    // everything built first (on the stack: the blocks hold their state inline)
    let ff: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.01).sin()).collect();
    let yn: Vec<f64> = ff.iter().map(|v| 0.1 * v).collect();
    let ts = 1e-4;
    let sections = [
        pid::pid(2.0, 30.0, 0.01, 1e-3, ts).unwrap(),
        pid::lead(40.0, 9.0, ts).unwrap(),
        pid::notch(300.0, 0.02, 0.5, ts).unwrap(),
    ];
    let mut c = TwoDof::<3, 4>::new(
        TablePlayback::new(&ff, 0, 0.0, 0),
        Nominal::Table(TablePlayback::new(&yn, 0, 0.0, 0)),
        sections,
    );
    let mut plant =
        StateSpace::<8>::new(&[0.9, 0.1, 0.0, 0.95], &[0.0, 0.1], &[1.0, 0.0], 0.0).unwrap();
    let model = [Biquad::new(0.0, 0.1, 0.0, -1.0, 0.0)];
    let mut smith = SmithPredictor::<256, 1>::new(
        model,
        20.5,
        0.4,
        Some(Biquad::new(0.99, -0.99, 0.0, -0.98, 0.0)),
    )
    .unwrap();
    let ch = Chamber {
        c0: 343.4,
        length: 2.2,
        position: 0.5,
        k1: 0.92,
        k2: 0.92,
    };
    let mut wave = WaveChamber::<512>::new(ch, ts, 5).unwrap();
    let mut wcf = WaveCancellation::<512>::new(ch, ts, 3).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut acc = 0.0;
    for _ in 0..2000 {
        let y = plant.output();
        let u = c.step(y);
        plant.advance(u);
        acc += smith.step(u) + wave.step(wcf.step(u));
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "a control step allocated");
    // and the counter does see an allocation
    let v = std::hint::black_box(vec![acc; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > after, "{}", v.len());
}

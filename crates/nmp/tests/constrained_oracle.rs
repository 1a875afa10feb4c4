//! `mintime` and `optmrff` against an independent formulation: a plain linear program in the
//! sample inputs on the exact ZOH of a **modal** realization (block-diagonal, one block per
//! mode of (6.12)), solved by a simplex method (`microlp`), not by the interior-point solver
//! of the production code. The oracle computes the least peak input `t*(k)` that takes the
//! modal state from rest to the state that PPTC's own table reaches at the window's end
//! (simulated in the modal realization: no CCF state, no stable inversion involved), so a
//! window is feasible exactly when `t*(k) ≤ u_max` (and PPTC's fixed inputs after the window
//! are within the bound). The production minimal frame count must be the oracle's, on the
//! library's plants and on random stage-like plants, and feasibility must be monotone in the
//! bound and in the window length.

use microlp::{ComparisonOp, OptimizationDirection};
use nalgebra::{DMatrix, DVector};
use nmp::ff::optimal::Constraints;
use nmp::ff::{FfError, Method, Problem, design};
use nmp::lti::c2d::zoh_matrices;
use nmp::plants::{Plant, Units, from_spec};
use nmp::traj::default_step;
use nmp::{Tf, Zpk};
use num_complex::Complex64;
use proptest::prelude::*;

#[path = "common/prop.rs"]
mod propcfg;

const TS: f64 = 400e-6;

/// The exact ZOH `(Φ, Γ)` of the block-diagonal modal realization of `plant`.
fn modal_zoh(plant: &Plant) -> (DMatrix<f64>, DVector<f64>) {
    let zpk = plant.zpk();
    let modes = nmp::ff::modal::modes(zpk.zeros(), zpk.poles(), zpk.gain()).unwrap();
    let (a, b, _) = nmp::ff::modal::block_diagonal(&modes);
    zoh_matrices(&a, &b, TS)
}

/// The modal state after the inputs `u` from rest.
fn drive(phi: &DMatrix<f64>, gamma: &DVector<f64>, u: &[f64]) -> DVector<f64> {
    let mut x = DVector::zeros(phi.nrows());
    for uk in u {
        x = phi * &x + gamma * *uk;
    }
    x
}

/// The least peak input that takes the modal model from rest to `x_end` in `samples` samples,
/// by the simplex method, in units of `scale`. The end-state rows are made orthonormal by a QR
/// factorization of the reachability matrix (`Rᵀ = Q R̂`, so `R u = x` reads
/// `Qᵀ u = R̂⁻ᵀ x`): with the raw rows the simplex method's absolute tolerance lets a window
/// whose reachability matrix has a condition number of 1e13 "reach" the state with a tenth of
/// the input it needs.
fn least_peak(
    phi: &DMatrix<f64>,
    gamma: &DVector<f64>,
    x_end: &DVector<f64>,
    samples: usize,
    scale: f64,
) -> f64 {
    let n = phi.nrows();
    // row j of Rᵀ: (Φ^{N-1-j} Γ)ᵀ
    let mut rt = DMatrix::zeros(samples, n);
    let mut col = gamma.clone();
    for j in (0..samples).rev() {
        rt.row_mut(j).copy_from(&col.transpose());
        col = phi * &col;
    }
    let qr = rt.qr();
    let (q, r) = (qr.q(), qr.r());
    let rhs = r
        .transpose()
        .solve_lower_triangular(x_end)
        .expect("a controllable window");
    let mut lp = microlp::Problem::new(OptimizationDirection::Minimize);
    let u: Vec<_> = (0..samples)
        .map(|_| lp.add_var(0.0, (f64::NEG_INFINITY, f64::INFINITY)))
        .collect();
    let t = lp.add_var(1.0, (0.0, f64::INFINITY));
    for &uj in &u {
        lp.add_constraint([(uj, 1.0), (t, -1.0)], ComparisonOp::Le, 0.0);
        lp.add_constraint([(uj, -1.0), (t, -1.0)], ComparisonOp::Le, 0.0);
    }
    for i in 0..n {
        let row: Vec<_> = u
            .iter()
            .enumerate()
            .map(|(j, v)| (*v, q[(j, i)]))
            .filter(|(_, a)| a.abs() > 1e-15)
            .collect();
        lp.add_constraint(row, ComparisonOp::Eq, rhs[i] / scale);
    }
    let sol = lp
        .solve()
        .expect("the least-peak LP has a solution")
        .into_solution()
        .expect("solved to the end");
    sol.var_value(t) * scale
}

/// What the oracle knows of a plant and a move: the modal model, PPTC's table, its peak.
struct Oracle {
    phi: DMatrix<f64>,
    gamma: DVector<f64>,
    pptc: nmp::ff::Feedforward,
    n: usize,
}

impl Oracle {
    fn new(p: &Problem) -> Oracle {
        let (phi, gamma) = modal_zoh(p.plant());
        let pptc = design(Method::Pptc, p).unwrap();
        Oracle {
            phi,
            gamma,
            // samples per frame: the plant's order, or the longer frames of a plant whose
            // n-sample lift is ill-conditioned
            n: pptc.frame_samples(),
            pptc,
        }
    }

    /// Whether one frame of the oracle's realization reaches every state numerically.
    fn reaches(&self) -> bool {
        let k = self.phi.nrows();
        let mut r = DMatrix::zeros(k, self.n);
        let mut col = self.gamma.clone();
        for j in 0..self.n {
            r.set_column(j, &col);
            col = &self.phi * &col;
        }
        let rows: Vec<f64> = (0..k).map(|i| r.row(i).norm()).collect();
        let r = DMatrix::from_fn(k, self.n, |i, j| r[(i, j)] / rows[i]);
        let sv = r.singular_values();
        sv.min() > 1e-12 * sv.max()
    }

    fn peak(&self) -> f64 {
        self.pptc.u().iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// PPTC's inputs before sample `k` and from it on.
    fn split(&self, k: i64) -> (&[f64], &[f64]) {
        let at = (k - self.pptc.k0()).clamp(0, self.pptc.u().len() as i64) as usize;
        self.pptc.u().split_at(at)
    }

    /// `t*(frames)` for the mintime window `[-frames T_r, 0]`.
    fn mintime_peak(&self, frames: usize) -> f64 {
        let (before, _) = self.split(0);
        let x0 = drive(&self.phi, &self.gamma, before);
        least_peak(&self.phi, &self.gamma, &x0, frames * self.n, self.peak())
    }

    /// The peak of PPTC's fixed inputs from sample `k` on.
    fn fixed_peak(&self, k: i64) -> f64 {
        self.split(k).1.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// The oracle's minimal mintime frame count for the bound `umax` (None: not within `cap`),
    /// or `Err` when `umax` lies within `band` (relative) of a `t*`, where the answer hangs on
    /// rounding.
    fn mintime_frames(&self, umax: f64, cap: usize, band: f64) -> Result<Option<usize>, ()> {
        if self.fixed_peak(0) > umax * (1.0 + band) {
            return Ok(None);
        }
        if self.fixed_peak(0) > umax * (1.0 - band) {
            return Err(());
        }
        // no preactuation is needed where PPTC has none
        if self.split(0).0.iter().all(|u| *u == 0.0) {
            return Ok(Some(0));
        }
        for k in 1..=cap {
            let t = self.mintime_peak(k);
            if (t - umax).abs() <= band * umax {
                return Err(());
            }
            if t < umax {
                return Ok(Some(k));
            }
        }
        Ok(None)
    }
}

fn problem<'a>(plant: &'a Plant, r: &'a nmp::traj::PiecewisePolynomial) -> Problem<'a> {
    Problem::new(plant, r, TS, None).unwrap()
}

fn with_bound<'a>(p: &Problem<'a>, umax: f64, pre: Option<f64>) -> Problem<'a> {
    p.clone()
        .with_constraints(Constraints {
            umax: Some(umax),
            umin: Some(-umax),
            ..Default::default()
        })
        .unwrap()
        .with_preactuation(pre)
        .unwrap()
}

/// The production minimal frame count (None: proven infeasible).
fn production_frames(p: &Problem) -> Option<usize> {
    match design(Method::Mintime, p) {
        Ok(ff) => {
            Some((ff.preactuation_time() / (ff.frame_samples() as f64 * p.ts())).round() as usize)
        }
        Err(FfError::Infeasible(_)) => None,
        Err(e) => panic!("mintime on {}: {e}", p.plant().name()),
    }
}

#[test]
fn gantry_minimal_preactuation_is_the_plain_lps() {
    let plant = from_spec("gantry:lm=0.3").unwrap();
    let r = default_step();
    let p = problem(&plant, &r);
    let oracle = Oracle::new(&p);
    let peak = oracle.peak();
    // the figures of the issue: t*(8) = 5.83e-6 and t*(7) = 1.167e-5 against the bound 1.0946e-5
    let t8 = oracle.mintime_peak(8);
    let t7 = oracle.mintime_peak(7);
    assert!((t8 / 5.83e-6 - 1.0).abs() < 2e-3, "t*(8) = {t8:e}");
    assert!((t7 / 1.167e-5 - 1.0).abs() < 2e-3, "t*(7) = {t7:e}");
    assert!(
        (peak / 1.0946e-5 - 1.0).abs() < 1e-3,
        "PPTC's peak {peak:e}"
    );
    // the default bound (PPTC's peak) and 1.1 x that peak
    let ff = design(Method::Mintime, &p).unwrap();
    assert_eq!(
        (ff.preactuation_time() / 2e-3).round(),
        8.0,
        "{:?}",
        ff.notes()
    );
    assert!(ff.notes()[0].contains("7 frames") && ff.notes()[0].contains("infeasible"));
    assert_eq!(
        production_frames(&with_bound(&p, 1.1 * peak, None)),
        Some(7)
    );
    // (at 1.0 the bound is the fixed part's own peak: the oracle calls that the edge)
    for factor in [0.6, 1.1, 1.5, 3.0] {
        let u = factor * peak;
        let want = oracle.mintime_frames(u, 40, 1e-4).expect("not at the edge");
        assert_eq!(
            production_frames(&with_bound(&p, u, None)),
            want,
            "bound {factor} x peak"
        );
    }
}

#[test]
fn optmrff_on_the_gantry_is_feasible_and_beats_zpetc_and_zmetc() {
    use nmp::sim::{SimOptions, metrics, simulate};
    let plant = from_spec("gantry:lm=0.3").unwrap();
    let r = default_step();
    let p = problem(&plant, &r);
    let run = |m| {
        let ff = design(m, &p).unwrap();
        let tr = simulate(&p, &ff, &SimOptions::default()).unwrap();
        (metrics(&p, &tr), ff)
    };
    let (opt, ff) = run(Method::Optmrff);
    let (zpetc, zff) = run(Method::Zpetc);
    let (zmetc, _) = run(Method::Zmetc);
    let zpetc_peak = zff.u().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(opt.max_abs_input <= zpetc_peak * (1.0 + 1e-6));
    assert_eq!(ff.preactuation_time(), 0.0);
    assert!(
        opt.max_error_samples < zpetc.max_error_samples,
        "{:e} vs ZPETC {:e}",
        opt.max_error_samples,
        zpetc.max_error_samples
    );
    assert!(
        opt.undershoot < zmetc.undershoot,
        "{:e} vs ZMETC {:e}",
        opt.undershoot,
        zmetc.undershoot
    );
    // the oracle: the least peak that reaches PPTC's state at the end of the move from rest
    let oracle = Oracle::new(&p);
    let frames = 25;
    let k_end = (frames * 5) as i64;
    let n_s = frames * 5;
    let t = least_peak(
        &oracle.phi,
        &oracle.gamma,
        &x_end_from_rest(&oracle, k_end),
        n_s,
        oracle.peak(),
    );
    assert!((t / 9.05e-6 - 1.0).abs() < 5e-3, "least peak {t:e}");
    // feasible exactly above it
    let below = with_bound(&p, 0.99 * t, None);
    assert!(matches!(
        design(Method::Optmrff, &below),
        Err(FfError::Infeasible(_))
    ));
    let above = with_bound(&p, 1.01 * t, None);
    assert!(design(Method::Optmrff, &above).is_ok());
}

/// PPTC's modal state at sample `k` (from its whole table): the state optmrff's window must
/// reach from rest.
fn x_end_from_rest(o: &Oracle, k: i64) -> DVector<f64> {
    drive(&o.phi, &o.gamma, o.split(k).0)
}

#[test]
fn unit_invariance_of_the_gantry() {
    let r = default_step();
    let base = from_spec("gantry:lm=0.3").unwrap();
    let tf = base.tf();
    let run = |factor: f64| {
        let scaled = Tf::new(tf.num().scale(factor), tf.den().clone()).unwrap();
        let plant = Plant::new("scaled", "gantry x factor", Units::default(), scaled).unwrap();
        let p = problem(&plant, &r);
        let peak = {
            let ff = design(Method::Pptc, &p).unwrap();
            ff.u().iter().fold(0.0f64, |m, v| m.max(v.abs()))
        };
        let mut out = Vec::new();
        for (m, bound) in [(Method::Mintime, peak), (Method::Optmrff, 2.46 * peak)] {
            let q = with_bound(&p, bound, None);
            let ff = design(m, &q).unwrap();
            let tr = nmp::sim::simulate(&q, &ff, &nmp::sim::SimOptions::default()).unwrap();
            let met = nmp::sim::metrics(&q, &tr);
            out.push((
                ff.preactuation_time(),
                met.max_error_samples,
                met.max_abs_input / bound,
            ));
        }
        out
    };
    let nominal = run(1.0);
    for factor in [1e6, 1e-6] {
        let scaled = run(factor);
        for ((t0, e0, u0), (t1, e1, u1)) in nominal.iter().zip(&scaled) {
            assert_eq!(t0, t1, "frames change with the gain x {factor}");
            assert!(
                (e0 - e1).abs() <= 1e-6 * e0,
                "error {e0:e} vs {e1:e} at x {factor}"
            );
            assert!(
                (u0 - u1).abs() <= 1e-6,
                "relative peak {u0} vs {u1} at x {factor}"
            );
        }
    }
}

#[test]
fn library_plants_agree_with_the_oracle() {
    let r = default_step();
    let mut compared = 0;
    for spec in [
        "stage-case1",
        "stage-case2",
        "stage-case4",
        "stage-case6",
        "stage-case8",
        "gantry:lm=0.3",
        "gantry:lm=0.1",
    ] {
        let plant = from_spec(spec).unwrap();
        let p = problem(&plant, &r);
        let oracle = Oracle::new(&p);
        for factor in [0.8, 1.0, 1.3, 2.0] {
            let u = factor * oracle.peak();
            let Ok(want) = oracle.mintime_frames(u, 48, 1e-4) else {
                continue;
            };
            let got = production_frames(&with_bound(&p, u, None));
            assert_eq!(got, want, "{spec} with {factor} x PPTC's peak");
            eprintln!("{spec} at {factor} x PPTC's peak: {got:?} frames");
            compared += 1;
        }
    }
    assert!(
        compared >= 20,
        "only {compared} comparisons away from the edge"
    );
}

#[test]
fn an_input_after_the_window_beyond_the_bound_is_refused_at_once_naming_its_peak() {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = with_bound(&problem(&plant, &r), 1e-300, None);
    let e = design(Method::Mintime, &p).unwrap_err();
    let FfError::Infeasible(why) = e else {
        panic!("{e}")
    };
    assert!(
        why.contains("after the window") && why.contains("9.7188e1"),
        "{why}"
    );
    let e = design(Method::Optmrff, &p).unwrap_err();
    assert!(matches!(e, FfError::Infeasible(_)), "{e}");
}

/// A stage-like plant: `k` integrators, a viscous pole, lightly damped modes, unstable zeros.
#[derive(Debug, Clone)]
struct Stage {
    integrators: usize,
    viscous: Option<f64>,
    modes: Vec<(f64, f64)>,
    unstable: Vec<f64>,
    /// A pair of unstable complex zeros `(modulus, damping)`.
    unstable_pair: Option<(f64, f64)>,
    stable_zero: Option<f64>,
}

fn stage() -> impl Strategy<Value = Stage> {
    (
        0usize..3,
        prop::option::of(1.0f64..2.5),
        prop::collection::vec((1.5f64..3.0, 0.005f64..0.1), 0..5),
        prop::collection::vec(2.0f64..3.3, 0..3),
        prop::option::of((2.0f64..3.3, 0.3f64..0.9)),
        prop::option::of(2.0f64..3.5),
    )
        .prop_map(
            |(integrators, viscous, modes, unstable, pair, stable_zero)| Stage {
                integrators,
                viscous: viscous.map(|m| 10f64.powf(m)),
                modes: modes.into_iter().map(|(m, z)| (10f64.powf(m), z)).collect(),
                unstable: unstable.into_iter().map(|m| 10f64.powf(m)).collect(),
                unstable_pair: pair.map(|(m, z)| (10f64.powf(m), z)),
                stable_zero: stable_zero.map(|m| 10f64.powf(m)),
            },
        )
}

fn zeros_count(s: &Stage) -> usize {
    s.unstable.len() + 2 * s.unstable_pair.iter().count() + s.stable_zero.iter().count()
}

fn stage_plant(s: &Stage) -> Option<Plant> {
    let mut poles = vec![Complex64::new(0.0, 0.0); s.integrators];
    if let Some(v) = s.viscous {
        poles.push(Complex64::new(-v, 0.0));
    }
    for &(w, z) in &s.modes {
        let re = -z * w;
        let im = w * (1.0 - z * z).sqrt();
        poles.push(Complex64::new(re, im));
        poles.push(Complex64::new(re, -im));
    }
    // keep the order at least two and the plant strictly proper
    while poles.len() < zeros_count(s) + 1 || poles.len() < 2 {
        poles.push(Complex64::new(-2000.0 - 500.0 * poles.len() as f64, 0.0));
    }
    let mut zeros: Vec<Complex64> = s.unstable.iter().map(|z| Complex64::new(*z, 0.0)).collect();
    if let Some((w, z)) = s.unstable_pair {
        let im = w * (1.0 - z * z).sqrt();
        zeros.push(Complex64::new(z * w, im));
        zeros.push(Complex64::new(z * w, -im));
    }
    if let Some(z) = s.stable_zero {
        zeros.push(Complex64::new(-z, 0.0));
    }
    let zpk = Zpk::new(zeros, poles, 1.0).ok()?;
    Plant::from_zpk("random stage", "random stage", Units::default(), zpk).ok()
}

/// What [`stage_case`] found.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// The values make no plant, or no problem at the test's sampling period.
    NoPlant,
    /// PPTC refuses the plant (its lifts are singular or ill-conditioned): not this test's
    /// subject (pptc_properties, long_frames).
    PptcRefused,
    /// The oracle's modal realization cannot reach every state in a frame (close modes make
    /// its partial fractions cancel): nothing to compare with.
    Unreachable,
    /// Checked against the oracle: the production minimal frame counts at the two bounds, the
    /// worst frame error from t = 0 of those designs' nominal outputs and of PPTC's, relative to
    /// the move.
    Checked {
        frames: [Option<usize>; 2],
        frame_error: f64,
        pptc_frame_error: f64,
    },
}

/// The frame error of a design from `t = 0` on: the largest `|r - y|` of its nominal output
/// (the design model's) at the frames, relative to the move.
fn frame_error_from_t0(p: &Problem, ff: &nmp::ff::Feedforward) -> f64 {
    let n = ff.frame_samples() as i64;
    let h = p.move_height();
    ff.y_nominal()
        .iter()
        .enumerate()
        .map(|(i, y)| (ff.k0() + i as i64, y))
        .filter(|(k, _)| *k >= 0 && k % n == 0)
        .map(|(k, y)| (p.reference().eval(k as f64 * p.ts(), 0) - y).abs() / h)
        .fold(0.0, f64::max)
}

/// The property below on one stage-like plant and the two bounds `f1`, `f2` (times the peak
/// of PPTC's input after t = 0), so that a case proptest finds is written out as a named test
/// with its plant: the production minimal frame count is the oracle's, and it falls (weakly)
/// as the bound grows; a fixed window one frame longer than a feasible one is feasible, one
/// frame shorter than the minimum is infeasible; optmrff is feasible exactly above the least
/// peak input that reaches PPTC's state at the end of the move.
fn stage_case(s: &Stage, f1: f64, f2: f64) -> Result<Outcome, TestCaseError> {
    let Some(plant) = stage_plant(s) else {
        return Ok(Outcome::NoPlant);
    };
    // the step has the n - 1 continuous derivatives the multirate inverse needs (2.28)
    let degree = (2 * plant.order() - 1).max(15);
    let r = nmp::traj::from_spec(&format!("step:degree={degree}")).unwrap();
    let p = match Problem::new(&plant, &r, TS, None) {
        Ok(p) => p,
        Err(_) => return Ok(Outcome::NoPlant),
    };
    let oracle = match design(Method::Pptc, &p) {
        Ok(_) => Oracle::new(&p),
        Err(FfError::SingularLiftedMatrix { .. } | FfError::IllConditionedFrames { .. }) => {
            return Ok(Outcome::PptcRefused);
        }
        Err(e) => return Err(TestCaseError::fail(e.to_string())),
    };
    if !oracle.reaches() {
        return Ok(Outcome::Unreachable);
    }
    let n = oracle.n;
    let tr = n as f64 * TS;
    let mut last: Option<Option<usize>> = None;
    let mut frames = [None; 2];
    let mut frame_error = 0.0f64;
    // bounds above the peak of PPTC's input after t = 0 (below it the a-priori argument
    // decides, tested above)
    let fixed = oracle.fixed_peak(0);
    for (i, f) in [f1, f2].into_iter().enumerate() {
        let u = f * fixed;
        let q = with_bound(&p, u, None);
        let got = match design(Method::Mintime, &q) {
            Ok(ff) => {
                frame_error = frame_error.max(frame_error_from_t0(&q, &ff));
                eprintln!(
                    "mintime at {f:.2}: {}",
                    ff.notes().last().map_or("", |s| s.as_str())
                );
                Some((ff.preactuation_time() / (ff.frame_samples() as f64 * TS)).round() as usize)
            }
            Err(FfError::Infeasible(_)) => None,
            Err(e) => {
                return Err(TestCaseError::fail(format!(
                    "mintime at {f} x the peak after t = 0: {e}"
                )));
            }
        };
        frames[i] = got;
        if let Ok(want) = oracle.mintime_frames(u, 64, 1e-4) {
            // the production search caps at twice PPTC's preactuation (at least 16 frames)
            let cap = (2.0 * oracle.pptc.preactuation_time() / tr)
                .round()
                .max(16.0) as usize;
            let want = want.filter(|k| *k <= cap);
            prop_assert_eq!(got, want, "{:?} at {} x the peak after t = 0", s, f);
            eprintln!(
                "order {} ({n}-sample frames) at {f:.2} x the peak after t = 0: {got:?} frames (oracle agrees)",
                plant.order()
            );
        }
        // None (infeasible) counts as infinitely many frames
        let key = |v: Option<usize>| v.unwrap_or(usize::MAX);
        if let Some(prev) = last {
            prop_assert!(
                key(got) <= key(prev),
                "a looser bound needs more frames: {:?} then {:?}",
                prev,
                got
            );
        }
        if let Some(k) = got {
            let at = |frames: usize| {
                design(
                    Method::Mintime,
                    &with_bound(&p, u, Some(frames as f64 * tr)),
                )
            };
            match at(k + 1) {
                Ok(ff) => frame_error = frame_error.max(frame_error_from_t0(&q, &ff)),
                Err(e) => {
                    return Err(TestCaseError::fail(format!(
                        "{k} frames feasible, {} not: {e}",
                        k + 1
                    )));
                }
            }
            if k > 0 {
                let shorter = at(k - 1);
                prop_assert!(
                    matches!(shorter, Err(FfError::Infeasible(_))),
                    "{} frames minimal, {} not refused as infeasible: {:?}",
                    k,
                    k - 1,
                    shorter.map(|ff| ff.preactuation_time())
                );
            }
        }
        last = Some(got);
        // optmrff: feasible exactly when the least peak from rest to PPTC's state at the
        // end of the move is within the bound (and PPTC's input after it too)
        let frames = ((r.end() / tr) - 1e-9).ceil().max(1.0) as usize;
        let k_end = (frames * n) as i64;
        let t_opt = least_peak(
            &oracle.phi,
            &oracle.gamma,
            &x_end_from_rest(&oracle, k_end),
            frames * n,
            oracle.peak(),
        )
        .max(oracle.fixed_peak(k_end));
        if (t_opt - u).abs() > 1e-4 * u {
            match design(Method::Optmrff, &q) {
                Ok(_) => prop_assert!(
                    t_opt < u,
                    "optmrff feasible with {:e} < least peak {:e}",
                    u,
                    t_opt
                ),
                Err(FfError::Infeasible(_)) => prop_assert!(
                    t_opt > u,
                    "optmrff infeasible with {:e} > least peak {:e}",
                    u,
                    t_opt
                ),
                Err(e) => return Err(TestCaseError::fail(format!("optmrff: {e}"))),
            }
        }
    }
    Ok(Outcome::Checked {
        frames,
        frame_error,
        pptc_frame_error: frame_error_from_t0(&p, &oracle.pptc),
    })
}

proptest! {
    #![proptest_config(propcfg::prop_config(32))]

    /// [`stage_case`] on random stage-like plants (plants PPTC refuses, and plants the oracle's
    /// modal realization cannot check, are rejected).
    #[test]
    fn random_stages_agree_with_the_oracle_and_are_monotone(s in stage(), f1 in 1.01f64..1.4, f2 in 1.4f64..4.0) {
        let outcome = stage_case(&s, f1, f2)?;
        eprintln!("outcome: {outcome:?}");
        prop_assume!(outcome != Outcome::Unreachable, "the modal realization cannot reach every state");
    }
}

/// A case of the property that must be checked against the oracle, its frame errors printed.
/// After the window mintime's table is PPTC's, and so is its nominal output: its frame error
/// from t = 0 is PPTC's own (on the plants below 1.8e-9 and 4.0e-9 of the move as the design
/// model steps it, 5.0e-9 and 5.6e-9 evaluated at 50 digits: PPTC's inputs there are 5e6 times
/// the steady input), whatever the window.
fn checked(s: Stage, f1: f64, f2: f64) {
    let outcome = stage_case(&s, f1, f2).unwrap_or_else(|e| panic!("{e}"));
    let Outcome::Checked {
        frames,
        frame_error,
        pptc_frame_error,
    } = outcome
    else {
        panic!("not checked: {outcome:?}")
    };
    eprintln!(
        "mintime {frames:?} frames, frame error from t = 0 {frame_error:.2e} of the move (PPTC's {pptc_frame_error:.2e})"
    );
    assert!(
        frame_error <= pptc_frame_error + 1e-12,
        "{frame_error:e} vs PPTC's {pptc_frame_error:e}"
    );
}

/// Found by the property (issue 24): mintime's regenerated window missed PPTC's state, "frame
/// error 2.9e-9 of the move" (two integrators, a viscous pole, four lightly damped modes, two
/// of them at 31.6 rad/s, a pair of unstable zeros).
#[test]
fn two_integrators_and_four_modes_with_an_unstable_pair() {
    checked(
        Stage {
            integrators: 2,
            viscous: Some(77.86),
            modes: vec![
                (31.622776601683793, 0.005),
                (110.93, 0.005),
                (31.622776601683793, 0.094),
                (124.18, 0.041),
            ],
            unstable: vec![],
            unstable_pair: Some((997.6, 0.878)),
            stable_zero: Some(100.0),
        },
        1.01,
        1.4,
    );
}

/// Found by the property (issue 24, seed `cc f8f24e26…`): three modes at 31.6 rad/s with
/// different damping; mintime's window missed PPTC's state by a frame error of 2.419e-12
/// (1.5e-9 of the move or the output's own swing).
#[test]
fn three_modes_at_one_frequency() {
    checked(
        Stage {
            integrators: 0,
            viscous: Some(10.0),
            modes: vec![
                (77.2490691671232, 0.005),
                (31.622776601683793, 0.055821429155262677),
                (31.622776601683793, 0.005),
                (31.622776601683793, 0.04995316342774954),
            ],
            unstable: vec![],
            unstable_pair: None,
            stable_zero: Some(100.0),
        },
        1.01,
        1.4,
    );
}

/// Every objective, with bounds on the undershoot, the stroke and the error band, keeps its
/// bounds on the samples and on the intersample grid of the simulated loop (gantry, whose
/// frame-state formulation failed on all of them).
#[test]
fn objectives_and_output_bounds_hold_on_the_intersample_grid() {
    use nmp::ff::optimal::Objective;
    use nmp::sim::{SimOptions, metrics, simulate};
    let plant = from_spec("gantry:lm=0.3").unwrap();
    let r = default_step();
    let p = problem(&plant, &r);
    let h = 1.6e-3;
    let free = |m| {
        let ff = design(m, &p).unwrap();
        let tr = simulate(&p, &ff, &SimOptions::default()).unwrap();
        metrics(&p, &tr)
    };
    let mintime_free = free(Method::Mintime);
    let optmrff_free = free(Method::Optmrff);
    for (method, base) in [
        (Method::Mintime, &mintime_free),
        (Method::Optmrff, &optmrff_free),
    ] {
        for objective in [Objective::E1, Objective::E2, Objective::Einf, Objective::Du] {
            let c = Constraints {
                umax: Some(3e-5),
                umin: Some(-3e-5),
                ymin: Some(-0.8 * base.undershoot),
                ymax: Some(1.01 * h),
                emax: Some(2.0 * base.max_error_samples),
                emin: Some(-2.0 * base.max_error_samples),
            };
            let q = p
                .clone()
                .with_constraints(c)
                .unwrap()
                .with_objective(objective);
            let ff = design(method, &q).unwrap_or_else(|e| panic!("{method:?} {objective:?}: {e}"));
            let tr = simulate(&q, &ff, &SimOptions::default()).unwrap();
            let m = metrics(&q, &tr);
            let tol = 1e-6 * h;
            let lo = tr.y_fine.iter().fold(f64::INFINITY, |a, v| a.min(*v));
            let hi = tr.y_fine.iter().fold(f64::NEG_INFINITY, |a, v| a.max(*v));
            assert!(
                lo >= -0.8 * base.undershoot - tol,
                "{method:?} {objective:?}: y {lo:e}"
            );
            assert!(hi <= 1.01 * h + tol, "{method:?} {objective:?}: y {hi:e}");
            assert!(m.max_abs_input <= 3e-5 * (1.0 + 1e-6));
            assert!(
                m.max_error_intersample <= 2.0 * base.max_error_samples + tol,
                "{method:?} {objective:?}: e {:e}",
                m.max_error_intersample
            );
        }
    }
}

/// Found by the property with a random seed (issue 24, 1000 cases): optmrff's window on two
/// integrators and four modes of 40-91 rad/s departed from PPTC's trajectory by 1.1e-9 of the
/// move at the frames after it.
#[test]
fn optmrff_on_two_integrators_and_four_modes() {
    checked(
        Stage {
            integrators: 2,
            viscous: None,
            modes: vec![
                (91.44266307105623, 0.07660182009907487),
                (62.15606425764667, 0.08832323305686843),
                (44.24347087802508, 0.07631433057762498),
                (40.61623008449154, 0.049527804325048295),
            ],
            unstable: vec![],
            unstable_pair: Some((499.4016070146762, 0.512236059591822)),
            stable_zero: None,
        },
        1.01,
        1.4,
    );
}

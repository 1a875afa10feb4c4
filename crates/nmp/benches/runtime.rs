//! Criterion benchmarks of issue 8: one control step (FF playback + PID + two biquads + the
//! 2-DOF error), the closed-loop simulation of stage-case8 (outputs at the samples only) in
//! samples per second, and the PPTC design in nanoseconds per sample.
//!
//! `cargo bench -p nmp --bench runtime`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nmp::control::{DEFAULT_PHASE_MARGIN_DEG, design_pid};
use nmp::ff::{Method, Problem, design};
use nmp::lti::ZohSimulator;
use nmp::plants::from_spec;
use nmp::sim::{SimOptions, simulate, simulate_metrics};
use nmp::traj::default_step;
use nmp_rt::{Biquad, Nominal, StateSpace, TablePlayback, TwoDof, pid};
use std::hint::black_box;

const TS: f64 = 400e-6;

fn control_step(c: &mut Criterion) {
    let ff: Vec<f64> = (0..1 << 16).map(|k| (k as f64 * 1e-3).sin()).collect();
    let yn: Vec<f64> = ff.iter().map(|v| 1e-3 * v).collect();
    let sections = [
        pid::pid(2.0e4, 3.0e5, 20.0, 1e-3, TS).unwrap(),
        pid::lead(10.0, 9.0, TS).unwrap(),
        pid::notch(200.0, 0.05, 0.5, TS).unwrap(),
    ];
    let mut g = c.benchmark_group("control_step");
    g.throughput(Throughput::Elements(1));
    g.bench_function("ff_playback+pid+2_biquads+2dof_error", |b| {
        let mut ctrl = TwoDof::<3, 1>::new(
            TablePlayback::new(&ff, 0, 0.0, 0),
            Nominal::Table(TablePlayback::new(&yn, 0, 0.0, 0)),
            sections,
        );
        let mut y = 0.0;
        b.iter(|| {
            let u = ctrl.step(black_box(y));
            y = 1e-9 * u;
            u
        })
    });
    g.finish();
}

fn closed_loop(c: &mut Criterion) {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    // 100 000 samples after the move
    let p = Problem::new(&plant, &r, TS, None)
        .unwrap()
        .with_t_stop(40.0)
        .unwrap();
    let ff = design(Method::Pptc, &p).unwrap();
    let pid_design = design_pid(&plant, TS, DEFAULT_PHASE_MARGIN_DEG).unwrap();
    let samples = simulate(
        &p,
        &ff,
        &SimOptions {
            substeps: 0,
            ..SimOptions::with_feedback(&pid_design)
        },
    )
    .unwrap()
    .y
    .len();
    // the stepping kernel alone: plant block + controller block
    let ss = plant.realization().unwrap();
    let zoh = ZohSimulator::new(&ss, TS, 1).unwrap();
    let sections: Vec<Biquad> = pid_design
        .sections
        .iter()
        .map(|s| Biquad::from_array(*s))
        .collect();
    let mut g = c.benchmark_group("closed_loop_stage_case8");
    g.throughput(Throughput::Elements(samples as u64));
    g.sample_size(20);
    g.bench_function("kernel_samples_only", |b| {
        b.iter(|| {
            let mut plant_block = zoh.runtime::<5>().unwrap();
            let mut arr = [Biquad::new(1.0, 0.0, 0.0, 0.0, 0.0); 3];
            arr[..sections.len()].copy_from_slice(&sections);
            let mut ctrl = TwoDof::<3, 1>::new(
                TablePlayback::new(ff.u(), ff.k0(), ff.u_final(), ff.k0()),
                Nominal::Table(TablePlayback::new(ff.y_nominal(), ff.k0(), 0.0, ff.k0())),
                arr,
            );
            let mut worst: f64 = 0.0;
            for i in 0..samples {
                let y = plant_block.output();
                let u = ctrl.step(y);
                plant_block.advance(u);
                worst = worst.max(y.abs());
                if i % nmp_rt::FLUSH_EVERY == 0 {
                    plant_block.flush_tiny();
                    ctrl.flush_tiny();
                }
            }
            worst
        })
    });
    g.bench_function("simulate_samples_only", |b| {
        let opts = SimOptions {
            substeps: 0,
            ..SimOptions::with_feedback(&pid_design)
        };
        b.iter(|| simulate(black_box(&p), &ff, &opts).unwrap().y.len())
    });
    // the metrics taken while stepping, no trace kept: on the samples, and with the 20-point
    // intersample grid
    g.bench_function("metrics_samples_only", |b| {
        let opts = SimOptions {
            substeps: 0,
            ..SimOptions::with_feedback(&pid_design)
        };
        b.iter(|| {
            simulate_metrics(black_box(&p), &ff, &opts)
                .unwrap()
                .max_error_samples
        })
    });
    g.bench_function("metrics_with_intersample_grid", |b| {
        let opts = SimOptions::with_feedback(&pid_design);
        b.iter(|| {
            simulate_metrics(black_box(&p), &ff, &opts)
                .unwrap()
                .max_error_intersample
        })
    });
    g.finish();
    // the state-space block at the order of stage-case8, alone (sized to it, and in the
    // capacity-48 block the simulator uses beyond order 12)
    let mut g = c.benchmark_group("plant_block");
    g.throughput(Throughput::Elements(1));
    g.bench_function("order5_step", |b| {
        let mut s: StateSpace<5> = zoh.runtime().unwrap();
        b.iter(|| s.step(black_box(1e-3)))
    });
    g.bench_function("order5_in_capacity48_step", |b| {
        let mut s: StateSpace<{ nmp::sim::RUNTIME_ORDER }> = zoh.runtime().unwrap();
        b.iter(|| s.step(black_box(1e-3)))
    });
    g.finish();
}

fn pptc_design(c: &mut Criterion) {
    let plant = from_spec("stage-case8").unwrap();
    let r = default_step();
    let p = Problem::new(&plant, &r, TS, None)
        .unwrap()
        .with_t_stop(40.0)
        .unwrap();
    let samples = design(Method::Pptc, &p).unwrap().u().len();
    let mut g = c.benchmark_group("pptc_design_stage_case8");
    g.throughput(Throughput::Elements(samples as u64));
    g.sample_size(10);
    g.bench_function("per_sample", |b| {
        b.iter(|| design(Method::Pptc, black_box(&p)).unwrap().u().len())
    });
    g.finish();
}

criterion_group!(benches, control_step, closed_loop, pptc_design);
criterion_main!(benches);

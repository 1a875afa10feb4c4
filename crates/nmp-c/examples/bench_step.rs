//! One control step through the C ABI (`nmp_controller_step`, an `extern "C"` call into the
//! library, not inlined) against the same step of `nmp-rt`'s `TwoDof` in Rust, on the
//! controller `nmp simulate` runs for `stage-case8` (two sections: the PID and its shaping
//! filter; a 1160-sample table). Medians (and the fastest) of 11 timed runs of 2e6 steps each, interleaved, after one
//! untimed.
//!
//! `cargo run --release -p nmp-c --example bench_step`. On the development machine (2 shared
//! cores): C ABI 8.6 ns, Rust out of line 7.4 ns (ratio 1.16), Rust inlined 3.9 ns (2.22).

use nmp_c::{
    NmpController, NmpControllerConfig, NmpSection, NmpStatus, NmpStepParts, nmp_controller_init,
    nmp_controller_step,
};
use nmp_rt::{Biquad, Nominal, TablePlayback, TwoDof};
use std::hint::black_box;
use std::time::Instant;

const STEPS: usize = 2_000_000;
const LEN: usize = 1160;

/// The Rust step as a control task calls it once a sample: out of line, the state in memory.
#[inline(never)]
fn rust_step(c: &mut TwoDof<'_, 2, 1>, y: f64, out: &mut NmpStepParts) {
    let u = c.step(y);
    let (u_ff, u_fb) = c.last_parts();
    let y_nominal = c.last_nominal();
    *out = NmpStepParts {
        u,
        u_ff,
        u_fb,
        y_nominal,
        feedback_error: y_nominal - y,
    };
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let u: Vec<f64> = (0..LEN).map(|k| (k as f64 * 0.01).sin() * 90.0).collect();
    let yn: Vec<f64> = (0..LEN).map(|k| 1.6e-3 * (k as f64 / LEN as f64)).collect();
    // the automatic PID of stage-case8 at 400 µs (nmp export's sections)
    let sections = [
        [
            1.3868173193180387e3,
            2.7736346329524886e3,
            1.3868173136344496e3,
            -1.3896147173679598e0,
            5.382388533552993e-1,
        ],
        [
            1e0,
            -1.970197106548527e0,
            9.704054747267008e-1,
            -1.8441861631574756e0,
            8.441861631574756e-1,
        ],
    ];
    let c_sections = sections.map(|[b0, b1, b2, a1, a2]| NmpSection { b0, b1, b2, a1, a2 });
    let measured: Vec<f64> = (0..1024).map(|k| yn[k] + 1e-9 * (k % 7) as f64).collect();

    let rust_call = || {
        let mut c = TwoDof::<2, 1>::new(
            TablePlayback::new(&u, -535, 22.4, -535),
            Nominal::Table(TablePlayback::new(&yn, -535, 1.6e-3, -535)),
            sections.map(Biquad::from_array),
        );
        let mut parts = NmpStepParts::default();
        let t = Instant::now();
        let mut acc = 0.0;
        for i in 0..STEPS {
            rust_step(black_box(&mut c), black_box(measured[i & 1023]), &mut parts);
            acc += parts.u + parts.u_ff + parts.u_fb + parts.y_nominal;
        }
        black_box(acc);
        t.elapsed().as_secs_f64() * 1e9 / STEPS as f64
    };
    let rust_run = || {
        let mut c = TwoDof::<2, 1>::new(
            TablePlayback::new(&u, -535, 22.4, -535),
            Nominal::Table(TablePlayback::new(&yn, -535, 1.6e-3, -535)),
            sections.map(Biquad::from_array),
        );
        let t = Instant::now();
        let mut acc = 0.0;
        for i in 0..STEPS {
            acc += c.step(black_box(measured[i & 1023]));
            let (uff, ufb) = c.last_parts();
            acc += uff + ufb + c.last_nominal();
        }
        black_box(acc);
        t.elapsed().as_secs_f64() * 1e9 / STEPS as f64
    };
    let c_run = || {
        let config = NmpControllerConfig {
            u_ff: u.as_ptr(),
            u_ff_len: LEN,
            u_ff_final: 22.4,
            y_nominal: yn.as_ptr(),
            y_nominal_len: LEN,
            y_nominal_final: 1.6e-3,
            k0: -535,
            start: -535,
            sections: c_sections.as_ptr(),
            n_sections: 2,
        };
        let mut ctrl = std::mem::MaybeUninit::<NmpController>::zeroed();
        let ctrl = ctrl.as_mut_ptr();
        // SAFETY: the tables outlive the controller; the pointers are valid
        assert_eq!(
            unsafe { nmp_controller_init(ctrl, &config) },
            NmpStatus::NMP_OK
        );
        let mut parts = NmpStepParts::default();
        let t = Instant::now();
        let mut acc = 0.0;
        for i in 0..STEPS {
            let s = unsafe {
                nmp_controller_step(black_box(ctrl), black_box(measured[i & 1023]), &mut parts)
            };
            acc += parts.u + parts.u_ff + parts.u_fb + parts.y_nominal + s as i32 as f64;
        }
        black_box(acc);
        t.elapsed().as_secs_f64() * 1e9 / STEPS as f64
    };
    rust_run();
    rust_call();
    c_run();
    let (mut rust, mut call, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..11 {
        rust.push(rust_run());
        call.push(rust_call());
        c.push(c_run());
    }
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "fastest runs (least disturbed by other load): Rust out of line {:.2} ns, C ABI {:.2} ns, ratio {:.2}; inlined {:.2} ns",
        min(&call),
        min(&c),
        min(&c) / min(&call),
        min(&rust)
    );
    let (r, rc, cc) = (median(rust), median(call), median(c));
    println!("control step (2 sections, table playback), median of 11 x {STEPS} steps:");
    println!("  Rust TwoDof::step, out of line (a control task's call): {rc:6.2} ns");
    println!(
        "  C ABI nmp_controller_step:                              {cc:6.2} ns  ratio {:.2} (goal <= 1.2)",
        cc / rc
    );
    println!(
        "  Rust TwoDof::step inlined into the loop (state in registers): {r:6.2} ns  ratio {:.2}",
        cc / r
    );
}

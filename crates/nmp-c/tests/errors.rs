//! The rule on an error, through the `extern "C"` entry points (the rlib): an `init` that
//! fails leaves the struct uninitialized; any other call that fails writes nothing and leaves
//! the block as it was (the bytes of the struct, or the outputs of the steps after it);
//! `NMP_OK` comes only with finite outputs. Also each hole of issue 36 item 11: a NaN input to
//! `_output_with_input`, an output or a state that overflows, tables of different lengths.

use nmp_c::NmpStatus::*;
use nmp_c::*;
use std::mem::{MaybeUninit, size_of};

/// A zeroed (uninitialized) struct, as a `static` is.
fn zeroed<T>() -> Box<MaybeUninit<T>> {
    Box::new_zeroed()
}

/// The bytes of a struct (a `memcpy` of it).
fn bytes<T>(p: *const T) -> Vec<u8> {
    // SAFETY: `p` points to a zero-initialized or initialized struct of plain words
    unsafe { std::slice::from_raw_parts(p.cast::<u8>(), size_of::<T>()).to_vec() }
}

const SENTINEL: f64 = -12345.0;

fn pid() -> NmpSection {
    let mut s = NmpSection {
        b0: 0.0,
        b1: 0.0,
        b2: 0.0,
        a1: 0.0,
        a2: 0.0,
    };
    assert_eq!(
        unsafe { nmp_section_pid(2.0, 30.0, 0.01, 1e-3, 1e-3, &mut s) },
        NMP_OK
    );
    s
}

fn config(u: &[f64], yn: &[f64], sections: &[NmpSection]) -> NmpControllerConfig {
    NmpControllerConfig {
        u_ff: u.as_ptr(),
        u_ff_len: u.len(),
        u_ff_final: 0.0,
        y_nominal: yn.as_ptr(),
        y_nominal_len: yn.len(),
        y_nominal_final: 0.0,
        k0: 0,
        start: 0,
        sections: sections.as_ptr(),
        n_sections: sections.len(),
    }
}

#[test]
fn tables_of_different_lengths_are_refused_and_leave_the_controller_uninitialized() {
    let u = [1.0, 2.0, 3.0, 4.0];
    let yn = [0.0, 0.5, 1.0, 1.5];
    let s = [pid()];
    let mut ctrl = zeroed::<NmpController>();
    let c = ctrl.as_mut_ptr();
    let mut parts = NmpStepParts::default();
    unsafe {
        assert_eq!(nmp_controller_init(c, &config(&u, &yn, &s)), NMP_OK);
        assert_eq!(nmp_controller_step(c, 0.0, &mut parts), NMP_OK);
        for (nu, ny) in [(4, 3), (3, 4), (1, 4)] {
            let mut cfg = config(&u, &yn, &s);
            cfg.u_ff_len = nu;
            cfg.y_nominal_len = ny;
            assert_eq!(nmp_controller_init(c, &cfg), NMP_ERROR_LENGTH, "{nu} {ny}");
            assert_eq!(
                nmp_controller_step(c, 0.0, &mut parts),
                NMP_ERROR_UNINITIALIZED
            );
            assert_eq!(nmp_controller_flush_tiny(c), NMP_ERROR_UNINITIALIZED);
        }
        let mut cfg = config(&u, &yn, &s);
        cfg.y_nominal_len = 3;
        cfg.n_sections = 0;
        assert_eq!(nmp_controller_init(c, &cfg), NMP_ERROR_LENGTH);
    }
}

#[test]
fn the_state_space_refuses_nan_inputs_and_outputs_and_states_that_overflow() {
    let mut plant = zeroed::<NmpStateSpace>();
    let p = plant.as_mut_ptr();
    let mut y = SENTINEL;
    unsafe {
        // x+ = 2 x + u, y = x + 3 u
        assert_eq!(nmp_state_space_init(p, 1, &2.0, &1.0, &1.0, 3.0), NMP_OK);
        assert_eq!(nmp_state_space_advance(p, 1.0), NMP_OK);
        for u in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(
                nmp_state_space_output_with_input(p, u, &mut y),
                NMP_ERROR_NOT_FINITE
            );
            assert_eq!(nmp_state_space_advance(p, u), NMP_ERROR_NOT_FINITE);
            assert_eq!(y, SENTINEL);
        }
        // D u overflows
        assert_eq!(
            nmp_state_space_output_with_input(p, f64::MAX, &mut y),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(y, SENTINEL);
        assert_eq!(nmp_state_space_output_with_input(p, 1.0, &mut y), NMP_OK);
        assert_eq!(y, 4.0);
        // the state doubles until it would overflow: refused, the state as it was
        let mut last = 0.0;
        let mut refused = false;
        for _ in 0..2000 {
            match nmp_state_space_advance(p, 1e300) {
                NMP_OK => {
                    assert_eq!(nmp_state_space_output(p, &mut y), NMP_OK);
                    assert!(y.is_finite());
                    last = y;
                }
                e => {
                    assert_eq!(e, NMP_ERROR_NOT_FINITE);
                    refused = true;
                    break;
                }
            }
        }
        assert!(refused && last > 1e307, "{last}");
        assert_eq!(nmp_state_space_output(p, &mut y), NMP_OK);
        assert_eq!(y, last);
        assert_eq!(nmp_state_space_output_with_input(p, 0.0, &mut y), NMP_OK);
        assert_eq!(y, last);
        // 2 x overflows whatever the input: every advance is refused from here
        assert_eq!(nmp_state_space_advance(p, -f64::MAX), NMP_ERROR_NOT_FINITE);
        assert_eq!(nmp_state_space_flush_tiny(p), NMP_OK);
        assert_eq!(nmp_state_space_output(p, &mut y), NMP_OK);
        assert_eq!(y, last);

        // a finite state whose output C x overflows: refused, y not written
        assert_eq!(nmp_state_space_init(p, 1, &0.0, &1.0, &1e300, 0.0), NMP_OK);
        assert_eq!(nmp_state_space_advance(p, 1e300), NMP_OK);
        y = SENTINEL;
        assert_eq!(nmp_state_space_output(p, &mut y), NMP_ERROR_NOT_FINITE);
        assert_eq!(
            nmp_state_space_output_with_input(p, 0.0, &mut y),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(y, SENTINEL);
        assert_eq!(nmp_state_space_advance(p, 0.0), NMP_OK);
        assert_eq!(nmp_state_space_output(p, &mut y), NMP_OK);
        assert_eq!(y, 0.0);
    }
}

#[test]
fn a_refused_controller_step_leaves_the_controller_as_it_was() {
    let u: Vec<f64> = (0..50).map(|k| (k as f64 * 0.3).sin()).collect();
    let yn: Vec<f64> = u.iter().map(|v| 0.1 * v).collect();
    // a stable PID, and a section that doubles the feedback every sample
    let unstable = NmpSection {
        b0: 1.0,
        b1: 0.0,
        b2: 0.0,
        a1: -2.0,
        a2: 0.0,
    };
    for sections in [vec![pid()], vec![pid(), pid(), pid()], vec![pid(); 5]] {
        let mut a = zeroed::<NmpController>();
        let mut b = zeroed::<NmpController>();
        let (a, b) = (a.as_mut_ptr(), b.as_mut_ptr());
        let (mut pa, mut pb) = (NmpStepParts::default(), NmpStepParts::default());
        unsafe {
            assert_eq!(nmp_controller_init(a, &config(&u, &yn, &sections)), NMP_OK);
            assert_eq!(nmp_controller_init(b, &config(&u, &yn, &sections)), NMP_OK);
            for k in 0..80 {
                let y = 0.05 * (k as f64 * 0.1).cos();
                // b also gets refused calls: none changes its bytes nor writes its parts
                let before = bytes(b);
                let mut untouched = NmpStepParts {
                    u: SENTINEL,
                    ..NmpStepParts::default()
                };
                for bad in [f64::NAN, f64::INFINITY, -f64::MAX, f64::MAX] {
                    assert_eq!(
                        nmp_controller_step(b, bad, &mut untouched),
                        NMP_ERROR_NOT_FINITE,
                        "{bad}"
                    );
                }
                assert_eq!(
                    nmp_controller_step(b, y, std::ptr::null_mut()),
                    NMP_ERROR_NULL
                );
                assert_eq!(untouched.u, SENTINEL);
                assert_eq!(bytes(b), before);
                assert_eq!(nmp_controller_step(a, y, &mut pa), NMP_OK);
                assert_eq!(nmp_controller_step(b, y, &mut pb), NMP_OK);
                assert_eq!(pa, pb);
            }
        }
    }
    // the feedback state overflows: the step is refused, the controller as it was
    let s = [pid(), unstable];
    let mut c = zeroed::<NmpController>();
    let c = c.as_mut_ptr();
    let mut parts = NmpStepParts::default();
    unsafe {
        assert_eq!(nmp_controller_init(c, &config(&u, &yn, &s)), NMP_OK);
        let mut refused = false;
        for k in 0..5000 {
            let before = bytes(c);
            let last = parts;
            match nmp_controller_step(c, 0.01 * k as f64, &mut parts) {
                NMP_OK => assert!(parts.u.is_finite() && parts.u_fb.is_finite()),
                e => {
                    assert_eq!(e, NMP_ERROR_NOT_FINITE);
                    assert_eq!(bytes(c), before);
                    assert_eq!(parts, last);
                    refused = true;
                    break;
                }
            }
        }
        assert!(refused);
        assert_eq!(nmp_controller_flush_tiny(c), NMP_OK);
    }
}

#[test]
fn refused_steps_of_the_other_blocks_leave_them_as_they_were() {
    let chamber = NmpChamber {
        c0: 343.4,
        length: 2.2,
        position: 0.5,
        k1: 0.92,
        k2: 0.92,
    };
    let model = [NmpSection {
        b0: 2.0,
        b1: 0.1,
        b2: 0.0,
        a1: -0.9,
        a2: 0.0,
    }];
    let hpf = NmpSection {
        b0: 0.99,
        b1: -0.99,
        b2: 0.0,
        a1: -0.98,
        a2: 0.0,
    };
    let mut smith = zeroed::<NmpSmithPredictor>();
    let mut wcf = zeroed::<NmpWaveFilter>();
    let mut wave = zeroed::<NmpWaveChamber>();
    let (smith, wcf, wave) = (smith.as_mut_ptr(), wcf.as_mut_ptr(), wave.as_mut_ptr());
    type Step<T> = unsafe extern "C" fn(*mut T, f64, *mut f64) -> NmpStatus;
    /// `k` steps of `p` on finite inputs, each after refused calls that must change nothing;
    /// then a held input of MAX until a state would overflow: refused, the bytes as they were.
    unsafe fn check<T>(p: *mut T, step: Step<T>) {
        let mut y = 0.0;
        for k in 0..300 {
            let before = bytes(p);
            let mut untouched = SENTINEL;
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert_eq!(
                    unsafe { step(p, bad, &mut untouched) },
                    NMP_ERROR_NOT_FINITE
                );
            }
            assert_eq!(
                unsafe { step(p, 1.0, std::ptr::null_mut()) },
                NMP_ERROR_NULL
            );
            assert_eq!(untouched, SENTINEL);
            assert_eq!(bytes(p), before);
            assert_eq!(unsafe { step(p, (k % 9) as f64 - 4.0, &mut y) }, NMP_OK);
            assert!(y.is_finite());
        }
        for _ in 0..10_000 {
            let before = bytes(p);
            let last = y;
            match unsafe { step(p, f64::MAX, &mut y) } {
                NMP_OK => assert!(y.is_finite()),
                e => {
                    assert_eq!(e, NMP_ERROR_NOT_FINITE);
                    assert_eq!(bytes(p), before);
                    assert_eq!(y, last);
                    return;
                }
            }
        }
        panic!("a held MAX did not overflow");
    }
    unsafe {
        assert_eq!(
            nmp_smith_init(smith, model.as_ptr(), 1, 20.5, 0.4, &hpf),
            NMP_OK
        );
        assert_eq!(nmp_wave_filter_init(wcf, &chamber, 1e-4, 3), NMP_OK);
        assert_eq!(nmp_wave_chamber_init(wave, &chamber, 1e-4, 5), NMP_OK);
        check(smith, nmp_smith_step);
        check(wcf, nmp_wave_filter_step);
        check(wave, nmp_wave_chamber_step);
    }
}

#[test]
fn a_frame_that_overflows_is_refused_and_the_playback_does_not_move_on() {
    // n = 1, frames of 2 samples: u = g_next x_{j+1} + g_prev x_j; the second frame overflows
    let states = [1.0, 2.0, f64::MAX, 0.0];
    let g_next = [1.0, 2.0];
    let g_prev = [1.0, 1.0];
    let mut frames = zeroed::<NmpFramePlayback>();
    let f = frames.as_mut_ptr();
    let mut u = SENTINEL;
    unsafe {
        assert_eq!(
            nmp_frame_playback_init(
                f,
                states.as_ptr(),
                4,
                1,
                2,
                g_next.as_ptr(),
                g_prev.as_ptr(),
                5.0
            ),
            NMP_OK
        );
        assert_eq!(nmp_frame_playback_step(f, &mut u), NMP_OK);
        assert_eq!(u, 3.0);
        assert_eq!(nmp_frame_playback_step(f, &mut u), NMP_OK);
        assert_eq!(u, 5.0);
        for _ in 0..3 {
            assert_eq!(nmp_frame_playback_step(f, &mut u), NMP_ERROR_NOT_FINITE);
            assert_eq!(u, 5.0);
        }
        // lengths that disagree, or a NaN final value: refused, uninitialized
        assert_eq!(
            nmp_frame_playback_init(
                f,
                states.as_ptr(),
                3,
                2,
                2,
                g_next.as_ptr(),
                g_prev.as_ptr(),
                5.0
            ),
            NMP_ERROR_LENGTH
        );
        assert_eq!(nmp_frame_playback_step(f, &mut u), NMP_ERROR_UNINITIALIZED);
        assert_eq!(
            nmp_frame_playback_init(
                f,
                states.as_ptr(),
                4,
                1,
                2,
                g_next.as_ptr(),
                g_prev.as_ptr(),
                f64::NAN
            ),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(nmp_frame_playback_step(f, &mut u), NMP_ERROR_UNINITIALIZED);
    }
}

#[test]
fn nan_arguments_are_not_finite_everywhere_and_write_nothing() {
    let untouched = NmpSection {
        b0: SENTINEL,
        b1: 0.0,
        b2: 0.0,
        a1: 0.0,
        a2: 0.0,
    };
    let mut s = untouched;
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    unsafe {
        assert_eq!(
            nmp_section_pid(nan, 1.0, 0.0, 1e-3, 1e-3, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_section_pid(1.0, inf, 0.0, 1e-3, 1e-3, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_section_pid(1.0, 1.0, 0.0, 1e-3, nan, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_section_notch(nan, 0.01, 0.5, 1e-4, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_section_notch(100.0, 0.01, inf, 1e-4, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_section_lead(40.0, nan, 1e-4, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_section_lead(40.0, 9.0, -inf, &mut s),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(s, untouched);
        // in range, but out of what the section can hold: still a parameter error
        assert_eq!(
            nmp_section_pid(1.0, 1.0, 0.0, 0.0, 1e-3, &mut s),
            NMP_ERROR_PARAMETER
        );
        assert_eq!(s, untouched);
    }
    // the wave blocks: a NaN parameter, or in-range parameters whose coefficients overflow
    let mut wcf = zeroed::<NmpWaveFilter>();
    let mut wave = zeroed::<NmpWaveChamber>();
    let (wcf, wave) = (wcf.as_mut_ptr(), wave.as_mut_ptr());
    let good = NmpChamber {
        c0: 343.4,
        length: 2.2,
        position: 0.5,
        k1: 0.92,
        k2: 0.92,
    };
    let tiny = NmpChamber {
        c0: 1.0,
        length: 1e-300,
        position: 0.0,
        k1: 1e-10,
        k2: 0.5,
    };
    let mut y = SENTINEL;
    unsafe {
        assert_eq!(nmp_wave_filter_init(wcf, &good, 1e-4, 3), NMP_OK);
        assert_eq!(nmp_wave_chamber_init(wave, &good, 1e-4, 3), NMP_OK);
        assert_eq!(
            nmp_wave_filter_init(wcf, &tiny, 1e-300, 3),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_wave_chamber_init(wave, &tiny, 1e-300, 3),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_wave_filter_step(wcf, 1.0, &mut y),
            NMP_ERROR_UNINITIALIZED
        );
        assert_eq!(
            nmp_wave_chamber_step(wave, 1.0, &mut y),
            NMP_ERROR_UNINITIALIZED
        );
        assert_eq!(
            nmp_wave_filter_init(wcf, &good, nan, 3),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(y, SENTINEL);
    }
}

#[test]
fn every_call_on_a_struct_whose_init_failed_is_uninitialized() {
    let mut ctrl = zeroed::<NmpController>();
    let mut plant = zeroed::<NmpStateSpace>();
    let mut smith = zeroed::<NmpSmithPredictor>();
    let (c, p, s) = (ctrl.as_mut_ptr(), plant.as_mut_ptr(), smith.as_mut_ptr());
    let u = [1.0, 2.0];
    let yn = [0.0, 0.5];
    let sec = [pid()];
    let mut y = SENTINEL;
    let mut parts = NmpStepParts::default();
    unsafe {
        assert_eq!(nmp_controller_init(c, &config(&u, &yn, &sec)), NMP_OK);
        assert_eq!(nmp_state_space_init(p, 1, &0.5, &1.0, &1.0, 0.0), NMP_OK);
        assert_eq!(
            nmp_smith_init(s, sec.as_ptr(), 1, 3.5, 1.0, std::ptr::null()),
            NMP_OK
        );
        let mut bad = config(&u, &yn, &sec);
        bad.u_ff_final = f64::NAN;
        assert_eq!(nmp_controller_init(c, &bad), NMP_ERROR_NOT_FINITE);
        assert_eq!(
            nmp_state_space_init(p, 1, &f64::NAN, &1.0, &1.0, 0.0),
            NMP_ERROR_NOT_FINITE
        );
        assert_eq!(
            nmp_smith_init(s, sec.as_ptr(), 1, -1.0, 1.0, std::ptr::null()),
            NMP_ERROR_PARAMETER
        );
        assert_eq!(
            nmp_controller_step(c, 0.0, &mut parts),
            NMP_ERROR_UNINITIALIZED
        );
        // the documented order: the struct before the value
        assert_eq!(
            nmp_controller_step(c, f64::NAN, &mut parts),
            NMP_ERROR_UNINITIALIZED
        );
        assert_eq!(nmp_controller_flush_tiny(c), NMP_ERROR_UNINITIALIZED);
        assert_eq!(nmp_state_space_output(p, &mut y), NMP_ERROR_UNINITIALIZED);
        assert_eq!(
            nmp_state_space_output_with_input(p, 0.0, &mut y),
            NMP_ERROR_UNINITIALIZED
        );
        assert_eq!(nmp_state_space_advance(p, 0.0), NMP_ERROR_UNINITIALIZED);
        assert_eq!(nmp_state_space_flush_tiny(p), NMP_ERROR_UNINITIALIZED);
        assert_eq!(nmp_smith_step(s, 0.0, &mut y), NMP_ERROR_UNINITIALIZED);
        assert_eq!(y, SENTINEL);
        assert_eq!(parts, NmpStepParts::default());
        // and an init that succeeds makes it usable again
        assert_eq!(nmp_state_space_init(p, 1, &0.5, &1.0, &1.0, 0.0), NMP_OK);
        assert_eq!(nmp_state_space_output(p, &mut y), NMP_OK);
        assert_eq!(y, 0.0);
    }
}

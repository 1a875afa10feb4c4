//! The C entry points allocate nothing, their initializers included: a counting global
//! allocator (`crates/nmp-rt/tests/counting`, shared with nmp-rt's test) watches every block built and stepped
//! through the ABI, on caller-owned (here: zeroed, boxed beforehand) storage.

use nmp_c::*;
#[path = "../../nmp-rt/tests/counting/mod.rs"]
mod counting;

use counting::ALLOCATIONS;
use std::mem::MaybeUninit;
use std::sync::atomic::Ordering;

fn zeroed<T>() -> Box<MaybeUninit<T>> {
    Box::new_zeroed()
}

#[test]
fn the_c_entry_points_allocate_nothing() {
    use NmpStatus::NMP_OK;
    // the caller's memory, prepared before counting
    let ff: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.01).sin()).collect();
    let yn: Vec<f64> = ff.iter().map(|v| 0.1 * v).collect();
    let mut ctrl = zeroed::<NmpController>();
    let mut plant = zeroed::<NmpStateSpace>();
    let mut frames = zeroed::<NmpFramePlayback>();
    let mut smith = zeroed::<NmpSmithPredictor>();
    let mut wcf = zeroed::<NmpWaveFilter>();
    let mut wave = zeroed::<NmpWaveChamber>();
    let mut sections = [NmpSection {
        b0: 0.0,
        b1: 0.0,
        b2: 0.0,
        a1: 0.0,
        a2: 0.0,
    }; 4];
    let a = [0.9, 0.1, 0.0, 0.95];
    let b = [0.0, 0.1];
    let c = [1.0, 0.0];
    let states = [0.0, 0.0, 1.0, 0.5, 2.0, 1.0];
    let g = [0.5, 0.25, -0.1, 0.2];
    let chamber = NmpChamber {
        c0: 343.4,
        length: 2.2,
        position: 0.5,
        k1: 0.92,
        k2: 0.92,
    };
    let ts = 1e-4;
    let mut parts = NmpStepParts::default();
    let (mut y, mut v) = (0.0, 0.0);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut acc = 0.0;
    unsafe {
        assert_eq!(
            nmp_section_pid(2.0, 30.0, 0.01, 1e-3, ts, &mut sections[0]),
            NMP_OK
        );
        assert_eq!(nmp_section_lead(40.0, 9.0, ts, &mut sections[1]), NMP_OK);
        assert_eq!(
            nmp_section_notch(300.0, 0.02, 0.5, ts, &mut sections[2]),
            NMP_OK
        );
        assert_eq!(
            nmp_section_notch(500.0, 0.02, 0.5, ts, &mut sections[3]),
            NMP_OK
        );
        for n in [2, 3, 4] {
            let config = NmpControllerConfig {
                u_ff: ff.as_ptr(),
                u_ff_len: ff.len(),
                u_ff_final: 0.0,
                y_nominal: yn.as_ptr(),
                y_nominal_len: yn.len(),
                y_nominal_final: 0.0,
                k0: 0,
                start: -5,
                sections: sections.as_ptr(),
                n_sections: n,
            };
            let ctrl = ctrl.as_mut_ptr();
            let plant = plant.as_mut_ptr();
            assert_eq!(nmp_controller_init(ctrl, &config), NMP_OK);
            assert_eq!(
                nmp_state_space_init(plant, 2, a.as_ptr(), b.as_ptr(), c.as_ptr(), 0.0),
                NMP_OK
            );
            for i in 0..2000 {
                assert_eq!(nmp_state_space_output(plant, &mut y), NMP_OK);
                assert_eq!(nmp_controller_step(ctrl, y, &mut parts), NMP_OK);
                assert_eq!(
                    nmp_state_space_output_with_input(plant, parts.u, &mut y),
                    NMP_OK
                );
                assert_eq!(nmp_state_space_advance(plant, parts.u), NMP_OK);
                if i % NMP_FLUSH_EVERY == 0 {
                    assert_eq!(nmp_state_space_flush_tiny(plant), NMP_OK);
                    assert_eq!(nmp_controller_flush_tiny(ctrl), NMP_OK);
                }
                acc += y;
            }
        }
        let frames = frames.as_mut_ptr();
        assert_eq!(
            nmp_frame_playback_init(
                frames,
                states.as_ptr(),
                6,
                2,
                2,
                g.as_ptr(),
                g.as_ptr(),
                1.0
            ),
            NMP_OK
        );
        let smith = smith.as_mut_ptr();
        assert_eq!(
            nmp_smith_init(smith, sections.as_ptr(), 2, 20.5, 0.4, &sections[2]),
            NMP_OK
        );
        let wcf = wcf.as_mut_ptr();
        let wave = wave.as_mut_ptr();
        assert_eq!(nmp_wave_filter_init(wcf, &chamber, ts, 3), NMP_OK);
        assert_eq!(nmp_wave_chamber_init(wave, &chamber, ts, 5), NMP_OK);
        for _ in 0..2000 {
            assert_eq!(nmp_frame_playback_step(frames, &mut v), NMP_OK);
            assert_eq!(nmp_smith_step(smith, v, &mut y), NMP_OK);
            acc += y;
            assert_eq!(nmp_wave_filter_step(wcf, v, &mut y), NMP_OK);
            assert_eq!(nmp_wave_chamber_step(wave, y, &mut y), NMP_OK);
            acc += y;
        }
        // and the refusals allocate nothing either
        assert_eq!(
            nmp_controller_step(ctrl.as_mut_ptr(), f64::NAN, &mut parts),
            NmpStatus::NMP_ERROR_NOT_FINITE
        );
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "a C entry point allocated");
    let v = std::hint::black_box(vec![acc; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > after, "{}", v.len());
}

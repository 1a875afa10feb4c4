//! # nmp-c — a C ABI over `nmp-rt`'s controller blocks
//!
//! The blocks that `nmp simulate` steps, callable from C and C++ (RT Linux, TwinCAT C++
//! modules, dSPACE/Speedgoat targets, embedded ARM): the 2-DOF controller (feedforward table
//! and nominal output playback, the feedback sections, the error `y_nominal - y`), frame
//! playback through the lifted inverse, the sampled plant's state space (for simulation and
//! tests), the Smith and modified Smith predictors, the wave model and the wave cancellation
//! filter, and the section constructors (PID, notch, lead). The header is
//! `crates/nmp-c/include/nmp.h`, generated from this file by cbindgen (the test
//! `tests/header.rs` fails when it differs from a fresh generation; `NMP_BLESS=1 cargo test -p
//! nmp-c --test header` rewrites it).
//!
//! ## Caller-owned structs of fixed size, opaque contents
//!
//! Every block is a `repr(C)` struct the caller owns (`NmpController`, `NmpStateSpace`, …):
//! an array of `uint64_t` whose length is a constant of the header (`NMP_CONTROLLER_WORDS`, …),
//! so a controller can be a `static` or live on the stack, and nothing is allocated, neither
//! by the library nor by the caller. Its contents are private: an `nmp_*_init` function
//! validates the parameters and builds the `nmp-rt` block inside it; the other functions step
//! it. Why not plain `repr(C)` structs with public fields: the blocks keep invariants (table
//! lengths, finite coefficients, the delay taps within the line) that a caller writing a field
//! could break, and `nmp-rt` may change its layout without changing this ABI. Why not opaque
//! handles behind a `_size()` function: a size known only at run time cannot declare a
//! `static`, which is how controllers are written where there is no heap. The `_size()`
//! functions exist anyway (`nmp_controller_size()`, …) so that a program can check at start-up
//! that the header it was compiled with and the library it links agree. The compile-time
//! assertions below keep each block within its words.
//!
//! A struct is usable after its `init` returned `NMP_OK`; a zeroed struct (a `static`) is
//! *uninitialized*: its functions return `NMP_ERROR_UNINITIALIZED` and touch nothing (each
//! struct starts with a tag word that `init` sets last). A controller and a
//! frame playback *borrow* the tables of their configuration: the arrays must outlive the
//! struct (the `static const` arrays of an exported `nmp_design.h` do). Copying a struct with
//! `memcpy` copies its state (the copy steps on its own); structs are not thread-safe, one
//! owner steps one struct.
//!
//! ## Status codes
//!
//! Every entry point returns an [`NmpStatus`] (or is infallible: the `_size()` functions).
//! `NMP_OK` (0); `NMP_ERROR_NULL` a required pointer is null; `NMP_ERROR_LENGTH` a length of
//! zero, or lengths that disagree (`u_ff_len != y_nominal_len`; `states_len` not a multiple of
//! `n`); `NMP_ERROR_CAPACITY` a count above the capacity (`NMP_MAX_SECTIONS`,
//! `NMP_MAX_ORDER`, `NMP_MAX_FRAME`, `NMP_MAX_DELAY`); `NMP_ERROR_NOT_FINITE` a NaN or
//! infinite value: an argument (a coefficient, a table entry, an input, a measured output), or
//! a result that would be one (a state or an output that overflowed); `NMP_ERROR_PARAMETER` a
//! value out of its range (the message of the Rust block is not carried over: the function's
//! documentation lists the ranges); `NMP_ERROR_UNINITIALIZED` the struct was not initialized;
//! `NMP_ERROR_INTERNAL` a panic was caught (none is reachable: every input is validated before
//! a block is built).
//!
//! **The rule on an error.** An `nmp_*_init` that fails (for any reason but a null struct
//! pointer, also when the struct held a block before) leaves the struct uninitialized: every
//! later call on it returns `NMP_ERROR_UNINITIALIZED` until an `init` succeeds. Every other
//! call that fails (a step, an output, an advance, a flush, a section constructor) writes
//! nothing to its outputs and leaves the block's state as it was, as if it had not been made.
//! `NMP_OK` comes only with finite outputs: a NaN or infinite input is `NMP_ERROR_NOT_FINITE`,
//! and so is a call whose output (for `nmp_state_space_advance`, the new state) would not be
//! finite because the block's state overflowed (an unstable loop, an input near `DBL_MAX`);
//! the block stays as it was: hold the last input, or initialize it again.
//!
//! No panic crosses the boundary: the inputs are checked before any `nmp-rt` call, and with
//! the `std` feature (the default) the initializers also run under `catch_unwind`. The steps
//! are branch-light and do not allocate (`tests/no_alloc.rs` counts).
//!
//! ## Capacities
//!
//! `NMP_MAX_SECTIONS` = 6 feedback sections (the simulator's runtime controller); the
//! controller is held as `nmp-rt`'s `TwoDof` with 2, 3 or 6 sections (padded with identity
//! sections) exactly as `nmp simulate` sizes it, so the C loop performs the same floating-point
//! operations in the same order and reproduces `nmp simulate --out` bit for bit.
//! `NMP_MAX_ORDER` = 32 plant states, `NMP_MAX_FRAME` = 256 samples a frame,
//! `NMP_MAX_DELAY` = 1024 samples of delay line (Smith predictor, wave blocks).
//!
//! ## Units
//!
//! SI throughout, as in `nmp`: time in s (`ts`), the plant input in its unit (N, A), the output
//! in its unit (m, rad); the tables hold the input (`u_ff`) and the nominal output; sample
//! index `k` is the time `k ts`, `t = 0` the start of the move (preactuation has `k < 0`).
//!
//! ## Building and linking
//!
//! `cargo build --release -p nmp-c` writes `target/release/libnmp_c.a` (and `libnmp_c.so`).
//! On Linux the static library needs the C library's thread, dynamic-loading and math parts
//! (Rust's `std` runtime):
//!
//! ```sh
//! cc -O2 -std=c99 -I crates/nmp-c/include -I DIR examples/c/closed_loop.c \
//!    target/release/libnmp_c.a -lpthread -ldl -lm -o loop
//! ```
//!
//! (`rustc --print native-static-libs` lists the same; on glibc ≥ 2.34 `-lpthread -ldl` are
//! empty stubs but harmless.) Without `std`, for an embedded target that is installed
//! (`rustup target add thumbv7em-none-eabihf`):
//! `cargo build --release -p nmp-c --no-default-features --target thumbv7em-none-eabihf`; that
//! library needs no C library (`libm`'s functions are compiled in, pure Rust), and a panic
//! (unreachable) loops forever. On a host (`cargo build -p nmp-c --no-default-features`, which
//! `.ci/run` builds) the code is `core` alone too, but a staticlib for a target whose panics
//! unwind cannot be linked without std's panic runtime, so that build links std for it.
//!
//! The C side of an exported design: `crates/nmp-c/README.md` and `examples/c/closed_loop.c`
//! (`nmp export`; the library's `nmp::study::export`).

#![cfg_attr(not(feature = "std"), no_std)]
#![allow(non_camel_case_types)]

// Without `std` the code uses `core` alone. A staticlib for a target whose panics unwind (the
// hosts: `cargo build -p nmp-c --no-default-features` on Linux) cannot be built without std's
// panic runtime, so there std is linked for that alone; on the embedded targets (panics
// abort) nothing of std is, and the panic handler below is the library's.
#[cfg(all(not(feature = "std"), panic = "unwind"))]
extern crate std;

use core::mem::{align_of, size_of};
use nmp_rt::{
    Biquad, Chamber, FramePlayback, Nominal, SmithPredictor, StateSpace, TablePlayback, TwoDof,
    WaveCancellation, WaveChamber,
};

/// The most feedback sections a controller holds (and sections of a Smith predictor's model).
pub const NMP_MAX_SECTIONS: usize = 6;
/// The most states of a plant block.
pub const NMP_MAX_ORDER: usize = 32;
/// The most samples of a frame of the frame playback.
pub const NMP_MAX_FRAME: usize = 256;
/// The samples of delay line of the Smith predictor and the wave blocks (the longest delay,
/// interpolation taps included, must be shorter).
pub const NMP_MAX_DELAY: usize = 1024;
/// Call the `nmp_*_flush_tiny` functions every this many samples (at `k % 16 == 0` of the
/// loop's sample count, as `nmp simulate` does): states below 1e-200 are set to zero before
/// they decay into the slow subnormal range.
pub const NMP_FLUSH_EVERY: usize = 16;
/// The largest magnitude of a sample index (`k0`, `start`): 2^53.
pub const NMP_MAX_SAMPLE_INDEX: i64 = 9_007_199_254_740_992;

/// `uint64_t` words of an `NmpController`.
pub const NMP_CONTROLLER_WORDS: usize = 64;
/// `uint64_t` words of an `NmpStateSpace`.
pub const NMP_STATE_SPACE_WORDS: usize = 1160;
/// `uint64_t` words of an `NmpFramePlayback`.
pub const NMP_FRAME_PLAYBACK_WORDS: usize = 272;
/// `uint64_t` words of an `NmpSmithPredictor`.
pub const NMP_SMITH_WORDS: usize = 1088;
/// `uint64_t` words of an `NmpWaveFilter` and an `NmpWaveChamber`.
pub const NMP_WAVE_WORDS: usize = 2112;

/// What a call did.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmpStatus {
    /// Success.
    NMP_OK = 0,
    /// A required pointer is null.
    NMP_ERROR_NULL = 1,
    /// A length of zero, or lengths that disagree (`u_ff_len != y_nominal_len`, `states_len`
    /// not a multiple of `n`).
    NMP_ERROR_LENGTH = 2,
    /// A count above the capacity (`NMP_MAX_SECTIONS`, `NMP_MAX_ORDER`, `NMP_MAX_FRAME`,
    /// `NMP_MAX_DELAY`).
    NMP_ERROR_CAPACITY = 3,
    /// A NaN or infinite value: an argument (coefficient, table entry, input, measured output),
    /// or a result that would be one (a state or output that overflowed).
    NMP_ERROR_NOT_FINITE = 4,
    /// A value outside its range (see the function's documentation).
    NMP_ERROR_PARAMETER = 5,
    /// The struct was not initialized (zeroed, or its `init` failed).
    NMP_ERROR_UNINITIALIZED = 6,
    /// A panic was caught inside the library (not reachable with validated inputs).
    NMP_ERROR_INTERNAL = 7,
}

use NmpStatus::*;

/// A second-order section `(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)` (normalized,
/// `a0 = 1`), run in transposed direct form II.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpSection {
    /// Numerator, `z^0`.
    pub b0: f64,
    /// Numerator, `z^-1`.
    pub b1: f64,
    /// Numerator, `z^-2`.
    pub b2: f64,
    /// Denominator, `z^-1`.
    pub a1: f64,
    /// Denominator, `z^-2`.
    pub a2: f64,
}

impl NmpSection {
    fn biquad(&self) -> Result<Biquad, NmpStatus> {
        let c = [self.b0, self.b1, self.b2, self.a1, self.a2];
        if c.iter().all(|v| v.is_finite()) {
            Ok(Biquad::from_array(c))
        } else {
            Err(NMP_ERROR_NOT_FINITE)
        }
    }

    fn from_biquad(b: Biquad) -> Self {
        let [b0, b1, b2, a1, a2] = b.coefficients();
        NmpSection { b0, b1, b2, a1, a2 }
    }
}

/// The 2-DOF controller's data: the feedforward and nominal output tables (both starting at
/// sample `k0`; zero before it, the final value held after the table), the sample of the first
/// step, and the feedback sections (`n_sections = 0`: no feedback, `u_fb = 0`). The tables are
/// borrowed: they must outlive the controller.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct NmpControllerConfig {
    /// The feedforward input `u_ff[k - k0]` \[input unit\].
    pub u_ff: *const f64,
    /// Entries of `u_ff` (at least 1).
    pub u_ff_len: usize,
    /// The input held after the table.
    pub u_ff_final: f64,
    /// The nominal output `y_nominal[k - k0]` \[output unit\] the error is taken against.
    pub y_nominal: *const f64,
    /// Entries of `y_nominal`: as many as `u_ff`.
    pub y_nominal_len: usize,
    /// The nominal output held after the table.
    pub y_nominal_final: f64,
    /// The sample index of the tables' first entries (`|k0| ≤ NMP_MAX_SAMPLE_INDEX`).
    pub k0: i64,
    /// The sample index of the first step (`|start| ≤ NMP_MAX_SAMPLE_INDEX`).
    pub start: i64,
    /// The feedback sections, applied in order to the error.
    pub sections: *const NmpSection,
    /// Entries of `sections` (0 to `NMP_MAX_SECTIONS`).
    pub n_sections: usize,
}

/// What one controller step computed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NmpStepParts {
    /// The plant input `u = u_ff + u_fb`.
    pub u: f64,
    /// The feedforward part.
    pub u_ff: f64,
    /// The feedback part.
    pub u_fb: f64,
    /// The nominal output of this sample.
    pub y_nominal: f64,
    /// The error the feedback acted on, `y_nominal - y`.
    pub feedback_error: f64,
}

/// A 2-DOF controller (caller-owned, contents private; see `nmp_controller_init`).
#[repr(C)]
pub struct NmpController {
    _private: [u64; NMP_CONTROLLER_WORDS],
}

/// A sampled plant `x+ = A x + B u`, `y = C x + D u` of order up to `NMP_MAX_ORDER`.
#[repr(C)]
pub struct NmpStateSpace {
    _private: [u64; NMP_STATE_SPACE_WORDS],
}

/// Multirate feedforward by frames: the frame inputs from the desired frame states through the
/// lifted inverse (see `nmp_frame_playback_init`).
#[repr(C)]
pub struct NmpFramePlayback {
    _private: [u64; NMP_FRAME_PLAYBACK_WORDS],
}

/// The Smith predictor (gain 1, no high-pass) or the modified Smith predictor (Fig. 7.6).
#[repr(C)]
pub struct NmpSmithPredictor {
    _private: [u64; NMP_SMITH_WORDS],
}

/// The wave cancellation filter (8.34) of one chamber.
#[repr(C)]
pub struct NmpWaveFilter {
    _private: [u64; NMP_WAVE_WORDS],
}

/// The discrete damped wave model (8.25) of one chamber (for simulation and tests).
#[repr(C)]
pub struct NmpWaveChamber {
    _private: [u64; NMP_WAVE_WORDS],
}

/// A pneumatic chamber and its pressure sensor (Table 8.2).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpChamber {
    /// Speed of sound \[m/s\], positive.
    pub c0: f64,
    /// Chamber length \[m\], positive.
    pub length: f64,
    /// Sensor position from the valve end \[m\], in `[0, length]`.
    pub position: f64,
    /// Reflection coefficient at the valve end, in `(0, 1)`.
    pub k1: f64,
    /// Reflection coefficient at the closed end, in `(0, 1)`.
    pub k2: f64,
}

// ---------------------------------------------------------------------------------------------
// the storage: a tag word, then the nmp-rt block

#[repr(C)]
struct Slot<T> {
    tag: u64,
    value: T,
}

// one tag a size of the controller: the step's check of the tag is its dispatch too
const TAG_CONTROLLER_2: u64 = 0x6e6d_7063_746c_0002;
const TAG_CONTROLLER_3: u64 = 0x6e6d_7063_746c_0003;
const TAG_CONTROLLER_6: u64 = 0x6e6d_7063_746c_0006;
const TAG_STATE_SPACE: u64 = 0x6e6d_7073_7370_0001;
const TAG_FRAMES: u64 = 0x6e6d_7066_726d_0001;
const TAG_SMITH: u64 = 0x6e6d_7073_6d74_0001;
const TAG_WAVE_FILTER: u64 = 0x6e6d_7077_6366_0001;
const TAG_WAVE_CHAMBER: u64 = 0x6e6d_7077_6368_0001;

/// The controller as `nmp simulate` sizes it: 2 sections for up to two, 3 for three, 6 beyond
/// (identity sections pad), each under its own tag.
type Controller<const S: usize> = TwoDof<'static, S, 1>;

type Plant = StateSpace<NMP_MAX_ORDER>;
type Frames = FramePlayback<'static, NMP_MAX_FRAME>;
type Smith = SmithPredictor<NMP_MAX_DELAY, NMP_MAX_SECTIONS>;
type WaveFilter = WaveCancellation<NMP_MAX_DELAY>;
type WaveModel = WaveChamber<NMP_MAX_DELAY>;

macro_rules! fits {
    ($t:ty, $words:expr) => {
        const _: () = assert!(
            size_of::<Slot<$t>>() <= $words * 8 && align_of::<Slot<$t>>() <= align_of::<u64>()
        );
    };
}
fits!(Controller<6>, NMP_CONTROLLER_WORDS);
fits!(Plant, NMP_STATE_SPACE_WORDS);
fits!(Frames, NMP_FRAME_PLAYBACK_WORDS);
fits!(Smith, NMP_SMITH_WORDS);
fits!(WaveFilter, NMP_WAVE_WORDS);
fits!(WaveModel, NMP_WAVE_WORDS);

/// The block inside `p`, if `p` is non-null and tagged `tag`.
///
/// # Safety
/// `p` is null or points to storage of at least `size_of::<Slot<T>>()` bytes, 8-aligned, that
/// holds a `Slot<T>` whenever its first word is `tag`.
#[inline(always)]
unsafe fn block<'a, T>(p: *mut u64, tag: u64) -> Result<&'a mut T, NmpStatus> {
    if p.is_null() {
        return Err(NMP_ERROR_NULL);
    }
    let s = p.cast::<Slot<T>>();
    // SAFETY: non-null and sized by the caller's struct (see `fits!`); the first word is read
    // as a plain u64 before anything else
    if unsafe { p.read() } != tag {
        return Err(NMP_ERROR_UNINITIALIZED);
    }
    Ok(unsafe { &mut (*s).value })
}

/// Builds the block into `p`: the tag cleared first, the block written, the tag set last.
///
/// # Safety
/// `p` is non-null and points to storage for a `Slot<T>` (see `fits!`).
unsafe fn install<T>(
    p: *mut u64,
    tag: u64,
    build: impl FnOnce() -> Result<T, NmpStatus>,
) -> NmpStatus {
    // SAFETY: `p` is valid for a `Slot<T>`; a failed build leaves the tag cleared
    unsafe { p.write(0) };
    match guarded(build) {
        Ok(value) => {
            unsafe { p.cast::<Slot<T>>().write(Slot { tag, value }) };
            NMP_OK
        }
        Err(e) => e,
    }
}

#[cfg(feature = "std")]
fn guarded<T>(f: impl FnOnce() -> Result<T, NmpStatus>) -> Result<T, NmpStatus> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or(Err(NMP_ERROR_INTERNAL))
}

#[cfg(not(feature = "std"))]
fn guarded<T>(f: impl FnOnce() -> Result<T, NmpStatus>) -> Result<T, NmpStatus> {
    f()
}

#[cfg(all(not(feature = "std"), not(test), not(panic = "unwind")))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // unreachable: every input is validated before an nmp-rt block is built or stepped
    loop {}
}

/// `len` finite values at `p` as a slice that lives as long as the caller keeps it.
///
/// # Safety
/// `p` is null or points to `len` readable `f64` that outlive every use of the slice.
unsafe fn table<'a>(p: *const f64, len: usize) -> Result<&'a [f64], NmpStatus> {
    if p.is_null() {
        return Err(NMP_ERROR_NULL);
    }
    if len == 0 || len > isize::MAX as usize / 8 {
        return Err(NMP_ERROR_LENGTH);
    }
    // SAFETY: the caller's contract
    let s = unsafe { core::slice::from_raw_parts(p, len) };
    if s.iter().all(|v| v.is_finite()) {
        Ok(s)
    } else {
        Err(NMP_ERROR_NOT_FINITE)
    }
}

/// Up to `cap` sections at `p` as biquads, padded with `pad` to `S`.
///
/// # Safety
/// `p` is null or points to `n` readable sections.
unsafe fn sections<const S: usize>(
    p: *const NmpSection,
    n: usize,
    pad: Biquad,
) -> Result<[Biquad; S], NmpStatus> {
    if n > S {
        return Err(NMP_ERROR_CAPACITY);
    }
    let mut out = [pad; S];
    if n == 0 {
        return Ok(out);
    }
    if p.is_null() {
        return Err(NMP_ERROR_NULL);
    }
    // SAFETY: the caller's contract
    let given = unsafe { core::slice::from_raw_parts(p, n) };
    for (slot, s) in out.iter_mut().zip(given) {
        *slot = s.biquad()?;
    }
    Ok(out)
}

const IDENTITY: Biquad = Biquad::new(1.0, 0.0, 0.0, 0.0, 0.0);
const ZERO: Biquad = Biquad::new(0.0, 0.0, 0.0, 0.0, 0.0);

fn finite(values: &[f64]) -> Result<(), NmpStatus> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(NMP_ERROR_NOT_FINITE)
    }
}

/// One sample of a single-input block: the block tagged `tag` at `p` steps on the finite
/// input `u`, its output goes to `out` (the `_step` functions of the Smith predictor and the
/// wave blocks). `step` is the block's checked step: `None` (the block as it was) for an
/// output that would not be finite.
///
/// # Safety
/// As [`block`]; `out` is null or writable.
#[inline(always)]
unsafe fn scalar_step<T>(
    p: *mut u64,
    tag: u64,
    u: f64,
    out: *mut f64,
    step: impl FnOnce(&mut T, f64) -> Option<f64>,
) -> NmpStatus {
    // SAFETY: the caller's contract
    let b = match unsafe { block::<T>(p, tag) } {
        Ok(b) => b,
        Err(e) => return e,
    };
    if out.is_null() {
        return NMP_ERROR_NULL;
    }
    if !u.is_finite() {
        return NMP_ERROR_NOT_FINITE;
    }
    match step(b, u) {
        Some(v) => {
            // SAFETY: non-null, the caller's contract
            unsafe { out.write(v) };
            NMP_OK
        }
        None => NMP_ERROR_NOT_FINITE,
    }
}

/// Builds a wave block (`new`: the filter's or the model's constructor) of `chamber` at `ts`.
///
/// # Safety
/// `p` is null or points to storage for the block; `chamber` is null or readable.
unsafe fn wave_init<T>(
    p: *mut u64,
    tag: u64,
    chamber: *const NmpChamber,
    ts: f64,
    order: usize,
    new: fn(Chamber, f64, usize) -> Result<T, nmp_rt::RtError>,
    finite_block: fn(&T) -> bool,
) -> NmpStatus {
    if p.is_null() {
        return NMP_ERROR_NULL;
    }
    // SAFETY: the caller's contract
    unsafe {
        install(p, tag, || {
            let c = read_chamber(chamber)?;
            finite(&[ts])?;
            let b = new(c, ts, order).map_err(rt)?;
            // parameters in their ranges can still overflow a coefficient
            if finite_block(&b) {
                Ok(b)
            } else {
                Err(NMP_ERROR_NOT_FINITE)
            }
        })
    }
}

fn rt(e: nmp_rt::RtError) -> NmpStatus {
    match e {
        nmp_rt::RtError::InvalidParameter(_) => NMP_ERROR_PARAMETER,
        nmp_rt::RtError::CapacityExceeded { .. } => NMP_ERROR_CAPACITY,
    }
}

// ---------------------------------------------------------------------------------------------
// sizes

/// `sizeof(NmpController)` as the library was built (compare with the header's at start-up).
#[unsafe(no_mangle)]
pub extern "C" fn nmp_controller_size() -> usize {
    size_of::<NmpController>()
}

/// `sizeof(NmpStateSpace)` as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_state_space_size() -> usize {
    size_of::<NmpStateSpace>()
}

/// `sizeof(NmpFramePlayback)` as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_frame_playback_size() -> usize {
    size_of::<NmpFramePlayback>()
}

/// `sizeof(NmpSmithPredictor)` as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_smith_size() -> usize {
    size_of::<NmpSmithPredictor>()
}

/// `sizeof(NmpWaveFilter)` (and `sizeof(NmpWaveChamber)`) as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_wave_size() -> usize {
    size_of::<NmpWaveFilter>()
}

// ---------------------------------------------------------------------------------------------
// the 2-DOF controller

/// Builds the 2-DOF controller of Figs. 2.1/2.4 into `controller`: per step the feedforward
/// `u_ff[k]` and the nominal output `y_nominal[k]` are played from the tables, the error
/// `y_nominal - y` goes through the sections, `u = u_ff + u_fb`.
///
/// Errors: `NMP_ERROR_NULL` (`controller`, `config`, a table, or `sections` with
/// `n_sections > 0`), `NMP_ERROR_LENGTH` (a table of length 0, or `u_ff_len !=
/// y_nominal_len`), `NMP_ERROR_CAPACITY`
/// (`n_sections > NMP_MAX_SECTIONS`), `NMP_ERROR_NOT_FINITE` (a table entry, final value or
/// coefficient), `NMP_ERROR_PARAMETER` (`|k0|` or `|start|` above `NMP_MAX_SAMPLE_INDEX`).
///
/// # Safety
/// `controller` is null or points to an `NmpController`; `config` is null or points to a
/// configuration whose tables hold their lengths and outlive the controller.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_controller_init(
    controller: *mut NmpController,
    config: *const NmpControllerConfig,
) -> NmpStatus {
    if controller.is_null() {
        return NMP_ERROR_NULL;
    }
    let p = controller.cast::<u64>();
    if config.is_null() {
        // SAFETY: `p` points to an NmpController (the caller's contract): now uninitialized
        unsafe { p.write(0) };
        return NMP_ERROR_NULL;
    }
    // SAFETY: non-null, the caller's contract
    let c = unsafe { *config };
    // SAFETY: `p` points to an NmpController (the caller's contract), which holds any size
    unsafe {
        match c.n_sections {
            0..=2 => install(p, TAG_CONTROLLER_2, || two_dof::<2>(&c)),
            3 => install(p, TAG_CONTROLLER_3, || two_dof::<3>(&c)),
            4..=NMP_MAX_SECTIONS => install(p, TAG_CONTROLLER_6, || two_dof::<6>(&c)),
            _ => {
                p.write(0);
                NMP_ERROR_CAPACITY
            }
        }
    }
}

/// The controller of `c` with `S` sections (validated; see `nmp_controller_init`).
fn two_dof<const S: usize>(c: &NmpControllerConfig) -> Result<Controller<S>, NmpStatus> {
    // SAFETY: the tables' pointers and lengths are the caller's contract
    let u_ff = unsafe { table(c.u_ff, c.u_ff_len)? };
    let y_nominal = unsafe { table(c.y_nominal, c.y_nominal_len)? };
    if u_ff.len() != y_nominal.len() {
        return Err(NMP_ERROR_LENGTH);
    }
    finite(&[c.u_ff_final, c.y_nominal_final])?;
    if c.k0.unsigned_abs() > NMP_MAX_SAMPLE_INDEX as u64
        || c.start.unsigned_abs() > NMP_MAX_SAMPLE_INDEX as u64
    {
        return Err(NMP_ERROR_PARAMETER);
    }
    // as the simulator: identity pads; no section at all is a zero gain
    let mut fb = unsafe { sections::<S>(c.sections, c.n_sections, IDENTITY)? };
    if c.n_sections == 0 {
        fb[0] = ZERO;
    }
    let ff = TablePlayback::new(u_ff, c.k0, c.u_ff_final, c.start);
    let nominal = Nominal::Table(TablePlayback::new(
        y_nominal,
        c.k0,
        c.y_nominal_final,
        c.start,
    ));
    Ok(TwoDof::new(ff, nominal, fb))
}

/// The controller of size `S` inside `p`.
///
/// # Safety
/// `p` points to an `NmpController` whose tag is that of size `S`.
#[inline(always)]
unsafe fn sized<'a, const S: usize>(p: *mut u64) -> &'a mut Controller<S> {
    unsafe { &mut (*p.cast::<Slot<Controller<S>>>()).value }
}

/// The checked step, its parts written to `out`: `NMP_ERROR_NOT_FINITE` (the controller as it
/// was, `out` not written) for a plant input or an error that would not be finite.
///
/// # Safety
/// `out` is non-null and writable.
#[inline(always)]
unsafe fn step_two_dof<const S: usize>(
    t: &mut TwoDof<'static, S, 1>,
    y: f64,
    out: *mut NmpStepParts,
) -> NmpStatus {
    let Some(u) = t.try_step(y) else {
        return NMP_ERROR_NOT_FINITE;
    };
    let (u_ff, u_fb) = t.last_parts();
    let y_nominal = t.last_nominal();
    // SAFETY: the caller's contract
    unsafe {
        out.write(NmpStepParts {
            u,
            u_ff,
            u_fb,
            y_nominal,
            feedback_error: y_nominal - y,
        })
    };
    NMP_OK
}

/// One control step: the measured output `y` of this sample in, the parts of the plant input
/// out (`out->u` is what to apply). Checked in this order: `NMP_ERROR_NULL` (`controller` or
/// `out`), `NMP_ERROR_UNINITIALIZED`, `NMP_ERROR_NOT_FINITE` (a NaN or infinite `y`, or a
/// plant input or an error `y_nominal - y` that would not be finite: the error or a feedback
/// state overflowed). On an error the controller is not advanced and `out` not written: hold
/// the last input, or stop. A feedback state that overflows while the plant input is still
/// finite is refused at the next step (the states are not checked one by one: that would
/// slow every step by a sixth).
///
/// # Safety
/// `controller` is null or points to an `NmpController`; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_controller_step(
    controller: *mut NmpController,
    y: f64,
    out: *mut NmpStepParts,
) -> NmpStatus {
    if controller.is_null() || out.is_null() {
        return NMP_ERROR_NULL;
    }
    let p = controller.cast::<u64>();
    // a NaN or infinite `y` makes the error `y_nominal - y` non-finite: the checked step
    // refuses it (the tables are finite)
    // SAFETY: `p` points to an NmpController (the caller's contract); its tag says which size
    // it holds; `out` is non-null
    unsafe {
        match p.read() {
            TAG_CONTROLLER_2 => step_two_dof(sized::<2>(p), y, out),
            TAG_CONTROLLER_3 => step_two_dof(sized::<3>(p), y, out),
            TAG_CONTROLLER_6 => step_two_dof(sized::<6>(p), y, out),
            _ => NMP_ERROR_UNINITIALIZED,
        }
    }
}

/// Sets the controller's feedback states below 1e-200 to zero (call every `NMP_FLUSH_EVERY`
/// samples).
///
/// # Safety
/// `controller` is null or points to an `NmpController`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_controller_flush_tiny(controller: *mut NmpController) -> NmpStatus {
    if controller.is_null() {
        return NMP_ERROR_NULL;
    }
    let p = controller.cast::<u64>();
    // SAFETY: as in `nmp_controller_step`
    unsafe {
        match p.read() {
            TAG_CONTROLLER_2 => sized::<2>(p).flush_tiny(),
            TAG_CONTROLLER_3 => sized::<3>(p).flush_tiny(),
            TAG_CONTROLLER_6 => sized::<6>(p).flush_tiny(),
            _ => return NMP_ERROR_UNINITIALIZED,
        }
    }
    NMP_OK
}

// ---------------------------------------------------------------------------------------------
// the plant's state space

/// Builds the sampled plant `x+ = A x + B u`, `y = C x + D u` of order `n` into `plant`, zero
/// state: `a` row-major `n × n`, `b` and `c` of length `n`.
///
/// Errors: `NMP_ERROR_NULL`, `NMP_ERROR_LENGTH` (`n = 0`), `NMP_ERROR_CAPACITY`
/// (`n > NMP_MAX_ORDER`), `NMP_ERROR_NOT_FINITE`.
///
/// # Safety
/// `plant` is null or points to an `NmpStateSpace`; `a` (`n*n`), `b`, `c` (`n`) are null or
/// readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_state_space_init(
    plant: *mut NmpStateSpace,
    n: usize,
    a: *const f64,
    b: *const f64,
    c: *const f64,
    d: f64,
) -> NmpStatus {
    if plant.is_null() {
        return NMP_ERROR_NULL;
    }
    unsafe {
        install(plant.cast(), TAG_STATE_SPACE, || {
            if n > NMP_MAX_ORDER {
                return Err(NMP_ERROR_CAPACITY);
            }
            let a = table(a, n * n)?;
            let b = table(b, n)?;
            let c = table(c, n)?;
            finite(&[d])?;
            Plant::new(a, b, c, d).map_err(rt)
        })
    }
}

/// The output before this sample's input acts, `C x` (what a sensor reads at the sample).
/// `NMP_ERROR_NOT_FINITE` when it would not be finite (`C x` overflowed; `y` not written).
///
/// # Safety
/// `plant` is null or points to an `NmpStateSpace`; `y` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_state_space_output(
    plant: *const NmpStateSpace,
    y: *mut f64,
) -> NmpStatus {
    // SAFETY: the caller's contract (the block is only read)
    let p = match unsafe { block::<Plant>(plant.cast_mut().cast(), TAG_STATE_SPACE) } {
        Ok(p) => p,
        Err(e) => return e,
    };
    if y.is_null() {
        return NMP_ERROR_NULL;
    }
    let v = p.output();
    if !v.is_finite() {
        return NMP_ERROR_NOT_FINITE;
    }
    // SAFETY: non-null, the caller's contract
    unsafe { y.write(v) };
    NMP_OK
}

/// The output with the feedthrough of the input `u`, `C x + D u` (what `nmp simulate`
/// records as `y`). `NMP_ERROR_NOT_FINITE` for a NaN or infinite `u`, or an output that would
/// not be finite (`y` not written).
///
/// # Safety
/// As `nmp_state_space_output`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_state_space_output_with_input(
    plant: *const NmpStateSpace,
    u: f64,
    y: *mut f64,
) -> NmpStatus {
    // SAFETY: the caller's contract (the block is only read)
    let p = match unsafe { block::<Plant>(plant.cast_mut().cast(), TAG_STATE_SPACE) } {
        Ok(p) => p,
        Err(e) => return e,
    };
    if y.is_null() {
        return NMP_ERROR_NULL;
    }
    if !u.is_finite() {
        return NMP_ERROR_NOT_FINITE;
    }
    let v = p.output() + p.feedthrough() * u;
    if !v.is_finite() {
        return NMP_ERROR_NOT_FINITE;
    }
    // SAFETY: non-null, the caller's contract
    unsafe { y.write(v) };
    NMP_OK
}

/// Advances the state under the input `u` held over the sample, `x <- A x + B u`.
/// `NMP_ERROR_NOT_FINITE` for a NaN or infinite `u`, or a state that would not be finite (it
/// overflowed): the state is not changed.
///
/// # Safety
/// `plant` is null or points to an `NmpStateSpace`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_state_space_advance(plant: *mut NmpStateSpace, u: f64) -> NmpStatus {
    // SAFETY: the caller's contract
    let p = match unsafe { block::<Plant>(plant.cast(), TAG_STATE_SPACE) } {
        Ok(p) => p,
        Err(e) => return e,
    };
    if !u.is_finite() || !p.try_advance(u) {
        return NMP_ERROR_NOT_FINITE;
    }
    NMP_OK
}

/// Sets the plant's states below 1e-200 to zero (call every `NMP_FLUSH_EVERY` samples).
///
/// # Safety
/// `plant` is null or points to an `NmpStateSpace`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_state_space_flush_tiny(plant: *mut NmpStateSpace) -> NmpStatus {
    // SAFETY: the caller's contract
    match unsafe { block::<Plant>(plant.cast(), TAG_STATE_SPACE) } {
        Ok(p) => {
            p.flush_tiny();
            NMP_OK
        }
        Err(e) => e,
    }
}

// ---------------------------------------------------------------------------------------------
// frame playback

/// Builds the multirate feedforward by frames (2.30)-(2.31): at the start of frame `j` the
/// `frame` inputs `u_j = G_next x_{j+1} + G_prev x_j` from the desired frame states (`states`:
/// `states_len / n` frames of `n` values, at least two), then one input per step;
/// `final_value` after the last frame. `g_next`, `g_prev`: `frame × n`, row-major
/// (`G_next = B_l^-1`, `G_prev = -B_l^-1 A^frame`). The arrays are borrowed.
///
/// Errors: `NMP_ERROR_NULL`, `NMP_ERROR_LENGTH` (`n = 0`, `states_len` not a multiple of `n`
/// or below `2 n`), `NMP_ERROR_CAPACITY` (`frame = 0` or above `NMP_MAX_FRAME`, `n` above
/// `NMP_MAX_ORDER`), `NMP_ERROR_NOT_FINITE`.
///
/// # Safety
/// `playback` is null or points to an `NmpFramePlayback`; the arrays are null or hold their
/// lengths and outlive the playback.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_frame_playback_init(
    playback: *mut NmpFramePlayback,
    states: *const f64,
    states_len: usize,
    n: usize,
    frame: usize,
    g_next: *const f64,
    g_prev: *const f64,
    final_value: f64,
) -> NmpStatus {
    if playback.is_null() {
        return NMP_ERROR_NULL;
    }
    unsafe {
        install(playback.cast(), TAG_FRAMES, || {
            if frame == 0 || frame > NMP_MAX_FRAME || n > NMP_MAX_ORDER {
                return Err(NMP_ERROR_CAPACITY);
            }
            if n == 0 || !states_len.is_multiple_of(n) || states_len < 2 * n {
                return Err(NMP_ERROR_LENGTH);
            }
            let states = table(states, states_len)?;
            let g_next = table(g_next, frame * n)?;
            let g_prev = table(g_prev, frame * n)?;
            finite(&[final_value])?;
            Frames::with_frame(states, n, frame, g_next, g_prev, final_value).map_err(rt)
        })
    }
}

/// The input of this sample; moves to the next. `NMP_ERROR_NOT_FINITE` when it would not be
/// finite (a frame's `G_next x_{j+1} + G_prev x_j` overflowed): `u` is not written and the
/// playback does not move on.
///
/// # Safety
/// `playback` is null or points to an `NmpFramePlayback`; `u` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_frame_playback_step(
    playback: *mut NmpFramePlayback,
    u: *mut f64,
) -> NmpStatus {
    // SAFETY: the caller's contract
    let p = match unsafe { block::<Frames>(playback.cast(), TAG_FRAMES) } {
        Ok(p) => p,
        Err(e) => return e,
    };
    if u.is_null() {
        return NMP_ERROR_NULL;
    }
    match p.try_step() {
        Some(v) => {
            // SAFETY: non-null, the caller's contract
            unsafe { u.write(v) };
            NMP_OK
        }
        None => NMP_ERROR_NOT_FINITE,
    }
}

// ---------------------------------------------------------------------------------------------
// Smith predictors

/// Builds the (modified) Smith predictor of Fig. 7.6: its correction
/// `gain · HPF · (ŷ - ŷ(t - delay))`, `ŷ = P_n u`, is added to the measured output. `model`:
/// the delay-free nominal plant as `n_model` sections (1 to `NMP_MAX_SECTIONS`);
/// `delay_samples`: the nominal delay in samples (fractional: cubic Lagrange read-out), at
/// least 0 and below `NMP_MAX_DELAY - 2`; `hpf`: the high-pass section `s/(s+ε)` of the
/// modified predictor, or null. The Smith predictor of Fig. 7.5 is `gain = 1`, `hpf = NULL`.
///
/// Errors: `NMP_ERROR_NULL`, `NMP_ERROR_LENGTH` (`n_model = 0`), `NMP_ERROR_CAPACITY`,
/// `NMP_ERROR_NOT_FINITE`, `NMP_ERROR_PARAMETER` (a negative delay).
///
/// # Safety
/// `smith` is null or points to an `NmpSmithPredictor`; `model` is null or holds `n_model`
/// sections; `hpf` is null or readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_smith_init(
    smith: *mut NmpSmithPredictor,
    model: *const NmpSection,
    n_model: usize,
    delay_samples: f64,
    gain: f64,
    hpf: *const NmpSection,
) -> NmpStatus {
    if smith.is_null() {
        return NMP_ERROR_NULL;
    }
    unsafe {
        install(smith.cast(), TAG_SMITH, || {
            if n_model == 0 {
                return Err(if model.is_null() {
                    NMP_ERROR_NULL
                } else {
                    NMP_ERROR_LENGTH
                });
            }
            let model = sections::<NMP_MAX_SECTIONS>(model, n_model, IDENTITY)?;
            finite(&[delay_samples, gain])?;
            if delay_samples < 0.0 {
                return Err(NMP_ERROR_PARAMETER);
            }
            let hpf = if hpf.is_null() {
                None
            } else {
                Some((*hpf).biquad()?)
            };
            Smith::new(model, delay_samples, gain, hpf).map_err(rt)
        })
    }
}

/// Feeds the plant input `u` of this sample; writes the correction to add to the measured
/// output. `NMP_ERROR_NOT_FINITE` for a NaN or infinite `u`, or a correction that would not be
/// finite (a state that overflowed): nothing changes.
///
/// # Safety
/// `smith` is null or points to an `NmpSmithPredictor`; `correction` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_smith_step(
    smith: *mut NmpSmithPredictor,
    u: f64,
    correction: *mut f64,
) -> NmpStatus {
    // SAFETY: the caller's contract
    unsafe { scalar_step(smith.cast(), TAG_SMITH, u, correction, Smith::try_step) }
}

// ---------------------------------------------------------------------------------------------
// the wave cancellation filter and the wave model

fn read_chamber(c: *const NmpChamber) -> Result<Chamber, NmpStatus> {
    if c.is_null() {
        return Err(NMP_ERROR_NULL);
    }
    // SAFETY: non-null, the caller's contract
    let c = unsafe { *c };
    finite(&[c.c0, c.length, c.position, c.k1, c.k2])?;
    Ok(Chamber {
        c0: c.c0,
        length: c.length,
        position: c.position,
        k1: c.k1,
        k2: c.k2,
    })
}

/// Builds the wave cancellation filter (8.34) of `chamber` sampled at `ts` \[s\], delays read
/// by Lagrange interpolation of odd order `order` (1 to 7; 3 is the usual).
///
/// Errors: `NMP_ERROR_NULL`, `NMP_ERROR_NOT_FINITE` (a NaN or infinite parameter, or one of
/// the filter's coefficients that overflowed: a `k1` near 0, a `ts` near the smallest
/// double), `NMP_ERROR_PARAMETER` (a chamber parameter out of its range, `ts ≤ 0`, an even or
/// out-of-range order),
/// `NMP_ERROR_CAPACITY` (a round trip `2 length / c0` of `NMP_MAX_DELAY` samples or more).
///
/// # Safety
/// `filter` is null or points to an `NmpWaveFilter`; `chamber` is null or readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_wave_filter_init(
    filter: *mut NmpWaveFilter,
    chamber: *const NmpChamber,
    ts: f64,
    order: usize,
) -> NmpStatus {
    // SAFETY: the caller's contract
    unsafe {
        wave_init(
            filter.cast(),
            TAG_WAVE_FILTER,
            chamber,
            ts,
            order,
            WaveFilter::new,
            WaveFilter::is_finite,
        )
    }
}

/// One sample of the filter: the command `u` in, the filtered command out (Pa/s).
/// `NMP_ERROR_NOT_FINITE` for a NaN or infinite `u`, or an output that would not be finite:
/// nothing changes.
///
/// # Safety
/// `filter` is null or points to an `NmpWaveFilter`; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_wave_filter_step(
    filter: *mut NmpWaveFilter,
    u: f64,
    out: *mut f64,
) -> NmpStatus {
    // SAFETY: the caller's contract
    unsafe { scalar_step(filter.cast(), TAG_WAVE_FILTER, u, out, WaveFilter::try_step) }
}

/// Builds the discrete damped wave model (8.25) of `chamber` at `ts` (as
/// `nmp_wave_filter_init`; the model's delays are longer: `2 length - position` over `c0`).
///
/// # Safety
/// `model` is null or points to an `NmpWaveChamber`; `chamber` is null or readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_wave_chamber_init(
    model: *mut NmpWaveChamber,
    chamber: *const NmpChamber,
    ts: f64,
    order: usize,
) -> NmpStatus {
    // SAFETY: the caller's contract
    unsafe {
        wave_init(
            model.cast(),
            TAG_WAVE_CHAMBER,
            chamber,
            ts,
            order,
            WaveModel::new,
            WaveModel::is_finite,
        )
    }
}

/// One sample of the model: the valve's pressure-rate command in \[Pa/s\], the sensor's
/// pressure out \[Pa\]. `NMP_ERROR_NOT_FINITE` for a NaN or infinite `u`, or a pressure that
/// would not be finite: nothing changes.
///
/// # Safety
/// `model` is null or points to an `NmpWaveChamber`; `pressure` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_wave_chamber_step(
    model: *mut NmpWaveChamber,
    u: f64,
    pressure: *mut f64,
) -> NmpStatus {
    // SAFETY: the caller's contract
    unsafe {
        scalar_step(
            model.cast(),
            TAG_WAVE_CHAMBER,
            u,
            pressure,
            WaveModel::try_step,
        )
    }
}

// ---------------------------------------------------------------------------------------------
// section constructors

/// Writes the section `build` makes of the finite `args` to `out` (the constructors below).
fn section_out(
    out: *mut NmpSection,
    args: &[f64],
    build: impl FnOnce() -> Result<Biquad, nmp_rt::RtError>,
) -> NmpStatus {
    if out.is_null() {
        return NMP_ERROR_NULL;
    }
    if let Err(e) = finite(args) {
        return e;
    }
    match build() {
        Ok(b) => {
            let s = NmpSection::from_biquad(b);
            if s.biquad().is_err() {
                return NMP_ERROR_NOT_FINITE;
            }
            // SAFETY: non-null, the caller's contract
            unsafe { out.write(s) };
            NMP_OK
        }
        Err(e) => rt(e),
    }
}

/// The PID `kp + ki/s + kd s/(1 + s tf)` discretized by Tustin at `ts` \[s\] as one section.
/// `NMP_ERROR_NOT_FINITE` for a NaN or infinite argument or coefficient,
/// `NMP_ERROR_PARAMETER` for `tf ≤ 0` or `ts ≤ 0`.
///
/// # Safety
/// `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_section_pid(
    kp: f64,
    ki: f64,
    kd: f64,
    tf: f64,
    ts: f64,
    out: *mut NmpSection,
) -> NmpStatus {
    section_out(out, &[kp, ki, kd, tf, ts], || {
        nmp_rt::pid::pid(kp, ki, kd, tf, ts)
    })
}

/// The notch `(s² + 2 ζz ω s + ω²)/(s² + 2 ζp ω s + ω²)` at `hz` (depth `ζz/ζp`), Tustin at
/// `ts` prewarped at `hz`. `NMP_ERROR_NOT_FINITE` for a NaN or infinite argument or
/// coefficient, `NMP_ERROR_PARAMETER` for `ζz < 0`, `ζp ≤ 0`, `ts ≤ 0`, `hz` outside
/// `(0, Nyquist)`.
///
/// # Safety
/// `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_section_notch(
    hz: f64,
    zeta_zero: f64,
    zeta_pole: f64,
    ts: f64,
    out: *mut NmpSection,
) -> NmpStatus {
    section_out(out, &[hz, zeta_zero, zeta_pole, ts], || {
        nmp_rt::pid::notch(hz, zeta_zero, zeta_pole, ts)
    })
}

/// The lead `(1 + s √r/ω)/(1 + s/(√r ω))` centred on `hz` with ratio `r ≥ 1`, Tustin at `ts`
/// prewarped at `hz`. `NMP_ERROR_NOT_FINITE` for a NaN or infinite argument or coefficient,
/// `NMP_ERROR_PARAMETER` for `r < 1`, `ts ≤ 0`, `hz` outside `(0, Nyquist)`.
///
/// # Safety
/// `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_section_lead(
    hz: f64,
    ratio: f64,
    ts: f64,
    out: *mut NmpSection,
) -> NmpStatus {
    section_out(out, &[hz, ratio, ts], || nmp_rt::pid::lead(hz, ratio, ts))
}

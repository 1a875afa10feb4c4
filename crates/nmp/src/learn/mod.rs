//! Learning from trials: iterative learning control (ILC) on the feedforward, the algorithms
//! behind `nmp learn` (its request and record are `nmp::study::learn`'s).
//!
//! - [`model`]: the nominal loop from the feedforward to the output ([`LoopModel`]);
//! - [`law`]: the learning laws ([`NormOptimal`], [`LawKind`], [`default_law`]);
//! - [`mod@contraction`]: the one-trial amplification on the plants and on a measured FRF
//!   ([`contraction()`], [`MeasuredLoop`]) and how a law is adjusted until it contracts
//!   ([`settle`]);
//! - [`trial`]: trials, simulated on a plant ([`run_trials`]) or measured on the machine
//!   ([`next_from_trial`]).
//!
//! PPTC is exact on its model, and the model is never exact: on stage-case8 at ±3 % natural
//! frequency its largest error grows from nanometres to tens of micrometres. A machine that
//! repeats a move closes that gap from its own trials (the dissertation's references [123, 124]
//! and the repetitive PTC of Fig. 1.11): after each trial the measured error corrects the next
//! trial's feedforward.
//!
//! # The learning model
//!
//! The map from the feedforward input to the output of the nominal 2-DOF loop (Fig. 2.4) with
//! the user's feedback ([`crate::control::feedforward_loop`]): `x⁺ = A x + B u_ff`, `y = C x`,
//! the sampled plant's states and the controller's. Over a trial of `N` samples it is the
//! lower-triangular Toeplitz operator `G`: a change `Δu` of the feedforward changes the output
//! by `G Δu` and the error `e = r - y` by `-G Δu`, whatever the reference and the nominal output
//! the feedback tracks (they enter the loop additively).
//!
//! # The law: norm-optimal ILC
//!
//! The next trial's input minimizes, on the model,
//!
//! ```text
//! J(Δu) = ‖e_k - G Δu‖² + β_Δ g² ‖Δu‖² + β_u g² ‖u_k + Δu‖²,   u_{k+1} = u_k + Δu,
//! ```
//!
//! `g` the largest gain of `G` over frequency (so that the weights `β` are dimensionless):
//! `Δu = (GᵀG + (β_Δ + β_u) g² I)⁻¹ (Gᵀ e_k - β_u g² u_k)`. On the model the error never grows
//! (`Δu = 0` is a candidate), and the weights regularize what `G` does not reach: the first
//! samples of a trial, whose directions the plant's unstable zeros make unreachable (singular
//! values of `G` down to 1e-21 on stage-case8), and the last ones, where an input acts on
//! nothing the trial sees.
//!
//! The update is computed as the finite-horizon LQ problem it is ([`NormOptimal::update`]): a
//! backward Riccati recursion with its affine term, then one forward pass, `O(N n³)` time and
//! `O(N n)` memory for `n` loop states, never the `N × N` matrix. The dense lifted solution
//! ([`NormOptimal::update_dense`]) is the tests' oracle on short trials. A 100 000-sample
//! trial's update takes 132 ms on the 2-core VM (`cargo run --release -p nmp --example
//! bench_learn`; nine loop states).
//!
//! # Convergence on the plants
//!
//! On the model the law never lets the error grow; on another plant it may. For each true
//! plant of a study the one-trial amplification of long trials, `max_ω |1 - G_true L|`
//! ([`contraction()`]), is computed before the trials (`contraction`, `contraction_hz` in the
//! record: the worst plant). Where it is not below 1 and the user set no gain, the learning gain
//! `γ` is lowered in turn ([`LOWER_GAINS`]), then the change weight raised (up to
//! [`MAX_CHANGE_WEIGHT`]), and `notes` say so. A gain below 1 is tried first because it keeps
//! the learning fast where the model is right: on `gantry:lm=0.3` at ±3 % the gain 1 gives 1.047
//! at 33 Hz (the true loop's gain there twice the model's on some plant), 0.9 gives 0.981 and
//! the median falls from 80 µm to 0.53 nm in ten trials, where raising the change weight until
//! the bound held (1e-2) left 8.2 µm. Where nothing brings it below 1 (the true loop's phase
//! more than 90° from the model's), the note says so; the study is not refused, because the
//! bound is sufficient, not necessary, and the trials it runs show what happens.
//!
//! # The weights, measured
//!
//! On stage-case8 at ±3 % natural frequency (`nmp learn --plant stage-case8 --perturb wn=3%
//! --samples 50 --seed 1 --trials 10`, the automatic PID), the median over the plants of the
//! largest true error on the samples after ten trials, from 79.6 µm at trial 0:
//!
//! | `β_Δ` (no noise) | 1e-8 | 1e-10 | 1e-12 |
//! |---|---|---|---|
//! | trial 10 | 3.95 nm | 0.27 nm | 1.0e-15 m |
//! | monotone plants | 100 % | 100 % | 92 % |
//!
//! | `β_Δ` (2 nm RMS sensor) | 1e-10 | 1e-9 | 1e-8 | 1e-7 | 1e-6 |
//! |---|---|---|---|---|---|
//! | median | 5.39 nm | 4.62 nm | 4.95 nm | 5.67 nm | 16.8 nm |
//! | worst plant | 8.90 nm | 10.0 nm | 7.42 nm | 9.21 nm | 43.5 nm |
//!
//! So [`default_law`] takes `β_Δ = 1e-10` without noise (near the inverse, monotone on every
//! plant; 1e-12 reaches the rounding floor but lets 8 % of the plants rise once) and 1e-8 with
//! noise (each trial corrects less of the noise it measured: the best worst case). An input
//! weight `β_u` biases the whole move's input towards zero: with noise, 1e-6 left 2.4 µm and
//! 1e-4 diverged on 4 % of the plants; the default is 0. The intersample error (4.7-8 nm)
//! stays above the samples': the trials measure only the samples.
//!
//! # The laws compared: why norm-optimal is the default
//!
//! The inversion-based law (`--law inverse`, [`LawKind::Inverse`]) takes `Δu = γ G⁺ Q e`:
//! `G⁺` the lifted pseudo-inverse of the nominal loop in its Tikhonov form (the same Riccati
//! update at `β_Δ` = [`INVERSE_REGULARIZATION`], which cuts the directions a trial cannot
//! reach), `γ` the learning gain and `Q` an optional zero-phase low-pass on the error
//! (`--error-filter HZ`). Both laws on the same studies (`nmp learn --plant P --perturb wn=3%
//! --samples 50 --seed 1 --trials 10 [--noise 2e-9] [--law inverse] [--learning-gain G]
//! [--error-filter HZ]`; median / worst plant of the largest error on the samples after ten
//! trials, the median on the intersample grid, the plants whose `‖e‖₂` never rose):
//!
//! | case | norm-optimal (default) | inverse, `γ` = 1 | inverse, `γ` = 0.5 | inverse, `Q` at 200 Hz |
//! |---|---|---|---|---|
//! | stage-case8, no noise | 0.27 / 0.28 nm, 4.7 nm, 100 % | 1.0e-15 m / 9.6 pm, 4.7 nm, 96 % | | 275 / 540 nm, 480 nm, 100 % |
//! | stage-case8, 2 nm sensor | 4.95 / 7.42 nm, 8.1 nm | 7.6 / 21 nm, 10.4 nm | 78 / 641 nm | 275 / 539 nm |
//! | the same, 30 trials | 4.63 / 5.62 nm, 6.8 nm | 7.2 / 17 nm, 9.1 nm | 4.36 / 8.0 nm, 5.5 nm | |
//! | gantry:lm=0.3, no noise (`γ` lowered to 0.9 by the check) | 0.54 / 1.8 nm, 100 % | 0.013 / 1.8 nm, 100 % | | |
//! | gantry:lm=0.3, 2 nm sensor | 4.33 / 5.67 nm | 7.16 / 14.7 nm (`γ` 1 given: amplification 1.047 at 33 Hz) | | |
//!
//! The inverse reaches the rounding floor on the samples without noise, where norm-optimal
//! stops at a fraction of a nanometre; but it lets 4 % of the plants' `‖e‖₂` rise on some trial,
//! it copies the sensor's noise whole into the next trial (7.6 nm against 4.95 after ten trials,
//! 21 nm against 7.4 on the worst plant), and a lower gain that averages the noise (0.5: 4.36 nm
//! after 30 trials) converges too slowly for ten (78 nm). The error filter never helps on these
//! plants: the error of a mismatched resonance lies partly above any cutoff that the loop
//! passes, and what `Q` stops is never learned (0.1-0.6 µm left at 100-400 Hz); it is there for
//! a loop whose true phase leaves the model's at high frequency, where the check of the
//! section above finds an amplification that no gain removes. Norm-optimal is monotone on every
//! plant, holds the noise best at both horizons and needs no filter: it is the default. The
//! inverse's gain is 1 with or without noise (the better of the two at ten trials).

pub mod contraction;
mod filter;
pub mod law;
pub mod model;
pub mod trial;

pub use contraction::{
    CONTRACTION_SLACK, LOWER_GAINS, MAX_CHANGE_WEIGHT, MeasuredLoop, contraction, contraction_on,
    settle,
};
pub use law::{
    DEFAULT_CHANGE_WEIGHT, DEFAULT_CHANGE_WEIGHT_NOISY, DEFAULT_INPUT_WEIGHT_NOISY,
    INVERSE_REGULARIZATION, LawKind, NormOptimal, default_law,
};
pub use model::{GRID_POINTS, LoopModel};
pub use trial::{NextTrial, PlantTrial, PlantTrials, TrialRun, next_from_trial, run_trials};

#[cfg(test)]
mod tests;

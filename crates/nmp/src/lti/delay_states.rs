//! An input delay in samples: whole samples and a fraction ([`split_delay`]), and the bound on
//! the samples a sampled delayed model carries as states ([`check_delay_states`]).

use super::LtiError;

/// `delay = d T + θ` with `d` whole samples and `0 ≤ θ < T` (a delay within `1e-9 T` of a whole
/// number of samples is that number).
pub fn split_delay(delay: f64, ts: f64) -> (usize, f64) {
    let k = delay / ts;
    let d = (k + 1e-9).floor().max(0.0);
    let theta = (delay - d * ts).max(0.0);
    if theta <= 1e-9 * ts {
        (d as usize, 0.0)
    } else {
        (d as usize, theta)
    }
}

/// The most samples of input delay a sampled delayed model carries
/// (`ZohSimulator::with_delay`, `c2d_zoh_zpk_delayed`): it
/// holds one state (one pole at the origin) a sample in dense matrices, so that a delay of `m`
/// samples costs `(n + m)²` numbers and `(n + m)³` operations a solve. Beyond it (a delay of
/// 1e6 s asked 2.5e9 states and ended in a failed allocation) the model is refused.
pub const MAX_DELAY_STATES: usize = 1000;

/// Refuses an input delay of more than `limit` samples (whole samples, and one more for a
/// fraction, as [`split_delay`] counts them) at the sampling period `ts`, before anything is
/// sized by it; `holder` ends the message ("the sampled delayed model holds"). `delay` must be
/// finite and `>= 0`, `ts` positive and finite.
pub fn check_delay_states(delay: f64, ts: f64, limit: usize, holder: &str) -> Result<(), LtiError> {
    let ts = super::Discrete::new(ts)?.period();
    if !(delay.is_finite() && delay >= 0.0) {
        return Err(LtiError::InvalidArgument(format!(
            "the input delay must be a finite number of seconds >= 0, got {delay}"
        )));
    }
    let samples = delay / ts;
    // compared before `split_delay` casts it to a count
    let states = if samples > limit as f64 + 1.0 {
        f64::INFINITY
    } else {
        let (d, theta) = split_delay(delay, ts);
        (d + usize::from(theta > 0.0)) as f64
    };
    if states > limit as f64 {
        return Err(LtiError::DelayTooLong {
            delay,
            ts,
            samples,
            limit,
            holder: holder.to_string(),
        });
    }
    Ok(())
}

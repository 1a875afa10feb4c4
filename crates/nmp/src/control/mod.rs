//! Feedback control: the PID with a second-order shaping filter of Section 2.6.3, designed
//! automatically for a stated phase margin on the exact discrete loop.
//!
//! The controller (continuous prototype, then Tustin prewarped at the crossover):
//!
//! `C(s) = K · (s + ω_c/5)/s · (1 + s/(ω_c/3))/(1 + s/(3ω_c)) · ω_f²/(s² + 2·0.7·ω_f s + ω_f²)`,
//! `ω_f = 8 ω_c`: a PI, a lead of ratio 9 centred on the crossover (the filtered D part) and a
//! second-order low-pass shaping filter. For a candidate crossover `ω_c`, `K` puts
//! `|L(e^{jω_c T})| = 1`; the design takes the highest `ω_c` (on a fine logarithmic grid,
//! refined by bisection) at which the discrete loop `L = P_zoh C_tustin` is stable with the
//! requested phase margin and at least 6 dB of gain margin.
//!
//! (See [`design_pid`] for the search: the corner placement `ω_c` and the gain are searched
//! jointly, keeping the design with the widest feedback band.) The default margin, 37°, lies in the
//! 35-40° range of Fig. 2.19 (designed there: 37.2° at 2.8 Hz, 14.2 dB at 10 Hz).

use crate::lti::freq::{Margins, margins};
use crate::lti::sos::{Section, to_sections};
use crate::lti::{Continuous, Discrete, LtiError, Tf, Zpk, c2d_zoh_zpk, tustin};
use crate::plants::Plant;
use crate::poly::Poly;
use serde::Serialize;

/// Default phase margin \[deg\].
pub const DEFAULT_PHASE_MARGIN_DEG: f64 = 37.0;
/// Minimum gain margin accepted by the design \[dB\].
pub const MIN_GAIN_MARGIN_DB: f64 = 6.0;

/// Errors of feedback design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The LTI layer failed.
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// No crossover achieves the requested margins.
    #[error(
        "no PID crossover between {lo_hz:.3} and {hi_hz:.3} Hz gives a stable loop with {pm_deg}° phase margin and {MIN_GAIN_MARGIN_DB} dB gain margin; ask for a smaller phase margin"
    )]
    Unachievable {
        /// Requested phase margin.
        pm_deg: f64,
        /// Lowest crossover tried \[Hz\].
        lo_hz: f64,
        /// Highest crossover tried \[Hz\].
        hi_hz: f64,
    },
    /// Bad request.
    #[error("{0}")]
    InvalidArgument(String),
}

/// A designed feedback controller.
#[derive(Debug, Clone, Serialize)]
pub struct PidDesign {
    /// Achieved gain crossover (the one that sets the phase margin) [rad/s].
    pub crossover_rad_s: f64,
    /// The frequency the controller's corners are placed around [rad/s].
    pub shape_rad_s: f64,
    /// Gain `K`.
    pub gain: f64,
    /// Achieved margins of the discrete loop.
    pub margins: Margins,
    /// Requested phase margin \[deg\].
    pub target_phase_margin_deg: f64,
    /// Biquad sections of the discrete controller.
    pub sections: Vec<Section>,
    /// The discrete controller.
    #[serde(skip)]
    pub discrete: Zpk<Discrete>,
    /// The continuous prototype.
    #[serde(skip)]
    pub continuous: Tf<Continuous>,
}

fn prototype(wc: f64, k: f64) -> Result<Tf<Continuous>, LtiError> {
    let d = |v: &[f64]| Poly::from_descending(v);
    let wi = wc / 5.0;
    let wz = wc / 3.0;
    let wp = 3.0 * wc;
    let wf = 8.0 * wc;
    let num = &(&d(&[1.0, wi]) * &d(&[1.0 / wz, 1.0])) * &Poly::constant(wf * wf * k);
    let den = &(&(&d(&[1.0, 0.0]) * &d(&[1.0 / wp, 1.0])) * &d(&[1.0, 2.0 * 0.7 * wf, wf * wf]))
        * &Poly::constant(1.0);
    Tf::new(num, den)
}

struct Candidate {
    margins: Margins,
    ok: bool,
    bandwidth: f64,
}

/// Margins, stability and feedback band (first gain crossover) of the loop with crossover parameter `wc`
/// and gain `k`.
/// The sampled plant: its discrete ZPK form for the loop's frequency response and its ZOH
/// state space for the closed-loop poles.
struct Sampled {
    zpk: Zpk<Discrete>,
    phi: nalgebra::DMatrix<f64>,
    gamma: nalgebra::DVector<f64>,
    c: nalgebra::RowDVector<f64>,
}

/// Closed-loop stability from the eigenvalues of the closed-loop state matrix
/// `[[Φ - Γ D_c c, Γ C_c], [-B_c c, A_c]]` (balanced): the roots of `den_P den_C + num_P num_C`
/// in polynomial form are not accurate enough once the plant's order passes ten (poles
/// clustered at z = 1), and called unstable loops stable.
fn closed_loop_stable(p: &Sampled, c: &Tf<Discrete>) -> Result<bool, LtiError> {
    let cs = crate::lti::Ss::from_tf(c)?;
    let (np, nc) = (p.phi.nrows(), cs.order());
    let n = np + nc;
    let dc = cs.d();
    let mut a = nalgebra::DMatrix::zeros(n, n);
    for i in 0..np {
        for j in 0..np {
            a[(i, j)] = p.phi[(i, j)] - p.gamma[i] * dc * p.c[j];
        }
        for j in 0..nc {
            a[(i, np + j)] = p.gamma[i] * cs.c()[j];
        }
    }
    for i in 0..nc {
        for j in 0..np {
            a[(np + i, j)] = -cs.b()[i] * p.c[j];
        }
        for j in 0..nc {
            a[(np + i, np + j)] = cs.a()[(i, j)];
        }
    }
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut a);
    let eig = a.complex_eigenvalues();
    Ok(eig.iter().all(|z| z.is_finite() && z.norm() < 1.0))
}

fn evaluate(sp: &Sampled, wc: f64, k: f64, ts: f64, pm: f64) -> Result<Candidate, LtiError> {
    let p_d = &sp.zpk;
    let c_tf = tustin(&prototype(wc, k)?, ts, Some(wc))?;
    let c = c_tf.to_zpk()?;
    let l = |w: f64| p_d.freq_response(w) * c.freq_response(w);
    let nyq = std::f64::consts::PI / ts;
    let m = margins(&l, nyq * 1e-6, nyq * 0.999_999, 2500);
    let stable = closed_loop_stable(sp, &c_tf)?;
    let ok = stable
        && m.phase_margin_deg.is_some_and(|p| p >= pm)
        && m.gain_margin_db.is_none_or(|g| g >= MIN_GAIN_MARGIN_DB);
    // the first frequency where |L| drops below 1: the band where feedback acts
    let grid = crate::lti::logspace(nyq * 1e-6, nyq, 2500);
    let first_crossover = grid
        .windows(2)
        .find(|w| l(w[0]).norm() >= 1.0 && l(w[1]).norm() < 1.0)
        .map(|w| w[0])
        .unwrap_or(0.0);
    Ok(Candidate {
        margins: m,
        ok,
        bandwidth: first_crossover,
    })
}

/// Designs the PID for `plant` at sampling period `ts` with phase margin `pm_deg`.
///
/// Over a grid of shapes (`ω_c`) and gains around `|L(e^{jω_c T})| = 1`, the feasible design
/// (stable, phase margin `≥ pm_deg`, gain margin `≥ 6 dB`) whose loop gain stays above 1 up to
/// the highest frequency (first gain crossover) is kept, and its gain then raised by bisection
/// until a margin binds.
pub fn design_pid(plant: &Plant, ts: f64, pm_deg: f64) -> Result<PidDesign, ControlError> {
    if !(pm_deg.is_finite() && pm_deg > 0.0 && pm_deg < 90.0) {
        return Err(ControlError::InvalidArgument(format!(
            "the phase margin must lie between 0 and 90 degrees, got {pm_deg}"
        )));
    }
    let p_d = c2d_zoh_zpk(plant.zpk(), ts)?;
    let ss = crate::lti::Ss::from_tf(plant.tf())?;
    let (phi, gamma) = crate::lti::c2d::zoh_matrices(ss.a(), ss.b(), ts);
    let sp = Sampled {
        zpk: p_d.clone(),
        phi,
        gamma,
        c: ss.c().clone(),
    };
    let nyq = std::f64::consts::PI / ts;
    let lo = nyq * 1e-5;
    let hi = nyq / 12.0;
    let mut best: Option<(f64, f64, f64)> = None; // (wc, k, bandwidth)
    for &wc in &crate::lti::logspace(lo, hi, 48) {
        let c1 = tustin(&prototype(wc, 1.0)?, ts, Some(wc))?.to_zpk()?;
        let k1 = 1.0 / (p_d.freq_response(wc) * c1.freq_response(wc)).norm();
        for &f in &crate::lti::logspace(0.1, 10.0, 11) {
            let c = evaluate(&sp, wc, k1 * f, ts, pm_deg)?;
            if c.ok && best.is_none_or(|b| c.bandwidth > b.2) {
                best = Some((wc, k1 * f, c.bandwidth));
            }
        }
    }
    let (wc, k0, _) = best.ok_or(ControlError::Unachievable {
        pm_deg,
        lo_hz: lo / (2.0 * std::f64::consts::PI),
        hi_hz: hi / (2.0 * std::f64::consts::PI),
    })?;
    // raise the gain until a margin binds (within 0.1 %)
    let (mut a, mut b) = (k0, k0 * 10f64.powf(0.2));
    if evaluate(&sp, wc, b, ts, pm_deg)?.ok {
        a = b;
        b = a * 10f64.powf(0.2);
        while evaluate(&sp, wc, b, ts, pm_deg)?.ok && b < k0 * 1e3 {
            a = b;
            b *= 10f64.powf(0.2);
        }
    }
    while b / a > 1.001 {
        let mid = (a * b).sqrt();
        if evaluate(&sp, wc, mid, ts, pm_deg)?.ok {
            a = mid;
        } else {
            b = mid;
        }
    }
    let k = a;
    let c = evaluate(&sp, wc, k, ts, pm_deg)?;
    let continuous = prototype(wc, k)?;
    let discrete = tustin(&continuous, ts, Some(wc))?.to_zpk()?;
    let sections = to_sections(&discrete)?;
    Ok(PidDesign {
        crossover_rad_s: c.margins.gain_crossover_rad_s.unwrap_or(wc),
        shape_rad_s: wc,
        gain: k,
        margins: c.margins,
        target_phase_margin_deg: pm_deg,
        sections,
        discrete,
        continuous,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plants::from_spec;

    #[test]
    fn pid_on_stage_case8_meets_its_margins() {
        let p = from_spec("stage-case8").unwrap();
        let d = design_pid(&p, 400e-6, 37.0).unwrap();
        let pm = d.margins.phase_margin_deg.unwrap();
        let gm = d.margins.gain_margin_db.unwrap_or(f64::INFINITY);
        // one of the two margins binds
        assert!(pm >= 37.0 - 1e-6 && gm >= 6.0 - 1e-6, "pm {pm} gm {gm}");
        assert!(
            pm < 38.0 || gm < 6.5,
            "neither margin binds: pm {pm} gm {gm}"
        );
        assert!(d.margins.gain_margin_db.is_none_or(|g| g >= 6.0));
        eprintln!(
            "{:?} crossover {:.2} Hz",
            d.margins,
            d.crossover_rad_s / std::f64::consts::TAU
        );
        // a slow unstable zero at 140 rad/s keeps the crossover low (ω_c < a/2, Section 1.2.2)
        assert!(d.crossover_rad_s < 140.0);
    }

    #[test]
    fn bad_margin_is_refused() {
        let p = from_spec("stage-case1").unwrap();
        assert!(design_pid(&p, 400e-6, 95.0).is_err());
    }
}

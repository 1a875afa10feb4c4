//! Feedback control: the PID with a second-order shaping filter of Section 2.6.3, designed
//! automatically for a stated phase margin on the exact discrete loop.
//!
//! The controller (continuous prototype, then Tustin prewarped at the crossover):
//!
//! A controller the user brings is read by [`user`] and analysed the same way.
//!
//! `C(s) = K · (s + ω_c/5)/s · (1 + s/(ω_c/3))/(1 + s/(3ω_c)) · ω_f²/(s² + 2·0.7·ω_f s + ω_f²)`,
//! `ω_f = 8 ω_c`: a PI, a lead of ratio 9 centred on the crossover (the filtered D part) and a
//! second-order low-pass shaping filter. For a candidate crossover `ω_c`, `K` puts
//! `|L(e^{jω_c T})| = 1`; the design takes the highest `ω_c` (on a fine logarithmic grid,
//! refined by bisection) at which the discrete loop `L = P_zoh C_tustin` is stable with the
//! requested phase margin and at least 6 dB of gain margin.
//!
//! (See [`design_pid`] for the search: the corner placement `ω_c` and the gain are searched
//! jointly, keeping the design with the widest feedback band.) Where that shape cannot meet the
//! margins (its phase at crossover tops out near 32° on a double integrator), the shape itself
//! is searched: PI corner, lead ratio, one or two leads and the low-pass ([`PidShape`]), from
//! the mildest; a mass gets 37° with a lead of ratio 16, a triple integrator 30° with two leads.
//! Where no shape meets them, the best reachable phase margin (with the 6 dB gain margin) is
//! designed and run, and [`PidDesign::notes`] says so; where no corner in the usual band
//! stabilizes the loop, lower corners are searched ([`design_pid`]); only where none of that
//! stabilizes the loop is the design refused, and where a candidate's closed-loop eigenvalues
//! do not converge the answer is an internal error, not a refusal.
//!
//! Numerics: the candidate controllers are discretized root by root
//! ([`crate::lti::tustin_zpk`]) and judged on their sections as the runtime steps them
//! (`sections_state_space`), not on the companion form of the expanded transfer function:
//! with corners at `ω_c T` of 1e-5 the controller's poles lie within 1e-5 of `z = 1`, where the
//! expanded polynomial no longer places them (that form called every such loop unstable on a
//! plant of three 1 Hz modes, issue 24), and the polynomial map lost 2.2e-7 of the response
//! even at `ω_c T` = 1e-3.
//!
//! The default margin, 37°, lies in the 35-40° range of Fig. 2.19 (designed there: 37.2° at
//! 2.8 Hz, 14.2 dB at 10 Hz).

pub mod user;

use crate::lti::freq::{Margins, margins};
use crate::lti::sos::{Section, to_sections};
use crate::lti::{Continuous, Discrete, LtiError, Tf, Zpk, c2d_zoh_zpk, tustin_zpk};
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
    /// A numerical method stopped without an answer (not a verdict on the plant).
    #[error("{0}")]
    Internal(String),
    /// A user's controller that makes the closed loop unstable.
    #[error(
        "{controller} makes the closed loop unstable: closed-loop poles outside the unit circle {poles}"
    )]
    Unstable {
        /// The controller (its file).
        controller: String,
        /// The unstable closed-loop poles, in words.
        poles: String,
    },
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
    /// The controller's shape (`None` for a user's controller).
    pub shape: Option<PidShape>,
    /// Whether the requested margins were met (otherwise the best reachable was designed).
    pub margins_met: bool,
    /// What the design did beyond the defaults (another shape, margins not met).
    pub notes: Vec<String>,
    /// Biquad sections of the discrete controller.
    pub sections: Vec<Section>,
    /// The discrete controller.
    #[serde(skip)]
    pub discrete: Zpk<Discrete>,
    /// The continuous prototype (`None` for a user's discrete controller).
    #[serde(skip)]
    pub continuous: Option<Tf<Continuous>>,
    /// Where the controller comes from: `automatic`, or the user's file.
    pub source: String,
    /// The margin that stopped the gain's rise ([`binding_margin`]): `phase` where the phase
    /// margin sits at the one asked (within 0.5°), `gain` where the gain margin sits at
    /// [`MIN_GAIN_MARGIN_DB`] (within 0.1 dB) and the phase margin is above the one asked
    /// (stage-case8's PID: PM 89.3° where 37° was asked, GM 6.0 dB), `None` for a user's
    /// controller or where neither does.
    pub binding_margin: Option<&'static str>,
}

/// Which margin binds in `m` for a design asked `pm_deg` ([`PidDesign::binding_margin`]).
pub fn binding_margin(m: &Margins, pm_deg: f64) -> Option<&'static str> {
    match (m.phase_margin_deg, m.gain_margin_db) {
        (Some(pm), _) if pm <= pm_deg + 0.5 => Some("phase"),
        (_, Some(gm)) if gm <= MIN_GAIN_MARGIN_DB + 0.1 => Some("gain"),
        _ => None,
    }
}

/// The shape of the controller around its crossover parameter `ω_c`: PI corner `ρ ω_c`, one
/// or two leads of ratio `r` centred on `ω_c`, and the second-order low-pass at `f ω_c`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PidShape {
    /// PI corner as a fraction of `ω_c`.
    pub integral: f64,
    /// Ratio of each lead.
    pub lead_ratio: f64,
    /// Number of leads (1 is the PID's filtered D part; 2 adds a second lead).
    pub leads: usize,
    /// Low-pass corner as a multiple of `ω_c`.
    pub lowpass: f64,
}

/// The shape of Section 2.6.3's design: PI corner `ω_c/5`, one lead of ratio 9, low-pass at
/// `8 ω_c`.
pub const DEFAULT_SHAPE: PidShape = PidShape {
    integral: 0.2,
    lead_ratio: 9.0,
    leads: 1,
    lowpass: 8.0,
};

/// The shapes tried after [`DEFAULT_SHAPE`] when it cannot meet the margins (a mass needs more
/// lead than ratio 9 gives, a triple integrator two leads): by increasing phase at crossover.
const FALLBACK_SHAPES: [PidShape; 8] = [
    PidShape {
        integral: 0.15,
        lead_ratio: 16.0,
        leads: 1,
        lowpass: 10.0,
    },
    PidShape {
        integral: 0.1,
        lead_ratio: 30.0,
        leads: 1,
        lowpass: 12.0,
    },
    PidShape {
        integral: 0.1,
        lead_ratio: 60.0,
        leads: 1,
        lowpass: 15.0,
    },
    PidShape {
        integral: 0.1,
        lead_ratio: 9.0,
        leads: 2,
        lowpass: 10.0,
    },
    PidShape {
        integral: 0.08,
        lead_ratio: 16.0,
        leads: 2,
        lowpass: 12.0,
    },
    PidShape {
        integral: 0.05,
        lead_ratio: 30.0,
        leads: 2,
        lowpass: 15.0,
    },
    PidShape {
        integral: 0.05,
        lead_ratio: 60.0,
        leads: 2,
        lowpass: 20.0,
    },
    PidShape {
        integral: 0.03,
        lead_ratio: 100.0,
        leads: 2,
        lowpass: 25.0,
    },
];

fn prototype(wc: f64, k: f64, shape: &PidShape) -> Result<Zpk<Continuous>, LtiError> {
    use num_complex::Complex64 as C;
    let wi = shape.integral * wc;
    let sr = shape.lead_ratio.sqrt();
    let (wz, wp) = (wc / sr, wc * sr);
    let wf = shape.lowpass * wc;
    // the low-pass ω_f²/(s² + 2·0.7·ω_f s + ω_f²)
    let (re, im) = (-0.7 * wf, wf * (1.0f64 - 0.49).sqrt());
    let mut zeros = vec![C::new(-wi, 0.0)];
    let mut poles = vec![C::new(0.0, 0.0), C::new(re, im), C::new(re, -im)];
    for _ in 0..shape.leads {
        zeros.push(C::new(-wz, 0.0));
        poles.push(C::new(-wp, 0.0));
    }
    // K (s + ω_i) ω_f² Π(s/ω_z + 1) / (s (…) Π(s/ω_p + 1)) in ZPK form
    let gain = k * wf * wf * (wp / wz).powi(shape.leads as i32);
    Zpk::new(zeros, poles, gain)
}

/// The discrete controller of the search: [`prototype`] by Tustin prewarped at `ω_c`, root by
/// root ([`crate::lti::tustin_zpk`]).
fn discrete_prototype(
    wc: f64,
    k: f64,
    shape: &PidShape,
    ts: f64,
) -> Result<Zpk<Discrete>, LtiError> {
    tustin_zpk(&prototype(wc, k, shape)?, ts, Some(wc))
}

struct Candidate {
    margins: Margins,
    ok: bool,
    stable: bool,
    bandwidth: f64,
}

/// Margins, stability and feedback band (first gain crossover) of the loop with crossover parameter `wc`
/// and gain `k`.
/// The sampled plant: its discrete ZPK form for the loop's frequency response and its ZOH
/// state space for the closed-loop poles.
struct Sampled {
    zpk: Zpk<Discrete>,
    /// The sampled plant with its input delay ([`crate::lti::ZohSimulator::with_delay`]), where
    /// it has one: its response is not `zpk`'s times `e^{-jωτ}` for a fractional delay.
    delayed: Option<crate::lti::Ss<Discrete>>,
    /// The delayed model's responses computed so far, by the frequency's bits: the design
    /// evaluates every candidate controller on the same grids, and each state-space response
    /// is a complex solve (unmemoized, five sixths of the design's time on a delayed plant).
    delayed_memo: std::cell::RefCell<std::collections::HashMap<u64, num_complex::Complex64>>,
    phi: nalgebra::DMatrix<f64>,
    gamma: nalgebra::DVector<f64>,
    c: nalgebra::RowDVector<f64>,
    /// The sign of the plant's low-frequency gain, which the controller's gain takes (a plant
    /// with an odd number of unstable zeros and a positive leading coefficient has a negative
    /// static gain, and a positive feedback gain would destabilize it).
    sign: f64,
}

/// Closed-loop stability from the eigenvalues of the closed-loop state matrix
/// `[[Φ - Γ D_c c, Γ C_c], [-B_c c, A_c]]` (balanced): the roots of `den_P den_C + num_P num_C`
/// in polynomial form are not accurate enough once the plant's order passes ten (poles
/// clustered at z = 1), and called unstable loops stable.
fn closed_loop_stable(p: &Sampled, c: &[Section]) -> Result<bool, ControlError> {
    Ok(closed_loop_poles(p, c)?
        .iter()
        .all(|z| z.is_finite() && z.norm() < 1.0))
}

/// The eigenvalues of the closed-loop state matrix (see [`closed_loop_stable`]).
fn closed_loop_poles(
    p: &Sampled,
    c: &[Section],
) -> Result<Vec<num_complex::Complex64>, ControlError> {
    closed_loop_poles_of(&p.phi, &p.gamma, &p.c, c)
}

/// The state space `(A, b, c, d)` of a cascade of sections as the runtime steps them
/// (`nmp_rt::Biquad`, transposed direct form II: `y = b₀x + s₀`, `s₀⁺ = b₁x - a₁y + s₁`,
/// `s₁⁺ = b₂x - a₂y`), one state for a first-order section, each section's output the next
/// one's input.
///
/// The controller's stability is judged on this realization rather than on the companion form
/// of its expanded transfer function: a controller with corners far below the sampling rate
/// has poles within 1e-5 of `z = 1`, which the expanded polynomial's coefficients no longer
/// place (the companion form of such a PID on a plant with 1 Hz modes at 400 µs had unstable
/// eigenvalues at every gain); the sections are what runs.
#[allow(clippy::type_complexity)]
fn sections_state_space(
    sections: &[Section],
) -> (
    nalgebra::DMatrix<f64>,
    nalgebra::DVector<f64>,
    nalgebra::RowDVector<f64>,
    f64,
) {
    let mut a = nalgebra::DMatrix::<f64>::zeros(0, 0);
    let mut b = nalgebra::DVector::<f64>::zeros(0);
    let mut c = nalgebra::RowDVector::<f64>::zeros(0);
    let mut d = 1.0;
    for &[b0, b1, b2, a1, a2] in sections {
        // this section alone
        let second = a2 != 0.0 || b2 != 0.0;
        let (sa, sb) = if second {
            (
                nalgebra::DMatrix::from_row_slice(2, 2, &[-a1, 1.0, -a2, 0.0]),
                nalgebra::DVector::from_vec(vec![b1 - a1 * b0, b2 - a2 * b0]),
            )
        } else {
            (
                nalgebra::DMatrix::from_element(1, 1, -a1),
                nalgebra::DVector::from_element(1, b1 - a1 * b0),
            )
        };
        let m = sa.nrows();
        let mut sc = nalgebra::RowDVector::zeros(m);
        sc[0] = 1.0;
        // in series after the cascade so far: x_s⁺ = A_s x_s + b_s (c x + d u)
        let n = a.nrows();
        let mut a2m = nalgebra::DMatrix::zeros(n + m, n + m);
        a2m.view_mut((0, 0), (n, n)).copy_from(&a);
        a2m.view_mut((n, n), (m, m)).copy_from(&sa);
        a2m.view_mut((n, 0), (m, n)).copy_from(&(&sb * &c));
        let mut b2v = nalgebra::DVector::zeros(n + m);
        b2v.rows_mut(0, n).copy_from(&b);
        b2v.rows_mut(n, m).copy_from(&(&sb * d));
        let mut c2v = nalgebra::RowDVector::zeros(n + m);
        c2v.columns_mut(0, n).copy_from(&(&c * b0));
        c2v.columns_mut(n, m).copy_from(&sc);
        (a, b, c, d) = (a2m, b2v, c2v, b0 * d);
    }
    (a, b, c, d)
}

/// The closed-loop state matrix of the sampled plant `(Φ, Γ, c)` and the controller's sections
/// acting on `-y`: the plant's states first, then the controller's
/// ([`sections_state_space`]).
fn closed_loop_matrix(
    phi: &nalgebra::DMatrix<f64>,
    gamma: &nalgebra::DVector<f64>,
    cp: &nalgebra::RowDVector<f64>,
    c: &[Section],
) -> Result<nalgebra::DMatrix<f64>, LtiError> {
    let (ca, cb, cc, dc) = sections_state_space(c);
    let (np, nc) = (phi.nrows(), ca.nrows());
    let n = np + nc;
    let mut a = nalgebra::DMatrix::zeros(n, n);
    for i in 0..np {
        for j in 0..np {
            a[(i, j)] = phi[(i, j)] - gamma[i] * dc * cp[j];
        }
        for j in 0..nc {
            a[(i, np + j)] = gamma[i] * cc[j];
        }
    }
    for i in 0..nc {
        for j in 0..np {
            a[(np + i, j)] = -cb[i] * cp[j];
        }
        for j in 0..nc {
            a[(np + i, np + j)] = ca[(i, j)];
        }
    }
    Ok(a)
}

/// The eigenvalues of the closed-loop state matrix of the sampled plant `(Φ, Γ, c)` and the
/// controller `c`.
fn closed_loop_poles_of(
    phi: &nalgebra::DMatrix<f64>,
    gamma: &nalgebra::DVector<f64>,
    cp: &nalgebra::RowDVector<f64>,
    c: &[Section],
) -> Result<Vec<num_complex::Complex64>, ControlError> {
    let a = closed_loop_matrix(phi, gamma, cp, c)?;
    // balanced, with a bounded number of QR sweeps (nalgebra's unbounded iteration never
    // returned on a fitted model's closed loop)
    crate::lti::ss::eigenvalues(&a).map_err(|e| {
        ControlError::Internal(format!(
            "the eigenvalues of the closed loop's state matrix (order {}) did not converge: {e}",
            a.nrows()
        ))
    })
}

impl Sampled {
    /// The sampled plant's response at `w` \[rad/s\].
    fn response(&self, w: f64) -> num_complex::Complex64 {
        match &self.delayed {
            Some(ss) => *self
                .delayed_memo
                .borrow_mut()
                .entry(w.to_bits())
                .or_insert_with(|| ss.freq_response(w)),
            None => self.zpk.freq_response(w),
        }
    }
}

/// The sampled plant of [`design_pid`] and of a user's controller, its input delay included.
fn sampled(plant: &Plant, ts: f64) -> Result<Sampled, LtiError> {
    let p_d = c2d_zoh_zpk(plant.zpk(), ts)?;
    let (phi, gamma, c, delayed) = sampled_state(plant, ts)?;
    // the low-frequency sign: the ratio of the lowest non-zero coefficients
    let lowest = |p: &Poly| {
        p.coeffs()
            .iter()
            .copied()
            .find(|c| *c != 0.0)
            .unwrap_or(1.0)
    };
    let sign = (lowest(plant.tf().num()) / lowest(plant.tf().den())).signum();
    Ok(Sampled {
        zpk: p_d,
        delayed,
        delayed_memo: Default::default(),
        phi,
        gamma,
        c,
        sign,
    })
}

/// The sampled plant's state-space matrices `(Φ, Γ, c)`, its input delay included, and the
/// delayed model as a discrete system where it has a delay; a delay longer than the simulated
/// loop holds is refused ([`check_loop_states`]).
#[allow(clippy::type_complexity)]
fn sampled_state(
    plant: &Plant,
    ts: f64,
) -> Result<
    (
        nalgebra::DMatrix<f64>,
        nalgebra::DVector<f64>,
        nalgebra::RowDVector<f64>,
        Option<crate::lti::Ss<Discrete>>,
    ),
    LtiError,
> {
    // the block-modal realization: accurate at any order (the companion form of a 12th-order
    // stage with modes of 3-40 Hz at 400 µs called every loop unstable)
    let ss = plant.realization()?;
    let (phi, gamma, c, delayed) = if plant.delay() > 0.0 {
        // the loop the design samples is the loop the simulation runs: refused before its
        // delay line is built where the runtime block cannot hold it
        check_loop_states(plant, ts)?;
        let sim = crate::lti::ZohSimulator::with_delay(&ss, ts, 1, plant.delay())?;
        let (phi, gamma, c, d) = sim.matrices();
        let dss = crate::lti::Ss::new(
            phi.clone(),
            gamma.clone(),
            c.clone(),
            d,
            crate::lti::Discrete::new(ts)?,
        )?;
        (phi.clone(), gamma.clone(), c.clone(), Some(dss))
    } else {
        let (phi, gamma) = crate::lti::c2d::zoh_matrices(ss.a(), ss.b(), ts);
        (phi, gamma, ss.c().clone(), None)
    };
    Ok((phi, gamma, c, delayed))
}

/// The sampled 2-DOF loop as a map from the feedforward input to the output (the nominal
/// output held at zero, the feedback acting on `-y`): `x⁺ = A x + B u_ff`, `y = C x`, the
/// plant's states (its input delay included) first, then the controller's. Without feedback it
/// is the sampled plant. Refused where the sampled plant has a feedthrough (a delay of whole
/// samples puts none there).
#[allow(clippy::type_complexity)]
pub fn feedforward_loop(
    plant: &Plant,
    ts: f64,
    feedback: Option<&PidDesign>,
) -> Result<
    (
        nalgebra::DMatrix<f64>,
        nalgebra::DVector<f64>,
        nalgebra::RowDVector<f64>,
    ),
    ControlError,
> {
    let (phi, gamma, cp, delayed) = sampled_state(plant, ts)?;
    if delayed.as_ref().is_some_and(|d| d.d() != 0.0) {
        return Err(LtiError::InvalidArgument(
            "the sampled plant has a feedthrough: its delay is not a whole number of samples"
                .into(),
        )
        .into());
    }
    let np = phi.nrows();
    let Some(fb) = feedback else {
        return Ok((phi, gamma, cp));
    };
    let a = closed_loop_matrix(&phi, &gamma, &cp, &fb.sections)?;
    let n = a.nrows();
    let mut b = nalgebra::DVector::zeros(n);
    let mut c = nalgebra::RowDVector::zeros(n);
    for i in 0..np {
        b[i] = gamma[i];
        c[i] = cp[i];
    }
    Ok((a, b, c))
}

/// Whether the discrete controller of `feedback` stabilizes the sampled loop on `plant` (its
/// input delay included), by the eigenvalues of the closed-loop state matrix as the automatic
/// design and a user's controller are checked: the check of a
/// perturbed plant in the robustness study.
pub fn stabilizes(plant: &Plant, ts: f64, feedback: &PidDesign) -> Result<bool, ControlError> {
    let (phi, gamma, c, _) = sampled_state(plant, ts)?;
    Ok(closed_loop_poles_of(&phi, &gamma, &c, &feedback.sections)?
        .iter()
        .all(|z| z.is_finite() && z.norm() < 1.0))
}

fn evaluate(
    sp: &Sampled,
    shape: &PidShape,
    wc: f64,
    k: f64,
    ts: f64,
    pm: f64,
) -> Result<Candidate, ControlError> {
    let c = discrete_prototype(wc, k * sp.sign, shape, ts)?;
    let l = |w: f64| sp.response(w) * c.freq_response(w);
    let nyq = std::f64::consts::PI / ts;
    // two decades below the corners at least: the extended search's crossovers lie below
    // the default grid's lowest frequency
    let w_lo = (nyq * 1e-6).min(wc * 1e-2);
    let m = margins(&l, w_lo, nyq * 0.999_999, 2500);
    let stable = closed_loop_stable(sp, &to_sections(&c)?)?;
    let ok = stable
        && m.phase_margin_deg.is_some_and(|p| p >= pm)
        && m.gain_margin_db.is_none_or(|g| g >= MIN_GAIN_MARGIN_DB);
    // the first frequency where |L| drops below 1: the band where feedback acts
    let grid = crate::lti::logspace(w_lo, nyq, 2500);
    let first_crossover = grid
        .windows(2)
        .find(|w| l(w[0]).norm() >= 1.0 && l(w[1]).norm() < 1.0)
        .map(|w| w[0])
        .unwrap_or(0.0);
    Ok(Candidate {
        margins: m,
        ok,
        stable,
        bandwidth: first_crossover,
    })
}

/// Designs the PID for `plant` at sampling period `ts` with phase margin `pm_deg`.
///
/// Over a grid of shapes (`ω_c`) and gains around `|L(e^{jω_c T})| = 1`, the feasible design
/// (stable, phase margin `≥ pm_deg`, gain margin `≥ 6 dB`) whose loop gain stays above 1 up to
/// the highest frequency (first gain crossover) is kept, and its gain then raised by bisection
/// until a margin binds.
///
/// The corners are searched from `1e-5` of the Nyquist frequency up to a twelfth of it. Where
/// no crossover there stabilizes the loop (lightly damped modes far below the sampling rate
/// whose peaks no PID band can hold: three modes of ζ 0.003 at 1.0-1.2 Hz with an unstable
/// zero at 5 Hz, sampled at 400 µs), the search goes on below, up to three decades at a step, down to a
/// tenth of `ω_n ζ` of the slowest-decaying pole (four decades at most), and the notes say so.
/// Only where none of that stabilizes the loop is the design refused.
pub fn design_pid(plant: &Plant, ts: f64, pm_deg: f64) -> Result<PidDesign, ControlError> {
    if !(pm_deg.is_finite() && pm_deg > 0.0 && pm_deg < 90.0) {
        return Err(ControlError::InvalidArgument(format!(
            "the phase margin must lie between 0 and 90 degrees, got {pm_deg}"
        )));
    }
    let sp = sampled(plant, ts)?;
    let nyq = std::f64::consts::PI / ts;
    let lo = nyq * 1e-5;
    let hi = nyq / 12.0;
    // the default shape first (the figures of the dissertation's plants are its); the others
    // only where it cannot meet the margins
    let mut notes = Vec::new();
    let mut found = None;
    let mut reachable: Option<(PidShape, f64, f64, f64)> = None; // best phase margin, stable
    let mut range = (lo, hi, 48);
    let mut failed = None;
    let lowest = lowest_crossover(plant, lo);
    loop {
        for shape in std::iter::once(DEFAULT_SHAPE).chain(FALLBACK_SHAPES) {
            let (best, best_pm) = search(&sp, &shape, range, ts, pm_deg, &mut failed)?;
            if let Some((wc, k, _)) = best {
                found = Some((shape, wc, k));
                break;
            }
            if let Some((wc, k, p)) = best_pm
                && reachable.is_none_or(|r| p > r.3)
            {
                reachable = Some((shape, wc, k, p));
            }
        }
        if found.is_some() || reachable.is_some() || range.0 <= lowest {
            break;
        }
        // nothing stable in the band: lower crossovers, below the plant's resonances, where
        // a lightly damped mode's peak stays inside the unit circle (gain stabilization)
        let decades = (range.0 / lowest).log10().min(3.0);
        let next = range.0 / 10f64.powf(decades);
        range = (next, range.0, (12.0 * decades).ceil() as usize + 1);
    }
    let below = (range.1 < hi).then_some(range.1);
    let lo = range.0;
    let (shape, wc, k0, met) = match (found, reachable) {
        (Some((shape, wc, k)), _) => (shape, wc, k, true),
        (None, Some((shape, wc, k, p))) => {
            notes.push(format!(
                "no PID + lead + low-pass of the family meets {pm_deg}° with {MIN_GAIN_MARGIN_DB} dB of gain margin; the best reachable is designed instead ({p:.1}° with at least {MIN_GAIN_MARGIN_DB} dB)"
            ));
            (shape, wc, k, false)
        }
        (None, None) => {
            if let Some(m) = failed {
                return Err(ControlError::Internal(format!(
                    "no candidate PID stabilizes the loop, and some could not be judged: {m}"
                )));
            }
            return Err(ControlError::Unachievable {
                pm_deg,
                lo_hz: lo / (2.0 * std::f64::consts::PI),
                hi_hz: hi / (2.0 * std::f64::consts::PI),
            });
        }
    };
    if let Some(from) = below {
        notes.push(format!(
            "no crossover from {:.3} Hz up gives a stable loop: the controller's corners are placed at {:.2e} Hz, below the plant's resonances, and its feedback is weak above them",
            from / std::f64::consts::TAU,
            wc / std::f64::consts::TAU
        ));
    }
    if shape != DEFAULT_SHAPE {
        notes.push(format!(
            "PI corner {:.2} ω_c, {} lead(s) of ratio {}, low-pass at {} ω_c (the default shape cannot meet the margins)",
            shape.integral, shape.leads, shape.lead_ratio, shape.lowpass
        ));
    }
    let target = if met {
        pm_deg
    } else {
        reachable.map_or(pm_deg, |r| r.3)
    };
    let ok = |k: f64| -> Result<bool, ControlError> {
        Ok(evaluate(&sp, &shape, wc, k, ts, target - 1e-9)?.ok)
    };
    // raise the gain until a margin binds (within 0.1 %)
    let (mut a, mut b) = (k0, k0 * 10f64.powf(0.2));
    if ok(b)? {
        a = b;
        b = a * 10f64.powf(0.2);
        while ok(b)? && b < k0 * 1e3 {
            a = b;
            b *= 10f64.powf(0.2);
        }
    }
    while b / a > 1.001 {
        let mid = (a * b).sqrt();
        if ok(mid)? {
            a = mid;
        } else {
            b = mid;
        }
    }
    let k = a;
    let c = evaluate(&sp, &shape, wc, k, ts, target - 1e-9)?;
    let continuous = prototype(wc, k * sp.sign, &shape)?;
    let discrete = tustin_zpk(&continuous, ts, Some(wc))?;
    let continuous = continuous.to_tf()?;
    let sections = to_sections(&discrete)?;
    Ok(PidDesign {
        crossover_rad_s: c.margins.gain_crossover_rad_s.unwrap_or(wc),
        shape_rad_s: wc,
        gain: k * sp.sign,
        margins: c.margins,
        target_phase_margin_deg: pm_deg,
        shape: Some(shape),
        margins_met: met,
        notes,
        sections,
        discrete,
        continuous: Some(continuous),
        source: "automatic".into(),
        binding_margin: binding_margin(&c.margins, target),
    })
}

/// The search of one shape: over crossover parameters `ω_c` and gains around
/// `|L(e^{jω_c T})| = 1`, the feasible design with the widest feedback band; and, among the
/// stable designs with the minimum gain margin, the one with the largest phase margin.
#[allow(clippy::type_complexity)]
fn search(
    sp: &Sampled,
    shape: &PidShape,
    (lo, hi, points): (f64, f64, usize),
    ts: f64,
    pm_deg: f64,
    failed: &mut Option<String>,
) -> Result<(Option<(f64, f64, f64)>, Option<(f64, f64, f64)>), ControlError> {
    let mut best: Option<(f64, f64, f64)> = None; // (wc, k, bandwidth)
    let mut best_pm: Option<(f64, f64, f64)> = None; // (wc, k, phase margin)
    for &wc in &crate::lti::logspace(lo, hi, points) {
        let c1 = discrete_prototype(wc, 1.0, shape, ts)?;
        let k1 = 1.0 / (sp.response(wc) * c1.freq_response(wc)).norm();
        if !k1.is_finite() {
            continue;
        }
        for &f in &crate::lti::logspace(0.1, 10.0, 11) {
            // a candidate whose closed-loop eigenvalues did not converge is passed over; the
            // design says so rather than refuse where it was the only one left
            let c = match evaluate(sp, shape, wc, k1 * f, ts, pm_deg) {
                Err(ControlError::Internal(m)) => {
                    failed.get_or_insert(m);
                    continue;
                }
                other => other?,
            };
            if c.ok && best.is_none_or(|b| c.bandwidth > b.2) {
                best = Some((wc, k1 * f, c.bandwidth));
            }
            if c.stable
                && c.margins
                    .gain_margin_db
                    .is_none_or(|g| g >= MIN_GAIN_MARGIN_DB)
                && let Some(p) = c.margins.phase_margin_deg
                && best_pm.is_none_or(|b| p > b.2)
            {
                best_pm = Some((wc, k1 * f, p));
            }
        }
    }
    Ok((best, best_pm))
}

/// The lowest crossover parameter the design's search goes down to where no crossover from
/// `lo` up gives a stable loop: a decade below `ω_n ζ` of the plant's slowest-decaying pole,
/// where the loop gain at that mode's resonance peak (`≈ 1/(2ζ)` times its static gain) is
/// well inside the unit circle; never above `lo`, nor more than four decades below it. Poles
/// under `lo` count as integrators (a fitted model's pole at -4e-96 rad/s is one), whose
/// `ω_n ζ` bounds nothing.
fn lowest_crossover(plant: &Plant, lo: f64) -> f64 {
    plant
        .zpk()
        .poles()
        .iter()
        .filter(|p| p.norm() >= lo)
        .map(|p| 0.1 * p.norm() * (-p.re / p.norm()).clamp(1e-4, 1.0))
        .fold(lo, f64::min)
        .max(lo * 1e-4)
}

/// Capacity of the runtime plant block: plants up to this order are simulated (`nmp::sim`).
pub const RUNTIME_ORDER: usize = 48;

/// Refuses a plant whose sampled loop the runtime plant block ([`RUNTIME_ORDER`] states)
/// cannot hold: the plant's `n` states and one a sample of its input delay (the delay line of
/// [`crate::lti::ZohSimulator::with_delay`]), checked before any of them is computed. The feedback design
/// samples the same loop ([`design_pid`]) and is refused alike.
pub fn check_loop_states(plant: &Plant, ts: f64) -> Result<(), LtiError> {
    let n = plant.order();
    if n > RUNTIME_ORDER {
        return Err(LtiError::InvalidArgument(format!(
            "the plant's order {n} is beyond the {RUNTIME_ORDER} states the simulated loop's plant block holds"
        )));
    }
    if plant.delay() > 0.0 {
        crate::lti::check_delay_states(
            plant.delay(),
            ts,
            RUNTIME_ORDER - n,
            &format!(
                "the simulated loop holds beside the plant's {n} states (its plant block has {RUNTIME_ORDER}, one a sample of delay)"
            ),
        )?;
    }
    Ok(())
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

    fn tf_plant(num: &[f64], den: &[f64]) -> Plant {
        let tf = Tf::from_descending(num, den).unwrap();
        Plant::new("test", "test", crate::plants::Units::default(), tf).unwrap()
    }

    #[test]
    fn a_mass_and_a_triple_integrator_get_their_margins() {
        for (plant, pm) in [
            (tf_plant(&[1.0], &[2.0, 0.0, 0.0]), 37.0),
            (tf_plant(&[1.0], &[1.0, 0.0, 0.0, 0.0]), 30.0),
        ] {
            let d = design_pid(&plant, 400e-6, pm).unwrap();
            let p = d.margins.phase_margin_deg.unwrap();
            let g = d.margins.gain_margin_db.unwrap_or(f64::INFINITY);
            assert!(d.margins_met, "{:?}", d.notes);
            assert!(
                p >= pm - 1.0 && g >= MIN_GAIN_MARGIN_DB - 1e-6,
                "pm {p} gm {g}"
            );
            assert_ne!(
                d.shape,
                Some(DEFAULT_SHAPE),
                "the default shape tops out near 32°"
            );
        }
        // the dissertation's plants keep the default shape (their figures are its)
        let d = design_pid(&from_spec("stage-case8").unwrap(), 400e-6, 37.0).unwrap();
        assert_eq!(d.shape, Some(DEFAULT_SHAPE));
        assert!(d.notes.is_empty());
    }

    /// Three modes of ζ 0.003 at 1.0-1.2 Hz with an unstable zero at 31.6 rad/s, sampled at
    /// 400 µs (issue 24): no corner in the default band holds their peaks; the design goes
    /// below it, says so, and its loop is stable (60-digit check of the exported design:
    /// python/tests/test_closed_loop_poles.py).
    #[test]
    fn lightly_damped_modes_far_below_the_sampling_rate_get_a_pid_below_them() {
        use num_complex::Complex64;
        let mut poles = vec![];
        for hz in [10f64.powf(0.0758), 10f64.powf(0.0574), 1.0] {
            let (w, z) = (std::f64::consts::TAU * hz, 0.003);
            poles.push(Complex64::new(-z * w, w * (1.0 - z * z).sqrt()));
            poles.push(Complex64::new(-z * w, -w * (1.0 - z * z).sqrt()));
        }
        let zpk = Zpk::new(vec![Complex64::new(10f64.powf(1.5), 0.0)], poles, 1.0).unwrap();
        let plant = Plant::from_zpk("x", "x", crate::plants::Units::default(), zpk).unwrap();
        let d = design_pid(&plant, 400e-6, 37.0).unwrap();
        assert!(stabilizes(&plant, 400e-6, &d).unwrap());
        assert!(
            d.notes
                .iter()
                .any(|n| n.contains("below the plant's resonances")),
            "{:?}",
            d.notes
        );
        // the corners under the default band's floor (1e-5 of Nyquist, 0.078 rad/s), above
        // the extended search's (four decades lower)
        assert!(
            d.shape_rad_s < 0.078 && d.shape_rad_s > 0.078e-4,
            "{}",
            d.shape_rad_s
        );
        let pm = d.margins.phase_margin_deg.unwrap();
        assert!(d.margins_met && pm >= 37.0 - 1e-6, "{:?}", d.margins);
    }

    #[test]
    fn bad_margin_is_refused() {
        let p = from_spec("stage-case1").unwrap();
        assert!(design_pid(&p, 400e-6, 95.0).is_err());
    }
}

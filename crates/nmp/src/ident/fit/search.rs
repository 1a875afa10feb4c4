//! The fit ([`fit`]) in its phases: the structures asked for, the pilot fit and the lines'
//! weights, the search over the structures (each fitted, judged plausible and scored on
//! held-out lines), the choice among them, and the chosen model with its notes and uncertainty.

use super::bootstrap::standard_error_of_difference;
use super::integrators::{IntegratorEstimate, estimate_integrators};
use super::model::{Candidate, Fit, FitErrors, FittedModel, Mode, Root};
use super::options::{
    AT_THE_ORIGIN, BAND_ABOVE, BAND_BELOW, DelayChoice, FOLDS, FitOptions, Integrators,
    MIN_ROOT_SEPARATION, Order, Weighting,
};
use super::plausible::{below_the_lines, implausible, root_text, roots_of, sig};
use super::structure::{Fitted, Structure, Tau, fit_structure};
use super::uncertainty::uncertainty_of;
use super::weights::{residual_scatter, weights_of};
use crate::ident::data::FitData;
use crate::ident::error::IdentError;
use crate::stats::median;
use num_complex::Complex64;
use rayon::prelude::*;
use std::f64::consts::TAU;

/// The structure search's outcome.
struct Searched {
    /// Each structure's, in the order asked.
    scored: Vec<Scored>,
    /// Whether there was a choice (more than one structure).
    many: bool,
}

/// One structure's outcome in the search.
struct Scored {
    st: Structure,
    fitted: Option<Fitted>,
    in_sample: Option<f64>,
    holdout: Option<f64>,
    holdout_errors: Option<Vec<f64>>,
    rejected: Option<String>,
}

/// What the phases of a fit share: the measured lines' band, the band the roots are held to,
/// the frequency that normalizes the parameters and what the lowest lines say about the
/// integrators.
struct Setting {
    /// The lowest line \[Hz\].
    f_lo: f64,
    /// The highest line \[Hz\].
    f_hi: f64,
    /// The band \[Hz\] every root but the integrators must lie in.
    band: (f64, f64),
    /// `ω₀` \[rad/s\], the geometric mean of the ends.
    w0: f64,
    /// The integrators the lowest lines show.
    estimate: IntegratorEstimate,
    /// The integrator counts tried: the lowest lines' first, then (`auto`) one fewer.
    qs: Vec<usize>,
}

impl Setting {
    fn new(data: &FitData, opts: &FitOptions) -> Self {
        let f_lo = data.hz[0];
        let f_hi = *data.hz.last().unwrap_or(&f_lo);
        let band = opts.band.unwrap_or((f_lo / BAND_BELOW, f_hi * BAND_ABOVE));
        let w0 = TAU * (f_lo * f_hi).sqrt();
        let estimate = estimate_integrators(data);
        let qs: Vec<usize> = match opts.integrators {
            Integrators::Count(q) => vec![q],
            Integrators::Auto => {
                let q = estimate.integrators;
                if q >= 1 { vec![q, q - 1] } else { vec![0] }
            }
        };
        Self {
            f_lo,
            f_hi,
            band,
            w0,
            estimate,
            qs,
        }
    }
}

/// Fits a model to `data`: see the module documentation. Refused with the reason where the data
/// cannot be fitted (too few lines, bad values) or the settings are out of range; a fit that
/// fails numerically for the structure asked is an internal error.
///
/// The phases, in order: the structures asked for, the pilot fit and the lines' weights, the
/// structure search (each structure fitted from its starts and refined by Levenberg-Marquardt,
/// judged plausible, and validated on held-out lines), the choice among them, and the chosen
/// model with its notes and uncertainty.
pub fn fit(data: &FitData, opts: &FitOptions) -> Result<Fit, IdentError> {
    opts.check()?;
    data.check()?;
    let set = Setting::new(data, opts);
    let structures = structures(opts, &set, data.hz.len())?;
    let spread = data.spread();
    let (weights, sigma) = weights(data, opts, &set, &spread);
    let searched = search(data, opts, &set, &structures, &weights);
    let choice = choose(&searched, &set)?;
    let lines = Lines {
        weights: &weights,
        sigma,
        spread: &spread,
    };
    outcome(data, opts, &set, &searched, choice, lines)
}

/// The structures asked for: each count of integrators, poles and zeros (strictly proper) and
/// each delay, those with more parameters than a fold's training lines left out.
fn structures(
    opts: &FitOptions,
    set: &Setting,
    lines: usize,
) -> Result<Vec<Structure>, IdentError> {
    let qs = &set.qs;
    let taus: Vec<Tau> = match opts.delay {
        DelayChoice::Fixed(t) => vec![Tau::Fixed(t)],
        DelayChoice::Fitted => vec![Tau::Free],
        DelayChoice::Auto => vec![Tau::Fixed(0.0), Tau::Free],
        DelayChoice::WholeSamples(ts) => vec![Tau::Whole(ts)],
    };
    let ns: Vec<usize> = match opts.order {
        Order::Poles(n) if n > 24 => {
            return Err(IdentError::InvalidArgument(format!(
                "{n} poles: at most 24"
            )));
        }
        Order::Poles(n) => vec![n],
        Order::Auto => (1..=opts.max_poles).collect(),
    };
    let mut structures = Vec::new();
    for &q in qs {
        for &n in &ns {
            // the viscous rigid body: one integrator fewer takes a real pole among its poles
            if q + 1 < qs[0] + 1 && n == 0 {
                continue;
            }
            let zs: Vec<usize> = match opts.zeros {
                Some(m) => vec![m],
                None => (0..=n).filter(|&m| m < n + q).collect(),
            };
            for m in zs {
                for &tau in &taus {
                    structures.push(Structure { q, n, m, tau });
                }
            }
        }
    }
    if let [st] = structures[..]
        && 2 * lines <= st.parameters() + 1
    {
        return Err(IdentError::Data(format!(
            "{lines} lines are too few for {} poles and {} zeros ({} parameters)",
            st.n,
            st.m,
            st.parameters()
        )));
    }
    // every fold's training lines must outnumber the parameters
    let train_lines = lines - lines.div_ceil(FOLDS);
    structures.retain(|st| 2 * train_lines > st.parameters() + 1);
    if structures.is_empty() {
        return Err(IdentError::Data(format!(
            "{lines} lines are too few for any structure asked"
        )));
    }
    Ok(structures)
}

/// The pilot fit of [`Weighting::Total`]: 4 poles and 2 zeros with a fitted delay (else 2
/// poles, else 1), weighted by the spread.
fn pilot(data: &FitData, spread_weights: &[f64], q: usize, w0: f64) -> Option<Fitted> {
    [(4, 2), (2, 0), (1, 0)].iter().find_map(|&(n, m)| {
        fit_structure(
            data,
            spread_weights,
            Structure {
                q,
                n,
                m,
                tau: Tau::Free,
            },
            w0,
        )
    })
}

/// The lines' weights and the error levels `σ_k` they invert: the spread over periods, then
/// ([`Weighting::Total`]) the larger of it and the scatter of the pilot fit's residuals.
fn weights(
    data: &FitData,
    opts: &FitOptions,
    set: &Setting,
    spread: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let lines = data.hz.len();
    let spread_weights = match (&data.std_relative, opts.weighting) {
        (None, _) | (_, Weighting::Uniform) => vec![1.0; lines],
        (Some(_), _) => weights_of(spread),
    };
    if opts.weighting == Weighting::Total {
        match pilot(data, &spread_weights, set.qs[0], set.w0) {
            Some(p) => {
                let e: Vec<Complex64> = data
                    .hz
                    .iter()
                    .zip(&data.response)
                    .map(|(&f, g)| p.response(f) / g - 1.0)
                    .collect();
                let sigma: Vec<f64> = residual_scatter(&e)
                    .iter()
                    .zip(spread)
                    .map(|(a, b)| a.max(*b))
                    .collect();
                (weights_of(&sigma), sigma)
            }
            None => (spread_weights, spread.to_vec()),
        }
    } else {
        (spread_weights, spread.to_vec())
    }
}

/// The structure search: every structure fitted and scored ([`score`]), in parallel, in the
/// order asked.
fn search(
    data: &FitData,
    opts: &FitOptions,
    set: &Setting,
    structures: &[Structure],
    weights: &[f64],
) -> Searched {
    let many = structures.len() > 1;
    let scored = structures
        .par_iter()
        .map(|&st| score(data, opts, set, st, weights, many))
        .collect();
    Searched { scored, many }
}

/// One structure fitted to the lines and refined ([`fit_structure`]), its real poles at the
/// origin counted as integrators, judged plausible ([`rejection`]) and validated on held-out
/// lines (not where it is rejected and there is a choice).
fn score(
    data: &FitData,
    opts: &FitOptions,
    set: &Setting,
    st: Structure,
    weights: &[f64],
    search_many: bool,
) -> Scored {
    let Some(mut f) = fit_structure(data, weights, st, set.w0) else {
        return Scored {
            st,
            fitted: None,
            in_sample: None,
            holdout: None,
            holdout_errors: None,
            rejected: Some("the fit failed (vector fitting or refinement)".into()),
        };
    };
    f.integrators_at_origin(set.f_lo);
    let rejected = rejection(&f, opts, set);
    let in_sample = Some(median(&f.relative_errors(data)));
    // the held-out error of a rejected candidate is not needed where there is a choice
    let holdout_errors = if rejected.is_some() && search_many {
        None
    } else {
        f.holdout_errors(data, weights)
    };
    Scored {
        st,
        fitted: Some(f),
        in_sample,
        holdout: holdout_errors.as_deref().map(median),
        holdout_errors,
        rejected,
    }
}

/// Why the fitted structure `f` is not a plausible model, or `None`: the rules of the module
/// docs, in order.
fn rejection(f: &Fitted, opts: &FitOptions, set: &Setting) -> Option<String> {
    let qs = &set.qs;
    let (zeros, poles, _) = f.zpk();
    let mut rejected = implausible(&zeros, &poles, set.band);
    // a pole gone to the origin under `auto`: more integrators than the lowest lines show
    if opts.integrators == Integrators::Auto && rejected.is_none() && f.shape.integrators > qs[0] {
        rejected = Some(format!(
            "a real pole went to the origin: {} integrators where the lowest lines show {}",
            f.shape.integrators, qs[0]
        ));
    }
    // below the lowest line the data show only the rigid body: its integrators, and
    // the viscous body's one real pole where it has one integrator fewer
    if opts.integrators == Integrators::Auto && rejected.is_none() {
        rejected = below_the_lines(
            &zeros,
            &poles,
            set.f_lo,
            qs[0] - f.shape.integrators.min(qs[0]),
        );
    }
    rejected
}

/// The structure chosen and how: the one asked for, or among the plausible ones the one with
/// the fewest parameters whose held-out median is within one standard error of the best's
/// ([`standard_error_of_difference`]). Refused where no structure is plausible, or where the one
/// asked for failed.
fn choose(searched: &Searched, set: &Setting) -> Result<(usize, String), IdentError> {
    let scored = &searched.scored;
    let band = set.band;
    if !searched.many {
        let s = &scored[0];
        if s.fitted.is_none() {
            return Err(IdentError::Internal(format!(
                "the fit of {} poles and {} zeros failed (vector fitting or refinement)",
                s.st.n, s.st.m
            )));
        }
        return Ok((0, "the structure asked for".to_string()));
    }
    let ok: Vec<usize> = (0..scored.len())
        .filter(|&i| scored[i].rejected.is_none() && scored[i].holdout.is_some())
        .collect();
    if ok.is_empty() {
        let why: Vec<String> = scored
            .iter()
            .filter_map(|s| {
                s.rejected.as_ref().map(|r| {
                    format!(
                        "{} integrator(s), {} poles, {} zeros: {r}",
                        s.st.q, s.st.n, s.st.m
                    )
                })
            })
            .take(6)
            .collect();
        return Err(IdentError::Data(format!(
            "no plausible model among the {} structures tried (every root but the integrators within {}-{} Hz, no two within {:.0} %); for example {}",
            scored.len(),
            sig(band.0),
            sig(band.1),
            100.0 * MIN_ROOT_SEPARATION,
            why.join("; ")
        )));
    }
    // every structure in `ok` has its held-out errors and their median
    let score = |i: usize| scored[i].holdout.unwrap_or(f64::INFINITY);
    let best = ok
        .iter()
        .copied()
        .min_by(|&a, &b| score(a).total_cmp(&score(b)))
        .unwrap_or(ok[0]);
    let best_errors = scored[best].holdout_errors.as_deref().unwrap_or(&[]);
    let pick = ok
        .iter()
        .copied()
        .filter(|&i| {
            let e = scored[i].holdout_errors.as_deref().unwrap_or(&[]);
            score(i) - score(best) <= standard_error_of_difference(e, best_errors)
        })
        .min_by(|&a, &b| {
            scored[a]
                .st
                .parameters()
                .cmp(&scored[b].st.parameters())
                .then(score(a).total_cmp(&score(b)))
        })
        .unwrap_or(best);
    Ok((
        pick,
        format!(
            "the plausible structure with the fewest parameters whose median relative error on held-out lines ({FOLDS}-fold: every {FOLDS}th line held out in turn) is within one standard error of the best's ({})",
            sig(scored[best].holdout.unwrap_or(f64::NAN))
        ),
    ))
}

/// The lines' figures the outcome reads: the weights, the error levels they invert, and the
/// spread over periods.
struct Lines<'a> {
    weights: &'a [f64],
    sigma: Vec<f64>,
    spread: &'a [f64],
}

/// The chosen model (the structure `chosen`, chosen by `criterion`) as the fit's result: its poles, zeros and modes, its
/// errors over every line and held out, what the data do not determine, the structures tried
/// (where there was a choice) and its uncertainty ([`uncertainty_of`]).
fn outcome(
    data: &FitData,
    opts: &FitOptions,
    set: &Setting,
    searched: &Searched,
    (chosen, criterion): (usize, String),
    lines: Lines,
) -> Result<Fit, IdentError> {
    let s = &searched.scored[chosen];
    let f = s
        .fitted
        .as_ref()
        .ok_or_else(|| IdentError::Internal("the chosen structure has no fit".into()))?;
    let rel = f.relative_errors(data);
    let (zeros, poles, gain) = f.zpk();
    let q = poles.iter().filter(|p| p.norm() == 0.0).count();
    let roots = roots_of(&zeros, &poles, set.band, (set.f_lo, set.f_hi));
    let notes = notes(s, q, &roots, set);
    let mode = |v: &[Complex64]| -> Vec<Mode> {
        let mut out: Vec<Mode> = v
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| Mode {
                hz: z.norm() / TAU,
                zeta: -z.re / z.norm(),
            })
            .collect();
        out.sort_by(|a, b| a.hz.total_cmp(&b.hz));
        out
    };
    let pairs = |v: &[Complex64]| v.iter().map(|z| [z.re, z.im]).collect::<Vec<_>>();
    let holdout = match s.holdout {
        Some(h) => Some(h),
        None => f.holdout_errors(data, lines.weights).map(|e| median(&e)),
    };
    let uncertainty = uncertainty_of(&data.hz, &rel, lines.spread);
    Ok(Fit {
        resonances: mode(&poles),
        antiresonances: mode(&zeros),
        unstable_zeros: pairs(
            &zeros
                .iter()
                .copied()
                .filter(|z| z.re > 0.0)
                .collect::<Vec<_>>(),
        ),
        relative_degree: poles.len() - zeros.len().min(poles.len()),
        integrators: q,
        model: FittedModel {
            zeros: pairs(&zeros),
            poles: pairs(&poles),
            gain,
            delay: f.delay_s(),
            roots,
        },
        fit: FitErrors::of(&rel),
        holdout_median_relative_error: holdout,
        relative_errors: rel,
        noise: lines.sigma,
        band: set.band,
        integrator_estimate: set.estimate,
        weighting: opts.weighting,
        uncertainty,
        candidates: if searched.many {
            candidates(&searched.scored)
        } else {
            Vec::new()
        },
        criterion,
        notes,
    })
}

/// The structures tried, as the record lists them.
fn candidates(scored: &[Scored]) -> Vec<Candidate> {
    scored
        .iter()
        .map(|s| Candidate {
            poles: s.st.n,
            zeros: s.st.m,
            integrators: s.st.q,
            delay: s.st.tau != Tau::Fixed(0.0),
            parameters: s.st.parameters(),
            validation_median: s.holdout,
            in_sample_median: s.in_sample,
            plausible: s.fitted.is_some() && s.rejected.is_none(),
            rejected: s.rejected.clone(),
        })
        .collect()
}

/// What the chosen structure `s` (with `q` integrators counted and its `roots`) leaves
/// undetermined: real poles counted as integrators, the rule it breaks (where it was asked
/// for), the roots outside the measured lines.
fn notes(s: &Scored, q: usize, roots: &[Root], set: &Setting) -> Vec<String> {
    let mut notes = Vec::new();
    if q > s.st.q {
        notes.push(format!(
            "{} real pole(s) fell below {AT_THE_ORIGIN} of the lowest line, where they act as integrators: counted as {q} integrator(s)",
            q - s.st.q
        ));
    }
    if let Some(r) = &s.rejected {
        notes.push(format!("not a plausible model: {r}"));
    }
    for r in roots
        .iter()
        .filter(|r| r.kind != "integrator" && !r.measured)
    {
        notes.push(format!(
            "the {} at {} lies outside the measured lines ({}-{} Hz): the data determine it less well",
            r.kind.replace('_', " "),
            root_text(Complex64::new(r.s[0], r.s[1])),
            sig(set.f_lo),
            sig(set.f_hi)
        ));
    }
    notes
}

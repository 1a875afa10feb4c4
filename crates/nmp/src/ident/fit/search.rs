//! The fit ([`fit`]) in its phases: the structures asked for, the pilot fit and the lines'
//! weights, the search over the structures (each fitted, judged plausible and scored on
//! held-out lines), the choice among them, and the chosen model with its notes and uncertainty.

use super::bootstrap::standard_error_of_difference;
use super::integrators::{IntegratorEstimate, estimate_integrators};
use super::model::{Candidate, Fit, FitErrors, FittedModel, Mode, Root, WeightRound, WeightsFrom};
use super::options::{
    AT_THE_ORIGIN, BAND_ABOVE, BAND_BELOW, DelayChoice, FOLDS, FitOptions, Integrators,
    MAX_WEIGHT_ROUNDS, MIN_ROOT_SEPARATION, Order, Weighting,
};
use super::plausible::{
    below_the_lines, beyond_the_highest_line, delay_like, implausible, root_text, roots_of, sig,
};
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
    /// Its roots above the highest line, as text.
    beyond: Vec<String>,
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
    let settled = settle(data, opts, &set, &structures, &spread)?;
    outcome(data, opts, &set, settled, &spread)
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

/// The pilot fit of [`Weighting::Total`]'s first round: 4 poles and 2 zeros with a fitted delay
/// (else 2 poles, else 1), weighted by the spread.
fn pilot(data: &FitData, spread_weights: &[f64], q: usize, w0: f64) -> Option<(Structure, Fitted)> {
    [(4, 2), (2, 0), (1, 0)].iter().find_map(|&(n, m)| {
        let st = Structure {
            q,
            n,
            m,
            tau: Tau::Free,
        };
        fit_structure(data, spread_weights, st, w0).map(|f| (st, f))
    })
}

/// The lines' weights by the spread over periods ([`Weighting::Spread`], and what the fits of
/// [`Weighting::Total`]'s weights are weighted by), or alike.
fn spread_weights(data: &FitData, opts: &FitOptions, spread: &[f64]) -> Vec<f64> {
    match (&data.std_relative, opts.weighting) {
        (None, _) | (_, Weighting::Uniform) => vec![1.0; data.hz.len()],
        (Some(_), _) => weights_of(spread),
    }
}

/// [`Weighting::Total`]'s weights and the error levels `σ_k` they invert from the fit `p`: the
/// larger of the spread and the scatter of its residuals over neighbouring lines.
fn total_weights(data: &FitData, p: &Fitted, spread: &[f64]) -> (Vec<f64>, Vec<f64>) {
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

/// The weights, the search with them and the choice among its structures.
struct Settled {
    weights: Vec<f64>,
    /// The error levels the weights invert.
    sigma: Vec<f64>,
    searched: Searched,
    choice: Choice,
    /// The structure the weights came from ([`Weighting::Total`]).
    from: Option<WeightsFrom>,
}

/// The weights and the structure chosen with them. [`Weighting::Total`] takes its weights from
/// a fit's residuals ([`total_weights`]): in the first round the pilot's ([`pilot`], or the
/// structure's where one is asked for), weighted by the spread; in each round after it the
/// model the round before chose. The rounds end where the structure chosen is the one the
/// weights came from, where it is one an earlier round's weights came from (a circle, which
/// would repeat), or after [`MAX_WEIGHT_ROUNDS`] (the last round's choice kept, the record's
/// `weights_from.settled` false and a note).
fn settle(
    data: &FitData,
    opts: &FitOptions,
    set: &Setting,
    structures: &[Structure],
    spread: &[f64],
) -> Result<Settled, IdentError> {
    let sw = spread_weights(data, opts, spread);
    if opts.weighting != Weighting::Total {
        let searched = search(data, opts, set, structures, &sw);
        let choice = choose(&searched, set)?;
        return Ok(Settled {
            weights: sw,
            sigma: spread.to_vec(),
            searched,
            choice,
            from: None,
        });
    }
    let mut source: Option<Structure> = match structures {
        [st] => Some(*st),
        _ => None,
    };
    let mut sources: Vec<Structure> = Vec::new();
    let mut history: Vec<WeightRound> = Vec::new();
    let mut last: Option<(Settled, Option<Structure>)> = None;
    for _ in 0..MAX_WEIGHT_ROUNDS {
        // the first round's: the pilot's, or the structure asked for, weighted by the spread;
        // each round after: the structure the round before chose, as it fitted it
        let fitted = match (source, &last) {
            (Some(st), Some((l, _))) => l.searched.scored[l.choice.index]
                .fitted
                .clone()
                .map(|f| (st, f)),
            (Some(st), None) => fit_structure(data, &sw, st, set.w0).map(|f| (st, f)),
            (None, _) => pilot(data, &sw, set.qs[0], set.w0),
        };
        let (weights, sigma, from) = match &fitted {
            Some((st, f)) => {
                let (w, s) = total_weights(data, f, spread);
                (w, s, Some(*st))
            }
            None => (sw.clone(), spread.to_vec(), None),
        };
        let searched = search(data, opts, set, structures, &weights);
        let choice = match choose(&searched, set) {
            Ok(c) => c,
            // a later round's weights leave nothing plausible: the round before stands
            Err(e) if last.is_none() => return Err(e),
            Err(_) => break,
        };
        let chosen = searched.scored[choice.index].st;
        let first = source.is_none();
        history.push(WeightRound {
            weights_from: match from {
                Some(st) if first => format!("the pilot, {}", st.text()),
                Some(st) => st.text(),
                None => "the spread over periods (the fit of the weights' structure failed)".into(),
            },
            chosen: chosen.text(),
            validation_median: searched.scored[choice.index].holdout,
        });
        let stays = from == Some(chosen);
        let circle = sources.contains(&chosen);
        if let Some(st) = from {
            sources.push(st);
        }
        last = Some((
            Settled {
                weights,
                sigma,
                searched,
                choice,
                from: None,
            },
            from,
        ));
        if stays || circle {
            break;
        }
        source = Some(chosen);
    }
    let (mut settled, from) =
        last.ok_or_else(|| IdentError::Internal("no round of weights".into()))?;
    let chosen = settled.searched.scored[settled.choice.index].st;
    settled.from = from.map(|from| WeightsFrom {
        integrators: from.q,
        poles: from.n,
        zeros: from.m,
        delay: from.has_delay(),
        settled: from == chosen,
        rounds: history.len(),
        history,
    });
    Ok(settled)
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
            beyond: Vec::new(),
        };
    };
    f.integrators_at_origin(set.f_lo);
    let in_sample = median(&f.relative_errors(data));
    let rejected = rejection(&f, opts, set, &data.hz, in_sample);
    let (zeros, poles, _) = f.zpk();
    let beyond = beyond_the_highest_line(&zeros, &poles, set.f_hi);
    let in_sample = Some(in_sample);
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
        beyond,
    }
}

/// Whether the delay is the fit's to choose (`auto`, `fitted`): then a delay can take the
/// place of unstable zeros that imitate one ([`delay_like`]).
fn delay_is_free(opts: &FitOptions) -> bool {
    matches!(opts.delay, DelayChoice::Auto | DelayChoice::Fitted)
}

/// Why the fitted structure `f` (its median relative error `in_sample` over the lines `hz`)
/// is not a plausible model, or `None`: the rules of the module docs, in order.
fn rejection(
    f: &Fitted,
    opts: &FitOptions,
    set: &Setting,
    hz: &[f64],
    in_sample: f64,
) -> Option<String> {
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
    // unstable zeros beyond the lines whose phase a delay gives, where a delay may be fitted
    if delay_is_free(opts) && rejected.is_none() {
        rejected = delay_like(&zeros, hz, in_sample).map(|d| {
            format!(
                "{}: an all-pass a delay explains, an artefact for an inversion-based design",
                d.text(set.f_hi)
            )
        });
    }
    rejected
}

/// The structure chosen, how, and what the choice says of each structure.
struct Choice {
    /// The structure chosen, in the order asked.
    index: usize,
    /// How (the record's `criterion`).
    criterion: String,
    /// The plausible structure with the best held-out median, where there was a choice.
    best: Option<usize>,
    /// Each structure's marks, in the order asked.
    marks: Vec<Mark>,
}

/// What the choice says of one structure (the record's `candidates[]`).
#[derive(Debug, Clone, Default)]
struct Mark {
    /// The standard error of its held-out median's difference from the best's.
    standard_error: Option<f64>,
    /// Within one standard error of the best.
    within: bool,
    /// Why it was chosen or passed over, where it is within one standard error.
    tie_break: Option<String>,
}

/// The structure chosen and how: the one asked for, or among the plausible ones within one
/// standard error of the best's held-out median ([`standard_error_of_difference`]) the one
/// with the fewest parameters, those without a root beyond the highest line first (a pole or
/// zero there is no part of what the lines measure, where a delay, the hold and the
/// computation, is). Refused where no structure is plausible, or where the one asked for
/// failed.
fn choose(searched: &Searched, set: &Setting) -> Result<Choice, IdentError> {
    let scored = &searched.scored;
    let band = set.band;
    let mut marks = vec![Mark::default(); scored.len()];
    if !searched.many {
        let s = &scored[0];
        if s.fitted.is_none() {
            return Err(IdentError::Internal(format!(
                "the fit of {} poles and {} zeros failed (vector fitting or refinement)",
                s.st.n, s.st.m
            )));
        }
        return Ok(Choice {
            index: 0,
            criterion: "the structure asked for".to_string(),
            best: None,
            marks,
        });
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
    for &i in &ok {
        let e = scored[i].holdout_errors.as_deref().unwrap_or(&[]);
        let se = standard_error_of_difference(e, best_errors);
        marks[i].standard_error = Some(se);
        marks[i].within = score(i) - score(best) <= se;
    }
    let within: Vec<usize> = ok.iter().copied().filter(|&i| marks[i].within).collect();
    let fewest = |v: &[usize]| {
        v.iter().copied().min_by(|&a, &b| {
            scored[a]
                .st
                .parameters()
                .cmp(&scored[b].st.parameters())
                .then(score(a).total_cmp(&score(b)))
        })
    };
    let physical: Vec<usize> = within
        .iter()
        .copied()
        .filter(|&i| scored[i].beyond.is_empty())
        .collect();
    let plain = fewest(&within).unwrap_or(best);
    // where every structure within one standard error of the difference has a root beyond the
    // highest line, the physical ones within the textbook rule's standard error (of the best's
    // held-out median itself) are ties too
    let se_best = standard_error_of_difference(best_errors, &vec![0.0; best_errors.len()]);
    let loose: Vec<usize> = if physical.is_empty() {
        ok.iter()
            .copied()
            .filter(|&i| scored[i].beyond.is_empty() && score(i) - score(best) <= se_best)
            .collect()
    } else {
        Vec::new()
    };
    let pick = fewest(&physical).or(fewest(&loose)).unwrap_or(plain);
    let top = sig(set.f_hi);
    if !loose.is_empty() {
        marks[pick].tie_break = Some(format!(
            "chosen: every structure within one standard error of the difference has a root beyond the highest line ({top} Hz), which the lines do not measure (a delay, the hold and the computation, is expected there; a pole or zero is not); this one has none and its held-out median is within the standard error of the best's median itself ({}, the textbook one-standard-error rule), the fewest parameters of those",
            sig(se_best)
        ));
    }
    for &i in &within {
        let s = &scored[i];
        let (p, pp) = (s.st.parameters(), scored[pick].st.parameters());
        marks[i].tie_break = Some(if i == pick && pick != plain {
            format!(
                "chosen: the fewest parameters among the structures within one standard error whose roots all lie below the highest line ({top} Hz); {} has fewer ({}) but {} beyond it, which the lines do not measure (a delay, the hold and the computation, is expected there; a pole or zero is not)",
                scored[plain].st.text(),
                scored[plain].st.parameters(),
                scored[plain].beyond.join(", ")
            )
        } else if i == pick {
            format!("chosen: the fewest parameters within one standard error ({p})")
        } else if !s.beyond.is_empty() && scored[pick].beyond.is_empty() {
            format!(
                "passed over: {} beyond the highest line ({top} Hz), where {} has every root below it",
                s.beyond.join(", "),
                scored[pick].st.text()
            )
        } else if p > pp {
            format!("passed over: {p} parameters, the chosen {pp}")
        } else {
            format!(
                "passed over: {p} parameters as the chosen, and a higher held-out median ({} against {})",
                sig(score(i)),
                sig(score(pick))
            )
        });
    }
    Ok(Choice {
        index: pick,
        criterion: format!(
            "the plausible structure with the fewest parameters whose median relative error on held-out lines ({FOLDS}-fold: every {FOLDS}th line held out in turn) is within one standard error of the best's ({}), those without a root beyond the highest line ({top} Hz) first (where none is, those within the standard error of the best's median, {})",
            sig(scored[best].holdout.unwrap_or(f64::NAN)),
            sig(se_best)
        ),
        best: Some(best),
        marks,
    })
}

/// The chosen model (of `settled`'s choice) as the fit's result: its poles, zeros and modes,
/// its errors over every line and held out, what the data do not determine, the structures
/// tried (where there was a choice), the structure its weights came from and its uncertainty
/// ([`uncertainty_of`]).
fn outcome(
    data: &FitData,
    opts: &FitOptions,
    set: &Setting,
    settled: Settled,
    spread: &[f64],
) -> Result<Fit, IdentError> {
    let Settled {
        weights,
        sigma,
        searched,
        choice,
        from,
    } = settled;
    let s = &searched.scored[choice.index];
    let f = s
        .fitted
        .as_ref()
        .ok_or_else(|| IdentError::Internal("the chosen structure has no fit".into()))?;
    let rel = f.relative_errors(data);
    let (zeros, poles, gain) = f.zpk();
    let q = poles.iter().filter(|p| p.norm() == 0.0).count();
    let roots = roots_of(&zeros, &poles, set.band, (set.f_lo, set.f_hi));
    let mut notes = notes(s, q, &roots, set);
    // unstable zeros that stand in for a delay the user fixed
    if !delay_is_free(opts)
        && let Some(d) = delay_like(&zeros, &data.hz, median(&rel))
    {
        notes.push(format!(
            "{}: with the delay fixed ({}) the zeros imitate one; with `--delay auto` they are rejected as an artefact, which an inversion-based design would invert",
            d.text(set.f_hi),
            match opts.delay {
                DelayChoice::WholeSamples(ts) => format!("whole samples of {} s", sig(ts)),
                _ => format!("{} s", sig(f.delay_s())),
            }
        ));
    }
    if searched.many
        && let Some(n) = beyond_note(&searched, &choice, set)
    {
        notes.push(n);
    }
    if let Some(w) = from.as_ref().filter(|w| !w.settled) {
        notes.push(format!(
            "the weights did not settle in {} rounds: they come from {} integrator(s), {} poles, {} zeros, {}, the structure chosen with them is another",
            w.rounds,
            w.integrators,
            w.poles,
            w.zeros,
            if w.delay { "a delay" } else { "no delay" }
        ));
    }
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
        None => f.holdout_errors(data, &weights).map(|e| median(&e)),
    };
    let uncertainty = uncertainty_of(&data.hz, &rel, spread);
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
        noise: sigma,
        band: set.band,
        integrator_estimate: set.estimate,
        weighting: opts.weighting,
        weights_from: from,
        uncertainty,
        candidates: if searched.many {
            candidates(&searched.scored, &choice)
        } else {
            Vec::new()
        },
        criterion: choice.criterion,
        notes,
    })
}

/// Why the chosen structure keeps roots beyond the highest line, where it does: no structure
/// without one is within one standard error of the best (the nearest named, with how far).
fn beyond_note(searched: &Searched, choice: &Choice, set: &Setting) -> Option<String> {
    let scored = &searched.scored;
    let s = &scored[choice.index];
    if s.beyond.is_empty() {
        return None;
    }
    let score = |i: usize| scored[i].holdout.unwrap_or(f64::NAN);
    let nearest = (0..scored.len())
        .filter(|&i| {
            scored[i].rejected.is_none()
                && scored[i].holdout.is_some()
                && scored[i].beyond.is_empty()
        })
        .min_by(|&a, &b| score(a).total_cmp(&score(b)));
    let why = match (nearest, choice.best) {
        (Some(i), Some(best)) => {
            format!(
                "the plausible structure nearest to it without one, {}, holds out {} against the best's {}, {} standard errors of the difference above it",
                scored[i].st.text(),
                sig(score(i)),
                sig(score(best)),
                choice.marks[i].standard_error.filter(|&e| e > 0.0).map_or(
                    "many".into(),
                    |e| format!("{:.1}", (score(i) - score(best)) / e)
                )
            )
        }
        _ => "no plausible structure is without one".into(),
    };
    Some(format!(
        "kept beyond the highest line ({} Hz), where the lines do not measure it: {}; no structure with every root below that line is within one standard error of the best ({why})",
        sig(set.f_hi),
        s.beyond.join(", ")
    ))
}

/// The structures tried, as the record lists them, with what the choice says of each.
fn candidates(scored: &[Scored], choice: &Choice) -> Vec<Candidate> {
    scored
        .iter()
        .zip(&choice.marks)
        .enumerate()
        .map(|(i, (s, mark))| Candidate {
            poles: s.st.n,
            zeros: s.st.m,
            integrators: s.st.q,
            delay: s.st.has_delay(),
            parameters: s.st.parameters(),
            validation_median: s.holdout,
            in_sample_median: s.in_sample,
            plausible: s.fitted.is_some() && s.rejected.is_none(),
            rejected: s.rejected.clone(),
            standard_error: mark.standard_error,
            within_one_standard_error: mark.within,
            beyond_the_lines: s.beyond.clone(),
            chosen: i == choice.index,
            tie_break: mark.tie_break.clone(),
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

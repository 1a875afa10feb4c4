//! The dispatch from a [`Method`] to its design ([`design`]): the top file of `ff`, the only
//! one that calls into every method file. It checks the budgets, takes the plant's input delay
//! as the method's row of the table says ([`DelayPolicy`]) and calls the method's design
//! function ([`MethodInfo::design`]).

use super::cpmi;
use super::error::FfError;
use super::feedforward::{Diagnostics, Feedforward};
use super::fpptc;
use super::method::{DelayPolicy, Method, MethodInfo, method_names};
use super::modal;
use super::optimal;
use super::pptc;
use super::problem::Problem;
use super::single_rate;

impl MethodInfo {
    /// Its design on a plant without an input delay, or with one it takes itself
    /// ([`DelayPolicy::OwnDelay`]); [`design`] calls it once the budgets are checked and the
    /// delay is taken as [`MethodInfo::delay`] says. A `match` on the method, so that a method
    /// added to [`Method`] has no row without a design.
    pub fn design(&self) -> fn(&Problem) -> Result<Feedforward, FfError> {
        match self.method {
            Method::FbOnly => zero_feedforward,
            Method::Npzi => |p| single_rate::design(Method::Npzi, p),
            Method::Zmetc => |p| single_rate::design(Method::Zmetc, p),
            Method::Zpetc => |p| single_rate::design(Method::Zpetc, p),
            Method::Cpmi => |p| cpmi::design(Method::Cpmi, p, 0.0),
            Method::CpmiShifted => cpmi::design_best_shift,
            Method::Ptc => |p| pptc::design(p, pptc::Kind::Plain),
            Method::Pptc => |p| pptc::design(p, pptc::Kind::Infinite),
            Method::CpmiTruncated => {
                |p| cpmi::design(Method::CpmiTruncated, &p.with_finite_preactuation(), 0.0)
            }
            Method::PptcTruncated => |p| pptc::design(p, pptc::Kind::Truncated),
            Method::Tsa => |p| single_rate::design(Method::Tsa, p),
            Method::Fpptc => fpptc::design,
            Method::Mintime => optimal::design_mintime,
            Method::Optmrff => optimal::design_optmrff,
            Method::MrffCcf => |p| pptc::design(p, pptc::Kind::CcfOnly),
            Method::MrffModal => |p| modal::design(p, Method::MrffModal),
            Method::Mrff2ndApprox => |p| modal::design(p, Method::Mrff2ndApprox),
            Method::PptcModal => |p| modal::design(p, Method::PptcModal),
        }
    }
}

/// Designs the feedforward of `method` for `problem`. The table's length, and with it the
/// plant's input delay in samples ([`Problem::check_delay`]), are checked against
/// [`Problem::sample_budget`] first.
pub fn design(method: Method, problem: &Problem) -> Result<Feedforward, FfError> {
    problem.check_budget(
        format!("the {} feedforward table", method.name()),
        problem.table_samples(),
    )?;
    problem.check_delay()?;
    let delay = problem.plant().delay();
    if delay == 0.0 {
        return design_delay_free(method, problem);
    }
    let (_, theta) = crate::lti::sim::split_delay(delay, problem.ts());
    if theta == 0.0 {
        return design_delayed(method, problem);
    }
    // a fractional delay: as the method's row says
    match method.info().delay {
        DelayPolicy::Lifted => design_delayed(method, problem),
        DelayPolicy::OwnDelay => design_delay_free(method, problem),
        DelayPolicy::SampledEarly => {
            let p = if method.finite_preactuation() {
                problem.with_finite_preactuation()
            } else {
                problem.clone()
            };
            let mut ff = cpmi::design(method, &p, delay)?;
            ff.notes.push(format!(
                "the continuous inverse sampled {delay:e} s early, the plant's input delay"
            ));
            Ok(ff)
        }
        DelayPolicy::WholeSamples => Err(FfError::FractionalDelay {
            method: method.name(),
            delay,
            samples: delay / problem.ts(),
            ts: problem.ts(),
            accepted: method_names(|i| i.delay != DelayPolicy::WholeSamples),
        }),
    }
}

/// A plant behind an input delay `d T + θ` (`0 ≤ θ < T`): the method designs on the plant
/// behind the fraction `θ` alone (the delay-free plant where `θ = 0`; the PPTC family lifts
/// the delayed frames, [`LiftedPlant::with_delay`](super::lifted::LiftedPlant::with_delay)), and its input table is advanced by `d`
/// samples (the final input held `d` samples longer), so that the plant, which sees the input
/// `d` samples late, gets exactly that design's input and gives its output at the same
/// samples. The nominal output is that design's at the same samples (rest for the `d`
/// samples the table now starts earlier).
fn design_delayed(method: Method, problem: &Problem) -> Result<Feedforward, FfError> {
    let (d, theta) = crate::lti::sim::split_delay(problem.plant().delay(), problem.ts());
    let free = problem
        .plant()
        .clone()
        .with_delay(theta)
        .map_err(|e| FfError::Internal(e.to_string()))?;
    let p = problem.clone().with_plant(&free)?;
    let mut ff = design_delay_free(method, &p)?;
    if d == 0 || method == Method::FbOnly {
        return Ok(ff);
    }
    ff.u.extend(std::iter::repeat_n(ff.u_final, d));
    let mut y = vec![0.0; d];
    y.extend_from_slice(&ff.y_nominal);
    ff.y_nominal = y;
    ff.k0 -= d as i64;
    ff.preactuation_time += d as f64 * ff.ts;
    ff.notes.push(if theta > 0.0 {
        format!(
            "designed on the plant behind the delay's fraction of a sample, {theta:e} s; the input advanced by its whole samples, {d}"
        )
    } else {
        format!("designed on the delay-free plant; the input advanced by the delay, {d} samples")
    });
    Ok(ff)
}

fn design_delay_free(method: Method, problem: &Problem) -> Result<Feedforward, FfError> {
    (method.info().design())(problem)
}

fn zero_feedforward(p: &Problem) -> Result<Feedforward, FfError> {
    let len = p.sample_ceil(p.t_stop()).max(1) as usize;
    Feedforward::new(
        Method::FbOnly,
        p.ts(),
        0,
        vec![0.0; len],
        0.0,
        vec![0.0; len],
        Diagnostics::single_rate(0.0, 0)
            .with_notes(vec!["no feedforward: the feedback acts on r - y".into()]),
    )
}

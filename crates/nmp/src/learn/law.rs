//! The learning laws: norm-optimal ILC by its Riccati recursion, and the inversion-based law as
//! the same update near inversion (the module docs of [`crate::learn`]).

use super::filter::ErrorFilter;
use super::model::LoopModel;
use crate::ff::FfError;
use crate::setting::{SettingError, key, text};
use nalgebra::{DMatrix, DVector};

/// The learning laws (the module docs compare them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LawKind {
    /// Norm-optimal ILC: the weights `β_Δ`, `β_u` set what a trial corrects.
    NormOptimal,
    /// Inversion-based ILC through the lifted pseudo-inverse of the nominal loop (its
    /// Tikhonov form at [`INVERSE_REGULARIZATION`]), with a learning gain and an optional
    /// zero-phase filter on the error.
    Inverse,
}

impl LawKind {
    /// `norm-optimal` or `inverse`.
    pub fn parse(s: &str) -> Result<Self, FfError> {
        match s {
            "norm-optimal" | "normoptimal" | "no" => Ok(LawKind::NormOptimal),
            "inverse" | "inversion" => Ok(LawKind::Inverse),
            _ => Err(SettingError::new(
                "law",
                text(format!("unknown learning law '{s}' ("))
                    + key("law")
                    + "): norm-optimal or inverse",
            )
            .into()),
        }
    }

    /// Its name in the records.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::NormOptimal => "norm-optimal",
            LawKind::Inverse => "inverse",
        }
    }
}

/// The regularization `β` of the inversion-based law's pseudo-inverse, relative to the loop's
/// largest gain squared: directions of `G` whose singular value is below `√β g` = 1e-7 of the
/// largest (the unreachable first samples, 1e-21 to 1e-25 on stage-case8) are cut, the rest
/// inverted.
pub const INVERSE_REGULARIZATION: f64 = 1e-14;

/// The weights of norm-optimal ILC (the module docs), relative to the model's largest gain;
/// the inversion-based law is the same update at `β_Δ` = [`INVERSE_REGULARIZATION`], `β_u` = 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NormOptimal {
    /// `β_Δ`: the weight of the input's change from trial to trial.
    pub change_weight: f64,
    /// `β_u`: the weight of the input itself.
    pub input_weight: f64,
    /// `γ` in `(0, 1]`: the fraction of the optimal change taken each trial.
    pub learning_gain: f64,
    /// The cutoff \[Hz\] of the zero-phase low-pass `Q` on the measured error (a second-order
    /// Butterworth section run forwards, then backwards), `None`: the error as measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_filter_hz: Option<f64>,
}

impl NormOptimal {
    /// Refuses weights that are negative or not finite, or that are both zero (the update
    /// would invert `G`, whose first directions are unreachable).
    pub fn check(&self) -> Result<(), FfError> {
        for (name, v) in [
            ("change_weight", self.change_weight),
            ("input_weight", self.input_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SettingError::new(
                    name,
                    key(name) + format!(" must be a finite number >= 0, got {v}"),
                )
                .into());
            }
        }
        if !(self.learning_gain > 0.0 && self.learning_gain <= 1.0) {
            return Err(SettingError::new(
                "learning_gain",
                key("learning_gain") + format!(" must lie in (0, 1], got {}", self.learning_gain),
            )
            .into());
        }
        if self.change_weight + self.input_weight <= 0.0 {
            return Err(SettingError::new(
                "change_weight",
                key("change_weight") + " and " + key("input_weight") + " cannot both be 0: the update would invert the loop, which does not reach a trial's first samples",
            )
            .into());
        }
        if let Some(hz) = self.error_filter_hz
            && !(hz.is_finite() && hz > 0.0)
        {
            return Err(SettingError::new(
                "error_filter_hz",
                key("error_filter_hz") + format!(" must be a frequency > 0 in Hz, got {hz}"),
            )
            .into());
        }
        Ok(())
    }

    /// [`NormOptimal::check`], and the error filter's cutoff below the Nyquist frequency of
    /// `ts`.
    pub fn check_at(&self, ts: f64) -> Result<(), FfError> {
        self.check()?;
        match self.error_filter_hz {
            Some(hz) if hz >= 0.5 / ts => Err(SettingError::new(
                "error_filter_hz",
                key("error_filter_hz")
                    + format!(
                        " {hz} Hz must lie below the Nyquist frequency {} Hz",
                        0.5 / ts
                    ),
            )
            .into()),
            _ => Ok(()),
        }
    }

    /// The measured error as the update uses it: through the zero-phase filter where there is
    /// one.
    fn filtered<'a>(&self, e: &'a [f64], ts: f64) -> std::borrow::Cow<'a, [f64]> {
        match self.error_filter_hz {
            Some(hz) => std::borrow::Cow::Owned(ErrorFilter::new(hz, ts).zero_phase(e)),
            None => std::borrow::Cow::Borrowed(e),
        }
    }

    /// The next trial's input from this trial's input `u` and measured error `e` (`r - y`,
    /// same samples), by the backward Riccati recursion of the LQ problem
    /// `min Σ_t (e_t - y_t)² + ρ v_t² + σ (u_t + v_t)²` with `x_{t+1} = A x_t + B v_t`, `y_t =
    /// C x_t`, `x_0 = 0` (`ρ = β_Δ g²`, `σ = β_u g²`). Value function `xᵀ P_t x + 2 p_tᵀ x`:
    ///
    /// ```text
    /// h_t = ρ + σ + Bᵀ P_{t+1} B,   k_t = Bᵀ P_{t+1} A,   f_t = σ u_t + Bᵀ p_{t+1}
    /// P_t = CᵀC + Aᵀ P_{t+1} A - k_tᵀ k_t / h_t
    /// p_t = -Cᵀ e_t + Aᵀ p_{t+1} - k_tᵀ f_t / h_t
    /// v_t = -(k_t x_t + f_t) / h_t
    /// ```
    pub fn update(&self, model: &LoopModel, u: &[f64], e: &[f64]) -> Result<Vec<f64>, FfError> {
        self.check_at(model.ts)?;
        check_trial(u, e)?;
        let e = self.filtered(e, model.ts);
        let g2 = model.gain * model.gain;
        let (rho, sigma) = (self.change_weight * g2, self.input_weight * g2);
        let n = model.order();
        let len = u.len();
        let (a, b, c) = (&model.a, &model.b, &model.c);
        let at = a.transpose();
        let ct = c.transpose();
        let ctc = &ct * c;
        let mut p = DMatrix::<f64>::zeros(n, n);
        let mut pv = DVector::<f64>::zeros(n);
        // the gains k_t / h_t and offsets f_t / h_t, backwards
        let mut gains = vec![0.0; len * n];
        let mut offsets = vec![0.0; len];
        for t in (0..len).rev() {
            let pb = &p * b;
            let h = rho + sigma + b.dot(&pb);
            let k = pb.transpose() * a; // Bᵀ P A (P symmetric)
            let f = sigma * u[t] + b.dot(&pv);
            let kh = &k / h;
            for j in 0..n {
                gains[t * n + j] = kh[j];
            }
            offsets[t] = f / h;
            let pa = &p * a;
            let mut next = &ctc + &at * pa - kh.transpose() * &k;
            // keep P symmetric against rounding
            next = (&next + next.transpose()) * 0.5;
            pv = &ct * (-e[t]) + &at * &pv - kh.transpose() * f;
            p = next;
        }
        let mut x = DVector::<f64>::zeros(n);
        let mut out = Vec::with_capacity(len);
        for t in 0..len {
            let mut v = -offsets[t];
            for j in 0..n {
                v -= gains[t * n + j] * x[j];
            }
            out.push(u[t] + self.learning_gain * v);
            x = a * &x + b * v;
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            return Err(FfError::Internal(format!(
                "the learning update is not finite at sample {i}"
            )));
        }
        Ok(out)
    }

    /// The same update from the dense lifted matrix (`O(N³)`: the tests' oracle).
    pub fn update_dense(
        &self,
        model: &LoopModel,
        u: &[f64],
        e: &[f64],
    ) -> Result<Vec<f64>, FfError> {
        self.check_at(model.ts)?;
        check_trial(u, e)?;
        let e = self.filtered(e, model.ts);
        let n = u.len();
        let g = model.lifted(n);
        let g2 = model.gain * model.gain;
        let sigma = self.input_weight * g2;
        let w = (self.change_weight + self.input_weight) * g2;
        let lhs = g.transpose() * &g + DMatrix::<f64>::identity(n, n) * w;
        let uv = DVector::from_column_slice(u);
        let rhs = g.transpose() * DVector::from_column_slice(&e) - &uv * sigma;
        let du = lhs
            .cholesky()
            .ok_or_else(|| FfError::Internal("the lifted normal equations are singular".into()))?
            .solve(&rhs);
        Ok((uv + du * self.learning_gain).iter().copied().collect())
    }
}

/// The default weights of the law `kind` for a sensor of noise RMS `noise` (the module docs
/// give the measurements they come from).
pub fn default_law(kind: LawKind, noise: f64) -> NormOptimal {
    if kind == LawKind::Inverse {
        return NormOptimal {
            change_weight: INVERSE_REGULARIZATION,
            input_weight: 0.0,
            learning_gain: 1.0,
            error_filter_hz: None,
        };
    }
    if noise > 0.0 {
        NormOptimal {
            change_weight: DEFAULT_CHANGE_WEIGHT_NOISY,
            input_weight: DEFAULT_INPUT_WEIGHT_NOISY,
            error_filter_hz: None,
            learning_gain: 1.0,
        }
    } else {
        NormOptimal {
            change_weight: DEFAULT_CHANGE_WEIGHT,
            input_weight: 0.0,
            error_filter_hz: None,
            learning_gain: 1.0,
        }
    }
}

/// `β_Δ` without sensor noise: nearly the inverse of the loop.
pub const DEFAULT_CHANGE_WEIGHT: f64 = 1e-10;
/// `β_Δ` with sensor noise: each trial corrects less of what it measured, so that the noise
/// of one trial is not copied whole into the next.
pub const DEFAULT_CHANGE_WEIGHT_NOISY: f64 = 1e-8;
/// `β_u` with sensor noise (an input weight biases the whole move's input towards zero: on
/// stage-case8 even 1e-6 left 2.4 µm after ten trials).
pub const DEFAULT_INPUT_WEIGHT_NOISY: f64 = 0.0;

fn check_trial(u: &[f64], e: &[f64]) -> Result<(), FfError> {
    if u.is_empty() || u.len() != e.len() {
        return Err(FfError::InvalidArgument(format!(
            "a trial needs its input and its error on the same samples: {} inputs, {} errors",
            u.len(),
            e.len()
        )));
    }
    if let Some(i) = e.iter().chain(u).position(|v| !v.is_finite()) {
        return Err(FfError::InvalidArgument(format!(
            "the trial is not finite at value {i} (a missing or NaN sample)"
        )));
    }
    Ok(())
}

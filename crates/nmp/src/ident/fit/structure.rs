//! One structure fitted: its starts refined by Levenberg-Marquardt on the weighted relative
//! error, its poles and zeros, and its errors on held-out lines.

use super::lm::levenberg_marquardt;
use super::options::{AT_THE_ORIGIN, FOLDS, MAX_DELAY_SAMPLES};
use super::shape::Shape;
use super::start::starts;
use crate::ident::data::FitData;
use num_complex::Complex64;
use std::f64::consts::TAU;

/// How a structure's delay is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Tau {
    /// Given \[s\].
    Fixed(f64),
    /// A free parameter `τ ≥ 0`.
    Free,
    /// The best whole number of samples of this period.
    Whole(f64),
}

/// One structure: integrators, poles besides them, zeros, the delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Structure {
    pub(super) q: usize,
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) tau: Tau,
}

impl Structure {
    /// The free parameters: the gain, the poles, the zeros and a free delay.
    pub(super) fn parameters(&self) -> usize {
        1 + self.n + self.m + usize::from(self.tau == Tau::Free)
    }

    /// Whether it has an input delay (fitted or given).
    pub(super) fn has_delay(&self) -> bool {
        self.tau != Tau::Fixed(0.0)
    }

    /// As the record names it: `1 integrator(s), 3 poles, 2 zeros, a delay`.
    pub(super) fn text(&self) -> String {
        format!(
            "{} integrator(s), {} poles, {} zeros, {}",
            self.q,
            self.n,
            self.m,
            if self.has_delay() {
                "a delay"
            } else {
                "no delay"
            }
        )
    }
}

/// One structure fitted to `data`: `n` poles, `m` zeros, the delay started at `tau0`.
#[derive(Clone)]
pub(super) struct Fitted {
    pub(super) shape: Shape,
    theta: Vec<f64>,
    w0: f64,
    delay: f64,
}

impl Fitted {
    /// The response at `hz` (with the delay).
    pub(super) fn response(&self, hz: f64) -> Complex64 {
        let s = Complex64::new(0.0, TAU * hz / self.w0);
        let g = self.shape.eval(&self.theta, s);
        if self.shape.free_delay {
            g
        } else {
            g * Complex64::new(0.0, -TAU * hz * self.delay).exp()
        }
    }

    /// The relative error `|G_model/G - 1|` at each line of `data`.
    pub(super) fn relative_errors(&self, data: &FitData) -> Vec<f64> {
        data.hz
            .iter()
            .zip(&data.response)
            .map(|(&f, g)| (self.response(f) / g - 1.0).norm())
            .collect()
    }

    /// The delay \[s\].
    pub(super) fn delay_s(&self) -> f64 {
        if self.shape.free_delay {
            let d = *self.theta.last().unwrap_or(&0.0);
            d * d / self.w0
        } else {
            self.delay
        }
    }

    /// Poles and zeros in rad/s, and the gain of the ZPK form.
    pub(super) fn zpk(&self) -> (Vec<Complex64>, Vec<Complex64>, f64) {
        let sh = &self.shape;
        let th = &self.theta;
        let w0 = self.w0;
        let mut poles = Vec::new();
        let mut zeros = Vec::new();
        let mut i = 1;
        let pair = |w: f64, z: f64| -> [Complex64; 2] {
            let re = -z * w;
            let disc = z * z - 1.0;
            if disc < 0.0 {
                let im = w * (-disc).sqrt();
                [Complex64::new(re, im), Complex64::new(re, -im)]
            } else {
                let d = w * disc.sqrt();
                [Complex64::new(re + d, 0.0), Complex64::new(re - d, 0.0)]
            }
        };
        for _ in 0..sh.real_poles {
            poles.push(Complex64::new(-th[i].exp() * w0, 0.0));
            i += 1;
        }
        for _ in 0..sh.pole_pairs {
            poles.extend(pair(th[i].exp() * w0, th[i + 1].exp()));
            i += 2;
        }
        for _ in 0..sh.real_zeros {
            zeros.push(Complex64::new(th[i] * w0, 0.0));
            i += 1;
        }
        for _ in 0..sh.zero_pairs {
            zeros.extend(pair(th[i].exp() * w0, th[i + 1]));
            i += 2;
        }
        poles.extend(std::iter::repeat_n(
            Complex64::new(0.0, 0.0),
            sh.integrators,
        ));
        // G = K' Π(s̃ - z̃)/(s̃^q Π(s̃ - p̃)) with s̃ = s/ω₀: K = K' ω₀^(n + q - m)
        let excess = poles.len() as i32 - zeros.len() as i32;
        (zeros, poles, th[0] * w0.powi(excess))
    }

    /// The same structure refitted to `data` from this fit's parameters (the held-out folds).
    fn refit(&self, data: &FitData, weights: &[f64]) -> Option<Fitted> {
        let sn = normalized(&data.hz, self.w0);
        let target = targets(data, weights, self.delay);
        let resid = |th: &[f64]| residuals(&self.shape, th, &sn, &target, weights);
        let (theta, _) = levenberg_marquardt(self.theta.clone(), &resid, 100)?;
        Some(Fitted {
            shape: self.shape.clone(),
            theta,
            w0: self.w0,
            delay: self.delay,
        })
    }

    /// The relative error of each line when it is held out: the lines split into [`FOLDS`]
    /// folds (every `FOLDS`-th line), each fold predicted by the structure refitted on the
    /// others.
    pub(super) fn holdout_errors(&self, data: &FitData, weights: &[f64]) -> Option<Vec<f64>> {
        let mut out = vec![f64::NAN; data.hz.len()];
        for j in 0..FOLDS {
            let train = data.subset(|i| i % FOLDS != j);
            let tw: Vec<f64> = (0..weights.len())
                .filter(|i| i % FOLDS != j)
                .map(|i| weights[i])
                .collect();
            let f = self.refit(&train, &tw)?;
            for i in (j..data.hz.len()).step_by(FOLDS) {
                out[i] = (f.response(data.hz[i]) / data.response[i] - 1.0).norm();
            }
        }
        out.iter().all(|e| e.is_finite()).then_some(out)
    }

    /// Counts as integrators the real poles below [`AT_THE_ORIGIN`] of the lowest line
    /// `f_lo` \[Hz\], where they act as integrators on every line.
    pub(super) fn integrators_at_origin(&mut self, f_lo: f64) {
        let limit = AT_THE_ORIGIN * TAU * f_lo / self.w0;
        let mut k = 0;
        while k < self.shape.real_poles {
            if self.theta[1 + k].exp() < limit {
                self.theta.remove(1 + k);
                self.shape.real_poles -= 1;
                self.shape.integrators += 1;
            } else {
                k += 1;
            }
        }
    }
}

/// The weighted relative residuals `(G_model/G - 1) w_k` of `th` on the lines `sn` (normalized)
/// against `target`, the inverse measured responses with the fixed delay taken out, weighted:
/// `target_k = w_k e^{-jω_k τ} / G_k` (see [`targets`]).
fn residuals(
    shape: &Shape,
    th: &[f64],
    sn: &[Complex64],
    target: &[Complex64],
    w: &[f64],
) -> Option<Vec<f64>> {
    let f = shape.factors(th);
    let mut out = Vec::with_capacity(2 * sn.len());
    for k in 0..sn.len() {
        let e = f.eval(sn[k].im) * target[k] - w[k];
        if !(e.re.is_finite() && e.im.is_finite()) {
            return None;
        }
        out.push(e.re);
        out.push(e.im);
    }
    Some(out)
}

/// The lines' targets of [`residuals`]: `w_k e^{-j 2π f_k τ} / G_k`, so that `(G_model
/// e^{-jωτ}/G_k - 1) w_k = G_model target_k - w_k`.
fn targets(data: &FitData, weights: &[f64], tau: f64) -> Vec<Complex64> {
    data.hz
        .iter()
        .zip(&data.response)
        .zip(weights)
        .map(|((&f, g), w)| *w * Complex64::new(0.0, -TAU * f * tau).exp() / g)
        .collect()
}

/// Fits one structure to `data` weighted by `weights`: the best of every start (poles by
/// vector fitting and by Sanathanan-Koerner, each delay start) after Levenberg-Marquardt.
pub(super) fn fit_structure(
    data: &FitData,
    weights: &[f64],
    st: Structure,
    w0: f64,
) -> Option<Fitted> {
    let f_max = *data.hz.last()?;
    let delay_starts: Vec<f64> = match st.tau {
        Tau::Fixed(t) => vec![t],
        Tau::Free => [0.0, 0.3, 1.0, 2.0]
            .iter()
            .map(|k| k / (TAU * f_max))
            .collect(),
        Tau::Whole(ts) => (0..=MAX_DELAY_SAMPLES).map(|k| k as f64 * ts).collect(),
    };
    let free = st.tau == Tau::Free;
    let sn = normalized(&data.hz, w0);
    let mut best: Option<(f64, Fitted)> = None;
    for (tau0, (shape, th0)) in delay_starts.iter().flat_map(|&t| {
        starts(data, &sn, weights, st.n, st.m, st.q, t, free, w0)
            .into_iter()
            .map(move |s| (t, s))
    }) {
        let fixed_delay = if free { 0.0 } else { tau0 };
        let target = targets(data, weights, fixed_delay);
        let resid = |th: &[f64]| residuals(&shape, th, &sn, &target, weights);
        let Some((th, cost)) = levenberg_marquardt(th0, &resid, 200) else {
            continue;
        };
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((
                cost,
                Fitted {
                    shape,
                    theta: th,
                    w0,
                    delay: fixed_delay,
                },
            ));
        }
    }
    best.map(|b| b.1)
}

/// The lines' normalized `s̃ = j 2π f/ω₀`.
fn normalized(hz: &[f64], w0: f64) -> Vec<Complex64> {
    hz.iter()
        .map(|f| Complex64::new(0.0, TAU * f / w0))
        .collect()
}

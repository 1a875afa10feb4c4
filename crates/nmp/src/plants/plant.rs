//! The plant: its continuous model, units, input delay and measured uncertainty, and the
//! errors of the plant library.

use crate::lti::{Continuous, LtiError, Tf, Zpk};
use crate::poly::common_roots;
use num_complex::Complex64;
use serde::Serialize;

/// Errors of the plant library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// No plant of that name.
    #[error("unknown plant '{name}'; known plants: {known} (or the path of a .toml plant file)")]
    UnknownPlant {
        /// The name asked for.
        name: String,
        /// The names on offer.
        known: String,
    },
    /// A spec parameter that the plant does not take.
    #[error("plant '{plant}' has no parameter '{key}'; it takes: {allowed}")]
    UnknownParameter {
        /// The plant.
        plant: String,
        /// The parameter given.
        key: String,
        /// The parameters on offer.
        allowed: String,
    },
    /// A malformed or out-of-range parameter value.
    #[error("plant '{plant}': parameter '{key}': {message}")]
    BadParameter {
        /// The plant.
        plant: String,
        /// The parameter.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// An input delay that is not a finite number of seconds `>= 0`.
    #[error("the input delay must be a finite number of seconds >= 0, got {0}")]
    BadDelay(f64),
    /// A plant spec that names a directory.
    #[error(
        "the plant '{0}' is a directory: give a plant file (.toml) in it, or a plant's name (nmp plants lists them)"
    )]
    Directory(String),
    /// A plant file that cannot be read or parsed.
    #[error("plant file '{path}': {message}")]
    File {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The model has a pole and a zero at the same place.
    #[error(
        "the model is not irreducible: a zero and a pole coincide at {re}{im:+}j; cancel the common factor (the methods need an irreducible model, (2.1))"
    )]
    CommonPoleZero {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// A plant needs at least one pole.
    #[error("a plant needs at least one pole (a static gain is not a dynamic plant)")]
    NoDynamics,
    /// The LTI core refused the model.
    /// A perturbation of the model that is malformed or out of its domain
    /// ([`super::perturb::Perturbation`]), or a plant it cannot be applied to.
    #[error("{0}")]
    Perturbation(String),
    #[error(transparent)]
    Lti(#[from] LtiError),
}

impl From<crate::poly::PolyError> for PlantError {
    fn from(e: crate::poly::PolyError) -> Self {
        PlantError::Lti(LtiError::Poly(e))
    }
}

/// Physical units of a plant's input and output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Units {
    /// Input unit (e.g. `N`).
    pub input: String,
    /// Output unit (e.g. `m`).
    pub output: String,
}

impl Default for Units {
    fn default() -> Self {
        Units {
            input: "u".into(),
            output: "y".into(),
        }
    }
}

/// A continuous-time plant `P_n(s) = B(s)/A(s)` (2.1): proper, irreducible, with at least one
/// pole, in transfer-function and ZPK form.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    name: String,
    description: String,
    units: Units,
    tf: Tf<Continuous>,
    zpk: Zpk<Continuous>,
    delay: f64,
    uncertainty: Option<Uncertainty>,
}

/// A model's multiplicative uncertainty `W(f)`: a bound on `|P/P_model - 1|`, given at
/// increasing frequencies (what `nmp fit` measures, the plant file's `[uncertainty]` table).
/// Between the points it is read linearly in `log f`; beyond the ends it is the end's value.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Uncertainty {
    hz: Vec<f64>,
    relative: Vec<f64>,
}

impl Uncertainty {
    /// The bound `relative[i]` at `hz[i]`: refused unless the lists are of one length (at
    /// least one point), the frequencies positive and increasing and the bounds finite and
    /// `>= 0`.
    pub fn new(hz: Vec<f64>, relative: Vec<f64>) -> Result<Self, String> {
        if hz.is_empty() || hz.len() != relative.len() {
            return Err(format!(
                "hz and relative must be lists of one length, at least one point (got {} and {})",
                hz.len(),
                relative.len()
            ));
        }
        if let Some(i) = (0..hz.len()).find(|&i| !(hz[i].is_finite() && hz[i] > 0.0)) {
            return Err(format!("hz[{i}] = {} is not a positive frequency", hz[i]));
        }
        if hz.windows(2).any(|w| w[1] <= w[0]) {
            return Err("hz must increase".into());
        }
        if let Some(i) = (0..hz.len()).find(|&i| !(relative[i].is_finite() && relative[i] >= 0.0)) {
            return Err(format!(
                "relative[{i}] = {} is not a bound >= 0",
                relative[i]
            ));
        }
        Ok(Self { hz, relative })
    }

    /// The frequencies \[Hz\].
    pub fn hz(&self) -> &[f64] {
        &self.hz
    }

    /// The bounds at them.
    pub fn relative(&self) -> &[f64] {
        &self.relative
    }

    /// `W` at `hz`.
    pub fn at(&self, hz: f64) -> f64 {
        let (f, w) = (&self.hz, &self.relative);
        let last = f.len() - 1;
        if hz <= f[0] {
            return w[0];
        }
        if hz >= f[last] {
            return w[last];
        }
        let j = f.partition_point(|x| *x <= hz).clamp(1, last);
        let t = (hz / f[j - 1]).ln() / (f[j] / f[j - 1]).ln();
        w[j - 1] + t * (w[j] - w[j - 1])
    }
}

/// Relative tolerance under which a zero and a pole count as the same point.
pub const COMMON_ROOT_TOLERANCE: f64 = 1e-7;

impl Plant {
    /// A plant from a transfer function; refuses reducible models.
    pub fn new(
        name: impl Into<String>,
        description: impl Into<String>,
        units: Units,
        tf: Tf<Continuous>,
    ) -> Result<Self, PlantError> {
        if tf.order() == 0 {
            return Err(PlantError::NoDynamics);
        }
        let zpk = tf.to_zpk()?;
        if let Some(z) = common_roots(zpk.zeros(), zpk.poles(), COMMON_ROOT_TOLERANCE).first() {
            return Err(PlantError::CommonPoleZero { re: z.re, im: z.im });
        }
        Ok(Plant {
            name: name.into(),
            description: description.into(),
            units,
            tf,
            zpk,
            delay: 0.0,
            uncertainty: None,
        })
    }

    /// A plant from a ZPK model, which is kept as given (exact repeated poles, for instance).
    pub fn from_zpk(
        name: impl Into<String>,
        description: impl Into<String>,
        units: Units,
        zpk: Zpk<Continuous>,
    ) -> Result<Self, PlantError> {
        if zpk.poles().is_empty() {
            return Err(PlantError::NoDynamics);
        }
        if let Some(z) = common_roots(zpk.zeros(), zpk.poles(), COMMON_ROOT_TOLERANCE).first() {
            return Err(PlantError::CommonPoleZero { re: z.re, im: z.im });
        }
        Ok(Plant {
            name: name.into(),
            description: description.into(),
            units,
            tf: zpk.to_tf()?,
            zpk,
            delay: 0.0,
            uncertainty: None,
        })
    }

    /// Short name (the spec it came from).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// One-line description with the equation it implements.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Units of input and output.
    pub fn units(&self) -> &Units {
        &self.units
    }
    /// Transfer function.
    pub fn tf(&self) -> &Tf<Continuous> {
        &self.tf
    }
    /// Zero-pole-gain form.
    pub fn zpk(&self) -> &Zpk<Continuous> {
        &self.zpk
    }

    /// The realization the simulations run: the block-modal one of the ZPK form
    /// ([`crate::lti::block_modal`]), accurate at any order; the balanced companion form of the
    /// transfer function only where the partial fractions cannot be formed.
    pub fn realization(&self) -> Result<crate::lti::Ss<Continuous>, crate::lti::LtiError> {
        match crate::lti::block_modal::BlockModal::new(&self.zpk) {
            Ok(b) => Ok(b.ss),
            Err(_) => crate::lti::Ss::from_tf(&self.tf),
        }
    }
    /// Order `n`.
    pub fn order(&self) -> usize {
        self.tf.order()
    }

    /// The input delay \[s\]: the plant is `e^{-s delay} G(s)` with `G` = [`Plant::tf`].
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// The same plant behind an input delay of `delay` seconds (finite, `>= 0`).
    pub fn with_delay(mut self, delay: f64) -> Result<Self, PlantError> {
        if !(delay.is_finite() && delay >= 0.0) {
            return Err(PlantError::BadDelay(delay));
        }
        self.delay = delay;
        Ok(self)
    }

    /// The model's measured uncertainty, where it carries one (a plant file's
    /// `[uncertainty]`, written by `nmp fit`).
    pub fn uncertainty(&self) -> Option<&Uncertainty> {
        self.uncertainty.as_ref()
    }

    /// The same plant with the uncertainty `w`.
    pub fn with_uncertainty(mut self, w: Uncertainty) -> Self {
        self.uncertainty = Some(w);
        self
    }
}

/// `[re, im]` pairs for JSON output.
pub fn complex_pairs(v: &[Complex64]) -> Vec<[f64; 2]> {
    v.iter().map(|z| [z.re, z.im]).collect()
}

//! The nominal loop from the feedforward input to the output, sampled (the module docs of
//! [`crate::learn`]: the learning model), and the frequency grid the checks use.

use crate::control::PidDesign;
use crate::ff::FfError;
use crate::plants::Plant;
use nalgebra::{DMatrix, DVector, RowDVector};

/// The nominal loop from the feedforward input to the output, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopModel {
    pub(super) a: DMatrix<f64>,
    pub(super) b: DVector<f64>,
    pub(super) c: RowDVector<f64>,
    pub(super) gain: f64,
    pub(super) ts: f64,
}

impl LoopModel {
    /// The loop of `plant` at `ts` closed by `feedback` (`None`: the plant alone).
    pub fn new(plant: &Plant, ts: f64, feedback: Option<&PidDesign>) -> Result<Self, crate::Error> {
        let (a, b, c) = crate::control::feedforward_loop(plant, ts, feedback)?;
        let mut m = LoopModel {
            a,
            b,
            c,
            gain: 1.0,
            ts,
        };
        m.gain = m.peak_gain();
        if !(m.gain.is_finite() && m.gain > 0.0) {
            return Err(FfError::Internal(format!(
                "the loop from the feedforward to the output has no finite gain ({})",
                m.gain
            ))
            .into());
        }
        Ok(m)
    }

    /// Its largest gain over frequency, as computed once at construction ([`LoopModel::peak_gain`]):
    /// the scale of the law's weights.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// States.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Its largest gain over frequency, on [`GRID_POINTS`] log-spaced points up to the Nyquist
    /// frequency.
    pub fn peak_gain(&self) -> f64 {
        self.grid_response()
            .iter()
            .map(|g| g.norm())
            .fold(0.0, |m: f64, g| {
                if g.is_finite() {
                    m.max(g)
                } else {
                    f64::INFINITY
                }
            })
    }

    /// The frequency response on the [`GRID_POINTS`] points of the grid.
    pub fn grid_response(&self) -> Vec<num_complex::Complex64> {
        grid().map(|w| self.frequency_response(w)).collect()
    }

    /// The frequency response `C (z I - A)⁻¹ B` at `z = e^{jω}` (`ω` in radians per sample).
    pub fn frequency_response(&self, w: f64) -> num_complex::Complex64 {
        let n = self.order();
        let z = num_complex::Complex64::from_polar(1.0, w);
        let m = DMatrix::<num_complex::Complex64>::from_fn(n, n, |i, j| {
            let d = if i == j {
                z
            } else {
                num_complex::Complex64::new(0.0, 0.0)
            };
            d - self.a[(i, j)]
        });
        let b = self.b.map(|x| num_complex::Complex64::new(x, 0.0));
        match m.lu().solve(&b) {
            Some(x) => (0..n).map(|i| x[i] * self.c[i]).sum(),
            None => num_complex::Complex64::new(f64::INFINITY, 0.0),
        }
    }

    /// `G u`: the output of the loop from rest for the input `u`.
    pub fn response(&self, u: &[f64]) -> Vec<f64> {
        let mut x = DVector::zeros(self.order());
        u.iter()
            .map(|&v| {
                let y = (&self.c * &x)[(0, 0)];
                x = &self.a * &x + &self.b * v;
                y
            })
            .collect()
    }

    /// The lifted `N × N` matrix `G` (for tests: `N` small).
    pub fn lifted(&self, n: usize) -> DMatrix<f64> {
        let mut markov = Vec::with_capacity(n);
        let mut x = self.b.clone();
        markov.push(0.0);
        for _ in 1..n {
            markov.push((&self.c * &x)[(0, 0)]);
            x = &self.a * &x;
        }
        DMatrix::from_fn(n, n, |i, j| if i >= j { markov[i - j] } else { 0.0 })
    }
}

/// Points of the frequency grids (log-spaced from 1e-5 of the Nyquist frequency to it).
pub const GRID_POINTS: usize = 400;

pub(super) fn grid() -> impl Iterator<Item = f64> {
    (0..GRID_POINTS).map(|i| {
        std::f64::consts::PI * 10f64.powf(-5.0 * (1.0 - i as f64 / (GRID_POINTS - 1) as f64))
    })
}

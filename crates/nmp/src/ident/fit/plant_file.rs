//! The fitted model as a plant file ([`Fit::plant_toml`]).

use super::model::Fit;
use super::uncertainty::UNCERTAINTY_QUANTILE;

impl Fit {
    /// The model as a plant file (the ZPK form that `nmp::plants` reads), with the units named.
    pub fn plant_toml(&self, name: &str, description: &str, input: &str, output: &str) -> String {
        let roots = |v: &[[f64; 2]]| -> String {
            v.iter()
                .map(|z| {
                    if z[1] == 0.0 {
                        format!("{:e}", z[0])
                    } else {
                        format!("[{:e}, {:e}]", z[0], z[1])
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let q = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
        let mut t = format!(
            "# fitted by nmp fit: median relative error {:.4}, 90th percentile {:.4}\nname = \"{}\"\ndescription = \"{}\"\nzeros = [{}]\npoles = [{}]\ngain = {:e}\n",
            self.fit.median_relative_error,
            self.fit.p90_relative_error,
            q(name),
            q(description),
            roots(&self.model.zeros),
            roots(&self.model.poles),
            self.model.gain
        );
        if self.model.delay > 0.0 {
            t.push_str(&format!("delay = {:e}\n", self.model.delay));
        }
        t.push_str(&format!(
            "\n[units]\ninput = \"{}\"\noutput = \"{}\"\n",
            q(input),
            q(output)
        ));
        if !self.uncertainty.is_empty() {
            let list = |v: Vec<f64>| {
                v.iter()
                    .map(|x| format!("{x:e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            t.push_str(&format!(
                "\n# the model's uncertainty: the {}th percentile of |P/P_model - 1| over the measured lines\n[uncertainty]\nhz = [{}]\nrelative = [{}]\n",
                (100.0 * UNCERTAINTY_QUANTILE).round(),
                list(self.uncertainty.iter().map(|p| p.hz).collect()),
                list(self.uncertainty.iter().map(|p| p.relative).collect())
            ));
        }
        t
    }
}

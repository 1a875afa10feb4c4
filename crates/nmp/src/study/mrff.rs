//! `nmp mrff`: the realizations of the multirate feedforward (Chapter 6), their frame lengths
//! and lifted condition numbers (Table 6.2), and Table 6.1's comparison without feedback, with
//! its record.

use crate::ff::modal::{ModalForm, lift_mode};
use crate::ff::{LiftedPlant, Method, Problem, design};
use crate::sim::{SimOptions, metrics, simulate};
use serde_json::{Value, json};

/// `nmp mrff`: the realizations of the multirate feedforward on `p` (the CCF lift, which may be
/// numerically singular, and the modal lift of the slowest mode) and Table 6.1's comparison
/// without feedback.
#[derive(Debug)]
pub struct MrffStudy {
    /// The record (`realizations`, `table_6_1`, `modes`).
    pub record: Value,
}

impl MrffStudy {
    /// Runs the study on `p`.
    pub fn run(p: &Problem) -> Result<Self, crate::Error> {
        let plant = p.plant;
        // the CCF lift may be numerically singular for high orders: reported, not fatal
        let lifted = LiftedPlant::new(plant.tf(), p.ts);
        let mf = ModalForm::new(p)?;
        let lift = lift_mode(&mf.modes[0], p.ts);
        let ccf_entry = match &lifted {
            Ok(l) => {
                json!({"name": "ccf", "frame_samples": l.frame_samples(), "condition_number": l.condition_number(),
                "condition_number_balanced": l.condition_number_balanced()})
            }
            Err(e) => {
                json!({"name": "ccf", "frame_samples": plant.order(), "condition_number": null,
                "singular": true, "reason": e.to_string()})
            }
        };
        let realizations = json!([
            ccf_entry,
            {"name": "modal", "frame_samples": mf.modes[0].order, "condition_number": lift.condition,
             "transform_route": mf.route, "transform_residual": mf.residual},
        ]);
        let mut table = Vec::new();
        for m in [Method::Mrff2ndApprox, Method::MrffCcf, Method::MrffModal] {
            let ff = match design(m, p) {
                Ok(ff) => ff,
                Err(e) if e.is_not_applicable() => {
                    table.push(json!({"method": m.name(), "refused": e.to_string()}));
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            let tr = simulate(p, &ff, &SimOptions::default())?;
            let x = metrics(p, &tr);
            // the error every n T_u (the CCF frames) and every 2 T_u, sample-wise
            let at = |every: i64| tr.max_error_every(every);
            table.push(json!({
                "method": m.name(), "frame_samples": ff.frame_samples,
                "max_error_samples": x.max_error_samples, "max_error_every_n_samples": at(plant.order() as i64),
                "max_error_every_2_samples": at(2), "max_error_intersample": x.max_error_intersample,
            }));
        }
        Ok(MrffStudy {
            record: json!({
                "plant": plant.name(), "ts": p.ts, "realizations": realizations, "table_6_1": table,
                "modes": mf.modes,
            }),
        })
    }
}

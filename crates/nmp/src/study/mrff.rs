//! `nmp mrff` / `nmp.mrff`: the realizations of the multirate feedforward (Chapter 6), their
//! frame lengths and lifted condition numbers (Table 6.2), and Table 6.1's comparison without
//! feedback, as a typed request ([`MrffRequest`]) and record ([`MrffReport`], the JSON
//! contract).

use super::request::{Resolved, Setup};
use crate::ff::modal::{ModalForm, Mode, lift_mode};
use crate::ff::{LiftedPlant, Method, design};
use crate::sim::{SimOptions, metrics, simulate};
use serde::{Deserialize, Serialize};

/// The plant of `nmp mrff` when none is given: Chapter 6's example.
pub const DEFAULT_PLANT: &str = "ch6";

/// The methods of Table 6.1, in its order.
pub const TABLE_6_1_METHODS: [Method; 3] =
    [Method::Mrff2ndApprox, Method::MrffCcf, Method::MrffModal];

/// `nmp mrff` / `nmp.mrff`: the realizations of the multirate feedforward on one plant (the
/// CCF lift, which may be numerically singular, and the modal lift of the slowest mode) and
/// Table 6.1's comparison without feedback.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct MrffRequest {
    /// Plant (default [`DEFAULT_PLANT`]), the reference of Table 6.1, sampling period.
    #[serde(flatten)]
    pub setup: Setup,
}

/// The result of an [`MrffRequest`].
#[derive(Debug, Clone)]
pub struct MrffStudy {
    /// The record (the `mrff` contract).
    pub report: MrffReport,
    /// The plant and reference.
    pub setup: Resolved,
}

/// The record of `nmp mrff --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MrffReport {
    /// The plant's name.
    pub plant: String,
    /// The sampling period \[s\].
    pub ts: f64,
    /// The CCF lift, then the modal lift of the slowest mode (Table 6.2).
    pub realizations: Vec<Realization>,
    /// Table 6.1's rows without feedback.
    pub table_6_1: Vec<Table61Row>,
    /// The modes of the modal form, slowest first.
    pub modes: Vec<Mode>,
}

/// A realization of the multirate feedforward (Table 6.2).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Realization {
    /// The lifted controllable canonical form.
    Ccf(CcfRealization),
    /// The CCF lift where it is numerically singular (reported, not fatal).
    CcfSingular(SingularRealization),
    /// The lift of the slowest mode of the modal form.
    Modal(ModalRealization),
}

/// The CCF lift's record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CcfRealization {
    /// `"ccf"`.
    pub name: &'static str,
    /// Samples per frame.
    pub frame_samples: usize,
    /// The lifted input matrix's condition number.
    pub condition_number: f64,
    /// The same, balanced (the system solved).
    pub condition_number_balanced: f64,
}

/// A singular CCF lift's record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SingularRealization {
    /// `"ccf"`.
    pub name: &'static str,
    /// Samples per frame (the plant's order).
    pub frame_samples: usize,
    /// Always `None` (null).
    pub condition_number: Option<f64>,
    /// Always `true`.
    pub singular: bool,
    /// Why the lift failed.
    pub reason: String,
}

/// The modal lift's record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModalRealization {
    /// `"modal"`.
    pub name: &'static str,
    /// Samples per frame (the mode's order).
    pub frame_samples: usize,
    /// The lifted input matrix's condition number (Table 6.2).
    pub condition_number: f64,
    /// Which route gave the transformation `T` to the modal form.
    pub transform_route: &'static str,
    /// Its relative residual.
    pub transform_residual: f64,
}

/// One row of Table 6.1: a method run without feedback, or why it does not apply.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table61Row {
    /// The method.
    pub method: Method,
    /// Why it does not apply (absent where it ran).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
    /// The run (absent where refused).
    #[serde(flatten)]
    pub ran: Option<Table61Run>,
}

/// The errors of a Table 6.1 run, sample-wise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table61Run {
    /// Samples per frame.
    pub frame_samples: usize,
    /// The largest `|r - y|` at the samples.
    pub max_error_samples: f64,
    /// The same every `n` samples (the CCF frames, `n` the plant's order).
    pub max_error_every_n_samples: f64,
    /// The same every 2 samples.
    pub max_error_every_2_samples: f64,
    /// The largest error between the samples.
    pub max_error_intersample: f64,
}

impl MrffRequest {
    /// Runs the study.
    pub fn run(&self) -> Result<MrffStudy, crate::Error> {
        let setup = self.setup.resolve(Some(DEFAULT_PLANT))?;
        let p = setup.problem(None)?;
        let plant = p.plant();
        // the CCF lift may be numerically singular for high orders: reported, not fatal
        let lifted = LiftedPlant::new(plant.tf(), p.ts());
        let mf = ModalForm::new(&p)?;
        let lift = lift_mode(&mf.modes[0], p.ts());
        let ccf = match &lifted {
            Ok(l) => Realization::Ccf(CcfRealization {
                name: "ccf",
                frame_samples: l.frame_samples(),
                condition_number: l.condition_number(),
                condition_number_balanced: l.condition_number_balanced(),
            }),
            Err(e) => Realization::CcfSingular(SingularRealization {
                name: "ccf",
                frame_samples: plant.order(),
                condition_number: None,
                singular: true,
                reason: e.to_string(),
            }),
        };
        let modal = Realization::Modal(ModalRealization {
            name: "modal",
            frame_samples: mf.modes[0].order,
            condition_number: lift.condition,
            transform_route: mf.route,
            transform_residual: mf.residual,
        });
        let mut table = Vec::new();
        for m in TABLE_6_1_METHODS {
            let ff = match design(m, &p) {
                Ok(ff) => ff,
                Err(e) if e.is_not_applicable() => {
                    table.push(Table61Row {
                        method: m,
                        refused: Some(e.to_string()),
                        ran: None,
                    });
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            let tr = simulate(&p, &ff, &SimOptions::default())?;
            let x = metrics(&p, &tr);
            // the error every n T_u (the CCF frames) and every 2 T_u, sample-wise
            table.push(Table61Row {
                method: m,
                refused: None,
                ran: Some(Table61Run {
                    frame_samples: ff.frame_samples,
                    max_error_samples: x.max_error_samples,
                    max_error_every_n_samples: tr.max_error_every(plant.order() as i64),
                    max_error_every_2_samples: tr.max_error_every(2),
                    max_error_intersample: x.max_error_intersample,
                }),
            });
        }
        let report = MrffReport {
            plant: plant.name().to_string(),
            ts: p.ts(),
            realizations: vec![ccf, modal],
            table_6_1: table,
            modes: mf.modes.clone(),
        };
        Ok(MrffStudy { report, setup })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The record's keys: a CCF realization that lifts has no `singular`; the modal one its
    /// route; the default plant is Chapter 6's.
    #[test]
    fn the_record_keeps_its_keys() {
        let s = MrffRequest::default().run().unwrap();
        assert_eq!(s.report.plant, "ch6");
        let v = serde_json::to_value(&s.report).unwrap();
        let keys = |o: &serde_json::Value| -> Vec<String> {
            o.as_object().unwrap().keys().cloned().collect()
        };
        assert_eq!(
            keys(&v),
            ["modes", "plant", "realizations", "table_6_1", "ts"]
        );
        assert_eq!(
            keys(&v["realizations"][0]),
            [
                "condition_number",
                "condition_number_balanced",
                "frame_samples",
                "name"
            ]
        );
        assert_eq!(v["realizations"][1]["name"], "modal");
        assert!(v["realizations"][1].get("transform_route").is_some());
        assert_eq!(v["table_6_1"].as_array().unwrap().len(), 3);
        let singular = Realization::CcfSingular(SingularRealization {
            name: "ccf",
            frame_samples: 4,
            condition_number: None,
            singular: true,
            reason: "singular".into(),
        });
        let v = serde_json::to_value(&singular).unwrap();
        assert!(v["condition_number"].is_null() && v["singular"] == true);
    }
}

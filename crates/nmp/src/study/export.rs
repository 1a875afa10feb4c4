//! `nmp export` / `nmp.export`: a design made ready for a C controller (the `nmp-c` crate's
//! ABI, header `crates/nmp-c/include/nmp.h`).
//!
//! The export holds what `nmp simulate` runs, in the form the C blocks take: the feedforward
//! table and the nominal output (from sample `k0`, each with the value held after it), the
//! feedback sections as `nmp-rt` runs them (the automatic PID or a `--controller` file), the
//! sampled plant's state space exactly as the simulator's plant block has it (the delay
//! included), and the run the simulation covers (its first sample, its length, the reference
//! at its samples). [`ExportRequest::run`] returns it as a record ([`ExportRecord`], the
//! `design.json` contract) and as the C99 header `nmp_design.h` ([`c_header`]); a C loop
//! built from them (`examples/c/closed_loop.c`) reproduces `nmp simulate --out`.
//!
//! Refused, with the reason: `fb-only` (no feedforward table: its feedback acts on `r - y`), a
//! plant whose sampled order exceeds the C ABI's [`C_MAX_ORDER`], a controller of more than
//! [`C_MAX_SECTIONS`] sections.

use super::request::{DesignRequest, FeedbackSettings};
use crate::ff::FfError;
use crate::sim::{loop_window, sampled_plant};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// The plant states the C ABI's state-space block holds (`NMP_MAX_ORDER` of `nmp.h`; a test
/// keeps the two equal).
pub const C_MAX_ORDER: usize = 32;

/// The feedback sections the C ABI's controller holds (`NMP_MAX_SECTIONS` of `nmp.h`).
pub const C_MAX_SECTIONS: usize = 6;

/// The export's request: the design (as `nmp design`) and the feedback (as `nmp simulate`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ExportRequest {
    /// Plant, reference, sampling period, method, window and limits.
    #[serde(flatten)]
    pub design: DesignRequest,
    /// The feedback controller (a controller file, or the automatic PID).
    #[serde(flatten)]
    pub feedback_settings: FeedbackSettings,
    /// A feedforward table to export instead of designing one (the CSV of `nmp design --out`
    /// or of `nmp learn --out`: `t,u,y_nominal`, e.g. a feedforward learned from trials),
    /// exported as it is: `method` must then be empty, and the record's `method` is `table`
    /// ([`super::request::table_run`]).
    pub ff: Option<std::path::PathBuf>,
}

/// Units of the exported data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportUnits {
    /// Time (`s`).
    pub time: String,
    /// The plant input (the tables `u_ff`).
    pub input: String,
    /// The plant output (`y_nominal`, `reference`).
    pub output: String,
}

/// The feedback sections.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportFeedback {
    /// `automatic` or the controller file.
    pub source: String,
    /// `[b0, b1, b2, a1, a2]` per section, applied in order to `y_nominal - y`.
    pub sections: Vec<[f64; 5]>,
}

/// The sampled plant as the simulator's plant block runs it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportPlantModel {
    /// States (the delay's included).
    pub order: usize,
    /// `A`, row-major `order × order`.
    pub a: Vec<f64>,
    /// `B`.
    pub b: Vec<f64>,
    /// `C`.
    pub c: Vec<f64>,
    /// `D`.
    pub d: f64,
}

/// The run `nmp simulate` covers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportRun {
    /// The sample index of the first step.
    pub start: i64,
    /// The time of the first step \[s\].
    pub t_start: f64,
    /// Steps.
    pub samples: usize,
    /// The reference at the steps' samples.
    pub reference: Vec<f64>,
}

/// `design.json`: everything `nmp_design.h` holds. These keys are a contract.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportRecord {
    /// The version of nmp that exported it.
    pub nmp_version: String,
    /// The plant's name.
    pub plant: String,
    /// The method (`table` for a table exported as it is).
    pub method: String,
    /// The reference's spec.
    pub traj: String,
    /// Units.
    pub units: ExportUnits,
    /// Sampling period \[s\].
    pub ts: f64,
    /// The sample index of the tables' first entries.
    pub k0: i64,
    /// The time of the tables' first entries, `k0 ts` \[s\].
    pub t0: f64,
    /// The feedforward input from sample `k0`.
    pub u_ff: Vec<f64>,
    /// The input held after the table.
    pub u_ff_final: f64,
    /// The nominal output from sample `k0`.
    pub y_nominal: Vec<f64>,
    /// The nominal output held after the table.
    pub y_nominal_final: f64,
    /// Samples per frame of the design.
    pub frame_samples: usize,
    /// Preactuation \[s\].
    pub preactuation_time: f64,
    /// The feedback controller.
    pub feedback: ExportFeedback,
    /// The sampled plant.
    pub plant_model: ExportPlantModel,
    /// The simulated run.
    pub run: ExportRun,
}

/// The export: the record and the header's text.
#[derive(Debug, Clone)]
pub struct Exported {
    /// `design.json`.
    pub record: ExportRecord,
    /// `nmp_design.h`.
    pub header: String,
}

impl ExportRequest {
    /// Designs, builds the controller and the plant block as `nmp simulate` does, and checks
    /// them against the C ABI's capacities.
    pub fn run(&self) -> Result<Exported, crate::Error> {
        let d = &self.design;
        let setup = d.setup.resolve(None)?;
        let method = d.method_unless_table(self.ff.as_deref())?;
        if let Some(m) = method.filter(|m| m.feedback_on_reference()) {
            return Err(FfError::InvalidArgument(format!(
                "method {} has no feedforward table to export (its feedback acts on r - y): export a method with one, e.g. pptc",
                m.name()
            ))
            .into());
        }
        let p = d.window.problem(&setup, &d.limits)?;
        let ff = d.feedforward(method, self.ff.as_deref(), &p)?;
        let fb = self.feedback_settings.design(&setup.plant, p.ts())?;
        if fb.sections.len() > C_MAX_SECTIONS {
            return Err(FfError::InvalidArgument(format!(
                "the feedback controller has {} sections; the C controller holds {C_MAX_SECTIONS} (NMP_MAX_SECTIONS)",
                fb.sections.len()
            ))
            .into());
        }
        let sim = sampled_plant(&setup.plant, p.ts(), 1)?;
        if sim.order() > C_MAX_ORDER {
            return Err(FfError::InvalidArgument(format!(
                "the sampled plant has {} states (its delay's included); the C state-space block holds {C_MAX_ORDER} (NMP_MAX_ORDER): export a plant of lower order",
                sim.order()
            ))
            .into());
        }
        let (a, b, c, dd) = sim.runtime_matrices();
        let (start, samples) = loop_window(&p, &ff);
        let reference = (0..samples)
            .map(|i| p.reference().eval((start + i as i64) as f64 * p.ts(), 0))
            .collect();
        let units = setup.plant.units();
        let record = ExportRecord {
            nmp_version: env!("CARGO_PKG_VERSION").to_string(),
            plant: setup.plant.name().to_string(),
            method: ff.label().to_string(),
            traj: setup.traj.clone(),
            units: ExportUnits {
                time: "s".into(),
                input: units.input.clone(),
                output: units.output.clone(),
            },
            ts: p.ts(),
            k0: ff.k0(),
            t0: ff.k0() as f64 * p.ts(),
            u_ff: ff.u().to_vec(),
            u_ff_final: ff.u_final(),
            y_nominal: ff.y_nominal().to_vec(),
            y_nominal_final: ff.y_nominal().last().copied().unwrap_or(0.0),
            frame_samples: ff.frame_samples(),
            preactuation_time: ff.preactuation_time(),
            feedback: ExportFeedback {
                source: fb.source.clone(),
                sections: fb.sections.clone(),
            },
            plant_model: ExportPlantModel {
                order: sim.order(),
                a,
                b,
                c,
                d: dd,
            },
            run: ExportRun {
                start,
                t_start: start as f64 * p.ts(),
                samples,
                reference,
            },
        };
        let header = c_header(&record);
        Ok(Exported { record, header })
    }
}

/// A double as a C literal that reads back to the same bits (Rust's shortest round-trip
/// digits in exponent form: `1.6e-3`, `0e0`).
fn c_double(v: f64) -> String {
    format!("{v:e}")
}

/// `s` safe inside a C comment.
fn comment(s: &str) -> String {
    s.replace("*/", "* /")
}

fn c_array(out: &mut String, name: &str, values: &[f64]) {
    let _ = writeln!(out, "static const double {name}[{}] = {{", values.len());
    for chunk in values.chunks(4) {
        let line: Vec<String> = chunk.iter().map(|v| c_double(*v)).collect();
        let _ = writeln!(out, "    {},", line.join(", "));
    }
    out.push_str("};\n\n");
}

/// `nmp_design.h`: C99, needing only `nmp.h`. The tables as `static const double` arrays, the
/// scalars as macros, the sections as `NmpSection`s, `NMP_DESIGN_INIT(ctrl)` and
/// `NMP_DESIGN_PLANT_INIT(plant)` to initialize the blocks.
pub fn c_header(r: &ExportRecord) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "/*\n * nmp_design.h: exported by nmp {} (`nmp export`); do not edit.\n *\n * plant:  {}\n * method: {}\n * traj:   {}\n * units:  time [s], input [{}], output [{}]\n * Ts = {} s; tables from sample k0 = {} (t0 = {} s), {} samples, then the final values held;\n * feedback: {} ({} sections on y_nominal - y); plant model of order {} (sampled, ZOH);\n * the simulated run: {} samples from sample {}.\n *\n * Needs nmp.h (crates/nmp-c/include). The arrays are static: include this header in one\n * translation unit.\n */\n\n",
        r.nmp_version,
        comment(&r.plant),
        r.method,
        comment(&r.traj),
        comment(&r.units.input),
        comment(&r.units.output),
        c_double(r.ts),
        r.k0,
        c_double(r.t0),
        r.u_ff.len(),
        comment(&r.feedback.source),
        r.feedback.sections.len(),
        r.plant_model.order,
        r.run.samples,
        r.run.start,
    );
    h.push_str("#ifndef NMP_DESIGN_H\n#define NMP_DESIGN_H\n\n#include \"nmp.h\"\n\n");
    let define = |h: &mut String, name: &str, value: String, doc: &str| {
        let _ = writeln!(h, "/* {doc} */\n#define {name} {value}");
    };
    define(
        &mut h,
        "NMP_DESIGN_TS",
        format!("({})", c_double(r.ts)),
        "sampling period [s]",
    );
    define(
        &mut h,
        "NMP_DESIGN_K0",
        format!("(INT64_C({}))", r.k0),
        "sample index of the tables' first entries",
    );
    define(
        &mut h,
        "NMP_DESIGN_T0",
        format!("({})", c_double(r.t0)),
        "time of the tables' first entries, k0 Ts [s]",
    );
    define(
        &mut h,
        "NMP_DESIGN_SAMPLES",
        format!("{}", r.u_ff.len()),
        "entries of the tables",
    );
    define(
        &mut h,
        "NMP_DESIGN_U_FF_FINAL",
        format!("({})", c_double(r.u_ff_final)),
        "input held after the table",
    );
    define(
        &mut h,
        "NMP_DESIGN_Y_NOMINAL_FINAL",
        format!("({})", c_double(r.y_nominal_final)),
        "nominal output held after the table",
    );
    define(
        &mut h,
        "NMP_DESIGN_N_SECTIONS",
        format!("{}", r.feedback.sections.len()),
        "feedback sections",
    );
    define(
        &mut h,
        "NMP_DESIGN_PLANT_ORDER",
        format!("{}", r.plant_model.order),
        "states of the sampled plant",
    );
    define(
        &mut h,
        "NMP_DESIGN_PLANT_D",
        format!("({})", c_double(r.plant_model.d)),
        "the plant's feedthrough D",
    );
    define(
        &mut h,
        "NMP_DESIGN_RUN_START",
        format!("(INT64_C({}))", r.run.start),
        "sample index of the simulated run's first step",
    );
    define(
        &mut h,
        "NMP_DESIGN_RUN_SAMPLES",
        format!("{}", r.run.samples),
        "steps of the simulated run",
    );
    h.push('\n');
    h.push_str("/* the feedforward input from sample k0 [input unit] */\n");
    c_array(&mut h, "nmp_design_u_ff", &r.u_ff);
    h.push_str("/* the nominal output from sample k0 [output unit] */\n");
    c_array(&mut h, "nmp_design_y_nominal", &r.y_nominal);
    h.push_str(
        "/* the reference at the run's samples, from NMP_DESIGN_RUN_START [output unit] */\n",
    );
    c_array(&mut h, "nmp_design_reference", &r.run.reference);
    h.push_str("/* the sampled plant x+ = A x + B u, y = C x + D u (A row-major) */\n");
    c_array(&mut h, "nmp_design_plant_a", &r.plant_model.a);
    c_array(&mut h, "nmp_design_plant_b", &r.plant_model.b);
    c_array(&mut h, "nmp_design_plant_c", &r.plant_model.c);
    let _ = writeln!(
        h,
        "/* the feedback sections {{b0, b1, b2, a1, a2}}, in order */\nstatic const NmpSection nmp_design_sections[{}] = {{",
        r.feedback.sections.len().max(1)
    );
    for s in &r.feedback.sections {
        let c: Vec<String> = s.iter().map(|v| c_double(*v)).collect();
        let _ = writeln!(h, "    {{{}}},", c.join(", "));
    }
    if r.feedback.sections.is_empty() {
        h.push_str("    {0e0, 0e0, 0e0, 0e0, 0e0},\n");
    }
    h.push_str("};\n\n");
    h.push_str(
        "/* the controller's configuration: the tables, their final values, the first step at\n * NMP_DESIGN_RUN_START, the sections */\nstatic const NmpControllerConfig nmp_design_config = {\n    nmp_design_u_ff, NMP_DESIGN_SAMPLES, NMP_DESIGN_U_FF_FINAL,\n    nmp_design_y_nominal, NMP_DESIGN_SAMPLES, NMP_DESIGN_Y_NOMINAL_FINAL,\n    NMP_DESIGN_K0, NMP_DESIGN_RUN_START,\n    nmp_design_sections, NMP_DESIGN_N_SECTIONS,\n};\n\n",
    );
    h.push_str("/* NmpStatus NMP_DESIGN_INIT(NmpController *ctrl): the controller of this design */\n#define NMP_DESIGN_INIT(ctrl) nmp_controller_init((ctrl), &nmp_design_config)\n\n");
    h.push_str("/* NmpStatus NMP_DESIGN_PLANT_INIT(NmpStateSpace *plant): the sampled plant, zero state */\n#define NMP_DESIGN_PLANT_INIT(plant) \\\n    nmp_state_space_init((plant), NMP_DESIGN_PLANT_ORDER, nmp_design_plant_a, nmp_design_plant_b, \\\n                         nmp_design_plant_c, NMP_DESIGN_PLANT_D)\n\n");
    h.push_str("#endif /* NMP_DESIGN_H */\n");
    h
}

//! The dissertation's printed figures that the studies are checked against, one typed constant
//! per table. Figures a model is built or designed to stay beside it: Fig. 7.4's valve delay
//! ([`crate::pneumatic::FIG_7_4_DELAY`], the default pressure plant's) and Tables 7.1-7.2
//! ([`crate::pneumatic::TABLE_7_1`], [`crate::pneumatic::TABLE_7_2`], the targets the loops of
//! the pneumatic stage are designed to); the figures here are only compared with.

use crate::ff::Method;
use serde::Serialize;

/// Table 2.2's simulation row \[m\]: the largest tracking error of each method on the
/// dissertation's 8th-order stage model at `T_u = 400 µs` (ours runs (2.56), `stage-case8`).
pub const TABLE_2_2_SIM: [(Method, f64); 6] = [
    (Method::FbOnly, 1590e-6),
    (Method::Npzi, 1020e-6),
    (Method::Zmetc, 1360e-6),
    (Method::Zpetc, 658e-6),
    (Method::Cpmi, 20.0e-6),
    (Method::Pptc, 0.00491e-6),
];

/// Table 2.2's experiment row \[m\]: the largest tracking error measured on the dissertation's
/// fine stage (not reproducible by simulation; the report shows it beside the simulation row).
pub const TABLE_2_2_EXPERIMENT: [(Method, f64); 6] = [
    (Method::FbOnly, 1580e-6),
    (Method::Npzi, 1020e-6),
    (Method::Zmetc, 1300e-6),
    (Method::Zpetc, 631e-6),
    (Method::Cpmi, 72.3e-6),
    (Method::Pptc, 41.1e-6),
];

/// Table 1.1: the zeros of the Euler-Frobenius polynomials of relative orders 2, 3 and 4, the
/// limits of the discretization zeros for `T → 0` (sorted ascending).
pub fn table_1_1() -> [(usize, Vec<f64>); 3] {
    let z3 = -2.0 - 3f64.sqrt();
    let z4 = -5.0 - 2.0 * 6f64.sqrt();
    [
        (2, vec![-1.0]),
        (3, vec![z3, 1.0 / z3]),
        (4, vec![z4, -1.0, 1.0 / z4]),
    ]
}

/// One row of Table 3.1: a finite-preactuation method at 2.4 τ, its largest error \[m\] in the
/// dissertation's simulation (its identified 8th-order model) and in its experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table31Row {
    /// The method.
    pub method: Method,
    /// Simulation \[m\].
    pub simulation: f64,
    /// Experiment \[m\].
    pub experiment: f64,
}

/// Table 3.1's preactuation, in units of τ.
pub const TABLE_3_1_PREACTUATION_TAUS: f64 = 2.4;

/// Table 3.1: finite preactuation at 2.4 τ.
pub const TABLE_3_1: [Table31Row; 3] = [
    Table31Row {
        method: Method::PptcTruncated,
        simulation: 68.9e-6,
        experiment: 65.9e-6,
    },
    Table31Row {
        method: Method::Tsa,
        simulation: 173e-6,
        experiment: 129e-6,
    },
    Table31Row {
        method: Method::Fpptc,
        simulation: 45.4e-6,
        experiment: 43.6e-6,
    },
];

/// Table 6.1 on the 4th-order example (6.34)-(6.35): the largest error \[m\] every `T_u`, every
/// `4 T_u` and between the samples, of the second-order approximation, the CCF and the modal
/// multirate feedforward (the move's scale is not stated: compare ratios between rows).
pub const TABLE_6_1: [(Method, [f64; 3]); 3] = [
    (Method::Mrff2ndApprox, [208e-6, 208e-6, 208e-6]),
    (Method::MrffCcf, [0.937e-9, 1.88e-13, 331e-9]),
    (Method::MrffModal, [0.299e-9, 7.03e-11, 214e-9]),
];

/// Table 6.2 on the same example: the condition numbers of the CCF and of the modal lifted
/// input matrix.
pub const TABLE_6_2: (f64, f64) = (1.36e11, 5.00e3);

/// One row of Tables 9.1-9.3: the method, the preactuation it was given (in τ; `None` for its
/// own), its printed largest error \[m\] (from the dissertation's identified 6th-order model,
/// which it does not print), and the tables' qualitative columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table9Row {
    /// `"9.1"`, `"9.2"` or `"9.3"`.
    pub table: &'static str,
    /// The method.
    pub method: Method,
    /// The preactuation in units of τ (`None`: the method's own).
    pub preactuation_taus: Option<f64>,
    /// The printed largest error \[m\].
    pub max_error: f64,
    /// The preview column.
    pub preview: &'static str,
    /// The preactuation column.
    pub preactuation: &'static str,
    /// The perfect-tracking column.
    pub perfect_tracking: &'static str,
}

/// Tables 9.1 (infinite preactuation), 9.2 (finite) and 9.3 (none).
pub const TABLES_9: [Table9Row; 11] = [
    Table9Row {
        table: "9.1",
        method: Method::Cpmi,
        preactuation_taus: None,
        max_error: 20.0e-6,
        preview: "infinite",
        preactuation: "infinite",
        perfect_tracking: "none",
    },
    Table9Row {
        table: "9.1",
        method: Method::Pptc,
        preactuation_taus: None,
        max_error: 0.00491e-6,
        preview: "infinite",
        preactuation: "infinite",
        perfect_tracking: "every n T_u, all time",
    },
    Table9Row {
        table: "9.2",
        method: Method::CpmiTruncated,
        preactuation_taus: Some(6.0),
        max_error: 21.6e-6,
        preview: "infinite",
        preactuation: "finite",
        perfect_tracking: "none",
    },
    Table9Row {
        table: "9.2",
        method: Method::PptcTruncated,
        preactuation_taus: Some(6.0),
        max_error: 2.22e-6,
        preview: "infinite",
        preactuation: "finite",
        perfect_tracking: "none",
    },
    Table9Row {
        table: "9.2",
        method: Method::Tsa,
        preactuation_taus: Some(6.0),
        max_error: 5.49e-6,
        preview: "finite",
        preactuation: "finite",
        perfect_tracking: "every T_u for t ≥ t_traj",
    },
    Table9Row {
        table: "9.2",
        method: Method::Fpptc,
        preactuation_taus: Some(6.0),
        max_error: 0.359e-6,
        preview: "infinite",
        preactuation: "finite",
        perfect_tracking: "every n T_u for t ≥ 0",
    },
    Table9Row {
        table: "9.2",
        method: Method::Mintime,
        preactuation_taus: None,
        max_error: 48.9e-6,
        preview: "infinite",
        preactuation: "finite (minimal)",
        perfect_tracking: "every n T_u for t ≥ 0",
    },
    Table9Row {
        table: "9.3",
        method: Method::Npzi,
        preactuation_taus: None,
        max_error: 1024e-6,
        preview: "0",
        preactuation: "0",
        perfect_tracking: "every T_u for t ≥ t_traj",
    },
    Table9Row {
        table: "9.3",
        method: Method::Zmetc,
        preactuation_taus: None,
        max_error: 1360e-6,
        preview: "0",
        preactuation: "0",
        perfect_tracking: "none",
    },
    Table9Row {
        table: "9.3",
        method: Method::Zpetc,
        preactuation_taus: None,
        max_error: 658e-6,
        preview: "a few samples",
        preactuation: "a few samples",
        perfect_tracking: "every T_u for t ≥ t_traj",
    },
    Table9Row {
        table: "9.3",
        method: Method::Optmrff,
        preactuation_taus: None,
        max_error: 212e-6,
        preview: "infinite",
        preactuation: "0",
        perfect_tracking: "every n T_u for t ≥ t_traj",
    },
];

/// A scan's figures as printed in Table 7.3 \[m\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrintedScan {
    /// Configuration.
    pub name: &'static str,
    /// Maximum tracking error \[m\].
    pub max_error: f64,
    /// Standard deviation of the tracking error \[m\].
    pub std_error: f64,
}

/// Table 7.3: the scan, Conv, Prop and Prop2.
pub const TABLE_7_3: [PrintedScan; 3] = [
    PrintedScan {
        name: "conv",
        max_error: 508e-6,
        std_error: 114e-6,
    },
    PrintedScan {
        name: "prop",
        max_error: 418e-6,
        std_error: 94.0e-6,
    },
    PrintedScan {
        name: "prop2",
        max_error: 135e-6,
        std_error: 19.5e-6,
    },
];

/// The hardware's peak removal of Fig. 8.14(d): modes 1-3 \[dB\].
pub const FIG_8_14_D_DB: [f64; 3] = [19.0, 23.0, 16.0];

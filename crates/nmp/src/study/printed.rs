//! The dissertation's printed figures that the studies are checked against (Chapter 7's are in
//! [`crate::delay::pneumatic`], beside the model they belong to).

use crate::ff::Method;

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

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

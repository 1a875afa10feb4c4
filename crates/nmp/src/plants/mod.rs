//! The dissertation's plant library and plant files.
//!
//! A plant is named by a *spec*: `name[:key=value,…]` or the path of a TOML file.
//!
//! | spec | model |
//! |---|---|
//! | `stage-case1` … `stage-case8` | the eight zero placements (2.41), (2.44), (2.46), (2.48), (2.50), (2.52), (2.54), (2.56) over `A(s) = (s+1e4)(s²+83s+2100)(s²+25s+11000)`, input force \[N\], output position \[m\] |
//! | `stage-physical:lfx=<m>,lm=<m>` | the fine-stage model (A.15)/(A.19) with Table A.1 in series with the current loop `1e4/(s+1e4)`; see [`stage_physical`] |
//! | `gantry:lm=<m>` | the gantry model (1.5) with measurement height `L_m` (default 0.3 m: unstable zero near +141 rad/s) |
//! | `ch6` | the fourth-order plant (6.30) |
//! | `path/to/plant.toml` | a plant file, see [`from_toml_str`] |

mod file;
mod library;
pub mod perturb;
mod plant;

pub use file::{PlantFile, from_toml_str};
pub use library::{
    STAGE_CASE_GEOMETRY, StageParameters, catalog, ch6, from_spec, gantry, stage_case,
    stage_case_numerator, stage_denominator, stage_physical,
};
pub use plant::{COMMON_ROOT_TOLERANCE, Plant, PlantError, Uncertainty, Units, complex_pairs};

#[cfg(test)]
mod tests;

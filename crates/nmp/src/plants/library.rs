//! The dissertation's plants and the spec that names one (the module docs of
//! [`crate::plants`]).

use super::file;
use super::plant::{Plant, PlantError, Units};
use crate::lti::Tf;
use crate::poly::Poly;
use serde::Serialize;

/// Names of the built-in plants with a line each.
pub fn catalog() -> Vec<(&'static str, &'static str)> {
    vec![
        ("stage-case1", "(2.41) no zeros: 2.2e7 / A(s)"),
        (
            "stage-case2",
            "(2.44) one stable zero: 1.9e5 (s+140) / A(s)",
        ),
        (
            "stage-case3",
            "(2.46) two complex stable zeros: 1900 (s²+16s+12000) / A(s)",
        ),
        (
            "stage-case4",
            "(2.48) two real stable zeros: 8.6 (s+5100)(s+520) / A(s)",
        ),
        (
            "stage-case5",
            "(2.50) one stable, one unstable zero: -620 (s-200)(s+180) / A(s)",
        ),
        (
            "stage-case6",
            "(2.52) one unstable zero: -1.3e5 (s-140) / A(s)",
        ),
        (
            "stage-case7",
            "(2.54) two complex unstable zeros: 1800 (s²-28s+11000) / A(s)",
        ),
        (
            "stage-case8",
            "(2.56) two real unstable zeros: 470 (s-250)(s-140) / A(s)",
        ),
        (
            "stage-physical",
            "(A.15) with Table A.1 and the current loop 1e4/(s+1e4); keys lfx, lm, …",
        ),
        (
            "gantry",
            "(1.5) gantry stage; key lm (measurement height, default 0.3 m)",
        ),
        (
            "ch6",
            "(6.30) fourth-order plant with an integrator and a resonance",
        ),
        (
            "test10",
            "10th-order stage of Chapter 6's comparisons (examples/test10.toml)",
        ),
        (
            "test12",
            "12th-order stage of Chapter 6's comparisons (examples/test12.toml)",
        ),
        (
            "test16",
            "16th-order stage of Chapter 6's comparisons (examples/test16.toml)",
        ),
        (
            "test20",
            "20th-order stage of Chapter 6's comparisons (examples/test20.toml)",
        ),
        (
            "test24",
            "24th-order stage of Chapter 6's comparisons (examples/test24.toml)",
        ),
        (
            "order12",
            "12th-order stage whose 12-sample lift is singular at 400 µs (examples/order12.toml)",
        ),
    ]
}

/// The plant files built into the library (the same text as the files in `examples/`, which
/// are kept for users to read and copy): found by name without the source tree.
const EMBEDDED: [(&str, &str); 6] = [
    ("test10", include_str!("../../../../examples/test10.toml")),
    ("test12", include_str!("../../../../examples/test12.toml")),
    ("test16", include_str!("../../../../examples/test16.toml")),
    ("test20", include_str!("../../../../examples/test20.toml")),
    ("test24", include_str!("../../../../examples/test24.toml")),
    ("order12", include_str!("../../../../examples/order12.toml")),
];

fn known_names() -> String {
    catalog()
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

fn desc(d: &[f64]) -> Poly {
    Poly::from_descending(d)
}

/// The common denominator `A(s) = (s+1e4)(s²+83s+2100)(s²+25s+11000)` of (2.39).
pub fn stage_denominator() -> Poly {
    &(&desc(&[1.0, 1e4]) * &desc(&[1.0, 83.0, 2100.0])) * &desc(&[1.0, 25.0, 11000.0])
}

/// The numerator of `stage-case<k>` as printed in (2.41)-(2.56).
pub fn stage_case_numerator(case: usize) -> Option<Poly> {
    Some(match case {
        1 => Poly::constant(2.2e7),
        2 => desc(&[1.0, 140.0]).scale(1.9e5),
        3 => desc(&[1.0, 16.0, 12000.0]).scale(1900.0),
        4 => (&desc(&[1.0, 5100.0]) * &desc(&[1.0, 520.0])).scale(8.6),
        5 => (&desc(&[1.0, -200.0]) * &desc(&[1.0, 180.0])).scale(-620.0),
        6 => desc(&[1.0, -140.0]).scale(-1.3e5),
        7 => desc(&[1.0, -28.0, 11000.0]).scale(1800.0),
        8 => (&desc(&[1.0, -250.0]) * &desc(&[1.0, -140.0])).scale(470.0),
        _ => return None,
    })
}

/// The `(L_fx, L_m)` pairs \[m\] of the eight cases of Section 2.5.
pub const STAGE_CASE_GEOMETRY: [(f64, f64); 8] = [
    (0.010, -0.36),
    (-0.025, -0.78),
    (0.0020, -0.051),
    (-0.46, -0.0050),
    (-0.50, 0.0050),
    (0.13, -0.15),
    (0.20, -0.051),
    (0.30, -0.090),
];

fn stage_units() -> Units {
    Units {
        input: "N".into(),
        output: "m".into(),
    }
}

/// `stage-case<k>`, `k = 1..=8`.
pub fn stage_case(case: usize) -> Result<Plant, PlantError> {
    let num = stage_case_numerator(case).ok_or_else(|| PlantError::UnknownPlant {
        name: format!("stage-case{case}"),
        known: known_names(),
    })?;
    let (lfx, lm) = STAGE_CASE_GEOMETRY[case - 1];
    let eq = [
        "2.41", "2.44", "2.46", "2.48", "2.50", "2.52", "2.54", "2.56",
    ][case - 1];
    Plant::new(
        format!("stage-case{case}"),
        format!("fine stage x_m/f_x, case {case} ({eq}), L_fx = {lfx} m, L_m = {lm} m"),
        stage_units(),
        Tf::new(num, stage_denominator())?,
    )
}

/// Parameters of the fine-stage model, Table A.1 (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageParameters {
    /// Mass of the planar air bearing and the air gyro `M_x1` \[kg\].
    pub mx1: f64,
    /// Viscosity in the `x_g1` motion `C_x1` [N/(m/s)].
    pub cx1: f64,
    /// Spring in the `x_g1` motion `K_x1` [N/m].
    pub kx1: f64,
    /// Mass of the fine stage `M_x2` \[kg\].
    pub mx2: f64,
    /// Moment of inertia `J_θy` [kg m²].
    pub jy: f64,
    /// Rotational viscosity `C_θy` [N m/(rad/s)].
    pub cy: f64,
    /// Rotational spring `K_θy` [N m/rad].
    pub ky: f64,
    /// CoR to CoG of the fine stage `L_g2` \[m\].
    pub lg2: f64,
    /// CoR to actuation point `L_fx` \[m\].
    pub lfx: f64,
    /// CoR to measurement point `L_m` \[m\].
    pub lm: f64,
    /// Gravity `g` [m/s²].
    pub g: f64,
    /// Pole of the current loop [rad/s] (`1e4` in (2.39)).
    pub current_pole: f64,
}

impl Default for StageParameters {
    /// Table A.1 with the geometry of case 8 (`L_fx = 0.30`, `L_m = -0.090`).
    fn default() -> Self {
        StageParameters {
            mx1: 0.077,
            cx1: 430.0,
            kx1: 11000.0,
            mx2: 5.3,
            jy: 0.10,
            cy: 1.6,
            ky: 1200.0,
            lg2: -0.051,
            lfx: 0.30,
            lm: -0.090,
            g: 9.80665,
            current_pole: 1e4,
        }
    }
}

/// The fine-stage model `x_m/f_x` (A.15) over `D(s)` (A.19), in series with the current loop
/// `ω_c/(s+ω_c)`.
///
/// How it relates to (2.39)-(2.40): with Table A.1, (A.19) normalized is
/// `s⁴ + 106.8 s³ + 15603 s² + 9.925e5 s + 2.455e7` (poles `-12.30 ± 106.22j`,
/// `-41.09 ± 21.42j`), while (2.39) uses the rounded factors `(s²+83s+2100)(s²+25s+11000)`
/// (`-12.5 ± 104.1j`, `-41.5 ± 19.4j`): coefficients within 3 % except the constant term (6 %),
/// poles within 2.1 % and 4.3 %. The numerator of (A.15) times `1e4/D(0)` gives
/// `b2 = 98374 (L_fx-L_g2)(L_m-L_g2) + 1429 L_fx L_m + 1856`, `b1 = 7.98e6 L_fx L_m + 29698`,
/// `b0 = 2.04e8 L_fx L_m + 2.232e7`, which matches (2.40) in `b2` and `b1` but not in `b0`: the
/// printed `-9.6e5` term is not what (A.15) yields (its gravity term `-L_g2 M_x2 g` contributes
/// `+4.9e4`). The case models (2.41)-(2.56) follow (A.15), not (2.40): for case 8 (A.15) gives
/// `470.9 (s-254.1)(s-140.5)` against the printed `470 (s-250)(s-140)`, whereas (2.40) would
/// give zeros at 221.8 and 135.4. Cases with a small `s²` coefficient were printed with it
/// dropped (case 6: (A.15) has zeros at 158.7 and 1764.6, (2.52) keeps one at 140).
pub fn stage_physical(p: &StageParameters) -> Result<Plant, PlantError> {
    let StageParameters {
        mx1,
        cx1,
        kx1,
        mx2,
        jy,
        cy,
        ky,
        lg2,
        lfx,
        lm,
        g,
        current_pole,
    } = *p;
    let num = desc(&[
        jy + lfx * lm * mx1 - (lfx - lg2) * (lg2 - lm) * mx2,
        cy + lfx * lm * cx1,
        ky + lfx * lm * kx1 - lg2 * mx2 * g,
    ]);
    let m = mx1 + mx2;
    let jl = jy + mx2 * lg2 * lg2;
    let kg = ky - lg2 * mx2 * g;
    let den = desc(&[
        m * jy + mx1 * mx2 * lg2 * lg2,
        m * cy + jl * cx1,
        jl * kx1 + m * kg + cy * cx1,
        cy * kx1 + cx1 * kg,
        kx1 * kg,
    ]);
    if !(current_pole.is_finite() && current_pole > 0.0) {
        return Err(PlantError::BadParameter {
            plant: "stage-physical".into(),
            key: "current_pole".into(),
            message: format!("must be a positive frequency in rad/s, got {current_pole}"),
        });
    }
    let num = num.scale(current_pole);
    let den = &den * &desc(&[1.0, current_pole]);
    Plant::new(
        format!("stage-physical:lfx={lfx},lm={lm}"),
        format!(
            "fine stage (A.15)/(A.19), Table A.1, L_fx = {lfx} m, L_m = {lm} m, current loop {current_pole} rad/s"
        ),
        stage_units(),
        Tf::new(num, den)?,
    )
}

/// The gantry model (1.5) with measurement height `L_m` \[m\].
pub fn gantry(lm: f64) -> Result<Plant, PlantError> {
    let num = desc(&[0.1228 - lm, 0.4102, 3476.0]).scale(3.048e10);
    let den = &(&(&desc(&[1.0, 0.0]) * &desc(&[1.0, 10000.0])) * &desc(&[1.0, 1.846]))
        * &desc(&[1.0, 5.623, 4.078e4]);
    Plant::new(
        format!("gantry:lm={lm}"),
        format!("gantry stage x/f (1.5), L_m = {lm} m"),
        stage_units(),
        Tf::new(num, den)?,
    )
}

/// The fourth-order plant (6.30), in its factored form
/// `3.5321 (s²+8.142s+2.518e4) / (s (s+2.101)(s²+10.89s+3.665e4))`.
pub fn ch6() -> Result<Plant, PlantError> {
    let num = desc(&[1.0, 8.142, 2.518e4]).scale(3.5321);
    let den = &(&desc(&[1.0, 0.0]) * &desc(&[1.0, 2.101])) * &desc(&[1.0, 10.89, 3.665e4]);
    Plant::new(
        "ch6",
        "fourth-order plant (6.30) with an integrator and a resonance at 30.5 Hz",
        Units::default(),
        Tf::new(num, den)?,
    )
}

/// Parses `key=value,key=value`.
fn parse_params(plant: &str, s: &str) -> Result<Vec<(String, f64)>, PlantError> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| PlantError::BadParameter {
                plant: plant.into(),
                key: part.into(),
                message: "expected key=value".into(),
            })?;
        let key = k.trim().to_ascii_lowercase();
        let value: f64 = v.trim().parse().map_err(|_| PlantError::BadParameter {
            plant: plant.into(),
            key: key.clone(),
            message: format!("'{}' is not a number", v.trim()),
        })?;
        if !value.is_finite() {
            return Err(PlantError::BadParameter {
                plant: plant.into(),
                key,
                message: format!("must be finite, got {value}"),
            });
        }
        if out.iter().any(|(k2, _): &(String, f64)| *k2 == key) {
            return Err(PlantError::BadParameter {
                plant: plant.into(),
                key,
                message: "given twice".into(),
            });
        }
        out.push((key, value));
    }
    Ok(out)
}

fn no_params(plant: &str, params: &[(String, f64)]) -> Result<(), PlantError> {
    match params.first() {
        None => Ok(()),
        Some((k, _)) => Err(PlantError::UnknownParameter {
            plant: plant.into(),
            key: k.clone(),
            allowed: "(none)".into(),
        }),
    }
}

/// Resolves a plant spec: a built-in name with optional `:key=value,…` parameters, or the path
/// of a TOML plant file (a spec ending in `.toml`, or naming an existing file).
pub fn from_spec(spec: &str) -> Result<Plant, PlantError> {
    let spec = spec.trim();
    if spec.is_empty() {
        return Err(PlantError::UnknownPlant {
            name: String::new(),
            known: known_names(),
        });
    }
    let path = std::path::Path::new(spec);
    if path.is_dir() {
        return Err(PlantError::Directory(spec.to_string()));
    }
    if spec.to_ascii_lowercase().ends_with(".toml") || path.is_file() {
        return file::from_path(path);
    }
    let (name, rest) = spec.split_once(':').unwrap_or((spec, ""));
    let name = name.trim().to_ascii_lowercase();
    let params = parse_params(&name, rest)?;
    if let Some(case) = name
        .strip_prefix("stage-case")
        .and_then(|k| k.parse::<usize>().ok())
        .filter(|c| (1..=8).contains(c))
    {
        no_params(&name, &params)?;
        return stage_case(case);
    }
    match name.as_str() {
        "stage-physical" => {
            let mut p = StageParameters::default();
            for (k, v) in &params {
                let slot = match k.as_str() {
                    "lfx" => &mut p.lfx,
                    "lm" => &mut p.lm,
                    "lg2" => &mut p.lg2,
                    "mx1" => &mut p.mx1,
                    "cx1" => &mut p.cx1,
                    "kx1" => &mut p.kx1,
                    "mx2" => &mut p.mx2,
                    "jy" => &mut p.jy,
                    "cy" => &mut p.cy,
                    "ky" => &mut p.ky,
                    "g" => &mut p.g,
                    "current_pole" => &mut p.current_pole,
                    _ => {
                        return Err(PlantError::UnknownParameter {
                            plant: name,
                            key: k.clone(),
                            allowed:
                                "lfx, lm, lg2, mx1, cx1, kx1, mx2, jy, cy, ky, g, current_pole"
                                    .into(),
                        });
                    }
                };
                *slot = *v;
            }
            stage_physical(&p)
        }
        "gantry" => {
            let mut lm = 0.3;
            for (k, v) in &params {
                match k.as_str() {
                    "lm" => lm = *v,
                    _ => {
                        return Err(PlantError::UnknownParameter {
                            plant: name,
                            key: k.clone(),
                            allowed: "lm".into(),
                        });
                    }
                }
            }
            gantry(lm)
        }
        "ch6" => {
            no_params(&name, &params)?;
            ch6()
        }
        _ if EMBEDDED.iter().any(|(n, _)| *n == name) => {
            no_params(&name, &params)?;
            let (_, text) = EMBEDDED.iter().find(|(n, _)| *n == name).expect("listed");
            file::from_toml_str(text, &name)
        }
        _ => Err(PlantError::UnknownPlant {
            name,
            known: known_names(),
        }),
    }
}

//! `nmp plant`: continuous and discrete zeros, poles and gain.

use super::{check_ts, load_plant};
use crate::error::CliResult;
use crate::output::{fmt_complex, print_json};
use clap::Args;
use nmp::Domain;
use nmp::lti::{
    DiscreteZero, ZeroKind, c2d_zoh, c2d_zoh_zpk, c2d_zoh_zpk_delayed, classify_discrete_zeros,
};
use nmp::plants::complex_pairs;
use num_complex::Complex64;
use serde_json::json;

/// Arguments of `nmp plant`.
#[derive(Args, Debug)]
pub struct PlantArgs {
    /// Plant spec (name[:key=value,…] or a .toml file).
    #[arg(long)]
    pub plant: String,
    /// Sampling period \[s\] for the ZOH discretization.
    #[arg(long, allow_hyphen_values = true)]
    pub ts: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `nmp plant`.
pub fn run(a: &PlantArgs) -> CliResult {
    let ts = check_ts(a.ts)?;
    let plant = load_plant(&a.plant)?;
    let zpk = plant.zpk();
    let tf = plant.tf();
    let cont_unstable: Vec<Complex64> = zpk.unstable_zeros();
    let integrators = tf.den().roots_at_origin();
    let mut out = json!({
        "plant": plant.name(),
        "description": plant.description(),
        "units": plant.units(),
        "continuous": {
            "zeros": complex_pairs(zpk.zeros()),
            "poles": complex_pairs(zpk.poles()),
            "gain": zpk.gain(),
            "order": plant.order(),
            "relative_degree": tf.relative_degree(),
            "dc_gain": tf.dc_gain(),
            "integrators": integrators,
            "unstable_zeros": complex_pairs(&cont_unstable),
            "num": tf.num().coeffs_descending(),
            "den": tf.den().coeffs_descending(),
            "delay": plant.delay(),
        }
    });
    let mut discrete_view = None;
    if let Some(ts) = ts {
        // the ZPK form first: it checks the period against the zeros too
        let dz = c2d_zoh_zpk(zpk, ts)?;
        let d = c2d_zoh(tf, ts)?;
        let zeros = dz.zeros().to_vec();
        let poles = dz.poles().to_vec();
        let kinds = classify_discrete_zeros(zpk.zeros(), &zeros, ts);
        let unstable: Vec<[f64; 2]> = kinds.iter().filter(|z| z.unstable).map(|z| z.z).collect();
        out["discrete"] = json!({
            "ts": ts,
            "zeros": complex_pairs(&zeros),
            "poles": complex_pairs(&poles),
            "gain": dz.gain(),
            "zero_kinds": kinds,
            "unstable_zeros": unstable,
            "intrinsic_zeros": kinds.iter().filter(|z| matches!(z.kind, ZeroKind::Intrinsic { .. })).map(|z| z.z).collect::<Vec<_>>(),
            "discretization_zeros": kinds.iter().filter(|z| z.kind == ZeroKind::Discretization).map(|z| z.z).collect::<Vec<_>>(),
            "num": d.num().coeffs_descending(),
            "den": d.den().coeffs_descending(),
        });
        let mut delayed_view = None;
        if plant.delay() > 0.0 {
            let dd = c2d_zoh_zpk_delayed(zpk, ts, plant.delay())?;
            let (whole, frac) = nmp::lti::sim::split_delay(plant.delay(), ts);
            out["discrete_with_delay"] = json!({
                "delay": plant.delay(),
                "whole_samples": whole,
                "fraction_s": frac,
                "zeros": complex_pairs(dd.zeros()),
                "poles": complex_pairs(dd.poles()),
                "gain": dd.gain(),
                "unstable_zeros": complex_pairs(&dd.zeros().iter().copied().filter(|z| z.norm() >= 1.0).collect::<Vec<_>>()),
            });
            delayed_view = Some((whole, frac, dd.zeros().to_vec()));
        }
        discrete_view = Some((ts, dz.gain(), kinds, poles, dz.domain(), delayed_view));
    }
    if a.json {
        return print_json(&out);
    }
    let u = plant.units();
    println!("plant {}: {}", plant.name(), plant.description());
    println!(
        "  order {}, relative degree {}, {}",
        plant.order(),
        tf.relative_degree(),
        match tf.dc_gain() {
            Some(g) => format!("DC gain {g:.6e} {}/{}", u.output, u.input),
            None => format!("{integrators} integrator(s): infinite DC gain"),
        }
    );
    println!("  continuous gain (ZPK) {:.6e}", zpk.gain());
    print_roots("zeros", zpk.zeros(), |z| {
        if nmp::Continuous.is_stable(z) {
            "stable"
        } else {
            "UNSTABLE"
        }
    });
    print_roots("poles", zpk.poles(), |p| {
        if nmp::Continuous.is_stable(p) {
            "stable"
        } else {
            "unstable or marginal"
        }
    });
    if plant.delay() > 0.0 {
        println!("  input delay {:e} s", plant.delay());
    }
    if let Some((ts, gain, kinds, poles, dom, delayed)) = discrete_view {
        println!(
            "ZOH discretization, Ts = {ts:e} s{}:",
            if delayed.is_some() {
                " (without the delay)"
            } else {
                ""
            }
        );
        println!("  discrete gain (ZPK) {gain:.6e}");
        println!("  zeros:");
        for DiscreteZero { z, kind, unstable } in &kinds {
            let origin = match kind {
                ZeroKind::Intrinsic { continuous } => {
                    format!(
                        "intrinsic (from s = {})",
                        fmt_complex(continuous[0], continuous[1])
                    )
                }
                ZeroKind::Discretization => "discretization".to_string(),
            };
            println!(
                "    {:<32} |z| = {:<10.6} {:<9} {origin}",
                fmt_complex(z[0], z[1]),
                Complex64::new(z[0], z[1]).norm(),
                if *unstable { "UNSTABLE" } else { "stable" }
            );
        }
        print_roots("poles", &poles, |p| {
            if dom.is_stable(p) {
                "stable"
            } else {
                "unstable or marginal"
            }
        });
        if let Some((whole, frac, zeros)) = delayed {
            println!(
                "with the delay: {whole} whole sample(s) (poles at the origin) and {frac:e} s more",
            );
            print_roots("zeros", &zeros, |z| {
                if z.norm() < 1.0 { "stable" } else { "UNSTABLE" }
            });
        }
    }
    Ok(())
}

fn print_roots(label: &str, roots: &[Complex64], tag: impl Fn(Complex64) -> &'static str) {
    if roots.is_empty() {
        println!("  {label}: none");
        return;
    }
    println!("  {label}:");
    for r in roots {
        println!("    {:<32} {}", fmt_complex(r.re, r.im), tag(*r));
    }
}

/// Runs `nmp plants`.
pub fn list() -> CliResult {
    for (name, desc) in nmp::plants::catalog() {
        println!("{name:<16} {desc}");
    }
    println!(
        "\nOr the path of a TOML plant file: num/den (descending powers of s) or zeros/poles/gain."
    );
    Ok(())
}

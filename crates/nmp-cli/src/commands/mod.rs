//! One module per subcommand.

pub mod advise;
pub mod args;
pub mod bode;
pub mod export;
pub mod ident;
pub mod learn;
pub mod mrff;
pub mod plant;
pub mod pneumatic;
pub mod reproduce;
pub mod robust;
pub mod sim;
pub mod sweep;
pub mod tables;
pub mod wave;

use crate::error::{CliError, CliResult};

/// Resolves a plant spec.
pub fn load_plant(spec: &str) -> CliResult<nmp::Plant> {
    Ok(nmp::plants::from_spec(spec)?)
}

/// Checks an optional sampling period.
pub fn check_ts(ts: Option<f64>) -> CliResult<Option<f64>> {
    match ts {
        Some(t) if !(t.is_finite() && t > 0.0) => Err(CliError::input(format!(
            "--ts must be a positive number of seconds, got {t}"
        ))),
        other => Ok(other),
    }
}

/// The value parser of the count flags (`--samples`, `--seed`, `--mode`, `--points` …): a whole
/// number `>= 0`. They take values with a leading hyphen (`allow_hyphen_values`) so that
/// `--samples -1` is refused as a negative count, not as an unknown argument `-1`.
pub fn whole<T: std::str::FromStr>(s: &str) -> Result<T, String> {
    let t = s.trim();
    if t.starts_with('-') && t[1..].parse::<f64>().is_ok() {
        return Err("a negative count: this takes a whole number >= 0".into());
    }
    t.parse::<T>().map_err(|_| {
        if t.parse::<f64>().is_ok() {
            "not a whole number: this takes a whole number >= 0 (digits only)".into()
        } else {
            "not a number: this takes a whole number >= 0".into()
        }
    })
}

/// The arguments `A` of a command parsed from `argv` (the command's name first), as clap
/// parses them (`try_parse_from`); for the tests that a command's defaults are its request's.
#[cfg(test)]
pub fn parse_args<A: clap::Args>(argv: &[&str]) -> A {
    let cmd = A::augment_args(clap::Command::new("nmp"));
    let m = cmd.try_get_matches_from(argv).unwrap();
    A::from_arg_matches(&m).unwrap()
}

/// Asserts that the request a command maps its flags to equals the request's `Default`, key
/// by key through serde; with `default_plant`, the command's `--plant` default must be that
/// spec, which the request leaves to the study (`plant: None`).
#[cfg(test)]
pub fn assert_default_request(
    cli: impl serde::Serialize,
    default: impl serde::Serialize,
    default_plant: Option<&str>,
) {
    let mut cli = serde_json::to_value(cli).unwrap();
    let default = serde_json::to_value(default).unwrap();
    if let Some(plant) = default_plant {
        assert_eq!(cli["plant"], plant, "the default plant");
        cli["plant"] = serde_json::Value::Null;
    }
    let (c, d) = (cli.as_object().unwrap(), default.as_object().unwrap());
    for (k, v) in d {
        assert_eq!(c.get(k), Some(v), "the default of {k}");
    }
    assert_eq!(c.len(), d.len(), "the same keys");
}

#[cfg(test)]
mod tests {
    #[test]
    fn whole_numbers_name_what_is_wrong() {
        assert_eq!(super::whole::<usize>("12"), Ok(12));
        assert_eq!(super::whole::<u64>(" 7 "), Ok(7));
        assert!(
            super::whole::<usize>("-1")
                .unwrap_err()
                .contains("negative")
        );
        assert!(
            super::whole::<usize>("-0")
                .unwrap_err()
                .contains("negative")
        );
        assert!(super::whole::<usize>("1.5").unwrap_err().contains("whole"));
        assert!(
            super::whole::<usize>("abc")
                .unwrap_err()
                .contains("not a number")
        );
    }
}

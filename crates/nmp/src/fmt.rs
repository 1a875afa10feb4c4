//! The one formatter of quantities for what people read (the CLI's lines, the report's tables,
//! the messages of errors): no float noise (`0.018000000000000002 s` prints `0.018 s`), no
//! negative zero, engineering prefixes within a range and scientific notation beyond it (never
//! a 130-digit integer, never `0.0000 fm`), and counts with their noun's number (`1 sample`).
//!
//! The JSON records keep every value in full (serde's shortest round-trip form): this module is
//! for text only.

/// The SI prefixes [`quantity`] uses, from femto to giga.
const PREFIXES: [(f64, &str); 9] = [
    (1e-15, "f"),
    (1e-12, "p"),
    (1e-9, "n"),
    (1e-6, "µ"),
    (1e-3, "m"),
    (1.0, ""),
    (1e3, "k"),
    (1e6, "M"),
    (1e9, "G"),
];

/// `v` with `unit` and an engineering prefix, four decimals (`20.1063 µm`, `97.1878 N`):
/// from 0.1 f (`0.1592 fm`) to 1000 G; beyond that range in scientific notation with five
/// significant digits (`6.3051e13 m`, `4.5970e-17 m`), never `0.0000 fm`. Zero (of either sign) is
/// `0 unit`; a value that is not finite prints as `NaN`/`inf`/`-inf`.
pub fn quantity(v: f64, unit: &str) -> String {
    let sep = if unit.is_empty() { "" } else { " " };
    if v == 0.0 {
        return format!("0{sep}{unit}");
    }
    if !v.is_finite() {
        return format!("{}{sep}{unit}", non_finite(v));
    }
    let a = v.abs();
    // the largest prefix under which the value, rounded to four decimals, is at least 1
    // (999.99999 µ is 1.0000 m); below femto and from 1000 G up: scientific
    if a < 999.99995e9
        && let Some(&(s, p)) = PREFIXES.iter().rev().find(|(s, _)| a / s >= 0.99995)
    {
        return format!("{:.4} {p}{unit}", v / s);
    }
    // a tenth of a femto still has four digits as femto (`0.1592 fm`)
    if (0.99995e-16..1e-15).contains(&a) {
        return format!("{:.4} f{unit}", v / 1e-15);
    }
    format!("{}{sep}{unit}", scientific(v, 5))
}

/// `v` in scientific notation with `digits` significant digits (`6.3051e13`).
pub fn scientific(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return non_finite(v).to_string();
    }
    if v == 0.0 {
        return "0".into();
    }
    format!("{v:.prec$e}", prec = digits.saturating_sub(1))
}

/// A time (or any plain number) to 13 significant digits without float noise: the shortest
/// decimal that rounds to the same 13 digits (`0.018000000000000002` is `0.018`, `-0.214` stays
/// `-0.214`), plain from 1e-4 below 1e7 and scientific beyond; never `-0`.
pub fn seconds(v: f64) -> String {
    significant(v, 13)
}

/// `v` to `digits` significant digits, trailing zeros dropped, plain from 1e-4 below 1e7
/// (and below `10^digits`) and scientific beyond (`1e-7`, `2.5e20`); zero of either sign is `0`.
pub fn significant(v: f64, digits: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return non_finite(v).to_string();
    }
    let digits = digits.clamp(1, 17);
    let sci = format!("{v:.prec$e}", prec = digits - 1);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let mantissa = trim_zeros(mantissa);
    if !(-4..PLAIN_UP_TO_EXPONENT.min(digits as i32)).contains(&exp) {
        return format!("{mantissa}e{exp}");
    }
    // plain: as many decimals as the significant digits need
    let decimals = (digits as i32 - 1 - exp).max(0) as usize;
    trim_zeros(&format!("{v:.decimals$}")).to_string()
}

/// Numbers from `10^PLAIN_UP_TO_EXPONENT` up print in scientific notation (`1e9`, not
/// `1000000000`).
const PLAIN_UP_TO_EXPONENT: i32 = 7;

/// A dimensionless figure (a relative error, a ratio) with four decimals where that shows it
/// (`0.1078`, `2.2592`), in scientific notation with five significant digits where four
/// decimals would not (below 1e-3, from 1e6 on: `1.0000e130`, never a 130-digit integer);
/// zero is `0.0000`.
pub fn ratio(v: f64) -> String {
    if !v.is_finite() {
        return non_finite(v).to_string();
    }
    let a = v.abs();
    if a == 0.0 || (1e-3..999_999.999_95).contains(&a) {
        format!("{v:.4}")
    } else {
        scientific(v, 5)
    }
}

/// `n` and its noun, singular for one (`1 sample`, `5 samples`).
pub fn count(n: usize, singular: &str, plural: &str) -> String {
    format!("{n} {}", if n == 1 { singular } else { plural })
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

fn non_finite(v: f64) -> &'static str {
    if v.is_nan() {
        "NaN"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_carry_a_prefix_within_the_range_and_an_exponent_beyond() {
        assert_eq!(quantity(20.1063e-6, "m"), "20.1063 µm");
        assert_eq!(quantity(97.18781, "N"), "97.1878 N");
        assert_eq!(quantity(1.592e-16, "m"), "0.1592 fm");
        assert_eq!(quantity(4.597e-17, "m"), "4.5970e-17 m");
        assert_eq!(quantity(1.592e-15, "m"), "1.5920 fm");
        assert_eq!(quantity(63_051_247_787_491.66, "m"), "6.3051e13 m");
        assert_eq!(quantity(1e130, "m"), "1.0000e130 m");
        assert_eq!(quantity(-0.0, "N"), "0 N");
        assert_eq!(quantity(0.0, "m"), "0 m");
        assert_eq!(quantity(f64::NAN, "m"), "NaN m");
        assert_eq!(quantity(-1.6248e-3, "m"), "-1.6248 mm");
        assert_eq!(quantity(5.4e9, "N"), "5.4000 GN");
        // a value that rounds up to the next prefix takes it
        assert_eq!(quantity(999.99999e-6, "m"), "1.0000 mm");
        assert_eq!(quantity(0.99999999e-15, "m"), "1.0000 fm");
    }

    #[test]
    fn times_have_no_float_noise_and_no_negative_zero() {
        assert_eq!(seconds(0.018000000000000002), "0.018");
        assert_eq!(seconds(-0.21400000000000002), "-0.214");
        assert_eq!(seconds(-0.0), "0");
        assert_eq!(seconds(0.2144), "0.2144");
        assert_eq!(seconds(4e-4), "0.0004");
        assert_eq!(seconds(8.1e-5), "8.1e-5");
        assert_eq!(seconds(1e50), "1e50");
        assert_eq!(seconds(12.5), "12.5");
        assert_eq!(seconds(1e9), "1e9");
        assert_eq!(seconds(1234567.0), "1234567");
        assert_eq!(seconds(f64::INFINITY), "inf");
        assert_eq!(significant(700.0 / 141.220266, 4), "4.957");
    }

    #[test]
    fn ratios_keep_four_decimals_where_they_show_the_figure() {
        assert_eq!(ratio(0.10781), "0.1078");
        assert_eq!(ratio(2.2592), "2.2592");
        assert_eq!(ratio(0.0), "0.0000");
        assert_eq!(ratio(1e130), "1.0000e130");
        assert_eq!(ratio(1.5e-7), "1.5000e-7");
        assert_eq!(ratio(f64::NAN), "NaN");
    }

    #[test]
    fn counts_agree_with_their_number() {
        assert_eq!(count(1, "sample", "samples"), "1 sample");
        assert_eq!(count(0, "sample", "samples"), "0 samples");
        assert_eq!(count(12, "trial", "trials"), "12 trials");
    }
}

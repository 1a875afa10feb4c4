//! A feedback controller the user brings (`--controller FILE`): a PID with optional low-pass and
//! notch sections, or a transfer function / ZPK model, continuous (discretized by Tustin at the
//! sampling period, prewarped where asked) or discrete (at the sampling period of the run).
//!
//! ```toml
//! [pid]            # C(s) = kp + ki/s + kd s/(tau_d s + 1); Tustin at Ts (prewarp_hz optional)
//! kp = 5000.0
//! ki = 10000.0
//! kd = 30.0
//! tau_d = 1e-3
//! [[lowpass]]      # optional, repeatable: ω²/(s² + 2ζω s + ω²)
//! hz = 300.0
//! zeta = 0.7
//! [[notch]]        # optional, repeatable: (s² + 2 w 10^(-depth/20) ω s + ω²)/(s² + 2 w ω s + ω²)
//! hz = 120.0
//! depth_db = 30.0
//! width = 0.3
//! ```
//!
//! or `[tf]` with `domain = "continuous" | "discrete"`, `num`, `den` (descending powers; a
//! discrete one states its `ts`, which must be the run's), or `[zpk]` with `zeros`, `poles`
//! (`[re, im]` pairs) and `gain` alike.
//!
//! The controller is analysed as the automatic design is: margins and crossovers of the
//! discrete loop `P_zoh(e^{jωT}) C(e^{jωT})`, and closed-loop stability from the eigenvalues of
//! the closed-loop state matrix. A controller that makes the loop unstable is refused, naming
//! the unstable closed-loop poles; one with a phase margin under 30° or a gain margin under
//! 6 dB runs, with a warning in [`PidDesign::notes`].

use super::{ControlError, PidDesign, closed_loop_poles, sampled};
use crate::lti::freq::margins;
use crate::lti::sos::to_sections;
use crate::lti::{Continuous, Discrete, Tf, Zpk, tustin_zpk};
use crate::plants::Plant;
use crate::poly::Poly;
use num_complex::Complex64;
use serde::Deserialize;

/// A controller file as TOML holds it, every table optional: what [`Controller`] is read
/// through, so that serde's messages (an unknown field, a missing `kp`) are those of the
/// tables themselves.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    pid: Option<PidSpec>,
    #[serde(default)]
    lowpass: Vec<LowpassSpec>,
    #[serde(default)]
    notch: Vec<NotchSpec>,
    tf: Option<TfSpec>,
    zpk: Option<ZpkSpec>,
}

/// A user's controller: exactly one of the forms of the module documentation. Deserialized
/// from a [`ControllerFile`] (`try_from`): a file with none or more than one of `[pid]`,
/// `[tf]` and `[zpk]` is refused ([`ONE_FORM`]), as is one with `[[lowpass]]` or `[[notch]]`
/// beside a `[tf]` or `[zpk]` ([`SECTIONS_GO_WITH_PID`]).
#[derive(Debug, Deserialize)]
#[serde(try_from = "ControllerFile")]
enum Controller {
    /// `[pid]` and its low-pass and notch sections, in the order of the file.
    Pid {
        pid: PidSpec,
        lowpass: Vec<LowpassSpec>,
        notch: Vec<NotchSpec>,
    },
    /// `[tf]`.
    Tf(TfSpec),
    /// `[zpk]`.
    Zpk(ZpkSpec),
}

/// The refusal of a file with none or more than one form.
const ONE_FORM: &str =
    "give exactly one of [pid] (with optional [[lowpass]] and [[notch]]), [tf] or [zpk]";

/// The refusal of low-pass or notch sections beside a `[tf]` or `[zpk]`.
const SECTIONS_GO_WITH_PID: &str = "[[lowpass]] and [[notch]] go with [pid]";

impl TryFrom<ControllerFile> for Controller {
    type Error = &'static str;

    fn try_from(f: ControllerFile) -> Result<Self, Self::Error> {
        let sections = !f.lowpass.is_empty() || !f.notch.is_empty();
        match (f.pid, f.tf, f.zpk) {
            (Some(pid), None, None) => Ok(Controller::Pid {
                pid,
                lowpass: f.lowpass,
                notch: f.notch,
            }),
            (None, Some(_), None) | (None, None, Some(_)) if sections => Err(SECTIONS_GO_WITH_PID),
            (None, Some(tf), None) => Ok(Controller::Tf(tf)),
            (None, None, Some(zpk)) => Ok(Controller::Zpk(zpk)),
            _ => Err(ONE_FORM),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PidSpec {
    kp: f64,
    #[serde(default)]
    ki: f64,
    #[serde(default)]
    kd: f64,
    #[serde(default)]
    tau_d: f64,
    prewarp_hz: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LowpassSpec {
    hz: f64,
    zeta: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NotchSpec {
    hz: f64,
    depth_db: f64,
    width: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TfSpec {
    domain: String,
    num: Vec<f64>,
    den: Vec<f64>,
    ts: Option<f64>,
    prewarp_hz: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ZpkSpec {
    domain: String,
    #[serde(default)]
    zeros: Vec<[f64; 2]>,
    #[serde(default)]
    poles: Vec<[f64; 2]>,
    gain: f64,
    ts: Option<f64>,
    prewarp_hz: Option<f64>,
}

/// A controller's model as its file states it.
enum Model {
    /// In `s`: discretized by Tustin at the run's sampling period, prewarped at `prewarp_hz`
    /// where given.
    Continuous {
        tf: Tf<Continuous>,
        prewarp_hz: Option<f64>,
    },
    /// In `z`, at the run's sampling period.
    Discrete(Tf<Discrete>),
}

/// The phase margin under which a user's controller runs with a warning \[deg\].
pub const WARN_PHASE_MARGIN_DEG: f64 = 30.0;

/// Reads a controller file and analyses it on `plant` at `ts`.
pub fn from_file(
    path: &std::path::Path,
    plant: &Plant,
    ts: f64,
) -> Result<PidDesign, ControlError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ControlError::InvalidArgument(format!("controller file '{}': {e}", path.display()))
    })?;
    from_toml_str(&text, &path.display().to_string(), plant, ts)
}

/// Parses a controller's TOML (`name` is used in messages) and analyses it on `plant` at `ts`.
pub fn from_toml_str(
    text: &str,
    name: &str,
    plant: &Plant,
    ts: f64,
) -> Result<PidDesign, ControlError> {
    let bad = |m: String| ControlError::InvalidArgument(format!("controller file '{name}': {m}"));
    let controller: Controller = toml::from_str(text).map_err(|e| bad(e.message().to_string()))?;
    let finite = |what: &str, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(format!("{what} must be finite, got {v}")))
        }
    };
    // a `[tf]` or `[zpk]` model in the domain its file names
    let in_domain = |domain: &str,
                     model_ts: Option<f64>,
                     prewarp_hz: Option<f64>,
                     num: Poly,
                     den: Poly|
     -> Result<Model, ControlError> {
        match domain {
            "continuous" => {
                if model_ts.is_some() {
                    return Err(bad("a continuous controller has no ts".into()));
                }
                Ok(Model::Continuous {
                    tf: Tf::<Continuous>::new(num, den)?,
                    prewarp_hz,
                })
            }
            "discrete" => {
                let t =
                    model_ts.ok_or_else(|| bad("a discrete controller states its ts".into()))?;
                if (t - ts).abs() > 1e-9 * ts {
                    return Err(bad(format!(
                        "the controller is discrete at ts = {t} s, the run samples at {ts} s"
                    )));
                }
                Ok(Model::Discrete(Tf::new_discrete(num, den, ts)?))
            }
            other => Err(bad(format!(
                "domain must be \"continuous\" or \"discrete\", got \"{other}\""
            ))),
        }
    };
    let model = match &controller {
        Controller::Pid {
            pid,
            lowpass,
            notch,
        } => pid_model(pid, lowpass, notch, &bad)?,
        Controller::Tf(t) => {
            for v in t.num.iter().chain(&t.den) {
                finite("a tf coefficient", *v)?;
            }
            let (num, den) = (Poly::from_descending(&t.num), Poly::from_descending(&t.den));
            in_domain(&t.domain, t.ts, t.prewarp_hz, num, den)?
        }
        Controller::Zpk(z) => {
            let roots = |v: &[[f64; 2]]| -> Vec<Complex64> {
                v.iter().map(|[re, im]| Complex64::new(*re, *im)).collect()
            };
            let zpk = Zpk::<Continuous>::new(roots(&z.zeros), roots(&z.poles), z.gain)?;
            let tf = zpk.to_tf()?;
            let (num, den) = (tf.num().clone(), tf.den().clone());
            in_domain(&z.domain, z.ts, z.prewarp_hz, num, den)?
        }
    };
    let (continuous, discrete) = match model {
        Model::Continuous { tf, prewarp_hz } => {
            if tf.num().degree() > tf.den().degree() {
                return Err(bad(
                    "the controller is improper (more zeros than poles)".into()
                ));
            }
            let w = prewarp_hz.map(|hz| 2.0 * std::f64::consts::PI * hz);
            // root by root: a controller with corners far below the sampling rate keeps its
            // poles near z = 1 (see `tustin_zpk`)
            let discrete = tustin_zpk(&tf.to_zpk()?, ts, w)?;
            (Some(tf), discrete)
        }
        Model::Discrete(tf) => (None, tf.to_zpk()?),
    };
    analyse(plant, ts, continuous, discrete, name)
}

/// The continuous model of a `[pid]` controller with its `[[lowpass]]` and `[[notch]]`
/// sections, in the order of the file (`bad` words a refusal with the file's name).
fn pid_model(
    pid: &PidSpec,
    lowpass: &[LowpassSpec],
    notch: &[NotchSpec],
    bad: &dyn Fn(String) -> ControlError,
) -> Result<Model, ControlError> {
    let finite = |what: &str, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(format!("{what} must be finite, got {v}")))
        }
    };
    for (w, v) in [
        ("kp", pid.kp),
        ("ki", pid.ki),
        ("kd", pid.kd),
        ("tau_d", pid.tau_d),
    ] {
        finite(w, v)?;
    }
    if pid.tau_d < 0.0 || (pid.kd != 0.0 && pid.tau_d == 0.0) {
        return Err(bad(format!(
            "tau_d must be positive where kd is given (a pure derivative cannot be discretized), got {}",
            pid.tau_d
        )));
    }
    let d = Poly::from_descending;
    // kp + ki/s + kd s/(tau_d s + 1), over s (tau_d s + 1) with the integral part, over
    // (tau_d s + 1) without it
    let derivative = pid.kd != 0.0 || pid.tau_d > 0.0;
    let (mut num, mut den) = match (pid.ki != 0.0, derivative) {
        (true, true) => (
            d(&[
                pid.kp * pid.tau_d + pid.kd,
                pid.kp + pid.ki * pid.tau_d,
                pid.ki,
            ]),
            d(&[pid.tau_d, 1.0, 0.0]),
        ),
        (true, false) => (d(&[pid.kp, pid.ki]), d(&[1.0, 0.0])),
        (false, true) => (
            d(&[pid.kp * pid.tau_d + pid.kd, pid.kp]),
            d(&[pid.tau_d, 1.0]),
        ),
        (false, false) => (d(&[pid.kp]), d(&[1.0])),
    };
    for lp in lowpass {
        let (hz, z) = (
            finite("lowpass hz", lp.hz)?,
            finite("lowpass zeta", lp.zeta)?,
        );
        if !(hz > 0.0 && z > 0.0) {
            return Err(bad(format!(
                "a low-pass needs positive hz and zeta, got {hz} Hz, ζ = {z}"
            )));
        }
        let w = 2.0 * std::f64::consts::PI * hz;
        num = &num * &Poly::constant(w * w);
        den = &den * &d(&[1.0, 2.0 * z * w, w * w]);
    }
    for n in notch {
        let (hz, depth, width) = (
            finite("notch hz", n.hz)?,
            finite("notch depth_db", n.depth_db)?,
            finite("notch width", n.width)?,
        );
        if !(hz > 0.0 && depth >= 0.0 && width > 0.0) {
            return Err(bad(format!(
                "a notch needs positive hz and width and a non-negative depth, got {hz} Hz, {depth} dB, width {width}"
            )));
        }
        let w = 2.0 * std::f64::consts::PI * hz;
        let zz = width * 10f64.powf(-depth / 20.0);
        num = &num * &d(&[1.0, 2.0 * zz * w, w * w]);
        den = &den * &d(&[1.0, 2.0 * width * w, w * w]);
    }
    Ok(Model::Continuous {
        tf: Tf::<Continuous>::new(num, den)?,
        prewarp_hz: pid.prewarp_hz,
    })
}

/// Margins, stability and runtime sections of a discrete controller on `plant`.
fn analyse(
    plant: &Plant,
    ts: f64,
    continuous: Option<Tf<Continuous>>,
    c: Zpk<Discrete>,
    name: &str,
) -> Result<PidDesign, ControlError> {
    let sp = sampled(plant, ts)?;
    let l = |w: f64| sp.response(w) * c.freq_response(w);
    let nyq = std::f64::consts::PI / ts;
    let m = margins(&l, nyq * 1e-6, nyq * 0.999_999, 20_000);
    let sections = to_sections(&c)?;
    let poles = closed_loop_poles(&sp, &sections)?;
    let mut unstable: Vec<&Complex64> = poles
        .iter()
        .filter(|z| !(z.is_finite() && z.norm() < 1.0))
        .collect();
    // the farthest out first, each conjugate pair with its upper member first
    unstable.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
    if !unstable.is_empty() {
        let list = unstable
            .iter()
            .map(|z| {
                let s = z.ln() / ts;
                format!(
                    "z = {:.6}{:+.6}j (|z| = {:.6}; s = {:.4e}{:+.4e}j rad/s)",
                    z.re,
                    z.im,
                    z.norm(),
                    s.re,
                    s.im
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        return Err(ControlError::Unstable {
            controller: name.to_string(),
            poles: list,
        });
    }
    let mut notes = Vec::new();
    match m.phase_margin_deg {
        Some(p) if p < WARN_PHASE_MARGIN_DEG => notes.push(format!(
            "the controller's phase margin is {p:.1}° (under {WARN_PHASE_MARGIN_DEG}°): the loop is stable but poorly damped"
        )),
        Some(_) => {}
        // no gain crossover on the band: |L| stays on one side of 1 from its bottom up
        None if l(nyq * 1e-6).norm() < 1.0 => notes.push(
            "the controller has no phase margin: the loop gain stays under 1 (0 dB) from 1e-6 of the Nyquist frequency up to it, so the loop is stable but its feedback is weak there (it attenuates disturbances by at most 6 dB)".into(),
        ),
        None => notes.push(
            "the controller has no phase margin: the loop gain stays above 1 (0 dB) from 1e-6 of the Nyquist frequency up to it, so there is no gain crossover there; the loop is stable, but no phase margin tells how well damped it is".into(),
        ),
    }
    if m.gain_margin_db
        .is_some_and(|g| g < super::MIN_GAIN_MARGIN_DB)
    {
        notes.push(format!(
            "the controller's gain margin is {:.1} dB (under {} dB)",
            m.gain_margin_db.unwrap_or(f64::NAN),
            super::MIN_GAIN_MARGIN_DB
        ));
    }
    Ok(PidDesign {
        crossover_rad_s: m.gain_crossover_rad_s.unwrap_or(f64::NAN),
        shape_rad_s: f64::NAN,
        gain: f64::NAN,
        margins: m,
        target_phase_margin_deg: f64::NAN,
        shape: None,
        margins_met: notes.is_empty(),
        notes,
        sections,
        discrete: c,
        continuous,
        source: format!("controller file {name}"),
        binding_margin: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plants::from_spec;

    const PID: &str = "[pid]\nkp = 5000.0\nki = 10000.0\nkd = 30.0\ntau_d = 1e-3\n";

    #[test]
    fn the_pid_of_the_file_on_stage_case8() {
        let plant = from_spec("stage-case8").unwrap();
        let d = from_toml_str(PID, "pid.toml", &plant, 400e-6).unwrap();
        let gm = d.margins.gain_margin_db.unwrap();
        let hz = d.margins.phase_crossover_rad_s.unwrap() / std::f64::consts::TAU;
        eprintln!("{:?}", d.margins);
        // computed independently of this code (the issue's figure): 10.35 dB at 13.38 Hz
        assert!((gm - 10.35).abs() < 0.02, "{gm} dB");
        assert!((hz - 13.38).abs() < 0.02, "{hz} Hz");
        // ten times the derivative destabilizes it: refused, naming the poles
        let hot = "[pid]\nkp = 1e4\nki = 2e4\nkd = 200.0\ntau_d = 2e-3\n";
        let e = from_toml_str(hot, "hot.toml", &plant, 400e-6).unwrap_err();
        assert!(matches!(e, ControlError::Unstable { .. }), "{e}");
        assert!(e.to_string().contains("|z|"), "{e}");
    }

    /// A loop without a gain crossover has no phase margin: the note says so and what the
    /// loop gain does instead, not that the loop is poorly damped.
    #[test]
    fn a_loop_without_a_gain_crossover_is_told_so() {
        let plant = from_spec("stage-case8").unwrap();
        let d = from_toml_str("[pid]\nkp = -5000.0\n", "weak", &plant, 400e-6).unwrap();
        assert_eq!(d.margins.phase_margin_deg, None);
        assert!(!d.margins_met);
        let notes = d.notes.join("\n");
        assert!(
            notes.contains("no phase margin") && notes.contains("stays under 1 (0 dB)"),
            "{notes}"
        );
        assert!(!notes.contains("poorly damped"), "{notes}");
    }

    #[test]
    fn forms_and_their_errors() {
        let plant = from_spec("stage-case8").unwrap();
        let ts = 400e-6;
        // the PID with its low-pass and notch, as a file holds them
        let full = format!(
            "{PID}[[lowpass]]\nhz = 300.0\nzeta = 0.7\n[[notch]]\nhz = 120.0\ndepth_db = 30.0\nwidth = 0.3\n"
        );
        let d = from_toml_str(&full, "full.toml", &plant, ts).unwrap();
        assert_eq!(d.sections.len(), 3);
        // the same PID as a continuous tf gives the same discrete controller
        let tf = "[tf]\ndomain = \"continuous\"\nnum = [35.0, 5010.0, 10000.0]\nden = [1e-3, 1.0, 0.0]\n";
        let a = from_toml_str(PID, "a", &plant, ts).unwrap();
        let b = from_toml_str(tf, "b", &plant, ts).unwrap();
        let (ga, gb) = (
            a.margins.gain_margin_db.unwrap(),
            b.margins.gain_margin_db.unwrap(),
        );
        assert!((ga - gb).abs() < 1e-9, "{ga} vs {gb}");
        for (text, needle) in [
            (
                "[pid]\nkp = 1.0\n[tf]\ndomain = \"continuous\"\nnum = [1.0]\nden = [1.0, 0.0]\n",
                "exactly one",
            ),
            ("", "exactly one"),
            (
                "[[lowpass]]\nhz = 300.0\nzeta = 0.7\n[tf]\ndomain = \"continuous\"\nnum = [1.0]\nden = [1.0, 0.0]\n",
                "go with [pid]",
            ),
            ("[pid]\nkp = 1.0\nkd = 1.0\n", "tau_d"),
            (
                "[tf]\ndomain = \"discrete\"\nnum = [1.0]\nden = [1.0, -0.5]\nts = 1e-3\n",
                "samples at",
            ),
            (
                "[tf]\ndomain = \"analog\"\nnum = [1.0]\nden = [1.0, 1.0]\n",
                "domain",
            ),
            ("[pid]\nkp = 1.0\ngain = 2\n", "unknown field"),
        ] {
            let e = from_toml_str(text, "x.toml", &plant, ts)
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }
}

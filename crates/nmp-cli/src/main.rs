//! `nmp`: feedforward and analysis for nonminimum-phase motion systems.

mod commands;
#[cfg(test)]
mod docs;
mod error;
mod output;
mod plot;

use clap::{Parser, Subcommand};
use error::CliError;

const AFTER_HELP: &str = "\
Plants are given by a spec: stage-case1 … stage-case8, stage-physical:lfx=0.3,lm=-0.09,
gantry:lm=0.3, ch6, or the path of a TOML plant file (see `nmp plants`).

Exit codes: 0 ok, 2 bad input, 1 internal failure.";

#[derive(Parser, Debug)]
#[command(
    name = "nmp",
    version,
    about = "High-precision motion control for nonminimum-phase systems",
    after_help = AFTER_HELP
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Zeros, poles and gain of a plant, continuous and ZOH-discretized.
    #[command(after_help = "Example:\n  nmp plant --plant stage-case8 --ts 400e-6 --json")]
    Plant(commands::plant::PlantArgs),
    /// Frequency response of a plant as CSV or an SVG Bode plot.
    #[command(
        after_help = "Examples:\n  nmp bode --plant stage-case8 --ts 400e-6 --out bode.svg\n  nmp bode --plant gantry:lm=0.3 --delay 1e-3 --fmin 1 --fmax 2000 --out gantry.csv"
    )]
    Bode(commands::bode::BodeArgs),
    /// Design a feedforward and simulate the 2-DOF loop (Figs. 2.1, 2.4).
    #[command(
        after_help = "Examples:\n  nmp simulate --plant stage-case8 --method pptc\n  nmp simulate --plant gantry:lm=0.3 --method zpetc --json --out trace.csv"
    )]
    Simulate(commands::sim::SimulateArgs),
    /// Design a feedforward and write it (t, u, y_nominal) as CSV.
    #[command(after_help = "Example:\n  nmp design --plant stage-case8 --method pptc --out ff.csv")]
    Design(commands::sim::DesignArgs),
    /// Export a design for a C controller: DIR/nmp_design.h (C99 tables, sections, sampled
    /// plant, NMP_DESIGN_INIT for the nmp-c crate's nmp.h) and DIR/design.json.
    #[command(after_help = "The C side: cargo build --release -p nmp-c, then
  cc -O2 -std=c99 -I crates/nmp-c/include -I DIR examples/c/closed_loop.c target/release/libnmp_c.a -lpthread -ldl -lm -o loop
(crates/nmp-c/README.md). Refused (exit 2, nothing written): fb-only, a sampled plant of more than 32 states, a controller of more than 6 sections.

Examples:
  nmp export --plant stage-case8 --method pptc --out design
  nmp export --plant gantry:lm=0.3 --method zpetc --controller pid.toml --out design")]
    Export(commands::export::ExportArgs),
    /// Compare every feedforward method on one plant and move (Table 2.2).
    #[command(
        after_help = "Examples:\n  nmp compare\n  nmp compare --plant stage-case6 --methods zpetc,cpmi,pptc --json"
    )]
    Compare(commands::sim::CompareArgs),
    /// Section 2.5: preview, preactuation and postactuation of the eight zero placements.
    #[command(after_help = "Example:\n  nmp cases --json")]
    Cases(commands::sim::CasesArgs),
    /// Largest error against the preactuation time, with the fit of truncated PPTC (Figs. 3.7, 9.1).
    #[command(
        after_help = "Examples:\n  nmp sweep\n  nmp sweep --plant gantry:lm=0.3 --preactuation 0.5:6:12 --json"
    )]
    Sweep(commands::sweep::SweepArgs),
    /// Every method on perturbed plants (gain, poles, zeros, delay) with sensor quantization and
    /// noise: the distribution of the largest error, and its sensitivity to one parameter.
    #[command(
        after_help = "Examples:\n  nmp robust --perturb wn=3% --samples 500 --seed 1\n  nmp robust --perturb gain=5%,wn=3%,zeta=30%,delay=0:200e-6 --distribution normal --quantization 1e-9 --noise 2e-9 --json\n  nmp robust --sweep pole2.wn:-10%:10%:21 --report robust"
    )]
    Robust(commands::robust::RobustArgs),
    /// Iterative learning control on the feedforward: trials on true plants, the feedforward
    /// corrected after each by norm-optimal (or inversion-based) ILC on the nominal loop; or
    /// the next feedforward from a measured trial.
    #[command(
        after_help = "Examples:\n  nmp learn --plant stage-case8 --perturb wn=3% --samples 50 --seed 1 --trials 10\n  nmp learn --plant stage-case8 --perturb wn=3% --trials 10 --noise 2e-9 --json\n  nmp learn --plant rig.toml --perturb fit --frf frf.csv --report learn\n  nmp learn --plant stage-case8 --ff ff.csv --trial trial.csv --out next.csv"
    )]
    Learn(Box<commands::learn::LearnArgs>),
    /// Chapter 9's Tables 9.1-9.3 computed on one plant, beside the dissertation's figures.
    #[command(after_help = "Example:\n  nmp tables --plant stage-case8 --json")]
    Tables(commands::tables::TablesArgs),
    /// Multirate feedforward realizations (CCF, modal) and Table 6.1 (Chapter 6).
    #[command(after_help = "Example:\n  nmp mrff --plant ch6 --json")]
    Mrff(commands::mrff::MrffArgs),
    /// The damped acoustic wave model of a chamber and its wave cancellation filter (Chapter 8).
    #[command(after_help = "Example:\n  nmp wave --length 1.2 --position 0.12 --json")]
    Wave(commands::wave::WaveArgs),
    /// The pneumatic scan stage with the modified Smith predictor (Chapter 7, Tables 7.1-7.3).
    #[command(after_help = "Examples:\n  nmp pneumatic\n  nmp pneumatic --delay 0.008 --json")]
    Pneumatic(commands::pneumatic::PneumaticArgs),
    /// Every reproducible experiment of the dissertation as an HTML report with plots.
    #[command(after_help = "Examples:\n  nmp reproduce\n  nmp reproduce --out /tmp/report --quiet")]
    Reproduce(commands::reproduce::ReproduceArgs),
    /// Which feedforward to use for the preactuation you can afford (Chapter 9's guide), with
    /// the predicted error of each candidate on your plant and move.
    #[command(
        after_help = "Examples:\n  nmp advise --plant stage-case8\n  nmp advise --plant stage-case8 --preactuation-budget 0.02 --umax 120\n  nmp advise --plant examples/stage-case8.toml --preactuation-budget 0 --emax 1e-3 --json"
    )]
    Advise(commands::advise::AdviseArgs),
    /// The frequency response of periodic data (mean over the periods, noise from their spread).
    #[command(
        after_help = "Example:\n  nmp frf --data multisine_a.csv --input iq --output theta_load --json"
    )]
    Frf(commands::ident::FrfArgs),
    /// A continuous-time model fitted to a measured frequency response, as a plant file.
    #[command(
        after_help = "Examples:\n  nmp fit --data multisine_a.csv --input iq --output theta_load --out load.toml\n  nmp fit --data multisine_a.csv --input iq --output theta_motor --band 0.5:1000 --validate second.csv --json"
    )]
    Fit(commands::ident::FitArgs),
    /// The built-in plant library.
    #[command(after_help = "Example:\n  nmp plants")]
    Plants,
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Plant(a) => commands::plant::run(&a),
        Command::Bode(a) => commands::bode::run(&a),
        Command::Plants => commands::plant::list(),
        Command::Simulate(a) => commands::sim::run_simulate(&a),
        Command::Design(a) => commands::sim::run_design(&a),
        Command::Export(a) => commands::export::run(&a),
        Command::Compare(a) => commands::sim::run_compare(&a),
        Command::Cases(a) => commands::sim::run_cases(&a),
        Command::Sweep(a) => commands::sweep::run(&a),
        Command::Robust(a) => commands::robust::run(&a),
        Command::Learn(a) => commands::learn::run(&a),
        Command::Tables(a) => commands::tables::run(&a),
        Command::Mrff(a) => commands::mrff::run(&a),
        Command::Wave(a) => commands::wave::run(&a),
        Command::Pneumatic(a) => commands::pneumatic::run(&a),
        Command::Reproduce(a) => commands::reproduce::run(&a),
        Command::Advise(a) => commands::advise::run(&a),
        Command::Frf(a) => commands::ident::run_frf(&a),
        Command::Fit(a) => commands::ident::run_fit(&a),
    }
}

/// The command line as clap builds it from the derive, with the help texts cleaned of the
/// escapes rustdoc needs in the doc comments they come from (`\[s\]` prints as `[s]`); the
/// help, the man pages and the command reference are made from it.
pub(crate) fn command() -> clap::Command {
    use clap::CommandFactory;
    clean_help(Cli::command())
}

fn clean_help(cmd: clap::Command) -> clap::Command {
    let clean = |s: &clap::builder::StyledStr| {
        clap::builder::StyledStr::from(s.to_string().replace("\\[", "[").replace("\\]", "]"))
    };
    cmd.mut_args(|a| {
        let help = a.get_help().map(clean);
        let long = a.get_long_help().map(clean);
        let a = match help {
            Some(h) => a.help(h),
            None => a,
        };
        match long {
            Some(h) => a.long_help(h),
            None => a,
        }
    })
    .mut_subcommands(clean_help)
}

/// Parses the command line; usage errors become one line on stderr and exit code 2.
fn parse() -> Cli {
    use clap::FromArgMatches;
    match command()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m))
    {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                std::process::exit(
                    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                        2
                    } else {
                        0
                    },
                );
            }
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .map(str::trim)
                .skip_while(|l| l.is_empty())
                .take_while(|l| !l.is_empty())
                .collect();
            let first = first.join(" ");
            let first = first.trim_start_matches("error: ");
            eprintln!("nmp: {first} (see 'nmp --help')");
            std::process::exit(2);
        }
    }
}

fn main() {
    let cli = parse();
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        // a closed pipe (`nmp … | head`) is not an error of ours: leave quietly
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("nmp: internal error: {msg}{at}");
    }));
    let code = match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => 0,
        Ok(Err(e)) => {
            eprintln!("nmp: {e}");
            e.code()
        }
        Err(_) => 1,
    };
    std::process::exit(code);
}

/// The numeric options of every command (by their value parser's type), against the list the
/// extreme-value property test (`tests/extremes.rs`) feeds: a new numeric option must join it.
#[cfg(test)]
mod numeric_options {
    /// `command flag` of each option whose value is a number.
    pub fn numeric_options() -> Vec<String> {
        use std::any::TypeId;
        let numeric = [
            TypeId::of::<f64>(),
            TypeId::of::<usize>(),
            TypeId::of::<u64>(),
            TypeId::of::<u32>(),
            TypeId::of::<i64>(),
        ];
        let mut out = Vec::new();
        for sub in super::command().get_subcommands() {
            for a in sub.get_arguments() {
                let t = a.get_value_parser().type_id();
                if let Some(long) = a.get_long()
                    && numeric.iter().any(|n| t == *n)
                {
                    out.push(format!("{} --{long}", sub.get_name()));
                }
            }
        }
        out
    }

    #[test]
    fn the_extreme_value_test_knows_every_numeric_option() {
        let listed = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/numeric_options.txt"
        ))
        .unwrap_or_default();
        let listed: Vec<String> = listed
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(str::to_string)
            .collect();
        let have = numeric_options();
        if std::env::var("NMP_DOCS").is_ok_and(|v| v == "overwrite") {
            let text = format!(
                "# `command --flag` of every numeric option (generated: NMP_DOCS=overwrite cargo test -p nmp-cli --bin nmp numeric)\n{}\n",
                have.join("\n")
            );
            std::fs::write(
                concat!(env!("CARGO_MANIFEST_DIR"), "/tests/numeric_options.txt"),
                text,
            )
            .unwrap();
            return;
        }
        assert_eq!(
            listed, have,
            "tests/numeric_options.txt differs from the commands' numeric options: regenerate with NMP_DOCS=overwrite cargo test --release -p nmp-cli --bin nmp numeric"
        );
    }
}

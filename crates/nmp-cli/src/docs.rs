//! The command reference of the docs, generated from the clap definitions of [`crate::Cli`]:
//! `docs/src/reference/cli.md` (Markdown, in the book) and `docs/man/*.1` (man pages, by
//! `clap_mangen`). The test fails when a committed file differs from what the definitions
//! give, so a flag added, renamed or redocumented shows in the reference in the same change.
//!
//! `NMP_DOCS=overwrite cargo test --release -p nmp-cli --bin nmp docs` rewrites them.

use clap::{Arg, ArgAction, Command};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The repository's root (two levels above this crate).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One line of help text: clap's help as written in the doc comments, line breaks joined, and
/// `<` `>` escaped (a `pole<i>` is text, not an HTML tag).
fn one_line(s: &str) -> String {
    s.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace('<', "\\<")
        .replace('>', "\\>")
}

/// `--flag <VALUE>` as the usage line spells it.
fn flag(a: &Arg) -> String {
    let mut s = match (a.get_short(), a.get_long()) {
        (Some(c), Some(l)) => format!("-{c}, --{l}"),
        (None, Some(l)) => format!("--{l}"),
        (Some(c), None) => format!("-{c}"),
        (None, None) => String::new(),
    };
    let takes_value = matches!(a.get_action(), ArgAction::Set | ArgAction::Append);
    if takes_value {
        let names: Vec<String> = match a.get_value_names() {
            Some(v) => v.iter().map(|n| format!("<{n}>")).collect(),
            None => vec![format!("<{}>", a.get_id().as_str().to_uppercase())],
        };
        if a.is_positional() {
            s = names.join(" ");
        } else {
            s = format!("{s} {}", names.join(" "));
        }
    }
    s
}

/// The Markdown of one command: its summary, usage, arguments and examples.
fn command_md(out: &mut String, path: &str, cmd: &mut Command) {
    let usage = cmd.render_usage().to_string();
    let usage = usage.trim_start_matches("Usage: ").to_string();
    let _ = writeln!(out, "## `{path}`\n");
    if let Some(about) = cmd.get_long_about().or(cmd.get_about()) {
        let _ = writeln!(out, "{}\n", one_line(&about.to_string()));
    }
    let _ = writeln!(out, "```text\n{}\n```\n", usage.trim());
    let args: Vec<&Arg> = cmd
        .get_arguments()
        .filter(|a| !a.is_hide_set() && a.get_id() != "help" && a.get_id() != "version")
        .collect();
    if !args.is_empty() {
        for a in args {
            let mut line = format!("- `{}`", flag(a));
            if a.is_required_set() {
                line.push_str(" (required)");
            }
            let help = a
                .get_long_help()
                .or(a.get_help())
                .map(|h| one_line(&h.to_string()))
                .unwrap_or_default();
            if !help.is_empty() {
                let _ = write!(line, ": {help}");
            }
            let defaults: Vec<String> = a
                .get_default_values()
                .iter()
                .map(|v| v.to_string_lossy().into_owned())
                .collect();
            let takes_value = matches!(a.get_action(), ArgAction::Set | ArgAction::Append);
            if takes_value && !defaults.is_empty() {
                let _ = write!(line, " Default: `{}`.", defaults.join(","));
            }
            let values: Vec<String> = a
                .get_possible_values()
                .iter()
                .filter(|v| !v.is_hide_set())
                .map(|v| format!("`{}`", v.get_name()))
                .collect();
            if takes_value && !values.is_empty() {
                let _ = write!(line, " Values: {}.", values.join(", "));
            }
            let _ = writeln!(out, "{line}");
        }
        out.push('\n');
    }
    if let Some(after) = cmd.get_after_long_help().or(cmd.get_after_help()) {
        let _ = writeln!(out, "```text\n{}\n```\n", after.to_string().trim_end());
    }
}

/// The whole reference page.
fn markdown() -> String {
    let mut cmd = crate::command();
    cmd.build();
    let mut out = String::new();
    out.push_str(
        "<!-- Generated from the clap definitions of crates/nmp-cli (src/docs.rs); do not edit:\n     \
         NMP_DOCS=overwrite cargo test --release -p nmp-cli --bin nmp docs -->\n\n",
    );
    out.push_str("# Command reference\n\n");
    out.push_str(
        "Every command and flag of `nmp`, generated from the same definitions as `nmp --help` \
         (the test `docs::reference_is_current` fails when this page differs from them). The \
         man pages (`docs/man/nmp.1`, `nmp-<command>.1`, by `clap_mangen`) are generated \
         beside it: `man -l docs/man/nmp-fit.1`.\n\n",
    );
    out.push_str("Commands:\n\n");
    for sub in cmd.get_subcommands() {
        if sub.is_hide_set() || sub.get_name() == "help" {
            continue;
        }
        let about = sub.get_about().map(|a| a.to_string()).unwrap_or_default();
        let _ = writeln!(
            out,
            "- [`nmp {}`](#nmp-{}): {}",
            sub.get_name(),
            sub.get_name(),
            one_line(&about)
        );
    }
    out.push('\n');
    command_md(&mut out, "nmp", &mut cmd.clone());
    let names: Vec<String> = cmd
        .get_subcommands()
        .filter(|s| !s.is_hide_set() && s.get_name() != "help")
        .map(|s| s.get_name().to_string())
        .collect();
    for name in names {
        let sub = cmd.find_subcommand_mut(&name).expect("listed above");
        let mut sub = sub.clone().bin_name(format!("nmp {name}"));
        command_md(&mut out, &format!("nmp {name}"), &mut sub);
    }
    while out.ends_with("\n\n") {
        out.pop();
    }
    out
}

/// The man pages: `nmp.1` and one `nmp-<command>.1` a subcommand.
fn man_pages() -> Vec<(String, Vec<u8>)> {
    let mut cmd = crate::command();
    cmd.build();
    let mut pages = Vec::new();
    let mut top = Vec::new();
    clap_mangen::Man::new(cmd.clone())
        .render(&mut top)
        .expect("render to memory");
    pages.push(("nmp.1".to_string(), top));
    for sub in cmd.get_subcommands() {
        if sub.is_hide_set() || sub.get_name() == "help" {
            continue;
        }
        // clap's names are `&'static str` without its `string` feature: leaked, in a test
        let name: &'static str = Box::leak(format!("nmp-{}", sub.get_name()).into_boxed_str());
        let version: &'static str = Box::leak(
            cmd.get_version()
                .unwrap_or_default()
                .to_string()
                .into_boxed_str(),
        );
        let mut page = Vec::new();
        let sub = sub
            .clone()
            .name(name)
            .bin_name(format!("nmp {}", sub.get_name()))
            .version(version);
        clap_mangen::Man::new(sub)
            .render(&mut page)
            .expect("render to memory");
        pages.push((format!("{name}.1"), page));
    }
    pages
}

#[test]
fn reference_is_current() {
    let overwrite = std::env::var("NMP_DOCS").is_ok_and(|v| v == "overwrite");
    let mut files: Vec<(PathBuf, Vec<u8>)> = vec![(
        root().join("docs/src/reference/cli.md"),
        markdown().into_bytes(),
    )];
    let man = root().join("docs/man");
    for (name, page) in man_pages() {
        files.push((man.join(name), page));
    }
    let mut stale = Vec::new();
    for (path, want) in &files {
        let have = std::fs::read(path).unwrap_or_default();
        if have != *want {
            if overwrite {
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(path, want).unwrap();
            } else {
                stale.push(path.display().to_string());
            }
        }
    }
    if man.is_dir() {
        // a page of a command that no longer exists
        let wanted: Vec<PathBuf> = files.iter().map(|(p, _)| p.clone()).collect();
        for e in std::fs::read_dir(&man).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "1") && !wanted.contains(&p) {
                if overwrite {
                    std::fs::remove_file(p).unwrap();
                } else {
                    stale.push(p.display().to_string());
                }
            }
        }
    }
    assert!(
        stale.is_empty(),
        "the command reference differs from the clap definitions: {}\n\
         regenerate with NMP_DOCS=overwrite cargo test --release -p nmp-cli --bin nmp docs",
        stale.join(", ")
    );
}

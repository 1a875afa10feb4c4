//! The method registry (`nmp::ff::METHODS`) is the one place a method is described: its
//! flags agree with what the designs do, and no list of methods is written by hand elsewhere
//! in the sources (issue 25).

use nmp::ff::{DelayPolicy, FfError, METHODS, Method, Problem, design};
use std::path::{Path, PathBuf};

/// The sources a user reads or runs: the library, the CLI, the bindings and the Python
/// package (tests aside: a test may name the methods it checks).
fn sources() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut out = Vec::new();
    let mut stack: Vec<PathBuf> = [
        "crates/nmp/src",
        "crates/nmp-cli/src",
        "crates/nmp-py/src",
        "python/nmp",
    ]
    .iter()
    .map(|d| root.join(d))
    .collect();
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(
                p.extension().and_then(|x| x.to_str()),
                Some("rs" | "py" | "pyi")
            ) && p.file_name().and_then(|n| n.to_str()) != Some("tests.rs")
            {
                out.push(p);
            }
        }
    }
    out
}

/// The method names that occur in `line` as whole words (a hyphenated name is one word).
fn names_in(line: &str) -> Vec<&'static str> {
    let words: Vec<&str> = line
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .collect();
    let mut found: Vec<&'static str> = METHODS
        .iter()
        .map(|i| i.name)
        .filter(|n| words.contains(n))
        .collect();
    found.dedup();
    found
}

#[test]
fn no_list_of_methods_is_written_outside_the_registry() {
    let mut offences = Vec::new();
    let files = sources();
    assert!(files.len() > 20, "the sources were not found");
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut in_registry = false;
        for (i, line) in text.lines().enumerate() {
            if line.starts_with("pub const METHODS") {
                in_registry = true;
            }
            if in_registry {
                if line.starts_with("];") {
                    in_registry = false;
                }
                continue;
            }
            // an example command line may pick methods (`--methods zpetc,cpmi,pptc`)
            if line.contains("--methods ") {
                continue;
            }
            let found = names_in(line);
            if found.len() >= 3 {
                offences.push(format!(
                    "{}:{}: {}",
                    path.display(),
                    i + 1,
                    found.join(", ")
                ));
            }
        }
    }
    assert!(
        offences.is_empty(),
        "lists of methods outside nmp::ff::METHODS (generate them from the registry):\n{}",
        offences.join("\n")
    );
}

#[test]
fn the_words_of_a_line_are_read_as_method_names() {
    assert_eq!(
        names_in("use pptc-truncated, not pptc"),
        ["pptc", "pptc-truncated"]
    );
    assert!(names_in("pptcs and xtsa").is_empty());
}

/// Each method's delay policy is what its design does with an input delay of a fraction of a
/// sample: those of whole samples only refuse it, naming the methods that take it; the others
/// design (or refuse for a reason of their own).
#[test]
fn the_delay_policy_is_what_the_design_does() {
    let plant = nmp::plants::from_spec("stage-case8")
        .unwrap()
        .with_delay(2.5 * 400e-6)
        .unwrap();
    let r = nmp::traj::from_spec(nmp::traj::DEFAULT_STEP_SPEC).unwrap();
    let p = Problem::new(&plant, &r, 400e-6, None)
        .unwrap()
        .with_constraints(nmp::ff::optimal::Constraints {
            umax: Some(200.0),
            umin: Some(-200.0),
            ..Default::default()
        })
        .unwrap();
    for info in METHODS.iter() {
        let out = design(info.method, &p);
        match (info.delay, out) {
            (DelayPolicy::WholeSamples, Err(FfError::FractionalDelay { accepted, .. })) => {
                for other in METHODS
                    .iter()
                    .filter(|o| o.delay != DelayPolicy::WholeSamples)
                {
                    assert!(
                        accepted.split(", ").any(|n| n == other.name),
                        "{}: the refusal leaves out {}",
                        info.name,
                        other.name
                    );
                }
            }
            (DelayPolicy::WholeSamples, other) => {
                panic!("{} should refuse a fractional delay: {other:?}", info.name)
            }
            (_, Err(e @ FfError::FractionalDelay { .. })) => {
                panic!("{} takes a fractional delay but refused: {e}", info.name)
            }
            (_, Ok(ff)) => assert_eq!(ff.method(), info.method, "{}'s label", info.name),
            (_, Err(e)) => assert!(
                !matches!(e, FfError::Internal(_)),
                "{}: internal error {e}",
                info.name
            ),
        }
    }
    assert_eq!(Method::ALL.len(), METHODS.len());
}

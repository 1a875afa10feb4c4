//! No message of the library names a setting in its text: a setting between backticks inside a
//! string literal (`"`max_samples` must …"`) would reach the CLI as `` `max_samples` `` instead
//! of `--max-samples`, because the front ends render only the typed keys of
//! `nmp::setting::SettingError` (`key("max_samples")`). Reads every source file of the library
//! up to its test module (test assertions may quote a rendered message).

use std::path::Path;

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            out.push(path);
        }
    }
}

/// The string literals of a line of code (`"…"`, escapes kept), comments left out.
fn literals(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut chars = line.chars().peekable();
    let mut cur: Option<String> = None;
    let mut prev = ' ';
    while let Some(c) = chars.next() {
        match &mut cur {
            None => {
                if c == '/' && chars.peek() == Some(&'/') {
                    break;
                }
                // a char literal '"' is not a string
                if c == '"' && prev != '\'' {
                    cur = Some(String::new());
                }
            }
            Some(s) => {
                if c == '\\' {
                    if let Some(n) = chars.next() {
                        s.push('\\');
                        s.push(n);
                    }
                } else if c == '"' {
                    out.push(std::mem::take(s));
                    cur = None;
                } else {
                    s.push(c);
                }
            }
        }
        prev = c;
    }
    // a literal continued on the next line counts from its start
    if let Some(s) = cur {
        out.push(s);
    }
    out
}

/// The `` `name` `` (a lower-case identifier between backticks, or a format argument
/// `` `{name}` `` that puts one there) in `s`.
fn backticked(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = s;
    while let Some(i) = rest.find('`') {
        let after = &rest[i + 1..];
        let Some(j) = after.find('`') else { break };
        let inner = &after[..j];
        let name = inner
            .strip_prefix('{')
            .and_then(|n| n.strip_suffix('}'))
            .unwrap_or(inner);
        if !name.is_empty()
            && name.as_bytes()[0].is_ascii_lowercase()
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        {
            out.push(name);
        }
        rest = &after[j + 1..];
    }
    out
}

#[test]
fn the_detector_finds_backticked_settings_in_literals_only() {
    assert_eq!(
        literals(r#"bad(format!("`trials` {}: at most", n)) // `x`"#),
        ["`trials` {}: at most"]
    );
    assert_eq!(
        backticked("`trials` and `Not` and `a_b2`"),
        ["trials", "a_b2"]
    );
    assert!(literals("// \"`x`\"").is_empty());
    assert!(literals("let c = '\"'; f(\"`k`\")").len() == 1);
}

#[test]
fn no_message_names_a_setting_in_its_text() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files.sort();
    let mut found = Vec::new();
    // setting.rs writes the keys between backticks: the one place that may
    for f in files.iter().filter(|f| !f.ends_with("setting.rs")) {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("#[cfg(test)]") {
                break;
            }
            let t = line.trim_start();
            if t.starts_with("//") {
                continue;
            }
            for lit in literals(line) {
                for name in backticked(&lit) {
                    found.push(format!(
                        "{}:{}: `{name}`",
                        f.strip_prefix(&root).unwrap().display(),
                        i + 1
                    ));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "settings named in a message's text (use nmp::setting::key):\n{}",
        found.join("\n")
    );
}

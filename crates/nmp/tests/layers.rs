//! The library's dependencies run one way, at two scales.
//!
//! **Layers**: no top-level module imports one above it in [`LAYERS`] (no cycle between
//! modules), and every top-level module is in that list.
//!
//! **Files of one module**: inside every directory module (`ff/`, `lti/`, `study/`,
//! `study/report/`, `ff/optimal/`, …) no two files use each other, directly or around a circle.
//! The nodes of a directory module's graph are its `mod.rs` and its children: a child file
//! `x.rs`, or a child directory `x/` taken as one node (its inner files' uses count as the
//! child's; their circles among themselves are the child's own graph's).
//!
//! What is read: every source file of `src`, whole, but for test code (an item under
//! `#[cfg(test)]`, `mod tests { … }` to its matching brace or a single item, and files named
//! `tests.rs`). Strings, char literals and comments are blanked first (a small tokenizer,
//! [`scan`]), so that no brace or path inside them counts. A use is a path in the code:
//! `crate::m::x`, `super::x` (repeated), `self::x`, grouped imports (`use super::{a, b::{x,
//! y}}`), and in a file that declares a child module (`mod x;`) the bare `x::…`. A path is
//! resolved to the deepest module it names, and so to that module's file: `super::Name` from a
//! child, `Name` not a child module, is a use of the parent's `mod.rs`; from `a/x.rs`,
//! `super::y::…` is the sibling `a/y.rs`.
//!
//! **Re-exports are the module's surface, not a use**: a `pub use child::…;` (or `pub(crate)`,
//! `pub(super)`) in a file that declares `child` does not count as that file using the child.
//! Re-exporting is how a module publishes its children's items; it puts nothing of the child in
//! the `mod.rs`'s own code, so a child may still use the `mod.rs`'s items (its error type, its
//! shared helpers) without a circle. But if the `mod.rs`'s own code then names an item it
//! re-exported (a bare `Tf` in a signature, `valve_lowpass(…)` in a body), its code does depend
//! on the child, and that line is a use.
//!
//! **Doc links count as uses**, read with the same rules as code: the target of an intra-doc
//! link, ``[`super::y`]``, ``[`x`](super::y)``, `[x]: crate::m`, when it is such a path (a
//! link to a bare item name, or to a bare child module without `::`, is not: that is a
//! module's documentation of its own surface). Prose in backticks without a link is not read,
//! nor are plain `//` comments. A doc link is a dependency (rustdoc resolves it, and a reader of
//! the file is sent there), so a circle made only of doc links is reported as well, its edges
//! marked `(doc)`.
//!
//! The layer check reads the same uses (their first segment after resolving), so a `crate::m`
//! in a plain comment or a string no longer counts, and one past the first `#[cfg(test)]` now
//! does. The circle check lists every elementary circle (each once, from its least node), then
//! each edge on one once, with the lines that make it. Not read: paths inside string attributes
//! (`#[serde(with = "…")]`) and doc links broken across lines.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::Path;

/// The layers, lowest first; a module may use those before it in this list. `stats` (the
/// counter RNG, quantiles) is the bottom; `ident` (frequency responses and model fitting) sits
/// above the models and references it measures, `learn` (learning from trials) above the
/// simulation it runs. The applications of Chapters 7 and 8 (`pneumatic`, `acoustic`) sit above
/// the general layers they use and below the studies. A name here without a module in `src`
/// (one still to be moved out of `study`) is skipped.
const LAYERS: [&str; 19] = [
    "setting",
    "stats",
    "fmt",
    "linalg",
    "poly",
    "lti",
    "delay",
    "plants",
    "traj",
    "ident",
    "control",
    "ff",
    "sim",
    "learn",
    "robust",
    "pneumatic",
    "acoustic",
    "printed",
    "study",
];

// ---------------------------------------------------------------------------------------------
// The tokenizer: literals and comments blanked, doc comments kept aside

/// A source file as read: `code` is the text with every string (also raw and byte strings),
/// char literal and comment replaced by spaces byte for byte (newlines kept), so that offsets
/// and line numbers are the file's; `docs` are the doc comments' texts with their offsets.
struct Scanned {
    code: String,
    docs: Vec<(usize, String)>,
}

fn is_ident_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b >= 0x80
}

fn blank(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend(bytes.iter().map(|&b| if b == b'\n' { b'\n' } else { b' ' }));
}

/// The end (one past the closing quote) of the string whose contents start at `i`.
fn string_end(b: &[u8], mut i: usize) -> usize {
    while i < b.len() {
        match b[i] {
            b'\\' => i += 2,
            b'"' => return i + 1,
            _ => i += 1,
        }
    }
    b.len()
}

/// The end of the char literal at `i` (a `'`), or `None` for a lifetime or a label.
fn char_end(text: &str, i: usize) -> Option<usize> {
    let b = text.as_bytes();
    if b.get(i + 1) == Some(&b'\\') {
        // `'\''`, `'\\'`, `'\n'`, `'\u{7d}'`: the escaped char, then up to the quote
        return text.get(i + 3..)?.find('\'').map(|k| i + 3 + k + 1);
    }
    let c = text[i + 1..].chars().next()?;
    let after = i + 1 + c.len_utf8();
    (b.get(after) == Some(&b'\'')).then_some(after + 1)
}

/// The end of the raw string at `i` (its `r`, `br` or `cr`), or `None` if there is none here.
fn raw_string_end(b: &[u8], i: usize) -> Option<usize> {
    let r = if b[i] == b'r' { i } else { i + 1 };
    if b.get(r) != Some(&b'r') || (i > 0 && is_ident_byte(b[i - 1])) {
        return None;
    }
    let hashes = b[r + 1..].iter().take_while(|&&c| c == b'#').count();
    if b.get(r + 1 + hashes) != Some(&b'"') {
        return None; // an identifier (`return`, `r#type`)
    }
    let mut j = r + 2 + hashes;
    while j < b.len() {
        if b[j] == b'"'
            && b[j + 1..]
                .iter()
                .take(hashes)
                .filter(|&&c| c == b'#')
                .count()
                == hashes
        {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(b.len())
}

/// Blanks literals and comments ([`Scanned`]).
fn scan(text: &str) -> Scanned {
    let b = text.as_bytes();
    let mut code = Vec::with_capacity(b.len());
    let mut docs = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let end = if b[i..].starts_with(b"//") {
            let end = text[i..].find('\n').map_or(b.len(), |k| i + k);
            let doc = (b.get(i + 2) == Some(&b'/') && b.get(i + 3) != Some(&b'/'))
                || b.get(i + 2) == Some(&b'!');
            if doc {
                docs.push((i + 3, text[i + 3..end].to_string()));
            }
            end
        } else if b[i..].starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, i);
            while j < b.len() {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            let doc = (b.get(i + 2) == Some(&b'*') && !matches!(b.get(i + 3), Some(b'*' | b'/')))
                || b.get(i + 2) == Some(&b'!');
            if doc && j >= i + 5 {
                docs.push((i + 3, text[i + 3..j - 2].to_string()));
            }
            j
        } else if b[i] == b'"' {
            string_end(b, i + 1)
        } else if b[i] == b'\'' {
            match char_end(text, i) {
                Some(end) => end,
                None => {
                    code.push(b[i]);
                    i += 1;
                    continue;
                }
            }
        } else if let Some(end) = matches!(b[i], b'r' | b'b' | b'c')
            .then(|| raw_string_end(b, i))
            .flatten()
        {
            end
        } else {
            code.push(b[i]);
            i += 1;
            continue;
        };
        blank(&mut code, &b[i..end]);
        i = end;
    }
    Scanned {
        code: String::from_utf8(code).unwrap(),
        docs,
    }
}

// ---------------------------------------------------------------------------------------------
// Test code: the items under `#[cfg(test)]`, on blanked code

/// The index of the bracket that closes the one at `open` (`(`, `[` or `{`).
fn matching(b: &[u8], open: usize) -> usize {
    let (o, c) = match b[open] {
        b'(' => (b'(', b')'),
        b'[' => (b'[', b']'),
        _ => (b'{', b'}'),
    };
    let mut depth = 0usize;
    for (j, &x) in b.iter().enumerate().skip(open) {
        if x == o {
            depth += 1;
        } else if x == c {
            depth -= 1;
            if depth == 0 {
                return j;
            }
        }
    }
    b.len() - 1
}

fn skip_ws(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && b[i].is_ascii_whitespace() {
        i += 1;
    }
    i
}

/// The attribute at `i` (a `#`): its end (after the `]`), whether inner (`#![…]`), and its
/// text without whitespace.
fn attribute(code: &str, i: usize) -> Option<(usize, bool, String)> {
    let b = code.as_bytes();
    let mut j = skip_ws(b, i + 1);
    let inner = b.get(j) == Some(&b'!');
    if inner {
        j = skip_ws(b, j + 1);
    }
    if b.get(j) != Some(&b'[') {
        return None;
    }
    let close = matching(b, j);
    let body = code[j + 1..close].split_whitespace().collect();
    Some((close + 1, inner, body))
}

/// The end of the item (or statement, or field) that starts at `i`, after its attributes:
/// its `;`, its `,` in a list, or the brace that closes its body; `const`, `static`, `let`,
/// `type` and `use` go on past braces to their `;`.
fn item_end(code: &str, mut i: usize) -> usize {
    let b = code.as_bytes();
    loop {
        i = skip_ws(b, i);
        match (b.get(i) == Some(&b'#'))
            .then(|| attribute(code, i))
            .flatten()
        {
            Some((end, _, _)) => i = end,
            None => break,
        }
    }
    let start = i;
    let mut depth = 0usize;
    while i < b.len() {
        match b[i] {
            b'(' | b'[' => depth += 1,
            b')' | b']' | b'}' if depth == 0 => return i,
            b')' | b']' => depth -= 1,
            b';' | b',' if depth == 0 => return i + 1,
            b'{' if depth > 0 => i = matching(b, i),
            b'{' => {
                let close = matching(b, i);
                let words: Vec<&str> = code[start..i]
                    .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .filter(|w| !w.is_empty())
                    .collect();
                let first = words
                    .iter()
                    .find(|w| !matches!(**w, "pub" | "crate" | "super"));
                let to_semicolon = !words.contains(&"fn")
                    && first
                        .is_some_and(|w| matches!(*w, "const" | "static" | "let" | "type" | "use"));
                if !to_semicolon {
                    return close + 1;
                }
                i = close;
            }
            _ => {}
        }
        i += 1;
    }
    b.len()
}

/// The byte ranges of the test code in blanked `code`: each `#[cfg(test)]` with the item it is
/// on; all of it under an inner `#![cfg(test)]`.
fn test_code(code: &str) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find('#') {
        let at = from + k;
        from = at + 1;
        if let Some((end, inner, body)) = attribute(code, at)
            && body == "cfg(test)"
        {
            if inner {
                return std::iter::once(0..code.len()).collect();
            }
            let item = item_end(code, end);
            out.push(at..item);
            from = item;
        }
    }
    out
}

/// `text` read as [`scan`] does, its test code blanked too and its doc comments dropped.
fn non_test(text: &str) -> Scanned {
    let Scanned { code, mut docs } = scan(text);
    let tests = test_code(&code);
    let mut b = code.into_bytes();
    for r in &tests {
        let mut blanked = Vec::new();
        blank(&mut blanked, &b[r.clone()]);
        b[r.clone()].copy_from_slice(&blanked);
    }
    docs.retain(|(at, _)| !tests.iter().any(|r| r.contains(at)));
    Scanned {
        code: String::from_utf8(b).unwrap(),
        docs,
    }
}

// ---------------------------------------------------------------------------------------------
// Paths

/// A path as written, one per item of a group: `use super::{a::X, b as c}` gives
/// `super::a::X` and `super::b` (alias `c`), each at its item's offset.
#[derive(Debug, Clone, PartialEq)]
struct Written {
    at: usize,
    segs: Vec<String>,
    alias: Option<String>,
}

fn word(code: &str, i: usize) -> &str {
    let b = code.as_bytes();
    let len = b[i..].iter().take_while(|&&c| is_ident_byte(c)).count();
    &code[i..i + len]
}

/// Reads the rest of a path whose segments so far are `prefix`, from `j` (just after the last
/// segment), into `out`; returns where it ends.
fn path_tree(
    code: &str,
    mut j: usize,
    at: usize,
    mut prefix: Vec<String>,
    out: &mut Vec<Written>,
) -> usize {
    let b = code.as_bytes();
    while b[j..].starts_with(b"::") {
        let k = j + 2;
        match b.get(k) {
            Some(b'{') => {
                let mut i = k + 1;
                loop {
                    i = skip_ws(b, i);
                    match b.get(i) {
                        Some(b'}') | None => return i + 1,
                        Some(b',') => i += 1,
                        Some(b'*') => {
                            let mut segs = prefix.clone();
                            segs.push("*".into());
                            out.push(Written {
                                at: i,
                                segs,
                                alias: None,
                            });
                            i += 1;
                        }
                        Some(&c) if is_ident_byte(c) => {
                            let w = word(code, i);
                            let mut segs = prefix.clone();
                            segs.push(w.to_string());
                            i = path_tree(code, i + w.len(), i, segs, out);
                        }
                        Some(_) => i += 1,
                    }
                }
            }
            Some(b'*') => {
                prefix.push("*".into());
                j = k + 1;
                break;
            }
            Some(&c) if is_ident_byte(c) && !c.is_ascii_digit() => {
                let w = word(code, k);
                prefix.push(w.to_string());
                j = k + w.len();
            }
            _ => break,
        }
    }
    // `… as alias`
    let mut alias = None;
    let a = skip_ws(b, j);
    if a > j && b[a..].starts_with(b"as") && !b.get(a + 2).is_some_and(|&c| is_ident_byte(c)) {
        let s = skip_ws(b, a + 2);
        let w = word(code, s);
        if !w.is_empty() {
            alias = Some(w.to_string());
            j = s + w.len();
        }
    }
    if prefix.len() >= 2 {
        out.push(Written {
            at,
            segs: prefix,
            alias,
        });
    }
    j
}

/// Every path of two or more segments in blanked `code` (a segment after `::` or `.` does not
/// start one).
fn paths(code: &str) -> Vec<Written> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if !is_ident_byte(c) || c.is_ascii_digit() || (i > 0 && is_ident_byte(b[i - 1])) {
            i += 1;
            continue;
        }
        let w = word(code, i);
        let before = code[..i].trim_end();
        if before.ends_with("::") || (before.ends_with('.') && !before.ends_with("..")) {
            i += w.len();
            continue;
        }
        i = path_tree(code, i + w.len(), i, vec![w.to_string()], &mut out).max(i + w.len());
    }
    out
}

/// The targets of the intra-doc links of a doc comment's `text` (at `offset` in the file), as
/// paths: ``[`a::b`]``, `[a::b]`, ``[`x`](a::b)``, `[x]: a::b`; kinds (`fn@`) and `()`/`!`
/// are dropped, URLs are not links to code.
fn doc_links(offset: usize, text: &str) -> Vec<Written> {
    let mut targets: Vec<(usize, &str)> = Vec::new();
    let b = text.as_bytes();
    let mut i = 0;
    while let Some(k) = text[i..].find('[') {
        let open = i + k;
        i = open + 1;
        let Some(len) = text[open + 1..].find([']', '[']) else {
            break;
        };
        let close = open + 1 + len;
        if b[close] != b']' {
            continue;
        }
        match b.get(close + 1) {
            Some(b'(') => {
                if let Some(l) = text[close + 2..].find(')') {
                    targets.push((close + 2, &text[close + 2..close + 2 + l]));
                }
            }
            Some(b'[') => {}
            Some(b':') => targets.push((close + 2, &text[close + 2..])),
            _ => targets.push((open + 1, &text[open + 1..close])),
        }
        i = close + 1;
    }
    let mut out = Vec::new();
    for (at, target) in targets {
        let t = target.trim().trim_matches('`');
        let t = t.rsplit('@').next().unwrap();
        let t = t.split('#').next().unwrap();
        let t = t.trim_end_matches(['(', ')']).trim_end_matches('!');
        let pathlike = !t.is_empty()
            && t.chars()
                .all(|c| c.is_alphanumeric() || c == '_' || c == ':')
            && !t.starts_with(':');
        if pathlike {
            let mut p = paths(t);
            p.retain(|w| w.at == 0);
            out.extend(p.into_iter().map(|w| Written {
                at: offset + at,
                ..w
            }));
        }
    }
    out
}

/// The modules a file declares: `mod x;`, `pub mod x;`, `pub(crate) mod x;` (and inline
/// `mod x { … }`), in blanked non-test code.
fn declared_children(code: &str) -> BTreeSet<String> {
    let b = code.as_bytes();
    let mut out = BTreeSet::new();
    let mut from = 0;
    while let Some(k) = code[from..].find("mod") {
        let at = from + k;
        from = at + 3;
        let bounded = (at == 0 || !is_ident_byte(b[at - 1]))
            && b.get(at + 3).is_some_and(|c| c.is_ascii_whitespace());
        if bounded {
            let s = skip_ws(b, at + 3);
            let name = word(code, s);
            let after = skip_ws(b, s + name.len());
            if !name.is_empty() && matches!(b.get(after), Some(b';' | b'{')) {
                out.insert(name.to_string());
            }
        }
    }
    out
}

/// The ranges of the `pub use …;` statements (any `pub(…)` too) in blanked `code`.
fn pub_uses(code: &str) -> Vec<Range<usize>> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find("use") {
        let at = from + k;
        from = at + 3;
        let bounded = (at == 0 || !is_ident_byte(b[at - 1]))
            && b.get(at + 3).is_some_and(|c| c.is_ascii_whitespace());
        if !bounded {
            continue;
        }
        let mut before = code[..at].trim_end();
        if before.ends_with(')') {
            before = before[..before.rfind('(').unwrap_or(0)].trim_end();
        }
        let is_pub = before.ends_with("pub")
            && !before.as_bytes()[..before.len() - 3]
                .last()
                .is_some_and(|&c| is_ident_byte(c));
        if is_pub {
            let end = code[at..].find(';').map_or(code.len(), |e| at + e + 1);
            out.push(before.len() - 3..end);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The crate's files and their uses

/// How a use is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// a path in code
    Code,
    /// an intra-doc link
    Doc,
    /// a `mod.rs`'s own code naming an item it re-exports from a child
    Reexported,
}

/// One use in a file: the module path it resolves to, and its line.
#[derive(Debug, Clone)]
struct Use {
    target: Vec<String>,
    line: usize,
    kind: Kind,
    /// a re-export of one of the file's own children (the module's surface)
    surface: bool,
}

/// A source file: its path under `src`, its module path (`study/learn.rs` is `study::learn`,
/// `study/mod.rs` is `study`, `lib.rs` the root), and its uses.
struct SourceFile {
    rel: String,
    module: Vec<String>,
    uses: Vec<Use>,
}

fn module_of(rel: &str) -> Vec<String> {
    let mut segs: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(String::from)
        .collect();
    if matches!(segs.last().map(String::as_str), Some("mod" | "lib")) {
        segs.pop();
    }
    segs
}

/// The module path `segs` names when written in the file of module `module` that declares
/// `children`; `None` for a path into another crate or a local item.
fn resolve(segs: &[String], module: &[String], children: &BTreeSet<String>) -> Option<Vec<String>> {
    let mut abs: Vec<String> = match segs[0].as_str() {
        "crate" => segs[1..].to_vec(),
        "self" => [module, &segs[1..]].concat(),
        "super" => {
            let ups = segs.iter().take_while(|s| *s == "super").count();
            if ups > module.len() {
                return None;
            }
            [&module[..module.len() - ups], &segs[ups..]].concat()
        }
        name if children.contains(name) => [module, segs].concat(),
        _ => return None,
    };
    while matches!(abs.last().map(String::as_str), Some("self" | "*")) {
        abs.pop();
    }
    Some(abs)
}

/// The file of the deepest module of `files` that `target` is in or names an item of.
fn file_of<'a>(target: &[String], files: &'a BTreeMap<Vec<String>, String>) -> &'a str {
    (0..=target.len())
        .rev()
        .find_map(|n| files.get(&target[..n]))
        .map(String::as_str)
        .unwrap_or("lib.rs")
}

fn line_at(text: &str, at: usize) -> usize {
    text[..at].matches('\n').count() + 1
}

/// The uses in `text`, the file of module `module`.
fn uses_of(text: &str, module: &[String]) -> Vec<Use> {
    let Scanned { code, docs } = non_test(text);
    let children = declared_children(&code);
    let surface_ranges = pub_uses(&code);
    let mut out = Vec::new();
    let mut reexported: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let in_surface = |at: usize| surface_ranges.iter().any(|r| r.contains(&at));
    for w in paths(&code) {
        let Some(target) = resolve(&w.segs, module, &children) else {
            continue;
        };
        let own_child = target.len() > module.len()
            && target[..module.len()] == *module
            && children.contains(&target[module.len()]);
        let surface = own_child && in_surface(w.at);
        if surface {
            let name = w.alias.clone().or_else(|| {
                let last = w.segs.last().unwrap();
                (!matches!(last.as_str(), "*" | "self")).then(|| last.clone())
            });
            if let Some(name) = name {
                reexported.insert(name, target.clone());
            }
        }
        out.push(Use {
            target,
            line: line_at(text, w.at),
            kind: Kind::Code,
            surface,
        });
    }
    for (at, doc) in &docs {
        for w in doc_links(*at, doc) {
            if let Some(target) = resolve(&w.segs, module, &children) {
                out.push(Use {
                    target,
                    line: line_at(text, w.at),
                    kind: Kind::Doc,
                    surface: false,
                });
            }
        }
    }
    // the mod.rs's own code naming what it re-exports
    let b = code.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if !is_ident_byte(b[i]) || (i > 0 && is_ident_byte(b[i - 1])) {
            i += 1;
            continue;
        }
        let w = word(&code, i);
        let before = code[..i].trim_end();
        // not a path's later segment, a field or method, or the child's `mod` declaration
        let declared = before
            .strip_suffix("mod")
            .is_some_and(|m| !m.ends_with(|c: char| c.is_alphanumeric() || c == '_'));
        if let Some(target) = reexported.get(w)
            && !in_surface(i)
            && !before.ends_with("::")
            && !before.ends_with('.')
            && !declared
        {
            out.push(Use {
                target: target.clone(),
                line: line_at(text, i),
                kind: Kind::Reexported,
                surface: false,
            });
        }
        i += w.len();
    }
    out
}

/// Every source file of `src` but `tests.rs` files, with its uses.
fn crate_files() -> Vec<SourceFile> {
    fn walk(dir: &Path, src: &Path, out: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, src, out);
            } else if path.extension().is_some_and(|e| e == "rs")
                && path.file_name().is_some_and(|n| n != "tests.rs")
            {
                let rel = path
                    .strip_prefix(src)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push(rel);
            }
        }
    }
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut rels = Vec::new();
    walk(&src, &src, &mut rels);
    rels.sort();
    rels.into_iter()
        .map(|rel| {
            let text = std::fs::read_to_string(src.join(&rel)).unwrap();
            let module = module_of(&rel);
            let uses = uses_of(&text, &module);
            SourceFile { rel, module, uses }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Circles

/// Every elementary circle of the graph `edges`, each once, starting at its least node.
fn circles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    let mut nodes: BTreeSet<&String> = edges.keys().collect();
    nodes.extend(edges.values().flatten());
    let nodes: Vec<&String> = nodes.into_iter().collect();
    let index = |n: &String| nodes.iter().position(|m| *m == n).unwrap();
    let adj: Vec<Vec<usize>> = nodes
        .iter()
        .map(|n| {
            edges
                .get(*n)
                .map_or(Vec::new(), |t| t.iter().map(index).collect())
        })
        .collect();
    fn walk(
        s: usize,
        v: usize,
        adj: &[Vec<usize>],
        path: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
    ) {
        for &w in &adj[v] {
            if w == s {
                out.push(path.clone());
            } else if w > s && !path.contains(&w) {
                path.push(w);
                walk(s, w, adj, path, out);
                path.pop();
            }
        }
    }
    let mut found = Vec::new();
    for s in 0..nodes.len() {
        walk(s, s, &adj, &mut vec![s], &mut found);
    }
    found.sort_by_key(|c| c.len());
    found
        .into_iter()
        .map(|c| c.iter().map(|&k| nodes[k].clone()).collect())
        .collect()
}

/// The node of directory module `dir` (module path) that the file of module `m` is in: the
/// `mod.rs`, a child file `x.rs`, or a child directory `x/` (all its files); `None` outside.
fn node(dir: &[String], m: &[String], files: &BTreeMap<Vec<String>, String>) -> Option<String> {
    if m.len() < dir.len() || m[..dir.len()] != *dir {
        return None;
    }
    let base = dir.join("/");
    Some(match m.get(dir.len()) {
        None => format!("{base}/mod.rs"),
        Some(child) => {
            let mut c = dir.to_vec();
            c.push(child.clone());
            if files.get(&c).is_some_and(|f| f.ends_with("mod.rs")) {
                format!("{base}/{child}/")
            } else {
                format!("{base}/{child}.rs")
            }
        }
    })
}

/// The edges of each directory module's graph, with the lines that make them:
/// `(dir, from, to) → [(file, line, kind)]`.
type Edges = BTreeMap<(String, String, String), Vec<(String, usize, Kind)>>;

fn directory_edges(all: &[SourceFile]) -> Edges {
    let files: BTreeMap<Vec<String>, String> = all
        .iter()
        .map(|f| (f.module.clone(), f.rel.clone()))
        .collect();
    let dirs: Vec<&Vec<String>> = all
        .iter()
        .filter(|f| f.rel.ends_with("/mod.rs"))
        .map(|f| &f.module)
        .collect();
    let mut edges = Edges::new();
    for f in all {
        for u in f.uses.iter().filter(|u| !u.surface) {
            let to = file_of(&u.target, &files);
            if to == f.rel {
                continue;
            }
            let to_module = module_of(to);
            for dir in &dirs {
                if let (Some(a), Some(b)) =
                    (node(dir, &f.module, &files), node(dir, &to_module, &files))
                    && a != b
                {
                    edges.entry((dir.join("/"), a, b)).or_default().push((
                        f.rel.clone(),
                        u.line,
                        u.kind,
                    ));
                }
            }
        }
    }
    edges
}

/// The lines that make an edge, `a.rs:12, 40 (doc); a/b.rs:3 (re-exported name)`.
fn witnesses(lines: &[(String, usize, Kind)]) -> String {
    let mut by_file: BTreeMap<&str, BTreeSet<(usize, Kind)>> = BTreeMap::new();
    for (f, l, k) in lines {
        by_file.entry(f).or_default().insert((*l, *k));
    }
    by_file
        .iter()
        .map(|(f, ls)| {
            let ls: Vec<String> = ls
                .iter()
                .map(|(l, k)| match k {
                    Kind::Code => format!("{l}"),
                    Kind::Doc => format!("{l} (doc)"),
                    Kind::Reexported => format!("{l} (re-exported name)"),
                })
                .collect();
            format!("{f}:{}", ls.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

// ---------------------------------------------------------------------------------------------
// The tests of the reader itself

#[test]
fn the_scanner_blanks_literals_and_comments() {
    let text = "let a = \"}{\\\"}\"; // }\n\
                let b = '}'; let c = '\\''; let d = '\\u{7d}'; fn f<'a>(x: &'a str) {}\n\
                /* { /* } */ { */ let e = r#\"}\"#; let g = br\"{\"; let h = b'{';\n\
                /// doc {\n\
                //! inner doc\n\
                //// not doc\n\
                let r#type = 1; let return_ = 2;\n";
    let s = scan(text);
    assert_eq!(s.code.len(), text.len());
    assert_eq!(s.code.matches('\n').count(), text.matches('\n').count());
    // only the braces of code are left: `f`'s body
    assert_eq!(s.code.matches(['{', '}']).collect::<String>(), "{}");
    assert!(s.code.contains("fn f<'a>(x: &'a str)"));
    assert!(s.code.contains("let r#type = 1; let return_ = 2;"));
    let docs: Vec<&str> = s.docs.iter().map(|(_, d)| d.as_str()).collect();
    assert_eq!(docs, [" doc {", " inner doc"]);
    assert_eq!(&text[s.docs[0].0..s.docs[0].0 + 6], " doc {");
    // a string that never ends, a lone quote: no panic
    scan("\"abc");
    scan("'");
    scan("r#\"x");
}

#[test]
fn test_code_is_skipped_to_its_matching_brace_or_its_item() {
    let text = "use crate::a::X;\n\
                #[cfg(test)]\n\
                mod tests {\n    use crate::b::Y;\n    const S: &str = \"}\";\n    // }\n    \
                fn t() { let c = '}'; let r = r#\"}\"#; crate::c::f(); }\n}\n\
                fn after() { crate::d::g(); }\n\
                #[cfg(test)]\nmod more;\n\
                #[cfg(test)] #[allow(dead_code)]\nconst K: [u8; 2] = [1, 2];\n\
                #[cfg(test)]\nfn helper() -> crate::e::Z { crate::e::Z {} }\n\
                #[cfg(test)]\nuse crate::f::W;\n\
                #[cfg(test)]\nconst L: crate::g::S = crate::g::S { a: 1 };\n\
                #[cfg(not(test))]\nfn kept() { crate::h::k() }\n\
                struct S { #[cfg(test)] x: crate::i::T, y: crate::j::U }\n";
    let s = non_test(text);
    let firsts: Vec<String> = paths(&s.code)
        .into_iter()
        .map(|w| w.segs[1].clone())
        .collect();
    assert_eq!(firsts, ["a", "d", "h", "j"]);
    assert!(!s.code.contains("mod more"));
    assert_eq!(
        non_test("#![cfg(test)]\nuse crate::a::X;\n").code.trim(),
        ""
    );
}

#[test]
fn the_parser_reads_paths_grouped_imports_and_doc_links() {
    let text = "use crate::lti::{Tf, logspace};\n\
                use crate::{delay, sim::{self, SimOptions}, ff::{Method, design}};\n\
                use crate::{\n    plants::{Plant, from_spec as spec},\n    traj,\n};\n\
                /// See [`crate::study`], [the fit](super::fit::run), [`Tf`], <https://x.y/z>.\n\
                /// [`refine`](fn@super::refine::refine()) [`a`](crate::a#section) [b][c]\n\
                /// [d]: crate::d\n\
                // [`crate::not_a_doc`]\n\
                fn f() -> crate::Error { my_crate::poly::x(); x.sim::<T>(); pub(crate) fn g() {} }\n\
                const S: &str = \"crate::in_a_string\";\n";
    let s = non_test(text);
    let code: Vec<String> = paths(&s.code).iter().map(|w| w.segs.join("::")).collect();
    assert_eq!(
        code,
        [
            "crate::lti::Tf",
            "crate::lti::logspace",
            "crate::delay",
            "crate::sim::self",
            "crate::sim::SimOptions",
            "crate::ff::Method",
            "crate::ff::design",
            "crate::plants::Plant",
            "crate::plants::from_spec",
            "crate::traj",
            "crate::Error",
            "my_crate::poly::x",
        ]
    );
    let aliased: Vec<_> = paths(&s.code).into_iter().filter_map(|w| w.alias).collect();
    assert_eq!(aliased, ["spec"]);
    let docs: Vec<String> = s
        .docs
        .iter()
        .flat_map(|(at, d)| doc_links(*at, d))
        .map(|w| w.segs.join("::"))
        .collect();
    assert_eq!(
        docs,
        [
            "crate::study",
            "super::fit::run",
            "super::refine::refine",
            "crate::a",
            "crate::d"
        ]
    );
}

#[test]
fn paths_resolve_to_modules() {
    let s = |p: &str| p.split("::").map(String::from).collect::<Vec<_>>();
    let kids: BTreeSet<String> = ["pptc".to_string()].into();
    let none = BTreeSet::new();
    let learn = s("study::learn");
    assert_eq!(
        resolve(&s("super::request::X"), &learn, &none),
        Some(s("study::request::X"))
    );
    assert_eq!(
        resolve(&s("super::Skipped"), &learn, &none),
        Some(s("study::Skipped"))
    );
    assert_eq!(
        resolve(&s("super::super::ff"), &s("study::report::ch2"), &none),
        Some(s("study::ff"))
    );
    assert_eq!(resolve(&s("super::X"), &s("ff"), &kids), Some(s("X")));
    assert_eq!(
        resolve(&s("self::pptc::Kind"), &s("ff"), &kids),
        Some(s("ff::pptc::Kind"))
    );
    assert_eq!(
        resolve(&s("pptc::design"), &s("ff"), &kids),
        Some(s("ff::pptc::design"))
    );
    assert_eq!(resolve(&s("pptc::design"), &s("ff::modal"), &none), None);
    assert_eq!(resolve(&s("nalgebra::DMatrix"), &s("ff"), &kids), None);
    assert_eq!(
        resolve(&s("super::refine::self"), &s("ff::lifted"), &none),
        Some(s("ff::refine"))
    );
    let files: BTreeMap<Vec<String>, String> = [
        (s("study"), "study/mod.rs".to_string()),
        (s("study::request"), "study/request.rs".to_string()),
    ]
    .into();
    assert_eq!(file_of(&s("study::request::X"), &files), "study/request.rs");
    assert_eq!(file_of(&s("study::Skipped"), &files), "study/mod.rs");
    assert_eq!(file_of(&s("Error"), &files), "lib.rs");
}

#[test]
fn reexports_are_surface_unless_the_mod_rs_names_them() {
    let text = "pub mod tf;\nmod file;\npub mod ss;\n\
                pub use tf::{Tf, tf_helper};\npub(crate) use file::{Parsed as P};\npub use ss::Ss;\n\
                pub use crate::poly::Poly;\n\
                fn f(x: &Tf) -> P { x.tf_helper(); Self::Ss(); file::read() }\n\
                pub mod sweep;\npub use sweep::sweep;\n";
    let uses = uses_of(text, &["lti".to_string()]);
    let got: Vec<(String, usize, Kind, bool)> = uses
        .iter()
        .map(|u| (u.target.join("::"), u.line, u.kind, u.surface))
        .collect();
    assert_eq!(
        got,
        [
            ("lti::tf::Tf".to_string(), 4, Kind::Code, true),
            ("lti::tf::tf_helper".to_string(), 4, Kind::Code, true),
            ("lti::file::Parsed".to_string(), 5, Kind::Code, true),
            ("lti::ss::Ss".to_string(), 6, Kind::Code, true),
            ("poly::Poly".to_string(), 7, Kind::Code, false),
            ("lti::file::read".to_string(), 8, Kind::Code, false),
            ("lti::sweep::sweep".to_string(), 10, Kind::Code, true),
            ("lti::tf::Tf".to_string(), 8, Kind::Reexported, false),
            ("lti::file::Parsed".to_string(), 8, Kind::Reexported, false),
        ]
    );
}

#[test]
fn every_circle_is_found_once() {
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b", "c"]),
        ("b", vec!["a", "c"]),
        ("c", vec!["a"]),
        ("d", vec!["d2"]),
        ("d2", vec![]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    let found: Vec<String> = circles(&g).iter().map(|c| c.join(" ")).collect();
    assert_eq!(found, ["a b", "a c", "a b c"]);
}

// ---------------------------------------------------------------------------------------------
// The checks

#[test]
fn every_top_level_module_has_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if name == "lib" || !(path.is_dir() || path.extension().is_some_and(|e| e == "rs")) {
            continue;
        }
        assert!(
            LAYERS.contains(&name.as_str()),
            "src/{name} is not in LAYERS: its imports would go unchecked"
        );
    }
}

#[test]
fn modules_import_only_lower_layers() {
    let all = crate_files();
    let mut uses: BTreeMap<&str, Vec<(String, &str)>> = BTreeMap::new();
    for (rank, m) in LAYERS.iter().enumerate() {
        for f in all
            .iter()
            .filter(|f| f.module.first().is_some_and(|s| s == m))
        {
            for (other_rank, other) in LAYERS.iter().enumerate() {
                let first = f
                    .uses
                    .iter()
                    .filter(|u| u.target.first().is_some_and(|s| s == other))
                    .map(|u| u.line)
                    .min();
                if let (true, Some(line)) = (other_rank > rank, first) {
                    uses.entry(m)
                        .or_default()
                        .push((format!("src/{}:{line}", f.rel), other));
                }
            }
        }
    }
    assert!(
        uses.is_empty(),
        "modules importing a layer above them: {uses:?}"
    );
}

#[test]
fn no_circle_between_the_files_of_a_module() {
    let all = crate_files();
    let edges = directory_edges(&all);
    let mut graphs: BTreeMap<&str, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (dir, a, b) in edges.keys() {
        graphs
            .entry(dir)
            .or_default()
            .entry(a.clone())
            .or_default()
            .insert(b.clone());
    }
    // each circle on one line, then each edge on a circle once, with the lines that make it
    let mut found = Vec::new();
    let mut on_circles = BTreeSet::new();
    for (dir, graph) in &graphs {
        for c in circles(graph) {
            for k in 0..c.len() {
                on_circles.insert((dir.to_string(), c[k].clone(), c[(k + 1) % c.len()].clone()));
            }
            found.push(format!("  {} -> {}", c.join(" -> "), c[0]));
        }
    }
    let lines: Vec<String> = on_circles
        .iter()
        .map(|e| format!("  {} -> {}: {}", e.1, e.2, witnesses(&edges[e])))
        .collect();
    assert!(
        found.is_empty(),
        "{} circles between the files of a module:\n{}\nthe {} edges on the circles, with the \
         lines that make them:\n{}",
        found.len(),
        found.join("\n"),
        lines.len(),
        lines.join("\n")
    );
}

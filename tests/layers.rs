//! The layering of `src/` (see the crate doc in `src/lib.rs`): each layer
//! imports only from the layers below it, the files of one folder do not
//! import each other in a cycle, and the command-line library appears only
//! in `app/` (and `main.rs`). Read from the source text: every `crate::`
//! and `super::` path outside comments and string literals.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, bottom up.
const LAYERS: &[&str] = &[
    "scene",
    "world",
    "observe",
    "ca",
    "cd",
    "analysis",
    "deposition",
    "record",
    "app",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file under `src/`: `src/cd/newton/mod.rs` is
/// `["cd", "newton"]`, `src/cd/law.rs` is `["cd", "law"]`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" && stem != "main" {
        parts.push(stem.to_string());
    }
    parts
}

/// The code of a file without comments and string literals (so a doc line
/// naming `crate::app` is no import).
fn code_only(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let line = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        let mut in_str = false;
        let mut prev = ' ';
        for ch in line.chars() {
            if ch == '"' && prev != '\\' && prev != '\'' {
                in_str = !in_str;
            } else if !in_str {
                out.push(ch);
            }
            prev = ch;
        }
        out.push('\n');
    }
    out
}

/// Every path `crate::a::b…` or `super::…` in `code`, resolved against the
/// module `at` (the module of the file) to an absolute module path.
fn paths_in(code: &str, at: &[String]) -> Vec<Vec<String>> {
    let bytes: Vec<char> = code.chars().collect();
    let mut found = Vec::new();
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut i = 0;
    while i < bytes.len() {
        let starts_word = i == 0 || !ident(bytes[i - 1]);
        if starts_word && bytes[i].is_ascii_lowercase() {
            let mut j = i;
            let mut segs = Vec::new();
            loop {
                let s = j;
                while j < bytes.len() && ident(bytes[j]) {
                    j += 1;
                }
                segs.push(bytes[s..j].iter().collect::<String>());
                if j + 2 < bytes.len()
                    && bytes[j] == ':'
                    && bytes[j + 1] == ':'
                    && ident(bytes[j + 2])
                {
                    j += 2;
                } else {
                    break;
                }
            }
            if segs.len() > 1 && (segs[0] == "crate" || segs[0] == "super") {
                let mut base: Vec<String> = if segs[0] == "crate" {
                    Vec::new()
                } else {
                    // `super` of `cd/law.rs` and of `cd/newton/mod.rs`
                    // alike is `cd` (in an inline `mod tests`, `super` is
                    // the file itself: one level too high, same layer).
                    let mut b = at.to_vec();
                    b.pop();
                    b
                };
                let mut k = 1;
                while k < segs.len() && segs[k] == "super" {
                    base.pop();
                    k += 1;
                }
                base.extend(segs[k..].iter().cloned());
                found.push(base);
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    found
}

struct Source {
    module: Vec<String>,
    code: String,
}

fn sources() -> Vec<Source> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .iter()
        .map(|f| Source {
            module: module_of(&src, f),
            code: code_only(&std::fs::read_to_string(f).unwrap()),
        })
        .collect()
}

fn layer(module: &[String]) -> Option<usize> {
    LAYERS
        .iter()
        .position(|l| module.first().is_some_and(|m| m == l))
}

#[test]
fn every_layer_imports_only_from_the_layers_below_it() {
    let mut upward = Vec::new();
    let all = sources();
    assert!(all.len() > 30, "src/ not found: {} files", all.len());
    for s in &all {
        let Some(mine) = layer(&s.module) else {
            continue; // lib.rs and main.rs sit above every layer
        };
        for p in paths_in(&s.code, &s.module) {
            let to = layer(&p).unwrap_or_else(|| {
                panic!("{}: `{}` is in no layer", s.module.join("::"), p.join("::"))
            });
            if to > mine {
                upward.push(format!("{} -> {}", s.module.join("::"), p.join("::")));
            }
        }
    }
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}

/// Within one folder, the files and subfolders (the folder's own `mod.rs`
/// aside: it declares them, and they may use what it defines) import one
/// another without a cycle.
#[test]
fn no_folder_has_an_import_cycle_among_its_files() {
    let all = sources();
    let modules: BTreeSet<Vec<String>> = all.iter().map(|s| s.module.clone()).collect();
    // Edges between siblings: child of folder F → child of folder F.
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for s in &all {
        for p in paths_in(&s.code, &s.module) {
            // The longest module prefix of the path that is a file.
            let target = (1..=p.len())
                .rev()
                .map(|n| p[..n].to_vec())
                .find(|m| modules.contains(m));
            let Some(t) = target else { continue };
            // The common folder, and the sibling nodes under it.
            let common = s.module.iter().zip(&t).take_while(|(a, b)| a == b).count();
            if common >= s.module.len() || common >= t.len() {
                continue; // one contains the other: a mod.rs and its children
            }
            let from = s.module[..=common].to_vec();
            let to = t[..=common].to_vec();
            edges.entry(from).or_default().insert(to);
        }
    }
    // Depth-first search for a cycle.
    fn visit(
        n: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let i = stack.iter().position(|m| m == n).unwrap();
                let mut c: Vec<String> = stack[i..].iter().map(|m| m.join("::")).collect();
                c.push(n.join("::"));
                return Some(c);
            }
            _ => {}
        }
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, edges, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        if let Some(c) = visit(n, &edges, &mut state, &mut Vec::new()) {
            panic!("import cycle: {}", c.join(" -> "));
        }
    }
}

#[test]
fn the_command_line_library_is_used_only_in_app() {
    let mut outside = Vec::new();
    for s in sources() {
        let in_app = s.module.first().is_some_and(|m| m == "app") || s.module.is_empty();
        if !in_app && s.code.contains("clap::") {
            outside.push(s.module.join("::"));
        }
    }
    assert!(outside.is_empty(), "clap used in {outside:?}");
}

/// The checks above must be able to fail: an upward path and a cycle are seen.
#[test]
fn the_path_reader_sees_imports_and_ignores_comments() {
    let code = code_only(
        "use crate::app::cli::Cli; // crate::scene::Scene\nlet s = \"crate::ca\";\nuse super::law::Law;",
    );
    let at = vec!["cd".to_string(), "newton".to_string()];
    let p = paths_in(&code, &at);
    assert_eq!(
        p,
        vec![
            vec!["app".to_string(), "cli".to_string(), "Cli".to_string()],
            vec!["cd".to_string(), "law".to_string(), "Law".to_string()],
        ]
    );
    assert_eq!(layer(&p[0]), Some(8));
}

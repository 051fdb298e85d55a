//! The workspace's shape (issue 22): no import cycle between the modules of any crate, the CLI
//! included. A module is a top-level file or folder of a crate's `src/`; it depends on another
//! when its code (comments and `#[cfg(test)]` modules left out) names `crate::other`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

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

/// The code of a file without its comments and its test module.
fn code(text: &str) -> String {
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    body.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The first path segments after `crate::` (also inside `crate::{a, b::c}`).
fn crate_refs(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for part in group[..end].split(',') {
                out.insert(ident(part.trim()));
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out
}

fn cycle_in(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == n) {
            let mut c = stack[i..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        stack.push(n.to_string());
        for d in &g[n] {
            if let Some(c) = visit(d, g, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in graph.keys() {
        if let Some(c) = visit(n, graph, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn no_crate_has_an_import_cycle_between_its_modules() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates");
    let mut checked = 0;
    for c in std::fs::read_dir(&crates).unwrap() {
        let src = c.unwrap().path().join("src");
        if !src.is_dir() {
            continue;
        }
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        let module_of = |p: &Path| -> String {
            let rel = p.strip_prefix(&src).unwrap();
            let first = rel
                .components()
                .next()
                .unwrap()
                .as_os_str()
                .to_string_lossy();
            first.trim_end_matches(".rs").to_string()
        };
        for f in &files {
            let m = module_of(f);
            if m == "lib" || m == "main" {
                continue;
            }
            let refs = crate_refs(&code(&std::fs::read_to_string(f).unwrap()));
            graph.entry(m).or_default().extend(refs);
        }
        let modules: BTreeSet<String> = graph.keys().cloned().collect();
        for (m, deps) in graph.iter_mut() {
            deps.retain(|d| modules.contains(d) && d != m);
        }
        if let Some(c) = cycle_in(&graph) {
            panic!("{}: import cycle {}", src.display(), c.join(" -> "));
        }
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} crates found");
}

/// The checker can fail: a made-up pair of modules that name each other is a cycle.
#[test]
fn the_cycle_check_finds_a_cycle() {
    let mut g = BTreeMap::new();
    g.insert(
        "a".to_string(),
        crate_refs(&code("use crate::{b::X, c};\n// crate::d\n")),
    );
    g.insert("b".to_string(), crate_refs("let x = crate::a::f();"));
    g.insert("c".to_string(), BTreeSet::new());
    for deps in g.values_mut() {
        deps.retain(|d| ["a", "b", "c"].contains(&d.as_str()));
    }
    assert_eq!(g["a"], ["b", "c"].iter().map(|s| s.to_string()).collect());
    assert_eq!(cycle_in(&g).unwrap(), ["a", "b", "a"]);
    g.get_mut("b").unwrap().clear();
    assert!(cycle_in(&g).is_none());
}

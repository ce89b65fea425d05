//! The crate's modules form no import cycles, and the actor runtime has no unsafe code.
//!
//! A module here is a top-level module of `src/` (its submodules count as itself), except the
//! command line, whose submodules are told apart. A module depends on another when its code
//! (not its tests) names `crate::other` (or `super::sibling` inside `cli/`).
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn module_of(file: &Path) -> String {
    let rel = file.strip_prefix("src").unwrap();
    let parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    match parts.as_slice() {
        [one] => one.clone(),
        [cli, sub, ..] if cli == "cli" && sub != "mod" => format!("cli::{sub}"),
        [top, ..] => top.clone(),
        [] => unreachable!(),
    }
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") && !p.ends_with("test.rs") {
            out.push(p);
        }
    }
}

#[test]
fn the_modules_form_no_cycle() {
    let mut files = Vec::new();
    sources(Path::new("src"), &mut files);
    let modules: BTreeSet<String> = files.iter().map(|f| module_of(f)).collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let from = module_of(file);
        let text = std::fs::read_to_string(file).unwrap();
        // Tests may use anything: only the code counts.
        let text = match text.find("#[cfg(test)]\nmod test {") {
            Some(at) => text[..at].to_string(),
            None => text,
        };
        // Nor do comments (a doc link is no import).
        let text: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        for (i, _) in text.match_indices("crate::") {
            let name: String = text[i + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let to = if name == "cli" {
                continue;
            } else {
                name
            };
            if modules.contains(&to) && to != from && !from.starts_with(&format!("{to}::")) {
                edges.entry(from.clone()).or_default().insert(to);
            }
        }
        if let Some(cli_sub) = from.strip_prefix("cli::") {
            for (i, _) in text.match_indices("super::") {
                let name: String = text[i + 7..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let to = format!("cli::{name}");
                if modules.contains(&to) && name != cli_sub {
                    edges.entry(from.clone()).or_default().insert(to);
                }
            }
        }
    }
    // Depth-first search for a back edge.
    fn visit(
        m: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == m) {
            let mut cycle = path[at..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if done.contains(m) {
            return None;
        }
        path.push(m.to_string());
        for next in edges.get(m).into_iter().flatten() {
            if let Some(cycle) = visit(next, edges, path, done) {
                return Some(cycle);
            }
        }
        path.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in &modules {
        if let Some(cycle) = visit(m, &edges, &mut Vec::new(), &mut done) {
            panic!("an import cycle: {}", cycle.join(" -> "));
        }
    }
}

#[test]
fn the_actor_runtime_forbids_unsafe_code() {
    let lib = std::fs::read_to_string("actors/src/lib.rs").unwrap();
    assert!(lib.contains("#![forbid(unsafe_code)]"));
}

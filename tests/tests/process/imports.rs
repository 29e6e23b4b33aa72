//! No import circle between files: in every crate of the workspace, the
//! `crate::`, `super::` and `self::` paths of each file's non-test code,
//! resolved to the files that define them, form no cycle. A module and the
//! files it declares below itself (`mod.rs` and its children) are one unit:
//! a parent re-exporting its children and the children using the parent's
//! types is how one concept is split into files, not a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Module path (e.g. ["discovery", "branches"]) of every `.rs` file below `src`.
fn modules(src: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(src).unwrap();
            let mut segs: Vec<String> = rel
                .iter()
                .map(|s| s.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            let last = segs.last().cloned().unwrap();
            if last == "mod" || (segs.len() == 1 && (last == "lib" || last == "main")) {
                segs.pop();
            }
            // Test modules and binaries are not the crate's module tree.
            if segs.last().is_some_and(|s| s == "tests") || segs.first().is_some_and(|s| s == "bin")
            {
                continue;
            }
            out.insert(segs, p);
        }
    }
    out
}

/// The code of a file up to its first `#[cfg(test)]`, without comments.
fn code(p: &Path) -> String {
    let text = fs::read_to_string(p).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let l = line.split("//").next().unwrap_or("");
        out.push_str(l);
        out.push('\n');
    }
    out
}

/// Every `crate::a::b`, `super::a`, `self::a` path in `code`, made absolute
/// for a file at module path `at`.
fn paths(code: &str, at: &[String]) -> Vec<Vec<String>> {
    let bytes: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut braced: Vec<Vec<String>> = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let start_ok = i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_');
        if !start_ok || !bytes[i].is_ascii_lowercase() {
            i += 1;
            continue;
        }
        let mut j = i;
        let mut segs: Vec<String> = Vec::new();
        loop {
            let s = j;
            while j < bytes.len() && (bytes[j].is_alphanumeric() || bytes[j] == '_') {
                j += 1;
            }
            segs.push(bytes[s..j].iter().collect());
            if j + 2 < bytes.len() && bytes[j] == ':' && bytes[j + 1] == ':' {
                let k = j + 2;
                if k < bytes.len() && (bytes[k].is_alphabetic() || bytes[k] == '_') {
                    j = k;
                    continue;
                }
                // `a::{b, c}`: each of b, c.
                if k < bytes.len() && bytes[k] == '{' {
                    let end = bytes[k..]
                        .iter()
                        .position(|&c| c == '}')
                        .map_or(bytes.len(), |e| k + e);
                    let inner: String = bytes[k + 1..end].iter().collect();
                    for part in inner.split(',') {
                        let name: String = part
                            .trim()
                            .chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_')
                            .collect();
                        if !name.is_empty() {
                            let mut p = segs.clone();
                            p.push(name);
                            braced.push(p);
                        }
                    }
                }
            }
            break;
        }
        if segs.len() > 1 {
            if let Some(p) = resolve(&segs, at) {
                out.push(p);
            }
        }
        i = j.max(i + 1);
    }
    out.extend(braced.iter().filter_map(|p| resolve(p, at)));
    out
}

/// `segs` made absolute from module path `at`; None unless it starts with
/// `crate`, `super` or `self`.
fn resolve(segs: &[String], at: &[String]) -> Option<Vec<String>> {
    match segs.first().map(String::as_str) {
        Some("crate") => Some(segs[1..].to_vec()),
        Some("super") => {
            let mut base = at.to_vec();
            let mut k = 0;
            while k < segs.len() && segs[k] == "super" {
                base.pop();
                k += 1;
            }
            base.extend_from_slice(&segs[k..]);
            Some(base)
        }
        Some("self") => {
            let mut base = at.to_vec();
            base.extend_from_slice(&segs[1..]);
            Some(base)
        }
        _ => None,
    }
}

/// The longest module path in `mods` that `p` starts with.
fn owner<'a>(mods: &'a BTreeMap<Vec<String>, PathBuf>, p: &[String]) -> Option<&'a Vec<String>> {
    (0..=p.len())
        .rev()
        .find_map(|k| mods.get_key_value(&p[..k]).map(|(k, _)| k))
}

fn related(a: &[String], b: &[String]) -> bool {
    a.starts_with(b) || b.starts_with(a)
}

/// A cycle in the file graph of one crate, if any, as its files.
fn cycle(src: &Path) -> Option<Vec<PathBuf>> {
    let mods = modules(src);
    let mut edges: BTreeMap<&Vec<String>, BTreeSet<&Vec<String>>> = BTreeMap::new();
    for (m, file) in &mods {
        // `super` of a file module is its parent; of a mod.rs it is too,
        // since the module path of a mod.rs is its folder.
        for p in paths(&code(file), m) {
            if let Some(to) = owner(&mods, &p) {
                if !related(m, to) {
                    edges.entry(m).or_default().insert(to);
                }
            }
        }
    }
    // Depth-first search for a back edge.
    fn visit<'a>(
        n: &'a Vec<String>,
        edges: &BTreeMap<&'a Vec<String>, BTreeSet<&'a Vec<String>>>,
        state: &mut BTreeMap<&'a Vec<String>, u8>,
        path: &mut Vec<&'a Vec<String>>,
    ) -> Option<Vec<&'a Vec<String>>> {
        state.insert(n, 1);
        path.push(n);
        for &to in edges.get(n).into_iter().flatten() {
            match state.get(to) {
                Some(1) => {
                    let at = path.iter().position(|&p| p == to).unwrap();
                    return Some(path[at..].to_vec());
                }
                None => {
                    if let Some(c) = visit(to, edges, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n, 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in mods.keys() {
        if !state.contains_key(m) {
            if let Some(c) = visit(m, &edges, &mut state, &mut Vec::new()) {
                return Some(c.into_iter().map(|m| mods[m].clone()).collect());
            }
        }
    }
    None
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

#[test]
fn no_crate_has_an_import_circle_between_its_files() {
    let root = workspace();
    let mut checked = 0;
    for e in fs::read_dir(&root).unwrap() {
        let src = e.unwrap().path().join("src");
        if !src.join("lib.rs").exists() && !src.join("main.rs").exists() {
            continue;
        }
        checked += 1;
        if let Some(c) = cycle(&src) {
            let names: Vec<String> = c
                .iter()
                .map(|p| p.strip_prefix(&root).unwrap().display().to_string())
                .collect();
            panic!(
                "import circle: {} -> (back to the first)",
                names.join(" -> ")
            );
        }
    }
    assert!(
        checked >= 8,
        "found only {checked} crates under {}",
        root.display()
    );
}

/// The checker finds a circle where there is one: two sibling files that
/// use each other.
#[test]
fn a_circle_between_two_sibling_files_is_found() {
    let dir = std::env::temp_dir().join(format!("babble-imports-{}", std::process::id()));
    let src = dir.join("src");
    fs::create_dir_all(&src).unwrap();
    fs::write(src.join("lib.rs"), "pub mod a;\npub mod b;\n").unwrap();
    fs::write(src.join("a.rs"), "use crate::b::B;\npub struct A;\n").unwrap();
    fs::write(src.join("b.rs"), "pub struct B;\nfn f() { super::a::A; }\n").unwrap();
    let c = cycle(&src).expect("a and b use each other");
    assert_eq!(c.len(), 2, "{c:?}");
    // A parent and the file it declares are one unit.
    fs::write(src.join("b.rs"), "pub struct B;\n").unwrap();
    fs::create_dir_all(src.join("a")).unwrap();
    fs::write(src.join("a.rs"), "mod c;\npub use c::C;\npub struct A;\n").unwrap();
    fs::write(src.join("a/c.rs"), "use super::A;\npub struct C;\n").unwrap();
    assert_eq!(cycle(&src), None);
    fs::remove_dir_all(&dir).unwrap();
}

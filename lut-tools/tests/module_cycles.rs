//! No import cycles between lut-tools' modules.
//!
//! Every file's `crate::`, `super::` and `self::` paths (in `use` trees and in expressions) are
//! resolved to the module they name, following `pub use` re-exports. A reference from module A
//! to module B is then an edge between the two children of their deepest common ancestor, so
//! `recipe::asc_cdl` using `formats::clf` is the edge `recipe → formats` at the crate root, and
//! `formats::hald` using `formats::strip` is `hald → strip` inside `formats`. A parent using its
//! children, or a child using its parent's items, is not an edge. Any cycle at any level fails.
//! `#[cfg(test)]` items are left out: test code may reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

type ModPath = Vec<String>;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Punct(char),
    PathSep,
}

/// Rust source without comments, strings and char literals, as identifiers and punctuation.
fn tokenize(src: &str) -> Vec<Tok> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied();
        if ch == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if ch == 'r' && (next == Some('#') || next == Some('"')) && raw_string_at(&c, i) {
            i = skip_raw_string(&c, i + 1);
        } else if ch == 'b' && next == Some('"') {
            i = skip_string(&c, i + 1);
        } else if ch == 'b' && next == Some('r') && raw_string_at(&c, i + 1) {
            i = skip_raw_string(&c, i + 2);
        } else if ch == '"' {
            i = skip_string(&c, i);
        } else if ch == '\'' {
            // A char literal ('a', '\n', '\u{..}'), or a lifetime ('a), which is kept as nothing.
            if next == Some('\\') {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
            } else {
                i += 1;
                while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                    i += 1;
                }
            }
        } else if ch.is_alphabetic() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push(Tok::Ident(c[start..i].iter().collect()));
        } else if ch.is_ascii_digit() {
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_' || c[i] == '.') {
                i += 1;
            }
        } else if ch == ':' && next == Some(':') {
            out.push(Tok::PathSep);
            i += 2;
        } else {
            if !ch.is_whitespace() {
                out.push(Tok::Punct(ch));
            }
            i += 1;
        }
    }
    out
}

/// Whether `r` at `i` opens a raw string (`r"` or `r#…"`), not an identifier starting with r.
fn raw_string_at(c: &[char], i: usize) -> bool {
    if i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_') {
        return false;
    }
    let mut j = i + 1;
    while j < c.len() && c[j] == '#' {
        j += 1;
    }
    c.get(j) == Some(&'"')
}

/// From just after the `r`, past the closing quote and hashes.
fn skip_raw_string(c: &[char], mut i: usize) -> usize {
    let mut hashes = 0;
    while c[i] == '#' {
        hashes += 1;
        i += 1;
    }
    i += 1;
    while i < c.len() {
        if c[i] == '"' && (0..hashes).all(|k| c.get(i + 1 + k) == Some(&'#')) {
            return i + 1 + hashes;
        }
        i += 1;
    }
    i
}

/// From the opening quote, past the closing one.
fn skip_string(c: &[char], mut i: usize) -> usize {
    i += 1;
    while i < c.len() {
        match c[i] {
            '\\' => i += 2,
            '"' => return i + 1,
            _ => i += 1,
        }
    }
    i
}

/// Drops every item under `#[cfg(test)]`: its attribute, then up to its `;` or its closing brace.
fn strip_test_items(toks: Vec<Tok>) -> Vec<Tok> {
    let is = |t: Option<&Tok>, s: &str| matches!(t, Some(Tok::Ident(x)) if x == s);
    let p = |t: Option<&Tok>, ch: char| t == Some(&Tok::Punct(ch));
    let mut out = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        let cfg_test = p(toks.get(i), '#')
            && p(toks.get(i + 1), '[')
            && is(toks.get(i + 2), "cfg")
            && p(toks.get(i + 3), '(')
            && is(toks.get(i + 4), "test")
            && p(toks.get(i + 5), ')')
            && p(toks.get(i + 6), ']');
        if !cfg_test {
            out.push(toks[i].clone());
            i += 1;
            continue;
        }
        i += 7;
        let mut depth = 0i32;
        while i < toks.len() {
            match &toks[i] {
                Tok::Punct('{') | Tok::Punct('[') | Tok::Punct('(') => depth += 1,
                Tok::Punct('}') | Tok::Punct(']') | Tok::Punct(')') => {
                    depth -= 1;
                    if depth == 0 && toks[i] == Tok::Punct('}') {
                        i += 1;
                        break;
                    }
                }
                Tok::Punct(';') if depth == 0 => {
                    i += 1;
                    break;
                }
                _ => {}
            }
            i += 1;
        }
    }
    out
}

/// One leaf of a `use` tree: its path and the name it binds (`None` for a glob or `self`).
struct UseLeaf {
    path: Vec<String>,
    binds: Option<String>,
}

/// Parses a use tree starting at `toks[*i]`, appending its leaves under `prefix`.
fn parse_use_tree(toks: &[Tok], i: &mut usize, prefix: Vec<String>, out: &mut Vec<UseLeaf>) {
    let mut path = prefix;
    if toks.get(*i) == Some(&Tok::PathSep) {
        *i += 1;
    }
    loop {
        match toks.get(*i) {
            Some(Tok::Punct('{')) => {
                *i += 1;
                while toks.get(*i) != Some(&Tok::Punct('}')) && *i < toks.len() {
                    parse_use_tree(toks, i, path.clone(), out);
                    if toks.get(*i) == Some(&Tok::Punct(',')) {
                        *i += 1;
                    }
                }
                *i += 1;
                return;
            }
            Some(Tok::Punct('*')) => {
                *i += 1;
                out.push(UseLeaf { path, binds: None });
                return;
            }
            Some(Tok::Ident(seg)) => {
                path.push(seg.clone());
                *i += 1;
                if toks.get(*i) == Some(&Tok::PathSep) {
                    *i += 1;
                    continue;
                }
                let mut binds = path.last().cloned();
                if matches!(toks.get(*i), Some(Tok::Ident(x)) if x == "as") {
                    if let Some(Tok::Ident(alias)) = toks.get(*i + 1) {
                        binds = Some(alias.clone());
                    }
                    *i += 2;
                }
                if path.last().map(String::as_str) == Some("self") {
                    path.pop();
                    binds = path.last().cloned();
                }
                out.push(UseLeaf { path, binds });
                return;
            }
            _ => return,
        }
    }
}

struct FileInfo {
    file: PathBuf,
    module: ModPath,
    uses: Vec<(UseLeaf, bool)>,
    /// `crate::`/`super::`/`self::` paths outside `use` items.
    inline_paths: Vec<Vec<String>>,
}

fn module_of(src: &Path, file: &Path) -> ModPath {
    let rel = file.strip_prefix(src).expect("under src");
    let mut segs: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = segs.pop().expect("a file name");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        segs.push(stem.to_string());
    }
    segs
}

fn read_file(src: &Path, file: &Path) -> FileInfo {
    let toks = strip_test_items(tokenize(
        &fs::read_to_string(file).expect("readable source"),
    ));
    let mut uses = Vec::new();
    let mut inline_paths = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        if toks[i] == Tok::Ident("use".into()) {
            let public = i > 0
                && (toks[i - 1] == Tok::Ident("pub".into()) || toks[i - 1] == Tok::Punct(')'));
            i += 1;
            let mut leaves = Vec::new();
            parse_use_tree(&toks, &mut i, Vec::new(), &mut leaves);
            uses.extend(leaves.into_iter().map(|leaf| (leaf, public)));
            continue;
        }
        let starts_path = matches!(&toks[i], Tok::Ident(x) if x == "crate" || x == "super" || x == "self")
            && toks.get(i + 1) == Some(&Tok::PathSep)
            && !(i > 0 && toks[i - 1] == Tok::PathSep);
        if starts_path {
            let mut path = Vec::new();
            while let Some(Tok::Ident(seg)) = toks.get(i) {
                path.push(seg.clone());
                i += 1;
                if toks.get(i) != Some(&Tok::PathSep) {
                    break;
                }
                i += 1;
            }
            inline_paths.push(path);
            continue;
        }
        i += 1;
    }
    FileInfo {
        file: file.to_path_buf(),
        module: module_of(src, file),
        uses,
        inline_paths,
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("readable folder") {
        let path = entry.expect("folder entry").path();
        if path.is_dir() {
            // The binary is its own crate, with its own modules.
            if path.file_name().is_some_and(|n| n != "bin") {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Turns a path as written in `module` into an absolute one, or `None` when it leaves the crate.
fn absolute(module: &ModPath, path: &[String], modules: &BTreeSet<ModPath>) -> Option<ModPath> {
    let mut base = module.clone();
    let mut rest = path;
    match rest.first().map(String::as_str) {
        Some("crate") => {
            base.clear();
            rest = &rest[1..];
        }
        Some("self") | Some("super") => {
            while let Some(seg) = rest.first() {
                match seg.as_str() {
                    "self" => {}
                    "super" => {
                        base.pop()?;
                    }
                    _ => break,
                }
                rest = &rest[1..];
            }
        }
        Some(first) => {
            // A 2018-edition relative path names a child module; anything else is another crate.
            let mut child = module.clone();
            child.push(first.to_string());
            if !modules.contains(&child) {
                return None;
            }
        }
        None => return None,
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

/// The module an absolute path lands in, following re-exports.
fn resolve(
    path: &[String],
    modules: &BTreeSet<ModPath>,
    reexports: &BTreeMap<(ModPath, String), ModPath>,
    hops: usize,
) -> ModPath {
    let mut n = path.len();
    while n > 0 && !modules.contains(&path[..n].to_vec()) {
        n -= 1;
    }
    let module = path[..n].to_vec();
    if hops < 8 {
        if let Some(name) = path.get(n) {
            if let Some(target) = reexports.get(&(module.clone(), name.clone())) {
                let mut next = target.clone();
                next.extend(path[n + 1..].iter().cloned());
                return resolve(&next, modules, reexports, hops + 1);
            }
        }
    }
    module
}

/// Strongly connected components with more than one node (Tarjan).
fn cycles(
    nodes: &BTreeSet<String>,
    edges: &BTreeMap<String, BTreeSet<String>>,
) -> Vec<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<String, usize>,
        low: BTreeMap<String, usize>,
        stack: Vec<String>,
        on_stack: BTreeSet<String>,
        next: usize,
        found: Vec<Vec<String>>,
    }
    fn visit(s: &mut State, v: &str) {
        s.index.insert(v.to_string(), s.next);
        s.low.insert(v.to_string(), s.next);
        s.next += 1;
        s.stack.push(v.to_string());
        s.on_stack.insert(v.to_string());
        for w in s.edges.get(v).cloned().unwrap_or_default() {
            if !s.index.contains_key(&w) {
                visit(s, &w);
                let low = s.low[v].min(s.low[&w]);
                s.low.insert(v.to_string(), low);
            } else if s.on_stack.contains(&w) {
                let low = s.low[v].min(s.index[&w]);
                s.low.insert(v.to_string(), low);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = Vec::new();
            loop {
                let w = s.stack.pop().expect("v is on the stack");
                s.on_stack.remove(&w);
                let done = w == v;
                component.push(w);
                if done {
                    break;
                }
            }
            if component.len() > 1 {
                component.sort();
                s.found.push(component);
            }
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        found: Vec::new(),
    };
    for v in nodes {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.found
}

#[test]
fn no_import_cycles_between_modules() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    paths.sort();
    let files: Vec<FileInfo> = paths.iter().map(|p| read_file(&src, p)).collect();
    let modules: BTreeSet<ModPath> = files.iter().map(|f| f.module.clone()).collect();
    assert!(
        modules.len() > 20,
        "found only {} modules under {}",
        modules.len(),
        src.display()
    );

    let mut reexports = BTreeMap::new();
    for f in &files {
        for (leaf, public) in &f.uses {
            if let (true, Some(name)) = (*public, &leaf.binds) {
                if let Some(target) = absolute(&f.module, &leaf.path, &modules) {
                    reexports.insert((f.module.clone(), name.clone()), target);
                }
            }
        }
    }

    // (common ancestor) → from child → to child → the files and paths that make the edge.
    type Edges = BTreeMap<String, BTreeSet<String>>;
    let mut levels: BTreeMap<ModPath, (BTreeSet<String>, Edges)> = BTreeMap::new();
    let mut evidence: BTreeMap<(ModPath, String, String), Vec<String>> = BTreeMap::new();
    let mut edge_count = 0;
    for f in &files {
        let written = f
            .uses
            .iter()
            .map(|(leaf, _)| leaf.path.clone())
            .chain(f.inline_paths.iter().cloned());
        for path in written {
            let Some(abs) = absolute(&f.module, &path, &modules) else {
                continue;
            };
            let target = resolve(&abs, &modules, &reexports, 0);
            let common = f
                .module
                .iter()
                .zip(&target)
                .take_while(|(a, b)| a == b)
                .count();
            if common == f.module.len() || common == target.len() {
                continue;
            }
            let (from, to) = (f.module[common].clone(), target[common].clone());
            let level = f.module[..common].to_vec();
            let entry = levels.entry(level.clone()).or_default();
            entry.0.insert(from.clone());
            entry.0.insert(to.clone());
            entry.1.entry(from.clone()).or_default().insert(to.clone());
            edge_count += 1;
            evidence.entry((level, from, to)).or_default().push(format!(
                "{}: {}",
                f.file.strip_prefix(&src).expect("under src").display(),
                path.join("::")
            ));
        }
    }
    assert!(
        edge_count > 50,
        "found only {edge_count} cross-module references"
    );

    let mut report = String::new();
    for (level, (nodes, edges)) in &levels {
        for component in cycles(nodes, edges) {
            let name = if level.is_empty() {
                "crate".to_string()
            } else {
                level.join("::")
            };
            report += &format!("cycle in {name} among {component:?}:\n");
            for from in &component {
                for to in edges[from].iter().filter(|to| component.contains(to)) {
                    let key = (level.clone(), from.clone(), to.clone());
                    report += &format!("  {from} -> {to}: {}\n", evidence[&key].join(", "));
                }
            }
        }
    }
    assert!(report.is_empty(), "import cycles:\n{report}");
}

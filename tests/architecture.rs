//! The crate's layers, read from `src/`: a top-level module may use only the modules below it
//! in the pipeline, and no two files may use each other. One crate cannot make a wrong-way
//! import fail to compile (separate crates would); this test is the single-crate way of
//! getting that guarantee. It prints every offending line as `file:line: text`.
//!
//! What counts as a use of a module: `use` trees (nested groups expanded; a first segment
//! naming a child module is relative to the file's module), and `crate::`, `super::` and
//! `self::` paths anywhere in the code. Comments, string literals and `#[cfg(test)]` items do
//! not count: a unit test may build its data with a higher layer (the demo database) without
//! the library depending on it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The pipeline, lowest level first. A module may use the modules of lower levels; modules of
/// one level are independent of each other. Every top-level module must be listed.
const LEVELS: &[&[&str]] = &[
    // Support with no crate dependencies: progress reports, atomic files, the vectorized
    // exponential, k-means on plain rows.
    &["progress", "fsio", "vector_exp", "cluster"],
    // The file formats; `motion` builds skeletons and takes from them.
    &["bvh", "gltf_asset"],
    // Skeletons, forward kinematics, rotations, segmentation.
    &["motion"],
    // Splines, registration (warps); takes written as BVH or glTF.
    &["functional", "export"],
    // Database descriptions, primitives, the cache.
    &["database"],
    // FPCA, normalized FPCA, SFPCA, PCA, the DP-BGPLVM.
    &["reduce"],
    // Mixtures, sampling, synthesis, walks, model files.
    &["stats"],
    // Reconstruction errors, curves, latent maps, skating.
    &["analysis"],
    // Figures of the analysis; the generated demo database.
    &["plot", "demo"],
    // The explorer.
    &["app"],
    // The command line (it opens the explorer) and the fuzz targets' checks.
    &["cli", "fuzzing"],
];

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// One file of the crate: its module path (`src/stats/walk/mod.rs` is `stats::walk`) and its
/// code with comments, strings and test items blanked (line breaks kept).
struct SourceFile {
    rel: String,
    module: Vec<String>,
    lines: Vec<String>,
    code: String,
}

/// A path that names something in the crate, where it was written.
struct Reference {
    line: usize,
    target: Vec<String>,
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn module_path(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap_or_default();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

/// Comments, string and char literals replaced by spaces, line breaks kept, so that offsets
/// still give line numbers.
fn blank_comments_and_strings(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    let mut i = 0;
    while i < c.len() {
        if c[i] == '/' && c.get(i + 1) == Some(&'/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && c.get(i + 1) == Some(&'*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (c.get(i + 1) == Some(&'"') || c.get(i + 1) == Some(&'#'))
            && (i == 0 || !is_ident(c[i - 1]))
        {
            // A raw string: r"…", r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= c.len() {
                    break;
                }
                if c[j] == '"' && (0..hashes).all(|h| c.get(j + 1 + h) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            for &ch in &c[i..j.min(c.len())] {
                out.push(blank(ch));
            }
            i = j;
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' {
            // A char literal ('a', '\n', '\u{..}'), or else a lifetime, left as it is.
            let end = if c.get(i + 1) == Some(&'\\') {
                (i + 2..c.len()).find(|&j| c[j] == '\'')
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    for &ch in &c[i..=e] {
                        out.push(blank(ch));
                    }
                    i = e + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Blanks each item under `#[cfg(test)]` (up to its `;` or its matching `}`).
fn blank_test_items(code: &str) -> String {
    let mut c: Vec<char> = code.chars().collect();
    let len = c.len();
    let pattern: Vec<char> = "#[cfg(test)]".chars().collect();
    let mut i = 0;
    while i + pattern.len() <= c.len() {
        if c[i..i + pattern.len()] != pattern[..] {
            i += 1;
            continue;
        }
        let mut j = i + pattern.len();
        while j < c.len() && c[j] != '{' && c[j] != ';' {
            j += 1;
        }
        if j < c.len() && c[j] == '{' {
            let mut depth = 0;
            while j < c.len() {
                match c[j] {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => {}
                }
                j += 1;
            }
        }
        for ch in c.iter_mut().take((j + 1).min(len)).skip(i) {
            if *ch != '\n' {
                *ch = ' ';
            }
        }
        i = j + 1;
    }
    c.into_iter().collect()
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Ident(String),
    Colons,
    Open,
    Close,
    Comma,
    Star,
}

fn tokens(text: &str) -> Vec<Token> {
    let c: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        match c[i] {
            ':' if c.get(i + 1) == Some(&':') => {
                out.push(Token::Colons);
                i += 2;
            }
            '{' => {
                out.push(Token::Open);
                i += 1;
            }
            '}' => {
                out.push(Token::Close);
                i += 1;
            }
            ',' => {
                out.push(Token::Comma);
                i += 1;
            }
            '*' => {
                out.push(Token::Star);
                i += 1;
            }
            ch if is_ident(ch) => {
                let start = i;
                while i < c.len() && is_ident(c[i]) {
                    i += 1;
                }
                out.push(Token::Ident(c[start..i].iter().collect()));
            }
            _ => i += 1,
        }
    }
    out
}

/// The paths of a `use` tree (`a::{b, c::{d as e, *}}` → `a::b`, `a::c::d`, `a::c`), each
/// with the name it binds (`None` for a glob).
fn expand_use_tree(
    t: &[Token],
    pos: &mut usize,
    prefix: &[String],
    out: &mut Vec<(Vec<String>, Option<String>)>,
) {
    let mut path = prefix.to_vec();
    loop {
        match t.get(*pos) {
            Some(Token::Ident(s)) => {
                path.push(s.clone());
                *pos += 1;
                if t.get(*pos) == Some(&Token::Colons) {
                    *pos += 1;
                    continue;
                }
                let mut name = s.clone();
                if t.get(*pos) == Some(&Token::Ident("as".into())) {
                    if let Some(Token::Ident(alias)) = t.get(*pos + 1) {
                        name = alias.clone();
                    }
                    *pos += 2;
                }
                if name == "self" {
                    path.pop();
                    name = path.last().cloned().unwrap_or_default();
                }
                out.push((path, Some(name)));
                return;
            }
            Some(Token::Star) => {
                *pos += 1;
                out.push((path, None));
                return;
            }
            Some(Token::Open) => {
                *pos += 1;
                loop {
                    match t.get(*pos) {
                        Some(Token::Close) => {
                            *pos += 1;
                            return;
                        }
                        Some(Token::Comma) => *pos += 1,
                        None => return,
                        _ => expand_use_tree(t, pos, &path, out),
                    }
                }
            }
            _ => return,
        }
    }
}

/// Where a module path's file is: `src/a/b.rs` or `src/a/b/mod.rs`.
fn module_file(files: &BTreeMap<Vec<String>, usize>, module: &[String]) -> Option<usize> {
    files.get(module).copied()
}

/// A written path made absolute from the file's module (`crate::`, `super::`, `self::`, or a
/// first segment naming a child module); `None` for paths into other crates.
fn absolute(
    path: &[String],
    module: &[String],
    is_mod_rs: bool,
    files: &BTreeMap<Vec<String>, usize>,
) -> Option<Vec<String>> {
    let first = path.first()?;
    // `super` in `a/b.rs` (module a::b) and in `a/b/mod.rs` (module a::b) both mean `a`.
    let _ = is_mod_rs;
    let mut base: Vec<String> = match first.as_str() {
        "crate" => Vec::new(),
        "self" => module.to_vec(),
        "super" => module.to_vec(),
        _ => {
            let mut child = module.to_vec();
            child.push(first.clone());
            if module_file(files, &child).is_some() {
                module.to_vec()
            } else {
                return None;
            }
        }
    };
    let mut rest = match first.as_str() {
        "crate" | "self" => &path[1..],
        _ => path,
    };
    while rest.first().is_some_and(|s| s == "super") {
        base.pop()?;
        rest = &rest[1..];
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

/// The file that defines what `target` names: the file of its longest module prefix, followed
/// through that file's `pub use` re-exports (`crate::stats::Gmm` is `stats/gmm.rs`).
fn resolve(
    target: &[String],
    files: &BTreeMap<Vec<String>, usize>,
    reexports: &[BTreeMap<String, Vec<String>>],
) -> Option<usize> {
    let mut target = target.to_vec();
    for _ in 0..8 {
        let (len, file) = (1..=target.len())
            .rev()
            .find_map(|n| module_file(files, &target[..n]).map(|f| (n, f)))?;
        let Some(next) = target.get(len) else {
            return Some(file);
        };
        match reexports[file].get(next) {
            Some(to) if to.as_slice() != &target[..=len] => {
                let mut t = to.clone();
                t.extend(target[len + 1..].iter().cloned());
                target = t;
            }
            _ => return Some(file),
        }
    }
    None
}

fn line_of(code: &str, offset: usize) -> usize {
    code[..offset].matches('\n').count() + 1
}

/// Every path of the file's code that names something in the crate, and its `pub use`
/// re-exports (bound name → absolute path).
fn references(
    f: &SourceFile,
    files: &BTreeMap<Vec<String>, usize>,
) -> (Vec<Reference>, BTreeMap<String, Vec<String>>) {
    let is_mod_rs = f.rel.ends_with("mod.rs");
    let code = &f.code;
    let bytes = code.as_bytes();
    let mut refs = Vec::new();
    let mut reexports = BTreeMap::new();
    let mut use_spans = Vec::new();
    let word_at = |i: usize, w: &str| {
        code[i..].starts_with(w)
            && (i == 0 || !is_ident(code[..i].chars().next_back().unwrap_or(' ')))
            && !code[i + w.len()..].chars().next().is_some_and(is_ident)
    };
    let mut i = 0;
    while i < bytes.len() {
        if code.is_char_boundary(i) && word_at(i, "use") {
            let Some(len) = code[i..].find(';') else {
                break;
            };
            let end = i + len;
            let before = code[..i].trim_end();
            let public = before.ends_with("pub") || before.ends_with(')');
            let t = tokens(&code[i + 3..end]);
            let mut paths = Vec::new();
            let mut pos = 0;
            expand_use_tree(&t, &mut pos, &[], &mut paths);
            for (path, name) in paths {
                if let Some(abs) = absolute(&path, &f.module, is_mod_rs, files) {
                    if public && let Some(name) = name {
                        reexports.insert(name, abs.clone());
                    }
                    refs.push(Reference {
                        line: line_of(code, i),
                        target: abs,
                    });
                }
            }
            use_spans.push(i..end);
            i = end;
            continue;
        }
        i += 1;
    }
    // Paths in the code outside `use` items.
    for start in ["crate", "super", "self"] {
        let mut from = 0;
        while let Some(k) = code[from..].find(start) {
            let at = from + k;
            from = at + start.len();
            if !word_at(at, start)
                || !code[from..].starts_with("::")
                || use_spans.iter().any(|s| s.contains(&at))
            {
                continue;
            }
            let mut end = from;
            while code[end..].starts_with("::") {
                let seg = code[end + 2..]
                    .find(|c: char| !is_ident(c))
                    .unwrap_or(code.len() - end - 2);
                if seg == 0 {
                    break;
                }
                end += 2 + seg;
            }
            let path: Vec<String> = code[at..end].split("::").map(String::from).collect();
            if let Some(abs) = absolute(&path, &f.module, is_mod_rs, files) {
                refs.push(Reference {
                    line: line_of(code, at),
                    target: abs,
                });
            }
        }
    }
    (refs, reexports)
}

fn load() -> Vec<SourceFile> {
    let src = src_dir();
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    paths
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n != "main.rs"))
        .map(|p| {
            let rel_path = p.strip_prefix(&src).unwrap().to_path_buf();
            let text = std::fs::read_to_string(&p).unwrap();
            SourceFile {
                rel: format!("src/{}", rel_path.display()),
                module: module_path(&rel_path),
                lines: text.lines().map(String::from).collect(),
                code: blank_test_items(&blank_comments_and_strings(&text)),
            }
        })
        .collect()
}

struct Crate {
    files: Vec<SourceFile>,
    /// Per file, the crate paths it writes.
    refs: Vec<Vec<Reference>>,
    /// Per file, the file each reference resolves to.
    resolved: Vec<Vec<Option<usize>>>,
}

fn read_crate() -> Crate {
    crate_of(load())
}

/// A crate of in-memory files (`(path under src/, text)`), read as [`load`] reads `src/`: the
/// fixtures of the checks' own tests.
fn fixture(sources: &[(&str, &str)]) -> Crate {
    let files = sources
        .iter()
        .map(|(rel, text)| SourceFile {
            rel: format!("src/{rel}"),
            module: module_path(Path::new(rel)),
            lines: text.lines().map(String::from).collect(),
            code: blank_test_items(&blank_comments_and_strings(text)),
        })
        .collect();
    crate_of(files)
}

fn crate_of(files: Vec<SourceFile>) -> Crate {
    let by_module: BTreeMap<Vec<String>, usize> = files
        .iter()
        .enumerate()
        .map(|(i, f)| (f.module.clone(), i))
        .collect();
    let (refs, reexports): (Vec<_>, Vec<_>) =
        files.iter().map(|f| references(f, &by_module)).unzip();
    let resolved = refs
        .iter()
        .map(|rs| {
            rs.iter()
                .map(|r| resolve(&r.target, &by_module, &reexports))
                .collect()
        })
        .collect();
    Crate {
        files,
        refs,
        resolved,
    }
}

impl Crate {
    fn cite(&self, file: usize, line: usize) -> String {
        let f = &self.files[file];
        let text = f.lines.get(line - 1).map_or("", |l| l.trim());
        format!("{}:{line}: {text}", f.rel)
    }
}

fn level_of(module: &str) -> Option<usize> {
    LEVELS.iter().position(|l| l.contains(&module))
}

/// Lines where a top-level module uses one at its own level or above.
fn upward_imports(c: &Crate) -> Vec<String> {
    let mut bad = Vec::new();
    for (i, f) in c.files.iter().enumerate() {
        let Some(own) = f.module.first() else {
            continue;
        };
        let own_level = level_of(own);
        for r in &c.refs[i] {
            let Some(to) = r.target.first() else {
                continue;
            };
            // Its own module, or an item of the crate root (every module has a level: see
            // `every_top_level_module_has_a_level`).
            let (Some(from), Some(to_level)) = (own_level, level_of(to)) else {
                continue;
            };
            if to == own {
                continue;
            }
            if to_level >= from {
                bad.push(format!("{}  ({own} may not use {to})", c.cite(i, r.line)));
            }
        }
    }
    bad.dedup();
    bad
}

/// Whether `a` is the `mod.rs` of a module that holds `b` (a parent and its child files use
/// each other by design: the child its parent's error type, the parent the child's items).
fn is_ancestor(a: &SourceFile, b: &SourceFile) -> bool {
    a.rel.ends_with("mod.rs") && b.module.len() > a.module.len() && b.module.starts_with(&a.module)
}

/// Groups of files that use each other, directly or through others (the strongly connected
/// components of the file graph with more than one file, found by Tarjan's algorithm), each
/// with a line of every use inside it. A parent `mod.rs` and its child files are not an edge.
fn file_cycles(c: &Crate) -> Vec<String> {
    let n = c.files.len();
    let mut edges: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for (i, targets) in c.resolved.iter().enumerate() {
        for (r, t) in c.refs[i].iter().zip(targets) {
            if let Some(t) = *t
                && t != i
                && !is_ancestor(&c.files[i], &c.files[t])
                && !is_ancestor(&c.files[t], &c.files[i])
            {
                edges.entry((i, t)).or_insert(r.line);
            }
        }
    }
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in edges.keys() {
        out[a].push(b);
    }
    let components = strongly_connected(&out);
    let mut bad = Vec::new();
    for component in components.into_iter().filter(|c| c.len() > 1) {
        let inside: BTreeSet<usize> = component.iter().copied().collect();
        let names: Vec<&str> = component.iter().map(|&f| c.files[f].rel.as_str()).collect();
        let mut text = names.join(" → ");
        for (&(a, b), &line) in &edges {
            if inside.contains(&a) && inside.contains(&b) {
                text.push_str(&format!("\n    {}", c.cite(a, line)));
            }
        }
        bad.push(text);
    }
    bad
}

/// The strongly connected components of a graph given by its out-edges (Tarjan, iterative).
fn strongly_connected(out: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let n = out.len();
    let (mut index, mut low) = (vec![usize::MAX; n], vec![0; n]);
    let (mut on_stack, mut stack) = (vec![false; n], Vec::new());
    let mut next = 0;
    let mut components = Vec::new();
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        // (node, the next out-edge to look at)
        let mut work = vec![(root, 0)];
        while let Some(&mut (v, ref mut edge)) = work.last_mut() {
            if *edge == 0 && index[v] == usize::MAX {
                index[v] = next;
                low[v] = next;
                next += 1;
                stack.push(v);
                on_stack[v] = true;
            }
            if let Some(&w) = out[v].get(*edge) {
                *edge += 1;
                if index[w] == usize::MAX {
                    work.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
                continue;
            }
            work.pop();
            if let Some(&(parent, _)) = work.last() {
                low[parent] = low[parent].min(low[v]);
            }
            if low[v] == index[v] {
                let mut component = Vec::new();
                while let Some(w) = stack.pop() {
                    on_stack[w] = false;
                    component.push(w);
                    if w == v {
                        break;
                    }
                }
                component.sort_unstable();
                components.push(component);
            }
        }
    }
    components
}

#[test]
fn every_top_level_module_has_a_level() {
    let c = read_crate();
    let tops: BTreeSet<&str> = c
        .files
        .iter()
        .filter_map(|f| f.module.first().map(String::as_str))
        .collect();
    let unlisted: Vec<_> = tops.iter().filter(|m| level_of(m).is_none()).collect();
    assert!(
        unlisted.is_empty(),
        "top-level modules missing from LEVELS: {unlisted:?}"
    );
}

#[test]
fn no_module_uses_one_above_it() {
    let c = read_crate();
    let bad = upward_imports(&c);
    assert!(
        bad.is_empty(),
        "imports against the pipeline order (lowest first: {LEVELS:?}):\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_files_use_each_other_directly_or_through_others() {
    let c = read_crate();
    let bad = file_cycles(&c);
    assert!(
        bad.is_empty(),
        "files that use each other (directly or through others):\n{}",
        bad.join("\n")
    );
}

/// The checks flag what they are for: an upward import (the format using the statistics),
/// and a cycle of three files, while a chain of the same files and a parent's use of its
/// child pass.
#[test]
fn the_checks_flag_an_upward_import_and_a_cycle_of_three_files() {
    let upward = fixture(&[
        ("bvh/mod.rs", "use crate::stats::Gmm;\npub struct Bvh;\n"),
        ("stats/mod.rs", "pub struct Gmm;\n"),
    ]);
    let bad = upward_imports(&upward);
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert!(bad[0].contains("src/bvh/mod.rs:1") && bad[0].contains("bvh may not use stats"));
    let downward = fixture(&[
        ("bvh/mod.rs", "pub struct Bvh;\n"),
        ("stats/mod.rs", "use crate::bvh::Bvh;\n"),
    ]);
    assert!(upward_imports(&downward).is_empty());
    let three = |last: &str| {
        fixture(&[
            ("stats/mod.rs", "mod a;\nmod b;\nmod c;\n"),
            ("stats/a.rs", "use crate::stats::b::B;\npub struct A;\n"),
            ("stats/b.rs", "use crate::stats::c::C;\npub struct B;\n"),
            ("stats/c.rs", &format!("{last}pub struct C;\n")),
        ])
    };
    let cycle = file_cycles(&three("use crate::stats::a::A;\n"));
    assert_eq!(cycle.len(), 1, "{cycle:?}");
    for file in ["src/stats/a.rs", "src/stats/b.rs", "src/stats/c.rs"] {
        assert!(cycle[0].contains(file), "{cycle:?}");
    }
    assert!(file_cycles(&three("")).is_empty(), "a chain is no cycle");
}

/// The reader itself: what it must see and what it must skip.
#[test]
fn the_reader_finds_uses_and_skips_comments_strings_and_tests() {
    let text = "use crate::a::{b, c::{d as e, *}};\n// use crate::x;\nlet s = \"crate::y::z\";\n\
                fn f() { super::g::h(); let c = '{'; }\n#[cfg(test)]\nmod tests { use crate::t; }\n";
    let code = blank_test_items(&blank_comments_and_strings(text));
    assert_eq!(code.lines().count(), text.lines().count());
    assert!(!code.contains("crate::x") && !code.contains("crate::y") && !code.contains("crate::t"));
    let f = SourceFile {
        rel: "src/m/n.rs".into(),
        module: vec!["m".into(), "n".into()],
        lines: text.lines().map(String::from).collect(),
        code,
    };
    let (refs, _) = references(&f, &BTreeMap::new());
    let targets: Vec<String> = refs.iter().map(|r| r.target.join("::")).collect();
    assert_eq!(targets, ["a::b", "a::c::d", "a::c", "m::g::h"]);
    assert_eq!(refs[3].line, 4);
}

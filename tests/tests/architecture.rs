//! The rule that modules do not import each other in circles, held for
//! every crate of the workspace: within each parent module, the graph of
//! its child modules, with an edge from A to B where code in A (outside its
//! tests and comments) names a path into B (`crate::…` or `super::…`), has
//! no cycle. A cycle fails the test with the files that make each edge.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module, as its path of names from the crate root (`[]`: the root).
type Module = Vec<String>;

/// The module each `.rs` file under `src` is (its path of names) and the
/// code of it that counts (before its tests, without comment lines).
fn modules(src: &Path) -> BTreeMap<Module, (PathBuf, String)> {
    let mut out = BTreeMap::new();
    let mut dirs = vec![src.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
                continue;
            }
            if path.extension().and_then(|e| e.to_str()) != Some("rs") {
                continue;
            }
            let rel = path.strip_prefix(src).unwrap();
            let mut names: Module = rel
                .iter()
                .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            if matches!(
                names.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                names.pop();
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("");
            let code: String = code
                .lines()
                .filter(|l| !l.trim_start().starts_with("//"))
                .collect::<Vec<_>>()
                .join("\n");
            out.insert(names, (rel.to_path_buf(), code));
        }
    }
    out
}

/// The paths `code` names from `crate::` or `super::` (resolved against
/// `at`), up to the first segment that is not a plain name.
fn named_paths(code: &str, at: &Module) -> Vec<Module> {
    let bytes = code.as_bytes();
    let mut out = Vec::new();
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut i = 0;
    while i < bytes.len() {
        let starts = (bytes[i..].starts_with(b"crate::") || bytes[i..].starts_with(b"super::"))
            && (i == 0 || !word(bytes[i - 1]));
        if !starts {
            i += 1;
            continue;
        }
        let mut path: Module = Vec::new();
        let mut base = at.clone();
        let mut j = i;
        if code[j..].starts_with("crate::") {
            base.clear();
            j += "crate::".len();
        }
        while code[j..].starts_with("super::") {
            base.pop();
            j += "super::".len();
        }
        loop {
            let k = code[j..]
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .map_or(code.len(), |n| j + n);
            if k == j {
                break;
            }
            path.push(code[j..k].to_string());
            j = k;
            if code[j..].starts_with("::") {
                j += 2;
            } else {
                break;
            }
        }
        base.extend(path);
        out.push(base);
        i = j.max(i + 1);
    }
    out
}

/// The longest prefix of `path` that is a module of `mods`.
fn module_of(path: &Module, mods: &BTreeMap<Module, (PathBuf, String)>) -> Module {
    let mut p = path.clone();
    while !mods.contains_key(&p) {
        p.pop();
    }
    p
}

/// Every cycle among siblings: (parent, the modules in it, each edge's
/// files).
fn cycles(src: &Path) -> Vec<String> {
    let mods = modules(src);
    // Edges between siblings: parent → child → children it names → files.
    type Edges = BTreeMap<Module, BTreeMap<String, BTreeMap<String, BTreeSet<PathBuf>>>>;
    let mut edges: Edges = BTreeMap::new();
    for (m, (file, code)) in &mods {
        for named in named_paths(code, m) {
            let target = module_of(&named, &mods);
            let common = m.iter().zip(&target).take_while(|(a, b)| a == b).count();
            // Within one module, or between a module and its ancestors: no
            // sibling edge.
            if common >= m.len() || common >= target.len() {
                continue;
            }
            edges
                .entry(m[..common].to_vec())
                .or_default()
                .entry(m[common].clone())
                .or_default()
                .entry(target[common].clone())
                .or_default()
                .insert(file.clone());
        }
    }
    let mut found = Vec::new();
    for (parent, graph) in &edges {
        // Tarjan's strongly connected components.
        struct Scc<'a> {
            graph: &'a BTreeMap<String, BTreeMap<String, BTreeSet<PathBuf>>>,
            index: BTreeMap<&'a str, usize>,
            low: BTreeMap<&'a str, usize>,
            stack: Vec<&'a str>,
            comps: Vec<Vec<&'a str>>,
        }
        impl<'a> Scc<'a> {
            fn visit(&mut self, v: &'a str) {
                let n = self.index.len();
                self.index.insert(v, n);
                self.low.insert(v, n);
                self.stack.push(v);
                for w in self.graph.get(v).into_iter().flat_map(|e| e.keys()) {
                    let w = w.as_str();
                    if !self.index.contains_key(w) {
                        self.visit(w);
                        let l = self.low[v].min(self.low[w]);
                        self.low.insert(v, l);
                    } else if self.stack.contains(&w) {
                        let l = self.low[v].min(self.index[w]);
                        self.low.insert(v, l);
                    }
                }
                if self.low[v] == self.index[v] {
                    let mut comp = Vec::new();
                    while let Some(w) = self.stack.pop() {
                        comp.push(w);
                        if w == v {
                            break;
                        }
                    }
                    if comp.len() > 1 {
                        self.comps.push(comp);
                    }
                }
            }
        }
        let mut scc = Scc {
            graph,
            index: BTreeMap::new(),
            low: BTreeMap::new(),
            stack: Vec::new(),
            comps: Vec::new(),
        };
        for v in graph.keys() {
            if !scc.index.contains_key(v.as_str()) {
                scc.visit(v);
            }
        }
        for comp in scc.comps {
            let mut lines = vec![format!(
                "in {}: {}",
                if parent.is_empty() {
                    "the crate root".to_string()
                } else {
                    parent.join("::")
                },
                comp.join(", ")
            )];
            for a in &comp {
                for (b, files) in &graph[*a] {
                    if comp.contains(&b.as_str()) {
                        let files: Vec<String> =
                            files.iter().map(|f| f.display().to_string()).collect();
                        lines.push(format!("  {a} -> {b} ({})", files.join(", ")));
                    }
                }
            }
            found.push(lines.join("\n"));
        }
    }
    found
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn no_crate_has_an_import_circle() {
    let mut all = Vec::new();
    for krate in ["shared", "backend", "frontend", "tests"] {
        let src = workspace().join(krate).join("src");
        for c in cycles(&src) {
            all.push(format!("{krate}: {c}"));
        }
    }
    assert!(all.is_empty(), "import circles:\n{}", all.join("\n"));
}

#[test]
fn the_check_sees_a_circle_and_names_its_files() {
    let dir = std::env::temp_dir().join(format!("brickplan-circles-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("server")).unwrap();
    let write = |p: &str, s: &str| std::fs::write(dir.join(p), s).unwrap();
    write("lib.rs", "pub mod a;\npub mod b;\npub mod server;\n");
    write("a.rs", "use crate::b::thing;\n// crate::c in a comment\n");
    write("b.rs", "pub fn thing() { crate::a::other(); }\n");
    write("server/mod.rs", "pub mod api;\npub mod work;\n");
    write("server/api.rs", "fn f() { crate::server::work::run(); }\n");
    write(
        "server/work.rs",
        "use super::api::{handler as h};\n#[cfg(test)]\nmod tests { use crate::a; }\n",
    );
    let found = cycles(&dir);
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(found[0].starts_with("in the crate root: "), "{}", found[0]);
    assert!(found[0].contains("a -> b (a.rs)"), "{}", found[0]);
    assert!(found[1].starts_with("in server: "), "{}", found[1]);
    assert!(
        found[1].contains("work -> api (server/work.rs)"),
        "{}",
        found[1]
    );
    // Broken: the circle goes, and nothing else is reported.
    write("b.rs", "pub fn thing() {}\n");
    write("server/api.rs", "fn f() {}\n");
    assert!(cycles(&dir).is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

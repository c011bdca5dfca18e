//! Checks of the code's shape that a compiler does not make.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::util::root;

/// The top-level module a file of a crate's source belongs to: `phases/kernels.rs` is part of
/// `phases`, `lib.rs` and `main.rs` are the root.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// Every `crate::module` path a file names, the module's own left out.
fn imports_of(text: &str, own: &str) -> BTreeSet<String> {
    text.match_indices("crate::")
        .filter(|(k, _)| {
            // `swarm_study::` and the like are other crates, not this one.
            !text[..*k].ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
        })
        .map(|(k, _)| {
            text[k + 7..]
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
                .collect::<String>()
        })
        .filter(|m| !m.is_empty() && m != own)
        .collect()
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The import graph of the crate whose sources are in `src`, by top-level module.
fn import_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut imports: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let own = module_of(src, &file);
        let text = std::fs::read_to_string(&file).unwrap();
        let used = imports_of(&text, &own);
        imports.entry(own).or_default().extend(used);
    }
    imports
}

/// A circle in `imports`, as the modules along it.
fn find_circle(imports: &BTreeMap<String, BTreeSet<String>>) -> Option<String> {
    fn visit(
        n: &str,
        imports: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<String> {
        if done.contains(n) {
            return None;
        }
        if let Some(k) = path.iter().position(|p| p == n) {
            return Some(format!("{} -> {n}", path[k..].join(" -> ")));
        }
        path.push(n.to_string());
        for m in imports.get(n).into_iter().flatten() {
            if let Some(circle) = visit(m, imports, path, done) {
                return Some(circle);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    imports
        .keys()
        .find_map(|n| visit(n, imports, &mut Vec::new(), &mut done))
}

/// The modules of every crate import each other without a circle: in the binary, `main`
/// dispatches and `cli` holds the definitions every command shares; in each library, no
/// module is both above and below another. An import is any `crate::module` path in a file.
#[test]
fn no_crate_has_an_import_circle() {
    let crates = [
        "crates/swarm_cli",
        "crates/swarm_core/src",
        "crates/swarm_scenario/src",
        "crates/swarm_render/src",
        "crates/swarm_study/src",
        "crates/swarm_py/src",
    ];
    let mut circles = Vec::new();
    for dir in crates {
        let imports = import_graph(&root().join(dir));
        assert!(imports.len() >= 5, "{dir}: read only {:?}", imports.keys());
        if let Some(circle) = find_circle(&imports) {
            circles.push(format!("{dir}: {circle}"));
        }
    }
    assert!(
        circles.is_empty(),
        "import circles:\n{}",
        circles.join("\n")
    );
}

/// The check above finds a circle where there is one.
#[test]
fn the_circle_check_finds_a_circle() {
    let graph = |edges: &[(&str, &str)]| {
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
        }
        g
    };
    assert_eq!(find_circle(&graph(&[("a", "b"), ("b", "c")])), None);
    assert_eq!(
        find_circle(&graph(&[("a", "b"), ("b", "c"), ("c", "a")])).as_deref(),
        Some("a -> b -> c -> a")
    );
    assert_eq!(
        imports_of("use crate::run::x; swarm_study::disk; crate::cli::Y", "run"),
        BTreeSet::from(["cli".to_string()])
    );
}

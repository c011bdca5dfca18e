//! Checks of the code's shape that a compiler does not make.

use std::collections::{BTreeMap, BTreeSet};

use crate::util::root;

/// The modules of the `swarm` binary import each other without a circle: `main` dispatches,
/// `cli` holds the definitions every command shares, and no module is both above and below
/// another. An import is any `crate::module` path in a file.
#[test]
fn the_cli_modules_import_each_other_without_a_circle() {
    let dir = root().join("crates/swarm_cli");
    let mut imports: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let Some(name) = path.file_stem().map(|s| s.to_string_lossy().into_owned()) else {
            continue;
        };
        if path.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let used: BTreeSet<String> = text
            .match_indices("crate::")
            .map(|(k, _)| {
                text[k + 7..]
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                    .collect::<String>()
            })
            .filter(|m| !m.is_empty() && *m != name)
            .collect();
        imports.insert(name, used);
    }
    assert!(imports.len() >= 10, "read only {:?}", imports.keys());
    // Depth-first search for a back edge.
    fn visit(
        n: &str,
        imports: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) {
        if done.contains(n) {
            return;
        }
        if let Some(k) = path.iter().position(|p| p == n) {
            panic!("import circle: {} -> {n}", path[k..].join(" -> "));
        }
        path.push(n.to_string());
        for m in imports.get(n).into_iter().flatten() {
            visit(m, imports, path, done);
        }
        path.pop();
        done.insert(n.to_string());
    }
    let mut done = BTreeSet::new();
    for n in imports.keys() {
        visit(n, &imports, &mut Vec::new(), &mut done);
    }
}

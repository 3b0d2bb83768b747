//! The layers of docs/ARCHITECTURE.md, held: every `crate::` path in the player's and
//! the baker's sources (tests left out) points to a module of a lower layer, or of its
//! own layer without a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The player's layers, bottom first (docs/ARCHITECTURE.md, "Modules").
const PLAYER: &[&[&str]] = &[
    &["status", "bytes", "format", "crc32c", "test_rng"],
    &["sections"],
    &["portrait"],
    &["reconstruct", "surface", "frames", "transfer", "lookup", "morph"],
    &["hit"],
    &["player"],
    &["ffi"],
];

/// The baker's layers, bottom first.
const BAKER: &[&[&str]] = &[
    &["aligned", "rng", "progress", "raster"],
    &["sim"],
    &["transport", "pack", "asset"],
    &["error", "reduce", "transfer"],
    &["scene", "sample"],
    &["eval", "hits"],
    &["tune"],
    &["bake"],
    &["studies", "export", "demo", "results", "stability", "inspect", "synthetic"],
];

/// The top-level modules each top-level module of `root` names through `crate::`, with
/// a file that does.
fn imports(root: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let relative = path.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            let module = relative.split('/').next().unwrap().trim_end_matches(".rs").to_string();
            if module == "lib" || module == "main" {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            // The code before the file's tests, without comments.
            let code = text.split("#[cfg(test)]").next().unwrap();
            let code: String = code.lines().map(|l| l.split("//").next().unwrap()).collect::<Vec<_>>().join("\n");
            let mut named = |m: &str| {
                // Capitalised names are the crate root's own items and re-exports.
                if m != module && m.starts_with(|c: char| c.is_ascii_lowercase()) && m != "self" {
                    out.entry(module.clone()).or_default().entry(m.to_string()).or_insert_with(|| relative.clone());
                }
            };
            for (at, _) in code.match_indices("crate::") {
                let rest = &code[at + 7..];
                if let Some(group) = rest.strip_prefix('{') {
                    // `use crate::{a, b::c}`: each item's first segment.
                    let group = &group[..group.find('}').unwrap_or(group.len())];
                    for item in group.split(',') {
                        named(item.trim().split("::").next().unwrap().trim());
                    }
                } else {
                    named(&rest[..rest.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(rest.len())]);
                }
            }
        }
    }
    out
}

/// Every import that goes up a layer or into a module the table lacks, and every circle
/// within a layer.
fn violations(root: &Path, layers: &[&[&str]]) -> Vec<String> {
    let layer_of: BTreeMap<&str, usize> = layers.iter().enumerate().flat_map(|(i, row)| row.iter().map(move |m| (*m, i))).collect();
    let graph = imports(root);
    let mut bad = Vec::new();
    for (from, to) in &graph {
        let Some(&own) = layer_of.get(from.as_str()) else {
            bad.push(format!("{from}: not in the table of layers"));
            continue;
        };
        for (m, file) in to {
            match layer_of.get(m.as_str()) {
                Some(&l) if l > own => bad.push(format!("{from} (layer {}) imports {m} (layer {}) in {file}", own + 1, l + 1)),
                None => bad.push(format!("{from} imports {m}, not in the table of layers, in {file}")),
                _ => {}
            }
        }
    }
    // Circles within a layer: a module that reaches itself through same-layer imports.
    for from in graph.keys() {
        let mut seen = BTreeSet::new();
        let mut frontier = vec![from.clone()];
        while let Some(m) = frontier.pop() {
            for next in graph.get(&m).into_iter().flat_map(|t| t.keys()) {
                if layer_of.get(next.as_str()) != layer_of.get(from.as_str()) {
                    continue;
                }
                if next == from {
                    bad.push(format!("{from} reaches itself through {m}"));
                }
                if seen.insert(next.clone()) {
                    frontier.push(next.clone());
                }
            }
        }
    }
    bad
}

#[test]
fn the_player_imports_only_downward() {
    let bad = violations(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../src"), PLAYER);
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn the_baker_imports_only_downward() {
    let bad = violations(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), BAKER);
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn an_upward_import_is_caught() {
    // The check itself: `eval` calling the pipeline, as it once did.
    let dir = std::env::temp_dir().join(format!("quaver-layers-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("eval")).unwrap();
    std::fs::write(dir.join("eval/sweep.rs"), "use crate::bake::variants;\n").unwrap();
    std::fs::write(dir.join("bake.rs"), "use crate::eval::{self, Regime};\n").unwrap();
    let bad = violations(&dir, BAKER);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(bad, vec!["eval (layer 6) imports bake (layer 8) in eval/sweep.rs".to_string()]);
}

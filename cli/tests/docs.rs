//! The docs match the code, cheaply: every `[output]` key of the scene file and every
//! scene table is named in docs/SCENE.md, and every subcommand of `quaver` in the README.
//! The lists come from the code (the writers' registry, the scene parser's own error
//! message, the command's `--help`), so a new key, table or command without docs fails
//! here.

use std::path::Path;
use std::process::Command;

fn read(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)).unwrap()
}

/// The names in `names` that `doc` never mentions as `pattern(name)`.
fn missing(doc: &str, names: &[String], pattern: impl Fn(&str) -> Vec<String>) -> Vec<String> {
    names.iter().filter(|n| !pattern(n).iter().any(|p| doc.contains(p.as_str()))).cloned().collect()
}

fn output_keys() -> Vec<String> {
    let mut keys: Vec<String> = quaver_bake::pack::OPTIONAL.iter().map(|w| w.key.to_string()).collect();
    keys.extend(["encoding".to_string(), "basis".to_string()]);
    keys
}

/// The scene's tables, as its parser lists them when it meets one it does not know.
fn scene_tables() -> Vec<String> {
    let text = format!("{}\n[no_such_table]\n", quaver_bake::demo::SCENE);
    let e = quaver_bake::scene::Scene::parse(&text, Path::new("probe.toml")).unwrap_err().to_string();
    let list = e.split("expected one of").nth(1).unwrap_or_else(|| panic!("the parser's message changed: {e}"));
    list.split(',').map(|s| s.trim().trim_matches('`').to_string()).filter(|s| !s.is_empty()).collect()
}

#[test]
fn every_output_key_and_scene_table_is_in_scene_md() {
    let doc = read("docs/SCENE.md");
    let keys = output_keys();
    assert!(keys.len() > 15, "{keys:?}");
    let undocumented = missing(&doc, &keys, |k| vec![format!("`{k}`")]);
    assert!(undocumented.is_empty(), "[output] keys that docs/SCENE.md does not name: {undocumented:?}");
    let tables = scene_tables();
    assert!(tables.contains(&"mesh".to_string()) && tables.contains(&"excitations".to_string()), "{tables:?}");
    let undocumented = missing(&doc, &tables, |t| vec![format!("`[{t}]`"), format!("`[[{t}]]`")]);
    assert!(undocumented.is_empty(), "scene tables that docs/SCENE.md does not name: {undocumented:?}");
}

#[test]
fn every_subcommand_is_in_the_readme() {
    let help = Command::new(env!("CARGO_BIN_EXE_quaver")).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout).into_owned();
    let commands: Vec<String> = help
        .split("Commands:")
        .nth(1)
        .unwrap_or("")
        .lines()
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        // A command's line starts two spaces in; a wrapped description further.
        .filter(|l| l.starts_with("  ") && !l[2..].starts_with(' '))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    assert!(commands.len() >= 9, "{commands:?}");
    let undocumented = missing(&read("README.md"), &commands, |c| vec![format!("quaver {c} ")]);
    assert!(undocumented.is_empty(), "subcommands the README does not show: {undocumented:?}");
}

/// The guard catches what it is for: the same docs with one key taken out fail it.
#[test]
fn the_guard_fails_on_a_key_the_docs_lack() {
    let doc = read("docs/SCENE.md").replace("`uvs`", "`uv sets`");
    assert_eq!(missing(&doc, &output_keys(), |k| vec![format!("`{k}`")]), ["uvs"]);
}

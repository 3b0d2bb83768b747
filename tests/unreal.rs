//! The Unreal plugin's sources (bindings/unreal) compile with clang++ as C++17 against a
//! stand-in of the Unreal headers (tests/unreal/stand-in) that reproduces UE's macro
//! environment: `check`, `verify`, `ensure`, `checkf` and `TEXT` defined as UE defines
//! them before any plugin header, UCLASS/UPROPERTY/GENERATED_BODY as UHT leaves them for
//! the compiler. It proves the sources are valid C++ in that environment and use the C++
//! wrapper as it is; it cannot prove they link or behave inside Unreal (no Unreal here).
//! Skips without clang++, fails then under QUAVER_REQUIRE_TOOLS.

use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[test]
fn the_unreal_plugin_compiles_with_ues_macros_defined() {
    if Command::new("clang++").arg("--version").output().is_err() {
        assert!(std::env::var_os("QUAVER_REQUIRE_TOOLS").is_none(), "clang++ is missing (.ci/run installs clang)");
        eprintln!("skipped: no clang++");
        return;
    }
    let root = Path::new(ROOT);
    let plugin = root.join("bindings/unreal/Quaver/Source");
    let stand_in = root.join("tests/unreal/stand-in");
    let sources: Vec<_> = [
        "Quaver/Private/QuaverComponent.cpp",
        "Quaver/Private/QuaverModule.cpp",
        "QuaverEditor/Private/QuaverPortraitFactory.cpp",
        "QuaverEditor/Private/QuaverEditorModule.cpp",
    ]
    .iter()
    .map(|s| plugin.join(s))
    .collect();
    // Every .cpp of the plugin is in the list.
    for module in ["Quaver", "QuaverEditor"] {
        for entry in std::fs::read_dir(plugin.join(module).join("Private")).unwrap() {
            let path = entry.unwrap().path();
            assert!(sources.contains(&path), "{} is not compiled by this test", path.display());
        }
    }
    for source in &sources {
        let out = Command::new("clang++")
            .args(["-std=c++17", "-fsyntax-only", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Werror", "-fno-exceptions"])
            .arg("-include")
            .arg(stand_in.join("CoreMinimal.h"))
            .arg(format!("-I{}", stand_in.display()))
            .arg(format!("-I{}", stand_in.join("generated").display()))
            .arg(format!("-I{}", plugin.join("Quaver/Public").display()))
            .arg(format!("-I{}", plugin.join("QuaverEditor/Public").display()))
            .arg(format!("-I{}", root.join("include").display()))
            .arg(format!("-I{}", root.join("bindings/cpp").display()))
            .arg(source)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}:\n{}", source.display(), String::from_utf8_lossy(&out.stderr));
    }
    // The stand-in does define check as UE does: a wrapper that said check(...) would not
    // compile (the macro takes one argument and expands to a block, not an expression).
    let probe = std::env::temp_dir().join(format!("quaver-ue-probe-{}.cpp", std::process::id()));
    std::fs::write(&probe, "namespace quaver { inline int check(int s) { return s; } }\nint f() { return quaver::check(1); }\n").unwrap();
    let out = Command::new("clang++").args(["-std=c++17", "-fsyntax-only", "-include"]).arg(stand_in.join("CoreMinimal.h")).arg(&probe).output().unwrap();
    let _ = std::fs::remove_file(&probe);
    assert!(!out.status.success(), "the stand-in's check macro lets a function called check compile");
}

//! The C ABI as a C program sees it: the header compiles as C99 and C++17 with every
//! warning an error; C playback through `libquaver.a` is bit-identical to the Rust player;
//! the same under AddressSanitizer and UBSan; zero allocations; and the shipped archive
//! contains neither std nor an allocator.
//!
//! The library under test is built exactly as it ships (`cargo build --release -p
//! quaver`), in its own target directory, so the baker's std feature cannot leak in.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

#[path = "support/script.rs"]
mod script;

use quaver_bake::pack::{self, BasisLayout, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

struct Shipped {
    dir: PathBuf,
    archive: PathBuf,
    portrait: PathBuf,
    /// The same data with its basis in blocks, f32 and f16 (the reconstruction kernels).
    blocked: [PathBuf; 2],
    /// A few kilobytes: small enough to try every prefix under ASan in seconds.
    small_portrait: PathBuf,
}

fn shipped() -> &'static Shipped {
    static SHIPPED: OnceLock<Shipped> = OnceLock::new();
    SHIPPED.get_or_init(|| {
        let target = Path::new(ROOT).join("target/shipped");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--release", "-p", "quaver", "--target-dir"])
            .arg(&target)
            .current_dir(ROOT)
            .env_remove("RUSTFLAGS")
            .status()
            .expect("run cargo");
        assert!(status.success(), "cargo build --release -p quaver failed");
        let dir = target.join("c-tests");
        std::fs::create_dir_all(&dir).unwrap();
        let portrait = dir.join("synthetic.qvp");
        std::fs::write(&portrait, portrait_bytes()).unwrap();
        let small_portrait = dir.join("small.qvp");
        let spec = SyntheticSpec { vertices: 8, reduced_dim: 2, irfs_per_excitation: 2, samples: 4, ..Default::default() };
        std::fs::write(&small_portrait, pack::write(&synthetic(&spec).0, &every_section()).unwrap()).unwrap();
        let blocked = [("blocked.qvp", BasisLayout::Blocked), ("blocked-f16.qvp", BasisLayout::BlockedF16)].map(|(name, layout)| {
            let path = dir.join(name);
            std::fs::write(&path, pack::write(&synthetic(&with_strengths()).0, &every_section().with_basis(layout)).unwrap()).unwrap();
            path
        });
        Shipped { dir, archive: target.join("release/libquaver.a"), portrait, blocked, small_portrait }
    })
}

/// Every optional section, so the C tests reach normals and bounds too.
fn every_section() -> PackOptions {
    PackOptions::all()
}

/// The default synthetic portrait, its excitation 0 also baked at strengths 0.5 and 2
/// (entries 3 and 4) and mixed with excitation 2 at weight 0.5 (entry 5), so the
/// script's scaled hits and mixes blend.
fn portrait_bytes() -> Vec<u8> {
    pack::write(&synthetic(&with_strengths()).0, &every_section()).unwrap()
}

fn with_strengths() -> SyntheticSpec {
    SyntheticSpec { strengths: &[0.5, 2.0], mixes: &[0.5], ..Default::default() }
}

fn cc() -> String {
    std::env::var("CC").unwrap_or_else(|_| "cc".into())
}

fn cxx() -> String {
    std::env::var("CXX").unwrap_or_else(|_| "c++".into())
}

const STRICT: [&str; 4] = ["-Wall", "-Wextra", "-Wpedantic", "-Werror"];

/// Compiles tests/c/qv_test.c against the shipped archive with extra flags.
fn build_qv_test(name: &str, extra: &[&str]) -> PathBuf {
    let s = shipped();
    let exe = s.dir.join(name);
    let mut cmd = Command::new(cc());
    cmd.args(["-std=c99", "-D_POSIX_C_SOURCE=200112L", "-D_ISOC11_SOURCE", "-O1", "-g"])
        .args(STRICT)
        .arg(format!("-I{ROOT}/include"))
        .args(extra)
        .arg(format!("{ROOT}/tests/c/qv_test.c"))
        .arg(&s.archive)
        .arg("-lm")
        .arg("-o")
        .arg(&exe);
    run(&mut cmd);
    exe
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(out.status.success(), "{cmd:?} failed:\n{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn header_compiles_as_c99_and_cpp17_without_warnings() {
    let s = shipped();
    let src = format!("{ROOT}/tests/c/header_check.c");
    run(Command::new(cc()).args(["-std=c99"]).args(STRICT).arg(format!("-I{ROOT}/include")).args(["-c", &src, "-o"]).arg(s.dir.join("h99.o")));
    run(Command::new(cxx()).args(["-std=c++17", "-x", "c++"]).args(STRICT).arg(format!("-I{ROOT}/include")).args(["-c", &src, "-o"]).arg(s.dir.join("h17.o")));
}

fn rust_script_output() -> String {
    script::rust_script_output(&portrait_bytes())
}

#[test]
fn c_playback_is_bit_identical_to_the_rust_player() {
    let exe = build_qv_test("qv_test", &[]);
    let c_output = run(Command::new(&exe).arg("script").arg(&shipped().portrait).arg(script::SCRIPT));
    let rust_output = rust_script_output();
    assert_eq!(c_output.lines().count(), script::output_lines());
    assert!(c_output == rust_output, "C and Rust playback differ");
    run(Command::new(&exe).arg("errors").arg(&shipped().portrait));
    // The blocked bases, through the same script, and batches of players.
    for path in &shipped().blocked {
        let bytes = std::fs::read(path).unwrap();
        let c_output = run(Command::new(&exe).arg("script").arg(path).arg(script::SCRIPT));
        assert!(c_output == script::rust_script_output(&bytes), "C and Rust playback differ on {}", path.display());
        run(Command::new(&exe).arg("batch").arg(path));
    }
    run(Command::new(&exe).arg("batch").arg(&shipped().portrait));
    // A contact at each excitation's landing plays what qv_player_excite plays.
    for path in std::iter::once(&shipped().portrait).chain(&shipped().blocked) {
        let out = run(Command::new(&exe).arg("hits").arg(path));
        assert!(out.contains("excitations played as qv_player_excite"), "{out}");
    }
}

#[test]
fn c_abi_is_clean_under_address_and_undefined_behaviour_sanitizers() {
    let exe = build_qv_test("qv_test_asan", &["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]);
    let portrait = &shipped().portrait;
    let asan = [("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=1"), ("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")];
    run(Command::new(&exe).arg("errors").arg(portrait).envs(asan));
    let out = run(Command::new(&exe).arg("prefixes").arg(&shipped().small_portrait).envs(asan));
    assert!(out.contains("truncated prefixes rejected"));
    let c_output = run(Command::new(&exe).arg("script").arg(portrait).arg(script::SCRIPT).envs(asan));
    assert!(c_output == rust_script_output());
    for path in &shipped().blocked {
        run(Command::new(&exe).arg("script").arg(path).arg(script::SCRIPT).envs(asan));
        run(Command::new(&exe).arg("batch").arg(path).envs(asan));
    }
}

#[test]
fn no_allocation_from_portrait_open_on() {
    let wrap = "-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free";
    let exe = build_qv_test("qv_test_noalloc", &["-DQV_WRAP_ALLOC", wrap]);
    let out = run(Command::new(&exe).arg("noalloc").arg(&shipped().portrait));
    assert!(out.contains("0 allocations"), "{out}");
}

/// Symbols of the shipped archive, read with readelf (nm would hand Rust objects to an
/// LLVM plugin of another version): no std, no allocator, nothing but libc from outside.
#[test]
fn shipped_archive_contains_no_std_and_no_allocator() {
    let archive = &shipped().archive;
    let out = Command::new("readelf").args(["-sW", "--demangle"]).arg(archive).output().expect("readelf");
    assert!(out.status.success());
    let table = String::from_utf8_lossy(&out.stdout);
    // Columns: Num Value Size Type Bind Vis Ndx Name.
    let symbols: Vec<(&str, &str)> = table
        .lines()
        .filter_map(|l| {
            let cols: Vec<&str> = l.split_whitespace().collect();
            (cols.len() >= 8 && cols[0].ends_with(':')).then(|| (cols[6], cols[7]))
        })
        .collect();
    assert!(symbols.iter().any(|&(_, name)| name == "qv_portrait_open"), "readelf saw no symbols");
    for &(section, name) in &symbols {
        let defined = section != "UND";
        assert!(!(defined && name.starts_with("std::")), "shipped libquaver.a defines {name}: std leaked in");
        assert!(!name.contains("__rust_alloc") && !name.contains("__rust_dealloc"), "allocator symbol {name}");
        let allocator = ["malloc", "calloc", "realloc", "free", "posix_memalign", "aligned_alloc"];
        assert!(defined || !allocator.contains(&name), "shipped libquaver.a calls {name}");
    }
}

/// The ABI growth rule (README, "C ABI"): a C program built against the frozen v0.1
/// header, and never edited since, runs unchanged against this library.
#[test]
fn a_program_built_against_the_frozen_v0_1_header_still_runs() {
    let s = shipped();
    let exe = s.dir.join("abi_v0_1");
    let mut cmd = Command::new(cc());
    cmd.args(["-std=c99", "-D_POSIX_C_SOURCE=200112L", "-D_ISOC11_SOURCE", "-O1", "-g"])
        .args(STRICT)
        .arg(format!("-I{ROOT}/tests/abi/v0.1"))
        .arg(format!("{ROOT}/tests/abi/v0.1/program.c"))
        .arg(&s.archive)
        .arg("-lm")
        .arg("-o")
        .arg(&exe);
    run(&mut cmd);
    let c_output = run(Command::new(&exe).arg("script").arg(&s.portrait).arg(script::SCRIPT_V0_1));
    assert!(c_output == script::rust_output(&portrait_bytes(), script::SCRIPT_V0_1), "a v0.1 program plays back differently");
    run(Command::new(&exe).arg("errors").arg(&s.portrait));
}

/// The header only grows: every struct, enum value, constant and function of the frozen
/// v0.1 header is in include/quaver.h with the same text.
#[test]
fn the_header_only_grows_from_the_frozen_v0_1_header() {
    let frozen = header_items(&std::fs::read_to_string(format!("{ROOT}/tests/abi/v0.1/quaver.h")).unwrap());
    let current = header_items(&std::fs::read_to_string(format!("{ROOT}/include/quaver.h")).unwrap());
    assert!(frozen.len() > 40, "parsed only {} items of the frozen header: {frozen:#?}", frozen.len());
    for item in &frozen {
        assert!(current.contains(item), "include/quaver.h changed or dropped, from the v0.1 header:\n  {item}");
    }
}

/// Declarations of a cbindgen header, comments dropped and whitespace collapsed: each
/// `#define`, each enumerator of an enum (so enums may gain values), and every other
/// top-level declaration up to its `;` (a struct with its whole body).
fn header_items(text: &str) -> Vec<String> {
    let mut code = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("/*") {
        code.push_str(&rest[..start]);
        rest = rest[start..].find("*/").map_or("", |end| &rest[start + end + 2..]);
    }
    code.push_str(rest);
    let mut items = Vec::new();
    let mut statement = String::new();
    let mut depth = 0;
    let mut enum_name: Option<String> = None;
    for line in code.lines().map(|l| l.split("//").next().unwrap_or("").trim()) {
        // The `extern "C" {` wrapper of the C++ guard does not nest declarations.
        if line.starts_with("extern \"C\"") || line == "}" {
            continue;
        }
        if line.starts_with('#') {
            if line.starts_with("#define QV_") {
                items.push(line.split_whitespace().collect::<Vec<_>>().join(" "));
            }
            continue;
        }
        if line.starts_with("enum ") && depth == 0 {
            enum_name = Some(line.to_string());
            statement.clear();
        }
        for ch in line.chars() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                _ => {}
            }
        }
        if let Some(name) = &enum_name {
            if let Some(value) = line.strip_suffix(',').filter(|l| l.contains('=')) {
                items.push(format!("{name} :: {value}"));
            }
            if line.starts_with("};") {
                enum_name = None;
            }
            continue;
        }
        statement.push_str(line);
        statement.push(' ');
        if depth == 0 && line.ends_with(';') {
            items.push(statement.split_whitespace().collect::<Vec<_>>().join(" "));
            statement.clear();
        }
    }
    items
}

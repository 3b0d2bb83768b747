//! What an engine programmer gets: the release archive from `.ci/package`, and from it
//! alone (no cargo on PATH) the C and C++ samples build with CMake and run on a real
//! baked portrait; a C program links through pkg-config; the C++ wrapper passes with g++
//! and clang++, with and without exceptions; the C# binding (Mono) plays bit-identically
//! to the Rust player and allocates nothing per frame, and the Unity component compiles;
//! the shaders validate (naga).
//!
//! A tool that is not installed (cmake, clang++, mcs/mono, pkg-config) skips its test
//! with a message; with QUAVER_REQUIRE_TOOLS=1 (set by .ci/run) a missing tool fails.

#[path = "support/script.rs"]
mod script;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use quaver_bake::pack::{self, PackOptions};
use quaver_bake::synthetic::{synthetic, SyntheticSpec};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// PATH for commands that must not need Rust: the system's, without ~/.cargo/bin.
const SYSTEM_PATH: &str = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin";

struct Package {
    /// The unpacked archive: include/, lib/, bindings/, samples/.
    root: PathBuf,
    work: PathBuf,
    /// A beam baked by the real pipeline (tets, normals, bounds, names).
    baked: PathBuf,
    /// The synthetic portrait of the C tests, for bit-for-bit comparison.
    synthetic: PathBuf,
}

/// The baker's tiny test beam (one excitation, "tip").
const BEAM: &str = include_str!("../bake/tests/scenes/tiny_beam.toml");

fn package() -> &'static Package {
    static PACKAGE: OnceLock<Package> = OnceLock::new();
    PACKAGE.get_or_init(|| {
        let target = Path::new(ROOT).join("target/shipped");
        let work = target.join("embedding");
        let _ = std::fs::remove_dir_all(&work);
        std::fs::create_dir_all(&work).unwrap();
        let out =
            run(Command::new("bash").arg(".ci/package").arg(work.join("package")).current_dir(ROOT).env("CARGO_TARGET_DIR", &target).env_remove("RUSTFLAGS"));
        let staged = PathBuf::from(out.trim().lines().last().expect("package prints its folder"));
        // Unpack the archive itself, so the tests use exactly what ships.
        let archive = staged.with_file_name(format!("{}.tar.gz", staged.file_name().unwrap().to_string_lossy()));
        let unpacked = work.join("unpacked");
        std::fs::create_dir_all(&unpacked).unwrap();
        run(Command::new("tar").arg("-xzf").arg(&archive).arg("-C").arg(&unpacked));
        let root = unpacked.join(staged.file_name().unwrap());

        let scene = quaver_bake::scene::Scene::parse(BEAM, Path::new("beam.toml")).unwrap();
        let baked = work.join("beam.qvp");
        quaver_bake::bake::bake(&scene, Path::new("."), &baked, quaver_bake::bake::BakeOptions { shard: None, quiet: true }).unwrap();
        let synthetic_path = work.join("synthetic.qvp");
        std::fs::write(&synthetic_path, synthetic_bytes()).unwrap();
        Package { root, work, baked, synthetic: synthetic_path }
    })
}

/// Excitation 0 also baked at strengths 0.5 and 2 (entries 3 and 4), for the scaled hits.
fn synthetic_bytes() -> Vec<u8> {
    // With a render asset, so the Unity component rebuilds submeshes, UVs and tangents.
    pack::write(&synthetic(&SyntheticSpec { strengths: &[0.5, 2.0], mixes: &[0.5], render: true, ..Default::default() }).0, &PackOptions::all()).unwrap()
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(out.status.success(), "{cmd:?} failed ({}):\n{}\n{}", out.status, String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// True when `tool` runs; otherwise says the test is skipped, or fails under CI.
fn have(tool: &str) -> bool {
    let found = Command::new("sh").arg("-c").arg(format!("command -v {tool}")).output().is_ok_and(|o| o.status.success());
    if !found {
        assert!(std::env::var_os("QUAVER_REQUIRE_TOOLS").is_none(), "{tool} is not installed and QUAVER_REQUIRE_TOOLS is set");
        println!("skipped: {tool} is not installed (CI installs it and sets QUAVER_REQUIRE_TOOLS=1)");
    }
    found
}

/// Configures and builds one sample with CMake, finding quaver only through the archive.
fn cmake_sample(name: &str) -> PathBuf {
    let p = package();
    let build = p.work.join(format!("build-{name}"));
    let source = p.root.join("samples").join(name);
    run(Command::new("cmake")
        .arg("-S")
        .arg(&source)
        .arg("-B")
        .arg(&build)
        .arg(format!("-DCMAKE_PREFIX_PATH={}", p.root.display()))
        .arg("-DCMAKE_BUILD_TYPE=Release")
        .env("PATH", SYSTEM_PATH));
    run(Command::new("cmake").arg("--build").arg(&build).env("PATH", SYSTEM_PATH));
    build
}

fn obj_counts(path: &Path) -> (usize, usize, usize, String) {
    let text = std::fs::read_to_string(path).unwrap();
    let count = |prefix: &str| text.lines().filter(|l| l.starts_with(prefix)).count();
    let first_vertex = text.lines().find(|l| l.starts_with("v ")).unwrap_or("").to_string();
    (count("v "), count("vn "), count("f "), text.lines().filter(|l| l.starts_with("v ")).collect::<Vec<_>>().join("\n") + &first_vertex)
}

#[test]
fn c_sample_builds_from_the_archive_with_cmake_alone_and_writes_an_obj_sequence() {
    if !have("cmake") {
        return;
    }
    let p = package();
    let exe = cmake_sample("c").join("quaver_obj");
    let frames = p.work.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let out = run(Command::new(&exe).arg(&p.baked).arg(&frames).arg("90"));
    println!("{out}");
    let bytes = quaver_bake::aligned::AlignedBytes::new(&std::fs::read(&p.baked).unwrap());
    let portrait = quaver::Portrait::open(&bytes).unwrap();
    let (v, t) = (portrait.meta().vertex_count as usize, portrait.triangles().unwrap().count());
    let first = obj_counts(&frames.join("frame_0000.obj"));
    let moving = obj_counts(&frames.join("frame_0010.obj"));
    assert_eq!((first.0, first.1, first.2), (v, v, t), "vertices, normals, faces of frame 0");
    assert!(frames.join("frame_0089.obj").exists() && !frames.join("frame_0090.obj").exists());
    assert_ne!(first.3, moving.3, "the mesh does not move after an excitation");
}

#[test]
fn cpp_sample_builds_with_cmake_alone_and_many_threads_match_one() {
    if !have("cmake") {
        return;
    }
    let exe = cmake_sample("cpp").join("quaver_crowd");
    let out = run(Command::new(&exe).arg(&package().baked).arg("64").arg("4").arg("60"));
    println!("{out}");
    assert!(out.contains("; identical"), "{out}");
}

#[test]
fn pkg_config_gives_the_flags_to_link_a_c_program() {
    if !have("pkg-config") {
        return;
    }
    let p = package();
    let pc = p.root.join("lib/pkgconfig");
    // The README's line: cflags, then the static libs between -Bstatic and -Bdynamic (a
    // -lquaver outside them would pick the shared library).
    let cflags = run(Command::new("pkg-config").args(["--cflags", "quaver"]).env("PKG_CONFIG_PATH", &pc));
    let libs = run(Command::new("pkg-config").args(["--libs", "--static", "quaver"]).env("PKG_CONFIG_PATH", &pc));
    let exe = p.work.join("quaver_obj_pc");
    let mut cc = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()));
    cc.args(["-std=c11", "-O2"])
        .arg(p.root.join("samples/c/main.c"))
        .args(cflags.split_whitespace())
        .arg("-Wl,-Bstatic")
        .args(libs.split_whitespace())
        .arg("-Wl,-Bdynamic")
        .arg("-Wl,--gc-sections")
        .arg("-o")
        .arg(&exe);
    run(&mut cc);
    let frames = p.work.join("frames-pc");
    std::fs::create_dir_all(&frames).unwrap();
    assert!(run(Command::new(&exe).arg(&p.baked).arg(&frames).arg("3")).contains("wrote 3 frames"));
}

#[test]
fn cpp_wrapper_passes_with_gxx_and_clangxx_with_and_without_exceptions() {
    let p = package();
    let mut compilers = vec!["g++"];
    if have("clang++") {
        compilers.push("clang++");
    }
    for compiler in compilers {
        for exceptions in ["-fexceptions", "-fno-exceptions"] {
            let exe = p.work.join(format!("wrapper-{compiler}{exceptions}"));
            run(Command::new(compiler)
                .args(["-std=c++17", "-O1", "-g", "-Wall", "-Wextra", "-Wpedantic", "-Werror", exceptions])
                .arg(format!("-I{}", p.root.join("include").display()))
                .arg(format!("{ROOT}/tests/cpp/wrapper_test.cpp"))
                .arg(p.root.join("lib/libquaver.a"))
                .arg("-o")
                .arg(&exe));
            let out = run(Command::new(&exe).arg(&p.synthetic));
            assert!(out.contains("all checks passed"), "{compiler} {exceptions}: {out}");
        }
    }
}

#[test]
fn csharp_binding_plays_bit_identically_and_allocates_nothing_per_frame() {
    if !(have("mcs") && have("mono")) {
        return;
    }
    let p = package();
    let lib = p.root.join("lib");
    let binding = p.root.join("bindings/csharp/Quaver.cs");
    let test_exe = p.work.join("QuaverTest.exe");
    run(Command::new("mcs").arg(format!("-out:{}", test_exe.display())).arg(&binding).arg(format!("{ROOT}/tests/csharp/QuaverTest.cs")));
    let mono = |args: &[&std::ffi::OsStr]| run(Command::new("mono").args(args).env("LD_LIBRARY_PATH", &lib));
    let output = mono(&[test_exe.as_os_str(), "script".as_ref(), p.synthetic.as_os_str(), script::SCRIPT.as_ref()]);
    assert_eq!(output.lines().count(), script::output_lines());
    assert!(output == script::rust_script_output(&synthetic_bytes()), "C# and Rust playback differ");
    let checks = mono(&[test_exe.as_os_str(), "checks".as_ref(), p.synthetic.as_os_str()]);
    assert!(checks.contains("0 managed bytes allocated"), "{checks}");
    // The console sample, on the baked beam, by excitation name.
    let sample_exe = p.work.join("QuaverSample.exe");
    run(Command::new("mcs").arg(format!("-out:{}", sample_exe.display())).arg(&binding).arg(p.root.join("samples/csharp/Program.cs")));
    let out = mono(&[sample_exe.as_os_str(), p.baked.as_os_str(), "tip".as_ref()]);
    println!("{out}");
    assert_eq!(out.lines().filter(|l| l.contains("largest displacement")).count(), 10, "{out}");
    // The Unity package (from the archive, its binding a real copy): every asset has its
    // .meta; runtime, editor and sample compile against stand-ins for the UnityEngine and
    // UnityEditor members they use; the component plays under mono without allocating.
    let unity = p.root.join("bindings/unity");
    assert!(!std::fs::symlink_metadata(unity.join("Runtime/Quaver.cs")).unwrap().file_type().is_symlink(), "the archive holds a link, not the binding");
    unity_metas(&unity);
    let component = p.work.join("UnityComponentTest.exe");
    let cs = |dir: &str| -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> =
            std::fs::read_dir(unity.join(dir)).unwrap().map(|e| e.unwrap().path()).filter(|f| f.extension().is_some_and(|x| x == "cs")).collect();
        files.sort();
        files
    };
    run(Command::new("mcs")
        .arg(format!("-out:{}", component.display()))
        .arg(format!("{ROOT}/tests/csharp/UnityEngineStub.cs"))
        .arg(format!("{ROOT}/tests/csharp/UnityComponentTest.cs"))
        .args(cs("Runtime"))
        .args(cs("Editor"))
        .args(cs("Samples~/Demo")));
    let out = mono(&[component.as_os_str(), p.synthetic.as_os_str()]);
    assert!(out.contains("0 managed bytes allocated"), "{out}");
    // The native library the archive put in Plugins/ comes with its import settings.
    let library = unity.join("Plugins/Linux/x86_64/libquaver.so");
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        assert!(library.is_file(), "{} is missing", library.display());
        let meta = std::fs::read_to_string(unity.join("Plugins/Linux/x86_64/libquaver.so.meta")).unwrap();
        assert!(meta.contains("PluginImporter:") && meta.contains("OS: Linux") && meta.contains("Standalone: Linux64"), "{meta}");
    }
}

/// Every file and folder of a Unity package (but those in `~` folders) has a `.meta`
/// beside it with a GUID of 32 hex digits that no other asset has.
fn unity_metas(package: &Path) {
    let mut guids = std::collections::BTreeMap::new();
    let mut stack = vec![package.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_str().unwrap().to_string();
            if name.ends_with(".meta") || name.starts_with('.') {
                continue;
            }
            if path.is_dir() && name.ends_with('~') {
                continue; // Unity ignores these folders
            }
            let meta = PathBuf::from(format!("{}.meta", path.display()));
            let text = std::fs::read_to_string(&meta).unwrap_or_else(|_| panic!("{} has no .meta (copy a neighbour's and give it a new GUID)", path.display()));
            let guid = text.lines().find_map(|l| l.strip_prefix("guid: ")).unwrap_or_else(|| panic!("{}: no guid", meta.display())).to_string();
            assert!(guid.len() == 32 && guid.chars().all(|c| c.is_ascii_hexdigit()), "{}: guid {guid}", meta.display());
            assert!(text.starts_with("fileFormatVersion: 2"), "{}", meta.display());
            if let Some(other) = guids.insert(guid.clone(), path.clone()) {
                panic!("{} and {} share the GUID {guid}", other.display(), path.display());
            }
            if path.is_dir() {
                assert!(text.contains("folderAsset: yes"), "{}", meta.display());
                stack.push(path);
            }
        }
    }
    assert!(guids.len() >= 15, "only {} assets", guids.len());
}

#[test]
fn shaders_validate_and_bind_the_layout_qv_portrait_basis_describes() {
    let dir = Path::new(ROOT).join("bindings/shaders");
    let validate = |module: &naga::Module, what: &str| {
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
            .validate(module)
            .unwrap_or_else(|e| panic!("{what} does not validate: {e:?}"));
    };
    let wgsl = std::fs::read_to_string(dir.join("quaver.wgsl")).unwrap();
    let module = naga::front::wgsl::parse_str(&wgsl).unwrap_or_else(|e| panic!("quaver.wgsl: {}", e.emit_to_string(&wgsl)));
    validate(&module, "quaver.wgsl");
    let entry_points: Vec<&str> = module.entry_points.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(entry_points, ["vs_main", "vs_main_normals", "vs_main_transfer", "cs_positions", "vs_main_ring"]);
    let glsl = std::fs::read_to_string(dir.join("quaver.vert.glsl")).unwrap();
    let parse_glsl = |normals: bool| {
        let mut options = naga::front::glsl::Options::from(naga::ShaderStage::Vertex);
        if normals {
            options.defines.insert("QUAVER_NORMALS".into(), "1".into());
            options.defines.insert("QUAVER_TRANSFER".into(), "1".into());
        }
        let m = naga::front::glsl::Frontend::default().parse(&options, &glsl).unwrap_or_else(|e| panic!("quaver.vert.glsl: {}", e.emit_to_string(&glsl)));
        validate(&m, if normals { "quaver.vert.glsl with QUAVER_NORMALS and QUAVER_TRANSFER" } else { "quaver.vert.glsl" });
        m
    };
    let glsl_module = parse_glsl(false);
    let glsl_normals = parse_glsl(true);
    assert!(glsl_normals.global_variables.len() > glsl_module.global_variables.len(), "QUAVER_NORMALS binds the normal basis");
    // Both bind U as u32 words in binding 0 of group 0 (f32 elements are words, f16
    // elements two per word, as qv_portrait_basis_layout describes the bytes), p_rest and
    // q as f32 arrays in 1 and 2, the normal basis in 4 and 5, the transfer in 6 to 8 (all stride 4).
    for (name, m, bindings) in [
        ("wgsl", &module, vec![0, 1, 2, 4, 5, 6, 7, 8]),
        ("glsl", &glsl_module, vec![0, 1, 2]),
        ("glsl+normals+transfer", &glsl_normals, vec![0, 1, 2, 4, 5, 6, 7, 8]),
    ] {
        for binding in bindings {
            let var = m.global_variables.iter().find(|(_, v)| v.binding.as_ref().is_some_and(|b| b.group == 0 && b.binding == binding));
            let (_, var) = var.unwrap_or_else(|| panic!("{name}: nothing bound at 0/{binding}"));
            let element = match &m.types[var.ty].inner {
                naga::TypeInner::Array { base, stride, .. } => Some((*base, *stride)),
                naga::TypeInner::Struct { members, .. } => match &m.types[members[0].ty].inner {
                    naga::TypeInner::Array { base, stride, .. } => Some((*base, *stride)),
                    _ => None,
                },
                _ => None,
            };
            let (base, stride) = element.unwrap_or_else(|| panic!("{name}: binding {binding} is not an array"));
            assert_eq!(stride, 4, "{name}: binding {binding}");
            let want = if binding == 0 { naga::Scalar::U32 } else { naga::Scalar::F32 };
            assert!(matches!(m.types[base].inner, naga::TypeInner::Scalar(s) if s == want), "{name}: binding {binding} is not {want:?}");
        }
    }
    // The HLSL mirrors them, and compiles (glslang's HLSL front end, both entry points).
    let hlsl = std::fs::read_to_string(dir.join("quaver.hlsl")).unwrap();
    if have("glslangValidator") {
        let work = Path::new(ROOT).join("target/shipped/shaders");
        std::fs::create_dir_all(&work).unwrap();
        for (entry, stage) in
            [("vs_main", "vert"), ("vs_main_normals", "vert"), ("vs_main_transfer", "vert"), ("cs_positions", "comp"), ("vs_main_ring", "vert")]
        {
            run(Command::new("glslangValidator")
                .args(["-D", "-S", stage, "-e", entry, "-V", "-o"])
                .arg(work.join(format!("{entry}.spv")))
                .arg(dir.join("quaver.hlsl")));
        }
        // The GLSL ES 3.00 library (WebGL2; what `quaver view` draws through) compiles
        // under glslang's ES front end, with and without its options, in a vertex
        // shader that calls every function.
        let es3 = std::fs::read_to_string(dir.join("quaver.es3.glsl")).unwrap();
        for (name, defines) in [
            ("es3", ""),
            ("es3-normals-transfer", "#define QUAVER_NORMALS 1\n#define QUAVER_TRANSFER 1\n#define QUAVER_TRANSFER_RANK 5\n#define QUAVER_VERTEX_COUNT 100\n"),
            ("es3-ring", "#define QUAVER_RING 1\n"),
        ] {
            let mut main = String::from("in vec3 rest;\nin vec4 rest_tangent;\nvoid main() {\n    vec3 p = quaver_position(gl_VertexID, rest);\n");
            if defines.contains("QUAVER_NORMALS") {
                main += "    p += quaver_normal(gl_VertexID, rest) * quaver_ambient_occlusion(gl_VertexID, 0.5);\n";
            }
            if defines.contains("QUAVER_RING") {
                main += "    vec3 n = quaver_ring_normal(gl_VertexID);\n    p += n + quaver_ring_tangent(gl_VertexID, n, rest_tangent).xyz;\n";
            }
            main += "    gl_Position = vec4(p, 1.0);\n}\n";
            let source = format!("#version 300 es\nprecision highp float;\nprecision highp int;\n#define QUAVER_R 7\n{defines}{es3}\n{main}");
            let path = work.join(format!("{name}.vert"));
            std::fs::write(&path, source).unwrap();
            run(Command::new("glslangValidator").arg(&path));
        }
    }
    for needle in [
        "float quaver_element(uint v, uint i, uint a)",
        "float3 quaver_position(uint v)",
        "float3 quaver_normal(uint v)",
        "register(t0)",
        "register(t1)",
        "register(t2)",
        "register(t3)",
        "register(t4)",
        "SV_VertexID",
        "vs_main_normals",
        "float quaver_ambient_occlusion(uint v)",
        "register(t7)",
        "vs_main_transfer",
        "float3 quaver_ring_normal(uint v)",
        "float4 quaver_ring_tangent(uint v, float3 n)",
        "cs_positions",
        "vs_main_ring",
    ] {
        assert!(hlsl.contains(needle), "quaver.hlsl lacks {needle}");
    }
}

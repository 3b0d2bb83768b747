//! `quaver export`: a portrait as a glTF with morph targets, judged by tools no one here
//! wrote. The Khronos glTF-Validator finds no error and no warning; three.js (its
//! GLTFLoader, in headless Chromium) and Blender (its glTF importer, headless) compute
//! the player's positions from the morph weights on every frame of a script with hits
//! of every excitation, to 1e-5 of the bounding-box diagonal; the source asset's vertex
//! order, UVs and materials come back. A tool this machine lacks skips its test with a
//! message, and fails it under QUAVER_REQUIRE_TOOLS (as .ci/run sets).

#[path = "../../bake/tests/support/textured.rs"]
mod textured;

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use quaver::Portrait;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::asset;
use quaver_bake::bake::{bake, BakeOptions};
use quaver_bake::hits::{self, HitScript};
use quaver_bake::scene::Scene;
use quaver_cli::view::chrome::{self, Chrome};
use serde_json::Value;

/// Positions agree to this fraction of the bounding-box diagonal (the issue's bar; f32
/// sums of r products in another order differ by ~1e-7).
const TOLERANCE: f64 = 1e-5;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Skips (returns false) when `what` is missing, or fails under QUAVER_REQUIRE_TOOLS.
fn have(found: bool, what: &str, install: &str) -> bool {
    if !found {
        assert!(std::env::var_os("QUAVER_REQUIRE_TOOLS").is_none(), "{what} is missing: {install} (.ci/run does)");
        eprintln!("skipped: {what} is missing ({install})");
    }
    found
}

fn node_tools() -> bool {
    let node = Command::new("node").arg("--version").output().is_ok_and(|o| o.status.success());
    have(
        node && root().join("tests/js/node_modules/gltf-validator").is_dir() && root().join("tests/js/node_modules/three").is_dir(),
        "node with tests/js's packages",
        "npm ci --prefix tests/js",
    )
}

/// A portrait baked from the textured asset in `form` ("gltf" or "obj"), once per run.
struct Baked {
    dir: PathBuf,
    portrait: PathBuf,
    scene: PathBuf,
    source: PathBuf,
}

fn baked(form: &'static str) -> &'static Baked {
    static GLTF: OnceLock<Baked> = OnceLock::new();
    static OBJ: OnceLock<Baked> = OnceLock::new();
    let cell = if form == "gltf" { &GLTF } else { &OBJ };
    cell.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("export").join(form);
        let _ = std::fs::remove_dir_all(&dir);
        let files = textured::write(&dir);
        let source = if form == "gltf" { files.gltf } else { files.obj };
        let scene = dir.join("jelly.toml");
        std::fs::write(&scene, textured::scene(source.file_name().unwrap().to_str().unwrap())).unwrap();
        let portrait = dir.join("jelly.qvp");
        bake(&Scene::load(&scene).unwrap(), &dir, &portrait, BakeOptions { quiet: true, ..Default::default() }).unwrap();
        Baked { dir, portrait, scene, source }
    })
}

/// A script with hits of every excitation: alone, dense, and one between the two.
fn script(dir: &Path) -> PathBuf {
    let path = dir.join("hits.toml");
    let text = "fps = 30\nduration_s = 2.0\n\
        [[hits]]\nat_s = 0.1\nexcitation = \"push\"\n\
        [[hits]]\nat_s = 0.6\nexcitation = \"shove\"\n\
        [[hits]]\nat_s = 0.75\nexcitation = \"push\"\nstrength = 1.0\n\
        [[hits]]\nat_s = 1.3\nexcitation = \"shove\"\nmix_with = \"push\"\nweight = 0.4\n";
    std::fs::write(&path, text).unwrap();
    path
}

/// The player's q and positions on every frame of the script at `script_path`.
fn played(portrait_path: &Path, script_path: &Path) -> (Vec<Vec<f32>>, Vec<Vec<f32>>, f64) {
    let bytes = AlignedBytes::new(&std::fs::read(portrait_path).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    let script = HitScript::load(script_path).unwrap();
    let calls = script.calls(&hits::names(&p), script_path).unwrap();
    let q = hits::play(&p, &calls, script.fps, script.frames()).unwrap().q;
    let v = p.meta().vertex_count;
    let positions = q
        .iter()
        .map(|q| {
            let mut xyz = vec![0.0f32; 3 * v as usize];
            quaver::reconstruct(&p, q, 0, v, &mut xyz).unwrap();
            xyz
        })
        .collect();
    let rest = p.rest_positions();
    let (lo, hi) = rest
        .chunks_exact(3)
        .fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), c| (std::array::from_fn(|a| lo[a].min(c[a] as f64)), std::array::from_fn(|a| hi[a].max(c[a] as f64))));
    let diagonal = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    (q, positions, diagonal)
}

fn export(b: &Baked, name: &str, script: Option<&Path>) -> PathBuf {
    let out = b.dir.join(name);
    quaver_bake::export::run(&b.portrait, &out, Some(&b.scene), script, &mut |line| println!("{line}")).unwrap();
    out
}

/// The validator's report of `file`.
fn validate(file: &Path) -> Value {
    let out = Command::new("node").arg(root().join("tests/js/validate.mjs")).arg(file).output().unwrap();
    assert!(out.status.success(), "validator: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn assert_valid(file: &Path) {
    let report = validate(file);
    let issues = &report["issues"];
    let summary = format!(
        "{}: {} errors, {} warnings, {} infos, {} hints",
        file.display(),
        issues["numErrors"],
        issues["numWarnings"],
        issues["numInfos"],
        issues["numHints"]
    );
    let infos: Vec<&str> =
        issues["messages"].as_array().unwrap().iter().filter(|m| m["severity"].as_u64() == Some(2)).filter_map(|m| m["code"].as_str()).collect();
    println!("{summary} {infos:?}");
    let serious: Vec<&Value> = issues["messages"].as_array().unwrap().iter().filter(|m| m["severity"].as_u64().unwrap() <= 1).collect();
    assert!(serious.is_empty(), "{summary}: {serious:#?}");
}

#[test]
fn the_khronos_validator_finds_no_error_and_no_warning() {
    if !node_tools() {
        return;
    }
    let script = script(&baked("gltf").dir);
    for form in ["gltf", "obj"] {
        let b = baked(form);
        assert_valid(&export(b, "export.glb", Some(&script)));
        assert_valid(&export(b, "export.gltf", None));
    }
    // The demo scene (a procedural plant: no asset, strength levels, a force), with a
    // small library so the test bakes in seconds.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("export").join("demo");
    std::fs::create_dir_all(&dir).unwrap();
    let text = quaver_bake::demo::SCENE
        .replace("walks = 32", "walks = 2")
        .replace("tuning_scripts = 16", "tuning_scripts = 0")
        .replace("transfer = true", "transfer = false");
    let scene = Scene::parse(&text, &dir.join("demo.toml")).unwrap();
    let portrait = dir.join("demo.qvp");
    bake(&scene, &dir, &portrait, BakeOptions { quiet: true, ..Default::default() }).unwrap();
    let out = dir.join("demo.glb");
    quaver_bake::export::run(&portrait, &out, None, None, &mut |line| println!("{line}")).unwrap();
    assert_valid(&out);
}

#[test]
fn the_export_keeps_the_sources_vertex_order_uvs_and_materials() {
    for form in ["gltf", "obj"] {
        let b = baked(form);
        let out = export(b, "roundtrip.glb", None);
        let source = asset::load(&b.source).unwrap();
        let back = asset::load(&out).unwrap();
        assert_eq!(back.primitives.len(), source.primitives.len(), "{form}");
        assert_eq!(back.materials.iter().map(|m| &m.name).collect::<Vec<_>>(), source.materials.iter().map(|m| &m.name).collect::<Vec<_>>(), "{form}");
        for (a, s) in back.primitives.iter().zip(&source.primitives) {
            // Vertex order: each vertex where the source has it (the rest positions are the
            // embedding's, equal to f32 rounding).
            assert_eq!(a.positions.len(), s.positions.len(), "{form} {}", s.label);
            for (x, y) in a.positions.iter().zip(&s.positions) {
                assert!((*x - *y).length() < 1e-6, "{form} {}: {x} against {y}", s.label);
            }
            assert_eq!(a.texcoords, s.texcoords, "{form} {}: UVs to the bit", s.label);
            assert_eq!(a.triangles, s.triangles, "{form} {}", s.label);
            assert_eq!(a.normals, s.normals, "{form} {}", s.label);
            assert_eq!(a.material, s.material, "{form} {}", s.label);
        }
        // The weight scales in the extras are the player's, which engines read through
        // qv_portrait_morph_weight_scales.
        let glb = std::fs::read(&out).unwrap();
        let json: Value = serde_json::from_slice(&gltf::Glb::from_slice(&glb).unwrap().json).unwrap();
        let bytes = AlignedBytes::new(&std::fs::read(&b.portrait).unwrap());
        let p = Portrait::open(&bytes).unwrap();
        let mut scales = vec![0.0f32; p.reduced_dim()];
        quaver::morph::weight_scales(&p, &mut scales).unwrap();
        let extras: Vec<f32> = json["meshes"][0]["extras"]["quaver"]["weight_scale"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
        assert_eq!(extras, scales, "{form}: weight scales");
        // The texture comes back byte for byte.
        let image = |a: &asset::Asset| match &a.gltf {
            Some(t) => t.images.first().map(|i| i.0.clone()),
            None => None,
        };
        assert_eq!(image(&back), Some(textured::checker_png()), "{form}");
    }
}

/// Serves `root` over HTTP on 127.0.0.1 (GETs only), forever, on a thread.
fn serve(root: PathBuf) -> std::net::SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let root = root.clone();
            std::thread::spawn(move || {
                let mut reader = BufReader::new(stream.try_clone().unwrap());
                let mut line = String::new();
                if reader.read_line(&mut line).is_err() {
                    return;
                }
                while let Ok(n) = reader.read_line(&mut String::new()) {
                    if n <= 2 {
                        break;
                    }
                }
                let path = line.split_whitespace().nth(1).unwrap_or("/").split('?').next().unwrap_or("/").trim_start_matches('/').to_string();
                let file = root.join(&path);
                let mut stream = stream;
                match std::fs::read(&file) {
                    Ok(body) if !path.contains("..") => {
                        let kind = match file.extension().and_then(|e| e.to_str()) {
                            Some("html") => "text/html",
                            Some("js" | "mjs") => "text/javascript",
                            Some("glb") => "model/gltf-binary",
                            _ => "application/octet-stream",
                        };
                        let _ = write!(stream, "HTTP/1.1 200 OK\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n", body.len());
                        let _ = stream.write_all(&body);
                    }
                    _ => {
                        let _ = write!(stream, "HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
                    }
                }
            });
        }
    });
    addr
}

fn max_error(a: &[f32], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(&x, &y)| (x as f64 - y).abs()).fold(0.0, f64::max)
}

#[test]
fn three_js_plays_the_export_as_the_player_does() {
    if !node_tools() || !have(chrome::find().is_some(), "Chromium", "apt-get install chromium") {
        return;
    }
    let b = baked("gltf");
    let script = script(&b.dir);
    let out = export(b, "export.glb", None);
    let (q, positions, diagonal) = played(&b.portrait, &script);
    // The page, three's files and the export under one root.
    let site = b.dir.join("site");
    let _ = std::fs::remove_dir_all(&site);
    std::fs::create_dir_all(&site).unwrap();
    std::fs::copy(root().join("tests/js/three_export.html"), site.join("index.html")).unwrap();
    std::fs::copy(&out, site.join("export.glb")).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(root().join("tests/js/node_modules"), site.join("node_modules")).unwrap();
    let addr = serve(site.clone());
    let mut browser = Chrome::launch(800, 600).unwrap();
    browser.navigate(&format!("http://{addr}/index.html?file=/export.glb")).unwrap();
    browser.wait_for("window.quaver && (window.quaver.ready || window.quaver.error !== null)", Duration::from_secs(60)).unwrap();
    assert_eq!(browser.eval("window.quaver.error").unwrap(), Value::Null);
    let facts = browser.eval("[window.quaver.meshes, window.quaver.targets, window.quaver.materials, window.quaver.textured]").unwrap();
    let r = q[0].len();
    assert_eq!(facts, serde_json::json!([2, r, ["skin", "cap"], [true, false]]), "three.js's view of the export");
    let mut worst = 0.0f64;
    for (k, chunk) in q.chunks(10).enumerate() {
        let answer = browser.eval(&format!("window.quaver.positions({})", serde_json::to_string(chunk).unwrap())).unwrap();
        for (i, frame) in answer.as_array().unwrap().iter().enumerate() {
            let theirs: Vec<f64> = frame.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            worst = worst.max(max_error(&positions[10 * k + i], &theirs));
        }
    }
    println!("three.js against the player over {} frames: largest difference {:.2e} of the diagonal", q.len(), worst / diagonal);
    assert!(worst <= TOLERANCE * diagonal, "three.js differs from the player by {:.2e} of the diagonal", worst / diagonal);
    // A screenshot mid-swing: the frame where the body is furthest from rest.
    let rest = &positions[0];
    let swing = (0..positions.len())
        .max_by(|&a, &b| {
            max_error(&positions[a], &rest.iter().map(|&x| x as f64).collect::<Vec<_>>())
                .total_cmp(&max_error(&positions[b], &rest.iter().map(|&x| x as f64).collect::<Vec<_>>()))
        })
        .unwrap();
    browser.eval(&format!("window.quaver.setQ({}), window.quaver.draw()", serde_json::to_string(&q[swing]).unwrap())).unwrap();
    let png = browser.screenshot().unwrap();
    let shot = b.dir.join("threejs_mid_swing.png");
    std::fs::write(&shot, png).unwrap();
    println!("three.js screenshot of frame {swing}: {}", shot.display());
    // QUAVER_EXPORT_GIF=PATH: every frame of the script drawn by three.js, as a GIF (the
    // README's picture).
    if let Some(path) = std::env::var_os("QUAVER_EXPORT_GIF") {
        let (mut frames, mut previous): (Vec<gif::Frame>, Vec<u8>) = (Vec::new(), Vec::new());
        for q in &q {
            browser.eval(&format!("window.quaver.setQ({}), window.quaver.draw()", serde_json::to_string(q).unwrap())).unwrap();
            let mut reader = png::Decoder::new(std::io::Cursor::new(browser.screenshot().unwrap())).read_info().unwrap();
            let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
            let info = reader.next_frame(&mut pixels).unwrap();
            let (w, h, channels) = (info.width as usize, info.height as usize, info.color_type.samples());
            // Half size, the mean of each 2 × 2 block.
            let mut rgba = Vec::with_capacity(w * h);
            for y in 0..h / 2 {
                for x in 0..w / 2 {
                    for c in 0..3 {
                        let at = |dx: usize, dy: usize| pixels[((2 * y + dy) * w + 2 * x + dx) * channels + c] as u32;
                        rgba.push(((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)) / 4) as u8);
                    }
                    rgba.push(255);
                }
            }
            // Pixels that did not change stay transparent: the GIF stores what moved.
            let mut delta = rgba.clone();
            if previous.len() == rgba.len() {
                for (pixel, before) in delta.chunks_exact_mut(4).zip(previous.chunks_exact(4)) {
                    if pixel[..3] == before[..3] {
                        pixel[3] = 0;
                    }
                }
            }
            previous = rgba;
            let mut frame = gif::Frame::from_rgba_speed((w / 2) as u16, (h / 2) as u16, &mut delta, 10);
            frame.delay = 3;
            frame.dispose = gif::DisposalMethod::Keep;
            frames.push(frame);
        }
        let mut out = Vec::new();
        {
            let mut encoder = gif::Encoder::new(&mut out, frames[0].width, frames[0].height, &[]).unwrap();
            encoder.set_repeat(gif::Repeat::Infinite).unwrap();
            for f in &frames {
                encoder.write_frame(f).unwrap();
            }
        }
        std::fs::write(&path, out).unwrap();
        println!("wrote {} ({} frames)", Path::new(&path).display(), frames.len());
    }
}

#[test]
fn blender_plays_the_export_as_the_player_does_with_the_sources_uvs_and_materials() {
    let blender = Command::new("blender").arg("--version").output().is_ok_and(|o| o.status.success());
    if !have(blender, "Blender", "apt-get install blender") {
        return;
    }
    let b = baked("gltf");
    let script = script(&b.dir);
    let out = export(b, "blender.glb", None);
    let (q, positions, diagonal) = played(&b.portrait, &script);
    let bytes = AlignedBytes::new(&std::fs::read(&b.portrait).unwrap());
    let scales = quaver_bake::export::weight_scales(&Portrait::open(&bytes).unwrap());
    let weights: Vec<Vec<f32>> = q.iter().map(|q| q.iter().zip(&scales).map(|(x, s)| x / s).collect()).collect();
    let weights_path = b.dir.join("blender-weights.json");
    std::fs::write(&weights_path, serde_json::to_vec(&weights).unwrap()).unwrap();
    let result_path = b.dir.join("blender-result.json");
    let run = Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(root().join("tests/blender/check_gltf.py"))
        .arg("--")
        .args([&out, &weights_path, &result_path])
        .output()
        .unwrap();
    assert!(run.status.success() && result_path.exists(), "blender: {}\n{}", String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    let result: Value = serde_json::from_slice(&std::fs::read(&result_path).unwrap()).unwrap();
    let source = asset::load(&b.source).unwrap();
    assert_eq!(result["vertices"].as_u64().unwrap() as usize, source.vertex_count(), "Blender's vertex count");
    assert_eq!(result["materials"], serde_json::json!(["skin", "cap"]));
    assert_eq!(result["shape_keys"].as_array().unwrap().len(), 1 + q[0].len(), "Basis and one key per mode");
    // UVs: Blender's are glTF's with v flipped; the source's, to f32 rounding of 1 − v.
    let layers = result["uv_layers"].as_array().unwrap();
    assert_eq!(layers.len(), 1, "UV layers");
    let uv: Vec<[f32; 2]> = source.primitives.iter().flat_map(|p| p.texcoords[0].iter().copied()).collect();
    for (theirs, ours) in layers[0].as_array().unwrap().iter().zip(&uv) {
        let (u, v) = (theirs[0].as_f64().unwrap(), theirs[1].as_f64().unwrap());
        assert!((u - ours[0] as f64).abs() < 1e-6 && (v - (1.0 - ours[1] as f64)).abs() < 1e-6, "UV {u}, {v} against {ours:?}");
    }
    let mut worst = 0.0f64;
    for (frame, theirs) in result["frames"].as_array().unwrap().iter().enumerate() {
        let theirs: Vec<f64> = theirs.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        worst = worst.max(max_error(&positions[frame], &theirs));
    }
    println!("Blender against the player over {} frames: largest difference {:.2e} of the diagonal", q.len(), worst / diagonal);
    assert!(worst <= TOLERANCE * diagonal, "Blender differs from the player by {:.2e} of the diagonal", worst / diagonal);
}

fn angle_deg(a: &[f32], b: &[f32]) -> f64 {
    let (a, b): ([f64; 3], [f64; 3]) = (std::array::from_fn(|k| a[k] as f64), std::array::from_fn(|k| b[k] as f64));
    let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
    cross.iter().map(|c| c * c).sum::<f64>().sqrt().atan2(dot).to_degrees()
}

/// bindings/shaders/quaver.es3.glsl's ring normals and tangents, run by WebGL2 in
/// headless Chromium, are `qv_player_frames`' on every frame of the script: the shader
/// engines draw through computes what the CPU path does.
#[test]
fn the_shaders_ring_frames_on_webgl2_are_the_players() {
    if !have(chrome::find().is_some(), "Chromium", "apt-get install chromium") {
        return;
    }
    let b = baked("gltf");
    let script = script(&b.dir);
    let (q, positions, diagonal) = played(&b.portrait, &script);
    let bytes = AlignedBytes::new(&std::fs::read(&b.portrait).unwrap());
    let p = Portrait::open(&bytes).unwrap();
    let (v, r) = (p.meta().vertex_count as usize, p.reduced_dim());
    let ring = p.ring().expect("RING");
    let rest_tangents = p.attribute(quaver::sections::attributes::Kind::Tangent).unwrap().set(0).unwrap();
    let basis: Vec<f32> = (0..v * r * 3).map(|k| p.basis_value(k / (3 * r), (k / 3) % r, k % 3).unwrap()).collect();
    let data = serde_json::json!({
        "vertex_count": v, "reduced_dim": r, "rest": p.rest_positions(), "basis": basis,
        "offsets": ring.offsets, "pairs": ring.pairs, "rest_tangents": rest_tangents, "frames": q,
    });
    let site = b.dir.join("ring-site");
    let _ = std::fs::remove_dir_all(&site);
    std::fs::create_dir_all(&site).unwrap();
    std::fs::copy(root().join("tests/js/ring_frames.html"), site.join("index.html")).unwrap();
    std::fs::copy(root().join("bindings/shaders/quaver.es3.glsl"), site.join("quaver.es3.glsl")).unwrap();
    std::fs::write(site.join("data.json"), data.to_string()).unwrap();
    let addr = serve(site);
    let mut browser = Chrome::launch(400, 300).unwrap();
    browser.navigate(&format!("http://{addr}/index.html")).unwrap();
    browser.wait_for("window.quaver && (window.quaver.ready || window.quaver.error !== null)", Duration::from_secs(60)).unwrap();
    assert_eq!(browser.eval("window.quaver.error").unwrap(), Value::Null);
    let gpu = browser.eval("window.quaver.frames()").unwrap();
    let (mut worst_p, mut worst_n, mut worst_t, mut turned) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut n, mut t) = (vec![0.0f32; 3 * v], vec![0.0f32; 4 * v]);
    let rest_normals = p.attribute(quaver::sections::attributes::Kind::Normal).unwrap().set(0).unwrap();
    for (frame, theirs) in gpu.as_array().unwrap().iter().enumerate() {
        let get = |key: &str| -> Vec<f32> { theirs[key].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect() };
        let (gp, gn, gt) = (get("positions"), get("normals"), get("tangents"));
        quaver::frames::frames(&p, &positions[frame], 0, v as u32, &mut n, Some(&mut t)).unwrap();
        for vertex in 0..v {
            worst_p = worst_p.max((0..3).map(|a| (gp[4 * vertex + a] - positions[frame][3 * vertex + a]).abs() as f64).fold(0.0, f64::max));
            worst_n = worst_n.max(angle_deg(&gn[4 * vertex..4 * vertex + 3], &n[3 * vertex..3 * vertex + 3]));
            worst_t = worst_t.max(angle_deg(&gt[4 * vertex..4 * vertex + 3], &t[4 * vertex..4 * vertex + 3]));
            assert_eq!(gt[4 * vertex + 3], t[4 * vertex + 3], "tangent w of vertex {vertex}");
            let unit = |x: &[f32]| ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() - 1.0).abs() < 1e-5;
            assert!(unit(&gn[4 * vertex..]) && unit(&gt[4 * vertex..]), "vertex {vertex}: the GPU's normal or tangent is not a unit vector");
            turned = turned.max(angle_deg(&n[3 * vertex..], &rest_normals[3 * vertex..]));
        }
    }
    println!("WebGL2 against the CPU over {} frames: positions {:.2e} of the diagonal, normals {worst_n:.4} deg, tangents {worst_t:.4} deg at most (normals turned up to {turned:.1} deg from rest)", q.len(), worst_p / diagonal);
    assert!(worst_p <= TOLERANCE * diagonal && worst_n < 0.05 && worst_t < 0.05);
}

/// An export that cannot be made says why and leaves no file behind: a scene whose asset
/// is not the portrait's, an output that is neither .glb nor .gltf, a missing script.
#[test]
fn a_failed_export_names_the_problem_and_writes_nothing() {
    let (gltf, obj) = (baked("gltf"), baked("obj"));
    let out = gltf.dir.join("wrong.glb");
    // A scene without an asset (the demo's plant) gives no materials: the export names
    // the portrait's.
    let plant = gltf.dir.join("plant.toml");
    std::fs::write(&plant, quaver_bake::demo::SCENE).unwrap();
    let e = quaver_bake::export::run(&obj.portrait, &out, Some(&plant), None, &mut |_| {});
    assert!(e.is_ok(), "a scene without an asset exports with the portrait's material names: {e:?}");
    std::fs::remove_file(&out).unwrap();
    let other = gltf.dir.join("other-materials.gltf");
    let mut json: Value = serde_json::from_slice(&std::fs::read(&gltf.source).unwrap()).unwrap();
    json["materials"][1]["name"] = "lid".into();
    std::fs::write(&other, serde_json::to_vec(&json).unwrap()).unwrap();
    let scene = gltf.dir.join("other.toml");
    std::fs::write(&scene, textured::scene("other-materials.gltf")).unwrap();
    let e = quaver_bake::export::run(&gltf.portrait, &out, Some(&scene), None, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("other-materials.gltf") && e.contains("(skin, lid) are not the portrait's (skin, cap)"), "{e}");
    let e = quaver_bake::export::run(&gltf.portrait, &gltf.dir.join("wrong.fbx"), None, None, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("wrong.fbx: the export is a .glb or a .gltf"), "{e}");
    let e = quaver_bake::export::run(&gltf.portrait, &out, None, Some(&gltf.dir.join("no-script.toml")), &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("no-script.toml"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&gltf.dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().into_string().unwrap())
        .filter(|n| n.starts_with("wrong") || n.ends_with(".partial"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

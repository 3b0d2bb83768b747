//! A textured asset (two materials, UVs, normals, tangents, colours) comes in with every
//! render attribute, in the order the docs state (glTF: the file's; OBJ: distinct
//! corners as they first appear), and comes out of the bake in the portrait; a glTF is
//! +Y up and bakes with gravity −Y; bad files get an error that names the file and what
//! is wrong, and the bake leaves nothing behind.

mod support;

use std::path::{Path, PathBuf};

use quaver::sections::attributes::Kind;
use quaver::sections::meta::UpAxis;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::asset::{self, Asset, MaterialSource};
use quaver_bake::bake::{bake, BakeOptions};
use quaver_bake::scene::Scene;
use support::textured;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("asset_input").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn same_as_source(a: &Asset) {
    let parts = textured::parts();
    assert_eq!(a.primitives.len(), 2);
    assert_eq!(a.materials.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), ["skin", "cap"]);
    for (p, part) in a.primitives.iter().zip(&parts) {
        let positions: Vec<[f32; 3]> = p.positions.iter().map(|v| v.as_vec3().to_array()).collect();
        assert_eq!(positions, part.positions, "{}: positions in the file's order", p.label);
        assert_eq!(p.normals.as_ref(), Some(&part.normals), "{}", p.label);
        assert_eq!(p.tangents.as_ref(), Some(&part.tangents), "{}", p.label);
        assert_eq!(p.texcoords, vec![part.uvs.clone()], "{}", p.label);
        assert_eq!(p.colors.as_ref(), Some(&part.colors), "{}", p.label);
        assert_eq!(p.triangles, part.triangles, "{}", p.label);
    }
    assert_eq!(a.primitives.iter().map(|p| p.material).collect::<Vec<_>>(), [Some(0), Some(1)]);
}

#[test]
fn a_gltf_keeps_its_primitives_vertex_order_attributes_and_materials() {
    let files = textured::write(&scratch("gltf"));
    let a = asset::load(&files.gltf).unwrap();
    same_as_source(&a);
    assert_eq!(a.up, UpAxis::PosY);
    let texture = a.gltf.as_ref().unwrap();
    assert_eq!((texture.textures.len(), texture.images.len()), (1, 1));
    assert_eq!(texture.images[0], (textured::checker_png(), "image/png".to_string()));
    assert!(a.notes.is_empty(), "{:?}", a.notes);
    // The same asset with its buffer and image in data: URIs.
    let embedded = asset::load(&files.embedded).unwrap();
    same_as_source(&embedded);
    assert_eq!(embedded.gltf, a.gltf);
}

#[test]
fn an_obj_keeps_its_corners_in_first_appearance_order_with_flipped_v_and_its_mtl() {
    let files = textured::write(&scratch("obj"));
    let a = asset::load(&files.obj).unwrap();
    let parts = textured::parts();
    assert_eq!(a.primitives.len(), 2);
    for (p, part) in a.primitives.iter().zip(&parts) {
        // Each OBJ vertex i was written as the glTF's vertex i: the render vertices are
        // the distinct corners in the order the faces first use them.
        let mut order: Vec<u32> = Vec::new();
        for &c in part.triangles.iter().flatten() {
            if !order.contains(&c) {
                order.push(c);
            }
        }
        let expect = |i: &u32| part.positions[*i as usize];
        assert_eq!(p.positions.iter().map(|v| v.as_vec3().to_array()).collect::<Vec<_>>(), order.iter().map(expect).collect::<Vec<_>>(), "{}", p.label);
        // UVs come back in glTF's convention (v = 1 − vt's v), as written to 6 digits.
        for (uv, i) in p.texcoords[0].iter().zip(&order) {
            let want = part.uvs[*i as usize];
            assert!((uv[0] - want[0]).abs() < 1e-6 && (uv[1] - want[1]).abs() < 1e-6, "{}: uv {uv:?} against {want:?}", p.label);
        }
        assert_eq!(p.triangles.len(), part.triangles.len());
        assert!(p.normals.is_some() && p.tangents.is_none() && p.colors.is_none());
    }
    assert_eq!(a.materials.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), ["skin", "cap"]);
    match &a.materials[0].definition {
        MaterialSource::Mtl { base_color_texture: Some(file), .. } => assert_eq!(file, &files.dir.join("checker.png")),
        other => panic!("skin: {other:?}"),
    }
}

/// The report's lines of the input, from a bake of `scene_text` in `dir`.
fn bake_lines(dir: &Path, scene_text: &str) -> (Vec<String>, PathBuf) {
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, scene_text).unwrap();
    let scene = Scene::load(&scene_path).unwrap();
    let out = dir.join("jelly.qvp");
    let report = bake(&scene, dir, &out, BakeOptions { quiet: true, ..Default::default() }).unwrap();
    (report.input, out)
}

#[test]
fn a_textured_gltf_bakes_upright_with_its_render_mesh_in_the_portrait() {
    let dir = scratch("bake");
    let files = textured::write(&dir);
    let (input, out) = bake_lines(&dir, &textured::scene("jelly.gltf"));
    let text = input.join("\n");
    println!("{text}");
    assert!(text.contains("up +y (glTF's +Y up, by its specification); gravity [0, -9.81, 0] m/s² (standard gravity against up)"), "{text}");
    assert!(text.contains("mesh \"jelly\" primitive 0: 225 vertices") || text.contains("primitive 0:"), "{text}");
    assert!(text.contains("kept for the portrait (where [output] does not turn them off): POSITION NORMAL TANGENT TEXCOORD_0 COLOR_0"), "{text}");
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let p = quaver::Portrait::open(&bytes).unwrap();
    assert_eq!(p.meta().up, UpAxis::PosY);
    let source = asset::load(&files.gltf).unwrap();
    let (render, _) = source.render_mesh();
    let mats = p.materials().expect("MATL");
    assert_eq!((mats.primitive_count(), mats.material_count(), mats.name(0), mats.name(1)), (2, 2, Some("skin"), Some("cap")));
    let p0 = mats.primitive(0).unwrap();
    assert_eq!((p0.first_vertex, p0.vertex_count, p0.material), (0, source.primitives[0].positions.len() as u32, 0));
    let uv: Vec<[f32; 2]> = p.attribute(Kind::TexCoord).unwrap().set(0).unwrap().chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    assert_eq!(uv, render.texcoords[0], "UVs to the bit");
    let normals: Vec<[f32; 3]> = p.attribute(Kind::Normal).unwrap().set(0).unwrap().chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    assert_eq!(Some(normals), render.normals);
    assert!(p.attribute(Kind::Tangent).is_some() && p.attribute(Kind::Color).is_some());
    // Rest positions are the asset's, carried by the embedding (to f32 rounding).
    let surface = source.surface();
    for (rest, src) in p.rest_positions().chunks_exact(3).zip(&surface.positions) {
        assert!((glam::Vec3::from_slice(rest) - src.as_vec3()).length() < 1e-6, "{rest:?} against {src:?}");
    }
}

#[test]
fn gravity_set_against_the_assets_up_gets_a_warning_naming_both() {
    let dir = scratch("warning");
    textured::write(&dir);
    let text = textured::scene("jelly.gltf").replace("dt_s = 0.02\n", "dt_s = 0.02\ngravity_m_s2 = [0.0, 0.0, -9.81]\n");
    let scene = Scene::parse(&text, &dir.join("scene.toml")).unwrap();
    let warning = scene.up_warning().expect("a warning");
    assert!(warning.contains("gravity_m_s2 = [0, 0, -9.81]") && warning.contains("up = +y (glTF's +Y up"), "{warning}");
    // Saying which way is up silences it.
    let agreed = text.replace("dt_s = 0.02\n", "dt_s = 0.02\nup = \"+z\"\n");
    assert_eq!(Scene::parse(&agreed, &dir.join("scene.toml")).unwrap().up_warning(), None);
    let bad = text.replace("dt_s = 0.02\n", "dt_s = 0.02\nup = \"north\"\n");
    let e = Scene::parse(&bad, &dir.join("scene.toml")).unwrap_err().to_string();
    assert!(e.contains("simulation.up = \"north\""), "{e}");
}

/// `quaver bake` of the scene in `dir` fails naming `file` and `what`, and leaves no
/// portrait and no checkpoint directory behind.
fn refused(dir: &Path, mesh: &str, file: &str, what: &str) {
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, textured::scene(mesh)).unwrap();
    let scene = Scene::load(&scene_path).unwrap();
    let out = dir.join("out.qvp");
    let e = bake(&scene, dir, &out, BakeOptions { quiet: true, ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains(file) && e.contains(what), "expected {file:?} and {what:?} in: {e}");
    assert!(!out.exists() && !dir.join("out.qvp.bake").exists(), "{mesh}: partial output left behind");
}

#[test]
fn bad_assets_name_the_file_and_what_is_wrong_and_leave_nothing_behind() {
    let dir = scratch("bad");
    let files = textured::write(&dir);
    let original: serde_json::Value = serde_json::from_slice(&std::fs::read(&files.gltf).unwrap()).unwrap();
    let edit = |name: &str, f: &dyn Fn(&mut serde_json::Value)| {
        let mut json = original.clone();
        f(&mut json);
        std::fs::write(dir.join(name), serde_json::to_vec(&json).unwrap()).unwrap();
    };
    // A missing buffer file.
    edit("missing-buffer.gltf", &|j| j["buffers"][0]["uri"] = "gone.bin".into());
    refused(&dir, "missing-buffer.gltf", "gone.bin", "cannot read buffer 0");
    // A missing texture.
    edit("missing-texture.gltf", &|j| j["images"][0]["uri"] = "gone.png".into());
    refused(&dir, "missing-texture.gltf", "gone.png", "cannot read image 0 (a texture)");
    // An index past its primitive's vertices: a copy of the buffer with one index raised.
    let mut bin = std::fs::read(dir.join("jelly.bin")).unwrap();
    let indices = &original["accessors"][original["meshes"][0]["primitives"][1]["indices"].as_u64().unwrap() as usize];
    let view = &original["bufferViews"][indices["bufferView"].as_u64().unwrap() as usize];
    let at = view["byteOffset"].as_u64().unwrap() as usize;
    bin[at..at + 2].copy_from_slice(&500u16.to_le_bytes());
    std::fs::write(dir.join("bad-index.bin"), &bin).unwrap();
    edit("bad-index.gltf", &|j| j["buffers"][0]["uri"] = "bad-index.bin".into());
    refused(&dir, "bad-index.gltf", "bad-index.gltf", "mesh \"jelly\" primitive 1: index 500 is past its 25 vertices");
    // A NaN in a UV.
    let mut bin = std::fs::read(dir.join("jelly.bin")).unwrap();
    let uv = &original["accessors"][original["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"].as_u64().unwrap() as usize];
    let view = &original["bufferViews"][uv["bufferView"].as_u64().unwrap() as usize];
    let at = view["byteOffset"].as_u64().unwrap() as usize + 8 * 7;
    bin[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(dir.join("nan.bin"), &bin).unwrap();
    edit("nan.gltf", &|j| j["buffers"][0]["uri"] = "nan.bin".into());
    refused(&dir, "nan.gltf", "nan.gltf", "mesh \"jelly\" primitive 0: TEXCOORD_0 has a value that is not finite (vertex 7)");
    // An OBJ whose MTL names an absent texture.
    std::fs::write(dir.join("jelly.mtl"), "newmtl skin\nmap_Kd nowhere.png\nnewmtl cap\n").unwrap();
    refused(&dir, "jelly.obj", "nowhere.png", "the texture named by map_Kd at");
}

/// On every held-out script of the soft textured asset, the ring frames (what
/// `qv_player_frames` and the shaders compute) are within 5° p95 of the triangle normals
/// of the played mesh, honouring its UV seam and hard rims; its tangents within 5° p95 of
/// the played mesh's own UV tangents.
#[test]
fn ring_frames_hold_on_every_script_of_the_soft_asset() {
    let dir = scratch("frames");
    textured::write(&dir);
    let (_, out) = bake_lines(&dir, &textured::scene("jelly.gltf"));
    let scene = Scene::load(&dir.join("scene.toml")).unwrap();
    let bytes = AlignedBytes::new(&std::fs::read(&out).unwrap());
    let dt = quaver::Portrait::open(&bytes).unwrap().meta().sample_dt_s as f64;
    let truth = quaver_bake::eval::prepare(&scene, &scene.build(&dir).unwrap(), dt, 1).unwrap();
    let rows = quaver_bake::eval::normals::normals_study(&truth, &bytes).unwrap().expect("triangles");
    println!("{}", quaver_bake::eval::normals::markdown(&rows));
    use quaver_bake::eval::normals::{FRAMES, TANGENTS};
    for method in [FRAMES, TANGENTS] {
        let mine: Vec<_> = rows.iter().filter(|r| r.method == method).collect();
        assert_eq!(mine.len(), 3, "{method}: a row per regime");
        for row in mine {
            assert!(row.played.p95_deg <= 5.0, "{row:?}");
        }
    }
}

/// A points region (a painted vertex group) selects the simulation vertices near its
/// points; a bad one is refused naming its key.
#[test]
fn a_points_region_holds_the_vertices_near_its_points() {
    let dir = scratch("points");
    textured::write(&dir);
    let text = textured::scene("jelly.gltf").replace(
        "[[fixed]]\nshape = \"box\"\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 0.015, 1.0]\n",
        "[[fixed]]\nshape = \"points\"\npoints = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [-0.05, 0.0, 0.0], [0.0, 0.0, 0.05], [0.0, 0.0, -0.05]]\nradius = 0.04\n",
    );
    assert!(text.contains("shape = \"points\""));
    let scene = Scene::parse(&text, &dir.join("scene.toml")).unwrap();
    let region = scene.fixed[0].region();
    let setup = scene.build(&dir).unwrap();
    use quaver_bake::sim::Simulator;
    let held: Vec<_> = setup.simulator.rest_positions().iter().filter(|p| region.contains(p)).collect();
    assert!(!held.is_empty() && held.iter().all(|p| p.y < 0.05), "{} vertices held, all near the base", held.len());
    for bad in ["points = []", "radius = 0.0"] {
        let broken = text.replace(
            if bad.starts_with("points") {
                "points = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [-0.05, 0.0, 0.0], [0.0, 0.0, 0.05], [0.0, 0.0, -0.05]]"
            } else {
                "radius = 0.04"
            },
            bad,
        );
        let e = Scene::parse(&broken, &dir.join("scene.toml")).unwrap_err().to_string();
        assert!(e.contains("fixed[0]"), "{bad}: {e}");
    }
}

#[test]
fn an_obstacle_the_lattice_crosses_is_named_in_the_assets_terms() {
    let dir = scratch("obstacle-clear");
    textured::write(&dir);
    let with_floor =
        |y: f64| textured::scene("jelly.gltf") + &format!("\n[[obstacles]]\nshape = \"plane\"\npoint = [0.0, {y}, 0.0]\nnormal = [0.0, 1.0, 0.0]\n");
    // 5 mm below the asset's base: the asset clears it, the lattice's cells do not.
    let e = Scene::parse(&with_floor(-0.005), &dir.join("scene.toml")).unwrap().build(&dir).err().expect("the lattice crosses the floor").to_string();
    assert!(e.contains("obstacles[0] (the plane through [0, -0.005, 0] facing [0, 1, 0]) clears the asset by 0.005 m"), "{e}");
    assert!(e.contains("mesh.cell_m = 0.025") && e.contains("Move the obstacle at least"), "{e}");
    // Through the asset: the asset itself is inside.
    let e = Scene::parse(&with_floor(0.05), &dir.join("scene.toml")).unwrap().build(&dir).err().expect("the floor cuts the asset").to_string();
    assert!(e.contains("cuts into the asset itself") && e.contains("by 0.050 m"), "{e}");
    // A cell below the lattice: it builds.
    assert!(Scene::parse(&with_floor(-0.05), &dir.join("scene.toml")).unwrap().build(&dir).is_ok());
}

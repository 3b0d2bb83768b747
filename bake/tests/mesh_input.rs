//! Mesh input: a real open surface (the Utah teapot) embedded in a tet lattice, glTF, and
//! tet files from Gmsh and TetGen; bad files are reported with the file and line.

use std::path::{Path, PathBuf};

use glam::DVec3;
use quaver_bake::asset;
use quaver_bake::sim::material::{Material, Model};
use quaver_bake::sim::meshio::{embed_surface, load_msh, load_tetgen, winding_number, SurfaceMesh};
use quaver_bake::sim::{FemSimulator, SimConfig, Simulator};

fn teapot() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/teapot.obj")
}

fn surface(path: &Path) -> Result<SurfaceMesh, quaver_bake::sim::meshio::MeshError> {
    asset::load(path).map(|a| a.surface())
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mesh_input");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn the_open_teapot_embeds_with_every_render_vertex_carried_by_a_tet() {
    let surface = surface(&teapot()).expect("teapot.obj");
    assert!(surface.triangles.len() > 900);
    let (lo, hi) = surface.positions.iter().fold((DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let center = (lo + hi) * 0.5;
    // Inside the body the winding number is about 1, far away about 0 — despite the holes.
    let w_in = winding_number(&surface, &DVec3::new(center.x, lo.y + 0.4 * (hi.y - lo.y), center.z));
    let w_out = winding_number(&surface, &(hi + (hi - lo)));
    assert!(w_in > 0.8 && w_out.abs() < 0.05, "winding numbers {w_in} inside, {w_out} outside");
    let cell = (hi - lo).max_element() / 12.0;
    let (mesh, embedding) = embed_surface(&surface, cell).unwrap();
    mesh.validate().unwrap();
    assert_eq!(embedding.corners.len(), surface.positions.len());
    // Barycentric weights reproduce every render vertex at rest and lie inside their tet.
    let carried = embedding.apply(&mesh.positions);
    for (p, q) in carried.iter().zip(&surface.positions) {
        assert!((p - q).length() < 1e-9 * (hi - lo).length());
    }
    for w in &embedding.weights {
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w.iter().all(|&x| x > -1e-9), "a render vertex lies outside its tet: {w:?}");
    }
    // The lattice is solid where the teapot is: more than a shell of cells.
    let volume: f64 = (0..mesh.tets.len()).map(|i| mesh.volume(i)).sum();
    println!("teapot: {} tets, {:.3} m³ lattice volume, cell {cell:.3} m", mesh.tets.len(), volume);
    assert!(volume > 0.2 * (hi - lo).element_product());
    // And it simulates: a few steps of a soft teapot falling freely stay finite.
    let mut sim = FemSimulator::new(mesh, SimConfig::new(Material::new(Model::StableNeoHookean, 1e5, 0.3).unwrap(), 500.0, 1.0 / 60.0)).unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
    }
    assert!(sim.positions().iter().all(|p| p.is_finite()));
}

/// A unit cube as five tets (corner ids 1..8 in Gmsh numbering).
const CUBE_NODES: [[f64; 3]; 8] =
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
const CUBE_TETS: [[usize; 4]; 5] = [[1, 2, 4, 5], [2, 3, 4, 7], [2, 5, 6, 7], [4, 5, 7, 8], [2, 4, 5, 7]];

fn cube_volume(mesh: &quaver_bake::sim::mesh::TetMesh) -> f64 {
    (0..mesh.tets.len()).map(|i| mesh.volume(i)).sum()
}

#[test]
fn gmsh_2_and_4_and_tetgen_files_give_the_same_cube() {
    let nodes2: String = CUBE_NODES.iter().enumerate().map(|(i, p)| format!("{} {} {} {}\n", i + 1, p[0], p[1], p[2])).collect();
    let elems2: String = CUBE_TETS.iter().enumerate().map(|(i, t)| format!("{} 4 2 0 1 {} {} {} {}\n", i + 1, t[0], t[1], t[2], t[3])).collect();
    let v2 = format!("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n8\n{nodes2}$EndNodes\n$Elements\n5\n{elems2}$EndElements\n");
    let p2 = scratch("cube2.msh");
    std::fs::write(&p2, v2).unwrap();
    let tags: String = (1..=8).map(|i| format!("{i}\n")).collect();
    let coords: String = CUBE_NODES.iter().map(|p| format!("{} {} {}\n", p[0], p[1], p[2])).collect();
    let elems4: String = CUBE_TETS.iter().enumerate().map(|(i, t)| format!("{} {} {} {} {}\n", i + 1, t[0], t[1], t[2], t[3])).collect();
    let v4 =
        format!("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 8 1 8\n3 1 0 8\n{tags}{coords}$EndNodes\n$Elements\n1 5 1 5\n3 1 4 5\n{elems4}$EndElements\n");
    let p4 = scratch("cube4.msh");
    std::fs::write(&p4, v4).unwrap();
    let node = scratch("cube.node");
    std::fs::write(&node, format!("# TetGen\n8 3 0 0\n{nodes2}")).unwrap();
    let ele: String = CUBE_TETS.iter().enumerate().map(|(i, t)| format!("{} {} {} {} {}\n", i + 1, t[0], t[1], t[2], t[3])).collect();
    std::fs::write(scratch("cube.ele"), format!("5 4 0\n{ele}")).unwrap();
    for mesh in [load_msh(&p2).unwrap(), load_msh(&p4).unwrap(), load_tetgen(&node).unwrap()] {
        assert_eq!(mesh.tets.len(), 5);
        assert!((cube_volume(&mesh) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn bad_mesh_files_name_the_file_line_and_problem() {
    let p = scratch("bad.msh");
    std::fs::write(&p, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n2\n1 0 0 0\n2 x 0 0\n$EndNodes\n$Elements\n0\n$EndElements\n").unwrap();
    let e = load_msh(&p).unwrap_err().to_string();
    assert!(e.contains("bad.msh:7") && e.contains("'x' is not a number"), "{e}");
    std::fs::write(&p, "$MeshFormat\n2.2 1 8\n$EndMeshFormat\n").unwrap();
    assert!(load_msh(&p).unwrap_err().to_string().contains("binary"));
    let node = scratch("bad.node");
    std::fs::write(&node, "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n").unwrap();
    std::fs::write(scratch("bad.ele"), "1 4 0\n1 1 2 3 9\n").unwrap();
    let e = load_tetgen(&node).unwrap_err().to_string();
    assert!(e.contains("bad.ele:2") && e.contains("vertex index 9"), "{e}");
    let e = surface(&scratch("missing.obj")).unwrap_err().to_string();
    assert!(e.contains("missing.obj"), "{e}");
    // A render triangle that repeats a corner is refused with its index.
    let obj = scratch("zero_area.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 2\n").unwrap();
    let e = surface(&obj).unwrap_err().to_string();
    assert!(e.contains("zero_area.obj:5") && e.contains("repeats a corner"), "{e}");
    // A degenerate tet is refused with its index.
    std::fs::write(&node, "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 2 0 0\n4 3 0 0\n").unwrap();
    std::fs::write(scratch("bad.ele"), "1 4 0\n1 1 2 3 4\n").unwrap();
    let e = load_tetgen(&node).unwrap_err().to_string();
    assert!(e.contains("tet 0") && e.contains("degenerate"), "{e}");
}

#[test]
fn gltf_with_a_separate_buffer_loads_its_triangles() {
    // A tetrahedron surface: 4 vertices, 4 triangles, translated by its node.
    let positions: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let indices: [u16; 12] = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];
    let mut bin: Vec<u8> = positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(scratch("tet.bin"), &bin).unwrap();
    let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
      "nodes":[{"mesh":0,"translation":[5,0,0]}],
      "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
      "buffers":[{"uri":"tet.bin","byteLength":72}],
      "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":24}],
      "accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,1]},
                   {"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}]}"#;
    let path = scratch("tet.gltf");
    std::fs::write(&path, json).unwrap();
    let surface = surface(&path).unwrap();
    assert_eq!(surface.triangles.len(), 4);
    assert_eq!(surface.positions[1], DVec3::new(6.0, 0.0, 0.0));
    // A closed surface: winding number 1 at its centroid.
    assert!((winding_number(&surface, &DVec3::new(5.25, 0.25, 0.25)) - 1.0).abs() < 1e-9);
}

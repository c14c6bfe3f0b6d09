//! Loading every format from bytes made here, and what bad files give: an error that names the
//! problem, never a panic.

use std::path::Path;

use mesh::load::Format;
use mesh::{Error, Loaded, load_bytes};

fn obj(text: &str) -> Result<Loaded, Error> {
    load_bytes(text.as_bytes(), Format::Obj, Path::new("t.obj"))
}

fn err(r: Result<Loaded, Error>) -> String {
    match r {
        Ok(l) => panic!("loaded {} meshes, wanted an error", l.meshes.len()),
        Err(e) => e.to_string(),
    }
}

/// A unit cube as OBJ with a UV per face corner: 24 vertices after loading (a vertex per corner
/// and UV), quads split.
const CUBE_OBJ: &str = "o cube
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
f 1/1 4/2 3/3 2/4
f 5/1 6/2 7/3 8/4
f 1/1 2/2 6/3 5/4
f 4/1 8/2 7/3 3/4
f 1/1 5/2 8/3 4/4
f 2/1 3/2 7/3 6/4
o tri
v 5 5 5
v 6 5 5
v 5 6 5
f 9 10 11
";

#[test]
fn obj_objects_quads_and_uvs() {
    let l = obj(CUBE_OBJ).unwrap();
    assert_eq!(l.meshes.len(), 2);
    let cube = &l.meshes[0];
    assert_eq!(cube.name, "cube");
    assert_eq!(cube.triangles.len(), 12);
    assert_eq!(l.polygons_split, 6);
    // One vertex per distinct (position, uv) pair the faces use.
    assert!(
        cube.positions.len() > 8 && cube.positions.len() <= 24,
        "{}",
        cube.positions.len()
    );
    assert_eq!(
        cube.uvs.as_ref().map(|u| u.len()),
        Some(cube.positions.len())
    );
    assert_eq!(l.meshes[1].triangles.len(), 1);
    assert_eq!(l.meshes[1].positions.len(), 3);
}

#[test]
fn obj_bad_input_is_named() {
    assert!(err(obj("")).contains("empty"));
    assert!(err(obj("   \n\n")).contains("empty"));
    let e = err(obj("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"));
    assert!(e.contains("vertex 2") && e.contains("finite"), "{e}");
    let e = err(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"));
    assert!(e.contains("t.obj"), "{e}");
    let e = err(obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n"));
    assert!(e.contains("no triangles") && e.contains("lines"), "{e}");
    let e = err(obj("this is not an obj file\n\u{0}\u{1}"));
    assert!(e.contains("t.obj"), "{e}");
}

fn ply_ascii() -> String {
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
     property float u\nproperty float v\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
     0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n4 0 1 2 3\n"
        .to_string()
}

#[test]
fn ply_ascii_and_binary() {
    let l = load_bytes(ply_ascii().as_bytes(), Format::Ply, Path::new("q.ply")).unwrap();
    assert_eq!(l.meshes[0].triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(l.polygons_split, 1);
    assert_eq!(l.meshes[0].uvs.as_ref().unwrap()[2], [1.0, 1.0]);

    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for v in [[0.0f64, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.5]] {
        for c in v {
            b.extend(c.to_le_bytes());
        }
    }
    b.push(3);
    for i in [0u32, 1, 2] {
        b.extend(i.to_le_bytes());
    }
    let l = load_bytes(&b, Format::Ply, Path::new("b.ply")).unwrap();
    assert_eq!(l.meshes[0].positions[2], [0.0, 2.0, 0.5]);
    assert_eq!(l.meshes[0].triangles, vec![[0, 1, 2]]);

    // Truncated payload and a header promising more elements than the file holds.
    let e = err(load_bytes(
        &b[..b.len() - 3],
        Format::Ply,
        Path::new("b.ply"),
    ));
    assert!(e.contains("b.ply"), "{e}");
    let huge = ply_ascii().replace("element vertex 4", "element vertex 4000000000");
    let e = err(load_bytes(huge.as_bytes(), Format::Ply, Path::new("h.ply")));
    assert!(e.contains("4000000000"), "{e}");
}

/// A binary STL of the given triangles.
fn stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for v in t {
            for c in v {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

#[test]
fn stl_binary_and_ascii() {
    let tris = [
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
    ];
    let l = load_bytes(&stl(&tris), Format::Stl, Path::new("s.stl")).unwrap();
    assert_eq!(l.meshes[0].triangles.len(), 2);
    assert_eq!(
        l.meshes[0].positions.len(),
        4,
        "corners bit-for-bit equal are one vertex"
    );
    let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
    let l = load_bytes(ascii.as_bytes(), Format::Stl, Path::new("a.stl")).unwrap();
    assert_eq!(l.meshes[0].triangles.len(), 1);
    let mut bad = stl(&tris);
    bad[80..84].copy_from_slice(&1_000_000u32.to_le_bytes());
    let e = err(load_bytes(&bad, Format::Stl, Path::new("s.stl")));
    assert!(e.contains("1000000 triangles"), "{e}");
    assert!(err(load_bytes(&[1, 2, 3], Format::Stl, Path::new("s.stl"))).contains("s.stl"));
}

/// A GLB of one triangle under a node translated by (10, 0, 0), with UVs.
fn glb(mode: u32) -> Vec<u8> {
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bin.extend(c.to_le_bytes());
        }
    }
    for uv in [[0.0f32, 0.0], [1.0, 0.0], [0.0, 1.0]] {
        for c in uv {
            bin.extend(c.to_le_bytes());
        }
    }
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"name":"moved","mesh":0,"translation":[10,0,0]}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"mode":{mode}}}]}}],
        "buffers":[{{"byteLength":{n}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}}]}}"#,
        n = bin.len()
    );
    let mut j = json.into_bytes();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&j);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

#[test]
fn glb_nodes_are_placed_and_lines_named() {
    let l = load_bytes(&glb(4), Format::Gltf, Path::new("m.glb")).unwrap();
    let m = &l.meshes[0];
    assert_eq!(m.name, "moved");
    assert_eq!(m.positions[1], [11.0, 0.0, 0.0]);
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    assert_eq!(m.uvs.as_ref().unwrap()[2], [0.0, 1.0]);
    let e = err(load_bytes(&glb(1), Format::Gltf, Path::new("m.glb")));
    assert!(e.contains("no triangles") && e.contains("lines"), "{e}");
    let mut short = glb(4);
    short.truncate(short.len() - 20);
    assert!(err(load_bytes(&short, Format::Gltf, Path::new("m.glb"))).contains("m.glb"));
}

#[test]
fn extensions_name_the_format() {
    for (name, f) in [
        ("a.OBJ", Format::Obj),
        ("a.glb", Format::Gltf),
        ("a.gltf", Format::Gltf),
        ("a.ply", Format::Ply),
        ("a.stl", Format::Stl),
    ] {
        assert_eq!(Format::from_path(Path::new(name)).unwrap(), f);
    }
    let e = Format::from_path(Path::new("a.fbx"))
        .unwrap_err()
        .to_string();
    assert!(e.contains(".obj") && e.contains("a.fbx"), "{e}");
    let e = mesh::load(Path::new("/nonexistent/dir/x.obj"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/dir/x.obj"), "{e}");
}

/// Random bytes and random damage to valid files, in every format: an error or a mesh, never a
/// panic.
#[test]
fn damaged_files_never_panic() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let seeds: Vec<(Vec<u8>, Format)> = vec![
        (CUBE_OBJ.as_bytes().to_vec(), Format::Obj),
        (ply_ascii().into_bytes(), Format::Ply),
        (
            stl(&[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]),
            Format::Stl,
        ),
        (glb(4), Format::Gltf),
    ];
    for (seed, f) in &seeds {
        for _ in 0..300 {
            let mut b = seed.clone();
            for _ in 0..rng.random_range(1..8) {
                match rng.random_range(0..3) {
                    0 if !b.is_empty() => {
                        let i = rng.random_range(0..b.len());
                        b[i] = rng.random();
                    }
                    1 if !b.is_empty() => {
                        let n = rng.random_range(0..b.len());
                        b.truncate(n);
                    }
                    _ => b.push(rng.random()),
                }
            }
            if let Ok(l) = load_bytes(&b, *f, Path::new("fuzz")) {
                for m in &l.meshes {
                    m.validate().unwrap();
                }
            }
        }
    }
}

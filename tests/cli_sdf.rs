//! `gpgpu sdf` end to end: a mesh file to an NPY field whose values are the box's analytic
//! distances, the report against the CPU twin, KTX2 textures of the same field, glTF with a
//! buffer beside it, and bad input.

mod common;

use common::cli::{TempDir, fails_with, gpgpu, ok, p};
use ndarray::Array3;
use ndarray_npy::read_npy;

/// An OBJ of an axis-aligned box of half extents 0.5, 0.3, 0.2 about the origin.
fn box_obj() -> String {
    box_obj_scaled(1.0)
}

/// The same box `k` times the size.
fn box_obj_scaled(k: f32) -> String {
    let h = [0.5f32, 0.3, 0.2].map(|e| e * k);
    let m = mesh::shapes::cuboid(h);
    let mut s = String::from("o box\n");
    for v in &m.positions {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for t in &m.triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

#[test]
fn a_box_file_gives_its_analytic_field() {
    let d = TempDir::new("sdf-box");
    let obj = d.path("box.obj");
    std::fs::write(&obj, box_obj()).unwrap();
    let out = d.path("f.npy");
    let text = ok(&gpgpu(&[
        "sdf",
        p(&obj),
        "--bounds",
        "-0.8,-0.6,-0.5,0.8,0.6,0.5",
        "--resolution",
        "32",
        "--out",
        p(&out),
        "--report",
    ]));
    assert!(text.contains("8 vertices and 12 triangles"), "{text}");
    assert!(
        text.contains("against the CPU twin") && text.contains("0 voxels of the other sign"),
        "{text}"
    );
    let f: Array3<f32> = read_npy(&out).unwrap();
    // 32 along x (1.6), 24 along y (1.2), 20 along z (1.0): [z][y][x].
    assert_eq!(f.shape(), &[20, 24, 32]);
    let (lo, vox) = (
        [-0.8f32, -0.6, -0.5],
        [1.6f32 / 32.0, 1.2 / 24.0, 1.0 / 20.0],
    );
    let far = vox.iter().map(|v| v * v).sum::<f32>().sqrt();
    for ((z, y, x), &v) in f.indexed_iter() {
        let c = [x, y, z].map(|i| i as f32);
        let q: Vec<f32> = (0..3)
            .map(|k| (lo[k] + (c[k] + 0.5) * vox[k]).abs() - [0.5, 0.3, 0.2][k])
            .collect();
        let outside = q.iter().map(|a| a.max(0.0).powi(2)).sum::<f32>().sqrt();
        let exact = outside + q.iter().cloned().fold(f32::MIN, f32::max).min(0.0);
        assert_eq!(
            v < 0.0,
            exact < 0.0,
            "voxel {x},{y},{z}: {v} against {exact}"
        );
        assert!(
            v.abs() >= exact.abs() - 1e-5 && v.abs() <= exact.abs() + far + 1e-5,
            "voxel {x},{y},{z}: {v} against {exact}"
        );
    }
    // No overwrite without --force.
    fails_with(&gpgpu(&["sdf", p(&obj), "--out", p(&out)]), &["f.npy"]);
    ok(&gpgpu(&[
        "sdf",
        p(&obj),
        "--resolution",
        "16",
        "--out",
        p(&out),
        "--force",
        "--cpu",
    ]));
}

#[test]
fn gltf_with_a_buffer_beside_it() {
    let d = TempDir::new("sdf-gltf");
    let m = mesh::shapes::icosphere(1.0, 1);
    let mut bin = Vec::new();
    for v in &m.positions {
        for c in v {
            bin.extend(c.to_le_bytes());
        }
    }
    let off = bin.len();
    for t in &m.triangles {
        for i in t {
            bin.extend((*i as u16).to_le_bytes());
        }
    }
    std::fs::write(d.path("ball.bin"), &bin).unwrap();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0,"scale":[2,2,2]}}],
        "meshes":[{{"name":"ball","primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "buffers":[{{"uri":"ball.bin","byteLength":{n}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{off}}},{{"buffer":0,"byteOffset":{off},"byteLength":{ilen}}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{nv},"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]}},
                     {{"bufferView":1,"componentType":5123,"count":{ni},"type":"SCALAR"}}]}}"#,
        n = bin.len(),
        ilen = bin.len() - off,
        nv = m.positions.len(),
        ni = 3 * m.triangles.len()
    );
    let g = d.path("ball.gltf");
    std::fs::write(&g, json).unwrap();
    let out = d.path("f.npy");
    ok(&gpgpu(&[
        "sdf",
        p(&g),
        "--resolution",
        "20",
        "--out",
        p(&out),
    ]));
    let f: Array3<f32> = read_npy(&out).unwrap();
    let c = f[[10, 10, 10]];
    // Scaled by 2 in the node: the centre is about 2 deep.
    assert!(c < -1.6 && c > -2.1, "centre {c}");
    std::fs::remove_file(d.path("ball.bin")).unwrap();
    fails_with(
        &gpgpu(&["sdf", p(&g), "--out", p(&d.path("g.npy"))]),
        &["ball.bin"],
    );
}

#[test]
fn bad_meshes_and_arguments_are_refused_in_words() {
    let d = TempDir::new("sdf-bad");
    let open = d.path("open.obj");
    std::fs::write(&open, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let out = d.path("f.npy");
    fails_with(
        &gpgpu(&["sdf", p(&open), "--out", p(&out)]),
        &["not closed", "--sign winding", "--sign none"],
    );
    ok(&gpgpu(&[
        "sdf",
        p(&open),
        "--sign",
        "none",
        "--resolution",
        "12",
        "--out",
        p(&out),
    ]));
    // The winding number signs the open triangle; the report compares it with the twin.
    let text = ok(&gpgpu(&[
        "sdf",
        p(&open),
        "--sign",
        "winding",
        "--resolution",
        "12",
        "--report",
        "--out",
        p(&d.path("w.npy")),
    ]));
    assert!(text.contains("against the CPU twin"), "{text}");
    let empty = d.path("empty.obj");
    std::fs::write(&empty, "").unwrap();
    fails_with(
        &gpgpu(&["sdf", p(&empty), "--out", p(&d.path("e.npy"))]),
        &["empty.obj", "empty"],
    );
    let nan = d.path("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n").unwrap();
    fails_with(
        &gpgpu(&["sdf", p(&nan), "--out", p(&d.path("n.npy"))]),
        &["vertex 2", "finite"],
    );
    fails_with(
        &gpgpu(&["sdf", p(&open), "--out", p(&d.path("x.vtk"))]),
        &["x.vtk", ".npy or .ktx2"],
    );
    fails_with(
        &gpgpu(&[
            "sdf",
            p(&open),
            "--bounds",
            "1,1,1,0,0,0",
            "--out",
            p(&d.path("b.npy")),
        ]),
        &["not a box"],
    );
    fails_with(
        &gpgpu(&[
            "sdf",
            p(&open),
            "--sign",
            "none",
            "--band",
            "1",
            "--out",
            p(&d.path("b.npy")),
        ]),
        &["voxel diagonal"],
    );
    fails_with(
        &gpgpu(&[
            "sdf",
            p(&d.path("missing.stl")),
            "--out",
            p(&d.path("m.npy")),
        ]),
        &["missing.stl"],
    );
    fails_with(
        &gpgpu(&[
            "sdf",
            p(&open),
            "--sign",
            "none",
            "--resolution",
            "4",
            "--out",
            p(&d.path("r.npy")),
        ]),
        &["padding"],
    );
}

#[test]
fn ktx2_fields_hold_the_npy_values() {
    let d = TempDir::new("sdf-ktx2");
    let obj = d.path("box.obj");
    std::fs::write(&obj, box_obj()).unwrap();
    let bake = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["sdf", p(&obj), "--resolution", "24", "--out", p(out)];
        args.extend_from_slice(extra);
        ok(&gpgpu(&args))
    };
    let npy = d.path("f.npy");
    bake(&npy, &[]);
    let want: Array3<f32> = read_npy(&npy).unwrap();
    let read = |path: &std::path::Path| {
        let bytes = std::fs::read(path).unwrap();
        let map = gpgpu::distmap::export::parse_ktx2(&bytes).unwrap();
        let g = &map.geometry;
        assert_eq!([g.depth, g.height, g.width], want.shape());
        (bytes, map)
    };
    // r32f (the default): the same values, bit for bit, and the box in its entry.
    let k32 = d.path("f.ktx2");
    let text = bake(&k32, &[]);
    assert!(text.contains("r32f texels"), "{text}");
    let (bytes, map) = read(&k32);
    assert_eq!(map.format, gpgpu::distmap::MapFormat::R32F);
    assert_eq!(map.values, want.as_slice().unwrap());
    let entry = String::from_utf8_lossy(&bytes);
    assert!(entry.contains("gpgpu.sdf\0lo="), "no gpgpu.sdf entry");
    // r16f: within the rounding it prints, which is within half an f16 step.
    let k16 = d.path("h.ktx2");
    let text = bake(&k16, &["--format", "r16f"]);
    let worst: f32 = text
        .split("stored within ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no rounding error in: {text}"));
    let (_, map) = read(&k16);
    assert_eq!(map.format, gpgpu::distmap::MapFormat::R16F);
    let mut seen = 0f32;
    for (&h, &f) in map.values.iter().zip(want.iter()) {
        assert!((h - f).abs() <= f.abs() / 2048.0 + 1e-7, "{h} against {f}");
        seen = seen.max((h - f).abs());
    }
    assert!(
        seen > 0.0 && (seen - worst).abs() <= 1e-3 * seen,
        "{seen} against {worst}"
    );

    // Formats and names that do not fit, and values past f16's range.
    fails_with(
        &gpgpu(&[
            "sdf",
            p(&obj),
            "--format",
            "r16f",
            "--out",
            p(&d.path("x.npy")),
        ]),
        &["--format is for a .ktx2 output"],
    );
    fails_with(
        &gpgpu(&["sdf", p(&obj), "--out", p(&d.path("x.raw"))]),
        &["x.raw", ".npy or .ktx2"],
    );
    let big = d.path("big.obj");
    std::fs::write(&big, box_obj_scaled(4e5)).unwrap();
    fails_with(
        &gpgpu(&[
            "sdf",
            p(&big),
            "--resolution",
            "16",
            "--format",
            "r16f",
            "--out",
            p(&d.path("big.ktx2")),
        ]),
        &["past what r16f stores", "r32f"],
    );
    assert!(!d.path("big.ktx2").exists());
}

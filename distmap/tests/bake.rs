//! Baking: GPU against the CPU twin, the voxel and value conventions, rounding, the
//! conservative guarantee, tiling, KTX2 round trips, maps at the demo's size and settings, and
//! the demo's own height maps.

mod common;

use std::path::Path;

use distmap::{
    BakeError, BakeOptions, Baker, DistanceMap, HeightMap, MapFormat, Pattern, bake_cpu, export,
    voxel,
};
use gpgpu_core::Gpu;
use gpgpu_core::testing::gpu;
use kernels::edt::{JfaVariant, Method};
use rand::{Rng, SeedableRng, rngs::StdRng};

/// Software adapters compute square roots correctly rounded, as the CPU does; hardware ones
/// may be an ulp off, which the rounding margins absorb but which can move a value by one
/// quantisation level.
fn exact_sqrt(g: &Gpu) -> bool {
    g.info().device_type.starts_with("CPU")
}

fn inputs() -> Vec<(&'static str, HeightMap)> {
    vec![
        (
            "cobbles",
            HeightMap::pattern(Pattern::Cobbles, 37, 29).unwrap(),
        ),
        ("bumps", HeightMap::pattern(Pattern::Bumps, 33, 40).unwrap()),
        ("steps", HeightMap::pattern(Pattern::Steps, 31, 17).unwrap()),
        ("text", HeightMap::pattern(Pattern::Text, 48, 48).unwrap()),
        (
            "flat",
            HeightMap::pattern(Pattern::Flat(0.4), 19, 23).unwrap(),
        ),
        (
            "zero",
            HeightMap::pattern(Pattern::Flat(0.0), 16, 9).unwrap(),
        ),
        (
            "one",
            HeightMap::pattern(Pattern::Flat(1.0), 9, 16).unwrap(),
        ),
        ("row", HeightMap::pattern(Pattern::Bumps, 41, 1).unwrap()),
        ("pixel", HeightMap::new(1, 1, vec![0.3]).unwrap()),
    ]
}

fn assert_same(c: &distmap::Baked, q: &distmap::Baked, exact: bool, what: &str) {
    assert_eq!(c.raw.len(), q.raw.len(), "{what}");
    if exact {
        assert_eq!(c.raw, q.raw, "{what}: raw");
        assert_eq!(c.map.values, q.map.values, "{what}: stored");
    } else {
        for (i, (a, b)) in c.raw.iter().zip(&q.raw).enumerate() {
            assert!(
                (a - b).abs() <= 4.0 * f32::EPSILON,
                "{what}: raw voxel {i}: {a} vs {b}"
            );
        }
        let quantum = q.map.format.quantum() * 1.01;
        for (i, (a, b)) in c.map.values.iter().zip(&q.map.values).enumerate() {
            assert!(
                (a - b).abs() <= quantum,
                "{what}: stored voxel {i}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn gpu_exact_bake_equals_cpu_exact_bake() {
    let g = gpu();
    let baker = Baker::new(g).unwrap();
    let exact = exact_sqrt(g);
    for (name, h) in inputs() {
        for (depth, bump, wrap, floor) in
            [(7, 1.0, false, 0), (16, 0.25, true, 2), (5, 2.5, false, 1)]
        {
            for format in MapFormat::ALL {
                for conservative in [false, true] {
                    let opts = BakeOptions {
                        depth,
                        bump_depth: bump,
                        wrap,
                        floor,
                        format,
                        conservative,
                        ..Default::default()
                    };
                    let c = bake_cpu(&h, &opts).unwrap();
                    let q = baker.bake(&h, &opts).unwrap();
                    let what = format!(
                        "{name} d={depth} bump={bump} wrap={wrap} floor={floor} {format} cons={conservative}"
                    );
                    assert_same(&c, &q, exact, &what);
                }
            }
        }
    }
}

#[test]
fn gpu_jump_flooding_bakes_equal_cpu_ones() {
    let g = gpu();
    let baker = Baker::new(g).unwrap();
    let h = HeightMap::pattern(Pattern::Cobbles, 45, 38).unwrap();
    for v in [
        JfaVariant::Jfa,
        JfaVariant::JfaPlus1,
        JfaVariant::JfaPlus2,
        JfaVariant::OnePlusJfa,
    ] {
        let opts = BakeOptions {
            depth: 12,
            method: Method::Jfa(v),
            format: MapFormat::R16,
            ..Default::default()
        };
        let c = bake_cpu(&h, &opts).unwrap();
        let q = baker.bake(&h, &opts).unwrap();
        assert_same(&c, &q, exact_sqrt(g), &format!("{v:?}"));
    }
    let err = baker
        .bake(
            &h,
            &BakeOptions {
                method: Method::Danielsson,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("CPU"), "{err}");
}

#[test]
fn gpu_bakes_are_bit_identical_run_to_run() {
    let g = gpu();
    let baker = Baker::new(g).unwrap();
    let h = HeightMap::pattern(Pattern::Text, 64, 48).unwrap();
    for format in MapFormat::ALL {
        let opts = BakeOptions {
            format,
            conservative: true,
            ..Default::default()
        };
        let a = baker.bake(&h, &opts).unwrap();
        let b = baker.bake(&h, &opts).unwrap();
        let bits = |m: &DistanceMap| m.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.map), bits(&b.map), "{format}");
        assert_eq!(export::ktx2_bytes(&a.map), export::ktx2_bytes(&b.map));
    }
}

#[test]
fn voxels_follow_the_documented_convention() {
    // A column of height h holds ceil(h * D) solid voxels, at least `floor`.
    let h = HeightMap::new(4, 1, vec![0.0, 0.26, 0.5, 1.0]).unwrap();
    let g = BakeOptions {
        depth: 8,
        ..Default::default()
    }
    .geometry(&h)
    .unwrap();
    let m = voxel::voxelize(&h, &g, 0).unwrap();
    let solid = |x: usize| (0..8).filter(|&z| m.get(x, 0, z) == Some(0)).count();
    assert_eq!([solid(0), solid(1), solid(2), solid(3)], [0, 3, 4, 8]);
    let m = voxel::voxelize(&h, &g, 2).unwrap();
    assert_eq!(solid_of(&m, 0), 2);
    fn solid_of(m: &kernels::edt::Mask, x: usize) -> usize {
        (0..8).filter(|&z| m.get(x, 0, z) == Some(0)).count()
    }
}

#[test]
fn values_are_normalised_centre_distances() {
    // Flat at 0.5 of 16 slices: slices 0..8 solid; slice z >= 8 is z - 7 slices above the top
    // solid centre, so with slices `s` texel widths thick its value is (z - 7) s / (16 s).
    for bump in [1.0f32, 0.5, 3.0] {
        let h = HeightMap::pattern(Pattern::Flat(0.5), 5, 4).unwrap();
        let opts = BakeOptions {
            bump_depth: bump,
            format: MapFormat::R32F,
            ..Default::default()
        };
        let b = bake_cpu(&h, &opts).unwrap();
        for z in 0..16 {
            let want = if z < 8 { 0.0 } else { (z - 7) as f32 / 16.0 };
            assert!((b.raw[z * 20 + 7] - want).abs() < 1e-6, "bump {bump} z {z}");
        }
    }
    // No solid voxel: the clamp everywhere; all solid: zero everywhere.
    let zero = bake_cpu(
        &HeightMap::pattern(Pattern::Flat(0.0), 6, 6).unwrap(),
        &BakeOptions::default(),
    )
    .unwrap();
    assert!(zero.raw.iter().all(|&v| v == 1.0));
    assert!(zero.map.values.iter().all(|&v| v > 0.99 && v <= 1.0));
    let one = bake_cpu(
        &HeightMap::pattern(Pattern::Flat(1.0), 6, 6).unwrap(),
        &BakeOptions::default(),
    )
    .unwrap();
    assert!(one.raw.iter().chain(&one.map.values).all(|&v| v == 0.0));
}

#[test]
fn stored_values_round_down_within_one_quantum() {
    let h = HeightMap::pattern(Pattern::Bumps, 40, 40).unwrap();
    for format in MapFormat::ALL {
        let b = bake_cpu(
            &h,
            &BakeOptions {
                format,
                ..Default::default()
            },
        )
        .unwrap();
        for (&r, &s) in b.raw.iter().zip(&b.map.values) {
            assert!(s <= r, "{format}: stored {s} above {r}");
            assert!(
                r - s <= format.quantum() * 1.001,
                "{format}: {s} too far below {r}"
            );
        }
        let rows = BakeError::both(&b, &b).unwrap();
        assert_eq!(rows[1].overestimated, 0);
        assert_eq!(rows[1].wrong, 0, "{format}: within one quantum");
    }
}

/// The exact field at a point: distance to the nearest solid voxel centre, clamped at the slab
/// depth, normalised; by brute force.
fn field(solid: &[[f64; 3]], p: [f64; 3], l: f64, wrap: Option<(f64, f64)>) -> f64 {
    let mut best = f64::INFINITY;
    for c in solid {
        let mut d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        if let Some((w, h)) = wrap {
            d[0] = d[0].abs().min(w - d[0].abs());
            d[1] = d[1].abs().min(h - d[1].abs());
        }
        best = best.min((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
    }
    best.min(l) / l
}

fn worst_trilinear_excess(h: &HeightMap, opts: &BakeOptions, points: usize) -> f64 {
    let b = bake_cpu(h, opts).unwrap();
    let g = b.map.geometry;
    let mask = voxel::voxelize(h, &g, opts.floor).unwrap();
    let mut solid = Vec::new();
    for z in 0..g.depth {
        for y in 0..g.height {
            for x in 0..g.width {
                if mask.get(x, y, z) == Some(0) {
                    solid.push([
                        x as f64 + 0.5,
                        y as f64 + 0.5,
                        (z as f64 + 0.5) * g.slice as f64,
                    ]);
                }
            }
        }
    }
    let l = g.slab_depth() as f64;
    let wrap = g.wrap.then_some((g.width as f64, g.height as f64));
    let mut rng = StdRng::seed_from_u64(7);
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..points {
        let p = [
            rng.random::<f64>() * g.width as f64,
            rng.random::<f64>() * g.height as f64,
            rng.random::<f64>() * l,
        ];
        worst = worst.max(b.map.trilinear(p) - field(&solid, p, l, wrap));
    }
    worst
}

#[test]
fn conservative_maps_never_overestimate_even_filtered() {
    let h = HeightMap::pattern(Pattern::Text, 24, 24).unwrap();
    for (format, bump, wrap) in [
        (MapFormat::R8, 1.0, false),
        (MapFormat::R16, 0.5, true),
        (MapFormat::R16F, 2.0, false),
        (MapFormat::R32F, 1.0, true),
    ] {
        let opts = BakeOptions {
            depth: 8,
            bump_depth: bump,
            wrap,
            format,
            conservative: true,
            ..Default::default()
        };
        let b = bake_cpu(&h, &opts).unwrap();
        assert!(
            b.map.values.iter().zip(&b.raw).all(|(s, r)| s <= r),
            "{format}: a voxel overestimated"
        );
        let worst = worst_trilinear_excess(&h, &opts, 4000);
        assert!(
            worst <= 0.0,
            "{format} bump {bump}: a filtered sample overestimates by {worst}"
        );
    }
    // Without the bound, filtering does overestimate: the guarantee is not free.
    let opts = BakeOptions {
        depth: 8,
        format: MapFormat::R32F,
        ..Default::default()
    };
    assert!(worst_trilinear_excess(&h, &opts, 4000) > 0.0);
}

#[test]
fn wrapped_bakes_equal_the_centre_of_a_tiled_bake() {
    // Distances clamp at the slab depth (6 texels), less than a tile: the centre tile of a
    // 3 x 3 tiling baked without wrap sees the same neighbourhood as a wrapped bake.
    let h = HeightMap::pattern(Pattern::Cobbles, 14, 12).unwrap();
    let (w, ht) = (h.width(), h.height());
    let tiled = HeightMap::from_fn(3 * w, 3 * ht, |x, y| h.get(x % w, y % ht)).unwrap();
    let opts = BakeOptions {
        depth: 6,
        format: MapFormat::R32F,
        ..Default::default()
    };
    let wrapped = bake_cpu(
        &h,
        &BakeOptions {
            wrap: true,
            ..opts.clone()
        },
    )
    .unwrap();
    let big = bake_cpu(&tiled, &opts).unwrap();
    for z in 0..6 {
        for y in 0..ht {
            for x in 0..w {
                let a = wrapped.raw[(z * ht + y) * w + x];
                let b = big.raw[(z * 3 * ht + y + ht) * 3 * w + x + w];
                assert_eq!(a, b, "({x}, {y}, {z})");
            }
        }
    }
}

#[test]
fn ktx2_round_trips_through_a_ktx2_reader() {
    let dir = std::env::temp_dir().join(format!("distmap-ktx2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let h = HeightMap::pattern(Pattern::Steps, 21, 13).unwrap();
    for format in MapFormat::ALL {
        let b = bake_cpu(
            &h,
            &BakeOptions {
                depth: 5,
                bump_depth: 0.75,
                wrap: true,
                format,
                conservative: true,
                ..Default::default()
            },
        )
        .unwrap();
        let path = dir.join(format!("map-{format}.ktx2"));
        export::write_ktx2(&b.map, &path, export::Overwrite::Replace).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        // An independent reader: the ktx2 crate.
        let r = ktx2::Reader::new(&bytes[..]).unwrap();
        let hd = r.header();
        assert_eq!(hd.format.map(|f| f.value()), Some(format.vk_format()));
        assert_eq!(
            (hd.pixel_width, hd.pixel_height, hd.pixel_depth),
            (21, 13, 5)
        );
        assert_eq!((hd.level_count, hd.face_count, hd.layer_count), (1, 1, 0));
        assert_eq!(hd.type_size as usize, format.bytes());
        let level = r.levels().next().unwrap();
        assert_eq!(level.data, &b.map.encoded()[..]);
        assert_eq!(r.dfd_blocks().count(), 1);
        // And ours restores the geometry.
        let back = export::read_ktx2(&path).unwrap();
        assert_eq!(back, b.map);
    }
    // Garbage and truncation are errors, not panics.
    let good = std::fs::read(dir.join("map-r8.ktx2")).unwrap();
    for bad in [
        &b"not a ktx2 file at all"[..],
        &good[..good.len() - 1],
        &good[..60],
        &[],
    ] {
        assert!(export::parse_ktx2(bad).is_err());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn npy_and_contact_sheet_exports() {
    use ndarray_npy::ReadNpyExt;
    let dir = std::env::temp_dir().join(format!("distmap-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let h = HeightMap::pattern(Pattern::Bumps, 12, 10).unwrap();
    let b = bake_cpu(
        &h,
        &BakeOptions {
            depth: 5,
            format: MapFormat::R16,
            ..Default::default()
        },
    )
    .unwrap();
    export::write_npy(&b.map, &dir.join("m.npy"), export::Overwrite::Replace).unwrap();
    let a =
        ndarray::Array3::<f32>::read_npy(std::fs::File::open(dir.join("m.npy")).unwrap()).unwrap();
    assert_eq!(a.dim(), (5, 10, 12));
    assert_eq!(a[[3, 7, 9]], b.map.get(9, 7, 3));
    let (w, hh, px) = export::contact_sheet(&b.map);
    // 5 slices in 3 columns and 2 rows, a pixel between slices.
    assert_eq!((w, hh), (3 * 13 + 1, 2 * 11 + 1));
    assert_eq!(px[w + 1], (b.map.get(0, 0, 0) * 255.0).round() as u8);
    export::write_contact_sheet(&b.map, &dir.join("s.png"), export::Overwrite::Replace).unwrap();
    let img = image::open(dir.join("s.png")).unwrap();
    assert_eq!((img.width() as usize, img.height() as usize), (w, hh));
    export::write_normal_map(
        &h,
        5.0,
        true,
        &dir.join("n.png"),
        export::Overwrite::Replace,
    )
    .unwrap();
    assert_eq!(image::open(dir.join("n.png")).unwrap().width(), 12);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn derived_normals_tile_and_face_up_on_flat_maps() {
    let flat = HeightMap::pattern(Pattern::Flat(0.3), 8, 8).unwrap();
    assert!(
        flat.normals(16.0, false)
            .iter()
            .all(|n| *n == [0.0, 0.0, 1.0])
    );
    // A ramp rising along x: normals lean towards -x; wrapped, the seam column sees the drop.
    let ramp = HeightMap::from_fn(8, 4, |x, _| x as f32 / 7.0).unwrap();
    let n = ramp.normals(7.0, false);
    assert!(n.iter().all(|v| v[0] < 0.0 && v[1] == 0.0));
    let nw = ramp.normals(7.0, true);
    assert!(
        nw[0][0] > 0.0 && nw[7][0] > 0.0,
        "the wrapped seam sees the cliff"
    );
}

#[test]
fn bad_inputs_are_clear_errors() {
    let h = HeightMap::pattern(Pattern::Bumps, 8, 8).unwrap();
    let cases: Vec<(BakeOptions, &str)> = vec![
        (
            BakeOptions {
                depth: 0,
                ..Default::default()
            },
            "depth",
        ),
        (
            BakeOptions {
                bump_depth: f32::NAN,
                ..Default::default()
            },
            "bump depth",
        ),
        (
            BakeOptions {
                bump_depth: -1.0,
                ..Default::default()
            },
            "bump depth",
        ),
        (
            BakeOptions {
                floor: 17,
                ..Default::default()
            },
            "floor",
        ),
    ];
    for (o, needle) in cases {
        let e = bake_cpu(&h, &o).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
    assert!(
        HeightMap::new(0, 4, vec![])
            .unwrap_err()
            .to_string()
            .contains("empty")
    );
    assert!(
        HeightMap::new(2, 1, vec![0.5, 1.5])
            .unwrap_err()
            .to_string()
            .contains("[0, 1]")
    );
    assert!(HeightMap::new(2, 1, vec![0.5, f32::NAN]).is_err());
    assert!(
        HeightMap::new(20000, 1, vec![0.0; 20000])
            .unwrap_err()
            .to_string()
            .contains("16384")
    );
    let e = HeightMap::load(Path::new("/nonexistent/h.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no such file"), "{e}");
    assert!(HeightMap::from_png(b"\x89PNG\r\n\x1a\nbroken").is_err());
    // NPY of the wrong dtype and of the wrong rank.
    use ndarray_npy::WriteNpyExt;
    let mut v = Vec::new();
    ndarray::Array2::<f32>::zeros((2, 2))
        .write_npy(&mut v)
        .unwrap();
    // Unicode strings: a dtype NumPy has and no height map is.
    let at = v.windows(3).position(|w| w == b"<f4").unwrap();
    v[at..at + 3].copy_from_slice(b"<U1");
    let e = HeightMap::from_npy(&v).unwrap_err();
    assert!(e.contains("unsupported") && e.contains("<U1"), "{e}");
    // float64, NumPy's default, is a height map like its float32.
    let mut v = Vec::new();
    ndarray::Array2::<f64>::from_elem((2, 2), 0.25)
        .write_npy(&mut v)
        .unwrap();
    assert_eq!(HeightMap::from_npy(&v).unwrap().data(), &[0.25; 4]);
    let mut v = Vec::new();
    ndarray::Array3::<f32>::zeros((2, 2, 2))
        .write_npy(&mut v)
        .unwrap();
    assert!(HeightMap::from_npy(&v).unwrap_err().contains("2D"));
    // A header that claims far more than the file holds is refused before anything is
    // allocated for it (ndarray-npy would allocate the claim and abort the process).
    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }";
    let mut header = dict.to_string();
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend_from_slice(&(header.len() as u16).to_le_bytes());
    v.extend_from_slice(header.as_bytes());
    v.extend_from_slice(&[0u8; 64]);
    let e = HeightMap::from_npy(&v).unwrap_err();
    assert!(
        e.contains("claims") || e.contains("holds") || e.contains("truncated"),
        "{e}"
    );
}

#[test]
fn png_heights_read_the_first_channel_at_full_precision() {
    use image::{ImageBuffer, Luma, Rgb};
    let mut bytes = Vec::new();
    let img: ImageBuffer<Rgb<u16>, Vec<u16>> =
        ImageBuffer::from_fn(3, 2, |x, y| Rgb([(x * 20000 + y) as u16, 65535, 0]));
    image::DynamicImage::ImageRgb16(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    let h = HeightMap::from_png(&bytes).unwrap();
    assert_eq!((h.width(), h.height()), (3, 2));
    assert_eq!(h.get(2, 1), 40001.0 / 65535.0);
    let mut bytes = Vec::new();
    let img: ImageBuffer<Luma<u8>, Vec<u8>> =
        ImageBuffer::from_fn(2, 2, |x, _| Luma([(x * 255) as u8]));
    image::DynamicImage::ImageLuma8(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    assert_eq!(
        HeightMap::from_png(&bytes).unwrap().data(),
        &[0.0, 1.0, 0.0, 1.0]
    );
}

/// The demo's settings: 16 slices, a solid floor of z <= 1; GPU against CPU, and the demo's own
/// Danielsson sweep close to the exact bake.
fn bake_like_the_demo(baker: &Baker, name: &str, h: &HeightMap) {
    let opts = BakeOptions {
        floor: 2,
        ..Default::default()
    };
    let c = bake_cpu(h, &opts).unwrap();
    let q = baker.bake(h, &opts).unwrap();
    assert_same(&c, &q, exact_sqrt(baker.gpu()), name);
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    eprintln!(
        "{name} {}x{}x16: GPU {:.2} ms of GPU time ({:.1} ms wall), CPU {:.1} ms",
        h.width(),
        h.height(),
        q.gpu_time.map(ms).unwrap_or(f64::NAN),
        ms(q.wall),
        ms(c.wall)
    );
    let d = bake_cpu(
        h,
        &BakeOptions {
            method: Method::Danielsson,
            ..opts.clone()
        },
    )
    .unwrap();
    let r = BakeError::both(&d, &c).unwrap();
    assert!(r[0].wrong_share < 0.05, "{name}: {:?}", r[0]);
}

/// `h` as its PNG would hold it, `bits` per sample: heights quantised to 8 or 16 bits, like the
/// demo's maps, whose levels make many ties between equally near seeds.
fn quantised(h: &HeightMap, bits: u32) -> HeightMap {
    use image::{DynamicImage, ImageBuffer, Luma};
    let (w, hh) = (h.width() as u32, h.height() as u32);
    let level = |x: u32, y: u32, max: f32| (h.get(x as usize, y as usize) * max).round();
    let img = if bits == 8 {
        DynamicImage::ImageLuma8(ImageBuffer::from_fn(w, hh, |x, y| {
            Luma([level(x, y, 255.0) as u8])
        }))
    } else {
        DynamicImage::ImageLuma16(ImageBuffer::from_fn(w, hh, |x, y| {
            Luma([level(x, y, 65535.0) as u16])
        }))
    };
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    HeightMap::from_png(&png).unwrap()
}

#[test]
fn demo_sized_quantised_maps_bake_the_same_on_gpu_and_cpu() {
    let baker = Baker::new(gpu()).unwrap();
    for (name, pattern, bits) in [
        ("cobbles 16-bit", Pattern::Cobbles, 16),
        ("text 8-bit", Pattern::Text, 8),
        ("steps 8-bit", Pattern::Steps, 8),
    ] {
        let h = quantised(&HeightMap::pattern(pattern, 256, 256).unwrap(), bits);
        bake_like_the_demo(&baker, name, &h);
    }
}

#[test]
fn demo_height_maps_bake_the_same_on_gpu_and_cpu() {
    const MAPS: [&str; 4] = ["stone", "text", "fan", "nveye"];
    let files = MAPS.map(|m| format!("{m}-height.png"));
    let files: Vec<&str> = files.iter().map(String::as_str).collect();
    let Some(dir) = common::demo_data("demo_height_maps_bake_the_same_on_gpu_and_cpu", &files)
    else {
        return;
    };
    let baker = Baker::new(gpu()).unwrap();
    for (name, file) in MAPS.iter().zip(&files) {
        let h = HeightMap::load(&dir.join(file)).unwrap();
        bake_like_the_demo(&baker, name, &h);
    }
}

#[test]
fn ktx2_fuzz_round_trips_and_survives_mutations() {
    // Random geometries, formats and values round-trip exactly; random corruptions of the
    // files are errors or maps, never panics. `DISTMAP_FUZZ_SCALE=N` runs N times as many.
    let scale: usize = std::env::var("DISTMAP_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut rng = StdRng::seed_from_u64(0x6b7478);
    let mut files = Vec::new();
    for _ in 0..300 * scale {
        let geometry = distmap::Geometry {
            width: rng.random_range(1..24),
            height: rng.random_range(1..24),
            depth: rng.random_range(1..9),
            slice: rng.random_range(0.01f32..10.0),
            wrap: rng.random(),
        };
        let format = MapFormat::ALL[rng.random_range(0..4)];
        let mut bytes = Vec::new();
        for _ in 0..geometry.len() {
            format.encode(rng.random::<f32>(), &mut bytes);
        }
        let map = DistanceMap::from_encoded(geometry, format, rng.random(), &bytes).unwrap();
        let file = export::ktx2_bytes(&map);
        assert_eq!(export::parse_ktx2(&file).unwrap(), map);
        files.push(file);
    }
    let mut survived = 0;
    for i in 0..6000 * scale {
        let mut f = files[i % files.len()].clone();
        match rng.random_range(0..4) {
            0 => {
                let n = rng.random_range(1..8);
                for _ in 0..n {
                    let at = rng.random_range(0..f.len());
                    f[at] ^= 1 << rng.random_range(0..8);
                }
            }
            1 => f.truncate(rng.random_range(0..f.len())),
            2 => {
                // A header field set to an extreme value.
                let at = 12 + 4 * rng.random_range(0..17usize);
                let v = [0u32, 1, u32::MAX, 0x8000_0000, 65536][rng.random_range(0..5)];
                f[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
            _ => f.extend((0..rng.random_range(1..64)).map(|_| rng.random::<u8>())),
        }
        if export::parse_ktx2(&f).is_ok() {
            survived += 1;
        }
    }
    // Most corruptions are caught; the rest are still well-formed maps.
    assert!(survived < 6000 * scale, "no corruption was ever detected");
}

//! The stream layer on whatever adapter is present (lavapipe in CI, llvmpipe with WGPU_BACKEND=gl).

mod common;

use common::{gpu, skip};
use gpgpu::core::{
    Buffer, Error, Gpu, GpuOptions, KernelSpec, PingPong, SamplerDesc, TexFormat, Texture,
    TimingSource, Value,
};

const LENGTHS: [usize; 5] = [1, 255, 256, 257, 1_000_003];

fn round_trip<T: bytemuck::Pod + PartialEq + std::fmt::Debug>(make: impl Fn(usize) -> T) {
    for &n in &LENGTHS {
        let data: Vec<T> = (0..n).map(&make).collect();
        let b = Buffer::from_slice(gpu(), &data).unwrap();
        assert_eq!(b.len(), n);
        assert_eq!(b.read_blocking().unwrap(), data, "length {n}");
        let z = Buffer::<T>::zeroed(gpu(), n).unwrap();
        assert!(
            z.read_blocking()
                .unwrap()
                .iter()
                .all(|v| bytemuck::bytes_of(v).iter().all(|&b| b == 0))
        );
    }
}

#[test]
fn adapter_choice_and_overrides() {
    let g = gpu();
    let all = Gpu::enumerate(&GpuOptions::default()).unwrap();
    assert!(!all.is_empty());
    assert_eq!(all.iter().filter(|a| a.chosen).count(), 1);
    assert!(!g.info().reason.is_empty());
    // Naming the chosen adapter by a substring of its name finds it again.
    let sub: String = g.info().name.chars().take(6).collect();
    let named = Gpu::with_options(&GpuOptions {
        adapter: Some(sub.to_uppercase()),
        backends: None,
    })
    .unwrap();
    assert_eq!(named.info().name, g.info().name);
    assert!(named.info().reason.contains("GPGPU_ADAPTER"));
    // An adapter that does not exist is an error listing what does.
    let e = Gpu::with_options(&GpuOptions {
        adapter: Some("no-such-gpu-9000".into()),
        backends: None,
    })
    .unwrap_err();
    assert!(matches!(e, Error::AdapterNotFound { .. }), "{e}");
    assert!(e.to_string().contains(&g.info().name), "{e}");
    // The adapter's own limits, not WebGPU's defaults.
    assert_eq!(
        g.limits().max_storage_buffer_binding_size,
        g.adapter().limits().max_storage_buffer_binding_size
    );
}

#[test]
fn buffers_round_trip_every_type_and_length() {
    round_trip(|i| i as f32 * 0.5 - 7.0);
    round_trip(|i| i as u32 ^ 0xdead_beef);
    round_trip(|i| -(i as i32) * 3);
    round_trip(|i| (i % 251) as u8);
    round_trip(|i| [i as f32, 1.0, -2.0, i as f32 * 0.25]);
}

#[test]
fn buffers_from_ndarray_write_and_async_read() {
    let a = ndarray::Array2::from_shape_fn((3, 5), |(r, c)| (r * 10 + c) as f32);
    let t = a.t();
    let b = Buffer::from_array(gpu(), &t).unwrap();
    let back = b.read_array(&[5, 3]).unwrap();
    assert_eq!(back, t.into_dyn());
    b.write(2, &[100.0, 101.0]).unwrap();
    let v = futures::executor::block_on(b.read()).unwrap();
    assert_eq!(&v[..5], &[0.0, 10.0, 100.0, 101.0, 11.0]);
    assert!(b.write(14, &[1.0, 2.0]).is_err());
    assert!(b.read_array(&[4, 4]).is_err());
}

#[test]
fn sizes_past_the_limits_are_refused_naming_the_limit() {
    let max = Buffer::<f32>::max_len(gpu());
    let e = Buffer::<f32>::zeroed(gpu(), max + 1).unwrap_err();
    match &e {
        Error::LimitExceeded {
            limit,
            requested,
            max: m,
            ..
        } => {
            assert!(
                limit.contains("max_storage_buffer_binding_size")
                    || limit.contains("max_buffer_size")
            );
            assert_eq!(*requested, (max as u64 + 1) * 4);
            assert!(*m < *requested);
        }
        other => panic!("expected LimitExceeded, got {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("max_") && msg.contains(&((max as u64 + 1) * 4).to_string()),
        "{msg}"
    );
    let e = Texture::new_2d(
        gpu(),
        gpu().limits().max_texture_dimension_2d + 1,
        4,
        TexFormat::R32Float,
    )
    .unwrap_err();
    assert!(e.to_string().contains("max_texture_dimension_2d"), "{e}");
}

#[test]
fn wgsl_compile_errors_carry_the_line() {
    let src = "@group(0) @binding(0) var<storage, read_write> o: array<u32>;\n\n@compute @workgroup_size(1)\nfn main() {\n    o[0] = undefined_thing + 1u;\n}\n";
    let e = gpu()
        .kernel(&KernelSpec::new("bad.wgsl", src, "main"))
        .unwrap_err();
    match &e {
        Error::ShaderCompile { location, .. } => {
            assert_eq!(location.file, "bad.wgsl");
            assert_eq!(location.line, 5);
            assert!(location.text.contains("undefined_thing"));
        }
        other => panic!("expected ShaderCompile, got {other}"),
    }
    assert!(e.to_string().contains("bad.wgsl:5"), "{e}");

    // An error inside an include points into the include.
    let name = gpu()
        .register_include(
            "test/broken.wgsl",
            "fn helper() -> u32 {\n    return 1u +;\n}\n",
        )
        .unwrap();
    assert_eq!(name, "user/test/broken.wgsl");
    let e = gpu()
        .kernel(&KernelSpec::new(
            "user.wgsl",
            "#include \"user/test/broken.wgsl\"\n@compute @workgroup_size(1) fn main() {}\n",
            "main",
        ))
        .unwrap_err();
    assert!(e.to_string().contains("user/test/broken.wgsl:2"), "{e}");

    let e = gpu()
        .kernel(&KernelSpec::new(
            "k",
            "@compute @workgroup_size(1) fn main() {}",
            "nope",
        ))
        .unwrap_err();
    assert!(
        matches!(e, Error::NoEntryPoint { .. }) && e.to_string().contains("main"),
        "{e}"
    );
    let e = gpu()
        .kernel(
            &KernelSpec::new("k", "@compute @workgroup_size(1) fn main() {}", "main")
                .constants(&[("WG", Value::U32(64))]),
        )
        .unwrap_err();
    assert!(e.to_string().contains("WG"), "{e}");
    let e = gpu()
        .kernel(&KernelSpec::new("k", "#include \"missing.wgsl\"\n", "main"))
        .unwrap_err();
    assert!(
        e.to_string().contains("missing.wgsl") && e.to_string().contains("k:1"),
        "{e}"
    );
}

#[test]
fn validation_errors_are_returned_not_panicked() {
    // A uniform binding past max_uniform_buffer_binding_size passes our own checks and is
    // refused by wgpu's validation: it must come back as an error value.
    let src = "struct Big { v: array<vec4<f32>, 4096> }\n@group(0) @binding(0) var<uniform> u: Big;\n@group(0) @binding(1) var<storage, read_write> o: array<f32>;\n@compute @workgroup_size(1) fn main() { o[0] = u.v[0].x; }\n";
    let k = gpu()
        .kernel(&KernelSpec::new("uniform.wgsl", src, "main"))
        .unwrap();
    let too_big = Buffer::<f32>::zeroed(
        gpu(),
        (gpu().limits().max_uniform_buffer_binding_size as usize) / 4 + 64,
    )
    .unwrap();
    let out = Buffer::<f32>::zeroed(gpu(), 1).unwrap();
    let e = k.bind(&[too_big.binding(), out.binding()]).unwrap_err();
    assert!(matches!(e, Error::Validation(_)), "{e}");
    // Wrong number and kind of bindings are refused before wgpu sees them.
    assert!(k.bind(&[out.binding()]).is_err());
    let tex = Texture::new_2d(gpu(), 4, 4, TexFormat::R32Float).unwrap();
    assert!(k.bind(&[tex.binding(), out.binding()]).is_err());
    // The device still works afterwards.
    gpu().check().unwrap();
}

const RING: &str = r#"
#include "gpgpu/index.wgsl"
struct P { n: u32 }
@group(0) @binding(0) var<storage, read> src: array<f32>;
@group(0) @binding(1) var<storage, read_write> dst: array<f32>;
@group(0) @binding(2) var<uniform> p: P;
override WG: u32 = 64;
@compute @workgroup_size(WG)
fn step(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let i = gpgpu_linear_index(wid, nwg, li, WG);
    if i >= p.n { return; }
    dst[i] = 0.5 * (src[(i + p.n - 1u) % p.n] + src[(i + 1u) % p.n]);
}
"#;

#[test]
fn pingpong_100_swaps_match_the_closed_form() {
    // On a ring, averaging the two neighbours maps cos(2 pi k i / n) to cos(2 pi k / n) times itself.
    let (n, k, steps) = (1000usize, 3.0f64, 100);
    let w = 2.0 * std::f64::consts::PI * k / n as f64;
    let init: Vec<f32> = (0..n).map(|i| (w * i as f64).cos() as f32).collect();
    let kernel = gpu()
        .kernel(&KernelSpec::new("ring", RING, "step").constants(&[("WG", Value::U32(64))]))
        .unwrap();
    let p = Buffer::from_slice(gpu(), &[n as u32]).unwrap();
    let mut pp = PingPong::new(
        Buffer::from_slice(gpu(), &init).unwrap(),
        Buffer::zeroed(gpu(), n).unwrap(),
    )
    .unwrap();
    let binds = pp
        .bind(&kernel, |r, w| {
            vec![
                ("src", r.binding()),
                ("dst", w.binding()),
                ("p", p.binding()),
            ]
        })
        .unwrap();
    let mut rec = gpu().recorder();
    for _ in 0..steps {
        rec.dispatch_1d(&kernel, &[binds.current(&pp).unwrap()], n as u64)
            .unwrap();
        pp.swap();
    }
    assert_eq!(rec.dispatch_count(), steps as u64);
    rec.run().unwrap();
    let got = pp.front().read_blocking().unwrap();
    let decay = w.cos().powi(steps);
    let max_err = (0..n)
        .map(|i| (got[i] as f64 - decay * (w * i as f64).cos()).abs())
        .fold(0.0, f64::max);
    assert!(
        max_err < 1e-5,
        "max error {max_err} against the closed form (decay {decay})"
    );
    assert!(decay < 0.99, "the test must actually decay the mode");
}

const INC: &str = "@group(0) @binding(0) var<storage, read_write> c: array<u32>;\n@compute @workgroup_size(64) fn inc(@builtin(global_invocation_id) g: vec3<u32>) { if g.x < arrayLength(&c) { c[g.x] = c[g.x] + 1u; } }\n";

#[test]
fn one_submit_with_1000_dispatches() {
    let k = gpu().kernel(&KernelSpec::new("inc", INC, "inc")).unwrap();
    let c = Buffer::<u32>::zeroed(gpu(), 100).unwrap();
    let bg = k.bind(&[c.binding()]).unwrap();
    let mut rec = gpu().recorder();
    for _ in 0..1000 {
        rec.dispatch_1d(&k, &[&bg], 100).unwrap();
    }
    assert_eq!(rec.dispatch_count(), 1000);
    rec.run().unwrap();
    assert!(c.read_blocking().unwrap().iter().all(|&v| v == 1000));
}

#[test]
fn kernels_compile_once_per_source_entry_and_constants() {
    // A Gpu of its own: the shared one's cache grows while other tests run beside this one.
    let gpu = gpgpu_core::testing::new_gpu();
    let gpu = || &gpu;
    let before = gpu().compiled_kernels();
    let a = gpu()
        .kernel(&KernelSpec::new("ring", RING, "step").constants(&[("WG", Value::U32(32))]))
        .unwrap();
    let after_one = gpu().compiled_kernels();
    let b = gpu()
        .kernel(&KernelSpec::new("ring again", RING, "step").constants(&[("WG", Value::U32(32))]))
        .unwrap();
    assert_eq!(gpu().compiled_kernels(), after_one);
    assert!(after_one > before || before > 0);
    assert_eq!(a.workgroup_size(), [32, 1, 1]);
    assert_eq!(b.workgroup_size(), [32, 1, 1]);
    let c = gpu()
        .kernel(&KernelSpec::new("ring", RING, "step").constants(&[("WG", Value::U32(128))]))
        .unwrap();
    assert_eq!(c.workgroup_size(), [128, 1, 1]);
    assert_eq!(gpu().compiled_kernels(), after_one + 1);
}

const IOTA: &str = "#include \"gpgpu/index.wgsl\"\n@group(0) @binding(0) var<storage, read_write> o: array<u32>;\n@compute @workgroup_size(1) fn iota(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_index) li: u32) { let i = gpgpu_linear_index(wid, nwg, li, 1u); if i < arrayLength(&o) { o[i] = i + 1u; } }\n";

#[test]
fn dispatches_past_the_per_dimension_limit_are_folded() {
    let max = gpu().limits().max_compute_workgroups_per_dimension as usize;
    let n = max + 4321;
    let k = gpu()
        .kernel(&KernelSpec::new("iota", IOTA, "iota"))
        .unwrap();
    let o = Buffer::<u32>::zeroed(gpu(), n).unwrap();
    let bg = k.bind(&[o.binding()]).unwrap();
    let mut rec = gpu().recorder();
    rec.dispatch_1d(&k, &[&bg], n as u64).unwrap();
    assert!(
        rec.dispatch(&k, &[&bg], [max as u32 + 1, 1, 1]).is_err(),
        "raw dispatches past the limit are refused"
    );
    rec.run().unwrap();
    let v = o.read_blocking().unwrap();
    assert!(v.iter().enumerate().all(|(i, &x)| x == i as u32 + 1));
}

#[test]
fn timing_scopes_are_present_and_ordered() {
    let k = gpu().kernel(&KernelSpec::new("inc", INC, "inc")).unwrap();
    let c = Buffer::<u32>::zeroed(gpu(), 1 << 16).unwrap();
    let bg = k.bind(&[c.binding()]).unwrap();
    for wall in [false, true] {
        let mut rec = gpu().recorder();
        if wall {
            rec = rec.with_wall_time();
        }
        for name in ["first", "second", "third"] {
            rec.scope(name, |r| {
                for _ in 0..20 {
                    r.dispatch_1d(&k, &[&bg], 1 << 16)?;
                }
                Ok(())
            })
            .unwrap();
        }
        let t = rec.run().unwrap();
        let expect = if wall || !gpu().info().has_timestamps() {
            TimingSource::Wall
        } else {
            TimingSource::GpuTimestamps
        };
        assert_eq!(t.source, expect);
        let names: Vec<_> = t.scopes.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["first", "second", "third"]);
        for w in t.scopes.windows(2) {
            assert!(
                w[0].start + w[0].duration <= w[1].start,
                "{:?} overlaps {:?}",
                w[0],
                w[1]
            );
        }
        assert!(t.scopes.iter().all(|s| s.duration.as_nanos() > 0), "{t:?}");
        assert!(t.get("second").is_some() && t.get("fourth").is_none());
    }
    let mut rec = gpu().recorder();
    rec.begin_scope("outer").unwrap();
    assert!(rec.begin_scope("inner").is_err(), "scopes do not nest");
    rec.end_scope().unwrap();
    assert!(rec.end_scope().is_err());
    let mut rec = gpu().recorder();
    rec.begin_scope("open").unwrap();
    assert!(rec.submit().is_err(), "an unclosed scope is an error");
    c.read_blocking().unwrap();
}

#[test]
fn copies_inside_a_scope_are_timed() {
    // A scope's begin stamp used to wait for the next compute pass, after the copies, so a
    // scope of copies alone timed nothing.
    let median = |n: usize| {
        let src = Buffer::from_slice(gpu(), &vec![7u32; n]).unwrap();
        let dst = Buffer::<u32>::zeroed(gpu(), n).unwrap();
        let mut rec = gpu().recorder();
        for i in 0..5 {
            rec.scope(&format!("rep{i}"), |r| r.copy(&src, &dst))
                .unwrap();
        }
        let mut d: Vec<_> = rec
            .run()
            .unwrap()
            .scopes
            .iter()
            .map(|s| s.duration)
            .collect();
        assert_eq!(d.len(), 5);
        assert_eq!(dst.read_blocking().unwrap(), vec![7u32; n]);
        d.sort();
        d[2]
    };
    let (small, big) = (median(1024), median(1 << 22));
    assert!(!small.is_zero(), "a scope of one copy timed nothing");
    assert!(big > small * 4, "{big:?} vs {small:?}");
}

#[test]
fn textures_store_sample_and_round_trip() {
    // A kernel writes a 2D storage texture; a second samples a 3D R8 texture with trilinear filtering.
    let store = "@group(0) @binding(0) var t: texture_storage_2d<r32float, write>;\n@compute @workgroup_size(8, 8) fn main(@builtin(global_invocation_id) g: vec3<u32>) { if g.x < 13u && g.y < 7u { textureStore(t, g.xy, vec4<f32>(f32(g.x) + 100.0 * f32(g.y), 0.0, 0.0, 1.0)); } }\n";
    let t = Texture::new_2d(gpu(), 13, 7, TexFormat::R32Float).unwrap();
    assert!(t.is_storage());
    let k = gpu()
        .kernel(&KernelSpec::new("store", store, "main"))
        .unwrap();
    let bg = k.bind(&[t.binding()]).unwrap();
    let mut rec = gpu().recorder();
    rec.dispatch_grid(&k, &[&bg], [13, 7, 1]).unwrap();
    rec.run().unwrap();
    let v: Vec<f32> = t.download().unwrap();
    assert!((0..7).all(|y| (0..13).all(|x| v[y * 13 + x] == x as f32 + 100.0 * y as f32)));

    let vol = Texture::new_3d(gpu(), 4, 3, 2, TexFormat::R8Unorm).unwrap();
    let texels: Vec<u8> = (0..24).map(|i| (i * 10) as u8).collect();
    vol.upload(&texels).unwrap();
    assert_eq!(vol.download::<u8>().unwrap(), texels);
    let sample = "@group(0) @binding(0) var v: texture_3d<f32>;\n@group(0) @binding(1) var s: sampler;\n@group(0) @binding(2) var<storage, read_write> o: array<f32>;\n@compute @workgroup_size(1) fn main() {\n  o[0] = textureSampleLevel(v, s, vec3<f32>(0.625, 0.5, 0.25), 0.0).r;\n  o[1] = textureSampleLevel(v, s, vec3<f32>(0.75, 0.5, 0.5), 0.0).r;\n}\n";
    let k = gpu()
        .kernel(&KernelSpec::new("sample", sample, "main"))
        .unwrap();
    let sampler = gpu().sampler(SamplerDesc {
        linear: true,
        repeat: false,
    });
    let o = Buffer::<f32>::zeroed(gpu(), 2).unwrap();
    let bg = k
        .bind(&[
            vol.binding(),
            gpgpu::core::Binding::Sampler(&sampler),
            o.binding(),
        ])
        .unwrap();
    let mut rec = gpu().recorder();
    rec.dispatch(&k, &[&bg], [1, 1, 1]).unwrap();
    rec.run().unwrap();
    let got = o.read_blocking().unwrap();
    // (0.625, 0.5, 0.25) is the centre of texel (2, 1, 0): value 60. (0.75, 0.5, 0.5) is halfway
    // between texels (2|3, 1, 0|1): mean of 60, 70, 180, 190.
    let texel = |x: usize, y: usize, z: usize| (z * 12 + y * 4 + x) as f32 * 10.0 / 255.0;
    assert!((got[0] - texel(2, 1, 0)).abs() < 2e-3, "{got:?}");
    let mid = (texel(2, 1, 0) + texel(3, 1, 0) + texel(2, 1, 1) + texel(3, 1, 1)) / 4.0;
    assert!((got[1] - mid).abs() < 4e-3, "{got:?} vs {mid}");
    assert!(vol.upload(&texels[..10]).is_err());
    if !gpu()
        .device()
        .features()
        .contains(gpgpu::core::wgpu::Features::TEXTURE_FORMAT_16BIT_NORM)
    {
        skip("R16Unorm textures");
    }
}

//! Every binding mistake a user can make is an error at kernel creation or bind time (never at
//! `run()`), that names the kernel, the WGSL variable and its type in words; the device works
//! afterwards. Also: named bindings, scalar arguments, checked ping-pong and elementwise kernels.

use gpgpu_core::{
    Binding, BindingSpec, Buffer, Elementwise, ElementwiseArgs, GpuType, KernelSpec, PingPong,
    SamplerDesc, Value,
};

use gpgpu_core::testing::gpu;

const HIST: &str = r#"
struct Params { n: u32, shift: u32 }
@group(0) @binding(0) var<storage, read> values: array<u32>;
@group(0) @binding(1) var<storage, read_write> bins: array<atomic<u32>, 256>;
@group(0) @binding(2) var<uniform> params: Params;
var<workgroup> local: array<atomic<u32>, 256>;
@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    if id.x < params.n { atomicAdd(&local[(values[id.x] >> params.shift) & 255u], 1u); }
    workgroupBarrier();
    atomicAdd(&bins[li], atomicLoad(&local[li]));
}
"#;

gpgpu_core::host_struct! {
    struct Params { n: u32, shift: u32 }
}
gpgpu_core::host_struct! {
    struct Three { n: u32, shift: u32, extra: u32 }
}

const SPEC: KernelSpec = KernelSpec::new("histogram.wgsl", HIST, "main").bindings(&[
    BindingSpec::read::<u32>("values"),
    BindingSpec::read_write::<u32>("bins"),
    BindingSpec::uniform::<Params>("params"),
]);

/// The device still computes a right histogram.
fn device_works() {
    let g = gpu();
    let k = g.kernel(&SPEC).unwrap();
    let vals: Vec<u32> = (0..1000).map(|i| i * 7 % 256).collect();
    let v = Buffer::from_slice(g, &vals).unwrap();
    let bins = Buffer::<u32>::zeroed(g, 256).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1000, shift: 0 }]).unwrap();
    let bg = k
        .bind_named(&[
            ("values", v.binding()),
            ("bins", bins.binding()),
            ("params", p.binding()),
        ])
        .unwrap();
    let mut rec = g.recorder();
    rec.dispatch_1d(&k, &[&bg], 1000).unwrap();
    rec.run().unwrap();
    let mut want = vec![0u32; 256];
    for x in &vals {
        want[*x as usize] += 1;
    }
    assert_eq!(bins.read_blocking().unwrap(), want);
}

fn bind_err(bindings: &[Binding<'_>]) -> String {
    let k = gpu()
        .kernel(&KernelSpec::new("histogram.wgsl", HIST, "main"))
        .unwrap();
    let e = k.bind(bindings).unwrap_err().to_string();
    device_works();
    e
}

#[test]
fn an_f32_buffer_for_a_u32_array_is_refused_naming_the_variable() {
    let g = gpu();
    let f = Buffer::<f32>::zeroed(g, 1000).unwrap();
    let bins = Buffer::<u32>::zeroed(g, 256).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1, shift: 0 }]).unwrap();
    let e = bind_err(&[f.binding(), bins.binding(), p.binding()]);
    assert!(
        e.contains("histogram.wgsl") && e.contains("`values`") && e.contains("array<u32>"),
        "{e}"
    );
    assert!(e.contains("f32"), "{e}");
    // The bits of an f32 buffer, asked for on purpose, are bound.
    let k = g.kernel(&SPEC).unwrap();
    k.bind(&[f.bytes_binding(), bins.binding(), p.binding()])
        .unwrap();
}

#[test]
fn a_uniform_and_a_storage_buffer_swapped_are_refused() {
    let g = gpu();
    let v = Buffer::<u32>::zeroed(g, 1000).unwrap();
    let bins = Buffer::<u32>::zeroed(g, 256).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1, shift: 0 }]).unwrap();
    // A Params buffer where the u32 values go, and a u32 buffer where Params goes.
    let e = bind_err(&[p.binding(), bins.binding(), v.binding()]);
    assert!(e.contains("`values`") && e.contains("Params"), "{e}");
    // The bins bound where the parameters go read-only, beside themselves read-write.
    let e = bind_err(&[
        v.binding(),
        bins.binding(),
        bins.binding_range(0, 2).unwrap(),
    ]);
    assert!(e.contains("`params`") || e.contains("overlapping"), "{e}");
}

#[test]
fn a_buffer_smaller_than_the_shader_needs_is_refused_at_bind() {
    let g = gpu();
    let v = Buffer::<u32>::zeroed(g, 1000).unwrap();
    let small = Buffer::<u32>::zeroed(g, 16).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1, shift: 0 }]).unwrap();
    let e = bind_err(&[v.binding(), small.binding(), p.binding()]);
    assert!(
        e.contains("`bins`")
            && e.contains("1024")
            && e.contains("64")
            && e.contains("atomic<u32>, 256"),
        "{e}"
    );
}

#[test]
fn a_rust_struct_of_another_layout_is_refused_at_creation_and_at_bind() {
    let g = gpu();
    let e = g
        .kernel(&KernelSpec::new("histogram.wgsl", HIST, "main").bindings(&[
            BindingSpec::read::<u32>("values"),
            BindingSpec::read_write::<u32>("bins"),
            BindingSpec::uniform::<Three>("params"),
        ]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`params`") && e.contains("12") && e.contains("8"),
        "{e}"
    );
    let v = Buffer::<u32>::zeroed(g, 1000).unwrap();
    let bins = Buffer::<u32>::zeroed(g, 256).unwrap();
    let three = Buffer::from_slice(
        g,
        &[Three {
            n: 1,
            shift: 0,
            extra: 0,
        }],
    )
    .unwrap();
    let e = bind_err(&[v.binding(), bins.binding(), three.binding()]);
    assert!(e.contains("`params`") && e.contains("Three"), "{e}");
    device_works();
}

#[test]
fn a_spec_that_disagrees_with_the_shader_is_refused() {
    let g = gpu();
    let cases: [(&[BindingSpec], &str); 4] = [
        (
            &[
                BindingSpec::read_write::<u32>("values"),
                BindingSpec::read_write::<u32>("bins"),
                BindingSpec::uniform::<Params>("params"),
            ],
            "read-write",
        ),
        (
            &[
                BindingSpec::read::<u32>("values"),
                BindingSpec::read_write::<u32>("bins"),
            ],
            "`params`",
        ),
        (
            &[
                BindingSpec::read::<u32>("values"),
                BindingSpec::read_write::<u32>("bins"),
                BindingSpec::uniform::<Params>("params"),
                BindingSpec::sampler("nothing"),
            ],
            "`nothing`",
        ),
        (
            &[
                BindingSpec::read::<f32>("values"),
                BindingSpec::read_write::<u32>("bins"),
                BindingSpec::uniform::<Params>("params"),
            ],
            "f32",
        ),
    ];
    for (bindings, needle) in cases {
        let e = g
            .kernel(&KernelSpec::new("histogram.wgsl", HIST, "main").bindings(bindings))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(needle) && e.contains("histogram.wgsl"),
            "{needle}: {e}"
        );
    }
    device_works();
}

#[test]
fn a_sampler_in_a_buffer_slot_is_named_in_words() {
    let g = gpu();
    let s = g.sampler(SamplerDesc::default());
    let bins = Buffer::<u32>::zeroed(g, 256).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1, shift: 0 }]).unwrap();
    let e = bind_err(&[Binding::Sampler(&s), bins.binding(), p.binding()]);
    assert!(
        e.contains("`values`") && e.contains("read-only storage buffer") && e.contains("a sampler"),
        "{e}"
    );
    assert!(!e.contains("BindingType"), "a Debug dump: {e}");
}

#[test]
fn named_bindings_catch_missing_unknown_and_repeated_names() {
    let g = gpu();
    let k = g.kernel(&SPEC).unwrap();
    let v = Buffer::<u32>::zeroed(g, 10).unwrap();
    let bins = Buffer::<u32>::zeroed(g, 256).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1, shift: 0 }]).unwrap();
    let e = k
        .bind_named(&[("values", v.binding()), ("bins", bins.binding())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`params`"), "{e}");
    let e = k
        .bind_named(&[
            ("values", v.binding()),
            ("bins", bins.binding()),
            ("params", p.binding()),
            ("bogus", p.binding()),
        ])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`bogus`"), "{e}");
    let e = k
        .bind_named(&[
            ("values", v.binding()),
            ("values", v.binding()),
            ("bins", bins.binding()),
            ("params", p.binding()),
        ])
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than once"), "{e}");
    // Any order is the same binding.
    k.bind_named(&[
        ("params", p.binding()),
        ("bins", bins.binding()),
        ("values", v.binding()),
    ])
    .unwrap();
    device_works();
}

#[test]
fn labelled_buffers_are_named_in_errors() {
    let g = gpu();
    let k = g.kernel(&SPEC).unwrap();
    let v = Buffer::<u32>::zeroed(g, 10).unwrap();
    let hist = Buffer::<u32>::zeroed_labelled(g, "hist", 16).unwrap();
    let p = Buffer::from_slice(g, &[Params { n: 1, shift: 0 }]).unwrap();
    let e = k
        .bind(&[v.binding(), hist.binding(), p.binding()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("`hist`") && e.contains("16 x u32"), "{e}");
}

const SCALE: &str = r#"
struct Args { n: u32, alpha: f32, offset: i32 }
@group(0) @binding(0) var<storage, read_write> x: array<f32>;
@group(0) @binding(1) var<uniform> args: Args;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < args.n { x[id.x] = x[id.x] * args.alpha + f32(args.offset); }
}
"#;

#[test]
fn scalar_arguments_are_packed_by_name_and_checked() {
    let g = gpu();
    let k = g
        .kernel(&KernelSpec::new("scale.wgsl", SCALE, "main"))
        .unwrap();
    let x = Buffer::from_slice(g, &[1.0f32, 2.0, 3.0, 4.0, 5.0]).unwrap();
    let args = [
        ("n", Value::U32(4)),
        ("alpha", Value::F32(0.5)),
        ("offset", Value::I32(-1)),
    ];
    let bg = k
        .bind_named(&[("x", x.binding()), ("args", Binding::Args(&args))])
        .unwrap();
    let mut rec = g.recorder();
    rec.dispatch_1d(&k, &[&bg], 5).unwrap();
    rec.run().unwrap();
    assert_eq!(x.read_blocking().unwrap(), [-0.5, 0.0, 0.5, 1.0, 5.0]);

    for (bad, needle) in [
        (
            &[("n", Value::U32(4)), ("alpha", Value::F32(0.5))][..],
            "`offset",
        ),
        (
            &[
                ("n", Value::F32(4.0)),
                ("alpha", Value::F32(0.5)),
                ("offset", Value::I32(0)),
            ][..],
            "`n` of struct `Args` is `u32`",
        ),
        (
            &[
                ("n", Value::U32(4)),
                ("alpha", Value::F32(0.5)),
                ("offset", Value::I32(0)),
                ("beta", Value::F32(1.0)),
            ][..],
            "no member `beta`",
        ),
    ] {
        let e = k
            .bind_named(&[("x", x.binding()), ("args", Binding::Args(bad))])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(needle) && e.contains("scale.wgsl"),
            "{needle}: {e}"
        );
    }
}

#[test]
fn overrides_are_typed() {
    let g = gpu();
    let src = "override WG: u32 = 64u; override GAIN: f32 = 1.0;
        @group(0) @binding(0) var<storage, read_write> x: array<f32>;
        @compute @workgroup_size(WG) fn main(@builtin(global_invocation_id) id: vec3<u32>) {
            if id.x < arrayLength(&x) { x[id.x] *= GAIN; } }";
    let spec = KernelSpec::new("typed.wgsl", src, "main");
    let k = g
        .kernel(&spec.constants(&[("WG", Value::U32(32)), ("GAIN", Value::F32(2.0))]))
        .unwrap();
    assert_eq!(k.workgroup_size(), [32, 1, 1]);
    let e = g
        .kernel(&spec.constants(&[("WG", Value::F32(32.0))]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("override WG") && e.contains("u32") && e.contains("f32"),
        "{e}"
    );
    let e = g
        .kernel(&spec.constants(&[("NOPE", Value::U32(1))]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("NOPE") && e.contains("WG, GAIN"), "{e}");
}

const BLUR: &str = r#"
@group(0) @binding(0) var<storage, read> src: array<f32>;
@group(0) @binding(1) var<storage, read_write> dst: array<f32>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = arrayLength(&src);
    if id.x >= n { return; }
    let l = src[max(id.x, 1u) - 1u];
    let r = src[min(id.x + 1u, n - 1u)];
    dst[id.x] = (l + src[id.x] + r) / 3.0;
}
"#;

#[test]
fn ping_pong_steps_swap_and_refuse_another_pair() {
    let g = gpu();
    let k = g
        .kernel(&KernelSpec::new("blur.wgsl", BLUR, "main"))
        .unwrap();
    let n = 100;
    let init: Vec<f32> = (0..n).map(|i| if i == 50 { 9.0 } else { 0.0 }).collect();
    let mut pp = PingPong::new(
        Buffer::from_slice(g, &init).unwrap(),
        Buffer::<f32>::zeroed(g, n).unwrap(),
    )
    .unwrap();
    let b = pp
        .bind(&k, |r, w| vec![("src", r.binding()), ("dst", w.binding())])
        .unwrap();
    let mut rec = g.recorder();
    for _ in 0..3 {
        pp.step_grid(&mut rec, &b, &[], [n as u32, 1, 1]).unwrap();
    }
    rec.run().unwrap();
    assert_eq!(pp.parity(), 1);
    let mut want = init.clone();
    for _ in 0..3 {
        want = (0..n)
            .map(|i| (want[i.max(1) - 1] + want[i] + want[(i + 1).min(n - 1)]) / 3.0)
            .collect();
    }
    let got = pp.front().read_blocking().unwrap();
    for (a, w) in got.iter().zip(&want) {
        assert!((a - w).abs() < 1e-6, "{a} {w}");
    }
    let mut other = PingPong::new(
        Buffer::<f32>::zeroed(g, n).unwrap(),
        Buffer::<f32>::zeroed(g, n).unwrap(),
    )
    .unwrap();
    let mut rec = g.recorder();
    let e = other
        .step_grid(&mut rec, &b, &[], [n as u32, 1, 1])
        .unwrap_err()
        .to_string();
    assert!(e.contains("another pair"), "{e}");
    assert_eq!(other.parity(), 0, "a refused step does not swap");
}

#[test]
fn elementwise_kernels_run_their_expression_at_every_length() {
    let g = gpu();
    let saxpy = Elementwise::new(
        g,
        "saxpy",
        "x: array<f32>, a: f32",
        "y: array<f32>",
        "y = a * x + y;",
    )
    .unwrap();
    for n in [0usize, 1, 255, 256, 257, 1000] {
        let x: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let y0: Vec<f32> = (0..n).map(|i| 1.0 - i as f32 * 0.5).collect();
        let xb = Buffer::from_slice(g, &x).unwrap();
        let yb = Buffer::from_slice(g, &y0).unwrap();
        saxpy
            .run(
                &ElementwiseArgs::new()
                    .array("x", &xb)
                    .scalar("a", 2.0f32)
                    .array("y", &yb),
            )
            .unwrap();
        let want: Vec<f32> = x.iter().zip(&y0).map(|(x, y)| 2.0 * x + y).collect();
        assert_eq!(yb.read_blocking().unwrap(), want, "n = {n}");
    }
    // Vector elements, two outputs, the index.
    let split = Elementwise::new(
        g,
        "split",
        "v: array<vec4<f32>>",
        "s: array<f32>, idx: array<u32>",
        "s = v.x + v.y + v.z + v.w;\nidx = i;",
    )
    .unwrap();
    let v = Buffer::from_slice(g, &[[1.0f32, 2.0, 3.0, 4.0], [0.5, 0.5, 0.5, 0.5]]).unwrap();
    let s = Buffer::<f32>::zeroed(g, 2).unwrap();
    let idx = Buffer::<u32>::zeroed(g, 2).unwrap();
    split
        .run(
            &ElementwiseArgs::new()
                .array("v", &v)
                .array("s", &s)
                .array("idx", &idx),
        )
        .unwrap();
    assert_eq!(s.read_blocking().unwrap(), [10.0, 2.0]);
    assert_eq!(idx.read_blocking().unwrap(), [0, 1]);

    let xb = Buffer::<f32>::zeroed(g, 3).unwrap();
    let yb = Buffer::<f32>::zeroed(g, 4).unwrap();
    let e = saxpy
        .run(
            &ElementwiseArgs::new()
                .array("x", &xb)
                .scalar("a", 1.0f32)
                .array("y", &yb),
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("same length"), "{e}");
    let e = saxpy
        .run(&ElementwiseArgs::new().array("x", &xb).array("y", &xb))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`a: f32`"), "{e}");
    let ub = Buffer::<u32>::zeroed(g, 3).unwrap();
    let e = saxpy
        .run(
            &ElementwiseArgs::new()
                .array("x", &ub)
                .scalar("a", 1.0f32)
                .array("y", &xb),
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`x`") && e.contains("u32") && !e.contains("gpgpu_"),
        "{e}"
    );
    let e = Elementwise::new(g, "bad", "x: array<f32>", "y: array<f32>", "y = x +;")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad"), "{e}");
}

#[test]
fn host_structs_carry_their_layout() {
    let gpgpu_core::HostType::Struct { size, fields, .. } = Params::TYPE else {
        panic!()
    };
    assert_eq!((*size, fields.len()), (8, 2));
}

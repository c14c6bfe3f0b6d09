//! `KernelOptions`: wgpu's runtime checks stay in by default and clamp a stray index, and a kernel
//! compiled without them (or without zeroed workgroup memory) computes what the checked one does
//! on indices in bounds.

use gpgpu_core::{Buffer, KernelOptions, KernelSpec};

use gpgpu_core::testing::gpu;

// Each element i becomes TABLE[x[i]] plus the sum 0 + 1 + ... + x[i] from a loop, and a
// workgroup array carries the values between invocations (each reads its neighbour's slot).
const SRC: &str = r#"
@group(0) @binding(0) var<storage, read_write> x: array<u32>;
var<workgroup> slots: array<u32, 64>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    var table = array<u32, 4>(10u, 20u, 30u, 40u);
    let n = arrayLength(&x);
    var v = 0u;
    if id.x < n { v = x[id.x]; }
    var sum = 0u;
    for (var k = 0u; k <= v; k++) { sum += k; }
    slots[li] = table[v] + sum;
    workgroupBarrier();
    if id.x < n { x[id.x] = slots[li ^ 1u]; }
}
"#;

fn expected(input: &[u32]) -> Vec<u32> {
    let table = [10u32, 20, 30, 40];
    let value = |v: u32| table[v.min(3) as usize] + v * (v + 1) / 2;
    (0..input.len())
        .map(|i| {
            let j = i ^ 1;
            // The partner of the last element of an odd length is padding: v = 0.
            value(input.get(j).copied().unwrap_or(0))
        })
        .collect()
}

fn run(opts: &KernelOptions<'_>, input: &[u32]) -> Vec<u32> {
    let g = gpu();
    let k = g
        .kernel(&KernelSpec::new("options.wgsl", SRC, "main").options(*opts))
        .unwrap();
    let buf = Buffer::from_slice(g, input).unwrap();
    let bind = k.bind(&[buf.binding()]).unwrap();
    let mut rec = g.recorder();
    rec.dispatch(&k, &[&bind], [input.len().div_ceil(64) as u32, 1, 1])
        .unwrap();
    rec.run().unwrap();
    buf.read_blocking().unwrap()
}

#[test]
fn checked_kernels_clamp_a_stray_index_into_a_fixed_size_array() {
    // Index 7 into a 4-element array: wgpu's checks clamp it to the last element.
    let input = [0u32, 7, 2, 3];
    let out = run(&KernelOptions::default(), &input);
    assert_eq!(out, expected(&input));
    assert_eq!(out[0], 40 + 28);
    assert!(KernelOptions::default().runtime_checks());
}

#[test]
fn unchecked_and_uninitialised_kernels_compute_what_checked_ones_do() {
    // Indices in bounds, lengths on and off the workgroup size.
    for len in [1usize, 63, 64, 65, 200] {
        let input: Vec<u32> = (0..len as u32).map(|i| (i * 7 + 3) % 4).collect();
        let checked = run(&KernelOptions::default(), &input);
        // SAFETY: every index SRC computes is in bounds for inputs below 4, and its loop ends.
        let unchecked = unsafe { KernelOptions::default().unchecked() };
        assert!(!unchecked.runtime_checks());
        let bare = unchecked.uninit_workgroup_memory();
        assert_eq!(checked, expected(&input), "len {len}");
        assert_eq!(run(&unchecked, &input), checked, "len {len}, unchecked");
        assert_eq!(
            run(&bare, &input),
            checked,
            "len {len}, unchecked, uninitialised"
        );
    }
}

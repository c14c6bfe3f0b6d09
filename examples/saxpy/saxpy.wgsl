// y = a * x + y over n elements.
struct Args { a: f32, n: u32 }
@group(0) @binding(0) var<storage, read> x: array<f32>;
@group(0) @binding(1) var<storage, read_write> y: array<f32>;
@group(0) @binding(2) var<uniform> args: Args;
override WG: u32 = 256;

@compute @workgroup_size(WG)
fn saxpy(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
         @builtin(local_invocation_index) li: u32) {
    let i = gpgpu_linear_index(wid, nwg, li, WG);
    if i < args.n { y[i] = args.a * x[i] + y[i]; }
}

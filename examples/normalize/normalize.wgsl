// y = x / |x|, with |x|^2 read from the reduction's record on the GPU (no readback between).
@group(0) @binding(0) var<storage, read> x: array<f32>;
@group(0) @binding(1) var<storage, read> sumsq: ReduceRecord;
@group(0) @binding(2) var<storage, read_write> y: array<f32>;

@compute @workgroup_size(256)
fn normalize(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = gpgpu_linear_index(wid, nwg, li, 256u);
    if i < arrayLength(&x) { y[i] = x[i] * inverseSqrt(reduce_value_f32(sumsq)); }
}

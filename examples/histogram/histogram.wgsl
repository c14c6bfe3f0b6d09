// A 256-bin histogram of (value >> shift) & 255: each workgroup counts into its own bins in
// workgroup memory (atomics there are cheap), then adds them to the global bins once.
struct Params { n: u32, shift: u32 }
@group(0) @binding(0) var<storage, read> values: array<u32>;
@group(0) @binding(1) var<storage, read_write> bins: array<atomic<u32>, 256>;
@group(0) @binding(2) var<uniform> params: Params;
var<workgroup> local: array<atomic<u32>, 256>;

@compute @workgroup_size(256)
fn histogram(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
             @builtin(local_invocation_index) li: u32) {
    let i = gpgpu_linear_index(wid, nwg, li, 256u);
    if i < params.n { atomicAdd(&local[(values[i] >> params.shift) & 255u], 1u); }
    workgroupBarrier();
    let c = atomicLoad(&local[li]);
    if c != 0u { atomicAdd(&bins[li], c); }
}

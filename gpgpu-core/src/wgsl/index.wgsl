// Linear invocation index for 1D dispatches that the layer may fold into a 2D grid
// (when the group count passes max_compute_workgroups_per_dimension).
// Use with @builtin(workgroup_id), @builtin(num_workgroups) and @builtin(local_invocation_index).
fn gpgpu_linear_index(wid: vec3<u32>, nwg: vec3<u32>, lindex: u32, wg_size: u32) -> u32 {
    let group = wid.x + nwg.x * (wid.y + nwg.y * wid.z);
    return group * wg_size + lindex;
}

// Linear workgroup index under the same folding.
fn gpgpu_group_index(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + nwg.x * (wid.y + nwg.y * wid.z);
}

// Start of a frame, one invocation: decide on the GPU whether the frame runs (not sleeping, or
// woken; no earlier frame went non-finite) and write the indirect dispatch arguments of every
// pass of the frame accordingly. A sleeping cloth then costs a handful of empty dispatches and
// no readback.
#include "cloth/control.wgsl"

@group(0) @binding(0) var<storage, read_write> state: array<u32>;
@group(0) @binding(1) var<storage, read_write> args: array<u32>;
@group(0) @binding(2) var<storage, read> args_real: array<u32>;
@group(0) @binding(3) var<storage, read> frame_flags: array<u32>;
@group(0) @binding(4) var<storage, read_write> ring: array<f32>;
@group(0) @binding(5) var<uniform> ctl: Control;

@compute @workgroup_size(1)
fn gate() {
    let s = state[ST_SLOT];
    state[ST_SLOT] = s + 1u;
    var run = true;
    if state[ST_FAILED] != 0u {
        run = false;
        for (var c = 0u; c < 16u; c++) { ring[s * 16u + c] = 0.0; }
    } else if state[ST_SLEEPING] != 0u {
        if (frame_flags[s] & FLAG_AWAKE) != 0u {
            state[ST_SLEEPING] = 0u;
            state[ST_CALM] = 0u;
        } else {
            run = false;
            state[ST_SKIPPED] = state[ST_SKIPPED] + 1u;
            for (var c = 0u; c < 16u; c++) { ring[s * 16u + c] = ring[ctl.last_slot * 16u + c]; }
            ring[s * 16u + 13u] = 1.0;
            ring[s * 16u + 14u] = 0.0;
        }
    }
    let n = arrayLength(&args_real);
    for (var k = 0u; k < n; k++) {
        args[k] = select(0u, args_real[k], run);
    }
}

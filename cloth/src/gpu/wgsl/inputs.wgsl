// Per-substep inputs, one slot per substep, chosen by dynamic offsets at each dispatch.
#include "cloth/types.wgsl"

@group(1) @binding(0) var<uniform> p: SimParams;
@group(1) @binding(1) var<storage, read> colliders: array<Collider>;
@group(1) @binding(2) var<storage, read> pins: array<vec4<f32>>;
// The mesh colliders' fields, one after another (cloth::volume); not per substep.
@group(1) @binding(3) var<storage, read> volume_data: array<f32>;

#include "cloth/collide.wgsl"

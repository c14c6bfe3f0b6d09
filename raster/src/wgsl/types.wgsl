// The frame's uniform, shared by every pass: the camera, the light and the shadow options.
// Matrices are four columns each (`*0` to `*3`).
struct Frame {
    cam0: vec4<f32>,
    cam1: vec4<f32>,
    cam2: vec4<f32>,
    cam3: vec4<f32>,
    // xyz: the camera's position; w: ambient light share.
    eye: vec4<f32>,
    // World to the light's view (the light's centre, looking down -z).
    lv0: vec4<f32>,
    lv1: vec4<f32>,
    lv2: vec4<f32>,
    lv3: vec4<f32>,
    // x: tan of the map's half angle, y: near, z: far, w: map side in texels.
    lmap: vec4<f32>,
    // x: light size (world: a square's side or a disc's diameter), y: shape (0 square, 1 disc),
    // z: relative depth bias, w: the pcf kernel's radius in texels.
    lopt: vec4<f32>,
    // xyz: unit direction towards the light's centre from the scene's centre; w: specular share.
    ldir: vec4<f32>,
    // x: technique (0 none, 1 hard, 2 pcf, 3 pcss, 4 reference), y: blocker samples,
    // z: filter samples, w: image width in pixels.
    counts: vec4<u32>,
    // The sky (background) colour, linear.
    sky: vec4<f32>,
}

// One shadow map's eye offset from the light's centre, in the light's view (reference maps).
struct MapOffset {
    off: vec4<f32>,
}

fn camera_matrix(f: Frame) -> mat4x4<f32> {
    return mat4x4<f32>(f.cam0, f.cam1, f.cam2, f.cam3);
}

fn light_matrix(f: Frame) -> mat4x4<f32> {
    return mat4x4<f32>(f.lv0, f.lv1, f.lv2, f.lv3);
}

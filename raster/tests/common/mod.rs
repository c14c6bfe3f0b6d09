//! Scenes the renderer's tests share: a square occluder over a floor under a square light.

use glam::Vec3;
use gpgpu_core::Gpu;
use raster::{
    Camera, Drawable, Light, LightShape, Material, Scene, ShadowOptions, Technique, View,
};

/// The light's height above the floor.
pub const LIGHT_HEIGHT: f32 = 4.0;

/// A horizontal square of side `side` centred on `center`, facing up.
pub fn square(gpu: &Gpu, center: Vec3, side: f32) -> Drawable {
    let h = side * 0.5;
    let p = [
        [center.x - h, center.y, center.z - h],
        [center.x + h, center.y, center.z - h],
        [center.x + h, center.y, center.z + h],
        [center.x - h, center.y, center.z + h],
    ];
    Drawable::from_cpu(
        gpu,
        &p,
        &[[0, 2, 1], [0, 3, 2]],
        Material::plain([0.8, 0.3, 0.2]),
    )
    .unwrap()
}

/// A square occluder of side 1 at `height` over a floor at y = 0, plus what `extra` adds.
pub fn occluder_scene(gpu: &Gpu, height: f32, extra: Vec<Drawable>) -> Scene {
    let mut draws = vec![
        Drawable::ground(gpu, 0.0, [0.0, 0.0], 4.0, 0.0, [0.8, 0.8, 0.8]).unwrap(),
        square(gpu, Vec3::new(0.0, height, 0.0), 1.0),
    ];
    draws.extend(extra);
    Scene {
        draws,
        receiver_plane: Some((Vec3::ZERO, Vec3::Y)),
    }
}

/// A square light of side `size` straight above the origin, facing down.
pub fn light_above(size: f32) -> Light {
    Light {
        position: Vec3::new(0.0, LIGHT_HEIGHT, 0.0),
        target: Vec3::ZERO,
        size,
        shape: LightShape::Square,
    }
}

/// `technique` with a `map`-texel shadow map and the given samples.
pub fn options(
    technique: Technique,
    map: u32,
    blockers: u32,
    filter: u32,
    grid: u32,
) -> ShadowOptions {
    ShadowOptions {
        technique,
        blocker_samples: blockers,
        filter_samples: filter,
        map_size: map,
        reference_grid: grid,
        ..ShadowOptions::default()
    }
}

/// A view from `eye` looking at `target`.
pub fn view(
    eye: Vec3,
    target: Vec3,
    fov: f32,
    light: Light,
    shadows: ShadowOptions,
    w: u32,
    h: u32,
) -> View {
    View {
        camera: Camera::look_at(eye, target, fov),
        light,
        shadows,
        width: w,
        height: h,
    }
}

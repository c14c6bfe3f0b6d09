//! The CPU rasteriser of cloth frames: small and deterministic, it draws `gpgpu cloth`'s
//! `last.png` and contact sheet with no GPU and no window.
//!
//! Colliders (planes, spheres, capsules, boxes) are ray cast per pixel; the cloth's triangles
//! are then rasterized over them with a z-buffer (perspective-correct depth and normals). Shading
//! is Lambert plus ambient from one fixed light, two-sided: the cloth's two faces get different
//! colours. Everything is supersampled and box-filtered, in f64 on one thread, so the same input
//! gives the same bytes on every machine.
//!
//! All positions are in the cloth's *local* frame (world minus `Cloth::origin`), as the colliders
//! from [`Cloth::colliders_at`] are, so a cloth far from the world origin renders as well as one
//! near it.

use std::io;
use std::path::Path;

use cloth::model::{GpuCollider, collider_kind};
use cloth::{Cloth, Mesh};
use glam::{DVec3, Vec3};
use gpgpu_core::fsutil::Overwrite;
use image::{ImageEncoder, Rgb, RgbImage};

type Color = [f64; 3];

const SKY_TOP: Color = [0.62, 0.72, 0.86];
const SKY_HORIZON: Color = [0.93, 0.94, 0.96];
const CLOTH_FRONT: Color = [0.86, 0.34, 0.24];
const CLOTH_BACK: Color = [0.96, 0.76, 0.36];
const COLLIDER: Color = [0.56, 0.63, 0.76];
const FLOOR: [Color; 2] = [[0.80, 0.80, 0.78], [0.64, 0.64, 0.62]];
const AMBIENT: f64 = 0.3;

/// A pinhole camera; world `+y` is up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    /// Vertical field of view, radians.
    pub fov_y: f64,
}

impl Camera {
    /// Frames the box `[min, max]` from a 3/4 view (in front, to the right and above), as close
    /// as keeps all eight corners inside an image of width / height `aspect`, with a margin.
    pub fn framing(min: DVec3, max: DVec3, aspect: f64) -> Camera {
        let fov_y = 40f64.to_radians();
        let center = (min + max) * 0.5;
        let (az, el) = (35f64.to_radians(), 25f64.to_radians());
        let back = DVec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        let (fwd, right) = (-back, DVec3::new(az.cos(), 0.0, -az.sin()));
        let up = right.cross(fwd);
        let tan_y = (fov_y * 0.5).tan() * 0.92;
        let tan_x = tan_y * aspect.max(1e-3);
        // A corner at (x, y, z) in the camera's axes is inside the frustum from distance d when
        // |x| <= (d + z) tan_x and |y| <= (d + z) tan_y.
        let mut dist = 1e-3f64.max((max - min).length() * 0.05);
        for k in 0..8 {
            let p = DVec3::new(
                if k & 1 == 0 { min.x } else { max.x },
                if k & 2 == 0 { min.y } else { max.y },
                if k & 4 == 0 { min.z } else { max.z },
            ) - center;
            let (x, y, z) = (p.dot(right), p.dot(up), p.dot(fwd));
            dist = dist.max(x.abs() / tan_x - z).max(y.abs() / tan_y - z);
        }
        Camera {
            eye: center + back * dist,
            target: center,
            fov_y,
        }
    }
}

fn v3(p: [f32; 4]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// The local-frame box of the cloth as it is and the colliders at time `t`
/// ([`cloth::picture::state_bounds`], the GPU pictures' too).
pub fn state_bounds(cloth: &Cloth, t: f64) -> (DVec3, DVec3) {
    let (lo, hi) = cloth::picture::state_bounds(cloth, t);
    (lo.as_dvec3(), hi.as_dvec3())
}

/// What one image shows.
pub struct Shot<'a> {
    /// The cloth, in world positions as written to the mesh files.
    pub mesh: &'a Mesh,
    /// The cloth's local origin (`Cloth::origin`), subtracted from the mesh's positions.
    pub origin: [f64; 3],
    /// Colliders in local coordinates, as from [`Cloth::colliders_at`].
    pub colliders: &'a [GpuCollider],
}

struct View {
    eye: DVec3,
    fwd: DVec3,
    right: DVec3,
    up: DVec3,
    focal: f64,
    w: usize,
    h: usize,
    near: f64,
    /// Scene scale: the camera's distance to its target.
    scale: f64,
}

impl View {
    fn new(cam: &Camera, w: usize, h: usize) -> View {
        let span = cam.target - cam.eye;
        let scale = span.length().max(1e-6);
        let fwd = span / scale;
        let mut right = fwd.cross(DVec3::Y);
        if right.length_squared() < 1e-12 {
            right = DVec3::X;
        }
        let right = right.normalize();
        View {
            eye: cam.eye,
            fwd,
            right,
            up: right.cross(fwd),
            focal: h as f64 * 0.5 / (cam.fov_y * 0.5).tan(),
            w,
            h,
            near: scale * 1e-3,
            scale,
        }
    }

    fn ray(&self, px: f64, py: f64) -> DVec3 {
        (self.fwd * self.focal + self.right * (px - self.w as f64 * 0.5)
            - self.up * (py - self.h as f64 * 0.5))
            .normalize()
    }

    /// Screen position (pixels) and view depth of a point, or `None` behind the near plane.
    fn project(&self, p: DVec3) -> Option<DVec3> {
        let v = p - self.eye;
        let z = v.dot(self.fwd);
        if !z.is_finite() || z <= self.near {
            return None;
        }
        Some(DVec3::new(
            self.w as f64 * 0.5 + self.focal * v.dot(self.right) / z,
            self.h as f64 * 0.5 - self.focal * v.dot(self.up) / z,
            z,
        ))
    }
}

fn light() -> DVec3 {
    DVec3::new(-0.3, 0.8, 0.9).normalize()
}

/// Lambert plus ambient, two-sided: the normal is turned to face the viewer.
fn shade(albedo: Color, n: DVec3, dir: DVec3) -> Color {
    let n = if n.dot(dir) > 0.0 { -n } else { n };
    let k = AMBIENT + (1.0 - AMBIENT) * n.dot(light()).max(0.0);
    albedo.map(|a| a * k)
}

fn mix(a: Color, b: Color, t: f64) -> Color {
    [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t)
}

fn sky(dir: DVec3) -> Color {
    mix(SKY_HORIZON, SKY_TOP, dir.y.clamp(0.0, 1.0).sqrt())
}

/// Round to 1, 2 or 5 times a power of ten (the floor's checker size).
fn nice(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    p * if m < 2.0 {
        1.0
    } else if m < 5.0 {
        2.0
    } else {
        5.0
    }
}

/// Nearest hit of a ray on a collider: distance along the ray, colour.
fn hit_collider(c: &GpuCollider, view: &View, dir: DVec3) -> Option<(f64, Color)> {
    let eye = view.eye;
    match c.kind {
        collider_kind::PLANE => {
            let n = v3(c.axis).normalize_or_zero();
            let denom = dir.dot(n);
            if denom.abs() < 1e-9 {
                return None;
            }
            let t = (v3(c.center) - eye).dot(n) / denom;
            if t.is_nan() || t <= 0.0 {
                return None;
            }
            let q = eye + dir * t;
            let u = n.any_orthonormal_vector();
            let w = n.cross(u);
            let cell = nice(view.scale / 16.0);
            let parity = ((q.dot(u) / cell).floor() + (q.dot(w) / cell).floor()) as i64 & 1;
            let lit = shade(FLOOR[parity as usize], n, dir);
            // Fade to the sky far away, where the checker would only alias.
            let fog = 1.0 - (-t / (3.0 * view.scale)).exp();
            Some((t, mix(lit, sky(dir), fog * fog)))
        }
        collider_kind::SPHERE => {
            let center = v3(c.center);
            let r = c.radius as f64;
            let oc = eye - center;
            let b = oc.dot(dir);
            let disc = b * b - (oc.length_squared() - r * r);
            if disc < 0.0 {
                return None;
            }
            let t = -b - disc.sqrt();
            if t.is_nan() || t <= 0.0 {
                return None;
            }
            let n = (eye + dir * t - center) / r.max(1e-12);
            Some((t, shade(COLLIDER, n, dir)))
        }
        _ => march(c, view, dir),
    }
}

/// Sphere tracing with the solver's own signed distance, inside the collider's bounding sphere.
fn march(c: &GpuCollider, view: &View, dir: DVec3) -> Option<(f64, Color)> {
    let (center, radius) = match c.kind {
        collider_kind::CAPSULE => (
            (v3(c.center) + v3(c.axis)) * 0.5,
            (v3(c.axis) - v3(c.center)).length() * 0.5 + c.radius as f64,
        ),
        collider_kind::BOX | collider_kind::ORIENTED_BOX => (v3(c.center), v3(c.axis).length()),
        _ => return None,
    };
    let oc = view.eye - center;
    let b = oc.dot(dir);
    let disc = b * b - (oc.length_squared() - radius * radius);
    if disc < 0.0 {
        return None;
    }
    let (mut t, t_end) = ((-b - disc.sqrt()).max(0.0), -b + disc.sqrt());
    let eps = radius.max(1e-6) * 1e-4;
    for _ in 0..128 {
        let p = (view.eye + dir * t).as_vec3();
        let (sd, n) = cloth::geometry::collider_sdf(c, &[], p);
        let sd = sd as f64;
        if sd < eps {
            let n = n.as_dvec3();
            return Some((t, shade(COLLIDER, n, dir)));
        }
        t += sd;
        if t > t_end {
            return None;
        }
    }
    None
}

/// Twice the signed area of the screen triangle (a, b, p).
fn edge(a: DVec3, b: DVec3, p: (f64, f64)) -> f64 {
    (b.x - a.x) * (p.1 - a.y) - (b.y - a.y) * (p.0 - a.x)
}

struct Canvas {
    color: Vec<Color>,
    depth: Vec<f64>,
    w: usize,
    h: usize,
}

impl Canvas {
    fn triangle(&mut self, view: &View, p: [DVec3; 3], n: [DVec3; 3]) {
        let (Some(a), Some(b), Some(c)) =
            (view.project(p[0]), view.project(p[1]), view.project(p[2]))
        else {
            return;
        };
        let area = edge(a, b, c.truncate().into());
        let face = (p[1] - p[0]).cross(p[2] - p[0]);
        if area.abs() < 1e-12 || !area.is_finite() || !face.is_finite() {
            return;
        }
        let front = face.dot(view.eye - p[0]) > 0.0;
        let (albedo, side) = if front {
            (CLOTH_FRONT, 1.0)
        } else {
            (CLOTH_BACK, -1.0)
        };
        let x0 = a.x.min(b.x).min(c.x).floor().max(0.0) as usize;
        let y0 = a.y.min(b.y).min(c.y).floor().max(0.0) as usize;
        let x1 = (a.x.max(b.x).max(c.x).ceil().min(self.w as f64) as usize).min(self.w);
        let y1 = (a.y.max(b.y).max(c.y).ceil().min(self.h as f64) as usize).min(self.h);
        for y in y0..y1 {
            for x in x0..x1 {
                let q = (x as f64 + 0.5, y as f64 + 0.5);
                let w = [
                    edge(b, c, q) / area,
                    edge(c, a, q) / area,
                    edge(a, b, q) / area,
                ];
                if w.iter().any(|&k| k < 0.0) {
                    continue;
                }
                // Perspective-correct: interpolate 1/z and attribute/z linearly on screen.
                let iw = [w[0] / a.z, w[1] / b.z, w[2] / c.z];
                let z = 1.0 / (iw[0] + iw[1] + iw[2]);
                let i = y * self.w + x;
                if z.is_nan() || z >= self.depth[i] {
                    continue;
                }
                let mut nrm = (n[0] * iw[0] + n[1] * iw[1] + n[2] * iw[2]).normalize_or_zero();
                if nrm == DVec3::ZERO {
                    nrm = face.normalize_or_zero();
                }
                let dir = view.ray(q.0, q.1);
                self.depth[i] = z;
                self.color[i] = shade(albedo, nrm * side, dir);
            }
        }
    }

    /// A rope segment: discs of `radius` pixels along the projected line, depth-tested.
    fn segment(&mut self, view: &View, a: DVec3, b: DVec3, radius: f64) {
        let (Some(pa), Some(pb)) = (view.project(a), view.project(b)) else {
            return;
        };
        let steps = ((pb - pa).truncate().length() / (radius * 0.5).max(0.5))
            .ceil()
            .min(1e5) as usize;
        let r = radius.ceil() as i64;
        for s in 0..=steps.max(1) {
            let f = s as f64 / steps.max(1) as f64;
            let p = pa + (pb - pa) * f;
            for dy in -r..=r {
                for dx in -r..=r {
                    if ((dx * dx + dy * dy) as f64) > radius * radius {
                        continue;
                    }
                    let (x, y) = (p.x.floor() as i64 + dx, p.y.floor() as i64 + dy);
                    if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
                        continue;
                    }
                    let i = y as usize * self.w + x as usize;
                    if p.z < self.depth[i] {
                        self.depth[i] = p.z;
                        self.color[i] = CLOTH_FRONT.map(|c| c * 0.8);
                    }
                }
            }
        }
    }
}

/// Render a shot at `width` x `height`, each pixel the mean of `supersample`^2 samples.
pub fn render(shot: &Shot, cam: &Camera, width: u32, height: u32, supersample: u32) -> RgbImage {
    let s = supersample.clamp(1, 8) as usize;
    let (w, h) = (width.max(1) as usize * s, height.max(1) as usize * s);
    let view = View::new(cam, w, h);
    let mut canvas = Canvas {
        color: Vec::with_capacity(w * h),
        depth: Vec::with_capacity(w * h),
        w,
        h,
    };
    for y in 0..h {
        for x in 0..w {
            let dir = view.ray(x as f64 + 0.5, y as f64 + 0.5);
            let mut best = (f64::INFINITY, sky(dir));
            for c in shot.colliders {
                if let Some((t, col)) = hit_collider(c, &view, dir)
                    && t < best.0
                {
                    best = (t, col);
                }
            }
            canvas.depth.push(best.0 * dir.dot(view.fwd));
            canvas.color.push(best.1);
        }
    }
    let o = DVec3::from_array(shot.origin);
    let local = |i: u32| {
        shot.mesh
            .positions
            .get(i as usize)
            .map_or(DVec3::NAN, |p| DVec3::from_array(*p) - o)
    };
    let normal = |i: u32| {
        shot.mesh
            .normals
            .get(i as usize)
            .map_or(DVec3::ZERO, |n| Vec3::from_array(*n).as_dvec3())
    };
    for t in &shot.mesh.triangles {
        canvas.triangle(&view, t.map(local), t.map(normal));
    }
    for l in &shot.mesh.lines {
        canvas.segment(&view, local(l[0]), local(l[1]), 1.5 * s as f64);
    }
    RgbImage::from_fn(width.max(1), height.max(1), |x, y| {
        let mut acc = [0.0; 3];
        for sy in 0..s {
            for sx in 0..s {
                let c = canvas.color[(y as usize * s + sy) * w + x as usize * s + sx];
                for k in 0..3 {
                    acc[k] += c[k];
                }
            }
        }
        Rgb(acc.map(|v| (v / (s * s) as f64 * 255.0).round().clamp(0.0, 255.0) as u8))
    })
}

/// 3 x 5 glyphs, one row per byte, bit 2 leftmost: digits and the few letters labels use.
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '=' => [0, 7, 0, 7, 0],
        's' => [3, 4, 2, 1, 6],
        't' => [2, 7, 2, 2, 3],
        'f' => [3, 2, 7, 2, 2],
        _ => [0; 5],
    }
}

/// Draw `text` with its top-left corner at (x, y), each font pixel `scale` pixels square.
pub fn draw_label(img: &mut RgbImage, x: u32, y: u32, text: &str, scale: u32, color: Rgb<u8>) {
    for (k, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3u32 {
                if bits & (4 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = x + (k as u32 * 4 + col) * scale + dx;
                        let py = y + row as u32 * scale + dy;
                        if px < img.width() && py < img.height() {
                            img.put_pixel(px, py, color);
                        }
                    }
                }
            }
        }
    }
}

/// Lay labelled tiles (all of the first one's size) out in rows of `columns`, with a gap.
pub fn contact_sheet(tiles: &[(RgbImage, String)], columns: u32) -> RgbImage {
    const GAP: u32 = 4;
    let (tw, th) = tiles.first().map_or((1, 1), |(t, _)| t.dimensions());
    let cols = columns.clamp(1, tiles.len().max(1) as u32);
    let rows = (tiles.len() as u32).div_ceil(cols).max(1);
    let mut sheet = RgbImage::from_pixel(
        GAP + cols * (tw + GAP),
        GAP + rows * (th + GAP),
        Rgb([40, 40, 40]),
    );
    for (k, (tile, label)) in tiles.iter().enumerate() {
        let (cx, cy) = (k as u32 % cols, k as u32 / cols);
        let (ox, oy) = (GAP + cx * (tw + GAP), GAP + cy * (th + GAP));
        for (x, y, p) in tile.enumerate_pixels() {
            if x < tw && y < th {
                sheet.put_pixel(ox + x, oy + y, *p);
            }
        }
        draw_label(&mut sheet, ox + 6, oy + 6, label, 2, Rgb([25, 25, 25]));
    }
    sheet
}

/// PNG bytes of an image.
pub fn encode_png(img: &RgbImage) -> io::Result<Vec<u8>> {
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(io::Error::other)?;
    Ok(buf)
}

/// Write an image as PNG, whole ([`gpgpu_core::fsutil::write_atomic`]).
pub fn write_png(path: &Path, img: &RgbImage, overwrite: Overwrite) -> io::Result<()> {
    gpgpu_core::fsutil::write_atomic(path, &encode_png(img)?, overwrite)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cloth::Scene;

    fn flat(w: u32, h: u32) -> Cloth {
        Cloth::build(&Scene::minimal(w, h)).unwrap()
    }

    fn shot<'a>(mesh: &'a Mesh, cloth: &Cloth, colliders: &'a [GpuCollider]) -> Shot<'a> {
        Shot {
            mesh,
            origin: cloth.origin,
            colliders,
        }
    }

    fn differing(a: &RgbImage, b: &RgbImage) -> usize {
        a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
    }

    fn cam_for(cloth: &Cloth) -> Camera {
        let (lo, hi) = state_bounds(cloth, 0.0);
        Camera::framing(lo, hi, 4.0 / 3.0)
    }

    #[test]
    fn cloth_is_drawn_over_the_background_and_fills_the_centre() {
        let cloth = flat(12, 12);
        let mesh = Mesh::from_cloth(&cloth);
        let cam = cam_for(&cloth);
        let with = render(&shot(&mesh, &cloth, &[]), &cam, 80, 60, 2);
        let empty = Mesh::default();
        let without = render(&shot(&empty, &cloth, &[]), &cam, 80, 60, 2);
        assert_eq!(with.dimensions(), (80, 60));
        let n = differing(&with, &without);
        assert!(n > 80 * 60 / 20, "only {n} cloth pixels");
        // The camera looks at the cloth's centre, so the centre pixel is cloth, lit front side.
        let c = with.get_pixel(40, 30);
        assert_ne!(c, without.get_pixel(40, 30));
        assert!(c[0] > c[2], "front colour is warm: {c:?}");
    }

    #[test]
    fn rendering_is_deterministic() {
        let cloth = flat(9, 7);
        let mesh = Mesh::from_cloth(&cloth);
        let cam = cam_for(&cloth);
        let sphere = GpuCollider {
            kind: collider_kind::SPHERE,
            radius: 0.1,
            center: [0.0, -0.2, 0.0, 0.0],
            ..GpuCollider::default()
        };
        let a = render(&shot(&mesh, &cloth, &[sphere]), &cam, 64, 48, 2);
        let b = render(&shot(&mesh, &cloth, &[sphere]), &cam, 64, 48, 2);
        assert_eq!(a.as_raw(), b.as_raw());
        assert_eq!(encode_png(&a).unwrap(), encode_png(&b).unwrap());
    }

    #[test]
    fn both_sides_are_shaded_in_their_own_colour() {
        let cloth = flat(10, 10);
        let mesh = Mesh::from_cloth(&cloth);
        let above = cam_for(&cloth);
        let below = Camera {
            eye: DVec3::new(above.eye.x, -above.eye.y, above.eye.z),
            ..above
        };
        let top = render(&shot(&mesh, &cloth, &[]), &above, 40, 30, 1);
        let bottom = render(&shot(&mesh, &cloth, &[]), &below, 40, 30, 1);
        let empty = Mesh::default();
        let sky_below = render(&shot(&empty, &cloth, &[]), &below, 40, 30, 1);
        let (t, b) = (top.get_pixel(20, 15), bottom.get_pixel(20, 15));
        assert_ne!(b, sky_below.get_pixel(20, 15), "back face not drawn");
        // A flat sheet's normals point down (-y): from above one sees its back, yellow (green
        // about 0.8 of red), from below its front, red (green about 0.4 of red).
        let hue = |p: &Rgb<u8>| p[1] as f64 / p[0].max(1) as f64;
        assert!(hue(t) > 0.6 && hue(b) < 0.5, "top {t:?}, bottom {b:?}");
    }

    #[test]
    fn colliders_are_drawn_and_hidden_behind_the_cloth() {
        let cloth = flat(10, 10);
        let mesh = Mesh::from_cloth(&cloth);
        let cam = cam_for(&cloth);
        let empty = Mesh::default();
        // A sphere below the cloth, on the line of sight through the image centre.
        let dir = (cam.target - cam.eye).normalize();
        let c = (cam.target + dir * 0.5).as_vec3();
        let sphere = GpuCollider {
            kind: collider_kind::SPHERE,
            radius: 0.15,
            center: [c.x, c.y, c.z, 0.0],
            ..GpuCollider::default()
        };
        let boxed = GpuCollider {
            kind: collider_kind::BOX,
            center: [c.x, c.y, c.z, 0.0],
            axis: [0.1, 0.1, 0.1, 0.0],
            ..GpuCollider::default()
        };
        let sky = render(&shot(&empty, &cloth, &[]), &cam, 40, 30, 1);
        for col in [sphere, boxed] {
            let alone = render(&shot(&empty, &cloth, &[col]), &cam, 40, 30, 1);
            assert_ne!(
                alone.get_pixel(20, 15),
                sky.get_pixel(20, 15),
                "kind {} not drawn",
                col.kind
            );
            let covered = render(&shot(&mesh, &cloth, &[col]), &cam, 40, 30, 1);
            let cloth_only = render(&shot(&mesh, &cloth, &[]), &cam, 40, 30, 1);
            assert_eq!(
                covered.get_pixel(20, 15),
                cloth_only.get_pixel(20, 15),
                "not hidden"
            );
        }
        // A floor below fills the lower half of the frame.
        let floor = GpuCollider {
            kind: collider_kind::PLANE,
            center: [0.0, -1.0, 0.0, 0.0],
            axis: [0.0, 1.0, 0.0, 0.0],
            ..GpuCollider::default()
        };
        let f = render(&shot(&empty, &cloth, &[floor]), &cam, 40, 30, 1);
        assert!(differing(&f, &sky) > 40 * 30 / 4);
    }

    #[test]
    fn ropes_are_drawn_as_lines() {
        let cloth = flat(1, 12);
        let mesh = Mesh::from_cloth(&cloth);
        assert!(mesh.triangles.is_empty() && !mesh.lines.is_empty());
        let cam = cam_for(&cloth);
        let empty = Mesh::default();
        let a = render(&shot(&mesh, &cloth, &[]), &cam, 60, 45, 1);
        let b = render(&shot(&empty, &cloth, &[]), &cam, 60, 45, 1);
        assert!(differing(&a, &b) > 20);
    }

    #[test]
    fn contact_sheet_lays_out_tiles_with_labels_and_png_round_trips() {
        let tile = RgbImage::from_pixel(30, 20, Rgb([200, 200, 200]));
        let tiles: Vec<(RgbImage, String)> = (0..5)
            .map(|k| (tile.clone(), format!("f{k} t=0.5s")))
            .collect();
        let sheet = contact_sheet(&tiles, 3);
        assert_eq!(sheet.dimensions(), (4 + 3 * 34, 4 + 2 * 24));
        // Labels darken some pixels of each tile; the missing sixth tile stays background.
        let dark = |ox: u32, oy: u32| {
            (0..30)
                .flat_map(|x| (0..20).map(move |y| (x, y)))
                .filter(|&(x, y)| sheet.get_pixel(ox + x, oy + y)[0] < 100)
                .count()
        };
        assert!(dark(4, 4) > 10);
        assert_eq!(
            *sheet.get_pixel(4 + 2 * 34 + 10, 4 + 24 + 10),
            Rgb([40, 40, 40])
        );
        let png = encode_png(&sheet).unwrap();
        let back = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(back.as_raw(), sheet.as_raw());
    }

    #[test]
    fn bounds_cover_the_cloth_and_colliders() {
        // drape: cloth at world y 1.5 (local 0), sphere r 0.5 at world y 0.6 (local -0.9).
        let cloth = Cloth::build(&Scene::builtin("drape").unwrap()).unwrap();
        let (lo, hi) = state_bounds(&cloth, 0.0);
        assert!((lo.y - -1.4).abs() < 1e-6, "{lo}");
        assert!(hi.y >= 0.0 && lo.x <= -0.98 && hi.x >= 0.98, "{lo} {hi}");
        // A floor plane is unbounded and does not widen the box.
        let src = "[cloth]\nwidth = 8\nheight = 8\nplane = \"vertical\"\norigin = [0.0, 2.0, 0.0]\n\
                   [[colliders]]\nshape = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\n";
        let c = Cloth::build(&Scene::from_toml_str(src).unwrap()).unwrap();
        let (lo, hi) = state_bounds(&c, 0.0);
        assert!(lo.y > -0.2 && hi.y < 0.2 && lo.x < -0.17, "{lo} {hi}");
    }
}

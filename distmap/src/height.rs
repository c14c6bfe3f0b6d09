//! Height maps: loading (PNG 8/16-bit grey or RGB, f32 NPY), the built-in procedural maps, and
//! the normal map derived from a height map.

use std::io::Cursor;
use std::path::Path;

use ndarray_npy::ReadNpyError;

use crate::{Error, Result};

/// The largest extent of a height map along x or y (that of the distance transforms).
pub const MAX_SIDE: usize = kernels::edt::MAX_AXIS;

/// A height field of `width x height` samples in `[0, 1]`, row-major `[y][x]`.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

/// The procedural height maps: the built-in default and the shapes the tests use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pattern {
    /// Rounded cobblestones on a jittered periodic grid: the built-in map (it tiles).
    Cobbles,
    /// Smooth sinusoidal bumps (they tile).
    Bumps,
    /// Terraces: sharp steps of four heights.
    Steps,
    /// Raised block letters, like the demo's text map.
    Text,
    /// A constant height.
    Flat(f32),
}

impl HeightMap {
    /// A height map from row-major samples; every sample must be finite and in `[0, 1]`.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        check_size(width, height)?;
        if data.len() != width * height {
            return Err(Error::invalid(format!(
                "a {width}x{height} height map needs {} samples, got {}",
                width * height,
                data.len()
            )));
        }
        if let Some((i, v)) = data
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && (0.0..=1.0).contains(*v)))
        {
            return Err(Error::invalid(format!(
                "height at x={}, y={} is {v}; heights must be finite and in [0, 1]",
                i % width,
                i / width
            )));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// A height map from a function of the pixel coordinates (clamped to `[0, 1]`).
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Result<Self> {
        check_size(width, height)?;
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let v = f(x, y);
                data.push(if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) });
            }
        }
        Self::new(width, height, data)
    }

    /// The built-in map: 256 x 256 [`Pattern::Cobbles`].
    pub fn builtin() -> Self {
        Self::pattern(Pattern::Cobbles, 256, 256).expect("the built-in size is valid")
    }

    /// A procedural map of the given size.
    pub fn pattern(pattern: Pattern, width: usize, height: usize) -> Result<Self> {
        check_size(width, height)?;
        let (w, h) = (width as f32, height as f32);
        match pattern {
            Pattern::Cobbles => Self::from_fn(width, height, |x, y| {
                cobbles((x as f32 + 0.5) / w, (y as f32 + 0.5) / h)
            }),
            Pattern::Bumps => Self::from_fn(width, height, |x, y| {
                let (u, v) = (
                    std::f32::consts::TAU * (x as f32 + 0.5) / w,
                    std::f32::consts::TAU * (y as f32 + 0.5) / h,
                );
                0.5 + 0.25 * (3.0 * u).sin() * (2.0 * v).cos() + 0.2 * (5.0 * u + 4.0 * v).sin()
            }),
            Pattern::Steps => Self::from_fn(width, height, |x, y| {
                let t = (x as f32 + 0.5) / w + 0.5 * (y as f32 + 0.5) / h;
                ((t * 4.0).floor() % 4.0) / 3.0
            }),
            Pattern::Text => Self::from_fn(width, height, |x, y| text(x, y, width, height)),
            Pattern::Flat(v) => {
                if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                    return Err(Error::invalid(format!("flat height {v} is not in [0, 1]")));
                }
                Self::new(width, height, vec![v; width * height])
            }
        }
    }

    /// Loads a PNG (8- or 16-bit, grey or RGB(A): the first channel, scaled to `[0, 1]`) or a
    /// 2D float32 NPY (`[height][width]`, values in `[0, 1]`), by the file's content.
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::error::read_input(path)?;
        if bytes.starts_with(b"\x89PNG") {
            Self::from_png(&bytes).map_err(|m| Error::format(path, m))
        } else if bytes.starts_with(b"\x93NUMPY") {
            Self::from_npy(&bytes).map_err(|m| Error::format(path, m))
        } else if bytes.is_empty() {
            Err(Error::format(path, "the file is empty"))
        } else {
            Err(Error::format(
                path,
                "neither a PNG nor an NPY file (height maps are PNG or float32 NPY)",
            ))
        }
    }

    /// Decodes a PNG height map.
    pub fn from_png(bytes: &[u8]) -> std::result::Result<Self, String> {
        let mut reader =
            image::ImageReader::with_format(Cursor::new(bytes), image::ImageFormat::Png);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_SIDE as u32);
        limits.max_image_height = Some(MAX_SIDE as u32);
        limits.max_alloc = Some(4 << 30);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| match e {
            image::ImageError::Limits(_) => format!(
                "the image is larger than {MAX_SIDE} pixels along a side, or too large to decode"
            ),
            e => format!("not a readable PNG: {e}"),
        })?;
        let (w, h) = (img.width() as usize, img.height() as usize);
        check_size(w, h).map_err(|e| e.to_string())?;
        let data: Vec<f32> = match img {
            image::DynamicImage::ImageLuma8(_)
            | image::DynamicImage::ImageLumaA8(_)
            | image::DynamicImage::ImageRgb8(_)
            | image::DynamicImage::ImageRgba8(_) => {
                let c = img.color().channel_count() as usize;
                img.as_bytes()
                    .chunks_exact(c)
                    .map(|p| p[0] as f32 / 255.0)
                    .collect()
            }
            _ => {
                // 16-bit (and anything else) through 16-bit RGBA: red is the first channel.
                let rgba = img.to_rgba16();
                rgba.pixels().map(|p| p.0[0] as f32 / 65535.0).collect()
            }
        };
        Self::new(w, h, data).map_err(|e| e.to_string())
    }

    /// Decodes a 2D NPY height map `[height][width]` of any numeric dtype or bool: float32
    /// as it is, float64 rounded to float32, bool and integers read as their values (so only
    /// 0 and 1 are heights; 8-bit levels must be divided by 255 first).
    pub fn from_npy(bytes: &[u8]) -> std::result::Result<Self, String> {
        // Before ndarray-npy allocates whatever the header claims.
        crate::npy::check_claim(bytes)?;
        let a = crate::npy::read_any(bytes).map_err(|e| match e {
            ReadNpyError::WrongDescriptor(d) => format!(
                "unsupported NPY dtype {d}; a height map is a 2D array [height][width] of {}",
                crate::npy::DTYPES
            ),
            e => format!("not a readable NPY file: {e}"),
        })?;
        let shape = a.shape().to_vec();
        let [h, w] = shape[..] else {
            return Err(format!(
                "the NPY array has {} axes; a height map is a 2D array [height][width]",
                shape.len()
            ));
        };
        let data: Vec<f32> = match &a {
            crate::npy::AnyArray::F32(x) => x.iter().copied().collect(),
            other => other.to_f64().into_iter().map(|v| v as f32).collect(),
        };
        Self::new(w, h, data).map_err(|e| {
            if a.is_integer() {
                format!(
                    "{e}; a {} array is read as its values: divide 8-bit levels by 255 first",
                    a.dtype()
                )
            } else {
                e.to_string()
            }
        })
    }

    /// Samples along x.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Samples along y.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The samples, row-major `[y][x]`.
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    /// The sample at `(x, y)`.
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// The sample at integer coordinates, wrapped or clamped into the map.
    pub fn at(&self, x: i64, y: i64, wrap: bool) -> f32 {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = if wrap {
            (x.rem_euclid(w), y.rem_euclid(h))
        } else {
            (x.clamp(0, w - 1), y.clamp(0, h - 1))
        };
        self.data[(y * w + x) as usize]
    }

    /// Bilinear sample at texel coordinates (`(0.5, 0.5)` is the centre of texel (0, 0)), with
    /// wrapped or clamped borders: the surface the renderer's reference traces.
    pub fn bilinear(&self, x: f64, y: f64, wrap: bool) -> f64 {
        let (fx, fy) = (x - 0.5, y - 0.5);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let s = |dx: i64, dy: i64| self.at(x0 + dx, y0 + dy, wrap) as f64;
        let a = s(0, 0) * (1.0 - tx) + s(1, 0) * tx;
        let b = s(0, 1) * (1.0 - tx) + s(1, 1) * tx;
        a * (1.0 - ty) + b * ty
    }

    /// The tangent-space normal map of the surface `z = height * relief`, where `relief` is the
    /// full relief depth in texel widths, by central differences (wrapped across the borders
    /// when `wrap`, one-sided at them otherwise). Unit vectors, row-major `[y][x]`, z up.
    pub fn normals(&self, relief: f32, wrap: bool) -> Vec<[f32; 3]> {
        let (w, h) = (self.width as i64, self.height as i64);
        let mut out = Vec::with_capacity(self.data.len());
        for y in 0..h {
            for x in 0..w {
                let d = |a: i64, b: i64, get: &dyn Fn(i64) -> f32, n: i64| -> f32 {
                    if wrap || (a >= 0 && b < n) {
                        (get(b) - get(a)) / 2.0
                    } else if a < 0 {
                        get(b.min(n - 1)) - get(a + 1)
                    } else {
                        get(b - 1) - get(a.max(0))
                    }
                };
                let gx = if w == 1 {
                    0.0
                } else {
                    d(x - 1, x + 1, &|i| self.at(i, y, wrap), w)
                };
                let gy = if h == 1 {
                    0.0
                } else {
                    d(y - 1, y + 1, &|i| self.at(x, i, wrap), h)
                };
                let n = [-gx * relief, -gy * relief, 1.0];
                let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                out.push([n[0] / l, n[1] / l, n[2] / l]);
            }
        }
        out
    }

    /// The normal map as RGB8 pixels (`n * 0.5 + 0.5`), the usual encoding.
    pub fn normal_map_rgb8(&self, relief: f32, wrap: bool) -> Vec<u8> {
        self.normals(relief, wrap)
            .iter()
            .flat_map(|n| n.map(|c| ((c * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8))
            .collect()
    }
}

fn check_size(width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::invalid(format!(
            "the height map is empty ({width}x{height})"
        )));
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(Error::invalid(format!(
            "the height map is {width}x{height}; at most {MAX_SIDE} samples a side"
        )));
    }
    Ok(())
}

/// A 32-bit integer hash (lowbias32), for deterministic procedural maps without a RNG.
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

fn unit(h: u32) -> f32 {
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Cobblestones: the nearest of jittered points on a periodic 8 x 8 grid gives each stone; a
/// stone is a dome that falls off towards the cell border (F2 - F1), plus a little grain.
fn cobbles(u: f32, v: f32) -> f32 {
    const N: i32 = 8;
    let (px, py) = (u * N as f32, v * N as f32);
    let (cx, cy) = (px.floor() as i32, py.floor() as i32);
    let (mut f1, mut f2, mut id) = (f32::MAX, f32::MAX, 0u32);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (gx, gy) = (cx + dx, cy + dy);
            let (wx, wy) = (gx.rem_euclid(N) as u32, gy.rem_euclid(N) as u32);
            let cell = hash(wx * 73 + wy * 9176 + 1);
            let jx = 0.2 + 0.6 * unit(cell);
            let jy = 0.2 + 0.6 * unit(hash(cell));
            let (ex, ey) = (gx as f32 + jx - px, gy as f32 + jy - py);
            let d = (ex * ex + ey * ey).sqrt();
            if d < f1 {
                f2 = f1;
                f1 = d;
                id = cell;
            } else if d < f2 {
                f2 = d;
            }
        }
    }
    let edge = ((f2 - f1) * 2.2).min(1.0);
    let dome = (1.0 - (1.0 - edge) * (1.0 - edge)).sqrt();
    let top = 0.55 + 0.4 * unit(hash(id ^ 0x9e37_79b9));
    let grain = 0.03 * unit(hash((u * 4096.0) as u32 ^ hash((v * 4096.0) as u32)));
    (dome * top + grain).clamp(0.0, 1.0)
}

/// 5 x 7 glyphs of G, P, U, E, M: one row per byte, the low 5 bits, leftmost pixel highest.
const GLYPHS: [[u8; 7]; 5] = [
    [0x0e, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0f], // G
    [0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10, 0x10], // P
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e], // U
    [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f], // E
    [0x11, 0x1b, 0x15, 0x15, 0x11, 0x11, 0x11], // M
];

/// Two lines of block letters, "GPU" and "GEM", raised to height 1 on a floor at 0.
fn text(x: usize, y: usize, width: usize, height: usize) -> f32 {
    let lines: [&[usize]; 2] = [&[0, 1, 2], &[0, 3, 4]];
    // Each glyph cell is 6 x 9 units (a column and two rows of spacing), the text block 18 x 18.
    let (u, v) = (
        x as f32 / width as f32 * 20.0 - 1.0,
        y as f32 / height as f32 * 20.0 - 1.0,
    );
    if !(0.0..18.0).contains(&u) || !(0.0..18.0).contains(&v) {
        return 0.0;
    }
    let line = (v / 9.0) as usize;
    let row = (v - line as f32 * 9.0) as usize;
    let col = (u / 6.0) as usize;
    let bit = (u - col as f32 * 6.0) as usize;
    if row >= 7 || bit >= 5 || col >= lines[line].len() {
        return 0.0;
    }
    let g = GLYPHS[lines[line][col]][row];
    if g >> (4 - bit) & 1 == 1 { 1.0 } else { 0.0 }
}

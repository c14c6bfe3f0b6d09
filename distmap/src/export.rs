//! Writing and reading baked maps: KTX2 3D textures, NPY, and PNG contact sheets of the slices.
//!
//! The KTX2 files are plain (one level, no supercompression) 3D textures in `VK_FORMAT_R8_UNORM`,
//! `R16_UNORM`, `R16_SFLOAT` or `R32_SFLOAT`, with a basic data format descriptor and a
//! `gpgpu.distmap` key/value entry that records the slice thickness, wrap and conservative
//! flags, so a map read back has its geometry. Files without that entry read as cubic voxels.
//!
//! Every file is written through [`gpgpu_core::fsutil`]: whole or not at all, and over an
//! existing file only with [`Overwrite::Replace`].

use std::path::Path;

pub use gpgpu_core::fsutil::Overwrite;
use ndarray::Array3;
use ndarray_npy::WriteNpyExt;

use crate::map::{DistanceMap, Geometry, MapFormat};
use crate::{Error, Result};

const MAGIC: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];
const META_KEY: &str = "gpgpu.distmap";

/// The KTX2 bytes of `map`.
pub fn ktx2_bytes(map: &DistanceMap) -> Vec<u8> {
    let g = &map.geometry;
    ktx2_volume(
        map.format,
        [g.width, g.height, g.depth],
        &map.encoded(),
        &[(
            META_KEY,
            format!(
                "slice={};wrap={};conservative={}",
                g.slice, g.wrap as u8, map.conservative as u8
            ),
        )],
    )
}

/// A plain KTX2 3D texture of one level: `dims` texels (x, y, z) of `format`, `data` their bytes
/// `[z][y][x]`, and key/value entries beside the writer's own.
pub(crate) fn ktx2_volume(
    f: MapFormat,
    dims: [usize; 3],
    data: &[u8],
    entries: &[(&str, String)],
) -> Vec<u8> {
    let texel = f.bytes() as u32;
    // Data format descriptor: total size, block header, basic header, one sample.
    let mut dfd = Vec::with_capacity(44);
    dfd.extend_from_slice(&44u32.to_le_bytes());
    dfd.extend_from_slice(&0u32.to_le_bytes()); // vendor 0 (Khronos), descriptor type 0 (basic)
    dfd.extend_from_slice(&2u16.to_le_bytes()); // version 2
    dfd.extend_from_slice(&40u16.to_le_bytes()); // block size: 24 + 16 per sample
    dfd.extend_from_slice(&[1, 1, 1, 0]); // RGBSDA, BT.709, linear, straight alpha
    dfd.extend_from_slice(&[0, 0, 0, 0]); // 1x1x1x1 texel blocks
    dfd.extend_from_slice(&[texel as u8, 0, 0, 0, 0, 0, 0, 0]);
    let (bits, qualifiers, lower, upper) = match f {
        MapFormat::R8 => (8u16, 0u8, 0u32, 255u32),
        MapFormat::R16 => (16, 0, 0, 65535),
        // float | signed, bounds -1.0 and 1.0 as the spec's float formats give them.
        MapFormat::R16F => (16, 0xC0, (-1.0f32).to_bits(), 1.0f32.to_bits()),
        MapFormat::R32F => (32, 0xC0, (-1.0f32).to_bits(), 1.0f32.to_bits()),
    };
    dfd.extend_from_slice(&0u16.to_le_bytes()); // bit offset
    dfd.push((bits - 1) as u8);
    dfd.push(qualifiers); // channel 0 (red)
    dfd.extend_from_slice(&[0, 0, 0, 0]); // sample position
    dfd.extend_from_slice(&lower.to_le_bytes());
    dfd.extend_from_slice(&upper.to_le_bytes());

    let mut kvd = Vec::new();
    let writer = (
        "KTXwriter",
        format!("gpgpu distmap {}", env!("CARGO_PKG_VERSION")),
    );
    for (k, v) in std::iter::once(&writer).chain(entries) {
        let len = k.len() + 1 + v.len() + 1;
        kvd.extend_from_slice(&(len as u32).to_le_bytes());
        kvd.extend_from_slice(k.as_bytes());
        kvd.push(0);
        kvd.extend_from_slice(v.as_bytes());
        kvd.push(0);
        while kvd.len() % 4 != 0 {
            kvd.push(0);
        }
    }

    let dfd_off = 80 + 24;
    let kvd_off = dfd_off + dfd.len();
    // Level data aligns to lcm(texel size, 4) = 4 for these formats.
    let data_off = (kvd_off + kvd.len()).next_multiple_of(4);
    let mut out = Vec::with_capacity(data_off + data.len());
    out.extend_from_slice(&MAGIC);
    for v in [
        f.vk_format(),
        texel,
        dims[0] as u32,
        dims[1] as u32,
        dims[2] as u32,
        0, // layers: not an array
        1, // faces
        1, // levels
        0, // no supercompression
        dfd_off as u32,
        dfd.len() as u32,
        kvd_off as u32,
        kvd.len() as u32,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&0u64.to_le_bytes()); // no supercompression global data
    out.extend_from_slice(&0u64.to_le_bytes());
    for v in [data_off as u64, data.len() as u64, data.len() as u64] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&dfd);
    out.extend_from_slice(&kvd);
    out.resize(data_off, 0);
    out.extend_from_slice(data);
    out
}

/// Writes `map` as a KTX2 3D texture (see the module docs).
pub fn write_ktx2(map: &DistanceMap, path: &Path, overwrite: Overwrite) -> Result<()> {
    write_atomic(path, &ktx2_bytes(map), overwrite)
}

/// Reads a map written by [`write_ktx2`] (or any one-channel R8/R16/R16F/R32F KTX2 texture).
pub fn read_ktx2(path: &Path) -> Result<DistanceMap> {
    let bytes = crate::error::read_input(path)?;
    parse_ktx2(&bytes).map_err(|m| Error::format(path, m))
}

/// Parses KTX2 bytes into a map.
pub fn parse_ktx2(bytes: &[u8]) -> std::result::Result<DistanceMap, String> {
    let reader = ktx2::Reader::new(bytes).map_err(|e| format!("not a readable KTX2 file: {e}"))?;
    let h = reader.header();
    let vk = h.format.map(|f| f.value()).unwrap_or(0);
    let format = MapFormat::from_vk_format(vk).ok_or_else(|| {
        format!("KTX2 format {vk} is not a distance map format (R8_UNORM, R16_UNORM, R16_SFLOAT or R32_SFLOAT)")
    })?;
    if h.supercompression_scheme.is_some() {
        return Err("supercompressed KTX2 files are not supported".into());
    }
    if h.layer_count > 1 || h.face_count != 1 {
        return Err(format!(
            "a distance map is one 3D texture, not {} layers of {} faces",
            h.layer_count, h.face_count
        ));
    }
    let (w, ht, d) = (
        h.pixel_width as usize,
        h.pixel_height.max(1) as usize,
        h.pixel_depth.max(1) as usize,
    );
    let mut slice = 1.0f32;
    let mut wrap = false;
    let mut conservative = false;
    for (k, v) in reader.key_value_data() {
        if k != META_KEY {
            continue;
        }
        let v = std::str::from_utf8(v)
            .map_err(|_| format!("{META_KEY} metadata is not text"))?
            .trim_end_matches('\0');
        for item in v.split(';') {
            let (key, val) = item
                .split_once('=')
                .ok_or_else(|| format!("bad {META_KEY} metadata entry {item:?}"))?;
            match key {
                "slice" => {
                    slice = val
                        .parse()
                        .map_err(|_| format!("bad slice thickness {val:?} in {META_KEY}"))?
                }
                "wrap" => wrap = val == "1",
                "conservative" => conservative = val == "1",
                _ => {}
            }
        }
    }
    let level = reader
        .levels()
        .next()
        .ok_or("the KTX2 file has no mip level")?;
    let geometry = Geometry {
        width: w,
        height: ht,
        depth: d,
        slice,
        wrap,
    };
    let need = w
        .checked_mul(ht)
        .and_then(|n| n.checked_mul(d))
        .and_then(|n| n.checked_mul(format.bytes()))
        .ok_or("the KTX2 texture's size overflows")?;
    if level.data.len() != need {
        return Err(format!(
            "level 0 holds {} bytes; a {w}x{ht}x{d} {format} texture needs {need}",
            level.data.len()
        ));
    }
    DistanceMap::from_encoded(geometry, format, conservative, level.data).map_err(|e| e.to_string())
}

/// Writes the map's values (the decoded stored values) as a float32 NPY `[z][y][x]`.
pub fn write_npy(map: &DistanceMap, path: &Path, overwrite: Overwrite) -> Result<()> {
    let g = &map.geometry;
    let a = Array3::from_shape_vec((g.depth, g.height, g.width), map.values.clone())
        .map_err(|e| Error::invalid(e.to_string()))?;
    let mut bytes = Vec::new();
    a.write_npy(&mut bytes)
        .map_err(|e| Error::invalid(format!("cannot encode the NPY: {e}")))?;
    write_atomic(path, &bytes, overwrite)
}

/// The largest side of a contact sheet; bigger maps are sampled down (nearest) to fit.
pub const SHEET_MAX_SIDE: usize = 4096;

/// A contact sheet of the slices: slice 0 (the bottom) top left, row by row, each slice grey
/// (black = 0, white = the slab depth), one dark pixel between slices. Returns (width, height,
/// grey pixels).
pub fn contact_sheet(map: &DistanceMap) -> (usize, usize, Vec<u8>) {
    let g = &map.geometry;
    let cols = (g.depth as f64).sqrt().ceil() as usize;
    let rows = g.depth.div_ceil(cols);
    let step = (g.width.max(g.height) * cols)
        .div_ceil(SHEET_MAX_SIDE)
        .max(1);
    let (tw, th) = (g.width.div_ceil(step), g.height.div_ceil(step));
    let (sw, sh) = (cols * (tw + 1) + 1, rows * (th + 1) + 1);
    let mut px = vec![32u8; sw * sh];
    for z in 0..g.depth {
        let (ox, oy) = (1 + (z % cols) * (tw + 1), 1 + (z / cols) * (th + 1));
        for ty in 0..th {
            for tx in 0..tw {
                let v = map.get(tx * step, ty * step, z);
                px[(oy + ty) * sw + ox + tx] = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    }
    (sw, sh, px)
}

/// Writes [`contact_sheet`] as a grey PNG.
pub fn write_contact_sheet(map: &DistanceMap, path: &Path, overwrite: Overwrite) -> Result<()> {
    let (w, h, px) = contact_sheet(map);
    let png = png_bytes(path, w, h, image::ExtendedColorType::L8, &px)?;
    write_atomic(path, &png, overwrite)
}

/// Writes the height map's derived normal map (see [`crate::HeightMap::normals`]) as RGB8.
pub fn write_normal_map(
    height: &crate::HeightMap,
    relief: f32,
    wrap: bool,
    path: &Path,
    overwrite: Overwrite,
) -> Result<()> {
    let px = height.normal_map_rgb8(relief, wrap);
    let (w, h) = (height.width(), height.height());
    let png = png_bytes(path, w, h, image::ExtendedColorType::Rgb8, &px)?;
    write_atomic(path, &png, overwrite)
}

/// `px` encoded as a PNG; `path` only names the file in an error.
fn png_bytes(
    path: &Path,
    w: usize,
    h: usize,
    color: image::ExtendedColorType,
    px: &[u8],
) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(px, w as u32, h as u32, color)
        .map_err(|e| Error::format(path, format!("cannot encode the PNG: {e}")))?;
    Ok(bytes)
}

fn write_atomic(path: &Path, bytes: &[u8], overwrite: Overwrite) -> Result<()> {
    gpgpu_core::fsutil::write_atomic(path, bytes, overwrite).map_err(|e| Error::io(path, e))
}

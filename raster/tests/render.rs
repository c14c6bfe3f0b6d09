//! The renderer on the adapter the layer picks (and on GL in `scripts/test.sh`), at small sizes:
//! pictures that are not blank, shadows where the geometry puts them, penumbrae as wide as the
//! closed form says, `hard` equal to `reference` under a point light, errors that fall as
//! samples rise, and the visibility kernel against its CPU twin.

mod common;

use common::*;
use glam::{Mat4, Vec2, Vec3};
use gpgpu_core::testing;
use raster::shadow::twin;
use raster::{Drawable, LightShape, Material, Renderer, Technique, Visibility, metrics};
use std::sync::OnceLock;

fn renderer() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| Renderer::new(testing::gpu()).unwrap())
}

/// The penumbra's 10%-90% width along x, from the ground pixels near z = 0 right of x = 0.3:
/// visibility averaged in bins of `bin` metres, crossings found left to right and interpolated.
fn penumbra_width(vis: &Visibility, pos: &[[f32; 4]], bin: f32) -> f32 {
    penumbra_width_in(vis, pos, bin, (-0.2, 0.2))
}

/// [`penumbra_width`] over the ground pixels whose z is within `z`.
fn penumbra_width_in(vis: &Visibility, pos: &[[f32; 4]], bin: f32, z: (f32, f32)) -> f32 {
    let mut bins: std::collections::BTreeMap<i64, (f64, u32)> = Default::default();
    for (v, p) in vis.vis.iter().zip(pos) {
        if p[3] > 0.0 && p[1].abs() < 1e-3 && p[2] > z.0 && p[2] < z.1 && p[0] > 0.3 {
            let e = bins.entry((p[0] / bin).floor() as i64).or_default();
            e.0 += *v as f64;
            e.1 += 1;
        }
    }
    let prof: Vec<(f32, f32)> = bins
        .iter()
        .map(|(&k, &(s, n))| ((k as f32 + 0.5) * bin, (s / n as f64) as f32))
        .collect();
    assert!(prof.len() > 20, "too few ground bins: {}", prof.len());
    assert!(prof[0].1 < 0.1, "the profile starts lit: {prof:?}");
    let cross = |level: f32| -> f32 {
        for w in prof.windows(2) {
            if w[0].1 < level && w[1].1 >= level {
                let t = (level - w[0].1) / (w[1].1 - w[0].1);
                return w[0].0 + t * (w[1].0 - w[0].0);
            }
        }
        panic!("the profile never reaches {level}: {prof:?}");
    };
    cross(0.9) - cross(0.1)
}

/// The closed form: a straight edge at `h` over a floor under a square light of side `w` at
/// height H casts a penumbra `w h / (H - h)` wide, across which the lit share grows linearly,
/// so that its 10%-90% width is 0.8 of that.
fn closed_form_10_90(w: f32, h: f32) -> f32 {
    0.8 * w * h / (LIGHT_HEIGHT - h)
}

fn edge_view(h: f32, technique: Technique, size: f32, filter: u32) -> raster::View {
    let xe = 0.5 * LIGHT_HEIGHT / (LIGHT_HEIGHT - h);
    view(
        Vec3::new(xe, 3.0, 0.0),
        Vec3::new(xe, 0.0, 0.0),
        14.0,
        light_above(size),
        options(technique, 1024, 16, filter, 16),
        160,
        120,
    )
}

#[test]
fn penumbra_width_follows_the_closed_form_and_grows_with_the_occluders_height() {
    let r = renderer();
    let size = 1.0;
    for technique in [Technique::Reference, Technique::Pcss] {
        // Tolerance 10%: the reference's 16 maps a side step the profile in sixteenths and the
        // bins are 4 mm (a fifteenth of the narrowest penumbra); PCSS adds its tap noise (64
        // filter taps) and the blocker estimate.
        let tol = 0.10;
        let mut last = 0.0;
        for h in [0.25f32, 0.5, 1.0] {
            let scene = occluder_scene(r.gpu(), h, vec![]);
            let (vis, bufs) = r
                .visibility_buffers(&scene, &edge_view(h, technique, size, 64))
                .unwrap();
            let got = penumbra_width(&vis, &bufs.pos, 0.004);
            let want = closed_form_10_90(size, h);
            let rel = (got - want).abs() / want;
            assert!(
                rel <= tol,
                "{technique:?} at h = {h}: 10-90 width {got:.4}, closed form {want:.4} ({:.0}% off, \
                 tolerance {:.0}%)",
                rel * 100.0,
                tol * 100.0
            );
            assert!(
                got > last,
                "{technique:?}: width {got} at h = {h} is not above {last}"
            );
            last = got;
        }
    }
}

#[test]
fn the_shadow_of_a_plank_leaning_on_the_floor_hardens_towards_the_contact() {
    let r = renderer();
    let g = r.gpu();
    // A plank 1 wide rising from 2 cm over the floor at z = -1 to 1 m at z = 1.
    let p = [
        [-0.5, 0.02, -1.0],
        [0.5, 0.02, -1.0],
        [0.5, 1.0, 1.0],
        [-0.5, 1.0, 1.0],
    ];
    let plank = Drawable::from_cpu(
        g,
        &p,
        &[[0, 2, 1], [0, 3, 2]],
        Material::plain([0.8, 0.3, 0.2]),
    )
    .unwrap();
    let mut scene = occluder_scene(g, 0.5, vec![plank]);
    scene.draws.remove(1);
    for technique in [Technique::Reference, Technique::Pcss] {
        let v = view(
            Vec3::new(0.7, 3.0, 0.0),
            Vec3::new(0.7, 0.0, 0.0),
            45.0,
            light_above(1.0),
            options(technique, 1024, 16, 64, 16),
            320,
            240,
        );
        let (vis, b) = r.visibility_buffers(&scene, &v).unwrap();
        let near = penumbra_width_in(&vis, &b.pos, 0.008, (-0.85, -0.65));
        let far = penumbra_width_in(&vis, &b.pos, 0.008, (0.65, 0.85));
        // The flat edge's closed form at the bands' middles (h = 0.12 and 0.9): 0.025 and 0.23;
        // a slanted edge's penumbra is only near it, as the light's extent along z sees the
        // edge at other heights.
        let (want_near, want_far) = (
            closed_form_10_90(1.0, 0.1176),
            closed_form_10_90(1.0, 0.902),
        );
        assert!(
            near < 0.4 * far,
            "{technique:?}: the penumbra near the contact ({near:.4}) is not much narrower than \
             far from it ({far:.4}); flat-edge closed form {want_near:.4} and {want_far:.4}"
        );
        assert!(
            far > 0.7 * want_far && far < 1.3 * want_far,
            "{technique:?}: far from the contact the penumbra is {far:.4}, flat-edge closed form \
             {want_far:.4}"
        );
    }
}

#[test]
fn hard_equals_reference_under_a_point_light() {
    let r = renderer();
    let g = r.gpu();
    let ball = mesh::shapes::icosphere(0.3, 2)
        .transformed(Mat4::from_translation(Vec3::new(0.6, 0.5, 0.3)));
    let ball = Drawable::from_mesh(g, &ball, Material::plain([0.5; 3])).unwrap();
    let scene = occluder_scene(g, 1.0, vec![ball]);
    let v = |t| {
        let mut v = view(
            Vec3::new(2.0, 3.0, 3.0),
            Vec3::ZERO,
            40.0,
            light_above(0.0),
            options(t, 512, 16, 16, 4),
            96,
            72,
        );
        v.light.position = Vec3::new(1.0, 4.0, 0.5);
        r.visibility(&scene, &v).unwrap()
    };
    let (hard, reference) = (v(Technique::Hard), v(Technique::Reference));
    let e = metrics::compare(&hard, &reference).unwrap();
    assert!(e.pixels > 1000);
    assert_eq!(e.max, 0.0, "hard and a zero-size reference differ: {e:?}");
    let shadowed = hard.vis.iter().filter(|&&x| x == 0.0).count();
    assert!(shadowed > 100, "only {shadowed} shadowed pixels");
}

#[test]
fn shadow_lies_where_the_geometry_puts_it_and_the_picture_is_not_blank() {
    let r = renderer();
    let g = r.gpu();
    let scene = occluder_scene(g, 1.0, vec![]);
    let light_pos = Vec3::new(2.0, 4.0, 1.0);
    // The ray from the light through the occluder's centre (0, 1, 0) meets the floor here.
    let t = light_pos.y / (light_pos.y - 1.0);
    let under = light_pos + (Vec3::new(0.0, 1.0, 0.0) - light_pos) * t;
    let far = Vec3::new(1.6, 0.0, 1.6);
    for technique in [
        Technique::Hard,
        Technique::Pcf,
        Technique::Pcss,
        Technique::Reference,
    ] {
        let mut v = view(
            Vec3::new(0.0, 5.0, 0.01),
            Vec3::ZERO,
            45.0,
            light_above(0.3),
            options(technique, 512, 16, 16, 4),
            96,
            72,
        );
        v.light.position = light_pos;
        let (vis, bufs) = r.visibility_buffers(&scene, &v).unwrap();
        let nearest = |q: Vec3| {
            (0..bufs.pos.len())
                .filter(|&i| bufs.pos[i][3] > 0.0 && bufs.pos[i][1].abs() < 1e-3)
                .min_by(|&a, &b| {
                    let d = |i: usize| (Vec3::from_slice(&bufs.pos[i][..3]) - q).length();
                    d(a).total_cmp(&d(b))
                })
                .unwrap()
        };
        let (iu, ifar) = (nearest(under), nearest(far));
        assert!(
            vis.vis[iu] < 0.05,
            "{technique:?}: the floor under the occluder has visibility {}",
            vis.vis[iu]
        );
        assert!(
            vis.vis[ifar] > 0.95,
            "{technique:?}: the open floor has visibility {}",
            vis.vis[ifar]
        );
        let img = r.render(&scene, &v).unwrap();
        let lum = |i: usize| {
            img.rgba[i * 4..i * 4 + 3]
                .iter()
                .map(|&c| c as u32)
                .sum::<u32>()
        };
        assert!(
            lum(iu) + 60 < lum(ifar),
            "{technique:?}: the shadowed floor ({}) is not darker than the open floor ({})",
            lum(iu),
            lum(ifar)
        );
        let distinct: std::collections::HashSet<&[u8]> = img.rgba.chunks(4).collect();
        assert!(
            distinct.len() > 20,
            "{technique:?}: only {} colours",
            distinct.len()
        );
        // One sample a pixel (what an adapter without multisampling gets): the same picture
        // but along edges.
        let one = single().render(&scene, &v).unwrap();
        let differ = (one.rgba.chunks(4).zip(img.rgba.chunks(4)))
            .filter(|(a, b)| a.iter().zip(*b).any(|(x, y)| x.abs_diff(*y) > 24))
            .count();
        assert!(
            differ * 20 < img.rgba.len() / 4,
            "{technique:?}: {differ} pixels differ between 1 and {} samples",
            r.msaa()
        );
    }
}

fn single() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| Renderer::with_samples(testing::gpu(), 1).unwrap())
}

#[test]
fn errors_fall_as_samples_rise() {
    let r = renderer();
    let scene = occluder_scene(r.gpu(), 0.5, vec![]);
    let reference = r
        .visibility(&scene, &edge_view(0.5, Technique::Reference, 1.0, 16))
        .unwrap();
    let mut last = f64::INFINITY;
    for filter in [2, 8, 32] {
        let v = r
            .visibility(&scene, &edge_view(0.5, Technique::Pcss, 1.0, filter))
            .unwrap();
        let e = metrics::compare(&v, &reference).unwrap();
        assert!(
            e.rmse < last,
            "pcss with {filter} filter taps: RMSE {} not below {last}",
            e.rmse
        );
        last = e.rmse;
    }
    assert!(last < 0.08, "pcss with 32 taps is off by RMSE {last}");
    let mut last = f64::INFINITY;
    for grid in [1, 2, 4] {
        let mut view = edge_view(0.5, Technique::Reference, 1.0, 16);
        view.shadows.reference_grid = grid;
        let e = metrics::compare(&r.visibility(&scene, &view).unwrap(), &reference).unwrap();
        assert!(
            e.mae < last,
            "reference of {grid}x{grid} maps: MAE {} not below {last}",
            e.mae
        );
        last = e.mae;
    }
    // A disc light: PCSS's Vogel taps against the reference's Vogel points.
    let disc = |t| {
        let mut v = edge_view(0.5, t, 1.0, 32);
        v.light.shape = LightShape::Disc;
        r.visibility(&scene, &v).unwrap()
    };
    let e = metrics::compare(&disc(Technique::Pcss), &disc(Technique::Reference)).unwrap();
    assert!(
        e.rmse < 0.03,
        "pcss under a disc light is off by RMSE {}",
        e.rmse
    );
}

#[test]
fn visibility_kernel_matches_its_cpu_twin() {
    let r = renderer();
    let g = r.gpu();
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(24);
    let mut extra = Vec::new();
    for _ in 0..4 {
        let c = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(0.2..1.2),
            rng.random_range(-1.0..1.0),
        );
        let s = mesh::shapes::icosphere(rng.random_range(0.1..0.4), 2)
            .transformed(Mat4::from_translation(c));
        extra.push(Drawable::from_mesh(g, &s, Material::plain([0.5; 3])).unwrap());
    }
    let scene = occluder_scene(g, 0.8, extra);
    // 83 x 61: not multiples of the kernel's 8 x 8 workgroup.
    for technique in [Technique::Hard, Technique::Pcf, Technique::Pcss] {
        let mut v = view(
            Vec3::new(2.5, 3.0, 2.0),
            Vec3::ZERO,
            45.0,
            light_above(0.5),
            options(technique, 256, 12, 20, 4),
            83,
            61,
        );
        v.light.position = Vec3::new(0.7, 4.0, -0.4);
        let (vis, b) = r.visibility_buffers(&scene, &v).unwrap();
        let map = twin::Map {
            depth: &b.map,
            side: 256,
        };
        let (mut off, mut n) = (0usize, 0usize);
        for (i, p) in b.pos.iter().enumerate() {
            if p[3] <= 0.0 {
                assert_eq!(vis.vis[i], 1.0);
                continue;
            }
            let px = Vec2::new((i % 83) as f32 + 0.5, (i / 83) as f32 + 0.5);
            let want = twin::visibility(
                &b.frame,
                &map,
                Vec3::from_slice(&p[..3]),
                Vec3::from_slice(&b.nrm[i][..3]),
                px,
            );
            n += 1;
            // A tap on a texel's edge may round either way; one tap of a filter is 1/20.
            if (vis.vis[i] - want).abs() > 0.051 {
                off += 1;
            }
        }
        assert!(n > 2000, "{n} pixels");
        assert!(
            off * 200 <= n,
            "{technique:?}: {off} of {n} pixels differ from the twin"
        );
    }
}

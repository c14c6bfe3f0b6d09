//! The renderer on the adapter the layer picks (lavapipe in CI): the GPU sphere tracer against
//! its CPU twin, the conservative guarantee, error against iterations, sphere tracing against
//! linear search at grazing angles, the stone demo against the reference, and bad inputs.

mod common;

use distmap::render::{
    Camera, DEFAULT_ITERATIONS, Frame, Method, Metrics, ReferenceHits, Relief, Renderer, Scene,
    Settings, compare, refine_cpu, sphere_cpu, sweep,
};
use distmap::{BakeOptions, HeightMap, Pattern, bake_cpu};
use gpgpu_core::testing::gpu;

const W: u32 = 128;
const H: u32 = 96;

fn scene(p: Pattern, side: usize, conservative: bool, wrap: bool) -> Scene {
    let height = HeightMap::pattern(p, side, side).unwrap();
    let opts = BakeOptions {
        conservative,
        wrap,
        ..Default::default()
    };
    let map = bake_cpu(&height, &opts).unwrap().map;
    Scene::new(height, map).unwrap()
}

fn settings(method: Method, n: u32, view: f64) -> Settings {
    let cam = Camera::view(view, W as f64 / H as f64, 1.0).unwrap();
    Settings::new(method, n, W, H, cam)
}

struct Truth {
    hits: ReferenceHits,
    frame: Frame,
}

fn truth(r: &mut Renderer, s: &Settings) -> Truth {
    let hits = r.reference(s).unwrap();
    let frame = r.render_reference(s, &hits).unwrap();
    Truth { hits, frame }
}

fn measure(r: &mut Renderer, t: &Truth, s: &Settings) -> Metrics {
    let f = r.render(s).unwrap();
    compare(&f, &t.hits, &t.frame)
}

/// GPU against CPU hit points over the pixels both see on the quad: (median, 99th percentile).
fn twin_distances(r: &mut Renderer, s: &Settings) -> (f64, f64) {
    let f = r.render(s).unwrap();
    let cpu = sphere_cpu(r.map(), &r.rays(s).unwrap(), s.iterations, s.epsilon);
    let mut d: Vec<f64> = Vec::new();
    for (g, c) in f.hits.iter().zip(&cpu) {
        // Pixels on the quad's very border may fall either side of it in f32 and f64.
        if g[3] >= 0.0 && c[3] >= 0.0 {
            d.push(
                ((g[0] as f64 - c[0]).powi(2)
                    + (g[1] as f64 - c[1]).powi(2)
                    + (g[2] as f64 - c[2]).powi(2))
                .sqrt(),
            );
        }
    }
    let on = f.hits.iter().filter(|h| h[3] >= 0.0).count();
    assert!(
        d.len() + d.len() / 50 >= on,
        "quad coverage differs: {} of {on}",
        d.len()
    );
    assert!(d.len() > 1000, "only {} pixels on the quad", d.len());
    d.sort_by(f64::total_cmp);
    (d[d.len() / 2], d[(d.len() - 1) * 99 / 100])
}

#[test]
fn gpu_sphere_tracer_matches_its_cpu_twin() {
    for (p, wrap, cons) in [(Pattern::Bumps, true, true), (Pattern::Text, false, false)] {
        let mut r = Renderer::new(gpu(), &scene(p, 64, cons, wrap)).unwrap();
        for view in [0.0, 45.0, 80.0] {
            for n in [2u32, 16] {
                // Filtered by hand the GPU does the twin's arithmetic in f32: only a ray that
                // stops (its step under epsilon) one iteration apart differs, by that step.
                let mut s = settings(Method::Sphere, n, view);
                s.manual_filter = true;
                let (med, p99) = twin_distances(&mut r, &s);
                eprintln!(
                    "{p:?} view {view}, {n} iterations, manual: median {med:.1e} p99 {p99:.1e}"
                );
                assert!(
                    med < 1e-4 && p99 < 5e-3,
                    "{p:?} {view} {n} manual: {med} {p99}"
                );
                // The sampler's fixed-point weights (8 fractional bits on lavapipe) move each
                // step a little; rays creeping along the surface may stop further apart.
                s.manual_filter = false;
                let (med, p99) = twin_distances(&mut r, &s);
                eprintln!(
                    "{p:?} view {view}, {n} iterations, sampler: median {med:.1e} p99 {p99:.1e}"
                );
                assert!(
                    med < 0.1 && p99 < 1.0,
                    "{p:?} {view} {n} sampler: {med} {p99}"
                );
            }
        }
    }
}

#[test]
fn gpu_sphere_bisect_matches_its_cpu_twin() {
    for (p, wrap, cons) in [
        (Pattern::Cobbles, true, true),
        (Pattern::Text, false, false),
    ] {
        let mut r = Renderer::new(gpu(), &scene(p, 64, cons, wrap)).unwrap();
        let g = r.map().geometry;
        for view in [0.0, 45.0, 80.0] {
            for n in [3u32, 16] {
                let mut s = settings(Method::SphereBisect, n, view);
                s.manual_filter = true;
                let f = r.render(&s).unwrap();
                let rays = r.rays(&s).unwrap();
                let (steps, bin) = Method::SphereBisect.steps(n);
                let traced = sphere_cpu(r.map(), &rays, steps, s.epsilon);
                let relief = Relief::new(r.height(), g.slab_depth() as f64, g.wrap);
                let cpu = refine_cpu(&relief, &rays, &traced, bin);
                let mut d: Vec<f64> = f
                    .hits
                    .iter()
                    .zip(&cpu)
                    .filter(|(g, c)| g[3] >= 0.0 && c[3] >= 0.0)
                    .map(|(g, c)| {
                        (0..3)
                            .map(|k| (g[k] as f64 - c[k]).powi(2))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .collect();
                assert!(d.len() > 1000, "{p:?} {view} {n}: {} pixels", d.len());
                d.sort_by(f64::total_cmp);
                let med = d[d.len() / 2];
                // f32 against f64 (and heights stored as R16 where the adapter cannot filter
                // f32): where a probe or a midpoint lies within rounding of the surface the two
                // may bracket different halves, off by up to one final bracket. A probe steps at
                // most the longer of the shortest step and a share of the longest ray's path.
                let (min_step, probes) = distmap::render::REFINE;
                let longest = (0..rays.width * rays.height)
                    .filter_map(|i| rays.entry(i % rays.width, i / rays.width))
                    .map(|(p0, v)| -p0[2] / v[2])
                    .fold(0.0, f64::max);
                let probe = min_step.max(longest / f64::from(probes));
                let bracket = probe / f64::from(1u32 << bin);
                // At a sharp edge (the text's strokes) a probe within rounding of the surface
                // may also send the two to different sides of it, and the next probe past it:
                // a few pixels then differ by whole texels.
                let off = d.iter().filter(|&&x| x > bracket).count() as f64 / d.len() as f64;
                eprintln!(
                    "{p:?} view {view}, {n} iterations: median {med:.1e}, {:.2}% off by more than {bracket:.3}",
                    off * 100.0
                );
                assert!(med < 1e-3 && off <= 0.02, "{p:?} {view} {n}: {med} {off}");
            }
        }
    }
}

#[test]
fn bisection_moves_sphere_hits_onto_the_bilinear_surface() {
    // Sphere tracing on a conservative map stops short of the distance map's voxel staircase,
    // itself up to half a texel off the surface the reference meets (more beside cliffs); the
    // bisection's finish lands on the surface.
    for (p, wrap) in [(Pattern::Cobbles, true), (Pattern::Bumps, true)] {
        let mut r = Renderer::new(gpu(), &scene(p, 64, true, wrap)).unwrap();
        for view in [0.0, 45.0, 80.0] {
            let t = truth(&mut r, &settings(Method::Sphere, 1, view));
            let ms = measure(&mut r, &t, &settings(Method::Sphere, 24, view));
            let mb = measure(&mut r, &t, &settings(Method::SphereBisect, 24, view));
            eprintln!(
                "{p:?} view {view}, 24 iterations: sphere {:.3} texels ({:.1}% > 0.5), sphere-bisect {:.3} ({:.1}%), {:.1} samples, {:.3} deepest",
                ms.mean_hit_error,
                ms.bad_share * 100.0,
                mb.mean_hit_error,
                mb.bad_share * 100.0,
                mb.mean_samples,
                mb.max_deeper
            );
            // At grazing angles a conservative trace stalls tens of texels short; the probes
            // then cover the rest of the ray in longer steps, less precisely.
            let gain = if view < 60.0 { 0.2 } else { 0.1 };
            assert!(
                mb.mean_hit_error < gain * ms.mean_hit_error,
                "{p:?} {view}: {mb:?} against {ms:?}"
            );
            assert!(mb.bad_share <= ms.bad_share, "{p:?} {view}: {mb:?} {ms:?}");
            assert!(mb.psnr >= ms.psnr, "{p:?} {view}: {mb:?} {ms:?}");
        }
    }
}

/// How far past the reference a conservative trace may end, along the ray and in depth, texel
/// widths: the distance map is that of the voxelised relief (distances between voxel centres),
/// whose walls stand up to a texel from the bilinear surface's and whose top up to half a slice
/// under it.
const VOXEL_SLACK: f64 = 2.0;

#[test]
fn conservative_sphere_tracing_never_ends_below_the_surface() {
    let mut plain_worst = 0.0f64;
    for (p, wrap) in [
        (Pattern::Bumps, true),
        (Pattern::Text, false),
        (Pattern::Cobbles, true),
    ] {
        let mut rc = Renderer::new(gpu(), &scene(p, 64, true, wrap)).unwrap();
        let mut rp = Renderer::new(gpu(), &scene(p, 64, false, wrap)).unwrap();
        for view in [0.0, 45.0, 80.0] {
            let s = settings(Method::Sphere, 64, view);
            let t = truth(&mut rc, &s);
            let mc = measure(&mut rc, &t, &s);
            let mp = measure(&mut rp, &t, &s);
            eprintln!(
                "{p:?} view {view}: deepest beyond the reference: conservative {:.3}, plain {:.3}; deeper in z: conservative {:.3}, plain {:.3}",
                mc.max_beyond, mp.max_beyond, mc.max_deeper, mp.max_deeper
            );
            assert!(mc.pixels > 1000);
            assert!(
                mc.max_beyond <= VOXEL_SLACK && mc.max_deeper <= VOXEL_SLACK,
                "{p:?} {view}: a conservative trace ended {} texels past the surface, {} deeper",
                mc.max_beyond,
                mc.max_deeper
            );
            plain_worst = plain_worst.max(mp.max_beyond);
        }
    }
    // The chapter's plain map overestimates between voxel centres and does go through: the
    // bound above is one that can fail.
    assert!(plain_worst > 2.0 * VOXEL_SLACK, "plain maps: {plain_worst}");
}

#[test]
fn error_falls_as_iterations_rise() {
    for cons in [false, true] {
        let mut r = Renderer::new(gpu(), &scene(Pattern::Cobbles, 64, cons, true)).unwrap();
        for view in [0.0, 45.0, 80.0] {
            let t = truth(&mut r, &settings(Method::Sphere, 1, view));
            for m in [
                Method::Sphere,
                Method::SphereBisect,
                Method::Linear,
                Method::Relief,
                Method::Pom,
                Method::Cone,
            ] {
                let errs: Vec<f64> = [1u32, 4, 16, 64]
                    .iter()
                    .map(|&n| measure(&mut r, &t, &settings(m, n, view)).mean_hit_error)
                    .collect();
                eprintln!("{m} view {view} conservative {cons}: {errs:.3?}");
                if cons || !matches!(m, Method::Sphere | Method::SphereBisect) {
                    for w in errs.windows(2) {
                        assert!(w[1] <= w[0] * 1.02, "{m} {view} {cons}: {errs:?}");
                    }
                    assert!(errs[3] < 0.6 * errs[0], "{m} {view} {cons}: {errs:?}");
                } else if m == Method::Sphere {
                    // The plain map overestimates, so more steps can carry a ray further under
                    // the surface: its error falls, then may rise a little.
                    assert!(errs[2] < 0.5 * errs[0], "{m} {view}: {errs:?}");
                } else {
                    // The same, from a first iteration the bisection already brings near the
                    // surface (0.07 texel head-on): the error at 16 stays under that at 1.
                    assert!(errs[2] < errs[0], "{m} {view}: {errs:?}");
                }
            }
        }
    }
}

#[test]
fn sphere_tracing_beats_linear_search_on_text_at_grazing_angles() {
    // The chapter's map (not conservative): a conservative one stops about a slice short and
    // loses to linear search once both have 32 samples.
    let mut r = Renderer::new(gpu(), &scene(Pattern::Text, 128, false, false)).unwrap();
    let t = truth(&mut r, &settings(Method::Sphere, 1, 80.0));
    for n in [2u32, 4, 8, 16, 32, 64] {
        let ms = measure(&mut r, &t, &settings(Method::Sphere, n, 80.0));
        let ml = measure(&mut r, &t, &settings(Method::Linear, n, 80.0));
        eprintln!(
            "{n} iterations: sphere {:.3} texels ({:.1}% off by > 0.5), linear {:.3} ({:.1}%)",
            ms.mean_hit_error,
            ms.bad_share * 100.0,
            ml.mean_hit_error,
            ml.bad_share * 100.0
        );
        assert!(ms.mean_hit_error < ml.mean_hit_error, "{n}: {ms:?} {ml:?}");
        assert!(ms.bad_share < ml.bad_share, "{n}: {ms:?} {ml:?}");
    }
}

#[test]
fn cone_maps_hold_for_the_bilinear_surface_everywhere_in_a_texel() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    for (p, wrap) in [
        (Pattern::Text, false),
        (Pattern::Cobbles, true),
        (Pattern::Steps, false),
    ] {
        let h = HeightMap::pattern(p, 48, 40).unwrap();
        let cones = distmap::render::cone::bake_cones(&h, 16.0, wrap);
        let relief = distmap::render::Relief::new(&h, 16.0, wrap);
        let mut tight = 0.0f64;
        for _ in 0..20_000 {
            let (i, j) = (rng.random_range(0..48usize), rng.random_range(0..40usize));
            let q = [
                i as f64 + rng.random::<f64>(),
                j as f64 + rng.random::<f64>(),
            ];
            let r = [rng.random_range(-4.0..52.0), rng.random_range(-4.0..44.0)];
            let (c, top) = (cones.ratio[j * 48 + i] as f64, cones.top[j * 48 + i] as f64);
            let d = ((r[0] - q[0]).powi(2) + (r[1] - q[1]).powi(2)).sqrt();
            // The surface at r stays under the cone of apex (q, top) and ratio c.
            let over = relief.at(r[0], r[1]) - (top + d / c);
            assert!(
                over <= 1e-9,
                "{p:?}: texel ({i},{j}) q {q:?} r {r:?}: {over} over the cone"
            );
            tight = tight.max(over);
        }
        // The cones are not trivially narrow: most texels step on.
        let wide = cones.ratio.iter().filter(|&&c| c > 0.1).count();
        assert!(
            wide * 2 > cones.ratio.len(),
            "{p:?}: {wide} of {}",
            cones.ratio.len()
        );
    }
}

#[test]
fn relaxed_cones_open_at_the_foot_of_a_cliff_and_close_over_a_bump() {
    use distmap::render::cone::{CONE_MAX, bake_cones, bake_relaxed_cones};
    // Flat ground with a plateau on the right (x >= 64) and one narrow spike at (8, 20), more
    // than the bake's radius from the texels tested near the other.
    let h = HeightMap::from_fn(80, 40, |x, y| {
        if x >= 64 || (x, y) == (8, 20) {
            0.5
        } else {
            0.0
        }
    })
    .unwrap();
    let relaxed = bake_relaxed_cones(&h, 16.0, false);
    let conservative = bake_cones(&h, 16.0, false);
    let at = |m: &distmap::render::cone::ConeMap, x: usize, y: usize| m.ratio[y * 80 + x];
    // At the cliff's foot (texel 63, where the bilinear face starts) a ray from above meets the
    // relief once and stays in it: the relaxed cone is as wide as any, with its apex on the
    // ground; the conservative one starts at the cliff's top, under which a ray creeps.
    assert_eq!(at(&relaxed, 63, 5), CONE_MAX);
    assert_eq!(relaxed.top[5 * 80 + 63], 0.0);
    assert_eq!(conservative.top[5 * 80 + 63], 8.0);
    // A texel further out, rays shallower than the line to the cliff's edge (8 up over 2
    // across) would come out of the face again: the cone stops there.
    assert!(
        (at(&relaxed, 62, 5) - 0.25).abs() < 1e-3,
        "{}",
        at(&relaxed, 62, 5)
    );
    // Past the spike a ray can go in and out of it: 3 texels from a spike 8 texels high, the
    // cone's ratio is at most 3/8.
    let c = at(&relaxed, 11, 20);
    assert!((c - 3.0 / 8.0).abs() < 1e-3, "{c}");
    // On the plateau nothing rises: the widest cone, its apex on the top.
    assert_eq!(at(&relaxed, 72, 30), CONE_MAX);
    assert_eq!(relaxed.top[30 * 80 + 72], 8.0);
}

#[test]
fn rays_down_a_relaxed_cone_enter_the_relief_once() {
    // The defining property, checked with a march ten times finer than the bake's samples:
    // rays through the apex inside the cone, once in the relief, stay in it down to the apex.
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    for p in [Pattern::Cobbles, Pattern::Bumps] {
        let h = HeightMap::pattern(p, 48, 48).unwrap();
        let cones = distmap::render::cone::bake_relaxed_cones(&h, 16.0, true);
        let relief = distmap::render::Relief::new(&h, 16.0, true);
        let (mut bad, tries) = (0, 4000);
        for _ in 0..tries {
            let (i, j) = (rng.random_range(0..48usize), rng.random_range(0..48usize));
            let (c, apex) = (cones.ratio[j * 48 + i] as f64, cones.top[j * 48 + i] as f64);
            let a = rng.random::<f64>() * std::f64::consts::TAU;
            // Slope (rise per texel across) at least 1 / c: inside the cone.
            let k = (1.0 / c) * (1.0 + rng.random::<f64>());
            let (cx, cy) = (i as f64 + 0.5, j as f64 + 0.5);
            let mut inside = false;
            let mut entries = 0;
            let mut r = distmap::render::cone::CONE_RADIUS as f64;
            while r > 0.05 {
                let z = apex + k * r;
                let now = relief.at(cx + r * a.cos(), cy + r * a.sin()) > z;
                if now && !inside {
                    entries += 1;
                }
                inside = now;
                r -= 0.05;
            }
            if entries > 1 {
                bad += 1;
            }
        }
        eprintln!("{p:?}: {bad} of {tries} rays enter twice");
        // Relief between the bake's samples (half a texel apart, 64 azimuths) can be missed.
        assert!(bad * 100 <= tries, "{p:?}: {bad} of {tries}");
    }
}

#[test]
fn relaxed_cone_stepping_beats_conservative_cones() {
    let mut r = Renderer::new(gpu(), &scene(Pattern::Cobbles, 64, false, true)).unwrap();
    for view in [0.0, 45.0, 80.0] {
        let s = settings(Method::Cone, 16, view);
        let t = truth(&mut r, &s);
        let mc = measure(&mut r, &t, &s);
        let mr = measure(&mut r, &t, &settings(Method::RelaxedCone, 16, view));
        eprintln!(
            "cobbles, view {view}, 16 iterations: cone {:.3} texels ({:.1}%), relaxed {:.3} ({:.1}%)",
            mc.mean_hit_error,
            mc.bad_share * 100.0,
            mr.mean_hit_error,
            mr.bad_share * 100.0
        );
        assert!(
            mr.mean_hit_error < 0.5 * mc.mean_hit_error,
            "{view}: {mr:?} {mc:?}"
        );
        assert!(mr.bad_share < mc.bad_share, "{view}: {mr:?} {mc:?}");
    }
}

#[test]
fn cone_stepping_converges_on_smooth_relief() {
    let mut r = Renderer::new(gpu(), &scene(Pattern::Cobbles, 64, false, true)).unwrap();
    for view in [0.0, 45.0] {
        let s = settings(Method::Cone, 64, view);
        let t = truth(&mut r, &s);
        let m = measure(&mut r, &t, &s);
        eprintln!("cone, cobbles, view {view}, 64 iterations: {m:?}");
        // Misses only where a ray clips a dome by less than its half-texel checked step.
        assert!(
            m.mean_hit_error < 0.1 && m.bad_share < 0.01,
            "{view}: {m:?}"
        );
    }
}

#[test]
fn sphere_tracing_stops_early_where_it_can() {
    // A pixel does not pay for iterations it does not need: head-on most rays converge well
    // before 64 steps.
    let mut r = Renderer::new(gpu(), &scene(Pattern::Bumps, 64, false, true)).unwrap();
    let f = r.render(&settings(Method::Sphere, 64, 0.0)).unwrap();
    let mean = f.mean_samples();
    eprintln!("mean samples at 64 iterations, head-on: {mean:.1}");
    assert!(mean < 32.0, "{mean}");
    let mut s = settings(Method::Sphere, 64, 0.0);
    s.epsilon = 0.0;
    assert!(r.render(&s).unwrap().mean_samples() > mean);
}

#[test]
fn fewest_iterations_reach_the_target() {
    let mut r = Renderer::new(gpu(), &scene(Pattern::Bumps, 64, false, true)).unwrap();
    let s = settings(Method::Pom, 1, 45.0);
    let t = truth(&mut r, &s);
    let (n, m) = r
        .fewest_iterations(&s, &t.hits, &t.frame, 0.1, 256)
        .unwrap()
        .expect("POM reaches 0.1 texel");
    assert!(m.mean_hit_error <= 0.1);
    let below = measure(&mut r, &t, &settings(Method::Pom, n - 1, 45.0));
    assert!(below.mean_hit_error > 0.1, "{n}: {below:?}");
    // Bump mapping never gets there.
    let b = settings(Method::Bump, 1, 45.0);
    assert!(
        r.fewest_iterations(&b, &t.hits, &t.frame, 0.1, 8)
            .unwrap()
            .is_none()
    );
}

#[test]
fn shadows_darken_the_far_side_of_the_relief() {
    let mut r = Renderer::new(gpu(), &scene(Pattern::Text, 64, false, false)).unwrap();
    let mut s = settings(Method::Sphere, 32, 0.0);
    s.light = [1.0, 0.0, 0.5];
    let lit = r.render(&s).unwrap();
    s.shadows = true;
    let shadowed = r.render(&s).unwrap();
    let sum = |f: &Frame| f.rgba.iter().map(|&c| c as u64).sum::<u64>();
    assert!(sum(&shadowed) < sum(&lit));
    // The reference agrees on most pixels.
    let t = truth(&mut r, &s);
    let m = compare(&shadowed, &t.hits, &t.frame);
    eprintln!("shadowed sphere against reference: {m:?}");
    assert!(m.psnr > 20.0, "{m:?}");
}

/// The stone demo's maps, baked on the GPU as the chapter's defaults (256x256x16, the plain
/// map, wrapping), with its colour and normal maps; `None` where the demo's maps are skipped.
fn stone_demo(test: &str) -> Option<Renderer> {
    let files = ["stone-height.png", "stone-color.png", "stone-normal.png"];
    let dir = common::demo_data(test, &files)?;
    let height = HeightMap::load(&dir.join(files[0])).unwrap();
    let opts = BakeOptions {
        wrap: true,
        ..Default::default()
    };
    let map = distmap::Baker::new(gpu())
        .unwrap()
        .bake(&height, &opts)
        .unwrap()
        .map;
    let scene = Scene::new(height, map)
        .unwrap()
        .with_color(distmap::render::load_image(&dir.join(files[1])).unwrap())
        .with_normal(distmap::render::load_image(&dir.join(files[2])).unwrap());
    Some(Renderer::new(gpu(), &scene).unwrap())
}

#[test]
fn stone_demo_at_the_chapter_defaults_matches_the_reference() {
    let Some(mut r) = stone_demo("stone_demo_at_the_chapter_defaults_matches_the_reference") else {
        return;
    };
    // The chapter's defaults: 256x256x16, 16 iterations, the plain map; PSNR over the quad.
    for view in [0.0, 45.0, 80.0] {
        let s = settings(Method::Sphere, 16, view);
        let t = truth(&mut r, &s);
        let m = measure(&mut r, &t, &s);
        eprintln!("stone view {view}: {m:?}");
        assert!(m.psnr >= STONE_PSNR, "stone {view}: {m:?}");
    }
}

/// The least PSNR, dB, of the stone demo's render against its reference render over the quad
/// (128x96 pixels, trilinear colour and normal maps) at every view; the README has the figures
/// measured.
const STONE_PSNR: f64 = 30.0;

#[test]
fn stone_demo_with_shadows_has_no_terracing_with_the_default_method() {
    let Some(mut r) =
        stone_demo("stone_demo_with_shadows_has_no_terracing_with_the_default_method")
    else {
        return;
    };
    // The case: the stone demo at 45 degrees with self-shadowing. Plain sphere tracing
    // starts its shadow rays on the distance map's voxel staircase, which draws terraces of
    // shadow across the smooth slopes; the default finishes both traces on the bilinear surface.
    let mut s = settings(Method::DEFAULT, DEFAULT_ITERATIONS, 45.0);
    s.shadows = true;
    let t = truth(&mut r, &s);
    let default = measure(&mut r, &t, &s);
    let mut plain = s.clone();
    plain.method = Method::Sphere;
    let plain = measure(&mut r, &t, &plain);
    let said = format!("{}: {default:?}\nsphere: {plain:?}", Method::DEFAULT);
    assert!(default.psnr >= STONE_SHADOWED_PSNR, "{said}");
    assert!(default.psnr > plain.psnr + 6.0, "{said}");
}

/// The least PSNR, dB, of the stone demo's shadowed render with the default method against the
/// shadowed reference at 45 degrees, 128x96 pixels: a few dB under what lavapipe gives, far
/// over what plain sphere tracing's terraces allow.
const STONE_SHADOWED_PSNR: f64 = 27.0;

#[test]
fn the_default_method_is_on_the_pareto_front_and_shadows_without_terracing() {
    // Smooth domes: sphere tracing's hits settle on the voxel staircase, whose terraces its
    // shadow traces draw across every slope (as on the stone demo's).
    let mut r = Renderer::new(gpu(), &scene(Pattern::Bumps, 64, false, true)).unwrap();
    let opts = sweep::SweepOptions {
        width: W,
        height: H,
        methods: Method::TRACED.to_vec(),
        iterations: vec![DEFAULT_ITERATIONS],
        views: vec![45.0],
        reps: 1,
        shadows: true,
    };
    let rows = sweep::sweep(&mut r, &opts, |_| {}).unwrap();
    let all: Vec<&sweep::SweepRow> = rows.iter().collect();
    let front = sweep::pareto(&all);
    let at = |m: Method| rows.iter().position(|r| r.method == m).unwrap();
    let (d, sphere) = (at(Method::DEFAULT), at(Method::Sphere));
    let summary: Vec<String> = rows
        .iter()
        .map(|r| {
            format!(
                "{} {:.1} ms {:.4} texels {:.1} dB",
                r.method,
                r.time.median.as_secs_f64() * 1e3,
                r.metrics.mean_hit_error,
                r.metrics.psnr
            )
        })
        .collect();
    assert!(
        front.contains(&d),
        "{} is not on the front: {summary:?}",
        Method::DEFAULT
    );
    // On the front by error, not by speed: the lowest error of every method.
    for (i, row) in rows.iter().enumerate() {
        assert!(
            i == d || row.metrics.mean_hit_error > rows[d].metrics.mean_hit_error,
            "{summary:?}"
        );
    }
    // And on the front of time against PSNR, shadows included: no method that is not slower
    // matches the reference render better.
    for row in &rows {
        assert!(
            row.method == Method::DEFAULT
                || row.time.median > rows[d].time.median
                || row.metrics.psnr <= rows[d].metrics.psnr,
            "{} is no slower and closer to the reference: {summary:?}",
            row.method
        );
    }
    assert!(
        rows[d].metrics.psnr > rows[sphere].metrics.psnr + 3.0,
        "with shadows the default should beat plain sphere tracing's PSNR: {summary:?}"
    );
}

#[test]
fn sweep_writes_every_case() {
    let mut r = Renderer::new(gpu(), &scene(Pattern::Bumps, 32, true, true)).unwrap();
    let opts = sweep::SweepOptions {
        width: 48,
        height: 32,
        iterations: vec![1, 8],
        views: vec![0.0, 80.0],
        reps: 1,
        ..Default::default()
    };
    let rows = sweep::sweep(&mut r, &opts, |_| {}).unwrap();
    // The iterating methods at 2 counts, bump and parallax once, per view.
    let iterating = Method::TRACED.iter().filter(|m| m.iterates()).count();
    assert_eq!(iterating, 7);
    assert_eq!(rows.len(), 2 * (iterating * 2 + 2));
    let csv = sweep::csv(&rows);
    assert_eq!(csv.lines().count(), rows.len() + 1);
    let md = sweep::markdown(&rows, "# t");
    assert!(md.contains("grazing (80 degrees)") && md.contains("| sphere | 8 |"));
    assert!(md.contains("| sphere-bisect | 8 |"), "{md}");
    assert!(md.contains("| relaxed-cone | 8 |"), "{md}");
}

#[test]
fn bad_inputs_are_errors() {
    let a = HeightMap::pattern(Pattern::Bumps, 32, 32).unwrap();
    let b = HeightMap::pattern(Pattern::Bumps, 32, 16).unwrap();
    let map = bake_cpu(&b, &BakeOptions::default()).unwrap().map;
    let e = Scene::new(a, map).unwrap_err().to_string();
    assert!(e.contains("32x16x16") && e.contains("32x32"), "{e}");
    for bad in ["cones", "spheer", ""] {
        assert!(bad.parse::<Method>().is_err());
    }
    let mut r = Renderer::new(gpu(), &scene(Pattern::Bumps, 16, true, true)).unwrap();
    let mut s = settings(Method::Sphere, 0, 0.0);
    assert!(r.render(&s).unwrap_err().to_string().contains("iterations"));
    s.iterations = 100_000;
    assert!(r.render(&s).is_err());
    s.iterations = 4;
    s.width = 0;
    assert!(r.render(&s).unwrap_err().to_string().contains("width"));
    assert!(Camera::parse("0.5,0.5,-1,0.5,0.5,0").is_err());
    assert!(Camera::parse("1,2,3").is_err());
    assert!(Camera::view_angle("sideways").is_err());
}

#[test]
fn the_benchmark_entry_point_times_frames() {
    let t = distmap::render::time_builtin(gpu(), Method::Sphere, 16, 64, 48, 45.0, 2).unwrap();
    assert_eq!(t.reps, 2);
    assert!(
        t.min <= t.median && t.median > std::time::Duration::ZERO,
        "{t:?}"
    );
}

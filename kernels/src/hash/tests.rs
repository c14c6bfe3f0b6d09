//! The spatial hash grid on the GPU against its twin, and neighbour pairs found through the
//! include against a brute-force search.

use rand::Rng;

use super::*;
use gpgpu_core::{Binding, Buffer, KernelSpec, Value};

use crate::sort::{Sorter, Tuning};
use crate::testutil::{gpu, rng};

fn gl() -> bool {
    gpu().info().backend.eq_ignore_ascii_case("gl")
}

/// A kernel of one's own that lists every point's neighbours within r through the include.
const NEIGHBORS: &str = "
#include \"kernels/hash/neighbors.wgsl\"
struct Args { r2: f32, cap: u32 }
@group(0) @binding(0) var<uniform> grid: HashGrid;
@group(0) @binding(1) var<storage, read> hash_ranges: array<vec2<u32>>;
@group(0) @binding(2) var<storage, read> sorted: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> order: array<u32>;
@group(0) @binding(4) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> found: array<u32>;
@group(0) @binding(6) var<storage, read_write> count: array<u32>;
@group(0) @binding(7) var<uniform> args: Args;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= grid.n {
        return;
    }
    let p = points[i].xyz;
    let c = hash_cell_coord(grid, p);
    var m = 0u;
    for (var k = 0u; k < 27u; k++) {
        let r = hash_neighbor_range(grid, c, k);
        for (var j = r.x; j < r.y; j++) {
            let d = p - sorted[j].xyz;
            if order[j] != i && d.x * d.x + d.y * d.y + d.z * d.z <= args.r2 {
                if m < args.cap {
                    found[i * args.cap + m] = order[j];
                }
                m += 1u;
            }
        }
    }
    count[i] = m;
}
";

const CAP: usize = 512;

/// Builds the grid on the GPU, checks it against the twin, lists the neighbours through the
/// include and checks them against the brute-force search (pairs within a rounding of r may
/// go either way: GPU and CPU may round the squared distance differently).
fn check(what: &str, b: &GridBuilder, points: &[[f32; 4]], spec: &GridSpec, r: f32) {
    let g = gpu();
    let n = points.len();
    let ctx = format!("{what}: n={n} {spec:?} r={r}");
    let pb = Buffer::from_slice(g, points).unwrap();
    let plan = b.plan(&pb, spec).unwrap();
    if n == 0 {
        let mut rec = g.recorder();
        plan.record(&mut rec).unwrap();
        rec.run().unwrap();
        assert_eq!(plan.read().unwrap(), cpu::build(points, spec), "{ctx}");
        return;
    }
    let k = g
        .kernel(&KernelSpec::new("neighbors.wgsl", NEIGHBORS, "main").lib(&crate::SHADERS))
        .unwrap();
    let found = Buffer::<u32>::zeroed(g, (n * CAP).max(1)).unwrap();
    let count = Buffer::<u32>::zeroed(g, n.max(1)).unwrap();
    let args = [("r2", Value::F32(r * r)), ("cap", Value::U32(CAP as u32))];
    let bind = k
        .bind(&[
            plan.params().binding(),
            plan.ranges().binding(),
            plan.sorted().binding(),
            plan.order().binding(),
            pb.binding(),
            found.binding(),
            count.binding(),
            Binding::Args(&args),
        ])
        .unwrap();
    let mut rec = g.recorder();
    plan.record(&mut rec).unwrap();
    rec.dispatch_1d(&k, &[&bind], n as u64).unwrap();
    rec.run().unwrap();

    let got = plan.read().unwrap();
    let twin = cpu::build(points, spec);
    assert_eq!(got.cells, twin.cells, "{ctx}: cells");
    assert_eq!(got.order, twin.order, "{ctx}: order");
    assert!(got.ranges == twin.ranges, "{ctx}: ranges");
    assert!(got.sorted == twin.sorted, "{ctx}: sorted points");

    let found = found.read_blocking().unwrap();
    let count = count.read_blocking().unwrap();
    let brute = cpu::brute_force(points, r);
    let near = |i: usize, j: u32| {
        (cpu::dist2(points[i], points[j as usize]) - r * r).abs() <= 1e-5 * r * r
    };
    let mut pairs = 0;
    for i in 0..n {
        let c = count[i] as usize;
        assert!(
            c <= CAP,
            "{ctx}: point {i} has {c} neighbours, past the test's capacity"
        );
        let mut gi = found[i * CAP..i * CAP + c].to_vec();
        gi.sort_unstable();
        assert!(
            gi.windows(2).all(|w| w[0] != w[1]),
            "{ctx}: point {i}: a neighbour visited twice: {gi:?}"
        );
        let strip = |v: &[u32]| {
            v.iter()
                .copied()
                .filter(|&j| !near(i, j))
                .collect::<Vec<_>>()
        };
        assert_eq!(
            strip(&gi),
            strip(&brute[i]),
            "{ctx}: neighbours of point {i}"
        );
        let twin_n = cpu::neighbors(&twin, spec, points, i, r);
        assert_eq!(
            strip(&twin_n),
            strip(&brute[i]),
            "{ctx}: twin's neighbours of point {i}"
        );
        pairs += c;
    }
    assert!(
        n < 2 || pairs > 0,
        "{ctx}: no pairs at all: the test tests nothing"
    );
}

fn random_points(n: usize, lo: [f32; 3], size: f32, rg: &mut impl Rng) -> Vec<[f32; 4]> {
    (0..n)
        .map(|i| {
            [
                lo[0] + rg.random::<f32>() * size,
                lo[1] + rg.random::<f32>() * size,
                lo[2] + rg.random::<f32>() * size,
                i as f32,
            ]
        })
        .collect()
}

/// The specs a point set is checked with: a dense grid on its bounds, hashed grids with the
/// origin at its corner and at zero, and a small hashed table (many shared entries).
fn specs(points: &[[f32; 4]], cell: f32) -> Vec<GridSpec> {
    let (lo, hi) = GridSpec::bounds(points).unwrap_or(([0.0; 3], [0.0; 3]));
    vec![
        GridSpec::dense_bounds(lo, hi, cell),
        GridSpec::hashed(lo, cell, points.len()),
        GridSpec::hashed([0.0; 3], cell, points.len()),
        GridSpec::hashed_table(lo, cell, 64),
    ]
}

fn builders() -> Vec<(String, GridBuilder)> {
    let g = gpu();
    let mut v = Vec::new();
    for lookback in [0, 1] {
        let t = Tuning::parse(&format!("lookback={lookback}")).unwrap();
        v.push((
            format!("lookback={lookback}"),
            GridBuilder::with_sorter(Sorter::with_tuning(g, t).unwrap()).unwrap(),
        ));
    }
    v
}

#[test]
fn random_points_find_the_brute_force_pairs() {
    let mut rg = rng(1);
    let n = if gl() { 800 } else { 3000 };
    let pts = random_points(n, [0.0; 3], 8.0, &mut rg);
    for (name, b) in builders() {
        for spec in specs(&pts, 0.5) {
            check(&name, &b, &pts, &spec, 0.5);
        }
        // r below the cell size, and a grid whose bounds the points pass (border cells take
        // them).
        check(
            &name,
            &b,
            &pts,
            &GridSpec::dense_bounds([0.0; 3], [8.0; 3], 0.7),
            0.45,
        );
        check(
            &name,
            &b,
            &pts,
            &GridSpec::dense_bounds([2.0; 3], [5.0; 3], 0.5),
            0.5,
        );
    }
}

#[test]
fn clustered_border_and_far_points_find_the_brute_force_pairs() {
    let mut rg = rng(2);
    let b = GridBuilder::new(gpu()).unwrap();
    // All in one cell: every point neighbours every other.
    let one = random_points(300, [2.05; 3], 0.2, &mut rg);
    for spec in specs(&one, 0.5) {
        check("one cell", &b, &one, &spec, 0.5);
    }
    // On the cell borders: a lattice at the cell size (neighbours at exactly r), and points on
    // cell corners and faces; the arithmetic is exact, so the pairs at r must all be found.
    let mut lattice: Vec<[f32; 4]> = (0..512)
        .map(|i| {
            let c = |k: usize| (k % 8) as f32 * 0.5;
            [c(i), c(i / 8), c(i / 64), 0.0]
        })
        .collect();
    lattice.extend((0..200).map(|_| {
        let mut c = || rg.random_range(0..16) as f32 * 0.25;
        [c(), c(), c(), 0.0]
    }));
    for spec in specs(&lattice, 0.5) {
        check("border", &b, &lattice, &spec, 0.5);
    }
    // Far from the origin: a power-of-two cell keeps the coordinates exact even with the origin
    // at zero; the others are near the points' corner.
    let far: Vec<[f32; 4]> = random_points(1500, [0.0; 3], 6.0, &mut rg)
        .into_iter()
        .map(|p| [p[0] + 1e4, p[1] - 2e4, p[2] + 3e4, p[3]])
        .collect();
    for spec in specs(&far, 0.25) {
        check("far", &b, &far, &spec, 0.25);
    }
    // No points, one point.
    for pts in [vec![], vec![[1.0, 2.0, 3.0, 4.0]]] {
        check("tiny", &b, &pts, &GridSpec::hashed([0.0; 3], 1.0, 1), 1.0);
        check(
            "tiny",
            &b,
            &pts,
            &GridSpec::dense([0.0; 3], 1.0, [2, 2, 2]),
            1.0,
        );
    }
}

#[test]
fn the_sort_compares_only_the_cells_bits() {
    let g = gpu();
    let b = GridBuilder::new(g).unwrap();
    let pts = random_points(1000, [0.0; 3], 4.0, &mut rng(3));
    let pb = Buffer::from_slice(g, &pts).unwrap();
    // 2^12 entries: 12 bits, two passes; 2^20: three.
    let small = b
        .plan(&pb, &GridSpec::hashed_table([0.0; 3], 0.5, 4096))
        .unwrap();
    assert_eq!(small.sort_plan().passes(), 2);
    let dense = b
        .plan(&pb, &GridSpec::dense([0.0; 3], 0.5, [128, 128, 64]))
        .unwrap();
    assert_eq!(dense.sort_plan().passes(), 3);
}

#[test]
fn bad_grids_are_errors() {
    let g = gpu();
    let b = GridBuilder::new(g).unwrap();
    let pb = Buffer::from_slice(g, &[[0.0f32; 4]]).unwrap();
    for spec in [
        GridSpec::dense([0.0; 3], 0.0, [1, 1, 1]),
        GridSpec::dense([0.0; 3], f32::NAN, [1, 1, 1]),
        GridSpec::dense([0.0; 3], 1.0, [0, 1, 1]),
        GridSpec::dense([f32::INFINITY, 0.0, 0.0], 1.0, [1, 1, 1]),
        GridSpec::dense([0.0; 3], 1.0, [1 << 12, 1 << 12, 1 << 12]),
    ] {
        let e = b.plan(&pb, &spec).unwrap_err();
        assert!(e.to_string().contains("hash grid"), "{spec:?}: {e}");
    }
    assert_eq!(GridSpec::hashed([0.0; 3], 1.0, 1000).entries(), 2048);
    assert_eq!(GridSpec::hashed_table([0.0; 3], 1.0, 100).entries(), 128);
    assert_eq!(
        GridSpec::dense_bounds([0.0; 3], [1.0, 2.0, 0.0], 0.5).layout,
        Layout::Dense { dims: [3, 5, 1] }
    );
}

//! Every kernel the GPU solver can build, validated by naga without a GPU: each WGSL module
//! under every set of constants and defines a solver configuration gives it, with the host
//! twins of its structs checked against the WGSL ones, and every file of the library covered.

use std::collections::{BTreeMap, HashSet};
use std::sync::Mutex;

use cloth::gpu::{KernelConfig, SelfPlan};
use cloth::model::flags;
use cloth::{SHADERS, SolverMethod, Tuning};
use gpgpu_core::{KernelSpec, validate};

/// Tells specs apart by what they compile to.
fn key(s: &KernelSpec<'_>) -> String {
    format!("{} {} {:?} {:?}", s.label, s.entry, s.defines, s.constants)
}

/// What validating a set of configurations found.
#[derive(Default)]
struct Found {
    /// `label entry` of every spec validated, with how many distinct specs it had.
    entries: BTreeMap<String, usize>,
    /// The files the validated specs pulled in.
    files: HashSet<String>,
}

/// Validates every distinct spec of `configs` that `keep` keeps, on every core (a spec is
/// validated once, however many configurations build it).
fn validate_configs(
    configs: &[KernelConfig],
    keep: impl Fn(&KernelSpec<'_>) -> bool + Sync,
) -> Found {
    let seen = Mutex::new(HashSet::new());
    let found = Mutex::new(Found::default());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for t in 0..threads {
            let (seen, found, keep) = (&seen, &found, &keep);
            s.spawn(move || {
                for cfg in configs.iter().skip(t).step_by(threads) {
                    cfg.for_each_spec(|spec| {
                        if !keep(spec) || !seen.lock().unwrap().insert(key(spec)) {
                            return Ok(());
                        }
                        let files = validate::spec(spec).map_err(|e| {
                            gpgpu_core::Error::invalid(format!("{} under {cfg:?}: {e}", key(spec)))
                        })?;
                        let mut f = found.lock().unwrap();
                        *f.entries
                            .entry(format!("{} {}", spec.label, spec.entry))
                            .or_default() += 1;
                        f.files.extend(files);
                        Ok(())
                    })
                    .unwrap_or_else(|e| panic!("{e}"));
                }
            });
        }
    });
    found.into_inner().unwrap()
}

#[test]
fn every_kernel_of_every_configuration_validates() {
    // Everything the constants depend on: the method, whether the fused pass constrains (one
    // iteration or more), the buffer roles a frame ends in (up to four substeps give every
    // one) and the eight feature flags, in every combination.
    let mut configs = Vec::new();
    for method in [SolverMethod::Jacobi, SolverMethod::Colored] {
        for substeps in 1..=4 {
            for iterations in 1..=3 {
                for flags in 0..=u8::MAX as u32 {
                    configs.push(KernelConfig {
                        method,
                        substeps,
                        iterations,
                        flags,
                        tuning: Tuning::default(),
                        selfcol: SelfPlan::default(),
                        worlds: false,
                    });
                }
                // Self-collision adds its own module's passes (the step module's switches do
                // not read it, so its step specs are among those above).
                for flags in [
                    flags::STRETCH_LIMIT,
                    flags::STRETCH_LIMIT | flags::COLLIDERS,
                ] {
                    configs.push(KernelConfig {
                        method,
                        substeps,
                        iterations,
                        flags: flags | flags::SELF_COLLISION,
                        tuning: Tuning::default(),
                        selfcol: SelfPlan {
                            iterations,
                            rebuild: 2,
                        },
                        worlds: false,
                    });
                }
            }
        }
    }
    // Several worlds read their parameters per world, another path of every step kernel: the
    // flags a batch may have (no tearing, turbulence or self-collision), each method.
    // And mesh colliders compile their field's sampling in, with colliders on.
    let mut other: Vec<KernelConfig> = configs
        .iter()
        .filter(|c| c.flags & (flags::TEARING | flags::TURBULENCE) == 0 && c.substeps == 1)
        .map(|c| KernelConfig { worlds: true, ..*c })
        .collect();
    other.extend(
        (configs.iter())
            .filter(|c| c.flags & flags::COLLIDERS != 0 && c.substeps == 1)
            .flat_map(|c| {
                [
                    flags::MESH_COLLIDERS,
                    flags::TURNING,
                    flags::MESH_COLLIDERS | flags::TURNING,
                ]
                .map(|f| KernelConfig {
                    flags: c.flags | f,
                    ..*c
                })
            }),
    );
    let more = validate_configs(&other, |_| true);
    for entry in [
        "integrate",
        "integrate_jacobi",
        "jacobi",
        "colored",
        "end_frame",
    ] {
        assert!(
            more.entries[&format!("cloth/step.wgsl {entry}")] > 0,
            "{entry}"
        );
    }
    for entry in ["save", "metrics_partial"] {
        assert!(
            more.entries[&format!("cloth/frame.wgsl {entry}")] > 2,
            "{entry}"
        );
    }
    let found = validate_configs(&configs, |_| true);
    let step = |entry: &str| found.entries[&format!("cloth/step.wgsl {entry}")];
    // Every entry point is built, under every combination of the switches it reads.
    for entry in [
        "integrate",
        "split_counts",
        "jacobi",
        "colored",
        "tear_mark",
        "tear_apply",
    ] {
        assert_eq!(step(entry), 128, "{entry}");
    }
    // Only with wind, stretch limit, or tethers or colliders (where they are not fused).
    assert_eq!(step("wind_cells"), 64);
    assert_eq!(step("stretch_clamp"), 64);
    assert_eq!(step("constrain"), 96);
    // Fused with the constraints or not, where it can be.
    assert_eq!(step("integrate_jacobi"), 128 + 48);
    // Each switch setting with every end layout of the buffers (a coloured frame can leave
    // them in place, making no end_frame pass at all).
    assert!(step("end_frame") > 128 * 3, "{}", step("end_frame"));
    for entry in ["save", "metrics_partial", "metrics_final"] {
        assert_eq!(found.entries[&format!("cloth/frame.wgsl {entry}")], 2);
    }
    assert_eq!(found.entries["cloth/gate.wgsl gate"], 1);
    for entry in [
        "self_clamp",
        "self_bin",
        "self_collide",
        "self_collide_friction",
    ] {
        assert_eq!(found.entries[&format!("cloth/selfcol.wgsl {entry}")], 1);
    }
    // The mesh cloth's module: every entry point, with the host twins of its structs.
    let mut files = found.files;
    let mut mesh_entries = Vec::new();
    cloth::mesh::gpu::for_each_spec(|spec| {
        files.extend(
            validate::spec(spec)
                .map_err(|e| cloth::Error::InvalidArgument(format!("{}: {e}", key(spec))))?,
        );
        mesh_entries.push(spec.entry.to_string());
        Ok(())
    })
    .unwrap();
    assert_eq!(mesh_entries, cloth::mesh::gpu::ENTRIES);
    validate::coverage(&SHADERS, &files).unwrap();
}

#[test]
fn every_tile_validates() {
    // The tile enters the step module as the TILE_W and TILE_H defines, and only the fused
    // pass reads them (the other entry points are the same module, validated above with the
    // default tile). Every width the knobs accept with the default height and the other way
    // round, and a grid of both, with every switch on and the fused pass constraining or not.
    let d = Tuning::default();
    let mut tiles: Vec<(u32, u32)> = (1..=64)
        .flat_map(|v| [(v, d.tile_h), (d.tile_w, v)])
        .collect();
    let grid = [1, 2, 3, 4, 5, 7, 8, 12, 16, 24, 32, 48, 64];
    tiles.extend(grid.iter().flat_map(|&w| grid.iter().map(move |&h| (w, h))));
    let all = u8::MAX as u32 & !flags::STRETCH_LIMIT;
    let configs: Vec<KernelConfig> = tiles
        .iter()
        .flat_map(|&(tile_w, tile_h)| {
            [1, 2].map(|iterations| KernelConfig {
                method: SolverMethod::Jacobi,
                substeps: 1,
                iterations,
                flags: all,
                tuning: Tuning { tile_w, tile_h },
                selfcol: SelfPlan::default(),
                worlds: false,
            })
        })
        .collect();
    let found = validate_configs(&configs, |s| s.entry == "integrate_jacobi");
    let distinct: HashSet<_> = tiles.iter().collect();
    assert_eq!(
        found.entries["cloth/step.wgsl integrate_jacobi"],
        2 * distinct.len()
    );
}

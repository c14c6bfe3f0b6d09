//! Every WGSL file of the crate, under every set of constants the code uses, validated by naga
//! (no GPU needed): the specs come from the same functions the kernels are built with, and
//! every file of the library must be pulled in by at least one of them.

use std::collections::HashSet;

use gpgpu_core::{KernelSpec, Result, validate};
use kernels::edt::{Grid, JfaVariant, Method, Options};
use kernels::{edt, hash, histogram, reduce, scan, segmented, sort, stencil};

fn check(
    covered: &mut HashSet<String>,
    count: &mut usize,
) -> impl FnMut(&KernelSpec<'_>) -> Result<()> {
    move |spec| {
        let files = validate::spec(spec).map_err(|e| {
            gpgpu_core::Error::invalid(format!(
                "{} ({}), constants {:?}, defines {:?}: {e}",
                spec.label, spec.entry, spec.constants, spec.defines
            ))
        })?;
        covered.extend(files);
        *count += 1;
        Ok(())
    }
}

#[test]
fn every_kernel_validates_under_every_set_of_constants_and_covers_every_file() {
    let mut covered = HashSet::new();
    let mut n = 0;
    for subgroups in [false, true] {
        for items in [1, 4, 7, 32] {
            let t = reduce::Tuning {
                items,
                ..Default::default()
            };
            reduce::for_each_spec(subgroups, t, check(&mut covered, &mut n)).unwrap();
        }
        for items in [1, 4, 8, 32] {
            for window in [1, 8] {
                let t = scan::Tuning {
                    items,
                    window,
                    ..Default::default()
                };
                scan::for_each_spec(subgroups, t, check(&mut covered, &mut n)).unwrap();
            }
        }
    }
    stencil::for_each_spec(check(&mut covered, &mut n)).unwrap();
    segmented::for_each_spec(check(&mut covered, &mut n)).unwrap();
    hash::for_each_spec(check(&mut covered, &mut n)).unwrap();
    for words in [1, 4096, 8192] {
        histogram::for_each_spec(words, check(&mut covered, &mut n)).unwrap();
    }
    for subgroup_min in [None, Some(4), Some(8), Some(32), Some(128)] {
        for items in [1, 3, 8, 15, 32] {
            sort::for_each_spec(subgroup_min, items, check(&mut covered, &mut n)).unwrap();
        }
    }

    let grids = [
        Grid::new2(64, 48),
        Grid::new2(63, 50),
        Grid::new2(100, 1),
        Grid::new3(16, 12, 8),
        Grid::new3(2048, 4, 2),
    ];
    let methods = [
        Method::Exact,
        Method::Jfa(JfaVariant::Jfa),
        Method::Jfa(JfaVariant::JfaPlus1),
        Method::Jfa(JfaVariant::JfaPlus2),
        Method::Jfa(JfaVariant::OnePlusJfa),
    ];
    let options = [
        Options::default(),
        Options {
            sampling: [1.0, 2.5, 0.5],
            ..Default::default()
        },
        Options {
            wrap: [true, false, true],
            signed: true,
            ..Default::default()
        },
        Options {
            max_distance: Some(3.0),
            ..Default::default()
        },
    ];
    let tunings = [
        edt::Tuning::default(),
        edt::Tuning::parse("global=1,parallel=0,quads=0,brute=0").unwrap(),
        edt::Tuning::parse("band=16,brute2d=9,jfa_wgx=64,jfa_rows_span=0,jfa_back=0").unwrap(),
    ];
    for t in &tunings {
        for shared in [16384, 49152] {
            for g in grids {
                for m in methods {
                    for o in &options {
                        edt::for_each_spec(t, shared, g, m, o, check(&mut covered, &mut n))
                            .unwrap();
                    }
                }
            }
        }
    }

    // The records a user's kernel reads after a primitive, through the library's includes.
    let users = [
        "@group(0) @binding(0) var<storage, read> r: ReduceRecord;
         @group(0) @binding(1) var<storage, read_write> out: array<f32>;
         @compute @workgroup_size(1) fn main() {
             out[0] = reduce_value_f32(r) + f32(reduce_value_u32(r)) + f32(reduce_value_i32(r))
                 + reduce_value_compensated(r).y + f32(reduce_index(r) + reduce_count(r));
         }",
        "@group(0) @binding(0) var<storage, read> t: ScanTotals;
         @group(0) @binding(1) var<storage, read_write> out: array<f32>;
         @compute @workgroup_size(1) fn main() {
             out[0] = scan_total_f32(t) + f32(scan_total_u32(t)) + f32(scan_total_i32(t))
                 + f32(compaction_count(t));
         }",
    ];
    for src in users {
        check(&mut covered, &mut n)(
            &KernelSpec::new("user.wgsl", src, "main")
                .lib(&kernels::SHADERS)
                .includes(&["kernels/reduce/result.wgsl", "kernels/scan/result.wgsl"]),
        )
        .unwrap();
    }

    assert!(n > 500, "only {n} specs validated");
    validate::coverage(&kernels::SHADERS, &covered).unwrap();
}

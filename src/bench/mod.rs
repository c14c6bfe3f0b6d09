//! Measurement code shared by `gpgpu bench` and the criterion benches: one module per kernel
//! family, the timing harness, statistics, and the report.
//!
//! A family is a name in [`FAMILIES`], a plan (cases from the mode or `--sizes`), a size check
//! that runs before anything is measured, a unit count for the progress bar, and its rows. A new
//! family is one module and one arm in each of [`check_sizes`], [`units`] and [`run`].

pub mod bake;
pub mod cloth;
pub mod edt;
pub mod harness;
pub mod jfa;
pub mod kernels;
pub mod layer;
pub mod overhead;
pub mod render;
pub mod report;
pub mod sort;
pub mod stats;

use gpgpu_core::Gpu;
use indicatif::ProgressBar;

pub use harness::{Mode, Settings};
pub use report::{Context, Report, Row};
pub use stats::Stats;

type BoxResult<T> = Result<T, Box<dyn std::error::Error>>;

/// A kernel family of `gpgpu bench`.
#[derive(Debug, Clone, Copy)]
pub struct Family {
    /// Its name for `--only`.
    pub name: &'static str,
    /// What one value of `--sizes` means for it.
    pub size_unit: &'static str,
}

/// Every family, in the order they run.
pub const FAMILIES: &[Family] = &[
    Family {
        name: "core",
        size_unit: "f32 elements uploaded and downloaded (the dispatch rows are fixed costs)",
    },
    Family {
        name: "reduce",
        size_unit: "elements",
    },
    Family {
        name: "scan",
        size_unit: "elements",
    },
    Family {
        name: "sort",
        size_unit: "keys (values for the histogram, points for the hash build)",
    },
    Family {
        name: "stencil",
        size_unit: "grid side (side x side cells)",
    },
    Family {
        name: "edt",
        size_unit: "side of a square 2D mask, 0.1% seeds",
    },
    Family {
        name: "jfa",
        size_unit: "side of a square 2D mask, 0.1% seeds",
    },
    Family {
        name: "bake",
        size_unit: "side of a square cobbles height map, depth 16",
    },
    Family {
        name: "render",
        size_unit: "image width (height 4/5 of it), the built-in map at 45 degrees",
    },
    Family {
        name: "cloth",
        size_unit: "particles a side of the drape scene",
    },
];

/// The family called `name`, or an error listing the known ones.
pub fn family(name: &str) -> Result<&'static Family, String> {
    FAMILIES.iter().find(|f| f.name == name).ok_or_else(|| {
        let names: Vec<&str> = FAMILIES.iter().map(|f| f.name).collect();
        format!("unknown bench family {name:?}; known: {}", names.join(", "))
    })
}

/// Bytes of host memory one element of a size costs family `name` at its peak, and bytes of
/// GPU memory. Rough lower bounds of what the cases
/// hold at once (input, GPU result read back, CPU twin's result, oracle), to refuse a size
/// that cannot fit before it is allocated, not to predict use.
fn bytes_per_element(name: &str) -> (u64, u64) {
    match name {
        "core" => (8, 4),
        "reduce" => (16, 8),
        "scan" => (12, 12),
        "sort" => (48, 24),
        "stencil" => (36, 8),
        "edt" | "jfa" | "bake" => (32, 12),
        _ => (0, 0),
    }
}

/// Elements a size means for family `name` (the side is squared for 2D families, and times
/// the depth for bakes).
fn elements(name: &str, n: usize) -> u64 {
    let n = n as u64;
    match name {
        "stencil" | "edt" | "jfa" => n.saturating_mul(n),
        "bake" => n.saturating_mul(n).saturating_mul(bake::DEPTH as u64),
        _ => n,
    }
}

/// Available memory from /proc/meminfo, where there is one.
fn mem_available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses a size whose cases cannot fit in the memory available now.
fn check_memory(name: &str, gpu: &Gpu, n: usize) -> Result<(), String> {
    let Some(avail) = mem_available() else {
        return Ok(());
    };
    let (host, device) = bytes_per_element(name);
    // Software and integrated adapters keep their buffers in host memory.
    let t = &gpu.info().device_type;
    let shared = t.contains("CPU") || t.contains("integrated");
    let per = host + if shared { device } else { 0 };
    let need = elements(name, n).saturating_mul(per);
    if need > avail {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(format!(
            "{name}: a size of {n} needs about {:.1} GiB of memory, {:.1} GiB is available",
            gib(need),
            gib(avail)
        ));
    }
    Ok(())
}

/// Checks `--sizes` against what family `name` can run on `gpu`, before anything runs.
pub fn check_sizes(name: &str, gpu: &Gpu, s: &Settings) -> BoxResult<()> {
    let Some(sizes) = &s.sizes else {
        return Ok(());
    };
    for &n in sizes {
        match name {
            "core" => layer::check_size(gpu, n)?,
            "reduce" | "scan" | "stencil" => kernels::check_size(gpu, name, n)?,
            "sort" => sort::check_size(gpu, n)?,
            "edt" | "jfa" => edt::check_side(name, n)?,
            "bake" => bake::check_side(n)?,
            "render" => render::check_width(n)?,
            "cloth" => cloth::check_side(n)?,
            _ => return Err(family(name).err().unwrap_or_default().into()),
        }
        check_memory(name, gpu, n)?;
    }
    Ok(())
}

/// Units of work of family `name` for the progress bar.
pub fn units(name: &str, s: &Settings) -> u64 {
    match name {
        "core" => layer::units(s),
        "reduce" | "scan" | "stencil" => kernels::plan(name, s).len() as u64,
        "sort" => sort::units(s),
        "edt" => edt::units(s),
        "jfa" => jfa::units(s),
        "bake" => bake::units(s),
        "render" => render::units(s),
        "cloth" => cloth::units(s),
        _ => 0,
    }
}

/// Runs family `name`, advancing `pb` by its [`units`].
pub fn run(name: &str, gpu: &Gpu, s: &Settings, pb: &ProgressBar) -> BoxResult<Vec<Row>> {
    match name {
        "core" => layer::rows(gpu, s, pb),
        "reduce" | "scan" | "stencil" => {
            let mut rows = Vec::new();
            let mut copy = None;
            for (op, size) in kernels::plan(name, s) {
                pb.set_message(format!("{name} {}", kernels::case_name(op, size)));
                rows.push(kernels::row(gpu, name, op, size, s, &mut copy)?);
                pb.inc(1);
            }
            Ok(rows)
        }
        "sort" => {
            let mut rows = Vec::new();
            for (c, n, alg) in sort::plan(s) {
                let r = sort::row(gpu, c, n, alg, s)?;
                pb.set_message(format!("sort {}", r.case));
                rows.push(r);
                pb.inc(1);
            }
            Ok(rows)
        }
        "edt" => edt::rows(gpu, s, pb),
        "jfa" => jfa::rows(gpu, s, pb),
        "bake" => bake::rows(gpu, s, pb),
        "render" => render::rows(gpu, s, pb),
        "cloth" => cloth::rows(gpu, s, pb),
        _ => Err(family(name).err().unwrap_or_default().into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_counts_follow_the_size_units() {
        assert_eq!(elements("reduce", 1000), 1000);
        assert_eq!(elements("stencil", 100), 10_000);
        assert_eq!(elements("bake", 10), 1600);
        assert_eq!(elements("jfa", usize::MAX), u64::MAX);
        assert!(mem_available().is_none_or(|m| m > 0));
    }

    #[test]
    fn families_are_known_by_name() {
        assert!(family("jfa").is_ok());
        let e = family("nosuch").unwrap_err();
        assert!(e.contains("nosuch") && e.contains("reduce, scan"), "{e}");
        let s = Settings::new(Mode::Quick, None);
        for f in FAMILIES {
            assert!(units(f.name, &s) > 0, "{}", f.name);
        }
    }
}

//! A benchmark report: rows of CPU and GPU timings with errors, written as a terminal table,
//! Markdown, CSV and JSON, each naming the adapter, the CPU and the date.

use std::fmt::Write as _;
use std::path::Path;

use gpgpu_core::fsutil::{self, Overwrite};
use serde::Serialize;

use super::stats::Stats;

/// One measured case: a kernel family at one size.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Kernel family (core, reduce, scan, stencil, ...).
    pub family: String,
    /// What was run (say "sum-fast 2^20").
    pub case: String,
    /// The method or op without its size: one line of the plots joins a series' sizes.
    pub series: String,
    /// Problem size in elements (cells, voxels, particles).
    pub size: u64,
    /// The CPU twin's time, when it ran.
    pub cpu: Option<Stats>,
    /// Threads the CPU twin used.
    pub cpu_threads: usize,
    /// GPU time from timestamps (or wall time where the adapter has none; see `gpu_clock`).
    pub gpu: Option<Stats>,
    /// "timestamps" or "wall".
    pub gpu_clock: String,
    /// Host wall time of the GPU run, recording to result.
    pub gpu_wall: Option<Stats>,
    /// The GPU result's error against the exact or f64 oracle.
    pub error: Option<f64>,
    /// What `error` measures.
    pub error_kind: String,
    /// The CPU twin's error against the same oracle, where the twin is not the oracle itself.
    pub cpu_error: Option<f64>,
    /// Largest overestimate against the oracle (distance families, in voxels).
    pub max_over: Option<f64>,
    /// Largest underestimate against the oracle (distance families, in voxels).
    pub max_under: Option<f64>,
    /// Whether the row is a point of its family's error-against-time plot (approximate
    /// methods and the exact ones they trade against).
    pub error_plot: bool,
    /// Bytes the GPU case moves, for bandwidth.
    pub bytes: Option<u64>,
    /// Free text.
    pub note: String,
}

impl Row {
    /// A row with no timings yet; its series is the case's first word.
    pub fn new(family: &str, case: &str, size: u64) -> Self {
        Self {
            family: family.into(),
            case: case.into(),
            series: case.split_whitespace().next().unwrap_or("").into(),
            size,
            cpu: None,
            cpu_threads: 1,
            gpu: None,
            gpu_clock: String::new(),
            gpu_wall: None,
            error: None,
            error_kind: String::new(),
            cpu_error: None,
            max_over: None,
            max_under: None,
            error_plot: false,
            bytes: None,
            note: String::new(),
        }
    }
    /// CPU median over GPU median.
    pub fn speedup(&self) -> Option<f64> {
        match (&self.cpu, &self.gpu) {
            (Some(c), Some(g)) if g.median > 0.0 => Some(c.median / g.median),
            _ => None,
        }
    }
    /// GB/s the GPU case reached.
    pub fn gbps(&self) -> Option<f64> {
        match (self.bytes, &self.gpu) {
            (Some(b), Some(g)) if g.median > 0.0 => Some(b as f64 / g.median / 1e9),
            _ => None,
        }
    }
}

/// Where and when a report was measured.
#[derive(Debug, Clone, Serialize)]
pub struct Context {
    /// Adapter name.
    pub adapter: String,
    /// Driver and version.
    pub driver: String,
    /// Backend.
    pub backend: String,
    /// Adapter type (discrete, integrated, virtual, CPU).
    pub device_type: String,
    /// Whether GPU times come from timestamps (else from wall time).
    pub timestamps: bool,
    /// CPU model and logical core count.
    pub cpu: String,
    /// UTC date and time.
    pub date: String,
    /// The command line.
    pub command: String,
    /// How hard it measured: mode, warm-up runs, repetitions, the CPU budget.
    pub method: String,
    /// The kernels' tuning variables in effect (`GPGPU_EDT_TUNING`, `GPGPU_REDUCE_TUNING`,
    /// `GPGPU_SCAN_TUNING`, `GPGPU_CLOTH_TUNING`), or "defaults".
    pub tuning: String,
}

impl Context {
    /// The context of a run on `gpu` now with `settings`.
    pub fn of(gpu: &gpgpu_core::Gpu, settings: &super::Settings) -> Self {
        let info = gpu.info();
        Self {
            adapter: info.name.clone(),
            driver: format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
            backend: info.backend.clone(),
            device_type: info.device_type.clone(),
            timestamps: info.has_timestamps(),
            cpu: cpu_name(),
            date: utc_now(),
            command: std::env::args().collect::<Vec<_>>().join(" "),
            tuning: tuning_vars(),
            method: format!(
                "{} mode: GPU {} warm-up submits, then {} submits of one run each; CPU one \
                 warm-up run, then up to {} runs within {:.1} s",
                settings.mode,
                settings.warmup,
                settings.gpu_reps,
                settings.cpu_reps,
                settings.cpu_budget.as_secs_f64()
            ),
        }
    }

    /// One line: adapter (type, backend, driver), CPU, date.
    pub fn line(&self) -> String {
        format!(
            "adapter: {} ({}, {}, driver {}; GPU times from {}); CPU: {}; date: {}",
            self.adapter,
            self.device_type,
            self.backend,
            if self.driver.is_empty() {
                "unknown"
            } else {
                &self.driver
            },
            if self.timestamps {
                "timestamps"
            } else {
                "wall time"
            },
            self.cpu,
            self.date
        )
    }
}

/// A set of rows with their context.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Where and when.
    pub context: Context,
    /// The measurements.
    pub rows: Vec<Row>,
}

/// Seconds in s, ms or us, whichever reads best.
pub fn fmt_seconds(t: f64) -> String {
    if t >= 1.0 {
        format!("{t:.3} s")
    } else if t >= 1e-3 {
        format!("{:.3} ms", t * 1e3)
    } else {
        format!("{:.2} us", t * 1e6)
    }
}

fn fmt_time(s: Option<&Stats>) -> String {
    s.map_or_else(|| "-".into(), |s| fmt_seconds(s.median))
}

fn fmt_spread(s: Option<&Stats>) -> String {
    match s {
        Some(s) if s.median > 0.0 => format!(
            "{:.0}%..{:.0}% n={}",
            100.0 * s.min / s.median,
            100.0 * s.max / s.median,
            s.n
        ),
        _ => "-".into(),
    }
}

fn fmt_opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map(f).unwrap_or_else(|| "-".into())
}

/// Reads the CPU model from /proc/cpuinfo, where there is one.
pub fn cpu_name() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{model}, {cores} threads")
}

/// The tuning variables that are set and not empty, `NAME=value; ...`, or "defaults".
fn tuning_vars() -> String {
    let set: Vec<String> = [
        "GPGPU_EDT_TUNING",
        "GPGPU_REDUCE_TUNING",
        "GPGPU_SCAN_TUNING",
        "GPGPU_CLOTH_TUNING",
    ]
    .iter()
    .filter_map(|k| {
        std::env::var(k)
            .ok()
            .filter(|v| !v.trim().is_empty())
            .map(|v| format!("{k}={v}"))
    })
    .collect();
    if set.is_empty() {
        "defaults".into()
    } else {
        set.join("; ")
    }
}

/// The current UTC time as `YYYY-MM-DD HH:MM UTC`, without a date crate.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = (secs / 86_400) as i64;
    let (h, m) = ((secs % 86_400) / 3600, (secs % 3600) / 60);
    // Civil-from-days (proleptic Gregorian), after Howard Hinnant's algorithm.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let mo = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if mo <= 2 { 1 } else { 0 };
    format!("{y:04}-{mo:02}-{d:02} {h:02}:{m:02} UTC")
}

/// The widest line of the printed table and notes: they fit a 100-column terminal.
pub const TABLE_WIDTH: usize = 100;

/// Column heads of the printed table (the Markdown, CSV and JSON keep every column).
const PRINTED_HEAD: [&str; 7] = ["case", "size", "CPU", "GPU", "GPU wall", "speedup", "error"];

/// `text` broken at spaces into lines of at most `width` characters (a word longer than that
/// stands alone), the lines after the first indented by `indent`; every line ends in `\n`.
pub fn wrap(text: &str, width: usize, indent: &str) -> String {
    let mut out = String::new();
    let mut line = text[..text.len() - text.trim_start().len()].to_string();
    // Whether the line holds no word yet.
    let mut fresh = true;
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        if !fresh && line.chars().count() + 1 + word.chars().count() > width {
            out.push_str(line.trim_end());
            out.push('\n');
            line = indent.to_string();
            fresh = true;
        }
        if !fresh {
            line.push(' ');
        }
        line.push_str(word);
        fresh = false;
    }
    if !fresh {
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// Column heads of the Markdown table.
const HEAD: [&str; 16] = [
    "family",
    "case",
    "size",
    "CPU",
    "thr",
    "CPU spread",
    "GPU",
    "clock",
    "GPU wall",
    "GPU spread",
    "speedup",
    "GB/s",
    "error",
    "CPU error",
    "max over",
    "max under",
];

impl Report {
    /// The cells of one row, in [`HEAD`]'s order.
    fn cells(r: &Row) -> [String; 16] {
        let e = |v: f64| format!("{v:.2e}");
        [
            r.family.clone(),
            r.case.clone(),
            r.size.to_string(),
            fmt_time(r.cpu.as_ref()),
            if r.cpu.is_some() {
                r.cpu_threads.to_string()
            } else {
                "-".into()
            },
            fmt_spread(r.cpu.as_ref()),
            fmt_time(r.gpu.as_ref()),
            r.gpu_clock.clone(),
            fmt_time(r.gpu_wall.as_ref()),
            fmt_spread(r.gpu.as_ref()),
            fmt_opt(r.speedup(), |s| {
                if s >= 1.0 {
                    format!("{s:.1}x")
                } else {
                    format!("{s:.3}x")
                }
            }),
            fmt_opt(r.gbps(), |g| format!("{g:.1}")),
            fmt_opt(r.error, |v| format!("{} {}", e(v), r.error_kind)),
            fmt_opt(r.cpu_error, e),
            fmt_opt(r.max_over, |v| format!("{v:.3}")),
            fmt_opt(r.max_under, |v| format!("{v:.3}")),
        ]
    }

    /// The cells of one row of the printed table, in [`PRINTED_HEAD`]'s order (after the
    /// case, which [`Report::table`] fits to the width).
    fn printed_cells(r: &Row) -> [String; 6] {
        [
            r.size.to_string(),
            fmt_time(r.cpu.as_ref()),
            fmt_time(r.gpu.as_ref()),
            fmt_time(r.gpu_wall.as_ref()),
            fmt_opt(r.speedup(), |s| {
                if s >= 1.0 {
                    format!("{s:.1}x")
                } else {
                    format!("{s:.3}x")
                }
            }),
            fmt_opt(r.error, |v| format!("{v:.2e}")),
        ]
    }

    /// The rows as an aligned text table that fits [`TABLE_WIDTH`] columns: per family a line
    /// naming it and what its errors measure, then its rows with the case, size, CPU and GPU
    /// medians, the GPU's wall time, the speedup and the error. A case too long for the width
    /// is shortened with `…`. The other columns (threads, spreads, the GPU clock, GB/s, the
    /// CPU twin's error, largest over- and underestimates) are in the Markdown, CSV and JSON.
    pub fn table(&self) -> String {
        let cells: Vec<[String; 6]> = self.rows.iter().map(Self::printed_cells).collect();
        let mut w = PRINTED_HEAD.map(|h| h.chars().count());
        for c in &cells {
            for (i, v) in c.iter().enumerate() {
                w[i + 1] = w[i + 1].max(v.chars().count());
            }
        }
        // Rows are indented by two under their family's line; columns are two apart.
        let others: usize = w[1..].iter().sum::<usize>() + 2 * (PRINTED_HEAD.len() - 1);
        let longest = self
            .rows
            .iter()
            .map(|r| r.case.chars().count())
            .max()
            .unwrap_or(0)
            .max(w[0]);
        w[0] = longest.min(TABLE_WIDTH.saturating_sub(2 + others)).max(8);
        let fit = |c: &str| -> String {
            if c.chars().count() <= w[0] {
                c.to_string()
            } else {
                let mut t: String = c.chars().take(w[0] - 1).collect();
                t.push('…');
                t
            }
        };
        let mut out = String::new();
        let line = |first: String, rest: &[String], out: &mut String| {
            let mut s = format!("  {first:<width$}", width = w[0]);
            for (i, c) in rest.iter().enumerate() {
                let _ = write!(s, "  {c:<width$}", width = w[i + 1]);
            }
            let _ = writeln!(out, "{}", s.trim_end());
        };
        let head: Vec<String> = PRINTED_HEAD[1..].iter().map(|h| h.to_string()).collect();
        line(PRINTED_HEAD[0].to_string(), &head, &mut out);
        let mut k = 0;
        while k < self.rows.len() {
            let fam = &self.rows[k].family;
            let end = (k..self.rows.len())
                .find(|&j| &self.rows[j].family != fam)
                .unwrap_or(self.rows.len());
            // What the family's errors measure, each kind with the series it applies to.
            let mut kinds: Vec<(&str, Vec<&str>)> = Vec::new();
            for r in &self.rows[k..end] {
                if r.error.is_none() || r.error_kind.is_empty() {
                    continue;
                }
                match kinds.iter_mut().find(|(kind, _)| *kind == r.error_kind) {
                    Some((_, series)) => {
                        if !series.contains(&r.series.as_str()) {
                            series.push(&r.series);
                        }
                    }
                    None => kinds.push((&r.error_kind, vec![&r.series])),
                }
            }
            let title = if kinds.is_empty() {
                fam.to_string()
            } else {
                let ks: Vec<String> = kinds
                    .iter()
                    .map(|(kind, series)| format!("{kind} ({})", series.join(", ")))
                    .collect();
                format!("{fam}; error: {}", ks.join("; "))
            };
            out.push_str(&wrap(&title, TABLE_WIDTH, "    "));
            for (row, c) in self.rows[k..end].iter().zip(&cells[k..end]) {
                line(fit(&row.case), c, &mut out);
            }
            k = end;
        }
        out
    }

    /// The notes of the rows, one a paragraph, indented by two and wrapped to [`TABLE_WIDTH`].
    pub fn notes(&self) -> String {
        self.rows
            .iter()
            .filter(|r| !r.note.is_empty())
            .map(|r| {
                wrap(
                    &format!("  {} / {}: {}", r.family, r.case, r.note),
                    TABLE_WIDTH,
                    "      ",
                )
            })
            .collect()
    }

    /// Markdown: context, then one table, then the notes.
    pub fn markdown(&self) -> String {
        let c = &self.context;
        let mut s = format!(
            "# gpgpu bench\n\n- adapter: {} ({}, {}, driver {})\n- GPU times: {}\n- CPU: {}\n- date: {}\n- command: `{}`\n- method: {}\n- kernel tuning: {}\n\n",
            c.adapter,
            c.device_type,
            c.backend,
            c.driver,
            if c.timestamps {
                "GPU timestamps (wall time beside them)"
            } else {
                "wall time (the adapter has no timestamps)"
            },
            c.cpu,
            c.date,
            c.command,
            c.method,
            c.tuning
        );
        let _ = writeln!(s, "| {} |", HEAD.join(" | "));
        let align: Vec<&str> = HEAD
            .iter()
            .enumerate()
            .map(|(i, _)| if i < 2 { "---" } else { "---:" })
            .collect();
        let _ = writeln!(s, "|{}|", align.join("|"));
        for r in &self.rows {
            let _ = writeln!(s, "| {} |", Self::cells(r).join(" | "));
        }
        s.push_str(
            "\nTimes are medians; a spread is the fastest and slowest run as a share of the \
             median, with the run count. Speedup: CPU median over GPU median. Max over and \
             under: the largest over- and underestimate against the oracle, in voxels.\n",
        );
        let notes: Vec<&Row> = self.rows.iter().filter(|r| !r.note.is_empty()).collect();
        if !notes.is_empty() {
            s.push_str("\nNotes:\n\n");
            for r in notes {
                let _ = writeln!(s, "- {} / {}: {}", r.family, r.case, r.note);
            }
        }
        s
    }

    /// CSV with a header; times in seconds; every row names the adapter, CPU and date.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "family,case,series,size,cpu_median_s,cpu_min_s,cpu_max_s,cpu_reps,cpu_threads,gpu_median_s,gpu_min_s,gpu_max_s,gpu_reps,gpu_clock,gpu_wall_median_s,gpu_wall_min_s,gpu_wall_max_s,speedup,gbps,error,error_kind,cpu_error,max_over,max_under,adapter,driver,backend,cpu,date\n",
        );
        let o = |v: Option<f64>| v.map(|x| format!("{x:e}")).unwrap_or_default();
        let n = |v: Option<Stats>| v.map(|x| x.n.to_string()).unwrap_or_default();
        let c = |t: &str| t.replace(',', ";");
        let ctx = &self.context;
        for r in &self.rows {
            let cells = [
                c(&r.family),
                c(&r.case),
                c(&r.series),
                r.size.to_string(),
                o(r.cpu.map(|c| c.median)),
                o(r.cpu.map(|c| c.min)),
                o(r.cpu.map(|c| c.max)),
                n(r.cpu),
                r.cpu_threads.to_string(),
                o(r.gpu.map(|c| c.median)),
                o(r.gpu.map(|c| c.min)),
                o(r.gpu.map(|c| c.max)),
                n(r.gpu),
                c(&r.gpu_clock),
                o(r.gpu_wall.map(|c| c.median)),
                o(r.gpu_wall.map(|c| c.min)),
                o(r.gpu_wall.map(|c| c.max)),
                o(r.speedup()),
                o(r.gbps()),
                o(r.error),
                c(&r.error_kind),
                o(r.cpu_error),
                o(r.max_over),
                o(r.max_under),
                c(&ctx.adapter),
                c(&ctx.driver),
                c(&ctx.backend),
                c(&ctx.cpu),
                c(&ctx.date),
            ];
            let _ = writeln!(s, "{}", cells.join(","));
        }
        s
    }

    /// Writes bench.md, bench.csv and bench.json into `dir` (created if needed).
    pub fn write(&self, dir: &Path, overwrite: Overwrite) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let write =
            |name: &str, bytes: &[u8]| fsutil::write_atomic(&dir.join(name), bytes, overwrite);
        write("bench.md", self.markdown().as_bytes())?;
        write("bench.csv", self.csv().as_bytes())?;
        let json = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        write("bench.json", json.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> Report {
        let t = |m: f64| Stats {
            median: m,
            min: m * 0.5,
            max: m * 2.0,
            n: 3,
        };
        let mut a = Row::new("reduce", "sum-fast 2^20", 1 << 20);
        a.cpu = Some(t(4e-3));
        a.gpu = Some(t(1e-3));
        a.error = Some(1e-7);
        a.error_kind = "relative error, vs exact".into();
        let b = Row::new("core", "upload, 16 MiB", 1 << 22);
        Report {
            context: Context {
                adapter: "Some GPU, rev 2".into(),
                driver: "drv 1.0".into(),
                backend: "Vulkan".into(),
                device_type: "DiscreteGpu".into(),
                timestamps: true,
                cpu: "Some CPU, 8 threads".into(),
                date: "2026-12-12 10:00 UTC".into(),
                command: "gpgpu bench".into(),
                method: "Quick mode".into(),
                tuning: "GPGPU_REDUCE_TUNING=items=8".into(),
            },
            rows: vec![a, b],
        }
    }

    #[test]
    fn every_format_names_the_context_and_keeps_its_columns() {
        let r = report();
        assert_eq!(r.rows[0].speedup(), Some(4.0));
        assert_eq!(r.rows[1].speedup(), None);
        assert_eq!(r.rows[0].series, "sum-fast");
        let csv = r.csv();
        let lines: Vec<&str> = csv.lines().collect();
        let cols = lines[0].split(',').count();
        assert_eq!(lines.len(), 3);
        // Commas inside cells would shift the columns.
        assert!(lines.iter().all(|l| l.split(',').count() == cols), "{csv}");
        assert!(lines[1].contains("Some GPU; rev 2") && lines[1].contains("2026-12-12"));
        let md = r.markdown();
        for needle in [
            "Some GPU",
            "drv 1.0",
            "Vulkan",
            "Some CPU",
            "2026-12-12",
            "4.0x",
            "kernel tuning: GPGPU_REDUCE_TUNING=items=8",
        ] {
            assert!(md.contains(needle), "{needle} not in {md}");
        }
        assert!(
            md.contains("50%..200% n=3") && md.contains("1.00e-7"),
            "{md}"
        );
        let table = r.table();
        assert!(
            table.contains("1.00e-7") && table.contains("4.0x"),
            "{table}"
        );
        assert!(
            table.contains("reduce; error: relative error, vs exact (sum-fast)"),
            "{table}"
        );
    }

    #[test]
    fn the_printed_table_and_notes_fit_100_columns() {
        let mut r = report();
        let t = |m: f64| Stats {
            median: m,
            min: m * 0.01,
            max: m * 150.0,
            n: 1000,
        };
        // The widest cells a run makes: a long case, large sizes, times in every unit, a
        // speedup under one, long error kinds and notes.
        let mut long = Row::new(
            "cloth",
            "hang 24x24 at rest: asleep (GPU) vs awake (as CPU column), wall per frame, and more",
            1 << 40,
        );
        long.cpu = Some(t(123.456));
        long.gpu = Some(t(1.234e-5));
        long.gpu_wall = Some(t(0.5));
        long.cpu_threads = 128;
        long.error = Some(-1.5e-300);
        long.error_kind =
            "share of stored voxels differing from the exact bake, in a long phrase".into();
        long.cpu_error = Some(1e-3);
        long.max_over = Some(123.4);
        long.max_under = Some(5.0);
        long.bytes = Some(1 << 40);
        long.note = "a note that goes on and on, ".repeat(12);
        r.rows.push(long);
        let mut slow = Row::new("render", "sphere-bisect 1024 it 4096x3277", 4096 * 3277);
        slow.cpu = Some(t(3600.0));
        slow.gpu = Some(t(2e-3));
        slow.error = Some(0.5);
        slow.error_kind = "mean hit error; texel widths".into();
        r.rows.push(slow);
        r.context.adapter = "NVIDIA H100 80GB HBM3 with a long name, ".repeat(3);
        let printed = format!(
            "{}{}{}",
            wrap(&r.context.line(), TABLE_WIDTH, "  "),
            r.table(),
            r.notes()
        );
        for l in printed.lines() {
            assert!(
                l.chars().count() <= TABLE_WIDTH,
                "{} columns: {l}\n{printed}",
                l.chars().count()
            );
        }
        // The shortened case keeps its start; the CSV keeps all of it.
        assert!(printed.contains("hang 24x24 at rest: asleep"), "{printed}");
        assert!(r.csv().contains("wall per frame; and more"));
        assert!(printed.contains("on and on"), "{printed}");
    }

    #[test]
    fn wrap_breaks_at_spaces_and_indents() {
        assert_eq!(wrap("a bb ccc dddd", 6, "  "), "a bb\n  ccc\n  dddd\n");
        assert_eq!(wrap("  x y", 10, "    "), "  x y\n");
        assert_eq!(wrap("", 10, ""), "");
    }

    #[test]
    fn utc_date_is_well_formed() {
        let d = utc_now();
        assert_eq!(d.len(), "2026-12-12 06:42 UTC".len(), "{d}");
        let y: i32 = d[..4].parse().unwrap();
        assert!(y >= 2024);
    }
}

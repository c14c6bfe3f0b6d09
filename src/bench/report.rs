//! A benchmark report: rows of CPU and GPU timings with errors, written as a terminal table,
//! Markdown, CSV and JSON, each naming the adapter, the CPU and the date.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::stats::Stats;

/// One measured case: a kernel family at one size.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Kernel family (core, reduce, scan, stencil, ...).
    pub family: String,
    /// What was run (say "sum f32 accurate").
    pub case: String,
    /// Problem size in elements.
    pub size: u64,
    /// The CPU twin's time, when it ran.
    pub cpu: Option<Stats>,
    /// Threads the CPU twin used.
    pub cpu_threads: usize,
    /// GPU time from timestamps (or wall time where the adapter has none; see `gpu_clock`).
    pub gpu: Option<Stats>,
    /// "timestamps" or "wall".
    pub gpu_clock: String,
    /// Host wall time of the GPU run, submit to result.
    pub gpu_wall: Option<Stats>,
    /// Error against the exact or f64 oracle, when the case is approximate.
    pub error: Option<f64>,
    /// What `error` measures.
    pub error_kind: String,
    /// Bytes the GPU case moves, for bandwidth.
    pub bytes: Option<u64>,
    /// Free text.
    pub note: String,
}

impl Row {
    /// A row with no timings yet.
    pub fn new(family: &str, case: &str, size: u64) -> Self {
        Self {
            family: family.into(),
            case: case.into(),
            size,
            cpu: None,
            cpu_threads: 1,
            gpu: None,
            gpu_clock: String::new(),
            gpu_wall: None,
            error: None,
            error_kind: String::new(),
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
    /// CPU model and logical core count.
    pub cpu: String,
    /// UTC date and time.
    pub date: String,
    /// The command line.
    pub command: String,
}

/// A set of rows with their context.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Where and when.
    pub context: Context,
    /// The measurements.
    pub rows: Vec<Row>,
}

fn fmt_time(s: Option<&Stats>) -> String {
    match s {
        None => "-".into(),
        Some(s) if s.median >= 1.0 => format!("{:.3} s", s.median),
        Some(s) if s.median >= 1e-3 => format!("{:.3} ms", s.median * 1e3),
        Some(s) => format!("{:.2} us", s.median * 1e6),
    }
}

fn fmt_spread(s: Option<&Stats>) -> String {
    match s {
        Some(s) if s.median > 0.0 => format!(
            "{:.0}%..{:.0}%",
            100.0 * s.min / s.median,
            100.0 * s.max / s.median
        ),
        _ => "-".into(),
    }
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

impl Report {
    /// The rows as an aligned text table.
    pub fn table(&self) -> String {
        let head = [
            "family", "case", "size", "CPU", "thr", "GPU", "clock", "GPU wall", "spread",
            "speedup", "GB/s", "error",
        ];
        let rows: Vec<[String; 12]> = self
            .rows
            .iter()
            .map(|r| {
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
                    fmt_time(r.gpu.as_ref()),
                    r.gpu_clock.clone(),
                    fmt_time(r.gpu_wall.as_ref()),
                    fmt_spread(r.gpu.as_ref()),
                    r.speedup()
                        .map(|s| format!("{s:.1}x"))
                        .unwrap_or_else(|| "-".into()),
                    r.gbps()
                        .map(|g| format!("{g:.0}"))
                        .unwrap_or_else(|| "-".into()),
                    r.error
                        .map(|e| format!("{e:.2e} {}", r.error_kind))
                        .unwrap_or_else(|| "-".into()),
                ]
            })
            .collect();
        let mut w = head.map(|h| h.len());
        for r in &rows {
            for (i, c) in r.iter().enumerate() {
                w[i] = w[i].max(c.chars().count());
            }
        }
        let mut out = String::new();
        let line = |cells: Vec<String>, out: &mut String| {
            let s: Vec<String> = cells
                .iter()
                .enumerate()
                .map(|(i, c)| format!("{c:<width$}", width = w[i]))
                .collect();
            let _ = writeln!(out, "{}", s.join("  ").trim_end());
        };
        line(head.iter().map(|s| s.to_string()).collect(), &mut out);
        for r in rows {
            line(r.to_vec(), &mut out);
        }
        out
    }

    /// Markdown: context, then one table.
    pub fn markdown(&self) -> String {
        let c = &self.context;
        let mut s = format!(
            "# gpgpu bench\n\n- adapter: {} ({}, {})\n- CPU: {}\n- date: {}\n- command: `{}`\n\n",
            c.adapter, c.backend, c.driver, c.cpu, c.date, c.command
        );
        s.push_str("| family | case | size | CPU | threads | GPU | clock | GPU wall | spread (min..max) | speedup | GB/s | error |\n");
        s.push_str("|---|---|---:|---:|---:|---:|---|---:|---|---:|---:|---|\n");
        for r in &self.rows {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.family,
                r.case,
                r.size,
                fmt_time(r.cpu.as_ref()),
                if r.cpu.is_some() {
                    r.cpu_threads.to_string()
                } else {
                    "-".into()
                },
                fmt_time(r.gpu.as_ref()),
                r.gpu_clock,
                fmt_time(r.gpu_wall.as_ref()),
                fmt_spread(r.gpu.as_ref()),
                r.speedup()
                    .map(|s| format!("{s:.1}x"))
                    .unwrap_or_else(|| "-".into()),
                r.gbps()
                    .map(|g| format!("{g:.0}"))
                    .unwrap_or_else(|| "-".into()),
                r.error
                    .map(|e| format!("{e:.2e} {}", r.error_kind))
                    .unwrap_or_else(|| "-".into()),
            );
        }
        s
    }

    /// CSV with a header; times in seconds.
    pub fn csv(&self) -> String {
        let mut s = String::from(
            "family,case,size,cpu_median_s,cpu_min_s,cpu_max_s,cpu_threads,gpu_median_s,gpu_min_s,gpu_max_s,gpu_clock,gpu_wall_median_s,speedup,gbps,error,error_kind,adapter,date\n",
        );
        let o = |v: Option<f64>| v.map(|x| format!("{x:e}")).unwrap_or_default();
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.family,
                r.case.replace(',', ";"),
                r.size,
                o(r.cpu.map(|c| c.median)),
                o(r.cpu.map(|c| c.min)),
                o(r.cpu.map(|c| c.max)),
                r.cpu_threads,
                o(r.gpu.map(|c| c.median)),
                o(r.gpu.map(|c| c.min)),
                o(r.gpu.map(|c| c.max)),
                r.gpu_clock,
                o(r.gpu_wall.map(|c| c.median)),
                o(r.speedup()),
                o(r.gbps()),
                o(r.error),
                r.error_kind.replace(',', ";"),
                self.context.adapter.replace(',', ";"),
                self.context.date,
            );
        }
        s
    }

    /// Writes bench.md, bench.csv and bench.json into `dir` (created if needed).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        crate::fsutil::write_atomic(&dir.join("bench.md"), self.markdown().as_bytes())?;
        crate::fsutil::write_atomic(&dir.join("bench.csv"), self.csv().as_bytes())?;
        let json = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(&dir.join("bench.json"), json.as_bytes())?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_date_is_well_formed() {
        let d = utc_now();
        assert_eq!(d.len(), "2026-12-12 06:42 UTC".len(), "{d}");
        let y: i32 = d[..4].parse().unwrap();
        assert!(y >= 2024);
    }
}

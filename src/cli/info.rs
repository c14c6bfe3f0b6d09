//! `gpgpu info`: adapters, the choice and its reason, limits and features.

use clap::Args;
use gpgpu_core::{Gpu, GpuOptions};

use crate::cli::error::CliResult;

/// Arguments of `gpgpu info`.
#[derive(Args)]
pub struct InfoArgs {
    /// Print JSON for scripts.
    #[arg(long)]
    json: bool,
}

/// Runs `gpgpu info`.
pub fn run(a: InfoArgs) -> CliResult {
    let opts = GpuOptions::from_env()?;
    let adapters = Gpu::enumerate(&opts)?;
    let gpu = Gpu::with_options(&opts)?;
    let info = gpu.info();
    if a.json {
        let limits: serde_json::Map<String, serde_json::Value> = info
            .limit_table()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v.into()))
            .collect();
        let v = serde_json::json!({
            "adapters": adapters,
            "chosen": info,
            "limits": limits,
            "features": info.feature_names(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("adapters:");
    for ad in &adapters {
        println!(
            "  {} {} [{}, {}] driver: {} {}",
            if ad.chosen { "*" } else { " " },
            ad.name,
            ad.backend,
            ad.device_type,
            ad.driver,
            ad.driver_info
        );
    }
    println!("chosen: {} ({})", info.name, info.backend);
    println!("  why: {}", info.reason);
    match info.subgroup_size {
        Some((lo, hi)) if lo == hi => println!("  subgroups: {lo} lanes"),
        Some((lo, hi)) => println!("  subgroups: {lo} to {hi} lanes"),
        None => println!("  subgroups: none"),
    }
    println!(
        "  timestamps: {}",
        if info.has_timestamps() {
            format!("yes ({} ns per tick)", info.timestamp_period_ns)
        } else {
            "no (timing scopes use wall time)".into()
        }
    );
    println!("  features: {}", info.feature_names().join(", "));
    println!("  limits:");
    for (k, v) in info.limit_table() {
        println!("    {k:40} {v}");
    }
    Ok(())
}

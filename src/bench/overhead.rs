//! Fixed costs of the layer against plain wgpu doing the same work: per-dispatch cost inside one
//! pass, and one submit-and-wait round trip. The layer may add at most 10% to either.

use std::time::{Duration, Instant};

use gpgpu_core::{Buffer, Gpu, Result, wgpu};

use super::stats::Stats;

const TINY: &str = "@group(0) @binding(0) var<storage, read_write> c: array<u32>;\n\
@compute @workgroup_size(64) fn tiny(@builtin(global_invocation_id) g: vec3<u32>) { if g.x < arrayLength(&c) { c[g.x] = c[g.x] + 1u; } }\n";

/// Per-dispatch and round-trip costs, through the layer and through plain wgpu.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Overhead {
    /// Dispatches per measured submit.
    pub dispatches: u32,
    /// GPU time per dispatch inside one pass, layer (timestamps; None without them).
    pub layer_gpu_per_dispatch: Option<Stats>,
    /// Same through plain wgpu.
    pub raw_gpu_per_dispatch: Option<Stats>,
    /// Wall time per dispatch (record + submit + wait, divided by N), layer.
    pub layer_wall_per_dispatch: Stats,
    /// Same through plain wgpu.
    pub raw_wall_per_dispatch: Stats,
    /// One tiny dispatch submitted and awaited, layer.
    pub layer_round_trip: Stats,
    /// Same through plain wgpu.
    pub raw_round_trip: Stats,
}

/// Measures the fixed costs with `n` dispatches per submit and `reps` repetitions.
pub fn measure(gpu: &Gpu, n: u32, reps: usize) -> Result<Overhead> {
    let k = gpu.kernel(&gpgpu_core::KernelSpec::new("tiny.wgsl", TINY, "tiny"))?;
    let buf = Buffer::<u32>::zeroed(gpu, 64)?;
    let bg = k.bind(&[buf.binding()])?;
    let ts = gpu.info().has_timestamps();

    let layer_batch = |n: u32| -> Result<(Duration, Duration)> {
        let t0 = Instant::now();
        let mut rec = gpu.recorder();
        rec.scope("batch", |r| {
            for _ in 0..n {
                r.dispatch(&k, &[&bg], [1, 1, 1])?;
            }
            Ok(())
        })?;
        let t = rec.run()?;
        Ok((t.get("batch").unwrap_or_default(), t0.elapsed()))
    };

    // Plain wgpu: the same pipeline and bind group, timestamps at the pass boundaries.
    let dev = gpu.device();
    let queue = gpu.queue();
    let qs = ts.then(|| {
        dev.create_query_set(&wgpu::QuerySetDescriptor {
            label: None,
            ty: wgpu::QueryType::Timestamp,
            count: 2,
        })
    });
    let resolve = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 16,
        usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let raw_batch = |n: u32| -> Result<(Duration, Duration)> {
        let t0 = Instant::now();
        let mut enc = dev.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: None,
                timestamp_writes: qs.as_ref().map(|q| wgpu::ComputePassTimestampWrites {
                    query_set: q,
                    beginning_of_pass_write_index: Some(0),
                    end_of_pass_write_index: Some(1),
                }),
            });
            for _ in 0..n {
                pass.set_pipeline(k.pipeline());
                pass.set_bind_group(0, Some(&bg), &[]);
                pass.dispatch_workgroups(1, 1, 1);
            }
        }
        if let Some(q) = &qs {
            enc.resolve_query_set(q, 0..2, &resolve, 0);
            enc.copy_buffer_to_buffer(&resolve, 0, &readback, 0, 16);
        }
        queue.submit([enc.finish()]);
        dev.poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpgpu_core::Error::Poll(e.to_string()))?;
        let wall = t0.elapsed();
        let mut gpu_t = Duration::ZERO;
        if qs.is_some() {
            readback.slice(..).map_async(wgpu::MapMode::Read, |_| {});
            dev.poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| gpgpu_core::Error::Poll(e.to_string()))?;
            {
                let v = readback
                    .slice(..)
                    .get_mapped_range()
                    .map_err(|e| gpgpu_core::Error::Map(e.to_string()))?;
                let t: Vec<u64> = bytemuck::pod_collect_to_vec(&v);
                let ns = t[1].saturating_sub(t[0]) as f64 * gpu.info().timestamp_period_ns as f64;
                gpu_t = Duration::from_nanos(ns as u64);
            }
            readback.unmap();
        }
        Ok((gpu_t, wall))
    };

    // Warm up both paths (pipeline caches, allocations).
    layer_batch(n)?;
    raw_batch(n)?;
    let (mut lg, mut lw, mut rg, mut rw) = (vec![], vec![], vec![], vec![]);
    // Interleave so drift on a shared GPU hits both alike.
    for _ in 0..reps {
        let (g, w) = layer_batch(n)?;
        lg.push(g / n);
        lw.push(w / n);
        let (g, w) = raw_batch(n)?;
        rg.push(g / n);
        rw.push(w / n);
    }
    let (mut lrt, mut rrt) = (vec![], vec![]);
    for _ in 0..reps.max(5) * 4 {
        let t0 = Instant::now();
        let mut rec = gpu.recorder();
        rec.dispatch(&k, &[&bg], [1, 1, 1])?;
        rec.run()?;
        lrt.push(t0.elapsed());
        let t0 = Instant::now();
        let mut enc = dev.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(k.pipeline());
            pass.set_bind_group(0, Some(&bg), &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        let idx = queue.submit([enc.finish()]);
        dev.poll(wgpu::PollType::Wait {
            submission_index: Some(idx),
            timeout: None,
        })
        .map_err(|e| gpgpu_core::Error::Poll(e.to_string()))?;
        rrt.push(t0.elapsed());
    }
    Ok(Overhead {
        dispatches: n,
        layer_gpu_per_dispatch: ts.then(|| Stats::of(&lg)),
        raw_gpu_per_dispatch: ts.then(|| Stats::of(&rg)),
        layer_wall_per_dispatch: Stats::of(&lw),
        raw_wall_per_dispatch: Stats::of(&rw),
        layer_round_trip: Stats::of(&lrt),
        raw_round_trip: Stats::of(&rrt),
    })
}

/// Host-to-GPU and GPU-to-host bandwidth in GB/s for `bytes` of f32, median of `reps`.
pub fn bandwidth(gpu: &Gpu, bytes: usize, reps: usize) -> Result<(Stats, Stats)> {
    let n = bytes / 4;
    let data: Vec<f32> = (0..n).map(|i| i as f32).collect();
    let buf = Buffer::<f32>::zeroed(gpu, n)?;
    let (mut up, mut down) = (vec![], vec![]);
    for _ in 0..reps + 1 {
        let t0 = Instant::now();
        buf.write(0, &data)?;
        gpu.wait_idle()?;
        up.push(t0.elapsed());
        let t0 = Instant::now();
        let back = buf.read_blocking()?;
        down.push(t0.elapsed());
        if back.len() != n {
            return Err(gpgpu_core::Error::invalid("readback length mismatch"));
        }
    }
    // The first round warms allocations; drop it.
    Ok((Stats::of(&up[1..]), Stats::of(&down[1..])))
}

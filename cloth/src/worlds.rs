//! Batched worlds: several independent cloths in one set of buffers, advanced by the same
//! dispatches ([`crate::GpuWorlds`]).
//!
//! World `k` of `B` is rows `k * rows..(k + 1) * rows` of one grid, laid out as that world alone
//! lays out its own (its particles in its own local frame, relative to its own origin, its pin
//! groups and tether anchors renumbered into the stack), with no constraint to another world:
//! the worlds are sheets ([`Cloth::sheet_rows`]) that never meet. Each world keeps its own
//! parameters (gravity, damping, stiffness, compliance, wind, thickness, limits, ...: everything
//! of [`SimParams`] the kernels read), an entry of a per-world array indexed by row; its
//! colliders are a range of one collider array and its pins groups of one pin array.
//!
//! What the worlds of a batch share is what one dispatch can only have once: the grid's size,
//! the solver (method, substeps, iterations, frame length), the features the kernels are
//! compiled with ([`Cloth::flags`]), and so [`batch_key`]. A world whose inputs change over
//! time (a moving pin or collider, a pin release, turbulence), that sleeps, tears or collides
//! with itself runs alone: its inputs are made per substep, and the batch writes them once.
//!
//! The specification of a world in a batch is the same world run alone: each world's frames
//! and metrics equal, bit for bit, a [`crate::GpuSolver`] of that world (the kernels read the
//! same values through the same code; the tests check it), and the GPU solver alone is checked
//! against the CPU twin elsewhere. The CPU twin has no batched layout: worlds do not interact,
//! so on the CPU a batch is its worlds run one after another.

use crate::error::{Error, Result};
use crate::model::{Cloth, NONE, SimParams, SubstepInputs, flags};

/// The scene features that keep a world out of a batch.
const UNBATCHED: u32 = flags::TEARING | flags::SELF_COLLISION | flags::TURBULENCE;

/// What worlds must share to run in one batch, as a key (equal keys: one batch), or why this
/// one must run alone.
pub fn batch_key(cloth: &Cloth) -> std::result::Result<String, String> {
    let sc = cloth.scene();
    let f = cloth.flags();
    if f & UNBATCHED != 0 {
        return Err("it tears, collides with itself or has turbulent wind".into());
    }
    if sc.sleep.is_some() {
        return Err("it sleeps (a sleeping world would stop the whole batch's frames)".into());
    }
    if cloth.scripted_activity(0.0, f64::INFINITY) {
        return Err("a pin or collider moves or a pin is released".into());
    }
    let s = &sc.solver;
    Ok(format!(
        "{}x{} rows {} {:?} dt {:?} substeps {} iterations {} flags {f:#x}",
        cloth.width, cloth.height, cloth.sheet_rows, s.method, s.dt, s.substeps, s.iterations
    ))
}

/// Worlds stacked into one cloth, with what the GPU buffers need besides it.
pub(crate) struct Stack {
    /// The stacked grid: world 0's scene and settings, every world's buffers.
    pub cloth: Cloth,
    /// Each world's parameters, `collider_first` pointing at its colliders.
    pub params: Vec<SimParams>,
    /// The inputs every substep reads: the stack's shared parameters (grid, world count and
    /// rows), every world's colliders and pin offsets.
    pub inputs: SubstepInputs,
}

/// Stacks `worlds` (each built on its own, all with one [`batch_key`]).
pub(crate) fn stack(worlds: &[Cloth]) -> Result<Stack> {
    let first = worlds
        .first()
        .ok_or_else(|| Error::InvalidArgument("a batch needs at least one world".into()))?;
    let key = batch_key(first).map_err(|why| {
        Error::InvalidArgument(format!(
            "world 0 (scene `{}`) cannot be batched: {why}",
            first.scene().name
        ))
    })?;
    for (k, w) in worlds.iter().enumerate().skip(1) {
        match batch_key(w) {
            Ok(kw) if kw == key => {}
            Ok(kw) => {
                return Err(Error::InvalidArgument(format!(
                    "world {k} (scene `{}`) does not fit the batch of world 0: it is {kw}, \
                     world 0 {key}",
                    w.scene().name
                )));
            }
            Err(why) => {
                return Err(Error::InvalidArgument(format!(
                    "world {k} (scene `{}`) cannot be batched: {why}",
                    w.scene().name
                )));
            }
        }
    }
    let b = worlds.len();
    let rows = first.height;
    let n = first.len();
    let total_rows = (rows as u64) * b as u64;
    if total_rows > u32::MAX as u64 || (n as u64) * (b as u64) > u32::MAX as u64 {
        return Err(Error::InvalidArgument(format!(
            "{b} worlds of {n} particles do not fit one grid's u32 indices"
        )));
    }
    let mut c = first.clone();
    c.height = total_rows as u32;
    for v in [&mut c.pos, &mut c.prev, &mut c.rest] {
        v.clear();
    }
    c.alive.clear();
    c.pin_group.clear();
    c.tether_anchor.clear();
    c.tether_length.clear();
    c.lambda.clear();
    c.pins.clear();
    c.colliders.clear();
    let mut params = Vec::with_capacity(b);
    let mut colliders = Vec::new();
    let mut pin_offsets = Vec::new();
    // The mesh colliders' fields, each once however many worlds share it (a batch of drapes
    // on one mesh holds one copy), and where each one starts in the stack's data.
    let mut volume_data: Vec<f32> = Vec::new();
    let mut placed: Vec<(*const crate::volume::Volume, u32)> = Vec::new();
    for (k, w) in worlds.iter().enumerate() {
        let base = (k * n) as u32;
        let pin_base = c.pins.len() as u32;
        c.pos.extend_from_slice(&w.pos);
        c.prev.extend_from_slice(&w.prev);
        c.rest.extend_from_slice(&w.rest);
        c.alive.extend_from_slice(&w.alive);
        c.pin_group.extend(
            w.pin_group
                .iter()
                .map(|&g| if g == NONE { NONE } else { g + pin_base }),
        );
        c.tether_anchor.extend(
            w.tether_anchor
                .iter()
                .map(|&a| if a == NONE { NONE } else { a + base }),
        );
        c.tether_length.extend_from_slice(&w.tether_length);
        c.lambda.extend_from_slice(&w.lambda);
        c.pins.extend(w.pins.iter().cloned());
        let first_collider = c.colliders.len();
        c.colliders.extend(w.colliders.iter().cloned());
        // Static inputs: substep 0's are every substep's.
        let mut inp = w.substep_inputs(0.0, 0);
        for (j, g) in inp.colliders.iter_mut().enumerate() {
            let Some((v, _)) = &w.colliders[j].volume else {
                continue;
            };
            let at = match placed.iter().find(|(p, _)| std::ptr::eq(*p, &**v)) {
                Some(&(_, at)) => at,
                None => {
                    let at = u32::try_from(volume_data.len())
                        .ok()
                        .filter(|&a| a as usize + v.len() <= u32::MAX as usize / 2)
                        .ok_or_else(|| {
                            Error::InvalidArgument(format!(
                                "the batch's mesh colliders' fields do not fit one array's u32 \
                                 indices (world {k})"
                            ))
                        })?;
                    volume_data.extend_from_slice(&v.values);
                    placed.push((&**v, at));
                    at
                }
            };
            g.dims[3] = at;
            if let Some((_, off)) = &mut c.colliders[first_collider + j].volume {
                *off = at;
            }
        }
        let mut p = inp.params;
        p.world_count = b as u32;
        p.world_rows = rows;
        p.collider_first = colliders.len() as u32;
        params.push(p);
        colliders.extend(inp.colliders);
        pin_offsets.extend(inp.pin_offsets);
    }
    let mut shared = first.substep_inputs(0.0, 0).params;
    shared.height = c.height;
    shared.world_count = b as u32;
    shared.world_rows = rows;
    shared.collider_count = colliders.len() as u32;
    if volume_data.is_empty() {
        volume_data.push(0.0);
    }
    c.volume_data = std::sync::Arc::new(volume_data);
    c.check_buffers()?;
    Ok(Stack {
        cloth: c,
        params,
        inputs: SubstepInputs {
            params: shared,
            colliders,
            pin_offsets,
        },
    })
}

// Frame control shared by the gate and the metrics: state words, frame flags, limits.

struct Control {
    n_partials: u32,
    sleep_enabled: u32,
    sleep_frames: u32,
    sleep_speed: f32,
    last_slot: u32,
    // Worlds in the buffers (1: a lone cloth) and particles per world.
    worlds: u32,
    world_len: u32,
    pad2: u32,
}

const ST_SLOT: u32 = 0u;
const ST_CALM: u32 = 1u;
const ST_SLEEPING: u32 = 2u;
const ST_FAILED: u32 = 3u;
const ST_SKIPPED: u32 = 4u;
// Where several worlds share the buffers: one word per world from here, set once it fails.
const ST_WORLDS: u32 = 8u;

const FLAG_AWAKE: u32 = 1u;
const FLAG_SCRIPTED: u32 = 2u;

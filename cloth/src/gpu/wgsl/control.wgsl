// Frame control shared by the gate and the metrics: state words, frame flags, limits.

struct Control {
    n_partials: u32,
    sleep_enabled: u32,
    sleep_frames: u32,
    sleep_speed: f32,
    last_slot: u32,
    pad0: u32, pad1: u32, pad2: u32,
}

const ST_SLOT: u32 = 0u;
const ST_CALM: u32 = 1u;
const ST_SLEEPING: u32 = 2u;
const ST_FAILED: u32 = 3u;
const ST_SKIPPED: u32 = 4u;

const FLAG_AWAKE: u32 = 1u;
const FLAG_SCRIPTED: u32 = 2u;

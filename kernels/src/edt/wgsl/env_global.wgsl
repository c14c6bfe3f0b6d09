// Envelope storage for lines too long for workgroup memory: values are recomputed from the
// input features, stacks live in a scratch buffer of one word per element.

@group(0) @binding(6) var<storage, read_write> scratch: array<u32>;

fn getv(ln: Line, p: u32) -> u32 {
    return site_value(ln, p);
}

fn getst(ln: Line, i: u32) -> u32 {
    return scratch[ln.l * P.n + i];
}

fn setst(ln: Line, i: u32, v: u32) {
    scratch[ln.l * P.n + i] = v;
}

fn load_values(g: u32, li: u32) {
}

// Stacks live in storage memory, which a workgroup barrier alone does not make visible.
fn sync() {
    storageBarrier();
    workgroupBarrier();
}

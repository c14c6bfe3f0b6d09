// What a scan or a compaction leaves on the GPU in its totals buffer (`ScanPlan::totals`,
// `Compaction::totals`), for a kernel of one's own that reads it in the same submit, without a
// readback. Bind the buffer as
//   @group(0) @binding(N) var<storage, read> totals: ScanTotals;
// and read it with the functions below.

struct ScanTotals {
    // The bits of the grand total of a scan, in its element type; a compaction's count.
    total: u32,
    // A compaction's indirect-dispatch arguments (workgroups over the set elements).
    x: u32,
    y: u32,
    z: u32,
}

// The grand total of a u32 scan.
fn scan_total_u32(t: ScanTotals) -> u32 {
    return t.total;
}

// The grand total of an i32 scan.
fn scan_total_i32(t: ScanTotals) -> i32 {
    return bitcast<i32>(t.total);
}

// The grand total of an f32 scan.
fn scan_total_f32(t: ScanTotals) -> f32 {
    return bitcast<f32>(t.total);
}

// The number of set flags a compaction found (the valid length of its indices).
fn compaction_count(t: ScanTotals) -> u32 {
    return t.total;
}

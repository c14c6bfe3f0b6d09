// Envelope storage in workgroup memory: each line's site values, and its bands' stacks of site
// positions as u16 pairs (bands have an even length, so no two invocations share a word).
// Indices are padded, a word after every 32 values and every 16 stack words and line strides of
// 1 mod 32 (VSTRIDE, SSTRIDE), so that invocations reading the same offset of different bands or
// of different lines hit different banks.

override SV_LEN: u32 = K * VSTRIDE;
override SST_LEN: u32 = K * SSTRIDE;
var<workgroup> sv: array<u32, SV_LEN>;
var<workgroup> sst: array<u32, SST_LEN>;

fn vidx(k: u32, p: u32) -> u32 {
    return k * VSTRIDE + p + (p >> 5u);
}

fn sidx(k: u32, i: u32) -> u32 {
    let w = i >> 1u;
    return k * SSTRIDE + w + (w >> 4u);
}

fn getv(ln: Line, p: u32) -> u32 {
    return sv[vidx(ln.k, p)];
}

fn getst(ln: Line, i: u32) -> u32 {
    return (sst[sidx(ln.k, i)] >> ((i & 1u) * 16u)) & 0xffffu;
}

fn setst(ln: Line, i: u32, v: u32) {
    let j = sidx(ln.k, i);
    let sh = (i & 1u) * 16u;
    sst[j] = (sst[j] & ~(0xffffu << sh)) | (v << sh);
}

// Loads the workgroup's lines; along x adjacent invocations read adjacent elements of a line,
// along y and z the same element of adjacent lines, which is adjacent in memory.
fn load_values(g: u32, li: u32) {
    for (var e = li; e < K * P.n; e += WG) {
        var k: u32;
        var p: u32;
        if (P.axis == 0u) {
            k = e / P.n;
            p = e % P.n;
        } else {
            k = e % K;
            p = e / K;
        }
        let l = g * K + k;
        if (l < P.nlines) {
            sv[vidx(k, p)] = site_value(Line(k, l, line_base(l)), p);
        }
    }
}

fn sync() {
    workgroupBarrier();
}

// Envelope storage in workgroup memory: each line's site values, and its bands' stacks of site
// positions as u16 pairs (bands have an even length, so no two invocations share a word).

var<workgroup> sv: array<u32, K * CAP>;
var<workgroup> sst: array<u32, K * CAP / 2u>;

fn getv(ln: Line, p: u32) -> u32 {
    return sv[ln.k * CAP + p];
}

fn getst(ln: Line, i: u32) -> u32 {
    let j = ln.k * CAP + i;
    return (sst[j >> 1u] >> ((j & 1u) * 16u)) & 0xffffu;
}

fn setst(ln: Line, i: u32, v: u32) {
    let j = ln.k * CAP + i;
    let sh = (j & 1u) * 16u;
    sst[j >> 1u] = (sst[j >> 1u] & ~(0xffffu << sh)) | (v << sh);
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
            sv[k * CAP + p] = site_value(Line(k, l, line_base(l)), p);
        }
    }
}

fn sync() {
    workgroupBarrier();
}

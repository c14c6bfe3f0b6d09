// The result record a reduction leaves on the GPU (`ReducePlan::output`), for a kernel of one's
// own that reads it in the same submit, without a readback. Bind the record as
//   @group(0) @binding(N) var<storage, read> sum: ReduceRecord;
// and read it with the functions below.

struct ReduceRecord {
    // The value's bits, the index (argmin, argmax), the element count, 0.
    head: vec4<u32>,
    // The raw accumulator: an Accurate f32 sum's (hi, lo); an integer sum's 96 bits, low first.
    acc: vec4<u32>,
}

// The value of an f32 reduction (sum, mean, sum of squares, min, max), rounded to f32.
fn reduce_value_f32(r: ReduceRecord) -> f32 {
    return bitcast<f32>(r.head.x);
}

// The value of a u32 min or max (or argmin, argmax).
fn reduce_value_u32(r: ReduceRecord) -> u32 {
    return r.head.x;
}

// The value of an i32 min or max (or argmin, argmax).
fn reduce_value_i32(r: ReduceRecord) -> i32 {
    return bitcast<i32>(r.head.x);
}

// An Accurate f32 sum as its compensated pair: the sum is hi + lo, lo holding what rounding
// hi to f32 dropped. (For a sum of squares too; a mean's pair is the sum's.)
fn reduce_value_compensated(r: ReduceRecord) -> vec2<f32> {
    return vec2<f32>(bitcast<f32>(r.acc.x), bitcast<f32>(r.acc.y));
}

// The index of the first extreme (argmin, argmax).
fn reduce_index(r: ReduceRecord) -> u32 {
    return r.head.y;
}

// The number of elements reduced.
fn reduce_count(r: ReduceRecord) -> u32 {
    return r.head.z;
}

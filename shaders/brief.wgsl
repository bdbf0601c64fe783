// Orientation by intensity centroid and 256-bit rotated BRIEF, one invocation per corner slot.
// The centroid's moments m10, m01 over a disc of radius 15 on the level (integer sums) pick one
// of 32 orientation bins: the bin whose unit direction (`table`, 2^12-scaled integers) has the
// largest dot product with (m10, m01) >> 6. Exact integer maths, so the CPU twin agrees bit for
// bit. The pattern for each bin is pre-rotated on the host (`table`: 256 words per bin, bytes
// x1, y1, x2, y2 as i8), so the kernel does no trigonometry and indexes no const array.
// Bit j = smooth(p1_j) < smooth(p2_j). Empty slots (score 0) get a zero descriptor.
// Output per slot: 8 descriptor words and the orientation bin. CPU twin: features::brief::describe_cpu.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    stride: u32,
    offset: u32,
    first_slot: u32,
    slots: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> pyramid: array<u32>;
@group(0) @binding(2) var<storage, read> smoothed: array<u32>;
// One corner slot: position (x | y << 16) and FAST score (0 = empty). Mirrors
// homview::features::fast::CandidateRecord (checked through naga).
struct CandidateRecord {
    pos: u32,
    score: u32,
}

// One slot's output: the 256-bit descriptor and the orientation bin. Mirrors
// homview::features::brief::DescriptorRecord (checked through naga).
struct DescriptorRecord {
    bits: array<u32, 8>,
    bin: u32,
}

@group(0) @binding(3) var<storage, read> candidates: array<CandidateRecord>;
// 32 * 256 pattern words, then 32 (cos, sin) pairs as i32 bit patterns.
@group(0) @binding(4) var<storage, read> table: array<u32>;
@group(0) @binding(5) var<storage, read_write> descriptors: array<DescriptorRecord>;

const BINS: u32 = 32u;
const RADIUS: i32 = 15;

fn pix(buf_is_smooth: bool, x: i32, y: i32) -> u32 {
    let i = p.offset + u32(y) * p.stride + (u32(x) >> 2u);
    var w: u32;
    if (buf_is_smooth) { w = smoothed[i]; } else { w = pyramid[i]; }
    return (w >> ((u32(x) & 3u) * 8u)) & 255u;
}

fn sx8(v: u32) -> i32 {
    return (i32(v << 24u)) >> 24;
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= p.slots) {
        return;
    }
    let slot = p.first_slot + gid.x;
    let cand = candidates[slot];
    if (cand.score == 0u) {
        for (var k = 0u; k < 8u; k = k + 1u) {
            descriptors[slot].bits[k] = 0u;
        }
        descriptors[slot].bin = 0u;
        return;
    }
    let pos = cand.pos;
    let kx = i32(pos & 0xffffu);
    let ky = i32(pos >> 16u);
    var m10 = 0;
    var m01 = 0;
    for (var dy = -RADIUS; dy <= RADIUS; dy = dy + 1) {
        var dxm = RADIUS;
        while (dxm * dxm + dy * dy > RADIUS * RADIUS) {
            dxm = dxm - 1;
        }
        // Walk the row a word (4 pixels) at a time: one load for 4 pixels.
        let y = ky + dy;
        let row = p.offset + u32(y) * p.stride;
        let xa = kx - dxm;
        let xb = kx + dxm;
        for (var wx = xa >> 2u; wx <= (xb >> 2); wx = wx + 1) {
            let w = pyramid[row + u32(wx)];
            for (var k = 0; k < 4; k = k + 1) {
                let x = wx * 4 + k;
                if (x >= xa && x <= xb) {
                    let v = i32((w >> (u32(k) * 8u)) & 255u);
                    m10 = m10 + (x - kx) * v;
                    m01 = m01 + dy * v;
                }
            }
        }
    }
    let mx = m10 >> 6u;
    let my = m01 >> 6u;
    var best = 0u;
    var best_dot = -2147483647;
    for (var b = 0u; b < BINS; b = b + 1u) {
        let c = i32(table[BINS * 256u + 2u * b]);
        let s = i32(table[BINS * 256u + 2u * b + 1u]);
        let d = mx * c + my * s;
        if (d > best_dot) {
            best_dot = d;
            best = b;
        }
    }
    for (var w = 0u; w < 8u; w = w + 1u) {
        var bits = 0u;
        for (var j = 0u; j < 32u; j = j + 1u) {
            let t = table[best * 256u + w * 32u + j];
            let a = pix(true, kx + sx8(t), ky + sx8(t >> 8u));
            let c = pix(true, kx + sx8(t >> 16u), ky + sx8(t >> 24u));
            if (a < c) {
                bits = bits | (1u << j);
            }
        }
        descriptors[slot].bits[w] = bits;
    }
    descriptors[slot].bin = best;
}

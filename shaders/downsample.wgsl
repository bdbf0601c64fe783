// One pyramid level from the one above it: each output pixel is the rounded mean of a 2x2 block,
// output size floor(w/2) x floor(h/2). Both levels live in one packed buffer (4 pixels per word).
// The 2x2 sums are done in two 16-bit lanes of a u32 at once (SWAR): one source word gives two
// output pixels, so an invocation reads 4 words and writes 1.
// CPU twin: features::pyramid::downsample_cpu. Value = (a + b + c + d + 2) >> 2.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    src_width: u32,
    src_height: u32,
    src_stride: u32,
    src_offset: u32,
    dst_width: u32,
    dst_height: u32,
    dst_stride: u32,
    dst_offset: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read_write> pyramid: array<u32>;

// Sum of horizontally adjacent byte pairs: (b0+b1) in bits 0..15, (b2+b3) in bits 16..31.
fn pair_sums(w: u32) -> u32 {
    return (w & 0x00ff00ffu) + ((w >> 8u) & 0x00ff00ffu);
}

// Two 2x2 means from the lane sums of two rows, packed into the low 16 bits.
fn two_means(top: u32, bottom: u32) -> u32 {
    let q = ((pair_sums(top) + pair_sums(bottom) + 0x00020002u) >> 2u) & 0x00ff00ffu;
    return (q & 0xffu) | ((q >> 8u) & 0xff00u);
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let wx = gid.x;
    let y = gid.y;
    if (wx >= p.dst_stride || y >= p.dst_height) {
        return;
    }
    let top = p.src_offset + (2u * y) * p.src_stride + 2u * wx;
    let bottom = top + p.src_stride;
    var word = two_means(pyramid[top], pyramid[bottom]);
    if (2u * wx + 1u < p.src_stride) {
        word = word | (two_means(pyramid[top + 1u], pyramid[bottom + 1u]) << 16u);
    }
    // Bytes past the end of the row stay zero, as on level 0.
    let valid = min(p.dst_width - wx * 4u, 4u);
    if (valid < 4u) {
        word = word & ((1u << (8u * valid)) - 1u);
    }
    pyramid[p.dst_offset + y * p.dst_stride + wx] = word;
}

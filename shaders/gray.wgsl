// RGBA8 to 8-bit luma, the first level of the image pyramid.
// Output is packed: 4 pixels per u32 word (byte k = pixel 4*word+k), rows `stride` words apart,
// so the later kernels load one word and reuse it for 4 pixels. One invocation writes one word in
// each of 4 consecutive rows.
// CPU twin: features::pyramid::gray_cpu. Luma = (77 R + 150 G + 29 B + 128) >> 8.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    stride: u32, // words per output row
    offset: u32, // word offset of level 0 in `pyramid`
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> rgba: array<u32>;
@group(0) @binding(2) var<storage, read_write> pyramid: array<u32>;

fn luma(v: u32) -> u32 {
    return (77u * (v & 255u) + 150u * ((v >> 8u) & 255u) + 29u * ((v >> 16u) & 255u) + 128u) >> 8u;
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let wx = gid.x;
    if (wx >= p.stride) {
        return;
    }
    let x0 = wx * 4u;
    for (var r = 0u; r < 4u; r = r + 1u) {
        let y = gid.y * 4u + r;
        if (y >= p.height) {
            return;
        }
        let row = y * p.width;
        var word = 0u;
        if (x0 < p.width) { word = word | luma(rgba[row + x0]); }
        if (x0 + 1u < p.width) { word = word | (luma(rgba[row + x0 + 1u]) << 8u); }
        if (x0 + 2u < p.width) { word = word | (luma(rgba[row + x0 + 2u]) << 16u); }
        if (x0 + 3u < p.width) { word = word | (luma(rgba[row + x0 + 3u]) << 24u); }
        pyramid[p.offset + y * p.stride + wx] = word;
    }
}

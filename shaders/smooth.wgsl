// Gaussian smoothing of every pyramid level with the binomial kernel [1 4 6 4 1] / 16, as a
// horizontal pass then a vertical pass, borders replicated, each pass rounded:
// (a + 4b + 6c + 4d + e + 8) >> 4. BRIEF compares smoothed pixels, so noise flips fewer bits.
// Same packed layout as the pyramid (4 pixels per word). The vertical pass does two pixels per
// u32 in 16-bit lanes (SWAR). CPU twin: features::brief::smooth_cpu.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    stride: u32,
    offset: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;

fn byte_of(w: u32, i: u32) -> u32 {
    return (w >> ((i & 3u) * 8u)) & 255u;
}

fn mask_tail(word: u32, wx: u32) -> u32 {
    let valid = min(p.width - wx * 4u, 4u);
    if (valid < 4u) {
        return word & ((1u << (8u * valid)) - 1u);
    }
    return word;
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn horizontal(@builtin(global_invocation_id) gid: vec3<u32>) {
    let wx = gid.x;
    let y = gid.y;
    if (wx >= p.stride || y >= p.height) {
        return;
    }
    let base = p.offset + y * p.stride;
    let a = src[base + u32(max(i32(wx) - 1, 0))];
    let b = src[base + wx];
    let c = src[base + min(wx + 1u, p.stride - 1u)];
    let x0 = i32(wx * 4u);
    var word = 0u;
    for (var k = 0; k < 4; k = k + 1) {
        var acc = 8u;
        for (var d = -2; d <= 2; d = d + 1) {
            let xx = clamp(x0 + k + d, 0, i32(p.width) - 1);
            let i = u32(xx - x0 + 4); // index in the 12-byte window a, b, c
            let v = select(select(byte_of(c, i), byte_of(b, i), i < 8u), byte_of(a, i), i < 4u);
            let wgt = select(select(1u, 4u, d == -1 || d == 1), 6u, d == 0);
            acc = acc + wgt * v;
        }
        word = word | ((acc >> 4u) << (8u * u32(k)));
    }
    dst[base + wx] = mask_tail(word, wx);
}

fn lanes(w: u32) -> vec2<u32> {
    return vec2<u32>(w & 0x00ff00ffu, (w >> 8u) & 0x00ff00ffu);
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn vertical(@builtin(global_invocation_id) gid: vec3<u32>) {
    let wx = gid.x;
    let y = gid.y;
    if (wx >= p.stride || y >= p.height) {
        return;
    }
    let h = i32(p.height) - 1;
    let iy = i32(y);
    let r0 = lanes(src[p.offset + u32(clamp(iy - 2, 0, h)) * p.stride + wx]);
    let r1 = lanes(src[p.offset + u32(clamp(iy - 1, 0, h)) * p.stride + wx]);
    let r2 = lanes(src[p.offset + y * p.stride + wx]);
    let r3 = lanes(src[p.offset + u32(clamp(iy + 1, 0, h)) * p.stride + wx]);
    let r4 = lanes(src[p.offset + u32(clamp(iy + 2, 0, h)) * p.stride + wx]);
    let sum = r0 + 4u * r1 + 6u * r2 + 4u * r3 + r4 + vec2<u32>(0x00080008u);
    let even = (sum.x >> 4u) & 0x00ff00ffu;
    let odd = (sum.y >> 4u) & 0x00ff00ffu;
    dst[p.offset + y * p.stride + wx] = mask_tail(even | (odd << 8u), wx);
}

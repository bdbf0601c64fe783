// FAST-9 corner score on one pyramid level (packed bytes, 4 pixels per word).
// One invocation scores the 4 pixels of one word: it loads the 3 words around it in each of the
// 7 rows the circle touches (21 loads for 4 pixels, not 68) and extracts bytes with shifts, so
// nothing is indexed at run time. Score: for a pixel with 9 contiguous circle pixels all
// brighter than c + t (or all darker than c - t), the sum over that side's pixels of how far they
// exceed the threshold (Rosten's SAD score); else 0. Pixels within 3 of the border score 0.
// CPU twin: features::fast::fast_scores_cpu.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    stride: u32,     // words per row of the level
    offset: u32,     // word offset of the level in `pyramid`
    threshold: u32,
    out_offset: u32, // offset of the level's scores (one u32 per pixel, rows `width` apart)
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> pyramid: array<u32>;
@group(0) @binding(2) var<storage, read_write> scores: array<u32>;

fn load(wx: i32, y: i32) -> u32 {
    let cx = clamp(wx, 0, i32(p.stride) - 1);
    let cy = clamp(y, 0, i32(p.height) - 1);
    return pyramid[p.offset + u32(cy) * p.stride + u32(cx)];
}

// Byte i (0..11) of the 12-byte window (a, b, c). Shift amounts wrap mod 32 and the unused
// branches are discarded by select.
fn win(r: vec3<u32>, i: u32) -> u32 {
    let from_a = r.x >> ((i * 8u) & 31u);
    let from_b = r.y >> (((i - 4u) * 8u) & 31u);
    let from_c = r.z >> (((i - 8u) * 8u) & 31u);
    return select(select(from_c, from_b, i < 8u), from_a, i < 4u) & 255u;
}

fn has_run9(m: u32) -> bool {
    let d = m | (m << 16u);
    var r = d;
    r = r & (d >> 1u);
    r = r & (d >> 2u);
    r = r & (d >> 3u);
    r = r & (d >> 4u);
    r = r & (d >> 5u);
    r = r & (d >> 6u);
    r = r & (d >> 7u);
    r = r & (d >> 8u);
    return (r & 0xffffu) != 0u;
}

// Accumulates one circle pixel into the bright/dark masks and sums.
struct Acc {
    bright: u32,
    dark: u32,
    sb: u32,
    sd: u32,
}

fn acc(a: Acc, v: u32, bit: u32, hi: u32, lo: i32) -> Acc {
    var o = a;
    if (v > hi) {
        o.bright = o.bright | (1u << bit);
        o.sb = o.sb + (v - hi);
    }
    if (i32(v) < lo) {
        o.dark = o.dark | (1u << bit);
        o.sd = o.sd + u32(lo - i32(v));
    }
    return o;
}

fn score_at(r0: vec3<u32>, r1: vec3<u32>, r2: vec3<u32>, r3: vec3<u32>, r4: vec3<u32>, r5: vec3<u32>, r6: vec3<u32>, k: u32) -> u32 {
    let x = 4u + k;
    let c = win(r3, x);
    let hi = c + p.threshold;
    let lo = i32(c) - i32(p.threshold);
    // Early rejection, exact: any 9-pixel arc covers at least 2 of the 4 compass points.
    let n0 = win(r0, x);
    let n4 = win(r3, x + 3u);
    let n8 = win(r6, x);
    let n12 = win(r3, x - 3u);
    let nb = u32(n0 > hi) + u32(n4 > hi) + u32(n8 > hi) + u32(n12 > hi);
    let nd = u32(i32(n0) < lo) + u32(i32(n4) < lo) + u32(i32(n8) < lo) + u32(i32(n12) < lo);
    if (nb < 2u && nd < 2u) {
        return 0u;
    }
    var a = Acc(0u, 0u, 0u, 0u);
    // Bresenham circle of radius 3, clockwise from the top.
    a = acc(a, win(r0, x), 0u, hi, lo);
    a = acc(a, win(r0, x + 1u), 1u, hi, lo);
    a = acc(a, win(r1, x + 2u), 2u, hi, lo);
    a = acc(a, win(r2, x + 3u), 3u, hi, lo);
    a = acc(a, win(r3, x + 3u), 4u, hi, lo);
    a = acc(a, win(r4, x + 3u), 5u, hi, lo);
    a = acc(a, win(r5, x + 2u), 6u, hi, lo);
    a = acc(a, win(r6, x + 1u), 7u, hi, lo);
    a = acc(a, win(r6, x), 8u, hi, lo);
    a = acc(a, win(r6, x - 1u), 9u, hi, lo);
    a = acc(a, win(r5, x - 2u), 10u, hi, lo);
    a = acc(a, win(r4, x - 3u), 11u, hi, lo);
    a = acc(a, win(r3, x - 3u), 12u, hi, lo);
    a = acc(a, win(r2, x - 3u), 13u, hi, lo);
    a = acc(a, win(r1, x - 2u), 14u, hi, lo);
    a = acc(a, win(r0, x - 1u), 15u, hi, lo);
    var s = 0u;
    if (has_run9(a.bright)) { s = a.sb; }
    if (has_run9(a.dark)) { s = max(s, a.sd); }
    return s;
}

fn row(wx: i32, y: i32) -> vec3<u32> {
    return vec3<u32>(load(wx - 1, y), load(wx, y), load(wx + 1, y));
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let wx = gid.x;
    let y = gid.y;
    if (wx >= p.stride || y >= p.height) {
        return;
    }
    let iy = i32(y);
    let iw = i32(wx);
    let r0 = row(iw, iy - 3);
    let r1 = row(iw, iy - 2);
    let r2 = row(iw, iy - 1);
    let r3 = row(iw, iy);
    let r4 = row(iw, iy + 1);
    let r5 = row(iw, iy + 2);
    let r6 = row(iw, iy + 3);
    let inside_y = y >= 3u && y + 3u < p.height;
    for (var k = 0u; k < 4u; k = k + 1u) {
        let x = wx * 4u + k;
        if (x >= p.width) {
            return;
        }
        var s = 0u;
        if (inside_y && x >= 3u && x + 3u < p.width) {
            s = score_at(r0, r1, r2, r3, r4, r5, r6, k);
        }
        scores[p.out_offset + y * p.width + x] = s;
    }
}

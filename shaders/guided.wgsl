// Guided matching for FHE: each point of the key frame (a 7x7 template on one pyramid level) is
// searched for in the current frame within +-4 pixels of where the interpolated homography puts
// it, by the sum of absolute differences; the window radius is a parameter (wide on the coarse
// levels of a coarse-to-fine search, narrow on the fine one). One invocation per point.
// Output per point (8 words): best dx + 16, best dy + 16, best SAD, the SADs at dx-1, dx+1, dy-1,
// dy+1 around the best (for a sub-pixel parabola; 0xffffffff past the window), valid (1/0).
// A point whose template or window leaves the image is invalid. Ties keep the first in raster
// order of (dy, dx). CPU twin: fhe::guided::guided_cpu.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    stride: u32,
    key_offset: u32,
    cur_offset: u32,
    points: u32,
    radius: i32, // at most 8
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> key_pyramid: array<u32>;
@group(0) @binding(2) var<storage, read> cur_pyramid: array<u32>;
// One point: its key-frame position and its predicted position, level pixels. Mirrors
// homview::fhe::guided::PointRecord (checked through naga).
struct PointRecord {
    kx: i32,
    ky: i32,
    px: i32,
    py: i32,
}

@group(0) @binding(3) var<storage, read> points: array<PointRecord>;
@group(0) @binding(4) var<storage, read_write> result: array<u32>;

const BIAS: i32 = 16;
const P: i32 = 3;
const NONE: u32 = 0xffffffffu;

fn key_px(x: i32, y: i32) -> i32 {
    let w = key_pyramid[p.key_offset + u32(y) * p.stride + (u32(x) >> 2u)];
    return i32((w >> ((u32(x) & 3u) * 8u)) & 255u);
}

fn cur_px(x: i32, y: i32) -> i32 {
    let w = cur_pyramid[p.cur_offset + u32(y) * p.stride + (u32(x) >> 2u)];
    return i32((w >> ((u32(x) & 3u) * 8u)) & 255u);
}

// SAD after removing `off`, the mean brightness difference of the two templates at the
// prediction, so an exposure change between the key frame and this one does not break matching.
fn sad(kx: i32, ky: i32, cx: i32, cy: i32, off: i32) -> u32 {
    var s = 0u;
    for (var oy = -P; oy <= P; oy = oy + 1) {
        for (var ox = -P; ox <= P; ox = ox + 1) {
            s = s + u32(abs(key_px(kx + ox, ky + oy) - cur_px(cx + ox, cy + oy) - off));
        }
    }
    return s;
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= p.points) {
        return;
    }
    let pt = points[i];
    let kx = pt.kx;
    let ky = pt.ky;
    let px = pt.px;
    let py = pt.py;
    let o = 8u * i;
    let R = p.radius;
    let w = i32(p.width);
    let h = i32(p.height);
    let key_in = kx - P >= 0 && ky - P >= 0 && kx + P < w && ky + P < h;
    let cur_in = px - R - P >= 0 && py - R - P >= 0 && px + R + P < w && py + R + P < h;
    if (!(key_in && cur_in)) {
        for (var k = 0u; k < 7u; k = k + 1u) {
            result[o + k] = NONE;
        }
        result[o + 7u] = 0u;
        return;
    }
    var sk = 0;
    var sc = 0;
    for (var oy = -P; oy <= P; oy = oy + 1) {
        for (var ox = -P; ox <= P; ox = ox + 1) {
            sk = sk + key_px(kx + ox, ky + oy);
            sc = sc + cur_px(px + ox, py + oy);
        }
    }
    let off = (sk - sc) / ((2 * P + 1) * (2 * P + 1));
    // The key template once, and per search row dy the 7 current rows of the whole window,
    // each read as whole words (4 pixels a load): the SADs then read private memory instead of
    // gathering every pixel from the storage buffer again (49 reads per position).
    var tmpl: array<i32, 49>;
    for (var oy = 0; oy < 7; oy = oy + 1) {
        for (var ox = 0; ox < 7; ox = ox + 1) {
            tmpl[oy * 7 + ox] = key_px(kx + ox - P, ky + oy - P);
        }
    }
    let x0 = px - R - P;
    let span = 2 * R + 2 * P + 1;
    var win: array<i32, 161>; // 7 rows x at most 23 columns
    var best = NONE;
    var bx = 0;
    var by = 0;
    for (var dy = -R; dy <= R; dy = dy + 1) {
        for (var oy = 0; oy < 7; oy = oy + 1) {
            let row = p.cur_offset + u32(py + dy + oy - P) * p.stride;
            var wi = u32(x0) >> 2u;
            var word = cur_pyramid[row + wi];
            for (var c = 0; c < span; c = c + 1) {
                let x = u32(x0 + c);
                if ((x >> 2u) != wi) {
                    wi = x >> 2u;
                    word = cur_pyramid[row + wi];
                }
                win[oy * 23 + c] = i32((word >> ((x & 3u) * 8u)) & 255u);
            }
        }
        for (var dx = -R; dx <= R; dx = dx + 1) {
            let c0 = dx + R;
            var s = 0u;
            for (var oy = 0; oy < 7; oy = oy + 1) {
                for (var ox = 0; ox < 7; ox = ox + 1) {
                    s = s + u32(abs(tmpl[oy * 7 + ox] - win[oy * 23 + c0 + ox] - off));
                }
            }
            if (s < best) {
                best = s;
                bx = dx;
                by = dy;
            }
        }
    }
    var l = NONE;
    var r = NONE;
    var u = NONE;
    var d = NONE;
    if (bx > -R) { l = sad(kx, ky, px + bx - 1, py + by, off); }
    if (bx < R) { r = sad(kx, ky, px + bx + 1, py + by, off); }
    if (by > -R) { u = sad(kx, ky, px + bx, py + by - 1, off); }
    if (by < R) { d = sad(kx, ky, px + bx, py + by + 1, off); }
    result[o] = u32(bx + BIAS);
    result[o + 1u] = u32(by + BIAS);
    result[o + 2u] = best;
    result[o + 3u] = l;
    result[o + 4u] = r;
    result[o + 5u] = u;
    result[o + 6u] = d;
    result[o + 7u] = 1u;
}

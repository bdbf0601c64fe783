// VCIL view-rectified appearance descriptor, one invocation per detection.
// An 8 x 12 grid of samples covers the central 80% of the box, rotated by -theta about the box
// centre, where theta is the camera's accumulated rotation: the crop is seen as in the
// reference view (rotation undone; the box itself undoes zoom). Descriptor (56 floats):
// opponent-colour histograms (O1, O2, intensity; 8 bins each) of the top and bottom halves
// (48), and magnitude-weighted histograms of 4 gradient orientations, measured along the
// rectified axes, of both halves (8); L2-normalized. Nearest-pixel sampling, clamped to the frame.
// Only each box's neighbourhood is uploaded: `crops` holds, per detection, the pixels of the
// axis-aligned region its samples can reach (clipped to the frame), described by `regions`.
// CPU twin: appearance::describe_cpu (same f32 operations).

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    count: u32,
    _pad: u32,
    cos_t: f32,
    sin_t: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> crops: array<u32>;
// Per detection: x0, y0, width, height of its region and the offset of its pixels in `crops`.
@group(0) @binding(4) var<storage, read> regions: array<u32>;
@group(0) @binding(2) var<storage, read> boxes: array<f32>; // l, t, r, b per detection
@group(0) @binding(3) var<storage, read_write> out: array<f32>; // 56 per detection

const D: u32 = 56u;

var<private> region: vec4<u32>;
var<private> region_offset: u32;

// Rust's f32::round (half away from zero), as the CPU twin rounds; WGSL's round() rounds half
// to even, so a sample at an exact .5 (boxes with integer corners put many there) would read
// the neighbouring pixel.
fn round_half_away(v: f32) -> f32 {
    let t = trunc(v);
    return select(t, t + sign(v), abs(v - t) >= 0.5);
}

fn pixel(x: f32, y: f32) -> vec3<f32> {
    let xi = u32(clamp(round_half_away(x), 0.0, f32(p.width - 1u)));
    let yi = u32(clamp(round_half_away(y), 0.0, f32(p.height - 1u)));
    // The region covers every sample; the clamp only guards the buffer.
    let cx = min(xi - min(xi, region.x), region.z - 1u);
    let cy = min(yi - min(yi, region.y), region.w - 1u);
    let v = crops[region_offset + cy * region.z + cx];
    return vec3<f32>(f32(v & 255u), f32((v >> 8u) & 255u), f32((v >> 16u) & 255u));
}

fn luma(c: vec3<f32>) -> f32 {
    return (c.x + c.y + c.z) / 3.0;
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= p.count) {
        return;
    }
    region = vec4<u32>(regions[5u * i], regions[5u * i + 1u], regions[5u * i + 2u], regions[5u * i + 3u]);
    region_offset = regions[5u * i + 4u];
    let l = boxes[4u * i];
    let t = boxes[4u * i + 1u];
    let r = boxes[4u * i + 2u];
    let b = boxes[4u * i + 3u];
    let cx = 0.5 * (l + r);
    let cy = 0.5 * (t + b);
    let w = r - l;
    let h = b - t;
    let o = i * D;
    for (var k = 0u; k < D; k = k + 1u) {
        out[o + k] = 0.0;
    }
    // Rectified axes: image directions of the reference view's x and y.
    let ax = vec2<f32>(p.cos_t, -p.sin_t);
    let ay = vec2<f32>(p.sin_t, p.cos_t);
    for (var gy = 0u; gy < 12u; gy = gy + 1u) {
        let v = (f32(gy) + 0.5) / 12.0 - 0.5;
        let half = select(1u, 0u, gy < 6u);
        for (var gx = 0u; gx < 8u; gx = gx + 1u) {
            let u = (f32(gx) + 0.5) / 8.0 - 0.5;
            let du = 0.8 * u * w;
            let dv = 0.8 * v * h;
            let x = cx + du * ax.x + dv * ay.x;
            let y = cy + du * ax.y + dv * ay.y;
            let c = pixel(x, y);
            let o1 = (c.x - c.y + 255.0) * 0.5;
            let o2 = (c.x + c.y - 2.0 * c.z + 510.0) * 0.25;
            let o3 = luma(c);
            let base = o + half * 24u;
            out[base + min(u32(o1 / 32.0), 7u)] += 1.0;
            out[base + 8u + min(u32(o2 / 32.0), 7u)] += 1.0;
            out[base + 16u + min(u32(o3 / 32.0), 7u)] += 1.0;
            let gxv = luma(pixel(x + ax.x, y + ax.y)) - luma(pixel(x - ax.x, y - ax.y));
            let gyv = luma(pixel(x + ay.x, y + ay.y)) - luma(pixel(x - ay.x, y - ay.y));
            let ax2 = abs(gxv);
            let ay2 = abs(gyv);
            var bin = 0u;
            if (ay2 < 0.414 * ax2) {
                bin = 0u;
            } else if (ax2 < 0.414 * ay2) {
                bin = 2u;
            } else if (gxv * gyv > 0.0) {
                bin = 1u;
            } else {
                bin = 3u;
            }
            out[o + 48u + half * 4u + bin] += (ax2 + ay2) / 64.0;
        }
    }
    var n = 0.0;
    for (var k = 0u; k < D; k = k + 1u) {
        n += out[o + k] * out[o + k];
    }
    let inv = select(0.0, 1.0 / sqrt(n), n > 0.0);
    for (var k = 0u; k < D; k = k + 1u) {
        out[o + k] = out[o + k] * inv;
    }
}

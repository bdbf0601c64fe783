// HMF, the homographic matching filter: for every (track, detection) pair,
//   HMF = (IoU(H(s->t) B_track, B_det) + IoU(H(t->s) B_det, B_track)) / 2,
// where a projected box is a quadrilateral and its IoU with the other (axis-aligned) box is exact:
// the quad is clipped by the box's four sides (Sutherland-Hodgman) and areas are shoelace sums.
// A projection with a corner at or behind the horizon (w <= 1e-6), a non-finite corner or a
// non-convex (or flipped) quad gives IoU 0 for that direction, never NaN.
// One invocation per pair, 16 x 16 pairs per workgroup; the output row is the track.
// CPU twin: hmf::hmf_matrix_cpu (f32, same order of operations).
// Entry point `pairs`: the same value for a list of candidate (track, detection) pairs (the
// sparse association), one invocation per pair; there p.first_track is the first pair of the
// chunk and p.rows the pairs in it. CPU twin: hmf::hmf_pairs_cpu.

// A TILE x TILE block of (detection, track) pairs per workgroup; mirrors homview::hmf::TILE.
const TILE: u32 = 16u;
// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs); the `pairs` entry point.
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    tracks: u32,
    dets: u32,
    first_track: u32, // chunking: this dispatch covers tracks first_track .. first_track + rows
    rows: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
// One track: its box l, t, r, b in its own frame s, H(s->t) and H(t->s) row-major. Mirrors
// homview::hmf::TrackInput (checked through naga).
struct TrackRecord {
    bbox: array<f32, 4>,
    fwd: array<f32, 9>,
    bwd: array<f32, 9>,
}

@group(0) @binding(1) var<storage, read> tracks: array<TrackRecord>;
// Per detection l, t, r, b.
@group(0) @binding(2) var<storage, read> dets: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> out: array<f32>;
// Entry point `pairs` only: (track, detection) index pairs, 2 u32 each.
@group(0) @binding(4) var<storage, read> pairs: array<u32>;

struct Quad {
    p0: vec2<f32>,
    p1: vec2<f32>,
    p2: vec2<f32>,
    p3: vec2<f32>,
    ok: bool,
}

fn project_point(h: array<f32, 9>, x: f32, y: f32) -> vec3<f32> {
    let u = h[0] * x + h[1] * y + h[2];
    let v = h[3] * x + h[4] * y + h[5];
    let w = h[6] * x + h[7] * y + h[8];
    return vec3<f32>(u, v, w);
}

fn finite(v: vec2<f32>) -> bool {
    // abs(NaN) < big is false, and so is abs(inf) < big.
    return abs(v.x) < 1e30 && abs(v.y) < 1e30;
}

fn cross2(o: vec2<f32>, a: vec2<f32>, b: vec2<f32>) -> f32 {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// Corners in the order (l,t), (r,t), (r,b), (l,b) through the homography `h`.
fn project_box(h: array<f32, 9>, l: f32, t: f32, r: f32, b: f32) -> Quad {
    var q: Quad;
    let a = project_point(h, l, t);
    let c = project_point(h, r, t);
    let d = project_point(h, r, b);
    let e = project_point(h, l, b);
    q.ok = a.z > 1e-6 && c.z > 1e-6 && d.z > 1e-6 && e.z > 1e-6;
    if (!q.ok) {
        return q;
    }
    q.p0 = a.xy / a.z;
    q.p1 = c.xy / c.z;
    q.p2 = d.xy / d.z;
    q.p3 = e.xy / e.z;
    q.ok = finite(q.p0) && finite(q.p1) && finite(q.p2) && finite(q.p3);
    if (q.ok) {
        q.ok = cross2(q.p0, q.p1, q.p2) > 0.0 && cross2(q.p1, q.p2, q.p3) > 0.0
            && cross2(q.p2, q.p3, q.p0) > 0.0 && cross2(q.p3, q.p0, q.p1) > 0.0;
    }
    return q;
}

fn shoelace4(q: Quad) -> f32 {
    return 0.5 * ((q.p0.x * q.p1.y - q.p1.x * q.p0.y) + (q.p1.x * q.p2.y - q.p2.x * q.p1.y)
        + (q.p2.x * q.p3.y - q.p3.x * q.p2.y) + (q.p3.x * q.p0.y - q.p0.x * q.p3.y));
}

// Signed distance of v inside the clip edge k of box (l, t, r, b): >= 0 is inside.
fn inside(v: vec2<f32>, k: u32, bx: vec4<f32>) -> f32 {
    switch k {
        case 0u: { return v.x - bx.x; }
        case 1u: { return bx.z - v.x; }
        case 2u: { return v.y - bx.y; }
        default: { return bx.w - v.y; }
    }
}

// Area of the quad clipped by the box.
fn clipped_area(q: Quad, bx: vec4<f32>) -> f32 {
    var poly: array<vec2<f32>, 8>;
    var next: array<vec2<f32>, 8>;
    poly[0] = q.p0;
    poly[1] = q.p1;
    poly[2] = q.p2;
    poly[3] = q.p3;
    var n = 4u;
    for (var k = 0u; k < 4u; k = k + 1u) {
        var m = 0u;
        for (var i = 0u; i < n; i = i + 1u) {
            let a = poly[i];
            let b = poly[(i + 1u) % n];
            let da = inside(a, k, bx);
            let db = inside(b, k, bx);
            if (da >= 0.0) {
                if (m < 8u) { next[m] = a; m = m + 1u; }
            }
            if ((da >= 0.0) != (db >= 0.0)) {
                let s = da / (da - db);
                if (m < 8u) { next[m] = a + (b - a) * s; m = m + 1u; }
            }
        }
        n = m;
        for (var i = 0u; i < n; i = i + 1u) {
            poly[i] = next[i];
        }
        if (n < 3u) {
            return 0.0;
        }
    }
    var area = 0.0;
    for (var i = 0u; i < n; i = i + 1u) {
        let a = poly[i];
        let b = poly[(i + 1u) % n];
        area = area + (a.x * b.y - b.x * a.y);
    }
    return max(0.5 * area, 0.0);
}

fn quad_iou(q: Quad, bx: vec4<f32>) -> f32 {
    if (!q.ok) {
        return 0.0;
    }
    // Most pairs are far apart: no overlap of the bounding boxes, no clipping needed.
    let lo = min(min(q.p0, q.p1), min(q.p2, q.p3));
    let hi = max(max(q.p0, q.p1), max(q.p2, q.p3));
    if (hi.x <= bx.x || hi.y <= bx.y || lo.x >= bx.z || lo.y >= bx.w) {
        return 0.0;
    }
    // Areas in coordinates relative to the box's top-left corner: the shoelace sums of
    // absolute coordinates (hundreds of pixels) lose a small box's area to cancellation, enough
    // (1e-4) for the kernel and its twin to order two candidates differently.
    let o = bx.xy;
    var rel: Quad;
    rel.p0 = q.p0 - o;
    rel.p1 = q.p1 - o;
    rel.p2 = q.p2 - o;
    rel.p3 = q.p3 - o;
    rel.ok = true;
    let size = bx.zw - o;
    let inter = clipped_area(rel, vec4<f32>(0.0, 0.0, size.x, size.y));
    let uni = shoelace4(rel) + size.x * size.y - inter;
    if (!(uni > 0.0)) {
        return 0.0;
    }
    return clamp(inter / uni, 0.0, 1.0);
}

@compute @workgroup_size(TILE, TILE, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let j = gid.x;
    let row = gid.y;
    let i = p.first_track + row;
    if (j >= p.dets || row >= p.rows || i >= p.tracks) {
        return;
    }
    out[row * p.dets + j] = hmf_of(i, j);
}

fn hmf_of(i: u32, j: u32) -> f32 {
    let tr = tracks[i];
    let track_box = vec4<f32>(tr.bbox[0], tr.bbox[1], tr.bbox[2], tr.bbox[3]);
    let det_box = dets[j];
    let fwd = project_box(tr.fwd, track_box.x, track_box.y, track_box.z, track_box.w);
    let bwd = project_box(tr.bwd, det_box.x, det_box.y, det_box.z, det_box.w);
    return 0.5 * (quad_iou(fwd, det_box) + quad_iou(bwd, track_box));
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn pairs_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = gid.x;
    if (k >= p.rows) {
        return;
    }
    let pk = p.first_track + k;
    let i = pairs[2u * pk];
    let j = pairs[2u * pk + 1u];
    if (i >= p.tracks || j >= p.dets) {
        out[k] = 0.0;
        return;
    }
    out[k] = hmf_of(i, j);
}

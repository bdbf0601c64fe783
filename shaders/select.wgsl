// 3x3 non-maximum suppression and the 4 strongest corners of each grid cell of one level.
// One invocation per cell scans the cell's scores in raster order. A pixel survives NMS when its
// score is > the 4 neighbours before it in raster order and >= the 4 after it, so exactly one
// pixel of an equal plateau survives. Ties between survivors go to the earlier pixel. Corners
// closer than `margin` to the border are skipped (the descriptor patch must fit).
// Output per slot (cell * 4 + k): position (x | y << 16) and score (0 = empty slot).
// CPU twin: features::fast::select_cpu.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    width: u32,
    height: u32,
    cell: u32,        // cell side in pixels of this level
    cells_x: u32,
    cells_y: u32,
    score_offset: u32,
    out_slot: u32,    // first slot of this level in `candidates`
    margin: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> scores: array<u32>;
// One corner slot: position (x | y << 16) and FAST score (0 = empty). Mirrors
// homview::features::fast::CandidateRecord (checked through naga).
struct CandidateRecord {
    pos: u32,
    score: u32,
}

@group(0) @binding(2) var<storage, read_write> candidates: array<CandidateRecord>;

fn s(x: u32, y: u32) -> u32 {
    return scores[p.score_offset + y * p.width + x];
}

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let cell = gid.x;
    if (cell >= p.cells_x * p.cells_y) {
        return;
    }
    let cx = cell % p.cells_x;
    let cy = cell / p.cells_x;
    let x0 = max(cx * p.cell, p.margin);
    let y0 = max(cy * p.cell, p.margin);
    let x1 = min((cx + 1u) * p.cell, p.width - min(p.margin, p.width));
    let y1 = min((cy + 1u) * p.cell, p.height - min(p.margin, p.height));
    // Best four, kept sorted: score b0 >= b1 >= b2 >= b3 with positions q0..q3.
    var b0 = 0u; var b1 = 0u; var b2 = 0u; var b3 = 0u;
    var q0 = 0u; var q1 = 0u; var q2 = 0u; var q3 = 0u;
    for (var y = y0; y < y1; y = y + 1u) {
        for (var x = x0; x < x1; x = x + 1u) {
            let v = s(x, y);
            if (v <= b3) {
                continue;
            }
            // margin >= 1 keeps the neighbours inside the level.
            let before = max(max(s(x - 1u, y - 1u), s(x, y - 1u)), max(s(x + 1u, y - 1u), s(x - 1u, y)));
            let after = max(max(s(x + 1u, y), s(x - 1u, y + 1u)), max(s(x, y + 1u), s(x + 1u, y + 1u)));
            if (v <= before || v < after) {
                continue;
            }
            let q = x | (y << 16u);
            if (v > b0) {
                b3 = b2; q3 = q2; b2 = b1; q2 = q1; b1 = b0; q1 = q0; b0 = v; q0 = q;
            } else if (v > b1) {
                b3 = b2; q3 = q2; b2 = b1; q2 = q1; b1 = v; q1 = q;
            } else if (v > b2) {
                b3 = b2; q3 = q2; b2 = v; q2 = q;
            } else {
                b3 = v; q3 = q;
            }
        }
    }
    let base = p.out_slot + cell * 4u;
    candidates[base + 0u] = CandidateRecord(q0, b0);
    candidates[base + 1u] = CandidateRecord(q1, b1);
    candidates[base + 2u] = CandidateRecord(q2, b2);
    candidates[base + 3u] = CandidateRecord(q3, b3);
}

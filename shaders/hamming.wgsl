// Brute-force 2-nearest-neighbour Hamming matching of 256-bit descriptors. One invocation per
// query; the workgroup walks the train set in tiles of 64 descriptors staged in workgroup memory,
// so each train descriptor is loaded from the storage buffer once per workgroup, not once per
// query. Output per query: best train index, best distance, second-best distance (257 = none).
// Ties keep the lower train index. CPU twin: features::matcher::match_cpu.

// Mirrors homview::gpu::WORKGROUP_SIZE (checked by tests/shaders.rs).
const WORKGROUP_SIZE: u32 = 64u;

struct Params {
    queries: u32,
    trains: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read> query: array<u32>;  // 8 words each
@group(0) @binding(2) var<storage, read> train: array<u32>;  // 8 words each
@group(0) @binding(3) var<storage, read_write> result: array<u32>; // 3 words each

// One train descriptor per invocation of the workgroup is staged per tile.
const TILE: u32 = WORKGROUP_SIZE;
var<workgroup> tile: array<vec4<u32>, 128>; // WORKGROUP_SIZE (64) descriptors x 2 vec4

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let qi = gid.x;
    let live = qi < p.queries;
    var q0 = vec4<u32>(0u);
    var q1 = vec4<u32>(0u);
    if (live) {
        let b = qi * 8u;
        q0 = vec4<u32>(query[b], query[b + 1u], query[b + 2u], query[b + 3u]);
        q1 = vec4<u32>(query[b + 4u], query[b + 5u], query[b + 6u], query[b + 7u]);
    }
    var best = 257u;
    var second = 257u;
    var best_i = 0xffffffffu;
    for (var start = 0u; start < p.trains; start = start + TILE) {
        let ti = start + li;
        if (ti < p.trains) {
            let b = ti * 8u;
            tile[2u * li] = vec4<u32>(train[b], train[b + 1u], train[b + 2u], train[b + 3u]);
            tile[2u * li + 1u] = vec4<u32>(train[b + 4u], train[b + 5u], train[b + 6u], train[b + 7u]);
        }
        workgroupBarrier();
        let n = min(TILE, p.trains - start);
        for (var k = 0u; k < n; k = k + 1u) {
            let c = countOneBits(q0 ^ tile[2u * k]) + countOneBits(q1 ^ tile[2u * k + 1u]);
            let d = c.x + c.y + c.z + c.w;
            if (d < best) {
                second = best;
                best = d;
                best_i = start + k;
            } else if (d < second) {
                second = d;
            }
        }
        workgroupBarrier();
    }
    if (live) {
        result[3u * qi] = best_i;
        result[3u * qi + 1u] = best;
        result[3u * qi + 2u] = second;
    }
}

// Brute-force 2-nearest-neighbour Hamming matching of 256-bit descriptors. Four queries per
// invocation (qa, qa + 64, qa + 128, qa + 192 of the workgroup's 256); the workgroup walks the
// train set in tiles of 64 descriptors staged in workgroup memory, so each train descriptor is
// loaded from the storage buffer once per workgroup and from workgroup memory once per four
// queries (3x faster than one query per invocation on lavapipe; the four are spelled out because
// a runtime-indexed array would spill). Output per query: best train index, best distance, second-best distance (257 = none).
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

// Running 2-NN of one query.
struct Best {
    best: u32,
    second: u32,
    index: u32,
}

fn offer(b: Best, d: u32, i: u32) -> Best {
    var r = b;
    if (d < r.best) {
        r.second = r.best;
        r.best = d;
        r.index = i;
    } else if (d < r.second) {
        r.second = d;
    }
    return r;
}

fn load_query(qi: u32) -> array<vec4<u32>, 2> {
    var q: array<vec4<u32>, 2>;
    if (qi < p.queries) {
        let b = qi * 8u;
        q[0] = vec4<u32>(query[b], query[b + 1u], query[b + 2u], query[b + 3u]);
        q[1] = vec4<u32>(query[b + 4u], query[b + 5u], query[b + 6u], query[b + 7u]);
    }
    return q;
}

fn store(qi: u32, b: Best) {
    if (qi < p.queries) {
        result[3u * qi] = b.index;
        result[3u * qi + 1u] = b.best;
        result[3u * qi + 2u] = b.second;
    }
}

// Queries per invocation; mirrors homview::features::matcher::QUERIES_PER_INVOCATION.
const QUERIES_PER_INVOCATION: u32 = 4u;

@compute @workgroup_size(WORKGROUP_SIZE, 1, 1)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    let qa = wid.x * QUERIES_PER_INVOCATION * WORKGROUP_SIZE + li;
    let qb = qa + WORKGROUP_SIZE;
    let qc = qb + WORKGROUP_SIZE;
    let qd = qc + WORKGROUP_SIZE;
    let a = load_query(qa);
    let b = load_query(qb);
    let c = load_query(qc);
    let d = load_query(qd);
    var ba = Best(257u, 257u, 0xffffffffu);
    var bb = Best(257u, 257u, 0xffffffffu);
    var bc = Best(257u, 257u, 0xffffffffu);
    var bd = Best(257u, 257u, 0xffffffffu);
    for (var start = 0u; start < p.trains; start = start + TILE) {
        let ti = start + li;
        if (ti < p.trains) {
            let o = ti * 8u;
            tile[2u * li] = vec4<u32>(train[o], train[o + 1u], train[o + 2u], train[o + 3u]);
            tile[2u * li + 1u] = vec4<u32>(train[o + 4u], train[o + 5u], train[o + 6u], train[o + 7u]);
        }
        workgroupBarrier();
        let n = min(TILE, p.trains - start);
        for (var k = 0u; k < n; k = k + 1u) {
            let t0 = tile[2u * k];
            let t1 = tile[2u * k + 1u];
            let ca = countOneBits(a[0] ^ t0) + countOneBits(a[1] ^ t1);
            let cb = countOneBits(b[0] ^ t0) + countOneBits(b[1] ^ t1);
            let cc = countOneBits(c[0] ^ t0) + countOneBits(c[1] ^ t1);
            let cd = countOneBits(d[0] ^ t0) + countOneBits(d[1] ^ t1);
            ba = offer(ba, ca.x + ca.y + ca.z + ca.w, start + k);
            bb = offer(bb, cb.x + cb.y + cb.z + cb.w, start + k);
            bc = offer(bc, cc.x + cc.y + cc.z + cc.w, start + k);
            bd = offer(bd, cd.x + cd.y + cd.z + cd.w, start + k);
        }
        workgroupBarrier();
    }
    store(qa, ba);
    store(qb, bb);
    store(qc, bc);
    store(qd, bd);
}

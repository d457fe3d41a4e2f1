// Entry point of the RK4 kernel for adapters with subgroups of at least 8 invocations (appended
// to rk4.wgsl by the host; needs wgpu's SUBGROUP feature). One step needs two table nodes (16
// floats): invocation l of each subgroup loads float l and l + 8, and `subgroupBroadcast` hands
// the values to the others. On SIMD-on-CPU drivers (lavapipe) this replaces 10–14 per-lane
// gathers per step with 2 (1.6x faster there); it is not used on GPUs, where the plain uniform
// reads of rk4_entry.wgsl are cheaper than shuffles.
// All invocations of a live workgroup are lanes of the batch (the host pads workgroups), so the
// broadcasts run in uniform control flow.

fn table_float(f: u32) -> f32 {
    if (TABLES_IN_UNIFORM) {
        return utables[f >> 2u][f & 3u];
    }
    return tables[f >> 2u][f & 3u];
}

// Float i of a node lives in invocation i of the subgroup.
fn broadcast_node(x: f32) -> Node {
    return node_from_floats(array<f32, 8>(
        subgroupBroadcast(x, 0u), subgroupBroadcast(x, 1u), subgroupBroadcast(x, 2u),
        subgroupBroadcast(x, 3u), subgroupBroadcast(x, 4u), subgroupBroadcast(x, 5u),
        subgroupBroadcast(x, 6u), subgroupBroadcast(x, 7u),
    ));
}

fn load_step(table_base: u32, n: u32, lane: u32) -> NodePair {
    let f = (table_base + NODE_VEC4S * n) * 4u + (lane % NODE_STRIDE);
    return NodePair(broadcast_node(table_float(f)), broadcast_node(table_float(f + NODE_STRIDE)));
}

@compute @workgroup_size(WG)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_invocation_id) lane: u32,
) {
    let first = (wid.x + wid.y * nwg.x) * WG;
    if (first >= chunk.lane_count) {
        return; // the whole workgroup: uniform
    }
    integrate(first, gid.x + gid.y * chunk.row_lanes, lane);
}

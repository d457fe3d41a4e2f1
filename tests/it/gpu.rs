//! The GPU engine against the f64 CPU reference (issue 4), plus shader checks that need no GPU.
//!
//! The GPU gate is `common::have_gpu`: without an adapter these tests print
//! `SKIPPED <test>: no GPU adapter` and pass, unless `GEARSWEEP_REQUIRE_GPU=1` (CI, with Mesa
//! lavapipe installed), then they fail.
//! `GEARSWEEP_ADAPTER=NAME` pins an adapter by name substring.

use gearsweep::bench::synthetic_table;
use gearsweep::integrators::cpu::{run_batch, run_batch_full};
use gearsweep::integrators::gpu::context::GpuContext;
use gearsweep::integrators::gpu::kernel::{
    shader_source, SYSTEM_PARAMS_F32_BYTES, SYSTEM_STATE_F32_BYTES, UNIFORM_TABLE_VEC4S,
};
use gearsweep::integrators::gpu::runner::{dispatch_plan, BatchLimits, LOOP_ITERATION_BUDGET};
use gearsweep::integrators::gpu::{GpuEngine, GpuOptions, TableMemory};
use gearsweep::integrators::{Batch, Control, Engine};
use gearsweep::model::layout::{
    self, LaneInputs, LaneParams, LaneState, SystemParams, SystemState, WgslStruct,
    LANE_PARAMS_F32_BYTES, LANE_STATE_F32_BYTES, MAX_PERIOD,
};
use gearsweep::model::{finalize, Metrics, NodeTable, Regime, Schedule};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

// ---------------------------------------------------------------------------------------------
// The switch and shared helpers
// ---------------------------------------------------------------------------------------------

/// A GPU engine with `opts`, or `None` (test skipped) when there is no adapter — a failure
/// instead when `GEARSWEEP_REQUIRE_GPU=1`.
fn gpu(opts: GpuOptions) -> Option<GpuEngine> {
    if !super::common::have_gpu() {
        return None;
    }
    let ctx = GpuContext::open(None).expect("the adapter the gate found");
    Some(GpuEngine::new(ctx, opts).expect("GPU engine"))
}

fn default_gpu() -> Option<GpuEngine> {
    gpu(GpuOptions::default())
}

/// Constant unit stiffness table (κ = 1, one slot) with the STE cosine column.
fn constant_table(m: u32) -> NodeTable {
    NodeTable::unit_constant(m)
}

/// Lane for speed ratio Ω, damping ξ, static deflection f [µm], backlash δ, STE amplitude A.
#[allow(clippy::too_many_arguments)]
fn lane(
    omega: f64,
    xi: f64,
    f: f64,
    delta: f64,
    ste: f64,
    q0: f64,
    table: u32,
    slots: u32,
) -> LaneParams<f64> {
    let inputs = LaneInputs {
        speed_ratio: omega,
        damping_ratio: xi,
        load_um: f,
        backlash_um: delta,
        ste_amplitude_um: ste,
        dte0_um: q0,
        velocity0: 0.0,
    };
    LaneParams::new(&inputs, table, slots)
}

fn sched(m: u32, t: u32, r: u32) -> Schedule {
    Schedule {
        steps_per_mesh: m,
        transient_mesh_cycles: t,
        record_mesh_cycles: r,
    }
}

fn metrics(batch: &Batch, states: &[LaneState<f64>]) -> Vec<Metrics> {
    states
        .iter()
        .zip(&batch.lanes)
        .map(|(s, p)| finalize(s, p, &batch.schedule, 1.0, 1.0))
        .collect()
}

fn cpu64(batch: &Batch) -> Vec<LaneState<f64>> {
    run_batch::<f64>(batch, &Control::default()).expect("CPU run")
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

// ---------------------------------------------------------------------------------------------
// No GPU needed: the shader validates, its structs match layout.rs, the plan is sound
// ---------------------------------------------------------------------------------------------

fn parsed_shader(subgroup: bool) -> naga::Module {
    let src = shader_source(UNIFORM_TABLE_VEC4S, subgroup);
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("rk4.wgsl: {}", e.emit_to_string(&src)))
}

#[test]
fn shader_validates_and_its_structs_match_layout_rs() {
    use naga::valid::{
        Capabilities, ShaderStages, SubgroupOperationSet, ValidationFlags, Validator,
    };
    let module = parsed_shader(false);
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("rk4.wgsl + rk4_entry.wgsl do not validate: {e:?}"));
    // The subgroup entry point validates with subgroups, and only with them.
    let sg = parsed_shader(true);
    Validator::new(ValidationFlags::all(), Capabilities::SUBGROUP)
        .subgroup_stages(ShaderStages::COMPUTE)
        .subgroup_operations(SubgroupOperationSet::all())
        .validate(&sg)
        .unwrap_or_else(|e| panic!("rk4.wgsl + rk4_entry_subgroup.wgsl do not validate: {e:?}"));
    assert!(
        Validator::new(ValidationFlags::all(), Capabilities::empty())
            .validate(&sg)
            .is_err()
    );
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    // Every member of the five shared structs: name, order, offset and size as in Rust.
    fn check_struct<S: WgslStruct>(
        module: &naga::Module,
        layouter: &naga::proc::Layouter,
        rust_size: usize,
    ) -> usize {
        let (h, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(S::NAME))
            .unwrap_or_else(|| panic!("no struct {}", S::NAME));
        assert_eq!(layouter[h].size as usize, rust_size, "{} size", S::NAME);
        let naga::TypeInner::Struct { members, .. } = &ty.inner else {
            panic!("{} is not a struct", S::NAME)
        };
        let rust = S::members();
        assert_eq!(members.len(), rust.len(), "{} member count", S::NAME);
        for (m, r) in members.iter().zip(&rust) {
            assert_eq!(m.name.as_deref(), Some(r.name), "{} member order", S::NAME);
            assert_eq!(m.offset as usize, r.offset, "{}.{} offset", S::NAME, r.name);
            let size = layouter[m.ty].size as usize;
            assert_eq!(size, r.size, "{}.{} size", S::NAME, r.name);
        }
        rust.len()
    }
    let n = check_struct::<LaneParams<f32>>(&module, &layouter, LANE_PARAMS_F32_BYTES)
        + check_struct::<LaneState<f32>>(&module, &layouter, LANE_STATE_F32_BYTES)
        + check_struct::<layout::ChunkUniform>(
            &module,
            &layouter,
            std::mem::size_of::<layout::ChunkUniform>(),
        )
        + check_struct::<SystemParams<f32>>(&module, &layouter, SYSTEM_PARAMS_F32_BYTES)
        + check_struct::<SystemState<f32>>(&module, &layouter, SYSTEM_STATE_F32_BYTES);
    assert_eq!(n, 13 + 25 + 8 + 9 + 4, "every member checked");
    // The shader's constants equal the Rust ones.
    let konst = |name: &str| -> f64 {
        let c = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no const {name}"))
            .1;
        match module.global_expressions[c.init] {
            naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
            naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
            ref e => panic!("{name}: {e:?}"),
        }
    };
    assert_eq!(konst("MAX_PERIOD"), MAX_PERIOD as f64);
    assert_eq!(konst("DRIVE"), layout::contact::DRIVE as f64);
    assert_eq!(konst("SEPARATED"), layout::contact::SEPARATED as f64);
    assert_eq!(konst("BACK"), layout::contact::BACK as f64);
    assert_eq!(konst("STATUS_DIVERGED"), layout::status::DIVERGED as f64);
    assert_eq!(konst("DIVERGED_SCALES"), layout::DIVERGED_SCALES);
    assert_eq!(konst("DIVERGED_FLOOR_UM"), layout::DIVERGED_FLOOR_UM);
    assert_eq!(konst("NODE_STRIDE"), layout::NODE_STRIDE as f64);
    assert_eq!(konst("NODE_VEC4S"), (layout::NODE_STRIDE / 4) as f64);
    assert_eq!(konst("MAX_DOF"), layout::MAX_DOF as f64);
    // Seven bindings in group 0, and the pipeline overrides.
    let mut bindings: Vec<u32> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| g.binding.as_ref().map(|b| b.group * 100 + b.binding))
        .collect();
    bindings.sort();
    assert_eq!(bindings, vec![0, 1, 2, 3, 4, 5, 6]);
    for name in ["WG", "SLOTS", "TABLES_IN_UNIFORM", "DOF"] {
        assert!(
            module
                .overrides
                .iter()
                .any(|(_, o)| o.name.as_deref() == Some(name)),
            "override {name}"
        );
    }
    // The uniform table copy has the size the host binds.
    assert_eq!(konst("UNIFORM_TABLE_VEC4S"), UNIFORM_TABLE_VEC4S as f64);
    assert!(
        shader_source(1024, false).contains("UNIFORM_TABLE_VEC4S: u32 = 1024u;"),
        "the host must be able to resize it"
    );
}

#[test]
fn plan_pads_table_groups_and_respects_limits() {
    let m = 16;
    let tables = vec![
        constant_table(m),
        synthetic_table(m, 1.54),
        constant_table(m),
    ];
    // 250 lanes cycling over the three tables (slots per table).
    let lanes: Vec<_> = (0..250)
        .map(|i| {
            lane(
                1.0,
                0.1,
                1.0,
                5.0,
                0.1,
                1.0,
                i % 3,
                if i % 3 == 1 { 2 } else { 1 },
            )
        })
        .collect();
    let batch = Batch {
        schedule: sched(m, 1, 1),
        tables,
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let limits = BatchLimits {
        workgroup_size: 32,
        max_binding_bytes: 1 << 27,
        max_buffer_bytes: 1 << 31,
        max_workgroups_per_dim: 65_535,
        max_batch_lanes: Some(64),
        max_chunk_steps: None,
        uniform_table_bytes: None,
    };
    let p = dispatch_plan(&batch, &limits).unwrap();
    // Every input lane appears once; groups are padded to multiples of 32.
    let mut seen: Vec<usize> = p.lanes.iter().flatten().copied().collect();
    seen.sort();
    assert_eq!(seen, (0..250).collect::<Vec<_>>());
    assert_eq!(p.lanes.len() % 32, 0);
    for wg in p.lanes.chunks(32).zip(p.source.chunks(32)) {
        let t: Vec<u32> = wg.1.iter().map(|&i| batch.lanes[i].table).collect();
        assert!(
            t.iter().all(|&x| x == t[0]),
            "workgroup mixes tables: {t:?}"
        );
    }
    // Batches cover the slots in order, hold ≤ 64 lanes and reference their tables' range.
    let mut next = 0;
    for b in &p.batches {
        assert_eq!(b.lanes.start, next);
        assert!(b.lanes.len() <= 64 && b.lanes.len() % 32 == 0);
        for &i in &p.source[b.lanes.clone()] {
            assert!(b.tables.contains(&(batch.lanes[i].table as usize)));
            assert_eq!(
                batch.lanes[i].slots, b.slots,
                "one slot count (pipeline) per batch"
            );
        }
        next = b.lanes.end;
    }
    assert_eq!(next, p.lanes.len());
    // The storage-binding limit alone: 128 MiB / 200 B per state = 671 088 lanes per batch.
    let lav = BatchLimits {
        max_batch_lanes: None,
        workgroup_size: 64,
        ..limits
    };
    assert_eq!(
        lav.lanes_per_batch(),
        (1 << 27) / LANE_STATE_F32_BYTES / 64 * 64
    );
    assert_eq!(lav.grid(100_000).unwrap(), (65_535, 2));
    // Loop-safe chunks stay below lavapipe's 65 535-iteration cap.
    for m in [4, 16, 250, 256, 4096] {
        let c = lav.chunk_steps(m, 4096) as u64;
        assert!(
            c + (c / m as u64 + 2) * 17 + 8 <= LOOP_ITERATION_BUDGET as u64,
            "M={m}: chunk {c}"
        );
    }
}

#[test]
fn plan_groups_lanes_by_table_and_coordinates() {
    // 300 lanes over two tables and D = 1..5, interleaved: every workgroup must hold one table
    // and one coordinate count, padded with the group's own lanes; every batch one pipeline.
    let m = 16;
    let lanes: Vec<_> = (0..300)
        .map(|i| lane(1.0, 0.1, 1.0, 5.0, 0.1, 1.0, (i % 2) as u32, 2))
        .collect();
    let systems: Vec<_> = (0..300)
        .map(|i| SystemParams {
            dof: 1 + (i / 2 % 5) as u32,
            ..Default::default()
        })
        .collect();
    let batch = Batch {
        schedule: sched(m, 1, 1),
        tables: vec![constant_table(m), synthetic_table(m, 1.54)],
        lanes,
        systems,
        groups: Default::default(),
    };
    let limits = BatchLimits {
        workgroup_size: 32,
        max_binding_bytes: 1 << 27,
        max_buffer_bytes: 1 << 31,
        max_workgroups_per_dim: 65_535,
        max_batch_lanes: Some(64),
        max_chunk_steps: None,
        uniform_table_bytes: None,
    };
    let p = dispatch_plan(&batch, &limits).unwrap();
    let mut seen: Vec<usize> = p.lanes.iter().flatten().copied().collect();
    seen.sort();
    assert_eq!(seen, (0..300).collect::<Vec<_>>());
    // 10 (table, D) groups of 30 lanes, each padded to 32.
    assert_eq!(p.lanes.len(), 10 * 32);
    for (slots, src) in p.lanes.chunks(32).zip(p.source.chunks(32)) {
        let key = |i: usize| (batch.lanes[i].table, batch.dof(i));
        assert!(
            src.iter().all(|&i| key(i) == key(src[0])),
            "workgroup mixes groups"
        );
        for (s, &i) in slots.iter().zip(src) {
            assert!(
                s.is_none_or(|s| s == i),
                "a lane runs another lane's parameters"
            );
        }
    }
    for b in &p.batches {
        for &i in &p.source[b.lanes.clone()] {
            assert_eq!((batch.lanes[i].slots, batch.dof(i)), (b.slots, b.dof));
            assert!(b.tables.contains(&(batch.lanes[i].table as usize)));
        }
    }
    let mut bad = batch.clone();
    bad.systems[7].dof = 6;
    assert!(dispatch_plan(&bad, &limits).is_err(), "6 coordinates");
}

// ---------------------------------------------------------------------------------------------
// Parity with the f64 CPU reference
// ---------------------------------------------------------------------------------------------

/// Asserts every metric of a periodic lane within 1e-3 relative (DTE quantities: of the DTE
/// amplitude; fractions and counts per cycle: absolute); returns the largest deviation.
fn assert_periodic_close(i: usize, c: &Metrics, g: &Metrics) -> f64 {
    assert_periodic_within(i, c, g, 1e-3)
}

/// [`assert_periodic_close`] with tolerance `tol`.
fn assert_periodic_within(i: usize, c: &Metrics, g: &Metrics, tol: f64) -> f64 {
    assert_eq!(c.regime, g.regime, "lane {i}: regime");
    assert_eq!(c.period, g.period, "lane {i}: period");
    assert!(g.converged, "lane {i}: not converged");
    let amp = c.dte_pp_um.max(1e-3 * c.dte_mean_um.abs());
    let checks = [
        ("dte_mean_um", c.dte_mean_um, g.dte_mean_um, amp),
        ("dte_rms_um", c.dte_rms_um, g.dte_rms_um, amp),
        ("dte_pp_um", c.dte_pp_um, g.dte_pp_um, amp),
        ("dte_min_um", c.dte_min_um, g.dte_min_um, amp),
        ("dte_max_um", c.dte_max_um, g.dte_max_um, amp),
        (
            "dynamic_factor",
            c.dynamic_factor,
            g.dynamic_factor,
            c.dynamic_factor.abs(),
        ),
        (
            "separation_fraction",
            c.separation_fraction,
            g.separation_fraction,
            1.0,
        ),
        (
            "backside_fraction",
            c.backside_fraction,
            g.backside_fraction,
            1.0,
        ),
        (
            "impacts_per_cycle",
            c.impacts_per_cycle,
            g.impacts_per_cycle,
            c.impacts_per_cycle.max(1.0),
        ),
    ];
    let mut worst: f64 = 0.0;
    for (name, x, y, scale) in checks {
        let d = rel(x, y, scale);
        assert!(
            d <= tol,
            "lane {i} {name}: cpu {x} gpu {y} (deviation {d:.2e} of {scale})"
        );
        worst = worst.max(d);
    }
    worst
}

#[test]
fn periodic_regimes_match_the_f64_cpu_within_1e3() {
    let Some(mut gpu) = default_gpu() else { return };
    // Two-slot ε = 1.54 table; speeds around the primary resonance and its superharmonic,
    // STE amplitudes from small (contact kept) to large (periodic single-sided impacts).
    let m = 128;
    let mut lanes = Vec::new();
    for &omega in &[0.3, 0.45, 0.6, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5] {
        for &ste in &[0.05, 0.15, 0.3, 0.6, 1.0] {
            lanes.push(lane(omega, 0.08, 1.0, 20.0, ste, 1.0, 0, 2));
        }
    }
    let batch = Batch {
        schedule: sched(m, 300, 100),
        tables: vec![synthetic_table(m, 1.54)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let cpu = metrics(&batch, &cpu64(&batch));
    let got = metrics(&batch, &gpu.run(&batch, &Control::default()).unwrap());
    let (mut n_none, mut n_single, mut worst) = (0, 0, 0.0f64);
    for (i, (c, g)) in cpu.iter().zip(&got).enumerate() {
        if c.period == 0 || c.regime == Regime::DoubleSided {
            continue; // not a periodic no-impact / single-sided response
        }
        match c.regime {
            Regime::NoImpact => n_none += 1,
            _ => n_single += 1,
        }
        worst = worst.max(assert_periodic_close(i, c, g));
    }
    eprintln!("periodic parity: {n_none} no-impact + {n_single} single-sided lanes, worst deviation {worst:.2e}");
    assert!(
        n_none >= 10 && n_single >= 5,
        "too few periodic cases: {n_none} no-impact, {n_single} single-sided"
    );
}

/// A 3-slot table whose slots differ in stiffness and unloaded gap (checks the node packing:
/// a slot or component read from the wrong float changes the response).
fn three_slot_table(m: u32) -> NodeTable {
    use std::f64::consts::TAU;
    NodeTable::build(
        m,
        1.0,
        &|phi: f64| {
            [
                0.5 + 0.2 * (TAU * phi).sin(),
                0.3 + 0.1 * (TAU * phi).cos(),
                0.2 + 0.05 * (2.0 * TAU * phi).sin(),
            ]
        },
        &|phi: f64| [0.05 * (TAU * phi).sin(), -0.03 * (TAU * phi).cos(), 0.02],
    )
}

#[test]
fn f32_cpu_engine_mirrors_the_shader() {
    let Some(mut gpu) = default_gpu() else { return };
    // The f32 CPU engine runs kernel.rs, the GPU the shader; the two have one structure, one
    // table layout and one lane layout. They are not bit-identical on lavapipe (its LLVM
    // rounds some steps differently by one ulp — measured: the states of 1 of 4 lanes differ
    // by 1 ulp after one mesh cycle), so the claim tested is: periodic lanes within 1e-5 of
    // the DTE amplitude on every metric (measured worst 8.4e-6, in dte_rms from the f32
    // sums), and the same regime and period on every impacting lane.
    let m = 128;
    let mut lanes = Vec::new();
    for (table, slots) in [(0u32, 2u32), (1, 3)] {
        for &omega in &[0.3, 0.45, 0.6, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5] {
            for &ste in &[0.05, 0.15, 0.3, 0.6, 1.0] {
                lanes.push(lane(omega, 0.08, 1.0, 20.0, ste, 1.0, table, slots));
            }
        }
    }
    // An impacting grid: backlash 1 µm, light damping, STE up to 2 µm.
    for a in 0..20 {
        for w in 0..30 {
            let omega = 0.3 + 1.2 * w as f64 / 29.0;
            let ste = 0.05 + 2.0 * a as f64 / 19.0;
            lanes.push(lane(
                omega,
                0.02,
                1.0,
                1.0,
                ste,
                1.0,
                (a % 2) as u32,
                2 + (a % 2) as u32,
            ));
        }
    }
    let batch = Batch {
        schedule: sched(m, 200, 100),
        tables: vec![synthetic_table(m, 1.54), three_slot_table(m)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let c32 = metrics(
        &batch,
        &run_batch::<f32>(&batch, &Control::default()).unwrap(),
    );
    let got = metrics(&batch, &gpu.run(&batch, &Control::default()).unwrap());
    let (mut periodic, mut impacting, mut worst) = (0, 0, 0.0f64);
    let mut differ = Vec::new();
    for (i, (c, g)) in c32.iter().zip(&got).enumerate() {
        assert_eq!(c.converged, g.converged, "lane {i}: divergence flag");
        if !c.converged {
            continue;
        }
        if c.regime != Regime::NoImpact {
            impacting += 1;
            if (c.regime, c.period) != (g.regime, g.period) {
                differ.push((i, c.regime, c.period, g.regime, g.period));
            }
        }
        if c.period != 0 && c.regime != Regime::DoubleSided && c.period == g.period {
            periodic += 1;
            worst = worst.max(assert_periodic_within(i, c, g, 1e-5));
        }
    }
    eprintln!(
        "f32 mirror: {periodic} periodic lanes, worst deviation {worst:.2e}; {impacting} impacting lanes, {} differ in regime or period",
        differ.len()
    );
    assert!(
        periodic >= 30 && impacting >= 200,
        "{periodic} periodic, {impacting} impacting"
    );
    assert!(differ.is_empty(), "impacting lanes that differ: {differ:?}");
}

#[test]
fn impact_grid_statistics_agree_with_the_f64_cpu() {
    let Some(mut gpu) = default_gpu() else { return };
    // 60 speeds Ω = 0.3..1.5 × 50 STE amplitudes 0.05..2.05 µm, backlash 1 µm, ξ = 0.02: no
    // impact, single- and double-sided impacts, subharmonic and aperiodic (chaotic) responses,
    // and parametrically unstable lanes that must diverge on both engines.
    let (nw, na) = (60usize, 50usize);
    let m = 128;
    let mut lanes = Vec::new();
    for a in 0..na {
        for w in 0..nw {
            let omega = 0.3 + 1.2 * w as f64 / (nw - 1) as f64;
            let ste = 0.05 + 2.0 * a as f64 / (na - 1) as f64;
            lanes.push(lane(omega, 0.02, 1.0, 1.0, ste, 1.0, 0, 2));
        }
    }
    let batch = Batch {
        schedule: sched(m, 200, 100),
        tables: vec![synthetic_table(m, 1.54)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let cpu = metrics(&batch, &cpu64(&batch));
    let got = metrics(&batch, &gpu.run(&batch, &Control::default()).unwrap());
    let at = |w: usize, a: usize| a * nw + w;
    let mut disagree = 0;
    let mut off_boundary = Vec::new();
    let (mut both_periodic, mut worst_df, mut worst_rms, mut worst_sep) =
        (0, 0.0f64, 0.0f64, 0.0f64);
    let mut counts = [0usize; 3];
    let mut diverged = 0;
    let aperiodic = cpu.iter().filter(|c| c.converged && c.period == 0).count();
    for a in 0..na {
        for w in 0..nw {
            let (c, g) = (&cpu[at(w, a)], &got[at(w, a)]);
            assert_eq!(g.converged, c.converged, "lane ({w}, {a}): divergence flag");
            if !c.converged {
                diverged += 1;
                continue;
            }
            counts[c.regime as usize] += 1;
            if c.regime != g.regime {
                disagree += 1;
                // "Next to a regime boundary": a grid neighbour (8-neighbourhood) has, in the CPU
                // result, the regime the GPU found here.
                let near = (a.saturating_sub(1)..=(a + 1).min(na - 1))
                    .flat_map(|aa| {
                        (w.saturating_sub(1)..=(w + 1).min(nw - 1)).map(move |ww| (ww, aa))
                    })
                    .any(|(ww, aa)| cpu[at(ww, aa)].regime == g.regime);
                if !near {
                    off_boundary.push((w, a, c.regime, g.regime));
                }
                continue;
            }
            if c.period != 0 && c.period == g.period {
                both_periodic += 1;
                worst_df = worst_df.max(rel(c.dynamic_factor, g.dynamic_factor, c.dynamic_factor));
                worst_rms = worst_rms.max(rel(c.dte_rms_um, g.dte_rms_um, c.dte_rms_um.max(1e-3)));
                // The fraction is counted at step resolution: each contact change may move by one
                // step (1/M of a cycle) between f32 and f64 when the orbit grazes a flank.
                let sep_scale =
                    c.separation_fraction + 2.0 * c.impacts_per_cycle.max(1.0) / (0.03 * m as f64);
                worst_sep =
                    worst_sep.max(rel(c.separation_fraction, g.separation_fraction, sep_scale));
            }
        }
    }
    let n = cpu.len() - diverged;
    eprintln!("impact grid: {diverged} lanes diverged on both engines, {aperiodic} aperiodic (no period ≤ 16) on the CPU");
    let agreement = 1.0 - disagree as f64 / n as f64;
    eprintln!(
        "impact grid: {n} lanes (CPU: {} no-impact, {} single-sided, {} double-sided); regime agreement {:.2} % ({disagree} differ, {} off a boundary); \
         {both_periodic} agree on a periodic response: max rel dev dynamic_factor {worst_df:.2e}, dte_rms {worst_rms:.2e}, separation_fraction {worst_sep:.2e}",
        counts[0],
        counts[1],
        counts[2],
        100.0 * agreement,
        off_boundary.len()
    );
    assert!(
        counts.iter().all(|&c| c >= 100),
        "the grid should cover all three regimes: {counts:?}"
    );
    assert!(agreement >= 0.99, "regime agreement {agreement}");
    assert!(
        off_boundary.is_empty(),
        "disagreements away from regime boundaries: {off_boundary:?}"
    );
    assert!(
        aperiodic >= 10 && both_periodic >= n / 2,
        "{aperiodic} aperiodic, {both_periodic} periodic on both"
    );
    assert!(
        worst_df <= 0.03 && worst_rms <= 0.03 && worst_sep <= 0.03,
        "periodic statistics differ by more than 3 %"
    );
}

#[test]
fn more_than_65535_steps_per_lane_match_the_cpu() {
    let Some(mut gpu) = default_gpu() else { return };
    // 102 400 steps per lane (lavapipe would stop a single loop at 65 535).
    let m = 256;
    let lanes = vec![
        lane(0.7, 0.05, 1.0, 20.0, 0.2, 1.5, 0, 2),
        lane(1.05, 0.08, 1.0, 20.0, 0.6, 0.0, 0, 2),
    ];
    let batch = Batch {
        schedule: sched(m, 300, 100),
        tables: vec![synthetic_table(m, 1.54)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    assert!(batch.schedule.total_steps() > 65_535);
    let cpu_states = cpu64(&batch);
    let gpu_states = gpu.run(&batch, &Control::default()).unwrap();
    for (i, (c, g)) in cpu_states.iter().zip(&gpu_states).enumerate() {
        // Every mesh cycle of the record window was integrated and sampled.
        assert_eq!(
            g.poincare,
            batch.schedule.record_mesh_cycles + 1,
            "lane {i}: Poincaré samples"
        );
        assert_eq!(g.n_separated, c.n_separated, "lane {i}");
        // The final state lies on the CPU's periodic orbit at the same phase.
        let amp = c.max_um - c.min_um;
        assert!(
            (g.q - c.q).abs() <= 1e-3 * amp,
            "lane {i}: q cpu {} gpu {}",
            c.q,
            g.q
        );
    }
    let cm = metrics(&batch, &cpu_states);
    let gm = metrics(&batch, &gpu_states);
    for (i, (c, g)) in cm.iter().zip(&gm).enumerate() {
        assert_periodic_close(i, c, g);
    }
    // Chunking is invisible: 1 000-step dispatches give bit-identical states.
    let mut small = gpu_with(GpuOptions {
        max_chunk_steps: Some(1000),
        ..Default::default()
    });
    let again = small.run(&batch, &Control::default()).unwrap();
    assert_eq!(again, gpu_states, "chunk size changed the results");
}

fn gpu_with(opts: GpuOptions) -> GpuEngine {
    gpu(opts).expect("adapter vanished")
}

#[test]
fn a_million_lanes_in_a_2d_grid_and_several_batches() {
    // Workgroup size 8: 1 048 576 lanes are 131 072 workgroups, more than 65 535 in one
    // dimension; the 200-byte states exceed lavapipe's 128 MiB storage binding, so several batches.
    let Some(mut gpu) = gpu(GpuOptions {
        workgroup_size: 8,
        ..Default::default()
    }) else {
        return;
    };
    let n = 1 << 20;
    let m = 8;
    let lanes: Vec<_> = (0..n)
        .map(|i| {
            lane(
                0.5 + (i % 1000) as f64 * 1e-3,
                0.1,
                1.0,
                3.0,
                0.3,
                1.0 + (i / 1000) as f64 * 1e-3,
                0,
                1,
            )
        })
        .collect();
    let batch = Batch {
        schedule: sched(m, 1, 1),
        tables: vec![constant_table(m)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let limits = *gpu.limits();
    assert!(n > 65_535 * limits.workgroup_size as usize);
    let p = dispatch_plan(&batch, &limits).unwrap();
    eprintln!(
        "million lanes: {} batches of ≤ {} lanes (storage binding {} B), grid {:?}",
        p.batches.len(),
        limits.lanes_per_batch(),
        limits.max_binding_bytes,
        limits.grid((p.batches[0].lanes.len() / 8) as u32).unwrap()
    );
    let t = std::time::Instant::now();
    let got = gpu.run(&batch, &Control::default()).unwrap();
    eprintln!("million lanes: GPU run {:.2} s", t.elapsed().as_secs_f64());
    let cpu = cpu64(&batch);
    let mut worst = 0.0f64;
    for (i, (c, g)) in cpu.iter().zip(&got).enumerate() {
        assert_eq!(g.status, 0, "lane {i}");
        assert_eq!(g.poincare, 2, "lane {i}: not integrated");
        let d = (c.q - g.q)
            .abs()
            .max((c.v - g.v).abs() * 1e-2)
            .max((c.sum - g.sum).abs());
        worst = worst.max(d);
        assert!(
            d < 1e-4,
            "lane {i}: cpu q {} v {} gpu q {} v {}",
            c.q,
            c.v,
            g.q,
            g.v
        );
    }
    eprintln!("million lanes: worst |Δ| {worst:.2e} µm");
}

#[test]
fn many_tables_small_batches_and_input_order() {
    let opts = GpuOptions {
        workgroup_size: 32,
        max_batch_lanes: Some(96),
        max_chunk_steps: Some(300),
        tables: TableMemory::Uniform,
        subgroup_loads: None,
    };
    let Some(mut gpu) = gpu(opts) else { return };
    let m = 64;
    let mut t2 = synthetic_table(m, 1.3);
    for x in t2.data.chunks_mut(8) {
        x[3] = -0.2; // a profile deviation on slot 1
    }
    let tables = vec![
        constant_table(m),
        synthetic_table(m, 1.54),
        t2,
        constant_table(m),
    ];
    let lanes: Vec<_> = (0..700)
        .map(|i| {
            let t = [2, 0, 3, 1][i % 4];
            lane(
                0.5 + 0.001 * i as f64,
                0.1,
                1.0,
                10.0,
                0.2,
                1.0,
                t,
                if t == 0 || t == 3 { 1 } else { 2 },
            )
        })
        .collect();
    let batch = Batch {
        schedule: sched(m, 20, 10),
        tables,
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    assert!(dispatch_plan(&batch, gpu.limits()).unwrap().batches.len() >= 8);
    let got = gpu.run(&batch, &Control::default()).unwrap();
    let cpu = cpu64(&batch);
    for (i, (c, g)) in cpu.iter().zip(&got).enumerate() {
        let amp = (c.max_um - c.min_um).max(1e-2);
        assert!(
            (c.q - g.q).abs() < 1e-4 * amp.max(c.q.abs()),
            "lane {i}: cpu {} gpu {}",
            c.q,
            g.q
        );
        assert_eq!(g.poincare, 11);
    }
    // Same numbers without the batch and chunk caps, with the tables read from storage.
    let mut plain = gpu_with(GpuOptions {
        workgroup_size: 32,
        tables: TableMemory::Storage,
        ..Default::default()
    });
    assert_eq!(plain.run(&batch, &Control::default()).unwrap(), got);
    let mut uniform_plain = gpu_with(GpuOptions {
        workgroup_size: 32,
        tables: TableMemory::Uniform,
        subgroup_loads: Some(false),
        ..Default::default()
    });
    assert_eq!(uniform_plain.run(&batch, &Control::default()).unwrap(), got);
}

#[test]
fn divergent_lanes_are_flagged_not_written_as_numbers() {
    let Some(mut gpu) = default_gpu() else { return };
    let m = 32;
    let mut unstable = lane(1.0, 0.1, 1.0, 5.0, 0.1, 1.0, 0, 1);
    unstable.damping_gain = -3.0; // negative damping: grows e^{1.5 τ}
    let mut nan = lane(1.0, 0.1, 1.0, 5.0, 0.1, 1.0, 0, 1);
    nan.load_um = f64::NAN;
    let ok = lane(1.0, 0.1, 1.0, 5.0, 0.1, 1.0, 0, 1);
    let batch = Batch {
        schedule: sched(m, 20, 10),
        tables: vec![constant_table(m)],
        lanes: vec![unstable, ok, nan],
        systems: Vec::new(),
        groups: Default::default(),
    };
    let st = gpu.run(&batch, &Control::default()).unwrap();
    let ms = metrics(&batch, &st);
    assert_eq!(st[0].status, layout::status::DIVERGED);
    assert_eq!(st[2].status, layout::status::DIVERGED);
    assert_eq!(st[1].status, layout::status::OK);
    assert!(!ms[0].converged && !ms[2].converged && ms[1].converged);
}

#[test]
fn progress_adds_up_and_cancellation_stops_between_chunks() {
    let Some(mut gpu) = gpu(GpuOptions {
        max_chunk_steps: Some(500),
        ..Default::default()
    }) else {
        return;
    };
    let m = 50;
    let lanes: Vec<_> = (0..100)
        .map(|i| lane(0.5 + 0.01 * i as f64, 0.1, 1.0, 5.0, 0.2, 1.0, 0, 1))
        .collect();
    let batch = Batch {
        schedule: sched(m, 40, 20),
        tables: vec![constant_table(m)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let done = AtomicU64::new(0);
    let calls = AtomicU64::new(0);
    let progress = |n: u64| {
        done.fetch_add(n, Ordering::Relaxed);
        calls.fetch_add(1, Ordering::Relaxed);
    };
    gpu.run(
        &batch,
        &Control {
            progress: Some(&progress),
            cancel: None,
        },
    )
    .unwrap();
    assert_eq!(
        done.load(Ordering::Relaxed),
        batch.lane_steps(),
        "padding lanes must not count"
    );
    assert_eq!(calls.load(Ordering::Relaxed), 6); // 3000 steps in 500-step chunks
    let cancel = AtomicBool::new(false);
    let stop = |_: u64| cancel.store(true, Ordering::Relaxed);
    let r = gpu.run(
        &batch,
        &Control {
            progress: Some(&stop),
            cancel: Some(&cancel),
        },
    );
    assert!(matches!(r, Err(gearsweep::Error::Cancelled)), "{r:?}");
    // The engine is still usable after a cancelled run.
    assert!(gpu.run(&batch, &Control::default()).is_ok());
}

#[test]
fn simulate_backend_gpu_prints_the_cpu_metrics() {
    if !super::common::have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case.toml");
    std::fs::write(
        &case,
        r#"
[pair]
teeth = [18, 29]
module_mm = 3.0
profile_shift = [0.8, -0.66]
pressure_angle_deg = 20.0
face_width_mm = 12.0
[material]
youngs_modulus_gpa = 206.0
poisson_ratio = 0.3
density_kg_m3 = 7850.0
[dynamics]
natural_frequency_hz = 4419.0
damping_ratio = 0.05
[operating]
speed_ratio = 0.95
load_n_per_mm = 10.0
backlash_um = 20.0
[excitation]
ste_amplitude_um = 2.0
[stiffness]
model = "constant"
mean_n_per_um = 14.0
"#,
    )
    .unwrap();
    let json = |backend: &str| -> serde_json::Value {
        let out = std::process::Command::new(super::common::BIN)
            .args([
                "simulate",
                case.to_str().unwrap(),
                "--json",
                "--backend",
                backend,
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "simulate --backend {backend}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (c, g) = (json("cpu"), json("gpu"));
    assert!(
        g["backend"].as_str().unwrap().starts_with("gpu"),
        "{}",
        g["backend"]
    );
    assert_eq!(c["regime"], g["regime"]);
    assert_eq!(c["period"], g["period"]);
    let amp = c["dte_pp_um"].as_f64().unwrap();
    for k in [
        "dte_mean_um",
        "dte_rms_um",
        "dte_pp_um",
        "dte_min_um",
        "dte_max_um",
    ] {
        let (x, y) = (c[k].as_f64().unwrap(), g[k].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-3 * amp, "{k}: cpu {x} gpu {y}");
    }
    for k in [
        "dynamic_factor",
        "separation_fraction",
        "backside_fraction",
        "impacts_per_cycle",
    ] {
        let (x, y) = (c[k].as_f64().unwrap(), g[k].as_f64().unwrap());
        assert!(
            (x - y).abs() <= 1e-3 * x.abs().max(1.0),
            "{k}: cpu {x} gpu {y}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Lumped systems ([system]): D = 2..=5 coordinates per lane
// ---------------------------------------------------------------------------------------------

/// The `[system]` variants of the parity tests: name, TOML body, coordinates D.
const SYSTEMS: [(&str, &str, u32); 7] = [
    ("sdof", "", 1),
    (
        "input shaft",
        "motor_inertia_kg_m2 = 0.01\ninput_shaft_stiffness_nm_per_rad = 2e5\n",
        2,
    ),
    (
        "two shafts",
        "motor_inertia_kg_m2 = 0.01\ninput_shaft_stiffness_nm_per_rad = 2e5\n\
         load_inertia_kg_m2 = 0.05\noutput_shaft_stiffness_nm_per_rad = 5e5\n",
        3,
    ),
    ("bearings", "bearing_stiffness_n_per_um = [400, 500]\n", 3),
    (
        "two shafts, pinion bearing",
        "motor_inertia_kg_m2 = 0.01\ninput_shaft_stiffness_nm_per_rad = 2e5\n\
         load_inertia_kg_m2 = 0.05\noutput_shaft_stiffness_nm_per_rad = 5e5\n\
         bearing_stiffness_n_per_um = [400, inf]\n",
        4,
    ),
    (
        "full",
        "motor_inertia_kg_m2 = 0.01\ninput_shaft_stiffness_nm_per_rad = 2e5\n\
         load_inertia_kg_m2 = 0.05\noutput_shaft_stiffness_nm_per_rad = 5e5\n\
         bearing_stiffness_n_per_um = [400, 500]\n",
        5,
    ),
    (
        "full, bearing clearance",
        "motor_inertia_kg_m2 = 0.01\ninput_shaft_stiffness_nm_per_rad = 2e5\n\
         load_inertia_kg_m2 = 0.05\noutput_shaft_stiffness_nm_per_rad = 5e5\n\
         bearing_stiffness_n_per_um = [400, 500]\nbearing_clearance_um = [5, 5]\n",
        5,
    ),
];

/// GP1 (`sweeps/pairs/gp1.toml`) at 10 N/mm, ξ = 0.05, 20 µm backlash and a 0.5 µm harmonic
/// STE (a lane may change it), with `[system]` body `system` (none when empty), loaded through `Case::load`.
fn system_case(dir: &std::path::Path, name: &str, system: &str) -> gearsweep::case::Case {
    let pair = super::common::repo("sweeps/pairs/gp1.toml");
    let mut toml = format!(
        "pair = {:?}\n\
         [dynamics]\ndamping_ratio = 0.05\n\
         [operating]\nspeed_ratio = 1.0\nload_n_per_mm = 10.0\nbacklash_um = 20.0\n\
         [excitation]\nste_amplitude_um = 0.5\n\
         [integration]\nsteps_per_mesh = 256\n",
        pair.to_str().unwrap()
    );
    if !system.is_empty() {
        toml += &format!("[system]\n{system}");
    }
    let path = dir.join(format!("{}.toml", name.replace([' ', ','], "_")));
    std::fs::write(&path, toml).unwrap();
    gearsweep::case::Case::load(&path, &[]).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A batch of every [`SYSTEMS`] variant (variant v on table v mod 2, both GP1's) at each speed
/// ratio of `speeds` and STE amplitude of `stes`, lanes and system parameters built as a sweep would: `LaneParams` from the
/// case's operating point at that speed, `SystemParams` from `SystemModel::lane` with the same
/// initial x_d and rate. Returns the batch and, per lane, (variant, f_mesh, f_n, Ω).
fn system_batch(
    speeds: &[f64],
    stes: &[f64],
    sched: Schedule,
) -> (Batch, Vec<(usize, f64, f64, f64)>) {
    use gearsweep::model::Speed;
    let dir = tempfile::tempdir().unwrap();
    let mut batch = Batch {
        schedule: sched,
        tables: Vec::new(),
        lanes: Vec::new(),
        systems: Vec::new(),
        groups: Default::default(),
    };
    let mut info = Vec::new();
    for (v, (name, body, dof)) in SYSTEMS.iter().enumerate() {
        let case = system_case(dir.path(), name, body);
        let nodes = case.pair.node_table(sched.steps_per_mesh).unwrap();
        // Two tables (both GP1's), each shared by variants of different D.
        let table = (v % 2) as u32;
        if batch.tables.len() <= v % 2 {
            batch.tables.push(nodes.clone());
        }
        for (&ste, &omega) in stes.iter().flat_map(|a| speeds.iter().map(move |w| (a, w))) {
            let mut point = case.point;
            point.speed = Speed::Ratio(omega);
            point.ste_amplitude_um = ste;
            let lane = point.lane_params(&case.pair, &nodes, table);
            let f_mesh = point.mesh_frequency_hz(&case.pair);
            let sys = match &case.pair.system {
                Some(s) => s.model.lane(
                    f_mesh,
                    point.normal_load_n(&case.pair),
                    point.damping_ratio,
                    lane.dte0_um,
                    lane.velocity0,
                ),
                None => SystemParams {
                    dof: 1,
                    ..Default::default()
                },
            };
            assert_eq!(sys.dof, *dof, "{name}: coordinates");
            batch.lanes.push(lane);
            batch.systems.push(sys);
            info.push((v, f_mesh, case.pair.natural_frequency_hz(), omega));
        }
    }
    (batch, info)
}

/// Largest deviation of the x_d metrics (mean, rms, min, max) relative to the DTE scale
/// max(pp, |mean|) of `c`, and of the element-force extremes (elements 1..D) relative to each
/// element's scale max(|φ_s|, max − min) of `cs`.
fn system_deviation(
    (c, cs): (&Metrics, &SystemState<f64>),
    (g, gs): (&Metrics, &SystemState<f64>),
    sp: &SystemParams<f64>,
) -> (f64, f64) {
    let scale = c.dte_pp_um.max(c.dte_mean_um.abs());
    let dx = [
        (c.dte_mean_um, g.dte_mean_um),
        (c.dte_rms_um, g.dte_rms_um),
        (c.dte_min_um, g.dte_min_um),
        (c.dte_max_um, g.dte_max_um),
    ]
    .iter()
    .map(|&(x, y)| rel(x, y, scale))
    .fold(0.0, f64::max);
    let df = (1..sp.dof as usize)
        .flat_map(|e| {
            let scale = sp.static_force[e]
                .abs()
                .max(cs.force_max[e] - cs.force_min[e]);
            [
                rel(cs.force_min[e], gs.force_min[e], scale),
                rel(cs.force_max[e], gs.force_max[e], scale),
            ]
        })
        .fold(0.0, f64::max);
    (dx, df)
}

/// Lane classes of the system parity test: contact kept (no impact), periodic with impacts,
/// aperiodic with impacts (chaotic, or a response still drifting at the end of the window).
fn system_class(c: &Metrics) -> usize {
    match (c.regime, c.period) {
        (Regime::NoImpact, _) => 0,
        (_, 0) => 2,
        _ => 1,
    }
}

/// Lanes with a lumped system on the GPU against the f64 CPU engine: GP1 with [`SYSTEMS`]
/// (D = 1..5, one variant with bearing clearances) at six speed ratios 0.5..1.5 and two STE
/// amplitudes (84 lanes; lanes of different D share a table, so the plan groups by table and
/// coordinate count), over 400 mesh cycles × 256 steps = 102 400 steps per lane: three
/// dispatches of ≤ 47 k steps, each invocation running well over 65 535 loop iterations in all
/// (lavapipe would cut a dispatch short if the coordinate loops were not unrolled); then the
/// same on 1 000-step dispatches, and with the portable entry point reading the tables from
/// storage, which must all give bit-identical states.
///
/// Measured on lavapipe (Mesa 22.3.6, LLVM 15), worst deviation from the f64 CPU, x_d metrics
/// (of the DTE scale max(pp, |mean|)) / element-force extremes (of max(|φ_s|, max − min)):
/// - 42 lanes that keep contact: 2.9e-5 / 4.6e-5 (asserted ≤ 1e-4);
/// - 14 periodic lanes with impacts (D ≤ 3): 3.7e-6 / 9.3e-6 (asserted ≤ 1e-4);
/// - 28 aperiodic lanes with impacts: up to 6.9e-2 / 1.3e-1, as chaos or an unsettled drift
///   amplifies f32 rounding. Every lane with impacts and both shafts (D = 3 "two shafts", 4, 5)
///   is among them: the motor–load torsional mode (387–455 Hz) has a modal damping ratio of
///   only 1.5e-3..2.3e-3 (element damping ratios are taken against each element's own
///   effective mass), thousands of mesh cycles per e-fold, so they never settle to a period.
///   Their regime and (zero) period still agree on every lane (asserted on ≥ 90 %).
///
/// Status, regime and period agree on every lane. Against the f32 CPU engine (kernel.rs at
/// the shader's precision) the GPU is within 2.2e-6 on the lanes that keep contact or are
/// periodic (asserted ≤ 1e-5), mostly 1e-8..1e-7 on the system lanes.
#[test]
fn system_lanes_match_the_f64_cpu() {
    let Some(mut gpu) = default_gpu() else { return };
    let speeds = [0.5, 0.7, 0.9, 1.1, 1.3, 1.5];
    let (batch, info) = system_batch(&speeds, &[0.1, 0.5], sched(256, 250, 150));
    assert!(batch.schedule.total_steps() > 2 * 47_000);
    let (c_lanes, c_sys) = run_batch_full::<f64>(&batch, &Control::default()).unwrap();
    let (f_lanes, f_sys) = run_batch_full::<f32>(&batch, &Control::default()).unwrap();
    let (g_lanes, g_sys) = gpu.run_systems(&batch, &Control::default()).unwrap();
    assert_eq!(g_sys.len(), batch.lanes.len());
    let m = |s: &LaneState<f64>, i: usize| {
        finalize(s, &batch.lanes[i], &batch.schedule, info[i].1, info[i].2)
    };
    let (mut worst_x, mut worst_f, mut worst32) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    let mut count = [0usize; 3];
    let mut aperiodic_differ = Vec::new();
    let mut dofs = [0usize; 6];
    for i in 0..batch.lanes.len() {
        let sp = &batch.systems[i];
        let what = format!(
            "lane {i} ({}, Ω = {}, A = {} µm)",
            SYSTEMS[info[i].0].0, info[i].3, batch.lanes[i].ste_amplitude_um
        );
        let (c, g) = (m(&c_lanes[i], i), m(&g_lanes[i], i));
        assert_eq!(g_lanes[i].status, c_lanes[i].status, "{what}: status");
        assert!(c.converged, "{what}: diverged on the CPU");
        assert_eq!(
            g_lanes[i].poincare,
            batch.schedule.record_mesh_cycles + 1,
            "{what}: Poincaré samples"
        );
        if sp.dof == 1 {
            assert_eq!(
                g_sys[i], c_sys[i],
                "{what}: an SDOF lane's system state is its initial one"
            );
        }
        let k = system_class(&c);
        count[k] += 1;
        dofs[sp.dof as usize] += 1;
        let (dx, df) = system_deviation((&c, &c_sys[i]), (&g, &g_sys[i]), sp);
        let f = m(&f_lanes[i], i);
        let (fx, ff) = system_deviation((&f, &f_sys[i]), (&g, &g_sys[i]), sp);
        eprintln!(
            "{what}: D = {}, {:?}, period {}, pp {:.3} µm: vs f64 x_d {dx:.1e} forces {df:.1e}; \
             vs f32 CPU {:.1e}",
            sp.dof,
            c.regime,
            c.period,
            c.dte_pp_um,
            fx.max(ff)
        );
        worst_x[k] = worst_x[k].max(dx);
        worst_f[k] = worst_f[k].max(df);
        worst32[k] = worst32[k].max(fx.max(ff));
        if k == 2 {
            if (g.regime, g.period) != (c.regime, c.period) {
                aperiodic_differ.push(i);
            }
            continue;
        }
        assert_eq!((g.regime, g.period), (c.regime, c.period), "{what}: regime");
        assert!(dx <= 1e-4, "{what}: x_d metrics deviate by {dx:.2e}");
        assert!(df <= 1e-4, "{what}: element forces deviate by {df:.2e}");
        assert!(
            fx.max(ff) <= 1e-5,
            "{what}: f32 CPU and GPU differ by {fx:.2e} / {ff:.2e}"
        );
    }
    let e3 = |w: [f64; 3]| format!("{:.2e} / {:.2e} / {:.2e}", w[0], w[1], w[2]);
    eprintln!(
        "system parity: {} lanes ({count:?} contact / periodic impacting / aperiodic impacting), \
         worst vs f64: x_d {}, element forces {}; vs f32 CPU {}; aperiodic lanes with another \
         regime or period: {aperiodic_differ:?}",
        batch.lanes.len(),
        e3(worst_x),
        e3(worst_f),
        e3(worst32)
    );
    assert!(
        dofs[1..].iter().all(|&n| n >= 12) && count[0] >= 20 && count[1] >= 8,
        "coverage: {dofs:?} lanes per D, {count:?} per class"
    );
    assert!(
        aperiodic_differ.len() * 10 <= count[2],
        "aperiodic lanes whose regime or period differ: {aperiodic_differ:?}"
    );
    // Chunking is invisible: 1 000-step dispatches give bit-identical states; so are the
    // portable entry point (no subgroup table reads) and the storage-buffer tables.
    let mut small = gpu_with(GpuOptions {
        max_chunk_steps: Some(1000),
        ..Default::default()
    });
    let again = small.run_systems(&batch, &Control::default()).unwrap();
    assert!(
        again.0 == g_lanes && again.1 == g_sys,
        "chunk size changed the results"
    );
    let mut plain = gpu_with(GpuOptions {
        tables: TableMemory::Storage,
        subgroup_loads: Some(false),
        ..Default::default()
    });
    let again = plain.run_systems(&batch, &Control::default()).unwrap();
    assert!(
        again.0 == g_lanes && again.1 == g_sys,
        "the entry point or table memory changed the results"
    );
}

/// Throughput of D = 5 system lanes and of SDOF lanes on the f64 and f32 CPU engines and the
/// GPU engine: 4 096 GP1 lanes (the "full" and "sdof" variants of [`SYSTEMS`], speed ratios
/// 0.5..1.5, A = 0.5 µm) × 80 mesh cycles × 256 steps, one timed run per engine after an untimed
/// warm-up of the GPU (pipeline compilation, buffers). Prints lane-steps/s; not a check.
/// `cargo test --release --test it gpu::system_lane_throughput -- --ignored --nocapture`
#[test]
#[ignore = "a measurement: run with --ignored --nocapture (release)"]
fn system_lane_throughput() {
    use gearsweep::integrators::cpu::{CpuEngine, Precision};
    use std::time::Instant;
    let Some(mut gpu) = default_gpu() else { return };
    let lanes = 4096;
    let speeds: Vec<f64> = (0..lanes)
        .map(|i| 0.5 + (i as f64 + 0.5) / lanes as f64)
        .collect();
    let (all, _) = system_batch(&speeds, &[0.5], sched(256, 40, 40));
    let pick = |variant: usize| {
        let mut b = all.clone();
        let r = variant * lanes..(variant + 1) * lanes;
        b.lanes = all.lanes[r.clone()].to_vec();
        b.systems = all.systems[r].to_vec();
        for l in &mut b.lanes {
            l.table = 0;
        }
        b.tables.truncate(1);
        b
    };
    for (name, variant) in [("D = 5", 5), ("SDOF", 0)] {
        let batch = pick(variant);
        assert!(batch.systems.iter().all(|s| s.dof == SYSTEMS[variant].2));
        let warm = Batch {
            schedule: sched(256, 1, 1),
            ..batch.clone()
        };
        let t = Instant::now();
        gpu.run_systems(&warm, &Control::default()).unwrap();
        eprintln!(
            "THROUGHPUT {name}: warm-up run (compiles a D > 1 pipeline on its first use) {:.2} s",
            t.elapsed().as_secs_f64()
        );
        let mut engines: Vec<(&str, Box<dyn Engine>)> = vec![
            (
                "cpu f64",
                Box::new(CpuEngine {
                    precision: Precision::F64,
                }),
            ),
            (
                "cpu f32",
                Box::new(CpuEngine {
                    precision: Precision::F32,
                }),
            ),
        ];
        let t = Instant::now();
        gpu.run_systems(&batch, &Control::default()).unwrap();
        let g = t.elapsed().as_secs_f64();
        let ls = batch.lane_steps() as f64;
        eprintln!(
            "THROUGHPUT {name}: {lanes} lanes × {} steps: gpu ({}) {:.3e} lane-steps/s ({g:.2} s)",
            batch.schedule.total_steps(),
            gpu.describe(),
            ls / g
        );
        for (label, e) in &mut engines {
            let t = Instant::now();
            e.run_systems(&batch, &Control::default()).unwrap();
            let s = t.elapsed().as_secs_f64();
            eprintln!(
                "THROUGHPUT {name}: {label} ({}) {:.3e} lane-steps/s ({s:.2} s)",
                e.describe(),
                ls / s
            );
        }
    }
}

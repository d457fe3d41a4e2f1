//! Issue 11's accumulators and columns: the running Fourier sums (closed form, f32 GPU against
//! f64 CPU), the Poincaré ring (a period-2 response on both engines), and ISO 6336-1 Method B
//! K_v against an independent evaluation in all four speed ranges.

use gearsweep::integrators::cpu::run_batch;
use gearsweep::integrators::gpu::context::GpuContext;
use gearsweep::integrators::gpu::{GpuEngine, GpuOptions};
use gearsweep::integrators::{Batch, Control, Engine};
use gearsweep::model::iso_kv::{c_ay, iso1328_tolerances, IsoPair, SpeedRange};
use gearsweep::model::layout::{LaneInputs, LaneParams, LaneState};
use gearsweep::model::{finalize, poincare_samples, Metrics, NodeTable, Schedule};

fn lane(omega: f64, xi: f64, f: f64, delta: f64, ste: f64) -> LaneParams<f64> {
    LaneParams::new(
        &LaneInputs {
            speed_ratio: omega,
            damping_ratio: xi,
            load_um: f,
            backlash_um: delta,
            ste_amplitude_um: ste,
            dte0_um: f,
            velocity0: 0.0,
        },
        0,
        1,
    )
}

fn batch(m: u32, t: u32, r: u32, lanes: Vec<LaneParams<f64>>) -> Batch {
    Batch {
        schedule: Schedule {
            steps_per_mesh: m,
            transient_mesh_cycles: t,
            record_mesh_cycles: r,
        },
        tables: vec![NodeTable::unit_constant(m)],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    }
}

fn metrics(b: &Batch, s: &[LaneState<f64>]) -> Vec<Metrics> {
    s.iter()
        .zip(&b.lanes)
        .map(|(s, p)| finalize(s, p, &b.schedule, 1.0, 1.0))
        .collect()
}

fn gpu_states(b: &Batch) -> Option<Vec<LaneState<f64>>> {
    if !super::common::have_gpu() {
        return None;
    }
    let ctx = GpuContext::open(None).expect("the adapter the gate found");
    let mut e = GpuEngine::new(ctx, GpuOptions::default()).expect("GPU engine");
    Some(e.run(b, &Control::default()).expect("GPU run"))
}

/// Constant stiffness + harmonic STE, no impacts: order 1 is e_a/√((1−Ω²)²+(2ξΩ)²), every
/// other order vanishes (f64 CPU; the f32 CPU engine too, at its precision).
#[test]
fn order_one_amplitude_is_the_linear_closed_form() {
    let (xi, f, a) = (0.05, 10.0, 0.3);
    let omegas = [0.3, 0.8, 1.0, 1.4, 2.5];
    let b = batch(
        512,
        400,
        50,
        omegas.iter().map(|&w| lane(w, xi, f, 20.0, a)).collect(),
    );
    let m64 = metrics(&b, &run_batch::<f64>(&b, &Control::default()).unwrap());
    let m32 = metrics(&b, &run_batch::<f32>(&b, &Control::default()).unwrap());
    for (i, &w) in omegas.iter().enumerate() {
        let want = a / ((1.0 - w * w).powi(2) + (2.0 * xi * w).powi(2)).sqrt();
        for (name, m, tol_rel, tol_other) in
            [("f64", &m64[i], 2e-3, 1e-3), ("f32", &m32[i], 2e-3, 1e-3)]
        {
            let amp = m.dte_amp_order_um;
            let err = (amp[1] - want).abs() / want;
            println!(
                "{name} Ω = {w}: order 1 {:.6e} µm, closed form {want:.6e}, rel err {err:.2e}; others/order1 {:.1e} {:.1e} {:.1e} {:.1e}",
                amp[1],
                amp[0] / amp[1],
                amp[2] / amp[1],
                amp[3] / amp[1],
                amp[4] / amp[1]
            );
            assert_eq!(m.separation_fraction, 0.0, "no impacts");
            assert!(
                err < tol_rel,
                "{name} Ω = {w}: order 1 {} vs {want}",
                amp[1]
            );
            for k in [0, 2, 3, 4] {
                assert!(
                    amp[k] < tol_other * amp[1],
                    "{name} Ω = {w}: order #{k} {}",
                    amp[k]
                );
            }
        }
    }
}

/// The impacting period-2 case of the docs: constant stiffness, harmonic STE, backlash, light
/// damping (parameters found by the scan in `period_two_scan`).
pub const P2: (f64, f64, f64, f64, f64) = (P2_OMEGA, 0.02, 1.0, 2.0, 1.2);
/// Ω of the period-2 case.
pub const P2_OMEGA: f64 = 1.9;

#[test]
#[ignore = "a scan that prints periods; run by hand to find period-2 cases"]
fn period_two_scan() {
    let mut lanes = Vec::new();
    let mut keys = Vec::new();
    for &a in &[0.3, 0.6, 1.2, 2.0] {
        for i in 0..=20 {
            let w = 1.5 + 0.05 * i as f64;
            lanes.push(lane(w, 0.02, 1.0, 2.0, a));
            keys.push((w, a));
        }
    }
    let b = batch(256, 1000, 64, lanes);
    let s = run_batch::<f64>(&b, &Control::default()).unwrap();
    for ((w, a), m) in keys.iter().zip(metrics(&b, &s)) {
        println!(
            "Ω {w:.2} A {a}: period {} regime {:?} pp {:.3}",
            m.period, m.regime, m.dte_pp_um
        );
    }
}

#[test]
fn a_period_two_response_alternates_on_both_engines() {
    let (w, xi, f, d, a) = P2;
    let b = batch(256, 1000, 64, vec![lane(w, xi, f, d, a)]);
    let cpu = run_batch::<f64>(&b, &Control::default()).unwrap();
    let mc = &metrics(&b, &cpu)[0];
    let pc = poincare_samples(&cpu[0], 32);
    println!(
        "CPU f64: period {} regime {:?}, samples {:?}",
        mc.period,
        mc.regime,
        &pc[..6]
    );
    assert_eq!(mc.period, 2);
    assert_eq!(pc.len(), 32);
    let alt = |p: &[f64]| {
        let (e, o): (Vec<f64>, Vec<f64>) = (
            p.iter().step_by(2).copied().collect(),
            p.iter().skip(1).step_by(2).copied().collect(),
        );
        let spread = |v: &[f64]| {
            v.iter().fold(f64::MIN, |m, &x| m.max(x)) - v.iter().fold(f64::MAX, |m, &x| m.min(x))
        };
        (e[0], o[0], spread(&e).max(spread(&o)))
    };
    let (e, o, sp) = alt(&pc);
    assert!((e - o).abs() > 0.01, "two distinct values: {e} {o}");
    assert!(
        sp < 1e-4 * (e - o).abs(),
        "each branch one value (spread {sp})"
    );
    // The half order carries the period-2 content.
    assert!(
        mc.dte_amp_order_um[0] > 1e-3,
        "order 0.5 {}",
        mc.dte_amp_order_um[0]
    );
    let Some(g) = gpu_states(&b) else { return };
    let mg = &metrics(&b, &g)[0];
    let pg = poincare_samples(&g[0], 32);
    println!("GPU f32: period {} samples {:?}", mg.period, &pg[..6]);
    assert_eq!(mg.period, 2);
    let (eg, og, spg) = alt(&pg);
    assert!(spg < 1e-3 * (eg - og).abs());
    // Same two values, same phase (the samples line up one for one).
    assert!((eg - e).abs() < 1e-3 * (e - o).abs() && (og - o).abs() < 1e-3 * (e - o).abs());
}

/// f32 GPU against f64 CPU: spectra within 1e-3 relative on periodic lanes, the same periods.
#[test]
fn gpu_spectra_and_poincare_periods_match_the_cpu() {
    let (w2, xi2, f2, d2, a2) = P2;
    let lanes = vec![
        lane(0.8, 0.05, 10.0, 20.0, 0.3),
        lane(1.3, 0.05, 10.0, 20.0, 0.6),
        lane(0.6, 0.1, 1.0, 1.0, 1.5),
        lane(1.1, 0.05, 1.0, 1.0, 1.0),
        lane(w2, xi2, f2, d2, a2),
    ];
    let b = batch(256, 1000, 64, lanes);
    let c = metrics(&b, &run_batch::<f64>(&b, &Control::default()).unwrap());
    let Some(gs) = gpu_states(&b) else { return };
    let g = metrics(&b, &gs);
    let mut worst: f64 = 0.0;
    for (i, (c, g)) in c.iter().zip(&g).enumerate() {
        assert_eq!(c.period, g.period, "lane {i}: periods");
        if c.period == 0 {
            continue;
        }
        let top = c.dte_amp_order_um.iter().fold(0.0f64, |m, &x| m.max(x));
        for k in 0..5 {
            let (x, y) = (c.dte_amp_order_um[k], g.dte_amp_order_um[k]);
            let r = (x - y).abs() / x.max(1e-2 * top);
            worst = worst.max(r);
            assert!(r <= 1e-3, "lane {i} order #{k}: CPU {x} GPU {y} ({r:.1e})");
        }
    }
    println!("worst GPU/CPU spectral difference: {worst:.2e}");
}

/// Method B evaluated a second time, straight from the formulas (with hand-checked pieces).
#[allow(clippy::too_many_arguments)]
fn kv_by_hand(
    c1_full: f64,
    eps: f64,
    z1: f64,
    m_red: f64,
    n1: f64,
    ft: f64,
    b: f64,
    fpb: f64,
    ffa: f64,
    ca: f64,
) -> (f64, f64, &'static str) {
    let w = ft / b;
    let c1 = if w < 100.0 {
        c1_full * (w / 100.0).sqrt().sqrt()
    } else {
        c1_full
    };
    let cg = c1 * (0.75 * eps + 0.25);
    let ne = 30000.0 / (std::f64::consts::PI * z1) * (cg / m_red).sqrt();
    let n = n1 / ne;
    let (bp, bf, bk) = (c1 * fpb / w, c1 * ffa / w, (1.0 - c1 * ca / w).abs());
    assert!(eps > 1.0 && eps <= 2.0);
    let cv7 = if eps <= 1.5 {
        0.75
    } else {
        0.125 * (std::f64::consts::PI * (eps - 2.0)).sin() + 0.875
    };
    let at_115 = 0.32 * bp + 0.34 * bf + 0.90 * bk + 1.0;
    let at_15 = 0.47 * bp + 0.47 * bf + cv7;
    let ns = if w >= 100.0 {
        0.85
    } else {
        0.5 + 0.35 * (w / 100.0).sqrt()
    };
    if n <= ns {
        (
            1.0 + n * (0.32 * bp + 0.34 * bf + 0.23 * bk),
            n,
            "subcritical",
        )
    } else if n <= 1.15 {
        (at_115, n, "main_resonance")
    } else if n < 1.5 {
        (
            at_15 + (at_115 - at_15) * (1.5 - n) / 0.35,
            n,
            "intermediate",
        )
    } else {
        (at_15, n, "supercritical")
    }
}

#[test]
fn iso_kv_matches_an_independent_evaluation_in_all_four_ranges() {
    // Pieces checked by hand: C_ay(600) = 9.86, C_ay(1500) = 2.00 µm (the reference's values);
    // ISO 1328-1:2013 class 5 at m = 8, d = 141.34: f_pT 8.5, f_fαT 9.5; class 6: 12, 13.
    assert!((c_ay(600.0) - 9.86).abs() < 0.01 && (c_ay(1500.0) - 2.00).abs() < 0.01);
    assert_eq!(iso1328_tolerances(5, 141.34, 8.0), (8.5, 9.5));
    assert_eq!(iso1328_tolerances(6, 141.34, 8.0), (12.0, 13.0));
    let p = IsoPair {
        z1: 20.0,
        single_stiffness: 14.0,
        eps_alpha: 1.6,
        eps_gamma: 1.6,
        m_red_kg_per_mm: 0.0125,
        cos_alpha_t: 20f64.to_radians().cos(),
        face_width_mm: 20.0,
        f_pb_eff: 9.0,
        f_fa_eff: 8.0,
        c_a: 10.0,
        b_k_one: false,
        k_a: 1.0,
    };
    let mut seen = Vec::new();
    for fn_ in [1000.0, 4000.0] {
        // line loads 47 and 188 N/mm: both branches of N_S and of the (w/100)^0.25 factor
        let ft = fn_ * p.cos_alpha_t;
        let ne = {
            let w = ft / 20.0;
            let c1 = if w < 100.0 {
                14.0 * (w / 100.0).powf(0.25)
            } else {
                14.0
            };
            30000.0 / (std::f64::consts::PI * 20.0) * (c1 * 1.45 / 0.0125).sqrt()
        };
        for n_ratio in [0.3, 0.7, 1.0, 1.3, 1.49, 2.0] {
            let n1 = n_ratio * ne;
            let got = p.kv(n1, fn_);
            let (kv, n, range) = kv_by_hand(14.0, 1.6, 20.0, 0.0125, n1, ft, 20.0, 9.0, 8.0, 10.0);
            println!(
                "F_n {fn_} N {n:.3}: K_v {:.5} (by hand {kv:.5}) {:?} / {range}",
                got.kv, got.range
            );
            assert!((got.resonance_ratio - n).abs() < 1e-12);
            assert!((got.kv - kv).abs() < 1e-12, "K_v {} vs {kv}", got.kv);
            assert_eq!(got.range.as_str(), range);
            seen.push(got.range);
        }
    }
    for r in [
        SpeedRange::Subcritical,
        SpeedRange::MainResonance,
        SpeedRange::Intermediate,
        SpeedRange::Supercritical,
    ] {
        assert!(seen.contains(&r), "{r:?} covered");
    }
    // One value by hand (w = 4000 cos 20° / 20 = 187.94 N/mm ≥ 100, c' = 14, N = 0.3):
    // B_p = 14·9/187.94 = 0.67044, B_f = 0.59595, B_k = |1 − 0.74491| = 0.25509,
    // K = 0.32·0.67044 + 0.34·0.59595 + 0.23·0.25509 = 0.47588, K_v = 1 + 0.3·0.47588 = 1.14276.
    let ne = 30000.0 / (std::f64::consts::PI * 20.0) * (14.0 * 1.45 / 0.0125f64).sqrt();
    assert!((p.kv(0.3 * ne, 4000.0).kv - 1.14276).abs() < 2e-5);
}

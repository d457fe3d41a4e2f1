//! The CPU RK4 reference against closed-form truth: static deflection, damped free vibration,
//! the linear steady-state response to a harmonic STE, RK4's order, the backlash law, regime /
//! period / impact counting, and f32 against f64.

use gearsweep::integrators::cpu::{run_batch, trajectory};
use gearsweep::integrators::kernel::backlash;
use gearsweep::integrators::{Batch, Control};
use gearsweep::model::layout::{LaneInputs, LaneParams};
use gearsweep::model::{finalize, Metrics, NodeTable, Regime, Schedule};
use std::f64::consts::PI;

/// Constant unit stiffness table (κ = 1, one slot) with the STE cosine column.
fn constant_table(m: u32) -> NodeTable {
    NodeTable::unit_constant(m)
}

/// Lane for speed ratio Ω, damping ξ, static deflection f [µm], backlash δ, STE amplitude A.
fn lane(omega: f64, xi: f64, f: f64, delta: f64, ste: f64, q0: f64, v0: f64) -> LaneParams<f64> {
    let inputs = LaneInputs {
        speed_ratio: omega,
        damping_ratio: xi,
        load_um: f,
        backlash_um: delta,
        ste_amplitude_um: ste,
        dte0_um: q0,
        velocity0: v0,
    };
    LaneParams::new(&inputs, 0, 1)
}

fn run(sched: Schedule, table: NodeTable, lanes: Vec<LaneParams<f64>>) -> Vec<Metrics> {
    let batch = Batch {
        schedule: sched,
        tables: vec![table],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let states = run_batch::<f64>(&batch, &Control::default()).unwrap();
    states
        .iter()
        .zip(&batch.lanes)
        .map(|(s, p)| finalize(s, p, &sched, 1.0, 1.0))
        .collect()
}

fn sched(m: u32, t: u32, r: u32) -> Schedule {
    Schedule {
        steps_per_mesh: m,
        transient_mesh_cycles: t,
        record_mesh_cycles: r,
    }
}

#[test]
fn backlash_law_has_the_three_cases() {
    let d = 10.0;
    assert_eq!(backlash(3.0, d), 3.0); // (i) contact
    assert_eq!(backlash(0.0, d), 0.0); // boundary contact/separation
    assert_eq!(backlash(-4.0, d), 0.0); // (ii) separation
    assert_eq!(backlash(-10.0, d), 0.0); // boundary separation/back side
    assert_eq!(backlash(-12.5, d), -2.5); // (iii) back flank: u + δ
    assert_eq!(backlash(-1.0, 0.0), -1.0); // zero backlash: linear
}

#[test]
fn static_deflection_is_load_over_stiffness() {
    // Start away from equilibrium; after the transient x_d = F_n/k exactly.
    let m = run(
        sched(128, 200, 20),
        constant_table(128),
        vec![lane(0.5, 0.1, 0.6, 20.0, 0.0, 0.2, 0.0)],
    );
    assert!(
        (m[0].dte_mean_um - 0.6).abs() < 1e-9,
        "{}",
        m[0].dte_mean_um
    );
    assert!(m[0].dte_rms_um < 1e-9);
    assert!((m[0].dynamic_factor - 1.0).abs() < 1e-9);
    assert_eq!(m[0].regime, Regime::NoImpact);
    assert_eq!(m[0].period, 1);
}

/// Exact damped free vibration about f from q(0) = f + X0, q'(0) = 0.
fn free_vibration(omega: f64, xi: f64, f: f64, x0: f64, tau: f64) -> f64 {
    let wn = 2.0 * PI / omega;
    let wd = wn * (1.0 - xi * xi).sqrt();
    f + x0
        * (-xi * wn * tau).exp()
        * ((wd * tau).cos() + xi / (1.0 - xi * xi).sqrt() * (wd * tau).sin())
}

fn free_vibration_error(m: u32) -> f64 {
    let (omega, xi, f, x0) = (0.7, 0.05, 1.0, 0.5);
    let table = constant_table(m);
    let p = lane(omega, xi, f, 5.0, 0.0, f + x0, 0.0);
    let cycles = 4;
    let mut err: f64 = 0.0;
    trajectory(&p, None, &table.data, m, cycles * m, 1, |s| {
        let tau = s.step as f64 / m as f64;
        err = err.max((s.q - free_vibration(omega, xi, f, x0, tau)).abs());
    });
    err
}

#[test]
fn damped_free_vibration_matches_closed_form() {
    let e = free_vibration_error(256);
    // 179 steps per natural period: RK4's global error is ~1e-7 of the amplitude.
    assert!(e < 1e-6 * 0.5, "max error {e:e} µm on a 0.5 µm amplitude");
}

#[test]
fn rk4_converges_with_order_four_on_a_smooth_case() {
    let errs: Vec<f64> = [32, 64, 128]
        .iter()
        .map(|&m| free_vibration_error(m))
        .collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (3.7..4.3).contains(&order),
            "observed order {order:.3} from {errs:?}"
        );
    }
}

/// Linear steady-state response to e(τ) = A cos 2πτ with constant stiffness (no contact loss).
#[test]
fn harmonic_ste_response_matches_the_frequency_response_function() {
    let (xi, f, a) = (0.05, 10.0, 0.3);
    for omega in [0.3, 0.8, 1.0, 1.4] {
        let m = run(
            sched(512, 400, 50),
            constant_table(512),
            vec![lane(omega, xi, f, 20.0, a, f, 0.0)],
        );
        let d = num_complex(1.0 - omega * omega, 2.0 * xi * omega);
        let h = 1.0 / d.0.hypot(d.1); // |H|
        let amp = a * h;
        let one_minus_h = omega * (omega * omega + 4.0 * xi * xi).sqrt() * h; // |1 − H|
        let m = &m[0];
        let rel = |got: f64, want: f64| (got - want).abs() / want;
        assert!(
            rel(m.dte_pp_um, 2.0 * amp) < 1e-3,
            "Ω={omega}: pp {} vs {}",
            m.dte_pp_um,
            2.0 * amp
        );
        assert!(
            rel(m.dte_rms_um, amp / 2f64.sqrt()) < 1e-3,
            "Ω={omega}: rms {} vs {}",
            m.dte_rms_um,
            amp / 2f64.sqrt()
        );
        assert!(
            rel(m.dynamic_factor, (f + a * one_minus_h) / f) < 1e-3,
            "Ω={omega}: K_v {} vs {}",
            m.dynamic_factor,
            (f + a * one_minus_h) / f
        );
        assert!((m.dte_mean_um - f).abs() < 1e-6 * f);
        assert_eq!(m.regime, Regime::NoImpact);
        assert_eq!(m.period, 1);
    }
}

fn num_complex(re: f64, im: f64) -> (f64, f64) {
    (re, im)
}

#[test]
fn regimes_impacts_and_period_on_constructed_cases() {
    // Near resonance with a light load the linear response would pull the teeth apart
    // (A|1−H| > f), so contact is lost once per mesh cycle: periodic single-sided impact.
    let (omega, xi, a) = (0.95, 0.05, 0.3);
    let f = 0.5;
    let wide = lane(omega, xi, f, 50.0, a, f, 0.0);
    // With a tiny backlash the rebound reaches the back flank: double-sided impact.
    let tight = lane(omega, xi, f, 0.2, a, f, 0.0);
    // With a backlash far below one step's travel the sampled state jumps drive → back flank
    // with no separated sample in between: those entries must still count as impacts.
    let hair = lane(omega, xi, f, 0.001, a, f, 0.0);
    let ms = run(
        sched(512, 400, 64),
        constant_table(512),
        vec![wide, tight, hair],
    );
    let (w, t, h) = (&ms[0], &ms[1], &ms[2]);
    assert_eq!(h.regime, Regime::DoubleSided, "{h:?}");
    assert!(h.impacts_per_cycle >= 1.0, "{h:?}");
    assert_eq!(w.regime, Regime::SingleSided, "{w:?}");
    assert!(w.separation_fraction > 0.0 && w.separation_fraction < 1.0);
    assert_eq!(w.backside_fraction, 0.0);
    assert!(w.period >= 1, "{w:?}");
    // A periodic response of period p has an integer number of impacts per p cycles.
    let per_period = w.impacts_per_cycle * w.period as f64;
    assert!(
        (per_period - per_period.round()).abs() < 1e-9 && per_period >= 1.0,
        "{w:?}"
    );
    assert_eq!(t.regime, Regime::DoubleSided, "{t:?}");
    assert!(t.backside_fraction > 0.0);
    assert!(t.impacts_per_cycle > 0.0);
}

#[test]
fn period_two_is_detected_from_the_poincare_section() {
    // Feed the detector constructed Poincaré sequences (the same functions the kernel calls
    // once per mesh cycle): a, b, a, b, ... is period 2; a, b, c, ... period 3; sin(n·x) none.
    use gearsweep::model::layout::LaneState;
    let mut s = LaneState::<f64>::default();
    let p = lane(1.0, 0.1, 1.0, 1.0, 0.0, 1.0, 0.0);
    let sc = sched(8, 0, 40);
    gearsweep::integrators::kernel::begin_window(&mut s, 1.0, 1.0, 0);
    for n in 1..40 {
        let q = if n % 2 == 0 { 1.0 } else { 1.5 };
        gearsweep::integrators::kernel::end_cycle(&mut s, q, 0.0, 0.0, (&[], &Default::default()));
    }
    s.max_um = 1.5;
    s.min_um = 1.0;
    assert_eq!(finalize(&s, &p, &sc, 1.0, 1.0).period, 2);
    // Period 3.
    let mut s = LaneState::<f64>::default();
    gearsweep::integrators::kernel::begin_window(&mut s, 1.0, 1.0, 0);
    for n in 1..40 {
        gearsweep::integrators::kernel::end_cycle(
            &mut s,
            [1.0, 1.2, 0.7][n % 3],
            0.0,
            0.0,
            (&[], &Default::default()),
        );
    }
    (s.max_um, s.min_um) = (1.2, 0.7);
    assert_eq!(finalize(&s, &p, &sc, 1.0, 1.0).period, 3);
    // Aperiodic: no period.
    let mut s = LaneState::<f64>::default();
    gearsweep::integrators::kernel::begin_window(&mut s, 0.0, 1.0, 0);
    for n in 1..40 {
        gearsweep::integrators::kernel::end_cycle(
            &mut s,
            (n as f64 * 1.234567).sin(),
            0.0,
            0.0,
            (&[], &Default::default()),
        );
    }
    (s.max_um, s.min_um) = (1.0, -1.0);
    assert_eq!(finalize(&s, &p, &sc, 1.0, 1.0).period, 0);
}

#[test]
fn f32_matches_f64_on_a_periodic_case() {
    let table = gearsweep::bench::synthetic_table(256, 1.54);
    let lanes = vec![
        lane(0.6, 0.08, 2.0, 10.0, 0.3, 2.0, 0.0),
        lane(1.2, 0.08, 2.0, 10.0, 0.1, 2.0, 0.0),
    ];
    let lanes: Vec<_> = lanes
        .into_iter()
        .map(|mut l| {
            l.slots = 2;
            l
        })
        .collect();
    let batch = Batch {
        schedule: sched(256, 200, 50),
        tables: vec![table],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let a = run_batch::<f64>(&batch, &Control::default()).unwrap();
    let b = run_batch::<f32>(&batch, &Control::default()).unwrap();
    for i in 0..2 {
        let ma = finalize(&a[i], &batch.lanes[i], &batch.schedule, 1.0, 1.0);
        let mb = finalize(&b[i], &batch.lanes[i], &batch.schedule, 1.0, 1.0);
        let scale = ma.dte_pp_um;
        for (name, x, y) in [
            ("mean", ma.dte_mean_um, mb.dte_mean_um),
            ("rms", ma.dte_rms_um, mb.dte_rms_um),
            ("pp", ma.dte_pp_um, mb.dte_pp_um),
            ("max", ma.dte_max_um, mb.dte_max_um),
        ] {
            assert!(
                (x - y).abs() < 1e-4 * scale.max(x.abs()),
                "lane {i} {name}: f64 {x} f32 {y}"
            );
        }
        assert!((ma.dynamic_factor - mb.dynamic_factor).abs() < 1e-4 * ma.dynamic_factor);
        assert_eq!(ma.regime, mb.regime);
        assert_eq!(ma.period, mb.period);
    }
}

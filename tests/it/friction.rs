//! Issue 23: torque and power inputs, tooth friction in the dynamics, mesh efficiency.

use gearsweep::case::Case;
use gearsweep::integrators::cpu::run_batch;
use gearsweep::integrators::Control;
use gearsweep::model::friction::ohlendorf_loss_factor;

/// A case of `pair` (sweeps/pairs/*.toml, or a path ending in .toml) with the given extra
/// TOML, written to a temp file.
fn case(dir: &std::path::Path, name: &str, pair: &str, body: &str) -> gearsweep::Result<Case> {
    let path = dir.join(format!("{name}.toml"));
    let pair = if pair.ends_with(".toml") {
        std::path::PathBuf::from(pair)
    } else {
        super::common::repo(&format!("sweeps/pairs/{pair}.toml"))
    };
    std::fs::write(
        &path,
        format!("pair = {:?}\n{body}", pair.to_str().unwrap()),
    )
    .unwrap();
    Case::load(&path, &[])
}

/// The final state and metrics of a case on the f64 CPU engine.
fn simulate(c: &Case) -> gearsweep::model::Metrics {
    let s = run_batch::<f64>(&c.batch(), &Control::default()).unwrap();
    c.metrics(&s[0], None)
}

#[test]
fn torque_input_gives_the_equivalent_load_to_the_last_bit() {
    let dir = tempfile::tempdir().unwrap();
    let t = case(
        dir.path(),
        "t",
        "gp1",
        "[operating]\npinion_speed_rpm = 3000\npinion_torque_nm = 23.5\n",
    )
    .unwrap();
    // F_n/b = T/(r_b1 b), from the geometry, written as the load of a second case.
    let g = &t.pair.geometry;
    let load = 23.5 / (g.base_radius_m[0] * g.spec.face_width_mm);
    let l = case(
        dir.path(),
        "l",
        "gp1",
        &format!("[operating]\npinion_speed_rpm = 3000\nload_n_per_mm = {load:?}\n"),
    )
    .unwrap();
    assert_eq!(t.point.load_n_per_mm.to_bits(), load.to_bits());
    assert_eq!(t.lane().load_um.to_bits(), l.lane().load_um.to_bits());
    let (mt, ml) = (simulate(&t), simulate(&l));
    assert_eq!(mt.dte_rms_um.to_bits(), ml.dte_rms_um.to_bits());
    assert_eq!(mt.dynamic_factor.to_bits(), ml.dynamic_factor.to_bits());
    // The same point as a power: P = T ω1.
    let w1 = 3000.0 * 2.0 * std::f64::consts::PI / 60.0;
    let p = case(
        dir.path(),
        "p",
        "gp1",
        &format!(
            "[operating]\npinion_speed_rpm = 3000\npower_kw = {:?}\n",
            23.5 * w1 / 1e3
        ),
    )
    .unwrap();
    assert!((p.point.load_n_per_mm / load - 1.0).abs() < 1e-12);
    let f = mt.friction.expect("torque cases report torque and power");
    assert!((f.pinion_torque_nm - 23.5).abs() < 1e-12);
    assert!((f.power_kw - 23.5 * w1 / 1e3).abs() < 1e-9);
}

#[test]
fn two_loads_are_an_input_error_naming_both_keys() {
    let dir = tempfile::tempdir().unwrap();
    let e = case(
        dir.path(),
        "two",
        "gp1",
        "[operating]\nspeed_ratio = 0.5\nload_n_per_mm = 10\npinion_torque_nm = 20\n",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("load_n_per_mm") && e.contains("pinion_torque_nm"),
        "{e}"
    );
    for (body, key) in [
        ("[friction]\ncoefficient = 0.5\n", "friction.coefficient"),
        (
            "[friction]\nmodel = \"iso14179\"\nroughness_ra_um = 0.5\n",
            "friction.oil_viscosity_mpa_s",
        ),
        ("[friction]\n", "friction.coefficient"),
    ] {
        let e = case(
            dir.path(),
            "bad",
            "gp1",
            &format!("[operating]\nspeed_ratio = 0.5\n{body}"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(key), "{body}: {e}");
    }
}

/// A quasi-static, strongly damped run of `pair` with constant μ (constant stiffness: `model`).
fn quasi_static(dir: &std::path::Path, pair: &str, mu: f64, stiffness: &str) -> Case {
    case(
        dir,
        &format!("{pair}_{mu}_{}", stiffness.len()),
        pair,
        &format!(
            "[dynamics]\nnatural_frequency_hz = 4419\ndamping_ratio = 0.5\n\
             [operating]\nspeed_ratio = 0.02\nload_n_per_mm = 100\n\
             [friction]\ncoefficient = {mu}\n{stiffness}\
             [integration]\nsteps_per_mesh = 512\ntransient_mesh_cycles = 20\nrecord_mesh_cycles = 10\n"
        ),
    )
    .unwrap()
}

#[test]
fn zero_friction_runs_the_frictionless_kernel_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let a = quasi_static(dir.path(), "gp1", 0.0, "");
    assert!(a.friction_nodes.is_none());
    let b = case(
        dir.path(),
        "none",
        "gp1",
        "[dynamics]\nnatural_frequency_hz = 4419\ndamping_ratio = 0.5\n\
         [operating]\nspeed_ratio = 0.02\nload_n_per_mm = 100\n\
         [integration]\nsteps_per_mesh = 512\ntransient_mesh_cycles = 20\nrecord_mesh_cycles = 10\n",
    )
    .unwrap();
    let (sa, sb) = (
        run_batch::<f64>(&a.batch(), &Control::default()).unwrap(),
        run_batch::<f64>(&b.batch(), &Control::default()).unwrap(),
    );
    assert_eq!(sa[0], sb[0]);
}

/// Quasi-static mesh efficiency with constant μ against Ohlendorf's closed form. On a standard
/// pair whose pitch point lies in single contact (z 28/28, m 3.175, x 0: the reference note's
/// H_V = 0.1580) equal load sharing (constant stiffness) reproduces μ H_V up to the friction
/// term of the input power, and the stiffness-weighted sharing of the analytical model lies a
/// few per cent below it. GP1 and GP2 (x1 = 0.8: the pitch point lies in a double-contact
/// zone, where the closed form does not hold) are reported; on every pair the kernel's
/// quasi-static run agrees with the independent per-phase evaluation, and the loss is linear
/// in μ.
#[test]
fn quasi_static_efficiency_against_ohlendorf_and_linear_in_mu() {
    let dir = tempfile::tempdir().unwrap();
    let std28 = dir.path().join("std28_pair.toml");
    std::fs::write(
        &std28,
        "[pair]\nteeth = [28, 28]\nmodule_mm = 3.175\nprofile_shift = [0.0, 0.0]\n\
         pressure_angle_deg = 20.0\nface_width_mm = 12.0\n",
    )
    .unwrap();
    let std28 = std28.to_str().unwrap().to_string();
    for pair in [std28.as_str(), "gp1", "gp2"] {
        let equal = quasi_static(
            dir.path(),
            pair,
            0.05,
            "[stiffness]\nmodel = \"constant\"\nmean_n_per_um = 200\n",
        );
        let hv = ohlendorf_loss_factor(&equal.pair);
        let loss_eq = 1.0 - simulate(&equal).friction.unwrap().mesh_efficiency;
        let qs_eq = 1.0
            - equal
                .pair
                .quasi_static_efficiency(100.0, 0.05, 4096)
                .unwrap();
        let weighted = quasi_static(dir.path(), pair, 0.05, "");
        let loss_w = 1.0 - simulate(&weighted).friction.unwrap().mesh_efficiency;
        let qs_w = 1.0
            - weighted
                .pair
                .quasi_static_efficiency(100.0, 0.05, 4096)
                .unwrap();
        let double = quasi_static(dir.path(), pair, 0.1, "");
        let loss_2 = 1.0 - simulate(&double).friction.unwrap().mesh_efficiency;
        let name = if pair.ends_with(".toml") {
            "std28"
        } else {
            pair
        };
        eprintln!(
            "{name}: μH_V {:.6}  equal sharing: dynamic {loss_eq:.6} quasi-static {qs_eq:.6} \
             ({:+.2} %)  stiffness-weighted: dynamic {loss_w:.6} quasi-static {qs_w:.6} \
             ({:+.2} %)  μ = 0.1: {loss_2:.6} (ratio {:.4})",
            0.05 * hv,
            100.0 * (qs_eq / (0.05 * hv) - 1.0),
            100.0 * (qs_w / (0.05 * hv) - 1.0),
            loss_2 / loss_w
        );
        // The dynamic run at Ω = 0.02 is quasi-static: the kernel's sums agree with the
        // independent per-phase evaluation.
        assert!(
            (loss_eq / qs_eq - 1.0).abs() < 2e-3,
            "{name}: {loss_eq} vs {qs_eq}"
        );
        assert!(
            (loss_w / qs_w - 1.0).abs() < 5e-3,
            "{name}: {loss_w} vs {qs_w}"
        );
        // Linear in μ (to first order: the input power has a μ term of its own).
        assert!(
            (loss_2 / loss_w - 2.0).abs() < 0.06,
            "{name}: {loss_2} / {loss_w}"
        );
        if name == "std28" {
            assert!((hv - 0.1580).abs() < 5e-4, "H_V = {hv}");
            // Equal sharing is Ohlendorf's assumption: within the O(μ) input-power term.
            assert!((qs_eq / (0.05 * hv) - 1.0).abs() < 0.01, "{qs_eq} vs μH_V");
            // Stiffness-weighted sharing carries less load near the tips, where sliding is
            // fastest: a few per cent less loss.
            let r = qs_w / qs_eq;
            assert!(r < 0.99 && r > 0.9, "weighted/equal = {r}");
        }
    }
}

/// ISO/TR 14179-2 μ_mz of GP1 at 100 N/mm, 3000 rpm, η_oil 30 mPa·s, R_a 0.5 µm, X_L 1, worked
/// by hand in docs/model.md ("ISO/TR 14179-2 mean coefficient of friction"): 0.0417.
#[test]
fn iso14179_coefficient_of_gp1_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let c = case(
        dir.path(),
        "iso",
        "gp1",
        "[operating]\npinion_speed_rpm = 3000\nload_n_per_mm = 100\n\
         [friction]\nmodel = \"iso14179\"\noil_viscosity_mpa_s = 30\nroughness_ra_um = 0.5\n",
    )
    .unwrap();
    let mu = c.point.friction_coefficient(&c.pair);
    assert!((mu - 0.0417).abs() < 1e-4, "μ_mz = {mu}");
    // μ_mz ∝ load^0.2: doubling the load multiplies it by 2^0.2.
    let mut p = c.point;
    p.load_n_per_mm = 200.0;
    let r = p.friction_coefficient(&c.pair) / mu;
    assert!((r - 2f64.powf(0.2)).abs() < 1e-12, "{r}");
}

/// The friction pipeline of the shader against the f32 CPU engine's friction kernel, on
/// periodic GP1 lanes with friction over speed (the parity tolerance of
/// `gpu::f32_cpu_engine_mirrors_the_shader`: 1e-5 of the DTE amplitude), and the efficiency.
#[test]
fn friction_lanes_on_the_gpu_match_the_f32_cpu_engine() {
    use gearsweep::integrators::gpu::context::GpuContext;
    use gearsweep::integrators::gpu::{GpuEngine, GpuOptions};
    use gearsweep::integrators::Engine;
    if !super::common::have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut cases = Vec::new();
    for (i, omega) in [0.4, 0.7, 0.9, 1.2].into_iter().enumerate() {
        cases.push(
            case(
                dir.path(),
                &format!("g{i}"),
                "gp1",
                &format!(
                    "[dynamics]\nnatural_frequency_hz = 4419\ndamping_ratio = 0.1\n\
                     [operating]\nspeed_ratio = {omega}\nload_n_per_mm = 100\nbacklash_um = 20\n\
                     [friction]\ncoefficient = 0.06\n\
                     [integration]\nsteps_per_mesh = 128\ntransient_mesh_cycles = 100\nrecord_mesh_cycles = 50\n"
                ),
            )
            .unwrap(),
        );
    }
    let ctx = GpuContext::open(None).expect("adapter");
    let mut gpu = GpuEngine::new(ctx, GpuOptions::default()).expect("GPU engine");
    for c in &cases {
        let b = c.batch();
        let cpu = run_batch::<f32>(&b, &Control::default()).unwrap();
        let got = gpu.run(&b, &Control::default()).unwrap();
        let (mc, mg) = (c.metrics(&cpu[0], None), c.metrics(&got[0], None));
        let amp = mc.dte_pp_um.max(1e-9);
        for (name, x, y) in [
            ("mean", mc.dte_mean_um, mg.dte_mean_um),
            ("rms", mc.dte_rms_um, mg.dte_rms_um),
            ("pp", mc.dte_pp_um, mg.dte_pp_um),
        ] {
            assert!(
                (x - y).abs() < 1e-5 * amp.max(mc.dte_mean_um.abs()),
                "{name}: {x} vs {y}"
            );
        }
        let (ec, eg) = (
            mc.friction.unwrap().mesh_efficiency,
            mg.friction.unwrap().mesh_efficiency,
        );
        assert!(ec < 1.0 && (ec - eg).abs() < 1e-5, "η {ec} vs {eg}");
        let r = mean_force_balance(c, &got[0]);
        assert!(r.abs() < 2e-3, "GPU window balance {r}");
        // And the f32 kernel against the f64 reference (the engines' f32/f64 tolerance).
        let m64 = simulate(c);
        assert!((m64.friction.unwrap().mesh_efficiency - ec).abs() < 1e-4);
    }
}

/// The mean of the x_d equation over a periodic record window: ⟨q''⟩ = 0 and ⟨q'⟩ = 0 leave
/// ⟨Σ κ_j g_j⟩ + a_s ⟨Σ |g_j| A_j⟩ + a_l ⟨Σ |g_j| B_j⟩ = f — the friction the dynamics felt equals
/// the friction the sums recorded (a momentum balance over the window, not the energy balance).
fn mean_force_balance(c: &Case, s: &gearsweep::model::layout::LaneState<f64>) -> f64 {
    let l = c.lane();
    let n = c.schedule.record_steps() as f64;
    let [nf, a, b] = s.friction.map(|x| x / n);
    (nf + l.friction_sign_gain * a + l.friction_slide_gain * b) / l.load_um - 1.0
}

#[test]
fn the_window_mean_of_the_equation_balances_with_friction() {
    let dir = tempfile::tempdir().unwrap();
    for (i, omega) in [0.5, 1.3].into_iter().enumerate() {
        let c = case(
            dir.path(),
            &format!("b{i}"),
            "gp2",
            &format!(
                "[dynamics]\ndamping_ratio = 0.1\n\
                 [operating]\nspeed_ratio = {omega}\nload_n_per_mm = 150\n\
                 [friction]\ncoefficient = 0.08\n\
                 [integration]\nsteps_per_mesh = 256\ntransient_mesh_cycles = 150\nrecord_mesh_cycles = 40\n"
            ),
        )
        .unwrap();
        let s = run_batch::<f64>(&c.batch(), &Control::default()).unwrap();
        let r = mean_force_balance(&c, &s[0]);
        assert!(r.abs() < 1e-3, "Ω = {omega}: relative imbalance {r}");
        // Without the friction terms the same sums do not balance: the test can fail.
        let n = c.schedule.record_steps() as f64;
        let bare = s[0].friction[0] / n / c.lane().load_um - 1.0;
        assert!(bare.abs() > 10.0 * r.abs().max(1e-4), "{bare} vs {r}");
    }
}

//! Helical pairs (issue 13): ISO 21771 helical geometry against closed forms and ISO/TR 6336-30
//! Example 1, the slice-method mesh stiffness (convergence in the slice count, ripple vs ε_β,
//! k_m vs ISO 6336-1 c_γα·b), the slot folding for more than three pairs in contact, the CLI
//! keys and rules, and a helical sweep (CPU; GPU parity behind the gate).

use gearsweep::geometry::{inv, inv_inverse, MaterialSpec, PairGeometry, PairSpec};
use gearsweep::integrators::cpu::run_batch;
use gearsweep::integrators::{Batch, Control};
use gearsweep::model::layout::{LaneInputs, LaneParams, NODE_KAPPA, NODE_STRIDE};
use gearsweep::model::{finalize, NodeTable, Schedule};
use gearsweep::stiffness::{
    analytical_table, iso6336_method_b, HelicalMesh, MeshStiffnessTable, SliceMethod, MAX_PAIRS,
};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

use super::common::{gearsweep, have_gpu, repo};

fn helical(teeth: [u32; 2], mn: f64, x: [f64; 2], b: f64, beta: f64) -> PairSpec {
    PairSpec {
        teeth,
        module_mm: mn,
        profile_shift: x,
        pressure_angle_deg: 20.0,
        face_width_mm: b,
        helix_angle_deg: beta,
        center_distance_mm: None,
        addendum_coeff: 1.0,
        dedendum_coeff: 1.25,
        tool_tip_radius_coeff: 0.38,
        bore_diameter_mm: None,
    }
}

/// ISO/TR 6336-30 Example 1 (rack D: h_aP = m_n, h_fP = 1.4 m_n, ρ_fP = 0.39 m_n; a_w = 500 mm).
fn iso_tr_example_1() -> PairSpec {
    PairSpec {
        center_distance_mm: Some(500.0),
        dedendum_coeff: 1.4,
        tool_tip_radius_coeff: 0.39,
        ..helical([17, 103], 8.0, [0.145, 0.0], 100.0, 15.8)
    }
}

/// The shipped sweep's pair (z = 24/49, m_n = 2.5, x = 0) at helix angle β and face width b.
fn h1(b: f64, beta: f64) -> PairSpec {
    helical([24, 49], 2.5, [0.0, 0.0], b, beta)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn helical_geometry_matches_the_iso_21771_closed_forms_to_1e9() {
    let cases = [
        helical([19, 61], 3.0, [0.3, -0.1], 25.0, 10.0),
        helical([24, 49], 2.5, [0.0, 0.0], 30.0, 20.0),
        helical([31, 77], 4.0, [0.2, 0.1], 60.0, 32.5),
        helical([41, 42], 2.0, [-0.1, 0.25], 40.0, 45.0),
    ];
    for s in cases {
        let g = PairGeometry::new(&s).unwrap();
        let (an, beta) = (20f64.to_radians(), s.helix_angle_deg.to_radians());
        let z = [s.teeth[0] as f64, s.teeth[1] as f64];
        let at = (an.tan() / beta.cos()).atan();
        let mt = s.module_mm / beta.cos();
        let d = [z[0] * mt, z[1] * mt];
        let db = [d[0] * at.cos(), d[1] * at.cos()];
        let bb = (beta.sin() * an.cos()).asin();
        let inv_wt =
            inv(at) + 2.0 * an.tan() * (s.profile_shift[0] + s.profile_shift[1]) / (z[0] + z[1]);
        let awt = inv_inverse(inv_wt);
        let a = mt * (z[0] + z[1]) / 2.0;
        let aw = a * at.cos() / awt.cos();
        let da = [
            d[0] + 2.0 * s.module_mm * (1.0 + s.profile_shift[0]),
            d[1] + 2.0 * s.module_mm * (1.0 + s.profile_shift[1]),
        ];
        let df = [
            d[0] - 2.0 * s.module_mm * (1.25 - s.profile_shift[0]),
            d[1] - 2.0 * s.module_mm * (1.25 - s.profile_shift[1]),
        ];
        let t_a = [(db[0] / da[0]).acos().tan(), (db[1] / da[1]).acos().tan()];
        let eps_a = (z[0] * (t_a[0] - awt.tan()) + z[1] * (t_a[1] - awt.tan())) / (2.0 * PI);
        let eps_b = s.face_width_mm * beta.sin() / (PI * s.module_mm);
        let zn = [
            z[0] / (bb.cos().powi(2) * beta.cos()),
            z[1] / (bb.cos().powi(2) * beta.cos()),
        ];
        let pbt = PI * mt * at.cos();
        let checks = [
            ("alpha_t", g.transverse_pressure_angle_rad, at),
            ("m_t", g.transverse_module_m * 1e3, mt),
            ("beta_b", g.base_helix_angle_rad, bb),
            (
                "beta_b (atan form)",
                g.base_helix_angle_rad,
                (beta.tan() * at.cos()).atan(),
            ),
            ("d1", 2e3 * g.reference_radius_m[0], d[0]),
            ("d2", 2e3 * g.reference_radius_m[1], d[1]),
            ("db1", 2e3 * g.base_radius_m[0], db[0]),
            ("db2", 2e3 * g.base_radius_m[1], db[1]),
            ("da1", 2e3 * g.tip_radius_m[0], da[0]),
            ("da2", 2e3 * g.tip_radius_m[1], da[1]),
            ("df1", 2e3 * g.root_radius_m[0], df[0]),
            ("df2", 2e3 * g.root_radius_m[1], df[1]),
            ("a", g.reference_center_distance_m * 1e3, a),
            ("alpha_wt", g.working_pressure_angle_rad, awt),
            ("a_w", g.center_distance_m * 1e3, aw),
            ("p_bt", g.base_pitch_m * 1e3, pbt),
            ("eps_alpha", g.contact_ratio, eps_a),
            ("eps_beta", g.overlap_ratio, eps_b),
            (
                "eps_beta = b tan beta_b / p_bt",
                g.overlap_ratio,
                s.face_width_mm * bb.tan() / pbt,
            ),
            ("eps_gamma", g.total_contact_ratio, eps_a + eps_b),
            ("z_n1", g.virtual_teeth[0], zn[0]),
            ("z_n2", g.virtual_teeth[1], zn[1]),
            ("stagger", g.contact_line_stagger_m() * 1e3, eps_b * pbt),
        ];
        for (name, got, want) in checks {
            assert!(
                rel(got, want) < 1e-9,
                "β = {}: {name} = {got}, closed form {want}",
                s.helix_angle_deg
            );
        }
    }
}

/// ISO/TR 6336-30:2017 Example 1 (m_n 8, z 17/103, x 0.145/0, β 15.8°, b 100, a_w 500, rack D),
/// as reproduced by the Drivetrain code (gfsReboucas/Drivetrain, `MATISO_6336.m`): z_n and the
/// ISO 6336-1 stiffness values; the geometry values are the reference note's recomputation.
#[test]
fn iso_tr_6336_30_example_1_geometry_and_iso_stiffness() {
    let g = PairGeometry::new(&iso_tr_example_1()).unwrap();
    let deg = |r: f64| r.to_degrees();
    let mm2 = |r: f64| 2e3 * r;
    let close = |name: &str, got: f64, want: f64, tol: f64| {
        assert!(
            (got - want).abs() <= tol,
            "{name}: {got} vs {want} (±{tol})"
        );
    };
    close(
        "α_t [°]",
        deg(g.transverse_pressure_angle_rad),
        20.7197,
        1e-4,
    );
    close("β_b [°]", deg(g.base_helix_angle_rad), 14.8245, 1e-4);
    close("d1", mm2(g.reference_radius_m[0]), 141.340, 1e-3);
    close("d2", mm2(g.reference_radius_m[1]), 856.355, 1e-3);
    close("d_b1", mm2(g.base_radius_m[0]), 132.199, 1e-3);
    close("d_b2", mm2(g.base_radius_m[1]), 800.968, 1e-3);
    close("a", g.reference_center_distance_m * 1e3, 498.847, 1e-3);
    close("α_wt [°]", deg(g.working_pressure_angle_rad), 21.0661, 1e-4);
    close("d_a1", mm2(g.tip_radius_m[0]), 159.660, 1e-3);
    close("d_a2", mm2(g.tip_radius_m[1]), 872.355, 1e-3);
    close("g_α", g.line_of_action.length() * 1e3, 37.851, 1e-3);
    close("p_bt", g.base_pitch_m * 1e3, 24.4302, 1e-4);
    close("ε_α", g.contact_ratio, 1.5493, 1e-4);
    close("ε_β", g.overlap_ratio, 1.0834, 1e-4);
    close("ε_γ", g.total_contact_ratio, 2.6327, 1e-4);
    close("z_n1", g.virtual_teeth[0], 18.905, 1e-3);
    close("z_n2", g.virtual_teeth[1], 114.543, 1e-3);
    let iso = iso6336_method_b(&g, &MaterialSpec::default());
    close("c'_th", iso.theoretical_single_n_per_mm_um, 17.85584, 1e-4);
    close("c'", iso.single_stiffness_n_per_mm_um, 12.37047, 1e-4);
    // The reference's c_γα = 17.46485 implies ε_α = 1.5491 (from d_Na or rounding); with our
    // ε_α = 1.5493 from d_a the formula gives 17.4672 (+0.013 %).
    close("c_γα", iso.mesh_stiffness_n_per_mm_um, 17.46485, 3e-3);
    let implied = 12.37047 * (0.75 * 1.5491 + 0.25);
    close("c_γα at the reference's ε_α", implied, 17.46485, 3e-4);
}

#[test]
fn iso6336_helical_c_prime_uses_virtual_teeth_and_cos_beta() {
    for beta in [10.0, 20.0, 30.0] {
        let g = PairGeometry::new(&h1(30.0, beta)).unwrap();
        let iso = iso6336_method_b(&g, &MaterialSpec::default());
        let bb = g.base_helix_angle_rad;
        let b = beta.to_radians();
        let zn = 24.0 / (bb.cos().powi(2) * b.cos());
        let zn2 = 49.0 / (bb.cos().powi(2) * b.cos());
        let q = 0.04723 + 0.15551 / zn + 0.25791 / zn2;
        let c_b = (1.0 + 0.5 * (1.2 - 1.25)) * 1.0;
        let c1 = 0.8 * c_b * b.cos() / q;
        assert!(
            rel(iso.single_stiffness_n_per_mm_um, c1) < 1e-12,
            "β {beta}"
        );
        assert!(
            rel(
                iso.mesh_stiffness_n_per_mm_um,
                c1 * (0.75 * g.contact_ratio + 0.25)
            ) < 1e-12
        );
    }
}

/// Total stiffness of each sample of the spur pair of the same transverse section (ε_β → 0).
fn transverse_spur(g: &PairGeometry, samples: usize) -> MeshStiffnessTable {
    let m = HelicalMesh::new(g, &MaterialSpec::default(), SliceMethod::Exact).unwrap();
    m.section().table(samples).unwrap()
}

#[test]
fn slice_sum_converges_to_the_exact_integral() {
    let mat = MaterialSpec::default();
    let samples = 360;
    println!("slice-count convergence (k_m [N/µm], ripple (max − min)/mean):");
    for (name, spec) in [
        ("ISO/TR 6336-30 ex. 1", iso_tr_example_1()),
        ("z 24/49 β 20° b 30 mm", h1(30.0, 20.0)),
    ] {
        let g = PairGeometry::new(&spec).unwrap();
        let exact = HelicalMesh::new(&g, &mat, SliceMethod::Exact)
            .unwrap()
            .table(samples)
            .unwrap();
        let kmax_line = (0..=200)
            .map(|i| {
                HelicalMesh::new(&g, &mat, SliceMethod::Exact)
                    .unwrap()
                    .line_stiffness(i as f64 / 200.0 * g.line_of_action.length())
            })
            .fold(0.0, f64::max);
        println!(
            "  {name}: ε_α {:.4}, ε_β {:.4}; exact k_m {:.2}, ripple {:.5}",
            g.contact_ratio,
            g.overlap_ratio,
            exact.mean() * 1e-6,
            exact.ripple()
        );
        for ns in [10, 20, 50, 100] {
            let t = HelicalMesh::new(&g, &mat, SliceMethod::Slices(ns))
                .unwrap()
                .table(samples)
                .unwrap();
            let (dk, dr) = (
                rel(t.mean(), exact.mean()),
                (t.ripple() - exact.ripple()).abs(),
            );
            println!(
                "    N_s = {ns:3}: k_m {:.2} ({:+.2e}), ripple {:.5} (|Δ| {:.5}, bound 2k′b/(N_s k_m) = {:.5})",
                t.mean() * 1e-6,
                t.mean() / exact.mean() - 1.0,
                t.ripple(),
                dr,
                2.0 * kmax_line * g.face_width_m() / (ns as f64 * exact.mean())
            );
            // The mean is exact for any slice count (each slice's phase average is the path
            // average); only the phase sampling of the table remains.
            assert!(dk < 2e-3, "{name} N_s {ns}: k_m off by {dk:.2e}");
            // Each slice entering or leaving contact is a step of k′·b/N_s.
            let bound = 2.0 * kmax_line * g.face_width_m() / (ns as f64 * exact.mean());
            assert!(
                dr <= bound,
                "{name} N_s {ns}: ripple off by {dr:.5} > {bound:.5}"
            );
        }
    }
}

#[test]
fn exact_integral_and_the_spur_limit() {
    // A tiny helix angle: the slice integral becomes the spur model of (almost) the same pair.
    let mat = MaterialSpec::default();
    let spur = analytical_table(&PairGeometry::new(&h1(30.0, 0.0)).unwrap(), &mat, 512).unwrap();
    let hel = analytical_table(&PairGeometry::new(&h1(30.0, 1e-4)).unwrap(), &mat, 512).unwrap();
    assert!(
        rel(hel.mean(), spur.mean()) < 1e-5,
        "{} vs {}",
        hel.mean(),
        spur.mean()
    );
    let differ = spur
        .total()
        .zip(hel.total())
        .filter(|(a, b)| rel(*b, *a) > 1e-5)
        .count();
    assert!(
        differ <= 4,
        "{differ} samples differ (only those at a contact change may)"
    );
    // β = 0 written explicitly is the spur pair, bit for bit.
    let mut s = h1(30.0, 0.0);
    s.helix_angle_deg = 0.0;
    let again = analytical_table(&PairGeometry::new(&s).unwrap(), &mat, 512).unwrap();
    assert_eq!(again, spur);
}

#[test]
fn ripple_vs_overlap_ratio_vanishes_at_integer_eps_beta_far_below_spur() {
    let mat = MaterialSpec::default();
    let beta: f64 = 20.0;
    let g0 = PairGeometry::new(&h1(30.0, beta)).unwrap();
    // b for a given ε_β at this β: b = ε_β π m_n / sin β.
    let b_of = |eps: f64| eps * PI * 2.5 / beta.to_radians().sin();
    let spur = transverse_spur(&g0, 1024).ripple();
    println!(
        "ripple (max − min)/mean vs ε_β, z 24/49, m_n 2.5, β 20°, ε_α {:.4}; spur of the same \
         transverse section: {spur:.4}",
        g0.contact_ratio
    );
    println!("  ε_β   ripple   constant-k′ formula min(a,1−a,b,1−b)/(ε_α ε_β)");
    let ea = g0.contact_ratio;
    let mut curve = vec![(0.0, spur)];
    for i in 1..=22 {
        let eps = i as f64 * 0.1;
        let g = PairGeometry::new(&h1(b_of(eps), beta)).unwrap();
        assert!((g.overlap_ratio - eps).abs() < 1e-12);
        let r = analytical_table(&g, &mat, 1024).unwrap().ripple();
        let (fa, fb) = (ea.fract(), eps.fract());
        let formula = fa.min(1.0 - fa).min(fb).min(1.0 - fb) / (ea * eps);
        println!("  {eps:.1}   {r:.4}   {formula:.4}");
        curve.push((eps, r));
    }
    let at = |e: f64| curve.iter().find(|c| (c.0 - e).abs() < 1e-9).unwrap().1;
    assert!(spur > 0.3, "spur ripple {spur}");
    // ε_β = 1 and 2: the contact-line window spans whole base pitches: k is constant up to the
    // Hermite interpolation of K and the 1024-sample phase grid.
    assert!(
        at(1.0) < 1e-3 && at(1.0) < spur / 100.0,
        "ε_β = 1: {}",
        at(1.0)
    );
    assert!(at(2.0) < 1e-3, "ε_β = 2: {}", at(2.0));
    // ... and they are local minima of the curve.
    for e in [1.0, 2.0] {
        assert!(
            at(e) < at(e - 0.1) && at(e) < at(e + 0.1),
            "no minimum at ε_β = {e}"
        );
    }
    // Between the integers the ripple comes back (ε_β = 1.5: half-pitch offset).
    assert!(at(1.5) > 20.0 * at(1.0));
}

#[test]
fn mean_stiffness_against_iso_c_gamma_alpha_for_three_helix_angles() {
    let mat = MaterialSpec::default();
    println!("k_m vs ISO 6336-1 c_γα·b (z 24/49, m_n 2.5, x 0, b 30 mm):");
    let g_spur = PairGeometry::new(&h1(30.0, 0.0)).unwrap();
    let spur_ratio = analytical_table(&g_spur, &mat, 1024).unwrap().mean() * 1e-6
        / iso6336_method_b(&g_spur, &mat).mesh_stiffness_n_per_um;
    println!("  β =  0°: k_m / c_γα·b = {spur_ratio:.3}");
    for beta in [10.0, 20.0, 30.0] {
        let g = PairGeometry::new(&h1(30.0, beta)).unwrap();
        let t = analytical_table(&g, &mat, 1024).unwrap();
        let iso = iso6336_method_b(&g, &mat);
        let km = t.mean() * 1e-6;
        let ratio = km / iso.mesh_stiffness_n_per_um;
        // The transverse-section model without the cos β of ISO's c′: k_m·cos β / c_γα·b.
        println!(
            "  β = {beta:2}°: k_m {km:.1} N/µm, c_γα·b {:.1} N/µm, ratio {ratio:.3}, \
             ratio·cos β {:.3}, ε_α {:.4}, ε_β {:.4}, ripple {:.4}",
            iso.mesh_stiffness_n_per_um,
            ratio * beta.to_radians().cos(),
            g.contact_ratio,
            g.overlap_ratio,
            t.ripple()
        );
        // Within the band the spur model has against ISO, widened by ISO's cos β, which the
        // transverse-section slice model does not have.
        assert!(
            ratio > spur_ratio * 0.95 && ratio < spur_ratio / beta.to_radians().cos() * 1.1,
            "β {beta}: ratio {ratio:.3} (spur {spur_ratio:.3})"
        );
    }
}

/// More than three tooth pairs in contact (ε_γ > 3) fold into the three slots; with equal
/// (zero) gaps the dynamics see only the sum, so a table with everything in slot 0 gives the
/// same response.
#[test]
fn more_than_three_pairs_fold_into_the_slots_exactly() {
    let mat = MaterialSpec::default();
    let spec = h1(45.0, 30.0); // ε_β ≈ 2.86, ε_γ ≈ 4.4
    let g = PairGeometry::new(&spec).unwrap();
    assert!(g.total_contact_ratio > 3.5, "ε_γ {}", g.total_contact_ratio);
    let m = HelicalMesh::new(&g, &mat, SliceMethod::Exact).unwrap();
    // Slots against the tooth pairs summed directly.
    let mut most = 0;
    for i in 0..200 {
        let phase = i as f64 / 200.0;
        let slots = m.slot_stiffness(phase);
        let pairs: Vec<f64> = (-6..6)
            .map(|n| m.tooth_pair_stiffness((phase + n as f64) * g.base_pitch_m))
            .filter(|k| *k > 0.0)
            .collect();
        most = most.max(pairs.len());
        let sum: f64 = pairs.iter().sum();
        assert!(rel(slots.iter().sum(), sum) < 1e-12);
        assert!(slots[0] > 0.0);
    }
    assert!(most >= 4, "at most {most} pairs in contact");
    // Dynamics: the folded 3-slot table vs all stiffness in slot 0.
    let steps = 128u32;
    let kfun = |p: f64| m.slot_stiffness(p);
    let km = analytical_table(&g, &mat, 1024).unwrap().mean();
    let folded = NodeTable::build(steps, km, &kfun, &|_| [0.0; MAX_PAIRS]);
    let mut summed = folded.clone();
    for row in summed.data.chunks_mut(NODE_STRIDE) {
        let s: f64 = row[NODE_KAPPA..NODE_KAPPA + MAX_PAIRS].iter().sum();
        row[NODE_KAPPA] = s;
        row[NODE_KAPPA + 1] = 0.0;
        row[NODE_KAPPA + 2] = 0.0;
    }
    summed.slots = 1;
    let lane = |omega: f64, delta: f64, ste: f64, table: u32, slots: u32| {
        LaneParams::new(
            &LaneInputs {
                speed_ratio: omega,
                damping_ratio: 0.05,
                load_um: 1.0,
                backlash_um: delta,
                ste_amplitude_um: ste,
                dte0_um: 1.0,
                velocity0: 0.0,
            },
            table,
            slots,
        )
    };
    let mut lanes = vec![];
    for &(om, d, a) in &[
        (0.5, 20.0, 0.0),
        (0.9, 2.0, 1.5),
        (1.0, 0.5, 3.0),
        (1.3, 20.0, 0.5),
    ] {
        lanes.push(lane(om, d, a, 0, folded.slots));
        lanes.push(lane(om, d, a, 1, 1));
    }
    let sched = Schedule {
        steps_per_mesh: steps,
        transient_mesh_cycles: 100,
        record_mesh_cycles: 50,
    };
    let batch = Batch {
        schedule: sched,
        tables: vec![folded, summed],
        lanes,
        systems: Vec::new(),
        groups: Default::default(),
    };
    let states = run_batch::<f64>(&batch, &Control::default()).unwrap();
    for pair in states.chunks(2).zip(batch.lanes.chunks(2)) {
        let (s, p) = pair;
        let a = finalize(&s[0], &p[0], &sched, 1.0, 1.0);
        let b = finalize(&s[1], &p[1], &sched, 1.0, 1.0);
        assert_eq!(a.regime, b.regime);
        let scale = a.dte_pp_um.max(1e-3);
        for (x, y) in [
            (a.dte_mean_um, b.dte_mean_um),
            (a.dte_pp_um, b.dte_pp_um),
            (a.dte_rms_um, b.dte_rms_um),
        ] {
            assert!((x - y).abs() <= 1e-9 * scale.max(x.abs()), "{x} vs {y}");
        }
        assert!(rel(a.dynamic_factor, b.dynamic_factor) < 1e-9);
    }
}

fn pair_file(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

const H1_TOML: &str =
    "[pair]\nteeth = [24, 49]\nmodule_mm = 2.5\nhelix_angle_deg = 20.0\nface_width_mm = 30.0\n";

#[test]
fn stiffness_json_has_the_helical_keys() {
    let dir = tempfile::tempdir().unwrap();
    let p = pair_file(dir.path(), "h.toml", H1_TOML);
    let o = gearsweep(&["stiffness", p.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = PairGeometry::new(&h1(30.0, 20.0)).unwrap();
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing"));
    assert_eq!(f("helix_angle_deg"), 20.0);
    assert!(
        rel(
            f("base_helix_angle_deg"),
            g.base_helix_angle_rad.to_degrees()
        ) < 1e-12
    );
    assert!(rel(f("transverse_module_mm"), 2.5 / 20f64.to_radians().cos()) < 1e-12);
    assert!(
        rel(
            f("transverse_pressure_angle_deg"),
            g.transverse_pressure_angle_rad.to_degrees()
        ) < 1e-12
    );
    assert!(
        rel(
            f("overlap_ratio"),
            30.0 * 20f64.to_radians().sin() / (PI * 2.5)
        ) < 1e-12
    );
    assert!(rel(f("total_contact_ratio"), g.contact_ratio + g.overlap_ratio) < 1e-12);
    assert!(
        rel(f("contact_ratio"), g.contact_ratio) < 1e-12,
        "contact_ratio stays ε_α"
    );
    let m = &v["mesh_stiffness_n_per_um"];
    let r = m["ripple"].as_f64().unwrap();
    let (mx, mn, mean) = (
        m["max"].as_f64().unwrap(),
        m["min"].as_f64().unwrap(),
        m["mean"].as_f64().unwrap(),
    );
    assert!(rel(r, (mx - mn) / mean) < 1e-9);
    // The spur pair has the keys too, with β = 0 and ε_γ = ε_α.
    let gp1 = repo("sweeps/pairs/gp1.toml");
    let o = gearsweep(&["stiffness", gp1.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["helix_angle_deg"].as_f64(), Some(0.0));
    assert_eq!(v["overlap_ratio"].as_f64(), Some(0.0));
    assert_eq!(v["total_contact_ratio"], v["contact_ratio"]);
    assert_eq!(v["transverse_pressure_angle_deg"].as_f64(), Some(20.0));
}

#[test]
fn helix_angle_outside_0_to_45_degrees_is_rejected_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = pair_file(dir.path(), "h.toml", H1_TOML);
    for bad in ["-1", "45.5", "90", "nan"] {
        let o = gearsweep(&[
            "stiffness",
            p.to_str().unwrap(),
            "--set",
            &format!("pair.helix_angle_deg={bad}"),
        ]);
        assert_eq!(o.status.code(), Some(2), "β = {bad}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("pair.helix_angle_deg")
                && e.contains("helix angle range")
                && e.contains("45"),
            "β = {bad}: {e}"
        );
    }
    let o = gearsweep(&[
        "stiffness",
        p.to_str().unwrap(),
        "--set",
        "pair.helix_angle_deg=45",
    ]);
    assert!(
        o.status.success(),
        "β = 45 is allowed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn simulate_reports_the_normal_force_of_a_helical_pair() {
    let dir = tempfile::tempdir().unwrap();
    let body = format!(
        "{H1_TOML}\n[dynamics]\ndamping_ratio = 0.05\n[operating]\nspeed_ratio = 0.7\nload_n_per_mm = 100\nbacklash_um = 20\n[integration]\ntransient_mesh_cycles = 20\nrecord_mesh_cycles = 10\n"
    );
    let p = pair_file(dir.path(), "case.toml", &body);
    let o = gearsweep(&["simulate", p.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = PairGeometry::new(&h1(30.0, 20.0)).unwrap();
    let want = 100.0 / g.base_helix_angle_rad.cos();
    assert!(rel(v["normal_load_n_per_mm"].as_f64().unwrap(), want) < 1e-12);
    let o = gearsweep(&["simulate", p.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("F_bn/b") && text.contains(&format!("{want:.4}")),
        "{text}"
    );
    // A spur case has no such key.
    let spur = body.replace("helix_angle_deg = 20.0\n", "");
    let p = pair_file(dir.path(), "spur.toml", &spur);
    let o = gearsweep(&["simulate", p.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("normal_load_n_per_mm").is_none());
}

/// A small helical sweep: β × b × speed (the shipped sweep's pair, shortened).
const SMALL_HELICAL_SWEEP: &str = "[pair]\nteeth = [24, 49]\nmodule_mm = 2.5\nhelix_angle_deg = 20.0\nface_width_mm = 30.0\n\
[dynamics]\ndamping_ratio = 0.05\n[operating]\nload_n_per_mm = 100.0\nbacklash_um = 20.0\n\
[integration]\nsteps_per_mesh = 128\ntransient_mesh_cycles = 100\nrecord_mesh_cycles = 40\n\
[sweep]\nhelix_angle_deg = [0, 15, 20]\nface_width_mm = [10, 22.9635, 35]\nspeed_ratio = { from = 0.4, to = 1.4, steps = 11 }\n";

fn run_sweep(dir: &Path, file: &Path, name: &str, backend: &str) -> Vec<HashMap<String, String>> {
    let out = dir.join(name);
    let o = gearsweep(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        backend,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|x| {
            h.iter()
                .cloned()
                .zip(x.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn helical_sweep_writes_helix_angle_and_stiffness_ripple_columns() {
    let dir = tempfile::tempdir().unwrap();
    let f = pair_file(dir.path(), "s.toml", SMALL_HELICAL_SWEEP);
    let rows = run_sweep(dir.path(), &f, "cpu", "cpu");
    assert_eq!(rows.len(), 3 * 3 * 11);
    let mat = MaterialSpec::default();
    let mut df_by_b: HashMap<String, f64> = HashMap::new();
    for r in &rows {
        let beta: f64 = r["helix_angle_deg"].parse().unwrap();
        let b: f64 = r["face_width_mm"].parse().unwrap();
        let g = PairGeometry::new(&h1(b, beta)).unwrap();
        let want = analytical_table(&g, &mat, 1024).unwrap().ripple();
        let got: f64 = r["stiffness_ripple"].parse().unwrap();
        assert!(rel(got, want) < 1e-12, "β {beta} b {b}: {got} vs {want}");
        if beta == 20.0 {
            let df: f64 = r["dynamic_factor"].parse().unwrap();
            let e = df_by_b.entry(r["face_width_mm"].clone()).or_insert(0.0);
            *e = e.max(df);
        }
    }
    // At β = 20°, b = 22.9635 mm is ε_β = 1: the smallest ripple and the smallest peak
    // dynamic factor over the speeds.
    let (lo, one, hi) = (df_by_b["10"], df_by_b["22.9635"], df_by_b["35"]);
    assert!(
        one < lo && one < hi,
        "peak K_v: b 10 {lo}, ε_β=1 {one}, b 35 {hi}"
    );
    assert!(one < 1.05, "ε_β = 1: peak dynamic factor {one}");
    // A spur sweep has no stiffness_ripple column.
    let spur = SMALL_HELICAL_SWEEP
        .replace("helix_angle_deg = [0, 15, 20]\n", "")
        .replace("helix_angle_deg = 20.0\n", "");
    let f = pair_file(dir.path(), "spur.toml", &spur);
    let rows = run_sweep(dir.path(), &f, "spur", "cpu");
    assert!(!rows[0].contains_key("stiffness_ripple"));
}

/// GPU–CPU parity on a helical sweep, with the tolerances of `sweep::gpu_and_cpu_backends_give_matching_metrics`.
#[test]
fn helical_sweep_gpu_matches_cpu() {
    if !have_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let f = pair_file(dir.path(), "s.toml", SMALL_HELICAL_SWEEP);
    let (rc, rg) = (
        run_sweep(dir.path(), &f, "cpu", "cpu"),
        run_sweep(dir.path(), &f, "gpu", "gpu"),
    );
    assert_eq!(rc.len(), rg.len());
    let (mut regime_mismatch, mut compared) = (0, 0);
    for (a, b) in rc.iter().zip(&rg) {
        assert_eq!(a["point_id"], b["point_id"]);
        assert_eq!(a["stiffness_ripple"], b["stiffness_ripple"]);
        if a["regime"] != b["regime"] {
            regime_mismatch += 1;
            continue;
        }
        if a["period"] == "0" {
            continue;
        }
        compared += 1;
        let scale = a["dte_pp_um"]
            .parse::<f64>()
            .unwrap()
            .max(a["dte_mean_um"].parse::<f64>().unwrap().abs())
            .max(1e-3);
        for col in ["dte_mean_um", "dte_pp_um", "dte_rms_um", "dte_max_um"] {
            let (x, y): (f64, f64) = (a[col].parse().unwrap(), b[col].parse().unwrap());
            assert!(
                (x - y).abs() < 2e-3 * scale,
                "point {} {col}: cpu {x} gpu {y}",
                a["point_id"]
            );
        }
        let (x, y): (f64, f64) = (
            a["dynamic_factor"].parse().unwrap(),
            b["dynamic_factor"].parse().unwrap(),
        );
        assert!(
            (x - y).abs() < 2e-3 * x,
            "point {} dynamic_factor: cpu {x} gpu {y}",
            a["point_id"]
        );
    }
    assert!(
        regime_mismatch <= rc.len() / 10,
        "{regime_mismatch} regime mismatches"
    );
    assert!(
        compared >= rc.len() / 2,
        "only {compared} periodic points compared"
    );
}

/// ISO 6336-1 Method B K_v of a helical pair (issue 21): ISO/TR 6336-30:2017 Example 1 in all
/// four speed ranges, against the standard's formulas evaluated here from the example's inputs
/// (closed-form geometry, the published c′ = 12.37047 N/(mm·µm), eq. 30 m_red): c_γα with the
/// transverse ε_α (not ε_γ), the line load with cos α_t (not cos α_n), the C_v column by ε_γ.
/// The code before the fix put N = 1.0 in the subcritical range (its N was 0.797 of ISO's).
#[test]
fn iso6336_kv_of_a_helical_pair_in_all_four_speed_ranges() {
    use gearsweep::model::iso_kv::{Iso6336Spec, IsoPair, SpeedRange};
    let bore = [40.0, 200.0];
    let spec = PairSpec {
        bore_diameter_mm: Some(bore),
        ..iso_tr_example_1()
    };
    let g = PairGeometry::new(&spec).unwrap();
    let (ka, fpb, ffa, ca) = (1.25, 12.0, 10.0, 30.0);
    let iso_spec = Iso6336Spec {
        pitch_deviation_um: Some(fpb),
        profile_deviation_um: Some(ffa),
        tip_relief_um: Some(ca),
        application_factor: Some(ka),
        ..Iso6336Spec::default()
    };
    let iso = IsoPair::new(&iso_spec, &g, &MaterialSpec::default(), None).unwrap();

    // The example, from its inputs alone.
    let (mn, an, beta, b, aw) = (
        8.0_f64,
        20f64.to_radians(),
        15.8f64.to_radians(),
        100.0,
        500.0,
    );
    let (z, x) = ([17.0, 103.0], [0.145, 0.0]);
    let at = (an.tan() / beta.cos()).atan();
    let mt = mn / beta.cos();
    let d = [z[0] * mt, z[1] * mt];
    let db = [d[0] * at.cos(), d[1] * at.cos()];
    let da = [
        d[0] + 2.0 * mn * (1.0 + x[0]),
        d[1] + 2.0 * mn * (1.0 + x[1]),
    ];
    let df = [
        d[0] - 2.0 * mn * (1.4 - x[0]),
        d[1] - 2.0 * mn * (1.4 - x[1]),
    ];
    let awt = ((d[0] + d[1]) / 2.0 * at.cos() / aw).acos();
    let g_alpha = 0.5 * (da[0] * da[0] - db[0] * db[0]).sqrt()
        + 0.5 * (da[1] * da[1] - db[1] * db[1]).sqrt()
        - aw * awt.sin();
    let eps_a = g_alpha / (PI * mt * at.cos());
    let eps_b = b * beta.sin() / (PI * mn);
    let eps_g = eps_a + eps_b;
    assert!(eps_g > 2.0, "the ε_γ > 2 column: {eps_g}");
    let c_prime = 12.37047; // ISO/TR 6336-30 Example 1
    let dm = [(da[0] + df[0]) / 2.0, (da[1] + df[1]) / 2.0];
    let q = [bore[0] / dm[0], bore[1] / dm[1]];
    let rho = 7850e-9; // kg/mm³
    let u = z[1] / z[0];
    let m_red = PI / 8.0 * (dm[0] / db[0]).powi(2) * dm[0] * dm[0]
        / (1.0 / ((1.0 - q[0].powi(4)) * rho) + 1.0 / ((1.0 - q[1].powi(4)) * rho * u * u));
    let (cv1, cv5) = (0.32, 0.47);
    let cv2 = 0.57 / (eps_g - 0.3);
    let cv3 = 0.096 / (eps_g - 1.56);
    let cv4 = (0.57 - 0.05 * eps_g) / (eps_g - 1.44);
    let cv6 = 0.12 / (eps_g - 1.74);
    let cv7 = if eps_g <= 2.5 {
        0.125 * (PI * (eps_g - 2.0)).sin() + 0.875
    } else {
        1.0
    };

    // Two loads: w ≥ 100 N/mm (N_S = 0.85) and w < 100 N/mm (c′ × (w/100)^0.25, lower N_S).
    for f_bt in [40_000.0, 4_000.0] {
        let w = f_bt * at.cos() * ka / b;
        let c1 = if w < 100.0 {
            c_prime * (w / 100.0).powf(0.25)
        } else {
            c_prime
        };
        let c_ga = c1 * (0.75 * eps_a + 0.25);
        let n_e1 = 30000.0 / (PI * z[0]) * (c_ga / m_red).sqrt();
        let ns = if w >= 100.0 {
            0.85
        } else {
            0.5 + 0.35 * (w / 100.0).sqrt()
        };
        let (bp, bf, bk) = (c1 * fpb / w, c1 * ffa / w, (1.0 - c1 * ca / w).abs());
        let main = cv1 * bp + cv2 * bf + cv4 * bk + 1.0;
        let sup = cv5 * bp + cv6 * bf + cv7;
        let n_sub = 0.9 * ns;
        for (n, range, kv) in [
            (
                n_sub,
                SpeedRange::Subcritical,
                n_sub * (cv1 * bp + cv2 * bf + cv3 * bk) + 1.0,
            ),
            (1.0, SpeedRange::MainResonance, main),
            (
                1.3,
                SpeedRange::Intermediate,
                sup + (main - sup) * (1.5 - 1.3) / 0.35,
            ),
            (2.0, SpeedRange::Supercritical, sup),
        ] {
            let got = iso.kv(n * n_e1, f_bt);
            let what = format!("F_bt {f_bt} N (w {w:.1} N/mm), N {n}: {got:?}");
            assert_eq!(got.range, range, "{what}");
            // c′ from the code's q′ against the published 5 digits; ε_α from d_a here.
            assert!(rel(got.resonance_ratio, n) < 2e-5, "{what}");
            assert!(rel(got.kv, kv) < 1e-4, "{what}: want K_v {kv}");
        }
    }
}

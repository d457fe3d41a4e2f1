//! Pair geometry against independent references: the FZG type C gears (GEARpie report C14,
//! no tip shortening), closed-form identities, the small-Δa backlash law and the rejection rules.

use gearsweep::geometry::{GeometryOptions, PairGeometry, PairSpec};

fn spec(teeth: [u32; 2], m: f64, x: [f64; 2], b: f64) -> PairSpec {
    PairSpec {
        teeth,
        module_mm: m,
        profile_shift: x,
        pressure_angle_deg: 20.0,
        face_width_mm: b,
        helix_angle_deg: 0.0,
        center_distance_mm: None,
        addendum_coeff: 1.0,
        dedendum_coeff: 1.25,
        tool_tip_radius_coeff: 0.38,
        bore_diameter_mm: None,
    }
}

fn mm(v: f64) -> f64 {
    v * 1e3
}

fn err(s: &PairSpec) -> String {
    PairGeometry::new(s)
        .expect_err("pair should be rejected")
        .to_string()
}

#[test]
fn fzg_type_c() {
    // GEARpie REPORT/C14.txt: m = 4.5, z = 16/24, x = 0.1817/0.1715, b = 14, no tip shortening.
    let g = PairGeometry::new(&spec([16, 24], 4.5, [0.1817, 0.1715], 14.0)).unwrap();
    assert!(
        (mm(g.center_distance_m) - 91.5).abs() < 0.005,
        "a_w {}",
        mm(g.center_distance_m)
    );
    assert!((g.working_pressure_angle_rad.to_degrees() - 22.4389).abs() < 1e-3);
    for (got, want) in [
        (g.base_radius_m[0], 33.829),
        (g.base_radius_m[1], 50.743),
        (g.root_radius_m[0], 31.193),
        (g.root_radius_m[1], 49.147),
        (g.tip_radius_m[0], 41.318),
        (g.tip_radius_m[1], 59.272),
        (g.t1t2_m, 34.93),
    ] {
        assert!((mm(got) - want).abs() < 0.006, "{} vs {want}", mm(got));
    }
    assert!(
        (g.contact_ratio - 1.4624).abs() < 1e-4,
        "ε_α {}",
        g.contact_ratio
    );
    let l = g.line_of_action;
    assert!((mm(l.a) - 4.295).abs() < 1e-3);
    for (got, want) in [
        (l.b - l.a, 6.14),
        (l.c - l.a, 9.68),
        (l.d - l.a, 13.28),
        (l.e - l.a, 19.43),
    ] {
        assert!((mm(got) - want).abs() < 0.006, "{} vs {want}", mm(got));
    }
    assert_eq!(g.backlash_m, 0.0);
}

#[test]
fn closed_form_identities() {
    for s in [
        spec([16, 24], 4.5, [0.1817, 0.1715], 14.0),
        spec([18, 29], 3.0, [0.8, -0.66], 12.0),
        spec([18, 76], 1.5, [0.8, -0.82], 12.0),
        spec([25, 60], 2.0, [0.0, 0.0], 20.0),
    ] {
        let g = PairGeometry::new(&s).unwrap();
        let l = g.line_of_action;
        let pb = std::f64::consts::PI * s.module_mm * 1e-3 * 20f64.to_radians().cos();
        assert!((g.base_pitch_m - pb).abs() < 1e-15);
        assert!(
            (l.e - l.a - g.contact_ratio * pb).abs() < 1e-12,
            "AE = ε_α p_b"
        );
        assert!((l.d - l.a - pb).abs() < 1e-12, "AD = p_b");
        assert!((l.e - l.b - pb).abs() < 1e-12, "BE = p_b");
        // (C may lie inside a double-contact zone with large profile shifts: GP1 has C < B.)
        assert!(
            l.a < l.b && l.b < l.d && l.d < l.e && l.a < l.c && l.c < l.e,
            "{l:?}"
        );
        // C divides T1T2 in the ratio of the base radii.
        let r = g.base_radius_m;
        assert!((l.c / g.t1t2_m - r[0] / (r[0] + r[1])).abs() < 1e-12);
        // a_w cos α_w = a cos α
        assert!(
            (g.center_distance_m * g.working_pressure_angle_rad.cos()
                - g.reference_center_distance_m * 20f64.to_radians().cos())
            .abs()
                < 1e-15
        );
        // Partial contact ratios add up: ε_α = ε_1 + ε_2 (ISO 21771).
        let (aw, ra) = (g.working_pressure_angle_rad, g.tip_radius_m);
        let z = [s.teeth[0] as f64, s.teeth[1] as f64];
        let e: f64 = (0..2)
            .map(|i| z[i] * ((r[i] / ra[i]).acos().tan() - aw.tan()) / (2.0 * std::f64::consts::PI))
            .sum();
        assert!((e - g.contact_ratio).abs() < 1e-12);
    }
}

#[test]
fn symmetric_pair_is_symmetric_about_the_pitch_point() {
    let g = PairGeometry::new(&spec([30, 30], 2.0, [0.2, 0.2], 10.0)).unwrap();
    let l = g.line_of_action;
    assert!((l.c - g.t1t2_m / 2.0).abs() < 1e-15);
    assert!(((l.c - l.a) - (l.e - l.c)).abs() < 1e-14);
    assert!(((l.b - l.a) - (l.e - l.d)).abs() < 1e-14);
    assert_eq!(g.tip_radius_m[0], g.tip_radius_m[1]);
}

#[test]
fn standard_pair_has_zero_shift_geometry() {
    // x1 + x2 = 0: a_w = a, α_w = α, no tip shortening.
    let g = PairGeometry::new(&spec([20, 40], 2.5, [0.3, -0.3], 10.0)).unwrap();
    assert!((mm(g.center_distance_m) - 75.0).abs() < 1e-9);
    assert!((g.working_pressure_angle_rad.to_degrees() - 20.0).abs() < 1e-9);
    assert!(g.tip_shortening_coeff.abs() < 1e-12);
}

#[test]
fn backlash_from_a_larger_centre_distance() {
    let mut s = spec([18, 29], 3.0, [0.8, -0.66], 12.0);
    let g0 = PairGeometry::new(&s).unwrap();
    // Small Δa: j_bn ≈ 2 Δa sin α_w (textbook first-order law).
    let da = 1e-3; // mm
    s.center_distance_mm = Some(mm(g0.center_distance_m) + da);
    let g = PairGeometry::new(&s).unwrap();
    let expect = 2.0 * da * 1e-3 * g0.working_pressure_angle_rad.sin();
    assert!(
        (g.backlash_m - expect).abs() < 1e-3 * expect,
        "{} vs {expect}",
        g.backlash_m
    );
    // Exactly the zero-backlash distance gives none.
    s.center_distance_mm = Some(mm(g0.center_distance_m));
    assert!(PairGeometry::new(&s).unwrap().backlash_m.abs() < 1e-12);
}

#[test]
fn tip_shortening_option() {
    let s = spec([18, 29], 3.0, [0.8, -0.66], 12.0);
    let plain = PairGeometry::new(&s).unwrap();
    let short = PairGeometry::with_options(
        &s,
        GeometryOptions {
            tip_shortening: true,
        },
    )
    .unwrap();
    let k = plain.tip_shortening_coeff;
    assert!(k > 0.0 && k < 0.01, "k = {k}");
    // With shortening the tip clearance is exactly c*·m at the zero-backlash distance.
    for c in short.tip_clearance_m {
        assert!((mm(c) - 0.25 * 3.0).abs() < 1e-9, "{}", mm(c));
    }
    assert!(short.contact_ratio < plain.contact_ratio);
}

#[test]
fn paper_pairs_contact_ratio_depends_on_the_centre_distance() {
    // GP1 at the standard centre distance a = m(z1+z2)/2 = 70.5 mm (α_w = α) has the paper's
    // ε_α = 1.54, but that is below its zero-backlash a_w0 = 70.911 mm and is rejected.
    let mut s = spec([18, 29], 3.0, [0.8, -0.66], 12.0);
    let g = PairGeometry::new(&s).unwrap();
    assert!((mm(g.center_distance_m) - 70.911).abs() < 1e-3);
    assert!((g.contact_ratio - 1.4114).abs() < 1e-4);
    s.center_distance_mm = Some(70.5);
    assert!(err(&s).contains("tooth interference"));
    s.center_distance_mm = Some(70.0);
    assert!(err(&s).contains("tooth interference"));
}

#[test]
fn blank_inertia_matches_a_disc() {
    let g = PairGeometry::new(&spec([20, 40], 2.5, [0.0, 0.0], 10.0)).unwrap();
    let mat = gearsweep::geometry::MaterialSpec::default();
    let j = g.solid_blank_inertia_kg_m2(&mat);
    // Pinion: d_a = 55, d_f = 43.75 → d_m = 49.375 mm; d_i = 0.5·d_f = 21.875 mm.
    let (dm, di) = (49.375e-3_f64, 21.875e-3_f64);
    let expect = 7850.0 * 0.010 * std::f64::consts::PI * (dm.powi(4) - di.powi(4)) / 32.0;
    assert!((j[0] - expect).abs() < 1e-12 * expect);
    assert!(j[1] > j[0]);
}

// ---- rejections: each names its rule ----

#[test]
fn rejects_non_positive_sizes() {
    let base = spec([18, 29], 3.0, [0.0, 0.0], 12.0);
    let mut s = base.clone();
    s.module_mm = 0.0;
    assert!(err(&s).contains("pair.module_mm") && err(&s).contains("> 0"));
    let mut s = base.clone();
    s.face_width_mm = -1.0;
    assert!(err(&s).contains("pair.face_width_mm"));
    let mut s = base.clone();
    s.teeth = [3, 29];
    assert!(err(&s).contains("at least 5 teeth"));
    let mut s = base.clone();
    s.pressure_angle_deg = 50.0;
    assert!(err(&s).contains("between 0 and 45"));
    let mut s = base.clone();
    s.center_distance_mm = Some(-70.0);
    assert!(err(&s).contains("pair.center_distance_mm"));
    let mut s = base.clone();
    s.bore_diameter_mm = Some([60.0, 20.0]);
    assert!(err(&s).contains("smaller than the root diameter"));
    let mut s = base.clone();
    s.bore_diameter_mm = Some([0.0, 20.0]);
    assert!(err(&s).contains("bore_diameter_mm[0]"));
    let mut s = base;
    s.tool_tip_radius_coeff = 0.6;
    assert!(err(&s).contains("tool tip radius must fit"));
}

#[test]
fn rejects_undercut() {
    // z = 10, x = 0: x_min = 1 − z sin²α/2 = 0.415.
    let e = err(&spec([10, 40], 2.0, [0.0, 0.0], 10.0));
    assert!(
        e.contains("undercut") && e.contains("profile_shift[0]") && e.contains("0.415"),
        "{e}"
    );
}

#[test]
fn rejects_pointed_teeth() {
    let e = err(&spec([12, 40], 2.0, [1.2, 0.0], 10.0));
    assert!(e.contains("pointed tooth"), "{e}");
}

#[test]
fn rejects_centre_distance_below_zero_backlash() {
    let mut s = spec([18, 76], 1.5, [0.8, -0.82], 12.0);
    s.center_distance_mm = Some(70.0);
    let e = err(&s);
    assert!(
        e.contains("tooth interference") && e.contains("70.4700"),
        "{e}"
    );
}

#[test]
fn rejects_contact_ratio_below_one() {
    let mut s = spec([18, 76], 1.5, [0.8, -0.82], 12.0);
    s.center_distance_mm = Some(71.5);
    let e = err(&s);
    assert!(e.contains("contact ratio below 1"), "{e}");
}

#[test]
fn rejects_missing_tip_clearance() {
    let mut s = spec([40, 40], 2.0, [0.0, 0.0], 10.0);
    s.addendum_coeff = 1.3;
    let e = err(&s);
    assert!(e.contains("no tip clearance"), "{e}");
}

#[test]
fn rejects_tip_interference() {
    // A small pinion near its undercut limit against a large wheel with long addenda: the
    // wheel's tip would engage the pinion's fillet below the involute form circle.
    let mut s = spec([18, 100], 2.0, [0.05, 0.0], 10.0);
    s.addendum_coeff = 1.2;
    let e = err(&s);
    assert!(
        e.contains("tip interference") && e.contains("pinion below its involute form circle"),
        "{e}"
    );
}
